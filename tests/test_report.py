"""The study report (analysis/report/) built from the fixture tree tests/fixtures/report_results/.

The fixture holds made-up numbers (see its README.md); the tests add tiny PNG files where the
study writes its figures. No yade, no simulation: each test takes about a second.
"""
import json
import argparse
import math
import os
import re
import shutil
import struct
import subprocess
import sys
import zlib

import pytest

from analysis import report

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
FIXTURE = os.path.join(ROOT, "tests", "fixtures", "report_results")
FIGURE_FILES = (
    "specimen/seed1/specimen.png", "specimen/seed2/specimen.png", "resistance/seed1/resistance.png",
    "thickness/thickness.png", "thickness/t8cm/track.png", "thickness/t16cm/track.png", "thickness/t24cm/track.png",
    "speed/speed_spectra.png", "speed/v80kmh/track.png", "speed/v120kmh/track.png", "speed/v160kmh/track.png",
    "bed/s1/bed.png",
)
MD_COLUMNS = {name: i for i, name in enumerate(report.HEADERS)}


def tiny_png(width=4, height=3):
    """A valid RGB PNG of ``width`` x ``height`` pixels (bytes)."""
    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    raw = b"".join(b"\x00" + bytes([200, 100, 50]) * width for _ in range(height))
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))


def speed_series(kmh, rows=400, step_s=1e-4):
    """A made-up speed-run series.csv (time_s, ballast_velocity_m_s: a 40 Hz tone and a faster one), as text."""
    lines = ["# FIXTURE: made-up numbers for tests/test_report.py, not a result of the study",
             "time_s,ballast_velocity_m_s"]
    for i in range(rows):
        t = i * step_s
        v = 1e-3 * math.sin(2 * math.pi * 40 * t) + 1e-4 * kmh / 80 * math.sin(2 * math.pi * 900 * t)
        lines.append(f"{t:.6g},{v:.6g}")
    return "\n".join(lines) + "\n"


def copy_fixture(folder):
    """A copy of the fixture tree in ``folder``/results with a tiny PNG at every figure the study writes and a
    small series.csv in each speed run (for the report's spectra figure)."""
    tree = folder / "results"
    shutil.copytree(FIXTURE, tree)
    for rel in FIGURE_FILES:
        (tree / rel).write_bytes(tiny_png())
    for kmh in (80, 120, 160):
        (tree / "speed" / f"v{kmh}kmh" / "series.csv").write_text(speed_series(kmh))
    return tree


@pytest.fixture
def results_tree(tmp_path):
    """A fresh copy of the fixture tree (for tests that change it)."""
    return copy_fixture(tmp_path)


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """The report of the complete fixture tree, built once: (summary.md text, index.html text, out folder)."""
    folder = tmp_path_factory.mktemp("report")
    md, page = build(copy_fixture(folder), folder / "report")
    return md, page, folder / "report"


def build(results, out):
    assert report.main(["--results", str(results), "--out", str(out)]) == 0
    with open(out / "summary.md", encoding="utf-8") as stream:
        md = stream.read()
    with open(out / "index.html", encoding="utf-8") as stream:
        page = stream.read()
    return md, page


def md_rows(md):
    """Table rows of summary.md keyed by their id (first cell), as lists of cells."""
    rows = {}
    for line in md.splitlines():
        if line.startswith("| ") and not line.startswith("| id "):
            cells = [c.strip() for c in re.split(r"(?<!\\)\|", line)[1:-1]]
            rows[cells[0]] = cells
    return rows


def section(md, heading):
    """The text of summary.md under a ``### heading`` of section 2, up to section 3."""
    return md.split(f"### {heading}")[1].split("## 3.")[0]


def build_empty(tmp_path):
    """The report of an empty results tree: (summary.md text, index.html text)."""
    empty = tmp_path / "results"
    empty.mkdir()
    return build(empty, tmp_path / "report")


def html_row(page, row_id):
    match = re.search(r'<tr id="row-' + re.escape(row_id) + r'">(.*?)</tr>', page)
    assert match, f"no HTML row {row_id}"
    return [re.sub(r"<[^>]+>", "", c) for c in re.findall(r"<td[^>]*>(.*?)</td>", match.group(1))]


