"""The results layout: what each run is called and where its files are (plain Python, stdlib only).

One home for the names the Makefile, ``calibration/loop.py``, the report's reader
(``analysis.report``) and ``lib/results.py`` use::

    results/<experiment>/<run>/params.json     what the run was given, and its provenance
    results/<experiment>/<run>/summary.json    the run's figures (bed.json for a bed)
    results/<experiment>/<run>/series.csv      its time series, units in the column names
    results/<experiment>/summary.json          the experiment's summary over its runs (make <experiment>)

The study's runs are the rows of its yade-batch tables (``yade_scripts/<table>.table``, the
``description`` column): read from there, not written out again. The names follow the rules of
:func:`seed_run`, :func:`push_run`, :func:`thickness_run`, :func:`speed_run` and
:func:`confinement_run` (tests/test_results_layout.py checks every table against them).

The Makefile asks this module when a recipe runs (``python3 -m analysis.layout runs specimen``);
it imports nothing beyond the standard library, so it answers in ~50 ms.
"""
import argparse
import os
import sys

REPO_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TABLES_DIR = os.path.join(REPO_ROOT, "yade_scripts")
RESULTS_DIR = "results"  # repository-relative; the scripts' results_dir, the Makefile's RESULTS

PARAMS_FILE = "params.json"
SUMMARY_FILE = "summary.json"
SERIES_FILE = "series.csv"
BED_FILE = "bed.json"
SCATTER_FILE = "scatter.json"  # results/specimen/: the seeds' scatter against the laboratory curve

# The experiment (results subfolder) whose runs a table lists.
TABLE_OF_EXPERIMENT = {
    "specimen": "specimen",
    "resistance": "resistance",
    "resistance_rate_seeds": "resistance_rate_seeds",
    "thickness": "thickness",
    "speed": "speed",
    "speed_seeds": "speed_seeds",
    "speed_beds": "speed_beds",
    "bed": "beds",
    "biaxial": "biaxial",
    "pulse_reflection": "pulse_reflection",  # make pulse-reflection's pulses (not a yade-batch sweep: the Makefile runs each row)
}


class LayoutError(ValueError):
    """An unknown experiment, or a table without run names; the message names it."""


def seed_run(seed):
    """Run name of packing ``seed`` (int): ``seed1``."""
    return f"seed{int(seed)}"


def push_run(run, push_speed_m_s):
    """Run name of resistance run ``run`` pushed at ``push_speed_m_s`` (m/s): ``seed1-push0.02``."""
    return f"{run}-push{float(push_speed_m_s):g}"


def thickness_run(asphalt_thickness_m):
    """Run name of the bed with ``asphalt_thickness_m`` (m) of asphalt graded gravel: ``t16cm``."""
    return f"t{round(100.0 * float(asphalt_thickness_m)):d}cm"


def speed_run(speed_kmh):
    """Run name of the train speed ``speed_kmh`` (km/h): ``v80kmh``."""
    return f"v{round(float(speed_kmh)):d}kmh"


def with_seed(run, seed):
    """Run name of ``run`` on packing ``seed`` other than the study's first: ``t16cm-seed2``."""
    return f"{run}-seed{int(seed)}"


def confinement_run(confining_kPa):
    """Run name of a biaxial test at ``confining_kPa`` (kPa): ``c10kPa``."""
    return f"c{float(confining_kPa):g}kPa"


def table_path(table):
    """Path of ``yade_scripts/<table>.table``."""
    return os.path.join(TABLES_DIR, f"{table}.table")


def table_rows(table):
    """The rows of a yade-batch table as dicts {column: cell text}, comments and blank lines left out.

    Raises
    ------
    LayoutError
        If the table is missing or has no ``description`` column or no row.
    """
    path = table_path(table)
    try:
        with open(path, encoding="utf-8") as stream:
            lines = [line.split() for line in stream if line.strip() and not line.lstrip().startswith("#")]
    except OSError as error:
        raise LayoutError(f"cannot read the sweep table {path}: {error}") from None
    if not lines or lines[0][0] != "description":
        raise LayoutError(f"{path}: its first line is not a header starting with 'description'")
    header, rows = lines[0], lines[1:]
    if not rows:
        raise LayoutError(f"{path}: no rows")
    return [dict(zip(header, row)) for row in rows]


def runs(experiment):
    """The study's run names of ``experiment`` (a results subfolder), in table order.

    Raises
    ------
    LayoutError
        If ``experiment`` has no table (the message lists those that do).
    """
    if experiment not in TABLE_OF_EXPERIMENT:
        raise LayoutError(f"no sweep table lists the runs of {experiment!r}; known: {sorted(TABLE_OF_EXPERIMENT)}")
    return [row["description"] for row in table_rows(TABLE_OF_EXPERIMENT[experiment])]


def row_words(experiment, run):
    """The yade arguments ``column=value`` of one table row (its ``description`` left out), in column order."""
    table = TABLE_OF_EXPERIMENT.get(experiment)
    rows = [r for r in table_rows(table) if r["description"] == run] if table else []
    if not rows:
        raise LayoutError(f"no row {run!r} in the table of {experiment!r}")
    return [f"{k}={v}" for k, v in rows[0].items() if k != "description"]


def run_dir(results, experiment, run):
    """Folder of one run: ``<results>/<experiment>/<run>``."""
    return os.path.join(results, experiment, run)


def summary_path(results, experiment, run=None):
    """The experiment's summary (``run`` None) or one run's (``bed.json`` for a bed)."""
    if run is None:
        return os.path.join(results, experiment, SUMMARY_FILE)
    return os.path.join(run_dir(results, experiment, run), BED_FILE if experiment == "bed" else SUMMARY_FILE)


def main(argv=None):
    """``python3 -m analysis.layout runs <experiment>`` / ``row-args <experiment> <run>`` / ``push-run <run> <m/s>`` /
    ``summary <experiment> [run]``."""
    parser = argparse.ArgumentParser(prog="python3 -m analysis.layout", description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("runs", help="the study's run names of an experiment, space-separated")
    p.add_argument("experiment")
    p = sub.add_parser("row-args", help="one table row's yade arguments column=value, space-separated")
    p.add_argument("experiment")
    p.add_argument("run")
    p = sub.add_parser("push-run", help="the run name of a resistance run pushed at another speed")
    p.add_argument("run")
    p.add_argument("push_speed_m_s", type=float)
    p = sub.add_parser("summary", help="path of an experiment's or a run's summary")
    p.add_argument("experiment")
    p.add_argument("run", nargs="?")
    p.add_argument("--results", default=RESULTS_DIR)
    args = parser.parse_args(argv)
    try:
        if args.command == "runs":
            print(" ".join(runs(args.experiment)))
        elif args.command == "row-args":
            print(" ".join(row_words(args.experiment, args.run)))
        elif args.command == "push-run":
            print(push_run(args.run, args.push_speed_m_s))
        else:
            print(summary_path(args.results, args.experiment, args.run))
    except LayoutError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
