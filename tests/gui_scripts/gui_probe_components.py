"""Runs INSIDE the FreeCAD GUI (started by tests/gui/test_gui_components.py under Xvfb).

The "Add component" workflow as a user does it: New forming setup on the demo mold (free
boundary: a flat top where small parts pass, walls where nothing does), Add component, filter
the package list, "Pick on part" and a click on the formed part's wall (a selection with the
clicked point, what a click in the 3D view produces; one real mouse click is tried as well),
the live check, "Show safe zones", another rotation, Suggest placement, OK, Undo; then Cancel
after toggling the overlay. Records what it sees in JSON; the test asserts. Screenshots in
$IMOLD_GUI_OUT.
"""

import os
import sys

sys.path.insert(0, os.path.join(os.environ["IMOLD_REPO"], "tools"))
sys.path.insert(0, os.path.join(os.environ["IMOLD_REPO"], "demo"))
import fcgui_inside  # noqa: E402

import FreeCAD  # noqa: E402
import FreeCADGui  # noqa: E402
import numpy as np  # noqa: E402
from PySide import QtCore, QtGui  # noqa: E402

OUT = os.environ["IMOLD_GUI_OUT"]
pump = fcgui_inside.pump
CMD = "Imold_AddComponent"


dialogs = fcgui_inside.take_dialogs


def click_box(which):
    """Press OK / Cancel of the open task dialog; True if one was found and clicked."""
    mw = FreeCADGui.getMainWindow()
    for box in mw.findChildren(QtGui.QDialogButtonBox):
        b = box.button(which)
        if b is not None and b.isVisible() and b.isEnabled():
            b.click()
            pump(0.5)
            return True
    return False


def recorded_lines():
    console = [w for w in FreeCADGui.getMainWindow().findChildren(QtGui.QPlainTextEdit)
               if w.objectName() == "Python console"]
    text = console[0].toPlainText().splitlines() if console else []
    return [ln[4:] for ln in text if ln.startswith(">>> ") and "imold" in ln]


def panel_state(p):
    from ImoldWorkbench.taskpanels.task_component import field_value
    return {"check": p.check_line.text(), "x": p.position()[0], "y": p.position()[1],
            "rotation": field_value(p.rotation), "package": p.package(),
            "reference": p.reference.text(), "suggest_line": p.suggest_line.text(),
            "picking": p.picking}


def overlay_state(setup):
    from ImoldWorkbench.objects.safe_zone_overlay import overlays_of
    out = {}
    for surface, o in overlays_of(setup).items():
        out[surface] = {"name": o.Name, "visible": bool(o.ViewObject.Visibility),
                        "package": o.Package, "rotation": float(o.Rotation),
                        "points": o.Mesh.CountPoints, "colors": len(o.FaceColors),
                        "passing": o.PassingFraction,
                        "binding": fcgui_inside.colour_binding(o),
                        "coloring": bool(o.ViewObject.Coloring),
                        "bar_shown": _bar_shown(o)}
    return out


def _bar_shown(overlay):
    """True when the 3D view's colour bar shows this overlay's safe-zone scale."""
    from ImoldWorkbench.gui.color_bar import ColorBarNode
    from ImoldWorkbench.gui.result_bars import refresh
    refresh(overlay.Document)
    node = ColorBarNode.of_view(FreeCADGui.ActiveDocument.ActiveView, create=False)
    return node is not None and "safezones:" + overlay.Name in [s["key"] for s in node.specs]


def show_only(doc, names):
    for o in doc.Objects:
        if getattr(o, "ViewObject", None) is not None:
            o.ViewObject.Visibility = o.Name in names


def shoot(gdoc, name):
    v = gdoc.ActiveView
    v.viewIsometric()
    FreeCADGui.SendMsgToActiveView("ViewFit")
    pump(0.5)
    path = os.path.join(OUT, name + ".png")
    v.saveImage(path, 1200, 900, "White")
    return path


