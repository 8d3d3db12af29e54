"""Task panel "Add component" (and editing one): package, reference, value, sheet position and
rotation, a live placement check, the safe-zone overlay and Suggest placement.

* Package: the library's names (api.footprint_names with the parametric examples) filtered by
  a search box (every word must appear); a typed parametric name (PinHeader_1x06_P2.54mm...)
  is offered too. The chosen footprint's pad count and courtyard size are shown.
* Position X, Y (sheet mm, the substrate's (u, v)) and rotation (deg CCW) in quantity fields
  (units may be typed: "1 in"). "Pick on part": the next click on the SubstrateMesh (or its
  overlay) sets X/Y to that sheet point; a click on the FormedMesh (its overlay, or the mold)
  sets the pulled-back sheet point (Solver.curves.pull_back on the setup's forming map).
* Every change runs api.check_placement with the limits the component will get (its
  properties' defaults: preferences, the setup's material), shown as PASS / FAIL + reasons.
* "Show safe zones" shows the overlay (objects/safe_zone_overlay) for the current package and
  rotation, updated when they change. "Suggest placement" moves the fields to the nearest
  passing spot (allowed rotations 0/90/180/270, clear of the other components' courtyards).

OK creates the component (or writes the edited one) through FreeCADGui.doCommand calling
ImoldWorkbench.api in one transaction; the overlay toggles are recorded likewise. Cancel takes
back everything the panel did (the undo steps it added), so the document is unchanged.
"""

import FreeCAD
import FreeCADGui
from PySide import QtCore, QtGui

from ImoldWorkbench.app import footprint_library
from ImoldWorkbench.app.resources import icon_path
from ImoldWorkbench.gui.doc_commands import console_value, run_in_transaction
from ImoldWorkbench.gui.messages import message, status
from ImoldWorkbench.gui.panel_widgets import (ACTIVE, OkCancelPanel, close_dialog, object_alive,
                                              object_expr, panel_lost_document, with_wait_cursor)
from ImoldWorkbench.objects import component_geometry as cg
from ImoldWorkbench.objects import object_types
from ImoldWorkbench.objects import placement_queries, stored_map
from ImoldWorkbench.objects import safe_zone_overlay as szo

VAR_COMPONENT = "_imold_comp"
ROTATIONS = (0, 90, 180, 270)
PASS_RGB, FAIL_RGB = "#007a00", "#c00000"
# Reference prefixes by package name (IEEE 315 / KiCad habits); anything else is U.
PREFIXES = (("R_", "R"), ("C_", "C"), ("LED_", "D"), ("D_", "D"), ("NTC_", "TH"),
            ("SOT-23-", "U"), ("SOT-23", "Q"), ("PinHeader", "J"), ("FFC", "J"),
            ("Touch", "E"))


def _value(q):
    """Float of a number or Quantity (mm, deg)."""
    return float(getattr(q, "Value", q))


def reference_prefix(package):
    for start, prefix in PREFIXES:
        if package.startswith(start):
            return prefix
    return "U"


def next_reference(doc, prefix):
    """The lowest free '<prefix><n>' (n >= 1) among the document's component references."""
    used = {c.Reference for c in cg.all_components(doc)}
    n = 1
    while "%s%d" % (prefix, n) in used:
        n += 1
    return "%s%d" % (prefix, n)


def filter_names(names, text):
    """Names containing every whitespace-separated word of text (case-insensitive)."""
    words = text.lower().split()
    return [n for n in names if all(w in n.lower() for w in words)]


def footprint_summary(fp):
    """'2 pads, courtyard 3.10 x 1.70 mm' for a Footprint."""
    import numpy as np
    ext = np.ptp(np.asarray(fp.courtyard, dtype=float), axis=0)
    return "%d pad%s, courtyard %.2f x %.2f mm" % (len(fp.pads), "" if len(fp.pads) == 1 else "s",
                                                 ext[0], ext[1])


