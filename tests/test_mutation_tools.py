"""The mutation surveys' own machinery (tests/tools/yade_mutations.py, blind_survey.py): which tests a rule
picks, what counts as a kill, how verdicts are counted and written. A survey that miscounts would report a
score the suite did not earn; none of this needs YADE."""
import json
import os
import subprocess
import sys

import pytest

from conftest import ROOT

sys.path.insert(0, os.path.join(ROOT, "tests", "tools"))
import blind_survey  # noqa: E402 (tests/tools)
import yade_mutations  # noqa: E402


def _write(root, path, text):
    full = os.path.join(root, path)
    os.makedirs(os.path.dirname(full), exist_ok=True)
    with open(full, "w") as stream:
        stream.write(text)


# --- which tests a rule picks ---------------------------------------------------------------------

@pytest.mark.parametrize("text, named", [
    ("from lib import runner\n", True),
    ("from lib import bed, runner, results\n", True),
    ("import lib.runner\n", True),
    ("open('lib/runner.py')\n", True),
    ("from lib import runners\n", False),      # another module whose name starts the same
    ("import lib.runner_tools\n", False),
    ("from lib import bed\n", False),
])
def test_a_lib_module_is_named_by_its_path_its_dotted_name_or_a_from_import(text, named):
    assert bool(blind_survey._names_of("lib/runner.py").search(text)) is named


@pytest.mark.parametrize("text, named", [
    ('run_script("track.py", x)\n', True),
    ("yade_scripts/track.py\n", True),
    ('run_script("track_plot.py")\n', False),
    ("# the track is loaded\n", False),
])
def test_a_script_is_named_by_its_path_or_its_quoted_file_name(text, named):
    assert bool(blind_survey._names_of("yade_scripts/track.py").search(text)) is named


def test_a_subpackages_module_is_named_by_its_package_too():
    pattern = blind_survey._names_of("analysis/residual/selection.py")
    assert pattern.search("from analysis import residual\n")
    assert pattern.search("analysis.residual.fit(x)\n")
    assert pattern.search("from analysis import catalogue, residual\n")
    assert not pattern.search("analysis.residuals\n")
    assert not pattern.search("from analysis import residuals\n")
    # a module of a top-level package is not named by its package alone
    assert not blind_survey._names_of("analysis/track.py").search("import analysis\n")


def test_the_scripts_importing_a_lib_module_are_read_from_their_import_lines(tmp_path):
    root = str(tmp_path)
    _write(root, "yade_scripts/a.py", "import os\nfrom lib import bed, runner\n")
    _write(root, "yade_scripts/b.py", "import lib.runner\n")
    _write(root, "yade_scripts/c.py", "from lib import runners\n")
    _write(root, "yade_scripts/d.py", "# from lib import runner (a comment)\nx = 'from lib import runner'\n")
    _write(root, "yade_scripts/e.txt", "from lib import runner\n")
    assert blind_survey.scripts_importing("lib/runner.py", root) == ["yade_scripts/a.py", "yade_scripts/b.py"]
    assert blind_survey.scripts_importing("lib/bed.py", root) == ["yade_scripts/a.py"]


def _git(root, *args):
    subprocess.run(["git", "-c", "user.name=t", "-c", "user.email=t@t", *args], cwd=root, check=True,
                   capture_output=True)


def test_the_tests_touching_a_module_name_it_first_then_reach_it_through_a_script_and_are_committed(tmp_path):
    root = str(tmp_path)
    _write(root, "lib/__init__.py", "")
    _write(root, "lib/runner.py", "")
    _write(root, "yade_scripts/track.py", "from lib import runner\n")
    _write(root, "tests/test_a_track.py", 'run("track.py")\n')         # through the script, first by name
    _write(root, "tests/test_z_runner.py", "from lib import runner\n")  # names the module, last by name
    _write(root, "tests/test_m_other.py", "from lib import bed\n")
    _write(root, "tests/helper_runner.py", "from lib import runner\n")  # not a test file
    _git(root, "init", "-q")
    _git(root, "add", "-A")
    _git(root, "commit", "-qm", "x")
    _write(root, "tests/test_b_untracked.py", "from lib import runner\n")  # not in the clone a survey runs
    assert blind_survey.tests_touching("lib/runner.py", root) == ("tests/test_z_runner.py", "tests/test_a_track.py")
    # a script's own tests: only those naming it (nothing reaches a script through another)
    assert blind_survey.tests_touching("yade_scripts/track.py", root) == ("tests/test_a_track.py",)


