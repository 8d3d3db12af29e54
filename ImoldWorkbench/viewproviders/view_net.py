"""View provider of Net objects: the ratsnest (connections still to route) as dashed orange
lines on the substrate; nothing is drawn for a connected net."""

from ImoldWorkbench.viewproviders.view_base import ViewProviderBase

RATSNEST_RGB = (0.95, 0.6, 0.0)


def ensure_view(obj):
    """Give a Net object (e.g. from a headless file) its view provider and line style."""
    vobj = getattr(obj, "ViewObject", None)
    if vobj is None:
        return
    if getattr(vobj, "Proxy", None) is None or not isinstance(vobj.Proxy, ViewProviderNet):
        ViewProviderNet(vobj)
    apply_style(obj)


def apply_style(obj):
    vobj = getattr(obj, "ViewObject", None)
    if vobj is None:
        return
    try:
        vobj.LineColor = RATSNEST_RGB
        vobj.LineWidth = 2.0
        vobj.DrawStyle = "Dashed"
        vobj.PointSize = 1.0
    except Exception:  # display only: never break a recompute over a line style
        pass


class ViewProviderNet(ViewProviderBase):
    ICON = "Net"

    def updateData(self, obj, prop):
        if prop == "Shape":
            apply_style(obj)
