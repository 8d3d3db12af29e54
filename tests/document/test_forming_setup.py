"""FreeCAD document integration: FormingSetup recompute, children, colours, save/reopen in a
fresh process, STEP round trip, bad input, failed recompute keeps the previous results.

Meshes are kept small (5-8 mm edges on a 200 mm sheet, about 1.5k-5k triangles).
"""

import colorsys
import json
import os

import numpy as np
import pytest

from conftest import TESTS, run_system_python

R = 50.0
MARGIN = 50.0          # hemisphere footprint 100 mm + 2 x 50 mm -> 200 x 200 mm frame
MESH = 5.0
MODULE_OUT = os.path.join(TESTS, "out", "test_forming_setup")


def _tri_areas(v, f):
    v = np.asarray(v, dtype=float)
    if v.shape[1] == 2:
        v = np.column_stack([v, np.zeros(len(v))])
    return 0.5 * np.linalg.norm(np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]), axis=1)


def _raw(obj):
    from ImoldWorkbench.app import fcmesh
    return fcmesh.arrays_from_feature(obj)


def _results(setup):
    names = ["Triangles", "Vertices", "Iterations", "Energy", "Converged", "MaxStretch",
             "MinStretch", "MaxArealStretch", "MinArealStretch", "MinThicknessRatio",
             "SolveStamp", "SolvedAlpha", "SolvedBoundary"]
    out = {n: getattr(setup, n) for n in names}
    out["SheetFrame"] = list(setup.SheetFrame)
    return out


@pytest.fixture(scope="module")
def solved(freecad):
    """Hemisphere R50 on a 200 x 200 mm sheet, mapped and saved to an FCStd."""
    import fc_molds
    from ImoldWorkbench import api
    os.makedirs(MODULE_OUT, exist_ok=True)
    doc = freecad.newDocument("fcdoc_solved")
    mold = fc_molds.add_mold(doc, fc_molds.hemisphere(R))
    # uniform: the tests below count the clamp frame's nodes
    setup = api.make_forming_setup(doc, mold, mesh_size=MESH, margin=MARGIN, adaptive_mesh=False)
    doc.recompute()
    path = os.path.join(MODULE_OUT, "hemisphere.FCStd")
    if os.path.exists(path):
        os.unlink(path)
    doc.saveAs(path)
    yield doc, setup, path
    freecad.closeDocument(doc.Name)


