"""One gmsh session on a shell in a .brep file: options, the adaptive size field, raw nodes and
triangles out. numpy and gmsh only (no FreeCAD), so that it also runs in the meshing child
process (app.gmsh_child) that app.gmsh_process starts; app.gmsh_mesher welds and checks what it
returns.

Surfaces are meshed in batches (surface_batches), one gmsh ``generate(2)`` per batch after the
curves are meshed once: gmsh seeds its random perturbation at each generate, so a batch's mesh
depends on that batch alone, and several processes (app.gmsh_process.run_tasks) can each mesh
some batches of the same shell and give, together, exactly the mesh one process gives."""

import math
import os
import time

import numpy as np


class GmshSessionError(Exception):
    """gmsh could not mesh the shell (a message for the user; app.gmsh_mesher raises it as a
    TessellationError)."""


def gmsh_running(gmsh):
    try:
        return len(gmsh.model.list()) > 0
    except Exception:
        return False


# Uniform edge length h everywhere: no curvature or point sizing (a .brep carries no sizes).
_GMSH_OPTIONS = (("General.Terminal", 0), ("Mesh.MeshSizeFromCurvature", 0),
                 ("Mesh.MeshSizeExtendFromBoundary", 1), ("Mesh.MeshSizeFromPoints", 0),
                 ("Mesh.ElementOrder", 1), ("Mesh.RecombineAll", 0))

# Adaptive sizing (mesh_shell(adaptive=True)): the size is h within ADAPTIVE_BAND * h of a
# feature curve (a curve of a curved face, or a crease between planar faces turning more than
# ADAPTIVE_CREASE_DEG), grows by ADAPTIVE_GRADATION mm per mm of distance beyond on planar faces
# (flat tops included) and by ADAPTIVE_CURVED_GRADATION on curved ones, and is at most
# ADAPTIVE_MAX_FACTOR * h; on a curved face it is also at most its radius of curvature times
# 2 pi / ADAPTIVE_PER_2PI (gmsh's curvature sizing, which keeps small fillets at h however narrow
# the band or fast the growth). On the skirt (the planar faces in the plane of the sheet's free
# outer edge) the band is ADAPTIVE_SKIRT_BAND * h and the size grows by
# ADAPTIVE_SKIRT_GRADATION up to ADAPTIVE_SKIRT_MAX_FACTOR * h: far from the mold its strain is
# nearly uniform. A faster gradation on planar faces or the skirt (0.3-0.75), or no band, moved
# a demo trace by more than 0.005 (bench/RESULTS_molds.md, "The tuning trade-off").
ADAPTIVE_MAX_FACTOR = 4.0
ADAPTIVE_GRADATION = 0.25
ADAPTIVE_CURVED_GRADATION = 0.5
ADAPTIVE_BAND = 0.5
ADAPTIVE_PER_2PI = 48
ADAPTIVE_CREASE_DEG = 5.0
ADAPTIVE_SKIRT_BAND = 1.0
ADAPTIVE_SKIRT_GRADATION = 0.25
ADAPTIVE_SKIRT_MAX_FACTOR = 6.0


def adaptive_max_size(h):
    """Coarsest size (mm) of the adaptive mesh of finest size ``h`` (mm): the skirt's."""
    return max(ADAPTIVE_MAX_FACTOR, ADAPTIVE_SKIRT_MAX_FACTOR) * h


def _skirt_surfaces(gmsh, plane):
    """Tags of the planar surfaces lying in the plane of the shell's free outer edge (the clamp
    frame): the flat skirt. ``plane``: surface tag -> unit normal (3,). Empty if no free edge
    lies on a planar surface, or such surfaces are not all in one plane."""
    # a curved face's seam also has one adjacent surface: only planar owners count
    free = [c for _, c in gmsh.model.getEntities(1)
            if len(gmsh.model.getAdjacencies(1, c)[0]) == 1]
    owners = {int(gmsh.model.getAdjacencies(1, c)[0][0]) for c in free} & set(plane)
    if not owners:
        return []
    ref = min(owners)
    n = plane[ref]
    x0 = np.asarray(gmsh.model.getValue(2, ref, [0.0, 0.0]), dtype=float)
    box = gmsh.model.getBoundingBox(-1, -1)
    tol = 1e-6 * max(1.0, float(np.linalg.norm(np.subtract(box[3:], box[:3]))))
    skirt = []
    for s, m in plane.items():
        if abs(abs(float(n @ m)) - 1.0) > 1e-9:
            continue
        x = np.asarray(gmsh.model.getValue(2, s, [0.0, 0.0]), dtype=float)
        if abs(float(n @ (x - x0))) <= tol:
            skirt.append(s)
    return sorted(skirt) if owners <= set(skirt) else []


