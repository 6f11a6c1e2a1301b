"""The effect catalogue: what a simulated curve may lack, each effect with its model and its fit.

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
``MECHANISMS``, :mod:`analysis.residual.mechanisms` (an effect without an entry reads as ``unexplained``; ``none``
reads as ``none``: nothing is missing).

The simulated curve is continued as a constant beyond its own grid (the end
value is held). Only ``delay`` ever evaluates it there: at points where
``x - tau`` leaves the simulated grid the delayed model holds the end value
(for a specimen that is zero stress before seating, for a track record zero
velocity before the wave arrives); their number is reported as
``n_outside_simulated`` so that every candidate is scored on the same n points.
"""
import functools
from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np
from scipy import optimize

from analysis.io import AnalysisInputError
from analysis.residual.diagnostics import periodogram
from analysis.residual.noise import whiten

# The delay search is bounded to +/- this fraction of the overlap x range.
DELAY_BOUND_FRACTION = 0.2
# Coarse grid points of the delay search before the bounded 1-D refinement.
DELAY_GRID_POINTS = 81
# Number of periodogram peaks tried as starting frequencies of the harmonic fit.
HARMONIC_STARTS = 3
# A harmonic repeats at least this many times over the overlap (else it is a bump, not periodic).
HARMONIC_MIN_CYCLES = 2.0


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


def _effect_and_theta(name, parameters):
    """The catalogue effect ``name`` and its parameter vector from ``parameters`` (values by name)."""
    if name not in EFFECTS:
        raise AnalysisInputError(f"unknown effect {name!r}; catalogue: {', '.join(EFFECTS)}")
    effect = EFFECTS[name]
    missing = [p for p in effect.parameters if p not in parameters]
    if missing:
        raise AnalysisInputError(f"effect {name!r} needs parameters {missing}")
    return effect, np.array([parameters[p] for p in effect.parameters], float)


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
    effect, theta = _effect_and_theta(name, parameters)
    x = np.asarray(x, float)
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
    stack = [_effect_and_theta(entry["effect"], entry["parameters"]) for entry in effects]
    return compose(s_interp_function, stack, float(np.min(x)) if x0 is None else float(x0))(x)
