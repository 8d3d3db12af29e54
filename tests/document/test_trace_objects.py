"""FreeCAD integration of traces: substrate sketch, Trace objects, report sheet, check(), the
`check` CLI, the reverse direction, bad input; save and reopen in a fresh process.

Test mold: a 100 x 100 x 6 mm plateau with a boss (cylinder r 12, h 25) standing on it, 30 mm
margin, 4 mm mesh (about 4.5k triangles). The boss's vertical wall is the steepest place.
"""

import hashlib
import json
import os
import subprocess

import numpy as np
import pytest

from conftest import REPO, TESTS, VENV_PYTHON, run_system_python

MODULE_OUT = os.path.join(TESTS, "out", "test_trace_objects")
WALL = ((5.0, 0.0), (40.0, 0.0))          # across the boss wall (boss centre x = 25)
TOP = ((-45.0, -25.0), (-10.0, -25.0))    # the same 35 mm line moved onto the flat plateau


def _sha(path):
    with open(path, "rb") as fh:
        return hashlib.sha256(fh.read()).hexdigest()


@pytest.fixture(scope="module")
def design(freecad):
    import Part
    from ImoldWorkbench import api
    V = freecad.Vector
    os.makedirs(MODULE_OUT, exist_ok=True)
    doc = freecad.newDocument("traces_fc")
    base = Part.makeBox(100, 100, 6, V(-50, -50, 0))
    boss = Part.makeCylinder(12, 25, V(25, 0, 0))
    mold = doc.addObject("Part::Feature", "Mold")
    mold.Shape = base.fuse(boss).removeSplitter()
    setup = api.make_forming_setup(doc, mold, mesh_size=4.0, margin=30.0)
    doc.recompute()
    sk = api.make_substrate_sketch(setup)
    ia = sk.addGeometry(Part.LineSegment(V(*WALL[0], 0), V(*WALL[1], 0)), False)
    ib = sk.addGeometry(Part.LineSegment(V(*TOP[0], 0), V(*TOP[1], 0)), False)
    ic = api.sketch_polyline(sk, [[-40, 20], [-25, 30], [-10, 22], [0, 35]])
    assert ic == [ib + 1, ib + 2, ib + 3]
    doc.recompute()
    wall = api.make_trace(setup, sk, [ia], width=1.0, name="Wall")
    top = api.make_trace(setup, sk, [ib], width=1.0, name="Top")
    smooth = api.make_trace(setup, sk, ic, width=0.8, name="Smooth", Smoothing="FourPoint",
                            Levels=4)
    doc.recompute()
    path = os.path.join(MODULE_OUT, "design.FCStd")
    if os.path.exists(path):
        os.unlink(path)
    doc.saveAs(path)
    yield {"doc": doc, "setup": setup, "sketch": sk, "wall": wall, "top": top,
           "smooth": smooth, "path": path}
    freecad.closeDocument(doc.Name)


def _sheet_rows(sheet):
    rows = []
    r = 1
    while sheet.getContents("A%d" % r):
        rows.append([sheet.get("%s%d" % (c, r)) if sheet.getContents("%s%d" % (c, r)) else ""
                     for c in "ABCDEFGHIJKL"])
        r += 1
    return rows


