"""Calibrate the specimen's stiffness, bond strengths and ductility against the laboratory curve.

`make calibrate-specimen` (or /usr/bin/python3 -m calibration.specimen.calibrate).

What is fitted, and why this way: in a quasi-static bonded-particle model the
whole stress-strain curve scales exactly with a common factor k on every contact
modulus and bond strength (forces scale, displacements do not). The secant
modulus at half the peak hardly depends on the bond ductility d (plastic opening
before a bond breaks), while the peak grows with it (roughly as d**0.3 here).
Raising the strengths alone at fixed moduli moves modulus and peak together
(both ~ q**0.58), so strengths are not the second knob; d is. The two laboratory
targets are the secant modulus at half the peak (88.2 MPa) and the peak stress
(5.37 MPa):

    k <- k * E_lab / E_sim                                   (all moduli and strengths)
    d <- d * (sigma_lab / (sigma_sim * E_lab / E_sim))**(1/beta)
         (beta = dlog sigma / dlog d at fixed k, a secant estimate from the history; 0.3 at first)

With the Cpm bond law (``--bond-law cpm``, lib/specimen.py) the same two steps hold with the
onset strain e0 in place of d: Cpm's tensile strength is E * e0, so k scales the curve as before
(moduli and cohesion), and the peak grows with e0 (beta = 1 at first). Its ductility and shear
damage shape the post-peak branch and are not fitted here (calibration/specimen/README.md says how
they were chosen).

Each step runs the specimen at the study's resolution for every seed given (default: the study's), as
parallel single-thread jobs of one yade-batch table, and uses their mean. The
result is written to parameters.json with a record of how it was obtained.
"""
import argparse
import json
import math
import os
import statistics
import tempfile
import time

from analysis import io, layout, stress_strain
from calibration.specimen import lab_curve
from lib import knobs
from lib.batch import sweep

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))

PARAMETERS = {"cohfrict": os.path.join(HERE, "parameters.json"), "cpm": os.path.join(HERE, "parameters_cpm.json")}
# per bond law: the calibration value that sets the peak at a fixed modulus, a first guess of
# beta = dlog(peak) / dlog(value), and the range the secant estimate of beta is held in. Cpm's peak
# is E x the onset strain to first order, so its beta stays near 1: a four-seed mean scatters by ~5 %,
# and a secant across a small step can otherwise come out near 0 and throw the next step far off.
PEAK_KNOB = {"cohfrict": ("bond_ductility", 0.3, (0.1, 2.0)), "cpm": ("crack_onset_strain", 1.0, (0.5, 2.0))}


def lab_targets():
    curve = lab_curve.lab_curve()
    # the same measure as yade_scripts/specimen.py's of the model (not the lab curve's nearest grid point,
    # which puts the target at 89.5 MPa instead of 88.2)
    return {"peak_stress_MPa": float(curve["stress_MPa"].max()),
            "secant_modulus_at_half_peak_MPa": stress_strain.secant_modulus_at_half_peak(curve["strain"],
                                                                                       curve["stress_MPa"])}


def run_batch(cal, seeds, resolution, results, tag, engine, bond_law):
    """Run one specimen per seed with calibration values ``cal`` through the sweep runner; return their summaries.

    The same runner as every make target (lib/batch/sweep.py): ``engine`` is ``local``
    (yade-batch here) or ``slurm`` (a job array), with the same check of every row.
    """
    with tempfile.TemporaryDirectory() as work:
        table = os.path.join(work, "calibrate.table")
        with open(table, "w") as stream:
            stream.write("description seed resolution bond_law calibration calibration_overrides\n")
            for seed in seeds:
                stream.write(f"{tag}-s{seed} {seed} {resolution!r} {bond_law!r} {os.path.relpath(PARAMETERS[bond_law], ROOT)!r} "
                             f"{json.dumps(cal).replace(' ', '')}\n")
        failed = sweep.run(table, "yade_scripts/specimen.py", "specimen", results, jobs=min(2, len(seeds)),
                           engine=engine, rows="all")
        if failed:
            raise SystemExit(f"calibrate: {len(failed)} of {len(seeds)} specimen runs failed: {', '.join(failed)} "
                             f"(logs in {os.path.join(results, 'specimen', 'logs')})")
    return [io.read_json(layout.summary_path(results, "specimen", f"{tag}-s{seed}")) for seed in seeds]


def study_seeds():
    """The seeds the study runs: yade_scripts/specimen.table's ``seed`` column (ints, in table order)."""
    return [int(row["seed"]) for row in layout.table_rows(layout.TABLE_OF_EXPERIMENT["specimen"])]


