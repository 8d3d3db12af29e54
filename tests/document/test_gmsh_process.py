"""gmsh isolated in a forked child (app.gmsh_process): results equal to an in-process mesh, a
crash in the child becomes a TessellationError naming what gmsh was meshing, and this process
(its signal handlers, its own gmsh session) is left as it was."""

import importlib.util
import os
import signal
import sys

import numpy as np
import pytest

_REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
for _p in (_REPO, "/usr/lib/freecad-python3/lib", os.path.join(_REPO, "bench")):
    if _p not in sys.path:
        sys.path.append(_p)

FreeCAD = pytest.importorskip("FreeCAD")
Part = pytest.importorskip("Part")
if importlib.util.find_spec("gmsh") is None:
    pytest.skip("gmsh is not installed", allow_module_level=True)
if not hasattr(os, "fork"):
    pytest.skip("no fork on this platform: gmsh runs in-process", allow_module_level=True)

from FreeCAD import Vector as V  # noqa: E402

from ImoldWorkbench.app import gmsh_process as GP  # noqa: E402
from ImoldWorkbench.app import tessellation as T  # noqa: E402
from ImoldWorkbench.app.mold_analysis import TessellationError  # noqa: E402

Z = (0.0, 0.0, 1.0)


def _no_children_left():
    with pytest.raises(ChildProcessError):
        os.waitpid(-1, os.WNOHANG)


def test_result_comes_from_the_child(tmp_path):
    got = GP.run_isolated(lambda: (os.getpid(), np.arange(7.0) ** 2, {"a": [1, 2]}),
                          str(tmp_path))
    assert got[0] != os.getpid()
    assert np.array_equal(got[1], np.arange(7.0) ** 2) and got[2] == {"a": [1, 2]}
    _no_children_left()


def test_errors_in_the_child_are_raised_here(tmp_path):
    def bad():
        raise TessellationError("gmsh produced no triangles at mesh size 3 mm")
    with pytest.raises(TessellationError, match="^gmsh produced no triangles at mesh size 3 mm$"):
        GP.run_isolated(bad, str(tmp_path))

    def other():
        raise RuntimeError("Invalid   model\n tag")
    with pytest.raises(TessellationError, match="^gmsh failed: Invalid model tag$"):
        GP.run_isolated(other, str(tmp_path))
    _no_children_left()


def test_a_crash_becomes_an_error_naming_the_entity(tmp_path):
    """What gmsh 4.8 does on the controller mold: an error line, then C++ terminate (SIGABRT)."""
    def crash():
        os.write(1, b"Info    : [ 30%] Meshing surface 37 (Plane, Frontal-Delaunay)\n"
                    b"Info    : [ 30%] Meshing surface 38 (Cone, Frontal-Delaunay)\n"
                    b"Error   : The 1D mesh seems not to be forming a closed loop\n")
        os.write(2, b"terminate called after throwing an instance of 'std::string'\n")
        os.abort()
    before = signal.getsignal(signal.SIGINT)
    with pytest.raises(GP.GmshCrashed) as info:
        GP.run_isolated(crash, str(tmp_path))
    msg = str(info.value)
    assert msg == ("gmsh crashed (SIGABRT) meshing the formed shell: Error : The 1D mesh seems "
                   "not to be forming a closed loop")
    assert info.value.entity == (2, 38)
    assert isinstance(info.value, TessellationError)
    assert signal.getsignal(signal.SIGINT) is before
    _no_children_left()

    def segfault():
        import ctypes
        os.write(1, b"Info    : Meshing curve 12 (Line)\n")
        ctypes.string_at(0)          # a real invalid read
    # a segfault ends the child by SIGSEGV, or with status 1 where FreeCAD's handler catches it
    with pytest.raises(GP.GmshCrashed, match=r"^gmsh crashed \((SIGSEGV|exit status 1, no "
                                             r"result)\) meshing the formed shell$") as info:
        GP.run_isolated(segfault, str(tmp_path))
    assert info.value.entity == (1, 12)


def test_isolated_mesh_equals_in_process_mesh():
    mold = Part.makeBox(120, 120, 20, V(-60, -60, 0)).fuse(
        Part.makeSphere(40, V(0, 0, 20), V(0, 0, 1), 0, 90, 360))
    shell = T.build_formed_shell(mold, Z, None, frame=(-80, 80, -80, 80))
    for adaptive in (False, True):
        X1, F1, s1 = T.mesh_shell(shell, 4.0, adaptive=adaptive, isolate=True)
        X0, F0, s0 = T.mesh_shell(shell, 4.0, adaptive=adaptive, isolate=False)
        assert np.array_equal(X0, X1) and np.array_equal(F0, F1)
        assert s1["triangles"] == s0["triangles"] > 500
        if adaptive:
            assert s1["feature_curves"] == s0["feature_curves"] > 0
    _no_children_left()


def test_in_process_when_asked(monkeypatch):
    monkeypatch.setenv("IMOLD_GMSH_IN_PROCESS", "1")
    assert not GP.available()
    monkeypatch.delenv("IMOLD_GMSH_IN_PROCESS")
    assert GP.available()


def test_controller_mold_crash_is_a_clear_error():
    """Debian's gmsh 4.8 aborts on the controller's 0.09 mm^2 cone pieces (bench/molds.py);
    the process survives and the error names the shell face and the mold face under it."""
    import gmsh
    if not gmsh.__version__.startswith("4.8"):
        pytest.skip("the crash is specific to gmsh 4.8 (here %s)" % gmsh.__version__)
    if importlib.util.find_spec("cadquery") is None and not os.path.exists(
            os.path.join(_REPO, "bench", "out", "molds", "controller.step")):
        pytest.skip("cadquery is needed to build the controller mold")
    from mold_steps import ensure_step
    s = Part.Shape()
    s.read(ensure_step("controller"))
    with pytest.raises(GP.GmshCrashed) as info:
        T.tessellate_mold(s.Solids[0], mesh_size=2.0, margin=20.0)
    msg = str(info.value)
    assert msg.startswith("gmsh crashed (SIGABRT) meshing the formed shell: Error : The 1D mesh "
                          "seems not to be forming a closed loop; it was meshing face ")
    assert "Cone, 0.0856 mm^2) on Face37 at (-54.14, 5.39, 23.86) mm" in msg
    assert msg.endswith("remove or enlarge that feature in the mold")
    assert info.value.entity == (2, 38)
    assert "\n" not in msg
    _no_children_left()
