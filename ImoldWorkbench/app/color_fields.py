"""The result fields a forming setup's meshes can be coloured by, the colour maps, the colour
range and the tick values of a colour bar (numpy; FreeCAD only to read the preferences).

Fields (per triangle of the map, m values):
* "Areal stretch": area on the part / area on the sheet (ratio);
* "Max principal stretch": the larger principal stretch lambda1 (ratio);
* "Thickness ratio": formed thickness / sheet thickness, 1 / (lambda1 lambda2);
* "Thickness": the formed thickness in mm (SheetThickness x thickness ratio);
* "Max strain": the larger principal engineering strain lambda1 - 1, in %.
"""

import math

import numpy as np

from ImoldWorkbench.app import color_maps
from ImoldWorkbench.app.color_maps import STOPS

FIELDS = ["Areal stretch", "Max principal stretch", "Thickness ratio", "Thickness",
          "Max strain"]
DEFAULT_FIELD = FIELDS[0]
UNITS = {"Areal stretch": "part / sheet", "Max principal stretch": "ratio",
         "Thickness ratio": "formed / sheet", "Thickness": "mm", "Max strain": "%"}
# (t, rgb) stops of the preferences' colour maps (app/color_maps.STOPS), so the ColorMap
# preference and the view property name the same maps; "Rainbow" is fcmesh.colormap's.
COLOR_MAPS = {name: tuple((k / (len(rgb) - 1.0), tuple(rgb[k])) for k in range(len(rgb)))
              for name, rgb in STOPS.items()}
DEFAULT_MAP = "Rainbow"


def field_values(fmap, field, sheet_thickness=1.0):
    """Per-triangle values (m,) of ``field`` (a FIELDS name) on a FormingMap; mm for
    "Thickness" (sheet_thickness in mm), % for "Max strain". ValueError for an unknown field."""
    if field not in FIELDS:
        raise ValueError("unknown colour field %r (known: %s)" % (field, ", ".join(FIELDS)))
    st = np.asarray(fmap.stretches(), dtype=float)
    return values_from_stretches(st, field, sheet_thickness)


def values_from_stretches(st, field, sheet_thickness=1.0):
    """field_values from principal stretches st (m,2) (column 0 the larger)."""
    areal = st[:, 0] * st[:, 1]
    if field == "Areal stretch":
        return areal
    if field == "Max principal stretch":
        return st[:, 0].copy()
    if field == "Thickness ratio":
        return 1.0 / areal
    if field == "Thickness":
        return float(sheet_thickness) / areal
    if field == "Max strain":
        return 100.0 * (st[:, 0] - 1.0)
    raise ValueError("unknown colour field %r (known: %s)" % (field, ", ".join(FIELDS)))


def auto_range(values, field, ignore=None):
    """(lo, hi) of the colours by default: the data range; a stretch range starts at 1 at most
    (the unstretched sheet is the low end, as the setup's own colouring), a thickness range
    ends at the sheet's at least. hi > lo always. ``ignore``: indices into values (the setup's
    UnreliableFacets) left out of the range while others remain: a sliver below the mesh
    resolution can stretch 20x and would paint the whole part the bottom colour; it shows
    the end colour instead."""
    v = np.asarray(values, dtype=float)
    if ignore is not None and len(ignore) and len(v):
        keep = np.ones(len(v), dtype=bool)
        idx = np.asarray(ignore, dtype=np.int64)
        keep[idx[(idx >= 0) & (idx < len(v))]] = False
        if keep.any():
            v = v[keep]
    v = v[np.isfinite(v)]
    lo, hi = (float(v.min()), float(v.max())) if len(v) else (0.0, 1.0)
    if field in ("Areal stretch", "Max principal stretch"):
        lo = min(1.0, lo)
    elif field == "Max strain":
        lo = min(0.0, lo)
    return lo, max(hi, lo + 1e-9)


def map_colors(values, lo, hi, name=DEFAULT_MAP):
    """RGB (k,3) in [0,1] of values (k,) on colour map ``name`` (an unknown name: the default)
    between lo and hi (clipped; NaN -> the low end). "Rainbow" gives exactly fcmesh.colormap's
    colours."""
    return color_maps.colors(values, name if name in STOPS else DEFAULT_MAP, lo, hi)


def nice_ticks(lo, hi, target=5):
    """Round tick values inside [lo, hi] about ``target`` of them (1, 2, 2.5, 5 x 10^k steps).
    Returns (values list, step)."""
    lo, hi = float(lo), float(hi)
    if not (math.isfinite(lo) and math.isfinite(hi)) or hi <= lo:
        return [lo], 0.0
    raw = (hi - lo) / max(int(target), 1)
    mag = 10.0 ** math.floor(math.log10(raw))
    step = next(m * mag for m in (1.0, 2.0, 2.5, 5.0, 10.0) if m * mag >= raw * (1 - 1e-9))
    first = math.ceil(lo / step - 1e-9) * step
    out = []
    k = 0
    while first + k * step <= hi * (1 + 1e-12) + 1e-12 * step:
        out.append(round(first + k * step, 12))
        k += 1
    return out, step


def tick_label(value, step):
    """Text of a tick: as many decimals as the step needs (0.25 -> 2, 0.1 -> 1, 5 -> 0)."""
    if step <= 0:
        return "%.3g" % value
    decimals = max(0, -int(math.floor(math.log10(step) + 1e-9)))
    if abs(step * 10 ** decimals - round(step * 10 ** decimals)) > 1e-6:
        decimals += 1          # 2.5 x 10^k needs one more
    return "%.*f" % (decimals, value)


def preference_defaults():
    """(colour map name, range or None) from the iMold preferences (app.preferences.color_map:
    the map and its fixed range, None when it follows the data). A bad stored value gives the
    built-in defaults and one line in the report view."""
    from ImoldWorkbench.app import preferences       # Edit > Preferences > iMold
    name, rng = DEFAULT_MAP, None
    try:
        name, rng = preferences.color_map()
    except ValueError as exc:  # a stored preference breaks its rule (PreferenceError)
        try:
            import FreeCAD
            FreeCAD.Console.PrintWarning("iMold: %s; the default colours are used\n" % exc)
        except Exception:
            pass
    name = str(name or DEFAULT_MAP)
    match = [k for k in COLOR_MAPS if k.lower() == name.strip().lower()]
    rng = tuple(float(x) for x in rng) if rng else None
    return (match[0] if match else DEFAULT_MAP), (rng if rng and rng[1] > rng[0] else None)
