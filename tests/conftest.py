"""Shared fixtures: the repository root on sys.path, and running yade scripts."""
import fcntl
import json
import os
import pathlib
import shutil
import subprocess
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)


def most_at_once(spans):
    """The most (start, end) intervals open at one time (an end before a start at the same instant)."""
    events = sorted([(a, 1) for a, _ in spans] + [(b, -1) for _, b in spans], key=lambda e: (e[0], e[1]))
    now = best = 0
    for _, step in events:
        now += step
        best = max(best, now)
    return best


def yade_available():
    return shutil.which("yade") is not None


# The tests that need YADE carry this marker (pyproject.toml). Without yade they are skipped, unless
# YADE_REQUIRED=1 (make test, which has just installed it): then a missing yade stops the session, so that
# a machine whose install failed cannot pass by skipping.
requires_yade = pytest.mark.yade


def run_yade(script, *args, env=None, cwd=None, timeout=600):
    """Run ``yade -n -x script args`` and return the CompletedProcess (text output)."""
    full_env = dict(os.environ)
    full_env.pop("YADE_BATCH", None)
    if env:
        full_env.update(env)
    return subprocess.run(["yade", "-n", "-x", os.path.join(ROOT, script), *args], capture_output=True,
                          text=True, env=full_env, cwd=cwd or ROOT, timeout=timeout)


def shared_dir(tmp_path_factory):
    """A folder that every worker of this test session sees (under pytest-xdist, the workers' common parent)."""
    base = tmp_path_factory.getbasetemp()
    root = base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base
    folder = root / "shared"
    folder.mkdir(exist_ok=True)
    return folder


def build_once(folder, build):
    """Make ``folder`` with ``build(folder)`` once per session, whichever worker asks first.

    The others wait on a file lock and reuse the result; a build that failed is
    not retried (each waiting test fails with its message).
    """
    lock, failed = folder.with_name(folder.name + ".lock"), folder.with_name(folder.name + ".failed")
    with open(lock, "w") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        if failed.exists():
            pytest.fail(f"the shared {folder.name} failed to build (in this or another worker):\n{failed.read_text()}")
        if not (folder / ".done").exists():
            folder.mkdir(exist_ok=True)
            try:
                build(folder)
            except BaseException as error:
                failed.write_text(f"{type(error).__name__}: {str(error)[-4000:]}")
                raise
            (folder / ".done").write_text("built\n")
    return folder


def _ok(out):
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]


def tool_on_smoke_bed(smoke, tool, *args):
    """Run ``tests/tools/<tool>`` under yade on the shared smoke bed; return its ``RESULT `` JSON line as a dict."""
    bed_file = next((smoke["root"] / "cache").glob("bed-smoke-*.yade.gz"))
    out = run_yade(f"{ROOT}/tests/tools/{tool}", f"bed_file={bed_file}", *args, timeout=300)
    assert out.returncode == 0, out.stdout[-1500:] + out.stderr[-1500:]
    return json.loads(next(line for line in out.stdout.splitlines() if line.startswith("RESULT "))[7:])


SMOKE_BED_ARGS = ("resolution=smoke", "seed=3")  # `make smoke-bed-fixture` settles the fixture with these
# The tests' resistance pushes go at the closed loop's screening rate (calibration/loop.py), not at the
# script's 1 mm/s: 20x fewer steps, and the loop test's "measured" push and baseline at the loop's own rate.
SMOKE_PUSH_ARGS = ("push_speed_m_s=0.02",)
# The smoke bed settled by `make smoke-bed-fixture` (README there): settling it takes ~8 min of one core.
SMOKE_BED_FIXTURE = pathlib.Path(ROOT) / "tests" / "fixtures" / "smoke_bed"


@pytest.fixture(scope="session")
def smoke(tmp_path_factory):
    """The smoke bed (seed 3), loaded from tests/fixtures/smoke_bed (or settled, if that is stale) and
    described once per session: ``bed/b`` under ``root``.

    Its cache is ``root/cache``; the runs on it load the bed from there, as repeated
    runs of the study do. Tests add their runs under ``root`` with names of their own.
    """
    def build(root):
        # the committed settled bed goes into the cache, where bed.py finds it by its key; if the key
        # has changed (other parameters or builder source), bed.py settles a bed itself
        (root / "cache").mkdir(exist_ok=True)
        for saved in SMOKE_BED_FIXTURE.glob("bed-smoke-*"):
            shutil.copy(saved, root / "cache")
        _ok(run_yade("yade_scripts/bed.py", *SMOKE_BED_ARGS, f"results_dir={root}", f"cache_dir={root / 'cache'}",
                     "run_name=b", timeout=1200))

    root = build_once(shared_dir(tmp_path_factory) / "smoke_bed", build)
    bed = json.loads((root / "bed" / "b" / "bed.json").read_text())
    return {"root": root, "bed": bed, "common": [*SMOKE_BED_ARGS, f"cache_dir={root / 'cache'}"]}


