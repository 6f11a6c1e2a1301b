"""Residual diagnosis: what does the measured curve say the simulation lacks?

``analysis residual`` closes the loop between a DEM run and a measurement. Both
records are cleaned (rows with NaN/inf dropped and counted, sorted, repeated x
averaged), the simulated curve ``s`` is interpolated onto the measured abscissae
``x`` over the overlap of the two grids (monotone PCHIP,
:class:`scipy.interpolate.PchipInterpolator`; the overlap must hold
``MIN_OVERLAP_POINTS`` points and ``MIN_OVERLAP_FRACTION`` of the measured range),
gross outliers are set aside (:func:`find_outliers`), and the residual
``r = m - s`` is explained by effects of a catalogue, chosen in stages.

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

Selection rule (guard against over-selection)
---------------------------------------------
Stage by stage, each remaining effect is fitted on top of the effects already
chosen and then jointly with them; within a stage the candidates are taken in
order of increasing ``k`` and the best of each group replaces the current choice
(start: nothing more) only if its BIC is lower by more than ``BIC_MARGIN`` = 10.
Ten is the "very strong evidence" grade of Kass & Raftery (1995), a Bayes factor
of about 150; for a one-parameter effect on pure noise it needs a chi-square(1)
gain above 10 + ln(n) (about 15 at n = 150, p ~ 1e-4). After at most
``MAX_STAGES`` stages, every chosen effect must still beat its absence by the
margin (the others refitted), and an effect is swapped for another where that
lowers the BIC (more parameters must pay the margin): the first stage's pick is
the effect that best mimics the whole residual, which need not be one of its
parts. When the stages end with fewer than two effects, every pair is fitted
jointly and replaces them if it beats them by the margin (two effects that cancel
in part, an offset and a drift of opposite signs, are each too weak alone). Of
two effects the order that fits better is kept (they do not commute). Effects
fitting about as well as stage 1's choice are listed in ``selection.ambiguous_with``.

Verdict
-------
What the chosen effects leave is tested against its noise model
(:func:`verdict`): Ljung-Box on the whitened residual, a generic smooth
alternative (:func:`lack_of_fit_basis`) and a change point (:func:`change_point`)
that must not beat the chosen effects by the margin, and phi not at its bound.
If any finds structure, ``explained`` is false: the best catalogue fit is
reported, the text says "outside the catalogue", and no mechanism is named.

Catalogue design (how to add an effect)
---------------------------------------
Every effect is one :class:`Effect` entry in ``EFFECTS`` (a dict keyed by name,
in the order the candidates are reported). An entry holds

``name``
    catalogue name, used in the JSON and in the mechanism table;
``parameters``
    names of the fitted parameters, in the order of the parameter vector
    (``units``: their units in terms of the x and y units);
``model(x, s_fn, theta, x0)``
    the predicted measured curve at ``x`` (numpy array, x units) given the
    simulated-curve callable ``s_fn``, the parameter vector ``theta`` and the
    reference abscissa ``x0`` (first measured x of the overlap);
``initial_guess(data)``
    a list of starting vectors for the generic fit (``data`` is a :class:`FitData`);
``bounds(data)``
    optional ``(lower, upper)`` for the generic fit and the joint refinement of stages;
``solver(data)``
    optional dedicated solver returning ``theta``: a closed form for the linear
    effects, a grid + bounded 1-D search for ``delay``, variable projection
    for ``harmonic``. Without it the effect is fitted by
    :func:`scipy.optimize.least_squares` from each initial guess.

Adding an effect is therefore one model function, one initial-guess function
and one ``EFFECTS`` entry; selection, JSON, CLI and :func:`apply_effect` pick
it up unchanged. Its physical reading per experiment is a data entry in
``analysis/catalogue.py``, read here as ``MECHANISMS`` (an effect without an entry reads as
``unexplained``; ``none`` reads as ``none``: nothing is missing).

The simulated curve is continued as a constant beyond its own grid (the end
value is held). Only ``delay`` ever evaluates it there: at points where
``x - tau`` leaves the simulated grid the delayed model holds the end value
(for a specimen that is zero stress before seating, for a track record zero
velocity before the wave arrives); their number is reported as
``n_outside_simulated`` so that every candidate is scored on the same n points.

Library use::

    result = diagnose(x_m, y_m, x_s, y_s, experiment="track")
    s_fn = simulated_interpolant(x_s, y_s)
    corrected = apply_effects(result["effects"], x, s_fn, x0=result["x_range"][0])

How often it answers right on records of known content: ``python3 -m analysis
residual-survey`` (:mod:`analysis.residual_survey`).
"""
import functools
import itertools
import sys
from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np
from scipy import interpolate, ndimage, optimize, signal, stats

from analysis import catalogue
from analysis.io import AnalysisInputError, read_columns, write_json
from analysis.stress_strain import r_squared

# Required BIC improvement for a candidate with more parameters (see docstring).
BIC_MARGIN = 10.0
# Fewest measured points inside the simulated range.
MIN_OVERLAP_POINTS = 12
# The delay search is bounded to +/- this fraction of the overlap x range.
DELAY_BOUND_FRACTION = 0.2
# Coarse grid points of the delay search before the bounded 1-D refinement.
DELAY_GRID_POINTS = 81
# The AR(1) noise model's coefficient is bounded to |phi| <= PHI_MAX: a stationary noise whose
# correlation length is at most ~1/(1 - PHI_MAX) = 20 points. Structure smoother than that is
# not noise, it is an effect (or an effect outside the catalogue).
PHI_MAX = 0.95
# Noise-model / fit alternations per candidate (the fit is weighted by phi, phi is re-estimated), stopped
# once phi moves by less than PHI_TOLERANCE.
AR_ITERATIONS = 3
PHI_TOLERANCE = 5e-3
# Most effects a diagnosis chains (stages).
MAX_STAGES = 2
# The honest verdict: the residual left is tested by Ljung-Box at this size and lag count...
LJUNG_BOX_ALPHA = 0.001
LJUNG_BOX_LAGS = 20
# ... and against a generic smooth alternative (Legendre polynomials in x up to this degree and
# in the corrected curve up to LACK_OF_FIT_S_DEGREE), which must not beat the chosen effects by BIC_MARGIN.
LACK_OF_FIT_X_DEGREE = 4
LACK_OF_FIT_S_DEGREE = 3
# Positions per kind (step, hinge) that the change-point test refits jointly with the chosen effects.
CHANGE_POINT_STARTS = 2
# Gross outliers: deviation from the running median of OUTLIER_WINDOW points above OUTLIER_Z
# local robust standard deviations (over OUTLIER_SCALE_WINDOW points).
OUTLIER_WINDOW = 7
OUTLIER_SCALE_WINDOW = 61
OUTLIER_Z = 8.0
# A noise profile (heteroscedastic noise) varying less than this ratio over the record is taken as constant.
NOISE_PROFILE_MIN_RATIO = 1.5
# ... and used only when its slope is positive at this confidence (Theil-Sen interval).
NOISE_PROFILE_CONFIDENCE = 0.999
# The overlap of the measured and simulated x ranges must hold MIN_OVERLAP_POINTS measured points
# and cover at least this fraction of the measured x range.
MIN_OVERLAP_FRACTION = 0.1
# Lomb-Scargle frequency-grid oversampling and number of peaks tried as
# starting frequencies of the harmonic fit.
SPECTRUM_OVERSAMPLING = 5
HARMONIC_STARTS = 3
# A harmonic repeats at least this many times over the overlap (else it is a bump, not periodic).
HARMONIC_MIN_CYCLES = 2.0


