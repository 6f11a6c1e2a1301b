"""Viscous dashpots in parallel with the ballast's contacts (the track runs): the paper's contact damping.

The paper's PFC2D model damps every contact with a normal and a shear dashpot at a fraction of critical
damping (Table 3: 0.5) and no local damping. YADE 2023.02a has no contact law with a dashpot and a rolling
limit, and the plane ballast's strength is its rolling resistance (the CohFrict moment law), so the
dashpots are added beside the CohFrict contacts, not in place of them:

- every member disk of a ballast stone and of a sleeper gets a *ghost*: a coincident disk of the same
  radius, added to the same clump, of a ViscElMat whose interaction mask meets only the other ghosts. Two
  ghosts overlap exactly where their disks do, so each ballast-ballast and ballast-sleeper contact gets a
  ghost contact beside it (Law2_ScGeom_ViscElPhys_Basic): a normal spring and dashpot, a shear dashpot;
- YADE cuts a ViscEl contact's normal force kn d + cn v at 0 (no tension), so a ghost with a dashpot
  only would damp the approach and not the separation. The ghost therefore carries a share
  ``spring_share`` s of the contact's normal stiffness, and the CohFrict contact the rest (its materials'
  moduli x (1 - s)): the pair's stiffness is unchanged, and the dashpot acts both ways as long as its
  force stays below the ghost's spring force (at the 10-100 Hz of the study, far below the contacts'
  own ~1 kHz, that holds for oscillations up to about s / (2 xi f / f_contact) times the overlap);
- the CohFrict contact's Coulomb and rolling limits act on its own normal force, (1 - s) of the pair's
  at rest, so its friction coefficient and rolling limit are divided by (1 - s): the stone keeps the
  strength the biaxial test calibrated (the PFC model's slip limit, too, ignores the dashpot's force).

The ghost's constants follow from YADE's rules for a ViscEl pair, k = k1 k2 / (k1 + k2) for each of kn,
ks, cn and cs (checked in 2023.02a), and the CohFrict pair's kn = 2 E1 R1 E2 R2 / (E1 R1 + E2 R2):
a ghost of a disk of radius R on a body of mass m, in a material of modulus E and ks/kn ratio nu, has
kn = 2 s E R (the pair: s x the CohFrict pair's kn, exactly) and cn = 2 sqrt(2) xi sqrt(E R m),
cs = 2 sqrt(2) xi sqrt(nu E R m), which give the pair exactly xi of critical, 2 xi sqrt(kn m1 m2 /
(m1 + m2)), for two equal bodies, and within 10 % of it up to a mass ratio of 7 (:func:`pair_damping_ratio`).

Contacts with the asphalt, the subgrade and the walls get no dashpot (the asphalt's bonded contacts
would need their bond strengths rescaled as well; the walls have the boundary's own dashpots), and the
ballast's new contacts with them are made with the ballast's reduced modulus: up to (1 - s) softer.
"""
import math

GHOST_MASK = 2  # interaction mask of the ghosts: the model's own bodies have YADE's default 1, so they never meet
SPRING_SHARE = 0.2  # s: the share of a damped contact's normal stiffness its ghost carries
GHOST_SHEAR_SHARE = 1e-6  # the ghost's shear spring, x its normal one: ~0 (YADE needs one), the shear stays the CohFrict contact's
DISCRETIZATION = {"ballast": 8, "sleepers": 0}  # as lib/bed.py clumped them, so that a clump's centroid is recomputed alike


def ghost_normal_stiffness_N_m(young_Pa, radius_m, spring_share=SPRING_SHARE):
    """A ghost's kn (N/m): two of them make ``spring_share`` x the CohFrict pair's 2 E1 R1 E2 R2 / (E1 R1 + E2 R2)."""
    return 2.0 * spring_share * young_Pa * radius_m


