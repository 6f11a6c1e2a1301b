"""The two-stage stress-strain fit (Table 1) on synthetic curves with known coefficients."""
import json
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from analysis import stress_strain as ss
from analysis.io import AnalysisInputError
from conftest import ROOT


def synthetic_curve(a=90.0, b=-300.0, c=-2000.0, m=1.3, eps_end_factor=1.8, noise=0.02, seed=0):
    """A curve with a known cubic growth and a known power-law softening, plus noise (MPa)."""
    rng = np.random.default_rng(seed)
    grow = lambda e: a * e + b * e ** 2 + c * e ** 3  # noqa: E731
    # peak where the cubic's slope vanishes
    eps_p = max(np.roots([3 * c, 2 * b, a]).real)
    sig_p = grow(eps_p)
    pre = np.linspace(0, eps_p, 80)
    post = np.linspace(eps_p, eps_end_factor * eps_p, 60)[1:]
    strain = np.concatenate([pre, post])
    stress = np.concatenate([grow(pre), sig_p * (post / eps_p) ** (-m)])
    return strain, stress + noise * rng.standard_normal(strain.size), (eps_p, sig_p)


def test_recovers_known_coefficients_from_noisy_curve():
    strain, stress, (eps_p, sig_p) = synthetic_curve()
    fit = ss.fit_two_stage(strain, stress)
    assert fit["A_MPa"] == pytest.approx(90.0, rel=0.05)
    assert fit["m"] == pytest.approx(1.3, rel=0.05)
    assert fit["peak_stress_MPa"] == pytest.approx(sig_p, rel=0.02)
    assert fit["strain_at_peak"] == pytest.approx(eps_p, rel=0.1)
    assert fit["r2_fit_pre_peak"] > 0.99 and fit["r2_fit_post_peak"] > 0.95


def test_noise_lowers_r2():
    strain, clean, _ = synthetic_curve(noise=0.0)
    _, noisy, _ = synthetic_curve(noise=0.4)
    assert ss.fit_two_stage(strain, noisy)["r2_fit_pre_peak"] < ss.fit_two_stage(strain, clean)["r2_fit_pre_peak"]


def test_compare_with_reference_is_one_for_itself_and_lower_for_a_shifted_curve():
    strain, stress, _ = synthetic_curve(noise=0.0)
    same = ss.compare_with_reference(strain, stress, strain, stress)
    assert same["r2_pre_peak"] == pytest.approx(1.0) and same["r2_post_peak"] == pytest.approx(1.0)
    weaker = ss.compare_with_reference(strain, stress, strain, 0.8 * stress)
    assert weaker["r2_pre_peak"] < 0.99 and weaker["rmse_pre_peak_MPa"] > 0


@pytest.mark.parametrize("strain, stress, words", [
    (np.linspace(0, 0.1, 5), np.array([0, 1, 2, 1, 0.5]), "too few points"),
    (np.linspace(0, 0.1, 20), np.r_[np.linspace(0, 5, 10), [np.nan] * 10], "NaN"),
    (np.linspace(0, 0.1, 20), np.linspace(0, 5, 20), "no peak"),
])
def test_bad_curves_raise_clear_errors(strain, stress, words):
    with pytest.raises(AnalysisInputError, match=words):
        ss.fit_two_stage(strain, stress)


def test_cli_json_and_bad_column(tmp_path):
    strain, stress, _ = synthetic_curve()
    path = tmp_path / "curve.csv"
    pd.DataFrame({"strain": strain, "stress_MPa": stress}).to_csv(path, index=False)
    out = subprocess.run([sys.executable, "-m", "analysis", "fit-stress-strain", str(path), "--json"],
                         capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)["m"] == pytest.approx(1.3, rel=0.05)
    bad = subprocess.run([sys.executable, "-m", "analysis", "fit-stress-strain", str(path), "--stress-column", "sigma"],
                         capture_output=True, text=True, cwd=ROOT)
    assert bad.returncode == 2 and "sigma" in bad.stderr


def test_lab_curve_matches_the_published_fit():
    from calibration.specimen import lab_curve

    lab = lab_curve.lab_curve()
    fit = ss.fit_two_stage(lab["strain"], lab["stress_MPa"])
    assert fit["peak_stress_MPa"] == pytest.approx(5.37, abs=1e-6)
    assert fit["A_MPa"] == pytest.approx(88.195, rel=1e-3)
    assert fit["m"] == pytest.approx(1.14, rel=1e-3)
    assert lab["stress_MPa"].iloc[-1] == pytest.approx(0.5 * 5.37, rel=1e-6)
    shipped = pd.read_csv(f"{ROOT}/calibration/specimen/lab_curve.csv")
    np.testing.assert_allclose(shipped["stress_MPa"], lab["stress_MPa"], rtol=1e-6, atol=1e-9)


