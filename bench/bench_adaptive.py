#!/usr/bin/env python3
"""Adaptive against uniform meshing of the formed surface (issue 10): triangles, mesh quality,
seconds per stage, and what the coarser mesh changes in the forming map.

For each mold: tessellate_mold(adaptive=False) and (adaptive=True) at the same finest mesh size,
solve both maps (solve_forming_map, the FormingSetup's defaults), then
- areal stretch at the same 3D points: the centroids of the uniform mesh's triangles (equal
  areas, so percentiles are over the area), the adaptive value taken from the triangle the
  closest point on the adaptive mesh lies in (FormingMap.locate_3d); p50 / p95 / max of each
  field and their relative difference, plus the p95 of the pointwise relative difference
  ("all": the whole formed surface, "part": off the skirt plane);
- the demo's four traces (demo/gui_demo.TRACES: substrate polylines, Sketch or FourPoint with
  4 levels, width 1 mm, window 1 mm, the example ink): max local strain on each map;
- the gmsh seconds of the same shell with General.NumThreads 1 and 2 (``--threads``).

Molds: the demo housing (demo/demo_mold.py, its 200 x 200 mm sheet) and bench/molds.py's STEP
molds (margin 20 mm; lip_dome with allow_undercuts). Run with the venv or FreeCAD's Python:

    .venv/bin/python bench/bench_adaptive.py [--h 1.0] [--demo-h 2.0] [--threads] [names ...]
    /usr/bin/python3 bench/bench_adaptive.py ...

The controller mold is not run by default: Debian's gmsh 4.8 aborts (C++ "terminate") on its
eight 0.09 mm^2 cone pieces at the D-pad's inner corners ("The 1D mesh seems not to be forming a
closed loop"), with either sizing, at any mesh size; gmsh runs in a child process
(app/gmsh_process.py), so that is a TessellationError naming the face, not the end of the run.
"""

import argparse
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
NAMES = ["car_panel", "band", "boss_box", "lip_dome"]
for _p in (ROOT, os.path.join(ROOT, "demo"), HERE):
    if _p not in sys.path:
        sys.path.insert(0, _p)

from mold_steps import ensure_step  # noqa: E402

# demo/gui_demo.TRACES (that module runs inside the GUI): name, substrate points, smoothing.
DEMO_TRACES = [
    ("CornerCrossing", [(38.0, 22.0), (70.0, 45.0)], "Sketch"),
    ("SkirtBus", [(-85.0, -85.0), (-50.0, -62.0), (0.0, -72.0), (50.0, -62.0), (85.0, -85.0)],
     "FourPoint"),
    ("TopWave", [(-26.0, -14.0), (-22.0, -5.0), (-26.0, 5.0), (-22.0, 14.0)], "FourPoint"),
    ("DomeTop", [(-8.0, -8.0), (8.0, 8.0)], "Sketch"),
]


def load_mold(name):
    """(shape, tessellate_mold keywords) of a bench mold or the demo."""
    import Part
    if name == "demo":
        import demo_mold
        return demo_mold.mold_shape(), {"sheet": demo_mold.SHEET}
    s = Part.Shape()
    s.read(ensure_step(name))
    return s.Solids[0], {"margin": 20.0, "allow_undercuts": True}


def solve(fs):
    from ImoldWorkbench.Solver import solve_forming_map
    t = time.perf_counter()
    fm = solve_forming_map(fs.vertices, fs.faces, boundary=fs.boundary,
                           draw_direction=fs.draw_direction)
    return fm, time.perf_counter() - t


def compare_stretch(fu, fa, level):
    """Areal stretch of maps fu (uniform) and fa (adaptive) at fu's triangle centroids: dict
    region -> (p50, p95, max of each, p95 pointwise relative difference)."""
    au = np.asarray(fu.areal_stretch(), dtype=float)
    P = fu.vertices[fu.faces].mean(axis=1)
    face, _, _ = fa.locate_3d(P)
    aa = np.asarray(fa.areal_stretch(), dtype=float)[face]
    part = fu.vertices[fu.faces][:, :, 2].max(axis=1) > level + 1e-6
    out = {}
    for region, m in (("all", np.ones(len(au), bool)), ("part", part)):
        x, y = au[m], aa[m]
        stats = [(float(np.percentile(x, q)), float(np.percentile(y, q))) for q in (50, 95)]
        stats.append((float(x.max()), float(y.max())))
        out[region] = {"stats": stats,
                       "pointwise_p95": float(np.percentile(np.abs(y / x - 1), 95))}
    return out


def trace_strains(fm):
    from ImoldWorkbench.Solver.curves import attach_curve, four_point_subdivide
    from ImoldWorkbench.Solver.ink import example_ink_path, load_ink
    from ImoldWorkbench.Solver.strain import evaluate_trace
    ink = load_ink(example_ink_path())
    out = {}
    for name, pts, smoothing in DEMO_TRACES:
        p = np.asarray(pts, dtype=float)
        if smoothing == "FourPoint":
            p = four_point_subdivide(p, 4)
        r = evaluate_trace(fm, attach_curve(fm, p), 1.0, ink, 1.0)
        out[name] = float(r.max_local_strain)
    return out


def gmsh_threads(shape, kw, h, adaptive):
    """gmsh seconds of the formed shell with 1 and 2 threads (mesh_shell alone)."""
    from ImoldWorkbench.app import tessellation as T
    d = (0.0, 0.0, 1.0)
    base = T.find_base_face(shape, d)
    frame = T.sheet_frame(shape, base, d, margin=kw.get("margin"), sheet=kw.get("sheet"))
    shell = T.build_formed_shell(shape, d, base, frame=frame)
    out = {}
    for n in (1, 2):
        _, F, st = T.mesh_shell(shell, h, adaptive=adaptive, threads=n)
        out[n] = (st["gmsh_run_seconds"], len(F))
    return out


