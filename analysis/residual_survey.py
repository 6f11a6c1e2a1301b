"""How often the residual analysis answers right: random synthetic records of known content.

``python3 -m analysis residual-survey [--draws 200] [--jobs 2] [--json] [--out FILE]``

Each cell is a class of record (noise alone, one catalogue effect, two, an
effect outside the catalogue) under one noise kind (white, AR(1), heteroscedastic,
white with gross outliers; :mod:`analysis.synthetic`). A draw picks a shape
(specimen, resistance, track, load), the effects and their sizes (the shape's
reference size times 0.8-1.5, a random sign where the effect has one, a random
harmonic phase), AR(1) noise a lag-1 correlation of 0.2-0.8, and a seed. A
draw is right when

- noise alone: ``effects == []`` and ``explained``;
- one or two effects: the set of effects is the one put in (order free),
  ``explained``, and the RMSE after is at most ``RMSE_TOLERANCE`` times the
  noise's standard deviation;
- outside the catalogue: ``explained`` is false.

The false-effect rate is the fraction of noise-alone draws naming any effect.
Draws are seeded by their cell and index, so a survey is reproducible.
"""
import concurrent.futures
import functools
import itertools

import numpy as np

from analysis import residual, synthetic
from analysis.io import AnalysisInputError, write_json

RMSE_TOLERANCE = 1.3
CLASSES = ("noise", "one", "two", "outside")
SIGNED = {"offset": ("c",), "scale": ("k",), "drift": ("a",), "harmonic": ("amplitude",)}
PAIRS = tuple(itertools.combinations([e for e in residual.EFFECTS if e != "none"], 2))


@functools.lru_cache(maxsize=None)
def identifiable_pairs(shape):
    """The catalogue pairs whose signatures on ``shape`` overlap at most ``synthetic.IDENTIFIABLE_OVERLAP``."""
    return tuple(pair for pair in PAIRS if synthetic.signature_overlap(shape, *pair) <= synthetic.IDENTIFIABLE_OVERLAP)


def draw(cls, noise_kind, index):
    """The record of one draw and what it holds; deterministic in (class, noise kind, index)."""
    seed = (CLASSES.index(cls) * 10 + synthetic.NOISE_KINDS.index(noise_kind)) * 1_000_003 + index
    rng = np.random.default_rng(seed)
    shapes = list(synthetic.SHAPES)
    shape = shapes[rng.integers(len(shapes))]
    catalogue = [e for e in residual.EFFECTS if e != "none"]
    if cls == "noise":
        effects = ()
    elif cls == "one":
        effects = (catalogue[rng.integers(len(catalogue))],)
    elif cls == "two":
        pairs = identifiable_pairs(shape)
        effects = pairs[rng.integers(len(pairs))]
    else:
        effects = (synthetic.OUTSIDE[rng.integers(len(synthetic.OUTSIDE))],)
    params = {}
    for name in effects:
        if name not in synthetic.EFFECTS[shape]:
            continue
        p = {k: v * rng.uniform(0.8, 1.5) for k, v in synthetic.EFFECTS[shape][name].items()
             if k not in ("frequency", "phase")}
        for k in SIGNED.get(name, ()):
            p[k] *= rng.choice([-1.0, 1.0])
        if name == "harmonic":
            p["frequency"] = synthetic.EFFECTS[shape][name]["frequency"]
            p["phase"] = rng.uniform(-np.pi, np.pi)
        params[name] = p
    phi = float(rng.uniform(0.2, 0.8))
    rec = synthetic.record(shape, effects, params, noise_kind=noise_kind, seed=int(rng.integers(2 ** 31)), phi=phi)
    return shape, effects, phi, rec


def judge(cls, effects, sigma, result):
    """Whether a diagnosis is right for its class (see the module docstring)."""
    found = {e["effect"] for e in result["effects"]}
    if cls == "noise":
        return not found and result["explained"]
    if cls == "outside":
        return not result["explained"]
    return (found == set(effects) and result["explained"]
            and result["rmse_after"] <= RMSE_TOLERANCE * sigma)


def _one(task):
    cls, noise_kind, index = task
    shape, effects, phi, rec = draw(cls, noise_kind, index)
    result = residual.diagnose(rec["x_measured"], rec["y_measured"], rec["x_simulated"], rec["y_simulated"])
    return {"class": cls, "noise": noise_kind, "index": index, "shape": shape, "effects_in": list(effects),
            "effects_found": [e["effect"] for e in result["effects"]], "explained": result["explained"],
            "rmse_after_over_sigma": result["rmse_after"] / rec["sigma"], "phi": phi,
            "right": bool(judge(cls, effects, rec["sigma"], result))}


def survey(draws, jobs=1, classes=CLASSES, noise_kinds=synthetic.NOISE_KINDS):
    """Run the survey; returns per-cell rates, the false-effect rate and every wrong draw."""
    if draws < 1:
        raise AnalysisInputError(f"--draws must be >= 1, got {draws}")
    tasks = [(c, k, i) for c in classes for k in noise_kinds for i in range(draws)]
    if jobs > 1:
        with concurrent.futures.ProcessPoolExecutor(max_workers=jobs) as pool:
            rows = list(pool.map(_one, tasks, chunksize=8))
    else:
        rows = [_one(t) for t in tasks]
    cells = {}
    for c in classes:
        for k in noise_kinds:
            cell = [r for r in rows if r["class"] == c and r["noise"] == k]
            cells[f"{c}/{k}"] = {"draws": len(cell), "right_fraction": float(np.mean([r["right"] for r in cell]))}
    noise_rows = [r for r in rows if r["class"] == "noise"]
    out = {"draws_per_cell": draws,
           "pairs_left_out": {shape: [list(p) for p in PAIRS if p not in identifiable_pairs(shape)]
                              for shape in synthetic.SHAPES}, "rmse_tolerance": RMSE_TOLERANCE, "cells": cells,
           "worst_cell": min(cells, key=lambda name: cells[name]["right_fraction"]),
           "wrong": [r for r in rows if not r["right"]]}
    if noise_rows:
        out["false_effect_rate"] = {k: float(np.mean([bool(r["effects_found"]) for r in noise_rows if r["noise"] == k]))
                                    for k in noise_kinds}
    return out


def run(args):
    from analysis.cli import print_result

    result = survey(args.draws, args.jobs, tuple(args.classes.split(",")) if args.classes else CLASSES)
    if args.out:
        write_json(args.out, result)
    if args.json:
        print_result(result, as_json=True)
    else:
        shown = {name: f"{100 * c['right_fraction']:.1f} % of {c['draws']}" for name, c in result["cells"].items()}
        shown.update({f"false effect {k}": f"{100 * v:.1f} %" for k, v in result.get("false_effect_rate", {}).items()})
        shown["wrong draws"] = len(result["wrong"])
        print_result(shown, as_json=False)
    return 0


def register_cli(subparsers):
    """Add the ``residual-survey`` subcommand."""
    p = subparsers.add_parser("residual-survey", help="how often analysis residual answers right on synthetic records",
                              description=__doc__.split("\n\n")[0])
    p.add_argument("--draws", type=int, default=200, help="draws per cell (class x noise kind; default 200)")
    p.add_argument("--jobs", type=int, default=1, help="processes (default 1)")
    p.add_argument("--classes", help=f"comma-separated subset of {','.join(CLASSES)}")
    p.add_argument("--out", help="also write the result to this JSON file (whole or not at all)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=run)
    return p
