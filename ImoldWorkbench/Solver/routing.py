"""Strain-aware routing: a trace centre line between two sheet points that avoids high strain
and keeps its clearance to other copper, on a FormingMap (V (n,3) on S, F (m,3), uv (n,2)).
All lengths are sheet (printed, 2D) mm. Method:

1. Graph (built once per map, cached while the map lives): the mesh vertices, joined by every
   mesh edge and by the diagonal across every pair of triangles sharing an edge whose quad is
   convex (16 directions instead of 8 on a grid, so paths zig-zag less). A graph edge is two
   pieces, each inside one triangle where the map is affine, so a piece's strain
   L3D / L2D - 1 is exact; the edge costs sum(piece L2D * penalty(strain)).
2. Per call: the edges closer than r_o = width/2 + clearance_o to an obstacle o are removed
   (exact segment-polygon distances, candidates from a cKDTree of edge midpoints); start and
   end join as two extra nodes linked by clear straight segments to the vertices within two
   median edge lengths (and to each other); scipy.sparse.csgraph.dijkstra from the start
   gives the least-cost vertex path.
3. Simplify: greedy shortcutting of that path into few control points. A straight shortcut
   i -> j is accepted when it stays on the sheet, keeps every clearance, its strain (exact
   pieces between its mesh-edge crossings, |A_t d| - 1 with A_t the 3x2 Jacobian of uv -> S of
   each triangle crossed) stays within max(limit, the strain of the path part it replaces) and
   its cost is no higher. The control points then move off the graph's vertices while that
   holds and the cost drops (_tighten), which pulls corners onto the clearance zones' edges.
4. Smooth with four-point subdivision (curves.four_point_subdivide, ``levels``) and verify the
   result (on the sheet, clearances, within ``max_deviation`` of the control polyline, max
   local strain over ``window`` mm as strain.evaluate_trace defines it). Where it fails,
   midpoints of the (verified) control segments are added, the spacing graded (no interval
   over twice its neighbour's) and the curve smoothed again; after MAX_FIX_ROUNDS the control
   polyline itself is returned (``levels`` 0).

penalty (strain_penalty): 1 for strain <= 0, 1 + GAIN (strain / limit)^POWER up to the limit
(1.05 at half of it, 1 + GAIN at it: mild strain costs little, near the limit a detour pays),
BARRIER (1 + (strain - limit) / limit) above: finite, so a route exists when every way
crosses the limit (the least length-weighted excess wins), and a failing edge is taken only
when every passing way costs BARRIER / (1 + GAIN) (250) times more. Graph pieces within the
limit keep every window within it: a window's strain is a length-weighted mean of pieces'.

Obstacles: polygons (k >= 3, regions), segments (k = 2) or points (k = 1), sheet mm, with an
optional own clearance (Obstacle). An obstacle whose polygon contains the start or end is that
endpoint's own pad or courtyard and is ignored (RouteResult.ignored). RouteError: an endpoint
off the sheet, inside another obstacle's clearance zone or walled in within its link radius,
or obstacles that disconnect the endpoints.
"""

import math
import time
import weakref
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra
from scipy.spatial import cKDTree

from .curves import MAX_LEVELS, CurveError, attach_curve, four_point_subdivide, substrate_index
from .placement import points_in_polygon
from .strain import DEFAULT_WINDOW, affine_maps, evaluate_trace

GAIN = 3.0
POWER = 4
BARRIER = 1000.0
LINK_EDGES = 2.0        # endpoint link radius, in median mesh edge lengths
MAX_CANDIDATES = 32     # shortcut targets tested at once in a gap
MAX_FIX_ROUNDS = 10
GAIN_MIN = 1e-5        # smallest relative cost gain worth a move
FAIL_SLACK = 0.005      # strain a failing route's smoothing may add to its polyline's
TIGHTEN_ROUNDS = 24     # batched control-point moves (odd and even points alternate)


class RouteError(ValueError):
    """No route can be made (endpoint off the sheet or walled in, obstacles disconnect the
    endpoints); ``where`` is the offending sheet point (x, y) mm when there is one."""

    def __init__(self, message, where=None):
        self.where = None if where is None else tuple(float(v) for v in where)
        super().__init__(message)


@dataclass(frozen=True)
class Obstacle:
    """Copper (or a keep-out) the route must clear: ``polygon`` (k,2) sheet mm (k >= 3 a
    region, 2 a segment, 1 a point), ``clearance`` mm from the route's edge (None: the
    route's clearance), ``name`` for messages."""
    polygon: tuple
    clearance: float = None
    name: str = ""


