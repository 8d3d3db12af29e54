"""STEP ribbons that one B-spline face cannot follow (app.step_ribbon): split into several
B-spline faces sewn along shared rulings, exact planar pieces only where a short part cannot
be fitted; a bend's inner loop cut out; the written file's names checked in one pass.

Independent truth, computed from the surfaces, not from the mesh: a 45 deg pyramid z = max(|x|,
|y|) over the sheet (its apex is a point no straight ruling can pass: four planes meet there;
the areal stretch is sqrt(2) everywhere, and |z - max(|x|, |y|)| bounds a point's distance to
it); a sheet folded by 60 deg along x = 0 (an isometry, two half-planes); shapely (GEOS) for the
printed area of a sharp bend; cadquery (OCCT 7.9) reading the STEP back in another process.
"""

import json
import os
import subprocess

import numpy as np
import pytest

from conftest import VENV_PYTHON

STEP_TOL = 0.005                 # mm: app.export_step's stated tolerance
FOLD = np.radians(60.0)          # the crease: the half x > 0 turned up by this angle
H = 4.0                          # mm: grid mesh size (the crease is a line of mesh edges)


def _fold(uv):
    """3D points (n,3) of sheet points (n,2) on the folded sheet."""
    x, y = uv[:, 0], uv[:, 1]
    up = x > 0
    return np.column_stack([np.where(up, x * np.cos(FOLD), x), y,
                            np.where(up, x * np.sin(FOLD), 0.0)])


def _distance_to_fold(p):
    """Exact distance (n,) of 3D points p (n,3) to the folded sheet (two half-planes)."""
    flat = np.where(p[:, 0] <= 0, np.abs(p[:, 2]), np.hypot(p[:, 0], p[:, 2]))
    d = np.array([np.cos(FOLD), 0.0, np.sin(FOLD)])           # along the turned-up half
    n = np.array([-np.sin(FOLD), 0.0, np.cos(FOLD)])
    s = p @ d
    up = np.where(s >= 0, np.abs(p @ n), np.hypot(s, p @ n))
    return np.minimum(flat, up)


@pytest.fixture(scope="module")
def fold_map(freecad):
    from ImoldWorkbench.Solver.mapping import FormingMap
    xs = np.arange(-24.0, 24.0 + 1e-9, H)
    x, y = np.meshgrid(xs, xs, indexing="ij")
    uv = np.column_stack([x.ravel(), y.ravel()])
    n = len(xs)
    i = (np.arange(n - 1)[:, None] * n + np.arange(n - 1)[None, :]).ravel()
    F = np.vstack([np.column_stack([i, i + n, i + n + 1]), np.column_stack([i, i + n + 1, i + 1])])
    return FormingMap.from_arrays(_fold(uv), F, uv)


def _pyramid_gap(p):
    """|z - max(|x|, |y|)| (n,) of 3D points p (n,3): at least their distance to the pyramid."""
    return np.abs(p[:, 2] - np.maximum(np.abs(p[:, 0]), np.abs(p[:, 1])))


@pytest.fixture(scope="module")
def pyramid_map(freecad):
    """The pyramid on a grid whose squares are split in four at their centres (so both ridges
    x = +-y are mesh edges and the mesh is the pyramid exactly)."""
    from ImoldWorkbench.Solver.mapping import FormingMap
    xs = np.arange(-24.0, 24.0 + 1e-9, H)
    n = len(xs)
    x, y = np.meshgrid(xs, xs, indexing="ij")
    cx, cy = np.meshgrid(xs[:-1] + H / 2, xs[:-1] + H / 2, indexing="ij")
    uv = np.vstack([np.column_stack([x.ravel(), y.ravel()]),
                    np.column_stack([cx.ravel(), cy.ravel()])])
    a = (np.arange(n - 1)[:, None] * n + np.arange(n - 1)[None, :]).ravel()
    b, c, d = a + n, a + n + 1, a + 1
    m = n * n + np.arange(len(a))
    F = np.vstack([np.column_stack(t) for t in ((a, b, m), (b, c, m), (c, d, m), (d, a, m))])
    V = np.column_stack([uv, np.maximum(np.abs(uv[:, 0]), np.abs(uv[:, 1]))])
    return FormingMap.from_arrays(V, F, uv)


def _loops(edges):
    """Number of closed loops the edges form (None if some vertex is not on exactly two)."""
    key = lambda v: tuple(np.round(np.array(tuple(v.Point)), 6))        # noqa: E731
    nbr = {}
    for e in edges:
        a, b = key(e.Vertexes[0]), key(e.Vertexes[-1])
        nbr.setdefault(a, []).append(b)
        nbr.setdefault(b, []).append(a)
    if any(len(v) != 2 for v in nbr.values()):
        return None
    seen, loops = set(), 0
    for start in nbr:
        if start in seen:
            continue
        loops += 1
        todo = [start]
        while todo:
            v = todo.pop()
            if v not in seen:
                seen.add(v)
                todo += nbr[v]
    return loops


