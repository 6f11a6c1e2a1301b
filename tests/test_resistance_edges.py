"""The Eq. 1 resistance fit's and the rate test's edges (analysis/resistance.py): the checks on both sides of their
constants and their messages, the fits recovering the parameters of curves drawn from Eq. 1 itself (fixed and free
exponents, their bounds), the standard errors against the textbook formulas, the comparisons and running means
computed here from their definitions, the rate test's interval and verdict, and the three commands in-process."""
import json
import math
import os

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings, strategies as st
from scipy import stats

from analysis import resistance as rs
from analysis.cli import main
from analysis.io import AnalysisInputError

GAP = rs.MIN_EXPONENT_GAP
PROPERTY = settings(max_examples=15, deadline=None, derandomize=True, database=None)
Y = np.round(np.arange(0.0, 6.05, 0.1), 10)  # 0-6 mm every 0.1 mm, the in-situ grid
MEASURED = (8.59, 17.55, 1.0, 30.01, 4.0 / 3.0)


def eq1(q0, b, z, c, n, y=Y):
    """Eq. 1 written out here: Q0 - B y^Z + C y^(1/N)."""
    y = np.asarray(y, float)
    return q0 - b * y ** z + c * y ** (1.0 / n)


# --- the curve checks --------------------------------------------------------------------------------------------

def test_a_curve_needs_min_points():
    y = Y[: rs.MIN_POINTS]
    fit = rs.fit_resistance(y, eq1(*MEASURED, y=y))
    assert fit["n_points"] == rs.MIN_POINTS and fit["B"] == pytest.approx(17.55, rel=1e-9)
    with pytest.raises(AnalysisInputError, match=rf"^curve: too few points \({rs.MIN_POINTS - 1}\); need at least "
                                                 rf"{rs.MIN_POINTS}$"):
        rs.fit_resistance(y[:-1], eq1(*MEASURED, y=y[:-1]))


def test_a_displacement_below_zero_is_refused_and_zero_is_not():
    y = Y[:10].copy()
    assert rs.fit_resistance(y, eq1(*MEASURED, y=y))["Q0_kN"] == pytest.approx(8.59, rel=1e-9)  # from y = 0
    y[0] = -0.002
    with pytest.raises(AnalysisInputError, match=r"^curve: negative displacements \(min -0\.002 mm\); Eq\. 1 needs "
                                                 r"y >= 0 mm"):
        rs.fit_resistance(y, np.ones(10))


def test_a_displacement_that_stays_or_goes_back_is_refused_at_its_point():
    y = Y[:10].copy()
    y[4] = y[3]
    with pytest.raises(AnalysisInputError, match=r"^curve: displacement is not strictly increasing \(point 4: 0\.3 mm "
                                                 r"after 0\.3 mm\)$"):
        rs.fit_resistance(y, np.ones(10))
    y = Y[:10].copy()
    y[6], y[8] = 0.45, 0.1  # two steps back: the first is named
    with pytest.raises(AnalysisInputError, match=r"point 6: 0\.45 mm after 0\.5 mm"):
        rs.fit_resistance(y, np.ones(10))


@pytest.mark.parametrize("bad", ["displacement", "resistance"])
def test_a_non_finite_value_is_named_by_its_column(bad):
    columns = {"displacement": Y[:10].copy(), "resistance": np.ones(10)}
    columns[bad][2] = np.inf
    with pytest.raises(AnalysisInputError, match=rf"^curve: {bad} contains NaN or infinite values \(1 of 10 points\)"):
        rs.fit_resistance(columns["displacement"], columns["resistance"])


# --- the fit with fixed exponents -----------------------------------------------------------------------------------

@pytest.mark.parametrize("n, z", [(0.0, 1.0), (-1.0, 1.0), (math.inf, 1.0), (math.nan, 1.0), (4 / 3, 0.0),
                                  (4 / 3, -0.5), (4 / 3, math.inf), (4 / 3, math.nan)])
def test_exponents_must_be_positive_numbers(n, z):
    with pytest.raises(AnalysisInputError, match=rf"^exponents must be positive numbers \(got N={n!r}, Z={z!r}\)$"):
        rs.fit_resistance(Y, eq1(*MEASURED), n=n, z=z)


def test_small_positive_exponents_are_numbers():
    truth = (2.0, 1.5, 0.3, 4.0, 0.25)  # y^0.3 and y^4
    fit = rs.fit_resistance(Y, eq1(*truth), n=0.25, z=0.3)
    assert (fit["Q0_kN"], fit["B"], fit["C"]) == (pytest.approx(2.0, abs=1e-8), pytest.approx(1.5, rel=1e-8),
                                                  pytest.approx(4.0, rel=1e-8))


@pytest.mark.parametrize("side", [1, -1])
def test_fixed_exponents_closer_than_the_gap_are_collinear(side):
    p = 0.75
    ok = p + side * GAP * 1.01
    fit = rs.fit_resistance(Y, eq1(2.0, 3.0, ok, 4.0, 1 / p), n=1 / p, z=ok)
    assert fit["Z"] == ok and fit["B"] == pytest.approx(3.0, rel=1e-4)
    close = p + side * GAP * 0.99
    with pytest.raises(AnalysisInputError, match=rf"^Z = {close:.4g} and 1/N = 0\.75 coincide: the B and C terms are "
                                                 r"collinear$"):
        rs.fit_resistance(Y, eq1(2.0, 3.0, ok, 4.0, 1 / p), n=1 / p, z=close)


def test_fixed_exponents_exactly_the_gap_apart_are_not_collinear():
    # 1/N = 2^-7: then 1/N + gap is exact in floating point, and Z - 1/N is the gap itself
    n = 128.0
    z = 1 / n + GAP
    assert z - 1 / n == GAP
    assert rs.fit_resistance(Y, eq1(2.0, 3.0, z, 4.0, n), n=n, z=z)["Z"] == z
    with pytest.raises(AnalysisInputError, match="coincide"):
        rs.fit_resistance(Y, eq1(2.0, 3.0, z, 4.0, n), n=n, z=np.nextafter(z, 0))


