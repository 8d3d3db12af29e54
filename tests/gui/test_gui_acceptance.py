"""Issue 11's acceptance walkthrough in the real FreeCAD GUI (Xvfb) on a STEP mold imported with
ImportGui (bench/out/molds/boss_box.step): the setup panel's checks, Cancel, Esc during its
recompute, undo/redo, a trace and a deleted sketch edge, Check design, the tree, the colour bar,
two setups on one mold, a calibration mold, save and reopen.

Driven by tests/gui_scripts/gui_probe_acceptance.py; screenshots go to
tests/out/test_gui_acceptance/.
"""

import os
import re

import pytest

from gui_probe import REPO, run_probe

STEP = os.path.join(REPO, "bench", "out", "molds", "boss_box.step")


def _build_step():
    """Build the boss_box mold with cadquery (bench/molds.py in the venv, ~10 s); skipped only
    where that cannot run (an interpreter without cadquery, e.g. the FreeCAD 1.0 root before
    the host built the file)."""
    import subprocess
    import sys
    venv_python = os.path.join(REPO, ".venv", "bin", "python")
    if not os.access(venv_python, os.X_OK):
        pytest.skip("no %s and no venv to build it with bench/molds.py" % STEP)
    probe = subprocess.run([venv_python, "-c", "import cadquery"], capture_output=True)
    if probe.returncode != 0:
        pytest.skip("no %s and no cadquery to build it (bench/molds.py)" % STEP)
    sys.path.insert(0, os.path.join(REPO, "bench"))
    from mold_steps import ensure_step
    assert ensure_step("boss_box") == STEP and os.path.isfile(STEP)


@pytest.fixture(scope="module")
def gui(request):
    if not os.path.isfile(STEP):
        _build_step()
    return run_probe(request, "acceptance", [
        "acceptance_panel_margin0", "acceptance_panel_esc", "acceptance_deleted_edge",
        "acceptance_second_setup", "acceptance_reopened"])


def _ok(step):
    assert "error" not in step, step.get("error")
    return step


def test_new_setup_on_an_imported_step(gui):
    s = _ok(gui["new_setup"])
    assert (s["active_without"], s["active_with"]) == (False, True)
    assert s["undo_added"] == 1 and s["undo_names"][0] == "New forming setup"
    assert "Up-to-date" in s["state"] and s["triangles"] > 1000 and not s["stale"]
    assert s["dialogs"] == []


def test_margin_zero_refused_in_the_panel_before_any_recompute(gui):
    p = _ok(gui["panel_margin"])
    assert p["field_error_visible"] and "Margin must be > 0" in p["field_error"]
    assert p["still_open"]                                  # the user's values stay
    assert p["after"]["stamp"] == p["before"]["stamp"] and p["undo_same"]
    assert p["after"]["margin"] == 20.0
    lines = [ln for ln in p["report"].splitlines() if ln.strip()]
    assert len(lines) == 1 and "Margin = 0.0 must be > 0" in lines[0]
    assert "Traceback" not in p["report"] and "Recompute failed" not in p["report"]


def test_a_length_typed_with_its_unit(gui):
    p = gui["panel_margin"]
    assert p["field_error_2cm"] == "" and not p["open_after_2cm"] and not p["in_edit"]
    assert p["after_2cm"]["margin"] == 30.0                 # "3 cm"
    assert p["after_2cm"]["stamp"] != p["after"]["stamp"]   # recomputed
    assert p["undo_after_2cm"][:2] == ["Edit forming setup", "New forming setup"]


def test_cancel_changes_nothing(gui):
    c = _ok(gui["panel_cancel"])
    assert c["after"] == c["before"] and c["undo_same"]
    assert not c["open_after"] and not c["in_edit"] and c["dialogs"] == []


def test_undo_redo_of_the_edit_without_a_remesh(gui):
    u = _ok(gui["undo_redo"])
    assert u["after_undo"]["margin"] == 20.0 and u["after_redo"]["margin"] == 30.0
    assert u["after_undo"]["stamp"] == gui["panel_margin"]["after"]["stamp"]
    assert u["after_redo"]["stamp"] == gui["panel_margin"]["after_2cm"]["stamp"]
    # the earlier meshes come back from the cache: well under a tessellation (1.3 s here)
    assert u["undo_recompute_s"] < 1.0 and u["redo_recompute_s"] < 1.0


def test_esc_during_the_panels_recompute_keeps_the_results(gui):
    e = _ok(gui["panel_esc"])
    assert e["esc_during"] and "meshing" in e["esc_during"]
    assert e["after"]["stamp"] == e["before"]["stamp"]
    assert e["after"]["mesh_size"] == e["before"]["mesh_size"] == 3.0
    assert e["undo_after"] == e["undo_before"]
    assert e["open_after"]           # the panel stays with the user's values
    # the user's own Esc: said in the status bar and the report view, no error box
    assert e["dialogs"] == []
    assert "cancelled (Esc)" in e["status_bar"] and "values and results are kept" in \
        e["status_bar"]
    assert "Traceback" not in e["report"] and "failed, the previous values" not in e["report"]
    assert e["after_close"]["stamp"] == e["before"]["stamp"]


