"""The report's text (analysis/report/prose.py) and its rendering (analysis/report/render.py): every cell and
sentence checked against numbers computed here from the paper's values or from the measures the test gives, on
small results trees the tests write (no figures drawn: build_document(with_figures=False) and hand-made blocks).
"""
import argparse
import base64
import json
import math
import os

import numpy as np
import pytest

from analysis.io import AnalysisInputError
from analysis.paper import LAYERS, PAPER, THICKNESSES_CM, TRENDS
from analysis.paper import value as pv
from analysis.report import prose, render
from analysis.report.derived import MISSING, NOT_APPLICABLE, NOT_RECORDED, derived_values, fits_agreement, fmt
from analysis.report.figures import Figure
from analysis.report.measures import computed_by
from analysis.report.status import STATUS_HEADERS
from analysis.report.tree import Measure, ResultsTree, format_provenance

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def write_json(root, rel, data):
    path = root / rel
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data))
    return path


def all_missing():
    return {k: Measure() for k in list(PAPER) + list(derived_values())}


def run_tree(tmp_path, experiment, runs, wall=100.0):
    for run in runs:
        write_json(tmp_path, f"{experiment}/{run}/summary.json", {"resolution": "default", "seed": 1,
                                                                  "wall_time_s": wall})
    return ResultsTree(tmp_path)


# =============================================================================
# prose.py: the cells of a number row
# =============================================================================
def test_ours_cell():
    assert prose._ours_cell(Measure()) == MISSING
    assert prose._ours_cell(Measure(status=NOT_RECORDED)) == NOT_RECORDED
    assert prose._ours_cell(Measure(status="ok")) == MISSING, "no value is missing, whatever the status says"
    assert prose._ours_cell(Measure(value=5.2213, status="ok")) == "5.221"
    assert prose._ours_cell(Measure(value=5.2213, sd=0.39598, n=2)) == "5.221 ± 0.396 (n=2)"
    assert prose._ours_cell(Measure(value=5.2213, sd=None, n=3)) == "5.221 (n=3)"
    assert prose._ours_cell(Measure(value=5.2213, sd=0.4, n=1)) == "5.221"


def test_run_cell(tmp_path):
    tree = run_tree(tmp_path, "speed", ["v80kmh"])
    assert prose._run_cell(tree, Measure()) == MISSING
    assert prose._run_cell(tree, Measure(status=NOT_RECORDED)) == NOT_RECORDED
    m = Measure(value=1.0, experiment="speed", runs=("v80kmh",))
    assert prose._run_cell(tree, m) == format_provenance(tree, "speed", ("v80kmh",))
    assert prose._run_cell(tree, m).startswith("speed/v80kmh · default · seed 1")


def test_number_row_cells(tmp_path):
    tree = run_tree(tmp_path, "speed", ["v80kmh"])
    key, entry = "speed.freq_80", PAPER["speed.freq_80"]
    m = Measure(value=412.5, experiment="speed", runs=("v80kmh",), note="the centroid", status="ok")
    row = prose.number_row(tree, key, entry, m)
    d = 412.5 - entry["value"]
    assert row == [key, entry["quantity"] + (f" [{entry['note']}]" if entry["note"] else "") + " (ours: the centroid)",
                   entry["source"], entry["printed"], "412.5", entry["unit"], fmt(d), f"{100 * d / entry['value']:+.1f} %",
                   "", format_provenance(tree, "speed", ("v80kmh",)), computed_by(key, m)]
    assert len(row) == len(prose.HEADERS)


def test_number_row_signs_and_percent_forms(tmp_path):
    tree = ResultsTree(tmp_path)
    entry = dict(PAPER["speed.freq_80"], value=2.0, note="read so")
    same = prose.number_row(tree, "speed.freq_80", entry, Measure(value=2.0))
    assert same[6] == "+0" and same[7] == "+0.0 %"
    assert same[1] == entry["quantity"] + " [read so]", "no '(ours: )' without a note of ours"
    above = prose.number_row(tree, "speed.freq_80", entry, Measure(value=3.0, note="n"))
    assert above[6] == "+1" and above[7] == "+50.0 %" and above[1].endswith("[read so] (ours: n)")
    below = prose.number_row(tree, "speed.freq_80", entry, Measure(value=1.5))
    assert below[6] == "-0.5" and below[7] == "-25.0 %"
    # 10^4 % and more in exponent form, just under it in plain form
    huge = prose.number_row(tree, "speed.freq_80", entry, Measure(value=2.0 + 200.0))
    assert huge[7] == "+1.00e+04 %"
    big = prose.number_row(tree, "speed.freq_80", entry, Measure(value=2.0 + 199.9))
    assert big[7] == "+9995.0 %"
    neg = prose.number_row(tree, "speed.freq_80", entry, Measure(value=2.0 - 201.0))
    assert neg[7] == "-1.00e+04 %" and neg[6] == "-201"
    zero = prose.number_row(tree, "speed.freq_80", dict(entry, value=0.0), Measure(value=1.0))
    assert zero[6] == "+1" and zero[7] == NOT_APPLICABLE


def test_number_row_of_a_missing_or_unrecorded_value(tmp_path):
    tree = ResultsTree(tmp_path)
    entry = dict(PAPER["setup.contact_width"], note="")
    row = prose.number_row(tree, "setup.contact_width", entry, Measure(status=NOT_RECORDED, note="applied as a force"))
    assert row[4:8] == [NOT_RECORDED, entry["unit"], NOT_RECORDED, NOT_RECORDED]
    assert row[9] == NOT_RECORDED and row[10] == NOT_RECORDED
    assert row[1] == entry["quantity"], "the note of a value we do not have is not shown"
    row = prose.number_row(tree, "speed.freq_80", PAPER["speed.freq_80"], Measure(note="x"))
    assert row[4] == row[6] == row[7] == row[9] == MISSING
    assert row[10] == computed_by("speed.freq_80", Measure())


@pytest.mark.parametrize("values, direction, holds, text", [
    ([3.0, 2.0, 1.0], "decreasing", True, "3 > 2 > 1 cm: falls"),
    ([1.0, 2.0, 1.5], "decreasing", False, "1, 2, 1.5 cm: does not fall"),
    ([1.0, 2.0, 3.0], "increasing", True, "1 < 2 < 3 cm: rises"),
    ([3.0, 2.0, 3.0], "increasing", False, "3, 2, 3 cm: does not rise"),
    ([1.0, 1.05, 0.95], "flat", True, "1, 1.05, 0.95 cm, spread 10.0 % of mean: flat"),
    ([1.0, 2.0, 3.0], "flat", False, "1, 2, 3 cm, spread 100.0 % of mean: not flat"),
    ([1.0, None, 3.0], "decreasing", None, MISSING),
])
def test_sequence_text(values, direction, holds, text):
    assert prose._sequence_text(values, "cm", holds, direction) == text


