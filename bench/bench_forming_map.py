#!/usr/bin/env python3
"""Benchmark of the iMold forming map against libigl's ARAP and FreeCAD's flatmesh.

Run:  .venv/bin/python bench/bench_forming_map.py [--sizes 10k,100k,1M] [--cases cap,sheet]
Writes raw results to bench/out/results.json (and meshes to bench/out/meshes/); the numbers in
bench/RESULTS.md come from its printout.

Cases (lengths in mm): "cap" = hemisphere R50 without base, boundary="free";
"sheet" = hemisphere R50 on a 200x200 flat skirt, boundary="clamped" (frame fixed flat);
"ico" (size "163k" only) = issue 10's regular cap: trimesh icosphere R50, subdivisions 7, the
faces with centroid z > 0, in trimesh's vertex order, boundary="free" (SuperLU's MMD cliff).
Every measurement runs in its own subprocess (peak memory = that process's ru_maxrss):
  mesh      gmsh directly (bench-local code, OCC kernel, Frontal-Delaunay, uniform size h)
  pipeline  ImoldWorkbench.app.tessellation.tessellate_mold on a Part mold (the real FreeCAD path)
  ours      solve_forming_map(alpha=0, tol=1e-8), and alpha=0.2143 (PETG) for information
  igl       libigl ARAP (harmonic init, arap_precomputation(dim 2), arap_solve), run until it
            reaches our final energy within 1e-6 relative
  flatmesh  FreeCAD's FaceUnwrapper.findFlatNodes under /usr/bin/python3 (numpy 1.24)
  profile   stage-by-stage timing of our solver (validation, operator, factorisation, iteration)
  fc        ours (alpha=0) in FreeCAD's own interpreter, /usr/bin/python3 after `import FreeCAD`
            (which puts AdditionalPythonPackages on sys.path, as the GUI and freecadcmd do):
            Debian numpy 1.24 / scipy 1.10, the sparse backend it finds (cholespy when installed)
  fc_superlu  the same with IMOLD_SPARSE_BACKEND=superlu (the fallback without cholespy)
Energies of every method are evaluated with our own function
map_energy(jacobians_from(G, uv), local_targets(J, 0), areas), so they compare directly.
"""

import argparse
import json
import os
import resource
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
OUT = os.path.join(HERE, "out")
MESHES = os.path.join(OUT, "meshes")
VENV_PY = os.path.join(ROOT, ".venv", "bin", "python")
FC_PY = "/usr/bin/python3"
FC_LIB = "/usr/lib/freecad-python3/lib"

RADIUS = 50.0
SHEET = 200.0
PETG = 0.2143
TOL = 1e-8
# Target edge length h (mm) per case and nominal size, calibrated for ~10k/100k/1M triangles.
MESH_SIZE = {
    "cap": {"10k": 1.9, "100k": 0.60, "1M": 0.19},
    "sheet": {"10k": 3.3, "100k": 1.05, "1M": 0.33},
    "ico": {"163k": 7},              # icosphere subdivisions, not a length
}
BOUNDARY = {"cap": "free", "sheet": "clamped", "ico": "free"}


def peak_rss_mb():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def load_avg():
    return [round(x, 2) for x in os.getloadavg()]


# --------------------------------------------------------------------------------------------
# Meshes (bench-local gmsh code; same construction as the solver tests but not imported)

def _gmsh_build_cap(occ, model):
    s = occ.addSphere(0, 0, 0, RADIUS)
    b = occ.addBox(-2 * RADIUS, -2 * RADIUS, -2 * RADIUS, 4 * RADIUS, 4 * RADIUS, 2 * RADIUS)
    occ.cut([(3, s)], [(3, b)])
    occ.synchronize()
    occ.remove(model.getEntities(3))
    for dim, tag in model.getEntities(2):
        if abs(occ.getCenterOfMass(dim, tag)[2]) < 1e-6:
            occ.remove([(dim, tag)], recursive=True)


def _gmsh_build_sheet(occ, model):
    import math
    s = occ.addSphere(0, 0, 0, RADIUS)
    b = occ.addBox(-2 * RADIUS, -2 * RADIUS, -2 * RADIUS, 4 * RADIUS, 4 * RADIUS, 2 * RADIUS)
    occ.cut([(3, s)], [(3, b)])
    r = occ.addRectangle(-SHEET / 2, -SHEET / 2, 0, SHEET, SHEET)
    occ.fragment(occ.getEntities(3), [(2, r)])
    occ.synchronize()
    occ.remove(model.getEntities(3))
    occ.synchronize()
    for dim, tag in model.getEntities(2):
        c = occ.getCenterOfMass(dim, tag)
        if abs(c[2]) < 1e-6 and math.hypot(c[0], c[1]) < 1e-6 and \
                abs(occ.getMass(dim, tag) - math.pi * RADIUS ** 2) < 1e-3 * RADIUS ** 2:
            occ.remove([(dim, tag)], recursive=True)


