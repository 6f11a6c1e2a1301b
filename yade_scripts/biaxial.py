# -*- encoding=utf-8 -*-
"""Plane biaxial test of the bed's ballast alone (issue 25, item 3).

A rectangular plane sample of the bed's ballast clumps (lib/biaxial.py: the bed's
shapes, Table 2 gradation, contact law and calibrated parameters, out-of-plane
thickness t) is consolidated isotropically to ``confining_kPa`` between four
rigid frictionless walls, then compressed axially by the platens at a constant
strain rate while the two lateral walls are servo-controlled to hold sigma3. A
wall's stress is its force over (its length x t). Recorded to
``max_axial_strain``: series.csv (axial, lateral and volumetric strain, sigma1 and
sigma3 per wall and mean, the mobilised friction angle, coordination,
unbalanced force) and summary.json (peak friction angle, angle at 10 % axial
strain, dilatancy angle of the largest dilation rate: analysis/biaxial.py).

Rate: the strain rate is set from the inertial number of the shearing,
I = strain_rate * d50 * sqrt(rho / sigma3) = ``inertial_number`` (<= 1e-3:
quasi-static; d50 the sample's area median size, rho the bed's particle density),
unless ``strain_rate`` > 0 gives it; the summary reports I. No gravity (the
sample's weight would rival the lowest confinement). Local (Cundall) damping
``local_damping`` (default 0.05, small) while shearing; 0.3 while the loose
pile is consolidated.

Rolling resistance (``rolling_resistance`` eta; 0 = none; -1, the default, takes the
bed calibration's ``ballast_rolling_resistance``, 0 where the file has none): YADE's
CohFrictMat etaRoll with the moment law on every contact, the bending moment
limited to eta * min(R1, R2) * |Fn| (R the member disks' radii), rolling
stiffness kr = alphaKr * ks * R1 * R2, alphaKr = ``rolling_stiffness`` (-1: the
calibration's ``ballast_rolling_stiffness_ratio``, else YADE's 2); lib/biaxial.py.
Off while the loose pile is consolidated, like the friction.

Run:   yade -n -x yade_scripts/biaxial.py [name=value ...]
Batch: make biaxial (yade_scripts/biaxial.table: 10, 30, 90 kPa)
Writes results/<experiment>/<run>/{series.csv, params.json, summary.json}.
"""
import json
import os
import sys
import time

# yade -x runs the script with sys.argv[0] = its path (__file__ is yade's own).
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(sys.argv[0]))))

from lib.params import BOOKKEEPING  # noqa: E402 (needs the sys.path line above)

readParamsFromTable(
    noTableOk=True,
    resolution="default",  # smoke (~80 clumps) | default (~400 clumps): the sample's width, lib/biaxial.py
    seed=1,  # shapes, sizes and deposition
    confining_kPa=30.0,  # sigma3, held by the lateral walls
    rolling_resistance=-1.0,  # etaRoll (-): moment <= eta * R * |Fn|; 0 = no moment law; -1 = the bed calibration's (0 if none)
    rolling_stiffness=-1.0,  # alphaKr (-): kr = alphaKr * ks * R1 * R2; -1 = the bed calibration's (else YADE's 2)
    max_axial_strain=0.15,  # shear until this axial strain
    inertial_number=5e-4,  # sets the strain rate: I = strain_rate * d50 * sqrt(rho / sigma3)
    strain_rate=0.0,  # 1/s; > 0 replaces the rate from inertial_number
    sample_strain=5e-4,  # axial strain between samples in series.csv
    aspect_ratio=2.0,  # height / width of the consolidated sample (about)
    n_shapes=5,  # distinct outlines, as in the bed
    local_damping=0.05,  # Cundall non-viscous damping while shearing (small)
    consolidation_friction=0.1,  # ballast friction while the loose pile is consolidated (the bed's deposition friction)
    consolidation_damping=0.3,  # local damping while the loose pile is consolidated
    consolidation_strain_rate=0.05,  # the walls' top speed over the sample size while consolidating (1/s; at 0.5 the walls set the 10 kPa default sample boiling: no equilibrium in 400k steps)
    consolidation_unbalanced=0.01,  # consolidation ends below this unbalanced-force ratio ...
    stress_tolerance=0.01,  # ... with every wall within this fraction of sigma3
    consolidation_sample_steps=200,  # steps between the consolidation's checks
    consolidation_max_steps=400000,  # per consolidation stage
    servo_gain=0.3,  # share of a wall's force error removed per servo update (against its contacts' stiffness)
    servo_integral_gain=0.02,  # integral gain of the servo (per update; lib/biaxial.WallServo)
    servo_every=1,  # steps between servo updates
    dt_safety=0.7,  # timestep / critical timestep (GlobalStiffnessTimeStepper)
    check_stable_dt=True,  # refuse a timestep at or above its stable limit (False: only for the blow-up guards' tests)
    bed_calibration="calibration/bed/parameters.json",
    calibration_overrides={},  # {name: value} on top of the bed calibration file
    experiment="biaxial",  # results/<experiment>/<run>
    results_dir="results",
    run_name="",  # default: the batch description, else <resolution>-<kPa>kPa-rr<eta>-seed<seed>
    **BOOKKEEPING,  # yade-batch / GrainLearning bookkeeping columns (lib/params.py)
)
from yade.params import table

