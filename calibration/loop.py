"""Close the loop on the longitudinal resistance: residual -> missing effect -> add it -> error before and after.

    /usr/bin/python3 -m calibration.loop [--results results] [--resolution default] [--rail-panel-kN 0.9]

1. The baseline run (``results/resistance/seed1``, made by ``make resistance``;
   run here if missing) is compared with the in-situ curve rebuilt from the
   paper's measured fit (calibration/resistance/insitu_curve.csv) by
   ``analysis residual --experiment resistance``: it names the effect the
   residual carries and the model switch of the mechanism behind it.
2. The switch is turned on (a second resistance run on the same cached bed,
   ``results/resistance/loop-<switch>``).
3. The residual analysis is repeated on the switched run, and
   ``results/loop/resistance.json`` records the effect, the mechanism, the
   switch and its value, and the raw error (RMSE, R^2 of the simulated curve
   against the measured one) before and after adding the effect to the model.

Only switches that exist in the model are applied; a mechanism whose switch is
not implemented is reported as such, never faked.
"""
import argparse
import json
import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from analysis import residual  # noqa: E402
from analysis.io import read_columns, write_json  # noqa: E402
from lib import sweep  # noqa: E402

MEASURED = os.path.join(ROOT, "calibration", "resistance", "insitu_curve.csv")
X, Y = "displacement_mm", "resistance_kN"
# The model's switch for each mechanism the residual can point to, and the value it is set to.
SWITCH_VALUES = {"rail_panel_load_kN": None}  # filled from --rail-panel-kN


def _run_resistance(results, resolution, run, *extra):
    sweep.run_script("yade_scripts/resistance.py", f"resolution={resolution}", f"results_dir={results}",
                     f"run_name={run}", *extra, who="loop")
    return os.path.join(results, "resistance", run, "series.csv")


def _diagnose(series_csv):
    xm, ym = read_columns(MEASURED, [X, Y], min_rows=2)
    xs, ys = read_columns(series_csv, [X, Y], min_rows=2)
    return residual.diagnose(xm, ym, xs, ys, experiment="resistance")


def _raw_error(result):
    return {"rmse_kN": result["rmse_before"], "r2": result["r2_before"]}


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python3 -m calibration.loop", description=__doc__.splitlines()[0])
    parser.add_argument("--results", default="results")
    parser.add_argument("--resolution", default="default")
    parser.add_argument("--rail-panel-kN", type=float, default=0.9,
                        help="dead load of rails and fastenings per sleeper (two 60 kg/m rails over 0.67 m "
                             "plus fastenings), kN")
    args = parser.parse_args(argv)
    results = args.results if os.path.isabs(args.results) else os.path.join(ROOT, args.results)
    SWITCH_VALUES["rail_panel_load_kN"] = args.rail_panel_kN

    baseline_csv = os.path.join(results, "resistance", "seed1", "series.csv")
    if not os.path.exists(baseline_csv):
        baseline_csv = _run_resistance(results, args.resolution, "seed1")
    before = _diagnose(baseline_csv)
    write_json(os.path.join(results, "loop", "resistance_baseline_residual.json"), before)
    mech = before.get("mechanism") or {}
    switch = mech.get("switch")
    record = {"experiment": "resistance", "measured": os.path.relpath(MEASURED, ROOT),
              "baseline": os.path.relpath(baseline_csv, results), "effect": before["effect"],
              "parameters": before["parameters"], "mechanism": mech.get("name", before["effect"]),
              "switch": switch, "error_before": _raw_error(before),
              "fit_of_effect": {"rmse_after": before["rmse_after"], "r2_after": before["r2_after"]}}
    if switch in SWITCH_VALUES:
        run = f"loop-{switch}"
        switched_csv = _run_resistance(results, args.resolution, run, f"{switch}={SWITCH_VALUES[switch]}")
        after = _diagnose(switched_csv)
        write_json(os.path.join(results, "loop", "resistance_switched_residual.json"), after)
        record.update(switch_value=SWITCH_VALUES[switch], switched_run=os.path.relpath(switched_csv, results),
                      error_after=_raw_error(after), effect_after=after["effect"])
    else:
        record.update(switch_value=None, error_after=None,
                      note=f"no model switch implemented for effect {before['effect']!r} "
                           f"(mechanism: {record['mechanism']})")
    write_json(os.path.join(results, "loop", "resistance.json"), record)
    json.dump(record, sys.stdout, indent=2, default=float)
    sys.stdout.write("\n")


if __name__ == "__main__":
    main()
