"""The report's numbers (analysis/report/derived.py, tree.py, measures.py, status.py), each checked against a value
computed here from its inputs or from a closed form: the paper's fits (Eq. 1's maximum, Table 1's peak strain,
Table 4's curves), our measures read from small results trees written by the tests, and the status rule at its
edges. No yade, no figure.
"""
import json
import math

import numpy as np
import pandas as pd
import pytest

from analysis import layout
from analysis.paper import FLAT_TOLERANCE, LAYERS, PAPER, SPEEDS_KMH, THICKNESSES_CM, TRENDS
from analysis.paper import eq1_fit
from analysis.paper import value as paper_value
from analysis.report import derived, measures, status, tree as tree_mod
from analysis.report.derived import MISSING, NOT_APPLICABLE, NOT_RECORDED
from analysis.report.tree import Measure, ResultsTree


def eq1_by_hand(y, q0, b, z, c, n):
    """Eq. 1 written out: Q = Q0 - B y^Z + C y^(1/N)."""
    y = np.asarray(y, float)
    return q0 - b * y ** z + c * y ** (1.0 / n)


def eq1_peak_by_hand(q0, b, c):
    """The maximum of Q0 - B y + C y^(3/4) (Z = 1, N = 4/3): dQ/dy = -B + 3C/4 y^(-1/4) = 0."""
    y = (0.75 * c / b) ** 4
    return y, q0 - b * y + c * y ** 0.75


def growth_peak_strain_by_hand(which):
    """The smallest positive root of A e + B e^2 + C e^3 = peak (Table 1, kPa read, so /1000 to MPa)."""
    a, b, c = (paper_value(f"specimen.pre_{k}_{which}") / 1000.0 for k in "ABC")
    peak = paper_value("specimen.peak_lab" if which == "lab" else "specimen.peak_sim")
    roots = np.roots([c, b, a, -peak])
    real = sorted(r.real for r in roots if abs(r.imag) < 1e-12 and r.real > 0)
    return real[0]


def write_json(root, rel, data):
    path = root / rel
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data))
    return path


def write_csv(root, rel, frame):
    path = root / rel
    path.parent.mkdir(parents=True, exist_ok=True)
    frame.to_csv(path, index=False)
    return path


# =============================================================================
# derived.py: markers, formatting, differences, trends
# =============================================================================
def test_finite_takes_real_numbers_only():
    assert derived.finite(3) == 3.0 and isinstance(derived.finite(3), float)
    assert derived.finite("2.5") == 2.5
    assert derived.finite(-0.0) == 0.0
    for bad in (None, True, False, float("nan"), float("inf"), -float("inf"), "abc", [1.0], {"a": 1}):
        assert derived.finite(bad) is None, bad


def test_markers_are_the_words_the_report_prints():
    assert (MISSING, NOT_RECORDED, NOT_APPLICABLE) == ("missing", "not recorded", "n/a")


@pytest.mark.parametrize("x, digits, text", [
    (None, 4, "missing"),
    (0.0, 4, "0"),
    (1e6, 4, "1.000e+06"),           # the upper edge of plain notation, itself in exponent form
    (999999.0, 4, "999999"),         # just under it: a whole number
    (-1e6, 4, "-1.000e+06"),
    (1e-3, 4, "0.001"),              # the lower edge, itself plain
    (0.000999, 4, "9.990e-04"),      # just under it
    (-0.000999, 3, "-9.99e-04"),
    (10000.0, 4, "10000"),           # 10**digits: no exponent, whole number
    (9999.0, 4, "9999"),
    (12345.6, 3, "12346"),           # >= 10**3: rounded to a whole number
    (999.4, 3, "999"),
    (5.3712, 3, "5.37"),
    (5.3712, 4, "5.371"),
    (0.06091, 4, "0.06091"),
])
def test_fmt_chooses_plain_whole_or_exponent_notation(x, digits, text):
    assert derived.fmt(x, digits) == text


def test_fmt_default_is_four_significant_digits():
    assert derived.fmt(math.pi) == "3.142"
    assert derived.fmt(0.0012346) == "0.001235"


def test_difference_is_ours_minus_paper_and_percent_of_the_papers_magnitude():
    assert derived.difference(None, 5.0) == (None, None)
    assert derived.difference(5.0, None) == (None, None)
    d, pct = derived.difference(6.0, 4.0)
    assert d == 2.0 and pct == 50.0
    d, pct = derived.difference(-3.0, -4.0)       # a negative paper value: % of its magnitude
    assert d == 1.0 and pct == 25.0
    assert derived.difference(2.0, 0.0) == (2.0, None)
    assert derived.difference(0.0, 4.0) == (-4.0, -100.0)


def test_trend_directions_are_strict():
    th = derived.trend_holds
    assert th([[3, 2, 1]], "decreasing") is True
    assert th([[3, 3, 1]], "decreasing") is False      # equal neighbours do not fall
    assert th([[1, 2, 3]], "increasing") is True
    assert th([[1, 2, 2]], "increasing") is False
    assert th([[1, 2, 3]], "decreasing") is False
    assert th([[3, 2, 1]], "increasing") is False
    # every sequence must follow it, the first failing one decides
    assert th([[3, 2, 1], [5, 4, 3]], "decreasing") is True
    assert th([[1, 2, 3], [3, 2, 1]], "decreasing") is False
    assert th([[3, 2, 1], [1, 2, 3]], "decreasing") is False


def test_trend_missing_or_empty_is_none():
    assert derived.trend_holds([], "decreasing") is None
    assert derived.trend_holds([[1.0, None, 3.0]], "increasing") is None
    assert derived.trend_holds([[3, 2, 1], [None, 1]], "decreasing") is None


def test_flat_trend_at_its_tolerance_edge():
    # spread (max - min) against tolerance x mean |value|: mean 4, spread 2 -> exactly 0.5
    assert derived.trend_holds([[3.0, 5.0]], "flat", flat_tolerance=0.5) is True
    assert derived.trend_holds([[3.0, 5.0]], "flat", flat_tolerance=0.4999) is False
    # the default is the paper module's FLAT_TOLERANCE, on both sides of it
    inside = [1.0 - 0.499 * FLAT_TOLERANCE, 1.0 + 0.499 * FLAT_TOLERANCE]
    outside = [1.0 - 0.501 * FLAT_TOLERANCE, 1.0 + 0.501 * FLAT_TOLERANCE]
    assert derived.trend_holds([inside], "flat") is True
    assert derived.trend_holds([outside], "flat") is False
    # the mean of magnitudes: a sequence around zero is not flat by a zero mean
    assert derived.trend_holds([[-1.0, 1.0]], "flat", flat_tolerance=2.0) is True   # spread 2 <= 2 x mean|v| 1
    assert derived.trend_holds([[0.0, 0.0]], "flat") is False                         # no magnitude at all


def test_unknown_trend_direction_is_named():
    with pytest.raises(ValueError, match="unknown trend direction 'sideways'"):
        derived.trend_holds([[1.0, 2.0]], "sideways")


# =============================================================================
# derived.py: the paper's fits
# =============================================================================
def test_eq1_is_the_papers_formula():
    y = np.array([0.0, 0.5, 2.0, 6.0])
    coefficients = (1.0, 2.0, 1.5, 3.0, 2.0)
    assert derived.eq1(y, coefficients) == pytest.approx(eq1_by_hand(y, *coefficients))
    assert derived.eq1([1.0], eq1_fit("meas"))[0] == pytest.approx(8.59 - 17.55 + 30.01)


@pytest.mark.parametrize("which", ["meas", "sim"])
def test_eq1_maximum_matches_the_closed_form(which):
    q0, b, z, c, n = eq1_fit(which)
    assert (z, n) == (1.0, 4.0 / 3.0)
    y_star, q_star = eq1_peak_by_hand(q0, b, c)
    y, q = derived.eq1_maximum(eq1_fit(which))
    assert y == pytest.approx(y_star, abs=1e-6)
    assert q == pytest.approx(q_star, abs=1e-9)


def test_eq1_maximum_at_the_ends_of_the_search():
    # falling from y = 0 (no C term): the maximum is at the first point searched
    y, q = derived.eq1_maximum((5.0, 2.0, 1.0, 0.0, 1.0))
    assert y == pytest.approx(1e-6, abs=1e-5) and q == pytest.approx(5.0, abs=1e-4)
    # still rising at the end of the search range: the maximum is its end
    y, q = derived.eq1_maximum((0.0, 0.0, 1.0, 1.0, 1.0), y_hi_mm=3.0)
    assert y == pytest.approx(3.0, abs=1e-5) and q == pytest.approx(3.0, abs=1e-5)
    # a peak beyond a short range is not found
    q0, b, _, c, _ = eq1_fit("meas")
    y_star, _ = eq1_peak_by_hand(q0, b, c)
    y, _ = derived.eq1_maximum(eq1_fit("meas"), y_hi_mm=0.5 * y_star)
    assert y == pytest.approx(0.5 * y_star, abs=1e-5)


def test_pearson_correlation_and_its_refusals():
    a = np.array([1.0, 2.0, 3.0, 4.0])
    b = np.array([2.0, 4.1, 5.9, 8.2])
    am, bm = a - a.mean(), b - b.mean()
    assert derived.pearson(a, b) == pytest.approx(np.sum(am * bm) / np.sqrt(np.sum(am ** 2) * np.sum(bm ** 2)))
    assert derived.pearson(a, -b) == pytest.approx(-derived.pearson(a, b))
    assert derived.pearson([1.0, 2.0, 3.0], [3.0, 2.0, 1.0]) == pytest.approx(-1.0)   # three points suffice
    assert derived.pearson([1.0, 2.0], [1.0, 2.0]) is None                              # two do not
    assert derived.pearson([1.0, 1.0, 1.0], [1.0, 2.0, 3.0]) is None
    assert derived.pearson([1.0, 2.0, 3.0], [5.0, 5.0, 5.0]) is None


def fits_by_hand(y_max, step):
    y = np.arange(0, int(round(y_max / step)) + 1) * step
    qm, qs = eq1_by_hand(y, *eq1_fit("meas")), eq1_by_hand(y, *eq1_fit("sim"))
    return y, qm, qs


@pytest.mark.parametrize("y_max, step", [(4.0, 0.1), (6.0, 0.1), (3.0, 0.25)])
def test_fits_agreement_recomputed_from_the_two_fits(y_max, step):
    y, qm, qs = fits_by_hand(y_max, step)
    got = derived.fits_agreement(y_max, step)
    assert got["n"] == len(y) == int(round(y_max / step)) + 1
    assert got["pearson_r"] == pytest.approx(np.corrcoef(qm, qs)[0, 1], rel=1e-12)
    assert got["r2"] == pytest.approx(1 - np.sum((qm - qs) ** 2) / np.sum((qm - qm.mean()) ** 2), rel=1e-12)
    assert got["rmse_kN"] == pytest.approx(np.sqrt(np.mean((qm - qs) ** 2)), rel=1e-12)
    assert got["max_abs_difference_kN"] == pytest.approx(np.max(np.abs(qm - qs)), rel=1e-12)
    assert got["max_abs_difference_kN"] >= abs(8.59 - 2.63) - 1e-12   # at y = 0 already


def r_of_end(y_max, step=0.1, squared=False):
    _, qm, qs = fits_by_hand(y_max, step)
    r = np.corrcoef(qm, qs)[0, 1]
    return r * r if squared else r


