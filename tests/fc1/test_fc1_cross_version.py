"""Tier 2, across FreeCAD versions: the same FCStd checks with the same statuses and numbers
(1e-6 relative) on FreeCAD 0.20.2 (this Debian 12 machine) and FreeCAD 1.0 (the Debian 13 root of
tools/fc1_root.sh), and a document saved by either opens and checks the same in the other.

Runs on the host, as root, once the root is built (``tools/fc1_root.sh build``; tools/fc1_tests.sh
does it); skipped otherwise, and inside the root itself. The design (fc1_design.py): lines, an
arc, a B-spline, a full circle and a FourPoint trace on a plateau with a boss.

Why FreeCAD 1.0 gives the same numbers: opening a document saved by 0.20 marks every Part
feature and sketch Touched (FreeCAD 1.0 re-creates their topological names), so `check`'s
recompute reaches the FormingSetup. It keeps the saved map only because the setup stores the keys
of what its mesh depends on (MeshKey, SolveKey): "results refreshed (the saved map kept)". A
setup re-tessellated by Debian 13's gmsh and OCCT gives a different mesh and different numbers
(the demo of issue 13, saved before the keys existed: max local strain 0.4947 vs 0.4931).
"""

import json
import os
import shutil
import subprocess
import sys
import uuid

import pytest

from conftest import REPO, SYSTEM_PYTHON, VENV_PYTHON

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT_TOOL = os.path.join(REPO, "tools", "fc1_root.sh")
sys.path.insert(0, HERE)
from compare_checks import differences, max_relative  # noqa: E402


def _root_dir():
    try:
        out = subprocess.run(["bash", ROOT_TOOL, "path"], capture_output=True, text=True,
                             timeout=30)
    except (OSError, subprocess.TimeoutExpired):
        return None
    path = out.stdout.strip()
    return path if out.returncode == 0 and os.path.isfile(os.path.join(path, ".imold-fc1-stamp")) \
        else None


ROOT = None if os.environ.get("IMOLD_TIER") == "fc1" or os.geteuid() != 0 else _root_dir()
NO_ROOT = ("needs the FreeCAD 1.0 root (as root: tools/fc1_root.sh build; tools/fc1_tests.sh "
           "runs this) and runs on the host, not inside it")
if ROOT is None and os.environ.get("IMOLD_FC1_CROSS") == "required":
    # tools/fc1_tests.sh (CI's second tier) asks for these tests: not finding the root fails them
    pytestmark = pytest.mark.usefixtures("_root_required")
else:
    pytestmark = pytest.mark.skipif(ROOT is None, reason=NO_ROOT)


@pytest.fixture(scope="module")
def _root_required():
    if ROOT is None:
        pytest.fail("IMOLD_FC1_CROSS=required but " + NO_ROOT)
HOST_PY = VENV_PYTHON if os.path.exists(VENV_PYTHON) else SYSTEM_PYTHON


@pytest.fixture(scope="module")
def xdir():
    """An exchange folder both sides see: HOST path, path inside the root."""
    name = "imold-fc1-x-" + uuid.uuid4().hex[:8]
    host = os.path.join(ROOT, "tmp", name)
    os.makedirs(host)
    yield host, "/tmp/" + name
    shutil.rmtree(host, ignore_errors=True)


def _run(argv, timeout=600):
    p = subprocess.run(argv, cwd=REPO, capture_output=True, text=True, timeout=timeout)
    return p


def in_root(*argv, timeout=600):
    return _run(["bash", ROOT_TOOL, "run"] + list(argv), timeout=timeout)


def _check_host(path, out):
    p = _run([HOST_PY, "-m", "ImoldWorkbench", "check", path, "--json", out])
    assert p.returncode in (0, 1), p.stdout + p.stderr
    with open(out) as fh:
        return json.load(fh)


def _check_root(xdir, name, out):
    p = in_root("python3", "-m", "ImoldWorkbench", "check", xdir[1] + "/" + name,
                "--json", xdir[1] + "/" + out)
    assert p.returncode in (0, 1), p.stdout + p.stderr
    with open(os.path.join(xdir[0], out)) as fh:
        return json.load(fh)


@pytest.fixture(scope="module")
def saved_by_020(xdir):
    path = os.path.join(xdir[0], "d020.FCStd")
    p = _run([HOST_PY, os.path.join(HERE, "fc1_design.py"), path])
    assert p.returncode == 0, p.stdout + p.stderr
    return path, _check_host(path, os.path.join(xdir[0], "a020.json"))


def _assert_same(a, b):
    assert a["summary"] == b["summary"]
    assert [r["status"] for r in a["traces"]] == [r["status"] for r in b["traces"]]
    d = differences(a, b, rtol=1e-6)
    assert not d, "\n".join(d)
    assert max_relative(a, b) < 1e-6


def test_the_design_has_failing_and_passing_traces(saved_by_020):
    _path, rep = saved_by_020
    s = rep["summary"]
    assert s["total"] == 4 and s["error"] == 0 and s["fail"] >= 1 and s["pass"] >= 1


def test_a_020_document_checks_the_same_on_100(saved_by_020, xdir):
    _path, a = saved_by_020
    b = _check_root(xdir, "d020.FCStd", "b100.json")
    _assert_same(a, b)


def test_100_keeps_the_saved_map(saved_by_020, xdir):
    # The trace numbers stay the same only because the setup is not re-tessellated by 1.0
    code = ("import sys; sys.path.insert(0, '/imold')\n"
            "from ImoldWorkbench.app.freecad_env import ensure_freecad\n"
            "FreeCAD = ensure_freecad()\n"
            "import ImoldWorkbench\n"
            "from ImoldWorkbench.objects.design_check import check\n"
            "doc = FreeCAD.openDocument(sys.argv[1])\n"
            "check(doc)\n"
            "print(doc.getObject('FormingSetup').StatusMessage)\n")
    p = in_root("python3", "-c", code, xdir[1] + "/d020.FCStd")
    assert p.returncode == 0, p.stdout + p.stderr
    assert "the saved map kept" in p.stdout, p.stdout + p.stderr


def test_a_100_document_opens_and_checks_the_same_on_020(saved_by_020, xdir):
    _path, a = saved_by_020
    p = in_root("python3", "tests/fc1/resave.py", xdir[1] + "/d020.FCStd",
                xdir[1] + "/d100.FCStd")
    assert p.returncode == 0, p.stdout + p.stderr
    path100 = os.path.join(xdir[0], "d100.FCStd")
    c = _check_host(path100, os.path.join(xdir[0], "c020.json"))
    _assert_same(a, c)
    d = _check_root(xdir, "d100.FCStd", "d100.json")
    _assert_same(a, d)


def test_freecadcmd_100_checks_the_same(saved_by_020, xdir):
    _path, a = saved_by_020
    p = in_root("freecadcmd", "ImoldWorkbench/imold_freecadcmd.py", "--", "check",
                xdir[1] + "/d020.FCStd", "--json", xdir[1] + "/e100.json")
    assert p.returncode in (0, 1), p.stdout + p.stderr
    with open(os.path.join(xdir[0], "e100.json")) as fh:
        _assert_same(a, json.load(fh))
