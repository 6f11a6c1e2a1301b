"""Reading the results tree: :class:`ResultsTree` (cached, fault-tolerant reads of JSON and CSV files),
:class:`Measure` (one of our numbers with the runs behind it), the provenance line of a set of runs, and
the closed-loop records of ``results/loop/``."""
import glob
import json
import os
from dataclasses import dataclass

import numpy as np
import pandas as pd

from analysis import layout
from analysis.report.derived import MISSING, NOT_APPLICABLE, finite


@dataclass
class Measure:
    """One of our numbers, in the unit of the paper's row.

    ``value`` None means missing (``status`` says "missing" or "not recorded").
    ``sd`` and ``n``: sample standard deviation and count over runs (seeds).
    ``experiment`` / ``runs``: the run folders behind it, for the provenance column.
    """

    value: object = None
    sd: object = None
    n: object = None
    experiment: str = ""
    runs: tuple = ()
    note: str = ""
    status: str = MISSING


def _measure(value, experiment="", runs=(), sd=None, n=None, note="", scale=1.0, status=MISSING):
    v = finite(value)
    sd = finite(sd)
    return Measure(value=None if v is None else v * scale, sd=None if sd is None else abs(sd * scale),
                   n=n if isinstance(n, int) else None, experiment=experiment, runs=tuple(runs), note=note,
                   status="ok" if v is not None else status)


def _dig(data, *keys):
    for key in keys:
        if not isinstance(data, dict) or key not in data:
            return None
        data = data[key]
    return data


def _keyed(mapping, key):
    """Entry of a dict keyed by numbers as strings ("8", "8.0", ...), matched by value."""
    if not isinstance(mapping, dict):
        return None
    if key in mapping:
        return mapping[key]
    for k, v in mapping.items():
        if finite(k) is not None and finite(k) == finite(key):
            return v
    return None


class ResultsTree:
    """Read-only view of a results folder; every read that fails is a missing result, noted in ``warnings``."""

    def __init__(self, root):
        self.root = os.fspath(root)
        self.warnings = []
        self._json = {}
        self._csv = {}

    def path(self, *parts):
        return os.path.join(self.root, *parts)

    def exists(self, *parts):
        return os.path.exists(self.path(*parts))

    def json(self, *parts):
        """Parsed JSON file (NaN allowed), or None if absent or unreadable."""
        path = self.path(*parts)
        if path not in self._json:
            data = None
            if os.path.isfile(path):
                try:
                    with open(path) as stream:
                        data = json.load(stream)
                except (OSError, ValueError) as exc:
                    self.warnings.append(f"{os.path.relpath(path, self.root)}: unreadable ({exc}); treated as missing")
            self._json[path] = data
        return self._json[path]

    def csv(self, *parts):
        """A series.csv as a DataFrame, or None if absent or unreadable."""
        path = self.path(*parts)
        if path not in self._csv:
            frame = None
            if os.path.isfile(path):
                try:
                    frame = pd.read_csv(path, comment="#")
                except (OSError, ValueError, pd.errors.EmptyDataError, pd.errors.ParserError) as exc:
                    self.warnings.append(f"{os.path.relpath(path, self.root)}: unreadable ({exc}); treated as missing")
            self._csv[path] = frame
        return self._csv[path]

    def run_info(self, experiment, run):
        """Resolution, seed, YADE version and wall time (s) of one run folder (None where missing)."""
        summary = self.json(experiment, run, layout.BED_FILE if experiment == "bed" else layout.SUMMARY_FILE)
        summary = summary if isinstance(summary, dict) else {}
        params = self.json(experiment, run, layout.PARAMS_FILE)
        params = params if isinstance(params, dict) else {}
        return {"run": run, "present": self.exists(experiment, run),
                "resolution": summary.get("resolution") or _dig(params, "parameters", "resolution"),
                "seed": summary.get("seed") if summary.get("seed") is not None else _dig(params, "parameters", "seed"),
                "yade_version": _dig(params, "provenance", "yade_version"),
                "wall_time_s": finite(summary.get("wall_time_s"))}


