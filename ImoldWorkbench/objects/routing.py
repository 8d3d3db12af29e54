"""Route traces between pins on a forming setup (strain-aware, Solver.routing.route) and turn
the result into an ordinary, editable Trace linked to its two pins.

Obstacles (sheet mm), for a route of net N (the net of its pins, if any): every pad not on N
(clearance: the route's), every courtyard of a component other than the two pins' own (no
trace under another part's body: clearance 0), and every segment of every trace of another
net (clearance: the route's plus half that trace's width). Copper of N itself is no obstacle.
In front of each elongated pad not reached by a trace yet, a 3 mm keep-out along its long axis
(both ends) stays free with room for that pad's own trace beside it (the route's clearance and
half width), so routing one net does not close another pin's only way out (pads in a row, like
an FFC tail's contacts, can be left only along their long axis); a keep-out next to the route's
own ends is left out (a part placed there closes that way already). The strain limit and window are the trace ink's StrainLimit and the Trace default Window. The
Trace's control points are the route's (Pattern2D, Smoothing FourPoint at the route's levels),
its StartPin / EndPin the two pins, and it is added to N's Traces. If no route keeps the strain
within the limit, the best one is created anyway and a warning names its worst spot; the
Trace's own check then FAILs there (hot-spot marker).
"""

import numpy as np

from ImoldWorkbench.app.doc_edit import all_or_nothing
from ImoldWorkbench.app.freecad_env import ensure_freecad
from ImoldWorkbench.app.units import to_mm
from ImoldWorkbench.objects import component, read_scope
from ImoldWorkbench.objects.net import DEFAULT_CLEARANCE_MM, add_trace
from ImoldWorkbench.objects.net_lookup import is_net, net_of_pin, net_tables, trace_net
from ImoldWorkbench.objects.net_analysis import unrouted_connections
from ImoldWorkbench.objects.stored_map import get_forming_map, is_forming_setup
from ImoldWorkbench.objects.trace import (TRACE_PARAMETERS, is_trace, make_trace_2d,
                                          sheet_polyline)

FreeCAD = ensure_freecad()

DEFAULT_WIDTH_MM = 0.5
DEFAULT_WINDOW_MM = next(p[4] for p in TRACE_PARAMETERS if p[1] == "Window")


ESCAPE_MM = 3.0        # length of the keep-out kept free in front of an unrouted pad's ends


def escape_segments(fp, x, y, rotation, length=ESCAPE_MM):
    """[(pad number, a (2,), b (2,), pad width)]: for each elongated pad (long / short side
    >= 1.5) of footprint ``fp`` placed at (x, y, rotation deg), the segments ``length`` mm
    straight out of both ends of its long axis (sheet mm): the only ways out of pads in a row,
    like an FFC tail's contacts."""
    import math
    from ImoldWorkbench.Solver.footprint import rotation_matrix
    R = rotation_matrix(rotation)
    out = []
    for pad in fp.pads:
        w, h = (float(v) for v in pad.size)
        if not pad.number or max(w, h) < 1.5 * min(w, h):
            continue
        ang = math.radians(float(pad.rotation) + float(rotation) + (0.0 if w >= h else 90.0))
        d = np.array([math.cos(ang), math.sin(ang)])
        c = np.asarray(pad.position, dtype=float) @ R.T + (x, y)
        half = 0.5 * max(w, h)
        out += [(pad.number, c + s * half * d, c + s * (half + length) * d, min(w, h))
                for s in (1.0, -1.0)]
    return out


MIN_ROW = 4            # elongated pads that make a part a connector row (an FFC tail, a header)


def row_contacts(fp, x, y, rotation):
    """The pad numbers of fp's connector row (its elongated pads, see escape_segments) in
    order along the row, for fp placed at (x, y, rotation deg); [] when it has fewer than
    MIN_ROW of them (a part, not a connector)."""
    from ImoldWorkbench.Solver.footprint import rotation_matrix
    numbers = sorted({n for n, _a, _b, _w in escape_segments(fp, x, y, rotation)})
    if len(numbers) < MIN_ROW:
        return []
    R = rotation_matrix(rotation)
    pos = np.array([fp.pad(n).position for n in numbers], dtype=float) @ R.T
    axis = np.linalg.svd(pos - pos.mean(axis=0))[2][0]       # the row's direction
    if axis[0] < -1e-9 or (abs(axis[0]) <= 1e-9 and axis[1] < 0):
        axis = -axis
    along = pos @ axis
    return [numbers[i] for i in np.argsort(along, kind="stable")]


