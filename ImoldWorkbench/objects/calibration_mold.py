"""CalibrationMold (Part::FeaturePython): a parametric calibration mold in the document.

Its sizes are properties (mm, degrees; see app.calibration_kit.mold_parameters): editing one
rebuilds the solid on recompute. A size the kit refuses (the hemisphere does not fit on the
plate, ...) gives Status ERROR with the kit's reason and one line in the report view; the
previous solid stays. ``CalibrationKind`` and ``CalibrationParameters`` (JSON, the kit's
parameter dict) always describe the solid shown, so print patterns and calibrations read it as
they read the fixed molds of older files (Part::Feature with those two properties).
"""

import json

from ImoldWorkbench.app import calibration_kit as kit
from ImoldWorkbench.app import restore_hooks
from ImoldWorkbench.app.freecad_env import ensure_freecad
from ImoldWorkbench.app.properties import add_properties
from ImoldWorkbench.objects import object_types
from ImoldWorkbench.objects.proxy_base import ProxyBase

FreeCAD = ensure_freecad()

STATE_VERSION = 1
GROUP = "Calibration mold"
# (property, kit parameter, kinds it belongs to (None = all))
SIZE_MAP = [("Base", "base", ("pyramid",)), ("Top", "top", ("pyramid",)),
            ("Height", "height", ("pyramid",)), ("Radius", "radius", ("hemisphere",)),
            ("Plate", "plate", None), ("PlateThickness", "plate_thickness", None),
            ("PlateDraft", "plate_draft_deg", None), ("Registration", "registration", None),
            ("RegistrationRadius", "registration_radius", None),
            ("RegistrationHeight", "registration_height", None),
            ("RegistrationInset", "registration_inset", None)]
_DEFAULTS = dict(kit.COMMON_DEFAULTS, **kit.KIND_DEFAULTS["pyramid"],
                 **kit.KIND_DEFAULTS["hemisphere"])
TOOLTIPS = {
    "base": "Pyramid frustum: side of its square base on the plate's top face",
    "top": "Pyramid frustum: side of its square top (smaller than Base)",
    "height": "Pyramid frustum: height above the plate's top face",
    "radius": "Hemisphere: radius of the dome standing on the plate's top face",
    "plate": "Side of the square base plate at its bottom face (z = 0)",
    "plate_thickness": "Thickness of the base plate",
    "plate_draft_deg": "Inward draft of the plate's sides (0 = vertical, below 60 deg)",
    "registration": "Three spherical bumps at the plate's top corners (the fourth left empty) "
                    "to register scans to the mold",
    "registration_radius": "Radius of each registration bump's base circle",
    "registration_height": "Height of each registration bump (at most its radius: no undercut)",
    "registration_inset": "Distance of each bump's centre from the plate's top edges",
}
MOLD_PARAMETERS = [
    ("App::PropertyEnumeration", "Kind", GROUP,
     "pyramid: a square frustum; hemisphere: a dome; both on a square base plate",
     list(kit.KINDS))] + [
    ("App::PropertyBool" if key == "registration" else
     "App::PropertyAngle" if key.endswith("_deg") else "App::PropertyLength",
     prop, GROUP, TOOLTIPS[key], _DEFAULTS[key]) for prop, key, _k in SIZE_MAP]
MOLD_RESULTS = [
    ("App::PropertyString", "CalibrationKind", "Kind of the solid shown"),
    ("App::PropertyString", "CalibrationParameters",
     "Parameters of the solid shown (JSON, mm and degrees; the calibration kit's names)"),
    ("App::PropertyString", "Status", "OK, or ERROR with the reason a size was refused (the "
     "solid shown is then the last good one)"),
]


def sizes_of(obj):
    """The kit's (kind, sizes dict) from the object's properties (mm, degrees, bool)."""
    kind = str(obj.Kind)
    sizes = {}
    for prop, key, kinds in SIZE_MAP:
        if kinds is not None and kind not in kinds:
            continue
        v = getattr(obj, prop)
        sizes[key] = bool(v) if key == "registration" else float(getattr(v, "Value", v))
    return kind, sizes


class CalibrationMoldFeature(ProxyBase):
    """Proxy of a CalibrationMold (Part::FeaturePython), see the module docstring."""

    TYPE = object_types.CALIBRATION_MOLD
    STATE_VERSION = STATE_VERSION

    def __init__(self, obj):
        super().__init__(obj)
        add_properties(obj, MOLD_PARAMETERS, MOLD_RESULTS)
        self.show_kind_sizes(obj)

    def init_runtime(self):
        self.last_error = None
        self._said = None

    def onDocumentRestored(self, obj):
        self.init_runtime()
        add_properties(obj, MOLD_PARAMETERS, MOLD_RESULTS)
        self.show_kind_sizes(obj)
        restore_hooks.restored(obj)

    def onChanged(self, obj, prop):
        if prop == "Kind":
            self.show_kind_sizes(obj)

    def show_kind_sizes(self, obj):
        """Hide the sizes the kind does not use (a hemisphere has no Base)."""
        if "Kind" not in obj.PropertiesList:
            return
        for prop, _key, kinds in SIZE_MAP:
            if prop in obj.PropertiesList:
                obj.setEditorMode(prop, 0 if kinds is None or obj.Kind in kinds else 2)

    def execute(self, obj):
        kind, sizes = sizes_of(obj)
        try:
            mold = kit.CalibrationMold(kind, **sizes)
            shape = mold.shape()
        except kit.KitError as exc:     # a size the user typed: say so, keep the last solid
            self.last_error = exc
            reason = " ".join(str(exc).split())
            obj.Status = "ERROR: " + reason
            if self._said != reason:
                self._said = reason
                FreeCAD.Console.PrintError("iMold: calibration mold '%s' not rebuilt: %s\n"
                                           % (obj.Label, reason))
            return
        self.last_error = None
        self._said = None
        shape.Placement = obj.Placement      # the user's placement, not the builder's
        obj.Shape = shape
        obj.CalibrationKind = kind
        obj.CalibrationParameters = json.dumps(mold.params, sort_keys=True)
        obj.Status = "OK"


def is_calibration_mold_object(obj):
    return object_types.is_of_type(obj, object_types.CALIBRATION_MOLD)


def make_calibration_mold_object(doc, mold, name=None):
    """Add a parametric CalibrationMold for a calibration_kit.CalibrationMold (one transaction,
    its solid already built); returns the document object."""
    from ImoldWorkbench.app.doc_edit import all_or_nothing
    shape = mold.shape()
    with all_or_nothing(doc, "Insert calibration mold"):
        obj = doc.addObject("Part::FeaturePython", name or "Calibration%s" % mold.kind.title())
        CalibrationMoldFeature(obj)
        obj.Kind = mold.kind
        for prop, key, kinds in SIZE_MAP:
            if key in mold.params:
                setattr(obj, prop, mold.params[key])
        obj.Shape = shape
        obj.CalibrationKind = mold.kind
        obj.CalibrationParameters = json.dumps(mold.params, sort_keys=True)
        obj.Status = "OK"
        obj.purgeTouched()
        if FreeCAD.GuiUp:
            from ImoldWorkbench.viewproviders.view_calibration_mold import ensure_view
            ensure_view(obj)
    return obj
