"""Runs INSIDE the FreeCAD GUI (started by bench/bench_gui_responsiveness.py under Xvfb).

A QTimer ticks every 20 ms while a new forming setup on the demo housing is recomputed (the
"New forming setup" command's recompute); the largest gap between two ticks is the longest time
the GUI event loop was blocked (the window could not repaint). The status-bar messages seen by
the ticks are the stages shown. Mesh sizes from $IMOLD_GAP_MESH_SIZES (mm, comma separated).
"""

import os
import sys
import time

sys.path.insert(0, os.path.join(os.environ["IMOLD_REPO"], "tools"))
sys.path.insert(0, os.path.join(os.environ["IMOLD_REPO"], "demo"))
import fcgui_inside  # noqa: E402

# Another copy of the package to measure (e.g. `git archive HEAD` unpacked: the code before a
# change), imported instead of the installed one.
if os.environ.get("IMOLD_BENCH_CODE"):
    for _name in [m for m in sys.modules if m == "ImoldWorkbench" or m.startswith("ImoldWorkbench.")]:
        del sys.modules[_name]
    sys.path.insert(0, os.environ["IMOLD_BENCH_CODE"])

import FreeCAD  # noqa: E402
import FreeCADGui  # noqa: E402
from PySide import QtCore  # noqa: E402


class GapMeter:
    """Ticks of a 20 ms QTimer: ``gaps()`` (seconds between ticks), status messages seen."""

    def __init__(self):
        self.ticks = []
        self.messages = []
        self.timer = QtCore.QTimer()
        self.timer.timeout.connect(self._tick)

    def _tick(self):
        self.ticks.append(time.perf_counter())
        msg = FreeCADGui.getMainWindow().statusBar().currentMessage()
        if msg and (not self.messages or self.messages[-1] != msg):
            self.messages.append(msg)

    def start(self):
        self.timer.start(20)
        fcgui_inside.pump(0.2)

    def stop(self):
        self.timer.stop()

    def largest_gap(self, t0, t1):
        """The largest interval (s) without a tick between t0 and t1 (perf_counter)."""
        pts = [t0] + [t for t in self.ticks if t0 <= t <= t1] + [t1]
        return max(b - a for a, b in zip(pts, pts[1:]))


def body(r):
    import demo_mold
    import ImoldWorkbench.api as imold
    FreeCADGui.activateWorkbench("ImoldWorkbench")
    sizes = [float(s) for s in os.environ.get("IMOLD_GAP_MESH_SIZES", "2.0,0.7").split(",")]
    r["runs"] = []
    r["code"] = os.path.dirname(os.path.dirname(os.path.abspath(imold.__file__)))
    for h in sizes:
        doc = FreeCAD.newDocument("gaps")
        mold = demo_mold.add_demo_mold(doc)
        setup = imold.make_forming_setup(doc, mold, sheet_width=demo_mold.SHEET[0],
                                         sheet_height=demo_mold.SHEET[1], mesh_size=h)
        fcgui_inside.pump(0.3)
        meter = GapMeter()
        meter.start()
        t0 = time.perf_counter()
        doc.recompute()
        t1 = time.perf_counter()
        fcgui_inside.pump(0.2)
        meter.stop()
        stages = dict(getattr(setup.Proxy, "last_stages", {}) or {})
        r["runs"].append({"mesh_size": h, "triangles": int(setup.Triangles),
                          "recompute_s": t1 - t0, "largest_gap_s": meter.largest_gap(t0, t1),
                          "ticks": len([t for t in meter.ticks if t0 <= t <= t1]),
                          "status": setup.StatusMessage, "messages": meter.messages[:40],
                          "stages": stages})
        FreeCAD.closeDocument(doc.Name)
        fcgui_inside.pump(0.2)
    r["ok"] = True


fcgui_inside.start(body)
