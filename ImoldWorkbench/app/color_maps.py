"""The colour maps named by the ColorMap preference (app/preferences.COLOR_MAPS) as colour stops,
and values mapped through them. Rainbow is the blue - cyan - green - yellow - red ramp of
app/fcmesh.colormap (FEM's default look); Viridis is perceptually uniform and reads in
greyscale print; Grey runs black to white.
"""

import numpy as np

# name -> (k,3) RGB stops in [0, 1], evenly spaced from the low to the high end
STOPS = {
    "Rainbow": [(0.0, 0.0, 1.0), (0.0, 1.0, 1.0), (0.0, 1.0, 0.0), (1.0, 1.0, 0.0),
                (1.0, 0.0, 0.0)],
    # matplotlib's viridis sampled at 0, 0.25, 0.5, 0.75, 1
    "Viridis": [(0.267, 0.005, 0.329), (0.229, 0.322, 0.546), (0.128, 0.567, 0.551),
                (0.369, 0.789, 0.383), (0.993, 0.906, 0.144)],
    "Grey": [(0.0, 0.0, 0.0), (1.0, 1.0, 1.0)],
}


def colors(values, name="Rainbow", vmin=None, vmax=None):
    """RGB colours (m,3) in [0, 1] for values (m,) through colour map ``name``; vmin/vmax
    default to the data range, a constant field (or NaN) maps to the low end. ValueError for
    an unknown name."""
    if name not in STOPS:
        raise ValueError("unknown colour map %r (known: %s)" % (name, ", ".join(STOPS)))
    x = np.asarray(values, dtype=float).reshape(-1)
    lo = np.nanmin(x) if vmin is None else float(vmin)
    hi = np.nanmax(x) if vmax is None else float(vmax)
    span = hi - lo
    t = np.zeros_like(x) if not span > 0 else np.clip((x - lo) / span, 0.0, 1.0)
    t = np.where(np.isfinite(t), t, 0.0)
    rgb = np.asarray(STOPS[name], dtype=float)
    at = np.linspace(0.0, 1.0, len(rgb))
    return np.column_stack([np.interp(t, at, rgb[:, k]) for k in range(3)])


def preferred_colors(values, data_range=None):
    """colors() with the ColorMap and colour range preferences (app/preferences.color_map):
    the fixed range when one is set, else ``data_range`` (lo, hi) or the data's own."""
    from ImoldWorkbench.app import preferences
    name, fixed = preferences.color_map()
    lo, hi = fixed or data_range or (None, None)
    return colors(values, name, lo, hi)
