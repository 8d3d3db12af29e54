"""Material calibration in the real FreeCAD GUI (Xvfb): "Insert calibration mold" (hemisphere,
STEP export), "Export print pattern" (DXF/SVG/CSV), "Calibrate material" on scans synthesized
at alpha* = 0.31 with 0.05 mm noise (fit, residual map, save material), and the saved material
picked up by forming setups. Also the failure paths a user meets: bad output paths, a clamp
frame smaller than the mold, failed inserts leaving nothing behind, refits, built-in and
existing material names, the residual map's colours after save and reopen, and a panel whose
document was closed.

Needs the addon installed (`bash tools/install.sh`). The GUI run is driven by
tests/gui_scripts/gui_probe_calibration.py; output (screenshots, files) goes to
tests/out/test_gui_calibration/.
"""

import json
import os

import pytest

from gui_probe import REPO, run_probe

OUT = os.path.join(REPO, "tests", "out", "test_gui_calibration")
ALPHA_TRUE = 0.31
NOISE = 0.05
MATERIAL = "PETG test 0.31"


@pytest.fixture(scope="module")
def gui(request):
    os.makedirs(OUT, exist_ok=True)
    mat_file = os.path.join(OUT, "user_materials.json")
    if os.path.exists(mat_file):
        os.remove(mat_file)
    result = run_probe(request, "calibration", ["gui_calibration_view", "gui_calibration_window",
                                                "gui_calibration_reopen"],
                       env={"IMOLD_MATERIALS_FILE": mat_file, "IMOLD_GUI_WATCHDOG": "240"},
                       timeout=300)
    result["_materials_path"] = mat_file
    return result


def test_commands_in_toolbar_and_menu(gui):
    names = ["Insert calibration mold", "Export print pattern", "Calibrate material"]
    assert gui["toolbar"] == names
    assert all(n in gui["menu"] for n in names)


def test_each_command_has_its_own_icon(gui):
    import xml.dom.minidom
    files = gui["icon_files"]
    assert len(set(files.values())) == 3, files
    assert os.path.basename(files["Imold_ExportPrintPattern"]) == "PrintPattern.svg"
    for path in files.values():
        xml.dom.minidom.parse(path)
    t = gui["toolbar_icons"]
    assert t == {"count": 3, "null": 0, "distinct_pairs": True}


def test_calibrate_without_mold_is_greyed_out(gui):
    c = gui["calibrate_empty"]
    assert c["active"] == {"Imold_InsertCalibrationMold": True,
                           "Imold_ExportPrintPattern": False, "Imold_CalibrateMaterial": False}
    assert not c["panel_open"] and c["dialogs"] == []
    assert gui["parametric"]["active_after_insert"] == {"Imold_ExportPrintPattern": True,
                                                        "Imold_CalibrateMaterial": True}


def test_inserted_mold_is_parametric(gui):
    """The panel's mold is a CalibrationMold whose sizes are properties with tooltips; an edit
    rebuilds it (one Undo step each), a size that does not fit leaves the solid and says why in
    one report-view line, and Undo brings the inserted sizes back."""
    p = gui["parametric"]
    assert p["type"] == "Imold::CalibrationMold" and p["typeid"] == "Part::FeaturePython"
    assert p["radius"] == 35.0 and p["plate"] == 140.0 and p["hidden_base"]
    assert p["drawn"] and p["view_proxy"] == "ViewProviderCalibrationMold"
    assert len(p["tips"]) == 12 and all(len(t) > 20 for t in p["tips"].values()), p["tips"]
    e, b, u = p["edit"], p["bad"], p["undone"]
    assert e["status"] == "OK" and e["params"]["radius"] == 30.0
    assert e["volume"] == pytest.approx(p["expected_volume_r30"], rel=1e-6)
    assert b["status"].startswith("ERROR: the hemisphere") and b["params"]["radius"] == 30.0
    assert b["volume"] == pytest.approx(e["volume"], rel=1e-12) and "Invalid" not in b["state"]
    lines = [ln for ln in b["report"].splitlines() if ln.strip()]
    assert len(lines) == 1 and "calibration mold" in lines[0] and "does not fit" in lines[0]
    assert "Traceback" not in b["report"] and b["dialogs"] == []
    assert p["undo_added"] == 2
    assert u["radius"] == 35.0 and u["volume"] == pytest.approx(u["vol0"], rel=1e-9)
    r = gui["reopen_mold"]
    assert r["type"] == "Imold::CalibrationMold" and r["status"] == "OK"
    assert r["drawn"] and r["view_proxy"] == "ViewProviderCalibrationMold"
    assert r["vol_saved"] == pytest.approx(u["vol0"], rel=1e-9)
    assert r["vol_edit"] == pytest.approx(p["expected_volume_r30"], rel=1e-6)


