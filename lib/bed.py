"""The plane sleeper - ballast - asphalt graded gravel - subgrade bed (run under yade).

A longitudinal section of the track (paper Section 2.2, Figure 9): x along the track, y up, z out of
plane; from the bottom a frictional subgrade, the bonded asphalt graded gravel layer
(``asphalt_thickness_m``), 0.30 m of ballast clumps (Table 2 gradation) plus the crib ballast, and
rigid type III sleepers at 0.67 m. Every sphere stands for a slice of track ``t`` thick
(``out_of_plane_thickness_m``); every body has the mass and polar moment of its own plane area x t;
a force per sleeper is the slice's times (sleeper length / t). Rigid end and bottom walls are lined
by absorbing bands (a viscous drag of ``boundary_damping`` x the layer's Lysmer dashpot), off while
settling (:func:`set_absorbing` switches them on).

Preparation is a pipeline of named stages (:func:`_prepare`: layout -> layers -> ballast deposition
-> levelling and compaction -> seating and tamping -> cribs -> at rest), each described in
docs/bed.md. The settled bed is cached with O.save, keyed by every parameter that shapes it and by
the builder's code (lib/bed_key.py). :func:`_start_timestep` sets a conservative dt before settling,
because YADE's GlobalStiffnessTimeStepper ignores contacts without force (the stress-free bonds)
and raises dt by at most 5 % per update.
"""
import json
import math
import os
import sys

import numpy as np
import yade.config
from yade import O, utils
from yade.wrapper import (
    Bo1_Box_Aabb,
    Bo1_Sphere_Aabb,
    CohFrictMat,
    ForceResetter,
    GlobalStiffnessTimeStepper,
    InsertionSortCollider,
    LinearDragEngine,
    NewtonIntegrator,
    Sphere,
)

from lib import bed_key, bonds, gradation, packing, results, runner, shapes
from lib import params as lp
from lib.bed_ranges import BALLAST_FRICTION_BOUNDS

SLEEPER_SPACING_M = 0.67
BURIED_DEPTH_M = 0.185
BALLAST_THICKNESS_M = 0.30
# New type III concrete sleeper (TB/T 2190), section at the rail seat: bottom width
# 320 mm, height 230 mm; the top width (~200 mm) is chosen so that the section
# area times 2.6 m gives the sleeper's ~340 kg at 2500 kg/m3.
SLEEPER_BOTTOM_WIDTH_M = 0.32
SLEEPER_TOP_WIDTH_M = 0.20
SLEEPER_HEIGHT_M = 0.23
SLEEPER_LENGTH_M = 2.6
BALLAST_MIN_MM = 16.0  # below the 22.4 mm sieve (3 % passing): assumed lower bound of the ballast
# The base ballast is dropped without the sleepers (~67 % solid) and settles; a BALLAST_OVERFILL share
# more than the sleepers' base level needs is deposited and trimmed off, as a ballast regulator does.
BALLAST_OVERFILL = 0.3
DROP_TRIES = 40  # drop positions tried per clump (the lowest landing wins): denser pile, less to settle
# Solid fraction of the settled 2D ballast (~0.8): the particle density giving the declared bulk density;
# masses are rescaled to the exact bulk density once the ballast has settled.
BALLAST_SOLID_FRACTION_2D = 0.8
DEPOSITION_FRICTION = 0.1  # ballast friction coefficient while it is deposited
# Ballast friction while the sleepers are seated and the bed settles. Fixed, so that the cached
# bed does not depend on the calibrated test friction (``ballast_friction``), which is set on the
# settled bed by every run (:func:`set_ballast_friction`).
PREPARATION_FRICTION = 0.7

# The base ballast is levelled by a plate pressed to the paper's sleeper-ballast contact stress (370 kPa,
# Section 3.1), so a sleeper laid on it bears on the stones the plate bore on; then tamped (docs/bed.md).
TAMP_PRESSURE_PA = 370e3
COMPACTION_PRESSURE_PA = TAMP_PRESSURE_PA
TAMP_CYCLES = 3
TAMP_RAMP_CHUNKS, TAMP_RAMP_STEPS = 10, 200  # each load and unload (plate, sleepers) ramped over 10 x 200 steps
SEAT_GAP_M = 0.001  # the sleepers are laid this far above the compacted surface
CRIB_COMPACTION_STEPS = 10000  # steps the crib ballast settles with little friction before it takes the ballast's
# The bed is at rest when every sleeper and this share of the ballast stones are slower than the
# scripts' ``settle_velocity_m_s`` (analysis/bed_check.py checks the saved bed against its own bounds).
REST_SHARE = 0.99
SETTLE_DAMPING = 0.3  # local damping while preparing the bed: lower lets the pile collapse and settle sooner (0.7 crept for seconds)

RESOLUTIONS = {
    "smoke": {"n_sleepers": 3, "ballast_disks": 3, "asphalt_radius_m": 0.014, "subgrade_radius_m": 0.03,
              "subgrade_depth_m": 0.3, "sleeper_disk_radius_m": 0.02},
    # default: the paper's 7 sleepers and full ballast gradation, coarser asphalt and subgrade,
    # 3-disk ballast outlines, so that `make study` fits in about half an hour on 2 cores
    "default": {"n_sleepers": 7, "ballast_disks": 3, "asphalt_radius_m": 0.011, "subgrade_radius_m": 0.025,
                "subgrade_depth_m": 0.5, "sleeper_disk_radius_m": 0.015},
    # The paper's counts: 8633 ballast (read, as for the specimen, as disks of the
    # ballast clumps), 22425 asphalt particles (16 cm layer), 7177 subgrade balls.
    "paper": {"n_sleepers": 7, "ballast_disks": 10, "asphalt_radius_m": 0.0031, "subgrade_radius_m": 0.0097,
              "subgrade_depth_m": 0.5, "sleeper_disk_radius_m": 0.01},
}


