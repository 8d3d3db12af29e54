"""SVG (1:1, mm) of the print layers, for viewing and for vector tools (Inkscape, Illustrator).

The root's width/height are in mm and its viewBox in sheet millimetres, so one user unit is one
millimetre. SVG's y axis points down; sheet coordinates point up (seen from above, the printed
side), so every point (x, y) is written as (x, -y): the sheet reads as seen from above, not
mirrored. The viewBox spans the bounds of all layers plus ``margin``. One ``<g>`` per process
layer, in print order, with ``id`` = the layer name and ``inkscape:label`` / ``inkscape:groupmode
="layer"``, holding one ``<path>`` per polygon (exterior and holes as subpaths, fill-rule
evenodd); the outline is stroked, not filled. Written atomically (app.atomic_write).
"""

from xml.sax.saxutils import escape, quoteattr

from ImoldWorkbench.app import atomic_write
from ImoldWorkbench.app.print_geometry import LAYER_NAMES, LAYER_STYLE

SVG_NS = "http://www.w3.org/2000/svg"
INKSCAPE_NS = "http://www.inkscape.org/namespaces/inkscape"
OUTLINE_STROKE = 0.2        # mm


def _hex(rgb):
    return "#%02x%02x%02x" % tuple(int(round(255 * c)) for c in rgb)


def _path_d(exterior, holes):
    parts = []
    for ring in [exterior] + list(holes):
        pts = ["%.6f %.6f" % (x, -y) for x, y in ring]
        parts.append("M" + " L".join(pts) + " Z")
    return " ".join(parts)


def svg_text(layers, title="iMold print layers", margin=5.0):
    """The SVG document of a PrintLayers, as text."""
    b = layers.bounds()
    if b is None:
        raise ValueError("nothing to draw: the print layers have no outline")
    x0, y0, x1, y1 = b[0] - margin, b[1] - margin, b[2] + margin, b[3] + margin
    w, h = x1 - x0, y1 - y0
    out = ['<?xml version="1.0" encoding="UTF-8"?>',
           '<svg xmlns="%s" xmlns:inkscape="%s" version="1.1" width="%.6fmm" height="%.6fmm" '
           'viewBox="%.6f %.6f %.6f %.6f">' % (SVG_NS, INKSCAPE_NS, w, h, x0, -y1, w, h),
           "<title>%s</title>" % escape(title),
           "<desc>Sheet coordinates in mm (the forming map's uv), seen from above; a point "
           "(x, y) is drawn at (x, -y). 1 user unit = 1 mm.</desc>"]
    for name in LAYER_NAMES:
        style = LAYER_STYLE[name]
        colour = _hex(style["rgb"])
        if name == "outline":
            paint = 'fill="none" stroke="%s" stroke-width="%g"' % (colour, OUTLINE_STROKE)
        else:
            paint = 'fill="%s" fill-opacity="0.75" fill-rule="evenodd" stroke="none"' % colour
        out.append('<g id=%s inkscape:label=%s inkscape:groupmode="layer" %s>'
                   % (quoteattr(name), quoteattr(style["title"]), paint))
        for exterior, holes in layers[name]:
            out.append('<path d="%s"/>' % _path_d(exterior, holes))
        out.append("</g>")
    out.append("</svg>")
    return "\n".join(out) + "\n"


def stage_svg(out, layers, path, **kw):
    """Stage the SVG in an atomic_write.StagedOutputs (written when out commits)."""
    return out.stage_text(path, svg_text(layers, **kw))


def write_svg(layers, path, **kw):
    """Write the SVG atomically; returns path."""
    return atomic_write.write_text(path, svg_text(layers, **kw))
