# -*- encoding=utf-8 -*-
"""Reflection of a compression pulse at the bottom wall, rigid or lined by the absorbing band.

A check of the bed's absorbing boundary (lib/bed.py, :func:`lib.bed.lysmer_drag_nu`).
A plane column (``blockedDOFs='zXY'``) of ``nx`` x ``ny`` equal spheres of radius
R on a square lattice (spacing a = 2R, spheres just touching), bonded at their
initial contacts (CohFrictMat, isCohesive, Ip2 setCohesionNow) so that it is a
connected elastic medium that also carries tension, stands on a fixed box wall,
to which the bottom row is bonded too. No gravity, NewtonIntegrator(damping=0).
The top row is driven downwards with a half-sine velocity v0 sin(pi t / T) for one
pulse duration T = ``pulse_length_m`` / Vp and then released (a free end).

Modulus and density. For equal spheres YADE's contact stiffness is kn = E R
(E = ``young`` of the material); here E = M t / R, so kn = M t with M =
``modulus_Pa`` and t = ``thickness_m``, the declared out-of-plane thickness. On a
square lattice a vertical plane wave only strains the vertical bonds (the
horizontal ones stay unstrained and the free sides carry no load: no Poisson
coupling), so the column is a bundle of 1D chains of masses m and springs kn at
spacing a: its P-wave modulus is exactly M = kn / t, its bulk density
rho = m / (a^2 t) (sphere mass / lattice cell area / thickness; the particle
density is set so that this is ``bulk_density_kg_m3``) and its long-wave speed
Vp = a sqrt(kn / m) = sqrt(M / rho). The chain's impedance sqrt(kn m) is then the
Lysmer-Kuhlemeyer dashpot rho Vp (a t) of one sphere's share of the boundary.

Boundary. ``boundary_damping`` = 0: the rigid wall alone. > 0: every sphere whose
centre lies within ``band_width_m`` of the wall face gets a LinearDragEngine with
nu = lib.bed.lysmer_drag_nu(rho, M, t, boundary_damping), exactly as the bed's
absorbing bands (0.8 is the paper's value). ``bottom_wall=False`` removes the wall:
the bottom row is then a free end and the band alone is the boundary (with one
row, the Lysmer-Kuhlemeyer construction proper: a check of the drag coefficient).
``viscous_spring=True``: the boundary of the track runs (lib/boundary.py, the same function): the
bottom row's wall contacts become springs alpha G A / R (R = ``spring_distance_m``) and the bottom
row gets the Lysmer dashpot at ``boundary_damping``; no band.

Pulse. ``pulse_shape="half_sine"``: the top row's velocity is v0 sin(pi t / T) over T (one-signed:
its spectrum peaks at 0 Hz); ``"sine_cycle"``: v0 sin(2 pi t / T), one whole period, no mean, its
energy around 1 / T (for ``pulse_length_m`` = Vp / 40 Hz, the 30-50 Hz of the bed's spectra).

Measurement. A PyRunner every ``sample_steps`` steps records the kinetic energy
(translation and rotation) of the spheres whose centres lie in the measuring
window ``window_fraction`` of the column height. The downward pulse and the
returning one cross the window at times that the travel time at Vp = sqrt(M/rho)
separates: the split is the time the pulse centre reaches the wall. The incident
energy is the peak window energy before the split, the reflected energy the peak
after it; the run stops once the reflected pulse has left the window and before
the free top end sends it back. ``reflection_ratio`` = reflected / incident. The
wave speed is measured from the incident pulse: the distance between the centres
of the window's two halves over the time between the energy centroids of the
pulse's passage through them. ``reflection_ratio_integral`` is the same ratio
from the time integrals of the window energy (insensitive to a change of the
pulse's shape).

Timestep: ``dt_safety`` x the critical step 2 / omega_max, omega_max^2 bounded
(Gershgorin) from kn, ks, the sphere mass and inertia and the lattice's four
contacts per sphere; GlobalStiffnessTimeStepper is not used (it ignores the
force-free bonds).

Run:   yade -n -x yade_scripts/pulse_reflection.py [name=value ...]
Writes ``out_json`` (default results/pulse_reflection/summary.json) and prints a one-line summary.
"""
import json
import math
import os
import sys
import time