# --------------------------------------------------------------------------
# Simulated curve
# --------------------------------------------------------------------------
def average_repeats(x, y):
    """Sorted unique ``x`` and the mean ``y`` of the rows at each (x, y in their own units)."""
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    ux, inverse = np.unique(x, return_inverse=True)
    counts = np.bincount(inverse, minlength=len(ux))
    return ux, np.bincount(inverse, weights=y, minlength=len(ux)) / counts


class SimulatedCurve:
    """Monotone cubic (PCHIP) interpolant of a simulated curve, held constant outside.

    Parameters
    ----------
    x, y : array_like
        Simulated abscissae (x units, any order; repeated x are averaged) and
        ordinates (y units).
    """

    def __init__(self, x, y):
        ux, uy = average_repeats(x, y)
        if len(ux) < 2:
            raise AnalysisInputError("simulated curve needs at least 2 distinct x values")
        self.x_min, self.x_max = float(ux[0]), float(ux[-1])
        self._pchip = interpolate.PchipInterpolator(ux, uy, extrapolate=False)
        self._slope = self._pchip.derivative()

    def __call__(self, x):
        """Simulated y at ``x`` (y units); the end value is held outside the grid."""
        return self._pchip(np.clip(np.asarray(x, float), self.x_min, self.x_max))

    def derivative(self, x):
        """ds/dx at ``x`` (y units per x unit); zero outside the grid."""
        x = np.asarray(x, float)
        inside = (x >= self.x_min) & (x <= self.x_max)
        return np.where(inside, self._slope(np.clip(x, self.x_min, self.x_max)), 0.0)

    def outside(self, x):
        """Boolean mask of ``x`` outside the simulated grid."""
        x = np.asarray(x, float)
        return (x < self.x_min) | (x > self.x_max)


def simulated_interpolant(x_simulated, y_simulated):
    """Callable s(x) for :func:`apply_effect`; see :class:`SimulatedCurve`."""
    return SimulatedCurve(x_simulated, y_simulated)


def overlap(x_measured, y_measured, curve):
    """Measured points inside the simulated x range, sorted by x.

    Parameters
    ----------
    x_measured, y_measured : array_like
        Measured curve (x units, y units).
    curve : SimulatedCurve
        The simulated curve.

    Returns
    -------
    x, m : numpy.ndarray
        Sorted measured abscissae and ordinates of the overlap.
    """
    x = np.asarray(x_measured, float)
    m = np.asarray(y_measured, float)
    order = np.argsort(x, kind="stable")
    x, m = x[order], m[order]
    keep = ~curve.outside(x)
    return x[keep], m[keep]


# --------------------------------------------------------------------------
# Diagnostics of the residual
# --------------------------------------------------------------------------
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


# --------------------------------------------------------------------------
# Effect catalogue
# --------------------------------------------------------------------------
@dataclass(frozen=True)
class FitData:
    """What a fit sees: overlap abscissae ``x``, measured ``m``, the curve the effect is
    applied to (``s`` at x and the callable ``s_fn``: the simulated curve, or the simulated
    curve with the effects of earlier stages), reference ``x0`` (first x), range ``span``
    (x units), residual ``r = m - s``, the AR(1) coefficient ``phi`` of the noise model the
    fit is weighted by (0: white), and the periodogram ``freq`` / ``power`` of the whitened
    residual (where a harmonic search starts)."""

    x: np.ndarray
    m: np.ndarray
    s: np.ndarray
    s_fn: Callable
    x0: float
    span: float
    r: np.ndarray
    freq: np.ndarray
    power: np.ndarray
    phi: float = 0.0
    weight: Optional[np.ndarray] = None

    def w(self, v):
        """``v`` (first axis along x) divided by the noise's relative standard deviation (``1 / weight``,
        :func:`noise_profile`) and whitened by this fit's AR(1) noise model (:func:`whiten`)."""
        return whiten(_weighted(v, self.weight), self.phi)


def _weighted(v, weight):
    if weight is None:
        return v
    v = np.asarray(v, float)
    return v * (weight if v.ndim == 1 else weight[:, None])


def fit_data(x, m, s_fn, phi=0.0, x0=None, weight=None):
    """:class:`FitData` of the measured ``m`` at ``x`` against the curve ``s_fn``, weighted by AR(1) ``phi``
    and the noise profile's ``weight``; ``x0`` the reference abscissa (default the first x)."""
    s = s_fn(x)
    r = m - s
    freq, power = periodogram(x, whiten(_weighted(r, weight), phi))
    return FitData(x=x, m=m, s=s, s_fn=s_fn, x0=float(x[0]) if x0 is None else float(x0),
                   span=float(x[-1] - x[0]), r=r,
                   freq=freq, power=power, phi=float(phi), weight=weight)


@dataclass(frozen=True)
class Effect:
    """One catalogue entry; see the module docstring."""

    name: str
    parameters: tuple
    model: Callable
    initial_guess: Callable
    description: str
    units: tuple = ()
    bounds: Optional[Callable] = None
    solver: Optional[Callable] = None


def _ratio(num, den):
    return float(num / den) if den != 0 else 0.0


# --- none ------------------------------------------------------------------
def _model_none(x, s_fn, theta, x0):
    return s_fn(x)


# --- offset: m = s + c -------------------------------------------------------
def _model_offset(x, s_fn, theta, x0):
    return s_fn(x) + theta[0]


def _wls(d, basis):
    """Generalised least squares of the residual on one basis vector (whitened by d's noise model)."""
    wb = d.w(np.asarray(basis, float))
    return np.array([_ratio(np.dot(d.w(d.r), wb), np.dot(wb, wb))])


def _solve_offset(d):
    return _wls(d, np.ones_like(d.x))


# --- scale: m = (1 + k) s ------------------------------------------------------
def _model_scale(x, s_fn, theta, x0):
    return (1.0 + theta[0]) * s_fn(x)


