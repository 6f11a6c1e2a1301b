"""Longitudinal ballast-bed resistance, the paper's Eq. 1 (Section 2.2).

    Q = Q0 - B * y**Z + C * y**(1/N)

Q is the longitudinal resistance of one sleeper (kN), y the sleeper's
longitudinal displacement (mm), Q0 the "initial" resistance at y = 0 (kN),
B (kN/mm**Z) and C (kN/mm**(1/N)) resistance coefficients. The paper takes
N = 4/3 from its reference [16], so the last term is y**0.75, and its two fits
both have Z = 1 (a linear softening term):

    measured (in situ)   Q = 8.59 - 17.55 y + 30.01 y**(3/4)
    simulated (PFC2D)    Q = 2.63 - 13.01 y + 27.26 y**(3/4)

Defaults therefore fix Z = 1 and N = 4/3; the model is then linear in
(Q0, B, C) and fitted by linear least squares (:func:`scipy.linalg.lstsq`).
Either exponent may be freed (``free_z``, ``free_n``); the exponents are then
found by bounded nonlinear least squares (:func:`scipy.optimize.least_squares`)
on the variable-projection residual (for each trial Z, N the coefficients are
the linear least-squares solution), from several starting points.

Conditioning (checked on the paper's measured curve, 0-6 mm every 0.1 mm,
61 points, with 0.1 kN Gaussian noise, repeated over seeds). The functions
1, y**Z and y**(1/N) are nearly collinear on 0-6 mm, so each freed exponent
costs accuracy in B and C, and freeing both makes the fit ill-conditioned: a
change of Z is compensated by changes of N, B and C that leave the curve
almost unchanged.

===============  =====================  ===========================================
fitted           condition number (*)   spread over 40 noisy repeats (std)
===============  =====================  ===========================================
Q0, B, C         53                     Q0 0.05 kN, B 0.07, C 0.11
+ N              4.2e2                  N 0.015 (1.1 %), B 0.7, C 0.6
+ Z              7.0e2                  Z 0.011, B 1.1, C 1.2
+ Z and N        1.0e4 at the truth,    Z 0.08, N 0.11 with corr(Z, N) = 0.99;
                 ~5e6 at noisy fits     B and C 115 (true 17.55 and 30.01)
===============  =====================  ===========================================

(*) of the column-normalised Jacobian of the fitted parameters. With both
exponents free, 18 of 100 noisy fits ran into the collinear limit Z -> 1/N
(where B and C grow large with opposite signs; we stop them at
Z - 1/N = ``MIN_EXPONENT_GAP``, reported in ``at_bound``) and the 5-95 % range
of B was 8-283 kN/mm. Free at most one exponent; the result's ``stderr`` (from
the Jacobian at the solution) and ``jacobian_condition`` say how well each
parameter is determined. When an exponent is fitted the softening term is kept
the higher power, Z > 1/N.
"""
import os

import numpy as np
from scipy import linalg, optimize, stats

from analysis.io import AnalysisInputError, checked_pair, read_columns
from analysis.stress_strain import r_squared

N_PAPER = 4.0 / 3.0   # the paper's (and its reference [16]'s) N: last term y**0.75
Z_PAPER = 1.0         # both of the paper's fits have a linear second term
MIN_POINTS = 5
# Bounds on the exponents when they are fitted (kept away from 0, where y**p -> const).
Z_BOUNDS = (0.2, 5.0)
N_BOUNDS = (0.2, 20.0)
# Exponent pairs closer than this are collinear (y**Z ~ y**(1/N)): the fit is then singular.
MIN_EXPONENT_GAP = 0.02


def resistance_model(y, q0, b, z, c, n):
    """Eq. 1: Q = Q0 - B*y**Z + C*y**(1/N).

    Parameters
    ----------
    y : array_like
        Longitudinal sleeper displacement, mm (>= 0).
    q0 : float
        Initial resistance Q0, kN.
    b, c : float
        Resistance coefficients, kN/mm**Z and kN/mm**(1/N).
    z, n : float
        Exponents (-).

    Returns
    -------
    numpy.ndarray
        Resistance Q, kN.
    """
    y = np.asarray(y, float)
    return q0 - b * y ** z + c * y ** (1.0 / n)


