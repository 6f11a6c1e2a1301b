"""Smoke runs of the ballast bed, the longitudinal resistance test and the track load (under yade).

The smoke bed is the committed settled bed of tests/fixtures/smoke_bed, described
once per session (the ``smoke`` fixture of conftest.py, shared by every worker; a
stale fixture is not loaded and the session settles the bed itself); the resistance
and track runs load it from its cache, as repeated runs of the study do. The bounds are physical or
geometric tolerances, stated where they are used.
"""
import json
import math
import os
import shutil

import numpy as np
import pandas as pd
import pytest

from lib import boundary
from analysis import resistance as eq1
from analysis import track as track_analysis
from analysis.paper import PAPER
from conftest import SMOKE_BED_ARGS, requires_yade, run_yade

pytestmark = requires_yade


def test_bed_layers_sleepers_and_gradation(smoke):
    bed = smoke["bed"]
    # asphalt: the requested 0.16 m within the lattice's quantisation (one smoke sphere diameter, 28 mm)
    assert bed["asphalt_thickness_m"] == pytest.approx(0.16, abs=0.028)
    # ballast under the sleeper: the base ballast is trimmed to 0.30 m by the stones' centres, so its
    # compacted surface, on which the sleepers are laid, lies within about half the largest stone (60 mm) of it
    assert 0.27 < bed["ballast_under_sleeper_m"] < 0.33
    assert bed["sleeper_spacing_m"] == pytest.approx(0.67, abs=0.005)
    # Table 2 passing, within 8 percentage points per sieve for a few hundred smoke clumps
    sample = np.array(bed["ballast_passing_sample_pct"])
    target = np.array(bed["ballast_passing_target_pct"])
    assert np.all(np.abs(sample - target) < 8), f"sample {sample} vs Table 2 {target}"
    # settled: no contact overlaps more than 5 % of the smaller radius
    assert bed["max_overlap_over_radius"] < 0.05


def test_the_circles_stress_rule_balances_the_weight_of_the_bed_at_rest(smoke):
    # Between frictionless end walls the mean vertical stress across the bed's width equals the weight above
    # (per plan area): the circles' Love-Weber sum over a full-width band must read it. A wrong force, branch,
    # volume or unit (a 2x bias, a missing t) fails; the band holds only 3-6 particle rows, hence the margin.
    check = smoke["bed"]["static_stress_check"]
    assert set(check) == {"ballast", "asphalt", "subgrade"}
    for layer, c in check.items():
        assert 0.85 <= c["strip_over_overburden"] <= 1.10, (layer, c["strip_stress_kPa"], c["overburden_kPa"])
        assert len(c["circle_stress_kPa"]) == len(c["circle_x_m"]) > 1
        # the circles' own volume (pi r^2 t), which the band does not use: one circle strays with the force
        # network (SD ~half the mean at rest), the mean of the circles along the bed by ~1/sqrt(n) of that,
        # so it must read the overburden within ~3 of those standard errors
        circles = np.asarray(c["circle_stress_kPa"])
        assert 0.6 <= circles.mean() / c["overburden_kPa"] <= 1.5, (layer, circles, c["overburden_kPa"])
    # the deeper the band, the more weight above it
    assert check["ballast"]["overburden_kPa"] < check["asphalt"]["overburden_kPa"] < check["subgrade"]["overburden_kPa"]


def test_the_committed_smoke_bed_carries_this_codes_cache_key(smoke):
    # tests/fixtures/smoke_bed is found in the cache by its key, which holds the parameters, the calibrations,
    # YADE's version and the bed builder's source: a bed cached under another key is not loaded, and the
    # session settles one itself (so the other tests still test this code, only slower)
    assert smoke["bed"]["from_cache"], (
        "tests/fixtures/smoke_bed does not carry this code's cache key (parameters, calibrations, YADE or the "
        "builder's source changed), so this session settled the smoke bed itself: run `make smoke-bed-fixture` "
        "and commit tests/fixtures/smoke_bed")


