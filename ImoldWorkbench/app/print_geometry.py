"""The print layers of a design as flat polygons in sheet coordinates (mm): pure functions on
plain data, no document objects.

Sheet coordinates are the forming map's uv, i.e. the clamped frame's absolute coordinates, y up,
as seen from above (the side the circuit is printed on).

Input (``build_print_layers``):
* traces: ``[{"name", "net", "points" (k,2), "width"}]`` centre lines, k >= 2;
* pads: ``[{"name" ("U1.1"), "net", "polygon" (k,2)}]`` simple polygons, k >= 3;
* conductive dots: ``[{"ref", "pad", "x", "y", "diameter"}]`` (one per pad, adhesive);
* structural dots: ``[{"ref", "x", "y", "diameter"}]`` (under component bodies);
* outline: the sheet outline (k,2);
* fiducials: ``[(x, y)]``; default: the four corners of the outline's bounding box, inset
  ``FIDUCIAL_INSET`` (5 mm) in x and y.

Output: ``PrintLayers``; ``layers[name]`` is a list of polygons ``(exterior (k,2), [holes (m,2)])``,
exteriors counter-clockwise, holes clockwise, rings open (the closing vertex is not repeated),
for each name of ``LAYER_NAMES``:
* "conductor": every trace buffered by width/2 with round caps and joins, and every pad, merged
  where they touch (shapely unary_union). Arcs are polygons whose vertices lie on the true circle;
  the number of segments per quarter circle is chosen per radius so the chord error (sagitta)
  stays below ``ARC_TOLERANCE`` (0.005 mm).
* "dielectric": a crossover patch wherever the centre lines of two traces of different nets
  cross: the overlap of the two traces' copper, grown by ``CROSSOVER_MARGIN`` (0.5 mm, round),
  so the insulating print reaches that far past both traces' edges around the crossing.
* "bridges": the second conductor pass, printed over the dielectric. At each crossing one of
  the two traces (the narrower; of equal widths the later one) is the bridge: the conductor
  layer (the first pass) leaves out its copper inside the patch, and this layer holds that
  piece, reaching ``BRIDGE_OVERLAP`` (0.5 mm) past the patch's edge onto the trace's own
  first-pass copper so the two passes join. So the first pass never joins two nets at a
  crossing, and conductor + bridges together are every trace's full copper.
* "conductive_adhesive", "structural_adhesive": the dots as discs (merged where they touch).
* "outline": the sheet outline (one polygon, no holes; exporters draw it as a line).
* "fiducials": registration marks, each a FIDUCIAL_DIAMETER (1 mm) disc printed with the
  conductor; a FIDUCIAL_CLEAR_DIAMETER (3 mm) disc around it must stay clear of every other
  layer (checked: a warning names each intrusion; nothing is clipped).

Bad input raises ValueError naming the item (non-finite coordinates, a trace of zero length, a
self-intersecting or zero-area pad, a non-positive width or diameter, a degenerate outline). A
design with no traces, pads or dots gives outline and fiducials only, with a warning. Traces
of different nets whose copper touches without their centre lines crossing (a short) are warned
about; a trace without a net counts as a net of its own.
Works with shapely 1.8 (Debian, FreeCAD's interpreter) and 2.x (the venv): only the common API.
"""

import math

import numpy as np

LAYER_NAMES = ("conductor", "dielectric", "bridges", "conductive_adhesive",
               "structural_adhesive", "outline", "fiducials")
PRINTED = LAYER_NAMES[:5]        # the layers of print (the outline and the marks excepted)
ARC_TOLERANCE = 0.005            # mm: largest chord error of a buffered arc
CROSSOVER_MARGIN = 0.5           # mm: dielectric reach beyond the crossing copper
BRIDGE_OVERLAP = 0.5             # mm: a bridge's reach onto its trace's first-pass copper
FIDUCIAL_DIAMETER = 1.0          # mm: the printed disc
FIDUCIAL_CLEAR_DIAMETER = 3.0    # mm: the clear ring's outer diameter
FIDUCIAL_INSET = 5.0             # mm: default fiducials' inset from the outline's corners

