"""Dense fan-out routing (ImoldWorkbench/Solver/routing.py with its lattice): an FFC-like row
of rectangular contacts 0.6 x 4.0 mm at 1.0 mm pitch (0.4 mm gaps), each routed in turn to its
own target pad 35-55 mm away on a spread-out arc, every finished route an obstacle for the
next (its segments, clearance + half its width, as the document layer passes traces), width
0.3 mm, clearance 0.3 mm. A contact between its neighbours can only leave along its long axis,
through a corridor 0.5 mm wide for the centre line; later routes run beside earlier ones at
~1 mm pitch. Independent truth: shapely copper gaps between every pair of routes and from
every route to every foreign pad; window strain by sampling (test_solver_routing's helper).
"""

import math

import numpy as np
import pytest
from shapely.geometry import LineString, Polygon

from ImoldWorkbench.Solver import FormingMap, solve_forming_map
from ImoldWorkbench.Solver.routing import Obstacle, route
from test_solver_routing import box, height_field, sampled_max_strain

W, CLR = 0.3, 0.3
LIMIT = 0.35


def dome(X, Y, x0=0.0, y0=22.0, rad=12.0, height=2.5):
    """A shallow cosine dome (2.5 mm high, 12 mm radius) between the FFC and its targets."""
    d = np.hypot(X - x0, Y - y0) / rad
    return height * 0.5 * (1.0 + np.cos(np.pi * np.minimum(d, 1.0)))


@pytest.fixture(scope="module")
def flat_sheet():
    V, F = height_field(lambda X, Y: 0.0 * X, hx=70.0, hy=35.0, step=2.0, jitter=0.4)
    V[:, 1] += 25.0                          # sheet y in [-10, 60]
    return FormingMap.from_arrays(V, F, V[:, :2].copy())


@pytest.fixture(scope="module")
def domed_sheet():
    V, F = height_field(lambda X, Y: dome(X, Y + 25.0), hx=70.0, hy=35.0, step=2.0)
    V[:, 1] += 25.0
    return solve_forming_map(V, F, alpha=0.2143, boundary="clamped")


def ffc_layout(n):
    """Contacts (n,4,2) at 1 mm pitch along x around x = 0 (long axis y, centres y = 0), their
    pins (n,2), target pads (n,4,2) 1.5 mm square on an arc from 165 to 15 degrees, radius
    35-55 mm around (0, 0), in the contacts' order, and the routing order: outermost first
    (an inner route turning outwards would close the exit of every contact beyond it)."""
    x = np.arange(n) - 0.5 * (n - 1)
    pads = np.array([box(c - 0.3, -2.0, c + 0.3, 2.0) for c in x])
    pins = np.column_stack([x, np.zeros(n)])
    ang = np.radians(np.linspace(165.0, 15.0, n))
    rad = 35.0 + 10.0 * (1.0 + np.cos(np.linspace(0.0, 2.0 * np.pi, n)))
    ends = np.column_stack([rad * np.cos(ang), rad * np.sin(ang)])
    targets = np.array([box(px - 0.75, py - 0.75, px + 0.75, py + 0.75) for px, py in ends])
    order = [k for pair in zip(range(n // 2), range(n - 1, n // 2 - 1, -1)) for k in pair]
    return pads, pins, targets, ends, order + [k for k in range(n) if k not in order]


def fan_out(fm, n):
    pads, pins, targets, ends, order = ffc_layout(n)
    copper = [Obstacle(tuple(map(tuple, p)), CLR, "pad %d" % k) for k, p in enumerate(pads)]
    copper += [Obstacle(tuple(map(tuple, p)), CLR, "target %d" % k)
               for k, p in enumerate(targets)]
    routes = {}
    for k in order:
        traces = [Obstacle((tuple(a), tuple(b)), CLR + 0.5 * W, "route %d" % j)
                  for j, r in routes.items() for a, b in zip(r.path[:-1], r.path[1:])]
        r = route(fm, pins[k], ends[k], width=W, clearance=CLR, obstacles=copper + traces,
                  strain_limit=LIMIT)
        assert r.passes, (k, r.reasons)
        assert set(r.ignored) == {k, n + k}          # its own contact and target pad
        routes[k] = r
    return pads, targets, routes


def check_copper(pads, targets, routes):
    """shapely: every pair of routes and every route to every foreign pad keep >= CLR copper."""
    lines = {k: LineString(r.path) for k, r in routes.items()}
    keys = sorted(lines)
    worst = math.inf
    for i in keys:
        for j in keys:
            if j > i:
                gap = lines[i].distance(lines[j]) - W
                worst = min(worst, gap)
                assert gap >= CLR - 1e-6, (i, j, gap)
        for k, p in enumerate(list(pads) + list(targets)):
            if k % len(pads) != i:
                gap = lines[i].distance(Polygon(p)) - 0.5 * W
                worst = min(worst, gap)
                assert gap >= CLR - 1e-6, (i, k, gap)
    return worst


@pytest.mark.parametrize("n", [10, 30])
def test_ffc_fan_out_on_a_flat_sheet(flat_sheet, n):
    pads, targets, routes = fan_out(flat_sheet, n)
    worst = check_copper(pads, targets, routes)
    assert worst < CLR + 0.1                 # the dense part really is tight
    for k, r in routes.items():
        assert r.length2d_mm <= 1.5 * r.straight_mm, k
        assert abs(r.max_local_strain) < 1e-9
        if 0 < k < n - 1:
            # a contact between two others leaves along its long axis: the centre line stays
            # in the 0.5 mm corridor between the neighbours' clearance zones past their ends
            inside = r.path[r.path[:, 1] < 2.0]
            assert np.all(np.abs(inside[:, 0] - r.path[0, 0]) <= 0.25 + 1e-6), k


def test_ffc_fan_out_over_a_dome(domed_sheet):
    fm = domed_sheet
    assert sampled_max_strain(fm, np.array([[0.0, 0.0], [0.0, 44.0]])) > 0.02    # formed
    pads, targets, routes = fan_out(fm, 10)
    check_copper(pads, targets, routes)
    for k, r in routes.items():
        assert sampled_max_strain(fm, r.path) <= LIMIT + 1e-6, k
        assert r.length2d_mm <= 1.5 * r.straight_mm, k