@pytest.mark.parametrize("spoilt", ["archive", "description"])
def test_an_unreadable_cached_bed_is_settled_anew_and_a_bed_that_does_not_settle_stops(smoke, tmp_path, spoilt):
    # The session's smoke beds, their archive cut short or their description an empty JSON object (which
    # once crashed the run with KeyError 'materials'): one carries this code's key, so bed.py finds it,
    # cannot use it and builds a fresh bed (the builder's own path, which the committed bed otherwise
    # skips), which cannot settle in 2000 steps.
    cache = tmp_path / "cache"
    cache.mkdir()
    for saved in (smoke["root"] / "cache").glob("bed-smoke-*.yade.gz"):
        if spoilt == "archive":
            (cache / saved.name).write_bytes(saved.read_bytes()[:3000])
            shutil.copy(f"{saved}.json", cache)
        else:
            shutil.copy(saved, cache)
            (cache / f"{saved.name}.json").write_text("{}")
    before = {f.name: f.read_bytes() for f in cache.iterdir()}
    out = run_yade("yade_scripts/bed.py", *SMOKE_BED_ARGS, f"cache_dir={cache}", f"results_dir={tmp_path}",
                   "run_name=stuck", "settle_max_steps=2000", timeout=300)
    assert out.returncode == 3, out.stdout[-2000:] + out.stderr[-2000:]
    assert "cannot load the cached bed" in out.stderr, out.stderr[-2000:]
    assert "did not settle within 2000 steps" in out.stderr and "stage: ballast deposition" in out.stderr
    assert {f.name: f.read_bytes() for f in cache.iterdir()} == before, "nothing is written to the cache"
    assert not (tmp_path / "bed").exists(), "no results folder"


def test_resistance_positive_growing_and_fitted(smoke_push):
    series = pd.read_csv(smoke_push["root"] / "resistance" / "r" / "series.csv")
    summary = json.loads((smoke_push["root"] / "resistance" / "r" / "summary.json").read_text())
    assert summary["settled_from_cache"] is True, "the resistance run reuses the settled bed"
    y, q = series["displacement_mm"].to_numpy(), series["resistance_kN"].to_numpy()
    assert y[-1] >= 3.0
    early, later = q[(y > 0.05) & (y < 0.3)].mean(), q[(y > 0.8) & (y < 1.5)].mean()
    assert early > 0 and later > early, f"Q grows at first ({early:.2f} -> {later:.2f} kN)"
    for key in ("n_ballast", "n_asphalt", "n_subgrade", "wall_time_s"):
        assert key in summary
    # the summary's Eq. 1, Q = Q0 - B y^Z + C y^(1/N), written out here: it describes the series as well as
    # its r2_fit says, and its comparison with the in-situ curve is the one recomputed from the two curves
    moving = y > 0
    eq1_q = summary["Q0_kN"] - summary["B"] * y[moving] ** summary["Z"] + summary["C"] * y[moving] ** (1 / summary["N"])
    ss_res = np.sum((q[moving] - eq1_q) ** 2)
    ss_tot = np.sum((q[moving] - q[moving].mean()) ** 2)
    assert summary["r2_fit"] == pytest.approx(1 - ss_res / ss_tot, abs=1e-9)
    insitu = pd.read_csv(os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                                      "calibration", "resistance", "insitu_curve.csv"))
    inside = (insitu["displacement_mm"] >= y[0]) & (insitu["displacement_mm"] <= y[-1])
    predicted = np.interp(insitu["displacement_mm"][inside], y, q)
    measured = insitu["resistance_kN"][inside]
    assert summary["rmse_vs_measured_kN"] == pytest.approx(np.sqrt(np.mean((measured - predicted) ** 2)), rel=1e-9)
    assert summary["r2_vs_measured"] == pytest.approx(
        1 - np.sum((measured - predicted) ** 2) / np.sum((measured - measured.mean()) ** 2), rel=1e-9)
    # the push's inertial number from its own parameters: I = v sqrt(rho / p), the sleeper's weight on its base
    params = json.loads((smoke_push["root"] / "resistance" / "r" / "params.json").read_text())
    bed_cal = params["bed_calibration"]
    pressure = bed_cal["sleeper_mass_per_length_kg_m"] * 9.81 / 0.32 + 1e3 * summary["rail_panel_load_kN"] / (2.6 * 0.32)
    assert summary["base_pressure_kPa"] == pytest.approx(pressure / 1e3, rel=1e-9)
    rho = bed_cal["ballast_bulk_density_kg_m3"] / 0.8
    assert summary["inertial_number_push"] == pytest.approx(summary["push_speed_m_s"] * (rho / pressure) ** 0.5, rel=1e-9)


