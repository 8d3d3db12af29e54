"""A forming setup's recompute in the real FreeCAD GUI (Xvfb) on the demo housing: the command
greyed out without a solid, the stages in the status bar with the window painting, Esc while
meshing, one report line for a user error, stale results greyed, undo without a re-mesh.

Driven by tests/gui_scripts/gui_probe_setup_feedback.py; screenshots go to
tests/out/test_gui_setup_feedback/.
"""

import re

import pytest

from gui_probe import run_probe

# The longest the event loop may be blocked during a recompute: before, the whole recompute
# (0.55 s at 2 mm, 2.0 s at 0.7 mm on the demo housing, load 0.7); now the longest single step
# that holds the main thread or the GIL (the mold checks before meshing, the solver's
# factorisation, a mesh going into the 3D view): 0.3-0.6 s measured at load 7-12 on 2 cores.
MAX_GAP_S = 1.0
MAX_GAP_FRACTION = 0.4      # of the whole recompute


@pytest.fixture(scope="module")
def gui(request):
    return run_probe(request, "setup_feedback", ["setup_progress_meshing", "setup_stale_view",
                                                 "setup_stale_window"])


def test_pump_is_installed_with_the_workbench(gui):
    assert gui["pump_installed"]


def _untimed(line):
    """A report view line without its time stamp ("14:08:34  ") and FreeCAD 1.0's notifier
    prefix of a Python exception ("pyException: ")."""
    return re.sub(r"^(\d\d:\d\d:\d\d\s+)?(pyException: )?", "", line)


def _report_split(lines, label="FormingSetup"):
    """(our "iMold: " lines, FreeCAD's own lines about the failure, anything else) of the
    report view lines of one failed recompute. FreeCAD's own: 0.20 says "Recompute failed!
    Please check report view.", 1.0 "<label>: <the reason>"."""
    ours, generic, other = [], [], []
    for ln in map(_untimed, lines):
        if ln.startswith(">>> "):
            continue
        if ln.startswith("iMold: "):
            ours.append(ln)
        elif ln.startswith("Recompute failed!") or ln.startswith(label + ": forming setup"):
            generic.append(ln)
        else:
            other.append(ln)
    return ours, generic, other


def test_new_setup_greyed_out_without_a_solid(gui):
    for case in ("cmd_no_selection", "cmd_face_selected", "cmd_mold_and_face_selected"):
        assert gui[case] == {"is_active": case == "cmd_mold_and_face_selected",
                             "toolbar_enabled": [case == "cmd_mold_and_face_selected"]}, case
    assert gui["cmd_mold_selected"] == {"is_active": True, "toolbar_enabled": [True]}


def _stages(messages):
    """The stage texts of 'iMold: <label>: k/4 <stage> (Esc cancels)' messages, in order."""
    out = []
    for m in messages:
        hit = re.match(r"iMold: .+?: (\d)/4 (.+) \(Esc cancels\)$", m)
        if hit:
            out.append(hit.group(2))
    return out


def test_new_setup_shows_stages_and_keeps_painting(gui):
    n = gui["new_setup"]
    assert n["dialogs"] == [] and n["state"] == ["Up-to-date"] and n["kind"] == "full"
    print("new setup: %.2f s, largest gap %.3f s, %d ticks, %d pump calls" % (
        n["seconds"], n["largest_gap_s"], n["ticks"], n["pump_calls"]))
    assert n["pump_calls"] >= 3
    assert n["largest_gap_s"] < min(MAX_GAP_S, MAX_GAP_FRACTION * n["seconds"]), n
    stages = _stages(n["messages"])
    assert stages == ["checking the mold (base face, undercuts, frame, shell)",
                      "meshing (gmsh)", "solving the forming map (%d triangles)" % n["triangles"],
                      "writing the results"], n["messages"]
    # the command's own line replaces the stage text when done
    assert n["status_bar_after"].startswith("iMold: forming setup") and "created: OK" in \
        n["status_bar_after"]