def test_a_free_exponent_may_start_where_the_terms_coincide():
    fit = rs.fit_resistance(Y, eq1(*MEASURED), z=0.75, free_z=True)
    assert fit["Z"] == pytest.approx(1.0, rel=1e-6) and fit["free"] == ["Z"]


@PROPERTY
@given(q0=st.floats(-5.0, 15.0), b=st.floats(-30.0, 30.0), c=st.floats(-40.0, 40.0), z=st.floats(0.25, 3.0),
       n=st.floats(0.4, 4.0))
def test_the_fixed_exponent_fit_recovers_eq1s_coefficients(q0, b, c, z, n):
    if abs(z - 1 / n) < 0.1:
        n = 1 / (z + 0.2)
    q = eq1(q0, b, z, c, n)
    fit = rs.fit_resistance(Y, q, n=n, z=z)
    scale = abs(q0) + abs(b) * 6 ** z + abs(c) * 6 ** (1 / n) + 1.0  # the terms' sizes at 6 mm
    assert abs(fit["Q0_kN"] - q0) < 1e-8 * scale
    assert abs(fit["B"] - b) * 6 ** z < 1e-7 * scale and abs(fit["C"] - c) * 6 ** (1 / n) < 1e-7 * scale
    assert (fit["Z"], fit["N"]) == (z, n) and fit["free"] == [] and fit["at_bound"] == []
    assert fit["rmse_kN"] < 1e-9 * scale


def test_the_fixed_fit_is_least_squares_with_the_textbook_standard_errors():
    rng = np.random.default_rng(11)
    noise = 0.2 * rng.standard_normal(Y.size)
    q = eq1(*MEASURED) + noise
    fit = rs.fit_resistance(Y, q)
    design = np.column_stack([np.ones_like(Y), -Y, Y ** 0.75])
    coef, *_ = np.linalg.lstsq(design, q, rcond=None)
    resid = q - design @ coef
    np.testing.assert_allclose([fit["Q0_kN"], fit["B"], fit["C"]], coef, rtol=1e-10)
    assert fit["rmse_kN"] == pytest.approx(np.sqrt(np.mean(resid ** 2)), rel=1e-10)
    assert fit["r2"] == pytest.approx(1 - resid @ resid / np.sum((q - q.mean()) ** 2), rel=1e-12)
    # linear regression: cov = s^2 (X'X)^-1 with s^2 = SS_res / (n - 3)
    cov = resid @ resid / (Y.size - 3) * np.linalg.inv(design.T @ design)
    assert list(fit["stderr"]) == ["Q0_kN", "B", "C"]
    np.testing.assert_allclose(list(fit["stderr"].values()), np.sqrt(np.diag(cov)), rtol=1e-8)
    scaled = design / np.linalg.norm(design, axis=0)
    assert fit["jacobian_condition"] == pytest.approx(np.linalg.cond(scaled), rel=1e-8)


def _numeric_jacobian(fit, y, names):
    """d Eq. 1 / d parameter by central differences at the fit (the test's own derivative of the model)."""
    keys = {"Q0_kN": 0, "B": 1, "Z": 2, "C": 3, "N": 4}
    theta = np.array([fit["Q0_kN"], fit["B"], fit["Z"], fit["C"], fit["N"]])
    cols = []
    for name in names:
        h = np.zeros(5)
        h[keys[name]] = 1e-6 * max(1.0, abs(theta[keys[name]]))
        cols.append((eq1(*(theta + h), y=y) - eq1(*(theta - h), y=y)) / (2 * h[keys[name]]))
    return np.column_stack(cols)


@pytest.mark.parametrize("free", [{"free_n": True}, {"free_z": True}])
def test_a_free_exponents_standard_error_is_from_the_model_derivative(free):
    rng = np.random.default_rng(12)
    q = eq1(8.59, 17.55, 1.2, 30.01, 1.5) + 0.1 * rng.standard_normal(Y.size)  # y = 0 included: y^p ln y -> 0
    fit = rs.fit_resistance(Y, q, **free)
    names = ["Q0_kN", "B", "C", "N" if "free_n" in free else "Z"]
    assert list(fit["stderr"]) == names
    jac = _numeric_jacobian(fit, Y, names)
    resid = q - eq1(fit["Q0_kN"], fit["B"], fit["Z"], fit["C"], fit["N"])
    cov = resid @ resid / (Y.size - 4) * np.linalg.inv(jac.T @ jac)
    np.testing.assert_allclose(list(fit["stderr"].values()), np.sqrt(np.diag(cov)), rtol=1e-4)
    assert fit["jacobian_condition"] == pytest.approx(np.linalg.cond(jac / np.linalg.norm(jac, axis=0)), rel=1e-4)


# --- free exponents ------------------------------------------------------------------------------------------------

@PROPERTY
@given(n=st.floats(1.1, 8.0), start=st.sampled_from([4 / 3, 2.0, 1.05]))
def test_a_free_n_is_recovered_across_its_range(n, start):
    q = eq1(8.59, 17.55, 1.0, 30.01, n)
    fit = rs.fit_resistance(Y, q, n=start, free_n=True)
    assert fit["N"] == pytest.approx(n, rel=1e-5) and fit["Z"] == 1.0
    assert fit["C"] == pytest.approx(30.01, rel=1e-4) and fit["at_bound"] == [] and fit["free"] == ["N"]


