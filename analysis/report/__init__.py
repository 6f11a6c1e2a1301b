"""The study report: the paper's numbers beside ours, the figures, the closed loop (issue 7).

    /usr/bin/python3 -m analysis.report --results results --out report

writes ``report/index.html`` (self-contained: every figure embedded as a base64
PNG, no external file, style or script) and ``report/summary.md`` (the same
tables as text) from the ``results/`` tree, atomically. It reads only what the
study wrote (``summary.json``, ``params.json``, ``series.csv`` and figures of
each experiment, ``results/loop/*.json`` from ``analysis residual --json``) and
the reference curves in ``calibration/``; it never imports yade and never runs
a simulation.

Contents
--------
0. The status table (``status``): per experiment of the paper, reproduced /
   partly / not / missing by one stated rule, with its headline figure; then
   where the numbers come from (the results folder relative to the repository,
   no absolute path), the banner that the speed-study loads are synthesized, and
   the headline figures: Fig. 4 (the seeds' mean and band against the laboratory
   curve), Fig. 9 / Eq. 1, Fig. 12 (Table 4), Fig. 16 (spectra).
1. The results present.
2. One table per part of the paper: every number the paper reports (``PAPER``,
   with its section), ours (converted to the paper's unit, with resolution,
   seeds, YADE version and wall time of the runs behind it), the difference
   (absolute and %), and for trend rows (``TRENDS``) whether our runs show the
   trend the paper states; each row's last column names the file and key our
   number is read from and the function that computed it. A second table (:func:`derived_values`) holds numbers
   that follow from the paper's published fits but are not printed in it.
3. The closed-loop table (``results/loop/*.json``).
4. "Paper figures that look physically doubtful", with our numbers where present.
5. Figures: every figure the runs wrote, each captioned with the paper figure it
   reproduces, and the other comparison figures drawn here.
6. How the paper was read where it is ambiguous.

Missing results
---------------
A result that is absent (no file, no key, NaN or null) is shown as ``missing``:
never filled in, never zero. A set-up number our runs do not store is shown as
``not recorded``.

Units
-----
Every "ours" value is converted to the unit of the paper's row (displacement in
cm, stress in MPa, velocity in m/s, frequency in Hz, acceleration in g,
resistance in kN, ratios in %). Input files keep the study's units (mm, MPa,
m/s, kN, fractions).

Modules
-------
``derived``   pure numbers: formatting, differences, trends, values derived from the paper's fits.
``tree``      reading the results tree (ResultsTree, Measure, provenance, results/loop/).
``measures``  our number for every row of the paper's tables (collect_ours), the reference curves.
``status``    the status table that opens the report, and its rule.
``prose``     the tables and paragraphs (comparison tables, doubtful figures, READINGS).
``figures``   the runs' figures and the comparison figures drawn here.
``render``    the document, Markdown and HTML, build_report and the command line.
"""
from analysis.paper import PAPER, TRENDS
from analysis.report.derived import (MISSING, NOT_APPLICABLE, NOT_RECORDED, derived_values, difference, finite,
                                     fits_agreement, fmt, trend_holds, y_max_for_correlation)
from analysis.report.measures import collect_ours
from analysis.report.prose import HEADERS
from analysis.report.render import build_document, build_report, main, register_cli, render_html, render_markdown, \
    write_text
from analysis.report.tree import ResultsTree

__all__ = ["HEADERS", "MISSING", "NOT_APPLICABLE", "NOT_RECORDED", "PAPER", "TRENDS", "ResultsTree", "build_document",
           "build_report", "collect_ours", "derived_values", "difference", "finite", "fits_agreement", "fmt", "main",
           "register_cli", "render_html", "render_markdown", "trend_holds", "write_text", "y_max_for_correlation"]
