"""Runs INSIDE the FreeCAD GUI (started by demo/run_demo.py under Xvfb): opens the STEP of the
formed circuit that `export` wrote ($IMOLD_STEP), as a mechanical engineer would (File > Import,
FreeCAD's STEP reader), renders it (formed_circuit_step.png in $IMOLD_DEMO_OUT) and reports what
it holds: the product names, the number of solids and faces, and the bounding box (mm).
"""

import os
import sys

REPO = os.environ["IMOLD_REPO"]
sys.path.insert(0, os.path.join(REPO, "tools"))
sys.path.insert(0, os.path.join(REPO, "demo"))
import fcgui_inside  # noqa: E402

import FreeCAD  # noqa: E402
import FreeCADGui  # noqa: E402

from demo_paint import _title, paint, render  # noqa: E402

OUT = os.environ["IMOLD_DEMO_OUT"]
STEP = os.environ["IMOLD_STEP"]

# colours by what a product is (its name says: export_step's trace_label, pad_label, body_label)
COLOURS = (("trace", (0.85, 0.55, 0.15)), ("pad", (0.75, 0.75, 0.78)),
           ("body", (0.15, 0.15, 0.18)), ("mold", (0.86, 0.86, 0.86)))


def body(r):
    import ImportGui              # what File > Import runs (Import.insert crashes FreeCAD 0.20.2
    doc = FreeCAD.newDocument("FormedCircuitSTEP")   # on any STEP of several products)
    # one object per STEP product, named as in the file (FreeCAD's default merges a compound
    # into one shape); the user's setting is put back afterwards
    params = FreeCAD.ParamGet("User parameter:BaseApp/Preferences/Mod/Import/hSTEP")
    had = params.GetBool("ReadShapeCompoundMode", True)
    params.SetBool("ReadShapeCompoundMode", False)
    try:
        ImportGui.insert(STEP, doc.Name)
    finally:
        params.SetBool("ReadShapeCompoundMode", had)
    doc.recompute()
    parts = [o for o in doc.Objects if o.isDerivedFrom("Part::Feature") and o.Shape.Faces]
    names = sorted(o.Label for o in parts)
    for o in parts:
        label = o.Label.lower()
        rgb = next((c for key, c in COLOURS if key in label), (0.5, 0.5, 0.5))
        o.ViewObject.ShapeColor = rgb
        o.ViewObject.LineColor = tuple(0.6 * c for c in rgb)
        o.ViewObject.LineWidth = 1.0
    view = FreeCADGui.ActiveDocument.ActiveView
    bb = FreeCAD.BoundBox()
    for o in parts:
        bb.add(o.Shape.BoundBox)
    png = render(view, os.path.join(OUT, "formed_circuit_step.png"), "viewIsometric",
                 zoom_out=1.1)
    paint(png, lambda p: _title(p, [
        "formed_circuit.step opened in FreeCAD (File > Import): %d products" % len(parts),
        "traces as ribbons on the formed surface, pads as faces, part bodies as boxes"]))
    r["products"] = len(parts)
    r["names"] = names[:200]
    r["faces"] = sum(len(o.Shape.Faces) for o in parts)
    r["bounds_mm"] = [bb.XMin, bb.YMin, bb.ZMin, bb.XMax, bb.YMax, bb.ZMax]
    r["png"] = png
    r["ok"] = len(parts) > 0
    if not parts:
        r["error"] = "the STEP holds no shapes FreeCAD can show"


fcgui_inside.start(body)