# How each layer is shown (exporters share it): a title, an RGB colour (0-1) for SVG and PDF,
# an AutoCAD colour index for DXF.
LAYER_STYLE = {
    "conductor": {"title": "Conductor (silver ink)", "rgb": (0.80, 0.45, 0.10), "aci": 30},
    "dielectric": {"title": "Dielectric crossovers", "rgb": (0.15, 0.45, 0.85), "aci": 5},
    "bridges": {"title": "Conductor bridges (2nd silver pass)", "rgb": (0.55, 0.30, 0.05),
                "aci": 32},
    "conductive_adhesive": {"title": "Conductive adhesive", "rgb": (0.10, 0.60, 0.25),
                            "aci": 3},
    "structural_adhesive": {"title": "Structural adhesive", "rgb": (0.55, 0.25, 0.65),
                            "aci": 6},
    "outline": {"title": "Sheet outline", "rgb": (0.0, 0.0, 0.0), "aci": 7},
    "fiducials": {"title": "Fiducials", "rgb": (0.85, 0.10, 0.10), "aci": 1},
}


def quad_segments(radius, tol=ARC_TOLERANCE):
    """Segments per quarter circle so a polygon inscribed in a circle of radius (mm) deviates
    from it by less than tol (mm): the sagitta r (1 - cos(theta/2)) of a step theta = pi/(2n)."""
    if radius <= tol:
        return 2
    half = math.acos(1.0 - tol / radius)           # largest half step
    return max(2, int(math.ceil(math.pi / (4.0 * half))))


def _shapely():
    try:
        from shapely import geometry, ops, validation
    except ImportError as exc:
        raise ImportError("the print layers need shapely (pip install shapely; in FreeCAD's "
                          "interpreter: apt-get install python3-shapely): %s" % exc)
    return geometry, ops, validation


def _points(value, what, min_count):
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError("%s: coordinates are not numbers" % what)
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ValueError("%s: expected a (k, 2) array of points, got shape %s"
                         % (what, tuple(arr.shape)))
    bad = ~np.isfinite(arr).all(axis=1)
    if bad.any():
        raise ValueError("%s: non-finite coordinate at point %d" % (what, int(np.argmax(bad))))
    if len(arr) > 1:      # drop repeated consecutive points
        keep = np.ones(len(arr), bool)
        keep[1:] = np.any(np.abs(np.diff(arr, axis=0)) > 1e-12, axis=1)
        arr = arr[keep]
    if len(arr) < min_count:
        raise ValueError("%s is degenerate: %d distinct point(s), at least %d needed"
                         % (what, len(arr), min_count))
    return arr


def _positive(value, what):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError("%s is not a number: %r" % (what, value))
    if not math.isfinite(v) or v <= 0:
        raise ValueError("%s must be a positive finite length in mm, got %r" % (what, value))
    return v


def _polygon(ring, what):
    """A valid shapely polygon from a (k,2) ring, or ValueError saying why not."""
    geometry, _ops, validation = _shapely()
    arr = _points(ring, what, 3)
    if len(arr) > 3 and np.allclose(arr[0], arr[-1], atol=1e-12, rtol=0):
        arr = arr[:-1]
    poly = geometry.Polygon(arr)
    if not poly.is_valid:
        raise ValueError("%s is not a simple polygon (%s)"
                         % (what, validation.explain_validity(poly)))
    if poly.area <= 1e-12:
        raise ValueError("%s has zero area" % what)
    return poly


def _disc(x, y, diameter):
    geometry, _ops, _v = _shapely()
    r = 0.5 * diameter
    return geometry.Point(float(x), float(y)).buffer(r, quad_segments(r))


def _polygons_of(geom):
    """The polygons of any shapely geometry (empty, Polygon, MultiPolygon, collection)."""
    if geom is None or geom.is_empty:
        return []
    kind = geom.geom_type
    if kind == "Polygon":
        return [geom]
    if kind in ("MultiPolygon", "GeometryCollection"):
        out = []
        for g in geom.geoms:
            out.extend(_polygons_of(g))
        return out
    return []                  # points / lines carry no area