def test_trend_row_with_ours_and_the_papers_own_numbers(tmp_path):
    tree = run_tree(tmp_path, "thickness", ["t8cm", "t16cm", "t24cm"])
    key = "trend.disp_asphalt_thickness"                      # the paper's own numbers do not fall
    trend = TRENDS[key]
    seq = trend["sequences"][0]
    ours = all_missing()
    for k, v, run in zip(seq, (0.3, 0.2, 0.1), ("t8cm", "t16cm", "t24cm")):
        ours[k] = Measure(value=v, experiment="thickness", runs=(run,))
    row = prose.trend_row(tree, key, trend, ours)
    paper = [pv(k) for k in seq]
    assert row[0] == key and row[2] == trend["source"] and row[5] == "cm"
    assert row[3] == f"{trend['claim']}; its numbers: " + ", ".join(fmt(v) for v in paper) + " cm: does not fall"
    assert row[4] == "0.3 > 0.2 > 0.1 cm: falls"
    assert row[6:9] == [NOT_APPLICABLE, NOT_APPLICABLE, "yes"]
    assert row[9] == format_provenance(tree, "thickness", ["t8cm", "t16cm", "t24cm"])
    assert row[1].endswith(" [the paper's own numbers do not show it]")
    assert row[1].startswith(trend["quantity"])
    assert row[10] == computed_by(key)


def test_trend_row_of_several_sequences_not_shown(tmp_path):
    tree = run_tree(tmp_path, "thickness", ["t8cm", "t16cm"])
    key = "trend.disp_depth"
    trend = TRENDS[key]
    ours = all_missing()
    for i, seq in enumerate(trend["sequences"]):
        for j, k in enumerate(seq):
            ours[k] = Measure(value=(3.0 - j) if i else (1.0 + j), experiment="thickness",
                              runs=("t8cm",) if i else ("t8cm", "t16cm"))
    row = prose.trend_row(tree, key, trend, ours)
    assert row[4] == "1, 2, 3 cm: does not fall; 3 > 2 > 1 cm: falls; 3 > 2 > 1 cm: falls"
    assert row[8] == "no"
    assert row[9] == format_provenance(tree, "thickness", ["t8cm", "t16cm"]), "each run once"
    assert "do not show it" not in row[1]


def test_trend_row_missing_or_of_two_experiments(tmp_path):
    tree = ResultsTree(tmp_path)
    key = "trend.speed_frequency"
    trend = TRENDS[key]
    row = prose.trend_row(tree, key, trend, all_missing())
    assert row[4] == row[8] == row[9] == MISSING
    ours = all_missing()
    for k, v in zip(trend["sequences"][0], (1.0, 2.0, 3.0)):
        ours[k] = Measure(value=v, experiment="speed" if v < 3 else "speed_seeds", runs=("r",))
    row = prose.trend_row(tree, key, trend, ours)
    assert row[8] == "yes" and row[9] == MISSING, "runs of two experiments have no one provenance line"
    flat_key = "trend.stress_subgrade_thickness"          # a trend with a note: the note in brackets
    assert prose.trend_row(tree, flat_key, TRENDS[flat_key], ours)[1] == \
        f"{TRENDS[flat_key]['quantity']} [{TRENDS[flat_key]['note']}]"


def test_comparison_tables_hold_every_row_by_group(tmp_path):
    tables = prose.comparison_tables(ResultsTree(tmp_path), all_missing())
    assert [anchor for _, _, anchor in tables] == [g for g, _ in prose.GROUPS] + ["derived"]
    assert [title for title, _, _ in tables[:-1]] == [t for _, t in prose.GROUPS]
    assert tables[-1][0] == "Derived from the paper's published fits (not printed in the paper)"
    for (title, rows, group) in tables[:-1]:
        expected = [k for k, e in PAPER.items() if e["group"] == group] + \
                   [k for k, t in TRENDS.items() if t["group"] == group]
        assert [r[0] for r in rows] == expected, group
    assert [r[0] for r in tables[-1][1]] == list(derived_values())
    assert all(len(r) == len(prose.HEADERS) for _, rows, _ in tables for r in rows)


def test_experiments_overview(tmp_path):
    run_tree(tmp_path, "speed", ["v80kmh"])
    write_json(tmp_path, "speed/summary.json", {})
    write_json(tmp_path, "bed/s1/bed.json", {"resolution": "default", "seed": 2})
    write_json(tmp_path, "loop/a.json", {"effect": "offset"})
    write_json(tmp_path, "loop/b.json", {"effect": "scale"})
    tree = ResultsTree(tmp_path)
    rows = prose.experiments_overview(tree, {"speed_runs": ["v80kmh"], "bed_runs": ["s1"]})
    assert rows[0] == ["specimen", "specimen/summary.json", MISSING, MISSING]
    assert rows[1] == ["resistance", "resistance/summary.json", MISSING, MISSING]
    assert rows[2] == ["thickness", "thickness/summary.json", MISSING, MISSING]
    assert rows[3] == ["speed", "speed/summary.json", "present", format_provenance(tree, "speed", ["v80kmh"])]
    assert rows[4] == ["bed", "bed/*/bed.json", "present", format_provenance(tree, "bed", ["s1"])]
    assert rows[5] == ["loop", "loop/*.json", "2 file(s)", NOT_APPLICABLE]
    rows = prose.experiments_overview(ResultsTree(tmp_path / "none"), {})
    assert rows[5] == ["loop", "loop/*.json", MISSING, NOT_APPLICABLE]
    assert [r[2] for r in rows] == [MISSING] * 6


def test_loop_table(tmp_path):
    assert prose.loop_table(ResultsTree(tmp_path)) is None
    write_json(tmp_path, "loop/a.json", {"effect": "offset", "rmse_before": 5.0213, "rmse_after": 1.25,
                                         "r2_before": -1.4, "r2_after": 0.82, "n_points": 60.4,
                                         "y_column": "resistance_kN"})
    write_json(tmp_path, "loop/b.json", {"effect": "scale", "rmse_before": 0.4, "y_column": "stress_MPa"})
    headers, rows = prose.loop_table(ResultsTree(tmp_path))
    assert headers == ("file", "experiment", "effect", "mechanism", "model switch", "rmse before", "rmse after",
                       "R² before", "R² after", "points")
    assert rows[0] == ["a.json", "not given (no --experiment)", "offset", "not named (no --experiment)",
                       NOT_APPLICABLE, "5.021 (resistance_kN)", "1.25 (resistance_kN)", "-1.4", "0.82", "60"]
    assert rows[1][5:] == ["0.4 (stress_MPa)", MISSING, MISSING, MISSING, MISSING], "no unit after a missing value"
    write_json(tmp_path, "loop/c.json", {"rmse_before": 2.0})
    rows = prose.loop_table(ResultsTree(tmp_path))[1]
    assert rows[2][5] == "2", "no y column: no unit"


def loop_rate_tree(tmp_path, loop_speed, study_speed, baseline="resistance/seed1-push0.02/series.csv"):
    write_json(tmp_path, "loop/resistance.json", {"baseline": baseline})
    if loop_speed is not None:
        write_json(tmp_path, "resistance/seed1-push0.02/summary.json", {"push_speed_m_s": loop_speed})
    if study_speed is not None:
        write_json(tmp_path, f"resistance/{prose.STUDY_RESISTANCE_RUN}/summary.json", {"push_speed_m_s": study_speed})
    return ResultsTree(tmp_path)


