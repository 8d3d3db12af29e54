"""Runs INSIDE the FreeCAD GUI (started by tests/gui/test_gui_setup_feedback.py under Xvfb).

A forming setup on the demo housing as a user meets it: "New forming setup" greyed out until a
solid is selected; the recompute's stages in the status bar while the window keeps painting (a
20 ms QTimer measures the longest blocked gap); Esc while meshing cancels and keeps the previous
results, greyed as stale; a user error (Margin 0 from the console) gives one report line, and
the next good recompute clears the status bar; undoing a mesh-size edit finds the earlier mesh.
Records what it sees in a JSON file; the pytest side asserts. Output folder: $IMOLD_GUI_OUT.
"""

import os
import sys
import time

sys.path.insert(0, os.path.join(os.environ["IMOLD_REPO"], "tools"))
sys.path.insert(0, os.path.join(os.environ["IMOLD_REPO"], "demo"))
import fcgui_inside  # noqa: E402

import FreeCAD  # noqa: E402
import FreeCADGui  # noqa: E402
import Part  # noqa: E402
from PySide import QtCore, QtGui  # noqa: E402

OUT = os.environ["IMOLD_GUI_OUT"]
CMD = "Imold_NewFormingSetup"


class GapMeter:
    """A 20 ms QTimer: the largest gap between its ticks (the longest the event loop was
    blocked) and the status-bar messages it saw; ``hook(now)`` runs on every tick."""

    def __init__(self, hook=None):
        self.ticks, self.messages, self.hook, self.seen = [], [], hook, []
        self.timer = QtCore.QTimer()
        self.timer.timeout.connect(self._tick)

    def _tick(self):
        now = time.perf_counter()
        self.ticks.append(now)
        msg = FreeCADGui.getMainWindow().statusBar().currentMessage()
        self.seen.append(msg)
        if msg and (not self.messages or self.messages[-1] != msg):
            self.messages.append(msg)
        if self.hook is not None:
            self.hook(now)

    def run(self, fn):
        """fn() while ticking; returns {seconds, largest_gap_s, ticks, messages}."""
        self.timer.start(20)
        fcgui_inside.pump(0.1)
        t0 = time.perf_counter()
        fn()
        t1 = time.perf_counter()
        self.timer.stop()
        inside = [(t, m) for t, m in zip(self.ticks, self.seen) if t0 <= t <= t1]
        pts = [(t0, "(start)")] + inside + [(t1, "(end)")]
        gaps = sorted(((b[0] - a[0], a[1], b[1]) for a, b in zip(pts, pts[1:])), reverse=True)
        return {"seconds": t1 - t0, "largest_gap_s": gaps[0][0], "top_gaps": gaps[:4],
                "ticks": len(inside), "messages": list(self.messages)}


def report_lines():
    mw = FreeCADGui.getMainWindow()
    w = mw.findChild(QtGui.QTextEdit, "Report view")
    return w.toPlainText().splitlines() if w is not None else None


def new_report_lines(before):
    fcgui_inside.pump(0.3)
    now = report_lines() or []
    return [ln for ln in now[len(before):] if ln.strip()]


def command_state():
    mw = FreeCADGui.getMainWindow()
    fcgui_inside.pump(0.6)        # FreeCAD updates its actions on a timer
    acts = [a for tb in mw.findChildren(QtGui.QToolBar) if tb.windowTitle() == "iMold"
            for a in tb.actions() if a.text() == "New forming setup"]
    return {"is_active": bool(FreeCADGui.Command.get(CMD).isActive()),
            "toolbar_enabled": [a.isEnabled() for a in acts]}


def setup_state(s):
    fm = s.FormedMesh
    cols = [c[:3] for c in fm.FaceColors] if "FaceColors" in fm.PropertiesList else []
    sat = max((max(c) - min(c) for c in cols), default=0.0)
    return {"state": list(s.State), "status": s.StatusMessage, "stale": bool(s.ResultsStale),
            "stamp": s.SolveStamp, "facets": fm.Mesh.CountFacets, "kind": s.RecomputeKind,
            "triangles": s.Triangles, "mesh_size": float(s.MeshSize.Value),
            "max_saturation": sat}


