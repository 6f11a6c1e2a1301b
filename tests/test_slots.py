"""make study's pool of model slots (lib/batch/slots.py): the bound, the waiting order, and what a crash leaves.

Plain Python (no yade): the holders are `python3 -m lib.batch.slots LABEL -- COMMAND` processes, the way a
yade run holds its slot from its start to its end.
"""
import os
import signal
import subprocess
import sys
import time

import pytest
from conftest import ROOT, most_at_once

from lib.batch import slots

# a holder: writes "<label> <start> <end>" (wall clock, s) after holding its slot for hold_s
HOLDER = ("import sys, time; t0 = time.time(); time.sleep(float(sys.argv[2])); "
          "open(sys.argv[1], 'a').write(f'{sys.argv[3]} {t0} {time.time()}\\n')")


def holder(pool, n, log, label, hold_s=0.4, priority=None, grace_s=None):
    env = dict(os.environ, STUDY_SLOTS=f"{pool}:{n}")
    if priority is not None:
        env["STUDY_SLOT_PRIORITY"] = str(priority)
    if grace_s is not None:
        env["STUDY_SLOT_GRACE_S"] = str(grace_s)
    return subprocess.Popen([sys.executable, "-m", "lib.batch.slots", label, "--", sys.executable, "-c", HOLDER,
                             str(log), str(hold_s), label], cwd=ROOT, env=env, stderr=subprocess.PIPE, text=True)


def intervals(log):
    rows = [line.split() for line in log.read_text().splitlines()]
    return {label: (float(a), float(b)) for label, a, b in rows}


GRACE = 2.0


def wait_for_tickets(pool, count, timeout_s=30):
    deadline = time.time() + timeout_s
    while len(os.listdir(pool / "waiting")) < count and time.time() < deadline:
        time.sleep(0.05)
    assert len(os.listdir(pool / "waiting")) == count


@pytest.mark.parametrize("spec, word", [("nocolon", "DIR:N"), ("/tmp/x:0", ">= 1"), ("/tmp/x:two", "integer"),
                                         (":2", "DIR:N")])
def test_a_malformed_pool_is_refused_naming_the_variable(spec, word):
    with pytest.raises(slots.SlotError, match="STUDY_SLOTS") as info:
        slots.parse_pool(spec)
    assert word in str(info.value)


def test_a_malformed_priority_or_grace_is_refused_naming_the_variable(tmp_path):
    with pytest.raises(slots.SlotError, match="STUDY_SLOT_PRIORITY"):
        slots.hold("x", environ={"STUDY_SLOTS": f"{tmp_path}:1", "STUDY_SLOT_PRIORITY": "high"})
    with pytest.raises(slots.SlotError, match="STUDY_SLOT_PRIORITY"):  # a ticket name holds no sign
        slots.hold("x", environ={"STUDY_SLOTS": f"{tmp_path}:1", "STUDY_SLOT_PRIORITY": "-1"})
    with pytest.raises(slots.SlotError, match="STUDY_SLOT_GRACE_S"):
        slots.hold("x", environ={"STUDY_SLOTS": f"{tmp_path}:1", "STUDY_SLOT_GRACE_S": "soon"})


def test_without_a_pool_a_run_goes_at_once():
    start = time.time()
    assert slots.hold("x", environ={}) is None
    assert time.time() - start < 0.1


def test_no_more_runs_than_slots_step_at_once_and_the_slots_are_used(tmp_path):
    pool, log = tmp_path / "pool", tmp_path / "log"
    procs = [holder(pool, 2, log, f"run{i}") for i in range(5)]
    for p in procs:
        assert p.wait(timeout=60) == 0, p.stderr.read()
    spans = intervals(log)
    assert len(spans) == 5
    assert most_at_once(spans.values()) == 2
    assert not os.listdir(pool / "waiting"), "every ticket is removed once its run has a slot"


