"""View provider of FormingSetup: its group in the tree, the colour field of its result meshes,
which setup's results are shown, the edit hook (task panel), deleting dependents with the setup;
draw_lines_over for the result meshes.

The tree groups what belongs to a setup the way a Body or an FEM Analysis does: its FormedMesh
and SubstrateMesh, substrate sketches, traces (each with its hot-spot markers), components,
nets, print layers, safe-zone overlays, and (under the first setup of the document) the inks its
traces use and the report. A plain sketch dropped on the setup becomes one of its substrate
sketches.

One setup's results per mold are shown: two setups on one mold would draw two formed meshes on
the same mold faces (z-fighting) and two sheets on the same spot beside it, and an offset copy
would no longer lie on the mold. So showing a setup (Space, or a recompute of it) hides the
results of the other setups on that mold and what is drawn on them (traces, hot spots,
sketches, components, nets, print layers), as showing an FEM result hides the others; showing
it again brings back its traces, components and nets; hiding a setup hides its two result
meshes.

No Qt at module level (make_forming_setup imports it under FreeCAD.GuiUp).
"""

from ImoldWorkbench.objects import object_types
from ImoldWorkbench.viewproviders.polygon_offset import draw_lines_over
from ImoldWorkbench.viewproviders.setup_colors import (NAMES as COLOR_PROPERTIES, SetupColors,
                                                       ensure_view_properties)
from ImoldWorkbench.viewproviders.view_base import EditsWithPanel, ViewProviderBase

_LINKED_KINDS = (object_types.TRACE, object_types.COMPONENT, object_types.NET,
                 object_types.PRINT_LAYER, object_types.SAFE_ZONE_OVERLAY)
_SHOWN_WITH_SETUP = (object_types.TRACE, object_types.COMPONENT, object_types.NET)


def _ask_delete_dependents(setup, traces, sketches, parts=(), nets=()):
    """Ask whether the traces, substrate sketches, components and nets drawn on a setup go with
    it (they mean nothing without its map). True = delete them too."""
    from ImoldWorkbench.gui.messages import ask
    return ask("Also delete the %d trace(s), %d substrate sketch(es), %d component(s) and %d "
               "net(s) on '%s'?\n\nThey need its forming map; kept, they show errors until "
               "linked to another setup."
               % (len(traces), len(sketches), len(parts), len(nets), setup.Label),
               default_yes=True)


def setup_children(obj):
    """The tree children of setup obj, in the order shown (see the module docstring)."""
    kids = [c for c in (getattr(obj, "FormedMesh", None), getattr(obj, "SubstrateMesh", None))
            if c is not None]
    doc = obj.Document
    linked = [o for o in obj.InList if getattr(o, "ImoldSetup", None) == obj
              and o.isDerivedFrom("Sketcher::SketchObject")]
    by_kind = {k: [] for k in _LINKED_KINDS}
    for o in obj.InList:
        kind = object_types.type_of(o)
        if kind in by_kind and getattr(o, "Setup", None) == obj:
            by_kind[kind].append(o)
    first = next((o for o in doc.Objects
                  if object_types.is_of_type(o, object_types.FORMING_SETUP)), None)
    shared = []
    if first == obj:      # document-wide objects go under the first setup only (no duplicates)
        seen = set()
        for o in doc.Objects:
            ink = getattr(o, "Ink", None) if object_types.is_of_type(o, object_types.TRACE) \
                else None
            if ink is not None and ink.Name not in seen:
                seen.add(ink.Name)
                shared.append(ink)
        for o in doc.Objects:
            if object_types.is_of_type(o, object_types.REPORT):
                shared.append(o)
                sheet = getattr(o, "Sheet", None)
                if sheet is not None:
                    shared.append(sheet)
    out = kids + linked
    order = {o.Name: i for i, o in enumerate(doc.Objects)}
    for k in _LINKED_KINDS:
        out += sorted(by_kind[k], key=lambda o: order.get(o.Name, 0))
    seen_names = set()
    unique = []
    for o in out + shared:
        if o.Name not in seen_names:
            seen_names.add(o.Name)
            unique.append(o)
    return unique


def setups_on_mold(setup):
    """The other forming setups of setup's document on the same mold."""
    return [o for o in setup.Document.Objects
            if o is not setup and object_types.is_of_type(o, object_types.FORMING_SETUP)
            and getattr(o, "Mold", None) is not None and o.Mold == setup.Mold]


def show_results(setup, visible=True, children=False):
    """Show (or hide) setup's result meshes; showing hides the other setups' on its mold with
    what is drawn on them (traces and their hot spots, sketches, components, nets, print
    layers), or it would lie on the shown setup's part. ``children`` (the user showing the
    setup, not a recompute of it): its own traces, components and nets come back too. Hiding a
    setup hides its meshes only: its traces and their strain bar stay."""
    if visible:
        for other in setups_on_mold(setup):
            vo = getattr(other, "ViewObject", None)
            if vo is not None and vo.Visibility:
                vo.Visibility = False            # its onChanged hides its meshes
            for m in (other.FormedMesh, other.SubstrateMesh):
                if m is not None and m.ViewObject is not None:
                    m.ViewObject.Visibility = False
            _show_drawn_children(other, False)
    for m in (setup.FormedMesh, setup.SubstrateMesh):
        if m is not None and getattr(m, "ViewObject", None) is not None:
            m.ViewObject.Visibility = visible
    if children and visible:
        _show_drawn_children(setup, True)