def _solve_scale(d):
    return _wls(d, d.s)


# --- drift: m = s + a x --------------------------------------------------------
def _model_drift(x, s_fn, theta, x0):
    return s_fn(x) + theta[0] * np.asarray(x, float)


def _solve_drift(d):
    return _wls(d, d.x)


# --- delay: m(x) = s(x - tau) ----------------------------------------------------
def _model_delay(x, s_fn, theta, x0):
    return s_fn(np.asarray(x, float) - theta[0])


def _delay_rss(d, tau):
    e = d.w(d.m - d.s_fn(d.x - tau))
    return float(np.dot(e, e))


def _solve_delay(d):
    """Coarse grid over +/- DELAY_BOUND_FRACTION of the range, then a bounded
    scalar minimisation in the grid cell around the best grid point."""
    bound = DELAY_BOUND_FRACTION * d.span
    grid = np.linspace(-bound, bound, DELAY_GRID_POINTS)
    rss = np.array([_delay_rss(d, t) for t in grid])
    i = int(np.argmin(rss))
    lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, len(grid) - 1)]
    res = optimize.minimize_scalar(lambda t: _delay_rss(d, t), bounds=(lo, hi),
                                   method="bounded", options={"xatol": 1e-6 * d.span})
    tau = float(res.x) if res.fun <= rss[i] else float(grid[i])
    return np.array([tau])


# --- damping: m = s exp(-zeta (x - x0)) --------------------------------------------
def _model_damping(x, s_fn, theta, x0):
    x = np.asarray(x, float)
    return s_fn(x) * np.exp(-theta[0] * (x - x0))


def _guess_damping(d):
    """Linearised start: r ~ -zeta (x - x0) s."""
    basis = -(d.x - d.x0) * d.s
    return [np.array([_ratio(np.dot(d.r, basis), np.dot(basis, basis))])]


def _bounds_delay(d):
    bound = DELAY_BOUND_FRACTION * d.span
    return np.array([-bound]), np.array([bound])


def _bounds_damping(d):
    limit = 20.0 / d.span  # exp(+-20) over the range: far beyond any plausible value
    return np.array([-limit]), np.array([limit])


# --- harmonic: m = s + amplitude sin(2 pi frequency x + phase) ----------------------
def _model_harmonic(x, s_fn, theta, x0):
    amplitude, frequency, phase = theta
    x = np.asarray(x, float)
    return s_fn(x) + amplitude * np.sin(2 * np.pi * frequency * x + phase)


def _harmonic_linear(d, frequency):
    """Best amplitude/phase at a fixed frequency (linear least squares in a
    sin/cos basis centred on the range). Returns (rss, amplitude, phase)."""
    xc = d.x0 + d.span / 2
    w = 2 * np.pi * frequency * (d.x - xc)
    basis = d.w(np.column_stack([np.sin(w), np.cos(w)]))
    wr = d.w(d.r)
    coef, *_ = np.linalg.lstsq(basis, wr, rcond=None)
    e = wr - basis @ coef
    amplitude = float(np.hypot(*coef))
    phase_c = float(np.arctan2(coef[1], coef[0]))  # a sin(w + phi) = a cos(phi) sin w + a sin(phi) cos w
    phase = phase_c - 2 * np.pi * frequency * xc
    return float(np.dot(e, e)), amplitude, phase


def _harmonic_band(d):
    """Frequencies a harmonic may have: at least HARMONIC_MIN_CYCLES over the range, at most the
    pseudo-Nyquist frequency. A "harmonic" of one cycle is a smooth bump, not an oscillation."""
    return max(d.freq[0], HARMONIC_MIN_CYCLES / d.span), d.freq[-1]


def _bounds_harmonic(d):
    lo, hi = _harmonic_band(d)
    return np.array([-np.inf, lo, -np.inf]), np.array([np.inf, hi, np.inf])


def _local_peaks(power, count):
    inner = np.flatnonzero((power[1:-1] >= power[:-2]) & (power[1:-1] >= power[2:])) + 1
    candidates = np.concatenate([[0, len(power) - 1], inner])
    return candidates[np.argsort(power[candidates])[::-1][:count]]


def _solve_harmonic(d):
    """Variable projection: amplitude and phase in closed form for each frequency,
    the frequency by a bounded scalar search around each of the strongest
    periodogram peaks of the residual."""
    f_lo, f_hi = _harmonic_band(d)
    step = d.freq[1] - d.freq[0] if len(d.freq) > 1 else f_lo
    band = np.flatnonzero(d.freq >= f_lo)
    best = None
    for i in band[_local_peaks(d.power[band], HARMONIC_STARTS)]:
        f0 = d.freq[i]
        lo, hi = max(f_lo, f0 - step), min(f_hi, f0 + step)
        res = optimize.minimize_scalar(lambda f: _harmonic_linear(d, f)[0], bounds=(lo, hi),
                                       method="bounded", options={"xatol": 1e-6 * step})
        rss, amplitude, phase = _harmonic_linear(d, float(res.x))
        if best is None or rss < best[0]:
            best = (rss, amplitude, float(res.x), phase)
    _, amplitude, frequency, phase = best
    phase = float(np.angle(np.exp(1j * phase)))  # wrap to (-pi, pi]
    return np.array([amplitude, frequency, phase])


EFFECTS = {e.name: e for e in (
    Effect("none", (), _model_none, lambda d: [np.zeros(0)], "m = s",
           solver=lambda d: np.zeros(0)),
    Effect("offset", ("c",), _model_offset, lambda d: [np.zeros(1)], "m = s + c",
           units=("y",), solver=_solve_offset),
    Effect("scale", ("k",), _model_scale, lambda d: [np.zeros(1)], "m = (1 + k) s",
           units=("1",), solver=_solve_scale),
    Effect("drift", ("a",), _model_drift, lambda d: [np.zeros(1)], "m = s + a x",
           units=("y/x",), solver=_solve_drift),
    Effect("delay", ("tau",), _model_delay, lambda d: [np.zeros(1)], "m(x) = s(x - tau)",
           units=("x",), bounds=_bounds_delay, solver=_solve_delay),
    Effect("damping", ("zeta",), _model_damping, _guess_damping,
           "m = s exp(-zeta (x - x0)), x0 the first measured x", units=("1/x",),
           bounds=_bounds_damping),
    Effect("harmonic", ("amplitude", "frequency", "phase"), _model_harmonic,
           lambda d: [], "m = s + amplitude sin(2 pi frequency x + phase)",
           units=("y", "cycles/x", "rad at x = 0"), bounds=_bounds_harmonic, solver=_solve_harmonic),
)}


