"""Tessellation of molds into the formed surface S (FreeCAD as a library + gmsh).

Truth is independent of the code under test: analytic areas of the molds, the frame rectangle,
and topology (Euler characteristic, boundary loops, connected components) recomputed here.
"""

import importlib.util
import math
import os
import signal
import sys

import numpy as np
import pytest

_REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
for _p in (_REPO, "/usr/lib/freecad-python3/lib"):
    if _p not in sys.path:
        sys.path.append(_p)

FreeCAD = pytest.importorskip("FreeCAD")
Part = pytest.importorskip("Part")
if importlib.util.find_spec("gmsh") is None:  # not imported here: its import resets SIGINT
    pytest.skip("gmsh is not installed", allow_module_level=True)

from FreeCAD import Vector as V  # noqa: E402

from ImoldWorkbench.app import tessellation as T  # noqa: E402
from ImoldWorkbench.app.tessellation import TessellationError  # noqa: E402
from ImoldWorkbench.app.gmsh_mesher import orient_mesh  # noqa: E402

Z = (0.0, 0.0, 1.0)


# ---------------------------------------------------------------------------- molds

def hemisphere(r=50.0):
    return Part.makeSphere(r, V(0, 0, 0), V(0, 0, 1), 0, 90, 360)


def dome_box():
    """120x120x20 box with an R40 hemisphere on its top face."""
    return Part.makeBox(120, 120, 20, V(-60, -60, 0)).fuse(
        Part.makeSphere(40, V(0, 0, 20), V(0, 0, 1), 0, 90, 360))


def half_cylinder(r=30.0, length=100.0):
    """Cylinder of radius r along Y cut at z = 0: lies on its flat face."""
    cyl = Part.makeCylinder(r, length, V(0, -length / 2, 0), V(0, 1, 0))
    return cyl.common(Part.makeBox(4 * r, 2 * length, 2 * r, V(-2 * r, -length, 0)))


def frustum(a=40.0, b=20.0, hgt=30.0):
    """Square pyramid frustum: half-widths a (bottom) and b (top), height hgt."""
    def sq(c, z):
        return Part.makePolygon([V(-c, -c, z), V(c, -c, z), V(c, c, z), V(-c, c, z), V(-c, -c, z)])
    return Part.makeLoft([sq(a, 0), sq(b, hgt)], True)


def mushroom():
    """R20 stem of height 30 under an R40 disk 10 thick: the disk's underside is an overhang."""
    return Part.makeCylinder(20, 30).fuse(Part.makeCylinder(40, 10, V(0, 0, 30))).removeSplitter()


# ---------------------------------------------------------------------------- independent checks

def topology(V_, F_):
    """(components, euler, boundary loops as lists of vertex ids) recomputed from scratch."""
    n = len(V_)
    parent = list(range(n))

    def find(a):
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a
    edges = {}
    for t in F_:
        for a, b in ((t[0], t[1]), (t[1], t[2]), (t[2], t[0])):
            k = (min(a, b), max(a, b))
            edges[k] = edges.get(k, 0) + 1
            ra, rb = find(a), find(b)
            if ra != rb:
                parent[ra] = rb
    comps = len({find(i) for i in range(n)})
    euler = n - len(edges) + len(F_)
    bnd = [k for k, c in edges.items() if c == 1]
    adj = {}
    for a, b in bnd:
        adj.setdefault(a, []).append(b)
        adj.setdefault(b, []).append(a)
    seen, loops = set(), []
    for s in adj:
        if s in seen:
            continue
        loop, stack = [], [s]
        while stack:
            x = stack.pop()
            if x in seen:
                continue
            seen.add(x)
            loop.append(x)
            stack.extend(adj[x])
        loops.append(loop)
    assert max(edges.values()) <= 2, "non-manifold edge"
    return comps, euler, loops


def min_angles_deg(V_, F_):
    P = V_[F_]
    out = []
    for k in range(3):
        u = P[:, (k + 1) % 3] - P[:, k]
        w = P[:, (k + 2) % 3] - P[:, k]
        c = np.einsum("ij,ij->i", u, w) / np.linalg.norm(u, axis=1) / np.linalg.norm(w, axis=1)
        out.append(np.degrees(np.arccos(np.clip(c, -1, 1))))
    return np.min(out, axis=0)


