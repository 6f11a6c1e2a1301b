# -*- encoding=utf-8 -*-
"""Track dynamics: a vertical load on the middle sleeper of the settled bed (paper Section 3).

The bed of lib/bed.py (7 sleepers, ballast, asphalt graded gravel layer of
``asphalt_thickness_m``, subgrade) stands on a viscous-spring boundary (lib/boundary.py:
Lysmer dashpots and springs on the bodies at the bottom and end walls, in place of the rigid
walls; it sags onto the springs and comes to rest before the load starts; ``boundary="bands"``
keeps the rigid walls and the bed's absorbing bands instead) and is loaded on its middle sleeper by

- the paper's Eq. 2, F(t) = F0 (-1 - sin(2 pi f t - pi/2)), for ``cycles`` cycles
  (``load="eq2"``, Sections 3.1-3.3, Table 4, Figures 12-14), then unloaded for ``eq2_rest_s``
  so that the bed comes back and the sleeper's permanent settlement is read at rest (the layers'
  figures are over the load alone), or
- any load file that ``loads`` reads (``load="loads/data/vertical_load_120kmh.txt"``,
  Section 3.4, Figures 15-16), over ``load_window_s`` from ``load_start_s``.

Sleepers: fastened rails hold every sleeper's pitch (in-plane rotation), so the run blocks it; each
sleeper moves freely up, down and along the track.

Load scaling: the paper's plane model has unit thickness, so its sleeper load
is a force per metre of sleeper (370 kPa over 0.32 m x 1 m gives its 118.4 kN).
The model's slice of thickness t carries F * t / ``load_length_m``.
Sign: upward positive (the package's convention); the train load is negative.
The load is held constant over each sampling period (updated by the sampler, so
no Python runs every step): at the default 10 kHz that is far above the load's
content.

Monitoring (paper: measurement circles): the sleeper itself, and a circle of
``monitor_radius_m`` under the sleeper's centre in the middle of the ballast,
of the asphalt layer and of the subgrade. Per region: mass-weighted mean
vertical velocity of the particles that start in it, their mean vertical
displacement, the acceleration (central difference of the sampled velocity),
and the vertical stress from the contacts whose contact point lies inside the
circle, sigma_yy = sum(f_y l_y) / (pi r^2 t), compressive positive (l: branch
vector between the two particles' centres). For the sleeper, the "stress" is
the mean contact pressure on its base, the vertical contact force over
(bottom width x t). Sampling every whole number of steps that is not longer
than ``sample_period_s`` (default 1e-4 s, so the spectrum reaches at least 5 kHz;
the period used is summary.json's ``sample_period_s``).

Timestep: fixed at ``run_dt_safety`` x the critical step of YADE's
GlobalStiffnessTimeStepper on the settled bed (``dt_safety`` is the fresh bed's
settling margin and keys the settled beds). The stepper's estimate is
1.41044 sqrt(m/k) per body and degree of freedom (set by the rotation of the
smallest ballast clumps; lib/runner.critical_step_s writes its rule out). It
does not fall under the load, and the measured stable limit on the default beds
is ~2 x the estimate (docs/performance.md: stable at 1.8 x, a particle escaped at
2.2 x), of which the default 1.2 is 0.55-0.67; the run stops
(exit 3) if its fixed step reaches that limit over the estimate re-made during the run
(lib/runner.check_step, every 2000 steps)
(contact dashpots lower it: see Damping). For
what the study reads (up to 5 kHz) omega dt <= 2 pi 5000 x 1.97e-5 = 0.62 on the
16 cm bed: a central-difference period error of (omega dt)^2 / 24 <= 1.6 %. The
sleeper's lowest point in that cycle shows no trend with dt, only the spread of
another path of the same chaotic bed: 12.88 / 12.72 / 12.83 mm (8 cm) and
9.27 / 9.08 / 9.10 mm (24 cm) at 1.2 / 1.5 / 1.8 x; 21.3 / 22.0 / 20.9 / 22.9 /
21.2 / 22.2 mm (16 cm) at 0.63 / 0.9 / 1.0 / 1.2 / 1.5 / 1.8 x.

Damping: as in the paper's PFC model (Table 3, dp_nratio = dp_sratio = 0.5),
the contacts are damped viscously at ``contact_damping`` of critical and there
is no local damping (``local_damping=0``). YADE has no contact law with both a
dashpot and a rolling limit, which gives the plane ballast its strength, so
the dashpots ride on ghost disks beside the CohFrict contacts
(lib/contact_damping.py); they cut the stable step, each body by its own
damped estimate (lib/runner.critical_step_s). What the other ways gave:
docs/track.md, Damping.

The asphalt layer: the beds settle with its quasi-static modulus (the specimen's 88 MPa), which the
baseline keeps. ``asphalt_modulus="dynamic"`` switches it to its modulus under the train, the bed
calibration's ``asphalt_dynamic_modulus_Pa`` (a cited |E*| at 15 degC, 10 Hz: calibration/bed/README.md),
keeping every contact force (lib/asphalt_dynamic.py); the stiff bonded layer then sets the stable step
(``asphalt_stable_dt_s``), ~5x shorter: that cost keeps it out of the baseline for now (docs/track.md).

Switch (issue 6, off in the paper's baseline): ``ballast_viscous_damping`` > 0
gives every ballast contact a viscous normal dashpot at that fraction of
critical damping (lib/bed_switches.py ``set_ballast_viscous_damping``: YADE's
FrictViscoPM law on the ballast, the contacts re-formed on the settled bed),
the mechanism the paper's PFC model has and the CohFrict baseline lacks; that
law has no moment, so the switch also takes the ballast's rolling resistance
away (docs/track.md); its dashpots come on top of the ghosts'.

Run:   yade -n -x yade_scripts/track.py [name=value ...]
Writes results/<experiment>/<run>/{series.csv, params.json, summary.json, track.png}.
"""
import math
import os
import sys
import time