@dataclass
class RouteResult:
    """A route: path (j,2) = four_point_subdivide(control_points (k,2), levels), sheet mm;
    max_local_strain over ``window`` mm of printed length at worst_at (2,); passes = strain
    within the limit and every clearance kept, else reasons (rule, value, limit);
    min_clearance_mm = least centre-line distance - width/2 to a considered obstacle (inf:
    none); ignored = obstacles containing an endpoint; limit_reachable = a route within the
    limit was found; cost = graph path cost (penalty-weighted mm); seconds (graph_seconds)."""
    control_points: np.ndarray
    path: np.ndarray
    levels: int
    length2d_mm: float
    length3d_mm: float
    straight_mm: float
    max_local_strain: float
    worst_at: np.ndarray
    passes: bool
    reasons: list = field(default_factory=list)
    min_clearance_mm: float = math.inf
    ignored: tuple = ()
    limit_reachable: bool = True
    cost: float = 0.0
    seconds: float = 0.0
    graph_seconds: float = 0.0

    def to_dict(self):
        """JSON-safe summary (inf clearance as None)."""
        d = {k: float(getattr(self, k)) for k in ("length2d_mm", "length3d_mm", "straight_mm",
                                                  "max_local_strain", "cost", "seconds")}
        gap = self.min_clearance_mm
        return dict(d, control_points=self.control_points.tolist(), levels=int(self.levels),
                    worst_at=[float(v) for v in self.worst_at], passes=bool(self.passes),
                    reasons=list(self.reasons), ignored=[int(i) for i in self.ignored],
                    min_clearance_mm=float(gap) if math.isfinite(gap) else None,
                    limit_reachable=bool(self.limit_reachable))


def strain_penalty(strain, limit):
    """Cost factor per printed mm for strains (k,) under ``limit`` (see the module docstring)."""
    e = np.asarray(strain, dtype=float) / float(limit)
    below = 1.0 + GAIN * np.maximum(e, 0.0) ** POWER
    return np.where(e <= 1.0, below, BARRIER * e)


def _cross(a, b):
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def _point_segment(x, a, b):
    """Distance from points x to segments a-b (broadcast (...,2) arrays)."""
    ab, ax = b - a, x - a
    den = ab[..., 0] ** 2 + ab[..., 1] ** 2
    t = np.clip((ax[..., 0] * ab[..., 0] + ax[..., 1] * ab[..., 1]) /
                np.where(den > 0, den, 1.0), 0.0, 1.0)
    d = ax - t[..., None] * ab
    return np.hypot(d[..., 0], d[..., 1])


def _segment_distance(P, Q, A, B):
    """Distances between segments P-Q and A-B (broadcast (...,2) arrays); 0 where they
    cross."""
    d = np.minimum(np.minimum(_point_segment(P, A, B), _point_segment(Q, A, B)),
                   np.minimum(_point_segment(A, P, Q), _point_segment(B, P, Q)))
    o1, o2 = _cross(Q - P, A - P), _cross(Q - P, B - P)
    o3, o4 = _cross(B - A, P - A), _cross(B - A, Q - A)
    d[(o1 * o2 < 0) & (o3 * o4 < 0)] = 0.0
    return d


