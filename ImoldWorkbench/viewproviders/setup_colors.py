"""The colour field of a forming setup's result meshes: view properties on its view provider
(saved in the FCStd's GuiDocument.xml), the per-triangle colours written to FormedMesh and
SubstrateMesh (FaceColors) and the state the colour bar reads.

View properties (group "Colour bar"): ColorField (app.color_fields.FIELDS), ColorMap,
ColorRangeAuto, ColorRangeMin / ColorRangeMax (in the field's unit: ratio, mm or %),
ShowColorBar. Defaults: the iMold preferences (colour map, range), else areal stretch on the
rainbow map over the data range. After a recompute or on opening a file the colours on the
meshes are compared with the wanted ones and written only when they differ.
"""

import numpy as np

from ImoldWorkbench.app import color_fields

GROUP = "Colour bar"
VIEW_PROPERTIES = [
    ("App::PropertyEnumeration", "ColorField",
     "Result shown on the formed part and the sheet: areal stretch (part/sheet area), max "
     "principal stretch, thickness ratio (formed/sheet), thickness (mm) or max strain (%)"),
    ("App::PropertyEnumeration", "ColorMap", "Colour map of the result meshes and the bar"),
    ("App::PropertyBool", "ColorRangeAuto", "Colour range from the data (min..max); off: "
     "ColorRangeMin..ColorRangeMax"),
    ("App::PropertyFloat", "ColorRangeMin", "Low end of the colour range, in the field's unit "
     "(ratio, mm or %); used when ColorRangeAuto is off"),
    ("App::PropertyFloat", "ColorRangeMax", "High end of the colour range, in the field's unit; "
     "used when ColorRangeAuto is off"),
    ("App::PropertyBool", "ShowColorBar", "Show the colour bar of this setup in the 3D view"),
]
NAMES = [p[1] for p in VIEW_PROPERTIES]


def ensure_view_properties(vobj):
    """Add the colour view properties missing on vobj (new views and older files) with the
    preference defaults; returns the names added."""
    have = set(vobj.PropertiesList)
    added = []
    cmap, rng = color_fields.preference_defaults()
    for ptype, name, tip in VIEW_PROPERTIES:
        if name in have:
            continue
        vobj.addProperty(ptype, name, GROUP, tip)
        added.append(name)
        if name == "ColorField":
            vobj.ColorField = list(color_fields.FIELDS)
            vobj.ColorField = color_fields.DEFAULT_FIELD
        elif name == "ColorMap":
            vobj.ColorMap = list(color_fields.COLOR_MAPS)
            vobj.ColorMap = cmap
        elif name == "ColorRangeAuto":
            vobj.ColorRangeAuto = rng is None
        elif name == "ColorRangeMin" and rng is not None:
            vobj.ColorRangeMin = rng[0]
        elif name == "ColorRangeMax" and rng is not None:
            vobj.ColorRangeMax = rng[1]
        elif name == "ShowColorBar":
            vobj.ShowColorBar = True
    return added


class SetupColors:
    """Colour state of one setup's view (kept by its view provider, not saved)."""

    def __init__(self):
        self.colored = None        # key of the colours now on the meshes (None: unknown)
        self._values = None        # (key, values (m,), auto (lo, hi))
        self.warned = None

    def values(self, setup, field):
        """(per-triangle values (m,), auto range) of field on setup's stored map (cached)."""
        from ImoldWorkbench.objects.stored_map import get_forming_map
        key = (setup.SolveStamp, field, float(setup.SheetThickness))
        if self._values is None or self._values[0] != key:
            fmap = get_forming_map(setup)
            v = color_fields.field_values(fmap, field, float(setup.SheetThickness))
            ignore = list(getattr(setup, "UnreliableFacets", []) or [])
            self._values = (key, v, color_fields.auto_range(v, field, ignore))
        return self._values[1], self._values[2]

    def state(self, setup):
        """dict: field, cmap, lo, hi (the range shown), auto, show; ValueError without
        results. A manual range with max <= min falls back to the automatic one (said once in
        the report view)."""
        vobj = setup.ViewObject
        have = set(vobj.PropertiesList)
        field = vobj.ColorField if "ColorField" in have else color_fields.DEFAULT_FIELD
        cmap = vobj.ColorMap if "ColorMap" in have else color_fields.DEFAULT_MAP
        auto = bool(vobj.ColorRangeAuto) if "ColorRangeAuto" in have else True
        show = bool(vobj.ShowColorBar) if "ShowColorBar" in have else True
        _v, (lo, hi) = self.values(setup, field)
        if not auto:
            mlo, mhi = float(vobj.ColorRangeMin), float(vobj.ColorRangeMax)
            if np.isfinite(mlo) and np.isfinite(mhi) and mhi > mlo:
                lo, hi = mlo, mhi
                self.warned = None
            else:
                auto = True
                if self.warned != (mlo, mhi):
                    self.warned = (mlo, mhi)
                    import FreeCAD
                    FreeCAD.Console.PrintError(
                        "iMold: %s ColorRangeMax (%g) must be greater than ColorRangeMin (%g): "
                        "the automatic range is shown\n" % (setup.Label, mhi, mlo))
        return {"field": field, "cmap": cmap, "lo": float(lo), "hi": float(hi), "auto": auto,
                "show": show}

    @staticmethod
    def key(setup, s):
        return (setup.SolveStamp, s["field"], s["cmap"], round(s["lo"], 12),
                round(s["hi"], 12), float(setup.SheetThickness),
                bool(getattr(setup, "ResultsStale", False)))

    def default_written(self, setup):
        """The setup's recompute has just written its own colours (areal stretch on its map):
        unknown here, so the next apply compares before it writes."""
        self.colored = None

    def assume_saved(self, setup):
        """A reopened file: its saved colours are compared, not assumed, by the next apply."""
        self.colored = None

    @staticmethod
    def _shown_already(setup, rgb):
        """True when both meshes already carry colours rgb (m,3) (to the 8 bits a saved colour
        keeps): nothing to write after a recompute or on opening a file."""
        from ImoldWorkbench.app import fcmesh
        for mesh in (setup.FormedMesh, setup.SubstrateMesh):
            have = fcmesh.face_colors(mesh) if mesh is not None else None
            if have is None or have.shape != rgb.shape or \
                    float(np.abs(have - rgb).max(initial=0.0)) > 0.6 / 255:
                return False
        return True

    def apply(self, setup):
        """Write the colours of the current state onto both result meshes if they differ from
        what is there; True when written. Never touches a setup without results."""
        from ImoldWorkbench.app import fcmesh
        try:
            s = self.state(setup)
        except ValueError:
            return False
        key = self.key(setup, s)
        if key == self.colored:
            return False
        values, _auto = self.values(setup, s["field"])
        rgb = color_fields.map_colors(values, s["lo"], s["hi"], s["cmap"])
        if getattr(setup, "ResultsStale", False):
            try:        # results older than the inputs stay greyed (objects/setup_errors)
                from ImoldWorkbench.objects.setup_errors import stale_colours
                rgb = stale_colours(rgb)
            except ImportError:
                pass
        if self.colored is None and self._shown_already(setup, rgb):
            self.colored = key
            return False
        for mesh in (setup.FormedMesh, setup.SubstrateMesh):
            if mesh is not None and mesh.Mesh.CountFacets == len(rgb):
                fcmesh.set_face_colors(mesh, rgb)
                # colours are display: the mesh must not look changed to the setup's recompute
                mesh.purgeTouched()
        self.colored = key
        return True
