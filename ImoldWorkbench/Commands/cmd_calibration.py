"""GUI commands for material calibration: "Insert calibration mold", "Export print pattern",
"Calibrate material".

Each opens a task panel (taskpanels/task_calibration_mold.py, task_print_pattern.py,
task_calibrate.py) whose actions run through FreeCADGui.doCommand calling ImoldWorkbench.api
(macro-recordable), one transaction per document change. Register with register_commands();
the names are in COMMAND_NAMES.
"""

import FreeCAD
import FreeCADGui

from ImoldWorkbench.app.resources import icon_path
from ImoldWorkbench.gui.command_registry import add_commands
from ImoldWorkbench.gui.messages import message
from ImoldWorkbench.gui.selection import (has_mold_candidate, is_calibration_mold,
                                          is_forming_setup, mold_candidates, pattern_sources)

CMD_INSERT_MOLD = "Imold_InsertCalibrationMold"
CMD_EXPORT_PATTERN = "Imold_ExportPrintPattern"
CMD_CALIBRATE = "Imold_CalibrateMaterial"
COMMAND_NAMES = [CMD_INSERT_MOLD, CMD_EXPORT_PATTERN, CMD_CALIBRATE]


def _show(panel, key):
    from ImoldWorkbench.gui.panel_widgets import ACTIVE
    if FreeCADGui.Control.activeDialog():
        message("Close the open task dialog first.", error=False)
        return None
    ACTIVE[key] = panel
    FreeCADGui.Control.showDialog(panel)
    return panel


def _no_dialog():
    return FreeCAD.ActiveDocument is not None and not FreeCADGui.Control.activeDialog()


class InsertCalibrationMold:
    def GetResources(self):
        return {"Pixmap": icon_path("CalibrationMold"), "MenuText": "Insert calibration mold",
                "ToolTip": "Insert a parametric calibration mold (pyramid frustum or hemisphere "
                           "on a base plate with registration bumps) into the document, "
                           "optionally exported as STEP for machining or 3D printing; its "
                           "sizes stay editable as properties"}

    def IsActive(self):
        return _no_dialog()

    def Activated(self):
        from ImoldWorkbench.taskpanels.task_calibration_mold import InsertCalibrationMoldPanel
        doc = FreeCAD.ActiveDocument
        if doc is None:
            message("Open or create a document first.")
            return
        _show(InsertCalibrationMoldPanel(doc), "insert")


class ExportPrintPattern:
    def GetResources(self):
        return {"Pixmap": icon_path("PrintPattern"), "MenuText": "Export print pattern",
                "ToolTip": "Write the calibration grid (numbered fiducials) for the selected "
                           "calibration mold or forming setup as DXF and SVG in sheet "
                           "coordinates, with its node list as the 'before' CSV (select one, "
                           "or have a single calibration mold in the document)"}

    def IsActive(self):
        return _no_dialog() and len(pattern_sources(
            FreeCAD.ActiveDocument, FreeCADGui.Selection.getSelection())) == 1

    def Activated(self):
        from ImoldWorkbench.taskpanels.task_print_pattern import PrintPatternPanel
        doc = FreeCAD.ActiveDocument
        if doc is None:
            message("Open a document with a calibration mold first.")
            return
        src = pattern_sources(doc, FreeCADGui.Selection.getSelection())
        if len(src) != 1:
            message("Select one calibration mold (see 'Insert calibration mold'), forming "
                    "setup or mold solid, then run 'Export print pattern'.")
            return
        _show(PrintPatternPanel(src[0]), "pattern")


class CalibrateMaterial:
    def GetResources(self):
        return {"Pixmap": icon_path("Calibrate"), "MenuText": "Calibrate material",
                "ToolTip": "Fit the material parameter alpha to grid nodes measured before and "
                           "after forming over a calibration mold; show the residual map and "
                           "save the material to the library (needs a mold solid in the "
                           "document)"}

    def IsActive(self):
        return _no_dialog() and has_mold_candidate(FreeCAD.ActiveDocument)

    def Activated(self):
        from ImoldWorkbench.taskpanels.task_calibrate import CalibrationPanel
        doc = FreeCAD.ActiveDocument
        if doc is None:
            message("Open the document with the calibration mold first.")
            return
        if not mold_candidates(doc):
            message("The document has no mold solid. Insert a calibration mold (or the mold "
                    "you formed over) first.")
            return
        sel = [o for o in FreeCADGui.Selection.getSelection() if o.Document == doc]
        setups = [o for o in sel if is_forming_setup(o)]
        solids = [o for o in sel if o in mold_candidates(doc)]
        if not solids:
            cal = [o for o in doc.Objects if is_calibration_mold(o)]
            solids = cal if len(cal) == 1 else []
        _show(CalibrationPanel(doc, mold=solids[0] if solids else None,
                               setup=setups[0] if setups else None), "calibrate")


def register_commands():
    add_commands(((CMD_INSERT_MOLD, InsertCalibrationMold()),
                  (CMD_EXPORT_PATTERN, ExportPrintPattern()),
                  (CMD_CALIBRATE, CalibrateMaterial())))
