"""Runs INSIDE the FreeCAD GUI (started by demo/run_demo.py under Xvfb).

Builds the demo mold, maps it with ImoldWorkbench.api.make_forming_setup, draws four traces on
a substrate sketch (one across a vertical corner wall, designed to fail the 35 % strain rule;
one each on the flat skirt, the flat top and the dome, designed to pass), checks them with
api.check, saves demo.FCStd (with the "iMold report" spreadsheet), writes summary.json and
renders PNGs. Every document change goes through FreeCADGui.doCommand, as the GUI commands do,
so the report view shows the script a user could replay. Then the second part, an IME touch
panel with components, nets and routed traces (panel_demo.py, ime_panel.FCStd). Output folder:
$IMOLD_DEMO_OUT.
"""

import os
import sys

REPO = os.environ["IMOLD_REPO"]
sys.path.insert(0, os.path.join(REPO, "tools"))
sys.path.insert(0, os.path.join(REPO, "demo"))
import fcgui_inside  # noqa: E402

import FreeCAD  # noqa: E402
import FreeCADGui  # noqa: E402
from PySide import QtGui  # noqa: E402

OUT = os.environ["IMOLD_DEMO_OUT"]
MESH_SIZE = float(os.environ.get("IMOLD_DEMO_MESH_SIZE", "2.0"))

# The demo traces: (object name, label, substrate points (u, v) mm, Smoothing, width mm,
# what the design intends). Substrate coordinates: the flat sheet, centred on the mold.
TRACES = [
    ("CornerCrossing", "Corner crossing", [(38.0, 22.0), (70.0, 45.0)], "Sketch", 1.0, "FAIL"),
    ("SkirtBus", "Skirt bus", [(-85.0, -85.0), (-50.0, -62.0), (0.0, -72.0), (50.0, -62.0),
                               (85.0, -85.0)], "FourPoint", 1.0, "PASS"),
    ("TopWave", "Top wave", [(-26.0, -14.0), (-22.0, -5.0), (-26.0, 5.0), (-22.0, 14.0)],
     "FourPoint", 1.0, "PASS"),
    ("DomeTop", "Dome top", [(-8.0, -8.0), (8.0, 8.0)], "Sketch", 1.0, "PASS"),
]

from demo_paint import (AREAL_STOPS, FAIL_RGB, PASS_RGB, STRAIN_STOPS,  # noqa: E402
                        Projector, _colour_bar, _font, _label, _mark, _title, _trace_list,
                        fit_to, paint, render, show_only)


