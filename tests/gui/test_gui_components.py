"""The "Add component" command and task panel in the real FreeCAD GUI (Xvfb): package search,
picking on the formed part and the substrate, the live check, the safe-zone overlay, Suggest
placement, OK + Undo and Cancel; driven by tests/gui_scripts/gui_probe_components.py.
Truth: api.check_placement / api.safe_zone_map at the same spots and the forming map (a picked
sheet point must form back into the clicked 3D point). Screenshots in
tests/out/test_gui_components/."""

import numpy as np
import pytest

from gui_probe import run_probe

PKG = "R_0603_1608Metric"


@pytest.fixture(scope="module")
def gui(request):
    return run_probe(request, "components", ["gui_components_overlay",
                                             "gui_components_overlay_top",
                                             "gui_components_panel", "gui_components_window",
                                             "gui_components_placed", "gui_components_closeup"])


def test_command_in_toolbar_and_menu_active_only_with_results(gui):
    assert gui["toolbar"] == ["Add component"] and "Add component" in gui["menu"]
    assert gui["active_without_setup"] is False
    assert gui["setup_state"] == ["Up-to-date"] and gui["active_with_setup"] is True
    assert gui["panel_open"] and gui["active_while_open"] is False


def test_package_search(gui):
    assert gui["all_packages"] >= 19
    assert gui["filter_0603"] == ["C_0603_1608Metric", "LED_0603_1608Metric",
                                  "NTC_0603_1608Metric", "R_0603_1608Metric"]
    assert gui["filter_led_plcc"] == ["LED_PLCC-2_3528", "LED_PLCC-4_3528", "LED_PLCC-4_5050"]
    par = gui["filter_parametric"]
    assert par["items"] == ["PinHeader_1x06_P2.54mm"] and par["info"].startswith("6 pads")
    assert par["reference"] == "J1"
    assert gui["filter_none"] == {"count": 0, "info": "No package matches the search."}
    c = gui["chosen"]
    assert c["package"] == PKG and c["reference"] == "R1"
    assert c["info"].startswith("2 pads, courtyard ") and c["info"].endswith(" mm")


def test_pick_on_the_formed_part_sets_the_pulled_back_point(gui):
    assert gui["pick_armed"] is True
    p = gui["pick_formed"]
    assert p["picking"] is False and p["selection_left"] == 0       # one-shot, selection cleared
    # the sheet point the panel chose forms into the clicked point
    assert np.allclose(p["mapped_back"], p["clicked"], atol=1e-3)
    # the live check is the API's check there: the wall fails on tilt
    assert p["api_status"] == "FAIL" and any("tilt" in x for x in p["api_reasons"])
    assert p["check"] == "FAIL: " + "; ".join(p["api_reasons"])
    s = gui["pick_substrate"]
    assert s["x"] == pytest.approx(s["expected"][0], abs=1e-4)
    assert s["y"] == pytest.approx(s["expected"][1], abs=1e-4)
    assert gui["click_unarmed_moved"] is False
    assert gui["typed_x"]["x"] == pytest.approx(gui["pick_substrate"]["x"], abs=0.01)
    assert gui["typed_x"]["check"] != gui["wall"]["check"]            # typing re-checks


def test_a_real_mouse_click_on_the_part_picks_too(gui):
    rc = gui["real_click"]
    assert "error" not in rc, rc
    assert rc["under_cursor"] == "FormedMesh" and rc["pick"]["object"] == "FormedMesh"
    assert np.allclose(rc["mapped_back"], rc["pick"]["point"], atol=1e-3)
    # within a pixel or two of the aimed-at point (top view, the dome near x = -20)
    assert np.hypot(rc["pick"]["point"][0] - rc["picked_point"][0],
                    rc["pick"]["point"][1] - rc["picked_point"][1]) < 1.5


def test_safe_zone_overlay_toggled_from_the_panel(gui):
    on = gui["zones_on"]
    assert sorted(on) == ["Formed", "Substrate"]
    truth = gui["zones_truth"]
    for s in on.values():
        assert s["visible"] and s["package"] == PKG and s["rotation"] == 0.0
        assert s["points"] == s["colors"] == truth["points"]
        assert s["passing"] == pytest.approx(truth["passing"], abs=1e-12)
        # what the view draws: one colour per vertex, bound per vertex, several colours
        assert s["coloring"] and s["binding"]["materials"] == s["points"]
        assert "PER_VERTEX_INDEXED" in s["binding"]["bindings"] and s["binding"]["distinct"] > 5
    assert on["Substrate"]["bar_shown"] is True        # its scale in the view's colour bar
    r90 = gui["zones_rot90"]
    assert all(s["rotation"] == 90.0 and s["name"] == on[k]["name"] for k, s in r90.items())
    assert r90["Substrate"]["passing"] == pytest.approx(gui["zones_truth_90"]["passing"])


