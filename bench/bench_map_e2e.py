#!/usr/bin/env python3
"""End to end `map` (mold STEP -> FCStd) against a bare gmsh mesh of the same formed shell
(issue 10: target map wall <= 1.5x bare gmsh at ~100k triangles, venv and freecadcmd).

For each bench mold (bench/molds.py; margin 20 mm, lip_dome with --allow-undercuts) and each
interpreter, in the same run:
- map: the CLI as a user runs it, in a fresh process, timed from outside (wall seconds, the
  interpreter's start and exit included): `.venv/bin/python -m ImoldWorkbench map ...` (venv)
  or `freecadcmd ImoldWorkbench/imold_freecadcmd.py -- map ...` (FreeCAD's interpreter); its
  JSON summary gives the stage split (import, base, undercuts, frame, shell, mesh, weld_orient,
  validation, solve, document, write); "other" is the wall time outside all of them (process
  start, module imports, summary, exit).
- with --in-process-too, the map again with IMOLD_GMSH_IN_PROCESS=1 (gmsh in the map's own
  process instead of a child process): the cost of isolating gmsh (app/gmsh_process.py).
- with --baseline DIR, the map of another checkout (the code before a change), interleaved
  with the others so that all see the same load.
- bare gmsh: in a fresh process of the same interpreter, the formed shell built exactly as the
  map builds it (tessellation's own functions), handed to the mesher's own gmsh session
  (gmsh_session.run_gmsh: the same .brep, options and adaptive size field) and timed from
  gmsh.initialize to the last element read: the mesh alone, no Python around it.
CPU seconds too (the map process with its gmsh child; gmsh's own session for bare), which load
from other processes disturbs far less than wall time. Minimum of ``--repeats`` runs each
(timings on a shared 2-core machine are noisy; the load average is printed). Run:

    .venv/bin/python bench/bench_map_e2e.py [--repeats 3] [--interp venv,freecadcmd] [names]
"""

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
for _p in (ROOT, HERE):
    if _p not in sys.path:
        sys.path.insert(0, _p)

from mold_steps import ensure_step  # noqa: E402

VENV_PYTHON = os.path.join(ROOT, ".venv", "bin", "python")
SYSTEM_PYTHON = "/usr/bin/python3"
FREECAD_LIB = "/usr/lib/freecad-python3/lib"
RUNNER = os.path.join(ROOT, "ImoldWorkbench", "imold_freecadcmd.py")
# finest mesh size (mm) giving about 100k adaptive triangles on each mold
SIZES = {"car_panel": 0.85, "band": 0.34, "boss_box": 0.47, "lip_dome": 0.405}
UNDERCUT = ("lip_dome",)
STAGES = ("import", "base", "undercuts", "frame", "shell", "mesh", "weld_orient", "validation",
          "solve", "document", "write")


def bare_gmsh(step, h, adaptive=True):
    """(gmsh wall seconds, triangles, gmsh CPU seconds) of the formed shell of ``step`` at
    finest size h mm, in this process (run_bare runs it in the interpreter under test)."""
    from ImoldWorkbench.app.freecad_env import ensure_freecad
    ensure_freecad()
    import Part
    from ImoldWorkbench.app import gmsh_mesher as G
    from ImoldWorkbench.app import tessellation as T
    from ImoldWorkbench.app.gmsh_session import run_gmsh
    s = Part.Shape()
    s.read(step)
    shape = s.Solids[0]
    d = (0.0, 0.0, 1.0)
    base = T.find_base_face(shape, d)
    frame = T.sheet_frame(shape, base, d, margin=20.0)
    shell = T.build_formed_shell(shape, d, base, frame=frame)
    tmp = tempfile.mkdtemp(prefix="imold_bare_")
    try:
        brep = os.path.join(tmp, "shell.brep")
        shell.exportBrep(brep)
        gmsh = G._import_gmsh()
        t, c = time.perf_counter(), time.process_time()
        _, _, tris, _, _ = run_gmsh(gmsh, brep, float(h), True, 6, adaptive, batched=False)
        return time.perf_counter() - t, int(len(tris)), time.process_time() - c
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _env():
    """The environment of a user's run: bytecode cached as usual (a session that sets
    PYTHONDONTWRITEBYTECODE would recompile every module of the workbench on each start)."""
    env = dict(os.environ)
    env.pop("PYTHONPATH", None)
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    return env


def run_bare(interp, step, h):
    exe = VENV_PYTHON if interp == "venv" else SYSTEM_PYTHON
    code = ("import sys; sys.path.insert(0, %r); sys.path.insert(0, %r); sys.path.append(%r); "
            "import bench_map_e2e as b, json; print(json.dumps(b.bare_gmsh(%r, %r)))"
            % (ROOT, HERE, FREECAD_LIB, step, h))
    r = subprocess.run([exe, "-c", code], capture_output=True, text=True, env=_env(), cwd=ROOT)
    if r.returncode:
        raise SystemExit("bare gmsh failed (%s): %s" % (interp, r.stderr.strip()[-400:]))
    return tuple(json.loads(r.stdout.strip().splitlines()[-1]))