def sleeper_outline(x_centre, y_bottom):
    """Counter-clockwise vertices (m) of a sleeper's section."""
    b, t, h = SLEEPER_BOTTOM_WIDTH_M / 2, SLEEPER_TOP_WIDTH_M / 2, SLEEPER_HEIGHT_M
    return np.array([[x_centre - b, y_bottom], [x_centre + b, y_bottom], [x_centre + t, y_bottom + h],
                     [x_centre - t, y_bottom + h]])


def levels(res, asphalt_thickness_m):
    """Design heights (m) of the layer interfaces, from the bottom wall at y = 0."""
    subgrade_top = res["subgrade_depth_m"]
    asphalt_top = subgrade_top + asphalt_thickness_m
    sleeper_bottom = asphalt_top + BALLAST_THICKNESS_M
    return {"subgrade_top": subgrade_top, "asphalt_top": asphalt_top, "sleeper_bottom": sleeper_bottom,
            "ballast_top": sleeper_bottom + BURIED_DEPTH_M}


def layout(resolution, asphalt_thickness_m, rng, n_shapes=5):
    """The bed's initial geometry (numpy only): disks of every layer; the sleepers come after settling.

    Returns
    -------
    dict
        ``length_m``, ``levels`` (design, on the lattices' actual tops),
        ``ballast`` (list of clump disk arrays, placed loose up to ``fill_top_m``),
        ``ballast_missed``, ``asphalt`` and ``subgrade`` (disk arrays).
    """
    res = RESOLUTIONS[resolution]
    length = res["n_sleepers"] * SLEEPER_SPACING_M
    templates, areas = shapes.template_set(n_shapes, rng, n_disks=res["ballast_disks"])
    # Stack the layers on the lattices' actual tops, so no gap opens between them.
    subgrade = packing.lattice_fill((0.0, 0.0), (length, res["subgrade_depth_m"]), res["subgrade_radius_m"], rng)
    sub_top = float(np.max(subgrade[:, 1] + subgrade[:, 2]))
    asphalt = packing.lattice_fill((0.0, sub_top), (length, sub_top + asphalt_thickness_m), res["asphalt_radius_m"], rng)
    asphalt_top = float(np.max(asphalt[:, 1] + asphalt[:, 2]))
    lv = levels(dict(res, subgrade_depth_m=sub_top), asphalt_top - sub_top)
    # Enough solid for the ballast under the sleepers when settled, plus a margin that is trimmed off;
    # the cribs are filled once the sleepers are seated and tamped.
    target = (1 + BALLAST_OVERFILL) * BALLAST_SOLID_FRACTION_2D * length * BALLAST_THICKNESS_M
    sizes = gradation.sample_sizes(gradation.BALLAST_SIEVES_MM, gradation.BALLAST_PASSING_PCT, BALLAST_MIN_MM,
                                   gradation.BALLAST_SIEVES_MM[-1], target / 1e-6, float(np.mean(areas)), rng) * 1e-3
    ballast = packing.drop_clumps((0.0, length), asphalt_top, sizes, templates, rng, tries=DROP_TRIES)
    missed = len(sizes) - len(ballast)
    fill_top = max(float(np.max(d[:, 1] + d[:, 2])) for d in ballast)
    return {"length_m": length, "levels": lv, "fill_top_m": fill_top, "ballast": ballast, "ballast_missed": missed,
            "asphalt": asphalt, "subgrade": subgrade}


def check_calibration(bed_cal):
    """Refuse bed calibration values outside their physical range (before any simulation)."""
    lo, hi = BALLAST_FRICTION_BOUNDS
    lp.require(lo <= bed_cal["ballast_friction"] <= hi, "bed_calibration:ballast_friction",
               f"must lie in [{lo}, {hi}], got {bed_cal['ballast_friction']}")


def builder_fingerprint():
    """Fingerprint of what builds and settles a bed (lib/bed_key.py: its code, not its comments).

    The builder is this module and the modules it builds with (``bed_key.BUILDER_MODULES``); the
    environment is YADE's version and precision and numpy's version. The mechanisms that runs switch on a settled bed live in
    lib/bed_switches.py, outside it, so that changing them does not make the beds stale.
    """
    return bed_key.builder_fingerprint([results.yade_version(), str(yade.config.highPrecisionName),
                                        np.__version__])


def cache_key(p, bed_cal, asphalt_cal):
    """Key of the settled bed these parameters and calibrations make with this code (lib/bed_key.py)."""
    return bed_key.cache_key(p, bed_cal, asphalt_cal, builder_fingerprint())


def _set_mass(bodies, total_mass):
    """Scale masses and inertias of ``bodies`` so that they add up to ``total_mass`` (kg)."""
    current = sum(b.state.mass for b in bodies)
    factor = total_mass / current
    for b in bodies:
        b.state.mass *= factor
        b.state.inertia = b.state.inertia * factor


def _set_plane_mass(body, density_kg_m3, thickness_m):
    """Give a sphere or a plane clump the mass and polar moment of its area x ``thickness_m``.

    YADE gives a sphere the mass of a ball (~r^3) and a clump that of its members' union in 3-D; a
    slice of the track weighs its area (~r^2) and turns with 0.5 m r^2 for a disk, the area's polar
    moment about the clump's centre for a clump. Rotations out of the plane are blocked, so the
    moment is set on all three axes (the clump's principal frame then does not matter).
    """
    if body.isClump:
        disks = np.array([(O.bodies[m].state.pos[0], O.bodies[m].state.pos[1], O.bodies[m].shape.radius)
                          for m in body.shape.members])
        area, polar = shapes.area_moments(disks, (body.state.pos[0], body.state.pos[1]))
    else:
        r = body.shape.radius
        area, polar = math.pi * r * r, 0.5 * math.pi * r ** 4
    body.state.mass = density_kg_m3 * area * thickness_m
    moment = density_kg_m3 * polar * thickness_m
    body.state.inertia = (moment, moment, moment)