def test_resistance_is_the_ballasts_push_back_on_the_sleeper_scaled_to_a_whole_sleeper(smoke_push):
    # from the bodies: the x-components of the contact forces on the sleeper's members (not the script's
    # O.forces), times the sleeper's length over the slice's out-of-plane thickness
    folder = smoke_push["root"] / "resistance" / "r"
    series = pd.read_csv(folder / "series.csv")
    params = json.loads((folder / "params.json").read_text())
    per_sleeper = params["derived"]["sleeper_length_m"] / params["bed_calibration"]["out_of_plane_thickness_m"]
    assert per_sleeper == pytest.approx(params["derived"]["sleeper_length_m"] / params["derived"]["thickness_m"])
    moving = series[series["displacement_mm"] > 0.1]
    assert len(moving) > 10 and (moving["contact_force_x_N"] > 0).mean() > 0.9, "the ballast pushes back"
    assert np.allclose(moving["slice_force_N"], moving["contact_force_x_N"], rtol=1e-6, atol=1e-6)
    assert np.allclose(moving["resistance_plane_kN"], moving["contact_force_x_N"] * per_sleeper / 1e3, rtol=1e-6)
    assert np.allclose(moving["resistance_kN"], moving["resistance_plane_kN"] + moving["resistance_end_faces_kN"])


def test_resistance_eq1_fits_own_curve(smoke_push):
    # was xfail (strict=False) on the earlier beds, whose loose cribs made the push a stick-slip of a few
    # contacts; on the beds prepared as a track (seated sleepers, compacted cribs) it holds
    series = pd.read_csv(smoke_push["root"] / "resistance" / "r" / "series.csv")
    y, q = series["displacement_mm"].to_numpy(), series["resistance_kN"].to_numpy()
    fit = eq1.fit_resistance(y[y > 0], q[y > 0])
    assert fit["r2"] > 0.5, f"Eq. 1 describes the model's own curve (R2 {fit['r2']:.3f})"


def test_track_sleeper_follows_load_and_base_pressure_balances(smoke_track):
    folder = smoke_track["root"] / "track" / "t"
    series = pd.read_csv(folder / "series.csv")
    t = series["time_s"].to_numpy()
    d = series["sleeper_displacement_mm"].to_numpy()
    load = series["load_kN"].to_numpy()
    v = series["sleeper_velocity_m_s"].to_numpy()
    assert d.min() < 0, "the loaded sleeper goes down"
    # with the load's period: it moves down fastest while the load is high, slowest while it is near zero
    high, low = np.abs(load) > 0.8 * np.abs(load).max(), np.abs(load) < 0.2 * np.abs(load).max()
    assert -v[high].mean() > -v[low].mean(), "the sleeper's downward speed follows the load"
    # stress under the sleeper: compressive, and its mean is the applied load plus the sleeper's weight over
    # the base (0.32 m x the load length, 1 m); inertia averages out over whole cycles. 5 % tolerance.
    params = json.loads((folder / "params.json").read_text())
    base = 0.32 * params["parameters"]["load_length_m"]
    weight = params["bed_calibration"]["sleeper_mass_per_length_kg_m"] * 9.81 * params["parameters"]["load_length_m"]
    expected = np.mean((-load * 1e3 + weight) / base) / 1e6
    assert series["sleeper_stress_MPa"].mean() == pytest.approx(expected, rel=0.05)
    summary = json.loads((folder / "summary.json").read_text())
    loaded = series["time_s"] <= summary["load_end_s"]
    stress = series["ballast_stress_MPa"]
    assert (stress[loaded] > 0).mean() > 0.95, "the ballast under the sleeper stays in compression under the load"
    # unloaded, the sleeper rings on the bed and may leave it for a moment: the circle then holds no force,
    # but never tension (its contacts push only; shear forces on inclined branches dip it by a hair)
    assert stress[~loaded].min() > -0.01 * stress[loaded].mean()


