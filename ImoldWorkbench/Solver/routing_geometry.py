"""Keep-out geometry of the router (Solver/routing.py): obstacles, exact segment distances and
batched clearance queries. All coordinates are sheet (printed, 2D) mm; arrays are (k,2)
points unless stated.

An obstacle is a polygon (k >= 3: a region, its interior counts as copper), a segment (k = 2)
or a point (k = 1), with a radius r = width/2 + clearance (mm the route's centre line must
keep from it). A segment p-q keeps an obstacle when its exact distance to the obstacle's
boundary segments is >= r and (for a region) p is not inside it: a segment with a point inside
a region either lies wholly inside or crosses the boundary (distance 0).

KeepoutSet answers those questions for many obstacles at once: every boundary segment is cut
into pieces of at most PIECE mm, the pieces' midpoints go into a cKDTree, a query segment is
cut the same way and only piece pairs whose midpoints lie within PIECE + r_max of each other
are measured (a pair farther apart cannot be closer than r_max). So a clearance test costs
O(query length x local obstacle density), not O(queries x obstacles).
"""

import math

import numpy as np
from scipy.spatial import cKDTree

from .placement import points_in_polygon

PIECE = 1.0     # mm: longest boundary / query piece paired through the midpoint tree


class RouteError(ValueError):
    """No route can be made (endpoint off the sheet or walled in, obstacles disconnect the
    endpoints); ``where`` is the offending sheet point (x, y) mm when there is one."""

    def __init__(self, message, where=None):
        self.where = None if where is None else tuple(float(v) for v in where)
        super().__init__(message)


def cross2(a, b):
    """z of the 2D cross product of (...,2) arrays."""
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def point_segment(x, a, b):
    """Distance from points x to segments a-b (broadcast (...,2) arrays)."""
    ab, ax = b - a, x - a
    den = ab[..., 0] ** 2 + ab[..., 1] ** 2
    t = np.clip((ax[..., 0] * ab[..., 0] + ax[..., 1] * ab[..., 1]) /
                np.where(den > 0, den, 1.0), 0.0, 1.0)
    d = ax - t[..., None] * ab
    return np.hypot(d[..., 0], d[..., 1])


def segment_distance(P, Q, A, B):
    """Distances between segments P-Q and A-B (broadcast (...,2) arrays); 0 where they
    cross."""
    d = np.minimum(np.minimum(point_segment(P, A, B), point_segment(Q, A, B)),
                   np.minimum(point_segment(A, P, Q), point_segment(B, P, Q)))
    o1, o2 = cross2(Q - P, A - P), cross2(Q - P, B - P)
    o3, o4 = cross2(B - A, P - A), cross2(B - A, Q - A)
    d[(o1 * o2 < 0) & (o3 * o4 < 0)] = 0.0
    return d


class Keepout:
    """One obstacle prepared for distance queries: boundary segments a-b (j,2), radius r
    (mm the centre line must keep), inflated bounding box lo, hi (2,). ``path``: polygon is
    an open polyline (its segments, no interior)."""

    def __init__(self, index, polygon, radius, name, path=False):
        p = np.asarray(polygon, dtype=float).reshape(-1, 2)
        if len(p) == 0 or not np.all(np.isfinite(p)):
            raise RouteError(f"obstacle {index} needs finite (k,2) sheet points, got {p.shape}")
        if len(p) > 2 and np.allclose(p[0], p[-1]) and not path:
            p = p[:-1]                          # a closed ring given with its first point again
        self.index, self.poly, self.r = index, p, float(radius)
        self.label = f"obstacle {index}" + (f" ({name})" if name else "")
        self.region = len(p) >= 3 and not path
        if path and len(p) >= 2:
            self.a, self.b = p[:-1], p[1:]
        else:
            self.a = p[:1] if len(p) == 2 else p                 # boundary segments a-b
            self.b = np.roll(p, -1, axis=0) if self.region else p[-1:]
        self.lo, self.hi = p.min(axis=0) - self.r, p.max(axis=0) + self.r

    def contains(self, pts):
        return points_in_polygon(pts, self.poly) if self.region else np.zeros(len(pts), bool)

    def distance(self, p, q):
        """Distance (k,) of segments p-q (k,2) to the obstacle (0 inside a region)."""
        out = segment_distance(p[:, None], q[:, None], self.a[None], self.b[None]).min(axis=1)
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
            d = segment_distance(p[item], q[item], self.a[edge], self.b[edge])
            out.append(np.unique(item[d < self.r]))
        if self.region:
            c = 0.5 * (self.poly.min(axis=0) + self.poly.max(axis=0))
            rad = float(np.max(np.linalg.norm(self.poly - c, axis=1)))
            ids = np.asarray(tree.query_ball_point(c, rad), dtype=np.int64)
            if len(ids):
                out.append(ids[self.contains(0.5 * (p[ids] + q[ids]))])
        return np.concatenate(out) if out else np.zeros(0, dtype=np.int64)