import numpy as np
import pandas as pd

from analysis import biaxial as ab
from lib import bed
from lib import biaxial as bx
from lib import params as lp
from lib import results, runner
from lib.batch import slots


def validate(p):
    lp.choice(p, "resolution", tuple(bx.RESOLUTIONS))
    lp.integer(p, "seed", minimum=0)
    lp.integer(p, "n_shapes", minimum=1)
    lp.integer(p, "servo_every", "consolidation_sample_steps", "consolidation_max_steps", minimum=1)
    lp.positive(p, "confining_kPa", "max_axial_strain", "inertial_number", "sample_strain", "aspect_ratio",
                "consolidation_strain_rate", "consolidation_unbalanced", "stress_tolerance", "dt_safety",
                "servo_gain")
    lp.stable_step(p, "dt_safety", lp.STEPPER_SAFETY_MAX, "YADE's stepper's safety coefficient")
    lp.non_negative(p, "servo_integral_gain", "strain_rate", "local_damping", "consolidation_damping",
                    "consolidation_friction")
    for name in ("rolling_resistance", "rolling_stiffness"):
        lp.require(isinstance(p[name], (int, float)) and not isinstance(p[name], bool), name,
                   f"must be a number, got {p[name]!r}")
    lp.require(p["rolling_stiffness"] == -1 or p["rolling_stiffness"] > 0, "rolling_stiffness",
               f"must be > 0, or -1 (the bed calibration's), got {p['rolling_stiffness']}")
    lp.require(p["confining_kPa"] <= 1000, "confining_kPa", f"must be <= 1000 kPa, got {p['confining_kPa']}")
    lp.require(0.1 + 0.5 * ab.AT_STRAIN_WINDOW <= p["max_axial_strain"] <= 0.4, "max_axial_strain",
               f"must lie in [{0.1 + 0.5 * ab.AT_STRAIN_WINDOW:g}, 0.4] (the summary's angle at 10 %), "
               f"got {p['max_axial_strain']}")
    lp.require(p["inertial_number"] <= 1e-2, "inertial_number",
               f"must be <= 1e-2 (1e-3 and below is quasi-static), got {p['inertial_number']}")
    lp.require(p["rolling_resistance"] == -1 or 0 <= p["rolling_resistance"] <= 1.0, "rolling_resistance",
               f"must lie in [0, 1] (eta * R is the moment's lever arm), or be -1 (the bed calibration's), "
               f"got {p['rolling_resistance']}")
    lp.require(p["servo_gain"] <= 1.0, "servo_gain", f"must lie in (0, 1], got {p['servo_gain']}")
    for name in ("local_damping", "consolidation_damping"):
        lp.require(p[name] < 1, name, f"must be < 1, got {p[name]}")
    lp.require(1.0 <= p["aspect_ratio"] <= 4.0, "aspect_ratio", f"must lie in [1, 4], got {p['aspect_ratio']}")
    lp.require(isinstance(p["experiment"], str) and p["experiment"] and "/" not in p["experiment"]
               and not p["experiment"].startswith("."), "experiment", f"must be a folder name, got {p['experiment']!r}")
    bed_cal = lp.load_calibration(p["bed_calibration"], "bed_calibration", results.repo_root(),
                                  p["calibration_overrides"])
    bed.check_calibration(bed_cal)
    lp.require(p["consolidation_friction"] <= bed_cal["ballast_friction"], "consolidation_friction",
               f"must not exceed the calibrated ballast friction {bed_cal['ballast_friction']}, "
               f"got {p['consolidation_friction']}")
    return bed_cal


