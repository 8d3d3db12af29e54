"""Trace (Part::FeaturePython): a conductive line printed on the substrate, its 3D wire on the
formed part, strain, width, resistance and the ink's failure rules.

A trace links a FormingSetup and a substrate sketch (``Edges``: numbered as in sketch edit mode,
see trace_edges) or carries its own 2D pattern
(``Pattern2D``, made by make_trace_on_part). On recompute: chain the sketch edges, optionally
four-point subdivide, attach the nodes on the substrate mesh D, evaluate them on S (its Shape =
the 3D polyline through the nodes), strain/width/resistance, failure rules. Results as
properties; ``StrainColors`` (one colour per wire edge) and ``StatusColor`` are data, so they
survive a headless save; the view provider shows them. Hot spots are small spheres in a
Part::Feature child (``HotSpotMarkers``). Each trace is one row of the iMold report.

Substrate coordinates are the raw points of SubstrateMesh, (u, v, 0) in mm; a substrate sketch
is placed with SubstrateMesh.Placement so that sketch coordinates are (u, v).
A bad input (trace off the sheet, a deleted or zero-length edge, sketch off the substrate plane,
width <= 0, level outside 0..8) is refused by make_* with a ValueError naming it; met on
recompute it makes Status ERROR with the reason in Reasons and one line in the report view (no
traceback): the older numbers stay, marked Stale, and the wire turns grey.
"""

import json
import math

import numpy as np

from ImoldWorkbench.app.doc_edit import all_or_nothing
from ImoldWorkbench.app import restore_hooks
from ImoldWorkbench.app.freecad_env import ensure_freecad
from ImoldWorkbench.app.properties import add_properties
from ImoldWorkbench.app.sketch_geometry import (global_placement, shape_points, sketch_pattern,
                                                to_substrate)
from ImoldWorkbench.app.units import to_mm
from ImoldWorkbench.objects import object_types, report, trace_edges
from ImoldWorkbench.objects.proxy_base import ProxyBase
from ImoldWorkbench.objects.stored_map import get_forming_map, is_forming_setup
from ImoldWorkbench.objects.ink import default_ink, ink_from_object
from ImoldWorkbench.objects.trace_pins import check_pins, link_pin_components, snap_to_pins

FreeCAD = ensure_freecad()

