"""GUI commands for traces: "New substrate sketch", "Add trace", "Check design".

Thin: every document change goes through FreeCADGui.doCommand (macro-recordable) calling
ImoldWorkbench.api, inside a transaction (one Undo step; Check design only recomputes, so it
adds none). Add trace and Check design are greyed out when they have nothing to act on. Register with register_commands();
the names are in COMMAND_NAMES.
"""

import FreeCAD
import FreeCADGui

from ImoldWorkbench.app.resources import icon_path
from ImoldWorkbench.gui.command_registry import add_commands
from ImoldWorkbench.gui.doc_commands import (console_value, refresh_setup_items,
                                             run_in_transaction, run_lines)
from ImoldWorkbench.gui.messages import message, status
from ImoldWorkbench.gui.selection import is_forming_setup, setup_for

CMD_NEW_SKETCH = "Imold_NewSubstrateSketch"
CMD_ADD_TRACE = "Imold_AddTrace"
CMD_CHECK = "Imold_CheckDesign"
COMMAND_NAMES = [CMD_NEW_SKETCH, CMD_ADD_TRACE, CMD_CHECK]


def _run(title, lines):
    try:
        run_in_transaction(FreeCAD.ActiveDocument, title, lines)
    except Exception as exc:
        message("%s failed: %s" % (title, exc))
        return False
    return True


class NewSubstrateSketch:
    def GetResources(self):
        return {"Pixmap": icon_path("NewSubstrateSketch"), "MenuText": "New substrate sketch",
                "ToolTip": "Sketch on the flat substrate of the selected forming setup "
                           "(sketch coordinates = substrate mm; the coloured substrate mesh "
                           "underneath shows where the sheet stretches)"}

    def IsActive(self):
        doc = FreeCAD.ActiveDocument
        return doc is not None and any(is_forming_setup(o) for o in doc.Objects)

    def Activated(self):
        doc = FreeCAD.ActiveDocument
        setup = setup_for(doc, FreeCADGui.Selection.getSelection())
        if setup is None:
            message("Select a forming setup first (there are several in this document).")
            return
        if _run("New substrate sketch", [
                "import ImoldWorkbench.api as imold",
                "_sk = imold.make_substrate_sketch(App.ActiveDocument.getObject(%r))" % setup.Name,
                "App.ActiveDocument.recompute()"]):
            FreeCADGui.doCommand("Gui.ActiveDocument.setEdit(_sk.Name)")


def _sketch_in_edit(sk):
    """The sketch is open in Sketcher's edit mode (its selection names count geometry)."""
    gdoc = FreeCADGui.getDocument(sk.Document.Name)
    vp = gdoc.getInEdit() if gdoc is not None else None
    return vp is not None and getattr(vp, "Object", None) == sk


def _sketch_picks():
    """[(sketch, sub-element names)] of the selected sketches that can give a trace: the whole
    sketch, or some of its edges."""
    out = []
    for s in FreeCADGui.Selection.getSelectionEx():
        obj = s.Object
        if not obj.isDerivedFrom("Sketcher::SketchObject"):
            continue
        subs = list(s.SubElementNames)
        if not subs or any(n.split(".")[-1].startswith("Edge") for n in subs):
            out.append((obj, subs))
    return out


