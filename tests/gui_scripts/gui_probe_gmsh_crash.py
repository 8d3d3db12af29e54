"""Runs INSIDE the FreeCAD GUI (started by tests/gui/test_gui_gmsh_crash.py under Xvfb).

The controller mold of bench/molds.py, whose formed shell makes Debian's gmsh 4.8 abort (C++
terminate): the FormingSetup's recompute must fail with a message naming the face while
FreeCAD stays up, and a good mold meshed afterwards in the same session must still work.
STEP path in $IMOLD_CRASH_STEP. Records what it sees in a JSON file; output: $IMOLD_GUI_OUT.
"""

import os
import sys

sys.path.insert(0, os.path.join(os.environ["IMOLD_REPO"], "tools"))
import fcgui_inside  # noqa: E402

import FreeCAD  # noqa: E402
import FreeCADGui  # noqa: E402
import Part  # noqa: E402

OUT = os.environ["IMOLD_GUI_OUT"]


def screenshot(name):
    return fcgui_inside.grab_screen(os.path.join(OUT, name))


def body(r):
    import ImoldWorkbench.api as imold
    FreeCADGui.activateWorkbench("ImoldWorkbench")
    doc = FreeCAD.newDocument("gmsh_crash")
    shape = Part.Shape()
    shape.read(os.environ["IMOLD_CRASH_STEP"])
    mold = doc.addObject("Part::Feature", "Controller")
    mold.Shape = shape.Solids[0]
    setup = imold.make_forming_setup(doc, mold, mesh_size=2.0)
    doc.recompute()
    fcgui_inside.pump(0.5)
    r["crash"] = {"state": list(setup.State), "status": setup.StatusMessage,
                  "error": str(getattr(setup.Proxy, "last_error", "")),
                  "pid": os.getpid(), "status_bar": fcgui_inside.status_bar()}
    FreeCADGui.SendMsgToActiveView("ViewFit")
    r["crash"]["window_png"] = screenshot("gmsh_crash_window.png")
    # the same session meshes a good mold afterwards (gmsh's lock and state are intact)
    box = doc.addObject("Part::Feature", "Dome")
    box.Shape = Part.makeBox(120, 120, 20, FreeCAD.Vector(-60, -60, 0)).fuse(
        Part.makeSphere(40, FreeCAD.Vector(0, 0, 20), FreeCAD.Vector(0, 0, 1), 0, 90, 360))
    good = imold.make_forming_setup(doc, box, mesh_size=4.0)
    doc.recompute()
    fcgui_inside.pump(0.5)
    r["after"] = {"state": list(good.State), "status": good.StatusMessage,
                  "triangles": int(good.Triangles), "pid": os.getpid()}
    r["ok"] = True


fcgui_inside.start(body)
