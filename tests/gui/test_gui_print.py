"""The print commands in the real FreeCAD GUI (Xvfb): New print layer (one Undo step, its seven
process layers under it, the conductor drawn on the flat substrate; refused a second time),
one layer's visibility toggled from the tree, Export manufacturing files... into a folder
(every format, the document untouched, the failing part D3 named), Cancel, an unwritable
target and a document without a forming setup (a message, nothing written). Driven by
tests/gui_scripts/gui_probe_print.py on the demo's IME panel (demo/ime_panel.build). Truth:
the files on disk, the document's undo stack and objects, the demo's own check (D3 is put on
a wall on purpose), and the screenshots' pixels. Screenshots in tests/out/test_gui_print/.
"""

import os

import pytest

from gui_probe import run_probe

LAYERS = ["conductor", "dielectric", "bridges", "conductive_adhesive", "structural_adhesive",
          "outline", "fiducials"]
STEM = "Panel_forming_setup"
FILES = sorted(["%s.dxf" % STEM, "%s.svg" % STEM, "%s-proof.pdf" % STEM,
                "%s-placement.csv" % STEM, "%s-dispense.csv" % STEM, "%s-formed.step" % STEM]
               + ["%s-%s.gbr" % (STEM, n) for n in LAYERS if n not in ("dielectric", "bridges")])
HEADS = {".dxf": "  0\nSECTION", ".svg": "<?xml", ".pdf": "%PDF-", ".step": "ISO-10303-21;",
         ".gbr": "G04 iMold print layer", ".csv": ""}


@pytest.fixture(scope="module")
def gui(request):
    return run_probe(request, "print", ["gui_print_layer_top", "gui_print_layers_only",
                                        "gui_print_substrate_only", "gui_print_window"])


def test_commands_in_the_toolbar_and_when_active(gui):
    assert gui["toolbar"] == ["New print layer", "Export manufacturing files..."]
    assert gui["active_new_empty"] is False and gui["active_new"] is True
    assert gui["active_export"] is True and gui["active_new_nosetup"] is False


def test_new_print_layer_is_one_undo_step_with_its_layers(gui):
    new = gui["new"]
    assert new["dialogs"] == [] and new["print_layers"] == 1
    assert new["undo_added"] == 1 and new["undo_name"] == "New print layer"
    assert {"PrintLayer"} | {"PrintLayer_" + n for n in LAYERS} <= set(new["new_objects"])
    assert "print layer 'PrintLayer'" in new["status_bar"]
    layer = gui["layer"]
    assert layer["setup"] and layer["status"] in ("OK", "WARN"), layer
    assert sorted(layer["children"]) == sorted(LAYERS)
    for name, c in layer["children"].items():
        assert c["type"] == "Part::Feature" and c["in_tree_under_layer"], (name, c)
        assert c["visible"] and c["view_visible"], name
    assert gui["undo"] == {"objects_back": True, "print_layers": 0}
    assert gui["redo"]["print_layers"] == 1 and gui["redo"]["children"] == sorted(LAYERS)
    assert gui["redo"]["new_objects"] == new["new_objects"]


def test_a_second_print_layer_is_refused(gui):
    again = gui["new_again"]
    assert again["undo_added"] == 0 and again["objects_added"] == 0
    assert len(again["dialogs"]) == 1 and "already has a print layer" in \
        again["dialogs"][0]["text"]


def test_conductor_lies_on_the_flat_substrate(gui):
    layer = gui["layer"]
    sx0, sy0, sz0, sx1, sy1, sz1 = layer["substrate_bbox"]
    c = layer["children"]["conductor"]
    assert not c["null"] and c["faces"] > 0
    assert c["area"] == pytest.approx(layer["conductor_area"], rel=1e-6)
    x0, y0, z0, x1, y1, z1 = c["bbox"]
    assert sx0 - 1e-6 <= x0 < x1 <= sx1 + 1e-6 and sy0 - 1e-6 <= y0 < y1 <= sy1 + 1e-6
    assert abs(z0 - sz0) < 1e-6 and abs(z1 - sz1) < 1e-6
    # the sheet outline is the substrate's rim
    assert layer["children"]["outline"]["bbox"] == pytest.approx(layer["substrate_bbox"],
                                                                 abs=1e-6)


