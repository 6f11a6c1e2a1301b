"""The plane asphalt graded gravel specimen for uniaxial compression (run under yade).

Geometry: a 50 mm x 100 mm section of the cylinder (the paper's Figure 3), in
the x-y plane, between two rigid platens. Coarse aggregate (sieve sizes
4.75-19 mm of AC-16) are in-plane clumps of overlapping spheres; the fine
aggregate with the mineral powder and binder (the asphalt mortar, < 4.75 mm) is
represented by single spheres of one nominal size, as the paper does (its
"0.5 mm" balls). All centres lie in z = 0 and every body's z translation and x,
y rotations are blocked.

Bonds: CohFrict (lib/bonds.py; the study's default) or YADE's Cpm damage law (``bond_law`` 'cpm':
:func:`cpm_materials`, :func:`cpm_interaction_loop`, :func:`form_cpm_bonds`). Cpm's bonds soften
after their onset strain (exponentially, over ``relative_ductility`` x that strain, in tension and, by
``shear_damage_contribution``, in shear) instead of holding and then breaking outright.

Out-of-plane thickness: stresses are platen forces divided by the specimen
width times ``thickness_m``, declared as one fine-sphere diameter (the model is
a single sheet of spheres). With that choice the calibrated contact modulus and
bond strengths do not depend on the resolution to first order (contact
stiffness ~ E * R and bond strength ~ sigma * R^2, divided by a width times a
thickness ~ R each).
"""
import numpy as np
from yade import O
from yade.wrapper import Bo1_Box_Aabb, Bo1_Sphere_Aabb, ForceResetter, GlobalStiffnessTimeStepper
from yade.wrapper import InsertionSortCollider, NewtonIntegrator
from yade.wrapper import (CpmMat, FrictMat, Ig2_Box_Sphere_ScGeom, Ig2_Sphere_Sphere_ScGeom, InteractionLoop,
                          Ip2_CpmMat_CpmMat_CpmPhys, Ip2_FrictMat_CpmMat_FrictPhys, Law2_ScGeom_CpmPhys_Cpm,
                          Law2_ScGeom_FrictPhys_CundallStrack, MatchMaker)
from yade import utils

from lib import bonds, gradation, packing, shapes

WIDTH_M = 0.050
HEIGHT_M = 0.100
COARSE_MIN_MM = 4.75  # coarse/fine split of the paper: 0-5 mm fine, 5-20 mm coarse
COARSE_MAX_MM = 19.0

# Resolutions: the fine-sphere radius sets the particle count; the coarse clumps
# follow the gradation (their number is fixed by the physics, not the resolution).
# density_scaling: the masses' factor where the script's is 0 (see yade_scripts/specimen.py). Smoke
# keeps 4: at 16 its coarse packing rang at the platens' start (seed 7 stopped after a 0.08 MPa
# seating transient at strain 0.003, no bond broken); paper: 16 as default, not run.
RESOLUTIONS = {
    "smoke": {"fine_radius_m": 1.4e-3, "coarse_disks": 4, "density_scaling": 4.0},
    "default": {"fine_radius_m": 0.75e-3, "coarse_disks": 6, "density_scaling": 16.0},
    # 0.42 mm gives ~4400 fine spheres, the paper's 4427; the paper's 912 "clump
    # elements" cannot be 5-20 mm clumps in a 50 x 100 mm section (they would
    # need ~7 times its area), so 912 is read as the number of disks making up
    # the coarse clumps: ~30 clumps of 30 disks.
    "paper": {"fine_radius_m": 0.42e-3, "coarse_disks": 30, "density_scaling": 16.0},
}

# The calibration values each bond law reads (yade_scripts/specimen.py refuses a file without them).
_COMMON_KEYS = ("mortar_young_Pa", "aggregate_young_Pa", "platen_young_Pa", "stiffness_ratio_ks_kn", "friction_angle_rad",
                "platen_friction_angle_rad", "mortar_density_kg_m3", "aggregate_density_kg_m3")
CALIBRATION_KEYS = {
    "cohfrict": _COMMON_KEYS + ("alpha_kr", "mortar_bond_normal_Pa", "mortar_bond_shear_Pa", "film_bond_normal_Pa",
                                "film_bond_shear_Pa", "bond_ductility"),
    "cpm": _COMMON_KEYS + ("shear_cohesion_Pa", "crack_onset_strain", "relative_ductility",
                           "shear_damage_contribution", "film_strength_ratio"),
}