def test_loop_rate_sentence(tmp_path):
    assert prose.STUDY_RESISTANCE_RUN == "seed1"
    text = prose.loop_rate_sentence(loop_rate_tree(tmp_path, 0.02, 0.001))
    assert text == ("The resistance loop's baseline (resistance/seed1-push0.02) and candidates push at 20 mm/s, a "
                    "screening rate; the study's resistance (resistance/seed1) at 1 mm/s. Its rmse before and after "
                    "are at the screening rate: a mechanism it finds is a candidate for the study's push, not a "
                    "measured improvement of it (section 2: push rate).")
    assert prose.loop_rate_sentence(loop_rate_tree(tmp_path / "a", 0.001, 0.001)) is None
    assert prose.loop_rate_sentence(loop_rate_tree(tmp_path / "b", None, 0.001)) is None
    assert prose.loop_rate_sentence(loop_rate_tree(tmp_path / "c", 0.02, None)) is None
    assert prose.loop_rate_sentence(loop_rate_tree(tmp_path / "d", 0.02, 0.001, baseline=7)) is None
    assert prose.loop_rate_sentence(ResultsTree(tmp_path / "e")) is None


# =============================================================================
# prose.py: the paragraphs
# =============================================================================
def speed_seeds_summary():
    by, trend = {}, {}
    for v, (f, a, c) in {"80": (40.0, 0.5, 1000.0), "120": (45.0, 0.75, 1100.0), "160": (50.0, 1.0, 1200.0)}.items():
        by[v] = {"n": 3, "peak_frequency_hz": {"median": f, "mean": f + 1, "sd": 2.0},
                 "peak_acceleration_g": {"median": a, "mean": a, "sd": None},
                 "centroid_frequency_hz": {"median": c, "mean": c, "sd": 50.0}}
    for k, (b, se, p, rises) in {"peak_frequency_hz": (0.125, 0.0123, 0.0312, True),
                                 "peak_acceleration_g": (-0.00625, 0.001, 0.5, False),
                                 "centroid_frequency_hz": (2.5, 0.5, 0.001, True)}.items():
        trend[k] = {"slope_per_kmh": b, "slope_stderr_per_kmh": se, "p_value": p, "rises": rises}
    return {"by_speed_kmh": by, "trend_with_speed": trend}


def test_speed_ensemble_paragraph(tmp_path):
    summary = speed_seeds_summary()
    summary["by_speed_kmh"]["120"]["n"] = 2
    # keys in a non-numeric order: sorted by speed
    summary["by_speed_kmh"] = {k: summary["by_speed_kmh"][k] for k in ("160", "80", "120")}
    write_json(tmp_path, "speed_seeds/summary.json", summary)
    text = prose.speed_ensemble_paragraph(ResultsTree(tmp_path))
    assert text == (
        "3/2/3 runs at 80 / 120 / 160 km/h (packings: seeds of the 16 cm bed; SYNTHESIZED loads). Median spectrum "
        "peak 40 / 45 / 50 Hz (mean ± SD 41 ± 2 / 46 ± 2 / 51 ± 2 Hz); peak acceleration 0.50 / 0.75 / 1.00 g; "
        "centroid 1000 ± 50 / 1100 ± 50 / 1200 ± 50 Hz. Slopes over all runs: peak frequency +0.125 ± 0.012 Hz per "
        "km/h (p = 0.031; rises beyond the scatter); peak acceleration -0.00625 ± 0.001 g per km/h (p = 0.5; no rise "
        "beyond the scatter); centroid +2.5 ± 0.5 Hz per km/h (p = 0.001; rises beyond the scatter). The paper "
        f"(§3.4, conclusion 3): peak frequency {pv('speed.freq_80'):g} / {pv('speed.freq_120'):g} / "
        f"{pv('speed.freq_160'):g} Hz and amplitude {pv('speed.amp_80'):g} / {pv('speed.amp_120'):g} / "
        f"{pv('speed.amp_160'):g} g, both rising with speed (one figure per speed, no spread given).")


@pytest.mark.parametrize("damage", ["no file", "no trend", "a speed without n", "bad speed key", "slope not a dict"])
def test_speed_ensemble_paragraph_missing(tmp_path, damage):
    summary = speed_seeds_summary()
    if damage == "no trend":
        del summary["trend_with_speed"]
    elif damage == "a speed without n":
        del summary["by_speed_kmh"]["120"]["n"]
    elif damage == "bad speed key":
        summary["by_speed_kmh"]["fast"] = summary["by_speed_kmh"]["80"]
    elif damage == "slope not a dict":
        summary["trend_with_speed"]["peak_frequency_hz"] = 1.0
    if damage != "no file":
        write_json(tmp_path, "speed_seeds/summary.json", summary)
    assert prose.speed_ensemble_paragraph(ResultsTree(tmp_path)) == (
        "The speed study over several packings: missing (make speed-seeds: the three speeds on seeds 2 and 3 besides "
        "make speed's seed 1; not part of make study).")


def rate_seeds(equivalent=False, p=0.64):
    data = {"pairs": [{"level_difference": 0.05}, {"level_difference": -0.0125}], "level_difference_ci": [-0.36, 0.4],
            "level_difference_mean": 0.01875, "tolerance": 0.02, "confidence": 0.95,
            "equivalent_within_tolerance": equivalent}
    if p is not None:
        data["p_no_rate_effect"] = p
    return data


def test_rate_paragraph_over_packings(tmp_path):
    write_json(tmp_path, "resistance/rate_seeds.json", rate_seeds())
    write_json(tmp_path, "resistance/seed1/summary.json", {"push_speed_m_s": 0.001})
    tree = ResultsTree(tmp_path)
    assert prose.rate_paragraph(tree) == (
        "2 packings, each pushed at both rates. Level of the faster push over 0.5-6 mm against the slower: "
        "+5.0 / -1.2 %; mean +1.9 %, 95 % interval -36 … +40 %, p = 0.64 for no rate effect: not shown equivalent "
        "within ±2 % (the interval must lie inside it). " + prose._study_rate_sentence(tree))
    assert prose._study_rate_sentence(tree) == (
        f"make study pushes at the paper's {pv('setup.push_speed'):g} mm/s (§2.2; results/resistance/seed1/summary.json: "
        "push_speed_m_s); the closed loop screens its candidates faster.")
    write_json(tmp_path, "resistance/rate_seeds.json", rate_seeds(equivalent=True, p=None))
    text = prose.rate_paragraph(ResultsTree(tmp_path))
    assert "95 % interval -36 … +40 %: equivalent within ±2 %. make study pushes" in text


def test_rate_paragraph_without_the_packings_test(tmp_path):
    write_json(tmp_path, "resistance/rate_check.json", {"level_difference": 0.125, "relative_difference": 0.16,
                                                        "mean_fast_kN": 4.5, "mean_slow_kN": 4.0})
    write_json(tmp_path, "resistance/rate_seeds.json", {"pairs": "none"})
    tree = ResultsTree(tmp_path)
    pair = prose._rate_pair_sentence(tree)
    assert pair == ("Seed 1, 0.02 m/s against 1 mm/s over 0.5-6 mm (results/resistance/rate_check.json): level 4.50 "
                    "against 4.00 kN (+12.5 %; 16 % point by point). One packing cannot tell a rate effect from another "
                    "path of the same chaotic push (yade_scripts/resistance.py's docstring: same-rate pushes differ up "
                    "to 6 %).")
    assert prose.rate_paragraph(tree) == (
        f"{pair} The push-rate test over packings: missing (make resistance-rate-seeds: seeds 2 and 3 pushed at 0.02 "
        "m/s and at 1 mm/s, ~1 h 10 min on 2 cores after make study; not part of it). The study's push rate: missing "
        "(results/resistance/seed1/summary.json: push_speed_m_s).")