# yade -x runs the script with sys.argv[0] = its path (__file__ is yade's own).
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(sys.argv[0]))))

from lib.params import BOOKKEEPING  # noqa: E402 (needs the sys.path line above)

readParamsFromTable(
    noTableOk=True,
    resolution="default",  # smoke | default | paper (see lib/bed.py)
    seed=1,  # ballast shapes, sizes and placement
    asphalt_thickness_m=0.16,  # asphalt graded gravel layer (paper: 0.08, 0.16, 0.24)
    load="eq2",  # "eq2" or a load file (see loads/README.md)
    f0_kN=60.0,  # Eq. 2 half-peak force (paper: 60 kN, peak 120 kN)
    frequency_hz=10.0,  # Eq. 2 frequency (paper: 10 Hz)
    cycles=3,  # Eq. 2 cycles (paper: 3)
    eq2_rest_s=0.1,  # Eq. 2 runs: unloaded this long after the last cycle, so that the bed comes back and its permanent settlement is read at rest
    load_start_s="peak",  # load file: where the applied window starts (s), or "peak": just before the largest load
    load_window_s=0.25,  # load file: length of the applied window (s)
    load_length_m=1.0,  # sleeper length the load is spread over (paper's unit thickness)
    sample_period_s=1e-4,  # monitoring period (1e-4 s: spectrum to 5 kHz)
    monitor_radius_m=0.08,  # measurement circles
    boundary="viscous_spring",  # "viscous_spring": dashpots and springs on the outer row (lib/boundary.py); "bands": the bed's absorbing bands
    local_damping=0.0,  # Cundall damping (the paper's model has none: its contacts are damped)
    contact_damping=0.5,  # dashpots beside the ballast's and sleepers' contacts, fraction of critical (Table 3: 0.5; lib/contact_damping.py)
    asphalt_modulus="quasi_static",  # "quasi_static": the layer as settled (the specimen's 88 MPa); "dynamic": at the bed calibration's asphalt_dynamic_modulus_Pa (lib/asphalt_dynamic.py)
    ballast_viscous_damping=0.0,  # switch (issue 6), off in the baseline: ballast contact dashpots, fraction of critical
    settle_unbalanced=0.01,  # the loose deposit settles below this unbalanced-force ratio ... (and a run's friction change)
    settle_velocity_m_s=1e-3,  # ... the bed is at rest once every sleeper and 99 % of the ballast stones are slower than this
    settle_max_steps=400000,
    dt_safety=0.7,  # timestep / critical timestep while a fresh bed settles (it keys the settled beds)
    run_dt_safety=1.2,  # timestep / critical timestep under the load (the docstring says why 1.2)
    check_stable_dt=True,  # refuse a timestep at or above its stable limit (False: only for the blow-up guards' tests)
    bed_calibration="calibration/bed/parameters.json",
    asphalt_calibration="calibration/bed/asphalt_layer_parameters.json",  # the bond model the shipped beds were settled with
    calibration_overrides={},  # {name: value} on top of the bed calibration file
    ballast_friction=0.0,  # knob (lib/knobs.py): the ballast's contact friction; 0 = the bed calibration's
    observations="",  # '' | 'grainlearning': also write <run>_sim.txt / _param.txt on Table 4's time grid
    obs_dir="",  # folder for the observation files (observations='grainlearning')
    cache_dir="results/cache",  # settled beds
    results_dir="results",
    experiment="track",  # results/<experiment>/<run>
    run_name="",  # default: the batch description, else <resolution>-t<cm>-<load>-seed<seed>
    **BOOKKEEPING,  # yade-batch / GrainLearning bookkeeping columns (lib/params.py)
)
from yade.params import table

