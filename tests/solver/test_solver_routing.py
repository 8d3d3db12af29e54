"""Strain-aware routing (ImoldWorkbench/Solver/routing.py) on a ridge mold and a flat sheet.

Independent truths: clearances with shapely (never used by the solver), window strain by
sampling the route every 0.01 mm and mapping the samples to the formed surface (fmap.to_3d),
and the analytic shortest way around an inflated rectangle (tangent, arc, straight, arc,
tangent). Meshes are height fields on a 0.5 mm grid, 19 200 triangles each.
"""

import json
import math

import numpy as np
import pytest
from shapely.geometry import LineString, Point, Polygon

from ImoldWorkbench.Solver import FormingMap, solve_forming_map
from ImoldWorkbench.Solver.routing import (Obstacle, RouteError, route, route_graph,
                                           strain_penalty)
from solver_meshes import _grid_faces

W, CLR = 0.5, 0.5                       # trace width and clearance, mm
LIMIT = 0.35


def height_field(z_of, hx=30.0, hy=20.0, step=0.5, jitter=0.0, seed=0):
    """V (n,3), F (m,3) of z = z_of(x, y) over [-hx, hx] x [-hy, hy] mm; interior vertices
    optionally moved by up to ``jitter`` mm in x, y (an irregular mesh)."""
    x = np.linspace(-hx, hx, int(round(2 * hx / step)) + 1)
    y = np.linspace(-hy, hy, int(round(2 * hy / step)) + 1)
    X, Y = np.meshgrid(x, y, indexing="ij")
    if jitter:
        rng = np.random.default_rng(seed)
        inner = (np.abs(X) < hx - 1e-9) & (np.abs(Y) < hy - 1e-9)
        X = X + inner * rng.uniform(-jitter, jitter, X.shape)
        Y = Y + inner * rng.uniform(-jitter, jitter, Y.shape)
    return np.c_[X.ravel(), Y.ravel(), z_of(X, Y).ravel()], _grid_faces(len(x), len(y))


def ridge(X, Y, half=8.0, foot=2.0, height=8.0):
    """A tent ridge along y, 8 mm high, 2 mm from crest to foot (76 deg walls), crest 16 mm
    long with conical ends: it spans y in [-10, 10] of a 40 mm wide sheet."""
    d = np.hypot(X, np.maximum(np.abs(Y) - half, 0.0))
    return height * np.clip(1.0 - d / foot, 0.0, 1.0)


@pytest.fixture(scope="module")
def ridge_map():
    V, F = height_field(ridge)
    return solve_forming_map(V, F, alpha=0.2143, boundary="clamped")


@pytest.fixture(scope="module")
def flat_map():
    V, F = height_field(lambda X, Y: 0.0 * X, jitter=0.15)
    return FormingMap.from_arrays(V, F, V[:, :2].copy())


def pins(fm):
    """Sheet points of the two pins either side of the ridge (3D (-+20, 0, 0) pulled back)."""
    return fm.to_2d(np.array([[-20.0, 0.0, 0.0], [20.0, 0.0, 0.0]]))


def sampled_max_strain(fm, path, window=1.0, step=0.01):
    """Largest (3D length / 2D length - 1) over any ``window`` mm of the polyline's 2D arc
    length, from samples every ``step`` mm mapped to S."""
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    s = np.r_[0.0, np.cumsum(seg)]
    t = np.linspace(0.0, s[-1], int(math.ceil(s[-1] / step)) + 1)
    p2 = np.column_stack([np.interp(t, s, path[:, j]) for j in range(2)])
    p3 = fm.to_3d(p2)
    assert np.all(np.isfinite(p3)), "the path leaves the sheet"
    s3 = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(p3, axis=0), axis=1))]
    a = t[t <= t[-1] - window]
    return float(np.max((np.interp(a + window, t, s3) - np.interp(a, t, s3)) / window - 1.0))


def cross2(a, b):
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def clearance_to(path, poly):
    return LineString(path).distance(Polygon(poly))


def box(x0, y0, x1, y1):
    return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], dtype=float)


def test_penalty_is_the_documented_function():
    got = strain_penalty(np.array([-0.1, 0.0, 0.175, 0.35, 0.7]), 0.35)
    assert np.allclose(got, [1.0, 1.0, 1.0 + 3.0 / 16.0, 4.0, 2000.0])


