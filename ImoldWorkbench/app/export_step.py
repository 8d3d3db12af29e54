"""STEP (AP214) of the formed circuit: trace ribbons, pad faces and component bodies on the
formed part, each a named product, alone or with the mold.

Units are mm; sheet coordinates are the substrate's (u, v). The data is plain (no document
objects; ``objects.formed_circuit.step_items_from_document`` collects it from a setup):

* trace: dict ``name`` (str), ``net`` (str, "" = none), ``points2d`` ((k,2) sheet mm, the
  printed centre line after smoothing), ``width`` (printed width, mm > 0), ``closed`` (bool,
  optional, default False).
* component: dict ``ref``, ``value``, ``package`` (str), ``pads`` (list of dict ``number``
  (str) and ``polygon`` ((k,2) sheet mm, the pad outline, not repeated at the end)), ``body``
  (None for parts with nothing standing on the sheet, else a dict, either ``outline3d``
  ((k,3) mm, the body's base polygon on the formed part), ``normal`` ((3,) unit, away from the
  mold) and ``height`` (mm), or box parameters ``origin`` ((3,) the base's centre), ``normal``,
  ``e1``, ``e2`` ((3,) the base's directions) and ``size`` ((w, l, h) mm along e1, e2, normal)).

``formed_circuit_shapes`` turns these into a list of (name, Part.Shape):

* A trace ribbon (``ribbons=True``) is the image under the forming map of the printed strip:
  the centre line offset by +-width/2 on the sheet (mitred joins, flat ends flush with the
  centre line's ends, as the Trace's wire ends). The strip is cut along every substrate mesh
  edge (each strip triangle clipped against the mesh triangles it overlaps) and each piece is
  mapped with its own triangle's barycentric weights, so every face lies exactly in a triangle
  of the formed surface (the map is piecewise linear) and the ribbon has its formed width: a
  Part shell of planar triangles. ``ribbons=False`` gives the 3D wire instead: the centre line
  through its crossings with the mesh edges (the Trace's Shape). Name: "trace <name> (net
  <net>)" or "trace <name>".
* A pad: the pad polygon triangulated, cut and mapped the same way, a shell "pad <ref>.<n>".
* A body: the base polygon extruded along the normal, a solid "body <ref> <package>".

``stage_step(out, path, shapes, mold_shape=None)`` writes them through app.atomic_write (a
checked temporary renamed into place by ``out.commit()``; ``write_step`` does both): one
Part::Feature per shape, labelled with its name, inside an App::Part "formed circuit" (the mold,
when given, is a Part::Feature "mold" beside it) in a temporary hidden document (labelled
with the file's stem: the root product) that is closed afterwards; FreeCAD's Import.export (OCAF) turns the labels into STEP PRODUCT names.
Bad input (nothing to export, a trace or pad off the sheet, a width <= 0) raises ValueError
naming it; an unwritable target raises atomic_write.WriteError.
"""

import math
import os

import numpy as np

from ImoldWorkbench.app import atomic_write
from ImoldWorkbench.app.freecad_env import ensure_freecad

FreeCAD = ensure_freecad()

MITER_LIMIT = 4.0          # offset corner at most this x width/2 from the centre line
AREA_TOL = 1e-6            # relative: the mapped pieces must cover the printed polygon
WELD = 1e-7                # mm: pieces' corners closer than this on the sheet are one vertex
CIRCUIT_LABEL = "formed circuit"
MOLD_LABEL = "mold"


# ------------------------------------------------------------------------------ names

def trace_label(name, net=""):
    return "trace %s (net %s)" % (name, net) if net else "trace %s" % name


def pad_label(ref, number):
    return "pad %s.%s" % (ref, number)


def body_label(ref, package):
    return ("body %s %s" % (ref, package)).strip()


# ------------------------------------------------------------------------------ the sheet strip

