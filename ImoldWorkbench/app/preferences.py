"""iMold preferences (Edit > Preferences > iMold), kept in FreeCAD's parameter system under
``User parameter:BaseApp/Preferences/Mod/iMold``.

Precedence everywhere: an explicit argument (script keyword, CLI option, panel field) > the
preference > the built-in default (``DEFAULTS``). Preferences only seed NEW objects: a saved
design keeps its own values, so `check` gives the same answer on every machine.

Read through ``FreeCAD.ParamGet`` in the GUI, under freecadcmd and from plain Python (the venv
imports FreeCAD as a library, which reads the same user.cfg). Without FreeCAD the built-in
defaults apply. A stored value that breaks its rule raises PreferenceError naming the key.

Keys (type, built-in default, unit):
    DefaultMaterial str  "PETG"   material of new setups (Resources/materials.json or user file)
    MeshSize        float 2.0 mm  finest triangle edge of new setups
    Margin          float 20.0 mm skirt between footprint and clamp frame
    AdaptiveMesh    bool  True    adaptive meshing of new setups
    TraceStrainLimit float 0.35   strain limit of new inks made from the example ink record
                                  (a real record's own limit wins; fraction)
    ComponentMaxStrain float 0.02 principal strain limit under a rigid part (read by
                                  app/component_shapes.limit_defaults)
    InkFile         str   ""      ink record (JSON) of new Ink objects; "" = the shipped example
    ColorMap        str   "Rainbow" colour map of result colouring (COLOR_MAPS)
    ColorRangeAuto  bool  True    colour range from the data; False: ColorRangeMin..Max
    ColorRangeMin   float 1.0     (areal stretch at the low end of the scale)
    ColorRangeMax   float 2.0     (areal stretch at the high end)
"""

import math
import os
import sys

PARAM_PATH = "User parameter:BaseApp/Preferences/Mod/iMold"
WHERE = "Edit > Preferences > iMold"
COLOR_MAPS = ("Rainbow", "Viridis", "Grey")

# key -> (kind, built-in default)
DEFAULTS = {
    "DefaultMaterial": ("str", "PETG"),
    "MeshSize": ("float", 2.0),
    "Margin": ("float", 20.0),
    "AdaptiveMesh": ("bool", True),
    "TraceStrainLimit": ("float", 0.35),
    "ComponentMaxStrain": ("float", 0.02),
    "InkFile": ("str", ""),
    "ColorMap": ("str", "Rainbow"),
    "ColorRangeAuto": ("bool", True),
    "ColorRangeMin": ("float", 1.0),
    "ColorRangeMax": ("float", 2.0),
}
_POSITIVE = ("MeshSize", "Margin", "TraceStrainLimit", "ComponentMaxStrain")


class PreferenceError(ValueError):
    """A stored preference breaks its rule (the message names the key and where to fix it)."""


def _group():
    """FreeCAD's parameter group of iMold, or None without FreeCAD."""
    fc = sys.modules.get("FreeCAD")
    if fc is None:
        try:
            from ImoldWorkbench.app.freecad_env import ensure_freecad
            fc = ensure_freecad()
        except ImportError:
            return None
    return fc.ParamGet(PARAM_PATH)


def _stored(key):
    """The stored value of key, or None when it is not set (or FreeCAD is absent)."""
    kind, default = DEFAULTS[key]
    grp = _group()
    if grp is None:
        return None
    # Two reads with different fallbacks tell "not set" from "set to the fallback".
    if kind == "float":
        a, b = grp.GetFloat(key, 1.5), grp.GetFloat(key, 2.5)
        return None if a != b else float(a)
    if kind == "bool":
        a, b = grp.GetBool(key, True), grp.GetBool(key, False)
        return None if a != b else bool(a)
    a, b = grp.GetString(key, "\x01"), grp.GetString(key, "\x02")
    return None if a != b else str(a)


def _bad(key, value, rule):
    raise PreferenceError("iMold preference %s = %r %s (%s, or %s in %s)"
                          % (key, value, rule, WHERE, key, PARAM_PATH))


def check(key, value):
    """value for key checked against its rule (PreferenceError if it breaks it)."""
    kind, _default = DEFAULTS[key]
    if kind == "float" and not math.isfinite(value):
        _bad(key, value, "is not finite")
    if key in _POSITIVE and not value > 0:
        _bad(key, value, "must be > 0")
    if key == "ColorMap" and value not in COLOR_MAPS:
        _bad(key, value, "is not one of %s" % ", ".join(COLOR_MAPS))
    if key == "DefaultMaterial":
        from ImoldWorkbench.app import materials
        if value not in materials.material_names():
            _bad(key, value, "is not in the material library (known: %s)"
                 % ", ".join(materials.material_names()))
    if key == "InkFile" and value and not os.path.isfile(os.path.expanduser(value)):
        _bad(key, value, "names no file")
    return value