def _show_drawn_children(setup, visible):
    """Hide every object drawn on setup's results (see _LINKED_KINDS) with the hot-spot
    markers of its traces and its substrate sketches; showing brings back the traces,
    components and nets only (a sketch, print layer or safe-zone overlay is shown on demand)."""
    kinds = _LINKED_KINDS if not visible else _SHOWN_WITH_SETUP
    for o in setup.InList:
        sketch = not visible and getattr(o, "ImoldSetup", None) == setup and \
            o.isDerivedFrom("Sketcher::SketchObject")      # drawn on the other setup's sheet
        if not sketch and (object_types.type_of(o) not in kinds
                           or getattr(o, "Setup", None) != setup):
            continue
        for x in (o, getattr(o, "HotSpotMarkers", None)):
            vo = getattr(x, "ViewObject", None) if x is not None else None
            if vo is not None and bool(vo.Visibility) != visible:
                vo.Visibility = visible


def _restoring(obj):
    doc = getattr(obj, "Document", None)
    return bool(getattr(doc, "Restoring", False)) or "Restore" in getattr(obj, "State", [])


class ViewProviderFormingSetup(EditsWithPanel, ViewProviderBase):
    """The setup's group, colour field and shown results (see the module docstring)."""

    ICON = "FormingSetup"

    def __init__(self, vobj):
        super().__init__(vobj)
        ensure_view_properties(vobj)

    def attach(self, vobj):
        super().attach(vobj)
        self.colors = SetupColors()
        ensure_view_properties(vobj)
        from ImoldWorkbench.gui import result_bars
        result_bars.install_observer()
        if _restoring(vobj.Object):
            self.colors.assume_saved(vobj.Object)

    def _colors(self):
        if getattr(self, "colors", None) is None:
            self.colors = SetupColors()
        return self.colors

    def color_state(self, setup):
        """The colour bar's view of this setup (see setup_colors.SetupColors.state)."""
        return self._colors().state(setup)

    def claimChildren(self):
        obj = getattr(self, "Object", None)
        if obj is None:
            return []
        try:
            return setup_children(obj)
        except Exception:    # a half-deleted document: the meshes at least
            return [c for c in (getattr(obj, "FormedMesh", None),
                                getattr(obj, "SubstrateMesh", None)) if c is not None]

    def canDragObjects(self):
        return False

    def canDropObjects(self):
        return True

    def canDragAndDropObject(self, obj):
        return False            # linked, not moved: the sketch keeps its place in the document

    def canDropObject(self, obj):
        """A sketch that is no setup's substrate sketch yet."""
        return obj.isDerivedFrom("Sketcher::SketchObject") and \
            getattr(obj, "ImoldSetup", None) is None

    def dropObject(self, vobj, obj):
        setup = vobj.Object
        if not self.canDropObject(obj):
            return
        if "ImoldSetup" not in obj.PropertiesList:
            obj.addProperty("App::PropertyLink", "ImoldSetup", "iMold",
                            "Forming setup of this sketch")
        obj.ImoldSetup = setup
        if setup.SubstrateMesh is not None:
            obj.Placement = setup.SubstrateMesh.Placement      # on the displayed sheet
        setup.Document.recompute()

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

    def onChanged(self, vobj, prop):
        obj = getattr(vobj, "Object", None)
        if obj is None or _restoring(obj):
            return
        from ImoldWorkbench.gui import result_bars
        if prop in COLOR_PROPERTIES:
            if prop == "ColorRangeAuto" and not vobj.ColorRangeAuto and \
                    float(vobj.ColorRangeMin) == float(vobj.ColorRangeMax) == 0.0:
                try:      # start the manual range where the automatic one was
                    _v, (lo, hi) = self._colors().values(obj, vobj.ColorField)
                    vobj.ColorRangeMax = hi       # (max first: min < max at every step)
                    vobj.ColorRangeMin = lo
                except ValueError:
                    pass
            self._colors().apply(obj)
            result_bars.schedule(obj.Document)
        elif prop == "Visibility":
            show_results(obj, bool(vobj.Visibility), children=True)
            result_bars.schedule(obj.Document)

    def results_updated(self, obj):
        """Called by the setup's recompute once it has written its meshes and colours: this
        setup's results are shown (the others on its mold hidden) in the chosen colour field,
        once the recompute is over."""
        self._colors().default_written(obj)
        from PySide import QtCore
        import FreeCAD
        doc_name, name = obj.Document.Name, obj.Name

        def later():
            doc = FreeCAD.listDocuments().get(doc_name)
            o = doc.getObject(name) if doc is not None else None
            if o is None or getattr(o.ViewObject, "Proxy", None) is not self:
                return
            try:
                self._colors().apply(o)
                if o.ViewObject.Visibility:
                    show_results(o, True)
                else:
                    o.ViewObject.Visibility = True
                from ImoldWorkbench.gui import hover_values, result_bars
                result_bars.refresh(doc)
                hover_values.prepare(o)     # now, not on the first mouse move over it
            except Exception as exc:       # display only
                FreeCAD.Console.PrintWarning("iMold: view of %s: %s\n" % (o.Label, exc))
        self._later = later        # referenced until it ran (Qt drops unreferenced callables)
        QtCore.QTimer.singleShot(0, later)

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
        owned = [getattr(obj, "FormedMesh", None), getattr(obj, "SubstrateMesh", None),
                 getattr(obj, "Legend", None)] + list(getattr(obj, "LegendLabels", []) or [])
        for child in owned:
            if child is not None and doc.getObject(child.Name) is not None:
                doc.removeObject(child.Name)
        if mold is not None and getattr(mold, "ViewObject", None) is not None:
            mold.ViewObject.Visibility = True
        return True
