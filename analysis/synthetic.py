"""Synthetic records for checking the residual analysis: a known effect, a known noise.

A record is a "measured" curve made from an analytic shape of one of the study's
curves, with effects written out here directly (not through
:mod:`analysis.residual`, so the check is independent of the code it checks),
plus noise; the "simulated" curve is the clean shape on its own grid. Nothing
here is measured data: these records exist to test whether the diagnosis finds
what was put in.

Shapes (x units -> y units):

``specimen``
    stress (MPa) vs strain: a quadratic rise to 5.4 MPa at strain 0.06, then the
    power-law softening (eps / eps_p)^-1.14; zero before the platens touch.
``resistance``
    the paper's simulated resistance fit Q = 2.63 - 13.01 y + 27.26 y^0.75 (kN, y in mm).
``track``
    the paper's Table 4 form v = A(-1 - sin(2 pi f t - pi/2)) (m/s, t in s), A 0.44, f 9.55 Hz.
``load``
    a sleeper load record (kN vs s): four axle pulses exp(-((t - t_i)/w)^2) of 80 kN
    (w = 0.03 s) on a 5 kN dead load.

Noise kinds, all of standard deviation ``noise`` (``NOISE_FRACTION`` of the
curve's size max |y| unless given): ``white``; ``ar1`` (AR(1) on the point index,
lag-1 correlation ``phi``); ``hetero`` (white, its standard deviation growing with
|s| from 0.4 to 1.6 times, scaled to the same RMS); ``outliers`` (white plus
``N_OUTLIERS`` points displaced by 15-30 standard deviations).

Effects outside the catalogue: ``saturation`` (a sensor clipping at
L = 0.85 max |s|: m = clip(s, -L, L)), ``step`` (a jump of h = 6 % of max |s| at
55 % of the range: a slip, a re-zeroed sensor) and ``quadratic`` (m = s + q s^2 /
max |s|, q = 0.3). The quadratic is kept apart: on a curve that is nearly linear
in x (the resistance) it is the catalogue's drift + damping to second order, so
no test can tell it from them (:func:`signature_overlap` measures such overlaps).
"""
import numpy as np

from analysis.paper import value

NOISE_FRACTION = 0.01
N_OUTLIERS = 3
NOISE_KINDS = ("white", "ar1", "hetero", "outliers")
OUTSIDE = ("saturation", "step")
IDENTIFIABLE_OVERLAP = 0.9  # signature_overlap above this: a pair the data cannot tell apart


def specimen_stress(strain):
    """Stress (MPa) at ``strain`` (ratio); see the module docstring."""
    peak, eps_p = 5.4, 0.06
    u = np.asarray(strain, float) / eps_p
    rise = peak * (2 * u - u ** 2)
    soft = peak * np.maximum(u, 1.0) ** -value("specimen.post_m_lab")
    return np.where(u <= 0, 0.0, np.where(u <= 1, rise, soft))


def resistance_kN(y_mm):
    """Resistance (kN) at displacement ``y_mm`` (mm, >= 0); the paper's simulated fit."""
    y = np.asarray(y_mm, float)
    return 2.63 - 13.01 * y + 27.26 * np.maximum(y, 0.0) ** 0.75


TRACK_A, TRACK_F = 0.44, 9.55


def track_velocity(t):
    """Ballast velocity (m/s) at time ``t`` (s); zero before the load arrives (t < 0)."""
    t = np.asarray(t, float)
    v = TRACK_A * (-1 - np.sin(2 * np.pi * TRACK_F * t - np.pi / 2))
    return np.where(t < 0, 0.0, v)


LOAD_PULSES_S, LOAD_WIDTH_S, LOAD_PEAK_KN, LOAD_DEAD_KN = (0.2, 0.35, 0.65, 0.8), 0.03, 80.0, 5.0


def load_kN(t):
    """Sleeper load (kN) at time ``t`` (s): axle pulses on a dead load."""
    t = np.asarray(t, float)
    return LOAD_DEAD_KN + LOAD_PEAK_KN * sum(np.exp(-((t - ti) / LOAD_WIDTH_S) ** 2) for ti in LOAD_PULSES_S)


T_END = 3 / TRACK_F  # three cycles, about 0.31 s

