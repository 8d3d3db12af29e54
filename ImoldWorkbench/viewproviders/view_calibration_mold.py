"""View provider of the parametric CalibrationMold: the plain Part display with the calibration
mold's icon in the tree (a Part::FeaturePython without a view provider proxy is not drawn)."""

from ImoldWorkbench.viewproviders.view_base import ViewProviderBase


def ensure_view(obj):
    """Give a CalibrationMold its view provider (new objects, files saved without the GUI)."""
    vobj = getattr(obj, "ViewObject", None)
    if vobj is None:
        return
    if not isinstance(getattr(vobj, "Proxy", None), ViewProviderCalibrationMold):
        ViewProviderCalibrationMold(vobj)


class ViewProviderCalibrationMold(ViewProviderBase):
    ICON = "CalibrationMold"
