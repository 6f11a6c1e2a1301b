"""A viscous-spring (Lysmer-Kuhlemeyer) boundary for the bed's dynamic runs.

The bed stands on a rigid bottom wall between two rigid end walls (lib/bed.py). A rigid wall sends
a wave back whole, so the bed over it rings at its quarter-wave resonance, 1 / (4 sum h / V)
(~40 Hz for the study's beds), whatever the load. The boundary here stands for the ground and the
track that go on beyond the model: every body of the outer row (the bodies touching a wall when the
run starts) is tied to the wall by

- a dashpot c = d rho Vp A (Lysmer & Kuhlemeyer 1969, *J. Eng. Mech. Div.* 95(4) 859-877): a plane
  P wave meeting it at normal incidence is absorbed whole for d = 1; ``d`` is the bed's
  ``boundary_damping`` (the paper's wall damping 0.8, which reflects ((1 - d) / (1 + d))^2 = 1.2 %
  of the energy), and
- a spring K = alpha G A / R in place of the rigid contact (the viscous-spring boundary: Deeks &
  Randolph 1994, *J. Eng. Mech.* 120(1) 25-42; Liu, Du, Du & Wang 2006, *Earthquake Eng. Eng. Vib.*
  5(1) 93-102), which carries the bed's weight and stands for the elastic ground beyond, R being the
  distance from the load (the middle sleeper) to the boundary. A spring in parallel with the dashpot
  reflects a share |r|^2 = ((1 - d)^2 + q^2) / ((1 + d)^2 + q^2) of the energy at angular frequency
  omega, q = K / (omega rho Vp A) (:func:`reflected_energy_ratio`): the softer the spring, the less.

A is a body's share of the wall (its tributary length along it times the slice thickness t): the
springs share it among the contacts, the dashpots among the contacts and the bodies just off the
wall (:data:`NEAR_REACH`), so the dashpots and springs of a wall add up to those of the whole wall. The dashpots are YADE
LinearDragEngines (F = -6 pi nu R v on a sphere; a clump member passes its force to its clump),
which drag every component of the velocity alike: tangentially they are rho Vp A where a Lysmer
boundary has rho Vs A (Vp / Vs = sqrt(3) at Poisson's ratio 0.25), which reflects ~3 % of a shear
wave's energy at d = 0.8. The springs are the wall contacts' own stiffnesses (kn = K_N, ks = K_T
at the bottom; the end walls are frictionless: symmetry planes along the track, free vertically).
Nothing runs in Python in the steps.

Pure functions (no YADE) come first; :func:`set_viscous_spring_boundary` acts on a built bed.
"""
import math

# The spring's alpha in K = alpha G A / R, normal and tangential. Liu et al. (2006) give 1.33 / 0.67 for
# 3-D; we take 1.0 / 0.5, the plane values used with the same construction. At the frequencies the study
# reads the spring decides little (q < 0.4 above 30 Hz on the study's beds, docs/bed.md).
ALPHA_NORMAL, ALPHA_TANGENTIAL = 1.0, 0.5
# An explicit dashpot on a body of mass m is stable for c dt / m < 2 (with its contacts' springs, less);
# a body whose share of the wall is wide against its size would exceed it (a small stone where few touch
# an end wall at smoke resolution reached 3 and blew up). Each dashpot is held to this fraction, and the
# share of the wall's Lysmer impedance actually delivered is reported (``lysmer_share``).
DRAG_STABILITY = 0.5
# The dashpots also go to the bodies whose surface is within this gap of a wall without touching it, as
# a fraction of the touching bodies' mean radius: they fill the stretches between the few contacts on an
# end wall. Half a radius: the bodies leaning on the outer row, not a second row (a lattice's second row
# is two radii off), a band far thinner than the waves the study reads (~0.3 m at 1 kHz in the ballast).
NEAR_REACH = 0.5
Q_REFERENCE_HZ = 30.0  # the record's q (spring over dashpot impedance) is given at this frequency: q_at_30Hz
POISSON = 0.25  # the layers' Poisson ratio for G from the P-wave modulus (the bed declares M only)
BOUNDARY_KINDS = ("viscous_spring", "bands")  # track runs: the boundary; "bands": the bed's own absorbing bands


def shear_modulus_Pa(p_wave_modulus_Pa, poisson=POISSON):
    """Shear modulus G (Pa) of an isotropic solid of P-wave modulus M: G = M (1 - 2 nu) / (2 (1 - nu))."""
    return p_wave_modulus_Pa * (1 - 2 * poisson) / (2 * (1 - poisson))


