"""Residual diagnosis: what does the measured curve say the simulation lacks?

``analysis residual`` closes the loop between a DEM run and a measurement. The
simulated curve ``s`` is interpolated onto the measured abscissae ``x`` over the
overlap of the two grids (monotone PCHIP, :class:`scipy.interpolate.PchipInterpolator`),
the residual ``r = m - s`` is diagnosed (bias, linear trend, correlation of ``r``
with ``x``, ``s`` and ``ds/dx``, lag-1 serial correlation and Durbin-Watson,
dominant Lomb-Scargle peak), every effect of a catalogue is fitted by least
squares, and one effect is chosen by the Bayesian information criterion

    BIC = n ln(RSS / n) + k ln(n)

with ``k`` the number of fitted parameters and ``n`` the number of overlap points.

Selection rule (guard against over-selection)
---------------------------------------------
White measurement noise always lowers the RSS of a model with more parameters a
little, and the delay and harmonic searches scan many shapes (a "look-elsewhere"
gain). So the lowest BIC is *not* taken blindly. Starting from ``none`` (k = 0),
the candidates are taken in order of increasing ``k``; the best (lowest BIC) of
each group replaces the current choice only if its BIC is lower by more than
``BIC_MARGIN`` = 10. Ten is the "very strong evidence" grade of Kass & Raftery
(1995), a Bayes factor of about 150; for a one-parameter effect on pure noise it
needs a chi-square(1) gain above 10 + ln(n) (about 15 at n = 150, p ~ 1e-4) and
for the three-parameter harmonic a periodogram gain above 10 + 3 ln(n) (~25), so
noise alone gives ``none``. Checked on white noise over the three test shapes
(n = 120-300, 1000 seeds each): an effect was picked in at most 2 runs in 1000,
while the largest noise-only gain stayed below ~13. The rule assumes independent
noise: the Durbin-Watson statistic of the corrected residual is reported, and a
warning issued below ``DW_WARNING``, since a serially correlated residual (an
effect outside the catalogue, or coloured noise) makes every BIC gain look larger.
Effects fitting about as well as the chosen one are listed in
``selection.ambiguous_with``.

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
    optional ``(lower, upper)`` for the generic fit;
``solver(data)``
    optional dedicated solver returning ``theta``: a closed form for the linear
    effects, a grid + bounded 1-D search for ``delay``, variable projection
    for ``harmonic``. Without it the effect is fitted by
    :func:`scipy.optimize.least_squares` from each initial guess.

Adding an effect is therefore one model function, one initial-guess function
and one ``EFFECTS`` entry; selection, JSON, CLI and :func:`apply_effect` pick
it up unchanged. Its physical reading per experiment is a data entry in
``MECHANISMS`` (an effect without an entry reads as ``unexplained``; ``none``
reads as ``none``: nothing is missing).

The simulated curve is continued as a constant beyond its own grid (the end
value is held). Only ``delay`` ever evaluates it there: at points where
``x - tau`` leaves the simulated grid the delayed model holds the end value
(for a specimen that is zero stress before seating, for a track record zero
velocity before the wave arrives); their number is reported as
``n_outside_simulated`` so that every candidate is scored on the same n points.

Library use::

    result = diagnose(x_m, y_m, x_s, y_s, experiment="track")
    s_fn = simulated_interpolant(x_s, y_s)
    corrected = apply_effect(result["effect"], x, s_fn, result["parameters"],
                             x0=result["x_range"][0])
"""
from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np
from scipy import interpolate, optimize, signal, stats

from analysis.io import AnalysisInputError, read_columns, write_json

# Required BIC improvement for a candidate with more parameters (see docstring).
BIC_MARGIN = 10.0
# Fewest measured points inside the simulated range.
MIN_OVERLAP_POINTS = 12
# The delay search is bounded to +/- this fraction of the overlap x range.
DELAY_BOUND_FRACTION = 0.2
# Coarse grid points of the delay search before the bounded 1-D refinement.
DELAY_GRID_POINTS = 81
# Durbin-Watson of the corrected residual below which a warning is issued.
DW_WARNING = 1.0
# Lomb-Scargle frequency-grid oversampling and number of peaks tried as
# starting frequencies of the harmonic fit.
SPECTRUM_OVERSAMPLING = 5
HARMONIC_STARTS = 3


