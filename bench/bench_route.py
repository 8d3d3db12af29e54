#!/usr/bin/env python3
"""Benchmark of strain-aware routing (ImoldWorkbench/Solver/routing.py).

Run:  .venv/bin/python bench/bench_route.py [--write]   (also runs with /usr/bin/python3)
Target: one route on a 100k-triangle map < 0.5 s (the per-map graph built once beforehand).

Maps (lengths mm): the ridge mold of tests/solver/test_solver_routing.py (a tent ridge 8 mm
high, 76 deg walls, 20 mm long, on a 60 x 40 mm sheet, clamped, alpha 0.2143) on a grid of
step 0.5 (19 200 triangles) and 0.22 mm (~99 000 triangles); and, when present,
bench/out/meshes/cap_100k.npz with bench/out/uv_ours_cap_100k_a0.npy (hemisphere R50 cap
from bench_forming_map.py). Cases per map: "free" (two pins either side of the ridge, no
obstacles: the route goes round the ridge's end), "obstacles" (the same with another net's
buffered trace and a pad beside both ridge ends: the test's case) and, on the ridge, "blocked"
(walls over both ends: no passing route, the least-cost one crosses the ridge).

Timings: "graph" = RouteGraph build (Jacobians) plus the per-map crossing index and point
locator on a fresh FormingMap.from_arrays (min of 3); "lattice" = the routing lattice of the
default width/clearance (0.5/0.5 mm) on it (per map and pitch, also min of 3); "route" =
route() on a map whose graph and lattice are built (obstacle masking, search window, Dijkstra,
shortcuts, tightening, smoothing, verification: everything per call), min and median wall
time of 5 runs, and the median CPU time of this process (the machine is shared:
CPU time is the steadier number under load). --write appends the printout to
bench/RESULTS_placement.md.
"""

import argparse
import os
import platform
import subprocess
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, ROOT)

from ImoldWorkbench.Solver import FormingMap, solve_forming_map  # noqa: E402
from ImoldWorkbench.Solver.curves import substrate_index  # noqa: E402
from ImoldWorkbench.Solver.routing import route, route_graph  # noqa: E402
from ImoldWorkbench.Solver.routing_lattice import lattice, lattice_pitch  # noqa: E402

TARGET = 0.5
HEADER = """
## Routing

`bench/bench_route.py`: one strain-aware route (ImoldWorkbench/Solver/routing.py) across the
ridge mold of tests/solver/test_solver_routing.py at ~20k and ~100k triangles, and across the
stored 100k hemisphere cap. Target: < 0.5 s per route with the map's graph built (the graph
build is timed separately; it happens once per map, the lattice once per map and pitch).
"free" goes round the ridge's end,
"obstacles" adds another net's trace and a pad there, "blocked" walls both ends off so the
route must cross the ridge (the slow case: the strain limit binds all along the crossing, so
the route needs many control points, each shortcut and control-point move evaluated exactly).
"""


def ridge_mold(step, hx=30.0, hy=20.0, half=8.0, foot=2.0, height=8.0):
    x = np.linspace(-hx, hx, int(round(2 * hx / step)) + 1)
    y = np.linspace(-hy, hy, int(round(2 * hy / step)) + 1)
    X, Y = np.meshgrid(x, y, indexing="ij")
    Z = height * np.clip(1.0 - np.hypot(X, np.maximum(np.abs(Y) - half, 0.0)) / foot, 0.0, 1.0)
    nu, nv = len(x), len(y)
    idx = np.arange(nu * nv).reshape(nu, nv)
    a, b = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel()
    c, e = idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    return np.c_[X.ravel(), Y.ravel(), Z.ravel()], np.r_[np.c_[a, b, c], np.c_[a, c, e]]


def box(x0, y0, x1, y1):
    return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], dtype=float)


def buffered_segment(p, q, r, n=16):
    """Stadium polygon (k,2) around segment p-q of half width r (no shapely here)."""
    p, q = np.asarray(p, float), np.asarray(q, float)
    d = (q - p) / np.linalg.norm(q - p)
    a0 = np.arctan2(d[1], d[0])
    t1 = a0 + np.pi / 2 + np.linspace(0, np.pi, n)
    t2 = a0 - np.pi / 2 + np.linspace(0, np.pi, n)
    return np.vstack([p + r * np.c_[np.cos(t1), np.sin(t1)],
                      q + r * np.c_[np.cos(t2), np.sin(t2)]])


