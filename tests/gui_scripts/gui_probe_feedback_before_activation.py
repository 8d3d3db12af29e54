"""Runs INSIDE the FreeCAD GUI (started by tests/gui/test_gui_feedback_before_activation.py
under Xvfb, with a fresh user config so FreeCAD starts in its default workbench).

A forming setup recomputed before the iMold workbench was ever activated (a script, or a
design opened from the Start page): InitGui.py installed the recompute feedback at start-up
without preloading, so the stages show in the status bar and the event loop keeps running.
Then the workbench is activated and install() runs again (twice more by hand): still one pump,
the preload scheduled once. Records what it sees in a JSON file; the pytest side asserts.
"""

import os
import sys
import time

sys.path.insert(0, os.path.join(os.environ["IMOLD_REPO"], "tools"))
sys.path.insert(0, os.path.join(os.environ["IMOLD_REPO"], "tests"))
import fcgui_inside  # noqa: E402

import FreeCAD  # noqa: E402
import FreeCADGui  # noqa: E402
from PySide import QtCore  # noqa: E402

OUT = os.environ["IMOLD_GUI_OUT"]


def screenshot(name):
    return fcgui_inside.grab_screen(os.path.join(OUT, name))


def body(r):
    from ImoldWorkbench.app import progress
    from ImoldWorkbench.gui import recompute_feedback
    r["workbench_at_start"] = FreeCADGui.activeWorkbench().name()
    r["commands_loaded_at_start"] = "ImoldWorkbench.Commands" in sys.modules
    r["pump_at_start"] = progress.gui_pump() is recompute_feedback.PUMP
    r["preload_scheduled_at_start"] = recompute_feedback._PRELOAD["scheduled"]

    import ImoldWorkbench.api as imold
    from fc_molds import add_mold, hemisphere
    doc = FreeCAD.newDocument("BeforeActivation")
    s = imold.make_forming_setup(doc, add_mold(doc, hemisphere(40.0)), mesh_size=1.0)
    fcgui_inside.pump(0.3)

    # a 20 ms timer runs only while the event loop does: it records the status-bar texts
    seen, ticks, shot = [], [], {}

    def tick():
        ticks.append(time.perf_counter())
        msg = FreeCADGui.getMainWindow().statusBar().currentMessage()
        if msg and (not seen or seen[-1] != msg):
            seen.append(msg)
        sp = progress._ACTIVE[-1] if progress._ACTIVE else None
        if sp is not None and sp.current == "mesh" and "png" not in shot:
            shot["png"] = screenshot("before_activation_meshing.png")
    timer = QtCore.QTimer()
    timer.timeout.connect(tick)
    timer.start(20)
    calls0 = recompute_feedback.PUMP.calls
    t0 = time.perf_counter()
    doc.recompute()
    t1 = time.perf_counter()
    timer.stop()
    r["recompute"] = {"seconds": t1 - t0, "pump_calls": recompute_feedback.PUMP.calls - calls0,
                      "ticks": len([t for t in ticks if t0 <= t <= t1]), "messages": seen,
                      "state": list(s.State), "status": s.StatusMessage,
                      "kind": s.RecomputeKind, "png": shot.get("png")}
    r["workbench_after_recompute"] = FreeCADGui.activeWorkbench().name()

    # activation: the commands install it again, with the preload; then twice more by hand
    preloads = []
    real_preload = recompute_feedback._preload

    def counting_preload():
        preloads.append(time.perf_counter())
        real_preload()
    recompute_feedback._preload = counting_preload
    FreeCADGui.activateWorkbench("ImoldWorkbench")
    fcgui_inside.pump(0.5)
    recompute_feedback.install()
    recompute_feedback.install(preload=False)
    fcgui_inside.pump(0.5)
    recompute_feedback._preload = real_preload
    r["activated"] = {"workbench": FreeCADGui.activeWorkbench().name(),
                      "pump": progress.gui_pump() is recompute_feedback.PUMP,
                      "preload_runs": len(preloads),
                      "preload_scheduled": recompute_feedback._PRELOAD["scheduled"],
                      "gmsh_loaded": "gmsh" in sys.modules}
    # one pump: a recompute now begins it once (depth 1) and ends it back at 0
    s.MeshSize = 3.0
    doc.recompute()
    r["activated"]["pump_depth_after"] = recompute_feedback.PUMP._depth
    r["activated"]["guard_after"] = recompute_feedback.PUMP._guard is not None
    r["activated"]["state"] = list(s.State)
    r["ok"] = True


fcgui_inside.start(body)
