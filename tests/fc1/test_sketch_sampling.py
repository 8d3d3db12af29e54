"""Sketch edges are sampled by iMold, not by FreeCAD: the substrate polyline of a trace is the
same on every FreeCAD/OCCT version (app/sketch_geometry.edge_points, curve_parameters).

Pinned against analytic expectations: a chain of line - arc - line - arc gives exactly the end
points of the lines and the points of the arcs at uniform angle (1e-9 mm); a B-spline and an
ellipse arc give samples at uniform arc length (checked with an independent, dense polyline)."""

import math

import numpy as np
import pytest


@pytest.fixture
def sk(fc_doc):
    return fc_doc.addObject("Sketcher::SketchObject", "S")


def test_lines_and_arcs_chain_to_the_analytic_polyline(freecad, fc_doc, sk):
    import Part
    from ImoldWorkbench.app.sketch_geometry import sketch_pattern
    V = freecad.Vector
    # line (0,0)-(10,0); arc centre (10,5) r 5 from -90 to 0 deg; line (15,5)-(15,20);
    # arc centre (10,20) r 5 from 0 to 180 deg (counter-clockwise), drawn in a shuffled order
    g = [Part.LineSegment(V(15, 5, 0), V(15, 20, 0)),
         Part.ArcOfCircle(Part.Circle(V(10, 5, 0), V(0, 0, 1), 5.0), -math.pi / 2, 0.0),
         Part.ArcOfCircle(Part.Circle(V(10, 20, 0), V(0, 0, 1), 5.0), 0.0, math.pi),
         Part.LineSegment(V(0, 0, 0), V(10, 0, 0))]
    sk.addGeometry(g, False)
    fc_doc.recompute()
    spacing = 0.7
    pts, closed, chain = sketch_pattern(sk, None, "Sketch", spacing)
    assert not closed and chain in ([3, 1, 0, 2], [2, 0, 1, 3])     # from either free end
    if chain[0] == 2:
        pts = pts[::-1]

    def arc(c, r, a0, a1):
        n = max(int(math.ceil(r * abs(a1 - a0) / spacing)), 2)
        t = np.linspace(a0, a1, n + 1)
        return np.c_[c[0] + r * np.cos(t), c[1] + r * np.sin(t), np.zeros_like(t)]
    expect = np.vstack([[[0, 0, 0]], arc((10, 5), 5, -math.pi / 2, 0)[:],
                        [[15, 20, 0]], arc((10, 20), 5, 0, math.pi)[1:]])
    assert pts.shape == expect.shape
    assert np.abs(pts - expect).max() < 1e-9


def test_reversed_arc_in_a_chain_is_sampled_backwards(freecad, fc_doc, sk):
    import Part
    from ImoldWorkbench.app.sketch_geometry import sketch_pattern
    V = freecad.Vector
    sk.addGeometry([Part.LineSegment(V(-5, 0, 0), V(0, 0, 0)),
                    Part.ArcOfCircle(Part.Circle(V(0, 3, 0), V(0, 0, 1), 3.0),
                                     -math.pi / 2, math.pi / 2)], False)
    fc_doc.recompute()
    # start the chain at the arc's free end (0, 6): edges [1, 0], the arc reversed
    pts, _closed, _chain = sketch_pattern(sk, [1, 0], "Sketch", 0.5)
    assert np.allclose(pts[0], (-5, 0, 0)) or np.allclose(pts[0], (0, 6, 0))
    n = int(math.ceil(3 * math.pi / 0.5))
    t = np.linspace(-math.pi / 2, math.pi / 2, n + 1)
    a = np.c_[3 * np.cos(t), 3 + 3 * np.sin(t), 0 * t]
    ref = np.vstack([[[-5, 0, 0]], a]) if np.allclose(pts[0], (-5, 0, 0)) else \
        np.vstack([a[::-1], [[-5, 0, 0]]])
    assert np.abs(pts - ref).max() < 1e-9


def test_full_circle_is_a_closed_loop_at_uniform_angle(freecad, fc_doc, sk):
    import Part
    from ImoldWorkbench.app.sketch_geometry import sketch_pattern
    V = freecad.Vector
    sk.addGeometry(Part.Circle(V(2, -1, 0), V(0, 0, 1), 4.0), False)
    fc_doc.recompute()
    pts, closed, _ = sketch_pattern(sk, None, "Sketch", 0.5)
    assert closed
    n = int(math.ceil(2 * math.pi * 4 / 0.5))
    assert len(pts) == n
    r = np.linalg.norm(pts[:, :2] - (2, -1), axis=1)
    assert np.abs(r - 4).max() < 1e-9
    ang = np.unwrap(np.arctan2(pts[:, 1] + 1, pts[:, 0] - 2))
    assert np.abs(np.diff(ang) - np.diff(ang).mean()).max() < 1e-9


@pytest.mark.parametrize("kind", ["bspline", "ellipse"])
def test_curves_are_sampled_at_uniform_arc_length(freecad, kind):
    import Part
    from ImoldWorkbench.app.sketch_geometry import edge_points
    V = freecad.Vector
    if kind == "bspline":
        c = Part.BSplineCurve()
        c.interpolate([V(0, 0, 0), V(3, 2, 0), V(6, -1, 0), V(10, 3, 0)])
        e = c.toShape()
    else:
        e = Part.ArcOfEllipse(Part.Ellipse(V(0, 0, 0), 5, 2), 0.2, 2.0).toShape()
    spacing = 0.3
    p = edge_points(e, False, spacing)
    # independent: a dense polyline by parameter, its cumulative length, interpolated
    t = np.linspace(e.FirstParameter, e.LastParameter, 200001)
    q = np.array([tuple(e.valueAt(float(x))) for x in t])
    s = np.r_[0, np.cumsum(np.linalg.norm(np.diff(q, axis=0), axis=1))]
    n = len(p) - 1
    assert n == int(math.ceil(s[-1] / spacing))
    target = s[-1] * np.arange(n + 1) / n
    ref = np.c_[[np.interp(target, s, q[:, k]) for k in range(3)]].T
    assert np.abs(p - ref).max() < 1e-6          # the dense reference's own error ~1e-8
    assert np.allclose(p[0], tuple(e.Vertexes[0].Point), atol=1e-12)
    assert np.allclose(p[-1], tuple(e.Vertexes[-1].Point), atol=1e-12)
    # and the same points as FreeCAD's own uniform-length discretisation (today's OCCT)
    ref2 = np.array([tuple(x) for x in e.discretize(Number=n + 1)])
    assert np.abs(p - ref2).max() < 1e-6