@pytest.mark.parametrize("squared", [False, True])
def test_y_max_for_correlation_interpolates_the_first_crossing(squared):
    target = 0.925
    got = derived.y_max_for_correlation(target, squared=squared)
    ends = [round(1.0 + 0.1 * i, 10) for i in range(51)]
    values = [r_of_end(e, squared=squared) for e in ends]
    i = next(i for i in range(1, len(ends)) if values[i - 1] >= target > values[i])
    a, b = values[i - 1], values[i]
    expected = ends[i - 1] + (a - target) / (a - b) * 0.1
    assert got == pytest.approx(expected, abs=1e-9)
    assert ends[i - 1] <= got < ends[i]


def test_y_max_for_correlation_on_another_grid_and_without_a_crossing():
    ends = [1.0 + 0.5 * i for i in range(7)]    # 1.0 .. 4.0
    values = [r_of_end(e, step=0.5) for e in ends]
    target = 0.5 * (values[3] + values[4])      # halfway between the 2.5 and 3.0 mm ends
    got = derived.y_max_for_correlation(target, lo_mm=1.0, hi_mm=4.0, step_mm=0.5)
    assert got == pytest.approx(2.75, abs=1e-9)
    # a target above every r, or below every r on the range: no crossing
    assert derived.y_max_for_correlation(1.5) is None
    assert derived.y_max_for_correlation(min(values) - 0.01, lo_mm=1.0, hi_mm=4.0, step_mm=0.5) is None
    # the crossing lies before lo_mm: not found from there
    assert derived.y_max_for_correlation(0.925, lo_mm=5.0) is None


def test_attenuation_percent():
    assert derived.attenuation_percent(0.89, 0.65) == pytest.approx(100 * (0.89 - 0.65) / 0.89)
    assert derived.attenuation_percent(2.0, 2.0) == 0.0
    assert derived.attenuation_percent(None, 1.0) is None
    assert derived.attenuation_percent(1.0, None) is None
    assert derived.attenuation_percent(0.0, 1.0) is None


def test_table4_drift_is_the_velocity_mean_over_a_period():
    # v = -A(1 - cos 2 pi f t): its integral over one period 1/f is -A/f (m), in cm x 100
    a, f = 0.3, 7.5
    t = np.linspace(0.0, 1.0 / f, 200001)
    v = -a * (1 - np.cos(2 * np.pi * f * t))
    integral = float(np.sum((v[1:] + v[:-1]) / 2 * np.diff(t)))
    assert derived.table4_drift_per_cycle_cm(a, f) == pytest.approx(-100 * integral, rel=1e-8)


@pytest.mark.parametrize("layer", LAYERS)
def test_table4_curve_is_the_papers_fit(layer):
    a, f = paper_value(f"table4.A_{layer}"), paper_value(f"table4.f_{layer}")
    t = np.array([0.0, 0.25 / f, 0.5 / f, 1.0 / f, 0.013])
    assert derived.table4_curve(layer, t) == pytest.approx(a * (-1 - np.sin(2 * np.pi * f * t - np.pi / 2)), abs=1e-12)
    assert derived.table4_curve(layer, [0.5 / f])[0] == pytest.approx(-2 * a)


@pytest.mark.parametrize("which", ["lab", "sim"])
def test_growth_peak_strain_is_the_first_root_of_table1(which):
    assert derived.paper_specimen_growth_peak_strain(which) == pytest.approx(growth_peak_strain_by_hand(which),
                                                                            rel=1e-9)


@pytest.mark.parametrize("which, n_pre, n_post, end", [("lab", 60, 40, 0.5), ("sim", 7, 5, 0.8)])
def test_paper_specimen_curve_runs_to_the_peak_then_down_to_the_end_fraction(which, n_pre, n_post, end):
    eps, sigma = derived.paper_specimen_curve(which, n_pre=n_pre, n_post=n_post, end_fraction=end)
    eps_p = growth_peak_strain_by_hand(which)
    peak = paper_value("specimen.peak_lab" if which == "lab" else "specimen.peak_sim")
    m = paper_value(f"specimen.post_m_{which}")
    a, b, c = (paper_value(f"specimen.pre_{k}_{which}") / 1000.0 for k in "ABC")
    assert len(eps) == len(sigma) == n_pre + n_post
    assert eps[0] == 0.0 and sigma[0] == 0.0
    assert eps[n_pre - 1] == pytest.approx(eps_p, rel=1e-9) and sigma[n_pre - 1] == pytest.approx(peak, rel=1e-9)
    assert np.all(np.diff(eps) > 0), "no repeated peak point"
    assert sigma[:n_pre] == pytest.approx(a * eps[:n_pre] + b * eps[:n_pre] ** 2 + c * eps[:n_pre] ** 3)
    assert sigma[n_pre:] == pytest.approx(peak * (eps[n_pre:] / eps_p) ** (-m))
    assert sigma[-1] == pytest.approx(end * peak, rel=1e-9)
    assert np.diff(eps[n_pre:]) == pytest.approx(np.full(n_post - 1, (eps[-1] - eps_p) / n_post))


def test_derived_values_follow_from_the_papers_fits():
    d = derived.derived_values()
    eps_lab = growth_peak_strain_by_hand("lab")
    a, b, c = (paper_value(f"specimen.pre_{k}_lab") / 1000.0 for k in "ABC")
    half = 0.5 * paper_value("specimen.peak_lab")
    roots = np.roots([c, b, a, -half])
    eps_half = min(r.real for r in roots if abs(r.imag) < 1e-12 and r.real > 0)
    y_meas, q_meas = eq1_peak_by_hand(8.59, 17.55, 30.01)
    y_sim, q_sim = eq1_peak_by_hand(2.63, 13.01, 27.26)
    q2 = eq1_by_hand(2.0, *eq1_fit("meas"))
    expected = {
        "derived.lab_strain_at_peak": (eps_lab, "-", f"{eps_lab:.4f}"),
        "derived.lab_secant_modulus": (half / eps_half, "MPa", f"{half / eps_half:.1f}"),
        "derived.meas_fit_peak": (q_meas, "kN", f"{q_meas:.2f}"),
        "derived.meas_fit_peak_y": (y_meas, "mm", f"{y_meas:.3f}"),
        "derived.meas_fit_q2mm": (q2, "kN", f"{q2:.2f}"),
        "derived.sim_fit_peak": (q_sim, "kN", f"{q_sim:.2f}"),
    }
    for layer in LAYERS:
        two_a = 2 * paper_value(f"table4.A_{layer}")
        expected[f"derived.fitted_peak_{layer}"] = (two_a, "m/s", f"{two_a:.2f}")
    att = 100 * (1 - 0.65 / 0.89)
    expected["derived.atten_printed_asphalt_subgrade"] = (att, "%", f"{att:.1f}")
    drift = 100 * 0.49 / 9.95
    expected["derived.sleeper_drift_per_cycle"] = (drift, "cm", f"{drift:.2f}")
    assert set(d) == set(expected)
    for key, (value, unit, printed) in expected.items():
        assert d[key]["value"] == pytest.approx(value, rel=1e-6), key
        assert d[key]["unit"] == unit, key
        assert d[key]["printed"] == printed, key
        assert d[key]["group"] == "derived", key
    assert d["derived.sim_fit_peak"]["note"] == f"at y = {y_sim:.2f} mm"
    assert d["derived.atten_printed_asphalt_subgrade"]["note"] == "paper prints 26.6 %"
    assert "never changes sign" in d["derived.sleeper_drift_per_cycle"]["note"]


def test_derived_rows_name_where_they_come_from():
    d = derived.derived_values()
    sources = {
        "derived.lab_strain_at_peak": "Table 1", "derived.lab_secant_modulus": "Table 1",
        "derived.meas_fit_peak": "§2.2 measured fit", "derived.meas_fit_peak_y": "§2.2 measured fit",
        "derived.meas_fit_q2mm": "§2.2 measured fit", "derived.sim_fit_peak": "§2.2 simulated fit",
        "derived.atten_printed_asphalt_subgrade": "§3.1 peaks", "derived.sleeper_drift_per_cycle": "Table 4",
        **{f"derived.fitted_peak_{layer}": "Table 4" for layer in LAYERS},
    }
    for key, source in sources.items():
        assert source in d[key]["source"], key
    quantities = {
        "derived.lab_strain_at_peak": "strain at the laboratory peak",
        "derived.lab_secant_modulus": "secant modulus at half the peak",
        "derived.meas_fit_peak": "maximum of the in-situ Eq. 1 fit",
        "derived.meas_fit_peak_y": "displacement at the maximum of the in-situ fit",
        "derived.meas_fit_q2mm": "y = 2 mm",
        "derived.sim_fit_peak": "maximum of the paper's simulated Eq. 1 fit",
        "derived.atten_printed_asphalt_subgrade": "attenuation asphalt → subgrade",
        "derived.sleeper_drift_per_cycle": "net displacement per cycle",
        **{f"derived.fitted_peak_{layer}": f"(2A), {layer}" for layer in LAYERS},
    }
    for key, words in quantities.items():
        assert words in d[key]["quantity"], key


# =============================================================================
# tree.py: Measure, reading the results tree, provenance, the loop records
# =============================================================================
def test_a_measure_is_missing_until_given_a_value():
    m = Measure()
    assert (m.value, m.sd, m.n, m.experiment, m.runs, m.note, m.status) == (None, None, None, "", (), "", MISSING)


def test_measure_scales_value_and_spread_and_keeps_what_it_is_given():
    m = tree_mod._measure(2.5, "thickness", ["t8cm", "t16cm"], sd=-0.5, n=3, note="why", scale=-10.0)
    assert m.value == -25.0 and m.sd == 5.0, "the spread is a magnitude, whatever the signs"
    assert (m.n, m.experiment, m.runs, m.note, m.status) == (3, "thickness", ("t8cm", "t16cm"), "why", "ok")
    m = tree_mod._measure("1.5", scale=2.0)
    assert m.value == 3.0 and m.sd is None and m.n is None and m.runs == ()
    assert tree_mod._measure(1.0, n=2.0).n is None, "a count is an int"
    for bad in (None, float("nan"), "x", True):
        m = tree_mod._measure(bad, "speed", ["v80kmh"], sd=1.0, n=2)
        assert m.value is None and m.status == MISSING, bad
    assert tree_mod._measure(None, status=NOT_RECORDED).status == NOT_RECORDED
    assert tree_mod._measure(1.0, sd=float("nan")).sd is None


def test_dig_walks_nested_dicts_only():
    data = {"a": {"b": {"c": 7}}, "x": [1, 2]}
    assert tree_mod._dig(data, "a", "b", "c") == 7
    assert tree_mod._dig(data, "a", "b") == {"c": 7}
    assert tree_mod._dig(data) is data
    assert tree_mod._dig(data, "a", "z") is None
    assert tree_mod._dig(data, "x", 0) is None, "a list is not walked into"
    assert tree_mod._dig(None, "a") is None