def ghost_dashpot_N_s_m(stiffness_N_m, mass_kg, damping_ratio):
    """A ghost's dashpot (N s/m) for a disk whose own contact stiffness is ``stiffness_N_m`` (E R, or nu E R in shear).

    2 sqrt(2) xi sqrt(k m): two equal bodies in contact then have c1 c2 / (c1 + c2) = 2 xi sqrt(2 k m / 2),
    xi of critical for their pair stiffness 2 k k / (k + k) = k and reduced mass m / 2.
    """
    return 2.0 * math.sqrt(2.0) * damping_ratio * math.sqrt(stiffness_N_m * mass_kg)


def pair_damping_ratio(stiffness_N_m, masses_kg, damping_ratio):
    """Fraction of critical damping two ghosts give a contact (-).

    Parameters
    ----------
    stiffness_N_m : (float, float)
        The two disks' own stiffness E R (N/m).
    masses_kg : (float, float)
        The two bodies' masses (kg).
    damping_ratio : float
        The ghosts' nominal xi (-).

    Returns
    -------
    float
        c / (2 sqrt(kn m1 m2 / (m1 + m2))), with YADE's pair rules for c and the CohFrict pair's kn.
    """
    (k1, k2), (m1, m2) = stiffness_N_m, masses_kg
    c1, c2 = (ghost_dashpot_N_s_m(k, m, damping_ratio) for k, m in ((k1, m1), (k2, m2)))
    c = c1 * c2 / (c1 + c2)
    kn = 2.0 * k1 * k2 / (k1 + k2)
    return c / (2.0 * math.sqrt(kn * m1 * m2 / (m1 + m2)))


def moved_moment_ratio(disks, old_centre, new_centre):
    """J(new) / J(old): a plane body's polar moment about ``new_centre`` over that about ``old_centre`` (-).

    ``disks`` (x, y, r) in m, the centres (x, y, ...) in m; both moments from one raster
    (lib/shapes.area_moments), so that its error cancels.
    """
    from lib import shapes

    return (shapes.area_moments(disks, (new_centre[0], new_centre[1]))[1]
            / shapes.area_moments(disks, (old_centre[0], old_centre[1]))[1])


def compensated(limit, spring_share=SPRING_SHARE):
    """A Coulomb or rolling limit of the CohFrict contact that carries (1 - s) of the normal force (-)."""
    return limit / (1.0 - spring_share)


def check(damping_ratio, spring_share=SPRING_SHARE):
    """Refuse a damping ratio outside [0, 1] or a spring share outside (0, 1) (ValueError)."""
    if not 0.0 <= damping_ratio <= 1.0:
        raise ValueError(f"contact damping must be within [0, 1] of critical, got {damping_ratio}")
    if not 0.0 < spring_share < 1.0:
        raise ValueError(f"the ghosts' spring share must be within (0, 1), got {spring_share}")


