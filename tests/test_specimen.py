"""Smoke runs of the uniaxial compression specimen under yade: physics, not copied numbers."""
import json
import math
import os
import subprocess

import numpy as np
import pandas as pd
import pytest

from analysis import stress_strain
from lib import observations
from conftest import ROOT, requires_yade, run_yade

pytestmark = requires_yade
SCRIPT = "yade_scripts/specimen.py"


def smoke(results, *extra):
    return run_yade(SCRIPT, "resolution=smoke", f"results_dir={results}", *extra)


# the two bond laws (lib/specimen.py), each with its own calibration file
LAWS = {"cohfrict": (), "cpm": ("bond_law=cpm", "calibration=calibration/specimen/parameters_cpm.json")}


@pytest.fixture(scope="module", params=sorted(LAWS))
def smoke_run(request, tmp_path_factory):
    results = tmp_path_factory.mktemp("results")
    out = smoke(results, "run_name=a", "seed=7", *LAWS[request.param])
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-2000:]
    folder = results / "specimen" / "a"
    return results, folder, out


def test_stress_rises_peaks_and_softens(smoke_run):
    _, folder, _ = smoke_run
    series = pd.read_csv(folder / "series.csv")
    stress = series["stress_MPa"].to_numpy()
    i = int(np.argmax(stress))
    assert 0.2 * len(stress) < i < len(stress) - 3, "peak inside the record, with a post-peak branch"
    quarters = [q.mean() for q in np.array_split(stress[: i + 1], 4)]
    assert np.all(np.diff(quarters) > 0), f"stress rises to the peak (quarter means {quarters})"
    assert stress[-1] < 0.6 * stress[i], "the run goes on until the stress has fallen well below the peak"
    assert (series["strain"].diff().dropna() > 0).all(), "platens only close"


def _stop_edges(folder):
    """Per sample of a run: past the laboratory curve's last strain? below stop_fraction of the peak so far,
    after the peak? (strain, the two flags, the laboratory's last strain)"""
    series = pd.read_csv(folder / "series.csv")
    params = json.loads((folder / "params.json").read_text())["parameters"]
    # the laboratory curve the script reads (lib/observations.REFERENCE_CURVES)
    end = float(pd.read_csv(os.path.join(ROOT, observations.REFERENCE_CURVES["specimen"]))["strain"].max())
    strain, stress = series["strain"].to_numpy(), series["stress_MPa"].to_numpy()
    fallen = (stress < params["stop_fraction"] * np.maximum.accumulate(stress)) & (strain > strain[np.argmax(stress)])
    return strain, strain >= end, fallen, end


def test_the_run_covers_the_laboratory_curve_and_stops_at_the_first_sample_past_both_edges(smoke_run):
    """A run ends once its stress has fallen below stop_fraction of its peak *and* it has passed the laboratory
    curve's last strain (the seeds' mean curve needs every seed there), at the first sample where both hold."""
    _, folder, _ = smoke_run
    strain, past_end, fallen, end = _stop_edges(folder)
    done = past_end & fallen
    assert done[-1], (strain[-1], end)
    assert not done[:-1].any(), "it went on past a sample where both edges were passed"


def test_a_run_that_softens_before_the_laboratory_curves_end_goes_on_to_it(tmp_path):
    # stop_fraction 0.95: seed 7's stress falls below 95 % of its peak before the laboratory's last strain,
    # so the strain edge alone must keep the run going
    out = smoke(tmp_path, "run_name=s", "seed=7", "stop_fraction=0.95")
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-2000:]
    strain, past_end, fallen, end = _stop_edges(tmp_path / "specimen" / "s")
    assert (fallen & ~past_end).any(), "the case does not test the edge: re-pick the fraction or the seed"
    assert past_end[-1] and fallen[-1] and not (past_end & fallen)[:-1].any(), (strain[-1], end)