def test_rate_sentences_missing_and_another_rate(tmp_path):
    write_json(tmp_path, "resistance/rate_check.json", {"level_difference": "x"})
    write_json(tmp_path, "resistance/seed1/summary.json", {"push_speed_m_s": 0.02})
    tree = ResultsTree(tmp_path)
    assert prose._rate_pair_sentence(tree) == "Seed 1 at 0.02 m/s against 1 mm/s: missing (make resistance-rate)."
    assert prose._rate_pair_sentence(ResultsTree(tmp_path / "none")) == \
        "Seed 1 at 0.02 m/s against 1 mm/s: missing (make resistance-rate)."
    assert prose._study_rate_sentence(tree) == (
        "make study's resistance pushed at 20 mm/s, not the paper's 1 mm/s (§2.2; results/resistance/seed1/summary.json: "
        "push_speed_m_s).")


def test_v_formats_a_measure_or_says_missing():
    assert prose._v(None) == MISSING and prose._v(Measure()) == MISSING
    assert prose._v(Measure(value=1.23456)) == "1.23"
    assert prose._v(Measure(value=1.23456), digits=4) == "1.235"
    assert prose._v(Measure(value=1.23456), scale=10.0) == "12.3"


def test_doubtful_paragraphs_state_the_papers_numbers_worked_out(tmp_path):
    out = prose.doubtful_paragraphs(ResultsTree(tmp_path), all_missing(), {})
    assert len(out) == 4
    disp, stress, velocity, correlation = out
    # 1. the ballast's elastic shortening sigma h / E for E from the stated modulus range
    sigma_mpa, h = pv("setup.contact_stress") / 1000, pv("setup.ballast_thickness")
    e_lo, e_hi = prose.BALLAST_LAYER_MODULUS_MPA
    assert f"σh/E = {1000 * sigma_mpa * h / e_hi:.1f}-{1000 * sigma_mpa * h / e_lo:.1f} mm" in disp
    assert f"modulus of {e_lo:g}-{e_hi:g} MPa" in disp and f"A {h:g} m ballast layer" in disp
    assert "dynamic displacements of " + "/".join(f"{pv(f'disp.{cm}.ballast'):g}" for cm in THICKNESSES_CM) + \
        " cm in the ballast" in disp
    assert "/".join(f"{pv(f'disp.{cm}.asphalt'):g}" for cm in THICKNESSES_CM) + " cm in the asphalt layer" in disp
    assert "/".join(f"{pv(f'disp.{cm}.subgrade'):g}" for cm in THICKNESSES_CM) + " cm in the subgrade" in disp
    assert f"2F0 = {pv('setup.eq2_peak'):g} kN, i.e. {pv('setup.contact_stress'):g} kPa under a " \
           f"{pv('setup.contact_width'):g} m wide sleeper" in disp
    assert f"({pv('disp.16.asphalt'):g} → {pv('disp.24.asphalt'):g} cm)" in disp
    assert disp.endswith(" Ours: the thickness results are missing.")
    # 2. the subgrade stress against the ballast's, and the width the whole load would need
    sub = [pv(f"stress.{cm}.subgrade") for cm in THICKNESSES_CM]
    bal = [pv(f"stress.{cm}.ballast") for cm in THICKNESSES_CM]
    ratios = [s / b for s, b in zip(sub, bal)]
    width_cm = 100 * pv("setup.contact_force") / (1000 * max(sub))
    assert f"peaks are {'/'.join(f'{s:g}' for s in sub)} MPa against {'/'.join(f'{b:g}' for b in bal)} MPa in the " \
           f"ballast ({min(ratios):.1f}-{max(ratios):.1f} times) and {sigma_mpa:.2f} MPa under the sleeper" in stress
    assert f"a local {max(sub):g} MPa in the subgrade would need the whole {pv('setup.contact_force'):g} kN to pass " \
           f"through about {width_cm:.0f} cm of width" in stress
    assert stress.endswith(" Ours: the thickness results are missing.")
    # 3. Table 4: 2A against the quoted peaks, the attenuations, the drift A/f
    two_a = [2 * pv(f"table4.A_{x}") for x in ("ballast", "asphalt", "subgrade")]
    peaks = [pv(f"velocity.peak_{x}") for x in ("ballast", "asphalt", "subgrade")]
    assert f"2A = {two_a[0]:.2f}/{two_a[1]:.2f}/{two_a[2]:.2f} m/s" in velocity
    assert f"peaks of {peaks[0]:g}/{peaks[1]:g}/{peaks[2]:g} m/s ({peaks[0] / two_a[0]:.2f}/{peaks[1] / two_a[1]:.2f}/" \
           f"{peaks[2] / two_a[2]:.2f} times)" in velocity
    att = [100 * (1 - two_a[1] / two_a[0]), 100 * (1 - two_a[2] / two_a[1])]
    assert f"attenuate by {att[0]:.1f} % and {att[1]:.1f} %, not {pv('velocity.atten_ballast_asphalt'):g} % and " \
           f"{pv('velocity.atten_asphalt_subgrade'):g} %" in velocity
    assert f"the printed peaks give {100 * (1 - peaks[1] / peaks[0]):.1f} % and " \
           f"{100 * (1 - peaks[2] / peaks[1]):.1f} %" in velocity
    drift = 100 * pv("table4.A_sleeper") / pv("table4.f_sleeper")
    assert f"A/f = {pv('table4.A_sleeper'):g}/{pv('table4.f_sleeper'):g} = {drift:.2f} cm per cycle " \
           f"({3 * drift:.1f} cm over the three cycles)" in velocity
    assert f"({pv('table4.f_sleeper'):g} → {pv('table4.f_subgrade'):g} Hz) are below the load's " \
           f"{pv('setup.eq2_f'):g} Hz" in velocity
    assert velocity.endswith(" Ours: the thickness results are missing.")
    # 4. the correlation of the two Eq. 1 fits over 0-4 and 0-6 mm, and where it falls to the paper's figure
    target = pv("resistance.correlation")
    assert f"Pearson r is {fits_agreement(4.0)['pearson_r']:.3f} over 0-4 mm and " \
           f"{fits_agreement(6.0)['pearson_r']:.3f} over 0-6 mm" in correlation
    from analysis.report.derived import y_max_for_correlation
    y_r = y_max_for_correlation(target)
    assert f"stops near y = {fmt(y_r, 2)} mm (r² = {target:g} near y = " \
           f"{fmt(y_max_for_correlation(target, squared=True), 2)} mm)" in correlation
    at = fits_agreement(math.floor(y_r * 10 + 1e-9) / 10)
    assert at["pearson_r"] >= target, "the last 0.1 mm end before the crossing"
    assert f"(R² = {fmt(at['r2'], 2)}, rmse {at['rmse_kN']:.2f} kN; the two differ by " \
           f"{at['max_abs_difference_kN']:.2f} kN at most, " \
           f"{abs(pv('resistance.Q0_meas') - pv('resistance.Q0_sim')):.2f} kN at y = 0 from Q0 alone)" in correlation
    assert correlation.endswith(" Ours: the resistance results are missing.")


