"""A gmsh crash in the real FreeCAD GUI (Xvfb): Debian's gmsh 4.8 aborts (C++ terminate) on the
controller mold's formed shell; with gmsh in a child process (app/gmsh_process.py) the
FormingSetup fails with one message naming the face, FreeCAD stays up and meshes the next mold.

Driven by tests/gui_scripts/gui_probe_gmsh_crash.py; screenshot in tests/out/test_gui_gmsh_crash/.
"""

import importlib.util
import os
import sys

import pytest

from gui_probe import REPO, run_probe

sys.path.insert(0, os.path.join(REPO, "bench"))


@pytest.fixture(scope="module")
def gui(request):
    import subprocess
    ver = subprocess.run(["/usr/bin/python3", "-c", "import gmsh; print(gmsh.__version__)"],
                         capture_output=True, text=True).stdout.strip()
    if not ver.startswith("4.8"):
        pytest.skip("the crash is specific to gmsh 4.8 (FreeCAD's gmsh here: %s)" % ver)
    step = os.path.join(REPO, "bench", "out", "molds", "controller.step")
    if not os.path.exists(step) and importlib.util.find_spec("cadquery") is None:
        pytest.skip("cadquery is needed to build the controller mold")
    from mold_steps import ensure_step
    return run_probe(request, "gmsh_crash", ["gmsh_crash_window"],
                     env={"IMOLD_CRASH_STEP": ensure_step("controller")})


def test_crash_is_a_failed_recompute_with_the_face_named(gui):
    c = gui["crash"]
    assert "Invalid" in c["state"]
    assert c["error"].startswith("gmsh crashed (SIGABRT) meshing the formed shell: Error : The "
                                 "1D mesh seems not to be forming a closed loop; it was meshing "
                                 "face 38 of the shell (Cone, 0.0856 mm^2) on Face37")
    assert c["error"] in c["status"]          # the status shows the whole message


def test_freecad_stays_up_and_meshes_the_next_mold(gui):
    a = gui["after"]
    assert a["pid"] == gui["crash"]["pid"]
    assert "Invalid" not in a["state"] and a["status"].startswith("OK")
    assert a["triangles"] > 1000