def mesh_area(V_, F_):
    return 0.5 * np.linalg.norm(np.cross(V_[F_[:, 1]] - V_[F_[:, 0]],
                                         V_[F_[:, 2]] - V_[F_[:, 0]]), axis=1).sum()


def check_surface(fs, exact_area, d=Z):
    """The common acceptance checks for a tessellated mold."""
    V_, F_ = fs.vertices, fs.faces
    assert V_.shape[1] == 3 and F_.shape[1] == 3 and len(F_) < 30000
    comps, euler, loops = topology(V_, F_)
    assert comps == 1
    assert euler == 1
    assert len(loops) == 1
    # No unreferenced vertices.
    assert len(np.unique(F_)) == len(V_)
    # Consistent winding: each interior edge is used once in each direction.
    he = np.concatenate([F_[:, [0, 1]], F_[:, [1, 2]], F_[:, [2, 0]]])
    assert len(np.unique(he, axis=0)) == len(he)
    nrm = np.cross(V_[F_[:, 1]] - V_[F_[:, 0]], V_[F_[:, 2]] - V_[F_[:, 0]])
    assert nrm.sum(axis=0) @ np.asarray(d) > 0
    ang = min_angles_deg(V_, F_)
    assert np.mean(ang >= 20.0) >= 0.99
    assert fs.quality["frac_min_angle_ge_20"] == pytest.approx(np.mean(ang >= 20.0))
    assert fs.quality["triangles"] == len(F_)
    assert mesh_area(V_, F_) == pytest.approx(exact_area, rel=5e-3)
    return loops[0]


def check_frame_loop(fs, loop, level=0.0):
    """Clamped: the boundary loop is the frame rectangle, corners included."""
    umin, umax, vmin, vmax = fs.frame
    B = fs.vertices[loop]
    on_u = np.isclose(B[:, 0], umin, atol=1e-9) | np.isclose(B[:, 0], umax, atol=1e-9)
    on_v = np.isclose(B[:, 1], vmin, atol=1e-9) | np.isclose(B[:, 1], vmax, atol=1e-9)
    assert np.all(on_u | on_v)
    assert np.allclose(B[:, 2], level, atol=1e-9)
    for cu in (umin, umax):
        for cv in (vmin, vmax):
            assert np.min(np.linalg.norm(B[:, :2] - (cu, cv), axis=1)) < 1e-9
    # Boundary length equals the frame's perimeter (the loop is the whole rectangle).
    Bv = fs.vertices
    lens = 0.0
    order = _ordered_loop(fs.faces, loop)
    for a, b in zip(order, order[1:] + order[:1]):
        lens += np.linalg.norm(Bv[a] - Bv[b])
    assert lens == pytest.approx(2 * (umax - umin) + 2 * (vmax - vmin), rel=1e-9)


def _ordered_loop(F_, loop):
    cnt = {}
    for t in F_:
        for a, b in ((t[0], t[1]), (t[1], t[2]), (t[2], t[0])):
            k = (min(a, b), max(a, b))
            cnt[k] = cnt.get(k, 0) + 1
    nxt = {}
    for (a, b), c in cnt.items():
        if c == 1:
            nxt.setdefault(a, []).append(b)
            nxt.setdefault(b, []).append(a)
    order, prev, cur = [loop[0]], None, loop[0]
    while True:
        cand = [x for x in nxt[cur] if x != prev]
        prev, cur = cur, cand[0]
        if cur == loop[0]:
            break
        order.append(cur)
    assert len(order) == len(loop)
    return order


# ---------------------------------------------------------------------------- find_base_face

def test_base_face_of_simple_molds():
    h = hemisphere()
    i = T.find_base_face(h)
    assert isinstance(h.Faces[i].Surface, Part.Plane)
    assert h.Faces[i].Area == pytest.approx(math.pi * 2500)
    box = Part.makeBox(10, 20, 30)
    i = T.find_base_face(box)
    f = box.Faces[i]
    assert f.BoundBox.ZMax == pytest.approx(0) and f.Area == pytest.approx(200)
    # Drawing along +X the base is the face at x = 0.
    i = T.find_base_face(box, (1, 0, 0))
    assert box.Faces[i].BoundBox.XMax == pytest.approx(0)
    # Two down-facing planes (a step): the lowest wins.
    step = Part.makeBox(10, 10, 10).fuse(Part.makeBox(10, 10, 5, V(10, 0, 3)))
    i = T.find_base_face(step)
    assert step.Faces[i].BoundBox.ZMax == pytest.approx(0)