def quantity_field(value, unit, lo=-1e5, hi=1e5, tip=""):
    """A Gui::QuantitySpinBox in ``unit`` (mm, deg): units may be typed, value in rawValue."""
    w = FreeCADGui.UiLoader().createWidget("Gui::QuantitySpinBox")
    w.setProperty("unit", unit)
    w.setProperty("minimum", float(lo))
    w.setProperty("maximum", float(hi))
    w.setProperty("rawValue", float(value))
    if tip:
        w.setToolTip(tip)
    return w


def field_value(w):
    """The field's value (mm, deg). A value set by the panel (pick, suggestion) is kept to full
    precision while the field shows it rounded: the spin box rounds rawValue to the displayed
    decimals (a preference), which would move a suggested spot off its checked position."""
    raw = float(w.property("rawValue"))
    exact = getattr(w, "imold_exact", None)
    decimals = FreeCAD.ParamGet("User parameter:BaseApp/Preferences/Units").GetInt("Decimals", 2)
    if exact is not None and abs(raw - exact) <= 0.5 * 10.0 ** -decimals + 1e-9:
        return exact
    return raw


def set_field(w, value):
    w.setProperty("rawValue", float(value))
    w.imold_exact = float(value)


class ComponentTaskPanel(OkCancelPanel):
    """FreeCAD task dialog: ``FreeCADGui.Control.showDialog(ComponentTaskPanel(setup))`` adds a
    component; with ``component`` it edits that one."""

    def __init__(self, setup, component=None):
        self.setup, self.component = setup, component
        self.doc = setup.Document
        self.undo0 = len(self.doc.UndoNames)
        self.picking = False
        self.last_check = None
        self.last_suggestion = None
        self.last_pick = None           # {object, point (3D mm), sheet (x, y)} of the last pick
        self._names = footprint_library.footprint_names(parametric_examples=True)
        self._zones_timer = QtCore.QTimer()
        self._zones_timer.setSingleShot(True)
        self._zones_timer.timeout.connect(self._update_zones)
        self.form = QtGui.QWidget()
        self.form.setWindowTitle("Edit component" if component else "Add component")
        self.form.setWindowIcon(QtGui.QIcon(icon_path("AddComponent")))
        lay = QtGui.QFormLayout(self.form)
        lay.addRow("Setup", QtGui.QLabel(setup.Label))
        self.search = QtGui.QLineEdit()
        self.search.setPlaceholderText("Search packages (e.g. 0603, led, sot)")
        self.search.setClearButtonEnabled(True)
        lay.addRow("Search", self.search)
        self.packages = QtGui.QListWidget()
        self.packages.setMinimumHeight(100)
        self.packages.setMaximumHeight(150)      # the panel fits a small screen's task view
        lay.addRow("Package", self.packages)
        self.package_info = QtGui.QLabel()
        self.package_info.setWordWrap(True)
        lay.addRow(self.package_info)
        self.reference = QtGui.QLineEdit()
        self.reference.setToolTip("Reference designator, unique in the document (pins are "
                                  "<reference>.<pad>, e.g. R1.2)")
        lay.addRow("Reference", self.reference)
        self.value = QtGui.QLineEdit()
        self.value.setPlaceholderText("10k, 100n, red ...")
        lay.addRow("Value", self.value)
        self.x = quantity_field(0.0, "mm", tip="Sheet x of the package centre")
        self.y = quantity_field(0.0, "mm", tip="Sheet y of the package centre")
        self.rotation = quantity_field(0.0, "deg", -360.0, 360.0, tip="Rotation on the sheet, CCW")
        lay.addRow("X", self.x)
        lay.addRow("Y", self.y)
        lay.addRow("Rotation", self.rotation)
        self.pick = QtGui.QPushButton("Pick on part")
        self.pick.setCheckable(True)
        self.pick.setToolTip("Then click the substrate (sets X/Y there) or the formed part "
                             "(sets the sheet point that forms into the clicked spot)")
        lay.addRow(self.pick)
        self.check_line = QtGui.QLabel()
        self.check_line.setWordWrap(True)
        self.check_line.setTextInteractionFlags(QtCore.Qt.TextSelectableByMouse)
        lay.addRow("Check", self.check_line)
        self.show_zones = QtGui.QCheckBox("Show safe zones")
        self.show_zones.setToolTip("Colour the substrate and the part by where this package's "
                                   "centre may go: green passes, yellow at the limit, red fails")
        self.show_zones.setChecked(self._zones_shown())
        lay.addRow(self.show_zones)
        self.suggest = QtGui.QPushButton("Suggest placement")
        self.suggest.setToolTip("Move to the nearest spot where the package passes (any of "
                                "0/90/180/270 deg, clear of the other components)")
        lay.addRow(self.suggest)
        self.suggest_line = QtGui.QLabel()
        self.suggest_line.setWordWrap(True)
        lay.addRow(self.suggest_line)
        self.footprint = None
        self._reference_typed = component is not None
        if component is not None and component.Package and component.Package not in self._names:
            self._names.insert(0, component.Package)       # e.g. a KiCad id, not listed
        self._fill_from(component)
        self.search.textChanged.connect(self._filter)
        self.packages.currentItemChanged.connect(self._package_changed)
        self.reference.textEdited.connect(self._reference_edited)
        for w in (self.x, self.y, self.rotation):
            w.valueChanged.connect(self._changed)
        self.rotation.valueChanged.connect(self._schedule_zones)
        self.pick.toggled.connect(self._pick_toggled)
        self.show_zones.toggled.connect(self._zones_toggled)
        self.suggest.clicked.connect(self.suggest_placement)
        self._package_changed()
        FreeCADGui.Selection.addObserver(self)
        ACTIVE["component"] = self

    # ------------------------------------------------------------------ fields

    def _fill_from(self, component):
        if component is None:
            self._filter("")
            self._select_package(self._names[0] if self._names else "")
            return
        self.reference.setText(component.Reference)
        self.value.setText(component.Value)
        for w, v in ((self.x, component.X), (self.y, component.Y),
                     (self.rotation, component.Rotation)):
            set_field(w, _value(v))
        self._filter("")
        self._select_package(component.Package)

    def package(self):
        item = self.packages.currentItem()
        return item.data(QtCore.Qt.UserRole) if item is not None else ""

    def position(self):
        return field_value(self.x), field_value(self.y)

    def set_position(self, x, y, rotation=None):
        """Set the fields (one check afterwards, not one per field)."""
        for w in (self.x, self.y, self.rotation):
            w.blockSignals(True)
        set_field(self.x, x)
        set_field(self.y, y)
        if rotation is not None:
            set_field(self.rotation, rotation)
        for w in (self.x, self.y, self.rotation):
            w.blockSignals(False)
        self._changed()
        if rotation is not None:
            self._schedule_zones()

    def _filter(self, text=None):
        text = self.search.text() if text is None else text
        keep = self.package()
        names = filter_names(self._names, text)
        typed = text.strip()
        if typed and typed not in names:
            try:
                footprint_library.footprint(typed)          # a parametric or KiCad name that resolves
                names.insert(0, typed)
            except Exception:
                pass
        self.packages.blockSignals(True)
        self.packages.clear()
        for n in names:
            item = QtGui.QListWidgetItem(n)
            item.setData(QtCore.Qt.UserRole, n)
            self.packages.addItem(item)
        self.packages.blockSignals(False)
        if names:
            self._select_package(keep if keep in names else names[0])
        else:
            self._package_changed()

    def _select_package(self, name):
        for k in range(self.packages.count()):
            if self.packages.item(k).data(QtCore.Qt.UserRole) == name:
                self.packages.setCurrentRow(k)
                return True
        return False

    def _package_changed(self, *_):
        name = self.package()
        self.footprint = None
        if not name:
            self.package_info.setText("No package matches the search.")
        else:
            try:
                self.footprint = footprint_library.footprint(name)
                self.package_info.setText(footprint_summary(self.footprint))
            except Exception as exc:
                self.package_info.setText(str(exc))
        if not self._reference_typed and name:
            self.reference.setText(next_reference(self.doc, reference_prefix(name)))
        self._changed()
        self._schedule_zones()

    def _reference_edited(self, *_):
        self._reference_typed = True

    # ------------------------------------------------------------------ checks

    def limits(self):
        """The PlacementLimits the component gets (its own, or its future defaults)."""
        from ImoldWorkbench.app import component_shapes as shapes
        if self.component is not None and object_alive(self.component):
            return cg.limits_of(self.component)
        return shapes.limits_from_values(shapes.limit_defaults(cg.material_record(self.setup)))

    def _changed(self, *_):
        """Run the placement check for the fields and show it."""
        self.last_check = None
        if self.footprint is None:
            self._show_check("ERROR", ["choose a package"])
            return
        try:
            c = placement_queries.check_placement(self.setup, self.footprint, self.position(),
                                    field_value(self.rotation), limits=self.limits())
        except Exception as exc:
            self._show_check("ERROR", [str(exc)])
            return
        reasons = list(c.reasons)
        occupied = self._overlapping()
        if occupied:
            reasons.append("courtyard overlaps " + ", ".join(occupied))
        st = c.status if not (occupied and c.status == "PASS") else "FAIL"
        self.last_check = {"status": st, "reasons": reasons,
                           "margin": c.values.get("margin")}
        self._show_check(st, reasons)

    def _show_check(self, st, reasons):
        text = st if not reasons else "%s: %s" % (st, "; ".join(reasons))
        self.check_line.setText(text)
        self.check_line.setStyleSheet("color: %s; font-weight: bold;"
                                      % (PASS_RGB if st == "PASS" else FAIL_RGB))
        if self.last_check is None:
            self.last_check = {"status": st, "reasons": list(reasons), "margin": None}

    def _others(self):
        return [o for o in cg.components_of(self.setup) if o is not self.component]

    def _overlapping(self):
        """References of the other components whose courtyard the fields' courtyard overlaps."""
        from ImoldWorkbench.Solver.footprint import place
        from ImoldWorkbench.Solver.placement import courtyards_overlap
        x, y = self.position()
        mine = place(self.footprint, x, y, field_value(self.rotation), max_error=0.01).courtyard
        out = []
        for o in self._others():
            try:
                if courtyards_overlap(mine, cg.courtyard(o)):
                    out.append(o.Reference)
            except ValueError:
                continue          # a component with a broken footprint reports it itself
        return out

    def suggest_placement(self):
        """Move the fields to the nearest passing spot; say how far, or why there is none."""
        from ImoldWorkbench.Solver.safe_zones import NoPlacement
        from ImoldWorkbench.Solver.safe_zones import suggest_placement as solver_suggest
        self.last_suggestion = None
        if self.footprint is None:
            self.suggest_line.setText("Choose a package first.")
            return None
        x, y = self.position()
        rot = field_value(self.rotation)
        rotations = list(self.component.AllowedRotations) if self.component is not None \
            else list(ROTATIONS)
        try:
            occupied = [cg.courtyard(o) for o in self._others()]
            u, v, r, moved = with_wait_cursor(lambda: solver_suggest(
                stored_map.get_forming_map(self.setup), self.footprint, x, y, rotations=rotations,
                limits=self.limits(), occupied=occupied, rotation=rot))
        except (NoPlacement, ValueError) as exc:
            self.suggest_line.setText("No placement found: %s" % exc)
            self.last_suggestion = {"error": str(exc)}
            return None
        self.set_position(u, v, r)
        text = ("Already passes here." if moved == 0.0 else
                "Moved %.2f mm to (%.2f, %.2f) mm at %g deg." % (moved, u, v, r))
        self.suggest_line.setText(text)
        self.last_suggestion = {"x": u, "y": v, "rotation": r, "moved_mm": moved, "text": text}
        return self.last_suggestion

    # ------------------------------------------------------------------ picking on the part

    def _pick_toggled(self, on):
        self.picking = bool(on)
        if on:
            self.suggest_line.setText("Click on the substrate or on the formed part.")

    def sheet_point(self, obj, point):
        """Sheet (x, y) mm of a clicked 3D point (global) on obj, or None if obj is not the
        substrate, the formed part or the mold (nor an overlay of them)."""
        import numpy as np
        from ImoldWorkbench.Solver.curves import pull_back
        setup = self.setup
        p = FreeCAD.Vector(*point)
        surface = None
        if obj == setup.SubstrateMesh:
            surface = "Substrate"
        elif obj in (setup.FormedMesh, setup.Mold):
            surface = "Formed"
        elif object_types.is_of_type(obj, object_types.SAFE_ZONE_OVERLAY) and obj.Setup == setup:
            surface = str(obj.Surface)
        if surface == "Substrate":
            local = setup.SubstrateMesh.Placement.inverse().multVec(p)
            return float(local.x), float(local.y)
        if surface == "Formed":
            fmap = stored_map.get_forming_map(setup)
            uv = pull_back(fmap, np.array([[p.x, p.y, p.z]]))
            return float(uv[0, 0]), float(uv[0, 1])
        return None

    def addSelection(self, doc, obj_name, sub, pnt):
        """Selection observer: in pick mode a click on the part sets the position."""
        if not self.picking or not pnt or doc != self.doc.Name:
            return
        obj = self.doc.getObject(obj_name)
        try:
            xy = self.sheet_point(obj, pnt)
        except Exception as exc:
            self.suggest_line.setText("That point cannot be mapped to the sheet: %s" % exc)
            return
        if xy is None:
            self.suggest_line.setText("Click on the substrate or the formed part (not '%s')."
                                      % (obj.Label if obj is not None else obj_name))
            return
        self.pick.setChecked(False)
        self.last_pick = {"object": obj_name, "point": [float(c) for c in pnt], "sheet": xy}
        self.set_position(*xy)
        self.suggest_line.setText("Picked (%.2f, %.2f) mm on the sheet." % xy)
        # the click also selected the mesh: drop it once the selection call has returned
        QtCore.QTimer.singleShot(0, FreeCADGui.Selection.clearSelection)

    # ------------------------------------------------------------------ safe-zone overlay

    def _zones_shown(self):
        have = szo.overlays_of(self.setup)
        return bool(have) and all(bool(o.Visibility) for o in have.values())

    def _zones_toggled(self, on):
        if on:
            self._update_zones()
        else:
            self._zones_timer.stop()
            self._run_overlay("Hide safe zones", [
                "from ImoldWorkbench.objects import safe_zone_overlay as imold_szo",
                "imold_szo.hide_safe_zones(%s)" % object_expr(self.setup)])

    def _schedule_zones(self, *_):
        # rotation typing or package browsing: one overlay update once the user pauses
        if self.show_zones.isChecked():
            self._zones_timer.start(300)

    def _update_zones(self):
        if not self.show_zones.isChecked() or self.footprint is None \
                or not object_alive(self.setup):
            return
        have = szo.overlays_of(self.setup)
        sub = have.get("Substrate")
        limits = self.limits()
        rot = field_value(self.rotation)
        if sub is not None and sub.Visibility and sub.Package == self.package() and \
                float(sub.Rotation) == rot and sub.Limits == szo.limits_text(limits):
            return          # already showing this package and rotation
        from ImoldWorkbench.Solver.placement import PlacementLimits
        lines = ["from ImoldWorkbench.objects import safe_zone_overlay as imold_szo"]
        if limits == PlacementLimits():
            call = "imold_szo.show_safe_zones(%s, %r, %r)"
        else:           # the component's own limits (preferences, material): spelled out
            lines.append("from ImoldWorkbench.Solver.placement import PlacementLimits")
            call = "imold_szo.show_safe_zones(%s, %r, %r, limits=" + repr(limits) + ")"
        self._run_overlay("Show safe zones", lines + [
            call % (object_expr(self.setup), self.package(), rot)])

    def _run_overlay(self, title, lines):
        try:
            with_wait_cursor(lambda: run_in_transaction(self.doc, title, lines))
        except Exception as exc:
            message("%s failed: %s" % (title, exc))
            return False
        return True

    # ------------------------------------------------------------------ OK / Cancel

    def _lines(self):
        x, y = self.position()
        rot = field_value(self.rotation)
        ref, value, pkg = self.reference.text().strip(), self.value.text().strip(), self.package()
        if self.component is None:
            return ["import ImoldWorkbench.api as imold",
                    "%s = imold.make_component(%s, %r, position=(%r, %r), rotation=%r, "
                    "reference=%r, value=%r)" % (VAR_COMPONENT, object_expr(self.setup), pkg,
                                                 x, y, rot, ref, value),
                    "App.getDocument(%r).recompute()" % self.doc.Name]
        c = self.component
        if ref != c.Reference and ref in {o.Reference for o in cg.all_components(self.doc)}:
            raise ValueError("reference %s is already used by another component" % ref)
        lines = ["%s = %s" % (VAR_COMPONENT, object_expr(c))]
        for name, new, old in (("Package", pkg, c.Package), ("Reference", ref, c.Reference),
                               ("Value", value, c.Value)):
            if new != old:
                lines.append("%s.%s = %r" % (VAR_COMPONENT, name, new))
        if ref != c.Reference:
            lines.append("%s.Label = %r" % (VAR_COMPONENT, ref))
        for name, new in (("X", x), ("Y", y), ("Rotation", rot)):
            if new != _value(getattr(c, name)):
                lines.append("%s.%s = %r" % (VAR_COMPONENT, name, new))
        return lines + ["App.getDocument(%r).recompute()" % self.doc.Name]

    def accept(self):
        if not object_alive(self.setup) or (self.component is not None
                                            and not object_alive(self.component)):
            self._finish()
            return panel_lost_document(self.form.windowTitle())
        if not self.package():
            message("Choose a package first.")
            return False
        title = "Edit component" if self.component is not None else "Add component"
        try:
            lines = self._lines()
            with_wait_cursor(lambda: run_in_transaction(self.doc, title, lines))
        except Exception as exc:
            message("%s failed, nothing was changed: %s" % (title, exc))
            return False
        comp = console_value(VAR_COMPONENT)
        self._finish()
        close_dialog()
        if comp is not None:
            status("iMold: component %s (%s) at (%.2f, %.2f) mm: %s"
                   % (comp.Reference, comp.Package, _value(comp.X),
                      _value(comp.Y), comp.Status), log=True)
        return True

    def reject(self):
        """Take back what the panel did (overlay toggles): the document as it was."""
        self._finish()
        if object_alive(self.setup):
            try:
                while len(self.doc.UndoNames) > self.undo0 and \
                        self.doc.UndoNames[0] in ("Show safe zones", "Hide safe zones"):
                    self.doc.undo()
            except Exception as exc:       # display aids only: never keep the panel open
                FreeCAD.Console.PrintWarning("iMold: could not take back the overlay: %s\n"
                                             % exc)
        close_dialog()
        return True

    def _finish(self):
        self._zones_timer.stop()
        try:
            FreeCADGui.Selection.removeObserver(self)
        except Exception:
            pass
        if ACTIVE.get("component") is self:
            del ACTIVE["component"]


def open_panel(setup, component=None):
    """Show the panel (closing nothing else: the caller checks no dialog is open)."""
    panel = ComponentTaskPanel(setup, component)
    FreeCADGui.Control.showDialog(panel)
    return panel
