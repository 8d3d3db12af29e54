"""Undercuts: faces of the formed surface a straight draw along d cannot reach (their outward
normal points down somewhere), with where and how much (lengths mm, areas mm^2).

Speed without changing the answers. The answer is defined on samples of each face's
tessellation (deflection 0.2 % of the model's diagonal): its vertices and its triangle centres
projected onto the surface. Tessellating and projecting every face cost seconds on real molds
(Surface.parameter on a B-spline is ~0.2 ms a point), so the work is split:

1. A cheap screen per face proves most faces clean without tessellating them: n.d is evaluated
   on a grid over the face's (u, v) box (slightly enlarged) and, per grid cell, a bound on how
   far n.d can dip below the cell's lowest corner is subtracted. For planes, cylinders, cones,
   spheres and tori n(u, v) has the closed form cos v (cos u A + sin u B) + sin v C (A, B, C
   unit vectors taken from three normals), so the grid is numpy and |d2(n.d)/du2|,
   |d2(n.d)/dv2| <= 1 give a rigorous bound. Other surfaces (B-splines, surfaces of
   revolution, ...) are sampled per knot span with Surface.normal and the bound is estimated
   from the grid's second differences near each cell (doubled): empirical, not a proof.
   Cells the grid cannot clear are split 4 x 4 (up to three times) and evaluated again; where
   that fails, only cells meeting the face's own domain (traced from its edges' pcurves in
   (u, v)) count, since an untrimmed surface may face down where the face does not reach.
2. Faces the screen cannot clear go through the original sampling, with the same samples and
   the same comparisons; only the normal evaluation is faster where that is exact: on analytic
   surfaces the normal at a point's projection is the normal field at the point itself (closest
   point along the normal), evaluated in numpy; elsewhere Surface.parameter + Face.normalAt as
   before.
"""

import math

import numpy as np
from scipy.spatial import cKDTree

import FreeCAD
import Part

from ImoldWorkbench.app.mold_analysis import (arr, check_base_index, check_solid,
                                              find_base_face, interior_point, is_planar,
                                              mid_normal, model_size, reachable_faces,
                                              unit_vector)


# Default angle below horizontal a face may tilt before it is an undercut (draft noise, STEP).
DEFAULT_UNDERCUT_TOL_DEG = 0.5

# Screen grid: node spacing (rad for the analytic surfaces, whose parameters are angles or have
# a normal independent of them) and the enlargement of the (u, v) box, as a fraction of its
# span, covering centre projections that land just outside the face's own box.
_GRID_STEP = 0.05
_BOX_GROW = 0.02
# Screen grid for other surfaces: nodes per knot span and per direction, and a floor on the
# margin for the empirical bound.
_SPAN_NODES = 6
_MAX_NODES = 64
_EMPIRICAL_FLOOR = 1e-3
# Cells a grid cannot clear are split _REFINE x _REFINE, at most _REFINE_DEPTH times, within
# _REFINE_BUDGET normal evaluations per face.
_REFINE = 4
_REFINE_DEPTH = 3
_REFINE_BUDGET = 4000

_ANALYTIC_UV = (Part.Sphere, Part.Toroid)       # n depends on u and v
_ANALYTIC_U = (Part.Cylinder, Part.Cone)        # n depends on u only


def _sign(face):
    """+1 or -1: Face.normalAt = sign * Surface.normal (the face's orientation flag)."""
    return -1.0 if face.Orientation == "Reversed" else 1.0


def _grid(lo, hi, step, nmin=2, nmax=400):
    """Nodes from lo to hi (both included) at most ``step`` apart."""
    n = int(min(nmax, max(nmin, math.ceil((hi - lo) / step) + 1)))
    return np.linspace(lo, hi, n)


def _grown(face):
    u0, u1, v0, v1 = face.ParameterRange
    du, dv = (u1 - u0) * _BOX_GROW, (v1 - v0) * _BOX_GROW
    return u0 - du, u1 + du, v0 - dv, v1 + dv


