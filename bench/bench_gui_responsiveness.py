#!/usr/bin/env python3
"""Benchmark: how long the FreeCAD GUI's event loop is blocked during a new forming setup.

Run:  .venv/bin/python bench/bench_gui_responsiveness.py [--mesh-sizes 2.0,0.7] [--repeats 3]
          [--before DIR]   (DIR: another copy of the repository, e.g. `git archive HEAD | tar -x
                            -C DIR`: measured in the same runs, alternately, for a before/after)
Starts the real FreeCAD GUI under Xvfb (bench/gui_responsiveness_inside.py), recomputes a new
setup on the demo housing at each mesh size (mm) while a 20 ms QTimer ticks, and prints the
largest gap between ticks (the longest time the window could not repaint), the minimum and
maximum over the repeats, and the stage messages the status bar showed.
"""

import argparse
import json
import os
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, os.path.join(ROOT, "tools"))
import fcgui  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--mesh-sizes", default="2.0,0.7")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--before", help="another copy of the repository to measure as 'before'")
    ap.add_argument("--json", help="write the raw runs here")
    a = ap.parse_args()
    codes = [("after", None)] + ([("before", os.path.abspath(a.before))] if a.before else [])
    runs = []
    loads = [os.getloadavg()[0]]
    for _ in range(a.repeats):
        for label, code in codes:
            out = os.path.join(tempfile.mkdtemp(prefix="imold-gaps-"), "result.json")
            env = {"IMOLD_GAP_MESH_SIZES": a.mesh_sizes}
            if code:
                env["IMOLD_BENCH_CODE"] = code
            res, log = fcgui.run_gui_script(os.path.join(HERE, "gui_responsiveness_inside.py"),
                                            out, env=env, timeout=900)
            if not res or not res.get("ok"):
                raise SystemExit("GUI run failed: %s\n%s" % ((res or {}).get("error"),
                                                              log[-3000:]))
            if code and os.path.realpath(res["code"]) != os.path.realpath(code):
                raise SystemExit("the 'before' run imported %s, not %s" % (res["code"], code))
            for r in res["runs"]:
                r["code"] = label
            runs.extend(res["runs"])
            loads.append(os.getloadavg()[0])
    print("load average (1 min) during the runs: %.2f - %.2f" % (min(loads), max(loads)))
    print("| code | mesh size mm | triangles | recompute s (min) | largest blocked gap s "
          "(min / max of %d) |" % a.repeats)
    print("|---|---|---|---|---|")
    for label, _ in codes[::-1]:
        for h in sorted({r["mesh_size"] for r in runs}, reverse=True):
            rs = [r for r in runs if r["mesh_size"] == h and r["code"] == label]
            gaps = [r["largest_gap_s"] for r in rs]
            print("| %s | %g | %d | %.2f | %.3f / %.3f |" % (
                label, h, rs[0]["triangles"], min(r["recompute_s"] for r in rs), min(gaps),
                max(gaps)))
    print("status-bar messages seen (last 'after' run at each size):")
    for h in sorted({r["mesh_size"] for r in runs}, reverse=True):
        rs = [r for r in runs if r["mesh_size"] == h and r["code"] == "after"]
        for m in rs[-1]["messages"]:
            print("  %g mm: %s" % (h, m))
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(runs, fh, indent=1)


if __name__ == "__main__":
    main()
