"""Physical reading per experiment (data only): which mechanism, and which model switch, a catalogue effect
points to in the specimen, resistance and track experiments.

Kept apart from the statistics so that the catalogue of mechanisms can change (it names the model switches
calibration/loop.py calibrates) without touching how effects are fitted and chosen.
"""
from analysis.io import AnalysisInputError

_RATE = {
    "name": "loading-rate dependence of the asphalt mortar",
    "description": "the asphalt-mortar bond is rate dependent; the elastic bond lacks a "
                   "viscous element, so stiffness/strength scale with loading rate",
    "switch": "bond_viscosity",
}
_OUT_OF_PLANE = {
    "name": "out-of-plane resistance",
    "description": "what a plane (2-D) model lacks of a real sleeper's resistance: the shoulder "
                   "ballast's friction on the sleeper's two end faces (switch "
                   "shoulder_pressure_coefficient, lib/shoulder.py) and the rail panel's dead "
                   "load on the sleepers, which raises the base friction (switch rail_panel_load_kN), "
                   "and the rails' restraint of the pushed sleeper's uplift, which keeps the dilating "
                   "ballast pressing on its base (switch sleeper_uplift_stiffness_kN_mm); "
                   "calibration/loop.py calibrates each and keeps the best",
    "switch": "shoulder_pressure_coefficient",
}
_RAIL_PANEL = dict(_OUT_OF_PLANE, switch="rail_panel_load_kN")
MECHANISMS = {
    "specimen": {
        "x": "strain", "y": "stress_MPa",
        "effects": {
            "scale": _RATE,
            "drift": _RATE,
            "delay": {
                "name": "platen seating / initial gap closure",
                "description": "the measured curve starts after the platens close an initial "
                               "gap, shifting it along the strain axis (no model switch yet: a "
                               "seating_strain parameter of yade_scripts/specimen.py would add it)",
                "switch": None,
            },
        },
    },
    "resistance": {
        "x": "displacement_mm", "y": "resistance_kN",
        "effects": {"offset": _OUT_OF_PLANE, "drift": _OUT_OF_PLANE, "scale": _RAIL_PANEL},
    },
    "track": {
        "x": "time_s", "y": "velocity_m_s",
        "effects": {
            "damping": {
                "name": "viscous contact damping in the ballast",
                "description": "the measured response decays faster than the simulated one; "
                               "contacts dissipate energy viscously (switch ballast_viscous_damping in "
                               "yade_scripts/track.py: FrictViscoPM dashpots on the ballast contacts)",
                "switch": "ballast_viscous_damping",
            },
            "delay": {
                "name": "wave travel time / layer stiffness",
                "description": "the response arrives later/earlier than simulated: the wave "
                               "speed, i.e. the layer stiffness, differs (no model switch: the "
                               "layer moduli are calibration values, calibration/bed/parameters.json)",
                "switch": None,
            },
            "offset": {
                "name": "steady sinking in the reference (ratcheting settlement)",
                "description": "the reference velocity has a non-zero mean: the paper's Table 4 fit "
                               "-A(1 - cos 2 pi f t) has mean -A, a settlement of A/f per load cycle "
                               "(calibration/track/README.md), where the model's bed moves down and "
                               "back; no model switch adds a settlement rate of centimetres per cycle",
                "switch": None,
            },
            "harmonic": {
                "name": "unmodelled resonance",
                "description": "a periodic component at a frequency the model does not "
                               "reproduce (a resonance of the track or measuring system)",
                "switch": None,
            },
        },
    },
}
_NO_MECHANISM = {"name": "none", "description": "the residual is consistent with noise; "
                                                "no missing mechanism is indicated", "switch": None}


def mechanism(experiment, effect):
    """Mechanism {name, description, switch} that ``effect`` points to in ``experiment``."""
    if experiment not in MECHANISMS:
        raise AnalysisInputError(f"unknown experiment {experiment!r}; known: {', '.join(MECHANISMS)}")
    if effect == "none":
        return dict(_NO_MECHANISM)
    entry = MECHANISMS[experiment]["effects"].get(effect)
    if entry is None:
        return {"name": "unexplained",
                "description": f"effect '{effect}' has no mechanism listed for the "
                               f"{experiment} experiment",
                "switch": None}
    return dict(entry)
