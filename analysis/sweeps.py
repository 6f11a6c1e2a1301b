"""Study summaries of the two track sweeps (thickness, speed) from their run folders.

``results/thickness/summary.json``: for each asphalt thickness (cm) and layer,
the peak displacement, peak stress and Table 4 velocity fit, with the paper's
successive reduction ratios over thickness and attenuation ratios over depth.
``results/speed/summary.json``: for each train speed (km/h), the peak of the
ballast acceleration spectrum and its centroid. Both come with their figures.
``results/speed_seeds/summary.json``: the same figures over several packings
(seeds) per speed, their mean and spread, and whether each rises with speed
beyond that spread.
"""
import os

import numpy as np
import pandas as pd
from scipy import stats

from analysis import layout, track
from analysis.io import AnalysisInputError, write_json
from analysis.summary import read_run_summaries

LAYERS = ("sleeper", "ballast", "asphalt", "subgrade")
THICKNESS_KEYS = ("peak_displacement_mm", "peak_stress_MPa", "dynamic_stress_MPa", "peak_velocity_m_s",
                  "velocity_amplitude_m_s", "velocity_frequency_hz", "velocity_r2")


def thickness_summary(summaries, series=None):
    """Study summary of the thickness sweep from the run summaries ({run: summary}).

    ``series`` ({run: its series.csv as a DataFrame}, optional) adds to each thickness's sleeper its
    ``permanent_settlement_mm`` (after the rest that follows the load, where the run has one),
    ``dynamic_deflection_mm`` and ``end_velocity_m_s`` (:func:`analysis.track.sleeper_settlement`).
    A run summary's ``ballast_column`` (:func:`analysis.track.column_settlement`) is carried over as it is.

    Returns
    -------
    dict
        ``by_thickness_cm``: {"8": {layer: {...}}, ...}; ``reduction_ratios``:
        per layer and quantity, the successive reductions 8->16, 16->24 (fractions);
        ``attenuation_ratios``: per thickness, the peak-velocity attenuation
        ballast->asphalt->subgrade (fractions).
    """
    keyed = sorted(summaries.items(), key=lambda item: item[1]["asphalt_thickness_cm"])
    rows = [s for _, s in keyed]
    by = {}
    for run, s in keyed:
        by[f"{s['asphalt_thickness_cm']:g}"] = {
            layer: {k: s["layers"][layer][k] for k in THICKNESS_KEYS} for layer in LAYERS}
        by[f"{s['asphalt_thickness_cm']:g}"]["run"] = s["run"]
        if "ballast_column" in s:  # runs since 2026-12-24: where the loaded sleeper's settlement went
            by[f"{s['asphalt_thickness_cm']:g}"]["ballast_column"] = s["ballast_column"]
        if series is not None:
            frame = series[run]
            by[f"{s['asphalt_thickness_cm']:g}"]["sleeper"].update(
                track.sleeper_settlement(frame["sleeper_displacement_mm"], frame["load_kN"], frame["sleeper_velocity_m_s"],
                                         frame["time_s"], s.get("load_end_s")))
    names = [k for k in by]
    reductions = {}
    for layer in LAYERS:
        reductions[layer] = {}
        # peak stress includes the stress at rest, which one circle reads at 0.1-2.7x the weight above (its patch
        # of the force network: bed.json static_stress_check); the dynamic stress (peak minus start) leaves it out
        for key in ("peak_displacement_mm", "peak_stress_MPa", "dynamic_stress_MPa"):
            values = {n: by[n][layer][key] for n in names}
            try:
                reductions[layer][key] = track.successive_reduction_ratios(values)
            except AnalysisInputError as exc:
                reductions[layer][key] = {"error": str(exc)}
    attenuation = {}
    for n in names:
        peaks = {layer: by[n][layer]["peak_velocity_m_s"] for layer in ("ballast", "asphalt", "subgrade")}
        try:
            attenuation[n] = track.attenuation_ratios(peaks)
        except AnalysisInputError as exc:
            attenuation[n] = {"error": str(exc)}
    return {"by_thickness_cm": by, "reduction_ratios": reductions, "attenuation_ratios": attenuation,
            "resolution": rows[0]["resolution"] if rows else None}


