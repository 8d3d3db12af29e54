"""Runs INSIDE the FreeCAD GUI (started by tests/gui/test_gui_print.py under Xvfb).

The print workflow as a user does it on the demo's IME panel (demo/ime_panel.build: setup,
netlist, placement, routing): "New print layer" on the selected setup (and once more, which is
refused), one layer hidden with the tree's Toggle visibility and shown again through its
ViewObject, top-view screenshots of the layers on the flat substrate, "Export manufacturing
files..." with the folder dialog answered (a fresh folder under $IMOLD_GUI_OUT, then Cancel,
then a path below a regular file), and Export on a document without a forming setup. Records
what it sees in JSON; the test asserts. Screenshots in $IMOLD_GUI_OUT.
"""

import os
import shutil
import sys

sys.path.insert(0, os.path.join(os.environ["IMOLD_REPO"], "tools"))
sys.path.insert(0, os.path.join(os.environ["IMOLD_REPO"], "demo"))
import fcgui_inside  # noqa: E402

import FreeCAD  # noqa: E402
import FreeCADGui  # noqa: E402
from PySide import QtGui  # noqa: E402

OUT = os.environ["IMOLD_GUI_OUT"]
pump = fcgui_inside.pump
FOLDER_CALLS = []


dialogs = fcgui_inside.take_dialogs


status_bar = fcgui_inside.status_bar


def report_text():
    """The Report view's text (the dock's text widget), '' if it cannot be found."""
    mw = FreeCADGui.getMainWindow()
    for dock in mw.findChildren(QtGui.QDockWidget):
        if dock.objectName() == "Report view" or dock.windowTitle() == "Report view":
            for te in dock.findChildren(QtGui.QTextEdit):
                return te.toPlainText()
    return ""


def answer_folder(path):
    def ask(*a, **k):
        FOLDER_CALLS.append(path)
        return path
    QtGui.QFileDialog.getExistingDirectory = staticmethod(ask)


def kinds(doc, kind):
    return [o for o in doc.Objects if type(getattr(o, "Proxy", None)).__name__ == kind]


def doc_state(doc):
    return {"undo": list(doc.UndoNames), "objects": sorted(o.Name for o in doc.Objects),
            "touched": sorted(o.Name for o in doc.Objects if "Touched" in o.State),
            "doc_touched": bool(doc.isTouched())}


def bbox(shape_or_box):
    b = shape_or_box
    return [b.XMin, b.YMin, b.ZMin, b.XMax, b.YMax, b.ZMax]


def tree_of_files(folder):
    out = []
    for dirpath, _dirs, files in os.walk(folder):
        out += [os.path.relpath(os.path.join(dirpath, f), folder) for f in files]
    return sorted(out)


def steps_added(before, after):
    """How many undo steps were pushed in front of ``before`` (the stack keeps the newest 20,
    so a full stack drops its oldest ones)."""
    for k in range(len(after) + 1):
        if list(after[k:]) == list(before[:len(after) - k]):
            return k
    return None


def run_export(doc, folder, direct=False):
    """The Export files command on doc; ``direct`` calls its Activated() as a macro or a
    shortcut bound elsewhere may, past the greyed menu entry (runCommand skips an inactive
    command)."""
    before, log0 = doc_state(doc), len(report_text())
    del FOLDER_CALLS[:]
    answer_folder(folder)
    if direct:
        from ImoldWorkbench.Commands.cmd_print import ExportFiles
        ExportFiles().Activated()
    else:
        FreeCADGui.runCommand("Imold_ExportFiles")
    pump(0.5)
    return {"before": before, "after": doc_state(doc), "status_bar": status_bar(),
            "dialogs": dialogs(), "folder_asked": list(FOLDER_CALLS),
            "report": report_text()[log0:]}