def apply_effect(name, x, s_interp_function, parameters, x0=None):
    """Simulated curve corrected by a catalogue effect.

    Parameters
    ----------
    name : str
        Catalogue name (a key of ``EFFECTS``).
    x : array_like
        Abscissae to evaluate at (x units).
    s_interp_function : callable
        s(x) of the simulated curve, e.g. :func:`simulated_interpolant`.
    parameters : dict
        Parameter values by name, as in ``diagnose(...)["parameters"]``.
    x0 : float, optional
        Reference abscissa of ``damping`` (x units); default the smallest ``x``.
        Pass ``result["x_range"][0]`` to reproduce a diagnosis on another grid.

    Returns
    -------
    numpy.ndarray
        Corrected simulated curve at ``x`` (y units).
    """
    if name not in EFFECTS:
        raise AnalysisInputError(f"unknown effect {name!r}; catalogue: {', '.join(EFFECTS)}")
    effect = EFFECTS[name]
    missing = [p for p in effect.parameters if p not in parameters]
    if missing:
        raise AnalysisInputError(f"effect {name!r} needs parameters {missing}")
    x = np.asarray(x, float)
    theta = np.array([parameters[p] for p in effect.parameters], float)
    return effect.model(x, s_interp_function, theta, float(np.min(x)) if x0 is None else float(x0))


def fit_effect(effect, d):
    """Least-squares fit of one effect; returns the parameter vector."""
    if effect.solver is not None:
        return np.asarray(effect.solver(d), float)

    def residual(theta):
        return d.w(d.m - effect.model(d.x, d.s_fn, theta, d.x0))

    bounds = effect.bounds(d) if effect.bounds else (-np.inf, np.inf)
    best = None
    for start in effect.initial_guess(d):
        start = np.clip(start, bounds[0], bounds[1])
        res = optimize.least_squares(residual, start, bounds=bounds, x_scale="jac")
        if best is None or res.cost < best.cost:
            best = res
    return best.x


def bic(rss, n, k, scale):
    """White-noise BIC = n ln(RSS/n) + k ln(n); the RSS is floored at (1e-12 scale)^2 n so an
    exact fit stays finite. ``scale`` is a y magnitude (y units). (The loop scores its model
    runs with it; a diagnosis uses :func:`bic_ar1`, which is this at phi = 0.)"""
    floor = n * (1e-12 * max(scale, 1e-300)) ** 2
    return float(n * np.log(max(rss, floor) / n) + k * np.log(n))


# --------------------------------------------------------------------------
# Noise model: AR(1) on the point index
# --------------------------------------------------------------------------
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
    floor = n * (1e-12 * max(scale, 1e-300)) ** 2
    value = n * np.log(max(urss, floor) / n) - np.log(1.0 - phi * phi) + k * np.log(n)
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


def select(candidates, margin=None):
    """Choose an effect: by increasing k, the best of each group replaces the
    current choice only if it lowers the BIC by more than ``margin``
    (default ``BIC_MARGIN``)."""
    margin = BIC_MARGIN if margin is None else margin
    chosen = "none"
    for k in sorted({c["k"] for c in candidates.values()} - {0}):
        group = [name for name, c in candidates.items() if c["k"] == k]
        best = min(group, key=lambda name: candidates[name]["bic"])
        if candidates[best]["bic"] < candidates[chosen]["bic"] - margin:
            chosen = best
    return chosen


def rivals(candidates, chosen, margin=None):
    """Other effects that also beat ``none`` by ``margin`` and whose BIC is within
    ``margin`` (default ``BIC_MARGIN``) of the chosen one: the data do not
    clearly tell them apart."""
    margin = BIC_MARGIN if margin is None else margin
    if chosen == "none":
        return []
    none_bic, chosen_bic = candidates["none"]["bic"], candidates[chosen]["bic"]
    return [name for name, c in candidates.items()
            if name not in ("none", chosen)
            and c["bic"] < none_bic - margin and c["bic"] < chosen_bic + margin]


# --------------------------------------------------------------------------
# Physical reading per experiment (data only)
# --------------------------------------------------------------------------
# The catalogue (analysis/catalogue.py) declares every mechanism once; this is its residual reading:
# {experiment: {"x", "y", "effects": {effect: {name, description, switch}}}}.
MECHANISMS = catalogue.residual_view()
_NO_MECHANISM = {"name": "none", "description": "the residual is consistent with noise; "
                                                "no missing mechanism is indicated", "switch": None}


def mechanism(experiment, effect):
    """Mechanism {name, description, switch} that ``effect`` points to in ``experiment``."""
    if experiment not in MECHANISMS:
        raise AnalysisInputError(f"unknown experiment {experiment!r}; known: {', '.join(MECHANISMS)}")
    if effect == "none":
        return dict(_NO_MECHANISM)
    entry = MECHANISMS[experiment]["effects"].get(effect)
    if entry is None:
        return {"name": "unexplained",
                "description": f"effect '{effect}' has no mechanism listed for the "
                               f"{experiment} experiment",
                "switch": None}
    return dict(entry)


# --------------------------------------------------------------------------
# Diagnosis
# --------------------------------------------------------------------------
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


# A residual whose RMSE is below this fraction of the measured curve's size (the larger of its range and
# its largest magnitude, since the CSVs' 9 significant digits round in proportion to the values) is
# rounding, not an effect: it is diagnosed ``none``. Seen: 5.8e-9 kN left by an exact end-face fit was
# read as "drift", and the loop ran a stage for nothing.
PRECISION_FLOOR = 1e-6


def at_precision(rmse, y_measured):
    """Whether a residual of ``rmse`` (y units) is at the measured curve's precision (rounding).

    Parameters
    ----------
    rmse : float
        Root-mean-square residual, in the units of ``y_measured``.
    y_measured : array_like
        The measured values it is a residual of (finite).

    Returns
    -------
    bool
        ``rmse <= PRECISION_FLOOR * max(range, max |y|)``; for an all-zero curve, only a zero residual.
    """
    y = np.asarray(y_measured, float)
    size = max(float(np.ptp(y)), float(np.max(np.abs(y)))) if y.size else 0.0
    return bool(rmse <= PRECISION_FLOOR * size)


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


def clean_record(x, y, label):
    """A record as the diagnosis uses it: finite rows only, sorted by x, repeated x averaged.

    Parameters
    ----------
    x, y : array_like
        Abscissae (x units) and ordinates (y units), one row each, any order.
    label : str
        Name used in errors (``measured``, ``simulated``).

    Returns
    -------
    x, y : numpy.ndarray
        Sorted unique abscissae and their mean ordinates.
    n_dropped : int
        Rows with a NaN or infinite x or y, dropped.
    n_merged : int
        Rows folded into another of the same x (their y averaged).
    """
    x = np.asarray(x, float).ravel()
    y = np.asarray(y, float).ravel()
    if x.shape != y.shape:
        raise AnalysisInputError(f"{label}: {len(x)} x values but {len(y)} y values")
    keep = np.isfinite(x) & np.isfinite(y)
    x, y = x[keep], y[keep]
    ux, uy = average_repeats(x, y)
    return ux, uy, int(np.sum(~keep)), int(len(x) - len(ux))