def dashpot_N_s_m(density_kg_m3, modulus_Pa, area_m2, damping):
    """Lysmer-Kuhlemeyer dashpot (N s/m) of a face of area A: damping x rho Vp A, Vp = sqrt(M / rho)."""
    return damping * density_kg_m3 * math.sqrt(modulus_Pa / density_kg_m3) * area_m2


def spring_N_m(modulus_Pa, area_m2, distance_m, alpha, poisson=POISSON):
    """Viscous-spring boundary spring (N/m) of a face of area A at distance R from the source: alpha G A / R."""
    if distance_m <= 0:
        raise ValueError(f"the boundary's distance from the load must be > 0 m, got {distance_m}")
    return alpha * shear_modulus_Pa(modulus_Pa, poisson) * area_m2 / distance_m


def drag_nu_Pa_s(dashpot_N_s_m_, radius_m):
    """LinearDragEngine viscosity (Pa s) that gives a sphere of radius R the dashpot c: c / (6 pi R)."""
    return dashpot_N_s_m_ / (6 * math.pi * radius_m)


def reflected_energy_ratio(damping, q):
    """Energy reflected by a dashpot d Z in parallel with a spring (q = K / (omega Z)), Z = rho Vp A.

    A plane wave at normal incidence on a boundary of impedance Z_b = d Z + K / (i omega): the
    reflection coefficient r = (Z - Z_b) / (Z + Z_b), so |r|^2 = ((1 - d)^2 + q^2) / ((1 + d)^2 + q^2).
    A rigid wall is q -> infinity (1), a free end d = q = 0 (1), the Lysmer dashpot d = 1, q = 0 (0).
    """
    if damping < 0 or q < 0:
        raise ValueError(f"damping and q must be >= 0, got {damping}, {q}")
    return ((1 - damping) ** 2 + q * q) / ((1 + damping) ** 2 + q * q)


PULSE_CYCLES = {"half_sine": 0.5, "sine_cycle": 1.0}  # pulse_reflection.py's pulses: v0 sin(2 pi c t / T) on [0, T]


def pulse_reflected_energy_ratio(damping, q_ref, f_ref_hz, duration_s, shape="half_sine"):
    """Energy share a viscous-spring boundary sends back of a whole pulse (1): |r|^2 over its spectrum.

    The pulse is v0 sin(2 pi c t / T) on [0, T] (c from :data:`PULSE_CYCLES`); its energy at each
    frequency is |V(f)|^2, and the boundary reflects :func:`reflected_energy_ratio` of it, with
    q(f) = q_ref f_ref / f (the spring's q falls as 1 / f). Returns the |V|^2-weighted mean of |r|^2.
    A half-sine's spectrum peaks at 0 Hz, where the spring reflects all: it reflects more than one
    whole period of the same T.
    """
    import numpy as np

    if duration_s <= 0 or f_ref_hz <= 0:
        raise ValueError(f"duration and reference frequency must be > 0, got {duration_s} s, {f_ref_hz} Hz")
    if shape not in PULSE_CYCLES:
        raise ValueError(f"unknown pulse shape {shape!r}: one of {sorted(PULSE_CYCLES)}")
    n = 256  # samples over the pulse; zero-padded 256 x for a fine frequency grid down to ~0 Hz
    t = (np.arange(n) + 0.5) * duration_s / n
    spectrum = np.abs(np.fft.rfft(np.sin(2 * np.pi * PULSE_CYCLES[shape] * t / duration_s), n * 256)) ** 2
    f = np.fft.rfftfreq(n * 256, duration_s / n)[1:]
    q = q_ref * f_ref_hz / f
    r2 = ((1 - damping) ** 2 + q * q) / ((1 + damping) ** 2 + q * q)
    return float(np.sum(r2 * spectrum[1:]) / np.sum(spectrum[1:]))


def tributary_widths(positions_m, low_m, high_m):
    """Each point's share (m) of the segment [low, high]: half-way to its neighbours, the ends to the bounds.

    ``positions_m`` in any order; the widths come back in the same order and sum to high - low.
    """
    if not positions_m:
        return []
    if high_m <= low_m:
        raise ValueError(f"the segment must have high > low, got [{low_m}, {high_m}]")
    order = sorted(range(len(positions_m)), key=lambda k: positions_m[k])
    s = [min(max(positions_m[k], low_m), high_m) for k in order]
    cuts = [low_m] + [0.5 * (a + b) for a, b in zip(s, s[1:])] + [high_m]
    widths = [0.0] * len(positions_m)
    for rank, k in enumerate(order):
        widths[k] = cuts[rank + 1] - cuts[rank]
    return widths


