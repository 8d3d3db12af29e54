"""A trace's printed strip on the formed part as few B-spline faces as the tolerance allows (the
STEP export's ribbons). Units mm; sheet (u, v) are the substrate's.

The strip (mitred sides left, right (k,2), paired vertex by vertex) is first untangled: where
the centre line bends tighter than width/2 the inner side's offset loops back across itself (a
swallowtail outside the printed area); the loop is cut at its crossing. Its *stations* are
pairs of points on the two sides, the ends of straight rulings (see ``stations``). A piece of
the strip between two stations is a degree (1, 1) B-spline face whose u runs along the ribbon
(mm of the centre line) and v across it, its poles sheet points mapped onto the formed mesh,
bands and rows halved until every sample lies within STEP_TOL / 2 (then a 5 x 5 check per cell
within STEP_TOL).

``ribbon_shell`` tries the whole strip as one face first. Where that fails (near a point of the
formed mesh no ruling can follow, e.g. a sharp crease's corner, one face would need more than
MAX_POLES_PER_MM poles per mm), the strip is cut in two and each part tried again: at a
*straight* station if there is one (its ruling lies on a mesh edge, so its image is the same
straight segment for both parts), else at any station, both parts then getting rows where that
ruling crosses mesh edges (so both boundaries are its exact image). Either way the shell stays
watertight. A one-band part that still fails is made of exact planar pieces (cut along the mesh
edges, merged per plane). The faces are sewn into one shell.
"""

import numpy as np

from ImoldWorkbench.app.freecad_env import ensure_freecad
from ImoldWorkbench.app.step_grid import (CHECK, MAX_POLES_PER_MM, MAX_REFINE, MERGE, STEP_TOL,
                                          deviation, exact_cells, map_points, surface, worst)
from ImoldWorkbench.app.step_planar import cut_and_map, planar_shell
from ImoldWorkbench.app.step_strip import ccw
from ImoldWorkbench.Solver.curves import substrate_index

FreeCAD = ensure_freecad()

LOOP_REACH = 4.0           # x width: a side's self-crossing this close along it is a bend's loop


# ------------------------------------------------------------------------------ untangling

def _cross2(a, b):
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def untangle_side(side, centre, width, closed=False):
    """side (k,2) with every local loop cut out: where segments i and j > i + 1, at most
    LOOP_REACH * width apart along the centre line (k,2), cross at X, vertices i+1..j all
    become X (the vertex count stays, so the pairing with the other side holds)."""
    s = np.array(side, dtype=float)
    k = len(s)
    nseg = k if closed else k - 1
    if nseg < 3:
        return s
    c = np.vstack([centre, centre[:1]]) if closed else centre
    ds = np.diff(np.vstack([s, s[:1]]) if closed else s, axis=0)
    if not np.any(np.sum(ds * np.diff(c, axis=0), axis=1) < 0):
        return s                    # a loop has a segment running backwards; none has
    cum = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(c, axis=0), axis=1))]
    reach = LOOP_REACH * float(width)
    i = 0
    while i < nseg - 2:
        a, b = s[i], s[(i + 1) % k]
        j = np.arange(i + 2, nseg - (1 if closed and i == 0 else 0))
        j = j[cum[j] - cum[i + 1] <= reach]
        if not len(j):
            i += 1
            continue
        p, q = s[j], s[(j + 1) % k]
        d, e = b - a, q - p
        den = _cross2(d[None], e)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = _cross2(p - a, e) / den
            u = _cross2(p - a, d[None]) / den
        hit = np.flatnonzero((np.abs(den) > 1e-14) & (t > 1e-12) & (t < 1 - 1e-12)
                             & (u > 1e-12) & (u < 1 - 1e-12))
        if not len(hit):
            i += 1
            continue
        first = hit[np.argmin(t[hit])]      # the printed outline turns at the first crossing
        s[i + 1:j[first] + 1] = a + t[first] * d
        i = int(j[first])
    return s


# ------------------------------------------------------------------------------ stations

