"""Strain annotations of a PrintLayer: for every failing trace (each hot spot, else its worst
window MaxLocalStrainAt) and every failing component (its worst spot WorstAt3D / WorstAt2D), two
App::Annotation objects (available headless, saved in the FCStd): one at the spot on the formed
part (3D, mm) and one at the same spot on the displayed substrate (the SubstrateMesh's
placement applied to the sheet point). Their LabelText says what, the value and the limit.

They live in the PrintLayer's annotation group; ``sync`` makes the group hold exactly the
wanted annotations (reusing objects, removing extras), so a recompute refreshes them.
"""

import math

from ImoldWorkbench.app.freecad_env import ensure_freecad
from ImoldWorkbench.app.sketch_geometry import substrate_placement
from ImoldWorkbench.objects.component_geometry import limits_of

FreeCAD = ensure_freecad()


def _pct(x):
    return "%.1f %%" % (100.0 * x)


def trace_notes(trace):
    """[(lines [str], point3d (3,), point2d (2,))] of a FAILing trace ([] otherwise)."""
    if trace.Status != "FAIL":
        return []
    from ImoldWorkbench.objects.ink import ink_from_object
    try:
        ink = ink_from_object(trace.Ink)
        strain_limit, min_width = float(ink.strain_limit), ink.min_width
    except Exception:
        strain_limit, min_width = None, None
    import json
    try:
        hot = json.loads(trace.HotSpotData) if trace.HotSpotData else []
    except ValueError:
        hot = []
    notes = []
    for h in hot:
        if h.get("rule") == "width":
            value = "formed width %.3f mm" % float(h["value"])
            limit = "min %s mm" % ("%g" % min_width if min_width is not None else "?")
        else:
            value = "strain %s" % _pct(float(h["value"]))
            limit = "limit %s" % (_pct(strain_limit) if strain_limit is not None else "?")
        notes.append(([trace.Label, "%s (%s)" % (value, limit)], h["point3d"], h["point2d"]))
    if not notes:    # a failure without a hot spot (resistance): at the worst window
        p3, p2 = trace.MaxLocalStrainAt, trace.MaxLocalStrainAt2D
        reason = trace.Reasons[0] if trace.Reasons else "FAIL"
        notes.append(([trace.Label, reason], (p3.x, p3.y, p3.z), (p2.x, p2.y)))
    return notes


def _component_value_limit(c):
    """(value text, limit text) of the component's tightest rule (WorstRule)."""
    lim = limits_of(c)
    rule = c.WorstRule
    if rule == "areal_stretch":
        lo, hi = lim.areal_range
        return ("areal stretch %.3f - %.3f" % (c.ArealMinValue, c.ArealMaxValue),
                "limits %.3f - %.3f" % (lo, hi))
    if rule == "flatness":
        return ("flatness %.3f mm" % float(c.FlatnessValue),
                "limit %.3f mm" % lim.flatness_mm)
    if rule == "tilt":
        return "tilt %.1f deg" % float(c.TiltValue), "limit %.1f deg" % lim.max_tilt_deg
    if rule == "pad_distance":
        return ("pad distance %.2f mm" % float(c.MinPadDistanceValue),
                "min %.2f mm" % lim.min_pad_distance_mm)
    return "strain %s" % _pct(float(c.MaxStrainValue)), "limit %s" % _pct(lim.max_strain)


def component_notes(c):
    """[(lines, point3d, point2d)] of a FAILing component ([] otherwise)."""
    if c.Status != "FAIL":
        return []
    try:
        value, limit = _component_value_limit(c)
        lines = [c.Reference, "%s (%s)" % (value, limit)]
    except Exception:
        lines = [c.Reference] + list(c.Reasons[:1] or ["FAIL"])
    p3, p2 = c.WorstAt3D, c.WorstAt2D
    return [(lines, (p3.x, p3.y, p3.z), (p2.x, p2.y))]


def wanted(setup, traces, components):
    """[(label, lines, position Vector)]: a 3D and a sheet annotation per note."""
    try:
        place = substrate_placement(setup)
    except ValueError:
        place = None
    out = []
    for kind, objs, notes_of in (("trace", traces, trace_notes),
                                 ("component", components, component_notes)):
        for o in objs:
            for k, (lines, p3, p2) in enumerate(notes_of(o)):
                if not all(math.isfinite(float(v)) for v in list(p3) + list(p2)):
                    continue
                tag = "%s %s" % (o.Label if kind == "trace" else o.Reference, k + 1)
                out.append(("Strain 3D: " + tag, list(lines),
                            FreeCAD.Vector(*[float(v) for v in p3])))
                if place is not None:
                    sheet = place.multVec(FreeCAD.Vector(float(p2[0]), float(p2[1]), 0.0))
                    out.append(("Strain sheet: " + tag, list(lines) + ["(on the sheet)"],
                                sheet))
    return out


def sync(obj, notes):
    """Make obj's annotation group hold exactly ``notes`` (see wanted); returns the list."""
    doc = obj.Document
    group = obj.AnnotationGroup
    if group is None or doc.getObject(group.Name) is None:
        group = doc.addObject("App::DocumentObjectGroup", "PrintLayerAnnotations")
        group.Label = "%s annotations" % obj.Label
        obj.AnnotationGroup = group
    have = [a for a in group.Group if a.TypeId == "App::Annotation"]
    out = []
    for k, (label, lines, pos) in enumerate(notes):
        if k < len(have):
            a = have[k]
        else:
            a = doc.addObject("App::Annotation", "StrainNote")
            group.addObject(a)
        if a.Label != label:
            a.Label = label
        if list(a.LabelText) != lines:
            a.LabelText = lines
        if (a.Position - pos).Length > 1e-9:
            a.Position = pos
        a.purgeTouched()
        out.append(a)
    for extra in have[len(notes):]:
        doc.removeObject(extra.Name)
    if list(obj.Annotations) != out:
        obj.Annotations = out
    group.purgeTouched()
    return out
