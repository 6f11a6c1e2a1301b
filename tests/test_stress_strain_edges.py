"""The stress-strain fit's edges (analysis/stress_strain.py): the peak rule on both sides of its constants, the
record checks and their messages, the fits recovering the parameters of curves drawn from their own models, the
comparisons and the seeds' scatter computed here from their definitions, and both commands in-process."""
import json
import math

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings, strategies as st

from analysis import stress_strain as ss
from analysis.cli import main
from analysis.io import AnalysisInputError

MIN = ss.MIN_POINTS_PER_STAGE
DROP = ss.MIN_POST_PEAK_DROP
# deterministic (the same examples every run, also under mutmut), nothing written to the working folder
PROPERTY = settings(max_examples=15, deadline=None, derandomize=True, database=None)


def table1_curve(a, b, c, m, n_pre=40, n_post=30, end_factor=1.8):
    """A curve of the model itself: the cubic A e + B e^2 + C e^3 up to where its slope vanishes (the peak),
    then sigma_p (e / e_p)^-m. Returns strain, stress, the peak's index, strain and stress."""
    eps_p = min(r.real for r in np.roots([3 * c, 2 * b, a]) if abs(r.imag) < 1e-12 and r.real > 0)
    sig_p = a * eps_p + b * eps_p ** 2 + c * eps_p ** 3
    pre = np.linspace(0.0, eps_p, n_pre)
    post = np.linspace(eps_p, end_factor * eps_p, n_post + 1)[1:]
    strain = np.concatenate([pre, post])
    stress = np.concatenate([a * pre + b * pre ** 2 + c * pre ** 3, sig_p * (post / eps_p) ** (-m)])
    return strain, stress, n_pre - 1, eps_p, sig_p


def peaked(n_rise, n_fall, peak=10.0, last_fraction=0.5):
    """Strain 0, 0.001, ...; stress rising linearly over ``n_rise`` points to ``peak`` at the last of them, then
    ``n_fall`` more points falling linearly to ``last_fraction`` x peak."""
    rise = peak * np.arange(1, n_rise + 1) / n_rise
    fall = peak * np.linspace(1.0, last_fraction, n_fall + 1)[1:]
    stress = np.concatenate([rise, fall])
    return 0.001 * np.arange(stress.size), stress


# --- r_squared -----------------------------------------------------------------------------------------------

def test_r_squared_is_one_minus_the_residual_over_the_total_sum_of_squares():
    observed, predicted = [1.0, 2.0, 3.0, 6.0], [1.5, 2.0, 2.0, 6.0]
    # mean 3: SS_tot = 4 + 1 + 0 + 9 = 14; SS_res = 0.25 + 0 + 1 + 0 = 1.25
    assert ss.r_squared(observed, predicted) == pytest.approx(1 - 1.25 / 14, rel=1e-14)
    assert ss.r_squared(observed, observed) == 1.0


def test_r_squared_of_a_constant_observation_is_undefined_not_one():
    assert math.isnan(ss.r_squared([2.0, 2.0, 2.0], [2.0, 2.0, 2.0]))
    # SS_tot of exactly 1 (observed 0, 1, 0, 1 about 0.5) is a number, not the undefined case
    assert ss.r_squared([0.0, 1.0, 0.0, 1.0], [0.5, 0.5, 0.5, 0.5]) == pytest.approx(0.0, abs=1e-15)


# --- the record checks -----------------------------------------------------------------------------------------

def test_a_record_needs_two_stages_of_points():
    strain, stress = peaked(MIN, MIN)
    assert strain.size == 2 * MIN
    assert ss.find_peak(strain, stress) == MIN - 1  # exactly enough points
    with pytest.raises(AnalysisInputError, match=rf"too few points \({2 * MIN - 1}\); need at least {2 * MIN}"):
        ss.secant_modulus_at_half_peak(strain[:-1], stress[:-1])


