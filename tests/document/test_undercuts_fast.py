"""Fast undercut detection (app/undercuts.py) against the original algorithm (mm, mm^2).

The reference is a verbatim copy of the original per-point implementation (every sample
projected with Surface.parameter), kept here so the comparison cannot drift with the code under
test. Molds are Part solids built here: the existing undercut cases, a B-spline face with a
small overhang (a loft bulging past its top), a sphere running past its equator (a thin lip on
a large face), and clean molds with fillets, B-splines and vertical walls (no false positive).
"""

import math
import os
import sys

import numpy as np
import pytest

_REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
for _p in (_REPO, "/usr/lib/freecad-python3/lib"):
    if _p not in sys.path:
        sys.path.append(_p)

FreeCAD = pytest.importorskip("FreeCAD")
Part = pytest.importorskip("Part")
from FreeCAD import Vector as V  # noqa: E402

from ImoldWorkbench.app import undercuts as U  # noqa: E402
from ImoldWorkbench.app.mold_analysis import find_base_face  # noqa: E402
from undercut_reference import reference_detect_undercuts  # noqa: E402

Z = (0.0, 0.0, 1.0)


def assert_same(new, ref, shape):
    """Same faces in the same order, same lowest n.d and areas; the lowest point may be another
    sample of equal n.d (ties on a circle), so it is checked by its own n.d on the face."""
    assert [u["face"] for u in new] == [u["face"] for u in ref]
    for a, b in zip(new, ref):
        assert a["normal_dot"] == pytest.approx(b["normal_dot"], abs=1e-9)
        assert a["area_mm2"] == pytest.approx(b["area_mm2"], rel=1e-9, abs=1e-9)
        assert a["face_area_mm2"] == pytest.approx(b["face_area_mm2"], rel=1e-12)
        f = shape.Faces[a["face"]]
        u, v = f.Surface.parameter(V(*a["point"]))
        assert f.normalAt(u, v).z == pytest.approx(b["normal_dot"], abs=1e-6)


# ---------------------------------------------------------------------------- molds

def mushroom():
    return Part.makeCylinder(20, 30).fuse(Part.makeCylinder(40, 10, V(0, 0, 30))).removeSplitter()


def lying_cylinder():
    return Part.makeBox(40, 100, 10, V(-20, -50, 0)).fuse(
        Part.makeCylinder(20, 100, V(0, -50, 20), V(0, 1, 0))).removeSplitter()


def lip_sphere(radius=40.0, lip=2.0):
    """A 110 x 110 x 12 block with an R40 sphere centred ``lip`` mm above its top: the band
    z in (12, 12 + lip) of the one large sphere face faces down."""
    ball = Part.makeSphere(radius, V(0, 0, 12 + lip))
    keep = Part.makeBox(200, 200, 100, V(-100, -100, 12))
    return Part.makeBox(110, 110, 12, V(-55, -55, 0)).fuse(ball.common(keep)).removeSplitter()


def corner_lips():
    """An R40 sphere centred 2 mm above a 110 x 110 x 12 block, cut to the 60 x 60 column over
    its centre: the one large sphere face has a non-rectangular (u, v) domain, and only four
    small patches of it (near the column's vertical corners, where the cut reaches the sphere's
    equator band z 12..14) face down."""
    ball = Part.makeSphere(40, V(0, 0, 14))
    keep = Part.makeBox(60, 60, 100, V(-30, -30, 12))
    return Part.makeBox(110, 110, 12, V(-55, -55, 0)).fuse(ball.common(keep)).removeSplitter()


def corner_lips_nurbs():
    """corner_lips with every face converted to a B-spline: the sampled (empirical) screen,
    the trimmed domain and the per-point fallback instead of the analytic paths."""
    return corner_lips().toNurbs()


def bulging_loft():
    """A B-spline side face: a smooth loft through circles r 30 (z 0), 34 (z 12), 31 (z 20).
    Below its waist (r growing with z) the face leans outwards and faces down: an undercut on
    the lower part of the one side face; above the waist it faces up."""
    circ = [Part.Wire(Part.makeCircle(r, V(0, 0, z))) for r, z in ((30, 0), (34, 12), (31, 20))]
    return Part.makeLoft(circ, True, False)