def _layer_material(modulus_pa, thickness_m, radius_m, friction, ks_kn, label, cohesive=False, bond=None,
                    rolling=None):
    # kn = 2 E R1 R2 / (R1 + R2) = E R for equal spheres: E = M t / R gives kn = M t.
    young = modulus_pa * thickness_m / radius_m
    if cohesive:
        extra = dict(isCohesive=True, momentRotationLaw=True, normalCohesion=1e30, shearCohesion=1e30,
                     alphaKr=bond["alpha_kr"], alphaKtw=bond["alpha_kr"], fragile=bond["bond_ductility"] == 0)
    elif rolling is not None:
        # rolling resistance (YADE's CohFrict moment law on non-cohesive contacts): a rolling moment of
        # stiffness kr = alphaKr ks R1 R2 up to etaRoll min(R1, R2) |Fn|
        eta, alpha_kr = rolling
        extra = dict(isCohesive=False, momentRotationLaw=eta > 0, etaRoll=eta, alphaKr=alpha_kr, alphaKtw=0.0)
    else:
        extra = dict(isCohesive=False, momentRotationLaw=False)
    return O.materials.append(CohFrictMat(young=young, poisson=ks_kn, density=1000.0,
                                          frictionAngle=math.atan(friction), label=label, **extra))


def set_rolling_moment_law(law, eta):
    """Ready a Law2_ScGeom6D_CohFrictPhys_CohesionMoment for rolling resistance ``eta`` (-; 0 = none).

    ``always_use_moment_law``: YADE 2023.02a computes moments at cohesive contacts
    only otherwise, so a non-cohesive ballast contact would have none;
    ``useIncrementalForm``: the plastic limit eta * min(R1, R2) * |Fn| is applied
    correctly only in the incremental form (the total form warns at every contact).
    Without rolling resistance the law is left as it is.
    """
    if eta > 0:
        law.always_use_moment_law = True
        law.useIncrementalForm = True


def asphalt_bond_strengths(asphalt_cal, bed_young_pa):
    """Bond strengths (Pa) of the bed's asphalt spheres from the calibrated specimen.

    The bed's asphalt spheres are far larger than the specimen's mortar spheres,
    so the specimen's values cannot be reused as such. Keeping the specimen's
    ratio of bond strength to contact modulus keeps the strain at which bonds
    yield (about the laboratory's 6 % peak strain); the contact modulus itself
    comes from the layer's macroscopic modulus.
    """
    ratio_n = asphalt_cal["mortar_bond_normal_Pa"] / asphalt_cal["mortar_young_Pa"]
    ratio_s = asphalt_cal["mortar_bond_shear_Pa"] / asphalt_cal["mortar_young_Pa"]
    return ratio_n * bed_young_pa, ratio_s * bed_young_pa


# What a cached bed's description (``.yade.gz.json``) must hold for a run to use it; one without is a cache miss.
SIDECAR_KEYS = ("ids", "length_m", "levels", "thickness_m", "materials", "sleeper_x_m", "n_ballast", "n_asphalt",
                "n_subgrade", "n_sleepers", "bed_cal")


def build(p, bed_cal, asphalt_cal, rng, cache_dir):
    """Build (or load from the cache) a settled bed; return a description of it.

    Parameters
    ----------
    p : dict
        Script parameters (resolution, asphalt_thickness_m, seed, settle_unbalanced,
        settle_velocity_m_s, dt_safety, settle_max_steps).
    bed_cal, asphalt_cal : dict
        calibration/bed/parameters.json and the asphalt layer's bond model
        (calibration/bed/asphalt_layer_parameters.json by default: the scripts' ``asphalt_calibration``).
    rng : numpy.random.Generator
    cache_dir : str
        Folder of settled beds (created if needed); a relative path is taken from the repository root.

    Returns
    -------
    dict
        Ids per layer, the middle sleeper, levels, counts, the settle record.
    """
    if not os.path.isabs(cache_dir):
        cache_dir = os.path.join(results.repo_root(), cache_dir)
    os.makedirs(cache_dir, exist_ok=True)
    key = cache_key(p, bed_cal, asphalt_cal)
    cached = os.path.join(cache_dir, f"bed-{p['resolution']}-{key}.yade.gz")
    meta_path = cached + ".json"
    if os.path.exists(cached) and os.path.exists(meta_path):
        try:
            O.load(cached)
            with open(meta_path) as stream:
                info = json.load(stream)
            missing = [k for k in SIDECAR_KEYS if k not in info] if isinstance(info, dict) else ["an object"]
            if missing:
                raise ValueError(f"its description {meta_path} has no {', '.join(missing)}")
        except Exception as exc:  # an archive this YADE cannot read is a cache miss, not a failed run
            print(f"bed: cannot load the cached bed {cached} ({type(exc).__name__}: {exc}); settling a new one",
                  file=sys.stderr, flush=True)
            O.reset()
        else:
            info["from_cache"] = True  # the saved scene carries its engines
            set_ballast_friction(info, bed_cal["ballast_friction"], p["settle_unbalanced"])
            return info
    info = _build_fresh(p, bed_cal, asphalt_cal, rng)
    _prepare(p, info)
    tmp = cached + f".tmp-{os.getpid()}.yade.gz"
    O.save(tmp)
    os.replace(tmp, cached)
    with open(meta_path + ".tmp", "w") as stream:
        json.dump(info, stream, default=float)
    os.replace(meta_path + ".tmp", meta_path)
    # Go on from the saved scene, as every later run will: a run that builds the bed and one that
    # loads it must start from the same state (the saved archive does not restore every in-memory
    # detail of the running scene, and the results of the two differed).
    O.load(cached)
    info["from_cache"] = False
    set_ballast_friction(info, bed_cal["ballast_friction"], p["settle_unbalanced"])
    return info


