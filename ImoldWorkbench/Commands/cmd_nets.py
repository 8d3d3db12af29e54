"""GUI commands for nets and placement: "Import KiCad netlist", "Route nets", "Suggest
placement". Each runs ImoldWorkbench.api calls through FreeCADGui.doCommand in one transaction
(one Undo step, nothing left behind on error) and says what it did in the status bar and the
report view. Register with register_commands(); the names are in COMMAND_NAMES.
"""

import FreeCAD
import FreeCADGui

from ImoldWorkbench.app.resources import icon_path
from ImoldWorkbench.gui.command_registry import add_commands
from ImoldWorkbench.gui.doc_commands import console_value, run_or_report
from ImoldWorkbench.gui.messages import status
from ImoldWorkbench.gui.selection import any_setup_with_results, solved_setup
from ImoldWorkbench.objects import object_types

CMD_IMPORT_NETLIST = "Imold_ImportNetlist"
CMD_ROUTE = "Imold_RouteNets"
CMD_SUGGEST = "Imold_SuggestPlacement"
COMMAND_NAMES = [CMD_IMPORT_NETLIST, CMD_ROUTE, CMD_SUGGEST]




def _selected(kind):
    return [o for o in FreeCADGui.Selection.getSelection() if object_types.is_of_type(o, kind)]


class ImportNetlist:
    def GetResources(self):
        return {"Pixmap": icon_path("ImportNetlist"), "MenuText": "Import KiCad netlist...",
                "ToolTip": "Create the components and nets of a KiCad netlist (.net) on the "
                           "selected forming setup: parts on passing spots, nets as ratsnest; "
                           "importing again updates values, footprints and nets"}

    def IsActive(self):
        doc = FreeCAD.ActiveDocument
        return any_setup_with_results(doc)

    def Activated(self):
        from PySide import QtGui
        doc = FreeCAD.ActiveDocument
        setup = solved_setup(doc, FreeCADGui.Selection.getSelection())
        if setup is None:
            return
        path, _filter = QtGui.QFileDialog.getOpenFileName(
            FreeCADGui.getMainWindow(), "Import KiCad netlist", "",
            "KiCad netlist (*.net);;All files (*)")
        if not path:
            return
        folder = QtGui.QFileDialog.getExistingDirectory(
            FreeCADGui.getMainWindow(), "KiCad footprint folder (Cancel: the iMold library "
            "only)", "")
        dirs = [folder] if folder else []
        if not run_or_report(doc, "Import KiCad netlist", [
                "import ImoldWorkbench.api as imold",
                "_netlist = imold.import_kicad_netlist(App.ActiveDocument.getObject(%r), %r, "
                "footprint_dirs=%r)" % (setup.Name, path, dirs),
                "App.ActiveDocument.recompute()"]):
            return
        res = console_value("_netlist") or {}
        text = ("iMold: netlist %s: %d components created, %d updated, %d nets"
                % (path, len(res.get("components", [])), len(res.get("updated", [])),
                   len(res.get("nets", []))))
        if res.get("unplaced"):
            text += "; no passing spot for %s (placed anyway, see their checks)" % ", ".join(
                res["unplaced"])
        status(text, log=True)


class RouteNets:
    def GetResources(self):
        return {"Pixmap": icon_path("RouteNets"), "MenuText": "Route nets",
                "ToolTip": "Route the unrouted connections of the selected nets (nothing "
                           "selected: every net of the setup) around high strain and other "
                           "nets' copper, links between parts first, then a connector's feeds "
                           "from its ends inwards; each route becomes an editable trace"}

    def IsActive(self):
        doc = FreeCAD.ActiveDocument
        return doc is not None and any(object_types.is_of_type(o, object_types.NET)
                                       for o in doc.Objects)

    def Activated(self):
        doc = FreeCAD.ActiveDocument
        nets = _selected(object_types.NET)
        if not nets:
            nets = [o for o in doc.Objects if object_types.is_of_type(o, object_types.NET)]
        lines = ["import ImoldWorkbench.api as imold",
                 "_routed, _unroutable = imold.route_nets([%s])" % ", ".join(
                     "App.ActiveDocument.getObject(%r)" % n.Name for n in nets),
                 "App.ActiveDocument.recompute()"]
        if not run_or_report(doc, "Route nets", lines):
            return
        routed = console_value("_routed") or []
        unroutable = console_value("_unroutable") or {}
        failing = [t.Label for t in routed if t.Status != "PASS"]
        text = "iMold: %d nets, %d traces routed" % (len(nets), len(routed))
        if failing:
            text += "; no route within the limits for %s (marked at its worst spot)" % \
                ", ".join(failing)
        if unroutable:
            text += "; left unrouted: %s" % ", ".join(sorted(unroutable))
            for name, why in sorted(unroutable.items()):
                FreeCAD.Console.PrintWarning("iMold: net %s not routed: %s\n" % (name, why))
        status(text, log=True)


class SuggestPlacement:
    def GetResources(self):
        return {"Pixmap": icon_path("SafeZones"), "MenuText": "Suggest placement",
                "ToolTip": "Move the selected component to the nearest passing spot (best "
                           "allowed rotation); several selected: place them without "
                           "overlapping courtyards, keeping their nets short"}

    def IsActive(self):
        return bool(_selected(object_types.COMPONENT))

    def Activated(self):
        comps = _selected(object_types.COMPONENT)
        doc = comps[0].Document
        if len(comps) == 1:
            line = "_placed = imold.suggest_placement(App.ActiveDocument.getObject(%r))" % \
                comps[0].Name
        else:
            line = "_placed = imold.place_components([%s])" % ", ".join(
                "App.ActiveDocument.getObject(%r)" % c.Name for c in comps)
        if not run_or_report(doc, "Suggest placement", ["import ImoldWorkbench.api as imold", line,
                                               "App.ActiveDocument.recompute()"]):
            return
        res = console_value("_placed") or {}
        if len(comps) == 1:
            text = "iMold: %s moved %.2f mm to (%.2f, %.2f) mm, %g deg: %s" % (
                comps[0].Reference, res["moved_mm"], res["x"], res["y"], res["rotation"],
                comps[0].Status)
        else:
            text = "iMold: %d components placed, moved %.1f mm in total" % (
                len(res), sum(r["moved_mm"] for r in res.values()))
        status(text, log=True)


def register_commands():
    add_commands(((CMD_IMPORT_NETLIST, ImportNetlist()), (CMD_ROUTE, RouteNets()),
                  (CMD_SUGGEST, SuggestPlacement())))
