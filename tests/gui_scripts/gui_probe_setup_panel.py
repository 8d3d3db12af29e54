"""Runs INSIDE the FreeCAD GUI (started by tests/gui/test_gui_setup_panel.py under Xvfb, with its
own XDG_CONFIG_HOME so the user's preferences are never touched).

The forming-setup task panel with FreeCAD's fields (units, expressions, face picking, material
library, checks before the recompute), the preference page (Edit > Preferences > iMold) and the
precision of Alpha/Tolerance in the property editor. Records what it sees; pytest asserts.
"""

import os
import sys

sys.path.insert(0, os.path.join(os.environ["IMOLD_REPO"], "tools"))
import fcgui_inside  # noqa: E402

import FreeCAD  # noqa: E402
import FreeCADGui  # noqa: E402
import Part  # noqa: E402
from PySide import QtCore, QtGui  # noqa: E402

OUT = os.environ["IMOLD_GUI_OUT"]


def shot(name):
    return fcgui_inside.grab_screen(os.path.join(OUT, name + ".png"))


def keys(w, text):
    """Key presses and releases for each character of text, sent to widget w (FreeCAD's
    PySide has no QtTest)."""
    for ch in text:
        code = QtCore.Qt.Key_Space if ch == " " else (ord(ch.upper()) if ch.isalnum() else 0)
        for kind in (QtCore.QEvent.KeyPress, QtCore.QEvent.KeyRelease):
            QtGui.QApplication.sendEvent(w, QtGui.QKeyEvent(kind, code, QtCore.Qt.NoModifier,
                                                            ch))
    fcgui_inside.pump(0.1)


def type_into(w, text):
    """Type text into a spin box as a user would (select all, keys)."""
    w.setFocus()
    w.selectAll()
    keys(w, text)


def property_editor_texts(names):
    """{property: text shown in the property editor's value column} for the selection."""
    out = {}
    for view in FreeCADGui.getMainWindow().findChildren(QtGui.QTreeView):
        if view.metaObject().className() != "Gui::PropertyEditor::PropertyEditor":
            continue
        model = view.model()

        def walk(parent):
            for r in range(model.rowCount(parent)):
                key = model.index(r, 0, parent)
                name = str(model.data(key, QtCore.Qt.DisplayRole))
                if name.replace(" ", "") in names:
                    out[name.replace(" ", "")] = str(model.data(model.index(r, 1, parent),
                                                               QtCore.Qt.DisplayRole))
                walk(key)
        walk(QtCore.QModelIndex())
    return out


def panel_state(p):
    return {n: (lab.text() if lab.isVisible() else "") for n, lab in p.errors.items()}