# --------------------------------------------------------------------------
# Simulated curve
# --------------------------------------------------------------------------
class SimulatedCurve:
    """Monotone cubic (PCHIP) interpolant of a simulated curve, held constant outside.

    Parameters
    ----------
    x, y : array_like
        Simulated abscissae (x units, any order; repeated x are averaged) and
        ordinates (y units).
    """

    def __init__(self, x, y):
        x = np.asarray(x, float)
        y = np.asarray(y, float)
        ux, inverse = np.unique(x, return_inverse=True)
        if len(ux) < 2:
            raise AnalysisInputError("simulated curve needs at least 2 distinct x values")
        uy = np.bincount(inverse, weights=y) / np.bincount(inverse)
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
    """What a fit sees: overlap abscissae ``x``, measured ``m``, simulated ``s`` at x,
    the callable ``s_fn``, reference ``x0`` (first x), range ``span`` (x units),
    residual ``r = m - s`` and its periodogram ``freq`` / ``power``."""

    x: np.ndarray
    m: np.ndarray
    s: np.ndarray
    s_fn: Callable
    x0: float
    span: float
    r: np.ndarray
    freq: np.ndarray
    power: np.ndarray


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


def _solve_offset(d):
    return np.array([d.r.mean()])


# --- scale: m = (1 + k) s ------------------------------------------------------
def _model_scale(x, s_fn, theta, x0):
    return (1.0 + theta[0]) * s_fn(x)


def _solve_scale(d):
    return np.array([_ratio(np.dot(d.r, d.s), np.dot(d.s, d.s))])


# --- drift: m = s + a x --------------------------------------------------------
def _model_drift(x, s_fn, theta, x0):
    return s_fn(x) + theta[0] * np.asarray(x, float)


def _solve_drift(d):
    return np.array([_ratio(np.dot(d.r, d.x), np.dot(d.x, d.x))])


# --- delay: m(x) = s(x - tau) ----------------------------------------------------
def _model_delay(x, s_fn, theta, x0):
    return s_fn(np.asarray(x, float) - theta[0])


def _delay_rss(d, tau):
    e = d.m - d.s_fn(d.x - tau)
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
    basis = np.column_stack([np.sin(w), np.cos(w)])
    coef, *_ = np.linalg.lstsq(basis, d.r, rcond=None)
    e = d.r - basis @ coef
    amplitude = float(np.hypot(*coef))
    phase_c = float(np.arctan2(coef[1], coef[0]))  # a sin(w + phi) = a cos(phi) sin w + a sin(phi) cos w
    phase = phase_c - 2 * np.pi * frequency * xc
    return float(np.dot(e, e)), amplitude, phase


def _local_peaks(power, count):
    inner = np.flatnonzero((power[1:-1] >= power[:-2]) & (power[1:-1] >= power[2:])) + 1
    candidates = np.concatenate([[0, len(power) - 1], inner])
    return candidates[np.argsort(power[candidates])[::-1][:count]]


def _solve_harmonic(d):
    """Variable projection: amplitude and phase in closed form for each frequency,
    the frequency by a bounded scalar search around each of the strongest
    periodogram peaks of the residual."""
    f_lo, f_hi = d.freq[0], d.freq[-1]
    step = d.freq[1] - d.freq[0] if len(d.freq) > 1 else f_lo
    best = None
    for i in _local_peaks(d.power, HARMONIC_STARTS):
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
           units=("x",), solver=_solve_delay),
    Effect("damping", ("zeta",), _model_damping, _guess_damping,
           "m = s exp(-zeta (x - x0)), x0 the first measured x", units=("1/x",),
           bounds=_bounds_damping),
    Effect("harmonic", ("amplitude", "frequency", "phase"), _model_harmonic,
           lambda d: [], "m = s + amplitude sin(2 pi frequency x + phase)",
           units=("y", "cycles/x", "rad at x = 0"), solver=_solve_harmonic),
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
        return d.m - effect.model(d.x, d.s_fn, theta, d.x0)

    bounds = effect.bounds(d) if effect.bounds else (-np.inf, np.inf)
    best = None
    for start in effect.initial_guess(d):
        start = np.clip(start, bounds[0], bounds[1])
        res = optimize.least_squares(residual, start, bounds=bounds, x_scale="jac")
        if best is None or res.cost < best.cost:
            best = res
    return best.x


