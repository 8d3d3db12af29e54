"""GUI command "Add component": opens the component task panel (taskpanels/task_component.py)
on the forming setup of the selection (or the document's only one). The panel's OK creates the
component through FreeCADGui.doCommand in one transaction. Register with register_commands();
the names are in COMMAND_NAMES.
"""

import FreeCAD
import FreeCADGui

from ImoldWorkbench.app.resources import icon_path
from ImoldWorkbench.gui.command_registry import add_commands
from ImoldWorkbench.gui.messages import message
from ImoldWorkbench.gui.selection import any_setup_with_results, has_results, setup_for

CMD_ADD_COMPONENT = "Imold_AddComponent"
COMMAND_NAMES = [CMD_ADD_COMPONENT]




class AddComponent:
    def GetResources(self):
        return {"Pixmap": icon_path("AddComponent"), "MenuText": "Add component",
                "ToolTip": "Place an SMD part, touch pad or connector tail on the sheet of the "
                           "selected forming setup: package, reference, position (typed or "
                           "picked on the part), live placement check, safe zones, suggested "
                           "placement"}

    def IsActive(self):
        doc = FreeCAD.ActiveDocument
        return not FreeCADGui.Control.activeDialog() and any_setup_with_results(doc)

    def Activated(self):
        doc = FreeCAD.ActiveDocument
        setup = setup_for(doc, FreeCADGui.Selection.getSelection())
        if setup is None:
            message("Select a forming setup first (there are several in this document).")
            return
        if not has_results(setup):
            message("The forming setup '%s' has no results yet: recompute it first."
                    % setup.Label)
            return
        from ImoldWorkbench.taskpanels.task_component import open_panel
        try:
            open_panel(setup)
        except Exception as exc:
            message("Cannot open 'Add component': %s" % exc)


def register_commands():
    add_commands(((CMD_ADD_COMPONENT, AddComponent()),))
