"""analysis/synthetic.py: the records of known content the residual analysis is checked on.

Each shape is checked against its closed form (the module docstring's numbers), each effect against the
law it writes out, each noise kind against the statistics it promises, and the signature overlap against
the cosine of two signatures computed here by hand.
"""
import numpy as np
import pytest

from analysis import synthetic as synth


# --------------------------------------------------------------------------
# Shapes
# --------------------------------------------------------------------------
def test_specimen_stress_rises_to_its_peak_and_softens_by_the_power_law():
    # quadratic rise 5.4 (2u - u^2), u = strain / 0.06, then 5.4 u^-1.14 (the lab post-peak exponent)
    strain = np.array([-0.01, 0.0, 0.015, 0.03, 0.06, 0.09, 0.12, 0.3])
    u = strain / 0.06
    expected = [0.0, 0.0, 5.4 * (2 * u[2] - u[2] ** 2), 5.4 * 0.75, 5.4, 5.4 * 1.5 ** -1.14, 5.4 * 2 ** -1.14,
                5.4 * 5 ** -1.14]
    np.testing.assert_allclose(synth.specimen_stress(strain), expected, rtol=1e-12, atol=1e-15)
    # continuous at the peak from both sides
    assert synth.specimen_stress(0.06 * (1 - 1e-9)) == pytest.approx(5.4, rel=1e-8)
    assert synth.specimen_stress(0.06 * (1 + 1e-9)) == pytest.approx(5.4, rel=1e-8)


def test_resistance_is_the_papers_simulated_fit():
    y = np.array([0.0, 1.0, 2.0, 6.0])
    np.testing.assert_allclose(synth.resistance_kN(y), 2.63 - 13.01 * y + 27.26 * y ** 0.75, rtol=1e-12)
    assert synth.resistance_kN(1.0) == pytest.approx(2.63 - 13.01 + 27.26)
    # below zero the power term is dropped (y^0.75 is undefined there), the line goes on
    assert synth.resistance_kN(-1.0) == pytest.approx(2.63 + 13.01)


def test_track_velocity_is_table_4s_form_and_zero_before_the_load():
    f, a = synth.TRACK_F, synth.TRACK_A
    assert (f, a) == (9.55, 0.44)
    t = np.array([0.0, 0.25 / f, 0.5 / f, 0.75 / f, 1.0 / f])
    # -1 - sin(2 pi f t - pi/2) = -1 + cos(2 pi f t): 0, -1, -2, -1, 0 times A
    np.testing.assert_allclose(synth.track_velocity(t), a * np.array([0.0, -1.0, -2.0, -1.0, 0.0]), atol=1e-12)
    assert synth.track_velocity(-0.25 / f) == 0.0  # the formula would give -A there
    assert synth.T_END == pytest.approx(3 / f)


def test_load_is_four_axle_pulses_on_the_dead_load():
    assert synth.LOAD_PULSES_S == (0.2, 0.35, 0.65, 0.8)
    t = np.array([0.0, 0.2, 0.215, 0.5, 0.8, 1.0])
    expected = 5.0 + 80.0 * sum(np.exp(-((t - ti) / 0.03) ** 2) for ti in (0.2, 0.35, 0.65, 0.8))
    np.testing.assert_allclose(synth.load_kN(t), expected, rtol=1e-12)
    assert synth.load_kN(0.2) == pytest.approx(85.0, rel=1e-6)  # the neighbours are 5 widths away
    assert synth.load_kN(0.5) == pytest.approx(5.0 + 2 * 80 * np.exp(-25))


# --------------------------------------------------------------------------
# Effects, as written out
# --------------------------------------------------------------------------
X = np.array([0.5, 1.0, 1.5, 2.0, 2.5])
S = np.array([-2.0, -1.0, 0.5, 1.0, 4.0])