def test_keyed_matches_number_keys_by_value():
    by = {"8.0": "eight", "16": "sixteen", "label": "text"}
    assert tree_mod._keyed(by, "16") == "sixteen"
    assert tree_mod._keyed(by, "8") == "eight"
    assert tree_mod._keyed(by, 8) == "eight"
    assert tree_mod._keyed(by, "24") is None
    assert tree_mod._keyed(by, "label") == "text"
    assert tree_mod._keyed({"x": 1, "8": 2}, 8.0) == 2, "a key that is no number is passed over"
    assert tree_mod._keyed(["8"], "8") is None and tree_mod._keyed(None, "8") is None


def test_results_tree_reads_json_with_nan_and_caches_it(tmp_path):
    write_json(tmp_path, "specimen/summary.json", {"a": 1})
    (tmp_path / "specimen" / "nan.json").write_text('{"sd": NaN}')
    tree = ResultsTree(tmp_path)
    assert tree.root == str(tmp_path) and tree.path("specimen", "x") == str(tmp_path / "specimen" / "x")
    assert tree.exists("specimen") and not tree.exists("speed")
    assert tree.json("specimen", "summary.json") == {"a": 1}
    assert math.isnan(tree.json("specimen", "nan.json")["sd"])
    write_json(tmp_path, "specimen/summary.json", {"a": 2})
    assert tree.json("specimen", "summary.json") == {"a": 1}, "read once"
    assert tree.json("specimen", "none.json") is None and tree.json("specimen") is None
    assert tree.warnings == []


def test_an_unreadable_file_is_missing_and_warned_about_once(tmp_path):
    (tmp_path / "speed").mkdir()
    (tmp_path / "speed" / "summary.json").write_text("{not json")
    (tmp_path / "speed" / "series.csv").write_text("")
    tree = ResultsTree(tmp_path)
    assert tree.json("speed", "summary.json") is None and tree.json("speed", "summary.json") is None
    assert tree.csv("speed", "series.csv") is None and tree.csv("speed", "series.csv") is None
    assert len(tree.warnings) == 2
    assert tree.warnings[0].startswith("speed/summary.json: unreadable (") and "treated as missing" in tree.warnings[0]
    assert tree.warnings[1].startswith("speed/series.csv: unreadable (") and "treated as missing" in tree.warnings[1]


def test_results_tree_reads_csv_skipping_comment_lines(tmp_path):
    (tmp_path / "t").mkdir()
    (tmp_path / "t" / "series.csv").write_text("# made up\ntime_s,v\n0,1.5\n1,2.5\n")
    tree = ResultsTree(tmp_path)
    frame = tree.csv("t", "series.csv")
    assert list(frame.columns) == ["time_s", "v"] and frame["v"].tolist() == [1.5, 2.5]
    (tmp_path / "t" / "series.csv").write_text("time_s,v\n9,9\n")
    assert tree.csv("t", "series.csv")["v"].tolist() == [1.5, 2.5], "read once"
    assert tree.csv("t", "absent.csv") is None and tree.warnings == []


def test_run_info_reads_summary_then_params(tmp_path):
    write_json(tmp_path, "specimen/seed3/summary.json", {"resolution": "coarse", "seed": 0, "wall_time_s": "12.5"})
    write_json(tmp_path, "specimen/seed3/params.json", {"parameters": {"resolution": "fine", "seed": 9},
                                                        "provenance": {"yade_version": "2023.02a"}})
    write_json(tmp_path, "specimen/seed4/params.json", {"parameters": {"resolution": "fine", "seed": 4}})
    write_json(tmp_path, "bed/s1/bed.json", {"resolution": "default", "seed": 1, "wall_time_s": 900.0})
    tree = ResultsTree(tmp_path)
    assert tree.run_info("specimen", "seed3") == {"run": "seed3", "present": True, "resolution": "coarse", "seed": 0,
                                                  "yade_version": "2023.02a", "wall_time_s": 12.5}
    assert tree.run_info("specimen", "seed4") == {"run": "seed4", "present": True, "resolution": "fine", "seed": 4,
                                                  "yade_version": None, "wall_time_s": None}
    assert tree.run_info("bed", "s1")["wall_time_s"] == 900.0, "a bed run's summary is its bed.json"
    assert tree.run_info("bed", "s1")["seed"] == 1
    assert tree.run_info("speed", "v80kmh") == {"run": "v80kmh", "present": False, "resolution": None, "seed": None,
                                                "yade_version": None, "wall_time_s": None}


def test_run_info_of_a_run_folder_that_is_absent_from_its_experiment(tmp_path):
    write_json(tmp_path, "specimen/seed1/summary.json", {"seed": 1})
    tree = ResultsTree(tmp_path)
    assert tree.run_info("specimen", "seed1")["present"] is True
    assert tree.run_info("specimen", "seed9")["present"] is False, "the experiment's folder is not the run's"


def test_run_info_of_files_that_are_no_dicts(tmp_path):
    write_json(tmp_path, "speed/v80kmh/summary.json", [1, 2])
    write_json(tmp_path, "speed/v80kmh/params.json", "text")
    info = ResultsTree(tmp_path).run_info("speed", "v80kmh")
    assert info == {"run": "v80kmh", "present": True, "resolution": None, "seed": None, "yade_version": None,
                    "wall_time_s": None}


def provenance_tree(tmp_path, walls):
    for i, wall in enumerate(walls, start=1):
        summary = {"resolution": "default", "seed": i}
        if wall is not None:
            summary["wall_time_s"] = wall
        write_json(tmp_path, f"specimen/seed{i}/summary.json", summary)
        write_json(tmp_path, f"specimen/seed{i}/params.json", {"provenance": {"yade_version": "2023.02a"}})
    return ResultsTree(tmp_path)


def test_provenance_of_one_run(tmp_path):
    tree = provenance_tree(tmp_path, [1209.6])
    assert tree_mod.format_provenance(tree, "specimen", ["seed1"]) == \
        "specimen/seed1 · default · seed 1 · YADE 2023.02a · wall 1210 s"


def test_provenance_of_several_runs_lists_distinct_values_and_the_wall_range(tmp_path):
    tree = provenance_tree(tmp_path, [100.4, None, 250.6])
    assert tree_mod.format_provenance(tree, "specimen", ["seed1", "seed2", "seed3"]) == \
        "specimen/seed1,seed2,seed3 · default · seed 1, 2, 3 · YADE 2023.02a · wall 100-251 s/run (2 of 3 runs)"
    # one wall time among two runs is still a range of the runs that have one
    assert tree_mod.format_provenance(tree, "specimen", ["seed1", "seed2"]).endswith("wall 100-100 s/run (1 of 2 runs)")
    assert tree_mod.format_provenance(tree, "specimen", ["seed2"]).endswith("· wall missing")
    # a run folder that is absent: every item missing, never made up
    assert tree_mod.format_provenance(tree, "specimen", ["seed9"]) == \
        "specimen/seed9 · missing · seed missing · YADE missing · wall missing"


def test_provenance_without_experiment_or_runs_is_missing(tmp_path):
    tree = provenance_tree(tmp_path, [1.0])
    assert tree_mod.format_provenance(tree, "", ["seed1"]) == MISSING
    assert tree_mod.format_provenance(tree, "specimen", []) == MISSING


def test_mean_over_runs_is_the_mean_and_sample_sd_of_the_values_present():
    assert tree_mod._mean_over_runs([]) == (None, None, 0)
    assert tree_mod._mean_over_runs([None, None]) == (None, None, 0)
    assert tree_mod._mean_over_runs([None, 4.0]) == (4.0, None, 1)
    mean, sd, n = tree_mod._mean_over_runs([1.0, None, 2.0, 6.0])
    assert (mean, n) == (3.0, 3)
    assert sd == pytest.approx(math.sqrt(((1 - 3) ** 2 + (2 - 3) ** 2 + (6 - 3) ** 2) / 2))


def test_natural_key_orders_runs_by_their_numbers():
    names = ["v160kmh", "t24cm", "v80kmh", "t8cm", "v120kmh", "t16cm", "seed10", "seed2"]
    assert sorted(names, key=tree_mod.natural_key) == ["seed2", "seed10", "t8cm", "t16cm", "t24cm", "v80kmh",
                                                        "v120kmh", "v160kmh"]
    assert tree_mod.natural_key("t16cm") == ["t", 16, "cm"]


def test_runs_with_lists_the_run_folders_holding_the_file(tmp_path):
    for run in ("t24cm", "t8cm", "t16cm"):
        write_json(tmp_path, f"thickness/{run}/summary.json", {})
    (tmp_path / "thickness" / "t32cm").mkdir()
    write_json(tmp_path, "thickness/summary.json", {})
    tree = ResultsTree(tmp_path)
    assert tree_mod._runs_with(tree, "thickness", "summary.json") == ["t8cm", "t16cm", "t24cm"]
    assert tree_mod._runs_with(tree, "speed", "summary.json") == []


def test_read_loop_without_records_is_none(tmp_path):
    assert tree_mod.read_loop(ResultsTree(tmp_path)) is None
    write_json(tmp_path, "loop/summary.json", {"resistance": {}})
    assert tree_mod.read_loop(ResultsTree(tmp_path)) is None, "summary.json only repeats the records"


def test_read_loop_rows_of_a_residual_output(tmp_path):
    write_json(tmp_path, "loop/b.json", {"effect": "offset", "rmse_before": "5.0", "rmse_after": 1.25, "r2_before": -1,
                                         "r2_after": 0.5, "n_points": 60, "y_column": "resistance_kN"})
    write_json(tmp_path, "loop/a.json", {"experiment": "specimen", "effect": 0, "mechanism": {"name": "rate", "switch":
                                         "bond_viscosity"}, "rmse_before": None, "rmse_after": float("nan")})
    write_json(tmp_path, "loop/c.json", {"experiment": "speed", "mechanism": {"switch": ""}, "effect": None})
    rows = tree_mod.read_loop(ResultsTree(tmp_path))
    assert [r["file"] for r in rows] == ["a.json", "b.json", "c.json"]
    a, b, c = rows
    assert a == {"file": "a.json", "experiment": "specimen", "effect": "0", "mechanism": "rate",
                 "switch": "bond_viscosity", "rmse_before": None, "rmse_after": None, "r2_before": None,
                 "r2_after": None, "n_points": None, "y_column": ""}
    assert b == {"file": "b.json", "experiment": "not given (no --experiment)", "effect": "offset",
                 "mechanism": "not named (no --experiment)", "switch": NOT_APPLICABLE, "rmse_before": 5.0,
                 "rmse_after": 1.25, "r2_before": -1.0, "r2_after": 0.5, "n_points": 60.0, "y_column": "resistance_kN"}
    assert (c["effect"], c["mechanism"], c["switch"]) == (MISSING, MISSING, "none")


