"""The SLURM engine of :mod:`lib.batch.sweep`: a batch table as a job array, one array task per row.

Each task runs ``yade -j T -n -x SCRIPT name=value ...`` with its row's cells as
``name=value`` words (the scripts read them through ``lib.params.collect``) and
``run_name=<description>``, with ``OMP_NUM_THREADS=T`` and ``--cpus-per-task=T``
(T = 1 unless the table has a ``!OMP_NUM_THREADS`` column; rows of different T go
into one array each). The task's output goes to ``<logs>/<description>.log``,
SLURM's own messages for the task (time limit, cancellation) to
``<logs>/slurm-<job>_<index>.out``. The array index of a row is its index in the
whole table, so ``--array=1,3`` says which rows a submission holds.

The repository, ``results/`` and its ``cache/`` must be on a filesystem that the
compute nodes share with the submitting host (see docs/cluster.md).
Whether a row succeeded is decided by :mod:`lib.batch.sweep` from its result folder; the
job states collected here only add detail to the failure messages.
"""
import os
import re
import shlex
import signal
import subprocess
import sys
import time

from lib.batch.sweep import literal

SBATCH_ARGS_ENV = "SWEEP_SBATCH_ARGS"  # extra sbatch options (partition, account, time, ...)
THREAD_COLUMNS = ("!OMP_NUM_THREADS", "!THREADS")  # yade-batch's columns for a row's thread count
SKIPPED_COLUMNS = ("description",)  # names the row (run_name, logs); not a script parameter


class SlurmError(RuntimeError):
    """A SLURM command failed (the message holds its output)."""


def row_threads(header, row):
    """The row's thread count (1 unless a ``!OMP_NUM_THREADS``/``!THREADS`` column says otherwise)."""
    description = row[header.index("description")]
    for column in THREAD_COLUMNS:
        if column in header:
            cell = row[header.index(column)]
            if cell in ("*", ""):
                return 1
            value = literal(cell, column, description)
            if not isinstance(value, int) or isinstance(value, bool) or value < 1:
                raise SystemExit(f"sweep: row {description!r}: {column} must be a positive integer, got {cell!r}")
            return value
    return 1


def row_words(header, row):
    """``name=value`` words of one row: every cell but the description, ``!`` columns and ``*`` (script default).

    ``run_name`` is set to the description (yade-batch names the run folder after it
    through ``O.tags``; a plain ``yade -x`` run has no such tag) unless the table has
    a ``run_name`` column.
    """
    description = row[header.index("description")]
    words = []
    for name, cell in zip(header, row):
        if name in SKIPPED_COLUMNS:
            continue
        if name.startswith("!"):
            if name not in THREAD_COLUMNS:
                raise SystemExit(f"sweep: the slurm engine does not support the yade-batch column {name!r} "
                                 f"(only {', '.join(THREAD_COLUMNS)})")
            continue
        if cell == "*":
            continue
        literal(cell, name, description)
        words.append(f"{name}={cell}")
    if "run_name" not in header:
        words.append(f"run_name={description!r}")
    return words


def array_spec(indices):
    """SLURM's ``--array`` list for the indices: runs of consecutive ones as ranges (``0-2,5``)."""
    indices = sorted(set(int(i) for i in indices))
    if not indices:
        raise ValueError("no array indices")
    parts, start, prev = [], indices[0], indices[0]
    for i in indices[1:] + [None]:
        if i is not None and i == prev + 1:
            prev = i
            continue
        parts.append(str(start) if start == prev else f"{start}-{prev}")
        if i is not None:
            start = prev = i
    return ",".join(parts)


