"""`make bench`: speed figures of the models, printed and written to results/bench.json.

Runs under /usr/bin/python3 and starts yade for each measurement (one process at
a time, single-threaded, so figures are comparable; ``--parts`` picks some):

- specimen at default resolution: particle-steps per second of the loading
  phase, dt as a fraction of the critical step (the GlobalStiffnessTimeStepper
  estimate) and of the P-wave step, and the ratio of the script's time per step
  to a bare YADE loop over the same bodies and engines (goal <= 1.10);
- resistance and track (Eq. 2, one cycle) at default resolution on the 16 cm
  bed: particle-steps per second, dt, and the bed's build time (the settled bed
  comes from the cache: `make bench` copies the shipped beds of calibration/bed/settled there);
  the resistance pushes at the loop's screening 0.02 m/s (a step costs the same at
  any rate; the study's 1 mm/s push is ~20x the steps);
- the 3-row thickness table (one Eq. 2 cycle per row) with 2 parallel
  single-thread jobs against 1 job (goal: >= 1.7x faster), in the order 1, 2, 2, 1
  jobs so that a drift in the machine's speed cancels, with the bound that
  single-thread rows on 2 slots can reach;
- the wall time of the last `make study` (results/study_wall_time.json; goal
  <= 65 minutes on 2 cores: its 1 mm/s resistance push alone is 45-60 min of one core).
"""
import argparse
import json
import os
import shutil
import subprocess
import sys
import time

from analysis import io
from lib.batch import sweep

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))  # lib/batch/ -> the checkout


def yade(script, *args):
    return sweep.run_script(script, *args, who="bench")


def bench_specimen(results, resolution="default"):
    run = f"bench-{resolution}"
    yade("yade_scripts/specimen.py", f"resolution={resolution}", f"run_name={run}", f"results_dir={results}")
    with open(os.path.join(results, "specimen", run, "summary.json")) as stream:
        summary = json.load(stream)
    with open(os.path.join(results, "specimen", run, "params.json")) as stream:
        used = json.load(stream)["parameters"]
    steps = summary["steps"]  # the same steps: later steps cost more (broken bonds, new contacts)
    line = [ln for ln in yade("yade_scripts/specimen.py", f"resolution={resolution}", f"seed={used['seed']}",
                              f"bench_bare_steps={steps}").splitlines() if ln.startswith("BENCH ")][-1]
    bare = json.loads(line[len("BENCH "):])
    script_per_step = summary["loop_time_s"] / summary["steps"]
    return {
        "resolution": resolution,
        "bodies": bare["bodies"],
        "steps": summary["steps"],
        "particle_steps_per_s": summary["particle_steps_per_s"],
        "dt_s": summary["dt_s"],
        "dt_over_critical": summary["dt_over_critical"],
        "dt_over_pwave": summary["dt_s"] / bare["pwave_dt_s"],
        "script_time_per_step_s": script_per_step,
        "bare_time_per_step_s": bare["bare_time_per_step_s"],
        "script_over_bare": script_per_step / bare["bare_time_per_step_s"],
        "goal_script_over_bare": 1.10,
        "wall_time_s": summary["wall_time_s"],
    }


def _summary(results, experiment, run):
    with open(os.path.join(results, experiment, run, "summary.json")) as stream:
        return json.load(stream)


def bench_bed_runs(results, resolution="default"):
    yade("yade_scripts/resistance.py", f"resolution={resolution}", "run_name=bench", "push_speed_m_s=0.02",
         f"results_dir={results}")
    yade("yade_scripts/track.py", f"resolution={resolution}", "run_name=bench", "cycles=1", f"results_dir={results}")
    out = {}
    for experiment in ("resistance", "track"):
        s = _summary(results, experiment, "bench")
        out[experiment] = {"resolution": resolution, "particle_steps_per_s": s["particle_steps_per_s"],
                           "dt_s": s["dt_s"], "dt_over_critical": s["dt_over_critical"], "steps": s["steps"],
                           "bed_from_cache": s["settled_from_cache"], "build_time_s": s["build_time_s"],
                           "loop_time_s": s["loop_time_s"], "wall_time_s": s["wall_time_s"]}
    return out


def best_makespan_s(row_times_s, slots):
    """Shortest wall time (s) in which single-thread rows of ``row_times_s`` (s) can run on ``slots`` slots.

    Exhaustive over the rows' assignments (a table has a handful of rows), so it is the bound of any
    scheduler: ``sum(row_times_s) / best_makespan_s(...)`` is the largest speedup that running the rows
    side by side can give, if each row takes as long beside another as alone.
    """
    times = [float(t) for t in row_times_s]
    if not times or slots < 1 or any(not t >= 0 for t in times):
        raise ValueError(f"best_makespan_s: need row times >= 0 and slots >= 1, got {row_times_s}, {slots}")
    best = [sum(times)]

    def place(i, loads):
        if max(loads) >= best[0]:
            return
        if i == len(times):
            best[0] = max(loads)
            return
        for k in range(slots):
            if k and loads[k] == loads[k - 1]:
                continue  # the same partial schedule as slot k-1
            loads[k] += times[i]
            place(i + 1, loads)
            loads[k] -= times[i]

    place(0, [0.0] * slots)
    return best[0]


