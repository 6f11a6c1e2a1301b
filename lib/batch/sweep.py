"""Run a yade-batch table, on this machine or as a SLURM job array, and check every row's result folder.

yade-batch exits 0 even when jobs fail, so a sweep is only done when each row's
``results/<experiment>/<description>/summary.json`` exists and parses (the run
folders are written whole or not at all, ``lib/results.py``). This check is the
same for both engines. Rows that failed are named with the end of their logs, and
the command exits non-zero.

    /usr/bin/python3 -m lib.batch.sweep TABLE SCRIPT --experiment NAME [--results DIR] [--jobs N]
        [--engine local|slurm] [--rows all|missing] [--sbatch-args "..."] [name=value ...]

Engines:

* ``local`` (default): ``yade-batch -j JOBS --job-threads 1`` on this machine.
* ``slurm``: the table as a SLURM job array, one task per row running
  ``yade -n -x SCRIPT name=value ...`` on one CPU (``lib/batch/slurm.py``); the sweep
  waits for the array, then checks the rows. Extra sbatch options (partition,
  account, time limit, ...) come from ``$SWEEP_SBATCH_ARGS`` and ``--sbatch-args``.
  ``--jobs`` does not apply: SLURM decides how many tasks run at once.

Rows: ``--rows all`` runs every row (stale results are removed first); ``--rows
missing`` runs only the rows not yet done, a row being done when its summary.json
parses and its params.json records the row's parameter values. The default is
``all`` for local (as before) and ``missing`` for slurm, so rerunning a cluster
sweep after a failure or a time limit submits only what is missing; ``$SWEEP_ROWS``
sets the default for both.

Extra ``name=value`` words are appended to every row as table columns (e.g.
``resolution='smoke'``). Logs go to ``<results>/<experiment>/logs/<description>.log``
on both engines.
"""
import argparse
import ast
import json
import os
import shlex
import signal
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))  # lib/batch/ -> the checkout
ENGINES = ("local", "slurm")
ROWS = ("all", "missing")
# Columns that are not script parameters, or whose value in params.json is not the cell's.
NOT_COMPARED = ("description", "results_dir", "run_name")


def run_script(script, *args, who="sweep"):
    """Run one yade script (``yade -n -x``, path from the repository root) and return its stdout.

    A failure stops with the end of its output and a message naming the command.
    """
    cmd = ["yade", "-n", "-x", os.path.join(ROOT, script), *args]
    out = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
    if out.returncode != 0:
        sys.stderr.write(out.stdout[-3000:] + out.stderr[-3000:])
        raise SystemExit(f"{who}: {' '.join(cmd)} failed with exit status {out.returncode}")
    return out.stdout


def read_table(path):
    """Header and rows of a yade-batch table (comments and blank lines dropped)."""
    rows = []
    with open(path) as stream:
        for line in stream:
            line = line.split("#", 1)[0].strip()
            if line:
                rows.append(line.split())
    if not rows:
        raise SystemExit(f"sweep: {path}: empty table")
    header, body = rows[0], rows[1:]
    for i, row in enumerate(body):
        if len(row) != len(header):
            raise SystemExit(f"sweep: {path}: row {i + 1} has {len(row)} cells, the header {len(header)}")
    if "description" not in header:
        raise SystemExit(f"sweep: {path}: no 'description' column (it names each row's result folder)")
    d = header.index("description")
    seen = {}
    for i, row in enumerate(body):
        name = row[d]
        if name in seen:  # two rows would write one folder: one result lost
            raise SystemExit(f"sweep: {path}: rows {seen[name]} and {i + 1} have the same description {name!r} "
                             f"(it names the row's result folder, so it must be unique)")
        seen[name] = i + 1
        if name.startswith(".") or "/" in name:
            raise SystemExit(f"sweep: {path}: row {i + 1}: description {name!r} must be a plain folder name")
    return header, body


def literal(value, name, description):
    """The Python value of a table cell, which must be a literal.

    YADE's ``readParamsFromTable`` evaluates every cell as Python (a cell
    ``__import__('os').system(...)`` would run), and the slurm engine passes cells
    as ``name=value`` words: both engines refuse anything but a literal.
    """
    try:
        return ast.literal_eval(value)
    except (ValueError, SyntaxError):
        raise SystemExit(f"sweep: row {description!r}: column {name!r} value {value!r} is not a Python literal "
                         "(quote strings: 'text'); a table's cells are evaluated as Python, so only literals "
                         "are run") from None


