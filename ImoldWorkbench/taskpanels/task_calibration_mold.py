"""Task panel "Insert calibration mold": kind (pyramid frustum or hemisphere), its main sizes
(defaults from app.calibration_kit), registration bumps and an optional STEP export path.

OK checks the sizes first (the kit names an impossible one), then runs one doCommand sequence
calling ImoldWorkbench.api.make_calibration_mold and api_calibration.insert_calibration_mold
(macro-recordable) inside one transaction, aborted and taken back on error. The document gets a
parametric CalibrationMold (objects/calibration_mold.py: the sizes are its properties, edited
in the property editor). The kit's mold lives in the console as ``_imold_mold``. Lengths in mm.
"""

import FreeCADGui
from PySide import QtGui

from ImoldWorkbench.app import calibration_kit as kit
from ImoldWorkbench.app.resources import icon_path
from ImoldWorkbench.gui.doc_commands import run_lines
from ImoldWorkbench.gui.messages import message, status
from ImoldWorkbench.gui.panel_widgets import (VAR_MOLD, OkCancelPanel, close_dialog, document_alive,
                                              error_text, output_path, panel_lost_document,
                                              path_row, spin, undo_partial_edit,
                                              with_wait_cursor)
from ImoldWorkbench.gui.selection import is_calibration_mold
from ImoldWorkbench.objects.calibration_mold import TOOLTIPS

SIZE_LABELS = {
    "base": "Pyramid base side", "top": "Pyramid top side", "height": "Pyramid height",
    "radius": "Hemisphere radius", "plate": "Base plate side", "plate_thickness": "Plate thickness",
    "plate_draft_deg": "Plate draft", "registration_radius": "Registration bump radius",
    "registration_height": "Registration bump height",
    "registration_inset": "Registration bump inset"}