def _ring_array(ring):
    arr = np.asarray(ring.coords, dtype=float)[:, :2]
    if len(arr) > 1 and np.array_equal(arr[0], arr[-1]):
        arr = arr[:-1]
    return arr


def to_rings(geom):
    """shapely geometry -> [(exterior (k,2) CCW, [holes (m,2) CW])], largest exterior first."""
    _shapely()
    from shapely.geometry.polygon import orient
    out = []
    for poly in _polygons_of(geom):
        if poly.area <= 0:
            continue
        poly = orient(poly, 1.0)
        out.append((_ring_array(poly.exterior), [_ring_array(h) for h in poly.interiors]))
    out.sort(key=lambda p: -abs(ring_area(p[0])))
    return out


def from_rings(polygons):
    """[(exterior, [holes])] -> one shapely geometry (a MultiPolygon, or an empty one)."""
    geometry, _ops, _v = _shapely()
    polys = [geometry.Polygon(ext, list(holes)) for ext, holes in polygons]
    return geometry.MultiPolygon(polys) if polys else geometry.MultiPolygon()


def ring_area(ring):
    """Signed area of an open ring (k,2) (shoelace; counter-clockwise positive)."""
    x, y = ring[:, 0], ring[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def polygons_area(polygons):
    """Area (mm^2) of [(exterior, [holes])]: exteriors minus holes."""
    return sum(abs(ring_area(e)) - sum(abs(ring_area(h)) for h in holes)
               for e, holes in polygons)


def polygons_bounds(polygons):
    """(xmin, ymin, xmax, ymax) of [(exterior, [holes])], or None when empty."""
    if not polygons:
        return None
    pts = np.vstack([e for e, _h in polygons])
    return (float(pts[:, 0].min()), float(pts[:, 1].min()),
            float(pts[:, 0].max()), float(pts[:, 1].max()))


class PrintLayers:
    """The process layers of one design (see the module docstring for the shapes).

    Attributes: ``layers`` {name: [(exterior, [holes])]}, ``outline`` (k,2), ``fiducials`` (n,2),
    ``conductive_dots`` / ``structural_dots`` (the validated dot dicts, with "id"),
    ``crossings`` [{"traces", "nets", "point"}], ``warnings`` [str]."""

    def __init__(self, layers, outline, fiducials, conductive_dots, structural_dots,
                 crossings, warnings):
        self.layers = {name: layers.get(name, []) for name in LAYER_NAMES}
        self.outline = outline
        self.fiducials = fiducials
        self.conductive_dots = conductive_dots
        self.structural_dots = structural_dots
        self.crossings = crossings
        self.warnings = warnings

    def __getitem__(self, name):
        return self.layers[name]

    def area(self, name):
        """Area of a layer in mm^2 (holes subtracted)."""
        return polygons_area(self.layers[name])

    def bounds(self, name=None):
        """(xmin, ymin, xmax, ymax) of one layer, or of all of them (name None); None if empty."""
        polys = self.layers[name] if name else [p for n in LAYER_NAMES for p in self.layers[n]]
        return polygons_bounds(polys)

    def geometry(self, name):
        """A layer as a shapely MultiPolygon."""
        return from_rings(self.layers[name])

    def is_empty(self):
        """True when the design prints nothing but the outline and the fiducials."""
        return not any(self.layers[n] for n in PRINTED)

    def summary(self):
        """{name: {"polygons", "holes", "area_mm2", "bounds"}} (JSON-safe)."""
        out = {}
        for name in LAYER_NAMES:
            polys = self.layers[name]
            b = polygons_bounds(polys)
            out[name] = {"polygons": len(polys), "holes": sum(len(h) for _e, h in polys),
                         "area_mm2": round(polygons_area(polys), 6),
                         "bounds": None if b is None else [round(v, 6) for v in b]}
        return out


def default_fiducials(outline, inset=FIDUCIAL_INSET):
    """The four corners of the outline's bounding box, inset by ``inset`` mm in x and y,
    counter-clockwise from the lower left: (4,2)."""
    pts = np.asarray(outline, dtype=float)
    x0, y0 = pts.min(axis=0) + inset
    x1, y1 = pts.max(axis=0) - inset
    if x1 <= x0 or y1 <= y0:
        raise ValueError("the outline (%.3f x %.3f mm) is too small for fiducials inset %g mm"
                         % (np.ptp(pts[:, 0]), np.ptp(pts[:, 1]), inset))
    return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])


