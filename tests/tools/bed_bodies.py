"""Read a saved bed's bodies for tests/test_bed_bodies.py (run under yade: yade -n -x this bed_file=...).

Prints one JSON line: per layer each body's mass (kg) and plane area (m^2, a sphere pi r^2, a clump its
members' union, lib/shapes.area_moments), the sleepers' masses and section, the gravity vector, and the walls'
mean contact force over ``steps`` steps of the bed left at rest. Reads only; writes nothing.
"""
import json
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(sys.argv[0])))))

import numpy as np  # noqa: E402
from yade import O  # noqa: E402
from yade.wrapper import NewtonIntegrator  # noqa: E402

from lib import bed, bed_check, shapes  # noqa: E402

args = dict(a.split("=", 1) for a in sys.argv[1:])
info = bed_check.load(args["bed_file"])
steps = int(args.get("steps", 200))


def plane_area(body):
    if body.isClump:
        disks = np.array([(O.bodies[m].state.pos[0], O.bodies[m].state.pos[1], O.bodies[m].shape.radius)
                          for m in body.shape.members])
        return float(shapes.area_moments(disks, (body.state.pos[0], body.state.pos[1]))[0])
    return math.pi * body.shape.radius ** 2


layers = {name: [(O.bodies[i].state.mass, plane_area(O.bodies[i])) for i in info["ids"][name]]
          for name in ("subgrade", "asphalt", "ballast")}
# the settled extent of the two sphere layers: lowest bottom and highest top of their spheres (m)
extent = {name: (min(O.bodies[i].state.pos[1] - O.bodies[i].shape.radius for i in info["ids"][name]),
                 max(O.bodies[i].state.pos[1] + O.bodies[i].shape.radius for i in info["ids"][name]))
          for name in ("subgrade", "asphalt")}
newton = next(e for e in O.engines if isinstance(e, NewtonIntegrator))
walls = info["ids"]["walls"]
force = {w: np.zeros(3) for w in walls}
for _ in range(steps):
    O.step()
    for w in walls:
        force[w] += np.array(O.forces.f(w))
print("BODIES " + json.dumps({
    "layers": layers, "extent_m": extent,
    "sleepers": [O.bodies[i].state.mass for i in info["ids"]["sleepers"]],
    "gravity": list(newton.gravity),
    "walls": {str(w): {"pos": list(O.bodies[w].state.pos), "force_N": list(force[w] / steps)} for w in walls},
    "length_m": info["length_m"], "thickness_m": info["thickness_m"], "levels": info["levels"],
    "bed_cal": info["bed_cal"], "sleeper_x_m": info["sleeper_x_m"],
    # the builder's sleeper section (lib/bed.py): its one home
    "sleeper": {"bottom_width_m": bed.SLEEPER_BOTTOM_WIDTH_M, "top_width_m": bed.SLEEPER_TOP_WIDTH_M,
                "height_m": bed.SLEEPER_HEIGHT_M, "buried_depth_m": bed.BURIED_DEPTH_M},
}))
