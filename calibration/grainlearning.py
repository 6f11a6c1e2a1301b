"""GrainLearning drives the package's experiments: the contract per experiment, a callback, a posterior.

GrainLearning (PyPI ``grainlearning``, the DEM community's Bayesian calibration toolbox) samples
parameters, writes them as a yade-batch table, lets a callback run the table, and reads back per sample
``<description>_sim.txt`` / ``_param.txt``. Here:

- :data:`CONTRACTS`: per experiment the script, the calibrated knobs (flat numeric script parameters,
  ``lib/knobs.py``) with units and bounds, the control and observed columns, and the reference curve;
  :func:`reference_file` writes the reference in GrainLearning's format (space-separated, ``# `` header);
- :func:`callback`: runs GrainLearning's table through the package's own sweep runner
  (``lib/batch/sweep.py``: one single-thread yade job per row, every row's result checked), the scripts
  writing their observations with ``observations='grainlearning'`` (``lib/observations.py``), so a
  failed row fails the calibration instead of being read as missing data;
- :func:`posterior`: the posterior's mean and standard deviation per parameter, and the samples.

``make calibrate-bayes EXPERIMENT=specimen [RESOLUTION=default] [GL_SAMPLES=..] [GL_ITERATIONS=..]`` makes
GrainLearning's venv (``.venv-gl``, with the system site packages, so Debian's numpy, scipy and pandas are
used) and runs :func:`main` in it, writing ``results/calibration/<experiment>/``. This module imports
grainlearning only in :func:`main`; the yade scripts never do (yade runs Debian's interpreter).

Experiments (:data:`CONTRACTS`): the specimen against the laboratory curve; the resistance against the
in-situ curve, pushed at the closed loop's screening rate (each sample is a push: at the paper's 1 mm/s
one costs 45-60 min at default resolution); the track, on the 16 cm bed under Eq. 2, against the paper's
Table 4 velocity fits of the four layers (a reference, not measured data: calibration/track/README.md),
leaving out the instants where a fitted velocity is below 5 % of its peak.
"""
import argparse
import json
import os
import shutil
import sys
from dataclasses import dataclass

import numpy as np
import pandas as pd

from analysis.io import write_json
from calibration import loop
from calibration.track import table4
from lib import bed_ranges, knobs, observations
from lib.batch import sweep

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# The version the package is tested with: one home, the venv's requirements file (make gl-venv).
REQUIREMENTS = os.path.join(ROOT, "calibration", "grainlearning-requirements.txt")
with open(REQUIREMENTS) as _stream:
    GRAINLEARNING_VERSION = _stream.read().strip().split("==")[1]


@dataclass(frozen=True)
class Parameter:
    """A calibrated knob: script parameter ``name`` in ``unit``, searched in [low, high]."""

    name: str
    unit: str
    low: float
    high: float
    meaning: str


@dataclass(frozen=True)
class Contract:
    """What GrainLearning needs to drive one experiment."""

    experiment: str
    script: str
    parameters: tuple
    control: str
    observed: tuple
    reference: str  # CSV in the repository with the control and observed columns, or where the curve comes from
    fixed: tuple = ()  # name=value words every sample runs with
    frame: object = None  # () -> the reference DataFrame, when it is not the CSV ``reference``
    floor_fraction: float = 0.0  # lib/observations.reference_rows

    def system(self, folder, num_samples):
        """The ``system`` entry of ``BayesianCalibration.from_dict`` (without ``system_type``)."""
        return {"param_names": [q.name for q in self.parameters], "param_min": [q.low for q in self.parameters],
                "param_max": [q.high for q in self.parameters], "num_samples": int(num_samples),
                "obs_data_file": reference_file(self, folder), "obs_names": list(self.observed),
                "ctrl_name": self.control, "sim_name": self.experiment,
                "sim_data_dir": os.path.join(os.path.abspath(folder), "sim_data"), "sim_data_file_ext": ".txt"}


def _switch(name, meaning=None):
    """A closed-loop switch (calibration/loop.SWITCHES) as a knob: its bounds and unit, one home."""
    s = loop.SWITCHES[name]
    return Parameter(name, s.unit, float(s.bounds[0]), float(s.bounds[1]), meaning or s.mechanism)


_FRICTION = Parameter("ballast_friction", "-", *bed_ranges.BALLAST_FRICTION_BOUNDS,
                      "the ballast's contact friction coefficient, set on the settled bed")
