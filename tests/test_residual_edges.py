"""The residual analysis's parts one by one (analysis/residual/): each threshold at its edge, each formula
against the one its docstring gives (computed here from the inputs), each guard's message.

The whole diagnosis on records of known content is tests/test_residual.py and tests/test_residual_stages.py;
here the parts are called alone on inputs small enough to know the answer.
"""
import numpy as np
import pytest
from scipy import stats

from analysis import residual
from analysis.residual import diagnosis, effects, selection, structure


def ar1_inverse_covariance(n, phi):
    """Inverse of the AR(1) covariance phi^|i-j| / (1 - phi^2) (unit innovations): tridiagonal."""
    q = np.zeros((n, n))
    i = np.arange(n)
    q[i, i] = 1 + phi * phi
    q[0, 0] = q[-1, -1] = 1.0
    q[i[1:], i[:-1]] = q[i[:-1], i[1:]] = -phi
    return q


# --------------------------------------------------------------------------
# records
# --------------------------------------------------------------------------
def test_repeated_x_are_averaged_and_sorted():
    ux, uy = residual.average_repeats([2.0, 1.0, 2.0, 3.0, 2.0], [4.0, 10.0, 6.0, 7.0, 8.0])
    np.testing.assert_array_equal(ux, [1.0, 2.0, 3.0])
    np.testing.assert_allclose(uy, [10.0, 6.0, 7.0])


def test_clean_record_drops_merges_and_counts():
    x = np.array([[3.0, np.nan, 1.0], [1.0, 2.0, np.inf]])  # any shape: raveled
    y = np.array([[30.0, 5.0, 10.0], [12.0, -np.inf, 4.0]])
    ux, uy, dropped, merged = residual.clean_record(x, y, "measured")
    np.testing.assert_array_equal(ux, [1.0, 3.0])
    np.testing.assert_allclose(uy, [11.0, 30.0])
    assert (dropped, merged) == (3, 1)


def test_clean_record_names_the_record_whose_lengths_differ():
    with pytest.raises(residual.AnalysisInputError, match=r"^simulated: 3 x values but 2 y values$"):
        residual.clean_record([1.0, 2.0, 3.0], [1.0, 2.0], "simulated")


def test_the_simulated_curve_needs_two_distinct_x():
    with pytest.raises(residual.AnalysisInputError, match="simulated curve needs at least 2 distinct x values"):
        residual.SimulatedCurve([1.0, 1.0, 1.0], [2.0, 3.0, 4.0])
    curve = residual.SimulatedCurve([1.0, 1.0, 2.0], [2.0, 4.0, 5.0])  # two distinct: a line through (1, 3), (2, 5)
    assert curve(1.5) == pytest.approx(4.0)


def test_the_simulated_curve_is_exact_at_its_nodes_and_held_outside():
    x = np.array([3.0, 0.0, 1.0, 2.0])  # any order
    y = x ** 2
    curve = residual.simulated_interpolant(x, y)
    assert (curve.x_min, curve.x_max) == (0.0, 3.0)
    np.testing.assert_allclose(curve(np.array([0.0, 1.0, 2.0, 3.0])), [0.0, 1.0, 4.0, 9.0])
    np.testing.assert_allclose(curve(np.array([-5.0, 7.0])), [0.0, 9.0])  # the end values held
    # monotone data, monotone interpolant (PCHIP: no overshoot between the nodes)
    fine = np.linspace(0.0, 3.0, 301)
    assert np.all(np.diff(curve(fine)) >= 0)
    np.testing.assert_array_equal(curve.outside(np.array([-0.1, 0.0, 3.0, 3.1])), [True, False, False, True])


def test_the_simulated_curves_slope_is_zero_outside_only():
    curve = residual.SimulatedCurve(np.linspace(0.0, 4.0, 9), 2.0 * np.linspace(0.0, 4.0, 9) + 1.0)
    np.testing.assert_allclose(curve.derivative(np.array([-1.0, 0.0, 2.0, 4.0, 5.0])), [0.0, 2.0, 2.0, 2.0, 0.0])


def test_the_overlap_keeps_the_measured_points_inside_the_simulated_range_sorted():
    curve = residual.SimulatedCurve([1.0, 3.0], [0.0, 1.0])
    x, m = residual.overlap([3.5, 3.0, 0.5, 2.0, 1.0], [35.0, 30.0, 5.0, 20.0, 10.0], curve)
    np.testing.assert_array_equal(x, [1.0, 2.0, 3.0])  # both ends of the range are inside
    np.testing.assert_array_equal(m, [10.0, 20.0, 30.0])


def test_the_precision_floor_at_its_edge():
    floor = residual.PRECISION_FLOOR
    # size = the larger of the range and the largest magnitude
    for y, size in (([-1.0, 2.0], 3.0), ([-3.0, -1.0], 3.0), ([5.0, 5.5], 5.5)):
        assert residual.at_precision(floor * size, y) is True
        assert residual.at_precision(floor * size * (1 + 1e-9), y) is False
    assert residual.at_precision(0.0, []) is True and residual.at_precision(1e-300, []) is False


# --------------------------------------------------------------------------
# diagnostics
# --------------------------------------------------------------------------
def test_serial_correlation_of_an_alternating_residual():
    # e = +-1 (the bias 5 removed): lag-1 = -(n - 1) / n, Durbin-Watson = 4 (n - 1) / n
    r = 5.0 + np.array([1.0, -1.0, 1.0, -1.0, 1.0, -1.0])
    lag1, dw = residual.serial_correlation(r)
    assert lag1 == pytest.approx(-5 / 6) and dw == pytest.approx(20 / 6)
    assert all(np.isnan(v) for v in residual.serial_correlation(np.full(5, 2.0)))


def test_the_frequency_grid_runs_from_one_cycle_to_the_pseudo_nyquist():
    x = np.arange(0.0, 10.5, 0.5)  # span 10, dx 0.5
    f = residual.frequency_grid(x)
    step = 1 / (residual.SPECTRUM_OVERSAMPLING * 10.0)
    assert f[0] == pytest.approx(0.1) and f[-1] == pytest.approx(1.0)
    np.testing.assert_allclose(np.diff(f), step)
    # repeated x (dx = 0) do not count in the median spacing
    repeated = np.concatenate([np.zeros(6), np.arange(1.0, 11.0)])
    assert residual.frequency_grid(repeated)[-1] == pytest.approx(0.5)


def test_the_periodogram_finds_a_sinusoid_whatever_the_bias():
    x = np.linspace(0.0, 10.0, 201)
    r = np.sin(2 * np.pi * 1.3 * x)
    f, p = residual.periodogram(x, r)
    np.testing.assert_array_equal(f, residual.frequency_grid(x))
    assert f[np.argmax(p)] == pytest.approx(1.3, abs=0.02) and p.max() == pytest.approx(1.0, abs=0.01)
    np.testing.assert_allclose(residual.periodogram(x, r + 7.0)[1], p, atol=1e-9)  # the mean is removed
    f0, p0 = residual.periodogram(x, np.full(201, 3.0))
    assert len(f0) == len(f) and np.all(p0 == 0.0)


def test_the_spectral_peak_and_its_false_alarm_probability():
    x = np.linspace(0.0, 10.0, 201)
    rng = np.random.default_rng(0)
    r = 0.5 * np.sin(2 * np.pi * 2.0 * x) + rng.normal(0, 1.0, 201)
    f, p = residual.periodogram(x, r)
    peak = residual.spectral_peak(x, r)
    i = np.argmax(p)
    assert peak["frequency"] == f[i] and peak["period"] == pytest.approx(1 / f[i]) and peak["power"] == p[i]
    single = (1 - p[i]) ** ((201 - 3) / 2)
    expected = 1 - (1 - single) ** (10.0 * (f[-1] - f[0]))
    assert peak["false_alarm_probability"] == pytest.approx(expected, rel=1e-9)
    # no residual: no power, and certainly a false alarm
    flat = residual.spectral_peak(x, np.zeros(201))
    assert flat["power"] == 0.0 and flat["false_alarm_probability"] == 1.0 and flat["frequency"] == f[0]


def test_the_false_alarm_counts_at_least_one_independent_frequency():
    # four points: range x bandwidth = 3 x (0.5 - 1/3) < 1, so one frequency: the single-frequency probability
    x = np.array([0.0, 1.0, 2.0, 3.0])
    r = np.array([1.0, -1.0, 0.5, 0.2])
    peak = residual.spectral_peak(x, r)
    assert peak["false_alarm_probability"] == pytest.approx((1 - peak["power"]) ** 0.5, rel=1e-12)