def test_wall_fails_top_passes_with_independent_numbers(design):
    from ImoldWorkbench import api
    wall, top = design["wall"], design["top"]
    fm = api.get_forming_map(design["setup"])
    for t, line in ((wall, WALL), (top, TOP)):
        assert t.State == ["Up-to-date"], t.getStatusString()
        # Independent: dense samples of the 2D line through the lead's locator.
        s = np.linspace(0.0, 1.0, 20001)[:, None]
        p2 = np.array(line[0]) * (1 - s) + np.array(line[1]) * s
        p3 = fm.to_3d(p2)
        seg = np.linalg.norm(np.diff(p3, axis=0), axis=1)
        assert abs(t.Length3D.Value - seg.sum()) / seg.sum() < 1e-3
        assert abs(t.Length2D.Value - 35.0) < 1e-9
        # Window strain over 1 mm (= 571.4 samples of 35/20000 mm): running sums.
        k = int(round(1.0 / (35.0 / 20000)))
        c = np.r_[0.0, np.cumsum(seg)]
        win = ((c[k:] - c[:-k]) / (k * 35.0 / 20000) - 1.0).max()
        assert abs(t.MaxLocalStrain - win) < 0.01 * max(1.0, win)
        assert t.Resistance2D == pytest.approx(0.03 * 35.0 / 1.0, rel=1e-12)
        assert t.Resistance3D > t.Resistance2D
    assert wall.MaxLocalStrain > 0.35 and wall.Status == "FAIL"
    assert any("exceeds the ink limit 35%" in r for r in wall.Reasons)
    assert len(wall.HotSpots) >= 1
    hs = wall.HotSpots[0]
    assert abs(np.hypot(hs.x - 25.0, hs.y) - 12.0) < 2.0     # on the boss wall (r 12)
    assert len(wall.HotSpotMarkers.Shape.Solids) == len(wall.HotSpots)
    assert top.MaxLocalStrain < 0.35 and top.Status == "PASS" and list(top.Reasons) == []
    assert len(top.HotSpots) == 0
    # Colour: per-edge strain colours (red at >= the limit) and the status colour.
    wc = np.array(wall.StrainColors)[:, :3]
    tc = np.array(top.StrainColors)[:, :3]
    assert len(wc) == len(wall.Shape.Edges) and len(tc) == len(top.Shape.Edges)
    assert np.any(np.all(np.isclose(wc, [1, 0, 0], atol=1e-6), axis=1))
    assert np.all(tc[:, 0] < 0.6) and np.all(tc[:, 1] > 0.7)
    assert tuple(wall.StatusColor)[:3] == pytest.approx((0.9, 0.0, 0.0), abs=1e-6)
    assert tuple(top.StatusColor)[:3] == pytest.approx((0.0, 0.67, 0.0), abs=1e-6)
    # The 3D wire lies on the formed surface.
    fm_pts = np.array([[v.Point.x, v.Point.y, v.Point.z] for v in wall.Shape.Vertexes])
    _f, _b, dist = fm.locate_3d(fm_pts)
    assert dist.max() < 1e-6


def test_four_point_trace_interpolates_its_vertices(design):
    from ImoldWorkbench import api
    t = design["smooth"]
    assert t.Status == "PASS" and t.Nodes > 3 * 16
    fm = api.get_forming_map(design["setup"])
    ctrl = np.array([[-40, 20], [-25, 30], [-10, 22], [0, 35]], dtype=float)
    pts = np.array([[v.Point.x, v.Point.y, v.Point.z] for v in t.Shape.Vertexes])
    # Each control point's image on S is a vertex of the wire.
    for q in fm.to_3d(ctrl):
        assert np.min(np.linalg.norm(pts - q, axis=1)) < 1e-6
    assert t.Length2D.Value > np.linalg.norm(np.diff(ctrl, axis=0), axis=1).sum()


def test_editing_width_recomputes_only_that_trace(design):
    doc, top = design["doc"], design["top"]
    traces = (design["wall"], top, design["smooth"])
    # Each execute replaces proxy.last_result: a sentinel shows which traces ran.
    for t in traces:
        t.Proxy.last_result = "not run"
    stamp = design["setup"].SolveStamp
    w_before = top.Width3DMin.Value
    try:
        top.Width = 1.5
        doc.recompute()
        ran = [t.Name for t in traces if t.Proxy.last_result != "not run"]
        assert ran == ["Top"]
        assert top.Width3DMin.Value == pytest.approx(1.5 * w_before, rel=1e-9)
        assert top.Resistance2D == pytest.approx(0.03 * 35.0 / 1.5, rel=1e-12)
        assert design["setup"].SolveStamp == stamp            # the map is not solved again
    finally:
        top.Width = 1.0
        doc.recompute()
    assert top.Width3DMin.Value == pytest.approx(w_before, rel=1e-12)


