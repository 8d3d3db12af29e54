"""Geometry below the mesh resolution is reported: a 1 um step on a box warns (tessellation,
FormingSetup status and results, CLI stderr and JSON), names where it is and marks its triangles
unreliable; ordinary molds (the demo mold, a plain hemisphere) do not warn."""

import json
import os
import re
import sys

import numpy as np
import pytest

from conftest import REPO

MESH = 2.0
STEP_Z = 20.0     # top of the box; the 1 um step's wall stands on the line x = 0 there


@pytest.fixture(scope="module")
def T(freecad):
    from ImoldWorkbench.app import tessellation
    return tessellation


def step_box(height=STEP_Z, step=0.001):
    """60 x 40 x height mm box with a 30 x 40 mm plate ``step`` mm thick on half its top."""
    import FreeCAD
    import Part
    box = Part.makeBox(60, 40, height, FreeCAD.Vector(-30, -20, 0))
    plate = Part.makeBox(30, 40, step, FreeCAD.Vector(0, -20, height))
    return box.fuse(plate).removeSplitter().Solids[0]


def _near_step(point, height=STEP_Z, tol=MESH):
    """Within tol of the step's wall (x = 0, z = height, |y| <= 20)."""
    x, y, z = point
    return abs(x) <= tol and abs(z - height) <= tol and abs(y) <= 20 + tol


def _min_angles(V, F):
    from ImoldWorkbench.app.gmsh_mesher import triangle_min_angles
    return triangle_min_angles(V, F)


def test_one_micron_step_warns_names_where_and_marks_its_triangles(T):
    surf = T.tessellate_mold(step_box(), mesh_size=MESH)
    warnings = surf.quality["warnings"]
    small = [w for w in warnings if w["kind"] == "small_feature"]
    assert small, warnings
    w = small[0]
    assert _near_step(w["point"]), w
    assert w["size_mm"] == pytest.approx(0.001, rel=1e-3)
    assert "below the mesh resolution" in w["message"] and "Face" in w["message"]
    x, y, z = (float(c) for c in re.search(r"at \(([-\d.]+), ([-\d.]+), ([-\d.]+)\) mm",
                                           w["message"]).groups())
    assert _near_step((x, y, z)), w["message"]
    mask = surf.unreliable
    assert mask.dtype == bool and mask.shape == (len(surf.faces),)
    assert surf.quality["unreliable_triangles"] == int(mask.sum()) > 0
    # The slivers on the step's wall (minimum angles of hundredths of a degree) are all marked,
    # and so is every triangle touching the wall; triangles two mesh sizes away are not.
    mn = _min_angles(surf.vertices, surf.faces)
    assert mn.min() < 0.1 and np.all(mask[mn < 20.0])
    C = surf.vertices[surf.faces].mean(axis=1)
    on_wall = (np.abs(C[:, 0]) < 1e-3) & (C[:, 2] > STEP_Z - 1e-6)
    assert on_wall.sum() > 0 and np.all(mask[on_wall])
    corners = surf.vertices[surf.faces]
    far = np.all((np.abs(corners[:, :, 0]) > 2 * MESH) | (corners[:, :, 2] < STEP_Z - 2 * MESH),
                 axis=1)
    assert not mask[far].any()
    assert all(_near_step(c, tol=2 * MESH) for c in C[mask])


def test_quality_bar_warning_names_the_worst_triangle(T):
    """A small box: the step's slivers are over 1 % of the triangles, under the quality bar."""
    import FreeCAD
    import Part
    box = Part.makeBox(10, 10, 5, FreeCAD.Vector(-5, -5, 0))
    plate = Part.makeBox(5, 10, 0.001, FreeCAD.Vector(0, -5, 5))
    surf = T.tessellate_mold(box.fuse(plate).removeSplitter().Solids[0], mesh_size=MESH,
                             margin=2.0)
    q = surf.quality
    assert q["frac_min_angle_ge_20"] < 0.99
    bar = [w for w in q["warnings"] if w["kind"] == "mesh_quality"]
    assert len(bar) == 1 and "below the bar" in bar[0]["message"]
    x, y, z = bar[0]["point"]
    assert abs(x) <= MESH and abs(z - 5.0) <= MESH
    assert bar[0]["triangles"] == int(np.sum(_min_angles(surf.vertices, surf.faces) < 20))


