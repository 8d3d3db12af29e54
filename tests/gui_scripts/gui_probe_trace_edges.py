"""Runs INSIDE the FreeCAD GUI (started by tests/gui/test_gui_trace_edges.py under Xvfb).

One edge numbering for Add trace, in sketch edit mode and outside it, on the demo mold's
substrate sketch with construction lines, a construction circle, lines and an arc mixed; the
greyed-out states of Add trace and Check design; Check design adds no Undo step; deleting a
trace's edge in Sketcher turns the trace to Status ERROR with one report-view line. Records
what it sees in JSON; the test asserts. Output: $IMOLD_GUI_OUT.
"""

import math
import os
import sys

sys.path.insert(0, os.path.join(os.environ["IMOLD_REPO"], "tools"))
sys.path.insert(0, os.path.join(os.environ["IMOLD_REPO"], "demo"))
import fcgui_inside  # noqa: E402

import FreeCAD  # noqa: E402
import FreeCADGui  # noqa: E402
import Part  # noqa: E402
from PySide import QtCore, QtGui  # noqa: E402

OUT = os.environ["IMOLD_GUI_OUT"]
V = FreeCAD.Vector
pump = fcgui_inside.pump
dialogs = fcgui_inside.take_dialogs
ADD, CHECK = "Imold_AddTrace", "Imold_CheckDesign"

# (key, construction, geometry) in sheet mm; the sheet is x in [-75, 75], y in [-55, 55] and the
# mold's footprint x in [-55, 55], y in [-35, 35]: the printed edges lie on the flat skirt
DRAWING = [
    ("X", True, lambda: Part.LineSegment(V(-70, 50, 0), V(70, 50, 0))),
    ("L1", False, lambda: Part.LineSegment(V(-70, -50, 0), V(-40, -50, 0))),          # 30 mm
    ("O", True, lambda: Part.Circle(V(60, 45, 0), V(0, 0, 1), 5.0)),
    ("B", False, lambda: Part.ArcOfCircle(Part.Circle(V(-40, -45, 0), V(0, 0, 1), 5.0),
                                          -math.pi / 2, 0.0)),                        # 2.5 pi
    ("L2", False, lambda: Part.LineSegment(V(-35, -45, 0), V(10, -45, 0))),           # 45 mm
    ("Y", True, lambda: Part.LineSegment(V(65, -50, 0), V(65, 50, 0))),
    ("S", False, lambda: Part.LineSegment(V(20, -50, 0), V(50, -48, 0))),             # 30.07
]


def of_type(doc, name):
    return [o for o in doc.Objects if type(getattr(o, "Proxy", None)).__name__ == name]


def report_text():
    mw = FreeCADGui.getMainWindow()
    for w in mw.findChildren(QtGui.QTextEdit):
        if w.objectName() == "Report view":
            return w.toPlainText()
    return ""


def active():
    return {n: FreeCADGui.Command.get(n).isActive() for n in (ADD, CHECK)}


def select(doc, sk, subs):
    FreeCADGui.Selection.clearSelection()
    for s in subs:
        FreeCADGui.Selection.addSelection(doc.Name, sk.Name, s)
    pump(0.2)
    return [list(x.SubElementNames) for x in FreeCADGui.Selection.getSelectionEx()]


def add_trace(doc, sk, subs):
    picked = select(doc, sk, subs)
    before = set(o.Name for o in doc.Objects)
    undo0 = len(doc.UndoNames)
    is_active = FreeCADGui.Command.get(ADD).isActive()
    FreeCADGui.runCommand(ADD)
    pump(0.3)
    new = [o for o in of_type(doc, "Trace") if o.Name not in before]
    t = new[0] if new else None
    return t, {"picked": picked, "active": is_active, "dialogs": dialogs(),
               "undo_added": len(doc.UndoNames) - undo0, "created": t is not None,
               "status_bar": fcgui_inside.status_bar(),
               "edges": list(t.Edges) if t else None,
               "l2d": t.Length2D.Value if t else None, "status": t.Status if t else None}


