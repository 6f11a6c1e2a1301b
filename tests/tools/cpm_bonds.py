"""Bond a few spheres with lib/specimen's Cpm law and read the contacts back, for tests/test_specimen.py.

Run under yade: ``yade -n -x tests/tools/cpm_bonds.py``. The scene, in metres, with the specimen's Cpm
calibration (calibration/specimen/parameters_cpm.json) and a bond range of 1.2:

- ``mortar-stone``: a mortar sphere (r 1 mm) and an aggregate sphere (r 4 mm), gap 0.38 mm, inside the
  cap of 0.2 x 2 x 1 mm = 0.4 mm on a bond's gap;
- ``mortar-stone-far``: the same pair with a gap of 0.42 mm, just outside the cap (but inside the
  detection range 0.2 x 5 mm = 1 mm, so the collider pairs them);
- ``stone-stone``: two aggregate spheres (r 4 mm) touching: a film bond;
- ``mortar-mortar``: two mortar spheres (r 1 mm), gap 0.1 mm.

The pairs are far apart from one another. Prints one JSON line: per pair whether it bonded and, if so,
its kn, ks, reference length, cross-section, onset and fracture strains and cohesion, with the two
bodies' radii and moduli; and the materials' own onset strain and cohesion. Writes nothing.
"""
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(sys.argv[0])))))

from yade import O, utils  # noqa: E402
from yade.wrapper import (ForceResetter, GlobalStiffnessTimeStepper, InsertionSortCollider,  # noqa: E402
                          NewtonIntegrator, Bo1_Sphere_Aabb)

from lib import params as lp  # noqa: E402
from lib import results  # noqa: E402
from lib import specimen as spec  # noqa: E402

cal = lp.load_calibration("calibration/specimen/parameters_cpm.json", "calibration", results.repo_root())
mortar, aggregate, _ = spec.cpm_materials(cal)
R_MORTAR, R_STONE = 1e-3, 4e-3
PAIRS = {  # name: (material 1, radius 1, material 2, radius 2, gap), along x at y = 30 mm x index
    "mortar-stone": (mortar, R_MORTAR, aggregate, R_STONE, 0.38e-3),
    "mortar-stone-far": (mortar, R_MORTAR, aggregate, R_STONE, 0.42e-3),
    "stone-stone": (aggregate, R_STONE, aggregate, R_STONE, 0.0),
    "mortar-mortar": (mortar, R_MORTAR, mortar, R_MORTAR, 0.1e-3),
}
ids = {}
for k, (name, (m1, r1, m2, r2, gap)) in enumerate(PAIRS.items()):
    y = 0.03 * k
    a = O.bodies.append(utils.sphere((0, y, 0), r1, material=m1))
    b = O.bodies.append(utils.sphere((r1 + r2 + gap, y, 0), r2, material=m2))
    ids[name] = (a, b)
kind_of = {frozenset(v): name for name, v in ids.items()}
loop, _ = spec.cpm_interaction_loop()
O.engines = [ForceResetter(), InsertionSortCollider([Bo1_Sphere_Aabb()]), loop,
             GlobalStiffnessTimeStepper(timestepSafetyCoefficient=0.5, defaultDt=1e-7), NewtonIntegrator(damping=0.3)]
TYPES = {"mortar-stone": "mortar-coarse", "mortar-stone-far": "mortar-coarse", "stone-stone": "coarse-coarse",
         "mortar-mortar": "mortar-mortar"}
counts = spec.form_cpm_bonds(1.2, lambda i, j: TYPES[kind_of[frozenset((i, j))]], cal["film_strength_ratio"])
out = {"counts": counts, "material_eps_crack_onset": cal["crack_onset_strain"],
       "material_cohesion_Pa": cal["shear_cohesion_Pa"], "pairs": {}}
for name, (a, b) in ids.items():
    inter = O.interactions[a, b] if O.interactions.has(a, b) else None
    row = {"bonded": bool(inter is not None and inter.isReal and getattr(inter.phys, "isCohesive", False)),
           "radii_m": [O.bodies[a].shape.radius, O.bodies[b].shape.radius],
           "young_Pa": [O.bodies[a].mat.young, O.bodies[b].mat.young]}
    if row["bonded"]:
        ph = inter.phys
        row.update(kn=ph.kn, ks=ph.ks, E=ph.E, G=ph.G, ref_length_m=ph.refLength, cross_section_m2=ph.crossSection,
                   eps_crack_onset=ph.epsCrackOnset, eps_fracture=ph.epsFracture, cohesion_Pa=ph.undamagedCohesion,
                   normal_force_N=ph.normalForce.norm())
    out["pairs"][name] = row
out["intact"] = spec.intact_cpm_bonds()
print("RESULT " + json.dumps(out))