def _analytic_frame(face):
    """(A, B, C) with Face.normalAt(u, v) = cos v (cos u A + sin u B) + sin v C (sphere,
    torus) or cos u A + sin u B + C (cylinder, cone), from three surface normals."""
    surf, s = face.Surface, _sign(face)

    def n(u, v):
        return s * arr(surf.normal(u, v))

    if isinstance(surf, _ANALYTIC_UV):
        a, b = n(0.0, 0.0), n(0.5 * math.pi, 0.0)
        q = 0.25 * math.pi       # not the pole: a sphere has no normal there
        c = (n(0.0, q) - math.cos(q) * a) / math.sin(q)
        return a, b, c
    n0, npi = n(0.0, 0.0), n(math.pi, 0.0)
    c = 0.5 * (n0 + npi)
    return 0.5 * (n0 - npi), n(0.5 * math.pi, 0.0) - c, c


def _screen_analytic_u(face, d):
    """Lower bound of n.d over the (enlarged) u range of a cylinder or cone face (rigorous;
    n.d does not depend on v there)."""
    a, b, c = (float(x @ d) for x in _analytic_frame(face))
    u0, u1, _, _ = _grown(face)
    u = _grid(u0, u1, _GRID_STEP)
    hu = (u1 - u0) / (len(u) - 1)
    g = np.cos(u) * a + np.sin(u) * b + c
    return float(g.min()) - hu * hu / 8.0


class _AnalyticField:
    """n.d of a sphere or torus face in closed form, evaluated on (u, v) grids in numpy; its
    dip (how far n.d can fall below a grid cell's lowest corner) is rigorous."""

    def __init__(self, face, d):
        self.a, self.b, self.c = (float(x @ d) for x in _analytic_frame(face))

    def nodes(self, face):
        u0, u1, v0, v1 = _grown(face)
        return _grid(u0, u1, _GRID_STEP), _grid(v0, v1, _GRID_STEP)

    def values(self, u, v):
        cu, su = np.cos(u)[:, None], np.sin(u)[:, None]
        return np.cos(v)[None, :] * (cu * self.a + su * self.b) + np.sin(v)[None, :] * self.c

    @staticmethod
    def dip(u, v, g):
        # Piecewise-bilinear interpolation error <= (hu^2 max|g_uu| + hv^2 max|g_vv|) / 8,
        # and both second derivatives of a unit normal's component are at most 1 here.
        return (np.diff(u)[:, None] ** 2 + np.diff(v)[None, :] ** 2) / 8.0

    @staticmethod
    def sub_dip(hu, hv, g):
        """dip for a uniform sub-grid of steps hu, hv: one number for all its cells."""
        return (hu * hu + hv * hv) / 8.0


