"""One-line mutations of the YADE-side code and the decision points, each run against the tests that touch it.

A mutation tool such as mutmut cannot reach the yade scripts (they run under YADE's interpreter, in a
subprocess of the tests), so this list does by hand what it would do: each entry replaces one exact
piece of one file (it must occur exactly once), in a fresh clone of the repository's HEAD, and runs the
named tests there; the mutation is *killed* when they fail (pytest exit 1: a test failed, not an error of
collection or usage). The same tests are first run on the unmutated clone: a set that fails there counts
its mutations as invalid, not killed. A survivor is a test that lets a wrong answer land: strengthen the
test (or, if the mutation cannot change an outcome, record why it is equivalent).

    /usr/bin/python3 tests/tools/yade_mutations.py [--only NAME ...] [--out FILE]   (make mutation-yade)

Each mutation costs a clone and its tests (smoke resolution, seconds to ~2 min), and each set of tests a
baseline run; the whole list ~6 min on 2 cores. Not part of make test. docs/testing.md gives the score.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, ROOT)
from analysis.io import write_json  # noqa: E402 (the repository root, above)


@dataclass(frozen=True)
class Mutation:
    name: str
    path: str
    old: str
    new: str
    tests: tuple
    kind: str  # what a wrong answer of this kind would do


MUTATIONS = (
    Mutation("specimen-stress-sum", "yade_scripts/specimen.py", "stress = 0.5 * (f_top + f_bottom) / area / 1e6",
             "stress = (f_top + f_bottom) / area / 1e6",
             ("tests/test_specimen.py::test_the_stress_is_the_platens_contact_force_over_width_times_thickness",),
             "the scale of the specimen's stress (x2)"),
    Mutation("resistance-slice-factor", "yade_scripts/resistance.py",
             'per_sleeper = bed.SLEEPER_LENGTH_M / model["thickness_m"]',
             'per_sleeper = 2 * bed.SLEEPER_LENGTH_M / model["thickness_m"]',
             ("tests/test_bed_track.py::test_resistance_is_the_ballasts_push_back_on_the_sleeper_scaled_to_a_whole_sleeper",),
             "the scale of the resistance (x2)"),
    Mutation("guard-nan", "lib/runner.py",
             "bad = [k for k, v in row.items() if isinstance(v, float) and not math.isfinite(v)]", "bad = []",
             ("tests/test_runner_guards.py",), "a NaN passes into the results"),
    Mutation("guard-kinetic", "lib/runner.py", "if not math.isfinite(ek) or ek > kinetic_limit_J:",
             "if not math.isfinite(ek):", ("tests/test_runner_guards.py",), "an exploding run passes"),
    Mutation("guard-step", "lib/runner.py", "if math.isfinite(critical) and O.dt >= limit * critical:",
             "if math.isfinite(critical) and O.dt >= 2 * limit * critical:",
             ("tests/test_runner_guards.py", "tests/test_specimen.py::test_a_step_past_its_limit_is_stopped_during_the_run"),
             "an unstable step passes (the guard's bound doubled)"),
    Mutation("stepper-factor", "lib/runner.py", "_STEPPER_FACTOR = 1.41044", "_STEPPER_FACTOR = 1.0",
             ("tests/test_runner_guards.py",), "the re-estimated critical step off by sqrt 2"),
    Mutation("runfolder-failed-kept", "lib/results.py", "        if exc_type is not None:",
             "        if exc_type is None and False:", ("tests/test_results_folder.py",),
             "a failed run's folder renamed into place"),
    Mutation("loop-bic-margin", "calibration/loop.py", "candidate_bic < base_bic - residual.BIC_MARGIN",
             "candidate_bic < base_bic", ("tests/test_loop_stages.py",), "a stage kept on a better fit by less than the margin"),
    Mutation("sweep-literals", "lib/batch/sweep.py", '            if name != "description" and cell != "*":',
             '            if False:', ("tests/test_sweep.py",), "code in a table cell runs"),
    Mutation("sweep-spaces", "lib/batch/sweep.py", '        r.append(table_cell(results))',
             '        r.append(repr(results))',
             ("tests/test_sweep.py",), "a results path with spaces fails every row"),
    Mutation("bed-sidecar", "lib/bed.py", "            if missing:", "            if False:",
             ("tests/test_bed_track.py::test_an_unreadable_cached_bed_is_settled_anew_and_a_bed_that_does_not_settle_stops",),
             "an empty bed description crashes the run"),
    Mutation("bed-check-tilt", "analysis/bed_check.py", '"max_abs_tilt_deg": 0.5,', '"max_abs_tilt_deg": 50.0,',
             ("tests/test_bed_check.py",), "a tilted sleeper passes the bed's check"),
    Mutation("knob-friction", "lib/knobs.py", '        out["ballast_friction"] = ballast_friction',
             '        out["ballast_friction"] = out["ballast_friction"]',
             ("tests/test_grainlearning.py::test_the_ballast_friction_knob_replaces_the_calibrations_within_its_bounds",),
             "the calibration tool's friction never reaches the bed"),
    Mutation("observations-start", "lib/observations.py", "return frame[(frame[control] > 0) & ",
             "return frame[(frame[control] >= 0) & ",
             ("tests/test_grainlearning.py::test_reference_rows_keep_a_point_just_above_the_floor_and_drop_one_just_below",),
             "the unloaded start compared with the reference"),
    Mutation("posterior-ess", "calibration/grainlearning.py", "and ess >= MIN_EFFECTIVE_SAMPLES)}", ")}",
             ("tests/test_grainlearning.py::test_a_posterior_resting_on_one_sample_pins_nothing",),
             "a one-sample posterior called pinned"),
    Mutation("asphalt-offset-kept", "lib/asphalt_dynamic.py",
             "phys.unp = force_keeping_offset(geom.penetrationDepth, old_offset, kn_factor)", "phys.unp = old_offset",
             ("tests/test_asphalt_dynamic.py",), "the stiffened layer pushes ~100x harder than it settled"),
    Mutation("asphalt-lattice-safety", "lib/asphalt_dynamic.py", "LATTICE_STEP_SAFETY = 0.8", "LATTICE_STEP_SAFETY = 1.2",
             ("tests/test_asphalt_dynamic.py",), "the stiff lattice stepped past its stable limit"),
    Mutation("asphalt-interface", "lib/asphalt_dynamic.py", "kn_factor = stiffness_ratio(young * r_mine, partner.young * r_other, ratio)",
             "kn_factor = ratio", ("tests/test_asphalt_dynamic.py",), "the ballast-asphalt contacts ~100x too stiff"),
    Mutation("asphalt-boundary-baseline", "yade_scripts/track.py",
             'math.inf, bed_cal  # run_cal', "math.inf, asphalt_dynamic.run_calibration(bed_cal)  # run_cal",
             ("tests/test_track_switches.py::test_the_asphalt_at_its_dynamic_modulus_sets_the_step_and_the_bed_still_comes_back",),
             "the baseline's boundary at the dynamic modulus"),
    Mutation("cpm-bond-series", "lib/specimen.py", "phys.refLength = phys.E * (r1 / young1 + r2 / young2)",
             "phys.refLength = phys.refLength",
             ("tests/test_specimen.py::test_cpm_bonds_are_stress_free_springs_in_series_within_the_gap_cap",),
             "a Cpm bond to a stone as soft as mortar from centre to centre"),
    Mutation("cpm-film-ratio", "lib/specimen.py", "phys.epsCrackOnset *= film_strength_ratio",
             "phys.epsCrackOnset *= 1.0",
             ("tests/test_specimen.py::test_cpm_bonds_are_stress_free_springs_in_series_within_the_gap_cap",),
             "the stones' film bonds as strong in tension as the mortar's"),
    Mutation("cpm-gap-cap", "lib/specimen.py",
             "if kind is None or gap > (detection_factor - 1.0) * 2.0 * min(inter.geom.refR1, inter.geom.refR2):",
             "if kind is None:",
             ("tests/test_specimen.py::test_cpm_bonds_are_stress_free_springs_in_series_within_the_gap_cap",),
             "a mortar sphere bonded across a stone-sized gap"),
    Mutation("cpm-intact-count", "yade_scripts/specimen.py",
             'intact = spec.intact_cpm_bonds() if p["bond_law"] == "cpm" else intact_bonds()', "intact = intact_bonds()",
             ("tests/test_specimen.py::test_bonds_break_as_it_softens",), "the Cpm specimen's broken bonds not counted"),
)


def clone(dest, commit=None):
    """A fresh clone of the repository at ``commit`` (default HEAD)."""
    subprocess.run(["git", "clone", "-q", ROOT, dest], check=True)
    if commit:
        subprocess.run(["git", "checkout", "-q", commit], cwd=dest, check=True)


def apply(m, repo):
    path = os.path.join(repo, m.path)
    with open(path) as stream:
        text = stream.read()
    if text.count(m.old) != 1:
        raise SystemExit(f"mutation {m.name}: {m.path} holds {text.count(m.old)} copies of {m.old!r} (must be 1): "
                         f"the list is stale")
    with open(path, "w") as stream:
        stream.write(text.replace(m.old, m.new))


def _first_failure(output):
    """The first test pytest's short summary reports FAILED, or (a fixture or collection that failed: a
    yade run of the mutated code that stopped) ERROR, as "ERROR <id>"; None when it reports neither."""
    line = _first_failure_line(output)
    if line is None:
        return None
    word, rest = line.split(" ", 1)
    return ("ERROR " if word == "ERROR" else "") + rest.split(" - ", 1)[0].strip()


def _first_failure_line(output):
    for line in output.splitlines():
        if line.startswith(("FAILED ", "ERROR ")):
            return line
    return None


def timed_out_inside(output):
    """Did the first failure come from a subprocess's own timeout inside a test (a yade run given
    ``timeout=`` by run_yade)? On a loaded machine that is the machine, not the mutation: undecided."""
    line = _first_failure_line(output)
    return line is not None and "TimeoutExpired" in line


# Tests that fail on a mutation whatever the mutated code then does, deselected in every survey run: the check
# that this file's pieces are in the code exactly once (a blind mutation of the same line fails it).
NOT_A_CATCH = ("tests/test_layout.py::test_the_yade_side_mutation_list_matches_the_code",)


def basetemp_for(repo):
    """pytest's temporary root for the tests run in the clone ``repo``: a sibling of it, in the clone's own
    temporary folder. Not inside ``repo``: the tests that hand the report a results folder outside the
    repository (their tmp_path) would then hand it one inside, and fail on the unmutated code."""
    return os.path.join(os.path.dirname(os.path.abspath(repo)), "pytest-tmp")


def _pytest(repo, tests, timeout_s):
    """pytest's exit code (1: a test failed; None: still running after ``timeout_s``, or failed first on a
    subprocess timeout of its own), seconds, its last line and the first test that failed. A timeout is not
    counted as a kill: on a busy machine it says nothing about the mutation.

    Each run has its own ``--basetemp`` (:func:`basetemp_for`): pytest sessions side by side would otherwise
    share (and prune) one numbered temporary root. The files run in the order given
    (``TESTS_IN_GIVEN_ORDER``: conftest.py leaves its longest-first module order to make test's workers), and
    the tests in :data:`NOT_A_CATCH` are deselected.
    """
    start = time.time()
    try:
        out = subprocess.run([sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider",
                              "--basetemp", basetemp_for(repo),
                              *(a for t in NOT_A_CATCH for a in ("--deselect", t)), *tests],
                             cwd=repo, capture_output=True, text=True, timeout=timeout_s,
                             env=dict(os.environ, YADE_REQUIRED="1", TESTS_IN_GIVEN_ORDER="1"))
    except subprocess.TimeoutExpired:
        return None, round(time.time() - start, 1), f"timeout after {timeout_s} s", None
    seconds, failed = round(time.time() - start, 1), _first_failure(out.stdout)
    tail = (out.stdout + out.stderr).strip().splitlines()[-1:] or [""]
    if out.returncode == 1 and timed_out_inside(out.stdout):
        return None, seconds, f"a test's own subprocess timed out: {tail[0]}", failed
    return out.returncode, seconds, tail[0], failed


def baseline(tests, timeout_s=1800, commit=None):
    """Do ``tests`` pass on an unmutated clone? (exit code, seconds, pytest's last line)"""
    with tempfile.TemporaryDirectory(prefix="mutation-baseline-") as tmp:
        repo = os.path.join(tmp, "repo")
        clone(repo, commit)
        return _pytest(repo, tests, timeout_s)[:3]


def run(m, timeout_s=1800, commit=None):
    """Run one mutation in a fresh clone; returns a record (killed: a test failed, pytest exit 1)."""
    with tempfile.TemporaryDirectory(prefix=f"mutation-{m.name}-") as tmp:
        repo = os.path.join(tmp, "repo")
        clone(repo, commit)
        apply(m, repo)
        code, seconds, last, failed = _pytest(repo, m.tests, timeout_s)
        return {"name": m.name, "path": m.path, "kind": m.kind, "killed": code == 1, "timeout": code is None,
                "pytest_exit": code, "seconds": seconds, "last_line": last, "first_failure": failed}


def _record(m, r):
    """The verdict line printed for a mutation's record."""
    if r.get("invalid"):
        return f"INVALID  {m.name:26s} ({r.get('why', 'its tests fail unmutated')})"
    if not r["tests"]:
        return f"SURVIVED {m.name:26s} (no test touches {m.path})"
    verdict = "TIMEOUT " if r["timeout"] else "killed  " if r["killed"] else "SURVIVED"
    by = f"  by {r['first_failure']}" if r.get("first_failure") else ""
    return f"{verdict} {m.name:26s} {r['seconds']:7.1f} s  {m.kind}{by}"


def survey(mutations, only=None, out=None, check_baseline=True, timeout_s=1800, jobs=1):
    """Run ``mutations`` (those named in ``only``, default all); print and optionally write the records.

    Returns the exit status: 0 when every mutation was valid and killed. A mutation that no test touches
    survives without a run (``tests`` empty: running pytest on nothing would run the whole suite).
    ``check_baseline=False`` skips the unmutated runs (when the whole suite is known to pass at HEAD: its
    ``make test``); the records say so. ``jobs`` mutations run side by side, each in its own clone (one
    per core: the YADE tests are single-threaded). ``out`` is rewritten whole after each mutation, with
    ``complete`` false until the last, so a survey stopped early keeps the verdicts it reached.
    """
    # every clone at the commit the survey started on, whatever is committed while it runs
    head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True, text=True,
                          check=True).stdout.strip()
    if jobs < 1:
        raise SystemExit(f"jobs must be at least 1 (got {jobs})")
    chosen = [m for m in mutations if only is None or m.name in only]
    unknown = set(only or ()) - {m.name for m in mutations}
    if unknown:
        raise SystemExit(f"unknown mutation(s): {', '.join(sorted(unknown))}")
    passing = {}
    for tests in dict.fromkeys(m.tests for m in chosen if m.tests):
        if not check_baseline:
            passing[tests] = True
            continue
        code, seconds, last = baseline(tests, timeout_s, commit=head)
        passing[tests] = code == 0
        print(f"{'baseline' if code == 0 else 'BASELINE FAILS'} {' '.join(tests)} ({seconds:.1f} s: {last})", flush=True)

    def one(m):
        base = {"name": m.name, "path": m.path, "kind": m.kind}
        if not m.tests:
            return dict(base, killed=False, tests=[])
        if not passing[m.tests]:
            return dict(base, killed=False, invalid=True)
        try:
            r = run(m, timeout_s, commit=head)
        except SystemExit as stale:   # its text is no longer in its file exactly once
            return dict(base, killed=False, invalid=True, why=str(stale))
        r["tests"] = list(m.tests)
        return r

    records = [None] * len(chosen)
    lock = threading.Lock()

    def payload(complete):
        done = [r for r in records if r is not None]
        # a timeout decides nothing (rerun it on a quiet machine), like an invalid mutation
        valid = [r for r in done if not r.get("invalid") and not r.get("timeout")]
        killed = sum(r["killed"] for r in valid)
        return {"killed": killed, "valid": len(valid), "total": len(done), "listed": len(chosen),
                "complete": complete, "baseline_checked": check_baseline, "head": head, "jobs": jobs,
                "mutations": done}

    def task(i):
        r = one(chosen[i])
        with lock:
            records[i] = r
            print(_record(chosen[i], r), flush=True)
            if out:
                write_json(out, payload(complete=False))

    with ThreadPoolExecutor(max_workers=jobs) as pool:
        for f in [pool.submit(task, i) for i in range(len(chosen))]:
            f.result()
    final = payload(complete=True)
    print(f"{final['killed']} of {final['valid']} mutations killed "
          f"({100.0 * final['killed'] / max(1, final['valid']):.0f} %); "
          f"{final['total'] - final['valid']} invalid or timed out")
    if out:
        write_json(out, final)
    return 0 if final["killed"] == final["valid"] == final["total"] else 1


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", nargs="*", default=None, help="mutation names (default: all)")
    parser.add_argument("--out", default=None, help="write the records as JSON here")
    args = parser.parse_args(argv)
    return survey(MUTATIONS, args.only, args.out)


if __name__ == "__main__":
    sys.exit(main())
