"""Task panel editing a FormingSetup's main properties with FreeCAD's own fields.

* Lengths are Gui::QuantitySpinBox fields (units: "2 cm", "1/2 in"; bare numbers are mm) and
  Alpha a Gui::DoubleSpinBox; both take expressions (the f(x) button or "=", as in PartDesign),
  bound to the property through FreeCADGui.ExpressionBinding. A bound field shows the
  expression's value and is not written as a number.
* Material: the library (app/materials); picking one sets Alpha (and the sheet thickness when
  the material records one), typing another Alpha switches it to Custom.
* Base face: "Select on mold" takes the next face the user clicks on the mold (a selection
  observer); the field shows FreeCAD's Face<N>, "automatic" for none.
* Every field is checked while typing (a red line under the field says what is wrong) and
  again on OK, before anything is written; OK writes the changes through FreeCADGui.doCommand
  (macro-recordable) in one transaction and recomputes. Cancel also takes back the expressions
  bound during the session.

The form is built from the properties the object has, so it follows renamed or added ones.
"""

import re

import FreeCAD
import FreeCADGui
from PySide import QtCore, QtGui

from ImoldWorkbench.app.resources import icon_path
from ImoldWorkbench.gui import panel_widgets as pw
from ImoldWorkbench.gui.messages import status

# Shown in this order when present on the object; anything else stays in the property editor.
MAIN_PROPERTIES = ("Material", "Alpha", "Boundary", "MeshSize", "AdaptiveMesh", "FrameMode",
                   "Margin", "SheetWidth", "SheetHeight", "SheetThickness", "AllowUndercuts",
                   "BaseFace")

_LENGTH_TYPES = ("App::PropertyLength", "App::PropertyDistance", "App::PropertyQuantity")
_FLOAT_TYPES = ("App::PropertyFloat", "App::PropertyFloatConstraint", "App::PropertyPrecision",
                "App::PropertyPercent")
_EXPRESSION_UNDO = ("Set expression", "Discard expression")


def _label(name):
    """'MeshSize' -> 'Mesh size' (the property editor shows the same words, spaced)."""
    words = re.sub(r"(?<!^)(?=[A-Z])", " ", name).split()
    return " ".join([words[0]] + [w.lower() for w in words[1:]])


def _value(obj, name):
    v = getattr(obj, name)
    return float(v.Value) if hasattr(v, "Value") else v


def _is_cancel(exc):
    """True for the user stopping a recompute: Esc (SolveCancelled) or Ctrl-C."""
    from ImoldWorkbench.Solver import SolveCancelled
    return isinstance(exc, (SolveCancelled, KeyboardInterrupt))


def _short(message, name):
    """A check's message as shown under its own field: 'FormingSetup property Margin = 0.0
    must be > 0 ...' -> 'Margin must be > 0 ...' (the value is in the field above)."""
    return re.sub(r"^FormingSetup property %s (= \S+ )?" % name, "%s " % _label(name), message)


class _FacePicker:
    """Selection observer: the next face clicked on the mold becomes the base face."""

    def __init__(self, panel):
        self.panel = panel

    def addSelection(self, doc, obj, sub, pnt):
        self.panel.face_picked(doc, obj, sub)


