"""Physical range of the bed's calibrated ballast friction, and the cap of the rails' uplift restraint.

Pure Python (no yade), like lib/shoulder.py: ``lib/bed.py`` and the scripts
check values against these ranges, and the closed loop and the calibration
driver search within the same ones, so a value they choose is one the scripts
accept.
"""

# Ballast contact friction coefficient: granite on granite measures 0.6-0.8; DEM studies of ballast
# use 0.5-0.9 for the grain contacts; above tan 45 deg = 1 the contact law, not the rock, would be
# doing the work of shape interlocking.
BALLAST_FRICTION_BOUNDS = (0.4, 1.0)

# The restraint's stiffness range (0-300 kN/mm: two 60 kg/m rails bending between the neighbouring sleepers)
# is the closed-loop switch sleeper_uplift_stiffness_kN_mm's, in analysis/catalogue.py.
# The rails can hold a sleeper down with at most the weight of the panel they would have to lift:
# rails 2 x 0.6 kN/m and sleepers 3.3 kN per 0.67 m, ~6 kN/m, over about pi / beta = 3 m of rail
# (beta of a 60 kg/m rail on ballast ~1 /m): ~20 kN.
UPLIFT_RESTRAINT_CAP_KN = 20.0


def uplift_restraint_kN(rise_mm, stiffness_kN_mm):
    """Force (kN, downward positive) of the rails on a whole sleeper risen by ``rise_mm`` (mm).

    Linear in the rise, ``stiffness_kN_mm`` per whole sleeper, capped at
    +/- ``UPLIFT_RESTRAINT_CAP_KN``.
    """
    return max(-UPLIFT_RESTRAINT_CAP_KN, min(UPLIFT_RESTRAINT_CAP_KN, stiffness_kN_mm * rise_mm))