def _clean_polyline(points2d, closed, what):
    p = np.asarray(points2d, dtype=float)
    if p.ndim != 2 or p.shape[1] != 2 or len(p) < 2:
        raise ValueError("%s: points2d must be (k,2) with k >= 2, got shape %s"
                         % (what, p.shape))
    if not np.all(np.isfinite(p)):
        raise ValueError("%s: points2d holds NaN or infinite values" % what)
    keep = np.r_[True, np.linalg.norm(np.diff(p, axis=0), axis=1) > 1e-9]
    p = p[keep]
    if closed and len(p) > 2 and np.linalg.norm(p[0] - p[-1]) <= 1e-9:
        p = p[:-1]
    if len(p) < (3 if closed else 2):
        raise ValueError("%s has zero length on the sheet" % what)
    return p


def strip_sides(points2d, width, closed=False, what="trace"):
    """The printed strip of a centre line (k,2): (left (k,2), right (k,2)) sheet mm, the
    offsets by +-width/2 at every vertex (mitred; a closed line is not repeated at the end).
    ValueError for a width <= 0 or a turn sharper than the miter limit allows."""
    w = float(width)
    if not math.isfinite(w) or w <= 0:
        raise ValueError("%s: width must be > 0 mm, got %r" % (what, width))
    p = _clean_polyline(points2d, closed, what)
    seg = np.diff(np.vstack([p, p[:1]]) if closed else p, axis=0)
    t = seg / np.linalg.norm(seg, axis=1)[:, None]
    n = np.column_stack([-t[:, 1], t[:, 0]])            # left normal per segment
    if closed:
        n_in, n_out = np.roll(n, 1, axis=0), n
    else:
        n_in, n_out = np.vstack([n[:1], n]), np.vstack([n, n[-1:]])
    m = n_in + n_out
    cos_half = np.linalg.norm(m, axis=1) / 2.0           # cos of half the turn angle
    if np.any(cos_half < 1.0 / MITER_LIMIT):
        i = int(np.argmin(cos_half))
        raise ValueError("%s turns back on itself at (%.3f, %.3f) on the sheet (a turn of "
                         "%.0f deg; at most %.0f deg can be printed as a ribbon)"
                         % (what, p[i, 0], p[i, 1], 2 * math.degrees(math.acos(
                             max(min(cos_half[i], 1.0), 0.0))),
                            2 * math.degrees(math.acos(1.0 / MITER_LIMIT))))
    miter = m / (np.linalg.norm(m, axis=1) * cos_half)[:, None]   # unit bisector / cos
    half = 0.5 * w
    return p + half * miter, p - half * miter


def _strip_triangles(left, right, closed):
    """(s,3,2) counter-clockwise triangles covering the strip between left and right."""
    k = len(left)
    i = np.arange(k if closed else k - 1)
    j = (i + 1) % k
    a = np.stack([right[i], right[j], left[j]], axis=1)
    b = np.stack([right[i], left[j], left[i]], axis=1)
    return _ccw(np.concatenate([a, b]))


def _signed_area(tri):
    d1, d2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    return 0.5 * (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0])


def _ccw(tri):
    tri = np.array(tri, dtype=float)
    flip = _signed_area(tri) < 0
    tri[flip] = tri[flip][:, ::-1]
    return tri


