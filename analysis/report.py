"""The study report: the paper's numbers beside ours, the figures, the closed loop (issue 7).

    /usr/bin/python3 -m analysis.report --results results --out report

writes ``report/index.html`` (self-contained: every figure embedded as a base64
PNG, no external file, style or script) and ``report/summary.md`` (the same
tables as text) from the ``results/`` tree, atomically. It reads only what the
study wrote (``summary.json``, ``params.json``, ``series.csv`` and figures of
each experiment, ``results/loop/*.json`` from ``analysis residual --json``) and
the reference curves in ``calibration/``; it never imports yade and never runs
a simulation.

Contents
--------
1. Header: where the numbers come from; the speed-study load files are
   synthesized, not measured.
2. One table per part of the paper: every number the paper reports (``PAPER``,
   with its section), ours (converted to the paper's unit, with resolution,
   seeds, YADE version and wall time of the runs behind it), the difference
   (absolute and %), and for trend rows (``TRENDS``) whether our runs show the
   trend the paper states. A second table (:func:`derived_values`) holds numbers
   that follow from the paper's published fits but are not printed in it.
3. The closed-loop table (``results/loop/*.json``).
4. "Paper figures that look physically doubtful", with our numbers where present.
5. Figures: every figure the runs wrote, each captioned with the paper figure it
   reproduces, and comparison figures drawn here from the series files.
6. How the paper was read where it is ambiguous.

Missing results
---------------
A result that is absent (no file, no key, NaN or null) is shown as ``missing``:
never filled in, never zero. A set-up number our runs do not store is shown as
``not recorded``.

Units
-----
Every "ours" value is converted to the unit of the paper's row (displacement in
cm, stress in MPa, velocity in m/s, frequency in Hz, acceleration in g,
resistance in kN, ratios in %). Input files keep the study's units (mm, MPa,
m/s, kN, fractions).
"""
import argparse
import base64
import glob
import html
import json
import math
import os
import sys
import time
from dataclasses import dataclass
from io import BytesIO

import numpy as np
import pandas as pd

from analysis.io import AnalysisInputError, atomic_write
from analysis.paper import FLAT_TOLERANCE, LAYERS, PAPER, SPEEDS_KMH, THICKNESSES_CM, TRENDS, eq1_label
from analysis.paper import eq1_fit as paper_resistance_fit
from analysis.paper import row as _p
from analysis.paper import value as paper_value
from analysis.resistance import resistance_model
from analysis.stress_strain import post_peak_model, pre_peak_model, r_squared
from analysis.track import sinusoid_model

MISSING = "missing"
NOT_RECORDED = "not recorded"
NOT_APPLICABLE = "n/a"
# The paper's Table 4 / Sec. 3.1 do not name the asphalt thickness; the base model is 16 cm
# (Sec. 3.4 runs the speed study on it), so the velocity rows are compared with our 16 cm run.
VELOCITY_THICKNESS_CM = "16"
REPO_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
LAB_CURVE_CSV = os.path.join(REPO_ROOT, "calibration", "specimen", "lab_curve.csv")
INSITU_CURVE_CSV = os.path.join(REPO_ROOT, "calibration", "resistance", "insitu_curve.csv")


GROUPS = (
    ("specimen", "Uniaxial compression of the asphalt graded gravel (§2.1, Table 1, Fig. 4)"),
    ("resistance", "Longitudinal ballast resistance (§2.2, Eq. 1, Figs. 5-9)"),
    ("velocity", "Velocity by layer (§3.1, Table 4, Fig. 12); ours: the 16 cm run"),
    ("displacement", "Vertical dynamic displacement by layer and thickness (§3.2, Fig. 13)"),
    ("stress", "Vertical dynamic stress by layer and thickness (§3.3, Fig. 14)"),
    ("speed", "Ballast acceleration spectrum by train speed (§3.4, Fig. 16); synthesized loads"),
    ("setup", "Model set-up numbers the paper reports (§2.1, §2.2, Tables 2-3, §3.1, §3.4)"),
)


# Typical resilient modulus range of a ballast layer, for the order-of-magnitude check of Sec. 4 (MPa).
BALLAST_LAYER_MODULUS_MPA = (100.0, 300.0)


# =============================================================================
# Pure helpers: numbers, the paper's fits
# =============================================================================
def finite(value):
    """``value`` as a float if it is a finite real number (not bool), else None (a missing result)."""
    if isinstance(value, bool) or value is None:
        return None
    try:
        x = float(value)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def fmt(x, digits=4):
    """A number for a table cell: ``digits`` significant digits, ``missing`` for None."""
    if x is None:
        return MISSING
    ax = abs(x)
    if ax != 0 and (ax >= 1e6 or ax < 1e-3):
        return f"{x:.{digits - 1}e}"
    if ax >= 10 ** digits:
        return f"{x:.0f}"
    return f"{x:.{digits}g}"


def difference(ours, paper):
    """Absolute (ours - paper, in the row's unit) and relative (% of |paper|) difference.

    Returns
    -------
    tuple of (float or None, float or None)
        None where ours is missing; the relative difference is None for a zero paper value.
    """
    if ours is None or paper is None:
        return None, None
    d = ours - paper
    return d, (100.0 * d / abs(paper) if paper != 0 else None)


def trend_holds(sequences, direction, flat_tolerance=FLAT_TOLERANCE):
    """Whether every sequence follows ``direction``; None if any value is missing.

    Parameters
    ----------
    sequences : list of list of (float or None)
        Values in the order of the trend (e.g. 8, 16, 24 cm), any one unit per sequence.
    direction : {"decreasing", "increasing", "flat"}
        Strictly falling, strictly rising, or a spread (max - min) of at most
        ``flat_tolerance`` times the mean magnitude.

    Returns
    -------
    bool or None
    """
    if not sequences or any(v is None for seq in sequences for v in seq):
        return None
    for seq in sequences:
        a = np.asarray(seq, float)
        if direction == "decreasing":
            ok = bool(np.all(np.diff(a) < 0))
        elif direction == "increasing":
            ok = bool(np.all(np.diff(a) > 0))
        elif direction == "flat":
            mean = float(np.mean(np.abs(a)))
            ok = mean > 0 and float(np.ptp(a)) <= flat_tolerance * mean
        else:
            raise ValueError(f"unknown trend direction {direction!r}")
        if not ok:
            return False
    return True


def eq1(y_mm, coefficients):
    """Eq. 1 (``analysis.resistance.resistance_model``) with ``coefficients`` (Q0, B, Z, C, N) at ``y_mm`` (mm)."""
    return resistance_model(np.asarray(y_mm, float), *coefficients)


def eq1_maximum(coefficients, y_hi_mm=50.0):
    """Displacement (mm) and resistance (kN) at the maximum of an Eq. 1 curve (dense search + refinement)."""
    from scipy import optimize

    y = np.linspace(1e-6, y_hi_mm, 20001)
    i = int(np.argmax(eq1(y, coefficients)))
    lo, hi = y[max(i - 1, 0)], y[min(i + 1, len(y) - 1)]
    res = optimize.minimize_scalar(lambda v: -float(eq1(v, coefficients)), bounds=(lo, hi), method="bounded",
                                   options={"xatol": 1e-9})
    return float(res.x), float(eq1(res.x, coefficients))