def _threshold(field, dist, h, hmax, band, gradation):
    t = field.add("Threshold")
    field.setNumber(t, "InField", dist)
    field.setNumber(t, "SizeMin", h)
    field.setNumber(t, "SizeMax", hmax)
    field.setNumber(t, "DistMin", band * h)
    field.setNumber(t, "DistMax", band * h + (hmax - h) / gradation)
    return t


def _restrict(gmsh, inner, surfaces):
    """Field ``inner`` on ``surfaces`` and their boundary curves and points only."""
    field = gmsh.model.mesh.field
    curves = sorted({abs(int(c)) for s in surfaces
                     for _, c in gmsh.model.getBoundary([(2, s)], oriented=False)})
    points = sorted({abs(int(p)) for c in curves
                     for _, p in gmsh.model.getBoundary([(1, c)], oriented=False)})
    r = field.add("Restrict")
    field.setNumber(r, "InField", inner)
    field.setNumbers(r, "SurfacesList", surfaces)
    field.setNumbers(r, "CurvesList", curves)
    field.setNumbers(r, "PointsList", points)
    return r


def adaptive_field(gmsh, h):
    """Background size field of the adaptive mesh (see ADAPTIVE_*) in the current model.

    Returns (number of feature curves, coarsest size, number of skirt surfaces). Distances are
    to points sampled every h/2 along the feature curves (curves of similar sample count share
    one Distance field).
    """
    hmax = ADAPTIVE_MAX_FACTOR * h
    plane = {}
    for _, s in gmsh.model.getEntities(2):
        if gmsh.model.getType(2, s) == "Plane":
            plane[s] = np.asarray(gmsh.model.getNormal(s, [0.0, 0.0]), dtype=float)
    cos_crease = math.cos(math.radians(ADAPTIVE_CREASE_DEG))
    groups = {}
    for _, c in gmsh.model.getEntities(1):
        up = [int(s) for s in gmsh.model.getAdjacencies(1, c)[0]]
        if not up:
            continue
        flat = [s for s in up if s in plane]
        if len(flat) == len(up) and (len(up) < 2 or all(
                abs(float(plane[up[0]] @ plane[s])) >= cos_crease for s in up[1:])):
            continue        # a free edge of a plane, or planes meeting (nearly) flush
        length = float(gmsh.model.occ.getMass(1, c))
        n = max(8, int(2 ** math.ceil(math.log2(max(1.0, 2.0 * length / h)))))
        groups.setdefault(min(n, 4096), []).append(c)
    features = sum(len(g) for g in groups.values())
    if not features:
        return 0, hmax, 0
    field = gmsh.model.mesh.field
    dist = []
    for n, curves in sorted(groups.items()):
        f = field.add("Distance")
        field.setNumbers(f, "CurvesList", curves)
        field.setNumber(f, "NumPointsPerCurve", n)
        dist.append(f)
    if len(dist) > 1:
        f = field.add("Min")
        field.setNumbers(f, "FieldsList", dist)
        dist = [f]
    skirt = set(_skirt_surfaces(gmsh, plane))
    rest = [s for _, s in gmsh.model.getEntities(2) if s not in skirt]
    # (surfaces, band, gradation, cap): curved mold faces also get gmsh's curvature sizing
    regions = [(sorted(skirt), ADAPTIVE_SKIRT_BAND, ADAPTIVE_SKIRT_GRADATION,
                ADAPTIVE_SKIRT_MAX_FACTOR * h),
               ([s for s in rest if s in plane], ADAPTIVE_BAND, ADAPTIVE_GRADATION, hmax),
               ([s for s in rest if s not in plane], ADAPTIVE_BAND, ADAPTIVE_CURVED_GRADATION,
                hmax)]
    regions = [r for r in regions if r[0]]
    sizes = [_threshold(field, dist[0], h, cap, band, grad) for _, band, grad, cap in regions]
    if len(regions) > 1:
        f = field.add("Min")
        field.setNumbers(f, "FieldsList", [_restrict(gmsh, t, r[0])
                                            for t, r in zip(sizes, regions)])
        sizes = [f]
    field.setAsBackgroundMesh(sizes[0])
    return features, max(r[3] for r in regions), len(skirt)


# The shell is cut into about this many batches of surfaces. Fixed, not the number of
# processes, so that the mesh is the same on every machine; ~5 ms per generate call.
BATCHES = 24


def _curve_elements(gmsh, c):
    _, tags, _ = gmsh.model.mesh.getElements(1, c)
    return sum(len(t) for t in tags)