def _escape_stubs(comp, routed_pins, ends, keep):
    """{pin: [(a, b), ...]}: the escape segments of comp's pads not yet reached by a trace; a
    segment within ``keep`` mm of one of the route's ``ends`` (2,) is left out (a part placed
    there already closes that way, and the route must reach its own pin)."""
    from ImoldWorkbench.Solver.nets import point_segment_distance
    out = {}
    segs = escape_segments(component.footprint_of(comp), comp.X.Value, comp.Y.Value,
                           comp.Rotation.Value)
    for number, a, b, _w in segs:
        name = "%s.%s" % (comp.Reference, number)
        if name in routed_pins:
            continue
        if ends is not None:
            P = np.asarray(ends, dtype=float)
            dist, _t = point_segment_distance(P, np.tile(a, (len(P), 1)), np.tile(b, (len(P), 1)))
            if np.any(dist < keep):
                continue
        out.setdefault(name, []).append((a, b))
    return out


def _obstacles(setup, net_name, pins_here, comps_here, clearance, width, ends=None):
    from ImoldWorkbench.Solver.routing import Obstacle
    pin_net, trace_names = net_tables(setup)
    routed = set()
    for t in setup.Document.Objects:
        if is_trace(t) and t.Setup == setup:
            routed.update(p for p in (t.StartPin, t.EndPin) if p)
    obs = []
    for comp in component.components_of(setup):
        if comp not in comps_here:
            obs.append(Obstacle(tuple(map(tuple, component.courtyard(comp))), 0.0,
                                "courtyard of " + comp.Reference))
        stubs = _escape_stubs(comp, routed, ends, 2.0 * (clearance + 0.5 * width))
        for pin in component.pins(comp):
            same = pin in pins_here or (net_name is not None and pin_net.get(pin) == net_name)
            if not same:
                obs.append(Obstacle(tuple(map(tuple, component.pin_polygon(comp, pin))),
                                    clearance, "pad " + pin))
                # room for that pad's own trace (as wide as this one) beside the keep-out
                obs.extend(Obstacle((tuple(a), tuple(b)), clearance + 0.5 * width,
                                    "way out of pad " + pin) for a, b in stubs.get(pin, ()))
    for t in setup.Document.Objects:
        if not is_trace(t) or t.Setup != setup:
            continue
        tnet = trace_net(t, pin_net, trace_names)
        if net_name is not None and tnet == net_name:
            continue
        if {t.StartPin, t.EndPin} == set(pins_here):
            continue                        # an earlier route between the same pins
        try:
            pts, closed = sheet_polyline(t)
        except Exception:
            continue                        # a broken trace: it reports its own error
        if closed:
            pts = np.vstack([pts, pts[:1]])
        obs.append(Obstacle(tuple(map(tuple, pts)), clearance + 0.5 * to_mm(t.Width),
                            "trace " + t.Label, path=True))
    return obs


def plan_route(setup, pin_a, pin_b, width=DEFAULT_WIDTH_MM, clearance=None, ink=None,
               levels=4):
    """Solver RouteResult between two pins, without changing the document; also the net name
    (or None). ValueError (RouteError) naming the problem."""
    if not is_forming_setup(setup):
        raise ValueError("route needs a FormingSetup, got %r" % (getattr(setup, "Label", setup),))
    with read_scope.reading(setup.Document):
        return _plan_route(setup, pin_a, pin_b, width, clearance, ink, levels)