def body(r):
    import ime_panel
    FreeCADGui.activateWorkbench("ImoldWorkbench")
    pump(0.3)
    mw = FreeCADGui.getMainWindow()
    r["toolbar"] = [a.text() for tb in mw.findChildren(QtGui.QToolBar)
                    if tb.windowTitle() == "iMold print" for a in tb.actions()]
    doc = FreeCAD.newDocument("GuiPrint")
    gdoc = FreeCADGui.getDocument(doc.Name)
    pump(0.2)
    r["active_new_empty"] = FreeCADGui.Command.get("Imold_NewPrintLayer").isActive()
    setup, summary = ime_panel.build(doc)
    pump(0.5)
    r["check_all_pass"] = summary["check"]["all_pass"]
    r["check_failing"] = sorted(
        [t["label"] for t in summary["check"]["traces"] if t["status"] != "PASS"]
        + [c["reference"] for c in summary["check"]["components"] if c["status"] != "PASS"]
        + [n["net"] for n in summary["check"]["nets"] if n["status"] != "PASS"])
    r["active_new"] = FreeCADGui.Command.get("Imold_NewPrintLayer").isActive()
    r["active_export"] = FreeCADGui.Command.get("Imold_ExportFiles").isActive()

    # --- New print layer on the selected setup
    FreeCADGui.Selection.clearSelection()
    FreeCADGui.Selection.addSelection(setup)
    state0 = doc_state(doc)
    FreeCADGui.runCommand("Imold_NewPrintLayer")
    pump(0.5)
    pls = kinds(doc, "PrintLayer")
    new = sorted(set(o.Name for o in doc.Objects) - set(state0["objects"]))
    r["new"] = {"undo_added": steps_added(state0["undo"], doc.UndoNames),
                "undo_name": doc.UndoNames[0] if doc.UndoNames else None,
                "print_layers": len(pls), "new_objects": new,
                "status_bar": status_bar(), "dialogs": dialogs()}
    pl = pls[0]
    sub = setup.SubstrateMesh
    r["layer"] = {"status": pl.Status, "setup": pl.Setup.Name == setup.Name,
                  "state": list(pl.State), "conductor_area": pl.ConductorArea,
                  "substrate_bbox": bbox(sub.Mesh.BoundBox),
                  "substrate_visible": sub.ViewObject.Visibility,
                  "children": {}}
    for child in pl.LayerObjects:
        shape = child.Shape
        r["layer"]["children"][child.ImoldLayer] = {
            "name": child.Name, "type": child.TypeId, "visible": child.Visibility,
            "view_visible": child.ViewObject.Visibility, "null": shape.isNull(),
            "faces": 0 if shape.isNull() else len(shape.Faces),
            "area": 0.0 if shape.isNull() else shape.Area,
            "bbox": None if shape.isNull() else bbox(shape.BoundBox),
            "in_tree_under_layer": child in pl.ViewObject.claimChildren(),
            "state": list(child.State)}
    # the same command again: refused, nothing changes
    n_undo, n_obj = len(doc.UndoNames), len(doc.Objects)
    FreeCADGui.Selection.clearSelection()
    FreeCADGui.Selection.addSelection(setup)
    FreeCADGui.runCommand("Imold_NewPrintLayer")
    pump(0.3)
    r["new_again"] = {"dialogs": dialogs(), "undo_added": len(doc.UndoNames) - n_undo,
                      "objects_added": len(doc.Objects) - n_obj}

    # --- Undo takes the print layer and its children away in one step; Redo brings them back
    doc.undo()
    pump(0.3)
    r["undo"] = {"objects_back": sorted(o.Name for o in doc.Objects) == state0["objects"],
                 "print_layers": len(kinds(doc, "PrintLayer"))}
    doc.redo()
    doc.recompute()      # redo leaves the restored objects touched
    pump(0.3)
    pls = kinds(doc, "PrintLayer")
    r["redo"] = {"new_objects": sorted(set(o.Name for o in doc.Objects)
                                       - set(state0["objects"])),
                 "print_layers": len(pls),
                 "children": sorted(c.ImoldLayer for c in pls[0].LayerObjects) if pls else []}
    pl = pls[0]

    # --- one layer hidden with the tree's "Toggle visibility" (Space), shown via its ViewObject
    child = [c for c in pl.LayerObjects if c.ImoldLayer == "structural_adhesive"][0]
    cond = [c for c in pl.LayerObjects if c.ImoldLayer == "conductor"][0]
    FreeCADGui.Selection.clearSelection()
    FreeCADGui.Selection.addSelection(child)
    FreeCADGui.runCommand("Std_ToggleVisibility")
    pump(0.3)
    hidden = {"visible": child.Visibility, "view_visible": child.ViewObject.Visibility,
              "conductor_visible": cond.Visibility}
    child.ViewObject.Visibility = True
    pump(0.3)
    r["toggle"] = {"hidden": hidden, "shown": {"visible": child.Visibility,
                                               "view_visible": child.ViewObject.Visibility},
                   "dialogs": dialogs()}
    FreeCADGui.Selection.clearSelection()

    # --- screenshots: the flat substrate and the print layers, top view
    keep = {sub.Name, pl.Name} | {c.Name for c in pl.LayerObjects}
    for o in doc.Objects:
        if o.ViewObject is not None:
            o.ViewObject.Visibility = o.Name in keep
    gdoc.ActiveView.viewTop()
    gdoc.ActiveView.fitAll()
    pump(0.5)
    r["top_png"] = os.path.join(OUT, "gui_print_layer_top.png")
    gdoc.ActiveView.saveImage(r["top_png"], 1200, 900, "White")
    sub.ViewObject.Visibility = False
    pump(0.3)
    r["layers_png"] = os.path.join(OUT, "gui_print_layers_only.png")
    gdoc.ActiveView.saveImage(r["layers_png"], 1200, 900, "White")
    sub.ViewObject.Visibility = True
    pl.ViewObject.Visibility = False       # hiding the PrintLayer hides every layer
    pump(0.3)
    r["hide_parent"] = {c.ImoldLayer: c.ViewObject.Visibility for c in pl.LayerObjects}
    r["substrate_png"] = os.path.join(OUT, "gui_print_substrate_only.png")
    gdoc.ActiveView.saveImage(r["substrate_png"], 1200, 900, "White")
    pl.ViewObject.Visibility = True
    for c in pl.LayerObjects:
        c.ViewObject.Visibility = True
    pump(0.3)
    r["window_png"] = os.path.join(OUT, "gui_print_window.png")
    fcgui_inside.grab_screen(r["window_png"])

    # --- Export into a fresh folder
    folder = os.path.join(OUT, "export")
    shutil.rmtree(folder, ignore_errors=True)
    os.makedirs(folder)
    r["export_folder"] = folder
    r["export"] = run_export(doc, folder)
    r["export"]["files"] = tree_of_files(folder)
    r["export"]["heads"] = {}
    for f in r["export"]["files"]:
        with open(os.path.join(folder, f), "rb") as fh:
            r["export"]["heads"][f] = [os.path.getsize(os.path.join(folder, f)),
                                       fh.read(64).decode("latin-1")]
    import __main__
    r["export"]["returned"] = sorted(os.path.relpath(p, folder)
                                     for p in getattr(__main__, "_exported", []) or [])

    # --- Cancel: nothing happens
    r["cancel"] = run_export(doc, "")

    # --- an unwritable target: a folder below a regular file
    blocker = os.path.join(OUT, "export_blocker.txt")
    with open(blocker, "w") as fh:
        fh.write("a regular file\n")
    target = os.path.join(blocker, "files")
    out_before = sorted(os.listdir(OUT))
    r["unwritable"] = run_export(doc, target)
    r["unwritable"].update({"target_exists": os.path.exists(target),
                            "blocker": open(blocker).read(),
                            "out_added": sorted(set(os.listdir(OUT)) - set(out_before)),
                            "export_files_after": tree_of_files(folder)})

    # --- a document without a forming setup: a message, no folder dialog
    other = FreeCAD.newDocument("GuiPrintNoSetup")
    other.addObject("Part::Box", "Box")
    other.recompute()
    pump(0.3)
    r["active_new_nosetup"] = FreeCADGui.Command.get("Imold_NewPrintLayer").isActive()
    r["active_export_nosetup"] = FreeCADGui.Command.get("Imold_ExportFiles").isActive()
    r["nosetup"] = run_export(other, os.path.join(OUT, "export_nosetup"), direct=True)
    r["nosetup"]["folder_exists"] = os.path.exists(os.path.join(OUT, "export_nosetup"))
    FreeCAD.closeDocument(other.Name)
    r["dialogs_end"] = dialogs()
    r["ok"] = True


fcgui_inside.start(body)