def test_residual_diagnostics_of_a_line():
    rng = np.random.default_rng(1)
    x = np.linspace(0.0, 4.0, 80)
    s = np.sin(x)
    r = 2.0 + 3.0 * x + rng.normal(0, 0.1, 80)
    d = residual.residual_diagnostics(x, r, s, np.ones(80))  # a constant slope: no correlation defined
    fit = stats.linregress(x, r)
    assert d["bias"] == pytest.approx(np.mean(r))
    assert d["residual_std"] == pytest.approx(np.std(r, ddof=1))
    assert d["bias_stderr"] == pytest.approx(np.std(r, ddof=1) / np.sqrt(80))
    assert d["trend"] == pytest.approx({"slope": fit.slope, "intercept": fit.intercept, "p_value": fit.pvalue})
    assert d["trend"]["slope"] == pytest.approx(3.0, abs=0.05)
    assert d["corr_r_x"] == pytest.approx(np.corrcoef(r, x)[0, 1])
    assert d["corr_r_s"] == pytest.approx(np.corrcoef(r, s)[0, 1])
    assert d["corr_r_x_p_value"] == pytest.approx(stats.pearsonr(r, x)[1])
    assert d["corr_r_s_p_value"] == pytest.approx(stats.pearsonr(r, s)[1])
    assert np.isnan(d["corr_r_dsdx"]) and np.isnan(d["corr_r_dsdx_p_value"])
    lag1, dw = residual.serial_correlation(r)
    assert (d["lag1_autocorrelation"], d["durbin_watson"]) == (lag1, dw)
    assert d["spectral_peak"] == residual.spectral_peak(x, r)
    # a constant residual has no correlation either
    assert np.isnan(residual.residual_diagnostics(x, np.full(80, 1.0), s, np.cos(x))["corr_r_s"])


# --------------------------------------------------------------------------
# noise
# --------------------------------------------------------------------------
def test_the_white_bic_and_its_floor():
    assert residual.bic(8.0, 4, 2, 1.0) == pytest.approx(4 * np.log(2.0) + 2 * np.log(4))
    # an exact fit is floored at (1e-12 scale)^2 per point
    assert residual.bic(0.0, 10, 1, 3.0) == pytest.approx(10 * np.log((3e-12) ** 2) + np.log(10))
    assert residual.bic(0.5 * 10 * (3e-12) ** 2, 10, 1, 3.0) == residual.bic(0.0, 10, 1, 3.0)
    assert residual.bic(2 * 10 * (3e-12) ** 2, 10, 1, 3.0) > residual.bic(0.0, 10, 1, 3.0)
    assert residual.bic(0.0, 10, 1, 0.01) == pytest.approx(10 * np.log((1e-14) ** 2) + np.log(10))  # a small scale
    # all-zero data (scale 0) fitted exactly: floored at the smallest positive double, finite, not -inf
    tiny = np.finfo(float).tiny
    assert residual.bic(0.0, 10, 1, 0.0) == pytest.approx(10 * np.log(tiny / 10) + np.log(10))
    assert residual.bic(tiny / 2, 10, 1, 0.0) == residual.bic(0.0, 10, 1, 0.0) < residual.bic(2 * tiny, 10, 1, 0.0)


def test_whitening_is_prais_winsten():
    v = np.array([2.0, 1.0, -1.0, 3.0])
    assert residual.whiten(v, 0.0) is v
    np.testing.assert_allclose(residual.whiten(v, 0.6), [0.8 * 2.0, 1.0 - 1.2, -1.0 - 0.6, 3.0 + 0.6])
    np.testing.assert_allclose(residual.whiten(np.column_stack([v, 2 * v]), -0.5),
                               np.column_stack([[np.sqrt(0.75) * 2, 2.0, -0.5, 2.5]] * 2) * [1, 2])
    # |u|^2 is the quadratic form of the AR(1) inverse covariance
    u = residual.whiten(v, 0.6)
    assert np.dot(u, u) == pytest.approx(v @ ar1_inverse_covariance(4, 0.6) @ v)


def test_the_ar1_fit_keeps_white_exactly_and_reports_its_likelihood():
    # no lag-1 product at all: white is the likeliest, kept as exactly 0
    e = np.array([1.0, 0.0, -1.0, 0.0, 2.0, 0.0, -1.0, 0.0, 1.0, 0.0])
    phi, objective, urss = residual.ar1_fit(e)
    assert phi == 0.0 and urss == pytest.approx(8.0) and objective == pytest.approx(10 * np.log(0.8))
    # a residual of zeros: finite
    phi, objective, urss = residual.ar1_fit(np.zeros(5))
    assert phi == 0.0 and urss == 0.0 and objective == pytest.approx(5 * np.log(1e-300 / 5))


def test_the_ar1_fit_finds_negative_correlation_and_its_objective():
    rng = np.random.default_rng(2)
    e = np.empty(4000)
    e[0] = 0.0
    for i in range(1, 4000):
        e[i] = -0.5 * e[i - 1] + rng.normal()
    phi, objective, urss = residual.ar1_fit(e)
    assert phi == pytest.approx(-0.5, abs=0.04)
    u = residual.whiten(e, phi)
    assert urss == pytest.approx(np.dot(u, u))
    assert objective == pytest.approx(4000 * np.log(urss / 4000) - np.log(1 - phi ** 2))
    # the likelihood is at its best there: a step either way is less likely
    for other in (phi - 0.01, phi + 0.01):
        w = residual.whiten(e, other)
        assert 4000 * np.log(np.dot(w, w) / 4000) - np.log(1 - other ** 2) > objective
    # an alternating walk is bounded at -PHI_MAX
    assert residual.ar1_fit(np.cumsum(rng.normal(size=2000)) * (-1) ** np.arange(2000))[0] == pytest.approx(
        -residual.PHI_MAX, abs=1e-3)


def test_the_ar1_bic_given_or_fitted_phi():
    rng = np.random.default_rng(3)
    e = rng.normal(0, 2.0, 50) + np.linspace(0, 3, 50)
    # at phi = 0 it is the white-noise BIC
    value, phi, urss = residual.bic_ar1(e, 2, 1.0, phi=0.0)
    assert value == pytest.approx(residual.bic(np.dot(e, e), 50, 2, 1.0)) and phi == 0.0
    assert urss == pytest.approx(np.dot(e, e))
    # at a given phi: the whitened residual's quadratic form, and the stationary term
    quad = e @ ar1_inverse_covariance(50, 0.4) @ e
    value, phi, urss = residual.bic_ar1(e, 3, 1.0, phi=0.4)
    assert urss == pytest.approx(quad) and phi == 0.4
    assert value == pytest.approx(50 * np.log(quad / 50) - np.log(1 - 0.16) + 3 * np.log(50))
    # fitted
    fphi, _, furss = residual.ar1_fit(e)
    value, phi, urss = residual.bic_ar1(e, 1, 1.0)
    assert (phi, urss) == (fphi, pytest.approx(furss))
    assert value == pytest.approx(50 * np.log(furss / 50) - np.log(1 - fphi ** 2) + np.log(50))
    # floored like the white BIC
    value, _, _ = residual.bic_ar1(np.zeros(10), 1, 3.0, phi=0.5)
    assert value == pytest.approx(10 * np.log((3e-12) ** 2) - np.log(0.75) + np.log(10))
    value, _, _ = residual.bic_ar1(np.zeros(10), 1, 0.0, phi=0.5)
    assert value == pytest.approx(10 * np.log(np.finfo(float).tiny / 10) - np.log(0.75) + np.log(10))


def test_ljung_box_is_its_formula():
    rng = np.random.default_rng(4)
    u = rng.normal(size=30) + 4.0  # the mean is removed
    c = u - u.mean()
    rho = np.array([np.dot(c[k:], c[:-k]) / np.dot(c, c) for k in range(1, 6)])
    q = 30 * 32 * np.sum(rho ** 2 / (30 - np.arange(1, 6)))
    out = residual.ljung_box(u, 5)
    assert out["lags"] == 5 and out["q"] == pytest.approx(q) and out["p_value"] == pytest.approx(stats.chi2.sf(q, 4))
    # the lags are capped at n - 2; below two lags (or for a constant) there is no test
    assert residual.ljung_box(u[:7], 20)["lags"] == 5
    short = residual.ljung_box(np.array([1.0, -1.0, 2.0, 0.5]), 20)
    assert short["lags"] == 2 and short["q"] > 0
    assert residual.ljung_box(np.array([1.0, -1.0, 2.0]), 20) == {"lags": 1, "q": 0.0, "p_value": 1.0}
    assert residual.ljung_box(np.full(30, 2.0), 5) == {"lags": 5, "q": 0.0, "p_value": 1.0}


def test_outliers_need_enough_points_and_a_scale():
    window = residual.OUTLIER_WINDOW
    rng = np.random.default_rng(5)
    r = rng.normal(0, 1.0, 2 * window)
    r[window] += 100.0
    assert residual.find_outliers(r[:-1]).sum() == 0  # too short to tell
    flags = residual.find_outliers(r)
    assert flags[window] and flags.sum() == 1
    # no spread at all: nothing is an outlier, however far
    flat = np.zeros(40)
    flat[20] = 5.0
    assert residual.find_outliers(flat).sum() == 0