STATE_VERSION = 2           # 2: Edges in sketch edit-mode numbers (1-based); 1 was 0-based
SMOOTHING_MODES = ["Sketch", "FourPoint"]
PIN_SNAP_MODES = ["Centre", "Edge"]
PASS_COLOR = (0.0, 0.67, 0.0)
FAIL_COLOR = (0.9, 0.0, 0.0)
STALE_COLOR = (0.55, 0.55, 0.55)    # a trace in ERROR: its wire is from an earlier recompute
TRACE_PARAMETERS = [
    # (type, name, group, tooltip, default)
    ("App::PropertyLink", "Setup", "Trace", "The FormingSetup whose map the trace lies on", None),
    ("App::PropertyLink", "Sketch", "Trace", "Substrate sketch holding the trace's edges", None),
    ("App::PropertyIntegerList", "Edges", "Trace", trace_edges.EDGES_TOOLTIP, None),
    ("App::PropertyVectorList", "Pattern2D", "Trace",
     "Substrate polyline (u, v, 0) in mm, used when no Sketch is linked (make_trace_on_part)", None),
    ("App::PropertyBool", "Closed", "Trace", "Pattern2D is a closed loop", False),
    ("App::PropertyLength", "Width", "Trace", "Printed trace width", 1.0),
    ("App::PropertyLink", "Ink", "Trace", "Ink record (sheet resistance, limits, g table)", None),
    ("App::PropertyEnumeration", "Smoothing", "Trace",
     "Sketch: the geometry as drawn; FourPoint: the chained vertices are control points of "
     "four-point interpolatory subdivision", SMOOTHING_MODES),
    ("App::PropertyInteger", "Levels", "Trace", "Four-point subdivision levels (0..8)", 4),
    ("App::PropertyLength", "Window", "Trace", "Length of printed trace over which the max local "
     "strain is measured", 1.0),
    ("App::PropertyLength", "SampleSpacing", "Trace",
     "Sampling step along arcs and B-splines in Sketch mode", 0.5),
    ("App::PropertyFloat", "ResistanceBudget", "Trace",
     "Maximum resistance after forming, ohm (0 = the ink's budget, if any)", 0.0),
    ("App::PropertyString", "StartPin", "Connection",
     "Pin the trace starts at (e.g. U1.1, empty = none): its first point snaps to that pad",
     ""),
    ("App::PropertyString", "EndPin", "Connection",
     "Pin the trace ends at (e.g. R3.2, empty = none): its last point snaps to that pad", ""),
    ("App::PropertyEnumeration", "PinSnap", "Connection",
     "Centre: an end at a pin moves to the pad centre; Edge: to the nearest point of the pad "
     "outline (the trace enters the pad from its side)", PIN_SNAP_MODES),
    ("App::PropertyLinkList", "PinComponents", "Connection",
     "The components of StartPin and EndPin (kept by iMold, so moving a part recomputes the "
     "trace)", None),
]
TRACE_RESULTS = [
    ("App::PropertyLength", "Length2D", "Printed (substrate) length"),
    ("App::PropertyLength", "Length3D", "Length on the formed part"),
    ("App::PropertyFloat", "Strain", "Overall strain L3D/L2D - 1"),
    ("App::PropertyFloat", "MaxLocalStrain", "Largest strain over any Window of printed length"),
    ("App::PropertyVector", "MaxLocalStrainAt", "Centre of that window on the part (mm)"),
    ("App::PropertyVector", "MaxLocalStrainAt2D", "Centre of that window on the substrate (u,v,0)"),
    ("App::PropertyLength", "Width3DMin", "Smallest formed width"),
    ("App::PropertyFloat", "InkThicknessRatioMin", "Smallest ink thickness after forming over "
     "print thickness (1 / areal stretch; incompressible ink)"),
    ("App::PropertyFloat", "InkThickness3DMin", "Ink PrintThickness x InkThicknessRatioMin, um"),
    ("App::PropertyFloat", "Resistance2D", "Resistance as printed, ohm (R0)"),
    ("App::PropertyFloat", "Resistance3D", "Predicted resistance after forming, ohm"),
    ("App::PropertyString", "Status", "PASS, FAIL or ERROR (Reasons says why; empty until "
     "computed)"),
    ("App::PropertyBool", "Stale", "True when Status is ERROR: the numbers, wire and hot spots are "
     "from the last successful recompute, not the design as it is now"),
    ("App::PropertyStringList", "Reasons", "Why the trace fails"),
    ("App::PropertyVectorList", "HotSpots", "Hot-spot locations on the part (mm)"),
    ("App::PropertyVectorList", "HotSpots2D", "Hot-spot locations on the substrate (u,v,0)"),
    ("App::PropertyString", "HotSpotData", "Hot spots as JSON (rule, value, points)"),
    ("App::PropertyInteger", "Nodes", "Attribute nodes on the substrate mesh"),
    ("App::PropertyInteger", "EdgeNodes", "Nodes at crossings with mesh edges"),
    ("App::PropertyColorList", "StrainColors", "Colour of each wire edge by strain "
     "(green 0 - yellow - red at the ink's strain limit)"),
    ("App::PropertyColor", "StatusColor", "Green PASS, red FAIL"),
    ("App::PropertyLink", "HotSpotMarkers", "Part::Feature child with a sphere at each hot spot"),
]


def _setup_check(setup):
    if not is_forming_setup(setup):
        raise ValueError("trace needs a FormingSetup, got %r" % (getattr(setup, "Label", setup),))