@pytest.mark.parametrize("bad", ["strain", "stress"])
def test_a_non_finite_value_is_named_by_its_column(bad):
    strain, stress = peaked(6, 6)
    columns = {"strain": strain.copy(), "stress": stress.copy()}
    columns[bad][3] = np.nan
    with pytest.raises(AnalysisInputError, match=rf"^{bad} contains NaN or infinite values \(1 of 12"):
        ss.fit_two_stage(columns["strain"], columns["stress"])


def test_a_strain_that_goes_back_is_refused_at_its_row():
    strain, stress = peaked(6, 6)
    strain[7] = 0.0035  # row 7 after row 6's 0.006
    with pytest.raises(AnalysisInputError,
                       match=r"must not decrease along the record: row 7 has 0\.0035 after 0\.006 \(sort the file"):
        ss.fit_two_stage(strain, stress)
    strain[9] = 0.001  # a second step back later: the first is named
    with pytest.raises(AnalysisInputError, match=r"row 7 has 0\.0035 after 0\.006"):
        ss.fit_two_stage(strain, stress)


def test_a_strain_that_stays_is_not_going_back():
    strain, stress = peaked(6, 6)
    strain[8] = strain[7]  # two samples at one strain (a logger faster than the press)
    assert ss.fit_two_stage(strain, stress)["n_pre"] == 6


# --- the peak rule, each condition on both sides of its edge ------------------------------------------------------

def test_a_peak_needs_a_rise_over_min_points():
    strain, stress = peaked(MIN, 8)
    assert ss.find_peak(strain, stress) == MIN - 1
    strain, stress = peaked(MIN - 1, 8)
    with pytest.raises(AnalysisInputError, match=rf"rise over >= {MIN} points .*\(maximum 10 at point {MIN - 2} of "
                                                 rf"{MIN - 1 + 8}\)"):
        ss.find_peak(strain, stress)


def test_a_peak_needs_min_points_from_it_on():
    strain, stress = peaked(8, MIN - 1)  # the peak and MIN - 1 after it: MIN points from the peak on
    assert ss.find_peak(strain, stress) == 7
    strain, stress = peaked(9, MIN - 2)
    with pytest.raises(AnalysisInputError, match=rf"then fall by >= 5% over >= {MIN} points"):
        ss.find_peak(strain, stress)


def test_a_peak_needs_the_curve_to_fall_by_the_drop():
    peak = 10.0
    strain, stress = peaked(6, 6, peak=peak)
    stress[6:] = peak  # flat after the peak ...
    stress[-1] = (1 - DROP) * peak  # ... down to exactly the drop at the end
    assert ss.find_peak(strain, stress) == 5
    stress[-1] = np.nextafter((1 - DROP) * peak, peak)  # a hair less than the drop
    with pytest.raises(AnalysisInputError, match=rf"fall by >= {100 * DROP:.0f}%"):
        ss.find_peak(strain, stress)
    stress[-1] = (1 - DROP / 2) * peak  # half the drop
    with pytest.raises(AnalysisInputError, match="no peak"):
        ss.find_peak(strain, stress)


def test_the_peak_message_states_the_rule_and_the_maximum():
    strain = 0.001 * np.arange(10)
    stress = np.linspace(1.0, 4.0, 10)  # rises to the end: no peak
    with pytest.raises(AnalysisInputError) as info:
        ss.find_peak(strain, stress)
    assert str(info.value) == (f"no peak: the curve must rise over >= {MIN} points and then fall by >= 5% over "
                               f">= {MIN} points (maximum 4 at point 9 of 10)")


def test_a_curve_never_above_zero_has_no_peak():
    strain, stress = peaked(6, 6, peak=1.0)
    stress = stress - 1.0  # the same shape, its top at exactly 0
    with pytest.raises(AnalysisInputError, match=r"^no peak: stress is never positive$"):
        ss.find_peak(strain, stress)
    with pytest.raises(AnalysisInputError, match="never positive"):
        ss.find_peak(strain, -np.abs(stress) - 1.0)


