"""Figures of the report: the PNG files the runs wrote, each captioned with the paper figure it reproduces
(:func:`run_figures`), and the comparison figures drawn here from the series files, ours beside the paper's
curves (:func:`comparison_figures`)."""
import os
from dataclasses import dataclass
from io import BytesIO

import numpy as np

from analysis import layout
from analysis.paper import LAYERS, SPEEDS_KMH, THICKNESSES_CM, eq1_label
from analysis.paper import eq1_fit as paper_resistance_fit
from analysis.paper import value as paper_value
from analysis.report.derived import MISSING, eq1, paper_specimen_curve, table4_curve
from analysis.report.measures import reference_insitu_curve, reference_lab_curve
from analysis.report.tree import _runs_with, format_provenance


@dataclass
class Figure:
    """A figure for the report: PNG bytes, caption, and where it came from."""

    caption: str
    png: bytes
    source: str
    made_here: bool = False


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _png(fig):
    plt = _pyplot()
    buf = BytesIO()
    fig.tight_layout()
    fig.savefig(buf, format="png", dpi=90)
    plt.close(fig)
    return buf.getvalue()


def _read_png(path):
    with open(path, "rb") as stream:
        data = stream.read()
    return data if data.startswith(b"\x89PNG") else None


def run_figures(tree, extras=None):
    """Every figure the runs wrote, each captioned with the paper figure it reproduces (list of Figure).

    ``extras`` (from :func:`collect_ours`) gives the runs behind the sweep figures, in sweep order.
    """
    extras = extras or {}
    specs = []
    for run in _runs_with(tree, "specimen", "specimen.png"):
        path = tree.path("specimen", run, "specimen.png")
        if run.startswith("seed"):
            specs.append((path, f"Fig. 4 (§2.1): uniaxial compression, laboratory curve (rebuilt from the paper's fit) "
                                f"vs our DEM run {run}", "specimen", run))
    for run in _runs_with(tree, "bed", "bed.png"):
        path = tree.path("bed", run, "bed.png")
        specs.append((path, f"Fig. 9 (§2.2): the ballast bed model, run {run}", "bed", run))
    for run in _runs_with(tree, "resistance", "resistance.png"):
        path = tree.path("resistance", run, "resistance.png")
        specs.append((path, f"Figs. 5-9 and Eq. 1 (§2.2): longitudinal resistance against sleeper displacement, run "
                            f"{run}, with the in-situ curve rebuilt from the paper's fit", "resistance", run))
    if tree.exists("thickness", "thickness.png"):
        runs = extras.get("thickness_runs") or _runs_with(tree, "thickness", layout.SUMMARY_FILE)
        specs.append((tree.path("thickness", "thickness.png"),
                      "Figs. 12-14 (§3.1-3.3): velocity, displacement and stress by layer for 8/16/24 cm of asphalt",
                      "thickness", runs))
    for run in _runs_with(tree, "thickness", "track.png"):
        path = tree.path("thickness", run, "track.png")
        specs.append((path, f"Figs. 12-14 (§3.1-3.3): load, velocity, displacement and stress of each layer, "
                            f"thickness run {run}", "thickness", run))
    if tree.exists("speed", "speed_spectra.png"):
        runs = extras.get("speed_runs") or _runs_with(tree, "speed", layout.SUMMARY_FILE)
        specs.append((tree.path("speed", "speed_spectra.png"),
                      "Fig. 16 (§3.4): ballast acceleration spectra at 80/120/160 km/h (SYNTHESIZED loads)",
                      "speed", runs))
    if tree.exists("resistance", "rate_seeds.png"):
        specs.append((tree.path("resistance", "rate_seeds.png"),
                      "§2.2 push rate over packings: each packing's resistance at the default rate and at the paper's "
                      "1 mm/s, and the level differences against the ±2 % asked", "resistance",
                      _runs_with(tree, "resistance", layout.SUMMARY_FILE)))
    if tree.exists("speed_seeds", "speed_seeds.png"):
        specs.append((tree.path("speed_seeds", "speed_seeds.png"),
                      "Fig. 16 (§3.4) over packings: each run's spectrum peak, centroid and peak acceleration against "
                      "speed, mean ± SD per speed (SYNTHESIZED loads; with make speed's seed-1 runs)",
                      "speed_seeds", _runs_with(tree, "speed_seeds", layout.SUMMARY_FILE)))
    for run in _runs_with(tree, "speed", "track.png"):
        path = tree.path("speed", run, "track.png")
        specs.append((path, f"Figs. 15-16 (§3.4): response to the synthesized train load, speed run {run}",
                      "speed", run))
    figures = []
    for path, caption, experiment, runs in specs:
        png = _read_png(path)
        if png is None:
            tree.warnings.append(f"{os.path.relpath(path, tree.root)}: not a PNG file; left out")
            continue
        runs = [runs] if isinstance(runs, str) else list(runs)
        prov = format_provenance(tree, experiment, runs) if runs else MISSING
        figures.append(Figure(caption=f"{caption}. {prov}.", png=png, source=os.path.relpath(path, tree.root)))
    return figures