ALL_IDS = list(report.PAPER) + list(report.TRENDS) + list(report.derived_values())


# --------------------------------------------------------------------------- the whole report
def test_every_paper_number_has_a_row_in_both_outputs(built):
    md, page, _ = built
    rows = md_rows(md)
    for key in ALL_IDS:
        assert key in rows, f"{key} missing from summary.md"
        assert f'id="row-{key}"' in page, f"{key} missing from index.html"
    for key, entry in report.PAPER.items():
        assert rows[key][MD_COLUMNS["paper"]] == entry["printed"]
        assert html_row(page, key)[MD_COLUMNS["paper"]] == entry["printed"]
        assert rows[key][MD_COLUMNS["source"]] == entry["source"]


def test_paper_table_holds_the_published_numbers():
    expected = {
        "specimen.peak_lab": 5.37, "specimen.peak_sim": 5.42, "specimen.r2_pre": 0.994, "specimen.r2_post": 0.957,
        "resistance.Q0_meas": 8.59, "resistance.B_meas": 17.55, "resistance.C_meas": 30.01,
        "resistance.Q0_sim": 2.63, "resistance.B_sim": 13.01, "resistance.C_sim": 27.26,
        "resistance.correlation": 0.925, "table4.A_sleeper": 0.49, "table4.f_subgrade": 8.89,
        "velocity.peak_ballast": 1.15, "velocity.peak_asphalt": 0.89, "velocity.peak_subgrade": 0.65,
        "velocity.atten_ballast_asphalt": 22.6, "velocity.atten_asphalt_subgrade": 26.6,
        "disp.8.ballast": 4.53, "disp.16.ballast": 4.23, "disp.24.ballast": 4.02, "disp.24.asphalt": 2.62,
        "disp.reduction_ballast_8_16": 6.6, "disp.reduction_ballast_16_24": 4.9,
        "stress.8.subgrade": 1.64, "stress.16.subgrade": 1.79, "stress.24.ballast": 0.12,
        "stress.reduction_8_16": 25, "stress.reduction_16_24": 50,
        "speed.freq_80": 1089, "speed.freq_120": 2669, "speed.freq_160": 3188,
        "speed.amp_80": 15.21, "speed.amp_120": 17.71, "speed.amp_160": 24.57,
    }
    for key, value in expected.items():
        assert report.PAPER[key]["value"] == pytest.approx(value), key
    for key, entry in report.PAPER.items():
        assert entry["source"] and entry["unit"], f"{key}: no section or unit"
    for trend in report.TRENDS.values():
        assert all(k in report.PAPER for seq in trend["sequences"] for k in seq)


def test_our_numbers_are_converted_to_the_paper_units(built):
    md, page, _ = built
    rows = md_rows(md)
    ours = MD_COLUMNS["ours"]
    # specimen: mean of the two fixture seeds (5.5 and 4.94 MPa), with spread and count
    assert rows["specimen.peak_lab"][ours].startswith("5.22 ± ")
    assert "(n=2)" in rows["specimen.peak_lab"][ours]
    # thickness: ballast peak_displacement_mm 15.058 -> 1.506 cm
    assert rows["disp.16.ballast"][ours] == "1.506"
    # speed, straight from the summary
    assert rows["speed.freq_80"][ours] == "412.5"
    assert rows["speed.amp_160"][ours] == "7.93"
    # difference and percentage
    assert rows["speed.freq_80"][MD_COLUMNS["Δ (ours - paper)"]] == "-676.5"
    assert rows["speed.freq_80"][MD_COLUMNS["Δ %"]] == "-62.1 %"
    # provenance: resolution, seed, YADE version, wall time
    run = rows["speed.freq_80"][MD_COLUMNS["our run"]]
    assert "speed/v80kmh" in run and "default" in run and "seed 1" in run and "YADE 2023.02a" in run
    assert "wall 1210 s" in run
    assert "seed 1, 2" in rows["specimen.peak_lab"][MD_COLUMNS["our run"]]