class _SampledField:
    """n.d of any face from Surface.normal, one call per grid node; its dip is estimated from
    the grid's second differences (doubled) near each cell: empirical, not a proof."""

    def __init__(self, face, d):
        self.surf, self.s = face.Surface, _sign(face)
        self.dx, self.dy, self.dz = (float(x) for x in d)

    def nodes(self, face):
        """_SPAN_NODES per knot span over the enlarged (u, v) box, inside a bounded surface's
        domain (B-spline patches end at their knots); None if that leaves no area."""
        surf = self.surf
        u0, u1, v0, v1 = _grown(face)
        su0, su1, sv0, sv1 = surf.bounds()
        if not surf.isUPeriodic():
            u0, u1 = max(u0, su0), min(u1, su1)
        if not surf.isVPeriodic():
            v0, v1 = max(v0, sv0), min(v1, sv1)
        if not (u1 > u0 and v1 > v0):
            return None
        ku, kv = _knots(surf)
        return _span_nodes(ku, u0, u1), _span_nodes(kv, v0, v1)

    def values(self, u, v):
        """n.d (#U by #V); None when the surface has no normal at a node (a singular point
        or outside its domain)."""
        g = np.empty((len(u), len(v)))
        normal, s, dx, dy, dz = self.surf.normal, self.s, self.dx, self.dy, self.dz
        vs = v.tolist()
        try:
            for i, uu in enumerate(u.tolist()):
                row = g[i]
                for j, vv in enumerate(vs):
                    nv = normal(uu, vv)
                    row[j] = s * (nv.x * dx + nv.y * dy + nv.z * dz)
        except Exception:
            return None
        return g

    @staticmethod
    def dip(u, v, g):
        dip = np.full((len(u) - 1, len(v) - 1), _EMPIRICAL_FLOOR)
        for axis, t in ((0, u), (1, v)):
            if len(t) < 3:
                continue
            h = np.diff(t)
            hh = h[:, None] if axis == 0 else h[None, :]
            dg = np.diff(g, axis=axis) / hh
            hm = 0.5 * (h[:-1] + h[1:])
            dd = np.abs(np.diff(dg, axis=axis) / (hm[:, None] if axis == 0 else hm[None, :]))
            a2 = np.zeros_like(g)           # |second difference| per node, 0 on the border
            if axis == 0:
                a2[1:-1, :] = dd
            else:
                a2[:, 1:-1] = dd
            dip += 2.0 * _grow_max(_corner_max(a2)) * hh ** 2 / 8.0
        return dip

    @staticmethod
    def sub_dip(hu, hv, g):
        """dip for a uniform sub-grid of steps hu, hv (one number for all its cells, from its
        largest second differences): fewer small numpy calls than dip."""
        dip = _EMPIRICAL_FLOOR
        if g.shape[0] >= 3:
            dip += 0.25 * float(np.abs(g[2:] - 2.0 * g[1:-1] + g[:-2]).max())
        if g.shape[1] >= 3:
            dip += 0.25 * float(np.abs(g[:, 2:] - 2.0 * g[:, 1:-1] + g[:, :-2]).max())
        # 2 max|g''| h^2 / 8 with g'' ~ (second difference) / h^2.
        return dip


