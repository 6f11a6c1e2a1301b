"""The bed's check at its edges (analysis/bed_check.py, no yade): sections of every orientation, contacts
exactly on the limits the docstrings set, rasters whose cells are counted by hand, and every failure's
record in full. tests/test_bed_check.py has the check on ordinary shapes.
"""
import math
import re

import numpy as np
import pytest

from analysis import bed_check
from test_bed_check import _passing, _sleeper

B = bed_check.BOUNDS


def _direction(deg_from_down):
    """A unit normal deg_from_down degrees off straight down (-y), towards +x."""
    a = math.radians(deg_from_down)
    return [math.sin(a), -math.cos(a)]


# ---- the base: its tilt, line and outward normal ----------------------------------------------------------

@pytest.mark.parametrize("turn, tilt", [(180.0, 0.0), (185.0, 5.0), (170.0, -10.0)])
def test_a_sleeper_upside_down_has_the_tilt_of_its_base_line(turn, tilt):
    # the base is then the hull's top edge, walked right to left (an edge angle near 180 deg): the line's
    # tilt is the same as the right way up
    assert bed_check.base_tilt_deg(_sleeper(turn)) == pytest.approx(tilt, abs=0.05)


def test_a_vertical_base_is_90_degrees_not_minus_90():
    # a tall rectangle: its longest edges are exactly vertical, walked up (90 deg) and down (-90 deg)
    centres = [(0.0, 0.0), (0.1, 0.0), (0.1, 1.0), (0.0, 1.0), (0.05, 0.5)]
    assert bed_check.base_tilt_deg(centres) == 90.0
    assert bed_check.base_tilt_deg(_sleeper(90.0)) == pytest.approx(90.0, abs=0.05)


def test_three_centres_are_enough_for_a_tilt_and_two_or_other_shapes_are_refused():
    # a triangle's longest side is its base
    triangle = [(0.0, 0.0), (1.0, 0.01), (0.5, 0.3)]
    assert bed_check.base_tilt_deg(triangle) == pytest.approx(math.degrees(math.atan(0.01)))
    for bad, shape in (([(0.0, 0.0), (1.0, 0.0)], r"\(2, 2\)"), (np.zeros((4, 3)), r"\(4, 3\)"),
                       (np.zeros(6), r"\(6,\)")):
        with pytest.raises(ValueError, match=rf"^need the \(x, y\) centres of at least 3 disks, got shape {shape}$"):
            bed_check.base_tilt_deg(bad)


@pytest.mark.parametrize("turn", [0.0, 5.0, -30.0, 180.0, 185.0, 90.0])
def test_the_base_line_lies_on_the_base_and_its_normal_points_out_of_the_section(turn):
    centres = _sleeper(turn, centre=(1.0, 0.5))
    point, outward = bed_check.base_line(centres)
    # the base's outward normal is the section's "down" turned with it
    assert outward == pytest.approx([math.sin(math.radians(turn)), -math.cos(math.radians(turn))], abs=1e-9)
    # the point is a centre of the base row: no centre lies beyond the line, the centroid lies inside
    assert np.max((centres - point) @ outward) == pytest.approx(0.0, abs=1e-12)
    assert (centres.mean(axis=0) - point) @ outward < 0
    assert any(np.allclose(point, c) for c in centres)


# ---- the contacts bearing on the base -------------------------------------------------------------------

def _level_base(r=0.01):
    """A level base of disks from x = 0 to 0.32 m at y = 0 exactly, with a shorter row above."""
    xs = np.linspace(0.0, 0.32, 17)
    return np.array([(x, 0.0) for x in xs] + [(x, 0.1) for x in xs[4:-4]]), r


def test_a_contact_exactly_half_a_radius_below_the_base_line_is_not_on_the_base():
    centres, r = _level_base()
    # the base line is y = 0 and its normal (0, -1) exactly: "more than half a member radius beyond" it
    at_edge = [(0.1, -0.5 * r)]
    assert bed_check.base_contacts(centres, r, at_edge, [(0.0, -1.0)], [1]) == 0
    assert bed_check.base_contacts(centres, r, [(0.1, -0.5 * r - 1e-9)], [(0.0, -1.0)], [1]) == 1