def body(r):
    from ImoldWorkbench.app import materials, preferences
    from ImoldWorkbench.taskpanels.task_forming_setup import FormingSetupTaskPanel
    FreeCADGui.activateWorkbench("ImoldWorkbench")
    mw = FreeCADGui.getMainWindow()
    mw.resize(1280, 800)
    materials.save_material("PC-test", 0.41, thickness_mm=1.0, notes="GUI test record",
                            overwrite=True)

    # 1. preferences seed the New forming setup command
    for k, v in (("MeshSize", 4.0), ("Margin", 15.0), ("DefaultMaterial", "PC-test")):
        preferences.set_value(k, v)
    doc = FreeCAD.newDocument("SetupPanel")
    dome = Part.makeSphere(30.0).common(Part.makeBox(80, 80, 40, FreeCAD.Vector(-40, -40, 0)))
    mold = doc.addObject("Part::Feature", "Mold")
    mold.Shape = dome
    doc.recompute()
    base = [i for i, f in enumerate(dome.Faces)
            if f.Surface.__class__.__name__ == "Plane" and abs(f.normalAt(0, 0).z + 1) < 1e-9]
    r["base_face_index"] = base[0]
    r["mold_faces"] = len(dome.Faces)
    FreeCADGui.Selection.clearSelection()
    FreeCADGui.Selection.addSelection(mold)
    FreeCADGui.runCommand("Imold_NewFormingSetup")
    fcgui_inside.pump(0.5)
    s = [o for o in doc.Objects if type(getattr(o, "Proxy", None)).__name__ == "FormingSetup"][0]
    r["new_setup"] = {"mesh_size": s.MeshSize.Value, "margin": s.Margin.Value,
                      "material": s.Material, "alpha": s.Alpha,
                      "thickness": s.SheetThickness.Value, "state": list(s.State),
                      "dialogs": fcgui_inside.take_dialogs()}
    stamp0 = s.SolveStamp

    # 2. precision in the property editor (App::PropertyPrecision)
    FreeCADGui.Selection.clearSelection()
    FreeCADGui.Selection.addSelection(s)
    s.Alpha = 0.2143
    fcgui_inside.pump(0.5)
    r["property_editor"] = property_editor_texts({"Alpha", "Tolerance", "MeshSize"})
    s.Material = "PC-test"       # back to the library value (the edit above made it Custom)
    doc.recompute()
    r["material_back"] = {"material": s.Material, "alpha": s.Alpha}
    # a wider task pane, as a user drags it, so the screenshots show whole fields
    for dock in mw.findChildren(QtGui.QDockWidget):
        if dock.objectName() == "Combo View":
            mw.resizeDocks([dock], [430], QtCore.Qt.Horizontal)
        elif dock.objectName() in ("Report view", "Python console"):
            dock.hide()          # room for the whole panel in the screenshots
    fcgui_inside.pump(0.3)

    # 3. the panel: FreeCAD's widgets, units typed, checks before the recompute
    undo0 = len(doc.UndoNames)
    p = FormingSetupTaskPanel(s)
    FreeCADGui.Control.showDialog(p)
    fcgui_inside.pump(0.5)
    r["widget_classes"] = {n: w.metaObject().className() for n, (k, w, _) in p.widgets.items()}
    r["bound"] = sorted(p._bindings)
    r["binding_errors"] = p.binding_errors
    margin = p.widgets["Margin"][1]
    type_into(margin, "0")
    r["margin0"] = {"errors": panel_state(p)}
    shot_path = shot("setup_panel_margin0")
    r["margin0"]["png"] = shot_path
    r["margin0"]["accepted"] = p.accept()
    r["margin0"]["dialogs"] = fcgui_inside.take_dialogs()
    r["margin0"]["margin"] = s.Margin.Value
    r["margin0"]["undo_added"] = len(doc.UndoNames) - undo0
    r["margin0"]["dialog_open"] = bool(FreeCADGui.Control.activeDialog())
    type_into(p.widgets["MeshSize"][1], "abc")
    r["mesh_abc"] = {"text": p.widgets["MeshSize"][1].text(),
                     "error": panel_state(p)["MeshSize"]}
    type_into(p.widgets["SheetThickness"][1], "5 kg")
    r["thickness_kg"] = {"text": p.widgets["SheetThickness"][1].text(),
                         "error": panel_state(p)["SheetThickness"]}
    type_into(p.widgets["SheetThickness"][1], "1 mm")
    type_into(p.widgets["MeshSize"][1], "3.5 mm")
    type_into(margin, "2 cm")
    r["typed"] = {"margin": p.field_value("Margin"), "mesh": p.field_value("MeshSize"),
                  "errors": panel_state(p)}

    # material library: PETG sets alpha; typing another alpha makes it Custom
    combo = p.widgets["Material"][1]
    r["materials"] = [combo.itemText(i) for i in range(combo.count())]
    combo.setCurrentIndex(combo.findText("PETG"))
    fcgui_inside.pump(0.1)
    r["petg_alpha"] = p.field_value("Alpha")
    combo.setCurrentIndex(combo.findText("PC-test"))
    fcgui_inside.pump(0.1)
    r["pc_alpha"] = p.field_value("Alpha")
    r["pc_thickness"] = p.field_value("SheetThickness")
    type_into(p.widgets["Alpha"][1], "0.3")
    r["after_alpha_edit"] = {"material": combo.currentText(), "alpha": p.field_value("Alpha")}

    # base face: "Select on mold", a wrong pick is refused, then a face of the mold is taken
    p.pick_button.click()
    fcgui_inside.pump(0.2)
    r["picking"] = {"mold_visible": bool(mold.ViewObject.Visibility),
                    "formed_visible": bool(s.FormedMesh.ViewObject.Visibility)}
    FreeCADGui.Selection.addSelection(doc.Name, s.FormedMesh.Name, "Facet3")
    fcgui_inside.pump(0.2)
    r["wrong_pick"] = panel_state(p)["BaseFace"]
    FreeCADGui.Selection.clearSelection()
    # the user turns the view to see the mold's underside and hovers the base face
    view = FreeCADGui.ActiveDocument.ActiveView
    view.viewBottom()
    FreeCADGui.SendMsgToActiveView("ViewFit")
    FreeCADGui.Selection.setPreselection(mold, "Face%d" % (base[0] + 1))
    for dock in mw.findChildren(QtGui.QDockWidget):
        if dock.objectName() == "Report view":
            dock.hide()          # FreeCAD showed it for the refused margin above
    for area in mw.findChildren(QtGui.QScrollArea):
        if area.isAncestorOf(p.pick_button):
            area.ensureWidgetVisible(p.pick_button)
    fcgui_inside.pump(0.5)
    r["picked_png"] = shot("setup_panel_picked")
    FreeCADGui.Selection.addSelection(doc.Name, mold.Name, "Face%d" % (base[0] + 1))
    fcgui_inside.pump(0.3)
    view.viewIsometric()
    r["picked"] = {"field": p.widgets["BaseFace"][1].text(), "value": p.field_value("BaseFace"),
                   "error": panel_state(p)["BaseFace"],
                   "button_down": p.pick_button.isChecked(),
                   "mold_visible": bool(mold.ViewObject.Visibility)}
    r["values"] = p.values()
    r["accepted"] = p.accept()
    fcgui_inside.pump(0.3)
    r["after_ok"] = {"margin": s.Margin.Value, "mesh": s.MeshSize.Value, "alpha": s.Alpha,
                     "material": s.Material, "base_face": s.BaseFace,
                     "solved_alpha": s.SolvedAlpha, "state": list(s.State),
                     "stamp_changed": s.SolveStamp != stamp0,
                     "undo": list(doc.UndoNames[:2]), "dialogs": fcgui_inside.take_dialogs(),
                     "dialog_open": bool(FreeCADGui.Control.activeDialog())}
    doc.undo()
    doc.recompute()
    r["after_undo"] = {"margin": s.Margin.Value, "base_face": s.BaseFace, "alpha": s.Alpha,
                       "material": s.Material}
    doc.redo()
    doc.recompute()

    # 4. expressions: one bound through the formula dialog ('=' in the field), kept by OK;
    #    Cancel takes a new one back
    s.addProperty("App::PropertyLength", "Skirt", "Test", "a driving length")
    s.Skirt = 9.0
    p = FormingSetupTaskPanel(s)
    FreeCADGui.Control.showDialog(p)
    fcgui_inside.pump(0.3)
    r["expression"] = bind_via_dialog(p.widgets["Margin"][1], "Skirt * 2")
    r["expression"]["engine"] = dict(s.ExpressionEngine)
    r["expression"]["margin_values"] = "Margin" in p.values()
    r["expression"]["accepted"] = p.accept()
    fcgui_inside.pump(0.3)
    r["expression"]["margin"] = s.Margin.Value
    r["expression"]["state"] = list(s.State)
    undo1 = len(doc.UndoNames)
    p = FormingSetupTaskPanel(s)
    FreeCADGui.Control.showDialog(p)
    fcgui_inside.pump(0.3)
    r["cancel"] = bind_via_dialog(p.widgets["MeshSize"][1], "Skirt / 3")
    r["cancel"]["engine_during"] = dict(s.ExpressionEngine)
    type_into(p.widgets["SheetWidth"][1], "123")
    p.reject()
    fcgui_inside.pump(0.3)
    r["cancel"].update(engine_after=dict(s.ExpressionEngine), mesh=s.MeshSize.Value,
                       sheet_width=s.SheetWidth.Value, undo_added=len(doc.UndoNames) - undo1,
                       dialog_open=bool(FreeCADGui.Control.activeDialog()))

    # 4b. an edit only the recompute can refuse (a sheet smaller than the footprint): rolled
    #     back, the old values recomputed, the panel stays open
    undo2 = len(doc.UndoNames)
    stamp2 = s.SolveStamp
    p = FormingSetupTaskPanel(s)
    FreeCADGui.Control.showDialog(p)
    fcgui_inside.pump(0.3)
    fm = p.widgets["FrameMode"][1]
    fm.setCurrentIndex(fm.findText("SheetSize"))
    type_into(p.widgets["SheetWidth"][1], "10")
    type_into(p.widgets["SheetHeight"][1], "10")
    r["rollback"] = {"errors": panel_state(p), "accepted": p.accept()}
    fcgui_inside.pump(0.3)
    r["rollback"].update(dialogs=fcgui_inside.take_dialogs(), frame_mode=s.FrameMode,
                         sheet_width=s.SheetWidth.Value, state=list(s.State),
                         stamp_kept=s.SolveStamp == stamp2,
                         undo_added=len(doc.UndoNames) - undo2,
                         dialog_open=bool(FreeCADGui.Control.activeDialog()))
    p.reject()
    fcgui_inside.pump(0.3)

    # 5. the preference page in Edit > Preferences
    r["prefs_page"] = preference_dialog()
    r["prefs_after"] = {k: preferences.value(k) for k in
                        ("MeshSize", "Margin", "ColorMap", "ColorRangeAuto", "ColorRangeMax",
                         "TraceStrainLimit")}
    r["ok"] = True