def gmsh_mesh(case, h):
    """(V (n,3), F (m,3) oriented toward +Z, seconds in gmsh, seconds total)."""
    import numpy as np
    import gmsh
    from ImoldWorkbench.Solver import orient_faces
    t0 = time.perf_counter()
    gmsh.initialize(readConfigFiles=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add(case)
        (_gmsh_build_cap if case == "cap" else _gmsh_build_sheet)(gmsh.model.occ, gmsh.model)
        gmsh.model.occ.synchronize()
        gmsh.option.setNumber("Mesh.Algorithm", 6)
        gmsh.option.setNumber("Mesh.MeshSizeMin", h)
        gmsh.option.setNumber("Mesh.MeshSizeMax", h)
        gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)
        tg = time.perf_counter()
        gmsh.model.mesh.generate(2)
        t_gen = time.perf_counter() - tg
        tags, coords, _ = gmsh.model.mesh.getNodes()
        _, _, enodes = gmsh.model.mesh.getElements(2)
    finally:
        gmsh.finalize()
    tags = np.asarray(tags, dtype=np.int64)
    V = np.asarray(coords, dtype=float).reshape(-1, 3)
    lut = np.full(int(tags.max()) + 1, -1, dtype=np.int64)
    lut[tags] = np.arange(len(tags))
    F = lut[np.concatenate([np.asarray(n, dtype=np.int64) for n in enodes]).reshape(-1, 3)]
    used = np.unique(F)
    remap = np.full(len(V), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    V = V[used]
    F = remap[F]
    F = orient_faces(V, F, up=(0, 0, 1))
    return V, F, t_gen, time.perf_counter() - t0


def icosphere_cap(subdivisions, radius=RADIUS):
    """Issue 10's regular cap: trimesh's icosphere, faces with centroid z > 0, trimesh's order."""
    import numpy as np
    import trimesh
    t0 = time.perf_counter()
    m = trimesh.creation.icosphere(subdivisions=subdivisions, radius=radius)
    V, F = np.asarray(m.vertices), np.asarray(m.faces)
    F = F[V[F].mean(axis=1)[:, 2] > 0]
    used = np.unique(F)
    remap = np.full(len(V), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    dt = time.perf_counter() - t0
    return V[used], remap[F], dt, dt


def mesh_path(case, size):
    return os.path.join(MESHES, f"{case}_{size}.npz")


def worker_mesh(a):
    import numpy as np
    from ImoldWorkbench.Solver import TriMesh
    h = MESH_SIZE[a.case][a.size]
    gen, tot = [], []
    for _ in range(a.repeats):
        V, F, tg, tt = icosphere_cap(h) if a.case == "ico" else gmsh_mesh(a.case, h)
        gen.append(tg)
        tot.append(tt)
    TriMesh(V, F)  # the benchmark mesh must be a valid disk
    os.makedirs(MESHES, exist_ok=True)
    tmp = mesh_path(a.case, a.size) + ".tmp.npz"
    np.savez(tmp, V=V, F=F)
    os.replace(tmp, mesh_path(a.case, a.size))
    return {"h_mm": h, "triangles": int(len(F)), "vertices": int(len(V)),
            "gmsh_generate_s": min(gen), "gmsh_total_s": min(tot), "all_total_s": tot}


def worker_pipeline(a):
    """tessellate_mold on a Part hemisphere solid (base face at z=0)."""
    sys.path.append(FC_LIB)
    import FreeCAD  # noqa: F401
    import Part
    from ImoldWorkbench.app.tessellation import tessellate_mold
    h = MESH_SIZE[a.case][a.size]
    mold = Part.makeSphere(RADIUS, FreeCAD.Vector(0, 0, 0), FreeCAD.Vector(0, 0, 1), 0, 90, 360)
    times, mesh_s = [], []
    for _ in range(a.repeats):
        t0 = time.perf_counter()
        if a.case == "cap":
            fs = tessellate_mold(mold, mesh_size=h, boundary="free")
        else:
            fs = tessellate_mold(mold, mesh_size=h, boundary="clamped", sheet=(SHEET, SHEET))
        times.append(time.perf_counter() - t0)
        mesh_s.append(fs.quality.get("mesh_seconds", float("nan")))
    q = fs.quality
    return {"h_mm": h, "triangles": int(len(fs.faces)), "vertices": int(len(fs.vertices)),
            "total_s": min(times), "mesh_seconds": min(mesh_s), "all_total_s": times,
            "frac_min_angle_ge_20": q.get("frac_min_angle_ge_20"),
            "min_angle_p1_deg": q.get("min_angle_p1_deg")}


# --------------------------------------------------------------------------------------------
# Solvers

def _load(case, size):
    import numpy as np
    d = np.load(mesh_path(case, size))
    return d["V"], d["F"]


def our_energy(V, F, uv):
    """alpha = 0 (ARAP) energy of uv with our own function, mm^2."""
    from ImoldWorkbench.Solver.mapping import (gradient_operator, jacobians_from, local_targets,
                                               map_energy)
    G, areas = gradient_operator(V, F)
    J = jacobians_from(G, uv)
    return map_energy(J, local_targets(J, 0.0), areas)


def worker_ours(a):
    import numpy as np
    if a.backend:
        os.environ["IMOLD_SPARSE_BACKEND"] = a.backend
    if a.fc_env:
        # FreeCAD's own interpreter: importing FreeCAD puts AdditionalPythonPackages on sys.path.
        from ImoldWorkbench.app.freecad_env import ensure_freecad
        ensure_freecad()
    from ImoldWorkbench.Solver import solve_forming_map
    V, F = _load(a.case, a.size)
    base_rss = peak_rss_mb()
    runs = []
    for _ in range(a.repeats):
        stamps = []
        t0 = time.perf_counter()
        fm = solve_forming_map(V, F, alpha=a.alpha, boundary=BOUNDARY[a.case], tol=TOL,
                               max_iterations=a.max_iterations,
                               progress=lambda i, e: stamps.append(time.perf_counter()))
        total = time.perf_counter() - t0
        d = np.diff(np.r_[stamps])
        per_it = float(np.median(d)) if len(d) else float("nan")
        runs.append({"total_s": total, "per_iter_s": per_it,
                     "setup_s": (stamps[0] - t0) - per_it if stamps else float("nan"),
                     "loop_s": stamps[-1] - stamps[0] + per_it if stamps else float("nan")})
    best = min(runs, key=lambda r: r["total_s"])
    rss = peak_rss_mb()
    tag = ("_fc" if a.fc_env else "") + (f"_{a.backend}" if a.backend else "")
    uvp = os.path.join(OUT, f"uv_ours{tag}_{a.case}_{a.size}_a{a.alpha:g}.npy")
    np.save(uvp, fm.uv)
    res = dict(best)
    res.update({"alpha": a.alpha, "iterations": int(fm.iterations), "converged": bool(fm.converged),
                "energy_internal": float(fm.energy), "energy": our_energy(V, F, fm.uv),
                "folded": int(np.sum(fm.folded())), "backend": fm.solver_backend,
                "init": fm.init, "fixed": [int(i) for i in np.atleast_1d(fm.fixed)[:1]],
                "n_fixed": int(len(np.atleast_1d(fm.fixed))),
                "all_total_s": [r["total_s"] for r in runs], "peak_rss_mb": rss,
                "rss_after_load_mb": base_rss, "uv_path": uvp,
                "python": sys.executable, "numpy": np.__version__,
                "scipy": __import__("scipy").__version__})
    return res


def worker_igl(a):
    """libigl ARAP on the same mesh: the iterations needed to reach our energy, then timed runs."""
    import numpy as np
    import igl
    from ImoldWorkbench.Solver import TriMesh
    V, F = _load(a.case, a.size)
    V = np.ascontiguousarray(V, dtype=np.float64)
    F = np.ascontiguousarray(F, dtype=np.int64)
    target = a.target_energy
    base_rss = peak_rss_mb()
    mesh = TriMesh(V, F)   # not timed: only to pick the same boundary/pin as our solver
    loop = mesh.boundary_loop.astype(np.int64)
    del mesh

    def init_and_pre(max_iter):
        if a.case == "cap":
            bnd = loop
            bc = igl.map_vertices_to_circle(np.asfortranarray(V), bnd.astype(np.int32))
            U0 = igl.harmonic(V, F, bnd, np.ascontiguousarray(bc), 1)
            b = np.array([a.pin], dtype=np.int64)   # ONE pinned vertex, as ours
            bcp = U0[b]
        else:
            b = loop
            bcp = np.ascontiguousarray(V[loop, :2])  # frame fixed flat: same vertices/positions
            U0 = igl.harmonic(V, F, b, bcp, 1)
        d = igl.ARAPData()
        d.with_dynamics = False
        d.max_iter = max_iter
        igl.arap_precomputation(V, F, 2, b.astype(np.int32), d)
        return U0, bcp, d

    # 1) iteration count needed to reach our final energy within 1e-6 relative (one at a time;
    #    arap_solve without dynamics is stateless apart from U, so k calls of 1 = 1 call of k).
    U0, bcp, d = init_and_pre(1)
    U = U0
    hist = [our_energy(V, F, U)]
    need = None
    k = 0
    while k < a.igl_cap:
        U = igl.arap_solve(bcp, d, U)
        k += 1
        e = our_energy(V, F, U)
        hist.append(e)
        if e <= target * (1 + 1e-6):
            need = k
            break
    reached = need is not None
    k_run = need if reached else k
    # For information: iterations until libigl meets OUR stopping test (|dE| <= 1e-8 E).
    k_same = None
    for j in range(1, len(hist)):
        if abs(hist[j - 1] - hist[j]) <= TOL * hist[j - 1]:
            k_same = j
            break
    while k_same is None and k < a.igl_cap:
        U = igl.arap_solve(bcp, d, U)
        k += 1
        hist.append(our_energy(V, F, U))
        if abs(hist[-2] - hist[-1]) <= TOL * hist[-2]:
            k_same = k
    del U, U0, d
    # 2) timed runs: harmonic init + precomputation + k_run iterations, min of repeats.
    runs = []
    for _ in range(a.repeats):
        t0 = time.perf_counter()
        U0, bcp, d = init_and_pre(k_run)
        t1 = time.perf_counter()
        U = igl.arap_solve(bcp, d, U0)
        t2 = time.perf_counter()
        runs.append({"total_s": t2 - t0, "setup_s": t1 - t0, "iters_s": t2 - t1})
    best = min(runs, key=lambda r: r["total_s"])
    per_it = min(r["iters_s"] for r in runs) / max(k_run, 1)
    rss = peak_rss_mb()
    e_final = our_energy(V, F, U)
    np.save(os.path.join(OUT, f"uv_igl_{a.case}_{a.size}.npy"), U)
    res = dict(best)
    res.update({"iterations_same_stop_test": k_same,
                "energy_same_stop_test": hist[k_same] if k_same else None,
                "energy_history": hist[:60],
                "iterations": int(k_run), "reached_target": reached, "target_energy": target,
                "energy": e_final, "per_iter_s": per_it, "energy_first": hist[0],
                "energy_after_1": hist[1] if len(hist) > 1 else None,
                "all_total_s": [r["total_s"] for r in runs], "peak_rss_mb": rss,
                "rss_after_load_mb": base_rss})
    return res


def worker_flatmesh(a):
    """FreeCAD's FaceUnwrapper; runs under /usr/bin/python3 (numpy 1.24). Saves its uv."""
    import numpy as np
    sys.path.append(FC_LIB)
    import flatmesh
    V, F = _load(a.case, a.size)
    base_rss = peak_rss_mb()
    times = []
    for _ in range(a.repeats):
        t0 = time.perf_counter()
        fu = flatmesh.FaceUnwrapper(V, F)
        fu.findFlatNodes(a.steps, a.relax_weight)
        uv = np.array(fu.ze_nodes, dtype=float)
        times.append(time.perf_counter() - t0)
        del fu
    rss = peak_rss_mb()
    uvp = os.path.join(OUT, f"uv_flatmesh_{a.case}_{a.size}.npy")
    np.save(uvp, uv)
    return {"total_s": min(times), "all_total_s": times, "steps": a.steps,
            "relax_weight": a.relax_weight, "peak_rss_mb": rss, "rss_after_load_mb": base_rss,
            "uv_path": uvp, "uv_shape": list(uv.shape)}


def worker_profile(a):
    """Our solver stage by stage, with the module's own functions (same order as the solver)."""
    import numpy as np
    import scipy.sparse as sp
    from ImoldWorkbench.Solver import TriMesh, sheet_coordinates
    from ImoldWorkbench.Solver import mapping as M
    V, F = _load(a.case, a.size)
    st = {}

    def tic(name, fn):
        best = None
        for _ in range(a.repeats):
            t0 = time.perf_counter()
            out = fn()
            dt = time.perf_counter() - t0
            best = dt if best is None else min(best, dt)
        st[name] = best
        return out

    mesh = tic("TriMesh validation", lambda: TriMesh(V, F))
    G, areas = tic("gradient_operator", lambda: M.gradient_operator(mesh.vertices, mesh.faces))
    w = np.repeat(areas, 2)
    K = tic("K = G^T W G", lambda: (G.T @ sp.diags(w) @ G).tocsr())
    total_area = float(areas.sum())
    n, m = len(V), len(F)
    def proj():
        flat = sheet_coordinates(V)
        ok = bool(np.all(M._signed_areas_2d(flat, F) > 1e-12 * areas))
        return flat, ok
    # Both cases start from the flat projection when it does not fold (the solver's default,
    # free_init="auto"); the harmonic init is timed too for the cap, where it is the fallback.
    flat, ok = tic("init (projection + fold check)", proj)
    st["projection_fold_free"] = bool(ok)
    uv0 = flat
    if a.case == "cap":
        harm = tic("fallback init (harmonic, circle)",
                   lambda: M._harmonic_circle_init(mesh, K, total_area))
        if not ok:
            uv0 = harm
        idx = np.array([int(mesh.boundary_loop[0])])
        pos = uv0[idx]
    else:
        idx = mesh.boundary_loop
        pos = flat[idx]
    free = np.ones(n, dtype=bool)
    free[idx] = False
    fi = np.flatnonzero(free)
    Kff = tic("slice K_ff, K_fc", lambda: (K[fi][:, fi], K[:, idx]))[0]
    fact = tic("factorise K_ff", lambda: M._Factorised(Kff))
    st["backend"] = fact.backend
    base_rhs = -(K[:, idx][fi] @ pos)
    J = M.jacobians_from(G, uv0)
    T = M.local_targets(J, 0.0)
    tau = T.transpose(0, 2, 1).reshape(2 * m, 2)
    GtW = (G.T @ sp.diags(w)).tocsr()[fi]        # precomputed once, as in the solver
    rhs = tic("iter: rhs = G^T (w tau)", lambda: GtW @ tau + base_rhs)
    x = tic("iter: triangular solves", lambda: fact.solve(rhs))
    uv = uv0.copy()
    uv[fi] = x
    J = tic("iter: jacobians G @ uv", lambda: M.jacobians_from(G, uv))
    T = tic("iter: local targets (polar)", lambda: M.local_targets(J, 0.0))
    tic("iter: energy", lambda: M.map_energy(J, T, areas))
    st["factor_nnz"] = fact.fill()        # nnz(L) (Cholesky) or nnz(L+U) (SuperLU)
    # cProfile of one full solve: where the time goes inside solve_forming_map.
    import cProfile
    import io
    import pstats
    from ImoldWorkbench.Solver import solve_forming_map
    pr = cProfile.Profile()
    t0 = time.perf_counter()
    pr.enable()
    fm = solve_forming_map(V, F, alpha=0.0, boundary=BOUNDARY[a.case], tol=TOL)
    pr.disable()
    st["cprofile_solve_s"] = time.perf_counter() - t0
    st["cprofile_iterations"] = int(fm.iterations)
    buf = io.StringIO()
    pstats.Stats(pr, stream=buf).sort_stats("tottime").print_stats(14)
    with open(os.path.join(OUT, f"cprofile_{a.case}_{a.size}.txt"), "w") as fh:
        fh.write(buf.getvalue())
    buf = io.StringIO()
    pstats.Stats(pr, stream=buf).sort_stats("cumulative").print_stats(25)
    with open(os.path.join(OUT, f"cprofile_{a.case}_{a.size}.txt"), "a") as fh:
        fh.write(buf.getvalue())
    st["K_ff_nnz"] = int(Kff.nnz)
    st["n_free"] = int(len(fi))
    st["peak_rss_mb"] = peak_rss_mb()
    return st


WORKERS = {"mesh": worker_mesh, "pipeline": worker_pipeline, "ours": worker_ours,
           "igl": worker_igl, "flatmesh": worker_flatmesh, "profile": worker_profile}


# --------------------------------------------------------------------------------------------
# Driver

def run_worker(kind, python=VENV_PY, timeout=3600, **kw):
    args = [python, os.path.abspath(__file__), "--worker", kind]
    for k, v in kw.items():
        args += [f"--{k.replace('_', '-')}", str(v)]
    env = dict(os.environ, PYTHONPATH=ROOT + os.pathsep + os.environ.get("PYTHONPATH", ""))
    t0 = time.perf_counter()
    load_before = load_avg()
    p = subprocess.run(args, capture_output=True, text=True, timeout=timeout, env=env, cwd=ROOT)
    wall = time.perf_counter() - t0
    lines = [ln for ln in p.stdout.splitlines() if ln.startswith("RESULT ")]
    if p.returncode != 0 or not lines:
        tail = (p.stderr or p.stdout)[-1500:]
        print(f"  !! {kind} failed (rc {p.returncode}): {tail}", flush=True)
        return {"error": f"rc {p.returncode}: {tail}", "wall_s": wall}
    res = json.loads(lines[-1][7:])
    res["wall_s"] = wall
    res["load_before"] = load_before
    res["load_after"] = load_avg()
    return res


def fmt_t(x):
    if x is None or x != x:
        return "n/a"
    return f"{x * 1e3:.1f} ms" if x < 1 else f"{x:.2f} s"


def main_driver(args):
    os.makedirs(MESHES, exist_ok=True)
    sizes = args.sizes.split(",")
    cases = args.cases.split(",")
    args.methods = set(args.methods.split(","))
    path = os.path.join(OUT, "results.json")
    results = {}
    if os.path.exists(path) and not args.fresh:
        with open(path) as fh:
            results = json.load(fh)
    results.setdefault("_meta", {})
    results["_meta"].update({"uptime_start": subprocess.run(["uptime"], capture_output=True,
                                                            text=True).stdout.strip(),
                             "nproc": os.cpu_count()})

    def save():
        # Merge into what is on disk (another driver may have written other cases meanwhile).
        disk = {}
        if os.path.exists(path):
            with open(path) as fh:
                disk = json.load(fh)
        for key in [f"{c}_{s}" for c in cases for s in sizes]:
            if key in results:
                disk[key] = results[key]
        disk.setdefault("_meta", {}).update(results["_meta"])
        tmp = path + f".tmp{os.getpid()}"
        with open(tmp, "w") as fh:
            json.dump(disk, fh, indent=1)
        os.replace(tmp, path)

    for case in cases:
        for size in sizes:
            key = f"{case}_{size}"
            r = results.setdefault(key, {})
            big = size == "1M"
            reps = 1 if big else args.repeats
            print(f"== {key} ({BOUNDARY[case]}), h = {MESH_SIZE[case][size]} mm; load "
                  f"{load_avg()}", flush=True)
            if "mesh" not in r or args.remesh:
                r["mesh"] = run_worker("mesh", case=case, size=size, repeats=reps)
            mm = r["mesh"]
            if "error" in mm:
                continue
            print(f"  gmsh (bench-local): {mm['triangles']} triangles, {mm['vertices']} vertices;"
                  f" generate {fmt_t(mm['gmsh_generate_s'])}, with orient "
                  f"{fmt_t(mm['gmsh_total_s'])}", flush=True)
            if args.pipeline and case != "ico" and ("pipeline" not in r or args.remesh):
                r["pipeline"] = run_worker("pipeline", case=case, size=size, repeats=reps)
            pp = r.get("pipeline")
            if pp and "error" not in pp:
                print(f"  tessellate_mold (Part mold -> S): {pp['triangles']} triangles, total "
                      f"{fmt_t(pp['total_s'])} (gmsh part {fmt_t(pp['mesh_seconds'])}), "
                      f"min angle >= 20 deg: {pp['frac_min_angle_ge_20']}", flush=True)
            save()
            if "ours" in args.methods:
                r["ours"] = run_worker("ours", case=case, size=size, repeats=reps, alpha=0.0,
                                       max_iterations=args.max_iterations)
                o = r["ours"]
                if "error" not in o:
                    print(f"  ours a=0: total {fmt_t(o['total_s'])} = setup {fmt_t(o['setup_s'])}"
                          f" + {o['iterations']} it x {fmt_t(o['per_iter_s'])}; converged "
                          f"{o['converged']}; E = {o['energy']:.9g}; peak {o['peak_rss_mb']:.0f} MB"
                          f" ({o['backend']}, init {o['init']})", flush=True)
                save()
            if "petg" in args.methods:
                r["ours_petg"] = run_worker("ours", case=case, size=size, repeats=reps,
                                            alpha=PETG, max_iterations=args.max_iterations)
                o = r["ours_petg"]
                if "error" not in o:
                    print(f"  ours a={PETG}: total {fmt_t(o['total_s'])}, {o['iterations']} it x "
                          f"{fmt_t(o['per_iter_s'])}, converged {o['converged']}, peak "
                          f"{o['peak_rss_mb']:.0f} MB", flush=True)
                save()
            o = r.get("ours", {})
            if "igl" in args.methods and "energy" in o:
                r["igl"] = run_worker("igl", case=case, size=size, repeats=reps,
                                      target_energy=repr(o["energy"]), pin=o["fixed"][0],
                                      igl_cap=args.igl_cap)
                g = r["igl"]
                if "error" not in g:
                    print(f"  libigl ARAP: total {fmt_t(g['total_s'])} = harmonic+precomp "
                          f"{fmt_t(g['setup_s'])} + {g['iterations']} it x "
                          f"{fmt_t(g['per_iter_s'])}; reached our E: {g['reached_target']}; "
                          f"E = {g['energy']:.9g}; peak {g['peak_rss_mb']:.0f} MB", flush=True)
                    print(f"  libigl to OUR stopping test (|dE|<=1e-8 E): "
                          f"{g['iterations_same_stop_test']} it, E = {g['energy_same_stop_test']}",
                          flush=True)
                    print(f"  ratio ours/libigl: total {o['total_s'] / g['total_s']:.3f}, "
                          f"per iteration {o['per_iter_s'] / g['per_iter_s']:.3f}", flush=True)
                save()
            for meth, bk in (("fc", ""), ("fc_superlu", "superlu")):
                if meth not in args.methods:
                    continue
                kw = dict(backend=bk) if bk else {}
                r["ours_" + meth] = run_worker("ours", python=FC_PY, case=case, size=size,
                                               repeats=reps, alpha=0.0, fc_env=1,
                                               max_iterations=args.max_iterations, **kw)
                f = r["ours_" + meth]
                if "error" not in f:
                    v = r.get("ours", {})
                    vs = f"; FreeCAD/venv {f['total_s'] / v['total_s']:.2f}" \
                        if "total_s" in v else ""
                    print(f"  FreeCAD's interpreter ({f['backend']}): total {fmt_t(f['total_s'])}"
                          f" = setup {fmt_t(f['setup_s'])} + {f['iterations']} it x "
                          f"{fmt_t(f['per_iter_s'])}; E = {f['energy']:.9g}; peak "
                          f"{f['peak_rss_mb']:.0f} MB{vs}", flush=True)
                save()
            if "flatmesh" in args.methods and size != "1M":
                fr = run_worker("flatmesh", python=FC_PY, case=case, size=size,
                                repeats=1 if size == "100k" else reps, steps=args.fm_steps,
                                relax_weight=args.fm_relax)
                if "error" not in fr:
                    import numpy as np
                    V, F = _load(case, size)
                    uv = np.load(fr["uv_path"])
                    fr["energy"] = our_energy(V, F, uv)
                    from ImoldWorkbench.Solver.mapping import _signed_areas_2d
                    sa = _signed_areas_2d(uv, F)
                    fr["folded"] = int(min(np.sum(sa <= 0), np.sum(sa >= 0)))
                    print(f"  flatmesh: {fmt_t(fr['total_s'])}, E = {fr['energy']:.9g}"
                          f"{' (free unwrap, not clamped)' if case == 'sheet' else ''}; peak "
                          f"{fr['peak_rss_mb']:.0f} MB", flush=True)
                r["flatmesh"] = fr
                save()
            if "profile" in args.methods:
                r["profile"] = run_worker("profile", case=case, size=size, repeats=reps)
                pr = r["profile"]
                if "error" not in pr:
                    print("  profile: " + "; ".join(
                        f"{k} {fmt_t(v) if isinstance(v, float) else v}" for k, v in pr.items()
                        if k not in ("peak_rss_mb",)), flush=True)
                save()
            r["uptime"] = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
            save()
    results["_meta"]["uptime_end"] = subprocess.run(["uptime"], capture_output=True,
                                                    text=True).stdout.strip()
    save()
    with open(path) as fh:
        print_summary(json.load(fh), sizes, cases)


def print_summary(results, sizes, cases):
    print("\n| case | tris | tess gmsh | tess pipeline | ours it | ours per-it | ours total | "
          "ours peak MB | igl it | igl per-it | igl total | igl peak MB | ours/igl total | "
          "ours/igl per-it | flatmesh | E ours | E igl | E flatmesh |")
    print("|" + "---|" * 18)
    for case in cases:
        for size in sizes:
            r = results.get(f"{case}_{size}", {})
            mm, pp = r.get("mesh", {}), r.get("pipeline", {})
            o, g, fm = r.get("ours", {}), r.get("igl", {}), r.get("flatmesh", {})
            ok = lambda d: d and "error" not in d  # noqa: E731
            row = [f"{case} {size}", str(mm.get("triangles", "?")),
                   fmt_t(mm.get("gmsh_total_s")), fmt_t(pp.get("total_s")) if ok(pp) else "n/a"]
            row += [str(o.get("iterations", "?")), fmt_t(o.get("per_iter_s")),
                    fmt_t(o.get("total_s")), f"{o.get('peak_rss_mb', float('nan')):.0f}"] \
                if ok(o) else ["n/a"] * 4
            row += [str(g.get("iterations", "?")) + ("" if g.get("reached_target") else " (cap)"),
                    fmt_t(g.get("per_iter_s")), fmt_t(g.get("total_s")),
                    f"{g.get('peak_rss_mb', float('nan')):.0f}"] if ok(g) else ["n/a"] * 4
            if ok(o) and ok(g):
                row += [f"{o['total_s'] / g['total_s']:.2f}", f"{o['per_iter_s'] / g['per_iter_s']:.2f}"]
            else:
                row += ["n/a", "n/a"]
            row += [fmt_t(fm.get("total_s")) if ok(fm) else "not run"]
            row += [f"{o['energy']:.6g}" if ok(o) else "n/a", f"{g['energy']:.6g}" if ok(g) else "n/a",
                    f"{fm['energy']:.6g}" if ok(fm) and "energy" in fm else "n/a"]
            print("| " + " | ".join(row) + " |")
    if any(f"ours_{m}" in results.get(f"{c}_{s}", {}) for c in cases for s in sizes
           for m in ("fc", "fc_superlu")):
        print("\n| case | tris | venv (backend) | FreeCAD's interpreter (backend) | ratio | "
              "FreeCAD, SuperLU | ratio | E venv | E FreeCAD | E SuperLU |")
        print("|" + "---|" * 10)
        for case in cases:
            for size in sizes:
                r = results.get(f"{case}_{size}", {})
                v, f, u = (r.get(k, {}) for k in ("ours", "ours_fc", "ours_fc_superlu"))
                cell = lambda d: f"{fmt_t(d['total_s'])} ({d['backend']})" \
                    if "total_s" in d else "n/a"  # noqa: E731
                ratio = lambda d: f"{d['total_s'] / v['total_s']:.2f}" \
                    if "total_s" in d and "total_s" in v else "n/a"  # noqa: E731
                en = lambda d: f"{d['energy']:.9g}" if "energy" in d else "n/a"  # noqa: E731
                print(f"| {case} {size} | {r.get('mesh', {}).get('triangles', '?')} | {cell(v)} | "
                      f"{cell(f)} | {ratio(f)} | {cell(u)} | {ratio(u)} | {en(v)} | {en(f)} | "
                      f"{en(u)} |")
    print("\nTargets:")
    for case in cases:
        for size in sizes:
            r = results.get(f"{case}_{size}", {})
            o, g = r.get("ours", {}), r.get("igl", {})
            if "total_s" not in o:
                continue
            if "total_s" in g:
                ratio = o["total_s"] / g["total_s"]
                print(f"  {case} {size}: ours/libigl = {ratio:.3f} (target <= 0.5): "
                      f"{'MET' if ratio <= 0.5 else 'MISSED'}")
            if size == "100k":
                print(f"  {case} 100k: converged in {o['total_s']:.3f} s (target < 1 s): "
                      f"{'MET' if o['total_s'] < 1 and o['converged'] else 'MISSED'}")
            if size == "1M":
                print(f"  {case} 1M: {o['total_s']:.2f} s (target < 20 s): "
                      f"{'MET' if o['total_s'] < 20 and o['converged'] else 'MISSED'}; peak "
                      f"{o['peak_rss_mb'] / 1024:.2f} GB (target < 6 GB): "
                      f"{'MET' if o['peak_rss_mb'] < 6 * 1024 else 'MISSED'}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--worker", choices=sorted(WORKERS))
    ap.add_argument("--sizes", default="10k,100k,1M")
    ap.add_argument("--cases", default="cap,sheet")
    ap.add_argument("--methods", default="ours,petg,igl,flatmesh,profile")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--no-pipeline", dest="pipeline", action="store_false")
    ap.add_argument("--remesh", action="store_true", help="re-run the tessellation workers")
    ap.add_argument("--summary", action="store_true",
                    help="only print the table and targets from bench/out/results.json")
    ap.add_argument("--fresh", action="store_true", help="ignore bench/out/results.json")
    ap.add_argument("--max-iterations", type=int, default=5000)
    ap.add_argument("--igl-cap", type=int, default=5000)
    ap.add_argument("--fm-steps", type=int, default=5)
    ap.add_argument("--fm-relax", type=float, default=0.95)
    # worker arguments
    ap.add_argument("--case")
    ap.add_argument("--size")
    ap.add_argument("--alpha", type=float, default=0.0)
    ap.add_argument("--target-energy", type=float)
    ap.add_argument("--pin", type=int)
    ap.add_argument("--steps", type=int, default=5)
    ap.add_argument("--relax-weight", type=float, default=0.95)
    ap.add_argument("--backend", default="", help="worker ours: IMOLD_SPARSE_BACKEND")
    ap.add_argument("--fc-env", type=int, default=0, help="worker ours: import FreeCAD first")
    a = ap.parse_args()
    if ROOT not in sys.path:
        sys.path.insert(0, ROOT)
    if a.worker:
        res = WORKERS[a.worker](a)
        print("RESULT " + json.dumps(res), flush=True)
        return 0
    if a.summary:
        with open(os.path.join(OUT, "results.json")) as fh:
            print_summary(json.load(fh), a.sizes.split(","), a.cases.split(","))
        return 0
    main_driver(a)
    return 0


if __name__ == "__main__":
    sys.exit(main())
