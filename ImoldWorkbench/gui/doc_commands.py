"""Document changes from the GUI: macro lines run through FreeCADGui.doCommand (so a recorded
macro replays them) inside one transaction (one Undo step), aborted on error."""

import FreeCADGui


def run_lines(lines):
    """Run macro lines through FreeCADGui.doCommand; an exception propagates to the caller."""
    for line in lines:
        FreeCADGui.doCommand(line)


def run_in_transaction(doc, title, lines, check=None):
    """Open transaction ``title`` on doc, run ``lines``, then ``check()`` (may raise to refuse the
    result, e.g. an object left invalid); commit on success. On any exception the transaction is
    aborted and the exception re-raised."""
    doc.openTransaction(title)
    try:
        run_lines(lines)
        if check is not None:
            check()
    except Exception:
        doc.abortTransaction()
        refresh_setup_items(doc)
        raise
    doc.commitTransaction()
    refresh_setup_items(doc)


def refresh_setup_items(doc):
    """Make the tree ask every forming setup of doc for its children again. A setup claims the
    sketches, traces, components... that link to it, but FreeCAD's tree re-asks an item only
    when that object changes, so a new child would stay at the top level until the file is
    reopened. touch() is such a change; purgeTouched() takes back the "needs recompute" mark
    it sets, unless the setup needed a recompute already."""
    from ImoldWorkbench.objects import object_types
    if doc is None:
        return
    for obj in doc.Objects:
        if object_types.is_of_type(obj, object_types.FORMING_SETUP):
            was_touched = "Touched" in obj.State
            obj.touch()
            if not was_touched:
                obj.purgeTouched()


def run_or_report(doc, title, lines, check=None):
    """run_in_transaction; on failure say "<title> failed, nothing was changed: <reason>" (one
    line, gui.messages) and return False, else True."""
    from ImoldWorkbench.app.mold_import import one_line
    from ImoldWorkbench.gui.messages import message
    try:
        run_in_transaction(doc, title, lines, check)
    except Exception as exc:
        message("%s failed, nothing was changed: %s" % (title, one_line(exc)))
        return False
    return True


def console_value(name):
    """A variable of FreeCAD's Python console namespace (where doCommand lines run)."""
    import __main__
    return getattr(__main__, name, None)


def forget_console_value(name):
    import __main__
    if hasattr(__main__, name):
        delattr(__main__, name)