def polygon_triangles(poly, what="polygon"):
    """(t,3,2) counter-clockwise triangles of a simple polygon (k,2) (ear clipping)."""
    p = np.asarray(poly, dtype=float)
    if p.ndim != 2 or p.shape[1] != 2 or len(p) < 3 or not np.all(np.isfinite(p)):
        raise ValueError("%s must be a (k,2) polygon with k >= 3 finite points" % what)
    if np.linalg.norm(p[0] - p[-1]) <= 1e-12:
        p = p[:-1]
    area = 0.5 * float(np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1]))
    if abs(area) <= 1e-12:
        raise ValueError("%s has zero area" % what)
    idx = list(range(len(p))) if area > 0 else list(range(len(p)))[::-1]
    out = []

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    guard = 0
    while len(idx) > 3 and guard < 10 * len(p) ** 2:
        guard += 1
        for k in range(len(idx)):
            i0, i1, i2 = idx[k - 1], idx[k], idx[(k + 1) % len(idx)]
            a, b, c = p[i0], p[i1], p[i2]
            if cross(a, b, c) <= 1e-14:
                continue
            if any(cross(a, b, p[q]) >= 0 and cross(b, c, p[q]) >= 0 and cross(c, a, p[q]) >= 0
                   for q in idx if q not in (i0, i1, i2)):
                continue
            out.append((a, b, c))
            del idx[k]
            break
        else:
            raise ValueError("%s is not a simple polygon (it crosses itself)" % what)
    out.append(tuple(p[q] for q in idx))
    return np.array(out, dtype=float)


# ------------------------------------------------------------------------------ cut and map

class _MeshCells:
    """Uniform grid of the substrate triangles' bounding boxes (candidate search)."""

    def __init__(self, fmap):
        uv, f = fmap.uv, fmap.faces
        self.uv, self.faces, self.xyz = uv, f, fmap.vertices
        tri = uv[f]
        self.lo, self.hi = tri.min(axis=1), tri.max(axis=1)
        self.cell = max(float(np.median(np.max(self.hi - self.lo, axis=1))), 1e-6)
        self.origin = self.lo.min(axis=0)
        i0 = np.floor((self.lo - self.origin) / self.cell).astype(np.int64)
        i1 = np.floor((self.hi - self.origin) / self.cell).astype(np.int64)
        self.cells = {}
        for t in range(len(f)):
            for cx in range(i0[t, 0], i1[t, 0] + 1):
                for cy in range(i0[t, 1], i1[t, 1] + 1):
                    self.cells.setdefault((cx, cy), []).append(t)

    def candidates(self, lo, hi):
        i0 = np.floor((lo - self.origin) / self.cell).astype(np.int64)
        i1 = np.floor((hi - self.origin) / self.cell).astype(np.int64)
        found = set()
        for cx in range(i0[0], i1[0] + 1):
            for cy in range(i0[1], i1[1] + 1):
                found.update(self.cells.get((cx, cy), ()))
        if not found:
            return np.zeros(0, dtype=np.int64)
        c = np.fromiter(found, dtype=np.int64)
        ok = np.all(self.lo[c] <= hi, axis=1) & np.all(self.hi[c] >= lo, axis=1)
        return c[ok]


_CELLS = {}


def _cells(fmap):
    key = id(fmap)
    hit = _CELLS.get(key)
    if hit is None or hit[0] is not fmap:
        _CELLS.clear()                       # one map at a time (an export uses one setup)
        hit = (fmap, _MeshCells(fmap))
        _CELLS[key] = hit
    return hit[1]


def _clip(subject, clip):
    """Sutherland-Hodgman: the convex polygon subject (list of (2,)) clipped by the
    counter-clockwise triangle clip (3,2)."""
    poly = subject
    for k in range(3):
        a, b = clip[k], clip[(k + 1) % 3]
        ex, ey = b[0] - a[0], b[1] - a[1]
        if not poly:
            break
        side = [ex * (q[1] - a[1]) - ey * (q[0] - a[0]) for q in poly]
        out = []
        for i in range(len(poly)):
            j = i - 1
            pi, pj, si, sj = poly[i], poly[j], side[i], side[j]
            if si >= 0:
                if sj < 0:
                    out.append(pj + (pi - pj) * (sj / (sj - si)))
                out.append(pi)
            elif sj >= 0:
                out.append(pj + (pi - pj) * (sj / (sj - si)))
        poly = out
    return poly