class AddTrace:
    def GetResources(self):
        return {"Pixmap": icon_path("AddTrace"), "MenuText": "Add trace",
                "ToolTip": "Make a conductive trace from the selected substrate-sketch edges "
                           "(one connected chain; the sketch itself selected = all its edges). "
                           "Works in sketch edit mode and outside it; the trace's Edges "
                           "property lists the edges as numbered in sketch edit mode"}

    def IsActive(self):
        return FreeCAD.ActiveDocument is not None and bool(_sketch_picks())

    def Activated(self):
        doc = FreeCAD.ActiveDocument
        sel = _sketch_picks()
        if len(sel) != 1:
            message("Select edges of one substrate sketch (or the sketch itself).")
            return
        sk, subs = sel[0]
        setup = getattr(sk, "ImoldSetup", None)
        if setup is None or not is_forming_setup(setup):
            # Only a substrate sketch is drawn in substrate coordinates on a known setup.
            message("'%s' is not a substrate sketch. Draw traces in a sketch made with "
                     "'New substrate sketch' on the forming setup." % sk.Label)
            return
        from ImoldWorkbench.app.sketch_edge_names import edge_names
        from ImoldWorkbench.app.sketch_geometry import geometry_indices, sketch_pattern
        edit = _sketch_in_edit(sk)
        try:
            edges = geometry_indices(sk, subs, edit_mode=edit)
            names = edge_names(sk, edges, edit)
            # the chain is checked here so that its message numbers edges as the user sees them
            sketch_pattern(sk, edges or None, "FourPoint", 1.0, names=names)
        except ValueError as exc:
            message("Add trace: %s" % exc)
            return

        def refuse_error():
            t = console_value("_t")
            if t is not None and t.Status == "ERROR":
                raise RuntimeError(" ".join(list(t.Reasons)) or "recompute failed")
        try:
            run_in_transaction(doc, "Add trace", [
                "import ImoldWorkbench.api as imold",
                "_t = imold.make_trace(App.ActiveDocument.getObject(%r), "
                "App.ActiveDocument.getObject(%r), edges=%r, width=1.0)"
                % (setup.Name, sk.Name, ["Edge%d" % (i + 1) for i in edges] or None),
                "App.ActiveDocument.recompute()"], check=refuse_error)
        except Exception as exc:
            message("Add trace failed, nothing was added: %s" % exc)
            return
        t = console_value("_t")
        if t is not None:
            on = ", ".join(names[i] for i in edges) if edges else "all edges of '%s'" % sk.Label
            status("iMold: trace '%s' on %s: %s, max local strain %.1f %%"
                    % (t.Label, on, t.Status, 100 * t.MaxLocalStrain))


def _has_design(doc):
    """doc holds something Check design checks (a trace, component or net)."""
    from ImoldWorkbench.objects import object_types
    kinds = (object_types.TRACE, object_types.COMPONENT, object_types.NET)
    return doc is not None and any(object_types.type_of(o) in kinds for o in doc.Objects)


class CheckDesign:
    def GetResources(self):
        # NoTransaction: checking recomputes results only; it is no user edit to undo
        return {"Pixmap": icon_path("CheckDesign"), "MenuText": "Check design",
                "ToolTip": "Recompute every trace, component and net and summarise PASS/FAIL "
                           "in the report view and the 'iMold report' spreadsheet (needs a "
                           "trace, component or net in the document)",
                "CmdType": "NoTransaction"}

    def IsActive(self):
        return _has_design(FreeCAD.ActiveDocument)

    def Activated(self):
        try:
            run_lines(["import ImoldWorkbench.api as imold",
                       "_report = imold.check(App.ActiveDocument)"])
        except Exception as exc:
            message("Check design failed: %s" % exc)
            return
        from ImoldWorkbench.objects.design_check import summary_text
        refresh_setup_items(FreeCAD.ActiveDocument)     # the first check adds the report objects
        rep = console_value("_report")
        if rep is None:
            return
        # Report view only (no modal dialog): the summary and the 'iMold report' sheet.
        text = summary_text(rep)
        if rep["all_pass"]:
            FreeCAD.Console.PrintMessage(text + "\n")
        else:
            FreeCAD.Console.PrintWarning(text + "\n")
        status(text.splitlines()[0] + " (details: report view and the 'iMold report' sheet)")


def register_commands():
    add_commands(((CMD_NEW_SKETCH, NewSubstrateSketch()), (CMD_ADD_TRACE, AddTrace()),
                  (CMD_CHECK, CheckDesign())))
