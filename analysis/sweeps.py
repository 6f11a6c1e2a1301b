"""Study summaries of the two track sweeps (thickness, speed) from their run folders.

``results/thickness/summary.json``: for each asphalt thickness (cm) and layer,
the peak displacement, peak stress and Table 4 velocity fit, with the paper's
successive reduction ratios over thickness and attenuation ratios over depth.
``results/speed/summary.json``: for each train speed (km/h), the peak of the
ballast acceleration spectrum and its centroid. Both come with their figures.
"""
import os

import numpy as np
import pandas as pd

from analysis import track
from analysis.io import AnalysisInputError, write_json
from analysis.summary import read_run_summaries

LAYERS = ("sleeper", "ballast", "asphalt", "subgrade")
THICKNESS_KEYS = ("peak_displacement_mm", "peak_stress_MPa", "dynamic_stress_MPa", "peak_velocity_m_s",
                  "velocity_amplitude_m_s", "velocity_frequency_hz", "velocity_r2")


def thickness_summary(summaries):
    """Study summary of the thickness sweep from the run summaries ({run: summary}).

    Returns
    -------
    dict
        ``by_thickness_cm``: {"8": {layer: {...}}, ...}; ``reduction_ratios``:
        per layer and quantity, the successive reductions 8->16, 16->24 (fractions);
        ``attenuation_ratios``: per thickness, the peak-velocity attenuation
        ballast->asphalt->subgrade (fractions).
    """
    rows = sorted(summaries.values(), key=lambda s: s["asphalt_thickness_cm"])
    by = {}
    for s in rows:
        by[f"{s['asphalt_thickness_cm']:g}"] = {
            layer: {k: s["layers"][layer][k] for k in THICKNESS_KEYS} for layer in LAYERS}
        by[f"{s['asphalt_thickness_cm']:g}"]["run"] = s["run"]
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


def register_cli(subparsers):
    cmd = subparsers.add_parser("summarize-thickness", help="results/thickness/summary.json and figures from its runs")
    cmd.add_argument("folder", help="results/thickness")
    cmd.add_argument("--runs", nargs="+", required=True)
    cmd.add_argument("--out", required=True)
    cmd.add_argument("--json", action="store_true")
    cmd.set_defaults(func=_cli_thickness)
    cmd = subparsers.add_parser("summarize-speed", help="results/speed/summary.json and the spectra figure from its runs")
    cmd.add_argument("folder", help="results/speed")
    cmd.add_argument("--runs", nargs="+", required=True)
    cmd.add_argument("--out", required=True)
    cmd.add_argument("--json", action="store_true")
    cmd.set_defaults(func=_cli_speed)


def _cli_thickness(args):
    from analysis.cli import print_result
    from analysis.figures import thickness_figure

    summaries = read_run_summaries(args.folder, args.runs)
    result = thickness_summary(summaries)
    write_json(args.out, result)
    series = {s["asphalt_thickness_cm"]: pd.read_csv(os.path.join(args.folder, run, "series.csv"))
              for run, s in summaries.items()}
    thickness_figure(series, LAYERS, os.path.join(os.path.dirname(args.out), "thickness.png"))
    print_result(result, args.json)
    return 0


def _cli_speed(args):
    from analysis.cli import print_result
    from analysis.figures import speed_spectra_figure

    summaries = read_run_summaries(args.folder, args.runs)
    spectra = {}
    for run, s in summaries.items():
        series = pd.read_csv(os.path.join(args.folder, run, "series.csv"))
        spectra[s["speed_kmh"]] = track.ballast_acceleration_spectrum(series, fmax_hz=5000.0)
        # from the series with this analysis code, so a run made before a change of the spectrum's figures
        # (the centroid, 2026-12-18) is summarised like a new one
        s["ballast_spectrum"] = track.spectrum_figures(*spectra[s["speed_kmh"]])
    result = speed_summary(summaries)
    write_json(args.out, result)
    speed_spectra_figure(spectra, os.path.join(os.path.dirname(args.out), "speed_spectra.png"))
    print_result(result, args.json)
    return 0
