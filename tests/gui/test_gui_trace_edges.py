"""Add trace in the real FreeCAD GUI (Xvfb) with one edge numbering: in sketch edit mode the
user's Sketcher names, outside it the 3D view's names, both on the edge picked, messages in the
mode's numbering and the Trace's Edges in edit-mode numbers; Add trace and Check design greyed
out when they cannot act; Check design adds no Undo step; a trace whose sketch edge is deleted
in Sketcher says ERROR in one report-view line. Driven by
tests/gui_scripts/gui_probe_trace_edges.py; screenshots in tests/out/test_gui_trace_edges/."""

import math

import pytest

from gui_probe import run_probe

CHAIN_MM = 30.0 + 2.5 * math.pi + 45.0          # L1 + quarter arc r 5 + L2, from the drawing
S_MM = math.hypot(30.0, 2.0)


@pytest.fixture(scope="module")
def gui(request):
    return run_probe(request, "trace_edges", ["traces_edit_mode_window", "traces_edit_mode_view",
                                              "traces_edges_properties", "traces_edge_deleted"])


def test_commands_are_greyed_out_until_they_can_act(gui):
    add, check = "Imold_AddTrace", "Imold_CheckDesign"
    assert gui["active_empty"] == {add: False, check: False}
    assert gui["active_no_selection"] == {add: False, check: False}
    picked, is_active = gui["active_vertex_only"]
    assert picked == [["Vertex1"]] and is_active is False
    assert gui["active_whole_sketch"] is True
    assert gui["active_with_traces"] == {add: False, check: True}


def test_edit_mode_picks_are_sketcher_geometry_numbers(gui):
    ids = gui["ids"]
    assert gui["in_edit"] and gui["geometry_count"] - len(ids) >= 4   # the sheet outline
    c = gui["edit_chain"]
    want = [ids["L1"] + 1, ids["B"] + 1, ids["L2"] + 1]
    assert c["active"] and c["created"] and c["dialogs"] == [] and c["undo_added"] == 1
    assert c["picked"] == [["Edge%d" % n for n in want]]
    assert c["edges"] == want                        # the property shows what was picked
    assert c["l2d"] == pytest.approx(CHAIN_MM, rel=1e-3)     # the arc, not a neighbour
    assert "on Edge%d, Edge%d, Edge%d:" % tuple(want) in c["status_bar"], c["status_bar"]
    u = gui["undo_edit_chain"]
    assert u["traces_after"] == u["traces_before"] - 1
    again = gui["edit_chain_again"]
    assert again["created"] and again["edges"] == want


def test_edit_mode_errors_name_the_edge_as_sketcher_does(gui):
    ids = gui["ids"]
    c = gui["edit_construction"]
    assert not c["created"] and c["undo_added"] == 0 and len(c["dialogs"]) == 1
    assert "Edge%d of sketch" % (ids["X"] + 1) in c["dialogs"][0]["text"]
    assert "construction geometry" in c["dialogs"][0]["text"]
    o = gui["edit_out_of_range"]
    assert not o["created"] and len(o["dialogs"]) == 1
    assert "has no Edge%d in edit mode (it has Edge1..Edge%d)" % (
        gui["geometry_count"] + 3, gui["geometry_count"]) in o["dialogs"][0]["text"]


def test_outside_edit_mode_picks_are_the_3d_views_edges(gui):
    ids = gui["ids"]
    assert not gui["in_edit_after_reset"] and gui["shape_edge_count"] == 4
    name_s = gui["shape_names"]["S"]
    assert name_s != "Edge%d" % (ids["S"] + 1)        # the numberings differ here
    s = gui["outside_single"]
    assert s["created"] and s["dialogs"] == [] and s["edges"] == [ids["S"] + 1]
    assert s["l2d"] == pytest.approx(S_MM, rel=1e-9)
    assert "on %s (Edge%d in sketch edit mode):" % (name_s, ids["S"] + 1) in s["status_bar"]
    u = gui["outside_unconnected"]
    assert not u["created"] and u["undo_added"] == 0 and len(u["dialogs"]) == 1
    assert "edges %s (Edge%d in sketch edit mode) are not connected" % (
        name_s, ids["S"] + 1) in u["dialogs"][0]["text"]


def test_check_design_adds_no_undo_step(gui):
    c = gui["check"]
    assert c["undo_after"] == c["undo_before"] and c["dialogs"] == []
    assert c["status_bar"].startswith("iMold check: 2 traces, ") and " 0 error" in c["status_bar"]


def test_deleting_a_traces_edge_in_sketcher_says_error_once(gui):
    d = gui["deleted"]
    assert d["status"] == "ERROR" and d["stale"] is True and "Invalid" not in d["state"]
    assert "1 of its 1 sketch edges were deleted" in d["reasons"][0]
    # what the 3D view draws: the whole wire grey
    assert d["line_colors"] == [[0.55, 0.55, 0.55]], d["line_colors"]
    assert d["color"] == pytest.approx([0.55, 0.55, 0.55], abs=0.01)
    lines = [ln for ln in d["report"].splitlines() if "OutsideS" in ln]
    assert len(lines) == 1 and "iMold: trace 'OutsideS' is in error" in lines[0], d["report"]
    assert "Traceback" not in d["report"] and d["dialogs"] == []
    # the chain before it in the sketch keeps its edges and result
    assert d["chain"]["status"] in ("PASS", "FAIL")
    assert d["chain"]["edges"] == [gui["ids"][k] + 1 for k in ("L1", "B", "L2")]
