"""Summary numbers of a residual: bias, trend, correlations, serial correlation and its periodogram.

Descriptive only (they choose nothing): reported with a diagnosis, and the periodogram is where the
harmonic effect's frequency search starts.
"""
import numpy as np
from scipy import signal, stats

# Lomb-Scargle frequency-grid oversampling.
SPECTRUM_OVERSAMPLING = 5


def _pearson(a, b):
    """Pearson correlation and two-sided p-value; (nan, nan) for a constant input."""
    if np.ptp(a) == 0 or np.ptp(b) == 0:
        return float("nan"), float("nan")
    rho, p = stats.pearsonr(a, b)
    return float(rho), float(p)


def serial_correlation(r):
    """Lag-1 autocorrelation and Durbin-Watson statistic of a residual.

    Both use the residual minus its mean, so a bias alone does not count as
    serial correlation. DW ~ 2 for independent noise, -> 0 for a smooth residual.

    Parameters
    ----------
    r : numpy.ndarray
        Residual ordered by x (y units).

    Returns
    -------
    lag1, durbin_watson : float
    """
    e = r - r.mean()
    denom = float(np.sum(e * e))
    if denom == 0:
        return float("nan"), float("nan")
    return float(np.sum(e[1:] * e[:-1]) / denom), float(np.sum(np.diff(e) ** 2) / denom)


def frequency_grid(x):
    """Frequencies (cycles per x unit) for the residual periodogram of an uneven grid.

    From one cycle over the range (a slower "harmonic" would be a smooth trend,
    not an oscillation) up to the pseudo-Nyquist frequency ``0.5 / median(dx)``,
    spaced ``1 / (SPECTRUM_OVERSAMPLING * range)``.
    """
    span = float(x[-1] - x[0])
    dx = np.diff(x)
    dx = dx[dx > 0]
    f_max = 0.5 / float(np.median(dx))
    f_min = 1.0 / span
    step = 1.0 / (SPECTRUM_OVERSAMPLING * span)
    return np.arange(f_min, f_max + step / 2, step)


def periodogram(x, r):
    """Normalised Lomb-Scargle periodogram of the mean-removed residual.

    Parameters
    ----------
    x : numpy.ndarray
        Sorted abscissae (x units), possibly uneven.
    r : numpy.ndarray
        Residual (y units).

    Returns
    -------
    freq : numpy.ndarray
        Frequencies, cycles per x unit.
    power : numpy.ndarray
        Normalised power (about the fraction of residual variance a sinusoid
        of that frequency explains), 0..1.
    """
    freq = frequency_grid(x)
    e = r - r.mean()
    if not np.any(e):
        return freq, np.zeros_like(freq)
    return freq, signal.lombscargle(x, e, 2 * np.pi * freq, normalize=True)


def spectral_peak(x, r):
    """Dominant periodogram peak of the residual.

    Returns
    -------
    dict
        ``frequency`` (cycles per x unit), ``period`` (x units), ``power``
        (normalised, 0..1) and ``false_alarm_probability`` (approximate: single
        frequency ``(1 - p)^((n - 3) / 2)`` times about ``range * bandwidth``
        independent frequencies).
    """
    freq, power = periodogram(x, r)
    i = int(np.argmax(power))
    n = len(x)
    p = float(min(power[i], 1.0))
    single = (1.0 - p) ** ((n - 3) / 2.0)
    n_independent = max(1.0, (x[-1] - x[0]) * (freq[-1] - freq[0]))
    fap = float(-np.expm1(n_independent * np.log1p(-single))) if single < 1 else 1.0
    return {"frequency": float(freq[i]), "period": float(1 / freq[i]), "power": p,
            "false_alarm_probability": fap}


def residual_diagnostics(x, r, s, dsdx):
    """Summary numbers of a residual ``r = m - s``.

    Parameters
    ----------
    x : numpy.ndarray
        Sorted abscissae (x units).
    r : numpy.ndarray
        Residual (y units).
    s, dsdx : numpy.ndarray
        Simulated curve (y units) and its slope (y per x unit) at ``x``.

    Returns
    -------
    dict
        ``bias`` (mean r, y units) and its naive standard error, ``trend``
        (least-squares line of r on x: slope in y per x unit, intercept, p-value),
        correlations of r with x, s and ds/dx (with p-values), ``lag1_autocorrelation``,
        ``durbin_watson`` and ``spectral_peak``.
    """
    n = len(r)
    fit = stats.linregress(x, r)
    lag1, dw = serial_correlation(r)
    out = {
        "bias": float(r.mean()),
        "bias_stderr": float(r.std(ddof=1) / np.sqrt(n)),
        "residual_std": float(r.std(ddof=1)),
        "trend": {"slope": float(fit.slope), "intercept": float(fit.intercept),
                  "p_value": float(fit.pvalue)},
    }
    for key, other in (("x", x), ("s", s), ("dsdx", dsdx)):
        rho, p = _pearson(r, other)
        out[f"corr_r_{key}"] = rho
        out[f"corr_r_{key}_p_value"] = p
    out["lag1_autocorrelation"] = lag1
    out["durbin_watson"] = dw
    out["spectral_peak"] = spectral_peak(x, r)
    return out