def set_ballast_friction(info, friction, settle_unbalanced, max_steps=50000):
    """Give the settled bed's ballast its test friction coefficient (``ballast_friction``).

    Contacts take the smaller of their two materials' angles (Ip2's rule), so
    ballast-sleeper contacts keep the sleeper's friction unless the ballast's is
    lower, and ballast-asphalt contacts the asphalt's. A lower friction than the
    bed was prepared with lets some contacts slide: the bed then settles again
    (unbalanced force below ``settle_unbalanced``) before the test. Records the
    value and the settle steps in ``info``.
    """
    lo, hi = BALLAST_FRICTION_BOUNDS
    if not lo <= friction <= hi:
        raise ValueError(f"ballast_friction must lie in [{lo}, {hi}], got {friction}")
    material = O.materials[info["materials"]["ballast"]]
    lowered = friction < math.tan(material.frictionAngle) - 1e-12
    material.frictionAngle = math.atan(friction)
    _refresh_friction()
    start = O.iter
    if lowered:
        while utils.unbalancedForce() > settle_unbalanced and O.iter - start < max_steps:
            O.run(1000, True)
    info["ballast_friction"] = friction
    info["ballast_friction_settle_steps"] = O.iter - start


def _build_fresh(p, bed_cal, asphalt_cal, rng):
    res = RESOLUTIONS[p["resolution"]]
    geo = layout(p["resolution"], p["asphalt_thickness_m"], rng)
    t = bed_cal["out_of_plane_thickness_m"]
    length, lv = geo["length_m"], geo["levels"]
    ballast_r = float(np.mean(np.concatenate([c[:, 2] for c in geo["ballast"]])))
    asphalt_young = bed_cal["asphalt_modulus_Pa"] * t / res["asphalt_radius_m"]

    mats = {
        "ballast": _layer_material(bed_cal["ballast_modulus_Pa"], t, ballast_r, PREPARATION_FRICTION,
                                   bed_cal["ballast_stiffness_ratio_ks_kn"], "ballast",
                                   rolling=(bed_cal["ballast_rolling_resistance"],
                                            bed_cal["ballast_rolling_stiffness_ratio"])),
        "asphalt": _layer_material(bed_cal["asphalt_modulus_Pa"], t, res["asphalt_radius_m"],
                                   bed_cal["asphalt_friction"], asphalt_cal["stiffness_ratio_ks_kn"], "asphalt",
                                   cohesive=True, bond=asphalt_cal),
        "subgrade": _layer_material(bed_cal["subgrade_modulus_Pa"], t, res["subgrade_radius_m"],
                                    bed_cal["subgrade_friction"], 0.5, "subgrade"),
        # sleepers and walls: ten times stiffer than what they touch, so the ballast's stiffness governs
        "sleeper": _layer_material(10 * bed_cal["ballast_modulus_Pa"], t, ballast_r, bed_cal["sleeper_friction"],
                                   0.5, "sleeper"),
        # end walls are cuts through a longer track: frictionless, like planes of symmetry
        "end_wall": _layer_material(bed_cal["wall_modulus_Pa"], t, ballast_r, 0.0, 0.5, "end_wall"),
        "bottom_wall": _layer_material(bed_cal["wall_modulus_Pa"], t, ballast_r, 0.5, 0.5, "bottom_wall"),
    }
    ids = {"sleepers": []}
    ids["subgrade"] = O.bodies.append([utils.sphere((x, y, 0), r, material=mats["subgrade"]) for x, y, r in geo["subgrade"]])
    ids["asphalt"] = O.bodies.append([utils.sphere((x, y, 0), r, material=mats["asphalt"]) for x, y, r in geo["asphalt"]])
    ids["ballast"] = []
    for disks in geo["ballast"]:
        cid, _ = O.bodies.appendClumped([utils.sphere((x, y, 0), r, material=mats["ballast"]) for x, y, r in disks],
                                        discretization=8)
        ids["ballast"].append(cid)
    for i in ids["subgrade"] + ids["asphalt"] + ids["ballast"]:
        O.bodies[i].state.blockedDOFs = "zXY"

    # Masses of a plane slice: every body the mass and moment of its area x t at one solid density
    # per layer, that density such that each layer weighs bulk density x layer area x t.
    for i in ids["subgrade"] + ids["asphalt"] + ids["ballast"]:
        _set_plane_mass(O.bodies[i], 1.0, t)
    _set_mass([O.bodies[i] for i in ids["subgrade"]], bed_cal["subgrade_bulk_density_kg_m3"] * length * lv["subgrade_top"] * t)
    _set_mass([O.bodies[i] for i in ids["asphalt"]],
              bed_cal["asphalt_bulk_density_kg_m3"] * length * (lv["asphalt_top"] - lv["subgrade_top"]) * t)
    ballast_solid = packing.solid_area(geo["ballast"])
    _set_mass([O.bodies[i] for i in ids["ballast"]],
              bed_cal["ballast_bulk_density_kg_m3"] / BALLAST_SOLID_FRACTION_2D * ballast_solid * t)

    wall_half = 0.5 * max(length, geo["fill_top_m"]) + 0.5
    r_wall = 0.05
    ids["walls"] = O.bodies.append([
        utils.box((length / 2, -r_wall, 0), (length / 2 + 2 * r_wall, r_wall, 5 * t), fixed=True,
                  material=mats["bottom_wall"]),
        utils.box((-r_wall, wall_half, 0), (r_wall, wall_half, 5 * t), fixed=True, material=mats["end_wall"]),
        utils.box((length + r_wall, wall_half, 0), (r_wall, wall_half, 5 * t), fixed=True, material=mats["end_wall"]),
    ])

    info = {
        "ids": ids, "length_m": length, "levels": lv, "thickness_m": t, "materials": mats,
        "sleeper_x_m": [(i + 0.5) * SLEEPER_SPACING_M for i in range(res["n_sleepers"])],
        "n_ballast": len(ids["ballast"]), "n_asphalt": len(ids["asphalt"]),
        "n_subgrade": len(ids["subgrade"]), "n_sleepers": res["n_sleepers"], "ballast_missed": geo["ballast_missed"],
        "layer_modulus_Pa": {k: bed_cal[f"{k}_modulus_Pa"] for k in ("ballast", "asphalt", "subgrade")},
        "bed_cal": bed_cal,
        "asphalt_young_Pa": asphalt_young,
    }
    _attach_engines(p, bed_cal, info)
    normal, shear = asphalt_bond_strengths(asphalt_cal, asphalt_young)
    asphalt_set = set(ids["asphalt"])

    def bond_type(id1, id2):
        return "asphalt" if id1 in asphalt_set and id2 in asphalt_set else None

    info["asphalt_bonds"] = bonds.form_bonds(
        1.2, bond_type, {"asphalt": (normal, shear, True)}, asphalt_cal["bond_ductility"], asphalt_cal["alpha_kr"],
        strength_cv=asphalt_cal.get("bond_strength_cv", 0.0), rng=rng).get("asphalt", 0)
    info["asphalt_bond_strength_Pa"] = [normal, shear]
    info["initial_dt_s"] = _start_timestep(p["dt_safety"])
    return info


