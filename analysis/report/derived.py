"""Pure numbers for the report: missing-value markers, number formatting, differences and trends, and
values derived from the paper's published fits (Eq. 1 maxima, the Table 1 curve, Table 4) that the paper
does not print (:func:`derived_values`). Reads no file."""
import math

import numpy as np

from analysis.paper import FLAT_TOLERANCE, LAYERS
from analysis.paper import eq1_fit as paper_resistance_fit
from analysis.paper import row as _p
from analysis.paper import value as paper_value
from analysis.resistance import resistance_model
from analysis.stress_strain import post_peak_model, pre_peak_model, r_squared
from analysis.track import sinusoid_model


MISSING = "missing"
NOT_RECORDED = "not recorded"
NOT_APPLICABLE = "n/a"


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