def seed_band(series_by_run, points=200):
    """The seeds' curves on a common strain grid (0 to the smallest largest strain of the runs).

    ``series_by_run``: {run: DataFrame with strain (-) and stress_MPa}. Returns (strain, mean, min, max)
    arrays (stress in MPa), or None without a usable run.
    """
    curves = []
    for series in series_by_run.values():
        e, s = series["strain"].to_numpy(float), series["stress_MPa"].to_numpy(float)
        ok = np.isfinite(e) & np.isfinite(s)
        e, s = e[ok], s[ok]
        if len(e) >= 2:
            order = np.argsort(e, kind="stable")
            curves.append((e[order], s[order]))
    if not curves:
        return None
    grid = np.linspace(0.0, min(float(e[-1]) for e, _ in curves), points)
    stack = np.array([np.interp(grid, e, s) for e, s in curves])
    return grid, stack.mean(axis=0), stack.min(axis=0), stack.max(axis=0)


def specimen_comparison_figure(series_by_run):
    """Ours beside the paper (Fig. 4 / Table 1): the seeds' mean curve and their min-max band, the laboratory
    curve (calibration/specimen/lab_curve.csv) and the paper's simulated fit.

    ``series_by_run``: {run: DataFrame with strain (-) and stress_MPa}. Returns PNG bytes or None.
    """
    series_by_run = {r: s for r, s in series_by_run.items()
                     if s is not None and {"strain", "stress_MPa"} <= set(s.columns)}
    band = seed_band(series_by_run)
    if band is None:
        return None
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    e, s = reference_lab_curve()
    ax.plot(e, s, "k-", lw=2, label="laboratory (calibration/specimen/lab_curve.csv)")
    e, s = paper_specimen_curve("sim")
    ax.plot(e, s, "k--", lw=1.5, label="paper's PFC2D fit (Table 1, peak 5.42 MPa)")
    grid, mean, low, high = band
    n = len(series_by_run)
    if n > 1:
        ax.fill_between(grid, low, high, color="C0", alpha=0.25, lw=0, label=f"ours: min-max of {n} seeds")
    ax.plot(grid, mean, color="C0", lw=1.8, label=f"ours: mean of {n} seed{'s' if n > 1 else ''}")
    ax.set_xlabel("axial strain (-)")
    ax.set_ylabel("axial stress (MPa)")
    ax.set_xlim(left=0)
    ax.set_ylim(bottom=0)
    ax.legend(fontsize=7)
    ax.set_title("Fig. 4: uniaxial compression, our seeds against the laboratory curve", fontsize=9)
    return _png(fig)


def resistance_comparison_figure(series_by_run):
    """Ours beside Eq. 1: our series, the in-situ curve (calibration CSV) and the paper's simulated fit. PNG or None."""
    series_by_run = {r: s for r, s in (series_by_run or {}).items()
                     if s is not None and {"displacement_mm", "resistance_kN"} <= set(s.columns)}
    if not series_by_run:
        return None
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    y, q = reference_insitu_curve()
    ax.plot(y, q, "k-", lw=2, label=f"in situ: {eq1_label('meas')} (rebuilt)")
    ax.plot(y, eq1(y, paper_resistance_fit("sim")), "k--", lw=1.5, label=f"paper's PFC2D: {eq1_label('sim')}")
    for run, series in sorted(series_by_run.items()):
        ax.plot(series["displacement_mm"], series["resistance_kN"], lw=1, label=f"ours: {run}")
    ax.set_xlabel("sleeper displacement y (mm)")
    ax.set_ylabel("longitudinal resistance Q (kN)")
    ax.set_xlim(left=0)
    ax.legend(fontsize=7)
    ax.set_title("Fig. 9 / Eq. 1: longitudinal resistance, ours against the in-situ curve", fontsize=9)
    return _png(fig)


