"""Why a route is impossible (Solver/routing.py): the obstacles that close every way between
the two endpoints, and how narrow the best gap between them is. Sheet (printed, 2D) mm.

When the lattice search finds no path, the nodes reached from the start and those reached
from the end are two separate regions. The blocked nodes bordering a region lie in the
clearance zones (radius r + lattice margin) of the obstacles walling it in; an obstacle whose
zone borders both regions is part of the wall between them, and so is the sheet edge when
off-sheet nodes border both. Between two wall obstacles i, j the route's centre line needs
r_i + r_j mm (width/2 + each one's clearance); their exact distance D_ij (segment distances,
routing_geometry) says how far the best gap is from letting the route through: the widest
gap is the largest D_ij - r_i - r_j among the pairs whose zones meet at the lattice's
resolution (the pairs that can be part of one continuous wall).
"""

import itertools

import numpy as np
from scipy.ndimage import binary_dilation

from .routing_geometry import segment_distance

MAX_NAMES = 6           # wall obstacles named in a message


def _border(reach):
    """(nodes (wx, wy) bool next to (8-neighbourhood) but outside the reached region reach,
    whether reach touches the window's rim): the rim is the sheet's edge where the window is
    the whole lattice (which spans the sheet's bounding box), and a region walled in inside a
    smaller window never touches it (the search widens the window first)."""
    pad = binary_dilation(np.pad(reach, 1), np.ones((3, 3), dtype=bool))
    rim = bool(pad[0].any() or pad[-1].any() or pad[:, 0].any() or pad[:, -1].any())
    return pad[1:-1, 1:-1] & ~reach, rim


def _pair_distance(a, b):
    """Exact distance between the Keepouts a and b (0 where one's point is inside the other)."""
    d = float(segment_distance(a.a[:, None], a.b[:, None], b.a[None], b.b[None]).min())
    if (a.region and a.contains(b.poly[:1])[0]) or (b.region and b.contains(a.poly[:1])[0]):
        return 0.0
    return d


def walls_between(lat, box, kset, reach_s, reach_e, margin):
    """Message tail naming the obstacles (of KeepoutSet kset) whose clearance zones border
    both the start's reached nodes reach_s and the end's reach_e ((wx, wy) bool in the window
    ``box`` of Lattice lat; ``margin`` the lattice's largest node margin mm) and the widest gap
    between two of them; "" when none is found."""
    i0, i1, j0, j1 = box
    face = lat.face.reshape(lat.shape)[i0:i1, j0:j1]
    sides = []
    for reach in (reach_s, reach_e):
        border, rim = _border(reach)
        gi, gj = np.nonzero(border)
        P = lat.xy(gi + i0, gj + j0)
        near = set()
        for k, o in enumerate(kset.keep):
            inside = (P >= o.lo - margin).all(axis=1) & (P <= o.hi + margin).all(axis=1)
            if inside.any() and (o.distance(P[inside], P[inside]) <= o.r + margin + 1e-9).any():
                near.add(k)
        sides.append((near, rim or bool((face[gi, gj] < 0).any())))
    wall = sorted(sides[0][0] & sides[1][0])
    edge = sides[0][1] and sides[1][1]
    if not wall and not edge:
        return ""
    names = [kset.keep[k].label for k in wall[:MAX_NAMES]]
    names += [f"{len(wall) - MAX_NAMES} more"] if len(wall) > MAX_NAMES else []
    names += ["the sheet edge"] if edge else []
    out = "; closed by " + ", ".join(names)
    best = None
    for i, j in itertools.combinations(wall, 2):
        a, b = kset.keep[i], kset.keep[j]
        if np.any(a.lo - b.hi > 2 * margin + lat.pitch) or \
                np.any(b.lo - a.hi > 2 * margin + lat.pitch):
            continue                        # zones far apart: not one wall
        D = _pair_distance(a, b)
        gap = D - a.r - b.r
        if gap < 2 * margin + lat.pitch and (best is None or gap > best[0]):
            best = (gap, D, a, b)
    if best is not None:
        gap, D, a, b = best
        out += (f"; the widest gap between two of them ({a.label} and {b.label}) is {D:.4g} "
                f"mm, the route needs {a.r + b.r:.4g} mm there (width/2 + clearance to each)")
        if gap >= 0:
            out += " and fits it, but not on the routing lattice's nodes"
    return out