def test_doubtful_paragraphs_insert_our_numbers(tmp_path):
    tree = run_tree(tmp_path, "thickness", ["t16cm"])
    run_tree(tmp_path, "resistance", ["seed1"])
    ours = all_missing()
    for i, cm in enumerate(THICKNESSES_CM):
        for j, x in enumerate(("ballast", "asphalt", "subgrade")):
            ours[f"disp.{cm}.{x}"] = Measure(value=1.0 + i + 0.1 * j, experiment="thickness", runs=("t16cm",))
            ours[f"stress.{cm}.{x}"] = Measure(value=0.2 + 0.01 * i + 0.1 * j, experiment="thickness", runs=("t16cm",))
    ours["table4.A_sleeper"] = Measure(value=0.0123, runs=("t16cm",))
    ours["table4.f_sleeper"] = Measure(value=11.19)
    ours["table4.r2_sleeper"] = Measure(value=0.4486)
    ours["derived.sleeper_drift_per_cycle"] = Measure(value=0.6)
    ours["resistance.correlation"] = Measure(value=0.91234, experiment="resistance", runs=("seed1",))
    extras = {"thickness_sleeper_disp_cm": {"16": Measure(value=1.9556)}, "sleeper_velocity_range": (-0.25, 0.0),
              "resistance_overlap": (0.5, 4.0), "resistance_r2_vs_measured": Measure(value=-3.3339),
              "resistance_rmse_vs_measured": Measure(value=6.5974)}
    disp, stress, velocity, correlation = prose.doubtful_paragraphs(tree, ours, extras)
    prov16 = format_provenance(tree, "thickness", ("t16cm",))
    assert f" Ours ({prov16}): at 16 cm the sleeper moves down by up to 1.96 cm, the ballast 2 cm, the asphalt layer " \
           "2.1 cm and the subgrade 2.2 cm (8 cm: ballast 1 cm; 24 cm: 3 cm)." in disp
    assert f" Ours ({prov16} and the 8/24 cm runs): ballast 0.2/0.21/0.22 MPa, asphalt 0.3/0.31/0.32 MPa, subgrade " \
           "0.4/0.41/0.42 MPa (peak compressive stress" in stress
    assert velocity.endswith(f" Ours ({prov16}): the 16 cm sleeper velocity ranges from -0.25 to 0 m/s (it does not "
                             "change sign); our Table 4 fit gives A = 0.0123 m/s, f = 11.2 Hz, R² = 0.449; the "
                             "sleeper's net settlement is 0.6 cm per cycle.")
    prov_r = format_provenance(tree, "resistance", ("seed1",))
    assert correlation.endswith(f" Ours ({prov_r}): Pearson r = 0.912 against the in-situ curve over 0.5-4 mm, "
                                "R² = -3.33, rmse 6.6 kN.")
    # a velocity that changes sign, without our fit: the runs of the drift
    ours["table4.A_sleeper"] = Measure()
    ours["derived.sleeper_drift_per_cycle"] = Measure(value=0.6, runs=("t16cm",))
    extras["sleeper_velocity_range"] = (-0.25, 0.125)
    velocity = prose.doubtful_paragraphs(tree, ours, extras)[2]
    assert f" Ours ({prov16}): the 16 cm sleeper velocity ranges from -0.25 to 0.125 m/s (it changes sign); our " \
           "Table 4 fit gives A = missing m/s" in velocity
    # one stress missing: no sentence of ours on stress
    ours["stress.24.subgrade"] = Measure()
    assert prose.doubtful_paragraphs(tree, ours, extras)[1].endswith(" Ours: the thickness results are missing.")
    # our fit without the velocity range
    ours["table4.A_sleeper"] = Measure(value=0.05, runs=("t16cm",))
    del extras["sleeper_velocity_range"]
    velocity = prose.doubtful_paragraphs(tree, ours, extras)[2]
    assert f" Ours ({prov16}): our Table 4 fit gives A = 0.05 m/s" in velocity and "ranges from" not in velocity


# =============================================================================
# render.py: the document, Markdown, HTML, the files and the command line
# =============================================================================
def small_tree(tmp_path):
    """A results tree with a speed summary (two speeds' load kinds), one loop record and one unreadable file."""
    root = tmp_path / "results"
    write_json(root, "speed/summary.json", {"by_speed_kmh": {
        "80": {"peak_frequency_hz": 412.5, "peak_acceleration_g": 3.12, "load_data_kind": "synthesized", "run": "v80kmh"},
        "120": {"peak_frequency_hz": 655.0, "run": "v120kmh"}}})
    write_json(root, "loop/a.json", {"effect": "offset", "rmse_before": 5.0})
    (root / "thickness").mkdir()
    (root / "thickness" / "summary.json").write_text("{broken")
    return root


def blocks_by_kind(blocks, kind):
    return [b for b in blocks if b[0] == kind]


def test_build_document_refuses_a_missing_results_folder(tmp_path):
    with pytest.raises(AnalysisInputError, match="no such results folder") as err:
        render.build_document(str(tmp_path / "nope"))
    assert str(tmp_path / "nope") in str(err.value) and "--results" in str(err.value)


def test_build_document_blocks_in_order(tmp_path):
    root = small_tree(tmp_path)
    blocks, info = render.build_document(str(root), with_figures=False)
    assert blocks[0] == ("h1", "Asphalt graded gravel under a ballasted track: the paper's numbers and ours")
    assert blocks[1] == ("h2", "Status: does our study reproduce the paper?")
    assert blocks[2][0] == "table" and blocks[2][1] == STATUS_HEADERS
    assert blocks[3][0] == "p" and blocks[3][1].endswith(
        "README.md's status table applies the same rule to the study's results, with the reason for each status.")
    assert blocks[4][0] == "warn"
    assert blocks[4][1].endswith("load_data_kind recorded by our runs: 80 km/h: synthesized, 120 km/h: missing.")
    assert blocks[5][0] == "p" and "the results folder results/ (given as --results, outside the repository)" in \
        blocks[5][1]
    h2 = [b[1] for b in blocks_by_kind(blocks, "h2")]
    assert h2 == ["Status: does our study reproduce the paper?", "1. Results present",
                  "2. Every number the paper reports, and ours",
                  "3. Closed loop: residual diagnosis of measured vs simulated (results/loop/)",
                  "4. Paper figures that look physically doubtful", "5. Figures", "6. How the paper was read",
                  "Warnings"]
    assert not blocks_by_kind(blocks, "figure"), "no figures asked for"
    i = blocks.index(("h2", "1. Results present"))
    assert blocks[i + 1] == ("table", ("experiment", "file", "status", "runs (resolution · seed · YADE · wall time)"),
                             prose.experiments_overview(ResultsTree(str(root)), {"speed_runs": ["v80kmh", "v120kmh"]}))
    # the comparison tables, each under its anchored h3
    tables = prose.comparison_tables(ResultsTree(str(root)), render.collect_ours(ResultsTree(str(root)))[0])
    for title, rows, anchor in tables:
        j = blocks.index(("h3", title, anchor))
        assert blocks[j + 1] == ("table", prose.HEADERS, rows)
    # the loop's table, with its explanation
    i = blocks.index(("h2", "3. Closed loop: residual diagnosis of measured vs simulated (results/loop/)"))
    assert blocks[i + 1][0] == "p" and blocks[i + 1][1].startswith("A row marked \"model rerun\"")
    assert blocks[i + 2] == ("table", *prose.loop_table(ResultsTree(str(root))))
    assert blocks[i + 3][0] == "h2", "no rate sentence without a resistance loop"
    # the readings and the warnings
    assert blocks[-4] == ("h2", "6. How the paper was read") and blocks[-3] == ("ul", list(prose.READINGS))
    assert blocks[-2] == ("h2", "Warnings")
    assert blocks[-1][0] == "ul" and len(blocks[-1][1]) == 1 and blocks[-1][1][0].startswith(
        "thickness/summary.json: unreadable")
    # the speed paragraphs
    i = blocks.index(("h3", "Train speed over packings (make speed-seeds, results/speed_seeds/)"))
    assert blocks[i + 1] == ("p", prose.speed_ensemble_paragraph(ResultsTree(str(root))))
    assert blocks[i + 2] == ("h3", "Push rate of the resistance test over packings (make resistance-rate, make "
                                   "resistance-rate-seeds)")
    assert blocks[i + 3] == ("p", prose.rate_paragraph(ResultsTree(str(root))))
    # the outcome
    assert info["figures"] == 0 and info["warnings"] == blocks[-1][1]
    assert info["rows"]["speed.freq_80"]["ours"] == "412.5"
    assert info["rows"]["speed.freq_80"]["quantity"].startswith(PAPER["speed.freq_80"]["quantity"])
    assert set(info["rows"]) == set(PAPER) | set(TRENDS) | set(derived_values())
    assert "speed.freq_80" not in info["missing"] and "speed.freq_160" in info["missing"]
    assert "setup.contact_width" not in info["missing"], "not recorded is not missing"
    assert all(k in PAPER or k.startswith("derived.") for k in info["missing"])
    assert info["missing"] == sorted(info["missing"])
    assert set(info["status"]) == {"specimen", "resistance", "velocity", "displacement", "stress", "speed"}


