"""Keeps the forming setups' tree groups right after Edit > Undo and Redo: FreeCAD 0.20 does not
ask a setup for its children again when Redo brings back a trace, sketch or component linked to
it, so the object would stay at the top of the tree until the file is reopened. An iMold error
still in the status bar is cleared when the Undo/Redo brought its object back out of error
(Undo restores properties without a recompute, so nothing else would replace the message).
``install()`` once (the workbench's Initialize); idempotent."""

import FreeCAD

_OBSERVER = []


class _UndoRedoObserver:
    """An App document observer: after an Undo or Redo, refresh that document's setups (on
    the next event-loop turn, when the restored objects are complete)."""

    def _later(self, doc):
        from PySide import QtCore
        name = doc.Name

        def run():
            d = FreeCAD.listDocuments().get(name)
            if d is not None:
                from ImoldWorkbench.gui.doc_commands import refresh_setup_items
                try:
                    refresh_setup_items(d)
                    _forget_cleared_errors(d)
                except Exception as exc:      # the tree only: never break an Undo
                    FreeCAD.Console.PrintLog("iMold: tree refresh after undo: %s\n" % exc)
        self._run = run        # referenced until it ran (Qt drops unreferenced callables)
        QtCore.QTimer.singleShot(0, run)

    def slotUndoDocument(self, doc):
        self._later(doc)

    def slotRedoDocument(self, doc):
        self._later(doc)


def _forget_cleared_errors(doc):
    """Traces no longer in ERROR forget the error they reported (so a new one is reported
    again); if none is left in error, an iMold error line leaves the status bar."""
    from ImoldWorkbench.objects import object_types
    in_error = False
    for o in doc.Objects:
        if not object_types.is_of_type(o, object_types.TRACE):
            continue
        if getattr(o, "Status", "") == "ERROR":
            in_error = True
        elif getattr(o.Proxy, "_said", None) is not None:
            o.Proxy._said = None
    if in_error:
        return
    import FreeCADGui
    bar = FreeCADGui.getMainWindow().statusBar()
    if " is in error: " in bar.currentMessage() and bar.currentMessage().startswith("iMold:"):
        bar.clearMessage()


def install():
    """Add the observer (once per session)."""
    if not _OBSERVER:
        obs = _UndoRedoObserver()
        FreeCAD.addDocumentObserver(obs)
        _OBSERVER.append(obs)
    return _OBSERVER[0]
