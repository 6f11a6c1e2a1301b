"""The boundary's reflection check (make pulse-reflection): the pulses' results side by side (never imports yade).

yade_scripts/pulse_reflection.py writes one JSON per pulse (yade_scripts/pulse_reflection.table's rows:
``long``, ``short``) and boundary (``rigid``: the bare wall; ``bands``: the bed's old absorbing band; ``viscous_spring``:
the track runs' boundary, lib/boundary.py) as ``<pulse>-<boundary>.json``. The summary gives each one's
reflected / incident energy, and for the viscous-spring boundary what its impedance says it should be over
the pulse's spectrum (``theory_reflection_ratio``), against the issue's bound.
"""
import json
import os

from analysis import layout
from analysis.io import AnalysisInputError, write_json

BOUNDARIES = ("rigid", "bands", "viscous_spring")
REFLECTION_BOUND = 0.2  # reflected / incident energy the study's boundary must stay under, both pulses (issue 25)


def _read(folder, pulse, kind):
    path = os.path.join(folder, f"{pulse}-{kind}.json")
    try:
        with open(path) as stream:
            run = json.load(stream)
    except FileNotFoundError:
        raise AnalysisInputError(f"{path}: missing (make pulse-reflection writes it)") from None
    except json.JSONDecodeError as exc:
        raise AnalysisInputError(f"{path}: not JSON ({exc})") from None
    for key in ("reflection_ratio", "pulse_duration_s", "parameters"):
        if key not in run:
            raise AnalysisInputError(f"{path}: no {key!r}: not a pulse_reflection.py result")
    return path, run


def pulse_summary(folder, pulses=None, bound=REFLECTION_BOUND):
    """{"by_pulse": {pulse: {"duration_s", "frequency_hz", boundary: {...}}}, "bound", "viscous_spring_within_bound"}.

    ``frequency_hz`` is 1 / the pulse's duration (a whole period); each boundary's entry has
    ``reflection_ratio`` (1), the viscous-spring one also ``theory_reflection_ratio``, ``lysmer_share``
    and ``q_at_30Hz`` of its bottom wall. ``pulses``: the table's (yade_scripts/pulse_reflection.table).
    """
    by_pulse, within = {}, True
    pulses = layout.runs("pulse_reflection") if pulses is None else pulses
    for pulse in pulses:
        entry = {}
        for kind in BOUNDARIES:
            path, run = _read(folder, pulse, kind)
            if run["parameters"].get("pulse_shape") != "sine_cycle":
                raise AnalysisInputError(f"{path}: pulse_shape {run['parameters'].get('pulse_shape')!r}, "
                                         f"expected 'sine_cycle' (the check's whole-period pulses)")
            if (run.get("viscous_spring") is not None) != (kind == "viscous_spring"):
                raise AnalysisInputError(f"{path}: its boundary is not {kind!r}")
            item = {"reflection_ratio": run["reflection_ratio"]}
            if kind == "viscous_spring":
                wall = run["viscous_spring"]["walls"]["bottom"]
                item.update(theory_reflection_ratio=run["theory_reflection_ratio"],
                            lysmer_share=wall["lysmer_share"], q_at_30Hz=wall["q_at_30Hz"])
                within = within and run["reflection_ratio"] <= bound
            entry[kind] = item
        entry["duration_s"] = run["pulse_duration_s"]
        entry["frequency_hz"] = 1.0 / run["pulse_duration_s"]
        by_pulse[pulse] = entry
    return {"by_pulse": by_pulse, "bound": bound, "viscous_spring_within_bound": within}


def register_cli(subparsers):
    cmd = subparsers.add_parser("summarize-pulses",
                                help="results/pulse_reflection/summary.json: each boundary's reflection of the two pulses")
    cmd.add_argument("folder", help="results/pulse_reflection (its <pulse>-<boundary>.json)")
    cmd.add_argument("--out", required=True)
    cmd.add_argument("--json", action="store_true")
    cmd.set_defaults(func=_cli_summary)


def _cli_summary(args):
    from analysis.cli import print_result

    result = pulse_summary(args.folder)
    write_json(args.out, result)
    print_result(result, args.json)
    return 0 if result["viscous_spring_within_bound"] else 1