class _Keepout:
    """One obstacle prepared for distance queries: boundary segments a-b (j,2), radius r
    (mm the centre line must keep), inflated bounding box."""

    def __init__(self, index, polygon, radius, name):
        p = np.asarray(polygon, dtype=float).reshape(-1, 2)
        if len(p) == 0 or not np.all(np.isfinite(p)):
            raise RouteError(f"obstacle {index} needs finite (k,2) sheet points, got {p.shape}")
        if len(p) > 2 and np.allclose(p[0], p[-1]):
            p = p[:-1]                          # a closed ring given with its first point again
        self.index, self.poly, self.r = index, p, float(radius)
        self.label = f"obstacle {index}" + (f" ({name})" if name else "")
        self.region = len(p) >= 3
        self.a = p[:1] if len(p) == 2 else p                     # boundary segments a-b
        self.b = np.roll(p, -1, axis=0) if self.region else p[-1:]
        self.lo, self.hi = p.min(axis=0) - self.r, p.max(axis=0) + self.r

    def contains(self, pts):
        return points_in_polygon(pts, self.poly) if self.region else np.zeros(len(pts), bool)

    def distance(self, p, q):
        """Distance (k,) of segments p-q (k,2) to the obstacle (0 inside a region)."""
        out = _segment_distance(p[:, None], q[:, None], self.a[None], self.b[None]).min(axis=1)
        if self.region and len(p):
            out[self.contains(p)] = 0.0
        return out

    def blocked(self, tree, p, q, half_len, spacing):
        """Ids of segments p-q (E,2) closer than r to the obstacle; ``tree`` holds their
        midpoints, half_len bounds their half lengths. Candidates come from boundary samples
        every <= spacing mm, each paired with its own boundary segment only (a segment within
        r of boundary point x lies within r + half_len + spacing/2 of x's nearest sample);
        segments deep inside a region are found by their midpoints."""
        seg = np.linalg.norm(self.b - self.a, axis=1)
        n = np.maximum(np.ceil(seg / spacing).astype(np.int64), 1)
        own = np.repeat(np.arange(len(seg)), n)
        t = (np.arange(len(own)) - np.repeat(np.cumsum(n) - n, n)) / n[own]
        samples = self.a[own] + t[:, None] * (self.b - self.a)[own]
        step = float(np.max(seg / n))
        hits = tree.query_ball_point(samples, 0.5 * step + self.r + half_len)
        cnt = np.fromiter((len(h) for h in hits), dtype=np.int64, count=len(hits))
        out = []
        if cnt.sum():
            item = np.fromiter((i for h in hits for i in h), dtype=np.int64, count=int(cnt.sum()))
            key = np.unique(item * len(seg) + np.repeat(own, cnt))
            item, edge = key // len(seg), key % len(seg)
            d = _segment_distance(p[item], q[item], self.a[edge], self.b[edge])
            out.append(np.unique(item[d < self.r]))
        if self.region:
            c = 0.5 * (self.poly.min(axis=0) + self.poly.max(axis=0))
            rad = float(np.max(np.linalg.norm(self.poly - c, axis=1)))
            ids = np.asarray(tree.query_ball_point(c, rad), dtype=np.int64)
            if len(ids):
                out.append(ids[self.contains(0.5 * (p[ids] + q[ids]))])
        return np.concatenate(out) if out else np.zeros(0, dtype=np.int64)


def _obstacles(obstacles, width, clearance):
    """[_Keepout] from Obstacle records, (polygon, clearance) tuples or bare polygons."""
    out = []
    for i, o in enumerate(obstacles):
        name = ""
        if isinstance(o, Obstacle):
            poly, clr, name = o.polygon, o.clearance, o.name
        elif isinstance(o, tuple) and len(o) == 2 and np.ndim(o[1]) == 0:
            poly, clr = o
        else:
            poly, clr = o, None
        clr = clearance if clr is None else float(clr)
        if not (math.isfinite(clr) and clr >= 0):
            raise RouteError(f"obstacle {i} clearance must be a finite number >= 0 mm, got {clr}")
        out.append(_Keepout(i, poly, 0.5 * width + clr, name))
    return out