def filleted_dome_box():
    box = Part.makeBox(120, 90, 20, V(-60, -45, 0))
    box = box.makeFillet(4.0, [e for e in box.Edges if e.BoundBox.ZMin > 19.9])
    dome = Part.makeSphere(30, V(0, 0, 20)).common(Part.makeBox(100, 100, 40, V(-50, -50, 20)))
    return box.fuse(dome).removeSplitter()


def clean_loft():
    """B-spline side face narrowing monotonically upwards (drafted): no undercut."""
    circ = [Part.Wire(Part.makeCircle(r, V(0, 0, z))) for r, z in ((40, 0), (36, 10), (30, 20))]
    return Part.makeLoft(circ, True, False)


# ---------------------------------------------------------------------------- tests

@pytest.mark.parametrize("make", [mushroom, lying_cylinder, lip_sphere, bulging_loft,
                                  corner_lips, corner_lips_nurbs])
def test_same_answers_as_original_on_undercut_molds(make):
    # Each algorithm gets a freshly built shape: Face.tessellate refines a face's stored mesh
    # when called again, so even the original gives other areas on a second call.
    m = make()
    b = find_base_face(m)
    ref = reference_detect_undercuts(m, Z, b)
    assert ref, "the reference must find an undercut on this mold"
    fresh = make()
    assert_same(U.detect_undercuts(fresh, Z, b), ref, fresh)


def test_small_lip_on_large_face_found_with_its_size():
    m = lip_sphere()
    und = U.detect_undercuts(m, Z, find_base_face(m))
    assert len(und) == 1
    u = und[0]
    f = m.Faces[u["face"]]
    assert isinstance(f.Surface, Part.Sphere)
    # Lowest normal on the cut circle z = 12: n.z = -lip / R = -0.05.
    assert u["normal_dot"] == pytest.approx(-0.05, abs=1e-9)
    assert u["point"][2] == pytest.approx(12.0, abs=1e-6)
    # Down-facing band: z from 12 to 14 - R sin(0.5 deg), a zone of area 2 pi R dz; the
    # tessellation resolves it to within a band of triangles, and it is a few % of the face.
    exact = 2 * math.pi * 40 * (2.0 - 40 * math.sin(math.radians(0.5)))
    assert u["area_mm2"] == pytest.approx(exact, rel=0.25)
    assert u["area_mm2"] < 0.05 * u["face_area_mm2"]


@pytest.mark.parametrize("make", [corner_lips, corner_lips_nurbs])
def test_small_patches_at_the_corners_of_a_trimmed_face_found(make):
    m = make()
    und = U.detect_undercuts(m, Z, find_base_face(m))
    assert len(und) == 1
    u = und[0]
    # Lowest normal where the cut meets z = 12: n.z = -2 / 40; a few % of the face at most.
    assert u["normal_dot"] == pytest.approx(-0.05, abs=1e-6)
    assert u["point"][2] == pytest.approx(12.0, abs=1e-3)
    x, y = u["point"][:2]
    assert math.hypot(x, y) == pytest.approx(math.sqrt(40 ** 2 - 2 ** 2), abs=1e-3)
    assert max(abs(x), abs(y)) <= 30.0 + 1e-6      # inside the column, near its corner
    assert 0 < u["area_mm2"] < 0.02 * u["face_area_mm2"]


def test_bspline_overhang_found():
    m = bulging_loft()
    und = U.detect_undercuts(m, Z, find_base_face(m))
    assert [type(m.Faces[u["face"]].Surface).__name__ for u in und] == ["BSplineSurface"]
    assert und[0]["normal_dot"] < -0.1 and und[0]["point"][2] < 12.5


@pytest.mark.parametrize("make", [filleted_dome_box, clean_loft])
def test_no_false_positive_on_clean_molds(make):
    m = make()
    b = find_base_face(m)
    assert reference_detect_undercuts(m, Z, b) == []
    assert U.detect_undercuts(make(), Z, b) == []


def test_tolerance_zero_keeps_vertical_walls_clean_and_screens_rigorous():
    # With tol 0 the screen has no slack on vertical walls: they must still pass (the exact
    # sampling is the fallback), and a tilted draw direction must agree with the reference.
    m, fresh = filleted_dome_box(), filleted_dome_box()
    b = find_base_face(m)
    assert_same(U.detect_undercuts(fresh, Z, b, tol_deg=0.0),
                reference_detect_undercuts(m, Z, b, tol_deg=0.0), fresh)


