"""Figures of the study (matplotlib, Agg backend: no display needed)."""
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from analysis.stress_strain import post_peak_model, pre_peak_model  # noqa: E402


def _save(fig, path):
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _reference_and_run(ax, reference_xy, reference_label, run_xy):
    """The reference curve (measured, or rebuilt from the paper) as a black line, this run's samples as dots."""
    ax.plot(*reference_xy, "k-", lw=2, label=reference_label)
    ax.plot(*run_xy, "o", ms=2.5, color="tab:blue", alpha=0.6, label="DEM (this run)")


def specimen_figure(series, lab, fit, path, title="uniaxial compression"):
    """Like the paper's Figure 4: laboratory vs simulated stress-strain, with both stage fits.

    ``series`` and ``lab`` are DataFrames with columns strain and stress_MPa; ``fit``
    is the result of :func:`analysis.stress_strain.fit_two_stage` on the simulation.
    """
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    _reference_and_run(ax, (lab["strain"], lab["stress_MPa"]), "laboratory (rebuilt from the paper's fit)",
                       (series["strain"], series["stress_MPa"]))
    eps_p, sig_p = fit["strain_at_peak"], fit["peak_stress_MPa"]
    e_pre = np.linspace(0, eps_p, 100)
    e_post = np.linspace(eps_p, float(series["strain"].max()), 100)
    ax.plot(e_pre, pre_peak_model(e_pre, fit["A_MPa"], fit["B_MPa"], fit["C_MPa"]), "--", color="tab:red",
            label=f"fit before peak: {fit['A_MPa']:.4g}e {fit['B_MPa']:+.3g}e$^2$ {fit['C_MPa']:+.3g}e$^3$")
    ax.plot(e_post, post_peak_model(e_post, eps_p, sig_p, fit["m"]), ":", color="tab:red", lw=2,
            label=f"fit after peak: (e/e$_p$)$^{{-{fit['m']:.2f}}}$")
    ax.set_xlabel("axial strain (-)")
    ax.set_ylabel("axial stress (MPa)")
    ax.set_title(title)
    ax.set_xlim(left=0)
    ax.set_ylim(bottom=0)
    ax.legend(fontsize=8)
    _save(fig, path)


def resistance_figure(series, measured, fit, path, title="longitudinal resistance"):
    """Measured (in-situ, rebuilt) vs simulated resistance-displacement, with the Eq. 1 fit."""
    from analysis.resistance import resistance_model

    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    _reference_and_run(ax, (measured["displacement_mm"], measured["resistance_kN"]),
                       "in situ (rebuilt from the paper's fit)", (series["displacement_mm"], series["resistance_kN"]))
    y = np.linspace(0, float(series["displacement_mm"].max()), 200)
    ax.plot(y, resistance_model(y, fit["Q0_kN"], fit["B"], fit["Z"], fit["C"], fit["N"]), "--", color="tab:red",
            label=f"Eq. 1 fit: {fit['Q0_kN']:.2f} - {fit['B']:.2f}y$^{{{fit['Z']:.2f}}}$ + {fit['C']:.2f}y$^{{1/{fit['N']:.2f}}}$")
    ax.set_xlabel("sleeper displacement y (mm)")
    ax.set_ylabel("resistance Q per sleeper (kN)")
    ax.set_title(title)
    ax.set_xlim(left=0)
    ax.legend(fontsize=8)
    _save(fig, path)


LAYER_COLOURS = {"subgrade": "#b08d57", "asphalt": "#333333", "ballast": "#8c8c8c", "sleepers": "#4a78b5"}