def test_recompute_writes_consistent_coloured_children(solved):
    from ImoldWorkbench.app import fcmesh
    doc, s, _ = solved
    assert s.State == ["Up-to-date"], s.getStatusString()
    assert s.StatusMessage.startswith("OK"), s.StatusMessage
    v, f = _raw(s.FormedMesh)
    uv3, f2 = _raw(s.SubstrateMesh)
    assert s.Triangles == len(f) == len(f2) > 1000
    assert s.Vertices == len(v) == len(uv3)
    assert np.array_equal(f, f2), "the two meshes must share connectivity"
    assert np.all(uv3[:, 2] == 0.0), "substrate points are stored as (u, v, 0)"
    uv = uv3[:, :2]

    # Clamped frame: 200 x 200 centred on the footprint; substrate area = frame area exactly,
    # frame-boundary vertices exactly at their flat positions.
    assert list(s.SheetFrame) == pytest.approx([-100.0, 100.0, -100.0, 100.0], abs=1e-9)
    a2 = _tri_areas(uv, f)
    a3 = _tri_areas(v, f)
    assert a2.sum() == pytest.approx(200.0 * 200.0, rel=1e-6)
    on_frame = (np.abs(np.abs(v[:, 0]) - 100.0) < 1e-4) | (np.abs(np.abs(v[:, 1]) - 100.0) < 1e-4)
    assert on_frame.sum() > 4 * 200 / MESH * 0.8
    assert np.abs(uv[on_frame] - v[on_frame, :2]).max() < 1e-9
    # Formed surface = hemisphere (2 pi R^2) + skirt (frame - pi R^2); chordal error < 0.5 %.
    assert a3.sum() == pytest.approx(40000.0 + np.pi * R * R, rel=5e-3)

    # Result properties agree with stretch computed independently as area ratio S / D.
    areal = a3 / a2
    assert s.MaxArealStretch == pytest.approx(areal.max(), rel=1e-6)
    assert s.MinArealStretch == pytest.approx(areal.min(), rel=1e-6)
    assert s.MinThicknessRatio == pytest.approx(1.0 / areal.max(), rel=1e-6)
    assert s.MinThickness.Value == pytest.approx(0.75 / areal.max(), rel=1e-6)
    assert s.MaxStretch >= np.sqrt(areal.max()) - 1e-9
    assert 1.5 < s.MaxArealStretch < 3.0 and s.Converged and s.FoldedTriangles == 0
    tp = np.array(tuple(s.ThinnestPoint))
    assert abs(np.linalg.norm(tp) - R) < 1.0, "thinnest spot lies on the dome"

    # Per-face colours: one per facet on both meshes, red at the most stretched face, blue at
    # the least, colour ramp ordered by stretch (red minus blue increases with stretch).
    for child in (s.FormedMesh, s.SubstrateMesh):
        assert "FaceColors" in child.PropertiesList
        assert len(child.FaceColors) == child.Mesh.CountFacets
    cols = fcmesh.face_colors(s.FormedMesh)
    assert np.allclose(cols, fcmesh.face_colors(s.SubstrateMesh))
    assert np.allclose(cols[np.argmax(areal)], (1, 0, 0), atol=1e-6)
    # blue is "unstretched" (areal 1) or the least stretched face if some shrink
    lo, hi = s.ColorRange
    assert lo == pytest.approx(min(1.0, areal.min())) and hi == pytest.approx(areal.max())
    t_min = (areal.min() - lo) / (hi - lo)
    assert np.allclose(cols[np.argmin(areal)], (0, 4 * t_min, 1), atol=1e-6)
    # hue runs from blue (240 deg) down to red (0 deg) as the stretch grows
    hue = np.array([colorsys.rgb_to_hsv(*c)[0] for c in cols]) * 360.0
    order = np.argsort(areal)
    assert np.all(np.diff(hue[order]) <= 1e-3)
    assert hue[order[0]] > 200.0 and hue[order[-1]] < 1e-3

    # Substrate shown flat beside the mold: the placement moves it, not its points.
    bb_s = s.SubstrateMesh.Mesh.BoundBox
    bb_f = s.FormedMesh.Mesh.BoundBox
    assert bb_s.XMin >= bb_f.XMax + 20.0 - 1e-6
    assert abs(bb_s.ZMin) < 1e-6 and abs(bb_s.ZMax) < 1e-6
    assert bb_s.YLength == pytest.approx(200.0, abs=1e-4)


def test_forming_map_from_document(solved):
    from ImoldWorkbench import api
    _, s, _ = solved
    fm = api.get_forming_map(s)
    assert fm is api.get_forming_map(s), "cached until the next solve"
    v, f = _raw(s.FormedMesh)
    assert np.array_equal(fm.faces, f) and np.array_equal(fm.vertices, v)
    # Frame corners are pinned: they map to themselves; the centre maps to the pole (symmetry).
    corners = np.array([[-100.0, -100.0], [100.0, -100.0], [100.0, 100.0], [-100.0, 100.0]])
    p = fm.to_3d(corners * (1 - 1e-9))
    assert np.allclose(p[:, :2], corners, atol=1e-5) and np.allclose(p[:, 2], 0.0, atol=1e-6)
    top = fm.to_3d(np.array([[0.0, 0.0]]))[0]
    assert np.hypot(top[0], top[1]) < 1.5 and top[2] > R - 0.5


def test_point_outside_substrate_maps_to_nan(solved):
    from ImoldWorkbench import api
    fm = api.get_forming_map(solved[1])
    p = fm.to_3d(np.array([[150.0, 0.0], [0.0, 0.0]]))
    assert np.isnan(p[0]).all() and np.isfinite(p[1]).all()
    assert np.isnan(fm.to_3d(np.array([[150.0, 0.0]]))).all()