def _bbox_pairs(boxes):
    """Index pairs (i < j) whose boxes (n,4: xmin, ymin, xmax, ymax) overlap or touch."""
    if len(boxes) < 2:
        return []
    b = np.asarray(boxes)
    pairs = []
    for i in range(len(b) - 1):
        rest = b[i + 1:]
        hit = ((rest[:, 0] <= b[i, 2]) & (rest[:, 2] >= b[i, 0])
               & (rest[:, 1] <= b[i, 3]) & (rest[:, 3] >= b[i, 1]))
        pairs.extend((i, i + 1 + int(j)) for j in np.nonzero(hit)[0])
    return pairs


def _crossing_points(inter):
    """Points of a centre-line intersection (Point, MultiPoint, or mixed), and whether it holds
    a shared stretch (a LineString: the traces run on top of each other)."""
    if inter.is_empty:
        return [], False
    kind = inter.geom_type
    if kind == "Point":
        return [(inter.x, inter.y)], False
    if kind in ("MultiPoint", "GeometryCollection", "MultiLineString"):
        pts, overlap = [], False
        for g in inter.geoms:
            p, o = _crossing_points(g)
            pts.extend(p)
            overlap = overlap or o
        return pts, overlap
    return [], True


def build_print_layers(traces=(), pads=(), conductive_dots=(), structural_dots=(),
                       outline=None, fiducials=None, crossover_margin=CROSSOVER_MARGIN,
                       fiducial_diameter=FIDUCIAL_DIAMETER,
                       fiducial_clear_diameter=FIDUCIAL_CLEAR_DIAMETER):
    """The PrintLayers of a design given as plain data (see the module docstring)."""
    geometry, ops, _v = _shapely()
    if outline is None:
        raise ValueError("the sheet outline is missing")
    outline_poly = _polygon(outline, "the sheet outline")
    warnings = []
    margin = float(crossover_margin)
    if not math.isfinite(margin) or margin < 0:
        raise ValueError("crossover margin must be a finite length >= 0 mm, got %r"
                         % (crossover_margin,))

    # traces: validated centre lines and their copper
    lines, copper, nets, names, widths = [], [], [], [], []
    for k, t in enumerate(traces):
        name = str(t.get("name") or "trace %d" % (k + 1))
        what = "trace %r" % name
        pts = _points(t.get("points"), what, 2)
        width = _positive(t.get("width"), what + " width")
        line = geometry.LineString(pts)
        if line.length <= 1e-9:
            raise ValueError("%s is degenerate (length 0)" % what)
        r = 0.5 * width
        lines.append(line)
        copper.append(line.buffer(r, quad_segments(r)))
        nets.append(t.get("net"))
        names.append(name)
        widths.append(width)
    pad_polys = []
    for k, p in enumerate(pads):
        name = str(p.get("name") or "pad %d" % (k + 1))
        pad_polys.append(_polygon(p.get("polygon"), "pad %r" % name))

    # crossings of different nets -> dielectric patches and a bridge over each; touching
    # copper without a crossing is a short
    patches, crossings, cut = [], [], {}
    boxes = [c.bounds for c in copper]
    for i, j in _bbox_pairs(boxes):
        if nets[i] is not None and nets[i] == nets[j]:
            continue
        pts, shared = _crossing_points(lines[i].intersection(lines[j]))
        if shared:
            warnings.append("traces %r (net %s) and %r (net %s) run on top of each other: a "
                            "short, not a crossover" % (names[i], nets[i], names[j], nets[j]))
            continue
        if pts:
            overlap = copper[i].intersection(copper[j])
            bridge = j if widths[j] <= widths[i] else i
            for x, y in pts:
                crossings.append({"traces": [names[i], names[j]], "nets": [nets[i], nets[j]],
                                  "point": [float(x), float(y)], "bridge": names[bridge]})
            if margin > 0:
                patch = overlap.buffer(margin, quad_segments(margin))
            else:
                patch = overlap
            patches.append(patch)
            cut.setdefault(bridge, []).append(patch)
        elif copper[i].intersects(copper[j]):
            warnings.append("traces %r (net %s) and %r (net %s) touch without crossing: a short"
                            % (names[i], nets[i], names[j], nets[j]))

    def dots(items, kind, with_pad):
        out, discs = [], []
        for k, d in enumerate(items):
            ref = str(d.get("ref") or "?")
            what = "%s dot %d (%s%s)" % (kind, k + 1, ref, "." + str(d.get("pad"))
                                         if with_pad else "")
            xy = _points([[d.get("x"), d.get("y")]], what, 1)[0]
            dia = _positive(d.get("diameter"), what + " diameter")
            rec = {"id": "%s%d" % ("CA" if with_pad else "SA", k + 1), "ref": ref,
                   "x": float(xy[0]), "y": float(xy[1]), "diameter": dia}
            if with_pad:
                rec["pad"] = str(d.get("pad") or "")
            out.append(rec)
            discs.append(_disc(xy[0], xy[1], dia))
        return out, discs

    cdots, cdiscs = dots(conductive_dots, "conductive", True)
    sdots, sdiscs = dots(structural_dots, "structural", False)

    if fiducials is None:
        fid = default_fiducials(outline_poly.exterior.coords)
    elif len(fiducials) == 0:
        fid = np.zeros((0, 2))
    else:
        fid = _points(fiducials, "fiducials", 1)
    fdia = _positive(fiducial_diameter, "fiducial diameter")
    cdia = _positive(fiducial_clear_diameter, "fiducial clear diameter")
    if cdia <= fdia:
        raise ValueError("the fiducial clear diameter (%g mm) must exceed the disc's (%g mm)"
                         % (cdia, fdia))
    fid_discs = [_disc(x, y, fdia) for x, y in fid]

    union = ops.unary_union
    first, bridges = list(copper), []
    for k, under in cut.items():
        region = union(under)
        first[k] = copper[k].difference(region)
        bridges.append(copper[k].intersection(
            region.buffer(BRIDGE_OVERLAP, quad_segments(BRIDGE_OVERLAP))))
    geoms = {
        "conductor": union(first + pad_polys) if first or pad_polys else None,
        "dielectric": union(patches) if patches else None,
        "bridges": union(bridges) if bridges else None,
        "conductive_adhesive": union(cdiscs) if cdiscs else None,
        "structural_adhesive": union(sdiscs) if sdiscs else None,
        "outline": outline_poly,
        "fiducials": union(fid_discs) if fid_discs else None,
    }
    if not (copper or pad_polys or cdiscs or sdiscs):
        warnings.append("the design has no traces, pads or adhesive dots: only the sheet "
                        "outline and the fiducials are printed")
    for (x, y), disc in zip(fid, fid_discs):
        if not outline_poly.contains(disc):
            warnings.append("fiducial at (%.3f, %.3f) is not inside the sheet outline" % (x, y))
        clear = geometry.Point(x, y).buffer(0.5 * cdia, quad_segments(0.5 * cdia))
        for name in PRINTED:
            g = geoms[name]
            if g is not None and g.intersects(clear):
                warnings.append("the %s layer enters the %g mm clear zone of the fiducial at "
                                "(%.3f, %.3f)" % (name, cdia, x, y))
    for name in PRINTED:
        g = geoms[name]
        if g is not None and not outline_poly.buffer(1e-9).contains(g):
            warnings.append("the %s layer reaches outside the sheet outline" % name)
    layers = {name: to_rings(g) for name, g in geoms.items()}
    return PrintLayers(layers, layers["outline"][0][0], fid, cdots, sdots, crossings, warnings)

