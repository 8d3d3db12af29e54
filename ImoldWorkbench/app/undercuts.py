"""Undercuts: faces of the formed surface a straight draw along d cannot reach (their outward
normal points down somewhere), with where and how much (lengths mm, areas mm^2).

Speed without changing the answers. The answer is defined on samples of each face's
tessellation (deflection 0.2 % of the model's diagonal): its vertices and its triangle centres
projected onto the surface. Tessellating and projecting every face cost seconds on real molds
(Surface.parameter on a B-spline is ~0.2 ms a point), so the work is split:

1. A cheap screen per face proves most faces clean without tessellating them: n.d is evaluated
   on a grid over the face's (u, v) box (slightly enlarged) and a bound on its curvature between
   grid nodes is subtracted. For planes, cylinders, cones, spheres and tori n(u, v) has the closed
   form cos v (cos u A + sin u B) + sin v C (A, B, C unit vectors taken from three normals), so
   the grid is numpy and |d2(n.d)/du2|, |d2(n.d)/dv2| <= 1 give a rigorous bound. Other surfaces
   (B-splines, surfaces of revolution, ...) are sampled per knot span with Surface.normal and the
   bound is estimated from the grid's second differences (doubled): empirical, not a proof.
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


def _screen_analytic(face, d):
    """Lower bound of n.d over the (enlarged) (u, v) box of an analytic face (rigorous)."""
    a, b, c = (float(x @ d) for x in _analytic_frame(face))
    u0, u1, v0, v1 = _grown(face)
    u = _grid(u0, u1, _GRID_STEP)
    hu = (u1 - u0) / (len(u) - 1)
    if isinstance(face.Surface, _ANALYTIC_U):
        g = np.cos(u) * a + np.sin(u) * b + c
        return float(g.min()) - hu * hu / 8.0
    v = _grid(v0, v1, _GRID_STEP)
    hv = (v1 - v0) / (len(v) - 1)
    cu, su = np.cos(u)[:, None], np.sin(u)[:, None]
    g = np.cos(v)[None, :] * (cu * a + su * b) + np.sin(v)[None, :] * c
    # Piecewise-bilinear interpolation error <= (hu^2 max|g_uu| + hv^2 max|g_vv|) / 8, and
    # both second derivatives of a unit normal's component are at most 1 here.
    return float(g.min()) - (hu * hu + hv * hv) / 8.0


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


def _screen_sampled(face, d):
    """Estimated lower bound of n.d over the (enlarged) (u, v) box of any face, or None when
    the surface cannot be evaluated there (then the face is sampled in full)."""
    surf, s = face.Surface, _sign(face)
    u0, u1, v0, v1 = _grown(face)
    # Stay inside a bounded surface's domain (B-spline patches end at their knots).
    su0, su1, sv0, sv1 = surf.bounds()
    if not surf.isUPeriodic():
        u0, u1 = max(u0, su0), min(u1, su1)
    if not surf.isVPeriodic():
        v0, v1 = max(v0, sv0), min(v1, sv1)
    ku, kv = _knots(surf)
    u, v = _span_nodes(ku, u0, u1), _span_nodes(kv, v0, v1)
    g = np.empty((len(u), len(v)))
    dx, dy, dz = (float(x) for x in d)
    try:
        for i, uu in enumerate(u.tolist()):
            for j, vv in enumerate(v.tolist()):
                nv = surf.normal(uu, vv)
                g[i, j] = s * (nv.x * dx + nv.y * dy + nv.z * dz)
    except Exception:   # outside the surface's domain or a singular point
        return None
    margin = _EMPIRICAL_FLOOR
    # Second differences per unit parameter squared, doubled, as the curvature bound.
    for axis, t in ((0, u), (1, v)):
        if len(t) < 3:
            continue
        h = np.diff(t)
        dg = np.diff(g, axis=axis) / (h[:, None] if axis == 0 else h[None, :])
        hm = 0.5 * (h[:-1] + h[1:])
        d2 = np.diff(dg, axis=axis) / (hm[:, None] if axis == 0 else hm[None, :])
        margin += 2.0 * float(np.abs(d2).max()) * float(h.max()) ** 2 / 8.0
    return float(g.min()) - margin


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
    if isinstance(surf, _ANALYTIC_UV + _ANALYTIC_U):
        return _screen_analytic(face, d) >= limit
    bound = _screen_sampled(face, d)
    return bound is not None and bound >= limit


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
    for i in reach:
        f = shape.Faces[i]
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