def _plan_route(setup, pin_a, pin_b, width, clearance, ink, levels):
    from ImoldWorkbench.Solver.routing import route as solver_route
    doc = setup.Document
    if pin_a == pin_b:
        raise ValueError("route from pin %s to itself" % pin_a)
    comp_a, _ = component.find_pin(doc, pin_a)
    comp_b, _ = component.find_pin(doc, pin_b)
    for p, c in ((pin_a, comp_a), (pin_b, comp_b)):
        if c.Setup != setup:
            raise ValueError("pin %s belongs to %s on another forming setup" % (p, c.Reference))
    na, nb = net_of_pin(doc, pin_a), net_of_pin(doc, pin_b)
    if na is not None and nb is not None and na != nb:
        raise ValueError("route between pins of different nets: %s is in net '%s', %s in net "
                         "'%s'" % (pin_a, na.NetName, pin_b, nb.NetName))
    net = na or nb
    if clearance is None:
        clearance = to_mm(net.Clearance) if net is not None else DEFAULT_CLEARANCE_MM
    width, clearance = to_mm(width), to_mm(clearance)
    limit = float(ink.StrainLimit) if ink is not None else _default_limit(doc)
    start = component.pins(comp_a)[pin_a]
    end = component.pins(comp_b)[pin_b]
    obs = _obstacles(setup, net.NetName if net is not None else None, {pin_a, pin_b},
                     {comp_a, comp_b}, clearance, width, ends=[start, end])
    res = solver_route(get_forming_map(setup), start, end, width=width, clearance=clearance,
                       obstacles=obs, strain_limit=limit, window=DEFAULT_WINDOW_MM,
                       levels=levels)
    return res, net


def _default_limit(doc):
    """The strain limit of the ink a new trace would get (the document's first ink, else the
    shipped example ink's)."""
    from ImoldWorkbench.objects import object_types
    for o in doc.Objects:
        if object_types.is_of_type(o, object_types.INK):
            return float(o.StrainLimit)
    from ImoldWorkbench.Solver.ink import example_ink_path, load_ink
    return float(load_ink(example_ink_path()).strain_limit)


def _trace_from(setup, res, net, pin_a, pin_b, width, name, properties):
    props = dict(properties)
    props.setdefault("Smoothing", "FourPoint" if res.levels > 0 else "Sketch")
    if res.levels > 0:
        props.setdefault("Levels", int(res.levels))
    t = make_trace_2d(setup, res.control_points, width=width, name=name, StartPin=pin_a,
                      EndPin=pin_b, **props)
    t.Label = "%s %s-%s" % (name, pin_a, pin_b)
    if net is not None:
        add_trace(net, t)
    if not res.passes:
        FreeCAD.Console.PrintWarning(
            "iMold: no route from %s to %s within the limits; created the best one (%s): %s\n"
            % (pin_a, pin_b, t.Label, "; ".join(res.reasons)))
    return t


def route(setup, pin_a, pin_b, width=DEFAULT_WIDTH_MM, clearance=None, name="Route",
          **properties):
    """Route a Trace of ``width`` mm from pin ``pin_a`` to ``pin_b`` ("U1.1") on ``setup``
    around high strain and other nets' copper (``clearance`` mm, default the net's), see the
    module docstring. Trace properties (Ink, Window, ...) as in make_trace. Returns the Trace
    (not recomputed). ValueError naming the problem (pins of different nets, unknown pin,
    pins walled in or cut off by obstacles); the document then stays as it was."""
    ink = properties.get("Ink", properties.get("ink"))
    res, net = plan_route(setup, pin_a, pin_b, width, clearance, ink)
    with all_or_nothing(setup.Document, "Route %s-%s" % (pin_a, pin_b)):
        return _trace_from(setup, res, net, pin_a, pin_b, to_mm(width), name, properties)


def route_net(net, width=DEFAULT_WIDTH_MM, clearance=None, name="Route", **properties):
    """Route every unrouted connection of ``net`` (its ratsnest: nearest pins between the
    groups its copper does not join yet), one after another, each avoiding what was routed
    before. Returns the new Traces (an empty list when the net is connected). All or nothing:
    when one connection cannot be routed, none is kept and ValueError says which."""
    if not is_net(net):
        raise ValueError("route_net needs a Net, got %r" % (getattr(net, "Label", net),))
    setup = net.Setup
    if not is_forming_setup(setup):
        raise ValueError("net '%s' has no forming setup" % net.NetName)
    todo = unrouted_connections(net)
    ink = properties.get("Ink", properties.get("ink"))
    made = []
    with all_or_nothing(setup.Document, "Route net %s" % net.NetName):
        for a, b, _pa, _pb in todo:
            try:
                res, _n = plan_route(setup, a, b, width, clearance, ink)
            except ValueError as exc:
                raise ValueError("net '%s': connection %s - %s: %s"
                                 % (net.NetName, a, b, exc)) from None
            made.append(_trace_from(setup, res, net, a, b, to_mm(width), name, properties))
    return made