def test_reopen_in_fresh_process_same_meshes_and_stretches(solved, out_dir):
    """Reopen the saved FCStd in FreeCAD's own Python (numpy 1.24) with solver and
    tessellation disabled: same meshes, same stretches, no re-solve."""
    from ImoldWorkbench import api
    _, s, path = solved
    dump = os.path.join(out_dir, "reopened.npz")
    code = r"""
import json, sys, numpy as np
import FreeCAD
import ImoldWorkbench.Solver.mapping as mapping, ImoldWorkbench.Solver as solver
import ImoldWorkbench.app.tessellation as tess
def forbidden(*a, **k):
    raise AssertionError("re-solve or re-tessellation on reopen")
mapping.solve_forming_map = solver.solve_forming_map = forbidden
tess.tessellate_mold = forbidden
from ImoldWorkbench import api
from ImoldWorkbench.app import fcmesh
doc = FreeCAD.openDocument(sys.argv[1])
s = doc.getObject("FormingSetup")
fm = api.get_forming_map(s)
doc.recompute()
v, f = fcmesh.arrays_from_feature(s.FormedMesh)
uv, f2 = fcmesh.arrays_from_feature(s.SubstrateMesh)
np.savez(sys.argv[2], v=v, f=f, uv=uv, f2=f2, st=fm.stretches(), areal=fm.areal_stretch(),
         fmv=fm.vertices, fmuv=fm.uv)
print(json.dumps({"state": s.State, "stamp": s.SolveStamp, "numpy": np.__version__,
                  "type": type(s.Proxy).__name__, "triangles": s.Triangles,
                  "max_areal": s.MaxArealStretch, "colors": len(s.FormedMesh.FaceColors),
                  "placement": list(s.SubstrateMesh.Placement.Base)}))
"""
    r = run_system_python(code, [path, dump])
    assert r.returncode == 0, r.stderr[-3000:]
    info = json.loads(r.stdout.strip().splitlines()[-1])
    assert info["type"] == "FormingSetup" and info["state"] == ["Up-to-date"]
    assert info["stamp"] == s.SolveStamp, "recompute after reopening must not re-solve"
    assert info["triangles"] == s.Triangles and info["colors"] == s.Triangles
    assert info["max_areal"] == s.MaxArealStretch
    assert info["placement"] == pytest.approx(list(s.SubstrateMesh.Placement.Base), abs=1e-9)

    d = np.load(dump)
    v, f = _raw(s.FormedMesh)
    uv, _ = _raw(s.SubstrateMesh)
    assert np.array_equal(d["v"], v) and np.array_equal(d["f"], f) and np.array_equal(d["f2"], f)
    assert np.array_equal(d["uv"], uv)
    fm = api.get_forming_map(s)
    assert np.array_equal(d["fmv"], fm.vertices) and np.array_equal(d["fmuv"], fm.uv)
    assert np.allclose(d["st"], fm.stretches(), rtol=1e-10, atol=0)
    assert np.allclose(d["areal"], fm.areal_stretch(), rtol=1e-10, atol=0)