def test_speed_rows_carry_the_spectrum_centroid_where_the_run_recorded_it(built):
    md, page, _ = built
    rows = md_rows(md)
    quantity = MD_COLUMNS["quantity"]
    assert "the spectrum's centroid is 741 Hz" in rows["speed.freq_80"][quantity]
    assert "the spectrum's centroid is 1012 Hz" in rows["speed.freq_120"][quantity]
    assert "centroid" not in rows["speed.freq_160"][quantity]  # a summary without it: no note, no number made up
    assert "the spectrum&#x27;s centroid is 741 Hz" in page or "the spectrum's centroid is 741 Hz" in page


def test_the_speed_study_over_packings_is_reported_with_its_trend_test(built, tmp_path):
    md, _, _ = built
    text = section(md, "Train speed over packings")
    assert "3/3/3 runs at 80 / 120 / 160 km/h" in text
    assert "Median spectrum peak 43 / 42 / 36 Hz" in text  # the 490 Hz jump does not move the median
    assert "peak acceleration 0.60 ± 0.20 / 0.57 ± 0.06 / 0.73 ± 0.15 g" in text
    assert "peak frequency -0.05 ± 1.6 Hz per km/h (p = 0.98; no rise beyond the scatter)" in text
    assert "peak acceleration +0.0025 ± 0.001 g per km/h (p = 0.04; rises beyond the scatter)" in text
    assert "1089 / 2669 / 3188 Hz" in text
    md_empty, _ = build_empty(tmp_path)
    assert "over several packings: missing (make speed-seeds" in md_empty


def test_trend_rows(built):
    md, _, _ = built
    rows = md_rows(md)
    agrees = MD_COLUMNS["trend agrees?"]
    assert rows["trend.speed_frequency"][agrees] == "yes"
    assert rows["trend.disp_ballast_thickness"][agrees] == "yes"
    assert rows["trend.disp_asphalt_thickness"][agrees] == "no"     # the fixture's asphalt rises at 24 cm
    assert rows["trend.table4_f_depth"][agrees] == "no"             # the fixture's f is the same in every layer
    # the paper's own numbers do not show its asphalt claim (2.58, 2.48, 2.62 cm)
    assert "do not show it" in rows["trend.disp_asphalt_thickness"][MD_COLUMNS["quantity"]]
    assert "does not fall" in rows["trend.disp_asphalt_thickness"][MD_COLUMNS["paper"]]


def test_a_missing_result_is_missing_never_a_number(results_tree, tmp_path):
    shutil.rmtree(results_tree / "speed")
    md, page = build(results_tree, tmp_path / "report")
    rows = md_rows(md)
    speed_rows = [k for k in ALL_IDS if k.startswith(("speed.", "trend.speed", "setup.speed"))]
    assert len(speed_rows) == 11
    for key in speed_rows:
        for cells in (rows[key], html_row(page, key)):
            for column in ("ours", "Δ (ours - paper)", "Δ %", "our run"):
                cell = cells[MD_COLUMNS[column]]
                assert not re.search(r"\d", cell), f"{key} {column}: {cell!r}"
            assert cells[MD_COLUMNS["ours"]] == "missing"
    assert "the speed results are missing" in md
    assert "Fig. 16 (§3.4): missing" in md
    # the rest is still there
    assert rows["disp.16.ballast"][MD_COLUMNS["ours"]] == "1.506"


def test_an_empty_results_tree_gives_a_report_of_missing_values(tmp_path):
    md, page = build_empty(tmp_path)
    rows = md_rows(md)
    for key in ALL_IDS:
        cell = rows[key][MD_COLUMNS["ours"]]
        assert cell in ("missing", "not recorded"), f"{key}: {cell!r}"
    assert "Closed-loop results: missing" in md
    assert "data:image/png" not in page
    # the doubtful-figures section still gives the paper's numbers, and says ours are missing
    assert "4.92 cm per cycle" in md and "Ours: the thickness results are missing" in md


def test_figures_are_embedded_and_captioned(built):
    md, page, _ = built
    sources = re.findall(r'src="([^"]*)"', page)
    assert sources and all(s.startswith("data:image/png;base64,") for s in sources)
    assert not re.search(r"<(link|script)\b", page)
    assert "http://" not in page and "https://" not in page
    # every figure file of the tree, plus the six comparison figures drawn by the report
    assert len(sources) == len(FIGURE_FILES) + 6
    for rel in FIGURE_FILES:
        assert f"source: {rel}" in md
    for fig in ("Fig. 4 (§2.1)", "Fig. 9 (§2.2)", "Figs. 5-9 and Eq. 1", "Figs. 12-14", "Fig. 16 (§3.4)",
                "Fig. 12 / Table 4", "Figs. 13-14 (§3.2-3.3), drawn by the report"):
        assert fig in md, fig
    assert "insitu_curve.csv" in md


