"""The report's figures (analysis/report/figures.py): the runs' PNG files found and captioned, and the comparison
figures drawn here, read from their artists as they are saved (conftest's ``saved_figures``): each curve against
the data it was given or the paper's fit recomputed here, the labels, limits and legends. No pixels.
"""
import json
import os
import struct
import zlib

import numpy as np
import pandas as pd
import pytest

from analysis.paper import LAYERS, SPEEDS_KMH, THICKNESSES_CM, eq1_fit, eq1_label
from analysis.paper import value as pv
from analysis.report import figures
from analysis.report.derived import MISSING, derived_values, paper_specimen_curve
from analysis.report.measures import reference_insitu_curve, reference_lab_curve
from analysis.report.tree import Measure, ResultsTree, format_provenance


def tiny_png():
    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    raw = b"\x00" + bytes([200, 100, 50]) * 2
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", 2, 1, 8, 2, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))


def put(root, rel, data):
    path = root / rel
    path.parent.mkdir(parents=True, exist_ok=True)
    if isinstance(data, bytes):
        path.write_bytes(data)
    else:
        path.write_text(json.dumps(data))
    return path


def xy(line):
    return np.asarray(line.get_xdata(), float), np.asarray(line.get_ydata(), float)


def legend_texts(ax):
    return [t.get_text() for t in ax.get_legend().get_texts()]


def the_figure(saved):
    """The one figure saved, as _png saves it: PNG at 90 dpi into memory."""
    (s,) = saved
    assert s["format"] == "png" and s["dpi"] == 90
    return s["figure"]


@pytest.fixture
def drawn(saved_figures, monkeypatch):
    """The figures saved (conftest's saved_figures), their layout pass skipped: it moves the axes only, and the
    tests read the artists, not where they sit (test_png_is_a_png_file checks _png lays the figure out)."""
    from matplotlib.figure import Figure as MplFigure

    monkeypatch.setattr(MplFigure, "tight_layout", lambda self, *a, **k: None)
    return saved_figures


@pytest.fixture
def quick_png(monkeypatch):
    """_png without the layout and the encoding (for the tests of captions and notes): the figure closed, b"png"."""
    plt = figures._pyplot()
    drawn = []

    def fake(fig):
        drawn.append(fig)
        plt.close(fig)
        return b"png"

    monkeypatch.setattr(figures, "_png", fake)
    return drawn


def all_missing():
    return {k: Measure() for k in list(pv.__globals__["PAPER"]) + list(derived_values())}


# =============================================================================
# The runs' own figures
# =============================================================================
def test_read_png_takes_png_files_only(tmp_path):
    good = put(tmp_path, "a.png", tiny_png())
    bad = put(tmp_path, "b.png", b"GIF89a....")
    assert figures._read_png(str(good)) == tiny_png()
    assert figures._read_png(str(bad)) is None


