"""The document and its rendering: :func:`build_document` (every block the report says, in order),
Markdown (``summary.md``) and self-contained HTML (``index.html``), atomic writes, :func:`build_report`,
and the command line (``python3 -m analysis.report``, ``python3 -m analysis report``)."""
import argparse
import base64
import html
import os
import sys
import time

from analysis.io import AnalysisInputError, atomic_write
from analysis.paper import PAPER
from analysis.report.derived import MISSING, NOT_RECORDED
from analysis.report.figures import comparison_figures, headline_figures, run_figures
from analysis.report.measures import REPO_ROOT, collect_ours
from analysis.report.prose import (HEADERS, READINGS, comparison_tables, doubtful_paragraphs, experiments_overview,
                                   loop_rate_sentence, loop_table, rate_paragraph, speed_ensemble_paragraph)
from analysis.report.status import NOT, PARTLY, REPRODUCED, STATUS_HEADERS, STATUS_RULE, status_rows
from analysis.report.tree import ResultsTree

STATUSES = (REPRODUCED, PARTLY, NOT)


def build_document(results_dir, with_figures=True):
    """Everything the report says, as a list of blocks, plus a machine-readable summary.

    Parameters
    ----------
    results_dir : str
        The results tree.
    with_figures : bool
        Read and draw the figures (False: tables and text only).

    Returns
    -------
    blocks : list of tuple
        ("h1"|"h2"|"h3"|"p"|"warn", text), ("h3", text, anchor), ("ul", items), ("table", headers, rows),
        ("figure", Figure) or ("figure", Figure, "headline") (HTML: two a row).
    info : dict
        rows (id -> {paper, ours, unit, ...}), missing (ids), figures (count), warnings.
    """
    if not os.path.isdir(results_dir):
        raise AnalysisInputError(f"{results_dir}: no such results folder (give --results the folder that holds "
                                 f"specimen/, resistance/, thickness/, speed/ ...)")
    tree = ResultsTree(results_dir)
    ours, extras = collect_ours(tree)
    blocks = [("h1", "Asphalt graded gravel under a ballasted track: the paper's numbers and ours")]
    status, statuses = status_rows(tree, ours)
    blocks.append(("h2", "Status: does our study reproduce the paper?"))
    blocks.append(("table", STATUS_HEADERS, status))
    blocks.append(("p", STATUS_RULE + " This table is computed from the results below; README.md's status table "
                        "applies the same rule to the study's results, with the reason for each status."))
    kinds = extras.get("speed_load_kinds") or {}
    kind_text = (", ".join(f"{v} km/h: {k or MISSING}" for v, k in kinds.items()) if kinds else
                 f"the speed results are {MISSING}")
    blocks.append(("warn", "The speed-study load files (§3.4; loads/data/vertical_load_80kmh.txt, _120kmh, _160kmh) are "
                           "SYNTHESIZED stand-ins made by loads.synth, not measured data: the paper's \"vertical load "
                           f"data.txt\" is not published. load_data_kind recorded by our runs: {kind_text}."))
    blocks.append(("p", f"Generated {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} by analysis/report/ from "
                        f"the results folder {shown_path(results_dir)}; every run folder named below (e.g. "
                        f"specimen/seed1) is relative to it and holds the run's params.json, summary.json and "
                        f"series.csv. Each row's last column names the file and key its number of ours is read from "
                        f"and the function that computed it. The laboratory stress-strain curve and the in-situ resistance "
                        f"curve we compare with are rebuilt from the paper's published fits (the raw data are not "
                        f"public); the Table 4 curves are the paper's fits. \"paper\" columns hold the paper's "
                        f"published numbers (PAPER in analysis/paper.py, each with its section); \"ours\" is converted "
                        f"to the paper's unit, as the mean ± sample SD (n runs) where several seeds were run. A result "
                        f"absent from the results tree is shown as \"{MISSING}\", never filled in; \"{NOT_RECORDED}\" "
                        f"marks a set-up number our runs do not store."))
    n_figures = 0
    if with_figures:
        blocks.append(("h2", "Headline figures: ours against the paper"))
        made, notes = headline_figures(tree, ours, extras)
        blocks += [("figure", fig, "headline") for fig in made]
        n_figures += len(made)
        if notes:
            blocks.append(("ul", notes))
    blocks.append(("h2", "1. Results present"))
    blocks.append(("table", ("experiment", "file", "status", "runs (resolution · seed · YADE · wall time)"),
                   experiments_overview(tree, extras)))

    blocks.append(("h2", "2. Every number the paper reports, and ours"))
    blocks.append(("p", "Δ = ours - paper in the row's unit; Δ % relative to the paper's value. Trend rows give the "
                        "paper's claim with its own numbers and whether ours show the same trend."))
    info_rows = {}
    for title, rows, anchor in comparison_tables(tree, ours):
        blocks.append(("h3", title, anchor))
        blocks.append(("table", HEADERS, rows))
        for r in rows:
            info_rows[r[0]] = dict(zip(HEADERS[1:], r[1:]))

    blocks.append(("h3", "Train speed over packings (make speed-seeds, results/speed_seeds/)"))
    blocks.append(("p", speed_ensemble_paragraph(tree)))
    blocks.append(("h3", "Push rate of the resistance test over packings (make resistance-rate, make resistance-rate-seeds)"))
    blocks.append(("p", rate_paragraph(tree)))

    blocks.append(("h2", "3. Closed loop: residual diagnosis of measured vs simulated (results/loop/)"))
    loop = loop_table(tree)
    if loop is None:
        blocks.append(("p", f"Closed-loop results: {MISSING} (no results/loop/*.json; make them with "
                            f"/usr/bin/python3 -m analysis residual ... --experiment E --json results/loop/NAME.json)."))
    else:
        blocks.append(("p", "A row marked \"model rerun\" (make loop, calibration/loop.py) gives the model's own error "
                            "against the measured curve before and after the switch was turned on and the model run "
                            "again. The other rows are analysis residual outputs: there \"rmse after\" is what the "
                            "fitted effect itself would leave, a statistical correction, not a model result."))
        blocks.append(("table", loop[0], loop[1]))
        rate_note = loop_rate_sentence(tree)
        if rate_note:
            blocks.append(("p", rate_note))

    blocks.append(("h2", "4. Paper figures that look physically doubtful"))
    for text in doubtful_paragraphs(tree, ours, extras):
        blocks.append(("p", text))

    blocks.append(("h2", "5. Figures"))
    if with_figures:
        figs = run_figures(tree, extras)
        made, notes = comparison_figures(tree, ours, extras)
        if not figs:
            blocks.append(("p", f"Figures of the runs: {MISSING}."))
        for fig in figs + made:
            blocks.append(("figure", fig))
        n_figures += len(figs) + len(made)
        if notes:
            blocks.append(("ul", notes))
    blocks.append(("h2", "6. How the paper was read"))
    blocks.append(("ul", list(READINGS)))
    if tree.warnings:
        blocks.append(("h2", "Warnings"))
        blocks.append(("ul", list(tree.warnings)))
    missing = [k for k, m in ours.items()
               if m.value is None and m.status == MISSING and (k in PAPER or k.startswith("derived."))]
    return blocks, {"rows": info_rows, "missing": sorted(missing), "figures": n_figures, "warnings": tree.warnings,
                    "status": statuses}