class ClickCounter(QtCore.QObject):
    """Counts the mouse presses that reach a widget (an event filter on the widget itself runs
    after the application's, so a press held back by the recompute's guard is not counted)."""

    def __init__(self, widget):
        super().__init__()
        self.count = 0
        self.widget = widget
        widget.installEventFilter(self)

    def eventFilter(self, obj, event):
        if event.type() == QtCore.QEvent.MouseButtonPress:
            self.count += 1
        return False

    def click(self):
        pos = QtCore.QPointF(5.0, 5.0)
        for kind in (QtCore.QEvent.MouseButtonPress, QtCore.QEvent.MouseButtonRelease):
            QtGui.QApplication.postEvent(self.widget, QtGui.QMouseEvent(
                kind, pos, QtCore.Qt.LeftButton, QtCore.Qt.LeftButton, QtCore.Qt.NoModifier))


def screenshot(name):
    return fcgui_inside.grab_screen(os.path.join(OUT, name))


def body(r):
    import demo_mold
    from ImoldWorkbench.app import progress
    from ImoldWorkbench.gui import recompute_feedback
    FreeCADGui.activateWorkbench("ImoldWorkbench")
    fcgui_inside.pump(0.3)
    r["pump_installed"] = progress.gui_pump() is recompute_feedback.PUMP
    doc = FreeCAD.newDocument("ImoldFeedback")
    fcgui_inside.pump(0.3)

    # 1. greyed out until one solid is selected
    FreeCADGui.Selection.clearSelection()
    r["cmd_no_selection"] = command_state()
    plane = doc.addObject("Part::Plane", "NotASolid")
    plane.Length = plane.Width = 10
    mold = demo_mold.add_demo_mold(doc)
    FreeCADGui.Selection.addSelection(plane)
    r["cmd_face_selected"] = command_state()
    FreeCADGui.Selection.clearSelection()
    FreeCADGui.Selection.addSelection(mold)
    r["cmd_mold_selected"] = command_state()
    FreeCADGui.Selection.addSelection(plane)
    r["cmd_mold_and_face_selected"] = command_state()
    FreeCADGui.Selection.clearSelection()
    doc.removeObject(plane.Name)
    doc.recompute()

    # 2. New forming setup on the demo mold: stages shown, window painting
    FreeCADGui.Selection.addSelection(mold)
    calls0 = recompute_feedback.PUMP.calls
    r["new_setup"] = GapMeter().run(lambda: FreeCADGui.runCommand(CMD))
    r["new_setup"]["pump_calls"] = recompute_feedback.PUMP.calls - calls0
    r["new_setup"]["dialogs"] = fcgui_inside.take_dialogs()
    fcgui_inside.pump(0.3)
    r["new_setup"]["status_bar_after"] = fcgui_inside.status_bar()
    s = [o for o in doc.Objects if type(getattr(o, "Proxy", None)).__name__ == "FormingSetup"][0]
    r["new_setup"].update(setup_state(s))
    FreeCADGui.ActiveDocument.ActiveView.viewIsometric()
    FreeCADGui.SendMsgToActiveView("ViewFit")

    # 3. a finer mesh (0.7 mm), recomputed from the console as a user would
    s.MeshSize = 0.7
    r["fine"] = GapMeter().run(doc.recompute)
    r["fine"].update(setup_state(s))
    good = setup_state(s)

    # 4. Esc while gmsh meshes (0.5 mm): cancelled, the 0.7 mm results kept and greyed
    lines0 = report_lines() or []
    shot = {}
    tree = FreeCADGui.getMainWindow().findChild(QtGui.QTreeWidget)
    clicks = ClickCounter(tree.viewport())

    def press_esc_when_meshing(now):
        sp = progress._ACTIVE[-1] if progress._ACTIVE else None
        if sp is None or sp.current != "mesh" or "esc_at" in shot:
            return
        if "png" not in shot:
            clicks.click()          # a user clicking the tree meanwhile: held back
            shot["png"] = screenshot("setup_progress_meshing.png")
            shot["stage_text"] = sp.text
            shot["status_bar"] = fcgui_inside.status_bar()
            return
        shot["esc_at"] = now
        mw = FreeCADGui.getMainWindow()
        QtGui.QApplication.postEvent(mw, QtGui.QKeyEvent(QtCore.QEvent.KeyPress,
                                                         QtCore.Qt.Key_Escape,
                                                         QtCore.Qt.NoModifier))
    s.MeshSize = 0.5
    meter = GapMeter(press_esc_when_meshing)
    r["esc"] = meter.run(doc.recompute)
    r["esc"].update(setup_state(s))
    r["esc"]["esc_to_end_s"] = (meter.ticks[-1] - shot["esc_at"]) if "esc_at" in shot else None
    r["esc"]["stage_text"] = shot.get("stage_text")
    r["esc"]["status_bar_while_meshing"] = shot.get("status_bar")
    r["esc"]["window_png"] = shot.get("png")
    r["esc"]["report"] = new_report_lines(lines0)
    r["esc"]["stamp_kept"] = s.SolveStamp == good["stamp"]
    r["esc"]["facets_kept"] = s.FormedMesh.Mesh.CountFacets == good["facets"]
    r["esc"]["dialogs"] = fcgui_inside.take_dialogs()
    r["esc"]["clicks_while_computing"] = clicks.count
    clicks.click()
    fcgui_inside.pump(0.3)
    r["esc"]["clicks_after"] = clicks.count
    fcgui_inside.pump(0.5)
    stale_png = os.path.join(OUT, "setup_stale_view.png")
    FreeCADGui.ActiveDocument.ActiveView.saveImage(stale_png, 1200, 900, "White")
    r["esc"]["stale_png"] = stale_png
    r["esc"]["window_after_png"] = screenshot("setup_stale_window.png")
    # the same edit again, not cancelled: it finishes and the grey goes
    t = time.perf_counter()
    doc.recompute()
    r["esc_redo"] = dict(setup_state(s), seconds=time.perf_counter() - t)

    # 5. a user error from the console: one report line, ERROR status, stale; then fixed
    s.MeshSize = 2.0
    doc.recompute()
    fcgui_inside.pump(0.3)
    lines0 = report_lines() or []
    FreeCADGui.doCommand("App.ActiveDocument.getObject(%r).Margin = 0" % s.Name)
    FreeCADGui.doCommand("App.ActiveDocument.recompute()")
    r["margin0"] = setup_state(s)
    r["margin0"]["report"] = new_report_lines(lines0)
    r["margin0"]["status_bar"] = fcgui_inside.status_bar()
    r["margin0"]["dialogs"] = fcgui_inside.take_dialogs()
    r["margin0"]["tracebacklimit"] = getattr(sys, "tracebacklimit", None)
    lines0 = report_lines() or []
    FreeCADGui.doCommand("App.ActiveDocument.getObject(%r).Margin = 20" % s.Name)
    FreeCADGui.doCommand("App.ActiveDocument.recompute()")
    fcgui_inside.pump(0.5)
    r["margin_fixed"] = setup_state(s)
    r["margin_fixed"]["status_bar"] = fcgui_inside.status_bar()
    r["margin_fixed"]["report"] = new_report_lines(lines0)

    # 6. undo of a mesh-size edit (recomputed outside the edit's transaction): no re-mesh
    doc.UndoMode = 1
    before = setup_state(s)
    doc.openTransaction("Edit MeshSize")
    s.MeshSize = 1.5
    doc.commitTransaction()
    t = time.perf_counter()
    doc.recompute()
    r["undo"] = {"edit_seconds": time.perf_counter() - t, "edit": setup_state(s)}
    doc.undo()
    t = time.perf_counter()
    doc.recompute()
    r["undo"]["undo_seconds"] = time.perf_counter() - t
    r["undo"]["after"] = setup_state(s)
    r["undo"]["before"] = before
    r["ok"] = True


fcgui_inside.start(body)
