"""Step 3 of the router (Solver/routing.py): the least-cost lattice path made into few control
points and pulled taut. Sheet (printed, 2D) mm; ``fm`` the FormingMap, ``g`` its RouteGraph
(exact segment costing, median mesh edge h), ``keep`` the KeepoutSet of the call.

shortcuts: greedy straight shortcuts of the lattice path (N,2): i -> j is accepted when it
stays on the sheet, keeps every clearance, its strain stays within max(limit, the strain of
the part it replaces) and its cost is no higher.

tighten: the control points then move while that holds and the cost drops, until the
polyline is locally taut: corners end on the clearance zones' edges, wherever among the many
equal-cost lattice paths the search started (see tighten's docstring).
"""

import numpy as np

from .routing_geometry import cross2 as _cross

MAX_CANDIDATES = 32     # shortcut targets tested at once in a gap
GAIN_MIN = 1e-5        # smallest relative cost gain worth a move
TIGHTEN_ROUNDS = 24     # batched control-point moves (odd and even points alternate)


def shortcuts(fm, g, pts, C, smax, keep, limit, penalty):
    """Indices into pts (N,2) of the greedy shortcut control points (0 ... N-1)."""
    n = len(pts)

    def accept(i, js):
        P = np.repeat(pts[i][None], len(js), axis=0)
        on, sm, cost = g.segments(fm, P, pts[js], limit, penalty)
        budget = np.maximum.accumulate(smax[i:])[js - i - 1]
        ok = on & (sm <= np.maximum(budget, limit) + 1e-12)
        ok &= cost <= (C[js] - C[i]) * (1 + 1e-9) + 1e-12
        ok[ok] = keep.clear(P[ok], pts[js[ok]])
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


def _toward(b, a, dist):
    """Points (k,2) ``dist`` (k,) mm from b towards a along b-a (k,2), stopping at a."""
    d = a - b
    L = np.linalg.norm(d, axis=1)
    return b + (np.minimum(dist, L) / np.maximum(L, 1e-300))[:, None] * d


def _drop_collinear(ctrl, budget, step):
    """Remove interior control points lying on their neighbours' chord (within 1e-6 mm); a
    merged segment's strain budget (k-1,) is the largest of its parts'. Never two neighbours
    in one pass: each test holds only while both neighbours stay (two points that coincide
    are each on the chord of the other and its far neighbour, and dropping both put the
    path straight through a pad on the IME panel)."""
    while len(ctrl) > 2:
        ac, ab = ctrl[2:] - ctrl[:-2], ctrl[1:-1] - ctrl[:-2]
        t = np.einsum("ij,ij->i", ab, ac)
        on = (np.abs(_cross(ac, ab)) < 1e-6 * np.linalg.norm(ac, axis=1)) & (t >= 0) & \
            (t <= np.einsum("ij,ij->i", ac, ac))
        on[1:] &= ~on[:-1]
        if not on.any():
            break
        kept = np.flatnonzero(np.r_[True, ~on, True])
        ctrl, budget, step = ctrl[kept], np.maximum.reduceat(budget, kept[:-1]), step[kept]
    return ctrl, budget, step


def tighten(fm, g, ctrl, budget, keep, limit, penalty):
    """Lower the cost of the control polyline (k,2) by moving its interior points: a batched
    compass search (8 directions, step h, doubled after a move up to 4h, divided by 4 after a
    failure down to h/64) plus steps of 1/4 .. 1 towards the neighbours' chord and slides of
    one step along each of the point's two segments, odd and even points alternating so that
    each moves with its neighbours fixed. A move must keep both its segments acceptable as
    shortcuts (on the sheet, clear, strain within ``budget`` (k-1,) per segment and within
    max(limit, their strain before the move)) and lower their cost. Points reaching the
    chord are dropped.

    The slides are what makes the result a property of the sheet, not of the lattice path the
    search happened to pick among its many equal-cost ones: a corner whose segment rests on a
    clearance zone cannot move in any compass direction (each turns that segment into the
    zone) nor towards the chord, so it stayed wherever the shortcuts left it, up to 10 mm
    from the taut corner. Sliding along the resting segment keeps that segment clear (a part
    of it) and shortens the path (triangle inequality), so the corner glides to the taut
    position against the obstacle, as a pulled string does."""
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
        slide = np.stack([_toward(b, a, step[ks]), _toward(b, c, step[ks])], axis=1)
        cand = np.concatenate([b[:, None], b[:, None] + step[ks][:, None, None] * unit,
                               b[:, None] + tau[None, :, None] * to[:, None], slide], axis=1)
        nc = cand.shape[1]                   # candidate 0: stay (the cost to beat)
        B, A_, C_ = cand.reshape(-1, 2), np.repeat(a, nc, axis=0), np.repeat(c, nc, axis=0)
        n = len(B)
        on, sm, cost = g.segments(fm, np.vstack([A_, B]), np.vstack([B, C_]), limit, penalty)
        tot = (cost[:n] + cost[n:]).reshape(-1, nc)
        # A move may not raise the worst strain of the two segments above the limit, nor
        # above what they already have: the budget allows what the replaced lattice steps
        # had, and a slide that trades length for a short piece over the limit costs less
        # (the barrier is finite) but turns a passing route into a failing one.
        worst = np.maximum(sm[:n], sm[n:]).reshape(-1, nc)
        cap = np.minimum(np.maximum(budget[ks - 1], budget[ks]),
                         np.maximum(worst[:, 0], limit))
        ok = (on[:n] & on[n:] & (worst.ravel() <= np.repeat(cap, nc) + 1e-12))
        ok = ok.reshape(-1, nc) & (tot < tot[:, :1] * (1.0 - GAIN_MIN))
        ok[:, 0] = False
        idx = np.flatnonzero(ok.ravel())
        if len(idx):
            clear = keep.clear(A_[idx], B[idx]) & keep.clear(B[idx], C_[idx])
            ok.ravel()[idx[~clear]] = False
        tot = np.where(ok, tot, np.inf)
        best = np.argmin(tot, axis=1)
        moved = np.isfinite(tot[np.arange(len(ks)), best])
        ctrl[ks[moved]] = cand[np.flatnonzero(moved), best[moved]]
        step[ks[~moved]] /= 4.0
        step[ks[moved]] = np.minimum(2.0 * step[ks[moved]], 4.0 * g.h)   # speed up a glide
    return _drop_collinear(ctrl, budget, step)[0]