def _to_3d_in(cells, t, pts):
    """Points (k,2) inside substrate triangle t mapped with its barycentric weights: (k,3)."""
    a, b, c = cells.uv[cells.faces[t]]
    m = np.array([[b[0] - a[0], c[0] - a[0]], [b[1] - a[1], c[1] - a[1]]])
    st = np.linalg.solve(m, (np.asarray(pts) - a).T).T
    bary = np.column_stack([1.0 - st.sum(axis=1), st])
    return bary @ cells.xyz[cells.faces[t]]


def cut_and_map(fmap, triangles2d, what):
    """The sheet triangles (s,3,2), counter-clockwise, cut along the substrate mesh edges and
    mapped onto the formed surface: (points3d (n,3), points2d (n,2), triangles (t,3)).
    ValueError naming ``what`` when part of them lies off the sheet."""
    cells = _cells(fmap)
    tri_uv = cells.uv[cells.faces]
    sign = np.sign(_signed_area(tri_uv))
    pieces2, pieces3 = [], []
    covered = 0.0
    for tri in triangles2d:
        lo, hi = tri.min(axis=0), tri.max(axis=0)
        for t in cells.candidates(lo, hi):
            clip = tri_uv[t] if sign[t] >= 0 else tri_uv[t][::-1]
            poly = _clip([tri[0], tri[1], tri[2]], clip)
            if len(poly) < 3:
                continue
            poly = np.array(poly)
            area = 0.5 * float(np.sum(poly[:, 0] * np.roll(poly[:, 1], -1)
                                      - np.roll(poly[:, 0], -1) * poly[:, 1]))
            if area <= 1e-12:
                continue
            covered += area
            pieces2.append(poly)
            pieces3.append(_to_3d_in(cells, t, poly))
    total = float(np.sum(_signed_area(np.asarray(triangles2d))))
    if total <= 0:
        raise ValueError("%s has zero area on the sheet" % what)
    if covered < total * (1 - AREA_TOL):
        centres = np.asarray(triangles2d).mean(axis=1)
        face, _bary = fmap.locate_2d(np.vstack([centres, np.asarray(triangles2d).reshape(-1, 2)]))
        bad = np.vstack([centres, np.asarray(triangles2d).reshape(-1, 2)])[face < 0]
        at = (" near (%.3f, %.3f)" % tuple(bad[0])) if len(bad) else ""
        raise ValueError("%s leaves the sheet%s: %.4g of its %.4g mm2 lie on the formed part"
                         % (what, at, covered, total))
    if covered > total * (1 + AREA_TOL):
        raise ValueError("%s lies where the forming map folds (its sheet area is covered "
                         "%.4g times): recompute or check the forming setup" % (what,
                                                                                covered / total))
    p2 = np.vstack(pieces2)
    p3 = np.vstack(pieces3)
    start = np.cumsum([0] + [len(q) for q in pieces2])
    tris = np.array([(s, s + i, s + i + 1) for s, q in zip(start, pieces2)
                     for i in range(1, len(q) - 1)], dtype=np.int64)
    # weld the pieces' shared corners (found on the sheet, where the cut was made)
    key = np.round(p2 / WELD).astype(np.int64)
    _u, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    inverse = np.asarray(inverse).reshape(-1)
    tris = inverse[tris]
    p3, p2 = p3[first], p2[first]
    d1, d2 = p3[tris[:, 1]] - p3[tris[:, 0]], p3[tris[:, 2]] - p3[tris[:, 0]]
    keep = (np.linalg.norm(np.cross(d1, d2), axis=1) > 1e-12) & \
        (tris[:, 0] != tris[:, 1]) & (tris[:, 1] != tris[:, 2]) & (tris[:, 0] != tris[:, 2])
    return p3, p2, tris[keep]


# ------------------------------------------------------------------------------ Part shapes

def _vec(p):
    return FreeCAD.Vector(float(p[0]), float(p[1]), float(p[2]))


