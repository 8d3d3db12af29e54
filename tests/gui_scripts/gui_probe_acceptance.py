"""Runs INSIDE the FreeCAD GUI (started by tests/gui/test_gui_acceptance.py under Xvfb).

Issue 11's acceptance walkthrough on a fresh document with a STEP mold brought in through
File > Import (ImportGui): New forming setup, the setup task panel (margin 0 refused before any
recompute, "2 cm" typed, Cancel), undo/redo of the edit, a substrate sketch and a trace, a
deleted sketch edge and its undo, Check design, the colour bar and a bad colour range, the
property precision of Alpha, a second setup on the same mold, a parametric calibration mold,
Undo / Redo of Add trace and where the tree puts the trace, save and reopen. Each step records what it saw (one failing step does not hide the others);
the pytest side asserts. Output folder: $IMOLD_GUI_OUT.
"""

import os
import sys
import time
import traceback

sys.path.insert(0, os.path.join(os.environ["IMOLD_REPO"], "tools"))
import fcgui_inside  # noqa: E402

import FreeCAD  # noqa: E402
import FreeCADGui  # noqa: E402
import Part  # noqa: E402
from PySide import QtGui  # noqa: E402

OUT = os.environ["IMOLD_GUI_OUT"]
STEP = os.path.join(os.environ["IMOLD_REPO"], "bench", "out", "molds", "boss_box.step")
V = FreeCAD.Vector
pump = fcgui_inside.pump


def of_type(doc, name):
    return [o for o in doc.Objects if type(getattr(o, "Proxy", None)).__name__ == name]


def report_text():
    for w in FreeCADGui.getMainWindow().findChildren(QtGui.QTextEdit):
        if w.objectName() == "Report view":
            return w.toPlainText()
    return ""


def window_png(name):
    path = os.path.join(OUT, name + ".png")
    fcgui_inside.grab_screen(path)
    return path


tree_children = fcgui_inside.tree_children


def property_text(label):
    """The property editor's value column for the row named ``label`` (the selected object)."""
    for tree in FreeCADGui.getMainWindow().findChildren(QtGui.QTreeView):
        model = tree.model()
        if model is None or not tree.isVisible():
            continue
        stack = [model.index(i, 0) for i in range(model.rowCount())]
        while stack:
            idx = stack.pop(0)
            if idx.data() == label:
                return model.index(idx.row(), 1, idx.parent()).data()
            stack += [model.index(i, 0, idx) for i in range(model.rowCount(idx))]
    return None


def setup_state(s):
    return {"state": list(s.State), "status": s.StatusMessage, "stale": bool(s.ResultsStale),
            "stamp": s.SolveStamp, "margin": float(s.Margin.Value),
            "mesh_size": float(s.MeshSize.Value), "alpha": float(s.Alpha),
            "thickness": float(s.Thickness.Value) if hasattr(s, "Thickness") else None,
            "material": str(getattr(s, "Material", "")), "triangles": s.Triangles}


def step(r, name, fn):
    """r[name] = fn() with the time it took; a raising step records its traceback instead."""
    t = time.perf_counter()
    try:
        out = fn()
    except Exception:
        out = {"error": traceback.format_exc()}
        FreeCAD.Console.PrintLog("acceptance step %s: %s\n" % (name, out["error"]))
    if isinstance(out, dict):
        out.setdefault("seconds", round(time.perf_counter() - t, 2))
    r[name] = out
    return out


def find_panel():
    """The FormingSetupTaskPanel on screen: found through the task dialog's form widget."""
    import gc
    from ImoldWorkbench.taskpanels import task_forming_setup as tfs
    live = [o for o in gc.get_objects() if isinstance(o, tfs.FormingSetupTaskPanel)]
    shown = [p for p in live if p.form.isVisible()]
    return shown[-1] if shown else None


def type_into(panel, name, text):
    kind, w, _ = panel.widgets[name]
    edit = w.findChild(QtGui.QLineEdit) if kind in ("length", "float") else None
    if edit is not None:
        edit.selectAll()
        edit.setText(text)
        edit.textEdited.emit(text)
    pump(0.1)