def rolling_law(p, bed_cal):
    """(eta, alphaKr, where from): the parameters', or the bed calibration's where they are -1."""
    from_file = p["rolling_resistance"] == -1
    eta = float(bed_cal.get("ballast_rolling_resistance", 0.0)) if from_file else float(p["rolling_resistance"])
    lp.require(0 <= eta <= 1.0, "bed_calibration:ballast_rolling_resistance", f"must lie in [0, 1], got {eta}")
    alpha = (float(bed_cal.get("ballast_rolling_stiffness_ratio", 2.0)) if p["rolling_stiffness"] == -1
             else float(p["rolling_stiffness"]))
    lp.require(alpha > 0 or eta == 0, "bed_calibration:ballast_rolling_stiffness_ratio", f"must be > 0, got {alpha}")
    return eta, alpha, "bed calibration" if from_file else "parameter"


try:
    p = lp.collect(table, sys.argv[1:])
    bed_cal = validate(p)
    eta, alpha_kr, rolling_source = rolling_law(p, bed_cal)
except lp.ParameterError as exc:
    print(f"biaxial: bad parameter: {exc}", file=sys.stderr)
    sys.exit(2)

run_name = lp.run_name(p["run_name"], O.tags,
                       f"{p['resolution']}-{p['confining_kPa']:g}kPa-rr{eta:g}-seed{p['seed']}")
lp.output_or_exit("biaxial", p["results_dir"], p["experiment"], run_name)  # before any simulation
# one of make study's shared slots (lib/batch/slots.py; no pool outside make study: at once)
slots.hold(f"biaxial {run_name}")
wall_start = time.time()
sigma3 = p["confining_kPa"] * 1e3
model = bx.build(p, bed_cal, np.random.default_rng(p["seed"]), (eta, alpha_kr))
try:
    consolidation = bx.consolidate(model, sigma3, p, progress=runner.Progress("biaxial"))
except runner.BlowUp as exc:
    print(f"biaxial: consolidation failed: {exc}", file=sys.stderr)
    sys.exit(3)
consolidation_time = time.time() - wall_start

rho = model["particle_density_kg_m3"]
strain_rate = p["strain_rate"] or ab.strain_rate_for(p["inertial_number"], model["d50_m"], rho, sigma3)
inertial = ab.inertial_number(strain_rate, model["d50_m"], rho, sigma3)
width0, height0 = bx.dimensions(model)
area0 = width0 * height0
walls = {name: O.bodies[i] for name, i in model["walls"].items()}
speed = 0.5 * strain_rate * height0  # each platen, towards the other
walls["top"].state.vel = (0, -speed, 0)
walls["bottom"].state.vel = (0, speed, 0)
# the lateral walls follow the dilation (up to ~ the axial rate x width), capped well above it
servo = bx.WallServo(model, sigma3, bx.LATERAL, p["servo_gain"], p["servo_every"], 20 * strain_rate * width0,
                     p["servo_integral_gain"])
servo.attach()
coordination0 = bx.ballast_coordination(model)


def sample():
    width, height = bx.dimensions(model)
    forces = bx.wall_forces(model)
    s = {k: v / 1e3 for k, v in bx.wall_stresses(model, forces).items()}
    s1, s3 = 0.5 * (s["top"] + s["bottom"]), 0.5 * (s["left"] + s["right"])
    return {"time_s": O.time, "iteration": O.iter,
            "axial_strain": (height0 - height) / height0, "lateral_strain": (width0 - width) / width0,
            "volumetric_strain": 1.0 - width * height / area0,
            "sigma1_kPa": s1, "sigma3_kPa": s3, "deviator_kPa": s1 - s3,
            "sigma1_top_kPa": s["top"], "sigma1_bottom_kPa": s["bottom"],
            "sigma3_left_kPa": s["left"], "sigma3_right_kPa": s["right"],
            "friction_angle_deg": ab.friction_angle_deg(s1, s3) if s3 > 0 and s1 + s3 > 0 else float("nan"),
            "force_left_N": forces["left"], "force_right_N": forces["right"],
            "force_bottom_N": forces["bottom"], "force_top_N": forces["top"],
            "width_m": width, "height_m": height,
            "coordination": bx.ballast_coordination(model), "unbalanced": bx.unbalanced_force()}


def finished(rows):
    return rows[-1]["axial_strain"] >= p["max_axial_strain"]


def progress_of(row):
    return (f"axial strain {row['axial_strain']:.4f} sigma1 {row['sigma1_kPa']:.1f} kPa "
            f"sigma3 {row['sigma3_kPa']:.1f} kPa phi {row['friction_angle_deg']:.1f} deg",
            min(1.0, row["axial_strain"] / p["max_axial_strain"]))


def sample_steps():
    return max(1, int(round(p["sample_strain"] / (strain_rate * O.dt))))