def test_run_figures_captions_each_runs_figure_with_its_paper_figure_and_provenance(tmp_path):
    for rel in ("specimen/seed1/specimen.png", "specimen/seed2/specimen.png", "specimen/other/specimen.png",
                "bed/s1/bed.png", "resistance/seed1/resistance.png", "thickness/thickness.png",
                "thickness/t16cm/track.png", "thickness/t8cm/track.png", "speed/speed_spectra.png",
                "resistance/rate_seeds.png", "speed_seeds/speed_seeds.png", "speed/v80kmh/track.png"):
        put(tmp_path, rel, tiny_png())
    put(tmp_path, "specimen/seed1/summary.json", {"resolution": "default", "seed": 1, "wall_time_s": 100.0})
    put(tmp_path, "resistance/seed1/summary.json", {"resolution": "coarse", "seed": 1})
    put(tmp_path, "thickness/t16cm/summary.json", {"seed": 1})
    put(tmp_path, "speed_seeds/v80kmh-seed2/summary.json", {"seed": 2})
    tree = ResultsTree(tmp_path)
    got = figures.run_figures(tree, {"thickness_runs": ["t16cm", "t8cm"], "speed_runs": ["v80kmh"]})
    prov = lambda experiment, runs: format_provenance(tree, experiment, runs)  # noqa: E731
    expected = [
        ("specimen/seed1/specimen.png", "Fig. 4 (§2.1): uniaxial compression, laboratory curve (rebuilt from the "
         "paper's fit) vs our DEM run seed1", "specimen", ["seed1"]),
        ("specimen/seed2/specimen.png", "Fig. 4 (§2.1): uniaxial compression, laboratory curve (rebuilt from the "
         "paper's fit) vs our DEM run seed2", "specimen", ["seed2"]),
        ("bed/s1/bed.png", "Fig. 9 (§2.2): the ballast bed model, run s1", "bed", ["s1"]),
        ("resistance/seed1/resistance.png", "Figs. 5-9 and Eq. 1 (§2.2): longitudinal resistance against sleeper "
         "displacement, run seed1, with the in-situ curve rebuilt from the paper's fit", "resistance", ["seed1"]),
        ("thickness/thickness.png", "Figs. 12-14 (§3.1-3.3): velocity, displacement and stress by layer for "
         "8/16/24 cm of asphalt", "thickness", ["t16cm", "t8cm"]),
        ("thickness/t8cm/track.png", "Figs. 12-14 (§3.1-3.3): load, velocity, displacement and stress of each layer, "
         "thickness run t8cm", "thickness", ["t8cm"]),
        ("thickness/t16cm/track.png", "Figs. 12-14 (§3.1-3.3): load, velocity, displacement and stress of each "
         "layer, thickness run t16cm", "thickness", ["t16cm"]),
        ("speed/speed_spectra.png", "Fig. 16 (§3.4): ballast acceleration spectra at 80/120/160 km/h (SYNTHESIZED "
         "loads)", "speed", ["v80kmh"]),
        ("resistance/rate_seeds.png", "§2.2 push rate over packings: each packing's resistance at the default rate "
         "and at the paper's 1 mm/s, and the level differences against the ±2 % asked", "resistance", ["seed1"]),
        ("speed_seeds/speed_seeds.png", "Fig. 16 (§3.4) over packings: each run's spectrum peak, centroid and peak "
         "acceleration against speed, mean ± SD per speed (SYNTHESIZED loads; with make speed's seed-1 runs)",
         "speed_seeds", ["v80kmh-seed2"]),
        ("speed/v80kmh/track.png", "Figs. 15-16 (§3.4): response to the synthesized train load, speed run v80kmh",
         "speed", ["v80kmh"]),
    ]
    assert [f.source for f in got] == [e[0] for e in expected], "a specimen run that is no seed is left out"
    for fig, (source, caption, experiment, runs) in zip(got, expected):
        assert fig.caption == f"{caption}. {prov(experiment, runs)}.", source
        assert fig.png == tiny_png() and fig.made_here is False
    assert tree.warnings == []


def test_run_figures_without_extras_take_the_runs_from_the_folders(tmp_path):
    put(tmp_path, "thickness/thickness.png", tiny_png())
    put(tmp_path, "speed/speed_spectra.png", tiny_png())
    for run in ("t24cm", "t8cm"):
        put(tmp_path, f"thickness/{run}/summary.json", {"seed": 1})
    put(tmp_path, "speed/v160kmh/summary.json", {"seed": 1})
    tree = ResultsTree(tmp_path)
    got = figures.run_figures(tree)
    assert got[0].caption.endswith(f". {format_provenance(tree, 'thickness', ['t8cm', 't24cm'])}.")
    assert got[1].caption.endswith(f". {format_provenance(tree, 'speed', ['v160kmh'])}.")
    # a sweep figure without any run folder: its provenance is missing
    put(tmp_path / "b", "thickness/thickness.png", tiny_png())
    (fig,) = figures.run_figures(ResultsTree(tmp_path / "b"))
    assert fig.caption.endswith("8/16/24 cm of asphalt. missing.")


def test_a_file_that_is_no_png_is_left_out_with_a_warning(tmp_path):
    put(tmp_path, "bed/s1/bed.png", b"not a png")
    put(tmp_path, "bed/s2/bed.png", tiny_png())
    tree = ResultsTree(tmp_path)
    got = figures.run_figures(tree)
    assert [f.source for f in got] == [os.path.join("bed", "s2", "bed.png")]
    assert tree.warnings == [f"{os.path.join('bed', 's1', 'bed.png')}: not a PNG file; left out"]


