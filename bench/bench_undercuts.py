#!/usr/bin/env python3
"""Undercut detection on the cadquery bench molds: the original per-point algorithm
(tests/undercut_reference.py, shared with tests/document/test_undercuts_fast.py) against
app/undercuts.detect_undercuts, seconds each and the ratio to the 0.2 s target.

Run with the venv or FreeCAD's own interpreter (molds are built first if missing, by the venv
in a subprocess: cadquery's OCP stays out of this process):

    .venv/bin/python bench/bench_undercuts.py [names ...]
    freecadcmd bench/bench_undercuts.py          (names from $IMOLD_BENCH_MOLDS, comma-separated)

Each algorithm reads its own copy of the STEP file: Face.tessellate refines a face's stored mesh
when called again, so sharing one shape would hand the second algorithm other samples. "new s"
is the whole call, min of $IMOLD_BENCH_REPEAT (5) runs; "solid checked" the same with
check_solid's Shape.Volume not computed again for a shape find_base_face already checked (the
memo proposed for mold_analysis.check_solid); "check_solid s" that check alone on a fresh shape.
"""

import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
NAMES = ["controller", "car_panel", "band", "boss_box", "lip_dome"]
TARGET_S = 0.2

for _p in (ROOT, HERE):
    if _p not in sys.path:
        sys.path.insert(0, _p)

from mold_steps import ensure_step  # noqa: E402




def _reference():
    """The original detect_undercuts (tests/undercut_reference.py), importable once FreeCAD
    is."""
    sys.path.insert(0, os.path.join(ROOT, "tests"))
    from undercut_reference import reference_detect_undercuts
    return reference_detect_undercuts


def _memoised_check_solid(undercuts_module):
    """Context: detect_undercuts' check_solid returns the solid of a shape already checked
    (same TShape, location and orientation) without computing Shape.Volume again, as the
    memo proposed for mold_analysis.check_solid would (find_base_face checks it first)."""
    import contextlib

    @contextlib.contextmanager
    def ctx():
        original = undercuts_module.check_solid
        seen = []

        def check_solid(shape):
            for s, solid in seen:
                if s.isEqual(shape):
                    return solid
            solid = original(shape)
            seen.append((shape, solid))
            return solid

        undercuts_module.check_solid = check_solid
        try:
            yield check_solid
        finally:
            undercuts_module.check_solid = original
    return ctx()


def main(names, repeat):
    from ImoldWorkbench.app.freecad_env import ensure_freecad
    ensure_freecad()
    import Part
    import numpy
    from ImoldWorkbench.app import undercuts
    from ImoldWorkbench.app.mold_analysis import check_solid, find_base_face
    from ImoldWorkbench.app.undercuts import detect_undercuts

    def load(path):
        s = Part.Shape()
        s.read(path)
        return s.Solids[0]

    def timed(f, *args):
        t = time.perf_counter()
        r = f(*args)
        return time.perf_counter() - t, r

    reference_detect_undercuts = _reference()
    print(f"python {sys.executable} numpy {numpy.__version__}; new: min of {repeat} runs, "
          f"each on a freshly read shape")
    print("| mold | faces | old s | new s | new s, solid checked | check_solid s | speed-up | "
          "new / 0.2 s | undercut faces | same |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name in names:
        path = ensure_step(name)
        t_new, t_chk, t_memo, new = [], [], [], None
        for _ in range(repeat):
            a = load(path)
            base = find_base_face(a)
            t, new = timed(detect_undercuts, a, (0, 0, 1), base)
            t_new.append(t)
            t_chk.append(timed(check_solid, load(path))[0])
            a = load(path)
            with _memoised_check_solid(undercuts) as memo:
                memo(a)     # as find_base_face would have done
                base = find_base_face(a)
                t, again = timed(detect_undercuts, a, (0, 0, 1), base)
            t_memo.append(t)
            assert again == new
        b = load(path)
        t_old, old = timed(reference_detect_undercuts, b, (0, 0, 1), find_base_face(b))
        t_new, t_chk, t_memo = min(t_new), min(t_chk), min(t_memo)
        same = ([u["face"] for u in new] == [u["face"] for u in old] and
                all(abs(x["normal_dot"] - y["normal_dot"]) < 1e-9 and
                    abs(x["area_mm2"] - y["area_mm2"]) <= 1e-9 * max(1.0, y["area_mm2"])
                    for x, y in zip(new, old)))
        faces = ", ".join(f"Face{u['face'] + 1} n.d {u['normal_dot']:.3f} "
                          f"{u['area_mm2']:.0f}/{u['face_area_mm2']:.0f} mm2" for u in new) or "-"
        print(f"| {name} | {len(b.Faces)} | {t_old:.3f} | {t_new:.3f} | {t_memo:.3f} | "
              f"{t_chk:.3f} | {t_old / t_new:.0f}x | {t_new / TARGET_S:.2f} | {faces} | "
              f"{'yes' if same else 'NO'} |", flush=True)


if __name__ in ("__main__", "bench_undercuts"):
    args = [a for a in sys.argv[1:] if not a.endswith(".py") and a in NAMES]
    env = [n for n in os.environ.get("IMOLD_BENCH_MOLDS", "").split(",") if n]
    main(args or env or NAMES, int(os.environ.get("IMOLD_BENCH_REPEAT", "5")))