def test_a_small_positive_peak_is_a_peak():
    # a weak specimen: 0.2 MPa at its peak (all of it below 1 MPa)
    strain, stress = peaked(6, 6, peak=0.2)
    assert ss.find_peak(strain, stress) == 5
    assert ss.fit_two_stage(strain, stress)["peak_stress_MPa"] == pytest.approx(0.2)


# --- the models and the fits ---------------------------------------------------------------------------------------

def test_the_models_are_table_1s_formulas():
    e = [0.0, 0.01, 0.02]
    np.testing.assert_allclose(ss.pre_peak_model(e, 90.0, -300.0, -2000.0),
                               [0.0, 0.9 - 0.03 - 0.002, 1.8 - 0.12 - 0.016], rtol=1e-14)
    # sigma_p (e / e_p)^-m: at e_p the peak, at 2 e_p the peak / 2^m
    np.testing.assert_allclose(ss.post_peak_model([0.02, 0.04], 0.02, 5.0, 1.5), [5.0, 5.0 / 2 ** 1.5], rtol=1e-14)


@PROPERTY
@given(a=st.floats(40.0, 400.0), b=st.floats(-3000.0, 3000.0), c_frac=st.floats(0.2, 5.0), m=st.floats(0.1, 8.0))
def test_the_two_stage_fit_recovers_the_parameters_of_its_own_model(a, b, c_frac, m):
    # C < 0 with a peak at positive strain; C scaled so that the peak lies near 1-10 % strain
    c = -c_frac * a / 0.03 ** 2
    strain, stress, i, eps_p, sig_p = table1_curve(a, b, c, m)
    fit = ss.fit_two_stage(strain, stress)
    assert fit["strain_at_peak"] == eps_p
    assert fit["peak_stress_MPa"] == pytest.approx(sig_p, rel=1e-12)
    scale = abs(a) + abs(b) * eps_p + abs(c) * eps_p ** 2  # the terms' sizes at the peak
    assert abs(fit["A_MPa"] - a) < 1e-6 * scale
    assert abs(fit["B_MPa"] - b) * eps_p < 1e-6 * scale
    assert abs(fit["C_MPa"] - c) * eps_p ** 2 < 1e-6 * scale
    assert fit["m"] == pytest.approx(m, rel=1e-5)
    assert fit["r2_fit_pre_peak"] == pytest.approx(1.0, abs=1e-9)
    assert fit["r2_fit_post_peak"] == pytest.approx(1.0, abs=1e-9)
    assert (fit["n_pre"], fit["n_post"]) == (i + 1, strain.size - i)


def test_the_stages_share_the_peak_and_their_r2_are_against_the_curve():
    strain, stress, i, eps_p, sig_p = table1_curve(90.0, -300.0, -20000.0, 1.3)
    rng = np.random.default_rng(7)
    noisy = stress + 0.05 * rng.standard_normal(stress.size)
    noisy[i] = sig_p + 0.2  # the peak stays the maximum
    fit = ss.fit_two_stage(strain, noisy)
    assert (fit["n_pre"], fit["n_post"]) == (i + 1, strain.size - i)
    # the pre-peak coefficients are the least squares over the points up to and with the peak
    design = np.column_stack([strain[: i + 1], strain[: i + 1] ** 2, strain[: i + 1] ** 3])
    coef = np.linalg.lstsq(design, noisy[: i + 1], rcond=None)[0]
    np.testing.assert_allclose([fit["A_MPa"], fit["B_MPa"], fit["C_MPa"]], coef, rtol=1e-8)
    pre_res = noisy[: i + 1] - design @ coef
    pre = noisy[: i + 1]
    assert fit["r2_fit_pre_peak"] == pytest.approx(1 - pre_res @ pre_res / np.sum((pre - pre.mean()) ** 2), rel=1e-10)
    # the post-peak R^2 over the points from the peak on, the peak among them
    post, model = noisy[i:], fit["peak_stress_MPa"] * (strain[i:] / fit["strain_at_peak"]) ** -fit["m"]
    assert fit["r2_fit_post_peak"] == pytest.approx(1 - np.sum((post - model) ** 2) / np.sum((post - post.mean()) ** 2),
                                                    rel=1e-10)
    # and m is the least-squares exponent there: either side of it fits worse
    def sse(m):
        return np.sum((post - fit["peak_stress_MPa"] * (strain[i:] / fit["strain_at_peak"]) ** -m) ** 2)

    assert sse(fit["m"]) < min(sse(fit["m"] - 1e-3), sse(fit["m"] + 1e-3))


