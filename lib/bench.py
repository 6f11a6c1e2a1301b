"""`make bench`: speed figures of the models, printed and written to results/bench.json.

Runs under /usr/bin/python3 and starts yade for each measurement (one process at
a time, single-threaded, so figures are comparable):

- specimen at default resolution: particle-steps per second of the loading
  phase, dt as a fraction of the critical step (the GlobalStiffnessTimeStepper
  estimate) and of the P-wave step, and the ratio of the script's time per step
  to a bare YADE loop over the same bodies and engines (goal <= 1.10);
- resistance and track (Eq. 2, one cycle) at default resolution on the 16 cm
  bed: particle-steps per second, dt, and the bed's build time (the settled bed
  comes from the cache: `make bench` copies the shipped beds of calibration/bed/settled there);
- the 3-row thickness table (one Eq. 2 cycle per row) with 2 parallel
  single-thread jobs against 1 job (goal: >= 1.7x faster);
- the wall time of the last `make study` (results/study_wall_time.json; goal
  <= 30 minutes on 2 cores).
"""
import argparse
import json
import os
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from lib import sweep  # noqa: E402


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
    yade("yade_scripts/resistance.py", f"resolution={resolution}", "run_name=bench", f"results_dir={results}")
    yade("yade_scripts/track.py", f"resolution={resolution}", "run_name=bench", "cycles=1", f"results_dir={results}")
    out = {}
    for experiment in ("resistance", "track"):
        s = _summary(results, experiment, "bench")
        out[experiment] = {"resolution": resolution, "particle_steps_per_s": s["particle_steps_per_s"],
                           "dt_s": s["dt_s"], "dt_over_critical": s["dt_over_critical"], "steps": s["steps"],
                           "bed_from_cache": s["settled_from_cache"], "build_time_s": s["build_time_s"],
                           "loop_time_s": s["loop_time_s"], "wall_time_s": s["wall_time_s"]}
    return out


def bench_parallel_sweep(results, resolution="default"):
    """The thickness table with one Eq. 2 cycle per row, 2 jobs against 1 (the beds from the cache if there)."""
    times = {}
    for jobs in (2, 1):
        folder = os.path.join(results, f"bench-sweep-j{jobs}")
        start = time.time()
        cmd = [sys.executable, "-m", "lib.sweep", "yade_scripts/thickness.table", "yade_scripts/track.py",
               "--experiment", "thickness", "--results", folder, "--jobs", str(jobs), f"resolution='{resolution}'",
               "experiment='thickness'", "cycles=1", f"cache_dir='{os.path.join(results, 'cache')}'"]
        out = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
        if out.returncode != 0:
            sys.stderr.write(out.stdout[-3000:] + out.stderr[-3000:])
            raise SystemExit(f"bench: {' '.join(cmd)} failed with exit status {out.returncode}")
        times[jobs] = time.time() - start
    return {"rows": 3, "wall_time_2_jobs_s": times[2], "wall_time_1_job_s": times[1],
            "speedup": times[1] / times[2], "goal_speedup": 1.7}


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python3 -m lib.bench", description=__doc__.splitlines()[0])
    parser.add_argument("--results", default="results")
    args = parser.parse_args(argv)
    results = args.results if os.path.isabs(args.results) else os.path.join(ROOT, args.results)
    figures = {"date_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}
    figures["specimen"] = bench_specimen(results)
    figures.update(bench_bed_runs(results))
    figures["thickness_sweep"] = bench_parallel_sweep(results)
    study = os.path.join(results, "study_wall_time.json")
    if os.path.exists(study):
        with open(study) as stream:
            figures["study"] = dict(json.load(stream), goal_wall_time_s=1800.0)
    else:
        figures["study"] = {"wall_time_s": "missing: run `make study` first"}
    for name, block in figures.items():
        if isinstance(block, dict):
            print(f"[{name}]")
            for key, value in block.items():
                print(f"  {key:>24}: {value:.4g}" if isinstance(value, float) else f"  {key:>24}: {value}")
    sys.path.insert(0, ROOT)
    from analysis import io

    io.write_json(os.path.join(results, "bench.json"), figures)
    print(f"wrote {os.path.join(results, 'bench.json')}")


if __name__ == "__main__":
    main()