def test_layer_visibility_toggles_from_the_tree(gui):
    t = gui["toggle"]
    assert t["hidden"] == {"visible": False, "view_visible": False, "conductor_visible": True}
    assert t["shown"] == {"visible": True, "view_visible": True}
    assert t["dialogs"] == []
    assert gui["hide_parent"] == {n: False for n in LAYERS}


def _rgb(path):
    from PIL import Image
    im = Image.open(path).convert("RGB")
    return im.size, list(im.getdata())


def test_screenshots_show_the_conductor_on_the_substrate(gui):
    size, layers = _rgb(gui["layers_png"])
    size2, top = _rgb(gui["top_png"])
    size3, bare = _rgb(gui["substrate_png"])
    assert size == size2 == size3 == (1200, 900)
    cond = [i for i, (r, g, b) in enumerate(layers)
            if abs(r - 222) < 30 and abs(g - 151) < 40 and b < 130]   # conductor orange
    assert len(cond) > 5000, len(cond)
    # where the conductor is, the top view differs from the bare substrate, redder
    changed = [i for i in cond if sum(abs(a - b) for a, b in zip(top[i], bare[i])) > 40
               and top[i][0] > bare[i][0] + 20]
    assert len(changed) > 0.8 * len(cond), (len(changed), len(cond))
    # the substrate's stretch colours fill most of the sheet behind it
    coloured = sum(1 for p in bare if max(p) - min(p) > 60)
    assert coloured > 0.25 * len(bare)
    assert os.path.getsize(gui["window_png"]) > 10000


def test_export_writes_every_file_and_leaves_the_document_alone(gui):
    e = gui["export"]
    assert e["dialogs"] == [] and e["folder_asked"] == [gui["export_folder"]]
    assert e["files"] == FILES and e["returned"] == FILES
    for f, (size, head) in e["heads"].items():
        assert size > 0 and head.startswith(HEADS[os.path.splitext(f)[1]]), (f, head)
    assert e["after"] == e["before"]              # undo stack, objects, touched flags
    assert not e["after"]["touched"] and not e["after"]["doc_touched"]
    assert e["status_bar"].startswith("iMold: %d manufacturing files written to %s"
                                      % (len(FILES), gui["export_folder"]))
    for f in FILES:
        assert "  %s\n" % f in e["report"], f


def test_a_failing_design_still_exports_and_says_what_fails(gui):
    assert gui["check_all_pass"] is False and gui["check_failing"] == ["D3"]
    e = gui["export"]
    assert e["status_bar"].endswith("exported although the design fails its check: "
                                    "component D3")
    assert "component D3: FAIL (tilt" in e["report"]


def test_cancel_does_nothing(gui):
    c = gui["cancel"]
    assert c["dialogs"] == [] and c["after"] == c["before"] and c["report"] == ""


def test_unwritable_target_gives_a_message_and_writes_nothing(gui):
    u = gui["unwritable"]
    assert len(u["dialogs"]) == 1, u["dialogs"]
    text = u["dialogs"][0]["text"]
    assert text.startswith("Export failed, nothing was written") and "export_blocker" in text
    assert u["target_exists"] is False and u["blocker"] == "a regular file\n"
    assert u["out_added"] == [] and u["export_files_after"] == FILES
    assert u["after"] == u["before"]


def test_no_forming_setup_gives_a_message_and_no_dialog(gui):
    n = gui["nosetup"]
    assert gui["active_export_nosetup"] is False      # greyed; a macro or shortcut still gets the message
    assert n["folder_asked"] == [] and n["folder_exists"] is False
    assert len(n["dialogs"]) == 1 and "needs a forming setup" in n["dialogs"][0]["text"]
    assert n["after"] == n["before"]
    assert gui["dialogs_end"] == []