def test_a_list_entry_without_a_field_is_refused_naming_the_entry_and_the_field(tmp_path):
    path = tmp_path / "list.json"
    path.write_text(json.dumps([{"name": "m1", "path": "lib/runner.py", "old": "a", "new": "b"}]))
    with pytest.raises(SystemExit, match=r"list\.json: entry m1 lacks kind"):
        blind_survey.load(str(path))
    path.write_text(json.dumps([{"path": "lib/runner.py", "kind": "k"}]))
    with pytest.raises(SystemExit, match=r"entry \? lacks name, new, old"):
        blind_survey.load(str(path))


def test_the_committed_blind_list_loads_and_every_entry_has_tests():
    mutations = blind_survey.load()
    assert len(mutations) == len({m.name for m in mutations}) > 0
    assert all(m.tests for m in mutations), [m.name for m in mutations if not m.tests]


# --- applying one mutation, and what counts as a kill ----------------------------------------------

def test_a_mutation_is_applied_once_and_a_stale_or_doubled_piece_is_refused(tmp_path):
    _write(str(tmp_path), "lib/x.py", "a = 1\nb = 2\n")
    m = yade_mutations.Mutation("m", "lib/x.py", "b = 2", "b = 3", ("t",), "k")
    yade_mutations.apply(m, str(tmp_path))
    assert (tmp_path / "lib" / "x.py").read_text() == "a = 1\nb = 3\n"
    with pytest.raises(SystemExit, match=r"holds 0 copies of 'b = 2' \(must be 1\)"):
        yade_mutations.apply(m, str(tmp_path))
    _write(str(tmp_path), "lib/x.py", "b = 2\nb = 2\n")
    with pytest.raises(SystemExit, match="holds 2 copies"):
        yade_mutations.apply(m, str(tmp_path))
    assert (tmp_path / "lib" / "x.py").read_text() == "b = 2\nb = 2\n"   # nothing written on a refusal


def test_the_first_failure_is_read_from_pytests_short_summary():
    out = ("..F\n=== short test summary info ===\n"
           "FAILED tests/test_a.py::test_one[1-True] - assert 1 == 2 - and more\n"
           "FAILED tests/test_b.py::test_two - x\n1 failed, 2 passed in 0.1s\n")
    assert yade_mutations._first_failure(out) == "tests/test_a.py::test_one[1-True]"
    # a fixture that failed (the mutated script's run stopped): an error, named as one
    assert yade_mutations._first_failure("ERROR tests/test_a.py::test_x - Fail\n1 error\n") == "ERROR tests/test_a.py::test_x"
    assert yade_mutations._first_failure("") is None


