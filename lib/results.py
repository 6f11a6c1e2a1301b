"""Result folders: one per run, written whole or not at all.

``results/<experiment>/<run>/`` holds series.csv, params.json, summary.json and
figures (their names: analysis/layout.py). Everything is first written into a hidden sibling folder, which is
renamed into place only when complete; a run that fails leaves nothing.
"""
import os
import platform
import shutil
import subprocess
import time

from analysis import io, layout


def repo_root():
    return os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def yade_version():
    try:
        import yade.config

        return str(yade.config.version)
    except Exception:  # pragma: no cover - only outside yade
        return "unknown"


def source_revision(root=None):
    """The repository's commit and whether tracked files differ from it: {"commit": sha or None, "modified": bool or None}.

    None where it cannot be told (no git, not a checkout): a copy of the package without its history.
    """
    root = root or repo_root()
    try:
        top, commit = subprocess.run(["git", "-C", root, "rev-parse", "--show-toplevel", "HEAD"], capture_output=True,
                                     text=True, timeout=10, check=True).stdout.splitlines()
        if os.path.realpath(top) != os.path.realpath(root):  # the package copied into another repository
            return {"commit": None, "modified": None}
        status = subprocess.run(["git", "-C", root, "status", "--porcelain", "--untracked-files=no"],
                                capture_output=True, text=True, timeout=10, check=True).stdout
    except (OSError, subprocess.SubprocessError, ValueError):
        return {"commit": None, "modified": None}
    return {"commit": commit, "modified": bool(status.strip())}


def provenance():
    """What a reader needs to rerun: the code's commit, YADE and Python versions, host, date."""
    return {
        **source_revision(),
        "yade_version": yade_version(),
        "python": platform.python_version(),
        "host": platform.node(),
        "date_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }


def _results_base(results_dir):
    """``results_dir`` as an absolute path (relative ones from the repository root)."""
    return results_dir if os.path.isabs(results_dir) else os.path.join(repo_root(), results_dir)


class OutputError(ValueError):
    """The run's output folder cannot be made or written; the message names the parameter and the path."""


def _pid_alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's live process
        return True
    return True


def remove_stale(parent, run_name):
    """Remove ``.tmp-<run_name>-<pid>`` and ``.old-<pid>`` folders of processes that are gone; return them.

    A run killed hard (SIGKILL, a machine shut down) cannot clean its hidden folder; the next run of
    the same name does, and says so (a live process's folder is left alone).
    """
    removed = []
    if not os.path.isdir(parent):
        return removed
    prefixes = (f".tmp-{run_name}-", f"{run_name}.old-")
    for entry in os.listdir(parent):
        prefix = next((q for q in prefixes if entry.startswith(q)), None)
        pid = entry[len(prefix):] if prefix else ""
        if pid.isdigit() and int(pid) != os.getpid() and not _pid_alive(int(pid)):
            shutil.rmtree(os.path.join(parent, entry), ignore_errors=True)
            removed.append(entry)
    return removed


def check_output(results_dir, experiment, run_name):
    """Check, before any simulation, that the run can write ``<results_dir>/<experiment>/<run_name>``.

    ``run_name`` must be one plain folder name (no path separator, not hidden, not ``.``/``..``),
    so that the run stays inside its experiment's folder; a file is written and removed in the
    experiment's folder, or, if there is none yet, the nearest existing folder must be writable (nothing
    is made before the run). Stale hidden folders of dead runs of the same name are removed
    (:func:`remove_stale`). Raises :class:`OutputError`; returns the final folder's path.
    """
    name = str(run_name)
    if not name or name != name.strip() or os.sep in name or "/" in name or name.startswith("."):
        raise OutputError(f"run_name: must be one folder name (no '/', not starting with '.'), got {name!r}")
    base = _results_base(results_dir)
    parent = os.path.join(base, experiment)
    if os.path.exists(base) and not os.path.isdir(base):
        raise OutputError(f"results_dir: {base} is not a folder")
    if os.path.isdir(parent):
        try:  # a file written and removed: what the run will do at its end
            probe = os.path.join(parent, f".probe-{os.getpid()}")
            with open(probe, "w") as stream:
                stream.write("")
            os.unlink(probe)
        except OSError as exc:
            raise OutputError(f"results_dir: cannot write in {parent}: {exc.strerror or exc}") from None
    else:  # nothing is made before the run: the nearest folder that exists must let it be made
        ancestor = parent
        while not os.path.exists(ancestor):
            ancestor = os.path.dirname(ancestor)
        if not os.path.isdir(ancestor) or not os.access(ancestor, os.W_OK | os.X_OK):
            raise OutputError(f"results_dir: cannot make {parent}: {ancestor} is not a writable folder")
    for entry in remove_stale(parent, name):
        print(f"results: removed {os.path.join(parent, entry)}, left by a run that died", flush=True)
    return os.path.join(parent, name)


class RunFolder:
    """A results folder under construction; :meth:`commit` moves it into place."""

    def __init__(self, results_dir, experiment, run_name):
        self.parent = os.path.join(_results_base(results_dir), experiment)
        self.final = os.path.join(self.parent, run_name)
        self.path = os.path.join(self.parent, f".tmp-{run_name}-{os.getpid()}")

    def __enter__(self):
        os.makedirs(self.path, exist_ok=True)
        return self

    def file(self, name):
        return os.path.join(self.path, name)

    def write_json(self, name, data):
        io.write_json(self.file(name), data)

    def write_csv(self, name, frame):
        io.write_csv(self.file(name), frame)

    def write_params(self, data):
        """The run's parameters and provenance: ``params.json``."""
        self.write_json(layout.PARAMS_FILE, data)

    def write_summary(self, data):
        """The run's figures: ``summary.json`` (what lib/batch/sweep reads to call a row done)."""
        self.write_json(layout.SUMMARY_FILE, data)

    def write_series(self, frame):
        """The run's time series: ``series.csv``."""
        self.write_csv(layout.SERIES_FILE, frame)

    def __exit__(self, exc_type, exc, tb):
        if exc_type is not None:
            shutil.rmtree(self.path, ignore_errors=True)
            return False
        old = None
        if os.path.exists(self.final):
            old = self.final + f".old-{os.getpid()}"
            os.replace(self.final, old)
        os.replace(self.path, self.final)
        if old:
            shutil.rmtree(old, ignore_errors=True)
        return False