def _face_samples(face, n=60):
    """(n*n, 3) points of a face's surface on a regular grid of its parameter range."""
    u0, u1, v0, v1 = face.ParameterRange
    return np.array([tuple(face.Surface.value(u, v)) for u in np.linspace(u0, u1, n)
                     for v in np.linspace(v0, v1, n)])


def _kinds(shape):
    names = [f.Surface.__class__.__name__ for f in shape.Faces]
    return names.count("BSplineSurface"), names.count("Plane")


def test_ribbon_over_the_apex_is_several_bspline_faces(pyramid_map):
    """Over the apex no ruling follows the surface: one face would need far more poles than
    MAX_POLES_PER_MM, so the ribbon is split, B-spline faces away from the apex, planar pieces
    only near it, all sewn into one watertight shell."""
    from ImoldWorkbench.app.export_step import trace_shape
    pts = np.array([(-18.0, -8.9), (18.0, 9.1)])        # passes 0.09 mm from the apex
    width = 1.0
    _name, shell = trace_shape(pyramid_map, {"name": "X", "points2d": pts, "width": width})
    n_bspline, n_plane = _kinds(shell)
    assert shell.ShapeType == "Shell" and shell.isValid()
    assert n_bspline >= 2 and n_bspline + n_plane == len(shell.Faces)
    # planar pieces only next to the apex: a small part of the ribbon
    length = float(np.linalg.norm(pts[1] - pts[0]))
    planar = [f for f in shell.Faces if f.Surface.__class__.__name__ == "Plane"]
    assert sum(f.Area for f in planar) < 0.1 * np.sqrt(2) * length * width
    assert max(np.abs(np.array([tuple(v.Point) for v in f.Vertexes]))[:, :2].max()
               for f in planar) < 4.0 * H
    # watertight: the free edges are the outline, one loop; every inner edge is shared
    assert _loops(shell.getFreeEdges().Edges) == 1
    assert shell.Area == pytest.approx(np.sqrt(2) * length * width, rel=5e-3)
    for f in shell.Faces:
        if f.Surface.__class__.__name__ == "BSplineSurface":
            assert _pyramid_gap(_face_samples(f)).max() < STEP_TOL
    assert _pyramid_gap(np.array([tuple(v.Point) for v in shell.Vertexes])).max() < 1e-9


def test_crossing_the_crease_between_vertices_stays_one_face(fold_map):
    """A ribbon crossing the crease where a single mesh edge spans it: one ruling lies on the
    crease, so one B-spline face follows the fold exactly."""
    from ImoldWorkbench.app.export_step import trace_shape
    pts = np.array([(-15.0, 1.0), (15.0, 3.0)])          # crosses x = 0 at y = 2, mid-edge
    _name, shell = trace_shape(fold_map, {"name": "Y", "points2d": pts, "width": 0.8})
    assert _kinds(shell) == (1, 0)
    assert _distance_to_fold(_face_samples(shell.Faces[0], 120)).max() < 1e-6
    assert shell.Area == pytest.approx(np.linalg.norm(pts[1] - pts[0]) * 0.8, rel=1e-6)


def test_closed_ribbon_over_the_apex_keeps_its_seam(pyramid_map):
    """A closed ribbon split into pieces: its first and last piece meet at the seam ruling
    with the same boundary, so the shell has exactly two free loops (inside, outside)."""
    from ImoldWorkbench.app.export_step import trace_shape
    th = np.linspace(0.0, 2 * np.pi, 48, endpoint=False)
    ring = np.column_stack([3.0 * np.cos(th) + 3.0, 3.0 * np.sin(th) + 0.1])   # over the apex
    _name, shell = trace_shape(pyramid_map, {"name": "O", "points2d": ring, "width": 0.6,
                                             "closed": True})
    assert shell.ShapeType == "Shell" and shell.isValid()
    assert _kinds(shell)[0] >= 2
    assert _loops(shell.getFreeEdges().Edges) == 2
    for f in shell.Faces:
        if f.Surface.__class__.__name__ == "BSplineSurface":
            assert _pyramid_gap(_face_samples(f)).max() < STEP_TOL


