"""Which colour bars a document's 3D views show, and keeping them current.

A bar per visible coloured result: each forming setup whose FormedMesh or SubstrateMesh is shown
(its colour field and range, read from the setup's view provider: ColorField, ColorRangeMin,
ColorRangeMax, ShowColorBar), the trace strain (green 0 -> red at the ink's strain limit) when a
trace is shown, the calibration residuals (0 -> its MaxResidual mm) and the safe-zone margin.
A document observer refreshes the bars (once per event-loop pass) after a visibility change, a
recompute or a deletion; view providers call schedule(doc) after a view-property change.
"""

import numpy as np

from ImoldWorkbench.app import color_fields
from ImoldWorkbench.objects import object_types

BANDS = 64


def linear_spec(key, title, unit, lo, hi, cmap, ticks=5):
    """A bar for a linear scale lo..hi on colour map cmap (a color_fields.COLOR_MAPS name)."""
    t = (np.arange(BANDS) + 0.5) / BANDS
    colors = color_fields.map_colors(lo + (hi - lo) * t, lo, hi, cmap)
    values, step = color_fields.nice_ticks(lo, hi, ticks)
    marks = [((v - lo) / (hi - lo), color_fields.tick_label(v, step)) for v in values
             if hi > lo and min(v - lo, hi - v) > 0.06 * (hi - lo)]
    fmt = lambda v: color_fields.tick_label(v, step / 10.0 if step else 0.0)  # noqa: E731
    marks = [(0.0, fmt(lo))] + marks + [(1.0, fmt(hi))]
    return {"key": key, "title": title, "unit": unit, "colors": colors.tolist(),
            "ticks": marks, "lo": float(lo), "hi": float(hi)}


def setup_spec(setup):
    """The bar of a setup's coloured meshes (None when it shows none or has no results)."""
    vobj = getattr(setup, "ViewObject", None)
    proxy = getattr(vobj, "Proxy", None) if vobj is not None else None
    state = getattr(proxy, "color_state", None)
    if state is None:
        return None
    shown = [m for m in (setup.FormedMesh, setup.SubstrateMesh)
             if m is not None and getattr(m, "Visibility", False)]
    s = state(setup) if shown else None
    if s is None or not s["show"]:
        return None
    stale = " (stale: last recompute failed)" if getattr(setup, "ResultsStale", False) else ""
    return linear_spec("setup:" + setup.Name, "%s: %s%s" % (setup.Label, s["field"].lower(),
                                                           stale),
                       color_fields.UNITS[s["field"]], s["lo"], s["hi"], s["cmap"])


def trace_spec(traces):
    """Trace strain bar: 0 -> the ink's strain limit in % (one shared limit), else strain /
    limit (inks differ)."""
    from ImoldWorkbench.objects.ink import ink_from_object
    from ImoldWorkbench.objects.trace import strain_colors
    limits = set()
    for t in traces:
        try:
            limits.add(round(float(ink_from_object(t.Ink).strain_limit), 9))
        except Exception:      # no ink: the trace shows its error colour, not a strain
            pass
    if not limits:
        return None
    t = (np.arange(BANDS) + 0.5) / BANDS
    if len(limits) == 1:
        limit = limits.pop()
        hi = 100.0 * limit
        title, unit = "trace strain (red at the ink limit)", "%"
    else:
        limit, hi = 1.0, 1.0
        title, unit = "trace strain / ink limit", "ratio"
    values, step = color_fields.nice_ticks(0.0, hi, 5)
    marks = [(v / hi, color_fields.tick_label(v, step)) for v in values if v < 0.94 * hi]
    marks.append((1.0, "%s limit" % color_fields.tick_label(hi, step / 10.0)))
    return {"key": "traces", "title": title, "unit": unit,
            "colors": strain_colors(t * limit, limit).tolist(), "ticks": marks,
            "lo": 0.0, "hi": hi}


def residual_spec(maps):
    """Calibration residual bar, 0 -> the largest MaxResidual (mm) of the shown maps."""
    hi = max([float(getattr(m, "MaxResidual", 0.0)) for m in maps] + [0.0])
    if not hi > 0:
        return None
    return linear_spec("residuals", "calibration residual", "mm", 0.0, hi,
                       color_fields.DEFAULT_MAP)


