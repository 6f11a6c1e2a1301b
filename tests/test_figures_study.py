"""The study's other figures in-process (analysis/figures.py): the bed, the spectra, the track's and the
thickness study's curves, the speed ensemble and the closed loop's figure, read from their artists.

As in tests/test_figures.py, each figure is captured as it is saved (conftest's ``saved_figures``): the tests
check what is drawn against the data given, the axes' labels and limits, the legends and the styles, not
the pixels. One test saves a figure for real, to see the file written and the figure closed.
"""
import matplotlib.colors as mcolors
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest

from analysis import figures
from conftest import only_figure


def _xy(line):
    return np.asarray(line.get_xdata(), float), np.asarray(line.get_ydata(), float)


def _legend(ax):
    return [t.get_text() for t in ax.get_legend().get_texts()]


def _legend_size(ax):
    return {t.get_fontsize() for t in ax.get_legend().get_texts()}


def _rgba(colour, alpha=None):
    return tuple(mcolors.to_rgba(colour, alpha))


# ---- the bed (Figure 9) ---------------------------------------------------------------------------------

def _particles(width_m, height_m, x0=0.5):
    """Three layers' bodies and one of no drawn layer (a wall), spanning width_m x height_m from (x0, 0.05 m)."""
    rows = [("subgrade", x0, 0.05, 0.02), ("subgrade", x0 + width_m, 0.06, 0.025),
            ("ballast", x0 + 0.5 * width_m, 0.2, 0.03), ("sleepers", x0 + 0.3 * width_m, 0.05 + height_m, 0.01),
            ("wall", x0 + 0.1, 0.1, 0.5)]
    return pd.DataFrame(rows, columns=["layer", "x_m", "y_m", "radius_m"])


def test_the_bed_figure_draws_every_body_of_each_layer_as_a_disk_in_the_layers_colour(tmp_path, saved_figures):
    particles = _particles(1.0, 0.4)
    figures.bed_figure(particles, str(tmp_path / "bed.png"), title="bed smoke")
    # 3 + 3 x the bed's width by 1.2 + 3 x its height (inches)
    fig = only_figure(saved_figures, str(tmp_path / "bed.png"), (3 + 3 * 1.0, 1.2 + 3 * 0.4))
    (ax,) = fig.axes
    # one collection per layer, in the colours' order, empty layers included; the wall is no layer drawn
    assert [c.get_label() for c in ax.collections] == list(figures.LAYER_COLOURS)
    for collection, (layer, colour) in zip(ax.collections, figures.LAYER_COLOURS.items()):
        sel = particles[particles["layer"] == layer]
        disks = np.array([(b.x0 + b.width / 2, b.y0 + b.height / 2, b.width / 2, b.height / 2)
                          for b in (p.get_extents() for p in collection.get_paths())]).reshape(-1, 4)
        expected = np.array([(x, y, r, r) for x, y, r in zip(sel["x_m"], sel["y_m"], sel["radius_m"])]).reshape(-1, 4)
        assert disks.shape == expected.shape and np.allclose(disks, expected), layer
        assert np.allclose(collection.get_facecolor(), [_rgba(colour, 0.9)]), layer
        assert len(collection.get_edgecolor()) == 0 and collection.get_alpha() == 0.9, "no edge, translucent"
    # the bodies' centres with 5 cm each side, from the floor to 10 cm above the highest centre
    xs = particles["x_m"]
    assert ax.get_xlim() == pytest.approx((xs.min() - 0.05, xs.max() + 0.05))
    assert ax.get_ylim() == pytest.approx((0.0, particles["y_m"].max() + 0.1))
    assert ax.get_aspect() == 1.0, "drawn to scale"
    assert (ax.get_xlabel(), ax.get_ylabel(), ax.get_title()) == ("x along the track (m)", "y (m)", "bed smoke")
    assert ax.title.get_fontsize() == 9