def test_step_round_trip_gives_the_same_result(solved, freecad, out_dir):
    import Part
    import fc_molds
    from ImoldWorkbench import api
    _, s, _ = solved
    step = os.path.join(out_dir, "hemisphere.step")
    fc_molds.hemisphere(R).exportStep(step)
    shape = Part.Shape()
    shape.read(step)
    doc = freecad.newDocument("fcdoc_step")
    try:
        mold = fc_molds.add_mold(doc, shape.Solids[0], "StepMold")
        s2 = api.make_forming_setup(doc, mold, mesh_size=MESH, margin=MARGIN,
                                    adaptive_mesh=False)      # as the fixture's
        doc.recompute()
        assert s2.State == ["Up-to-date"], s2.getStatusString()
        a, b = _results(s), _results(s2)
        assert list(s2.SheetFrame) == pytest.approx(list(s.SheetFrame), abs=1e-6)
        assert abs(s2.Triangles - s.Triangles) <= 0.01 * s.Triangles
        for key in ("MaxStretch", "MinStretch", "MaxArealStretch", "MinArealStretch",
                    "MinThicknessRatio"):
            assert b[key] == pytest.approx(a[key], rel=2e-3), key
        fa, fb = api.get_forming_map(s), api.get_forming_map(s2)
        for m in (fa, fb):
            m.mean_areal = float((m.areal_stretch() * _tri_areas(m.uv, m.faces)).sum()
                                 / _tri_areas(m.uv, m.faces).sum())
        assert fb.mean_areal == pytest.approx(fa.mean_areal, rel=1e-4)
        # Same map point for point: substrate grid points land at the same 3D places
        # (measured: max 0.013 mm, mean 5e-5 mm; gmsh meshes the re-imported faces slightly
        # differently in one region) and see the same areal stretch.
        g = np.linspace(-95.0, 95.0, 39)
        pts = np.array([(x, y) for x in g for y in g])
        d3 = np.linalg.norm(fa.to_3d(pts) - fb.to_3d(pts), axis=1)
        assert d3.max() < 0.1 and d3.mean() < 1e-3
        ta, tb = fa.locate_2d(pts)[0], fb.locate_2d(pts)[0]
        assert (ta >= 0).all() and (tb >= 0).all()
        da = np.abs(fa.areal_stretch()[ta] - fb.areal_stretch()[tb])
        assert da.mean() < 1e-3
    finally:
        freecad.closeDocument(doc.Name)


def test_rotated_mold_with_rotated_draw_direction_maps_the_same(fc_doc, freecad):
    """The same hemisphere turned to face +X with DrawDirection +X: same map; the substrate
    lies flat in the base plane (x = 0) beside the mold."""
    import fc_molds
    from ImoldWorkbench import api
    h = fc_molds.hemisphere(R)
    hx = h.copy()
    hx.rotate(freecad.Vector(0, 0, 0), freecad.Vector(0, 1, 0), 90)
    # uniform meshes: only they are exactly the same under a rigid motion
    sz = api.make_forming_setup(fc_doc, fc_molds.add_mold(fc_doc, h, "Z"), mesh_size=6,
                                adaptive_mesh=False, margin=30, name="SZ")
    sx = api.make_forming_setup(fc_doc, fc_molds.add_mold(fc_doc, hx, "X"), mesh_size=6,
                                adaptive_mesh=False, margin=30, draw_direction=(1, 0, 0),
                                name="SX")
    fc_doc.recompute()
    assert sz.State == sx.State == ["Up-to-date"]
    assert sx.Triangles == sz.Triangles
    for key in ("MaxArealStretch", "MinArealStretch", "MaxStretch", "MinThicknessRatio"):
        assert getattr(sx, key) == pytest.approx(getattr(sz, key), rel=1e-5), key
    bb = sx.SubstrateMesh.Mesh.BoundBox
    assert abs(bb.XMin) < 1e-6 and abs(bb.XMax) < 1e-6, "flat in the base plane x = 0"
    assert bb.YMin >= sx.FormedMesh.Mesh.BoundBox.YMax + 20.0 - 1e-6, "beside the mold"
    assert bb.YLength == pytest.approx(160.0, abs=1e-4) and bb.ZLength == pytest.approx(160.0, abs=1e-4)


