"""Meshing a shell with gmsh (OCC kernel, Frontal-Delaunay): a uniform target edge length or an
adaptive one (fine on curvature and near feature edges, graded out to a coarse size on flat
regions); welded, consistently oriented triangles with normals toward +d, their quality and
topology. gmsh runs in a child process (app.gmsh_process) where it can, so that a gmsh crash
is an error, not the end of FreeCAD, and a cancel stops it at once; the gmsh session itself is
app.gmsh_session; the resolution checks live in app.mesh_resolution (re-exported
here)."""

import math
import os
import shutil
import signal
import tempfile
import threading
import time

import numpy as np

from ImoldWorkbench.app import gmsh_process
from ImoldWorkbench.app.atomic_write import WriteError
from ImoldWorkbench.app.gmsh_session import (ADAPTIVE_BAND, ADAPTIVE_CREASE_DEG,  # noqa: F401
                                             ADAPTIVE_CURVED_GRADATION, ADAPTIVE_GRADATION,
                                             ADAPTIVE_MAX_FACTOR, ADAPTIVE_PER_2PI,
                                             ADAPTIVE_SKIRT_BAND, ADAPTIVE_SKIRT_GRADATION,
                                             ADAPTIVE_SKIRT_MAX_FACTOR, GmshSessionError,
                                             run_gmsh)
from ImoldWorkbench.app.interrupts import import_uninterrupted
from ImoldWorkbench.app.mesh_resolution import (FEATURE_RATIO, MAX_FEATURE_WARNINGS,  # noqa: F401
                                               MIN_ANGLE_BAR_DEG, QUALITY_BAR_FRACTION,
                                               mesh_quality, resolution_report, small_features,
                                               triangle_min_angles)
from ImoldWorkbench.app.mold_analysis import TessellationError, unit_vector
from ImoldWorkbench.Solver.mesh import orient_faces


# Refuse meshes this large: gmsh would run for minutes (about 2.6 s CPU per 100k triangles here).
MAX_TRIANGLES = 5_000_000


