"""The whole diagnosis (:func:`diagnose`): records cleaned, outliers and the noise profile found, effects
chosen in stages, the verdict, and the JSON-safe result every caller reads (the CLI, calibration/loop.py,
the survey).

The one place that runs the parts in order and says what the result holds.
"""
import numpy as np

from analysis.io import AnalysisInputError
from analysis.residual.diagnostics import residual_diagnostics, serial_correlation
from analysis.residual.effects import compose
from analysis.residual.mechanisms import MECHANISMS, mechanism
from analysis.residual.noise import OUTLIER_WINDOW, OUTLIER_Z, PHI_MAX, find_outliers, noise_profile, whiten
from analysis.residual.records import (MIN_OVERLAP_FRACTION, MIN_OVERLAP_POINTS, PRECISION_FLOOR, SimulatedCurve,
                                       clean_record, overlap)
from analysis.residual.selection import BIC_MARGIN, MAX_STAGES, _n_parameters, _Points, _select_stages
from analysis.residual.structure import change_point, verdict
from analysis.stress_strain import r_squared


def _clean(value):
    """JSON-safe copy: numpy scalars to float, non-finite floats to None."""
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [_clean(v) for v in value]
    if isinstance(value, (float, np.floating)):
        return float(value) if np.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    return value


def _effect_entries(x, m, curve, stack, x0, experiment):
    """The chosen effects in order, each with its (joint) parameters and the RMSE after it."""
    out = []
    for i, (effect, theta) in enumerate(stack):
        e = m - compose(curve, stack[:i + 1], x0)(x)
        entry = {"effect": effect.name, "parameters": dict(zip(effect.parameters, map(float, theta))),
                 "parameter_units": dict(zip(effect.parameters, effect.units)),
                 "rmse_after": float(np.sqrt(np.mean(e * e)))}
        if experiment is not None:
            entry["mechanism"] = mechanism(experiment, effect.name)
        out.append(entry)
    return out


