"""View provider of PrintLayer objects: its layer children (one Part::Feature per process layer)
and its strain-annotation group shown under it in the tree; each layer coloured as in
app.print_geometry.LAYER_STYLE (areas semi-transparent so the layers read in registration, the
outline as a line). Hiding the PrintLayer hides every layer; each layer hides on its own."""

from ImoldWorkbench.app.print_geometry import LAYER_NAMES, LAYER_STYLE
from ImoldWorkbench.viewproviders.view_base import ViewProviderBase

TRANSPARENCY = {"conductor": 20, "dielectric": 50, "bridges": 10, "conductive_adhesive": 30,
                "structural_adhesive": 40, "outline": 0, "fiducials": 0}


def ensure_view(obj):
    """Give a PrintLayer (e.g. from a headless file) its view provider and layer colours."""
    vobj = getattr(obj, "ViewObject", None)
    if vobj is None:
        return
    if not isinstance(getattr(vobj, "Proxy", None), ViewProviderPrintLayer):
        ViewProviderPrintLayer(vobj)
    apply_styles(obj)


def apply_layer_style(child, name):
    """Colour one layer child (name: a LAYER_NAMES entry)."""
    vobj = getattr(child, "ViewObject", None)
    if vobj is None or name not in LAYER_STYLE:
        return
    rgb = tuple(LAYER_STYLE[name]["rgb"])
    try:
        vobj.ShapeColor = rgb
        vobj.LineColor = rgb
        vobj.PointColor = rgb
        vobj.Transparency = TRANSPARENCY.get(name, 0)
        vobj.LineWidth = 2.0 if name == "outline" else 1.0
    except Exception:  # display only
        pass


def apply_styles(obj):
    for child in getattr(obj, "LayerObjects", []) or []:
        if child is not None:
            apply_layer_style(child, getattr(child, "ImoldLayer", ""))


class ViewProviderPrintLayer(ViewProviderBase):
    ICON = "PrintPattern"

    def claimChildren(self):
        obj = self.Object
        kids = [c for c in getattr(obj, "LayerObjects", []) or [] if c is not None]
        group = getattr(obj, "AnnotationGroup", None)
        return kids + ([group] if group is not None else [])

    def updateData(self, obj, prop):
        if prop == "LayerObjects":
            apply_styles(obj)

    def onChanged(self, vobj, prop):
        if prop == "Visibility":
            for child in getattr(vobj.Object, "LayerObjects", []) or []:
                if child is not None and getattr(child, "ViewObject", None) is not None:
                    child.ViewObject.Visibility = vobj.Visibility


__all__ = ["ensure_view", "apply_layer_style", "apply_styles", "ViewProviderPrintLayer",
           "LAYER_NAMES"]