def _start_timestep(dt_safety, contacts_per_sphere=6):
    """Set a safe dt before settling and hand it to the GlobalStiffnessTimeStepper.

    The stepper skips contacts without force (all stress-free bonds and a loose
    bed before it touches down) and raises dt by at most 5 % per update, so left
    alone it keeps the tiny dt of the bonding steps. Here every sphere is given
    ``contacts_per_sphere`` contacts of stiffness kn = E R (YADE's formula for
    equal spheres): a conservative stiffness before the contacts exist; the
    stepper then refines dt from the real contacts.
    """
    worst = math.inf
    for b in O.bodies:
        if not b.dynamic or b.isClumpMember:
            continue
        members = list(b.shape.members.keys()) if b.isClump else [b.id]
        stiffness = sum(contacts_per_sphere * O.bodies[m].material.young * O.bodies[m].shape.radius for m in members)
        worst = min(worst, b.state.mass / stiffness)
    dt = math.sqrt(2.0) * dt_safety * math.sqrt(worst)
    O.dt = dt
    stepper = next(e for e in O.engines if getattr(e, "label", "") == "timestepper")
    stepper.previousDt = dt
    return dt


def _band_ids(info, layer, band):
    """Bodies of ``layer`` within ``band`` (m) of the end walls or the bottom wall."""
    out = []
    for i in info["ids"][layer]:
        body = O.bodies[i]
        # LinearDragEngine needs spheres (F = -6 pi nu R v): for clumps, drag their member spheres
        for j in (list(body.shape.members) if body.isClump else [i]):
            x, y = O.bodies[j].state.pos[0], O.bodies[j].state.pos[1]
            if x < band or x > info["length_m"] - band or y < band:
                out.append(j)
    return out


def lysmer_drag_nu(density_kg_m3, modulus_Pa, thickness_m, damping):
    """LinearDragEngine viscosity (Pa s) that makes a band sphere a Lysmer-Kuhlemeyer dashpot.

    LinearDragEngine applies F = -6 pi nu R v to a sphere of radius R; the
    dashpot of a boundary face of height 2R and depth t is F = -rho Vp (2R t) v,
    with Vp = sqrt(M / rho). So nu = damping * rho Vp t / (3 pi); damping = 1
    is the full dashpot, the paper's walls use 0.8.
    """
    vp = math.sqrt(modulus_Pa / density_kg_m3)
    return damping * density_kg_m3 * vp * thickness_m / (3 * math.pi)


def _attach_engines(p, bed_cal, info):
    """Engines of the bed, built once per fresh bed: contacts, absorbing bands, timestep, integrator.

    The absorbing bands are created switched off (``dead``): they are there for
    waves in the dynamic tests, and a dashpot against absolute velocity only
    slows the settling under gravity (with them on, the bed never settles).
    :func:`set_absorbing` switches them on. The engine list is never rebuilt
    afterwards: a new collider and timestepper on a settled scene lost the bed
    through the bottom wall; body lists are edited in place instead.
    """
    loop, law = bonds.interaction_loop()
    set_rolling_moment_law(law, bed_cal["ballast_rolling_resistance"])
    engines = [ForceResetter(),
               InsertionSortCollider([Bo1_Sphere_Aabb(label="bo_sphere"), Bo1_Box_Aabb()], label="collider"),
               loop]
    t = info["thickness_m"]
    res = RESOLUTIONS[p["resolution"]]
    band = 2.5 * max(res["subgrade_radius_m"], 0.03)
    info["absorbing_band_m"] = band
    drags = {}
    for layer in ("ballast", "asphalt", "subgrade"):
        rho = bed_cal[f"{layer}_bulk_density_kg_m3"]
        vp = math.sqrt(bed_cal[f"{layer}_modulus_Pa"] / rho)
        nu = lysmer_drag_nu(rho, bed_cal[f"{layer}_modulus_Pa"], t, bed_cal["boundary_damping"])
        ids = _band_ids(info, layer, band)
        if ids and nu > 0:
            engines.append(LinearDragEngine(ids=ids, nu=nu, dead=True, label=f"absorbing_{layer}"))
            drags[layer] = {"bodies": len(ids), "nu_Pa_s": nu, "vp_m_s": vp}
    info["absorbing"] = drags
    engines += [
        GlobalStiffnessTimeStepper(timestepSafetyCoefficient=p["dt_safety"], timeStepUpdateInterval=100,
                                   defaultDt=1e-6, label="timestepper"),
        NewtonIntegrator(damping=p["local_damping"], gravity=(0, -9.81, 0), label="newton"),
    ]
    O.engines = engines


def _absorbing_engines():
    return [e for e in O.engines if getattr(e, "label", "").startswith("absorbing_")]


def set_absorbing(on):
    """Switch the absorbing bands on (dynamic tests) or off (settling, quasi-static tests)."""
    for engine in _absorbing_engines():
        engine.dead = not on