def test_calibration_targets_the_lab_curves_own_secant_modulus():
    # the lab growth segment is Table 1's 88195 kPa per unit strain (the ε² and ε³ terms are < 0.01 % of it), so
    # its secant at half the peak is that modulus; the nearest grid point gave 89.5 MPa
    from calibration.specimen.calibrate import lab_targets

    targets = lab_targets()
    assert targets["peak_stress_MPa"] == pytest.approx(5.37, abs=1e-6)
    assert targets["secant_modulus_at_half_peak_MPa"] == pytest.approx(88.195, rel=1e-4)


def test_secant_modulus_at_half_peak_is_interpolated_on_the_rising_branch():
    # 100 MPa per unit strain up to 5 MPa at 0.05, sampled every 0.007 (no sample at the half-peak strain 0.025),
    # then softening: the secant is 100 exactly; the nearest sample would give 2.5 / 0.028 = 89.3
    rise = np.arange(0.0, 0.05, 0.007)
    strain = np.concatenate([rise, [0.05], 0.05 + np.arange(1, 8) * 0.005])
    stress = np.concatenate([100.0 * rise, [5.0], 5.0 - 0.4 * np.arange(1, 8)])
    assert ss.secant_modulus_at_half_peak(strain, stress) == pytest.approx(100.0, rel=1e-12)


def test_seed_scatter_bound_recovers_the_scatter_it_is_given():
    """Runs = the reference + independent noise of SD s: the bound is 1 - n*s^2/SS_tot, the mean curve near 1."""
    strain, stress, _ = synthetic_curve(noise=0.0)
    rng = np.random.default_rng(3)
    s = 0.3
    runs = [(strain, stress + s * rng.standard_normal(strain.size)) for _ in range(60)]
    out = ss.seed_scatter(strain, stress, runs)
    i = int(np.argmax(stress))
    pre = stress[: i + 1]
    expected = 1 - (i + 1) * s ** 2 / np.sum((pre - pre.mean()) ** 2)
    assert out["r2_pre_peak_scatter_bound"] == pytest.approx(expected, abs=0.1 * (1 - expected))
    assert out["scatter_sd_pre_peak_MPa"] == pytest.approx(s, rel=0.05)
    assert out["r2_pre_peak_mean_curve"] > out["r2_pre_peak_scatter_bound"]
    assert out["r2_pre_peak_mean_curve"] > 0.99
    assert out["n_runs"] == 60 and out["n_reference_pre_peak_shared"] == i + 1


def test_seed_scatter_measures_scatter_not_bias():
    """Identical runs 20 % weaker than the reference: no scatter (bound 1), but a mean curve that misses."""
    strain, stress, _ = synthetic_curve(noise=0.0)
    out = ss.seed_scatter(strain, stress, [(strain, 0.8 * stress)] * 3)
    assert out["r2_pre_peak_scatter_bound"] == pytest.approx(1.0)
    assert out["r2_pre_peak_mean_curve"] < 0.99
    assert out["scatter_sd_post_peak_MPa"] == pytest.approx(0.0, abs=1e-12)


def test_seed_scatter_of_peak_strains_caps_one_runs_r2():
    """Runs whose strain axis is stretched by +-20 % (peaks at different strains): a bound well below 0.99."""
    strain, stress, _ = synthetic_curve(noise=0.0)
    runs = [(strain * f, stress) for f in (0.8, 0.9, 1.1, 1.2)]
    out = ss.seed_scatter(strain, stress, runs)
    assert out["r2_pre_peak_scatter_bound"] < 0.99
    assert out["r2_post_peak_scatter_bound"] < out["r2_pre_peak_scatter_bound"]


def test_seed_scatter_counts_only_points_two_runs_share():
    strain, stress, _ = synthetic_curve(noise=0.0)
    i = int(np.argmax(stress))
    short = strain <= strain[i]  # this run ends at the peak
    runs = [(strain, stress), (strain, 1.05 * stress), (strain[short], stress[short])]
    out = ss.seed_scatter(strain, stress, runs)
    assert out["n_reference_post_peak_shared"] == len(strain) - i  # the two long runs cover all of it
    two_short = [(strain[short], stress[short]), (strain[short], 1.05 * stress[short])]
    out = ss.seed_scatter(strain, stress, two_short)
    assert out["n_reference_post_peak_shared"] == 1 and np.isnan(out["r2_post_peak_scatter_bound"])


