"""Exact planar pieces of sheet triangles on the formed part: the STEP export's fallback where a
B-spline face cannot follow the formed mesh closely enough (a fold of the strip on the sheet, a
sharp crease). Units mm; sheet (u, v) are the substrate's.

``cut_and_map`` cuts sheet triangles along every substrate mesh edge and maps each piece with
its triangle's weights (exact: the forming map is affine in each triangle); ``planar_shell``
turns them into a Part shell whose coplanar pieces are merged into as few planar faces as
possible (the pieces of one mesh triangle are coplanar, so are those of a flat region).
"""

import numpy as np

from ImoldWorkbench.app.freecad_env import ensure_freecad
from ImoldWorkbench.app.step_strip import signed_area

FreeCAD = ensure_freecad()

AREA_TOL = 1e-6            # relative: the planar pieces must cover their sheet triangles
WELD = 1e-7                # mm: pieces' corners closer than this on the sheet are one point


class _MeshCells:
    """Uniform grid of the substrate triangles' bounding boxes (candidate search)."""

    def __init__(self, fmap):
        uv, f = fmap.uv, fmap.faces
        self.uv, self.faces, self.xyz = uv, f, fmap.vertices
        tri = uv[f]
        self.lo, self.hi = tri.min(axis=1), tri.max(axis=1)
        self.cell = max(float(np.median(np.max(self.hi - self.lo, axis=1))), 1e-6)
        self.origin = self.lo.min(axis=0)
        i0 = np.floor((self.lo - self.origin) / self.cell).astype(np.int64)
        i1 = np.floor((self.hi - self.origin) / self.cell).astype(np.int64)
        self.cells = {}
        for t in range(len(f)):
            for cx in range(i0[t, 0], i1[t, 0] + 1):
                for cy in range(i0[t, 1], i1[t, 1] + 1):
                    self.cells.setdefault((cx, cy), []).append(t)

    def candidates(self, lo, hi):
        i0 = np.floor((lo - self.origin) / self.cell).astype(np.int64)
        i1 = np.floor((hi - self.origin) / self.cell).astype(np.int64)
        found = set()
        for cx in range(i0[0], i1[0] + 1):
            for cy in range(i0[1], i1[1] + 1):
                found.update(self.cells.get((cx, cy), ()))
        if not found:
            return np.zeros(0, dtype=np.int64)
        c = np.fromiter(found, dtype=np.int64)
        ok = np.all(self.lo[c] <= hi, axis=1) & np.all(self.hi[c] >= lo, axis=1)
        return c[ok]


_CELLS = {}


def _cells(fmap):
    key = id(fmap)
    hit = _CELLS.get(key)
    if hit is None or hit[0] is not fmap:
        _CELLS.clear()                       # one map at a time (an export uses one setup)
        hit = (fmap, _MeshCells(fmap))
        _CELLS[key] = hit
    return hit[1]


def _clip(subject, clip):
    """Sutherland-Hodgman: the convex polygon subject (list of (2,)) clipped by the
    counter-clockwise triangle clip (3,2)."""
    poly = subject
    for k in range(3):
        a, b = clip[k], clip[(k + 1) % 3]
        ex, ey = b[0] - a[0], b[1] - a[1]
        if not poly:
            break
        side = [ex * (q[1] - a[1]) - ey * (q[0] - a[0]) for q in poly]
        out = []
        for i in range(len(poly)):
            j = i - 1
            pi, pj, si, sj = poly[i], poly[j], side[i], side[j]
            if si >= 0:
                if sj < 0:
                    out.append(pj + (pi - pj) * (sj / (sj - si)))
                out.append(pi)
            elif sj >= 0:
                out.append(pj + (pi - pj) * (sj / (sj - si)))
        poly = out
    return poly


def _to_3d_in(cells, t, pts):
    """Points (k,2) inside substrate triangle t mapped with its barycentric weights: (k,3)."""
    a, b, c = cells.uv[cells.faces[t]]
    m = np.array([[b[0] - a[0], c[0] - a[0]], [b[1] - a[1], c[1] - a[1]]])
    st = np.linalg.solve(m, (np.asarray(pts) - a).T).T
    bary = np.column_stack([1.0 - st.sum(axis=1), st])
    return bary @ cells.xyz[cells.faces[t]]


