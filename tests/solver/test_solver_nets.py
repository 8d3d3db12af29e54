"""Copper connectivity and clearance without FreeCAD: the distance kernels and the pairwise copper
gaps against shapely (an independent geometry library, used here only), the touching decisions
against shapely's buffers, and hand-built boards with known answers: a routed two-pin net and
its open twin, a clearance violation at a known gap, a dangling end, a T junction's path
resistances, a bridge made by an unassigned trace, declared end pins, and the speed of a
500-trace, 100-pad board."""

import json
import math
import time

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString, Point, Polygon

from ImoldWorkbench.Solver import nets as N


def rect(cx, cy, w, h):
    return np.array([[cx - w / 2, cy - h / 2], [cx + w / 2, cy - h / 2],
                     [cx + w / 2, cy + h / 2], [cx - w / 2, cy + h / 2]])


def star(rng, centre, r_lo, r_hi, k):
    """A random simple (star-shaped) polygon (k, 2), counter-clockwise."""
    ang = np.sort(rng.uniform(0, 2 * np.pi, k))
    rad = rng.uniform(r_lo, r_hi, k)
    return np.asarray(centre) + np.column_stack([rad * np.cos(ang), rad * np.sin(ang)])


def polyline(rng, start, k, step):
    return np.asarray(start) + np.cumsum(rng.normal(0, step, (k, 2)), axis=0)


# ------------------------------------------------------------------------------ kernels vs shapely

def test_segment_distances_match_shapely():
    rng = np.random.default_rng(1)
    n = 3000
    A, B, C, D = (rng.uniform(-1, 1, (n, 2)) for _ in range(4))
    D[:200] = C[:200]                                   # degenerate (point) segments
    B[200:300] = A[200:300] + 1e-3 * (B[200:300] - A[200:300])
    C[300:400], D[300:400] = A[300:400] + 0.3 * (B[300:400] - A[300:400]), B[300:400] * 1.5
    d, s, t = N.segment_segment_distance(A, B, C, D)
    for i in range(n):
        ref = LineString([A[i], B[i]]).distance(LineString([C[i], D[i]])) if \
            not np.allclose(C[i], D[i]) else LineString([A[i], B[i]]).distance(Point(C[i]))
        assert d[i] == pytest.approx(ref, abs=1e-12)
        p, q = A[i] + s[i] * (B[i] - A[i]), C[i] + t[i] * (D[i] - C[i])
        assert np.hypot(*(p - q)) == pytest.approx(d[i], abs=1e-9)    # the points realise it
    assert ((s >= 0) & (s <= 1) & (t >= 0) & (t <= 1)).all()
    crossing = d == 0
    assert crossing.sum() > 300                         # the sample does test crossings


def test_point_in_polygon_matches_shapely():
    rng = np.random.default_rng(2)
    for _ in range(30):
        poly = star(rng, (0, 0), 0.3, 1.0, rng.integers(3, 25))
        pts = rng.uniform(-1.1, 1.1, (400, 2))
        inside = N.point_in_polygon(pts, poly)
        shp = Polygon(poly)
        ref = shapely.contains_xy(shp, pts[:, 0], pts[:, 1])
        far = np.array([shp.exterior.distance(Point(p)) > 1e-9 for p in pts])
        assert (inside[far] == ref[far]).all()


def _shapely_gap(geom_a, rad_a, geom_b, rad_b):
    return max(geom_a.distance(geom_b) - rad_a - rad_b, 0.0)


