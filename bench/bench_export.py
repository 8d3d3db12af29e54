"""Benchmark: the print layers and every 2D exporter for 500 traces and 100 components.

Synthetic design on a 400 x 300 mm sheet (seeded): 500 traces of 3-6 random points (widths
0.3-1.5 mm, 250 nets, so many cross and get dielectric patches), 100 four-pad components
(400 pads, 400 conductive dots, 100 structural dots). Times: building the PrintLayers (shapely
buffers, unions, crossing search) and writing DXF, Gerber (six files), SVG, PDF proof, placement
and dispense CSV through one atomic StagedOutputs, then the STEP of the formed circuit: the same
traces (smoothed as the Trace objects do, four-point, 3 levels; ones the strip cannot print are
left out and counted) and components (pads, 1.6 x 3.2 x 1.1 mm body boxes) on a forming map of
the sheet over two smooth bumps (grid mesh, clamped solve; the solve is timed apart, not part of
the export). Target for the whole export with STEP: < 30 s; the demo's: < 5 s. Each stage is
reported as wall and CPU time (the CPU time of this process: a fairer number on a machine
shared with other jobs), with the STEP's faces by item and surface type.

Run: .venv/bin/python bench/bench_export.py [--traces 500] [--components 100] [--out DIR]
     [--no-step] [--mesh 4.0]
     (also under FreeCAD's interpreter: /usr/bin/python3 bench/bench_export.py)
"""

import argparse
import os
import platform
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from ImoldWorkbench.app import atomic_write, export_dxf, export_gerber, export_pdf  # noqa: E402
from ImoldWorkbench.app import export_placement, export_svg  # noqa: E402
from ImoldWorkbench.app.print_geometry import build_print_layers  # noqa: E402


def synthetic_design(n_traces, n_components, seed=1, sheet=(400.0, 300.0)):
    rng = np.random.default_rng(seed)
    w, h = sheet
    inner = (-0.5 * w + 15, -0.5 * h + 15, 0.5 * w - 15, 0.5 * h - 15)
    traces = []
    for i in range(n_traces):
        k = int(rng.integers(3, 7))
        start = rng.uniform(inner[:2], inner[2:])
        steps = rng.normal(0.0, 12.0, (k - 1, 2))
        pts = np.clip(np.vstack([start, start + np.cumsum(steps, axis=0)]), inner[:2], inner[2:])
        traces.append({"name": "T%d" % (i + 1), "net": "N%d" % (i % 250),
                       "points": pts, "width": float(rng.uniform(0.3, 1.5))})
    pads, cdots, sdots, comps = [], [], [], []
    for j in range(n_components):
        cx, cy = rng.uniform(inner[:2], inner[2:])
        ref = "U%d" % (j + 1)
        comps.append({"ref": ref, "value": "LED", "package": "LED_1206", "x": cx, "y": cy,
                      "rotation": float(rng.uniform(-180, 180))})
        sdots.append({"ref": ref, "x": cx, "y": cy, "diameter": 2.0})
        for p, (dx, dy) in enumerate([(-2, -1), (2, -1), (2, 1), (-2, 1)]):
            x, y = cx + dx, cy + dy
            pads.append({"name": "%s.%d" % (ref, p + 1), "net": "N%d" % ((j + p) % 250),
                         "polygon": [(x - 0.5, y - 0.4), (x + 0.5, y - 0.4), (x + 0.5, y + 0.4),
                                     (x - 0.5, y + 0.4)]})
            cdots.append({"ref": ref, "pad": str(p + 1), "x": x, "y": y, "diameter": 0.5})
    outline = [(-0.5 * w, -0.5 * h), (0.5 * w, -0.5 * h), (0.5 * w, 0.5 * h), (-0.5 * w, 0.5 * h)]
    return {"traces": traces, "pads": pads, "conductive_dots": cdots, "structural_dots": sdots,
            "outline": outline}, comps