# yade -x runs the script with sys.argv[0] = its path (__file__ is yade's own).
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(sys.argv[0]))))

from lib.params import BOOKKEEPING  # noqa: E402 (needs the sys.path line above)

readParamsFromTable(
    noTableOk=True,
    nx=8,  # spheres across the column
    ny=60,  # spheres up the column (rows)
    radius_m=0.01,  # sphere radius R; lattice spacing 2R
    modulus_Pa=1.0e8,  # P-wave modulus M of the column (sets kn = M t)
    bulk_density_kg_m3=2000.0,  # bulk density rho of the column (sets the sphere mass rho (2R)^2 t)
    thickness_m=0.04,  # declared out-of-plane thickness t
    ks_kn=0.5,  # tangential / normal contact stiffness (CohFrictMat poisson)
    boundary_damping=0.0,  # 0 = rigid wall, no band; > 0 = band drag as this fraction of the Lysmer dashpot (paper: 0.8)
    viscous_spring=False,  # True: the track runs' viscous-spring boundary (lib/boundary.py) on the bottom row
    spring_distance_m=1.0,  # R of the boundary springs alpha G A / R (the bed: the sleepers' base above the bottom, ~1 m)
    pulse_shape="half_sine",  # "half_sine" (one-signed velocity pulse) or "sine_cycle" (one whole period)
    bottom_wall=True,  # False: no wall, the bottom row is a free end (the band alone is the boundary; a check of the dashpot itself)
    band_width_m=0.06,  # spheres whose centre is within this distance of the wall face are in the band (~3 diameters)
    pulse_velocity_m_s=0.05,  # peak downward velocity v0 of the driven top row
    pulse_length_m=0.2,  # pulse length Vp T (m); T is the half-sine duration
    window_fraction=(1.0 / 3.0, 2.0 / 3.0),  # measuring window, as fractions of the column height from the wall
    dt_safety=0.5,  # timestep / critical timestep
    sample_steps=2,  # steps between kinetic-energy samples
    out_json="results/pulse_reflection/summary.json",  # result file (relative: to the repository root)
    **BOOKKEEPING,  # yade-batch / GrainLearning bookkeeping columns (lib/params.py)
)
from yade.params import table

from lib import bed, boundary
from lib import params as lp
from lib import results


def validate(p):
    lp.integer(p, "nx", minimum=1)
    lp.integer(p, "ny", minimum=10)
    lp.integer(p, "sample_steps", minimum=1)
    lp.positive(p, "radius_m", "modulus_Pa", "bulk_density_kg_m3", "thickness_m", "band_width_m",
                "pulse_velocity_m_s", "pulse_length_m", "dt_safety")
    lp.non_negative(p, "ks_kn", "boundary_damping")
    lp.positive(p, "spring_distance_m")
    lp.choice(p, "pulse_shape", ("half_sine", "sine_cycle"))
    lp.require(isinstance(p["viscous_spring"], bool), "viscous_spring", f"must be True or False, got {p['viscous_spring']!r}")
    lp.require(not p["viscous_spring"] or (p["bottom_wall"] and p["boundary_damping"] > 0), "viscous_spring",
               "needs bottom_wall=True (the springs are its contacts) and boundary_damping > 0 (the dashpots)")
    lp.require(isinstance(p["bottom_wall"], bool), "bottom_wall", f"must be True or False, got {p['bottom_wall']!r}")
    lp.require(p["dt_safety"] < 1.0, "dt_safety", f"must be < 1, got {p['dt_safety']}")
    lp.require(isinstance(p["out_json"], str) and p["out_json"].endswith(".json"), "out_json",
               f"must be a path ending in .json, got {p['out_json']!r}")
    w = p["window_fraction"]
    lp.require(isinstance(w, (tuple, list)) and len(w) == 2 and all(isinstance(x, (int, float)) for x in w)
               and 0 < w[0] < w[1] < 1, "window_fraction", f"must be (low, high) with 0 < low < high < 1, got {w!r}")
    # Geometry of the measurement: heights from the wall face; H is the driven top row.
    a = 2 * p["radius_m"]
    height = p["radius_m"] + (p["ny"] - 1) * a
    y1, y2, length = w[0] * height, w[1] * height, p["pulse_length_m"]
    lp.require(y2 - y1 >= length, "window_fraction",
               f"the window ({y2 - y1:.3f} m) must hold the whole pulse (pulse_length_m = {length} m)")
    lp.require(y1 - p["band_width_m"] >= 0.5 * length, "window_fraction",
               f"the window must start half a pulse length above the band, so incident and reflected pulses "
               f"do not overlap in it (window bottom {y1:.3f} m, band {p['band_width_m']} m, pulse {length} m)")
    lp.require(height - y2 >= length, "window_fraction",
               f"the window must end a pulse length below the top (window top {y2:.3f} m, column {height:.3f} m, "
               f"pulse {length} m), so the pulse is formed before it and its echo from the free top comes late")


