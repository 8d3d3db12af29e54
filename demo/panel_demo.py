"""Runs INSIDE the FreeCAD GUI (called by gui_demo.py): the demo's in-mold electronics part.

Builds the touch panel of demo/ime_panel.py (netlist import, the designer's layout, Suggest
placement, routing, check) in its own document, renders it and saves ime_panel.FCStd:
- panel_3d.png: the formed part with its parts (green pass, red fail) and routed traces
  (coloured by strain), the failing LED on the wall marked;
- panel_sheet.png: the flat sheet to print: pads, bodies and traces in sheet coordinates;
- panel_safe_zones.png: the safe-zone overlay of an 0603 LED on the sheet (where such a part
  may sit), with the LEDs placed.
Returns the summary dict (components, nets, traces, moves, seconds) for summary.json.
"""

import os
import time

import FreeCAD
import FreeCADGui

import ime_panel
from demo_paint import (FAIL_RGB, PASS_RGB, STRAIN_STOPS, Projector, _colour_bar, _font,
                        _label, _mark, _title, paint, render, show_only)

LED = "LED_0603_1608Metric"


def _display_traces_2d(doc, setup, traces):
    """Display-only polylines of the printed traces just above the substrate (removed again)."""
    import Part
    from ImoldWorkbench.objects.trace import sheet_polyline
    place = setup.SubstrateMesh.Placement
    out = []
    for t in traces:
        pts, _closed = sheet_polyline(t)
        c = doc.addObject("Part::Feature", "Display2D_" + t.Name)
        c.Shape = Part.makePolygon([place.multVec(FreeCAD.Vector(float(u), float(v), 0.3))
                                    for u, v in pts])
        c.ViewObject.LineColor = (0.1, 0.1, 0.1)
        c.ViewObject.LineWidth = 3.0
        c.ViewObject.PointSize = 1.0
        out.append(c)
    return out