def test_copper_gaps_and_touching_match_shapely():
    rng = np.random.default_rng(3)
    pins, traces, shp = {}, {}, {}
    for i in range(25):
        poly = star(rng, rng.uniform(0, 20, 2), 0.2, 1.2, rng.integers(3, 12))
        pins["P%d.1" % i] = (poly, None)
        shp["P%d.1" % i] = (Polygon(poly), 0.0)
    for i in range(40):
        pts = polyline(rng, rng.uniform(0, 20, 2), rng.integers(2, 12), 1.5)
        w = rng.uniform(0.05, 0.8)
        traces["T%d" % i] = (pts, w)
        shp["T%d" % i] = (LineString(pts), w / 2)
    inner = star(rng, (30, 30), 1.5, 2.0, 8)           # a trace wholly inside a pad
    pins["Q.1"] = (inner, None)
    shp["Q.1"] = (Polygon(inner), 0.0)
    traces["Tin"] = (np.array([[29.9, 30.0], [30.2, 30.1]]), 0.1)
    shp["Tin"] = (LineString([[29.9, 30.0], [30.2, 30.1]]), 0.05)
    max_d = 1.0
    got = {(a, b): (g, loc) for a, b, g, loc in N.copper_distances(pins, traces, max_d)}
    names = sorted(shp)
    checked = touching = 0
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            (ga, ra), (gb, rb) = shp[a], shp[b]
            ref = _shapely_gap(ga, ra, gb, rb)
            key = (a, b) if (a, b) in got else (b, a)
            if abs(ref - max_d) < 1e-6:
                continue
            assert (key in got) == (ref <= max_d), (a, b, ref)
            if key in got:
                assert got[key][0] == pytest.approx(ref, abs=1e-9), (a, b)
                checked += 1
                # the reported location lies midway between the two coppers
                loc = Point(got[key][1])
                da = max(ga.distance(loc) - ra, 0.0)
                db = max(gb.distance(loc) - rb, 0.0)
                assert da == pytest.approx(ref / 2, abs=1e-7)
                assert db == pytest.approx(ref / 2, abs=1e-7)
            # touching decision against the buffered copper (away from the polygonal error)
            buf_a = ga.buffer(ra, quad_segs=64) if ra > 0 else ga
            buf_b = gb.buffer(rb, quad_segs=64) if rb > 0 else gb
            if ref > 1e-3 or ref == 0.0:
                ours = key in got and got[key][0] <= N.TOL
                assert ours == buf_a.intersects(buf_b), (a, b, ref)
                touching += ours
    assert checked > 50 and touching > 10
    assert got[("Q.1", "Tin")][0] == 0.0


# ------------------------------------------------------------------------------ hand-built boards

def two_pin_board(with_trace=True):
    pins = {"R1.1": (rect(0, 0, 1, 1), "A"), "R1.2": (rect(10, 0, 1, 1), "A")}
    traces = {"T1": (np.array([[0.0, 0.0], [5.0, 2.0], [10.0, 0.0]]), 0.3, "A")} \
        if with_trace else {}
    return pins, traces


def test_two_pin_net_routed_pad_to_pad():
    pins, traces = two_pin_board()
    rep = N.analyse_nets(pins, traces, 0.3, resistances={"T1": 12.5})
    net = rep.nets["A"]
    assert not net.open and net.islands == [["R1.1", "R1.2"]]
    assert net.traces == ["T1"] and net.resistance_ohm == pytest.approx(12.5)
    assert net.pair_resistances == {("R1.1", "R1.2"): pytest.approx(12.5)}
    assert rep.ok and not rep.shorts and not rep.dangling
    json.dumps(rep.to_dict())


def test_removing_the_trace_opens_the_net():
    pins, traces = two_pin_board(with_trace=False)
    rep = N.analyse_nets(pins, traces, 0.3, resistances={})
    net = rep.nets["A"]
    assert net.open and sorted(net.islands) == [["R1.1"], ["R1.2"]]
    assert net.resistance_ohm is None and net.pair_resistances == {("R1.1", "R1.2"): None}
    assert not rep.ok