def stable_dashpot_N_s_m(dashpot, mass_kg, dt_s, limit=DRAG_STABILITY):
    """The dashpot (N s/m) held to ``limit`` x m / dt, the explicit integration's stable range for a drag."""
    if mass_kg <= 0 or dt_s <= 0:
        raise ValueError(f"mass and dt must be > 0, got {mass_kg} kg, {dt_s} s")
    return min(dashpot, limit * mass_kg / dt_s)


def drag_bins(nus, tolerance=0.01):
    """Group LinearDragEngine viscosities into bins within ``tolerance`` (relative) of each bin's value.

    Returns [(nu, [indices])], each bin's nu the geometric mean of its ends, so no member's drag is
    off by more than ``tolerance``: one engine per bin instead of one per body.
    """
    order = sorted(range(len(nus)), key=lambda k: nus[k])
    bins, current = [], []
    for k in order:
        if current and nus[k] > nus[current[0]] * (1 + tolerance) ** 2:
            bins.append(current)
            current = []
        current.append(k)
    if current:
        bins.append(current)
    return [(math.sqrt(nus[b[0]] * nus[b[-1]]), b) for b in bins]


def _near_row(wall, along, touching, layer_of, reach):
    """Bodies (members) within ``reach`` (m) of the wall's face that do not touch it: [(None, id, layer, position)]."""
    from yade import O

    box = O.bodies[wall]
    normal = 1 - along
    side = 1.0 if touching[0][0].geom.contactPoint[normal] > box.state.pos[normal] else -1.0
    face = box.state.pos[normal] + side * box.shape.extents[normal]
    members = {o for _, o, _, _ in touching}
    near = []
    for body in O.bodies:
        if body is None or body.id in members or not hasattr(body.shape, "radius"):
            continue
        owner = body.clumpId if body.isClumpMember else body.id
        gap = side * (body.state.pos[normal] - face) - body.shape.radius
        if owner in layer_of and 0 < gap <= reach:
            near.append((None, body.id, layer_of[owner], float(body.state.pos[along])))
    return near


