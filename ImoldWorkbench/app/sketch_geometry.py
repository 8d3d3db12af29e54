"""Sketch and wire geometry for traces: chaining sketch edges into one polyline, sampling arcs and
splines, the substrate plane's placement (selection names -> geometry indices: sketch_edge_names).

Substrate coordinates are (u, v) mm in the plane of SubstrateMesh (its Placement maps local
(u, v, 0) to the world). No document objects are created here.
"""

import math

import numpy as np

from ImoldWorkbench.app.freecad_env import ensure_freecad

FreeCAD = ensure_freecad()

PLANE_TOL = 1e-6            # mm: sketch points must lie this close to the substrate plane
CHAIN_TOL = 1e-6            # mm: edge ends closer than this are connected


def substrate_placement(setup):
    """Placement of the substrate plane (SubstrateMesh.Placement): local (u, v, 0) -> world."""
    sub = setup.SubstrateMesh
    if sub is None:
        raise ValueError("forming setup '%s' has no SubstrateMesh: recompute it" % setup.Label)
    return sub.Placement


def global_placement(obj):
    try:
        return obj.getGlobalPlacement()
    except Exception:
        return obj.Placement


def simplify_loop(p, tol=1e-6):
    """Drop the collinear vertices of a closed polygon p (k,2)."""
    keep = []
    k = len(p)
    for i in range(k):
        a, b, c = p[i - 1], p[i], p[(i + 1) % k]
        u, v = b - a, c - b
        cr = u[0] * v[1] - u[1] * v[0]
        if abs(cr) > tol * np.linalg.norm(u) * np.linalg.norm(v) or np.dot(u, v) < 0:
            keep.append(i)
    return p[keep] if len(keep) >= 3 else p


def sketch_edges(sketch, indices):
    """[(index, Part.Edge in sketch coordinates)] for the given 0-based geometry indices (None =
    all non-construction edges). Messages name edges as sketch edit mode does (Edge<index+1>)."""
    geo = sketch.Geometry
    if indices is None or len(indices) == 0:
        indices = [i for i in range(len(geo)) if not sketch.getConstruction(i)]
        if not indices:
            raise ValueError("sketch '%s' has no (non-construction) edges to make a trace from"
                             % sketch.Label)
    out = []
    for i in indices:
        if isinstance(i, bool) or int(i) != i or not 0 <= int(i) < len(geo):
            raise ValueError("sketch '%s' has no edge %r (geometry index; Edge%s in sketch edit "
                             "mode, which shows Edge1..Edge%d)"
                             % (sketch.Label, i, int(i) + 1 if not isinstance(i, bool) and
                                int(i) == i else "?", len(geo)))
        g = geo[int(i)]
        if not hasattr(g, "toShape") or type(g).__name__ == "Point":
            raise ValueError("sketch '%s' Edge%d (as numbered in sketch edit mode) is a %s, not "
                             "an edge" % (sketch.Label, int(i) + 1, type(g).__name__))
        e = g.toShape()
        if e.Length <= 1e-9:
            raise ValueError("sketch '%s' Edge%d (as numbered in sketch edit mode) has zero "
                             "length" % (sketch.Label, int(i) + 1))
        out.append((int(i), e))
    return out


def geometry_names(indices, names=None):
    """Sketch geometry indices as the user sees them: ``names`` (index -> text, e.g. the
    3D view's Edge4 outside edit mode), else Sketcher's edit-mode names (Edge<index + 1>)."""
    if names is not None:
        return ", ".join(names.get(int(i), "Edge%d" % (int(i) + 1)) for i in indices)
    return ", ".join("Edge%d" % (int(i) + 1) for i in indices) + " (as numbered in sketch edit mode)"