def test_report_sheet_and_check_dict(design):
    from ImoldWorkbench import api
    doc = design["doc"]
    rep = api.check(doc)
    rows = {r["name"]: r for r in rep["traces"]}
    assert rows["Wall"]["status"] == "FAIL" and rows["Top"]["status"] == "PASS"
    assert rep["summary"] == {"total": 3, "pass": 2, "fail": 1, "error": 0}
    assert rep["all_pass"] is False
    assert rows["Wall"]["hotspots"][0]["rule"] == "strain"
    json.dumps(rep)                                               # JSON-safe
    sheets = [o for o in doc.Objects if o.Label == "iMold report"]
    assert len(sheets) == 1
    table = _sheet_rows(sheets[0])
    assert table[0][:3] == ["Trace", "Label", "Status"]
    by = {r[0]: r for r in table[1:]}
    assert by["Wall"][2] == "FAIL" and by["Top"][2] == "PASS"
    assert by["Wall"][6] == pytest.approx(100 * design["wall"].MaxLocalStrain, rel=1e-12)
    assert table[0][5:7] == ["Strain_%", "MaxLocalStrain_%"]
    sheet = sheets[0]
    row_of = {r[0]: k for k, r in enumerate(table[1:], start=2)}
    assert sheet.getBackground("C%d" % row_of["Wall"])[:3] == pytest.approx((1.0, 0.78, 0.78),
                                                                           abs=0.01)
    assert sheet.getBackground("C%d" % row_of["Top"])[:3] == pytest.approx((0.78, 0.94, 0.78),
                                                                          abs=0.01)


def test_save_reopen_fresh_process_keeps_status_row_colour(design):
    """FreeCAD's own Python (numpy 1.24): stored Status, report row and colours as saved;
    then check() recomputes there, gives the same verdicts and does not re-solve the map."""
    code = r"""
import json, sys
import FreeCAD
doc = FreeCAD.openDocument(sys.argv[1])
def rows(sheet):
    out, r = [], 1
    while sheet.getContents("A%d" % r):
        out.append([sheet.get("%s%d" % (c, r)) if sheet.getContents("%s%d" % (c, r)) else ""
                    for c in "ABC"])
        r += 1
    return out
sheet = [o for o in doc.Objects if o.Label == "iMold report"][0]
info = {"stored": {n: [doc.getObject(n).Status, list(doc.getObject(n).StatusColor)[:3],
                       [list(c)[:3] for c in doc.getObject(n).StrainColors],
                       len(doc.getObject(n).Shape.Edges)] for n in ("Wall", "Top")},
        "rows": rows(sheet), "stamp": doc.getObject("FormingSetup").SolveStamp}
from ImoldWorkbench import api
rep = api.check(doc)
info["check"] = {r["name"]: r["status"] for r in rep["traces"]}
info["max_local"] = {r["name"]: r["max_local_strain"] for r in rep["traces"]}
info["stamp_after"] = doc.getObject("FormingSetup").SolveStamp
import numpy
info["numpy"] = numpy.__version__
print(json.dumps(info))
"""
    r = run_system_python(code, [design["path"]])
    assert r.returncode == 0, r.stderr[-3000:]
    info = json.loads(r.stdout.strip().splitlines()[-1])
    # FreeCAD's own interpreter ran it (its numpy: Debian's, not the venv's pip one)
    assert info["numpy"] == _system_numpy()
    wall, top = info["stored"]["Wall"], info["stored"]["Top"]
    assert wall[0] == "FAIL" and top[0] == "PASS"
    assert wall[1] == pytest.approx([0.9, 0.0, 0.0], abs=2 / 255)
    assert top[1] == pytest.approx([0.0, 0.67, 0.0], abs=2 / 255)
    assert len(wall[2]) == wall[3] and [1.0, 0.0, 0.0] in wall[2]
    by = {row[0]: row for row in info["rows"][1:]}
    assert by["Wall"][2] == "FAIL" and by["Top"][2] == "PASS"
    assert info["check"] == {"Wall": "FAIL", "Top": "PASS", "Smooth": "PASS"}
    assert info["stamp_after"] == info["stamp"] == design["setup"].SolveStamp
    assert info["max_local"]["Wall"] == pytest.approx(design["wall"].MaxLocalStrain, rel=1e-9)


