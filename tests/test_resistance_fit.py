"""The Eq. 1 longitudinal-resistance fit (Sec. 2.2) on synthetic curves with known coefficients."""
import json
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from analysis import resistance as rs
from analysis.io import AnalysisInputError
from conftest import ROOT

# The paper's two fits (Q0 kN, B, Z, C, N).
MEASURED = (8.59, 17.55, 1.0, 30.01, 4.0 / 3.0)
SIMULATED = (2.63, 13.01, 1.0, 27.26, 4.0 / 3.0)


def noisy_curve(truth, y_max=6.0, step=0.1, noise=0.1, seed=0):
    rng = np.random.default_rng(seed)
    y = np.arange(0.0, y_max + step / 2, step)
    return y, rs.resistance_model(y, *truth) + noise * rng.standard_normal(y.size)


def test_model_is_eq1():
    y = np.array([0.0, 1.0, 16.0])
    # 8.59 - 17.55 y + 30.01 y^0.75 by hand: y = 1 -> 21.05, y = 16 -> 8.59 - 280.8 + 240.08
    np.testing.assert_allclose(rs.resistance_model(y, *MEASURED), [8.59, 21.05, 8.59 - 280.8 + 240.08])


@pytest.mark.parametrize("truth", [MEASURED, SIMULATED], ids=["measured", "simulated"])
def test_default_fit_recovers_the_paper_coefficients_from_noisy_data(truth):
    y, q = noisy_curve(truth)
    fit = rs.fit_resistance(y, q)
    assert (fit["Z"], fit["N"]) == (1.0, pytest.approx(4.0 / 3.0))
    assert fit["Q0_kN"] == pytest.approx(truth[0], abs=0.3)
    assert fit["B"] == pytest.approx(truth[1], rel=0.03)
    assert fit["C"] == pytest.approx(truth[3], rel=0.03)
    assert fit["rmse_kN"] == pytest.approx(0.1, rel=0.3)  # the noise level
    assert fit["r2"] > 0.99 and fit["n_points"] == len(y) and fit["free"] == []


@pytest.mark.parametrize("truth", [MEASURED, SIMULATED], ids=["measured", "simulated"])
def test_free_n_recovers_n_from_a_dense_curve(truth):
    y, q = noisy_curve(truth, step=0.02, seed=1)
    fit = rs.fit_resistance(y, q, n=2.0, free_n=True)  # started away from the truth
    assert fit["N"] == pytest.approx(4.0 / 3.0, rel=0.10)
    assert fit["Z"] == 1.0 and fit["free"] == ["N"] and fit["at_bound"] == []
    assert fit["stderr"]["N"] < 0.1


def test_free_z_recovers_z():
    truth = (8.59, 17.55, 1.3, 30.01, 4.0 / 3.0)
    y, q = noisy_curve(truth, step=0.02, seed=2)
    fit = rs.fit_resistance(y, q, free_z=True)
    assert fit["Z"] == pytest.approx(1.3, rel=0.05)
    assert fit["N"] == pytest.approx(4.0 / 3.0)


def test_freeing_both_exponents_is_reported_as_ill_conditioned():
    y, q = noisy_curve(MEASURED, seed=3)
    fixed = rs.fit_resistance(y, q)
    both = rs.fit_resistance(y, q, free_n=True, free_z=True)
    assert both["free"] == ["Z", "N"]
    assert both["Z"] > 1.0 / both["N"]  # the softening term is kept the higher power
    assert both["jacobian_condition"] > 100 * fixed["jacobian_condition"]
    assert both["stderr"]["B"] > 10 * fixed["stderr"]["B"]


def test_collinear_fixed_exponents_are_refused():
    y, q = noisy_curve(MEASURED)
    with pytest.raises(AnalysisInputError, match="collinear"):
        rs.fit_resistance(y, q, z=0.75)


@pytest.mark.parametrize("y, q, words", [
    (np.array([]), np.array([]), "empty"),
    (np.linspace(0, 1, 4), np.ones(4), "too few points"),
    (np.linspace(0, 6, 20), np.r_[np.ones(19), np.nan], "NaN"),
    (np.linspace(-1, 6, 20), np.ones(20), "negative displacements"),
    (np.r_[np.linspace(0, 3, 10), np.linspace(2, 6, 10)], np.ones(20), "not strictly increasing"),
])
def test_bad_input_raises_clear_errors(y, q, words):
    with pytest.raises(AnalysisInputError, match=words):
        rs.fit_resistance(y, q)


