"""View provider of Trace objects: the wire coloured by strain, the hot-spot child in the tree.

The colours are data on the trace (StrainColors, one per wire edge; StatusColor) so that a file
made headless shows them too; this view provider copies them to LineColorArray on every update.
"""

from ImoldWorkbench.viewproviders.view_base import ViewProviderBase, refresh_report_later


def ensure_view(obj):
    """Give a Trace object (e.g. from a headless file) its view provider and colours."""
    vobj = getattr(obj, "ViewObject", None)
    if vobj is None:
        return
    if getattr(vobj, "Proxy", None) is None or not isinstance(vobj.Proxy, ViewProviderTrace):
        ViewProviderTrace(vobj)
    apply_colors(obj)


def apply_colors(obj):
    vobj = getattr(obj, "ViewObject", None)
    if vobj is None:
        return
    try:
        vobj.LineWidth = 4.0
        cols = list(obj.StrainColors)
        if cols and len(cols) == len(obj.Shape.Edges):
            vobj.LineColorArray = cols
        else:
            vobj.LineColor = tuple(obj.StatusColor)[:3]
        vobj.PointSize = 1.0
        marker = getattr(obj, "HotSpotMarkers", None)
        if marker is not None and marker.ViewObject is not None:
            marker.ViewObject.ShapeColor = (0.9, 0.0, 0.0)
    except Exception:  # display only: never break a recompute over colours
        pass


class ViewProviderTrace(ViewProviderBase):
    ICON = "Trace"

    def claimChildren(self):
        obj = getattr(self, "Object", None)
        m = getattr(obj, "HotSpotMarkers", None) if obj is not None else None
        return [m] if m is not None else []

    def updateData(self, obj, prop):
        if prop in ("Shape", "StrainColors", "StatusColor"):
            apply_colors(obj)

    def onDelete(self, vobj, subelements):
        obj = vobj.Object
        m = getattr(obj, "HotSpotMarkers", None)
        doc = obj.Document
        if m is not None and doc.getObject(m.Name) is not None:
            doc.removeObject(m.Name)
        refresh_report_later(doc)     # its row goes once FreeCAD has deleted it
        return True