def diagnose(x_measured, y_measured, x_simulated, y_simulated, experiment=None, max_stages=None):
    """Diagnose the residual of a measured curve against a simulated one, in stages.

    Parameters
    ----------
    x_measured, y_measured : array_like
        Measured curve (x units, y units): any order; rows with NaN/inf are dropped and
        counted, repeated x averaged.
    x_simulated, y_simulated : array_like
        Simulated curve on its own grid (same units; the same cleaning).
    experiment : {"specimen", "resistance", "track"}, optional
        Adds ``mechanism`` (the physical reading of the first effect) and a mechanism per
        effect in ``effects``.
    max_stages : int, optional
        Most effects chained (default ``MAX_STAGES``).

    Returns
    -------
    dict
        ``effects`` (the chosen effects in order, ``[]`` for none: effect, parameters, RMSE
        after it, with ``experiment`` its mechanism), ``explained`` and ``verdict`` (the tests
        of what is left), ``noise_sigma`` / ``noise_lag1_autocorrelation`` (the AR(1) noise
        model of what is left; sigma is the noise's own standard deviation, y units),
        ``effect`` / ``parameters`` (the first effect, or ``none``), ``rmse_before/after``
        (y units), ``r2_before/after``, ``stages`` (per stage: the pick and every candidate's
        BIC gain over the stage's base), ``removed`` (effects a later one made redundant),
        ``candidates`` (stage 1, per effect: parameters, k, rss, bic, delta_bic_vs_none, rmse,
        noise_lag1_autocorrelation), ``diagnostics`` (of r = m - s) and ``diagnostics_after``,
        ``records`` (rows dropped, merged, set aside as outliers, the overlap), ``n_points``,
        ``n_measured``, ``n_simulated``, ``x_range`` (overlap, x units) and ``selection``.
    """
    if experiment is not None and experiment not in MECHANISMS:
        raise AnalysisInputError(f"unknown experiment {experiment!r}; known: {', '.join(MECHANISMS)}")
    max_stages = MAX_STAGES if max_stages is None else int(max_stages)
    xm_all, ym_all, dropped_m, merged_m = clean_record(x_measured, y_measured, "measured")
    xs_all, ys_all, dropped_s, merged_s = clean_record(x_simulated, y_simulated, "simulated")
    curve = SimulatedCurve(xs_all, ys_all)
    x, m = overlap(xm_all, ym_all, curve)
    n_overlap = len(x)
    measured_span = float(np.ptp(xm_all)) if len(xm_all) else 0.0
    fraction = float(np.ptp(x)) / measured_span if n_overlap and measured_span > 0 else 0.0
    if n_overlap < MIN_OVERLAP_POINTS or np.ptp(x) == 0 or fraction < MIN_OVERLAP_FRACTION:
        raise AnalysisInputError(
            f"only {n_overlap} measured points ({100 * fraction:.3g} % of the measured x range) lie in the overlap "
            f"with the simulated x range [{curve.x_min:.6g}, {curve.x_max:.6g}]; need {MIN_OVERLAP_POINTS} points "
            f"and {100 * MIN_OVERLAP_FRACTION:g} %")
    # Outliers and the noise profile: found on the residual against the simulated curve, then again on what
    # the chosen effects leave (a sharp effect, e.g. a delay of a pulse, is neither once it is fitted)
    x_all, m_all, x0 = x, m, float(x[0])
    scale = float(np.max(np.abs(m_all))) or 1.0
    level = curve(x_all)
    outliers = find_outliers(m_all - level)
    weight = 1.0 / noise_profile(m_all - level, level)
    for attempt in range(2):
        keep = ~outliers
        x, m = x_all[keep], m_all[keep]
        p = _Points(x=x, m=m, curve=curve, x0=x0, scale=scale, weight=weight[keep])
        base, chosen, stages, candidates, ambiguous, removed, swapped, rounding = _select_stages(p, max_stages)
        level = compose(curve, chosen["stack"], x0)(x_all)
        again = find_outliers(m_all - level)
        weight_again = 1.0 / noise_profile(m_all - level, level)
        if attempt or (np.array_equal(again, outliers) and np.allclose(weight_again, weight, rtol=0.1)):
            break
        outliers, weight = again, weight_again
    outliers_x = x_all[outliers]
    n = len(x)
    s = curve(x)
    r = m - s
    for c in candidates.values():
        c["delta_bic_vs_none"] = candidates["none"]["bic"] - c["bic"]
    stack = chosen["stack"]
    e = chosen["e"]
    check = verdict(x, e, chosen["prediction"], chosen["phi"], _n_parameters(stack), scale, p.weight,
                    change=change_point(p, chosen))
    if rounding:  # a residual at the data's precision: its last digits' "structure" means nothing
        check["explained"] = True
    phi = chosen["phi"]
    innovation = float(np.sqrt(np.mean(whiten(e * p.weight, phi) ** 2)))
    noise_sigma = innovation / np.sqrt(1.0 - phi * phi)
    first = stack[0] if stack else None
    lag1, dw = serial_correlation(e)
    warnings = []
    if not check["explained"]:
        best = " + ".join(effect.name for effect, _ in stack) or "none"
        warnings.append(f"outside the catalogue: the residual left after the best catalogue fit ({best}) is still "
                        f"structured beyond its noise model (Ljung-Box p {check['ljung_box']['p_value']:.2g}, "
                        f"lack-of-fit BIC gain {check['lack_of_fit']['delta_bic']:.1f}, change point "
                        f"{check['change_point']['kind']} at {check['change_point']['x']}, phi at bound "
                        f"{check['phi_at_bound']}); no mechanism is named")
    result = {
        "effect": first[0].name if first else "none",
        "parameters": dict(zip(first[0].parameters, map(float, first[1]))) if first else {},
        "effects": _effect_entries(x, m, curve, stack, x0, experiment),
        "explained": bool(check["explained"]),
        "verdict": check,
        "noise_sigma": float(noise_sigma),
        "noise_lag1_autocorrelation": float(phi),
        "noise": {"model": "AR(1) on the point index", "sigma": float(noise_sigma),
                  "innovation_sigma": innovation, "lag1_autocorrelation": float(phi), "phi_max": PHI_MAX,
                  "phi_at_bound": bool(abs(phi) >= PHI_MAX - 1e-3)},
        "rmse_before": base["rmse"],
        "rmse_after": chosen["rmse"],
        "r2_before": r_squared(m, s),
        "r2_after": r_squared(m, chosen["prediction"]),
        "n_points": n,
        "n_measured": int(np.asarray(x_measured).size),
        "n_simulated": int(np.asarray(x_simulated).size),
        "x_range": [float(x[0]), float(x[-1])],
        "records": {
            "n_dropped_measured": dropped_m, "n_dropped_simulated": dropped_s,
            "n_merged_measured": merged_m, "n_merged_simulated": merged_s,
            "n_outliers": int(outliers.sum()), "outliers_x": [float(v) for v in outliers_x],
            "outlier_rule": f"|r - running median of {OUTLIER_WINDOW}| > {OUTLIER_Z:g} local robust SD",
            "overlap": {"x_range": [float(x[0]), float(x[-1])], "n_points": n_overlap,
                        "fraction_of_measured_range": fraction},
        },
        "stages": stages,
        "removed": removed,
        "swapped": swapped,
        "selection": {
            "criterion": "BIC = n ln(|u|^2/n) - ln(1 - phi^2) + k ln(n), u the AR(1)-whitened residual",
            "rule": "stage by stage, by increasing k, a group's best effect (fitted on top of the effects chosen, "
                    "then jointly with them) replaces the current choice (start: none) only if it lowers BIC by "
                    "more than bic_margin; then every chosen effect must beat its absence by bic_margin",
            "bic_margin": BIC_MARGIN,
            "max_stages": max_stages,
            "ambiguous_with": [] if rounding else ambiguous,
            "at_precision": rounding,
            "precision_floor": PRECISION_FLOOR,
            "warnings": warnings,
        },
        "candidates": candidates,
        "diagnostics": residual_diagnostics(x, r, s, curve.derivative(x)),
        "diagnostics_after": {"bias": float(e.mean()), "lag1_autocorrelation": lag1, "durbin_watson": dw},
    }
    if experiment is not None:
        result["experiment"] = experiment
        if check["explained"]:
            result["mechanism"] = mechanism(experiment, result["effect"])
        else:
            result["mechanism"] = {"name": "unexplained", "switch": None,
                                   "description": "the residual is outside the catalogue: no catalogue effect, nor "
                                                  "a chain of them, leaves noise; no mechanism is named"}
            for entry in result["effects"]:
                entry["mechanism"] = dict(result["mechanism"])
    return _clean(result)