def shown_path(path):
    """``path`` as the report shows it: relative to the repository where it lies inside it, else by its name
    (the report prints no absolute path)."""
    full = os.path.abspath(path)
    rel = os.path.relpath(full, REPO_ROOT)
    if rel != os.pardir and not rel.startswith(os.pardir + os.sep):
        return rel
    return f"{os.path.basename(full.rstrip(os.sep))}/ (given as --results, outside the repository)"


def _md_cell(text):
    return str(text).replace("|", "\\|").replace("\n", " ")


def render_markdown(blocks):
    """The blocks as Markdown (figures as captions with their source; the images are in index.html)."""
    out, n = [], 0
    for block in blocks:
        kind = block[0]
        if kind == "h1":
            out.append(f"# {block[1]}\n")
        elif kind == "h2":
            out.append(f"## {block[1]}\n")
        elif kind == "h3":
            anchor = f'<a id="{block[2]}"></a>' if len(block) > 2 else ""
            out.append(f"### {block[1]}{anchor}\n")
        elif kind == "p":
            out.append(f"{block[1]}\n")
        elif kind == "warn":
            out.append(f"> **{block[1]}**\n")
        elif kind == "ul":
            out.append("\n".join(f"- {item}" for item in block[1]) + "\n")
        elif kind == "table":
            headers, rows = block[1], block[2]
            lines = ["| " + " | ".join(_md_cell(h) for h in headers) + " |",
                     "|" + "|".join("---" for _ in headers) + "|"]
            lines += ["| " + " | ".join(_md_cell(c) for c in row) + " |" for row in rows]
            out.append("\n".join(lines) + "\n")
        elif kind == "figure":
            n += 1
            fig = block[1]
            out.append(f"**Figure {n}.** {fig.caption} (source: {fig.source}; embedded in index.html)\n")
    return "\n".join(out)


_CSS = """
body{font-family:sans-serif;max-width:1400px;margin:1em auto;padding:0 1em;color:#222;line-height:1.4}
table{border-collapse:collapse;margin:0.5em 0 1.5em;font-size:12px}
th,td{border:1px solid #bbb;padding:3px 5px;vertical-align:top;text-align:left}
th{background:#eee} td.missing{color:#a00;font-style:italic}
p.warn{background:#fff3cd;border:1px solid #e0b000;padding:0.6em;font-weight:bold}
figure{margin:1em 0;border-top:1px solid #ddd;padding-top:0.5em} figure img{max-width:100%}
figcaption{font-size:13px;color:#333}
figure.headline{display:inline-block;width:48%;vertical-align:top;margin:0.5em 1% 0.5em 0}
td.status-reproduced{background:#d4edda;font-weight:bold} td.status-partly{background:#fff3cd;font-weight:bold}
td.status-not{background:#f8d7da;font-weight:bold}
"""