def bed_figure(particles, path, title="ballast bed"):
    """Like the paper's Figure 9: every sphere of the bed, coloured by layer.

    ``particles`` has columns layer, x_m, y_m, radius_m.
    """
    from matplotlib.collections import PatchCollection
    from matplotlib.patches import Circle

    width = float(particles["x_m"].max() - particles["x_m"].min())
    height = float(particles["y_m"].max() - particles["y_m"].min())
    fig, ax = plt.subplots(figsize=(min(16, 3 + 3 * width), 1.2 + 3 * height))
    for layer, colour in LAYER_COLOURS.items():
        sel = particles[particles["layer"] == layer]
        patches = [Circle((x, y), r) for x, y, r in zip(sel["x_m"], sel["y_m"], sel["radius_m"])]
        ax.add_collection(PatchCollection(patches, facecolor=colour, edgecolor="none", alpha=0.9, label=layer))
    ax.set_xlim(particles["x_m"].min() - 0.05, particles["x_m"].max() + 0.05)
    ax.set_ylim(0, particles["y_m"].max() + 0.1)
    ax.set_aspect("equal")
    ax.set_xlabel("x along the track (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title, fontsize=9)
    _save(fig, path)


def spectrum_figure(freqs, amps_g, peak, path, title="acceleration spectrum"):
    """Like the paper's Figure 16: amplitude spectrum (g) against frequency, with the peak marked."""
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    ax.plot(freqs, amps_g, "-", color="tab:blue", lw=1)
    ax.plot([peak["peak_frequency_hz"]], [peak["peak_amplitude_g"]], "v", color="tab:red",
            label=f"peak {peak['peak_amplitude_g']:.3g} g at {peak['peak_frequency_hz']:.1f} Hz")
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("acceleration amplitude (g)")
    ax.set_title(title)
    ax.set_xlim(left=0)
    ax.set_ylim(bottom=0)
    ax.legend(fontsize=8)
    _save(fig, path)


def track_figure(series, layers, path, title="track dynamics"):
    """Load, velocity, displacement and stress of each monitored layer against time (Figures 12-14)."""
    fig, axes = plt.subplots(4, 1, figsize=(8, 10), sharex=True)
    t = series["time_s"]
    axes[0].plot(t, series["load_kN"], color="k")
    axes[0].set_ylabel("load (kN, up +)")
    for layer in layers:
        axes[1].plot(t, series[f"{layer}_velocity_m_s"], label=layer)
        axes[2].plot(t, series[f"{layer}_displacement_mm"], label=layer)
        axes[3].plot(t, series[f"{layer}_stress_MPa"], label=layer)
    axes[1].set_ylabel("vertical velocity (m/s)")
    axes[2].set_ylabel("vertical displacement (mm)")
    axes[3].set_ylabel("vertical stress (MPa, compr. +)")
    axes[3].set_xlabel("time (s)")
    axes[1].legend(fontsize=8)
    axes[0].set_title(title)
    _save(fig, path)


def thickness_figure(series_by_cm, layers, path, title="asphalt layer thickness (Figures 12-14)"):
    """Velocity, displacement and stress by layer for each asphalt thickness (cm)."""
    # squeeze=False: one layer still gives a 3 x 1 grid indexed [row, column]
    fig, axes = plt.subplots(3, len(layers), figsize=(4 * len(layers), 9), sharex=True, squeeze=False)
    for cm, series in sorted(series_by_cm.items()):
        for j, layer in enumerate(layers):
            for i, (quantity, label) in enumerate((("velocity_m_s", "velocity (m/s)"),
                                                   ("displacement_mm", "displacement (mm)"),
                                                   ("stress_MPa", "stress (MPa, compr. +)"))):
                axes[i, j].plot(series["time_s"], series[f"{layer}_{quantity}"], label=f"{cm:g} cm")
                axes[i, j].set_ylabel(f"{layer} {label}")
    for j in range(len(layers)):
        axes[-1, j].set_xlabel("time (s)")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(title)
    _save(fig, path)


def speed_spectra_figure(spectra_by_kmh, path, title="ballast acceleration spectrum (Figure 16)"):
    """Amplitude spectra (g) of the ballast acceleration for each speed (km/h)."""
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for kmh, (freqs, amps) in sorted(spectra_by_kmh.items()):
        ax.plot(freqs, amps, label=f"{kmh:g} km/h", lw=0.8)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("amplitude (g)")
    ax.set_title(title)
    ax.legend()
    _save(fig, path)


def speed_ensemble_figure(ensemble, path):
    """Each run's spectrum peak frequency, centroid (Hz) and peak acceleration (g) against speed (km/h),
    with the mean and sample SD per speed (``analysis.sweeps.speed_ensemble``'s result)."""
    by = ensemble["by_speed_kmh"]
    speeds = sorted(by, key=float)
    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 4.2))
    panels = ((left, "peak_frequency_hz", "tab:blue", "peak"), (left, "centroid_frequency_hz", "tab:red", "centroid"),
              (right, "peak_acceleration_g", "tab:green", "peak"))
    for ax, key, colour, label in panels:
        means = [by[v][key]["mean"] for v in speeds]
        sds = [by[v][key]["sd"] or 0.0 for v in speeds]
        for v in speeds:
            vals = by[v][key]["values"]
            ax.plot([float(v)] * len(vals), vals, "o", color=colour, alpha=0.45, ms=4)
        ax.errorbar([float(v) for v in speeds], means, yerr=sds, color=colour, capsize=4, marker="s",
                    label=f"{label}: mean ± SD over packings")
    left.set_ylabel("frequency (Hz)")
    right.set_ylabel("ballast acceleration peak (g)")
    for ax in (left, right):
        ax.set_xlabel("train speed (km/h)")
        ax.legend(fontsize=8)
    fig.suptitle("ballast acceleration spectrum over packings (synthesized loads)")
    _save(fig, path)