@pytest.mark.parametrize("m", [0.05, 0.5, 12.0, 49.0])
def test_the_softening_exponent_is_recovered_across_its_range(m):
    strain, stress, i, eps_p, sig_p = table1_curve(90.0, 0.0, -30000.0, m, end_factor=3.0)
    assert ss.fit_post_peak(strain[i:], stress[i:], eps_p, sig_p) == pytest.approx(m, rel=1e-5)


def test_a_softening_steeper_than_the_bound_stops_at_it():
    strain, stress, i, eps_p, sig_p = table1_curve(90.0, 0.0, -30000.0, 60.0, end_factor=1.2)
    assert ss.fit_post_peak(strain[i:], stress[i:], eps_p, sig_p) == pytest.approx(50.0)


# --- the secant modulus -----------------------------------------------------------------------------------------------

def test_the_secant_modulus_reads_the_half_peak_on_the_running_maximum():
    # a rise with a dip (a crack that closes again) before the peak of 10 at point 6
    strain = 0.01 * np.arange(10)
    stress = np.array([0.0, 3.0, 6.0, 4.0, 7.0, 8.0, 10.0, 9.0, 8.0, 7.0])
    # half the peak, 5, is first reached between 3.0 at 0.01 and 6.0 at 0.02: 0.01 + 0.01 * 2/3
    assert ss.secant_modulus_at_half_peak(strain, stress) == pytest.approx(5.0 / (0.01 + 0.01 * 2 / 3), rel=1e-12)


def test_the_secant_modulus_uses_the_peak_point_itself():
    # half the peak lies between the last point before the peak and the peak
    strain = 0.01 * np.arange(8)
    stress = np.array([0.0, 0.5, 1.0, 1.5, 10.0, 9.0, 8.0, 7.0])
    assert ss.secant_modulus_at_half_peak(strain, stress) == pytest.approx(5.0 / (0.03 + 0.01 * 3.5 / 8.5), rel=1e-12)


# --- compare_with_reference -----------------------------------------------------------------------------------------

def test_the_comparison_splits_at_the_reference_peak_and_scores_each_stage():
    strain, stress, i, _, _ = table1_curve(90.0, -300.0, -20000.0, 1.3)
    offset = 0.1 * np.sin(np.arange(stress.size))  # of either sign
    out = ss.compare_with_reference(strain, stress, strain, stress + offset)
    assert (out["n_reference_pre"], out["n_reference_post"]) == (i + 1, strain.size - i)  # the peak in both
    for stage, part in (("pre_peak", slice(0, i + 1)), ("post_peak", slice(i, None))):
        ref, d = stress[part], offset[part]
        assert out[f"rmse_{stage}_MPa"] == pytest.approx(np.sqrt(np.mean(d ** 2)), rel=1e-10)
        assert out[f"r2_{stage}"] == pytest.approx(1 - np.sum(d ** 2) / np.sum((ref - ref.mean()) ** 2), rel=1e-10)


def test_the_comparison_scores_only_where_the_curve_reaches():
    strain, stress, i, _, _ = table1_curve(90.0, -300.0, -20000.0, 1.3)
    # a run that ends MIN points after the reference's peak: the post-peak stage just scored
    end = i + MIN - 1
    out = ss.compare_with_reference(strain, stress, strain[: end + 1], stress[: end + 1])
    assert out["n_reference_post"] == MIN and out["rmse_post_peak_MPa"] == pytest.approx(0.0, abs=1e-12)
    assert out["n_reference_pre"] == i + 1
    # one point less: too few to score, NaN (not a number that looks like a score)
    out = ss.compare_with_reference(strain, stress, strain[:end], stress[:end])
    assert out["n_reference_post"] == MIN - 1
    assert math.isnan(out["r2_post_peak"]) and math.isnan(out["rmse_post_peak_MPa"])
    assert out["r2_pre_peak"] == pytest.approx(1.0)