def test_compare_with_reference_uses_the_overlap_only():
    y, q = noisy_curve(MEASURED, noise=0.0)
    same = rs.compare_with_reference(y, q, y, q)
    assert same["r2_vs_measured"] == pytest.approx(1.0) and same["rmse_vs_measured_kN"] == pytest.approx(0.0)
    assert same["n"] == len(y)
    short = rs.compare_with_reference(y, q, y[y <= 3.0 + 1e-9], q[y <= 3.0 + 1e-9])
    assert short["n"] == int(np.sum(y <= 3.0 + 1e-9))
    # a curve offset by 1 kN: rmse is the offset
    shifted = rs.compare_with_reference(y, q, y, q + 1.0)
    assert shifted["rmse_vs_measured_kN"] == pytest.approx(1.0) and shifted["r2_vs_measured"] < 1.0


def test_correlation_sees_shape_not_level():
    y, q = noisy_curve(MEASURED, noise=0.0)
    fifth = rs.compare_with_reference(y, q, y, 0.2 * q)  # the shape at a fifth of the level
    assert fifth["correlation_vs_measured"] == pytest.approx(1.0)
    assert fifth["r2_vs_measured"] < 0, "far off in value"
    mirrored = rs.compare_with_reference(y, q, y, -q)
    assert mirrored["correlation_vs_measured"] == pytest.approx(-1.0)
    flat = rs.compare_with_reference(y, q, y, np.full_like(q, 3.0))
    assert np.isnan(flat["correlation_vs_measured"]), "no correlation of a constant"


def _run(*args):
    return subprocess.run([sys.executable, "-m", "analysis", "fit-resistance", *args],
                          capture_output=True, text=True, cwd=ROOT)


def test_cli_json_round_trip_with_reference(tmp_path):
    y, q = noisy_curve(SIMULATED, seed=4)
    path = tmp_path / "run.csv"
    pd.DataFrame({"displacement_mm": y, "resistance_kN": q}).to_csv(path, index=False)
    out = _run(str(path), "--reference", f"{ROOT}/calibration/resistance/insitu_curve.csv", "--json")
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout)
    assert result["B"] == pytest.approx(13.01, rel=0.03) and result["C"] == pytest.approx(27.26, rel=0.03)
    assert result["n"] == 61 and result["r2_vs_measured"] < 0.5  # the two paper curves differ by up to 6 kN
    free = _run(str(path), "--free-n", "--json")
    assert free.returncode == 0, free.stderr
    assert json.loads(free.stdout)["N"] == pytest.approx(4.0 / 3.0, rel=0.1)


def test_cli_bad_input_exits_2_with_a_message(tmp_path):
    path = tmp_path / "run.csv"
    pd.DataFrame({"displacement_mm": np.linspace(-1, 5, 30), "resistance_kN": np.ones(30)}).to_csv(path, index=False)
    bad = _run(str(path))
    assert bad.returncode == 2 and "negative displacements" in bad.stderr and "run.csv" in bad.stderr
    missing = _run(str(path), "--q-column", "force_kN")
    assert missing.returncode == 2 and "force_kN" in missing.stderr


def test_shipped_insitu_curve_is_the_papers_measured_fit():
    from calibration.resistance import insitu_curve as ic

    rebuilt = ic.insitu_curve()
    shipped = pd.read_csv(f"{ROOT}/calibration/resistance/insitu_curve.csv")
    assert list(shipped.columns) == ["displacement_mm", "resistance_kN"]
    np.testing.assert_allclose(shipped["displacement_mm"], rebuilt["displacement_mm"], atol=1e-12)
    np.testing.assert_allclose(shipped["resistance_kN"], rebuilt["resistance_kN"], rtol=1e-8)
    assert shipped["resistance_kN"].iloc[0] == pytest.approx(8.59)
    assert shipped["displacement_mm"].iloc[-1] == pytest.approx(6.0)
    fit = rs.fit_resistance(shipped["displacement_mm"], shipped["resistance_kN"])
    for key, value in zip(("Q0_kN", "B", "C"), (8.59, 17.55, 30.01)):
        assert fit[key] == pytest.approx(value, rel=1e-6)