@PROPERTY
@given(z=st.floats(0.85, 4.5), start=st.sampled_from([1.0, 3.0, 10.0]))
def test_a_free_z_is_recovered_across_its_range(z, start):
    q = eq1(8.59, 0.5, z, 30.01, 4 / 3)
    fit = rs.fit_resistance(Y, q, z=start, free_z=True)  # a start beyond the bounds is brought inside them
    assert fit["Z"] == pytest.approx(z, rel=1e-5) and fit["N"] == 4 / 3
    assert fit["B"] == pytest.approx(0.5, rel=1e-4) and fit["at_bound"] == [] and fit["free"] == ["Z"]


def test_a_free_z_above_a_large_fixed_1_over_n_starts_inside_its_bounds():
    # 1/N = 2: Z is searched over 2.02-5, above the default starts 1 and 1.5
    fit = rs.fit_resistance(Y, eq1(2.0, 0.01, 3.0, 0.5, 0.5), n=0.5, free_z=True)
    assert fit["Z"] == pytest.approx(3.0, rel=1e-6) and fit["at_bound"] == []


def test_a_free_n_below_a_small_fixed_z_starts_inside_its_bounds():
    # Z = 0.4: 1/N is searched over 0.05-0.38, below the default starts 0.5 and 0.75
    fit = rs.fit_resistance(Y, eq1(2.0, 3.0, 0.4, 5.0, 5.0), z=0.4, free_n=True)
    assert fit["N"] == pytest.approx(5.0, rel=1e-5) and fit["at_bound"] == []


def test_a_free_n_started_outside_its_bounds_is_brought_inside():
    fit = rs.fit_resistance(Y, eq1(*MEASURED), n=0.1, free_n=True)  # 1/N = 10, above the bound 1/0.2 = 5
    assert fit["N"] == pytest.approx(4 / 3, rel=1e-6)


def test_both_exponents_free_recover_a_clean_curve():
    fit = rs.fit_resistance(Y, eq1(8.59, 17.55, 1.3, 30.01, 4 / 3), free_z=True, free_n=True)
    assert (fit["Z"], fit["N"]) == (pytest.approx(1.3, rel=1e-6), pytest.approx(4 / 3, rel=1e-6))
    assert fit["free"] == ["Z", "N"] and list(fit["stderr"]) == ["Q0_kN", "B", "C", "Z", "N"]


def test_both_free_keep_the_softening_term_the_higher_power():
    # the same curve written with the lower power as the softening one: the fit names the terms the other way
    fit = rs.fit_resistance(Y, eq1(8.59, 17.55, 0.5, 30.01, 4 / 3), free_z=True, free_n=True)
    assert (fit["Z"], fit["N"]) == (pytest.approx(0.75, rel=1e-6), pytest.approx(2.0, rel=1e-6))
    assert (fit["B"], fit["C"]) == (pytest.approx(-30.01, rel=1e-6), pytest.approx(-17.55, rel=1e-6))


def test_both_free_on_the_collinear_limit_say_so():
    # Q0 + C y^p + k y^p ln y is the limit Z -> 1/N of Eq. 1: the fit stops at Z - 1/N = the gap
    with np.errstate(divide="ignore", invalid="ignore"):
        ylog = np.where(Y > 0, Y ** 0.75 * np.log(np.where(Y > 0, Y, 1.0)), 0.0)
    fit = rs.fit_resistance(Y, 5 + 10 * Y ** 0.75 - 3 * ylog, free_z=True, free_n=True)
    assert fit["at_bound"] == ["Z-1/N"]
    assert fit["Z"] - 1 / fit["N"] == pytest.approx(GAP, rel=1e-6)


def test_both_free_name_an_n_on_its_bound():
    # 1/N = 1/30 lies below 1/N's lowest 1/20: with both exponents free, N stops at 20 and is named
    fit = rs.fit_resistance(Y, eq1(8.59, 17.55, 1.3, 30.01, 30.0), free_z=True, free_n=True)
    assert fit["N"] == pytest.approx(rs.N_BOUNDS[1], rel=1e-9) and fit["at_bound"] == ["N"]


def test_a_parameter_the_model_does_not_depend_on_is_undetermined_quietly():
    import warnings

    # a Jacobian column of zeros (e.g. a term whose coefficient is exactly 0 makes its exponent's column vanish)
    y = np.linspace(0.0, 6.0, 61)
    jac = np.column_stack([np.ones_like(y), -y, y ** 0.75, np.zeros_like(y)])
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no 0 / 0 on the way
        stderr, cond = rs._parameter_stderr(jac, 0.1 * np.sin(y), y.size - 4)
    assert cond == math.inf and len(stderr) == 4 and all(math.isnan(v) for v in stderr)


def test_five_points_fit_both_exponents_with_no_error_estimate():
    y = np.array([0.0, 0.5, 1.5, 3.0, 6.0])
    fit = rs.fit_resistance(y, eq1(8.59, 17.55, 1.3, 30.01, 4 / 3, y=y), free_z=True, free_n=True)
    assert fit["n_points"] == 5 and len(fit["free"]) == 2
    assert all(math.isnan(v) for v in fit["stderr"].values()), "five points, five parameters: no residual dof"
    assert math.isfinite(fit["jacobian_condition"])


def test_six_points_and_five_parameters_leave_one_dof_for_the_errors():
    y = np.array([0.0, 0.5, 1.5, 3.0, 4.5, 6.0])
    rng = np.random.default_rng(5)
    q = eq1(8.59, 17.55, 1.3, 30.01, 4 / 3, y=y) + 0.05 * rng.standard_normal(6)
    fit = rs.fit_resistance(y, q, free_z=True, free_n=True)
    assert all(math.isfinite(v) and v > 0 for v in fit["stderr"].values())


