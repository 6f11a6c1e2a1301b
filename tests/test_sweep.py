"""The sweep runner: every row's result is checked, since yade-batch exits 0 when a job fails."""
import json
import os
import subprocess
import sys

import pytest

from conftest import ROOT, requires_yade
from lib.batch import sweep


def test_table_reader_checks_shape(tmp_path):
    table = tmp_path / "t.table"
    table.write_text("# comment\ndescription seed\na 1\nb 2 3\n")
    with pytest.raises(SystemExit, match="row 2 has 3 cells"):
        sweep.read_table(str(table))
    table.write_text("seed\n1\n")
    with pytest.raises(SystemExit, match="description"):
        sweep.read_table(str(table))


def test_extra_columns_replace_or_append():
    header, body = sweep.with_extra(["description", "seed"], [["a", "1"], ["b", "2"]], ["seed=5", "resolution='smoke'"])
    assert header == ["description", "seed", "resolution"]
    assert body == [["a", "5", "'smoke'"], ["b", "5", "'smoke'"]]


@requires_yade
def test_a_failing_row_fails_the_sweep_and_is_named_under_a_path_with_a_space(tmp_path):
    # the results under a path with a space: yade-batch splits table cells on whitespace and passes the
    # table's path to its jobs unquoted, which once failed every row (issue 27)
    results = tmp_path / "my results"
    table = tmp_path / "two.table"
    table.write_text("description dt_safety\ngood 0.7\nboom 40\n")
    out = subprocess.run([sys.executable, "-m", "lib.batch.sweep", str(table), "yade_scripts/specimen.py",
                          "--experiment", "specimen", "--results", str(results), "resolution='smoke'"],
                         capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert out.returncode != 0
    assert "boom" in out.stderr and "FAILED" in out.stderr
    assert "'good'" not in out.stderr.split("row(s) failed")[-1]
    assert os.path.exists(results / "specimen" / "good" / "summary.json")
    params = json.loads((results / "specimen" / "good" / "params.json").read_text())
    assert params["parameters"]["results_dir"] == str(results)
    assert not os.path.exists(results / "specimen" / "boom")


def test_a_cell_that_is_not_a_literal_is_refused_before_any_run(tmp_path):
    # YADE's readParamsFromTable evaluates cells: this one would create the file under the local engine
    table = tmp_path / "t.table"
    pwned = tmp_path / "pwned"
    table.write_text(f"description seed\nx __import__('os').system('touch\\x20{pwned}')or-1\n")
    with pytest.raises(SystemExit, match="column 'seed' value .* is not a Python literal"):
        sweep.run(str(table), "yade_scripts/specimen.py", "specimen", str(tmp_path / "results"))
    assert not pwned.exists() and not (tmp_path / "results").exists()
    for cell in ("1", "'text'", "(1,2)", "*", "-3.5e-2"):  # just inside: literals and the default
        sweep.check_literals(["description", "seed"], [["x", cell]])
    assert sweep.table_cell("/a b\tc") == "'/a\\x20b\\tc'"


def test_two_rows_of_one_description_are_refused_before_any_run(tmp_path):
    # both rows would write results/<experiment>/d: one result lost, rc 0 (issue 27)
    table = tmp_path / "t.table"
    table.write_text("description seed\nd 1\ne 2\nd 3\n")
    with pytest.raises(SystemExit, match="rows 1 and 3 have the same description 'd'"):
        sweep.read_table(str(table))
    table.write_text("description seed\nd 1\ne 2\n")  # just inside: every description once
    assert sweep.read_table(str(table))[1] == [["d", "1"], ["e", "2"]]
    for bad in ("../x", ".hidden"):
        table.write_text(f"description seed\n{bad} 1\n")
        with pytest.raises(SystemExit, match="plain folder name"):
            sweep.read_table(str(table))


_FAKE_BATCH = """#!/bin/sh
# stands in for yade-batch: one job that would outlive the sweep if the sweep left it running
sleep 300 &
echo $! > {pids}
wait
"""


def test_a_terminated_sweep_ends_its_batch_and_jobs_and_leaves_no_table(tmp_path):
    import signal
    import time

    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    pids = tmp_path / "job.pid"
    fake = bin_dir / "yade-batch"
    fake.write_text(_FAKE_BATCH.format(pids=pids))
    fake.chmod(0o755)
    table = tmp_path / "t.table"
    table.write_text("description seed\na 1\n")
    env = dict(os.environ, PATH=f"{bin_dir}{os.pathsep}{os.environ['PATH']}")
    sweep_proc = subprocess.Popen([sys.executable, "-m", "lib.batch.sweep", str(table), "yade_scripts/specimen.py",
                                   "--experiment", "specimen", "--results", str(tmp_path / "results")],
                                  cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120  # generous: on a loaded machine the stand-in may take a while to start its job
    while not (pids.exists() and pids.read_text().strip()) and time.time() < deadline:
        time.sleep(0.1)
    job = int(pids.read_text())
    os.kill(job, 0)  # the job runs
    sweep_proc.send_signal(signal.SIGTERM)
    _, err = sweep_proc.communicate(timeout=60)
    assert sweep_proc.returncode != 0 and "terminated" in err, err
    deadline = time.time() + 30
    while time.time() < deadline:
        try:
            os.kill(job, 0)
        except ProcessLookupError:
            break
        time.sleep(0.1)
    else:
        pytest.fail(f"the job {job} outlived its sweep")
    logs = tmp_path / "results" / "specimen" / "logs"
    assert not list(logs.glob("*.table")), "the sweep's temporary table is removed"
