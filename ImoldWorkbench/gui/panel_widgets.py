"""Shared pieces of iMold's task panels: widgets (spin boxes, file path rows, the clamp frame
choice), output path checks, the wait cursor, closing the task dialog, the error text a user
reads, taking back a failed action's partial edit, and the panels open last (ACTIVE).

Lengths in mm.
"""

import os

import FreeCAD
import FreeCADGui
from PySide import QtCore, QtGui

from ImoldWorkbench.app import calibration_kit as kit
from ImoldWorkbench.gui.messages import message

# Console variables the recorded macro lines use.
VAR_MOLD = "_imold_mold"
VAR_PATTERN = "_imold_pat"
VAR_RESULT = "_imold_cal"

# Panels opened last (the GUI tests drive them; the commands keep them alive while shown).
ACTIVE = {}


# ------------------------------------------------------------------------------ document

def document_alive(doc):
    """True while ``doc`` is still open (a task panel can outlive its document)."""
    try:
        name = doc.Name
    except Exception:      # ReferenceError: the document was closed
        return False
    return FreeCAD.listDocuments().get(name) is doc


def object_alive(obj):
    """True while ``obj`` is still in an open document."""
    try:
        doc, name = obj.Document, obj.Name
    except Exception:      # ReferenceError: deleted, or its document was closed
        return False
    return document_alive(doc) and doc.getObject(name) is not None


def object_expr(obj):
    """Macro text naming a document object: App.getDocument('Doc').getObject('Name')."""
    return "App.getDocument(%r).getObject(%r)" % (obj.Document.Name, obj.Name)


def close_dialog():
    if FreeCADGui.Control.activeDialog():
        FreeCADGui.Control.closeDialog()


class OkCancelPanel:
    """Base of the calibration task panels: OK and Cancel buttons; Cancel closes the panel."""

    def reject(self):
        close_dialog()
        return True

    def getStandardButtons(self):
        from PySide import QtGui
        return int(QtGui.QDialogButtonBox.Ok | QtGui.QDialogButtonBox.Cancel)


def panel_lost_document(what):
    """The panel's document was closed: say so and close the panel. Returns False."""
    message("The document of this '%s' panel was closed; the panel is closed too. Open the "
            "document and start '%s' again." % (what, what))
    # later: this may run inside the panel's own button handler
    QtCore.QTimer.singleShot(0, close_dialog)
    return False


def undo_partial_edit(doc, before, undo_count):
    """After a failed action (its transaction already aborted): take back what an inner step
    committed on its own (its Undo entry) and remove any object still added since ``before``."""
    try:
        while len(doc.UndoNames) > undo_count:
            doc.undo()
    except Exception as exc:
        FreeCAD.Console.PrintLog("iMold: undo after a failed action: %s\n" % exc)
    for name in [o.Name for o in doc.Objects if o.Name not in before]:
        try:
            doc.removeObject(name)
        except Exception:
            pass      # already gone with its parent


# ------------------------------------------------------------------------------ output files

def output_path(text, exts, what):
    """Absolute output file path from a typed one: ``exts[0]`` is added unless it ends in one of
    ``exts``. ValueError (plain words) for a folder or a missing folder; nothing is written."""
    path = os.path.abspath(os.path.expanduser(text))
    if os.path.isdir(path):
        raise ValueError("the %s path is a folder, not a file: %s" % (what, path))
    if os.path.splitext(path)[1].lower() not in exts:
        path += exts[0]
    check_output_file(path, what)
    return path


def check_output_file(path, what):
    if os.path.isdir(path):
        raise ValueError("the %s path is a folder, not a file: %s" % (what, path))
    folder = os.path.dirname(path)
    if not os.path.isdir(folder):
        raise ValueError("the %s file's folder does not exist: %s" % (what, folder))
    if not os.access(folder, os.W_OK):
        raise ValueError("the %s file's folder is not writable: %s" % (what, folder))


def error_text(exc, path=None):
    """An exception as the user should read it: an OSError names the user's file, not the
    temporary file it was being written through."""
    if isinstance(exc, OSError) and exc.strerror:
        return "cannot write %s (%s)" % (path or exc.filename, exc.strerror)
    return str(exc)


# ------------------------------------------------------------------------------ widgets

def spin(value, lo=0.0, hi=1e5, decimals=3, step=1.0, suffix=" mm", tip=""):
    w = QtGui.QDoubleSpinBox()
    w.setRange(lo, hi)
    w.setDecimals(decimals)
    w.setSingleStep(step)
    if suffix:
        w.setSuffix(suffix)
    w.setValue(float(value))
    if tip:
        w.setToolTip(tip)
    return w


def path_row(edit, caption, filters, save):
    """A line edit with a "Browse..." button opening a file dialog; returns the row widget."""
    row = QtGui.QWidget()
    lay = QtGui.QHBoxLayout(row)
    lay.setContentsMargins(0, 0, 0, 0)
    lay.addWidget(edit)
    btn = QtGui.QPushButton("Browse...")
    lay.addWidget(btn)

    def browse():
        start = edit.text().strip() or os.path.expanduser("~")
        fn = (QtGui.QFileDialog.getSaveFileName if save else QtGui.QFileDialog.getOpenFileName)(
            FreeCADGui.getMainWindow(), caption, start, filters)
        if isinstance(fn, tuple):  # PySide2 returns (name, filter)
            fn = fn[0]
        if fn:
            edit.setText(fn)
    btn.clicked.connect(browse)
    row.browse_button = btn
    return row