def test_trace_passing_near_a_pad_of_another_net():
    pins, traces = two_pin_board()
    traces["T1"] = (np.array([[0.0, 0.0], [10.0, 0.0]]), 0.2, "A")
    # trace copper reaches y = 0.1; the pad starts at y = 0.3: a 0.2 mm gap over x 4.5..5.5
    pins["D1.1"] = (rect(5, 0.8, 1, 1), "B")
    rep = N.analyse_nets(pins, traces, 0.3)
    assert len(rep.shorts) == 1 and rep.clearance_violations == rep.shorts
    s = rep.shorts[0]
    assert {s.a, s.b} == {"T1", "D1.1"} and {s.net_a, s.net_b} == {"A", "B"}
    assert s.distance == pytest.approx(0.2, abs=1e-12) and not s.touching
    assert s.location[1] == pytest.approx(0.2) and 4.5 <= s.location[0] <= 5.5
    assert not rep.ok
    assert N.analyse_nets(pins, traces, 0.15).ok            # within a smaller clearance: fine
    pins["D1.1"] = (rect(5, 0.55, 1, 1), "B")              # now the copper overlaps
    s = N.analyse_nets(pins, traces, 0.15).shorts[0]
    assert s.touching and s.distance == 0.0


def test_dangling_trace_end():
    pins, traces = two_pin_board()
    traces["stub"] = (np.array([[0.0, 0.0], [0.0, -5.0]]), 0.3, "A")
    traces["lost"] = (np.array([[20.0, 20.0], [22.0, 20.0]]), 0.3, "A")
    rep = N.analyse_nets(pins, traces, 0.3)
    got = sorted((d.trace, d.end) for d in rep.dangling)
    assert got == [("lost", "end"), ("lost", "start"), ("stub", "end")]
    stub_end = [d for d in rep.dangling if d.trace == "stub"][0]
    assert np.allclose(stub_end.point, [0.0, -5.0])
    assert not rep.nets["A"].open and not rep.ok
    assert ["lost"] in rep.islands


def test_three_pin_net_with_a_t_junction():
    pins = {"J1.1": (rect(0, 0, 1, 1), "S"), "J1.2": (rect(20, 0, 1, 1), "S"),
            "D1.1": (rect(5, 10, 1, 1), "S")}
    trunk = np.array([[0.0, 0.0], [10.0, 0.0], [20.0, 0.0]])
    branch = np.array([[5.0, 10.0], [5.0, 0.0]])           # ends on the trunk at x = 5
    traces = {"trunk": (trunk, 0.4, "S"), "branch": (branch, 0.4, "S")}
    rep = N.analyse_nets(pins, traces, 0.3, resistances={"trunk": 20.0, "branch": 7.0})
    net = rep.nets["S"]
    assert not net.open and rep.ok
    assert net.resistance_ohm == pytest.approx(27.0)       # three pins: all the net's copper
    pr = net.pair_resistances
    assert pr[("J1.1", "J1.2")] == pytest.approx(20.0)
    assert pr[("J1.1", "D1.1")] == pytest.approx(7.0 + 5.0)   # 5 mm of the 20 mm trunk
    assert pr[("J1.2", "D1.1")] == pytest.approx(7.0 + 15.0)
    # per-segment resistances (a strained first half): the junction splits segment 0
    rep = N.analyse_nets(pins, traces, 0.3, resistances={"trunk": [16.0, 4.0], "branch": 7.0})
    pr = rep.nets["S"].pair_resistances
    assert pr[("J1.1", "D1.1")] == pytest.approx(7.0 + 8.0)
    assert pr[("J1.2", "D1.1")] == pytest.approx(7.0 + 8.0 + 4.0)
    # a trace without a resistance leaves the values unknown, not wrong
    rep = N.analyse_nets(pins, traces, 0.3, resistances={"trunk": 20.0})
    assert rep.nets["S"].resistance_ohm is None
    assert rep.nets["S"].pair_resistances[("J1.1", "J1.2")] == pytest.approx(20.0)
    assert rep.nets["S"].pair_resistances[("J1.1", "D1.1")] is None


def test_parallel_paths_report_the_least_resistance():
    pins, traces = two_pin_board()
    traces["T2"] = (np.array([[0.0, 0.0], [5.0, -3.0], [10.0, 0.0]]), 0.3, "A")
    rep = N.analyse_nets(pins, traces, 0.3, resistances={"T1": 12.5, "T2": 9.0})
    assert rep.nets["A"].resistance_ohm == pytest.approx(9.0)


