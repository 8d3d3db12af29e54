"""Meshing a shell in batches of surfaces shared by several child processes
(app.gmsh_session.surface_batches / claim_in, app.gmsh_process.run_tasks): the mesh is the same
bit for bit whatever the number of processes (so the same on every machine), in the child or in
this process; each surface is meshed once; the batched mesh is a gmsh mesh of the same size and
quality as one generate(2) of the whole shell; a crash in one process stops the others and is
the error raised."""

import importlib.util
import os
import sys
import time

import numpy as np
import pytest

_REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
_TESTS = os.path.join(_REPO, "tests")
for _p in (_REPO, "/usr/lib/freecad-python3/lib"):
    if _p not in sys.path:
        sys.path.append(_p)

FreeCAD = pytest.importorskip("FreeCAD")
Part = pytest.importorskip("Part")
if importlib.util.find_spec("gmsh") is None:
    pytest.skip("gmsh is not installed", allow_module_level=True)

from FreeCAD import Vector as V  # noqa: E402

from ImoldWorkbench.app import gmsh_process as GP  # noqa: E402
from ImoldWorkbench.app import gmsh_session as GS  # noqa: E402
from ImoldWorkbench.app import tessellation as T  # noqa: E402

Z = (0.0, 0.0, 1.0)


@pytest.fixture(scope="module")
def shell():
    """A box with a dome, two bosses and a fillet: 20-odd faces of several kinds and sizes."""
    mold = Part.makeBox(120, 120, 20, V(-60, -60, 0)).fuse(
        Part.makeSphere(30, V(-15, 0, 20), V(0, 0, 1), 0, 90, 360))
    for x in (35, 45):
        mold = mold.fuse(Part.makeCylinder(4, 6, V(x, -30, 20)))
    mold = mold.removeSplitter()
    return T.build_formed_shell(mold, Z, None, frame=(-80, 80, -80, 80))


def _mesh(shell, monkeypatch, workers, **kw):
    monkeypatch.delenv("IMOLD_GMSH_IN_PROCESS", raising=False)
    if workers == 0:
        monkeypatch.setenv("IMOLD_GMSH_IN_PROCESS", "1")
    else:
        monkeypatch.setenv("IMOLD_GMSH_WORKERS", str(workers))
    return T.mesh_shell(shell, 3.0, **kw)


@pytest.mark.parametrize("adaptive", [True, False])
def test_same_mesh_for_any_number_of_processes(shell, monkeypatch, adaptive):
    X1, F1, s1 = _mesh(shell, monkeypatch, 1, adaptive=adaptive)
    assert s1["triangles"] > 1000 and s1["gmsh_batches"] >= 5
    for workers in (0, 2, 3):
        X, F, s = _mesh(shell, monkeypatch, workers, adaptive=adaptive)
        assert np.array_equal(X, X1) and np.array_equal(F, F1), workers
        assert s.get("gmsh_workers", 0 if workers == 0 else None) == workers
    assert not GP._RUNNING


def test_batches_partition_the_surfaces(shell):
    import gmsh
    import tempfile
    folder = tempfile.mkdtemp()
    path = os.path.join(folder, "shell.brep")
    shell.exportBrep(path)
    gmsh.initialize(readConfigFiles=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.option.setNumber("Mesh.MeshSizeMax", 3.0)
        gmsh.model.occ.importShapes(path)
        gmsh.model.occ.synchronize()
        gmsh.model.mesh.generate(1)
        batches, sizes = GS.surface_batches(gmsh)
        again, _ = GS.surface_batches(gmsh)
        surfaces = sorted(t for _, t in gmsh.model.getEntities(2))
    finally:
        gmsh.finalize()
    assert again == batches
    assert sorted(s for b in batches for s in b) == surfaces == list(range(1, len(surfaces) + 1))
    assert [b for b in batches if b] == batches and len(batches) <= GS.BATCHES + 1
    target = sum(sizes) / GS.BATCHES
    assert all(z >= target for z in sizes[:-1])      # only the last batch may fall short
    for b in batches:                                # consecutive tags
        assert b == list(range(b[0], b[-1] + 1))


def test_claims_are_exclusive(tmp_path):
    a, b = GS.claim_in(str(tmp_path)), GS.claim_in(str(tmp_path))
    assert a(0) and not b(0) and b(1) and not a(1) and not a(0)


def test_batched_mesh_matches_one_generate(shell, monkeypatch):
    """The batches change gmsh's random perturbation sequence, not the mesh's sizing: the
    triangle count within 1 % and the same quality bar as one generate(2) of the shell."""
    import gmsh
    import tempfile
    X, F, s = _mesh(shell, monkeypatch, 2, adaptive=True)
    path = os.path.join(tempfile.mkdtemp(), "shell.brep")
    shell.exportBrep(path)
    _, _, tris, _, _ = GS.run_gmsh(gmsh, path, 3.0, True, 6, True, batched=False)
    assert abs(len(F) / len(tris) - 1) < 0.01
    assert s["frac_min_angle_ge_20"] >= 0.99
    assert abs(s["area_mm2"] / s["shell_area_mm2"] - 1) < 0.01


def test_crash_in_one_process_stops_the_others():
    t = time.perf_counter()
    with pytest.raises(GP.GmshCrashed) as info:
        GP.run_tasks("gmsh_child_tasks", "crash_or_hang", [{"crash": False}, {"crash": True}],
                     paths=[_TESTS])
    assert time.perf_counter() - t < 20            # the hanging sibling was stopped
    assert "SIGABRT" in str(info.value) and info.value.entity == (2, 38)
    assert not GP._RUNNING