def test_the_cone_includes_its_edge():
    centres, r = _level_base()
    below = [(0.1, -r)]
    # a cone of 0 deg: a normal exactly along the base's counts (cos 0 = 1 on the edge)
    assert bed_check.base_contacts(centres, r, below, [(0.0, -1.0)], [1], max_angle_deg=0.0) == 1
    assert bed_check.base_contact_sides(centres, r, below, [(0.0, -1.0)], [1], max_angle_deg=0.0) == (1, 0)
    assert bed_check.base_contacts(centres, r, below, [_direction(1.0)], [1], max_angle_deg=0.0) == 0


@pytest.mark.parametrize("angle, counts", [(44.5, True), (45.5, False)])
def test_the_default_cone_is_45_degrees_for_the_count_and_the_halves(angle, counts):
    centres, r = _level_base()
    below = [(0.05, -r)]
    assert bed_check.base_contacts(centres, r, below, [_direction(angle)], [1]) == int(counts)
    assert bed_check.base_contact_sides(centres, r, below, [_direction(angle)], [1]) == (int(counts), 0)


def test_normals_of_any_length_count_by_their_direction():
    centres, r = _level_base()
    below = [(0.05, -r), (0.25, -r)]
    short = [np.multiply(_direction(40.0), 0.5), np.multiply(_direction(-40.0), 0.5)]
    long = [np.multiply(_direction(50.0), 3.0), np.multiply(_direction(10.0), 3.0)]
    assert bed_check.base_contacts(centres, r, below, short, [1, 2]) == 2
    assert bed_check.base_contacts(centres, r, below, long, [1, 2]) == 1  # 50 deg is outside the cone


def test_the_contacts_may_come_as_columns_or_flat_and_a_ragged_set_is_named():
    centres, r = _level_base()
    points = np.array([(0.05, -r), (0.10, -r), (0.25, -r)])
    normals = np.tile([0.0, -1.0], (3, 1))
    partners = np.array([[4], [5], [4]])  # a column of ids, as a table's column reads
    assert bed_check.base_contacts(centres, r, points.reshape(-1), normals.reshape(-1), partners) == 2
    assert bed_check.base_contact_sides(centres, r, points, normals, partners) == (2, 1)
    with pytest.raises(ValueError, match=r"^contact_points, normals and partners must have one row per contact$"):
        bed_check.base_contact_sides(centres, r, points, normals, partners[:2])


def test_one_contact_is_counted_on_its_half():
    centres, r = _level_base()
    assert bed_check.base_contact_sides(centres, r, [(0.25, -r)], [(0.0, -1.0)], [9]) == (0, 1)
    assert bed_check.base_contact_sides(centres, r, [(0.05, -r)], [(0.0, -1.0)], [9]) == (1, 0)


def test_a_stone_right_under_the_middle_counts_ahead_once():
    centres, r = _level_base()
    middle = centres.mean(axis=0)[0]
    assert bed_check.base_contact_sides(centres, r, [(middle, -r)], [(0.0, -1.0)], [3]) == (0, 1)


@pytest.mark.parametrize("turn", [10.0, -10.0, 190.0])
def test_the_halves_of_a_tilted_base_split_along_the_base_behind_meaning_smaller_x(turn):
    # two stones behind the middle and one ahead of it, placed along the tilted base; the one ahead is only
    # 2 cm past the middle, where a split along x instead of along the base would put it behind (or ahead)
    centres, r = _sleeper(turn), 0.015
    point, outward = bed_check.base_line(centres)
    along = np.array([-outward[1], outward[0]])
    along = along if along[0] > 0 else -along
    middle = centres.mean(axis=0)
    foot = point + along * ((middle - point) @ along)  # the centroid's foot on the base line
    below = [foot + along * s + outward * r for s in (-0.12, -0.06, 0.02)]
    assert bed_check.base_contact_sides(centres, r, below, [outward] * 3, [1, 2, 3]) == (2, 1)
    assert bed_check.base_contacts(centres, r, below, [outward] * 3, [1, 2, 3]) == 3


# ---- the contact graph ----------------------------------------------------------------------------------

def test_an_empty_zone_has_no_numbers():
    assert bed_check.contact_stats([], [(1, 2)]) == {"n_bodies": 0, "coordination_number": None,
                                                      "rattler_fraction": None}


def test_a_zone_without_contacts_is_all_rattlers():
    stats = bed_check.contact_stats([3, 1, 3], [])
    assert stats == {"n_bodies": 2, "coordination_number": 0.0, "rattler_fraction": 1.0}