def test_a_failing_test_is_exit_1_with_its_id_and_a_test_still_running_is_a_timeout(tmp_path):
    repo = str(tmp_path / "repo")
    _write(repo, "tests/test_t.py", "import os, time\n\ndef test_ok(tmp_path):\n"
                                    "    assert os.environ['TESTS_IN_GIVEN_ORDER'] == '1'\n\n"
                                    "def test_bad():\n    assert 1 == 2\n\n"
                                    "def test_slow():\n    time.sleep(30)\n")
    code, seconds, last, failed = yade_mutations._pytest(repo, ["tests/test_t.py::test_ok",
                                                                "tests/test_t.py::test_bad"], 60)
    assert (code, failed) == (1, "tests/test_t.py::test_bad") and "1 failed, 1 passed" in last
    # its own temporary root, beside the clone, not in it (a test's tmp_path is outside the repository)
    assert os.path.isdir(tmp_path / "pytest-tmp" / "test_ok0") and not os.path.exists(os.path.join(repo, "pytest-tmp"))
    code, _, last, failed = yade_mutations._pytest(repo, ["tests/test_t.py::test_ok"], 60)
    assert (code, failed) == (0, None)
    code, seconds, last, failed = yade_mutations._pytest(repo, ["tests/test_t.py::test_slow"], 2)
    assert code is None and failed is None and last == "timeout after 2 s" and 2 <= seconds < 30
    code, _, _, _ = yade_mutations._pytest(repo, ["tests/test_none.py"], 60)   # a usage error is not a kill
    assert code not in (0, 1)
    # a test whose own subprocess timed out (run_yade's timeout= on a loaded machine): undecided, not a kill
    _write(repo, "tests/test_sub.py", "import subprocess, sys\n\ndef test_run():\n"
                                      "    subprocess.run([sys.executable, '-c', 'import time; time.sleep(30)'], timeout=1)\n")
    code, _, last, failed = yade_mutations._pytest(repo, ["tests/test_sub.py"], 60)
    assert code is None and failed == "tests/test_sub.py::test_run" and last.startswith("a test's own subprocess timed out")


# --- counting and writing the verdicts --------------------------------------------------------------

def _fake_runs(monkeypatch, verdicts, seen=None):
    """run() answers from ``verdicts`` {name: exit code, None (timeout) or 'stale'}; baseline() passes
    unless a test set holds 'broken'."""
    def run(m, timeout_s, commit=None):
        if seen is not None:
            seen.append(m.name)
        code = verdicts[m.name]
        if code == "stale":
            raise SystemExit(f"mutation {m.name}: stale")
        return {"name": m.name, "path": m.path, "kind": m.kind, "killed": code == 1, "timeout": code is None,
                "pytest_exit": code, "seconds": 1.0, "last_line": "", "first_failure": "t::x" if code == 1 else None}

    monkeypatch.setattr(yade_mutations, "run", run)
    monkeypatch.setattr(yade_mutations, "baseline",
                        lambda tests, timeout_s, commit=None: (1 if "broken" in tests else 0, 0.1, ""))


def _m(name, tests=("t",)):
    return yade_mutations.Mutation(name, "lib/x.py", "a", "b", tests, "k")


def test_a_survey_counts_kills_over_the_valid_and_sets_timeouts_and_stale_entries_apart(tmp_path, monkeypatch,
                                                                                         capsys):
    _fake_runs(monkeypatch, {"k1": 1, "k2": 1, "s1": 0, "t1": None, "st": "stale"})
    out = tmp_path / "s.json"
    mutations = [_m("k1"), _m("k2"), _m("s1"), _m("t1"), _m("st"), _m("none", tests=()), _m("bad", ("broken",))]
    assert yade_mutations.survey(mutations, out=str(out), jobs=2) == 1
    d = json.loads(out.read_text())
    # valid: k1, k2, s1 and the untouched one (a survivor); timeout, stale and broken-baseline set apart
    assert (d["killed"], d["valid"], d["total"], d["listed"], d["complete"]) == (2, 4, 7, 7, True)
    assert [r["name"] for r in d["mutations"]] == ["k1", "k2", "s1", "t1", "st", "none", "bad"]
    byname = {r["name"]: r for r in d["mutations"]}
    assert byname["st"]["invalid"] and "stale" in byname["st"]["why"] and byname["bad"]["invalid"]
    assert byname["none"] == {"name": "none", "path": "lib/x.py", "kind": "k", "killed": False, "tests": []}
    assert byname["k1"]["tests"] == ["t"] and d["baseline_checked"] is True and d["jobs"] == 2
    printed = capsys.readouterr().out
    assert "2 of 4 mutations killed (50 %); 3 invalid or timed out" in printed
    assert "SURVIVED none" in printed and "TIMEOUT  t1" in printed and "killed   k1" in printed
    assert "by t::x" in printed