def test_header_states_the_speed_loads_are_synthesized(built):
    md, page, _ = built
    head = md.split("## 1.")[0]
    assert "SYNTHESIZED" in head and "not measured" in head
    assert "80 km/h: synthesized" in head
    assert "SYNTHESIZED" in page.split("<h2>1.")[0]


def test_closed_loop_table(results_tree, tmp_path):
    md, _ = build(results_tree, tmp_path / "report")
    loop = md.split("## 3.")[1].split("## 4.")[0]
    assert "specimen_seed1.json" in loop and "loading-rate dependence of the asphalt mortar" in loop
    assert "bond_viscosity" in loop and "0.412 (stress_MPa)" in loop and "0.187 (stress_MPa)" in loop
    assert "resistance_seed1.json" in loop and "offset" in loop and "not named (no --experiment)" in loop
    shutil.rmtree(results_tree / "loop")
    md, _ = build(results_tree, tmp_path / "report2")
    assert "Closed-loop results: missing" in md


def test_doubtful_section_inserts_our_numbers(built):
    md, _, _ = built
    text = md.split("## 4. Paper figures that look physically doubtful")[1].split("## 5.")[0]
    assert "4.53/4.23/4.02 cm" in text and "1.64/1.79/1.72 MPa" in text
    assert "2A = 0.88/0.52/0.32 m/s" in text and "1.15/0.89/0.65 m/s" in text
    assert "4.92 cm per cycle" in text
    assert "near y = 4.2 mm" in text
    assert "thickness/t16cm" in text and "resistance/seed1" in text
    assert "it changes sign" in text
    assert "the thickness results are missing" not in text