def test_base_face_errors():
    with pytest.raises(TessellationError, match="no base face"):
        T.find_base_face(Part.makeSphere(30))
    with pytest.raises(TessellationError, match="empty"):
        T.find_base_face(Part.Shape())
    with pytest.raises(TessellationError, match="no solid"):
        T.find_base_face(Part.makePlane(10, 10))
    # Part.Compound, not Part.makeCompound: the latter segfaults in FreeCAD 1.0 (objects/trace.py)
    two = Part.Compound([Part.makeBox(1, 1, 1), Part.makeBox(1, 1, 1, V(5, 0, 0))])
    with pytest.raises(TessellationError, match="2 solids"):
        T.find_base_face(two)
    with pytest.raises(TessellationError, match="draw direction"):
        T.find_base_face(Part.makeBox(1, 1, 1), (0, 0, 0))
    box = Part.makeBox(10, 10, 10)
    top = [i for i, f in enumerate(box.Faces) if f.BoundBox.ZMin > 9][0]
    with pytest.raises(TessellationError, match="does not face against"):
        T.tessellate_mold(box, base_face=top)
    with pytest.raises(TessellationError, match="out of range"):
        T.tessellate_mold(box, base_face=6)
    with pytest.raises(TessellationError, match="not planar"):
        T.tessellate_mold(hemisphere(), base_face=0)
    # A down-facing face that is not the lowest: the mold would poke through the sheet.
    step = Part.makeBox(10, 10, 10).fuse(Part.makeBox(10, 10, 5, V(10, 0, 3)))
    high = [i for i, f in enumerate(step.Faces)
            if abs(f.BoundBox.ZMin - 3) < 1e-9 and abs(f.BoundBox.ZMax - 3) < 1e-9][0]
    with pytest.raises(TessellationError, match="below the plane"):
        T.tessellate_mold(step, base_face=high)


# ---------------------------------------------------------------------------- undercuts

def test_undercuts_mushroom_found_hemisphere_clean():
    m = mushroom()
    und = T.detect_undercuts(m, Z, T.find_base_face(m))
    assert len(und) == 1
    u = und[0]
    f = m.Faces[u["face"]]
    assert isinstance(f.Surface, Part.Plane)
    assert f.BoundBox.ZMin == pytest.approx(30) and f.BoundBox.ZMax == pytest.approx(30)
    assert u["normal_dot"] == pytest.approx(-1.0)
    assert u["area_mm2"] == pytest.approx(math.pi * (40 ** 2 - 20 ** 2))
    x, y, z = u["point"]
    assert z == pytest.approx(30) and 20 <= math.hypot(x, y) <= 40
    with pytest.raises(TessellationError, match=r"undercut at \(.*30\.00\) mm: Face%d"
                       % (u["face"] + 1)):
        T.tessellate_mold(m, mesh_size=4)
    for mold in (hemisphere(), Part.makeCone(40, 10, 30), frustum(), half_cylinder(),
                 Part.makeCylinder(20, 30), dome_box()):
        assert T.detect_undercuts(mold, Z, T.find_base_face(mold)) == []


def test_undercut_sampled_over_face_not_only_centre():
    # A lying cylinder (R20, axis at z = 20) on a 40 wide block 10 high: the cylinder face bulges
    # beyond the block's top edge below its axis; its parameter-centre normal points up.
    mold = Part.makeBox(40, 100, 10, V(-20, -50, 0)).fuse(
        Part.makeCylinder(20, 100, V(0, -50, 20), V(0, 1, 0))).removeSplitter()
    und = T.detect_undercuts(mold, Z, T.find_base_face(mold))
    assert len(und) == 1
    u = und[0]
    f = mold.Faces[u["face"]]
    assert isinstance(f.Surface, Part.Cylinder)
    u0, u1, v0, v1 = f.ParameterRange
    assert f.normalAt((u0 + u1) / 2, (v0 + v1) / 2).z > 0.9
    # Lowest normal at the seam with the block (z = 10, |x| = sqrt(20^2 - 10^2)): n.z = -1/2.
    assert u["normal_dot"] == pytest.approx(-0.5, abs=1e-3)
    assert u["point"][2] == pytest.approx(10, abs=0.05)
    assert abs(u["point"][0]) == pytest.approx(math.sqrt(300), abs=0.05)
    # Down-facing part: z in (10, 20) on both sides: 2 * (R pi/6) * 100.
    assert u["area_mm2"] == pytest.approx(2 * 20 * math.pi / 6 * 100, rel=0.1)
    fs = T.tessellate_mold(mold, mesh_size=5, allow_undercuts=True)
    assert [x["face"] for x in fs.undercuts] == [u["face"]]