def test_bonds_break_as_it_softens(smoke_run):
    _, folder, _ = smoke_run
    series = pd.read_csv(folder / "series.csv")
    i = int(series["stress_MPa"].idxmax())
    broken = series["broken_bonds"].to_numpy()
    assert (np.diff(broken) >= 0).all(), "bonds never heal"
    strain = series["strain"].to_numpy()
    rate_before = broken[i] / strain[i]
    rate_after = (broken[-1] - broken[i]) / (strain[-1] - strain[i])
    # faster after the peak than on the way up; the smoke specimen has ~370 bonds and its post-peak only a
    # handful of breaks (seed 7: 4 at 1/s unscaled, 3.5x the pre-peak rate; 3 with the density scaling, 1.3x)
    assert broken[-1] > broken[i] and rate_after > rate_before, "damage accelerates after the peak"


def test_the_inertial_number_is_read_with_the_density_the_dynamics_sees(smoke_run):
    """I = (strain rate) d sqrt(rho / p) (GDR MiDi 2004) with d the mortar spheres' mean diameter, p the plane
    mean stress at the peak (half the axial stress of an unconfined test) and rho the mortar's density times
    the density scaling: the scaled masses are what the dynamics integrates, so the quasi-static claim
    (I < 1e-3) must be made with them. The strain rate is the platens' closing read from the series (strain
    over time: the step is re-estimated during a run)."""
    _, folder, _ = smoke_run
    series = pd.read_csv(folder / "series.csv")
    summary = json.loads((folder / "summary.json").read_text())
    params = json.loads((folder / "params.json").read_text())
    rate = np.polyfit(series["time_s"], series["strain"], 1)[0]
    scaling = params["derived"]["density_scaling"]
    assert scaling == summary["density_scaling"] > 1          # smoke resolution scales its masses
    rho = scaling * params["calibration"]["mortar_density_kg_m3"]
    d = params["derived"]["thickness_m"]                      # one mean mortar diameter (docs/specimen.md)
    p = 0.5 * summary["peak_stress_MPa"] * 1e6
    assert summary["inertial_number_at_peak"] == pytest.approx(rate * d * math.sqrt(rho / p), rel=0.01)
    assert summary["inertial_number_at_peak"] < 1e-3


def test_summary_agrees_with_series_and_files_are_complete(smoke_run):
    _, folder, _ = smoke_run
    assert sorted(os.listdir(folder)) == ["params.json", "series.csv", "specimen.png", "summary.json"]
    series = pd.read_csv(folder / "series.csv")
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["peak_stress_MPa"] == pytest.approx(series["stress_MPa"].max())
    assert summary["strain_at_peak"] == pytest.approx(series["strain"][series["stress_MPa"].idxmax()])
    assert summary["steps"] == series["iteration"].iloc[-1]
    assert summary["bonds_broken_at_end"] == series["broken_bonds"].iloc[-1]
    assert summary["inertial_number_at_peak"] < 1e-3
    # Table 1's post-peak exponent of this run's own curve, refitted here; series.csv holds 9 significant
    # digits (analysis/io.write_csv), which moves the least-squares m by ~1e-7 of itself
    refit = stress_strain.fit_two_stage(series["strain"], series["stress_MPa"])
    assert summary["post_peak_exponent_m"] == pytest.approx(refit["m"], rel=1e-6) and summary["post_peak_exponent_m"] > 0
    # top and bottom platens carry the same load in a quasi-static test
    s = series[series["stress_MPa"] > 0.3 * series["stress_MPa"].max()]
    assert np.median(np.abs(s["stress_top_MPa"] - s["stress_bottom_MPa"]) / s["stress_MPa"]) < 0.1
    params = json.loads((folder / "params.json").read_text())
    assert params["parameters"]["seed"] == 7 and params["provenance"]["yade_version"].startswith("2023")
    # the code's commit, as git tells it here (None outside a checkout of this repository)
    try:
        head = subprocess.run(["git", "-C", ROOT, "rev-parse", "--show-toplevel", "HEAD"], capture_output=True, text=True)
        lines = head.stdout.splitlines()
        ours = head.returncode == 0 and os.path.realpath(lines[0]) == os.path.realpath(ROOT)
        commit = lines[1] if ours else None
        # tracked files differ from that commit: git diff's exit status, asked another way than lib/results does
        modified = (subprocess.run(["git", "-C", ROOT, "diff", "--quiet", "HEAD"]).returncode == 1) if ours else None
    except OSError:  # no git
        commit = modified = None
    assert params["provenance"]["commit"] == commit
    assert params["provenance"]["modified"] is modified