def test_fine_mesh_keeps_painting(gui):
    f = gui["fine"]
    print("0.7 mm: %d triangles, %.2f s, largest gap %.3f s" % (
        f["triangles"], f["seconds"], f["largest_gap_s"]))
    assert f["state"] == ["Up-to-date"] and f["triangles"] > 20000
    assert f["largest_gap_s"] < min(MAX_GAP_S, MAX_GAP_FRACTION * f["seconds"]), f
    assert f["ticks"] > f["seconds"] / 0.1      # painting all along, not only between stages


def test_esc_while_meshing_cancels_and_keeps_previous_results(gui):
    e, good = gui["esc"], gui["fine"]
    assert e["stage_text"] and "2/4 meshing (gmsh)" in e["stage_text"]
    assert e["status_bar_while_meshing"] == e["stage_text"]
    assert e["esc_to_end_s"] is not None and e["esc_to_end_s"] < 0.5, e["esc_to_end_s"]
    assert "Invalid" in e["state"] and e["status"].startswith("CANCELLED: ")
    assert "cancelled by the user (Esc)" in e["status"] and "stale, greyed" in e["status"]
    assert e["stale"] and e["stamp_kept"] and e["facets_kept"]
    assert e["triangles"] == good["triangles"] and e["mesh_size"] == 0.5
    assert e["max_saturation"] < 0.2 < good["max_saturation"]      # greyed
    assert e["dialogs"] == []
    # a click on the tree while meshing was held back; the same click afterwards arrives
    assert e["clicks_while_computing"] == 0 and e["clicks_after"] == 1
    ours, generic, other = _report_split(e["report"])
    assert ours == ["iMold: forming setup 'FormingSetup': recompute cancelled by the user "
                    "(Esc)"], e["report"]
    assert len(generic) == 1 and other == [], e["report"]
    redo = gui["esc_redo"]
    assert redo["state"] == ["Up-to-date"] and not redo["stale"]
    assert redo["triangles"] > good["triangles"] and redo["max_saturation"] > 0.5


def test_user_error_is_one_report_line_and_recovers(gui):
    m = gui["margin0"]
    assert "Invalid" in m["state"] and m["status"].startswith("ERROR: ") and m["stale"]
    assert "Margin" in m["status"]
    ours, generic, other = _report_split(m["report"])
    assert len(ours) == 1 and "failed" in ours[0] and "Margin" in ours[0], m["report"]
    assert len(generic) == 1 and other == [], m["report"]       # no traceback lines
    assert m["dialogs"] == [] and m["tracebacklimit"] is None
    fixed = gui["margin_fixed"]
    assert fixed["state"] == ["Up-to-date"] and not fixed["stale"]
    assert fixed["status"].startswith("OK")
    # the old error has left the status bar; the report view says the setup recovered
    assert "failed" not in fixed["status_bar"].lower(), fixed["status_bar"]
    ok = [ln for ln in map(_untimed, fixed["report"]) if ln.startswith("iMold: ")]
    assert len(ok) == 1 and "recomputed: OK" in ok[0], fixed["report"]


def test_undo_of_mesh_edit_does_not_re_mesh(gui):
    u = gui["undo"]
    assert u["edit"]["kind"] == "full" and u["edit"]["triangles"] != u["before"]["triangles"]
    a = u["after"]
    assert a["kind"] == "cached" and a["triangles"] == u["before"]["triangles"]
    assert a["mesh_size"] == u["before"]["mesh_size"] and a["state"] == ["Up-to-date"]
    print("mesh edit %.2f s, its undo %.2f s" % (u["edit_seconds"], u["undo_seconds"]))
    assert u["undo_seconds"] < 0.5 * u["edit_seconds"]


def test_screenshots(gui):
    from PIL import Image
    for key in ("window_png", "stale_png", "window_after_png"):
        assert gui["esc"][key], key
        im = Image.open(gui["esc"][key]).convert("RGB")
        assert im.size in ((1280, 800), (1200, 900))