def test_unassigned_trace_bridging_two_nets_is_a_short():
    pins = {"R1.1": (rect(0, 0, 1, 1), "A"), "R2.1": (rect(10, 0, 1, 1), "B")}
    traces = {"T": (np.array([[0.0, 0.0], [10.0, 0.0]]), 0.3)}
    rep = N.analyse_nets(pins, traces, 0.3)
    assert len(rep.shorts) == 1 and rep.shorts[0].touching
    assert {rep.shorts[0].net_a, rep.shorts[0].net_b} == {"A", "B"}
    assert "T" in (rep.shorts[0].a, rep.shorts[0].b)
    # the same trace alone on one net takes that net
    pins["R2.1"] = (rect(10, 0, 1, 1), "A")
    rep = N.analyse_nets(pins, traces, 0.3)
    assert rep.ok and rep.labels["T"] == "A" and rep.nets["A"].traces == ["T"]


def test_nets_mapping_missing_pins_and_unlabelled_pins():
    pins = {"R1.1": rect(0, 0, 1, 1), "R1.2": rect(10, 0, 1, 1)}
    traces = {"T1": {"points": [[0, 0], [10, 0]], "width": 0.3}}
    nets = {"A": ["R1.1", "R1.2", "U7.3"]}
    rep = N.analyse_nets(pins, traces, 0.3, nets=nets)
    net = rep.nets["A"]
    assert net.missing_pins == ["U7.3"] and net.open
    assert net.islands == [["R1.1", "R1.2"], ["U7.3"]]
    assert rep.labels == {"R1.1": "A", "R1.2": "A", "T1": "A"}
    # no nets at all: geometry only, no shorts can be told
    rep = N.analyse_nets(pins, traces, 0.3)
    assert rep.nets == {} and rep.islands == [["R1.1", "R1.2", "T1"]] and rep.ok


def test_declared_end_pins():
    pins = {"R1.1": (rect(0, 0, 1, 1), "A"), "R1.2": (rect(10, 0, 1, 1), "A"),
            "R2.1": (rect(0, 5, 1, 1), "A")}
    traces = {"T1": N.TraceCopper([[0, 0], [10, 0]], 0.3, ends=("R1.1", "R2.1")),
              "T2": N.TraceCopper([[0, 5], [3, 5]], 0.3, ends=("R2.1", "X9.1"))}
    rep = N.analyse_nets(pins, traces, 0.3)
    mm = {(m.trace, m.end): m for m in rep.end_mismatches}
    assert set(mm) == {("T1", "end"), ("T2", "end")}
    # T1's end cap (radius 0.15) is 5 mm from the bottom edge of R2.1 (y = 4.5), 0.15 off
    assert mm[("T1", "end")].pin == "R2.1"
    assert mm[("T1", "end")].distance == pytest.approx(
        math.hypot(10 - 0.5, 4.5) - 0.15, abs=1e-12)
    assert mm[("T2", "end")].distance is None
    assert rep.labels["T1"] == "A"                      # from its declared end pins


def test_pads_of_one_part_are_checked_for_touching_only():
    pins = {"U1.1": (rect(0, 0, 0.3, 1), "A"), "U1.2": (rect(0.5, 0, 0.3, 1), "B"),
            "U2.1": (rect(5, 0, 0.3, 1), "A"), "U3.1": (rect(5.5, 0, 0.3, 1), "B")}
    rep = N.analyse_nets(pins, {}, 0.3)
    assert [(s.a, s.b) for s in rep.shorts] == [("U2.1", "U3.1")]
    pins["U1.2"] = (rect(0.3, 0, 0.3, 1), "B")          # edges meet: printed bridge
    rep = N.analyse_nets(pins, {}, 0.3)
    assert [(s.a, s.b, s.touching) for s in rep.shorts] == [
        ("U1.1", "U1.2", True), ("U2.1", "U3.1", False)]