def test_the_comparison_interpolates_a_curve_sampled_elsewhere():
    # the reference on a coarse grid, the run the same straight-then-falling line on a finer one
    ref_strain = 0.01 * np.arange(12)
    ref_stress = np.minimum(20 * ref_strain, 1.2 - 10 * (ref_strain - 0.06))
    strain = 0.0025 * np.arange(45)
    stress = np.minimum(20 * strain, 1.2 - 10 * (strain - 0.06)) + 0.05
    out = ss.compare_with_reference(ref_strain, ref_stress, strain, stress)
    assert out["rmse_pre_peak_MPa"] == pytest.approx(0.05) and out["rmse_post_peak_MPa"] == pytest.approx(0.05)
    assert (out["n_reference_pre"], out["n_reference_post"]) == (7, 6)  # the peak at 0.06 in both


# --- seed_scatter --------------------------------------------------------------------------------------------------

def test_two_runs_either_side_of_the_reference_give_the_bound_from_their_variance():
    strain, stress, i, _, _ = table1_curve(90.0, -300.0, -20000.0, 1.3)
    d = 0.05 + 0.02 * np.cos(np.arange(stress.size))
    out = ss.seed_scatter(strain, stress, [(strain, stress + d), (strain, stress - d)])
    # at each point the two runs' sample variance (n - 1 = 1) is (2 d^2) / 1; their mean is the reference
    for stage, part in (("pre_peak", slice(0, i + 1)), ("post_peak", slice(i, None))):
        ref, var = stress[part], 2 * d[part] ** 2
        assert out[f"r2_{stage}_scatter_bound"] == pytest.approx(1 - var.sum() / np.sum((ref - ref.mean()) ** 2),
                                                                 rel=1e-10)
        assert out[f"scatter_sd_{stage}_MPa"] == pytest.approx(np.sqrt(var.mean()), rel=1e-10)
        assert out[f"r2_{stage}_mean_curve"] == pytest.approx(1.0, abs=1e-12)
    assert out["n_reference_pre_peak_shared"] == i + 1 and out["n_reference_post_peak_shared"] == strain.size - i
    assert out["n_runs"] == 2


def test_the_scatter_bound_holds_for_stresses_below_one_mpa():
    # a weak material (kPa-range stresses in MPa): its SS_tot is far below 1, and still a bound
    strain, stress, i, _, _ = table1_curve(0.9, -3.0, -200.0, 1.3)
    assert np.sum((stress[: i + 1] - stress[: i + 1].mean()) ** 2) < 1
    out = ss.seed_scatter(strain, stress, [(strain, 1.01 * stress), (strain, 0.99 * stress)])
    pre = stress[: i + 1]
    var = 2 * (0.01 * pre) ** 2
    assert out["r2_pre_peak_scatter_bound"] == pytest.approx(1 - var.sum() / np.sum((pre - pre.mean()) ** 2), rel=1e-9)


def test_a_flat_stage_has_no_scatter_bound():
    # the reference holds its peak to the end: its post-peak stage has no spread to compare with
    strain = 0.001 * np.arange(16)
    stress = np.minimum(1000 * strain, 6.0)
    out = ss.seed_scatter(strain, stress, [(strain, stress + 0.1), (strain, stress - 0.1)])
    assert out["n_reference_post_peak_shared"] == 16 - 6
    assert math.isnan(out["r2_post_peak_scatter_bound"]) and math.isnan(out["r2_post_peak_mean_curve"])
    assert out["scatter_sd_post_peak_MPa"] == pytest.approx(0.1 * np.sqrt(2))
    assert math.isfinite(out["r2_pre_peak_scatter_bound"])


