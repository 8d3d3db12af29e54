"""Which kind of recompute a FormingSetup needs, the saved mesh to re-solve on, and the
session's recent meshes (an undo finds its earlier mesh without re-meshing).

Four kinds, the cheapest that gives the same answer (RecomputeKind, and said in StatusMessage):

* "full": tessellate the mold and solve. Needed when the mold's geometry or placement, the draw
  direction, the base face, the boundary mode, the frame (FrameMode, Margin, SheetWidth,
  SheetHeight), the mesh size, AllowUndercuts or the setup has no saved results.
* "re-solve": only Alpha, Tolerance or MaxIterations changed (e.g. a new Material): solve again
  on the saved FormedMesh, warm-started from the saved substrate (the previous map), without
  tessellating. The mesh's warnings, unreliable facets and quality numbers are kept.
* "results": nothing the map depends on changed (SheetThickness, SubstrateGap, a bare
  recompute): the stored map is kept (same SolveStamp, dependants need not recompute) and only
  the derived results and the display are rebuilt.
* "cached": a full recompute would be needed, but this session meshed the same inputs before
  (e.g. an undo of a mesh-size edit): that mesh (and its map, if solved with the same Alpha,
  Tolerance and MaxIterations, else a warm-started solve on it) is written back, not re-meshed.
  RecentMeshes keeps the last RECENT_MESHES meshes of each setup in memory (not saved).

The keys are sha1 digests saved with the setup (MeshKey, SolveKey, hidden), so this also holds
after reopening the file. A mold is identified by its shape's volume, area, centre of mass,
inertia matrix and face/edge/vertex counts in world coordinates (to 1e-9 relative): a change
of the geometry or its placement changes them.
"""

import hashlib

import numpy as np

from ImoldWorkbench.app.mold_analysis import ShapeMemo

MESH_PARAMETERS = ("BaseFace", "DrawDirection", "AllowUndercuts", "Boundary", "FrameMode",
                   "Margin", "SheetWidth", "SheetHeight", "MeshSize", "AdaptiveMesh")
SOLVE_PARAMETERS = ("Alpha", "Tolerance", "MaxIterations")
FULL, RESOLVE, RESULTS, CACHED = "full", "re-solve", "results", "cached"
NEW_MESH = (FULL, CACHED)     # kinds that write a different mesh into FormedMesh
KIND_TEXT = {FULL: "full recompute (tessellated and solved)",
             RESOLVE: "re-solved on the saved mesh (warm start, not re-meshed)",
             RESULTS: "results refreshed (the saved map kept)",
             CACHED: "mesh restored from this session's recent meshes (not re-meshed)"}
RECENT_MESHES = 4


def _rounded(x):
    x = float(x)
    if x == 0.0 or not np.isfinite(x):
        return repr(x)
    return "%.9e" % x


def shape_signature(shape):
    """A string that changes with the shape's geometry or placement (module docstring).
    Positions are quantised to 1e-9 of the part's size and inertias to 1e-9 of the largest:
    numerical noise (an off-diagonal inertia of 1e-10 mm^5) must not change it. (The bounding
    box is left out: OCCT's is loose until the shape has been triangulated.)"""
    size = max(float(shape.Area), 1e-300) ** 0.5
    com = shape.CenterOfMass if hasattr(shape, "CenterOfMass") else \
        shape.Solids[0].CenterOfMass
    parts = ["%d,%d,%d" % (len(shape.Faces), len(shape.Edges), len(shape.Vertexes)),
             _rounded(shape.Volume), _rounded(shape.Area)]
    parts += ["%.9f" % (c / size) for c in (com.x, com.y, com.z)]
    try:
        m = shape.MatrixOfInertia
        vals = [m.A11, m.A12, m.A13, m.A22, m.A23, m.A33]
        scale = max(abs(v) for v in vals) or 1.0
        parts += ["%.9f" % (v / scale) for v in vals]
    except Exception:   # a compound of solids has no single inertia: the rest suffices
        pass
    return ",".join(p.replace("-0.000000000", "0.000000000") for p in parts)


def _value(v):
    if isinstance(v, (tuple, list)):
        return "(" + ",".join(_value(x) for x in v) + ")"
    if isinstance(v, float):
        return _rounded(v)
    return repr(v)


_SIGNED = ShapeMemo()    # an unchanged mold (the rule) is not integrated again


def mesh_key(shape, params):
    """sha1 of everything the tessellation depends on (params: read_parameters' dict)."""
    h = hashlib.sha1(_SIGNED.get(shape, shape_signature).encode())
    for name in MESH_PARAMETERS:
        h.update(("%s=%s;" % (name, _value(params[name]))).encode())
    return h.hexdigest()


def solve_key(mesh, params):
    """sha1 of the mesh key and the solve parameters."""
    h = hashlib.sha1(mesh.encode())
    for name in SOLVE_PARAMETERS:
        h.update(("%s=%s;" % (name, _value(params[name]))).encode())
    return h.hexdigest()


def recompute_kind(obj, mesh, solve):
    """FULL, RESOLVE or RESULTS for setup ``obj`` given the current keys."""
    have = set(obj.PropertiesList)
    if "MeshKey" not in have or not obj.SolveStamp or obj.MeshKey != mesh:
        return FULL
    if obj.FormedMesh is None or obj.SubstrateMesh is None or \
            obj.FormedMesh.Mesh.CountFacets == 0:
        return FULL
    return RESULTS if obj.SolveKey == solve else RESOLVE