def test_read_loop_rows_of_a_closed_loop_record(tmp_path):
    write_json(tmp_path, "loop/one.json", {
        "candidates": [], "experiment": "resistance", "effect": "offset", "mechanism": "end faces",
        "switch": "shoulder", "parameters": {"shoulder": 5.8312}, "at_bound": True, "rmse_before": 19.25,
        "rmse_after": 18.4, "r2_before": -49.2, "r2_after": -44.9, "n_points": 61, "y_column": "resistance_kN"})
    write_json(tmp_path, "loop/two.json", {
        "candidates": [], "switches": ["uplift", "shoulder", "gap"], "parameters": {"uplift": 300.0, "shoulder": 2.5},
        "at_bound": True, "at_bound_switches": ["shoulder"]})
    write_json(tmp_path, "loop/zero.json", {"candidates": ["a"], "switch": None, "at_bound": True})
    write_json(tmp_path, "loop/free.json", {"candidates": [], "switch": "k", "parameters": {"k": 1.0}, "at_bound": False})
    rows = {r["file"]: r for r in tree_mod.read_loop(ResultsTree(tmp_path))}
    assert rows["one.json"] == {
        "file": "one.json", "experiment": "resistance", "effect": "offset", "mechanism": "end faces",
        "switch": "shoulder=5.831 (at its bound) (model rerun)", "rmse_before": 19.25, "rmse_after": 18.4,
        "r2_before": -49.2, "r2_after": -44.9, "n_points": 61.0, "y_column": "resistance_kN"}
    # several stages: each switch with its value, a missing value as nan, the bound only where named
    assert rows["two.json"]["switch"] == "uplift=300 + shoulder=2.5 (at its bound) + gap=nan (model rerun)"
    assert (rows["two.json"]["experiment"], rows["two.json"]["effect"], rows["two.json"]["mechanism"]) == \
        (MISSING, MISSING, MISSING)
    assert rows["zero.json"]["switch"] == "none (no candidate beat the baseline)"
    assert rows["free.json"]["switch"] == "k=1 (model rerun)"
    assert rows["two.json"]["y_column"] == "" and rows["two.json"]["rmse_before"] is None


def test_read_loop_row_of_an_unreadable_record(tmp_path):
    (tmp_path / "loop").mkdir()
    (tmp_path / "loop" / "bad.json").write_text("[1, 2]")
    (tmp_path / "loop" / "broken.json").write_text("{")
    tree = ResultsTree(tmp_path)
    rows = tree_mod.read_loop(tree)
    expected = {"experiment": MISSING, "effect": "missing (unreadable)", "mechanism": MISSING, "switch": MISSING,
                "rmse_before": None, "rmse_after": None, "r2_before": None, "r2_after": None, "n_points": None,
                "y_column": ""}
    assert rows == [{"file": "bad.json", **expected}, {"file": "broken.json", **expected}]
    assert len(tree.warnings) == 1 and tree.warnings[0].startswith("loop/broken.json: unreadable")


# =============================================================================
# measures.py: our number for every row, read from a results tree
# =============================================================================
def specimen_run(root, run, peak, fit, disks, radius, extra=None):
    write_json(root, f"specimen/{run}/summary.json", {"peak_stress_MPa": peak, "fit": fit, "n_coarse_disks": disks,
                                                      **(extra or {})})
    write_json(root, f"specimen/{run}/params.json", {"derived": {"fine_radius_m": radius}})


def test_scatter_note_names_the_bound_and_the_mean_curve():
    scatter = {"r2_pre_peak_scatter_bound": 0.8049, "r2_pre_peak_mean_curve": 0.951,
               "r2_post_peak_scatter_bound": 0.3, "r2_post_peak_mean_curve": None}
    assert measures._scatter_note(scatter, "pre_peak") == (
        "the seeds' scatter alone caps one run's expected R² at 0.80 (the seeds' mean curve: 0.95); "
        "specimen/scatter.json")
    assert measures._scatter_note(scatter, "post_peak") == (
        "the seeds' scatter alone caps one run's expected R² at 0.30; specimen/scatter.json")
    assert measures._scatter_note({"r2_pre_peak_scatter_bound": None}, "pre_peak") == ""
    assert measures._scatter_note(None, "pre_peak") == ""


def test_specimen_rows_from_the_aggregate_and_the_runs(tmp_path):
    agg = {"runs": ["seed1", "seed2"], "peak_stress_MPa": 5.2, "peak_stress_MPa_sd": 0.4, "peak_stress_MPa_n": 2,
           "r2_pre_peak": 0.91, "r2_pre_peak_sd": 0.01, "r2_pre_peak_n": 2, "r2_post_peak": 0.7,
           "strain_at_peak": 0.06, "secant_modulus_at_half_peak_MPa": 88.6, "n_fine": 1092.5}
    write_json(tmp_path, "specimen/summary.json", agg)
    write_json(tmp_path, "specimen/scatter.json", {"r2_pre_peak_scatter_bound": 0.8})
    specimen_run(tmp_path, "seed1", 5.5, {"A_MPa": 88.0, "B_MPa": 16.0, "C_MPa": -560.0, "m": 1.3}, 176, 0.00075)
    specimen_run(tmp_path, "seed2", 4.9, {"A_MPa": 90.0, "B_MPa": 12.0, "m": 1.1}, 180, 0.00085)
    write_csv(tmp_path, "specimen/seed1/series.csv", pd.DataFrame({"strain": [0.0, 0.01], "stress_MPa": [0.0, 0.9]}))
    out, extras = measures._specimen(ResultsTree(tmp_path))
    for key in ("specimen.peak_lab", "specimen.peak_sim"):
        m = out[key]
        assert (m.value, m.sd, m.n, m.experiment, m.runs, m.note) == (5.2, 0.4, 2, "specimen", ("seed1", "seed2"), "")
    assert out["specimen.r2_pre"].value == 0.91 and out["specimen.r2_pre"].n == 2
    assert out["specimen.r2_pre"].note.startswith("the seeds' scatter alone caps one run's expected R² at 0.80")
    assert out["specimen.r2_post"].value == 0.7 and out["specimen.r2_post"].note == ""
    assert out["specimen.r2_post"].sd is None and out["specimen.r2_post"].n is None
    assert out["derived.lab_strain_at_peak"].value == 0.06
    assert out["derived.lab_secant_modulus"].value == 88.6
    assert out["setup.n_fine_balls"].value == 1092.5
    # Table 1's fit coefficients: the mean of the runs' own fits, MPa read as the paper's kPa (x 1000)
    for ids, values, used in ((("pre_A_lab", "pre_A_sim"), [88.0, 90.0], ("seed1", "seed2")),
                              (("pre_B_lab", "pre_B_sim"), [16.0, 12.0], ("seed1", "seed2")),
                              (("pre_C_lab", "pre_C_sim"), [-560.0], ("seed1",)),
                              (("post_m_lab", "post_m_sim"), [1.3, 1.1], ("seed1", "seed2"))):
        scale = 1.0 if ids[0].startswith("post") else 1000.0
        for i in ids:
            m = out[f"specimen.{i}"]
            assert m.value == pytest.approx(scale * np.mean(values)), i
            assert m.n == len(values) and m.runs == used, i
            assert m.sd == (pytest.approx(scale * np.std(values, ddof=1)) if len(values) > 1 else None), i
            assert m.note == "mean of the runs' own two-stage fits"
    disks = out["setup.n_clump_elements"]
    assert (disks.value, disks.n, disks.runs) == (178.0, 2, ("seed1", "seed2"))
    assert disks.note == "disks of our in-plane stones"
    diameter = out["setup.fine_ball_diameter"]
    assert diameter.value == pytest.approx(2 * 1000 * 0.0008) and diameter.sd == pytest.approx(2000 * np.std(
        [0.00075, 0.00085], ddof=1))
    assert diameter.note == "mean diameter of the mortar spheres"
    for key in ("setup.specimen_diameter", "setup.specimen_height", "setup.test_temperature"):
        assert out[key].status == NOT_RECORDED and out[key].value is None
        assert out[key].note == "set in lib/specimen.py, not written to results"
    assert extras["specimen_runs"] == ["seed1", "seed2"]
    assert list(extras["specimen_series"]) == ["seed1", "seed2"] and extras["specimen_series"]["seed2"] is None
    assert extras["specimen_series"]["seed1"]["stress_MPa"].tolist() == [0.0, 0.9]


def test_specimen_rows_aggregated_from_the_run_folders_without_a_summary(tmp_path):
    specimen_run(tmp_path, "seed1", 5.0, {"m": 1.0}, 170, 0.0007, {"strain_at_peak": 0.05, "n_fine": 1000})
    specimen_run(tmp_path, "seed2", 6.0, {"m": 1.2}, None, None, {"strain_at_peak": 0.07})
    write_json(tmp_path, "specimen/seed3/summary.json", [1, 2])          # not a summary: left out
    write_json(tmp_path, "specimen/other/summary.json", {"peak_stress_MPa": 99.0})   # not a seed run
    out, extras = measures._specimen(ResultsTree(tmp_path))
    note = "aggregated by the report from the run folders (no specimen/summary.json)"
    peak = out["specimen.peak_sim"]
    assert (peak.value, peak.n, peak.runs, peak.note) == (5.5, 2, ("seed1", "seed2"), note)
    assert peak.sd == pytest.approx(np.std([5.0, 6.0], ddof=1))
    assert out["derived.lab_strain_at_peak"].value == pytest.approx(0.06)
    assert out["setup.n_fine_balls"].value is None, "a key not in every run is not aggregated"
    assert out["setup.n_clump_elements"].value == 170.0 and out["setup.n_clump_elements"].runs == ("seed1",)
    assert out["setup.fine_ball_diameter"].value == pytest.approx(1.4) and out["setup.fine_ball_diameter"].n == 1
    assert out["specimen.post_m_lab"].value == pytest.approx(1.1)
    assert extras["specimen_runs"] == ["seed1", "seed2"]


def test_specimen_rows_without_any_specimen_result(tmp_path):
    out, extras = measures._specimen(ResultsTree(tmp_path))
    for key in ("specimen.peak_sim", "specimen.r2_pre", "derived.lab_secant_modulus", "setup.n_fine_balls"):
        assert out[key].value is None and out[key].status == MISSING and out[key].experiment == "specimen", key
    assert out["specimen.pre_A_lab"].value is None and out["setup.n_clump_elements"].value is None
    assert extras == {"specimen_runs": [], "specimen_series": {}}


def resistance_tree(root, series_by_run, agg=None, run_summary=None, run_params=None):
    write_json(root, "resistance/summary.json", {"runs": list(series_by_run), **(agg or {})})
    for run, frame in series_by_run.items():
        if frame is not None:
            write_csv(root, f"resistance/{run}/series.csv", frame)
    first = next(iter(series_by_run), None)
    if first and run_summary is not None:
        write_json(root, f"resistance/{first}/summary.json", run_summary)
    if first and run_params is not None:
        write_json(root, f"resistance/{first}/params.json", run_params)
    return ResultsTree(root)