def test_suggest_placement_moves_to_a_passing_spot(gui):
    s = gui["suggest"]
    res = s["result"]
    assert res is not None and "error" not in res
    assert res["moved_mm"] > 1.0 and "Moved %.2f mm" % res["moved_mm"] in s["suggest_line"]
    moved = np.hypot(res["x"] - gui["wall"]["x"], res["y"] - gui["wall"]["y"])
    assert moved == pytest.approx(res["moved_mm"], abs=1e-6)
    assert s["x"] == res["x"] and s["y"] == res["y"]                  # full precision kept
    assert s["check"] == "PASS" and s["api_status"] == "PASS"


def test_ok_creates_the_component_through_the_api_and_undo_removes_it(gui):
    assert gui["ok_clicked"]
    a = gui["after_ok"]
    assert a["dialogs"] == [] and not a["panel_open"] and a["observer_gone"]
    assert len(a["components"]) == 1
    c = a["components"][0]
    res = gui["suggest"]["result"]
    assert (c["reference"], c["package"], c["value"]) == ("R1", PKG, "10k")
    assert c["x"] == pytest.approx(res["x"], abs=1e-9) and c["y"] == pytest.approx(res["y"],
                                                                                   abs=1e-9)
    assert c["status"] == "PASS" and c["state"] == ["Up-to-date"]
    assert a["undo_added"] == 1 and a["undo_names"][0] == "New component"
    made = [ln for ln in a["recorded"] if "make_component(" in ln]
    assert len(made) == 1 and "reference='R1'" in made[0] and "value='10k'" in made[0]
    assert any("show_safe_zones(" in ln for ln in a["recorded"])
    u = gui["after_undo"]
    assert u["components"] == [] and {"Component", "Component_Sheet"} <= set(u["removed"])
    assert gui["undo_all_names"]


def test_cancel_leaves_the_document_as_it_was(gui):
    assert gui["reopened_checkbox"] is True and gui["reopened_reference"] == "C1"
    c = gui["cancel"]
    assert c["hidden_meanwhile"] == {"Substrate": False, "Formed": False}
    assert gui["cancel_clicked"] and not c["panel_open"] and c["dialogs"] == []
    assert c["names_same"] and c["undo_same"]
    assert c["visible"] == c["visible_before"] and c["rotation"] == {"Substrate": 0.0,
                                                                     "Formed": 0.0}


def test_editing_a_component_starts_from_it_and_writes_the_changes(gui):
    e = gui["edit"]
    st = e["start"]
    assert (st["package"], st["reference"], st["x"], st["y"]) == ("LED_PLCC-4_5050", "D7", 0.0, 0.0)
    assert st["check"].startswith("FAIL")                 # the centre of the part is stretched
    n = e["none"]               # a 5050 LED passes nowhere on this part: said, nothing moved
    assert "no passing location" in n["suggestion"]["error"] and not n["moved"]
    assert n["line"].startswith("No placement found: no passing location on the sheet")
    s = e["suggestion"]         # an 0402 does
    assert gui["edit_ok_clicked"] and s is not None and "error" not in s, s
    a = e["after"]
    assert (a["x"], a["y"], a["rotation"]) == pytest.approx((s["x"], s["y"], s["rotation"]))
    assert a["status"] == "PASS" and a["reference"] == "D7"
    assert a["package"] == "R_0402_1005Metric"
    # one step for the edit; before it, the overlay (shown when the panel opened) followed the
    # panel's package: 5050, then 0402 (two package changes close together may land in one
    # deferred overlay update under load: one or two steps)
    names = e["undo_names"]
    assert names[0] == "Edit component" and names[1:] in (["Show safe zones"],
                                                          ["Show safe zones"] * 2), names
    assert e["dialogs"] == []
    assert len(e["components"]) == 1                      # edited, not added
