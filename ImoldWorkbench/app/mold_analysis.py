"""Mold analysis on the B-rep: the single solid, the base face on the forming table, the faces
the sheet can reach, the footprint and the clamp frame in sheet coordinates (mm).

Which mold faces belong to the formed surface S: the faces connected, across shared edges and
without crossing the base plane, to the base face's outer wire (free) or to the skirt (clamped).
Faces of a hollow underside (a cavity or pocket opened from the base) are never touched by the
sheet, so they are neither part of S nor reported as undercuts.
"""

import math

import numpy as np

import FreeCAD
import Part

from ImoldWorkbench.Solver.mesh import frame_basis
from ImoldWorkbench.app.tessellation_errors import TessellationError  # noqa: F401 (re-exported)


# A planar face counts as facing against d when its outward normal is within this angle of -d.
_BASE_ANGLE_TOL_DEG = 0.01


def unit_vector(draw_direction):
    try:
        d = np.asarray(draw_direction, dtype=float).reshape(3)
    except (TypeError, ValueError):
        raise TessellationError(f"draw direction must be a 3-vector, got {draw_direction!r}")
    n = float(np.linalg.norm(d))
    if not np.isfinite(n) or n == 0.0:
        raise TessellationError(f"draw direction must be a non-zero finite vector, got "
                                f"{tuple(float(x) for x in d)}")
    return d / n


def vec(a):
    return FreeCAD.Vector(float(a[0]), float(a[1]), float(a[2]))


def arr(v):
    return np.array([v.x, v.y, v.z], dtype=float)


class ShapeMemo:
    """A value computed per shape, kept for the last ``keep`` shapes: the same shape (isEqual:
    the same TShape, location and orientation) gets it again without recomputing. Holding a
    shape keeps its TShape alive, so no other shape can be mistaken for it. For what integrates
    over a B-spline-rich mold (Shape.Volume, inertia: 0.1-0.4 s on bench/molds.py's
    controller), asked for the same unchanged mold again and again."""

    def __init__(self, keep=4):
        self.keep = keep
        self.items = []          # (shape, value), newest last

    def get(self, shape, compute):
        """compute(shape), or its value from the last time for the same shape (a compute that
        raises stores nothing)."""
        for seen, value in self.items:
            if seen.isEqual(shape):
                return value
        value = compute(shape)
        self.items.append((shape, value))
        del self.items[:-self.keep]
        return value


# one tessellation validates the same shape several times (tessellation, find_base_face,
# detect_undercuts, sheet_frame, the formed shell)
_CHECKED = ShapeMemo()


def check_solid(shape):
    """The single solid of ``shape``; raises TessellationError for empty/no/several solids."""
    if shape is None or not hasattr(shape, "isNull"):
        raise TessellationError(f"mold must be a Part.Shape, got {type(shape).__name__}")
    if shape.isNull():
        raise TessellationError("mold shape is empty (null shape)")
    return _CHECKED.get(shape, _single_solid)


def _single_solid(shape):
    solids = shape.Solids
    if not solids:
        kind = shape.ShapeType
        raise TessellationError(f"mold has no solid (shape type {kind}, {len(shape.Faces)} "
                                f"faces); close it into a solid first")
    if len(solids) > 1:
        raise TessellationError(f"mold has {len(solids)} solids; fuse them into one solid")
    solid = solids[0]
    if len(shape.Faces) != len(solid.Faces):
        raise TessellationError(f"mold has {len(shape.Faces) - len(solid.Faces)} faces outside "
                                "its solid; use the solid alone")
    if not solid.Volume > 0:
        raise TessellationError(f"mold solid has non-positive volume ({solid.Volume:.6g} mm^3); "
                                "it is open or inside out")
    return solid


def model_size(shape):
    bb = shape.BoundBox
    return max(bb.DiagonalLength, 1e-9)


def is_planar(face):
    if isinstance(face.Surface, Part.Plane):
        return True
    try:
        return face.findPlane(1e-7) is not None
    except Exception:
        return False


def mid_normal(face):
    u0, u1, v0, v1 = face.ParameterRange
    return arr(face.normalAt(0.5 * (u0 + u1), 0.5 * (v0 + v1)))


def interior_point(face, deflection):
    """A point strictly inside ``face`` (the centroid of one triangle of its tessellation)."""
    pts, tris = face.tessellate(deflection)
    if not tris:
        raise TessellationError(f"face of area {face.Area:.6g} mm^2 could not be tessellated")
    # The largest triangle keeps the point well away from the face's edges.
    best, best_area = None, -1.0
    for a, b, c in tris:
        pa, pb, pc = arr(pts[a]), arr(pts[b]), arr(pts[c])
        area = 0.5 * np.linalg.norm(np.cross(pb - pa, pc - pa))
        if area > best_area:
            best, best_area = (pa + pb + pc) / 3.0, area
    return best


