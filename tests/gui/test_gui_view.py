"""The view of a design in the real FreeCAD GUI (Xvfb): the screen colour bar replacing the legend
objects, the colour field and range of a setup, hover values in the status bar, the setup's
group in the tree, two setups on one mold, and an 0.1.0 file's legend objects tidied away.

Driven by tests/gui_scripts/gui_probe_view.py; screenshots in tests/out/test_gui_view/.
Truth comes from the stored map (areas on the part and the sheet, its stretches), computed in
the probe apart from the code under test.
"""

import re

import numpy as np
import pytest

from gui_probe import run_probe

COLOR_TOL = 1e-6          # colours written from float64 values (before any save)
SAVED_TOL = 1.0 / 255     # a saved colour list keeps 8 bits per channel


@pytest.fixture(scope="module")
def gui(request):
    return run_probe(request, "view", ["view_areal", "view_thickness", "view_strain",
                                       "view_window", "view_legacy"])


def test_no_legend_objects_but_a_bar_per_result(gui):
    assert "App::Annotation" not in gui["types"]
    assert gui["types"].count("Mesh::Feature") == 2             # the two result meshes only
    assert gui["legend_links"] == [True, True]
    bar = gui["bar"]
    assert bar["keys"] == ["setup:FormingSetup", "traces"]
    assert bar["titles"][0] == "FormingSetup: areal stretch" and bar["units"][0] == "part / sheet"
    lo, hi = gui["areal_truth"]
    assert bar["lo"][0] == pytest.approx(lo, rel=1e-6) and bar["hi"][0] == pytest.approx(hi, rel=1e-6)
    ticks = bar["ticks"][0]
    assert ticks[0] == [0.0, "%.2f" % lo] and ticks[-1] == [1.0, "%.2f" % hi]
    for pos, text in ticks[1:-1]:                               # round values where they are
        assert pos == pytest.approx((float(text) - lo) / (hi - lo), abs=1e-9)
    # the trace bar: 0 to the example ink's 35 % limit
    assert bar["units"][1] == "%" and bar["hi"][1] == pytest.approx(35.0)
    assert bar["ticks"][1][-1] == [1.0, "35 limit"]
    # the bar stays fixed on the screen: the same bars after an offscreen render at 1200 x 900
    assert gui["bar_after_shot"]["keys"] == bar["keys"]


def test_bar_pixels_run_from_red_at_the_top_to_blue_at_the_bottom(gui):
    px = np.array(gui["bar_pixels"], dtype=float)
    assert len(px) > 150
    top, bottom = px[:5].mean(axis=0), px[-5:].mean(axis=0)
    assert top[0] > 200 and top[2] < 60, top            # red
    assert bottom[2] > 200 and bottom[0] < 60, bottom   # blue
    # hue goes monotonically through yellow, green, cyan: red falls, blue rises downwards
    assert np.all(np.diff(px[:, 2]) >= -3) and np.all(np.diff(px[:, 0]) <= 3)
    tr = np.array(gui["bar_pixels_traces"], dtype=float)
    assert tr[:5, 0].mean() > 200 and tr[:5, 1].mean() < 60       # red at the limit
    assert tr[-5:, 1].mean() > 150 and tr[-5:, 0].mean() < 60     # green at 0


def test_colour_field_thickness_and_ranges(gui):
    assert gui["view_properties"] == ["ColorField", "ColorMap", "ColorRangeAuto",
                                      "ColorRangeMin", "ColorRangeMax", "ShowColorBar"]
    assert gui["fields"] == ["Areal stretch", "Max principal stretch", "Thickness ratio",
                             "Thickness", "Max strain"]
    t = gui["thickness"]
    assert t["max_color_err"] < COLOR_TOL and t["substrate_err"] < COLOR_TOL
    assert t["touched"] == [False, False]                 # colours are display: no recompute
    assert t["bar"]["titles"][0] == "FormingSetup: thickness" and t["bar"]["units"][0] == "mm"
    assert t["bar"]["lo"][0] == pytest.approx(t["lo"]) and t["bar"]["hi"][0] == pytest.approx(t["hi"])
    # a manual range starts where the automatic one was, then follows the properties
    assert gui["manual_start"] == pytest.approx([t["lo"], t["hi"]])
    m = gui["manual"]
    assert m["max_color_err"] < COLOR_TOL
    assert m["bar"]["lo"][0] == 0.3 and m["bar"]["hi"][0] == 0.8
    assert [x[1] for x in m["bar"]["ticks"][0]] == ["0.30", "0.4", "0.5", "0.6", "0.7", "0.80"]
    # max <= min: one line in the report view, the automatic range shown, no dialog
    b = gui["bad_range"]
    assert b["report"] and b["dialogs"] == []
    assert b["max_color_err"] < COLOR_TOL and b["bar"]["hi"][0] == pytest.approx(t["hi"])
    assert gui["strain_viridis_err"] < COLOR_TOL and gui["strain_auto_err"] < COLOR_TOL
    assert gui["strain_bar"]["units"][0] == "%"
    assert gui["strain_bar"]["titles"][0] == "FormingSetup: max strain"