def test_track_applies_the_papers_eq2_with_its_own_parameters(smoke_track):
    """The load column is Eq. 2, F(t) = F0 (-1 - sin(2 pi f t - pi/2)), of the run's own F0 and f (the
    paper's 60 kN and 10 Hz by default), written here from the paper, not from loads.eq2: the base
    pressure balance above compares the bed's push with this column, so a wrong load would pass there."""
    folder = smoke_track["root"] / "track" / "t"
    params = json.loads((folder / "params.json").read_text())["parameters"]
    summary = json.loads((folder / "summary.json").read_text())
    series = pd.read_csv(folder / "series.csv")
    f0, f = params["f0_kN"], params["frequency_hz"]
    assert (f0, f) == (PAPER["setup.eq2_F0"]["value"], PAPER["setup.eq2_f"]["value"])
    t, load = series["time_s"].to_numpy(), series["load_kN"].to_numpy()
    on = t <= summary["load_end_s"] + 1e-9
    expected = np.where(on, f0 * (-1.0 - np.sin(2 * np.pi * f * t - np.pi / 2)), 0.0)
    # held over each sampling period: off by at most the load's steepest change over one period
    held = 2 * np.pi * f * f0 * summary["sample_period_s"]
    assert np.abs(load - expected).max() <= 1.01 * held + 1e-6, np.abs(load - expected).max()
    assert summary["peak_load_kN"] == pytest.approx(-2 * f0, abs=held)   # the paper's 120 kN


def test_track_sleeper_comes_back_between_cycles(smoke_track):
    series = pd.read_csv(smoke_track["root"] / "track" / "t" / "series.csv")
    t, d = series["time_s"].to_numpy(), series["sleeper_displacement_mm"].to_numpy()
    # in the second cycle (after bedding-in) the sleeper rebounds visibly as the load goes back to zero:
    # at least a quarter of that cycle's deflection (the rest is the ballast's permanent settlement)
    second = (t >= 0.1) & (t <= 0.2)
    deflection = d[second][0] - d[second].min()
    recovery = d[second][-1] - d[second].min()
    assert deflection > 0 and recovery > 0.25 * deflection, f"recovered {recovery:.2f} of {deflection:.2f} mm"


def test_track_reads_the_loaded_sleepers_ballast_column_from_the_bodies(smoke_track):
    folder = smoke_track["root"] / "track" / "t"
    summary = json.loads((folder / "summary.json").read_text())
    series = pd.read_csv(folder / "series.csv")
    column = summary["ballast_column"]
    # the column's top is the sleeper's base, read from its member disks: it went down as far as the sleeper's
    # monitor says (its rotation is held, so the base moves with the body), to within a sample's motion
    final = -series["sleeper_displacement_mm"].iloc[-1]
    assert column["top_down_mm"] == pytest.approx(final, abs=1e-3 + 1e3 * abs(series["sleeper_velocity_m_s"].iloc[-1])
                                                  * summary["sample_period_s"])
    assert column["shortening_mm"] == pytest.approx(column["top_down_mm"] - column["bottom_down_mm"], abs=1e-9)
    assert column["compaction_mm"] + column["flow_mm"] == pytest.approx(column["shortening_mm"], abs=1e-9)
    # a packing of stones, not a void or a solid; the column is the ballast's depth under the sleeper's base
    bed = json.loads((folder / "params.json").read_text())["derived"]["levels"]
    assert 0.05 < column["porosity_before"] < 0.5 and 0.05 < column["porosity_after"] < 0.5
    assert column["height_before_mm"] == pytest.approx(1e3 * (bed["sleeper_bottom"] - bed["asphalt_top"]), rel=0.1)
    assert column["stones_before"] > 10 and 0 <= column["stones_out_fraction"] < 0.5


