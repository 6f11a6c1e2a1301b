"""Result folders: one per run, written whole or not at all.

``results/<experiment>/<run>/`` holds series.csv, params.json, summary.json and
figures. Everything is first written into a hidden sibling folder, which is
renamed into place only when complete; a run that fails leaves nothing.
"""
import os
import platform
import shutil
import subprocess
import time

from analysis import io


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


class RunFolder:
    """A results folder under construction; :meth:`commit` moves it into place."""

    def __init__(self, results_dir, experiment, run_name):
        base = results_dir if os.path.isabs(results_dir) else os.path.join(repo_root(), results_dir)
        self.parent = os.path.join(base, experiment)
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