def _check_trace_inputs(width, levels, window, spacing, smoothing):
    if not (math.isfinite(width) and width > 0):
        raise ValueError("trace Width must be > 0 mm, got %g" % width)
    if isinstance(levels, bool) or int(levels) != levels or not 0 <= int(levels) <= 8:
        raise ValueError("trace Levels (four-point subdivision) must be an integer in 0..8, "
                         "got %r" % (levels,))
    if not (math.isfinite(window) and window > 0):
        raise ValueError("trace Window must be > 0 mm, got %g" % window)
    if not (math.isfinite(spacing) and spacing > 0):
        raise ValueError("trace SampleSpacing must be > 0 mm, got %g" % spacing)
    if smoothing not in SMOOTHING_MODES:
        raise ValueError("trace Smoothing must be one of %s, got %r" % (SMOOTHING_MODES, smoothing))


def strain_colors(strain, limit):
    """RGB (k,3): green at strain <= 0, yellow at limit/2, red at >= limit."""
    t = np.clip(np.asarray(strain, dtype=float) / float(limit), 0.0, 1.0)
    stops = np.array([0.0, 0.5, 1.0])
    rgb = np.array([[0.0, 0.8, 0.0], [1.0, 1.0, 0.0], [1.0, 0.0, 0.0]])
    return np.column_stack([np.interp(t, stops, rgb[:, k]) for k in range(3)])