def test_the_scatter_needs_min_points_shared_per_stage():
    strain, stress, i, _, _ = table1_curve(90.0, -300.0, -20000.0, 1.3)
    # runs that start at the reference's strain MIN points before its peak (inclusive): pre-peak just scored
    start = i - MIN + 1
    runs = [(strain[start:], 1.01 * stress[start:]), (strain[start:], 0.99 * stress[start:])]
    out = ss.seed_scatter(strain, stress, runs)
    assert out["n_reference_pre_peak_shared"] == MIN and math.isfinite(out["r2_pre_peak_scatter_bound"])
    runs = [(strain[start + 1:], 1.01 * stress[start + 1:]), (strain[start + 1:], 0.99 * stress[start + 1:])]
    out = ss.seed_scatter(strain, stress, runs)
    assert out["n_reference_pre_peak_shared"] == MIN - 1
    assert all(math.isnan(out[k]) for k in ("r2_pre_peak_scatter_bound", "r2_pre_peak_mean_curve",
                                            "scatter_sd_pre_peak_MPa"))
    # the post-peak stage is still scored after the pre-peak stage was not
    assert math.isfinite(out["r2_post_peak_scatter_bound"]) and out["r2_post_peak_mean_curve"] == pytest.approx(1.0)


def test_the_scatter_takes_two_runs_and_names_a_bad_run_by_its_number():
    strain, stress, _, _, _ = table1_curve(90.0, -300.0, -20000.0, 1.3)
    assert ss.seed_scatter(strain, stress, [(strain, stress), (strain, stress)])["n_runs"] == 2
    back = strain.copy()
    back[10] = back[8]
    with pytest.raises(AnalysisInputError, match=r"^run 3: strain must not decrease along the record: row 10"):
        ss.seed_scatter(strain, stress, [(strain, stress), (strain, stress), (back, stress)])


# --- the commands, in-process ----------------------------------------------------------------------------------------

def _write(path, strain, stress, columns=("strain", "stress_MPa")):
    pd.DataFrame({columns[0]: strain, columns[1]: stress}).to_csv(path, index=False)
    return str(path)


