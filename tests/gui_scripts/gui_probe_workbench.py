"""Runs INSIDE the FreeCAD GUI (started by tests/gui/test_gui_workbench.py under Xvfb).

Drives the iMold workbench as a user would and records what it sees in a JSON file; the pytest
side makes the assertions. Output folder: $IMOLD_GUI_OUT.
"""

import os
import sys

sys.path.insert(0, os.path.join(os.environ["IMOLD_REPO"], "tools"))
import fcgui_inside  # noqa: E402

import FreeCAD  # noqa: E402
import FreeCADGui  # noqa: E402
import Part  # noqa: E402
from PySide import QtGui  # noqa: E402

OUT = os.environ["IMOLD_GUI_OUT"]
CMD = "Imold_NewFormingSetup"


def setups_of(doc):
    return [o for o in doc.Objects
            if type(getattr(o, "Proxy", None)).__name__ == "FormingSetup"]


def body(r):
    wbs = FreeCADGui.listWorkbenches()
    r["workbenches"] = sorted(wbs)
    wb = wbs.get("ImoldWorkbench")
    r["icon"] = getattr(wb, "Icon", None)
    r["menu_text"] = getattr(wb, "MenuText", None)
    FreeCADGui.activateWorkbench("ImoldWorkbench")
    fcgui_inside.pump(0.3)
    r["active_workbench"] = FreeCADGui.activeWorkbench().name()

    mw = FreeCADGui.getMainWindow()
    r["toolbars"] = {tb.windowTitle(): [a.text() for a in tb.actions()]
                     for tb in mw.findChildren(QtGui.QToolBar) if tb.windowTitle() == "iMold"}
    r["toolbar_visible"] = [tb.isVisible() for tb in mw.findChildren(QtGui.QToolBar)
                            if tb.windowTitle() == "iMold"]
    r["menus"] = {a.text().replace("&", ""): [b.text() for b in a.menu().actions()]
                  for a in mw.menuBar().actions() if a.menu() is not None
                  and a.text().replace("&", "") == "iMold"}

    doc = FreeCAD.newDocument("ImoldGuiTest")
    fcgui_inside.pump(0.3)

    # 1. nothing selected: the command is greyed out (running it does nothing), no new object
    FreeCADGui.Selection.clearSelection()
    n0 = len(doc.Objects)
    fcgui_inside.pump(0.3)
    active = FreeCADGui.Command.get(CMD).isActive()
    FreeCADGui.runCommand(CMD)
    fcgui_inside.pump(0.5)
    r["no_selection"] = {"objects_before": n0, "objects_after": len(doc.Objects),
                         "dialogs": list(fcgui_inside.DIALOGS), "active": active}
    del fcgui_inside.DIALOGS[:]

    # 2. a face (no solid) selected: a message, no new object
    plane = doc.addObject("Part::Plane", "NotASolid")
    plane.Length = plane.Width = 10
    doc.recompute()
    FreeCADGui.Selection.clearSelection()
    FreeCADGui.Selection.addSelection(plane)
    n0 = len(doc.Objects)
    fcgui_inside.pump(0.3)
    active = FreeCADGui.Command.get(CMD).isActive()
    FreeCADGui.runCommand(CMD)
    fcgui_inside.pump(0.5)
    r["face_selected"] = {"objects_before": n0, "objects_after": len(doc.Objects),
                          "dialogs": list(fcgui_inside.DIALOGS), "active": active}
    del fcgui_inside.DIALOGS[:]
    # the command's own message when run anyway (e.g. from a macro): the reason, no object
    from ImoldWorkbench.Commands.cmd_forming_setup import NewFormingSetup
    NewFormingSetup().Activated()
    fcgui_inside.pump(0.3)
    r["face_selected"]["activated_dialogs"] = list(fcgui_inside.DIALOGS)
    r["face_selected"]["objects_after_activated"] = len(doc.Objects)
    del fcgui_inside.DIALOGS[:]
    doc.removeObject(plane.Name)
    doc.recompute()

    # 3. the mold selected: a hemisphere R30 standing on z = 0 (base face planar, facing -Z)
    dome = Part.makeSphere(30.0).common(Part.makeBox(80, 80, 40, FreeCAD.Vector(-40, -40, 0)))
    mold = doc.addObject("Part::Feature", "Mold")
    mold.Shape = dome
    doc.recompute()
    r["mold"] = {"solids": len(mold.Shape.Solids), "volume": mold.Shape.Volume}
    doc.UndoMode = 1
    FreeCADGui.Selection.clearSelection()
    FreeCADGui.Selection.addSelection(mold)
    names0 = [o.Name for o in doc.Objects]
    FreeCADGui.runCommand(CMD)
    fcgui_inside.pump(0.5)
    # What the command recorded (echoed to the Python console, as in a recorded macro).
    console = [w for w in FreeCADGui.getMainWindow().findChildren(QtGui.QPlainTextEdit)
               if w.objectName() == "Python console"]
    r["recorded"] = [line[4:] for line in (console[0].toPlainText().splitlines() if console else [])
                     if line.startswith(">>> ") and ("imold_api" in line
                                                     or line.endswith(".recompute()"))]
    r["mold_selected_dialogs"] = list(fcgui_inside.DIALOGS)
    r["status_bar_after_create"] = fcgui_inside.status_bar()    # the earlier error replaced
    del fcgui_inside.DIALOGS[:]
    new = [o for o in doc.Objects if o.Name not in names0]
    setups = setups_of(doc)
    r["created"] = sorted(o.TypeId for o in new)
    r["setups"] = len(setups)
    if setups:
        s = setups[0]
        fm, sm = s.FormedMesh, s.SubstrateMesh
        r["setup"] = {
            "name": s.Name, "state": list(s.State), "mold": s.Mold.Name if s.Mold else None,
            "status": s.StatusMessage, "triangles": s.Triangles, "iterations": s.Iterations,
            "converged": s.Converged, "max_stretch": s.MaxStretch, "min_stretch": s.MinStretch,
            "alpha": s.Alpha, "solved_alpha": s.SolvedAlpha, "stamp": s.SolveStamp,
            "formed_facets": fm.Mesh.CountFacets if fm else 0,
            "substrate_facets": sm.Mesh.CountFacets if sm else 0,
            "formed_points": fm.Mesh.CountPoints if fm else 0,
            "substrate_points": sm.Mesh.CountPoints if sm else 0,
            "formed_colors": len(getattr(fm, "FaceColors", []) or []) if fm else 0,
            "formed_coloring": bool(fm.ViewObject.Coloring) if fm else False,
            "substrate_zrange": [sm.Mesh.BoundBox.ZMin, sm.Mesh.BoundBox.ZMax] if sm else None,
            "selected": [o.Name for o in FreeCADGui.Selection.getSelection()],
        }
        # Screenshots: the 3D view rendered offscreen, and the whole window from the X server.
        FreeCADGui.ActiveDocument.ActiveView.viewIsometric()
        FreeCADGui.SendMsgToActiveView("ViewFit")
        fcgui_inside.pump(1.0)
        view_png = os.path.join(OUT, "gui_workbench_view.png")
        FreeCADGui.ActiveDocument.ActiveView.saveImage(view_png, 1200, 900, "White")
        r["view_png"] = view_png
        window_png = os.path.join(OUT, "gui_workbench_window.png")
        r["window_png"] = fcgui_inside.grab_screen(window_png)

        # 4. the task panel: change Alpha, OK -> recomputed with the new alpha (one transaction)
        from ImoldWorkbench.taskpanels.task_forming_setup import FormingSetupTaskPanel
        panel = FormingSetupTaskPanel(s)
        r["panel_fields"] = sorted(panel.widgets)
        panel.widgets["Alpha"][1].setValue(0.5)
        FreeCADGui.Control.showDialog(panel)
        ok = panel.accept()
        fcgui_inside.pump(0.3)
        r["panel"] = {"accepted": ok, "alpha": s.Alpha, "solved_alpha": s.SolvedAlpha,
                      "stamp_changed": s.SolveStamp != r["setup"]["stamp"],
                      "state": list(s.State), "dialog_open": bool(FreeCADGui.Control.activeDialog())}

        # 4a. bad edits: refused before anything is written (panel stays open), or rolled back
        # when the recompute fails (the previous values and meshes stay, no undo step)
        bad = {}
        undo0 = len(doc.UndoNames)
        facets0 = s.FormedMesh.Mesh.CountFacets
        for label, name, value in (("mesh0", "MeshSize", 0.0), ("baseface", "BaseFace", 999)):
            del fcgui_inside.DIALOGS[:]
            pnl = FormingSetupTaskPanel(s)
            kind, w, _ = pnl.widgets[name]
            w.setValue(value)
            FreeCADGui.Control.showDialog(pnl)
            ok_bad = pnl.accept()
            fcgui_inside.pump(0.3)
            bad[label] = {"accepted": ok_bad, "dialog_open": bool(FreeCADGui.Control.activeDialog()),
                          "dialogs": list(fcgui_inside.DIALOGS), "state": list(s.State),
                          "mesh_size": float(s.MeshSize.Value), "base_face": s.BaseFace,
                          "undo_added": len(doc.UndoNames) - undo0,
                          "facets": s.FormedMesh.Mesh.CountFacets}
            pnl.reject()
            fcgui_inside.pump(0.2)
        bad["facets0"] = facets0
        # only the frame inputs of the current FrameMode are editable
        pnl = FormingSetupTaskPanel(s)
        fm_combo = pnl.widgets["FrameMode"][1]
        en = {"margin_mode": {n: pnl.widgets[n][1].isEnabled() for n in ("Margin", "SheetWidth")}}
        fm_combo.setCurrentIndex(fm_combo.findText("SheetSize"))
        en["sheet_mode"] = {n: pnl.widgets[n][1].isEnabled() for n in ("Margin", "SheetWidth")}
        bad["enabled"] = en
        r["bad_edits"] = bad
        del fcgui_inside.DIALOGS[:]     # recorded above; later steps count their own

        # 4c. the recompute shows its stages in FreeCAD's progress bar too (it is ignored
        # inside doc.recompute, whose own "Recompute..." bar runs; the status-bar stages come
        # from gui.recompute_feedback, see test_gui_setup_feedback); an abort there (simulated:
        # the bar's next() raises as FreeCAD's does) cancels and keeps the previous results
        real_indicator = FreeCAD.Base.ProgressIndicator
        calls = {"start": [], "next": 0, "stop": 0}

        class AbortingIndicator:
            def start(self, text, steps):
                calls["start"].append((text, steps))

            def next(self, can_abort=False):
                calls["next"] += 1
                if calls["next"] >= 2 and can_abort:
                    raise RuntimeError("aborted by user")

            def stop(self):
                calls["stop"] += 1
        stamp0, facets0 = s.SolveStamp, s.FormedMesh.Mesh.CountFacets
        FreeCAD.Base.ProgressIndicator = AbortingIndicator
        try:
            s.Alpha = 0.45
            doc.recompute()
        finally:
            FreeCAD.Base.ProgressIndicator = real_indicator
        r["cancel"] = {"calls": calls, "state": list(s.State), "status": s.StatusMessage,
                       "stamp_kept": s.SolveStamp == stamp0,
                       "facets_kept": s.FormedMesh.Mesh.CountFacets == facets0,
                       "solved_alpha": s.SolvedAlpha, "stale": bool(s.ResultsStale)}
        s.Alpha = 0.5
        doc.recompute()
        r["cancel"]["after_recompute"] = list(s.State)
        del fcgui_inside.DIALOGS[:]

        # 4b. the Edit command (view provider setEdit) opens the task panel on the selected setup
        FreeCADGui.Selection.clearSelection()
        FreeCADGui.Selection.addSelection(s)
        FreeCADGui.runCommand("Imold_EditFormingSetup")
        fcgui_inside.pump(0.3)
        gdoc = FreeCADGui.getDocument(doc.Name)
        r["edit_command"] = {"dialog_open": bool(FreeCADGui.Control.activeDialog()),
                             "in_edit": gdoc.getInEdit() is not None}
        gdoc.resetEdit()
        fcgui_inside.pump(0.3)
        r["edit_command"]["closed"] = not FreeCADGui.Control.activeDialog()

        # 5. Undo: alpha edit, then the whole creation, go away; Redo brings the setup back.
        r["undo_names"] = list(doc.UndoNames)
        doc.undo()
        doc.recompute()
        r["alpha_after_undo"] = s.Alpha
        doc.undo()
        r["objects_after_undo"] = sorted(o.Name for o in doc.Objects)
        doc.redo()
        r["setups_after_redo"] = len(setups_of(doc))

        # 6. saved and reopened in the GUI: the meshes come back coloured by stretch
        saved = os.path.join(OUT, "gui_saved.FCStd")
        if os.path.exists(saved):
            os.remove(saved)
        doc.saveAs(saved)
        FreeCAD.closeDocument(doc.Name)
        fcgui_inside.pump(0.3)
        doc2 = FreeCAD.openDocument(saved)
        fcgui_inside.pump(1.0)
        s2 = setups_of(doc2)
        r["reopened_setups"] = len(s2)
        if s2:
            for o in doc2.Objects:
                o.ViewObject.Visibility = o.Name in (s2[0].FormedMesh.Name, s2[0].SubstrateMesh.Name)
            v2 = FreeCADGui.getDocument(doc2.Name).ActiveView
            v2.viewIsometric()
            FreeCADGui.SendMsgToActiveView("ViewFit")
            fcgui_inside.pump(0.5)
            reopened_png = os.path.join(OUT, "gui_reopened_view.png")
            v2.saveImage(reopened_png, 1200, 900, "White")
            r["reopened_png"] = reopened_png
    r["names_before"] = sorted(names0)

    # 7. a mold with an undercut (a mushroom: wide cap on a narrow stem): the setup is created,
    #    its recompute fails with the undercut named, and the user is told.
    doc3 = FreeCAD.newDocument("ImoldGuiUndercut")
    stem = Part.makeCylinder(10.0, 10.0)
    cap = Part.makeCylinder(20.0, 5.0, FreeCAD.Vector(0, 0, 10.0))
    mush = doc3.addObject("Part::Feature", "Mushroom")
    mush.Shape = stem.fuse(cap).removeSplitter()
    doc3.recompute()
    FreeCADGui.Selection.clearSelection()
    FreeCADGui.Selection.addSelection(mush)
    FreeCADGui.runCommand(CMD)
    fcgui_inside.pump(0.5)
    bad = setups_of(doc3)
    r["undercut"] = {"setups": len(bad), "state": list(bad[0].State) if bad else None,
                     "status": bad[0].StatusMessage if bad else None,
                     "dialogs": list(fcgui_inside.DIALOGS),
                     "mold_visible": bool(mush.ViewObject.Visibility),
                     "meshes_visible": [bool(c.ViewObject.Visibility) for c in
                                        (bad[0].FormedMesh, bad[0].SubstrateMesh)] if bad else None}
    del fcgui_inside.DIALOGS[:]

    # 8. replay the recorded lines (a macro) on the same mold in a fresh document
    doc4 = FreeCAD.newDocument("ImoldGuiReplay")
    FreeCAD.setActiveDocument(doc4.Name)
    m4 = doc4.addObject("Part::Feature", "Mold")
    m4.Shape = dome
    doc4.recompute()
    ns = {"App": FreeCAD, "FreeCAD": FreeCAD, "Gui": FreeCADGui, "FreeCADGui": FreeCADGui}
    for line in r["recorded"]:
        exec(line, ns)
    rs = setups_of(doc4)
    r["replay"] = {"setups": len(rs), "triangles": rs[0].Triangles if rs else 0,
                   "max_stretch": rs[0].MaxStretch if rs else None,
                   "state": list(rs[0].State) if rs else None}
    r["ok"] = True


fcgui_inside.start(body)