import numpy as np
import pandas as pd

from analysis import track as track_analysis
from analysis.figures import track_figure
from lib import asphalt_dynamic, ballast_column, bed, bed_switches, boundary, contact_damping, monitors
from lib import params as lp
from lib import knobs, observations, planar_rotation, results, runner
from lib.batch import slots
from calibration.track import table4
from loads import eq2
from loads.fileformat import LoadFileError, read_load_history


RAMP_S = 0.005


def window_start(time_s, force_kN, start, window_s):
    """Start (s) of the applied window: a number, or "peak": the last quiet moment (|F| <= 10 % of
    the peak) before the largest load, so that the window opens on a nearly unloaded sleeper."""
    if start != "peak":
        return float(start)
    k = int(np.argmin(force_kN))
    quiet = np.flatnonzero(np.abs(force_kN[:k + 1]) <= 0.1 * abs(force_kN[k]))
    return float(time_s[quiet[-1]] if quiet.size else max(0.0, time_s[k] - 0.5 * window_s))


def validate(p):
    lp.choice(p, "resolution", tuple(bed.RESOLUTIONS))
    lp.integer(p, "seed", minimum=0)
    lp.integer(p, "cycles", minimum=1)
    lp.integer(p, "settle_max_steps", minimum=1)
    lp.positive(p, "asphalt_thickness_m", "f0_kN", "frequency_hz", "load_window_s", "load_length_m",
                "sample_period_s", "monitor_radius_m", "settle_unbalanced", "settle_velocity_m_s", "dt_safety", "run_dt_safety")
    lp.stable_step(p, "dt_safety", lp.STEPPER_SAFETY_MAX, "YADE's stepper's safety coefficient")
    # the run's step is cut below by the bodies' damped estimate (lib/runner.critical_step_s): the undamped limit holds
    lp.stable_step(p, "run_dt_safety", lp.central_difference_limit(), "the stable limit measured on the beds, ~2 x the stepper's critical step; lib/params.central_difference_limit")
    lp.non_negative(p, "local_damping", "eq2_rest_s")
    lp.choice(p, "boundary", boundary.BOUNDARY_KINDS)
    lp.switch_in_range(p, "ballast_viscous_damping")
    lp.require(0 <= p["contact_damping"] <= 1, "contact_damping", f"must be within [0, 1] of critical, got {p['contact_damping']}")
    lp.require(p["load_start_s"] == "peak" or (isinstance(p["load_start_s"], (int, float)) and p["load_start_s"] >= 0),
               "load_start_s", f"must be 'peak' or a time >= 0 s, got {p['load_start_s']!r}")
    lp.require(p["local_damping"] < 1, "local_damping", f"must be < 1, got {p['local_damping']}")
    lp.require(p["asphalt_thickness_m"] <= 0.5, "asphalt_thickness_m", f"must be <= 0.5 m, got {p['asphalt_thickness_m']}")
    lp.require(isinstance(p["load"], str) and p["load"], "load",
               f"must be 'eq2' or a load file's path, got {p['load']!r}")
    if p["load"] == "eq2":
        history = eq2.eq2_history(duration_s=p["cycles"] / p["frequency_hz"], sample_rate_Hz=max(5000.0, 50 * p["frequency_hz"]),
                                  f0_kN=p["f0_kN"], frequency_Hz=p["frequency_hz"])
        t, f = history.time_s, history.force_kN
    else:
        path = p["load"] if os.path.isabs(p["load"]) else os.path.join(results.repo_root(), p["load"])
        try:
            history = read_load_history(path)
        except LoadFileError as exc:
            raise lp.ParameterError(f"load: {exc}")
        start = window_start(history.time_s, history.force_kN, p["load_start_s"], p["load_window_s"])
        keep = (history.time_s >= start) & (history.time_s <= start + p["load_window_s"])
        lp.require(keep.sum() >= 2, "load_window_s", f"the window [{start}, {start + p['load_window_s']}] s "
                   f"holds fewer than 2 samples of {p['load']}")
        t, f = history.time_s[keep] - history.time_s[keep][0], history.force_kN[keep]
        # ramp in over RAMP_S, so that the bed is not struck by a step at the window's start
        f = f * np.clip(t / RAMP_S, 0.0, 1.0)
    observations.check(p["observations"], p["obs_dir"])
    if p["observations"]:  # the observations are the run's own record: it must span Table 4's three cycles
        grid_end = float(table4.time_grid()[-1])
        lp.require(float(t[-1]) >= grid_end - 1e-12, "cycles" if p["load"] == "eq2" else "load_window_s",
                   f"the load lasts {float(t[-1]):.4g} s, shorter than the {grid_end:g} s of Table 4's reference "
                   f"the observations are written on")
    bed_cal = lp.load_calibration(p["bed_calibration"], "bed_calibration", results.repo_root(),
                                  p["calibration_overrides"])
    bed_cal = lp.bed_knob(p, bed_cal)
    bed.check_calibration(bed_cal)
    lp.choice(p, "asphalt_modulus", asphalt_dynamic.MODULUS_KINDS)
    if p["asphalt_modulus"] == "dynamic":
        asphalt_dynamic.check(bed_cal)
    asphalt_cal = lp.load_calibration(p["asphalt_calibration"], "asphalt_calibration", results.repo_root())
    return (t, f, history.metadata), bed_cal, asphalt_cal


