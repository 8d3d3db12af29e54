"""Degree (1, 1) B-spline pole grids on the formed part and how far they stray from it (the
STEP export's ribbons and pads). Units mm; sheet (u, v) are the substrate's.

A grid is P2 (nu,nv,2) sheet points with their images P3 (nu,nv,3) on the formed mesh; its face
is the bilinear patch of P3 in every cell, the formed surface there is the forming map of the
bilinear patch of P2. ``worst``/``deviation`` measure the 3D distance between the two at sample
fractions of each cell; ``surface`` builds the Part.BSplineSurface.
"""

import numpy as np

from ImoldWorkbench.app.freecad_env import ensure_freecad

FreeCAD = ensure_freecad()

STEP_TOL = 0.005           # mm: every ribbon and pad face stays this close to the formed mesh
MERGE = 1e-6               # mm: stations of a ribbon closer than this along it are one
MAX_REFINE = 30            # refinement rounds of a grid (each halves the cells too far off)
MAX_POLES = 20000          # a pad needing a finer grid is made of planar pieces instead
MAX_POLES_PER_MM = 200     # ... and so is a ribbon piece needing more poles per mm of its length

_AREAS = {}


def _areas_2d(fmap):
    """fmap.areas_2d(), computed once per map (every grid round asks for it)."""
    hit = _AREAS.get(id(fmap))
    if hit is None or hit[0] is not fmap:
        _AREAS.clear()                       # one map at a time (an export uses one setup)
        hit = (fmap, fmap.areas_2d())
        _AREAS[id(fmap)] = hit
    return hit[1]


# ------------------------------------------------------------------------------ B-spline grids

def map_points(fmap, pts2, what, extend=False):
    """Sheet points (..., 2) on the formed surface (..., 3). Off the sheet: ValueError, or with
    ``extend`` the affine map of a triangle at the nearest mesh vertex (grid corners outside a
    pad near the sheet's edge). ValueError for a point in an inverted (folded) triangle."""
    p = pts2.reshape(-1, 2)
    face, bary = fmap.locate_2d(p)
    for q in np.flatnonzero(face < 0):
        if not extend:
            raise ValueError("%s leaves the sheet near (%.3f, %.3f)" % (what, p[q, 0], p[q, 1]))
        v = int(np.argmin(np.sum((fmap.uv - p[q]) ** 2, axis=1)))
        f = int(np.flatnonzero(np.any(fmap.faces == v, axis=1))[0])
        a, b, c = fmap.uv[fmap.faces[f]]
        st = np.linalg.solve(np.column_stack([b - a, c - a]), p[q] - a)
        face[q], bary[q] = f, (1.0 - st.sum(), st[0], st[1])
    folded = np.flatnonzero(_areas_2d(fmap)[face] <= 0.0)
    if len(folded):
        raise ValueError("%s lies where the forming map folds (near (%.3f, %.3f) on the sheet): "
                         "recompute or check the forming setup" % ((what,) + tuple(p[folded[0]])))
    out = np.einsum("kj,kjd->kd", bary, fmap.vertices[fmap.faces[face]])
    return out.reshape(pts2.shape[:-1] + (3,))


