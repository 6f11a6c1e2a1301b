"""A blind survey: one-line mutations chosen without reading the tests, each run against the tests that touch it.

``tests/tools/yade_mutations.py`` holds mutations written beside the tests that catch them, so its score
shows that those checks bite, not how much the suite catches of what it was not written for. Issue 31 asks
for the second: a set of one-line mutations of the YADE-side code and the decision points, held back from
the tests. ``tests/tools/blind_mutations.json`` is such a set: written by a reviewer who read only the code
(yade_scripts/, lib/ and the decision points of analysis/, calibration/ and loads/), never tests/ or
docs/testing.md, and not edited since to suit the tests (a stale entry is reported, not fixed here).

Which tests touch a mutation is decided by rule, not by knowing what catches it (``tests_touching``): the
test files that name the mutated module or script, and, for a ``lib`` module, also those that name a yade
script importing it. Each mutation is applied to a fresh clone of HEAD and its tests run there
(``yade_mutations.run``: killed = a test failed); each set of tests must first pass unmutated.

    /usr/bin/python3 tests/tools/blind_survey.py [--only NAME ...] [--out FILE] [--list FILE] [--jobs N]

Hours on 2 cores (each mutation runs every YADE test its rule selects, up to the first failure);
not part of make test. docs/testing.md gives the score.
"""
import argparse
import glob
import json
import os
import random
import re
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import yade_mutations  # noqa: E402 (the folder above)

ROOT = yade_mutations.ROOT
LIST = os.path.join(os.path.dirname(os.path.abspath(__file__)), "blind_mutations.json")


def _names_of(path, root=ROOT):
    """The ways a test can name ``path``: its file path, its module (dotted) and, for lib, ``from lib import m``."""
    stem, module = os.path.splitext(path)[0], os.path.splitext(path)[0].replace("/", ".")
    names = [re.escape(path), re.escape(module) + r"\b"]
    parent, leaf = os.path.split(stem)
    if os.path.exists(os.path.join(root, parent, "__init__.py")) and "/" in parent:
        # a module of a subpackage (analysis/residual/selection.py): the tests import the package, by its
        # dotted name or from its parent (from analysis import residual)
        names.append(re.escape(parent.replace("/", ".")) + r"\b")
        grand, sub = os.path.split(parent)
        names.append(r"from\s+%s\s+import\s+[^\n]*\b%s\b" % (re.escape(grand.replace("/", ".")), re.escape(sub)))
    if parent in ("lib", "analysis", "calibration", "loads") or parent.startswith(("lib/", "analysis/")):
        names.append(r"from\s+%s\s+import\s+[^\n]*\b%s\b" % (re.escape(parent.replace("/", ".")), re.escape(leaf)))
    if parent == "yade_scripts":
        names.append(r"[\"']%s\.py[\"']" % re.escape(leaf))
    return re.compile("|".join(names))


def scripts_importing(path, root=ROOT):
    """The yade scripts that import the lib module ``path`` (lib/x.py or lib/batch/x.py), directly."""
    module = os.path.splitext(path)[0].replace("/", ".")
    parent, leaf = module.rsplit(".", 1)
    pattern = re.compile(r"(?m)^\s*(from\s+%s\s+import\s+[^\n]*\b%s\b|(from|import)\s+%s\b)"
                         % (re.escape(parent), re.escape(leaf), re.escape(module)))
    return [os.path.relpath(p, root) for p in sorted(glob.glob(os.path.join(root, "yade_scripts", "*.py")))
            if pattern.search(open(p).read())]


def tests_touching(path, root=ROOT):
    """The committed test files that name ``path`` or (for a lib module) a yade script importing it.

    Committed only: the mutations run in a clone of HEAD, where an uncommitted test file does not exist.
    Those naming ``path`` itself come first, then those that reach it through a script (each group in
    name order): the tests run up to the first failure, so the order changes how long a killed
    mutation takes, never its verdict.
    """
    direct = _names_of(path, root)
    through = [_names_of(s, root) for s in scripts_importing(path, root)] if path.startswith("lib/") else []
    tracked = subprocess.run(["git", "ls-files", "tests/test_*.py"], cwd=root, capture_output=True, text=True,
                             check=True).stdout.split()
    first, then = [], []
    for test in sorted(tracked):
        text = open(os.path.join(root, test)).read()
        if direct.search(text):
            first.append(test)
        elif any(p.search(text) for p in through):
            then.append(test)
    return tuple(first + then)


def load(list_path=LIST):
    with open(list_path) as stream:
        entries = json.load(stream)
    out = []
    for e in entries:
        missing = {"name", "path", "old", "new", "kind"} - set(e)
        if missing:
            raise SystemExit(f"{list_path}: entry {e.get('name', '?')} lacks {', '.join(sorted(missing))}")
        out.append(yade_mutations.Mutation(e["name"], e["path"], e["old"], e["new"], tests_touching(e["path"]),
                                           e["kind"]))
    return out


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--list", default=LIST, help="the mutations (JSON)")
    parser.add_argument("--only", nargs="*", default=None, help="mutation names (default: all)")
    parser.add_argument("--out", default=None, help="write the records as JSON here")
    parser.add_argument("--no-baseline", action="store_true",
                        help="skip the unmutated runs (only when make test has just passed at HEAD)")
    parser.add_argument("--shuffle", type=int, default=None, metavar="SEED",
                        help="run the mutations in a random order (this seed), so that a survey stopped early "
                             "has run a random sample of the list, not its first files")
    parser.add_argument("--timeout", type=float, default=1800.0, help="s a mutation's tests may run (default 1800)")
    parser.add_argument("--jobs", type=int, default=1, help="mutations side by side, one per core (default 1)")
    parser.add_argument("--show-tests", action="store_true", help="print each mutation's tests and stop")
    args = parser.parse_args(argv)
    mutations = load(args.list)
    if args.show_tests:
        for m in mutations:
            print(f"{m.name:40s} {len(m.tests):2d}  {' '.join(m.tests)}")
        return 0
    if args.shuffle is not None:
        random.Random(args.shuffle).shuffle(mutations)
    return yade_mutations.survey(mutations, args.only, args.out, check_baseline=not args.no_baseline,
                                 timeout_s=args.timeout, jobs=args.jobs)


if __name__ == "__main__":
    sys.exit(main())