class Trace(ProxyBase):
    """Proxy of a Trace (Part::FeaturePython), see the module docstring."""

    TYPE = object_types.TRACE
    STATE_VERSION = STATE_VERSION

    def __init__(self, obj):
        super().__init__(obj)
        add_properties(obj, TRACE_PARAMETERS, TRACE_RESULTS)
        obj.setEditorMode("PinComponents", 1)

    def init_runtime(self):
        self.last_error = None      # exception of the last failed recompute
        self.last_result = None

    def loads(self, state):
        super().loads(state)
        self.saved_version = trace_edges.saved_version(state)

    def onDocumentRestored(self, obj):
        self.init_runtime()
        add_properties(obj, TRACE_PARAMETERS, TRACE_RESULTS)
        obj.setEditorMode("PinComponents", 1)
        self._setting_edges = True      # the file's indices are right for its sketch
        try:
            moved = trace_edges.migrate_edges(obj, getattr(self, "saved_version", STATE_VERSION))
        finally:
            self._setting_edges = False
        self.saved_version = STATE_VERSION
        self.capture_edge_tags(obj)
        if moved:
            obj.purgeTouched()          # the same edges under their new numbers
        restore_hooks.restored(obj)

    def onChanged(self, obj, prop):
        if prop in ("Edges", "Sketch") and not getattr(self, "_setting_edges", False):
            self.capture_edge_tags(obj)
        if prop in ("StartPin", "EndPin") and "PinComponents" in obj.PropertiesList:
            link_pin_components(obj)

    def capture_edge_tags(self, obj):
        """Remember the Sketcher geometry tags of the trace's edges, so that deleting a sketch
        edge (which renumbers the others) is detected instead of the trace silently following
        a neighbour. FreeCAD 0.20 renews tags when a file is loaded (they survive undo/redo
        and edits), so they are captured again on restore, when the saved numbers are right."""
        self.edge_tags = trace_edges.edge_tags(obj)

    def edge_indices(self, obj):
        """The trace's 0-based sketch geometry indices now (None = all non-construction edges),
        following renumbering; ValueError naming the problem when an edge was deleted."""
        idx = trace_edges.property_indices(obj)
        if not idx:
            return None
        tags = getattr(self, "edge_tags", None)
        if not tags or len(tags) != len(idx):
            self.capture_edge_tags(obj)
            return idx
        now = trace_edges.follow_renumbering(obj, tags)
        if now != idx:
            self._setting_edges = True
            try:
                trace_edges.set_property_indices(obj, now)
            finally:
                self._setting_edges = False
        return now

    def _warn_curved_control_edges(self, obj, chain):
        """FourPoint keeps only the chain's vertices: say so (once per session and trace)
        when some of the edges are arcs or splines, whose shape is then not printed."""
        geo = obj.Sketch.Geometry
        curved = [i for i in chain if type(geo[i]).__name__ != "LineSegment"]
        key = (obj.Sketch.Name, tuple(curved))
        if curved and getattr(self, "_curved_warned", None) != key:
            self._curved_warned = key
            FreeCAD.Console.PrintWarning(
                "iMold: trace '%s' uses FourPoint smoothing: only the end points of its %d "
                "arc/spline edge(s) are used as control points, their curvature is not printed "
                "(use Smoothing = Sketch to print them as drawn)\n" % (obj.Label, len(curved)))

    def pattern(self, obj):
        """(substrate points (k,2) mm, closed) before subdivision, the ends snapped to their
        pins (StartPin / EndPin)."""
        pts, closed = self._raw_pattern(obj)
        return snap_to_pins(obj, pts, closed), closed

    def _raw_pattern(self, obj):
        if obj.Sketch is not None:
            pts, closed, chain = sketch_pattern(obj.Sketch, self.edge_indices(obj),
                                                obj.Smoothing, to_mm(obj.SampleSpacing))
            if obj.Smoothing == "FourPoint":
                self._warn_curved_control_edges(obj, chain)
            if getattr(obj.Sketch, "ImoldSetup", None) == obj.Setup:
                # A substrate sketch: its own coordinates are substrate (u, v) mm, wherever the
                # substrate is displayed (the setup keeps the sketch on it).
                return pts[:, :2].copy(), closed
            return to_substrate(obj.Setup, global_placement(obj.Sketch), pts), closed
        if len(obj.Pattern2D) < 2:
            raise ValueError("trace '%s' has neither a Sketch nor a Pattern2D" % obj.Label)
        return np.array([(p.x, p.y) for p in obj.Pattern2D], dtype=float), bool(obj.Closed)

    def compute(self, obj):
        """Everything the trace shows, computed without touching the document (dict)."""
        from ImoldWorkbench.Solver.curves import attach_curve, four_point_subdivide
        from ImoldWorkbench.Solver.ink import apply_rules
        from ImoldWorkbench.Solver.strain import evaluate_trace
        _setup_check(obj.Setup)
        width, window = to_mm(obj.Width), to_mm(obj.Window)
        _check_trace_inputs(width, obj.Levels, window, to_mm(obj.SampleSpacing), obj.Smoothing)
        if obj.Ink is None or not object_types.is_of_type(obj.Ink, object_types.INK):
            raise ValueError("trace '%s' has no Ink (link an ink record)" % obj.Label)
        ink = ink_from_object(obj.Ink)
        fmap = get_forming_map(obj.Setup)
        pts, closed = self.pattern(obj)
        if obj.Smoothing == "FourPoint":
            pts = four_point_subdivide(pts, obj.Levels, closed)
        curve = attach_curve(fmap, pts, closed)
        res = evaluate_trace(fmap, curve, width, ink, window)
        budget = obj.ResistanceBudget if obj.ResistanceBudget > 0 else None
        status, reasons, hot = apply_rules(res, ink, budget)
        return {"curve": curve, "result": res, "status": status, "reasons": reasons,
                "hotspots": hot, "ink": ink}

    def execute(self, obj):
        try:
            try:
                out = self.compute(obj)
            except ValueError as exc:      # the design's problem (InkError too): say so, once
                self.last_error = exc
                self.write_error(obj, exc)
                return
            except Exception as exc:       # a bug: FreeCAD's traceback helps more
                self.last_error = exc
                raise
            self.last_error = None
            if getattr(self, "_said", None) is not None and FreeCAD.GuiUp:
                # replaces the old error in the status bar, as a setup's recovery does
                FreeCAD.Console.PrintMessage("iMold: trace '%s' is OK again: %s\n"
                                             % (obj.Label, out["status"]))
            self._said = None
            self.last_result = out
            self.write(obj, out)
        finally:
            # The report does not depend on the traces (see Report), so nothing recomputes it
            # after them: the sheet is rewritten once when this document's recompute ends,
            # failed traces included.
            report.request_refresh(obj.Document)

    def write_error(self, obj, exc):
        """Status ERROR with the reason, the older results marked Stale (grey wire, no hot-spot
        spheres) and one line in the report view."""
        import Part
        reason = " ".join(str(exc).split())
        obj.Status = "ERROR"
        obj.Reasons = [reason]
        obj.Stale = True
        # every edge grey (not an empty list: the view keeps a per-edge colour list it has)
        edges = 0 if obj.Shape.isNull() else len(obj.Shape.Edges)
        obj.StrainColors = [STALE_COLOR] * edges
        obj.StatusColor = STALE_COLOR
        marker = obj.HotSpotMarkers
        if marker is not None:
            marker.Shape = Part.Shape()
            marker.purgeTouched()
        own = "trace '%s': " % obj.Label
        line = reason[len(own):] if reason.startswith(own) else reason
        if getattr(self, "_said", None) != line:      # once per error, not every recompute
            self._said = line
            FreeCAD.Console.PrintError("iMold: trace '%s' is in error: %s\n" % (obj.Label, line))

    def write(self, obj, out):
        import Part
        res, ink = out["result"], out["ink"]
        V = FreeCAD.Vector
        p3 = res.points3d
        # Zero-length sub-segments (crossings at a curve point or mesh vertex) are dropped from
        # the wire; Part cannot make an edge between coincident points.
        keep = np.r_[True, res.l3d > 1e-9]
        seg_keep = res.l3d > 1e-9
        pts = p3[keep]
        if len(pts) < 2:
            raise ValueError("trace '%s' has zero length on the part" % obj.Label)
        wire = Part.makePolygon([V(*map(float, p)) for p in pts])
        obj.Shape = wire
        cols = strain_colors(res.strain_segments[seg_keep], ink.strain_limit)
        obj.StrainColors = [tuple(map(float, c)) for c in cols]
        obj.StatusColor = PASS_COLOR if out["status"] == "PASS" else FAIL_COLOR
        obj.Length2D = res.length2d
        obj.Length3D = res.length3d
        obj.Strain = res.strain
        obj.MaxLocalStrain = res.max_local_strain
        obj.MaxLocalStrainAt = V(*res.max_local_location3d)
        obj.MaxLocalStrainAt2D = V(res.max_local_location2d[0], res.max_local_location2d[1], 0)
        obj.Width3DMin = res.width3d_min
        obj.InkThicknessRatioMin = float(res.min_thickness_ratio)
        obj.InkThickness3DMin = float(ink.print_thickness * res.min_thickness_ratio)
        obj.Resistance2D = float(res.resistance2d)
        obj.Resistance3D = float(res.resistance3d)
        obj.Status = out["status"]
        obj.Reasons = list(out["reasons"])
        obj.Stale = False
        hot = out["hotspots"]
        obj.HotSpots = [V(*h["point3d"]) for h in hot]
        obj.HotSpots2D = [V(h["point2d"][0], h["point2d"][1], 0) for h in hot]
        obj.HotSpotData = json.dumps(hot)
        obj.Nodes = len(out["curve"])
        obj.EdgeNodes = out["curve"].n_edge_nodes
        marker = obj.HotSpotMarkers
        if marker is not None:
            r = max(2.0 * to_mm(obj.Width), 1.0)
            spheres = [Part.makeSphere(r, V(*h["point3d"])) for h in hot]
            # An empty compound has a void bounding box the 3D view warns about. Part.Compound,
            # not Part.makeCompound: FreeCAD 1.0's makeCompound crashes (SIGSEGV) when FreeCAD
            # is imported as a library (python3 -m ImoldWorkbench check ...).
            marker.Shape = Part.Compound(spheres) if spheres else Part.Shape()
            marker.purgeTouched()

    def report_row(self, obj):
        """This trace's row of the iMold report (see trace_row)."""
        return trace_row(obj)


