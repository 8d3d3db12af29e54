"""View provider of Component objects: the part on the formed surface and its ``<Name>_Sheet``
child on the substrate, both coloured by status (StatusColor: green PASS, red FAIL / ERROR).

The colour is data on the component (StatusColor) so that a file made headless shows it too;
this view provider copies it to ShapeColor on every update. No Qt at module level
(make_component imports it under FreeCAD.GuiUp).
"""

from ImoldWorkbench.viewproviders.view_base import (EditsWithPanel, ViewProviderBase,
                                                   refresh_report_later)


def ensure_view(obj):
    """Give a Component object (e.g. from a headless file) its view provider and colours."""
    vobj = getattr(obj, "ViewObject", None)
    if vobj is None:
        return
    if not isinstance(getattr(vobj, "Proxy", None), ViewProviderComponent):
        ViewProviderComponent(vobj)
    apply_colors(obj)


def apply_colors(obj):
    """ShapeColor / LineColor of the component and its sheet child = its StatusColor."""
    colour = tuple(getattr(obj, "StatusColor", (0.8, 0.8, 0.8)))[:3]
    for o in (obj, getattr(obj, "SubstrateView", None)):
        vobj = getattr(o, "ViewObject", None) if o is not None else None
        if vobj is None:
            continue
        try:
            vobj.ShapeColor = colour
            vobj.LineColor = colour
            vobj.PointColor = colour
            vobj.LineWidth = 2.0
        except Exception:  # display only: never break a recompute over colours
            pass


class ViewProviderComponent(EditsWithPanel, ViewProviderBase):
    ICON = "Component"

    def claimChildren(self):
        obj = getattr(self, "Object", None)
        child = getattr(obj, "SubstrateView", None) if obj is not None else None
        return [child] if child is not None else []

    def updateData(self, obj, prop):
        if prop in ("Shape", "StatusColor", "SubstrateView"):
            apply_colors(obj)

    def open_panel(self, obj):
        """The component's task panel (edit package, reference, position ...)."""
        if obj.Setup is None:
            return False
        from ImoldWorkbench.taskpanels.task_component import open_panel
        open_panel(obj.Setup, obj)
        return True

    def onDelete(self, vobj, subelements):
        obj = vobj.Object
        doc = obj.Document
        child = getattr(obj, "SubstrateView", None)
        if child is not None and doc.getObject(child.Name) is not None:
            doc.removeObject(child.Name)
        # the parts it overlapped (or shared a reference with) are checked again
        for other in doc.Objects:
            if other is not obj and obj.Name in list(getattr(other, "Conflicts", []) or []):
                other.touch()
        refresh_report_later(doc)     # its row goes once FreeCAD has deleted it
        return True