def set_contact_dashpots(info, damping_ratio, spring_share=SPRING_SHARE):
    """Give the ballast's and the sleepers' contacts dashpots at ``damping_ratio`` of critical (module docstring).

    Call on a settled bed, after the boundary is set (its walls' moduli are read from the materials as they
    were) and before the bed comes to rest on it. Returns the record the track run writes:
    ``damping_ratio``, ``spring_share``, ``ghosts`` (disks), ``contacts_split`` (CohFrict contacts
    softened and given the compensated limits) and ``centroid_shift_m`` (largest move of a clump's
    centre on re-clumping: ~0, the ghosts add the same shape). A ratio of 0 changes nothing.
    """
    from yade import O, utils
    from yade.wrapper import Ip2_ViscElMat_ViscElMat_ViscElPhys, Law2_ScGeom_ViscElPhys_Basic, ViscElMat

    check(damping_ratio, spring_share)
    if damping_ratio == 0:
        return {"damping_ratio": 0.0, "spring_share": spring_share, "ghosts": 0, "contacts_split": 0,
                "centroid_shift_m": 0.0}
    groups = {g: list(info["ids"][g]) for g in DISCRETIZATION}
    damped = set()  # the member disks whose contacts get dashpots
    materials = {}
    for group, clumps in groups.items():
        for cid in clumps:
            body = O.bodies[cid]
            if not body.isClump:
                raise ValueError(f"{group} body {cid} is not a clump: its ghost would have nothing to ride on")
            for m in body.shape.members:
                damped.add(m)
                materials[O.bodies[m].material.id] = O.bodies[m].material
    young = {k: mat.young for k, mat in materials.items()}  # the pair stiffness the ghosts take their share of
    # the CohFrict side: (1 - s) of the stiffness, the limits compensated (module docstring)
    for mat in materials.values():
        mat.young *= 1.0 - spring_share
        mat.frictionAngle = math.atan(compensated(math.tan(mat.frictionAngle), spring_share))
        if getattr(mat, "etaRoll", -1.0) > 0:
            mat.etaRoll = compensated(mat.etaRoll, spring_share)
    split = 0
    for i in O.interactions:
        if i.isReal and i.id1 in damped and i.id2 in damped:
            i.phys.kn *= 1.0 - spring_share
            i.phys.tangensOfFrictionAngle = compensated(i.phys.tangensOfFrictionAngle, spring_share)
            if getattr(i.phys, "maxRollPl", -1.0) > 0:  # FrictViscoPM's contacts (bed_switches) have none
                i.phys.maxRollPl = compensated(i.phys.maxRollPl, spring_share)
            split += 1
    ghosts, shift = 0, 0.0
    for group, clumps in groups.items():
        for cid in clumps:
            body = O.bodies[cid]
            state = body.state
            # copies: YADE hands out its vectors by reference, and re-clumping overwrites them
            kept = (float(state.mass), tuple(state.inertia), tuple(state.pos), str(state.blockedDOFs),
                    tuple(state.vel), tuple(state.angVel))
            new = []
            for m in body.shape.members:
                member = O.bodies[m]
                e, nu, r = young[member.material.id], member.material.poisson, member.shape.radius
                ghost = O.materials.append(ViscElMat(
                    kn=ghost_normal_stiffness_N_m(e, r, spring_share),
                    ks=GHOST_SHEAR_SHARE * ghost_normal_stiffness_N_m(e, r, spring_share),
                    cn=ghost_dashpot_N_s_m(e * r, kept[0], damping_ratio),
                    cs=ghost_dashpot_N_s_m(nu * e * r, kept[0], damping_ratio),
                    density=member.material.density, frictionAngle=member.material.frictionAngle,
                    label="contact_dashpot"))
                new.append(O.bodies.append(utils.sphere(member.state.pos, r, material=ghost, mask=GHOST_MASK)))
            disks = [(O.bodies[m].state.pos[0], O.bodies[m].state.pos[1], O.bodies[m].shape.radius)
                     for m in body.shape.members]
            O.bodies.addToClump(new, cid, discretization=DISCRETIZATION[group])
            state = O.bodies[cid].state  # YADE gives the clump a new state
            shift = max(shift, math.dist(tuple(state.pos), kept[2]))
            # the plane body's own mass and isotropic moment (lib/bed.py, planar_rotation.prepare_run), its
            # blocked axes and its motion; YADE's grid puts the new centre up to a cell off the old, so the
            # moment is moved to it
            moment = kept[1][0] * moved_moment_ratio(disks, kept[2], state.pos)
            state.mass, state.inertia, state.blockedDOFs, state.vel, state.angVel = \
                kept[0], (moment, moment, moment), *kept[3:]
            ghosts += len(new)
    loop = next(e for e in O.engines if e.__class__.__name__ == "InteractionLoop")
    loop.physDispatcher.functors = loop.physDispatcher.functors + [Ip2_ViscElMat_ViscElMat_ViscElPhys(label="ip_dashpots")]
    loop.lawDispatcher.functors = loop.lawDispatcher.functors + [Law2_ScGeom_ViscElPhys_Basic(label="law_dashpots")]
    return {"damping_ratio": damping_ratio, "spring_share": spring_share, "ghosts": ghosts,
            "contacts_split": split, "centroid_shift_m": shift}
