"""Fan-out spots for the parts fed from a connector row (Solver/fanout.py), and the placement
options that keep them in the fan (Solver/safe_zones.place_components: slide, anchors, order,
skip_unplaceable). Independent truth: plane geometry (angles and distances from the arc's centre,
computed here), and the box mold's own check_component."""

import math

import numpy as np
import pytest

from ImoldWorkbench.Solver.fanout import FedPart, fan_out_targets, row_frame
from ImoldWorkbench.Solver.footprint import ffc_tail, place
from ImoldWorkbench.Solver.placement import check_component, courtyards_overlap
from ImoldWorkbench.Solver.safe_zones import NoPlacement, PlacementItem, place_components
# the box mold's forming map and the footprint library, as the placement tests use them
from test_solver_placement import TOP_Z, fmap, lib  # noqa: F401


ROW = np.c_[np.arange(10.0) - 4.5, np.full(10, -50.0)]     # 10 contacts at 1 mm, along +x


def test_row_frame_points_to_the_given_side():
    o, axis, inward = row_frame(ROW, (0.0, 0.0))
    assert np.allclose(o, ROW[0]) and np.allclose(axis, (1, 0)) and np.allclose(inward, (0, 1))
    _o, _a, down = row_frame(ROW, (0.0, -90.0))
    assert np.allclose(down, (0, -1))
    with pytest.raises(ValueError, match="at least two"):
        row_frame(ROW[:1], (0, 0))
    with pytest.raises(ValueError, match="coincide"):
        row_frame(np.zeros((3, 2)), (0, 0))


def test_targets_keep_the_contact_order_on_an_arc_without_overlap():
    # parts listed out of order; each reaches one or two contacts (positions along the row)
    parts = [FedPart("P%d" % k, (float(k),), 3.0, 1.5) for k in (7, 2, 9, 0, 4, 5)]
    gap = 1.5
    t = fan_out_targets(ROW, (0.0, 0.0), parts, depth=4.0, gap=gap)
    centre = np.array([ROW[0, 0] + np.mean([7, 2, 9, 0, 4, 5]), -50.0])
    rel = {r: np.array(v[:2]) - centre for r, v in t.items()}
    radius = {r: float(np.hypot(*d)) for r, d in rel.items()}
    r0 = radius["P0"]
    assert all(abs(r - r0) < 1e-9 for r in radius.values())         # one arc
    assert r0 >= 4.0 + 0.75 - 1e-9                                    # depth + half the depth
    angle = {r: math.atan2(d[1], d[0]) for r, d in rel.items()}
    assert all(0.0 < a < math.pi for a in angle.values())            # all in front of the row
    order = sorted(t, key=lambda r: -angle[r])                        # from the first contact's side
    assert order == ["P0", "P2", "P4", "P5", "P7", "P9"]
    # neighbours on the arc are a courtyard width plus the gap apart (arc length)
    a = sorted(angle.values(), reverse=True)
    assert np.allclose(-np.diff(a) * r0, 3.0 + gap)
    # the direction returned is the feed's, from the arc's centre
    for r, (x, y, dx, dy) in t.items():
        assert np.allclose((dx, dy), rel[r] / radius[r])
    # symmetric about the row's normal through the parts' mean contact
    assert math.isclose(a[0] + a[-1], math.pi, abs_tol=1e-9)


def test_a_long_fan_widens_the_arc_to_fit_and_the_spread_bounds_it():
    parts = [FedPart("P%02d" % k, (k * 0.25,), 8.5, 8.5) for k in range(30)]
    t = fan_out_targets(ROW, (0, 0), parts, depth=4.0, gap=1.0, spread=120.0)
    c = np.array([ROW[0, 0] + np.mean([k * 0.25 for k in range(30)]), -50.0])
    r = np.hypot(*(np.array(t["P00"][:2]) - c))
    assert r == pytest.approx(30 * 9.5 / math.radians(120.0))
    a = [math.atan2(v[1] - c[1], v[0] - c[0]) for v in t.values()]
    assert max(a) - min(a) == pytest.approx(math.radians(120.0) - 9.5 / r)
    with pytest.raises(ValueError, match="spread"):
        fan_out_targets(ROW, (0, 0), parts, depth=4.0, spread=200.0)
    with pytest.raises(ValueError, match=">= 0"):
        fan_out_targets(ROW, (0, 0), parts, depth=-1.0)
    assert fan_out_targets(ROW, (0, 0), [], depth=1.0) == {}


