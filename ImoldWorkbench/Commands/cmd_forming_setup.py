"""GUI commands: "New forming setup" on the selected solid, "Edit forming setup".

Every document change goes through FreeCADGui.doCommand so that a recorded macro replays it,
inside a transaction so that one Undo removes it. "New forming setup" is greyed out until one
mold solid is selected. Importing this module installs the recompute feedback (stages in the
status bar, a painting window, Esc cancels: gui.recompute_feedback).
"""

import FreeCAD
import FreeCADGui

from ImoldWorkbench.app.resources import icon_path
from ImoldWorkbench.gui.doc_commands import run_in_transaction
from ImoldWorkbench.gui import recompute_feedback
from ImoldWorkbench.gui.messages import status, warn
from ImoldWorkbench.gui.selection import is_forming_setup, object_error, pick_mold

recompute_feedback.install()

# IsActive runs on every selection change: look at no more than this many selected objects
_ISACTIVE_MAX_SELECTED = 20


class NewFormingSetup:
    """Create a FormingSetup (tessellate + forming map) on the selected mold solid."""

    def GetResources(self):
        return {"Pixmap": icon_path("NewFormingSetup"),
                "MenuText": "New forming setup",
                "ToolTip": ("Create a forming setup on the selected mold solid: tessellate the "
                            "formed surface and compute the flat substrate (forming map), "
                            "coloured by stretch. Select one mold solid first (Esc cancels "
                            "the computation)")}

    def IsActive(self):
        doc = FreeCAD.ActiveDocument
        if doc is None:
            return False
        sel = [o for o in FreeCADGui.Selection.getSelection() if o.Document == doc]
        if not sel or len(sel) > _ISACTIVE_MAX_SELECTED:
            return False
        try:
            return pick_mold(sel)[0] is not None
        except Exception:   # an object half-deleted while the GUI asks
            return False

    def Activated(self):
        doc = FreeCAD.ActiveDocument
        if doc is None:
            warn("Open or create a document with a mold solid first.")
            return
        mold, why = pick_mold([o for o in FreeCADGui.Selection.getSelection()
                               if o.Document == doc])
        if mold is None:
            warn(why)
            return
        before = set(o.Name for o in doc.Objects)
        from PySide import QtCore, QtGui
        QtGui.QApplication.setOverrideCursor(QtCore.Qt.WaitCursor)
        try:
            # make_forming_setup only creates; the recompute tessellates and solves.
            run_in_transaction(doc, "New forming setup", [
                "import ImoldWorkbench.api as imold_api",
                "imold_api.make_forming_setup(App.ActiveDocument, "
                "App.ActiveDocument.getObject('%s'))" % mold.Name,
                "App.ActiveDocument.recompute()"])
        except Exception as exc:
            warn("Could not create the forming setup on '%s': %s" % (mold.Label, exc))
            return
        finally:
            QtGui.QApplication.restoreOverrideCursor()
        created = [o for o in doc.Objects if o.Name not in before and is_forming_setup(o)]
        if created:
            setup = created[0]
            FreeCADGui.Selection.clearSelection()
            FreeCADGui.Selection.addSelection(setup)
            err = object_error(setup)
            if err:
                # Nothing to show yet: keep the mold on screen instead of two empty meshes.
                mold.ViewObject.Visibility = True
                for child in (setup.FormedMesh, setup.SubstrateMesh):
                    if child is not None:
                        child.ViewObject.Visibility = False
                hint = ("set AllowUndercuts to map it anyway, or change the draw direction"
                        if "undercut" in err.lower() else
                        "e.g. mesh size, boundary, draw direction")
                warn("The forming setup '%s' was created but its recompute failed: %s\n"
                       "Edit its properties (%s) and recompute." % (setup.Label, err, hint))
            else:
                # replaces an earlier error left in the status bar
                status("iMold: forming setup '%s' created: %s" % (setup.Label,
                                                                 setup.StatusMessage))
        view = FreeCADGui.ActiveDocument.ActiveView if FreeCADGui.ActiveDocument else None
        if view is not None and hasattr(view, "fitAll"):
            view.fitAll()


class EditFormingSetup:
    """Open the task panel that edits the selected forming setup's main properties."""

    def GetResources(self):
        return {"Pixmap": icon_path("EditFormingSetup"),
                "MenuText": "Edit forming setup",
                "ToolTip": "Edit the selected forming setup's main properties and recompute"}

    def IsActive(self):
        return FreeCAD.ActiveDocument is not None and FreeCADGui.Control.activeDialog() is False

    def Activated(self):
        setups = [o for o in FreeCADGui.Selection.getSelection() if is_forming_setup(o)]
        if not setups and FreeCAD.ActiveDocument is not None:
            setups = [o for o in FreeCAD.ActiveDocument.Objects if is_forming_setup(o)]
            if len(setups) != 1:
                setups = []
        if len(setups) != 1:
            warn("Select one forming setup to edit.", error=False)
            return
        setup = setups[0]
        gdoc = FreeCADGui.getDocument(setup.Document.Name)
        # The view provider's setEdit opens the task panel; fall back to opening it directly.
        if not gdoc.setEdit(setup.Name, 0) and not FreeCADGui.Control.activeDialog():
            from ImoldWorkbench.taskpanels.task_forming_setup import FormingSetupTaskPanel
            FreeCADGui.Control.showDialog(FormingSetupTaskPanel(setup))
