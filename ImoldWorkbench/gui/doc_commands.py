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
        raise
    doc.commitTransaction()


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