def open_setup_panel(setup):
    """Select ``setup``, open its task panel as the user does; the panel widget (or None)."""
    FreeCADGui.Selection.clearSelection()
    FreeCADGui.Selection.addSelection(setup)
    FreeCADGui.runCommand("Imold_EditFormingSetup")
    pump(0.5)
    return find_panel()


def press(button_role):
    """Press OK or Cancel of the task dialog as the user does (the dialog's own buttons)."""
    # 0.20 shows the task dialog in the Combo View, 1.0 in a dock of its own ("Tasks")
    boxes = FreeCADGui.getMainWindow().findChildren(QtGui.QDialogButtonBox)
    for box in boxes:
        b = box.button(button_role)
        if b is not None and b.isVisible():
            b.click()
            pump(0.5)
            return True
    return False


def body(r):
    FreeCADGui.activateWorkbench("ImoldWorkbench")
    for dock in FreeCADGui.getMainWindow().findChildren(QtGui.QDockWidget):
        if dock.objectName() == "Report view":
            dock.setVisible(True)
    doc = FreeCAD.newDocument("Acceptance")
    doc.UndoMode = 1
    gdoc = FreeCADGui.getDocument(doc.Name)
    pump(0.3)
    import ImportGui
    ImportGui.insert(STEP, doc.Name)
    doc.recompute()
    pump(0.3)
    solids = [o for o in doc.Objects if hasattr(o, "Shape") and o.Shape.Solids]
    mold = solids[0]
    r["imported"] = {"objects": [o.TypeId for o in doc.Objects], "mold": mold.Label}
    FreeCADGui.SendMsgToActiveView("ViewFit")

    # 1. New forming setup on the imported solid
    def new_setup():
        FreeCADGui.Selection.clearSelection()
        r0 = FreeCADGui.Command.get("Imold_NewFormingSetup").isActive()
        FreeCADGui.Selection.addSelection(mold)
        pump(0.3)
        r1 = FreeCADGui.Command.get("Imold_NewFormingSetup").isActive()
        undo0 = len(doc.UndoNames)
        FreeCADGui.runCommand("Imold_NewFormingSetup")
        pump(0.5)
        s = of_type(doc, "FormingSetup")[0]
        return dict(setup_state(s), active_without=r0, active_with=r1, name=s.Name,
                    label=s.Label, undo_added=len(doc.UndoNames) - undo0,
                    undo_names=list(doc.UndoNames), dialogs=fcgui_inside.take_dialogs(),
                    tree=tree_children(s.Label), group=[o.Label for o in s.Group]
                    if hasattr(s, "Group") else None)
    step(r, "new_setup", new_setup)
    setup = of_type(doc, "FormingSetup")[0]
    if setup.MeshSize.Value < 3.0:
        setup.MeshSize = 3.0         # coarse: the walkthrough is about the GUI, not the map
        doc.recompute()

    # 2. the task panel: margin 0 refused before any recompute, then "2 cm", then Cancel
    def panel_margin0():
        log0 = len(report_text())
        before = setup_state(setup)
        undo0 = list(doc.UndoNames)
        panel = open_setup_panel(setup)
        out = {"panel": panel is not None}
        if panel is None:
            return out
        type_into(panel, "Margin", "0")
        out["field_error"] = panel.errors["Margin"].text()
        out["field_error_visible"] = panel.errors["Margin"].isVisible()
        out["png"] = window_png("acceptance_panel_margin0")
        out["ok_pressed"] = press(QtGui.QDialogButtonBox.Ok)
        pump(0.5)
        out["dialogs"] = fcgui_inside.take_dialogs()
        out["still_open"] = FreeCADGui.Control.activeDialog()
        out["after"] = setup_state(setup)
        out["before"] = before
        out["undo_same"] = list(doc.UndoNames) == undo0
        out["report"] = report_text()[log0:]
        # then the user types a length with its unit and presses OK
        type_into(panel, "Margin", "3 cm")
        out["field_error_2cm"] = panel.errors["Margin"].text()
        out["ok2_pressed"] = press(QtGui.QDialogButtonBox.Ok)
        pump(0.5)
        out["dialogs2"] = fcgui_inside.take_dialogs()
        out["open_after_2cm"] = FreeCADGui.Control.activeDialog()
        out["after_2cm"] = setup_state(setup)
        out["undo_after_2cm"] = list(doc.UndoNames)
        out["in_edit"] = gdoc.getInEdit() is not None
        return out
    step(r, "panel_margin", panel_margin0)

    def panel_cancel():
        before = setup_state(setup)
        undo0 = list(doc.UndoNames)
        panel = open_setup_panel(setup)
        type_into(panel, "MeshSize", "5")
        type_into(panel, "Margin", "35")
        out = {"pressed": press(QtGui.QDialogButtonBox.Cancel)}
        pump(0.3)
        out.update(after=setup_state(setup), before=before,
                   undo_same=list(doc.UndoNames) == undo0,
                   open_after=FreeCADGui.Control.activeDialog(),
                   in_edit=gdoc.getInEdit() is not None, dialogs=fcgui_inside.take_dialogs())
        return out
    step(r, "panel_cancel", panel_cancel)

    # 3. undo / redo of the panel's edit
    def undo_redo():
        out = {"undo_names": list(doc.UndoNames), "before": setup_state(setup)}
        doc.undo()
        t = time.perf_counter()
        doc.recompute()
        out["undo_recompute_s"] = time.perf_counter() - t
        pump(0.3)
        out["after_undo"] = setup_state(setup)
        out["redo_names"] = list(doc.RedoNames)
        doc.redo()
        t = time.perf_counter()
        doc.recompute()
        out["redo_recompute_s"] = time.perf_counter() - t
        pump(0.3)
        out["after_redo"] = setup_state(setup)
        return out
    step(r, "undo_redo", undo_redo)

    # 3b. Esc while the panel's OK recomputes (a finer mesh): cancelled, old results kept
    def panel_esc():
        from ImoldWorkbench.app import progress
        from PySide import QtCore
        before = setup_state(setup)
        undo0 = list(doc.UndoNames)
        log0 = len(report_text())
        panel = open_setup_panel(setup)
        type_into(panel, "MeshSize", "1.2")
        seen = {}

        def tick():
            sp = progress._ACTIVE[-1] if progress._ACTIVE else None
            if sp is not None and sp.current == "mesh" and "esc" not in seen:
                seen["esc"] = sp.text
                QtGui.QApplication.postEvent(FreeCADGui.getMainWindow(), QtGui.QKeyEvent(
                    QtCore.QEvent.KeyPress, QtCore.Qt.Key_Escape, QtCore.Qt.NoModifier))
        timer = QtCore.QTimer()
        timer.timeout.connect(tick)
        timer.start(20)
        out = {"pressed": press(QtGui.QDialogButtonBox.Ok)}
        timer.stop()
        pump(0.5)
        out.update(esc_during=seen.get("esc"), after=setup_state(setup), before=before,
                   undo_before=undo0, undo_after=list(doc.UndoNames),
                   open_after=FreeCADGui.Control.activeDialog(),
                   dialogs=fcgui_inside.take_dialogs(), report=report_text()[log0:],
                   status_bar=fcgui_inside.status_bar())
        if out["open_after"]:
            out["png"] = window_png("acceptance_panel_esc")
            press(QtGui.QDialogButtonBox.Cancel)
            pump(0.3)
        out["after_close"] = setup_state(setup)
        return out
    step(r, "panel_esc", panel_esc)

    # 4. a substrate sketch with a line on the skirt, a trace on it (outside edit mode)
    def sketch_trace():
        FreeCADGui.Selection.clearSelection()
        FreeCADGui.Selection.addSelection(setup)
        FreeCADGui.runCommand("Imold_NewSubstrateSketch")
        pump(0.5)
        sk = [o for o in doc.Objects if o.TypeId == "Sketcher::SketchObject"][0]
        out = {"tree_after_new_sketch": tree_children(setup.Label),
               "sketch_links_setup": getattr(sk, "ImoldSetup", None) == setup}
        umin, umax, vmin, vmax = list(setup.SheetFrame)
        x0, x1 = umin + 5.0, umin + 0.4 * (umax - umin)      # on the skirt, inside the frame
        y = vmin + 4.0
        sk.addGeometry(Part.LineSegment(V(x0, y + 10, 0), V(x1, y + 10, 0)), True)
        sk.addGeometry(Part.LineSegment(V(x0, y, 0), V(x1, y, 0)), False)
        sk.addGeometry(Part.LineSegment(V(x1, y, 0), V(x1, y + 6, 0)), False)
        doc.recompute()
        gdoc.resetEdit()
        doc.recompute()
        pump(0.4)
        FreeCADGui.Selection.clearSelection()
        FreeCADGui.Selection.addSelection(doc.Name, sk.Name, "Edge1")
        FreeCADGui.Selection.addSelection(doc.Name, sk.Name, "Edge2")
        pump(0.2)
        out.update({"add_active": FreeCADGui.Command.get("Imold_AddTrace").isActive(),
                    "sketch": sk.Name, "line": [x0, x1, y], "frame": list(setup.SheetFrame)})
        FreeCADGui.runCommand("Imold_AddTrace")
        pump(0.3)
        doc.recompute()
        t = of_type(doc, "Trace")
        out["traces"] = len(t)
        if t:
            out.update(edges=list(t[0].Edges), status=t[0].Status, l2d=t[0].Length2D.Value,
                       trace=t[0].Name)
        out["dialogs"] = fcgui_inside.take_dialogs()
        out["status_bar"] = fcgui_inside.status_bar()
        out["tree"] = tree_children(setup.Label)
        return out
    step(r, "trace", sketch_trace)

    # 5. Check design: no undo step
    def check():
        FreeCADGui.Selection.clearSelection()
        pump(0.3)
        undo0 = list(doc.UndoNames)
        a = FreeCADGui.Command.get("Imold_CheckDesign").isActive()
        FreeCADGui.runCommand("Imold_CheckDesign")
        pump(0.5)
        return {"active": a, "undo_same": list(doc.UndoNames) == undo0,
                "tree": tree_children(setup.Label),
                "status_bar": fcgui_inside.status_bar(), "dialogs": fcgui_inside.take_dialogs()}
    step(r, "check", check)

    # 6. a deleted sketch edge: ERROR with one line; Undo brings the trace back to PASS
    def deleted_edge():
        tr = of_type(doc, "Trace")[0]
        sk = doc.getObject(r["trace"]["sketch"])
        log0 = len(report_text())
        gone = r["trace"]["edges"][-1] - 1       # Edges are edit-mode numbers: geometry + 1
        doc.openTransaction("Delete edge")
        sk.delGeometry(gone)
        doc.commitTransaction()
        doc.recompute()
        pump(0.4)
        out = {"status": tr.Status, "reasons": list(tr.Reasons), "state": list(tr.State),
               "deleted_geometry": gone, "stale": bool(getattr(tr, "Stale", False)),
               "report": report_text()[log0:], "dialogs": fcgui_inside.take_dialogs(),
               "status_bar": fcgui_inside.status_bar(),
               "line_colors": sorted(set(tuple(round(x, 2) for x in c[:3])
                                         for c in tr.ViewObject.LineColorArray)),
               "stale_color": list(tr.StatusColor)[:3]}
        FreeCADGui.Selection.clearSelection()
        FreeCADGui.Selection.addSelection(tr)
        pump(0.5)
        out["png"] = window_png("acceptance_deleted_edge")
        doc.undo()
        doc.recompute()
        pump(0.4)
        out["after_undo"] = {"status": tr.Status, "edges": list(tr.Edges),
                             "state": list(tr.State), "geometry": sk.GeometryCount,
                             "status_bar": fcgui_inside.status_bar()}
        return out
    step(r, "deleted_edge", deleted_edge)

    # 7. the property editor's Alpha (significant digits) and the colour bar, bad range
    def view_props():
        from ImoldWorkbench.gui.color_bar import ColorBarNode
        setup.Alpha = 0.2143
        FreeCADGui.Selection.clearSelection()
        FreeCADGui.Selection.addSelection(setup)
        pump(0.6)
        out = {"alpha_text": property_text("Alpha"), "tolerance_text": property_text("Tolerance")}
        view = gdoc.ActiveView
        node = ColorBarNode.of_view(view, create=False)
        out["bar"] = None if node is None else [s["title"] for s in node.specs]
        out["bar_range"] = None if node is None else [node.specs[0]["lo"], node.specs[0]["hi"]]
        import numpy as np
        from ImoldWorkbench.app import color_fields
        from ImoldWorkbench.objects.stored_map import get_forming_map
        v = color_fields.field_values(get_forming_map(setup), "Areal stretch")
        bad = np.asarray(list(setup.UnreliableFacets), dtype=int)
        keep = np.ones(len(v), dtype=bool)
        keep[bad] = False
        out["areal"] = {"all_max": float(v.max()), "reliable_max": float(v[keep].max()),
                        "unreliable": int(len(bad)), "min": float(min(1.0, v[keep].min()))}
        vo = setup.ViewObject
        out["fields"] = list(vo.getEnumerationsOfProperty("ColorField"))
        log0 = len(report_text())
        vo.ColorRangeAuto = False
        vo.ColorRangeMin, vo.ColorRangeMax = 2.0, 1.0
        pump(0.4)
        out["bad_range"] = {"report": report_text()[log0:], "min": vo.ColorRangeMin,
                            "max": vo.ColorRangeMax, "dialogs": fcgui_inside.take_dialogs()}
        vo.ColorRangeAuto = True
        return out
    step(r, "view", view_props)
    doc.recompute()

    # 8. a second setup on the same mold: one shown at a time
    def second():
        FreeCADGui.Selection.clearSelection()
        FreeCADGui.Selection.addSelection(mold)
        FreeCADGui.runCommand("Imold_NewFormingSetup")
        pump(0.5)
        ss = of_type(doc, "FormingSetup")
        shown = [[m.Name for m in (x.FormedMesh, x.SubstrateMesh) if m.ViewObject.Visibility]
                 for x in ss]
        from ImoldWorkbench.gui.color_bar import ColorBarNode
        tr = of_type(doc, "Trace")[0]
        sk = doc.getObject(r["trace"]["sketch"])
        drawn = lambda: [bool(o.ViewObject.Visibility)                             # noqa
                         for o in (tr, tr.HotSpotMarkers, sk)]
        node = ColorBarNode.of_view(gdoc.ActiveView, create=False)
        out = {"setups": len(ss), "shown": shown, "dialogs": fcgui_inside.take_dialogs(),
               "bar": None if node is None else [t["title"] for t in node.specs],
               "trace_shown": drawn(), "png": window_png("acceptance_second_setup")}
        # the user shows the first setup again (Space): its meshes and trace come back
        setup.ViewObject.Visibility = True
        pump(0.5)
        out["back"] = {"shown": [[m.Name for m in (x.FormedMesh, x.SubstrateMesh)
                                  if m.ViewObject.Visibility] for x in ss],
                       "trace_shown": drawn()}
        # a recompute of the shown setup leaves a trace the user hid hidden
        tr.ViewObject.Visibility = False
        setup.touch()
        doc.recompute()
        pump(0.5)
        out["user_hidden_after_recompute"] = drawn()
        tr.ViewObject.Visibility = True
        return out
    step(r, "second_setup", second)

    # 8b. a calibration mold: parametric (a size edited, recomputed, undone)
    def calibration():
        from ImoldWorkbench.objects import calibration_mold as cm
        FreeCADGui.Selection.clearSelection()
        FreeCADGui.runCommand("Imold_InsertCalibrationMold")
        pump(0.5)
        out = {"dialog": FreeCADGui.Control.activeDialog()}
        out["ok_pressed"] = press(QtGui.QDialogButtonBox.Ok)
        pump(0.5)
        molds = [o for o in doc.Objects if cm.is_calibration_mold_object(o)]
        out["molds"] = len(molds)
        if not molds:
            return out
        m = molds[0]
        size = lambda: round(m.Shape.BoundBox.ZLength, 4)      # noqa: E731
        out["kind"] = m.Kind
        h_prop = "Height" if m.Kind == "pyramid" else "Radius"
        out["prop"] = h_prop
        out["z0"] = size()
        out["value0"] = float(getattr(m, h_prop).Value)
        doc.openTransaction("Edit calibration mold")
        setattr(m, h_prop, getattr(m, h_prop).Value + 5.0)
        doc.commitTransaction()
        doc.recompute()
        out["z1"] = size()
        doc.undo()
        doc.recompute()
        out["z_undo"] = size()
        out["value_undo"] = float(getattr(m, h_prop).Value)
        log0 = len(report_text())
        setattr(m, h_prop, -3.0 if h_prop == "Height" else 0.0)
        doc.recompute()
        pump(0.3)
        out["bad"] = {"status": m.Status, "z": size(), "state": list(m.State),
                      "report": report_text()[log0:], "dialogs": fcgui_inside.take_dialogs()}
        setattr(m, h_prop, out["value0"])
        doc.recompute()
        out["tips"] = {n: m.getDocumentationOfProperty(n) for n in m.PropertiesList
                       if m.getGroupOfProperty(n) == cm.GROUP}
        return out
    step(r, "calibration", calibration)

    # 9. save and reopen: states, edges, tree, colour bar
    def reopen():
        path = os.path.join(OUT, "acceptance.FCStd")
        before = {o.Name: list(o.State) for o in doc.Objects}
        edges = [list(t.Edges) for t in of_type(doc, "Trace")]
        doc.saveAs(path)
        name = doc.Name
        FreeCAD.closeDocument(name)
        pump(0.3)
        d2 = FreeCAD.openDocument(path)
        pump(0.8)
        s2 = [o for o in of_type(d2, "FormingSetup") if o.Name == setup_name][0]
        from ImoldWorkbench.gui.color_bar import ColorBarNode
        view = FreeCADGui.getDocument(d2.Name).ActiveView
        FreeCADGui.SendMsgToActiveView("ViewFit")
        pump(0.5)
        node = ColorBarNode.of_view(view, create=False)
        out = {"states": {o.Name: list(o.State) for o in d2.Objects}, "states_before": before,
               "edges": [list(t.Edges) for t in of_type(d2, "Trace")], "edges_before": edges,
               "setup": setup_state(s2), "tree": tree_children(s2.Label),
               "bar": None if node is None else [s["title"] for s in node.specs],
               "dialogs": fcgui_inside.take_dialogs(),
               "png": window_png("acceptance_reopened")}
        return out
    # 8c. Undo and Redo of Add trace: where the trace is in the tree then
    def redo_tree():
        from ImoldWorkbench.gui.doc_commands import refresh_setup_items
        out = {"undo_names": list(doc.UndoNames), "tree_before": tree_children(setup.Label)}
        while doc.UndoNames and doc.UndoNames[0] != "Add trace":
            doc.undo()
        doc.undo()
        doc.recompute()
        pump(0.4)
        out["traces_after_undo"] = len(of_type(doc, "Trace"))
        out["tree_after_undo"] = tree_children(setup.Label)
        doc.redo()                       # Add trace alone
        doc.recompute()
        pump(0.4)
        out["traces_after_redo"] = len(of_type(doc, "Trace"))
        out["claimed_after_redo"] = [o.Name for o in setup.ViewObject.Proxy.claimChildren()]
        out["tree_after_redo_as_is"] = tree_children(setup.Label)    # Edit > Redo alone
        refresh_setup_items(doc)
        pump(0.4)
        out["tree_after_redo"] = tree_children(setup.Label)
        out["doc_items_after_redo"] = tree_children(doc.Label)
        # with gui/tree_refresh's observer (proposed for InitGui): Undo, then Edit > Redo alone
        from ImoldWorkbench.gui import tree_refresh
        tree_refresh.install()
        doc.undo()
        doc.recompute()
        pump(0.4)
        out["observer_tree_after_undo"] = tree_children(setup.Label)
        doc.redo()
        doc.recompute()
        pump(0.4)
        out["observer_tree_after_redo"] = tree_children(setup.Label)
        while doc.RedoNames:             # then the second setup and the calibration mold
            doc.redo()
        doc.recompute()
        pump(0.4)
        out["tree_after_redo_all"] = tree_children(setup.Label)
        out["setups_after_redo_all"] = len(of_type(doc, "FormingSetup"))
        return out
    step(r, "redo_tree", redo_tree)

    setup_name = setup.Name
    step(r, "reopen", reopen)
    r["ok"] = True


fcgui_inside.start(body)