def test_vertical_walls_and_hollow_underside_are_not_undercuts():
    # A hollow dome (cavity opened from the base): the cavity faces down but the sheet never
    # reaches it, so it is neither an undercut nor part of S.
    hollow = hemisphere(50).cut(hemisphere(45))
    assert T.detect_undercuts(hollow, Z, T.find_base_face(hollow)) == []
    fs = T.tessellate_mold(hollow, mesh_size=5, margin=20)
    loop = check_surface(fs, 140 ** 2 - math.pi * 2500 + 2 * math.pi * 2500)
    check_frame_loop(fs, loop)


# ---------------------------------------------------------------------------- sheet frame

def test_sheet_frame_margin_and_sheet():
    h = hemisphere()
    b = T.find_base_face(h)
    assert T.sheet_frame(h, b, Z, margin=20) == pytest.approx((-70, 70, -70, 70), abs=1e-9)
    assert T.sheet_frame(h, b, Z, sheet=(200, 150)) == pytest.approx((-100, 100, -75, 75),
                                                                   abs=1e-9)
    moved = half_cylinder()
    moved.translate(V(10, 5, 0))
    b = T.find_base_face(moved)
    # Footprint x in [-20, 40], y in [-45, 55].
    assert T.sheet_frame(moved, b, Z, margin=10) == pytest.approx((-30, 50, -55, 65), abs=1e-9)
    # sheet wins over margin.
    assert T.sheet_frame(moved, b, Z, margin=10, sheet=(100, 120)) == pytest.approx(
        (-40, 60, -55, 65), abs=1e-9)
    assert T.sheet_frame(moved, b, Z, sheet=(100, 110)) == pytest.approx((-40, 60, -50, 60),
                                                                       abs=1e-9)


def test_sheet_frame_errors():
    h = hemisphere()
    b = T.find_base_face(h)
    with pytest.raises(TessellationError, match="not larger than the mold's footprint"):
        T.sheet_frame(h, b, Z, sheet=(90, 200))
    with pytest.raises(TessellationError, match="not larger than the mold's footprint"):
        T.tessellate_mold(h, sheet=(100, 100))
    with pytest.raises(TessellationError, match="margin must be > 0"):
        T.sheet_frame(h, b, Z, margin=0)
    with pytest.raises(TessellationError, match="margin must be > 0"):
        T.sheet_frame(h, b, Z, margin=float("nan"))
    with pytest.raises(TessellationError, match="give a margin"):
        T.sheet_frame(h, b, Z)
    with pytest.raises(TessellationError, match="sheet must be"):
        T.sheet_frame(h, b, Z, sheet=200)
    with pytest.raises(TessellationError, match="does not enclose"):
        T.build_formed_shell(h, Z, b, frame=(-40, 40, -100, 100))


# ---------------------------------------------------------------------------- formed surfaces

