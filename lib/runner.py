"""Running a YADE model in sampled chunks, with progress and blow-up guards.

The scene runs in YADE's C++ loop; a PyRunner samples every ``sample_steps``
steps, so no Python work sits in the per-step path. Between chunks the guards check that the sampled values
are finite, that the kinetic energy stays bounded and that no particle has left
the model region; a failed guard raises :class:`BlowUp`, which the experiment
scripts turn into a clear message and a non-zero exit without a summary.
"""
import builtins
import math
import sys
import time

import numpy as np
from yade import O, utils
from yade.wrapper import PyRunner


class BlowUp(RuntimeError):
    """The simulation became unphysical (NaN, escaping particles, exploding energy)."""


def free_bodies():
    """Bodies that move on their own: spheres outside clumps and the clumps themselves."""
    return [b for b in O.bodies if not b.isClumpMember and b.dynamic]


def check_region(bodies, lower, upper):
    """Raise BlowUp if any of ``bodies`` has a non-finite position or lies outside the box."""
    pos = np.array([tuple(b.state.pos) for b in bodies])
    if not np.all(np.isfinite(pos)):
        raise BlowUp(f"non-finite particle position at iteration {O.iter}")
    out = np.any((pos[:, :2] < lower) | (pos[:, :2] > upper), axis=1)
    if out.any():
        first = bodies[int(np.flatnonzero(out)[0])]
        raise BlowUp(
            f"{int(out.sum())} particle(s) escaped the model region at iteration {O.iter} "
            f"(body {first.id} at {tuple(round(v, 4) for v in first.state.pos)}); the timestep is too "
            f"large or the model is unstable"
        )


def bed_region(model, through_wall_m=0.01, above_m=1.0):
    """The box ((x0, y0), (x1, y1)) that every free body of a bed must stay in: the walls' faces (x = 0, x = length,
    y = 0) moved out by ``through_wall_m``, where no centre can be unless its particle passed through a wall, and
    ``above_m`` over the ballast top (a particle thrown that high is a blow-up)."""
    return ((-through_wall_m, -through_wall_m),
            (model["length_m"] + through_wall_m, model["levels"]["ballast_top"] + above_m))


def check_finite(row):
    bad = [k for k, v in row.items() if isinstance(v, float) and not math.isfinite(v)]
    if bad:
        raise BlowUp(f"non-finite {', '.join(bad)} at iteration {O.iter}")


class Progress:
    """Print one line every ``every_s`` seconds of wall time: quantity, % done, time left."""

    def __init__(self, label, every_s=5.0, stream=None):
        self.label, self.every_s = label, every_s
        self.stream = stream or sys.stdout
        self.start = self.last = time.time()

    def update(self, text, done_fraction):
        now = time.time()
        if now - self.last < self.every_s:
            return
        self.last = now
        elapsed = now - self.start
        left = elapsed * (1 - done_fraction) / done_fraction if done_fraction > 0 else float("nan")
        self.stream.write(f"[{self.label}] {text} | {100 * done_fraction:5.1f}% | iter {O.iter} | "
                          f"{elapsed:6.1f} s elapsed, ~{left:6.1f} s left\n")
        self.stream.flush()


def run_sampled(sample, finished, sample_steps, max_steps, progress=None, progress_of=None,
                region=None, kinetic_limit_J=None, region_every=10):
    """Run until ``finished(rows)`` is true, sampling every ``sample_steps`` steps.

    Sampling is a PyRunner inside the engine loop: ``O.run(n, True)`` in a Python
    loop costs ~40 ms per call in 2023.02a (it polls), far more than the steps.

    Parameters
    ----------
    sample : callable () -> dict
        Values to record now (one row of series.csv).
    finished : callable (list of dict) -> bool
    sample_steps : int or callable () -> int
        Steps between samples; a callable is asked again after every sample (a
        run whose timestepper changes dt can keep an even spacing in time or strain).
    max_steps : int
    progress : Progress or None
    progress_of : callable (row) -> (text, fraction done)
    region : (lower_xy, upper_xy, bodies) or None
        Escape guard, checked every ``region_every`` samples.
    kinetic_limit_J : float or None
        Kinetic energy beyond which the run is declared exploded.

    Returns
    -------
    list of dict
    """
    rows = [sample()]
    failure = []

    def tick():
        try:
            row = sample()
            check_finite(row)
            if kinetic_limit_J is not None:
                ek = utils.kineticEnergy()
                if not math.isfinite(ek) or ek > kinetic_limit_J:
                    raise BlowUp(f"kinetic energy {ek:.3g} J exceeds {kinetic_limit_J:.3g} J at iteration {O.iter}")
            if region is not None and len(rows) % region_every == 0:
                check_region(region[2], region[0], region[1])
            rows.append(row)
            if progress is not None and progress_of is not None:
                progress.update(*progress_of(row))
            if callable(sample_steps):
                engine.iterPeriod = max(1, int(sample_steps()))
            if finished(rows):
                O.pause()
            elif O.iter >= max_steps:
                raise BlowUp(f"no end after {max_steps} steps (the end criterion was never met)")
        except Exception as exc:  # re-raised in the main thread below
            failure.append(exc)
            O.pause()

    builtins._lib_runner_tick = tick
    first = sample_steps() if callable(sample_steps) else sample_steps
    engine = PyRunner(iterPeriod=max(1, int(first)), command="_lib_runner_tick()", label="sampler")
    O.engines = O.engines + [engine]
    try:
        if not finished(rows):
            O.run()
            O.wait()
    finally:
        O.engines = [e for e in O.engines if e is not engine and getattr(e, "label", "") != "sampler"]
        del builtins._lib_runner_tick
    if failure:
        raise failure[0]
    return rows