def _apply_one(effect, theta, fn, x0, x):
    return effect.model(x, fn, theta, x0)


def compose(curve, stack, x0):
    """The curve with the effects of ``stack`` (a list of ``(Effect, theta)``) applied in order.

    Each effect acts on the curve the ones before it made, e.g. ``[scale, drift]`` is
    ``(1 + k) s(x) + a x`` and ``[delay, damping]`` is ``s(x - tau) exp(-zeta (x - x0))``.
    Returns a callable of x (x units -> y units).
    """
    fn = curve
    for effect, theta in stack:
        fn = functools.partial(_apply_one, effect, np.asarray(theta, float), fn, x0)
    return fn


def _n_parameters(stack):
    return int(sum(len(effect.parameters) for effect, _ in stack))


@dataclass(frozen=True)
class _Points:
    """The points a selection works on: sorted ``x``, measured ``m``, the simulated ``curve``, the
    reference ``x0``, the y magnitude ``scale`` and the noise profile's ``weight`` (1 / relative SD)."""

    x: np.ndarray
    m: np.ndarray
    curve: Callable
    x0: float
    scale: float
    weight: np.ndarray


def _refine(p, stack, phi):
    """Joint least squares of every parameter of ``stack``, weighted by the noise model (``phi``, weight).

    Effects fitted one after another are not each other's best fit (a gain fitted first takes
    part of a drift); the joint refinement from the stage-wise values removes that bias.
    """
    if _n_parameters(stack) == 0:
        return stack
    d = fit_data(p.x, p.m, p.curve, phi, p.x0, p.weight)
    sizes = [len(e.parameters) for e, _ in stack]
    lo, hi = [], []
    for effect, _ in stack:
        b = effect.bounds(d) if effect.bounds else (np.full(len(effect.parameters), -np.inf),
                                                   np.full(len(effect.parameters), np.inf))
        lo.append(np.asarray(b[0], float))
        hi.append(np.asarray(b[1], float))
    lo, hi = np.concatenate(lo), np.concatenate(hi)
    theta0 = np.concatenate([np.asarray(t, float) for _, t in stack])
    inner = np.where(np.isfinite(hi - lo), 1e-9 * (hi - lo), 0.0)
    theta0 = np.clip(theta0, lo + inner, hi - inner)
    cuts = np.cumsum(sizes)[:-1]

    def split(theta):
        return [(effect, part) for (effect, _), part in zip(stack, np.split(theta, cuts))]

    def resid(theta):
        return d.w(p.m - compose(p.curve, split(theta), p.x0)(p.x))

    cost0 = float(np.sum(resid(theta0) ** 2))
    res = optimize.least_squares(resid, theta0, bounds=(lo, hi), x_scale="jac")
    return split(res.x) if 2 * res.cost <= cost0 else split(theta0)


def _score(p, stack):
    """Prediction, residual, AR(1) BIC (of the weighted residual), phi and RSS of a fitted stack."""
    pred = compose(p.curve, stack, p.x0)(p.x)
    e = p.m - pred
    value, phi, _ = bic_ar1(e * p.weight, _n_parameters(stack), p.scale)
    return {"stack": stack, "prediction": pred, "e": e, "bic": value, "phi": phi,
            "rss": float(np.dot(e, e)), "rmse": float(np.sqrt(np.mean(e * e)))}


def _alternate(fit_at, phi):
    """Alternate a fit with its noise model: ``fit_at(phi)`` fits weighted by phi (GLS) and returns a dict
    whose ``phi`` is re-estimated from what is left; at most ``AR_ITERATIONS`` passes, until phi moves by
    less than ``PHI_TOLERANCE``. Returns the last fit."""
    fit = None
    for _ in range(AR_ITERATIONS):
        fit = fit_at(phi)
        converged = abs(fit["phi"] - phi) < PHI_TOLERANCE
        phi = fit["phi"]
        if converged:
            break
    return fit


def _fit_on_top(p, base_stack, effect, phi):
    """Fit ``effect`` on top of ``base_stack`` (then jointly with it), alternating with the noise model."""
    def fit_at(phi):
        d = fit_data(p.x, p.m, compose(p.curve, base_stack, p.x0), phi, p.x0, p.weight)
        stack = list(base_stack) + [(effect, fit_effect(effect, d))]
        return _score(p, _refine(p, stack, phi) if base_stack else stack)

    return _alternate(fit_at, phi)


def _refit(p, stack, phi):
    """A stack refitted jointly (e.g. with one effect taken out), alternating with the noise model; each
    pass starts from the last one's parameters."""
    def fit_at(phi):
        nonlocal stack
        fit = _score(p, _refine(p, stack, phi))
        stack = fit["stack"]
        return fit

    return _alternate(fit_at, phi)


def _candidate_record(effect, fit):
    theta = fit["stack"][-1][1]
    return {"parameters": dict(zip(effect.parameters, map(float, theta))), "model": effect.description,
            "parameter_units": dict(zip(effect.parameters, effect.units)), "k": len(effect.parameters),
            "rss": fit["rss"], "bic": fit["bic"], "rmse": fit["rmse"], "noise_lag1_autocorrelation": fit["phi"]}


def lack_of_fit_basis(x, prediction):
    """Generic smooth alternative to the chosen effects: Legendre polynomials of x (degree 0 to
    ``LACK_OF_FIT_X_DEGREE``) and of the corrected curve (degree 1 to ``LACK_OF_FIT_S_DEGREE``),
    each variable mapped onto [-1, 1]. Columns of a (n, p) array."""
    def unit(v):
        span = float(np.ptp(v))
        return 2.0 * (v - v.min()) / span - 1.0 if span > 0 else np.zeros_like(v)

    xu, su = unit(np.asarray(x, float)), unit(np.asarray(prediction, float))
    cols = [np.polynomial.legendre.legval(xu, np.eye(LACK_OF_FIT_X_DEGREE + 1)[j])
            for j in range(LACK_OF_FIT_X_DEGREE + 1)]
    if np.ptp(su) > 0:
        cols += [np.polynomial.legendre.legval(su, np.eye(LACK_OF_FIT_S_DEGREE + 1)[j])
                 for j in range(1, LACK_OF_FIT_S_DEGREE + 1)]
    return np.column_stack(cols)