def test_track_damps_its_contacts_not_its_bodies(smoke_track):
    """The paper's damping (Table 3): dashpots at 0.5 of critical on the contacts, no local damping."""
    folder = smoke_track["root"] / "track" / "t"
    summary = json.loads((folder / "summary.json").read_text())
    params = json.loads((folder / "params.json").read_text())["parameters"]
    assert params["local_damping"] == 0 and summary["local_damping"] == 0
    record = summary["contact_damping"]
    # Table 3 prints its 0.5 in the asphalt's rows; the track puts it on the ballast's and sleepers' contacts
    assert record["damping_ratio"] == params["contact_damping"] == PAPER["setup.t3_asphalt_dp_nratio"]["value"]
    assert record["ghosts"] > 1000 and record["contacts_split"] > 500


def test_track_steps_at_its_margin_and_samples_evenly_within_the_asked_period(smoke_track):
    folder = smoke_track["root"] / "track" / "t"
    summary = json.loads((folder / "summary.json").read_text())
    params = json.loads((folder / "params.json").read_text())["parameters"]
    series = pd.read_csv(folder / "series.csv")
    # the fixed dt is run_dt_safety x the stepper's critical step x the contact dashpots' cut of it, which
    # is deeper than one contact's sqrt(1 + xi^2) - xi: a body has several damped contacts
    ratio = summary["dashpot_step_ratio"]
    assert summary["dt_s"] == pytest.approx(params["run_dt_safety"] * summary["critical_dt_s"] * ratio, rel=1e-12)
    assert 0.2 < ratio < math.sqrt(1 + 0.5 ** 2) - 0.5
    # even samples (the spectrum needs them), a whole number of steps apart, never longer than asked
    steps = np.diff(series["iteration"].to_numpy())
    assert (steps == steps[0]).all() and steps[0] >= 1
    # (series.csv keeps 9 significant digits: ~1e-9 s at 0.2 s)
    assert np.diff(series["time_s"].to_numpy()) == pytest.approx(steps[0] * summary["dt_s"], abs=1e-8)
    assert summary["sample_period_s"] <= params["sample_period_s"] * (1 + 1e-9)
    assert summary["sample_period_s"] > params["sample_period_s"] - summary["dt_s"]


def test_track_rests_unloaded_after_the_last_cycle_and_comes_back(smoke_track):
    folder = smoke_track["root"] / "track" / "t"
    summary = json.loads((folder / "summary.json").read_text())
    params = json.loads((folder / "params.json").read_text())["parameters"]
    series = pd.read_csv(folder / "series.csv")
    t, v = series["time_s"].to_numpy(), series["sleeper_velocity_m_s"].to_numpy()
    assert summary["load_end_s"] == pytest.approx(params["cycles"] / params["frequency_hz"], rel=1e-6)
    assert summary["rest_s"] == pytest.approx(params["eq2_rest_s"])
    rest = t > summary["load_end_s"] + 1e-9
    assert t[-1] >= summary["load_end_s"] + params["eq2_rest_s"] - 1e-9 and rest.sum() > 10
    assert (series["load_kN"][rest] == 0).all(), "nothing loads the sleeper in the rest"
    out = track_analysis.sleeper_settlement(series["sleeper_displacement_mm"], series["load_kN"], v, t, summary["load_end_s"])
    assert out["rest_s"] == pytest.approx(params["eq2_rest_s"], abs=2 * summary["sample_period_s"])
    # the bed comes back in the rest: the sleeper ends near rest (slower than 1 cm/s, or than half its speed
    # at the load's end) and no lower than at the load's end
    at_load_end = v[~rest][-1]
    assert abs(v[-1]) < max(0.01, 0.5 * abs(at_load_end)), (v[-1], at_load_end)
    assert out["permanent_settlement_mm"] <= out["settlement_at_load_end_mm"] + 0.05