def test_insitu_curve_maximum_is_the_closed_form():
    from calibration.resistance import insitu_curve as ic

    y_star, q_star = ic.curve_maximum()
    # Z = 1, N = 4/3: dQ/dy = -B + 0.75 C y^-0.25 = 0  ->  y* = (0.75 C / B)^4
    assert y_star == pytest.approx((0.75 * 30.01 / 17.55) ** 4, rel=1e-9)
    assert q_star == pytest.approx(rs.resistance_model(y_star, *MEASURED), rel=1e-12)
    assert np.all(ic.insitu_curve()["resistance_kN"] <= q_star + 1e-12)


def test_rate_equivalence_sees_a_3_percent_shift_through_stick_slip_noise():
    rng = np.random.default_rng(5)
    y = np.linspace(0, 6, 1201)
    base = 3.0 + 1.5 * (1 - np.exp(-y / 0.8))
    slow = base + rng.normal(0, 0.4, y.size)  # stick-slip scatter ~10 % of Q
    same = base + rng.normal(0, 0.4, y.size)
    shifted = 1.03 * base + rng.normal(0, 0.4, y.size)
    close = rs.rate_equivalence(y, same, y, slow)
    far = rs.rate_equivalence(y, shifted, y, slow)
    assert close["relative_difference"] < 0.02 < far["relative_difference"]
    assert far["relative_difference"] == pytest.approx(0.03, abs=0.012)
    assert far["level_difference"] == pytest.approx(0.03, abs=0.01), "3 % higher on the whole"
    assert abs(close["level_difference"]) < 0.01
    # the same curve with its events elsewhere: point by point they differ, their levels do not
    events = base + 0.8 * np.sin(2 * np.pi * y / 0.7)
    moved = base + 0.8 * np.sin(2 * np.pi * (y - 0.35) / 0.7)
    apart = rs.rate_equivalence(y, moved, y, events, window_mm=0.1)
    assert apart["relative_difference"] > 0.1 and abs(apart["level_difference"]) < 0.01
    # a shorter slow push: only where both have values, and the result says so
    short = rs.rate_equivalence(y, same, y[y <= 4.0], slow[y <= 4.0])
    assert short["y_range_mm"] == [0.5, 6.0] and short["compared_range_mm"] == [0.5, 4.0]
    assert short["n_points"] < close["n_points"]
    with pytest.raises(AnalysisInputError):
        rs.rate_equivalence(y, same, y[y < 0.3], slow[y < 0.3])


def _packing_pushes(rate_effect, packing_sd, path_sd, n, seed):
    """n packings pushed at two rates: a level of its own per packing (packing_sd), a level per push
    (path_sd: another path of the same chaotic push), stick-slip noise, and the slow push ``rate_effect``
    above the fast one."""
    rng = np.random.default_rng(seed)
    y = np.linspace(0, 6, 601)
    base = 3.0 + 4.0 * (1 - np.exp(-y / 1.5))
    fast, slow = [], []
    for _ in range(n):
        level = 1 + packing_sd * rng.standard_normal()
        fast.append((y, level * (1 + path_sd * rng.standard_normal()) * base + rng.normal(0, 0.4, y.size)))
        slow.append((y, level * (1 + rate_effect) * (1 + path_sd * rng.standard_normal()) * base
                     + rng.normal(0, 0.4, y.size)))
    return fast, slow


def test_rate_test_over_packings_recovers_a_rate_effect_beyond_the_packings_scatter():
    fast, slow = _packing_pushes(rate_effect=0.10, packing_sd=0.2, path_sd=0.01, n=5, seed=1)
    out = rs.rate_equivalence_seeds(fast, slow)
    # the fast push is ~1/1.1 - 1 = -9 % below the slow one, whatever the packings' own 20 % spread
    assert out["level_difference_mean"] == pytest.approx(1 / 1.1 - 1, abs=0.02)
    low, high = out["level_difference_ci"]
    assert low < out["level_difference_mean"] < high < 0
    assert out["p_no_rate_effect"] < 0.01 and not out["equivalent_within_tolerance"]
    assert out["level_seed_sd_fast"] > 0.05 and out["n_pairs"] == 5 and len(out["pairs"]) == 5
    assert out["mean_curves"]["level_difference"] == pytest.approx(out["level_difference_mean"], abs=0.03)