class RouteGraph:
    """Per-map routing data: graph edges (E,2) vertex ids, per edge two pieces with 2D
    lengths ``plen`` (E,2) mm and strains ``peps`` (E,2) (halves of a mesh edge),
    cKDTrees of vertices and of edge midpoints, A (m,3,2) per-triangle Jacobians uv -> S,
    median mesh edge ``h`` mm, build ``seconds``."""

    def __init__(self, fmap):
        t0 = time.perf_counter()
        uv, V, F = fmap.uv, fmap.vertices, fmap.faces
        e, ef = fmap.mesh.edges, fmap.mesh.edge_faces
        self.A = affine_maps(uv, V, F, np.arange(len(F)))
        self.h = float(np.median(np.linalg.norm(uv[e[:, 1]] - uv[e[:, 0]], axis=1)))
        # Diagonals: the two corners opposite an interior edge, kept where the straight line
        # between them crosses that edge's interior (a convex quad), so it stays in the pair.
        inner = np.flatnonzero(ef[:, 1] >= 0)
        a, b = e[inner, 0], e[inner, 1]
        p = F[ef[inner, 0]].sum(axis=1) - a - b
        q = F[ef[inner, 1]].sum(axis=1) - a - b
        d, f, ap = uv[q] - uv[p], uv[b] - uv[a], uv[a] - uv[p]
        den = _cross(d, f)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = _cross(ap, f) / den
            u = _cross(ap, d) / den
        ok = (np.abs(den) > 1e-12 * self.h ** 2) & (t > 1e-6) & (t < 1 - 1e-6) & \
            (u > 1e-6) & (u < 1 - 1e-6)
        # Every graph edge P-Q as two pieces meeting at X on mesh edge ea-eb: the edge's own
        # midpoint for a mesh edge, the crossing of the shared edge for a diagonal.
        P, Q = np.r_[e[:, 0], p[ok]], np.r_[e[:, 1], q[ok]]
        ea, eb = np.r_[e[:, 0], a[ok]], np.r_[e[:, 1], b[ok]]
        w = np.r_[np.full(len(e), 0.5), u[ok]]
        X2 = uv[ea] + w[:, None] * (uv[eb] - uv[ea])
        X3 = V[ea] + w[:, None] * (V[eb] - V[ea])
        plen = np.linalg.norm(np.stack([X2 - uv[P], uv[Q] - X2], axis=1), axis=2)      # (E,2)
        l3 = np.linalg.norm(np.stack([X3 - V[P], V[Q] - X3], axis=1), axis=2)
        with np.errstate(divide="ignore", invalid="ignore"):
            peps = np.where(plen > 0, l3 / plen - 1.0, 0.0)
        # A diagonal may duplicate a mesh edge (a valence-3 vertex) or another diagonal.
        edges = np.column_stack([np.minimum(P, Q), np.maximum(P, Q)])
        _, keep = np.unique(edges[:, 0] * len(uv) + edges[:, 1], return_index=True)
        self.edges, self.plen, self.peps = edges[keep], plen[keep], peps[keep]
        self.half_len = 0.5 * float(self.plen.sum(axis=1).max())
        self.edge_tree = cKDTree(0.5 * (uv[self.edges[:, 0]] + uv[self.edges[:, 1]]))
        self.vertex_tree = cKDTree(uv)
        self.seconds = time.perf_counter() - t0

    def segments(self, fm, p, q, limit, penalty):
        """Evaluate straight segments p -> q (k,2) on the map fm (this graph's): (on_sheet (k,)
        bool, max piece strain (k,), cost (k,) = sum of piece length * penalty). Pieces run
        between the segment's exact crossings with mesh edges (the substrate index's search),
        each located by its middle."""
        k = len(p)
        seg, _, t, _ = substrate_index(fm).crossings(p, q, np.ones(k, dtype=bool))
        s = np.concatenate([np.arange(k), seg, np.arange(k)])
        tt = np.concatenate([np.zeros(k), t, np.ones(k)])
        o = np.lexsort((tt, s))
        s, tt = s[o], tt[o]
        same = np.flatnonzero(s[:-1] == s[1:])
        own, t0, t1 = s[same], tt[same], tt[same + 1]
        d = q - p
        L = np.linalg.norm(d, axis=1)
        plen = (t1 - t0) * L[own]
        keep = plen > 1e-12 * max(1.0, float(L.max(initial=0.0)))
        own, plen = own[keep], plen[keep]
        mid = p[own] + (0.5 * (t0[keep] + t1[keep]))[:, None] * d[own]
        face, _ = fm.locate_2d(mid)
        on = np.ones(k, dtype=bool)
        on[own[face < 0]] = False
        dirn = d[own] / L[own][:, None]
        eps = np.linalg.norm(np.einsum("kij,kj->ki", self.A[np.maximum(face, 0)], dirn),
                             axis=1) - 1.0
        smax = np.full(k, -np.inf)
        if len(own):                    # own is sorted: one reduceat per segment's pieces
            first = np.flatnonzero(np.r_[True, own[1:] != own[:-1]])
            smax[own[first]] = np.maximum.reduceat(eps, first)
        return on, smax, np.bincount(own, plen * penalty(eps, limit), minlength=k)


_GRAPHS = weakref.WeakKeyDictionary()


def route_graph(fmap):
    """The RouteGraph of a FormingMap, built once and cached while the map lives."""
    if fmap not in _GRAPHS:
        _GRAPHS[fmap] = RouteGraph(fmap)
    return _GRAPHS[fmap]