def test_track_stands_on_a_viscous_spring_boundary_that_carries_the_bed(smoke_track):
    folder = smoke_track["root"] / "track" / "t"
    summary = json.loads((folder / "summary.json").read_text())
    cal = json.loads((folder / "params.json").read_text())["bed_calibration"]
    record, t = summary["boundary"], summary["thickness_m"]
    assert record["kind"] == "viscous_spring" and record["damping"] == cal["boundary_damping"]
    walls = record["walls"]
    assert all(walls[w]["bodies"] > 0 for w in ("bottom", "end_left", "end_right"))
    bottom, length = walls["bottom"], walls["bottom"]["covered_m"]
    # the bottom row is subgrade: its springs add up to alpha G (L t) / R and its dashpots to d rho Vp (L t),
    # each disk's share of the wall being about its diameter, so c dt / m ~ 0.3 (< the stability cap)
    rho, modulus = cal["subgrade_bulk_density_kg_m3"], cal["subgrade_modulus_Pa"]
    assert bottom["springs_N_m"] == pytest.approx(
        boundary.spring_N_m(modulus, length * t, bottom["distance_m"], boundary.ALPHA_NORMAL))
    assert bottom["lysmer_share"] > 0.95
    assert bottom["dashpots_N_s_m"] == pytest.approx(
        bottom["lysmer_share"] * boundary.dashpot_N_s_m(rho, modulus, length * t, cal["boundary_damping"]))
    for w in ("end_left", "end_right"):
        assert 0 < walls[w]["lysmer_share"] <= 1 + 1e-12
        assert walls[w]["distance_m"] == pytest.approx(length / 2)
    # R of the bottom springs is the sleepers' base height: inside the ballast layer
    low, high = summary["layer_spans_m"]["ballast"]
    assert low < bottom["distance_m"] < high + 0.05
    # the springs carry the bed's weight: their K-weighted mean compression is W / sum K, W here from the
    # layers' declared densities and spans (the cribs and sleepers above the ballast's span left out: a low
    # estimate). The sleeper sinks about that and more (the end walls' springs let the bed spread): 0.5-3 x.
    spans = summary["layer_spans_m"]
    weight = 9.81 * length * t * sum(cal[f"{k}_bulk_density_kg_m3"] * (spans[k][1] - spans[k][0])
                                      for k in ("subgrade", "asphalt", "ballast"))
    mean_sag_mm = 1e3 * weight / bottom["springs_N_m"]
    assert 0.5 * mean_sag_mm < record["sleeper_sag_mm"] < 3 * mean_sag_mm, (record["sleeper_sag_mm"], mean_sag_mm)


def test_track_run_far_above_the_critical_step_stops_with_a_message(smoke, tmp_path):
    out = run_yade("yade_scripts/track.py", *smoke["common"], f"results_dir={tmp_path}", "run_name=boom",
                   "run_dt_safety=5", "check_stable_dt=False", "cycles=1", "frequency_hz=50", timeout=300)
    assert out.returncode == 3, out.stdout[-2000:] + out.stderr[-2000:]
    assert "track: simulation failed" in out.stderr, out.stderr[-2000:]
    assert not (tmp_path / "track" / "boom").exists(), "no results folder"


def test_track_velocity_amplitude_falls_with_depth(smoke_track):
    summary = json.loads((smoke_track["root"] / "track" / "t" / "summary.json").read_text())
    peaks = [summary["layers"][k]["peak_velocity_m_s"] for k in ("sleeper", "ballast", "asphalt", "subgrade")]
    assert all(a > b for a, b in zip(peaks, peaks[1:])), f"peak |v| sleeper -> subgrade: {peaks}"