def bind_via_dialog(w, expr):
    """Type '=' in a bound field (FreeCAD opens its expression dialog), type expr there and
    press OK in it, as a user does."""
    out = {}
    w.setFocus()
    w.selectAll()
    keys(w, "=")
    fcgui_inside.pump(0.3)
    dlgs = [d for d in QtGui.QApplication.topLevelWidgets()
            if d.isVisible() and d.metaObject().className() == "Gui::Dialog::DlgExpressionInput"]
    out["dialog"] = bool(dlgs)
    if not dlgs:
        return out
    d = dlgs[0]
    edits = [e for e in d.findChildren(QtGui.QLineEdit) if e.isVisible()]
    edits[0].setText(expr)
    fcgui_inside.pump(0.2)
    boxes = d.findChildren(QtGui.QDialogButtonBox)
    ok = boxes[0].button(QtGui.QDialogButtonBox.Ok) if boxes else None
    if ok is not None:
        ok.click()
    else:
        d.accept()
    fcgui_inside.pump(0.3)
    return out


def select_group(dlg, wanted):
    """Names of the preference groups the dialog lists; selects ``wanted``. 0.20 lists them
    in a QListWidget by text, 1.0 in a tree whose items may keep the name in a user role."""
    names = []
    roles = [QtCore.Qt.DisplayRole, QtCore.Qt.UserRole + 1, QtCore.Qt.UserRole,
             QtCore.Qt.ToolTipRole]
    for view in dlg.findChildren(QtGui.QAbstractItemView):
        model = view.model()
        if model is None or not view.isVisible():
            continue

        def walk(parent):
            for row in range(model.rowCount(parent)):
                idx = model.index(row, 0, parent)
                text = ""
                for role in roles:
                    v = model.data(idx, role)
                    if isinstance(v, str) and v:
                        text = v
                        break
                names.append(text)
                if text == wanted:
                    view.setCurrentIndex(idx)
                    view.clicked.emit(idx)
                walk(idx)
        walk(QtCore.QModelIndex())
    return names