def build(p, cal, rng):
    """Create materials, bodies, platens and engines of the specimen.

    Parameters
    ----------
    p : dict
        Script parameters as used (validated).
    cal : dict
        Calibrated bond parameters.
    rng : numpy.random.Generator

    Returns
    -------
    dict
        Body ids and derived quantities (counts, thickness, areas).
    """
    res = RESOLUTIONS[p["resolution"]]
    r_fine = res["fine_radius_m"]
    templates, tmpl_areas = shapes.template_set(p["n_shapes"], rng, n_disks=res["coarse_disks"])
    target = p["coarse_area_fraction"] * WIDTH_M * HEIGHT_M
    sizes = gradation.sample_sizes(
        p["gradation_sieves_mm"], p["gradation_passing_pct"], COARSE_MIN_MM, COARSE_MAX_MM,
        target_area=target / 1e-6, area_factor=float(np.mean(tmpl_areas)), rng=rng) * 1e-3
    lower, upper = (0.0, 0.0), (WIDTH_M, HEIGHT_M)
    coarse, which, missed = packing.place_clumps(lower, upper, sizes, templates, rng)
    fine = packing.lattice_fill(lower, upper, r_fine, rng, obstacles=coarse)

    cpm = p["bond_law"] == "cpm"
    mortar, aggregate, platen_mat = cpm_materials(cal) if cpm else bonds.asphalt_materials(cal)
    fine_ids = O.bodies.append([utils.sphere((x, y, 0), r, material=mortar) for x, y, r in fine])
    for i in fine_ids:
        O.bodies[i].state.blockedDOFs = "zXY"
    clump_ids, member_kind = [], {}
    for disks in coarse:
        cid, members = O.bodies.appendClumped(
            [utils.sphere((x, y, 0), r, material=aggregate) for x, y, r in disks], discretization=10)
        O.bodies[cid].state.blockedDOFs = "zXY"
        clump_ids.append(cid)
        for m in members:
            member_kind[m] = cid
    thickness = 2 * float(np.mean(fine[:, 2]))
    half = 0.5 * WIDTH_M
    # Platens flush with the packing's extreme points, so both bear from the first step.
    all_disks = np.vstack([fine] + coarse)
    y_low = float(np.min(all_disks[:, 1] - all_disks[:, 2]))
    y_high = float(np.max(all_disks[:, 1] + all_disks[:, 2]))
    bottom = O.bodies.append(utils.box((half, y_low - r_fine, 0), (WIDTH_M, r_fine, 5 * thickness), fixed=True,
                                       material=platen_mat))
    top = O.bodies.append(utils.box((half, y_high + r_fine, 0), (WIDTH_M, r_fine, 5 * thickness),
                                    fixed=True, material=platen_mat))

    loop, law = cpm_interaction_loop() if cpm else bonds.interaction_loop()
    O.engines = [
        ForceResetter(),
        InsertionSortCollider([Bo1_Sphere_Aabb(label="bo_sphere"), Bo1_Box_Aabb()], label="collider"),
        loop,
        GlobalStiffnessTimeStepper(timestepSafetyCoefficient=p["dt_safety"], timeStepUpdateInterval=50,
                                   defaultDt=0.5 * utils.PWaveTimeStep(), label="timestepper"),
        NewtonIntegrator(damping=p["local_damping"], gravity=(0, 0, 0), label="newton"),
    ]
    if not cpm:
        bonds.set_bond_viscosity(law, p["bond_viscosity"])

    def bond_type(id1, id2):
        k1, k2 = member_kind.get(id1), member_kind.get(id2)
        if id1 in (top, bottom) or id2 in (top, bottom):
            return None
        if k1 is not None and k2 is not None:
            return "coarse-coarse"
        if k1 is not None or k2 is not None:
            return "mortar-coarse"
        return "mortar-mortar"

    if cpm:
        bond_counts = form_cpm_bonds(p["bond_range"], bond_type, cal["film_strength_ratio"])
    else:
        bond_counts = _form_cohfrict_bonds(p, cal, bond_type, rng)
    solid = float(np.pi * np.sum(fine[:, 2] ** 2) + packing.solid_area(coarse))
    return {
        "fine_ids": list(fine_ids), "clump_ids": clump_ids, "top": top, "bottom": bottom,
        "n_fine": len(fine_ids), "n_coarse": len(clump_ids), "n_coarse_disks": len(member_kind),
        "coarse_missed": missed, "thickness_m": thickness, "fine_radius_m": r_fine,
        "coarse_area_fraction": packing.solid_area(coarse) / (WIDTH_M * HEIGHT_M),
        "solid_area_fraction": solid / (WIDTH_M * HEIGHT_M), "bonds": bond_counts,
        "mean_fine_diameter_m": thickness, "height_m": y_high - y_low,
    }