def bic(rss, n, k, scale):
    """BIC = n ln(RSS/n) + k ln(n); the RSS is floored at (1e-12 scale)^2 n so an
    exact fit stays finite. ``scale`` is a y magnitude (y units)."""
    floor = n * (1e-12 * max(scale, 1e-300)) ** 2
    return float(n * np.log(max(rss, floor) / n) + k * np.log(n))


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


def r_squared(m, prediction):
    """R^2 = 1 - SS_res / SS_tot of the measured curve explained by ``prediction``."""
    ss_tot = float(np.sum((m - m.mean()) ** 2))
    ss_res = float(np.sum((m - prediction) ** 2))
    return 1.0 - ss_res / ss_tot if ss_tot > 0 else float("nan")


# --------------------------------------------------------------------------
# Physical reading per experiment (data only)
# --------------------------------------------------------------------------
_RATE = {
    "name": "loading-rate dependence of the asphalt mortar",
    "description": "the asphalt-mortar bond is rate dependent; the elastic bond lacks a "
                   "viscous element, so stiffness/strength scale with loading rate",
    "switch": "bond_viscosity",
}
_OUT_OF_PLANE = {
    "name": "out-of-plane resistance",
    "description": "what a plane (2-D) model lacks of a real sleeper's resistance: the shoulder "
                   "ballast's friction on the sleeper's two end faces (switch "
                   "shoulder_pressure_coefficient, lib/shoulder.py) and the rail panel's dead "
                   "load on the sleepers, which raises the base friction (switch rail_panel_load_kN), "
                   "and the rails' restraint of the pushed sleeper's uplift, which keeps the dilating "
                   "ballast pressing on its base (switch sleeper_uplift_stiffness_kN_mm); "
                   "calibration/loop.py calibrates each and keeps the best",
    "switch": "shoulder_pressure_coefficient",
}
_RAIL_PANEL = dict(_OUT_OF_PLANE, switch="rail_panel_load_kN")
MECHANISMS = {
    "specimen": {
        "x": "strain", "y": "stress_MPa",
        "effects": {
            "scale": _RATE,
            "drift": _RATE,
            "delay": {
                "name": "platen seating / initial gap closure",
                "description": "the measured curve starts after the platens close an initial "
                               "gap, shifting it along the strain axis (no model switch yet: a "
                               "seating_strain parameter of yade_scripts/specimen.py would add it)",
                "switch": None,
            },
        },
    },
    "resistance": {
        "x": "displacement_mm", "y": "resistance_kN",
        "effects": {"offset": _OUT_OF_PLANE, "drift": _OUT_OF_PLANE, "scale": _RAIL_PANEL},
    },
    "track": {
        "x": "time_s", "y": "velocity_m_s",
        "effects": {
            "damping": {
                "name": "viscous contact damping in the ballast",
                "description": "the measured response decays faster than the simulated one; "
                               "contacts dissipate energy viscously (switch ballast_viscous_damping in "
                               "yade_scripts/track.py: FrictViscoPM dashpots on the ballast contacts)",
                "switch": "ballast_viscous_damping",
            },
            "delay": {
                "name": "wave travel time / layer stiffness",
                "description": "the response arrives later/earlier than simulated: the wave "
                               "speed, i.e. the layer stiffness, differs (no model switch: the "
                               "layer moduli are calibration values, calibration/bed/parameters.json)",
                "switch": None,
            },
            "offset": {
                "name": "steady sinking in the reference (ratcheting settlement)",
                "description": "the reference velocity has a non-zero mean: the paper's Table 4 fit "
                               "-A(1 - cos 2 pi f t) has mean -A, a settlement of A/f per load cycle "
                               "(calibration/track/README.md), where the model's bed moves down and "
                               "back; no model switch adds a settlement rate of centimetres per cycle",
                "switch": None,
            },
            "harmonic": {
                "name": "unmodelled resonance",
                "description": "a periodic component at a frequency the model does not "
                               "reproduce (a resonance of the track or measuring system)",
                "switch": None,
            },
        },
    },
}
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