def maps():
    for step in (0.5, 0.22):
        V, F = ridge_mold(step)
        t = time.perf_counter()
        fm = solve_forming_map(V, F, alpha=0.2143, boundary="clamped")
        a, b = fm.to_2d(np.array([[-20.0, 0.0, 0.0], [20.0, 0.0, 0.0]]))
        yield ("ridge %.2f" % step, V, F, fm.uv, "ridge mold, grid %.2f mm, solve %.2f s"
               % (step, time.perf_counter() - t), a, b, True)
    mp = os.path.join(HERE, "out", "meshes", "cap_100k.npz")
    up = os.path.join(HERE, "out", "uv_ours_cap_100k_a0.npy")
    if os.path.exists(mp) and os.path.exists(up):
        d = np.load(mp)
        uv = np.load(up)
        if uv.shape == (len(d["V"]), 2):
            fm = FormingMap.from_arrays(d["V"], d["F"], uv, validate=False)
            a, b = fm.to_2d(np.array([[-40.0, 0.0, 30.0], [40.0, 0.0, 30.0]]))
            yield "cap", d["V"], d["F"], uv, "hemisphere R50 cap (stored)", a, b, False


def run():
    lines = []
    say = lines.append
    up = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    say("- machine: %s, %d cores (shared), Python %s, numpy %s; uptime before: %s"
        % (platform.machine(), os.cpu_count(), platform.python_version(), np.__version__, up))
    for name, V, F, uv, what, a, b, ridge in maps():
        builds, lats = [], []
        for _ in range(3):
            fm = FormingMap.from_arrays(V, F, uv, validate=False)
            t = time.perf_counter()
            g = route_graph(fm)
            substrate_index(fm)
            fm.locator
            builds.append(time.perf_counter() - t)
            t = time.perf_counter()
            lat = lattice(fm, lattice_pitch(fm, 0.5, 0.5), g.A)
            lats.append(time.perf_counter() - t)
        say("- %s: %s; %d triangles, %d vertices; graph build min %.3f s (runs %s); lattice "
            "pitch %.3f mm, %d x %d nodes, build min %.3f s (runs %s)"
            % (name, what, len(F), len(V), min(builds), ", ".join("%.3f" % x for x in builds),
               lat.pitch, lat.shape[0], lat.shape[1], min(lats),
               ", ".join("%.3f" % x for x in lats)))
        mid = 0.5 * (a + b)
        cases = [("free", [])]
        if ridge:
            cases.append(("obstacles", [buffered_segment((-10.0, 9.6), (10.0, 9.6), 0.25),
                                        box(-3.0, -12.0, 3.0, -9.3)]))
            cases.append(("blocked", [box(-1.0, 5.0, 1.0, 40.0), box(-1.0, -40.0, 1.0, -5.0)]))
        else:
            cases.append(("obstacles", [box(mid[0] - 3, mid[1] - 8, mid[0] + 3, mid[1] + 8)]))
        for case, obs in cases:
            ts, cpu = [], []
            for _ in range(5):
                t, c = time.perf_counter(), time.process_time()
                r = route(fm, a, b, obstacles=obs)
                ts.append(time.perf_counter() - t)
                cpu.append(time.process_time() - c)
            med = float(np.median(ts))
            say("  - %s: route min %.3f s, median %.3f s, CPU median %.3f s (median %.2f x the "
                "%.1f s target: %s); passes %s, max local strain %.3f, length %.1f mm = %.3f x "
                "straight, %d control points, clearance %s"
                % (case, min(ts), med, float(np.median(cpu)), med / TARGET, TARGET,
                   "MET" if med < TARGET else "MISSED",
                   r.passes, r.max_local_strain, r.length2d_mm, r.length2d_mm / r.straight_mm,
                   len(r.control_points), "-" if not obs else "%.3f mm" % r.min_clearance_mm))
    say("- load average at the end: %s" % " ".join("%.2f" % x for x in os.getloadavg()))
    return lines


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--write", action="store_true", help="append to bench/RESULTS_placement.md")
    args = ap.parse_args()
    lines = run()
    print("\n".join(lines))
    if args.write:
        path = os.path.join(HERE, "RESULTS_placement.md")
        with open(path, encoding="utf-8") as f:
            have = "\n## Routing\n" in f.read()
        with open(path, "a", encoding="utf-8") as f:
            if not have:
                f.write(HEADER)
            f.write("\n### %s, bench_route.py\n\n" % time.strftime("%Y-%m-%d")
                    + "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