def test_a_long_bed_is_drawn_at_most_16_inches_wide_and_its_title_by_default(tmp_path, saved_figures):
    particles = _particles(6.0, 0.4)
    width = particles["x_m"].max() - particles["x_m"].min()
    assert 3 + 3 * width > 16
    figures.bed_figure(particles, str(tmp_path / "bed.png"))
    fig = only_figure(saved_figures, str(tmp_path / "bed.png"), (16, 1.2 + 3 * 0.4))
    assert fig.axes[0].get_title() == "ballast bed"


# ---- one spectrum (Figure 16) -----------------------------------------------------------------------------

def test_the_spectrum_figure_draws_the_spectrum_and_marks_its_peak(tmp_path, saved_figures):
    freqs = np.linspace(0.0, 200.0, 41)
    amps = 0.5 * np.exp(-((freqs - 35.0) / 20.0) ** 2)
    peak = {"peak_frequency_hz": 32.84, "peak_amplitude_g": 0.534567}
    figures.spectrum_figure(freqs, amps, peak, str(tmp_path / "sp.png"), title="from ballast_acc")
    fig = only_figure(saved_figures, str(tmp_path / "sp.png"), (6.4, 4.0))
    (ax,) = fig.axes
    spectrum, mark = ax.lines
    assert np.allclose(_xy(spectrum), (freqs, amps))
    assert (spectrum.get_linestyle(), spectrum.get_color(), spectrum.get_linewidth()) == ("-", "tab:blue", 1)
    assert np.allclose(_xy(mark), ([32.84], [0.534567]))
    assert (mark.get_marker(), mark.get_linestyle(), mark.get_color()) == ("v", "None", "tab:red")
    assert _legend(ax) == ["peak 0.535 g at 32.8 Hz"] and _legend_size(ax) == {8.0}
    assert (ax.get_xlabel(), ax.get_ylabel(), ax.get_title()) == (
        "frequency (Hz)", "acceleration amplitude (g)", "from ballast_acc")
    assert ax.get_xlim()[0] == 0.0 and ax.get_ylim()[0] == 0.0


def test_the_spectrum_figures_default_title(tmp_path, saved_figures):
    figures.spectrum_figure([0.0, 1.0], [0.0, 1.0], {"peak_frequency_hz": 1.0, "peak_amplitude_g": 1.0},
                            str(tmp_path / "sp.png"))
    assert saved_figures[0]["figure"].axes[0].get_title() == "acceleration spectrum"


# ---- the track's curves (Figures 12-14) -------------------------------------------------------------------

LAYERS = ("sleeper", "ballast", "subgrade")


def _track_series(shift=0.0):
    t = np.linspace(0.0, 0.2, 21)
    data = {"time_s": t, "load_kN": -50.0 * np.sin(np.pi * t / 0.2)}
    for k, layer in enumerate(LAYERS):
        data[f"{layer}_velocity_m_s"] = (k + 1) * 0.1 * np.sin(2 * np.pi * 10 * t) + shift
        data[f"{layer}_displacement_mm"] = (k + 1) * 2.0 * t + shift
        data[f"{layer}_stress_MPa"] = (k + 1) * 0.05 + t + shift
    return pd.DataFrame(data)


