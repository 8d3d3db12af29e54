"""The formed circuit of a FormingSetup as plain data for the STEP export
(app.export_step.formed_circuit_shapes): its traces and components, in document order.

``step_items_from_document(setup)`` -> (fmap, traces, components): the setup's FormingMap,
trace dicts (name = the trace's Label, net = its net's NetName, points2d = sheet_polyline, the
printed centre line after smoothing and pin snapping, width = Width in mm, closed) and component
dicts (ref, value, package, pads = the placed footprint's pad outlines on the sheet, body = the
body outline on the best-fit plane of the formed surface under the courtyard (as the
Component's own Shape places it), its normal and BodyHeight; None for height 0). A trace's net:
the Net whose Traces list holds it, else the net of its StartPin, else of its EndPin.
``formed_circuit(setup, ribbons=True)`` returns the named shapes directly.
"""

import numpy as np

from ImoldWorkbench.app import component_shapes
from ImoldWorkbench.app.export_step import formed_circuit_shapes
from ImoldWorkbench.app.units import to_mm
from ImoldWorkbench.objects.component_geometry import components_of, placed_footprint
from ImoldWorkbench.objects.net_lookup import net_of_pin, nets_of
from ImoldWorkbench.objects.stored_map import get_forming_map, is_forming_setup
from ImoldWorkbench.objects.trace import is_trace, sheet_polyline


def traces_of(setup):
    """The Trace objects on ``setup`` (document order)."""
    return [o for o in setup.Document.Objects if is_trace(o) and o.Setup == setup]


def net_name_of_trace(trace, nets=None):
    """The name of the trace's net ("" when it is on none)."""
    nets = nets_of(trace.Setup) if nets is None else nets
    for n in nets:
        if trace in list(n.Traces):
            return n.NetName or n.Label
    for pin in (trace.StartPin, trace.EndPin):
        if pin:
            n = net_of_pin(trace.Document, pin)
            if n is not None:
                return n.NetName or n.Label
    return ""


def trace_item(trace, nets=None):
    """The export dict of one Trace."""
    pts, closed = sheet_polyline(trace)
    return {"name": trace.Label, "net": net_name_of_trace(trace, nets),
            "points2d": np.asarray(pts, dtype=float), "width": to_mm(trace.Width),
            "closed": bool(closed)}


def component_item(comp, fmap):
    """The export dict of one Component on the map fmap."""
    try:
        placed = placed_footprint(comp)
    except ValueError as exc:
        raise ValueError("component %s cannot be exported: %s" % (comp.Reference, exc)) from None
    pads = [{"number": p.number, "polygon": np.asarray(p.outline, dtype=float)}
            for p in placed.pads]
    body = None
    height = to_mm(comp.BodyHeight)
    if height > 0:
        frame = component_shapes.local_frame(fmap, placed)
        o, n, e1, e2 = frame["origin"], frame["normal"], frame["e1"], frame["e2"]
        d = np.asarray(placed.body, dtype=float) - np.array([placed.x, placed.y])
        body = {"outline3d": o + d[:, :1] * e1 + d[:, 1:2] * e2, "normal": n, "height": height}
    return {"ref": comp.Reference, "value": comp.Value, "package": comp.Package or
            placed.footprint.name, "pads": pads, "body": body}


def step_items_from_document(setup):
    """(fmap, traces, components) of a recomputed FormingSetup (see the module docstring);
    ValueError when setup is not a FormingSetup or has no results."""
    if not is_forming_setup(setup):
        raise ValueError("%r is not a FormingSetup" % (getattr(setup, "Label", setup),))
    fmap = get_forming_map(setup)
    nets = nets_of(setup)
    traces = [trace_item(t, nets) for t in traces_of(setup)]
    comps = [component_item(c, fmap) for c in components_of(setup)]
    return fmap, traces, comps


def formed_circuit(setup, ribbons=True):
    """[(name, Part.Shape)] of the setup's formed circuit (app.export_step)."""
    fmap, traces, comps = step_items_from_document(setup)
    return formed_circuit_shapes(fmap, traces, comps, ribbons=ribbons)