def test_resistance_rows_from_the_aggregate(tmp_path):
    agg = {"Q0_kN": 1.5, "Q0_kN_sd": 0.2, "Q0_kN_n": 2, "B": 8.0, "C": 20.0, "Z": 1.0, "N": 1.25,
           "peak_resistance_kN": 30.5, "resistance_at_2mm_kN": 19.25, "n_ballast": 2954.0, "n_asphalt": 3911.0,
           "n_subgrade": 1806.0, "r2_vs_measured": -3.3, "rmse_vs_measured_kN": 6.6}
    tree = resistance_tree(tmp_path, {"seed1": None, "seed2": None}, agg,
                           run_summary={"n_sleepers": 7, "push_speed_m_s": 0.001},
                           run_params={"bed_calibration": {"boundary_damping": 0.8, "ballast_friction": 0.7,
                                                           "asphalt_friction": 0.5}})
    out, extras = measures._resistance(tree)
    for which in ("meas", "sim"):
        q0 = out[f"resistance.Q0_{which}"]
        assert (q0.value, q0.sd, q0.n, q0.runs, q0.experiment) == (1.5, 0.2, 2, ("seed1", "seed2"), "resistance")
        assert out[f"resistance.B_{which}"].value == 8.0 and out[f"resistance.C_{which}"].value == 20.0
    assert out["resistance.Z"].value == 1.0 and out["resistance.N"].value == 1.25
    assert out["derived.meas_fit_peak"].value == 30.5 and out["derived.sim_fit_peak"].value == 30.5
    assert out["derived.meas_fit_q2mm"].value == 19.25
    assert (out["setup.n_ballast"].value, out["setup.n_asphalt"].value, out["setup.n_subgrade"].value) == \
        (2954.0, 3911.0, 1806.0)
    assert extras["resistance_r2_vs_measured"].value == -3.3 and extras["resistance_rmse_vs_measured"].value == 6.6
    # set-up numbers of the first run: the push speed in mm/s
    assert out["setup.n_sleepers"].value == 7.0 and out["setup.n_sleepers"].runs == ("seed1",)
    assert out["setup.push_speed"].value == pytest.approx(1.0)
    assert out["setup.boundary_damping"].value == 0.8
    assert out["setup.t3_ballast_facet_friction"].value == 0.7
    assert out["setup.t3_ballast_facet_friction"].note == "our ballast friction coefficient"
    assert out["setup.t3_asphalt_friction"].value == 0.5
    assert out["setup.t3_asphalt_friction"].note == "our asphalt friction coefficient"
    for key in ("setup.t3_asphalt_pb_kn", "setup.t3_asphalt_dp_nratio", "setup.t3_asphalt_dp_sratio",
                "setup.t3_asphalt_pb_ten", "setup.t3_asphalt_pb_coh"):
        assert out[key].status == NOT_RECORDED
        assert out[key].note == "PFC parameter without a one-to-one YADE counterpart"
    assert extras["resistance_runs"] == ["seed1", "seed2"]
    # no usable series: no correlation, no displacement at the peak
    assert out["resistance.correlation"].value is None and out["derived.meas_fit_peak_y"].value is None
    assert extras["resistance_overlap"] is None and "resistance_series" not in extras


def test_resistance_correlation_and_peak_from_the_series(tmp_path):
    ref_y, ref_q = measures.reference_insitu_curve()
    # run 1: shuffled rows, a NaN, on 0.5-4 mm; run 2: a shorter range 1-3 mm; run 3: too few points; run 4: no
    # resistance column
    y1 = np.linspace(0.5, 4.0, 36)
    q1 = 5.0 + 3.0 * y1 - 0.5 * y1 ** 2
    order = np.random.default_rng(3).permutation(len(y1))
    frame1 = pd.DataFrame({"displacement_mm": np.append(y1[order], 2.0), "resistance_kN": np.append(q1[order], np.nan)})
    y2 = np.linspace(1.0, 3.0, 21)
    q2 = 10.0 - y2
    frames = {"seed1": frame1, "seed2": pd.DataFrame({"displacement_mm": y2, "resistance_kN": q2}),
              "seed3": pd.DataFrame({"displacement_mm": [0.0, 1.0], "resistance_kN": [1.0, 2.0]}),
              "seed4": pd.DataFrame({"displacement_mm": y2, "force_kN": q2})}
    out, extras = measures._resistance(resistance_tree(tmp_path, frames))

    def r_by_hand(y, q):
        sel = (ref_y >= y.min()) & (ref_y <= y.max())
        return np.corrcoef(ref_q[sel], np.interp(ref_y[sel], y, q))[0, 1]

    r1, r2 = r_by_hand(y1, q1), r_by_hand(y2, q2)
    m = out["resistance.correlation"]
    assert m.value == pytest.approx((r1 + r2) / 2) and m.n == 2 and m.runs == ("seed1", "seed2")
    assert m.sd == pytest.approx(abs(r1 - r2) / math.sqrt(2))
    assert m.note == "Pearson r of our series vs the in-situ curve over their overlap"
    peak_y = out["derived.meas_fit_peak_y"]
    assert peak_y.value == pytest.approx((y1[np.argmax(q1)] + 1.0) / 2) and peak_y.runs == ("seed1", "seed2")
    assert peak_y.note == "displacement at our largest Q"
    sel = (ref_y >= 0.5) & (ref_y <= 4.0)
    assert extras["resistance_overlap"] == (pytest.approx(ref_y[sel].min()), pytest.approx(ref_y[sel].max()))
    assert sorted(extras["resistance_series"]) == ["seed1", "seed2"]


def test_resistance_series_shorter_than_the_reference_grid_gives_no_r(tmp_path):
    # three points inside one 0.1 mm step of the reference: used for the peak, no r, no overlap
    frames = {"seed1": pd.DataFrame({"displacement_mm": [2.01, 2.03, 2.05], "resistance_kN": [1.0, 3.0, 2.0]})}
    out, extras = measures._resistance(resistance_tree(tmp_path, frames))
    assert out["resistance.correlation"].value is None and out["resistance.correlation"].runs == ()
    assert out["derived.meas_fit_peak_y"].value == pytest.approx(2.03)
    assert extras["resistance_overlap"] is None


def test_resistance_rows_without_a_summary(tmp_path):
    out, extras = measures._resistance(ResultsTree(tmp_path))
    assert out["resistance.Q0_sim"].value is None and out["resistance.Q0_sim"].experiment == "resistance"
    assert out["setup.n_sleepers"].value is None and out["setup.n_sleepers"].runs == ()
    assert extras["resistance_runs"] == []


def bed_run(root, run, resolution, spacing, sieves=(22.4, 31.5, 40.0, 50.0, 60.0), passing=(3, 24, 66, 98, 100)):
    write_json(root, f"bed/{run}/bed.json", {"resolution": resolution, "sleeper_spacing_m": spacing,
                                             "ballast_under_sleeper_m": 0.3, "ballast_sieves_mm": list(sieves),
                                             "ballast_passing_sample_pct": list(passing)})


def test_bed_rows_prefer_the_16_cm_bed_at_the_default_resolution(tmp_path):
    bed_run(tmp_path, "a", "default", 0.61)
    bed_run(tmp_path, layout.thickness_run(0.16) + "-coarse", "coarse", 0.62)
    bed_run(tmp_path, layout.thickness_run(0.16), "default", 0.63, sieves=(31.5, 22.4, 40.0000001, 50.1, "x"),
            passing=(24, 3, 66, 98, 100))
    out, extras = measures._bed(ResultsTree(tmp_path))
    assert out["setup.sleeper_spacing"].value == 0.63 and out["setup.sleeper_spacing"].runs == ("t16cm",)
    assert out["setup.ballast_thickness"].value == 0.3
    # each sieve's passing matched by its size, within 1e-6 mm
    assert out["setup.sieve_22_4"].value == 3.0 and out["setup.sieve_31_5"].value == 24.0
    assert out["setup.sieve_40"].value == 66.0
    assert out["setup.sieve_50"].value is None and out["setup.sieve_60"].value is None
    assert out["setup.sieve_40"].note == "gradation of the built bed"
    assert out["setup.sleeper_buried_depth"].status == NOT_RECORDED
    assert out["setup.n_ballast_shapes"].status == NOT_RECORDED
    assert extras["bed_runs"] == ["t16cm", "t16cm-coarse", "a"]


def test_bed_rows_fall_back_to_the_first_bed(tmp_path):
    bed_run(tmp_path, "b2", "coarse", 0.5)
    bed_run(tmp_path, "b1", "fine", 0.4)
    out, _ = measures._bed(ResultsTree(tmp_path))
    assert out["setup.sleeper_spacing"].value == 0.4 and out["setup.sleeper_spacing"].runs == ("b1",)
    out, extras = measures._bed(ResultsTree(tmp_path / "none"))
    assert out["setup.sleeper_spacing"].value is None and out["setup.sieve_40"].value is None
    assert extras["bed_runs"] == []


def layer_entry(cm, layer):
    """Made-up numbers, each different: cm x 1000 + layer index x 100 + quantity index."""
    base = int(cm) * 1000 + LAYERS.index(layer) * 100
    return {"peak_displacement_mm": base + 1, "peak_stress_MPa": base + 2, "peak_velocity_m_s": base + 3,
            "velocity_amplitude_m_s": -(base + 4), "velocity_frequency_hz": base + 5, "velocity_r2": base + 6,
            "dynamic_stress_MPa": base + 7}


def thickness_tree(root, series=None, cycles=3):
    by = {f"{cm}.0" if cm == "8" else cm: {"run": f"t{cm}cm", **{layer: layer_entry(cm, layer) for layer in LAYERS}}
          for cm in THICKNESSES_CM}
    summary = {"by_thickness_cm": by,
               "attenuation_ratios": {"16": {"ballast->asphalt": 0.25, "asphalt->subgrade": 0.375},
                                      "8": {"ballast->asphalt": 0.5}},
               "reduction_ratios": {"ballast": {"peak_displacement_mm": {"8->16": 0.0625, "16->24": 0.125},
                                                "peak_stress_MPa": {"8->16": 0.25, "16->24": 0.5}}}}
    write_json(root, "thickness/summary.json", summary)
    for cm in THICKNESSES_CM:
        write_json(root, f"thickness/t{cm}cm/summary.json", {"asphalt_thickness_cm": float(cm), "peak_load_kN": -119.5})
    write_json(root, "thickness/t16cm/params.json", {"parameters": {"f0_kN": 60.0, "frequency_hz": 10.0,
                                                                    "cycles": cycles}})
    if series is not None:
        write_csv(root, "thickness/t16cm/series.csv", series)
    return ResultsTree(root)