def body(r):
    import demo_mold
    FreeCADGui.activateWorkbench("ImoldWorkbench")
    doc = FreeCAD.newDocument("iMoldDemo")
    mold = demo_mold.add_demo_mold(doc)
    FreeCADGui.Selection.clearSelection()
    FreeCADGui.Selection.addSelection(mold)
    # The same calls the "New forming setup" command records, plus the demo's sheet size.
    FreeCADGui.doCommand("import ImoldWorkbench.api as imold_api")
    FreeCADGui.doCommand(
        "imold_api.make_forming_setup(App.ActiveDocument, App.ActiveDocument.getObject('%s'), "
        "sheet_width=%r, sheet_height=%r, mesh_size=%r)"
        % (mold.Name, demo_mold.SHEET[0], demo_mold.SHEET[1], MESH_SIZE))
    FreeCADGui.doCommand("App.ActiveDocument.recompute()")
    FreeCADGui.Selection.clearSelection()
    import ImoldWorkbench.api as api
    setups = [o for o in doc.Objects if api.is_forming_setup(o)]
    if len(setups) != 1:
        raise RuntimeError("expected one FormingSetup, found %d" % len(setups))
    setup = setups[0]
    if "Invalid" in setup.State:
        raise RuntimeError("forming setup failed: %s" % setup.StatusMessage)

    # Independent check of the stored results: rebuild the map from the two meshes.
    import numpy as np
    fmap = api.get_forming_map(setup)
    thick = np.asarray(fmap.thickness_ratio())
    k = int(np.argmin(thick))
    thin_xyz = fmap.vertices[fmap.faces[k]].mean(axis=0)
    thin_uv = fmap.uv[fmap.faces[k]].mean(axis=0)
    st = np.asarray(fmap.stretches())
    summary = {
        "mold": {"label": mold.Label, "volume_mm3": mold.Shape.Volume,
                 "bound_box_mm": [mold.Shape.BoundBox.XMin, mold.Shape.BoundBox.XMax,
                                  mold.Shape.BoundBox.YMin, mold.Shape.BoundBox.YMax,
                                  mold.Shape.BoundBox.ZMin, mold.Shape.BoundBox.ZMax]},
        "sheet_mm": list(demo_mold.SHEET),
        "mesh_size_mm": MESH_SIZE,
        "alpha": setup.Alpha,
        "boundary": setup.Boundary,
        "triangles": int(setup.Triangles),
        "vertices": int(setup.Vertices),
        "iterations": int(setup.Iterations),
        "converged": bool(setup.Converged),
        "energy": float(setup.Energy),
        "max_stretch": float(st[:, 0].max()),
        "min_stretch": float(st[:, 1].min()),
        "max_areal_stretch": float(setup.MaxArealStretch),
        "min_areal_stretch": float(setup.MinArealStretch),
        "thinnest": {"thickness_ratio": float(thick[k]),
                     "thickness_mm": float(thick[k] * setup.SheetThickness.Value),
                     "sheet_thickness_mm": float(setup.SheetThickness.Value),
                     "point_on_part_mm": [float(c) for c in thin_xyz],
                     "point_on_sheet_mm": [float(c) for c in thin_uv],
                     "triangle": k},
        "mesh_seconds": float(setup.MeshSeconds),
        "solve_seconds": float(setup.SolveSeconds),
        "min_angle_p1_deg": float(setup.MinAngleP1),
        "status": setup.StatusMessage,
        "setup": api.setup_summary(setup),
    }

    # Traces: the calls "New substrate sketch" and "Add trace" record, with the demo's points.
    FreeCADGui.doCommand("_sk = imold_api.make_substrate_sketch(App.ActiveDocument.getObject(%r))"
                         % setup.Name)
    for name, label, pts, smoothing, width, _intent in TRACES:
        FreeCADGui.doCommand("_ids = imold_api.sketch_polyline(_sk, %r)" % ([list(p) for p in pts],))
        FreeCADGui.doCommand(
            "_t = imold_api.make_trace(App.ActiveDocument.getObject(%r), _sk, _ids, width=%r, "
            "name=%r, Smoothing=%r)" % (setup.Name, width, name, smoothing))
        FreeCADGui.doCommand("_t.Label = %r" % label)
        FreeCADGui.doCommand("_t.HotSpotMarkers.Label = %r" % (label + " hot spots"))
    FreeCADGui.doCommand("App.ActiveDocument.recompute()")
    FreeCADGui.doCommand("_report = imold_api.check(App.ActiveDocument)")
    import __main__
    report = __main__._report
    rows = {row["name"]: row for row in report["traces"]}
    problems = []
    for name, label, _pts, _sm, _w, intent in TRACES:
        row = rows.get(name)
        if row is None:
            problems.append("trace %s missing from the report" % name)
        elif row["status"] != intent:
            problems.append("trace %s is %s, the demo expects %s (%s)"
                            % (label, row["status"], intent, "; ".join(row["reasons"])))
    if problems:
        raise RuntimeError("demo traces: " + "; ".join(problems))
    sk = doc.getObject(__main__._sk.Name)
    traces = [doc.getObject(t[0]) for t in TRACES]
    ink = traces[0].Ink
    limit = float(ink.StrainLimit)
    from ImoldWorkbench.objects.report import report_object
    sheet = report_object(doc, create=False).Sheet
    summary["traces"] = {
        "sketch": sk.Name,
        "ink": {"label": ink.Label, "example": bool(ink.Example),
                "strain_limit": limit, "sheet_resistance_ohm_sq": float(ink.SheetResistance)},
        "summary": report["summary"],
        "report_sheet": {"name": sheet.Name, "label": sheet.Label},
        "traces": [dict(rows[t[0]], smoothing=t[3], expected=t[5],
                        control_points_mm=[list(p) for p in t[2]],
                        nodes=int(doc.getObject(t[0]).Nodes),
                        edge_nodes=int(doc.getObject(t[0]).EdgeNodes)) for t in TRACES],
    }

    # ---- renders
    gdoc = FreeCADGui.getDocument(doc.Name)
    view = gdoc.ActiveView
    objs = [o for o in doc.Objects if hasattr(o, "ViewObject") and o.ViewObject is not None]
    lo, hi = setup.ColorRange
    fm, sm = setup.FormedMesh.Name, setup.SubstrateMesh.Name
    markers = [t.HotSpotMarkers.Name for t in traces if t.HotSpotMarkers is not None]
    tnames = [t.Name for t in traces]
    for t in traces:
        t.ViewObject.LineWidth = 5.0
    for m in markers:
        doc.getObject(m).ViewObject.ShapeColor = (0.9, 0.0, 0.0)
    sk.ViewObject.LineColor = (0.0, 0.0, 0.0)
    sk.ViewObject.LineWidth = 3.0
    sk.ViewObject.PointColor = (0.0, 0.0, 0.0)
    failing = [t for t in traces if t.Status == "FAIL"]

    # A display-only flat sheet for the skirt (the Mold solid has no skirt). Part faces are drawn
    # with a polygon offset, so trace lines lying on them stay visible (on FormedMesh they are
    # hidden); removed again before saving.
    import Part
    sheet_disp = doc.addObject("Part::Feature", "DisplaySheet")
    sw, sh = demo_mold.SHEET
    sheet_disp.Shape = Part.makePlane(sw, sh, FreeCAD.Vector(-sw / 2, -sh / 2, 0.0))
    sheet_disp.ViewObject.ShapeColor = (1.0, 1.0, 1.0)
    sheet_disp.ViewObject.LineColor = (0.3, 0.3, 0.3)
    mold.ViewObject.ShapeColor = (0.9, 0.9, 0.92)
    objs.append(sheet_disp)

    legend_strain = (STRAIN_STOPS, ">= %.0f %% FAIL" % (100 * limit), "0 %",
                     "%.1f %%" % (50 * limit))
    pngs = {}

    def paint_traces(title, proj, with_list=True, labels=True, radius=22):
        def fn(p):
            _title(p, title)
            _colour_bar(p, 40, 120, legend_strain[0], legend_strain[1], legend_strain[2],
                        legend_strain[3])
            _font(p, 12)
            p.setPen(QtGui.QColor(0, 0, 0))
            p.drawText(40, 445, "trace strain")
            p.drawText(40, 462, "(ink limit %.0f %%)" % (100 * limit))
            if with_list:
                _trace_list(p, [rows[t.Name] for t in traces], limit)
            if labels:
                for t in traces:
                    row = rows[t.Name]
                    rgb = PASS_RGB if row["status"] == "PASS" else FAIL_RGB
                    v = t.Shape.Vertexes[-1].Point
                    _label(p, proj((v.x, v.y, v.z)), "%s %s" % (row["label"], row["status"]),
                           rgb)
            for t in failing:
                for h in rows[t.Name]["hotspots"]:
                    _mark(p, proj(h["point3d"]), "hot spot %.1f %%" % (100 * h["value"]),
                          radius=radius)
        return fn

    # 1. traces on the part (isometric), coloured by strain
    show_only(objs, {mold.Name, sheet_disp.Name, *tnames, *markers})
    pngs["traces"] = render(view, os.path.join(OUT, "traces_3d.png"), "viewIsometric")
    paint(pngs["traces"], paint_traces(
        ["Traces on the formed part, coloured by strain",
         "grey: demo mold and flat skirt; red sphere + circle: hot spot of a failing trace"],
        Projector(view)))
    # 2. close-up on the failing trace
    if failing:
        view.viewIsometric()
        fit_to(view, failing + [t.HotSpotMarkers for t in failing])
        cam = view.getCameraNode()
        if hasattr(cam, "height"):
            cam.height.setValue(cam.height.getValue() * 2.2)   # some context around the trace
        pngs["closeup"] = render(view, os.path.join(OUT, "traces_closeup.png"), fit=False)
        paint(pngs["closeup"], paint_traces(
            ["Close-up: '%s' FAILS where it crosses the vertical corner wall" % failing[0].Label,
             "max local strain %.1f %% over %.0f mm (ink limit %.0f %%); hot spot at "
             "(%.1f, %.1f, %.1f) mm" % ((100 * rows[failing[0].Name]["max_local_strain"],
                                         rows[failing[0].Name]["window_mm"], 100 * limit)
                                        + tuple(rows[failing[0].Name]["max_local_strain_at"]))],
            Projector(view), with_list=False, labels=False, radius=45))
    # 3. FormedMesh coloured by areal stretch (the map itself)
    show_only(objs, {fm})
    pngs["formed"] = render(view, os.path.join(OUT, "formed_stretch.png"), "viewIsometric")
    # 4. substrate with the 2D traces (the print pattern), top view. The sketch holds the
    # four-point control polygons; the printed curves (the traces' 2D nodes) are drawn from
    # display-only polylines just above the mesh (removed again before saving).
    place = setup.SubstrateMesh.Placement
    curves2d = []
    for t in traces:
        p2 = t.Proxy.last_result["result"].points2d
        keep = [0] + [i for i in range(1, len(p2))
                      if np.hypot(*(p2[i] - p2[i - 1])) > 1e-6]
        c = doc.addObject("Part::Feature", "Display2D_" + t.Name)
        c.Shape = Part.makePolygon([place.multVec(FreeCAD.Vector(float(p2[i][0]),
                                                                 float(p2[i][1]), 0.3))
                                    for i in keep])
        c.ViewObject.LineColor = (0.0, 0.0, 0.0)
        c.ViewObject.LineWidth = 4.0
        c.ViewObject.PointSize = 1.0
        curves2d.append(c)
    objs.extend(curves2d)
    sk.ViewObject.LineColor = (1.0, 1.0, 1.0)
    sk.ViewObject.PointColor = (1.0, 1.0, 1.0)
    sk.ViewObject.LineWidth = 2.0
    show_only(objs, {sm, sk.Name, *[c.Name for c in curves2d]})
    pngs["substrate"] = render(view, os.path.join(OUT, "substrate_stretch.png"), "viewTop")
    proj = Projector(view)

    def on_sheet(uv):
        v = place.multVec(FreeCAD.Vector(float(uv[0]), float(uv[1]), 0.0))
        return (v.x, v.y, v.z)

    def paint_substrate(p):
        _title(p, ["The flat sheet (SubstrateMesh, top view) with the traces to print",
                   "black: printed trace curves (four-point smoothed where set); white: their "
                   "sketch (control polygons)",
                   "colour: areal stretch the sheet will undergo there when formed"])
        _colour_bar(p, 40, 120, AREAL_STOPS, "%.3f" % hi, "%.3f" % lo)
        _font(p, 12)
        p.setPen(QtGui.QColor(0, 0, 0))
        p.drawText(40, 445, "areal stretch")
        p.drawText(40, 462, "(area on part /")
        p.drawText(40, 479, " area on sheet)")
        _trace_list(p, [rows[t.Name] for t in traces], limit)
        for name, label, pts, _s, _w, _i in TRACES:
            row = rows[name]
            rgb = PASS_RGB if row["status"] == "PASS" else FAIL_RGB
            _label(p, proj(on_sheet(pts[-1])), "%s %s" % (label, row["status"]), rgb)
            for h in (row["hotspots"] if row["status"] == "FAIL" else []):
                _mark(p, proj(on_sheet(h["point2d"])), "hot spot", radius=14)
    paint(pngs["substrate"], paint_substrate)
    # 5. overview: both meshes, areal stretch
    show_only(objs, {fm, sm})
    pngs["overview"] = render(view, os.path.join(OUT, "overview.png"), "viewIsometric")

    def areal_legend(title):
        def fn(p):
            _title(p, [title, "areal stretch = area on part / area on sheet; "
                              "sheet thickness after forming = t0 / areal stretch"])
            _colour_bar(p, 40, 120, AREAL_STOPS, "%.3f" % hi, "%.3f" % lo)
        return fn
    paint(pngs["formed"], areal_legend("FormedMesh (formed part), coloured by areal stretch"))
    paint(pngs["overview"], areal_legend("FormedMesh and SubstrateMesh"))

    for o in [sheet_disp] + curves2d:
        doc.removeObject(o.Name)
    sk.ViewObject.LineColor = (0.0, 0.0, 0.0)
    sk.ViewObject.PointColor = (0.0, 0.0, 0.0)
    mold.ViewObject.ShapeColor = (0.8, 0.8, 0.8)
    # Saved document: the traces on the transparent formed part, the substrate with its sketch.
    setup.FormedMesh.ViewObject.Transparency = 60
    for o in doc.Objects:
        if getattr(o, "ViewObject", None) is not None:
            o.ViewObject.Visibility = o.Name in (fm, sm, sk.Name, setup.Name, *tnames, *markers)
    view.viewIsometric()
    FreeCADGui.SendMsgToActiveView("ViewFit")
    summary["renders"] = {k: os.path.basename(v) for k, v in pngs.items()}

    fcstd = os.path.join(OUT, "demo.FCStd")
    from ImoldWorkbench.app.atomic_write import save_document, write_json
    save_document(doc, fcstd)
    summary["document"] = os.path.basename(fcstd)
    # The second part: an IME touch panel with parts, nets and routed traces.
    import panel_demo
    summary["ime_panel"] = panel_demo.run(OUT)
    write_json(os.path.join(OUT, "summary.json"), summary)
    r["summary"] = summary
    r["files"] = [fcstd, os.path.join(OUT, "summary.json")] + list(pngs.values()) + [
        os.path.join(OUT, f) for f in [summary["ime_panel"]["document"]]
        + list(summary["ime_panel"]["renders"].values())]
    r["ok"] = True


fcgui_inside.start(body)