def test_mold_inside_a_placed_part_maps_in_world_coordinates(fc_doc, freecad):
    """An App::Part's placement moves the formed surface and the substrate frame with it."""
    import fc_molds
    from ImoldWorkbench import api
    free_mold = fc_molds.add_mold(fc_doc, fc_molds.hemisphere(R), "Loose")
    inner = fc_molds.add_mold(fc_doc, fc_molds.hemisphere(R), "Inner")
    part = fc_doc.addObject("App::Part", "Assembly")
    part.addObject(inner)
    shift = freecad.Vector(40.0, -25.0, 7.5)
    part.Placement = freecad.Placement(shift, freecad.Rotation())
    s0 = api.make_forming_setup(fc_doc, free_mold, mesh_size=6, adaptive_mesh=False, margin=30,
                                name="Root")
    s1 = api.make_forming_setup(fc_doc, inner, mesh_size=6, adaptive_mesh=False, margin=30,
                                name="InPart")
    fc_doc.recompute()
    assert s0.State == s1.State == ["Up-to-date"]
    v0, f0 = _raw(s0.FormedMesh)
    v1, f1 = _raw(s1.FormedMesh)
    assert len(f1) == len(f0)
    assert v1.min(axis=0) == pytest.approx(v0.min(axis=0) + np.array(shift), abs=1e-6)
    assert v1.max(axis=0) == pytest.approx(v0.max(axis=0) + np.array(shift), abs=1e-6)
    f0 = list(s0.SheetFrame)
    assert list(s1.SheetFrame) == pytest.approx([f0[0] + 40.0, f0[1] + 40.0, f0[2] - 25.0,
                                                 f0[3] - 25.0], abs=1e-6)
    assert s1.MaxArealStretch == pytest.approx(s0.MaxArealStretch, rel=1e-6)
    # moving the container marks the setup for recompute, and the map follows
    assert [c.Name for c in s1.MoldContainers] == ["Assembly"]
    part.Placement = freecad.Placement(freecad.Vector(-10.0, 5.0, 0.0), freecad.Rotation())
    fc_doc.recompute()
    v2, _ = _raw(s1.FormedMesh)
    assert v2.min(axis=0) == pytest.approx(v0.min(axis=0) + np.array([-10.0, 5.0, 0.0]),
                                           abs=1e-6)


def test_free_boundary_and_sheet_size_modes(fc_doc):
    import fc_molds
    from ImoldWorkbench import api
    mold = fc_molds.add_mold(fc_doc, fc_molds.hemisphere(R))
    sf = api.make_forming_setup(fc_doc, mold, mesh_size=6, boundary="free", name="Free")
    ss = api.make_forming_setup(fc_doc, mold, mesh_size=6, sheet_width=180, sheet_height=160,
                                name="Sheet")
    fc_doc.recompute()
    assert sf.State == ss.State == ["Up-to-date"]
    # free: only the dome (2 pi R^2), no skirt; a dome cannot flatten without stretch
    v, f = _raw(sf.FormedMesh)
    uv, _ = _raw(sf.SubstrateMesh)
    assert _tri_areas(v, f).sum() == pytest.approx(2 * np.pi * R * R, rel=5e-3)
    assert v[:, 2].min() == pytest.approx(0.0, abs=1e-6) and sf.SolvedBoundary == "free"
    assert sf.MaxArealStretch > 1.1 and sf.Converged
    # sheet size: frame 180 x 160 centred on the footprint
    assert ss.FrameMode == "SheetSize"
    assert list(ss.SheetFrame) == pytest.approx([-90.0, 90.0, -80.0, 80.0], abs=1e-9)
    uv, f = _raw(ss.SubstrateMesh)
    assert _tri_areas(uv, f).sum() == pytest.approx(180.0 * 160.0, rel=1e-6)


def _signature(doc):
    return [(o.Name, o.TypeId, o.Label, sorted(o.PropertiesList)) for o in doc.Objects]


@pytest.mark.parametrize("props, error, words", [
    ({"alpha": 1.5}, ValueError, ["Alpha", "[0, 1]"]),
    ({"Alpha": -0.1}, ValueError, ["Alpha"]),
    ({"alfa": 0.3}, TypeError, ["alfa", "unknown"]),
    ({"mesh_size": 0.0}, ValueError, ["MeshSize"]),
    ({"boundary": "loose"}, ValueError, ["Boundary"]),
    ({"frame_mode": "SheetSize"}, ValueError, ["SheetWidth"]),
    ({"draw_direction": (0, 0, 0)}, ValueError, ["DrawDirection"]),
    ({"base_face": 7}, ValueError, ["BaseFace", "2 faces"]),
    ({"max_iterations": 2.5}, ValueError, ["MaxIterations"]),
])
def test_bad_properties_raise_and_leave_document_unchanged(fc_doc, props, error, words):
    import fc_molds
    from ImoldWorkbench import api
    mold = fc_molds.add_mold(fc_doc, fc_molds.hemisphere(R))
    before = _signature(fc_doc)
    brep = mold.Shape.exportBrepToString()
    with pytest.raises(error) as exc:
        api.make_forming_setup(fc_doc, mold, **props)
    for w in words:
        assert w in str(exc.value), str(exc.value)
    assert _signature(fc_doc) == before
    assert mold.Shape.exportBrepToString() == brep