def bump_map(sheet=(400.0, 300.0), h=4.0):
    """A FormingMap of the sheet drawn over two Gaussian bumps (20 and 12 mm high): grid mesh,
    clamped solve. Returns (fmap, solve seconds)."""
    from ImoldWorkbench.Solver.mapping import solve_forming_map
    w, hh = sheet
    nx, ny = int(round(w / h)) + 1, int(round(hh / h)) + 1
    x, y = np.meshgrid(np.linspace(-w / 2, w / 2, nx), np.linspace(-hh / 2, hh / 2, ny),
                       indexing="ij")
    z = 20.0 * np.exp(-((x + 60) ** 2 + y ** 2) / (2 * 45.0 ** 2)) + \
        12.0 * np.exp(-((x - 90) ** 2 + (y - 40) ** 2) / (2 * 30.0 ** 2))
    V = np.column_stack([x.ravel(), y.ravel(), z.ravel()])
    i = np.arange(nx - 1)[:, None] * ny + np.arange(ny - 1)[None, :]
    i = i.ravel()
    F = np.vstack([np.column_stack([i, i + ny, i + ny + 1]), np.column_stack([i, i + ny + 1, i + 1])])
    t0 = time.perf_counter()
    fmap = solve_forming_map(V, F, boundary="clamped")
    return fmap, time.perf_counter() - t0