def test_outputs_are_written_atomically(built, tmp_path, monkeypatch):
    out = built[2]
    assert sorted(os.listdir(out)) == ["index.html", "summary.md"]
    # a write that fails half-way leaves the old file whole and no temporary file (a plain open(path, "w")
    # would leave the half-written text in place)
    target = tmp_path / "summary.md"
    target.write_text("the old report\n")

    import builtins

    real_open = builtins.open

    def half_writing_open(path, mode="r", *args, **kwargs):
        stream = real_open(path, mode, *args, **kwargs)
        if "w" in mode:  # the temporary file, or the target itself if the write were not atomic
            write = stream.write

            def fail_after_half(text):
                write(text[: len(text) // 2])
                raise OSError("disk full")

            stream.write = fail_after_half
        return stream

    monkeypatch.setattr(builtins, "open", half_writing_open)
    with pytest.raises(OSError, match="disk full"):
        report.write_text(str(target), "the new report, long enough to be cut in half\n")
    monkeypatch.setattr(builtins, "open", real_open)
    assert target.read_text() == "the old report\n"
    assert os.listdir(tmp_path) == ["summary.md"], "no temporary file left"


# --------------------------------------------------------------------------- command line
def test_bad_results_path_is_a_clear_error(tmp_path, capsys):
    missing = tmp_path / "no-such-results"
    assert report.main(["--results", str(missing), "--out", str(tmp_path / "report")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and str(missing) in err and "no such results folder" in err
    assert not (tmp_path / "report").exists()


def test_module_entry_point(results_tree, tmp_path):
    out = tmp_path / "report"
    ok = subprocess.run([sys.executable, "-m", "analysis.report", "--results", str(results_tree), "--out", str(out),
                         "--json"], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert ok.returncode == 0, ok.stderr
    assert '"index_html"' in ok.stdout and (out / "index.html").exists()
    bad = subprocess.run([sys.executable, "-m", "analysis.report", "--results", str(tmp_path / "nope"), "--out",
                          str(out)], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert bad.returncode != 0 and "error:" in bad.stderr and "nope" in bad.stderr


def test_register_cli_adds_the_report_subcommand(results_tree, tmp_path, capsys):
    parser = argparse.ArgumentParser()
    subparsers = parser.add_subparsers(dest="command")
    report.register_cli(subparsers)
    args = parser.parse_args(["report", "--results", str(results_tree), "--out", str(tmp_path / "r"), "--json"])
    assert args.func(args) == 0
    assert (tmp_path / "r" / "summary.md").exists()
    assert '"summary_md"' in capsys.readouterr().out


def test_never_imports_yade():
    assert "yade" not in sys.modules
    folder = os.path.dirname(report.__file__)
    modules = sorted(f for f in os.listdir(folder) if f.endswith(".py"))
    assert {"__init__.py", "render.py", "derived.py"} <= set(modules)
    for name in modules:
        with open(os.path.join(folder, name), encoding="utf-8") as stream:
            assert not re.search(r"^\s*(import|from)\s+yade", stream.read(), re.M), name


# --------------------------------------------------------------------------- pure functions
def test_trend_holds():
    assert report.trend_holds([[3, 2, 1]], "decreasing") is True
    assert report.trend_holds([[3, 2, 1], [1, 2, 0]], "decreasing") is False
    assert report.trend_holds([[1, 2, 3]], "increasing") is True
    assert report.trend_holds([[1.64, 1.79, 1.72]], "flat") is True
    assert report.trend_holds([[1.0, 1.5]], "flat") is False
    assert report.trend_holds([[1.0, None]], "decreasing") is None


def test_difference_and_formatting():
    assert report.difference(None, 5.0) == (None, None)
    d, pct = report.difference(5.5, 5.0)
    assert d == pytest.approx(0.5) and pct == pytest.approx(10.0)
    assert report.difference(1.0, 0.0)[1] is None
    assert report.fmt(None) == "missing"
    assert report.fmt(88217.0) == "88217" and report.fmt(5.37) == "5.37" and report.fmt(0.0609) == "0.0609"
    assert report.finite(float("nan")) is None and report.finite(None) is None and report.finite(True) is None
    assert report.finite("3.5") == 3.5


def test_numbers_derived_from_the_paper_fits():
    derived = report.derived_values()
    assert derived["derived.meas_fit_peak"]["value"] == pytest.approx(24.42, abs=0.01)
    assert derived["derived.meas_fit_peak_y"]["value"] == pytest.approx(2.705, abs=0.002)
    assert derived["derived.sim_fit_peak"]["value"] == pytest.approx(29.08, abs=0.01)
    assert derived["derived.lab_strain_at_peak"]["value"] == pytest.approx(0.0609, abs=1e-4)
    assert derived["derived.lab_secant_modulus"]["value"] == pytest.approx(88.2, abs=0.1)
    assert derived["derived.atten_printed_asphalt_subgrade"]["value"] == pytest.approx(27.0, abs=0.05)
    assert derived["derived.sleeper_drift_per_cycle"]["value"] == pytest.approx(4.92, abs=0.01)
    assert derived["derived.fitted_peak_ballast"]["value"] == pytest.approx(0.88)
    # the 0.925 correlation of the two Eq. 1 fits: only up to ~4.2 mm (calibration/resistance/README.md)
    assert report.fits_agreement(4.0)["pearson_r"] == pytest.approx(0.939, abs=1e-3)
    assert report.fits_agreement(6.0)["pearson_r"] == pytest.approx(0.640, abs=1e-3)
    assert report.y_max_for_correlation(0.925) == pytest.approx(4.2, abs=0.05)
    assert report.y_max_for_correlation(0.925, squared=True) == pytest.approx(3.55, abs=0.1)


def test_closed_loop_record_shows_the_model_error_before_and_after(results_tree, tmp_path):
    # the record calibration/loop.py writes (fixture numbers): the model rerun with the switch on
    record = {"experiment": "resistance", "effect": "offset", "mechanism": "shoulder ballast on the end faces",
              "switch": "shoulder_pressure_coefficient", "parameters": {"shoulder_pressure_coefficient": 5.83},
              "at_bound": True, "rmse_before": 19.25, "rmse_after": 18.4, "r2_before": -49.2, "r2_after": -44.9,
              "y_column": "resistance_kN", "candidates": []}
    (results_tree / "loop" / "resistance.json").write_text(json.dumps(record))
    (results_tree / "loop" / "summary.json").write_text(json.dumps({"resistance": record}))
    md, _ = build(results_tree, tmp_path / "report")
    rows = [ln for ln in md.split("## 3.")[1].splitlines() if ln.startswith("| ")]
    row = [ln for ln in rows if ln.startswith("| resistance.json")][0]
    assert "shoulder_pressure_coefficient=5.83 (at its bound) (model rerun)" in row
    assert "19.25" in row and "18.4" in row
    assert not any(ln.startswith("| summary.json") for ln in rows), "summary.json is not a record of its own"


def test_closed_loop_record_of_two_stages_names_both_switches(results_tree, tmp_path):
    record = {"experiment": "resistance", "effect": "offset", "mechanism": "uplift restraint + end faces",
              "switch": "sleeper_uplift_stiffness_kN_mm", "switches": ["sleeper_uplift_stiffness_kN_mm",
                                                                        "shoulder_pressure_coefficient"],
              "parameters": {"sleeper_uplift_stiffness_kN_mm": 300.0, "shoulder_pressure_coefficient": 2.5},
              "at_bound": True, "at_bound_switches": ["sleeper_uplift_stiffness_kN_mm"], "rmse_before": 19.1,
              "rmse_after": 9.0, "r2_before": -48.0, "r2_after": -10.0, "y_column": "resistance_kN",
              "candidates": [], "stages": []}
    (results_tree / "loop" / "resistance.json").write_text(json.dumps(record))
    md, _ = build(results_tree, tmp_path / "report")
    row = [ln for ln in md.split("## 3.")[1].splitlines() if ln.startswith("| resistance.json")][0]
    assert ("sleeper_uplift_stiffness_kN_mm=300 (at its bound) + shoulder_pressure_coefficient=2.5 (model rerun)"
            in row)


def test_specimen_r2_rows_name_the_seeds_scatter_bound_where_it_was_measured(built, results_tree, tmp_path):
    rows = md_rows(built[0])
    quantity = MD_COLUMNS["quantity"]
    assert "the seeds' scatter alone caps one run's expected R² at 0.80 (the seeds' mean curve: 0.95)" \
        in rows["specimen.r2_pre"][quantity]
    assert "caps" not in rows["specimen.r2_post"][quantity]  # no bound in the file for that stage: no note
    (results_tree / "specimen" / "scatter.json").unlink()
    md, _ = build(results_tree, tmp_path / "report")
    assert "caps" not in md_rows(md)["specimen.r2_pre"][quantity]


def test_the_push_rate_test_over_packings_is_reported_with_its_verdict(built, tmp_path):
    md, _, _ = built
    text = section(md, "Push rate of the resistance test over packings")
    assert "2 packings" in text and "+5.0 / -1.0 %" in text
    assert "mean +2.0 %, 95 % interval -36 … +40 %, p = 0.64" in text
    assert "not shown equivalent within ±2 %" in text
    assert "make study pushes at the paper's 1 mm/s" in text
    md_empty, _ = build_empty(tmp_path)
    assert "push-rate test over packings: missing (make resistance-rate-seeds" in md_empty
    assert "Seed 1 at 0.02 m/s against 1 mm/s: missing (make resistance-rate)" in md_empty


def test_without_the_packings_test_the_seed_1_rate_pair_is_reported(results_tree, tmp_path):
    (results_tree / "resistance" / "rate_seeds.json").unlink()
    (results_tree / "resistance" / "rate_check.json").write_text(json.dumps(
        {"level_difference": 0.125, "relative_difference": 0.16, "mean_fast_kN": 4.5, "mean_slow_kN": 4.0}))
    md, _ = build(results_tree, tmp_path / "report")
    text = section(md, "Push rate of the resistance test over packings")
    assert "level 4.50 against 4.00 kN (+12.5 %; 16 % point by point)" in text
    assert "push-rate test over packings: missing" in text


def test_a_loop_pushing_at_another_rate_than_the_study_says_so(results_tree, tmp_path):
    loop_record = {"experiment": "resistance", "effect": "offset", "baseline": "resistance/seed1-push0.02/series.csv"}
    (results_tree / "loop" / "resistance.json").write_text(json.dumps(loop_record))
    screening = results_tree / "resistance" / "seed1-push0.02"
    screening.mkdir()
    (screening / "summary.json").write_text(json.dumps({"push_speed_m_s": 0.02}))
    study_run = results_tree / "resistance" / "seed1" / "summary.json"
    summary = json.loads(study_run.read_text())
    study_run.write_text(json.dumps(dict(summary, push_speed_m_s=0.001)))
    md, _ = build(results_tree, tmp_path / "report")
    text = md.split("## 3.")[1].split("## 4.")[0]
    assert "baseline (resistance/seed1-push0.02) and candidates push at 20 mm/s, a screening rate" in text
    assert "the study's resistance (resistance/seed1) at 1 mm/s" in text
    # the same rate: nothing to say
    (screening / "summary.json").write_text(json.dumps({"push_speed_m_s": 0.001}))
    md, _ = build(results_tree, tmp_path / "report2")
    assert "screening rate" not in md.split("## 3.")[1].split("## 4.")[0]


def test_the_push_rate_paragraph_reads_the_studys_rate_from_its_run(results_tree, tmp_path):
    study_run = results_tree / "resistance" / "seed1" / "summary.json"
    study_run.write_text(json.dumps(dict(json.loads(study_run.read_text()), push_speed_m_s=0.02)))
    md, _ = build(results_tree, tmp_path / "report")
    text = section(md, "Push rate of the resistance test over packings")
    assert "make study's resistance pushed at 20 mm/s, not the paper's 1 mm/s" in text
    assert "make study pushes at the paper's" not in text


# --------------------------------------------------------------------------- the report opens at a glance
def status_row(md, title_start):
    """The status table's row whose experiment starts with ``title_start``, as a dict by column."""
    from analysis.report.status import STATUS_HEADERS

    table = md.split("## Status")[1].split("\n\n")[1]
    for line in table.splitlines()[2:]:
        cells = [c.strip() for c in re.split(r"(?<!\\)\|", line)[1:-1]]
        if cells[0].startswith(title_start):
            return dict(zip(STATUS_HEADERS, cells))
    raise AssertionError(f"no status row {title_start}")


def test_the_status_table_is_the_first_block(built, results_tree):
    from analysis.report.status import EXPERIMENTS, STATUS_HEADERS

    md, page, _ = built
    blocks, info = report.build_document(str(results_tree), with_figures=False)
    assert blocks[0][0] == "h1"
    assert blocks[1] == ("h2", "Status: does our study reproduce the paper?")
    assert blocks[2][0] == "table" and blocks[2][1] == STATUS_HEADERS
    assert [row[0] for row in blocks[2][2]] == [title for _, title, _, _ in EXPERIMENTS]
    assert set(info["status"]) == {name for name, _, _, _ in EXPERIMENTS}
    # summary.md and index.html: the first section heading is the status, the first table is its table
    assert re.findall(r"^## .*", md, re.M)[0] == "## Status: does our study reproduce the paper?"
    assert md.split("## Status")[1].split("\n\n")[1].startswith("| experiment | status |")
    assert page.index("<h2>Status") < page.index("<table>") < page.index("<h2>1. Results present")
    assert page.split("<table>")[1].startswith("<thead><tr><th>experiment</th><th>status</th>")
    assert "Status rule (analysis/report/status.py)" in md and "±10 %" in md


def test_statuses_follow_the_rule_on_both_sides_of_the_tolerance():
    from analysis.report.status import NOT, PARTLY, REPRODUCED, TOLERANCE_PERCENT, check_met, experiment_status
    from analysis.report.tree import Measure

    paper = report.PAPER["specimen.peak_sim"]["value"]
    for factor, met in ((1 + 0.999 * TOLERANCE_PERCENT / 100, True), (1 + 1.001 * TOLERANCE_PERCENT / 100, False),
                        (1 - 0.999 * TOLERANCE_PERCENT / 100, True), (1 - 1.001 * TOLERANCE_PERCENT / 100, False)):
        assert check_met("specimen.peak_sim", {"specimen.peak_sim": Measure(value=paper * factor)})[0] is met, factor
    assert check_met("specimen.peak_sim", {"specimen.peak_sim": Measure()}) == (None, "missing")
    assert experiment_status([True, True], [True]) == REPRODUCED
    assert experiment_status([True, False], [True]) == PARTLY
    assert experiment_status([False, False], [True]) == NOT      # a trend alone is not a reproduction
    assert experiment_status([True, None]) == "missing"


@pytest.mark.parametrize("factor, status", [(1.0999, "reproduced"), (1.1001, "partly")])
def test_the_report_status_flips_at_the_tolerance(results_tree, tmp_path, factor, status):
    summary = results_tree / "specimen" / "summary.json"
    data = json.loads(summary.read_text())
    data.update(peak_stress_MPa=report.PAPER["specimen.peak_sim"]["value"] * factor,
                r2_pre_peak=report.PAPER["specimen.r2_pre"]["value"], r2_post_peak=report.PAPER["specimen.r2_post"]["value"])
    summary.write_text(json.dumps(data))
    md, page = build(results_tree, tmp_path / "report")
    row = status_row(md, "Specimen")
    assert row["status"] == status
    assert row["checks met"].startswith("3 of 3" if status == "reproduced" else "2 of 3")
    assert f'<td class="status-{status}">{status}</td>' in page


def test_no_absolute_path_appears_in_the_output(results_tree, tmp_path):
    md, page = build(results_tree, tmp_path / "report")
    text = md + re.sub(r"data:image/png;base64,[^\"]*", "", page)
    for path in (str(tmp_path), ROOT, os.path.expanduser("~")):
        assert path not in text, path
    assert not re.search(r"(?:^|[\s(\"'=])/(?:tmp|work|home|root|usr|var)/", text, re.M)
    assert "results/ (given as --results, outside the repository)" in md
    # inside the repository the folder is named relative to it
    assert report.render.shown_path(FIXTURE) == os.path.join("tests", "fixtures", "report_results")


def test_headline_figures_come_first_in_the_stated_order(built):
    from analysis.report.figures import HEADLINE_FIGURES

    md, page, _ = built
    head = md.split("## 1. Results present")[0]
    captions = re.findall(r"^\*\*Figure (\d+)\.\*\* (.*)$", head, re.M)
    assert [int(n) for n, _ in captions] == [1, 2, 3, 4]
    assert [c.split(" ")[0] + " " + c.split(" ")[1] for _, c in captions] == list(HEADLINE_FIGURES)
    assert "min-max band" in captions[0][1] and "lab_curve.csv" in captions[0][1]
    assert "insitu_curve.csv" in captions[1][1]
    assert head.index("## Status") < head.index("## Headline figures") < head.index("**Figure 1.**")
    html_head = page.split("<h2>1. Results present")[0]
    assert html_head.count('<figure class="headline">') == 4
    assert [re.sub(r"<[^>]+>", "", c).split(" ", 2)[2].startswith(fig) for c, fig in
            zip(re.findall(r"<figcaption>(.*?)</figcaption>", html_head), HEADLINE_FIGURES)] == [True] * 4


def test_every_row_names_where_its_number_comes_from(built):
    import importlib

    md, page, _ = built
    rows = md_rows(md)
    column = MD_COLUMNS["read from ← computed by"]
    for key in ALL_IDS:
        cell = rows[key][column]
        assert "←" in cell or cell == "not recorded", f"{key}: {cell!r}"
    assert "analysis.stress_strain.fit_two_stage" in rows["specimen.peak_sim"][column]
    assert "specimen/{seed1,seed2}/params.json" in rows["specimen.peak_sim"][column]
    assert "thickness/t16cm/params.json" in rows["disp.16.ballast"][column]
    assert "analysis.track.layer_summary" in rows["disp.16.ballast"][column]
    # every function the column names exists
    named = set(re.findall(r"\banalysis(?:\.[a-z_]+){2,}", " ".join(r[column] for r in rows.values() if len(r) > column)))
    assert len(named) > 10
    for name in named:
        module, _, attr = name.rpartition(".")
        assert hasattr(importlib.import_module(module), attr), name


def test_each_experiments_section_is_a_link_target_in_both_outputs(built):
    # README's status table links report/index.html#<experiment>: each status experiment's section has that id
    from analysis.report.status import EXPERIMENTS
    md, page, _ = built
    for name, *_ in EXPERIMENTS:
        assert page.count(f'id="{name}"') == 1, name
        assert md.count(f'<a id="{name}"></a>') == 1, name
    assert re.search(r'<h3 id="specimen">Uniaxial compression', page)