class EdgeTable:
    """Edges of a list of faces, identified by TShape + location (isSame), with their faces.

    One pass over the faces' edges (Shape.ancestorsOfType rebuilds a whole-shape map per call,
    which is quadratic on large STEP molds).
    """

    def __init__(self, faces):
        self._buckets = {}
        self.edges = []      # representative edge per id
        self.owners = []     # face indices per edge id
        self.face_edges = []  # edge ids per face
        for i, f in enumerate(faces):
            ids = []
            for e in f.Edges:
                k = self.id(e, add=True)
                if i not in self.owners[k]:
                    self.owners[k].append(i)
                ids.append(k)
            self.face_edges.append(ids)

    def id(self, edge, add=False):
        bucket = self._buckets.setdefault(edge.hashCode(), [])
        for k in bucket:
            if self.edges[k].isSame(edge):
                return k
        if not add:
            return None
        k = len(self.edges)
        self.edges.append(edge)
        self.owners.append([])
        bucket.append(k)
        return k

    def neighbours(self):
        nbrs = [set() for _ in self.face_edges]
        for own in self.owners:
            for a in own:
                nbrs[a].update(o for o in own if o != a)
        return nbrs


def connected_faces(nbrs, seeds):
    seen, stack = set(seeds), list(seeds)
    while stack:
        i = stack.pop()
        for j in nbrs[i]:
            if j not in seen:
                seen.add(j)
                stack.append(j)
    return seen


def base_level_faces(faces, d, level, tol):
    """Indices of planar faces lying in the base plane with outward normal -d."""
    cos_tol = math.cos(math.radians(_BASE_ANGLE_TOL_DEG))
    out = []
    for i, f in enumerate(faces):
        if not is_planar(f) or mid_normal(f) @ d > -cos_tol:
            continue
        # A plane perpendicular to d: one point gives its level.
        p = f.Vertexes[0].Point if f.Vertexes else f.CenterOfMass
        if abs(arr(p) @ d - level) <= tol:
            out.append(i)
    return out


def _bound(bb, n):
    """Upper bound of p.n over an axis-aligned box (FreeCAD BoundBox)."""
    return (max(n[0] * bb.XMin, n[0] * bb.XMax) + max(n[1] * bb.YMin, n[1] * bb.YMax)
            + max(n[2] * bb.ZMin, n[2] * bb.ZMax))


def _support(shape, n):
    """max over the shape of p.n (mm) for unit n (3,), exact for analytic geometry.

    Vertices first; then only edges and curved faces whose bounding box could beat them, each by
    its distance to a far plane (BRepExtrema). Planar faces reach their extremes on their edges,
    and measuring a plane parallel to the far plane is pathologically slow in OCCT.
    """
    best = max((float(arr(v.Point) @ n) for v in shape.Vertexes), default=-math.inf)
    bb = shape.BoundBox
    reach = bb.DiagonalLength + 10.0
    p0 = arr(bb.Center) + n * reach
    plane = Part.Plane(vec(p0), vec(n)).toShape(-2 * reach, 2 * reach, -2 * reach, 2 * reach)
    tol = 1e-9 * reach
    subs = list(shape.Edges) + [f for f in shape.Faces if not is_planar(f)]
    for sub in subs:
        if _bound(sub.BoundBox, n) <= best + tol:
            continue
        try:
            best = max(best, float(p0 @ n - sub.distToShape(plane)[0]))
        except Exception:  # fall back to sampling (within its deflection)
            if sub.ShapeType == "Edge":
                pts = sub.discretize(Deflection=reach * 1e-6)
            else:
                pts = sub.tessellate(reach * 1e-4)[0]
            best = max([best] + [float(arr(q) @ n) for q in pts])
    if not math.isfinite(best):
        raise TessellationError("shape has no geometry to measure")
    return best


def bbox_along(shape, d):
    """(min, max) of shape along unit direction d (mm)."""
    return -_support(shape, -d), _support(shape, d)


def reachable_faces(shape, d, base_index, level, tol):
    """Indices of the faces of ``shape`` the sheet can touch (see module docstring)."""
    faces = shape.Faces
    base_like = set(base_level_faces(faces, d, level, tol))
    base_like.add(base_index)
    table = EdgeTable(faces)
    nbrs = [n - base_like for n in table.neighbours()]
    seeds = set()
    for e in faces[base_index].OuterWire.Edges:
        k = table.id(e)
        if k is not None:
            seeds.update(o for o in table.owners[k] if o not in base_like)
    return sorted(connected_faces(nbrs, seeds)), sorted(base_like)


def _base_level(shape, base_index, d):
    return float(arr(shape.Faces[base_index].Vertexes[0].Point) @ d)


