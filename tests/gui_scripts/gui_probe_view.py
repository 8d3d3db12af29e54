"""Runs INSIDE the FreeCAD GUI (started by tests/gui/test_gui_view.py under Xvfb).

The view side of a design built like the demo (demo mold, one setup, a substrate sketch, two
traces, checked): the screen colour bar (no legend objects), the colour field and range of the
setup's view provider (change, manual range, bad range, save and reopen), the hover read-out
(direct calls and a real mouse move), the tree (the setup's group, hot spots under their trace,
a sketch dropped on the setup), two setups on one mold (one shown), and an 0.1.0 file whose
legend objects are tidied away on opening. Records numbers in the JSON result; the pytest side
asserts. Output: $IMOLD_GUI_OUT (screenshots view_*.png).
"""

import os
import shutil
import sys
import time

sys.path.insert(0, os.path.join(os.environ["IMOLD_REPO"], "tools"))
sys.path.insert(0, os.path.join(os.environ["IMOLD_REPO"], "demo"))
import fcgui_inside  # noqa: E402

import FreeCAD  # noqa: E402
import FreeCADGui  # noqa: E402
from PySide import QtCore, QtGui  # noqa: E402

OUT = os.environ["IMOLD_GUI_OUT"]
FIXTURES = os.path.join(os.environ["IMOLD_REPO"], "tests", "fixtures", "v0_1_0")
pump = fcgui_inside.pump


def bar_state(view):
    from ImoldWorkbench.gui.color_bar import ColorBarNode
    node = ColorBarNode.of_view(view, create=False)
    if node is None:
        return {"present": False}
    return {"present": True, "keys": [s["key"] for s in node.specs],
            "titles": [s["title"] for s in node.specs], "units": [s["unit"] for s in node.specs],
            "ticks": [s["ticks"] for s in node.specs], "lo": [s["lo"] for s in node.specs],
            "hi": [s["hi"] for s in node.specs], "texts": [t[0] for t in node.texts],
            "colors_first_last": [[s["colors"][0], s["colors"][-1]] for s in node.specs],
            "size": list(node.size) if node.size else None}


def face_colors(mesh):
    import numpy as np
    return np.array([c[:3] for c in mesh.FaceColors], dtype=float)


tree_children = fcgui_inside.tree_children


def report_text():
    texts = [w.toPlainText() for w in FreeCADGui.getMainWindow().findChildren(QtGui.QTextEdit)]
    return "\n".join(texts)


def pixel_column(path, x, y0, y1):
    from PIL import Image
    im = Image.open(path).convert("RGB")
    return [im.getpixel((x, y)) for y in range(y0, y1)]


def build(doc):
    import demo_mold
    import ImoldWorkbench.api as api
    mold = demo_mold.add_demo_mold(doc)
    setup = api.make_forming_setup(doc, mold, sheet_width=demo_mold.SHEET[0],
                                   sheet_height=demo_mold.SHEET[1], mesh_size=4.0)
    doc.recompute()
    sk = api.make_substrate_sketch(setup)
    traces = []
    for name, pts in (("CornerCrossing", [(38.0, 22.0), (70.0, 45.0)]),
                      ("DomeTop", [(-8.0, -8.0), (8.0, 8.0)])):
        ids = api.sketch_polyline(sk, [list(p) for p in pts])
        traces.append(api.make_trace(setup, sk, ids, width=1.0, name=name))
    doc.recompute()
    api.check(doc)
    pump(0.5)
    return mold, setup, sk, traces


