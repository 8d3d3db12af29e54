"""Edit > Preferences > iMold: the page editing app/preferences (FreeCAD's parameter group
User parameter:BaseApp/Preferences/Mod/iMold). Registered by InitGui.py with
FreeCADGui.addPreferencePage(ImoldPreferencesPage, "iMold"); FreeCAD calls loadSettings when the
dialog opens and saveSettings on OK/Apply. Lengths in mm, strains as percent on screen and as
fractions in the parameters.
"""

import FreeCAD
import FreeCADGui
from PySide import QtGui

from ImoldWorkbench.app import preferences as prefs
from ImoldWorkbench.gui import panel_widgets as pw

PRECEDENCE = ("An explicit value (a script keyword, a command-line option, a task panel field) "
              "wins over this page, which wins over the built-in defaults. The page seeds new "
              "forming setups, inks and components (GUI, scripts and `python -m ImoldWorkbench "
              "map`); saved designs keep their own values.")


def _percent(value, tip):
    w = QtGui.QDoubleSpinBox()
    w.setRange(0.01, 1000.0)
    w.setDecimals(2)
    w.setSuffix(" %")
    w.setValue(100.0 * value)
    w.setToolTip(tip)
    return w


class ImoldPreferencesPage:
    """The preference page (``form`` is the widget FreeCAD shows)."""

    def __init__(self, parent=None):
        from ImoldWorkbench.app import materials
        self.form = QtGui.QWidget(parent)
        self.form.setObjectName("ImoldPreferencesPage")
        self.form.setWindowTitle("iMold")
        top = QtGui.QVBoxLayout(self.form)

        setup = QtGui.QGroupBox("New forming setups")
        f = QtGui.QFormLayout(setup)
        self.material = QtGui.QComboBox()
        self.material.addItems(materials.material_names())
        self.material.setToolTip("Material of new setups (sets Alpha and, when the material "
                                 "records one, the sheet thickness)")
        self.mesh_size = pw.quantity_spin(2.0, "mm", 0.01, "Finest triangle edge length")
        self.margin = pw.quantity_spin(20.0, "mm", 0.01, "Skirt between the mold footprint "
                                       "and the clamp frame")
        self.adaptive = QtGui.QCheckBox("Adaptive meshing")
        self.adaptive.setToolTip("Finer on curvature and near feature edges, up to 4x the mesh "
                                 "size on flat regions")
        f.addRow("Default material", self.material)
        f.addRow("Mesh size", self.mesh_size)
        f.addRow("Margin", self.margin)
        f.addRow(self.adaptive)
        top.addWidget(setup)

        rules = QtGui.QGroupBox("Design rules")
        f = QtGui.QFormLayout(rules)
        self.trace_strain = _percent(0.35, "Strain limit of new inks made from the shipped "
                                     "example ink (a real ink record's own limit wins)")
        self.component_strain = _percent(0.02, "Largest principal strain under a rigid part "
                                         "(new components)")
        self.ink = QtGui.QLineEdit()
        self.ink.setPlaceholderText("the shipped example ink")
        self.ink.setToolTip("Ink record (JSON) of new Ink objects")
        f.addRow("Trace strain limit", self.trace_strain)
        f.addRow("Component strain limit", self.component_strain)
        f.addRow("Ink record", pw.path_row(self.ink, "Ink record", "Ink (*.json)", False))
        top.addWidget(rules)

        colours = QtGui.QGroupBox("Result colours")
        f = QtGui.QFormLayout(colours)
        self.color_map = QtGui.QComboBox()
        self.color_map.addItems(list(prefs.COLOR_MAPS))
        self.auto_range = QtGui.QCheckBox("Range from the data")
        self.range_min = QtGui.QDoubleSpinBox()
        self.range_max = QtGui.QDoubleSpinBox()
        for w in (self.range_min, self.range_max):
            w.setRange(0.0, 1000.0)
            w.setDecimals(3)
            w.setSingleStep(0.05)
        self.range_min.setToolTip("Areal stretch at the low (blue) end")
        self.range_max.setToolTip("Areal stretch at the high (red) end")
        self.auto_range.toggled.connect(self._sync)
        # the high end stays above the low end as either is edited
        self.range_min.valueChanged.connect(
            lambda v: self.range_max.setMinimum(v + 0.001))
        f.addRow("Colour map", self.color_map)
        f.addRow(self.auto_range)
        f.addRow("Low end", self.range_min)
        f.addRow("High end", self.range_max)
        top.addWidget(colours)

        self.error = pw.error_label()
        top.addWidget(self.error)
        note = QtGui.QLabel(PRECEDENCE)
        note.setWordWrap(True)
        top.addWidget(note)
        top.addStretch(1)

    def _sync(self, *_):
        manual = not self.auto_range.isChecked()
        self.range_min.setEnabled(manual)
        self.range_max.setEnabled(manual)

    # FreeCAD's PreferencePagePython interface ----------------------------------------
    def loadSettings(self):
        bad = []

        def get(key):
            try:
                return prefs.value(key)
            except prefs.PreferenceError as exc:
                bad.append(str(exc))
                return prefs.DEFAULTS[key][1]
        i = self.material.findText(get("DefaultMaterial"))
        self.material.setCurrentIndex(max(0, i))
        self.mesh_size.setProperty("rawValue", get("MeshSize"))
        self.margin.setProperty("rawValue", get("Margin"))
        self.adaptive.setChecked(get("AdaptiveMesh"))
        self.trace_strain.setValue(100.0 * get("TraceStrainLimit"))
        self.component_strain.setValue(100.0 * get("ComponentMaxStrain"))
        self.ink.setText(get("InkFile"))
        self.color_map.setCurrentIndex(max(0, self.color_map.findText(get("ColorMap"))))
        self.auto_range.setChecked(get("ColorRangeAuto"))
        self.range_min.setValue(get("ColorRangeMin"))
        self.range_max.setValue(get("ColorRangeMax"))
        self._sync()
        self.error.setText("\n".join(bad))
        self.error.setVisible(bool(bad))

    def values(self):
        """{preference key: value} as the page shows them (lengths mm, strains fractions);
        ValueError naming a field whose text is not a length."""
        out = {"DefaultMaterial": self.material.currentText(),
               "AdaptiveMesh": self.adaptive.isChecked(),
               "TraceStrainLimit": self.trace_strain.value() / 100.0,
               "ComponentMaxStrain": self.component_strain.value() / 100.0,
               "InkFile": self.ink.text().strip(),
               "ColorMap": self.color_map.currentText(),
               "ColorRangeAuto": self.auto_range.isChecked(),
               "ColorRangeMin": self.range_min.value(),
               "ColorRangeMax": self.range_max.value()}
        for key, w in (("MeshSize", self.mesh_size), ("Margin", self.margin)):
            try:
                out[key] = pw.quantity_text_value(w.text(), "mm")
            except ValueError as exc:
                raise ValueError("%s: %s" % (key, exc)) from None
        return out

    def saveSettings(self):
        """Store every valid field; a refused one keeps its stored value and is named in the
        report view and on the page."""
        problems = []
        try:
            values = self.values()
        except ValueError as exc:
            values, problems = {}, [str(exc)]
        if not values.get("ColorRangeAuto", True) and \
                not values["ColorRangeMax"] > values["ColorRangeMin"]:
            problems.append("colour range: the high end must be above the low end")
            for k in ("ColorRangeAuto", "ColorRangeMin", "ColorRangeMax"):
                values.pop(k)
        for key, v in values.items():
            try:
                prefs.set_value(key, v)
            except prefs.PreferenceError as exc:
                problems.append(str(exc))
        for text in problems:
            FreeCAD.Console.PrintError("iMold preferences: %s\n" % text)
        self.error.setText("\n".join(problems))
        self.error.setVisible(bool(problems))
        return not problems


def register():
    """Add the page to Edit > Preferences (group iMold, with the workbench icon)."""
    from ImoldWorkbench.app.resources import icon_path
    try:
        FreeCADGui.addIcon("preferences-imold", icon_path("iMold"))
    except Exception:
        pass             # only the group icon is missing then
    FreeCADGui.addPreferencePage(ImoldPreferencesPage, "iMold")