def exact_cells(fmap, P2):
    """(nu-1, nv-1) bool: cells of the grid P2 (nu,nv,2) whose four corners lie in one
    substrate triangle. Their bilinear patch lies in it too, where the map is affine, so the
    face is exact there and sampling them is skipped."""
    c = np.stack([P2[:-1, :-1], P2[1:, :-1], P2[1:, 1:], P2[:-1, 1:]], axis=2).reshape(-1, 4, 2)
    face, _bary = fmap.locate_2d(c.mean(axis=1))
    tri = fmap.uv[fmap.faces[np.maximum(face, 0)]]                  # (m,3,2)
    m = np.stack([tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]], axis=2)   # (m,2,2)
    det = m[:, 0, 0] * m[:, 1, 1] - m[:, 0, 1] * m[:, 1, 0]
    d = c - tri[:, None, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        s = (d[..., 0] * m[:, None, 1, 1] - d[..., 1] * m[:, None, 0, 1]) / det[:, None]
        t = (d[..., 1] * m[:, None, 0, 0] - d[..., 0] * m[:, None, 1, 0]) / det[:, None]
    inside = (s >= -1e-9) & (t >= -1e-9) & (s + t <= 1 + 1e-9)
    return (inside.all(axis=1) & (face >= 0)).reshape(P2.shape[0] - 1, P2.shape[1] - 1)


def deviation(fmap, P2, P3, fa, fb, skip=None, groups=None):
    """(nu-1, nv-1): per cell of the grid P2 (nu,nv,2) with image P3 (nu,nv,3), the largest
    distance, over the sample fractions (fa, fb), between the bilinear patch of P3 (the face)
    and the formed surface at the same sheet point (the patch of P2, mapped); 0 for the cells
    where ``skip`` ((nu-1, nv-1) bool, see exact_cells) is True. With ``groups`` (sample
    counts summing to len(fa)) one such array per group of consecutive samples."""
    a = np.asarray(fa, dtype=float)[None, :, None]
    b = np.asarray(fb, dtype=float)[None, :, None]
    todo = np.ones((P2.shape[0] - 1, P2.shape[1] - 1), dtype=bool) if skip is None else ~skip
    ends = np.cumsum([0] + list(groups or [len(fa)]))
    out = [np.zeros(todo.shape) for _g in ends[1:]]
    if todo.any():
        def patch(P):
            c00, c10 = P[:-1, :-1][todo][:, None], P[1:, :-1][todo][:, None]
            c01, c11 = P[:-1, 1:][todo][:, None], P[1:, 1:][todo][:, None]
            return (1 - a) * (1 - b) * c00 + a * (1 - b) * c10 + (1 - a) * b * c01 + a * b * c11
        x2, x3 = patch(P2), patch(P3)
        face, bary = fmap.locate_2d(x2.reshape(-1, 2))
        exact = np.full((len(face), 3), np.nan)
        ok = face >= 0
        exact[ok] = np.einsum("kj,kjd->kd", bary[ok], fmap.vertices[fmap.faces[face[ok]]])
        err = np.nan_to_num(np.linalg.norm(x3 - exact.reshape(x3.shape), axis=-1), nan=0.0)
        for o, i, j in zip(out, ends[:-1], ends[1:]):
            o[todo] = err[:, i:j].max(axis=-1)
    return out if groups else out[0]


_Q = (0.25, 0.5, 0.75)
_ALONG_U, _ALONG_V = (_Q, (0.0,) * 3), ((0.0,) * 3, _Q)     # a cell's v = 0 / u = 0 edge
_INNER = tuple(np.array(np.meshgrid(_Q, _Q)).reshape(2, -1))
_ALL = tuple(np.r_[_ALONG_U[k], _ALONG_V[k], _INNER[k]] for k in (0, 1))
CHECK = tuple(np.array(np.meshgrid(*[np.linspace(0.1, 0.9, 5)] * 2)).reshape(2, -1))


def worst(fmap, P2, P3, skip=None):
    """Cell deviations (each (nu-1, nv-1)) at the middle of its first row (the last row too)
    and of its first column (the last column too), 3 each, and at 3 x 3 inner points (cells
    where ``skip`` is True: 0). The first-row, first-column and inner samples of all cells
    are one pass (one point location)."""
    d_u, d_v, d_in = deviation(fmap, P2, P3, _ALL[0], _ALL[1], skip=skip, groups=(3, 3, 9))
    sr = None if skip is None else skip[:, -1:]
    sc = None if skip is None else skip[-1:]
    d_u[:, -1:] = np.maximum(d_u[:, -1:], deviation(fmap, P2[:, :-3:-1], P3[:, :-3:-1],
                                                     *_ALONG_U, skip=sr))
    d_v[-1:] = np.maximum(d_v[-1:], deviation(fmap, P2[:-3:-1], P3[:-3:-1], *_ALONG_V,
                                              skip=sc))
    return d_u, d_v, d_in


def surface(P3, uk, vk, uperiodic=False):
    """Degree (1, 1) Part.BSplineSurface with the pole grid P3 (nu,nv,3) at knots uk, vk (u
    periodic: the last pole row repeats the first and is left out)."""
    import Part
    rows = P3[:-1] if uperiodic else P3
    poles = [[FreeCAD.Vector(*map(float, q)) for q in row] for row in rows]
    um = [1] * len(uk) if uperiodic else [2] + [1] * (len(uk) - 2) + [2]
    s = Part.BSplineSurface()
    s.buildFromPolesMultsKnots(poles, um, [2] + [1] * (len(vk) - 2) + [2],
                               [float(x) for x in uk], [float(x) for x in vk],
                               bool(uperiodic), False, 1, 1)
    return s