def _shell(points3, tris, what):
    import Part
    shape = Part.Shape()
    shape.makeShapeFromMesh(([_vec(p) for p in points3], [tuple(int(i) for i in t)
                                                           for t in tris]), 1e-7)
    if shape.isNull() or not shape.Faces:
        raise ValueError("%s: no faces could be made on the formed part" % what)
    shells = shape.Shells
    return shells[0] if len(shells) == 1 else shape


def trace_shape(fmap, trace, ribbon=True):
    """(name, Part.Shape) of one trace dict (see the module docstring)."""
    import Part
    name = str(trace.get("name") or "")
    if not name:
        raise ValueError("a trace without a name cannot be exported")
    label = trace_label(name, str(trace.get("net") or ""))
    what = "trace %s" % name
    closed = bool(trace.get("closed", False))
    if ribbon:
        left, right = strip_sides(trace["points2d"], trace["width"], closed, what)
        p3, _p2, tris = cut_and_map(fmap, _strip_triangles(left, right, closed), what)
        return label, _shell(p3, tris, what)
    from ImoldWorkbench.Solver.curves import curve_on_surface
    pts = _clean_polyline(trace["points2d"], closed, what)
    on = fmap.to_3d(pts)
    if not np.all(np.isfinite(on)):
        bad = pts[~np.all(np.isfinite(on), axis=1)][0]
        raise ValueError("%s leaves the sheet near (%.3f, %.3f)" % (what, bad[0], bad[1]))
    _curve, out = curve_on_surface(fmap, pts, closed)
    keep = np.r_[True, np.linalg.norm(np.diff(out, axis=0), axis=1) > 1e-9]
    return label, Part.makePolygon([_vec(p) for p in out[keep]])


def pad_shape(fmap, ref, pad):
    """(name, Part shell) of one pad dict ``number``, ``polygon`` of component ``ref``."""
    label = pad_label(ref, pad.get("number", ""))
    tris = polygon_triangles(pad["polygon"], label)
    p3, _p2, t = cut_and_map(fmap, _ccw(tris), label)
    return label, _shell(p3, t, label)


def body_shape(ref, package, body):
    """(name, Part solid) of a body dict (outline3d + normal + height, or box parameters)."""
    import Part
    label = body_label(ref, package)
    n = np.asarray(body["normal"], dtype=float)
    if n.shape != (3,) or not np.all(np.isfinite(n)) or np.linalg.norm(n) < 1e-12:
        raise ValueError("%s: normal must be a finite non-zero 3-vector" % label)
    n = n / np.linalg.norm(n)
    if "outline3d" in body:
        ring = np.asarray(body["outline3d"], dtype=float)
        height = float(body["height"])
    else:
        o = np.asarray(body["origin"], dtype=float)
        e1, e2 = np.asarray(body["e1"], dtype=float), np.asarray(body["e2"], dtype=float)
        w, length, height = (float(x) for x in body["size"])
        if w <= 0 or length <= 0:
            raise ValueError("%s: size must be > 0, got %r" % (label, body["size"]))
        ring = np.array([o + sx * 0.5 * w * e1 + sy * 0.5 * length * e2
                         for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1))])
    if ring.ndim != 2 or ring.shape[1] != 3 or len(ring) < 3 or not np.all(np.isfinite(ring)):
        raise ValueError("%s: the base outline must be (k,3) with k >= 3 finite points" % label)
    if not math.isfinite(height) or height <= 0:
        raise ValueError("%s: height must be > 0 mm, got %r" % (label, height))
    pts = [_vec(p) for p in ring]
    base = Part.Face(Part.makePolygon(pts + pts[:1]))
    return label, base.extrude(_vec(n * height))