# shape: (curve, measured grid (lo, hi, n), simulated grid (lo, hi, n))
SHAPES = {
    # simulated finer than measured, same start (the loading starts at zero strain)
    "specimen": (specimen_stress, (0.0, 0.11, 160), (0.0, 0.115, 400)),
    # simulated coarser than measured and extending beyond it on both sides
    "resistance": (resistance_kN, (0.05, 6.0, 120), (0.0, 6.5, 66)),
    # simulated falls short of the measured end: only the overlap is used
    "track": (track_velocity, (0.0, T_END, 300), (0.0, 0.29, 250)),
    "load": (load_kN, (0.0, 1.0, 250), (0.0, 1.0, 500)),
}

# Effects per shape, parameters as analysis.residual names them. Each is a few times (>= 4x) the
# 1 % noise at its largest and identifiable on its shape:
#  - drift (a x) vs offset (c): every grid starts at or near x = 0, so a drift is ~0 where an offset is full;
#  - damping on resistance: Q rises almost linearly, so -zeta x Q is close to a drift; zeta 0.05 /mm (26 % at
#    6 mm) separates them, and the resistance drift is 0.6 kN/mm for the same reason;
#  - the resistance delay is negative (the simulated curve lags): y^0.75 is undefined below y = 0;
#  - the track harmonic is 30 Hz, not the signal's own 9.55 Hz (there a harmonic is a combination of
#    scale, offset and delay of s); the others give ~5-12 cycles over the range.
EFFECTS = {
    "specimen": {
        "offset": {"c": 0.2}, "scale": {"k": 0.05}, "drift": {"a": 2.0}, "delay": {"tau": 0.003},
        "damping": {"zeta": 1.5}, "harmonic": {"amplitude": 0.2, "frequency": 50.0, "phase": 2.0},
    },
    "resistance": {
        "offset": {"c": 1.5}, "scale": {"k": 0.08}, "drift": {"a": 0.6}, "delay": {"tau": -0.3},
        "damping": {"zeta": 0.05}, "harmonic": {"amplitude": 1.5, "frequency": 0.8, "phase": 2.0},
    },
    "track": {
        "offset": {"c": 0.05}, "scale": {"k": 0.1}, "drift": {"a": 0.2}, "delay": {"tau": 0.004},
        "damping": {"zeta": 1.0}, "harmonic": {"amplitude": 0.05, "frequency": 30.0, "phase": 2.0},
    },
    "load": {
        "offset": {"c": 4.0}, "scale": {"k": 0.05}, "drift": {"a": 6.0}, "delay": {"tau": 0.004},
        "damping": {"zeta": 0.3}, "harmonic": {"amplitude": 3.0, "frequency": 12.0, "phase": 2.0},
    },
}


def inject(effect, s, x, p, x0):
    """The curve ``s`` (values at x) with one effect applied; ``s`` may be a callable for ``delay``."""
    f = s if callable(s) else None
    sv = s(x) if callable(s) else s
    if effect == "offset":
        return sv + p["c"]
    if effect == "scale":
        return (1 + p["k"]) * sv
    if effect == "drift":
        return sv + p["a"] * x
    if effect == "delay":
        if f is None:
            raise ValueError("delay needs the curve as a callable")
        return f(x - p["tau"])
    if effect == "damping":
        return sv * np.exp(-p["zeta"] * (x - x0))
    if effect == "harmonic":
        return sv + p["amplitude"] * np.sin(2 * np.pi * p["frequency"] * x + p["phase"])
    if effect == "saturation":
        size = 0.85 * np.max(np.abs(sv))
        return np.clip(sv, -size, size)
    if effect == "step":
        return sv + 0.06 * np.max(np.abs(sv)) * (x >= x0 + 0.55 * (x[-1] - x0))
    if effect == "quadratic":
        return sv + p.get("q", 0.3) * sv ** 2 / np.max(np.abs(sv))
    raise ValueError(f"unknown effect {effect!r}")


def apply_chain(effects, f, x, params):
    """``f`` with ``effects`` applied in order (each to the curve the earlier ones made)."""
    x0 = float(x[0])
    fn = f
    for name in effects:
        fn = (lambda g, name: (lambda xx: inject(name, g, xx, params[name], x0)))(fn, name)
    return fn(x)


