"""Strain-aware routing: a trace centre line between two sheet points that avoids high strain
and keeps its clearance to other copper, on a FormingMap (V (n,3) on S, F (m,3), uv (n,2)).
All lengths are sheet (printed, 2D) mm. Method:

1. Search graph (routing_lattice.py): a regular 8-connected lattice over the sheet at a pitch
   from the width and clearance ((width/2 + clearance)/2, rounded down to a power of sqrt 2;
   at most MAX_NODES nodes), built once per (map, pitch) and cached; an edge costs its length
   x the trapezoid mean of penalty(|A_t u| - 1) of the triangles of its two nodes (A_t the
   3x2 Jacobian uv -> S of triangle t, u the edge direction). The mesh graph of earlier
   versions (RouteGraph: mesh edges + diagonals, exact two-piece costs) stays available
   through route_graph; route() uses it only for its per-triangle Jacobians and the exact
   segment costing (RouteGraph.segments).
2. Per call: obstacles become node masks (exact capsule rows, margin half an edge so that an
   edge between two unblocked nodes keeps every clearance; an edge with a node inside that
   margin but outside the zones is tested exactly); only the nodes in the ellipse of
   paths costing <= C take part (C grown until a path is found: the least-cost path of the
   whole lattice, see routing_lattice.py); start and end join as two extra nodes linked by
   clear straight segments (exact) to the unblocked nodes within LINK_PITCHES pitches (the
   radius doubled up to max(LINK_EDGES median mesh edges, 16 pitches) while none is clear),
   and to each other; scipy.sparse.csgraph.dijkstra gives the least-cost lattice path, whose
   straight runs are merged.
3. Simplify (routing_taut.py): greedy shortcutting of that path into few control points. A
   straight shortcut i -> j is accepted when it stays on the sheet, keeps every clearance
   (routing_geometry's KeepoutSet: exact distances), its strain (exact pieces between its
   mesh-edge crossings, |A_t d| - 1 of each triangle crossed) stays within max(limit, the
   strain of the path part it replaces) and its cost is no higher. The control points then
   move while that holds and the cost drops (tighten), sliding along their segments too,
   which pulls corners onto the clearance zones' edges: the taut route of the sheet's
   geometry and strain, not of whichever of the lattice's many equal-cost paths was found.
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
when every passing way costs BARRIER / (1 + GAIN) (250) times more.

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
from scipy.ndimage import binary_dilation
from scipy.sparse.csgraph import dijkstra
from scipy.spatial import cKDTree

from .curves import MAX_LEVELS, CurveError, attach_curve, four_point_subdivide, substrate_index
from .routing_geometry import Keepout, KeepoutSet, RouteError, keepouts
from .routing_geometry import cross2 as _cross
from .routing_geometry import point_segment as _point_segment
from .routing_lattice import has_lattice, lattice, lattice_pitch
from .routing_walls import walls_between
from .routing_taut import shortcuts as _shortcuts
from .routing_taut import tighten as _tighten
from .strain import DEFAULT_WINDOW, affine_maps, evaluate_trace

GAIN = 3.0
POWER = 4
BARRIER = 1000.0
LINK_EDGES = 2.0        # largest endpoint link radius, in median mesh edge lengths ...
LINK_PITCHES = 2.5      # ... first link radius, in lattice pitches
WINDOW0 = 1.3           # first search ellipse: paths up to 1.3 x straight (+ 16 pitches)
MAX_FIX_ROUNDS = 10
FAIL_SLACK = 0.005      # strain a failing route's smoothing may add to its polyline's

_Keepout = Keepout      # the names of earlier versions


@dataclass(frozen=True)
class Obstacle:
    """Copper (or a keep-out) the route must clear: ``polygon`` (k,2) sheet mm (k >= 3 a
    region, 2 a segment, 1 a point; with ``path`` an open polyline, e.g. a printed trace's
    centre line), ``clearance`` mm from the route's edge (None: the route's clearance),
    ``name`` for messages."""
    polygon: tuple
    clearance: float = None
    name: str = ""
    path: bool = False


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


def _obstacles(obstacles, width, clearance):
    """[Keepout] from Obstacle records, (polygon, clearance) tuples or bare polygons."""
    return keepouts(obstacles, width, clearance, Obstacle)


class RouteGraph:
    """Per-map routing data: A (m,3,2) per-triangle Jacobians uv -> S, median mesh edge ``h``
    mm, exact segment costing (segments), build ``seconds``; and, built on first use (route()
    does not need it since the lattice replaced it as the search graph), the mesh graph:
    edges (E,2) vertex ids, per edge two pieces with 2D lengths ``plen`` (E,2) mm and strains
    ``peps`` (E,2) (halves of a mesh edge), cKDTrees of edge midpoints ``edge_tree`` and of
    vertices ``vertex_tree``, ``half_len`` the longest half edge."""

    def __init__(self, fmap):
        t0 = time.perf_counter()
        uv, V, F = fmap.uv, fmap.vertices, fmap.faces
        e = fmap.mesh.edges
        self._fmap = weakref.ref(fmap)
        self.A = affine_maps(uv, V, F, np.arange(len(F)))
        self.h = float(np.median(np.linalg.norm(uv[e[:, 1]] - uv[e[:, 0]], axis=1)))
        self._mesh_graph = None
        self.seconds = time.perf_counter() - t0

    def __getattr__(self, name):
        if name in ("edges", "plen", "peps", "half_len", "edge_tree", "vertex_tree"):
            if self.__dict__.get("_mesh_graph") is None:
                self._mesh_graph = self._build_mesh_graph()
            return self._mesh_graph[name]
        raise AttributeError(name)

    def _build_mesh_graph(self):
        """The mesh graph's arrays (see the class docstring) as a dict."""
        fmap = self._fmap()
        uv, V, F = fmap.uv, fmap.vertices, fmap.faces
        e, ef = fmap.mesh.edges, fmap.mesh.edge_faces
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
        edges, plen, peps = edges[keep], plen[keep], peps[keep]
        return {"edges": edges, "plen": plen, "peps": peps,
                "half_len": 0.5 * float(plen.sum(axis=1).max()),
                "edge_tree": cKDTree(0.5 * (uv[edges[:, 0]] + uv[edges[:, 1]])),
                "vertex_tree": cKDTree(uv)}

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