def preference_dialog():
    """Open Edit > Preferences, go to the iMold page, change fields, screenshot, OK."""
    out = {}

    def drive():
        dlg = QtGui.QApplication.activeModalWidget()
        out["dialog_class"] = dlg.metaObject().className() if dlg else None
        if dlg is None:
            return
        out["groups"] = select_group(dlg, "iMold")
        fcgui_inside.pump(0.5)
        pages = [w for w in dlg.findChildren(QtGui.QWidget)
                 if w.objectName() == "ImoldPreferencesPage"]
        out["page_found"] = bool(pages)
        if pages:
            page = pages[0]
            spins = [w for w in page.findChildren(QtGui.QAbstractSpinBox)
                     if w.metaObject().className() == "Gui::QuantitySpinBox"]
            out["loaded_mesh"] = spins[0].property("rawValue")
            type_into(spins[0], "2.5 mm")
            type_into(spins[1], "1.8 cm")
            combos = page.findChildren(QtGui.QComboBox)
            cmap = [c for c in combos if c.findText("Viridis") >= 0][0]
            cmap.setCurrentIndex(cmap.findText("Viridis"))
            auto = [c for c in page.findChildren(QtGui.QCheckBox)
                    if c.text() == "Range from the data"][0]
            auto.setChecked(False)
            dspins = [w for w in page.findChildren(QtGui.QDoubleSpinBox)
                      if w.toolTip().startswith("Areal stretch at the high")]
            dspins[0].setValue(1.8)
            fcgui_inside.pump(0.3)
            out["png"] = shot("setup_preferences_page")
        buttons = [b for b in dlg.findChildren(QtGui.QDialogButtonBox)]
        ok = buttons[0].button(QtGui.QDialogButtonBox.Ok) if buttons else None
        if ok is not None:
            ok.click()
        else:
            dlg.accept()
    QtCore.QTimer.singleShot(800, drive)
    FreeCADGui.runCommand("Std_DlgPreferences")     # modal: returns after drive() pressed OK
    fcgui_inside.pump(0.3)
    return out


fcgui_inside.start(body)