def test_ridge_route_goes_around_and_keeps_clearance(ridge_map):
    fm = ridge_map
    a, b = pins(fm)
    straight = np.vstack([a, b])
    assert sampled_max_strain(fm, straight) > LIMIT            # the direct line cracks
    # Another net's trace (buffered by its half width) runs past the ridge's upper end and a
    # pad sits below its lower end, so either way round passes close to other copper.
    other = np.asarray(LineString([(-10.0, 9.6), (10.0, 9.6)]).buffer(0.25).exterior.coords)
    pad = box(-3.0, -12.0, 3.0, -9.3)
    r = route(fm, a, b, width=W, clearance=CLR, obstacles=[other, pad])
    assert r.passes, r.reasons
    assert r.reasons == []
    assert r.max_local_strain <= LIMIT
    truth = sampled_max_strain(fm, r.path)
    assert truth <= LIMIT + 1e-6
    assert abs(truth - r.max_local_strain) < 0.01
    assert r.length2d_mm <= 1.5 * r.straight_mm
    assert r.length2d_mm > 1.02 * r.straight_mm                # it really detours
    assert abs(r.straight_mm - np.linalg.norm(b - a)) < 1e-12
    d = min(clearance_to(r.path, other), clearance_to(r.path, pad))
    # kept, and close: the least-cost way round passes within 1 mm of the pad's zone (the
    # lattice router finds a way nearer the cone, 0.3 mm cheaper than hugging the pad)
    assert W / 2 + CLR - 1e-6 <= d < W / 2 + CLR + 1.0
    assert abs(r.min_clearance_mm - (d - W / 2)) < 1e-6
    assert np.allclose(r.path[0], a) and np.allclose(r.path[-1], b)
    # the stated smoothing reproduces the path
    from ImoldWorkbench.Solver.curves import four_point_subdivide
    assert np.allclose(four_point_subdivide(r.control_points, r.levels), r.path)
    assert len(r.control_points) < len(r.path) / 4
    json.dumps(r.to_dict())


def test_blocked_ridge_ends_give_the_best_failing_route(ridge_map):
    fm = ridge_map
    a, b = pins(fm)
    walls = [box(-1.0, 5.0, 1.0, 40.0), box(-1.0, -40.0, 1.0, -5.0)]
    # At 35 % an oblique crossing of the ridge passes (the straight one has 48 %): the mesh
    # graph of earlier versions missed it, the lattice finds it.
    ok = route(fm, a, b, width=W, clearance=CLR, obstacles=walls)
    assert ok.passes and ok.limit_reachable, ok.reasons
    assert sampled_max_strain(fm, ok.path) <= LIMIT + 1e-6
    cross = np.flatnonzero(np.diff(np.sign(ok.path[:, 0])) != 0)
    assert len(cross) and np.all(np.abs(ok.path[cross, 1]) < 5.0)      # over the ridge
    # At 30 % no crossing passes: the least-cost failing route is returned.
    lim = 0.30
    r = route(fm, a, b, width=W, clearance=CLR, obstacles=walls, strain_limit=lim)
    assert not r.passes
    assert not r.limit_reachable
    assert r.max_local_strain > lim
    assert abs(sampled_max_strain(fm, r.path) - r.max_local_strain) < 0.02
    assert len(r.reasons) == 1 and r.reasons[0].startswith("max_local_strain:")
    assert "no route under the limit exists" in r.reasons[0]
    assert f"({r.worst_at[0]:.3f}, {r.worst_at[1]:.3f}) mm" in r.reasons[0]
    assert abs(r.worst_at[0]) < 8.0 and abs(r.worst_at[1]) < 5.0 - 0.75    # on the ridge
    for w in walls:
        assert clearance_to(r.path, w) >= W / 2 + CLR - 1e-6
    # least cost: it crosses where the ridge is gentlest, not through the steepest spot
    straight = sampled_max_strain(fm, np.vstack([a, b]))
    assert r.max_local_strain <= straight + 1e-6


def test_flat_sheet_route_is_straight(flat_map):
    a, b = np.array([-20.0, -7.0]), np.array([18.0, 9.0])
    r = route(flat_map, a, b)
    assert r.passes
    assert r.length2d_mm / r.straight_mm <= 1.01
    assert np.max(np.abs(cross2(r.path - a, (b - a) / np.linalg.norm(b - a)))) < 0.05
    assert abs(r.max_local_strain) < 1e-9
    assert math.isinf(r.min_clearance_mm)


def _around_rectangle(p, q, corner1, corner2, rad):
    """Shortest way from p over the top of a rectangle (top corners corner1 left, corner2
    right) inflated by rad to q: tangent to the corner circle, arc, top edge, arc, tangent."""
    total = np.linalg.norm(corner2 - corner1)
    for pt, c, top in ((p, corner1, corner2 - corner1), (q, corner2, corner1 - corner2)):
        v = c - pt
        d = np.linalg.norm(v)
        # direction of the tangent from pt, then the turn onto the top edge
        ang = abs(math.atan2(cross2(v, top), np.dot(v, top))) + math.asin(rad / d)
        total += math.sqrt(d * d - rad * rad) + rad * ang
    return total