def _cli(*args):
    return subprocess.run([VENV_PYTHON, "-m", "ImoldWorkbench", "check"] + list(args), cwd=REPO,
                          capture_output=True, text=True, timeout=600)


def test_cli_check_exit_codes_and_json(design, out_dir):
    path = design["path"]
    before = _sha(path)
    js = os.path.join(out_dir, "report.json")
    r = _cli(path, "--json", js)
    assert r.returncode == 1, r.stdout + r.stderr
    assert "1 fail" in r.stdout and "FAIL   Wall" in r.stdout
    rep = json.load(open(js))
    assert {t["name"]: t["status"] for t in rep["traces"]} == \
        {"Wall": "FAIL", "Top": "PASS", "Smooth": "PASS"}
    assert _sha(path) == before                                  # input never written
    r = _cli(os.path.join(out_dir, "missing.FCStd"))
    assert r.returncode == 2 and "not found" in r.stderr
    # A design whose traces all pass: exit 0.
    import FreeCAD
    doc = design["doc"]
    passing = os.path.join(out_dir, "passing.FCStd")
    doc.saveCopy(passing)
    d2 = FreeCAD.openDocument(passing)
    try:
        from ImoldWorkbench.objects.trace import remove_trace
        remove_trace(d2.getObject("Wall"))
        d2.recompute()
        d2.save()
    finally:
        FreeCAD.closeDocument(d2.Name)
    r = _cli(passing)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "2 pass, 0 fail" in r.stdout


def test_check_under_freecadcmd_matches_the_venv(design, out_dir):
    """FreeCAD's own console runs the same check: same exit code, statuses and strains."""
    from conftest import run_freecadcmd
    path = design["path"]
    before = _sha(path)
    runner = os.path.join(REPO, "ImoldWorkbench", "imold_freecadcmd.py")
    js_fc = os.path.join(out_dir, "report_fc.json")
    js_venv = os.path.join(out_dir, "report_venv.json")
    r = run_freecadcmd([runner, "--", "check", path, "--json", js_fc])
    assert r.returncode == 1, r.stdout + r.stderr
    assert _cli(path, "--json", js_venv).returncode == 1
    fc_rep, venv_rep = json.load(open(js_fc)), json.load(open(js_venv))
    by_fc = {t["name"]: t for t in fc_rep["traces"]}
    by_venv = {t["name"]: t for t in venv_rep["traces"]}
    assert set(by_fc) == set(by_venv) == {"Wall", "Top", "Smooth"}
    for name, t in by_venv.items():
        assert by_fc[name]["status"] == t["status"]
        for key in ("length3d_mm", "max_local_strain", "resistance3d_ohm", "width3d_min_mm"):
            assert by_fc[name][key] == pytest.approx(t[key], rel=1e-9), (name, key)
    assert _sha(path) == before
    r = run_freecadcmd([runner, "--", "check", os.path.join(out_dir, "missing.FCStd")])
    assert r.returncode == 2 and "not found" in r.stderr