def _point(x, name, fmap):
    """Endpoint x as a (2,) array; RouteError when not finite or off the sheet."""
    p = np.asarray(x, dtype=float).reshape(-1)
    if p.shape != (2,) or not np.all(np.isfinite(p)):
        raise RouteError(f"{name} must be a finite sheet point (x, y) mm, got {x!r}")
    face, _ = fmap.locate_2d(p[None])
    if face[0] < 0:
        raise RouteError(f"{name} ({p[0]:.4f}, {p[1]:.4f}) mm is off the sheet", where=p)
    return p


def _clear(keep, p, q):
    """(k,) bool: segments p-q keep every obstacle's radius (bounding-box prefilter)."""
    ok = np.ones(len(p), dtype=bool)
    lo, hi = np.minimum(p, q), np.maximum(p, q)
    for o in keep:
        c = np.flatnonzero(ok & np.all(hi >= o.lo, axis=1) & np.all(lo <= o.hi, axis=1))
        if len(c):
            ok[c] = o.distance(p[c], q[c]) >= o.r
    return ok


def _check_endpoint(p, name, keep):
    """Obstacles to ignore for endpoint p (those containing it); RouteError when p lies in a
    clearance zone outside the polygon."""
    own = [o.index for o in keep if o.contains(p[None])[0]]
    for o in keep:
        dist = float(o.distance(p[None], p[None])[0])
        if o.index not in own and dist < o.r:
            raise RouteError(f"{name} ({p[0]:.4f}, {p[1]:.4f}) mm is {dist:.4g} mm from "
                             f"{o.label}, inside its clearance zone ({o.r:.4g} mm = width/2 + "
                             f"clearance): no route can leave it", where=p)
    return own


def _links(fm, g, p, other, keep, limit, penalty, name):
    """Links (vertex ids (c,), costs (c,)) from endpoint p to the graph, and the direct
    p -> other cost (inf when not clear)."""
    ids = np.asarray(g.vertex_tree.query_ball_point(p, LINK_EDGES * g.h), dtype=np.int64)
    face, _ = fm.locate_2d(p[None])
    ids = np.union1d(ids, fm.faces[face[0]])
    ids = ids[np.linalg.norm(fm.uv[ids] - p, axis=1) > 1e-9]        # no zero-length link
    ends = np.vstack([fm.uv[ids], other[None]])
    P = np.repeat(p[None], len(ends), axis=0)
    on, _, cost = g.segments(fm, P, ends, limit, penalty)
    ok = on & _clear(keep, P, ends)
    direct = float(cost[-1]) if ok[-1] else math.inf
    ok = ok[:-1]
    if not ok.any() and not math.isfinite(direct):
        raise RouteError(f"{name} ({p[0]:.4f}, {p[1]:.4f}) mm has no clear way out: every mesh "
                         f"vertex within {LINK_EDGES * g.h:.3g} mm is cut off by obstacle "
                         f"clearance zones or the sheet edge", where=p)
    return ids[ok], cost[:-1][ok], direct


def _shortcuts(fm, g, pts, C, smax, keep, limit, penalty):
    """Indices into pts (N,2) of the greedy shortcut control points (0 ... N-1)."""
    n = len(pts)

    def accept(i, js):
        P = np.repeat(pts[i][None], len(js), axis=0)
        on, sm, cost = g.segments(fm, P, pts[js], limit, penalty)
        budget = np.maximum.accumulate(smax[i:])[js - i - 1]
        ok = on & (sm <= np.maximum(budget, limit) + 1e-12)
        ok &= cost <= (C[js] - C[i]) * (1 + 1e-9) + 1e-12
        ok[ok] = _clear(keep, P[ok], pts[js[ok]])
        return ok

    out, i = [0], 0
    while i < n - 1:
        # Doubling reach first, then the gap before the first failure beyond the best.
        js = np.unique(np.minimum(i + 2 ** np.arange(1, int(np.log2(n)) + 2), n - 1))
        js = js[js > i + 1]
        ok = accept(i, js) if len(js) else np.zeros(0, bool)
        j = int(js[ok].max()) if ok.any() else i + 1
        while len(js[js > j]) and js[js > j][0] > j + 1:       # an untested gap after j
            gap = np.arange(j + 1, js[js > j][0])
            gap = np.unique(gap[np.linspace(0, len(gap) - 1, MAX_CANDIDATES).astype(int)])
            okf = accept(i, gap)
            js = np.union1d(js, gap)
            j = max(j, int(gap[okf].max())) if okf.any() else j
        out.append(j)
        i = j
    return np.asarray(out)