def test_rate_test_over_packings_shows_equivalence_only_when_the_paths_agree():
    fast, slow = _packing_pushes(rate_effect=0.0, packing_sd=0.2, path_sd=0.002, n=6, seed=2)
    assert rs.rate_equivalence_seeds(fast, slow)["equivalent_within_tolerance"]
    # no rate effect, but each push's path moves its level by 5 %: three packings cannot show 2 %
    fast, slow = _packing_pushes(rate_effect=0.0, packing_sd=0.2, path_sd=0.05, n=3, seed=3)
    out = rs.rate_equivalence_seeds(fast, slow)
    assert not out["equivalent_within_tolerance"]
    assert out["level_difference_ci"][0] < 0 < out["level_difference_ci"][1]  # nor a rate effect
    assert out["p_no_rate_effect"] > 0.05


def test_rate_test_over_packings_refuses_bad_input():
    fast, slow = _packing_pushes(rate_effect=0.0, packing_sd=0.1, path_sd=0.01, n=3, seed=4)
    with pytest.raises(AnalysisInputError, match="pair by packing"):
        rs.rate_equivalence_seeds(fast, slow[:2])
    with pytest.raises(AnalysisInputError, match="at least 2 pairs"):
        rs.rate_equivalence_seeds(fast[:1], slow[:1])
    with pytest.raises(AnalysisInputError, match="tolerance"):
        rs.rate_equivalence_seeds(fast, slow, tolerance=2.0)


def test_rate_test_over_packings_cli(tmp_path):
    fast, slow = _packing_pushes(rate_effect=0.10, packing_sd=0.2, path_sd=0.01, n=3, seed=5)
    paths = {}
    for name, curves in (("fast", fast), ("slow", slow)):
        paths[name] = []
        for k, (y, q) in enumerate(curves):
            path = tmp_path / f"{name}{k}.csv"
            pd.DataFrame({"displacement_mm": y, "resistance_kN": q}).to_csv(path, index=False)
            paths[name].append(str(path))
    out_file, figure = tmp_path / "rate_seeds.json", tmp_path / "rate_seeds.png"
    cmd = [sys.executable, "-m", "analysis", "resistance-rate-seeds", "--fast", *paths["fast"],
           "--slow", *paths["slow"], "--out", str(out_file), "--json", "--figure", str(figure)]
    done = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
    assert done.returncode == 0, done.stderr
    printed = json.loads(done.stdout)
    assert printed["level_difference_mean"] < -0.05 and printed["n_pairs"] == 3
    assert json.loads(out_file.read_text())["level_difference_ci"] == printed["level_difference_ci"]
    assert figure.read_bytes().startswith(b"\x89PNG")
    pd.DataFrame({"displacement_mm": [0.0, 1.0], "resistance_kN": [1.0, float("nan")]}).to_csv(
        tmp_path / "bad.csv", index=False)
    bad = subprocess.run(cmd[:5] + [str(tmp_path / "bad.csv")] + cmd[6:], capture_output=True, text=True, cwd=ROOT)
    assert bad.returncode == 2 and "bad.csv" in bad.stderr


def test_push_inertial_number():
    # I = v / n * sqrt(rho / p): 0.01 m/s on grains as dense as the pressure is high in Pa -> 0.01
    assert rs.push_inertial_number(0.01, 2500.0, 2500.0) == pytest.approx(0.01)
    assert rs.push_inertial_number(0.01, 2500.0, 2500.0, band_grains=10) == pytest.approx(0.001)
    assert rs.push_inertial_number(0.001, 2500.0, 4 * 2500.0) == pytest.approx(0.0005), "I ~ 1/sqrt(p)"
    with pytest.raises(AnalysisInputError, match="inertial number"):
        rs.push_inertial_number(0.01, 2500.0, 0.0)