def run(out_dir):
    import ImoldWorkbench.api as imold
    from ImoldWorkbench.objects import component
    from ImoldWorkbench.objects.net_lookup import nets_of
    t0 = time.perf_counter()
    doc = FreeCAD.newDocument("iMoldPanel")
    setup, info = ime_panel.build(doc)
    seconds = time.perf_counter() - t0
    rep = info["check"]
    comps = component.components_of(setup)
    nets = nets_of(setup)
    traces = [doc.getObject(r["name"]) for r in rep["traces"]]
    limit = float(traces[0].Ink.StrainLimit) if traces else 0.35
    gdoc = FreeCADGui.getDocument(doc.Name)
    view = gdoc.ActiveView
    objs = [o for o in doc.Objects if getattr(o, "ViewObject", None) is not None]
    fm, sm = setup.FormedMesh, setup.SubstrateMesh
    fm.ViewObject.Transparency = 0
    sheets = [c.SubstrateView for c in comps if c.SubstrateView is not None]
    rows = {r["reference"]: r for r in rep["components"]}
    pngs = {}

    def part_labels(p, proj, where):
        for c in comps:
            r = rows[c.Reference]
            rgb = PASS_RGB if r["status"] == "PASS" else FAIL_RGB
            pt = where(c)
            _label(p, proj(pt), "%s %s %s" % (c.Reference, c.Value, r["status"]), rgb)

    # 1. the formed part: parts and routed traces (strain colours)
    for t in traces:
        t.ViewObject.LineWidth = 3.0
    show_only(objs, {fm.Name, *[c.Name for c in comps], *[t.Name for t in traces]})
    fm.ViewObject.ShapeColor = (0.85, 0.85, 0.88)
    pngs["panel_3d"] = render(view, os.path.join(out_dir, "panel_3d.png"), "viewIsometric",
                              zoom_out=1.1)
    wall = next(c for c in comps if c.Reference == ime_panel.WALL_PART)

    def paint_3d(p):
        ns = rep["net_summary"]
        cs = rep["component_summary"]
        _title(p, ["IME touch panel: parts and routed traces on the formed part",
                   "%d parts (%d pass, %d fail), %d nets (%d pass), %d traces routed by iMold "
                   "around high strain; trace colour: strain (ink limit %.0f %%)"
                   % (cs["total"], cs["pass"], cs["fail"], ns["total"], ns["pass"],
                      len(traces), 100 * limit),
                   "%s is on the wall on purpose: %s" % (wall.Reference, "; ".join(
                       rows[wall.Reference]["reasons"][:2]))])
        _colour_bar(p, 40, 140, STRAIN_STOPS, ">= %.0f %%" % (100 * limit), "0 %",
                    "%.1f %%" % (50 * limit), bh=240)
        proj = Projector(view)
        part_labels(p, proj, lambda c: tuple(c.PadCenters3D[0]))
        _mark(p, proj(tuple(wall.PadCenters3D[0])), "", radius=26)
    paint(pngs["panel_3d"], paint_3d)

    # 2. the flat sheet to print
    lines = _display_traces_2d(doc, setup, traces)
    objs.extend(lines)
    sm.ViewObject.Visibility = True
    show_only(objs, {sm.Name, *[s.Name for s in sheets], *[c.Name for c in lines]})
    pngs["panel_sheet"] = render(view, os.path.join(out_dir, "panel_sheet.png"), "viewTop",
                                 zoom_out=1.05)
    place = sm.Placement

    def on_sheet(c):
        v = place.multVec(FreeCAD.Vector(c.X.Value, c.Y.Value, 0.0))
        return (v.x, v.y, v.z)

    def paint_sheet(p):
        _title(p, ["The flat sheet to print and populate (SubstrateMesh, top view)",
                   "pads, bodies and courtyards of the parts (green pass, red fail) and the "
                   "printed traces (black), in sheet coordinates;",
                   "colour of the sheet: areal stretch it will undergo when formed"])
        part_labels(p, Projector(view), on_sheet)
    paint(pngs["panel_sheet"], paint_sheet)

    # 3. safe zones of an 0603 LED
    overlay = imold.show_safe_zones(setup, LED)
    doc.recompute()
    sub = [o for o in overlay if getattr(o, "Surface", "") == "Substrate"]
    objs = [o for o in doc.Objects if getattr(o, "ViewObject", None) is not None]
    legend = []
    for o in sub:
        legend += [x for x in (getattr(o, "Legend", None),) if x is not None]
        legend += list(getattr(o, "LegendLabels", []) or [])
    leds = [c for c in comps if c.Package == LED]
    show_only(objs, {*[o.Name for o in sub], *[x.Name for x in legend],
                     *[c.SubstrateView.Name for c in leds]})
    pngs["panel_safe_zones"] = render(view, os.path.join(out_dir, "panel_safe_zones.png"),
                                      "viewTop", zoom_out=1.05)
    passing = float(sub[0].PassingFraction) if sub else float("nan")

    moved = ", ".join("%s %.1f mm" % (ref, m["moved_mm"]) for ref, m in info["moves"].items()
                      if m["moved_mm"] > 0) or "none"

    def paint_zones(p):
        _title(p, ["Where may an 0603 LED sit? Safe-zone map on the flat sheet",
                   "green: the part passes every placement rule with its centre there (yellow "
                   "at the limit), red: it fails; %.0f %% of the sheet passes" % (100 * passing),
                   "the parts as placed; moved by Suggest placement to the nearest passing spot: "
                   "%s; %s on the wall on purpose" % (moved, ime_panel.WALL_PART)])
        _font(p, 12)
        part_labels(p, Projector(view), on_sheet)
    paint(pngs["panel_safe_zones"], paint_zones)

    for c in lines:
        doc.removeObject(c.Name)
    imold.hide_safe_zones(setup)
    for o in doc.Objects:
        if getattr(o, "ViewObject", None) is not None:
            o.ViewObject.Visibility = o.Name in {fm.Name, *[c.Name for c in comps],
                                                 *[t.Name for t in traces],
                                                 *[n.Name for n in nets]}
    view.viewIsometric()
    FreeCADGui.SendMsgToActiveView("ViewFit")
    fcstd = os.path.join(out_dir, "ime_panel.FCStd")
    from ImoldWorkbench.app.atomic_write import save_document
    save_document(doc, fcstd)
    return {"document": os.path.basename(fcstd), "seconds": seconds,
            "triangles": int(setup.Triangles), "netlist": os.path.basename(ime_panel.NETLIST),
            "imported": info["imported"], "moves": info["moves"], "routed": info["routed"],
            "components": rep["components"], "component_summary": rep["component_summary"],
            "nets": rep["nets"], "net_summary": rep["net_summary"], "traces": rep["traces"],
            "trace_summary": rep["summary"], "wall_part": ime_panel.WALL_PART,
            "led_safe_zone_passing_fraction": passing,
            "renders": {k: os.path.basename(v) for k, v in pngs.items()}}