def test_a_silent_stretch_scales_outliers_by_half_the_global_scale():
    # 120 points alternating +-1 (2 from their running median), then 80 zeros: the global robust SD is
    # 1.4826 x 2; in the silent stretch the local one is 0, floored at half the global one
    r = np.zeros(200)
    r[:120] = np.where(np.arange(120) % 2 == 0, 1.0, -1.0)
    edge = residual.OUTLIER_Z * 0.5 * 1.4826 * 2.0
    for h, expected in ((0.98 * edge, False), (1.02 * edge, True)):
        spiked = r.copy()
        spiked[170] += h
        flags = residual.find_outliers(spiked)
        assert bool(flags[170]) is expected and flags.sum() == int(expected)


def alternating_with_spread(level, a, b):
    """A residual whose point-to-point differences are exactly a + b x (the mean |level| of the two points)."""
    return (a + b * np.abs(level)) / 2 * (-1.0) ** np.arange(len(level))


def test_the_noise_profile_is_the_fitted_line_floored_and_normalised():
    level = np.linspace(0.0, 1.0, 200)
    g = residual.noise_profile(alternating_with_spread(level, 0.01, 1.0), level)
    expected = np.maximum(0.01 + level, 0.2 * 1.01)  # floored at 0.2 of its largest
    np.testing.assert_allclose(g, expected / np.sqrt(np.mean(expected ** 2)), rtol=1e-9)
    # the level's size counts, not its sign
    np.testing.assert_allclose(residual.noise_profile(alternating_with_spread(-level, 0.01, 1.0), -level), g,
                               rtol=1e-9)


def test_the_noise_profile_ratio_at_its_edge():
    level = np.linspace(0.0, 1.0, 200)
    ratio = residual.NOISE_PROFILE_MIN_RATIO
    for b, constant in (((ratio - 1) * 0.98, True), ((ratio - 1) * 1.02, False)):
        g = residual.noise_profile(alternating_with_spread(level, 1.0, b), level)
        assert bool(np.all(g == 1.0)) is constant, b
        if not constant:
            assert g.max() / g.min() == pytest.approx(1 + b)


def test_the_noise_profile_is_flat_without_a_sure_rising_slope_or_enough_points():
    level = np.linspace(0.0, 1.0, 200)
    falling = alternating_with_spread(level[::-1], 1.0, 3.0)  # noise falling as the level rises
    assert np.all(residual.noise_profile(falling, level) == 1.0)
    rising = alternating_with_spread(level, 0.2, 3.0)
    assert np.all(residual.noise_profile(rising, np.full(200, 2.0)) == 1.0)  # a level that never changes
    n = 2 * residual.OUTLIER_WINDOW
    assert np.all(residual.noise_profile(rising[:n - 1], level[:n - 1]) == 1.0)
    assert not np.all(residual.noise_profile(rising[:n], level[:n]) == 1.0)


# --------------------------------------------------------------------------
# effects
# --------------------------------------------------------------------------
def s_curve(x):
    return 1.0 + np.asarray(x, float) ** 2


def test_fit_data_holds_the_residual_weighted_and_whitened():
    x = np.linspace(1.0, 3.0, 30)
    m = s_curve(x) + np.sin(3 * x)
    weight = np.linspace(1.0, 2.0, 30)
    d = residual.fit_data(x, m, s_curve, phi=0.3, weight=weight)
    assert d.x0 == 1.0 and d.span == 2.0 and d.phi == 0.3
    np.testing.assert_allclose(d.s, s_curve(x))
    np.testing.assert_allclose(d.r, np.sin(3 * x))
    f, p = residual.periodogram(x, residual.whiten(np.sin(3 * x) * weight, 0.3))
    np.testing.assert_allclose(d.freq, f)
    np.testing.assert_allclose(d.power, p)
    np.testing.assert_allclose(d.w(x), residual.whiten(x * weight, 0.3))
    two = np.column_stack([x, x ** 2])
    np.testing.assert_allclose(d.w(two), residual.whiten(two * weight[:, None], 0.3))
    assert residual.fit_data(x, m, s_curve, x0=0.5).x0 == 0.5
    plain = residual.fit_data(x, m, s_curve)
    assert plain.phi == 0.0 and plain.weight is None and plain.w(x) is x


def test_the_linear_effects_are_generalised_least_squares():
    # offset, scale and drift: (b' Q r) / (b' Q b), Q the weighted AR(1) inverse covariance, b the basis
    rng = np.random.default_rng(6)
    x = np.linspace(0.0, 2.0, 25)
    m = s_curve(x) + 0.3 + rng.normal(0, 0.2, 25)
    weight = np.linspace(2.0, 0.5, 25)
    d = residual.fit_data(x, m, s_curve, phi=0.5, weight=weight)
    q = np.diag(weight) @ ar1_inverse_covariance(25, 0.5) @ np.diag(weight)
    for name, basis in (("offset", np.ones(25)), ("scale", s_curve(x)), ("drift", x)):
        got = residual.fit_effect(residual.EFFECTS[name], d)
        assert got.shape == (1,) and got[0] == pytest.approx((basis @ q @ d.r) / (basis @ q @ basis), rel=1e-9), name
    # on a curve that is zero, there is nothing to scale
    zero = residual.fit_data(x, m, lambda v: np.zeros_like(v))
    assert residual.fit_effect(residual.EFFECTS["scale"], zero)[0] == 0.0


def test_the_delay_is_found_between_grid_points_and_bounded():
    x = np.linspace(0.0, 10.0, 400)
    curve = residual.SimulatedCurve(np.linspace(-5.0, 15.0, 2001), np.tanh(np.linspace(-5.0, 15.0, 2001) - 5.0))
    bound = residual.DELAY_BOUND_FRACTION * 10.0
    step = 2 * bound / (residual.DELAY_GRID_POINTS - 1)
    for tau in (0.37 * step, 3.5 * step, -7.3 * step):  # between the grid's points
        d = residual.fit_data(x, curve(x - tau), curve)
        assert residual.fit_effect(residual.EFFECTS["delay"], d)[0] == pytest.approx(tau, abs=1e-4)
    for tau, expected in ((1.5 * bound, bound), (-1.5 * bound, -bound)):  # beyond: at the bound
        d = residual.fit_data(x, curve(x - tau), curve)
        assert residual.fit_effect(residual.EFFECTS["delay"], d)[0] == pytest.approx(expected, abs=1e-4)
    lo, hi = residual.EFFECTS["delay"].bounds(d)
    assert (lo[0], hi[0]) == (pytest.approx(-bound), pytest.approx(bound))


def test_damping_is_fitted_within_its_bounds():
    x = np.linspace(2.0, 6.0, 60)
    d = residual.fit_data(x, s_curve(x) * np.exp(-0.3 * (x - 2.0)), s_curve)
    assert residual.fit_effect(residual.EFFECTS["damping"], d)[0] == pytest.approx(0.3, rel=1e-6)
    lo, hi = residual.EFFECTS["damping"].bounds(d)
    assert (lo[0], hi[0]) == (pytest.approx(-5.0), pytest.approx(5.0))  # exp(+-20) over the range of 4
    # its start: the linearised r = -zeta (x - x0) s
    small = residual.fit_data(x, s_curve(x) * (1 - 1e-3 * (x - 2.0)), s_curve)
    assert residual.EFFECTS["damping"].initial_guess(small)[0][0] == pytest.approx(1e-3, rel=1e-9)
    # far beyond its bound, the fit stops at it
    steep = residual.fit_data(x, s_curve(x) * np.exp(-8.0 * (x - 2.0)), s_curve)
    assert residual.fit_effect(residual.EFFECTS["damping"], steep)[0] == pytest.approx(5.0, rel=1e-6)


def test_the_generic_fit_keeps_the_best_start_clipped_into_its_bounds():
    # m = s + h(theta), h = (theta^2 - 1)^2 + 0.1 (theta - 1)^2: exact at 1, a worse local minimum near -1
    def model(x, s_fn, th, x0):
        return s_fn(x) + ((th[0] ** 2 - 1) ** 2 + 0.1 * (th[0] - 1) ** 2) * np.ones_like(np.asarray(x, float))

    x = np.linspace(0.0, 1.0, 20)
    d = residual.fit_data(x, s_curve(x), s_curve)
    for starts in ([-1.5, 1.5], [1.5, -1.5]):
        effect = residual.Effect("bump", ("t",), model, lambda d, s=starts: [np.array([v]) for v in s], "m = s + h")
        assert residual.fit_effect(effect, d)[0] == pytest.approx(1.0, abs=1e-3), starts
    bounded = residual.Effect("bump", ("t",), model, lambda d: [np.array([10.0])], "m = s + h",
                              bounds=lambda d: (np.array([0.5]), np.array([3.0])))
    assert residual.fit_effect(bounded, d)[0] == pytest.approx(1.0, abs=1e-3)