def test_reverse_direction_round_trip(design):
    from ImoldWorkbench import api
    doc, setup, wall = design["doc"], design["setup"], design["wall"]
    n0 = len(doc.Objects)
    t = api.make_trace_on_part(setup, wall.Shape, width=1.0, name="OnPart")
    t2 = None
    try:
        doc.recompute()
        p = np.array([(v.x, v.y) for v in t.Pattern2D])
        assert np.abs(p[:, 1]).max() < 1e-6                     # back on the line y = 0
        assert abs(p[0, 0] - WALL[0][0]) < 1e-6 and abs(p[-1, 0] - WALL[1][0]) < 1e-6
        assert t.Length3D.Value == pytest.approx(wall.Length3D.Value, rel=1e-6)
        assert t.Status == "FAIL"
        # Projection along the draw direction: a polyline drawn 100 mm above the plateau.
        import Part
        V = __import__("FreeCAD").Vector
        above = Part.makePolygon([V(-40, 10, 100), V(-20, 15, 100), V(-5, 30, 100)])
        t2 = api.make_trace_on_part(setup, above, width=0.5, name="Projected",
                                    projection="draw")
        doc.recompute()
        assert t2.Status == "PASS", t2.Reasons
        pts = np.array([[v.Point.x, v.Point.y, v.Point.z] for v in t2.Shape.Vertexes])
        # Every wire vertex lies on the plateau top (z = 6) under the drawn polyline.
        assert np.allclose(pts[:, 2], 6.0, atol=1e-4)
        for q in ((-40, 10), (-20, 15), (-5, 30)):
            assert np.min(np.linalg.norm(pts[:, :2] - q, axis=1)) < 1e-4
        with pytest.raises(ValueError, match="from the formed surface"):
            api.make_trace_on_part(setup, np.array([[0.0, 0.0, 60.0], [5.0, 0.0, 60.0]]))
    finally:
        from ImoldWorkbench.objects.trace import remove_trace
        for o in (t, t2):
            if o is not None:
                remove_trace(o)
        doc.recompute()
    assert len(doc.Objects) == n0


def test_bad_input_is_named_and_changes_nothing(design):
    import FreeCAD
    import Part
    from ImoldWorkbench import api
    from ImoldWorkbench.Solver.ink import InkError
    doc, setup, sk = design["doc"], design["setup"], design["sketch"]
    V = FreeCAD.Vector
    names = sorted(o.Name for o in doc.Objects)
    with pytest.raises(ValueError, match="Width must be > 0"):
        api.make_trace(setup, sk, [4], width=0.0)
    with pytest.raises(ValueError, match="Levels .* 0..8"):
        api.make_trace(setup, sk, [4], width=1.0, Levels=9)
    with pytest.raises(ValueError, match="no edge 99"):
        api.make_trace(setup, sk, [99], width=1.0)
    with pytest.raises(ValueError, match=r"edges Edge6 \(as numbered in sketch edit mode\) "
                                         r"are not connected"):
        api.make_trace(setup, sk, [4, 5], width=1.0)
    with pytest.raises(InkError, match="ink file not found"):
        api.make_ink(doc, "/nonexistent/ink.json")
    assert sorted(o.Name for o in doc.Objects) == names
    # A sketch lifted 5 mm off the substrate plane.
    off = doc.addObject("Sketcher::SketchObject", "OffPlane")
    off.Placement = design["setup"].SubstrateMesh.Placement.multiply(
        FreeCAD.Placement(V(0, 0, 5), FreeCAD.Rotation()))
    off.addGeometry(Part.LineSegment(V(0, 0, 0), V(10, 0, 0)), False)
    doc.recompute()
    try:
        with pytest.raises(ValueError, match="not on the substrate plane"):
            api.make_trace(setup, off, None, width=1.0)
    finally:
        doc.removeObject(off.Name)
    # A trace running off the sheet: Status ERROR with the location (no traceback), check()
    # lists it as ERROR, the other traces are unaffected.
    k = sk.addGeometry(Part.LineSegment(V(0, -40, 0), V(0, -120, 0)), False)
    doc.recompute()
    t = api.make_trace(setup, sk, [k], width=1.0, name="OffSheet")
    try:
        doc.recompute()
        assert t.Status == "ERROR" and t.Stale and t.Length3D.Value == 0   # no numbers
        assert "leaves the substrate: point 1 at (0.0000, -120.0000) mm" in t.Reasons[0]
        rep = api.check(doc)
        row = [r for r in rep["traces"] if r["name"] == "OffSheet"][0]
        assert row["status"] == "ERROR"
        assert "leaves the substrate: point 1 at (0.0000, -120.0000) mm" in row["reasons"][0]
        assert rep["summary"]["error"] == 1
        # no numbers for a trace that could not be evaluated (not stale ones either)
        assert row["max_local_strain"] is None and row["resistance3d_ohm"] is None
        assert row["length3d_mm"] is None and row["max_local_strain_at"] is None
        # A non-monotonic g table on the ink: a named error at recompute.
        ink = design["wall"].Ink
        good = list(ink.GStrain)
        ink.GStrain = [good[0], good[2], good[1]] + good[3:]
        doc.recompute()
        assert "Invalid" in ink.State
        rows = {r["name"]: r for r in api.check(doc)["traces"]}
        assert rows["Wall"]["status"] == "ERROR" and rows["Top"]["status"] == "ERROR"
        assert "not monotonic in strain" in rows["Top"]["reasons"][0]
        ink.GStrain = good
        doc.recompute()
        assert ink.State == ["Up-to-date"] and design["wall"].Status == "FAIL"
    finally:
        from ImoldWorkbench.objects.trace import remove_trace
        remove_trace(t)
        sk.delGeometry(k)
        doc.recompute()