def verdict(x, e, prediction, phi, k, scale, weight=None, change=None):
    """Whether the residual ``e`` left by the chosen effects is explained by its noise model.

    Two tests, either of which finds structure:

    - **Ljung-Box** on the whitened residual (``LJUNG_BOX_LAGS`` lags, chi-square with one
      degree of freedom less for phi): p below ``LJUNG_BOX_ALPHA`` means correlation the
      AR(1) noise model does not carry (e.g. an oscillation, a periodic error);
    - **lack of fit**: a generic smooth alternative (:func:`lack_of_fit_basis`, fitted by GLS
      on top of the chosen effects) beats them by more than ``BIC_MARGIN`` under the same
      selection rule: the residual has a smooth shape that no catalogue effect is (a
      saturation, a nonlinearity);
    - **a change point**: a step or a kink at the best place, refitted with them
      (:func:`change_point`), beats them by the margin (a slip, a re-zeroed or clipping sensor);
    - **the noise model at its bound**: phi at ``PHI_MAX`` means the residual is smoother than
      any noise the model admits (structure the AR(1) is stretched to absorb).

    Parameters
    ----------
    x : numpy.ndarray
        Sorted abscissae (x units).
    e : numpy.ndarray
        Residual after the chosen effects (y units).
    prediction : numpy.ndarray
        The corrected simulated curve at x (y units).
    phi : float
        AR(1) coefficient of ``e``.
    k : int
        Parameters of the chosen effects.
    scale : float
        y magnitude for the RSS floor (y units).
    weight : numpy.ndarray, optional
        1 / the noise's relative standard deviation (:func:`noise_profile`); default ones.
    change : dict, optional
        The change-point test (:func:`change_point`, which refits the chosen effects); without it, no
        change-point test is made (``structured`` false).

    Returns
    -------
    dict
        ``explained`` (bool), ``ljung_box`` (lags, q, p_value, alpha, structured),
        ``lack_of_fit`` (k, delta_bic, margin, structured) and ``phi_at_bound``.
    """
    weight = np.ones(len(e)) if weight is None else np.asarray(weight, float)
    e = e * weight
    lb = ljung_box(whiten(e, phi), LJUNG_BOX_LAGS)
    lb.update(alpha=LJUNG_BOX_ALPHA, structured=bool(lb["p_value"] < LJUNG_BOX_ALPHA))
    basis = lack_of_fit_basis(x, prediction) * weight[:, None]
    base_bic = bic_ar1(e, k, scale)[0]
    delta, p = _alternative_gain(e, basis, phi, k, scale, base_bic)
    lof = {"basis": f"Legendre P0-P{LACK_OF_FIT_X_DEGREE} of x, P1-P{LACK_OF_FIT_S_DEGREE} of the corrected curve",
           "k": int(p), "delta_bic": delta, "margin": BIC_MARGIN, "structured": bool(delta > BIC_MARGIN)}
    if change is None:
        change = {"kind": None, "x": None, "delta_bic": None, "margin": BIC_MARGIN, "structured": False}
    at_bound = bool(abs(phi) >= PHI_MAX - 1e-3)
    return {"explained": not (lb["structured"] or lof["structured"] or change["structured"] or at_bound),
            "ljung_box": lb, "lack_of_fit": lof, "change_point": change, "phi_at_bound": at_bound}


def _alternative_gain(e, basis, phi, k, scale, base_bic):
    """BIC gain of an alternative (the columns of ``basis``, weighted like ``e``) added to the chosen effects,
    fitted by GLS alternating with the AR(1) phi. Returns (gain, rank of the basis)."""
    def fit_at(phi):
        coef, _, rank, _ = np.linalg.lstsq(whiten(basis, phi), whiten(e, phi), rcond=None)
        value, new_phi, _ = bic_ar1(e - basis @ coef, k + int(rank), scale)
        return {"bic": value, "phi": new_phi, "rank": int(rank)}

    fit = _alternate(fit_at, phi)
    return float(base_bic - fit["bic"]), fit["rank"]


BREAKS_ON_LEVEL = ("above", "below")  # breaks in the simulated curve's level; step and hinge are in x


def _break(kind, threshold, v):
    """A break of ``v`` (x, or the level for ``BREAKS_ON_LEVEL``) at ``threshold``: a step H(v - t), a hinge
    or ``above`` (v - t)+, ``below`` (t - v)+. Broadcasts (the scan passes every threshold at once)."""
    v = np.asarray(v, float)
    if kind == "step":
        return (v >= threshold).astype(float)
    if kind in ("hinge", "above"):
        return np.maximum(v - threshold, 0.0)
    return np.maximum(threshold - v, 0.0)


def _break_column(kind, xc, x, level):
    """The break ``kind`` at ``xc`` as a function of x; ``level`` (a callable of x) is the simulated curve."""
    return _break(kind, xc, level(x) if kind in BREAKS_ON_LEVEL else x)


def change_point_scan(x, e_weighted, phi, weight, level=None, starts=CHANGE_POINT_STARTS):
    """Where a break would take most out of a weighted residual (GLS gain at fixed phi).

    Breaks: a step or a hinge at a position in x, and, with ``level`` (the simulated curve at x), a hinge
    in the level, above or below a threshold (a saturation: m = min(s, L) = s - (s - L)+). Positions
    and thresholds leave out the outer ``OUTLIER_WINDOW`` points (in x, in level). Returns a list of
    ``(kind, threshold, gain)``, the ``starts`` best per kind, best first.
    """
    n = len(x)
    positions = np.arange(OUTLIER_WINDOW, n - OUTLIER_WINDOW)
    if len(positions) == 0:
        return []
    target = whiten(e_weighted, phi)
    scans = [("step", x[positions], x), ("hinge", x[positions], x)]
    if level is not None and np.ptp(level) > 0:
        thresholds = np.sort(level)[positions]
        scans += [("above", thresholds, level), ("below", thresholds, level)]
    found = []
    for kind, where, v in scans:
        raw = _break(kind, where[None, :], v[:, None])
        cols = whiten(raw * weight[:, None], phi)
        norm = np.einsum("ij,ij->j", cols, cols)
        gain = np.where(norm > 0, (cols.T @ target) ** 2 / np.where(norm > 0, norm, 1.0), 0.0)
        for j in np.argsort(gain)[::-1][:starts]:
            found.append((kind, float(where[j]), float(gain[j])))
    return sorted(found, key=lambda t: -t[2])


