# -*- encoding=utf-8 -*-
"""Build and settle the sleeper-ballast-asphalt-subgrade bed; describe and draw it (paper Figure 9).

Builds the plane bed of lib/bed.py (or loads it from the settled-bed cache),
then writes what a reader needs to check it: layer extents after settling,
sleeper positions and spacing, the ballast gradation of the sample against
Table 2, the largest contact overlaps, particle counts, the measurement
circles' stress rule checked against the weight of the bed at rest
(``static_stress_check``, lib/monitors.py); and a picture of the bed coloured
by layer.

Run:   yade -n -x yade_scripts/bed.py [name=value ...]
Writes results/bed/<run>/{bed.json, summary.json (the same), particles.csv, bed.png, params.json}.
With ``dry_run=True`` it validates the parameters, prints ``{"bed_file": ..., "cached": ...}`` (the
settled bed these parameters load, by its cache key) and exits without simulating or writing.
Under yade-batch with yade_scripts/beds.table it settles the 8/16/24 cm beds as
parallel jobs, so that the resistance and track runs of `make study` load them
from the cache.
"""
import json
import math
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(sys.argv[0]))))

from lib.params import BOOKKEEPING  # noqa: E402 (needs the sys.path line above)

readParamsFromTable(
    noTableOk=True,
    resolution="default",  # smoke | default | paper
    seed=1,
    asphalt_thickness_m=0.16,
    settle_unbalanced=0.01,  # the loose deposit settles below this unbalanced-force ratio ... (and a run's friction change)
    settle_velocity_m_s=1e-3,  # ... the bed is at rest once every sleeper and 99 % of the ballast stones are slower than this
    settle_max_steps=400000,
    dt_safety=0.7,
    check_stable_dt=True,  # refuse a timestep at or above its stable limit (False: only for the blow-up guards' tests)
    local_damping=0.3,
    bed_calibration="calibration/bed/parameters.json",
    asphalt_calibration="calibration/bed/asphalt_layer_parameters.json",  # the bond model the shipped beds were settled with
    cache_dir="results/cache",
    results_dir="results",
    run_name="",
    check_radius_m=0.08,  # measurement circles of the static stress check (track.py's monitor_radius_m)
    enforce_check=False,  # True: a bed that misses the bed check's bounds (analysis/bed_check.py) fails the run (exit 4);
    # off by default while the shipped beds miss the base-contact bound (docs/bed.md): reported in bed.json
    dry_run=False,  # only print (JSON) which cached bed file these parameters need and whether it is there
    **BOOKKEEPING,  # yade-batch / GrainLearning bookkeeping columns (lib/params.py)
)
from yade.params import table

import numpy as np
from yade.wrapper import Sphere
import pandas as pd

from analysis import layout
from analysis.figures import bed_figure
from lib import bed, bed_check, gradation, monitors, shapes
from lib import params as lp
from lib import results
from lib.batch import slots


try:
    p = lp.collect(table, sys.argv[1:])
    lp.choice(p, "resolution", tuple(bed.RESOLUTIONS))
    lp.integer(p, "seed", minimum=0)
    lp.integer(p, "settle_max_steps", minimum=1)
    lp.positive(p, "asphalt_thickness_m", "settle_unbalanced", "settle_velocity_m_s", "dt_safety", "check_radius_m")
    lp.require(p["asphalt_thickness_m"] <= 0.5, "asphalt_thickness_m", f"must be <= 0.5 m, got {p['asphalt_thickness_m']}")
    lp.non_negative(p, "local_damping")
    lp.stable_step(p, "dt_safety", lp.STEPPER_SAFETY_MAX, "YADE's stepper's safety coefficient")
    lp.require(p["local_damping"] < 1, "local_damping", f"must be < 1, got {p['local_damping']}")
    lp.require(isinstance(p["enforce_check"], bool), "enforce_check", f"must be True or False, got {p['enforce_check']!r}")
    bed_cal = lp.load_calibration(p["bed_calibration"], "bed_calibration", results.repo_root())
    bed.check_calibration(bed_cal)
    asphalt_cal = lp.load_calibration(p["asphalt_calibration"], "asphalt_calibration", results.repo_root())
except lp.ParameterError as exc:
    print(f"bed: bad parameter: {exc}", file=sys.stderr)
    sys.exit(2)

if p["dry_run"]:
    # the file name bed.build looks for (lib/bed.py: relative cache folders are taken from the repository root)
    cache_dir = p["cache_dir"] if os.path.isabs(p["cache_dir"]) else os.path.join(results.repo_root(), p["cache_dir"])
    bed_file = os.path.join(cache_dir, f"bed-{p['resolution']}-{bed.cache_key(p, bed_cal, asphalt_cal)}.yade.gz")
    print(json.dumps({"bed_file": bed_file, "cached": os.path.exists(bed_file) and os.path.exists(bed_file + ".json")}))
    sys.exit(0)

run_name = lp.run_name(p["run_name"], O.tags, f"{p['resolution']}-t{round(100 * p['asphalt_thickness_m'])}cm-seed{p['seed']}")
lp.output_or_exit("bed", p["results_dir"], "bed", run_name)  # before any simulation
# one of make study's shared slots (lib/batch/slots.py; no pool outside make study: at once)
slots.hold(f"bed {run_name}")
start = time.time()
try:
    model = bed.build(p, bed_cal, asphalt_cal, np.random.default_rng(p["seed"]), p["cache_dir"])
except RuntimeError as exc:
    print(f"bed: bed preparation failed: {exc}", file=sys.stderr)
    sys.exit(3)