def test_a_bends_inner_loop_is_cut_out(fold_map):
    """A bend tighter than width/2: the mitred inner side loops back; the ribbon is the printed
    area (shapely's mitred buffer), one B-spline face, not a double-covered strip."""
    from shapely.geometry import LineString, Polygon
    from shapely.ops import unary_union
    from ImoldWorkbench.app.export_step import trace_shape
    th = np.radians(np.linspace(0.0, 120.0, 13))
    arc = np.column_stack([-12.0 + 0.2 * np.sin(th), 0.2 - 0.2 * np.cos(th)])
    turn = np.array([np.cos(np.radians(120.0)), np.sin(np.radians(120.0))])
    pts = np.vstack([[(-20.0, 0.0)], arc, [arc[-1] + 8.0 * turn]])       # all on the flat half
    width = 1.2
    _name, shell = trace_shape(fold_map, {"name": "Bend", "points2d": pts, "width": width})
    printed = LineString(pts).buffer(0.5 * width, cap_style=2, join_style=2, mitre_limit=4.0)
    assert _kinds(shell) == (1, 0)
    surf = shell.Faces[0].Surface
    assert (surf.UDegree, surf.VDegree) == (1, 1)
    P = np.array([[tuple(q) for q in row] for row in surf.getPoles()])     # (nu, nv, 3)
    assert np.abs(P[..., 2]).max() < 1e-12                                # on the flat half
    # a degree (1, 1) face on a plane is its pole cells: their union covers the printed area
    # once (OCCT's own Area integrates such a fan-shaped grid only approximately)
    cells = [Polygon([P[i, j, :2], P[i + 1, j, :2], P[i + 1, j + 1, :2], P[i, j + 1, :2]])
             for i in range(len(P) - 1) for j in range(P.shape[1] - 1)]
    cells = [c if c.is_valid else c.buffer(0) for c in cells]
    union = unary_union(cells)
    assert union.symmetric_difference(printed).area < 1e-9 * printed.area
    assert sum(c.area for c in cells) == pytest.approx(printed.area, rel=1e-9)


def test_written_names_are_checked_in_one_pass(tmp_path):
    """The STEP check finds every product name (and a missing one) without a search per name."""
    from ImoldWorkbench.app.step_write import _check_written
    names = ["trace T%d (net N%d)" % (i, i % 7) for i in range(3000)]
    body = "".join("#%d=PRODUCT('%s','%s','',(#1));\n" % (i + 10, n, n)
                   for i, n in enumerate(names))
    path = tmp_path / "x.step"
    path.write_text("ISO-10303-21;\nHEADER;FILE_SCHEMA(('AUTOMOTIVE_DESIGN'));\nENDSEC;\n"
                    "#5=PRODUCT('formed circuit','formed circuit','',(#1));\n" + body)
    items = [(n, None) for n in names]
    _check_written(str(path), items, False)
    with pytest.raises(ValueError, match="lacks the name 'trace T9999'"):
        _check_written(str(path), items[:-1] + [("trace T9999", None)], False)


READER = r'''
import json, sys
import cadquery as cq
from OCP.BRepAdaptor import BRepAdaptor_Surface
from OCP.TopAbs import TopAbs_SHELL
from OCP.TopExp import TopExp_Explorer
s = cq.importers.importStep(sys.argv[1]).val()
e, shells = TopExp_Explorer(s.wrapped, TopAbs_SHELL), 0
while e.More():
    shells += 1
    e.Next()
faces = []
for f in s.Faces():
    ad = BRepAdaptor_Surface(f.wrapped)
    u0, u1 = ad.FirstUParameter(), ad.LastUParameter()
    v0, v1 = ad.FirstVParameter(), ad.LastVParameter()
    pts = [ad.Value(u0 + (u1 - u0) * i / 1999, v0 + (v1 - v0) * j / 19)
           for i in range(2000) for j in range(20)]
    faces.append({"type": f.geomType(), "area": f.Area(),
                  "samples": [(p.X(), p.Y(), p.Z()) for p in pts]})
json.dump({"shells": shells, "faces": faces}, open(sys.argv[2], "w"))
'''


def test_split_ribbon_read_back_by_cadquery(pyramid_map, out_dir):
    """The split ribbon in a STEP file read by another OCCT: one shell, its B-spline faces
    sampled densely within STEP_TOL of the pyramid, its area the strip's times sqrt(2)."""
    from ImoldWorkbench.app.export_step import trace_shape, write_step
    pts = np.array([(-18.0, -8.9), (18.0, 9.1)])
    shape = trace_shape(pyramid_map, {"name": "X", "points2d": pts, "width": 1.0})
    step = write_step(os.path.join(out_dir, "split.step"), [shape])
    out = os.path.join(out_dir, "back.json")
    r = subprocess.run([VENV_PYTHON, "-c", READER, step, out], capture_output=True, text=True,
                       timeout=300)
    if r.returncode and "No module named 'cadquery'" in r.stderr:
        # (the FreeCAD 1.0 tier has no cadquery: its plugin reports this as skipped)
        raise ModuleNotFoundError("No module named 'cadquery'", name="cadquery")
    assert r.returncode == 0, r.stderr[-3000:]
    with open(out) as fh:
        back = json.load(fh)
    assert back["shells"] == 1
    bs = [f for f in back["faces"] if f["type"] == "BSPLINE"]
    assert len(bs) >= 2
    for f in bs:
        assert _pyramid_gap(np.asarray(f["samples"])).max() < STEP_TOL
    area = sum(f["area"] for f in back["faces"])
    assert area == pytest.approx(np.sqrt(2) * float(np.linalg.norm(pts[1] - pts[0])), rel=5e-3)
