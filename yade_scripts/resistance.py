# -*- encoding=utf-8 -*-
"""Longitudinal ballast resistance of a sleeper (paper Section 2.2, Figures 5-9, Eq. 1).

The middle sleeper of the settled plane bed (7 sleepers, ballast, asphalt
graded gravel layer, subgrade) is pushed along the track at constant speed;
the other sleepers are free. The resistance Q is the ballast's force on the
pushed sleeper against the push, scaled from the model's slice (out-of-plane
thickness t) to a whole sleeper (2.6 m): Q = F_slice * 2.6 m / t. It is
recorded against the sleeper's displacement y up to ``max_displacement_mm`` and
fitted with Eq. 1, Q = Q0 - B*y^Z + C*y^(1/N).

Switch (issue 6, off in the paper's baseline): ``rail_panel_load_kN`` puts the
dead load of the rails and fastenings on every sleeper (two 60 kg/m rails over
0.67 m plus fastenings: ~0.9 kN) before the push; it raises the base friction
the plane model can mobilise.

Switch (issue 6, off in the paper's baseline): ``shoulder_pressure_coefficient``
K > 0 adds the friction of the shoulder ballast on the sleeper's two end faces,
which lie out of the model's plane (lib/shoulder.py: lateral earth pressure
K*gamma*depth on the buried trapezoidal faces under a 0.15 m shoulder heap,
friction ``sleeper_friction``, mobilised as tanh(y / shoulder_mobilisation_mm)).
The pushed sleeper's x motion is prescribed, so this force changes the push
force and nothing else in the plane: series.csv holds the plane part
(``resistance_plane_kN``), the end faces (``resistance_end_faces_kN``) and
their sum (``resistance_kN``).

Switch (off in the paper's baseline): ``sleeper_uplift_stiffness_kN_mm`` k > 0
holds the pushed sleeper's vertical motion with a spring of k per whole
sleeper: the rails it is fastened to (two 60 kg/m rails bending between the
neighbouring sleepers: ~270 kN/mm). A free sleeper rides up on the ballast it
dilates; held down, its base keeps pressing on it. The spring's force is
capped at the weight of the panel the rails would lift (~20 kN,
``lib/bed_ranges.UPLIFT_RESTRAINT_CAP_KN``). series.csv records it
(``uplift_restraint_kN``, downward positive).

Timestep: the GlobalStiffnessTimeStepper's, at ``run_dt_safety`` x its critical
step during the push (``dt_safety`` is the fresh bed's settling margin and keys
the settled beds); the measured stability limit is ~2 x the estimate, of which
the default 1.2 is 0.55-0.67 (docs/performance.md).

The push is the paper's, 1 mm/s (Section 2.2): ~6 s of simulated time, ~300,000
steps, 45-60 min on one core at default resolution. A faster push was tried and not
shown to give the same curve within 2 % (make resistance-rate, make
resistance-rate-seeds; default resolution, Cundall damping 0.3, the absorbing
bands off), so the study does not use one: over three packings the 0.02 m/s level
differs from the 1 mm/s one by more than the 2 % (docs/resistance.md gives the
figures and their commands). The push's inertial number is in summary.json
(``inertial_number_push``; quasi-static flow is below 1e-3).
The closed loop (calibration/loop.py) and make calibrate-resistance screen their
many candidate pushes at 0.02 m/s against a 0.02 m/s baseline of their own
(``seed1-push0.02``), and the tests push at 0.02 m/s: a stated screening rate,
never the study's resistance.

Run:   yade -n -x yade_scripts/resistance.py [name=value ...]
Writes results/resistance/<run>/{series.csv, params.json, summary.json, resistance.png[, vtk/]}.
"""
import os
import shutil
import sys
import time

# yade -x runs the script with sys.argv[0] = its path (__file__ is yade's own).
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(sys.argv[0]))))

from lib.params import BOOKKEEPING  # noqa: E402 (needs the sys.path line above)

