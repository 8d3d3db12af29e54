"""What a forming setup prints, collected from the document as the plain data of
app.print_geometry.build_print_layers: its traces' printed centre lines (trace.sheet_polyline)
and widths, its components' pads (component_geometry pads on the sheet) and adhesive dots
(ConductiveDots / StructuralDotsAt), the sheet outline (the setup's SheetFrame) and each
feature's net (Net objects: a trace listed in a net's Traces or ending at one of its pins; a pad
by its pin name). No document changes.

A trace or component that cannot give its geometry (no sketch, a footprint that does not place)
is left out with a warning naming it and why.
"""

import json

from ImoldWorkbench.app.units import to_mm
from ImoldWorkbench.objects.component_geometry import components_of, placed_footprint
from ImoldWorkbench.objects.net_lookup import net_tables, trace_net
from ImoldWorkbench.objects.stored_map import is_forming_setup
from ImoldWorkbench.objects.trace import is_trace, sheet_polyline


def traces_of(setup):
    """The Trace objects on ``setup`` (document order)."""
    return [o for o in setup.Document.Objects if is_trace(o) and o.Setup == setup]


def sheet_outline(setup):
    """The clamped frame of a recomputed setup as a (4,2) rectangle list, sheet mm."""
    frame = list(getattr(setup, "SheetFrame", []) or [])
    if len(frame) != 4 or not setup.SolveStamp:
        raise ValueError("forming setup '%s' has no results yet (no sheet frame): recompute it"
                         % setup.Label)
    u0, u1, v0, v1 = (float(c) for c in frame)
    return [(u0, v0), (u1, v0), (u1, v1), (u0, v1)]


def collect(setup):
    """{"traces", "pads", "conductive_dots", "structural_dots", "outline", "components"
    (placement rows for export_placement), "warnings", "trace_objects", "component_objects"}."""
    if not is_forming_setup(setup):
        raise ValueError("%r is not a FormingSetup" % (getattr(setup, "Label", setup),))
    outline = sheet_outline(setup)
    by_pin, by_trace = net_tables(setup)
    warnings, traces, pads, cdots, sdots, rows = [], [], [], [], [], []
    tobjs, cobjs = traces_of(setup), components_of(setup)
    for t in tobjs:
        try:
            pts, closed = sheet_polyline(t)
            if closed and len(pts) > 2:
                pts = list(pts) + [pts[0]]
            width = to_mm(t.Width)
        except Exception as exc:
            warnings.append("trace '%s' left out of the print layers: %s"
                            % (t.Label, " ".join(str(exc).split())))
            continue
        traces.append({"name": t.Label, "net": trace_net(t, by_pin, by_trace), "width": width,
                       "points": [(float(x), float(y)) for x, y in pts]})
    for c in cobjs:
        try:
            placed = placed_footprint(c)
        except Exception as exc:
            warnings.append("component '%s' left out of the print layers: %s"
                            % (c.Label, " ".join(str(exc).split())))
            continue
        for k, p in enumerate(placed.pads):
            name = "%s.%s" % (c.Reference, p.number or "#%d" % (k + 1))
            pads.append({"name": name, "net": by_pin.get(name),
                         "polygon": [(float(x), float(y)) for x, y in p.outline]})
        numbers = list(c.PadNumbers)
        for k, d in enumerate(c.ConductiveDots):
            cdots.append({"ref": c.Reference, "pad": numbers[k] if k < len(numbers) else "",
                          "x": float(d.x), "y": float(d.y), "diameter": float(d.z)})
        for d in c.StructuralDotsAt:
            sdots.append({"ref": c.Reference, "x": float(d.x), "y": float(d.y),
                          "diameter": float(d.z)})
        rows.append({"ref": c.Reference, "value": c.Value, "package": c.Package,
                     "x": float(placed.x), "y": float(placed.y),
                     "rotation": float(placed.rotation), "side": "top"})
    return {"traces": traces, "pads": pads, "conductive_dots": cdots, "structural_dots": sdots,
            "outline": outline, "components": rows, "warnings": warnings,
            "trace_objects": tobjs, "component_objects": cobjs}


def signature(data, fiducials, margin):
    """A text that changes whenever the printed inputs change (skips needless rebuilds)."""
    keys = ("traces", "pads", "conductive_dots", "structural_dots", "outline")
    return json.dumps([{k: data[k] for k in keys}, fiducials, margin], sort_keys=True,
                      default=str)