def test_insert_mold_panel(gui):
    assert gui["insert_open"]
    assert {"base", "top", "height", "plate"} <= set(gui["insert_fields"])
    assert "radius" not in gui["insert_fields"]
    assert "radius" in gui["insert_fields_hemisphere"] and "base" not in gui["insert_fields_hemisphere"]
    assert gui["default_radius"] == 50.0
    # radius 120 on a 200 mm plate: refused with the kit's reason, nothing inserted, panel stays
    assert gui["insert_bad_clicked"]
    b = gui["insert_bad"]
    assert b["objects"] == 0 and b["panel_open"]
    assert len(b["dialogs"]) == 1 and "does not fit" in b["dialogs"][0]["text"]


def test_insert_mold_bad_step_path_changes_nothing(gui):
    """A folder (named x.step, or with no extension) or a missing folder as the STEP path is
    refused before anything happens, in plain words (no temporary file name); pressing OK again
    does not stack a mold. A failure after the mold entered the document takes it out again,
    Undo entry included."""
    b = gui["insert_bad_step"]
    for key in ("folder_named_step", "folder_named_step_again", "folder", "missing_folder",
                "late_failure"):
        c = b[key]
        assert c["objects"] == 0 and c["undo_added"] == 0 and c["panel_open"], (key, c)
        assert len(c["dialogs"]) == 1, (key, c)
        assert ".tmp" not in c["dialogs"][0]["text"], (key, c)
    for key in ("folder_named_step", "folder_named_step_again", "folder"):
        assert "is a folder" in b[key]["dialogs"][0]["text"], b[key]
    assert "folder does not exist" in b["missing_folder"]["dialogs"][0]["text"]
    assert "forced failure" in b["late_failure"]["dialogs"][0]["text"]
    assert not b["folder_step_written"]       # no <folder>.step written next to the folder


def test_insert_mold_creates_solid_and_step(gui):
    assert gui["insert_clicked"]
    i = gui["insert"]
    assert i["dialogs"] == [] and not i["panel_open"]
    assert i["objects"] == 1 and i["kind"] == "hemisphere"
    # one mold, one Undo entry, and the status bar says so (the earlier error is gone)
    assert i["undo_added"] == ["Insert calibration mold"]
    assert "inserted the hemisphere calibration mold" in i["status"], i["status"]
    assert i["params"]["radius"] == 35.0 and i["params"]["plate"] == 140.0
    assert i["volume"] == pytest.approx(i["expected_volume"], rel=1e-6)
    assert i["bbox"] == pytest.approx([-70, -70, 0, 70, 70, 6 + 35], abs=1e-6)
    assert i["step_exists"] and i["step_solids"] == 1
    assert i["step_volume"] == pytest.approx(i["expected_volume"], rel=1e-5)


