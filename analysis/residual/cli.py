"""The ``analysis residual`` subcommand: read a measured and a simulated CSV, diagnose, print a readable
summary (or the JSON) and write the result.

Kept apart from the diagnosis so that library callers (calibration/loop.py, the survey) never go through
argument parsing.
"""
import sys

from analysis.io import AnalysisInputError, read_columns, write_json
from analysis.residual.diagnosis import diagnose
from analysis.residual.effects import EFFECTS
from analysis.residual.mechanisms import MECHANISMS
from analysis.residual.selection import BIC_MARGIN


def summary(result):
    """Short readable view of a diagnosis (for stdout): the stages, the noise model and the verdict."""
    out = {}
    if result["effects"]:
        for i, entry in enumerate(result["effects"]):
            params = ", ".join(f"{p}={v:.4g}" for p, v in entry["parameters"].items())
            line = f"{entry['effect']} ({params}) -> rmse {entry['rmse_after']:.4g}"
            if "mechanism" in entry and result["explained"]:
                line += f"; mechanism: {entry['mechanism']['name']} (switch {entry['mechanism']['switch']})"
            out[f"effect {i + 1}"] = line
    else:
        out["effects"] = "none"
    out["n_points"] = result["n_points"]
    out["x_range"] = result["x_range"]
    out["rmse_before"] = result["rmse_before"]
    out["rmse_after"] = result["rmse_after"]
    out["r2_before"] = result["r2_before"]
    out["r2_after"] = result["r2_after"]
    out["noise"] = (f"AR(1): sigma {result['noise_sigma']:.4g}, lag-1 correlation "
                    f"{result['noise_lag1_autocorrelation']:.3f}")
    rec = result["records"]
    out["records"] = (f"{rec['n_dropped_measured']} + {rec['n_dropped_simulated']} rows with NaN dropped "
                      f"(measured + simulated), {rec['n_merged_measured']} repeated x averaged, "
                      f"{rec['n_outliers']} outliers set aside, overlap "
                      f"{100 * rec['overlap']['fraction_of_measured_range']:.3g} % of the measured range")
    v = result["verdict"]
    change = v["change_point"]["delta_bic"]
    tests = (f"Ljung-Box p {v['ljung_box']['p_value']:.3g}, lack-of-fit dBIC {v['lack_of_fit']['delta_bic']:.1f}, "
             f"change-point dBIC {'n/a' if change is None else format(change, '.1f')}, phi at bound {v['phi_at_bound']}")
    if result["selection"]["at_precision"]:
        out["verdict"] = (f"explained: the residual (RMSE {result['rmse_before']:.3g}) is below "
                          f"{result['selection']['precision_floor']:g} of the measured curve's size: rounding, no effect")
    elif result["explained"]:
        out["verdict"] = "explained: what is left is noise (" + tests + ")"
    else:
        best = " + ".join(e["effect"] for e in result["effects"]) or "none"
        out["verdict"] = f"outside the catalogue: best catalogue fit {best}, no mechanism named (" + tests + ")"
    if result["selection"]["ambiguous_with"]:
        out["ambiguous_with"] = result["selection"]["ambiguous_with"]
    if "mechanism" in result:
        out["mechanism"] = result["mechanism"]["name"]
        out["switch"] = result["mechanism"]["switch"]
    for stage in result["stages"]:
        gains = ", ".join(f"{name} {g:.1f}" for name, g in stage["delta_bic"].items())
        out[f"stage {stage['stage']}"] = f"-> {stage['effect']}  (dBIC over the stage's base: {gains})"
    return out


def run(args):
    """CLI entry: read both curves, diagnose; print a summary (or the JSON with ``--json``), write ``--out``."""
    from analysis.cli import print_result

    out = args.out
    if isinstance(args.json, str):  # the old form --json OUT.json
        print(f"warning: 'residual --json FILE' is deprecated and will be removed in the next release; "
              f"use '--out {args.json}' (and '--json' alone to print JSON)", file=sys.stderr)
        if out is None:
            out = args.json
        args.json = False
    xm, ym = read_columns(args.measured, [args.x, args.y], min_rows=2, keep_non_finite=True)
    xs, ys = read_columns(args.simulated, [args.x, args.y], min_rows=2, keep_non_finite=True)
    try:
        result = diagnose(xm, ym, xs, ys, experiment=args.experiment)
    except AnalysisInputError as exc:
        raise AnalysisInputError(f"{args.measured} vs {args.simulated}: {exc}") from None
    result = {"measured": args.measured, "simulated": args.simulated,
              "x_column": args.x, "y_column": args.y, **result}
    if out:
        write_json(out, result)
    if args.json:
        print_result(result, as_json=True)
    else:
        print_result(summary(result), as_json=False)
    return 0


def register_cli(subparsers):
    """Add the ``residual`` subcommand."""
    p = subparsers.add_parser(
        "residual",
        help="diagnose measured - simulated residual and name the missing effect",
        description="Interpolate the simulated curve onto the measured x over the overlap, "
                    "fit the catalogue effects (" + ", ".join(EFFECTS) + ") in stages under an AR(1) "
                    f"noise model, choose by BIC (margin {BIC_MARGIN:g}) and say whether what is left is noise.",
    )
    p.add_argument("--measured", required=True, help="measured CSV (header row)")
    p.add_argument("--simulated", required=True, help="simulated CSV (header row)")
    p.add_argument("--x", required=True, help="x column, in both files")
    p.add_argument("--y", required=True, help="y column, in both files")
    p.add_argument("--experiment", choices=sorted(MECHANISMS),
                   help="name the physical mechanism and model switch of the chosen effect")
    p.add_argument("--json", nargs="?", const=True, default=False, metavar="OUT.json",
                   help="print the full result as JSON (the old form --json OUT.json writes it and is deprecated)")
    p.add_argument("--out", help="also write the full result to this JSON file (whole or not at all)")
    p.set_defaults(func=run)
    return p