def fix_timestep(dt):
    """Hold dt fixed (s): the GlobalStiffnessTimeStepper is switched off."""
    stepper = next(e for e in O.engines if getattr(e, "label", "") == "timestepper")
    stepper.dead = True
    O.dt = dt


def integrator():
    """The bed's NewtonIntegrator."""
    return next(e for e in O.engines if getattr(e, "label", "") == "newton")


def _erase_ballast(info, doomed):
    """Erase ballast clumps (and their members); drop them from the absorbing bands."""
    doomed = set(doomed)
    for cid in doomed:
        O.bodies.erase(cid, True)
    info["ids"]["ballast"] = [c for c in info["ids"]["ballast"] if c not in doomed]
    info["n_ballast"] = len(info["ids"]["ballast"])
    for engine in _absorbing_engines():
        engine.ids = [i for i in engine.ids if O.bodies[i] is not None]
        info["absorbing"][engine.label[len("absorbing_"):]]["bodies"] = len(engine.ids)
    return len(doomed)


def _member_disks(cid):
    return np.array([(O.bodies[m].state.pos[0], O.bodies[m].state.pos[1], O.bodies[m].shape.radius)
                     for m in O.bodies[cid].shape.members])


def _fastest(info, n=3):
    """The ``n`` fastest free bodies with their layer, for diagnosing a bed that will not settle."""
    layer_of = {i: layer for layer in ("subgrade", "asphalt", "ballast", "sleepers") for i in info["ids"][layer]}
    bodies = sorted((b for b in O.bodies if b.id in layer_of), key=lambda b: -b.state.vel.norm())[:n]
    return ", ".join(f"{layer_of[b.id]} #{b.id} at ({b.state.pos[0]:.3f}, {b.state.pos[1]:.3f}) m, "
                     f"{b.state.vel.norm():.3g} m/s" for b in bodies)


def _refresh_friction():
    """Give every existing contact the friction and rolling limit of its materials (Ip2's rules).

    Friction: the smaller angle; rolling limit: min(etaRoll1 R1, etaRoll2 R2) (negative: none).
    """
    for inter in O.interactions:
        if inter.isReal and hasattr(inter.phys, "tangensOfFrictionAngle"):
            m1, m2 = O.bodies[inter.id1].material, O.bodies[inter.id2].material
            inter.phys.tangensOfFrictionAngle = math.tan(min(m1.frictionAngle, m2.frictionAngle))
            if hasattr(m1, "etaRoll") and hasattr(m2, "etaRoll"):
                inter.phys.maxRollPl = min(m1.etaRoll * inter.geom.refR1, m2.etaRoll * inter.geom.refR2)


def _rms_velocity():
    moving = [b for b in O.bodies if b.dynamic and not b.isClumpMember]
    return math.sqrt(2 * utils.kineticEnergy() / sum(b.state.mass for b in moving))


def _motion(info):
    """(fastest sleeper's speed, share of the ballast stones slower than the rest speed) (m/s, 1)."""
    sleepers = max((O.bodies[i].state.vel.norm() for i in info["ids"]["sleepers"]), default=0.0)
    speeds = np.array([O.bodies[i].state.vel.norm() for i in info["ids"]["ballast"]])
    return sleepers, speeds


class Settler:
    """Runs the scene in chunks until a stage's criterion holds; one step budget for the whole preparation."""

    def __init__(self, p, info):
        self.p, self.info, self.start = p, info, O.iter
        self.progress = runner.Progress("settle")
        self.steps = {}

    def at_rest(self):
        """Every sleeper and REST_SHARE of the ballast stones slower than ``settle_velocity_m_s``."""
        sleeper, ballast = _motion(self.info)
        v = self.p["settle_velocity_m_s"]
        return sleeper < v and np.mean(ballast < v) >= REST_SHARE

    def balanced(self):
        """Forces nearly balanced (the loose deposit, before any sleeper: there is no sleeper to watch)."""
        ratio = utils.unbalancedForce()
        return ratio < self.p["settle_unbalanced"] or (ratio < 10 * self.p["settle_unbalanced"]
                                                       and _rms_velocity() < self.p["settle_velocity_m_s"])

    def run(self, stage, done, min_steps=500):
        first = O.iter
        O.run(min_steps, True)
        while not done():
            if O.iter - self.start > self.p["settle_max_steps"]:
                sleeper, ballast = _motion(self.info)
                raise RuntimeError(
                    f"bed did not settle within {self.p['settle_max_steps']} steps (stage: {stage}; fastest sleeper "
                    f"{sleeper:.3g} m/s, ballast slower than {self.p['settle_velocity_m_s']} m/s "
                    f"{100 * np.mean(ballast < self.p['settle_velocity_m_s']):.1f} %, unbalanced force "
                    f"{utils.unbalancedForce():.3g}; fastest: {_fastest(self.info)})")
            O.run(1000, True)
            sleeper, ballast = _motion(self.info)
            self.progress.update(f"{stage}: fastest sleeper {sleeper:.2g} m/s, ballast at rest "
                                 f"{100 * np.mean(ballast < self.p['settle_velocity_m_s']):.1f} %, t {O.time:.3f} s",
                                 min(1.0, (O.iter - self.start) / self.p["settle_max_steps"]))
        self.steps[stage] = self.steps.get(stage, 0) + O.iter - first


def _deposit(settler, info):
    """Stage: the loose base ballast settles on the asphalt layer with little friction (vibratory compaction)."""
    ballast_mat = O.materials[info["materials"]["ballast"]]
    eta = ballast_mat.etaRoll
    ballast_mat.frictionAngle, ballast_mat.etaRoll = math.atan(DEPOSITION_FRICTION), min(eta, 0.0)
    _refresh_friction()
    settler.run("ballast deposition", settler.balanced)
    ballast_mat.frictionAngle, ballast_mat.etaRoll = math.atan(PREPARATION_FRICTION), eta
    _refresh_friction()