def keepouts(obstacles, width, clearance, obstacle_type):
    """[Keepout] from ``obstacle_type`` records (polygon, clearance, name), (polygon,
    clearance) tuples or bare polygons; r = width/2 + (own clearance or ``clearance``)."""
    out = []
    for i, o in enumerate(obstacles):
        name, path = "", False
        if isinstance(o, obstacle_type):
            poly, clr, name, path = o.polygon, o.clearance, o.name, o.path
        elif isinstance(o, tuple) and len(o) == 2 and np.ndim(o[1]) == 0:
            poly, clr = o
        else:
            poly, clr = o, None
        clr = clearance if clr is None else float(clr)
        if not (math.isfinite(clr) and clr >= 0):
            raise RouteError(f"obstacle {i} clearance must be a finite number >= 0 mm, got {clr}")
        out.append(Keepout(i, poly, 0.5 * width + clr, name, path))
    return out


def _split(a, b, piece):
    """Segments a-b (k,2) cut into pieces of at most ``piece`` mm: (pa, pb, owner (P,))."""
    n = np.maximum(np.ceil(np.linalg.norm(b - a, axis=1) / piece).astype(np.int64), 1)
    own = np.repeat(np.arange(len(a)), n)
    k = np.arange(len(own)) - np.repeat(np.cumsum(n) - n, n)
    d = (b - a)[own] / n[own][:, None]
    pa = a[own] + k[:, None] * d
    return pa, pa + d, own