def test_the_harmonic_fit_takes_the_strongest_sinusoid_and_wraps_its_phase():
    x = np.linspace(0.0, 4.0, 300)
    r = 1.0 * np.sin(2 * np.pi * 3.1 * x + 3.0 + 2 * np.pi) + 0.4 * np.sin(2 * np.pi * 7.3 * x + 1.0)
    d = residual.fit_data(x, s_curve(x) + r, s_curve)
    amplitude, frequency, phase = residual.fit_effect(residual.EFFECTS["harmonic"], d)
    assert frequency == pytest.approx(3.1, abs=0.01) and amplitude == pytest.approx(1.0, abs=0.05)
    assert phase == pytest.approx(3.0, abs=0.15) and -np.pi < phase <= np.pi
    # alone and noiseless, a sinusoid is found exactly
    d = residual.fit_data(x, s_curve(x) + 0.5 * np.sin(2 * np.pi * 2.2 * x - 1.0), s_curve)
    np.testing.assert_allclose(residual.fit_effect(residual.EFFECTS["harmonic"], d), [0.5, 2.2, -1.0], atol=1e-4)


def test_a_harmonic_repeats_at_least_twice_over_the_range():
    x = np.linspace(0.0, 4.0, 300)
    d = residual.fit_data(x, s_curve(x) + np.sin(2 * np.pi * 0.3 * x), s_curve)  # 1.2 cycles
    lo, hi = residual.EFFECTS["harmonic"].bounds(d)
    assert lo[1] == pytest.approx(residual.HARMONIC_MIN_CYCLES / 4.0) and hi[1] == d.freq[-1]
    assert np.all(np.isinf([lo[0], lo[2], hi[0], hi[2]]))
    frequency = residual.fit_effect(residual.EFFECTS["harmonic"], d)[1]
    assert residual.HARMONIC_MIN_CYCLES / 4.0 <= frequency < 0.6


def test_local_peaks_count_plateaus_and_ends():
    power = np.array([0.5, 0.1, 0.9, 0.2, 0.3, 0.8])
    np.testing.assert_array_equal(effects._local_peaks(power, 3), [2, 5, 0])
    np.testing.assert_array_equal(effects._local_peaks(power, 2), [2, 5])
    plateau = np.array([0.0, 0.1, 0.5, 0.5, 0.1, 0.05])
    assert set(effects._local_peaks(plateau, 2)) == {2, 3}


@pytest.mark.parametrize("name, params, law", [
    ("none", {}, lambda x, s: s),
    ("offset", {"c": 0.5}, lambda x, s: s + 0.5),
    ("scale", {"k": -0.2}, lambda x, s: 0.8 * s),
    ("drift", {"a": 2.0}, lambda x, s: s + 2.0 * x),
    ("delay", {"tau": 0.25}, lambda x, s: s_curve(x - 0.25)),
    ("damping", {"zeta": 0.5}, lambda x, s: s * np.exp(-0.5 * (x - 1.0))),
    ("harmonic", {"amplitude": 0.3, "frequency": 1.5, "phase": 0.2},
     lambda x, s: s + 0.3 * np.sin(2 * np.pi * 1.5 * x + 0.2)),
])
def test_apply_effect_is_each_effects_law(name, params, law):
    x = np.array([2.0, 1.0, 3.0, 1.5])  # the reference x0 defaults to the smallest x, 1.0
    np.testing.assert_allclose(residual.apply_effect(name, x, s_curve, params), law(x, s_curve(x)))
    np.testing.assert_allclose(residual.apply_effects([{"effect": name, "parameters": params}], x, s_curve),
                               law(x, s_curve(x)))


def test_apply_effect_takes_the_reference_given():
    x = np.array([2.0, 3.0])
    np.testing.assert_allclose(residual.apply_effect("damping", x, s_curve, {"zeta": 0.5}, x0=0.0),
                               s_curve(x) * np.exp(-0.5 * x))
    stack = [{"effect": "offset", "parameters": {"c": 1.0}}, {"effect": "damping", "parameters": {"zeta": 0.5}}]
    np.testing.assert_allclose(residual.apply_effects(stack, x, s_curve, x0=0.0), (s_curve(x) + 1.0) * np.exp(-0.5 * x))
    np.testing.assert_allclose(residual.apply_effects(stack, x, s_curve), (s_curve(x) + 1.0) * np.exp(-0.5 * (x - 2)))
    np.testing.assert_allclose(residual.apply_effects(stack[::-1], x, s_curve, x0=0.0),
                               s_curve(x) * np.exp(-0.5 * x) + 1)


def test_an_effect_without_its_parameters_is_named():
    with pytest.raises(residual.AnalysisInputError,
                       match=r"effect 'harmonic' needs parameters \['frequency', 'phase'\]"):
        residual.apply_effect("harmonic", np.arange(3.0), s_curve, {"amplitude": 1.0})
    with pytest.raises(residual.AnalysisInputError, match=r"unknown effect 'wobble'; catalogue: none, offset, scale"):
        residual.apply_effect("wobble", np.arange(3.0), s_curve, {})


def test_compose_applies_each_effect_to_the_curve_before_it():
    x = np.array([1.0, 2.0, 4.0])
    E = residual.EFFECTS
    fn = residual.compose(s_curve, [(E["scale"], [0.5]), (E["drift"], [2.0])], x0=1.0)
    np.testing.assert_allclose(fn(x), 1.5 * s_curve(x) + 2.0 * x)
    fn = residual.compose(s_curve, [(E["delay"], [1.0]), (E["damping"], [0.1])], x0=1.0)
    np.testing.assert_allclose(fn(x), s_curve(x - 1.0) * np.exp(-0.1 * (x - 1.0)))
    assert residual.compose(s_curve, [], 0.0) is s_curve


# --------------------------------------------------------------------------
# selection
# --------------------------------------------------------------------------
def cands(**bics):
    k = {"none": 0, "offset": 1, "scale": 1, "drift": 1, "delay": 1, "damping": 1, "harmonic": 3}
    return {name: {"k": k[name], "bic": b} for name, b in bics.items()}


def test_select_needs_the_margin_and_more_parameters_must_pay_it_again():
    margin = residual.BIC_MARGIN
    assert residual.select(cands(none=0.0, offset=-margin)) == "none"  # exactly the margin: not enough
    assert residual.select(cands(none=0.0, offset=-margin - 1e-9)) == "offset"
    assert residual.select(cands(none=0.0, offset=-margin - 1, scale=-margin - 2)) == "scale"  # best of its k
    assert residual.select(cands(none=0.0, offset=-20.0, harmonic=-20.0 - margin)) == "offset"
    assert residual.select(cands(none=0.0, offset=-20.0, harmonic=-20.0 - margin - 1e-9)) == "harmonic"
    assert residual.select(cands(none=0.0, harmonic=-margin - 1)) == "harmonic"
    assert residual.select(cands(none=0.0, offset=-3.0), margin=2.0) == "offset"
    assert residual.select(cands(none=0.0)) == "none"


def test_rivals_beat_none_and_come_within_the_margin_of_the_choice():
    margin = residual.BIC_MARGIN
    c = cands(none=0.0, offset=-30.0, scale=-30.0 + margin - 0.1, drift=-30.0 + margin + 0.1, delay=-margin + 0.1,
              damping=-margin - 0.1)
    assert residual.rivals(c, "offset") == ["scale"]
    c = cands(none=0.0, offset=-12.0, damping=-margin - 0.1, delay=-margin)
    assert residual.rivals(c, "offset") == ["damping"]
    assert residual.rivals(c, "none") == []
    assert residual.rivals(cands(none=0.0, offset=-30.0, scale=-26.0), "offset", margin=3.0) == []
    assert residual.rivals(cands(none=0.0, offset=-30.0, scale=-28.0), "offset", margin=3.0) == ["scale"]


def test_the_noise_model_alternation_stops_when_phi_settles():
    tol = residual.PHI_TOLERANCE
    for move, calls in ((0.5 * tol, 1), (1.5 * tol, residual.AR_ITERATIONS), (-1.5 * tol, residual.AR_ITERATIONS)):
        seen = []

        def fit_at(phi):
            seen.append(phi)
            return {"phi": phi + move, "n": len(seen)}

        fit = selection._alternate(fit_at, 0.2)
        assert len(seen) == calls and fit["n"] == calls, move
        np.testing.assert_allclose(seen, 0.2 + move * np.arange(calls))  # each pass starts at the last phi


def points(x, m, curve, weight=None):
    return selection._Points(x=x, m=m, curve=curve, x0=float(x[0]), scale=float(np.max(np.abs(m))),
                             weight=np.ones(len(x)) if weight is None else weight)


def test_a_fitted_stack_is_scored_under_its_weighted_ar1_bic():
    rng = np.random.default_rng(7)
    x = np.linspace(1.0, 3.0, 40)
    m = s_curve(x) + 0.5 + rng.normal(0, 0.1, 40)
    weight = np.linspace(0.5, 1.5, 40)
    p = points(x, m, s_curve, weight)
    score = selection._score(p, [(residual.EFFECTS["offset"], np.array([0.4]))])
    e = m - s_curve(x) - 0.4
    value, phi, _ = residual.bic_ar1(e * weight, 1, p.scale)
    np.testing.assert_allclose(score["prediction"], s_curve(x) + 0.4)
    np.testing.assert_allclose(score["e"], e)
    assert (score["bic"], score["phi"]) == (pytest.approx(value), pytest.approx(phi))
    assert score["rss"] == pytest.approx(np.dot(e, e)) and score["rmse"] == pytest.approx(np.sqrt(np.mean(e * e)))