def surface_batches(gmsh):
    """Batches of surface tags in the current model, its curves already meshed: consecutive
    surfaces (in tag order) grouped until a batch's estimated triangle count reaches
    1/BATCHES of the total. Returns (batches: list of lists of tags, estimates: list of float),
    a function of the model and its 1D mesh only.

    Estimate: the face's area over an equilateral triangle of its boundary's mean element
    length (adaptive interiors are coarser: an upper bound), at least its boundary elements.
    """
    surfaces = sorted(int(t) for _, t in gmsh.model.getEntities(2))
    per_curve = {}
    est = []
    for s in surfaces:
        n, length = 0, 0.0
        for _, c in gmsh.model.getBoundary([(2, s)], combined=False, oriented=False):
            c = abs(int(c))
            if c not in per_curve:
                per_curve[c] = (_curve_elements(gmsh, c), float(gmsh.model.occ.getMass(1, c)))
            n += per_curve[c][0]
            length += per_curve[c][1]
        spacing = length / n if n else 0.0
        area = float(gmsh.model.occ.getMass(2, s))
        est.append(max(float(n), area / (math.sqrt(3) / 4 * spacing ** 2) if spacing > 0
                       else float(n)))
    target = sum(est) / BATCHES
    batches, sizes, cur, acc = [], [], [], 0.0
    for s, e in zip(surfaces, est):
        cur.append(s)
        acc += e
        if acc >= target:
            batches.append(cur)
            sizes.append(acc)
            cur, acc = [], 0.0
    if cur:
        batches.append(cur)
        sizes.append(acc)
    return batches, sizes


def claim_in(folder):
    """A claim function for run_gmsh: True for the first process to claim batch j in
    ``folder`` (an exclusive file create: processes sharing the folder share the work)."""
    def claim(j):
        try:
            os.close(os.open(os.path.join(folder, "batch%d" % j),
                             os.O_CREAT | os.O_EXCL | os.O_WRONLY))
            return True
        except FileExistsError:
            return False
    return claim


def _mesh_batches(gmsh, claim, info):
    """Mesh the curves, then the batches this process claims (largest first). Returns the
    surface tags meshed here (sorted)."""
    gmsh.model.mesh.generate(1)
    batches, sizes = surface_batches(gmsh)
    gmsh.option.setNumber("Mesh.MeshOnlyVisible", 1)
    gmsh.model.setVisibility(gmsh.model.getEntities(2), 0)
    mine, done = [], []
    for j in sorted(range(len(batches)), key=lambda j: (-sizes[j], j)):
        if claim is not None and not claim(j):
            continue
        dimtags = [(2, s) for s in batches[j]]
        gmsh.model.setVisibility(dimtags, 1)
        gmsh.model.mesh.generate(2)
        gmsh.model.setVisibility(dimtags, 0)
        mine.extend(batches[j])
        done.append(j)
    if info is not None:
        info.update(gmsh_batches=len(batches), batches_done=sorted(done))
    return sorted(mine)