def test_mold_without_solid_is_refused(fc_doc):
    import fc_molds
    from ImoldWorkbench import api
    face = fc_molds.add_mold(fc_doc, fc_molds.hemisphere(R).Faces[0], "JustAFace")
    before = _signature(fc_doc)
    with pytest.raises(ValueError, match="no solid"):
        api.make_forming_setup(fc_doc, face)
    assert _signature(fc_doc) == before


def test_undercut_mold_fails_with_location_and_no_results(fc_doc):
    import fc_molds
    from ImoldWorkbench import api
    mold = fc_molds.add_mold(fc_doc, fc_molds.mushroom())
    s = api.make_forming_setup(fc_doc, mold, mesh_size=8.0)
    fc_doc.recompute()
    assert "Invalid" in s.State
    msg = s.getStatusString()
    assert "undercut" in msg and "mm" in msg, msg
    assert s.StatusMessage.startswith("ERROR: ") and "undercut" in s.StatusMessage
    assert s.FormedMesh.Mesh.CountFacets == 0 and s.SubstrateMesh.Mesh.CountFacets == 0
    with pytest.raises(ValueError, match="no results"):
        api.get_forming_map(s)


def test_failed_recompute_keeps_previous_results(fc_doc):
    import fc_molds
    from ImoldWorkbench import api
    good = fc_molds.add_mold(fc_doc, fc_molds.hemisphere(R), "Good")
    bad = fc_molds.add_mold(fc_doc, fc_molds.mushroom(), "Undercut")
    s = api.make_forming_setup(fc_doc, good, mesh_size=8.0, margin=30.0)
    fc_doc.recompute()
    assert s.State == ["Up-to-date"], s.getStatusString()
    ref = _results(s)
    ref_f, ref_s = _raw(s.FormedMesh), _raw(s.SubstrateMesh)
    ref_cols = list(s.FormedMesh.FaceColors)
    ref_pl = s.SubstrateMesh.Placement.toMatrix().A
    ref_uv = api.get_forming_map(s).uv.copy()

    from ImoldWorkbench.objects.setup_errors import stale_colours

    def unchanged():
        """The previous results are kept, flagged stale and shown greyed."""
        assert _results(s) == ref
        for a, b in zip(_raw(s.FormedMesh) + _raw(s.SubstrateMesh), ref_f + ref_s):
            assert np.array_equal(a, b)
        assert s.ResultsStale and s.StatusMessage.startswith("ERROR: ")
        assert "last successful recompute (stale" in s.StatusMessage
        grey = stale_colours(np.array(ref_cols)[:, :3])
        assert np.allclose(np.array(s.FormedMesh.FaceColors)[:, :3], grey, atol=1e-6)
        assert s.SubstrateMesh.Placement.toMatrix().A == ref_pl
        assert np.array_equal(api.get_forming_map(s).uv, ref_uv)

    s.Alpha = 1.5
    fc_doc.recompute()
    assert "Invalid" in s.State and "Alpha" in s.getStatusString()
    unchanged()

    s.Alpha = 0.3
    s.Mold = bad
    fc_doc.recompute()
    assert "Invalid" in s.State and "undercut" in s.getStatusString()
    unchanged()

    s.Mold = good
    fc_doc.recompute()
    assert s.State == ["Up-to-date"]
    assert s.SolveStamp != ref["SolveStamp"] and s.SolvedAlpha == 0.3
    assert s.Triangles == ref["Triangles"]
    # recovered: no longer stale, coloured by stretch again (not grey)
    assert not s.ResultsStale and s.StatusMessage.startswith("OK")
    cols = np.array(s.FormedMesh.FaceColors)[:, :3]
    assert (cols.max(axis=1) - cols.min(axis=1)).max() > 0.5


