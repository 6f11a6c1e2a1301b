"""The sweep's SLURM engine, against a real single-node SLURM started here (munged, slurmctld, slurmd on localhost).

The fixture installs Debian's slurm-wlm and munge if they are missing and we are
root (else the cluster tests are skipped), writes a minimal slurm.conf in a
temporary folder, starts the three daemons as children of this process and stops
them at teardown. The first tests need neither SLURM nor yade.
"""
import json
import os
import re
import shutil
import socket
import subprocess
import sys
import tempfile
import time

import pytest

from conftest import ROOT, requires_yade
from lib.batch import slurm, sweep

DAEMONS = ("munged", "slurmctld", "slurmd")
CLIENTS = ("sbatch", "squeue", "scontrol", "scancel", "sinfo")
SPECIMEN_KEYS = ("peak_stress_MPa", "strain_at_peak", "steps", "n_fine", "n_coarse", "bonds_initial",
                 "secant_modulus_at_half_peak_MPa", "r2_pre_peak", "r2_post_peak")

# A stand-in for yade (``yade -j N -n -x SCRIPT name=value ...``): writes a result folder holding what it was given.
FAKE_YADE = r'''import json, os, sys
args = sys.argv[1:]
threads = int(args[args.index("-j") + 1])
words = dict(w.split("=", 1) for w in args[args.index("-x") + 2:])
if words.get("fail") == "1":
    print("fake yade: asked to fail", file=sys.stderr)
    sys.exit(2)
folder = os.path.join(eval(words["results_dir"]), "fake", eval(words["run_name"]))
os.makedirs(folder, exist_ok=True)
json.dump({"threads": threads, "omp": os.environ.get("OMP_NUM_THREADS"), "words": words},
          open(os.path.join(folder, "summary.json"), "w"))
print("fake yade done")
'''


# ---------------------------------------------------------------- without SLURM

def test_array_spec_compacts_runs():
    assert slurm.array_spec([0, 1, 2]) == "0-2"
    assert slurm.array_spec([5, 0, 2, 3, 9, 1]) == "0-3,5,9"
    assert slurm.array_spec([4]) == "4"
    with pytest.raises(ValueError):
        slurm.array_spec([])


def test_row_words_pass_cells_as_name_value():
    header = ["description", "seed", "load", "n", "!OMP_NUM_THREADS", "results_dir"]
    row = ["v80", "3", "'loads/a b.txt'", "*", "2", "'/r'"]
    assert slurm.row_words(header, row) == ["seed=3", "load='loads/a b.txt'", "results_dir='/r'", "run_name='v80'"]
    assert slurm.row_threads(header, row) == 2
    assert slurm.row_threads(["description"], ["a"]) == 1
    assert slurm.row_words(["description", "run_name"], ["a", "'x'"]) == ["run_name='x'"]


def test_row_words_refuse_what_name_value_cannot_carry():
    with pytest.raises(SystemExit, match="not a Python literal"):
        slurm.row_words(["description", "resolution"], ["a", "smoke"])
    with pytest.raises(SystemExit, match="!COUNT"):
        slurm.row_words(["description", "!COUNT"], ["a", "2"])
    with pytest.raises(SystemExit, match="positive integer"):
        slurm.row_threads(["description", "!OMP_NUM_THREADS"], ["a", "0"])


def test_sbatch_args_from_env_then_command_line():
    env = {"SWEEP_SBATCH_ARGS": "--partition=short --account='my proj'"}
    assert slurm.sbatch_args("--time=01:00:00 --partition=long", env) == [
        "--partition=short", "--account=my proj", "--time=01:00:00", "--partition=long"]
    assert slurm.sbatch_args(None, {}) == []