def speed_summary(summaries):
    """Study summary of the speed sweep: {"by_speed_kmh": {"80": {peak_frequency_hz, peak_acceleration_g,
    centroid_frequency_hz, ...}}}. The peak of one run is not a stable figure where the spectrum is broadband
    (README, shortfalls); the centroid says where its energy lies (None for a run summarised before it)."""
    by = {}
    for s in sorted(summaries.values(), key=lambda s: s["speed_kmh"] or 0):
        if s.get("speed_kmh") is None:
            raise AnalysisInputError(f"run {s['run']}: its load file names no speed_kmh")
        spec = s["ballast_spectrum"]
        by[f"{s['speed_kmh']:g}"] = {"peak_frequency_hz": spec["peak_frequency_hz"],
                                      "peak_acceleration_g": spec["peak_acceleration_g"],
                                      "centroid_frequency_hz": spec.get("centroid_frequency_hz"),
                                      "load_data_kind": s["load_data_kind"], "run": s["run"]}
    return {"by_speed_kmh": by}


SPECTRUM_KEYS = ("peak_frequency_hz", "peak_acceleration_g", "centroid_frequency_hz")


def speed_ensemble(runs, trend_p=0.05):
    """Spectrum figures of the speed study over several packings (seeds) per speed.

    Parameters
    ----------
    runs : list of dict
        One per run: ``speed_kmh`` (km/h), ``seed``, ``run`` (its name) and
        ``ballast_spectrum`` with ``peak_frequency_hz`` (Hz), ``peak_acceleration_g``
        (g) and ``centroid_frequency_hz`` (Hz).
    trend_p : float
        Significance level of the trend test.

    Returns
    -------
    dict
        ``by_speed_kmh``: per speed, n, seeds, runs and, for each figure, its
        values, mean, median and sample SD (None for one run). ``trend_with_speed``: per
        figure, the least-squares slope over all runs (unit per km/h), its standard
        error, the two-sided p-value of a zero slope and ``rises``/``falls``, true
        only where the slope is of that sign at p < ``trend_p``: a trend read from
        the runs' own scatter, not from one run per speed.
    """
    if not runs:
        raise AnalysisInputError("speed ensemble: no runs")
    by = {}
    for r in runs:
        if r.get("speed_kmh") is None:
            raise AnalysisInputError(f"run {r.get('run')}: its load file names no speed_kmh")
        spec = r.get("ballast_spectrum") or {}
        missing = [k for k in SPECTRUM_KEYS if spec.get(k) is None]
        if missing:
            raise AnalysisInputError(f"run {r.get('run')}: its ballast_spectrum lacks {', '.join(missing)}")
        by.setdefault(float(r["speed_kmh"]), []).append(r)
    if len(by) < 3:
        raise AnalysisInputError(f"speed ensemble: runs at {len(by)} speed(s); a trend needs at least 3")
    out = {}
    for kmh in sorted(by):
        group = sorted(by[kmh], key=lambda r: (r.get("seed") is None, r.get("seed")))
        seeds = [r.get("seed") for r in group]
        if len(set(seeds)) != len(seeds):
            raise AnalysisInputError(f"speed ensemble: {kmh:g} km/h has the same seed twice ({seeds})")
        entry = {"n": len(group), "seeds": seeds, "runs": [r.get("run") for r in group]}
        for key in SPECTRUM_KEYS:
            values = np.array([float(r["ballast_spectrum"][key]) for r in group])
            # the median too: one run's peak can jump to another peak of the spectrum (README, shortfalls)
            entry[key] = {"values": values.tolist(), "mean": float(values.mean()), "median": float(np.median(values)),
                          "sd": float(values.std(ddof=1)) if values.size > 1 else None}
        out[f"{kmh:g}"] = entry
    trend = {}
    speeds = np.array([float(r["speed_kmh"]) for r in runs])
    for key in SPECTRUM_KEYS:
        values = np.array([float(r["ballast_spectrum"][key]) for r in runs])
        fit = stats.linregress(speeds, values)
        significant = bool(fit.pvalue < trend_p)
        trend[key] = {"slope_per_kmh": float(fit.slope), "slope_stderr_per_kmh": float(fit.stderr),
                      "p_value": float(fit.pvalue), "rises": significant and fit.slope > 0,
                      "falls": significant and fit.slope < 0}
    return {"by_speed_kmh": out, "trend_with_speed": trend, "trend_p": trend_p, "n_runs": len(runs)}