class KeepoutSet:
    """Many Keepouts for batched queries (see the module docstring): ``keep`` the list, ``a``,
    ``b`` (S,2) all boundary segments, ``r`` (S,) their radii, ``owner`` (S,) positions in
    keep; ``regions`` positions of the region obstacles."""

    def __init__(self, keep):
        self.keep = list(keep)
        if self.keep:
            self.a = np.vstack([o.a for o in self.keep])
            self.b = np.vstack([o.b for o in self.keep])
            self.owner = np.repeat(np.arange(len(self.keep)), [len(o.a) for o in self.keep])
        else:
            self.a = self.b = np.zeros((0, 2))
            self.owner = np.zeros(0, dtype=np.int64)
        self.r = np.array([o.r for o in self.keep], dtype=float)[self.owner] if self.keep \
            else np.zeros(0)
        self.rmax = float(self.r.max(initial=0.0))
        self.r_of = np.array([o.r for o in self.keep], dtype=float)     # (K,) per obstacle
        pa, pb, own = _split(self.a, self.b, PIECE)
        self._pa, self._pb, self._pown = pa, pb, own
        self._tree = cKDTree(0.5 * (pa + pb)) if len(pa) else None
        self.regions = [i for i, o in enumerate(self.keep) if o.region]
        if self.regions:
            self._rlo = np.array([self.keep[i].poly.min(axis=0) for i in self.regions])
            self._rhi = np.array([self.keep[i].poly.max(axis=0) for i in self.regions])

    def __len__(self):
        return len(self.keep)

    def _pairs(self, p, q, reach):
        """(query piece owner (N,), boundary segment (N,), query piece a, b (N,2)): piece pairs
        of segments p-q (k,2) and the boundary whose midpoints are within PIECE + reach."""
        qa, qb, qown = _split(p, q, PIECE)
        if self._tree is None or not len(qa):
            z = np.zeros(0, dtype=np.int64)
            return z, z, qa[:0], qb[:0]
        m = cKDTree(0.5 * (qa + qb)).sparse_distance_matrix(
            self._tree, PIECE + reach + 1e-9, output_type="ndarray")
        i, j = m["i"].astype(np.int64), m["j"].astype(np.int64)
        return qown[i], self._pown[j], qa[i], qb[i]

    def _inside(self, pts):
        """(k,) position in keep of a region containing each point (-1: none)."""
        out = np.full(len(pts), -1, dtype=np.int64)
        if not self.regions or not len(pts):
            return out
        hit = np.all((pts[:, None] >= self._rlo[None]) & (pts[:, None] <= self._rhi[None]),
                     axis=2)
        for c in np.flatnonzero(hit.any(axis=0)):
            ids = np.flatnonzero(hit[:, c])
            ins = self.keep[self.regions[c]].contains(pts[ids])
            out[ids[ins]] = self.regions[c]
        return out

    def clear(self, p, q):
        """(k,) bool: segments p-q (k,2) keep every obstacle's radius."""
        p, q = np.asarray(p, dtype=float), np.asarray(q, dtype=float)
        ok = np.ones(len(p), dtype=bool)
        if not self.keep or not len(p):
            return ok
        own, seg, qa, qb = self._pairs(p, q, self.rmax)
        if len(own):
            d = segment_distance(qa, qb, self.a[seg], self.b[seg])
            ok[own[d < self.r[seg]]] = False
        ok[self._inside(p) >= 0] = False
        return ok

    def gaps(self, p, q, far=True):
        """(gap (K,), at (K,)): for every obstacle (position in keep) the least distance of
        the polyline pieces p-q (k,2) to it minus its radius, and the piece index where it
        occurs. Exact for obstacles with a piece pair within PIECE + rmax + 1 mm; the others are
        over 1 mm (+ their radius) away: inf, unless no near obstacle comes within 1 mm, when
        they are measured one by one so that min(gap) is always the least gap (far=False: never,
        for callers that only need the negative gaps)."""
        K = len(self.keep)
        gap, at = np.full(K, np.inf), np.zeros(K, dtype=np.int64)
        if not K or not len(p):
            return gap, at
        own, seg, qa, qb = self._pairs(p, q, self.rmax + 1.0)
        if len(own):
            d = segment_distance(qa, qb, self.a[seg], self.b[seg]) - self.r[seg]
            o = np.lexsort((d, self.owner[seg]))
            first = o[np.r_[True, self.owner[seg][o][1:] != self.owner[seg][o][:-1]]]
            gap[self.owner[seg][first]] = d[first]
            at[self.owner[seg][first]] = own[first]
        ins = self._inside(p)
        for k in np.unique(ins[ins >= 0]):
            gap[k] = -self.keep[k].r
            at[k] = int(np.flatnonzero(ins == k)[0])
        if far and np.min(gap) > 1.0:   # no near obstacle is within 1 mm: measure the far ones
            far = np.flatnonzero(~np.isfinite(gap))
        else:                           # a far one's gap is > 1 mm, more than the least near one
            far = np.zeros(0, dtype=np.int64)
        for k in far:
            d = self.keep[k].distance(p, q)
            at[k] = int(np.argmin(d))
            gap[k] = float(d[at[k]]) - self.keep[k].r
        return gap, at