try:
    p = lp.collect(table, sys.argv[1:])
    validate(p)
except lp.ParameterError as exc:
    print(f"pulse_reflection: bad parameter: {exc}", file=sys.stderr)
    sys.exit(2)

wall_start = time.time()
R, t = p["radius_m"], p["thickness_m"]
a = 2 * R
M, rho = p["modulus_Pa"], p["bulk_density_kg_m3"]
kn = M * t  # kn = E R for equal spheres (sphere-sphere and the box's virtual sphere alike)
young = kn / R
ks = p["ks_kn"] * kn
mass = rho * a * a * t  # sphere mass / lattice cell area / thickness = rho
particle_density = mass / (4.0 / 3.0 * math.pi * R ** 3)
inertia = 0.4 * mass * R * R
vp = math.sqrt(M / rho)
height = R + (p["ny"] - 1) * a  # driven top row's centre above the wall face
width = p["nx"] * a


def critical_dt():
    """2 / omega_max, omega_max^2 <= the largest mass-scaled Gershgorin row sum (4 contacts per sphere)."""
    ia, ib = 1 / math.sqrt(mass), R / math.sqrt(inertia)  # mass-scaled translation and rotation
    z = 4
    row_translation = z * (2 * kn * ia * ia + ks * ia * (2 * ia + 2 * ib))
    row_rotation = z * ks * ib * (2 * ia + 2 * ib)
    return 2 / math.sqrt(max(row_translation, row_rotation))


# Bonds of unlimited strength, no moment law: an elastic lattice (the friction angle never acts on a bond).
sphere_mat = O.materials.append(CohFrictMat(
    young=young, poisson=p["ks_kn"], density=particle_density, frictionAngle=0.5, isCohesive=True,
    momentRotationLaw=False, normalCohesion=1e30, shearCohesion=1e30, label="column"))
wall_mat = O.materials.append(CohFrictMat(
    young=young, poisson=p["ks_kn"], density=particle_density, frictionAngle=0.5, isCohesive=True,
    momentRotationLaw=False, normalCohesion=1e30, shearCohesion=1e30, label="wall"))
rows = []
for j in range(p["ny"]):
    rows.append(O.bodies.append([utils.sphere(((i + 0.5) * a, R + j * a, 0), R, material=sphere_mat)
                                 for i in range(p["nx"])]))
spheres = [i for row in rows for i in row]
for i in spheres:
    b = O.bodies[i]
    b.state.blockedDOFs = "zXY"
    b.state.mass = mass
    b.state.inertia = (inertia, inertia, inertia)
if p["bottom_wall"]:
    wall = O.bodies.append(utils.box((width / 2, -0.5 * a, 0), (width / 2 + a, 0.5 * a, 2 * R), fixed=True,
                                     material=wall_mat))

band = ([i for i in spheres if O.bodies[i].state.pos[1] <= p["band_width_m"]]
        if p["boundary_damping"] > 0 and not p["viscous_spring"] else [])