def test_the_stress_is_the_platens_contact_force_over_width_times_thickness(smoke_run):
    # force over area from the bodies: each platen's reaction summed over its contacts (not the script's
    # O.forces), over the specimen's width x out-of-plane thickness, averaged over the two platens
    _, folder, _ = smoke_run
    series = pd.read_csv(folder / "series.csv")
    derived = json.loads((folder / "params.json").read_text())["derived"]
    area_m2 = derived["width_m"] * derived["thickness_m"]
    # the thickness is one fine sphere's diameter (lib/specimen.py), the width the specimen's 50 mm
    assert 0.5 < derived["thickness_m"] / (2 * derived["fine_radius_m"]) < 2 and derived["width_m"] > 0
    loaded = series[series["stress_MPa"] > 0.1 * series["stress_MPa"].max()]
    assert len(loaded) > 10
    for platen in ("top", "bottom"):
        expected = loaded[f"contact_force_{platen}_N"] / area_m2 / 1e6
        assert np.allclose(loaded[f"stress_{platen}_MPa"], expected, rtol=1e-3), platen
    mean = 0.5 * (loaded["contact_force_top_N"] + loaded["contact_force_bottom_N"]) / area_m2 / 1e6
    assert np.allclose(loaded["stress_MPa"], mean, rtol=1e-3)


def test_same_seed_gives_the_same_summary(smoke_run, tmp_path):
    _, folder, _ = smoke_run
    law = json.loads((folder / "params.json").read_text())["parameters"]["bond_law"]
    out = smoke(tmp_path, "run_name=b", "seed=7", *LAWS[law])
    assert out.returncode == 0, out.stderr[-2000:]
    a = json.loads((folder / "summary.json").read_text())
    b = json.loads((tmp_path / "specimen" / "b" / "summary.json").read_text())
    for key in ("peak_stress_MPa", "strain_at_peak", "steps", "n_fine", "n_coarse", "bonds_initial"):
        assert a[key] == b[key], key


@pytest.mark.parametrize("args, name", [
    (["strain_rate=-1"], "strain_rate"),
    (["gradation_passing_pct=(6, 9.5, 12.5, 17.5, 24.5, 34, 48, 40, 84, 95, 100)"], "gradation_passing_pct"),
    (["gradation_passing_pct=(6, 9.5, 12.5, 17.5, 24.5, 34, 48, 70, 84, 95, 120)"], "gradation_passing_pct"),
    (["resolution=huge"], "resolution"),
    (["stiffness=3"], "stiffness"),
    (["bond_law=glue"], "bond_law"),
    # the CohFrict file has none of Cpm's values: the first it lacks is named
    (["bond_law=cpm"], "shear_cohesion_Pa"),
    (["bond_law=cpm", "calibration=calibration/specimen/parameters_cpm.json", "bond_viscosity=100"], "bond_viscosity"),
])
def test_bad_parameters_stop_before_any_simulation(tmp_path, args, name):
    out = smoke(tmp_path, "run_name=bad", *args)
    assert out.returncode == 2, out.stdout[-1000:] + out.stderr[-1000:]
    assert name in out.stderr
    assert not (tmp_path / "specimen").exists(), "no results folder"


def test_unknown_table_column_stops_before_any_simulation(tmp_path):
    table = tmp_path / "bad.table"
    table.write_text("description resolution stiffness\nx 'smoke' 3\n")
    out = run_yade(SCRIPT, f"results_dir={tmp_path}", env={"YADE_BATCH": f"{table}:2"})
    assert out.returncode != 0 and "stiffness" in out.stderr
    assert not (tmp_path / "specimen").exists()