def test_undo_recompute_and_reopen_keep_the_field(gui):
    u = gui["undo"]
    assert u["changed_before_undo"] > 0.1                 # the field change did recolour
    assert u["field"] == "Max strain" and u["err"] < COLOR_TOL
    assert gui["after_recompute_err"] < COLOR_TOL         # the recompute kept the view's field
    r = gui["reopened"]
    assert r["field"] == "Max strain" and r["cmap"] == "Viridis"
    assert r["err"] <= SAVED_TOL
    assert r["bar"]["titles"][0] == "FormingSetup: max strain"


def _numbers(text, label):
    m = re.search(label + r" \(([-\d.]+), ([-\d.]+)(?:, ([-\d.]+))?\) mm", text)
    return [float(x) for x in m.groups() if x is not None]


def test_hover_shows_the_values_at_the_point(gui):
    h = gui["hover"]
    truth = h["truth"]
    for name in ("part", "sheet"):
        c = h[name]
        assert c["info_object"] == ("FormedMesh" if name == "part" else "SubstrateMesh")
        assert c["status"] == c["text"] and c["text"].startswith("FormingSetup: areal stretch ")
        # the thinnest triangle's centroid was pointed at: its stretches and thickness
        l1, l2 = truth["stretch"]
        assert "stretches %.3f x %.3f" % (l1, l2) in c["text"]
        assert "areal stretch %.3f" % (l1 * l2) in c["text"]
        assert "thickness %.3f mm" % truth["thickness_mm"] in c["text"]
        part, sheet = _numbers(c["text"], "part"), _numbers(c["text"], "sheet")
        # the pixel picked lies within a pixel's width of the centroid
        assert np.allclose(part, truth["part"], atol=1.5) and np.allclose(sheet, truth["sheet"],
                                                                          atol=1.5)
        # and the other surface's point is the map of the picked one (to the 0.01 mm printed)
        if name == "part":
            assert np.allclose(part, c["pick"], atol=0.006)
            assert np.allclose(sheet, c["pick_truth"]["sheet"], atol=0.006)
        else:
            assert np.allclose(sheet, c["pick_truth"]["sheet"], atol=0.006)
            assert np.allclose(part, c["pick_truth"]["part"], atol=0.006)
    # a real mouse move goes through the view's event callback; off the part it clears
    mm = h["mouse_move"]
    assert mm["widget"] is not None and mm["status"].startswith("FormingSetup: areal stretch ")
    assert not mm["status_off"].startswith("FormingSetup:")
    # no lag: a handled move costs a pick and a lookup
    assert h["ms_median"] < 10.0, h


def test_tree_groups_the_setup(gui):
    names = gui["expected_names"]
    claimed = gui["claimed"]
    assert claimed[:2] == names["meshes"]
    for key in ("sketch", "ink", "report"):
        assert names[key] in claimed, key
    assert [n for n in claimed if n in names["traces"]] == names["traces"]
    assert gui["trace_children"] == [[m] for m in names["markers"]]
    assert gui["tree_setup"][:2] == ["FormingSetup_FormedMesh", "FormingSetup_SubstrateMesh"]
    assert "SubstrateSketch" in gui["tree_setup"] and "CornerCrossing" in gui["tree_setup"]
    assert gui["tree_trace"] == ["CornerCrossing hot spots"]
    d = gui["drop"]
    assert d == {"can_mesh": False, "can_sketch": True, "can_substrate_sketch": False,
                 "linked": True, "placed": True, "claimed": True}


def test_two_setups_on_one_mold_show_one(gui):
    t = gui["two_setups"]
    assert t["after_second"] == [[False, False, False], [True, True, True]]
    assert t["bar_keys"][0] == "setup:FormingSetup001"
    assert t["after_show_first"] == [[True, True, True], [False, False, False]]
    assert t["bar_keys_first"][0] == "setup:FormingSetup"
    assert t["after_hide_first"] == [[False, False, False], [False, False, False]]
    assert t["bar_keys_none"] == ["traces"]
    # the ShowColorBar view property hides that setup's bar only
    assert gui["bar_off_keys"] == ["traces"]
    assert gui["bar_on_keys"] == ["setup:FormingSetup", "traces"]


def test_calibration_residuals_get_a_bar_in_mm(gui):
    r = gui["residual_bar"]
    assert r["keys"][-1] == "residuals" and r["unit"] == "mm"
    assert r["hi"] == pytest.approx(0.2)


def test_old_file_legend_objects_are_removed_on_opening(gui):
    old = gui["legacy"]
    assert old["before"] == {"annotations": 3, "legend_link": True}   # the fixture had them
    assert old["annotations"] == [] and old["legend_meshes"] == []
    assert old["links"] == [True, True] and old["report"]
    assert old["bar"]["keys"][0] == "setup:FormingSetup"