def test_slide_moves_a_part_along_its_feed_not_across(fmap, lib):
    """Its wanted spot on the top is taken by a box 10 mm along x, 6 mm along y: without a
    slide the part goes the short way (+-y); with slide = +x it goes along x, further."""
    top = fmap.to_2d(np.array([[0.0, 0.0, TOP_Z]]))[0]
    fp = lib("LED_0603_1608Metric")
    box = [np.array([top + (-5, -3), top + (5, -3), top + (5, 3), top + (-5, 3)])]
    free = place_components(fmap, [PlacementItem("D1", fp, *top, rotations=(0,))],
                            occupied=box)["D1"]
    along = place_components(fmap, [PlacementItem("D1", fp, *top, rotations=(0,),
                                                  slide=(1.0, 0.0))], occupied=box)["D1"]
    for p in (free, along):
        assert check_component(fmap, fp, p["x"], p["y"], 0.0).passed
        assert not courtyards_overlap(place(fp, p["x"], p["y"], 0.0).courtyard, box[0])
    assert abs(free["y"] - top[1]) > 3.0 and abs(free["x"] - top[0]) < 1.0
    assert abs(along["y"] - top[1]) < 0.6 and abs(along["x"] - top[0]) > 5.0


def test_anchors_pull_a_part_to_its_net_and_order_and_skip(fmap, lib):
    top = fmap.to_2d(np.array([[0.0, 0.0, TOP_Z]]))[0]
    tail = ffc_tail(8, 1.0)
    # a fixed connector on the top; a resistor wanted 15 mm away along y, wired to contact 1
    anchors = {"J1": (float(top[0]), float(top[1] - 30.0), 0.0, tail)}
    r = lib("R_0603_1608Metric")
    item = PlacementItem("R1", r, float(top[0]), float(top[1] - 15.0))
    alone = place_components(fmap, [item])["R1"]
    pulled = place_components(fmap, [item], nets=[[("R1", "1"), ("J1", "1")]], net_weight=2.0,
                              anchors=anchors)["R1"]
    pin = np.asarray(tail.pad("1").position) + anchors["J1"][:2]

    def pin1(p):
        return place(r, p["x"], p["y"], p["rotation"]).pads[0].center
    assert np.hypot(*(pin1(pulled) - pin)) < np.hypot(*(pin1(alone) - pin)) - 1.0
    assert check_component(fmap, r, pulled["x"], pulled["y"], pulled["rotation"]).passed
    # order: the first placed takes the spot, the second goes beside it
    a = PlacementItem("A", r, *top)
    b = PlacementItem("B", r, *top)
    first_b = place_components(fmap, [a, b], order=["B", "A"])
    assert np.hypot(first_b["B"]["x"] - top[0], first_b["B"]["y"] - top[1]) <= \
        np.hypot(first_b["A"]["x"] - top[0], first_b["A"]["y"] - top[1])
    assert not courtyards_overlap(place(r, first_b["A"]["x"], first_b["A"]["y"],
                                        first_b["A"]["rotation"]).courtyard,
                                  place(r, first_b["B"]["x"], first_b["B"]["y"],
                                        first_b["B"]["rotation"]).courtyard)
    # nowhere to go: NoPlacement, or with skip_unplaceable the wanted spot and check None
    big = [np.array([[-500.0, -500.0], [500.0, -500.0], [500.0, 500.0], [-500.0, 500.0]])]
    with pytest.raises(NoPlacement, match="R1"):
        place_components(fmap, [item], occupied=big)
    kept = place_components(fmap, [item], occupied=big, skip_unplaceable=True)["R1"]
    assert kept["check"] is None and (kept["x"], kept["y"]) == (item.x, item.y)