def diagnose(x_measured, y_measured, x_simulated, y_simulated, experiment=None):
    """Diagnose the residual of a measured curve against a simulated one.

    Parameters
    ----------
    x_measured, y_measured : array_like
        Measured curve (x units, y units).
    x_simulated, y_simulated : array_like
        Simulated curve on its own grid (same units).
    experiment : {"specimen", "resistance", "track"}, optional
        Adds ``mechanism`` (the physical reading of the chosen effect).

    Returns
    -------
    dict
        ``effect``, ``parameters``, ``rmse_before/after`` (y units),
        ``r2_before/after``, ``candidates`` (per effect: parameters, k, rss,
        bic, delta_bic_vs_none, rmse), ``diagnostics`` (of r = m - s) and
        ``diagnostics_after`` (of the corrected residual), ``n_points`` (overlap),
        ``n_measured``, ``n_simulated``, ``x_range`` (overlap, x units),
        ``selection`` (rule, BIC margin, ``ambiguous_with``: effects that
        fit about as well as the chosen one, and ``at_precision``: the residual's RMSE is
        below ``PRECISION_FLOOR`` x the measured curve's size (:func:`at_precision`), so it
        is ``none`` whatever its shape) and, with ``experiment``, ``mechanism``.
    """
    if experiment is not None and experiment not in MECHANISMS:
        raise AnalysisInputError(f"unknown experiment {experiment!r}; known: {', '.join(MECHANISMS)}")
    for label, values in (("x_measured", x_measured), ("y_measured", y_measured), ("x_simulated", x_simulated),
                          ("y_simulated", y_simulated)):
        if not np.all(np.isfinite(np.asarray(values, float))):
            raise AnalysisInputError(f"{label} holds NaN or infinite values")
    curve = SimulatedCurve(x_simulated, y_simulated)
    x, m = overlap(x_measured, y_measured, curve)
    n = len(x)
    if n < MIN_OVERLAP_POINTS or np.ptp(x) == 0:
        raise AnalysisInputError(
            f"only {n} measured points lie in the overlap with the simulated x range "
            f"[{curve.x_min:.6g}, {curve.x_max:.6g}]; need {MIN_OVERLAP_POINTS}")
    s = curve(x)
    r = m - s
    freq, power = periodogram(x, r)
    d = FitData(x=x, m=m, s=s, s_fn=curve, x0=float(x[0]), span=float(x[-1] - x[0]),
                r=r, freq=freq, power=power)
    scale = float(np.max(np.abs(m))) or 1.0

    candidates = {}
    predictions = {}
    for name, effect in EFFECTS.items():
        theta = fit_effect(effect, d)
        pred = effect.model(x, curve, theta, d.x0)
        rss = float(np.sum((m - pred) ** 2))
        k = len(effect.parameters)
        candidates[name] = {
            "parameters": dict(zip(effect.parameters, map(float, theta))),
            "model": effect.description,
            "parameter_units": dict(zip(effect.parameters, effect.units)),
            "k": k, "rss": rss, "bic": bic(rss, n, k, scale),
            "rmse": float(np.sqrt(rss / n)),
        }
        if name == "delay":
            candidates[name]["n_outside_simulated"] = int(np.sum(curve.outside(x - theta[0])))
        predictions[name] = pred
    for c in candidates.values():
        c["delta_bic_vs_none"] = candidates["none"]["bic"] - c["bic"]

    chosen = select(candidates)
    # a residual at the data's precision has no effect in it, whatever the BIC says of its last digits
    rounding = at_precision(candidates["none"]["rmse"], m)
    if rounding:
        chosen = "none"
    corrected = predictions[chosen]
    after = m - corrected
    lag1, dw = serial_correlation(after)
    warnings = []
    if np.isfinite(dw) and dw < DW_WARNING and not rounding:  # the rounding's serial correlation means nothing
        warnings.append(f"the corrected residual is still serially correlated (Durbin-Watson "
                        f"{dw:.2f} < {DW_WARNING:g}): an effect outside the catalogue, or "
                        f"correlated noise that makes BIC gains look larger")
    result = {
        "effect": chosen,
        "parameters": candidates[chosen]["parameters"],
        "rmse_before": candidates["none"]["rmse"],
        "rmse_after": candidates[chosen]["rmse"],
        "r2_before": r_squared(m, s),
        "r2_after": r_squared(m, corrected),
        "n_points": n,
        "n_measured": int(len(np.asarray(x_measured))),
        "n_simulated": int(len(np.asarray(x_simulated))),
        "x_range": [float(x[0]), float(x[-1])],
        "selection": {
            "criterion": "BIC = n ln(RSS/n) + k ln(n)",
            "rule": "by increasing k, a group's best effect replaces the current choice "
                    "(start: none) only if it lowers BIC by more than bic_margin",
            "bic_margin": BIC_MARGIN,
            "ambiguous_with": [] if rounding else rivals(candidates, chosen),
            "at_precision": rounding,
            "precision_floor": PRECISION_FLOOR,
            "warnings": warnings,
        },
        "candidates": candidates,
        "diagnostics": residual_diagnostics(x, r, s, curve.derivative(x)),
        "diagnostics_after": {"bias": float(after.mean()), "lag1_autocorrelation": lag1,
                              "durbin_watson": dw},
    }
    if experiment is not None:
        result["experiment"] = experiment
        result["mechanism"] = mechanism(experiment, chosen)
    return _clean(result)