readParamsFromTable(
    noTableOk=True,
    resolution="default",  # smoke | default | paper (see lib/bed.py)
    seed=1,  # ballast shapes, sizes and placement
    asphalt_thickness_m=0.16,  # asphalt graded gravel layer
    push_speed_m_s=0.001,  # sleeper speed along the track: the paper's 1 mm/s (the docstring says why not faster)
    max_displacement_mm=6.0,  # push until this sleeper displacement
    sample_displacement_mm=0.05,  # displacement between samples in series.csv
    settle_unbalanced=0.01,  # the loose deposit settles below this unbalanced-force ratio ... (and a run's friction change)
    settle_velocity_m_s=1e-3,  # ... the bed is at rest once every sleeper and 99 % of the ballast stones are slower than this
    settle_max_steps=400000,
    dt_safety=0.7,  # timestep / critical timestep while a fresh bed settles (it keys the settled beds)
    run_dt_safety=1.2,  # timestep / critical timestep during the push (the docstring says why 1.2)
    check_stable_dt=True,  # refuse a timestep at or above its stable limit (False: only for the blow-up guards' tests)
    local_damping=0.3,  # Cundall non-viscous damping: the test is quasi-static
    bed_calibration="calibration/bed/parameters.json",
    asphalt_calibration="calibration/bed/asphalt_layer_parameters.json",  # the bond model the shipped beds were settled with
    calibration_overrides={},  # {name: value} on top of the bed calibration file
    ballast_friction=0.0,  # knob (lib/knobs.py): the ballast's contact friction; 0 = the bed calibration's
    rail_panel_load_kN=0.0,  # switch (issue 6), off in the paper's baseline: dead load of rails and fastenings per sleeper
    shoulder_pressure_coefficient=0.0,  # switch (issue 6), off in the baseline: K of the shoulder ballast on the end faces
    shoulder_mobilisation_mm=1.0,  # slip over which the end-face friction is mobilised (tanh scale)
    sleeper_uplift_stiffness_kN_mm=0.0,  # switch, off in the baseline: the rails' restraint of the pushed sleeper's uplift
    vtk=False,  # VTK output of particles and contact forces (ParaView), like Figures 10-11
    observations="",  # '' | 'grainlearning': also write <run>_sim.txt / _param.txt on the in-situ curve's displacements
    obs_dir="",  # folder for the observation files (observations='grainlearning')
    cache_dir="results/cache",  # settled beds
    results_dir="results",
    run_name="",  # default: the batch description, else <resolution>-t<cm>-seed<seed>
    **BOOKKEEPING,  # yade-batch / GrainLearning bookkeeping columns (lib/params.py)
)
from yade.params import table

import numpy as np
import pandas as pd

from analysis import resistance as fit_eq1
from analysis.figures import resistance_figure
from lib import bed, bed_ranges, bed_switches
from lib import params as lp
from lib import knobs, monitors, observations, planar_rotation, results, runner, shoulder, vtk_forces
from lib.batch import slots


def validate(p):
    lp.choice(p, "resolution", tuple(bed.RESOLUTIONS))
    lp.integer(p, "seed", minimum=0)
    lp.integer(p, "settle_max_steps", minimum=1)
    lp.positive(p, "asphalt_thickness_m", "push_speed_m_s", "max_displacement_mm", "sample_displacement_mm",
                "settle_unbalanced", "settle_velocity_m_s", "dt_safety", "run_dt_safety")
    lp.stable_step(p, "dt_safety", lp.STEPPER_SAFETY_MAX, "YADE's stepper's safety coefficient")
    lp.stable_step(p, "run_dt_safety", lp.central_difference_limit(), "the stable limit measured on the beds, ~2 x the stepper's critical step; lib/params.central_difference_limit")
    lp.non_negative(p, "local_damping")
    lp.positive(p, "shoulder_mobilisation_mm")
    lp.switch_in_range(p, "rail_panel_load_kN", "shoulder_pressure_coefficient", "sleeper_uplift_stiffness_kN_mm")
    lp.require(p["local_damping"] < 1, "local_damping", f"must be < 1, got {p['local_damping']}")
    lp.require(p["asphalt_thickness_m"] <= 0.5, "asphalt_thickness_m", f"must be <= 0.5 m, got {p['asphalt_thickness_m']}")
    lp.require(p["push_speed_m_s"] <= 0.5, "push_speed_m_s", f"must be <= 0.5 m/s (quasi-static), got {p['push_speed_m_s']}")
    observations.check(p["observations"], p["obs_dir"])
    bed_cal = lp.load_calibration(p["bed_calibration"], "bed_calibration", results.repo_root(),
                                  p["calibration_overrides"])
    bed_cal = lp.bed_knob(p, bed_cal)
    bed.check_calibration(bed_cal)
    return bed_cal, lp.load_calibration(p["asphalt_calibration"], "asphalt_calibration", results.repo_root())