def check_base_index(shape, base_face_index, d):
    n = len(shape.Faces)
    if isinstance(base_face_index, bool) or not isinstance(base_face_index, (int, np.integer)):
        raise TessellationError(f"base face index must be an int, got {base_face_index!r}")
    i = int(base_face_index)
    if not 0 <= i < n:
        raise TessellationError(f"base face index {i} out of range: mold has {n} faces "
                                f"(Face1..Face{n} are indices 0..{n - 1})")
    f = shape.Faces[i]
    if not is_planar(f):
        raise TessellationError(f"base face Face{i + 1} is not planar "
                                f"({type(f.Surface).__name__})")
    dot = float(mid_normal(f) @ d)
    if dot > -math.cos(math.radians(_BASE_ANGLE_TOL_DEG)):
        raise TessellationError(f"base face Face{i + 1} does not face against the draw direction "
                                f"(outward normal . d = {dot:.4f}, expected -1)")
    level = _base_level(shape, i, d)
    lo, _ = bbox_along(shape, d)
    tol = 1e-6 * model_size(shape) + 1e-7
    if lo < level - max(tol, 1e-4):
        raise TessellationError(f"mold extends {level - lo:.4g} mm below the plane of base face "
                                f"Face{i + 1}; the base must be the lowest face")
    return i, level


def find_base_face(shape, draw_direction=(0, 0, 1)):
    """Index into shape.Faces of the base face: planar, outward normal = -d, lowest along d.

    Among equally low candidates the largest wins. Raises TessellationError when the shape has no
    (single) solid or no such face (e.g. a sphere).
    """
    d = unit_vector(draw_direction)
    check_solid(shape)
    cos_tol = math.cos(math.radians(_BASE_ANGLE_TOL_DEG))
    tol = 1e-6 * model_size(shape) + 1e-7
    best, closest = None, None
    for i, f in enumerate(shape.Faces):
        if not is_planar(f):
            continue
        dot = float(mid_normal(f) @ d)
        if closest is None or dot < closest[0]:
            closest = (dot, i)
        if dot > -cos_tol:
            continue
        level = _base_level(shape, i, d)
        key = (round(level / tol), -f.Area)
        if best is None or key < best[0]:
            best = (key, i)
    if best is None:
        near = ""
        if closest is not None:   # say how far off the best candidate is (a tilted mold)
            off = math.degrees(math.acos(max(-1.0, min(1.0, -closest[0]))))
            near = (f" (the closest, Face{closest[1] + 1}, is {off:.3g} deg off; at most "
                    f"{_BASE_ANGLE_TOL_DEG:g} deg)")
        raise TessellationError(
            f"no base face: the mold has no planar face whose outward normal points against the "
            f"draw direction {tuple(round(float(x), 6) for x in d)}{near}; give it a flat bottom "
            f"or pick the base face")
    i = best[1]
    check_base_index(shape, i, d)
    return i


def footprint(shape, d):
    """Bounding box (umin, umax, vmin, vmax) of the mold projected onto the sheet plane (mm)."""
    e1, e2, _ = frame_basis(d)
    return (-_support(shape, -e1), _support(shape, e1), -_support(shape, -e2), _support(shape, e2))


def sheet_frame(shape, base_face_index, draw_direction=(0, 0, 1), margin=None, sheet=None):
    """Clamp frame (umin, umax, vmin, vmax) in sheet coordinates (mm, Solver.frame_basis).

    Centred on the bounding box of the mold's footprint (its projection onto the sheet plane;
    for an undercut-free mold that is the base face). ``sheet=(W, H)`` (mm along e1, e2) wins over
    ``margin`` (mm beyond the footprint on every side). Raises TessellationError if neither is
    given, if margin <= 0, or if the sheet is not larger than the footprint.
    """
    d = unit_vector(draw_direction)
    check_solid(shape)
    check_base_index(shape, base_face_index, d)
    umin, umax, vmin, vmax = footprint(shape, d)
    fw, fh = umax - umin, vmax - vmin
    cu, cv = 0.5 * (umin + umax), 0.5 * (vmin + vmax)
    if sheet is not None:
        try:
            w, h = (float(x) for x in sheet)
        except (TypeError, ValueError):
            raise TessellationError(f"sheet must be (width, height) in mm, got {sheet!r}")
        if not (np.isfinite(w) and np.isfinite(h)):
            raise TessellationError(f"sheet size must be finite, got {w} x {h} mm")
        if w <= fw or h <= fh:
            raise TessellationError(f"sheet {w:g} x {h:g} mm is not larger than the mold's "
                                    f"footprint {fw:.4g} x {fh:.4g} mm")
    elif margin is not None:
        try:
            mg = float(margin)
        except (TypeError, ValueError):
            raise TessellationError(f"margin must be a number in mm, got {margin!r}")
        if not np.isfinite(mg) or mg <= 0:
            raise TessellationError(f"margin must be > 0 mm, got {mg:g}")
        w, h = fw + 2 * mg, fh + 2 * mg
    else:
        raise TessellationError("give a margin (mm) or a sheet size (W, H) for the clamp frame")
    return (cu - 0.5 * w, cu + 0.5 * w, cv - 0.5 * h, cv + 0.5 * h)