loop_start = time.time()
steps_start = O.iter
margin = 0.5 * height0
total_mass = sum(O.bodies[c].state.mass for c in model["clumps"])
try:
    rows = runner.run_sampled(
        sample, finished, sample_steps,
        max_steps=O.iter + int(3 * p["max_axial_strain"] / (strain_rate * O.dt)) + 1000,
        progress=runner.Progress("biaxial"), progress_of=progress_of,
        region=((-margin, -margin), (width0 + margin, height0 + margin), [O.bodies[c] for c in model["clumps"]]),
        kinetic_limit_J=1e3 * total_mass * max(speed, 1e-6) ** 2, step_limit=lp.STEPPER_SAFETY_MAX)
except runner.BlowUp as exc:
    print(f"biaxial: simulation failed: {exc}", file=sys.stderr)
    sys.exit(3)
loop_time = time.time() - loop_start
shear_steps = O.iter - steps_start

series = pd.DataFrame(rows)
try:
    angles = ab.angles(series["axial_strain"], series["friction_angle_deg"], series["volumetric_strain"])
except ab.AnalysisInputError as exc:
    print(f"biaxial: the record cannot be analysed: {exc}", file=sys.stderr)
    sys.exit(3)
held = series[series["axial_strain"] > 0.01]
sigma3_error = (held[["sigma3_left_kPa", "sigma3_right_kPa"]] / p["confining_kPa"] - 1).abs()
n_bodies = model["n_clumps"]
summary = {
    "experiment": p["experiment"], "run": run_name, "resolution": p["resolution"], "seed": p["seed"],
    "confining_kPa": p["confining_kPa"], "rolling_resistance": eta, "rolling_resistance_from": rolling_source,
    "rolling_stiffness_alpha_kr": alpha_kr if eta > 0 else 0.0,
    **angles,
    "deviator_peak_kPa": float(series["deviator_kPa"].max()),
    "friction_angle_end_deg": float(series["friction_angle_deg"].iloc[-1]),
    "volumetric_strain_end": float(series["volumetric_strain"].iloc[-1]),
    "strain_rate_1_s": strain_rate, "inertial_number": inertial,
    "d50_m": model["d50_m"], "particle_density_kg_m3": rho, "thickness_m": model["thickness_m"],
    "local_damping": p["local_damping"],
    # how well the lateral walls held sigma3 past 1 % axial strain, each wall's stress against the target
    "sigma3_error_median": float(np.median(sigma3_error.to_numpy())),
    "sigma3_error_p95": float(np.percentile(sigma3_error.to_numpy(), 95)),
    "n_clumps": model["n_clumps"], "n_disks": model["n_disks"], "n_clumps_drawn": model["n_drawn"],
    "width_m": width0, "height_m": height0, "solid_fraction": model["solid_area_m2"] / area0,
    "pile_solid_fraction": model["pile_solid_fraction"],
    "coordination_start": coordination0, "coordination_end": float(series["coordination"].iloc[-1]),
    "contacts_end": sum(1 for i in O.interactions if i.isReal),
    "consolidation": consolidation,
    "dt_s": O.dt, "dt_over_critical": p["dt_safety"], "shear_steps": shear_steps, "steps": O.iter,
    "wall_time_s": time.time() - wall_start, "consolidation_time_s": consolidation_time, "shear_time_s": loop_time,
    "particle_steps_per_s": n_bodies * shear_steps / loop_time,
    "particle_steps_per_s_note": "clumps x steps of the shearing per second of wall time (one thread)",
}
if inertial > 1e-3:
    print(f"biaxial: warning: inertial number {inertial:.2e} > 1e-3, not quasi-static", file=sys.stderr)

with results.RunFolder(p["results_dir"], p["experiment"], run_name) as out:
    out.write_series(series)
    out.write_params({"parameters": p, "calibration": bed_cal, "derived": {
        "d50_m": model["d50_m"], "mean_disk_radius_m": model["mean_disk_radius_m"],
        "particle_density_kg_m3": rho, "thickness_m": model["thickness_m"], "strain_rate_1_s": strain_rate,
        "platen_speed_m_s": speed, "ballast_disks": bx.BALLAST_DISKS,
        "rolling_stiffness_N_m_rad_mean_disks": model["rolling_stiffness_N_m_rad"],
        "start_dt_s": model["start_dt_s"]}, "provenance": results.provenance()})
    out.write_summary(summary)
print(f"biaxial: sigma3 {p['confining_kPa']:g} kPa, eta {eta:g}: peak "
      f"{angles['peak_friction_angle_deg']:.1f} deg, at 10 % {angles['friction_angle_at_10pct_deg']:.1f} deg, "
      f"dilatancy {angles['dilatancy_angle_deg']:.1f} deg; I {inertial:.1e}; {model['n_clumps']} clumps, "
      f"{O.iter} steps in {summary['wall_time_s']:.1f} s -> {out.final}")
