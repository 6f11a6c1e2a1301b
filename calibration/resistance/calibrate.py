"""Calibrate the ballast's contact friction against the in-situ longitudinal resistance curve.

Usage: /usr/bin/python3 -m calibration.resistance.calibrate [--resolution default] [--max-runs 2]
(``make calibrate-resistance``).

The paper's Table 3 gives the ballast a ball-facet friction of 0.7 (here the
sleeper's, ``sleeper_friction``) and leaves the ball-ball value blank. That
blank is the one ballast meso-parameter that changes the resistance without
changing the settled bed: it is set on the cached bed by every run
(``lib/bed.set_ballast_friction``), so each calibration run costs one push
(~4.5 min at default resolution, pushed at the loop's screening 0.02 m/s:
``calibration.loop.SCREENING_PUSH_SPEED_M_S``; a 1 mm/s push is 45-60 min), not
a new bed (~8 min more). The ballast
modulus, density and gradation shape the settled bed and keep their documented
values (calibration/bed/README.md).

Method: the resistance run of seed 1 at the file's current value is the
baseline; the friction range of ``lib/bed_ranges.BALLAST_FRICTION_BOUNDS`` is scanned
at its two ends, then Gauss-Newton steps (the loop's secant method,
``calibration.loop.calibrate``) minimise the mean squared error against
``calibration/resistance/insitu_curve.csv`` over the push. The best value
(baseline included) is written to ``calibration/bed/parameters.json`` as
``ballast_friction``, with a ``_calibrated`` record of every run (RMSE, R^2,
Pearson's r), whether the value sits at a bound, and the date.
"""
import argparse
import datetime
import json
import os

import numpy as np

from analysis import layout
from analysis import resistance as eq1
from analysis.io import read_columns, write_json
from calibration import loop
from lib import bed_ranges

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

PARAMETERS = os.path.join(ROOT, "calibration", "bed", "parameters.json")
BOUNDS = bed_ranges.BALLAST_FRICTION_BOUNDS
SWITCH = loop.Switch("ballast_friction", "ballast contact friction (the blank of the paper's Table 3)", BOUNDS,
                     1.0, "-", grid=BOUNDS, override=True)


def _scores(model, series_csv):
    """RMSE, R^2 and Pearson's r of a run against the measured curve."""
    y, q = read_columns(series_csv, ["displacement_mm", "resistance_kN"])  # the comparison asks its own minimum
    return eq1.compare_with_reference(model.xm, model.ym, y, q)


def calibrate_friction(model, base_csv, current, max_runs=2, jobs=2):
    """Calibrate ``ballast_friction`` on ``model`` (a :class:`calibration.loop.Model`).

    ``base_csv`` is the run at the ``current`` value. Returns the record written
    to the parameter file: every run's scores, the chosen value (baseline
    included: the fit may not improve) and whether it sits at a bound.
    """
    s0 = model.curve(base_csv)
    mask = np.isfinite(s0)
    result = loop.calibrate(model, SWITCH, s0, mask, max_runs, "calibrate-", jobs, baseline_value=current)
    runs = [{"ballast_friction": current, **_scores(model, base_csv), "series": os.path.relpath(base_csv, model.results)}]
    for r in result["runs"][1:]:
        runs.append({"ballast_friction": r["value"], **_scores(model, os.path.join(model.results, r["series"])),
                     "series": r["series"]})
    best = min(runs, key=lambda r: r["rmse_vs_measured_kN"])
    at_bound = bool(np.isclose(best["ballast_friction"], BOUNDS[0]) or np.isclose(best["ballast_friction"], BOUNDS[1]))
    return {"date_utc": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
            "parameter": "ballast_friction", "bounds": list(BOUNDS), "resolution": model.resolution, "seed": 1,
            "push_speed_m_s": loop.SCREENING_PUSH_SPEED_M_S,
            "value": best["ballast_friction"], "at_bound": at_bound, "before": runs[0], "after": best, "runs": runs,
            "failed_runs": result["failed_runs"]}


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python3 -m calibration.resistance.calibrate",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--results", default=os.path.join(ROOT, "results"))
    parser.add_argument("--resolution", default="default", choices=("smoke", "default", "paper"))
    parser.add_argument("--max-runs", type=int, default=2, help="Gauss-Newton runs after the scan (>= 0)")
    parser.add_argument("--jobs", type=int, default=2, help="runs at once")
    parser.add_argument("--parameters", default=PARAMETERS, help="bed calibration file to update")
    parser.add_argument("--dry-run", action="store_true", help="report, do not rewrite the parameter file")
    args = parser.parse_args(argv)
    if args.max_runs < 0 or args.jobs < 1:
        parser.error("--max-runs must be >= 0 and --jobs >= 1")
    with open(args.parameters) as stream:
        cal = json.load(stream)
    current = float(cal["ballast_friction"])
    if not BOUNDS[0] <= current <= BOUNDS[1]:
        parser.error(f"{args.parameters}: ballast_friction {current} outside {BOUNDS}")
    loop.RUN_SLOTS = loop.threading.BoundedSemaphore(args.jobs)
    exp = loop.EXPERIMENTS["resistance"]
    # every run reads the file being calibrated
    settings = (f"bed_calibration='{os.path.abspath(args.parameters)}'",)
    model = loop.Model(exp, args.results, args.resolution, os.path.join(ROOT, exp.measured), settings)
    base_csv = model.baseline()
    with open(os.path.join(os.path.dirname(base_csv), layout.SUMMARY_FILE)) as stream:
        made_with = json.load(stream).get("ballast_friction")
    if made_with is None or not np.isclose(made_with, current):
        print(f"calibrate-resistance: the baseline run {base_csv} was made with ballast_friction {made_with}, "
              f"not {current}: running it again", flush=True)
        base_csv = model.run(exp.baseline[1])
    record = calibrate_friction(model, base_csv, current, args.max_runs, args.jobs)
    record["target"] = exp.measured
    for r in record["runs"]:
        print(f"calibrate-resistance: ballast_friction {r['ballast_friction']:.4g}: RMSE {r['rmse_vs_measured_kN']:.2f} kN, "
              f"R2 {r['r2_vs_measured']:.2f}, r {r['correlation_vs_measured']:.3f}")
    print(f"calibrate-resistance: chosen {record['value']:.4g}{' (at a bound)' if record['at_bound'] else ''}; "
          f"RMSE {record['before']['rmse_vs_measured_kN']:.2f} -> {record['after']['rmse_vs_measured_kN']:.2f} kN")
    if not args.dry_run:
        cal["ballast_friction"] = record["value"]
        cal["_calibrated"] = record
        write_json(args.parameters, cal)
    return record


if __name__ == "__main__":
    main()