def velocity_comparison_figure(series):
    """Ours beside Table 4: our velocity per layer (16 cm run) and the paper's fitted curves. PNG or None."""
    if series is None or "time_s" not in series:
        return None
    layers = [x for x in LAYERS if f"{x}_velocity_m_s" in series]
    if not layers:
        return None
    plt = _pyplot()
    fig, axes = plt.subplots(len(layers), 1, figsize=(6.4, 1.9 * len(layers)), sharex=True)
    axes = np.atleast_1d(axes)
    t = series["time_s"].to_numpy(float)
    t = t - t[0]
    tt = np.linspace(0.0, max(float(t[-1]), 0.3), 600)
    for ax, layer in zip(axes, layers):
        ax.plot(tt, table4_curve(layer, tt), "k--", lw=1.2,
                label=f"paper Table 4: A={paper_value(f'table4.A_{layer}'):g}, f={paper_value(f'table4.f_{layer}'):g} Hz")
        ax.plot(t, series[f"{layer}_velocity_m_s"], lw=1, label="ours (16 cm)")
        ax.set_ylabel(f"{layer} v (m/s)", fontsize=8)
        ax.legend(fontsize=7, loc="lower right")
    axes[-1].set_xlabel("time (s)")
    axes[0].set_title("Fig. 12 / Table 4: vertical velocity (16 cm), ours against the paper's fits", fontsize=9)
    return _png(fig)


def thickness_comparison_figure(ours):
    """Paper vs ours, displacement (cm) and stress (MPa) by layer and thickness (Figs. 13-14). PNG or None."""
    layers = ("ballast", "asphalt", "subgrade")
    if all(ours[f"{q}.{cm}.{x}"].value is None for q in ("disp", "stress") for cm in THICKNESSES_CM for x in layers):
        return None
    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.6))
    width = 0.13
    for ax, (q, label) in zip(axes, (("disp", "peak displacement (cm)"), ("stress", "peak stress (MPa)"))):
        for i, cm in enumerate(THICKNESSES_CM):
            x = np.arange(len(layers)) + (i - 1) * 2 * width
            ax.bar(x - width / 2, [paper_value(f"{q}.{cm}.{l}") for l in layers], width, color=f"C{i}", alpha=0.45,
                   hatch="//", label=f"paper {cm} cm")
            vals = [ours[f"{q}.{cm}.{l}"].value for l in layers]
            ax.bar(x + width / 2, [np.nan if v is None else v for v in vals], width, color=f"C{i}",
                   label=f"ours {cm} cm")
        ax.set_xticks(np.arange(len(layers)))
        ax.set_xticklabels(layers)
        ax.set_ylabel(label)
        ax.legend(fontsize=6, ncol=2)
    axes[0].set_title("Fig. 13: paper (hatched) vs ours", fontsize=9)
    axes[1].set_title("Fig. 14: paper (hatched) vs ours", fontsize=9)
    return _png(fig)


def speed_comparison_figure(ours):
    """Paper vs ours, spectrum peak frequency (Hz) and amplitude (g) against speed (Fig. 16). PNG or None."""
    if all(ours[f"speed.{k}_{v}"].value is None for k in ("freq", "amp") for v in SPEEDS_KMH):
        return None
    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.4))
    v = [float(s) for s in SPEEDS_KMH]
    for ax, (k, label) in zip(axes, (("freq", "peak frequency (Hz)"), ("amp", "peak amplitude (g)"))):
        ax.plot(v, [paper_value(f"speed.{k}_{s}") for s in SPEEDS_KMH], "ks--", label="paper")
        ours_v = [ours[f"speed.{k}_{s}"].value for s in SPEEDS_KMH]
        ax.plot(v, [np.nan if x is None else x for x in ours_v], "o-", color="C0", label="ours (synthesized loads)")
        ax.set_xlabel("train speed (km/h)")
        ax.set_ylabel(label)
        ax.legend(fontsize=7)
    axes[0].set_title("Fig. 16: spectrum peak vs speed", fontsize=9)
    return _png(fig)