@pytest.mark.parametrize("effect, p, expected", [
    ("offset", {"c": 0.7}, S + 0.7),
    ("scale", {"k": 0.1}, 1.1 * S),
    ("drift", {"a": 3.0}, S + 3.0 * X),
    ("damping", {"zeta": 0.4}, S * np.exp(-0.4 * (X - 0.5))),
    ("harmonic", {"amplitude": 2.0, "frequency": 0.3, "phase": 1.0}, S + 2.0 * np.sin(2 * np.pi * 0.3 * X + 1.0)),
    # clipped at 0.85 max |s| = 3.4 on both sides
    ("saturation", {}, np.array([-2.0, -1.0, 0.5, 1.0, 3.4])),
    # the default q = 0.3: s + 0.3 s^2 / max |s|
    ("quadratic", {}, S + 0.3 * S ** 2 / 4.0),
    ("quadratic", {"q": -0.5}, S - 0.5 * S ** 2 / 4.0),
])
def test_each_effect_is_its_law(effect, p, expected):
    np.testing.assert_allclose(synth.inject(effect, S, X, p, 0.5), expected, rtol=1e-12)
    # the curve may be given as a callable as well
    np.testing.assert_allclose(synth.inject(effect, lambda x: np.interp(x, X, S), X, p, 0.5), expected, rtol=1e-12)


def test_saturation_clips_the_negative_side_too():
    s = np.array([-4.0, -1.0, 2.0])
    np.testing.assert_allclose(synth.inject("saturation", s, np.arange(3.0), {}, 0.0), [-3.4, -1.0, 2.0])


def test_the_step_is_6_percent_of_the_size_from_55_percent_of_the_range_on():
    x = np.array([1.0, 1.5, 2.09, 2.1, 2.5, 3.0])  # x0 + 0.55 (x_end - x0) = 2.1, a grid point
    s = np.array([1.0, -5.0, 2.0, 2.0, 2.0, 2.0])
    got = synth.inject("step", s, x, {}, 1.0)
    np.testing.assert_allclose(got - s, [0, 0, 0, 0.3, 0.3, 0.3], atol=1e-12)  # 0.06 x 5, on at the point itself


def test_a_delay_shifts_the_curve_and_needs_it_callable():
    f = synth.resistance_kN
    x = np.linspace(1.0, 5.0, 9)
    np.testing.assert_allclose(synth.inject("delay", f, x, {"tau": 0.4}, 1.0), f(x - 0.4))
    with pytest.raises(ValueError, match="^delay needs the curve as a callable$"):
        synth.inject("delay", f(x), x, {"tau": 0.4}, 1.0)


def test_an_unknown_effect_is_named():
    with pytest.raises(ValueError, match="^unknown effect 'wobble'$"):
        synth.inject("wobble", S, X, {}, 0.5)


def test_a_chain_applies_its_effects_in_order_from_the_first_x():
    f = synth.resistance_kN
    x = np.linspace(2.0, 5.0, 7)
    params = {"scale": {"k": 0.2}, "offset": {"c": 1.0}, "damping": {"zeta": 0.3}, "delay": {"tau": 0.5}}
    np.testing.assert_allclose(synth.apply_chain(["scale", "offset"], f, x, params), 1.2 * f(x) + 1.0)
    np.testing.assert_allclose(synth.apply_chain(["offset", "scale"], f, x, params), 1.2 * (f(x) + 1.0))
    # damping's reference is the first x of the grid (2.0), a delay acts on the curve itself
    np.testing.assert_allclose(synth.apply_chain(["delay", "damping"], f, x, params),
                               f(x - 0.5) * np.exp(-0.3 * (x - 2.0)))
    np.testing.assert_allclose(synth.apply_chain(["damping", "delay"], f, x, params),
                               f(x - 0.5) * np.exp(-0.3 * (x - 0.5 - 2.0)))
    np.testing.assert_allclose(synth.apply_chain([], f, x, params), f(x))