def test_a_survey_passes_only_when_every_mutation_is_valid_and_killed(monkeypatch):
    _fake_runs(monkeypatch, {"k1": 1, "k2": 1, "t1": None})
    assert yade_mutations.survey([_m("k1"), _m("k2")]) == 0
    assert yade_mutations.survey([_m("k1"), _m("t1")]) == 1        # a timeout is not a pass


def test_a_survey_writes_its_records_whole_after_each_mutation(tmp_path, monkeypatch):
    out = tmp_path / "s.json"
    snapshots = []

    def seen_hook(name):
        snapshots.append(json.loads(out.read_text()) if out.exists() else None)

    seen = []
    _fake_runs(monkeypatch, {"a": 1, "b": 0, "c": 1}, seen)
    original = yade_mutations.run
    monkeypatch.setattr(yade_mutations, "run", lambda m, t, commit=None: (seen_hook(m.name), original(m, t, commit))[1])
    yade_mutations.survey([_m("a"), _m("b"), _m("c")], out=str(out), check_baseline=False)
    assert snapshots[0] is None
    assert [(s["total"], s["complete"]) for s in snapshots[1:]] == [(1, False), (2, False)]
    assert json.loads(out.read_text())["complete"] is True
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.json"]      # no temporary file left


def test_a_survey_refuses_unknown_names_and_no_jobs_before_running_anything(monkeypatch):
    seen = []
    _fake_runs(monkeypatch, {"a": 1}, seen)
    with pytest.raises(SystemExit, match="unknown mutation"):
        yade_mutations.survey([_m("a")], only=["a", "zz"])
    with pytest.raises(SystemExit, match=r"jobs must be at least 1 \(got 0\)"):
        yade_mutations.survey([_m("a")], jobs=0)
    assert seen == []
    yade_mutations.survey([_m("a"), _m("b")], only=["a"])
    assert seen == ["a"]


def test_the_blind_surveys_show_tests_lists_and_runs_nothing(monkeypatch, capsys):
    seen = []
    _fake_runs(monkeypatch, {}, seen)
    assert blind_survey.main(["--show-tests"]) == 0
    lines = capsys.readouterr().out.splitlines()
    with open(blind_survey.LIST) as stream:
        names = [e["name"] for e in json.load(stream)]
    assert [line.split()[0] for line in lines] == names and seen == []


def test_the_suite_keeps_its_longest_first_order_unless_a_survey_asks_for_the_order_given():
    files = ["tests/test_params.py", "tests/test_bed_track.py"]   # test_bed_track leads conftest's order

    def first_file(**env):
        out = subprocess.run([sys.executable, "-m", "pytest", "--collect-only", "-q", "-p", "no:cacheprovider",
                              *files], cwd=ROOT, capture_output=True, text=True,
                             env={k: v for k, v in dict(os.environ, **env).items() if v is not None})
        assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-2000:]
        return out.stdout.splitlines()[0].split("::")[0]

    assert first_file(TESTS_IN_GIVEN_ORDER=None) == "tests/test_bed_track.py"
    assert first_file(TESTS_IN_GIVEN_ORDER="1") == "tests/test_params.py"


def test_a_survey_run_deselects_the_checks_that_fail_on_any_mutation_of_their_line(tmp_path, monkeypatch):
    repo = str(tmp_path / "repo")
    _write(repo, "tests/test_layout.py", "def test_the_yade_side_mutation_list_matches_the_code():\n"
                                         "    assert False\n\ndef test_other():\n    pass\n")
    code, _, last, failed = yade_mutations._pytest(repo, ["tests/test_layout.py"], 60)
    assert (code, failed) == (0, None) and "1 passed, 1 deselected" in last
    monkeypatch.setattr(yade_mutations, "NOT_A_CATCH", ())
    assert yade_mutations._pytest(repo, ["tests/test_layout.py"], 60)[0] == 1