def _drop_collinear(ctrl, budget, step):
    """Remove interior control points lying on their neighbours' chord (within 1e-6 mm); a
    merged segment's strain budget (k-1,) is the largest of its parts'."""
    ac, ab = ctrl[2:] - ctrl[:-2], ctrl[1:-1] - ctrl[:-2]
    t = np.einsum("ij,ij->i", ab, ac)
    on = (np.abs(_cross(ac, ab)) < 1e-6 * np.linalg.norm(ac, axis=1)) & (t >= 0) & \
        (t <= np.einsum("ij,ij->i", ac, ac))
    kept = np.flatnonzero(np.r_[True, ~on, True])
    return ctrl[kept], np.maximum.reduceat(budget, kept[:-1]), step[kept]


def _tighten(fm, g, ctrl, budget, keep, limit, penalty):
    """Lower the cost of the control polyline (k,2) by moving its interior points: a batched
    compass search (8 directions, step h, doubled after a move up to 4h, divided by 4 after a
    failure down to h/64) plus steps of 1/4 .. 1 towards the neighbours' chord, odd and even
    points alternating so that each moves with its neighbours fixed. A move must keep both
    its segments acceptable as shortcuts (on the sheet, clear, strain within ``budget``
    (k-1,) per segment) and lower their cost. Points reaching the chord are dropped."""
    ctrl, budget, step = ctrl.copy(), np.asarray(budget, dtype=float), np.full(len(ctrl), g.h)
    ang = np.arange(8) * np.pi / 4
    unit = np.column_stack([np.cos(ang), np.sin(ang)])
    tau = np.arange(1, 5) / 4.0
    for it in range(TIGHTEN_ROUNDS):
        ctrl, budget, step = _drop_collinear(ctrl, budget, step)
        if not np.any(step[1:-1] >= g.h / 64):
            break
        ks = np.arange(1 + it % 2, len(ctrl) - 1, 2)
        ks = ks[step[ks] >= g.h / 64]
        a, b, c = ctrl[ks - 1], ctrl[ks], ctrl[ks + 1]
        ac = c - a
        t = np.clip(np.einsum("ij,ij->i", b - a, ac) / np.einsum("ij,ij->i", ac, ac), 0, 1)
        to = a + t[:, None] * ac - b
        cand = np.concatenate([b[:, None], b[:, None] + step[ks][:, None, None] * unit,
                               b[:, None] + tau[None, :, None] * to[:, None]], axis=1)
        nc = cand.shape[1]                   # candidate 0: stay (the cost to beat)
        B, A_, C_ = cand.reshape(-1, 2), np.repeat(a, nc, axis=0), np.repeat(c, nc, axis=0)
        n = len(B)
        on, sm, cost = g.segments(fm, np.vstack([A_, B]), np.vstack([B, C_]), limit, penalty)
        tot = (cost[:n] + cost[n:]).reshape(-1, nc)
        cap = np.maximum(budget[ks - 1], budget[ks])
        ok = (on[:n] & on[n:] & (np.maximum(sm[:n], sm[n:]) <= np.repeat(cap, nc) + 1e-12))
        ok = ok.reshape(-1, nc) & (tot < tot[:, :1] * (1.0 - GAIN_MIN))
        ok[:, 0] = False
        idx = np.flatnonzero(ok.ravel())
        if len(idx):
            clear = _clear(keep, A_[idx], B[idx]) & _clear(keep, B[idx], C_[idx])
            ok.ravel()[idx[~clear]] = False
        tot = np.where(ok, tot, np.inf)
        best = np.argmin(tot, axis=1)
        moved = np.isfinite(tot[np.arange(len(ks)), best])
        ctrl[ks[moved]] = cand[np.flatnonzero(moved), best[moved]]
        step[ks[~moved]] /= 4.0
        step[ks[moved]] = np.minimum(2.0 * step[ks[moved]], 4.0 * g.h)   # speed up a glide
    return _drop_collinear(ctrl, budget, step)[0]