def _span_nodes(knots, lo, hi):
    """Parameter nodes over [lo, hi]: every knot inside plus _SPAN_NODES per span, capped."""
    ks = [lo] + [k for k in knots if lo < k < hi] + [hi]
    per = max(2, min(_SPAN_NODES, _MAX_NODES // max(1, len(ks) - 1)))
    pts = np.concatenate([np.linspace(ks[i], ks[i + 1], per, endpoint=False)
                          for i in range(len(ks) - 1)] + [np.array([hi])])
    return np.unique(pts)


def _knots(surf):
    """(u knots, v knots) of a surface where known (B-spline, or a swept B-spline curve)."""
    try:
        if isinstance(surf, Part.BSplineSurface):
            return list(surf.getUKnots()), list(surf.getVKnots())
        curve = getattr(surf, "BasisCurve", None)
        if isinstance(curve, Part.BSplineCurve):
            if isinstance(surf, Part.SurfaceOfRevolution):
                return [], list(curve.getKnots())
            return list(curve.getKnots()), []
    except Exception:   # an exotic surface: plain grid
        pass
    return [], []


def _corner_max(a):
    """Per cell (#U-1 by #V-1) the largest of a node array's (#U by #V) four corner values."""
    return np.maximum(np.maximum(a[:-1, :-1], a[1:, :-1]), np.maximum(a[:-1, 1:], a[1:, 1:]))


def _grow_max(a):
    """Each cell's value replaced by the largest over it and its eight neighbours."""
    out = a.copy()
    out[1:, :] = np.maximum(out[1:, :], a[:-1, :])
    out[:-1, :] = np.maximum(out[:-1, :], a[1:, :])
    grown = out.copy()
    grown[:, 1:] = np.maximum(grown[:, 1:], out[:, :-1])
    grown[:, :-1] = np.maximum(grown[:, :-1], out[:, 1:])
    return grown


def _cell_bounds(field, u, v, g):
    """Per cell (#U-1 by #V-1) a lower bound of n.d: its lowest corner less its dip."""
    return -_corner_max(-g) - field.dip(u, v, g)


def _refine(field, u, v, bad, limit, budget):
    """True when every cell flagged in ``bad`` (#U-1 by #V-1 bool) is cleared by splitting it
    into _REFINE x _REFINE sub-cells (recursively, at most _REFINE_DEPTH levels and ``budget``
    node evaluations in all); False as soon as a node faces down or the budget runs out."""
    stack = [(float(u[i]), float(u[i + 1]), float(v[j]), float(v[j + 1]), 1)
             for i, j in zip(*np.nonzero(bad))]
    while stack:
        ua, ub, va, vb, depth = stack.pop()
        su, sv = np.linspace(ua, ub, _REFINE + 1), np.linspace(va, vb, _REFINE + 1)
        budget -= len(su) * len(sv)
        if budget < 0:
            return False
        g = field.values(su, sv)
        if g is None or float(g.min()) < limit:
            return False
        low = -_corner_max(-g) - field.sub_dip((ub - ua) / _REFINE, (vb - va) / _REFINE, g)
        for i, j in zip(*np.nonzero(low < limit)):
            if depth >= _REFINE_DEPTH:
                return False
            stack.append((float(su[i]), float(su[i + 1]), float(sv[j]), float(sv[j + 1]),
                          depth + 1))
    return True


def _dilate(m):
    """A boolean grid grown by one in each direction, diagonals included."""
    out = m.copy()
    out[1:, :] |= m[:-1, :]
    out[:-1, :] |= m[1:, :]
    grown = out.copy()
    grown[:, 1:] |= out[:, :-1]
    grown[:, :-1] |= out[:, 1:]
    return grown


def _pcurve_points(value, ts):
    """(u, v) points (#T by 2) of a pcurve's ``value`` at parameters ts (#T,)."""
    pts = np.empty((len(ts), 2))
    for k, t in enumerate(ts.tolist()):
        p = value(t)
        pts[k] = p.x, p.y
    return pts


def _uv_boundary(face, hu, hv):
    """The face's boundary in its surface's (u, v) plane: #S by 2 by 2 segments from its
    edges' pcurves, each segment shorter than (hu, hv) along u and v, the loops closed exactly
    (endpoints of adjacent pcurves snapped together); None when a pcurve is missing or the
    loops do not close within a tenth of a grid cell."""
    lines = []
    for e in face.Edges:
        es = [e]
        try:
            if e.isSeam(face):       # Face.Edges lists a seam once: take its other pcurve too
                es.append(e.reversed())
        except Exception:
            pass
        for x in es:
            try:
                c, t0, t1 = face.curveOnSurface(x)
                value = c.value
                pts = _pcurve_points(value, np.linspace(t0, t1, 17))
            except Exception:       # no pcurve: no boundary in (u, v)
                return None
            step = np.abs(np.diff(pts, axis=0)).max(axis=0)
            k = int(math.ceil(max(step[0] / hu, step[1] / hv) * 2.0))
            if k > 1:
                ts = np.linspace(t0, t1, min(16 * k + 1, 4097))
                pts = _pcurve_points(value, ts)
            lines.append(pts)
    if not lines:
        return None
    # Snap the ends: every end must meet another end (or its own other end, a closed pcurve).
    ends = np.array([ln[j] for ln in lines for j in (0, -1)])
    tol = 0.1 * min(hu, hv)
    diff = np.abs(ends[:, None, :] - ends[None, :, :]).max(axis=2)
    np.fill_diagonal(diff, np.inf)
    close = diff <= tol
    if not close.any(axis=1).all():
        return None
    for i in range(len(ends)):
        ends[i] = ends[close[i] | (np.arange(len(ends)) == i)].mean(axis=0)
    for k, ln in enumerate(lines):
        ln[0], ln[-1] = ends[2 * k], ends[2 * k + 1]
    return np.concatenate([np.stack([ln[:-1], ln[1:]], axis=1) for ln in lines])


def _inside(u, v, seg):
    """Grid nodes (#U by #V bool) inside the closed polygon ``seg`` (#S by 2 by 2), even-odd
    rule with rays along +u (half-open in v, so shared ends count once)."""
    a, b = seg[:, 0], seg[:, 1]
    vv = v[:, None]
    cross = (a[None, :, 1] > vv) != (b[None, :, 1] > vv)                  # #V by #S
    with np.errstate(invalid="ignore", divide="ignore"):
        x = a[None, :, 0] + (vv - a[None, :, 1]) * ((b[:, 0] - a[:, 0]) / (b[:, 1] - a[:, 1]))
    base, top = float(u[0]) - 1.0, float(u[-1]) + 0.5
    width = top - base + 1.0
    rows = np.arange(len(v), dtype=float)[:, None] * width
    # One sorted array for all rows: row j's crossings live in [j*width, (j+1)*width).
    key = np.where(cross, np.clip(x, base, top), base) - base + rows
    flat = np.sort(key.ravel())
    q = (u[None, :] - base) + rows                                       # #V by #U
    le = np.searchsorted(flat, q.ravel(), side="right").reshape(q.shape)
    le -= (np.arange(len(v)) * seg.shape[0])[:, None]
    return ((seg.shape[0] - le) % 2 == 1).T


def _trimmed_cells(face, u, v):
    """Cells (#U-1 by #V-1 bool) of the grid u, v that meet the face's own (trimmed) domain,
    grown by one cell (centre projections land just outside it), or None when the face's
    boundary cannot be traced in (u, v) or leaves the grid."""
    hu, hv = float(np.diff(u).min()), float(np.diff(v).min())
    if not (hu > 0 and hv > 0):
        return None
    seg = _uv_boundary(face, hu, hv)
    if seg is None:
        return None
    p = seg.reshape(-1, 2)
    if (p[:, 0].min() < u[0] or p[:, 0].max() > u[-1] or p[:, 1].min() < v[0] or
            p[:, 1].max() > v[-1]):
        return None
    cells = np.zeros((len(u) - 1, len(v) - 1), dtype=bool)
    # Cells holding a boundary point (segments are shorter than a cell: with the growth
    # below this covers every cell a boundary segment crosses) ...
    i = np.clip(np.searchsorted(u, p[:, 0], side="right") - 1, 0, len(u) - 2)
    j = np.clip(np.searchsorted(v, p[:, 1], side="right") - 1, 0, len(v) - 2)
    cells[i, j] = True
    # ... and cells with a corner inside the face.
    ins = _inside(u, v, seg)
    cells |= ins[:-1, :-1] | ins[1:, :-1] | ins[:-1, 1:] | ins[1:, 1:]
    return _dilate(cells)


def _point_normals(face, P):
    """Outward unit normals (#P by 3) at the projections of points P (#P by 3, mm) onto an
    analytic face's surface, in numpy; None for other surfaces. The normal at the closest point
    is the surface's normal field at P itself (radial direction from the axis, centre or tube
    circle), so no projection is needed; the sign comes from Face.normalAt at one vertex."""
    surf = face.Surface
    if isinstance(surf, Part.Sphere):
        n = P - arr(surf.Center)
    elif isinstance(surf, (Part.Cylinder, Part.Cone, Part.Toroid)):
        a = arr(surf.Axis)
        c = arr(surf.Apex) if isinstance(surf, Part.Cone) else arr(surf.Center)
        w = P - c
        t = w @ a
        r = w - t[:, None] * a
        rn = np.linalg.norm(r, axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            er = r / rn[:, None]
        if isinstance(surf, Part.Cylinder):
            n = er
        elif isinstance(surf, Part.Toroid):
            n = P - (c + float(surf.MajorRadius) * er)
        else:
            # Normal of the generator line in the meridian half-plane: the radius grows along
            # +a at rate tan(SemiAngle) (OCCT's cone), so n ~ cos(al) e_r - sin(al) a.
            al = float(surf.SemiAngle)
            n = math.cos(al) * er - math.sin(al) * a
    else:
        return None
    with np.errstate(invalid="ignore", divide="ignore"):
        n = n / np.linalg.norm(n, axis=1)[:, None]
    # Orientation: compare with the face's own normal at a few samples (projection is cheap
    # on analytic surfaces); the first well-defined one decides.
    for k in range(0, len(P), max(1, len(P) // 8)):
        try:
            u, v = surf.parameter(FreeCAD.Vector(*P[k]))
            ref = arr(face.normalAt(u, v))
        except Exception:   # a pole
            continue
        dot = float(ref @ n[k])
        if np.isfinite(dot) and abs(dot) > 0.5:
            return n if dot > 0 else -n
    return None


def _projected_normals(face, samples):
    """Outward unit normals at the projections of ``samples`` (#S by 3, mm), NaN where the
    surface has no normal (a pole): the original per-point path for general surfaces."""
    surf = face.Surface
    out = np.full((len(samples), 3), np.nan)
    for k, p in enumerate(samples.tolist()):
        try:
            u, v = surf.parameter(FreeCAD.Vector(*p))
            nv = face.normalAt(u, v)
            out[k] = (nv.x, nv.y, nv.z)
        except Exception:  # degenerate point (a pole): no normal there
            pass
    return out


def _sample_face(f, i, d, limit, size, mesh=None):
    """The original sampling of one face: the undercut dict, or None when no sample is below.
    ``mesh`` (points, triangles) reuses a tessellation already made: Face.tessellate called
    again with the same deflection may refine the stored mesh and so change the samples."""
    pts, tris = mesh if mesh is not None else f.tessellate(size * 2e-3)
    if not tris:
        return None
    P = np.array([(p.x, p.y, p.z) for p in pts], dtype=float)
    T = np.asarray(tris, dtype=np.int64)
    samples = np.vstack([P, P[T].mean(axis=1)])
    normals = _point_normals(f, samples)
    if normals is None:
        normals = _projected_normals(f, samples)
    dots = normals @ d
    with np.errstate(invalid="ignore"):
        below = dots < limit
    if not np.any(below):
        return None
    k = int(np.nanargmin(dots))
    tri_dot = dots[len(P):]
    tri_area = 0.5 * np.linalg.norm(np.cross(P[T[:, 1]] - P[T[:, 0]], P[T[:, 2]] - P[T[:, 0]]),
                                    axis=1)
    with np.errstate(invalid="ignore"):
        down = float(tri_area[tri_dot < limit].sum())
    # Scale the tessellated area to the exact face area.
    total = float(tri_area.sum())
    if total > 0:
        down *= f.Area / total
    return {"face": i, "point": tuple(float(x) for x in samples[k]),
            "normal_dot": float(dots[k]), "area_mm2": down, "face_area_mm2": float(f.Area)}


def screen_face(face, d, limit):
    """True when ``face`` provably (analytic) or very likely (other surfaces) has n.d >= limit
    everywhere, so it needs no sampling; d unit (3,)."""
    surf = face.Surface
    if isinstance(surf, (Part.Cylinder, Part.Cone)) and abs(arr(surf.Axis) @ d) > 1.0 - 1e-12:
        # Axis along d: n.d is the same everywhere on the face (0 on a cylinder).
        return float(mid_normal(face) @ d) >= limit
    if isinstance(surf, Part.SurfaceOfExtrusion) and abs(arr(surf.Direction) @ d) > 1.0 - 1e-12:
        return limit <= 0.0     # walls extruded along d (embossed text): n.d = 0 everywhere
    if isinstance(surf, _ANALYTIC_U):
        return _screen_analytic_u(face, d) >= limit
    field = (_AnalyticField if isinstance(surf, _ANALYTIC_UV) else _SampledField)(face, d)
    grid = field.nodes(face)
    if grid is None:
        return False
    u, v = grid
    g = field.values(u, v)
    if g is None:
        return False
    bad = _cell_bounds(field, u, v, g) < limit
    if not bad.any():
        return True         # clean over the whole (u, v) box
    # Cells in doubt are split until they are cleared (or a node faces down) ...
    if _refine(field, u, v, bad, limit, _REFINE_BUDGET):
        return True
    # ... and where that fails, only the cells the face's own domain meets count: the
    # untrimmed surface may face down where the face does not reach (a fillet's extension).
    cells = _trimmed_cells(face, u, v)
    if cells is None or not (bad & ~cells).any():
        return False
    return _refine(field, u, v, bad & cells, limit, _REFINE_BUDGET)


def _screen_vertices(face, d, limit, size, mesh):
    """Second screen on the face's own tessellation (the samples the answer uses): n.d at the
    vertices from their (u, v) nodes (boundary nodes whose (u, v) does not reproduce the point,
    within 1e-6 of the model size, are projected as before) and at each triangle's mean (u, v)
    less a quarter of the triangle's spread of vertex values plus 1e-3 (the centre's projection
    lies near its mean (u, v)). True when all of it is >= limit: empirical, like the first
    screen for non-analytic surfaces. ``mesh``: (points, triangles) of face.tessellate."""
    pts, tris = mesh
    if not tris:
        return True      # the sampling would find nothing either
    uv = face.getUVNodes()
    surf, s = face.Surface, _sign(face)
    dvec = FreeCAD.Vector(*(float(x) for x in d))

    def dot_at(u, v):
        return s * surf.normal(u, v).dot(dvec)

    try:
        Q = np.array([tuple(surf.value(u, v)) for u, v in uv], dtype=float)
        P = np.array([(p.x, p.y, p.z) for p in pts], dtype=float)
        dist, idx = cKDTree(Q).query(P)
        UV = np.asarray(uv, dtype=float)[idx]
        for j in np.nonzero(dist > 1e-6 * size + 1e-7)[0].tolist():
            UV[j] = surf.parameter(FreeCAD.Vector(*P[j]))
        g = np.array([dot_at(u, v) for u, v in UV.tolist()])
        if g.min() < limit:
            return False
        T = np.asarray(tris, dtype=np.int64)
        tuv = UV[T]                                     # #T by 3 by 2
        u0, u1, v0, v1 = face.ParameterRange
        ext = tuv.max(axis=1) - tuv.min(axis=1)
        if np.any(ext[:, 0] > 0.5 * (u1 - u0)) or np.any(ext[:, 1] > 0.5 * (v1 - v0)):
            return False                                # a triangle across a periodic seam
        G = g[T]
        margin = 1e-3 + 0.25 * (G.max(axis=1) - G.min(axis=1))
        gc = np.array([dot_at(u, v) for u, v in tuv.mean(axis=1).tolist()])
    except Exception:   # a singular node or a failed projection: sample the face in full
        return False
    return bool((gc - margin).min() >= limit)


def detect_undercuts(shape, draw_direction=(0, 0, 1), base_face_index=None,
                     tol_deg=DEFAULT_UNDERCUT_TOL_DEG):
    """Faces of the formed surface a straight draw along d cannot reach.

    A face is an undercut when its outward normal points down (n.d < -sin(tol_deg)) anywhere:
    the normal is sampled at the vertices and triangle centres of the face's tessellation.
    Vertical walls (n.d = 0) are fine. Returns a list of dicts, one per face:
    {"face": i (index into shape.Faces), "point": (x, y, z) mm where n.d is lowest,
     "normal_dot": lowest n.d, "area_mm2": area of the down-facing part (from the
     tessellation, scaled to the exact face area), "face_area_mm2": the whole face}.
    Faces a cheap screen clears (module docstring) are not tessellated.
    """
    d = unit_vector(draw_direction)
    check_solid(shape)
    if base_face_index is None:
        base_face_index = find_base_face(shape, d)
    base_index, level = check_base_index(shape, base_face_index, d)
    size = model_size(shape)
    reach, _ = reachable_faces(shape, d, base_index, level, 1e-6 * size + 1e-7)
    limit = -math.sin(math.radians(float(tol_deg)))
    out = []
    faces = shape.Faces     # each access builds every face's wrapper again
    for i in reach:
        f = faces[i]
        if is_planar(f):
            dot = float(mid_normal(f) @ d)
            if dot < limit:
                out.append({"face": i,
                            "point": tuple(float(x) for x in interior_point(f, size * 1e-2)),
                            "normal_dot": dot, "area_mm2": float(f.Area),
                            "face_area_mm2": float(f.Area)})
            continue
        if screen_face(f, d, limit):
            continue
        mesh = None
        if not isinstance(f.Surface, _ANALYTIC_UV + _ANALYTIC_U):
            mesh = f.tessellate(size * 2e-3)
            if _screen_vertices(f, d, limit, size, mesh):
                continue
        u = _sample_face(f, i, d, limit, size, mesh)
        if u is not None:
            out.append(u)
    return out
