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

* A trace ribbon (``ribbons=True``) is the image under the forming map of the printed strip
  (the centre line offset by +-width/2 on the sheet, mitred joins, flat ends flush with the
  centre line's ends, as the Trace's wire ends): ONE face, a degree (1, 1) B-spline surface whose
  u runs along the ribbon (mm) and v across it; its poles are sheet points mapped onto the
  formed mesh, on straight rulings at every crossing of the strip with a mesh edge (the ruling
  lies on that edge) and every side vertex, bands and rows halved until the face lies within
  STEP_TOL / 2 of the formed mesh at every sample (3D distance from the face point to the
  mapped sheet point): STEP_TOL = 0.005 mm. A ribbon that would need more than
  MAX_POLES_PER_MM poles per mm (across a sharp crease) is a shell of planar pieces instead:
  the strip cut along every substrate mesh edge, each piece mapped with its triangle's weights
  (exact). ``ribbons=False`` gives the 3D wire: the centre line through its crossings with the
  mesh edges (the Trace's Shape). Name: "trace <name> (net <net>)" or "trace <name>".
* A pad "pad <ref>.<n>": one face, a degree (1, 1) B-spline grid over the pad (its (u, v) the
  sheet, so the pad outline is its trim curve), refined to the same tolerance; planar pieces
  past MAX_POLES.
* A body: the base polygon extruded along the normal, a solid "body <ref> <package>".

``stage_step(out, path, shapes, mold_shape=None)`` writes them through app.atomic_write (a
checked temporary renamed into place by ``out.commit()``; ``write_step`` does both): one
Part::Feature per shape, labelled with its name, inside an App::Part "formed circuit" (the mold,
when given, is a Part::Feature "mold" beside it) in a temporary hidden document (labelled
with the file's stem: the root product) that is closed afterwards; FreeCAD's Import.export (OCAF) turns the labels into STEP PRODUCT names.
Bad input (nothing to export, a trace or pad off the sheet, a width <= 0) raises ValueError
naming it; an unwritable target raises atomic_write.WriteError.

This module is longer than 600 lines because the exact planar-pieces path (cut and map, kept as
the fallback for creased ribbons and pads) lives beside the B-spline faces it backs up; both
could move to a module of their own (app/formed_faces.py) if it grows further.
"""

import math
import os

import numpy as np

from ImoldWorkbench.app import atomic_write
from ImoldWorkbench.app.freecad_env import ensure_freecad
from ImoldWorkbench.Solver.curves import substrate_index

FreeCAD = ensure_freecad()

MITER_LIMIT = 4.0          # offset corner at most this x width/2 from the centre line
STEP_TOL = 0.005           # mm: every ribbon and pad face stays this close to the formed mesh
MERGE = 1e-6               # mm: stations of a ribbon closer than this along it are one
MAX_REFINE = 30            # refinement rounds of a grid (each halves the cells too far off)
MAX_POLES = 20000          # a pad needing a finer grid is made of planar pieces instead
MAX_POLES_PER_MM = 200     # ... and so is a ribbon needing more poles per mm of its length
AREA_TOL = 1e-6            # relative: the planar pieces must cover their sheet triangles
WELD = 1e-7                # mm: pieces' corners closer than this on the sheet are one point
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


# ------------------------------------------------------------------------------ B-spline grids

def _map_points(fmap, pts2, what, extend=False):
    """Sheet points (..., 2) on the formed surface (..., 3). Off the sheet: ValueError, or with
    ``extend`` the affine map of a triangle at the nearest mesh vertex (grid corners outside a
    pad near the sheet's edge). ValueError for a point in an inverted (folded) triangle."""
    p = pts2.reshape(-1, 2)
    face, bary = fmap.locate_2d(p)
    for q in np.flatnonzero(face < 0):
        if not extend:
            raise ValueError("%s leaves the sheet near (%.3f, %.3f)" % (what, p[q, 0], p[q, 1]))
        v = int(np.argmin(np.sum((fmap.uv - p[q]) ** 2, axis=1)))
        f = int(np.flatnonzero(np.any(fmap.faces == v, axis=1))[0])
        a, b, c = fmap.uv[fmap.faces[f]]
        st = np.linalg.solve(np.column_stack([b - a, c - a]), p[q] - a)
        face[q], bary[q] = f, (1.0 - st.sum(), st[0], st[1])
    folded = np.flatnonzero(fmap.areas_2d()[face] <= 0.0)
    if len(folded):
        raise ValueError("%s lies where the forming map folds (near (%.3f, %.3f) on the sheet): "
                         "recompute or check the forming setup" % ((what,) + tuple(p[folded[0]])))
    out = np.einsum("kj,kjd->kd", bary, fmap.vertices[fmap.faces[face]])
    return out.reshape(pts2.shape[:-1] + (3,))


def _deviation(fmap, P2, P3, fa, fb):
    """(nu-1, nv-1): per cell of the grid P2 (nu,nv,2) with image P3 (nu,nv,3), the largest
    distance, over the sample fractions (fa, fb), between the bilinear patch of P3 (the face)
    and the formed surface at the same sheet point (the patch of P2, mapped)."""
    a = np.asarray(fa, dtype=float)[None, None, :, None]
    b = np.asarray(fb, dtype=float)[None, None, :, None]

    def patch(P):
        return ((1 - a) * (1 - b) * P[:-1, :-1, None] + a * (1 - b) * P[1:, :-1, None]
                + (1 - a) * b * P[:-1, 1:, None] + a * b * P[1:, 1:, None])
    x2, x3 = patch(P2), patch(P3)
    face, bary = fmap.locate_2d(x2.reshape(-1, 2))
    exact = np.full((len(face), 3), np.nan)
    ok = face >= 0
    exact[ok] = np.einsum("kj,kjd->kd", bary[ok], fmap.vertices[fmap.faces[face[ok]]])
    err = np.linalg.norm(x3 - exact.reshape(x3.shape), axis=-1)
    return np.nan_to_num(err, nan=0.0).max(axis=-1)


_Q = (0.25, 0.5, 0.75)
_ALONG_U, _ALONG_V = (_Q, (0.0,) * 3), ((0.0,) * 3, _Q)     # a cell's v = 0 / u = 0 edge
_INNER = tuple(np.array(np.meshgrid(_Q, _Q)).reshape(2, -1))
_CHECK = tuple(np.array(np.meshgrid(*[np.linspace(0.1, 0.9, 5)] * 2)).reshape(2, -1))


def _worst(fmap, P2, P3):
    """Cell deviations (each (nu-1, nv-1)) at the middle of its first row (the last row too)
    and of its first column (the last column too), 3 each, and at 3 x 3 inner points."""
    d_u = _deviation(fmap, P2, P3, *_ALONG_U)
    d_u[:, -1:] = np.maximum(d_u[:, -1:], _deviation(fmap, P2[:, :-3:-1], P3[:, :-3:-1],
                                                     *_ALONG_U))
    d_v = _deviation(fmap, P2, P3, *_ALONG_V)
    d_v[-1:] = np.maximum(d_v[-1:], _deviation(fmap, P2[:-3:-1], P3[:-3:-1], *_ALONG_V))
    return d_u, d_v, _deviation(fmap, P2, P3, *_INNER)


def _surface(P3, uk, vk, uperiodic=False):
    """Degree (1, 1) Part.BSplineSurface with the pole grid P3 (nu,nv,3) at knots uk, vk (u
    periodic: the last pole row repeats the first and is left out)."""
    import Part
    rows = P3[:-1] if uperiodic else P3
    poles = [[FreeCAD.Vector(*map(float, q)) for q in row] for row in rows]
    um = [1] * len(uk) if uperiodic else [2] + [1] * (len(uk) - 2) + [2]
    s = Part.BSplineSurface()
    s.buildFromPolesMultsKnots(poles, um, [2] + [1] * (len(vk) - 2) + [2],
                               [float(x) for x in uk], [float(x) for x in vk],
                               bool(uperiodic), False, 1, 1)
    return s


# ------------------------------------------------------------------------------ ribbons

def _stations(fmap, left, right, closed, what):
    """Stations (gL, gR) (n,), both non-decreasing (segment index + fraction along the left /
    right side), the ends of straight rulings: the strip's ends; every mesh edge crossing the
    whole strip (its ruling lies on the edge: between two of them with no mesh vertex inside
    the strip the band lies in one triangle); every vertex of either side and every other
    crossing of a side with a mesh edge, paired along the monotone line through the former.
    ValueError when a side crosses the sheet's boundary."""
    idx = substrate_index(fmap)
    k = len(left)
    nseg = k if closed else k - 1
    i = np.arange(nseg)
    hits = []
    for side in (left, right):
        seg, e, t, _u = idx.crossings(side[i], side[(i + 1) % k], np.zeros(nseg, dtype=bool))
        out = np.flatnonzero(idx.boundary_edge[e])
        if len(out):
            s = int(seg[out[0]])
            x = side[s] + float(t[out[0]]) * (side[(s + 1) % k] - side[s])
            raise ValueError("%s leaves the sheet near (%.3f, %.3f)" % (what, x[0], x[1]))
        hits.append((e, seg + t))
    (el, gl), (er, gr) = hits
    ul, cl = np.unique(el, return_counts=True)
    ur, cr = np.unique(er, return_counts=True)
    both = np.intersect1d(ul[cl == 1], ur[cr == 1])
    in_l, in_r = np.isin(el, both), np.isin(er, both)
    ks = np.r_[0.0, gl[in_l][np.argsort(el[in_l])], nseg]       # matched by edge id
    kr = np.r_[0.0, gr[in_r][np.argsort(er[in_r])], nseg]
    order = np.lexsort((kr, ks))
    ks, kr = ks[order], kr[order]
    ok = np.r_[True, np.diff(kr) >= 0]           # (always on a planar mesh; guards a fold)
    ks, kr = ks[ok], kr[ok]
    v = np.arange(1, nseg, dtype=float)
    only_l, only_r = np.r_[v, gl[~in_l]], np.r_[v, gr[~in_r]]
    gL = np.r_[ks, only_l, np.interp(only_r, kr, ks)]
    gR = np.r_[kr, np.interp(only_l, ks, kr), only_r]
    order = np.lexsort((gR, gL))
    return gL[order], gR[order]


def _ribbon_grid(fmap, left, right, closed, what, tol=STEP_TOL):
    """(P3 (n,r,3) poles, u knots (n,) mm along the centre line, v fractions (r,)) of the
    degree (1, 1) B-spline ribbon (rows from the right side, v = 0, to the left, v = 1;
    rulings at ``_stations``), bands and rows halved until every sample of the face lies
    within tol/2 of the formed surface; None when that needs more than MAX_POLES_PER_MM
    poles per mm (a ribbon across a crease: the planar pieces are smaller)."""
    k = len(left)
    nseg = k if closed else k - 1
    centre = 0.5 * (left + right)
    seglen = np.linalg.norm(centre[(np.arange(nseg) + 1) % k] - centre[:nseg], axis=1)
    cum = np.r_[0.0, np.cumsum(seglen)]
    gL, gR = _stations(fmap, left, right, closed, what)
    vf = np.array([0.0, 1.0])

    def at(g, side):
        s = np.minimum(np.floor(g).astype(np.int64), nseg - 1)
        t = g - s
        return side[s] + t[:, None] * (side[(s + 1) % k] - side[s]), cum[s] + t * seglen[s]
    for _round in range(MAX_REFINE):
        (L, uL), (R, uR) = at(gL, left), at(gR, right)
        u = 0.5 * (uL + uR)
        keep = np.r_[True, np.diff(u) > MERGE]          # stations closer than MERGE: one
        keep[-2:] = (keep[-2] and keep[-1], True)       # (the end station stays)
        gL, gR, L, R, u = gL[keep], gR[keep], L[keep], R[keep], u[keep]
        if np.any(np.diff(u) <= MERGE):                 # (not monotone: a folded pairing)
            return None
        if len(u) * len(vf) > MAX_POLES_PER_MM * max(cum[-1], 1.0):
            return None
        P2 = R[:, None, :] + vf[None, :, None] * (L - R)[:, None, :]
        P3 = _map_points(fmap, P2, what)
        d_u, d_v, d_in = _worst(fmap, P2, P3)
        if max(d_u.max(), d_v.max(), d_in.max()) <= 0.5 * tol:     # then check 5 x 5
            return (P3, u, vf) if _deviation(fmap, P2, P3, *_CHECK).max() <= tol else None
        if d_v.max() > 0.5 * tol:                       # rulings too far off: more rows
            vf = np.sort(np.r_[vf, 0.5 * (vf[:-1] + vf[1:])[(d_v > 0.5 * tol).any(axis=0)]])
            continue
        bad = (np.maximum(d_u, d_in) > 0.5 * tol).any(axis=1)
        gL = np.sort(np.r_[gL, 0.5 * (gL[:-1] + gL[1:])[bad]])
        gR = np.sort(np.r_[gR, 0.5 * (gR[:-1] + gR[1:])[bad]])
    return None


# ------------------------------------------------------------------------------ pads

def _pad_shell(fmap, polygon, what, tol=STEP_TOL):
    """A pad polygon (k,2) on the formed part: one face of a degree (1, 1) B-spline grid whose
    (u, v) is the sheet (in a frame along the pad's longest edge), cells halved until within
    tol/2 of the formed surface, trimmed by the polygon; planar pieces when the grid would
    need more than MAX_POLES poles (a pad over a crease)."""
    import Part
    tris = polygon_triangles(polygon, what)             # (checks the polygon)
    p = np.asarray(polygon, dtype=float)
    p = p[np.linalg.norm(p - np.roll(p, 1, axis=0), axis=1) > 1e-9]
    if np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1]) < 0:
        p = p[::-1]
    d = np.roll(p, -1, axis=0) - p
    e1 = d[int(np.argmax(np.linalg.norm(d, axis=1)))]
    e1 = e1 / np.linalg.norm(e1)
    e2 = np.array([-e1[1], e1[0]])
    puv = np.column_stack([(p - p[0]) @ e1, (p - p[0]) @ e2])
    _map_points(fmap, p, what)                           # the outline must be on the sheet
    idx = substrate_index(fmap)
    seg, e, _t, _u = idx.crossings(p, np.roll(p, -1, axis=0), np.zeros(len(p), dtype=bool))
    if idx.boundary_edge[e].any():
        x = p[seg[idx.boundary_edge[e]][0]]
        raise ValueError("%s leaves the sheet near (%.3f, %.3f)" % (what, x[0], x[1]))
    us, vs = (np.array([puv[:, c].min(), puv[:, c].max()]) for c in (0, 1))
    for _round in range(MAX_REFINE):
        P2 = p[0] + us[:, None, None] * e1 + vs[None, :, None] * e2
        P3 = _map_points(fmap, P2, what, extend=True)
        d_u, d_v, d_in = _worst(fmap, P2, P3)
        bad_u = (np.maximum(d_u, d_in) > 0.5 * tol).any(axis=1)
        bad_v = (np.maximum(d_v, d_in) > 0.5 * tol).any(axis=0)
        done = not (bad_u.any() or bad_v.any())
        if done and _deviation(fmap, P2, P3, *_CHECK).max() <= tol:
            break
        if done or _round == MAX_REFINE - 1 or \
                (len(us) + bad_u.sum()) * (len(vs) + bad_v.sum()) > MAX_POLES:
            p3, _p2, t = cut_and_map(fmap, _ccw(tris), what)
            return _shell(p3, t, what)
        us = np.sort(np.r_[us, 0.5 * (us[:-1] + us[1:])[bad_u]])
        vs = np.sort(np.r_[vs, 0.5 * (vs[:-1] + vs[1:])[bad_v]])
    surf = _surface(P3, us, vs)
    V2 = FreeCAD.Base.Vector2d
    edges = [Part.Geom2d.Line2dSegment(V2(*map(float, a)), V2(*map(float, b))).toShape(surf)
             for a, b in zip(puv, np.roll(puv, -1, axis=0))]
    face = Part.Face(surf, Part.Wire(edges))
    if not face.isValid():
        face.fix(1e-7, 1e-7, 1e-4)
    return Part.Shell([face])


# ------------------------------------------------------------------------------ Part shapes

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
        grid = _ribbon_grid(fmap, left, right, closed, what)
        if grid is None:
            p3, _p2, tris = cut_and_map(fmap, _strip_triangles(left, right, closed), what)
            return label, _shell(p3, tris, what)
        P3, u, vf = grid
        face = Part.Face(_surface(P3, u, vf * float(trace["width"]), uperiodic=closed))
        return label, Part.Shell([face])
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
    return label, _pad_shell(fmap, pad["polygon"], label)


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