def test_thickness_rows_by_layer_and_thickness_in_the_papers_units(tmp_path):
    out, extras = measures._thickness(thickness_tree(tmp_path))
    for cm in THICKNESSES_CM:
        for layer in ("ballast", "asphalt", "subgrade"):
            e = layer_entry(cm, layer)
            assert out[f"disp.{cm}.{layer}"].value == pytest.approx(e["peak_displacement_mm"] / 10), "mm -> cm"
            assert out[f"disp.{cm}.{layer}"].runs == (f"t{cm}cm",)
            assert out[f"stress.{cm}.{layer}"].value == e["peak_stress_MPa"]
            assert out[f"stress.{cm}.{layer}"].note == "peak compressive stress (static part included)"
        assert out[f"setup.thickness_{cm}"].value == float(cm) and out[f"setup.thickness_{cm}"].runs == (f"t{cm}cm",)
        assert extras["thickness_dynamic_stress"][cm] == {layer: layer_entry(cm, layer)["dynamic_stress_MPa"]
                                                          for layer in LAYERS}
        assert extras["thickness_sleeper_disp_cm"][cm].value == pytest.approx(
            layer_entry(cm, "sleeper")["peak_displacement_mm"] / 10)
    # Table 4 and the velocity peaks: the 16 cm run
    assert measures.VELOCITY_THICKNESS_CM == "16"
    for layer in LAYERS:
        e = layer_entry("16", layer)
        assert out[f"table4.A_{layer}"].value == e["velocity_amplitude_m_s"]
        assert out[f"table4.f_{layer}"].value == e["velocity_frequency_hz"]
        assert out[f"table4.r2_{layer}"].value == e["velocity_r2"]
        peak = out[f"derived.fitted_peak_{layer}"]
        assert peak.value == 2 * abs(e["velocity_amplitude_m_s"]) and peak.status == "ok"
        assert peak.runs == ("t16cm",) and peak.experiment == "thickness"
    for layer in ("ballast", "asphalt", "subgrade"):
        assert out[f"velocity.peak_{layer}"].value == layer_entry("16", layer)["peak_velocity_m_s"]
    assert out["velocity.atten_ballast_asphalt"].value == 25.0 and out["velocity.atten_asphalt_subgrade"].value == 37.5
    assert out["velocity.atten_ballast_asphalt"].runs == ("t16cm",)
    assert out["derived.atten_printed_asphalt_subgrade"].value == 37.5
    assert out["disp.reduction_ballast_8_16"].value == 6.25 and out["disp.reduction_ballast_16_24"].value == 12.5
    assert out["stress.reduction_8_16"].value == 25.0 and out["stress.reduction_16_24"].value == 50.0
    assert out["stress.reduction_8_16"].runs == ("t8cm", "t16cm")
    assert out["stress.reduction_16_24"].runs == ("t16cm", "t24cm")
    # the load of the 16 cm run
    assert out["setup.eq2_F0"].value == 60.0 and out["setup.eq2_f"].value == 10.0 and out["setup.eq2_cycles"].value == 3
    assert out["setup.eq2_peak"].value == 119.5 and out["setup.eq2_peak"].note == "largest downward load applied"
    assert out["setup.contact_force"] is out["setup.eq2_peak"]
    for key in ("setup.contact_stress", "setup.contact_width"):
        assert out[key].status == NOT_RECORDED and "load_length_m = 1" in out[key].note
    assert extras["thickness_run_16"] == "t16cm" and extras["thickness_cycles_16"] == 3.0
    assert extras["thickness_runs"] == ["t8cm", "t16cm", "t24cm"] and extras["thickness_series_16"] is None
    assert out["derived.sleeper_drift_per_cycle"].value is None
    assert tuple(out["derived.sleeper_drift_per_cycle"].runs) == ("t16cm",)
    assert "sleeper_velocity_range" not in extras


def test_sleeper_drift_per_cycle_from_the_16_cm_series(tmp_path):
    series = pd.DataFrame({"sleeper_displacement_mm": [0.5, -3.0, np.nan, -17.5],
                           "sleeper_velocity_m_s": [0.0, -0.2, 0.05, np.nan]})
    out, extras = measures._thickness(thickness_tree(tmp_path, series, cycles=3))
    drift = out["derived.sleeper_drift_per_cycle"]
    assert drift.value == pytest.approx((0.5 - -17.5) / 10 / 3), "downward cm per cycle"
    assert drift.note == "net downward sleeper displacement over the run / cycles" and drift.runs == ("t16cm",)
    assert extras["sleeper_velocity_range"] == (-0.2, 0.05)
    assert extras["thickness_series_16"]["sleeper_velocity_m_s"].iloc[1] == -0.2
    # without cycles: no drift, the velocity range still
    out, extras = measures._thickness(thickness_tree(tmp_path / "b", series, cycles=0))
    assert out["derived.sleeper_drift_per_cycle"].value is None and extras["sleeper_velocity_range"] == (-0.2, 0.05)
    # a series without the velocity column: neither
    out, extras = measures._thickness(thickness_tree(tmp_path / "c", series.drop(columns="sleeper_velocity_m_s")))
    assert out["derived.sleeper_drift_per_cycle"].value is None and "sleeper_velocity_range" not in extras


def test_thickness_rows_without_results(tmp_path):
    out, extras = measures._thickness(ResultsTree(tmp_path))
    assert out["disp.16.ballast"].value is None and out["disp.16.ballast"].runs == ()
    assert out["derived.fitted_peak_ballast"].value is None and out["derived.fitted_peak_ballast"].status == MISSING
    assert out["stress.reduction_8_16"].runs == () and out["setup.eq2_F0"].runs == ()
    assert extras["thickness_runs"] == [] and extras["thickness_run_16"] is None
    assert extras["thickness_cycles_16"] is None


def test_a_reduction_ratio_with_one_of_its_two_runs_names_no_run(tmp_path):
    tree = thickness_tree(tmp_path)
    summary = tree.json("thickness", "summary.json")
    del summary["by_thickness_cm"]["24"]["run"]
    write_json(tmp_path, "thickness/summary.json", summary)
    out, _ = measures._thickness(ResultsTree(tmp_path))
    assert out["stress.reduction_16_24"].value == 50.0 and out["stress.reduction_16_24"].runs == ()
    assert out["stress.reduction_8_16"].runs == ("t8cm", "t16cm")
    assert out["setup.thickness_24"].value is None


def test_speed_rows_and_the_load_kinds(tmp_path):
    write_json(tmp_path, "speed/summary.json", {"by_speed_kmh": {
        "80": {"peak_frequency_hz": 412.5, "peak_acceleration_g": 3.12, "centroid_frequency_hz": 740.6,
               "load_data_kind": "synthesized", "run": "v80kmh"},
        "120.0": {"peak_frequency_hz": 655.0, "peak_acceleration_g": 4.61, "run": "v120kmh"}}})
    write_csv(tmp_path, "speed/v80kmh/series.csv", pd.DataFrame({"time_s": [0.0, 1.0]}))
    out, extras = measures._speed(ResultsTree(tmp_path))
    f80 = out["speed.freq_80"]
    assert (f80.value, f80.runs, f80.experiment) == (412.5, ("v80kmh",), "speed")
    assert f80.note == ("the spectrum's centroid is 741 Hz; one run's peak is no stable figure, README Shortfalls")
    assert out["speed.freq_120"].value == 655.0 and out["speed.freq_120"].note == ""
    assert out["speed.amp_80"].value == 3.12 and out["speed.amp_120"].value == 4.61
    assert out["setup.speed_80"].value == 80.0 and out["setup.speed_120"].value == 120.0
    assert out["speed.freq_160"].value is None and out["setup.speed_160"].value is None
    assert out["speed.freq_160"].runs == ()
    assert extras["speed_load_kinds"] == {"80": "synthesized", "120": None}
    assert extras["speed_runs"] == ["v80kmh", "v120kmh"]
    assert list(extras["speed_series"]) == ["80", "120"] and extras["speed_series"]["120"] is None
    assert extras["speed_series"]["80"]["time_s"].tolist() == [0.0, 1.0]


def test_collect_ours_has_a_measure_for_every_row(tmp_path):
    ours, extras = measures.collect_ours(ResultsTree(tmp_path))
    assert set(PAPER) | set(derived.derived_values()) <= set(ours)
    assert all(isinstance(m, Measure) for m in ours.values())
    assert all(m.value is None for m in ours.values())
    assert {"specimen_runs", "resistance_runs", "bed_runs", "thickness_runs", "speed_runs"} <= set(extras)
    # with results: each part's rows are there
    thickness_tree(tmp_path)
    ours, extras = measures.collect_ours(ResultsTree(tmp_path))
    assert ours["disp.16.ballast"].value == pytest.approx(layer_entry("16", "ballast")["peak_displacement_mm"] / 10)
    assert extras["thickness_runs"] == ["t8cm", "t16cm", "t24cm"]


def test_reference_curves_are_the_calibration_files(monkeypatch, tmp_path):
    y, q = measures.reference_insitu_curve()
    frame = pd.read_csv(measures.INSITU_CURVE_CSV)
    assert y.tolist() == frame["displacement_mm"].tolist() and q.tolist() == frame["resistance_kN"].tolist()
    e, s = measures.reference_lab_curve()
    frame = pd.read_csv(measures.LAB_CURVE_CSV)
    assert e.tolist() == frame["strain"].tolist() and s.tolist() == frame["stress_MPa"].tolist()


def test_reference_curves_without_the_calibration_files_are_the_papers_fits(monkeypatch, tmp_path):
    monkeypatch.setattr(measures, "INSITU_CURVE_CSV", str(tmp_path / "absent.csv"))
    monkeypatch.setattr(measures, "LAB_CURVE_CSV", str(tmp_path / "absent.csv"))
    y, q = measures.reference_insitu_curve()
    assert len(y) == 61 and y[0] == 0.0 and y[-1] == 6.0
    assert np.diff(y) == pytest.approx(np.full(60, 0.1))
    assert q == pytest.approx(eq1_by_hand(y, *eq1_fit("meas")))
    e, s = measures.reference_lab_curve()
    e2, s2 = derived.paper_specimen_curve("lab")
    assert e.tolist() == e2.tolist() and s.tolist() == s2.tolist()


def test_computed_by_names_the_longest_matching_source_and_the_runs():
    assert measures.computed_by("nothing.like.it") == "analysis.report.measures.collect_ours"
    # the longest prefix wins: "resistance.correlation" over "resistance."
    assert measures.computed_by("resistance.correlation") == measures.COMPUTED_BY["resistance.correlation"]
    assert measures.computed_by("resistance.B_sim") == measures.COMPUTED_BY["resistance."]
    assert measures.computed_by("disp.reduction_ballast_8_16") == measures.COMPUTED_BY["disp.reduction_"]
    # one run: filled in where the text says <run>, and its parameters named
    one = Measure(value=1.0, experiment="specimen", runs=("seed2",))
    text = measures.computed_by("specimen.pre_A_sim", one)
    assert text.startswith("specimen/seed2/summary.json fit") and "<run>" not in text
    assert text.endswith("; parameters: specimen/seed2/params.json")
    # several runs: the text keeps <run>, the parameters name them all
    two = Measure(value=1.0, experiment="specimen", runs=("seed1", "seed2"))
    assert measures.computed_by("specimen.peak_sim", two) == (measures.COMPUTED_BY["specimen.peak_"]
                                                              + "; parameters: specimen/{seed1,seed2}/params.json")
    # a text that already reads params.json, or a measure without runs or experiment: nothing added
    assert measures.computed_by("setup.fine_ball_diameter", one) == measures.COMPUTED_BY[
        "setup.fine_ball_diameter"].replace("<run>", "seed2")
    assert measures.computed_by("specimen.peak_sim", Measure(value=1.0, experiment="specimen")) == \
        measures.COMPUTED_BY["specimen.peak_"]
    assert measures.computed_by("specimen.peak_sim", Measure(value=1.0, runs=("seed1",))) == \
        measures.COMPUTED_BY["specimen.peak_"]


# =============================================================================
# status.py: the rule and the status table
# =============================================================================
def test_a_number_check_at_the_tolerance_is_met_and_beyond_it_is_not():
    key = "speed.freq_80"
    paper = paper_value(key)
    half_again = {key: Measure(value=1.5 * paper)}                    # exactly +50 %
    assert status.check_met(key, half_again, tolerance_percent=50.0) == (True, "+50.0 %")
    assert status.check_met(key, half_again, tolerance_percent=49.99) == (False, "+50.0 %")
    assert status.check_met(key, {key: Measure(value=0.5 * paper)}, tolerance_percent=50.0) == (True, "-50.0 %")
    # the default tolerance is TOLERANCE_PERCENT
    just_in = {key: Measure(value=paper * (1 + 0.99 * status.TOLERANCE_PERCENT / 100))}
    just_out = {key: Measure(value=paper * (1 - 1.01 * status.TOLERANCE_PERCENT / 100))}
    assert status.check_met(key, just_in)[0] is True and status.check_met(key, just_out)[0] is False
    assert status.check_met(key, {key: Measure()}) == (None, MISSING)


