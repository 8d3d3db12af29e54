"""One sketch-edge numbering for traces: edit-mode names (geometry, construction counted) and the
3D view's names outside edit mode (the sketch Shape's edges) both land on the edge the user
picked; the Trace's Edges property shows edit-mode numbers; old files (0-based) are migrated;
a deleted edge turns the trace to Status ERROR with one report-view line and no traceback.

The sketch mixes construction lines, a construction circle, lines, an arc and a spline, so the two
numberings differ; which geometry lies where is known from the coordinates drawn here.
"""

import json
import os
import re

import pytest

from conftest import REPO, TESTS, run_freecadcmd, run_system_python

OUT = os.path.join(TESTS, "out", "test_trace_edge_numbers")
FIXTURES = os.path.join(TESTS, "fixtures", "v0_1_0")

# (kind, construction, data) drawn after the substrate sketch's own construction outline
GEOMETRY = [
    ("line", True, ((-40, 30), (40, 30))),            # construction
    ("line", False, ((-40, -20), (-10, -20))),        # A
    ("circle", True, ((0, 0), 8.0)),                  # construction circle
    ("arc", False, ((-10, -10), 10.0, -90.0, 0.0)),   # B: from (-10, -20) to (0, -10)
    ("line", False, ((0, -10), (0, 10))),             # C
    ("line", True, ((20, -25), (20, 25))),            # construction
    ("line", False, ((30, -20), (45, -5))),           # D, on its own
]


def _add(sk, V, Part):
    import math
    ids = {}
    names = "XAOBCYD"
    for (kind, cons, data), key in zip(GEOMETRY, names):
        if kind == "line":
            g = Part.LineSegment(V(*data[0], 0), V(*data[1], 0))
        elif kind == "circle":
            g = Part.Circle(V(*data[0], 0), V(0, 0, 1), data[1])
        else:
            c, r, a0, a1 = data
            g = Part.ArcOfCircle(Part.Circle(V(*c, 0), V(0, 0, 1), r), math.radians(a0),
                                 math.radians(a1))
        ids[key] = sk.addGeometry(g, cons)
    return ids


def _midpoint_2d(edge, to_local):
    p = to_local.multVec(edge.valueAt(0.5 * (edge.FirstParameter + edge.LastParameter)))
    return (round(p.x, 6), round(p.y, 6))


@pytest.fixture(scope="module")
def design(freecad):
    import Part
    from ImoldWorkbench import api
    V = freecad.Vector
    os.makedirs(OUT, exist_ok=True)
    doc = freecad.newDocument("edge_numbers")
    mold = doc.addObject("Part::Feature", "Mold")
    mold.Shape = Part.makeBox(60, 40, 8, V(-30, -20, 0))
    setup = api.make_forming_setup(doc, mold, mesh_size=5.0, margin=25.0)
    doc.recompute()
    sk = api.make_substrate_sketch(setup)
    outline = sk.GeometryCount
    ids = _add(sk, V, Part)
    doc.recompute()
    yield {"doc": doc, "setup": setup, "sketch": sk, "ids": ids, "outline": outline}
    freecad.closeDocument(doc.Name)


def test_the_two_numberings_differ_and_both_find_the_picked_edge(design):
    from ImoldWorkbench.app.sketch_edge_names import selected_geometry, shape_edge_numbers
    sk, ids = design["sketch"], design["ids"]
    assert design["outline"] >= 4 and all(sk.getConstruction(i) for i in range(design["outline"]))
    # truth from the drawing: the mid point of each printed edge
    truth = {ids["A"]: (-25.0, -20.0), ids["C"]: (0.0, 0.0), ids["D"]: (37.5, -12.5)}
    import math
    truth[ids["B"]] = (round(-10 + 10 * math.cos(math.radians(-45)), 6),
                       round(-10 + 10 * math.sin(math.radians(-45)), 6))
    to_local = sk.Placement.inverse()
    edges = sk.Shape.Edges
    assert len(edges) == 4                  # construction geometry is not in the shape
    by_mid = {_midpoint_2d(e, to_local): k + 1 for k, e in enumerate(edges)}
    for geo, mid in truth.items():
        shape_no = by_mid[(round(mid[0], 6), round(mid[1], 6))]
        assert shape_edge_numbers(sk)[geo] == shape_no
        # outside edit mode the 3D view's name, in edit mode Sketcher's: the same geometry
        assert selected_geometry(sk, ["Edge%d" % shape_no], edit_mode=False) == [geo]
        assert selected_geometry(sk, ["Edge%d" % (geo + 1)], edit_mode=True) == [geo]
        assert shape_no != geo + 1          # the numberings really differ for every edge


