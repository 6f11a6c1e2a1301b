"""The noise model every fit is scored under, and the tests of a residual against it.

Noise model
-----------
Measured records rarely carry white noise: instrument filtering, a slowly
drifting zero and the DEM curve's own path noise correlate neighbouring points.
Every fit is scored under an AR(1) error on the point index, its coefficient
phi fitted by maximum likelihood with each candidate (|phi| <= ``PHI_MAX``), and
weighted by a noise profile that grows with the signal when the data make sure
of it (:func:`noise_profile`). The criterion is

    BIC = n ln(|u|^2 / n) - ln(1 - phi^2) + k ln(n)

with ``u`` the whitened residual (Prais-Winsten), ``k`` the effects' parameters
and ``n`` the points; at phi = 0 it is the white-noise BIC n ln(RSS/n) + k ln(n).
The fits are generalised least squares (the same whitening).

Here also the white-noise BIC the loop scores its runs with, the Ljung-Box test, gross outliers
(:func:`find_outliers`) and the noise profile (:func:`noise_profile`).
"""
import numpy as np
from scipy import ndimage, optimize, stats

# The AR(1) noise model's coefficient is bounded to |phi| <= PHI_MAX: a stationary noise whose
# correlation length is at most ~1/(1 - PHI_MAX) = 20 points. Structure smoother than that is
# not noise, it is an effect (or an effect outside the catalogue).
PHI_MAX = 0.95
# Gross outliers: deviation from the running median of OUTLIER_WINDOW points above OUTLIER_Z
# local robust standard deviations (over OUTLIER_SCALE_WINDOW points).
OUTLIER_WINDOW = 7
OUTLIER_SCALE_WINDOW = 61
OUTLIER_Z = 8.0
# A noise profile (heteroscedastic noise) varying less than this ratio over the record is taken as constant.
NOISE_PROFILE_MIN_RATIO = 1.5
# ... and used only when its slope is positive at this confidence (Theil-Sen interval).
NOISE_PROFILE_CONFIDENCE = 0.999


def _rss_floor(n, scale):
    """The smallest RSS a BIC takes: (1e-12 scale)^2 n, so that an exact fit stays finite, and never
    below the smallest positive double (a zero ``scale``, all-zero data, would floor it at 0)."""
    return max(n * (1e-12 * scale) ** 2, np.finfo(float).tiny)


def bic(rss, n, k, scale):
    """White-noise BIC = n ln(RSS/n) + k ln(n); the RSS is floored (:func:`_rss_floor`) so an
    exact fit stays finite. ``scale`` is a y magnitude (y units). (The loop scores its model
    runs with it; a diagnosis uses :func:`bic_ar1`, which is this at phi = 0.)"""
    return float(n * np.log(max(rss, _rss_floor(n, scale)) / n) + k * np.log(n))


def whiten(v, phi):
    """Prais-Winsten whitening of an AR(1) error: u_0 = sqrt(1 - phi^2) v_0, u_t = v_t - phi v_(t-1).

    Parameters
    ----------
    v : numpy.ndarray
        Values along x (first axis), any units.
    phi : float
        AR(1) coefficient, |phi| < 1.

    Returns
    -------
    numpy.ndarray
        The innovations, same shape and units; ``v`` itself for phi = 0.
    """
    if phi == 0:
        return v
    v = np.asarray(v, float)
    u = np.empty_like(v)
    u[0] = np.sqrt(1.0 - phi * phi) * v[0]
    u[1:] = v[1:] - phi * v[:-1]
    return u


def _ar1_objective(sums, n, phi):
    """-2 ln L (constants dropped, sigma profiled) of an AR(1) error with coefficient phi."""
    a, b, c = sums
    return n * np.log(max(a - 2.0 * phi * b + phi * phi * c, 1e-300) / n) - np.log(1.0 - phi * phi)


def ar1_fit(e):
    """Maximum-likelihood AR(1) coefficient of a residual, bounded to |phi| <= PHI_MAX.

    The exact Gaussian likelihood (Prais-Winsten: the first point at the stationary
    variance) with the innovation variance profiled out; the sums of squares make it a
    cheap 1-D bounded search.

    Parameters
    ----------
    e : numpy.ndarray
        Residual ordered by x (y units), at least 3 points.

    Returns
    -------
    phi : float
        The coefficient (lag-1 autocorrelation of the noise model).
    objective : float
        -2 ln L up to a constant, ``n ln(|u|^2 / n) - ln(1 - phi^2)``.
    innovation_rss : float
        |u|^2 of the whitened residual (y units squared).
    """
    e = np.asarray(e, float)
    n = len(e)
    sums = (float(np.dot(e, e)), float(np.dot(e[1:], e[:-1])), float(np.dot(e[1:-1], e[1:-1])))
    res = optimize.minimize_scalar(lambda p: _ar1_objective(sums, n, p), bounds=(-PHI_MAX, PHI_MAX),
                                   method="bounded", options={"xatol": 1e-5})
    phi = float(res.x)
    if _ar1_objective(sums, n, 0.0) <= res.fun:  # white is as likely: keep it exactly
        phi = 0.0
    u = whiten(e, phi)
    return phi, float(_ar1_objective(sums, n, phi)), float(np.dot(u, u))