def test_measurement_circles_sit_inside_their_settled_layers(smoke_track):
    summary = json.loads((smoke_track["root"] / "track" / "t" / "summary.json").read_text())
    spans, radii, centres = summary["layer_spans_m"], summary["monitor_radii_m"], summary["monitor_centres_y_m"]
    # the layers as the particles are: stacked without a gap, the subgrade on the bottom wall's face (y = 0;
    # on the boundary's springs it sinks into it by about a millimetre, docs/bed.md)
    assert spans["subgrade"][0] == pytest.approx(0.0, abs=2e-3)
    assert spans["ballast"][0] == spans["asphalt"][1] and spans["asphalt"][0] < spans["subgrade"][1]
    for layer in ("ballast", "asphalt", "subgrade"):
        low, high = spans[layer]
        assert centres[layer] == pytest.approx(0.5 * (low + high))
        assert radii[layer] <= min(summary["monitor_radius_m"], 0.45 * (high - low)) + 1e-12
        assert low < centres[layer] - radii[layer] and centres[layer] + radii[layer] < high, f"{layer} circle inside"
        assert summary["monitor_particles"][layer] > 0


def test_track_bad_load_file_stops_before_simulation(tmp_path):
    bad = tmp_path / "bad.txt"
    bad.write_text("time_s,force_kN\n0,1\n0,2\n")
    out = run_yade("yade_scripts/track.py", "resolution=smoke", f"load={bad}", f"results_dir={tmp_path}",
                   f"cache_dir={tmp_path / 'cache'}", timeout=120)
    assert out.returncode == 2
    assert "load" in out.stderr and "bad.txt" in out.stderr
    assert not (tmp_path / "track").exists() and not (tmp_path / "cache").exists()


@pytest.mark.parametrize("script,arg,name", [
    ("yade_scripts/resistance.py", "shoulder_pressure_coefficient=9.0", "shoulder_pressure_coefficient"),
    ("yade_scripts/track.py", "ballast_viscous_damping=1.5", "ballast_viscous_damping"),
    ("yade_scripts/track.py", "contact_damping=1.01", "contact_damping"),
    ("yade_scripts/track.py", "contact_damping=-0.01", "contact_damping"),
    ("yade_scripts/resistance.py", "calibration_overrides={'ballast_friction': 1.5}", "ballast_friction"),
    ("yade_scripts/resistance.py", "sleeper_uplift_stiffness_kN_mm=-1", "sleeper_uplift_stiffness_kN_mm"),
    ("yade_scripts/track.py", "calibration_overrides={'out_of_plane_thickness_m': 0}", "out_of_plane_thickness_m"),
    ("yade_scripts/track.py", "asphalt_modulus='stiff'", "asphalt_modulus"),
    # a dynamic modulus just under the relaxed one (88.2 MPa; the edge itself: tests/test_asphalt_dynamic.py)
    ("yade_scripts/track.py", ("asphalt_modulus='dynamic'", "calibration_overrides={'asphalt_dynamic_modulus_Pa': 88.1e6}"),
     "asphalt_dynamic_modulus_Pa"),
])
def test_switch_out_of_its_physical_range_stops_before_simulation(tmp_path, script, arg, name):
    out = run_yade(script, "resolution=smoke", f"results_dir={tmp_path}", f"cache_dir={tmp_path / 'cache'}",
                   *(arg if isinstance(arg, tuple) else (arg,)))
    assert out.returncode == 2 and name in out.stderr, out.stderr[-2000:]
    assert not (tmp_path / "cache").exists() or not os.listdir(tmp_path / "cache"), "nothing was built"


