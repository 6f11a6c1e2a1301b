"""The README is the front door (issue 26): short, free of dates and commit hashes, its make targets real,
its links to docs/ whole. History belongs in CHANGELOG.md, details in docs/."""
import os
import re

import pytest

from conftest import ROOT

README = os.path.join(ROOT, "README.md")
MAKEFILE = os.path.join(ROOT, "Makefile")
DOCS = os.path.join(ROOT, "docs")
MAX_LINES = 250

DATE = re.compile(r"20\d\d-\d\d-\d\d")
# A commit hash as git abbreviates it: 7-40 lowercase hex characters standing alone as a word, with at least
# one digit and one letter a-f (so neither a number such as 1234567 nor a word such as "defaced"). A hex run
# joined to a path or file name (a-b, a.b, a/b, a_b: "bed-default-38f0eea2.yade.gz", "lib/ab12cd3.py") is a
# name, not a citation, and is left alone.
HASH = re.compile(r"(?<![\w./-])(?=[0-9a-f]*[0-9])(?=[0-9a-f]*[a-f])[0-9a-f]{7,40}(?![\w/-]|\.\w)")
# `make TARGET` in a code span or code block; VAR=value arguments before the target are skipped.
MAKE_TARGET = re.compile(r"(?<![\w$(.-])make\s+(?:-\S+\s+)*(?:[A-Z_][A-Z0-9_]*=\S*\s+)*([a-z][\w.-]*)")
DOCS_LINK = re.compile(r"\]\((docs/[^)\s#]+)(?:#[^)\s]*)?\)")
DOCS_MENTION = re.compile(r"(?<![\w/.])docs/[\w./-]+\.md")


def hashes(line):
    return HASH.findall(line)


def readme_lines():
    with open(README, encoding="utf-8") as stream:
        return stream.read().splitlines()


def code_of(text):
    """The text of the markdown's fenced code blocks and inline code spans."""
    parts, fenced = [], False
    for line in text.splitlines():
        if line.lstrip().startswith("```"):
            fenced = not fenced
            continue
        if fenced:
            parts.append(line)
        else:
            parts.extend(re.findall(r"`([^`]+)`", line))
    return "\n".join(parts)


def make_targets_named(text):
    return set(MAKE_TARGET.findall(code_of(text)))


def makefile_targets():
    """Names of the Makefile's rules (`name:` or `a b c:` at the start of a line, not `name :=`)."""
    targets = set()
    with open(MAKEFILE, encoding="utf-8") as stream:
        for line in stream:
            match = re.match(r"^([A-Za-z0-9_.%-]+(?:[ \t]+[A-Za-z0-9_.%-]+)*)[ \t]*:(?![:=])", line)
            if match:
                targets.update(match.group(1).split())
    return targets - {".PHONY", ".DEFAULT_GOAL"}


# ---------------------------------------------------------------- the patterns themselves


@pytest.mark.parametrize("line, found", [
    ("made at `e5b608a` (the cache key)", ["e5b608a"]),
    ("the study at 86794f6, 46 min", ["86794f6"]),
    ("commit 4a2b482c9d0e1f2a3b4c5d6e7f8091a2b3c4d5e6 in full", ["4a2b482c9d0e1f2a3b4c5d6e7f8091a2b3c4d5e6"]),
    ("(bbedb99)", ["bbedb99"]),
    ("since 3f3f852: the pool", ["3f3f852"]),
])
def test_the_hash_pattern_finds_commit_hashes(line, found):
    assert hashes(line) == found


@pytest.mark.parametrize("line", [
    "the decade's deadbeef accessed a faced facade",  # hex letters only
    "307,348 steps, 1234567 particle-steps, 0.0011234 s",  # digits only
    "bed-default-38f0eea27b33fae4.yade.gz and provenance-t16cm.json",  # a file name
    "results/cache/ab12cd34ef/bed.json or lib/ab12cd3.py",  # inside a path
    "YADE 2023.02a, dt 1.64e-5 s, 2.69e-3",  # versions and numbers
    "a5b6c7 has six characters only",  # too short
    "E5B608A in capitals",  # git writes hashes in lower case
    "x_1a2b3c4d and 1a2b3c4d_y",  # part of an identifier
])
def test_the_hash_pattern_leaves_words_numbers_and_file_names_alone(line):
    assert hashes(line) == []


def test_the_date_pattern():
    assert DATE.search("measured 2026-12-18 on a VM")
    assert not DATE.search("1.2-1.8x, 8-16-24 cm, 2023.02a, 45-60 min")


def test_make_targets_are_read_from_code_only():
    text = ("To make it short: `make study JOBS=4`, `make JOBS=2 bench`, `$(MAKE) inner` and\n"
            "```sh\nmake loop LOOP_EXPERIMENTS=specimen   # one\n```\nmake believe")
    assert make_targets_named(text) == {"study", "bench", "loop"}


# ---------------------------------------------------------------- the README


def test_the_readme_is_short():
    lines = readme_lines()
    assert len(lines) <= MAX_LINES, f"README.md has {len(lines)} lines (at most {MAX_LINES}: details go to docs/)"


def test_the_readme_holds_no_date_and_no_commit_hash():
    bad = [(n, line) for n, line in enumerate(readme_lines(), 1) if DATE.search(line) or hashes(line)]
    assert not bad, "history goes to CHANGELOG.md:\n" + "\n".join(f"README.md:{n}: {line}" for n, line in bad)


def test_every_make_target_the_readme_names_is_a_makefile_target():
    named = make_targets_named("\n".join(readme_lines()))
    assert {"study", "test"} <= named
    unknown = named - makefile_targets()
    assert not unknown, f"README.md names make targets the Makefile lacks: {sorted(unknown)}"


def test_the_readme_names_the_two_front_door_commands():
    text = "\n".join(readme_lines())
    assert "make study" in text and "make test" in text


def test_the_readme_links_every_docs_page_and_only_pages_that_exist():
    text = "\n".join(readme_lines())
    linked = set(DOCS_LINK.findall(text))
    mentioned = set(DOCS_MENTION.findall(text)) | linked
    missing = sorted(p for p in mentioned if not os.path.isfile(os.path.join(ROOT, p)))
    assert not missing, f"README.md points to docs pages that do not exist: {missing}"
    pages = {f"docs/{name}" for name in os.listdir(DOCS) if name.endswith(".md")}
    unlinked = sorted(pages - linked)
    assert not unlinked, f"docs pages the README does not link: {unlinked}"


def test_the_readmes_links_into_the_report_name_sections_it_makes():
    from analysis.report.prose import GROUPS
    anchors = re.findall(r"\(report/index\.html#([\w-]+)\)", "\n".join(readme_lines()))
    assert anchors, "the status table links each experiment's section of the report"
    assert set(anchors) <= {group for group, _ in GROUPS}
