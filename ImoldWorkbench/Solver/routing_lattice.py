"""The router's search graph (Solver/routing.py): a regular 8-connected lattice over the sheet,
fine enough for the clearances, with per-call keep-out masks and a per-call search window.
Sheet (printed, 2D) mm throughout; node (i, j) sits at lo + pitch (i, j), flat id i ny + j.

Per map and pitch (Lattice, cached while the map lives): the triangle of every node (a
vectorised scan of every triangle's bounding box, -1 off the sheet) and the table eps (m,4) of
every triangle's directional strain |A_t u_k| - 1 along the four lattice directions u_k
(A_t the 3x2 Jacobian uv -> S, exact inside the triangle).

Edge cost: length x (penalty(eps at its first node's triangle) + penalty(eps at its second
node's triangle)) / 2, the trapezoid rule on the piecewise-constant penalty. Exact when both
nodes lie in one triangle (then the whole edge does); otherwise the error is at most length x
(largest - smallest penalty of the triangles the edge crosses) / 2, and only edges within one
edge length (pitch sqrt 2) of a mesh edge have it. The search graph only seeds the route: the
shortcuts, control-point moves and the verification that follow cost every segment exactly.

Pitch (lattice_pitch): (width/2 + clearance)/2 rounded down to a power of sqrt 2 (so nearby
widths share a lattice), at least sqrt(sheet box area / MAX_NODES).

Per call:
- Window: an edge costs at least pmin x its length (pmin the least penalty, 1 for
  strain_penalty), so every path of cost <= C lies in the ellipse |x - s| + |x - e| <= C / pmin.
  Only the nodes in it take part; Dijkstra stops at C. A path found is then the least-cost one
  of the whole lattice; when none is found C grows until the ellipse covers the sheet.
- Masks: a node is blocked for an edge class when it lies within r + m of an obstacle (m =
  half the class's edge length: pitch/2 axis-parallel, pitch/sqrt 2 diagonal), so an edge
  between two unblocked nodes keeps r everywhere (each of its points is within m of a node).
  Edges with a node within r + m but both nodes beyond r are checked exactly (the router's
  KeepoutSet.clear), so a corridor is open on the lattice when a row of nodes fits in it,
  not only when it is a pitch or more wider than the clearance needs.
  Each obstacle boundary segment is a capsule of radius r + m; its intersection with every
  lattice row is one interval (the capsule is convex: the hull of its two end discs' and its
  slab's intervals), filled node by node. Region interiors are filled by a point-in-polygon
  test of the nodes of their bounding box. Cost O(nodes covered), not O(obstacles x edges).
"""

import math
import time
import weakref

import numpy as np

from .placement import points_in_polygon
from .strain import affine_maps

DIRS = np.array([[1, 0], [0, 1], [1, 1], [-1, 1]])     # undirected 8-connectivity (i, j) steps
MAX_NODES = 1_500_000
BATCH = 2_000_000


def lattice_pitch(fmap, width, clearance):
    """Lattice pitch (mm) for a route of ``width`` and ``clearance`` mm on fmap (module doc)."""
    p = 0.5 * (0.5 * width + clearance)
    p = 2.0 ** (math.floor(2.0 * math.log2(p) + 1e-9) / 2.0) if p > 0 else 0.0
    box = np.ptp(fmap.uv, axis=0)
    return max(p, math.sqrt(float(box[0] * box[1]) / MAX_NODES))