def test_hemisphere_on_sheet_clamped():
    fs = T.tessellate_mold(hemisphere(), mesh_size=4.0, sheet=(200, 200), adaptive=False)
    assert fs.frame == pytest.approx((-100, 100, -100, 100))
    assert fs.boundary == "clamped" and fs.undercuts == []
    loop = check_surface(fs, 200 ** 2 - math.pi * 2500 + 2 * math.pi * 2500)
    check_frame_loop(fs, loop)
    V_, F_ = fs.vertices, fs.faces
    # Normals toward +Z on the skirt and outward on the dome (independent of the mean test).
    c = V_[F_].mean(axis=1)
    nrm = np.cross(V_[F_[:, 1]] - V_[F_[:, 0]], V_[F_[:, 2]] - V_[F_[:, 0]])
    skirt = c[:, 2] < 1e-9
    assert np.all(nrm[skirt, 2] > 0)
    dome = ~skirt
    assert np.all(np.einsum("ij,ij->i", nrm[dome], c[dome]) > 0)
    # Seam welded: vertices on the rim circle are shared by skirt and dome triangles.
    rim = np.flatnonzero((np.abs(np.hypot(V_[:, 0], V_[:, 1]) - 50) < 1e-6) & (np.abs(V_[:, 2]) < 1e-9))
    assert len(rim) > 50
    in_skirt = np.isin(rim, F_[skirt]) & np.isin(rim, F_[dome])
    assert np.all(in_skirt)
    # Edge lengths near the target.
    e = np.linalg.norm(V_[F_[:, 0]] - V_[F_[:, 1]], axis=1)
    assert 0.7 * 4 < np.median(e) < 1.3 * 4


def test_dome_box_clamped():
    fs = T.tessellate_mold(dome_box(), mesh_size=4.0, margin=20)
    assert fs.frame == pytest.approx((-80, 80, -80, 80))
    exact = (160 ** 2 - 120 ** 2) + 4 * 120 * 20 + (120 ** 2 - math.pi * 1600) + 2 * math.pi * 1600
    loop = check_surface(fs, exact)
    check_frame_loop(fs, loop)


def test_half_cylinder_clamped_and_free():
    r, L = 30.0, 100.0
    fs = T.tessellate_mold(half_cylinder(r, L), mesh_size=4.0, margin=15)
    exact = (2 * r + 30) * (L + 30) - 2 * r * L + math.pi * r * L + math.pi * r * r
    loop = check_surface(fs, exact)
    check_frame_loop(fs, loop)
    free = T.tessellate_mold(half_cylinder(r, L), mesh_size=4.0, boundary="free")
    assert free.frame is None
    loop = check_surface(free, math.pi * r * L + math.pi * r * r)
    # Free boundary: the loop is the rectangle footprint 2r x L in the base plane.
    B = free.vertices[loop]
    assert np.allclose(B[:, 2], 0, atol=1e-9)
    assert np.all(np.isclose(np.abs(B[:, 0]), r) | np.isclose(np.abs(B[:, 1]), L / 2))


def test_cone_clamped():
    r1, r2, hgt = 40.0, 10.0, 30.0
    fs = T.tessellate_mold(Part.makeCone(r1, r2, hgt), mesh_size=4.0, margin=10)
    slant = math.hypot(hgt, r1 - r2)
    exact = 100 ** 2 - math.pi * r1 ** 2 + math.pi * (r1 + r2) * slant + math.pi * r2 ** 2
    loop = check_surface(fs, exact)
    check_frame_loop(fs, loop)


def test_frustum_clamped():
    a, b, hgt = 40.0, 20.0, 30.0
    fs = T.tessellate_mold(frustum(a, b, hgt), mesh_size=4.0, sheet=(120, 100))
    assert fs.frame == pytest.approx((-60, 60, -50, 50))
    slant = math.hypot(hgt, a - b)
    exact = 120 * 100 - (2 * a) ** 2 + 4 * (2 * a + 2 * b) / 2 * slant + (2 * b) ** 2
    loop = check_surface(fs, exact)
    check_frame_loop(fs, loop)


def test_hemisphere_free():
    fs = T.tessellate_mold(hemisphere(), mesh_size=4.0, boundary="free")
    loop = check_surface(fs, 2 * math.pi * 2500)
    B = fs.vertices[loop]
    assert np.allclose(np.hypot(B[:, 0], B[:, 1]), 50, atol=1e-6)
    assert np.allclose(B[:, 2], 0, atol=1e-9)


def test_through_hole_clamped_ok_free_rejected():
    ring = Part.makeBox(100, 100, 20, V(-50, -50, 0)).cut(Part.makeCylinder(20, 20))
    fs = T.tessellate_mold(ring, mesh_size=4.0, margin=10)
    # The sheet drapes into the hole down to the table: skirt + top + walls + hole wall + disk.
    exact = (120 ** 2 - 100 ** 2) + (100 ** 2 - math.pi * 400) + 4 * 100 * 20 \
        + 2 * math.pi * 20 * 20 + math.pi * 400
    loop = check_surface(fs, exact)
    check_frame_loop(fs, loop)
    with pytest.raises(TessellationError, match="2 boundary loops"):
        T.tessellate_mold(ring, mesh_size=4.0, boundary="free")