def test_a_stone_with_exactly_the_rattler_count_is_a_rattler_and_one_more_is_not():
    k = bed_check.RATTLER_MAX_CONTACTS
    # body 0 touches bodies 1..k (a rattler), body 100 touches 101..101+k (k + 1 partners: it carries load)
    pairs = [(0, j) for j in range(1, k + 1)] + [(100, 101 + j) for j in range(k + 1)]
    stats = bed_check.contact_stats([0, 100], pairs)
    assert stats["rattler_fraction"] == 0.5
    assert stats["coordination_number"] == pytest.approx((k + k + 1) / 2)


# ---- the porosity raster ----------------------------------------------------------------------------------

# a 1 m square in cells of 1/8 m: the cell centres are 1/16 + k/8, exact in binary
CELL = 0.125
BOX = (0.0, 1.0, 0.0, 1.0)
N_CELLS = 64


def test_the_raster_counts_the_cells_whose_centres_a_disk_covers():
    # a small disk on the first cell's centre covers that cell only; off every centre, none
    assert bed_check.porosity([(0.0625, 0.0625, 0.01)], BOX, cell_m=CELL) == 1 - 1 / N_CELLS
    assert bed_check.porosity([(0.0625, 0.5625, 0.01)], BOX, cell_m=CELL) == 1 - 1 / N_CELLS
    assert bed_check.porosity([(0.125, 0.125, 0.01)], BOX, cell_m=CELL) == 1.0
    # a disk is closed: centres on its rim are covered too
    assert bed_check.porosity([(0.1875, 0.1875, CELL)], BOX, cell_m=CELL) < 1 - 1 / N_CELLS
    # a one-cell zone is a zone
    assert bed_check.porosity([(0.0625, 0.0625, 0.01)], (0.0, CELL, 0.0, CELL), cell_m=CELL) == 0.0


def test_overlapping_disks_count_their_union_once():
    # two disks of radius R, centres d apart: the union is 2 pi R^2 less the lens they share
    big, d = 0.1, 0.1
    lens = 2 * big ** 2 * math.acos(d / (2 * big)) - 0.5 * d * math.sqrt(4 * big ** 2 - d ** 2)
    union = 2 * math.pi * big ** 2 - lens
    disks = [(0.3, 0.5, big), (0.3 + d, 0.5, big)]
    assert bed_check.porosity(disks, BOX, cell_m=0.001) == pytest.approx(1 - union, abs=5e-4)


def test_the_default_raster_step_resolves_a_stone():
    disks, box = [(0.2, 0.1, 0.05)], (0.0, 0.4, 0.0, 0.2)
    assert bed_check.porosity(disks, box) == pytest.approx(1 - math.pi * 0.05 ** 2 / 0.08, abs=2e-3)
    assert bed_check.porosity(disks, box) == bed_check.porosity(disks, box, cell_m=0.002)


def _block(x0, x1, y0, y1, r):
    """A sleeper as four disks of radius r on the corners of [x0, x1] x [y0, y1]."""
    return [(x0, y0, r), (x1, y0, r), (x1, y1, r), (x0, y1, r)]


def test_an_excluded_body_removes_its_hull_pushed_out_by_its_radius_edge_included():
    # corners at 5/16 and 11/16 with radius 1/8: the pushed-out square [3/16, 13/16]^2 has its edges on cell
    # centres, so it removes 6 x 6 cells; the solid disk on the first cell leaves 1 of the 28 covered
    block = _block(0.3125, 0.6875, 0.3125, 0.6875, CELL)
    solid = [(0.0625, 0.0625, 0.01)]
    assert bed_check.porosity(solid, BOX, [block], cell_m=CELL) == 1 - 1 / (N_CELLS - 36)
    # a narrow body by the right wall: [0.86, 1.015] x [0.31, 0.69] holds 1 x 4 cell centres
    other = _block(0.9, 0.975, 0.35, 0.65, 0.04)
    assert bed_check.porosity(solid, BOX, [other], cell_m=CELL) == 1 - 1 / (N_CELLS - 4)
    # both bodies: each removes its own cells
    assert bed_check.porosity(solid, BOX, [block, other], cell_m=CELL) == 1 - 1 / (N_CELLS - 36 - 4)