@pytest.mark.parametrize("truth, kw, expected, bound", [
    ((8.59, 17.55, 1.0, 30.01, 30.0), {"free_n": True}, {"N": rs.N_BOUNDS[1]}, "N"),
    ((8.59, 17.55, 1.0, 30.01, 0.9), {"free_n": True}, {"N": 1 / (1.0 - GAP)}, "N"),  # 1/N <= Z - gap
    ((2.0, 0.001, 6.0, 3.0, 1 / 5.5), {"free_n": True, "z": 6.0}, {"N": rs.N_BOUNDS[0]}, "N"),
    ((8.59, 1.55, 6.0, 30.01, 4 / 3), {"free_z": True}, {"Z": rs.Z_BOUNDS[1]}, "Z"),
    ((8.59, 17.55, 0.5, 30.01, 4 / 3), {"free_z": True}, {"Z": 0.75 + GAP}, "Z"),  # Z >= 1/N + gap
    ((2.0, 3.0, 0.15, 3.0, 10.0), {"free_z": True, "n": 10.0}, {"Z": rs.Z_BOUNDS[0]}, "Z"),
], ids=["N-upper", "N-below-Z", "N-lower", "Z-upper", "Z-above-1/N", "Z-lower"])
def test_a_free_exponent_beyond_its_bounds_stops_on_them_and_says_so(truth, kw, expected, bound):
    fit = rs.fit_resistance(Y, eq1(*truth), **kw)
    for name, value in expected.items():
        assert fit[name] == pytest.approx(value, rel=1e-6)
    assert fit["at_bound"] == [bound]


@pytest.mark.parametrize("side", ["lower", "upper"])
@pytest.mark.parametrize("inside", [0.99, 1.01])
def test_on_the_bound_means_within_a_millionth_of_the_range(side, inside):
    # 1/N searched over [1/20, min(1/0.2, Z - gap)]: an exponent a millionth of that range from a bound is on it
    z = 5.0 if side == "lower" else 6.0
    p_lo, p_hi = 1 / rs.N_BOUNDS[1], min(1 / rs.N_BOUNDS[0], z - GAP)
    width = 1e-6 * (p_hi - p_lo)
    p = p_lo + inside * width if side == "lower" else p_hi - inside * width
    b, c = (0.5, 300.0) if side == "lower" else (0.001, 3.0)
    fit = rs.fit_resistance(Y, eq1(2.0, b, z, c, 1 / p), z=z, free_n=True)
    assert 1 / fit["N"] == pytest.approx(p, abs=1e-3 * width)
    assert fit["at_bound"] == (["N"] if inside < 1 else [])


@pytest.mark.parametrize("kw", [{"free_n": True, "z": 1 / rs.N_BOUNDS[1] + GAP},
                                {"free_z": True, "n": 1 / (rs.Z_BOUNDS[1] - GAP)}])
def test_bounds_that_meet_leave_no_room(kw):
    z, n = kw.get("z", 1.0), kw.get("n", 4 / 3)
    with pytest.raises(AnalysisInputError, match=rf"no room to fit the exponent: need Z > 1/N \(Z = {z:.4g}, "
                                                 rf"N = {n:.4g}\)"):
        rs.fit_resistance(Y, eq1(2.0, 3.0, 0.5, 3.0, 10.0), **kw)


@pytest.mark.parametrize("kw, room", [
    ({"free_n": True, "z": 1 / rs.N_BOUNDS[1] + GAP}, "z"),  # 1/N between 1/20 and Z - gap: none
    ({"free_z": True, "n": 1 / (rs.Z_BOUNDS[1] - GAP)}, "n"),  # Z between 1/N + gap and 5: none
])
def test_no_room_for_the_free_exponent_is_refused(kw, room):
    q = eq1(2.0, 3.0, 0.5, 3.0, 10.0)
    inside = dict(kw, **{room: kw[room] * (1 + 1e-6)})  # a larger Z or N: a hair of room, fitted
    assert rs.fit_resistance(Y, q, **inside)["free"] == ["Z" if "free_z" in kw else "N"]
    outside = dict(kw, **{room: kw[room] * (1 - 1e-6)})
    z, n = outside.get("z", 1.0), outside.get("n", 4 / 3)
    with pytest.raises(AnalysisInputError, match=rf"^no room to fit the exponent: need Z > 1/N \(Z = {z:.4g}, "
                                                 rf"N = {n:.4g}\)$"):
        rs.fit_resistance(Y, q, **outside)


# --- compare_with_reference ------------------------------------------------------------------------------------------

def test_the_comparison_scores_the_overlap_from_the_definitions():
    ref_q = eq1(*MEASURED)
    y = np.linspace(1.0, 4.0, 13)  # the run covers 1-4 mm, sampled every 0.25 mm
    q = eq1(2.63, 13.01, 1.0, 27.26, 4 / 3, y=y)
    out = rs.compare_with_reference(Y, ref_q, y, q)
    sel = (Y >= 1.0 - 1e-12) & (Y <= 4.0 + 1e-12)  # both ends of the overlap count
    assert out["n"] == int(sel.sum()) == 31
    predicted = np.interp(Y[sel], y, q)
    d = ref_q[sel] - predicted
    assert out["rmse_vs_measured_kN"] == pytest.approx(np.sqrt(np.mean(d ** 2)), rel=1e-10)
    assert out["r2_vs_measured"] == pytest.approx(1 - d @ d / np.sum((ref_q[sel] - ref_q[sel].mean()) ** 2), rel=1e-10)
    assert out["correlation_vs_measured"] == pytest.approx(np.corrcoef(ref_q[sel], predicted)[0, 1], rel=1e-10)


def test_the_comparison_needs_min_points_of_overlap():
    ref_q = eq1(*MEASURED)
    k = rs.MIN_POINTS
    y = Y[10:10 + k]  # exactly MIN_POINTS reference points covered
    out = rs.compare_with_reference(Y, ref_q, y, ref_q[10:10 + k] + 0.5)
    assert out["n"] == k and out["rmse_vs_measured_kN"] == pytest.approx(0.5)
    y = np.r_[Y[10:10 + k - 1] + 0.01, 1.4]  # 1.01, 1.11, 1.21, 1.31, 1.4: covers 1.1 ... 1.4, one fewer
    out = rs.compare_with_reference(Y, ref_q, y, eq1(*MEASURED, y=y))
    assert out["n"] == k - 1
    assert all(math.isnan(out[key]) for key in ("r2_vs_measured", "rmse_vs_measured_kN", "correlation_vs_measured"))