def _check_endpoint(p, name, kset):
    """Obstacles (indices) to ignore for endpoint p (the regions containing it); RouteError
    when p lies in another obstacle's clearance zone."""
    own = [o.index for o in kset.keep if o.region and np.all(p >= o.poly.min(axis=0)) and
           np.all(p <= o.poly.max(axis=0)) and o.contains(p[None])[0]]
    gap, _ = kset.gaps(p[None], p[None], far=False)
    for k in np.flatnonzero(gap < 0):
        o = kset.keep[k]
        if o.index not in own:
            dist = float(gap[k]) + o.r
            raise RouteError(f"{name} ({p[0]:.4f}, {p[1]:.4f}) mm is {dist:.4g} mm from "
                             f"{o.label}, inside its clearance zone ({o.r:.4g} mm = width/2 + "
                             f"clearance): no route can leave it", where=p)
    return own


def _links(fm, g, lat, box, free, p, other, kset, limit, penalty, name):
    """Links (local node ids (c,), costs (c,)) from endpoint p to the unblocked lattice nodes
    ``free`` (wx, wy) of window ``box`` by clear straight segments, and the direct
    p -> other cost (inf when not clear). The radius starts at LINK_PITCHES pitches and
    doubles while no link is clear, up to max(LINK_EDGES mesh edges, 16 pitches)."""
    i0, i1, j0, j1 = box
    wy, pt = j1 - j0, lat.pitch
    on, _, cost = g.segments(fm, p[None], other[None], limit, penalty)
    direct = float(cost[0]) if on[0] and kset.clear(p[None], other[None])[0] else math.inf
    rad, top = LINK_PITCHES * pt, max(LINK_EDGES * g.h, 16.0 * pt)
    c = (p - lat.lo) / pt
    while True:
        lo = np.maximum(np.floor(c - rad / pt), [i0, j0]).astype(int)
        hi = np.minimum(np.ceil(c + rad / pt), [i1 - 1, j1 - 1]).astype(int)
        gi, gj = np.meshgrid(np.arange(lo[0], hi[0] + 1), np.arange(lo[1], hi[1] + 1),
                             indexing="ij")
        gi, gj = gi.ravel(), gj.ravel()
        X = lat.xy(gi, gj)
        dist = np.linalg.norm(X - p, axis=1)
        sel = np.flatnonzero((dist <= rad) & (dist > 1e-9) & free[gi - i0, gj - j0])
        ok, cost = np.zeros(len(sel), dtype=bool), np.zeros(len(sel))
        if len(sel):
            P = np.repeat(p[None], len(sel), axis=0)
            on, _, cost = g.segments(fm, P, X[sel], limit, penalty)
            ok = on.copy()
            ok[ok] = kset.clear(P[ok], X[sel][ok])
        if ok.any() or rad >= top:
            break
        rad = min(2.0 * rad, top)
    if not ok.any() and not math.isfinite(direct):
        raise RouteError(f"{name} ({p[0]:.4f}, {p[1]:.4f}) mm has no clear way out: every "
                         f"lattice node within {rad:.3g} mm is cut off by obstacle clearance "
                         f"zones or the sheet edge", where=p)
    sel = sel[ok]
    return (gi[sel] - i0) * wy + (gj[sel] - j0), cost[ok], direct