def test_arcs_bsplines_and_circles_chain_in_sketch_mode(design):
    import FreeCAD
    import Part
    from ImoldWorkbench import api
    from ImoldWorkbench.objects.trace import remove_trace
    doc, setup = design["doc"], design["setup"]
    V = FreeCAD.Vector
    sk = api.make_substrate_sketch(setup, name="CurvySketch")
    made = []
    try:
        arc = Part.ArcOfCircle(Part.Circle(V(-30, -5, 0), V(0, 0, 1), 8.0), 0.0, np.pi)
        bs = Part.BSplineCurve()
        bs.interpolate([V(-38, -5, 0), V(-42, 0, 0), V(-40, 8, 0), V(-45, 12, 0)])
        # Given out of order and direction: the chain is found by connection.
        i_bs = sk.addGeometry(bs, False)
        i_line = sk.addGeometry(Part.LineSegment(V(-10, -5, 0), V(-22, -5, 0)), False)
        i_arc = sk.addGeometry(arc, False)
        i_circ = sk.addGeometry(Part.Circle(V(-25, 30, 0), V(0, 0, 1), 6.0), False)
        doc.recompute()
        t = api.make_trace(setup, sk, [i_bs, i_line, i_arc], width=0.5, name="Curvy",
                           SampleSpacing=0.25)
        c = api.make_trace(setup, sk, [i_circ], width=0.5, name="Ring")
        made = [t, c]
        doc.recompute()
        want = 12.0 + np.pi * 8.0 + bs.length()
        assert t.State == ["Up-to-date"], t.getStatusString()
        assert abs(t.Length2D.Value - want) / want < 1e-3
        assert t.Length3D.Value >= t.Length2D.Value * (1 - 1e-6)
        fm = api.get_forming_map(setup)
        ends = fm.to_3d(np.array([[-10.0, -5.0], [-45.0, 12.0]]))
        w = t.Shape.Wires[0]
        got = np.array([[v.Point.x, v.Point.y, v.Point.z] for v in w.OrderedVertexes])
        assert min(np.linalg.norm(got[[0, -1]] - ends[0], axis=1)) < 1e-6
        assert min(np.linalg.norm(got[[0, -1]] - ends[1], axis=1)) < 1e-6
        assert c.Shape.Wires[0].isClosed()
        assert abs(c.Length2D.Value - 2 * np.pi * 6.0) / (2 * np.pi * 6.0) < 1e-3
        assert 0 < c.InkThicknessRatioMin <= 1.0 + 1e-9
        assert c.InkThickness3DMin == pytest.approx(10.0 * c.InkThicknessRatioMin, rel=1e-12)
    finally:
        for o in made:
            remove_trace(o)
        doc.removeObject(sk.Name)
        doc.recompute()