def test_a_trend_check_is_the_trend_of_our_rows():
    key = "trend.speed_frequency"
    rows = TRENDS[key]["sequences"][0]
    rising = {k: Measure(value=v) for k, v in zip(rows, (1.0, 2.0, 3.0))}
    falling = {k: Measure(value=v) for k, v in zip(rows, (3.0, 2.0, 1.0))}
    gap = {k: Measure(value=v) for k, v in zip(rows, (1.0, None, 3.0))}
    assert status.check_met(key, rising) == (True, "trend shown")
    assert status.check_met(key, falling) == (False, "trend not shown")
    assert status.check_met(key, gap) == (None, MISSING)


def test_experiment_status_by_the_rule():
    es = status.experiment_status
    assert (status.REPRODUCED, status.PARTLY, status.NOT, status.STATUS_MISSING) == (
        "reproduced", "partly", "not", "missing")
    assert es([]) == "missing" and es([], []) == "missing"
    assert es([True, None], [True]) == "missing"
    assert es([True, True], [None]) == "missing"
    assert es([True, True], [True]) == "reproduced"
    assert es([True]) == "reproduced"
    assert es([], [True]) == "reproduced"
    assert es([False, True], [False]) == "partly"
    assert es([True, True], [False]) == "partly"
    assert es([False, False], [True]) == "not", "a trend alone is not a reproduction"
    assert es([], [False]) == "not"
    assert es([False]) == "not"


def test_headline_cells():
    entry = PAPER["specimen.peak_sim"]
    paper = f"{entry['quantity']}: {entry['printed']} MPa"
    k = "specimen.peak_sim"
    assert status._headline(k, {k: Measure()}) == (paper, MISSING)
    assert status._headline(k, {k: Measure(value=5.4567)}) == (paper, "5.46 MPa")
    assert status._headline(k, {k: Measure(value=5.4567, sd=0.1234, n=3)}) == (paper, "5.46 ± 0.12 MPa (n=3)")
    assert status._headline(k, {k: Measure(value=5.4567, sd=None, n=3)}) == (paper, "5.46 MPa")
    assert status._headline(k, {k: Measure(value=5.4567, sd=0.1, n=1)}) == (paper, "5.46 MPa")
    t = "trend.speed_frequency"
    assert status._headline(t, {}) == (TRENDS[t]["claim"], MISSING)


def status_measures():
    ours = {k: Measure() for k in PAPER}
    ours["specimen.peak_sim"] = Measure(value=paper_value("specimen.peak_sim"), experiment="specimen",
                                        runs=("seed1", "seed2"), sd=0.2, n=2)
    ours["specimen.r2_pre"] = Measure(value=0.5, experiment="specimen", runs=("seed2", "seed3"))
    ours["specimen.r2_post"] = Measure(value=1.05 * paper_value("specimen.r2_post"), experiment="specimen",
                                       runs=("seed1",))
    for key in TRENDS["trend.speed_frequency"]["sequences"][0] + TRENDS["trend.speed_amplitude"]["sequences"][0]:
        ours[key] = Measure(value=paper_value(key), experiment="speed", runs=(f"v{key.split('_')[-1]}kmh",))
    for key in ("disp.16.ballast", "disp.8.ballast", "disp.24.ballast"):
        ours[key] = Measure(value=3 * paper_value(key), experiment="thickness", runs=("t16cm",))
    for key in ("disp.16.asphalt", "disp.16.subgrade", "disp.8.asphalt", "disp.8.subgrade", "disp.24.asphalt",
                "disp.24.subgrade"):
        ours[key] = Measure(value=0.01, experiment="thickness", runs=("t8cm",))
    return ours


def test_status_rows_follow_the_checks(tmp_path):
    for run, wall in (("seed1", 100.0), ("seed2", 120.0), ("seed3", 90.0)):
        write_json(tmp_path, f"specimen/{run}/summary.json", {"resolution": "default", "seed": int(run[-1]),
                                                              "wall_time_s": wall})
    tree = ResultsTree(tmp_path)
    rows, statuses = status.status_rows(tree, status_measures())
    assert statuses == {"specimen": "partly", "resistance": "missing", "velocity": "missing", "displacement": "not",
                        "stress": "missing", "speed": "reproduced"}
    assert [r[0] for r in rows] == [title for _, title, _, _ in status.EXPERIMENTS]
    assert [r[6] for r in rows] == [details for _, _, details, _ in status.EXPERIMENTS]
    assert all(len(r) == len(status.STATUS_HEADERS) for r in rows)
    spec = rows[0]
    assert spec[1] == "partly"
    assert spec[2] == f"{PAPER['specimen.peak_sim']['quantity']}: 5.42 MPa"
    assert spec[3] == "5.42 ± 0.2 MPa (n=2)"
    pct_post = 100 * (1.05 * paper_value("specimen.r2_post") - paper_value("specimen.r2_post")) / paper_value(
        "specimen.r2_post")
    pct_pre = 100 * (0.5 - paper_value("specimen.r2_pre")) / paper_value("specimen.r2_pre")
    assert spec[4] == (f"2 of 3: specimen.peak_sim +0.0 % (met); specimen.r2_pre {pct_pre:+.1f} % (not met); "
                       f"specimen.r2_post {pct_post:+.1f} % (met)")
    # the runs behind all its checks, each once, in order
    assert spec[5] == tree_mod.format_provenance(tree, "specimen", ["seed1", "seed2", "seed3"])
    assert spec[5].startswith("specimen/seed1,seed2,seed3 · default · seed 1, 2, 3")
    res = rows[1]
    assert res[1] == "missing" and res[3] == MISSING and res[5] == MISSING
    assert res[4] == ("0 of 4: resistance.Q0_sim missing; resistance.B_sim missing; resistance.C_sim missing; "
                      "resistance.correlation missing")
    disp = rows[3]
    assert disp[4].startswith("1 of 5: disp.16.ballast +200.0 % (not met)")
    assert "trend.disp_ballast_thickness trend shown (met)" in disp[4]
    assert "trend.disp_depth trend not shown (not met)" in disp[4]
    assert disp[5].startswith("thickness/t16cm,t8cm · ")
    speed = rows[5]
    assert speed[4].startswith("8 of 8: speed.freq_80 +0.0 % (met)")
    assert speed[4].endswith("trend.speed_amplitude trend shown (met)")
    assert speed[5].startswith("speed/v80kmh,v120kmh,v160kmh · ")
    assert speed[2] == f"{PAPER['speed.freq_80']['quantity']}: {PAPER['speed.freq_80']['printed']} Hz"
    assert speed[3] == "1089 Hz", "a whole number from 10**3 up"


def test_status_rows_of_a_trend_with_a_missing_row_say_missing(tmp_path):
    ours = status_measures()
    ours["speed.amp_120"] = Measure()
    rows, statuses = status.status_rows(ResultsTree(tmp_path), ours)
    assert statuses["speed"] == "missing"
    assert "speed.amp_120 missing" in rows[5][4] and "trend.speed_amplitude missing" in rows[5][4]
    assert rows[5][4].startswith("6 of 8: ")


@pytest.mark.parametrize("end, n_reference", [(1.2, 3), (1.15, 2)])
def test_resistance_correlation_needs_three_reference_points_in_the_overlap(tmp_path, end, n_reference):
    ref_y, ref_q = measures.reference_insitu_curve()
    y = np.array([1.0, 0.5 * (1.0 + end), end])            # three samples of ours: the fewest used
    q = np.array([2.0, 5.0, 4.0])
    sel = (ref_y >= 1.0) & (ref_y <= end)
    assert sel.sum() == n_reference
    out, extras = measures._resistance(resistance_tree(tmp_path, {"seed1": pd.DataFrame(
        {"displacement_mm": y, "resistance_kN": q})}))
    if n_reference == 3:
        assert out["resistance.correlation"].value == pytest.approx(
            np.corrcoef(ref_q[sel], np.interp(ref_y[sel], y, q))[0, 1])
        assert out["resistance.correlation"].runs == ("seed1",)
    else:
        assert out["resistance.correlation"].value is None and out["resistance.correlation"].runs == ()
    assert extras["resistance_overlap"] == (pytest.approx(1.0), pytest.approx(ref_y[sel].max()))
    assert out["derived.meas_fit_peak_y"].value == pytest.approx(y[1])


def test_the_papers_curve_by_default_falls_to_where_the_calibration_curve_ends():
    from calibration.specimen import lab_curve

    eps, sigma = derived.paper_specimen_curve("lab")
    assert sigma[-1] == pytest.approx(lab_curve.END_FRACTION * paper_value("specimen.peak_lab"), rel=1e-9)
    # after the peak: the same samples as calibration/specimen/lab_curve.py's curve
    file = lab_curve.lab_curve()
    post = file[file["stage"] == "post_peak"]
    assert eps[-len(post):] == pytest.approx(post["strain"].to_numpy(), rel=1e-9)
    assert sigma[-len(post):] == pytest.approx(post["stress_MPa"].to_numpy(), rel=1e-9)
    assert eps[-len(post) - 1] == pytest.approx(lab_curve.peak_strain(), rel=1e-9), "the peak just before them"


def test_a_trend_not_shown_keeps_an_experiment_from_reproduced(tmp_path):
    ours = status_measures()
    for key in ("stress.reduction_8_16", "stress.reduction_16_24"):
        ours[key] = Measure(value=paper_value(key), experiment="thickness", runs=("t16cm",))
    for key, v in zip(TRENDS["trend.stress_ballast_thickness"]["sequences"][0], (1.0, 2.0, 3.0)):
        ours[key] = Measure(value=v, experiment="thickness", runs=("t16cm",))
    rows, statuses = status.status_rows(ResultsTree(tmp_path), ours)
    assert statuses["stress"] == "partly", "both numbers met, the trend not"
    assert rows[4][4].startswith("2 of 3: ") and rows[4][4].endswith(
        "trend.stress_ballast_thickness trend not shown (not met)")
    for key, v in zip(TRENDS["trend.stress_ballast_thickness"]["sequences"][0], (3.0, 2.0, 1.0)):
        ours[key] = Measure(value=v, experiment="thickness", runs=("t16cm",))
    assert status.status_rows(ResultsTree(tmp_path), ours)[1]["stress"] == "reproduced"


def test_read_loop_marks_the_first_stage_at_its_bound_without_a_list(tmp_path):
    write_json(tmp_path, "loop/r.json", {"candidates": [], "switches": ["uplift", "shoulder"], "at_bound": True,
                                         "parameters": {"uplift": 300.0, "shoulder": 2.5}})
    (row,) = tree_mod.read_loop(ResultsTree(tmp_path))
    assert row["switch"] == "uplift=300 (at its bound) + shoulder=2.5 (model rerun)"


def test_read_loop_mechanism_that_is_no_record_is_not_named(tmp_path):
    write_json(tmp_path, "loop/r.json", {"experiment": "specimen", "mechanism": "rate", "effect": "scale"})
    (row,) = tree_mod.read_loop(ResultsTree(tmp_path))
    assert (row["mechanism"], row["switch"]) == ("not named (no --experiment)", NOT_APPLICABLE)