# =============================================================================
# The seeds' band and the specimen figure
# =============================================================================
def test_seed_band_on_the_strain_all_seeds_reach():
    a = pd.DataFrame({"strain": [0.04, 0.0, 0.02, np.nan], "stress_MPa": [4.0, 0.0, 2.0, 1.0]})   # unsorted, a NaN
    b = pd.DataFrame({"strain": [0.0, 0.03], "stress_MPa": [0.0, 6.0]})
    short = pd.DataFrame({"strain": [0.01], "stress_MPa": [1.0]})                                  # one point: left out
    grid, mean, low, high = figures.seed_band({"a": a, "b": b, "c": short}, points=4)
    assert grid == pytest.approx([0.0, 0.01, 0.02, 0.03])
    sa, sb = 100 * grid, 200 * grid            # both runs are straight lines from the origin
    assert mean == pytest.approx((sa + sb) / 2) and low == pytest.approx(sa) and high == pytest.approx(sb)
    grid, *_ = figures.seed_band({"a": a})
    assert len(grid) == 200 and grid[-1] == 0.04
    assert figures.seed_band({"c": short}) is None and figures.seed_band({}) is None


def specimen_series():
    return {"seed1": pd.DataFrame({"strain": [0.0, 0.05, 0.1], "stress_MPa": [0.0, 5.0, 3.0]}),
            "seed2": pd.DataFrame({"strain": [0.0, 0.05, 0.08], "stress_MPa": [0.0, 6.0, 4.0]}),
            "seed3": None, "seed4": pd.DataFrame({"strain": [0.0, 1.0]})}


def test_specimen_figure_draws_the_laboratory_curve_the_papers_fit_and_our_seeds(drawn):
    png = figures.specimen_comparison_figure(specimen_series())
    assert png == b"", "the PNG bytes as saved (here: recorded, not written)"
    fig = the_figure(drawn)
    assert tuple(fig.get_size_inches()) == pytest.approx((6.4, 4.2))
    (ax,) = fig.axes
    lab, sim, mean = ax.lines
    e, s = reference_lab_curve()
    assert np.allclose(xy(lab), (e, s)) and lab.get_color() == "k" and lab.get_linestyle() == "-"
    assert lab.get_linewidth() == 2
    e, s = paper_specimen_curve("sim")
    assert np.allclose(xy(sim), (e, s)) and sim.get_linestyle() == "--" and sim.get_linewidth() == 1.5
    grid, m, low, high = figures.seed_band({k: v for k, v in specimen_series().items() if k in ("seed1", "seed2")})
    assert np.allclose(xy(mean), (grid, m)) and mean.get_color() == "C0" and mean.get_linewidth() == 1.8
    assert grid[-1] == 0.08
    (band,) = ax.collections
    vertices = band.get_paths()[0].vertices
    assert vertices[:, 1].max() == pytest.approx(high.max()) and vertices[:, 1].min() == pytest.approx(0.0)
    assert band.get_alpha() == 0.25
    assert legend_texts(ax) == ["laboratory (calibration/specimen/lab_curve.csv)",
                                "paper's PFC2D fit (Table 1, peak 5.42 MPa)", "ours: min-max of 2 seeds",
                                "ours: mean of 2 seeds"]
    assert ax.get_legend().get_texts()[0].get_fontsize() == 7
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("axial strain (-)", "axial stress (MPa)")
    assert ax.get_title() == "Fig. 4: uniaxial compression, our seeds against the laboratory curve"
    assert ax.title.get_fontsize() == 9
    assert ax.get_xlim()[0] == 0 and ax.get_ylim()[0] == 0


def test_specimen_figure_of_one_seed_has_no_band(drawn):
    figures.specimen_comparison_figure({"seed1": specimen_series()["seed1"]})
    (ax,) = the_figure(drawn).axes
    assert not ax.collections
    assert legend_texts(ax)[-1] == "ours: mean of 1 seed"
    assert figures.specimen_comparison_figure({"seed3": None}) is None
    assert figures.specimen_comparison_figure({}) is None
    assert len(drawn) == 1