nu = bed.lysmer_drag_nu(rho, M, t, p["boundary_damping"]) if band else 0.0
y1, y2 = p["window_fraction"][0] * height, p["window_fraction"][1] * height
y_mid = 0.5 * (y1 + y2)
window = [i for i in spheres if y1 <= O.bodies[i].state.pos[1] <= y2]
lower = [i for i in window if O.bodies[i].state.pos[1] < y_mid]
upper = [i for i in window if O.bodies[i].state.pos[1] >= y_mid]
y_lower = sum(O.bodies[i].state.pos[1] for i in lower) / len(lower)
y_upper = sum(O.bodies[i].state.pos[1] for i in upper) / len(upper)
driven = rows[-1]

ig2_ss = Ig2_Sphere_Sphere_ScGeom6D(interactionDetectionFactor=1.05)
ig2_bs = Ig2_Box_Sphere_ScGeom6D(interactionDetectionFactor=1.05)
bo1 = Bo1_Sphere_Aabb(aabbEnlargeFactor=1.05)
pulse_T = p["pulse_length_m"] / vp
v0 = p["pulse_velocity_m_s"]
cycles = 0.5 if p["pulse_shape"] == "half_sine" else 1.0
samples = {"t": [], "window": [], "lower": [], "upper": []}
clock = {"t0": 0.0}  # time of the pulse start (after the bonding step)


def kinetic(ids):
    total = 0.0
    for i in ids:
        s = O.bodies[i].state
        total += 0.5 * s.mass * s.vel.squaredNorm() + 0.5 * inertia * s.angVel.squaredNorm()
    return total


def drive():
    """Prescribed half-sine velocity of the top row (leapfrog: the velocity of the coming half step)."""
    tm = O.time - clock["t0"] + 0.5 * O.dt
    if tm < pulse_T:
        v = -v0 * math.sin(cycles * 2 * math.pi * tm / pulse_T)
        for i in driven:
            O.bodies[i].state.vel = (0, v, 0)
    else:
        for i in driven:
            O.bodies[i].state.blockedDOFs = "zXY"
            O.bodies[i].state.vel = (0, 0, 0)
        driver.dead = True


def sample():
    samples["t"].append(O.time - clock["t0"])
    samples["window"].append(kinetic(window))
    samples["lower"].append(kinetic(lower))
    samples["upper"].append(kinetic(upper))


O.engines = [
    ForceResetter(),
    InsertionSortCollider([bo1, Bo1_Box_Aabb()]),
    InteractionLoop([ig2_ss, ig2_bs],
                    [Ip2_CohFrictMat_CohFrictMat_CohFrictPhys(setCohesionNow=True, setCohesionOnNewContacts=False)],
                    [Law2_ScGeom6D_CohFrictPhys_CohesionMoment()]),
] + ([LinearDragEngine(ids=band, nu=nu, label="absorbing")] if band else []) + [
    PyRunner(command="drive()", iterPeriod=1, label="driver"),  # Python each step only while the pulse is sent
    NewtonIntegrator(damping=0.0, gravity=(0, 0, 0)),
    PyRunner(command="sample()", iterPeriod=p["sample_steps"], initRun=True),
]
dt_crit = critical_dt()
O.dt = p["dt_safety"] * dt_crit

# Bond the initial (just touching) contacts with the enlarged detection, at rest, then detect normally.
driver.dead = True
O.step()
ig2_ss.interactionDetectionFactor = ig2_bs.interactionDetectionFactor = bo1.aabbEnlargeFactor = 1.0
bonds = sum(1 for i in O.interactions if i.isReal and not i.phys.cohesionBroken)
expected = (p["nx"] - 1) * p["ny"] + p["nx"] * (p["ny"] - 1) + (p["nx"] if p["bottom_wall"] else 0)
if bonds != expected:
    print(f"pulse_reflection: {bonds} bonds, expected {expected} (lattice plus wall)", file=sys.stderr)
    sys.exit(3)
