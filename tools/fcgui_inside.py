"""Helpers for scripts that run INSIDE the FreeCAD GUI (see tools/fcgui.py for the outside).

    import os, sys; sys.path.insert(0, os.path.join(os.environ["IMOLD_REPO"], "tools"))
    import fcgui_inside
    def body(result): ...   # fill the dict; set result["ok"] = True when every step passed
    fcgui_inside.start(body)

The body runs from a QTimer once the main window is up. Its result goes to $IMOLD_GUI_RESULT
as JSON (also when it raises: ok False plus the traceback), then every document is closed
without saving and the application quits. Modal message boxes are closed automatically and
their texts recorded in result["dialogs"], so a warning never hangs a headless run (set
fcgui_inside.ANSWER = QtGui.QMessageBox.Yes to press Yes instead, e.g. in a prompt). A watchdog
ends the process (exit code 3) if the body does not finish in time.
"""

import json
import os
import subprocess
import time
import traceback

import FreeCAD
from PySide import QtCore, QtGui

DIALOGS = []
_timers = []  # keep Python references, or Qt's timers die with their wrappers


def pump(seconds=0.5):
    """Let the GUI process events (repaint, tree updates) for about `seconds`."""
    end = time.time() + seconds
    while time.time() < end:
        QtGui.QApplication.processEvents()
        time.sleep(0.02)


ANSWER = None   # a QMessageBox.StandardButton to press instead of closing (e.g. Yes)


def take_dialogs():
    """The modal dialogs closed (recorded in DIALOGS) since the last call, then forgotten."""
    out = list(DIALOGS)
    del DIALOGS[:]
    return out


def status_bar():
    """The main window's status-bar message now."""
    import FreeCADGui
    return FreeCADGui.getMainWindow().statusBar().currentMessage()


def tree_children(label):
    """Labels of the tree items under the first item labelled ``label`` (None: no such item),
    that item expanded."""
    import FreeCADGui
    for tree in FreeCADGui.getMainWindow().findChildren(QtGui.QTreeWidget):
        it = QtGui.QTreeWidgetItemIterator(tree)
        while it.value() is not None:
            item = it.value()
            if item.text(0) == label:
                item.setExpanded(True)
                return [item.child(k).text(0) for k in range(item.childCount())]
            it += 1
    return None


def _close_modal_dialogs():
    w = QtGui.QApplication.activeModalWidget()
    if isinstance(w, QtGui.QMessageBox):
        DIALOGS.append({"title": w.windowTitle(), "text": w.text()})
        button = w.button(ANSWER) if ANSWER is not None else None
        if button is not None:
            button.click()
        else:
            w.done(0)


def grab_screen(path):
    """The whole X screen into the PNG at ``path`` (ImageMagick's import: a widget grab shows
    the GL view blank under Xvfb, the root window shows it). Returns path, or None when nothing
    was written."""
    subprocess.run(["import", "-window", "root", path], timeout=60, check=False)
    return path if os.path.exists(path) else None


def _write(path, data):
    tmp = path + ".tmp"
    with open(tmp, "w") as fh:
        json.dump(data, fh, indent=1, default=str)
    os.replace(tmp, path)


def start(body, watchdog_s=float(os.environ.get("IMOLD_GUI_WATCHDOG", "540")), delay_ms=300):
    """Schedule body(result) on the GUI event loop; see the module docstring."""
    path = os.environ.get("IMOLD_GUI_RESULT") or os.path.join(os.getcwd(), "gui_result.json")
    result = {"ok": False, "dialogs": DIALOGS}

    closer = QtCore.QTimer()
    closer.timeout.connect(_close_modal_dialogs)
    closer.start(200)
    _timers.append(closer)

    def watchdog():
        result["ok"] = False
        result["error"] = "watchdog: the GUI script did not finish within %s s" % watchdog_s
        _write(path, result)
        os._exit(3)

    def run():
        t0 = time.time()
        try:
            body(result)
        except Exception:
            result["ok"] = False
            result["error"] = traceback.format_exc()
            FreeCAD.Console.PrintError(result["error"] + "\n")
        result["seconds"] = round(time.time() - t0, 2)
        _write(path, result)
        for name in list(FreeCAD.listDocuments()):
            FreeCAD.closeDocument(name)
        QtCore.QTimer.singleShot(100, QtGui.QApplication.quit)

    QtCore.QTimer.singleShot(int(watchdog_s * 1000), watchdog)
    QtCore.QTimer.singleShot(delay_ms, run)


def colour_binding(obj):
    """What the 3D view shows of a mesh's colours: the largest SoMaterial's diffuse colour count,
    the number of distinct colours in it, and the SoMaterialBinding values in the view
    provider's scene graph (per-face colouring: as many colours as facets, PER_FACE)."""
    from pivy import coin
    root = obj.ViewObject.RootNode
    out = {"materials": 0, "distinct": 0, "bindings": []}
    sa = coin.SoSearchAction()
    sa.setType(coin.SoMaterial.getClassTypeId())
    sa.setInterest(coin.SoSearchAction.ALL)
    sa.setSearchingAll(True)
    sa.apply(root)
    paths = sa.getPaths()
    for k in range(paths.getLength()):
        m = paths[k].getTail()
        n = m.diffuseColor.getNum()
        if n > out["materials"]:
            out["materials"] = n
            out["distinct"] = len(set(tuple(round(c, 4) for c in m.diffuseColor[i].getValue())
                                      for i in range(n)))
    sb = coin.SoSearchAction()
    sb.setType(coin.SoMaterialBinding.getClassTypeId())
    sb.setInterest(coin.SoSearchAction.ALL)
    sb.setSearchingAll(True)
    sb.apply(root)
    paths = sb.getPaths()
    names = {int(getattr(coin.SoMaterialBinding, a)): a for a in
             ("OVERALL", "PER_PART", "PER_FACE", "PER_VERTEX", "PER_PART_INDEXED",
              "PER_FACE_INDEXED", "PER_VERTEX_INDEXED")}
    for k in range(paths.getLength()):
        v = int(paths[k].getTail().value.getValue())
        out["bindings"].append(names.get(v, v))
    return out