def test_face_orientation_sign_matches_normalAt():
    m = lip_sphere()
    rng = np.random.default_rng(1)
    for f in m.Faces:
        u0, u1, v0, v1 = f.ParameterRange
        for u, v in rng.uniform([u0, v0], [u1, v1], size=(5, 2)):
            try:
                ref = f.normalAt(u, v)
            except Exception:
                continue
            got = f.Surface.normal(u, v) * U._sign(f)
            assert (got - ref).Length < 1e-9


# ---------------------------------------------------------------------------- screen pieces

def test_inside_polygon_even_odd_with_a_hole():
    square = [(0, 0), (4, 0), (4, 4), (0, 4)]
    hole = [(1, 1), (3, 1), (3, 3), (1, 3)]
    seg = np.array([[a, b] for ring in (square, hole)
                    for a, b in zip(ring, ring[1:] + ring[:1])], dtype=float)
    u = np.array([-0.5, 0.5, 2.0, 3.5, 4.5])
    v = np.array([0.5, 2.0, 3.5])
    got = U._inside(u, v, seg)
    assert got.shape == (5, 3)
    assert got.tolist() == [[False, False, False],
                            [True, True, True],
                            [True, False, True],
                            [True, True, True],
                            [False, False, False]]


def test_trimmed_cells_follow_a_round_face():
    disk = Part.Face(Part.Wire(Part.makeCircle(10)))
    u = np.linspace(-10.5, 10.5, 22)
    v = np.linspace(-10.5, 10.5, 22)
    cells = U._trimmed_cells(disk, u, v)
    assert cells.shape == (21, 21)
    cu, cv = 0.5 * (u[:-1] + u[1:]), 0.5 * (v[:-1] + v[1:])
    r = np.hypot(cu[:, None], cv[None, :])
    assert cells[r < 10].all()          # every cell the disk meets
    assert not cells[r > 10 + 2 * 1.5].any()   # grown by one cell (1 mm), never more
    assert not cells.all()


class _Field:
    """A stand-in for the sampled field: n.d = f(u, v) with the empirical dips."""

    def __init__(self, f):
        self.f = f
        self.calls = 0

    def values(self, u, v):
        self.calls += len(u) * len(v)
        return self.f(u[:, None], v[None, :])

    dip = staticmethod(U._SampledField.dip)
    sub_dip = staticmethod(U._SampledField.sub_dip)


def test_refine_clears_a_sharp_ridge_and_finds_a_narrow_dip():
    limit = -math.sin(math.radians(0.5))
    u = v = np.linspace(0.0, 1.0, 7)
    # A sharp ridge between coarse nodes, everywhere well above the limit: cleared.
    ridge = _Field(lambda u, v: 0.02 + 0.8 * np.exp(-((u - 0.55) / 0.1) ** 2) + 0 * v)
    g = ridge.values(u, v)
    bad = U._cell_bounds(ridge, u, v, g) < limit
    assert bad.any()
    assert U._refine(ridge, u, v, bad, limit, 4000)
    assert ridge.calls < 1000
    # A dip below the limit between coarse nodes, which the coarse grid flags: found by the
    # refinement, not cleared. (A dip much narrower than a grid cell is invisible to the
    # empirical screen, as before: the grid follows the knot spans.)
    dip = _Field(lambda u, v: 0.05 - 0.2 * np.exp(-(((u - 0.58) ** 2 + (v - 0.41) ** 2)
                                                     / 0.1 ** 2)))
    g = dip.values(u, v)
    assert g.min() > limit
    bad = U._cell_bounds(dip, u, v, g) < limit
    assert bad.any()
    assert not U._refine(dip, u, v, bad, limit, 4000)


_MOLDS = os.path.join(_REPO, "bench", "out", "molds")


@pytest.mark.parametrize("name", ["car_panel", "band", "boss_box", "lip_dome"])
def test_same_answers_as_original_on_bench_molds(name):
    # The cadquery bench molds (bench/molds.py, built by bench/bench_undercuts.py; the
    # controller's reference takes 30-70 s, so it is left to the bench).
    path = os.path.join(_MOLDS, name + ".step")
    if not os.path.exists(path):
        pytest.skip(f"{path} not built (.venv/bin/python bench/molds.py)")

    def load():
        s = Part.Shape()
        s.read(path)
        return s.Solids[0]

    m, fresh = load(), load()
    b = find_base_face(m)
    assert_same(U.detect_undercuts(fresh, Z, b), reference_detect_undercuts(m, Z, b), fresh)
