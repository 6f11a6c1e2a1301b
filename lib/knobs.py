"""Calibration knobs: flat numeric script parameters that act on an experiment's calibration file.

A calibration driver (``make calibrate-specimen``, GrainLearning through ``calibration/grainlearning.py``)
varies a few numbers; these are script parameters with a neutral default, so that a yade-batch table can
hold one numeric column per knob and params.json records them beside the calibration values they produced.
No YADE here: the calibration drivers import it too.

Specimen (``yade_scripts/specimen.py``):

``stiffness_strength_factor``
    x every contact modulus and bond strength of the calibration file (1 = as calibrated). In a
    quasi-static bonded-particle model the whole stress-strain curve scales with it: forces do,
    displacements do not.
``bond_ductility``
    the bonds' plastic opening before they break, as a ratio (``lib/bonds.py``); 0 = the file's value.

Resistance (``yade_scripts/resistance.py``) and track (``yade_scripts/track.py``), on a settled bed:

``ballast_friction``
    the ballast's contact friction coefficient, set on the settled bed by every run (it does not key the
    beds); 0 = the bed calibration's (``calibration/bed/parameters.json``), else within
    ``lib/bed_ranges.BALLAST_FRICTION_BOUNDS``.
``shoulder_pressure_coefficient``, ``sleeper_uplift_stiffness_kN_mm`` (resistance), ``ballast_viscous_damping``
(track)
    the closed loop's switches (calibration/loop.py), flat script parameters already.

:data:`KNOBS` names each experiment's knobs: the parameters a calibration tool varies and writes into
the observations' ``_param.txt``.
"""
SPECIMEN_MODULI = ("mortar_young_Pa", "aggregate_young_Pa", "platen_young_Pa")
SPECIMEN_STRENGTHS = ("mortar_bond_normal_Pa", "mortar_bond_shear_Pa", "film_bond_normal_Pa", "film_bond_shear_Pa")
# The Cpm bond law (yade_scripts/specimen.py bond_law='cpm'): its tensile strength is E x the onset
# strain, so the moduli carry it; the cohesion is its only strength in Pa. Its ductility is the
# fracture strain over the onset strain.
SPECIMEN_STRENGTHS_CPM = ("shear_cohesion_Pa",)
# per bond law: the strengths the common factor scales, and the value the ductility knob sets
SPECIMEN_STRENGTHS_OF = {"cohfrict": SPECIMEN_STRENGTHS, "cpm": SPECIMEN_STRENGTHS_CPM}
SPECIMEN_DUCTILITY = {"cohfrict": "bond_ductility", "cpm": "relative_ductility"}
SPECIMEN_DEFAULTS = {"stiffness_strength_factor": 1.0, "bond_ductility": 0.0}
KNOBS = {
    "specimen": tuple(SPECIMEN_DEFAULTS),
    "resistance": ("ballast_friction", "shoulder_pressure_coefficient", "sleeper_uplift_stiffness_kN_mm"),
    "track": ("ballast_friction", "ballast_viscous_damping"),
}


def apply_specimen(calibration, stiffness_strength_factor, bond_ductility, bond_law="cohfrict"):
    """The specimen's calibration values with its knobs applied (a new dict; the input is left alone).

    Parameters
    ----------
    calibration : dict
        Values of ``calibration/specimen/parameters.json`` (moduli and strengths in Pa).
    stiffness_strength_factor : float
        Common factor on ``SPECIMEN_MODULI`` and the law's strengths (``SPECIMEN_STRENGTHS_OF``; dimensionless, > 0).
    bond_ductility : float
        Replaces the law's ductility (``SPECIMEN_DUCTILITY``) when > 0 (ratio); 0 keeps the file's.
    bond_law : {"cohfrict", "cpm"}
        The bonds' law, which names the strengths and the ductility.
    """
    out = dict(calibration)
    for name in SPECIMEN_MODULI + SPECIMEN_STRENGTHS_OF[bond_law]:
        out[name] = calibration[name] * stiffness_strength_factor
    if bond_ductility > 0:
        out[SPECIMEN_DUCTILITY[bond_law]] = bond_ductility
    return out


def apply_bed(bed_calibration, ballast_friction):
    """The bed calibration with its knob applied (a new dict): ``ballast_friction`` > 0 replaces the file's."""
    out = dict(bed_calibration)
    if ballast_friction > 0:
        out["ballast_friction"] = ballast_friction
    return out