try:
    p = lp.collect(table, sys.argv[1:])
    (load_t, load_kN, load_meta), bed_cal, asphalt_cal = validate(p)
except lp.ParameterError as exc:
    print(f"track: bad parameter: {exc}", file=sys.stderr)
    sys.exit(2)

load_label = "eq2" if p["load"] == "eq2" else os.path.splitext(os.path.basename(p["load"]))[0]
run_name = lp.run_name(p["run_name"], O.tags,
                       f"{p['resolution']}-t{round(100 * p['asphalt_thickness_m'])}cm-{load_label}-seed{p['seed']}")
lp.output_or_exit("track", p["results_dir"], p["experiment"], run_name)  # before any simulation
# one of make study's shared slots (lib/batch/slots.py; no pool outside make study: at once)
slots.hold(f"track {run_name}")
wall_start = time.time()
try:
    model = bed.build(p, bed_cal, asphalt_cal, np.random.default_rng(p["seed"]), p["cache_dir"])
except RuntimeError as exc:
    print(f"track: bed preparation failed: {exc}", file=sys.stderr)
    sys.exit(3)
build_time = time.time() - wall_start
bed.integrator().damping = p["local_damping"]
bed.set_absorbing(p["boundary"] == "bands")  # the viscous-spring boundary replaces the bands
# clumps turn about z only, with their moment about z (YADE used a principal moment of the clump's
# own frame, in the plane for ~40 % of them); the stepper's critical step follows (lib/planar_rotation.py)
critical_dt = planar_rotation.prepare_run(p["run_dt_safety"])
run_dt = O.dt
# then the asphalt layer at its 10 Hz modulus, the forces kept (lib/asphalt_dynamic.py). Its bonded lattice
# has no margin over the stepper's estimate: it gets its own limit, set before any step at the new stiffness
asphalt_record, asphalt_dt, run_cal = {"modulus": "quasi_static"}, math.inf, bed_cal  # run_cal: the layers' moduli now
if p["asphalt_modulus"] == "dynamic":
    asphalt_record = dict(asphalt_dynamic.set_asphalt_dynamic_modulus(model, bed_cal[asphalt_dynamic.DYNAMIC_KEY]),
                          modulus="dynamic")
    asphalt_dt, run_cal = asphalt_dynamic.stable_step_s(model), asphalt_dynamic.run_calibration(bed_cal)
    bed.fix_timestep(min(run_dt, asphalt_dt))
# Fastened rails hold every sleeper's pitch: in the longitudinal section a sleeper turns only as far
# as the rail bends between its neighbours and its pads compress unevenly, far stiffer than the
# ballast under it. So the sleepers' in-plane rotation is held; they move freely up, down and along.
for i in model["ids"]["sleepers"]:
    O.bodies[i].state.blockedDOFs = "zXYZ"