def format_provenance(tree, experiment, runs):
    """One line: run folders, resolution, seeds, YADE version and wall time of ``runs`` of ``experiment``."""
    if not experiment or not runs:
        return MISSING
    infos = [tree.run_info(experiment, r) for r in runs]

    def distinct(key):
        vals = []
        for info in infos:
            v = info[key]
            v = MISSING if v is None else str(v)
            if v not in vals:
                vals.append(v)
        return ", ".join(vals)

    walls = [i["wall_time_s"] for i in infos if i["wall_time_s"] is not None]
    if not walls:
        wall = f"wall {MISSING}"
    elif len(walls) == 1 and len(infos) == 1:
        wall = f"wall {walls[0]:.0f} s"
    else:
        wall = f"wall {min(walls):.0f}-{max(walls):.0f} s/run ({len(walls)} of {len(infos)} runs)"
    return (f"{experiment}/{','.join(runs)} · {distinct('resolution')} · seed {distinct('seed')} · "
            f"YADE {distinct('yade_version')} · {wall}")


def _mean_over_runs(values):
    vals = [v for v in values if v is not None]
    if not vals:
        return None, None, 0
    return float(np.mean(vals)), (float(np.std(vals, ddof=1)) if len(vals) > 1 else None), len(vals)


def natural_key(name):
    """Sort key that orders run names by their numbers: t8cm < t16cm < t24cm, v80kmh < v120kmh."""
    import re

    return [int(part) if part.isdigit() else part for part in re.split(r"(\d+)", str(name))]


def _runs_with(tree, experiment, filename):
    return sorted((os.path.basename(os.path.dirname(p)) for p in glob.glob(tree.path(experiment, "*", filename))),
                  key=natural_key)


def read_loop(tree):
    """Rows of the closed-loop table from ``results/loop/*.json`` (``analysis residual --json`` output).

    Returns
    -------
    list of dict or None
        None if the folder has no JSON file. Each row: file, experiment, effect,
        mechanism, switch, rmse_before, rmse_after, r2_before, r2_after, n_points, y_column.
    """
    # summary.json repeats the per-experiment records
    files = sorted(f for f in glob.glob(tree.path("loop", "*.json")) if os.path.basename(f) != layout.SUMMARY_FILE)
    if not files:
        return None
    rows = []
    for path in files:
        name = os.path.basename(path)
        data = tree.json("loop", name)
        if not isinstance(data, dict):
            rows.append({"file": name, "experiment": MISSING, "effect": f"{MISSING} (unreadable)", "mechanism": MISSING,
                         "switch": MISSING, "rmse_before": None, "rmse_after": None, "r2_before": None,
                         "r2_after": None, "n_points": None, "y_column": ""})
            continue
        if "candidates" in data:
            # a closed-loop record (calibration/loop.py): the model's own error before and after the switch
            params = data.get("parameters") or {}
            switches = data.get("switches") or ([data["switch"]] if data.get("switch") else [])
            at_bound = set(data.get("at_bound_switches") or (switches[:1] if data.get("at_bound") else []))
            chosen = " + ".join(f"{s}={params.get(s, float('nan')):.4g}{' (at its bound)' if s in at_bound else ''}"
                                for s in switches)
            rows.append({
                "file": name, "experiment": data.get("experiment") or MISSING,
                "effect": str(data.get("effect")) if data.get("effect") is not None else MISSING,
                "mechanism": str(data.get("mechanism") or MISSING),
                "switch": f"{chosen} (model rerun)" if switches else "none (no candidate beat the baseline)",
                "rmse_before": finite(data.get("rmse_before")), "rmse_after": finite(data.get("rmse_after")),
                "r2_before": finite(data.get("r2_before")), "r2_after": finite(data.get("r2_after")),
                "n_points": finite(data.get("n_points")), "y_column": str(data.get("y_column") or ""),
            })
            continue
        mech = data.get("mechanism") if isinstance(data.get("mechanism"), dict) else None
        rows.append({
            "file": name, "experiment": data.get("experiment") or "not given (no --experiment)",
            "effect": str(data.get("effect")) if data.get("effect") is not None else MISSING,
            "mechanism": mech.get("name", MISSING) if mech else "not named (no --experiment)",
            "switch": (str(mech.get("switch")) if mech.get("switch") else "none") if mech else NOT_APPLICABLE,
            "rmse_before": finite(data.get("rmse_before")), "rmse_after": finite(data.get("rmse_after")),
            "r2_before": finite(data.get("r2_before")), "r2_after": finite(data.get("r2_after")),
            "n_points": finite(data.get("n_points")), "y_column": str(data.get("y_column") or ""),
        })
    return rows
