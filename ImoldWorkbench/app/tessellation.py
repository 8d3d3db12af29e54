"""From a mold solid to the formed surface S: base face, undercuts, clamp frame, shell, mesh.

FreeCAD-side (FreeCAD/Part, gmsh when meshing; never Qt). Lengths in mm. The stages live in
mold_analysis (1, 3), undercuts (2), formed_shell (4), gmsh_mesher (5, gmsh in a child process:
gmsh_process) and mesh_resolution (6); their public names are re-exported here.

Pipeline (``tessellate_mold`` runs it):
1. ``find_base_face``: the planar face lying on the forming table (outward normal = -d, lowest).
2. ``detect_undercuts``: faces a straight draw along d cannot reach (outward normal points down).
3. ``sheet_frame``: clamp frame (umin, umax, vmin, vmax) in sheet coordinates (Solver.frame_basis).
4. ``build_formed_shell``: mold faces except the base, plus (clamped) the flat skirt out to the
   frame. The skirt comes from ``sheet.generalFuse([mold])`` so it shares edges with the mold
   (separately made faces would not, and the mesh would fall apart at the seam).
5. ``mesh_shell``: gmsh (OCC kernel, Frontal-Delaunay), adaptive by default (``mesh_size`` the
   finest size, on curvature and near feature curves, graded to a coarser size on flat regions)
   or uniform; welded, consistently oriented triangles with normals toward +d.
6. ``small_features`` / ``resolution_report``: B-rep features of the shell below the mesh
   resolution and triangles under the quality bar become warnings (quality["warnings"]) and
   the per-triangle mask FormedSurface.unreliable.

"""

import time
from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from ImoldWorkbench.app import progress
from ImoldWorkbench.app.formed_shell import BOUNDARY_MODES, build_formed_shell
from ImoldWorkbench.app.gmsh_process import GmshCrashed
from ImoldWorkbench.app.gmsh_mesher import MAX_TRIANGLES, mesh_shell
from ImoldWorkbench.app.mesh_resolution import (mesh_quality,  # noqa: F401
                                               resolution_report, small_features)
from ImoldWorkbench.app.mold_analysis import (TessellationError, check_base_index, check_solid,
                                              find_base_face, footprint, model_size,
                                              sheet_frame, unit_vector, vec)
from ImoldWorkbench.app.undercuts import DEFAULT_UNDERCUT_TOL_DEG, detect_undercuts

__all__ = ["TessellationError", "FormedSurface", "find_base_face", "detect_undercuts",
           "sheet_frame", "footprint", "build_formed_shell", "mesh_shell", "tessellate_mold",
           "mesh_quality", "small_features", "resolution_report", "BOUNDARY_MODES",
           "MAX_TRIANGLES"]


@dataclass
class FormedSurface:
    """Meshed formed surface S.

    vertices (n,3) mm; faces (m,3) int, normals toward +draw_direction; frame (umin, umax, vmin,
    vmax) in sheet coordinates (None in free mode); base_face index into shape.Faces; undercuts
    list of dicts (see detect_undercuts; empty unless allow_undercuts); quality dict (triangles,
    vertices, min_angle_p1_deg, frac_min_angle_ge_20, min_angle_deg, mesh_seconds, adaptive,
    stages: {stage: wall seconds}, ...,
    warnings: list of dicts kind/message/point (see resolution_report), unreliable_triangles);
    unreliable (m,) bool: triangles whose numbers are unreliable (minimum angle under 20 deg or
    within half a mesh size of a feature below the mesh resolution); None = all reliable.
    """
    vertices: np.ndarray
    faces: np.ndarray
    frame: Optional[tuple]
    base_face: int
    undercuts: list = field(default_factory=list)
    quality: dict = field(default_factory=dict)
    boundary: str = "clamped"
    draw_direction: tuple = (0.0, 0.0, 1.0)
    mesh_size: float = 2.0
    unreliable: Optional[np.ndarray] = None


def _face_namer(shape):
    """where(point) -> "Face4" / "Face2/Face4" (mold faces at the point) or "the skirt"."""
    import Part
    tol = 1e-6 * model_size(shape) + 1e-7

    def where(point):
        v = Part.Vertex(vec(np.asarray(point, dtype=float)))
        names = ["Face%d" % (i + 1) for i, f in enumerate(shape.Faces)
                 if f.distToShape(v)[0] <= tol]
        return "/".join(names[:3]) if names else "the skirt"
    return where


def _crash_message(exc, shell, shape, mesh_size, count=3):
    """A gmsh crash's message naming the shell face (and the mold face under it) gmsh was
    meshing, plus the shell's smallest features: the usual cause is a sliver of a face far
    below the mesh size that gmsh cannot close a 1D loop around."""
    where = _face_namer(shape)
    text = [str(exc)]
    ent = getattr(exc, "entity", None)
    items = shell.Faces if ent and ent[0] == 2 else shell.Edges if ent else []
    if ent and 1 <= ent[1] <= len(items):
        item = items[ent[1] - 1]
        p = item.CenterOfMass
        try:   # a curved face's centre of mass lies off it
            p = item.distToShape(_part_vertex(p))[1][0][0]
        except Exception:
            pass
        size = "%.3g mm^2" % item.Area if ent[0] == 2 else "%.3g mm long" % item.Length
        text.append("it was meshing %s of the shell (%s, %s) on %s at (%.2f, %.2f, %.2f) mm"
                    % ("face %d" % ent[1] if ent[0] == 2 else "edge %d" % ent[1],
                       type(item.Surface if ent[0] == 2 else item.Curve).__name__, size,
                       where((p.x, p.y, p.z)), p.x, p.y, p.z))
    feats = small_features(shell, mesh_size, ratio=1.0)[:count]
    if feats:
        text.append("the smallest features of the shell: " + "; ".join(
            "%s %s of %.3g mm at (%.2f, %.2f, %.2f) mm" % (
                where(f["point"]), "a face" if f["kind"] == "narrow face" else "an edge",
                f["size_mm"], *f["point"]) for f in feats))
    text.append("remove or enlarge that feature in the mold")
    return "; ".join(text)