def test_picks_that_are_not_printable_edges_are_named(design):
    from ImoldWorkbench.app.sketch_edge_names import selected_geometry
    sk, ids = design["sketch"], design["ids"]
    n = sk.GeometryCount
    with pytest.raises(ValueError, match=r"Edge%d of sketch '.*' is construction geometry"
                       % (ids["O"] + 1)):
        selected_geometry(sk, ["Edge%d" % (ids["O"] + 1)], edit_mode=True)
    with pytest.raises(ValueError, match=r"has no Edge%d in edit mode \(it has Edge1..Edge%d\)"
                       % (n + 1, n)):
        selected_geometry(sk, ["Edge%d" % (n + 1)], edit_mode=True)
    with pytest.raises(ValueError, match=r"has no Edge5 \(its shape has Edge1..Edge4\)"):
        selected_geometry(sk, ["Edge5"], edit_mode=False)
    with pytest.raises(ValueError, match=r"for a trace \(got Vertex2\)"):
        selected_geometry(sk, ["Vertex2"], edit_mode=True)
    with pytest.raises(ValueError, match=r"got external geometry"):
        selected_geometry(sk, ["ExternalEdge1"], edit_mode=True)


def test_chain_messages_use_the_numbering_of_the_mode(design):
    from ImoldWorkbench.app.sketch_edge_names import edge_names, shape_edge_numbers
    from ImoldWorkbench.app.sketch_geometry import sketch_pattern
    sk, ids = design["sketch"], design["ids"]
    picked = [ids["A"], ids["D"]]            # D does not touch A
    shape_d = shape_edge_numbers(sk)[ids["D"]]
    with pytest.raises(ValueError, match=r"edges Edge%d are not connected" % (ids["D"] + 1)):
        sketch_pattern(sk, picked, "FourPoint", 1.0, names=edge_names(sk, picked, True))
    with pytest.raises(ValueError, match=r"edges Edge%d \(Edge%d in sketch edit mode\) are not"
                       % (shape_d, ids["D"] + 1)):
        sketch_pattern(sk, picked, "FourPoint", 1.0, names=edge_names(sk, picked, False))


def test_edges_property_shows_edit_mode_numbers_and_names_are_accepted(design):
    from ImoldWorkbench import api
    doc, setup, sk, ids = design["doc"], design["setup"], design["sketch"], design["ids"]
    chain = [ids["A"], ids["B"], ids["C"]]
    by_index = api.make_trace(setup, sk, chain, width=1.0, name="ByIndex")
    by_name = api.make_trace(setup, sk, ["Edge%d" % (i + 1) for i in chain], width=1.0,
                             name="ByName")
    try:
        doc.recompute()
        assert list(by_index.Edges) == list(by_name.Edges) == [i + 1 for i in chain]
        assert by_index.Status in ("PASS", "FAIL") and by_index.Stale is False
        assert by_name.Length2D.Value == pytest.approx(by_index.Length2D.Value, rel=1e-12)
        # the chain's printed length, from the drawing: 30 mm + a quarter circle r 10 + 20 mm
        import math
        assert by_index.Length2D.Value == pytest.approx(30 + 5 * math.pi + 20, rel=1e-3)
        assert "edit mode" in by_index.getDocumentationOfProperty("Edges")
        with pytest.raises(ValueError, match="edit-mode name such as 'Edge5'"):
            api.make_trace(setup, sk, ["Line3"], width=1.0)
        by_index.Edges = [0]
        doc.recompute()
        assert by_index.Status == "ERROR" and "numbered from 1" in by_index.Reasons[0]
    finally:
        for t in (by_index, by_name):
            api.remove_trace(t)


def test_a_file_reopens_with_the_same_numbers_and_an_old_file_is_migrated(design, tmp_path):
    """A file saved now keeps its Edges (not shifted again); the 0.1.0 fixture's [4, 5] (0-based
    indices of its skirt lines) becomes [5, 6] and still measures the same trace."""
    from ImoldWorkbench import api
    doc, setup, sk, ids = design["doc"], design["setup"], design["sketch"], design["ids"]
    t = api.make_trace(setup, sk, [ids["D"]], width=1.0, name="Saved")
    doc.recompute()
    path = os.path.join(str(tmp_path), "numbers.FCStd")
    doc.saveAs(path)
    want = {"edges": list(t.Edges), "l2d": t.Length2D.Value}
    fixture = os.path.join(FIXTURES, "headless.FCStd")
    code = """
import json, sys, FreeCAD
import ImoldWorkbench.api as api
from ImoldWorkbench.objects.trace import is_trace
out = {}
for p in sys.argv[1:]:
    doc = FreeCAD.openDocument(p)
    rows = {r["label"]: r for r in api.check(doc)["traces"]}
    out[p] = {t.Label: {"edges": list(t.Edges), "l2d": t.Length2D.Value,
                        "status": rows[t.Label]["status"]}
              for t in doc.Objects if is_trace(t)}
    FreeCAD.closeDocument(doc.Name)
print("RESULT" + json.dumps(out))
"""
    import shutil
    old = os.path.join(str(tmp_path), "old.FCStd")
    shutil.copy(fixture, old)
    r = run_system_python(code, [path, old])
    assert r.returncode == 0, r.stderr[-2000:]
    got = json.loads(r.stdout.split("RESULT", 1)[1])
    assert got[path]["Saved"]["edges"] == want["edges"] == [ids["D"] + 1]
    assert got[path]["Saved"]["l2d"] == pytest.approx(want["l2d"], rel=1e-12)
    expected = json.load(open(os.path.join(FIXTURES, "headless_check.json")))["check"]["traces"]
    exp = {e["label"]: e for e in expected}
    assert got[old]["SkirtTrace"]["edges"] == [5, 6]
    assert got[old]["CrossingTrace"]["edges"] == [7, 8, 9, 10]
    for label, e in exp.items():
        assert got[old][label]["status"] == e["status"]
        assert got[old][label]["l2d"] == pytest.approx(e["length2d_mm"], rel=1e-9)
    api.remove_trace(t)