def drift_cancelling_speedup(serial_s, parallel_s):
    """Speedup of the parallel runs over the serial ones, measured in the order serial, parallel, parallel, serial.

    Parameters
    ----------
    serial_s, parallel_s : pair of float
        Wall times (s) of the first and second serial pass, and of the first and second parallel pass.

    Returns
    -------
    dict
        ``speedup`` = sum(serial_s) / sum(parallel_s), which cancels a machine speed that changes
        linearly over the four passes, and ``machine_speed_change`` = serial_s[1] / serial_s[0] - 1, the
        change in the serial pass's time between the start and the end of the measurement.
    """
    if len(serial_s) != 2 or len(parallel_s) != 2 or min(*serial_s, *parallel_s) <= 0:
        raise ValueError(f"drift_cancelling_speedup: need two positive times each, got {serial_s}, {parallel_s}")
    return {"speedup": sum(serial_s) / sum(parallel_s), "machine_speed_change": serial_s[1] / serial_s[0] - 1.0}


def _sweep_once(results, folder, jobs, resolution):
    start = time.time()
    cmd = [sys.executable, "-m", "lib.batch.sweep", "yade_scripts/thickness.table", "yade_scripts/track.py",
           "--experiment", "thickness", "--results", folder, "--jobs", str(jobs), f"resolution='{resolution}'",
           "experiment='thickness'", "cycles=1", f"cache_dir='{os.path.join(results, 'cache')}'"]
    if os.path.exists(folder):
        shutil.rmtree(folder)  # a sweep skips rows it finds done: each pass must run every row
    out = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
    if out.returncode != 0:
        sys.stderr.write(out.stdout[-3000:] + out.stderr[-3000:])
        raise SystemExit(f"bench: {' '.join(cmd)} failed with exit status {out.returncode}")
    wall = time.time() - start
    runs = os.path.join(folder, "thickness")
    rows = {row: _summary(folder, "thickness", row)["wall_time_s"] for row in sorted(os.listdir(runs))
            if os.path.exists(os.path.join(runs, row, "summary.json"))}  # the row folders, not logs/
    return wall, rows


def bench_parallel_sweep(results, resolution="default"):
    """The thickness table with one Eq. 2 cycle per row, 2 jobs against 1 (the beds from the cache if there).

    The passes run 1 job, 2 jobs, 2 jobs, 1 job: the speed of these shared virtual machines drifts by
    tens of percent within minutes, and this order cancels a linear drift (``drift_cancelling_speedup``).
    The serial passes' row times give the bound that single-thread rows on 2 slots can reach.
    """
    serial, parallel, row_times = [], [], {}
    for n, jobs in enumerate((1, 2, 2, 1)):
        wall, rows = _sweep_once(results, os.path.join(results, f"bench-sweep-{n + 1}-j{jobs}"), jobs, resolution)
        (serial if jobs == 1 else parallel).append(wall)
        row_times[f"pass{n + 1}_j{jobs}"] = rows
    figures = drift_cancelling_speedup(serial, parallel)
    first_serial_rows = list(row_times["pass1_j1"].values())
    return {"rows": len(first_serial_rows), "passes": "1 job, 2 jobs, 2 jobs, 1 job",
            "wall_time_1_job_s": serial, "wall_time_2_jobs_s": parallel,
            "speedup": figures["speedup"], "goal_speedup": 1.7,
            "bound_speedup_single_thread_rows": sum(first_serial_rows) / best_makespan_s(first_serial_rows, 2),
            "machine_speed_change": figures["machine_speed_change"], "row_wall_time_s": row_times}


PARTS = ("specimen", "bed_runs", "thickness_sweep", "study")


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python3 -m lib.batch.bench", description=__doc__.splitlines()[0])
    parser.add_argument("--results", default="results")
    parser.add_argument("--parts", default=",".join(PARTS),
                        help=f"comma-separated, of {', '.join(PARTS)} (default: all); bench.json holds those measured")
    args = parser.parse_args(argv)
    parts = [p for p in args.parts.split(",") if p]
    unknown = sorted(set(parts) - set(PARTS))
    if unknown or not parts:
        parser.error(f"--parts: unknown part(s) {', '.join(unknown) or '(none given)'}; known: {', '.join(PARTS)}")
    results = args.results if os.path.isabs(args.results) else os.path.join(ROOT, args.results)
    figures = {"date_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), "parts": parts}
    if "specimen" in parts:
        figures["specimen"] = bench_specimen(results)
    if "bed_runs" in parts:
        figures.update(bench_bed_runs(results))
    if "thickness_sweep" in parts:
        figures["thickness_sweep"] = bench_parallel_sweep(results)
    study = os.path.join(results, "study_wall_time.json")
    if "study" in parts:
        if os.path.exists(study):
            with open(study) as stream:
                figures["study"] = dict(json.load(stream), goal_wall_time_s=3900.0)
        else:
            figures["study"] = {"wall_time_s": "missing: run `make study` first"}
    for name, block in figures.items():
        if isinstance(block, dict):
            print(f"[{name}]")
            for key, value in block.items():
                print(f"  {key:>24}: {value:.4g}" if isinstance(value, float) else f"  {key:>24}: {value}")
    io.write_json(os.path.join(results, "bench.json"), figures)
    print(f"wrote {os.path.join(results, 'bench.json')}")


if __name__ == "__main__":
    main()
