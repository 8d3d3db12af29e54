"""Runs INSIDE the FreeCAD GUI (started by tests/gui/test_gui_calibration.py under Xvfb).

Drives the calibration commands as a user would (commands -> task panels -> widget values ->
the task dialog's OK button) and records what it sees in a JSON file; the pytest side makes the
assertions. Output folder: $IMOLD_GUI_OUT; materials file: $IMOLD_MATERIALS_FILE.
"""

import json
import os
import sys

sys.path.insert(0, os.path.join(os.environ["IMOLD_REPO"], "tools"))
import fcgui_inside  # noqa: E402

import FreeCAD  # noqa: E402
import FreeCADGui  # noqa: E402
from PySide import QtCore, QtGui  # noqa: E402

OUT = os.environ["IMOLD_GUI_OUT"]
ALPHA_TRUE = 0.31
NOISE = 0.05
SHEET = (200.0, 200.0)
MESH = 7.0
RADIUS, PLATE = 35.0, 140.0


dialogs = fcgui_inside.take_dialogs


def click_ok():
    """Press the OK button of the open task dialog; True if one was found and clicked."""
    mw = FreeCADGui.getMainWindow()
    for box in mw.findChildren(QtGui.QDialogButtonBox):
        b = box.button(QtGui.QDialogButtonBox.Ok)
        if b is not None and b.isVisible() and b.isEnabled():
            b.click()
            fcgui_inside.pump(0.3)
            return True
    return False


def report_text():
    for w in FreeCADGui.getMainWindow().findChildren(QtGui.QTextEdit):
        if w.objectName() == "Report view":
            return w.toPlainText()
    return ""


def recorded_lines():
    console = [w for w in FreeCADGui.getMainWindow().findChildren(QtGui.QPlainTextEdit)
               if w.objectName() == "Python console"]
    text = console[0].toPlainText().splitlines() if console else []
    return [ln[4:] for ln in text if ln.startswith(">>> ") and "imold" in ln]