class InsertCalibrationMoldPanel(OkCancelPanel):
    """Kind + main sizes (defaults from calibration_kit) and an optional STEP export path."""

    def __init__(self, doc):
        self.doc = doc
        self.form = QtGui.QWidget()
        self.form.setWindowTitle("Insert calibration mold")
        self.form.setWindowIcon(QtGui.QIcon(icon_path("CalibrationMold")))
        lay = QtGui.QFormLayout(self.form)
        self.kind = QtGui.QComboBox()
        self.kind.addItems(list(kit.KINDS))
        self.kind.setToolTip("pyramid frustum or hemisphere on a square base plate")
        lay.addRow("Kind", self.kind)
        self.sizes = {}   # name -> (label, widget)
        names = []
        for k in kit.KINDS:
            names += [n for n in kit.KIND_DEFAULTS[k] if n not in names]
        names += [n for n in kit.COMMON_DEFAULTS if n != "registration"]
        for n in names:
            default = kit.KIND_DEFAULTS.get("pyramid", {}).get(n, kit.KIND_DEFAULTS.get(
                "hemisphere", {}).get(n, kit.COMMON_DEFAULTS.get(n)))
            deg = n.endswith("_deg")
            w = spin(default, 0.0, 1e4, 2, 1.0 if not deg else 0.5, " deg" if deg else " mm")
            label = QtGui.QLabel(SIZE_LABELS.get(n, n))
            tip = TOOLTIPS.get(n, "")
            w.setToolTip(tip)
            label.setToolTip(tip)
            lay.addRow(label, w)
            self.sizes[n] = (label, w)
        self.registration = QtGui.QCheckBox("Registration bumps")
        self.registration.setToolTip("Three spherical caps at the plate corners (the fourth "
                                     "left empty) to align scans to the mold")
        self.registration.setChecked(bool(kit.COMMON_DEFAULTS["registration"]))
        lay.addRow(self.registration)
        self.step = QtGui.QLineEdit()
        self.step.setPlaceholderText("optional: also write the mold as STEP")
        self.step.setToolTip("Optional: a .step file to write the mold to (for machining or 3D "
                             "printing), written before the mold enters the document")
        self.step_row = path_row(self.step, "Export calibration mold as STEP",
                                 "STEP (*.step *.stp)", save=True)
        lay.addRow("STEP file", self.step_row)
        note = QtGui.QLabel("Defaults suit a 12 x 12 inch (304.8 mm) sheet. The mold's base "
                            "face is on z = 0, centred on the origin. Its sizes stay editable "
                            "in its properties (the solid follows on recompute).")
        note.setWordWrap(True)
        lay.addRow(note)
        self.kind.currentIndexChanged.connect(self._sync)
        self._sync()
        self.created = None

    def _sync(self, *_):
        kind = self.kind.currentText()
        for n, (label, w) in self.sizes.items():
            own = n in kit.COMMON_DEFAULTS or n in kit.KIND_DEFAULTS[kind]
            label.setVisible(own)
            w.setVisible(own)

    def set_kind(self, kind):
        self.kind.setCurrentIndex(self.kind.findText(kind))
        self._sync()

    def parameters(self):
        """(kind, sizes dict) from the widgets: the kind's own sizes plus the common ones."""
        kind = self.kind.currentText()
        sizes = {n: float(w.value()) for n, (_l, w) in self.sizes.items()
                 if n in kit.COMMON_DEFAULTS or n in kit.KIND_DEFAULTS[kind]}
        sizes["registration"] = bool(self.registration.isChecked())
        return kind, sizes

    def _step_path(self):
        path = self.step.text().strip()
        if not path:
            return None
        return output_path(path, (".step", ".stp"), "STEP")

    def accept(self):
        if not document_alive(self.doc):
            return panel_lost_document("Insert calibration mold")
        kind, sizes = self.parameters()
        try:
            kit.mold_parameters(kind, **sizes)     # names an impossible size before any change
            step = self._step_path()
        except (kit.KitError, ValueError) as exc:
            message("Cannot make the %s calibration mold: %s" % (kind, exc))
            return False
        args = ", ".join("%s=%r" % kv for kv in sizes.items())
        # The STEP file is written before the mold enters the document, so a failed export
        # changes nothing; insert() is all-or-nothing itself.
        lines = ["import ImoldWorkbench.api as imold_api",
                 "import ImoldWorkbench.api_calibration as imold_cal",
                 "%s = imold_api.make_calibration_mold(%r, %s)" % (VAR_MOLD, kind, args)]
        if step:
            lines.append("%s.export_step(%r)" % (VAR_MOLD, step))
        lines += ["%s.document_object = imold_cal.insert_calibration_mold(App.getDocument(%r), "
                  "%s)" % (VAR_MOLD, self.doc.Name, VAR_MOLD),
                  "App.getDocument(%r).recompute()" % self.doc.Name]
        before = set(o.Name for o in self.doc.Objects)
        undo_count = len(self.doc.UndoNames)
        self.doc.openTransaction("Insert calibration mold")
        try:
            with_wait_cursor(lambda: run_lines(lines))
        except Exception as exc:
            self.doc.abortTransaction()
            undo_partial_edit(self.doc, before, undo_count)
            message("Inserting the %s calibration mold failed: %s" % (kind, error_text(exc, step)))
            return False
        self.doc.commitTransaction()
        new = [o for o in self.doc.Objects if o.Name not in before and is_calibration_mold(o)]
        self.created = new[0] if new else None
        if self.created is not None:
            FreeCADGui.Selection.clearSelection()
            FreeCADGui.Selection.addSelection(self.created)
        gdoc = FreeCADGui.getDocument(self.doc.Name)
        if gdoc is not None and gdoc.ActiveView is not None and hasattr(gdoc.ActiveView, "fitAll"):
            gdoc.ActiveView.fitAll()
        close_dialog()
        status("iMold: inserted the %s calibration mold %s%s"
               % (kind, self.created.Label if self.created else "",
                  " and wrote %s" % step if step else ""), log=True)
        return True
