"""The cross-version test design (tests/fc1): a plateau with a boss, a forming setup, a substrate
sketch with lines, arcs and a B-spline, and traces over the boss wall and the flat. Run as a
script with FreeCAD's interpreter: ``python fc1_design.py OUT.FCStd`` builds, recomputes and saves
it (used by test_fc1_cross_version.py on FreeCAD 0.20.2 and inside the FreeCAD 1.0 root)."""

import os
import sys

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def build(FreeCAD, path):
    import Part
    from ImoldWorkbench import api
    V = FreeCAD.Vector
    doc = FreeCAD.newDocument("fc1_design")
    base = Part.makeBox(100, 100, 6, V(-50, -50, 0))
    boss = Part.makeCylinder(12, 25, V(25, 0, 0))
    mold = doc.addObject("Part::Feature", "Mold")
    mold.Shape = base.fuse(boss).removeSplitter()
    setup = api.make_forming_setup(doc, mold, mesh_size=4.0, margin=30.0)
    doc.recompute()
    sk = api.make_substrate_sketch(setup)
    # line - arc - line across the boss wall, chained end to end
    a = sk.addGeometry(Part.LineSegment(V(0, -20, 0), V(10, -20, 0)), False)
    arc = Part.ArcOfCircle(Part.Circle(V(10, -10, 0), V(0, 0, 1), 10.0), -1.5707963267948966, 0.0)
    b = sk.addGeometry(arc, False)
    c = sk.addGeometry(Part.LineSegment(V(20, -10, 0), V(20, 10, 0)), False)
    # a B-spline on the plateau
    bs = Part.BSplineCurve()
    bs.interpolate([V(-45, 20, 0), V(-35, 30, 0), V(-25, 22, 0), V(-12, 34, 0)])
    d = sk.addGeometry(bs, False)
    # a full-circle trace around the boss (on the skirt side of it)
    e = sk.addGeometry(Part.Circle(V(25, 0, 0), V(0, 0, 1), 18.0), False)
    doc.recompute()
    api.make_trace(setup, sk, [a, b, c], width=1.0, name="WallArc")
    api.make_trace(setup, sk, [d], width=0.8, name="Spline", SampleSpacing=0.25)
    api.make_trace(setup, sk, [e], width=0.8, name="Ring")
    api.make_trace(setup, sk, [a, b, c], width=0.8, name="WallFourPoint",
                   Smoothing="FourPoint", Levels=3)
    doc.recompute()
    if os.path.exists(path):
        os.unlink(path)
    doc.saveAs(path)
    return doc


if __name__ == "__main__":
    sys.path.insert(0, REPO)
    from ImoldWorkbench.app.freecad_env import ensure_freecad
    fc = ensure_freecad()
    d = build(fc, os.path.abspath(sys.argv[1]))
    bad = [o.Name for o in d.Objects if "Invalid" in o.State or "Error" in o.State]
    if bad:
        print("fc1_design: objects failed to recompute: %s" % bad, file=sys.stderr)
        sys.exit(1)