def adopt_saved_results(obj):
    """On opening a file saved before the keys existed (MeshKey empty) with results: take the
    saved meshes as made from the mold and parameters as they are now, when the parameters the
    map records (SolvedAlpha, SolvedBoundary, SolvedDrawDirection) still agree. So a file that
    was saved up to date keeps its map when it is recomputed: FreeCAD 1.0 marks every part of
    an older file as changed on opening, and re-meshing it with another gmsh/OCCT would change
    its numbers. True when the keys were set."""
    from ImoldWorkbench.app.mold_shape import mold_solid_shape
    from ImoldWorkbench.objects.forming_setup_parameters import read_parameters
    have = set(obj.PropertiesList)
    if "MeshKey" not in have or obj.MeshKey or not obj.SolveStamp or obj.FormedMesh is None:
        return False
    try:
        params = read_parameters(obj)
        d = np.asarray(params["DrawDirection"], dtype=float)
        solved_d = np.asarray(tuple(obj.SolvedDrawDirection), dtype=float)
        if abs(float(obj.SolvedAlpha) - params["Alpha"]) > 1e-12 or \
                obj.SolvedBoundary != params["Boundary"] or \
                not np.allclose(d / np.linalg.norm(d), solved_d / np.linalg.norm(solved_d),
                                atol=1e-12):
            return False
        key = mesh_key(mold_solid_shape(obj.Mold), params)
    except Exception:           # no mold, a bad parameter: the next recompute says why
        return False
    obj.MeshKey = key
    obj.SolveKey = solve_key(key, params)
    return True


class SavedMesh:
    """The saved mesh of a setup as tessellate_mold's FormedSurface would give it (the fields
    FormingSetup.compute reads): vertices (n,3), faces (m,3) (float32-rounded, as stored),
    uv (n,2) the saved substrate (the warm start), frame, quality (min_angle_p1_deg,
    warnings), undercuts (a list of that length), unreliable (m,) bool."""

    def __init__(self, obj):
        from ImoldWorkbench.objects.stored_map import get_forming_map
        fmap = get_forming_map(obj)     # cached in the session; read from the meshes once
        self.vertices, self.faces, self.uv = fmap.vertices, fmap.faces, fmap.uv
        sf = list(obj.SheetFrame)
        self.frame = tuple(sf) if len(sf) == 4 and obj.SolvedBoundary == "clamped" else None
        self.quality = {"min_angle_p1_deg": float(obj.MinAngleP1),
                        "warnings": [{"message": w} for w in obj.Warnings]}
        self.undercuts = [None] * int(obj.UndercutCount)
        mask = np.zeros(len(self.faces), dtype=bool)
        ids = np.asarray(list(obj.UnreliableFacets), dtype=np.int64)
        mask[ids[(ids >= 0) & (ids < len(self.faces))]] = True
        self.unreliable = mask
        self.mesh_seconds = float(obj.MeshSeconds)


class MeshSnapshot:
    """A mesh and its map as written by a recompute, with the fields SavedMesh has (vertices
    (n,3) mm and uv (n,2) mm float32-rounded as stored, faces (m,3), frame, quality, undercuts,
    unreliable (m,) bool, mesh_seconds) plus ``solutions``: {SolveKey: FormingMap}."""

    def __init__(self, fmap, frame, quality, undercut_count, unreliable, mesh_seconds):
        self.vertices, self.faces, self.uv = fmap.vertices, fmap.faces, fmap.uv
        self.frame = frame
        self.quality = {"min_angle_p1_deg": float(quality.get("min_angle_p1_deg", 0.0)),
                        "warnings": [dict(w) for w in quality.get("warnings", ())]}
        self.undercuts = [None] * int(undercut_count)
        self.unreliable = np.asarray(unreliable, dtype=bool).copy()
        self.mesh_seconds = float(mesh_seconds)
        self.solutions = {}


class RecentMeshes:
    """The last ``size`` meshes of one setup in this session, keyed by MeshKey (most recent
    last); each keeps the maps solved on it by SolveKey (at most ``size``)."""

    def __init__(self, size=RECENT_MESHES):
        self.size = int(size)
        self._items = {}

    def __len__(self):
        return len(self._items)

    def mesh(self, mkey):
        """The MeshSnapshot of MeshKey ``mkey`` or None."""
        return self._items.get(mkey)

    def solution(self, mkey, skey):
        """The FormingMap solved on mesh ``mkey`` with SolveKey ``skey`` or None."""
        snap = self._items.get(mkey)
        return None if snap is None else snap.solutions.get(skey)

    def remember(self, mkey, skey, snapshot_factory, fmap):
        """Keep map ``fmap`` (SolveKey ``skey``) on mesh ``mkey``; ``snapshot_factory()`` makes
        the MeshSnapshot when the mesh is new here. The oldest mesh goes beyond ``size``."""
        snap = self._items.pop(mkey, None)
        if snap is None:
            snap = snapshot_factory()
        self._items[mkey] = snap
        snap.solutions.pop(skey, None)
        snap.solutions[skey] = fmap
        while len(snap.solutions) > self.size:
            snap.solutions.pop(next(iter(snap.solutions)))
        while len(self._items) > self.size:
            self._items.pop(next(iter(self._items)))