def test_the_joint_refinement_corrects_effects_fitted_one_after_another():
    x = np.linspace(0.0, 4.0, 60)
    m = 1.2 * s_curve(x) + 0.7 * x  # noiseless: (1 + 0.2) s + 0.7 x
    p = points(x, m, s_curve)
    E = residual.EFFECTS
    stack = selection._refine(p, [(E["scale"], np.array([0.5])), (E["drift"], np.array([0.0]))], 0.0)
    assert [e.name for e, _ in stack] == ["scale", "drift"]
    np.testing.assert_allclose([stack[0][1][0], stack[1][1][0]], [0.2, 0.7], rtol=1e-6)
    assert selection._refine(p, [], 0.0) == []
    # a start on a bound is moved inside it first (least squares needs an inner start), then fitted
    bound = residual.DELAY_BOUND_FRACTION * 4.0
    delayed = points(x, s_curve(x - 0.3), s_curve)
    stack = selection._refine(delayed, [(E["delay"], np.array([bound])), (E["offset"], np.array([0.0]))], 0.0)
    assert stack[0][1][0] == pytest.approx(0.3, abs=1e-5) and stack[1][1][0] == pytest.approx(0.0, abs=1e-5)


def test_an_effect_on_top_of_another_and_a_stack_refitted():
    rng = np.random.default_rng(8)
    x = np.linspace(0.0, 4.0, 80)
    m = s_curve(x) + 0.5 + 0.3 * x + rng.normal(0, 0.05, 80)
    p = points(x, m, s_curve)
    E = residual.EFFECTS
    base = selection._fit_on_top(p, [], E["offset"], 0.0)
    assert [e.name for e, _ in base["stack"]] == ["offset"]
    both = selection._fit_on_top(p, base["stack"], E["drift"], base["phi"])
    assert [e.name for e, _ in both["stack"]] == ["offset", "drift"]
    # jointly refitted: the offset no longer carries the drift's mean
    assert both["stack"][0][1][0] == pytest.approx(0.5, abs=0.05) and both["stack"][1][1][0] == pytest.approx(
        0.3, abs=0.03)
    assert both["rmse"] < 0.06 < base["rmse"]
    refit = selection._refit(p, [(E["offset"], np.array([0.0])), (E["drift"], np.array([0.0]))], 0.0)
    np.testing.assert_allclose([refit["stack"][0][1][0], refit["stack"][1][1][0]],
                               [both["stack"][0][1][0], both["stack"][1][1][0]], rtol=1e-4)
    record = selection._candidate_record(E["drift"], both)
    assert record["parameters"] == {"a": both["stack"][1][1][0]} and record["k"] == 1
    assert record["parameter_units"] == {"a": "y/x"} and record["model"] == "m = s + a x"
    assert (record["rss"], record["bic"], record["rmse"], record["noise_lag1_autocorrelation"]) == (
        both["rss"], both["bic"], both["rmse"], both["phi"])


# --------------------------------------------------------------------------
# structure
# --------------------------------------------------------------------------
def test_the_lack_of_fit_basis_is_legendre_in_x_and_in_the_curve():
    x = np.linspace(2.0, 6.0, 9)
    s = np.exp(x)
    basis = residual.lack_of_fit_basis(x, s)
    xu = (x - 4.0) / 2.0
    su = 2 * (s - s.min()) / np.ptp(s) - 1
    expected = [np.ones(9), xu, (3 * xu ** 2 - 1) / 2, (5 * xu ** 3 - 3 * xu) / 2,
                (35 * xu ** 4 - 30 * xu ** 2 + 3) / 8, su, (3 * su ** 2 - 1) / 2, (5 * su ** 3 - 3 * su) / 2]
    assert basis.shape == (9, residual.LACK_OF_FIT_X_DEGREE + 1 + residual.LACK_OF_FIT_S_DEGREE)
    np.testing.assert_allclose(basis, np.column_stack(expected), atol=1e-12)
    # a flat curve adds no columns; a flat x maps to zero
    assert residual.lack_of_fit_basis(x, np.ones(9)).shape == (9, residual.LACK_OF_FIT_X_DEGREE + 1)
    np.testing.assert_allclose(residual.lack_of_fit_basis(np.ones(9), x)[:, 1], 0.0)


def test_the_verdict_finds_a_smooth_shape_the_effects_left():
    rng = np.random.default_rng(9)
    x = np.linspace(0.0, 1.0, 150)
    noise_only = rng.normal(0, 1.0, 150)
    bowed = noise_only + 3.0 * (6 * x ** 2 - 6 * x + 1)  # a Legendre P2 bow, 3 SDs
    clean = residual.verdict(x, noise_only, np.sin(5 * x), 0.0, 1, 1.0)
    v = residual.verdict(x, bowed, np.sin(5 * x), 0.0, 1, 1.0)
    assert clean["explained"] and not v["explained"]
    assert v["lack_of_fit"]["structured"] and v["lack_of_fit"]["delta_bic"] > residual.BIC_MARGIN
    assert v["lack_of_fit"]["k"] == residual.LACK_OF_FIT_X_DEGREE + 1 + residual.LACK_OF_FIT_S_DEGREE
    assert v["lack_of_fit"]["margin"] == residual.BIC_MARGIN
    assert v["lack_of_fit"]["basis"] == "Legendre P0-P4 of x, P1-P3 of the corrected curve"
    # the gain: the BIC of the residual alone less that with the basis fitted (white noise, phi refitted)
    base = residual.bic_ar1(bowed, 1, 1.0)[0]
    basis = residual.lack_of_fit_basis(x, np.sin(5 * x))
    coef = np.linalg.lstsq(basis, bowed, rcond=None)[0]
    after = residual.bic_ar1(bowed - basis @ coef, 1 + 8, 1.0)[0]
    assert v["lack_of_fit"]["delta_bic"] == pytest.approx(base - after, rel=0.05)
    assert clean["change_point"] == {"kind": None, "x": None, "delta_bic": None, "margin": residual.BIC_MARGIN,
                                     "structured": False}
    assert clean["ljung_box"]["alpha"] == residual.LJUNG_BOX_ALPHA and not clean["ljung_box"]["structured"]
    assert clean["ljung_box"]["lags"] == residual.LJUNG_BOX_LAGS


def test_the_verdict_weighs_the_residual_and_reads_a_change_point_given():
    rng = np.random.default_rng(10)
    x = np.linspace(0.0, 1.0, 150)
    e = rng.normal(0, 1.0, 150)
    weight = np.full(150, 0.5)
    v = residual.verdict(x, e, np.sin(5 * x), 0.3, 1, 1.0, weight=weight)
    assert v["ljung_box"] == {**residual.ljung_box(residual.whiten(0.5 * e, 0.3), residual.LJUNG_BOX_LAGS),
                              "alpha": residual.LJUNG_BOX_ALPHA, "structured": v["ljung_box"]["structured"]}
    change = {"kind": "step", "x": 0.5, "delta_bic": 30.0, "margin": residual.BIC_MARGIN, "structured": True}
    v = residual.verdict(x, e, np.sin(5 * x), 0.0, 1, 1.0, change=change)
    assert v["change_point"] is change and v["explained"] is False
    # an oscillation the AR(1) does not carry
    wavy = e + 1.5 * np.sin(2 * np.pi * 25 * x)
    v = residual.verdict(x, wavy, np.sin(5 * x), 0.0, 1, 1.0)
    assert v["ljung_box"]["structured"] and v["ljung_box"]["p_value"] < residual.LJUNG_BOX_ALPHA
    assert not v["explained"]


def test_phi_at_its_negative_bound_is_not_noise_either():
    rng = np.random.default_rng(3)
    x = np.linspace(0.0, 1.0, 150)
    e = rng.normal(0, 1.0, 150)
    for phi, at_bound in ((-(residual.PHI_MAX - 0.5e-3), True), (-(residual.PHI_MAX - 2e-3), False)):
        assert residual.verdict(x, e, np.sin(5 * x), phi, 0, 1.0)["phi_at_bound"] is at_bound


def test_breaks_include_their_threshold():
    v = np.array([0.0, 1.0, 2.0, 3.0])
    np.testing.assert_array_equal(structure._break("step", 1.0, v), [0.0, 1.0, 1.0, 1.0])
    np.testing.assert_array_equal(structure._break("hinge", 1.0, v), [0.0, 0.0, 1.0, 2.0])
    np.testing.assert_array_equal(structure._break("above", 1.0, v), [0.0, 0.0, 1.0, 2.0])
    np.testing.assert_array_equal(structure._break("below", 1.0, v), [1.0, 0.0, 0.0, 0.0])
    # the level breaks are breaks of the curve's value, the others of x
    np.testing.assert_array_equal(structure._break_column("below", 5.0, v, lambda x: 2 * x), [5.0, 3.0, 1.0, 0.0])
    np.testing.assert_array_equal(structure._break_column("step", 2.0, v, lambda x: 2 * x), [0.0, 0.0, 1.0, 1.0])