def real_click(gdoc, point):
    """A real left click (press + release) on the 3D view where ``point`` (3D) is drawn."""
    view = gdoc.ActiveView
    vp = view.graphicsView().viewport()
    sx, sy = view.getPointOnScreen(FreeCAD.Vector(*point))    # origin bottom left
    info = view.getObjectInfo((sx, sy))
    # getPointOnScreen counts in the view's size (getSize), the widget may be smaller (device
    # pixel ratio of the GL surface): scale into the viewport's pixels, y from the top
    w, h = view.getSize()
    pos = QtCore.QPointF(sx * vp.width() / float(w), (h - sy) * vp.height() / float(h))
    # (Debian's PySide2 has no QtTest: the events a click sends, by hand)
    for kind, buttons in ((QtCore.QEvent.MouseMove, QtCore.Qt.NoButton),
                          (QtCore.QEvent.MouseButtonPress, QtCore.Qt.LeftButton),
                          (QtCore.QEvent.MouseButtonRelease, QtCore.Qt.NoButton)):
        button = QtCore.Qt.NoButton if kind == QtCore.QEvent.MouseMove else QtCore.Qt.LeftButton
        QtGui.QApplication.sendEvent(vp, QtGui.QMouseEvent(kind, pos, button, buttons,
                                                           QtCore.Qt.NoModifier))
        pump(0.1)
    pump(0.4)
    return {"screen": [sx, sy], "under_cursor": info.get("Object") if info else None,
            "picked_point": [float(info["x"]), float(info["y"]), float(info["z"])]
            if info and "x" in info else None}