def test_the_track_figure_draws_the_load_and_each_layers_velocity_displacement_and_stress(tmp_path, saved_figures):
    series = _track_series()
    figures.track_figure(series, LAYERS, str(tmp_path / "track.png"), title="thickness t16")
    fig = only_figure(saved_figures, str(tmp_path / "track.png"), (8, 10))
    load, velocity, displacement, stress = fig.axes
    (line,) = load.lines
    assert np.allclose(_xy(line), (series["time_s"], series["load_kN"])) and line.get_color() == "k"
    for ax, quantity in ((velocity, "velocity_m_s"), (displacement, "displacement_mm"), (stress, "stress_MPa")):
        assert [ln.get_label() for ln in ax.lines] == list(LAYERS)
        for ln, layer in zip(ax.lines, LAYERS):
            assert np.allclose(_xy(ln), (series["time_s"], series[f"{layer}_{quantity}"])), (quantity, layer)
    assert [ax.get_ylabel() for ax in fig.axes] == [
        "load (kN, up +)", "vertical velocity (m/s)", "vertical displacement (mm)", "vertical stress (MPa, compr. +)"]
    assert [ax.get_xlabel() for ax in fig.axes] == ["", "", "", "time (s)"]
    assert [ax.get_title() for ax in fig.axes] == ["thickness t16", "", "", ""]
    # one legend, on the velocities, naming the layers
    assert [ax.get_legend() is not None for ax in fig.axes] == [False, True, False, False]
    assert _legend(velocity) == list(LAYERS) and _legend_size(velocity) == {8.0}
    assert all(load.get_shared_x_axes().joined(load, ax) for ax in fig.axes[1:]), "one time axis"


def test_the_track_figures_default_title(tmp_path, saved_figures):
    figures.track_figure(_track_series(), LAYERS[:1], str(tmp_path / "track.png"))
    assert saved_figures[0]["figure"].axes[0].get_title() == "track dynamics"


# ---- the thickness study (Figures 12-14 side by side) --------------------------------------------------------

def test_the_thickness_figure_draws_a_column_per_layer_a_row_per_quantity_and_a_curve_per_thickness(
        tmp_path, saved_figures):
    layers = LAYERS[:2]
    # given out of order: drawn thinnest first
    by_cm = {24.0: _track_series(3.0), 8.0: _track_series(1.0), 16.0: _track_series(2.0)}
    figures.thickness_figure(by_cm, layers, str(tmp_path / "th.png"), title="asphalt 8/16/24")
    fig = only_figure(saved_figures, str(tmp_path / "th.png"), (4 * len(layers), 9))
    axes = np.array(fig.axes).reshape(3, len(layers))
    rows = (("velocity_m_s", "velocity (m/s)"), ("displacement_mm", "displacement (mm)"),
            ("stress_MPa", "stress (MPa, compr. +)"))
    for i, (quantity, label) in enumerate(rows):
        for j, layer in enumerate(layers):
            ax = axes[i, j]
            assert [ln.get_label() for ln in ax.lines] == ["8 cm", "16 cm", "24 cm"]
            for ln, cm in zip(ax.lines, (8.0, 16.0, 24.0)):
                assert np.allclose(_xy(ln), (by_cm[cm]["time_s"], by_cm[cm][f"{layer}_{quantity}"])), (quantity, cm)
            assert ax.get_ylabel() == f"{layer} {label}"
            assert ax.get_xlabel() == ("time (s)" if i == 2 else "")
    assert [ax.get_legend() is not None for ax in fig.axes] == [True] + [False] * (len(fig.axes) - 1)
    assert _legend(axes[0, 0]) == ["8 cm", "16 cm", "24 cm"] and _legend_size(axes[0, 0]) == {8.0}
    assert fig._suptitle.get_text() == "asphalt 8/16/24"
    assert all(axes[0, 0].get_shared_x_axes().joined(axes[0, 0], ax) for ax in fig.axes[1:]), "one time axis"


def test_the_thickness_figure_of_one_layer_is_one_column(tmp_path, saved_figures):
    # matplotlib squeezes a 3 x 1 grid to a 1-D array of axes: the figure must still index it as rows x columns
    figures.thickness_figure({8.0: _track_series(1.0)}, LAYERS[:1], str(tmp_path / "th.png"))
    fig = only_figure(saved_figures, str(tmp_path / "th.png"), (4, 9))
    assert [ax.get_ylabel() for ax in fig.axes] == [f"{LAYERS[0]} velocity (m/s)", f"{LAYERS[0]} displacement (mm)",
                                                    f"{LAYERS[0]} stress (MPa, compr. +)"]
    assert [ax.get_xlabel() for ax in fig.axes] == ["", "", "time (s)"]