def test_proxy_state_is_json_safe(solved):
    from ImoldWorkbench.viewproviders.view_forming_setup import ViewProviderFormingSetup
    _, s, _ = solved
    json.dumps(s.Proxy.__getstate__())
    json.dumps(s.Proxy.dumps())
    vp = ViewProviderFormingSetup.__new__(ViewProviderFormingSetup)
    json.dumps(vp.__getstate__())
    vp.Object = s
    assert vp.claimChildren()[:2] == [s.FormedMesh, s.SubstrateMesh]
    assert os.path.isfile(vp.getIcon())


def test_fcmesh_round_trip_keeps_order_through_save(fc_doc, out_dir, freecad):
    """Mesh.Mesh((points, facets)) keeps vertex and facet order, also through save/reopen;
    coordinates come back in float32 precision; the Placement is not applied to raw arrays."""
    from ImoldWorkbench.app import fcmesh
    rng = np.random.default_rng(1)
    n = 9
    x, y = np.meshgrid(np.arange(n) * 3.7, np.arange(n) * 2.9)
    v = np.column_stack([x.ravel(), y.ravel(), rng.normal(size=n * n)])
    quads = [(i * n + j, i * n + j + 1, (i + 1) * n + j, (i + 1) * n + j + 1)
             for i in range(n - 1) for j in range(n - 1)]
    f = np.array([t for a, b, c, d in quads for t in ((a, b, d), (a, d, c))])
    perm = rng.permutation(len(v))
    v, f = v[perm], np.argsort(perm)[f]
    f = f[rng.permutation(len(f))]
    obj = fc_doc.addObject("Mesh::Feature", "M")
    obj.Mesh = fcmesh.mesh_from_arrays(v, f)
    obj.Placement = freecad.Placement(freecad.Vector(500, 7, 3), freecad.Rotation(0, 0, 30))
    v1, f1 = fcmesh.arrays_from_feature(obj)
    assert np.array_equal(f1, f)
    assert np.abs(v1 - v).max() < 1e-5
    assert np.array_equal(v1, v.astype(np.float32).astype(float))
    path = os.path.join(out_dir, "order.FCStd")
    fc_doc.saveAs(path)
    doc2 = freecad.openDocument(path)
    try:
        v2, f2 = fcmesh.arrays_from_feature(doc2.getObject("M"))
        assert np.array_equal(v2, v1) and np.array_equal(f2, f)
    finally:
        freecad.closeDocument(doc2.Name)
    with pytest.raises(ValueError, match="NaN"):
        fcmesh.mesh_from_arrays(np.full((3, 3), np.nan), [[0, 1, 2]])
    with pytest.raises(ValueError, match="indices"):
        fcmesh.mesh_from_arrays(np.eye(3), [[0, 1, 3]])


def test_all_or_nothing_removes_what_a_failed_edit_added(fc_doc):
    """The make_* functions' transaction helper: a failure inside leaves the document as it was
    (console mode has no Undo, so the added objects must be removed explicitly)."""
    from ImoldWorkbench.app.doc_edit import all_or_nothing
    keep = fc_doc.addObject("App::FeaturePython", "Keep")
    names0 = [o.Name for o in fc_doc.Objects]
    with pytest.raises(RuntimeError, match="boom"):
        with all_or_nothing(fc_doc, "Failing edit"):
            fc_doc.addObject("App::FeaturePython", "Added1")
            fc_doc.addObject("Part::Feature", "Added2")
            raise RuntimeError("boom")
    assert [o.Name for o in fc_doc.Objects] == names0 and keep.Name == "Keep"
    assert not fc_doc.HasPendingTransaction
    with all_or_nothing(fc_doc, "Good edit"):
        fc_doc.addObject("App::FeaturePython", "Added3")
    assert fc_doc.getObject("Added3") is not None and not fc_doc.HasPendingTransaction
