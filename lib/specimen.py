"""The plane asphalt graded gravel specimen for uniaxial compression (run under yade).

Geometry: a 50 mm x 100 mm section of the cylinder (the paper's Figure 3), in
the x-y plane, between two rigid platens. Coarse aggregate (sieve sizes
4.75-19 mm of AC-16) are in-plane clumps of overlapping spheres; the fine
aggregate with the mineral powder and binder (the asphalt mortar, < 4.75 mm) is
represented by single spheres of one nominal size, as the paper does (its
"0.5 mm" balls). All centres lie in z = 0 and every body's z translation and x,
y rotations are blocked.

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

    mortar, aggregate, platen_mat = bonds.asphalt_materials(cal)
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

    loop, law = bonds.interaction_loop()
    O.engines = [
        ForceResetter(),
        InsertionSortCollider([Bo1_Sphere_Aabb(label="bo_sphere"), Bo1_Box_Aabb()], label="collider"),
        loop,
        GlobalStiffnessTimeStepper(timestepSafetyCoefficient=p["dt_safety"], timeStepUpdateInterval=50,
                                   defaultDt=0.5 * utils.PWaveTimeStep(), label="timestepper"),
        NewtonIntegrator(damping=p["local_damping"], gravity=(0, 0, 0), label="newton"),
    ]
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

    strengths = {
        "mortar-mortar": (cal["mortar_bond_normal_Pa"], cal["mortar_bond_shear_Pa"], True),
        "mortar-coarse": (cal["mortar_bond_normal_Pa"], cal["mortar_bond_shear_Pa"], True),
        "coarse-coarse": (cal["film_bond_normal_Pa"], cal["film_bond_shear_Pa"], False),
    }
    bond_counts = bonds.form_bonds(p["bond_range"], bond_type, strengths, cal["bond_ductility"], cal["alpha_kr"],
                                   strength_cv=cal.get("bond_strength_cv", 0.0), rng=rng)
    solid = float(np.pi * np.sum(fine[:, 2] ** 2) + packing.solid_area(coarse))
    return {
        "fine_ids": list(fine_ids), "clump_ids": clump_ids, "top": top, "bottom": bottom,
        "n_fine": len(fine_ids), "n_coarse": len(clump_ids), "n_coarse_disks": len(member_kind),
        "coarse_missed": missed, "thickness_m": thickness, "fine_radius_m": r_fine,
        "coarse_area_fraction": packing.solid_area(coarse) / (WIDTH_M * HEIGHT_M),
        "solid_area_fraction": solid / (WIDTH_M * HEIGHT_M), "bonds": bond_counts,
        "mean_fine_diameter_m": thickness, "height_m": y_high - y_low,
    }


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