def _level_and_compact(settler, info):
    """Stage: trim the base ballast to the sleepers' base level and compact its surface with a plate.

    The stones whose centre lies above the design base level (0.30 m over the settled asphalt layer)
    are removed; a rigid plate over the whole bed, free to move only vertically, presses the surface
    at COMPACTION_PRESSURE_PA until the bed is at rest, is unloaded and rides the surface's elastic
    rebound up, and is lifted off. Its level then is the levelled surface the sleepers are laid on.
    Returns that level (m).
    """
    lv = info["levels"]
    asphalt_top = max(O.bodies[i].state.pos[1] + O.bodies[i].shape.radius for i in info["ids"]["asphalt"])
    base = asphalt_top + BALLAST_THICKNESS_M
    above = [c for c in info["ids"]["ballast"] if O.bodies[c].state.pos[1] > base]
    surface = max(float(np.max(d[:, 1] + d[:, 2])) for d in map(_member_disks, info["ids"]["ballast"]))
    if surface < base:
        raise RuntimeError(f"the settled ballast reaches only {surface:.3f} m, below the sleepers' base level "
                           f"{base:.3f} m: raise BALLAST_OVERFILL")
    info["ballast_trimmed"] = _erase_ballast(info, above)
    top = max(float(np.max(d[:, 1] + d[:, 2])) for d in map(_member_disks, info["ids"]["ballast"]))
    t, length = info["thickness_m"], info["length_m"]
    half = 0.02
    plate = O.bodies.append(utils.box((length / 2, top + half, 0), (length / 2 - 0.002, half, t / 2),
                                      material=info["materials"]["sleeper"], fixed=False))
    body = O.bodies[plate]
    body.state.blockedDOFs = "xzXYZ"
    body.state.mass = info["bed_cal"]["sleeper_mass_per_length_kg_m"] * t * len(info["sleeper_x_m"])
    load = -COMPACTION_PRESSURE_PA * length * t
    _ramp_forces([plate], 0.0, load)
    def plate_at_rest():
        return settler.at_rest() and body.state.vel.norm() < settler.p["settle_velocity_m_s"]

    settler.run("surface compaction", plate_at_rest)
    # unloaded, the surface springs back: the plate rides it up, resting on it under its own weight
    _ramp_forces([plate], load, 0.0)
    settler.run("surface rebound", plate_at_rest)
    level = body.state.pos[1] - half
    O.bodies.erase(plate)
    lv.update(asphalt_top=asphalt_top, ballast_surface_compacted=level)
    return level