def batch_script(tasks, script, logs, yade="yade", threads=1, title=""):
    """The bash script of an array job.

    Parameters
    ----------
    tasks : list of (int, str, list of str)
        Array index, row description and ``name=value`` words, one per row.
    script : str
        The experiment script (absolute path, on the shared filesystem).
    logs : str
        Folder of the per-row logs.
    yade : str
        The yade command on the compute nodes (may be several words, e.g. a wrapper).
    threads : int
        OpenMP threads of every task of this array.
    """
    q = shlex.quote
    lines = ["#!/bin/bash", f"# {title}".rstrip(),
             "# Written by lib.batch.sweep (engine slurm): one array task per table row.",
             "set -u", "unset YADE_BATCH  # a plain yade -x run, not a yade-batch job",
             "unset STUDY_SLOTS  # SLURM schedules the tasks, not make study's pool on the submitting machine",
             f"export OMP_NUM_THREADS={int(threads)}",
             'case "${SLURM_ARRAY_TASK_ID:?not a SLURM array task}" in']
    for index, description, words in tasks:
        lines.append(f"  {int(index)}) desc={q(description)}; args=({' '.join(q(w) for w in words)}) ;;")
    lines += ['  *) echo "sweep: no table row for array index $SLURM_ARRAY_TASK_ID" >&2; exit 97 ;;', "esac",
              f'log={q(logs)}/"$desc".log',
              'exec >"$log" 2>&1',
              'echo "sweep: row $desc, array task ${SLURM_ARRAY_JOB_ID}_${SLURM_ARRAY_TASK_ID} on $(hostname)'
              ' at $(date -u +%Y-%m-%dT%H:%M:%SZ), OMP_NUM_THREADS=$OMP_NUM_THREADS"',
              f"cmd=({yade_words(yade)} -j {int(threads)} -n -x {q(script)})",
              'echo "sweep: ${cmd[*]} ${args[*]}"',
              '"${cmd[@]}" "${args[@]}"',
              "status=$?",
              'echo "sweep: row $desc exit status $status"',
              "exit $status", ""]
    return "\n".join(lines)


def yade_words(yade):
    return " ".join(shlex.quote(w) for w in shlex.split(yade))


def sbatch_args(cli=None, environ=None):
    """Extra sbatch options: ``$SWEEP_SBATCH_ARGS`` first, then ``--sbatch-args`` (later options win in sbatch)."""
    environ = os.environ if environ is None else environ
    return shlex.split(environ.get(SBATCH_ARGS_ENV, "")) + shlex.split(cli or "")


def _run(cmd, check=True):
    out = subprocess.run(cmd, capture_output=True, text=True)
    if check and out.returncode != 0:
        raise SlurmError(f"{' '.join(shlex.quote(c) for c in cmd)} exited {out.returncode}: "
                         f"{(out.stderr or out.stdout).strip()}")
    return out


def submit(script_path, indices, job_name, logs, threads=1, extra=(), limit=None):
    """Submit the array (at most ``limit`` tasks at once, if given); return its job id.

    The command, with its ``--array`` list, is printed.
    """
    spec = array_spec(indices) + (f"%{int(limit)}" if limit else "")
    cmd = ["sbatch", "--parsable", f"--job-name={job_name}", f"--array={spec}", "--ntasks=1",
           f"--cpus-per-task={int(threads)}", f"--output={os.path.join(logs, 'slurm-%A_%a.out')}",
           f"--chdir={logs}", *extra, script_path]
    print("sweep: slurm:", " ".join(shlex.quote(c) for c in cmd), flush=True)
    out = _run(cmd)
    job = out.stdout.strip().split(";")[0]
    if not job.isdigit():
        raise SlurmError(f"sbatch printed no job id: {out.stdout!r} {out.stderr!r}")
    return job


def queued_tasks(job):
    """{state: count} of the job's tasks still known to squeue ({} once none is left); None if squeue failed."""
    out = _run(["squeue", "-h", "-r", "-j", job, "-o", "%T|%r"], check=False)
    if out.returncode != 0:
        if "Invalid job id" in out.stderr:  # finished and already purged from the controller
            return {}
        return None
    counts = {}
    for line in out.stdout.splitlines():
        state, _, reason = line.strip().partition("|")
        if not state:
            continue
        key = state.lower() + (f" ({reason})" if state == "PENDING" and reason not in ("", "None") else "")
        counts[key] = counts.get(key, 0) + 1
    return counts


