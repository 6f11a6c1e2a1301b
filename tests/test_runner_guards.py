"""lib/runner.py's blow-up guards, each driven to fire on a scene made to fail its way (issue 31): a
NaN in a sampled value, kinetic energy beyond its limit, a particle out of the region, no end."""
import json

import pytest

from conftest import ROOT, requires_yade, run_yade

pytestmark = requires_yade

_SCENE = """
import json, math, sys
sys.path.insert(0, {root!r})
from lib import runner
O.materials.append(FrictMat(young=1e7, poisson=0.3, density=2000, frictionAngle=0.5))
ball = O.bodies.append(utils.sphere((0, 0, 0), 0.01))
O.bodies[ball].state.vel = ({speed}, 0, 0)
O.engines = [ForceResetter(), InsertionSortCollider([Bo1_Sphere_Aabb()]),
             InteractionLoop([Ig2_Sphere_Sphere_ScGeom()], [Ip2_FrictMat_FrictMat_FrictPhys()],
                             [Law2_ScGeom_FrictPhys_CundallStrack()]), NewtonIntegrator(gravity=(0, 0, 0))]
O.dt = 1e-4
mode = {mode!r}
def sample():
    x = O.bodies[ball].state.pos[0]
    return {{"x_m": float("nan") if (mode == "nan" and O.iter > 50) else x}}
try:
    rows = runner.run_sampled(sample, lambda rows: rows[-1]["x_m"] > 0.05, 10, max_steps={max_steps},
                              region=((-1.0, -1.0), (1.0, 1.0), [O.bodies[ball]]), region_every=1,
                              kinetic_limit_J={kinetic_limit})
    print("RESULT " + json.dumps({{"ok": True, "x_m": rows[-1]["x_m"], "iter": O.iter}}))
except runner.BlowUp as exc:
    print("RESULT " + json.dumps({{"ok": False, "message": str(exc), "iter": O.iter}}))
"""


def _run(tmp_path, mode="plain", speed=0.1, kinetic_limit=None, max_steps=100000):
    script = tmp_path / f"{mode}.py"
    script.write_text(_SCENE.format(root=ROOT, mode=mode, speed=speed, kinetic_limit=kinetic_limit, max_steps=max_steps))
    out = run_yade(str(script), timeout=120)
    assert out.returncode == 0, out.stdout[-1500:] + out.stderr[-1500:]
    return json.loads(next(l for l in out.stdout.splitlines() if l.startswith("RESULT "))[7:])


def test_a_run_that_stays_sane_ends_on_its_criterion(tmp_path):
    # 0.1 m/s for 0.05 m: 5000 steps of 1e-4 s (sampled every 10); kinetic energy 0.5 m v^2 ~ 4e-5 J,
    # under a 1e-3 J limit
    out = _run(tmp_path, kinetic_limit=1e-3)
    assert out["ok"] and out["x_m"] > 0.05 and 5000 <= out["iter"] <= 5011


def test_a_nan_in_a_sample_stops_the_run(tmp_path):
    out = _run(tmp_path, mode="nan")
    assert not out["ok"] and "non-finite x_m" in out["message"]


def test_kinetic_energy_beyond_its_limit_stops_the_run_just_outside_not_inside(tmp_path):
    mass = 2000 * 4 / 3 * 3.141592653589793 * 0.01 ** 3
    energy = 0.5 * mass * 0.1 ** 2
    outside = _run(tmp_path, kinetic_limit=0.99 * energy)
    assert not outside["ok"] and "kinetic energy" in outside["message"]
    assert _run(tmp_path, kinetic_limit=1.01 * energy)["ok"]


def test_a_particle_leaving_the_region_stops_the_run(tmp_path):
    # -30 m/s: away from the 0.05 m criterion, past x = -1 m after ~334 steps (the region is checked
    # at every sample, every 10 steps)
    out = _run(tmp_path, mode="escape", speed=-30.0, max_steps=2000)
    assert not out["ok"] and "escaped the model region" in out["message"] and 330 <= out["iter"] <= 350


def test_a_run_that_never_ends_stops_at_max_steps(tmp_path):
    out = _run(tmp_path, speed=0.0, max_steps=300)
    assert not out["ok"] and "no end after 300 steps" in out["message"]


# One ball resting on a fixed one (at the overlap its weight holds), a second, smaller one beside it:
# contacts that carry force, as the stepper needs them to count.
_STEP_SCENE = """
import json, math, sys
sys.path.insert(0, {root!r})
from lib import runner
O.materials.append(FrictMat(young=1e7, poisson=0.3, density=2000, frictionAngle=0.5))
a = O.bodies.append(utils.sphere((0, 0, 0), 0.01, fixed=True))
m = 2000 * 4 / 3 * math.pi * 0.01 ** 3
b = O.bodies.append(utils.sphere((0, 0.02 - m * 9.81 / 1e5, 0), 0.01))  # kn = E R for two equal spheres
c = O.bodies.append(utils.sphere((0.0199, 0.0199, 0), 0.008))
for i in (b, c):
    O.bodies[i].state.blockedDOFs = "zXY"
stepper = GlobalStiffnessTimeStepper(timestepSafetyCoefficient=1.0, timeStepUpdateInterval=1, defaultDt=1e-7, dead=True)
O.engines = [ForceResetter(), InsertionSortCollider([Bo1_Sphere_Aabb()]),
             InteractionLoop([Ig2_Sphere_Sphere_ScGeom()], [Ip2_FrictMat_FrictMat_FrictPhys()],
                             [Law2_ScGeom_FrictPhys_CundallStrack()]), stepper, NewtonIntegrator(gravity=(0, -9.81, 0))]
O.dt = 1e-7
O.step()  # the contacts and their forces
estimate = runner.critical_step_s()
stepper.dead = False
O.step()  # the stepper, at safety 1, sets dt to its critical step
stepper_dt = O.dt
O.engines = [e for e in O.engines if e is not stepper]
O.dt = {fraction} * {limit} * estimate
try:
    runner.run_sampled(lambda: {{"t_s": O.time}}, lambda rows: len(rows) > 30, 1, max_steps=10000,
                       step_every=5, step_limit={limit})
    print("RESULT " + json.dumps({{"ok": True, "estimate": estimate, "stepper": stepper_dt}}))
except runner.BlowUp as exc:
    print("RESULT " + json.dumps({{"ok": False, "message": str(exc), "estimate": estimate, "stepper": stepper_dt,
                                   "iter": O.iter}}))
"""


def _step_run(tmp_path, fraction, limit=0.5):
    script = tmp_path / "step.py"
    script.write_text(_STEP_SCENE.format(root=ROOT, fraction=fraction, limit=limit))
    out = run_yade(str(script), timeout=120)
    assert out.returncode == 0, out.stdout[-1500:] + out.stderr[-1500:]
    return json.loads(next(l for l in out.stdout.splitlines() if l.startswith("RESULT "))[7:])


def test_the_critical_step_estimate_is_yades_steppers_and_the_step_guard_fires_at_its_limit(tmp_path):
    # below the limit (0.5 x the estimate, well inside the stable range so the contacts hold) the run
    # goes on; just over it, it stops at the first check (the first sample), naming both steps
    inside = _step_run(tmp_path, 0.99)
    assert inside["ok"], inside
    assert inside["estimate"] == pytest.approx(inside["stepper"], rel=1e-12)
    outside = _step_run(tmp_path, 1.01)
    assert not outside["ok"] and "critical step" in outside["message"] and outside["iter"] <= 4, outside
    assert f"{1.01 * 0.5:.3g} x the critical step" in outside["message"]