def _children_cpu():
    """CPU seconds (user + system) of this process's waited-for descendants (the map process
    and the gmsh child it waited for)."""
    import resource
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def run_map(interp, step, h, extra, out_dir, in_process=False, root=ROOT):
    out = os.path.join(out_dir, "e2e.FCStd")
    js = os.path.join(out_dir, "e2e.json")
    args = ["map", step, "--out", out, "--json", js, "--mesh-size", str(h)] + extra
    if interp == "venv":
        cmd = [VENV_PYTHON, "-m", "ImoldWorkbench"] + args
    else:
        runner = os.path.join(root, "ImoldWorkbench", "imold_freecadcmd.py")
        cmd = [shutil.which("freecadcmd") or "freecadcmd", runner, "--"] + args
    env = _env()
    if in_process:
        env["IMOLD_GMSH_IN_PROCESS"] = "1"
    t, c = time.perf_counter(), _children_cpu()
    r = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=root)
    wall, cpu = time.perf_counter() - t, _children_cpu() - c
    if r.returncode:
        raise SystemExit("map failed (%s, exit %d): %s" % (interp, r.returncode,
                                                           (r.stderr or r.stdout)[-600:]))
    with open(js) as f:
        summary = json.load(f)
    stages = {k: float(summary.get("stages", {}).get(k) or 0.0) for k in STAGES}
    res = summary["results"]
    return {"wall": wall, "cpu": cpu, "stages": stages, "triangles": int(res["Triangles"]),
            "iterations": int(res["Iterations"]), "max_areal": float(res["MaxArealStretch"]),
            "min_thickness": float(res["MinThicknessRatio"]),
            "fcstd_mb": os.path.getsize(out) / 1e6}


def measure(name, interp, h, repeats, in_process_too=False, baseline=None):
    step = ensure_step(name)
    extra = ["--allow-undercuts"] if name in UNDERCUT else []
    tmp = tempfile.mkdtemp(prefix="imold_e2e_")
    try:
        maps, bares, inproc, base = [], [], [], []
        for _ in range(repeats):   # interleaved: all see the same load
            bares.append(run_bare(interp, step, h))
            maps.append(run_map(interp, step, h, extra, tmp))
            if in_process_too:
                inproc.append(run_map(interp, step, h, extra, tmp, in_process=True)["wall"])
            if baseline:
                base.append(run_map(interp, step, h, extra, tmp, root=baseline))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    best = min(maps, key=lambda m: m["wall"])
    stages = {k: min(m["stages"][k] for m in maps) for k in STAGES}
    bare = min(b[0] for b in bares)
    cpu = min(m["cpu"] for m in maps)
    bare_cpu = min(b[2] for b in bares)
    return {"name": name, "interp": interp, "h": h, "wall": best["wall"], "bare": bare,
            "bare_tri": bares[0][1], "ratio": best["wall"] / bare, "stages": stages,
            "cpu": cpu, "bare_cpu": bare_cpu, "cpu_ratio": cpu / bare_cpu,
            "other": best["wall"] - sum(best["stages"].values()), "map": best,
            "walls": [m["wall"] for m in maps], "bares": [b[0] for b in bares],
            "in_process": min(inproc) if inproc else None,
            "baseline": min(base, key=lambda m: m["wall"]) if base else None}


def report(rows):
    lines = ["| mold | python | h mm | triangles (map / bare) | map s | bare gmsh s | ratio | "
             "CPU s map / bare | CPU ratio | "
             + " | ".join(STAGES) + " | other | map s, gmsh in-process | baseline map s (ratio) |",
             "|---|---|---|---|---|---|---|---|---|" + "---|" * (len(STAGES) + 3)]
    for r in rows:
        lines.append("| %s | %s | %g | %d / %d | %.2f | %.2f | %.2f | %.2f / %.2f | %.2f | %s | "
                     "%.2f | %s | %s |" % (
            r["name"], r["interp"], r["h"], r["map"]["triangles"], r["bare_tri"], r["wall"],
            r["bare"], r["ratio"], r["cpu"], r["bare_cpu"], r["cpu_ratio"],
            " | ".join("%.2f" % r["stages"][k] for k in STAGES),
            r["other"], "-" if r["in_process"] is None else "%.2f" % r["in_process"],
            "-" if r["baseline"] is None else "%.2f (%.2f)" % (
                r["baseline"]["wall"], r["baseline"]["wall"] / r["bare"])))
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("names", nargs="*", help="bench molds (default: %s)" % ", ".join(SIZES))
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--interp", default="venv,freecadcmd", help="venv and/or freecadcmd")
    ap.add_argument("--h", type=float, default=None, help="finest mesh size for every mold "
                    "(default: per mold, about 100k triangles)")
    ap.add_argument("--json", default=None, help="also write the rows here")
    ap.add_argument("--baseline", default=None, metavar="DIR", help="also time the map of "
                    "another checkout (e.g. `git archive HEAD | tar -x -C DIR`), interleaved")
    ap.add_argument("--in-process-too", action="store_true", help="also time the map with gmsh "
                    "in the map's own process (IMOLD_GMSH_IN_PROCESS=1): the isolation's cost")
    a = ap.parse_args(argv)
    rows = []
    print("load average at the start: %.2f" % os.getloadavg()[0], flush=True)
    for name in a.names or list(SIZES):
        for interp in a.interp.split(","):
            r = measure(name, interp, a.h or SIZES[name], a.repeats, a.in_process_too,
                        a.baseline)
            rows.append(r)
            print("%s %s: map %s s, bare %s s, ratio %.2f, CPU ratio %.2f (load %.2f)" % (
                name, interp, "/".join("%.2f" % w for w in r["walls"]),
                "/".join("%.2f" % b for b in r["bares"]), r["ratio"], r["cpu_ratio"],
                os.getloadavg()[0]),
                flush=True)
    print(report(rows))
    print("load average at the end: %.2f" % os.getloadavg()[0])
    if a.json:
        with open(a.json, "w") as f:
            json.dump(rows, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