def test_build_document_of_an_empty_tree(tmp_path):
    blocks, info = render.build_document(str(tmp_path), with_figures=False)
    assert blocks[4][1].endswith("load_data_kind recorded by our runs: the speed results are missing.")
    i = blocks.index(("h2", "3. Closed loop: residual diagnosis of measured vs simulated (results/loop/)"))
    assert blocks[i + 1] == ("p", "Closed-loop results: missing (no results/loop/*.json; make them with "
                                  "/usr/bin/python3 -m analysis residual ... --experiment E --json "
                                  "results/loop/NAME.json).")
    assert blocks[-1] == ("ul", list(prose.READINGS)), "no warnings heading without warnings"
    assert info["warnings"] == []
    i = blocks.index(("h2", "4. Paper figures that look physically doubtful"))
    assert [b[1] for b in blocks[i + 1:i + 5]] == prose.doubtful_paragraphs(
        ResultsTree(str(tmp_path)), render.collect_ours(ResultsTree(str(tmp_path)))[0], {})


def test_build_document_says_the_loops_rate(tmp_path):
    loop_rate_tree(tmp_path, 0.02, 0.001)
    blocks, _ = render.build_document(str(tmp_path), with_figures=False)
    i = blocks.index(("h2", "3. Closed loop: residual diagnosis of measured vs simulated (results/loop/)"))
    assert blocks[i + 3] == ("p", prose.loop_rate_sentence(ResultsTree(str(tmp_path))))


def test_build_document_with_figures_counts_and_places_them(tmp_path, monkeypatch):
    fig = Figure(caption="c", png=b"\x89PNG", source="s")
    monkeypatch.setattr(render, "headline_figures", lambda tree, ours, extras: ([fig, fig], ["a headline note"]))
    monkeypatch.setattr(render, "run_figures", lambda tree, extras: [fig])
    monkeypatch.setattr(render, "comparison_figures", lambda tree, ours, extras: ([fig, fig, fig], ["a note"]))
    blocks, info = render.build_document(str(tmp_path))
    assert info["figures"] == 6
    i = blocks.index(("h2", "Headline figures: ours against the paper"))
    assert blocks[i + 1:i + 4] == [("figure", fig, "headline"), ("figure", fig, "headline"), ("ul", ["a headline note"])]
    assert blocks[i + 4] == ("h2", "1. Results present")
    i = blocks.index(("h2", "5. Figures"))
    assert blocks[i + 1:i + 6] == [("figure", fig)] * 4 + [("ul", ["a note"])]
    monkeypatch.setattr(render, "run_figures", lambda tree, extras: [])
    monkeypatch.setattr(render, "headline_figures", lambda tree, ours, extras: ([], []))
    monkeypatch.setattr(render, "comparison_figures", lambda tree, ours, extras: ([], []))
    blocks, info = render.build_document(str(tmp_path))
    i = blocks.index(("h2", "5. Figures"))
    assert blocks[i + 1] == ("p", "Figures of the runs: missing.") and blocks[i + 2][0] == "h2"
    i = blocks.index(("h2", "Headline figures: ours against the paper"))
    assert blocks[i + 1] == ("h2", "1. Results present"), "no empty list of notes"
    assert info["figures"] == 0


def test_shown_path_inside_and_outside_the_repository(tmp_path):
    assert render.shown_path(os.path.join(ROOT, "results")) == "results"
    assert render.shown_path(os.path.join(ROOT, "tests", "fixtures")) == os.path.join("tests", "fixtures")
    assert render.shown_path(str(tmp_path / "mine")) == "mine/ (given as --results, outside the repository)"
    assert render.shown_path(str(tmp_path / "mine") + os.sep) == "mine/ (given as --results, outside the repository)"
    # a sibling folder whose name starts with the repository's is outside it
    assert render.shown_path(os.path.dirname(ROOT)).endswith("(given as --results, outside the repository)")
    assert render.shown_path(ROOT + "-other").startswith(os.path.basename(ROOT) + "-other/ (given")


def demo_blocks():
    fig = Figure(caption="a <b> curve", png=b"\x89PNG-bytes", source="thickness/t16cm/track.png")
    return [("h1", "Title & more"), ("h2", "Part"), ("h3", "Sub", "sub-anchor"), ("h3", "Plain"), ("p", "a < b"),
            ("warn", "careful"), ("ul", ["one", 2]),
            ("table", ("id", "x"), [["r.1", "a|b\nc"], ["r.2", MISSING], ["r.3", NOT_RECORDED], ["r.4", "partly"]]),
            ("table", ("experiment", "status"), [["e", "reproduced"], ["f", "not"]]),
            ("figure", fig), ("figure", fig, "headline")]


def test_render_markdown_of_each_block():
    md = render.render_markdown(demo_blocks())
    assert md == "\n".join([
        "# Title & more\n", "## Part\n", '### Sub<a id="sub-anchor"></a>\n', "### Plain\n", "a < b\n",
        "> **careful**\n", "- one\n- 2\n",
        "| id | x |\n|---|---|\n| r.1 | a\\|b c |\n| r.2 | missing |\n| r.3 | not recorded |\n| r.4 | partly |\n",
        "| experiment | status |\n|---|---|\n| e | reproduced |\n| f | not |\n",
        "**Figure 1.** a <b> curve (source: thickness/t16cm/track.png; embedded in index.html)\n",
        "**Figure 2.** a <b> curve (source: thickness/t16cm/track.png; embedded in index.html)\n"])
    assert render._md_cell(3) == "3" and render._md_cell("a|b|c") == "a\\|b\\|c"