def tie_outer_row(walls, layer_of, bed_cal, thickness_m, damping, alpha=(ALPHA_NORMAL, ALPHA_TANGENTIAL), reach=NEAR_REACH):
    """Give the bodies touching each wall their dashpot and spring (run under yade).

    ``walls``: {name: (wall body id, axis along the wall (0 = x, 1 = y), covered length (m) or None
    for up to the highest contact, distance R (m) from the load)}; ``layer_of``: {body or clump id:
    layer}, whose ``<layer>_bulk_density_kg_m3`` and ``<layer>_modulus_Pa`` ``bed_cal`` gives. The
    wall contacts' stiffnesses become the springs (kn, ks from alpha); the dashpots go to them and to
    the bodies within ``reach`` x the contacts' mean radius of the wall's face (:data:`NEAR_REACH`); they are
    LinearDragEngines inserted before the integrator, one per bin of equal drag (:func:`drag_bins`),
    each held to its body's stable range at the scene's dt (:func:`stable_dashpot_N_s_m`: call this
    once dt is fixed). Returns the record of :func:`set_viscous_spring_boundary`.
    """
    from yade import O
    from yade.wrapper import LinearDragEngine, NewtonIntegrator

    moduli = {layer: bed_cal[f"{layer}_modulus_Pa"] for layer in sorted(set(layer_of.values()))}
    record = {"damping": damping, "alpha": list(alpha), "walls": {}, "moduli_Pa": moduli}
    drag_ids, drag_nus = [], []
    row_of_material = {}  # wall material id: [sum of springs, contacts, sum of radii]
    for name, (wall, along, covered, distance) in walls.items():
        touching = []
        for inter in O.interactions.withBody(wall):
            if not inter.isReal:
                continue
            other = inter.id2 if inter.id1 == wall else inter.id1
            body = O.bodies[other]
            owner = body.clumpId if body.isClumpMember else other
            if owner in layer_of:
                touching.append((inter, other, layer_of[owner], float(inter.geom.contactPoint[along])))
        if not touching:
            record["walls"][name] = {"bodies": 0}
            continue
        high = covered if covered is not None else max(p + O.bodies[o].shape.radius for _, o, _, p in touching)
        mean_r = sum(O.bodies[o].shape.radius for _, o, _, _ in touching) / len(touching)
        near = _near_row(wall, along, touching, layer_of, reach * mean_r)
        # the springs share the wall among the contacts, the dashpots among the contacts and the bodies
        # just off the wall (few clumps touch an end wall: a contact's share alone would be wide)
        spring_widths = tributary_widths([p for *_, p in touching], 0.0, high)
        dashpot_widths = tributary_widths([p for *_, p in touching] + [p for *_, p in near], 0.0, high)
        springs = impedance = delivered = 0.0
        for (inter, _, layer, _), width in zip(touching, spring_widths):
            modulus, area = bed_cal[f"{layer}_modulus_Pa"], width * thickness_m
            inter.phys.kn = spring_N_m(modulus, area, distance, alpha[0])
            inter.phys.ks = spring_N_m(modulus, area, distance, alpha[1])
            springs += inter.phys.kn
        for (_, other, layer, _), width in zip(touching + near, dashpot_widths):
            rho, modulus, area = bed_cal[f"{layer}_bulk_density_kg_m3"], bed_cal[f"{layer}_modulus_Pa"], width * thickness_m
            body = O.bodies[other]
            owner = O.bodies[body.clumpId] if body.isClumpMember else body
            c = stable_dashpot_N_s_m(dashpot_N_s_m(rho, modulus, area, damping), owner.state.mass, O.dt)
            drag_ids.append(other)
            drag_nus.append(drag_nu_Pa_s(c, body.shape.radius))
            impedance, delivered = impedance + dashpot_N_s_m(rho, modulus, area, 1.0), delivered + c
        # a body that touches the wall later gets a contact of about the outer row's mean stiffness
        # (Ip2: kn ~ 2 E r for a sphere on a box), not the rigid wall's; walls sharing a material (the
        # two ends) share the mean of their rows
        share = row_of_material.setdefault(O.bodies[wall].material.id, [0.0, 0, 0.0])
        share[0], share[1], share[2] = share[0] + springs, share[1] + len(touching), share[2] + mean_r * len(touching)
        record["walls"][name] = {"bodies": len(touching), "near_bodies": len(near), "distance_m": distance, "covered_m": high,
                                 "springs_N_m": springs, "dashpots_N_s_m": delivered,
                                 "lysmer_share": delivered / (damping * impedance) if damping > 0 else 1.0,
                                 "q_at_30Hz": springs / (2 * math.pi * Q_REFERENCE_HZ * impedance)}
    for material, (springs, count, radii) in row_of_material.items():
        O.materials[material].young = springs / count / (2 * radii / count)
    engines = list(O.engines)
    at = next(k for k, e in enumerate(engines) if isinstance(e, NewtonIntegrator))
    new = [LinearDragEngine(ids=[drag_ids[k] for k in members], nu=nu, label=f"boundary_dashpot_{n}")
           for n, (nu, members) in enumerate(drag_bins(drag_nus))]
    O.engines = engines[:at] + new + engines[at:]
    record["drag_engines"] = len(new)
    record["outer_row_bodies"] = len(drag_ids)
    return record


def set_viscous_spring_boundary(info, bed_cal, damping=None, alpha=(ALPHA_NORMAL, ALPHA_TANGENTIAL)):
    """Replace the bed's rigid walls and absorbing bands by a viscous-spring boundary (run under yade).

    The outer row is every body touching a wall now; each gets its dashpot and its spring (module
    docstring), from the layer it belongs to and its share of the wall: the bottom wall's R is the
    sleepers' base height above it, the end walls' half the bed's length (the load is on the middle
    sleeper). ``damping`` defaults to the bed's ``boundary_damping``. The bed's absorbing bands stay
    off (``lib.bed.set_absorbing``): the caller switches them on only without this boundary.
    The bed then sags onto the springs (its weight over the bottom springs): call this before the
    monitors take their start positions, and let the bed come to rest.

    Returns {"damping", "alpha", "moduli_Pa": {layer: the modulus its springs and dashpots took}, "walls":
    {name: {bodies, distance_m, covered_m, springs_N_m, dashpots_N_s_m, lysmer_share, q_at_30Hz}},
    "drag_engines", "outer_row_bodies"}; ``lysmer_share`` is
    the delivered dashpots over d rho Vp A of the wall (below 1 where the stability cap held some).
    """
    d = bed_cal["boundary_damping"] if damping is None else damping
    layer_of = {i: layer for layer in ("subgrade", "asphalt", "ballast") for i in info["ids"][layer]}
    bottom, left, right = info["ids"]["walls"]
    half = info["length_m"] / 2
    walls = {"bottom": (bottom, 0, info["length_m"], info["levels"]["sleeper_bottom"]),
             "end_left": (left, 1, None, half), "end_right": (right, 1, None, half)}
    return tie_outer_row(walls, layer_of, bed_cal, info["thickness_m"], d, alpha)