def check_literals(header, body):
    """Every cell but the description and ``*`` (the script's default) a Python literal (:func:`literal`)."""
    d = header.index("description")
    for row in body:
        for name, cell in zip(header, row):
            if name != "description" and cell != "*":
                literal(cell, name, row[d])


def table_cell(text):
    """``text`` as a table cell yade-batch keeps whole: a Python literal with no whitespace in it (yade-batch splits
    rows on whitespace; a space becomes ``\\x20``, which the script's evaluation turns back into a space)."""
    return "".join(f"\\x{ord(c):02x}" if c.isspace() else c for c in repr(text))


def with_extra(header, body, extra):
    """Table with ``name=value`` columns added to (or replacing) every row."""
    header, body = list(header), [list(r) for r in body]
    for word in extra:
        name, value = word.split("=", 1)
        value = value.replace(" ", "")
        if name in header:
            j = header.index(name)
            for r in body:
                r[j] = value
        else:
            header.append(name)
            for r in body:
                r.append(value)
    return header, body


def resolve_repeats(header, body):
    """yade-batch's ``=`` cells (the value of the row above) made explicit, so that any subset of rows stands alone."""
    body = [list(r) for r in body]
    for i, row in enumerate(body):
        for j, cell in enumerate(row):
            if cell == "=":
                if i == 0:
                    raise SystemExit(f"sweep: column {header[j]!r}: '=' in the first row repeats nothing")
                row[j] = body[i - 1][j]
    return body


def _load_json(path):
    try:
        with open(path) as stream:
            return json.load(stream)
    except (OSError, ValueError):
        return None


def row_problem(results, experiment, header, row, compare_params=False):
    """Why the row's result folder does not count as done (None if it does).

    The folder must hold a summary.json that parses to a JSON object. With
    ``compare_params`` its params.json (if the script wrote one) must also record
    the row's value of every table column, so that a result of other parameters
    (another resolution, say) is not taken for this row's.
    """
    folder = os.path.join(results, experiment, row[header.index("description")])
    summary_path = os.path.join(folder, "summary.json")
    if not os.path.exists(summary_path):
        return "no summary.json"
    if not isinstance(_load_json(summary_path), dict):
        return "summary.json does not parse as a JSON object"
    if not compare_params:
        return None
    params_path = os.path.join(folder, "params.json")
    if not os.path.exists(params_path):
        return None
    recorded = _load_json(params_path)
    recorded = recorded.get("parameters") if isinstance(recorded, dict) else None
    if not isinstance(recorded, dict):
        return "params.json does not parse or has no 'parameters'"
    for name, cell in zip(header, row):
        if name in NOT_COMPARED or name.startswith("!") or cell == "*":
            continue
        try:
            wanted = json.loads(json.dumps(ast.literal_eval(cell)))  # tuples as JSON lists, like params.json
        except (ValueError, SyntaxError, TypeError):
            return f"cell {name}={cell} cannot be compared with params.json"
        if name not in recorded or recorded[name] != wanted:
            return f"params.json has {name}={recorded.get(name, '(absent)')!r}, the row {cell}"
    return None


def prepare(table, results, extra=()):
    """The table as run: extra columns, ``=`` resolved, ``results_dir`` set to the absolute results folder."""
    header, body = with_extra(*read_table(table), extra)
    if "results_dir" in header:
        raise SystemExit("sweep: the table must not set results_dir (the sweep sets it)")
    body = resolve_repeats(header, body)
    check_literals(header, body)
    header.append("results_dir")
    for r in body:
        r.append(table_cell(results))
    return header, body


