"""Reading and writing the study's tables and summaries.

CSV files have a header row; column names carry their unit (``stress_MPa``,
``time_s``). Writes go to a temporary file first and are renamed into place, so a
result is written whole or not at all.
"""
import json
import os
import tempfile

import numpy as np
import pandas as pd


class AnalysisInputError(ValueError):
    """Bad input to an analysis function or command; the message names the file/column."""


# Largest magnitude a fit or spectrum takes: sums of squares of a few thousand such values stay finite
# in float64 (max ~1.8e308); no physical record in SI units comes near it.
FIT_RANGE_MAX = 1e150


def checked_pair(x, y, x_name, y_name, min_points, what="", unit="points"):
    """Two equal-length, finite 1-D float arrays of at least ``min_points``, or AnalysisInputError.

    The common first check of every fit and spectrum; each caller adds its own
    (monotone abscissa, sign, even sampling). ``what`` prefixes the messages.
    """
    prefix = f"{what}: " if what else ""
    x, y = np.asarray(x, float), np.asarray(y, float)
    if x.ndim != 1 or x.shape != y.shape:
        raise AnalysisInputError(f"{prefix}{x_name} and {y_name} must be 1-D arrays of equal length "
                                 f"(got shapes {x.shape} and {y.shape})")
    if x.size == 0:
        raise AnalysisInputError(f"{prefix}{x_name} and {y_name}: empty (no {unit})")
    for name, values in ((x_name, x), (y_name, y)):
        if not np.all(np.isfinite(values)):
            raise AnalysisInputError(f"{prefix}{name} contains NaN or infinite values "
                                     f"({int(np.sum(~np.isfinite(values)))} of {values.size} {unit})")
        if np.any(np.abs(values) > FIT_RANGE_MAX):
            raise AnalysisInputError(f"{prefix}{name} holds values beyond +-{FIT_RANGE_MAX:g} "
                                     f"(largest {float(np.max(np.abs(values))):g}): outside the range a fit can "
                                     f"use (their squares overflow); check the file's units")
    if x.size < min_points:
        raise AnalysisInputError(f"{prefix}too few {unit} ({x.size}); need at least {min_points}")
    return x, y


def read_columns(path, columns, min_rows=1, keep_non_finite=False):
    """Read named numeric columns of a CSV file.

    Parameters
    ----------
    path : str
        CSV file with a header row.
    columns : sequence of str
        Column names to return, in order.
    min_rows : int
        Fewest finite rows accepted.
    keep_non_finite : bool
        Keep rows with an empty, non-numeric or non-finite cell (as NaN) for the caller to count
        and drop; by default they are dropped here.

    Returns
    -------
    list of numpy.ndarray
        One float array per requested column, rows with any non-finite value dropped (unless kept).
    """
    if not os.path.exists(path):
        raise AnalysisInputError(f"{path}: no such file")
    if not os.path.isfile(path):
        raise AnalysisInputError(f"{path}: not a file")
    try:
        frame = pd.read_csv(path, comment="#")
    except (pd.errors.EmptyDataError, pd.errors.ParserError, UnicodeDecodeError) as exc:
        raise AnalysisInputError(f"{path}: not a readable CSV table ({exc})") from None
    except OSError as exc:
        raise AnalysisInputError(f"{path}: cannot read ({exc.strerror or exc})") from None
    missing = [c for c in columns if c not in frame.columns]
    if missing:
        raise AnalysisInputError(
            f"{path}: no column {', '.join(map(repr, missing))}; "
            f"columns are {', '.join(map(str, frame.columns))}"
        )
    data = frame[list(columns)].apply(pd.to_numeric, errors="coerce").to_numpy(float)
    finite = np.all(np.isfinite(data), axis=1)
    if int(finite.sum()) < min_rows:
        raise AnalysisInputError(f"{path}: {int(finite.sum())} finite rows in {list(columns)}, need {min_rows}")
    if not keep_non_finite:
        data = data[finite]
    return [data[:, i] for i in range(data.shape[1])]


def atomic_write(path, write):
    """Call ``write(tmp_path)``, then rename ``tmp_path`` onto ``path``.

    The temporary file lives in the target folder (so ``os.replace`` is atomic),
    is made world-readable like any result file, and is removed if ``write`` raises.
    """
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    os.makedirs(folder, exist_ok=True)
    base = os.path.basename(path)
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{base}.", suffix=".tmp" + os.path.splitext(base)[1])
    os.close(fd)
    try:
        write(tmp)
        os.chmod(tmp, 0o644)  # mkstemp makes 0600; results are shared
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def _atomic_write(path, write_stream):
    def write(tmp):
        with open(tmp, "w") as stream:
            write_stream(stream)

    atomic_write(path, write)


def write_json(path, data):
    """Write ``data`` as indented JSON, atomically."""
    _atomic_write(path, lambda s: (json.dump(data, s, indent=2, default=_jsonable), s.write("\n")))


def write_csv(path, frame):
    """Write a pandas DataFrame as CSV without its index, atomically."""
    _atomic_write(path, lambda s: frame.to_csv(s, index=False, float_format="%.9g"))


def read_json(path):
    with open(path) as stream:
        return json.load(stream)


def _jsonable(value):
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")