def _part_vertex(p):
    import Part
    return Part.Vertex(p)


class _Stages:
    """Wall seconds per pipeline stage: ``lap(name)`` closes the stage running since the last
    lap; ``seconds`` is {name: seconds} in pipeline order."""

    def __init__(self):
        self.seconds = {}
        self._t = time.perf_counter()

    def lap(self, name):
        t = time.perf_counter()
        self.seconds[name] = self.seconds.get(name, 0.0) + (t - self._t)
        self._t = t


def tessellate_mold(shape, mesh_size=2.0, boundary="clamped", margin=20.0, sheet=None,
                    draw_direction=(0, 0, 1), base_face=None, allow_undercuts=False,
                    undercut_tol_deg=DEFAULT_UNDERCUT_TOL_DEG, adaptive=True, threads=None):
    """Mold solid -> meshed formed surface (FormedSurface).

    ``base_face``: index into shape.Faces (default: find_base_face). Undercuts raise
    TessellationError naming the face and its location unless ``allow_undercuts`` (then they are
    listed in .undercuts). clamped: skirt to a frame from ``sheet`` (W, H) mm or ``margin`` mm.
    ``adaptive`` (default): ``mesh_size`` is the finest size, on curvature and near feature
    curves, graded to a coarser size on flat regions and the skirt (gmsh_session.ADAPTIVE_*);
    False: uniform.
    ``threads``: gmsh threads (None: one). quality["stages"]: wall seconds of each stage (base,
    undercuts, frame, shell, mesh, weld_orient, validation). Raises TessellationError unless the
    mesh is one welded component with one boundary loop.
    """
    if boundary not in BOUNDARY_MODES:
        raise TessellationError(f"boundary must be one of {BOUNDARY_MODES}, got {boundary!r}")
    t0 = time.perf_counter()
    clock = _Stages()
    d = unit_vector(draw_direction)
    check_solid(shape)
    base = find_base_face(shape, d) if base_face is None else base_face
    base, _ = check_base_index(shape, base, d)
    clock.lap("base")
    # the pre-mesh OCCT steps run on this thread: let the GUI paint and see Esc between them
    progress.waiting("undercuts")
    undercuts = detect_undercuts(shape, d, base, tol_deg=undercut_tol_deg)
    clock.lap("undercuts")
    progress.waiting("undercuts")
    if undercuts and not allow_undercuts:
        u = undercuts[0]
        x, y, z = u["point"]
        more = f" (and {len(undercuts) - 1} more faces)" if len(undercuts) > 1 else ""
        raise TessellationError(
            f"undercut at ({x:.2f}, {y:.2f}, {z:.2f}) mm: Face{u['face'] + 1} faces down "
            f"(normal . d = {u['normal_dot']:.3f}, {u['area_mm2']:.1f} mm^2){more}; "
            f"a straight draw cannot reach it")
    frame = None
    if boundary == "clamped":
        frame = sheet_frame(shape, base, d, margin=margin, sheet=sheet)
    clock.lap("frame")
    progress.waiting("undercuts")
    shell = build_formed_shell(shape, d, base, frame=frame, boundary=boundary)
    clock.lap("shell")
    progress.waiting("undercuts")
    try:
        V, F, stats = mesh_shell(shell, mesh_size, draw_direction=d, adaptive=adaptive,
                                 threads=threads)
    except GmshCrashed as exc:
        raise GmshCrashed(_crash_message(exc, shell, shape, mesh_size), exc.entity) from None
    clock.lap("mesh")
    # mesh_shell's own split: export + gmsh ("mesh") and welding/orienting/topology
    clock.seconds["weld_orient"] = stats["weld_orient_seconds"]
    clock.seconds["mesh"] -= stats["weld_orient_seconds"]
    if stats["components"] != 1:
        raise TessellationError(f"formed surface meshed into {stats['components']} components "
                                "(expected 1): its faces do not share edges")
    if stats["boundary_loops"] != 1:
        raise TessellationError(f"formed surface has {stats['boundary_loops']} boundary loops "
                                "(expected 1, a topological disk); a mold with a through hole "
                                "needs the clamped boundary mode")
    features = small_features(shell, mesh_size)
    warnings, unreliable = resolution_report(V, F, mesh_size, features, where=_face_namer(shape))
    clock.lap("validation")
    stats["warnings"] = warnings
    stats["unreliable_triangles"] = int(unreliable.sum())
    stats["stages"] = clock.seconds
    stats["tessellate_seconds"] = time.perf_counter() - t0
    return FormedSurface(vertices=V, faces=F,
                         frame=None if frame is None else tuple(float(x) for x in frame),
                         base_face=int(base), undercuts=undercuts, quality=stats,
                         boundary=boundary, draw_direction=tuple(float(x) for x in d),
                         mesh_size=float(mesh_size), unreliable=unreliable)