def sheet_polyline(obj):
    """The trace as printed on the substrate: ((k,2) mm after smoothing, closed)."""
    from ImoldWorkbench.Solver.curves import four_point_subdivide
    pts, closed = obj.Proxy.pattern(obj)
    if obj.Smoothing == "FourPoint":
        pts = four_point_subdivide(pts, obj.Levels, closed)
    return np.asarray(pts, dtype=float), closed


def is_trace(obj):
    return object_types.is_of_type(obj, object_types.TRACE)


_TRACE_ALIASES = {"width": "Width", "ink": "Ink", "smoothing": "Smoothing", "levels": "Levels",
                  "window": "Window", "sample_spacing": "SampleSpacing",
                  "resistance_budget": "ResistanceBudget", "closed": "Closed",
                  "start_pin": "StartPin", "end_pin": "EndPin", "pin_snap": "PinSnap"}


def _normalise_trace_props(props):
    out = {}
    names = {p[1] for p in TRACE_PARAMETERS}
    for k, v in props.items():
        name = _TRACE_ALIASES.get(k, k)
        if name not in names or name in ("Setup", "Sketch", "Edges", "Pattern2D",
                                          "PinComponents"):
            raise TypeError("unknown Trace property %r (valid: Width, Ink, Smoothing, Levels, "
                            "Window, SampleSpacing, ResistanceBudget, StartPin, EndPin, "
                            "PinSnap)" % k)
        out[name] = v
    return out


