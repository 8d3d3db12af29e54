"""GUI commands for printing: "New print layer" and "Export manufacturing files...".

"New print layer" runs api.make_print_layer on the selected (or the only) forming setup with
results, and the recompute that fills its seven process-layer children, through
FreeCADGui.doCommand in one transaction (one Undo step "New print layer", nothing left behind
on error). "Export manufacturing files..." asks for a folder and runs api.export there through
doCommand without a transaction: export does not change the document (no recompute, no save),
and it writes every file or none (objects/export.py), so an error leaves nothing half-written.
A design that fails its check still exports; the command says so and lists what fails, read
from the rows design_check.check reports (trace_row, component_row, net_row) as last computed:
check() itself recomputes the document, which an export must not do.
Register with register_commands(); the names are in COMMAND_NAMES.
"""

import os

import FreeCAD
import FreeCADGui

from ImoldWorkbench.app.mold_import import one_line
from ImoldWorkbench.app.resources import icon_path
from ImoldWorkbench.gui.command_registry import add_commands
from ImoldWorkbench.gui.doc_commands import (console_value, forget_console_value, run_lines,
                                             run_or_report)
from ImoldWorkbench.gui.messages import message, status
from ImoldWorkbench.gui.selection import (any_setup_with_results, is_forming_setup,
                                          solved_setup)
from ImoldWorkbench.objects.component import component_row, is_component
from ImoldWorkbench.objects.net import net_row
from ImoldWorkbench.objects.net_lookup import is_net
from ImoldWorkbench.objects.print_layer import print_layers_of
from ImoldWorkbench.objects.trace import is_trace, trace_row

CMD_NEW_PRINT_LAYER = "Imold_NewPrintLayer"
CMD_EXPORT = "Imold_ExportFiles"
COMMAND_NAMES = [CMD_NEW_PRINT_LAYER, CMD_EXPORT]
_last_folder = {"path": ""}     # the folder of the previous export (this session)




def failing_items(doc):
    """[(kind, name, status, first reason)] of the traces, components and nets of doc that do
    not pass, from their last computed results (the document is not recomputed)."""
    out = []
    for o in doc.Objects:
        if is_trace(o):
            row, kind, name = trace_row(o), "trace", o.Label
        elif is_component(o):
            row = component_row(o)
            kind, name = "component", row.get("reference") or o.Label
        elif is_net(o):
            row = net_row(o)
            kind, name = "net", row.get("net") or o.Label
        else:
            continue
        if row["status"] != "PASS":
            reasons = row.get("reasons") or []
            out.append((kind, name, row["status"], one_line(reasons[0]) if reasons else ""))
    return out


class NewPrintLayer:
    def GetResources(self):
        return {"Pixmap": icon_path("PrintLayer"), "MenuText": "New print layer",
                "ToolTip": "Create the print layers of the selected forming setup (conductor, "
                           "dielectric crossovers, their conductor bridges, conductive and "
                           "structural adhesive, outline, "
                           "fiducials), shown on its flat substrate; each layer hides on its own"}

    def IsActive(self):
        doc = FreeCAD.ActiveDocument
        return any_setup_with_results(doc)

    def Activated(self):
        doc = FreeCAD.ActiveDocument
        setup = solved_setup(doc, FreeCADGui.Selection.getSelection())
        if setup is None:
            return
        have = print_layers_of(setup)
        if have:
            message("'%s' already has a print layer ('%s'): select it to change its settings."
                    % (setup.Label, have[0].Label))
            return
        forget_console_value("_print_layer")
        if not run_or_report(doc, "New print layer", [
                "import ImoldWorkbench.api as imold",
                "_print_layer = imold.make_print_layer(App.getDocument(%r).getObject(%r))"
                % (doc.Name, setup.Name),
                "App.getDocument(%r).recompute()" % doc.Name]):
            return
        layer = console_value("_print_layer")
        text = "iMold: print layer '%s' of '%s': %s, conductor %.1f mm^2, %d crossings" % (
            layer.Label, setup.Label, layer.Status, layer.ConductorArea, layer.Crossings)
        FreeCAD.Console.PrintMessage(text + "\n")
        for w in layer.Warnings:
            FreeCAD.Console.PrintWarning("iMold: print layer: %s\n" % w)
        status(text)


class ExportFiles:
    def GetResources(self):
        return {"Pixmap": icon_path("ExportFiles"), "MenuText": "Export manufacturing files...",
                "ToolTip": "Write the print shop's files of every forming setup into a folder: "
                           "DXF, Gerber X2 per layer, SVG, PDF proof, placement and dispense "
                           "CSV, STEP of the formed circuit (all or none; the design is not "
                           "changed)"}

    def IsActive(self):
        doc = FreeCAD.ActiveDocument
        return doc is not None and any(is_forming_setup(o) for o in doc.Objects)

    def Activated(self):
        from PySide import QtGui
        doc = FreeCAD.ActiveDocument
        if not any(is_forming_setup(o) for o in doc.Objects):
            message("Export needs a forming setup: '%s' has none (map a mold with 'New forming "
                    "setup' first). Nothing was written." % doc.Label)
            return
        start = _last_folder["path"] or (os.path.dirname(doc.FileName) if doc.FileName else "")
        folder = QtGui.QFileDialog.getExistingDirectory(
            FreeCADGui.getMainWindow(), "Export manufacturing files to folder", start)
        if not folder:
            return
        forget_console_value("_exported")
        try:
            run_lines(["import ImoldWorkbench.api as imold",
                       "_exported = imold.export(App.getDocument(%r), %r)" % (doc.Name, folder)])
        except Exception as exc:
            message("Export failed, nothing was written: %s" % one_line(exc))
            return
        _last_folder["path"] = folder
        files = list(console_value("_exported") or [])
        FreeCAD.Console.PrintMessage("iMold: exported %d files to %s:\n%s\n" % (
            len(files), folder, "\n".join("  " + os.path.basename(f) for f in files)))
        text = "iMold: %d manufacturing files written to %s" % (len(files), folder)
        failing = failing_items(doc)
        if failing:
            FreeCAD.Console.PrintWarning(
                "iMold: the design does not pass its check; exported anyway. Failing:\n%s\n"
                % "\n".join("  %s %s: %s%s" % (kind, name, st, (" (%s)" % why) if why else "")
                            for kind, name, st, why in failing))
            text += "; exported although the design fails its check: %s" % ", ".join(
                "%s %s" % (kind, name) for kind, name, _st, _why in failing)
        status(text)


def register_commands():
    add_commands(((CMD_NEW_PRINT_LAYER, NewPrintLayer()), (CMD_EXPORT, ExportFiles())))