sleeper_id = model["middle_sleeper"]
slice_factor = model["thickness_m"] / p["load_length_m"]  # whole-load kN -> slice N is 1e3 * this
# A fixed dt (the stepper's, run_dt_safety x its critical step), so that the monitors sample at an
# even period: the spectrum needs it. The critical step does not fall under the load (docstring).
viscous = bed_switches.set_ballast_viscous_damping(model, p["ballast_viscous_damping"])
dashpots = contact_damping.set_contact_dashpots(model, p["contact_damping"])
O.step()  # the dashpots' contacts form
# the contacts' dashpots cut the stable step, a body's the more the more damped contacts it has
# (lib/runner.critical_step_s): the step is cut by the bodies' own estimate
damped = set(model["ids"]["ballast"]) | set(model["ids"]["sleepers"])  # the bodies with dashpots
step_ratio = runner.critical_step_s(bodies=damped) / runner.critical_step_s(damped=False, bodies=damped)
# the stepper, still on in the baseline, may have moved dt in that step: the baseline keeps its value
ballast_dt = run_dt if p["asphalt_modulus"] == "dynamic" else O.dt
bed.fix_timestep(min(ballast_dt * step_ratio, asphalt_dt))
boundary_record = {"kind": "bands"}
if p["boundary"] == "viscous_spring":
    # the walls' springs carry the bed's weight: it sags onto them and comes to rest before the monitors start
    boundary_record = dict(boundary.set_viscous_spring_boundary(model, run_cal), kind="viscous_spring")
    y_before, first = O.bodies[sleeper_id].state.pos[1], O.iter
    free, (lower, upper) = runner.free_bodies(), runner.bed_region(model)

    def at_rest_and_whole():
        runner.check_region(free, lower, upper)  # a blow-up stops here, not at the settling's step budget
        return settler.at_rest()
    try:
        runner.check_step(lp.central_difference_limit())  # the run's own first check, before the settling
        settler = bed.Settler(p, model)
        settler.run("boundary", at_rest_and_whole)
    except runner.BlowUp as exc:
        print(f"track: simulation failed while the bed came to rest on its boundary: {exc}", file=sys.stderr)
        sys.exit(3)
    except RuntimeError as exc:
        print(f"track: the bed did not come to rest on its boundary: {exc}", file=sys.stderr)
        sys.exit(3)
    boundary_record.update(settle_steps=O.iter - first, sleeper_sag_mm=1e3 * (y_before - O.bodies[sleeper_id].state.pos[1]))
regions = monitors.track_regions(model, p["monitor_radius_m"])
# the ballast column under the loaded sleeper before the load: compaction against flow (lib/ballast_column.py)
column_before = ballast_column.measure(model, sleeper_id)
sample_steps = max(1, int(p["sample_period_s"] / O.dt + 1e-9))  # never longer than asked: the spectrum's reach
load_end = float(load_t[-1])
duration = load_end + (p["eq2_rest_s"] if p["load"] == "eq2" else 0.0)  # applied_kN is 0 after the load
t0 = O.time


def applied_kN(t):
    return float(np.interp(t, load_t, load_kN, left=load_kN[0], right=0.0))


def sample():
    now = O.time - t0
    # hold the load of the coming period at its mid-point value
    O.forces.setPermF(sleeper_id, (0, 1e3 * slice_factor * applied_kN(now + 0.5 * sample_steps * O.dt), 0))
    row = {"time_s": now, "iteration": O.iter, "load_kN": applied_kN(now)}
    row.update(monitors.sample_regions(regions))
    return row


def finished(rows):
    return rows[-1]["time_s"] >= duration


def progress_of(row):
    return (f"t {row['time_s']:.4f} s, load {row['load_kN']:.1f} kN, sleeper "
            f"{row['sleeper_displacement_mm']:.3f} mm", row["time_s"] / duration)


loop_start = time.time()
try:
    rows = runner.run_sampled(
        sample, finished, sample_steps, max_steps=O.iter + int(2 * duration / O.dt) + 1000,
        progress=runner.Progress("track"), progress_of=progress_of,
        region=(*runner.bed_region(model), runner.free_bodies()), step_limit=lp.central_difference_limit())
except runner.BlowUp as exc:
    print(f"track: simulation failed: {exc}", file=sys.stderr)
    sys.exit(3)
loop_time = time.time() - loop_start
O.forces.setPermF(sleeper_id, (0, 0, 0))

series = monitors.with_accelerations(pd.DataFrame(rows), monitors.LAYERS)
try:
    column = track_analysis.column_settlement(
        column_before, ballast_column.measure(model, sleeper_id, follow=column_before["stones"]))
