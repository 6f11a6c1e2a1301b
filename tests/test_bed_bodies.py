"""The settled smoke bed read from its bodies (tests/tools/bed_bodies.py under yade): masses of a plane slice,
the declared densities, and the bed's weight carried by its bottom wall."""
import json
import math

import numpy as np
import pytest

from conftest import _ok, requires_yade, run_yade


@pytest.fixture(scope="module")
def bodies(smoke):
    bed_file = next((smoke["root"] / "cache").glob("bed-smoke-*.yade.gz"))
    out = run_yade("tests/tools/bed_bodies.py", f"bed_file={bed_file}", "steps=200", timeout=300)
    _ok(out)
    line = next(line for line in out.stdout.splitlines() if line.startswith("BODIES "))
    data = json.loads(line[len("BODIES "):])
    return data


@requires_yade
def test_every_body_of_a_layer_has_the_mass_of_its_plane_area_at_one_solid_density(bodies):
    # a slice of track weighs its area x t (~r^2), not a ball's volume (~r^3): within a layer mass / (area t)
    # is one number, over stones of 16-63 mm and spheres of every size
    t = bodies["thickness_m"]
    # a disk's area is exact; a clump's is a raster of its members (lib/shapes.area_moments, ~1 %), made again
    # here with the stone turned since the builder made it
    tolerance = {"subgrade": 1e-9, "asphalt": 1e-9, "ballast": 0.01}
    for layer, rows in bodies["layers"].items():
        m, area = np.array(rows).T
        density = m / (area * t)
        assert density.max() / density.min() - 1 < tolerance[layer], layer
        assert 1000 < density.mean() < 4000, (layer, density.mean())  # a solid rock or mortar's density
        assert len(np.unique(np.round(area, 12))) > 1, f"{layer}: bodies of more than one size"


@requires_yade
def test_each_layer_weighs_its_declared_bulk_density_over_its_area_times_t(bodies):
    t, length, cal, lv = bodies["thickness_m"], bodies["length_m"], bodies["bed_cal"], bodies["levels"]
    mass = {layer: sum(m for m, _ in rows) for layer, rows in bodies["layers"].items()}
    # as built: the subgrade to its lattice's top (the asphalt's built top is not kept: the next test reads
    # the asphalt from its settled extent)
    assert mass["subgrade"] == pytest.approx(cal["subgrade_bulk_density_kg_m3"] * length * lv["subgrade_top"] * t,
                                             rel=1e-9)
    # the ballast: to the crib level, less the sleepers' buried sections (a tapered section read as its mean width)
    s = bodies["sleeper"]
    buried = 0.5 * (s["bottom_width_m"] + s["top_width_m"]) * s["buried_depth_m"]
    area = length * (lv["ballast_top"] - lv["asphalt_top"]) - len(bodies["sleeper_x_m"]) * buried
    assert mass["ballast"] == pytest.approx(cal["ballast_bulk_density_kg_m3"] * area * t, rel=1e-9)
    assert bodies["sleepers"] == pytest.approx([cal["sleeper_mass_per_length_kg_m"] * t] * len(bodies["sleepers"]),
                                               rel=1e-12)


@requires_yade
def test_the_settled_layers_are_no_more_than_a_tenth_denser_than_declared(bodies):
    # settling compacts the subgrade's loose lattice (issue 25, item 9: ~2040 kg/m3 against 1900 on the smoke
    # bed) and the asphalt a little; a layer far denser than declared would carry the wrong inertia
    t, length, cal = bodies["thickness_m"], bodies["length_m"], bodies["bed_cal"]
    (sub_bottom, sub_top), (asp_bottom, asp_top) = bodies["extent_m"]["subgrade"], bodies["extent_m"]["asphalt"]
    sub = sum(m for m, _ in bodies["layers"]["subgrade"]) / (length * (sub_top - max(sub_bottom, 0.0)) * t)
    asp = sum(m for m, _ in bodies["layers"]["asphalt"]) / (length * (asp_top - sub_top) * t)
    assert 1.0 <= sub / cal["subgrade_bulk_density_kg_m3"] <= 1.10, sub
    assert 0.95 <= asp / cal["asphalt_bulk_density_kg_m3"] <= 1.10, asp


@requires_yade
def test_the_bottom_wall_carries_the_weight_of_the_bed_at_rest(bodies):
    g = np.array(bodies["gravity"])
    assert g[1] < 0 and math.isclose(np.linalg.norm(g), 9.81, rel_tol=1e-3)
    total = sum(m for rows in bodies["layers"].values() for m, _ in rows) + sum(bodies["sleepers"])
    walls = sorted(bodies["walls"].values(), key=lambda w: w["pos"][1])
    bottom, ends = walls[0], walls[1:]
    # the bed pushes down on its bottom wall with its whole weight (the end walls carry no vertical
    # force: frictionless); the end walls' horizontal thrusts and the bottom's friction balance
    assert bottom["force_N"][1] == pytest.approx(total * g[1], rel=0.01)
    assert all(abs(w["force_N"][1]) < 1e-6 * abs(total * g[1]) for w in ends)
    horizontal = sum(w["force_N"][0] for w in walls)
    assert abs(horizontal) < 0.01 * abs(total * g[1])
    assert ends[0]["force_N"][0] * ends[1]["force_N"][0] < 0, "the two end walls are pushed outwards"