def test_a_deleted_edge_gives_error_status_one_line_and_no_traceback(tmp_path):
    """In a fresh FreeCAD process (its console output is captured): deleting the sketch edge of
    a trace makes Status ERROR with the reason, Stale, a grey wire and no hot spots; the report
    view gets one line and no traceback; the other trace recomputes normally."""
    code = """
import FreeCAD, Part
import ImoldWorkbench.api as api
V = FreeCAD.Vector
doc = FreeCAD.newDocument("deleted_edge")
mold = doc.addObject("Part::Feature", "Mold")
mold.Shape = Part.makeBox(60, 40, 8, V(-30, -20, 0))
setup = api.make_forming_setup(doc, mold, mesh_size=5.0, margin=25.0)
doc.recompute()
sk = api.make_substrate_sketch(setup)
a = sk.addGeometry(Part.LineSegment(V(-40, -35, 0), V(-10, -35, 0)), False)
b = sk.addGeometry(Part.LineSegment(V(10, -35, 0), V(40, -35, 0)), False)
doc.recompute()
ta = api.make_trace(setup, sk, [a], name="Gone")
tb = api.make_trace(setup, sk, [b], name="Kept")
doc.recompute()
before = (ta.Status, ta.Length3D.Value, tb.Length3D.Value)
FreeCAD.Console.PrintMessage("MARK-BEFORE-DELETE\\n")
sk.delGeometry(a)
doc.recompute()
FreeCAD.Console.PrintMessage("MARK-AFTER-DELETE\\n")
FreeCAD.Console.PrintMessage("RESULT " + repr({"before": before, "status": ta.Status, "reasons": list(ta.Reasons),
      "stale": ta.Stale, "colors": sorted(set(tuple(round(x, 2) for x in c[:3])
                                          for c in ta.StrainColors)),
      "edges": len(ta.Shape.Edges), "color": tuple(ta.StatusColor)[:3],
      "l3d": ta.Length3D.Value, "hot": ta.HotSpotMarkers.Shape.isNull(),
      "state": list(ta.State), "kept": (tb.Status, tb.Length3D.Value, list(tb.Edges), tb.Stale, b),
      "row": [r["status"] for r in api.check(doc)["traces"]]}) + "\\n")
"""
    # freecadcmd: FreeCAD imported as a library prints no report-view lines at all
    script = os.path.join(str(tmp_path), "deleted_edge.py")
    with open(script, "w") as fh:
        fh.write("import sys\nsys.path.insert(0, %r)\n" % REPO + code)
    r = run_freecadcmd(["-c", "exec(open(%r).read())" % script])
    text = r.stdout + r.stderr
    assert r.returncode == 0, text[-2000:]
    import ast
    res = ast.literal_eval(text.split("RESULT", 1)[1].strip().splitlines()[0])
    assert res["before"][0] == "PASS"
    assert res["status"] == "ERROR" and res["stale"] is True
    assert "1 of its 1 sketch edges were deleted from sketch" in res["reasons"][0]
    assert res["colors"] == [(0.55, 0.55, 0.55)] and res["edges"] > 0     # all edges grey
    assert res["color"] == pytest.approx((0.55, 0.55, 0.55), abs=0.01)
    assert res["l3d"] == pytest.approx(res["before"][1], rel=1e-12)    # kept, marked stale
    assert res["hot"] and "Invalid" not in res["state"]
    # Kept followed its edge from geometry index b to b - 1: edit-mode number b
    assert res["kept"][0] == "PASS" and res["kept"][2] == [res["kept"][4]] and not res["kept"][3]
    assert res["kept"][1] == pytest.approx(res["before"][2], rel=1e-12)
    assert res["row"] == ["ERROR", "PASS"]
    # report-view errors go to stderr, messages to stdout: the only error is the trace's line
    assert "Traceback" not in text and "Recompute failed" not in text
    # (freecadcmd 1.0 also draws its recompute progress there: "Recompute......", "(25 %)")
    progress = re.compile(r"^\s*(Recompute\.*|\(\d+ %\))\s*$")
    errors = [ln for ln in r.stderr.splitlines() if ln.strip() and not progress.match(ln)]
    assert len(errors) == 1 and errors[0].startswith("iMold: trace 'Gone' is in error: 1 of its"), \
        r.stderr
