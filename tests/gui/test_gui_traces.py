"""The trace commands in the real FreeCAD GUI (Xvfb): New substrate sketch, Add trace, Check
design and the report sheet, driven by tests/gui_scripts/gui_probe_traces.py; screenshots in
tests/out/test_gui_traces/."""

import pytest

from gui_probe import run_probe


@pytest.fixture(scope="module")
def gui(request):
    return run_probe(request, "traces", ["gui_traces_view", "gui_traces_window"])


def test_sketch_and_traces_through_the_commands(gui):
    assert gui["setup_state"] == ["Up-to-date"]
    assert gui["sketch"] == {"in_edit": True, "construction": gui["sketch"]["construction"],
                             "linked": True} and gui["sketch"]["construction"] >= 4
    for name in ("Skirt", "Corner", "Top"):
        a = gui["add"][name]
        assert a["dialogs"] == [] and a["undo_added"] == 1, (name, a)
        assert "trace '%s'" % "Trace" in a["status_bar"] or "max local strain" in a["status_bar"]
    t = gui["traces"]
    assert t["Corner"]["status"] == "FAIL" and t["Corner"]["mls"] > 0.35
    assert t["Skirt"]["status"] == "PASS" and t["Top"]["status"] == "PASS"
    assert all(x["state"] == ["Up-to-date"] for x in t.values())


def test_check_design_fills_the_report_and_the_status_bar(gui):
    c = gui["check"]
    assert c["dialogs"] == []
    assert c["status_bar"].startswith("iMold check: 3 traces, 2 pass, 1 fail, 0 error")
    header, rows = c["sheet"][0], c["sheet"][1:]
    assert header[:3] == ["Trace", "Label", "Status"] and header[5] == "Strain_%"
    by_label = {row[1]: row for row in rows}
    assert {k: v[2] for k, v in by_label.items()} == {"Skirt": "PASS", "Corner": "FAIL",
                                                      "Top": "PASS"}
    assert float(by_label["Corner"][6]) == pytest.approx(100 * gui["traces"]["Corner"]["mls"],
                                                         rel=1e-9)


def test_an_ordinary_sketch_is_refused(gui):
    p = gui["plain_sketch"]
    assert not p["created"] and p["new_objects"] == [] and p["undo_added"] == 0
    assert len(p["dialogs"]) == 1 and "not a substrate sketch" in p["dialogs"][0]["text"]


def test_a_trace_that_cannot_be_computed_is_rolled_back(gui):
    o = gui["off_sheet"]
    assert not o["created"] and o["new_objects"] == [] and o["undo_added"] == 0
    assert len(o["dialogs"]) == 1
    text = o["dialogs"][0]["text"]
    assert "nothing was added" in text and "leaves the substrate" in text


def test_moving_the_displayed_substrate_does_not_move_traces(gui):
    g = gui["gap"]
    assert g["sketch_follows"]
    for name, b in g["before"].items():
        a = g["after"][name]
        assert a["status"] == b["status"] and a["l3d"] == pytest.approx(b["l3d"], rel=1e-12)
        assert a["mls"] == pytest.approx(b["mls"], rel=1e-12)


def test_deleting_a_sketch_edge_or_a_trace_keeps_the_others_and_the_report_right(gui):
    e = gui["edge_deleted"]
    t = e["traces"]
    assert t["Skirt"]["status"] == "ERROR" and t["Skirt"]["state"] == ["Up-to-date"]
    assert t["Corner"]["status"] == "FAIL" and t["Top"]["status"] == "PASS"
    assert t["Corner"]["state"] == t["Top"]["state"] == ["Up-to-date"]
    by_label = {row[1]: row[2] for row in e["sheet"][1:]}
    assert by_label == {"Skirt": "ERROR", "Corner": "FAIL", "Top": "PASS"}
    d = gui["deleted"]
    assert d["gone"] and {row[1] for row in d["sheet"][1:]} == {"Corner", "Top"}


def test_deleting_the_setup_offers_to_delete_its_traces_and_sketch(gui):
    d = gui["setup_deleted"]
    assert d["setup_gone"] and d["mold_visible"]
    assert any("Also delete the 2 trace(s), 1 substrate sketch(es), 0 component(s) and 0 net(s)"
               in a for a in d["asked"])
    assert d["traces_left"] == [] and d["hotspots_left"] == [] and d["sketch_gone"]
    assert d["sheet"][1:] == []          # the report has no rows left