def k_total(start, cal):
    """Common scale factor applied so far (moduli and strengths)."""
    return cal[knobs.SPECIMEN_MODULI[0]] / start[knobs.SPECIMEN_MODULI[0]]


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python3 -m calibration.specimen.calibrate", description=__doc__.splitlines()[0])
    parser.add_argument("--resolution", default="default")
    parser.add_argument("--seeds", type=int, nargs="+", default=study_seeds(),
                        help="default: the study's, yade_scripts/specimen.table's seed column")
    parser.add_argument("--iterations", type=int, default=4)
    parser.add_argument("--tolerance", type=float, default=0.03,
                        help="relative, on the peak and on the modulus (the issue asks the peak within 3 %%)")
    parser.add_argument("--bond-law", default="cohfrict", choices=tuple(PEAK_KNOB),
                        help="the bonds' law (yade_scripts/specimen.py bond_law); names the default --start and --output")
    parser.add_argument("--ductility", type=float, help="bond ductility to start from (default: the file's; cohfrict only)")
    parser.add_argument("--results", default=os.path.join(ROOT, "results", "calibration"))
    parser.add_argument("--engine", default=os.environ.get("ENGINE", "local"), choices=("local", "slurm"),
                        help="where the runs go: yade-batch here, or a SLURM job array (docs/cluster.md)")
    parser.add_argument("--start", help="parameter file to start from (default: the bond law's, PARAMETERS)")
    parser.add_argument("--output", help="where to write the calibrated parameters (default: the bond law's)")
    args = parser.parse_args(argv)
    if args.ductility is not None and args.bond_law != "cohfrict":
        parser.error("--ductility is the CohFrict bonds' plastic opening: only with --bond-law cohfrict")
    args.start = args.start or PARAMETERS[args.bond_law]
    args.output = args.output or PARAMETERS[args.bond_law]
    knob, beta_first, (beta_min, beta_max) = PEAK_KNOB[args.bond_law]

    start = {k: v for k, v in io.read_json(args.start).items() if not k.startswith("_")}
    cal = dict(start)
    if args.ductility is not None:
        cal["bond_ductility"] = args.ductility
    target = lab_targets()
    history = []
    for it in range(args.iterations):
        summaries = run_batch(cal, args.seeds, args.resolution, os.path.abspath(args.results), f"it{it}", args.engine,
                              args.bond_law)
        sim = {key: statistics.mean(s[key] for s in summaries) for key in target}
        history.append({"iteration": it, **sim, knob: cal[knob], "scale_k": k_total(start, cal), "seeds": args.seeds})
        err = {key: sim[key] / target[key] - 1 for key in target}
        print(f"calibrate: iteration {it}: peak {sim['peak_stress_MPa']:.3f} MPa ({100 * err['peak_stress_MPa']:+.1f}%), "
              f"modulus {sim['secant_modulus_at_half_peak_MPa']:.1f} MPa ({100 * err['secant_modulus_at_half_peak_MPa']:+.1f}%), "
              f"{knob} {cal[knob]:.4g}", flush=True)
        if all(abs(e) < args.tolerance for e in err.values()):
            break
        if it == args.iterations - 1:
            print(f"calibrate: not within tolerance after {args.iterations} iterations; "
                  "the last values run are written, see _calibrated.history")
            break
        beta = beta_first
        if len(history) >= 2:
            a, b = history[-2], history[-1]
            dlog_d = math.log(b[knob] / a[knob])
            if abs(dlog_d) > 1e-6:
                # peak per unit k, so the common scaling between the two runs drops out
                dlog_peak = math.log((b["peak_stress_MPa"] / b["scale_k"]) / (a["peak_stress_MPa"] / a["scale_k"]))
                beta = min(beta_max, max(beta_min, dlog_peak / dlog_d))
        k = target["secant_modulus_at_half_peak_MPa"] / sim["secant_modulus_at_half_peak_MPa"]
        cal = knobs.apply_specimen(cal, k, 0.0, args.bond_law)  # every modulus and strength x k, the ductility kept
        cal[knob] *= (target["peak_stress_MPa"] / (sim["peak_stress_MPa"] * k)) ** (1.0 / beta)
    record = {
        "_about": io.read_json(args.start).get("_about", ""),
        "_calibrated": {"date_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), "resolution": args.resolution,
                        "bond_law": args.bond_law, "targets": target, "history": history},
    }
    # full precision: the model is chaotic enough that rounding would change the runs reported in _calibrated
    record.update(cal)
    io.write_json(args.output, record)
    print(f"calibrate: wrote {args.output}")


if __name__ == "__main__":
    main()
