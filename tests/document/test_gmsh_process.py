"""gmsh in a child interpreter (app.gmsh_process, app.gmsh_child): results equal to an
in-process mesh, a crash in the child becomes a TessellationError naming what gmsh was meshing,
a cancel stops it at once, a file-size limit of this process does not cut the answer short, and
this process (its signal handlers, its own gmsh session) is left as it was."""

import importlib.util
import os
import resource
import signal
import sys
import threading
import time

import numpy as np
import pytest

_REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
_TESTS = os.path.join(_REPO, "tests")
for _p in (_REPO, "/usr/lib/freecad-python3/lib", os.path.join(_REPO, "bench")):
    if _p not in sys.path:
        sys.path.append(_p)

FreeCAD = pytest.importorskip("FreeCAD")
Part = pytest.importorskip("Part")
if importlib.util.find_spec("gmsh") is None:
    pytest.skip("gmsh is not installed", allow_module_level=True)

from FreeCAD import Vector as V  # noqa: E402

from ImoldWorkbench.app import gmsh_process as GP  # noqa: E402
from ImoldWorkbench.app import tessellation as T  # noqa: E402
from ImoldWorkbench.app.mold_analysis import TessellationError  # noqa: E402

Z = (0.0, 0.0, 1.0)


def _task(function, what="gmsh", **kwargs):
    return GP.run_task("gmsh_child_tasks", function, kwargs, what=what, paths=[_TESTS])


def _no_children_left():
    assert not GP._RUNNING
    with pytest.raises(ChildProcessError):
        os.waitpid(-1, os.WNOHANG)


def test_result_comes_from_the_child():
    arrays, meta = _task("answer", n=7)
    assert meta["pid"] != os.getpid() and meta["a"] == [1, 2]
    assert np.array_equal(arrays["squares"], np.arange(7.0) ** 2)
    _no_children_left()


def test_errors_in_the_child_are_raised_here():
    with pytest.raises(TessellationError, match="^gmsh produced no triangles at mesh size 3 mm$"):
        _task("tessellation_error")
    with pytest.raises(TessellationError, match="^gmsh failed: Invalid model tag$"):
        _task("other_error")
    _no_children_left()


def test_a_crash_becomes_an_error_naming_the_entity():
    before = signal.getsignal(signal.SIGINT)
    with pytest.raises(GP.GmshCrashed) as info:
        _task("terminate")
    assert str(info.value) == ("gmsh crashed (SIGABRT) meshing the formed shell: Error : The 1D "
                               "mesh seems not to be forming a closed loop")
    assert info.value.entity == (2, 38)
    assert isinstance(info.value, TessellationError)
    assert signal.getsignal(signal.SIGINT) is before
    # a segfault ends the child by SIGSEGV, or with status 1 where a handler catches it
    with pytest.raises(GP.GmshCrashed, match=r"^gmsh crashed \((SIGSEGV|exit status 1, no "
                                             r"result)\) meshing the formed shell$") as info:
        _task("segfault")
    assert info.value.entity == (1, 12)
    _no_children_left()


def test_kill_running_stops_a_child_at_once():
    box = {}

    def wait():
        try:
            _task("hang", seconds=60)
        except BaseException as exc:
            box["error"] = exc
    t = threading.Thread(target=wait)
    t.start()
    deadline = time.monotonic() + 20
    while not GP._RUNNING and time.monotonic() < deadline:
        time.sleep(0.01)
    assert GP._RUNNING, "the child did not start"
    t0 = time.monotonic()
    assert GP.kill_running() == 1
    t.join(10)
    assert not t.is_alive() and time.monotonic() - t0 < 5
    assert isinstance(box["error"], TessellationError)
    assert str(box["error"]) == "gmsh: meshing cancelled"
    _no_children_left()


def test_the_answer_passes_a_file_size_limit():
    """The answer comes through a pipe: a file-size limit of the parent (a nearly full quota)
    must not turn a good mesh into a crash report. The limit is set on this process and
    inherited by the child; 8 MB of answer against a 1 MB limit."""
    soft, hard = resource.getrlimit(resource.RLIMIT_FSIZE)
    old = signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (1 << 20, hard))
    try:
        arrays, _ = _task("answer", n=1 << 20)
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, (soft, hard))
        signal.signal(signal.SIGXFSZ, old)
    assert arrays["squares"].nbytes == 8 << 20 and arrays["squares"][-1] == float((1 << 20) - 1) ** 2
    _no_children_left()


def test_child_interpreter_is_a_python():
    exe = GP.python_executable()
    assert exe and os.path.basename(exe).startswith("python") and os.access(exe, os.X_OK)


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
    monkeypatch.setattr(GP, "python_executable", lambda: None)
    assert not GP.available()         # no interpreter for the child: mesh in this process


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


def test_gui_keeps_one_spare_child_ready(monkeypatch):
    """In the GUI the next recompute finds a child with numpy and gmsh already imported."""
    monkeypatch.setattr(FreeCAD, "GuiUp", True, raising=False)
    try:
        _, first = _task("answer", n=1)
        assert len(GP._SPARE) == 1
        spare = GP._SPARE[0]
        assert spare.poll() is None and spare.pid != first["pid"]
        _, second = _task("answer", n=1)
        assert second["pid"] == spare.pid             # the spare did the work
        assert len(GP._SPARE) == 1 and GP._SPARE[0].pid != spare.pid
    finally:
        monkeypatch.setattr(FreeCAD, "GuiUp", False, raising=False)
        assert GP.kill_running() == 1                # only the spare was left
    spare.wait(5)
    _no_children_left()