def test_a_flat_reference_has_no_correlation_and_no_r2():
    out = rs.compare_with_reference(Y, np.full(Y.size, 4.0), Y, eq1(*MEASURED))
    assert math.isnan(out["correlation_vs_measured"]) and math.isnan(out["r2_vs_measured"])
    assert out["rmse_vs_measured_kN"] == pytest.approx(np.sqrt(np.mean((eq1(*MEASURED) - 4.0) ** 2)))


def test_a_range_of_exactly_one_kn_is_not_flat():
    ref_q = 3.0 + Y / 6.0  # 3 to 4 kN: a range of exactly 1
    assert np.ptp(ref_q) == 1.0
    out = rs.compare_with_reference(Y, ref_q, Y, ref_q ** 2)
    assert out["correlation_vs_measured"] == pytest.approx(np.corrcoef(ref_q, ref_q ** 2)[0, 1], rel=1e-12)
    out = rs.compare_with_reference(Y, ref_q ** 2, Y, ref_q)
    assert out["correlation_vs_measured"] == pytest.approx(np.corrcoef(ref_q ** 2, ref_q)[0, 1], rel=1e-12)


def test_a_flat_curve_gives_no_correlation_quietly():
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no scipy warning about a constant input reaches the user
        out = rs.compare_with_reference(Y, eq1(*MEASURED), Y, np.full(Y.size, 3.0))
    assert math.isnan(out["correlation_vs_measured"]) and math.isfinite(out["r2_vs_measured"])


def test_the_comparison_names_which_curve_is_bad():
    bad = Y.copy()
    bad[0] = -0.1
    with pytest.raises(AnalysisInputError, match="^reference: negative displacements"):
        rs.compare_with_reference(bad, np.ones(Y.size), Y, np.ones(Y.size))
    with pytest.raises(AnalysisInputError, match="^curve: negative displacements"):
        rs.compare_with_reference(Y, np.ones(Y.size), bad, np.ones(Y.size))


# --- running_mean -----------------------------------------------------------------------------------------------------

def test_the_running_mean_averages_the_window_both_ends_included():
    y = np.arange(11.0)
    q = y ** 2
    # window 2 around 5: the points 4, 5, 6 (both ends in); around 0.5: 0 and 1; around 20: none
    out = rs.running_mean(y, q, 2.0, [5.0, 0.5, 20.0])
    assert out[0] == pytest.approx((16 + 25 + 36) / 3) and out[1] == pytest.approx(0.5)
    assert math.isnan(out[2])
    assert rs.running_mean(y, q, 2.0, 5.0) == pytest.approx(77 / 3)  # a single displacement