def safe_zone_spec(overlay):
    """Safe-zone margin bar: its non-linear scale, labelled at fails, -1, the limit, +1."""
    from ImoldWorkbench.objects.safe_zone_overlay import margin_colors, margin_of_position
    t = -1.0 + 2.0 * (np.arange(BANDS) + 0.5) / BANDS
    colors = margin_colors(margin_of_position(t))
    ticks = [(0.0, "fails"), (0.25, "-1"), (0.5, "0 limit"), (1.0, "+1")]
    return {"key": "safezones:" + overlay.Name,
            "title": "safe zones %s %g deg" % (overlay.Package, float(overlay.Rotation)),
            "unit": "margin", "colors": colors.tolist(), "ticks": ticks, "lo": -1.0, "hi": 1.0}


def specs_of(doc):
    """The bars doc's views show now, top to bottom (list of spec dicts)."""
    setups, traces, residuals, zones = [], [], [], []
    for o in doc.Objects:
        kind = object_types.type_of(o)
        if kind == object_types.FORMING_SETUP:
            setups.append(o)
        elif kind == object_types.TRACE and getattr(o, "Visibility", False) \
                and list(getattr(o, "StrainColors", []) or []):
            traces.append(o)
        elif kind == object_types.RESIDUAL_MAP and getattr(o, "Visibility", False):
            residuals.append(o)
        elif kind == object_types.SAFE_ZONE_OVERLAY and getattr(o, "Visibility", False):
            zones.append(o)
    out = []
    for s in setups:
        try:
            spec = setup_spec(s)
        except Exception:     # no results yet, a broken map: no bar, never an error
            spec = None
        if spec is not None:
            out.append(spec)
    for spec in [trace_spec(traces) if traces else None,
                 residual_spec(residuals) if residuals else None] + \
            [safe_zone_spec(z) for z in zones[:1]]:
        if spec is not None:
            out.append(spec)
    return out


def views_of(doc):
    """The 3D views (View3DInventor) of doc's GUI document."""
    import FreeCADGui
    gdoc = FreeCADGui.getDocument(doc.Name) if doc is not None else None
    if gdoc is None:
        return []
    try:
        return [v for v in gdoc.mdiViewsOfType("Gui::View3DInventor")]
    except Exception:
        v = getattr(gdoc, "ActiveView", None)
        return [v] if v is not None and hasattr(v, "getSceneGraph") else []


def refresh(doc):
    """Show doc's current bars in every 3D view of it (and, with a forming setup in it, the
    hover read-out there); returns the bar specs shown."""
    from ImoldWorkbench.gui import hover_values
    from ImoldWorkbench.gui.color_bar import ColorBarNode
    specs = specs_of(doc)
    # (the hover read-out only where there is a map to read: no pick per mouse move elsewhere)
    mapped = any(object_types.is_of_type(o, object_types.FORMING_SETUP) for o in doc.Objects)
    for view in views_of(doc):
        node = ColorBarNode.of_view(view, create=bool(specs))
        if node is not None:
            node.set_bars(specs)
        if mapped:
            hover_values.install(view)
    return specs


_SCHEDULED = set()
_PENDING = []      # the deferred calls, referenced until they ran


def schedule(doc):
    """refresh(doc) once the event loop runs again (coalesced: many changes, one refresh)."""
    if doc is None or doc.Name in _SCHEDULED:
        return
    from PySide import QtCore
    import FreeCAD
    name = doc.Name
    _SCHEDULED.add(name)

    def run():
        _SCHEDULED.discard(name)
        _PENDING.remove(run)
        d = FreeCAD.listDocuments().get(name)
        if d is not None:
            try:
                refresh(d)
            except Exception as exc:  # display only
                FreeCAD.Console.PrintWarning("iMold: colour bar: %s\n" % exc)
    _PENDING.append(run)
    QtCore.QTimer.singleShot(0, run)


class _Observer:
    """App document observer: visibility, recompute, deletion -> schedule(doc)."""

    def slotChangedObject(self, obj, prop):
        if prop in ("Visibility", "StrainColors", "MaxResidual", "ResultsStale"):
            schedule(getattr(obj, "Document", None))

    def slotRecomputedDocument(self, doc):
        schedule(doc)

    def slotDeletedObject(self, obj):
        schedule(getattr(obj, "Document", None))


_OBSERVER = []


def install_observer():
    """Add the document observer once per session."""
    if not _OBSERVER:
        import FreeCAD
        _OBSERVER.append(_Observer())
        FreeCAD.addDocumentObserver(_OBSERVER[0])