def report(results, experiment, header, body, indices, details=None):
    """Check the rows ``indices`` after a run; print each failed one with its log tails; return their descriptions."""
    d = header.index("description")
    logs = os.path.join(results, experiment, "logs")
    failed = []
    for i in indices:
        problem = row_problem(results, experiment, header, body[i])
        if problem is None:
            continue
        name = body[i][d]
        failed.append(name)
        log = os.path.join(logs, f"{name}.log")
        tail = open(log, errors="replace").read()[-1500:] if os.path.exists(log) else "(no log)"
        extra = ""
        if details and i in details:
            job, state, code = details[i]
            extra = f" (SLURM job {job}_{i}: {state}, exit code {code})"
            out = os.path.join(logs, f"slurm-{job}_{i}.out")
            if os.path.exists(out) and os.path.getsize(out):
                tail += f"\n--- SLURM output {out}:\n" + open(out, errors="replace").read()[-800:]
        sys.stderr.write(f"sweep: row {name!r} FAILED: {problem}{extra}; log {log}:\n{tail}\n")
    return failed


def script_path_for_batch(script, logs):
    """The script's path as yade-batch's jobs get it: yade-batch puts it into a shell command unquoted, so a path with
    whitespace is given relative to the jobs' folder ``logs`` instead, and refused if that has whitespace too."""
    for path in (os.path.join(ROOT, script), os.path.relpath(os.path.join(ROOT, script), logs)):
        if not any(c.isspace() for c in path):
            return path
    raise SystemExit(f"sweep: the script's path {os.path.join(ROOT, script)!r} has whitespace, which yade-batch "
                     f"cannot pass to its jobs; move the repository to a path without spaces")


def run_local(header, body, indices, script_path, logs, jobs):
    """yade-batch on the rows ``indices`` (its exit status says nothing: the caller checks the rows).

    ``script_path``: the script as :func:`script_path_for_batch` gives it."""
    with tempfile.NamedTemporaryFile("w", suffix=".table", delete=False, dir=logs) as stream:
        stream.write(" ".join(header) + "\n")
        for i in indices:
            stream.write(" ".join(body[i]) + "\n")
        full = stream.name
    # the table by its name in the jobs' folder: yade-batch hands its path to the jobs unquoted
    cmd = ["yade-batch", "-j", str(jobs), "--job-threads", "1", "--log", os.path.join(logs, "@.log"),
           os.path.basename(full), script_path]
    print("sweep:", " ".join(shlex.quote(c) for c in cmd), flush=True)
    # yade-batch and its jobs in a process group of their own: a signal to the sweep ends all of them
    proc = subprocess.Popen(cmd, cwd=logs, stdout=subprocess.DEVNULL, start_new_session=True)
    previous = signal.signal(signal.SIGTERM, _terminated)
    try:
        proc.wait()
    finally:
        signal.signal(signal.SIGTERM, previous)
        if proc.poll() is None:
            _end_group(proc)
        os.unlink(full)


class Terminated(Exception):
    """The sweep got SIGTERM."""


def _terminated(signum, frame):
    raise Terminated()


def _end_group(proc, grace_s=10.0):
    """End the process group of ``proc`` (yade-batch and the jobs it started): SIGTERM, then after up to
    ``grace_s`` for yade-batch to go, SIGKILL to whatever of the group is left."""
    try:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(grace_s)
        except subprocess.TimeoutExpired:
            pass
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    proc.wait()


