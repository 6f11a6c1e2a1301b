"""Package boundaries: analysis/ and loads/ run without YADE; the README's commands are what CI runs."""
import os
import subprocess
import sys

from conftest import ROOT


def test_analysis_and_loads_never_import_yade():
    code = ("import sys, importlib, pkgutil, analysis, loads\n"
            "for pkg in (analysis, loads):\n"
            "    for m in pkgutil.walk_packages(pkg.__path__, pkg.__name__ + '.'):\n"
            "        if not m.name.endswith('__main__'):\n"
            "            importlib.import_module(m.name)\n"
            "bad = [m for m in sys.modules if m == 'yade' or m.startswith('yade.')]\n"
            "assert not bad, bad\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 0, out.stderr


def test_ci_runs_the_readme_test_command():
    readme = open(os.path.join(ROOT, "README.md")).read()
    ci = open(os.path.join(ROOT, ".ci", "run")).read()
    assert "make test" in readme and "make study" in readme
    assert "make test" in ci.split("\n", 3)[-1]


def test_cli_help_lists_every_subcommand():
    out = subprocess.run([sys.executable, "-m", "analysis", "--help"], capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 0
    for name in ("fit-stress-strain", "fit-resistance", "fit-velocity", "spectrum", "residual", "aggregate"):
        assert name in out.stdout


def _script_parameters(script):
    """Names given defaults in a yade script's readParamsFromTable(...) block."""
    import re

    text = open(os.path.join(ROOT, script)).read()
    block = text.split("readParamsFromTable(", 1)[1].split("\n)", 1)[0]
    return set(re.findall(r"^\s+(\w+)=", block, flags=re.M)) - {"noTableOk"}


def test_every_shipped_table_names_only_parameters_of_the_script_the_makefile_runs_it_with():
    """A table column that is no parameter would stop the batch at its first row; catch it before a long run."""
    import re

    makefile = open(os.path.join(ROOT, "Makefile")).read().replace("\\\n", " ")
    pairs = set(re.findall(r"(yade_scripts/\w+\.table)\s+(yade_scripts/\w+\.py)", makefile))
    tables = {t for t, _ in pairs}
    shipped = {f"yade_scripts/{f}" for f in os.listdir(os.path.join(ROOT, "yade_scripts")) if f.endswith(".table")}
    assert shipped <= tables, f"tables no make target runs: {sorted(shipped - tables)}"
    for table, script in sorted(pairs):
        header = next(line.split() for line in open(os.path.join(ROOT, table))
                      if line.strip() and not line.startswith("#"))
        unknown = set(header) - {"description"} - _script_parameters(script)
        assert not unknown, f"{table}: columns {sorted(unknown)} are no parameters of {script}"


def test_every_command_line_prints_its_help():
    """--help of each entry point and of each analysis subcommand (a stray % in a help text breaks argparse)."""
    modules = ("analysis", "calibration.specimen.calibrate", "calibration.resistance.calibrate", "calibration.loop",
               "lib.batch.sweep", "lib.batch.bench")
    for module in modules:
        out = subprocess.run([sys.executable, "-m", module, "--help"], capture_output=True, text=True, cwd=ROOT)
        assert out.returncode == 0 and "usage" in out.stdout, f"{module} --help: {out.stderr[-300:]}"
    from analysis import cli

    commands = cli.build_parser()._subparsers._group_actions[0].choices
    for name in commands:
        out = subprocess.run([sys.executable, "-m", "analysis", name, "--help"], capture_output=True, text=True,
                             cwd=ROOT)
        assert out.returncode == 0, f"analysis {name} --help: {out.stderr[-300:]}"


def test_the_studys_resistance_pushes_at_the_papers_rate_and_only_the_loop_screens_faster():
    """Issue 3: 1 mm/s, or a faster push shown to give the same curve within 2 % (none was: the script's
    docstring). The study's resistance table must not override the rate; the loop's faster pushes are
    named as screening runs, apart from the study's."""
    import re

    from calibration import loop

    text = open(os.path.join(ROOT, "yade_scripts", "resistance.py")).read()
    default = float(re.search(r"^\s+push_speed_m_s=([0-9.eE+-]+),", text, flags=re.M).group(1))
    assert default == 0.001, f"resistance.py pushes at {default} m/s by default, the paper at 0.001"
    header = next(line.split() for line in open(os.path.join(ROOT, "yade_scripts", "resistance.table"))
                  if line.strip() and not line.startswith("#"))
    assert "push_speed_m_s" not in header
    exp = loop.EXPERIMENTS["resistance"]
    assert f"push_speed_m_s={loop.SCREENING_PUSH_SPEED_M_S}" in exp.args
    assert exp.baseline == ("resistance", f"seed1-push{loop.SCREENING_PUSH_SPEED_M_S:g}")


def test_the_yade_side_mutation_list_matches_the_code():
    # tests/tools/yade_mutations.py replaces each exact piece once: a piece the code no longer holds (or holds
    # twice) would make the list silently test nothing
    sys.path.insert(0, os.path.join(ROOT, "tests", "tools"))
    import yade_mutations

    for m in yade_mutations.MUTATIONS:
        text = open(os.path.join(ROOT, m.path)).read()
        assert text.count(m.old) == 1, (m.name, m.path)
        assert m.old != m.new and all(os.path.exists(os.path.join(ROOT, t.split("::")[0])) for t in m.tests), m.name


def _imports_within(folder, package):
    """{module: modules of ``package`` it imports} for the .py files of ``folder`` (read, not imported)."""
    import ast

    found = {}
    for name in sorted(os.listdir(os.path.join(ROOT, folder))):
        if not name.endswith(".py"):
            continue
        tree = ast.parse(open(os.path.join(ROOT, folder, name)).read())
        targets = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                targets |= {a.name for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.module:
                targets |= {node.module} | {f"{node.module}.{a.name}" for a in node.names}
        found[name[:-3]] = {t.split(".")[len(package.split("."))] for t in targets if t.startswith(package + ".")}
    return found


def test_the_residual_analysis_is_parts_of_at_most_800_lines_without_import_cycles():
    folder = os.path.join("analysis", "residual")
    for name in os.listdir(os.path.join(ROOT, folder)):
        if name.endswith(".py"):
            n = sum(1 for _ in open(os.path.join(ROOT, folder, name)))
            assert n <= 800, f"{folder}/{name}: {n} lines"
    graph = {m: deps - {m} for m, deps in _imports_within(folder, "analysis.residual").items() if m != "__init__"}
    done = set()
    while graph.keys() - done:  # take the parts whose imports are all taken; a cycle leaves some forever
        ready = {m for m in graph.keys() - done if graph[m] <= done}
        assert ready, f"import cycle among {sorted(graph.keys() - done)}"
        done |= ready


def test_the_model_builders_of_lib_never_import_the_batch_machinery():
    """lib/ holds the model builders, lib/batch/ the machinery that starts and checks many runs: the machinery
    may use the builders, a builder never the machinery (the yade scripts use both)."""
    offenders = {m: deps for m, deps in _imports_within("lib", "lib").items() if "batch" in deps}
    assert not offenders, f"lib/ modules importing lib.batch: {sorted(offenders)}"
    assert os.path.isfile(os.path.join(ROOT, "lib", "batch", "__init__.py"))


SCRIPT_PATH_LINE = "sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(sys.argv[0]))))"


def test_only_the_yade_scripts_put_the_repository_on_sys_path_each_with_the_same_one_line():
    # yade -n -x puts neither the script's folder nor the working directory on sys.path
    # (docs/yade-pitfalls.md); the packages run as python3 -m from the repository need no line
    for name in sorted(os.listdir(os.path.join(ROOT, "yade_scripts"))):
        if name.endswith(".py"):
            with open(os.path.join(ROOT, "yade_scripts", name)) as stream:
                lines = [line.strip() for line in stream if "sys.path.insert" in line]
            assert lines == [SCRIPT_PATH_LINE], name
    for package in ("analysis", "calibration", "lib", "loads"):
        for folder, _, files in os.walk(os.path.join(ROOT, package)):
            for name in files:
                if name.endswith(".py"):
                    with open(os.path.join(folder, name)) as stream:
                        assert "sys.path.insert" not in stream.read(), os.path.join(folder, name)


def test_no_source_file_is_over_800_lines():
    for package in ("analysis", "calibration", "lib", "loads", "yade_scripts"):
        for folder, _, files in os.walk(os.path.join(ROOT, package)):
            for name in files:
                if name.endswith(".py"):
                    with open(os.path.join(folder, name)) as stream:
                        assert sum(1 for _ in stream) <= 800, os.path.join(folder, name)