def with_wait_cursor(fn):
    QtGui.QApplication.setOverrideCursor(QtCore.Qt.WaitCursor)
    QtGui.QApplication.processEvents()
    try:
        return fn()
    finally:
        QtGui.QApplication.restoreOverrideCursor()


class FrameWidgets:
    """Clamp frame choice (sheet size W x H, or margin around the footprint), like a setup's."""

    def __init__(self, layout, sheet=kit.DEFAULT_SHEET, margin=20.0, mode="SheetSize"):
        self.mode = QtGui.QComboBox()
        self.mode.addItems(["SheetSize", "Margin"])
        self.mode.setToolTip("Clamp frame: a sheet W x H centred on the mold's footprint, or a "
                             "margin around the footprint (the same choice as a forming setup's "
                             "FrameMode)")
        self.width = spin(sheet[0], 1.0, 1e5, 2, 1.0, tip="Sheet size along the first sheet axis")
        self.height = spin(sheet[1], 1.0, 1e5, 2, 1.0, tip="Sheet size along the second axis")
        self.margin = spin(margin, 0.1, 1e5, 2, 1.0, tip="Skirt width beyond the footprint")
        layout.addRow("Clamp frame", self.mode)
        layout.addRow("Sheet width", self.width)
        layout.addRow("Sheet height", self.height)
        layout.addRow("Margin", self.margin)
        self.mode.currentIndexChanged.connect(self._sync)
        self.set_mode(mode)

    def set_mode(self, mode):
        self.mode.setCurrentIndex(max(0, self.mode.findText(mode)))
        self._sync()

    def _sync(self, *_):
        by_sheet = self.mode.currentText() == "SheetSize"
        self.width.setEnabled(by_sheet)
        self.height.setEnabled(by_sheet)
        self.margin.setEnabled(not by_sheet)

    def kwargs_text(self):
        """The frame keyword argument as macro text: "sheet=(W, H)" or "margin=M"."""
        if self.mode.currentText() == "SheetSize":
            return "sheet=(%r, %r)" % (float(self.width.value()), float(self.height.value()))
        return "margin=%r" % float(self.margin.value())

    def from_setup(self, setup):
        self.set_mode(str(setup.FrameMode))
        w, h = float(setup.SheetWidth.Value), float(setup.SheetHeight.Value)
        if w > 0 and h > 0:
            self.width.setValue(w)
            self.height.setValue(h)
        self.margin.setValue(float(setup.Margin.Value))


# ------------------------------------------------------------------------------ FreeCAD fields

def quantity_spin(value, unit="mm", minimum=0.0, tip="", maximum=1e7, decimals=None):
    """FreeCAD's Gui::QuantitySpinBox (units, "2 cm", the f(x) expression button) holding
    ``value`` in ``unit`` ("" for a plain number), shown with ``decimals`` digits (None: the
    user's unit preferences); read it with ``quantity_text_value``."""
    w = FreeCADGui.UiLoader().createWidget("Gui::QuantitySpinBox")
    if unit:
        w.setProperty("unit", unit)
    w.setProperty("minimum", float(minimum))
    w.setProperty("maximum", float(maximum))
    w.decimals = decimals
    set_quantity(w, value, unit)
    # From Python the widget's own setValue(double) slot sets 0 (0.20.2: the call lands on
    # setValue(Base::Quantity)); scripts and tests calling w.setValue(v) get the real one.
    w.setValue = lambda v: set_quantity(w, v, unit)
    if tip:
        w.setToolTip(tip)
    return w


def set_quantity(w, value, unit="mm"):
    """Show value (in ``unit``) in a quantity_spin field, with its decimals."""
    decimals = getattr(w, "decimals", None)
    if decimals is None:
        w.setProperty("rawValue", float(value))
        return
    q = FreeCAD.Units.Quantity("%r %s" % (float(value), unit)) if unit else \
        FreeCAD.Units.Quantity(float(value), FreeCAD.Units.Unit())
    fmt = q.Format
    fmt["Precision"] = int(decimals)
    q.Format = fmt
    w.setProperty("value", q)


def quantity_text_value(text, unit="mm"):
    """A typed quantity ('2 cm', '20', '1/2 in') as float in ``unit``; a bare number is in
    ``unit``. ValueError (plain words) for text that is not a quantity of that kind."""
    text = (text or "").strip()
    if not text:
        raise ValueError("is empty")
    try:
        q = FreeCAD.Units.Quantity(text)
    except Exception:
        raise ValueError("'%s' is not a number or a quantity" % text) from None
    if q.Unit == FreeCAD.Units.Unit():
        return float(q.Value)
    if not unit:
        raise ValueError("'%s' is a plain number, without a unit" % text)
    want = FreeCAD.Units.Quantity("1 %s" % unit).Unit
    if q.Unit != want:
        raise ValueError("'%s' is not a length" % text if unit == "mm"
                         else "'%s' has the wrong unit" % text)
    return float(q.getValueAs(unit))


def error_label():
    """A red, word-wrapped label shown under a field while its value is refused."""
    lab = QtGui.QLabel()
    lab.setWordWrap(True)
    lab.setStyleSheet("color: #c00000;")
    lab.hide()
    return lab


def expression_of(obj, name):
    """The expression bound to property ``name`` of obj, or None."""
    for path, expr in getattr(obj, "ExpressionEngine", ()) or ():
        if path.lstrip(".") == name:
            return expr
    return None