def body(r):
    import numpy as np
    import ImoldWorkbench.api as api
    from ImoldWorkbench.app import color_fields
    from ImoldWorkbench.gui import hover_values
    FreeCADGui.activateWorkbench("ImoldWorkbench")
    doc = FreeCAD.newDocument("ImoldView")
    mold, setup, sk, traces = build(doc)
    view = FreeCADGui.ActiveDocument.ActiveView
    view.viewIsometric()
    view.fitAll()
    pump(0.8)
    r["types"] = sorted(o.TypeId for o in doc.Objects)
    r["legend_links"] = [setup.Legend is None, list(setup.LegendLabels) == []]
    r["bar"] = bar_state(view)
    shot = os.path.join(OUT, "view_areal.png")
    view.saveImage(shot, 1200, 900, "White")
    r["shot_areal"] = shot
    pump(0.3)
    r["bar_after_shot"] = bar_state(view)
    from ImoldWorkbench.gui.color_bar import BAR_W, MARGIN_L, bar_layout
    bar_h, tops = bar_layout(len(r["bar"]["keys"]), 900)
    x = MARGIN_L + BAR_W // 2
    r["bar_pixels"] = pixel_column(shot, x, tops[0] + 2, tops[0] + bar_h - 2)
    r["bar_pixels_traces"] = pixel_column(shot, x, tops[1] + 2, tops[1] + bar_h - 2) \
        if len(tops) > 1 else []
    fmap = api.get_forming_map(setup)
    a2, a3 = np.abs(fmap.areas_2d()), fmap.areas_3d()
    r["areal_truth"] = [float(min(1.0, (a3 / a2).min())), float((a3 / a2).max())]

    # colour field: thickness (mm) -> the meshes' colours and the bar
    vobj = setup.ViewObject
    r["view_properties"] = [p for p in ("ColorField", "ColorMap", "ColorRangeAuto",
                                        "ColorRangeMin", "ColorRangeMax", "ShowColorBar")
                            if p in vobj.PropertiesList]
    r["fields"] = list(vobj.getEnumerationsOfProperty("ColorField"))
    vobj.ColorField = "Thickness"
    pump(0.5)
    thick = float(setup.SheetThickness) * a2 / a3            # independent: area ratio
    lo, hi = float(thick.min()), float(thick.max())
    want = color_fields.map_colors(thick, lo, hi, "Rainbow")
    got = face_colors(setup.FormedMesh)
    r["thickness"] = {"lo": lo, "hi": hi, "max_color_err": float(np.abs(got - want).max()),
                      "substrate_err": float(np.abs(face_colors(setup.SubstrateMesh) - want).max()),
                      "touched": [("Touched" in setup.State), ("Touched" in
                                                               setup.FormedMesh.State)],
                      "bar": bar_state(view)}
    view.saveImage(os.path.join(OUT, "view_thickness.png"), 1200, 900, "White")

    # a manual range, then a bad one (max <= min): error line, automatic range kept
    vobj.ColorRangeAuto = False
    pump(0.2)
    r["manual_start"] = [float(vobj.ColorRangeMin), float(vobj.ColorRangeMax)]
    vobj.ColorRangeMin, vobj.ColorRangeMax = 0.3, 0.8
    pump(0.4)
    want = color_fields.map_colors(thick, 0.3, 0.8, "Rainbow")
    r["manual"] = {"max_color_err": float(np.abs(face_colors(setup.FormedMesh) - want).max()),
                   "bar": bar_state(view)}
    vobj.ColorRangeMax = 0.2
    pump(0.4)
    want = color_fields.map_colors(thick, lo, hi, "Rainbow")
    r["bad_range"] = {"max_color_err": float(np.abs(face_colors(setup.FormedMesh) - want).max()),
                      "bar": bar_state(view), "report": "ColorRangeMax (0.2) must be greater "
                      "than ColorRangeMin (0.3)" in report_text(),
                      "dialogs": fcgui_inside.take_dialogs()}
    vobj.ColorRangeMax = 0.8
    vobj.ColorMap = "Viridis"
    vobj.ColorField = "Max strain"
    pump(0.4)
    st = np.asarray(fmap.stretches())
    strain = 100.0 * (st[:, 0] - 1.0)
    want = color_fields.map_colors(strain, 0.3, 0.8, "Viridis")
    r["strain_viridis_err"] = float(np.abs(face_colors(setup.FormedMesh) - want).max())
    vobj.ColorRangeAuto = True
    pump(0.4)
    want = color_fields.map_colors(strain, min(0.0, strain.min()), strain.max(), "Viridis")
    r["strain_auto_err"] = float(np.abs(face_colors(setup.FormedMesh) - want).max())
    r["strain_bar"] = bar_state(view)
    view.saveImage(os.path.join(OUT, "view_strain.png"), 1200, 900, "White")

    # undo: a colour field changed in a transaction comes back with its colours
    doc.openTransaction("Colour field")
    vobj.ColorField = "Thickness ratio"
    doc.commitTransaction()
    pump(0.3)
    ratio_colors = face_colors(setup.FormedMesh)
    doc.undo()
    pump(0.4)
    r["undo"] = {"field": vobj.ColorField,
                 "err": float(np.abs(face_colors(setup.FormedMesh) - want).max()),
                 "changed_before_undo": float(np.abs(ratio_colors - want).max())}

    # a recompute keeps the chosen field (the setup writes areal stretch, the view rewrites)
    setup.SheetThickness = 0.9           # "results" recompute: the map is kept
    doc.recompute()
    pump(0.6)
    r["after_recompute_err"] = float(np.abs(face_colors(setup.FormedMesh) - want).max())

    # save and reopen: the field, range and colours come back, the bar is shown
    path = os.path.join(OUT, "view_saved.FCStd")
    names = (setup.Name, sk.Name, [t.Name for t in traces])
    doc.saveAs(path)
    FreeCAD.closeDocument(doc.Name)
    pump(0.3)
    doc = FreeCAD.openDocument(path)
    pump(1.0)
    setup, sk = doc.getObject(names[0]), doc.getObject(names[1])
    traces = [doc.getObject(n) for n in names[2]]
    view = FreeCADGui.ActiveDocument.ActiveView
    view.viewIsometric()
    view.fitAll()
    pump(0.5)
    r["reopened"] = {"field": setup.ViewObject.ColorField, "cmap": setup.ViewObject.ColorMap,
                     "err": float(np.abs(face_colors(setup.FormedMesh) - want).max()),
                     "bar": bar_state(view)}
    setup.ViewObject.ColorField = "Areal stretch"
    setup.ViewObject.ColorMap = "Rainbow"
    pump(0.4)

    # hover: the thinnest triangle's centroid on the part, and the same point on the sheet
    fmap = api.get_forming_map(setup)
    k = int(np.argmin(fmap.thickness_ratio()))
    tri = fmap.faces[k]
    p3 = fmap.vertices[tri].mean(axis=0)
    uv = fmap.uv[tri].mean(axis=0)
    handler = hover_values.install(view)
    cases = {}
    view.setCameraOrientation(FreeCAD.Rotation())     # top view: both surfaces seen from +Z
    view.fitAll()
    pump(0.4)
    w, h = view.getSize()
    sheet_world = setup.SubstrateMesh.Placement.multVec(FreeCAD.Vector(uv[0], uv[1], 0.0))
    for name, pt in (("part", FreeCAD.Vector(*p3)), ("sheet", sheet_world)):
        sx, sy = view.getPointOnScreen(pt)
        info = view.getObjectInfo((int(sx), int(sy)))
        text = handler.handle((sx, sy))
        pump(0.1)
        pick = [info["x"], info["y"], info["z"]] if info else None
        truth = {}
        if pick is not None and name == "part":
            truth["sheet"] = [float(c) for c in fmap.to_2d(np.array(pick))]
        elif pick is not None:
            local = setup.SubstrateMesh.Placement.inverse().multVec(FreeCAD.Vector(*pick))
            truth["part"] = [float(c) for c in fmap.to_3d(np.array([local.x, local.y]))]
            truth["sheet"] = [local.x, local.y]
        cases[name] = {"screen": [sx, sy], "info_object": (info or {}).get("Object"),
                       "pick": pick, "pick_truth": truth,
                       "text": text, "status": fcgui_inside.status_bar()}
    timings = []
    for i in range(40):
        t0 = time.perf_counter()
        handler.handle((int(w * (0.2 + 0.015 * i)), int(h * 0.5)))
        timings.append(time.perf_counter() - t0)
    cases["ms_min"] = 1000 * min(timings)
    cases["ms_median"] = 1000 * sorted(timings)[len(timings) // 2]
    cases["ms_max"] = 1000 * max(timings)
    cases["truth"] = {"part": [float(c) for c in p3], "sheet": [float(c) for c in uv],
                      "stretch": [float(c) for c in np.asarray(fmap.stretches())[k]],
                      "thickness_mm": float(setup.SheetThickness) / float(
                          np.asarray(fmap.areal_stretch())[k])}
    # a real mouse move over the part, through Qt and the view's event callback
    target = None
    for wd in FreeCADGui.getMainWindow().findChildren(QtGui.QWidget):
        if wd.metaObject().className() in ("QtGLWidget", "QOpenGLWidget", "QGLWidget",
                                           "SIM::Coin3D::Quarter::QuarterWidget") \
                and wd.isVisible():
            target = wd
    FreeCADGui.getMainWindow().statusBar().clearMessage()
    moved = {"widget": target.metaObject().className() if target is not None else None}
    if target is not None:
        sx, sy = cases["part"]["screen"]
        qp = QtCore.QPoint(int(sx), int(target.height() - sy))
        for dx in (-3, 0):
            ev = QtGui.QMouseEvent(QtCore.QEvent.MouseMove, qp + QtCore.QPoint(dx, 0),
                                   QtCore.Qt.NoButton, QtCore.Qt.NoButton, QtCore.Qt.NoModifier)
            QtGui.QApplication.sendEvent(target, ev)
            pump(0.15)
        moved["status"] = fcgui_inside.status_bar()
        # off the part and the sheet (a corner of the view): the read-out goes
        ev = QtGui.QMouseEvent(QtCore.QEvent.MouseMove, QtCore.QPoint(3, 3), QtCore.Qt.NoButton,
                               QtCore.Qt.NoButton, QtCore.Qt.NoModifier)
        QtGui.QApplication.sendEvent(target, ev)
        pump(0.2)
        moved["status_off"] = fcgui_inside.status_bar()
        ev = QtGui.QMouseEvent(QtCore.QEvent.MouseMove, qp, QtCore.Qt.NoButton,
                               QtCore.Qt.NoButton, QtCore.Qt.NoModifier)
        QtGui.QApplication.sendEvent(target, ev)
        pump(0.2)
    cases["mouse_move"] = moved
    r["hover"] = cases
    # the window for the README: isometric, values of the thinnest spot in the status bar
    # (through the handler, so FreeCAD's pre-selection does not paint the part yellow)
    if target is not None:
        ev = QtGui.QMouseEvent(QtCore.QEvent.MouseMove, QtCore.QPoint(3, 3), QtCore.Qt.NoButton,
                               QtCore.Qt.NoButton, QtCore.Qt.NoModifier)
        QtGui.QApplication.sendEvent(target, ev)
    view.viewIsometric()
    view.fitAll()
    pump(0.4)
    iso = view.getPointOnScreen(FreeCAD.Vector(*p3))
    cases["iso_text"] = handler.handle(iso)
    pump(0.3)
    grab = os.path.join(OUT, "view_window.png")
    os.system("import -window root %s >/dev/null 2>&1" % grab)
    r["window_shot"] = os.path.isfile(grab)

    # the tree: the setup's group; hot spots under their trace; a sketch dropped on the setup
    ink = traces[0].Ink
    from ImoldWorkbench.objects.report import report_object
    rep = report_object(doc, create=False)
    r["claimed"] = [o.Name for o in setup.ViewObject.Proxy.claimChildren()]
    r["expected_names"] = {"meshes": [setup.FormedMesh.Name, setup.SubstrateMesh.Name],
                           "sketch": sk.Name, "traces": [t.Name for t in traces],
                           "ink": ink.Name, "report": rep.Name if rep else None,
                           "markers": [doc.getObject(t.Name).HotSpotMarkers.Name
                                       for t in traces]}
    r["trace_children"] = [[o.Name for o in doc.getObject(t.Name).ViewObject.Proxy.claimChildren()]
                           for t in traces]
    pump(0.3)
    r["tree_setup"] = tree_children(setup.Label)
    r["tree_trace"] = tree_children(doc.getObject(traces[0].Name).Label)
    plain = doc.addObject("Sketcher::SketchObject", "PlainSketch")
    doc.recompute()
    vp = setup.ViewObject.Proxy
    r["drop"] = {"can_mesh": vp.canDropObject(setup.FormedMesh), "can_sketch":
                 vp.canDropObject(plain), "can_substrate_sketch": vp.canDropObject(
                     doc.getObject(sk.Name))}
    vp.dropObject(setup.ViewObject, plain)
    pump(0.3)
    r["drop"]["linked"] = getattr(plain, "ImoldSetup", None) == setup
    r["drop"]["placed"] = plain.Placement.isSame(setup.SubstrateMesh.Placement, 1e-9) \
        if hasattr(plain.Placement, "isSame") else str(plain.Placement) == str(
            setup.SubstrateMesh.Placement)
    r["drop"]["claimed"] = plain.Name in [o.Name for o in vp.claimChildren()]

    # two setups on one mold: the recomputed one is shown, showing the other swaps
    second = api.make_forming_setup(doc, setup.Mold, mesh_size=6.0)
    doc.recompute()
    pump(0.6)

    def shown(s):
        return [bool(s.FormedMesh.ViewObject.Visibility), bool(s.SubstrateMesh.ViewObject.Visibility),
                bool(s.ViewObject.Visibility)]
    r["two_setups"] = {"after_second": [shown(setup), shown(second)],
                       "bar_keys": bar_state(view).get("keys")}
    setup.ViewObject.Visibility = True
    pump(0.4)
    r["two_setups"]["after_show_first"] = [shown(setup), shown(second)]
    r["two_setups"]["bar_keys_first"] = bar_state(view).get("keys")
    setup.ViewObject.Visibility = False
    pump(0.4)
    r["two_setups"]["after_hide_first"] = [shown(setup), shown(second)]
    r["two_setups"]["bar_keys_none"] = bar_state(view).get("keys")
    # ShowColorBar off: that setup's bar goes, the others stay
    setup.ViewObject.Visibility = True
    setup.ViewObject.ShowColorBar = False
    pump(0.3)
    r["bar_off_keys"] = bar_state(view).get("keys")
    setup.ViewObject.ShowColorBar = True
    pump(0.3)
    r["bar_on_keys"] = bar_state(view).get("keys")

    # calibration residuals: a bar from 0 to the largest residual (mm)
    from types import SimpleNamespace
    from ImoldWorkbench.objects.residual_map import show_residuals
    nodes = [{"mold": "M1", "measured": [float(i), 0.0, 0.0], "residual_mm": 0.05 * i}
             for i in range(5)]
    show_residuals(doc, SimpleNamespace(nodes=nodes, max_mm=0.2))
    pump(0.4)
    b = bar_state(view)
    r["residual_bar"] = {"keys": b.get("keys"), "hi": b["hi"][b["keys"].index("residuals")]
                         if "residuals" in b.get("keys", []) else None,
                         "unit": b["units"][b["keys"].index("residuals")]
                         if "residuals" in b.get("keys", []) else None}
    FreeCAD.closeDocument(doc.Name)
    pump(0.3)

    # an 0.1.0 file: its legend objects go when it is opened, the bar replaces them
    old = os.path.join(OUT, "v010_demo.FCStd")
    shutil.copy(os.path.join(FIXTURES, "demo.FCStd"), old)
    import zipfile
    with zipfile.ZipFile(old) as z:
        xml = z.read("Document.xml").decode("utf-8", "replace")
    before = {"annotations": xml.count('type="App::Annotation"'),
              "legend_link": 'name="Legend"' in xml}
    odoc = FreeCAD.openDocument(old)
    pump(1.0)
    s0 = [o for o in odoc.Objects if api.is_forming_setup(o)][0]
    r["legacy"] = {"annotations": [o.Name for o in odoc.Objects if o.TypeId == "App::Annotation"],
                   "legend_meshes": [o.Name for o in odoc.Objects if o.Name.startswith("Legend")],
                   "links": [s0.Legend is None, list(s0.LegendLabels) == []],
                   "bar": bar_state(FreeCADGui.ActiveDocument.ActiveView),
                   "report": "legend objects of an older version were removed" in report_text(),
                   "touched": "Touched" in s0.State, "before": before}
    FreeCADGui.ActiveDocument.ActiveView.viewIsometric()
    FreeCADGui.ActiveDocument.ActiveView.fitAll()
    pump(0.3)
    FreeCADGui.ActiveDocument.ActiveView.saveImage(os.path.join(OUT, "view_legacy.png"),
                                                   1000, 750, "White")
    r["ok"] = True


fcgui_inside.start(body)