def _search(fm, g, lat, s, e, kset, limit, penalty):
    """Least-cost lattice path s -> e: (points (N,2) from s to e, its graph cost)."""
    pen = penalty(lat.eps.ravel(), limit).reshape(lat.eps.shape)
    pmin = max(min(1.0, float(pen.min())), 1e-6)        # cost >= pmin x length
    margins = (0.0, 0.5 * lat.step[0], 0.5 * lat.step[2])   # exact, axis, diagonal edges
    face = lat.face.reshape(lat.shape)
    C = WINDOW0 * float(np.linalg.norm(e - s)) + 16.0 * lat.pitch
    while True:
        box, whole = lat.window(s, e, C / pmin)
        i0, i1, j0, j1 = box
        wx, wy = i1 - i0, j1 - j0
        usable = face[i0:i1, j0:j1] >= 0
        if whole:
            C = math.inf
        else:
            gi, gj = np.meshgrid(np.arange(i0, i1), np.arange(j0, j1), indexing="ij")
            X = lat.xy(gi.ravel(), gj.ravel())
            reach = np.linalg.norm(X - s, axis=1) + np.linalg.norm(X - e, axis=1)
            usable &= (reach <= C / pmin).reshape(wx, wy)
        blocked = lat.masks(kset, box, margins)
        a, b, w, unsure = lat.edges(box, usable, blocked, pen)
        if unsure.any():                # near a clearance zone: the exact test decides
            u = np.flatnonzero(unsure)
            ok = kset.clear(lat.xy(i0 + a[u] // wy, j0 + a[u] % wy),
                            lat.xy(i0 + b[u] // wy, j0 + b[u] % wy))
            drop = np.ones(len(a), dtype=bool)
            drop[u[~ok]] = False
            a, b, w = a[drop], b[drop], w[drop]
        free = usable & ~blocked[0]
        si, sc, direct = _links(fm, g, lat, box, free, s, e, kset, limit, penalty, "start")
        ei, ec, _ = _links(fm, g, lat, box, free, e, s, kset, limit, penalty, "end")
        n = wx * wy
        rows = np.concatenate([a, np.full(len(si), n), ei, [n]])
        cols = np.concatenate([b, si, np.full(len(ei), n + 1), [n + 1]])
        wt = np.maximum(np.concatenate([w, sc, ec, [direct]]), 1e-12)
        fin = np.isfinite(wt)
        G = sp.csr_matrix((wt[fin], (rows[fin], cols[fin])), shape=(n + 2, n + 2))
        dist, pred = dijkstra(G, directed=False, indices=n, return_predecessors=True, limit=C)
        if np.isfinite(dist[n + 1]):
            break
        closed = whole
        if not whole:
            # Without the limit: a path in the window bounds the optimum (the next ellipse
            # holds it); none, and start's part of the window touches no node cut off by the
            # ellipse: walled in for good, whatever the window.
            full = dijkstra(G, directed=False, indices=n)
            if np.isfinite(full[n + 1]):
                C = float(full[n + 1]) * (1.0 + 1e-9)
                continue
            cut = (face[i0:i1, j0:j1] >= 0) & ~usable
            closed = not (binary_dilation(cut, np.ones((3, 3), bool)) &
                          np.isfinite(full[:n]).reshape(wx, wy)).any()
        if closed:
            reach_s = np.isfinite((dist if whole else full)[:n]).reshape(wx, wy)
            reach_e = np.isfinite(dijkstra(G, directed=False, indices=n + 1)[:n])
            why = walls_between(lat, box, kset, reach_s, reach_e.reshape(wx, wy), margins[2])
            raise RouteError(f"the obstacles disconnect start ({s[0]:.4f}, {s[1]:.4f}) mm from "
                             f"end ({e[0]:.4f}, {e[1]:.4f}) mm: no way between them keeps the "
                             f"clearance ({len(kset)} obstacles considered){why}", where=s)
        C *= 3.0
    nodes = [int(pred[n + 1])]                    # walk back from the end to the start node
    while nodes[-1] != n:
        nodes.append(int(pred[nodes[-1]]))
    k = np.asarray(nodes[-2::-1], dtype=np.int64)
    pts = np.vstack([s, lat.xy(i0 + k // wy, j0 + k % wy), e])
    # Merge straight runs (lattice steps in one direction): the same segments, fewer points.
    d = np.diff(pts, axis=0)
    turn = np.abs(_cross(d[:-1], d[1:])) > 1e-9 * lat.pitch ** 2
    turn |= np.einsum("ij,ij->i", d[:-1], d[1:]) <= 0
    return pts[np.r_[True, turn, True]], float(dist[n + 1])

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
    ok = keep.clear(path[:-1], path[1:])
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
    every = KeepoutSet(_obstacles(obstacles, width, clearance))
    ignored = sorted(set(_check_endpoint(s, "start", every) + _check_endpoint(e, "end", every)))
    keep = KeepoutSet([o for o in every.keep if o.index not in ignored])
    pitch = lattice_pitch(fmap, width, clearance)
    built = fmap not in _GRAPHS or not has_lattice(fmap, pitch)
    tb = time.perf_counter()
    g = route_graph(fmap)
    lat = lattice(fmap, pitch, g.A)
    build = time.perf_counter() - tb if built else 0.0
    pts, cost = _search(fmap, g, lat, s, e, keep, limit, penalty)
    _, smax, step_cost = g.segments(fmap, pts[:-1], pts[1:], limit, penalty)
    C = np.r_[0.0, np.cumsum(step_cost)]
    reachable = bool(smax.max() <= limit + 1e-12)
    idx = _shortcuts(fmap, g, pts, C, smax, keep, limit, penalty)
    budget = np.maximum(np.maximum.reduceat(smax, idx[:-1]), limit)
    ctrl = _tighten(fmap, g, pts[idx], budget, keep, limit, penalty)
    if not reachable:       # a lattice edge may clip a failing triangle the tightened path misses
        reachable = bool(g.segments(fmap, ctrl[:-1], ctrl[1:], limit, penalty)[1].max()
                         <= limit + 1e-12)
    threshold = limit
    if not reachable:
        # The best route fails anyway: smoothing may not make it worse than its polyline.
        threshold = max(limit, evaluate_trace(fmap, attach_curve(fmap, ctrl), width,
                                              window=window).max_local_strain + FAIL_SLACK)
    ctrl, path, used = _smooth(fmap, ctrl, levels, keep, width, window, threshold, deviation)
    return _result(fmap, ctrl, path, used, s, e, keep, ignored, width, limit, window,
                   reachable, cost, t0, build)


def _result(fmap, ctrl, path, levels, s, e, keep, ignored, width, limit, window, reachable,
            cost, t0, graph_seconds):
    """The RouteResult of the final path: exact trace evaluation, clearances, reasons."""
    tr = evaluate_trace(fmap, attach_curve(fmap, path), width, window=window)
    reasons = []
    worst = np.asarray(tr.max_local_location2d)
    if tr.max_local_strain > limit:
        why = ("no route under the limit exists on the routing lattice: this is the least-cost "
               "one" if not reachable else "the smoothed route could not be kept under it")
        reasons.append(f"max_local_strain: {100 * tr.max_local_strain:.3g} % over {window:g} mm "
                       f"at ({worst[0]:.3f}, {worst[1]:.3f}) mm exceeds the limit "
                       f"{100 * limit:.3g} % ({why})")
    gaps, at = keep.gaps(path[:-1], path[1:])
    gap = math.inf
    if len(keep):                               # least centre-line distance - width/2
        gap = float(np.min(gaps + keep.r_of)) - 0.5 * width
    for k in np.flatnonzero(gaps < -1e-9):
        o, j = keep.keep[k], int(at[k])
        p = 0.5 * (path[j] + path[j + 1])
        reasons.append(f"clearance: {gaps[k] + o.r - 0.5 * width:.4g} mm to {o.label} near "
                       f"({p[0]:.3f}, {p[1]:.3f}) mm is below {o.r - 0.5 * width:.4g} mm")
    return RouteResult(control_points=ctrl, path=path, levels=levels,
                       length2d_mm=float(tr.length2d), length3d_mm=float(tr.length3d),
                       straight_mm=float(np.linalg.norm(e - s)),
                       max_local_strain=float(tr.max_local_strain), worst_at=worst,
                       passes=not reasons, reasons=reasons, min_clearance_mm=gap,
                       ignored=tuple(ignored), limit_reachable=reachable or not reasons,
                       cost=cost, seconds=time.perf_counter() - t0, graph_seconds=graph_seconds)