def test_the_change_point_scan_takes_all_of_an_exact_break():
    x = np.linspace(0.0, 1.0, 60)
    e = 2.0 * np.maximum(x - x[30], 0.0)  # a hinge at a grid point: all of it is explained there
    found = residual.change_point_scan(x, e, 0.0, np.ones(60))
    kind, xc, gain = found[0]
    assert (kind, xc) == ("hinge", x[30]) and gain == pytest.approx(np.dot(e, e))
    assert len(found) == 2 * residual.CHANGE_POINT_STARTS and {k for k, _, _ in found} == {"step", "hinge"}
    assert [g for _, _, g in found] == sorted([g for _, _, g in found], reverse=True)
    assert len(residual.change_point_scan(x, e, 0.0, np.ones(60), starts=1)) == 2
    # the level's breaks too (a saturation: the curve clipped above a threshold)
    level = np.sin(3 * x)
    clip = -np.maximum(level - np.sort(level)[40], 0.0)
    found = residual.change_point_scan(x, clip, 0.0, np.ones(60), level=level)
    assert found[0][:2] == ("above", np.sort(level)[40]) and found[0][2] == pytest.approx(np.dot(clip, clip))
    assert {k for k, _, _ in found} == {"step", "hinge", "above", "below"}
    # under AR(1) noise the gain is that of the whitened break
    found = residual.change_point_scan(x, e, 0.5, np.ones(60))
    assert found[0][:2] == ("hinge", x[30]) and found[0][2] == pytest.approx(
        np.dot(residual.whiten(e, 0.5), residual.whiten(e, 0.5)))


def test_the_change_point_scan_leaves_out_the_outer_points():
    w = residual.OUTLIER_WINDOW
    x = np.linspace(0.0, 1.0, 2 * w)
    assert residual.change_point_scan(x, x, 0.0, np.ones(2 * w)) == []
    x = np.linspace(0.0, 1.0, 2 * w + 1)
    found = residual.change_point_scan(x, np.sin(9 * x), 0.0, np.ones(2 * w + 1), level=np.full(2 * w + 1, 1.0))
    assert sorted(k for k, _, _ in found) == ["hinge", "step"]  # one place each; a flat level has no breaks
    assert all(xc == x[w] for _, xc, _ in found)


# --------------------------------------------------------------------------
# diagnosis: its guards and its record
# --------------------------------------------------------------------------
def test_json_cleaning():
    out = diagnosis._clean({"a": np.float64(1.5), "b": [np.int64(3), float("nan"), (np.inf, "t")],
                            "c": np.array([1.0, np.nan]), "d": True, "e": None, "f": 2})
    assert out == {"a": 1.5, "b": [3, None, [None, "t"]], "c": [1.0, None], "d": True, "e": None, "f": 2}
    assert type(out["a"]) is float and type(out["b"][0]) is int and type(out["f"]) is int


def test_an_unknown_experiment_is_named():
    with pytest.raises(residual.AnalysisInputError,
                       match=r"unknown experiment 'lab'; known: specimen, resistance, track$"):
        residual.diagnose(np.arange(20.0), np.arange(20.0), np.arange(20.0), np.arange(20.0), experiment="lab")
    with pytest.raises(residual.AnalysisInputError,
                       match=r"unknown experiment 'lab'; known: specimen, resistance, track$"):
        residual.mechanism("lab", "offset")


def test_the_mechanism_of_none_and_of_an_effect_not_listed():
    none = residual.mechanism("track", "none")
    assert none == {"name": "none", "switch": None,
                    "description": "the residual is consistent with noise; no missing mechanism is indicated"}
    none["name"] = "changed"
    assert residual.mechanism("track", "none")["name"] == "none"  # a copy each time
    entry = residual.mechanism("specimen", "drift")
    entry["switch"] = "changed"
    assert residual.mechanism("specimen", "drift")["switch"] == "bond_viscosity"
    other = residual.mechanism("specimen", "offset")
    assert other == {"name": "unexplained", "switch": None,
                     "description": "effect 'offset' has no mechanism listed for the specimen experiment"}


def test_the_overlap_points_at_their_edge():
    # the simulated range holds MIN_OVERLAP_POINTS measured points, or one fewer
    need = residual.MIN_OVERLAP_POINTS
    xm = np.append(np.arange(40.0), np.nan)
    ym = 0.1 * xm
    xs = np.linspace(0.0, need - 1.0, 50)
    result = residual.diagnose(xm, ym, np.append(xs, [np.nan, np.nan]), np.append(0.1 * xs, [1.0, 1.0]))
    assert result["records"]["overlap"]["n_points"] == need and result["n_points"] == need
    assert result["n_measured"] == 41 and result["n_simulated"] == 52  # the rows given, the dropped ones too
    xs = np.linspace(0.0, need - 2.0, 50)
    with pytest.raises(residual.AnalysisInputError) as error:
        residual.diagnose(xm, ym, xs, 0.1 * xs)
    fraction = 100 * (need - 2.0) / 39.0
    assert str(error.value) == (f"only {need - 1} measured points ({fraction:.3g} % of the measured x range) lie in "
                                f"the overlap with the simulated x range [0, {need - 2.0:.6g}]; need {need} points "
                                f"and {100 * residual.MIN_OVERLAP_FRACTION:g} %")


def test_no_overlap_at_all_is_refused():
    with pytest.raises(residual.AnalysisInputError, match=r"only 0 measured points \(0 % of the measured x range\)"):
        residual.diagnose(np.arange(20.0), np.arange(20.0), [100.0, 200.0], [1.0, 2.0])


def test_a_record_too_short_for_a_change_point():
    # 13 points: enough for a diagnosis, too few to place a break away from the ends
    n = 2 * residual.OUTLIER_WINDOW - 1
    assert n >= residual.MIN_OVERLAP_POINTS
    rng = np.random.default_rng(11)
    x = np.linspace(0.0, 1.0, n)
    result = residual.diagnose(x, 2 + x + rng.normal(0, 0.01, n), x, 2 + x)
    assert result["verdict"]["change_point"] == {"kind": None, "x": None, "delta_bic": None,
                                                 "margin": residual.BIC_MARGIN, "structured": False}


def test_a_noiseless_offset_is_rounding_free_and_fully_recorded():
    # an exact offset of 0.5 on a line: found, its mechanism named, the numbers of the record
    x = np.linspace(0.0, 10.0, 101)
    xs = np.linspace(-1.0, 11.0, 25)
    rng = np.random.default_rng(12)
    y = 3.0 + 0.2 * x + 0.5 + rng.normal(0, 0.01, 101)
    result = residual.diagnose(x, y, xs, 3.0 + 0.2 * xs, experiment="resistance")
    assert result["effect"] == "offset" and result["parameters"]["c"] == pytest.approx(0.5, abs=0.01)
    assert result["effects"][0]["mechanism"] == residual.mechanism("resistance", "offset")
    assert result["mechanism"] == residual.mechanism("resistance", "offset") and result["experiment"] == "resistance"
    assert result["explained"] is True and result["selection"]["warnings"] == []
    e = y - (3.0 + 0.2 * x + result["parameters"]["c"])
    assert result["rmse_after"] == pytest.approx(np.sqrt(np.mean(e ** 2)))
    assert result["rmse_before"] == pytest.approx(np.sqrt(np.mean((y - 3.0 - 0.2 * x) ** 2)))
    assert result["effects"][0]["rmse_after"] == pytest.approx(result["rmse_after"])
    assert result["r2_after"] == pytest.approx(1 - np.sum(e ** 2) / np.sum((y - y.mean()) ** 2))
    assert result["diagnostics_after"]["bias"] == pytest.approx(np.mean(e), abs=1e-9)
    assert result["diagnostics"]["bias"] == pytest.approx(np.mean(y - 3.0 - 0.2 * x))  # of r = m - s
    assert result["diagnostics"]["trend"]["slope"] == pytest.approx(stats.linregress(x, y - 3.0 - 0.2 * x).slope)
    phi = result["noise_lag1_autocorrelation"]
    innovation = np.sqrt(np.mean(residual.whiten(e, phi) ** 2))
    assert result["noise"]["innovation_sigma"] == pytest.approx(innovation, rel=1e-6)
    assert result["noise_sigma"] == result["noise"]["sigma"] == pytest.approx(innovation / np.sqrt(1 - phi ** 2),
                                                                              rel=1e-6)
    assert result["noise"]["phi_max"] == residual.PHI_MAX and result["noise"]["phi_at_bound"] is False
    assert result["x_range"] == [0.0, 10.0] == result["records"]["overlap"]["x_range"]
    assert result["records"]["overlap"]["fraction_of_measured_range"] == 1.0
    assert result["records"]["n_outliers"] == 0 and result["records"]["outliers_x"] == []
    assert result["selection"]["bic_margin"] == residual.BIC_MARGIN and result["selection"]["max_stages"] == 2
    assert result["selection"]["at_precision"] is False
    assert result["candidates"]["offset"]["delta_bic_vs_none"] == pytest.approx(
        result["candidates"]["none"]["bic"] - result["candidates"]["offset"]["bic"])
    assert [st["stage"] for st in result["stages"]] == [1, 2, "pairs"]
    assert [st["effect"] for st in result["stages"]] == ["offset", "none", "none"]
    assert len(result["stages"][1]["delta_bic"]) == 5  # the five effects left, on top of the offset
    assert len(result["stages"][2]["delta_bic"]) == 15  # every pair of stage 1's six fits
    assert result["candidates"]["none"]["k"] == 0 and result["candidates"]["none"]["parameters"] == {}
    assert result["stages"][0]["delta_bic"]["offset"] == pytest.approx(
        result["candidates"]["none"]["bic"] - result["candidates"]["offset"]["bic"])