def test_traces_stay_put_on_the_sheet_and_survive_sketch_edits(freecad):
    """Moving the displayed substrate (SubstrateGap, frame size) does not move a trace on the
    sheet; deleting a sketch edge errors its own trace only (the others follow their edges'
    new indices); the report sheet shows that without a check() call."""
    import Part
    from ImoldWorkbench import api
    from ImoldWorkbench.objects.trace import remove_trace
    from ImoldWorkbench.objects.report import report_object
    V = freecad.Vector
    doc = freecad.newDocument("traces_stay")
    try:
        mold = doc.addObject("Part::Feature", "Mold")
        mold.Shape = Part.makeBox(100, 100, 6, V(-50, -50, 0)).fuse(
            Part.makeCylinder(12, 25, V(25, 0, 0))).removeSplitter()
        setup = api.make_forming_setup(doc, mold, mesh_size=5.0, margin=30.0)
        doc.recompute()
        sk = api.make_substrate_sketch(setup)
        i_extra = sk.addGeometry(Part.LineSegment(V(-40, 40, 0), V(-20, 40, 0)), False)
        i_wall = sk.addGeometry(Part.LineSegment(V(*WALL[0], 0), V(*WALL[1], 0)), False)
        i_top = sk.addGeometry(Part.LineSegment(V(*TOP[0], 0), V(*TOP[1], 0)), False)
        doc.recompute()
        extra = api.make_trace(setup, sk, [i_extra], width=1.0, name="Extra")
        wall = api.make_trace(setup, sk, [i_wall], width=1.0, name="Wall")
        top = api.make_trace(setup, sk, [i_top], width=1.0, name="Top")
        doc.recompute()
        ref = {t.Name: (t.Length3D.Value, t.MaxLocalStrain, t.Status) for t in (wall, top)}
        assert ref["Wall"][2] == "FAIL" and ref["Top"][2] == "PASS"

        setup.SubstrateGap = 60.0          # display only
        doc.recompute()
        assert sk.Placement.toMatrix().A == pytest.approx(
            setup.SubstrateMesh.Placement.toMatrix().A, abs=1e-12)     # the sketch followed
        for t in (wall, top):
            assert t.Status == ref[t.Name][2]
            assert t.Length3D.Value == pytest.approx(ref[t.Name][0], rel=1e-12)
            assert t.MaxLocalStrain == pytest.approx(ref[t.Name][1], rel=1e-12)

        setup.Margin = 45.0                # a larger sheet: the same sheet coordinates
        doc.recompute()
        assert setup.State == ["Up-to-date"]
        for t in (wall, top):
            assert t.Status == ref[t.Name][2]
            assert t.Length3D.Value == pytest.approx(ref[t.Name][0], rel=0.01)

        sk.delGeometry(i_extra)            # renumbers Wall's and Top's edges
        doc.recompute()
        # Edges in edit-mode numbers: geometry index i_wall - 1 is Edge<i_wall>
        assert list(wall.Edges) == [i_wall] and list(top.Edges) == [i_top]
        assert wall.Status == "FAIL" and top.Status == "PASS"
        assert extra.Status == "ERROR" and extra.Stale and "Invalid" not in extra.State
        assert "were deleted from sketch" in extra.Reasons[0]
        assert "were deleted from sketch" in extra.Proxy.last_error.args[0]
        sheet = report_object(doc).Sheet
        status = {sheet.get("B%d" % r): sheet.get("C%d" % r) for r in (2, 3, 4)}
        assert status == {"Extra": "ERROR", "Wall": "FAIL", "Top": "PASS"}
        remove_trace(extra)
        assert not sheet.getContents("A4") and sheet.get("C2") in ("FAIL", "PASS")
    finally:
        freecad.closeDocument(doc.Name)


def _system_numpy():
    """numpy's version in FreeCAD's own interpreter (/usr/bin/python3), asked separately."""
    import subprocess
    from conftest import SYSTEM_PYTHON
    return subprocess.run([SYSTEM_PYTHON, "-c", "import numpy; print(numpy.__version__)"],
                          capture_output=True, text=True, check=True).stdout.strip()