def _create_trace(setup, name, width, props, fill):
    """Validate, then create a Trace + its hot-spot child, register it in the report."""
    _setup_check(setup)
    props = _normalise_trace_props(props)
    width = to_mm(width)
    _check_trace_inputs(width, props.get("Levels", 4), to_mm(props.get("Window", 1.0)),
                        to_mm(props.get("SampleSpacing", 0.5)), props.get("Smoothing", "Sketch"))
    ink = props.pop("Ink", None)
    if ink is not None and not object_types.is_of_type(ink, object_types.INK):
        raise ValueError("Ink must be an iMold Ink object (see make_ink), got %r"
                         % (getattr(ink, "Label", ink),))
    if props.get("ResistanceBudget", 0.0) < 0:
        raise ValueError("ResistanceBudget must be >= 0 ohm")
    check_pins(setup, props)
    doc = setup.Document
    with all_or_nothing(doc, "New trace"):
        if ink is None:
            ink = default_ink(doc)
        obj = doc.addObject("Part::FeaturePython", name)
        Trace(obj)
        obj.Setup = setup
        obj.Width = width
        obj.Ink = ink
        for k, v in props.items():
            setattr(obj, k, v)
        fill(obj)
        marker = doc.addObject("Part::Feature", name + "_HotSpots")
        marker.Label = obj.Label + " hot spots"
        obj.HotSpotMarkers = marker
        report.report_object(doc)          # created with its sheet on the first trace
        report.refresh_report(doc)
        if FreeCAD.GuiUp:
            from ImoldWorkbench.viewproviders.view_trace import ensure_view
            ensure_view(obj)
            marker.ViewObject.ShapeColor = FAIL_COLOR
    return obj