def _baseline_run(tmp_path_factory, smoke, name, script, *args):
    """A baseline run on the smoke bed, made once per session (its own lock, so that two baselines can
    run on two workers at once)."""
    def build(_):
        _ok(run_yade(script, *smoke["common"], f"results_dir={smoke['root']}", f"run_name={name}", *args,
                     timeout=900))

    build_once(shared_dir(tmp_path_factory) / f"smoke_{name}", build)
    return smoke


@pytest.fixture(scope="session")
def smoke_push(tmp_path_factory, smoke):
    """``smoke`` with its baseline resistance push ``resistance/r``: the middle sleeper to 3 mm."""
    return _baseline_run(tmp_path_factory, smoke, "r", "yade_scripts/resistance.py", *SMOKE_PUSH_ARGS,
                         "max_displacement_mm=3")


@pytest.fixture(scope="session")
def smoke_track(tmp_path_factory, smoke):
    """``smoke`` with its baseline track run ``track/t``: two Eq. 2 load cycles."""
    return _baseline_run(tmp_path_factory, smoke, "t", "yade_scripts/track.py", "cycles=2")


# The order in which the workers take the modules, longest first (pytest-xdist's loadscope gives each
# worker the next module when it is nearly done with its own). The smoke bed's module leads: it loads
# the committed bed and makes the baseline push and track runs that the switch modules compare with,
# while the other worker runs the specimen loop, which needs no bed.
FIRST_MODULES = ("test_bed_track.py", "test_loop.py", "test_loop_resistance.py", "test_resistance_switches.py",
                 "test_slurm.py", "test_specimen.py", "test_track_switches.py", "test_sweep.py", "test_absorbing.py")


def pytest_collection_modifyitems(config, items):
    # the mutation surveys (tests/tools/yade_mutations.py) run their files in the order they give, up to the
    # first failure: the files that name the mutated code first
    if os.environ.get("TESTS_IN_GIVEN_ORDER") != "1":
        order = {name: i for i, name in enumerate(FIRST_MODULES)}
        items.sort(key=lambda item: order.get(os.path.basename(str(item.fspath)), len(FIRST_MODULES)))
    if yade_available():
        return
    needing = [item for item in items if item.get_closest_marker("yade")]
    if needing and os.environ.get("YADE_REQUIRED") == "1":
        raise pytest.UsageError(f"yade is not on PATH but YADE_REQUIRED=1: {len(needing)} tests need it "
                                "(make test installs it with make deps; did that fail?)")
    for item in needing:
        item.add_marker(pytest.mark.skip(reason="yade is not installed (make test installs it)"))


@pytest.fixture(autouse=True)
def _in_a_folder_of_its_own(tmp_path_factory, monkeypatch):
    """Each test runs in an empty folder of its own, not in the checkout: a path that goes relative by
    mistake (a bug, or a mutant under `make mutation`) writes or removes there, and the test that reads
    the right place fails instead of the checkout being changed."""
    monkeypatch.chdir(tmp_path_factory.mktemp("cwd"))


@pytest.fixture
def saved_figures(monkeypatch):
    """The figures saved while the test runs, each {figure, path, savefig's keywords}, kept open: a test reads
    what a figure draws from its artists, not from pixels. Nothing is written."""
    from matplotlib.figure import Figure

    saved = []
    monkeypatch.setattr(Figure, "savefig", lambda self, path, **kw: saved.append({"figure": self, "path": path, **kw}))
    monkeypatch.setattr("matplotlib.pyplot.close", lambda *a: None)
    return saved


def only_figure(saved, path, size_in, dpi=120):
    """The one figure in ``saved`` (saved_figures), checked saved to ``path`` at ``dpi`` and ``size_in`` inches."""
    (s,) = saved
    assert s["path"] == path and s["dpi"] == dpi
    assert tuple(s["figure"].get_size_inches()) == pytest.approx(size_in)
    return s["figure"]