def uneven_grid(lo, hi, n, rng):
    """n sorted points from lo to hi, jittered by up to 30 % of the spacing."""
    x = np.linspace(lo, hi, n)
    dx = (hi - lo) / (n - 1)
    x[1:-1] += rng.uniform(-0.3, 0.3, n - 2) * dx
    return x


def noise(kind, s, sigma, rng, phi=0.8):
    """Noise of standard deviation ``sigma`` (y units) for a curve ``s``; see the module docstring."""
    n = len(s)
    if kind == "white":
        return rng.normal(0, sigma, n)
    if kind == "ar1":
        e = np.empty(n)
        e[0] = rng.normal(0, sigma)
        innovation = sigma * np.sqrt(1 - phi * phi)
        for i in range(1, n):
            e[i] = phi * e[i - 1] + rng.normal(0, innovation)
        return e
    if kind == "hetero":
        profile = 0.4 + 1.2 * np.abs(s) / np.max(np.abs(s))
        profile /= np.sqrt(np.mean(profile ** 2))
        return rng.normal(0, 1, n) * sigma * profile
    if kind == "outliers":
        e = rng.normal(0, sigma, n)
        where = rng.choice(np.arange(2, n - 2), N_OUTLIERS, replace=False)
        e[where] += rng.choice([-1.0, 1.0], N_OUTLIERS) * rng.uniform(15, 30, N_OUTLIERS) * sigma
        return e
    raise ValueError(f"unknown noise kind {kind!r}")


def record(shape, effects=(), params=None, noise_kind="white", seed=0, sigma=None, phi=0.8):
    """One synthetic record.

    Parameters
    ----------
    shape : str
        A key of ``SHAPES``.
    effects : sequence of str
        Effects applied in order (catalogue names or ``OUTSIDE`` ones); ``()`` for noise alone.
    params : dict, optional
        Per effect its parameters; default ``EFFECTS[shape]``.
    noise_kind : str
        One of ``NOISE_KINDS``.
    seed : int
        Random seed of the grid jitter and the noise.
    sigma : float, optional
        Noise standard deviation (y units); default ``NOISE_FRACTION`` x max |y| of the shape.
    phi : float
        Lag-1 correlation of ``ar1`` noise.

    Returns
    -------
    dict
        ``x_measured``, ``y_measured``, ``x_simulated``, ``y_simulated`` and ``sigma``.
    """
    f, mgrid, sgrid = SHAPES[shape]
    params = dict(EFFECTS.get(shape, {}), **(params or {}))
    for name in ("saturation", "step", "quadratic"):
        params.setdefault(name, {})
    rng = np.random.default_rng(seed)
    xm = uneven_grid(*mgrid, rng)
    clean = apply_chain(list(effects), f, xm, params)
    xs = np.linspace(*sgrid)
    if sigma is None:
        sigma = NOISE_FRACTION * float(np.max(np.abs(f(xs))))
    ym = clean + noise(noise_kind, f(xm), sigma, rng, phi=phi)
    return {"x_measured": xm, "y_measured": ym, "x_simulated": xs, "y_simulated": f(xs), "sigma": sigma}


def signature_overlap(shape, first, second, params=None):
    """How alike two effects' signatures are on a shape's measured grid (0: orthogonal, 1: the same).

    The signature of an effect is the derivative of the measured curve with respect to its
    parameters (finite differences at the shape's parameters); the overlap is the cosine of
    the smallest principal angle between the two effects' signature spans (their largest
    canonical correlation). Above ``IDENTIFIABLE_OVERLAP`` no amount of data at 1 % noise
    tells the pair apart: a gain and a damping on a curve that is itself nearly linear,
    say. Computed from the shapes alone, not from any diagnosis.
    """
    f, mgrid, _ = SHAPES[shape]
    x = np.linspace(*mgrid)
    params = {k: dict(v) for k, v in dict(EFFECTS[shape], **(params or {})).items()}
    spans = []
    for name in (first, second):
        cols = []
        for key, value in params[name].items():
            h = 1e-6 * max(abs(value), 1e-3)
            up = {k: dict(v) for k, v in params.items()}
            up[name][key] = value + h
            cols.append((apply_chain([first, second], f, x, up) - apply_chain([first, second], f, x, params)) / h)
        q, _ = np.linalg.qr(np.column_stack(cols))
        spans.append(q)
    return float(np.linalg.svd(spans[0].T @ spans[1], compute_uv=False)[0])