def test_the_thickness_figures_default_title_and_width(tmp_path, saved_figures):
    figures.thickness_figure({16: _track_series()}, LAYERS, str(tmp_path / "th.png"))
    fig = only_figure(saved_figures, str(tmp_path / "th.png"), (4 * 3, 9))
    assert fig._suptitle.get_text() == "asphalt layer thickness (Figures 12-14)"


# ---- the speed study's spectra ----------------------------------------------------------------------------

def test_the_speed_spectra_figure_draws_one_spectrum_per_speed_slowest_first(tmp_path, saved_figures):
    f = np.linspace(0.0, 100.0, 11)
    spectra = {160.0: (f, 3 * f), 80.0: (f, f), 120.0: (f[:5], 2 * f[:5])}
    figures.speed_spectra_figure(spectra, str(tmp_path / "ss.png"), title="ballast, 3 speeds")
    fig = only_figure(saved_figures, str(tmp_path / "ss.png"), (8, 4.5))
    (ax,) = fig.axes
    assert [ln.get_label() for ln in ax.lines] == ["80 km/h", "120 km/h", "160 km/h"]
    for ln, kmh in zip(ax.lines, (80.0, 120.0, 160.0)):
        assert np.allclose(_xy(ln), spectra[kmh]) and ln.get_linewidth() == 0.8
    assert _legend(ax) == ["80 km/h", "120 km/h", "160 km/h"]
    assert (ax.get_xlabel(), ax.get_ylabel(), ax.get_title()) == (
        "frequency (Hz)", "amplitude (g)", "ballast, 3 speeds")


def test_the_speed_spectra_figures_default_title(tmp_path, saved_figures):
    figures.speed_spectra_figure({80: ([0.0, 1.0], [0.0, 1.0])}, str(tmp_path / "ss.png"))
    assert saved_figures[0]["figure"].axes[0].get_title() == "ballast acceleration spectrum (Figure 16)"


def _ensemble():
    """Three speeds keyed as the ensemble's JSON keys them (strings), given out of numeric order."""
    def entry(values):
        values = np.asarray(values, float)
        return {"mean": float(values.mean()), "sd": float(values.std(ddof=1)) if len(values) > 1 else None,
                "values": values.tolist()}
    return {"by_speed_kmh": {
        "160": {"peak_frequency_hz": entry([34.0, 38.0]), "centroid_frequency_hz": entry([110.0, 122.0]),
                "peak_acceleration_g": entry([0.6, 0.74])},
        "80": {"peak_frequency_hz": entry([30.0, 36.0]), "centroid_frequency_hz": entry([80.0]),
               "peak_acceleration_g": entry([0.5, 0.56])},
        "120": {"peak_frequency_hz": entry([40.0, 44.0]), "centroid_frequency_hz": entry([200.0, 224.0]),
                "peak_acceleration_g": entry([0.3, 0.44])}}}