def _seat_and_tamp(settler, info, surface):
    """Stage: lay the sleepers on the levelled surface and tamp them, held level and in place.

    Each sleeper (a rigid clump of disks filling the type III section) is laid SEAT_GAP_M above the
    compacted surface with its rotation and horizontal motion blocked, as the rails hold it, and
    loaded TAMP_CYCLES times to TAMP_PRESSURE_PA on its base and unloaded, each load held until the
    bed is at rest. The sleepers stay held until the cribs are filled.
    """
    bed_cal, t, res = info["bed_cal"], info["thickness_m"], RESOLUTIONS[settler.p["resolution"]]
    bottom = surface + SEAT_GAP_M
    for xc in info["sleeper_x_m"]:
        disks = packing.polygon_fill(sleeper_outline(xc, bottom), res["sleeper_disk_radius_m"])
        cid, _ = O.bodies.appendClumped([utils.sphere((x, y, 0), r, material=info["materials"]["sleeper"])
                                         for x, y, r in disks], discretization=0)
        sleeper = O.bodies[cid]
        sleeper.state.blockedDOFs = "xzXYZ"
        sleeper.state.mass = bed_cal["sleeper_mass_per_length_kg_m"] * t
        # rectangle approximation of the section's polar moment, isotropic so the clump's frame does not matter
        inertia = sleeper.state.mass * (SLEEPER_BOTTOM_WIDTH_M ** 2 + SLEEPER_HEIGHT_M ** 2) / 12.0
        sleeper.state.inertia = (inertia, inertia, inertia)
        info["ids"]["sleepers"].append(cid)
    info["middle_sleeper"] = info["ids"]["sleepers"][len(info["ids"]["sleepers"]) // 2]
    placed = float(np.mean([O.bodies[i].state.pos[1] for i in info["ids"]["sleepers"]]))
    settler.run("sleepers laid", settler.at_rest)
    for cycle in range(TAMP_CYCLES):
        for start, end in ((0.0, TAMP_PRESSURE_PA), (TAMP_PRESSURE_PA, 0.0)):
            ramp_sleeper_pressure(info, start, end)
            settler.run(f"tamping cycle {cycle + 1}", settler.at_rest)
    info["sleeper_drop_after_seating_m"] = placed - float(np.mean([O.bodies[i].state.pos[1]
                                                                   for i in info["ids"]["sleepers"]]))
    sleeper_bottom = float(np.mean([np.min(_member_disks(i)[:, 1] - _member_disks(i)[:, 2])
                                    for i in info["ids"]["sleepers"]]))
    info["levels"].update(sleeper_bottom=sleeper_bottom, ballast_top=sleeper_bottom + BURIED_DEPTH_M)


def ramp_sleeper_pressure(info, start_Pa, end_Pa):
    """Ramp a vertical load on every sleeper from ``start_Pa`` to ``end_Pa`` of base pressure (downward).

    Ramped over TAMP_RAMP_CHUNKS x TAMP_RAMP_STEPS steps, not stepped: a sudden load would drive the
    sleepers in by its impact. The load stays on (``O.forces.setPermF``) until ramped to 0.
    """
    area = SLEEPER_BOTTOM_WIDTH_M * info["thickness_m"]
    _ramp_forces(info["ids"]["sleepers"], -start_Pa * area, -end_Pa * area)


def _ramp_forces(ids, start_N, end_N):
    """Ramp a permanent vertical force (N, upward positive) on the bodies ``ids`` over TAMP_RAMP_CHUNKS chunks."""
    for k in range(1, TAMP_RAMP_CHUNKS + 1):
        for i in ids:
            O.forces.setPermF(i, (0, start_N + (end_N - start_N) * k / TAMP_RAMP_CHUNKS, 0))
        O.run(TAMP_RAMP_STEPS, True)


def _fill_cribs(settler, info, rng, n_sizes=1500, tries=10):
    """Stage: fill the cribs to the crib level and compact them; return the stones added.

    As a ballast train fills the cribs after tamping, clumps of the Table 2 gradation are dropped
    onto the bed (sleepers included) wherever they come to rest below the crib level (the sleepers'
    base plus the buried depth 0.185 m). They settle with little friction (vibratory compaction) and
    then take the ballast's. Then the ballast's masses are set to the declared bulk density over its
    actual area.
    """
    res = RESOLUTIONS[settler.p["resolution"]]
    templates, areas = shapes.template_set(5, rng, n_disks=res["ballast_disks"])
    pile = np.array([(b.state.pos[0], b.state.pos[1], b.shape.radius) for b in O.bodies
                     if isinstance(b.shape, Sphere)])
    sizes = gradation.sample_sizes(gradation.BALLAST_SIEVES_MM, gradation.BALLAST_PASSING_PCT, BALLAST_MIN_MM,
                                   gradation.BALLAST_SIEVES_MM[-1], n_sizes * float(np.mean(areas)) * 30.0 ** 2,
                                   float(np.mean(areas)), rng) * 1e-3
    lv, t = info["levels"], info["thickness_m"]
    added = packing.drop_clumps((0.0, info["length_m"]), 0.0, sizes, templates, rng, tries=tries, pile=pile,
                                max_top=lv["ballast_top"])
    ballast = O.materials[info["materials"]["ballast"]]
    crib = O.materials.append(CohFrictMat(young=ballast.young, poisson=ballast.poisson, density=ballast.density,
                                          frictionAngle=math.atan(DEPOSITION_FRICTION), isCohesive=False,
                                          momentRotationLaw=ballast.momentRotationLaw, etaRoll=min(ballast.etaRoll, 0.0),
                                          alphaKr=ballast.alphaKr, alphaKtw=0.0, label="crib_deposition"))
    new = []
    for disks in added:
        cid, members = O.bodies.appendClumped([utils.sphere((x, y, 0), r, material=crib) for x, y, r in disks],
                                              discretization=8)
        O.bodies[cid].state.blockedDOFs = "zXY"
        _set_plane_mass(O.bodies[cid], 1.0, t)
        new.append((cid, members))
        info["ids"]["ballast"].append(cid)
    # one solid density for every stone: the declared bulk density over the ballast's area (to the
    # crib level, less the sleepers' buried sections)
    sleeper_area = 0.5 * (SLEEPER_BOTTOM_WIDTH_M + SLEEPER_TOP_WIDTH_M) * SLEEPER_HEIGHT_M
    buried_area = sleeper_area * BURIED_DEPTH_M / SLEEPER_HEIGHT_M  # near enough for a slightly tapered section
    ballast_area = info["length_m"] * (lv["ballast_top"] - lv["asphalt_top"]) - len(info["sleeper_x_m"]) * buried_area
    stones = [O.bodies[c] for c in info["ids"]["ballast"]]
    for b in stones:
        _set_plane_mass(b, 1.0, t)
    _set_mass(stones, info["bed_cal"]["ballast_bulk_density_kg_m3"] * ballast_area * t)
    # vibratory compaction for a fixed time: with little friction the crib's free slopes would creep on
    O.run(CRIB_COMPACTION_STEPS, True)
    settler.steps["crib compaction"] = CRIB_COMPACTION_STEPS
    for _, members in new:
        for m in members:
            O.bodies[m].material = ballast
    _refresh_friction()
    settler.run("cribs filled", settler.at_rest)
    info["n_ballast"] = len(info["ids"]["ballast"])
    info["n_ballast_disks"] = sum(len(O.bodies[c].shape.members) for c in info["ids"]["ballast"])
    info["ballast_mass_kg"] = sum(b.state.mass for b in stones)
    return len(added)


def _release(settler, info):
    """Stage: let the sleepers move up, down and along the track, their pitch still held, and settle.

    Fastened rails hold every sleeper's pitch (in-plane rotation) in service, and every run of the
    package holds it (resistance, track); a sleeper released free to rotate rocks onto the highest
    stones of its seat, a tilt no track has.
    """
    for i in info["ids"]["sleepers"]:
        O.forces.setPermF(i, (0, 0, 0))
        O.bodies[i].state.blockedDOFs = "zXYZ"
    settler.run("at rest", settler.at_rest)


def _prepare(p, info):
    """Deposit, level and compact, seat and tamp, fill the cribs, settle at rest (the stages above).

    Settling ends on the bodies' own motion (:meth:`Settler.at_rest`: every sleeper and REST_SHARE of
    the ballast stones slower than ``settle_velocity_m_s``), not on a force ratio that the stiff bonded
    layers dominate; only the loose deposit, before there is a sleeper, ends on forces balanced.
    """
    settler = Settler(p, info)
    newton = integrator()
    damping, newton.damping = newton.damping, SETTLE_DAMPING
    _deposit(settler, info)
    info["deposition_steps"] = O.iter - settler.start
    surface = _level_and_compact(settler, info)
    _seat_and_tamp(settler, info, surface)
    info["crib_refill"] = _fill_cribs(settler, info, np.random.default_rng(p["seed"] + 1000))
    _release(settler, info)
    newton.damping = damping
    info["stage_steps"] = settler.steps
    info["settle_steps"] = O.iter - settler.start
    info["settle_time_s"] = O.time
    info["settle_unbalanced"] = utils.unbalancedForce()
    info["settle_rms_velocity_m_s"] = _rms_velocity()