def _form_cohfrict_bonds(p, cal, bond_type, rng):
    """The CohFrict bonds of the calibration (lib/bonds.py); returns the count per bond type."""
    strengths = {
        "mortar-mortar": (cal["mortar_bond_normal_Pa"], cal["mortar_bond_shear_Pa"], True),
        "mortar-coarse": (cal["mortar_bond_normal_Pa"], cal["mortar_bond_shear_Pa"], True),
        "coarse-coarse": (cal["film_bond_normal_Pa"], cal["film_bond_shear_Pa"], False),
    }
    return bonds.form_bonds(p["bond_range"], bond_type, strengths, cal["bond_ductility"], cal["alpha_kr"],
                            strength_cv=cal.get("bond_strength_cv", 0.0), rng=rng)


def cpm_materials(cal):
    """Append the mortar and aggregate ``CpmMat`` and the platens' ``FrictMat``; return their ids.

    Spheres made with a ``CpmMat`` get the ``CpmState`` the Cpm law writes to when a bond breaks
    (docs/yade-pitfalls.md). Cpm's tensile strength is ``E * crack_onset_strain``; its damage grows
    with the equivalent strain (normal opening, plus ``shear_damage_contribution`` x the shear strain)
    and softens the bond exponentially (``damLaw`` 1) over ``relative_ductility`` x the onset strain.
    """
    common = dict(poisson=cal["stiffness_ratio_ks_kn"], frictionAngle=cal["friction_angle_rad"],
                  sigmaT=cal["shear_cohesion_Pa"], epsCrackOnset=cal["crack_onset_strain"],
                  relDuctility=cal["relative_ductility"], equivStrainShearContrib=cal["shear_damage_contribution"],
                  damLaw=1)
    mortar = O.materials.append(CpmMat(young=cal["mortar_young_Pa"], density=cal["mortar_density_kg_m3"],
                                       label="mortar", **common))
    aggregate = O.materials.append(CpmMat(young=cal["aggregate_young_Pa"], density=cal["aggregate_density_kg_m3"],
                                          label="aggregate", **common))
    platen = O.materials.append(FrictMat(young=cal["platen_young_Pa"], poisson=cal["stiffness_ratio_ks_kn"],
                                         density=7800, frictionAngle=cal["platen_friction_angle_rad"], label="platen"))
    return mortar, aggregate, platen


def cpm_interaction_loop():
    """The InteractionLoop of the Cpm specimen; returns (loop, law).

    Two materials in one bond take the harmonic mean of their moduli, not Cpm's default arithmetic
    mean (:func:`form_cpm_bonds` then sets each bond's stiffness). No contact is cohesive until
    :func:`form_cpm_bonds` says so. The platens touch the spheres through frictional contacts.
    """
    law = Law2_ScGeom_CpmPhys_Cpm(label="bond_law")
    loop = InteractionLoop(
        [Ig2_Sphere_Sphere_ScGeom(label="ig_ss"), Ig2_Box_Sphere_ScGeom(label="ig_bs")],
        [Ip2_CpmMat_CpmMat_CpmPhys(cohesiveThresholdIter=0, E=MatchMaker(algo="harmAvg"), label="ip_bond"),
         Ip2_FrictMat_CpmMat_FrictPhys()],
        [law, Law2_ScGeom_FrictPhys_CundallStrack()],
    )
    return loop, law