def test_a_free_slot_goes_to_the_lowest_priority_number_not_to_the_first_come(tmp_path):
    pool, log = tmp_path / "pool", tmp_path / "log"
    held = slots.acquire(str(pool), 1, label="test", stream=None, timeout_s=10)  # the only slot
    try:
        late = holder(pool, 1, log, "speed", hold_s=0.1, priority=3, grace_s=0.5)
        wait_for_tickets(pool, 1)
        urgent = holder(pool, 1, log, "resistance", hold_s=0.1, priority=0, grace_s=0.5)
        wait_for_tickets(pool, 2)  # both runs wait in line
    finally:
        held[0].close()
    assert late.wait(timeout=30) == 0 and urgent.wait(timeout=30) == 0
    spans = intervals(log)
    assert spans["resistance"][1] <= spans["speed"][0], "the priority-0 run went first, though it came second"


def test_a_killed_holder_frees_its_slot_and_a_dead_waiters_ticket_is_skipped(tmp_path):
    pool = tmp_path / "pool"
    env = dict(os.environ, STUDY_SLOTS=f"{pool}:1")
    proc = subprocess.Popen([sys.executable, "-m", "lib.batch.slots", "crash", "--", sys.executable, "-c",
                             "print('holding', flush=True); import time; time.sleep(60)"],
                            cwd=ROOT, env=env, stdout=subprocess.PIPE, text=True, start_new_session=True)
    assert proc.stdout.readline().strip() == "holding"
    with pytest.raises(TimeoutError):
        slots.acquire(str(pool), 1, label="test", stream=None, timeout_s=0.5)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=10)
    # a ticket left by a process that is gone, first in line
    gone = subprocess.Popen([sys.executable, "-c", "pass"])
    gone.wait()
    (pool / "waiting" / f"0000-{0:020d}-{gone.pid}").touch()
    # and one whose pid now belongs to a process that started after the ticket was written
    later = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:
        reused = pool / "waiting" / f"0000-{time.time_ns() - 60 * 10**9:020d}-{later.pid}"
        reused.touch()
        held = slots.acquire(str(pool), 1, label="test", stream=None, timeout_s=10)
        held[0].close()
    finally:
        later.kill()
        later.wait()
    assert not (pool / "waiting" / f"0000-{0:020d}-{gone.pid}").exists() and not reused.exists()



def test_a_slot_freed_by_an_urgent_run_waits_for_its_successor_not_for_the_lesser_waiter(tmp_path):
    pool, log = tmp_path / "pool", tmp_path / "log"
    held = slots.acquire(str(pool), 1, priority=0, label="resistance", stream=None, timeout_s=10)
    lesser = holder(pool, 1, log, "speed", hold_s=0.1, priority=3, grace_s=GRACE)
    wait_for_tickets(pool, 1)
    held[0].close()  # the resistance run ends ...
    time.sleep(0.8)  # ... and its loop's first run reaches the pool a moment later
    successor = holder(pool, 1, log, "loop", hold_s=0.1, priority=0, grace_s=GRACE)
    assert successor.wait(timeout=30) == 0 and lesser.wait(timeout=60) == 0
    spans = intervals(log)
    assert spans["loop"][1] <= spans["speed"][0], "the chain's next run took the slot, not the waiting speed row"
    # the loop run was urgent too: the speed row waited the grace after it, then took the slot
    assert GRACE - 0.3 <= spans["speed"][0] - spans["loop"][1] <= GRACE + 3.0


def test_without_a_successor_the_lesser_waiter_takes_the_slot_after_the_grace(tmp_path):
    pool, log = tmp_path / "pool", tmp_path / "log"
    held = slots.acquire(str(pool), 1, priority=0, label="resistance", stream=None, timeout_s=10)
    lesser = holder(pool, 1, log, "speed", hold_s=0.1, priority=3, grace_s=GRACE)
    wait_for_tickets(pool, 1)
    held[0].close()
    released = time.time()
    assert lesser.wait(timeout=60) == 0
    assert GRACE - 0.3 <= intervals(log)["speed"][0] - released <= GRACE + 3.0
