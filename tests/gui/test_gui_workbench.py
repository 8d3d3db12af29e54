"""The iMold workbench in the real FreeCAD GUI (Xvfb): loads, shows its commands, and
"New forming setup" creates a recomputed FormingSetup on a selected solid.

Needs the addon installed (`bash tools/install.sh` links the repo into FreeCAD's Mod folder).
The GUI run is driven by tests/gui_scripts/gui_probe_workbench.py; screenshots go to
tests/out/test_gui_workbench/.
"""

import os

import pytest

from gui_probe import REPO, run_probe


@pytest.fixture(scope="module")
def gui(request):
    return run_probe(request, "workbench", ["gui_workbench_view", "gui_workbench_window",
                                            "gui_reopened_view"])


def test_workbench_registered_and_active(gui):
    assert "ImoldWorkbench" in gui["workbenches"]
    assert gui["menu_text"] == "iMold"
    assert gui["icon"] and os.path.isfile(gui["icon"]) and gui["icon"].endswith(".svg")
    assert gui["active_workbench"] == "ImoldWorkbench"


def test_toolbar_and_menu_have_new_forming_setup(gui):
    assert "New forming setup" in gui["toolbars"].get("iMold", [])
    assert "New forming setup" in gui["menus"].get("iMold", [])
    assert gui["toolbar_visible"] == [True]


def test_no_suitable_selection_greys_the_command_out(gui):
    for case in ("no_selection", "face_selected"):
        c = gui[case]
        assert c["active"] is False, case
        assert c["objects_after"] == c["objects_before"], case
        assert c["dialogs"] == [], (case, c["dialogs"])        # greyed: runCommand does nothing
    f = gui["face_selected"]
    assert len(f["activated_dialogs"]) == 1 and f["objects_after_activated"] == \
        f["objects_before"]
    assert "contains no solid" in f["activated_dialogs"][0]["text"]
    # that error leaves the status bar once a setup is created
    sb = gui["status_bar_after_create"]
    assert sb.startswith("iMold: forming setup 'FormingSetup' created: OK"), sb


def test_command_creates_recomputed_setup(gui):
    assert gui["mold_selected_dialogs"] == []
    assert gui["setups"] == 1
    s = gui["setup"]
    assert s["mold"] == "Mold"
    assert "Invalid" not in s["state"] and "Touched" not in s["state"], s["state"]
    assert s["status"].startswith("OK"), s["status"]
    # one FeaturePython and its two meshes (the colour bar is drawn on the screen, no object)
    assert gui["created"] == sorted(["App::FeaturePython", "Mesh::Feature", "Mesh::Feature"])
    # both meshes present, same connectivity, coloured per face
    assert s["triangles"] > 1000
    assert s["formed_facets"] == s["substrate_facets"] == s["triangles"]
    assert s["formed_points"] == s["substrate_points"]
    assert s["formed_colors"] == s["triangles"] and s["formed_coloring"]
    # the substrate is flat; a dome stretches the sheet (areal growth) somewhere
    assert s["substrate_zrange"][1] - s["substrate_zrange"][0] < 1e-6
    assert s["max_stretch"] > 1.05 and 0 < s["min_stretch"] <= 1.0 + 1e-6
    assert s["iterations"] >= 1 and s["converged"]
    assert s["selected"] == [s["name"]]


def _image_stats(path):
    """(size, fraction of non-white pixels, fraction of those that are saturated colours).

    Saturated = max(r,g,b) - min(r,g,b) > 60: the stretch colour map is; FreeCAD's default grey
    shading is not.
    """
    from PIL import Image
    im = Image.open(path).convert("RGB")
    px = list(im.getdata())
    drawn = [p for p in px if min(p) < 245]
    saturated = sum(1 for p in drawn if max(p) - min(p) > 60)
    return im.size, len(drawn) / len(px), saturated / max(1, len(drawn))


def test_screenshot_not_blank(gui):
    print("screenshots:", gui["view_png"], gui["window_png"])
    size, frac, coloured = _image_stats(gui["view_png"])
    assert size == (1200, 900)
    # the meshes cover a real part of the view and are coloured (stretch map), not grey
    assert frac > 0.05, frac
    assert coloured > 0.5, coloured
    assert gui["window_png"] is not None
    wsize, wfrac, _ = _image_stats(gui["window_png"])
    assert wsize == (1280, 800) and wfrac > 0.2


def test_task_panel_edits_and_recomputes(gui):
    assert {"Alpha", "MeshSize", "Boundary", "Margin"} <= set(gui["panel_fields"])
    p = gui["panel"]
    assert p["accepted"] is True and not p["dialog_open"]
    assert p["alpha"] == pytest.approx(0.5) and p["solved_alpha"] == pytest.approx(0.5)
    assert p["stamp_changed"] and "Invalid" not in p["state"]