def form_cpm_bonds(detection_factor, bond_type, film_strength_ratio):
    """Make the initial neighbours' Cpm contacts cohesive; return the count per bond type.

    As lib/bonds.form_bonds does for CohFrict: the pairs closer than ``detection_factor`` x (R1 + R2),
    with the gap capped at (detection_factor - 1) x 2 min(R1, R2), bond on the geometry as it is (Cpm
    stores the initial gap, so a bond starts stress-free). Each bond's stiffness is that of its two
    halves in series, each of its own material (see the reference length below). Contacts made later
    are frictional only, with Cpm's own centre-to-centre stiffness.
    Coarse-coarse bonds (the mortar film between stones) get ``film_strength_ratio`` x the onset
    strain, fracture strain and cohesion.
    """
    collider_functor = next(e for e in O.engines if isinstance(e, InsertionSortCollider)).boundDispatcher.functors[0]
    loop = next(e for e in O.engines if isinstance(e, InteractionLoop))
    geom_functor, ip_functor = loop.geomDispatcher.functors[0], loop.physDispatcher.functors[0]
    integrators = [e for e in O.engines if isinstance(e, (NewtonIntegrator, GlobalStiffnessTimeStepper))]
    for engine in integrators:
        engine.dead = True
    collider_functor.aabbEnlargeFactor = detection_factor
    geom_functor.interactionDetectionFactor = detection_factor
    ip_functor.cohesiveThresholdIter = O.iter + 2  # contacts made in the two bonding steps only
    O.step()  # the collider finds the pairs
    O.step()  # geometry and bonds are created (the law sets each bond's reference length)
    geom_functor.interactionDetectionFactor = 1.0
    collider_functor.aabbEnlargeFactor = 1.0
    counts = {}
    for inter in list(O.interactions):
        phys = inter.phys
        if not getattr(phys, "isCohesive", False):
            continue
        kind = bond_type(inter.id1, inter.id2)
        gap = -inter.geom.penetrationDepth
        if kind is None or gap > (detection_factor - 1.0) * 2.0 * min(inter.geom.refR1, inter.geom.refR2):
            O.interactions.erase(inter.id1, inter.id2)
            continue
        # Cpm's bond is a bar from centre to centre (k = E A / L), so a mortar sphere's bond to a stone's
        # member of radius R would be as soft as mortar over r + R. Each half deforms with its own
        # material instead (k = A / (r1/E1 + r2/E2), CohFrict's springs in series): the reference length
        # becomes E (r1/E1 + r2/E2) (r1 + r2 when both are alike); the strains follow from it.
        r1, r2 = inter.geom.refR1, inter.geom.refR2
        young1, young2 = O.bodies[inter.id1].mat.young, O.bodies[inter.id2].mat.young
        phys.refLength = phys.E * (r1 / young1 + r2 / young2)
        phys.kn = phys.crossSection * phys.E / phys.refLength
        phys.ks = phys.crossSection * phys.G / phys.refLength
        if kind == "coarse-coarse":
            phys.epsCrackOnset *= film_strength_ratio
            phys.epsFracture *= film_strength_ratio
            phys.undamagedCohesion *= film_strength_ratio
        counts[kind] = counts.get(kind, 0) + 1
    # as in lib/bonds.form_bonds: flush the bonding steps' unsynchronised forces, then let the
    # timestepper find dt from the bonds' stiffness
    O.forces.f(0, sync=True)
    loop.dead = True
    for engine in integrators:
        engine.dead = False
    O.step()
    loop.dead = False
    bonds.settle_timestep()
    return counts


# A Cpm bond counts as broken from this damage on: it carries under 1 % of its undamaged tension (Cpm itself
# deletes a bond only once it opens past its omegaThreshold, ~1).
CPM_BROKEN_DAMAGE = 0.99


def intact_cpm_bonds():
    """Number of cohesive Cpm contacts whose damage is below :data:`CPM_BROKEN_DAMAGE`."""
    return sum(1 for inter in O.interactions
               if getattr(inter.phys, "isCohesive", False) and inter.phys.omega < CPM_BROKEN_DAMAGE)


def scale_density(model, factor):
    """Multiply the masses and inertias of the specimen's particles by ``factor`` (density scaling).

    A quasi-static test may trade inertia for time: the critical step grows as
    sqrt(factor), and so does the inertial number, which the script reports
    with the scaled density (it must stay below 1e-3). The platens are driven
    at a prescribed speed, so their mass does not matter; gravity is off, so
    no weight changes.
    """
    if factor == 1.0:
        return
    for i in model["fine_ids"] + model["clump_ids"]:
        state = O.bodies[i].state
        state.mass *= factor
        state.inertia = state.inertia * factor
