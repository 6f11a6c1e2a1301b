"""The honest verdict: is what the chosen effects leave noise, or structure outside the catalogue?

Verdict
-------
What the chosen effects leave is tested against its noise model
(:func:`verdict`): Ljung-Box on the whitened residual, a generic smooth
alternative (:func:`lack_of_fit_basis`) and a change point (:func:`change_point`)
that must not beat the chosen effects by the margin, and phi not at its bound.
If any finds structure, ``explained`` is false: the best catalogue fit is
reported, the text says "outside the catalogue", and no mechanism is named.
"""
import functools

import numpy as np

from analysis.residual.effects import Effect, _wls
from analysis.residual.noise import OUTLIER_WINDOW, PHI_MAX, bic_ar1, ljung_box, whiten
from analysis.residual.selection import BIC_MARGIN, _alternate, _fit_on_top

# The honest verdict: the residual left is tested by Ljung-Box at this size and lag count...
LJUNG_BOX_ALPHA = 0.001
LJUNG_BOX_LAGS = 20
# ... and against a generic smooth alternative (Legendre polynomials in x up to this degree and
# in the corrected curve up to LACK_OF_FIT_S_DEGREE), which must not beat the chosen effects by BIC_MARGIN.
LACK_OF_FIT_X_DEGREE = 4
LACK_OF_FIT_S_DEGREE = 3
# Positions per kind (step, hinge) that the change-point test refits jointly with the chosen effects.
CHANGE_POINT_STARTS = 2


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