def test_batch_script_runs_the_row_of_its_array_index(tmp_path):
    """The generated script under bash, with ``echo`` as yade: the right row, quoted words, the per-row log."""
    tasks = [(0, "first", ["seed=1", "run_name='first'"]), (3, "odd name", ["load='a b.txt'", "run_name='odd name'"])]
    path = tmp_path / "job.sbatch"
    path.write_text(slurm.batch_script(tasks, "/repo/script.py", str(tmp_path), yade="echo", threads=2))
    env = dict(os.environ, SLURM_ARRAY_TASK_ID="3", SLURM_ARRAY_JOB_ID="7")
    out = subprocess.run(["bash", str(path)], env=env, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    log = (tmp_path / "odd name.log").read_text()
    assert "-j 2 -n -x /repo/script.py load='a b.txt' run_name='odd name'" in log
    assert "OMP_NUM_THREADS=2" in log and "exit status 0" in log
    env["SLURM_ARRAY_TASK_ID"] = "1"
    assert subprocess.run(["bash", str(path)], env=env, capture_output=True).returncode == 97


def test_repeats_resolved_before_rows_are_picked():
    body = sweep.resolve_repeats(["description", "seed"], [["a", "1"], ["b", "="], ["c", "="]])
    assert body == [["a", "1"], ["b", "1"], ["c", "1"]]
    with pytest.raises(SystemExit, match="first row"):
        sweep.resolve_repeats(["description", "seed"], [["a", "="]])


def test_a_row_is_done_only_with_a_valid_summary_and_its_own_parameters(tmp_path):
    """The check both engines use before skipping (``--rows missing``) and after a run."""
    header = ["description", "seed", "sizes", "resolution", "results_dir"]

    def folder(name, summary, params=None):
        path = tmp_path / "exp" / name
        path.mkdir(parents=True)
        if summary is not None:
            (path / "summary.json").write_text(summary)
        if params is not None:
            (path / "params.json").write_text(json.dumps({"parameters": params}))

    good = {"seed": 1, "sizes": [1, 2], "resolution": "smoke", "results_dir": "/elsewhere"}
    folder("ok", '{"peak": 1}', good)
    folder("nosummary", None, good)
    folder("broken", '{"peak": ', good)
    folder("other", '{"peak": 1}', dict(good, resolution="default"))
    folder("noparams", '{"peak": 1}')
    row = ["?", "1", "(1,2)", "'smoke'", repr(str(tmp_path))]
    problems = {name: sweep.row_problem(str(tmp_path), "exp", header, [name] + row[1:], compare_params=True)
                for name in ("ok", "nosummary", "broken", "other", "noparams", "absent")}
    assert problems["ok"] is None and problems["noparams"] is None
    assert problems["nosummary"] == problems["absent"] == "no summary.json"
    assert "does not parse" in problems["broken"]
    assert "resolution" in problems["other"]
    # after a run only the summary counts
    assert sweep.row_problem(str(tmp_path), "exp", header, ["other"] + row[1:]) is None


def test_command_line_options_reach_the_runner(monkeypatch):
    seen = {}
    monkeypatch.setattr(sweep, "run", lambda *a, **kw: seen.update(args=a, **kw) or [])
    monkeypatch.setenv("SWEEP_SBATCH_ARGS", "--account=a")
    sweep.main(["t.table", "s.py", "--experiment", "x", "--engine", "slurm", "--sbatch-args", "--partition=p",
                "seed=1", "--array-limit", "3"])
    assert seen["engine"] == "slurm" and seen["rows"] is None and seen["array_limit"] == 3
    assert list(seen["sbatch_args"]) == ["--account=a", "--partition=p"] and seen["args"][5] == ["seed=1"]
    seen.clear()
    sweep.main(["t.table", "s.py", "--experiment", "x"])
    assert seen["engine"] == "local" and seen["sbatch_args"] == () and seen["rows"] is None


def test_slurm_engine_refuses_a_table_it_cannot_pass_before_touching_results(tmp_path):
    table = tmp_path / "t.table"
    table.write_text("description resolution\na smoke\n")
    (tmp_path / "r" / "exp" / "a").mkdir(parents=True)
    (tmp_path / "r" / "exp" / "a" / "summary.json").write_text("{}")
    with pytest.raises(SystemExit, match="not a Python literal"):
        sweep.run(str(table), "s.py", "exp", str(tmp_path / "r"), engine="slurm", rows="all")
    assert (tmp_path / "r" / "exp" / "a" / "summary.json").exists()


# ---------------------------------------------------------------- a real single-node SLURM

def _which(tool):
    return shutil.which(tool) or next((p for p in (f"/usr/sbin/{tool}", f"/usr/bin/{tool}") if os.path.exists(p)), None)


def _ensure_installed():
    missing = [t for t in DAEMONS + CLIENTS if not _which(t)]
    if not missing:
        return
    if os.geteuid() != 0:
        pytest.skip(f"SLURM is not installed ({', '.join(missing)} missing) and we are not root to "
                    "apt-get install slurm-wlm munge")
    if not shutil.which("apt-get"):
        pytest.skip("SLURM is not installed and there is no apt-get to install slurm-wlm munge")
    env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
    install = ["apt-get", "install", "-y", "-qq", "--no-install-recommends", "slurm-wlm", "munge"]
    out = subprocess.run(install, capture_output=True, text=True, env=env)
    if out.returncode != 0:  # perhaps stale package lists
        subprocess.run(["apt-get", "update", "-qq"], capture_output=True, env=env)
        out = subprocess.run(install, capture_output=True, text=True, env=env)
    missing = [t for t in DAEMONS + CLIENTS if not _which(t)]
    if out.returncode != 0 or missing:
        pytest.skip(f"could not install slurm-wlm and munge with apt-get (exit {out.returncode}): "
                    f"{(out.stderr or out.stdout)[-500:]}")


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _node_line():
    """This machine's CPUs, topology and memory as slurmd sees them, for NodeName=localhost."""
    out = subprocess.run([_which("slurmd"), "-C"], capture_output=True, text=True)
    first = out.stdout.splitlines()[0] if out.returncode == 0 and out.stdout else ""
    if first.startswith("NodeName=") and "CPUs=" in first and "RealMemory=" in first:
        return re.sub(r"^NodeName=\S+", "NodeName=localhost", first.strip())
    with open("/proc/meminfo") as stream:
        mem_mb = int(stream.readline().split()[1]) // 1024
    return f"NodeName=localhost CPUs={os.cpu_count()} RealMemory={mem_mb}"


def _tail(path, n=1500):
    return open(path, errors="replace").read()[-n:] if os.path.exists(path) else "(none)"


class LocalSlurm:
    """munged, slurmctld and slurmd on localhost, all files in one temporary folder."""

    def __init__(self):
        # Not under pytest's tmp root: munged wants its socket folder reachable (x) by everybody.
        self.dir = tempfile.mkdtemp(prefix="sweep-slurm-")
        os.chmod(self.dir, 0o755)
        self.procs = []
        d = self.dir
        for sub in ("munge", "state", "spool"):
            os.makedirs(os.path.join(d, sub), mode=0o755)
        os.chmod(os.path.join(d, "munge"), 0o755)
        key = os.path.join(d, "munge", "munge.key")
        with open(os.open(key, os.O_WRONLY | os.O_CREAT, 0o600), "wb") as stream:
            stream.write(os.urandom(1024))
        self.socket = os.path.join(d, "munge", "munge.socket")
        self.conf = os.path.join(d, "slurm.conf")
        with open(self.conf, "w") as stream:
            stream.write("\n".join([
                "ClusterName=sweeptest",
                "SlurmctldHost=localhost",
                f"SlurmctldPort={_free_port()}",
                f"SlurmdPort={_free_port()}",
                "SlurmUser=root",
                "SlurmdUser=root",
                "AuthType=auth/munge",
                "CredType=cred/munge",
                f"AuthInfo=socket={self.socket}",
                f"StateSaveLocation={d}/state",
                f"SlurmdSpoolDir={d}/spool",
                f"SlurmctldPidFile={d}/slurmctld.pid",
                f"SlurmdPidFile={d}/slurmd.pid",
                f"SlurmctldLogFile={d}/slurmctld.log",
                f"SlurmdLogFile={d}/slurmd.log",
                "ProctrackType=proctrack/linuxproc",
                "TaskPlugin=task/none",
                "SelectType=select/cons_tres",
                "SelectTypeParameters=CR_Core",
                "JobAcctGatherType=jobacct_gather/none",
                "AccountingStorageType=accounting_storage/none",
                "JobCompType=jobcomp/none",
                "MpiDefault=none",
                "MailProg=/bin/true",
                "ReturnToService=2",
                "InactiveLimit=0",
                "MinJobAge=300",
                "KillWait=5",
                "SlurmctldTimeout=30",
                "SlurmdTimeout=30",
                _node_line() + " State=UNKNOWN",
                "PartitionName=debug Nodes=localhost Default=YES MaxTime=INFINITE State=UP",
                ""]))
        self.env = {k: v for k, v in os.environ.items() if not k.startswith(("SLURM_", "SWEEP_"))}
        self.env.pop("YADE_BATCH", None)
        self.env["SLURM_CONF"] = self.conf

    def _start(self, name, *args):
        out = open(os.path.join(self.dir, f"{name}.out"), "w")
        self.procs.append((name, subprocess.Popen([_which(name), *args], stdout=out, stderr=subprocess.STDOUT,
                                                  env=self.env, cwd=self.dir)))

    def start(self, timeout=60):
        d = self.dir
        self._start("munged", "--foreground", f"--key-file={d}/munge/munge.key", f"--socket={self.socket}",
                    f"--pid-file={d}/munge/munged.pid", f"--log-file={d}/munge/munged.log",
                    f"--seed-file={d}/munge/munged.seed")
        self._wait(lambda: os.path.exists(self.socket), 15, "munged did not create its socket")
        self._start("slurmctld", "-D", "-f", self.conf)
        self._start("slurmd", "-D", "-f", self.conf, "-N", "localhost")
        self._wait(self.idle, timeout, "the node did not come up idle in sinfo")

    def idle(self):
        out = subprocess.run(["sinfo", "-h", "-N", "-n", "localhost", "-o", "%t"], capture_output=True, text=True,
                             env=self.env)
        return out.returncode == 0 and out.stdout.strip() == "idle"

    def _wait(self, ready, timeout, message):
        end = time.time() + timeout
        while time.time() < end:
            if ready():
                return
            dead = [(n, p.returncode) for n, p in self.procs if p.poll() is not None]
            if dead:
                break
            time.sleep(0.5)
        logs = "\n".join(f"--- {name}:\n{_tail(os.path.join(self.dir, name + '.out'))}" for name in DAEMONS)
        dead = [(n, p.returncode) for n, p in self.procs if p.poll() is not None]
        raise RuntimeError(f"{message} (exited: {dead or 'none'})\n{logs}")

    def stop(self):
        if any(n == "slurmctld" and p.poll() is None for n, p in self.procs):
            subprocess.run(["scancel", "--user", str(os.getuid())], env=self.env, capture_output=True, timeout=30)
            end = time.time() + 20
            while time.time() < end:
                out = subprocess.run(["squeue", "-h"], env=self.env, capture_output=True, text=True, timeout=30)
                if out.returncode != 0 or not out.stdout.strip():
                    break
                time.sleep(0.5)
        for name, proc in reversed(self.procs):
            if proc.poll() is None:
                proc.terminate()
                try:
                    proc.wait(15)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait(5)
        self.procs = []
        shutil.rmtree(self.dir, ignore_errors=True)


@pytest.fixture(scope="module")
def cluster():
    _ensure_installed()
    local = LocalSlurm()
    try:
        local.start()
    except BaseException as exc:
        local.stop()
        if isinstance(exc, RuntimeError):
            pytest.fail(f"the single-node SLURM did not start: {exc}", pytrace=False)
        raise
    try:
        yield local
    finally:
        local.stop()


def sweep_cmd(cluster, table, script, experiment, results, *extra, timeout=300):
    cmd = [sys.executable, "-m", "lib.batch.sweep", str(table), script, "--experiment", experiment,
           "--results", str(results), *extra]
    out = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, env=cluster.env, timeout=timeout)
    return out