def chain_edges(edges, tol=CHAIN_TOL, names=None):
    """Order and orient edges [(index, edge)] into one chain (``names``: see geometry_names).

    Returns (chain [(index, edge, reversed)], closed). Raises ValueError naming edges that
    branch or do not connect. Endpoints are matched within ``tol`` mm (KD-tree, so wires of
    thousands of edges chain quickly).
    """
    from scipy.spatial import cKDTree
    info = list(edges)
    n = len(info)
    P = np.empty((2 * n, 3))
    for k, (_i, e) in enumerate(info):
        a, b = e.Vertexes[0].Point, e.Vertexes[-1].Point
        P[2 * k] = (a.x, a.y, a.z)
        P[2 * k + 1] = (b.x, b.y, b.z)
    if n == 1 and np.linalg.norm(P[0] - P[1]) <= tol:
        return [(info[0][0], info[0][1], False)], True
    near = cKDTree(P).query_ball_point(P, tol)
    deg = np.array([len(x) - 1 for x in near])          # other endpoints at the same place
    if np.any(deg > 1):
        j = int(np.flatnonzero(deg > 1)[0])
        raise ValueError("trace edges branch at (%.4f, %.4f): a trace must be one chain"
                         % (P[j, 0], P[j, 1]))
    free_ends = np.flatnonzero(deg == 0)
    s0 = int(free_ends[0]) if len(free_ends) else 0      # open chain: start at a loose end
    used = np.zeros(n, dtype=bool)
    chain = []
    j = s0
    while True:
        k = j // 2
        used[k] = True
        chain.append((info[k][0], info[k][1], bool(j % 2)))
        out = j ^ 1                                      # the edge's other end
        nxt = [x for x in near[out] if x != out and not used[x // 2]]
        if not nxt:
            break
        j = nxt[0]
    if not used.all():
        rest = sorted(info[k][0] for k in np.flatnonzero(~used))
        cur = P[j ^ 1]
        raise ValueError("trace edges %s are not connected to the chain ending at "
                         "(%.4f, %.4f) mm (sketch coordinates); make one connected chain or pick "
                         "edges" % (geometry_names(rest, names), cur[0], cur[1]))
    closed = bool(np.linalg.norm(P[j ^ 1] - P[s0]) <= tol) and n > 1
    return chain, closed


# Sampling of curved edges, independent of the FreeCAD/OCCT version: the sample parameters are
# chosen here (uniform arc length, computed with our own quadrature) and only evaluated by the
# curve (Edge.valueAt, Edge.derivative1At: closed formulas for lines, circles and ellipses, de
# Boor for B-splines). Edge.discretize is not used: its algorithm (GCPnts, tolerances, the point
# count it settles on) belongs to OCCT and may change between versions.
_GL_X, _GL_W = np.polynomial.legendre.leggauss(8)        # 8-point Gauss-Legendre on [-1, 1]
SPACING_EPS = 1e-9          # relative slack so that a length of exactly k spacings gives k segments


def _speed(edge, t):
    d = edge.derivative1At(float(t))
    return math.sqrt(d.x * d.x + d.y * d.y + d.z * d.z)


def _gl_length(edge, a, b):
    """Arc length of edge between parameters a and b (one 8-point Gauss-Legendre panel)."""
    h = 0.5 * (b - a)
    m = 0.5 * (a + b)
    return h * sum(w * _speed(edge, m + h * x) for x, w in zip(_GL_X, _GL_W))


def _arc_length_table(edge, t0, t1, panels):
    """Parameters (panels+1,) uniform in [t0, t1] and the arc length from t0 at each (mm)."""
    ts = np.linspace(t0, t1, panels + 1)
    s = np.zeros(panels + 1)
    for k in range(panels):
        s[k + 1] = s[k] + _gl_length(edge, ts[k], ts[k + 1])
    return ts, s


def _parameters_at_lengths(edge, ts, s, targets):
    """Parameters where the arc length from ts[0] equals each target (Newton from the table)."""
    out = np.empty(len(targets))
    for i, L in enumerate(targets):
        j = int(np.clip(np.searchsorted(s, L) - 1, 0, len(ts) - 2))
        a, b = ts[j], ts[j + 1]
        seg = s[j + 1] - s[j]
        t = a + (b - a) * ((L - s[j]) / seg if seg > 0 else 0.0)
        for _ in range(30):
            f = s[j] + _gl_length(edge, a, t) - L
            v = _speed(edge, t)
            if v <= 0:
                break
            step = f / v
            t = min(max(t - step, a), b)
            if abs(step) * v < 1e-13 * max(1.0, abs(L)):
                break
        out[i] = t
    return out


def curve_parameters(edge, spacing):
    """Edge parameters of n + 1 samples at uniform arc length, n = ceil(length / spacing) >= 2,
    from FirstParameter to LastParameter. Circles: uniform in angle (exactly uniform length);
    other curves: arc length by Gauss-Legendre quadrature, inverted by Newton (to ~1e-12 mm)."""
    import Part
    t0, t1 = float(edge.FirstParameter), float(edge.LastParameter)
    curve = edge.Curve
    if isinstance(curve, Part.Circle):
        length = abs(t1 - t0) * float(curve.Radius)
        n = max(int(math.ceil(length / spacing * (1 - SPACING_EPS))), 2)
        return np.linspace(t0, t1, n + 1)
    panels = 64
    ts, s = _arc_length_table(edge, t0, t1, panels)
    length = float(s[-1])
    n = max(int(math.ceil(length / spacing * (1 - SPACING_EPS))), 2)
    if n > panels // 2:          # finer table for long curves: Newton starts close to the root
        ts, s = _arc_length_table(edge, t0, t1, 2 * n)
        length = float(s[-1])
    params = np.empty(n + 1)
    params[0], params[-1] = t0, t1
    params[1:-1] = _parameters_at_lengths(edge, ts, s, length * np.arange(1, n) / n)
    return params


def edge_points(edge, reverse, spacing):
    """Samples (k,3) along an edge from its first vertex to its last (reversed: the other way).
    A straight edge gives its two end points; a curved one n + 1 points at uniform arc length,
    n = ceil(length / spacing) (curve_parameters), the end points being the edge's vertices."""
    a, b = edge.Vertexes[0].Point, edge.Vertexes[-1].Point
    if _is_line(edge):
        arr = np.array([[a.x, a.y, a.z], [b.x, b.y, b.z]], dtype=float)
    else:
        ts = curve_parameters(edge, spacing)
        arr = np.array([tuple(edge.valueAt(float(t))) for t in ts], dtype=float)
        pa, pb = np.array([a.x, a.y, a.z]), np.array([b.x, b.y, b.z])
        # FirstParameter lies at the first vertex unless the edge is reversed (Orientation)
        if np.linalg.norm(arr[0] - pa) + np.linalg.norm(arr[-1] - pb) > \
                np.linalg.norm(arr[0] - pb) + np.linalg.norm(arr[-1] - pa):
            arr = arr[::-1].copy()
        if np.linalg.norm(pa - pb) > CHAIN_TOL:     # open edge: end exactly at its vertices
            arr[0], arr[-1] = pa, pb
    return arr[::-1] if reverse else arr


def sketch_pattern(sketch, indices, smoothing, spacing, names=None):
    """(points (k,3) in sketch coordinates, closed, chain indices): the polyline of the chained
    edges (Sketch mode) or their vertices (FourPoint control points). indices are 0-based
    geometry indices; ``names`` as in geometry_names (for messages)."""
    chain, closed = chain_edges(sketch_edges(sketch, indices), names=names)
    if smoothing == "FourPoint":
        pts = []
        for _i, e, rev in chain:
            a, b = e.Vertexes[0].Point, e.Vertexes[-1].Point
            if rev:
                a, b = b, a
            if not pts:
                pts.append([a.x, a.y, a.z])
            pts.append([b.x, b.y, b.z])
        arr = np.array(pts, dtype=float)
    else:
        parts = [edge_points(e, rev, spacing) for _i, e, rev in chain]
        arr = np.vstack([parts[0]] + [p[1:] for p in parts[1:]])
    if closed:
        arr = arr[:-1]
    return arr, closed, [c[0] for c in chain]


def to_substrate(setup, placement, points):
    """Points (k,3) in a local frame with `placement` -> substrate (u, v) (k,2) mm.

    Raises ValueError when a point is farther than PLANE_TOL from the substrate plane.
    """
    inv = substrate_placement(setup).inverse().multiply(placement)
    V = FreeCAD.Vector
    out = np.array([tuple(inv.multVec(V(*map(float, p)))) for p in points], dtype=float)
    off = np.abs(out[:, 2])
    if len(out) and off.max() > PLANE_TOL:
        i = int(np.argmax(off))
        raise ValueError("sketch is not on the substrate plane of '%s': point (%.4f, %.4f) is "
                         "%.4g mm off it (place the sketch with make_substrate_sketch)"
                         % (setup.Label, out[i, 0], out[i, 1], off[i]))
    return out[:, :2]


def shape_points(shape_or_points, spacing):
    if hasattr(shape_or_points, "Edges") and hasattr(shape_or_points, "isNull"):
        shape = shape_or_points
    elif hasattr(shape_or_points, "Shape"):
        shape = shape_or_points.Shape
    else:
        p = np.asarray(shape_or_points, dtype=float)
        if p.ndim != 2 or p.shape[1] != 3 or len(p) < 2:
            raise ValueError("make_trace_on_part needs a wire/shape or points (k,3), got shape %s"
                             % (p.shape,))
        return p, False
    if shape.isNull() or not shape.Edges:
        raise ValueError("make_trace_on_part: the shape has no edges")
    chain, closed = chain_edges(list(enumerate(shape.Edges)))
    parts = [edge_points(e, rev, spacing) if not _is_line(e) else
             _dense_line(e, rev, spacing) for _i, e, rev in chain]
    arr = np.vstack([parts[0]] + [p[1:] for p in parts[1:]])
    return (arr[:-1] if closed else arr), closed


def _is_line(e):
    import Part
    return isinstance(e.Curve, (Part.Line, Part.LineSegment))


def _dense_line(e, rev, spacing):
    # A straight 3D segment generally leaves S: sample it so each sample is pulled back.
    a, b = e.Vertexes[0].Point, e.Vertexes[-1].Point
    n = max(int(math.ceil(e.Length / spacing)), 1)
    t = np.linspace(0.0, 1.0, n + 1)[:, None]
    arr = np.array([a.x, a.y, a.z]) * (1 - t) + np.array([b.x, b.y, b.z]) * t
    return arr[::-1] if rev else arr


def geometry_indices(sketch, subnames, edit_mode=False):
    """0-based sketch geometry indices of selected sub-elements ("Edge3", ...): edit_mode says
    whether they were picked in Sketcher's edit mode (geometry numbers) or not (the sketch
    Shape's edges, construction excluded); see app.sketch_edge_names. No sub-elements -> []
    (= all edges). Raises ValueError for a pick that is not a printable edge."""
    from ImoldWorkbench.app.sketch_edge_names import selected_geometry
    return selected_geometry(sketch, subnames, edit_mode)


def sketch_polyline(sketch, points2d, closed=False):
    """Add a polyline of line segments through substrate points (k,2) mm to a substrate sketch
    (e.g. FourPoint control points); returns the new geometry indices, in order."""
    import Part
    p = np.asarray(points2d, dtype=float)
    if p.ndim != 2 or p.shape[1] != 2 or len(p) < 2:
        raise ValueError("sketch_polyline needs points (k,2) with k >= 2, got shape %s"
                         % (p.shape,))
    if closed:
        p = np.vstack([p, p[:1]])
    seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
    if np.any(seg <= 1e-9):
        i = int(np.flatnonzero(seg <= 1e-9)[0])
        raise ValueError("sketch_polyline: points %d and %d coincide (zero-length edge)"
                         % (i, (i + 1) % len(points2d)))
    V = FreeCAD.Vector
    geo = [Part.LineSegment(V(float(a[0]), float(a[1]), 0), V(float(b[0]), float(b[1]), 0))
           for a, b in zip(p[:-1], p[1:])]
    first = sketch.GeometryCount if hasattr(sketch, "GeometryCount") else len(sketch.Geometry)
    sketch.addGeometry(geo, False)
    return list(range(first, first + len(geo)))