def make_trace(setup, sketch, edges=None, width=1.0, name="Trace", **properties):
    """Create a Trace on `setup` from sketch edges: 0-based indices into sketch.Geometry (as
    Sketcher's Python API numbers geometry) and/or sketch edit-mode names ("Edge5" = index 4);
    None = all non-construction edges, which must form one chain. The trace's Edges property
    shows them as edit-mode numbers (index 4 -> 5). Properties: Width/width (mm), Ink/ink
    (Ink object; default the document's first ink or the EXAMPLE ink), Smoothing ("Sketch" or
    "FourPoint"), Levels (0..8), Window (mm), SampleSpacing (mm), ResistanceBudget (ohm).
    The sketch and edges are checked (chain, plane) before anything is created. Not recomputed:
    call doc.recompute()."""
    if sketch is None or not sketch.isDerivedFrom("Sketcher::SketchObject"):
        raise ValueError("make_trace needs a Sketcher sketch, got %r"
                         % (getattr(sketch, "Label", sketch),))
    edge_list = trace_edges.geometry_list(edges)
    smoothing = properties.get("Smoothing", properties.get("smoothing", "Sketch"))
    spacing = to_mm(properties.get("SampleSpacing", properties.get("sample_spacing", 0.5)))
    pts, _closed, _ = sketch_pattern(sketch, edge_list, smoothing, max(spacing, 1e-3))
    to_substrate(setup, global_placement(sketch), pts)

    def fill(obj):
        obj.Sketch = sketch
        trace_edges.set_property_indices(obj, edge_list or [])
    return _create_trace(setup, name, width, properties, fill)


def make_trace_on_part(setup, shape_or_points3d, width=1.0, name="TraceOnPart", projection="closest",
                       max_distance=1.0, spacing=0.5, **properties):
    """The reverse direction: a Trace whose printed 2D pattern maps onto a curve on the part.

    shape_or_points3d: a Part shape / document object with edges (wire on the formed surface,
    or e.g. a sketch above it) or points (k,3) mm. projection="closest": each sample goes to the
    closest point of S (must be within max_distance mm); "draw": samples are projected along the
    setup's draw direction onto S (the sheet side seen from above). Edges are sampled every
    `spacing` mm. The pattern is stored in Pattern2D (Smoothing "Sketch").
    """
    from ImoldWorkbench.Solver.curves import pull_back, project_along
    _setup_check(setup)
    fmap = get_forming_map(setup)
    pts3, closed = shape_points(shape_or_points3d, float(spacing))
    if projection == "closest":
        uv = pull_back(fmap, pts3, max_distance=float(max_distance))
    elif projection == "draw":
        uv = project_along(fmap, pts3)
    else:
        raise ValueError("projection must be 'closest' or 'draw', got %r" % (projection,))
    keep = np.r_[True, np.linalg.norm(np.diff(uv, axis=0), axis=1) > 1e-9]
    uv = uv[keep]
    properties.setdefault("Smoothing", "Sketch")

    def fill(obj):
        obj.Pattern2D = [FreeCAD.Vector(float(u), float(v), 0.0) for u, v in uv]
        obj.Closed = bool(closed)
    return _create_trace(setup, name, width, properties, fill)


