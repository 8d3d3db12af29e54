#!/usr/bin/env python3
"""Benchmark: the kinds of FormingSetup recompute (issue 10, incremental recompute).

Run:  .venv/bin/python bench/bench_recompute.py [--mesh-size 0.4] [--repeats 3]
      /usr/bin/python3 bench/bench_recompute.py      (FreeCAD's own interpreter)
On the demo housing (demo/demo_mold.py, 200 x 200 mm clamped sheet; the adaptive mesh at a
finest size of 0.4 mm has about 85k triangles): the first (full) recompute, then alternately alpha 0.2143 <-> 0.25
(re-solve on the saved mesh, warm start, the factorised system reused) and a thickness change
(results only), each timed as the whole doc.recompute() and as SolveSeconds. Target: a
re-solve < 0.3 s at 100k. Prints one table; the minimum of the repeats per kind.
"""

import argparse
import os
import platform
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, ROOT)
sys.path.insert(0, os.path.join(ROOT, "demo"))

from ImoldWorkbench.app.freecad_env import ensure_freecad  # noqa: E402

FreeCAD = ensure_freecad()


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--mesh-size", type=float, default=0.4)
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args()
    import numpy
    import scipy
    import demo_mold
    import ImoldWorkbench.api as imold
    doc = FreeCAD.newDocument("bench_recompute")
    setup = imold.make_forming_setup(doc, demo_mold.add_demo_mold(doc), mesh_size=a.mesh_size)
    rows = {}

    def run(kind_wanted, change):
        change()
        t = time.perf_counter()
        doc.recompute()
        wall = time.perf_counter() - t
        if setup.RecomputeKind != kind_wanted:
            raise SystemExit("expected a %s recompute, got %s: %s" % (
                kind_wanted, setup.RecomputeKind, setup.StatusMessage))
        rows.setdefault(kind_wanted, []).append((wall, setup.SolveSeconds, setup.Iterations))

    run("full", lambda: None)
    for k in range(a.repeats):
        run("re-solve", lambda: setattr(setup, "Alpha", 0.25 if k % 2 == 0 else 0.2143))
        run("results", lambda: setattr(setup, "SheetThickness", 0.75 + 0.05 * (k + 1)))
    print("bench_recompute: demo housing, %d triangles; Python %s, numpy %s, scipy %s, %s" % (
        setup.Triangles, platform.python_version(), numpy.__version__, scipy.__version__,
        sys.executable))
    print("| recompute | whole recompute s (min) | solve s (min) | iterations |")
    print("|---|---|---|---|")
    for kind, got in rows.items():
        best = min(got)
        print("| %s | %.3f | %.3f | %s |" % (kind, best[0], min(g[1] for g in got),
                                            "/".join(str(g[2]) for g in got)))
    print("target: re-solve < 0.3 s at 100k")
    FreeCAD.closeDocument(doc.Name)


if __name__ == "__main__":
    main()