def test_render_html_of_each_block():
    page = render.render_html(demo_blocks())
    assert page.startswith("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n"
                           "<title>Title &amp; more</title>\n<style>")
    assert page.endswith("</body></html>\n")
    assert "<h1>Title &amp; more</h1>\n<h2>Part</h2>\n<h3 id=\"sub-anchor\">Sub</h3>\n<h3>Plain</h3>\n" in page
    assert "<p>a &lt; b</p>\n<p class=\"warn\">careful</p>\n<ul><li>one</li><li>2</li></ul>\n" in page
    assert ("<table><thead><tr><th>id</th><th>x</th></tr></thead><tbody>"
            "<tr id=\"row-r.1\"><td>r.1</td><td>a|b\nc</td></tr>"
            "<tr id=\"row-r.2\"><td>r.2</td><td class=\"missing\">missing</td></tr>"
            "<tr id=\"row-r.3\"><td>r.3</td><td class=\"missing\">not recorded</td></tr>"
            "<tr id=\"row-r.4\"><td>r.4</td><td class=\"status-partly\">partly</td></tr></tbody></table>") in page
    # a table whose first column is not "id": rows without ids
    assert ("<tbody><tr><td>e</td><td class=\"status-reproduced\">reproduced</td></tr>"
            "<tr><td>f</td><td class=\"status-not\">not</td></tr></tbody>") in page
    data = base64.b64encode(b"\x89PNG-bytes").decode("ascii")
    assert (f"<figure><img alt=\"Figure 1\" src=\"data:image/png;base64,{data}\"><figcaption><b>Figure 1.</b> "
            "a &lt;b&gt; curve <i>(source: thickness/t16cm/track.png)</i></figcaption></figure>") in page
    assert f"<figure class=\"headline\"><img alt=\"Figure 2\" src=\"data:image/png;base64,{data}\">" in page
    assert "<title>report</title>" in render.render_html([("p", "no title")])
    assert render.STATUSES == ("reproduced", "partly", "not")


def test_write_text_writes_utf8(tmp_path):
    path = tmp_path / "summary.md"
    render.write_text(str(path), "σ ± Δ → ²\n")
    assert path.read_bytes() == "σ ± Δ → ²\n".encode("utf-8")


def test_build_report_writes_both_files_and_says_what_it_holds(tmp_path, monkeypatch):
    monkeypatch.setattr(render, "headline_figures", lambda tree, ours, extras: ([], []))
    monkeypatch.setattr(render, "run_figures", lambda tree, extras: [])
    monkeypatch.setattr(render, "comparison_figures", lambda tree, ours, extras: ([], []))
    root = small_tree(tmp_path)
    out = tmp_path / "out"
    result = render.build_report(str(root), str(out))
    blocks, info = render.build_document(str(root))
    assert result == {"index_html": str(out / "index.html"), "summary_md": str(out / "summary.md"),
                      "rows": len(info["rows"]), "missing": info["missing"], "figures": 0,
                      "warnings": info["warnings"], "status": info["status"]}
    md = (out / "summary.md").read_text(encoding="utf-8")
    page = (out / "index.html").read_text(encoding="utf-8")
    strip = [line for line in md.splitlines() if not line.startswith("Generated ")]
    assert strip == [line for line in render.render_markdown(blocks).splitlines() if not line.startswith("Generated ")]
    assert page.count("<table>") == sum(1 for b in blocks if b[0] == "table")


