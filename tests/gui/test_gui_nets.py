"""The netlist commands in the real FreeCAD GUI (Xvfb): Import KiCad netlist, Suggest placement
(one part, two parts), Route nets, Undo/Redo; driven by tests/gui_scripts/gui_probe_nets.py on
the demo's IME panel (demo/ime_panel.py, demo/ime_panel.net). Truth: the netlist file (parts,
nets), the parts' own checks, the nets' copper analysis. Screenshots in tests/out/test_gui_nets/.
"""

import pytest

from gui_probe import run_probe

PARTS = ["D1", "D2", "D3", "J1", "S1", "T1", "T2", "TH1"]
NETS = sorted(["/TOUCH1", "/LED1_K", "/LED1_A", "/TOUCH2", "/LED2_K", "/LED2_A", "/SLIDER1",
               "/SLIDER2", "/SLIDER3", "/NTC_1", "/NTC_2", "/LED3_K", "/LED3_A"])


@pytest.fixture(scope="module")
def gui(request):
    return run_probe(request, "nets", ["gui_nets_routed", "gui_nets_routed_top",
                                       "gui_nets_window"])


def test_commands_in_the_toolbar(gui):
    assert gui["toolbar"] == ["Import KiCad netlist...", "Route nets", "Suggest placement"]
    assert gui["active_import"] is True and gui["active_route_before"] is False
    assert gui["active_route_after"] is True


def test_import_creates_the_netlist_in_one_undo_step(gui):
    imp = gui["import"]
    assert imp["components"] == PARTS and imp["nets"] == NETS and imp["open"] == NETS
    assert imp["dialogs"] == [] and imp["undo_added"] == 1
    assert imp["undo_name"] == "Import KiCad netlist"
    assert "8 components created" in imp["status_bar"] and "13 nets" in imp["status_bar"]


def test_suggest_placement_moves_failing_parts_onto_passing_spots(gui):
    one = gui["suggest_one"]
    assert one["before"]["status"] == "FAIL" and one["after"]["status"] == "PASS"
    assert (one["after"]["x"], one["after"]["y"]) != (one["before"]["x"], one["before"]["y"])
    assert one["undo_added"] == 1 and one["dialogs"] == []
    assert one["status_bar"].startswith("iMold: D1 moved ")
    two = gui["suggest_two"]
    assert two["status"] == {"D2": "PASS", "TH1": "PASS"} and two["dialogs"] == []
    assert two["status_bar"].startswith("iMold: 2 components placed")


def test_route_nets_connects_every_net_and_undo_takes_it_back(gui):
    route = gui["route"]
    assert route["dialogs"] == [] and route["undo_added"] == 1
    assert route["undo_name"] == "Route nets"
    assert route["traces"] >= len(NETS)
    for name, n in route["nets"].items():
        assert n["open"] is False, (name, n["reasons"])
    assert gui["undo"]["names_back"] and gui["undo"]["open"] == NETS
    assert gui["redo"]["open"] == [] and gui["redo"]["traces"] == route["traces"]
