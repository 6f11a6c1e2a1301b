"""The benchmark's arithmetic (no yade): the scheduling bound of a parallel sweep and the drift-cancelling speedup."""
import subprocess
import sys

import pytest

from conftest import ROOT
from lib.batch import bench


def test_best_makespan_is_the_optimal_schedule_of_single_thread_rows():
    # three rows on two slots: the longest alone, the two others together
    assert bench.best_makespan_s([72.0, 98.0, 110.0], 2) == pytest.approx(170.0)
    # equal rows: no two-slot schedule of three beats two rows' time
    assert bench.best_makespan_s([100.0, 100.0, 100.0], 2) == pytest.approx(200.0)
    # a partition exists that the greedy longest-first schedule misses (8+7 | 6+5+4 -> 15 | 15)
    assert bench.best_makespan_s([8, 7, 6, 5, 4], 2) == pytest.approx(15.0)
    assert bench.best_makespan_s([3.0, 1.0], 1) == pytest.approx(4.0)
    assert bench.best_makespan_s([5.0], 4) == pytest.approx(5.0)
    # the speedup bound of the thickness rows measured on 2026-12-17
    rows = [72.0, 98.0, 110.0]
    assert sum(rows) / bench.best_makespan_s(rows, 2) < 1.7


@pytest.mark.parametrize("bad", [([], 2), ([1.0, -1.0], 2), ([1.0, float("nan")], 2), ([1.0], 0)])
def test_best_makespan_rejects_bad_input(bad):
    with pytest.raises(ValueError, match="best_makespan_s"):
        bench.best_makespan_s(*bad)


def test_serial_parallel_parallel_serial_cancels_a_linear_drift_in_machine_speed():
    # a true speedup of 1.6, measured while each pass takes 10 % longer than the one before
    serial_work, parallel_work, slowdown = 300.0, 300.0 / 1.6, 0.10
    factor = [1.0 + slowdown * k for k in range(4)]  # passes: serial, parallel, parallel, serial
    serial = [serial_work * factor[0], serial_work * factor[3]]
    parallel = [parallel_work * factor[1], parallel_work * factor[2]]
    figures = bench.drift_cancelling_speedup(serial, parallel)
    assert figures["speedup"] == pytest.approx(1.6, rel=1e-12)
    assert figures["machine_speed_change"] == pytest.approx(0.3)
    # one serial and one parallel pass, one after the other, would have read 1.6 / 1.1
    assert serial[0] / parallel[0] == pytest.approx(1.6 / 1.1)
    with pytest.raises(ValueError, match="drift_cancelling_speedup"):
        bench.drift_cancelling_speedup([1.0], [1.0, 1.0])


def test_unknown_bench_part_stops_before_any_run():
    out = subprocess.run([sys.executable, "-m", "lib.batch.bench", "--parts", "specimen,thickness_swep"],
                         capture_output=True, text=True, cwd=ROOT, timeout=60)
    assert out.returncode == 2
    assert "thickness_swep" in out.stderr and "known:" in out.stderr