tied = None
if p["viscous_spring"]:
    tied = boundary.tie_outer_row({"bottom": (wall, 0, width, p["spring_distance_m"])}, {i: "column" for i in spheres},
                                  {"column_bulk_density_kg_m3": rho, "column_modulus_Pa": M}, t, p["boundary_damping"])
clock["t0"] = O.time
for series in samples.values():
    series.clear()
for i in driven:
    O.bodies[i].state.blockedDOFs = "xyzXYZ"
driver.dead = False

# Pulse centre (unfolded path from the top row): at the wall face at t_split, back at the window top at t_exit.
t_split = 0.5 * pulse_T + height / vp
t_end = 0.5 * pulse_T + (height + y2 + p["pulse_length_m"]) / vp
O.run(int(math.ceil(t_end / O.dt)), True)


def peak(name, lo, hi):
    return max(e for tm, e in zip(samples["t"], samples[name]) if lo <= tm < hi)


def integral(name, lo, hi):
    pts = [(tm, e) for tm, e in zip(samples["t"], samples[name]) if lo <= tm < hi]
    return sum(0.5 * (e0 + e1) * (t1 - t0) for (t0, e0), (t1, e1) in zip(pts, pts[1:]))


def centroid(name, lo, hi):
    pts = [(tm, e) for tm, e in zip(samples["t"], samples[name]) if lo <= tm < hi]
    return sum(tm * e for tm, e in pts) / sum(e for _, e in pts)


incident = peak("window", 0.0, t_split)
reflected = peak("window", t_split, math.inf)
wave_speed = (y_upper - y_lower) / (centroid("lower", 0.0, t_split) - centroid("upper", 0.0, t_split))
wall_time = time.time() - wall_start
summary = {
    "experiment": "pulse_reflection",
    "boundary_damping": p["boundary_damping"],
    "incident_J": incident,
    "reflected_J": reflected,
    "reflection_ratio": reflected / incident,
    "reflection_ratio_integral": integral("window", t_split, math.inf) / integral("window", 0.0, t_split),
    "wave_speed_m_s": wave_speed,
    "vp_theory_m_s": vp,
    "dt_s": O.dt,
    "dt_critical_s": dt_crit,
    "pulse_duration_s": pulse_T,
    "t_split_s": t_split,
    "t_end_s": O.time - clock["t0"],
    "kn_N_m": kn, "young_Pa": young, "sphere_mass_kg": mass,
    "viscous_spring": tied,
    # the boundary's reflection over this pulse's spectrum (lib/boundary.py), what the measurement checks
    "theory_reflection_ratio": None if tied is None else boundary.pulse_reflected_energy_ratio(
        p["boundary_damping"], tied["walls"]["bottom"]["q_at_30Hz"], boundary.Q_REFERENCE_HZ, pulse_T, p["pulse_shape"]),
    "band_spheres": len(band), "band_rows": len(band) // p["nx"], "nu_Pa_s": nu,
    "band_drag_per_sphere_N_s_m": 6 * math.pi * nu * R,
    "lysmer_dashpot_per_sphere_N_s_m": rho * vp * a * t,
    "window_spheres": len(window), "window_m": [y1, y2],
    "bonds": bonds, "steps": O.iter, "samples": len(samples["t"]), "wall_time_s": wall_time,
    "parameters": p,
    "provenance": results.provenance(),
}
out = p["out_json"] if os.path.isabs(p["out_json"]) else os.path.join(results.repo_root(), p["out_json"])
os.makedirs(os.path.dirname(out) or ".", exist_ok=True)
tmp = f"{out}.tmp-{os.getpid()}"
with open(tmp, "w") as stream:
    json.dump(summary, stream, indent=1, default=float)
os.replace(tmp, out)
print(f"pulse_reflection: boundary_damping {p['boundary_damping']}: incident {incident:.4g} J, reflected "
      f"{reflected:.4g} J, ratio {reflected / incident:.3f}; wave speed {wave_speed:.1f} m/s "
      f"(sqrt(M/rho) {vp:.1f}); dt {O.dt:.3g} s, {O.iter} steps in {wall_time:.1f} s -> {out}")