try:
    p = lp.collect(table, sys.argv[1:])
    bed_cal, asphalt_cal = validate(p)
except lp.ParameterError as exc:
    print(f"resistance: bad parameter: {exc}", file=sys.stderr)
    sys.exit(2)

run_name = lp.run_name(p["run_name"], O.tags,
                       f"{p['resolution']}-t{round(100 * p['asphalt_thickness_m'])}cm-seed{p['seed']}")
lp.output_or_exit("resistance", p["results_dir"], "resistance", run_name)  # before any simulation
# one of make study's shared slots (lib/batch/slots.py; no pool outside make study: at once)
slots.hold(f"resistance {run_name}")
wall_start = time.time()
try:
    model = bed.build(p, bed_cal, asphalt_cal, np.random.default_rng(p["seed"]), p["cache_dir"])
except RuntimeError as exc:
    print(f"resistance: bed preparation failed: {exc}", file=sys.stderr)
    sys.exit(3)
build_time = time.time() - wall_start
bed.integrator().damping = p["local_damping"]
# clumps turn about z only, with their moment about z (YADE used a principal moment of the clump's
# own frame, in the plane for ~40 % of them); the stepper's critical step follows (lib/planar_rotation.py)
critical_dt = planar_rotation.prepare_run(p["run_dt_safety"])

rail_panel = bed_switches.apply_rail_panel_load(model, p["rail_panel_load_kN"], p["settle_unbalanced"])
sleeper = O.bodies[model["middle_sleeper"]]
members = list(sleeper.shape.members.keys())
x0 = sleeper.state.pos[0]
y0 = sleeper.state.pos[1]
sleeper.state.blockedDOFs = "xzXYZ"  # pushed along x at constant speed, free to rise or sink
sleeper.state.vel = (p["push_speed_m_s"], 0, 0)
sleeper.state.angVel = (0, 0, 0)
uplift_force_kN = bed_switches.restrain_sleeper_uplift(model, sleeper.id, p["sleeper_uplift_stiffness_kN_mm"])
per_sleeper = bed.SLEEPER_LENGTH_M / model["thickness_m"]  # slice -> whole sleeper
O.step()
sample_steps = max(1, int(round(p["sample_displacement_mm"] * 1e-3 / (p["push_speed_m_s"] * O.dt))))
vtk_dir = None
vtk_every = 10  # samples between VTK snapshots
if p["vtk"]:
    from yade.wrapper import VTKRecorder

    vtk_dir = os.path.join(results.repo_root(), p["results_dir"], "resistance", f".vtk-{run_name}-{os.getpid()}")
    os.makedirs(vtk_dir, exist_ok=True)
    # particles by YADE's recorder; its 'intr' recorder crashes on this scene, so the force chains
    # are written by lib/vtk_forces.py at the same snapshots (sample())
    O.engines = O.engines + [VTKRecorder(fileName=os.path.join(vtk_dir, "bed-"), recorders=["spheres", "clumpId"],
                                         iterPeriod=vtk_every * sample_steps, label="vtk")]
samples_taken = [0]


# fully mobilised end-face friction (kN): constant, the normal force does not change in the push.
# It is linear in K; the value per unit K lets the loop add the end faces to a run without rerunning it.
end_faces_max_per_unit_K_kN = float(shoulder.end_face_resistance_kN(
    np.inf, 1.0, bed_cal["sleeper_friction"],
    bed_cal["ballast_bulk_density_kg_m3"] * shoulder.GRAVITY_M_S2, bed.SLEEPER_TOP_WIDTH_M,
    bed.SLEEPER_BOTTOM_WIDTH_M, bed.SLEEPER_HEIGHT_M, bed.BURIED_DEPTH_M,
    mobilisation_mm=p["shoulder_mobilisation_mm"]))
end_faces_max_kN = p["shoulder_pressure_coefficient"] * end_faces_max_per_unit_K_kN


