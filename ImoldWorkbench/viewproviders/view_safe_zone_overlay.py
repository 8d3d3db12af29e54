"""View provider of a safe-zone overlay: FreeCAD's mesh view with per-vertex colours, drawn over
the setup's result meshes without z-fighting.

The overlay has the result meshes' own geometry (so a click on it is a point of the surface).
The result meshes are pushed back in depth by draw_lines_over (polygon offset factor 1, units
2); the overlay is pushed back less (factor 0.5, units 1): it draws in front of them and still
behind traces and sketch lines lying on the surface (no offset). Display only, not saved.
"""

from ImoldWorkbench.viewproviders.view_base import ViewProviderBase

OFFSET_NODE = "iMoldSafeZoneOffset"
OFFSET_FACTOR, OFFSET_UNITS = 0.5, 1.0


def _offset_over(obj):
    from ImoldWorkbench.viewproviders.polygon_offset import push_back
    push_back(obj, OFFSET_NODE, OFFSET_FACTOR, OFFSET_UNITS)


class ViewProviderSafeZoneOverlay(ViewProviderBase):
    ICON = "SafeZones"

    def claimChildren(self):
        obj = getattr(self, "Object", None)
        if obj is None:
            return []
        return [c for c in [getattr(obj, "Legend", None)] + list(getattr(obj, "LegendLabels", []))
                if c is not None]


def apply_view(obj):
    """Offset and colour binding (again: a restored view drops both)."""
    from ImoldWorkbench.app import fcmesh
    from ImoldWorkbench.viewproviders.polygon_offset import draw_lines_over
    _offset_over(obj)
    setup = getattr(obj, "Setup", None)
    if setup is not None:
        for child in (setup.FormedMesh, setup.SubstrateMesh):
            draw_lines_over(child)
    fcmesh.refresh_coloring(obj)
    legend = getattr(obj, "Legend", None)
    if legend is not None:
        fcmesh.refresh_coloring(legend)


def ensure_view(obj):
    """Give an overlay (e.g. from a file saved headless) its view provider, offset, colours."""
    vobj = getattr(obj, "ViewObject", None)
    if vobj is None:
        return
    if not isinstance(getattr(vobj, "Proxy", None), ViewProviderSafeZoneOverlay):
        ViewProviderSafeZoneOverlay(vobj)
    apply_view(obj)