def make_trace_2d(setup, points2d, width=1.0, name="Trace", closed=False, **properties):
    """A Trace printed along sheet points (k,2) mm (stored in Pattern2D; with Smoothing
    "FourPoint" they are its control points). Properties as make_trace, plus StartPin / EndPin
    (pins its ends snap to). The points must lie on the substrate. Not recomputed."""
    _setup_check(setup)
    pts = np.asarray(points2d, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 2 or not np.all(np.isfinite(pts)):
        raise ValueError("a trace needs at least two finite sheet points (k,2) mm, got shape %s"
                         % (pts.shape,))
    face, _bary = get_forming_map(setup).locate_2d(pts)
    if np.any(face < 0):
        k = int(np.flatnonzero(face < 0)[0])
        raise ValueError("trace point %d at sheet (%.3f, %.3f) mm is off the substrate"
                         % (k, pts[k, 0], pts[k, 1]))

    def fill(obj):
        obj.Pattern2D = [FreeCAD.Vector(float(u), float(v), 0.0) for u, v in pts]
        obj.Closed = bool(closed)
    return _create_trace(setup, name, width, properties, fill)


def _trace_error(t):
    err = getattr(getattr(t, "Proxy", None), "last_error", None)
    if err is not None:
        return " ".join(str(err).split())
    if getattr(t, "Status", "") == "ERROR":         # saved so (a reopened file)
        return (list(t.Reasons) or ["recompute failed"])[0]
    state = list(getattr(t, "State", []) or [])
    if "Invalid" in state or "Error" in state:
        try:
            return t.getStatusString()
        except Exception:
            return "recompute failed"
    if "Touched" in state:
        # FreeCAD skips an object whose inputs failed: its stored results are stale.
        for dep in (t.Setup, t.Sketch, t.Ink):
            dstate = list(getattr(dep, "State", []) or []) if dep is not None else []
            if "Invalid" in dstate or "Error" in dstate:
                err = getattr(getattr(dep, "Proxy", None), "last_error", None)
                msg = " ".join(str(err).split()) if err is not None else dep.getStatusString()
                return "not recomputed because '%s' failed: %s" % (dep.Label, msg)
        return "not recomputed (its inputs did not recompute)"
    return None


def trace_row(t):
    """JSON-safe dict of one trace's results (the report row and check() entry)."""
    err = _trace_error(t)
    status = "ERROR" if err else (t.Status or "NOT COMPUTED")
    hot = []
    if t.HotSpotData and not err:
        try:
            hot = json.loads(t.HotSpotData)
        except ValueError:
            hot = []
    row = {"name": t.Name, "label": t.Label, "status": status,
           "reasons": [err] if err else list(t.Reasons),
           "length2d_mm": float(t.Length2D.Value), "length3d_mm": float(t.Length3D.Value),
           "strain": float(t.Strain), "max_local_strain": float(t.MaxLocalStrain),
           "max_local_strain_at": [float(c) for c in t.MaxLocalStrainAt],
           "max_local_strain_at_2d": [float(t.MaxLocalStrainAt2D.x),
                                      float(t.MaxLocalStrainAt2D.y)],
           "window_mm": float(t.Window.Value), "width_mm": float(t.Width.Value),
           "width3d_min_mm": float(t.Width3DMin.Value),
           "ink_thickness_ratio_min": float(t.InkThicknessRatioMin),
           "ink_thickness3d_min_um": float(t.InkThickness3DMin),
           "resistance2d_ohm": float(t.Resistance2D), "resistance3d_ohm": float(t.Resistance3D),
           "ink": t.Ink.Label if t.Ink is not None else None,
           "ink_is_example": bool(t.Ink.Example) if t.Ink is not None else None,
           "start_pin": getattr(t, "StartPin", "") or None,
           "end_pin": getattr(t, "EndPin", "") or None,
           "hotspots": hot}
    if err:
        # The stored numbers are those of an earlier, successful recompute: not this design's.
        for key in RESULT_KEYS:
            row[key] = None
    return row


RESULT_KEYS = ("length2d_mm", "length3d_mm", "strain", "max_local_strain", "max_local_strain_at",
               "max_local_strain_at_2d", "width3d_min_mm", "ink_thickness_ratio_min",
               "ink_thickness3d_min_um", "resistance2d_ohm", "resistance3d_ohm")


def remove_trace(obj):
    """Delete a Trace, its hot-spot child and its report row."""
    doc = obj.Document
    rep = report.report_object(doc, create=False)
    if rep is not None and "Traces" in rep.PropertiesList:   # a report saved by 0.1.0
        rep.Traces = [t for t in rep.Traces if t.Name != obj.Name]
    marker = obj.HotSpotMarkers
    name = obj.Name
    doc.removeObject(name)
    if marker is not None and doc.getObject(marker.Name) is not None:
        doc.removeObject(marker.Name)
    report.refresh_report(doc)