def body(r):
    from ImoldWorkbench.Commands import cmd_calibration as cc
    from ImoldWorkbench.gui import panel_widgets as pw
    from ImoldWorkbench.taskpanels.task_calibrate import RESIDUALS_NAME
    from ImoldWorkbench.app import calibration_kit as kit
    from ImoldWorkbench.objects.residual_map import is_residual_map

    FreeCADGui.activateWorkbench("ImoldWorkbench")
    fcgui_inside.pump(0.3)
    mw = FreeCADGui.getMainWindow()
    r["toolbar"] = [a.text() for tb in mw.findChildren(QtGui.QToolBar)
                    if tb.windowTitle() == "iMold calibration" for a in tb.actions()]
    r["menu"] = [b.text() for a in mw.menuBar().actions() if a.menu() is not None
                 and a.text().replace("&", "") == "iMold" for b in a.menu().actions()]
    # each command its own icon: the files, and what the toolbar actually draws
    r["icon_files"] = {name: cls().GetResources()["Pixmap"] for name, cls in
                       ((cc.CMD_INSERT_MOLD, cc.InsertCalibrationMold),
                        (cc.CMD_EXPORT_PATTERN, cc.ExportPrintPattern),
                        (cc.CMD_CALIBRATE, cc.CalibrateMaterial))}
    images = [a.icon().pixmap(32, 32).toImage() for tb in mw.findChildren(QtGui.QToolBar)
              if tb.windowTitle() == "iMold calibration" for a in tb.actions()]
    r["toolbar_icons"] = {"count": len(images),
                          "null": sum(1 for im in images if im.isNull()),
                          "distinct_pairs": all(images[i] != images[j]
                                                for i in range(len(images))
                                                for j in range(i + 1, len(images)))}

    doc = FreeCAD.newDocument("ImoldCalibGui")
    doc.UndoMode = 1
    fcgui_inside.pump(0.3)
    FreeCADGui.Selection.clearSelection()

    # 0. Calibrate / export pattern with no mold in the document: greyed out; run anyway (a
    #    shortcut cannot, FreeCAD checks isActive first) nothing opens
    active = {n: FreeCADGui.Command.get(n).isActive()
              for n in (cc.CMD_INSERT_MOLD, cc.CMD_EXPORT_PATTERN, cc.CMD_CALIBRATE)}
    FreeCADGui.runCommand(cc.CMD_CALIBRATE)
    fcgui_inside.pump(0.3)
    r["calibrate_empty"] = {"dialogs": dialogs(), "active": active,
                            "panel_open": bool(FreeCADGui.Control.activeDialog())}

    # 1. Insert calibration mold: a hemisphere too big for its plate is refused, then a good one
    FreeCADGui.runCommand(cc.CMD_INSERT_MOLD)
    fcgui_inside.pump(0.3)
    p = pw.ACTIVE["insert"]
    r["insert_open"] = bool(FreeCADGui.Control.activeDialog())
    r["insert_fields"] = sorted(n for n, (_l, w) in p.sizes.items() if not w.isHidden())
    p.set_kind("hemisphere")
    r["insert_fields_hemisphere"] = sorted(n for n, (_l, w) in p.sizes.items()
                                           if not w.isHidden())
    r["default_radius"] = p.sizes["radius"][1].value()
    p.sizes["radius"][1].setValue(120.0)
    n0 = len(doc.Objects)
    r["insert_bad_clicked"] = click_ok()
    r["insert_bad"] = {"objects": len(doc.Objects) - n0, "dialogs": dialogs(),
                       "panel_open": bool(FreeCADGui.Control.activeDialog())}
    p.sizes["radius"][1].setValue(RADIUS)
    p.sizes["plate"][1].setValue(PLATE)
    # 1a. bad STEP paths, refused up front in plain words; pressing OK twice stacks nothing
    undo_ins = len(doc.UndoNames)
    isdir = os.path.join(OUT, "isdir.step")
    os.makedirs(isdir, exist_ok=True)
    bad_step = {}
    for key, path in (("folder_named_step", isdir), ("folder_named_step_again", isdir),
                      ("folder", OUT), ("missing_folder", os.path.join(OUT, "nope", "x.step"))):
        p.step.setText(path)
        click_ok()
        bad_step[key] = {"dialogs": dialogs(), "objects": len(doc.Objects) - n0,
                         "undo_added": len(doc.UndoNames) - undo_ins,
                         "panel_open": bool(FreeCADGui.Control.activeDialog())}
    bad_step["folder_step_written"] = os.path.exists(OUT + ".step")
    # 1b. a failure after the mold entered the document (here: forced in insert) takes it out
    #     again, Undo entry included
    import ImoldWorkbench.api_calibration as cal_api
    real_insert = cal_api.insert_calibration_mold

    def failing_insert(doc, mold, name=None):
        real_insert(doc, mold, name)
        raise RuntimeError("forced failure after the insert")
    cal_api.insert_calibration_mold = failing_insert
    p.step.setText("")
    try:
        click_ok()
    finally:
        cal_api.insert_calibration_mold = real_insert
    bad_step["late_failure"] = {"dialogs": dialogs(), "objects": len(doc.Objects) - n0,
                                "undo_added": len(doc.UndoNames) - undo_ins,
                                "panel_open": bool(FreeCADGui.Control.activeDialog())}
    r["insert_bad_step"] = bad_step
    mw.statusBar().showMessage("stale error")
    step = os.path.join(OUT, "dome.step")
    if os.path.exists(step):
        os.remove(step)
    p.step.setText(step)
    r["insert_clicked"] = click_ok()
    mold = p.created
    r["insert"] = {"objects": len(doc.Objects) - n0, "dialogs": dialogs(),
                   "undo_added": list(doc.UndoNames)[:len(doc.UndoNames) - undo_ins],
                   "status": mw.statusBar().currentMessage(),
                   "panel_open": bool(FreeCADGui.Control.activeDialog()),
                   "name": mold.Name if mold else None,
                   "kind": getattr(mold, "CalibrationKind", None),
                   "params": json.loads(mold.CalibrationParameters) if mold else None,
                   "volume": mold.Shape.Volume if mold else None,
                   "expected_volume": kit.expected_volume(kit.mold_parameters(
                       "hemisphere", radius=RADIUS, plate=PLATE)),
                   "bbox": [getattr(mold.Shape.BoundBox, k) for k in
                            ("XMin", "YMin", "ZMin", "XMax", "YMax", "ZMax")] if mold else None,
                   "step_exists": os.path.isfile(step)}
    if os.path.isfile(step):
        import Part
        s = Part.Shape()
        s.read(step)
        r["insert"]["step_solids"] = len(s.Solids)
        r["insert"]["step_volume"] = s.Volume

    # 1c. the mold is parametric: a size edited as in the property editor (one transaction)
    #     rebuilds it; a size that does not fit says why and keeps the solid; Undo restores
    from ImoldWorkbench.objects import object_types
    param = {"type": object_types.type_of(mold), "typeid": mold.TypeId,
             "drawn": bool(mold.ViewObject.isVisible()),
             "view_proxy": type(mold.ViewObject.Proxy).__name__,
             "radius": mold.Radius.Value, "plate": mold.Plate.Value,
             "tips": {n: mold.getDocumentationOfProperty(n) for n in mold.PropertiesList
                      if mold.getGroupOfProperty(n) == "Calibration mold"},
             "hidden_base": "Hidden" in mold.getEditorMode("Base"),
             "active_after_insert": {n: FreeCADGui.Command.get(n).isActive()
                                     for n in (cc.CMD_EXPORT_PATTERN, cc.CMD_CALIBRATE)}}
    undo_p = len(doc.UndoNames)
    vol0 = mold.Shape.Volume
    for key, radius in (("edit", 30.0), ("bad", 90.0)):
        log0 = len(report_text())
        doc.openTransaction("Edit radius")
        mold.Radius = radius
        doc.recompute()
        doc.commitTransaction()
        fcgui_inside.pump(0.2)
        param[key] = {"volume": mold.Shape.Volume, "status": mold.Status,
                      "state": list(mold.State), "params": json.loads(mold.CalibrationParameters),
                      "report": report_text()[log0:], "dialogs": dialogs()}
    param["undo_added"] = len(doc.UndoNames) - undo_p
    doc.undo()
    doc.undo()
    doc.recompute()
    param["undone"] = {"radius": mold.Radius.Value, "volume": mold.Shape.Volume, "vol0": vol0,
                       "status": mold.Status}
    param["expected_volume_r30"] = kit.expected_volume(kit.mold_parameters(
        "hemisphere", radius=30.0, plate=PLATE))
    FreeCADGui.Selection.clearSelection()
    FreeCADGui.Selection.addSelection(mold)
    docks = {d.objectName(): d for d in mw.findChildren(QtGui.QDockWidget)}
    if "Report view" in docks:
        docks["Report view"].setVisible(False)
    if "Combo View" in docks and hasattr(mw, "resizeDocks"):
        mw.resizeDocks([docks["Combo View"]], [470], QtCore.Qt.Horizontal)
    gview = FreeCADGui.getDocument(doc.Name).ActiveView
    gview.viewIsometric()
    gview.fitAll()
    style = mold.ViewObject.SelectionStyle
    mold.ViewObject.SelectionStyle = "BoundBox"      # the solid in its colour, not highlighted
    fcgui_inside.pump(0.5)
    for tree in mw.findChildren(QtGui.QTreeView):     # whole property names in the shot
        m = tree.model()
        if tree.isVisible() and m is not None and m.rowCount() and \
                m.index(0, 0).data() == "Base":
            tree.setColumnWidth(0, 190)
    fcgui_inside.pump(0.5)
    props_png = os.path.join(OUT, "calibration_mold_properties.png")
    fcgui_inside.grab_screen(props_png)
    mold.ViewObject.SelectionStyle = style
    if "Report view" in docks:
        docks["Report view"].setVisible(True)
    param["props_png"] = props_png
    r["parametric"] = param

    # 2. Export print pattern for the selected mold: pitch 2 mm on a 200 x 200 sheet
    FreeCADGui.Selection.clearSelection()
    FreeCADGui.Selection.addSelection(mold)
    FreeCADGui.runCommand(cc.CMD_EXPORT_PATTERN)
    fcgui_inside.pump(0.3)
    pp = pw.ACTIVE["pattern"]
    pp.pitch.setValue(2.0)
    pp.frame.set_mode("SheetSize")
    pp.frame.width.setValue(SHEET[0])
    pp.frame.height.setValue(SHEET[1])
    dxf = os.path.join(OUT, "grid.dxf")
    for ext in (".dxf", ".svg", ".csv"):
        if os.path.exists(os.path.join(OUT, "grid" + ext)):
            os.remove(os.path.join(OUT, "grid" + ext))
    # 2a. refused before anything is written: a folder as the DXF path, and a clamp frame
    #     smaller than the mold's footprint (the calibration refuses it too, see 4a)
    pat_bad = {}
    pp.path.setText(OUT)
    click_ok()
    pat_bad["folder"] = {"dialogs": dialogs(), "written": os.path.exists(OUT + ".dxf")}
    pp.path.setText(dxf)
    pp.frame.width.setValue(100.0)
    pp.frame.height.setValue(100.0)
    click_ok()
    pat_bad["small_frame"] = {"dialogs": dialogs(), "written": [
        e for e in (".dxf", ".svg", ".csv") if os.path.exists(os.path.join(OUT, "grid" + e))],
        "panel_open": bool(FreeCADGui.Control.activeDialog())}
    r["pattern_bad"] = pat_bad
    pp.frame.width.setValue(SHEET[0])
    pp.frame.height.setValue(SHEET[1])
    mw.statusBar().showMessage("stale error")
    n1 = len(doc.Objects)
    r["pattern_clicked"] = click_ok()
    before_csv = os.path.join(OUT, "grid.csv")
    r["pattern"] = {"written": pp.written, "nodes": pp.nodes, "dialogs": dialogs(),
                    "objects": len(doc.Objects) - n1,
                    "exists": {e: os.path.isfile(os.path.join(OUT, "grid" + e))
                               for e in (".dxf", ".svg", ".csv")},
                    "panel_open": bool(FreeCADGui.Control.activeDialog()),
                    "status": mw.statusBar().currentMessage()}
    with open(before_csv) as fh:
        rows = [ln.strip().split(",") for ln in fh if ln.strip()]
    r["pattern"]["csv_header"] = rows[0]
    r["pattern"]["csv_rows"] = len(rows) - 1
    xy = [(float(a), float(b)) for _i, a, b in rows[1:]]
    r["pattern"]["csv_extent"] = [min(x for x, _ in xy), max(x for x, _ in xy),
                                  min(y for _, y in xy), max(y for _, y in xy)]

    # 2b. a pattern for a plain solid (not a kit mold): frame = its footprint + margin
    import Part
    box = doc.addObject("Part::Feature", "PlainBox")
    box.Shape = Part.makeBox(60, 40, 10, FreeCAD.Vector(10, 5, 0))
    doc.recompute()
    FreeCADGui.Selection.clearSelection()
    FreeCADGui.Selection.addSelection(box)
    FreeCADGui.runCommand(cc.CMD_EXPORT_PATTERN)
    fcgui_inside.pump(0.3)
    pb = pw.ACTIVE["pattern"]
    r["box_frame_default"] = [pb.frame.mode.currentText(), pb.frame.margin.value()]
    pb.pitch.setValue(5.0)
    pb.write_svg.setChecked(False)
    pb.path.setText(os.path.join(OUT, "box_grid"))       # .dxf is added
    r["box_pattern_clicked"] = click_ok()
    r["box_pattern"] = {"written": pb.written, "nodes": pb.nodes, "dialogs": dialogs()}
    with open(os.path.join(OUT, "box_grid.csv")) as fh:
        xy = [tuple(float(v) for v in ln.split(",")[1:]) for ln in list(fh)[1:] if ln.strip()]
    r["box_pattern"]["extent"] = [min(x for x, _ in xy), max(x for x, _ in xy),
                                  min(y for _, y in xy), max(y for _, y in xy)]
    doc.removeObject(box.Name)

    # 3. Measured data, synthesized headless: the grid formed through the map at ALPHA_TRUE
    #    (same tessellation options as the fit below), every 2nd node, 0.05 mm noise.
    import numpy as np
    import ImoldWorkbench.api as api
    from ImoldWorkbench.app.calibration_io import read_before, write_nodes_csv
    from ImoldWorkbench.Solver import solve_forming_map
    surf = api.formed_surface(mold, mesh_size=MESH, sheet=SHEET)
    fm = solve_forming_map(surf.vertices, surf.faces, alpha=ALPHA_TRUE, tol=1e-12)
    bt = read_before(before_csv)
    keep = [k for k, i in enumerate(bt.ids)
            if all(int(v) % 2 == 0 for v in i[1:].split("y"))]
    ids = [bt.ids[k] for k in keep]
    Q = fm.to_3d(bt.positions[keep])
    Q = Q + np.random.default_rng(11).normal(0.0, NOISE, Q.shape)
    after_csv = write_nodes_csv(os.path.join(OUT, "after.csv"), ids, Q)
    r["synth"] = {"nodes": len(ids), "finite": bool(np.all(np.isfinite(Q))),
                  "triangles": int(len(surf.faces)), "zmax": float(Q[:, 2].max())}

    # An existing forming setup (not recomputed: only its Material list matters here)
    setup = api.make_forming_setup(doc, mold)
    r["setup_materials_before"] = list(setup.getEnumerationsOfProperty("Material"))

    # 3b. with the forming setup selected the panel takes the setup's mold and forming options
    setup.MeshSize = 4.5
    FreeCADGui.Selection.clearSelection()
    FreeCADGui.Selection.addSelection(setup)
    FreeCADGui.runCommand(cc.CMD_CALIBRATE)
    fcgui_inside.pump(0.3)
    sp = pw.ACTIVE["calibrate"]
    r["from_setup"] = {"mold": sp.selected_mold().Name if sp.selected_mold() else None,
                       "frame": sp.frame.mode.currentText(), "margin": sp.frame.margin.value(),
                       "mesh_size": sp.mesh_size.value(), "boundary": sp.boundary.currentText(),
                       "molds_offered": [o.Name for o in sp._molds]}
    FreeCADGui.Control.closeDialog()
    fcgui_inside.pump(0.2)
    r["from_setup"]["closed"] = not FreeCADGui.Control.activeDialog()

    # 4. Calibrate material: mold selected, CSVs and options typed in the panel
    FreeCADGui.Selection.clearSelection()
    FreeCADGui.Selection.addSelection(mold)
    FreeCADGui.runCommand(cc.CMD_CALIBRATE)
    fcgui_inside.pump(0.3)
    cp = pw.ACTIVE["calibrate"]
    r["calibrate_open"] = bool(FreeCADGui.Control.activeDialog())
    r["calibrate_mold_preselected"] = cp.selected_mold().Name if cp.selected_mold() else None
    r["calibrate_frame_default"] = cp.frame.mode.currentText()
    cp.before.setText(before_csv)
    cp.after.setText(after_csv)
    cp.frame.set_mode("SheetSize")
    cp.frame.width.setValue(SHEET[0])
    cp.frame.height.setValue(SHEET[1])
    cp.mesh_size.setValue(MESH)
    cp.noise.setValue(NOISE)
    # 4a. the whole pattern as "before" without the option: ids in one file only -> refused
    cp.unmatched.setChecked(False)
    n2 = len(doc.Objects)
    undo0 = len(doc.UndoNames)
    r["calibrate_bad_clicked"] = click_ok()
    r["calibrate_bad"] = {"dialogs": dialogs(), "objects": len(doc.Objects) - n2,
                          "undo_added": len(doc.UndoNames) - undo0,
                          "panel_open": bool(FreeCADGui.Control.activeDialog()),
                          "result": cp.result is not None}
    # 4a'. a folder as the after CSV; a clamp frame smaller than the mold's footprint
    cp.unmatched.setChecked(True)
    cp.after.setText(OUT)
    cp.fit_button.click()
    fcgui_inside.pump(0.2)
    r["calibrate_after_folder"] = dialogs()
    cp.after.setText(after_csv)
    cp.frame.width.setValue(100.0)
    cp.frame.height.setValue(100.0)
    cp.fit_button.click()
    fcgui_inside.pump(0.2)
    r["calibrate_small_frame"] = {"dialogs": dialogs(), "objects": len(doc.Objects) - n2,
                                  "undo_added": len(doc.UndoNames) - undo0}
    cp.frame.width.setValue(SHEET[0])
    cp.frame.height.setValue(SHEET[1])
    # 4b. with the option: "Fit alpha" (counting the status-bar progress steps it shows)
    import ImoldWorkbench.api_calibration as apical
    real_gui_progress = apical._gui_progress
    progress_log = {"started": 0, "steps": 0, "stopped": 0}

    def counting_gui_progress(steps, text):
        prog, stop = real_gui_progress(steps, text)
        progress_log["started"] += prog is not None

        def prog2(*a):
            progress_log["steps"] += 1
            return prog(*a)

        def stop2():
            progress_log["stopped"] += 1
            return stop()
        return (prog2 if prog else None), stop2
    apical._gui_progress = counting_gui_progress
    cp.unmatched.setChecked(True)
    cp.fit_button.click()
    fcgui_inside.pump(0.5)
    apical._gui_progress = real_gui_progress
    r["fit_progress"] = progress_log
    res = cp.result
    r["fit_dialogs"] = dialogs()
    r["fit"] = None if res is None else {
        "alpha": res.alpha, "alpha_std": res.alpha_std, "rms_mm": res.rms_mm,
        "max_mm": res.max_mm, "n_nodes": res.n_nodes, "warnings": list(res.warnings),
        "expected_noise_rms_mm": res.expected_noise_rms_mm}
    r["summary"] = cp.summary.text()
    r["plot_shown"] = cp.plot.pixmap() is not None and not cp.plot.pixmap().isNull()
    r["save_enabled"] = cp.save_button.isEnabled()
    resid = [doc.getObject(n) for n in cp.residual_objects]
    r["residuals"] = [{"name": o.Name, "label": o.Label, "type": o.TypeId,
                       "is_mesh": o.isDerivedFrom("Mesh::Feature"),
                       "residual_map": is_residual_map(o),
                       "facets": o.Mesh.CountFacets, "points": o.Mesh.CountPoints,
                       "colors": len(getattr(o, "FaceColors", []) or []),
                       "visible": bool(o.ViewObject.Visibility),
                       "coloring": bool(o.ViewObject.Coloring),
                       "binding": fcgui_inside.colour_binding(o),
                       "touched": "Touched" in o.State} for o in resid if o]

    def residual_maps():
        return [o.Name for o in doc.Objects if is_residual_map(o)
                or o.Name.startswith(RESIDUALS_NAME)]
    # refits in the same panel replace its residual map rather than piling up copies; a fit
    # with warnings (noise set far too low) still reports success in the status bar
    refits = []
    for noise in (NOISE, NOISE, 0.001):
        cp.noise.setValue(noise)
        mw.statusBar().showMessage("stale error")
        cp.fit_button.click()
        fcgui_inside.pump(0.3)
        refits.append({"panel_objects": list(cp.residual_objects), "in_doc": residual_maps(),
                       "tracked_exist": all(doc.getObject(n) is not None
                                            for n in cp.residual_objects),
                       "summary_has_map": "Residual map" in cp.summary.text(),
                       "warnings": len(cp.result.warnings) if cp.result else None,
                       "status": mw.statusBar().currentMessage(), "dialogs": dialogs()})
    r["refits"] = refits
    cp.noise.setValue(NOISE)
    cp.fit_button.click()
    fcgui_inside.pump(0.3)
    r["refit"] = {"residual_objects": len(residual_maps()),
                  "alpha": cp.result.alpha if cp.result else None, "dialogs": dialogs()}

    # screenshots while the panel shows the result: the 3D view, and the whole window
    for o in doc.Objects:
        if o.isDerivedFrom("Mesh::Feature") and not o.Name.startswith(RESIDUALS_NAME):
            o.ViewObject.Visibility = False
    mold.ViewObject.Visibility = True     # the forming setup made above hid it
    mold.ViewObject.Transparency = 60
    FreeCADGui.Selection.clearSelection()   # no green selection highlight on the mold
    # a wider task panel scrolled to the fit's summary for the window shot
    for dock in mw.findChildren(QtGui.QDockWidget):
        if dock.objectName() == "Combo View":
            mw.resizeDocks([dock], [460], QtCore.Qt.Horizontal)
    for area in mw.findChildren(QtGui.QScrollArea):
        if area.isAncestorOf(cp.summary):
            area.ensureWidgetVisible(cp.summary, 20, 200)
    view = FreeCADGui.ActiveDocument.ActiveView
    view.viewIsometric()
    view.fitAll()
    fcgui_inside.pump(1.0)
    view_png = os.path.join(OUT, "gui_calibration_view.png")
    view.saveImage(view_png, 1200, 900, "White")
    r["view_png"] = view_png
    window_png = os.path.join(OUT, "gui_calibration_window.png")
    r["window_png"] = fcgui_inside.grab_screen(window_png)

    # 4c. a built-in's name asks first: No (the box closed) saves nothing; Yes saves it (in
    #     a separate materials file here) and says that it replaces the built-in
    mat_file = os.environ.get("IMOLD_MATERIALS_FILE")
    cp.name.setText("PETG")
    cp.save_button.click()
    fcgui_inside.pump(0.2)
    r["save_builtin_no"] = {"dialogs": dialogs(), "saved": cp.saved,
                            "file_exists": os.path.exists(mat_file)}
    shadow_file = os.path.join(OUT, "shadow_materials.json")
    if os.path.exists(shadow_file):
        os.remove(shadow_file)
    os.environ["IMOLD_MATERIALS_FILE"] = shadow_file
    fcgui_inside.ANSWER = QtGui.QMessageBox.Yes
    try:
        cp.save_button.click()
        fcgui_inside.pump(0.2)
    finally:
        fcgui_inside.ANSWER = None
        os.environ["IMOLD_MATERIALS_FILE"] = mat_file
    r["save_builtin_yes"] = {"dialogs": dialogs(), "saved": cp.saved,
                             "summary": cp.summary.text(),
                             "status": mw.statusBar().currentMessage()}
    with open(shadow_file) as fh:
        r["save_builtin_yes"]["file"] = [m["name"] for m in json.load(fh)["materials"]]
    # an existing user name: refused, pointing to the panel's checkbox
    cp.name.setText("PETG test 0.31")
    cp.thickness.setValue(0.5)
    cp.save_button.click()
    fcgui_inside.pump(0.2)
    r["save_first"] = {"dialogs": dialogs(), "saved": cp.saved}
    cp.save_button.click()
    fcgui_inside.pump(0.2)
    r["save_existing"] = {"dialogs": dialogs(), "saved": cp.saved}
    # 4d. press OK: the material is saved already, so the panel just closes
    r["calibrate_ok_clicked"] = click_ok()
    r["calibrate_ok"] = {"dialogs": dialogs(),
                         "panel_open": bool(FreeCADGui.Control.activeDialog()),
                         "saved": cp.saved}
    r["undo_names"] = list(doc.UndoNames)
    with open(mat_file) as fh:
        r["materials_file"] = json.load(fh)

    # 5. the saved material is usable: the existing setup offers it, a new one takes it
    r["setup_materials_after"] = list(setup.getEnumerationsOfProperty("Material"))
    setup.Material = "PETG test 0.31"
    r["setup_alpha"] = setup.Alpha
    r["setup_thickness"] = float(setup.SheetThickness.Value)
    s2 = api.make_forming_setup(doc, mold, material="PETG test 0.31")
    r["new_setup"] = {"material": s2.Material, "alpha": s2.Alpha}
    r["library_names"] = [m["name"] for m in api.materials()]

    r["recorded"] = recorded_lines()

    # 6. the recorded calibrate line replays as a macro: the same alpha
    cal_lines = [ln for ln in r["recorded"] if "imold_api.calibrate(" in ln]
    ns = {"App": FreeCAD, "FreeCAD": FreeCAD, "Gui": FreeCADGui}
    exec("import ImoldWorkbench.api as imold_api", ns)
    exec(cal_lines[-1], ns)
    r["replay_alpha"] = ns[pw.VAR_RESULT].alpha

    # 7. save and reopen: the residual map shows its colours again
    fcstd = os.path.join(OUT, "calibration.FCStd")
    rname, mold_name = cp.residual_objects[0], mold.Name
    doc.saveAs(fcstd)
    FreeCAD.closeDocument(doc.Name)
    fcgui_inside.pump(0.3)
    doc = FreeCAD.openDocument(fcstd)
    fcgui_inside.pump(1.0)
    ro = doc.getObject(rname)
    rm = doc.getObject(mold_name)
    vol_saved = rm.Shape.Volume
    rm.Radius = 30.0
    doc.recompute()
    r["reopen_mold"] = {"type": object_types.type_of(rm), "radius": 30.0,
                        "view_proxy": type(rm.ViewObject.Proxy).__name__,
                        "vol_saved": vol_saved, "vol_edit": rm.Shape.Volume,
                        "status": rm.Status, "state": list(rm.State)}
    rm.Radius = RADIUS
    doc.recompute()
    r["reopen"] = {"residual_map": is_residual_map(ro), "type": ro.TypeId,
                   "facets": ro.Mesh.CountFacets,
                   "colors": len(getattr(ro, "FaceColors", []) or []),
                   "coloring": bool(ro.ViewObject.Coloring),
                   "binding": fcgui_inside.colour_binding(ro)}
    for o in doc.Objects:
        if o.ViewObject is not None:
            o.ViewObject.Visibility = o.Name in (rname, mold_name)
    doc.getObject(mold_name).ViewObject.Transparency = 60
    fcgui_inside.pump(0.2)
    r["reopen_mold"]["drawn"] = bool(doc.getObject(mold_name).ViewObject.isVisible())
    view = FreeCADGui.ActiveDocument.ActiveView
    view.viewIsometric()
    view.fitAll()
    fcgui_inside.pump(0.5)
    reopen_png = os.path.join(OUT, "gui_calibration_reopen.png")
    view.saveImage(reopen_png, 1200, 900, "White")
    r["reopen_png"] = reopen_png

    # 8. a Calibrate panel whose document is closed: a message and the panel closes (no
    #    traceback); the same for OK
    lost = {}
    for how in ("fit", "ok"):
        FreeCADGui.Selection.clearSelection()
        FreeCADGui.runCommand(cc.CMD_CALIBRATE)
        fcgui_inside.pump(0.3)
        lp = pw.ACTIVE["calibrate"]
        lp.before.setText(before_csv)
        lp.after.setText(after_csv)
        opened = bool(FreeCADGui.Control.activeDialog())
        FreeCAD.closeDocument(doc.Name)
        fcgui_inside.pump(0.3)
        still_open = bool(FreeCADGui.Control.activeDialog())
        errors = []
        old_hook = sys.excepthook
        sys.excepthook = lambda *a: errors.append(repr(a[1]))
        log0 = len(report_text())
        try:
            if how == "fit":
                lp.fit_button.click()
            else:
                click_ok()
            fcgui_inside.pump(0.3)
        finally:
            sys.excepthook = old_hook
        lost[how] = {"opened": opened, "open_after_close": still_open, "dialogs": dialogs(),
                     "errors": errors, "report": report_text()[log0:],
                     "panel_open": bool(FreeCADGui.Control.activeDialog())}
        if FreeCADGui.Control.activeDialog():
            FreeCADGui.Control.closeDialog()
        if how == "fit":
            doc = FreeCAD.openDocument(fcstd)
            fcgui_inside.pump(0.5)
    r["lost_document"] = lost
    r["ok"] = True


fcgui_inside.start(body, watchdog_s=float(os.environ.get("IMOLD_GUI_WATCHDOG", "240")))