def end_faces_kN(y_mm):
    return end_faces_max_kN * float(shoulder.mobilised_fraction(y_mm, p["shoulder_mobilisation_mm"]))


def sample():
    if vtk_dir and samples_taken[0] % vtk_every == 0:
        vtk_forces.write_force_chains(os.path.join(vtk_dir, f"forces-{O.iter:08d}.vtk"), vtk_forces.contact_lines(O))
    samples_taken[0] += 1
    fx = sum(O.forces.f(m, sync=True)[0] for m in members)
    y_mm = (sleeper.state.pos[0] - x0) * 1e3
    plane_kN, faces_kN = -fx * per_sleeper / 1e3, end_faces_kN(y_mm)
    return {"time_s": O.time, "iteration": O.iter, "displacement_mm": y_mm,
            "resistance_kN": plane_kN + faces_kN, "resistance_plane_kN": plane_kN,
            "resistance_end_faces_kN": faces_kN, "slice_force_N": -fx,
            # the ballast's push-back summed over the sleeper's contacts: the tests check the slice force and
            # its slice -> sleeper scaling against it
            "contact_force_x_N": -monitors.contact_force_on(members)[0],
            "sleeper_rise_mm": (sleeper.state.pos[1] - y0) * 1e3,
            "uplift_restraint_kN": uplift_force_kN() if uplift_force_kN else 0.0}


# with observations for a calibration tool the push goes on until it covers the in-situ curve's displacements
insitu = pd.read_csv(os.path.join(results.repo_root(), observations.REFERENCE_CURVES["resistance"]))
end_mm = max(p["max_displacement_mm"], float(insitu["displacement_mm"].max()) if p["observations"] else 0.0)


def finished(rows):
    return rows[-1]["displacement_mm"] >= end_mm


def progress_of(row):
    return f"y {row['displacement_mm']:.2f} mm Q {row['resistance_kN']:.2f} kN", row["displacement_mm"] / end_mm


loop_start = time.time()
try:
    rows = runner.run_sampled(
        sample, finished, sample_steps,
        max_steps=O.iter + int(3 * end_mm * 1e-3 / (p["push_speed_m_s"] * O.dt)) + 1000,
        progress=runner.Progress("resistance"), progress_of=progress_of,
        region=(*runner.bed_region(model), runner.free_bodies()), step_limit=lp.central_difference_limit())
except runner.BlowUp as exc:
    print(f"resistance: simulation failed: {exc}", file=sys.stderr)
    if vtk_dir:
        shutil.rmtree(vtk_dir, ignore_errors=True)  # a failed run leaves no results behind
    sys.exit(3)
loop_time = time.time() - loop_start

series = pd.DataFrame(rows)
fitted = series[series["displacement_mm"] > 0]
try:
    fit = fit_eq1.fit_resistance(fitted["displacement_mm"], fitted["resistance_kN"])
except fit_eq1.AnalysisInputError as exc:
    print(f"resistance: the resistance curve cannot be fitted with Eq. 1: {exc}", file=sys.stderr)
    if vtk_dir:
        shutil.rmtree(vtk_dir, ignore_errors=True)
    sys.exit(3)
versus = fit_eq1.compare_with_reference(insitu["displacement_mm"], insitu["resistance_kN"],
                                        series["displacement_mm"], series["resistance_kN"])
# The push's inertial number with the shear one grain thick under the base, pressed by the sleeper's weight
# and the rail panel load: the most cautious reading of "quasi-static" (analysis.resistance.push_inertial_number).
base_pressure_Pa = (bed_cal["sleeper_mass_per_length_kg_m"] * shoulder.GRAVITY_M_S2 * bed.SLEEPER_LENGTH_M
                    + 1e3 * p["rail_panel_load_kN"]) / (bed.SLEEPER_LENGTH_M * bed.SLEEPER_BOTTOM_WIDTH_M)