def bic_ar1(e, k, scale, phi=None):
    """BIC of a fit whose residual is ``e`` under the AR(1) noise model.

    ``BIC = n ln(|u|^2 / n) - ln(1 - phi^2) + k ln(n)`` with ``u`` the whitened residual
    and phi fitted (:func:`ar1_fit`) unless given; phi and the innovation variance are
    counted in no candidate's k since every candidate has them. The |u|^2 is floored as in
    :func:`bic`. Returns ``(bic, phi, innovation_rss)``.
    """
    e = np.asarray(e, float)
    n = len(e)
    if phi is None:
        phi, _, urss = ar1_fit(e)
    else:
        u = whiten(e, phi)
        urss = float(np.dot(u, u))
    value = n * np.log(max(urss, _rss_floor(n, scale)) / n) - np.log(1.0 - phi * phi) + k * np.log(n)
    return float(value), float(phi), float(urss)


def ljung_box(u, lags):
    """Ljung-Box portmanteau test of a whitened residual for any serial correlation left.

    Q = n (n + 2) sum_{k=1..h} rho_k^2 / (n - k), compared with chi-square(h - 1)
    (one degree of freedom spent on the fitted AR(1) coefficient).

    Returns
    -------
    dict
        ``lags`` (h), ``q`` and ``p_value``.
    """
    u = np.asarray(u, float) - np.mean(u)
    n = len(u)
    h = int(min(lags, n - 2))
    denom = float(np.dot(u, u))
    if denom == 0 or h < 2:
        return {"lags": h, "q": 0.0, "p_value": 1.0}
    rho = np.array([np.dot(u[k:], u[:-k]) / denom for k in range(1, h + 1)])
    q = float(n * (n + 2) * np.sum(rho ** 2 / (n - np.arange(1, h + 1))))
    return {"lags": h, "q": q, "p_value": float(stats.chi2.sf(q, h - 1))}


def find_outliers(r):
    """Gross outliers of a residual: points far from their neighbours' running median.

    A point is set aside when its deviation from the running median of
    ``OUTLIER_WINDOW`` points exceeds ``OUTLIER_Z`` times the local robust scale
    (1.4826 x the running median of the absolute deviations over ``OUTLIER_SCALE_WINDOW``
    points, so heteroscedastic noise does not flag its loud stretch). A smooth effect,
    a kink or correlated noise moves the running median with it and flags nothing.

    Parameters
    ----------
    r : numpy.ndarray
        Residual ordered by x (y units).

    Returns
    -------
    numpy.ndarray of bool
        True at the outliers.
    """
    r = np.asarray(r, float)
    if len(r) < 2 * OUTLIER_WINDOW:
        return np.zeros(len(r), bool)
    dev = r - ndimage.median_filter(r, size=OUTLIER_WINDOW, mode="reflect")
    absdev = np.abs(dev)
    global_scale = 1.4826 * float(np.median(absdev))
    if global_scale == 0:
        return np.zeros(len(r), bool)
    local = 1.4826 * ndimage.median_filter(absdev, size=OUTLIER_SCALE_WINDOW, mode="reflect")
    scale = np.maximum(local, 0.5 * global_scale)
    return absdev > OUTLIER_Z * scale


def noise_profile(r, level):
    """Relative standard deviation of the noise along a record: ``g = a + b |level|``, RMS 1.

    Measuring noise often grows with the signal (a gain error per reading). The line is
    fitted (Theil-Sen, robust) to the residual's point-to-point differences ``|r_t - r_(t-1)|``
    against the mean ``|level|`` of the two points: differencing cancels smooth effects, so
    what is fitted is the noise. The profile is used only where the slope is positive at
    ``NOISE_PROFILE_CONFIDENCE`` (noise growing with the signal, as a gain's does); a
    chance slope of a homoscedastic record would otherwise weight it at random. ``g`` is floored at ``0.2 max g``; a profile varying less
    than ``NOISE_PROFILE_MIN_RATIO`` over the record is taken as constant (ones), so that a
    homoscedastic record is not weighted by its own noise.

    Parameters
    ----------
    r : numpy.ndarray
        Residual ordered by x (y units).
    level : numpy.ndarray
        The curve the noise may scale with (the simulated or corrected curve at x, y units).

    Returns
    -------
    numpy.ndarray
        g at each point (dimensionless, root mean square 1).
    """
    r, level = np.asarray(r, float), np.abs(np.asarray(level, float))
    ones = np.ones(len(r))
    if len(r) < 2 * OUTLIER_WINDOW or np.ptp(level) == 0:
        return ones
    d = np.abs(np.diff(r))
    mid = 0.5 * (level[1:] + level[:-1])
    slope, intercept, low, _ = stats.theilslopes(d, mid, alpha=NOISE_PROFILE_CONFIDENCE)
    if low <= 0:  # no noise growing with the signal that the data make sure of
        return ones
    g = intercept + slope * level
    g = np.maximum(g, 0.2 * np.max(g)) if np.max(g) > 0 else ones
    if np.max(g) < NOISE_PROFILE_MIN_RATIO * np.min(g):
        return ones
    return g / np.sqrt(np.mean(g * g))
