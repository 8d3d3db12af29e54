"""Runs INSIDE the FreeCAD GUI (started by tests/gui/test_gui_nets.py under Xvfb).

The netlist workflow as a user does it on the demo's IME panel: a forming setup on the panel
mold, "Import KiCad netlist..." (the file dialogs answered with demo/ime_panel.net and Cancel =
the iMold library), "Suggest placement" for one selected LED and for two at once, "Route nets"
with every net selected (in the demo's escape order), Undo of the routing, Redo. Records what it sees in JSON; the
test asserts. Screenshots in $IMOLD_GUI_OUT.
"""

import os
import sys

sys.path.insert(0, os.path.join(os.environ["IMOLD_REPO"], "tools"))
sys.path.insert(0, os.path.join(os.environ["IMOLD_REPO"], "demo"))
import fcgui_inside  # noqa: E402

import FreeCAD  # noqa: E402
import FreeCADGui  # noqa: E402
from PySide import QtGui  # noqa: E402

OUT = os.environ["IMOLD_GUI_OUT"]
pump = fcgui_inside.pump
dialogs = fcgui_inside.take_dialogs
status_bar = fcgui_inside.status_bar


def kinds(doc, kind):
    return [o for o in doc.Objects if type(getattr(o, "Proxy", None)).__name__ == kind]


def body(r):
    import ime_panel
    import ImoldWorkbench.api as imold
    FreeCADGui.activateWorkbench("ImoldWorkbench")
    pump(0.3)
    mw = FreeCADGui.getMainWindow()
    r["toolbar"] = [a.text() for tb in mw.findChildren(QtGui.QToolBar)
                    if tb.windowTitle() == "iMold nets" for a in tb.actions()]
    doc = FreeCAD.newDocument("GuiNets")
    gdoc = FreeCADGui.getDocument(doc.Name)
    mold, setup = ime_panel.add_setup(doc)
    pump(0.3)
    r["active_route_before"] = FreeCADGui.Command.get("Imold_RouteNets").isActive()
    r["active_import"] = FreeCADGui.Command.get("Imold_ImportNetlist").isActive()

    # --- Import KiCad netlist: the two file dialogs answered
    QtGui.QFileDialog.getOpenFileName = staticmethod(lambda *a, **k: (ime_panel.NETLIST, ""))
    QtGui.QFileDialog.getExistingDirectory = staticmethod(lambda *a, **k: "")
    FreeCADGui.Selection.clearSelection()
    FreeCADGui.Selection.addSelection(setup)
    undo0 = len(doc.UndoNames)
    FreeCADGui.runCommand("Imold_ImportNetlist")
    pump(0.5)
    comps = {c.Reference: c for c in kinds(doc, "Component")}
    r["import"] = {"components": sorted(comps), "nets": sorted(n.NetName for n in kinds(doc, "Net")),
                   "open": sorted(n.NetName for n in kinds(doc, "Net") if n.Open),
                   "status_bar": status_bar(), "dialogs": dialogs(),
                   "undo_added": len(doc.UndoNames) - undo0,
                   "undo_name": doc.UndoNames[0] if doc.UndoNames else None}
    r["active_route_after"] = FreeCADGui.Command.get("Imold_RouteNets").isActive()

    # --- designer's layout, then Suggest placement on one LED and on two at once
    import numpy as np
    fmap = imold.get_forming_map(setup)
    for ref, (xyz, rot, _s) in ime_panel.LAYOUT.items():
        u, v = fmap.to_2d(np.array([xyz], dtype=float))[0]
        comps[ref].X, comps[ref].Y, comps[ref].Rotation = float(u), float(v), rot
    doc.recompute()
    d1 = comps["D1"]
    d1.Y = d1.Y.Value - 12.0          # onto the dome's flank (14 deg tilt): fails
    doc.recompute()
    before = {"status": d1.Status, "x": d1.X.Value, "y": d1.Y.Value}
    FreeCADGui.Selection.clearSelection()
    FreeCADGui.Selection.addSelection(d1)
    undo1 = len(doc.UndoNames)
    FreeCADGui.runCommand("Imold_SuggestPlacement")
    pump(0.3)
    r["suggest_one"] = {"before": before, "after": {"status": d1.Status, "x": d1.X.Value,
                                                    "y": d1.Y.Value},
                        "status_bar": status_bar(), "dialogs": dialogs(),
                        "undo_added": len(doc.UndoNames) - undo1}
    FreeCADGui.Selection.clearSelection()
    for ref in ("D2", "TH1"):
        FreeCADGui.Selection.addSelection(comps[ref])
    FreeCADGui.runCommand("Imold_SuggestPlacement")
    pump(0.3)
    r["suggest_two"] = {"status": {ref: comps[ref].Status for ref in ("D2", "TH1")},
                        "status_bar": status_bar(), "dialogs": dialogs()}

    # --- Route nets (all nets selected, in document order: the command routes them in the
    # order their feeds leave the FFC tail)
    FreeCADGui.Selection.clearSelection()
    for n in kinds(doc, "Net"):
        FreeCADGui.Selection.addSelection(n)
    undo2 = len(doc.UndoNames)
    names2 = sorted(o.Name for o in doc.Objects)
    FreeCADGui.runCommand("Imold_RouteNets")
    pump(0.5)
    traces = kinds(doc, "Trace")
    r["route"] = {"traces": len(traces), "status_bar": status_bar(), "dialogs": dialogs(),
                  "undo_added": len(doc.UndoNames) - undo2,
                  "undo_name": doc.UndoNames[0] if doc.UndoNames else None,
                  "nets": {n.NetName: {"status": n.Status, "open": n.Open, "reasons": list(n.Reasons)}
                           for n in kinds(doc, "Net")},
                  "trace_status": {t.Label: t.Status for t in traces}}
    for o in doc.Objects:
        if o.ViewObject is not None:
            o.ViewObject.Visibility = o.Name not in (mold.Name,) and \
                not o.Name.startswith("SafeZone")
    gdoc.ActiveView.viewIsometric()
    gdoc.ActiveView.fitAll()
    pump(0.5)
    r["routed_png"] = os.path.join(OUT, "gui_nets_routed.png")
    gdoc.ActiveView.saveImage(r["routed_png"], 1200, 900, "White")
    gdoc.ActiveView.viewTop()
    gdoc.ActiveView.fitAll()
    pump(0.5)
    r["routed_top_png"] = os.path.join(OUT, "gui_nets_routed_top.png")
    gdoc.ActiveView.saveImage(r["routed_top_png"], 1200, 900, "White")
    gdoc.ActiveView.viewIsometric()
    gdoc.ActiveView.fitAll()
    pump(0.5)
    r["window_png"] = os.path.join(OUT, "gui_nets_window.png")
    fcgui_inside.grab_screen(r["window_png"])

    # --- Undo the routing: the traces are gone, the nets open again; Redo brings them back
    doc.undo()
    doc.recompute()
    pump(0.3)
    r["undo"] = {"names_back": sorted(o.Name for o in doc.Objects) == names2,
                 "open": sorted(n.NetName for n in kinds(doc, "Net") if n.Open)}
    doc.redo()
    doc.recompute()
    pump(0.3)
    r["redo"] = {"traces": len(kinds(doc, "Trace")),
                 "open": sorted(n.NetName for n in kinds(doc, "Net") if n.Open)}
    r["dialogs_end"] = dialogs()
    r["ok"] = True


fcgui_inside.start(body)