def test_trace_and_tree_group_without_reopening(gui):
    t = _ok(gui["trace"])
    # the sketch's first two shape edges are geometry 5 and 6 (four construction lines of
    # the frame, then the construction line added first): edit-mode numbers 6 and 7
    assert t["traces"] == 1 and t["edges"] == [6, 7] and t["status"] == "PASS"
    length = (t["line"][1] - t["line"][0]) + 6.0
    assert t["l2d"] == pytest.approx(length, abs=1e-6)
    assert "SubstrateSketch" in t["tree_after_new_sketch"]
    assert "SubstrateSketch" in t["tree"] and "Trace" in t["tree"]
    c = _ok(gui["check"])
    assert c["active"] and c["undo_same"] and "1 pass" in c["status_bar"]
    assert "ImoldReport" in c["tree"]


def test_deleted_sketch_edge_and_its_undo(gui):
    d = _ok(gui["deleted_edge"])
    assert d["status"] == "ERROR" and d["stale"]
    assert "were deleted from sketch" in d["reasons"][0]
    lines = [ln for ln in d["report"].splitlines() if ln.strip()]
    assert len(lines) == 1 and "is in error" in lines[0] and "Traceback" not in d["report"]
    assert d["after_undo"]["status"] == "PASS" and d["after_undo"]["edges"] == [6, 7]
    assert "is in error" not in d["after_undo"]["status_bar"]     # the old error has left


def test_property_precision_and_colour_bar(gui):
    v = _ok(gui["view"])
    assert float(v["alpha_text"]) == pytest.approx(0.2143, abs=1e-12)
    assert float(v["tolerance_text"]) == pytest.approx(1e-8, rel=1e-6)
    assert v["bar"][0] == "FormingSetup: areal stretch"
    assert v["fields"] == ["Areal stretch", "Max principal stretch", "Thickness ratio",
                           "Thickness", "Max strain"]
    assert re.search(r"ColorRangeMax \(1\) must be greater than ColorRangeMin \(2\)",
                     v["bad_range"]["report"]) and v["bad_range"]["dialogs"] == []


def test_auto_range_leaves_out_the_unreliable_slivers(gui):
    v = gui["view"]
    a = v["areal"]
    assert a["unreliable"] > 0 and a["all_max"] > 2 * a["reliable_max"]   # the STEP's slivers
    assert v["bar_range"] == pytest.approx([a["min"], a["reliable_max"]], rel=1e-9)


def test_second_setup_on_the_same_mold(gui):
    s = _ok(gui["second_setup"])
    assert s["setups"] == 2 and s["shown"] == [[], ["FormedMesh001", "SubstrateMesh001"]]
    # the first setup's trace, its hot spots and its sketch hidden too
    assert s["trace_shown"] == [False, False, False]
    assert s["bar"] == ["FormingSetup001: areal stretch"]
    assert s["back"] == {"shown": [["FormedMesh", "SubstrateMesh"], []],
                         "trace_shown": [True, True, False]}
    assert s["user_hidden_after_recompute"][0] is False and \
        s["user_hidden_after_recompute"][2] is False


def test_calibration_mold_is_parametric(gui):
    c = _ok(gui["calibration"])
    assert c["molds"] == 1 and c["kind"] == "pyramid"
    assert c["z1"] == pytest.approx(c["z0"] + 5.0, abs=1e-6)
    assert c["z_undo"] == pytest.approx(c["z0"], abs=1e-6) and c["value_undo"] == c["value0"]
    assert c["bad"]["status"].startswith("ERROR") and c["bad"]["z"] == pytest.approx(c["z0"])
    assert len([ln for ln in c["bad"]["report"].splitlines() if ln.strip()]) == 1
    assert all(len(t) > 10 for t in c["tips"].values())


def test_undo_redo_of_add_trace(gui):
    u = _ok(gui["redo_tree"])
    assert u["traces_after_undo"] == 0 and u["traces_after_redo"] == 1
    assert "Trace" in u["claimed_after_redo"]
    assert "Trace" not in u["tree_after_undo"]


def test_redo_of_add_trace_and_the_tree(gui):
    u = gui["redo_tree"]
    # refresh_setup_items (what the iMold commands call) puts it back under the setup
    assert "Trace" in u["tree_after_redo"] and u["setups_after_redo_all"] == 2
    assert "Trace" in u["tree_after_redo_all"]


def test_edit_redo_alone_puts_the_trace_under_its_setup(gui):
    # gui/tree_refresh's observer, installed with the workbench (before it: the trace stayed
    # at the top of the tree until the file was reopened)
    assert "Trace" in gui["redo_tree"]["tree_after_redo_as_is"]


def test_edit_redo_with_the_tree_refresh_observer(gui):
    u = gui["redo_tree"]
    assert "Trace" not in u["observer_tree_after_undo"]
    assert "Trace" in u["observer_tree_after_redo"]


def test_save_and_reopen(gui):
    r = _ok(gui["reopen"])
    assert r["edges"] == r["edges_before"] == [[6, 7]]
    assert all("Invalid" not in st and "Error" not in st for st in r["states"].values())
    assert r["setup"]["margin"] == 30.0 and not r["setup"]["stale"]
    assert r["tree"][:4] == ["FormingSetup_FormedMesh", "FormingSetup_SubstrateMesh",
                             "SubstrateSketch", "Trace"]
    assert r["dialogs"] == [] and r["bar"]
