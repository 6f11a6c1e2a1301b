"""Observations for an external calibration tool: the run's curve on the reference's grid, in its format.

GrainLearning (``observations='grainlearning'``) reads, per sample, ``<description>_sim.txt`` (a ``# ``
header of the control and observed column names, then one row per control value) and
``<description>_param.txt`` (the header of the parameter names, one row of their values), both
space-separated, in the folder it names (``obs_dir``). They are written only by a run that finished (a
failed run writes none) and whole: both files are written under temporary names and renamed at the end.
No YADE and no grainlearning import here: yade runs Debian's interpreter, not GrainLearning's venv.
"""
import os
import sys

import numpy as np

from lib.params import ParameterError

KINDS = ("", "grainlearning")
# The reference curve of each experiment, as the scripts compare with it (CSV, repository-relative). The
# track's is the paper's Table 4 fit sampled by calibration/track/table4.reference_curves (no file).
REFERENCE_CURVES = {"specimen": "calibration/specimen/lab_curve.csv",
                    "resistance": "calibration/resistance/insitu_curve.csv"}


class ObservationError(ParameterError):
    """A bad observations setting or observation data; the message names the parameter or the data. A
    ParameterError, so the scripts' handler of bad parameters stops on it before any run."""


def check(kind, obs_dir):
    """Refuse, before the run, an unknown kind or an ``obs_dir`` that cannot be written."""
    if kind not in KINDS:
        raise ObservationError(f"parameter 'observations': must be one of {KINDS}, got {kind!r}")
    if not kind:
        return
    if not isinstance(obs_dir, str) or not obs_dir:
        raise ObservationError("parameter 'obs_dir': name the folder the observation files go to")
    if not os.path.isdir(obs_dir) or not os.access(obs_dir, os.W_OK | os.X_OK):
        raise ObservationError(f"parameter 'obs_dir': {obs_dir} is not a writable folder")


def reference_rows(frame, control, observed, floor_fraction=0.0):
    """The rows of a reference curve (a pandas frame) that a calibration tool compares with: those after the
    start (``control`` > 0) whose observed values all exceed ``floor_fraction`` of their column's largest
    magnitude (0: all non-zero).

    At the start (zero strain, displacement or time) the model has not been loaded: the specimen's stress
    and the track's velocities are zero there, and the in-situ curve's 8.59 kN at 0 mm is its Eq. 1 fit's
    intercept, not a state a push passes through (its first sample is a step later). GrainLearning scales
    each point's error by its observed value, so a zero would have zero variance and make its covariance
    singular, and a value near zero (the track's velocities between the load's cycles) would weigh its
    point far above the rest. The scripts' observations and the reference file both take their grid from
    here.
    """
    values = frame[list(observed)].abs()
    return frame[(frame[control] > 0) & (values > floor_fraction * values.max()).all(axis=1)]


def on_grid(x_run, y_run, x_grid):
    """The run's curve at the reference's abscissae (linear interpolation; the run must cover the grid).

    Raises ObservationError naming the first grid point beyond the run: the scripts run on until the
    grid is covered, so a run that does not cover it has not finished.
    """
    x_run, y_run, x_grid = (np.asarray(v, float) for v in (x_run, y_run, x_grid))
    if x_grid.min() < x_run.min() - 1e-12 or x_grid.max() > x_run.max() + 1e-12:
        raise ObservationError(f"the run covers x {x_run.min():.6g} to {x_run.max():.6g}, the reference grid "
                               f"{x_grid.min():.6g} to {x_grid.max():.6g}")
    order = np.argsort(x_run, kind="stable")
    return np.interp(x_grid, x_run[order], y_run[order])


def write_table(path, names, rows):
    """A table in GrainLearning's text format: ``# `` and the names, then space-separated rows (12 digits)."""
    with open(path, "w") as stream:
        stream.write("# " + " ".join(names) + "\n")
        for row in rows:
            stream.write(" ".join(f"{float(v):.12g}" for v in row) + "\n")


def write_grainlearning(obs_dir, description, control_name, control, observed, parameters):
    """Write ``<description>_sim.txt`` and ``<description>_param.txt`` into ``obs_dir``.

    Parameters
    ----------
    obs_dir : str
        Folder (exists).
    description : str
        The sample's yade-batch description (GrainLearning's ``<sim_name>_Iter<i>_Sample<j>``).
    control_name : str
        Name of the control column (e.g. ``strain``).
    control : array_like
        The reference's control values.
    observed : dict
        {column name: values on ``control``} (units in the names, e.g. ``stress_MPa``).
    parameters : dict
        {parameter name: value} of this sample.

    Returns
    -------
    tuple of str
        The two paths.
    """
    names = [control_name] + list(observed)
    columns = [np.asarray(control, float)] + [np.asarray(observed[k], float) for k in observed]
    if any(len(c) != len(columns[0]) for c in columns):
        raise ObservationError("observed columns differ in length from the control column")
    if not all(np.all(np.isfinite(c)) for c in columns):
        raise ObservationError("observed values hold NaN or infinite values")
    sim = os.path.join(obs_dir, f"{description}_sim.txt")
    par = os.path.join(obs_dir, f"{description}_param.txt")
    tmp_sim, tmp_par = f"{sim}.tmp-{os.getpid()}", f"{par}.tmp-{os.getpid()}"
    try:
        write_table(tmp_sim, names, np.column_stack(columns))
        write_table(tmp_par, list(parameters), [[parameters[k] for k in parameters]])
        os.replace(tmp_par, par)
        os.replace(tmp_sim, sim)
    finally:
        for path in (tmp_sim, tmp_par):
            if os.path.exists(path):
                os.unlink(path)
    return sim, par


def write_or_exit(who, obs_dir, description, control_name, grid, runs, parameters):
    """The run's curves on the reference ``grid`` (:func:`on_grid`) written by :func:`write_grainlearning`.

    ``runs`` is {observed name: (the run's control values, its observed values)}. A script calls it as the
    last thing inside its results folder's ``with`` block: a failure is one line on stderr and exit 3,
    which removes the unfinished results folder too, so a sweep counts the run as failed.
    """
    try:
        observed = {name: on_grid(x, y, grid) for name, (x, y) in runs.items()}
        return write_grainlearning(obs_dir, description, control_name, grid, observed, parameters)
    except (ObservationError, OSError) as exc:
        print(f"{who}: cannot write the observations: {exc}", file=sys.stderr)
        sys.exit(3)