def _summary(results, experiment, run):
    return json.loads((results / experiment / run / "summary.json").read_text())


def test_thread_column_gives_one_array_per_thread_count(cluster, tmp_path):
    """With a stand-in yade: rows of 1 and 2 threads go into two arrays, each task with its OMP_NUM_THREADS."""
    fake = tmp_path / "fake_yade.py"
    fake.write_text(FAKE_YADE)
    table = tmp_path / "t.table"
    table.write_text("description !OMP_NUM_THREADS x\none 1 1\ntwo 2 'b'\nthree = 3\n")
    results = tmp_path / "results"
    out = sweep_cmd(cluster, table, "yade_scripts/specimen.py", "fake", results, "--engine", "slurm",
                    "--poll", "0.5", "--yade", f"{sys.executable} {fake}", "--array-limit", "1")
    assert out.returncode == 0, out.stdout + out.stderr
    assert "with 1 task(s) (--array=0)" in out.stdout and "with 2 task(s) (--array=1-2)" in out.stdout
    got = {run: _summary(results, "fake", run) for run in ("one", "two", "three")}
    assert [(got[r]["threads"], got[r]["omp"]) for r in ("one", "two", "three")] == [(1, "1"), (2, "2"), (2, "2")]
    assert got["two"]["words"]["x"] == "'b'" and got["three"]["words"]["x"] == "3"
    assert "--cpus-per-task=2" in out.stdout and "--array=1-2%1 " in out.stdout
    assert (results / "fake" / "logs" / "three.log").read_text().count("exit status 0") == 1