def test_the_running_mean_of_one_point_is_that_point_and_of_none_is_nan_quietly():
    import warnings

    y = np.arange(11.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # an empty window is NaN, not a 0 / 0 warning
        out = rs.running_mean(y, y ** 2, 0.5, [7.0, 7.5, 30.0])
    assert out[0] == 49.0 and math.isnan(out[1]) and math.isnan(out[2])


# --- rate_equivalence -------------------------------------------------------------------------------------------------

def _flat(level, y_max=6.0):
    y = np.linspace(0.0, y_max, 121)
    return y, np.full(y.size, level)


def test_the_rate_figures_of_two_flat_curves_are_their_ratio():
    out = rs.rate_equivalence(*_flat(2.2), *_flat(2.0), window_mm=0.4, y_range=(1.0, 5.0), points=9)
    assert out["mean_abs_difference_kN"] == pytest.approx(0.2)
    assert (out["mean_fast_kN"], out["mean_slow_kN"]) == (pytest.approx(2.2), pytest.approx(2.0))
    for key in ("relative_difference", "level_difference", "max_relative_difference"):
        assert out[key] == pytest.approx(0.1), key
    assert out["y_range_mm"] == [1.0, 5.0] and out["compared_range_mm"] == [1.0, 5.0]
    assert out["window_mm"] == 0.4 and out["n_points"] == 9


def test_the_rate_figures_of_a_push_in_the_negative_direction_keep_their_sign():
    out = rs.rate_equivalence(*_flat(-2.2), *_flat(-2.0))
    assert out["relative_difference"] == pytest.approx(0.1) and out["level_difference"] == pytest.approx(-0.1)
    assert out["max_relative_difference"] == pytest.approx(0.1)


def test_the_largest_difference_is_the_largest_point():
    y = np.linspace(0.0, 6.0, 601)
    slow = np.full(y.size, 4.0)
    fast = 4.0 + np.where((y > 2.9) & (y < 3.1), 1.0, 0.0)  # a bump of 1 kN, 0.2 mm wide
    out = rs.rate_equivalence(y, fast, y, slow, window_mm=0.1, y_range=(0.5, 5.5), points=51)
    assert out["max_relative_difference"] == pytest.approx(1.0 / 4.0)  # at 3.0, its window all in the bump
    assert out["relative_difference"] < 0.1 * out["max_relative_difference"]


def test_the_rate_comparison_ends_with_the_data():
    # the slower push starts at 1.5 mm and ends at 4.3 mm: grid points whose window holds no data drop out
    y_slow = np.linspace(1.5, 4.3, 57)
    out = rs.rate_equivalence(*_flat(2.0), y_slow, np.full(y_slow.size, 2.0), window_mm=0.5, y_range=(0.5, 6.0),
                              points=56)
    at = np.linspace(0.5, 6.0, 56)
    has = (at + 0.25 >= 1.5) & (at - 0.25 <= 4.3)
    assert out["n_points"] == int(has.sum())
    assert out["compared_range_mm"] == [pytest.approx(1.5), pytest.approx(4.3)]  # the data's ends, not the windows'


@pytest.mark.parametrize("kw", [{"window_mm": 0.0}, {"window_mm": -0.5}, {"y_range": (2.0, 2.0)},
                                {"y_range": (3.0, 2.0)}])
def test_the_rate_comparison_refuses_an_empty_window_or_range(kw):
    with pytest.raises(AnalysisInputError, match=r"^window_mm must be > 0 and y_range increasing$"):
        rs.rate_equivalence(*_flat(2.0), *_flat(2.0), **kw)


def test_the_rate_comparison_takes_a_narrow_window_and_range():
    out = rs.rate_equivalence(*_flat(2.0), *_flat(2.0), window_mm=1e-3, y_range=(2.0, 2.0 + 1e-6), points=5)
    assert out["n_points"] == 5 and out["relative_difference"] == 0.0


def test_the_rate_comparison_needs_min_points_of_overlap():
    k = rs.MIN_POINTS
    at = np.linspace(0.5, 6.0, 56)
    # data up to just past the (k-1)th grid point's window: k grid points have values (the k-th one's window reaches)
    y = np.linspace(0.0, at[k - 1] - 0.25 + 1e-9, 50)
    out = rs.rate_equivalence(y, np.full(50, 2.0), *_flat(2.0))
    assert out["n_points"] == k
    y = np.linspace(0.0, at[k - 1] - 0.25 - 1e-3, 50)
    with pytest.raises(AnalysisInputError,
                       match=rf"^the two curves overlap on {k - 1} of 56 points of \(0\.5, 6\.0\) mm$"):
        rs.rate_equivalence(y, np.full(50, 2.0), *_flat(2.0))


# --- the inertial number ----------------------------------------------------------------------------------------------

def test_the_inertial_number_is_the_speed_over_the_band_times_root_density_over_pressure():
    assert rs.push_inertial_number(0.02, 2700.0, 3000.0, band_grains=4.0) == pytest.approx(0.005 * np.sqrt(0.9))


def test_the_inertial_number_takes_small_positive_inputs():
    # a light, loosely packed model: every input below 1 in SI units
    assert rs.push_inertial_number(0.5, 0.5, 0.5, band_grains=0.5) == pytest.approx(1.0)


@pytest.mark.parametrize("which", range(4))
@pytest.mark.parametrize("value", [0.0, -1.0])
def test_the_inertial_number_needs_every_input_positive(which, value):
    args = [0.01, 2500.0, 2500.0, 1.0]
    args[which] = value
    with pytest.raises(AnalysisInputError, match=r"^inertial number: speed, density, pressure and band must be > 0, "
                                                 rf"got {args[0]}, {args[1]}, {args[2]}, {args[3]}$"):
        rs.push_inertial_number(*args)


# --- the rate test over packings --------------------------------------------------------------------------------------

def _pairs(fast_levels, slow_levels):
    return [_flat(f) for f in fast_levels], [_flat(s) for s in slow_levels]


def test_the_rate_test_interval_and_p_value_are_students_t():
    fast, slow = _pairs([2.1, 1.9, 2.3, 2.05], [2.0, 2.0, 2.0, 2.0])
    out = rs.rate_equivalence_seeds(fast, slow, tolerance=0.2, confidence=0.9)
    d = np.array([0.05, -0.05, 0.15, 0.025])
    mean, sd = d.mean(), d.std(ddof=1)
    half = stats.t.ppf(0.95, 3) * sd / 2  # t_{0.95, n-1} sd / sqrt(4)
    assert out["level_difference_mean"] == pytest.approx(mean) and out["level_difference_sd"] == pytest.approx(sd)
    assert out["level_difference_ci"] == [pytest.approx(mean - half), pytest.approx(mean + half)]
    t = mean / (sd / 2)
    assert out["p_no_rate_effect"] == pytest.approx(2 * stats.t.sf(abs(t), 3), rel=1e-9)
    assert out["equivalent_within_tolerance"] == (mean + half <= 0.2)
    assert (out["tolerance"], out["confidence"], out["n_pairs"]) == (0.2, 0.9, 4)
    assert [p["level_difference"] for p in out["pairs"]] == pytest.approx(list(d))
    # the packings' scatter: SD of each rate's levels over their mean
    fl = np.array([2.1, 1.9, 2.3, 2.05])
    assert out["level_seed_sd_fast"] == pytest.approx(fl.std(ddof=1) / fl.mean())
    assert out["level_seed_sd_slow"] == pytest.approx(0.0, abs=1e-15)
    # the mean curves: 2.0875 against 2.0
    assert out["mean_curves"]["level_difference"] == pytest.approx(fl.mean() / 2.0 - 1)


def test_the_rate_test_scatter_is_relative_to_the_level_in_either_direction():
    fast, slow = _pairs([-2.0, -3.0, -4.0], [-2.0, -3.0, -4.5])
    out = rs.rate_equivalence_seeds(fast, slow, tolerance=0.5)
    assert out["level_seed_sd_fast"] == pytest.approx(1.0 / 3.0)
    sl = np.array([-2.0, -3.0, -4.5])
    assert out["level_seed_sd_slow"] == pytest.approx(sl.std(ddof=1) / abs(sl.mean()))


@pytest.mark.parametrize("sign", [1, -1])
def test_the_rate_test_verdict_includes_its_tolerance_edge(sign):
    # identical differences of exactly 0.25 (binary-exact levels): no spread, the interval is the point itself
    fast, slow = _pairs([1.0 + sign * 0.25] * 3, [1.0] * 3)
    out = rs.rate_equivalence_seeds(fast, slow, tolerance=0.25)
    assert out["level_difference_sd"] == 0.0 and out["level_difference_ci"] == [sign * 0.25, sign * 0.25]
    assert math.isnan(out["p_no_rate_effect"])
    assert out["equivalent_within_tolerance"], "on the edge: within"
    assert not rs.rate_equivalence_seeds(fast, slow, tolerance=np.nextafter(0.25, 0))["equivalent_within_tolerance"]


@pytest.mark.parametrize("kw", [{"tolerance": 0.0}, {"tolerance": 1.0}, {"confidence": 0.0}, {"confidence": 1.0}])
def test_the_rate_test_refuses_a_tolerance_or_confidence_outside_0_1(kw):
    fast, slow = _pairs([2.0, 2.0], [2.0, 2.0])
    args = {"tolerance": 0.02, "confidence": 0.95, **kw}
    with pytest.raises(AnalysisInputError, match=rf"^tolerance and confidence must lie in \(0, 1\), got "
                                                 rf"{args['tolerance']}, {args['confidence']}$"):
        rs.rate_equivalence_seeds(fast, slow, **kw)


def test_the_rate_test_takes_two_pairs_and_names_the_counts():
    fast, slow = _pairs([2.0, 2.1], [2.0, 2.0])
    assert rs.rate_equivalence_seeds(fast, slow, tolerance=0.999, confidence=1e-3)["n_pairs"] == 2
    with pytest.raises(AnalysisInputError, match=r"^2 fast and 1 slow pushes: they pair by packing$"):
        rs.rate_equivalence_seeds(fast, slow[:1])
    with pytest.raises(AnalysisInputError, match=r"^the rate test over packings needs at least 2 pairs, got 1$"):
        rs.rate_equivalence_seeds(fast[:1], slow[:1])


def test_the_rate_test_uses_the_window_range_and_points_it_is_given():
    y = np.linspace(0.0, 6.0, 601)
    # the slower push 1 kN higher only beyond 3 mm: over 0.5-2.5 mm the rates agree exactly
    fast = [(y, np.full(y.size, 4.0))] * 2
    slow = [(y, 4.0 + (y > 3.0))] * 2
    out = rs.rate_equivalence_seeds(fast, slow, window_mm=0.2, y_range=(0.5, 2.5), points=21)
    assert out["level_difference_mean"] == 0.0 and out["pairs"][0]["n_points"] == 21
    assert out["pairs"][0]["window_mm"] == 0.2 and out["mean_curves"]["n_points"] == 21
    assert out["mean_curves"]["y_range_mm"] == [0.5, 2.5] and out["mean_curves"]["compared_range_mm"] == [0.5, 2.5]
    assert out["mean_curves"]["window_mm"] == 0.2


@pytest.mark.parametrize("split", ["fast", "slow"])
def test_the_rate_test_refuses_pushes_whose_mean_curves_share_no_point(split):
    # one rate's packing 1 pushed over 0-3 mm, its packing 2 over 3.5-6 mm, the other rate's over 0-6 mm: each
    # pair overlaps, but no displacement has every push of that rate
    first, second = np.linspace(0.0, 3.0, 61), np.linspace(3.5, 6.0, 51)
    parted = [(first, np.full(61, 2.0)), (second, np.full(51, 2.0))]
    whole = [_flat(2.0)] * 2
    fast, slow = (parted, whole) if split == "fast" else (whole, parted)
    with pytest.raises(AnalysisInputError, match=r"^the packings' mean curves share no point of \(0\.5, 6\.0\) mm: the "
                                                 r"pushes cover different displacements$"):
        rs.rate_equivalence_seeds(fast, slow)


# --- the commands, in-process -----------------------------------------------------------------------------------------

def _push(path, y, q, columns=("displacement_mm", "resistance_kN")):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    pd.DataFrame({columns[0]: y, columns[1]: q}).to_csv(path, index=False)
    return str(path)


def test_fit_resistance_fits_the_file_and_compares_with_the_reference(tmp_path, capsys):
    run = _push(tmp_path / "run.csv", Y, eq1(2.63, 13.01, 1.0, 27.26, 4 / 3))
    ref = _push(tmp_path / "insitu.csv", Y, eq1(*MEASURED))
    assert main(["fit-resistance", run, "--reference", ref, "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert (printed["B"], printed["C"]) == (pytest.approx(13.01, rel=1e-8), pytest.approx(27.26, rel=1e-8))
    d = eq1(*MEASURED) - eq1(2.63, 13.01, 1.0, 27.26, 4 / 3)
    assert printed["rmse_vs_measured_kN"] == pytest.approx(np.sqrt(np.mean(d ** 2)), rel=1e-9)
    assert printed["n"] == Y.size and printed["free"] == []
    assert main(["fit-resistance", run]) == 0  # without --json: aligned key: value lines
    lines = capsys.readouterr().out.splitlines()
    assert f"{'n_points':>24}: {Y.size}" in lines and not any("rmse_vs_measured_kN:" in line for line in lines)


@pytest.mark.parametrize("args, expected", [
    (["--free-n", "--n", "2.5"], {"N": 1.6, "Z": 1.0, "free": ["N"]}),
    (["--free-z"], {"Z": 1.4, "N": 4 / 3, "free": ["Z"]}),
    (["--n", "1.6"], {"N": 1.6, "Z": 1.0, "free": []}),
])
def test_fit_resistance_passes_its_exponent_options(tmp_path, capsys, args, expected):
    truth = (8.59, 17.55, expected["Z"], 30.01, expected["N"])
    run = _push(tmp_path / "run.csv", Y, eq1(*truth))
    assert main(["fit-resistance", run, "--json", *args]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed["free"] == expected["free"]
    assert printed["Z"] == pytest.approx(expected["Z"], rel=1e-5)
    assert printed["N"] == pytest.approx(expected["N"], rel=1e-5)
    assert printed["B"] == pytest.approx(17.55, rel=1e-4)


def test_fit_resistance_reads_the_columns_it_is_told(tmp_path, capsys):
    run = _push(tmp_path / "run.csv", Y, eq1(*MEASURED), columns=("y", "Q"))
    assert main(["fit-resistance", run, "--y-column", "y", "--q-column", "Q", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["Q0_kN"] == pytest.approx(8.59, rel=1e-9)
    assert main(["fit-resistance", run]) == 2
    assert "no column 'displacement_mm', 'resistance_kN'" in capsys.readouterr().err


def test_fit_resistance_names_the_file_of_a_short_curve(tmp_path, capsys):
    empty = _push(tmp_path / "empty.csv", [], [])
    assert main(["fit-resistance", empty]) == 2
    assert "empty.csv: 0 finite rows in ['displacement_mm', 'resistance_kN'], need 1" in capsys.readouterr().err
    one = _push(tmp_path / "one.csv", [0.0], [8.0])
    assert main(["fit-resistance", one]) == 2
    assert f"one.csv: curve: too few points (1); need at least {rs.MIN_POINTS}" in capsys.readouterr().err


def test_resistance_rate_compares_the_two_files(tmp_path, capsys):
    fast = _push(tmp_path / "fast.csv", *_flat(2.2))
    slow = _push(tmp_path / "slow.csv", *_flat(2.0))
    assert main(["resistance-rate", fast, slow, "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed["relative_difference"] == pytest.approx(0.1) and printed["window_mm"] == 0.5  # the default
    assert main(["resistance-rate", fast, slow, "--window-mm", "0.3"]) == 0
    assert f"{'window_mm':>24}: 0.3" in capsys.readouterr().out.splitlines()
    y, q = _flat(2.0)
    y[3] = y[2]
    bad = _push(tmp_path / "bad.csv", y, q)
    assert main(["resistance-rate", fast, bad]) == 2
    assert f"{bad}: curve: displacement is not strictly increasing" in capsys.readouterr().err


def test_resistance_rate_seeds_writes_draws_and_prints(tmp_path, capsys, saved_figures):
    levels = {"seed1": (2.1, 2.0), "seed2": (1.9, 2.0), "seed3": (2.2, 2.0)}
    fast, slow = [], []
    for name, (f, s) in levels.items():
        fast.append(_push(tmp_path / f"{name}-push0.02" / "series.csv", *_flat(f)))
        slow.append(_push(tmp_path / f"{name}-push0.001" / "series.csv", *_flat(s)))
    out_file, figure = tmp_path / "rate.json", tmp_path / "rate.png"
    assert main(["resistance-rate-seeds", "--fast", *fast, "--slow", *slow, "--window-mm", "0.4", "--tolerance",
                 "0.1", "--out", str(out_file), "--figure", str(figure), "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed["fast"] == fast and printed["slow"] == slow
    assert printed["tolerance"] == 0.1 and printed["pairs"][0]["window_mm"] == 0.4
    assert printed["level_difference_mean"] == pytest.approx(np.mean([0.05, -0.05, 0.1]))
    assert json.loads(out_file.read_text()) == printed
    (saved,) = saved_figures
    assert saved["path"] == str(figure)
    left, right = saved["figure"].axes
    assert [t.get_text() for t in right.get_xticklabels()] == ["seed1", "seed2", "seed3", "mean"]
    # each packing's curves as their running means over 0-6 mm: the flat levels, NaN nowhere inside the data
    at = np.asarray(left.lines[0].get_xdata(), float)
    assert at[0] == 0.0 and at[-1] == 6.0 and at.size == 121
    assert np.allclose(left.lines[0].get_ydata(), 2.0) and np.allclose(left.lines[1].get_ydata(), 2.1)


def test_resistance_rate_seeds_defaults_and_bad_files(tmp_path, capsys):
    fast = [_push(tmp_path / f"f{k}.csv", *_flat(2.0 + 0.01 * k)) for k in range(2)]
    slow = [_push(tmp_path / f"s{k}.csv", *_flat(2.0)) for k in range(2)]
    assert main(["resistance-rate-seeds", "--fast", *fast, "--slow", *slow]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert f"{'tolerance':>24}: 0.02" in lines
    assert any(line.startswith(f"{'pairs':>24}: ") and '"window_mm": 0.5' in line for line in lines)
    assert not (tmp_path / "rate.json").exists()
    nan = _push(tmp_path / "nan.csv", [0.0, 1.0], [1.0, float("nan")])
    assert main(["resistance-rate-seeds", "--fast", fast[0], nan, "--slow", *slow]) == 2
    assert f"{nan}: 1 finite rows" in capsys.readouterr().err
    y, q = _flat(2.0)
    y[0] = -0.1
    neg = _push(tmp_path / "neg.csv", y, q)
    assert main(["resistance-rate-seeds", "--fast", *fast, "--slow", slow[0], neg]) == 2
    assert f"{neg}: curve: negative displacements" in capsys.readouterr().err


def test_resistance_rate_seeds_names_a_push_of_two_rows(tmp_path, capsys):
    # two rows pass the file's own check; the curve's check then names the file and what it needs
    whole = [_push(tmp_path / f"w{k}.csv", *_flat(2.0)) for k in range(2)]
    two = _push(tmp_path / "two.csv", [0.0, 1.0], [1.0, 2.0])
    assert main(["resistance-rate-seeds", "--fast", *whole, "--slow", whole[0], two]) == 2
    assert f"{two}: curve: too few points (2); need at least {rs.MIN_POINTS}" in capsys.readouterr().err


@pytest.mark.parametrize("missing", ["--fast", "--slow"])
def test_resistance_rate_seeds_needs_both_rates(capsys, missing):
    other = "--slow" if missing == "--fast" else "--fast"
    with pytest.raises(SystemExit) as info:
        main(["resistance-rate-seeds", other, "a.csv", "b.csv"])
    assert info.value.code == 2 and missing in capsys.readouterr().err