def _violations(fmap, path, ctrl, levels, keep, width, window, threshold, deviation):
    """Control intervals (set) where the smoothed path (j,2) of ctrl (k,2) strays more than
    ``deviation`` mm from the control polyline, leaves the sheet, breaks a clearance or
    exceeds ``threshold`` max local strain."""
    step, nctrl = 2 ** levels, len(ctrl)
    bad = set()

    def add(seg):
        bad.update(int(min(s // step, nctrl - 2)) for s in np.atleast_1d(seg))

    dev = _point_segment(path[:, None], ctrl[None, :-1], ctrl[None, 1:]).min(axis=1)
    add(np.flatnonzero(dev > deviation))
    try:
        curve = attach_curve(fmap, path)
    except CurveError as exc:
        add(exc.index if exc.index is not None else 0)
        return bad
    ok = _clear(keep, path[:-1], path[1:])
    add(np.flatnonzero(~ok))
    tr = evaluate_trace(fmap, curve, width, window=window)
    if tr.max_local_strain > threshold:
        s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))]
        for h in tr.strain_hotspots(threshold):
            lo, hi = h["s2d"] - 0.5 * window, h["s2d"] + 0.5 * window
            add(np.arange(max(np.searchsorted(s, lo) - 1, 0), np.searchsorted(s, hi)))
    return bad


def _smooth(fmap, ctrl, levels, keep, width, window, threshold, deviation):
    """(control points, path, levels used): smoothed and verified, see the module docstring."""
    base = ctrl
    for _ in range(MAX_FIX_ROUNDS):
        path = four_point_subdivide(ctrl, levels) if levels else ctrl
        bad = _violations(fmap, path, ctrl, levels, keep, width, window, threshold, deviation)
        if not bad or not levels:
            return ctrl, path, levels
        # The control polyline is verified: points on it pull the curve towards it. Then no
        # interval may be over twice as long as a neighbour: the scheme's stencil reaches
        # two points either way, and a far point behind a short interval pulls the curve off.
        split = np.asarray(sorted({k + d for k in bad for d in (-1, 0, 1)
                                   if 0 <= k + d < len(ctrl) - 1}))
        while len(split):
            ctrl = np.insert(ctrl, split + 1, 0.5 * (ctrl[split] + ctrl[split + 1]), axis=0)
            L = np.linalg.norm(np.diff(ctrl, axis=0), axis=1)
            split = np.flatnonzero(L > 2.0 * np.minimum(np.r_[np.inf, L[:-1]], np.r_[L[1:],
                                                                                      np.inf]))
    return base, base.copy(), 0