def stations(fmap, left, right, closed, what):
    """(gL, gR, straight) (n,): stations, both non-decreasing (segment index + fraction along
    the left / right side), the ends of straight rulings: the strip's ends; every mesh edge
    crossing the whole strip (``straight``: its ruling lies on the edge, so between two of them
    with no mesh vertex inside the strip the band lies in one triangle); every vertex of either
    side and every other crossing of a side with a mesh edge, paired along the monotone line
    through the former. ValueError when a side crosses the sheet's boundary."""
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
    ok = kr >= np.maximum.accumulate(kr)          # a monotone pairing (guards a fold)
    ks, kr = ks[ok], kr[ok]
    v = np.arange(1, nseg, dtype=float)
    only_l, only_r = np.r_[v, gl[~in_l]], np.r_[v, gr[~in_r]]
    gL = np.r_[ks, only_l, np.interp(only_r, kr, ks)]
    gR = np.r_[kr, np.interp(only_l, ks, kr), only_r]
    straight = np.r_[np.ones(len(ks), dtype=bool), np.zeros(len(only_l) + len(only_r), bool)]
    order = np.lexsort((~straight, gR, gL))
    gL, gR, straight = gL[order], gR[order], straight[order]
    same = np.r_[False, (np.diff(gL) <= 1e-12) & (np.diff(gR) <= 1e-12)]
    return gL[~same], gR[~same], straight[~same]


# ------------------------------------------------------------------------------ one piece

class _Strip:
    """The untangled strip: sides (k,2), centre arclength per segment, what it is called."""

    def __init__(self, fmap, left, right, closed, what):
        self.fmap, self.left, self.right, self.closed, self.what = fmap, left, right, closed, what
        self.k = len(left)
        self.nseg = self.k if closed else self.k - 1
        centre = 0.5 * (left + right)
        nxt = centre[(np.arange(self.nseg) + 1) % self.k]
        self.seglen = np.linalg.norm(nxt - centre[:self.nseg], axis=1)
        self.cum = np.r_[0.0, np.cumsum(self.seglen)]

    def at(self, g, side):
        """Points (n,2) at stations g (n,) on side, and their centre-line arclength u (n,)."""
        s = np.minimum(np.floor(g).astype(np.int64), self.nseg - 1)
        t = g - s
        return side[s] + t[:, None] * (side[(s + 1) % self.k] - side[s]), \
            self.cum[s] + t * self.seglen[s]

    def fit(self, gL, gR, vf, tol=STEP_TOL):
        """(P3 (n,r,3), u (n,), vf (r,)) of the piece between the stations gL, gR (n,) (rows at
        fractions vf from the right side to the left, refined), or None when it needs more
        than MAX_POLES_PER_MM poles per mm or the pairing folds. Cells in one mesh triangle
        (exact) and bands found close enough in an earlier round are not sampled again; the
        final 5 x 5 check samples every cell that is not exact."""
        fmap, what = self.fmap, self.what
        known = np.zeros(len(gL) - 1, dtype=bool)      # bands already within tol/2 (these vf)
        for _round in range(MAX_REFINE):
            (L, uL), (R, uR) = self.at(gL, self.left), self.at(gR, self.right)
            u = 0.5 * (uL + uR)
            keep = np.r_[True, np.diff(u) > MERGE]          # stations closer than MERGE: one
            keep[-2:] = (keep[-2] and keep[-1], True)       # (the end station stays)
            if not keep.all():
                gL, gR, L, R, u = gL[keep], gR[keep], L[keep], R[keep], u[keep]
                known = np.zeros(len(u) - 1, dtype=bool)
            if len(u) < 2 or np.any(np.diff(u) <= MERGE):
                return None
            if len(u) * len(vf) > MAX_POLES_PER_MM * max(u[-1] - u[0], 1.0):
                return None
            P2 = R[:, None, :] + vf[None, :, None] * (L - R)[:, None, :]
            P3 = map_points(fmap, P2, what)
            exact = exact_cells(fmap, P2)
            d_u, d_v, d_in = worst(fmap, P2, P3, exact | known[:, None])
            if max(d_u.max(), d_v.max(), d_in.max()) <= 0.5 * tol:     # then check 5 x 5
                ok = deviation(fmap, P2, P3, *CHECK, skip=exact).max() <= tol
                return (P3, u, vf) if ok else None
            if d_v.max() > 0.5 * tol:                       # rulings too far off: more rows
                mid = 0.5 * (vf[:-1] + vf[1:])
                vf = np.sort(np.r_[vf, mid[(d_v > 0.5 * tol).any(axis=0)]])
                known[:] = False
                continue
            bad = (np.maximum(d_u, d_in) > 0.5 * tol).any(axis=1)
            # a halved band is two new ones; the others keep their stations and results
            known = np.repeat(~bad, np.where(bad, 2, 1))
            gL = np.sort(np.r_[gL, 0.5 * (gL[:-1] + gL[1:])[bad]])
            gR = np.sort(np.r_[gR, 0.5 * (gR[:-1] + gR[1:])[bad]])
        return None

    def planar(self, gL, gR):
        """Exact planar pieces (a Part shell) of the strip between the stations gL, gR (n,):
        the quads between consecutive stations, cut along the mesh edges."""
        L, R = self.at(gL, self.left)[0], self.at(gR, self.right)[0]
        tri = np.concatenate([np.stack([R[:-1], R[1:], L[1:]], axis=1),
                              np.stack([R[:-1], L[1:], L[:-1]], axis=1)])
        d1, d2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
        tri = tri[np.abs(_cross2(d1, d2)) > 1e-12]
        p3, _p2, t = cut_and_map(self.fmap, ccw(tri), self.what)
        return planar_shell(p3, t, self.what)

    def ruling_fractions(self, gl, gr):
        """Fractions (r,) along the ruling between stations gl, gr (right side to left) where
        it crosses mesh edges: rows there make its image exact, so two pieces (or a piece and
        planar pieces) meeting on it share the same boundary."""
        idx = substrate_index(self.fmap)
        L = self.at(np.array([gl]), self.left)[0]
        R = self.at(np.array([gr]), self.right)[0]
        _s, _e, t, _w = idx.crossings(R, L, np.zeros(1, dtype=bool))
        return t[(t > 1e-9) & (t < 1 - 1e-9)]