CONTRACTS = {
    "specimen": Contract(
        "specimen", "yade_scripts/specimen.py",
        (Parameter("stiffness_strength_factor", "-", 0.6, 1.6,
                   "x every contact modulus and bond strength of calibration/specimen/parameters.json"),
         Parameter("bond_ductility", "-", 0.05, 0.5, "the bonds' plastic opening before they break (ratio)")),
        "strain", ("stress_MPa",), observations.REFERENCE_CURVES["specimen"]),
    "resistance": Contract(
        "resistance", "yade_scripts/resistance.py",
        (_FRICTION, _switch("shoulder_pressure_coefficient"), _switch("sleeper_uplift_stiffness_kN_mm")),
        "displacement_mm", ("resistance_kN",), observations.REFERENCE_CURVES["resistance"],
        fixed=(f"push_speed_m_s={loop.SCREENING_PUSH_SPEED_M_S}",)),
    "track": Contract(
        "track", "yade_scripts/track.py", (_FRICTION, _switch("ballast_viscous_damping")),
        "time_s", tuple(table4.reference_columns()), "calibration/track/table4.py (Table 4's fits, sampled)",
        fixed=("asphalt_thickness_m=0.16", "load='eq2'", "cycles=3", "frequency_hz=10.0"),
        frame=table4.reference_curves, floor_fraction=table4.CALIBRATION_FLOOR_FRACTION),
}
for _c in CONTRACTS.values():  # every contract's knobs are its script's (lib/knobs.KNOBS)
    assert tuple(q.name for q in _c.parameters) == knobs.KNOBS[_c.experiment], _c.experiment


def contract(experiment):
    """The contract of ``experiment``; a clear error for an unknown one."""
    if experiment in CONTRACTS:
        return CONTRACTS[experiment]
    raise SystemExit(f"calibrate-bayes: unknown experiment {experiment!r}; known: {', '.join(CONTRACTS)}")


def reference_file(c, folder):
    """Write the reference curve in GrainLearning's format into ``folder``; returns its path.

    ``<folder>/<experiment>_reference.txt``: a ``# `` header of the control and observed names, then
    space-separated rows (the CSV's text columns, e.g. the lab curve's ``stage``, are left out:
    GrainLearning would read them as NaN). Its rows are :func:`lib.observations.reference_rows`, the
    grid the scripts write their observations on.
    """
    frame = c.frame() if c.frame is not None else pd.read_csv(os.path.join(ROOT, c.reference))
    missing = [n for n in (c.control, *c.observed) if n not in frame.columns]
    if missing:
        raise SystemExit(f"calibrate-bayes: {c.reference} has no column {missing}")
    frame = observations.reference_rows(frame, c.control, c.observed, c.floor_fraction)
    os.makedirs(folder, exist_ok=True)
    path = os.path.join(os.path.abspath(folder), f"{c.experiment}_reference.txt")
    observations.write_table(path, (c.control, *c.observed), frame[[c.control, *c.observed]].to_numpy(float))
    return path


def callback(c, resolution, results, jobs=2, extra=()):
    """GrainLearning's callback: run the iteration's table through ``lib.batch.sweep``; a failed row raises.

    Every row runs ``c.script`` with ``resolution``, ``observations='grainlearning'`` and ``obs_dir`` =
    the iteration's folder, so the observation files land where GrainLearning reads them; the runs'
    own results go to ``results/<experiment>/<description>/``.
    """
    def run(calibration):
        system = calibration.system
        failed = sweep.run(system.param_data_file, c.script, c.experiment, results, jobs=jobs,
                           extra=(f"resolution={resolution!r}", "observations='grainlearning'",
                                  f"obs_dir={os.path.abspath(system.sim_data_sub_dir)!r}", *c.fixed, *extra))
        if failed:
            raise RuntimeError(f"calibrate-bayes: {len(failed)} sample(s) failed: {', '.join(failed)} "
                               f"(logs in {os.path.join(results, c.experiment, 'logs')})")
    return run


def posterior(calibration):
    """The last iteration's posterior: per parameter its mean and SD, and the weighted samples.

    Returns
    -------
    dict
        ``parameters``: {name: {mean, sd, low, high, pinned}} (``pinned``: SD below
        ``calibration.loop.PINNED_FRACTION`` of the searched range, from at least
        ``MIN_EFFECTIVE_SAMPLES`` effective samples), ``effective_sample_size``: 1 / sum(w^2) of the
        weights, ``samples``: rows of parameter values with their posterior weight, ``most_probable``:
        the sample of largest weight.
    """
    system = calibration.system
    weights = np.asarray(calibration.inference.posterior, float)
    weights = weights / weights.sum()
    data = np.asarray(system.param_data, float)
    mean = weights @ data
    sd = np.sqrt(weights @ (data - mean) ** 2)
    ess = float(1.0 / np.sum(weights ** 2))
    out = {}
    for i, name in enumerate(system.param_names):
        low, high = system.param_min[i], system.param_max[i]
        out[name] = {"mean": float(mean[i]), "sd": float(sd[i]), "low": float(low), "high": float(high),
                     "pinned": bool(sd[i] < loop.PINNED_FRACTION * (high - low) and ess >= MIN_EFFECTIVE_SAMPLES)}
    samples = [dict(zip(system.param_names, map(float, row)), weight=float(w)) for row, w in zip(data, weights)]
    return {"parameters": out, "effective_sample_size": ess, "samples": samples,
            "most_probable": dict(zip(system.param_names, map(float, data[int(np.argmax(weights))])))}