def test_seed_scatter_refuses_one_run_and_names_a_bad_one():
    strain, stress, _ = synthetic_curve(noise=0.0)
    with pytest.raises(AnalysisInputError, match="at least 2 runs"):
        ss.seed_scatter(strain, stress, [(strain, stress)])
    bad = stress.copy()
    bad[5] = np.nan
    with pytest.raises(AnalysisInputError, match="seed7.*NaN"):
        ss.seed_scatter(strain, stress, [(strain, stress), (strain, bad)], names=["seed6", "seed7"])


def test_specimen_scatter_cli_writes_its_json(tmp_path):
    strain, stress, _ = synthetic_curve(noise=0.0)
    ref = tmp_path / "lab.csv"
    pd.DataFrame({"strain": strain, "stress_MPa": stress}).to_csv(ref, index=False)
    files = []
    for k, f in enumerate((0.9, 1.0, 1.1)):
        path = tmp_path / f"seed{k}.csv"
        pd.DataFrame({"strain": strain, "stress_MPa": f * stress}).to_csv(path, index=False)
        files.append(str(path))
    out_file = tmp_path / "scatter.json"
    out = subprocess.run([sys.executable, "-m", "analysis", "specimen-scatter", *files, "--reference", str(ref),
                          "--out", str(out_file), "--json"], capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    printed = json.loads(out.stdout)
    assert printed["n_runs"] == 3 and printed["r2_pre_peak_mean_curve"] == pytest.approx(1.0)
    assert json.loads(out_file.read_text())["r2_pre_peak_scatter_bound"] == printed["r2_pre_peak_scatter_bound"]
    bad = subprocess.run([sys.executable, "-m", "analysis", "specimen-scatter", files[0], "--reference", str(ref)],
                         capture_output=True, text=True, cwd=ROOT)
    assert bad.returncode == 2 and "at least 2 runs" in bad.stderr


def test_specimen_scatter_adds_the_mean_curve_to_the_summary(tmp_path, capsys):
    from analysis.cli import main

    strain, stress, _ = synthetic_curve(noise=0.0)
    ref = tmp_path / "lab.csv"
    pd.DataFrame({"strain": strain, "stress_MPa": stress}).to_csv(ref, index=False)
    files, curves = [], []
    for k, f in enumerate((0.8, 1.05, 1.2)):  # mean 1.0167 x the reference: R^2 just below 1 in both stages
        path = tmp_path / f"seed{k}.csv"
        pd.DataFrame({"strain": strain, "stress_MPa": f * stress}).to_csv(path, index=False)
        files.append(str(path))
        curves.append((strain, f * stress))
    summary = tmp_path / "summary.json"
    summary.write_text(json.dumps({"runs": ["seed0"], "peak_stress_MPa": 5.4}))
    assert main(["specimen-scatter", *files, "--reference", str(ref), "--summary", str(summary)]) == 0
    merged = json.loads(summary.read_text())
    expected = ss.seed_scatter(strain, stress, curves)
    assert set(ss.MEAN_CURVE_KEYS) == {"r2_pre_peak_mean_curve", "r2_post_peak_mean_curve"}
    for key in ss.MEAN_CURVE_KEYS:
        assert merged[key] == pytest.approx(expected[key], rel=1e-12)
        assert 0.9 < merged[key] < 1.0
    # the mean curve, computed here: 1.0167 x the reference, R^2 = 1 - SS_res / SS_tot
    i = int(np.argmax(stress))
    pre = stress[: i + 1]
    r2_pre = 1 - np.sum((pre - np.mean([0.8, 1.05, 1.2]) * pre) ** 2) / np.sum((pre - pre.mean()) ** 2)
    assert merged["r2_pre_peak_mean_curve"] == pytest.approx(r2_pre, rel=1e-9)
    assert merged["runs"] == ["seed0"] and merged["peak_stress_MPa"] == 5.4, "the summary's own keys are kept"
    assert "r2_pre_peak_scatter_bound" not in merged, "only the mean curve's figures go to the summary"
    capsys.readouterr()


@pytest.mark.parametrize("content, why", [(None, "No such file"), ("{not json", "Expecting"), ("[1, 2]", "not a JSON object")])
def test_specimen_scatter_refuses_a_bad_summary_before_any_work(tmp_path, capsys, content, why):
    from analysis.cli import main

    summary = tmp_path / "summary.json"
    if content is not None:
        summary.write_text(content)
    # the reference does not exist either: the summary is checked first, and named
    assert main(["specimen-scatter", "a.csv", "b.csv", "--reference", str(tmp_path / "none.csv"),
                 "--summary", str(summary)]) == 2
    err = capsys.readouterr().err
    assert "--summary" in err and why in err
    if content is not None:
        assert summary.read_text() == content, "left as it was"