# =============================================================================
# Resistance, velocity, thickness and speed figures
# =============================================================================
def test_resistance_figure_draws_the_in_situ_curve_the_papers_fit_and_our_runs(drawn):
    runs = {"seed2": pd.DataFrame({"displacement_mm": [0.0, 1.0, 2.0], "resistance_kN": [1.0, 9.0, 12.0]}),
            "seed1": pd.DataFrame({"displacement_mm": [0.0, 1.5], "resistance_kN": [2.0, 8.0]}),
            "seed3": pd.DataFrame({"displacement_mm": [0.0]}), "seed4": None}
    figures.resistance_comparison_figure(runs)
    fig = the_figure(drawn)
    assert tuple(fig.get_size_inches()) == pytest.approx((6.4, 4.2))
    (ax,) = fig.axes
    insitu, sim, one, two = ax.lines
    y, q = reference_insitu_curve()
    assert np.allclose(xy(insitu), (y, q)) and insitu.get_linewidth() == 2 and insitu.get_color() == "k"
    q0, b, z, c, n = eq1_fit("sim")
    assert np.allclose(xy(sim), (y, q0 - b * y ** z + c * y ** (1 / n))) and sim.get_linestyle() == "--"
    assert np.allclose(xy(one), ([0.0, 1.5], [2.0, 8.0])) and np.allclose(xy(two), ([0, 1, 2], [1, 9, 12]))
    assert legend_texts(ax) == [f"in situ: {eq1_label('meas')} (rebuilt)", f"paper's PFC2D: {eq1_label('sim')}",
                                "ours: seed1", "ours: seed2"]
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("sleeper displacement y (mm)", "longitudinal resistance Q (kN)")
    assert ax.get_title() == "Fig. 9 / Eq. 1: longitudinal resistance, ours against the in-situ curve"
    assert ax.get_xlim()[0] == 0
    assert figures.resistance_comparison_figure(None) is None
    assert figures.resistance_comparison_figure({"seed3": runs["seed3"]}) is None


def test_velocity_figure_draws_each_layer_against_table4(drawn):
    t = np.linspace(0.5, 0.9, 41)
    series = pd.DataFrame({"time_s": t, "ballast_velocity_m_s": np.sin(t), "subgrade_velocity_m_s": np.cos(t)})
    figures.velocity_comparison_figure(series)
    fig = the_figure(drawn)
    assert tuple(fig.get_size_inches()) == pytest.approx((6.4, 2 * 1.9))
    top, bottom = fig.axes
    for ax, layer, ours in ((top, "ballast", np.sin(t)), (bottom, "subgrade", np.cos(t))):
        paper, line = ax.lines
        a, f = pv(f"table4.A_{layer}"), pv(f"table4.f_{layer}")
        tt, v = xy(paper)
        assert len(tt) == 600 and tt[0] == 0.0 and tt[-1] == pytest.approx(0.4), "from our first sample on"
        assert v == pytest.approx(-a * (1 - np.cos(2 * np.pi * f * tt)), abs=1e-12)
        assert paper.get_linestyle() == "--" and paper.get_color() == "k"
        assert np.allclose(xy(line), (t - t[0], ours))
        assert legend_texts(ax) == [f"paper Table 4: A={a:g}, f={f:g} Hz", "ours (16 cm)"]
        assert ax.get_ylabel() == f"{layer} v (m/s)"
    assert bottom.get_xlabel() == "time (s)"
    assert top.get_title() == "Fig. 12 / Table 4: vertical velocity (16 cm), ours against the paper's fits"
    # a short record: the paper's curves over at least 0.3 s
    drawn.clear()
    figures.velocity_comparison_figure(pd.DataFrame({"time_s": [1.0, 1.1], "sleeper_velocity_m_s": [0.0, -0.1]}))
    (ax,) = the_figure(drawn).axes
    assert xy(ax.lines[0])[0][-1] == pytest.approx(0.3)


def test_velocity_figure_needs_time_and_a_layer():
    assert figures.velocity_comparison_figure(None) is None
    assert figures.velocity_comparison_figure(pd.DataFrame({"ballast_velocity_m_s": [1.0]})) is None
    assert figures.velocity_comparison_figure(pd.DataFrame({"time_s": [0.0], "other": [1.0]})) is None


def thickness_ours():
    ours = all_missing()
    for i, cm in enumerate(THICKNESSES_CM):
        for j, layer in enumerate(("ballast", "asphalt", "subgrade")):
            ours[f"disp.{cm}.{layer}"] = Measure(value=1.0 + i + 0.1 * j)
            if (cm, layer) != ("24", "subgrade"):
                ours[f"stress.{cm}.{layer}"] = Measure(value=0.2 + 0.01 * i + 0.1 * j)
    return ours