def test_bed_rows_name_the_bed_run_and_every_sieve(tmp_path):
    # the 16 cm bed at another resolution: the default-resolution bed is chosen before it
    bed_run(tmp_path, "t16cm", "coarse", 0.6)
    bed_run(tmp_path, "b1", "default", 0.65, passing=(3.5, 24.5, 66.5, 98.5, 99.5))
    out, extras = measures._bed(ResultsTree(tmp_path))
    assert extras["bed_runs"] == ["t16cm", "b1"]
    for key in ("setup.sleeper_spacing", "setup.ballast_thickness", "setup.sieve_22_4", "setup.sieve_31_5",
                "setup.sieve_40", "setup.sieve_50", "setup.sieve_60"):
        assert (out[key].experiment, out[key].runs, out[key].status) == ("bed", ("b1",), "ok"), key
    assert out["setup.sleeper_spacing"].value == 0.65
    assert [out[f"setup.sieve_{s}"].value for s in ("22_4", "31_5", "40", "50", "60")] == [3.5, 24.5, 66.5, 98.5,
                                                                                            99.5]
    assert out["setup.sleeper_buried_depth"].note == "lib/bed.py BURIED_DEPTH_M, not in results"
    assert out["setup.n_ballast_shapes"].note == "lib/bed.py, not in results"


def test_bed_sieves_matched_within_a_millionth_of_a_millimetre(tmp_path):
    bed_run(tmp_path, "b1", "default", 0.6, sieves=(22.4 + 0.9e-6, 31.5 + 1.1e-6, 40.0, 50.0, 60.0))
    out, _ = measures._bed(ResultsTree(tmp_path))
    assert out["setup.sieve_22_4"].value == 3.0 and out["setup.sieve_31_5"].value is None
    # the passing list or the sieve list missing: no sieve row
    write_json(tmp_path, "bed/b1/bed.json", {"resolution": "default", "ballast_sieves_mm": [22.4]})
    out, _ = measures._bed(ResultsTree(tmp_path))
    assert out["setup.sieve_22_4"].value is None and out["setup.sieve_22_4"].status == MISSING
    write_json(tmp_path, "bed/b1/bed.json", {"resolution": "default", "ballast_passing_sample_pct": [3.0]})
    out, _ = measures._bed(ResultsTree(tmp_path))
    assert out["setup.sieve_22_4"].value is None


def test_speed_rows_name_their_run(tmp_path):
    write_json(tmp_path, "speed/summary.json", {"by_speed_kmh": {"160": {"peak_frequency_hz": 931.0,
                                                                         "peak_acceleration_g": 7.9, "run": "v160kmh"}}})
    out, _ = measures._speed(ResultsTree(tmp_path))
    for key in ("speed.freq_160", "speed.amp_160", "setup.speed_160"):
        assert (out[key].experiment, out[key].runs) == ("speed", ("v160kmh",)), key
    assert out["speed.amp_160"].value == 7.9


def test_specimen_rows_aggregated_from_runs_with_every_key_and_both_notes(tmp_path):
    keys = {"strain_at_peak": (0.05, 0.07), "r2_pre_peak": (0.9, 0.8), "r2_post_peak": (0.5, 0.7),
            "secant_modulus_at_half_peak_MPa": (80.0, 90.0), "n_fine": (1000, 1100)}
    for i, run in enumerate(("seed1", "seed2")):
        specimen_run(tmp_path, run, 5.0 + i, {"m": 1.0}, 170, 0.0007, {k: v[i] for k, v in keys.items()})
    write_json(tmp_path, "specimen/scatter.json", {"r2_pre_peak_scatter_bound": 0.8, "r2_post_peak_scatter_bound": 0.25})
    out, _ = measures._specimen(ResultsTree(tmp_path))
    note = "aggregated by the report from the run folders (no specimen/summary.json)"
    for key, row in (("strain_at_peak", "derived.lab_strain_at_peak"), ("r2_pre_peak", "specimen.r2_pre"),
                     ("r2_post_peak", "specimen.r2_post"), ("secant_modulus_at_half_peak_MPa",
                                                            "derived.lab_secant_modulus"),
                     ("n_fine", "setup.n_fine_balls")):
        assert out[row].value == pytest.approx(np.mean(keys[key])), row
        assert out[row].sd == pytest.approx(np.std(keys[key], ddof=1)) and out[row].n == 2, row
    assert out["specimen.r2_pre"].note == (f"{note}; the seeds' scatter alone caps one run's expected R² at 0.80; "
                                           "specimen/scatter.json")
    assert out["specimen.r2_post"].note == (f"{note}; the seeds' scatter alone caps one run's expected R² at 0.25; "
                                            "specimen/scatter.json")
    assert out["specimen.peak_sim"].note == note


def test_specimen_rows_of_the_runs_name_the_runs_behind_them(tmp_path):
    write_json(tmp_path, "specimen/summary.json", {"runs": ["seed1", "seed2", "seed9"], "peak_stress_MPa": 5.0})
    specimen_run(tmp_path, "seed1", 5.5, {"A_MPa": 88.0, "m": 1.3}, 176, 0.00075)
    specimen_run(tmp_path, "seed2", 4.9, {"A_MPa": 90.0, "m": 1.1}, 180, None)        # no radius recorded
    out, _ = measures._specimen(ResultsTree(tmp_path))                                  # seed9: no files at all
    for key in ("specimen.pre_A_sim", "specimen.post_m_lab", "setup.n_clump_elements"):
        assert (out[key].experiment, out[key].runs, out[key].n) == ("specimen", ("seed1", "seed2"), 2), key
    assert out["specimen.pre_A_lab"].value == pytest.approx(89000.0)
    assert out["setup.n_clump_elements"].sd == pytest.approx(np.std([176, 180], ddof=1))
    d = out["setup.fine_ball_diameter"]
    assert (d.experiment, d.runs, d.n, d.sd) == ("specimen", ("seed1",), 1, None)
    assert d.value == pytest.approx(1.5)


def test_resistance_rows_name_their_runs_and_skip_unusable_series_wherever_they_are(tmp_path):
    ref_y, ref_q = measures.reference_insitu_curve()
    y = np.linspace(0.5, 4.0, 36)
    frames = {"seed1": pd.DataFrame({"displacement_mm": [0.0, 1.0], "resistance_kN": [1.0, 2.0]}),   # too short
              "seed2": pd.DataFrame({"displacement_mm": y, "force_kN": y}),                          # no Q column
              "seed3": pd.DataFrame({"displacement_mm": y, "resistance_kN": 5.0 + 3.0 * y - 0.5 * y ** 2}),
              "seed4": pd.DataFrame({"displacement_mm": y, "resistance_kN": 2.0 + y - 0.1 * y ** 2})}
    tree = resistance_tree(tmp_path, frames, {"Q0_kN": 1.5},
                           run_summary={"n_sleepers": 7, "push_speed_m_s": 0.001},
                           run_params={"bed_calibration": {"boundary_damping": 0.8, "ballast_friction": 0.7,
                                                           "asphalt_friction": 0.5}})
    out, extras = measures._resistance(tree)
    corr = out["resistance.correlation"]
    assert (corr.experiment, corr.runs, corr.n) == ("resistance", ("seed3", "seed4"), 2)
    peak_y = out["derived.meas_fit_peak_y"]
    peaks = [y[np.argmax(5.0 + 3.0 * y - 0.5 * y ** 2)], y[np.argmax(2.0 + y - 0.1 * y ** 2)]]
    assert (peak_y.experiment, peak_y.runs, peak_y.n) == ("resistance", ("seed3", "seed4"), 2)
    assert peak_y.value == pytest.approx(np.mean(peaks)) and peak_y.sd == pytest.approx(np.std(peaks, ddof=1))
    assert list(extras["resistance_series"]) == ["seed3", "seed4"]
    assert extras["resistance_series"]["seed3"]["resistance_kN"].to_numpy() == pytest.approx(
        frames["seed3"]["resistance_kN"].to_numpy())
    # the set-up numbers of the first run listed
    for key in ("setup.n_sleepers", "setup.push_speed", "setup.boundary_damping", "setup.t3_ballast_facet_friction",
                "setup.t3_asphalt_friction"):
        assert (out[key].experiment, out[key].runs, out[key].status) == ("resistance", ("seed1",), "ok"), key


def test_thickness_rows_all_name_the_thickness_runs(tmp_path):
    out, _ = measures._thickness(thickness_tree(tmp_path))
    keys = [k for k in out if k.startswith(("disp.", "stress.", "table4.", "velocity.", "setup.thickness_",
                                            "setup.eq2_"))]
    assert len(keys) >= 40
    for key in keys:
        assert out[key].experiment == "thickness" and out[key].status == "ok", key
        assert out[key].runs, key
    assert out["disp.16.ballast"].note == "" and out["table4.A_ballast"].note == ""
    assert out["velocity.atten_asphalt_subgrade"].runs == ("t16cm",)
    assert out["setup.thickness_8"].runs == ("t8cm",)


def test_sleeper_drift_names_the_16_cm_run_and_needs_a_displacement(tmp_path):
    series = pd.DataFrame({"sleeper_displacement_mm": [0.0, -9.0], "sleeper_velocity_m_s": [0.0, -0.1]})
    out, _ = measures._thickness(thickness_tree(tmp_path, series, cycles=3))
    drift = out["derived.sleeper_drift_per_cycle"]
    assert (drift.experiment, drift.runs, drift.value) == ("thickness", ("t16cm",), pytest.approx(0.3))
    assert out["setup.contact_stress"].note == "the load is applied as a force (load_length_m = 1)"
    # no finite displacement at all: no drift (its run named still)
    series = pd.DataFrame({"sleeper_displacement_mm": [np.nan, np.nan], "sleeper_velocity_m_s": [0.0, -0.1]})
    out, extras = measures._thickness(thickness_tree(tmp_path / "b", series, cycles=3))
    drift = out["derived.sleeper_drift_per_cycle"]
    assert drift.value is None and drift.experiment == "thickness" and tuple(drift.runs) == ("t16cm",)
    assert extras["sleeper_velocity_range"] == (-0.1, 0.0)


def test_derived_values_to_the_precision_of_their_closed_forms():
    d = derived.derived_values()
    a, b, c = (paper_value(f"specimen.pre_{k}_lab") / 1000.0 for k in "ABC")
    half = 0.5 * paper_value("specimen.peak_lab")
    roots = np.roots([c, b, a, -half])
    eps_half = min(r.real for r in roots if abs(r.imag) < 1e-12 and r.real > 0)
    assert d["derived.lab_secant_modulus"]["value"] == pytest.approx(half / eps_half, rel=1e-11)
    assert d["derived.lab_strain_at_peak"]["value"] == pytest.approx(growth_peak_strain_by_hand("lab"), rel=1e-11)
    sources = {"derived.lab_strain_at_peak": "from Table 1 (kPa reading)",
               "derived.lab_secant_modulus": "from Table 1 (kPa reading)",
               "derived.meas_fit_peak": "from the §2.2 measured fit", "derived.meas_fit_peak_y": "from the §2.2 measured fit",
               "derived.meas_fit_q2mm": "from the §2.2 measured fit", "derived.sim_fit_peak": "from the §2.2 simulated fit",
               "derived.atten_printed_asphalt_subgrade": "from §3.1 peaks",
               "derived.sleeper_drift_per_cycle": "from Table 4",
               **{f"derived.fitted_peak_{layer}": "from Table 4" for layer in LAYERS}}
    assert {k: d[k]["source"] for k in sources} == sources