@pytest.mark.parametrize("pins,traces,clearance,nets,match", [
    ({"P.1": (rect(0, 0, 1, 1), None)}, {"T": ([[0, 0], [1, 0]], 0.0)}, 0.3, None, "width"),
    ({"P.1": ([[0, 0], [1, 1]], None)}, {}, 0.3, None, "pad polygon must be"),
    ({}, {"T": ([[0, 0], [np.nan, 0]], 0.2)}, 0.3, None, "non-finite"),
    ({}, {"T": ("abc", 0.2)}, 0.3, None, "T"),
    ({}, {"T": 5}, 0.3, None, "expected TraceCopper"),
    ({"P.1": (rect(0, 0, 1, 1), "A")}, {}, -1, None, "clearance"),
    ({"P.1": (rect(0, 0, 1, 1), "A")}, {}, 0.3, {"B": ["P.1"]}, "its copper says net A"),
    ({}, {}, 0.3, {"A": ["P.1"], "B": ["P.1"]}, "in net A and in net B"),
    ({"T": (rect(0, 0, 1, 1), None)}, {"T": ([[0, 0], [1, 0]], 0.2)}, 0.3, None, "both"),
])
def test_bad_input_is_a_nets_error(pins, traces, clearance, nets, match):
    with pytest.raises(N.NetsError, match=match):
        N.analyse_nets(pins, traces, clearance, nets=nets)


def test_bad_resistance_is_a_nets_error():
    pins, traces = two_pin_board()
    with pytest.raises(N.NetsError, match="one value per segment"):
        N.analyse_nets(pins, traces, 0.3, resistances={"T1": [1.0, 2.0, 3.0]})
    with pytest.raises(N.NetsError, match="ohm >= 0"):
        N.analyse_nets(pins, traces, 0.3, resistances={"T1": -1.0})


# ------------------------------------------------------------------------------ scale

def test_500_traces_100_pads_is_fast_and_agrees_with_shapely():
    rng = np.random.default_rng(7)
    pins, traces = {}, {}
    grid = [(x, y) for x in range(10) for y in range(10)]
    for k, (x, y) in enumerate(grid):                       # pads on a 10 mm grid
        pins["U%d.1" % k] = (rect(10 * x, 10 * y, 1.2, 0.8), "N%d" % (k % 50))
    for k in range(500):                                    # wiggly traces, 30 segments each
        start = rng.uniform(0, 90, 2)
        traces["T%d" % k] = (polyline(rng, start, 31, 0.4), 0.25, "N%d" % (k % 50))
    t0 = time.perf_counter()
    rep = N.analyse_nets(pins, traces, 0.3, resistances={t: 1.0 for t in traces})
    elapsed = time.perf_counter() - t0
    assert elapsed < 1.0, elapsed
    # spot-check the shorts against shapely
    shp = {n: (Polygon(p), 0.0) for n, (p, _) in pins.items()}
    shp.update({n: (LineString(p), w / 2) for n, (p, w, _) in traces.items()})
    assert len(rep.shorts) > 100
    for s in rep.shorts[::max(1, len(rep.shorts) // 200)]:
        (ga, ra), (gb, rb) = shp[s.a], shp[s.b]
        assert s.distance == pytest.approx(_shapely_gap(ga, ra, gb, rb), abs=1e-9)
    # and no missed pair among a random sample of different-net pairs
    names = list(shp)
    reported = {(s.a, s.b) for s in rep.shorts} | {(s.b, s.a) for s in rep.shorts}
    for _ in range(3000):
        a, b = rng.choice(names, 2, replace=False)
        if rep.labels[a] == rep.labels[b] or a.split(".")[0] == b.split(".")[0]:
            continue
        gap = _shapely_gap(shp[a][0], shp[a][1], shp[b][0], shp[b][1])
        if gap < 0.3 - 1e-6:
            assert (a, b) in reported
        elif gap > 0.3 + 1e-6:
            assert (a, b) not in reported