@pytest.mark.parametrize("case", ["demo", "hemisphere"])
def test_ordinary_molds_do_not_warn(T, case):
    import fc_molds
    if case == "demo":
        sys.path.insert(0, os.path.join(REPO, "demo"))
        try:
            import demo_mold
        finally:
            sys.path.pop(0)
        surf = T.tessellate_mold(demo_mold.mold_shape(), mesh_size=MESH, sheet=demo_mold.SHEET)
    else:
        surf = T.tessellate_mold(fc_molds.hemisphere(50.0), mesh_size=MESH, margin=20.0)
    assert surf.quality["warnings"] == []
    # gmsh 4.13 (FreeCAD 1.0) leaves one 18.3 deg triangle at the demo dome's pole, 4.8 none:
    # a rare sliver is marked, not warned about (the bar is 99 % >= 20 deg)
    mn = _min_angles(surf.vertices, surf.faces)
    assert surf.quality["unreliable_triangles"] == int(surf.unreliable.sum()) <= \
        max(1, len(surf.faces) // 1000)
    assert np.array_equal(surf.unreliable, mn < 20) and mn.min() > 15


def test_forming_setup_status_and_results(fc_doc):
    """A low box (2 mm): the thinnest triangle is one of the step's slivers, so the headline
    MinThicknessRatio says it is unreliable and the Reliable* results give the rest."""
    import fc_molds
    from ImoldWorkbench import api
    mold = fc_molds.add_mold(fc_doc, step_box(height=2.0))
    s = api.make_forming_setup(fc_doc, mold, mesh_size=MESH, margin=20.0, adaptive_mesh=False)
    fc_doc.recompute()
    assert s.SolveStamp and "Invalid" not in s.State
    assert s.StatusMessage.startswith("OK with warnings: mold feature below the mesh resolution")
    assert len(s.Warnings) == 1 and s.Warnings[0] in s.StatusMessage
    assert s.UnreliableTriangles == len(s.UnreliableFacets) > 0
    assert max(s.UnreliableFacets) < s.Triangles
    assert s.ThinnestUnreliable
    assert "unreliable triangle" in s.StatusMessage
    assert s.ReliableMinThicknessRatio > s.MinThicknessRatio
    assert s.ReliableMaxArealStretch < s.MaxArealStretch
    assert s.ReliableMinThicknessRatio == pytest.approx(1.0 / s.ReliableMaxArealStretch)
    # the marks travel with the stored mesh: the thinnest facet is among them
    from ImoldWorkbench.app import fcmesh
    V, F = fcmesh.arrays_from_feature(s.FormedMesh)
    thinnest = np.array(tuple(s.ThinnestPoint))
    k = int(np.argmin(np.linalg.norm(V[F].mean(axis=1) - thinnest, axis=1)))
    assert k in set(s.UnreliableFacets)
    assert _near_step(tuple(s.ThinnestPoint), height=2.0)
    r = api.setup_summary(s)["results"]
    assert r["Warnings"] == list(s.Warnings) and r["ThinnestUnreliable"] is True


def test_forming_setup_without_warnings(fc_doc):
    import fc_molds
    from ImoldWorkbench import api
    mold = fc_molds.add_mold(fc_doc, fc_molds.hemisphere(50.0))
    s = api.make_forming_setup(fc_doc, mold, mesh_size=5.0, margin=20.0, adaptive_mesh=False)
    fc_doc.recompute()
    assert s.StatusMessage.startswith("OK: ")
    assert list(s.Warnings) == [] and s.UnreliableTriangles == 0 and not s.ThinnestUnreliable
    assert s.ReliableMinThicknessRatio == s.MinThicknessRatio
    assert tuple(s.ReliableThinnestPoint) == tuple(s.ThinnestPoint)


def test_cli_prints_and_writes_the_warning(freecad, tmp_path, capsys):
    from ImoldWorkbench import cli
    step = str(tmp_path / "step_box.step")
    step_box().exportStep(step)
    out, js = str(tmp_path / "m.FCStd"), str(tmp_path / "m.json")
    assert cli.main(["map", step, "--out", out, "--json", js, "--mesh-size", str(MESH),
                     "--uniform-mesh"]) == 0
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.startswith("imold map: warning: ")]
    assert len(lines) == 1 and "below the mesh resolution at (" in lines[0], err
    summary = json.load(open(js))
    assert summary["warnings"] == [lines[0][len("imold map: warning: "):]]
    res = summary["results"]
    assert res["Warnings"] == summary["warnings"]
    assert res["UnreliableTriangles"] == len(res["UnreliableFacets"]) > 0
    assert res["StatusMessage"].startswith("OK with warnings")
    assert os.path.exists(out)


def test_cli_hemisphere_has_no_warnings(freecad, tmp_path, capsys):
    import fc_molds
    from ImoldWorkbench import cli
    step = str(tmp_path / "hemi.step")
    fc_molds.hemisphere(50.0).exportStep(step)
    js = str(tmp_path / "h.json")
    assert cli.main(["map", step, "--out", str(tmp_path / "h.FCStd"), "--json", js,
                     "--mesh-size", "5", "--uniform-mesh"]) == 0
    assert "warning" not in capsys.readouterr().err
    summary = json.load(open(js))
    assert summary["warnings"] == [] and summary["results"]["Warnings"] == []