class FormingSetupTaskPanel:
    """FreeCAD task dialog: `FreeCADGui.Control.showDialog(FormingSetupTaskPanel(obj))`."""

    def __init__(self, obj):
        self.obj = obj
        self.form = QtGui.QWidget()
        self.form.setWindowTitle("Forming setup: %s" % obj.Label)
        self.form.setWindowIcon(QtGui.QIcon(icon_path("FormingSetup")))
        layout = QtGui.QFormLayout(self.form)
        self.widgets = {}      # name -> (kind, widget, initial value)
        self.errors = {}       # name -> the red label under the field
        self._shown = {}       # name -> (what the widget showed, exact value) when set here
        self._bindings = {}
        self.binding_errors = {}
        self._picker = None
        self._pick_visibility = None
        doc = obj.Document
        self._undo0 = len(doc.UndoNames) if doc.UndoMode else 0
        for name in MAIN_PROPERTIES:
            if name in obj.PropertiesList:
                self._add_field(layout, name)
        self.general_error = pw.error_label()
        layout.addRow(self.general_error)
        note = QtGui.QLabel("Lengths take units (2 cm, 1/2 in; a bare number is mm) and "
                            "expressions (f(x) or '='). OK checks every field, then recomputes "
                            "the setup (tessellation + forming map).")
        note.setWordWrap(True)
        layout.addRow(note)
        for name in ("FrameMode", "Boundary"):
            if name in self.widgets:
                self.widgets[name][1].currentIndexChanged.connect(self._frame_mode_changed)
        if "Material" in self.widgets:
            self.widgets["Material"][1].currentIndexChanged.connect(self._material_changed)
        if "Alpha" in self.widgets:
            self.widgets["Alpha"][1].textChanged.connect(self._alpha_edited)
        self._frame_mode_changed()

    # ------------------------------------------------------------------ building
    def _add_field(self, layout, name):
        made = self._make_widget(name)
        if made is None:
            return
        kind, w, value = made
        self.widgets[name] = made
        err = pw.error_label()
        self.errors[name] = err
        box = QtGui.QWidget()
        col = QtGui.QVBoxLayout(box)
        col.setContentsMargins(0, 0, 0, 0)
        col.setSpacing(1)
        if kind == "face":
            row = QtGui.QHBoxLayout()
            row.addWidget(w)
            self.pick_button = QtGui.QPushButton("Select on mold")
            self.pick_button.setCheckable(True)
            self.pick_button.setToolTip("Then click the face of the mold that lies on the "
                                        "forming table (the mold is shown meanwhile)")
            self.pick_button.toggled.connect(self.set_picking)
            row.addWidget(self.pick_button)
            col.addLayout(row)
        else:
            col.addWidget(w)
        col.addWidget(err)
        layout.addRow(_label(name), box)
        if kind in ("length", "float"):
            self._remember(name)
            self._bind_expression(name, w)
        signal = {"length": "textChanged", "float": "textChanged", "int": "valueChanged",
                  "face": "valueChanged", "enum": "currentIndexChanged", "bool": "toggled"}
        getattr(w, signal[kind]).connect(lambda *_: self.validate())
        if kind in ("length", "float"):
            # the spin box signals valid text only: its line edit reports every keystroke
            edit = w.findChild(QtGui.QLineEdit)
            if edit is not None:
                edit.textEdited.connect(lambda *_: self.validate())

    def _make_widget(self, name):
        obj = self.obj
        kind = obj.getTypeIdOfProperty(name)
        tip = obj.getDocumentationOfProperty(name)
        value = _value(obj, name)
        if kind == "App::PropertyEnumeration":
            w = QtGui.QComboBox()
            w.addItems(list(obj.getEnumerationsOfProperty(name)))
            w.setCurrentIndex(max(0, w.findText(str(value))))
            kind = "enum"
        elif kind == "App::PropertyBool":
            w = QtGui.QCheckBox()
            w.setChecked(bool(value))
            kind = "bool"
        elif name == "BaseFace":
            w = QtGui.QSpinBox()
            w.setRange(0, 10 ** 6)
            w.setPrefix("Face")
            w.setSpecialValueText("automatic")
            w.setValue(int(value) + 1 if int(value) >= 0 else 0)
            kind = "face"
        elif kind in ("App::PropertyInteger", "App::PropertyIntegerConstraint"):
            w = QtGui.QSpinBox()
            w.setRange(-10 ** 9, 10 ** 9)
            w.setValue(int(value))
            kind = "int"
        elif kind in _LENGTH_TYPES:
            w = pw.quantity_spin(value, "mm", 0.0 if kind == "App::PropertyLength" else -1e7)
            kind = "length"
        elif kind in _FLOAT_TYPES:
            lo, hi = (0.0, 1.0) if name == "Alpha" else (-1e9, 1e9)
            w = pw.quantity_spin(value, "", lo, maximum=hi, decimals=6)
            w.setProperty("singleStep", 0.01)
            kind = "float"
        else:
            return None
        w.setToolTip(tip)
        return kind, w, value

    def _bind_expression(self, name, w):
        try:
            binding = FreeCADGui.ExpressionBinding(w)
            binding.bind(self.obj, name)
            self._bindings[name] = binding
        except Exception as exc:     # a FreeCAD without bindable widgets: plain fields
            self.binding_errors[name] = str(exc)
            FreeCAD.Console.PrintLog("iMold: no expression binding for %s: %s\n" % (name, exc))

    def _remember(self, name):
        """Note what the widget shows for the exact value set here: a display rounded to its
        decimals must not count as an edit (0.125 mm shown as 0.13 mm stays 0.125)."""
        kind, w, _ = self.widgets[name]
        self._shown[name] = (self._shown_state(kind, w), float(_value(self.obj, name)))

    @staticmethod
    def _shown_state(kind, w):
        return w.text()

    def _set_number(self, name, v):
        """Show the exact value v in a length or float field."""
        if name not in self.widgets:
            return
        kind, w, _ = self.widgets[name]
        blocked = w.blockSignals(True)
        try:
            pw.set_quantity(w, v, "mm" if kind == "length" else "")
        finally:
            w.blockSignals(blocked)
        self._shown[name] = (self._shown_state(kind, w), float(v))

    # ------------------------------------------------------------------ coupled fields
    def _frame_mode_changed(self, *_):
        """Only the frame inputs of the current FrameMode (clamped boundary) are editable."""
        mode = self.widgets["FrameMode"][1].currentText() if "FrameMode" in self.widgets else None
        clamped = ("Boundary" not in self.widgets
                   or self.widgets["Boundary"][1].currentText() == "clamped")
        for name, wanted in (("Margin", "Margin"), ("SheetWidth", "SheetSize"),
                             ("SheetHeight", "SheetSize")):
            if name in self.widgets:
                self.widgets[name][1].setEnabled(clamped and mode in (None, wanted))
        if "FrameMode" in self.widgets:
            self.widgets["FrameMode"][1].setEnabled(clamped)

    def _material_changed(self, *_):
        """A library material sets Alpha (and SheetThickness when it records one)."""
        from ImoldWorkbench.app import materials
        name = self.widgets["Material"][1].currentText()
        if name == materials.CUSTOM:
            return
        try:
            m = materials.get_material(name)
        except materials.MaterialError as exc:
            self.errors["Material"].setText(str(exc))
            self.errors["Material"].show()
            return
        if not self._has_expression("Alpha"):
            self._set_number("Alpha", m["alpha"])
        if m.get("thickness_mm") and not self._has_expression("SheetThickness"):
            self._set_number("SheetThickness", m["thickness_mm"])
        self.validate()

    def _alpha_edited(self, *_):
        """A hand-typed Alpha other than the material's makes the material Custom."""
        from ImoldWorkbench.app import materials
        if "Material" not in self.widgets:
            return
        combo = self.widgets["Material"][1]
        if combo.currentText() == materials.CUSTOM:
            return
        try:
            alpha = self.field_value("Alpha")
            m = materials.get_material(combo.currentText())
        except (ValueError, materials.MaterialError):
            return
        if abs(alpha - m["alpha"]) > 1e-12:
            blocked = combo.blockSignals(True)
            combo.setCurrentIndex(combo.findText(materials.CUSTOM))
            combo.blockSignals(blocked)

    # ------------------------------------------------------------------ base face picking
    def set_picking(self, on):
        """Start (on) or stop taking the next face clicked on the mold as the base face."""
        mold = getattr(self.obj, "Mold", None)
        if on and self._picker is None and mold is not None:
            self._picker = _FacePicker(self)
            FreeCADGui.Selection.clearSelection()
            FreeCADGui.Selection.addObserver(self._picker)
            formed = getattr(self.obj, "FormedMesh", None)
            shown = [o for o in (mold, formed) if o is not None and o.ViewObject is not None]
            self._pick_visibility = [(o, o.ViewObject.Visibility) for o in shown]
            mold.ViewObject.Visibility = True        # the formed mesh covers the mold
            if formed is not None and formed.ViewObject is not None:
                formed.ViewObject.Visibility = False
            status("iMold: click the base face of '%s' (the face on the forming "
                              "table)" % mold.Label)
        elif not on and self._picker is not None:
            FreeCADGui.Selection.removeObserver(self._picker)
            self._picker = None
            for o, vis in self._pick_visibility or ():
                try:
                    o.ViewObject.Visibility = vis
                except Exception:
                    pass          # deleted meanwhile
            self._pick_visibility = None
        if hasattr(self, "pick_button") and self.pick_button.isChecked() != bool(on):
            blocked = self.pick_button.blockSignals(True)
            self.pick_button.setChecked(bool(on))
            self.pick_button.blockSignals(blocked)

    def face_picked(self, doc_name, obj_name, sub):
        """Selection callback: a face of the mold sets the base face; anything else is
        refused under the field."""
        mold = self.obj.Mold
        if self._picker is None or doc_name != self.obj.Document.Name:
            return
        leaf = (sub or "").split(".")[-1]
        err = self.errors.get("BaseFace")
        if not self._is_mold(obj_name, sub) or not re.fullmatch(r"Face[1-9][0-9]*", leaf):
            picked = "%s.%s" % (obj_name, sub) if sub else obj_name
            err.setText("Pick a face of the mold '%s' (you picked %s)" % (mold.Label, picked))
            err.show()
            return
        self.widgets["BaseFace"][1].setValue(int(leaf[4:]))
        QtCore.QTimer.singleShot(0, lambda: self.set_picking(False))
        self.validate()

    def _is_mold(self, obj_name, sub):
        """The click (top object, sub-element path) lies on the mold: the mold itself, the
        mold inside a container (App::Part: 'Mold.Face2'), or a Body's tip for a Body mold."""
        mold = self.obj.Mold
        if obj_name == mold.Name:
            return True
        top = self.obj.Document.getObject(obj_name)
        try:
            leaf = top.getSubObject(sub or "", 1) if top is not None else None
        except Exception:
            leaf = None
        return leaf is not None and (leaf == mold or leaf == getattr(mold, "Tip", None))

    # ------------------------------------------------------------------ values and checks
    def _has_expression(self, name):
        return pw.expression_of(self.obj, name) is not None

    def field_value(self, name):
        """The value a field holds now (mm for lengths, 0-based BaseFace); ValueError with
        plain words for text that is not a value."""
        kind, w, _ = self.widgets[name]
        if kind == "enum":
            return w.currentText()
        if kind == "bool":
            return bool(w.isChecked())
        if kind == "face":
            return int(w.value()) - 1
        if kind == "int":
            return int(w.value())
        if name in self._shown and self._shown[name][0] == self._shown_state(kind, w):
            return self._shown[name][1]
        return pw.quantity_text_value(w.text(), "mm" if kind == "length" else "")

    def validate(self):
        """Check every field (each, then together) and show what is wrong under it; returns
        {name: message} ({} when all are good). Nothing is written."""
        from ImoldWorkbench.objects import forming_setup_parameters as fs
        problems, values = {}, {}
        for name in self.widgets:
            if name == "Material" or self._has_expression(name):
                continue
            try:
                v = self.field_value(name)
                if name in fs.PARAMETER_NAMES:
                    values[name] = fs.check_parameter(name, v)
            except ValueError as exc:
                problems[name] = "%s %s" % (_label(name), exc) \
                    if not str(exc).startswith("FormingSetup") else str(exc)
        if not problems:
            problems.update(self._check_together(values))
        for name, lab in self.errors.items():
            text = _short(problems.get(name) or "", name)
            lab.setText(text)
            lab.setVisible(bool(text))
        text = problems.get(None)
        self.general_error.setText(text or "")
        self.general_error.setVisible(bool(text))
        return problems

    def _check_together(self, values):
        from ImoldWorkbench.app.mold_shape import mold_solid_shape
        from ImoldWorkbench.objects import forming_setup_parameters as fs
        merged = {n: values.get(n, getattr(self.obj, n)) for n in fs.PARAMETER_NAMES}
        try:
            fs.check_parameters(merged)
        except ValueError as exc:
            named = re.search(r"property (\w+)", str(exc))
            key = named.group(1) if named and named.group(1) in self.widgets else None
            return {key: str(exc)}
        face = values.get("BaseFace", -1)
        if face >= 0 and getattr(self.obj, "Mold", None) is not None:
            try:
                n = len(mold_solid_shape(self.obj.Mold).Faces)
            except Exception:
                n = None             # no usable solid: the recompute says why
            if n is not None and face >= n:
                return {"BaseFace": "FormingSetup property BaseFace = Face%d is not a face of "
                                    "the mold '%s' (it has %d: Face1..Face%d)"
                                    % (face + 1, self.obj.Mold.Label, n, n)}
        return {}

    def values(self):
        """{name: new value} for the fields whose value differs from the object's (fields
        bound to an expression are left to it). ValueError naming a field that holds no
        value."""
        out = {}
        for name, (kind, w, initial) in self.widgets.items():
            if self._has_expression(name):
                continue
            try:
                v = self.field_value(name)
            except ValueError as exc:
                raise ValueError("%s %s" % (_label(name), exc)) from None
            if v != initial:
                out[name] = v
        return out

    def check_values(self, changed):
        """ValueError naming the first bad input among the edited values (nothing written)."""
        from ImoldWorkbench.objects import forming_setup_parameters as fs
        for name, v in changed.items():     # the edited values first: their errors name them
            if name in fs.PARAMETER_NAMES:
                fs.check_parameter(name, v)
        fs.check_parameters({name: changed.get(name, getattr(self.obj, name))
                             for name in fs.PARAMETER_NAMES})

    # ------------------------------------------------------------------ buttons
    def _fail(self, text):
        FreeCAD.Console.PrintError("iMold: %s\n" % text)
        QtGui.QMessageBox.critical(FreeCADGui.getMainWindow(), "iMold", text)
        return False          # the panel stays open with the user's values

    def accept(self):
        problems = self.validate()
        if problems:
            first = next(iter(problems.values()))
            return self._fail("Cannot apply: %s" % first)
        try:
            changed = self.values()
            self.check_values(changed)
        except ValueError as exc:
            return self._fail("Cannot apply: %s" % exc)
        self.set_picking(False)
        doc = self.obj.Document
        obj = self.obj
        if changed:
            doc.openTransaction("Edit forming setup")
            try:
                FreeCADGui.doCommand("_imold_obj = App.getDocument(%r).getObject(%r)"
                                     % (doc.Name, obj.Name))
                for name, v in changed.items():
                    FreeCADGui.doCommand("_imold_obj.%s = %r" % (name, v))
                FreeCADGui.doCommand("App.getDocument(%r).recompute()" % doc.Name)
                state = list(obj.State)
                if "Invalid" in state or "Error" in state:
                    err = getattr(obj.Proxy, "last_error", None)
                    if _is_cancel(err):
                        raise err
                    raise RuntimeError(str(err) if err else obj.getStatusString())
            except BaseException as exc:
                if not isinstance(exc, Exception) and not _is_cancel(exc):
                    raise
                doc.abortTransaction()
                # The old values are back; recompute so the setup is up to date with them again
                # (its previous meshes were kept, a failed recompute never overwrites them).
                try:
                    doc.recompute()
                except Exception:
                    pass
                if _is_cancel(exc):
                    # the user's own Esc is no failure: no error box, the panel keeps the values
                    status("iMold: recompute of '%s' cancelled (Esc): the previous values and "
                           "results are kept; OK applies the panel's values again" % obj.Label,
                           log=True)
                    return False
                return self._fail("Editing '%s' failed, the previous values are restored: %s"
                                  % (obj.Label, " ".join(str(exc).split())))
            doc.commitTransaction()
        elif any(self._has_expression(n) for n in self._bindings):
            doc.recompute()          # an expression bound in the panel: show its result
        self._close()
        return True

    def reject(self):
        self.set_picking(False)
        self._undo_expressions()
        self._close()
        return True

    def _undo_expressions(self):
        """Take back the expressions bound during this session (each its own undo step)."""
        doc = self.obj.Document
        try:
            while (doc.UndoMode and len(doc.UndoNames) > self._undo0
                   and doc.UndoNames[0].startswith(_EXPRESSION_UNDO)):
                doc.undo()
        except Exception as exc:
            FreeCAD.Console.PrintLog("iMold: undo of the panel's expressions: %s\n" % exc)

    def _close(self):
        # Opened through the view provider's setEdit (double click, Edit command) or directly.
        gdoc = FreeCADGui.getDocument(self.obj.Document.Name)
        if gdoc is not None and gdoc.getInEdit() is not None:
            gdoc.resetEdit()
        if FreeCADGui.Control.activeDialog():
            FreeCADGui.Control.closeDialog()

    def getStandardButtons(self):
        return int(QtGui.QDialogButtonBox.Ok | QtGui.QDialogButtonBox.Cancel)