def test_thickness_figure_draws_the_paper_hatched_beside_ours(drawn):
    figures.thickness_comparison_figure(thickness_ours())
    fig = the_figure(drawn)
    assert tuple(fig.get_size_inches()) == pytest.approx((9, 3.6))
    disp, stress = fig.axes
    width = 0.13
    for ax, q, label in ((disp, "disp", "peak displacement (cm)"), (stress, "stress", "peak stress (MPa)")):
        bars = ax.patches
        assert len(bars) == 2 * 3 * 3
        for i, cm in enumerate(THICKNESSES_CM):
            paper, ours = bars[6 * i:6 * i + 3], bars[6 * i + 3:6 * i + 6]
            for k, layer in enumerate(("ballast", "asphalt", "subgrade")):
                centre = k + (i - 1) * 2 * width
                assert paper[k].get_height() == pytest.approx(pv(f"{q}.{cm}.{layer}"))
                assert paper[k].get_x() + width / 2 == pytest.approx(centre - width / 2)
                assert paper[k].get_hatch() == "//" and paper[k].get_alpha() == 0.45
                value = thickness_ours()[f"{q}.{cm}.{layer}"].value
                if value is None:
                    assert np.isnan(ours[k].get_height()), "a missing value is no bar, not zero"
                else:
                    assert ours[k].get_height() == pytest.approx(value)
                assert ours[k].get_x() + width / 2 == pytest.approx(centre + width / 2)
                assert ours[k].get_width() == pytest.approx(width)
        assert [t.get_text() for t in ax.get_xticklabels()] == ["ballast", "asphalt", "subgrade"]
        assert list(ax.get_xticks()) == [0, 1, 2]
        assert ax.get_ylabel() == label
        assert legend_texts(ax) == [f"{who} {cm} cm" for cm in THICKNESSES_CM for who in ("paper", "ours")]
    assert disp.get_title() == "Fig. 13: paper (hatched) vs ours"
    assert stress.get_title() == "Fig. 14: paper (hatched) vs ours"


def test_thickness_figure_needs_one_value_of_ours(drawn):
    assert figures.thickness_comparison_figure(all_missing()) is None
    ours = all_missing()
    ours["stress.24.subgrade"] = Measure(value=0.5)
    assert figures.thickness_comparison_figure(ours) is not None


def test_speed_figure_draws_the_papers_peaks_and_ours_against_speed(drawn):
    ours = all_missing()
    ours["speed.freq_80"], ours["speed.freq_160"] = Measure(value=412.5), Measure(value=931.0)
    ours["speed.amp_120"] = Measure(value=4.6)
    figures.speed_comparison_figure(ours)
    fig = the_figure(drawn)
    assert tuple(fig.get_size_inches()) == pytest.approx((9, 3.4))
    freq, amp = fig.axes
    for ax, k, label, values in ((freq, "freq", "peak frequency (Hz)", [412.5, np.nan, 931.0]),
                                 (amp, "amp", "peak amplitude (g)", [np.nan, 4.6, np.nan])):
        paper, line = ax.lines
        assert np.allclose(xy(paper), ([80, 120, 160], [pv(f"speed.{k}_{v}") for v in SPEEDS_KMH]))
        assert paper.get_marker() == "s" and paper.get_linestyle() == "--"
        assert np.allclose(xy(line), ([80, 120, 160], values), equal_nan=True)
        assert legend_texts(ax) == ["paper", "ours (synthesized loads)"]
        assert (ax.get_xlabel(), ax.get_ylabel()) == ("train speed (km/h)", label)
    assert freq.get_title() == "Fig. 16: spectrum peak vs speed"
    assert figures.speed_comparison_figure(all_missing()) is None


def spectrum_series(f_hz, rows=400, step_s=1e-4):
    t = np.arange(rows) * step_s
    return pd.DataFrame({"time_s": t, "ballast_velocity_m_s": 1e-3 * np.sin(2 * np.pi * f_hz * t)})


