"""Mechanisms that a run switches on the settled bed (run under yade); all off in the paper's baseline.

- :func:`set_ballast_viscous_damping`: viscous dashpots on the ballast contacts (the track runs);
- :func:`apply_rail_panel_load`: the rail panel's dead load on the sleepers (the resistance runs);
- :func:`restrain_sleeper_uplift`: the rails holding the pushed sleeper down (the resistance runs).

They act on a bed that lib/bed.py has built or loaded, and change nothing in how a bed is built and
settled. They live apart from lib/bed.py because that module's code is part of the settled beds'
cache key (``bed.builder_fingerprint``): an edit here does not make the cached, shipped
(calibration/bed/settled) or test (tests/fixtures/smoke_bed) beds stale.
"""
from yade import O, utils
from yade.wrapper import (
    FrictViscoMat,
    Ip2_FrictMat_FrictViscoMat_FrictViscoPhys,
    Ip2_FrictViscoMat_FrictViscoMat_FrictViscoPhys,
    Law2_ScGeom_FrictViscoPhys_CundallStrackVisco,
    NewtonIntegrator,
    PyRunner,
)

from lib.bed import SLEEPER_LENGTH_M
from lib.bed_ranges import uplift_restraint_kN


def set_ballast_viscous_damping(info, damping_ratio):
    """Give every ballast contact a viscous normal dashpot at ``damping_ratio`` of critical.

    YADE's bonded CohFrict law has no viscous damping; its frictional
    FrictViscoPM law is the same linear spring and Coulomb slider plus a normal
    dashpot c_n = damping_ratio * 2 sqrt(m_eff k_n) (Ip2's ``betan``). The
    ballast material is replaced by a FrictViscoMat with the same modulus,
    stiffness ratio, friction and density, and the contacts are re-formed under
    it (their shear forces carried over, so the settled bed keeps its state).
    FrictViscoPM has no moment law: the ballast's rolling resistance (the CohFrict moment
    law's ``etaRoll``), which gives the plane ballast its strength, is lost with it
    (docs/track.md, Shortfalls, gives what that does to the track).

    YADE cannot give a contact whose first body is a FrictViscoMat and second a
    CohFrictMat a physics (InteractionLoop asserts on a swapped Ip2). Sphere
    contacts are ordered by id: the asphalt and subgrade come before the ballast
    (CohFrict first: fine), but the sleepers, set in after it, would not be, so
    they get a FrictViscoMat copy of their material with no dashpot of its own
    (a contact takes the larger betan: the ballast's). Box-sphere contacts have
    the wall first, so the walls keep their CohFrict material. Asphalt and
    subgrade keep their bonded law; their contacts with the ballast get the
    dashpot.

    Ip2 takes m_eff from the two bodies in contact, which for a clump are its
    member spheres: each member is given its clump's mass (members' masses play
    no part in a clump's motion), so the damping is that of the clumps, as in PFC.

    Returns {"ballast_contacts": re-formed contacts, ...}; a ratio of 0 changes
    nothing (the baseline).
    """
    if damping_ratio <= 0:
        return {"ballast_contacts": 0, "damping_ratio": 0.0}
    if damping_ratio > 1:
        raise ValueError(f"ballast viscous damping ratio must be <= 1 (critical), got {damping_ratio}")
    copies = {}

    def viscous_copy(material, betan):
        key = (material.id, betan)
        if key not in copies:
            copies[key] = O.materials.append(FrictViscoMat(
                young=material.young, poisson=material.poisson, density=material.density,
                frictionAngle=material.frictionAngle, betan=betan, label=f"{material.label}_viscous"))
        return O.materials[copies[key]]

    changed = set()
    for group, betan in (("ballast", damping_ratio), ("sleepers", 0.0)):
        for bid in info["ids"][group]:
            body = O.bodies[bid]
            parts = list(body.shape.members) if body.isClump else [bid]
            for m in parts:
                member = O.bodies[m]
                member.material = viscous_copy(member.material, betan)
                if body.isClump:
                    member.state.mass = body.state.mass
                changed.add(m)
    loop = next(e for e in O.engines if e.__class__.__name__ == "InteractionLoop")
    loop.physDispatcher.functors = loop.physDispatcher.functors + [
        Ip2_FrictViscoMat_FrictViscoMat_FrictViscoPhys(label="ip_ballast_viscous"),
        Ip2_FrictMat_FrictViscoMat_FrictViscoPhys(label="ip_ballast_viscous_other")]
    loop.lawDispatcher.functors = loop.lawDispatcher.functors + [
        Law2_ScGeom_FrictViscoPhys_CundallStrackVisco(label="law_ballast_viscous")]
    shear = {}
    for i in O.interactions:
        if i.isReal and (i.id1 in changed or i.id2 in changed):
            shear[(i.id1, i.id2)] = i.phys.shearForce
    for pair in shear:
        O.interactions.erase(*pair)
    O.step()  # the collider re-detects the pairs and Ip2 gives them FrictViscoPhys
    carried = 0
    for (a, b), force in shear.items():
        if O.interactions.has(a, b) and O.interactions[a, b].isReal:
            O.interactions[a, b].phys.shearForce = force
            carried += 1
    return {"ballast_contacts": len(shear), "shear_forces_carried": carried, "damping_ratio": damping_ratio}