def test_route_around_a_rectangle_is_near_the_shortest_detour(flat_map):
    a, b = np.array([-15.0, -1.0]), np.array([14.0, 1.5])
    keep = box(-3.0, -8.0, 3.0, 8.0)
    wider = box(-3.0, -14.0, 3.0, -9.0)          # its own clearance: 1 mm instead of 0.5
    r = route(flat_map, a, b, width=W, clearance=CLR,
              obstacles=[keep, Obstacle(wider, clearance=1.0, name="pad")])
    assert r.passes, r.reasons
    rad = W / 2 + CLR
    assert clearance_to(r.path, keep) >= rad - 1e-6
    assert clearance_to(r.path, wider) >= W / 2 + 1.0 - 1e-6
    over = _around_rectangle(a, b, np.array([-3.0, 8.0]), np.array([3.0, 8.0]), rad)
    under = _around_rectangle(b, a, np.array([3.0, -8.0]), np.array([-3.0, -8.0]), rad)
    assert over < under                      # the gap below is open, but the top is shorter
    assert over <= r.length2d_mm <= 1.02 * over
    assert np.max(r.path[:, 1]) > 8.0


def test_own_courtyard_is_ignored_but_a_foreign_clearance_zone_is_an_error(flat_map):
    court = box(-21.0, -2.0, -17.0, 2.0)          # the start pin's own component
    r = route(flat_map, (-19.0, 0.0), (10.0, 0.0), obstacles=[court, (box(-3, -8, 3, 8), 0.8)])
    assert r.ignored == (0,) and r.passes
    assert clearance_to(r.path, box(-3, -8, 3, 8)) >= W / 2 + 0.8 - 1e-6       # its own 0.8 mm
    with pytest.raises(RouteError, match=r"start \(-3\.5000, 0\.0000\) mm is 0\.5 mm from "
                                         r"obstacle 0, inside its clearance zone"):
        route(flat_map, (-3.5, 0.0), (10.0, 0.0), obstacles=[box(-3, -8, 3, 8)])


def test_disconnected_and_off_sheet_raise(flat_map):
    wall = box(-1.0, -50.0, 1.0, 50.0)
    with pytest.raises(RouteError, match="disconnect start"):
        route(flat_map, (-10.0, 0.0), (10.0, 0.0), obstacles=[wall])
    with pytest.raises(RouteError, match=r"end \(100\.0000, 3\.0000\) mm is off the sheet") as e:
        route(flat_map, (0.0, 0.0), (100.0, 3.0))
    assert e.value.where == (100.0, 3.0)
    assert isinstance(e.value, ValueError)
    # a pin walled in by four segments of other copper, 1 mm away (outside its 0.75 mm zone)
    sq = box(-1.0, -1.0, 1.0, 1.0)
    sides = [np.vstack([sq[i], sq[(i + 1) % 4]]) for i in range(4)]
    with pytest.raises(RouteError, match="disconnect start|no clear way out"):
        route(flat_map, (0.0, 0.0), (15.0, 0.0), obstacles=sides)
    # with one side gone it routes out through the gap, clear of the other three
    r = route(flat_map, (0.0, 0.0), (15.0, 0.0), obstacles=sides[:1] + sides[2:])
    assert r.passes
    for sd in sides[:1] + sides[2:]:
        assert LineString(r.path).distance(LineString(sd)) >= W / 2 + CLR - 1e-6


def test_obstacle_masking_is_exact(flat_map):
    """The graph edges removed for an obstacle are exactly those within width/2 + clearance
    of it (shapely distances of every edge)."""
    import shapely
    from ImoldWorkbench.Solver.routing import _obstacles
    g = route_graph(flat_map)
    poly = np.asarray(LineString([(-12, -5), (0, 3), (9, -2)]).buffer(0.6).exterior.coords)
    segs = flat_map.uv[g.edges]
    got = np.zeros(len(g.edges), dtype=bool)
    for o in _obstacles([poly, np.array([[15.0, 10.0]])], W, CLR):
        got[o.blocked(g.edge_tree, segs[:, 0], segs[:, 1], g.half_len, max(o.r, g.h))] = True
    lines = shapely.linestrings(segs)
    d = np.minimum(shapely.distance(lines, Polygon(poly)), shapely.distance(lines, Point(15, 10)))
    r = W / 2 + CLR
    assert got.sum() > 1000
    sure = np.abs(d - r) > 1e-9                       # leave exact ties to rounding
    assert np.array_equal(got[sure], (d < r)[sure])


def test_graph_is_cached_per_map(ridge_map):
    g = route_graph(ridge_map)
    assert route_graph(ridge_map) is g
    a, b = pins(ridge_map)
    r = route(ridge_map, a, b)
    assert r.graph_seconds == 0.0
    # the graph has the mesh edges plus a diagonal across most interior edges
    assert len(g.edges) > 1.8 * len(ridge_map.mesh.edges)
    e = g.edges[:len(ridge_map.mesh.edges)]
    assert np.all(e[:, 0] < e[:, 1])