def test_export_pattern_refuses_before_writing(gui):
    b = gui["pattern_bad"]
    assert len(b["folder"]["dialogs"]) == 1 and "is a folder" in b["folder"]["dialogs"][0]["text"]
    assert not b["folder"]["written"]          # no <folder>.dxf next to the folder
    # a 100 x 100 frame for a 140 mm plate: the calibration's check and message, nothing written
    s = b["small_frame"]
    assert s["written"] == [] and s["panel_open"] and len(s["dialogs"]) == 1
    text = s["dialogs"][0]["text"]
    assert text.startswith("Cannot export the print pattern: ")
    cal = gui["calibrate_small_frame"]["dialogs"][0]["text"]
    assert cal.startswith("Calibration failed: ")
    assert text.split(": ", 1)[1] == cal.split(": ", 1)[1] == \
        "sheet 100 x 100 mm is not larger than the mold's footprint 140 x 140 mm"


def test_export_pattern(gui):
    assert gui["pattern_clicked"]
    p = gui["pattern"]
    assert p["dialogs"] == [] and not p["panel_open"] and p["objects"] == 0
    assert p["status"].startswith("iMold: print pattern (8281 nodes"), p["status"]
    assert p["exists"] == {".dxf": True, ".svg": True, ".csv": True}
    # footprint 140 mm + a band of 10 pitches (20 mm) each side at 2 mm: 91 x 91 nodes
    assert p["nodes"] == 91 * 91 == p["csv_rows"]
    assert p["csv_header"] == ["id", "x", "y"]
    assert p["csv_extent"] == pytest.approx([-90, 90, -90, 90])
    import ezdxf
    msp = ezdxf.readfile(os.path.join(OUT, "grid.dxf")).modelspace()
    assert len(msp.query('LINE[layer=="GRID"]')) == 2 * 91
    # every 10th index of -45..45: -40..40
    assert len(msp.query('CIRCLE[layer=="FIDUCIALS"]')) == 9 * 9


def test_export_pattern_for_plain_solid(gui):
    """A 60 x 40 box at (10..70, 5..45): footprint centre (40, 25), margin 20 -> frame
    (-10, 90, -15, 65); at 5 mm pitch the grid stays one pitch inside the frame."""
    assert gui["box_frame_default"] == ["Margin", 20.0]
    assert gui["box_pattern_clicked"]
    b = gui["box_pattern"]
    assert b["dialogs"] == []
    assert [os.path.basename(p) for p in b["written"]] == ["box_grid.dxf", "box_grid.csv"]
    assert b["nodes"] == 19 * 15
    assert b["extent"] == pytest.approx([-5, 85, -10, 60])


def test_calibrate_panel_takes_setup_options(gui):
    f = gui["from_setup"]
    assert f["mold"] == gui["insert"]["name"] and f["closed"]
    assert (f["frame"], f["margin"], f["mesh_size"], f["boundary"]) == \
        ("Margin", 20.0, 4.5, "clamped")
    # only the solid is offered as a mold: no forming setup, no mesh
    assert f["molds_offered"] == [gui["insert"]["name"]]


def test_bad_calibration_input_is_refused(gui):
    """The whole pattern as 'before' without the option: ids in one file only -> a message
    naming the problem; no object, no undo step, panel stays open."""
    assert gui["calibrate_open"] and gui["calibrate_bad_clicked"]
    assert gui["calibrate_mold_preselected"] == gui["insert"]["name"]
    assert gui["calibrate_frame_default"] == "SheetSize"
    b = gui["calibrate_bad"]
    assert b["panel_open"] and not b["result"]
    assert b["objects"] == 0 and b["undo_added"] == 0
    assert len(b["dialogs"]) == 1
    text = b["dialogs"][0]["text"]
    assert "Calibration failed" in text and "before" in text.lower(), text
    d = gui["calibrate_after_folder"]
    assert len(d) == 1 and "after CSV path is a folder" in d[0]["text"], d
    c = gui["calibrate_small_frame"]
    assert c["objects"] == 0 and c["undo_added"] == 0 and len(c["dialogs"]) == 1


