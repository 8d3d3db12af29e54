"""Routes depend on the sheet, not on its triangulation (ImoldWorkbench/Solver/routing.py,
routing_taut.py), and a net that is really walled in says by what (routing_walls.py).

The same flat sheet is meshed four ways (grids of 0.5 to 2 mm, vertices jittered); a route
wraps one corner of a rectangle, so its shortest way is known exactly: tangent, arc around
the corner's clearance circle, tangent. Before the control points could slide along their
segments, the corner stayed where the shortcuts of whichever equal-cost lattice path the
search took had put it: up to 1.4 mm longer, by a different amount on every mesh (on the
IME panel that was 0.8 mm towards a touch pad, enough to close the next net's way).
Independent truth: the analytic length, shapely (GEOS) for the clearance.
"""

import math

import numpy as np
import pytest
from shapely.geometry import LineString, Polygon

from ImoldWorkbench.Solver import FormingMap
from ImoldWorkbench.Solver.routing import RouteError, route
from test_solver_routing import box, height_field

W, CLR = 0.5, 0.5
RAD = W / 2 + CLR               # the centre line's distance to copper
MESHES = [(0.5, 0.15, 0), (1.0, 0.3, 1), (1.5, 0.4, 2), (2.0, 0.5, 3)]   # step, jitter, seed
# (start, end, rectangle (x0, y0, x1, y1)): the route wraps the rectangle's top-left corner
CASES = [((-3.0, -19.0), (8.0, 15.0), (0.0, -12.0, 28.0, -5.0)),
         ((-6.0, -19.0), (10.0, 18.0), (0.0, -14.0, 28.0, -5.0)),
         ((-1.0, -19.0), (6.0, 18.0), (0.0, -14.0, 28.0, -6.0)),
         ((-4.0, -19.0), (14.0, 18.0), (0.0, -14.0, 28.0, -8.0))]


@pytest.fixture(scope="module")
def maps():
    out = []
    for step, jitter, seed in MESHES:
        V, F = height_field(lambda X, Y: 0.0 * X, step=step, jitter=jitter, seed=seed)
        out.append(FormingMap.from_arrays(V, F, V[:, :2].copy()))
    return out


def around_corner(p, q, c, rad):
    """Shortest way from p to q (2,) that keeps rad from the point c on its right: the two
    tangents and the arc between them (turn = the turn at c + both tangents' angles)."""
    u, v = c - p, q - c
    dp, dq = np.linalg.norm(u), np.linalg.norm(v)
    turn = -math.atan2(u[0] * v[1] - u[1] * v[0], float(np.dot(u, v)))       # right turn > 0
    angle = turn + math.asin(rad / dp) + math.asin(rad / dq)
    assert angle > 0                                    # the corner is in the way
    return math.sqrt(dp * dp - rad * rad) + math.sqrt(dq * dq - rad * rad) + rad * angle


@pytest.mark.parametrize("case", range(len(CASES)))
def test_a_route_around_a_corner_is_the_taut_one_on_every_mesh(maps, case):
    s, e, (x0, y0, x1, y1) = CASES[case]
    rect = box(x0, y0, x1, y1)
    best = around_corner(np.array(s), np.array(e), np.array([x0, y1]), RAD)
    lengths = []
    for fm in maps:
        r = route(fm, s, e, width=W, clearance=CLR, obstacles=[rect])
        assert r.passes, r.reasons
        assert LineString(r.path).distance(Polygon(rect)) >= RAD - 1e-6
        control = float(np.linalg.norm(np.diff(r.control_points, axis=0), axis=1).sum())
        assert best - 1e-6 <= control <= best + 0.03, (control, best)
        lengths.append(r.length2d_mm)
    assert max(lengths) - min(lengths) < 0.03, lengths


def _ring(c, half):
    """The four sides (2,2) of a square of half side ``half`` around c, as segments."""
    x, y = c
    sq = [(x - half, y - half), (x + half, y - half), (x + half, y + half), (x - half, y + half)]
    return [np.array([sq[i], sq[(i + 1) % 4]]) for i in range(4)]


def test_a_walled_in_end_names_the_walls_and_the_widest_gap(maps):
    fm = maps[1]
    sides = _ring((10.0, 0.0), 5.0)
    with pytest.raises(RouteError, match="disconnect start") as err:
        route(fm, (-15.0, 0.0), (10.0, 0.0), width=W, clearance=CLR, obstacles=sides)
    msg = str(err.value)
    assert "closed by obstacle 0, obstacle 1, obstacle 2, obstacle 3" in msg, msg
    # adjacent sides meet (0 mm apart): no gap, and the centre line needs 2 x 0.75 mm
    assert "is 0 mm, the route needs 1.5 mm there" in msg, msg
    assert err.value.where == (-15.0, 0.0)


def test_a_gap_too_narrow_by_a_tenth_is_named_with_its_width(maps):
    # two walls across the sheet, 1.4 mm apart where a route needs 2 x 0.75 mm
    upper = box(-1.0, 0.7, 1.0, 25.0)
    lower = box(-1.0, -25.0, 1.0, -0.7)
    for fm in maps[:2]:
        with pytest.raises(RouteError, match="disconnect start") as err:
            route(fm, (-15.0, 3.0), (15.0, -3.0), width=W, clearance=CLR,
                  obstacles=[Polygon(upper).exterior.coords[:-1],
                             Polygon(lower).exterior.coords[:-1]])
        msg = str(err.value)
        assert "closed by obstacle 0, obstacle 1, the sheet edge" in msg, msg
        assert "(obstacle 0 and obstacle 1) is 1.4 mm, the route needs 1.5 mm" in msg, msg


def test_a_corridor_a_pitch_wider_than_the_clearance_needs_is_found_on_every_mesh(maps):
    # 1.5 mm for the centre line plus one lattice pitch (0.354 mm) and 0.02: a row of lattice
    # nodes lies in it wherever the rows fall; with edges kept only between nodes a margin of
    # half an edge clear of the walls, it needed up to two pitches more and was not found
    from ImoldWorkbench.Solver.routing_lattice import lattice_pitch
    pitch = lattice_pitch(maps[0], W, CLR)
    half = 0.5 * (2 * RAD + pitch + 0.02)
    upper, lower = box(-1.0, half, 1.0, 25.0), box(-1.0, -25.0, 1.0, -half)
    for fm in maps:
        r = route(fm, (-15.0, 3.0), (15.0, -3.0), width=W, clearance=CLR,
                  obstacles=[upper, lower])
        assert r.passes, r.reasons
        for wall in (upper, lower):
            assert LineString(r.path).distance(Polygon(wall)) >= RAD - 1e-6
        assert r.length2d_mm < 31.5                     # through the corridor, not around
