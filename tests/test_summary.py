"""Aggregation of repeated runs."""
import math

import pytest

from analysis.summary import aggregate


def test_mean_sd_and_missing_runs():
    runs = [{"peak": 4.0, "r2": 0.5}, {"peak": 6.0, "r2": float("nan")}, {"peak": 5.0, "r2": 0.7}]
    out = aggregate(runs, ["peak", "r2"])
    assert out["peak"] == pytest.approx(5.0) and out["peak_sd"] == pytest.approx(1.0) and out["peak_n"] == 3
    assert out["r2"] == pytest.approx(0.6) and out["r2_n"] == 2
    assert math.isnan(out["r2_runs"][1])


def _aggregate_cli(folder, *runs):
    import subprocess
    import sys

    from conftest import ROOT

    return subprocess.run([sys.executable, "-m", "analysis", "aggregate", str(folder), "--runs", *runs,
                           "--keys", "peak", "r2", "--out", str(folder / "summary.json"), "--json"],
                          capture_output=True, text=True, cwd=ROOT)


def test_cli_names_the_run_that_lacks_a_key_and_prints_strict_json(tmp_path):
    import json

    for run, summary in {"seed1": {"peak": 4.0, "r2": 0.5}, "seed2": {"peak": 6.0}}.items():
        (tmp_path / run).mkdir()
        (tmp_path / run / "summary.json").write_text(json.dumps(summary))
    out = _aggregate_cli(tmp_path, "seed1", "seed2")
    assert out.returncode == 2 and "no key r2" in out.stderr and "seed2" in out.stderr, out.stderr
    assert not (tmp_path / "summary.json").exists()
    (tmp_path / "seed2" / "summary.json").write_text(json.dumps({"peak": 6.0, "r2": 0.7}))
    out = _aggregate_cli(tmp_path, "seed1", "seed2")
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout, parse_constant=pytest.fail)  # one value per key: sd of 2 is finite; n fine
    assert result["peak"] == pytest.approx(5.0)
    out = _aggregate_cli(tmp_path, "seed1")
    result = json.loads(out.stdout, parse_constant=pytest.fail)  # a single run's sd is NaN: printed as null
    assert result["peak_sd"] is None