def body(r):
    import demo_mold
    import ImoldWorkbench.api as imold
    from ImoldWorkbench.gui import panel_widgets as pw
    FreeCADGui.activateWorkbench("ImoldWorkbench")
    pump(0.3)
    mw = FreeCADGui.getMainWindow()
    r["toolbar"] = [a.text() for tb in mw.findChildren(QtGui.QToolBar)
                    if tb.windowTitle() == "iMold components" for a in tb.actions()]
    r["menu"] = [b.text() for a in mw.menuBar().actions() if a.menu() is not None
                 and a.text().replace("&", "") == "iMold" for b in a.menu().actions()]
    doc = FreeCAD.newDocument("GuiComponents")
    gdoc = FreeCADGui.getDocument(doc.Name)
    mold = demo_mold.add_demo_mold(doc)
    r["active_without_setup"] = FreeCADGui.Command.get(CMD).isActive()
    FreeCADGui.Selection.clearSelection()
    FreeCADGui.Selection.addSelection(mold)
    FreeCADGui.runCommand("Imold_NewFormingSetup")
    pump(0.3)
    setup = [o for o in doc.Objects if type(getattr(o, "Proxy", None)).__name__ == "FormingSetup"][0]
    setup.Boundary = "free"
    setup.MeshSize = 4.0
    doc.recompute()
    pump(0.3)
    r["setup_state"] = list(setup.State)
    r["active_with_setup"] = FreeCADGui.Command.get(CMD).isActive()
    fmap = imold.get_forming_map(setup)

    # --- open the panel
    FreeCADGui.Selection.clearSelection()
    FreeCADGui.Selection.addSelection(setup)
    names0 = sorted(o.Name for o in doc.Objects)
    undo0 = len(doc.UndoNames)
    FreeCADGui.runCommand(CMD)
    pump(0.5)
    p = pw.ACTIVE.get("component")
    r["panel_open"] = bool(FreeCADGui.Control.activeDialog()) and p is not None
    r["active_while_open"] = FreeCADGui.Command.get(CMD).isActive()
    r["all_packages"] = p.packages.count()
    r["first"] = panel_state(p)

    # --- filter the package list
    p.search.setText("0603")
    pump(0.1)
    r["filter_0603"] = [p.packages.item(k).text() for k in range(p.packages.count())]
    p.search.setText("led plcc")
    pump(0.1)
    r["filter_led_plcc"] = [p.packages.item(k).text() for k in range(p.packages.count())]
    p.search.setText("PinHeader_1x06_P2.54mm")         # parametric: not in the list, resolves
    pump(0.1)
    r["filter_parametric"] = {"items": [p.packages.item(k).text()
                                        for k in range(p.packages.count())],
                              "info": p.package_info.text(), "reference": p.reference.text()}
    p.search.setText("nothing-like-this")
    pump(0.1)
    r["filter_none"] = {"count": p.packages.count(), "info": p.package_info.text()}
    p.search.setText("R_0603")
    pump(0.1)
    p._select_package("R_0603_1608Metric")
    pump(0.1)
    r["chosen"] = dict(panel_state(p), info=p.package_info.text())

    # --- "Pick on part", then a click on the formed part's right wall (x ~ 55, z ~ 10)
    V = fmap.vertices
    wall = np.flatnonzero((V[:, 2] > 6.0) & (V[:, 2] < 14.0) & (np.abs(V[:, 1]) < 10.0))
    i = int(wall[np.argmax(V[wall, 0])])
    face = int(np.flatnonzero((fmap.faces == i).any(axis=1))[0])
    pt = [float(c) for c in V[fmap.faces[face]].mean(axis=0)]      # on that facet
    p.pick.click()
    pump(0.1)
    r["pick_armed"] = p.picking
    FreeCADGui.Selection.addSelection(doc.Name, setup.FormedMesh.Name, "Facet%d" % (face + 1),
                                      pt[0], pt[1], pt[2])
    pump(0.3)
    st = panel_state(p)
    back = fmap.to_3d(np.array([[st["x"], st["y"]]]))[0]
    check = imold.check_placement(setup, "R_0603_1608Metric", (st["x"], st["y"]), 0.0)
    r["pick_formed"] = dict(st, clicked=pt, mapped_back=[float(c) for c in back],
                            api_status=check.status, api_reasons=list(check.reasons),
                            selection_left=len(FreeCADGui.Selection.getSelection()))
    # a click on the substrate sets X/Y to the sheet point itself
    uv = fmap.uv[int(np.argmin(np.abs(V[:, 2] - 20.0) + np.hypot(V[:, 0] + 20, V[:, 1])))]
    g = setup.SubstrateMesh.Placement.multVec(FreeCAD.Vector(float(uv[0]), float(uv[1]), 0.0))
    p.pick.click()
    FreeCADGui.Selection.addSelection(doc.Name, setup.SubstrateMesh.Name, "Facet1", g.x, g.y, g.z)
    pump(0.3)
    r["pick_substrate"] = dict(panel_state(p), expected=[float(uv[0]), float(uv[1])])
    # without "Pick on part" a click only selects
    before = p.position()
    FreeCADGui.Selection.addSelection(doc.Name, setup.FormedMesh.Name, "Facet1", pt[0], pt[1], pt[2])
    pump(0.2)
    r["click_unarmed_moved"] = p.position() != before
    FreeCADGui.Selection.clearSelection()
    # back on the wall for the rest
    p.pick.click()
    FreeCADGui.Selection.addSelection(doc.Name, setup.FormedMesh.Name, "Facet%d" % (face + 1),
                                      pt[0], pt[1], pt[2])
    pump(0.3)

    # --- typing a position runs the check too
    p.x.setProperty("rawValue", float(uv[0]))
    pump(0.1)
    r["typed_x"] = {"check": p.check_line.text(), "x": p.position()[0]}
    p.pick.click()
    FreeCADGui.Selection.addSelection(doc.Name, setup.FormedMesh.Name, "Facet%d" % (face + 1),
                                      pt[0], pt[1], pt[2])
    pump(0.3)
    r["wall"] = panel_state(p)

    # --- safe-zone overlay for the package at 0 deg, then at 90 deg
    p.show_zones.setChecked(True)
    pump(0.5)
    r["zones_on"] = overlay_state(setup)
    zones = imold.safe_zone_map(setup, "R_0603_1608Metric", 0.0)
    r["zones_truth"] = {"passing": float(np.mean(zones.passes)), "points": len(zones.margin)}
    show_only(doc, {o["name"] for o in r["zones_on"].values()}
              | {o.Name for o in [setup.FormedMesh, setup.SubstrateMesh]})
    r["overlay_png"] = shoot(gdoc, "gui_components_overlay")
    gdoc.ActiveView.viewTop()
    FreeCADGui.Selection.clearSelection()
    sub_overlay = doc.getObject(r["zones_on"]["Substrate"]["name"])
    FreeCADGui.Selection.addSelection(sub_overlay)
    FreeCADGui.SendMsgToActiveView("ViewSelection")
    FreeCADGui.Selection.clearSelection()
    pump(0.5)
    r["overlay_top_png"] = os.path.join(OUT, "gui_components_overlay_top.png")
    gdoc.ActiveView.saveImage(r["overlay_top_png"], 1200, 900, "White")
    p.rotation.setProperty("rawValue", 90.0)
    pump(1.0)                                          # the overlay follows after a pause
    r["zones_rot90"] = overlay_state(setup)
    z90 = imold.safe_zone_map(setup, "R_0603_1608Metric", 90.0)
    r["zones_truth_90"] = {"passing": float(np.mean(z90.passes))}
    p.rotation.setProperty("rawValue", 0.0)
    pump(1.0)

    # --- Suggest placement from the wall
    p.suggest.click()
    pump(0.3)
    st = panel_state(p)
    r["suggest"] = dict(st, result=p.last_suggestion)
    check = imold.check_placement(setup, "R_0603_1608Metric", (st["x"], st["y"]), st["rotation"])
    r["suggest"]["api_status"] = check.status
    p.value.setText("10k")
    r["panel_png"] = os.path.join(OUT, "gui_components_panel.png")
    p.form.grab().save(r["panel_png"])
    r["window_png"] = os.path.join(OUT, "gui_components_window.png")
    fcgui_inside.grab_screen(r["window_png"])

    # --- OK creates the component (one undo step), Undo removes it
    undo_before_ok = len(doc.UndoNames)
    r["undo_names_before_ok"] = list(doc.UndoNames)
    r["ok_clicked"] = click_box(QtGui.QDialogButtonBox.Ok)
    comps = [o for o in doc.Objects if type(getattr(o, "Proxy", None)).__name__ == "Component"]
    r["after_ok"] = {"dialogs": dialogs(), "panel_open": bool(FreeCADGui.Control.activeDialog()),
                     "components": [{"reference": c.Reference, "package": c.Package,
                                     "value": c.Value, "x": c.X.Value, "y": c.Y.Value,
                                     "rotation": c.Rotation.Value, "status": c.Status,
                                     "state": list(c.State)} for c in comps],
                     "undo_added": len(doc.UndoNames) - undo_before_ok,
                     "undo_names": list(doc.UndoNames),
                     "recorded": recorded_lines(),
                     "status_bar": mw.statusBar().currentMessage(),
                     "observer_gone": "component" not in pw.ACTIVE}
    show_only(doc, {o["name"] for o in r["zones_on"].values()}
              | {setup.FormedMesh.Name, setup.SubstrateMesh.Name}
              | {c.Name for c in comps} | {c.SubstrateView.Name for c in comps})
    r["component_png"] = shoot(gdoc, "gui_components_placed")
    if comps:                  # close up: the part on the formed surface, over the overlay
        FreeCADGui.Selection.clearSelection()
        FreeCADGui.Selection.addSelection(comps[0])
        FreeCADGui.SendMsgToActiveView("ViewSelection")
        FreeCADGui.Selection.clearSelection()
        cam = gdoc.ActiveView.getCameraNode()
        try:
            cam.height.setValue(cam.height.getValue() * 8.0)   # orthographic: zoom out 8x
        except Exception:
            pass
        pump(0.5)
        r["closeup_png"] = os.path.join(OUT, "gui_components_closeup.png")
        gdoc.ActiveView.saveImage(r["closeup_png"], 1200, 900, "White")
    names_with = sorted(o.Name for o in doc.Objects)
    doc.undo()
    pump(0.3)
    r["after_undo"] = {"components": [o.Name for o in doc.Objects if type(
        getattr(o, "Proxy", None)).__name__ == "Component"],
        "removed": sorted(set(names_with) - set(o.Name for o in doc.Objects))}
    # undo the overlay steps too: back to the document before the panel
    while len(doc.UndoNames) > undo0:
        doc.undo()
    pump(0.3)
    r["undo_all_names"] = sorted(o.Name for o in doc.Objects) == names0

    # --- Cancel after toggling the overlay and typing: the document as it was
    doc.redo()            # show the overlay again (it was the panel's first step)
    pump(0.3)
    names1 = sorted(o.Name for o in doc.Objects)
    vis1 = {s: o["visible"] for s, o in overlay_state(setup).items()}
    undo1 = len(doc.UndoNames)
    FreeCADGui.runCommand(CMD)
    pump(0.5)
    p = pw.ACTIVE.get("component")
    r["reopened_checkbox"] = p.show_zones.isChecked()
    r["reopened_reference"] = p.reference.text()
    p.show_zones.setChecked(False)
    pump(0.3)
    hidden = {s: o["visible"] for s, o in overlay_state(setup).items()}
    p.show_zones.setChecked(True)
    p.rotation.setProperty("rawValue", 180.0)
    pump(1.0)
    p.x.setProperty("rawValue", 1.0)
    r["cancel_clicked"] = click_box(QtGui.QDialogButtonBox.Cancel)
    r["cancel"] = {"hidden_meanwhile": hidden, "names_same": sorted(o.Name for o in doc.Objects)
                   == names1, "visible": {s: o["visible"] for s, o in overlay_state(setup).items()},
                   "visible_before": vis1, "rotation": {s: o["rotation"] for s, o in
                                                        overlay_state(setup).items()},
                   "undo_same": len(doc.UndoNames) == undo1,
                   "panel_open": bool(FreeCADGui.Control.activeDialog()),
                   "dialogs": dialogs()}

    # --- a real mouse click (press + release) with "Pick on part" on the top of the part
    FreeCADGui.runCommand(CMD)
    pump(0.5)
    p = pw.ACTIVE.get("component")
    show_only(doc, {setup.FormedMesh.Name})
    gdoc.ActiveView.viewTop()
    FreeCADGui.SendMsgToActiveView("ViewFit")
    pump(0.5)
    p.pick.click()
    target = (-20.0, 0.0, 20.0)
    try:
        rc = real_click(gdoc, target)
    except Exception as exc:          # recorded, not hidden: the test reads it
        rc = {"error": repr(exc)}
    st = panel_state(p)
    rc["panel"] = st
    rc["pick"] = p.last_pick
    rc["view_size"] = list(gdoc.ActiveView.getSize())
    rc["viewport_size"] = [gdoc.ActiveView.graphicsView().viewport().width(),
                           gdoc.ActiveView.graphicsView().viewport().height()]
    rc["mapped_back"] = [float(c) for c in fmap.to_3d(np.array([[st["x"], st["y"]]]))[0]]
    r["real_click"] = rc
    click_box(QtGui.QDialogButtonBox.Cancel)

    # --- editing an existing component: the panel starts from it, OK writes the changes
    from ImoldWorkbench.taskpanels.task_component import open_panel
    comp = imold.make_component(setup, "LED_PLCC-4_5050", position=(0.0, 0.0),
                                reference="D7", value="red")
    doc.recompute()
    n_undo = len(doc.UndoNames)
    p = open_panel(setup, comp)
    pump(0.3)
    start = panel_state(p)
    p.suggest.click()               # a 5050 LED fits nowhere on this part: the panel says why
    pump(0.3)
    none = {"suggestion": p.last_suggestion, "line": p.suggest_line.text(),
            "moved": p.position() != (start["x"], start["y"])}
    p.search.setText("R_0402")
    pump(0.1)
    p.suggest.click()
    pump(0.3)
    r["edit_ok_clicked"] = click_box(QtGui.QDialogButtonBox.Ok)
    r["edit"] = {"start": start, "none": none, "suggestion": p.last_suggestion,
                 "after": {"x": comp.X.Value, "y": comp.Y.Value, "rotation": comp.Rotation.Value,
                           "status": comp.Status, "reference": comp.Reference,
                           "package": comp.Package},
                 "undo_names": list(doc.UndoNames)[:len(doc.UndoNames) - n_undo],
                 "components": sorted(o.Name for o in doc.Objects
                                      if type(getattr(o, "Proxy", None)).__name__ == "Component"),
                 "dialogs": dialogs()}
    r["dialogs_end"] = dialogs()
    r["ok"] = True


fcgui_inside.start(body)
