"""The GUI side of app.progress: while an iMold computation runs (a forming setup's mesh and
solve), pending Qt events are processed so the window keeps painting, the current stage is
shown in the status bar, and Esc becomes a cancel request.

Re-entrancy: while the pump runs, an application event filter swallows the user's input to the
main window (keys, mouse buttons, wheel, context menus, closing the window), as FreeCAD's own
progress bar does, so nothing can edit the document or start a second recompute meanwhile;
modal dialogs still work. ``install()`` runs when the workbench's commands load (and, with
preload=False, may run at GUI start-up so that a recompute before the workbench is activated
gets it too).
"""

import FreeCAD
from PySide import QtCore, QtGui

_BLOCKED = {QtCore.QEvent.KeyPress, QtCore.QEvent.KeyRelease, QtCore.QEvent.ShortcutOverride,
            QtCore.QEvent.MouseButtonPress, QtCore.QEvent.MouseButtonRelease,
            QtCore.QEvent.MouseButtonDblClick, QtCore.QEvent.Wheel,
            QtCore.QEvent.ContextMenu, QtCore.QEvent.Drop}


def _in_modal_dialog(obj):
    modal = QtGui.QApplication.activeModalWidget()
    w = obj if isinstance(obj, QtGui.QWidget) else None
    while modal is not None and w is not None:
        if w is modal:
            return True
        w = w.parentWidget()
    return False


class _InputGuard(QtCore.QObject):
    """Application event filter: Esc sets ``cancel``; other user input is swallowed."""

    def __init__(self):
        super().__init__()
        self.cancel = False

    def eventFilter(self, obj, event):
        t = event.type()
        if t == QtCore.QEvent.KeyPress and event.key() == QtCore.Qt.Key_Escape \
                and not _in_modal_dialog(obj):
            self.cancel = True
            return True
        if t == QtCore.QEvent.Close and obj is _main_window():
            event.ignore()
            return True
        return t in _BLOCKED and not _in_modal_dialog(obj)


def _main_window():
    import FreeCADGui
    return FreeCADGui.getMainWindow()


class EventPump:
    """app.progress's GUI pump (see set_gui_pump): begin() / pump(text) -> cancel / end()."""

    def __init__(self):
        self._depth = 0
        self._guard = None
        self._pumping = False
        self._text = None
        self.calls = 0          # pump() calls that processed events (tests read it)

    def begin(self):
        self._depth += 1
        if self._depth == 1:
            self._guard = _InputGuard()
            QtGui.QApplication.instance().installEventFilter(self._guard)
            self._text = None

    def pump(self, text):
        if self._guard is None or self._pumping:
            return False            # an event handler that itself computes: no nesting
        self._pumping = True
        try:
            mw = _main_window()
            if mw is not None and text and text != self._text:
                self._text = text
                mw.statusBar().showMessage(text)
            QtGui.QApplication.processEvents()
            self.calls += 1
        finally:
            self._pumping = False
        return self._guard.cancel

    def end(self):
        self._depth = max(0, self._depth - 1)
        if self._depth == 0 and self._guard is not None:
            QtGui.QApplication.instance().removeEventFilter(self._guard)
            self._guard = None


PUMP = EventPump()


# Imported while the GUI is idle after the workbench loads: on first use they would block the
# window during the first setup's recompute (gmsh loads libgmsh, 0.5-0.8 s measured here, and
# must be imported on the main thread as it resets SIGINT; the solver brings scipy.sparse).
PRELOAD = ("gmsh", "ImoldWorkbench.Solver", "ImoldWorkbench.api")


def _preload():
    from ImoldWorkbench.app.interrupts import import_uninterrupted
    for name in PRELOAD:
        try:
            import_uninterrupted(name)
        except Exception as exc:     # reported when it is needed (with the install hint)
            FreeCAD.Console.PrintLog("iMold: %s not preloaded: %s\n" % (name, exc))


_PRELOAD = {"scheduled": False}


def install(preload=True):
    """Install the pump into app.progress (idempotent); with ``preload``, import PRELOAD once
    the GUI is idle (once per session: the workbench's activation asks for it, FreeCAD's start
    need not)."""
    from ImoldWorkbench.app import progress
    if not FreeCAD.GuiUp:
        return
    if progress.gui_pump() is not PUMP:
        progress.set_gui_pump(PUMP)
    if preload and not _PRELOAD["scheduled"]:
        _PRELOAD["scheduled"] = True
        QtCore.QTimer.singleShot(0, _preload)