# --------------------------------------------------------------------------
# Command line
# --------------------------------------------------------------------------
def summary(result):
    """Short readable view of a diagnosis (for stdout)."""
    out = {
        "effect": result["effect"],
        "parameters": result["parameters"],
        "n_points": result["n_points"],
        "x_range": result["x_range"],
        "rmse_before": result["rmse_before"],
        "rmse_after": result["rmse_after"],
        "r2_before": result["r2_before"],
        "r2_after": result["r2_after"],
    }
    out["durbin_watson_after"] = result["diagnostics_after"]["durbin_watson"]
    for i, text in enumerate(result["selection"]["warnings"]):
        out[f"warning {i + 1}"] = text
    if result["selection"]["at_precision"]:
        out["at_precision"] = (f"the residual (RMSE {result['rmse_before']:.3g}) is below "
                               f"{result['selection']['precision_floor']:g} of the measured curve's size: rounding, no effect")
    if result["selection"]["ambiguous_with"]:
        out["ambiguous_with"] = result["selection"]["ambiguous_with"]
    if "mechanism" in result:
        out["mechanism"] = result["mechanism"]["name"]
        out["switch"] = result["mechanism"]["switch"]
    for name, c in result["candidates"].items():
        params = ", ".join(f"{p}={v:.4g}" for p, v in c["parameters"].items())
        out[f"dBIC {name}"] = f"{c['delta_bic_vs_none']:9.2f}  rmse={c['rmse']:.4g}  {params}"
    return out


def run(args):
    """CLI entry: read both curves, diagnose, write JSON, print a summary."""
    from analysis.cli import print_result

    xm, ym = read_columns(args.measured, [args.x, args.y], min_rows=2)
    xs, ys = read_columns(args.simulated, [args.x, args.y], min_rows=2)
    try:
        result = diagnose(xm, ym, xs, ys, experiment=args.experiment)
    except AnalysisInputError as exc:
        raise AnalysisInputError(f"{args.measured} vs {args.simulated}: {exc}") from None
    result = {"measured": args.measured, "simulated": args.simulated,
              "x_column": args.x, "y_column": args.y, **result}
    if args.json:
        write_json(args.json, result)
    print_result(summary(result), as_json=False)
    return 0


def register_cli(subparsers):
    """Add the ``residual`` subcommand."""
    p = subparsers.add_parser(
        "residual",
        help="diagnose measured - simulated residual and name the missing effect",
        description="Interpolate the simulated curve onto the measured x over the overlap, "
                    "fit each catalogue effect (" + ", ".join(EFFECTS) + ") and choose by BIC "
                    f"(margin {BIC_MARGIN:g}).",
    )
    p.add_argument("--measured", required=True, help="measured CSV (header row)")
    p.add_argument("--simulated", required=True, help="simulated CSV (header row)")
    p.add_argument("--x", required=True, help="x column, in both files")
    p.add_argument("--y", required=True, help="y column, in both files")
    p.add_argument("--experiment", choices=sorted(MECHANISMS),
                   help="name the physical mechanism and model switch of the chosen effect")
    p.add_argument("--json", metavar="OUT.json", help="write the full result here (atomically)")
    p.set_defaults(func=run)
    return p
