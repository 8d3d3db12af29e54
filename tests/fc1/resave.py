"""Open a design, recompute it as `check` does and save it under a new name:
``python resave.py IN.FCStd OUT.FCStd`` (run with FreeCAD 1.0 inside the root, or 0.20.2)."""

import os
import sys

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

if __name__ == "__main__":
    sys.path.insert(0, REPO)
    from ImoldWorkbench.app.freecad_env import ensure_freecad
    FreeCAD = ensure_freecad()
    import ImoldWorkbench  # noqa: F401  (restore hooks)
    from ImoldWorkbench.objects.design_check import check
    doc = FreeCAD.openDocument(os.path.abspath(sys.argv[1]))
    rep = check(doc)
    out = os.path.abspath(sys.argv[2])
    if os.path.exists(out):
        os.unlink(out)
    doc.saveAs(out)
    bad = [o.Name for o in doc.Objects if "Invalid" in o.State or "Error" in o.State]
    print("resave: %s -> %s, traces %s, failed objects %s"
          % (sys.argv[1], out, rep["summary"], bad))
    sys.exit(1 if bad else 0)
