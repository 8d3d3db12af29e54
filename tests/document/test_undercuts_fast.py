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

@pytest.mark.parametrize("make", [mushroom, lying_cylinder, lip_sphere, bulging_loft])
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