# --------------------------------------------------------------------------
# Grid and noise
# --------------------------------------------------------------------------
def test_the_uneven_grid_jitters_inner_points_by_up_to_30_percent():
    lo, hi, n = 1.0, 3.0, 11
    even = np.linspace(lo, hi, n)
    dx = (hi - lo) / (n - 1)
    jitter = np.array([synth.uneven_grid(lo, hi, n, np.random.default_rng(seed)) - even for seed in range(200)])
    assert np.all(jitter[:, [0, -1]] == 0.0)  # the ends are kept
    inner = jitter[:, 1:-1] / dx
    assert np.max(np.abs(inner)) <= 0.3
    assert inner.max() > 0.29 and inner.min() < -0.29  # both ways, to the bound
    assert abs(inner.mean()) < 0.02
    assert np.all(np.diff(synth.uneven_grid(lo, hi, n, np.random.default_rng(0))) > 0.3 * dx)  # still sorted


def test_white_noise_has_the_standard_deviation_asked():
    e = synth.noise("white", np.ones(20000), 0.5, np.random.default_rng(1))
    assert len(e) == 20000
    assert np.std(e) == pytest.approx(0.5, rel=0.03) and abs(np.mean(e)) < 0.02
    assert abs(np.corrcoef(e[1:], e[:-1])[0, 1]) < 0.03


@pytest.mark.parametrize("phi", [0.3, 0.8])
def test_ar1_noise_is_stationary_with_its_lag1_correlation(phi):
    e = synth.noise("ar1", np.ones(20000), 0.5, np.random.default_rng(2), phi=phi)
    assert np.std(e) == pytest.approx(0.5, rel=0.06) and abs(np.mean(e)) < 0.05
    assert np.corrcoef(e[1:], e[:-1])[0, 1] == pytest.approx(phi, abs=0.03)
    # the first point is drawn at the stationary variance already
    firsts = np.array([synth.noise("ar1", np.ones(2), 0.5, np.random.default_rng(s), phi=phi)[0]
                       for s in range(3000)])
    assert np.std(firsts) == pytest.approx(0.5, rel=0.06) and abs(np.mean(firsts)) < 0.05


def test_ar1_noise_defaults_to_a_correlation_of_0_8():
    e = synth.noise("ar1", np.ones(20000), 1.0, np.random.default_rng(3))
    assert np.corrcoef(e[1:], e[:-1])[0, 1] == pytest.approx(0.8, abs=0.03)


def test_heteroscedastic_noise_grows_with_the_curve_at_the_same_rms():
    # blocks at |s| = 0 and 2 (and -2: the size counts, not the sign): SD 0.4 and 1.6 times, RMS scaled to sigma
    block = 20000
    s = np.concatenate([np.zeros(block), 2 * np.ones(block), -2 * np.ones(block)])
    e = synth.noise("hetero", s, 2.0, np.random.default_rng(4))
    rms = np.sqrt((0.4 ** 2 + 2 * 1.6 ** 2) / 3)
    for part, factor in ((e[:block], 0.4), (e[block:2 * block], 1.6), (e[2 * block:], 1.6)):
        assert np.std(part) == pytest.approx(2.0 * factor / rms, rel=0.03)
    assert np.sqrt(np.mean(e ** 2)) == pytest.approx(2.0, rel=0.03)


def test_outlier_noise_is_white_noise_with_a_few_points_displaced_far():
    sizes, signs, places = [], [], []
    mixed_signs = mixed_sizes = False
    for seed in range(120):
        white = synth.noise("white", np.ones(50), 0.1, np.random.default_rng(seed))
        e = synth.noise("outliers", np.ones(50), 0.1, np.random.default_rng(seed))
        moved = np.flatnonzero(e != white)
        assert len(moved) == synth.N_OUTLIERS
        jump = (e - white)[moved] / 0.1
        sizes += list(np.abs(jump))
        signs += list(np.sign(jump))
        places += list(moved)
        mixed_signs |= len(set(np.sign(jump))) > 1  # each point its own sign and size
        mixed_sizes |= len(set(np.round(np.abs(jump), 6))) > 1
    assert min(sizes) >= 15 and max(sizes) <= 30 and min(sizes) < 16 and max(sizes) > 29
    assert set(signs) == {-1.0, 1.0} and mixed_signs and mixed_sizes
    assert min(places) == 2 and max(places) == 50 - 3  # anywhere but the two points at each end


