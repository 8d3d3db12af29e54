"""The forming-setup task panel with FreeCAD's own fields, the iMold preference page and the
precision of Alpha/Tolerance, in the real FreeCAD GUI (Xvfb).

Driven by tests/gui_scripts/gui_probe_setup_panel.py with a private XDG_CONFIG_HOME (FreeCAD's
user.cfg) and materials file, so the user's preferences and materials are never touched.
Screenshots: tests/out/test_gui_setup_panel/.
"""

import os
import shutil

import pytest

from gui_probe import REPO, run_probe

OUT = os.path.join(REPO, "tests", "out", "test_gui_setup_panel")


@pytest.fixture(scope="module")
def gui(request):
    cfg = os.path.join(OUT, "config")
    shutil.rmtree(cfg, ignore_errors=True)
    mats = os.path.join(OUT, "materials.json")
    if os.path.exists(mats):
        os.remove(mats)
    return run_probe(request, "setup_panel",
                     ["setup_panel_margin0", "setup_panel_picked", "setup_preferences_page"],
                     env={"XDG_CONFIG_HOME": cfg, "IMOLD_MATERIALS_FILE": mats})


def test_new_setup_command_uses_preferences(gui):
    n = gui["new_setup"]
    assert n["dialogs"] == [] and n["state"] == ["Up-to-date"]
    assert (n["mesh_size"], n["margin"], n["material"]) == (4.0, 15.0, "PC-test")
    assert (n["alpha"], n["thickness"]) == (0.41, 1.0)       # the material record's


def test_property_editor_shows_significant_digits(gui):
    pe = gui["property_editor"]
    assert pe["Alpha"].rstrip("0") == "0.2143"
    assert float(pe["Tolerance"]) == 1e-8 and pe["Tolerance"].rstrip("0").endswith("1")
    assert pe["MeshSize"] == "4.00 mm"          # lengths keep FreeCAD's unit display


def test_fields_are_freecad_widgets_with_expressions(gui):
    classes = gui["widget_classes"]
    for name in ("Alpha", "MeshSize", "Margin", "SheetWidth", "SheetHeight", "SheetThickness"):
        assert classes[name] == "Gui::QuantitySpinBox", name
    assert gui["binding_errors"] == {}
    assert {"Alpha", "Margin", "MeshSize", "SheetThickness"} <= set(gui["bound"])


def test_margin_zero_refused_next_to_the_field_before_recompute(gui):
    m = gui["margin0"]
    assert m["errors"]["Margin"] == "Margin must be > 0 when FrameMode is Margin"
    assert [k for k, v in m["errors"].items() if v] == ["Margin"]
    assert m["accepted"] is False and m["dialog_open"]
    assert [d["text"] for d in m["dialogs"]] == [
        "Cannot apply: FormingSetup property Margin = 0.0 must be > 0 when FrameMode is Margin"]
    assert m["margin"] == 15.0 and m["undo_added"] == 0
    assert os.path.isfile(m["png"])


def test_units_typed_and_bad_text_named(gui):
    assert gui["mesh_abc"]["text"] == "abc"
    assert gui["mesh_abc"]["error"] == "Mesh size 'abc' is not a number or a quantity"
    # a mass in a length field: FreeCAD 0.20's field takes no key that makes it one (1.0's
    # takes it); the panel names what the field holds either way
    kg = gui["thickness_kg"]
    if kg["text"] == "5 kg":
        assert kg["error"] == "Sheet thickness '5 kg' is not a length"
    else:
        assert kg["error"] == "Sheet thickness '%s' is not a number or a quantity" % kg["text"]
    t = gui["typed"]
    assert (t["margin"], t["mesh"]) == (20.0, 3.5)          # "2 cm", "3.5 mm"
    assert not any(t["errors"].values())


def test_material_library_sets_alpha_and_thickness(gui):
    assert gui["materials"] == ["PETG", "PC-test", "Custom"]
    assert gui["petg_alpha"] == 0.2143
    assert (gui["pc_alpha"], gui["pc_thickness"]) == (0.41, 1.0)
    assert gui["after_alpha_edit"] == {"material": "Custom", "alpha": 0.3}


def test_base_face_picked_in_the_view(gui):
    assert gui["picking"] == {"mold_visible": True, "formed_visible": False}
    assert gui["wrong_pick"] == "Pick a face of the mold 'Mold' (you picked FormedMesh.Facet3)"
    k = gui["base_face_index"]
    p = gui["picked"]
    assert p["field"] == "Face%d" % (k + 1) and p["value"] == k and p["error"] == ""
    assert not p["button_down"] and not p["mold_visible"]    # visibility restored


def test_ok_writes_one_undo_step_and_recomputes(gui):
    assert gui["values"] == {"Material": "Custom", "Alpha": 0.3, "MeshSize": 3.5,
                             "Margin": 20.0, "BaseFace": gui["base_face_index"]}
    assert list(gui["values"])[:2] == ["Material", "Alpha"]   # Custom first, then its alpha
    a = gui["after_ok"]
    assert gui["accepted"] is True and not a["dialog_open"] and a["dialogs"] == []
    assert (a["margin"], a["mesh"], a["alpha"], a["material"]) == (20.0, 3.5, 0.3, "Custom")
    assert a["base_face"] == gui["base_face_index"] and a["solved_alpha"] == 0.3
    assert "Up-to-date" in a["state"] and a["stamp_changed"]
    assert a["undo"] == ["Edit forming setup", "New forming setup"]
    assert gui["after_undo"] == {"margin": 15.0, "base_face": -1, "alpha": 0.41,
                                 "material": "PC-test"}


def test_expression_bound_in_the_panel(gui):
    e = gui["expression"]
    assert e["dialog"] and e["engine"] == {"Margin": "Skirt * 2"}
    assert e["margin_values"] is False           # a bound field is not written as a number
    assert e["accepted"] and e["margin"] == 18.0 and "Up-to-date" in e["state"]


def test_cancel_takes_back_expressions_and_edits(gui):
    c = gui["cancel"]
    assert c["dialog"] and c["engine_during"] == {"Margin": "Skirt * 2", "MeshSize": "Skirt / 3"}
    assert c["engine_after"] == {"Margin": "Skirt * 2"}
    assert c["mesh"] == 3.5 and c["sheet_width"] == 0.0
    assert c["undo_added"] == 0 and not c["dialog_open"]


def test_recompute_failure_rolls_back(gui):
    rb = gui["rollback"]
    assert not any(rb["errors"].values())          # nothing the panel itself could refuse
    assert rb["accepted"] is False and rb["dialog_open"]
    assert len(rb["dialogs"]) == 1
    text = rb["dialogs"][0]["text"]
    assert "previous values are restored" in text and "not larger than the mold's footprint" \
        in text, text
    assert (rb["frame_mode"], rb["sheet_width"]) == ("Margin", 0.0)
    assert "Invalid" not in rb["state"] and rb["stamp_kept"] and rb["undo_added"] == 0


def test_preference_page(gui):
    p = gui["prefs_page"]
    assert p["dialog_class"] == "Gui::Dialog::DlgPreferencesImp"
    assert "iMold" in p["groups"] and p["page_found"]
    assert p["loaded_mesh"] == 4.0                 # loadSettings read the stored value
    assert os.path.isfile(p["png"])
    assert gui["prefs_after"] == {"MeshSize": 2.5, "Margin": 18.0, "ColorMap": "Viridis",
                                  "ColorRangeAuto": False, "ColorRangeMax": 1.8,
                                  "TraceStrainLimit": 0.35}