def value(key, explicit=None):
    """explicit if not None, else the stored preference (checked), else the built-in default."""
    if key not in DEFAULTS:
        raise KeyError("unknown iMold preference %r (known: %s)" % (key, ", ".join(DEFAULTS)))
    if explicit is not None:
        return explicit
    stored = _stored(key)
    if stored is None:
        return DEFAULTS[key][1]
    return check(key, stored)


def is_set(key):
    """True when the user stored a value for key."""
    return _stored(key) is not None


def set_value(key, v):
    """Store v for key (checked first; nothing is written if it breaks the rule)."""
    kind, _default = DEFAULTS[key]
    v = {"float": float, "bool": bool, "str": str}[kind](v)
    check(key, v)
    grp = _group()
    if grp is None:
        raise PreferenceError("cannot store iMold preference %s: FreeCAD is not available" % key)
    {"float": grp.SetFloat, "bool": grp.SetBool, "str": grp.SetString}[kind](key, v)


def reset(key):
    """Forget the stored value of key: the built-in default applies again."""
    grp = _group()
    if grp is None:
        return
    kind = DEFAULTS[key][0]
    {"float": grp.RemFloat, "bool": grp.RemBool, "str": grp.RemString}[kind](key)


def color_map():
    """(name, (lo, hi) or None): the colour map of result colouring and its fixed range
    (areal stretch at the blue and red ends), None when the range follows the data."""
    name = value("ColorMap")
    if value("ColorRangeAuto"):
        return name, None
    lo, hi = value("ColorRangeMin"), value("ColorRangeMax")
    if not hi > lo:
        _bad("ColorRangeMax", hi, "must be > ColorRangeMin = %r" % lo)
    return name, (lo, hi)


def default_material():
    """The default material's record (app.materials): name, alpha, thickness_mm ..."""
    from ImoldWorkbench.app import materials
    return materials.get_material(value("DefaultMaterial"))


def ink_path():
    """Ink record of new Ink objects: the InkFile preference, else the shipped example."""
    path = value("InkFile")
    if path:
        return os.path.abspath(os.path.expanduser(path))
    from ImoldWorkbench.Solver.ink import example_ink_path
    return example_ink_path()


def trace_strain_limit(ink):
    """Strain limit (fraction) for a new Ink object made from the Solver Ink ``ink``: a real
    ink record's own strain_limit wins; the shipped example's placeholder gives way to the
    TraceStrainLimit preference (then the built-in 0.35)."""
    if not getattr(ink, "example", False):
        return float(ink.strain_limit)
    return float(value("TraceStrainLimit"))


def setup_defaults():
    """{FormingSetup property: value} the preferences give a new setup (Material, MeshSize,
    Margin, AdaptiveMesh); lengths in mm."""
    return {"Material": value("DefaultMaterial"), "MeshSize": value("MeshSize"),
            "Margin": value("Margin"), "AdaptiveMesh": value("AdaptiveMesh")}


def stored_or_builtin(key):
    """The stored value of key as stored (not checked: the caller's own check names the
    option), else the built-in default."""
    stored = _stored(key)
    return DEFAULTS[key][1] if stored is None else stored


# `map` option -> the preference behind its default
MAP_OPTIONS = {"alpha": "DefaultMaterial", "thickness": "DefaultMaterial",
               "mesh_size": "MeshSize", "margin": "Margin", "adaptive": "AdaptiveMesh"}


def map_default(option):
    """Default of a `map` option from the preferences (unchecked numbers: the CLI's option
    checks refuse them by option name): "alpha" and "thickness" (the default material's alpha
    and thickness, 0.75 mm when it records none), "mesh_size", "margin", "adaptive".
    MaterialError (a ValueError) when the default material is not in the library."""
    key = MAP_OPTIONS[option]
    if key == "DefaultMaterial":
        from ImoldWorkbench.app import materials
        m = materials.get_material(stored_or_builtin(key))
        if option == "alpha":
            return float(m["alpha"])
        return float(m["thickness_mm"]) if m.get("thickness_mm") else 0.75
    return stored_or_builtin(key)