def test_spectra_figure_draws_each_speeds_spectrum_above_20_hz_and_the_papers_peaks(drawn):
    from analysis.track import ballast_acceleration_spectrum

    series = {"80": spectrum_series(400.0), "160": spectrum_series(900.0), "120": spectrum_series(5.0, rows=8)}
    figures.spectra_comparison_figure(series)
    fig = the_figure(drawn)
    assert tuple(fig.get_size_inches()) == pytest.approx((6.4, 4.0))
    (ax,) = fig.axes
    s80, p80, p120, s160, p160 = ax.lines
    for line, v in ((s80, "80"), (s160, "160")):
        f, a = ballast_acceleration_spectrum(series[v])
        assert np.allclose(xy(line), (f[f >= 20.0], a[f >= 20.0]))
        assert xy(line)[0].min() >= 20.0 and line.get_linewidth() == 0.6
    for line, v, colour in ((p80, "80", "C0"), (p120, "120", "C1"), (p160, "160", "C2")):
        assert np.allclose(xy(line), ([pv(f"speed.freq_{v}")], [pv(f"speed.amp_{v}")]))
        assert line.get_marker() == "s" and line.get_color() == colour
    assert s80.get_color() == "C0" and s160.get_color() == "C2"
    assert legend_texts(ax) == ["ours 80 km/h (synthesized load)", "paper's peak 80 km/h", "paper's peak 120 km/h",
                                "ours 160 km/h (synthesized load)", "paper's peak 160 km/h"]
    assert ax.get_xscale() == "log" and ax.get_yscale() == "log" and ax.get_ylim()[0] == pytest.approx(1e-3)
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("frequency (Hz)", "ballast acceleration amplitude (g)")
    assert ax.get_title() == "Fig. 16: ballast acceleration spectra, ours against the paper's peaks"


def test_spectra_figure_needs_a_usable_series(drawn):
    assert figures.spectra_comparison_figure(None) is None
    assert figures.spectra_comparison_figure({"80": None, "120": spectrum_series(50.0, rows=8)}) is None
    assert figures.spectra_comparison_figure({"80": pd.DataFrame({"time_s": np.arange(20.0)})}) is None
    # nine rows are enough
    assert figures.spectra_comparison_figure({"80": spectrum_series(50.0, rows=9)}) is not None


# =============================================================================
# The drawn figures' captions and notes
# =============================================================================
def test_drawn_captions_a_figure_and_notes_one_without_data(tmp_path):
    put(tmp_path, "speed/v80kmh/summary.json", {"seed": 1})
    tree = ResultsTree(tmp_path)
    made, notes = figures._drawn(tree, (
        (lambda: b"png", "Fig. 1 (§1), drawn, with more", "a.csv", "speed", ["v80kmh"]),
        (lambda: None, "Fig. 2 (§2), drawn", "b.csv", "speed", []),
    ))
    (fig,) = made
    assert fig.caption == f"Fig. 1 (§1), drawn, with more. {format_provenance(tree, 'speed', ['v80kmh'])}."
    assert (fig.png, fig.source, fig.made_here) == (b"png", "drawn by analysis/report/figures.py from a.csv", True)
    assert notes == ["Fig. 2 (§2): missing (no b.csv)"]


def test_headline_figures_in_their_order_with_captions(tmp_path, quick_png):
    extras = {"specimen_series": specimen_series(), "specimen_runs": ["seed1", "seed2"],
              "resistance_series": {"seed1": pd.DataFrame({"displacement_mm": [0.0, 1.0], "resistance_kN": [1, 2]})},
              "resistance_runs": ["seed1"], "thickness_series_16": None, "thickness_run_16": "t16cm",
              "speed_series": {"80": spectrum_series(400.0)}, "speed_runs": ["v80kmh"]}
    tree = ResultsTree(tmp_path)
    made, notes = figures.headline_figures(tree, all_missing(), extras)
    assert [f.caption.split(" (")[0].split(" /")[0] for f in made] == ["Fig. 4", "Fig. 9", "Fig. 16"]
    assert figures.HEADLINE_FIGURES == ("Fig. 4", "Fig. 9", "Fig. 12", "Fig. 16")
    assert made[0].caption.startswith("Fig. 4 / Table 1 (§2.1), drawn by the report: the mean stress-strain curve of "
                                      "our 3 seed(s) and their min-max band")
    assert made[0].caption.endswith(f"(ε/εp)^-1.18. {format_provenance(tree, 'specimen', ['seed1', 'seed2'])}.")
    assert made[0].source == "drawn by analysis/report/figures.py from specimen series.csv"
    assert made[1].source == "drawn by analysis/report/figures.py from resistance series.csv"
    assert "Q = 8.59 - 17.55y + 30.01y^(3/4)" in made[1].caption
    assert made[1].caption.endswith(f". {format_provenance(tree, 'resistance', ['seed1'])}.")
    assert made[2].source == "drawn by analysis/report/figures.py from speed series.csv"
    assert made[2].caption.endswith(f". {format_provenance(tree, 'speed', ['v80kmh'])}.")
    assert notes == ["Fig. 12 / Table 4 (§3.1): missing (no thickness 16 cm series.csv)"]
    assert len(quick_png) == 3 and all(f.png == b"png" for f in made)


