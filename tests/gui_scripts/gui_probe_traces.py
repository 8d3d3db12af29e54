"""Runs INSIDE the FreeCAD GUI (started by tests/gui/test_gui_traces.py under Xvfb).

The trace workflow through the workbench's commands, as a user does it: New forming setup on
the demo mold, New substrate sketch, draw, select edges, Add trace, Check design, the report
sheet; then the things that used to go wrong (an ordinary sketch, a trace that cannot be
computed, moving the displayed substrate, deleting a sketch edge, deleting a trace).
Records what it sees in JSON; tests/gui/test_gui_traces.py asserts. Output: $IMOLD_GUI_OUT.
"""

import os
import sys

sys.path.insert(0, os.path.join(os.environ["IMOLD_REPO"], "tools"))
sys.path.insert(0, os.path.join(os.environ["IMOLD_REPO"], "demo"))
import fcgui_inside  # noqa: E402

import FreeCAD  # noqa: E402
import FreeCADGui  # noqa: E402
import Part  # noqa: E402

OUT = os.environ["IMOLD_GUI_OUT"]
V = FreeCAD.Vector
pump = fcgui_inside.pump
dialogs = fcgui_inside.take_dialogs


def _text(contents):
    """A cell's contents as shown: FreeCAD 1.0 returns a string cell with its leading
    apostrophe (the mark that keeps it from being read as a number or expression)."""
    return contents[1:] if contents.startswith("'") else contents


def of_type(doc, name):
    return [o for o in doc.Objects if type(getattr(o, "Proxy", None)).__name__ == name]


def sheet_rows(doc):
    sheets = [o for o in doc.Objects if o.TypeId == "Spreadsheet::Sheet"]
    if not sheets:
        return None
    sh = sheets[0]
    rows = []
    r = 1
    while sh.getContents("A%d" % r):
        rows.append([_text(sh.getContents("%s%d" % (c, r))) for c in "ABCDEFGHIJKL"])
        r += 1
    return rows


def add_trace(doc, sk, subs):
    FreeCADGui.Selection.clearSelection()
    for s in subs:
        FreeCADGui.Selection.addSelection(doc.Name, sk.Name, s)
    before = set(o.Name for o in doc.Objects)
    undo0 = len(doc.UndoNames)
    FreeCADGui.runCommand("Imold_AddTrace")
    pump(0.3)
    new = [o for o in of_type(doc, "Trace") if o.Name not in before]
    mw = FreeCADGui.getMainWindow()
    return new[0] if new else None, {"dialogs": dialogs(), "undo_added": len(doc.UndoNames) - undo0,
                                     "new_objects": sorted(set(o.Name for o in doc.Objects) - before),
                                     "status_bar": mw.statusBar().currentMessage()}


def info(t):
    return {"status": t.Status, "state": list(t.State), "mls": t.MaxLocalStrain,
            "l3d": t.Length3D.Value, "edges": list(t.Edges)}