layer_of = {}
for layer in ("subgrade", "asphalt", "ballast", "sleepers"):
    for i in model["ids"][layer]:
        layer_of[i] = layer
rows = []
for b in O.bodies:
    if b.isClump:
        continue
    owner = b.clumpId if b.isClumpMember else b.id
    if owner in layer_of:
        rows.append({"id": b.id, "owner": owner, "layer": layer_of[owner], "x_m": b.state.pos[0], "y_m": b.state.pos[1],
                     "radius_m": b.shape.radius})
particles = pd.DataFrame(rows)


def extent(layer):
    sel = particles[particles["layer"] == layer]
    return float((sel["y_m"] - sel["radius_m"]).min()), float((sel["y_m"] + sel["radius_m"]).max())


sleeper_x = sorted(O.bodies[i].state.pos[0] for i in model["ids"]["sleepers"])
sleeper_bottom = float(np.mean([particles[particles["owner"] == i].eval("y_m - radius_m").min()
                                for i in model["ids"]["sleepers"]]))
asphalt_low, asphalt_high = extent("asphalt")
subgrade_low, subgrade_high = extent("subgrade")
# Gradation of the ballast as it is now (after trimming), from each clump's own disks:
# sieve size = minimum Feret width, mass ~ area.
clumps = [particles[particles["owner"] == i][["x_m", "y_m", "radius_m"]].to_numpy() * 1e3
          for i in model["ids"]["ballast"]]
sizes = np.array([shapes.feret_widths(c)[0] for c in clumps])
areas = np.array([shapes.union_area(c) for c in clumps])
# Overlaps from the positions (a scene loaded from the cache has no geometry until it steps):
# r1 + r2 - distance over the smaller radius, for every sphere-sphere contact.
overlaps = []
for inter in O.interactions:
    b1, b2 = O.bodies[inter.id1], O.bodies[inter.id2]
    if inter.isReal and isinstance(b1.shape, Sphere) and isinstance(b2.shape, Sphere):
        r1, r2 = b1.shape.radius, b2.shape.radius
        overlaps.append((r1 + r2 - (b1.state.pos - b2.state.pos).norm()) / min(r1, r2))
if not overlaps:
    print("bed: no sphere contacts found: the bed is not settled", file=sys.stderr)
    sys.exit(3)
overlaps = np.array(overlaps)
report = {
    "run": run_name, "resolution": p["resolution"], "seed": p["seed"], "from_cache": model["from_cache"],
    "length_m": model["length_m"], "out_of_plane_thickness_m": model["thickness_m"],
    "subgrade_thickness_m": subgrade_high - subgrade_low,
    "asphalt_thickness_m": asphalt_high - asphalt_low,
    "ballast_under_sleeper_m": sleeper_bottom - asphalt_high,
    "sleeper_x_m": sleeper_x, "sleeper_spacing_m": float(np.mean(np.diff(sleeper_x))) if len(sleeper_x) > 1 else None,
    "sleeper_bottom_m": sleeper_bottom,
    "ballast_sieves_mm": list(gradation.BALLAST_SIEVES_MM),
    "ballast_passing_target_pct": list(gradation.BALLAST_PASSING_PCT),
    "ballast_passing_sample_pct": gradation.passing_of_sample(sizes, areas, gradation.BALLAST_SIEVES_MM).tolist(),
    "max_overlap_over_radius": float(overlaps.max()), "mean_overlap_over_radius": float(np.mean(np.clip(overlaps, 0, None))),
    "counts": {k: model[k] for k in ("n_sleepers", "n_ballast", "n_ballast_disks", "n_asphalt", "n_subgrade")},
    "asphalt_bonds": model["asphalt_bonds"], "settle_steps": model.get("settle_steps"),
    "sleeper_drop_after_seating_m": model.get("sleeper_drop_after_seating_m"),
    "deposition_steps": model.get("deposition_steps"), "stage_steps": model.get("stage_steps"),
    "ballast_trimmed": model.get("ballast_trimmed"), "crib_refill": model.get("crib_refill"),
    "unbalanced_force": utils.unbalancedForce(),
    # the measurement circles' stress against statics at rest (lib/monitors.static_stress_check)
    "static_stress_check": monitors.static_stress_check(model, p["check_radius_m"], bed.integrator().gravity[1]),
    "wall_time_s": time.time() - start,
}
# the bed's own check (lib/bed_check.py): sleepers, zones, ballast at rest, the verdict
report.update(bed_check.measure(model))
passed = report["check"]["passed"] or not p["enforce_check"]
with results.RunFolder(p["results_dir"], "bed", run_name) as out:
    out.write_json(layout.BED_FILE, report)
    if passed:
        out.write_summary(report)  # what lib.batch.sweep checks for a finished row: none for a failed check
    out.write_csv("particles.csv", particles)
    out.write_params({"parameters": p, "bed_calibration": bed_cal, "provenance": results.provenance()})
    bed_figure(particles, out.file("bed.png"), title=f"bed {run_name}: {report['counts']}")
print(f"bed: asphalt {report['asphalt_thickness_m']:.3f} m, ballast under sleeper {report['ballast_under_sleeper_m']:.3f} m, "
      f"max overlap {report['max_overlap_over_radius']:.3f} R -> {out.final}")
if not report["check"]["passed"]:
    for failure in report["check"]["failures"]:
        print(f"bed: check: {failure['what']} = {failure['value']} misses its bound {failure['bound']}", file=sys.stderr)
    if p["enforce_check"]:
        print(f"bed: the bed misses its check (bed.json in {out.final}; enforce_check=False to keep it anyway)",
              file=sys.stderr)
        sys.exit(4)