def test_task_panel_refuses_or_rolls_back_bad_edits(gui):
    b = gui["bad_edits"]
    m0 = b["mesh0"]        # caught before anything is written
    assert m0["accepted"] is False and m0["dialog_open"] and m0["undo_added"] == 0
    assert len(m0["dialogs"]) == 1 and "MeshSize" in m0["dialogs"][0]["text"]
    assert "must be > 0" in m0["dialogs"][0]["text"] and m0["mesh_size"] > 0
    bf = b["baseface"]     # refused too (the panel checks it against the mold's faces)
    assert bf["accepted"] is False and bf["dialog_open"] and bf["undo_added"] == 0
    assert len(bf["dialogs"]) == 1 and bf["dialogs"][0]["text"].startswith("Cannot apply")
    assert "BaseFace" in bf["dialogs"][0]["text"] and "not a face of the mold" in \
        bf["dialogs"][0]["text"] and bf["base_face"] == -1
    assert bf["state"] == ["Up-to-date"]
    assert bf["facets"] == b["facets0"] > 0
    assert b["enabled"]["margin_mode"] == {"Margin": True, "SheetWidth": False}
    assert b["enabled"]["sheet_mode"] == {"Margin": False, "SheetWidth": True}


def test_recorded_commands_replay(gui):
    """The command's work is recorded as script lines; replaying them reproduces the setup."""
    assert gui["recorded"] == [
        "import ImoldWorkbench.api as imold_api",
        "imold_api.make_forming_setup(App.ActiveDocument, App.ActiveDocument.getObject('Mold'))",
        "App.ActiveDocument.recompute()"]
    rp = gui["replay"]
    assert rp["setups"] == 1 and "Invalid" not in rp["state"]
    assert rp["triangles"] == gui["setup"]["triangles"]
    assert rp["max_stretch"] == pytest.approx(gui["setup"]["max_stretch"], rel=1e-9)


def test_failed_recompute_is_reported(gui):
    u = gui["undercut"]
    assert u["setups"] == 1 and "Invalid" in u["state"], u
    assert "undercut" in u["status"].lower(), u["status"]
    assert len(u["dialogs"]) == 1, u["dialogs"]
    text = u["dialogs"][0]["text"]
    assert "recompute failed" in text and "undercut" in text.lower(), text
    assert "AllowUndercuts" in text
    # nothing was computed: the mold stays on screen, the empty result meshes are hidden
    assert u["mold_visible"] and u["meshes_visible"] == [False, False]


def test_edit_command_opens_task_panel(gui):
    assert gui["edit_command"] == {"dialog_open": True, "in_edit": True, "closed": True}


def test_undo_redo(gui):
    assert gui["undo_names"][:2] == ["Edit forming setup", "New forming setup"]
    assert gui["alpha_after_undo"] == pytest.approx(0.2143)
    assert gui["objects_after_undo"] == gui["names_before"]
    assert gui["setups_after_redo"] == 1


def test_reopened_document_shows_stretch_colours(gui):
    """Saved in the GUI, reopened in the GUI: the meshes are still coloured by stretch."""
    assert gui["reopened_setups"] == 1
    print("reopened screenshot:", gui["reopened_png"])
    size, frac, coloured = _image_stats(gui["reopened_png"])
    assert frac > 0.05, frac
    assert coloured > 0.5, coloured


def test_package_xml_is_valid_addon_metadata(freecad):
    """FreeCAD's own metadata parser (what the loader and Addon Manager use) accepts package.xml."""
    import xml.dom.minidom
    import ImoldWorkbench
    meta = freecad.Metadata(os.path.join(REPO, "package.xml"))
    assert meta.Name == "iMold" and meta.Version == ImoldWorkbench.__version__
    assert meta.License[0]["name"] in ("LGPL-2.1-or-later", "MIT")
    assert os.path.isfile(os.path.join(REPO, meta.License[0]["file"]))
    assert meta.Maintainer and meta.Maintainer[0]["email"]
    wbs = meta.Content["workbench"]
    assert len(wbs) == 1
    wb = wbs[0]
    assert (wb.Name, wb.Classname, wb.Subdirectory, wb.FreeCADMin) == \
        ("iMold", "ImoldWorkbench", "./", "0.20.0")
    assert wb.supportsCurrentFreeCAD() and meta.supportsCurrentFreeCAD()
    for icon in (meta.Icon, wb.Icon):
        path = os.path.join(REPO, icon)
        assert os.path.isfile(path), path
        xml.dom.minidom.parse(path)  # well-formed SVG
    for name in os.listdir(os.path.join(REPO, "ImoldWorkbench", "Resources", "icons")):
        xml.dom.minidom.parse(os.path.join(REPO, "ImoldWorkbench", "Resources", "icons", name))


def test_recompute_progress_bar_and_cancel(gui):
    c = gui["cancel"]
    starts = c["calls"]["start"]
    # an alpha change re-solves: the solve stage, then (if the solve beat the abort) writing
    assert starts[0][0].startswith("iMold: ") and "3/4 solving the forming map (" in \
        starts[0][0] and starts[0][0].endswith("(Esc cancels)") and starts[0][1] == 0
    assert [t for t, _ in starts[1:]] in ([], [starts[0][0].split(": 3/4")[0] +
                                             ": 4/4 writing the results (Esc cancels)"])
    assert c["calls"]["next"] == 2 and c["calls"]["stop"] == len(starts)
    assert "Invalid" in c["state"] and c["status"].startswith("CANCELLED: ")
    assert "cancelled by the user" in c["status"] and c["stale"]
    assert c["stamp_kept"] and c["facets_kept"] and c["solved_alpha"] == 0.5
    assert c["after_recompute"] == ["Up-to-date"]