def test_a_run_driven_to_blow_up_fails_clearly_and_writes_no_summary(tmp_path):
    out = smoke(tmp_path, "run_name=boom", "dt_safety=40", "check_stable_dt=False")
    assert out.returncode == 3, out.stdout[-1000:] + out.stderr[-1000:]
    assert "simulation failed" in out.stderr
    assert not (tmp_path / "specimen" / "boom").exists()
    assert not any(p.name.endswith("summary.json") for p in tmp_path.rglob("*"))


def test_a_step_past_its_limit_is_stopped_during_the_run(tmp_path):
    # dt_safety=2.5 with the start-of-run refusal switched off: the specimen once ran to exit 0 with a
    # peak of 0.78 MPa (4.16 stable). The stepper raises dt by <= 5 % per 50 steps from its default, so the
    # step passes the stepper's own estimate after ~400 steps; re-checked during the run against the
    # bound the start applies to dt_safety (1), it stops the run there
    out = smoke(tmp_path, "run_name=fast", "dt_safety=2.5", "check_stable_dt=False")
    assert out.returncode == 3, out.stdout[-1000:] + out.stderr[-1000:]
    assert "x the critical step" in out.stderr and "stable below 1 x" in out.stderr, out.stderr[-1000:]
    assert not (tmp_path / "specimen" / "fast").exists()


def test_cpm_bonds_are_stress_free_springs_in_series_within_the_gap_cap():
    # lib/specimen.form_cpm_bonds on four pairs (tests/tools/cpm_bonds.py), each figure recomputed from the
    # bodies' radii and moduli
    out = run_yade("tests/tools/cpm_bonds.py", timeout=120)
    assert out.returncode == 0, out.stdout[-1500:] + out.stderr[-1500:]
    result = json.loads(next(line for line in out.stdout.splitlines() if line.startswith("RESULT "))[7:])
    pairs = result["pairs"]
    # the cap on a bond's gap, 0.2 x 2 x the smaller radius = 0.4 mm: 0.38 mm bonds, 0.42 mm does not
    assert pairs["mortar-stone"]["bonded"] and not pairs["mortar-stone-far"]["bonded"]
    assert result["counts"] == {"mortar-coarse": 1, "coarse-coarse": 1, "mortar-mortar": 1}
    assert result["intact"] == 3
    for name in ("mortar-stone", "stone-stone", "mortar-mortar"):
        pair = pairs[name]
        (r1, r2), (e1, e2) = pair["radii_m"], pair["young_Pa"]
        area = np.pi * min(r1, r2) ** 2
        assert pair["cross_section_m2"] == pytest.approx(area, rel=1e-12), name
        # the harmonic mean of the moduli, and each half of the bond of its own material, in series
        assert pair["E"] == pytest.approx(2 * e1 * e2 / (e1 + e2), rel=1e-12), name
        assert pair["kn"] == pytest.approx(area / (r1 / e1 + r2 / e2), rel=1e-12), name
        assert pair["ks"] / pair["kn"] == pytest.approx(pair["G"] / pair["E"], rel=1e-12), name
        assert pair["normal_force_N"] == 0.0, f"{name}: a bond across its gap starts stress-free"
    # a mortar sphere's bond to a stone is stiffer than Cpm's centre-to-centre bar of mortar-and-stone
    stone = pairs["mortar-stone"]
    assert stone["kn"] > 2 * stone["E"] * stone["cross_section_m2"] / (sum(stone["radii_m"]) + 0.38e-3)
    # the film between two stones: the onset and fracture strains and the cohesion x the film ratio
    film, mortar = pairs["stone-stone"], pairs["mortar-mortar"]
    ratio = json.loads(open(os.path.join(ROOT, "calibration/specimen/parameters_cpm.json")).read())["film_strength_ratio"]
    assert 0 < ratio < 1
    assert film["eps_crack_onset"] == pytest.approx(ratio * result["material_eps_crack_onset"], rel=1e-12)
    assert film["cohesion_Pa"] == pytest.approx(ratio * result["material_cohesion_Pa"], rel=1e-12)
    assert film["eps_fracture"] / film["eps_crack_onset"] == pytest.approx(mortar["eps_fracture"] / mortar["eps_crack_onset"])
    assert mortar["eps_crack_onset"] == pytest.approx(result["material_eps_crack_onset"], rel=1e-12)