SMOKE = ("resolution='smoke'",)


@requires_yade
def test_slurm_array_gives_the_local_engine_results(cluster, tmp_path):
    table = tmp_path / "seeds.table"
    table.write_text("description seed\nseed1 1\nseed2 2\n")
    local = sweep_cmd(cluster, table, "yade_scripts/specimen.py", "specimen", tmp_path / "local", *SMOKE)
    assert local.returncode == 0, local.stdout + local.stderr
    array = sweep_cmd(cluster, table, "yade_scripts/specimen.py", "specimen", tmp_path / "slurm", *SMOKE,
                      "--engine", "slurm", "--poll", "1")
    assert array.returncode == 0, array.stdout + array.stderr
    assert "--array=0-1" in array.stdout and "2 task(s)" in array.stdout
    for run in ("seed1", "seed2"):
        a, b = _summary(tmp_path / "local", "specimen", run), _summary(tmp_path / "slurm", "specimen", run)
        for key in SPECIMEN_KEYS:
            assert a[key] == b[key], (run, key)
        assert b["run"] == run and b["seed"] == int(run[-1])
        log = (tmp_path / "slurm" / "specimen" / "logs" / f"{run}.log").read_text()
        assert "exit status 0" in log and "specimen: peak" in log


@requires_yade
def test_failed_row_is_named_and_a_rerun_submits_only_it(cluster, tmp_path):
    table = tmp_path / "fail.table"
    table.write_text("description seed strain_rate\ngood 3 1.0\nbad 3 -1\n")
    results = tmp_path / "results"
    args = (table, "yade_scripts/specimen.py", "specimen", results, *SMOKE, "--engine", "slurm", "--poll", "1")
    first = sweep_cmd(cluster, *args)
    assert first.returncode != 0
    assert "--array=0-1" in first.stdout
    assert "row 'bad' FAILED" in first.stderr and "bad parameter" in first.stderr and "strain_rate" in first.stderr
    assert re.search(r"SLURM job \d+_1: FAILED, exit code 2:0", first.stderr)  # the job state is reported
    assert first.stderr.strip().endswith("1 row(s) failed: bad")
    summary = results / "specimen" / "good" / "summary.json"
    assert summary.exists() and not (results / "specimen" / "bad").exists()
    stamp = summary.stat().st_mtime_ns

    again = sweep_cmd(cluster, *args)
    assert again.returncode != 0
    assert "--array=1 " in again.stdout and "with 1 task(s)" in again.stdout
    assert "skipped: good" in again.stdout
    assert again.stderr.strip().endswith("1 row(s) failed: bad")
    assert summary.stat().st_mtime_ns == stamp  # not rerun

    # the local engine shares the check: with --rows missing it too runs only the bad row
    local = sweep_cmd(cluster, table, "yade_scripts/specimen.py", "specimen", results, *SMOKE, "--rows", "missing")
    assert local.returncode != 0 and "skipped: good" in local.stdout
    assert local.stderr.strip().endswith("1 row(s) failed: bad") and summary.stat().st_mtime_ns == stamp
