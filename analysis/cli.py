"""One command line for the analysis library: ``/usr/bin/python3 -m analysis --help``.

Each subcommand lives in the module that does the work; the module exposes
``register_cli(subparsers)`` which adds its parser and sets ``func`` (a callable
taking the parsed arguments and returning an exit status).
"""
import argparse
import importlib
import json
import math
import sys

from analysis.io import AnalysisInputError, read_columns

# Modules that contribute subcommands, in the order --help lists them.
COMMAND_MODULES = (
    "analysis.stress_strain",
    "analysis.resistance",
    "analysis.track",
    "analysis.residual",
    "analysis.residual_survey",
    "analysis.summary",
    "analysis.sweeps",
    "analysis.biaxial",
    "analysis.boundary",
    "analysis.report",
)


def json_safe(value):
    """``value`` with every non-finite float (NaN, inf) replaced by None, so that it is standard JSON (null)."""
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if isinstance(value, float) or getattr(getattr(value, "dtype", None), "kind", "") == "f":
        number = float(value)
        return number if math.isfinite(number) else None
    return value


def print_result(result, as_json, stream=None):
    """Print a result dict as JSON (``--json``; NaN and inf as null, which strict parsers accept) or as aligned
    ``key: value`` lines."""
    stream = stream or sys.stdout
    if as_json:
        json.dump(json_safe(result), stream, indent=2, sort_keys=False, default=float, allow_nan=False)
        stream.write("\n")
        return
    for key, value in result.items():
        if isinstance(value, float):
            value = f"{value:.6g}"
        elif isinstance(value, (dict, list)):
            value = json.dumps(value, default=float)
        stream.write(f"{key:>24}: {value}\n")


def add_runs_command(subparsers, name, help, func, folder_help=None, runs_help=None):
    """A subcommand summarising run folders: ``[folder] --runs R... --out FILE [--json]`` (``folder`` only
    when ``folder_help`` is given: the runs are then names inside it, else paths); returns the parser."""
    cmd = subparsers.add_parser(name, help=help)
    if folder_help:
        cmd.add_argument("folder", help=folder_help)
    cmd.add_argument("--runs", nargs="+", required=True, help=runs_help)
    cmd.add_argument("--out", required=True)
    cmd.add_argument("--json", action="store_true")
    cmd.set_defaults(func=func)
    return cmd


def fit_file(path, columns, fit, compare, reference=None, min_rows=1):
    """``fit(x, y)`` of the two ``columns`` of the CSV ``path``, updated with ``compare(x_ref, y_ref, x, y)``
    against the CSV ``reference`` when given; an input error names the file(s)."""
    x, y = read_columns(path, columns, min_rows=min_rows)
    try:
        result = fit(x, y)
    except AnalysisInputError as exc:
        raise AnalysisInputError(f"{path}: {exc}") from None
    if reference:
        ref = read_columns(reference, columns, min_rows=min_rows)
        try:
            result.update(compare(ref[0], ref[1], x, y))
        except AnalysisInputError as exc:
            raise AnalysisInputError(f"{path} against {reference}: {exc}") from None
    return result


def build_parser():
    parser = argparse.ArgumentParser(
        prog="python3 -m analysis",
        description="Fits, spectra and residual diagnosis for the ballast-bed DEM study.",
    )
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    subparsers.required = True
    for name in COMMAND_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name != name:
                raise
            continue  # a subcommand not built yet is simply absent from --help
        module.register_cli(subparsers)
    return parser


def main(argv=None):
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args) or 0
    except (AnalysisInputError, FileNotFoundError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # an unwritable --out, a folder where a file was meant, ...
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"error: {where}{exc.strerror or exc}", file=sys.stderr)
        return 2
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:  # a binary file, a broken JSON file
        print(f"error: cannot read the input: {exc}", file=sys.stderr)
        return 2
