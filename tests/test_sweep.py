"""The sweep runner: every row's result is checked, since yade-batch exits 0 when a job fails."""
import os
import subprocess
import sys

import pytest

from conftest import ROOT, requires_yade
from lib import sweep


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
def test_a_failing_row_fails_the_sweep_and_is_named(tmp_path):
    table = tmp_path / "two.table"
    table.write_text("description dt_safety\ngood 0.7\nboom 40\n")
    out = subprocess.run([sys.executable, "-m", "lib.sweep", str(table), "yade_scripts/specimen.py",
                          "--experiment", "specimen", "--results", str(tmp_path / "results"), "resolution='smoke'"],
                         capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert out.returncode != 0
    assert "boom" in out.stderr and "FAILED" in out.stderr
    assert "'good'" not in out.stderr.split("row(s) failed")[-1]
    assert os.path.exists(tmp_path / "results" / "specimen" / "good" / "summary.json")
    assert not os.path.exists(tmp_path / "results" / "specimen" / "boom")