def test_fit_recovers_alpha(gui):
    assert gui["synth"]["finite"] and gui["synth"]["nodes"] == 45 * 45
    assert gui["fit_dialogs"] == []
    f = gui["fit"]
    assert f is not None
    print("fitted alpha %.4f +- %.4f, RMS %.4f mm, max %.4f mm, %d nodes"
          % (f["alpha"], f["alpha_std"], f["rms_mm"], f["max_mm"], f["n_nodes"]))
    assert abs(f["alpha"] - ALPHA_TRUE) < 0.02
    assert f["n_nodes"] == 45 * 45
    expected = NOISE * 3 ** 0.5
    assert f["rms_mm"] == pytest.approx(expected, rel=0.2)
    assert 0 < f["alpha_std"] < 0.02
    assert f["warnings"] == []
    assert "alpha = %.4f" % f["alpha"] in gui["summary"] and "RMS" in gui["summary"]
    assert gui["save_enabled"]
    assert gui["refit"]["alpha"] == pytest.approx(f["alpha"], abs=1e-9)


def test_residual_map_object(gui):
    res = gui["residuals"]
    assert len(res) == 1
    o = res[0]
    n = gui["fit"]["n_nodes"]
    assert o["is_mesh"] and o["residual_map"] and o["type"] == "Mesh::FeaturePython"
    assert o["visible"] and o["coloring"]
    assert not o["touched"]
    assert o["facets"] == 8 * n and o["colors"] == 8 * n   # one coloured octahedron per node
    assert o["points"] == 6 * n
    # the 3D view really binds one colour per facet
    assert o["binding"]["materials"] == 8 * n and "PER_FACE" in o["binding"]["bindings"]
    assert o["binding"]["distinct"] > 5
    # later fits replaced the map instead of adding a copy
    assert gui["refit"]["residual_objects"] == 1


def test_refits_replace_the_panels_residual_map(gui):
    """Three more fits in the same panel: each time exactly one residual map, the one the
    panel tracks, named in the summary; a fit with warnings still reports in the status bar."""
    fits = gui["refits"]
    assert len(fits) == 3
    for f in fits:
        assert len(f["panel_objects"]) == 1 and f["in_doc"] == f["panel_objects"], f
        assert f["tracked_exist"] and f["summary_has_map"] and f["dialogs"] == [], f
        assert f["status"].startswith("iMold: calibration: alpha = "), f["status"]
    assert fits[0]["warnings"] == fits[1]["warnings"] == 0
    assert fits[2]["warnings"] >= 1 and "warning(s)" in fits[2]["status"]


def test_residual_colours_after_reopen(gui):
    o = gui["reopen"]
    n = gui["fit"]["n_nodes"]
    assert o["residual_map"] and o["facets"] == 8 * n and o["colors"] == 8 * n
    assert o["coloring"]
    assert o["binding"]["materials"] == 8 * n and "PER_FACE" in o["binding"]["bindings"], o
    assert o["binding"]["distinct"] > 5
    size, frac, blue, warm = _image_stats(gui["reopen_png"])
    assert blue > 2000 and warm > 20, (blue, warm)


def test_builtin_material_name_asks_first(gui):
    no = gui["save_builtin_no"]
    assert len(no["dialogs"]) == 1 and "built-in" in no["dialogs"][0]["text"]
    assert no["saved"] is None and not no["file_exists"]
    yes = gui["save_builtin_yes"]
    assert len(yes["dialogs"]) == 1 and "built-in" in yes["dialogs"][0]["text"]
    assert yes["saved"]["name"] == "PETG" and yes["file"] == ["PETG"]
    assert "replaces the built-in" in yes["summary"] and "replaces the built-in" in yes["status"]


def test_existing_material_name_points_to_the_checkbox(gui):
    assert gui["save_first"]["dialogs"] == [] and gui["save_first"]["saved"]["name"] == MATERIAL
    d = gui["save_existing"]["dialogs"]
    assert len(d) == 1, d
    assert "Replace an existing user material" in d[0]["text"] and "overwrite=True" not in \
        d[0]["text"], d