def route(fmap, start, end, width=0.5, clearance=0.5, obstacles=(), strain_limit=0.35,
          window=DEFAULT_WINDOW, levels=4, penalty=None, max_deviation=None):
    """Route a trace of ``width`` mm from sheet point ``start`` (2,) to ``end`` (2,) mm on
    ``fmap``, keeping ``clearance`` mm (or an Obstacle's own) from ``obstacles`` and max local
    strain over ``window`` mm within ``strain_limit``; returns a RouteResult. ``penalty``
    (strain (k,), limit) -> factor (k,) replaces strain_penalty; ``max_deviation`` mm (None:
    width / 2) bounds how far the smoothed path may stray from its control polyline.
    Raises RouteError."""
    t0 = time.perf_counter()
    width, clearance, limit, window = (float(v) for v in (width, clearance, strain_limit, window))
    deviation = 0.5 * width if max_deviation is None else float(max_deviation)
    for name, v, lo in (("width", width, 0), ("strain_limit", limit, 0), ("window", window, 0),
                        ("max_deviation", deviation, 0), ("clearance", clearance, -1e-300)):
        if not (math.isfinite(v) and v > lo):
            raise RouteError(f"{name} must be a finite number {'>=' if lo else '>'} 0, got {v}")
    if isinstance(levels, bool) or int(levels) != levels or not 0 <= int(levels) <= MAX_LEVELS:
        raise RouteError(f"levels must be an integer in 0..{MAX_LEVELS}, got {levels!r}")
    levels = int(levels)
    penalty = penalty or strain_penalty
    s, e = _point(start, "start", fmap), _point(end, "end", fmap)
    if np.linalg.norm(e - s) <= 1e-9:
        raise RouteError(f"start and end coincide at ({s[0]:.4f}, {s[1]:.4f}) mm", where=s)
    keep = _obstacles(obstacles, width, clearance)
    ignored = sorted(set(_check_endpoint(s, "start", keep) + _check_endpoint(e, "end", keep)))
    keep = [o for o in keep if o.index not in ignored]
    built = fmap not in _GRAPHS
    g = route_graph(fmap)
    uv, n = fmap.uv, len(fmap.uv)
    cost = (g.plen * penalty(g.peps, limit)).sum(axis=1)
    live = np.ones(len(g.edges), dtype=bool)            # graph edges clear of every obstacle
    for o in keep:
        live[o.blocked(g.edge_tree, uv[g.edges[:, 0]], uv[g.edges[:, 1]], g.half_len,
                       max(o.r, g.h))] = False
    si, sc, direct = _links(fmap, g, s, e, keep, limit, penalty, "start")
    ei, ec, _ = _links(fmap, g, e, s, keep, limit, penalty, "end")
    rows = np.concatenate([g.edges[live, 0], np.full(len(si), n), ei, [n]])
    cols = np.concatenate([g.edges[live, 1], si, np.full(len(ei), n + 1), [n + 1]])
    w = np.maximum(np.concatenate([cost[live], sc, ec, [direct]]), 1e-12)
    fin = np.isfinite(w)
    G = sp.csr_matrix((w[fin], (rows[fin], cols[fin])), shape=(n + 2, n + 2))
    dist, pred = dijkstra(G, directed=False, indices=n, return_predecessors=True)
    if not np.isfinite(dist[n + 1]):
        raise RouteError(f"the obstacles disconnect start ({s[0]:.4f}, {s[1]:.4f}) mm from end "
                         f"({e[0]:.4f}, {e[1]:.4f}) mm: no way between them keeps the clearance "
                         f"({len(keep)} obstacles considered)", where=s)
    nodes = [int(pred[n + 1])]                    # walk back from the end to the start node
    while nodes[-1] != n:
        nodes.append(int(pred[nodes[-1]]))
    pts = np.vstack([s, uv[np.asarray(nodes[-2::-1], dtype=np.int64)], e])
    _, smax, step_cost = g.segments(fmap, pts[:-1], pts[1:], limit, penalty)
    C = np.r_[0.0, np.cumsum(step_cost)]
    reachable = bool(smax.max() <= limit + 1e-12)
    idx = _shortcuts(fmap, g, pts, C, smax, keep, limit, penalty)
    budget = np.maximum(np.maximum.reduceat(smax, idx[:-1]), limit)
    ctrl = _tighten(fmap, g, pts[idx], budget, keep, limit, penalty)
    threshold = limit
    if not reachable:
        # The best route fails anyway: smoothing may not make it worse than its polyline.
        threshold = max(limit, evaluate_trace(fmap, attach_curve(fmap, ctrl), width,
                                              window=window).max_local_strain + FAIL_SLACK)
    ctrl, path, used = _smooth(fmap, ctrl, levels, keep, width, window, threshold, deviation)
    return _result(fmap, ctrl, path, used, s, e, keep, ignored, width, limit, window,
                   reachable, float(dist[n + 1]), t0, g.seconds if built else 0.0)


def _result(fmap, ctrl, path, levels, s, e, keep, ignored, width, limit, window, reachable,
            cost, t0, graph_seconds):
    """The RouteResult of the final path: exact trace evaluation, clearances, reasons."""
    tr = evaluate_trace(fmap, attach_curve(fmap, path), width, window=window)
    reasons = []
    worst = np.asarray(tr.max_local_location2d)
    if tr.max_local_strain > limit:
        why = ("no route under the limit exists on the map's graph: this is the least-cost one"
               if not reachable else "the smoothed route could not be kept under it")
        reasons.append(f"max_local_strain: {100 * tr.max_local_strain:.3g} % over {window:g} mm "
                       f"at ({worst[0]:.3f}, {worst[1]:.3f}) mm exceeds the limit "
                       f"{100 * limit:.3g} % ({why})")
    gap = math.inf
    for o in keep:
        d = o.distance(path[:-1], path[1:])
        k = int(np.argmin(d))
        gap = min(gap, float(d[k]) - 0.5 * width)
        if d[k] < o.r - 1e-9:
            at = 0.5 * (path[k] + path[k + 1])
            reasons.append(f"clearance: {d[k] - 0.5 * width:.4g} mm to {o.label} near ({at[0]:.3f}"
                           f", {at[1]:.3f}) mm is below {o.r - 0.5 * width:.4g} mm")
    return RouteResult(control_points=ctrl, path=path, levels=levels,
                       length2d_mm=float(tr.length2d), length3d_mm=float(tr.length3d),
                       straight_mm=float(np.linalg.norm(e - s)),
                       max_local_strain=float(tr.max_local_strain), worst_at=worst,
                       passes=not reasons, reasons=reasons, min_clearance_mm=gap,
                       ignored=tuple(ignored), limit_reachable=reachable or not reasons,
                       cost=cost, seconds=time.perf_counter() - t0, graph_seconds=graph_seconds)
