"""Property tables as data: add a document object's missing properties from a table.

A parameter table holds (type, name, group, tooltip, default) rows, a result table (type, name,
tooltip) rows; results are read-only in the property editor. Files saved by older versions get
the properties added since (ensure on restore), and a float property saved as another float type
(App::PropertyFloat before App::PropertyPrecision) is converted with its value and expression.

App::PropertyPrecision is how a float shows its significant digits in FreeCAD's property editor
(16 decimals: 0.2143, 1e-08 as 0.0000000100000000, where App::PropertyFloat shows the user's 2
decimals: 0.21, 0.00). Its built-in constraint [0, DBL_MAX] clamps a negative value to 0 without
a word, so such rows get an unclamped range instead (and an editor step of a tenth of their
default's order of magnitude: 0.01 for 0.2143): a bad value then reaches the object's own check
and its error message.
"""

FLOAT_TYPES = ("App::PropertyFloat", "App::PropertyFloatConstraint", "App::PropertyPrecision")
_UNCLAMPED = 1e300


def _step(default):
    """Editor step for a precision property: a tenth of the default's order of magnitude."""
    import math
    if not isinstance(default, (int, float)) or isinstance(default, bool) or not default:
        return 0.01
    return 10.0 ** (math.floor(math.log10(abs(float(default)))) - 1)


def _convert_float_property(obj, ptype, name, group, tip):
    """Re-create float property ``name`` as ``ptype``, keeping its value and expression."""
    value = float(getattr(obj, name))
    expr = dict(obj.ExpressionEngine).get(name) if hasattr(obj, "ExpressionEngine") else None
    mode = obj.getEditorMode(name)
    obj.removeProperty(name)
    obj.addProperty(ptype, name, group, tip)
    setattr(obj, name, value)
    if expr:
        obj.setExpression(name, expr)
    if mode:
        obj.setEditorMode(name, mode)


def add_properties(obj, parameters=(), results=(), results_group="Results"):
    """Add the rows of ``parameters`` and ``results`` that obj lacks (defaults set only on new
    properties; an enumeration default is its list of values, the first one selected), convert
    float properties stored with another float type, and give App::PropertyPrecision rows an
    unclamped range (constraints are not saved in files: set on every call). Leaves an object
    that was not touched untouched (a reopened file needs no recompute for it)."""
    from ImoldWorkbench.app.freecad_env import ensure_freecad
    FreeCAD = ensure_freecad()
    was_touched = "Touched" in obj.State
    changed_existing = False
    have = set(obj.PropertiesList)
    rows = [tuple(r) for r in parameters] + [(t, n, results_group, tip, None)
                                             for t, n, tip in results]
    for ptype, name, group, tip, default in rows:
        if name in have:
            old = obj.getTypeIdOfProperty(name)
            if old != ptype and old in FLOAT_TYPES and ptype in FLOAT_TYPES:
                _convert_float_property(obj, ptype, name, group, tip)
                changed_existing = True
            continue
        obj.addProperty(ptype, name, group, tip)
        if ptype == "App::PropertyEnumeration":
            setattr(obj, name, default)
            setattr(obj, name, default[0])
        elif ptype == "App::PropertyVector" and default is not None:
            setattr(obj, name, FreeCAD.Vector(*default))
        elif default is not None:
            setattr(obj, name, default)
    for ptype, name, group, tip, default in rows:
        if ptype == "App::PropertyPrecision":
            setattr(obj, name, (float(getattr(obj, name)), -_UNCLAMPED, _UNCLAMPED,
                                _step(default)))
            changed_existing = True
    for ptype, name, tip in results:
        obj.setEditorMode(name, 1)
    if changed_existing and not was_touched:
        obj.purgeTouched()