def run(name, h, threads):
    from ImoldWorkbench.app import tessellation as T
    shape, kw = load_mold(name)
    row = {"name": name, "h": h}
    maps = {}
    for adaptive in (False, True):
        t = time.perf_counter()
        fs = T.tessellate_mold(shape, mesh_size=h, adaptive=adaptive, **kw)
        wall = time.perf_counter() - t
        fm, t_solve = solve(fs)
        q = fs.quality
        key = "adaptive" if adaptive else "uniform"
        maps[key] = fm
        row[key] = {"triangles": q["triangles"], "q20": q["frac_min_angle_ge_20"],
                    "p1": q["min_angle_p1_deg"], "tessellate_s": wall, "solve_s": t_solve,
                    "iterations": fm.iterations, "stages": q["stages"],
                    "gmsh_s": q["gmsh_run_seconds"], "level": float(fs.vertices[:, 2].min())}
    row["ratio"] = row["uniform"]["triangles"] / row["adaptive"]["triangles"]
    row["stretch"] = compare_stretch(maps["uniform"], maps["adaptive"], row["uniform"]["level"])
    if name == "demo":
        row["traces"] = {k: trace_strains(m) for k, m in maps.items()}
    if threads:
        row["threads"] = {k: gmsh_threads(shape, kw, h, k == "adaptive")
                          for k in ("uniform", "adaptive")}
    return row


def report(rows):
    lines = ["| mold | h mm | uniform tri | adaptive tri | ratio | >=20 deg u / a | p1 deg u / a | "
             "tessellate s u / a | solve s u / a |", "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        u, a = r["uniform"], r["adaptive"]
        lines.append(f"| {r['name']} | {r['h']:g} | {u['triangles']} | {a['triangles']} | "
                     f"{r['ratio']:.2f} | {100 * u['q20']:.2f} / {100 * a['q20']:.2f} % | "
                     f"{u['p1']:.1f} / {a['p1']:.1f} | {u['tessellate_s']:.2f} / "
                     f"{a['tessellate_s']:.2f} | {u['solve_s']:.2f} / {a['solve_s']:.2f} |")
    lines += ["", "Areal stretch at the uniform mesh's triangle centroids, uniform / adaptive "
              "(relative difference); pointwise: p95 of |adaptive / uniform - 1|.", "",
              "| mold | region | p50 | p95 | max | pointwise p95 |", "|---|---|---|---|---|---|"]
    for r in rows:
        for region, s in r["stretch"].items():
            cells = [f"{x:.4f} / {y:.4f} ({100 * (y / x - 1):+.2f} %)" for x, y in s["stats"]]
            lines.append(f"| {r['name']} | {region} | " + " | ".join(cells) +
                         f" | {100 * s['pointwise_p95']:.2f} % |")
    for r in rows:
        if "traces" in r:
            lines += ["", f"Demo traces, max local strain (h = {r['h']:g} mm):", "",
                      "| trace | uniform | adaptive | difference |", "|---|---|---|---|"]
            for name in r["traces"]["uniform"]:
                x, y = r["traces"]["uniform"][name], r["traces"]["adaptive"][name]
                lines.append(f"| {name} | {x:.4f} | {y:.4f} | {y - x:+.4f} |")
    lines += ["", "Stage seconds (wall) of tessellate_mold, uniform / adaptive:", "",
              "| mold | " + " | ".join(rows[0]["uniform"]["stages"]) + " |",
              "|---|" + "---|" * len(rows[0]["uniform"]["stages"])]
    for r in rows:
        su, sa = r["uniform"]["stages"], r["adaptive"]["stages"]
        lines.append(f"| {r['name']} | " + " | ".join(f"{su[k]:.2f} / {sa.get(k, 0):.2f}"
                                                       for k in su) + " |")
    if any("threads" in r for r in rows):
        lines += ["", "gmsh seconds (mesh_shell's gmsh run) with General.NumThreads 1 / 2:", "",
                  "| mold | uniform 1 / 2 threads | adaptive 1 / 2 threads |", "|---|---|---|"]
        for r in rows:
            if "threads" in r:
                t = r["threads"]
                lines.append(f"| {r['name']} | " + " | ".join(
                    f"{t[k][1][0]:.2f} / {t[k][2][0]:.2f} s ({t[k][1][1]} / {t[k][2][1]} tri)"
                    for k in ("uniform", "adaptive")) + " |")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("names", nargs="*", help="demo and/or bench molds (default: all)")
    ap.add_argument("--h", type=float, default=1.0, help="finest mesh size of the bench molds")
    ap.add_argument("--demo-h", type=float, default=2.0, help="mesh size of the demo (its "
                    "default)")
    ap.add_argument("--threads", action="store_true", help="also time gmsh with 2 threads")
    a = ap.parse_args(argv)
    from ImoldWorkbench.app.freecad_env import ensure_freecad
    ensure_freecad()
    print(f"python {sys.executable} numpy {np.__version__} load {os.getloadavg()[0]:.2f}",
          flush=True)
    from ImoldWorkbench.app import gmsh_session
    print("sizing: " + ", ".join(f"{k[9:].lower()} {getattr(gmsh_session, k):g}"
                                 for k in sorted(dir(gmsh_session)) if k.startswith("ADAPTIVE_")),
          flush=True)
    rows = []
    for name in a.names or ["demo"] + NAMES:
        rows.append(run(name, a.demo_h if name == "demo" else a.h, a.threads))
        print(f"{name}: {rows[-1]['uniform']['triangles']} -> {rows[-1]['adaptive']['triangles']}"
              f" triangles", flush=True)
    print(report(rows))
    print(f"load average at the end: {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
