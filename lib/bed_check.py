"""The bed's own check, read from the bodies of a bed in the scene (run under yade).

:func:`measure` reads the sleepers, the ballast stones and their load-bearing contacts of the bed in
``O`` (just built, loaded from the cache or from any saved file, :func:`load`) into arrays, and
analysis/bed_check.py turns them into numbers and a verdict. It is not part of the bed builder: it
only reads, so a change here does not touch the settled beds' cache key.
"""
import json

import numpy as np
from yade import O
from yade.wrapper import Sphere

from analysis import bed_check
from lib import bed


def load(bed_file):
    """Load a saved bed (``O.load``) and its description (``<bed_file>.json``); return the description."""
    with open(bed_file + ".json") as stream:
        info = json.load(stream)
    O.load(bed_file)
    return info


def _owner(body):
    return body.clumpId if body.isClumpMember else body.id


def member_disks(cid):
    body = O.bodies[cid]
    members = body.shape.members if body.isClump else [cid]
    return np.array([(O.bodies[m].state.pos[0], O.bodies[m].state.pos[1], O.bodies[m].shape.radius)
                     for m in members if isinstance(O.bodies[m].shape, Sphere)])


def _sleeper_contacts(info):
    """Per sleeper: (contact points, normals, partner ids) of its load-bearing contacts."""
    sleeper_set = set(info["ids"]["sleepers"])
    out = {sid: ([], [], []) for sid in sleeper_set}
    for inter in O.interactions:
        if not inter.isReal or inter.phys.normalForce.norm() <= 0:
            continue
        o1, o2 = _owner(O.bodies[inter.id1]), _owner(O.bodies[inter.id2])
        for mine, other in ((o1, o2), (o2, o1)):
            if mine in sleeper_set:
                points, normals, partners = out[mine]
                points.append((inter.geom.contactPoint[0], inter.geom.contactPoint[1]))
                normals.append((inter.geom.normal[0], inter.geom.normal[1]))
                partners.append(other)
    return out


def _base_contacts(info, contacts=None, halves=False):
    """Stones bearing on each sleeper's base now (analysis.bed_check.base_contacts), by sleeper id;
    with ``halves``, (count, (behind, ahead)) (analysis.bed_check.base_contact_sides)."""
    contacts = _sleeper_contacts(info) if contacts is None else contacts
    counts = {}
    for sid, (points, normals, partners) in contacts.items():
        disks = member_disks(sid)
        args = (disks[:, :2], float(disks[:, 2].max()), points, normals, partners)
        count = bed_check.base_contacts(*args)
        counts[sid] = (count, list(bed_check.base_contact_sides(*args))) if halves else count
    return counts


def loaded_base_contacts(info, pressure_Pa=bed.TAMP_PRESSURE_PA, rest_speed_m_s=1e-3, max_steps=200000):
    """Stones bearing on each sleeper's base under ``pressure_Pa`` (the paper's 370 kPa), by sleeper id:
    (count, [behind, ahead]).

    A rigid plane sleeper under its own weight (51 N on a 4 cm slice) rests on its few highest
    stones, however well it is seated; whether it is seated shows under load. Every sleeper is held
    level and in place (as the rails hold it), loaded as the bed's tamping loads it
    (lib/bed.ramp_sleeper_pressure), and the bed left to come to rest; then the scene is restored.
    """
    O.saveTmp("bed_check")
    try:
        for i in info["ids"]["sleepers"]:
            O.bodies[i].state.blockedDOFs = "xzXYZ"
        bed.ramp_sleeper_pressure(info, 0.0, pressure_Pa)
        settler = bed.Settler({"settle_velocity_m_s": rest_speed_m_s, "settle_max_steps": max_steps,
                               "settle_unbalanced": 0.01}, info)
        settler.run("bed check under load", settler.at_rest)
        return _base_contacts(info, halves=True)
    finally:
        O.loadTmp("bed_check")


def measure(info, bounds=None, cell_m=0.002, with_load=True):
    """The check of the bed described by ``info`` (lib/bed.build's description), from its bodies.

    Returns
    -------
    dict
        ``sleepers`` (per sleeper from the first: ``id``, ``x_m``, ``tilt_deg``, ``base_contacts``,
        ``speed_m_s``), ``zones`` (per zone of analysis.bed_check.ZONES: ``n_bodies``,
        ``coordination_number``, ``rattler_fraction``, ``porosity``, the zone's box), ``ballast``
        (speeds: fraction slower than the bound, 99th percentile, maximum) and ``check``
        (analysis.bed_check.evaluate: ``passed``, ``failures``, ``bounds``).
    """
    bounds = dict(bed_check.BOUNDS, **(bounds or {}))
    sleeper_ids = list(info["ids"]["sleepers"])
    ballast_ids = list(info["ids"]["ballast"])
    pairs = [(_owner(O.bodies[inter.id1]), _owner(O.bodies[inter.id2])) for inter in O.interactions
             if inter.isReal and inter.phys.normalForce.norm() > 0]
    at_rest = _base_contacts(info)
    loaded, loaded_error = {}, None
    if with_load:
        try:
            loaded = loaded_base_contacts(info)
        except RuntimeError as exc:  # the bed gives way under the load: no count, and the check fails
            loaded_error = str(exc)
    sleepers = []
    for sid in sorted(sleeper_ids, key=lambda i: O.bodies[i].state.pos[0]):
        disks = member_disks(sid)
        sleepers.append({
            "id": sid, "x_m": float(O.bodies[sid].state.pos[0]),
            "tilt_deg": bed_check.base_tilt_deg(disks[:, :2]),
            "base_contacts": at_rest[sid],
            "base_contacts_loaded": loaded[sid][0] if sid in loaded else None,
            "base_contacts_loaded_halves": loaded[sid][1] if sid in loaded else None,
            "speed_m_s": float(O.bodies[sid].state.vel.norm()),
        })
    lv = info["levels"]
    zone_box = {"crib": (0.0, info["length_m"], lv["sleeper_bottom"], lv["ballast_top"]),
                "under_sleeper": (0.0, info["length_m"], lv["asphalt_top"], lv["sleeper_bottom"])}
    centre_y = {cid: O.bodies[cid].state.pos[1] for cid in ballast_ids}
    all_disks = np.concatenate([member_disks(cid) for cid in ballast_ids])
    sleeper_disks = [member_disks(sid) for sid in sleeper_ids]
    zones = {}
    for name in bed_check.ZONES:
        x0, x1, y0, y1 = zone_box[name]
        members = [cid for cid in ballast_ids if y0 <= centre_y[cid] < y1]
        stats = bed_check.contact_stats(members, pairs)
        stats["porosity"] = bed_check.porosity(all_disks, zone_box[name], sleeper_disks, cell_m)
        stats["box_m"] = [x0, x1, y0, y1]
        zones[name] = stats
    speeds = np.array([O.bodies[cid].state.vel.norm() for cid in ballast_ids])
    slow = float(np.mean(speeds < bounds["ballast_speed_m_s"]))
    return {"sleepers": sleepers, "zones": zones, "loaded_check_error": loaded_error,
            "ballast": {"slow_fraction": slow, "speed_p99_m_s": float(np.percentile(speeds, 99)),
                        "speed_max_m_s": float(speeds.max())},
            "check": bed_check.evaluate(sleepers, zones, slow, bounds)}