def test_fit_stress_strain_prints_the_fit_and_the_comparison(tmp_path, capsys):
    strain, stress, i, eps_p, sig_p = table1_curve(90.0, -300.0, -20000.0, 1.3)
    run = _write(tmp_path / "run.csv", strain, stress)
    ref = _write(tmp_path / "lab.csv", strain, 1.1 * stress)
    assert main(["fit-stress-strain", run, "--json", "--reference", ref]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed["m"] == pytest.approx(1.3, rel=1e-5) and printed["peak_stress_MPa"] == pytest.approx(sig_p)
    # the run is the reference / 1.1: rmse over the pre-peak points is 0.1 / 1.1 of their RMS
    pre = 1.1 * stress[: i + 1]
    assert printed["rmse_pre_peak_MPa"] == pytest.approx(np.sqrt(np.mean((pre / 11) ** 2)), rel=1e-9)
    assert printed["n_reference_pre"] == i + 1 and printed["n_pre"] == i + 1
    assert main(["fit-stress-strain", run]) == 0  # without --json: aligned key: value lines, no comparison
    lines = capsys.readouterr().out.splitlines()
    assert f"{'m':>24}: {printed['m']:.6g}" in lines and not any("r2_pre_peak:" in line for line in lines)


def test_fit_stress_strain_reads_the_columns_it_is_told(tmp_path, capsys):
    strain, stress, _, _, sig_p = table1_curve(90.0, -300.0, -20000.0, 1.3)
    path = _write(tmp_path / "run.csv", strain, stress, columns=("eps", "sigma"))
    assert main(["fit-stress-strain", path, "--strain-column", "eps", "--stress-column", "sigma", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["peak_stress_MPa"] == pytest.approx(sig_p)
    assert main(["fit-stress-strain", path]) == 2
    assert "no column 'strain', 'stress_MPa'" in capsys.readouterr().err


def test_fit_stress_strain_names_the_file_of_a_short_record(tmp_path, capsys):
    one = _write(tmp_path / "one.csv", [0.0], [1.0])
    assert main(["fit-stress-strain", one]) == 2
    assert "one.csv: 1 finite rows in ['strain', 'stress_MPa'], need 2" in capsys.readouterr().err
    two = _write(tmp_path / "two.csv", [0.0, 0.01], [0.0, 1.0])
    assert main(["fit-stress-strain", two]) == 2
    assert f"two.csv: too few points (2); need at least {2 * MIN}" in capsys.readouterr().err


def test_specimen_scatter_prints_and_writes_its_result(tmp_path, capsys):
    strain, stress, i, _, _ = table1_curve(90.0, -300.0, -20000.0, 1.3)
    ref = _write(tmp_path / "lab.csv", strain, stress)
    runs = [_write(tmp_path / f"seed{k}.csv", strain, f * stress) for k, f in enumerate((0.95, 1.05))]
    out = tmp_path / "scatter.json"
    assert main(["specimen-scatter", *runs, "--reference", ref, "--out", str(out), "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed["runs"] == runs and printed["reference"] == ref and printed["n_runs"] == 2
    pre = stress[: i + 1]
    var = 2 * (0.05 * pre) ** 2
    assert printed["r2_pre_peak_scatter_bound"] == pytest.approx(1 - var.sum() / np.sum((pre - pre.mean()) ** 2),
                                                                 rel=1e-9)
    assert json.loads(out.read_text()) == printed
    assert main(["specimen-scatter", *runs, "--reference", ref]) == 0  # no --summary, no --out: printed only
    assert f"{'n_runs':>24}: 2" in capsys.readouterr().out.splitlines()


def test_specimen_scatter_reads_the_columns_it_is_told(tmp_path, capsys):
    strain, stress, _, _, _ = table1_curve(90.0, -300.0, -20000.0, 1.3)
    cols = ("eps", "sigma")
    ref = _write(tmp_path / "lab.csv", strain, stress, cols)
    runs = [_write(tmp_path / f"seed{k}.csv", strain, stress, cols) for k in range(2)]
    assert main(["specimen-scatter", *runs, "--reference", ref, "--strain-column", "eps", "--stress-column", "sigma",
                 "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["r2_pre_peak_mean_curve"] == pytest.approx(1.0)
    assert main(["specimen-scatter", *runs, "--reference", ref]) == 2
    assert "lab.csv: no column 'strain', 'stress_MPa'" in capsys.readouterr().err


def test_specimen_scatter_names_the_file_of_a_bad_run_or_a_short_reference(tmp_path, capsys):
    strain, stress, _, _, _ = table1_curve(90.0, -300.0, -20000.0, 1.3)
    ref = _write(tmp_path / "lab.csv", strain, stress)
    good = _write(tmp_path / "seed0.csv", strain, stress)
    back = strain.copy()
    back[10] = back[8]
    bad = _write(tmp_path / "seed1.csv", back, stress)
    assert main(["specimen-scatter", good, bad, "--reference", ref]) == 2
    assert f"{bad}: strain must not decrease along the record: row 10" in capsys.readouterr().err
    one = _write(tmp_path / "one.csv", [0.0], [1.0])
    assert main(["specimen-scatter", good, one, "--reference", ref]) == 2
    assert "one.csv: 1 finite rows" in capsys.readouterr().err
    assert main(["specimen-scatter", good, good, "--reference", one]) == 2
    assert "one.csv: 1 finite rows in ['strain', 'stress_MPa'], need 2" in capsys.readouterr().err
    two = _write(tmp_path / "two.csv", [0.0, 0.01], [0.0, 1.0])
    assert main(["specimen-scatter", good, good, "--reference", two]) == 2
    assert f"too few points (2); need at least {2 * MIN}" in capsys.readouterr().err
    assert main(["specimen-scatter", good, two, "--reference", ref]) == 2
    assert f"{two}: too few points (2)" in capsys.readouterr().err


def test_specimen_scatter_needs_a_reference(capsys):
    with pytest.raises(SystemExit) as info:
        main(["specimen-scatter", "a.csv", "b.csv"])
    assert info.value.code == 2 and "--reference" in capsys.readouterr().err