def face_raster(uv, F, lo, s, shape):
    """Triangle id (nx*ny,) int32 of every lattice node lo + s (i, j) (-1 off the sheet)."""
    nx, ny = shape
    tri = uv[F]                                              # (m,3,2)
    i0 = np.maximum(np.ceil((tri.min(axis=1) - lo) / s - 1e-9).astype(np.int64), 0)
    i1 = np.minimum(np.floor((tri.max(axis=1) - lo) / s + 1e-9).astype(np.int64),
                    [nx - 1, ny - 1])
    cnt = np.maximum(i1 - i0 + 1, 0)
    tot = cnt[:, 0] * cnt[:, 1]
    face = np.full(nx * ny, -1, dtype=np.int32)
    a, e1, e2 = tri[:, 0], tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / (e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    starts = np.r_[0, np.cumsum(tot)]
    b0 = 0
    while b0 < len(F):                 # triangles in batches of about BATCH candidate nodes
        b1 = min(max(int(np.searchsorted(starts, starts[b0] + BATCH, side="right")) - 1,
                     b0 + 1), len(F))
        t = np.repeat(np.arange(b0, b1), tot[b0:b1])
        loc = np.arange(len(t)) - np.repeat(starts[b0:b1] - starts[b0], tot[b0:b1])
        cj = np.maximum(cnt[t, 1], 1)
        ii, jj = i0[t, 0] + loc // cj, i0[t, 1] + loc % cj
        dx, dy = lo[0] + s * ii - a[t, 0], lo[1] + s * jj - a[t, 1]
        l1 = (dx * e2[t, 1] - dy * e2[t, 0]) * inv[t]
        l2 = (dy * e1[t, 0] - dx * e1[t, 1]) * inv[t]
        ok = (l1 >= -1e-9) & (l2 >= -1e-9) & (l1 + l2 <= 1 + 1e-9)
        face[ii[ok] * ny + jj[ok]] = t[ok]
        b0 = b1
    return face


class Lattice:
    """Per-map lattice at ``pitch`` mm: lo (2,), shape (nx, ny), face (nx*ny,) int32, eps
    (m,4) directional strains per triangle, step lengths (4,) mm, build ``seconds``."""

    def __init__(self, fmap, pitch, A=None):
        t0 = time.perf_counter()
        uv, F = fmap.uv, fmap.faces
        self.pitch = p = float(pitch)
        self.lo = uv.min(axis=0)
        self.shape = tuple(int(v) for v in np.floor(np.ptp(uv, axis=0) / p + 1e-9) + 1)
        self.face = face_raster(uv, F, self.lo, p, self.shape)
        A = affine_maps(uv, fmap.vertices, F, np.arange(len(F))) if A is None else A
        unit = DIRS / np.linalg.norm(DIRS, axis=1)[:, None]
        self.eps = np.linalg.norm(np.einsum("mij,kj->mki", A, unit), axis=2) - 1.0   # (m,4)
        self.step = p * np.linalg.norm(DIRS, axis=1)
        self.seconds = time.perf_counter() - t0

    def xy(self, i, j):
        """Sheet points (k,2) of nodes (i, j)."""
        return self.lo + self.pitch * np.column_stack([i, j]).astype(float)

    def window(self, s, e, reach):
        """Index box (i0, i1, j0, j1) of the ellipse |x - s| + |x - e| <= reach around the
        endpoints s, e (2,) (reach inf: the whole lattice) and whether it is the whole."""
        nx, ny = self.shape
        if not math.isfinite(reach):
            return (0, nx, 0, ny), True
        a, f = 0.5 * reach, 0.5 * float(np.linalg.norm(e - s))
        b = math.sqrt(max(a * a - f * f, 0.0))
        c, th = 0.5 * (s + e), math.atan2(*(e - s)[::-1])
        half = np.array([math.hypot(a * math.cos(th), b * math.sin(th)),
                         math.hypot(a * math.sin(th), b * math.cos(th))]) + self.pitch
        i0, j0 = np.maximum(np.floor((c - half - self.lo) / self.pitch), 0).astype(int)
        i1, j1 = np.minimum(np.ceil((c + half - self.lo) / self.pitch) + 1,
                            [nx, ny]).astype(int)
        return (i0, i1, j0, j1), bool(i0 == 0 and j0 == 0 and i1 == nx and j1 == ny)

    def masks(self, kset, box, margins):
        """Blocked nodes of the window box per margin (one (wx, wy) bool array per margin):
        within r + margin of an obstacle of kset (a KeepoutSet) or inside a region."""
        i0, i1, j0, j1 = box
        wx, wy = i1 - i0, j1 - j0
        p, lo = self.pitch, self.lo
        out = [np.zeros(wx * wy, dtype=bool) for _ in margins]
        if not len(kset):
            return [m.reshape(wx, wy) for m in out]
        wlo, whi = lo + p * np.array([i0, j0]), lo + p * np.array([i1 - 1, j1 - 1])
        a, b, r = kset.a, kset.b, kset.r
        for m, blk in zip(margins, out):
            R = r + m + 1e-9
            sel = np.flatnonzero(np.all(np.minimum(a, b) - R[:, None] <= whi, axis=1) &
                                 np.all(np.maximum(a, b) + R[:, None] >= wlo, axis=1))
            if len(sel):
                self._fill_capsules(blk, a[sel], b[sel], R[sel], box)
        for k in kset.regions:                       # region interiors: all margins
            poly = kset.keep[k].poly
            ilo = np.maximum(np.ceil((poly.min(axis=0) - lo) / p), [i0, j0]).astype(int)
            ihi = np.minimum(np.floor((poly.max(axis=0) - lo) / p), [i1 - 1, j1 - 1]).astype(int)
            if np.any(ihi < ilo):
                continue
            gi, gj = np.meshgrid(np.arange(ilo[0], ihi[0] + 1), np.arange(ilo[1], ihi[1] + 1),
                                 indexing="ij")
            gi, gj = gi.ravel(), gj.ravel()
            ins = points_in_polygon(self.xy(gi, gj), poly)
            flat = (gi[ins] - i0) * wy + (gj[ins] - j0)
            for blk in out:
                blk[flat] = True
        return [m.reshape(wx, wy) for m in out]

    def _fill_capsules(self, blk, a, b, R, box):
        """Set blk (wx*wy,) at the window nodes within R (k,) of segments a-b (k,2)."""
        i0, i1, j0, j1 = box
        wy = j1 - j0
        p, lo = self.pitch, self.lo
        jlo = np.maximum(np.ceil((np.minimum(a[:, 1], b[:, 1]) - R - lo[1]) / p), j0)
        jhi = np.minimum(np.floor((np.maximum(a[:, 1], b[:, 1]) + R - lo[1]) / p), j1 - 1)
        n = np.maximum(jhi - jlo + 1, 0).astype(np.int64)
        k = np.repeat(np.arange(len(a)), n)
        j = jlo.astype(np.int64)[k] + np.arange(len(k)) - np.repeat(np.cumsum(n) - n, n)
        y = lo[1] + p * j
        A, B, Rk = a[k], b[k], R[k]
        lo_x, hi_x = np.full(len(k), np.inf), np.full(len(k), -np.inf)
        for c in (A, B):                            # the two end discs
            h2 = Rk * Rk - (y - c[:, 1]) ** 2
            h = np.sqrt(np.maximum(h2, 0.0))
            lo_x = np.where(h2 >= 0, np.minimum(lo_x, c[:, 0] - h), lo_x)
            hi_x = np.where(h2 >= 0, np.maximum(hi_x, c[:, 0] + h), hi_x)
        d = B - A
        L = np.hypot(d[:, 0], d[:, 1])
        ok = L > 1e-12
        u = d / np.where(ok, L, 1.0)[:, None]
        dy = y - A[:, 1]
        s_lo, s_hi = np.full(len(k), -np.inf), np.full(len(k), np.inf)
        # slab: |n . (P - A)| <= R with n = (-u_y, u_x), and 0 <= u . (P - A) <= L
        for cx, c0, lim0, lim1 in ((-u[:, 1], u[:, 0] * dy, -Rk, Rk), (u[:, 0], u[:, 1] * dy,
                                                                      0.0 * L, L)):
            # lim0 <= cx (x - A_x) + c0 <= lim1
            big = np.abs(cx) > 1e-12
            with np.errstate(divide="ignore", invalid="ignore"):
                t0, t1 = (lim0 - c0) / cx, (lim1 - c0) / cx
            lo1 = np.where(big, A[:, 0] + np.minimum(t0, t1), -np.inf)
            hi1 = np.where(big, A[:, 0] + np.maximum(t0, t1), np.inf)
            never = ~big & ((c0 < lim0) | (c0 > lim1))
            s_lo = np.where(never, np.inf, np.maximum(s_lo, lo1))
            s_hi = np.where(never, -np.inf, np.minimum(s_hi, hi1))
        slab = ok & (s_lo <= s_hi)
        lo_x = np.where(slab, np.minimum(lo_x, s_lo), lo_x)
        hi_x = np.where(slab, np.maximum(hi_x, s_hi), hi_x)
        ia = np.maximum(np.ceil((lo_x - lo[0]) / p), i0)
        ib = np.minimum(np.floor((hi_x - lo[0]) / p), i1 - 1)
        good = np.isfinite(ia) & np.isfinite(ib) & (ib >= ia)
        ia, ib, j = ia[good].astype(np.int64), ib[good].astype(np.int64), j[good]
        m = ib - ia + 1
        rows = np.repeat(np.arange(len(ia)), m)
        i = ia[rows] + np.arange(len(rows)) - np.repeat(np.cumsum(m) - m, m)
        blk[(i - i0) * wy + (j[rows] - j0)] = True

    def edges(self, box, usable, blocked, pen):
        """Candidate edges of the window box: (a, b) local node ids (wx*wy numbering),
        weights, unsure (bool: to be checked exactly). usable (wx, wy) bool nodes taking part,
        blocked [exact, axis, diagonal] (wx, wy) masks (margin 0 and the two edge classes'),
        pen (m,4) penalty per triangle and direction. An edge between two nodes free at its
        class's margin is clear (module docstring); one between nodes free only at margin 0
        may be, and is returned as unsure: without them a corridor narrower than its
        clearance plus up to a pitch on either side had no lattice path, found or not by
        where the nodes happened to fall across it."""
        i0, i1, j0, j1 = box
        wx, wy = i1 - i0, j1 - j0
        face = self.face.reshape(self.shape)[i0:i1, j0:j1]
        ids = np.arange(wx * wy).reshape(wx, wy)
        ra, rb, rw, ru = [], [], [], []
        exact = usable & ~blocked[0]
        for k, (di, dj) in enumerate(DIRS):
            sa = (slice(max(0, -di), wx - max(0, di)), slice(max(0, -dj), wy - max(0, dj)))
            sb = (slice(max(0, di), wx - max(0, -di)), slice(max(0, dj), wy - max(0, -dj)))
            sure = usable & ~blocked[1 if k < 2 else 2]
            live = exact[sa] & exact[sb]
            fa, fb = face[sa][live], face[sb][live]
            ra.append(ids[sa][live])
            rb.append(ids[sb][live])
            rw.append(0.5 * self.step[k] * (pen[fa, k] + pen[fb, k]))
            ru.append(~(sure[sa] & sure[sb])[live])
        return (np.concatenate(ra), np.concatenate(rb), np.concatenate(rw),
                np.concatenate(ru))


_LATTICES = weakref.WeakKeyDictionary()


def lattice(fmap, pitch, A=None):
    """The Lattice of fmap at ``pitch`` mm, built once and cached while the map lives."""
    per = _LATTICES.setdefault(fmap, {})
    if pitch not in per:
        per[pitch] = Lattice(fmap, pitch, A)
    return per[pitch]


def has_lattice(fmap, pitch):
    """True when the Lattice of fmap at ``pitch`` is built."""
    return pitch in _LATTICES.get(fmap, {})