def rate_seeds_figure(smoothed, result, path, labels=None):
    """The rate test over packings: each packing's smoothed curves at both rates, and the level differences.

    ``smoothed`` is a list of (y_mm, fast_kN, slow_kN) per packing (running means on a common grid);
    ``result`` is ``analysis.resistance.rate_equivalence_seeds``'s result.
    """
    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 4.2), gridspec_kw={"width_ratios": [3, 2]})
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    labels = labels or [f"packing {k + 1}" for k in range(len(smoothed))]
    for k, (y, fast, slow) in enumerate(smoothed):
        colour = colours[k % len(colours)]
        left.plot(y, slow, "-", color=colour, label=f"{labels[k]}: slower push")
        left.plot(y, fast, "--", color=colour, label=f"{labels[k]}: faster push")
    left.set_xlabel("sleeper displacement y (mm)")
    left.set_ylabel("resistance Q (kN), running mean")
    left.legend(fontsize=7)
    tol = 100 * result["tolerance"]
    diffs = [100 * pair["level_difference"] for pair in result["pairs"]]
    right.axhspan(-tol, tol, color="0.85", label=f"±{tol:g} % (the equivalence asked)")
    right.axhline(0, color="0.5", lw=0.8)
    right.plot(range(1, len(diffs) + 1), diffs, "o", color="tab:blue", label="each packing")
    low, high = (100 * v for v in result["level_difference_ci"])
    mean = 100 * result["level_difference_mean"]
    right.errorbar([len(diffs) + 1], [mean], yerr=[[mean - low], [high - mean]], fmt="s", color="tab:red", capsize=5,
                   label=f"mean, {100 * result['confidence']:g} % interval")
    right.set_xticks(range(1, len(diffs) + 2), labels + ["mean"], fontsize=8)
    right.set_ylabel("level: (faster - slower) / slower (%)")
    right.legend(fontsize=7)
    verdict = "equivalent" if result["equivalent_within_tolerance"] else "not shown equivalent"
    fig.suptitle(f"longitudinal resistance at two push rates over {len(diffs)} packings: {verdict} within ±{tol:g} %")
    _save(fig, path)


def loop_figure(x, measured, baseline, after, x_label, y_label, path, title="closed loop", after_label="with the effect",
                after_residual_label="residual after"):
    """Measured vs baseline vs the model with the chosen mechanism, and the residuals before and after.

    All curves are on the measured grid ``x`` (NaN where a run does not reach).
    """
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(6.4, 6.0), sharex=True, gridspec_kw={"height_ratios": [2, 1]})
    top.plot(x, measured, "k-", lw=2, label="measured / reference")
    top.plot(x, baseline, "-", color="tab:blue", label="model: paper's baseline")
    top.plot(x, after, "--", color="tab:red", label=f"model: {after_label}")
    top.set_ylabel(y_label)
    top.set_title(title)
    top.legend(fontsize=8)
    bottom.axhline(0, color="0.6", lw=0.8)
    bottom.plot(x, measured - baseline, "-", color="tab:blue", label="residual before")
    bottom.plot(x, measured - after, "--", color="tab:red", label=after_residual_label)
    bottom.set_xlabel(x_label)
    bottom.set_ylabel(f"measured - model ({y_label})")
    bottom.legend(fontsize=8)
    _save(fig, path)