def test_a_zero_record_is_at_its_precision():
    # measured and simulated both zero: no scale, no residual; nothing to find, nothing unexplained
    x = np.linspace(0.0, 1.0, 30)
    result = residual.diagnose(x, np.zeros(30), x, np.zeros(30), experiment="track")
    assert result["effects"] == [] and result["explained"] is True and result["selection"]["at_precision"] is True
    assert result["mechanism"]["name"] == "none" and result["stages"] == []
    assert result["rmse_before"] == 0.0 and result["r2_before"] is None  # no variance: R^2 undefined (null)
    # no size either: the exact fit's floor is taken at a unit scale, (1e-12)^2 per point
    assert result["candidates"]["none"]["bic"] == pytest.approx(30 * np.log(1e-24))


def test_a_step_is_outside_the_catalogue_and_the_warning_says_why():
    # a line with a step of 0.3 at x = 0.5 (15 noise SDs): no effect, nor a pair, leaves noise
    rng = np.random.default_rng(13)
    x = np.linspace(0.0, 1.0, 40)
    xs = np.linspace(-0.1, 1.1, 30)
    result = residual.diagnose(x, 1 + x + 0.3 * (x >= 0.5) + rng.normal(0, 0.02, 40), xs, 1 + xs,
                               experiment="specimen")
    v = result["verdict"]
    assert result["explained"] is False and v["change_point"]["structured"] is True
    assert v["change_point"]["kind"] == "step" and v["change_point"]["x"] == x[20]  # the first point past 0.5
    assert v["change_point"]["delta_bic"] > residual.BIC_MARGIN
    best = " + ".join(e["effect"] for e in result["effects"]) or "none"
    assert result["selection"]["warnings"] == [
        f"outside the catalogue: the residual left after the best catalogue fit ({best}) is still structured beyond "
        f"its noise model (Ljung-Box p {v['ljung_box']['p_value']:.2g}, lack-of-fit BIC gain "
        f"{v['lack_of_fit']['delta_bic']:.1f}, change point step at {v['change_point']['x']}, phi at bound "
        f"{v['phi_at_bound']}); no mechanism is named"]
    assert result["mechanism"] == {"name": "unexplained", "switch": None,
                                   "description": "the residual is outside the catalogue: no catalogue effect, nor a "
                                                  "chain of them, leaves noise; no mechanism is named"}
    assert all(e["mechanism"] == result["mechanism"] for e in result["effects"])


def offset_against_drift(c, max_stages=None):
    """A curve 1 + x^2 with c (1 - 2x) added over x in [0, 1]: an offset and a drift that cancel in the mean."""
    rng = np.random.default_rng(0)
    x = np.linspace(0.0, 1.0, 60)
    xs = np.linspace(-0.1, 1.1, 50)
    return residual.diagnose(x, s_curve(x) + c * (1 - 2 * x) + rng.normal(0, 0.05, 60), xs, s_curve(xs),
                             max_stages=max_stages)


def test_an_offset_and_a_drift_that_cancel_are_found_as_a_pair():
    result = offset_against_drift(0.3)
    assert result["stages"][0]["effect"] == "none"  # neither alone beats the margin
    pairs = result["stages"][1]
    assert pairs["stage"] == "pairs" and pairs["effect"] == "offset+drift"
    assert len(pairs["delta_bic"]) == 15 and max(pairs["delta_bic"], key=pairs["delta_bic"].get) == "offset+drift"
    assert pairs["delta_bic"]["offset+drift"] > residual.BIC_MARGIN
    params = {e["effect"]: e["parameters"] for e in result["effects"]}
    assert set(params) == {"offset", "drift"} and result["explained"]
    assert params["offset"]["c"] == pytest.approx(0.3, abs=0.04)
    assert params["drift"]["a"] == pytest.approx(-0.6, abs=0.06)
    # one stage at most: no pairs are tried
    single = offset_against_drift(0.3, max_stages=1)
    assert [s["stage"] for s in single["stages"]] == [1] and single["effects"] == []


# a simulated curve with curvature, on the measured grid and a wider simulated one (the two tests below)
_WAVY_X, _WAVY_XS = np.linspace(0.0, 1.0, 60), np.linspace(-0.3, 1.3, 80)


def _wavy(v):
    return 2 + np.sin(3 * np.asarray(v, float))


def test_of_two_effects_that_do_not_commute_the_better_order_is_kept():
    # (s + c) exp(-zeta x) on s = 2 + sin 3x: the stages find damping, then the offset on top of it, i.e.
    # s exp(-zeta x) + c; the order the record was made in fits better and replaces it
    rng = np.random.default_rng(1)
    x, xs, s = _WAVY_X, _WAVY_XS, _wavy
    result_y = (s(x) + 0.3) * np.exp(-0.6 * x) + rng.normal(0, 0.02, 60)
    result = residual.diagnose(x, result_y, xs, s(xs))
    assert [st["effect"] for st in result["stages"]] == ["damping", "offset"]
    assert [st["stage"] for st in result["stages"]] == [1, 2]  # two effects: no pairs tried
    assert [e["effect"] for e in result["effects"]] == ["offset", "damping"] and result["explained"]
    assert result["effects"][0]["parameters"]["c"] == pytest.approx(0.3, abs=0.05)
    assert result["effects"][1]["parameters"]["zeta"] == pytest.approx(0.6, abs=0.05)
    assert result["effect"] == "offset" and result["parameters"] == result["effects"][0]["parameters"]
    # the RMSE after each: the offset alone leaves the damping, both leave the noise
    assert result["effects"][0]["rmse_after"] > 3 * result["effects"][1]["rmse_after"]
    assert result["rmse_after"] == result["effects"][1]["rmse_after"] < 1.3 * 0.02
    # the effects as reported reproduce the corrected curve from the overlap's first x
    corrected = residual.apply_effects(result["effects"], x, residual.simulated_interpolant(xs, s(xs)),
                                       x0=result["x_range"][0])
    assert np.sqrt(np.mean((result_y - corrected) ** 2)) == pytest.approx(result["rmse_after"], rel=1e-9)


def test_a_first_pick_that_only_mimics_is_swapped_for_the_effect_put_in():
    # s(x - tau) + c on s = 2 + sin 3x: stage 1 takes damping (the best single mimic of the pair), stage 2 the
    # offset; then the delay in place of the damping lowers the BIC (as many parameters: no margin needed)
    rng = np.random.default_rng(2)
    x, xs, s = _WAVY_X, _WAVY_XS, _wavy
    result = residual.diagnose(x, s(x - 0.05) + 0.3 + rng.normal(0, 0.02, 60), xs, s(xs))
    assert [st["effect"] for st in result["stages"]] == ["damping", "offset"]
    (swap,) = result["swapped"]
    assert (swap["out"], swap["in"]) == ("damping", "delay") and swap["delta_bic"] > 0
    assert result["removed"] == []
    params = {e["effect"]: e["parameters"] for e in result["effects"]}
    assert params["delay"]["tau"] == pytest.approx(0.05, abs=0.01) and params["offset"]["c"] == pytest.approx(
        0.3, abs=0.03)
    assert result["explained"] and result["rmse_after"] < 1.3 * 0.02


def test_the_change_point_counts_its_place_as_a_parameter():
    # white noise and a step of 2 SDs at x[50], against a simulated line: the step found near it and refitted,
    # less ln n for its place (the least-squares height is the GLS one at the fitted phi, near zero here)
    rng = np.random.default_rng(14)
    x = np.linspace(0.0, 1.0, 100)
    curve = residual.SimulatedCurve(x, 1 + x)
    m = 1 + x + rng.normal(0, 1.0, 100) + 2.0 * (x >= x[50])
    p = points(x, m, curve)
    chosen = selection._score(p, [])
    change = structure.change_point(p, chosen)
    assert change["kind"] == "step" and abs(change["x"] - x[50]) <= 3.5 * (x[1] - x[0])
    assert change["structured"] is True
    step = (x >= change["x"]).astype(float)
    e = m - curve(x)
    h = np.dot(step, e) / np.dot(step, step)
    expected = chosen["bic"] - residual.bic_ar1(e - h * step, 1, p.scale)[0] - np.log(100)
    assert change["delta_bic"] == pytest.approx(expected, abs=0.1)  # + ln n would be 9 off
    assert change["margin"] == residual.BIC_MARGIN