def cut_and_map(fmap, triangles2d, what):
    """The sheet triangles (s,3,2), counter-clockwise, cut along the substrate mesh edges and
    mapped onto the formed surface: (points3d (n,3), points2d (n,2), triangles (t,3)).
    ValueError naming ``what`` when part of them lies off the sheet."""
    cells = _cells(fmap)
    tri_uv = cells.uv[cells.faces]
    sign = np.sign(signed_area(tri_uv))
    pieces2, pieces3 = [], []
    covered = 0.0
    for tri in triangles2d:
        lo, hi = tri.min(axis=0), tri.max(axis=0)
        for t in cells.candidates(lo, hi):
            clip = tri_uv[t] if sign[t] >= 0 else tri_uv[t][::-1]
            poly = _clip([tri[0], tri[1], tri[2]], clip)
            if len(poly) < 3:
                continue
            poly = np.array(poly)
            area = 0.5 * float(np.sum(poly[:, 0] * np.roll(poly[:, 1], -1)
                                      - np.roll(poly[:, 0], -1) * poly[:, 1]))
            if area <= 1e-12:
                continue
            covered += area
            pieces2.append(poly)
            pieces3.append(_to_3d_in(cells, t, poly))
    total = float(np.sum(signed_area(np.asarray(triangles2d))))
    if total <= 0:
        raise ValueError("%s has zero area on the sheet" % what)
    if covered < total * (1 - AREA_TOL):
        centres = np.asarray(triangles2d).mean(axis=1)
        face, _bary = fmap.locate_2d(np.vstack([centres, np.asarray(triangles2d).reshape(-1, 2)]))
        bad = np.vstack([centres, np.asarray(triangles2d).reshape(-1, 2)])[face < 0]
        at = (" near (%.3f, %.3f)" % tuple(bad[0])) if len(bad) else ""
        raise ValueError("%s leaves the sheet%s: %.4g of its %.4g mm2 lie on the formed part"
                         % (what, at, covered, total))
    if covered > total * (1 + AREA_TOL):
        raise ValueError("%s lies where the forming map folds (its sheet area is covered "
                         "%.4g times): recompute or check the forming setup" % (what,
                                                                                covered / total))
    p2 = np.vstack(pieces2)
    p3 = np.vstack(pieces3)
    start = np.cumsum([0] + [len(q) for q in pieces2])
    tris = np.array([(s, s + i, s + i + 1) for s, q in zip(start, pieces2)
                     for i in range(1, len(q) - 1)], dtype=np.int64)
    # weld the pieces' shared corners (found on the sheet, where the cut was made)
    key = np.round(p2 / WELD).astype(np.int64)
    _u, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    inverse = np.asarray(inverse).reshape(-1)
    tris = inverse[tris]
    p3, p2 = p3[first], p2[first]
    d1, d2 = p3[tris[:, 1]] - p3[tris[:, 0]], p3[tris[:, 2]] - p3[tris[:, 0]]
    keep = (np.linalg.norm(np.cross(d1, d2), axis=1) > 1e-12) & \
        (tris[:, 0] != tris[:, 1]) & (tris[:, 1] != tris[:, 2]) & (tris[:, 0] != tris[:, 2])
    return p3, p2, tris[keep]


def vec(p):
    """FreeCAD.Vector of a (3,) point."""
    return FreeCAD.Vector(float(p[0]), float(p[1]), float(p[2]))


def planar_shell(points3, tris, what, merge=True):
    """A Part shell of the triangles tris (t,3) over points3 (n,3) mm (welded at 1e-7 mm), its
    coplanar neighbours merged into one planar face each when ``merge``."""
    import Part
    shape = Part.Shape()
    shape.makeShapeFromMesh(([vec(p) for p in points3], [tuple(int(i) for i in t)
                                                           for t in tris]), 1e-7)
    if shape.isNull() or not shape.Faces:
        raise ValueError("%s: no faces could be made on the formed part" % what)
    if merge and len(shape.Faces) > 1:
        merged = shape.removeSplitter()
        if not merged.isNull() and merged.Faces and merged.isValid():
            shape = merged
    shells = shape.Shells
    return shells[0] if len(shells) == 1 else shape