# A posterior that rests on one sample (its weight near 1) has a small SD because the others weigh nothing,
# not because the data narrow the parameter: "pinned" needs at least two effective samples.
MIN_EFFECTIVE_SAMPLES = 2.0


def figure(post, path):
    """The posterior: each sample's parameters, dot size by weight, the mean +- SD as a cross."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(post["parameters"])
    fig, ax = plt.subplots(figsize=(5, 4))
    xs = [s[names[0]] for s in post["samples"]]
    ys = [s[names[1]] for s in post["samples"]] if len(names) > 1 else [0.0] * len(xs)
    w = np.array([s["weight"] for s in post["samples"]])
    ax.scatter(xs, ys, s=10 + 400 * w / max(w.max(), 1e-300), alpha=0.6, label="samples (size: posterior weight)")
    p0 = post["parameters"][names[0]]
    p1 = post["parameters"][names[1]] if len(names) > 1 else {"mean": 0.0, "sd": 0.0}
    ax.errorbar([p0["mean"]], [p1["mean"]], xerr=[p0["sd"]], yerr=[p1["sd"]], color="k", capsize=4,
                label="posterior mean ± SD")
    ax.set_xlabel(names[0])
    if len(names) > 1:
        ax.set_ylabel(names[1])
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python3 -m calibration.grainlearning",
                                     description="Bayesian calibration of an experiment with GrainLearning.")
    parser.add_argument("--experiment", required=True, help=f"one of {', '.join(CONTRACTS)}")
    parser.add_argument("--resolution", default="default", choices=("smoke", "default", "paper"))
    parser.add_argument("--samples", type=int, default=10, help="samples per iteration (default 10)")
    parser.add_argument("--iterations", type=int, default=3, help="GrainLearning iterations (default 3)")
    parser.add_argument("--jobs", type=int, default=2, help="single-thread yade jobs at once")
    parser.add_argument("--results", default=os.path.join(ROOT, "results"), help="results folder")
    parser.add_argument("--ess-target", type=float, default=0.3, help="GrainLearning's effective sample size target")
    args = parser.parse_args(argv)
    c = contract(args.experiment)
    if args.samples < 2 or args.iterations < 1:
        raise SystemExit("calibrate-bayes: --samples must be >= 2 and --iterations >= 1")
    try:
        from grainlearning import BayesianCalibration
        from grainlearning.dynamic_systems import IODynamicSystem
    except ImportError:
        raise SystemExit("calibrate-bayes: grainlearning is not installed here; `make calibrate-bayes` makes its venv "
                         f"(.venv-gl, grainlearning=={GRAINLEARNING_VERSION})") from None
    results = os.path.abspath(args.results)
    out = os.path.join(results, "calibration", c.experiment)
    if os.path.exists(out):
        shutil.rmtree(out)  # a calibration is redone whole: GrainLearning would otherwise back up and mix
    os.makedirs(out)
    here = os.getcwd()
    os.chdir(out)  # GrainLearning writes its tables in the working folder
    try:
        calibration = BayesianCalibration.from_dict({
            "num_iter": args.iterations, "callback": callback(c, args.resolution, results, args.jobs),
            "system": {"system_type": IODynamicSystem, **c.system(out, args.samples)},
            "inference": {"Bayes_filter": {"ess_target": args.ess_target}, "sampling": {"max_num_components": 1}},
            "save_fig": -1, "threads": 1})
        calibration.run()
    finally:
        os.chdir(here)
    post = posterior(calibration)
    record = {"experiment": c.experiment, "resolution": args.resolution, "samples_per_iteration": args.samples,
              "iterations_run": len(calibration.inference.sigma_list), "ess_target": args.ess_target,
              "grainlearning": GRAINLEARNING_VERSION, "reference": c.reference,
              "units": {q.name: q.unit for q in c.parameters}, **post}
    write_json(os.path.join(out, "posterior.json"), {k: v for k, v in record.items() if k != "samples"})
    pd.DataFrame(post["samples"]).to_csv(os.path.join(out, "samples.csv"), index=False)
    figure(post, os.path.join(out, "posterior.png"))
    for name, q in post["parameters"].items():
        print(f"calibrate-bayes: {name} = {q['mean']:.4g} ± {q['sd']:.2g} ({'pinned' if q['pinned'] else 'not pinned'} "
              f"by the data in [{q['low']:g}, {q['high']:g}])")
    print(f"calibrate-bayes: the posterior rests on {post['effective_sample_size']:.2f} effective samples of "
          f"{len(post['samples'])}")
    print(f"calibrate-bayes: wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