def test_other_draw_direction():
    # Hemisphere pointing along +X, drawn along +X: same surface, sheet coords from frame_basis.
    from ImoldWorkbench.Solver.mesh import frame_basis
    d = (1.0, 0.0, 0.0)
    mold = Part.makeSphere(50, V(0, 0, 0), V(1, 0, 0), 0, 90, 360)
    fs = T.tessellate_mold(mold, mesh_size=5.0, margin=20, draw_direction=d)
    assert fs.frame == pytest.approx((-70, 70, -70, 70), abs=1e-9)
    loop = check_surface(fs, 140 ** 2 - math.pi * 2500 + 2 * math.pi * 2500, d=d)
    e1, e2, _ = frame_basis(d)
    B = fs.vertices[loop]
    uv = np.column_stack([B @ e1, B @ e2])
    assert np.all(np.isclose(np.abs(uv[:, 0]), 70) | np.isclose(np.abs(uv[:, 1]), 70))
    assert np.allclose(B[:, 0], 0, atol=1e-9)


def test_step_round_trip(tmp_path):
    mold = dome_box()
    path = str(tmp_path / "mold.step")
    mold.exportStep(path)
    before = os.path.getmtime(path)
    imported = Part.read(path)
    assert imported.Solids
    a = T.tessellate_mold(mold, mesh_size=5.0, margin=20)
    b = T.tessellate_mold(imported, mesh_size=5.0, margin=20)
    assert b.frame == pytest.approx(a.frame, abs=1e-6)
    exact = (160 ** 2 - 120 ** 2) + 4 * 120 * 20 + (120 ** 2 - math.pi * 1600) + 2 * math.pi * 1600
    check_surface(b, exact)
    assert mesh_area(b.vertices, b.faces) == pytest.approx(mesh_area(a.vertices, a.faces), rel=1e-3)
    assert len(b.faces) == pytest.approx(len(a.faces), rel=0.03)
    assert os.path.getmtime(path) == before


# ---------------------------------------------------------------------------- mesh_shell

def test_mesh_shell_quality_and_size():
    shell = T.build_formed_shell(hemisphere(), Z, 1, frame=(-100, 100, -100, 100))
    assert len(shell.Faces) == 2
    assert shell.Area == pytest.approx(200 ** 2 + math.pi * 2500, rel=1e-9)
    V3, F3, s3 = T.mesh_shell(shell, 3.0)
    V6, F6, s6 = T.mesh_shell(shell, 6.0)
    # Triangle count scales as 1/h^2 (uniform sizing): 4x within 15%.
    assert len(F3) / len(F6) == pytest.approx(4.0, rel=0.15)
    for Vx, Fx, s in ((V3, F3, s3), (V6, F6, s6)):
        assert s["components"] == 1 and s["boundary_loops"] == 1 and s["euler"] == 1
        assert s["min_angle_p1_deg"] >= 20.0
        assert s["frac_min_angle_ge_20"] >= 0.99
        assert s["mesh_seconds"] > 0
    # Finer mesh -> closer to the exact area.
    exact = 200 ** 2 + math.pi * 2500
    assert abs(s3["area_mm2"] - exact) < abs(s6["area_mm2"] - exact)


def test_mesh_shell_errors():
    shell = T.build_formed_shell(hemisphere(), Z, 1, frame=(-100, 100, -100, 100))
    for bad in (0, -1, float("nan"), "x"):
        with pytest.raises(TessellationError, match="mesh size"):
            T.mesh_shell(shell, bad)
    with pytest.raises(TessellationError, match="would give about"):
        T.mesh_shell(shell, 0.01)
    with pytest.raises(TessellationError, match="no faces"):
        T.mesh_shell(Part.Shape(), 2.0)
    with pytest.raises(TessellationError, match="boundary must be"):
        T.tessellate_mold(hemisphere(), boundary="loose")