def register_cli(subparsers):
    from analysis.cli import add_runs_command

    add_runs_command(subparsers, "summarize-thickness", "results/thickness/summary.json and figures from its runs",
                     _cli_thickness, folder_help="results/thickness")
    add_runs_command(subparsers, "summarize-speed", "results/speed/summary.json and the spectra figure from its runs",
                     _cli_speed, folder_help="results/speed")
    add_runs_command(subparsers, "summarize-speed-seeds",
                     "results/speed_seeds/summary.json: the speed spectra over several packings per speed",
                     _cli_speed_seeds, runs_help="run folders (results/speed/v80kmh, ...), any speed and seed")


def _cli_thickness(args):
    from analysis.cli import print_result
    from analysis.figures import thickness_figure

    summaries = read_run_summaries(args.folder, args.runs)
    frames = {run: pd.read_csv(os.path.join(args.folder, run, layout.SERIES_FILE)) for run in summaries}
    result = thickness_summary(summaries, frames)
    write_json(args.out, result)
    series = {s["asphalt_thickness_cm"]: frames[run] for run, s in summaries.items()}
    thickness_figure(series, LAYERS, os.path.join(os.path.dirname(args.out), "thickness.png"))
    print_result(result, args.json)
    return 0


def _run_spectrum(run_dir, summary):
    """A speed run's ballast acceleration spectrum (freqs Hz, amps g) from its series.csv; its figures go into
    ``summary["ballast_spectrum"]``. From the series with this analysis code, so a run made before a change of
    the spectrum's figures is summarised like a new one."""
    spectrum = track.ballast_acceleration_spectrum(pd.read_csv(os.path.join(run_dir, layout.SERIES_FILE)), fmax_hz=5000.0)
    summary["ballast_spectrum"] = track.spectrum_figures(*spectrum)
    return spectrum


def _cli_speed(args):
    from analysis.cli import print_result
    from analysis.figures import speed_spectra_figure

    summaries = read_run_summaries(args.folder, args.runs)
    spectra = {s["speed_kmh"]: _run_spectrum(os.path.join(args.folder, run), s) for run, s in summaries.items()}
    result = speed_summary(summaries)
    write_json(args.out, result)
    speed_spectra_figure(spectra, os.path.join(os.path.dirname(args.out), "speed_spectra.png"))
    print_result(result, args.json)
    return 0


def _cli_speed_seeds(args):
    from analysis.cli import print_result
    from analysis.figures import speed_ensemble_figure

    results = os.path.dirname(os.path.dirname(os.path.abspath(args.out)))
    runs = []
    for folder in map(os.path.abspath, args.runs):
        s = read_run_summaries(os.path.dirname(folder), [os.path.basename(folder)])[os.path.basename(folder)]
        _run_spectrum(folder, s)
        s["run"] = os.path.relpath(folder, results)
        runs.append(s)
    result = speed_ensemble(runs)
    write_json(args.out, result)
    speed_ensemble_figure(result, os.path.join(os.path.dirname(args.out), "speed_seeds.png"))
    print_result(result, args.json)
    return 0