def spectra_comparison_figure(series_by_speed):
    """Ours beside Fig. 16: each speed run's ballast acceleration spectrum (analysis.track.ballast_acceleration_spectrum)
    with the paper's spectrum peak marked. ``series_by_speed``: {speed km/h: DataFrame or None}. PNG or None."""
    from analysis.track import ballast_acceleration_spectrum

    usable = {v: s for v, s in (series_by_speed or {}).items()
              if s is not None and {"time_s", "ballast_velocity_m_s"} <= set(s.columns) and len(s) > 8}
    if not usable:
        return None
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    for i, v in enumerate(SPEEDS_KMH):
        if v in usable:
            freqs, amps = ballast_acceleration_spectrum(usable[v])
            band = freqs >= 20.0
            ax.plot(freqs[band], amps[band], lw=0.6, alpha=0.8, color=f"C{i}", label=f"ours {v} km/h (synthesized load)")
        ax.plot(paper_value(f"speed.freq_{v}"), paper_value(f"speed.amp_{v}"), "s", color=f"C{i}", mec="k",
                ms=7, label=f"paper's peak {v} km/h")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_ylim(bottom=1e-3)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("ballast acceleration amplitude (g)")
    ax.legend(fontsize=6, ncol=2, loc="lower left")
    ax.set_title("Fig. 16: ballast acceleration spectra, ours against the paper's peaks", fontsize=9)
    return _png(fig)


def _drawn(tree, specs):
    """Draw ``specs`` (make, caption, source, experiment, runs): the figures and, for those without data, notes."""
    figures, notes = [], []
    for make, caption, source, experiment, runs in specs:
        png = make()
        if png is None:
            notes.append(f"{caption.split(',')[0]}: {MISSING} (no {source})")
            continue
        figures.append(Figure(caption=f"{caption}. {format_provenance(tree, experiment, runs)}.", png=png,
                              source=f"drawn by analysis/report/figures.py from {source}", made_here=True))
    return figures, notes


# The figures a reader looks for first, in this order: Fig. 4, Fig. 9 / Eq. 1, Fig. 12 (Table 4), Fig. 16.
HEADLINE_FIGURES = ("Fig. 4", "Fig. 9", "Fig. 12", "Fig. 16")


def headline_figures(tree, ours, extras):
    """The comparison figures that open the report, in the order of ``HEADLINE_FIGURES`` (list of Figure; notes)."""
    n_seeds = len([s for s in (extras.get("specimen_series") or {}).values() if s is not None])
    return _drawn(tree, (
        (lambda: specimen_comparison_figure(extras.get("specimen_series") or {}),
         f"Fig. 4 / Table 1 (§2.1), drawn by the report: the mean stress-strain curve of our {n_seeds} seed(s) and "
         "their min-max band (over the strain all of them reach) beside the laboratory curve "
         "(calibration/specimen/lab_curve.csv, rebuilt from the paper's fit) and the paper's simulated two-stage fit "
         "σ = 88217ε - 1.21ε² + 5.72ε³ (kPa) to 5.42 MPa, then (ε/εp)^-1.18",
         "specimen series.csv", "specimen", extras.get("specimen_runs") or []),
        (lambda: resistance_comparison_figure(extras.get("resistance_series")),
         "Fig. 9 / Eq. 1 (§2.2), drawn by the report: our resistance series beside the in-situ fit "
         "Q = 8.59 - 17.55y + 30.01y^(3/4) (calibration/resistance/insitu_curve.csv) and the paper's simulated fit "
         "Q = 2.63 - 13.01y + 27.26y^(3/4)", "resistance series.csv", "resistance", extras.get("resistance_runs") or []),
        (lambda: velocity_comparison_figure(extras.get("thickness_series_16")),
         "Fig. 12 / Table 4 (§3.1), drawn by the report: our velocity records (16 cm run) beside the paper's fitted "
         "curves A(-1 - sin(2πft - π/2))", "thickness 16 cm series.csv", "thickness",
         [extras["thickness_run_16"]] if extras.get("thickness_run_16") else []),
        (lambda: spectra_comparison_figure(extras.get("speed_series")),
         "Fig. 16 (§3.4), drawn by the report: our ballast acceleration spectra at 80/120/160 km/h "
         "(analysis.track.ballast_acceleration_spectrum; SYNTHESIZED loads) with the paper's spectrum peaks",
         "speed series.csv", "speed", extras.get("speed_runs") or []),
    ))


def comparison_figures(tree, ours, extras):
    """The other figures drawn by the report: ours beside the paper's numbers (list of Figure; notes for missing)."""
    return _drawn(tree, (
        (lambda: thickness_comparison_figure(ours),
         "Figs. 13-14 (§3.2-3.3), drawn by the report: the paper's displacements and stresses (hatched) beside ours",
         "thickness/summary.json", "thickness", extras.get("thickness_runs") or []),
        (lambda: speed_comparison_figure(ours),
         "Fig. 16 (§3.4), drawn by the report: spectrum peak frequency and amplitude against speed, paper and ours "
         "(our loads are synthesized)", "speed/summary.json", "speed", extras.get("speed_runs") or []),
    ))