def test_the_speed_ensemble_figure_draws_every_run_and_the_mean_and_sd_per_speed(tmp_path, saved_figures):
    ensemble = _ensemble()
    figures.speed_ensemble_figure(ensemble, str(tmp_path / "se.png"))
    fig = only_figure(saved_figures, str(tmp_path / "se.png"), (10, 4.2))
    left, right = fig.axes
    speeds = ["80", "120", "160"]  # by speed, not as strings sort
    panels = ((left, "peak_frequency_hz", "tab:blue", "peak"), (left, "centroid_frequency_hz", "tab:red", "centroid"),
              (right, "peak_acceleration_g", "tab:green", "peak"))
    containers = {id(left): list(left.containers), id(right): list(right.containers)}
    dots = {id(left): [ln for ln in left.lines if ln.get_marker() == "o"],
            id(right): [ln for ln in right.lines if ln.get_marker() == "o"]}
    for ax, key, colour, label in panels:
        by = ensemble["by_speed_kmh"]
        # each run's value a translucent dot at its speed
        for v in speeds:
            dot = dots[id(ax)].pop(0)
            values = by[v][key]["values"]
            assert np.allclose(_xy(dot), ([float(v)] * len(values), values)), (key, v)
            assert dot.get_linestyle() == "None" and dot.get_markersize() == 4 and dot.get_alpha() == 0.45
            assert dot.get_color() == colour
        # the mean per speed, with its SD as the bar (none for a single run: a bar of zero)
        bar = containers[id(ax)].pop(0)
        assert bar.get_label() == f"{label}: mean ± SD over packings"
        mean_line, caps, (segments,) = bar.lines
        assert np.allclose(_xy(mean_line), ([80.0, 120.0, 160.0], [by[v][key]["mean"] for v in speeds]))
        assert mean_line.get_marker() == "s" and mean_line.get_color() == colour
        sds = [by[v][key]["sd"] or 0.0 for v in speeds]
        ends = np.array([s[:, 1] for s in segments.get_segments()])
        means = np.array([by[v][key]["mean"] for v in speeds])
        assert np.allclose(ends[:, 0], means - sds) and np.allclose(ends[:, 1], means + sds)
        assert len(caps) == 2 and all(c.get_markersize() == 2 * 4 for c in caps), "caps of 4 points"
    assert _legend(left) == ["peak: mean ± SD over packings", "centroid: mean ± SD over packings"]
    assert _legend(right) == ["peak: mean ± SD over packings"]
    assert _legend_size(left) == _legend_size(right) == {8.0}
    assert (left.get_ylabel(), right.get_ylabel()) == ("frequency (Hz)", "ballast acceleration peak (g)")
    assert left.get_xlabel() == right.get_xlabel() == "train speed (km/h)"
    assert fig._suptitle.get_text() == "ballast acceleration spectrum over packings (synthesized loads)"
    assert right.get_position().x0 > left.get_position().x1, "the two panels side by side"


# ---- the closed loop's figure -----------------------------------------------------------------------------

def test_the_loop_figure_draws_the_three_curves_and_both_residuals(tmp_path, saved_figures):
    x = np.linspace(0.5, 4.5, 9)  # not the samples' indices
    measured, baseline, after = 2.0 * x, x, 1.8 * x + np.where(x > 3.0, np.nan, 0.0)
    figures.loop_figure(x, measured, baseline, after, "displacement (mm)", "resistance (kN)", str(tmp_path / "l.png"),
                        title="resistance loop", after_label="uplift restraint", after_residual_label="left after")
    fig = only_figure(saved_figures, str(tmp_path / "l.png"), (6.4, 6.0))
    top, bottom = fig.axes
    m, b, a = top.lines
    for line, y in ((m, measured), (b, baseline), (a, after)):
        xx, yy = _xy(line)
        assert np.array_equal(xx, x) and np.allclose(yy, y, equal_nan=True)
    assert (m.get_color(), m.get_linestyle(), m.get_linewidth()) == ("k", "-", 2)
    assert (b.get_color(), b.get_linestyle()) == ("tab:blue", "-")
    assert (a.get_color(), a.get_linestyle()) == ("tab:red", "--")
    assert _legend(top) == ["measured / reference", "model: paper's baseline", "model: uplift restraint"]
    assert (top.get_ylabel(), top.get_title(), top.get_xlabel()) == ("resistance (kN)", "resistance loop", "")
    zero, before, left = bottom.lines
    assert np.allclose(zero.get_ydata(), [0, 0]) and zero.get_color() == "0.6" and zero.get_linewidth() == 0.8
    assert np.array_equal(_xy(before)[0], x) and np.allclose(_xy(before)[1], measured - baseline)
    assert np.array_equal(_xy(left)[0], x) and np.allclose(_xy(left)[1], measured - after, equal_nan=True)
    assert (before.get_color(), before.get_linestyle(), left.get_color(), left.get_linestyle()) == (
        "tab:blue", "-", "tab:red", "--")
    assert _legend(bottom) == ["residual before", "left after"]
    assert _legend_size(top) == _legend_size(bottom) == {8.0}
    assert (bottom.get_xlabel(), bottom.get_ylabel()) == ("displacement (mm)", "measured - model (resistance (kN))")
    assert top.get_shared_x_axes().joined(top, bottom)
    # the curves twice as tall as the residuals
    assert top.get_position().height == pytest.approx(2 * bottom.get_position().height, rel=0.02)