def test_a_zone_left_without_area_and_a_bad_box_or_step_are_refused():
    with pytest.raises(ValueError, match=r"^the zone has no area left once the excluded bodies are removed$"):
        bed_check.porosity([(0.5, 0.5, 0.1)], BOX, [_block(0.0, 1.0, 0.0, 1.0, 0.1)], cell_m=CELL)
    for box, cell in (((0.0, 0.0, 0.0, 1.0), CELL), ((0.0, 1.0, 1.0, 1.0), CELL), ((1.0, 0.0, 0.0, 1.0), CELL),
                      ((0.0, 1.0, 1.0, 0.0), CELL), (BOX, 0.0), (BOX, -CELL)):
        message = f"need x1 > x0, y1 > y0 and cell_m > 0, got box {box}, cell {cell}"
        with pytest.raises(ValueError, match="^" + re.escape(message) + "$"):
            bed_check.porosity([], box, cell_m=cell)


# ---- the verdict: every failure's record ------------------------------------------------------------------

def _failures(edit, bounds=None):
    sleepers, zones, slow = _passing()
    slow = edit(sleepers, zones, slow)
    return bed_check.evaluate(sleepers, zones, slow, bounds)


def test_each_missed_bound_is_recorded_with_its_value_and_bound():
    def edit(s, z, slow):
        s[0].update(tilt_deg=-0.7, base_contacts_loaded=1, base_contacts_loaded_halves=[0, 1], speed_m_s=0.002)
        z["crib"]["rattler_fraction"] = 0.25
        z["crib"]["coordination_number"] = 1.7  # half the under-sleeper's 3.4
        return 0.9
    verdict = _failures(edit)
    assert verdict["passed"] is False
    assert verdict["failures"] == [
        {"what": "sleeper 0 |tilt_deg|", "value": -0.7, "bound": B["max_abs_tilt_deg"]},
        {"what": "sleeper 0 base_contacts_loaded", "value": 1, "bound": B["min_base_contacts"]},
        {"what": "sleeper 0 base_contacts_loaded_halves (behind, ahead)", "value": [0, 1],
         "bound": B["min_base_contacts_each_half"]},
        {"what": "sleeper 0 speed_m_s", "value": 0.002, "bound": B["max_sleeper_speed_m_s"]},
        {"what": f"ballast slower than {B['ballast_speed_m_s']} m/s (fraction)", "value": 0.9,
         "bound": B["min_slow_ballast_fraction"]},
        {"what": "crib coordination_number over under_sleeper's", "value": pytest.approx(0.5),
         "bound": B["min_crib_coordination_ratio"]},
        {"what": "crib rattler_fraction", "value": 0.25, "bound": B["max_rattler_fraction"]},
    ]
    assert verdict["bounds"] == B


def test_the_ballast_speed_in_the_failure_is_the_bound_given():
    verdict = _failures(lambda s, z, slow: 0.5, {"ballast_speed_m_s": 0.02, "min_slow_ballast_fraction": 0.6})
    assert verdict["failures"] == [{"what": "ballast slower than 0.02 m/s (fraction)", "value": 0.5, "bound": 0.6}]
    assert verdict["bounds"] == {**B, "ballast_speed_m_s": 0.02, "min_slow_ballast_fraction": 0.6}


def test_a_crib_coordination_exactly_at_its_share_passes():
    def edit(s, z, slow):
        z["under_sleeper"]["coordination_number"] = 4.0
        z["crib"]["coordination_number"] = B["min_crib_coordination_ratio"] * 4.0
        return slow
    assert _failures(edit)["failures"] == []


@pytest.mark.parametrize("zone", ["crib", "under_sleeper"])
def test_an_empty_zone_is_one_failure_without_a_value(zone):
    def edit(s, z, slow):
        z[zone].update(coordination_number=None, rattler_fraction=None)  # an empty zone has no rattlers either
        return slow
    verdict = _failures(edit)
    assert verdict["failures"] == [{"what": "crib or under_sleeper zone empty", "value": None, "bound": None}]
    assert verdict["passed"] is False


def test_the_loaded_contacts_of_a_bed_that_gave_way_are_a_failure_with_no_value():
    def edit(s, z, slow):
        s[2].update(base_contacts_loaded=None, base_contacts_loaded_halves=None)
        return slow
    assert _failures(edit)["failures"] == [
        {"what": "sleeper 2 base_contacts_loaded", "value": None, "bound": B["min_base_contacts"]},
        {"what": "sleeper 2 base_contacts_loaded_halves (behind, ahead)", "value": None,
         "bound": B["min_base_contacts_each_half"]}]
