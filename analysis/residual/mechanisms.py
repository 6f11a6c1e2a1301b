"""Physical reading per experiment: which mechanism, and which model switch, a catalogue effect points to in
the specimen, resistance and track experiments.

The mechanisms are declared once, in analysis/catalogue.py (with the switches calibration/loop.py calibrates
and their ranges); ``MECHANISMS`` is the catalogue's residual reading, kept apart from the statistics so that
the catalogue can change without touching how effects are fitted and chosen.
"""
from analysis import catalogue
from analysis.io import AnalysisInputError

# {experiment: {"x", "y", "effects": {effect: {name, description, switch}}}}
MECHANISMS = catalogue.residual_view()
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