def show_property(label):
    """Scroll the property editor to the row showing `label` (as FreeCAD displays the name)
    and select it; True if found."""
    mw = FreeCADGui.getMainWindow()
    for tree in mw.findChildren(QtGui.QTreeView):
        model = tree.model()
        if model is None:
            continue
        stack = [model.index(i, 0) for i in range(model.rowCount())]
        while stack:
            idx = stack.pop(0)
            if idx.data() == label and tree.isVisible():
                tree.setColumnWidth(0, 190)      # whole property names in the screenshot
                tree.scrollTo(idx, QtGui.QAbstractItemView.PositionAtCenter)
                tree.setCurrentIndex(idx)
                return True
            stack += [model.index(i, 0, idx) for i in range(model.rowCount(idx))]
    return False


def widen_combo_view(width=470):
    mw = FreeCADGui.getMainWindow()
    docks = [d for d in mw.findChildren(QtGui.QDockWidget) if d.objectName() == "Combo View"]
    if docks and hasattr(mw, "resizeDocks"):
        mw.resizeDocks(docks, [width], QtCore.Qt.Horizontal)


def set_report_visible(visible):
    for dock in FreeCADGui.getMainWindow().findChildren(QtGui.QDockWidget):
        if dock.objectName() == "Report view":
            dock.setVisible(visible)


def window_png(name):
    path = os.path.join(OUT, name + ".png")
    fcgui_inside.grab_screen(path)
    return path


