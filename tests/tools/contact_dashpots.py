"""Put lib/contact_damping's dashpots on a saved bed and read the bodies, for tests/test_contact_damping.py.

Run under yade: ``yade -n -x tests/tools/contact_dashpots.py bed_file=... [damping=0.5] [break=sphere]``.
Prints one JSON line, every figure computed here from the bodies and their contacts before and after:
each damped contact's normal stiffness and friction before, its CohFrict and ghost parts after, the ghost
pair's dashpot over the critical one of the pair as it was, the clumps' masses, moments and member
positions, and the critical step without and with the dashpots. ``break=sphere`` puts a plain sphere among
the ballast's ids, which the function must refuse. Reads the bed; writes nothing.
"""
import json
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(sys.argv[0])))))

from yade import O  # noqa: E402

from lib import bed_check, contact_damping, planar_rotation, runner  # noqa: E402

args = dict(a.split("=", 1) for a in sys.argv[1:])
info = bed_check.load(args["bed_file"])
damping = float(args.get("damping", 0.5))
if args.get("break") == "sphere":
    info["ids"]["ballast"] = info["ids"]["ballast"][:3] + [info["ids"]["subgrade"][0]]
    try:
        contact_damping.set_contact_dashpots(info, damping)
        print("RESULT " + json.dumps({"refused": None}))
    except ValueError as exc:
        print("RESULT " + json.dumps({"refused": str(exc)}))
    sys.exit(0)

planar_rotation.use_moment_about_z()
O.step()
groups = ("ballast", "sleepers")
member_of = {m: cid for g in groups for cid in info["ids"][g] for m in O.bodies[cid].shape.members}
before = {}
for i in O.interactions:
    if i.isReal and i.id1 in member_of and i.id2 in member_of:
        before[(i.id1, i.id2)] = (i.phys.kn, i.phys.tangensOfFrictionAngle, i.phys.maxRollPl)
clumps = [cid for g in groups for cid in info["ids"][g]]
state0 = {cid: (O.bodies[cid].state.mass, O.bodies[cid].state.inertia[0]) for cid in clumps}
members0 = {m: tuple(O.bodies[m].state.pos) for m in member_of}
steps0 = (runner.critical_step_s(damped=False), runner.critical_step_s())
record = contact_damping.set_contact_dashpots(info, damping)
member_move = max(math.dist(tuple(O.bodies[m].state.pos), p) for m, p in members0.items())
ghost_of = {}  # ghost id -> the member disk it sits on
for cid in clumps:
    members = list(O.bodies[cid].shape.members)
    ghosts = [m for m in members if m not in member_of]
    for g in ghosts:
        pos = O.bodies[g].state.pos
        ghost_of[g] = min((m for m in members if m in member_of), key=lambda m: (O.bodies[m].state.pos - pos).norm())
O.step()
s = record["spring_share"]
pairs, unmatched = [], 0
for i in O.interactions:
    if not (i.isReal and i.id1 in ghost_of and i.id2 in ghost_of):
        continue
    a, b = sorted((ghost_of[i.id1], ghost_of[i.id2]))
    if (a, b) not in before or not O.interactions.has(a, b):
        unmatched += 1
        continue
    kn0, tan0, roll0 = before[(a, b)]
    real = O.interactions[a, b].phys
    ma, mb = (O.bodies[member_of[x]].state.mass for x in (a, b))
    pairs.append({"kn_before": kn0, "kn_real": real.kn, "kn_ghost": i.phys.kn, "tan_before": tan0,
                  "tan_real": real.tangensOfFrictionAngle, "roll_before": roll0, "roll_real": real.maxRollPl,
                  "xi_normal": i.phys.cn / (2 * math.sqrt(kn0 * ma * mb / (ma + mb))),
                  "mass_ratio": max(ma, mb) / min(ma, mb), "sleeper": member_of[a] in info["ids"]["sleepers"]
                  or member_of[b] in info["ids"]["sleepers"]})
print("RESULT " + json.dumps({
    "record": record, "pairs": pairs, "unmatched_ghost_contacts": unmatched, "damped_contacts_before": len(before),
    "mass_change": max(abs(O.bodies[c].state.mass / m - 1) for c, (m, _) in state0.items()),
    "moment_change": max(abs(O.bodies[c].state.inertia[0] / j - 1) for c, (_, j) in state0.items()),
    "isotropic": all(len(set(O.bodies[c].state.inertia)) == 1 for c in clumps),
    "member_move_m": member_move,
    "step_undamped_before_s": steps0[0], "step_damped_before_s": steps0[1],
    "step_undamped_after_s": runner.critical_step_s(damped=False), "step_damped_after_s": runner.critical_step_s(),
    "ghost_model_contacts": sum(1 for i in O.interactions if i.isReal and (i.id1 in ghost_of) != (i.id2 in ghost_of)),
}))
