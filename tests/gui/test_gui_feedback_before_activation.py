"""The recompute feedback (gui/recompute_feedback.py) works before the iMold workbench is first
activated: InitGui.py installs it at GUI start without preloading; activating the workbench
installs it again without doubling it and preloads once. Real FreeCAD GUI under Xvfb with a
fresh user config (FreeCAD's default start workbench).

Driven by tests/gui_scripts/gui_probe_feedback_before_activation.py; screenshot in
tests/out/test_gui_feedback_before_activation/.
"""

import os

import pytest

from conftest import TESTS
from gui_probe import run_probe


@pytest.fixture(scope="module")
def gui(request):
    cfg = os.path.join(TESTS, "out", "test_gui_feedback_before_activation", "config")
    os.makedirs(cfg, exist_ok=True)
    for name in ("user.cfg", "system.cfg"):      # a fresh FreeCAD config on every run
        path = os.path.join(cfg, "FreeCAD", name)
        if os.path.exists(path):
            os.remove(path)
    return run_probe(request, "feedback_before_activation", ["before_activation_meshing"],
                     env={"XDG_CONFIG_HOME": cfg})


def test_installed_at_start_without_the_workbench_or_its_preload(gui):
    assert gui["workbench_at_start"] != "ImoldWorkbench", gui["workbench_at_start"]
    assert gui["commands_loaded_at_start"] is False
    assert gui["pump_at_start"] is True
    assert gui["preload_scheduled_at_start"] is False


def test_recompute_before_activation_shows_its_stages_and_keeps_the_loop_running(gui):
    rc = gui["recompute"]
    assert rc["state"] == ["Up-to-date"] and rc["kind"] == "full", rc["status"]
    assert gui["workbench_after_recompute"] == gui["workbench_at_start"]
    assert rc["pump_calls"] >= 5, rc
    texts = " | ".join(rc["messages"])
    for stage in ("1/4 checking the mold", "2/4 meshing", "3/4 solving"):
        assert stage in texts, texts
    # the 20 ms timer ran during the recompute: the event loop was not blocked throughout
    assert rc["ticks"] >= 4, rc
    assert rc["png"], "no screenshot while meshing"


def test_activation_installs_once_and_preloads_once(gui):
    a = gui["activated"]
    assert a["workbench"] == "ImoldWorkbench"
    assert a["pump"] is True and a["preload_scheduled"] is True
    assert a["preload_runs"] == 1, a
    assert a["pump_depth_after"] == 0 and a["guard_after"] is False, a
    assert a["state"] == ["Up-to-date"]