def body(r):
    import demo_mold
    FreeCADGui.activateWorkbench("ImoldWorkbench")
    set_report_visible(True)
    doc = FreeCAD.newDocument("GuiTraceEdges")
    gdoc = FreeCADGui.getDocument(doc.Name)
    pump(0.2)
    r["active_empty"] = active()
    mold = demo_mold.add_demo_mold(doc)
    FreeCADGui.Selection.clearSelection()
    FreeCADGui.Selection.addSelection(mold)
    FreeCADGui.runCommand("Imold_NewFormingSetup")
    pump(0.3)
    setup = of_type(doc, "FormingSetup")[0]
    setup.MeshSize = 4.0
    doc.recompute()
    FreeCADGui.Selection.clearSelection()
    FreeCADGui.Selection.addSelection(setup)
    FreeCADGui.runCommand("Imold_NewSubstrateSketch")
    pump(0.5)
    sk = [o for o in doc.Objects if o.TypeId == "Sketcher::SketchObject"][0]
    ids = {}
    for key, cons, make in DRAWING:
        ids[key] = sk.addGeometry(make(), cons)
    doc.recompute()
    pump(0.3)
    r["ids"] = ids
    r["geometry_count"] = sk.GeometryCount
    r["in_edit"] = gdoc.getInEdit() is not None
    r["active_no_selection"] = active()
    r["active_vertex_only"] = (select(doc, sk, ["Vertex1"]), FreeCADGui.Command.get(ADD).isActive())

    # --- in sketch edit mode: Sketcher's names (geometry + 1)
    edit = lambda k: "Edge%d" % (ids[k] + 1)   # noqa: E731
    t_chain, r["edit_chain"] = add_trace(doc, sk, [edit("L1"), edit("B"), edit("L2")])
    if t_chain is not None:
        t_chain.Label = "EditModeChain"
    pump(0.3)
    set_report_visible(False)
    widen_combo_view()
    pump(0.5)
    r["edit_window_png"] = window_png("traces_edit_mode_window")
    set_report_visible(True)
    r["edit_view_png"] = os.path.join(OUT, "traces_edit_mode_view.png")
    gdoc.ActiveView.saveImage(r["edit_view_png"], 1200, 900, "White")
    r["edit_construction"] = add_trace(doc, sk, [edit("X")])[1]
    r["edit_out_of_range"] = add_trace(doc, sk, ["Edge%d" % (sk.GeometryCount + 3)])[1]
    # undo the edit-mode trace, then make it again (one Undo step each)
    n_traces = len(of_type(doc, "Trace"))
    doc.undo()
    doc.recompute()
    pump(0.3)
    r["undo_edit_chain"] = {"traces_before": n_traces, "traces_after": len(of_type(doc, "Trace"))}
    t_chain, r["edit_chain_again"] = add_trace(doc, sk, [edit("L1"), edit("B"), edit("L2")])
    t_chain.Label = "EditModeChain"

    # --- outside edit mode: the sketch Shape's names (construction left out)
    gdoc.resetEdit()
    doc.recompute()
    pump(0.5)
    r["in_edit_after_reset"] = gdoc.getInEdit() is not None
    to_local = sk.Placement.inverse()
    shape_names = {}
    for k, e in enumerate(sk.Shape.Edges):
        m = to_local.multVec(e.valueAt(0.5 * (e.FirstParameter + e.LastParameter)))
        shape_names[(round(m.x, 3), round(m.y, 3))] = "Edge%d" % (k + 1)
    r["shape_edge_count"] = len(sk.Shape.Edges)
    name_s = shape_names[(35.0, -49.0)]            # the mid point of S, from the drawing
    name_l1 = shape_names[(-55.0, -50.0)]
    r["shape_names"] = {"S": name_s, "L1": name_l1}
    t_s, r["outside_single"] = add_trace(doc, sk, [name_s])
    if t_s is not None:
        t_s.Label = "OutsideS"
    r["outside_unconnected"] = add_trace(doc, sk, [name_l1, name_s])[1]
    FreeCADGui.Selection.clearSelection()
    FreeCADGui.Selection.addSelection(sk)
    pump(0.2)
    r["active_whole_sketch"] = FreeCADGui.Command.get(ADD).isActive()
    doc.recompute()

    # --- Check design: active with traces, no Undo step
    FreeCADGui.Selection.clearSelection()
    pump(0.2)
    undo0 = list(doc.UndoNames)
    r["active_with_traces"] = active()
    FreeCADGui.runCommand(CHECK)
    pump(0.5)
    r["check"] = {"undo_before": undo0, "undo_after": list(doc.UndoNames),
                  "status_bar": fcgui_inside.status_bar(), "dialogs": dialogs()}
    # a screenshot of the trace's properties (Edges in edit-mode numbers)
    for o in doc.Objects:
        if o.ViewObject is not None:
            o.ViewObject.Visibility = o.Name in (setup.SubstrateMesh.Name, setup.FormedMesh.Name,
                                                 sk.Name, t_chain.Name, t_s.Name)
    FreeCADGui.Selection.clearSelection()
    FreeCADGui.Selection.addSelection(t_chain)
    set_report_visible(False)
    widen_combo_view()
    gdoc.ActiveView.viewTop()
    FreeCADGui.SendMsgToActiveView("ViewFit")
    pump(0.8)
    r["props_row_shown"] = show_property("Edges")
    pump(0.5)
    r["props_png"] = window_png("traces_edges_properties")
    set_report_visible(True)

    # --- delete S in Sketcher (edit mode, the Delete command): its trace errors, one line
    FreeCADGui.Selection.clearSelection()
    gdoc.setEdit(sk.Name)
    pump(0.5)
    log0 = len(report_text())
    select(doc, sk, [edit("S")])
    undo1 = len(doc.UndoNames)
    FreeCADGui.runCommand("Std_Delete")
    pump(0.3)
    deleted_by_command = sk.GeometryCount == r["geometry_count"] - 1
    if not deleted_by_command:          # fall back to what the command does
        doc.openTransaction("Delete")
        sk.delGeometry(ids["S"])
        doc.commitTransaction()
    doc.recompute()
    pump(0.3)
    gdoc.resetEdit()
    doc.recompute()
    pump(0.5)
    r["deleted"] = {"by_command": deleted_by_command, "undo_added": len(doc.UndoNames) - undo1,
                    "status": t_s.Status, "reasons": list(t_s.Reasons), "stale": t_s.Stale,
                    "state": list(t_s.State), "color": list(t_s.StatusColor)[:3],
                    "line_colors": sorted(set(tuple(round(x, 2) for x in c[:3])
                                              for c in t_s.ViewObject.LineColorArray)),
                    "report": report_text()[log0:], "dialogs": dialogs(),
                    "chain": {"status": t_chain.Status, "edges": list(t_chain.Edges),
                              "l2d": t_chain.Length2D.Value}}
    FreeCADGui.Selection.clearSelection()
    FreeCADGui.Selection.addSelection(t_s)
    pump(0.8)
    r["error_row_shown"] = show_property("Status")
    pump(0.5)
    r["error_png"] = window_png("traces_edge_deleted")
    r["ok"] = True


fcgui_inside.start(body)