def test_the_command_line_defaults_and_outcome(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(render, "headline_figures", lambda tree, ours, extras: ([], []))
    monkeypatch.setattr(render, "run_figures", lambda tree, extras: [])
    monkeypatch.setattr(render, "comparison_figures", lambda tree, ours, extras: ([], []))
    monkeypatch.chdir(tmp_path)
    # without --results: ./results, which is not there
    assert render.main([]) == 2
    assert capsys.readouterr().err == ("error: results: no such results folder (give --results the folder that holds "
                                       "specimen/, resistance/, thickness/, speed/ ...)\n")
    small_tree(tmp_path)
    assert render.main([]) == 0, "./results into ./report"
    assert (tmp_path / "report" / "index.html").exists() and (tmp_path / "report" / "summary.md").exists()
    out = capsys.readouterr().out
    assert "index_html: report/index.html" in out and not out.startswith("{")
    assert render.main(["--out", "r2", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["summary_md"] == os.path.join("r2", "summary.md") and result["figures"] == 0


def test_the_command_line_reports_a_write_error(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(render, "headline_figures", lambda tree, ours, extras: ([], []))
    monkeypatch.setattr(render, "run_figures", lambda tree, extras: [])
    monkeypatch.setattr(render, "comparison_figures", lambda tree, ours, extras: ([], []))
    (tmp_path / "a_file").write_text("x")
    root = small_tree(tmp_path)
    assert render.main(["--results", str(root), "--out", str(tmp_path / "a_file" / "report")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "a_file" in err and err.count("\n") == 1


def test_register_cli_adds_report_with_the_same_options(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(render, "headline_figures", lambda tree, ours, extras: ([], []))
    monkeypatch.setattr(render, "run_figures", lambda tree, extras: [])
    monkeypatch.setattr(render, "comparison_figures", lambda tree, ours, extras: ([], []))
    parser = argparse.ArgumentParser()
    sub = parser.add_subparsers(dest="command")
    cmd = render.register_cli(sub)
    assert cmd is sub.choices["report"]
    args = parser.parse_args(["report"])
    assert (args.results, args.out, args.json, args.func) == ("results", "report", False, render._cli)
    root = small_tree(tmp_path)
    args = parser.parse_args(["report", "--results", str(root), "--out", str(tmp_path / "o"), "--json"])
    assert args.func(args) == 0
    assert json.loads(capsys.readouterr().out)["index_html"] == str(tmp_path / "o" / "index.html")


def test_a_wrong_option_is_refused_with_the_commands_usage(capsys):
    with pytest.raises(SystemExit) as stop:
        render.main(["--no-such-option"])
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("usage: python3 -m analysis.report ") and "--no-such-option" in err


def test_build_document_banner_and_how_to_read_the_tables(tmp_path):
    blocks, _ = render.build_document(str(small_tree(tmp_path)), with_figures=False)
    assert blocks[4] == ("warn", "The speed-study load files (§3.4; loads/data/vertical_load_80kmh.txt, _120kmh, "
                                 "_160kmh) are SYNTHESIZED stand-ins made by loads.synth, not measured data: the paper's "
                                 "\"vertical load data.txt\" is not published. load_data_kind recorded by our runs: "
                                 "80 km/h: synthesized, 120 km/h: missing.")
    i = blocks.index(("h2", "2. Every number the paper reports, and ours"))
    assert blocks[i + 1] == ("p", "Δ = ours - paper in the row's unit; Δ % relative to the paper's value. Trend rows "
                                  "give the paper's claim with its own numbers and whether ours show the same trend.")


def test_build_document_stamps_the_time_in_utc(tmp_path, monkeypatch):
    import datetime
    import re
    import time

    monkeypatch.setenv("TZ", "Etc/GMT+11")         # 11 h behind UTC: a local stamp would differ
    time.tzset()
    try:
        before = datetime.datetime.now(datetime.timezone.utc)
        blocks, _ = render.build_document(str(tmp_path), with_figures=False)
        after = datetime.datetime.now(datetime.timezone.utc)
    finally:
        monkeypatch.delenv("TZ")
        time.tzset()
    text = blocks[5][1]
    stamp = re.match(r"Generated (\d{4}-\d\d-\d\d \d\d:\d\d) UTC by analysis/report/ from the results folder ", text)
    assert stamp, text[:80]
    assert stamp.group(1) in {before.strftime("%Y-%m-%d %H:%M"), after.strftime("%Y-%m-%d %H:%M")}


def test_build_document_gives_the_figures_the_tree_measures_and_extras(tmp_path, monkeypatch):
    seen = {}

    def record(name, result):
        def fake(tree, *args):
            seen[name] = (tree, *args)
            return result
        return fake

    fig = Figure(caption="c", png=b"\x89PNG", source="s")
    monkeypatch.setattr(render, "headline_figures", record("headline", ([fig], [])))
    monkeypatch.setattr(render, "run_figures", record("run", [fig, fig]))
    monkeypatch.setattr(render, "comparison_figures", record("comparison", ([fig], [])))
    root = small_tree(tmp_path)
    _, info = render.build_document(str(root))
    assert info["figures"] == 4
    ours, extras = render.collect_ours(ResultsTree(str(root)))
    for name in ("headline", "comparison"):
        tree, got_ours, got_extras = seen[name]
        assert isinstance(tree, ResultsTree) and tree.root == str(root)
        assert got_ours == ours and got_extras == extras, name
    tree, got_extras = seen["run"]
    assert tree.root == str(root) and got_extras == extras


def test_build_document_explains_the_loop_table(tmp_path):
    blocks, _ = render.build_document(str(small_tree(tmp_path)), with_figures=False)
    i = blocks.index(("h2", "3. Closed loop: residual diagnosis of measured vs simulated (results/loop/)"))
    assert blocks[i + 1] == ("p", "A row marked \"model rerun\" (make loop, calibration/loop.py) gives the model's own "
                                  "error against the measured curve before and after the switch was turned on and the "
                                  "model run again. The other rows are analysis residual outputs: there \"rmse after\" "
                                  "is what the fitted effect itself would leave, a statistical correction, not a model "
                                  "result.")


def test_build_document_doubtful_section_names_our_runs(tmp_path):
    root = tmp_path / "results"
    write_json(root, "thickness/summary.json", {"by_thickness_cm": {"16": {"run": "t16cm", "ballast": {
        "peak_displacement_mm": 15.0}}}})
    write_json(root, "thickness/t16cm/summary.json", {"resolution": "default", "seed": 1, "wall_time_s": 50.0})
    blocks, _ = render.build_document(str(root), with_figures=False)
    i = blocks.index(("h2", "4. Paper figures that look physically doubtful"))
    tree = ResultsTree(str(root))
    expected = prose.doubtful_paragraphs(tree, *render.collect_ours(tree))
    assert blocks[i + 1:i + 5] == [("p", text) for text in expected]
    assert f"Ours ({format_provenance(tree, 'thickness', ('t16cm',))}): at 16 cm" in blocks[i + 1][1]
    assert blocks[i + 5] == ("h2", "5. Figures")


def test_experiments_overview_names_each_experiments_runs(tmp_path):
    runs = {"specimen": "seed1", "resistance": "seed2", "thickness": "t16cm", "speed": "v80kmh"}
    for experiment, run in runs.items():
        write_json(tmp_path, f"{experiment}/summary.json", {})
        write_json(tmp_path, f"{experiment}/{run}/summary.json", {"resolution": "default", "seed": 3})
    tree = ResultsTree(tmp_path)
    rows = prose.experiments_overview(tree, {f"{e}_runs": [r] for e, r in runs.items()})
    for row, (experiment, run) in zip(rows, runs.items()):
        assert row == [experiment, f"{experiment}/summary.json", "present", format_provenance(tree, experiment, [run])]
        assert row[3].startswith(f"{experiment}/{run} · default · seed 3")


def test_loop_table_puts_no_unit_after_a_missing_rmse(tmp_path):
    write_json(tmp_path, "loop/a.json", {"rmse_after": 2.5, "y_column": "stress_MPa"})
    (row,) = prose.loop_table(ResultsTree(tmp_path))[1]
    assert row[5:7] == [MISSING, "2.5 (stress_MPa)"]


def test_rate_figures_are_percentages_of_the_fractions(tmp_path):
    write_json(tmp_path, "resistance/rate_check.json", {"level_difference": 0.5, "relative_difference": 0.8,
                                                        "mean_fast_kN": 6.0, "mean_slow_kN": 4.0})
    assert "level 6.00 against 4.00 kN (+50.0 %; 80 % point by point)" in prose._rate_pair_sentence(
        ResultsTree(tmp_path))
    data = dict(rate_seeds(), level_difference_ci=[-0.6, 0.8], level_difference_mean=0.5, tolerance=0.5,
                confidence=0.9)
    write_json(tmp_path, "resistance/rate_seeds.json", data)
    text = prose.rate_paragraph(ResultsTree(tmp_path))
    assert "mean +50.0 %, 90 % interval -60 … +80 %, p = 0.64 for no rate effect: not shown equivalent within ±50 %" \
        in text


def test_the_missing_list_names_missing_derived_rows_too(tmp_path):
    _, info = render.build_document(str(tmp_path), with_figures=False)
    assert set(derived_values()) <= set(info["missing"])
    assert set(PAPER) - set(info["missing"]) == {k for k, m in render.collect_ours(ResultsTree(str(tmp_path)))[0].items()
                                                 if k in PAPER and m.status == NOT_RECORDED}


def test_comparison_tables_rows_name_our_runs(tmp_path):
    tree = run_tree(tmp_path, "speed", ["v80kmh", "v120kmh", "v160kmh"])
    ours = all_missing()
    for key, run in zip(TRENDS["trend.speed_frequency"]["sequences"][0], ("v80kmh", "v120kmh", "v160kmh")):
        ours[key] = Measure(value=float(run[1:-3]), experiment="speed", runs=(run,))
    ours["derived.sleeper_drift_per_cycle"] = Measure(value=0.5, experiment="speed", runs=("v80kmh",))
    tables = {anchor: rows for _, rows, anchor in prose.comparison_tables(tree, ours)}
    trend = next(r for r in tables["speed"] if r[0] == "trend.speed_frequency")
    assert trend == prose.trend_row(tree, "trend.speed_frequency", TRENDS["trend.speed_frequency"], ours)
    assert trend[9] == format_provenance(tree, "speed", ["v80kmh", "v120kmh", "v160kmh"])
    drift = next(r for r in tables["derived"] if r[0] == "derived.sleeper_drift_per_cycle")
    assert drift[9] == format_provenance(tree, "speed", ["v80kmh"])


def test_trend_row_quantity_and_the_papers_sequences_in_full(tmp_path):
    tree = ResultsTree(tmp_path)
    key = "trend.disp_asphalt_thickness"
    trend = TRENDS[key]
    assert not trend.get("note")
    row = prose.trend_row(tree, key, trend, all_missing())
    assert row[1] == trend["quantity"] + " [the paper's own numbers do not show it]"
    # several sequences, each the paper's numbers with its verdict, joined by "; "
    key = "trend.disp_depth"
    trend = TRENDS[key]
    row = prose.trend_row(tree, key, trend, all_missing())
    texts = []
    for seq in trend["sequences"]:
        values = [pv(k) for k in seq]
        falls = all(a > b for a, b in zip(values, values[1:]))
        texts.append((" > " if falls else ", ").join(fmt(v) for v in values) + " cm: " +
                     ("falls" if falls else "does not fall"))
    assert row[3] == f"{trend['claim']}; its numbers: " + "; ".join(texts)
    assert any(t.endswith(": falls") for t in texts)
    assert row[1] == trend["quantity"] + ("" if all(t.endswith(": falls") for t in texts)
                                          else " [the paper's own numbers do not show it]")
