"""The base of every iMold view provider: icon, attach, tree children, JSON-safe (empty) state."""

from ImoldWorkbench.app.resources import icon_path


class ViewProviderBase:
    """Subclasses set ICON (a name in Resources/icons) and override what they show."""

    ICON = ""

    def __init__(self, vobj):
        vobj.Proxy = self
        self.Object = vobj.Object

    def attach(self, vobj):
        self.ViewObject = vobj
        self.Object = vobj.Object

    def getIcon(self):
        return icon_path(self.ICON) if self.ICON else ""

    def claimChildren(self):
        return []

    def updateData(self, obj, prop):
        return

    def onChanged(self, vobj, prop):
        return

    # Nothing to save: 0.20.2 on Python 3.11 would otherwise try to dump __dict__ and fail.
    def dumps(self):
        return None

    def loads(self, state):
        return None

    def __getstate__(self):
        return None

    def __setstate__(self, state):
        return None


def refresh_report_later(doc):
    """Rewrite doc's report sheet when the event loop runs again: FreeCAD deletes an object
    after its view provider's onDelete returns, so its row can only be dropped then."""
    try:
        from PySide import QtCore

        from ImoldWorkbench.objects.report import refresh_report

        def later():
            try:
                refresh_report(doc)
            except Exception:   # the document may be closed by then
                pass
        QtCore.QTimer.singleShot(0, later)
    except Exception:
        pass


class EditsWithPanel:
    """Mixin for view providers whose object has a task panel: double-click and Edit open it
    (open_panel(obj) shows it; True when it did), closing the dialog ends the edit."""

    def open_panel(self, obj):
        raise NotImplementedError

    def setEdit(self, vobj, mode=0):
        if mode != 0:
            return None
        return bool(self.open_panel(vobj.Object))

    def unsetEdit(self, vobj, mode=0):
        if mode != 0:
            return None
        try:
            import FreeCADGui
            FreeCADGui.Control.closeDialog()
        except Exception:  # no dialog open
            pass
        return True

    def doubleClicked(self, vobj):
        import FreeCADGui
        FreeCADGui.ActiveDocument.setEdit(vobj.Object.Name, 0)
        return True