def body(r):
    import demo_mold
    FreeCADGui.activateWorkbench("ImoldWorkbench")
    doc = FreeCAD.newDocument("GuiTraces")
    mold = demo_mold.add_demo_mold(doc)
    FreeCADGui.Selection.clearSelection()
    FreeCADGui.Selection.addSelection(mold)
    FreeCADGui.runCommand("Imold_NewFormingSetup")
    pump(0.3)
    setup = of_type(doc, "FormingSetup")[0]
    setup.MeshSize = 4.0
    doc.recompute()
    r["setup_state"] = list(setup.State)

    FreeCADGui.Selection.clearSelection()
    FreeCADGui.Selection.addSelection(setup)
    FreeCADGui.runCommand("Imold_NewSubstrateSketch")
    pump(0.5)
    sk = [o for o in doc.Objects if o.TypeId == "Sketcher::SketchObject"][0]
    gdoc = FreeCADGui.getDocument(doc.Name)
    r["sketch"] = {"in_edit": gdoc.getInEdit() is not None, "construction": sk.GeometryCount,
                   "linked": getattr(sk, "ImoldSetup", None) == setup}
    # the sheet is the footprint (110 x 70) + 20 mm: x in [-75, 75], y in [-55, 55]
    g_skirt = sk.addGeometry(Part.LineSegment(V(-70, -50, 0), V(20, -52, 0)), False)
    sk.addGeometry(Part.LineSegment(V(38, 22, 0), V(70, 45, 0)), False)
    sk.addGeometry(Part.LineSegment(V(-8, -8, 0), V(8, 8, 0)), False)
    doc.recompute()
    gdoc.resetEdit()
    pump(0.3)
    # Outside edit mode the user picks the sketch's shape edges: Edge1..3 = the drawn lines.
    edge_of = {}
    to_local = sk.Placement.inverse()
    for k, e in enumerate(sk.Shape.Edges):
        for vx in e.Vertexes:
            p = to_local.multVec(vx.Point)
            edge_of[(round(p.x), round(p.y))] = "Edge%d" % (k + 1)
    r["edge_names"] = sorted(edge_of.values())

    traces = {}
    res = {}
    for name, start in (("Skirt", (-70, -50)), ("Corner", (38, 22)), ("Top", (-8, -8))):
        t, out = add_trace(doc, sk, [edge_of[start]])
        if t is not None:
            t.Label = name
            traces[name] = t
        res[name] = out
    doc.recompute()
    r["add"] = res
    r["traces"] = {n: info(t) for n, t in traces.items()}
    r["undo_names"] = list(doc.UndoNames)

    # Check design: report sheet and status bar
    FreeCADGui.runCommand("Imold_CheckDesign")
    pump(0.3)
    r["check"] = {"dialogs": dialogs(),
                  "status_bar": FreeCADGui.getMainWindow().statusBar().currentMessage(),
                  "sheet": sheet_rows(doc)}
    v = gdoc.ActiveView
    for o in doc.Objects:
        o.ViewObject.Visibility = o.Name in ({setup.FormedMesh.Name, sk.Name, setup.SubstrateMesh.Name}
                                             | {t.Name for t in traces.values()}
                                             | {t.HotSpotMarkers.Name for t in traces.values()})
    v.viewIsometric()
    FreeCADGui.SendMsgToActiveView("ViewFit")
    pump(0.5)
    r["view_png"] = os.path.join(OUT, "gui_traces_view.png")
    v.saveImage(r["view_png"], 1200, 900, "White")
    r["window_png"] = os.path.join(OUT, "gui_traces_window.png")
    fcgui_inside.grab_screen(r["window_png"])

    # An ordinary sketch is refused with a message; nothing is added
    plain = doc.addObject("Sketcher::SketchObject", "PlainSketch")
    plain.addGeometry(Part.LineSegment(V(-200, -10, 0), V(-150, -10, 0)), False)
    doc.recompute()
    t, out = add_trace(doc, plain, ["Edge1"])
    r["plain_sketch"] = dict(out, created=t is not None)

    # A trace that cannot be computed (leaves the substrate) is rolled back with the reason
    g_out = sk.addGeometry(Part.LineSegment(V(60, 60, 0), V(160, 60, 0)), False)
    doc.recompute()
    shape_edges = len(sk.Shape.Edges)
    t, out = add_trace(doc, sk, ["Edge%d" % shape_edges])
    r["off_sheet"] = dict(out, created=t is not None)
    sk.delGeometry(g_out)
    doc.recompute()

    # Moving the displayed substrate does not move a trace on the sheet
    before = {n: info(t) for n, t in traces.items()}
    setup.SubstrateGap = 60.0
    doc.recompute()
    r["gap"] = {"before": before, "after": {n: info(t) for n, t in traces.items()},
                "sketch_follows": [round(x, 9) for x in sk.Placement.Base]
                == [round(x, 9) for x in setup.SubstrateMesh.Placement.Base]}

    # Deleting a sketch edge: that trace errors, the others follow their edges
    sk.delGeometry(g_skirt)
    doc.recompute()
    pump(0.2)
    r["edge_deleted"] = {"traces": {n: info(t) for n, t in traces.items()},
                         "sheet": sheet_rows(doc), "dialogs": dialogs()}

    # Deleting a trace the GUI way drops its row from the report
    skirt = traces["Skirt"]
    FreeCADGui.Selection.clearSelection()
    FreeCADGui.Selection.addSelection(skirt)
    FreeCADGui.runCommand("Std_Delete")
    pump(0.5)
    r["deleted"] = {"sheet": sheet_rows(doc), "dialogs": dialogs(),
                    "gone": doc.getObject("Trace") is None}

    # Deleting the setup: FreeCAD's own "might break" prompt (answered Yes), then ours, Yes:
    # the traces (with their hot spots) and the substrate sketch go with it; the mold shows again
    from PySide import QtGui
    fcgui_inside.ANSWER = QtGui.QMessageBox.Yes
    try:
        FreeCADGui.Selection.clearSelection()
        FreeCADGui.Selection.addSelection(setup)
        left_traces = [n for n in ("Trace001", "Trace002") if doc.getObject(n) is not None]
        sk_name = sk.Name
        FreeCADGui.runCommand("Std_Delete")
        pump(0.5)
    finally:
        fcgui_inside.ANSWER = None
    names_left = set(o.Name for o in doc.Objects)
    r["setup_deleted"] = {"asked": [d["text"] for d in fcgui_inside.DIALOGS], "dialogs": dialogs(),
                          "setup_gone": "FormingSetup" not in names_left,
                          "traces_left": [n for n in left_traces if n in names_left],
                          "hotspots_left": [n for n in names_left if n.endswith("_HotSpots")],
                          "sketch_gone": sk_name not in names_left,
                          "mold_visible": bool(mold.ViewObject.Visibility),
                          "sheet": sheet_rows(doc)}
    r["ok"] = True


fcgui_inside.start(body)
