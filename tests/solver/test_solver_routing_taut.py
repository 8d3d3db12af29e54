"""The taut-route helpers (Solver/routing_taut.py): dropping control points on their
neighbours' chord never changes the polyline, also where two points coincide (the IME panel's
/T3 route went straight through a neighbouring pad when both copies were dropped at once)."""

import numpy as np

from ImoldWorkbench.Solver.routing_geometry import point_segment
from ImoldWorkbench.Solver.routing_taut import _drop_collinear


def _on_polyline(points, poly):
    d = point_segment(points[:, None], poly[None, :-1], poly[None, 1:]).min(axis=1)
    return d


def _drop(ctrl):
    ctrl = np.asarray(ctrl, dtype=float)
    budget = np.arange(len(ctrl) - 1, dtype=float)
    out, b, step = _drop_collinear(ctrl, budget, np.ones(len(ctrl)))
    assert len(b) == len(out) - 1 and len(step) == len(out)
    return out, b


def test_coinciding_points_keep_the_corner():
    out, _ = _drop([[0, 0], [1, 5], [1, 5], [10, 0]])
    assert out.tolist() == [[0, 0], [1, 5], [10, 0]]


def test_runs_of_collinear_and_repeated_points_leave_the_same_path():
    rng = np.random.default_rng(7)
    for _ in range(200):
        corners = rng.uniform(-10, 10, (4, 2))
        pts = [corners[0]]
        for a, b in zip(corners[:-1], corners[1:]):
            for t in np.sort(rng.uniform(0, 1, rng.integers(0, 4))):
                pts.append(a + t * (b - a))            # points on the segment
            pts += [b] * int(rng.integers(1, 3))       # the corner, maybe twice
        ctrl = np.array(pts)
        out, budget = _drop(ctrl)
        assert np.all(_on_polyline(ctrl, out) < 1e-6)       # nothing of the path is cut off
        assert np.all(_on_polyline(out, ctrl) < 1e-6)
        assert len(out) <= 4
        assert np.isclose(np.linalg.norm(np.diff(out, axis=0), axis=1).sum(),
                          np.linalg.norm(np.diff(corners, axis=0), axis=1).sum())


def test_merged_segment_budget_is_the_largest_of_its_parts():
    out, budget = _drop([[0, 0], [1, 0], [2, 0], [2, 3]])
    assert out.tolist() == [[0, 0], [2, 0], [2, 3]] and budget.tolist() == [1.0, 2.0]
