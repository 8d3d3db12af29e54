"""Values under the mouse: hovering a forming setup's formed part or sheet (or a safe-zone
overlay on them) shows the stretches, the thickness and the matching part / sheet point in the
status bar, like FreeCAD's pre-selection coordinates.

A SoLocation2Event callback on each 3D view (install(view), once per view) picks the point
(view.getObjectInfo) and locates it in the setup's stored map: the part point by the closest
triangle of the formed mesh, the sheet point by the triangle of the substrate holding it. The
per-triangle stretches are computed once per solve (SolveStamp; prepare(setup) builds them ahead,
after a recompute); moves closer than MIN_INTERVAL_S, or than twice the last handling time, are
folded into one (the last position is always shown), so the read-out takes at most a third of
the event loop and a mouse move never queues up.
"""

import time

import numpy as np

from ImoldWorkbench.objects import object_types

MARKER = "iMoldHoverValues"
MIN_INTERVAL_S = 0.03

_CACHE = {}        # (document, setup name) -> (SolveStamp, FormingMap, stretches (m,2))


def _setup_and_surface(obj):
    """(setup, "part" | "sheet") of a result mesh or safe-zone overlay, else (None, None)."""
    if obj is None:
        return None, None
    kind = object_types.type_of(obj)
    if kind == object_types.SAFE_ZONE_OVERLAY:
        setup = getattr(obj, "Setup", None)
        return setup, ("sheet" if obj.Surface == "Substrate" else "part")
    for parent in obj.InList:
        if object_types.is_of_type(parent, object_types.FORMING_SETUP):
            if parent.FormedMesh == obj:
                return parent, "part"
            if parent.SubstrateMesh == obj:
                return parent, "sheet"
    return None, None


def prepare(setup):
    """Build setup's hover data now (map, stretches, point indices) instead of on the first
    move over it; a setup without results is skipped."""
    try:
        _map_of(setup)
    except ValueError:
        pass


def _map_of(setup):
    from ImoldWorkbench.objects.stored_map import get_forming_map
    key = (setup.Document.Name, setup.Name)
    hit = _CACHE.get(key)
    if hit is not None and hit[0] == setup.SolveStamp:
        return hit[1], hit[2]
    fmap = get_forming_map(setup)
    st = np.asarray(fmap.stretches(), dtype=float)
    fmap.locate_3d(fmap.vertices[:1])      # build both indices now, not on the next move
    fmap.locate_2d(fmap.uv[:1])
    _CACHE[key] = (setup.SolveStamp, fmap, st)
    return fmap, st


def values_at(setup, surface, point):
    """The values at a picked point (FreeCAD.Vector or (3,), world mm) of the setup's "part"
    or "sheet": dict with face, part (3,) mm, sheet (2,) mm, stretch1, stretch2, areal,
    thickness_ratio, thickness_mm; None when the point is off the map."""
    fmap, st = _map_of(setup)
    p = np.array([float(point[0]), float(point[1]), float(point[2])])
    if surface == "part":
        face, bary, _dist = fmap.locate_3d(p[None, :])
    else:
        import FreeCAD
        local = setup.SubstrateMesh.Placement.inverse().multVec(FreeCAD.Vector(*p))
        face, bary = fmap.locate_2d(np.array([[local.x, local.y]]))
    f = int(face[0])
    if f < 0:
        return None
    tri = fmap.faces[f]
    part = bary[0] @ fmap.vertices[tri]
    sheet = bary[0] @ fmap.uv[tri]
    l1, l2 = float(st[f, 0]), float(st[f, 1])
    ratio = 1.0 / (l1 * l2)
    return {"face": f, "part": part, "sheet": sheet, "stretch1": l1, "stretch2": l2,
            "areal": l1 * l2, "thickness_ratio": ratio,
            "thickness_mm": ratio * float(setup.SheetThickness)}


def message(setup, values):
    """The status-bar text of values_at's dict."""
    x, y, z = values["part"]
    u, v = values["sheet"]
    return ("%s: areal stretch %.3f, stretches %.3f x %.3f (strain %.1f %%), thickness "
            "%.3f mm (%.0f %%) | part (%.2f, %.2f, %.2f) mm, sheet (%.2f, %.2f) mm"
            % (setup.Label, values["areal"], values["stretch1"], values["stretch2"],
               100.0 * (values["stretch1"] - 1.0), values["thickness_mm"],
               100.0 * values["thickness_ratio"], x, y, z, u, v))


class _HoverHandler:
    """The callback of one view (see the module docstring)."""

    def __init__(self, view):
        self.view = view
        self.last = 0.0
        self.pending = None
        self.shown = ""
        self.seconds = []          # time spent per handled move (kept short), for the tests

    def on_event(self, cb):
        try:
            pos = tuple(cb.getEvent().getPosition().getValue())
        except Exception:
            return
        now = time.perf_counter()
        wait = max(MIN_INTERVAL_S, 2.0 * (self.seconds[-1] if self.seconds else 0.0))
        if now - self.last < wait:
            if self.pending is None:
                from PySide import QtCore
                QtCore.QTimer.singleShot(int(1000 * wait), self._flush)
            self.pending = pos
            return
        self.handle(pos)

    def _flush(self):
        pos, self.pending = self.pending, None
        if pos is not None:
            self.handle(pos)

    def handle(self, pos):
        """Show the values at pixel pos (x, y from the bottom-left) of the view; returns the
        text shown ("" when nothing of a setup is there)."""
        t0 = time.perf_counter()
        self.last = t0
        text = ""
        try:
            info = self.view.getObjectInfo((int(pos[0]), int(pos[1])))
            if info:
                import FreeCAD
                doc = FreeCAD.getDocument(info["Document"])
                setup, surface = _setup_and_surface(doc.getObject(info["Object"]))
                if setup is not None and setup.SolveStamp:
                    vals = values_at(setup, surface, (info["x"], info["y"], info["z"]))
                    if vals is not None:
                        text = message(setup, vals)
        except Exception:          # a closed document, no results yet: nothing to show
            text = ""
        self._show(text)
        self.seconds = (self.seconds + [time.perf_counter() - t0])[-200:]
        return text

    def _show(self, text):
        import FreeCADGui
        bar = FreeCADGui.getMainWindow().statusBar()
        if text:
            self.shown = text
            # after FreeCAD's own pre-selection message of the same event
            from PySide import QtCore
            QtCore.QTimer.singleShot(0, lambda: bar.showMessage(text))
        elif self.shown:
            if bar.currentMessage() == self.shown:
                bar.clearMessage()
            self.shown = ""


HANDLERS = {}      # marker node address -> _HoverHandler (kept alive with its view)


def install(view):
    """Add the hover callback to a 3D view once (a named marker node in its scene graph)."""
    from pivy import coin
    sg = view.getSceneGraph()
    for k in range(sg.getNumChildren()):
        if sg.getChild(k).getName() == MARKER:
            return HANDLERS.get(_key(sg.getChild(k)))
    marker = coin.SoSeparator()
    marker.setName(MARKER)
    sg.addChild(marker)
    handler = _HoverHandler(view)
    handler.callback = view.addEventCallbackPivy(coin.SoLocation2Event.getClassTypeId(),
                                                 handler.on_event)
    HANDLERS[_key(marker)] = handler
    return handler


def handler_of(view):
    """The hover handler installed on view (None if none)."""
    sg = view.getSceneGraph()
    for k in range(sg.getNumChildren()):
        if sg.getChild(k).getName() == MARKER:
            return HANDLERS.get(_key(sg.getChild(k)))
    return None


def _key(node):
    try:
        return int(node.this)
    except Exception:
        return id(node)