def pearson(a, b):
    """Pearson correlation of two equal-length arrays; None if either is constant or too short."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    if len(a) < 3 or np.ptp(a) == 0 or np.ptp(b) == 0:
        return None
    return float(np.corrcoef(a, b)[0, 1])


def fits_agreement(y_max_mm, step_mm=0.1):
    """How the paper's simulated Eq. 1 fit matches its measured fit on 0..``y_max_mm``.

    Both fits are sampled every ``step_mm`` (mm), as ``calibration/resistance/insitu_curve.csv``.

    Returns
    -------
    dict
        pearson_r, r2 (simulated fit as a predictor of the measured one), rmse_kN,
        max_abs_difference_kN, n.
    """
    y = np.round(np.arange(0.0, y_max_mm + step_mm / 2, step_mm), 10)
    qm, qs = eq1(y, paper_resistance_fit("meas")), eq1(y, paper_resistance_fit("sim"))
    return {"pearson_r": pearson(qm, qs), "r2": r_squared(qm, qs), "rmse_kN": float(np.sqrt(np.mean((qm - qs) ** 2))),
            "max_abs_difference_kN": float(np.max(np.abs(qm - qs))), "n": int(len(y))}


def y_max_for_correlation(target, squared=False, lo_mm=1.0, hi_mm=6.0, step_mm=0.1):
    """End of the comparison range (mm) at which the two paper fits' Pearson r (or r²) falls to ``target``.

    r is evaluated on the ranges 0..y_max for y_max = lo_mm, lo_mm + step_mm, ... hi_mm
    (both fits sampled every ``step_mm``, so r changes only when a sample is added),
    and the first crossing is interpolated linearly between two such ends.
    Returns None if r (r²) does not cross ``target`` in [lo_mm, hi_mm].
    """
    grid = np.round(np.arange(lo_mm, hi_mm + step_mm / 2, step_mm), 10)
    values = []
    for y_max in grid:
        r = fits_agreement(y_max, step_mm)["pearson_r"]
        values.append(np.nan if r is None else (r * r if squared else r))
    values = np.asarray(values)
    for i in range(1, len(grid)):
        a, b = values[i - 1], values[i]
        if np.isfinite(a) and np.isfinite(b) and a >= target > b:
            return float(grid[i - 1] + (a - target) / (a - b) * (grid[i] - grid[i - 1]))
    return None


def attenuation_percent(upper, lower):
    """(upper - lower)/upper in % (the paper's successive attenuation), None if missing or upper is 0."""
    if upper is None or lower is None or upper == 0:
        return None
    return 100.0 * (1.0 - lower / upper)


def table4_drift_per_cycle_cm(amplitude_m_s, frequency_hz):
    """Net displacement per period of the Table 4 velocity -A(1 - cos 2πft): A/f, in cm (A m/s, f Hz)."""
    return 100.0 * amplitude_m_s / frequency_hz


def paper_specimen_growth_peak_strain(which):
    """Strain at which the paper's Table 1 growth fit (kPa reading) reaches its peak stress.

    ``which`` = ``"lab"`` (5.37 MPa) or ``"sim"`` (5.42 MPa). Returns the strain (-).
    """
    from scipy import optimize

    a, b, c = (paper_value(f"specimen.pre_{k}_{which}") / 1000.0 for k in "ABC")  # kPa -> MPa
    peak = paper_value("specimen.peak_lab" if which == "lab" else "specimen.peak_sim")
    return float(optimize.brentq(lambda e: pre_peak_model(e, a, b, c) - peak, 1e-9, 1.0))


def paper_specimen_curve(which, n_pre=60, n_post=40, end_fraction=0.5):
    """The paper's Table 1 two-stage fit as a curve: strain (-) and stress (MPa) down to ``end_fraction`` of the peak."""
    a, b, c = (paper_value(f"specimen.pre_{k}_{which}") / 1000.0 for k in "ABC")
    peak = paper_value("specimen.peak_lab" if which == "lab" else "specimen.peak_sim")
    m = paper_value(f"specimen.post_m_{which}")
    eps_p = paper_specimen_growth_peak_strain(which)
    pre = np.linspace(0.0, eps_p, n_pre)
    post = np.linspace(eps_p, eps_p * end_fraction ** (-1.0 / m), n_post + 1)[1:]
    return (np.concatenate([pre, post]),
            np.concatenate([pre_peak_model(pre, a, b, c), post_peak_model(post, eps_p, peak, m)]))


def table4_curve(layer, time_s):
    """The paper's Table 4 fitted velocity (m/s) of ``layer`` at ``time_s`` (s) (``analysis.track.sinusoid_model``)."""
    return sinusoid_model(np.asarray(time_s, float), paper_value(f"table4.A_{layer}"), paper_value(f"table4.f_{layer}"))


def derived_values():
    """Numbers that follow from the paper's published fits but are not printed in the paper.

    Returns
    -------
    dict
        Row id -> entry like those of ``PAPER`` (group, quantity, value, unit, source, printed, note).
    """
    eps_lab = paper_specimen_growth_peak_strain("lab")
    half = 0.5 * paper_value("specimen.peak_lab")
    a, b, c = (paper_value(f"specimen.pre_{k}_lab") / 1000.0 for k in "ABC")
    from scipy import optimize

    eps_half = optimize.brentq(lambda e: a * e + b * e ** 2 + c * e ** 3 - half, 1e-9, eps_lab)
    y_meas, q_meas = eq1_maximum(paper_resistance_fit("meas"))
    y_sim, q_sim = eq1_maximum(paper_resistance_fit("sim"))
    out = {
        "derived.lab_strain_at_peak": _p("derived", "strain at the laboratory peak (Table 1 growth fit reaches 5.37 MPa)",
                                         eps_lab, "-", "from Table 1 (kPa reading)", printed=f"{eps_lab:.4f}"),
        "derived.lab_secant_modulus": _p("derived", "laboratory secant modulus at half the peak",
                                         half / eps_half, "MPa",
                                         "from Table 1 (kPa reading)", printed=f"{half / eps_half:.1f}"),
        "derived.meas_fit_peak": _p("derived", "maximum of the in-situ Eq. 1 fit",
                                    q_meas, "kN", "from the §2.2 measured fit",
                                    printed=f"{q_meas:.2f}"),
        "derived.meas_fit_peak_y": _p("derived", "displacement at the maximum of the in-situ fit", y_meas, "mm",
                                      "from the §2.2 measured fit", printed=f"{y_meas:.3f}"),
        "derived.meas_fit_q2mm": _p("derived", "in-situ Eq. 1 fit at y = 2 mm",
                                    float(eq1(2.0, paper_resistance_fit("meas"))),
                                    "kN", "from the §2.2 measured fit",
                                    printed=f"{float(eq1(2.0, paper_resistance_fit('meas'))):.2f}"),
        "derived.sim_fit_peak": _p("derived", "maximum of the paper's simulated Eq. 1 fit", q_sim, "kN",
                                   "from the §2.2 simulated fit", printed=f"{q_sim:.2f}",
                                   note=f"at y = {y_sim:.2f} mm"),
    }
    for layer in LAYERS:
        two_a = 2.0 * paper_value(f"table4.A_{layer}")
        out[f"derived.fitted_peak_{layer}"] = _p("derived", f"largest |v| of the Table 4 fit (2A), {layer}", two_a, "m/s",
                                                 "from Table 4", printed=f"{two_a:.2f}")
    att = attenuation_percent(paper_value("velocity.peak_asphalt"), paper_value("velocity.peak_subgrade"))
    out["derived.atten_printed_asphalt_subgrade"] = _p(
        "derived", "attenuation asphalt → subgrade from the printed peaks 0.89/0.65 m/s", att, "%",
        "from §3.1 peaks", printed=f"{att:.1f}", note="paper prints 26.6 %")
    drift = table4_drift_per_cycle_cm(paper_value("table4.A_sleeper"), paper_value("table4.f_sleeper"))
    out["derived.sleeper_drift_per_cycle"] = _p(
        "derived", "sleeper net displacement per cycle implied by Table 4 (A/f)", drift, "cm", "from Table 4",
        printed=f"{drift:.2f}", note="the fitted velocity never changes sign")
    return out


# =============================================================================
# Reading the results tree
# =============================================================================
@dataclass
class Measure:
    """One of our numbers, in the unit of the paper's row.

    ``value`` None means missing (``status`` says "missing" or "not recorded").
    ``sd`` and ``n``: sample standard deviation and count over runs (seeds).
    ``experiment`` / ``runs``: the run folders behind it, for the provenance column.
    """

    value: object = None
    sd: object = None
    n: object = None
    experiment: str = ""
    runs: tuple = ()
    note: str = ""
    status: str = MISSING


def _measure(value, experiment="", runs=(), sd=None, n=None, note="", scale=1.0, status=MISSING):
    v = finite(value)
    sd = finite(sd)
    return Measure(value=None if v is None else v * scale, sd=None if sd is None else abs(sd * scale),
                   n=n if isinstance(n, int) else None, experiment=experiment, runs=tuple(runs), note=note,
                   status="ok" if v is not None else status)


def _dig(data, *keys):
    for key in keys:
        if not isinstance(data, dict) or key not in data:
            return None
        data = data[key]
    return data


def _keyed(mapping, key):
    """Entry of a dict keyed by numbers as strings ("8", "8.0", ...), matched by value."""
    if not isinstance(mapping, dict):
        return None
    if key in mapping:
        return mapping[key]
    for k, v in mapping.items():
        if finite(k) is not None and finite(k) == finite(key):
            return v
    return None


class ResultsTree:
    """Read-only view of a results folder; every read that fails is a missing result, noted in ``warnings``."""

    def __init__(self, root):
        self.root = os.fspath(root)
        self.warnings = []
        self._json = {}
        self._csv = {}

    def path(self, *parts):
        return os.path.join(self.root, *parts)

    def exists(self, *parts):
        return os.path.exists(self.path(*parts))

    def json(self, *parts):
        """Parsed JSON file (NaN allowed), or None if absent or unreadable."""
        path = self.path(*parts)
        if path not in self._json:
            data = None
            if os.path.isfile(path):
                try:
                    with open(path) as stream:
                        data = json.load(stream)
                except (OSError, ValueError) as exc:
                    self.warnings.append(f"{os.path.relpath(path, self.root)}: unreadable ({exc}); treated as missing")
            self._json[path] = data
        return self._json[path]

    def csv(self, *parts):
        """A series.csv as a DataFrame, or None if absent or unreadable."""
        path = self.path(*parts)
        if path not in self._csv:
            frame = None
            if os.path.isfile(path):
                try:
                    frame = pd.read_csv(path, comment="#")
                except (OSError, ValueError, pd.errors.EmptyDataError, pd.errors.ParserError) as exc:
                    self.warnings.append(f"{os.path.relpath(path, self.root)}: unreadable ({exc}); treated as missing")
            self._csv[path] = frame
        return self._csv[path]

    def run_info(self, experiment, run):
        """Resolution, seed, YADE version and wall time (s) of one run folder (None where missing)."""
        summary = self.json(experiment, run, "bed.json" if experiment == "bed" else "summary.json")
        summary = summary if isinstance(summary, dict) else {}
        params = self.json(experiment, run, "params.json")
        params = params if isinstance(params, dict) else {}
        return {"run": run, "present": self.exists(experiment, run),
                "resolution": summary.get("resolution") or _dig(params, "parameters", "resolution"),
                "seed": summary.get("seed") if summary.get("seed") is not None else _dig(params, "parameters", "seed"),
                "yade_version": _dig(params, "provenance", "yade_version"),
                "wall_time_s": finite(summary.get("wall_time_s"))}


def format_provenance(tree, experiment, runs):
    """One line: run folders, resolution, seeds, YADE version and wall time of ``runs`` of ``experiment``."""
    if not experiment or not runs:
        return MISSING
    infos = [tree.run_info(experiment, r) for r in runs]

    def distinct(key):
        vals = []
        for info in infos:
            v = info[key]
            v = MISSING if v is None else str(v)
            if v not in vals:
                vals.append(v)
        return ", ".join(vals)

    walls = [i["wall_time_s"] for i in infos if i["wall_time_s"] is not None]
    if not walls:
        wall = f"wall {MISSING}"
    elif len(walls) == 1 and len(infos) == 1:
        wall = f"wall {walls[0]:.0f} s"
    else:
        wall = f"wall {min(walls):.0f}-{max(walls):.0f} s/run ({len(walls)} of {len(infos)} runs)"
    return (f"{experiment}/{','.join(runs)} · {distinct('resolution')} · seed {distinct('seed')} · "
            f"YADE {distinct('yade_version')} · {wall}")


def _mean_over_runs(values):
    vals = [v for v in values if v is not None]
    if not vals:
        return None, None, 0
    return float(np.mean(vals)), (float(np.std(vals, ddof=1)) if len(vals) > 1 else None), len(vals)


def _scatter_note(scatter, stage):
    """The seeds' R^2 bound of ``make specimen``'s scatter.json for one stage, as a note ("" without one)."""
    bound = finite(_dig(scatter, f"r2_{stage}_scatter_bound"))
    if bound is None:
        return ""
    mean_curve = finite(_dig(scatter, f"r2_{stage}_mean_curve"))
    text = f"the seeds' scatter alone caps one run's expected R² at {bound:.2f}"
    if mean_curve is not None:
        text += f" (the seeds' mean curve: {mean_curve:.2f})"
    return text + "; specimen/scatter.json"


def _specimen(tree):
    from analysis.summary import aggregate

    out, extras = {}, {}
    agg = tree.json("specimen", "summary.json")
    note = ""
    if agg is not None:
        runs = [str(r) for r in (agg.get("runs") or [])]
    else:
        runs = [r for r in _runs_with(tree, "specimen", "summary.json") if r.startswith("seed")]
        if runs:
            keys = ("peak_stress_MPa", "strain_at_peak", "r2_pre_peak", "r2_post_peak",
                    "secant_modulus_at_half_peak_MPa", "n_fine", "n_coarse", "n_coarse_disks", "wall_time_s")
            summaries = [tree.json("specimen", r, "summary.json") for r in runs]
            runs = [r for r, s in zip(runs, summaries) if isinstance(s, dict)]
            summaries = [s for s in summaries if isinstance(s, dict)]
            keys = [k for k in keys if all(k in s for s in summaries)]
            agg = {"runs": runs, **aggregate(summaries, keys)}
            note = "aggregated by the report from the run folders (no specimen/summary.json)"

    def aggm(key, scale=1.0, row_note=""):
        if agg is None:
            return Measure(experiment="specimen")
        return _measure(agg.get(key), "specimen", runs, agg.get(f"{key}_sd"), agg.get(f"{key}_n"),
                        "; ".join(filter(None, (note, row_note))), scale)

    out["specimen.peak_lab"] = aggm("peak_stress_MPa")
    out["specimen.peak_sim"] = aggm("peak_stress_MPa")
    scatter = tree.json("specimen", "scatter.json")
    out["specimen.r2_pre"] = aggm("r2_pre_peak", row_note=_scatter_note(scatter, "pre_peak"))
    out["specimen.r2_post"] = aggm("r2_post_peak", row_note=_scatter_note(scatter, "post_peak"))
    out["derived.lab_strain_at_peak"] = aggm("strain_at_peak")
    out["derived.lab_secant_modulus"] = aggm("secant_modulus_at_half_peak_MPa")
    out["setup.n_fine_balls"] = aggm("n_fine")
    fits = {r: _dig(tree.json("specimen", r, "summary.json"), "fit") for r in runs}
    for key, scale, ids in (("A_MPa", 1000.0, ("pre_A_lab", "pre_A_sim")), ("B_MPa", 1000.0, ("pre_B_lab", "pre_B_sim")),
                            ("C_MPa", 1000.0, ("pre_C_lab", "pre_C_sim")), ("m", 1.0, ("post_m_lab", "post_m_sim"))):
        vals = [finite(f.get(key)) if isinstance(f, dict) else None for f in fits.values()]
        mean, sd, n = _mean_over_runs(vals)
        used = [r for r, v in zip(fits, vals) if v is not None]
        for i in ids:
            out[f"specimen.{i}"] = _measure(mean, "specimen", used, sd, n, "mean of the runs' own two-stage fits",
                                            scale)
    disks = [finite((tree.json("specimen", r, "summary.json") or {}).get("n_coarse_disks")) for r in runs]
    mean, sd, n = _mean_over_runs(disks)
    out["setup.n_clump_elements"] = _measure(mean, "specimen", [r for r, v in zip(runs, disks) if v is not None], sd, n,
                                             "disks of our in-plane stones")
    radii = [finite(_dig(tree.json("specimen", r, "params.json"), "derived", "fine_radius_m")) for r in runs]
    mean, sd, n = _mean_over_runs(radii)
    out["setup.fine_ball_diameter"] = _measure(mean, "specimen", [r for r, v in zip(runs, radii) if v is not None],
                                               sd, n, "mean diameter of the mortar spheres", scale=2000.0)
    for key in ("setup.specimen_diameter", "setup.specimen_height", "setup.test_temperature"):
        out[key] = Measure(status=NOT_RECORDED, note="set in lib/specimen.py, not written to results")
    extras["specimen_runs"] = runs
    extras["specimen_series"] = {r: tree.csv("specimen", r, "series.csv") for r in runs}
    return out, extras


def _resistance(tree):
    out, extras = {}, {}
    agg = tree.json("resistance", "summary.json")
    runs = [str(r) for r in (agg.get("runs") or [])] if agg else []

    def aggm(key, scale=1.0):
        if agg is None:
            return Measure(experiment="resistance")
        return _measure(agg.get(key), "resistance", runs, agg.get(f"{key}_sd"), agg.get(f"{key}_n"), scale=scale)

    for which in ("meas", "sim"):
        out[f"resistance.Q0_{which}"] = aggm("Q0_kN")
        out[f"resistance.B_{which}"] = aggm("B")
        out[f"resistance.C_{which}"] = aggm("C")
    out["resistance.Z"] = aggm("Z")
    out["resistance.N"] = aggm("N")
    out["derived.meas_fit_peak"] = aggm("peak_resistance_kN")
    out["derived.sim_fit_peak"] = aggm("peak_resistance_kN")
    out["derived.meas_fit_q2mm"] = aggm("resistance_at_2mm_kN")
    out["setup.n_ballast"] = aggm("n_ballast")
    out["setup.n_asphalt"] = aggm("n_asphalt")
    out["setup.n_subgrade"] = aggm("n_subgrade")
    extras["resistance_r2_vs_measured"] = aggm("r2_vs_measured")
    extras["resistance_rmse_vs_measured"] = aggm("rmse_vs_measured_kN")

    # From the series: Pearson r against the in-situ curve, and the displacement at our peak.
    reference = reference_insitu_curve()
    rs, peaks_y, overlaps, used = [], [], [], []
    for run in runs:
        series = tree.csv("resistance", run, "series.csv")
        if series is None or not {"displacement_mm", "resistance_kN"} <= set(series.columns):
            continue
        y = series["displacement_mm"].to_numpy(float)
        q = series["resistance_kN"].to_numpy(float)
        ok = np.isfinite(y) & np.isfinite(q)
        y, q = y[ok], q[ok]
        if len(y) < 3:
            continue
        order = np.argsort(y, kind="stable")
        y, q = y[order], q[order]
        sel = (reference[0] >= y[0]) & (reference[0] <= y[-1])
        r = pearson(reference[1][sel], np.interp(reference[0][sel], y, q)) if sel.sum() >= 3 else None
        rs.append(r)
        overlaps.append((float(reference[0][sel].min()), float(reference[0][sel].max())) if sel.any() else None)
        peaks_y.append(float(y[int(np.argmax(q))]))
        used.append(run)
        extras.setdefault("resistance_series", {})[run] = series
    mean, sd, n = _mean_over_runs(rs)
    out["resistance.correlation"] = _measure(mean, "resistance", [u for u, r in zip(used, rs) if r is not None], sd, n,
                                             "Pearson r of our series vs the in-situ curve over their overlap")
    mean, sd, n = _mean_over_runs(peaks_y)
    out["derived.meas_fit_peak_y"] = _measure(mean, "resistance", used, sd, n, "displacement at our largest Q")
    extras["resistance_overlap"] = next((o for o in overlaps if o), None)
    # Set-up numbers recorded by the resistance run.
    first = runs[0] if runs else None
    s1 = tree.json("resistance", first, "summary.json") if first else None
    p1 = tree.json("resistance", first, "params.json") if first else None
    out["setup.n_sleepers"] = _measure(_dig(s1, "n_sleepers"), "resistance", [first] if first else [])
    out["setup.push_speed"] = _measure(_dig(s1, "push_speed_m_s"), "resistance", [first] if first else [], scale=1000.0)
    out["setup.boundary_damping"] = _measure(_dig(p1, "bed_calibration", "boundary_damping"), "resistance",
                                             [first] if first else [])
    out["setup.t3_ballast_facet_friction"] = _measure(_dig(p1, "bed_calibration", "ballast_friction"), "resistance",
                                                      [first] if first else [], note="our ballast friction coefficient")
    out["setup.t3_asphalt_friction"] = _measure(_dig(p1, "bed_calibration", "asphalt_friction"), "resistance",
                                                [first] if first else [], note="our asphalt friction coefficient")
    for key in ("setup.t3_asphalt_pb_kn", "setup.t3_asphalt_dp_nratio", "setup.t3_asphalt_dp_sratio",
                "setup.t3_asphalt_pb_ten", "setup.t3_asphalt_pb_coh"):
        out[key] = Measure(status=NOT_RECORDED, note="PFC parameter without a one-to-one YADE counterpart")
    extras["resistance_runs"] = runs
    return out, extras


def _bed(tree):
    out, extras = {}, {}
    # the 16 cm bed (the paper's Figure 9 and its resistance test) first, where there are several
    runs = sorted(_runs_with(tree, "bed", "bed.json"), key=lambda run: "t16cm" not in run)
    chosen = None
    for run in runs:
        if (tree.json("bed", run, "bed.json") or {}).get("resolution") == "default":
            chosen = run
            break
    chosen = chosen or (runs[0] if runs else None)
    bed = tree.json("bed", chosen, "bed.json") if chosen else None
    rr = [chosen] if chosen else []
    out["setup.sleeper_spacing"] = _measure(_dig(bed, "sleeper_spacing_m"), "bed", rr)
    out["setup.ballast_thickness"] = _measure(_dig(bed, "ballast_under_sleeper_m"), "bed", rr)
    passing = _dig(bed, "ballast_passing_sample_pct")
    sieves = _dig(bed, "ballast_sieves_mm")
    for key, size in (("setup.sieve_22_4", 22.4), ("setup.sieve_31_5", 31.5), ("setup.sieve_40", 40.0),
                      ("setup.sieve_50", 50.0), ("setup.sieve_60", 60.0)):
        value = None
        if isinstance(passing, list) and isinstance(sieves, list):
            for s, v in zip(sieves, passing):
                if finite(s) is not None and abs(finite(s) - size) < 1e-6:
                    value = v
        out[key] = _measure(value, "bed", rr, note="gradation of the built bed")
    out["setup.sleeper_buried_depth"] = Measure(status=NOT_RECORDED, note="lib/bed.py BURIED_DEPTH_M, not in results")
    out["setup.n_ballast_shapes"] = Measure(status=NOT_RECORDED, note="lib/bed.py, not in results")
    extras["bed_runs"] = runs
    return out, extras


def _thickness(tree):
    out, extras = {}, {}
    th = tree.json("thickness", "summary.json")
    by = _dig(th, "by_thickness_cm") or {}
    run_of = {cm: (_keyed(by, cm) or {}).get("run") for cm in THICKNESSES_CM}

    def layer_value(cm, layer, key, scale=1.0, note=""):
        entry = _keyed(by, cm)
        run = run_of[cm]
        return _measure(_dig(entry, layer, key), "thickness", [run] if run else [], scale=scale, note=note)

    for cm in THICKNESSES_CM:
        for layer in ("ballast", "asphalt", "subgrade"):
            out[f"disp.{cm}.{layer}"] = layer_value(cm, layer, "peak_displacement_mm", 0.1)
            out[f"stress.{cm}.{layer}"] = layer_value(cm, layer, "peak_stress_MPa",
                                                      note="peak compressive stress (static part included)")
    v = VELOCITY_THICKNESS_CM
    for layer in LAYERS:
        out[f"table4.A_{layer}"] = layer_value(v, layer, "velocity_amplitude_m_s")
        out[f"table4.f_{layer}"] = layer_value(v, layer, "velocity_frequency_hz")
        out[f"table4.r2_{layer}"] = layer_value(v, layer, "velocity_r2")
        a = out[f"table4.A_{layer}"]
        out[f"derived.fitted_peak_{layer}"] = Measure(
            value=None if a.value is None else 2.0 * abs(a.value), experiment="thickness", runs=a.runs,
            status="ok" if a.value is not None else MISSING)
    for layer in ("ballast", "asphalt", "subgrade"):
        out[f"velocity.peak_{layer}"] = layer_value(v, layer, "peak_velocity_m_s")
    att = _keyed(_dig(th, "attenuation_ratios"), v)
    runs_v = [run_of[v]] if run_of[v] else []
    out["velocity.atten_ballast_asphalt"] = _measure(_dig(att, "ballast->asphalt"), "thickness", runs_v, scale=100.0)
    out["velocity.atten_asphalt_subgrade"] = _measure(_dig(att, "asphalt->subgrade"), "thickness", runs_v, scale=100.0)
    out["derived.atten_printed_asphalt_subgrade"] = out["velocity.atten_asphalt_subgrade"]
    red = _dig(th, "reduction_ratios", "ballast") or {}
    for quantity, ids in (("peak_displacement_mm", ("disp.reduction_ballast_8_16", "disp.reduction_ballast_16_24")),
                          ("peak_stress_MPa", ("stress.reduction_8_16", "stress.reduction_16_24"))):
        for step, key, pair in (("8->16", ids[0], ("8", "16")), ("16->24", ids[1], ("16", "24"))):
            runs = [run_of[c] for c in pair if run_of[c]]
            out[key] = _measure(_dig(red, quantity, step), "thickness", runs if len(runs) == 2 else [], scale=100.0)
    # Thickness, load and series of the 16 cm run.
    for cm in THICKNESSES_CM:
        out[f"setup.thickness_{cm}"] = _measure(
            _dig(tree.json("thickness", run_of[cm], "summary.json") if run_of[cm] else None, "asphalt_thickness_cm"),
            "thickness", [run_of[cm]] if run_of[cm] else [])
    r16 = run_of[v]
    p16 = tree.json("thickness", r16, "params.json") if r16 else None
    s16 = tree.json("thickness", r16, "summary.json") if r16 else None
    rr = [r16] if r16 else []
    out["setup.eq2_F0"] = _measure(_dig(p16, "parameters", "f0_kN"), "thickness", rr)
    out["setup.eq2_f"] = _measure(_dig(p16, "parameters", "frequency_hz"), "thickness", rr)
    out["setup.eq2_cycles"] = _measure(_dig(p16, "parameters", "cycles"), "thickness", rr)
    peak_load = finite(_dig(s16, "peak_load_kN"))
    out["setup.eq2_peak"] = _measure(None if peak_load is None else abs(peak_load), "thickness", rr,
                                     note="largest downward load applied")
    out["setup.contact_force"] = out["setup.eq2_peak"]
    for key in ("setup.contact_stress", "setup.contact_width"):
        out[key] = Measure(status=NOT_RECORDED, note="the load is applied as a force (load_length_m = 1)")
    series = tree.csv("thickness", r16, "series.csv") if r16 else None
    extras["thickness_run_16"] = r16
    extras["thickness_series_16"] = series
    extras["thickness_cycles_16"] = finite(_dig(p16, "parameters", "cycles"))
    extras["thickness_runs"] = [r for r in run_of.values() if r]
    extras["thickness_dynamic_stress"] = {cm: {layer: finite(_dig(_keyed(by, cm), layer, "dynamic_stress_MPa"))
                                               for layer in LAYERS} for cm in THICKNESSES_CM}
    extras["thickness_sleeper_disp_cm"] = {cm: layer_value(cm, "sleeper", "peak_displacement_mm", 0.1)
                                           for cm in THICKNESSES_CM}
    # Sign and drift of our 16 cm sleeper velocity.
    drift = Measure(experiment="thickness", runs=rr)
    if series is not None and "sleeper_displacement_mm" in series and "sleeper_velocity_m_s" in series:
        d = series["sleeper_displacement_mm"].to_numpy(float)
        vel = series["sleeper_velocity_m_s"].to_numpy(float)
        d, vel = d[np.isfinite(d)], vel[np.isfinite(vel)]
        cycles = extras["thickness_cycles_16"]
        if len(d) and cycles:
            drift = _measure(-(d[-1] - d[0]) / 10.0 / cycles, "thickness", rr,
                             note="net downward sleeper displacement over the run / cycles")
        if len(vel):
            extras["sleeper_velocity_range"] = (float(vel.min()), float(vel.max()))
    out["derived.sleeper_drift_per_cycle"] = drift
    return out, extras


def _speed(tree):
    out, extras = {}, {}
    sp = tree.json("speed", "summary.json")
    by = _dig(sp, "by_speed_kmh") or {}
    kinds = {}
    for v in SPEEDS_KMH:
        entry = _keyed(by, v) or {}
        run = entry.get("run")
        rr = [run] if run else []
        # the highest peak of a broadband spectrum jumps between runs; its centroid moves far less (README)
        centroid = finite(entry.get("centroid_frequency_hz"))
        out[f"speed.freq_{v}"] = _measure(
            entry.get("peak_frequency_hz"), "speed", rr,
            note="" if centroid is None else f"the spectrum's centroid is {centroid:.0f} Hz; one run's peak is no "
                                             f"stable figure, README Shortfalls")
        out[f"speed.amp_{v}"] = _measure(entry.get("peak_acceleration_g"), "speed", rr)
        out[f"setup.speed_{v}"] = _measure(v if entry else None, "speed", rr)
        if entry:
            kinds[v] = entry.get("load_data_kind")
    extras["speed_load_kinds"] = kinds
    extras["speed_runs"] = [(_keyed(by, v) or {}).get("run") for v in SPEEDS_KMH if (_keyed(by, v) or {}).get("run")]
    return out, extras


def collect_ours(tree):
    """Our value for every row id of ``PAPER`` and :func:`derived_values` (missing ones included).

    Parameters
    ----------
    tree : ResultsTree

    Returns
    -------
    ours : dict
        Row id -> :class:`Measure` in the row's unit.
    extras : dict
        Series, run lists and other numbers the figures and Sec. 4 paragraphs use.
    """
    ours, extras = {}, {}
    for part in (_specimen, _resistance, _bed, _thickness, _speed):
        o, e = part(tree)
        ours.update(o)
        extras.update(e)
    for key in list(PAPER) + list(derived_values()):
        ours.setdefault(key, Measure())
    return ours, extras


def reference_insitu_curve():
    """The in-situ reference curve (displacement mm, resistance kN): calibration/resistance/insitu_curve.csv,
    or the paper's measured fit sampled every 0.1 mm on 0-6 mm if that file is absent."""
    if os.path.isfile(INSITU_CURVE_CSV):
        frame = pd.read_csv(INSITU_CURVE_CSV)
        return frame["displacement_mm"].to_numpy(float), frame["resistance_kN"].to_numpy(float)
    y = np.round(np.arange(0.0, 6.05, 0.1), 10)
    return y, eq1(y, paper_resistance_fit("meas"))


def reference_lab_curve():
    """The laboratory reference curve (strain, stress MPa): calibration/specimen/lab_curve.csv, or the
    paper's Table 1 laboratory fit if that file is absent."""
    if os.path.isfile(LAB_CURVE_CSV):
        frame = pd.read_csv(LAB_CURVE_CSV)
        return frame["strain"].to_numpy(float), frame["stress_MPa"].to_numpy(float)
    return paper_specimen_curve("lab")


def read_loop(tree):
    """Rows of the closed-loop table from ``results/loop/*.json`` (``analysis residual --json`` output).

    Returns
    -------
    list of dict or None
        None if the folder has no JSON file. Each row: file, experiment, effect,
        mechanism, switch, rmse_before, rmse_after, r2_before, r2_after, n_points, y_column.
    """
    # summary.json repeats the per-experiment records
    files = sorted(f for f in glob.glob(tree.path("loop", "*.json")) if os.path.basename(f) != "summary.json")
    if not files:
        return None
    rows = []
    for path in files:
        name = os.path.basename(path)
        data = tree.json("loop", name)
        if not isinstance(data, dict):
            rows.append({"file": name, "experiment": MISSING, "effect": f"{MISSING} (unreadable)", "mechanism": MISSING,
                         "switch": MISSING, "rmse_before": None, "rmse_after": None, "r2_before": None,
                         "r2_after": None, "n_points": None, "y_column": ""})
            continue
        if "candidates" in data:
            # a closed-loop record (calibration/loop.py): the model's own error before and after the switch
            params = data.get("parameters") or {}
            switches = data.get("switches") or ([data["switch"]] if data.get("switch") else [])
            at_bound = set(data.get("at_bound_switches") or (switches[:1] if data.get("at_bound") else []))
            chosen = " + ".join(f"{s}={params.get(s, float('nan')):.4g}{' (at its bound)' if s in at_bound else ''}"
                                for s in switches)
            rows.append({
                "file": name, "experiment": data.get("experiment") or MISSING,
                "effect": str(data.get("effect")) if data.get("effect") is not None else MISSING,
                "mechanism": str(data.get("mechanism") or MISSING),
                "switch": f"{chosen} (model rerun)" if switches else "none (no candidate beat the baseline)",
                "rmse_before": finite(data.get("rmse_before")), "rmse_after": finite(data.get("rmse_after")),
                "r2_before": finite(data.get("r2_before")), "r2_after": finite(data.get("r2_after")),
                "n_points": finite(data.get("n_points")), "y_column": str(data.get("y_column") or ""),
            })
            continue
        mech = data.get("mechanism") if isinstance(data.get("mechanism"), dict) else None
        rows.append({
            "file": name, "experiment": data.get("experiment") or "not given (no --experiment)",
            "effect": str(data.get("effect")) if data.get("effect") is not None else MISSING,
            "mechanism": mech.get("name", MISSING) if mech else "not named (no --experiment)",
            "switch": (str(mech.get("switch")) if mech.get("switch") else "none") if mech else NOT_APPLICABLE,
            "rmse_before": finite(data.get("rmse_before")), "rmse_after": finite(data.get("rmse_after")),
            "r2_before": finite(data.get("r2_before")), "r2_after": finite(data.get("r2_after")),
            "n_points": finite(data.get("n_points")), "y_column": str(data.get("y_column") or ""),
        })
    return rows


# =============================================================================
# The tables
# =============================================================================
HEADERS = ("id", "quantity", "source", "paper", "ours", "unit", "Δ (ours - paper)", "Δ %", "trend agrees?", "our run")


def _ours_cell(m):
    if m.value is None:
        return m.status if m.status in (MISSING, NOT_RECORDED) else MISSING
    text = fmt(m.value)
    if m.n and m.n > 1:
        text += f" ± {fmt(m.sd)}" if m.sd is not None else ""
        text += f" (n={m.n})"
    return text


def _run_cell(tree, m):
    if m.value is None:
        return m.status if m.status == NOT_RECORDED else MISSING
    return format_provenance(tree, m.experiment, m.runs)


def number_row(tree, key, entry, m):
    """Cells of one number row (see ``HEADERS``)."""
    d, pct = difference(m.value, entry["value"])
    if m.value is None:
        d_cell = pct_cell = m.status if m.status == NOT_RECORDED else MISSING
    else:
        d_cell = f"{'+' if d >= 0 else ''}{fmt(d)}"
        pct_cell = NOT_APPLICABLE if pct is None else (f"{pct:+.1f} %" if abs(pct) < 1e4 else f"{pct:+.2e} %")
    quantity = entry["quantity"] + (f" [{entry['note']}]" if entry.get("note") else "")
    if m.value is not None and m.note:
        quantity += f" (ours: {m.note})"
    return [key, quantity, entry["source"], entry["printed"], _ours_cell(m), entry["unit"], d_cell, pct_cell,
            "", _run_cell(tree, m)]


def _sequence_text(values, unit, holds, direction):
    if any(v is None for v in values):
        return MISSING
    sep = {"decreasing": " > ", "increasing": " < "}.get(direction, ", ")
    verdict = {"decreasing": ("falls", "does not fall"), "increasing": ("rises", "does not rise"),
               "flat": ("flat", "not flat")}[direction]
    text = sep.join(fmt(v) for v in values) if holds else ", ".join(fmt(v) for v in values)
    extra = ""
    if direction == "flat":
        a = np.asarray(values, float)
        extra = f", spread {100 * np.ptp(a) / np.mean(np.abs(a)):.1f} % of mean"
    return f"{text} {unit}{extra}: {verdict[0] if holds else verdict[1]}"


def trend_row(tree, key, trend, ours):
    """Cells of one trend row: the paper's claim and its own numbers, ours, and whether they agree."""
    unit = PAPER[trend["sequences"][0][0]]["unit"]
    paper_seqs = [[paper_value(k) for k in seq] for seq in trend["sequences"]]
    ours_seqs = [[ours[k].value for k in seq] for seq in trend["sequences"]]
    paper_holds = trend_holds(paper_seqs, trend["direction"])
    ours_holds = trend_holds(ours_seqs, trend["direction"])
    paper_cell = f"{trend['claim']}; its numbers: " + "; ".join(
        _sequence_text(s, unit, trend_holds([s], trend["direction"]), trend["direction"]) for s in paper_seqs)
    if ours_holds is None:
        ours_cell = agrees = run = MISSING
    else:
        ours_cell = "; ".join(_sequence_text(s, unit, trend_holds([s], trend["direction"]), trend["direction"])
                              for s in ours_seqs)
        agrees = "yes" if ours_holds else "no"
        experiments = {ours[k].experiment for seq in trend["sequences"] for k in seq}
        runs = []
        for seq in trend["sequences"]:
            for k in seq:
                for r in ours[k].runs:
                    if r not in runs:
                        runs.append(r)
        run = format_provenance(tree, experiments.pop(), runs) if len(experiments) == 1 else MISSING
    quantity = trend["quantity"] + (f" [{trend['note']}]" if trend.get("note") else "")
    if paper_holds is False:
        quantity += " [the paper's own numbers do not show it]"
    return [key, quantity, trend["source"], paper_cell, ours_cell, unit, NOT_APPLICABLE, NOT_APPLICABLE, agrees, run]


def comparison_tables(tree, ours):
    """One table per group: number rows (``PAPER``) then trend rows (``TRENDS``), and the derived table.

    Returns
    -------
    list of (title, rows)
        ``rows``: lists of cells in the order of ``HEADERS``.
    """
    tables = []
    for group, title in GROUPS:
        rows = [number_row(tree, k, e, ours[k]) for k, e in PAPER.items() if e["group"] == group]
        rows += [trend_row(tree, k, t, ours) for k, t in TRENDS.items() if t["group"] == group]
        tables.append((title, rows))
    derived = derived_values()
    tables.append(("Derived from the paper's published fits (not printed in the paper)",
                   [number_row(tree, k, e, ours[k]) for k, e in derived.items()]))
    return tables


def experiments_overview(tree, extras):
    """Rows: experiment, summary file, status, provenance of its runs."""
    rows = []
    specs = (("specimen", "specimen/summary.json", extras.get("specimen_runs") or []),
             ("resistance", "resistance/summary.json", extras.get("resistance_runs") or []),
             ("thickness", "thickness/summary.json", extras.get("thickness_runs") or []),
             ("speed", "speed/summary.json", extras.get("speed_runs") or []),
             ("bed", "bed/*/bed.json", extras.get("bed_runs") or []))
    for name, summary, runs in specs:
        present = bool(glob.glob(tree.path(*summary.split("/"))))
        rows.append([name, summary, "present" if present else MISSING,
                     format_provenance(tree, name, runs) if runs else MISSING])
    loop = read_loop(tree)
    rows.append(["loop", "loop/*.json", f"{len(loop)} file(s)" if loop else MISSING, NOT_APPLICABLE])
    return rows


def loop_table(tree):
    """Headers and rows of the closed-loop table, or None if ``results/loop/`` has no result."""
    rows = read_loop(tree)
    if rows is None:
        return None
    headers = ("file", "experiment", "effect", "mechanism", "model switch", "rmse before", "rmse after",
               "R² before", "R² after", "points")
    out = []
    for r in rows:
        unit = f" ({r['y_column']})" if r["y_column"] else ""
        out.append([r["file"], r["experiment"], r["effect"], r["mechanism"], r["switch"],
                    fmt(r["rmse_before"]) + (unit if r["rmse_before"] is not None else ""),
                    fmt(r["rmse_after"]) + (unit if r["rmse_after"] is not None else ""),
                    fmt(r["r2_before"]), fmt(r["r2_after"]),
                    MISSING if r["n_points"] is None else f"{r['n_points']:.0f}"])
    return headers, out


def loop_rate_sentence(tree):
    """If the resistance loop pushed at another rate than the study's resistance run: which, and what its
    before/after are then (str), else None. Reads results/loop/resistance.json's baseline and the two runs'
    summary.json."""
    record = tree.json("loop", "resistance.json")
    baseline = _dig(record, "baseline")
    if not isinstance(baseline, str):
        return None
    loop_speed = finite(_dig(tree.json(*os.path.dirname(baseline).split("/"), "summary.json"), "push_speed_m_s"))
    study_speed = finite(_dig(tree.json("resistance", "seed1", "summary.json"), "push_speed_m_s"))
    if loop_speed is None or study_speed is None or loop_speed == study_speed:
        return None
    return (f"The resistance loop's baseline ({os.path.dirname(baseline)}) and candidates push at "
            f"{1000 * loop_speed:g} mm/s, a screening rate; the study's resistance (resistance/seed1) at "
            f"{1000 * study_speed:g} mm/s. Its rmse before and after are at the screening rate: a mechanism it "
            f"finds is a candidate for the study's push, not a measured improvement of it (section 2: push rate).")


# =============================================================================
# Sec. 4 of the report: paper figures that look physically doubtful
# =============================================================================
def _v(m, digits=3, scale=1.0):
    return MISSING if m is None or m.value is None else fmt(m.value * scale, digits)


def speed_ensemble_paragraph(tree):
    """The speed study over several packings, if run (str): per speed the spectrum figures' spread, and
    whether each rises with speed beyond it, beside the paper's claim that peak frequency and amplitude rise."""
    ens = tree.json("speed_seeds", "summary.json")
    by = _dig(ens, "by_speed_kmh") or {}
    trend = _dig(ens, "trend_with_speed") or {}
    keys = ("peak_frequency_hz", "peak_acceleration_g", "centroid_frequency_hz")
    try:
        speeds = sorted(by, key=float)
        rows = {k: [(by[v][k]["median"], by[v][k]["mean"], by[v][k]["sd"]) for v in speeds] for k in keys}
        verdict = {k: (trend[k]["slope_per_kmh"], trend[k]["slope_stderr_per_kmh"], trend[k]["p_value"],
                       trend[k]["rises"]) for k in keys}
        n = [by[v]["n"] for v in speeds]
    except (KeyError, TypeError, ValueError):
        return (f"The speed study over several packings: {MISSING} (make speed-seeds: the three speeds on seeds 2 "
                f"and 3 besides make speed's seed 1; not part of make study).")

    def spread(k, digits):
        return " / ".join(f"{mean:.{digits}f} ± {sd:.{digits}f}" if sd is not None else f"{mean:.{digits}f}"
                          for _, mean, sd in rows[k])

    def slope(k, unit):
        b, se, pv, rises = verdict[k]
        return f"{b:+.3g} ± {se:.2g} {unit} per km/h (p = {pv:.2g}; {'rises' if rises else 'no rise'} beyond the scatter)"

    return (f"{'/'.join(str(x) for x in n)} runs at {' / '.join(speeds)} km/h (packings: seeds of the 16 cm bed; "
            f"SYNTHESIZED loads). Median spectrum peak {' / '.join(f'{m:.0f}' for m, _, _ in rows['peak_frequency_hz'])} Hz "
            f"(mean ± SD {spread('peak_frequency_hz', 0)} Hz); peak acceleration {spread('peak_acceleration_g', 2)} g; "
            f"centroid {spread('centroid_frequency_hz', 0)} Hz. Slopes over all runs: peak frequency "
            f"{slope('peak_frequency_hz', 'Hz')}; peak acceleration {slope('peak_acceleration_g', 'g')}; centroid "
            f"{slope('centroid_frequency_hz', 'Hz')}. The paper (§3.4, conclusion 3): peak frequency "
            f"{paper_value('speed.freq_80'):g} / {paper_value('speed.freq_120'):g} / {paper_value('speed.freq_160'):g} Hz "
            f"and amplitude {paper_value('speed.amp_80'):g} / {paper_value('speed.amp_120'):g} / "
            f"{paper_value('speed.amp_160'):g} g, both rising with speed (one figure per speed, no spread given).")


def rate_paragraph(tree):
    """Whether a faster push gives the paper's 1 mm/s curve within 2 % (str): over packings if run (each
    packing's level difference, the mean with its interval, the verdict), else make study's seed-1 pair."""
    study_rate = _study_rate_sentence(tree)
    rate = tree.json("resistance", "rate_seeds.json")
    try:
        diffs = [100 * float(pair["level_difference"]) for pair in rate["pairs"]]
        low, high = (100 * float(v) for v in rate["level_difference_ci"])
        mean, tol = 100 * float(rate["level_difference_mean"]), 100 * float(rate["tolerance"])
        confidence, equivalent = 100 * float(rate["confidence"]), bool(rate["equivalent_within_tolerance"])
        p_value = finite(rate.get("p_no_rate_effect"))
    except (KeyError, TypeError, ValueError):
        return f"{_rate_pair_sentence(tree)} The push-rate test over packings: {MISSING} " \
               f"(make resistance-rate-seeds: seeds 2 and 3 pushed at 0.02 m/s and at 1 mm/s, ~1 h 10 min on " \
               f"2 cores after make study; not part of it). {study_rate}"
    verdict = (f"equivalent within ±{tol:g} %" if equivalent else
               f"not shown equivalent within ±{tol:g} % (the interval must lie inside it)")
    p_text = f", p = {p_value:.2g} for no rate effect" if p_value is not None else ""
    return (f"{len(diffs)} packings, each pushed at both rates. Level of the faster push over 0.5-6 mm against the "
            f"slower: {' / '.join(f'{d:+.1f}' for d in diffs)} %; mean {mean:+.1f} %, {confidence:g} % interval "
            f"{low:+.0f} … {high:+.0f} %{p_text}: {verdict}. {study_rate}")


def _study_rate_sentence(tree):
    """At what rate the study's resistance run pushed, read from its summary.json, against the paper's (str)."""
    speed = finite(_dig(tree.json("resistance", "seed1", "summary.json"), "push_speed_m_s"))
    if speed is None:
        return f"The study's push rate: {MISSING} (results/resistance/seed1/summary.json: push_speed_m_s)."
    where = "results/resistance/seed1/summary.json: push_speed_m_s"
    paper_mm_s = paper_value("setup.push_speed")
    if math.isclose(1000 * speed, paper_mm_s):
        return (f"make study pushes at the paper's {paper_mm_s:g} mm/s (§2.2; {where}); the closed loop screens its "
                f"candidates faster.")
    return f"make study's resistance pushed at {1000 * speed:g} mm/s, not the paper's {paper_mm_s:g} mm/s (§2.2; {where})."


def _rate_pair_sentence(tree):
    """make study's seed-1 pair (results/resistance/rate_check.json: the loop's 0.02 m/s push against the
    1 mm/s one), or that it is missing (str)."""
    pair = tree.json("resistance", "rate_check.json")
    try:
        level, point = 100 * float(pair["level_difference"]), 100 * float(pair["relative_difference"])
        fast, slow = float(pair["mean_fast_kN"]), float(pair["mean_slow_kN"])
    except (KeyError, TypeError, ValueError):
        return f"Seed 1 at 0.02 m/s against 1 mm/s: {MISSING} (make resistance-rate)."
    return (f"Seed 1, 0.02 m/s against 1 mm/s over 0.5-6 mm (results/resistance/rate_check.json): level "
            f"{fast:.2f} against {slow:.2f} kN ({level:+.1f} %; {point:.0f} % point by point). One packing cannot "
            f"tell a rate effect from another path of the same chaotic push (yade_scripts/resistance.py's "
            f"docstring: same-rate pushes differ up to 6 %).")


def doubtful_paragraphs(tree, ours, extras):
    """Short factual paragraphs on the paper's doubtful numbers, with ours where present (list of str)."""
    out = []
    disp = {cm: [paper_value(f"disp.{cm}.{x}") for x in ("ballast", "asphalt", "subgrade")] for cm in THICKNESSES_CM}
    sigma = paper_value("setup.contact_stress") / 1000.0       # MPa
    h = paper_value("setup.ballast_thickness")                  # m
    lo, hi = (1000.0 * sigma * h / e for e in reversed(BALLAST_LAYER_MODULUS_MPA))  # mm
    text = (f"Displacements of centimetres under a 120 kN sleeper load (§3.2, Fig. 13). The paper gives vertical "
            f"dynamic displacements of {disp['8'][0]:g}/{disp['16'][0]:g}/{disp['24'][0]:g} cm in the ballast, "
            f"{disp['8'][1]:g}/{disp['16'][1]:g}/{disp['24'][1]:g} cm in the asphalt layer and "
            f"{disp['8'][2]:g}/{disp['16'][2]:g}/{disp['24'][2]:g} cm in the subgrade (8/16/24 cm of asphalt) under "
            f"the Eq. 2 load of 2F0 = {paper_value('setup.eq2_peak'):g} kN, i.e. {paper_value('setup.contact_stress'):g} kPa "
            f"under a {paper_value('setup.contact_width'):g} m wide sleeper. A {h:g} m ballast layer with a resilient "
            f"modulus of {BALLAST_LAYER_MODULUS_MPA[0]:g}-{BALLAST_LAYER_MODULUS_MPA[1]:g} MPa shortens by σh/E = "
            f"{lo:.1f}-{hi:.1f} mm under that stress; centimetres per load cycle mean a bearing failure or a ratcheting "
            f"settlement, not a dynamic (recoverable) deflection. The asphalt-layer numbers also rise from 16 to 24 cm "
            f"({disp['16'][1]:g} → {disp['24'][1]:g} cm) although the text says they fall.")
    sl = extras.get("thickness_sleeper_disp_cm", {})
    if ours["disp.16.ballast"].value is not None:
        text += (f" Ours ({format_provenance(tree, 'thickness', ours['disp.16.ballast'].runs)}): at 16 cm the sleeper "
                 f"moves down by up to {_v(sl.get('16'))} cm, the ballast {_v(ours['disp.16.ballast'])} cm, the asphalt "
                 f"layer {_v(ours['disp.16.asphalt'])} cm and the subgrade {_v(ours['disp.16.subgrade'])} cm "
                 f"(8 cm: ballast {_v(ours['disp.8.ballast'])} cm; 24 cm: {_v(ours['disp.24.ballast'])} cm). Our plane "
                 f"bed ratchets too (README, known shortfalls), so agreement in size is not evidence of a right answer.")
    else:
        text += " Ours: the thickness results are missing."
    out.append(text)

    st = {cm: [paper_value(f"stress.{cm}.{x}") for x in ("ballast", "asphalt", "subgrade")] for cm in THICKNESSES_CM}
    width_cm = 100.0 * paper_value("setup.contact_force") / (1000.0 * max(st[cm][2] for cm in THICKNESSES_CM))
    ratios = [st[cm][2] / st[cm][0] for cm in THICKNESSES_CM]
    text = (f"Subgrade stress above the ballast stress (§3.3, Fig. 14). The subgrade peaks are "
            f"{st['8'][2]:g}/{st['16'][2]:g}/{st['24'][2]:g} MPa against {st['8'][0]:g}/{st['16'][0]:g}/{st['24'][0]:g} "
            f"MPa in the ballast ({min(ratios):.1f}-{max(ratios):.1f} times) and {sigma:.2f} MPa under the sleeper, "
            f"the contact stress the paper uses to size its load. In a plane model the vertical force through any "
            f"horizontal section is the applied load plus the weight above (about 0.01 MPa per half metre of soil), so "
            f"spreading with depth can only lower the mean stress; a local {max(st[cm][2] for cm in THICKNESSES_CM):g} MPa "
            f"in the subgrade would need the whole {paper_value('setup.contact_force'):g} kN to pass through about "
            f"{width_cm:.0f} cm of width (per metre of track) after crossing the ballast and asphalt layers.")
    if all(ours[f"stress.{cm}.{x}"].value is not None for cm in THICKNESSES_CM for x in ("ballast", "subgrade")):
        text += (f" Ours ({format_provenance(tree, 'thickness', ours['stress.16.ballast'].runs)} and the 8/24 cm runs): "
                 f"ballast {'/'.join(_v(ours[f'stress.{cm}.ballast']) for cm in THICKNESSES_CM)} MPa, asphalt "
                 f"{'/'.join(_v(ours[f'stress.{cm}.asphalt']) for cm in THICKNESSES_CM)} MPa, subgrade "
                 f"{'/'.join(_v(ours[f'stress.{cm}.subgrade']) for cm in THICKNESSES_CM)} MPa (peak compressive "
                 f"stress of the measurement circles, static part included).")
    else:
        text += " Ours: the thickness results are missing."
    out.append(text)

    two_a = {x: 2 * paper_value(f"table4.A_{x}") for x in LAYERS}
    peaks = {x: paper_value(f"velocity.peak_{x}") for x in ("ballast", "asphalt", "subgrade")}
    att_fit = (attenuation_percent(two_a["ballast"], two_a["asphalt"]),
               attenuation_percent(two_a["asphalt"], two_a["subgrade"]))
    drift = table4_drift_per_cycle_cm(paper_value("table4.A_sleeper"), paper_value("table4.f_sleeper"))
    text = (f"Table 4 against the quoted velocity peaks, and a velocity that never changes sign (§3.1). The fits "
            f"v = A(-1 - sin(2πft - π/2)) = -A(1 - cos 2πft) run from 0 to -2A: 2A = {two_a['ballast']:.2f}/"
            f"{two_a['asphalt']:.2f}/{two_a['subgrade']:.2f} m/s for ballast/asphalt/subgrade, while the text quotes "
            f"peaks of {peaks['ballast']:g}/{peaks['asphalt']:g}/{peaks['subgrade']:g} m/s "
            f"({peaks['ballast'] / two_a['ballast']:.2f}/{peaks['asphalt'] / two_a['asphalt']:.2f}/"
            f"{peaks['subgrade'] / two_a['subgrade']:.2f} times). The fitted amplitudes attenuate by {att_fit[0]:.1f} % "
            f"and {att_fit[1]:.1f} %, not {paper_value('velocity.atten_ballast_asphalt'):g} % and "
            f"{paper_value('velocity.atten_asphalt_subgrade'):g} % (the printed peaks give "
            f"{attenuation_percent(peaks['ballast'], peaks['asphalt']):.1f} % and "
            f"{attenuation_percent(peaks['asphalt'], peaks['subgrade']):.1f} %). The fitted velocity is never positive "
            f"and its mean is -A: integrated, the sleeper moves down A/f = {paper_value('table4.A_sleeper'):g}/"
            f"{paper_value('table4.f_sleeper'):g} = {drift:.2f} cm per cycle "
            f"({3 * drift:.1f} cm over the three cycles) and never comes back. The fitted f "
            f"({paper_value('table4.f_sleeper'):g} → {paper_value('table4.f_subgrade'):g} Hz) are below the load's "
            f"{paper_value('setup.eq2_f'):g} Hz; a form without a phase can absorb a lag only by a lower f.")
    vr = extras.get("sleeper_velocity_range")
    if ours["table4.A_sleeper"].value is not None or vr:
        runs = ours["table4.A_sleeper"].runs or ours["derived.sleeper_drift_per_cycle"].runs
        text += f" Ours ({format_provenance(tree, 'thickness', runs)}):"
        if vr:
            text += (f" the 16 cm sleeper velocity ranges from {fmt(vr[0], 3)} to {fmt(vr[1], 3)} m/s "
                     f"({'it changes sign' if vr[0] < 0 < vr[1] else 'it does not change sign'});")
        text += (f" our Table 4 fit gives A = {_v(ours['table4.A_sleeper'])} m/s, f = {_v(ours['table4.f_sleeper'])} Hz, "
                 f"R² = {_v(ours['table4.r2_sleeper'])}; the sleeper's net settlement is "
                 f"{_v(ours['derived.sleeper_drift_per_cycle'])} cm per cycle.")
    else:
        text += " Ours: the thickness results are missing."
    out.append(text)

    r4, r6 = fits_agreement(4.0), fits_agreement(6.0)
    y_r = y_max_for_correlation(paper_value("resistance.correlation"))
    y_r2 = y_max_for_correlation(paper_value("resistance.correlation"), squared=True)
    at = fits_agreement(math.floor(y_r * 10 + 1e-9) / 10) if y_r else None  # last 0.1 mm end with r >= target
    text = (f"The resistance correlation of {paper_value('resistance.correlation'):g} (§2.2). Computed from the two "
            f"published Eq. 1 fits sampled every 0.1 mm, Pearson r is {r4['pearson_r']:.3f} over 0-4 mm and "
            f"{r6['pearson_r']:.3f} over 0-6 mm; it equals {paper_value('resistance.correlation'):g} only if the comparison "
            f"stops near y = {fmt(y_r, 2)} mm (r² = {paper_value('resistance.correlation'):g} near y = {fmt(y_r2, 2)} mm). "
            + (f"Even there the simulated fit predicts the measured one poorly (R² = {fmt(at['r2'], 2)}, rmse "
               f"{at['rmse_kN']:.2f} kN; the two differ by {at['max_abs_difference_kN']:.2f} kN at most, "
               f"{abs(paper_value('resistance.Q0_meas') - paper_value('resistance.Q0_sim')):.2f} kN at y = 0 from Q0 alone). "
               if at else "")
            + "The 0.925 is a shape correlation over a range shorter than the 0-6 mm of our reference, not an agreement "
              "of values.")
    m = ours["resistance.correlation"]
    if m.value is not None:
        ov = extras.get("resistance_overlap")
        text += (f" Ours ({format_provenance(tree, 'resistance', m.runs)}): Pearson r = {fmt(m.value, 3)} against the "
                 f"in-situ curve over {fmt(ov[0], 2)}-{fmt(ov[1], 2)} mm, R² = {_v(extras.get('resistance_r2_vs_measured'))}, "
                 f"rmse {_v(extras.get('resistance_rmse_vs_measured'))} kN.")
    else:
        text += " Ours: the resistance results are missing."
    out.append(text)
    return out


READINGS = (
    "Table 1 gives no units: σ is read in kPa with ε a ratio (the only reading that reaches 5.37 MPa at a measurable "
    "strain, εp = 0.061), and the reduce segment y = 1/x^m as σ/σp = (ε/εp)^-m (calibration/specimen/README.md).",
    "The R² 0.994/0.957 of §2.1 are read as the agreement of the simulated with the laboratory curve before/after the "
    "peak; ours are R² of our curve against the rebuilt laboratory curve.",
    "The 0.925 of §2.2 is not said to be Pearson r or R², nor over which displacements; ours is Pearson r over the "
    "overlap of our run with the 0-6 mm in-situ curve.",
    "Table 4 and the velocity peaks of §3.1 do not name the asphalt thickness; they are compared with our 16 cm run. "
    "Table 4 writes the fits as F(t) and gives no unit; A is read in m/s.",
    "§3.2 writes \"to the thickness of 8 cm is 4.23 cm, 2.48 cm, and 0.71 cm\" for the second set: read as 16 cm.",
    "The reduction ratios (6.6 %/4.9 %, 25 %/50 %) are successive (8 → 16, 16 → 24 cm); the stress ratios name no "
    "layer, the ballast stresses reproduce them (analysis/track.py reduction_ratio).",
    "\"Vertical dynamic displacement\" is read as the largest downward displacement from the start of the run, "
    "\"vertical dynamic stress peak\" as the largest compressive stress (our dynamic_stress_MPa, peak minus start, is "
    "in the summary files).",
    "Fig. 16's amplitude normalisation is not stated; ours is the single-sided, window-corrected amplitude in g.",
    "The specimen's \"912 clump elements\" cannot be 5-20 mm stones in a 50 × 100 mm section; read as the disks making "
    "up about 30 stones. Table 3's ballast values are blank in our copy of the paper; only the printed values are listed.",
)


# =============================================================================
# Figures
# =============================================================================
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


def natural_key(name):
    """Sort key that orders run names by their numbers: t8cm < t16cm < t24cm, v80kmh < v120kmh."""
    import re

    return [int(part) if part.isdigit() else part for part in re.split(r"(\d+)", str(name))]


def _runs_with(tree, experiment, filename):
    return sorted((os.path.basename(os.path.dirname(p)) for p in glob.glob(tree.path(experiment, "*", filename))),
                  key=natural_key)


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
        runs = extras.get("thickness_runs") or _runs_with(tree, "thickness", "summary.json")
        specs.append((tree.path("thickness", "thickness.png"),
                      "Figs. 12-14 (§3.1-3.3): velocity, displacement and stress by layer for 8/16/24 cm of asphalt",
                      "thickness", runs))
    for run in _runs_with(tree, "thickness", "track.png"):
        path = tree.path("thickness", run, "track.png")
        specs.append((path, f"Figs. 12-14 (§3.1-3.3): load, velocity, displacement and stress of each layer, "
                            f"thickness run {run}", "thickness", run))
    if tree.exists("speed", "speed_spectra.png"):
        runs = extras.get("speed_runs") or _runs_with(tree, "speed", "summary.json")
        specs.append((tree.path("speed", "speed_spectra.png"),
                      "Fig. 16 (§3.4): ballast acceleration spectra at 80/120/160 km/h (SYNTHESIZED loads)",
                      "speed", runs))
    if tree.exists("resistance", "rate_seeds.png"):
        specs.append((tree.path("resistance", "rate_seeds.png"),
                      "§2.2 push rate over packings: each packing's resistance at the default rate and at the paper's "
                      "1 mm/s, and the level differences against the ±2 % asked", "resistance",
                      _runs_with(tree, "resistance", "summary.json")))
    if tree.exists("speed_seeds", "speed_seeds.png"):
        specs.append((tree.path("speed_seeds", "speed_seeds.png"),
                      "Fig. 16 (§3.4) over packings: each run's spectrum peak, centroid and peak acceleration against "
                      "speed, mean ± SD per speed (SYNTHESIZED loads; with make speed's seed-1 runs)",
                      "speed_seeds", _runs_with(tree, "speed_seeds", "summary.json")))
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


def specimen_comparison_figure(series_by_run):
    """Ours beside the paper (Fig. 4 / Table 1): our curves, the rebuilt lab curve, the paper's simulated fit.

    ``series_by_run``: {run: DataFrame with strain (-) and stress_MPa}. Returns PNG bytes or None.
    """
    series_by_run = {r: s for r, s in series_by_run.items()
                     if s is not None and {"strain", "stress_MPa"} <= set(s.columns)}
    if not series_by_run:
        return None
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    e, s = reference_lab_curve()
    ax.plot(e, s, "k-", lw=2, label="laboratory (rebuilt from Table 1 fit)")
    e, s = paper_specimen_curve("sim")
    ax.plot(e, s, "k--", lw=1.5, label="paper's PFC2D fit (Table 1, peak 5.42 MPa)")
    for run, series in sorted(series_by_run.items()):
        ax.plot(series["strain"], series["stress_MPa"], lw=1, alpha=0.8, label=f"ours: {run}")
    ax.set_xlabel("axial strain (-)")
    ax.set_ylabel("axial stress (MPa)")
    ax.set_xlim(left=0)
    ax.set_ylim(bottom=0)
    ax.legend(fontsize=7)
    ax.set_title("uniaxial compression: ours vs the paper (Fig. 4, Table 1)", fontsize=9)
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
    ax.set_title("longitudinal resistance: ours vs the paper (Eq. 1)", fontsize=9)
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
    axes[0].set_title("vertical velocity: ours vs the paper's Table 4 fits", fontsize=9)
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


def comparison_figures(tree, ours, extras):
    """The figures drawn by the report itself: ours beside the paper's curves (list of Figure; notes for missing)."""
    figures, notes = [], []
    specs = (
        (lambda: specimen_comparison_figure(extras.get("specimen_series") or {}),
         "Fig. 4 / Table 1 (§2.1), drawn by the report: our stress-strain curves beside the laboratory curve "
         "(calibration/specimen/lab_curve.csv, rebuilt from the paper's fit) and the paper's simulated two-stage fit "
         "σ = 88217ε - 1.21ε² + 5.72ε³ (kPa) to 5.42 MPa, then (ε/εp)^-1.18",
         "specimen series.csv", "specimen", extras.get("specimen_runs") or []),
        (lambda: resistance_comparison_figure(extras.get("resistance_series")),
         "Eq. 1 (§2.2), drawn by the report: our resistance series beside the in-situ fit "
         "Q = 8.59 - 17.55y + 30.01y^(3/4) (calibration/resistance/insitu_curve.csv) and the paper's simulated fit "
         "Q = 2.63 - 13.01y + 27.26y^(3/4)", "resistance series.csv", "resistance", extras.get("resistance_runs") or []),
        (lambda: velocity_comparison_figure(extras.get("thickness_series_16")),
         "Table 4 / Fig. 12 (§3.1), drawn by the report: our velocity records (16 cm run) beside the paper's fitted "
         "curves A(-1 - sin(2πft - π/2))", "thickness 16 cm series.csv", "thickness",
         [extras["thickness_run_16"]] if extras.get("thickness_run_16") else []),
        (lambda: thickness_comparison_figure(ours),
         "Figs. 13-14 (§3.2-3.3), drawn by the report: the paper's displacements and stresses (hatched) beside ours",
         "thickness/summary.json", "thickness", extras.get("thickness_runs") or []),
        (lambda: speed_comparison_figure(ours),
         "Fig. 16 (§3.4), drawn by the report: spectrum peak frequency and amplitude against speed, paper and ours "
         "(our loads are synthesized)", "speed/summary.json", "speed", extras.get("speed_runs") or []),
    )
    for make, caption, source, experiment, runs in specs:
        png = make()
        if png is None:
            notes.append(f"{caption.split(',')[0]}: {MISSING} (no {source})")
            continue
        figures.append(Figure(caption=f"{caption}. {format_provenance(tree, experiment, runs)}.", png=png,
                              source=f"drawn by analysis/report.py from {source}", made_here=True))
    return figures, notes


# =============================================================================
# The document: blocks rendered to Markdown and HTML
# =============================================================================
def build_document(results_dir, with_figures=True):
    """Everything the report says, as a list of blocks, plus a machine-readable summary.

    Parameters
    ----------
    results_dir : str
        The results tree.
    with_figures : bool
        Read and draw the figures (False: tables and text only).

    Returns
    -------
    blocks : list of tuple
        ("h1"|"h2"|"h3"|"p"|"warn", text), ("ul", items), ("table", headers, rows),
        ("figure", Figure).
    info : dict
        rows (id -> {paper, ours, unit, ...}), missing (ids), figures (count), warnings.
    """
    if not os.path.isdir(results_dir):
        raise AnalysisInputError(f"{results_dir}: no such results folder (give --results the folder that holds "
                                 f"specimen/, resistance/, thickness/, speed/ ...)")
    tree = ResultsTree(results_dir)
    ours, extras = collect_ours(tree)
    blocks = [("h1", "Asphalt graded gravel under a ballasted track: the paper's numbers and ours")]
    kinds = extras.get("speed_load_kinds") or {}
    kind_text = (", ".join(f"{v} km/h: {k or MISSING}" for v, k in kinds.items()) if kinds else
                 f"the speed results are {MISSING}")
    blocks.append(("warn", "The speed-study load files (§3.4; loads/data/vertical_load_80kmh.txt, _120kmh, _160kmh) are "
                           "SYNTHESIZED stand-ins made by loads.synth, not measured data: the paper's \"vertical load "
                           f"data.txt\" is not published. load_data_kind recorded by our runs: {kind_text}."))
    blocks.append(("p", f"Generated {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} by analysis/report.py from "
                        f"{os.path.abspath(results_dir)}. The laboratory stress-strain curve and the in-situ resistance "
                        f"curve we compare with are rebuilt from the paper's published fits (the raw data are not "
                        f"public); the Table 4 curves are the paper's fits. \"paper\" columns hold the paper's "
                        f"published numbers (PAPER in analysis/paper.py, each with its section); \"ours\" is converted "
                        f"to the paper's unit, as the mean ± sample SD (n runs) where several seeds were run. A result "
                        f"absent from the results tree is shown as \"{MISSING}\", never filled in; \"{NOT_RECORDED}\" "
                        f"marks a set-up number our runs do not store."))
    blocks.append(("h2", "1. Results present"))
    blocks.append(("table", ("experiment", "file", "status", "runs (resolution · seed · YADE · wall time)"),
                   experiments_overview(tree, extras)))

    blocks.append(("h2", "2. Every number the paper reports, and ours"))
    blocks.append(("p", "Δ = ours - paper in the row's unit; Δ % relative to the paper's value. Trend rows give the "
                        "paper's claim with its own numbers and whether ours show the same trend."))
    info_rows = {}
    for title, rows in comparison_tables(tree, ours):
        blocks.append(("h3", title))
        blocks.append(("table", HEADERS, rows))
        for r in rows:
            info_rows[r[0]] = dict(zip(HEADERS[1:], r[1:]))

    blocks.append(("h3", "Train speed over packings (make speed-seeds, results/speed_seeds/)"))
    blocks.append(("p", speed_ensemble_paragraph(tree)))
    blocks.append(("h3", "Push rate of the resistance test over packings (make resistance-rate, make resistance-rate-seeds)"))
    blocks.append(("p", rate_paragraph(tree)))

    blocks.append(("h2", "3. Closed loop: residual diagnosis of measured vs simulated (results/loop/)"))
    loop = loop_table(tree)
    if loop is None:
        blocks.append(("p", f"Closed-loop results: {MISSING} (no results/loop/*.json; make them with "
                            f"/usr/bin/python3 -m analysis residual ... --experiment E --json results/loop/NAME.json)."))
    else:
        blocks.append(("p", "A row marked \"model rerun\" (make loop, calibration/loop.py) gives the model's own error "
                            "against the measured curve before and after the switch was turned on and the model run "
                            "again. The other rows are analysis residual outputs: there \"rmse after\" is what the "
                            "fitted effect itself would leave, a statistical correction, not a model result."))
        blocks.append(("table", loop[0], loop[1]))
        rate_note = loop_rate_sentence(tree)
        if rate_note:
            blocks.append(("p", rate_note))

    blocks.append(("h2", "4. Paper figures that look physically doubtful"))
    for text in doubtful_paragraphs(tree, ours, extras):
        blocks.append(("p", text))

    blocks.append(("h2", "5. Figures"))
    n_figures = 0
    if with_figures:
        figs = run_figures(tree, extras)
        made, notes = comparison_figures(tree, ours, extras)
        if not figs:
            blocks.append(("p", f"Figures of the runs: {MISSING}."))
        for fig in figs + made:
            blocks.append(("figure", fig))
        n_figures = len(figs) + len(made)
        if notes:
            blocks.append(("ul", notes))
    blocks.append(("h2", "6. How the paper was read"))
    blocks.append(("ul", list(READINGS)))
    if tree.warnings:
        blocks.append(("h2", "Warnings"))
        blocks.append(("ul", list(tree.warnings)))
    missing = [k for k, m in ours.items()
               if m.value is None and m.status == MISSING and (k in PAPER or k.startswith("derived."))]
    return blocks, {"rows": info_rows, "missing": sorted(missing), "figures": n_figures, "warnings": tree.warnings}


def _md_cell(text):
    return str(text).replace("|", "\\|").replace("\n", " ")


def render_markdown(blocks):
    """The blocks as Markdown (figures as captions with their source; the images are in index.html)."""
    out, n = [], 0
    for block in blocks:
        kind = block[0]
        if kind == "h1":
            out.append(f"# {block[1]}\n")
        elif kind == "h2":
            out.append(f"## {block[1]}\n")
        elif kind == "h3":
            out.append(f"### {block[1]}\n")
        elif kind == "p":
            out.append(f"{block[1]}\n")
        elif kind == "warn":
            out.append(f"> **{block[1]}**\n")
        elif kind == "ul":
            out.append("\n".join(f"- {item}" for item in block[1]) + "\n")
        elif kind == "table":
            headers, rows = block[1], block[2]
            lines = ["| " + " | ".join(_md_cell(h) for h in headers) + " |",
                     "|" + "|".join("---" for _ in headers) + "|"]
            lines += ["| " + " | ".join(_md_cell(c) for c in row) + " |" for row in rows]
            out.append("\n".join(lines) + "\n")
        elif kind == "figure":
            n += 1
            fig = block[1]
            out.append(f"**Figure {n}.** {fig.caption} (source: {fig.source}; embedded in index.html)\n")
    return "\n".join(out)


_CSS = """
body{font-family:sans-serif;max-width:1400px;margin:1em auto;padding:0 1em;color:#222;line-height:1.4}
table{border-collapse:collapse;margin:0.5em 0 1.5em;font-size:12px}
th,td{border:1px solid #bbb;padding:3px 5px;vertical-align:top;text-align:left}
th{background:#eee} td.missing{color:#a00;font-style:italic}
p.warn{background:#fff3cd;border:1px solid #e0b000;padding:0.6em;font-weight:bold}
figure{margin:1em 0;border-top:1px solid #ddd;padding-top:0.5em} figure img{max-width:100%}
figcaption{font-size:13px;color:#333}
"""


def render_html(blocks):
    """The blocks as one self-contained HTML page (figures embedded as data:image/png;base64)."""
    esc = html.escape
    title = next((b[1] for b in blocks if b[0] == "h1"), "report")
    out = ["<!DOCTYPE html>", "<html lang=\"en\"><head><meta charset=\"utf-8\">", f"<title>{esc(title)}</title>",
           f"<style>{_CSS}</style></head><body>"]
    n = 0
    for block in blocks:
        kind = block[0]
        if kind in ("h1", "h2", "h3"):
            out.append(f"<{kind}>{esc(block[1])}</{kind}>")
        elif kind == "p":
            out.append(f"<p>{esc(block[1])}</p>")
        elif kind == "warn":
            out.append(f"<p class=\"warn\">{esc(block[1])}</p>")
        elif kind == "ul":
            out.append("<ul>" + "".join(f"<li>{esc(str(i))}</li>" for i in block[1]) + "</ul>")
        elif kind == "table":
            headers, rows = block[1], block[2]
            parts = ["<table><thead><tr>" + "".join(f"<th>{esc(str(h))}</th>" for h in headers) + "</tr></thead><tbody>"]
            for row in rows:
                rid = f" id=\"row-{esc(str(row[0]))}\"" if headers and headers[0] == "id" else ""
                cells = "".join(
                    f"<td class=\"missing\">{esc(str(c))}</td>" if str(c) in (MISSING, NOT_RECORDED)
                    else f"<td>{esc(str(c))}</td>" for c in row)
                parts.append(f"<tr{rid}>{cells}</tr>")
            parts.append("</tbody></table>")
            out.append("".join(parts))
        elif kind == "figure":
            n += 1
            fig = block[1]
            data = base64.b64encode(fig.png).decode("ascii")
            out.append(f"<figure><img alt=\"Figure {n}\" src=\"data:image/png;base64,{data}\">"
                       f"<figcaption><b>Figure {n}.</b> {esc(fig.caption)} <i>(source: {esc(fig.source)})</i>"
                       f"</figcaption></figure>")
    out.append("</body></html>")
    return "\n".join(out) + "\n"


def write_text(path, text):
    """Write ``text`` (UTF-8) to ``path`` atomically (analysis.io.atomic_write)."""
    def write(tmp):
        with open(tmp, "w", encoding="utf-8") as stream:
            stream.write(text)

    atomic_write(path, write)


def build_report(results_dir, out_dir):
    """Write ``out_dir/index.html`` and ``out_dir/summary.md`` from ``results_dir``.

    Returns
    -------
    dict
        index_html, summary_md (paths), rows (number of table rows), missing (ids of
        missing results), figures (count), warnings.
    """
    blocks, info = build_document(results_dir)
    index = os.path.join(out_dir, "index.html")
    summary = os.path.join(out_dir, "summary.md")
    write_text(summary, render_markdown(blocks))
    write_text(index, render_html(blocks))
    return {"index_html": index, "summary_md": summary, "rows": len(info["rows"]), "missing": info["missing"],
            "figures": info["figures"], "warnings": info["warnings"]}


# =============================================================================
# Command line
# =============================================================================
def _add_arguments(parser):
    parser.add_argument("--results", default="results", help="results tree (default: results)")
    parser.add_argument("--out", default="report", help="output folder for index.html and summary.md (default: report)")
    parser.add_argument("--json", action="store_true", help="print the outcome as JSON")


def _cli(args):
    from analysis.cli import print_result

    result = build_report(args.results, args.out)
    print_result(result, args.json)
    return 0


def register_cli(subparsers):
    """Add the ``report`` subcommand (same code as ``python3 -m analysis.report``)."""
    cmd = subparsers.add_parser("report", help="report/index.html and report/summary.md: the paper's numbers vs ours")
    _add_arguments(cmd)
    cmd.set_defaults(func=_cli)
    return cmd


def main(argv=None):
    """``python3 -m analysis.report [--results results] [--out report] [--json]``; returns the exit status."""
    parser = argparse.ArgumentParser(prog="python3 -m analysis.report",
                                     description="The study report: the paper's numbers beside ours, figures, "
                                                 "closed loop and doubtful figures.")
    _add_arguments(parser)
    args = parser.parse_args(argv)
    try:
        return _cli(args)
    except (AnalysisInputError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
