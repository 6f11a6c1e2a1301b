"""How `make study` schedules its steps, checked with a stand-in interpreter (no yade, seconds).

The Makefile's PY is replaced by a script that logs each sweep (experiment, --jobs, start and end
time), sleeps a moment and exits with a chosen status; `python -c` (the wall-time record) goes to the
real interpreter. What is checked is the Makefile's own logic: thickness and speed run side by side on
half the slots each, alone they get all the slots, and a failed sweep fails `make study`.
"""
import json
import os
import subprocess
import sys
import textwrap

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

FAKE_PY = textwrap.dedent("""\
    #!{python}
    import json, os, sys, time
    args = sys.argv[1:]
    if args[:1] == ["-c"]:
        os.execv({python!r}, [{python!r}] + args)
    log = os.environ["FAKE_PY_LOG"]
    if args[:2] == ["-m", "lib.sweep"]:
        experiment = args[args.index("--experiment") + 1]
        record = {{"experiment": experiment, "jobs": int(args[args.index("--jobs") + 1]), "start": time.time()}}
        time.sleep(1.5)
        record["end"] = time.time()
        with open(log, "a") as stream:
            stream.write(json.dumps(record) + "\\n")
        sys.exit(1 if experiment == os.environ.get("FAKE_PY_FAIL") else 0)
    sys.exit(0)  # the analysis steps: nothing to summarise here
    """)


def study(tmp_path, targets, jobs=2, fail=""):
    fake = tmp_path / "python3"
    fake.write_text(FAKE_PY.format(python=sys.executable))
    fake.chmod(0o755)
    log = tmp_path / "sweeps.jsonl"
    env = dict(os.environ, FAKE_PY_LOG=str(log), FAKE_PY_FAIL=fail)
    out = subprocess.run(["make", "--no-print-directory", "-C", ROOT, "study", f"PY={fake}", f"JOBS={jobs}",
                          f"RESULTS={tmp_path / 'results'}", f"STUDY_TARGETS={targets}", "FRESH_BEDS=1"],
                         capture_output=True, text=True, env=env, timeout=120)
    sweeps = {}
    if log.exists():
        for line in log.read_text().splitlines():
            record = json.loads(line)
            sweeps[record["experiment"]] = record
    return out, sweeps


@pytest.fixture(autouse=True)
def _results_folder(tmp_path):
    (tmp_path / "results").mkdir()


def test_thickness_and_speed_run_side_by_side_on_half_the_slots(tmp_path):
    out, sweeps = study(tmp_path, "thickness speed report")
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-2000:]
    thickness, speed = sweeps["thickness"], sweeps["speed"]
    assert thickness["jobs"] == 1 and speed["jobs"] == 1
    assert thickness["start"] < speed["end"] and speed["start"] < thickness["end"], "the two sweeps overlap in time"
    record = json.loads((tmp_path / "results" / "study_wall_time.json").read_text())
    assert record["side_by_side"] == ["thickness", "speed"]
    assert record["targets"] == "thickness speed report"


def test_the_slots_are_split_and_none_is_lost(tmp_path):
    _, sweeps = study(tmp_path, "speed thickness", jobs=3)
    assert sorted([sweeps["thickness"]["jobs"], sweeps["speed"]["jobs"]]) == [1, 2]


def test_a_sweep_alone_gets_all_the_slots_and_one_slot_is_not_split(tmp_path):
    out, sweeps = study(tmp_path, "speed")
    assert out.returncode == 0 and sweeps["speed"]["jobs"] == 2
    out, sweeps = study(tmp_path, "thickness speed", jobs=1)
    assert out.returncode == 0
    assert sweeps["thickness"]["jobs"] == 1 and sweeps["speed"]["jobs"] == 1
    assert sweeps["thickness"]["end"] <= sweeps["speed"]["start"] or sweeps["speed"]["end"] <= sweeps["thickness"]["start"], \
        "on one slot the sweeps run one after the other"
    assert json.loads((tmp_path / "results" / "study_wall_time.json").read_text())["side_by_side"] == []


def test_a_failed_sweep_fails_the_study_and_its_partner_still_finishes(tmp_path):
    out, sweeps = study(tmp_path, "thickness speed report", fail="thickness")
    assert out.returncode != 0
    assert "end" in sweeps["speed"], "the speed sweep ran to its end"
    assert not (tmp_path / "results" / "study_wall_time.json").exists(), "a failed study writes no wall-time record"