def test_the_smoke_bed_is_a_track_by_its_own_check(smoke):
    # the check read from the bodies of the settled smoke bed (lib/bed_check.py), against analysis/bed_check.py's
    # bounds: sleepers level, seated, at rest; the crib as dense in contacts as the ballast under the sleepers
    bed = smoke["bed"]
    assert bed["check"]["passed"], bed["check"]["failures"]
    assert len(bed["sleepers"]) == bed["counts"]["n_sleepers"] == 3
    xs = [s["x_m"] for s in bed["sleepers"]]
    assert np.diff(xs) == pytest.approx([0.67, 0.67], abs=0.005), "the sleepers stay at their spacing"
    for s in bed["sleepers"]:
        assert abs(s["tilt_deg"]) <= 0.5 and s["speed_m_s"] < 1e-3 and s["base_contacts_loaded"] >= 2, s
        assert min(s["base_contacts_loaded_halves"]) >= 1 and sum(s["base_contacts_loaded_halves"]) >= 2, s
    zones = bed["zones"]
    assert zones["crib"]["n_bodies"] + zones["under_sleeper"]["n_bodies"] <= bed["counts"]["n_ballast"]
    assert zones["crib"]["coordination_number"] >= 0.85 * zones["under_sleeper"]["coordination_number"]
    # a 2-D packing of stones: porosity under the sleepers well below a loose pile's, and above zero
    assert 0.05 < zones["under_sleeper"]["porosity"] < 0.35


_TILT = """
import json, math, shutil, sys
sys.path.insert(0, {root!r})
from lib import bed_check
info = bed_check.load({src!r})
sleeper = O.bodies[info["middle_sleeper"]]
sleeper.state.ori = Quaternion((0, 0, 1), math.radians({deg})) * sleeper.state.ori
O.dt = 1e-9
O.step()  # the clump's members follow its new orientation
O.save({dst!r})
shutil.copy({src!r} + ".json", {dst!r} + ".json")
"""


def test_the_bed_check_fails_a_sleeper_tilted_on_purpose_and_passes_the_bed_as_settled(smoke, tmp_path):
    from conftest import ROOT
    saved = next((smoke["root"] / "cache").glob("bed-smoke-*.yade.gz"))
    good = run_yade("yade_scripts/bed_check.py", f"bed_file={saved}", timeout=300)
    assert good.returncode == 0, good.stdout[-2000:] + good.stderr[-2000:]
    result = json.loads(good.stdout.strip().splitlines()[-1])
    assert result["check"]["passed"] and len(result["sleepers"]) == 3
    tilted = tmp_path / "tilted.yade.gz"
    script = tmp_path / "tilt.py"
    script.write_text(_TILT.format(root=ROOT, src=str(saved), dst=str(tilted), deg=2.0))
    made = run_yade(str(script), timeout=120)
    assert made.returncode == 0, made.stdout[-2000:] + made.stderr[-2000:]
    bad = run_yade("yade_scripts/bed_check.py", f"bed_file={tilted}", timeout=300)
    assert bad.returncode == 4, bad.stdout[-2000:] + bad.stderr[-2000:]
    measured = json.loads(bad.stdout.strip().splitlines()[-1])
    middle = measured["sleepers"][1]
    assert middle["tilt_deg"] == pytest.approx(result["sleepers"][1]["tilt_deg"] + 2.0, abs=0.05)
    assert "sleeper 1 |tilt_deg|" in bad.stderr
    # the other sleepers are untouched and within the bound
    assert all(abs(s["tilt_deg"]) <= 0.5 for i, s in enumerate(measured["sleepers"]) if i != 1)


@pytest.mark.parametrize("args,message", [((), "bed_file"), (("bed_file=/no/such/bed.yade.gz",), "no such file"),
                                          (("bed_files=x",), "unknown parameter")])
def test_the_bed_check_refuses_a_bed_it_cannot_read(args, message):
    out = run_yade("yade_scripts/bed_check.py", *args, timeout=60)
    assert out.returncode == 2 and message in out.stderr, out.stderr[-1000:]
