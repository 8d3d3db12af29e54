#!/usr/bin/env python3
"""Undercut detection on the cadquery bench molds: the original per-point algorithm (a copy,
as in tests/document/test_undercuts_fast.py, which FreeCAD's interpreter cannot import: no
pytest there) against
app/undercuts.detect_undercuts, seconds each and the ratio to the 0.2 s target.

Run with the venv or FreeCAD's own interpreter (molds are built first if missing, by the venv
in a subprocess: cadquery's OCP stays out of this process):

    .venv/bin/python bench/bench_undercuts.py [names ...]
    freecadcmd bench/bench_undercuts.py          (names from $IMOLD_BENCH_MOLDS, comma-separated)

Each algorithm reads its own copy of the STEP file: Face.tessellate refines a face's stored mesh
when called again, so sharing one shape would hand the second algorithm other samples.
"""

import os
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
MOLDS_DIR = os.path.join(HERE, "out", "molds")
NAMES = ["controller", "car_panel", "band", "boss_box", "lip_dome"]
TARGET_S = 0.2

if ROOT not in sys.path:
    sys.path.insert(0, ROOT)


def ensure_step(name):
    path = os.path.join(MOLDS_DIR, name + ".step")
    if not os.path.exists(path):
        subprocess.run([os.path.join(ROOT, ".venv", "bin", "python"),
                        os.path.join(HERE, "molds.py"), "--out", MOLDS_DIR, name], check=True)
    return path


def _reference():
    """The original detect_undercuts, defined once FreeCAD is importable."""
    import math
    import numpy as np
    import FreeCAD
    import Part
    from ImoldWorkbench.app.mold_analysis import (arr, check_base_index, check_solid,
                                                  find_base_face, interior_point, is_planar,
                                                  mid_normal, model_size, reachable_faces,
                                                  unit_vector)

    def reference_detect_undercuts(shape, draw_direction=(0, 0, 1), base_face_index=None,
                                   tol_deg=0.5):
        """The original detect_undercuts (before the screens), verbatim apart from its name."""
        d = unit_vector(draw_direction)
        check_solid(shape)
        if base_face_index is None:
            base_face_index = find_base_face(shape, d)
        base_index, level = check_base_index(shape, base_face_index, d)
        size = model_size(shape)
        reach, _ = reachable_faces(shape, d, base_index, level, 1e-6 * size + 1e-7)
        limit = -math.sin(math.radians(float(tol_deg)))
        out = []
        for i in reach:
            f = shape.Faces[i]
            if is_planar(f):
                dot = float(mid_normal(f) @ d)
                if dot < limit:
                    out.append({"face": i,
                                "point": tuple(float(x) for x in interior_point(f, size * 1e-2)),
                                "normal_dot": dot, "area_mm2": float(f.Area),
                                "face_area_mm2": float(f.Area)})
                continue
            surf = f.Surface
            if isinstance(surf, (Part.Cylinder, Part.Cone)) and \
                    abs(arr(surf.Axis) @ d) > 1.0 - 1e-12:
                dot = float(mid_normal(f) @ d)
                if dot >= limit:
                    continue
            pts, tris = f.tessellate(size * 2e-3)
            if not tris:
                continue
            P = np.array([arr(p) for p in pts])
            T = np.asarray(tris, dtype=np.int64)
            samples = np.vstack([P, P[T].mean(axis=1)])
            dots = np.empty(len(samples))
            dx, dy, dz = (float(x) for x in d)
            for k, p in enumerate(samples.tolist()):
                try:
                    u, v = surf.parameter(FreeCAD.Vector(*p))
                    nv = f.normalAt(u, v)
                    dots[k] = nv.x * dx + nv.y * dy + nv.z * dz
                except Exception:
                    dots[k] = np.nan
            if not np.any(dots < limit):
                continue
            k = int(np.nanargmin(dots))
            tri_dot = dots[len(P):]
            tri_area = 0.5 * np.linalg.norm(np.cross(P[T[:, 1]] - P[T[:, 0]],
                                                     P[T[:, 2]] - P[T[:, 0]]), axis=1)
            down = float(tri_area[tri_dot < limit].sum())
            total = float(tri_area.sum())
            if total > 0:
                down *= f.Area / total
            out.append({"face": i, "point": tuple(float(x) for x in samples[k]),
                        "normal_dot": float(dots[k]), "area_mm2": down,
                        "face_area_mm2": float(f.Area)})
        return out
    return reference_detect_undercuts


def main(names):
    from ImoldWorkbench.app.freecad_env import ensure_freecad
    ensure_freecad()
    import Part
    import numpy
    from ImoldWorkbench.app.mold_analysis import find_base_face
    from ImoldWorkbench.app.undercuts import detect_undercuts

    def load(path):
        s = Part.Shape()
        s.read(path)
        return s.Solids[0]

    reference_detect_undercuts = _reference()
    print(f"python {sys.executable} numpy {numpy.__version__}")
    print("| mold | faces | old s | new s | speed-up | new / 0.2 s | undercut faces | same |")
    print("|---|---|---|---|---|---|---|---|")
    for name in names:
        path = ensure_step(name)
        a, b = load(path), load(path)
        base = find_base_face(a)
        t = time.perf_counter()
        new = detect_undercuts(a, (0, 0, 1), base)
        t_new = time.perf_counter() - t
        t = time.perf_counter()
        old = reference_detect_undercuts(b, (0, 0, 1), base)
        t_old = time.perf_counter() - t
        same = ([u["face"] for u in new] == [u["face"] for u in old] and
                all(abs(x["normal_dot"] - y["normal_dot"]) < 1e-9 and
                    abs(x["area_mm2"] - y["area_mm2"]) <= 1e-9 * max(1.0, y["area_mm2"])
                    for x, y in zip(new, old)))
        faces = ", ".join(f"Face{u['face'] + 1} n.d {u['normal_dot']:.3f} "
                          f"{u['area_mm2']:.0f}/{u['face_area_mm2']:.0f} mm2" for u in new) or "-"
        print(f"| {name} | {len(a.Faces)} | {t_old:.3f} | {t_new:.3f} | {t_old / t_new:.0f}x | "
              f"{t_new / TARGET_S:.2f} | {faces} | {'yes' if same else 'NO'} |", flush=True)


if __name__ in ("__main__", "bench_undercuts"):
    args = [a for a in sys.argv[1:] if not a.endswith(".py") and a in NAMES]
    env = [n for n in os.environ.get("IMOLD_BENCH_MOLDS", "").split(",") if n]
    main(args or env or NAMES)
