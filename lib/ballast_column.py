"""The ballast column under the loaded sleeper, read from the bodies (run under yade).

The column is the ballast between the asphalt layer's top and the sleeper's base, across the sleeper's
base (its member disks' extent along the track). :func:`measure` reads its bounds, its porosity and the
stones whose centres lie in it; analysis/track.column_settlement compares two readings (before the load
and after the rest) and splits the column's shortening into compaction (its porosity falls) and flow
(stones leave it sideways, into the cribs). Only reads: no body is touched.
"""
import numpy as np
from yade import O

from analysis import bed_check as bed_check_numbers
from lib.bed_check import member_disks

# Raster step of the porosity (m): 1 mm against stones of 22-63 mm and a column ~0.3 m across.
CELL_M = 1e-3


def measure(model, sleeper_id, follow=()):
    """The column under sleeper ``sleeper_id`` of the bed described by ``model`` (lib/bed.build's dict).

    Returns
    -------
    dict
        ``x0_m``, ``x1_m`` (the sleeper base's extent), ``bottom_m`` (the asphalt's top: the mean of its
        spheres' tops within the base's extent that reach within one radius of the highest), ``top_m``
        (the sleeper's base), ``porosity`` (analysis.bed_check.porosity of the ballast's disks in that
        box), ``stones`` {id: [x_m, y_m]} of the ballast stones whose centres lie in it, and ``followed``
        {id: [x_m, y_m]} of the stones ``follow`` names (an earlier reading's ``stones``), wherever they are.
    """
    sleeper = member_disks(sleeper_id)
    x0, x1 = float(np.min(sleeper[:, 0] - sleeper[:, 2])), float(np.max(sleeper[:, 0] + sleeper[:, 2]))
    top = float(np.min(sleeper[:, 1] - sleeper[:, 2]))
    tops = np.array([(O.bodies[i].state.pos[1] + O.bodies[i].shape.radius, O.bodies[i].shape.radius)
                     for i in model["ids"]["asphalt"] if x0 <= O.bodies[i].state.pos[0] <= x1])
    if len(tops) == 0:
        raise ValueError(f"no asphalt sphere under the sleeper's base ({x0:.3f}-{x1:.3f} m)")
    highest = tops[:, 0].max()
    bottom = float(np.mean(tops[tops[:, 0] >= highest - tops[:, 1], 0]))
    if not top > bottom:
        raise ValueError(f"the sleeper's base ({top:.4f} m) is not above the asphalt's top ({bottom:.4f} m)")
    ballast = model["ids"]["ballast"]
    disks = np.concatenate([member_disks(cid) for cid in ballast])
    porosity = bed_check_numbers.porosity(disks, (x0, x1, bottom, top), cell_m=CELL_M)
    stones = {int(cid): [float(O.bodies[cid].state.pos[0]), float(O.bodies[cid].state.pos[1])] for cid in ballast
              if x0 <= O.bodies[cid].state.pos[0] <= x1 and bottom <= O.bodies[cid].state.pos[1] <= top}
    followed = {int(cid): [float(O.bodies[int(cid)].state.pos[0]), float(O.bodies[int(cid)].state.pos[1])]
                for cid in follow}
    return {"x0_m": x0, "x1_m": x1, "bottom_m": bottom, "top_m": top, "porosity": porosity, "stones": stones,
            "followed": followed}