def test_an_unknown_noise_kind_is_named():
    with pytest.raises(ValueError, match="^unknown noise kind 'pink'$"):
        synth.noise("pink", np.ones(5), 1.0, np.random.default_rng(0))


# --------------------------------------------------------------------------
# Records
# --------------------------------------------------------------------------
@pytest.mark.parametrize("shape", synth.SHAPES)
def test_a_noiseless_record_is_the_shape_on_its_grids(shape):
    f, (mlo, mhi, mn), (slo, shi, sn) = synth.SHAPES[shape]
    rec = synth.record(shape, (), sigma=0.0, seed=5)
    np.testing.assert_array_equal(rec["x_simulated"], np.linspace(slo, shi, sn))
    np.testing.assert_allclose(rec["y_simulated"], f(rec["x_simulated"]))
    np.testing.assert_array_equal(rec["x_measured"], synth.uneven_grid(mlo, mhi, mn, np.random.default_rng(5)))
    np.testing.assert_allclose(rec["y_measured"], f(rec["x_measured"]))
    assert rec["sigma"] == 0.0


@pytest.mark.parametrize("shape", synth.SHAPES)
def test_the_default_noise_is_1_percent_of_the_curves_size(shape):
    f, _, (slo, shi, sn) = synth.SHAPES[shape]
    rec = synth.record(shape, (), seed=6)
    size = np.max(np.abs(f(np.linspace(slo, shi, sn))))
    assert rec["sigma"] == pytest.approx(0.01 * size, rel=1e-12)
    e = rec["y_measured"] - f(rec["x_measured"])
    assert np.std(e) == pytest.approx(rec["sigma"], rel=0.2)


def test_a_record_carries_its_effects_with_the_shapes_or_the_given_sizes():
    f = synth.resistance_kN
    rec = synth.record("resistance", ("offset", "drift"), sigma=0.0, seed=1)
    x = rec["x_measured"]
    np.testing.assert_allclose(rec["y_measured"], f(x) + 1.5 + 0.6 * x)  # EFFECTS["resistance"]
    rec = synth.record("resistance", ("offset",), params={"offset": {"c": -2.0}}, sigma=0.0, seed=1)
    np.testing.assert_allclose(rec["y_measured"], f(x) - 2.0)
    # the effects outside the catalogue need no parameters
    for effect in ("saturation", "step", "quadratic"):
        rec = synth.record("resistance", (effect,), sigma=0.0, seed=1)
        np.testing.assert_allclose(rec["y_measured"], synth.inject(effect, f(x), x, {}, x[0]))


def test_a_record_is_fixed_by_its_seed_and_its_noise_by_its_kind():
    a, b = synth.record("track", (), seed=3), synth.record("track", (), seed=3)
    np.testing.assert_array_equal(a["y_measured"], b["y_measured"])
    assert not np.array_equal(a["y_measured"], synth.record("track", (), seed=4)["y_measured"])
    # AR(1) noise at the lag-1 correlation asked, white noise at none
    f = synth.load_kN

    def lag1(rec):
        e = rec["y_measured"] - f(rec["x_measured"])
        return np.corrcoef(e[1:], e[:-1])[0, 1]

    assert lag1(synth.record("load", (), noise_kind="ar1", phi=0.9, seed=2)) > 0.75
    assert lag1(synth.record("load", (), noise_kind="ar1", phi=0.2, seed=2)) < 0.4
    assert abs(lag1(synth.record("load", (), noise_kind="white", seed=2))) < 0.2
    rec = synth.record("load", (), noise_kind="outliers", seed=2)
    white = synth.record("load", (), noise_kind="white", seed=2)
    assert np.sum(rec["y_measured"] != white["y_measured"]) == synth.N_OUTLIERS