def _topology(faces, n):
    """(components, boundary_loops, euler, boundary_vertices, non_manifold_edges) of F (m,3)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    f = np.asarray(faces, dtype=np.int64)
    e = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    uniq, counts = np.unique(e[:, 0] * n + e[:, 1], return_counts=True)
    edges = np.column_stack([uniq // n, uniq % n])
    adj = coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(n, n))
    ncomp = connected_components(adj, directed=False)[0]
    be = edges[counts == 1]
    bverts = np.unique(be)
    loops = 0
    if len(be):
        badj = coo_matrix((np.ones(len(be)), (be[:, 0], be[:, 1])), shape=(n, n))
        nb, lab = connected_components(badj, directed=False)
        loops = len(np.unique(lab[bverts]))
    euler = n - len(edges) + len(f)
    return int(ncomp), int(loops), int(euler), bverts, int(np.sum(counts > 2))


def orient_mesh(X, F, ent, d):
    """Wind F (m,3) consistently with the area-weighted normal toward d.

    gmsh winds each surface's triangles consistently, so whole surfaces (``ent`` (m,) their gmsh
    tags) are flipped against their neighbours: vectorised and much faster than a per-triangle
    flood fill. Anything unexpected falls back to Solver.orient_faces.
    """
    n = len(X)
    m = len(F)
    he = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    hf = np.tile(np.arange(m), 3)
    key = np.minimum(he[:, 0], he[:, 1]) * n + np.maximum(he[:, 0], he[:, 1])
    order = np.argsort(key, kind="stable")
    ks = key[order]
    _, start, counts = np.unique(ks, return_index=True, return_counts=True)
    flipped = None
    if not np.any(counts > 2):
        pairs = start[counts == 2]
        h0, h1 = order[pairs], order[pairs + 1]
        same_dir = he[h0, 0] == he[h1, 0]
        ea, eb = ent[hf[h0]], ent[hf[h1]]
        if not np.any(same_dir & (ea == eb)):
            labels, inv = np.unique(ent, return_inverse=True)
            inv = inv.reshape(-1)
            ia, ib = inv[hf[h0]], inv[hf[h1]]
            links = {}
            for a, b, s in set(zip(ia[ia != ib].tolist(), ib[ia != ib].tolist(),
                                   same_dir[ia != ib].tolist())):
                links.setdefault(a, []).append((b, s))
                links.setdefault(b, []).append((a, s))
            flip = np.full(len(labels), -1, dtype=np.int8)
            flip[0] = 0
            stack, ok = [0], True
            while stack and ok:
                a = stack.pop()
                for b, s in links.get(a, ()):
                    want = flip[a] ^ int(s)
                    if flip[b] < 0:
                        flip[b] = want
                        stack.append(b)
                    elif flip[b] != want:
                        ok = False
                        break
            if ok and np.all(flip >= 0):
                flipped = F.copy()
                rows = flip[inv] == 1
                flipped[rows] = flipped[rows][:, ::-1]
    if flipped is None:
        try:
            return orient_faces(X, F, up=d)
        except ValueError as exc:  # MeshError: non-manifold or non-orientable
            raise TessellationError(f"meshed shell cannot be oriented: {exc}")
    nrm = np.cross(X[flipped[:, 1]] - X[flipped[:, 0]], X[flipped[:, 2]] - X[flipped[:, 0]]).sum(0)
    if nrm @ d < 0:
        flipped = flipped[:, ::-1].copy()
    return flipped


def _import_gmsh():
    """Import gmsh; its module import resets SIGINT, which only the main thread may do (the
    caller's handler is put back: app.interrupts.import_uninterrupted)."""
    try:
        return import_uninterrupted("gmsh")
    except ValueError as exc:  # "signal only works in main thread"
        raise TessellationError(f"gmsh must be imported from the main thread first: {exc}")
    except ImportError as exc:
        raise TessellationError(f"gmsh is not installed (Debian: apt-get install python3-gmsh): "
                                f"{exc}")


# gmsh is one global session per process: serialise our use of it across threads.
_GMSH_LOCK = threading.Lock()


def mesh_shell(shell_shape, mesh_size, draw_direction=(0, 0, 1), max_triangles=MAX_TRIANGLES,
               algorithm=6, adaptive=False, threads=None, isolate=None):
    """Mesh a shell with gmsh at target edge length ``mesh_size`` (mm).

    ``algorithm``: gmsh Mesh.Algorithm, 6 Frontal-Delaunay (default: best angles) or 5 Delaunay
    (measured here about 30% less CPU per triangle, 1st-percentile minimum angle 38 instead of
    46 degrees, and about 12% more triangles at the same mesh size).
    ``adaptive``: False, uniform size; True, ``mesh_size`` is the finest size (curvature, near
    feature curves) graded to ADAPTIVE_MAX_FACTOR * mesh_size on the part and
    ADAPTIVE_SKIRT_MAX_FACTOR * mesh_size on the flat skirt (gmsh_session.ADAPTIVE_*).
    ``threads``: gmsh General.NumThreads (None: gmsh's default, one).
    ``isolate``: mesh in a child process (app.gmsh_process), so that a gmsh crash raises
    GmshCrashed (a TessellationError) instead of ending this process; None: where a Python
    executable for the child is found (gmsh_process.available).

    Returns (vertices (n,3) mm, faces (m,3) int, stats dict). Vertices are welded across shared
    edges, unreferenced nodes removed; faces consistently wound with the area-weighted normal
    toward +draw_direction. stats: triangles, vertices, mesh_seconds (wall, whole call),
    gmsh_seconds, mesh_cpu_seconds (CPU time of this process), components, boundary_loops,
    euler, non_manifold_edges, area_mm2, min_angle_p1_deg, frac_min_angle_ge_20, min_angle_deg,
    gmsh_version, gmsh_warnings. Call from the main thread the first time (gmsh's import sets a
    signal handler); later calls may come from any thread and are serialised.
    """
    try:
        h = float(mesh_size)
    except (TypeError, ValueError):
        raise TessellationError(f"mesh size must be a number in mm, got {mesh_size!r}")
    if not np.isfinite(h) or h <= 0:
        raise TessellationError(f"mesh size must be > 0 mm, got {h:g}")
    if algorithm not in (5, 6):
        raise TessellationError(f"gmsh algorithm must be 5 (Delaunay) or 6 (Frontal-Delaunay), "
                                f"got {algorithm!r}")
    d = unit_vector(draw_direction)
    if shell_shape is None or shell_shape.isNull() or not shell_shape.Faces:
        raise TessellationError("nothing to mesh: the shell has no faces")
    if threads is not None and (not isinstance(threads, int) or threads < 1):
        raise TessellationError(f"gmsh threads must be a whole number >= 1, got {threads!r}")
    area = float(shell_shape.Area)
    estimate = area / (math.sqrt(3) / 4 * h * h)   # uniform: an upper bound for adaptive
    if estimate > max_triangles:
        raise TessellationError(f"mesh size {h:g} mm would give about {estimate:.3g} triangles "
                                f"(limit {max_triangles:.3g}); use a larger mesh size")
    t0, c0 = time.perf_counter(), time.process_time()
    main = threading.current_thread() is threading.main_thread()
    # gmsh's finalize puts back the SIGINT handler of its import: ours, after this call
    old_sigint = signal.getsignal(signal.SIGINT) if main else None
    tmpdir = tempfile.mkdtemp(prefix="imold_tess_")
    try:
        isolate = gmsh_process.available() if isolate is None else bool(isolate)
        gmsh = None if isolate else _import_gmsh()
        brep = os.path.join(tmpdir, "shell.brep")
        try:
            shell_shape.exportBrep(brep)
        except Exception as exc:   # OCC says only "Writing of BREP failed" (disk full, quota)
            raise WriteError(brep, "the formed shell could not be handed to gmsh (%s); is the "
                                   "temporary folder full? (TMPDIR=%s)"
                             % (" ".join(str(exc).split()), tempfile.gettempdir())) from exc
        t_brep = time.perf_counter()
        info = {"gmsh_isolated": isolate}

        def run():
            with _GMSH_LOCK:
                if isolate:
                    # a gmsh crash (C++ terminate) ends only the child: a TessellationError here
                    return _mesh_in_children(brep, h, algorithm, adaptive, threads, info,
                                             tmpdir)
                got = {}
                try:
                    out = run_gmsh(gmsh, brep, h, False, algorithm, bool(adaptive), threads, got)
                except GmshSessionError as exc:
                    raise TessellationError(str(exc)) from None
                got.pop("batches_done", None)
                info.update(got, gmsh_version=getattr(gmsh, "__version__", "?"))
                return out
        # From the main thread gmsh runs in a worker, so that Ctrl-C and SIGTERM are answered
        # at once (a Python signal handler would wait for the whole mesh generation).
        tags, coords, tris, ents, warnings = _in_worker(run) if main else run()
    finally:
        shutil.rmtree(tmpdir, ignore_errors=True)
        if main and old_sigint is not None:
            signal.signal(signal.SIGINT, old_sigint)
    t_gmsh = time.perf_counter()
    gmsh_seconds = t_gmsh - t0

    order = np.argsort(ents, kind="stable")   # surface by surface, however many processes
    tris, ents = tris[order], ents[order]
    X, F = _weld(tags, coords, tris)
    keep = (F[:, 0] != F[:, 1]) & (F[:, 1] != F[:, 2]) & (F[:, 2] != F[:, 0])
    collapsed = int(np.sum(~keep))
    F, ent = F[keep], ents[keep]
    welded = len(X)
    used = np.zeros(len(X), dtype=bool)
    used[F.ravel()] = True
    remap = np.cumsum(used) - 1
    X = X[used]
    F = remap[F]
    welded = len(tags) - welded
    F = orient_mesh(X, F, ent, d)
    ncomp, loops, euler, _, nonman = _topology(F, len(X))
    tri_area = 0.5 * np.linalg.norm(np.cross(X[F[:, 1]] - X[F[:, 0]], X[F[:, 2]] - X[F[:, 0]]),
                                    axis=1)
    stats = {"triangles": int(len(F)), "vertices": int(len(X)),
             "mesh_seconds": time.perf_counter() - t0, "gmsh_seconds": gmsh_seconds,
             "mesh_cpu_seconds": time.process_time() - c0, "mesh_size": h,
             "components": ncomp, "boundary_loops": loops, "euler": euler,
             "non_manifold_edges": nonman, "area_mm2": float(tri_area.sum()),
             "shell_area_mm2": area, "welded_duplicates": int(welded),
             "collapsed_triangles": collapsed, "gmsh_algorithm": int(algorithm),
             "gmsh_warnings": warnings[:20], "adaptive": bool(adaptive),
             "gmsh_threads": int(threads or 1), "brep_seconds": t_brep - t0,
             "gmsh_run_seconds": t_gmsh - t_brep,
             "weld_orient_seconds": time.perf_counter() - t_gmsh}
    stats.update(info)
    stats.update(mesh_quality(X, F))
    return X, F, stats


def _mesh_in_children(brep, h, algorithm, adaptive, threads, info, tmpdir):
    """The shell's batches meshed by gmsh_process.worker_count() children sharing the work
    (app.gmsh_session.claim_in); their nodes and triangles put together, tags kept apart
    (_weld merges the curve nodes every child meshed, at the same coordinates). Returns
    run_gmsh's (tags, coords, tris, ents, warnings)."""
    workers = gmsh_process.worker_count()
    claims = None
    if workers > 1:
        claims = os.path.join(tmpdir, "claims")
        os.mkdir(claims)
    task = {"path": brep, "h": h, "algorithm": int(algorithm), "adaptive": bool(adaptive),
            "threads": threads, "claims": claims}
    answers = gmsh_process.run_tasks("ImoldWorkbench.app.gmsh_session", "mesh_task",
                                     [task] * workers)
    tags, coords, tris, ents, warnings, done = [], [], [], [], [], []
    offset = 0
    for arrays, meta in answers:
        tags.append(arrays["tags"] + offset)
        tris.append(arrays["tris"] + offset)
        offset += int(arrays["tags"].max()) + 1 if len(arrays["tags"]) else 0
        coords.append(arrays["coords"])
        ents.append(arrays["ents"])
        warnings.extend(w for w in meta["warnings"] if w not in warnings)
        done.extend(meta["info"].get("batches_done", []))
    first = answers[0][1]
    batches = int(first["info"].get("gmsh_batches", 0))
    if sorted(done) != list(range(batches)):
        raise TessellationError("gmsh: the meshing processes left batches %s of %d unmeshed"
                                % (sorted(set(range(batches)) - set(done)), batches))
    info.update({k: v for k, v in first["info"].items() if k != "batches_done"},
                gmsh_version=first["gmsh_version"], gmsh_workers=workers)
    return (np.concatenate(tags), np.concatenate(coords), np.concatenate(tris),
            np.concatenate(ents), warnings)


def _in_worker(fn):
    """fn() in a daemon thread while this (main) thread waits in short joins, where signal
    handlers run: an interrupt raises KeyboardInterrupt here at once. In the GUI each wait also
    lets the window paint and shows the "mesh" stage (app.progress.waiting); Esc there raises
    SolveCancelled. On an interrupt or a cancel a meshing child process is killed, so the thread
    ends at once; gmsh in this process (IMOLD_GMSH_IN_PROCESS) cannot be stopped mid-mesh, and
    its thread is left to finish on its own (it holds the gmsh lock until then; the CLI exits
    without waiting). Nothing here touches the document, so events processed meanwhile see it as
    it was."""
    from ImoldWorkbench.app import progress
    box = {}

    def work():
        try:
            box["result"] = fn()
        except BaseException as exc:  # handed to the waiting thread
            box["error"] = exc
    t = threading.Thread(target=work, name="imold-gmsh", daemon=True)
    t.start()
    try:
        while t.is_alive():
            progress.waiting("mesh")
            t.join(progress.PUMP_INTERVAL_S)
    except BaseException:
        gmsh_process.kill_running()
        raise
    if "error" in box:
        raise box["error"]
    return box["result"]


def _weld(tags, coords, tris):
    """Vertices (k,3) and triangles (m,3) as indices, coincident nodes merged.

    gmsh already shares the nodes of shared curves; exact duplicates (closer than 1e-9 of the
    model size, e.g. a seam gmsh meshed twice) are merged too.
    """
    lut = np.full(int(tags.max()) + 1, -1, dtype=np.int64)
    lut[tags] = np.arange(len(tags))
    F = lut[tris]
    if np.any(F < 0):
        raise TessellationError("gmsh returned triangles referencing unknown nodes")
    scale = max(float(np.ptp(coords, axis=0).max()), 1e-9)
    key = np.round(coords / (scale * 1e-9)).astype(np.int64)
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    return coords[first], inverse.reshape(-1)[F]