def _checked(y, q, what="curve"):
    y, q = checked_pair(y, q, "displacement", "resistance", MIN_POINTS, what=what)
    if np.any(y < 0):
        raise AnalysisInputError(f"{what}: negative displacements (min {y.min():.4g} mm); "
                                 "Eq. 1 needs y >= 0 mm, measured from the start of the push")
    if np.any(np.diff(y) <= 0):
        i = int(np.argmax(np.diff(y) <= 0))
        raise AnalysisInputError(f"{what}: displacement is not strictly increasing "
                                 f"(point {i + 1}: {y[i + 1]:.6g} mm after {y[i]:.6g} mm)")
    return y, q


def _linear_fit(y, q, z, n):
    """Least-squares (Q0, B, C) for fixed exponents; returns coefficients and residual."""
    design = np.column_stack([np.ones_like(y), -(y ** z), y ** (1.0 / n)])
    coef, *_ = linalg.lstsq(design, q)
    return coef, q - design @ coef


def _jacobian(y, q0, b, z, c, n):
    """d model / d (Q0, B, Z, C, N) at y (y = 0 handled: y**p * ln y -> 0)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        logy = np.where(y > 0, np.log(np.where(y > 0, y, 1.0)), 0.0)
    yz, yn = y ** z, y ** (1.0 / n)
    return np.column_stack([np.ones_like(y), -yz, -b * yz * logy, yn, -c * yn * logy / n ** 2])


def fit_resistance(y_mm, q_kN, n=N_PAPER, free_n=False, free_z=False, z=Z_PAPER):
    """Fit Eq. 1 to a resistance-displacement curve.

    Parameters
    ----------
    y_mm : array_like
        Longitudinal sleeper displacement, mm; >= 0 and strictly increasing.
    q_kN : array_like
        Longitudinal resistance, kN.
    n : float
        N when fixed, or the starting value when ``free_n`` (default 4/3, the paper's).
    free_n : bool
        Fit N too (within ``N_BOUNDS`` and with 1/N < Z).
    free_z : bool
        Fit Z too (within ``Z_BOUNDS`` and with Z > 1/N); default Z fixed at 1
        as in both of the paper's fits. Freeing both exponents is
        ill-conditioned (module docstring).
    z : float
        Z when fixed, or the starting value when ``free_z`` (default 1).

    Returns
    -------
    dict
        Q0_kN, B, Z, C, N, r2 (of the fit against the curve), rmse_kN,
        n_points, free (list of the fitted exponents), stderr (standard error of
        each fitted parameter, from the Jacobian and the residual variance;
        NaN when undetermined) and jacobian_condition (condition number of the
        column-normalised Jacobian of the fitted parameters) and at_bound
        (fitted exponents that ended on a bound: "Z", "N", or "Z-1/N" for
        the collinear limit; such a fit is not a free optimum).
    """
    y, q = _checked(y_mm, q_kN)
    if not (np.isfinite(n) and n > 0 and np.isfinite(z) and z > 0):
        raise AnalysisInputError(f"exponents must be positive numbers (got N={n!r}, Z={z!r})")
    free = [name for name, flag in (("Z", free_z), ("N", free_n)) if flag]
    if len(q) < 3 + len(free):
        raise AnalysisInputError(f"too few points ({len(q)}) for {3 + len(free)} parameters")
    if abs(z - 1.0 / n) < MIN_EXPONENT_GAP and not free:
        raise AnalysisInputError(f"Z = {z:.4g} and 1/N = {1 / n:.4g} coincide: the B and C terms are collinear")
    at_bound = []
    if free:
        z, n, at_bound = _fit_exponents(y, q, z, n, free_z, free_n)
    (q0, b, c), resid = _linear_fit(y, q, z, n)
    predicted = q - resid
    names = ["Q0_kN", "B", "C"] + free
    jac = _jacobian(y, q0, b, z, c, n)[:, [0, 1, 3] + [2 if f == "Z" else 4 for f in free]]
    dof = len(q) - jac.shape[1]
    stderr, cond = _parameter_stderr(jac, resid, dof)
    return {
        "Q0_kN": float(q0), "B": float(b), "Z": float(z), "C": float(c), "N": float(n),
        "r2": r_squared(q, predicted),
        "rmse_kN": float(np.sqrt(np.mean(resid ** 2))),
        "n_points": int(len(q)),
        "free": free,
        "stderr": dict(zip(names, stderr)),
        "jacobian_condition": cond,
        "at_bound": at_bound,
    }


def _parameter_stderr(jac, resid, dof):
    scale = np.linalg.norm(jac, axis=0)
    scale[scale == 0] = 1.0
    jn = jac / scale
    sv = np.linalg.svd(jn, compute_uv=False)
    cond = float(sv[0] / sv[-1]) if sv[-1] > 0 else float("inf")
    if dof <= 0 or not np.isfinite(cond):
        return [float("nan")] * jac.shape[1], cond
    sigma2 = float(np.sum(resid ** 2) / dof)
    cov = np.linalg.pinv(jn.T @ jn) * sigma2 / np.outer(scale, scale)
    return [float(np.sqrt(max(v, 0.0))) for v in np.diag(cov)], cond


def _fit_exponents(y, q, z0, n0, free_z, free_n):
    """Bounded variable-projection search for the free exponents.

    The exponents are searched as p = 1/N and, when both are free, d = Z - p,
    so that the softening term stays the higher power (Z >= 1/N + MIN_EXPONENT_GAP).
    """
    p0 = 1.0 / n0
    p_lo, p_hi = 1.0 / N_BOUNDS[1], 1.0 / N_BOUNDS[0]
    gap = MIN_EXPONENT_GAP
    if free_z and free_n:
        lo, hi = [p_lo, gap], [p_hi, Z_BOUNDS[1]]
        unpack = lambda th: (th[0] + th[1], th[0])  # noqa: E731
        starts = [(gp, gz - gp) for gp in (p0, 0.3, 0.5, 0.75) for gz in (z0, 1.0, 1.5, 2.5) if gz - gp > gap]
    elif free_z:
        lo, hi = [max(Z_BOUNDS[0], p0 + gap)], [Z_BOUNDS[1]]
        unpack = lambda th: (th[0], p0)  # noqa: E731
        starts = [(gz,) for gz in (z0, 1.0, 1.5, 2.5)]
    else:
        lo, hi = [p_lo], [min(p_hi, z0 - gap)]
        unpack = lambda th: (z0, th[0])  # noqa: E731
        starts = [(gp,) for gp in (p0, 0.3, 0.5, 0.75)]
    if not lo[-1] < hi[-1] or not lo[0] < hi[0]:
        raise AnalysisInputError(f"no room to fit the exponent: need Z > 1/N (Z = {z0:.4g}, N = {n0:.4g})")
    lo, hi = np.array(lo, float), np.array(hi, float)

    def residual(theta):
        z, p = unpack(theta)
        return _linear_fit(y, q, z, 1.0 / p)[1]

    best = None
    for start in starts:
        start = np.clip(np.array(start, float), lo + 1e-9 * (hi - lo), hi - 1e-9 * (hi - lo))
        sol = optimize.least_squares(residual, start, bounds=(lo, hi), method="trf")
        if best is None or sol.cost < best.cost:
            best = sol
    z, p = unpack(best.x)
    hit = np.isclose(best.x, lo, rtol=0, atol=1e-6 * (hi - lo)) | np.isclose(best.x, hi, rtol=0, atol=1e-6 * (hi - lo))
    names = ["N", "Z-1/N"] if (free_z and free_n) else (["Z"] if free_z else ["N"])
    return float(z), float(1.0 / p), [name for name, h in zip(names, hit) if h]


def compare_with_reference(ref_y, ref_q, y, q):
    """How well a curve (e.g. a DEM run) matches a reference (e.g. the in-situ curve).

    The curve is linearly interpolated onto the reference displacements that lie
    within the curve's own displacement range (the overlap).

    Parameters
    ----------
    ref_y, ref_q : array_like
        Reference displacement (mm) and resistance (kN).
    y, q : array_like
        Compared curve, same units.

    Returns
    -------
    dict
        r2_vs_measured (1 - SS_res/SS_tot about the reference's mean over the
        overlap), rmse_vs_measured_kN, correlation_vs_measured (Pearson's r
        over the overlap: the shape agreement, blind to level and scale, which
        is what the paper's "correlation 0.925" can be compared with),
        n (reference points in the overlap); NaN scores when fewer than
        ``MIN_POINTS`` points overlap.
    """
    ref_y, ref_q = _checked(ref_y, ref_q, "reference")
    y, q = _checked(y, q)
    sel = (ref_y >= y[0]) & (ref_y <= y[-1])
    if sel.sum() < MIN_POINTS:
        return {"r2_vs_measured": float("nan"), "rmse_vs_measured_kN": float("nan"),
                "correlation_vs_measured": float("nan"), "n": int(sel.sum())}
    predicted = np.interp(ref_y[sel], y, q)
    flat = np.ptp(predicted) == 0 or np.ptp(ref_q[sel]) == 0
    return {
        "r2_vs_measured": r_squared(ref_q[sel], predicted),
        "rmse_vs_measured_kN": float(np.sqrt(np.mean((ref_q[sel] - predicted) ** 2))),
        "correlation_vs_measured": float("nan") if flat else float(stats.pearsonr(ref_q[sel], predicted)[0]),
        "n": int(sel.sum()),
    }


def running_mean(y, q, window_mm, at):
    """Mean of q over the window [y - w/2, y + w/2] (mm) around each displacement ``at`` (mm)."""
    y, q = _checked(y, q)
    at = np.asarray(at, float)
    csum = np.concatenate([[0.0], np.cumsum(q)])
    lo = np.searchsorted(y, at - window_mm / 2, side="left")
    hi = np.searchsorted(y, at + window_mm / 2, side="right")
    count = hi - lo
    out = np.full(at.shape, np.nan)
    ok = count > 0
    out[ok] = (csum[hi[ok]] - csum[lo[ok]]) / count[ok]
    return out


def rate_equivalence(y_fast, q_fast, y_slow, q_slow, window_mm=0.5, y_range=(0.5, 6.0), points=56):
    """How far a faster push's resistance curve is from a slower push's (the issue's 2 % test).

    Stick-slip makes a single curve noisy at the scale of single contacts, so both
    curves are first averaged over a ``window_mm`` running window, then compared on
    ``points`` displacements over ``y_range`` (mm).

    Returns
    -------
    dict
        mean_abs_difference_kN, mean_slow_kN, mean_fast_kN, relative_difference
        (mean |fast - slow| over mean slow: point by point, so stick-slip events
        that fall at different displacements count), level_difference ((mean fast
        - mean slow) / mean slow: the curves' levels, blind to where the events
        fall), max_relative_difference (largest |fast - slow| over the mean slow),
        y_range_mm (asked), compared_range_mm (where both curves have values: a
        shorter push ends it earlier), window_mm, n_points.
    """
    if window_mm <= 0 or y_range[1] <= y_range[0]:
        raise AnalysisInputError("window_mm must be > 0 and y_range increasing")
    at = np.linspace(y_range[0], y_range[1], points)
    fast = running_mean(y_fast, q_fast, window_mm, at)
    slow = running_mean(y_slow, q_slow, window_mm, at)
    # the windows at the ends reach past the shorter curve: the data compared end with it
    data_range = (max(np.min(y_fast), np.min(y_slow)), min(np.max(y_fast), np.max(y_slow)))
    return _compare_smoothed(at, fast, slow, data_range, window_mm, y_range)


def _compare_smoothed(at, fast, slow, data_range, window_mm, y_range):
    """rate_equivalence's figures of two curves already smoothed over ``window_mm`` onto the grid ``at`` (mm)."""
    ok = np.isfinite(fast) & np.isfinite(slow)
    if ok.sum() < MIN_POINTS:
        raise AnalysisInputError(f"the two curves overlap on {ok.sum()} of {len(at)} points of {y_range} mm")
    diff = np.abs(fast[ok] - slow[ok])
    mean_slow, mean_fast = float(np.mean(slow[ok])), float(np.mean(fast[ok]))
    return {"mean_abs_difference_kN": float(diff.mean()), "mean_slow_kN": mean_slow, "mean_fast_kN": mean_fast,
            "relative_difference": float(diff.mean() / abs(mean_slow)),
            "level_difference": (mean_fast - mean_slow) / abs(mean_slow),
            "max_relative_difference": float(diff.max() / abs(mean_slow)),
            "y_range_mm": list(y_range),
            "compared_range_mm": [float(max(at[ok].min(), data_range[0])), float(min(at[ok].max(), data_range[1]))],
            "window_mm": window_mm, "n_points": int(ok.sum())}


def push_inertial_number(speed_m_s, grain_density_kg_m3, base_pressure_Pa, band_grains=1.0):
    """Inertial number of a sleeper push, I = gamma_dot * d * sqrt(rho / p) (GDR MiDi 2004).

    The shear is taken across a band ``band_grains`` grains thick under the sleeper's base, so
    gamma_dot = v / (band_grains * d) and the grain size cancels: I = v / band_grains * sqrt(rho / p).
    A one-grain band gives the highest (most cautious) estimate. I < 1e-3 is the usual bound of a
    quasi-static granular flow; between 1e-3 and 1e-1 the flow is dense but inertia counts.

    Parameters
    ----------
    speed_m_s : float
        Push speed (m/s).
    grain_density_kg_m3 : float
        Density of the grains as the model's inertia sees them (kg/m^3).
    base_pressure_Pa : float
        Normal pressure on the sheared band, e.g. the sleeper's weight over its base (Pa).
    band_grains : float
        Thickness of the shear band in grains (-).

    Returns
    -------
    float
        The inertial number (-).
    """
    if not (speed_m_s > 0 and grain_density_kg_m3 > 0 and base_pressure_Pa > 0 and band_grains > 0):
        raise AnalysisInputError(
            f"inertial number: speed, density, pressure and band must be > 0, got {speed_m_s}, "
            f"{grain_density_kg_m3}, {base_pressure_Pa}, {band_grains}")
    return float(speed_m_s / band_grains * np.sqrt(grain_density_kg_m3 / base_pressure_Pa))


def rate_equivalence_seeds(fast_curves, slow_curves, window_mm=0.5, y_range=(0.5, 6.0), points=56,
                           tolerance=0.02, confidence=0.95):
    """The 2 % rate test over packings: is the faster push's level within ``tolerance`` of the slower one's?

    One pair of pushes on one packing cannot tell a rate effect from another path of the same chaotic
    push. Here pair ``i`` (``fast_curves[i]``, ``slow_curves[i]``) is one packing pushed at both rates;
    each pair is compared as in :func:`rate_equivalence`, and the pairs' level differences
    ``d_i = (mean fast - mean slow) / mean slow`` over ``y_range`` give the rate effect as their mean
    with a Student-t confidence interval (``confidence``) and the p-value of "no effect"
    (:func:`scipy.stats.ttest_1samp`). The rates are shown equivalent within ``tolerance`` only if that
    interval lies inside +-``tolerance`` (two one-sided tests at ``(1 - confidence) / 2`` each). The
    packings' mean curves are compared too.

    Parameters
    ----------
    fast_curves, slow_curves : sequence of (y_mm, q_kN) pairs
        The pushes at the faster and at the slower rate, paired by packing; at least two pairs.
    window_mm, y_range, points
        As in :func:`rate_equivalence` (mm, mm, -).
    tolerance : float
        Relative level difference the rates may have (0.02: the issue's 2 %).
    confidence : float
        Of the interval on the mean level difference.

    Returns
    -------
    dict
        ``pairs`` (each pair's :func:`rate_equivalence`), ``level_difference_mean``,
        ``level_difference_sd`` (sample SD over the pairs), ``level_difference_ci`` ([low, high]),
        ``p_no_rate_effect``, ``equivalent_within_tolerance`` (bool), ``tolerance``, ``confidence``,
        ``mean_curves`` (the packings' mean curves compared as one pair), ``level_seed_sd_fast`` and
        ``level_seed_sd_slow`` (SD over the packings of each rate's level, over its mean: the scatter a
        rate effect is read against), ``n_pairs``.
    """
    if len(fast_curves) != len(slow_curves):
        raise AnalysisInputError(f"{len(fast_curves)} fast and {len(slow_curves)} slow pushes: they pair by packing")
    if len(fast_curves) < 2:
        raise AnalysisInputError(f"the rate test over packings needs at least 2 pairs, got {len(fast_curves)}")
    if not (0 < tolerance < 1 and 0 < confidence < 1):
        raise AnalysisInputError(f"tolerance and confidence must lie in (0, 1), got {tolerance}, {confidence}")
    pairs = [rate_equivalence(*f, *s, window_mm=window_mm, y_range=y_range, points=points)
             for f, s in zip(fast_curves, slow_curves)]
    d = np.array([pair["level_difference"] for pair in pairs])
    n = len(d)
    mean, sd = float(d.mean()), float(d.std(ddof=1))
    if sd > 0:
        low, high = stats.t.interval(confidence, n - 1, loc=mean, scale=sd / np.sqrt(n))
        p_value = float(stats.ttest_1samp(d, 0.0).pvalue)
    else:
        low = high = mean
        p_value = float("nan")
    at = np.linspace(y_range[0], y_range[1], points)
    # each curve smoothed onto the grid, then the packings' mean at each rate, compared as one pair
    means = [np.mean([running_mean(y, q, window_mm, at) for y, q in curves], axis=0)
             for curves in (fast_curves, slow_curves)]
    ok = np.isfinite(means[0]) & np.isfinite(means[1])
    if not ok.any():  # each pair overlaps, but no displacement is reached by every push
        raise AnalysisInputError(f"the packings' mean curves share no point of {y_range} mm: the pushes cover "
                                 "different displacements")
    mean_curves = _compare_smoothed(at, means[0], means[1], (at[ok].min(), at[ok].max()), window_mm, y_range)
    levels_fast = np.array([pair["mean_fast_kN"] for pair in pairs])
    levels_slow = np.array([pair["mean_slow_kN"] for pair in pairs])
    return {
        "pairs": pairs, "n_pairs": n,
        "level_difference_mean": mean, "level_difference_sd": sd,
        "level_difference_ci": [float(low), float(high)], "p_no_rate_effect": p_value,
        "equivalent_within_tolerance": bool(-tolerance <= low and high <= tolerance),
        "tolerance": tolerance, "confidence": confidence,
        "mean_curves": mean_curves,
        "level_seed_sd_fast": float(levels_fast.std(ddof=1) / abs(levels_fast.mean())),
        "level_seed_sd_slow": float(levels_slow.std(ddof=1) / abs(levels_slow.mean())),
    }


def register_cli(subparsers):
    rate = subparsers.add_parser("resistance-rate",
                                 help="compare resistance curves pushed at two rates (the 2 %% equivalence test)")
    rate.add_argument("fast", help="series.csv of the faster push")
    rate.add_argument("slow", help="series.csv of the slower push")
    rate.add_argument("--window-mm", type=float, default=0.5)
    rate.add_argument("--json", action="store_true", help="print JSON")
    rate.set_defaults(func=_rate_cli)
    seeds = subparsers.add_parser(
        "resistance-rate-seeds",
        help="the 2 %% rate test over packings: mean level difference, its confidence interval, equivalence")
    seeds.add_argument("--fast", nargs="+", required=True, help="series.csv of the faster pushes, one per packing")
    seeds.add_argument("--slow", nargs="+", required=True, help="series.csv of the slower pushes, same packings "
                                                                "in the same order")
    seeds.add_argument("--window-mm", type=float, default=0.5)
    seeds.add_argument("--tolerance", type=float, default=0.02, help="relative level difference allowed (0.02)")
    seeds.add_argument("--out", help="also write the result to this JSON file (whole or not at all)")
    seeds.add_argument("--figure", help="also draw the curves and the level differences to this PNG")
    seeds.add_argument("--json", action="store_true", help="print JSON")
    seeds.set_defaults(func=_rate_seeds_cli)
    cmd = subparsers.add_parser("fit-resistance",
                                help="Eq. 1 fit of a longitudinal resistance-displacement curve (Sec. 2.2)")
    cmd.add_argument("file", help="CSV with a header row")
    cmd.add_argument("--y-column", default="displacement_mm")
    cmd.add_argument("--q-column", default="resistance_kN")
    cmd.add_argument("--n", type=float, default=N_PAPER, help="N (fixed), or its start value with --free-n "
                                                              "(default 4/3)")
    cmd.add_argument("--free-n", action="store_true", help="fit N too")
    cmd.add_argument("--free-z", action="store_true", help="fit Z too (default Z = 1, as in the paper's fits)")
    cmd.add_argument("--reference", help="reference CSV (e.g. calibration/resistance/insitu_curve.csv), "
                                         "same column names")
    cmd.add_argument("--json", action="store_true", help="print JSON")
    cmd.set_defaults(func=_cli)


def _rate_cli(args):
    from analysis.cli import print_result

    curves = _read_pushes((args.fast, args.slow))
    print_result(rate_equivalence(*curves[0], *curves[1], window_mm=args.window_mm), args.json)
    return 0


def _read_pushes(paths):
    curves = [read_columns(path, ["displacement_mm", "resistance_kN"], min_rows=2) for path in paths]
    for path, (y, q) in zip(paths, curves):
        try:
            _checked(y, q)
        except AnalysisInputError as exc:  # name the file: every curve is checked alike
            raise AnalysisInputError(f"{path}: {exc}") from None
    return curves


def _rate_seeds_cli(args):
    from analysis.cli import print_result
    from analysis.io import write_json

    fast, slow = _read_pushes(args.fast), _read_pushes(args.slow)
    result = rate_equivalence_seeds(fast, slow, window_mm=args.window_mm, tolerance=args.tolerance)
    result = {"fast": list(args.fast), "slow": list(args.slow), **result}
    if args.out:
        write_json(args.out, result)
    if args.figure:
        from analysis.figures import rate_seeds_figure

        at = np.linspace(0.0, 6.0, 121)
        smoothed = [(at, running_mean(*f, args.window_mm, at), running_mean(*s, args.window_mm, at))
                    for f, s in zip(fast, slow)]
        # a run folder's name without its rate ("seed2-push0.02" -> "seed2"): the packing
        labels = [os.path.basename(os.path.dirname(os.path.abspath(path))).split("-push")[0] or path
                  for path in args.fast]
        rate_seeds_figure(smoothed, result, args.figure, labels=labels)
    print_result(result, args.json)
    return 0


def _cli(args):
    from analysis.cli import fit_file, print_result

    result = fit_file(args.file, [args.y_column, args.q_column],
                      lambda y, q: fit_resistance(y, q, n=args.n, free_n=args.free_n, free_z=args.free_z),
                      compare_with_reference, args.reference, min_rows=1)
    print_result(result, args.json)
    return 0