def step_items(fmap, design, comps):
    """(traces, components, dropped) for app.export_step from the synthetic design."""
    from ImoldWorkbench.app.export_step import strip_sides
    from ImoldWorkbench.Solver.curves import four_point_subdivide
    traces, dropped = [], 0
    for t in design["traces"]:
        pts = np.asarray(t["points"], dtype=float)
        pts = pts[np.r_[True, np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-6]]
        try:
            pts = four_point_subdivide(pts, 3, False)
            strip_sides(pts, t["width"])
        except Exception:           # (CurveError: fewer than 2 points left after clipping)
            dropped += 1
            continue
        traces.append({"name": t["name"], "net": t["net"], "points2d": pts, "width": t["width"]})
    pads = {}
    for p in design["pads"]:
        ref, num = p["name"].split(".")
        pads.setdefault(ref, []).append({"number": num, "polygon": np.asarray(p["polygon"])})
    out = []
    for c in comps:
        face, _b = fmap.locate_2d(np.array([[c["x"], c["y"]]]))
        tri = fmap.vertices[fmap.faces[face[0]]]
        n = np.cross(tri[1] - tri[0], tri[2] - tri[0])
        n /= np.linalg.norm(n)
        e1 = np.cross([0.0, 1.0, 0.0], n)
        e1 /= np.linalg.norm(e1)
        body = {"origin": fmap.to_3d(np.array([c["x"], c["y"]])), "normal": n, "e1": e1,
                "e2": np.cross(n, e1), "size": (3.2, 1.6, 1.1)}
        out.append({"ref": c["ref"], "value": c["value"], "package": c["package"],
                    "pads": pads.get(c["ref"], []), "body": body})
    return traces, out, dropped


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--traces", type=int, default=500)
    ap.add_argument("--components", type=int, default=100)
    ap.add_argument("--out", default=os.path.join(ROOT, "bench", "out", "export"))
    ap.add_argument("--no-step", action="store_true", help="leave the STEP stage out")
    ap.add_argument("--mesh", type=float, default=4.0, help="grid mesh size of the map, mm")
    a = ap.parse_args(argv)
    os.makedirs(a.out, exist_ok=True)
    design, comps = synthetic_design(a.traces, a.components)
    times, cpu = {}, {}
    t0, c0 = time.perf_counter(), time.process_time()
    layers = build_print_layers(**design)
    times["print layers"] = time.perf_counter() - t0
    cpu["print layers"] = time.process_time() - c0
    t_all, c_all = time.perf_counter(), time.process_time()
    with atomic_write.StagedOutputs() as out:
        steps = [("dxf", lambda: export_dxf.stage_dxf(out, layers, os.path.join(a.out, "b.dxf"))),
                 ("gerber (6 files)", lambda: export_gerber.stage_gerbers(out, layers, a.out,
                                                                          "b")),
                 ("svg", lambda: export_svg.stage_svg(out, layers, os.path.join(a.out, "b.svg"))),
                 ("pdf", lambda: export_pdf.stage_pdf(out, layers, os.path.join(a.out, "b.pdf"),
                                                      part="bench")),
                 ("placement + dispense csv", lambda: (
                     export_placement.stage_placement(out, comps, os.path.join(a.out,
                                                                               "b-pos.csv")),
                     export_placement.stage_dispense(out, layers, os.path.join(a.out,
                                                                               "b-dispense.csv"))))]
        if not a.no_step:
            from ImoldWorkbench.app.freecad_env import ensure_freecad
            ensure_freecad()
            from ImoldWorkbench.app import export_step
            fmap, solve_s = bump_map(h=a.mesh)
            tr, cs, dropped = step_items(fmap, design, comps)
            shapes = []
            steps += [("step: shapes", lambda: shapes.extend(
                          export_step.formed_circuit_shapes(fmap, tr, cs))),
                      ("step: write", lambda: export_step.stage_step(
                          out, os.path.join(a.out, "b-formed.step"), shapes))]
        for name, step in steps:
            t0, c0 = time.perf_counter(), time.process_time()
            step()
            times[name] = time.perf_counter() - t0
            cpu[name] = time.process_time() - c0
        t0, c0 = time.perf_counter(), time.process_time()
        out.commit()
        times["commit (rename all)"] = time.perf_counter() - t0
        cpu["commit (rename all)"] = time.process_time() - c0
    times["all exporters"] = time.perf_counter() - t_all
    cpu["all exporters"] = time.process_time() - c_all
    import shapely
    import ezdxf
    print("bench_export: %d traces, %d components (%d pads); python %s, shapely %s, ezdxf %s"
          % (a.traces, a.components, len(design["pads"]), platform.python_version(),
             shapely.__version__, ezdxf.__version__))
    s = layers.summary()
    print("  layers: " + ", ".join("%s %d polygons" % (k, v["polygons"]) for k, v in s.items()))
    print("  crossings %d, warnings %d" % (len(layers.crossings), len(layers.warnings)))
    if not a.no_step:
        kinds = {}
        for n, s in shapes:
            what = n.split(" ")[0]                         # trace / pad / body
            for f in s.Faces:
                key = (what, f.Surface.__class__.__name__)
                kinds[key] = kinds.get(key, 0) + 1
        print("  step: map %d triangles (solve %.1f s, not counted), %d traces (%d left out), "
              "%d components, %d faces (%s), %.1f MB"
              % (len(fmap.faces), solve_s, len(tr), dropped, len(cs),
                 sum(kinds.values()), ", ".join("%s %s %d" % (k[0], k[1], v)
                                                for k, v in sorted(kinds.items())),
                 os.path.getsize(os.path.join(a.out, "b-formed.step")) / 1e6))
    print("  %-26s %9s %9s" % ("stage", "wall", "cpu"))
    for name, t in times.items():
        print("  %-26s %7.3f s %7.3f s" % (name, t, cpu[name]))
    total = times["print layers"] + times["all exporters"]
    total_cpu = cpu["print layers"] + cpu["all exporters"]
    sizes = sum(os.path.getsize(os.path.join(a.out, f)) for f in os.listdir(a.out))
    print("  total %.3f s wall, %.3f s cpu (target < 30 s with STEP); load average %s; %.1f MB "
          "written to %s" % (total, total_cpu, " ".join("%.2f" % x for x in os.getloadavg()),
                             sizes / 1e6, a.out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