def render_html(blocks):
    """The blocks as one self-contained HTML page (figures embedded as data:image/png;base64)."""
    esc = html.escape
    title = next((b[1] for b in blocks if b[0] == "h1"), "report")
    out = ["<!DOCTYPE html>", "<html lang=\"en\"><head><meta charset=\"utf-8\">", f"<title>{esc(title)}</title>",
           f"<style>{_CSS}</style></head><body>"]
    n = 0
    for block in blocks:
        kind = block[0]
        if kind in ("h1", "h2", "h3"):
            anchor = f' id="{esc(block[2])}"' if len(block) > 2 else ""
            out.append(f"<{kind}{anchor}>{esc(block[1])}</{kind}>")
        elif kind == "p":
            out.append(f"<p>{esc(block[1])}</p>")
        elif kind == "warn":
            out.append(f"<p class=\"warn\">{esc(block[1])}</p>")
        elif kind == "ul":
            out.append("<ul>" + "".join(f"<li>{esc(str(i))}</li>" for i in block[1]) + "</ul>")
        elif kind == "table":
            headers, rows = block[1], block[2]
            parts = ["<table><thead><tr>" + "".join(f"<th>{esc(str(h))}</th>" for h in headers) + "</tr></thead><tbody>"]
            for row in rows:
                rid = f" id=\"row-{esc(str(row[0]))}\"" if headers and headers[0] == "id" else ""
                cells = "".join(
                    f"<td class=\"missing\">{esc(str(c))}</td>" if str(c) in (MISSING, NOT_RECORDED)
                    else f"<td class=\"status-{esc(str(c))}\">{esc(str(c))}</td>" if str(c) in STATUSES
                    else f"<td>{esc(str(c))}</td>" for c in row)
                parts.append(f"<tr{rid}>{cells}</tr>")
            parts.append("</tbody></table>")
            out.append("".join(parts))
        elif kind == "figure":
            n += 1
            fig = block[1]
            data = base64.b64encode(fig.png).decode("ascii")
            css = " class=\"headline\"" if block[2:] == ("headline",) else ""
            out.append(f"<figure{css}><img alt=\"Figure {n}\" src=\"data:image/png;base64,{data}\">"
                       f"<figcaption><b>Figure {n}.</b> {esc(fig.caption)} <i>(source: {esc(fig.source)})</i>"
                       f"</figcaption></figure>")
    out.append("</body></html>")
    return "\n".join(out) + "\n"


def write_text(path, text):
    """Write ``text`` (UTF-8) to ``path`` atomically (analysis.io.atomic_write)."""
    def write(tmp):
        with open(tmp, "w", encoding="utf-8") as stream:
            stream.write(text)

    atomic_write(path, write)


def build_report(results_dir, out_dir):
    """Write ``out_dir/index.html`` and ``out_dir/summary.md`` from ``results_dir``.

    Returns
    -------
    dict
        index_html, summary_md (paths), rows (number of table rows), missing (ids of
        missing results), figures (count), warnings.
    """
    blocks, info = build_document(results_dir)
    index = os.path.join(out_dir, "index.html")
    summary = os.path.join(out_dir, "summary.md")
    write_text(summary, render_markdown(blocks))
    write_text(index, render_html(blocks))
    return {"index_html": index, "summary_md": summary, "rows": len(info["rows"]), "missing": info["missing"],
            "figures": info["figures"], "warnings": info["warnings"], "status": info["status"]}


# =============================================================================
# Command line
# =============================================================================
def _add_arguments(parser):
    parser.add_argument("--results", default="results", help="results tree (default: results)")
    parser.add_argument("--out", default="report", help="output folder for index.html and summary.md (default: report)")
    parser.add_argument("--json", action="store_true", help="print the outcome as JSON")


def _cli(args):
    from analysis.cli import print_result

    result = build_report(args.results, args.out)
    print_result(result, args.json)
    return 0


def register_cli(subparsers):
    """Add the ``report`` subcommand (same code as ``python3 -m analysis.report``)."""
    cmd = subparsers.add_parser("report", help="report/index.html and report/summary.md: the paper's numbers vs ours")
    _add_arguments(cmd)
    cmd.set_defaults(func=_cli)
    return cmd


def main(argv=None):
    """``python3 -m analysis.report [--results results] [--out report] [--json]``; returns the exit status."""
    parser = argparse.ArgumentParser(prog="python3 -m analysis.report",
                                     description="The study report: the paper's numbers beside ours, figures, "
                                                 "closed loop and doubtful figures.")
    _add_arguments(parser)
    args = parser.parse_args(argv)
    try:
        return _cli(args)
    except (AnalysisInputError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