except (ValueError, track_analysis.AnalysisInputError) as exc:
    print(f"track: the ballast column under the sleeper cannot be read after the load: {exc}", file=sys.stderr)
    sys.exit(3)
summary = {
    "experiment": p["experiment"], "run": run_name, "resolution": p["resolution"], "seed": p["seed"],
    "asphalt_thickness_m": p["asphalt_thickness_m"], "asphalt_thickness_cm": round(100 * p["asphalt_thickness_m"], 3),
    "load": p["load"], "load_data_kind": load_meta.get("data_kind", "eq2" if p["load"] == "eq2" else "unknown"),
    "speed_kmh": float(load_meta["speed_kmh"]) if "speed_kmh" in load_meta else None,
    "peak_load_kN": float(np.min(load_kN)), "load_length_m": p["load_length_m"],
    # the layers' figures over the load (the rest after it is for the settlement alone)
    "layers": track_analysis.layer_summary(series[series["time_s"] <= load_end + 1e-9], monitors.LAYERS,
                                           frequency_hz=p["frequency_hz"] if p["load"] == "eq2" else None),
    "load_end_s": load_end, "rest_s": duration - load_end,
    "monitor_radius_m": p["monitor_radius_m"],
    "monitor_radii_m": {k: v["radius_m"] for k, v in regions.items() if "radius_m" in v},
    "monitor_centres_y_m": {k: float(v["centre"][1]) for k, v in regions.items() if "centre" in v},
    "layer_spans_m": {k: v["span_m"] for k, v in regions.items() if "span_m" in v},
    "monitor_particles": {k: len(v["ids"]) for k, v in regions.items()},
    "n_ballast": model["n_ballast"], "n_asphalt": model["n_asphalt"], "n_subgrade": model["n_subgrade"],
    "n_sleepers": model["n_sleepers"], "thickness_m": model["thickness_m"], "settled_from_cache": model["from_cache"],
    "ballast_viscous_damping": viscous, "contact_damping": dashpots, "asphalt_modulus": asphalt_record, "local_damping": p["local_damping"],
    "boundary": boundary_record,
    "ballast_column": column,  # the loaded sleeper's column: its shortening as compaction and flow (analysis/track.py)
    # run_dt_safety x the stepper's critical step x the dashpots' cut of it (lib/runner.critical_step_s)
    "dashpot_step_ratio": step_ratio, "asphalt_stable_dt_s": asphalt_dt if math.isfinite(asphalt_dt) else None,
    "dt_s": O.dt, "dt_over_critical": p["run_dt_safety"], "critical_dt_s": critical_dt,
    "sample_period_s": sample_steps * O.dt,
    "steps": int(rows[-1]["iteration"] - rows[0]["iteration"]), "build_time_s": build_time, "loop_time_s": loop_time,
    "wall_time_s": time.time() - wall_start,
    "particle_steps_per_s": (model["n_ballast"] + model["n_asphalt"] + model["n_subgrade"] + model["n_sleepers"])
    * (rows[-1]["iteration"] - rows[0]["iteration"]) / loop_time,
}
if p["load"] != "eq2":
    summary["ballast_spectrum"] = track_analysis.ballast_spectrum_peak(series)
with results.RunFolder(p["results_dir"], p["experiment"], run_name) as out:
    out.write_series(series)
    out.write_params({"parameters": p, "bed_calibration": bed_cal, "asphalt_calibration": asphalt_cal,
                      "load_metadata": load_meta,
                      "derived": {k: v for k, v in model.items() if k not in ("ids",)},
                      "provenance": results.provenance()})
    out.write_summary(summary)
    track_figure(series, monitors.LAYERS, out.file("track.png"), title=f"{p['experiment']} {run_name}")
    if p["observations"]:  # last in the folder: a failure here leaves no results either
        observations.write_or_exit(
            "track", p["obs_dir"], run_name, "time_s",
            observations.reference_rows(table4.reference_curves(), "time_s", table4.reference_columns(),
                                        table4.CALIBRATION_FLOOR_FRACTION)["time_s"],
            {column: (series["time_s"], series[f"{layer}_velocity_m_s"])
             for layer, column in zip(table4.TABLE4, table4.reference_columns())},
            {name: p[name] for name in knobs.KNOBS["track"]})
sl = summary["layers"]["sleeper"]
print(f"track: sleeper peak displacement {sl['peak_displacement_mm']:.3f} mm, peak velocity {sl['peak_velocity_m_s']:.3g} m/s; "
      f"{summary['steps']} steps in {summary['wall_time_s']:.1f} s -> {out.final}")