def test_gmsh_session_and_signals_left_as_found():
    # gmsh's module import and session both reset SIGINT; mesh_shell must hand it back.
    before = signal.getsignal(signal.SIGINT)
    shell = T.build_formed_shell(hemisphere(), Z, 1, frame=(-60, 60, -60, 60))
    T.mesh_shell(shell, 8.0)
    assert signal.getsignal(signal.SIGINT) is before
    import gmsh
    # A caller's own gmsh session survives: its model, current model and options are kept.
    gmsh.initialize(readConfigFiles=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add("callers_model")
        gmsh.option.setNumber("Mesh.MeshSizeMax", 123.0)
        _, F_, s = T.mesh_shell(shell, 8.0)
        assert s["components"] == 1 and len(F_) > 100
        assert gmsh.model.getCurrent() == "callers_model"
        assert "callers_model" in gmsh.model.list()
        assert "imold_formed_shell" not in gmsh.model.list()
        assert gmsh.option.getNumber("Mesh.MeshSizeMax") == 123.0
    finally:
        gmsh.finalize()
    # And a fresh session still works after the caller finalised.
    _, F2, _ = T.mesh_shell(shell, 8.0)
    assert len(F2) > 100


def test_orientation_repaired_whole_surfaces_and_single_triangles():
    # gmsh already winds these shells consistently, so repair is exercised on damaged copies.
    fs = T.tessellate_mold(hemisphere(), mesh_size=6.0, sheet=(160, 160))
    V_, F_ = fs.vertices, fs.faces
    skirt = V_[F_][:, :, 2].max(axis=1) < 1e-9
    ent = np.where(skirt, 1, 2)
    up = np.array(Z)

    def consistent_up(G):
        he = np.concatenate([G[:, [0, 1]], G[:, [1, 2]], G[:, [2, 0]]])
        nrm = np.cross(V_[G[:, 1]] - V_[G[:, 0]], V_[G[:, 2]] - V_[G[:, 0]])
        return len(np.unique(he, axis=0)) == len(he) and nrm.sum(axis=0) @ up > 0

    assert consistent_up(F_)
    whole = F_.copy()
    whole[skirt] = whole[skirt][:, ::-1]          # one gmsh surface wound the other way
    assert not consistent_up(whole)
    assert consistent_up(orient_mesh(V_, whole, ent, up))
    assert consistent_up(orient_mesh(V_, F_[:, ::-1].copy(), ent, up))   # everything upside down
    rng = np.random.default_rng(1)
    single = F_.copy()
    pick = rng.random(len(F_)) < 0.3               # scattered flips: flood-fill fallback
    single[pick] = single[pick][:, ::-1]
    fixed = orient_mesh(V_, single, ent, up)
    assert consistent_up(fixed)
    # Same triangles as before (only the winding changed).
    assert np.array_equal(np.sort(fixed, axis=1), np.sort(F_, axis=1))


def test_mesh_shell_from_worker_threads():
    import threading
    shell = T.build_formed_shell(hemisphere(), Z, 1, frame=(-60, 60, -60, 60))
    _, F0, _ = T.mesh_shell(shell, 8.0)          # main thread first (imports gmsh)
    before = signal.getsignal(signal.SIGINT)
    results, errors = [], []

    def work():
        try:
            results.append(T.mesh_shell(shell, 8.0)[1])
        except Exception as exc:  # reported below
            errors.append(exc)
    threads = [threading.Thread(target=work) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(60)
    assert errors == []
    assert len(results) == 2 and all(len(F) == len(F0) for F in results)
    assert signal.getsignal(signal.SIGINT) is before


def test_bad_frame_argument():
    h = hemisphere()
    with pytest.raises(TessellationError, match=r"frame must be \(umin, umax, vmin, vmax\)"):
        T.build_formed_shell(h, Z, 1, frame=(0, 1))


def test_delaunay_algorithm_option():
    shell = T.build_formed_shell(hemisphere(), Z, 1, frame=(-70, 70, -70, 70))
    _, F5, s5 = T.mesh_shell(shell, 6.0, algorithm=5)
    assert s5["gmsh_algorithm"] == 5 and s5["components"] == 1 and s5["euler"] == 1
    assert s5["frac_min_angle_ge_20"] >= 0.99
    with pytest.raises(TessellationError, match="algorithm must be 5"):
        T.mesh_shell(shell, 6.0, algorithm=1)