def apply_rail_panel_load(info, load_kN, settle_unbalanced, max_steps=50000):
    """Put a constant downward load (kN per whole sleeper) on every sleeper and let the bed take it.

    The slice carries load_kN * t / SLEEPER_LENGTH_M. Returns the steps it took
    (0 when the load is off).
    """
    if load_kN <= 0:
        return {"settle_steps": 0}
    force = -1e3 * load_kN * info["thickness_m"] / SLEEPER_LENGTH_M
    for sid in info["ids"]["sleepers"]:
        O.forces.setPermF(sid, (0, force, 0))
    start = O.iter
    O.run(500, True)
    while utils.unbalancedForce() > settle_unbalanced and O.iter - start < max_steps:
        O.run(1000, True)
    return {"settle_steps": O.iter - start}


def restrain_sleeper_uplift(info, sleeper_id, stiffness_kN_mm):
    """Hold a sleeper's vertical motion with a linear spring: the rails it is fastened to.

    A pushed sleeper dilates the ballast under it and rises; fastened to the
    rails it cannot rise freely, so its base presses harder on the ballast and
    the base friction grows. The spring acts from the sleeper's level at this
    call, with ``stiffness_kN_mm`` per whole sleeper (the slice takes t / 2.6 m
    of it), applied every step by a PyRunner before the integrator (one body:
    a few microseconds a step). Its force is capped at
    ``lib/bed_ranges.UPLIFT_RESTRAINT_CAP_KN`` (beyond that the rails would
    lift the panel). Returns a function giving the spring's force on the whole
    sleeper (kN, downward positive), or None when the stiffness is 0.
    """
    if stiffness_kN_mm <= 0:
        return None
    scale = info["thickness_m"] / SLEEPER_LENGTH_M  # whole sleeper -> slice
    state = O.bodies[sleeper_id].state
    y0 = state.pos[1]

    def whole_sleeper_kN():
        return uplift_restraint_kN((state.pos[1] - y0) * 1e3, stiffness_kN_mm)

    def spring():
        O.forces.addF(sleeper_id, (0.0, -1e3 * whole_sleeper_kN() * scale, 0.0))

    # PyRunner evaluates its command in yade's __main__ namespace
    import __main__
    __main__._sleeper_uplift_spring = spring
    engines = list(O.engines)
    at = next(i for i, e in enumerate(engines) if isinstance(e, NewtonIntegrator))
    O.engines = engines[:at] + [PyRunner(command="_sleeper_uplift_spring()", iterPeriod=1,
                                         label="sleeper_uplift_spring")] + engines[at:]
    return whole_sleeper_kN