def formed_circuit_shapes(fmap, traces, components, ribbons=True):
    """[(name, Part.Shape)]: every trace (ribbon or wire), then per component its pads and
    body, in the order given (see the module docstring for the data)."""
    traces, components = list(traces or []), list(components or [])
    if not traces and not components:
        raise ValueError("nothing to export as STEP: the design has no traces and no "
                         "components")
    out = [trace_shape(fmap, t, ribbons) for t in traces]
    for c in components:
        ref = str(c.get("ref") or "")
        if not ref:
            raise ValueError("a component without a reference cannot be exported")
        out += [pad_shape(fmap, ref, pad) for pad in c.get("pads") or []]
        if c.get("body"):
            out.append(body_shape(ref, str(c.get("package") or ""), c["body"]))
    return out


# ------------------------------------------------------------------------------ the STEP file

def _step_writer(shapes, mold_shape, title="iMold"):
    """writer(tmp) exporting the shapes through a temporary hidden document (its label,
    ``title``, names the STEP's root product)."""
    items = list(shapes)
    if not items and mold_shape is None:
        raise ValueError("nothing to export as STEP (no shapes and no mold)")
    for name, shape in items:
        if shape is None or shape.isNull():
            raise ValueError("STEP item %r has an empty shape" % name)

    def write(tmp):
        import Import
        previous = FreeCAD.ActiveDocument
        doc = FreeCAD.newDocument("ImoldStepExport", title, True, True)
        try:
            roots = []
            if items:
                group = doc.addObject("App::Part", "FormedCircuit")
                group.Label = CIRCUIT_LABEL
                for i, (name, shape) in enumerate(items):
                    obj = doc.addObject("Part::Feature", "Item%d" % i)
                    obj.Shape = shape
                    obj.Label = name
                    group.addObject(obj)
                roots.append(group)
            if mold_shape is not None:
                mold = doc.addObject("Part::Feature", "Mold")
                mold.Shape = mold_shape
                mold.Label = MOLD_LABEL
                roots.append(mold)
            Import.export(roots, tmp)
        finally:
            FreeCAD.closeDocument(doc.Name)
            if previous is not None:
                try:
                    FreeCAD.setActiveDocument(previous.Name)
                except Exception:
                    pass
        _check_written(tmp, items, mold_shape is not None)
    return write


def _check_written(tmp, items, with_mold):
    """ValueError unless the file is AP214 and names every item (FreeCAD may write nothing
    for a shape it cannot translate, without raising)."""
    if not os.path.isfile(tmp):
        return                      # the atomic writer says "nothing was written"
    with open(tmp, "rb") as fh:
        text = fh.read().decode("latin-1")
    if "AUTOMOTIVE_DESIGN" not in text[:4000]:
        raise ValueError("the STEP written is not AP214 (AUTOMOTIVE_DESIGN schema)")
    count = text.count("PRODUCT(")
    expected = len(items) + (1 if items else 0) + (1 if with_mold else 0)
    if count < expected:
        raise ValueError("the STEP written names %d of %d products" % (count, expected))
    missing = [n for n, _s in items if n.isascii() and "'" not in n and "\\" not in n
               and "PRODUCT('%s'" % n not in text]
    if missing:
        raise ValueError("the STEP written lacks the name %r" % missing[0])


def stage_step(out, path, shapes, mold_shape=None):
    """Stage the STEP file of shapes [(name, Part.Shape)] (and the mold solid) at path in
    atomic_write.StagedOutputs ``out`` (``out.commit()`` places it); returns path."""
    ext = os.path.splitext(path)[1].lower() if path != atomic_write.STDOUT else ""
    suffix = ext if ext in (".step", ".stp") else ".step"
    title = os.path.splitext(os.path.basename(path))[0] if ext else "iMold"
    return out.stage(path, _step_writer(shapes, mold_shape, title or "iMold"), suffix=suffix)


def write_step(path, shapes, mold_shape=None):
    """Write the STEP file at path atomically (see stage_step); returns path."""
    with atomic_write.StagedOutputs() as out:
        stage_step(out, path, shapes, mold_shape)
        out.commit()
    return path