def run_gmsh(gmsh, path, h, main, algorithm, adaptive=False, threads=None, info=None,
              terminal=False, batched=True, claim=None):
    """One gmsh session: the shell in (a .brep file at ``path``), raw nodes and triangles out.

    Returns (node tags (k,), coords (k,3), triangles (m,3) of node tags, gmsh surface tag per
    triangle (m,), warnings). Starts and finalises its own session, or, if the caller has one
    running, works in a model of its own and restores the caller's model and options.
    ``terminal``: gmsh also prints its messages (to a child's log, app.gmsh_process).
    ``batched``: mesh the surfaces in batches (the mesh every caller of mesh_shell gets);
    False: one ``generate(2)`` of everything (bare gmsh, for benchmarks). ``claim``: j -> bool,
    whether this process meshes batch j (claim_in; None: all); only the surfaces meshed here
    are returned.
    """
    shared = gmsh_running(gmsh)
    saved, prev_model, warnings = {}, None, []
    if shared:
        prev_model = gmsh.model.getCurrent()
    else:
        try:
            # gmsh >= 4.11 (Debian 13) installs a SIGINT handler unless told not to, which
            # Python refuses outside the main thread (the mesh runs in a worker thread)
            gmsh.initialize(readConfigFiles=False, interruptible=False)
        except TypeError:               # gmsh 4.8 (Debian 12) has no such argument
            gmsh.initialize(readConfigFiles=False)
    try:
        hmax = adaptive_max_size(h) if adaptive else h
        options = _GMSH_OPTIONS + (("Mesh.Algorithm", algorithm), ("Mesh.MeshSizeMin", h),
                                   ("Mesh.MeshSizeMax", hmax))
        if adaptive:
            # the field alone: sizes extended from the (fine) boundary would undo the grading
            options += (("Mesh.MeshSizeFromCurvature", ADAPTIVE_PER_2PI),
                        ("Mesh.MeshSizeExtendFromBoundary", 0))
        if threads:
            options += (("General.NumThreads", threads), ("Mesh.MaxNumThreads2D", threads))
        if terminal:
            options += (("General.Terminal", 1),)
        options += (("Mesh.MeshOnlyVisible", 0),)        # saved for a caller's session
        for name, value in options:
            if shared and name not in saved:
                saved[name] = gmsh.option.getNumber(name)
            gmsh.option.setNumber(name, value)
        if not shared:  # the logger is global: leave a caller's alone
            gmsh.logger.start()
        gmsh.model.add("imold_formed_shell")
        gmsh.model.occ.importShapes(path)
        gmsh.model.occ.synchronize()
        if adaptive:
            t = time.perf_counter()
            features, hmax, skirt = adaptive_field(gmsh, h)
            # without a skirt the mold's cap is the coarsest size (and gmsh's size there)
            gmsh.option.setNumber("Mesh.MeshSizeMax", hmax)
            if info is not None:
                info.update(feature_curves=features, max_mesh_size=hmax, skirt_surfaces=skirt,
                            size_field_seconds=time.perf_counter() - t)
        if batched:
            surfaces = _mesh_batches(gmsh, claim, info)
        else:
            gmsh.model.mesh.generate(2)
            surfaces = sorted(int(t) for _, t in gmsh.model.getEntities(2))
        tags, coords, _ = gmsh.model.mesh.getNodes()
        tris, ents = [], []
        for tag in surfaces:
            types, _, nodes = gmsh.model.mesh.getElements(2, tag)
            for t, nd in zip(types, nodes):
                if t != 2:
                    raise GmshSessionError(f"gmsh produced non-triangle surface elements "
                                            f"(type {int(t)}) on surface {tag}")
                tris.append(np.asarray(nd, dtype=np.int64).reshape(-1, 3))
                ents.append(np.full(len(tris[-1]), tag, dtype=np.int64))
        if not shared:
            warnings = [m for m in gmsh.logger.get() if m.startswith(("Warning", "Error"))]
    except GmshSessionError:
        raise
    except Exception as exc:
        raise GmshSessionError(f"gmsh failed to mesh the formed shell at mesh size {h:g} mm: "
                                f"{exc}")
    finally:
        if shared:
            try:
                gmsh.model.remove()
                if prev_model is not None:
                    gmsh.model.setCurrent(prev_model)
                for name, value in saved.items():
                    gmsh.option.setNumber(name, value)
            except Exception:
                pass
        else:
            try:
                gmsh.logger.stop()
            except Exception:
                pass
            try:
                gmsh.finalize()
            except ValueError:  # its SIGINT reset fails outside the main thread; harmless
                if main:
                    raise
    if claim is not None and not tris:       # another process meshed every batch
        return (np.asarray(tags, dtype=np.int64),
                np.asarray(coords, dtype=float).reshape(-1, 3),
                np.zeros((0, 3), dtype=np.int64), np.zeros(0, dtype=np.int64), warnings)
    if not tris or not sum(len(t) for t in tris):
        raise GmshSessionError(f"gmsh produced no triangles at mesh size {h:g} mm "
                                f"({'; '.join(warnings[:3])})")
    return (np.asarray(tags, dtype=np.int64), np.asarray(coords, dtype=float).reshape(-1, 3),
            np.concatenate(tris), np.concatenate(ents), warnings)


def mesh_task(path, h, algorithm, adaptive, threads, claims=None):
    """The meshing child's task (app.gmsh_child): run_gmsh on the .brep at ``path`` with gmsh's
    messages on this process's terminal (the parent reads them after a crash); ``claims``: the
    folder where the processes meshing this shell claim batches (None: mesh them all). Returns
    (arrays {tags, coords, tris, ents}, meta {warnings, info, gmsh_version})."""
    import gmsh
    info = {}
    claim = claim_in(claims) if claims else None
    tags, coords, tris, ents, warnings = run_gmsh(gmsh, path, float(h), True, int(algorithm),
                                                  bool(adaptive), threads, info, terminal=True,
                                                  claim=claim)
    return ({"tags": tags, "coords": coords, "tris": tris, "ents": ents},
            {"warnings": warnings, "info": info,
             "gmsh_version": getattr(gmsh, "__version__", "?")})