def test_headline_figures_of_nothing_are_notes(tmp_path):
    made, notes = figures.headline_figures(ResultsTree(tmp_path), all_missing(), {})
    assert made == []
    assert notes == ["Fig. 4 / Table 1 (§2.1): missing (no specimen series.csv)",
                     "Fig. 9 / Eq. 1 (§2.2): missing (no resistance series.csv)",
                     "Fig. 12 / Table 4 (§3.1): missing (no thickness 16 cm series.csv)",
                     "Fig. 16 (§3.4): missing (no speed series.csv)"]


def test_velocity_headline_names_the_16_cm_run(tmp_path, quick_png):
    put(tmp_path, "thickness/t16cm/summary.json", {"seed": 1})
    tree = ResultsTree(tmp_path)
    series = pd.DataFrame({"time_s": [0.0, 0.1, 0.2], "ballast_velocity_m_s": [0.0, -0.1, 0.0]})
    made, _ = figures.headline_figures(tree, all_missing(), {"thickness_series_16": series,
                                                             "thickness_run_16": "t16cm"})
    (fig,) = made
    assert fig.caption.startswith("Fig. 12 / Table 4 (§3.1), drawn by the report: our velocity records (16 cm run)")
    assert fig.caption.endswith(f". {format_provenance(tree, 'thickness', ['t16cm'])}.")
    assert fig.source == "drawn by analysis/report/figures.py from thickness 16 cm series.csv"


def test_comparison_figures_captions_and_notes(tmp_path, quick_png):
    for run in ("t8cm", "v80kmh"):
        put(tmp_path, f"{'thickness' if run[0] == 't' else 'speed'}/{run}/summary.json", {"seed": 1})
    tree = ResultsTree(tmp_path)
    ours = thickness_ours()
    made, notes = figures.comparison_figures(tree, ours, {"thickness_runs": ["t8cm"], "speed_runs": ["v80kmh"]})
    (fig,) = made
    assert fig.caption == ("Figs. 13-14 (§3.2-3.3), drawn by the report: the paper's displacements and stresses "
                           f"(hatched) beside ours. {format_provenance(tree, 'thickness', ['t8cm'])}.")
    assert fig.source == "drawn by analysis/report/figures.py from thickness/summary.json"
    assert notes == ["Fig. 16 (§3.4): missing (no speed/summary.json)"]
    ours["speed.freq_80"] = Measure(value=400.0)
    made, notes = figures.comparison_figures(tree, ours, {"speed_runs": ["v80kmh"]})
    assert notes == [] and made[1].caption == (
        "Fig. 16 (§3.4), drawn by the report: spectrum peak frequency and amplitude against speed, paper and ours "
        f"(our loads are synthesized). {format_provenance(tree, 'speed', ['v80kmh'])}.")
    assert made[0].caption.endswith("beside ours. missing.")
    assert made[1].source == "drawn by analysis/report/figures.py from speed/summary.json"


def test_png_is_a_png_file():
    plt = figures._pyplot()
    import matplotlib

    assert matplotlib.get_backend().lower() == "agg"
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1])
    ax.set_ylabel("a label the default margins would cut", fontsize=30)
    before = fig.subplotpars.left
    png = figures._png(fig)
    assert png.startswith(b"\x89PNG\r\n\x1a\n")
    assert fig.subplotpars.left != before, "laid out before it is saved"
    assert fig.number not in plt.get_fignums(), "the figure is closed"