def test_the_loop_figures_default_labels(tmp_path, saved_figures):
    x = np.array([0.0, 1.0])
    figures.loop_figure(x, x, x, x, "t", "v", str(tmp_path / "l.png"))
    top, bottom = saved_figures[0]["figure"].axes
    assert top.get_title() == "closed loop"
    assert _legend(top)[-1] == "model: with the effect" and _legend(bottom)[-1] == "residual after"


# ---- saving ----------------------------------------------------------------------------------------------

def test_a_figure_is_written_at_120_dpi_and_closed(tmp_path):
    open_before = set(plt.get_fignums())
    path = tmp_path / "sp.png"
    figures.spectrum_figure([0.0, 10.0], [0.0, 1.0], {"peak_frequency_hz": 10.0, "peak_amplitude_g": 1.0}, str(path))
    assert set(plt.get_fignums()) == open_before, "the figure is closed once saved"
    head = path.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n"
    width, height = int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")
    assert (width, height) == (round(6.4 * 120), round(4.0 * 120))


# ---- the rate test over packings: what tests/test_figures.py leaves out -------------------------------------

def test_the_rate_figures_styles_panels_and_reference_lines(tmp_path, saved_figures):
    y = np.array([0.5, 1.5, 2.5])  # not the samples' indices
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    smoothed = [(y, y + k, y + 2 * k) for k in range(2)]
    result = {"tolerance": 0.03, "pairs": [{"level_difference": 0.01}, {"level_difference": -0.02}],
              "level_difference_ci": (-0.02, 0.01), "level_difference_mean": -0.005, "confidence": 0.9,
              "equivalent_within_tolerance": True}
    figures.rate_seeds_figure(smoothed, result, str(tmp_path / "q.png"))
    fig = only_figure(saved_figures, str(tmp_path / "q.png"), (10, 4.2))
    left, right = fig.axes
    # each packing's curves on the displacement grid, in the colour cycle's k-th colour
    for k, (yy, fast, slow) in enumerate(smoothed):
        s, f = left.lines[2 * k], left.lines[2 * k + 1]
        assert np.array_equal(_xy(s)[0], yy) and np.array_equal(_xy(f)[0], yy)
        assert s.get_color() == f.get_color() == colours[k]
    assert _legend_size(left) == _legend_size(right) == {7.0}
    # the left panel 3/2 as wide as the right one
    assert left.get_position().width / right.get_position().width == pytest.approx(1.5, rel=0.05)
    # the tolerance band light grey, the zero line mid grey and thin
    band = right.patches[0]
    assert _rgba(band.get_facecolor()) == _rgba("0.85")
    zero = right.lines[0]
    assert np.allclose(zero.get_ydata(), [0, 0]) and zero.get_color() == "0.5" and zero.get_linewidth() == 0.8
    dots = right.lines[1]
    assert dots.get_marker() == "o" and dots.get_linestyle() == "None" and dots.get_color() == "tab:blue"
    # the mean a red square with its interval capped (caps of 5 points)
    (mean_bar,) = right.containers
    mean_line, caps, _ = mean_bar.lines
    assert mean_line.get_marker() == "s" and mean_line.get_linestyle() == "None" and mean_line.get_color() == "tab:red"
    assert len(caps) == 2 and all(c.get_markersize() == 2 * 5 for c in caps)
    assert np.allclose([c.get_ydata()[0] for c in caps], [-2.0, 1.0])
    assert {t.get_fontsize() for t in right.get_xticklabels()} == {8.0}
