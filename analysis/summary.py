"""Aggregate the summaries of repeated runs (seeds) into one study summary."""
import os

import numpy as np

from analysis import layout
from analysis.io import AnalysisInputError, read_json, write_json


def aggregate(summaries, keys):
    """Mean and sample standard deviation of ``keys`` over run summaries.

    A run whose value is missing (NaN, e.g. an R^2 over a stage the run never
    reached) is left out of the mean and counted in ``key_n``.

    Returns
    -------
    dict
        ``key`` (mean of the finite values), ``key_sd``, ``key_n`` (finite values)
        and ``key_runs`` (each run's value) for every key.
    """
    out = {}
    for key in keys:
        values = np.array([float(s[key]) if s[key] is not None else np.nan for s in summaries])
        finite = values[np.isfinite(values)]
        out[key] = float(finite.mean()) if len(finite) else float("nan")
        out[f"{key}_sd"] = float(finite.std(ddof=1)) if len(finite) > 1 else float("nan")
        out[f"{key}_n"] = int(len(finite))
        out[f"{key}_runs"] = values.tolist()
    return out


def read_run_summaries(folder, runs):
    """``{run: summary}`` from ``folder/<run>/summary.json``; a missing one is an error naming the run."""
    out = {}
    for run in runs:
        path = os.path.join(folder, run, layout.SUMMARY_FILE)
        if not os.path.exists(path):
            raise AnalysisInputError(f"{path}: missing (did run {run!r} fail?)")
        out[run] = read_json(path)
    return out


def register_cli(subparsers):
    from analysis.cli import add_runs_command

    cmd = add_runs_command(subparsers, "aggregate", "mean and spread of run summaries (seeds) -> one summary.json", _cli,
                           folder_help="results/<experiment>", runs_help="run folder names")
    cmd.add_argument("--keys", nargs="+", required=True, help="summary keys to aggregate")


def _cli(args):
    from analysis.cli import print_result

    by_run = read_run_summaries(args.folder, args.runs)
    for run, summary in by_run.items():
        missing = [k for k in args.keys if k not in summary]
        if missing:
            raise AnalysisInputError(f"no key {', '.join(missing)} in {os.path.join(args.folder, run, 'summary.json')}")
    result = {"runs": args.runs, **aggregate(list(by_run.values()), args.keys)}
    write_json(args.out, result)
    print_result(result, args.json)
    return 0