def test_a_saturation_is_a_break_in_the_curves_level():
    # m = min(s, L) on a curve that rises and falls: a hinge in the level above L, not anywhere in x
    rng = np.random.default_rng(15)
    x = np.linspace(0.0, 1.0, 120)
    level = 2 + np.sin(2 * np.pi * 1.5 * x)
    curve = residual.SimulatedCurve(x, level)
    m = np.minimum(level, 2.6) + rng.normal(0, 0.01, 120)
    p = points(x, m, curve)
    change = structure.change_point(p, selection._score(p, []))
    assert change["kind"] == "above" and change["x"] == pytest.approx(2.6, abs=0.02)
    assert change["structured"] and change["delta_bic"] > 100


XS = np.linspace(-0.1, 1.1, 30)  # a simulated grid beyond the measured [0, 1] on both sides


def line(v):
    return 1 + np.asarray(v, float)


def test_an_unexplained_diagnosis_names_no_mechanism_for_its_effects_either():
    # a step on top of an offset: the best catalogue fit takes the offset's part, and what is left is a step
    rng = np.random.default_rng(13)
    x = np.linspace(0.0, 1.0, 40)
    result = residual.diagnose(x, line(x) + 0.5 + 0.3 * (x >= 0.5) + rng.normal(0, 0.02, 40), XS, line(XS),
                               experiment="specimen")
    assert result["explained"] is False and result["effects"]
    for entry in result["effects"]:
        assert entry["mechanism"] == result["mechanism"] and entry["mechanism"]["name"] == "unexplained"
    best = " + ".join(e["effect"] for e in result["effects"])
    assert f"best catalogue fit ({best})" in result["selection"]["warnings"][0]


def test_gross_outliers_are_set_aside_before_the_fit():
    rng = np.random.default_rng(4)
    x = np.linspace(0.0, 1.0, 80)
    y = line(x) + 0.5 + rng.normal(0, 0.02, 80)
    y[20] += 1.0  # 50 noise SDs
    y[50] -= 1.0
    result = residual.diagnose(x, y, XS, line(XS))
    rec = result["records"]
    assert rec["n_outliers"] == 2 and rec["outliers_x"] == [x[20], x[50]]
    assert rec["outlier_rule"] == (f"|r - running median of {residual.OUTLIER_WINDOW}| > {residual.OUTLIER_Z:g} "
                                   f"local robust SD")
    assert result["n_points"] == 78 and rec["overlap"]["n_points"] == 80
    keep = np.ones(80, bool)
    keep[[20, 50]] = False
    assert result["effect"] == "offset"
    assert result["parameters"]["c"] == pytest.approx(np.mean(y[keep] - line(x[keep])), abs=1e-3)
    assert result["rmse_before"] == pytest.approx(np.sqrt(np.mean((y[keep] - line(x[keep])) ** 2)))


def test_effects_that_fit_about_as_well_are_named_as_rivals():
    # on a curve that is nearly constant (10 to 10.1), an offset and a gain are nearly the same effect
    rng = np.random.default_rng(3)
    x = np.linspace(0.0, 1.0, 60)
    result = residual.diagnose(x, 10 + 0.1 * x + 0.3 + rng.normal(0, 0.05, 60), XS, 10 + 0.1 * XS)
    chosen = result["effect"]
    assert {chosen, *result["selection"]["ambiguous_with"]} == {"offset", "scale"}
    c = result["candidates"]
    assert abs(c["offset"]["bic"] - c["scale"]["bic"]) < residual.BIC_MARGIN


def test_heteroscedastic_noise_is_weighted_and_its_sigma_is_the_records():
    # noise SD 2 % of a curve rising from 1 to 10, and an offset: the noise's own RMS is reported
    rng = np.random.default_rng(5)
    x = np.linspace(0.0, 1.0, 150)
    s = 1 + 9 * x
    result = residual.diagnose(x, s + 0.5 + 0.02 * s * rng.normal(size=150), XS, 1 + 9 * XS)
    assert result["effect"] == "offset" and result["parameters"]["c"] == pytest.approx(0.5, abs=0.02)
    assert result["noise_sigma"] == pytest.approx(np.sqrt(np.mean((0.02 * s) ** 2)), rel=0.15)


def test_correlated_noise_is_reported_as_its_ar1_model():
    rng = np.random.default_rng(6)
    x = np.linspace(0.0, 1.0, 200)
    e = np.empty(200)
    e[0] = rng.normal(0, 0.05)
    for i in range(1, 200):
        e[i] = 0.6 * e[i - 1] + rng.normal(0, 0.05 * np.sqrt(1 - 0.36))
    result = residual.diagnose(x, line(x) + e, XS, line(XS))
    phi = result["noise_lag1_autocorrelation"]
    assert result["effects"] == [] and phi == pytest.approx(0.6, abs=0.15)
    assert result["noise"]["lag1_autocorrelation"] == phi and result["noise"]["model"] == "AR(1) on the point index"
    assert result["noise_sigma"] == pytest.approx(result["noise"]["innovation_sigma"] / np.sqrt(1 - phi ** 2))
    assert result["noise_sigma"] == pytest.approx(0.05, rel=0.2)
    assert result["selection"]["criterion"] == ("BIC = n ln(|u|^2/n) - ln(1 - phi^2) + k ln(n), u the AR(1)-whitened "
                                                "residual")
    assert "bic_margin" in result["selection"]["rule"] and result["selection"]["rule"].startswith("stage by stage")


def test_a_measured_record_without_a_spread_or_a_row_is_refused():
    # every row at one x (merged into one point), or every row NaN: no overlap to speak of
    with pytest.raises(residual.AnalysisInputError, match=r"^only 1 measured points \(0 % of the measured x range\)"):
        residual.diagnose(np.full(20, 0.5), np.arange(20.0), XS, line(XS))
    with pytest.raises(residual.AnalysisInputError, match=r"^only 0 measured points \(0 % of the measured x range\)"):
        residual.diagnose(np.full(20, np.nan), np.arange(20.0), XS, line(XS))


def test_the_overlap_fraction_at_exactly_its_minimum_is_enough():
    # measured x in [0, 10] by 1/16; the simulated range [0, 1] holds 17 of them: 1/10 of the range exactly
    xm = np.arange(161) / 16
    xs = np.linspace(0.0, 1.0, 9)
    assert 1.0 / 10.0 == residual.MIN_OVERLAP_FRACTION
    result = residual.diagnose(xm, line(xm), xs, line(xs))
    assert result["records"]["overlap"]["fraction_of_measured_range"] == residual.MIN_OVERLAP_FRACTION
    with pytest.raises(residual.AnalysisInputError, match="of the measured x range"):
        residual.diagnose(xm, line(xm), xs[:-1], line(xs[:-1]))  # [0, 0.875]: 8.75 %


def test_the_delay_candidate_counts_the_points_it_takes_from_outside_the_simulated_grid():
    # m(x) = s(x - 0.05) with the simulated grid starting at the measured one: the first points need s before it
    rng = np.random.default_rng(16)
    x = np.linspace(0.0, 1.0, 60)
    xs = np.linspace(0.0, 1.3, 80)

    def s(v):
        return 2 + np.tanh(4 * np.asarray(v, float) - 2)

    result = residual.diagnose(x, s(x - 0.05) + rng.normal(0, 0.01, 60), xs, s(xs))
    delay = result["candidates"]["delay"]
    assert result["effect"] == "delay" and delay["parameters"]["tau"] == pytest.approx(0.05, abs=0.002)
    assert delay["n_outside_simulated"] == np.sum(x - delay["parameters"]["tau"] < 0.0) == 3
    assert all("n_outside_simulated" not in c for name, c in result["candidates"].items() if name != "delay")


def test_the_joint_refinement_of_one_effect_and_of_three():
    x = np.linspace(0.0, 4.0, 60)
    E = residual.EFFECTS
    # one effect from a poor start: its least-squares value
    p = points(x, s_curve(x) + 0.4, s_curve)
    (only,) = selection._refine(p, [(E["offset"], np.array([0.0]))], 0.0)
    assert only[0] is E["offset"] and only[1][0] == pytest.approx(0.4, rel=1e-6)
    # three: each keeps its own parameter, in order ((1 + k) s + a x + c)
    p = points(x, 1.2 * s_curve(x) + 0.7 * x + 0.1, s_curve)
    stack = selection._refine(p, [(E["scale"], np.array([0.5])), (E["drift"], np.array([0.0])),
                                  (E["offset"], np.array([0.0]))], 0.0)
    assert [e.name for e, _ in stack] == ["scale", "drift", "offset"]
    np.testing.assert_allclose([t[0] for _, t in stack], [0.2, 0.7, 0.1], rtol=1e-6, atol=1e-9)