def change_point(p, chosen):
    """A break added to the chosen effects and refitted jointly with them: a step H(x - x_c) or a hinge
    (x - x_c)+ (a slip, a re-zeroed sensor, a change of regime) or a hinge in the simulated curve's level
    above or below a threshold (a sensor or a material saturating: min(s, L) = s - (s - L)+); the best of
    the scan's places (:func:`change_point_scan`, under the fitted phi and under white noise), its place
    counted as a parameter.
    Structured when it beats the chosen effects by more than ``BIC_MARGIN``.

    Returns
    -------
    dict
        ``kind`` (step, hinge, above, below), ``x`` (the place: x units, or y units for a level),
        ``delta_bic``, ``margin``, ``structured``.
    """
    best = {"kind": None, "x": None, "delta_bic": -np.inf}
    n = len(p.x)
    # where to look: what the chosen effects leave, scanned under the fitted noise model and under white noise,
    # and the residual against the simulated curve itself (where the chosen effects have not yet bent to a break)
    level = p.curve(p.x)
    starts = {(kind, xc) for e, phi in ((chosen["e"], chosen["phi"]), (chosen["e"], 0.0), (p.m - level, 0.0))
              for kind, xc, _ in change_point_scan(p.x, e * p.weight, phi, p.weight, level=level)}
    for kind, xc in sorted(starts):
        column = functools.partial(_break_column, kind, xc, level=p.curve)
        effect = Effect(kind, ("h",), lambda x, s_fn, th, x0, column=column: s_fn(x) + th[0] * column(x),
                        lambda d: [np.zeros(1)], f"m = s + h {kind}(x - {xc:.6g})", units=("y",),
                        solver=lambda d, column=column: _wls(d, column(d.x)))
        fit = _fit_on_top(p, chosen["stack"], effect, chosen["phi"])
        delta = float(chosen["bic"] - fit["bic"] - np.log(n))  # the position is a parameter too
        if delta > best["delta_bic"]:
            best = {"kind": kind, "x": xc, "delta_bic": delta}
    if best["kind"] is None:  # a record too short to place a break
        return {**best, "delta_bic": None, "margin": BIC_MARGIN, "structured": False}
    return {**best, "margin": BIC_MARGIN, "structured": bool(best["delta_bic"] > BIC_MARGIN)}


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


def _select_stages(p, max_stages):
    """The staged selection on one set of points (see the module docstring): forward stages, the pairs
    when the stages end with fewer than two effects, then backward (every effect must beat its absence
    by the margin), swaps (an effect replaced by another where that lowers the BIC: the first stage's
    pick need not be the right one once a second effect is in) and the better order of two."""
    base = _score(p, [])
    none_record = {"parameters": {}, "model": EFFECTS["none"].description, "parameter_units": {}, "k": 0,
                   "rss": base["rss"], "bic": base["bic"], "rmse": base["rmse"],
                   "noise_lag1_autocorrelation": base["phi"]}
    rounding = at_precision(base["rmse"], p.m)
    stages, candidates, ambiguous = [], {"none": none_record}, []
    fits, first_fits = {}, {}
    chosen = base
    while not rounding and len(stages) < max_stages:
        taken = {effect.name for effect, _ in chosen["stack"]}
        stage_candidates = {"none": {"k": 0, "bic": chosen["bic"]}}
        fits = {}
        for name, effect in EFFECTS.items():
            if name == "none" or name in taken:
                continue
            fit = _fit_on_top(p, chosen["stack"], effect, chosen["phi"])
            fits[name] = fit
            stage_candidates[name] = {"k": len(effect.parameters), "bic": fit["bic"]}
            if not stages:
                record = _candidate_record(effect, fit)
                if name == "delay":
                    record["n_outside_simulated"] = int(np.sum(p.curve.outside(p.x - fit["stack"][-1][1][0])))
                candidates[name] = record
        pick = select(stage_candidates)
        stages.append({"stage": len(stages) + 1, "effect": pick,
                       "delta_bic": {name: float(chosen["bic"] - c["bic"]) for name, c in stage_candidates.items()
                                     if name != "none"}})
        if len(stages) == 1:
            ambiguous = rivals(candidates, pick)
        if not stages[1:]:
            first_fits = fits
        if pick == "none":
            break
        chosen = fits[pick]
    if not rounding and max_stages >= 2 and len(chosen["stack"]) < 2:
        # two effects that cancel in part (an offset and a drift of opposite signs) are each too weak alone, and
        # the effect that best mimics two may leave a second that no longer passes: the pairs, fitted jointly,
        # replace what the stages found if they beat it by the margin
        pairs = {}
        for first, second in itertools.combinations(first_fits, 2):
            pairs[f"{first}+{second}"] = _fit_on_top(p, first_fits[first]["stack"], EFFECTS[second],
                                                     first_fits[first]["phi"])
        best = min(pairs, key=lambda name: pairs[name]["bic"])
        gain = chosen["bic"] - pairs[best]["bic"]
        stages.append({"stage": "pairs", "effect": best if gain > BIC_MARGIN else "none",
                       "delta_bic": {name: float(chosen["bic"] - fit["bic"]) for name, fit in pairs.items()}})
        if gain > BIC_MARGIN:
            chosen = pairs[best]
    # Backward: every effect kept must still beat its absence by the margin, the others refitted jointly
    removed = []
    while len(chosen["stack"]) >= 2:
        trials = []
        for i in range(len(chosen["stack"])):
            reduced = _refit(p, chosen["stack"][:i] + chosen["stack"][i + 1:], chosen["phi"])
            trials.append((reduced["bic"], i, reduced))
        best_bic, i, reduced = min(trials, key=lambda t: t[0])
        if chosen["bic"] < best_bic - BIC_MARGIN:
            break
        removed.append(chosen["stack"][i][0].name)
        chosen = reduced
    swapped = []
    for _ in range(2 * MAX_STAGES):
        if not chosen["stack"]:
            break
        taken = {effect.name for effect, _ in chosen["stack"]}
        best = None
        for i in range(len(chosen["stack"])):
            others = chosen["stack"][:i] + chosen["stack"][i + 1:]
            for name, effect in EFFECTS.items():
                if name == "none" or name in taken:
                    continue
                trial = _fit_on_top(p, others, effect, chosen["phi"])
                # the selection rule: more parameters must pay the margin, fewer or as many only do better
                gain = chosen["bic"] - trial["bic"]
                need = BIC_MARGIN if len(effect.parameters) > len(chosen["stack"][i][0].parameters) else 0.0
                if gain > need and (best is None or trial["bic"] < best[0]["bic"]):
                    best = (trial, chosen["stack"][i][0].name, name)
        if best is None:
            break
        swapped.append({"out": best[1], "in": best[2], "delta_bic": float(chosen["bic"] - best[0]["bic"])})
        chosen = best[0]
    if len(chosen["stack"]) >= 2:  # effects do not commute ((s + c) e^(-zeta x) is not s e^(-zeta x) + c): the
        # order that fits better
        for order in itertools.permutations(chosen["stack"]):
            if list(order) == chosen["stack"]:
                continue
            trial = _refit(p, list(order), chosen["phi"])
            if trial["bic"] < chosen["bic"]:
                chosen = trial
    return base, chosen, stages, candidates, ambiguous, removed, swapped, rounding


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