def test_heteroscedastic_record_noise_follows_the_clean_shape():
    # the load is 5 kN between pulses and ~85 kN at them: the noise there is 1.6 / 0.4 times louder... about
    rec = synth.record("load", (), noise_kind="hetero", sigma=1.0, seed=8)
    f = synth.load_kN
    x, e = rec["x_measured"], rec["y_measured"] - f(rec["x_measured"])
    quiet = f(x) < 6.0
    loud = f(x) > 60.0
    assert np.std(e[loud]) > 2.5 * np.std(e[quiet])


# --------------------------------------------------------------------------
# Signature overlap
# --------------------------------------------------------------------------
def _cosine(a, b):
    return abs(np.dot(a, b)) / (np.linalg.norm(a) * np.linalg.norm(b))


def test_the_overlap_of_offset_and_drift_is_the_cosine_of_one_and_x():
    # m = s + c + a x: the signatures are 1 and x on the shape's even measured grid
    for shape in synth.SHAPES:
        x = np.linspace(*synth.SHAPES[shape][1])
        assert synth.signature_overlap(shape, "offset", "drift") == pytest.approx(_cosine(np.ones_like(x), x),
                                                                                  rel=1e-5)


def test_the_overlap_of_scale_and_offset_is_the_cosine_of_s_and_one():
    # m = (1 + k) s + c: the signatures are s and 1
    f, mgrid, _ = synth.SHAPES["load"]
    s = f(np.linspace(*mgrid))
    assert synth.signature_overlap("load", "scale", "offset") == pytest.approx(_cosine(s, np.ones_like(s)), rel=1e-5)


def test_the_overlap_of_drift_and_a_harmonic_spans_the_harmonics_three_columns():
    # m = s + a x + A sin(2 pi f x + p): the largest canonical correlation of x with sin, A 2 pi x cos, A cos
    shape = "specimen"
    x = np.linspace(*synth.SHAPES[shape][1])
    for params in (None, {"harmonic": {"amplitude": 0.2, "frequency": 9.0, "phase": 0.5}}):
        h = dict(synth.EFFECTS[shape]["harmonic"], **(params or {}).get("harmonic", {}))
        w = 2 * np.pi * h["frequency"] * x + h["phase"]
        cols = np.column_stack([np.sin(w), h["amplitude"] * 2 * np.pi * x * np.cos(w), h["amplitude"] * np.cos(w)])
        q, _ = np.linalg.qr(cols)
        expected = np.linalg.norm(q.T @ (x / np.linalg.norm(x)))
        assert synth.signature_overlap(shape, "drift", "harmonic", params=params) == pytest.approx(expected, rel=1e-4)


def test_the_resistances_drift_and_damping_cannot_be_told_apart():
    # Q rises almost linearly, so -zeta (x - x0) Q is nearly a drift: above IDENTIFIABLE_OVERLAP
    assert synth.signature_overlap("resistance", "drift", "damping") > synth.IDENTIFIABLE_OVERLAP
    assert synth.signature_overlap("track", "drift", "damping") < synth.IDENTIFIABLE_OVERLAP


def test_a_records_defaults_are_seed_0_and_a_correlation_of_0_8():
    default = synth.record("track", (), noise_kind="ar1")
    given = synth.record("track", (), noise_kind="ar1", seed=0, phi=0.8)
    np.testing.assert_array_equal(default["x_measured"], given["x_measured"])
    np.testing.assert_array_equal(default["y_measured"], given["y_measured"])
