"""View provider of FormingSetup: icon, the result meshes and legend as tree children, the edit
hook (task panel), deleting dependents with the setup; draw_lines_over for the result meshes.

No Qt at module level (make_forming_setup imports it under FreeCAD.GuiUp).
"""

from ImoldWorkbench.objects import object_types
from ImoldWorkbench.viewproviders.polygon_offset import draw_lines_over
from ImoldWorkbench.viewproviders.view_base import EditsWithPanel, ViewProviderBase

def _ask_delete_dependents(setup, traces, sketches, parts=(), nets=()):
    """Ask whether the traces, substrate sketches, components and nets drawn on a setup go with
    it (they mean nothing without its map). True = delete them too."""
    from ImoldWorkbench.gui.messages import ask
    return ask("Also delete the %d trace(s), %d substrate sketch(es), %d component(s) and %d "
               "net(s) on '%s'?\n\nThey need its forming map; kept, they show errors until "
               "linked to another setup."
               % (len(traces), len(sketches), len(parts), len(nets), setup.Label),
               default_yes=True)


class ViewProviderFormingSetup(EditsWithPanel, ViewProviderBase):
    """Shows FormedMesh and SubstrateMesh under the setup in the tree."""

    ICON = "FormingSetup"

    def claimChildren(self):
        obj = getattr(self, "Object", None)
        if obj is None:
            return []
        return [c for c in [getattr(obj, "FormedMesh", None), getattr(obj, "SubstrateMesh", None),
                            getattr(obj, "Legend", None)] + list(getattr(obj, "LegendLabels", []))
                if c is not None]

    def getDisplayModes(self, vobj):
        return ["Default"]

    def getDefaultDisplayMode(self):
        return "Default"

    def setDisplayMode(self, mode):
        return mode

    def updateData(self, obj, prop):
        if prop in ("FormedMesh", "SubstrateMesh", "SolveStamp"):
            for child in (getattr(obj, "FormedMesh", None), getattr(obj, "SubstrateMesh", None)):
                draw_lines_over(child)

    def open_panel(self, obj):
        """The forming setup's task panel."""
        try:
            import FreeCADGui
            from ImoldWorkbench.taskpanels.task_forming_setup import FormingSetupTaskPanel
        except ImportError:
            return False
        FreeCADGui.Control.showDialog(FormingSetupTaskPanel(obj))
        return True

    def onDelete(self, vobj, subelements):
        """Deleting the setup also deletes its result meshes (they mean nothing alone) and shows
        the mold again (hidden while the setup existed)."""
        obj = vobj.Object
        doc = obj.Document
        mold = getattr(obj, "Mold", None)
        traces = [o for o in obj.InList if getattr(o, "Setup", None) == obj
                  and object_types.is_of_type(o, object_types.TRACE)]
        sketches = [o for o in obj.InList if getattr(o, "ImoldSetup", None) == obj]
        parts = [o for o in obj.InList if getattr(o, "Setup", None) == obj
                 and object_types.is_of_type(o, object_types.COMPONENT)]
        nets = [o for o in obj.InList if getattr(o, "Setup", None) == obj
                and object_types.is_of_type(o, object_types.NET)]
        # a safe-zone overlay is a view of this setup's map only: it goes with it
        from ImoldWorkbench.objects.safe_zone_overlay import remove_safe_zones
        remove_safe_zones(obj)
        if (traces or sketches or parts or nets) and _ask_delete_dependents(
                obj, traces, sketches, parts, nets):
            from ImoldWorkbench.objects.component import remove_component
            from ImoldWorkbench.objects.net import remove_net
            from ImoldWorkbench.objects.trace import remove_trace
            for n in nets:
                if doc.getObject(n.Name) is not None:
                    remove_net(n)
            for t in traces:
                if doc.getObject(t.Name) is not None:
                    remove_trace(t)
            for c in parts:
                if doc.getObject(c.Name) is not None:
                    remove_component(c)
            for sk in sketches:
                if doc.getObject(sk.Name) is not None:
                    doc.removeObject(sk.Name)
        for child in self.claimChildren():
            if child is not None and doc.getObject(child.Name) is not None:
                doc.removeObject(child.Name)
        if mold is not None and getattr(mold, "ViewObject", None) is not None:
            mold.ViewObject.Visibility = True
        return True
