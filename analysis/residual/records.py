"""The records as the diagnosis uses them: finite rows sorted with repeated x averaged, the simulated curve
as a monotone interpolant held constant outside its grid, the measured points of the overlap, and whether a
residual is at the data's own precision.

One place for what is done to the input before any fit, so that every fit sees the same points.
"""
import numpy as np
from scipy import interpolate

from analysis.io import AnalysisInputError

# Fewest measured points inside the simulated range.
MIN_OVERLAP_POINTS = 12
# The overlap of the measured and simulated x ranges must hold MIN_OVERLAP_POINTS measured points
# and cover at least this fraction of the measured x range.
MIN_OVERLAP_FRACTION = 0.1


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