# ------------------------------------------------------------------------------ the ribbon

def _pieces(strip, gL, gR, straight, closed):
    """[(a, b, grid or None)]: the stations 0..n-1 cut into pieces, each fitted (None: planar
    pieces). A failed piece is halved at the straight station nearest its middle, else at the
    middle station; a one-band piece that fails is planar. A cut on a ruling that is not
    straight (and a closed ribbon's seam) adds rows where that ruling crosses mesh edges to
    both pieces."""
    out = []
    last = len(gL) - 1
    forced = {}

    def rows(s):
        if s not in forced:
            forced[s] = strip.ruling_fractions(gL[s], gR[s])
        return forced[s]
    cuts = {0, last} if closed else set()
    todo = [(0, last)]
    while todo:
        a, b = todo.pop()
        vf = np.unique(np.r_[0.0, 1.0] if a not in cuts and b not in cuts else np.r_[
            0.0, 1.0, *(rows(s) for s in (a, b) if s in cuts)])
        grid = strip.fit(gL[a:b + 1], gR[a:b + 1], vf)
        if grid is not None or b - a < 2:
            out.append((a, b, grid))
            continue
        g = 0.5 * (gL + gR)
        mid = 0.5 * (g[a] + g[b])
        inner = np.flatnonzero(straight[a + 1:b]) + a + 1
        if not len(inner):
            inner = np.arange(a + 1, b)
        cut = int(inner[np.argmin(np.abs(g[inner] - mid))])
        if not straight[cut]:
            cuts.add(cut)
        todo += [(cut, b), (a, cut)]
    out.sort(key=lambda x: x[0])
    merged = []                             # consecutive planar pieces: one set of planes
    for a, b, grid in out:
        if grid is None and merged and merged[-1][2] is None:
            merged[-1] = (merged[-1][0], b, None)
        else:
            merged.append((a, b, grid))
    return merged


def ribbon_shell(fmap, left, right, width, closed, what):
    """(Part shell, B-spline face count, planar face count) of the strip between the sides
    left, right (k,2) (see the module docstring); u of every face is mm along the centre
    line, v mm across (0 at the right side, width at the left)."""
    import Part
    centre = 0.5 * (left + right)
    left = untangle_side(left, centre, width, closed)
    right = untangle_side(right, centre, width, closed)
    strip = _Strip(fmap, left, right, closed, what)
    gL, gR, straight = stations(fmap, left, right, closed, what)
    w = float(width)
    if closed:
        whole = strip.fit(gL, gR, np.array([0.0, 1.0]))
        if whole is not None:
            P3, u, vf = whole
            return Part.Shell([Part.Face(surface(P3, u, vf * w, uperiodic=True))]), 1, 0
    pieces = _pieces(strip, gL, gR, straight, closed)
    faces, n_flat = [], 0
    for a, b, grid in pieces:
        if grid is not None:
            P3, u, vf = grid
            faces.append(Part.Face(surface(P3, u, vf * w)))
        else:
            flat = strip.planar(gL[a:b + 1], gR[a:b + 1]).Faces
            faces += flat
            n_flat += len(flat)
    shell = Part.Shell(faces)
    if len(faces) > 1:
        shell.sewShape()                    # (BRepBuilderAPI_Sewing at 1e-6 mm)
        if shell.ShapeType != "Shell":
            shells = shell.Shells
            shell = shells[0] if len(shells) == 1 else shell
    return shell, len(faces) - n_flat, n_flat