def apply_effects(effects, x, s_interp_function, x0=None):
    """Simulated curve corrected by a staged answer's ``effects`` (in order).

    Parameters
    ----------
    effects : list of dict
        ``diagnose(...)["effects"]``: each with ``effect`` and ``parameters``.
    x : array_like
        Abscissae (x units).
    s_interp_function : callable
        s(x) of the simulated curve.
    x0 : float, optional
        Reference abscissa (``result["x_range"][0]``); default the smallest x.

    Returns
    -------
    numpy.ndarray
        The corrected curve at ``x`` (y units).
    """
    x = np.asarray(x, float)
    stack = []
    for entry in effects:
        name, params = entry["effect"], entry["parameters"]
        if name not in EFFECTS:
            raise AnalysisInputError(f"unknown effect {name!r}; catalogue: {', '.join(EFFECTS)}")
        effect = EFFECTS[name]
        missing = [p for p in effect.parameters if p not in params]
        if missing:
            raise AnalysisInputError(f"effect {name!r} needs parameters {missing}")
        stack.append((effect, np.array([params[p] for p in effect.parameters], float)))
    return compose(s_interp_function, stack, float(np.min(x)) if x0 is None else float(x0))(x)


# --------------------------------------------------------------------------
# Command line
# --------------------------------------------------------------------------
def summary(result):
    """Short readable view of a diagnosis (for stdout): the stages, the noise model and the verdict."""
    out = {}
    if result["effects"]:
        for i, entry in enumerate(result["effects"]):
            params = ", ".join(f"{p}={v:.4g}" for p, v in entry["parameters"].items())
            line = f"{entry['effect']} ({params}) -> rmse {entry['rmse_after']:.4g}"
            if "mechanism" in entry and result["explained"]:
                line += f"; mechanism: {entry['mechanism']['name']} (switch {entry['mechanism']['switch']})"
            out[f"effect {i + 1}"] = line
    else:
        out["effects"] = "none"
    out["n_points"] = result["n_points"]
    out["x_range"] = result["x_range"]
    out["rmse_before"] = result["rmse_before"]
    out["rmse_after"] = result["rmse_after"]
    out["r2_before"] = result["r2_before"]
    out["r2_after"] = result["r2_after"]
    out["noise"] = (f"AR(1): sigma {result['noise_sigma']:.4g}, lag-1 correlation "
                    f"{result['noise_lag1_autocorrelation']:.3f}")
    rec = result["records"]
    out["records"] = (f"{rec['n_dropped_measured']} + {rec['n_dropped_simulated']} rows with NaN dropped "
                      f"(measured + simulated), {rec['n_merged_measured']} repeated x averaged, "
                      f"{rec['n_outliers']} outliers set aside, overlap "
                      f"{100 * rec['overlap']['fraction_of_measured_range']:.3g} % of the measured range")
    v = result["verdict"]
    change = v["change_point"]["delta_bic"]
    tests = (f"Ljung-Box p {v['ljung_box']['p_value']:.3g}, lack-of-fit dBIC {v['lack_of_fit']['delta_bic']:.1f}, "
             f"change-point dBIC {'n/a' if change is None else format(change, '.1f')}, phi at bound {v['phi_at_bound']}")
    if result["selection"]["at_precision"]:
        out["verdict"] = (f"explained: the residual (RMSE {result['rmse_before']:.3g}) is below "
                          f"{result['selection']['precision_floor']:g} of the measured curve's size: rounding, no effect")
    elif result["explained"]:
        out["verdict"] = "explained: what is left is noise (" + tests + ")"
    else:
        best = " + ".join(e["effect"] for e in result["effects"]) or "none"
        out["verdict"] = f"outside the catalogue: best catalogue fit {best}, no mechanism named (" + tests + ")"
    if result["selection"]["ambiguous_with"]:
        out["ambiguous_with"] = result["selection"]["ambiguous_with"]
    if "mechanism" in result:
        out["mechanism"] = result["mechanism"]["name"]
        out["switch"] = result["mechanism"]["switch"]
    for stage in result["stages"]:
        gains = ", ".join(f"{name} {g:.1f}" for name, g in stage["delta_bic"].items())
        out[f"stage {stage['stage']}"] = f"-> {stage['effect']}  (dBIC over the stage's base: {gains})"
    return out


def run(args):
    """CLI entry: read both curves, diagnose; print a summary (or the JSON with ``--json``), write ``--out``."""
    from analysis.cli import print_result

    out = args.out
    if isinstance(args.json, str):  # the old form --json OUT.json
        print(f"warning: 'residual --json FILE' is deprecated and will be removed in the next release; "
              f"use '--out {args.json}' (and '--json' alone to print JSON)", file=sys.stderr)
        if out is None:
            out = args.json
        args.json = False
    xm, ym = read_columns(args.measured, [args.x, args.y], min_rows=2, keep_non_finite=True)
    xs, ys = read_columns(args.simulated, [args.x, args.y], min_rows=2, keep_non_finite=True)
    try:
        result = diagnose(xm, ym, xs, ys, experiment=args.experiment)
    except AnalysisInputError as exc:
        raise AnalysisInputError(f"{args.measured} vs {args.simulated}: {exc}") from None
    result = {"measured": args.measured, "simulated": args.simulated,
              "x_column": args.x, "y_column": args.y, **result}
    if out:
        write_json(out, result)
    if args.json:
        print_result(result, as_json=True)
    else:
        print_result(summary(result), as_json=False)
    return 0


def register_cli(subparsers):
    """Add the ``residual`` subcommand."""
    p = subparsers.add_parser(
        "residual",
        help="diagnose measured - simulated residual and name the missing effect",
        description="Interpolate the simulated curve onto the measured x over the overlap, "
                    "fit the catalogue effects (" + ", ".join(EFFECTS) + ") in stages under an AR(1) "
                    f"noise model, choose by BIC (margin {BIC_MARGIN:g}) and say whether what is left is noise.",
    )
    p.add_argument("--measured", required=True, help="measured CSV (header row)")
    p.add_argument("--simulated", required=True, help="simulated CSV (header row)")
    p.add_argument("--x", required=True, help="x column, in both files")
    p.add_argument("--y", required=True, help="y column, in both files")
    p.add_argument("--experiment", choices=sorted(MECHANISMS),
                   help="name the physical mechanism and model switch of the chosen effect")
    p.add_argument("--json", nargs="?", const=True, default=False, metavar="OUT.json",
                   help="print the full result as JSON (the old form --json OUT.json writes it and is deprecated)")
    p.add_argument("--out", help="also write the full result to this JSON file (whole or not at all)")
    p.set_defaults(func=run)
    return p