ballast_grain_density = bed_cal["ballast_bulk_density_kg_m3"] / bed.BALLAST_SOLID_FRACTION_2D
summary = {
    "experiment": "resistance", "run": run_name, "resolution": p["resolution"], "seed": p["seed"],
    "asphalt_thickness_m": p["asphalt_thickness_m"], "push_speed_m_s": p["push_speed_m_s"],
    "inertial_number_push": fit_eq1.push_inertial_number(p["push_speed_m_s"], ballast_grain_density, base_pressure_Pa),
    "base_pressure_kPa": base_pressure_Pa / 1e3,
    "Q0_kN": fit["Q0_kN"], "B": fit["B"], "Z": fit["Z"], "C": fit["C"], "N": fit["N"], "r2_fit": fit["r2"],
    "r2_vs_measured": versus["r2_vs_measured"], "rmse_vs_measured_kN": versus["rmse_vs_measured_kN"],
    "correlation_vs_measured": versus["correlation_vs_measured"], "ballast_friction": model["ballast_friction"],
    "peak_resistance_kN": float(series["resistance_kN"].max()),
    # NaN, not the last value, when the push stopped short of 2 mm
    "resistance_at_2mm_kN": (float(np.interp(2.0, series["displacement_mm"], series["resistance_kN"]))
                             if series["displacement_mm"].max() >= 2.0 else float("nan")),
    "n_ballast": model["n_ballast"], "n_ballast_disks": model["n_ballast_disks"], "n_asphalt": model["n_asphalt"],
    "n_subgrade": model["n_subgrade"], "n_sleepers": model["n_sleepers"], "asphalt_bonds": model["asphalt_bonds"],
    "thickness_m": model["thickness_m"], "settled_from_cache": model["from_cache"],
    "rail_panel_load_kN": p["rail_panel_load_kN"], "rail_panel_settle_steps": rail_panel["settle_steps"],
    "shoulder_pressure_coefficient": p["shoulder_pressure_coefficient"],
    "end_face_resistance_max_kN": end_faces_max_kN,
    "end_face_resistance_max_per_unit_K_kN": end_faces_max_per_unit_K_kN,
    "shoulder_mobilisation_mm": p["shoulder_mobilisation_mm"],
    "sleeper_uplift_stiffness_kN_mm": p["sleeper_uplift_stiffness_kN_mm"],
    "uplift_restraint_max_kN": float(series["uplift_restraint_kN"].max()),
    "uplift_restraint_cap_kN": bed_ranges.UPLIFT_RESTRAINT_CAP_KN,
    "settle_steps": model.get("settle_steps"), "dt_s": O.dt, "dt_over_critical": p["run_dt_safety"],
    "critical_dt_s_at_start": critical_dt,
    "steps": int(rows[-1]["iteration"]), "build_time_s": build_time, "loop_time_s": loop_time,
    "wall_time_s": time.time() - wall_start,
    "particle_steps_per_s": (model["n_ballast"] + model["n_asphalt"] + model["n_subgrade"] + model["n_sleepers"])
    * (rows[-1]["iteration"] - rows[0]["iteration"]) / loop_time,
}
with results.RunFolder(p["results_dir"], "resistance", run_name) as out:
    out.write_series(series)
    out.write_params({"parameters": p, "bed_calibration": bed_cal, "asphalt_calibration": asphalt_cal,
                      "derived": {**{k: v for k, v in model.items() if k not in ("ids",)},
                                  "sleeper_length_m": bed.SLEEPER_LENGTH_M},
                      "provenance": results.provenance()})
    out.write_summary(summary)
    resistance_figure(series, insitu, fit, out.file("resistance.png"), title=f"resistance {run_name}")
    if vtk_dir:
        os.replace(vtk_dir, out.file("vtk"))
    if p["observations"]:  # last in the folder: a failure here leaves no results either
        observations.write_or_exit(
            "resistance", p["obs_dir"], run_name, "displacement_mm",
            observations.reference_rows(insitu, "displacement_mm", ["resistance_kN"])["displacement_mm"],
            {"resistance_kN": (series["displacement_mm"], series["resistance_kN"])},
            {name: p[name] for name in knobs.KNOBS["resistance"]})
print(f"resistance: Q(2 mm) {summary['resistance_at_2mm_kN']:.2f} kN, peak {summary['peak_resistance_kN']:.2f} kN; "
      f"R2 vs measured {versus['r2_vs_measured']:.3f}, r {versus['correlation_vs_measured']:.3f}, RMSE {versus['rmse_vs_measured_kN']:.2f} kN; "
      f"{summary['steps']} steps in {summary['wall_time_s']:.1f} s -> {out.final}")