def test_run_figures_of_experiments_without_their_sweep_figures(tmp_path):
    # the experiments' folders exist, their sweep figures do not: only the runs' own figures are listed
    for rel in ("thickness/t16cm/track.png", "speed/v80kmh/track.png", "resistance/seed1/resistance.png"):
        put(tmp_path, rel, tiny_png())
    put(tmp_path, "speed_seeds/v80kmh-seed2/summary.json", {"seed": 2})
    got = figures.run_figures(ResultsTree(tmp_path))
    assert [f.source for f in got] == ["resistance/seed1/resistance.png", "thickness/t16cm/track.png",
                                       "speed/v80kmh/track.png"]


def test_the_paired_figures_sit_side_by_side_with_the_sweeps_colours(drawn):
    from matplotlib.colors import to_rgba

    ours = thickness_ours()
    ours["speed.freq_80"] = Measure(value=412.5)
    figures.thickness_comparison_figure(ours)
    figures.speed_comparison_figure(ours)
    thickness, speed = (s["figure"] for s in drawn)
    for fig in (thickness, speed):
        left, right = (ax.get_position() for ax in fig.axes)
        assert left.x1 <= right.x0 and left.y0 == pytest.approx(right.y0), "one row of two panels"
    for ax in thickness.axes:
        for i in range(len(THICKNESSES_CM)):
            paper, mine = ax.patches[6 * i], ax.patches[6 * i + 3]
            assert paper.get_facecolor() == pytest.approx(to_rgba(f"C{i}", 0.45))
            assert mine.get_facecolor() == pytest.approx(to_rgba(f"C{i}"))
        assert all(t.get_fontsize() == 6 for t in ax.get_legend().get_texts())
    for ax in speed.axes:
        line = ax.lines[1]
        assert (line.get_color(), line.get_marker(), line.get_linestyle()) == ("C0", "o", "-")
        assert all(t.get_fontsize() == 7 for t in ax.get_legend().get_texts())
    assert speed.axes[0].title.get_fontsize() == 9 and thickness.axes[0].title.get_fontsize() == 9


def test_the_seeds_band_spans_their_lowest_to_highest_curve_and_the_lines_styles(drawn):
    figures.specimen_comparison_figure(specimen_series())
    t = np.linspace(0.0, 0.4, 41)
    figures.velocity_comparison_figure(pd.DataFrame({"time_s": t, "ballast_velocity_m_s": np.sin(t),
                                                     "asphalt_velocity_m_s": np.cos(t)}))
    figures.resistance_comparison_figure({"seed1": pd.DataFrame({"displacement_mm": [0.0, 1.0],
                                                                 "resistance_kN": [1.0, 2.0]})})
    specimen, velocity, resistance = (s["figure"] for s in drawn)
    (ax,) = specimen.axes
    grid, _, low, high = figures.seed_band({k: v for k, v in specimen_series().items() if k in ("seed1", "seed2")})
    vertices = ax.collections[0].get_paths()[0].vertices
    on_grid = {round(x, 12): [] for x in grid}
    for x, y in vertices:
        on_grid.setdefault(round(x, 12), []).append(y)
    for x, lo, hi in zip(grid, low, high):
        ys = on_grid[round(x, 12)]
        assert min(ys) == pytest.approx(lo) and max(ys) == pytest.approx(hi)
    assert ax.collections[0].get_linewidth() == pytest.approx([0.0])
    assert ax.lines[1].get_linewidth() == 1.5
    top, bottom = velocity.axes
    assert top.get_shared_x_axes().joined(top, bottom), "one time axis"
    for a in (top, bottom):
        assert [line.get_linewidth() for line in a.lines] == [1.2, 1.0]
        assert a.yaxis.label.get_fontsize() == 8 and a.get_legend()._loc == 4     # lower right
        assert all(x.get_fontsize() == 7 for x in a.get_legend().get_texts())
    assert top.title.get_fontsize() == 9
    (ax,) = resistance.axes
    assert [line.get_linewidth() for line in ax.lines] == [2.0, 1.5, 1.0]
    assert all(x.get_fontsize() == 7 for x in ax.get_legend().get_texts()) and ax.title.get_fontsize() == 9