def wait(jobs, poll_s=10.0, give_up_s=3600.0):
    """Block until no task of the jobs is pending or running; print the counts when they change.

    squeue failing (a busy controller) is retried for up to ``give_up_s`` in a row.
    """
    last, failing_since = None, None
    while True:
        counts, ok = {}, True
        for job in jobs:
            c = queued_tasks(job)
            if c is None:
                ok = False
                break
            for state, n in c.items():
                counts[state] = counts.get(state, 0) + n
        if not ok:
            failing_since = failing_since or time.time()
            if time.time() - failing_since > give_up_s:
                raise SlurmError(f"squeue kept failing for {give_up_s:.0f} s; jobs {', '.join(jobs)} may still run")
            time.sleep(poll_s)
            continue
        failing_since = None
        if not counts:
            return
        text = ", ".join(f"{n} {state}" for state, n in sorted(counts.items()))
        if text != last:
            print(f"sweep: slurm: job {','.join(jobs)}: {text}", flush=True)
            last = text
        time.sleep(poll_s)


def task_states(job):
    """{array index: (state, exit code)} of a finished array, from sacct or else scontrol ({} if neither knows)."""
    out = _run(["sacct", "-n", "-P", "-X", "-j", job, "-o", "JobID,State,ExitCode"], check=False)
    states = {}
    if out.returncode == 0:
        for line in out.stdout.splitlines():
            parts = line.split("|")
            if len(parts) == 3 and "_" in parts[0]:
                index = parts[0].split("_", 1)[1]
                if index.isdigit():
                    states[int(index)] = (parts[1].split()[0], parts[2])
    if states:
        return states
    out = _run(["scontrol", "-o", "show", "job", job], check=False)
    if out.returncode == 0:
        for line in out.stdout.splitlines():
            index = re.search(r"\bArrayTaskId=(\d+)\b", line)
            state = re.search(r"\bJobState=(\S+)", line)
            code = re.search(r"\bExitCode=(\S+)", line)
            if index and state:
                states[int(index.group(1))] = (state.group(1), code.group(1) if code else "?")
    return states


def cancel(jobs):
    if jobs:
        _run(["scancel", *jobs], check=False)
        print(f"sweep: slurm: cancelled job {','.join(jobs)}", file=sys.stderr, flush=True)


def _terminate(signum, frame):
    raise SystemExit(128 + signum)  # so that run_rows cancels its jobs


def run_rows(header, body, indices, script, logs, job_name, yade="yade", extra=(), poll_s=10.0, limit=None):
    """Run the rows ``indices`` of the table as array jobs and wait for them.

    Returns ``{index: (job id, state, exit code)}``; state and exit code are ``"?"``
    where SLURM no longer knows them. An interrupt (Ctrl-C, SIGTERM) cancels the jobs.
    """
    d = header.index("description")
    groups = {}
    for i in indices:
        groups.setdefault(row_threads(header, body[i]), []).append(i)
    jobs, job_of = [], {}
    stamp = time.strftime("%Y%m%dT%H%M%S")
    try:
        previous = signal.signal(signal.SIGTERM, _terminate)
    except ValueError:  # not the main thread: leave SIGTERM alone
        previous = None
    try:
        for threads, group in sorted(groups.items()):
            tasks = [(i, body[i][d], row_words(header, body[i])) for i in group]
            path = os.path.join(logs, f"{job_name}-{stamp}-{os.getpid()}-t{threads}.sbatch")
            with open(path, "w") as stream:
                stream.write(batch_script(tasks, script, logs, yade, threads, title=f"{job_name}: {len(tasks)} row(s)"))
            job = submit(path, group, job_name, logs, threads, extra, limit)
            jobs.append(job)
            names = ", ".join(body[i][d] for i in group)
            print(f"sweep: slurm: submitted array job {job} with {len(group)} task(s) "
                  f"(--array={array_spec(group)}): {names}", flush=True)
            job_of.update({i: job for i in group})
        wait(jobs, poll_s)
    except BaseException:
        cancel(jobs)
        raise
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
    states = {}
    for job in jobs:
        states[job] = task_states(job)
    for i, job in job_of.items():  # SLURM's own output of a task is kept only when it said something
        out = os.path.join(logs, f"slurm-{job}_{i}.out")
        if os.path.exists(out) and os.path.getsize(out) == 0:
            os.unlink(out)
    result = {}
    for i, job in job_of.items():
        state, code = states[job].get(i, ("?", "?"))
        result[i] = (job, state, code)
    counts = {}
    for _, state, _ in result.values():
        counts[state] = counts.get(state, 0) + 1
    print("sweep: slurm: finished: " + ", ".join(f"{n} {s}" for s, n in sorted(counts.items())), flush=True)
    return result