def test_panel_outliving_its_document(gui):
    """The document is closed while a Calibrate panel is open: Fit alpha (or OK) says so and
    closes the panel; no traceback."""
    for how in ("fit", "ok"):
        c = gui["lost_document"][how]
        assert c["opened"] and c["open_after_close"], c
        assert c["errors"] == [] and "Traceback" not in c["report"], c
        assert len(c["dialogs"]) == 1 and "was closed" in c["dialogs"][0]["text"], c
        assert not c["panel_open"], c


def test_material_saved_and_usable(gui):
    # the fit showed FreeCAD's progress bar, one step per objective evaluation, and closed it
    pr = gui["fit_progress"]
    assert pr["started"] == 1 and pr["stopped"] == 1 and pr["steps"] >= 11, pr
    c = gui["calibrate_ok"]
    assert gui["calibrate_ok_clicked"] and c["dialogs"] == [] and not c["panel_open"]
    alpha = gui["refit"]["alpha"]
    assert c["saved"]["name"] == MATERIAL and c["saved"]["alpha"] == pytest.approx(alpha)
    mats = gui["materials_file"]["materials"]
    assert [m["name"] for m in mats] == [MATERIAL]
    m = mats[0]
    assert m["alpha"] == pytest.approx(alpha) and m["thickness_mm"] == 0.5
    assert m["provenance"]["rms_mm"] == pytest.approx(gui["fit"]["rms_mm"], rel=0.05)
    assert m["provenance"]["sheet"] == [200.0, 200.0]
    with open(gui["_materials_path"]) as fh:
        assert json.load(fh)["materials"][0]["name"] == MATERIAL
    # existing setup: the Material list gained the new entry; choosing it sets Alpha
    assert MATERIAL not in gui["setup_materials_before"]
    assert MATERIAL in gui["setup_materials_after"]
    assert gui["setup_alpha"] == pytest.approx(alpha)
    assert gui["setup_thickness"] == pytest.approx(0.5)
    assert gui["new_setup"] == {"material": MATERIAL, "alpha": pytest.approx(alpha)}
    assert MATERIAL in gui["library_names"] and "PETG" in gui["library_names"]


def test_undo_steps_and_recorded_macro(gui):
    u = gui["undo_names"]
    # PETG (confirmed), the test material; five fits; one insert (the failed ones left none)
    assert u[:7] == ["Save material"] * 2 + ["Calibrate material"] * 5, u
    assert u.count("Insert calibration mold") == 1
    rec = "\n".join(gui["recorded"])
    assert "imold_api.make_calibration_mold('hemisphere'" in rec
    assert ".export_step(" in rec and "imold_api.make_print_pattern(" in rec
    assert "imold_api.calibrate(" in rec and "allow_unmatched_before=True" in rec
    assert "imold_api.show_residuals(" in rec and "imold_api.save_material('%s'" % MATERIAL in rec
    assert gui["replay_alpha"] == pytest.approx(gui["fit"]["alpha"], abs=1e-9)


def _image_stats(path):
    """(size, fraction of non-white pixels, blue-ish pixels, red/yellow-ish pixels): the
    residual colour map runs blue (0) -> red (max); the grey mold and a green selection
    highlight count as neither."""
    from PIL import Image
    im = Image.open(path).convert("RGB")
    px = list(im.getdata())
    drawn = [p for p in px if min(p) < 245]
    blue = sum(1 for r, g, b in drawn if b - r > 80)
    warm = sum(1 for r, g, b in drawn if r - b > 80)
    return im.size, len(drawn) / len(px), blue, warm


def test_screenshot_shows_mold_and_residuals(gui):
    print("screenshots:", gui["view_png"], gui["window_png"])
    size, frac, blue, warm = _image_stats(gui["view_png"])
    assert size == (1200, 900)
    assert frac > 0.05, frac           # the mold covers a real part of the view
    # coloured residual markers: many small ones (blue/cyan), a few large ones (yellow/red)
    assert blue > 2000, blue
    assert warm > 20, warm
    assert gui["window_png"] is not None
