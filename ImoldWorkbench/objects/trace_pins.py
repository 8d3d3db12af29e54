"""Trace ends at component pins (StartPin / EndPin, names like "U1.1"): which components a
trace depends on, and its printed pattern with the ends snapped to the pads.

Snapping (sheet coordinates, mm): ``Centre`` replaces the end point by the pad's centre, so a
trace follows its part when the part moves; ``Edge`` puts it on the pad outline at the point
nearest to the trace's next point (the trace enters the pad from its side; when that next point
lies on the pad already, the centre is used). A closed trace cannot end at a pin.
"""

import numpy as np

from ImoldWorkbench.objects import component

END_PROPERTIES = (("StartPin", 0, 1), ("EndPin", -1, -2))


def pin_names(trace):
    """The trace's pins that are set, [(property name, pin name)]."""
    return [(p, getattr(trace, p)) for p, _i, _n in END_PROPERTIES if getattr(trace, p, "")]


def link_pin_components(trace):
    """Keep trace.PinComponents = the components of its pins."""
    component.link_pin_components(trace, [name for _prop, name in pin_names(trace)])


def _nearest_on_outline(poly, p):
    """Point (2,) of the closed polygon's outline (k,2) nearest to p (2,)."""
    a = poly
    b = np.roll(poly, -1, axis=0)
    ab = b - a
    t = np.clip(np.einsum("ij,ij->i", p - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab),
                                                                1e-30), 0.0, 1.0)
    q = a + t[:, None] * ab
    return q[int(np.argmin(np.hypot(*(q - p).T)))]


def pin_point(trace, prop, name, neighbour):
    """Where the trace's end at pin ``name`` goes (2,) mm; ValueError naming the problem."""
    from ImoldWorkbench.Solver.footprint import point_in_polygon
    try:
        comp, _num = component.find_pin(trace.Document, name)
    except ValueError as exc:
        raise ValueError("trace '%s': %s %s" % (trace.Label, prop, exc)) from None
    if comp.Setup != trace.Setup:
        raise ValueError("trace '%s': %s %s belongs to component %s on another forming setup"
                         % (trace.Label, prop, name, comp.Reference))
    centre = np.asarray(component.pins(comp)[name], dtype=float)
    if getattr(trace, "PinSnap", "Centre") != "Edge":
        return centre
    poly = np.asarray(component.pin_polygon(comp, name), dtype=float)
    if point_in_polygon(neighbour, poly):
        return centre
    return _nearest_on_outline(poly, np.asarray(neighbour, dtype=float))


def snap_to_pins(trace, pts, closed):
    """pts (k,2) with the ends at the trace's pins moved onto them (a copy when changed)."""
    ends = pin_names(trace)
    if not ends:
        return pts
    if closed:
        raise ValueError("trace '%s' is a closed loop: it cannot start or end at a pin (%s)"
                         % (trace.Label, ", ".join(n for _p, n in ends)))
    pts = np.array(pts, dtype=float)
    for prop, idx, nb in END_PROPERTIES:
        name = getattr(trace, prop, "")
        if name:
            pts[idx] = pin_point(trace, prop, name, pts[nb] if len(pts) > 1 else pts[idx])
    # an end snapped onto its neighbour would make a zero-length segment
    keep = np.r_[True, np.hypot(*np.diff(pts, axis=0).T) > 1e-9]
    if not keep[-1]:
        keep[-1], keep[-2] = True, False
    return pts[keep]


def check_pins(setup, props):
    """Before a trace is created: its StartPin / EndPin (in props) exist on ``setup``."""
    for prop in ("StartPin", "EndPin"):
        name = props.get(prop)
        if not name:
            continue
        comp, _num = component.find_pin(setup.Document, str(name))
        if comp.Setup != setup:
            raise ValueError("%s %s belongs to component %s on another forming setup"
                             % (prop, name, comp.Reference))