def run(table, script, experiment, results, jobs=2, extra=(), only=None, engine="local", rows=None,
        sbatch_args=(), poll_s=10.0, yade="yade", array_limit=None):
    """Run the table (or the rows named in ``only``); return the descriptions that failed.

    ``rows`` is ``"all"`` or ``"missing"`` (default: ``$SWEEP_ROWS``, else ``all`` for
    the local engine and ``missing`` for slurm); see the module docstring.
    """
    if engine not in ENGINES:
        raise SystemExit(f"sweep: unknown engine {engine!r}; known: {', '.join(ENGINES)}")
    rows = rows or os.environ.get("SWEEP_ROWS") or ("missing" if engine == "slurm" else "all")
    if rows not in ROWS:
        raise SystemExit(f"sweep: --rows must be one of {', '.join(ROWS)}, got {rows!r}")
    results = os.path.abspath(results)
    header, body = prepare(table, results, extra)
    d = header.index("description")
    indices = [i for i, r in enumerate(body) if only is None or r[d] in only]
    if engine == "slurm":  # refuse a table the engine cannot pass on before anything is removed or submitted
        from lib.batch import slurm

        for i in indices:
            slurm.row_words(header, body[i])
            slurm.row_threads(header, body[i])
    if rows == "missing":
        done = [i for i in indices if row_problem(results, experiment, header, body[i], compare_params=True) is None]
        if done:
            print(f"sweep: {len(done)} of {len(indices)} row(s) already done, skipped: "
                  f"{', '.join(body[i][d] for i in done)}", flush=True)
        indices = [i for i in indices if i not in done]
        if not indices:
            print("sweep: nothing to run", flush=True)
            return []
    logs = os.path.join(results, experiment, "logs")
    if engine == "local":
        script_path = script_path_for_batch(script, logs)  # refused before anything is removed or run
    os.makedirs(logs, exist_ok=True)
    for i in indices:  # a stale folder from an earlier run must not pass for this one
        summary = os.path.join(results, experiment, body[i][d], "summary.json")
        if os.path.exists(summary):
            os.unlink(summary)
    details = None
    if engine == "local":
        run_local(header, body, indices, script_path, logs, jobs)
    else:
        details = slurm.run_rows(header, body, indices, os.path.join(ROOT, script), logs,
                                 job_name=f"sweep-{experiment}", yade=yade, extra=tuple(sbatch_args), poll_s=poll_s,
                                 limit=array_limit)
    return report(results, experiment, header, body, indices, details)


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python3 -m lib.batch.sweep", description=__doc__.splitlines()[0])
    parser.add_argument("table")
    parser.add_argument("script")
    parser.add_argument("--experiment", required=True)
    parser.add_argument("--results", default=os.path.join(ROOT, "results"))
    parser.add_argument("--jobs", type=int, default=2, help="parallel yade jobs (local engine)")
    parser.add_argument("--engine", choices=ENGINES, default="local")
    parser.add_argument("--rows", choices=ROWS, default=None,
                        help="all rows, or only those without a valid result (default: $SWEEP_ROWS, else all for "
                             "local, missing for slurm)")
    parser.add_argument("--sbatch-args", default="",
                        help="extra sbatch options, e.g. \"--partition=short --account=proj --time=01:00:00\" "
                             "(after those of $SWEEP_SBATCH_ARGS)")
    parser.add_argument("--poll", type=float, default=float(os.environ.get("SWEEP_POLL_S", 10)),
                        help="seconds between squeue polls (slurm engine; default $SWEEP_POLL_S or 10)")
    parser.add_argument("--yade", default=os.environ.get("SWEEP_YADE", "yade"),
                        help="yade command on the compute nodes (slurm engine; default $SWEEP_YADE or yade)")
    parser.add_argument("--array-limit", type=int, default=int(os.environ.get("SWEEP_ARRAY_LIMIT", 0)) or None,
                        help="at most this many array tasks at once (slurm engine; sbatch --array=...%%N; "
                             "default $SWEEP_ARRAY_LIMIT, else no limit)")
    parser.add_argument("extra", nargs="*", help="name=value added to every row")
    argv = list(sys.argv[1:] if argv is None else argv)
    for i, word in enumerate(argv[:-1]):  # "--sbatch-args --partition=x" would read as a missing value
        if word == "--sbatch-args":
            argv[i:i + 2] = [f"--sbatch-args={argv[i + 1]}"]
            break
    args = parser.parse_intermixed_args(argv)
    sbatch_args = ()
    if args.engine == "slurm":
        from lib.batch import slurm

        sbatch_args = slurm.sbatch_args(args.sbatch_args)
    try:
        failed = run(args.table, args.script, args.experiment, args.results, args.jobs, args.extra,
                     engine=args.engine, rows=args.rows, sbatch_args=sbatch_args, poll_s=args.poll, yade=args.yade,
                     array_limit=args.array_limit)
    except KeyboardInterrupt:
        raise SystemExit("sweep: interrupted (its yade-batch and jobs ended)") from None
    except Terminated:
        raise SystemExit("sweep: terminated (its yade-batch and jobs ended)") from None
    if failed:
        raise SystemExit(f"sweep: {len(failed)} row(s) failed: {', '.join(failed)}")
    print(f"sweep: all rows of {args.table} done")


if __name__ == "__main__":
    main()
