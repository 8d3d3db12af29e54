"""Incremental recompute of a FormingSetup (objects/setup_recompute.py): a change of alpha or
tolerance re-solves on the saved mesh, warm-started; a change of thickness only refreshes the
results; the mold, the frame or the mesh size re-tessellate. Independent truth: a full
recompute of the same setup (incremental off) at the same parameters, and the saved meshes.
"""

import os
import sys

import numpy as np
import pytest

from conftest import REPO


@pytest.fixture
def setup(freecad):
    sys.path.insert(0, os.path.join(REPO, "demo"))
    import demo_mold
    sys.path.pop(0)
    import ImoldWorkbench.api as imold
    doc = freecad.newDocument("incremental")
    mold = demo_mold.add_demo_mold(doc)
    s = imold.make_forming_setup(doc, mold, mesh_size=4.0)
    doc.recompute()
    assert s.RecomputeKind == "full" and s.SolveStamp, s.StatusMessage
    name = doc.Name
    yield doc, s
    if name in freecad.listDocuments():
        freecad.closeDocument(name)


def _arrays(feature):
    from ImoldWorkbench.app import fcmesh
    return fcmesh.arrays_from_feature(feature)


def test_thickness_only_refreshes_the_results_and_keeps_the_map(setup):
    doc, s = setup
    stamp, t_min, uv = s.SolveStamp, s.MinThickness.Value, _arrays(s.SubstrateMesh)[0]
    s.SheetThickness = 1.5
    doc.recompute()
    assert s.RecomputeKind == "results" and "results refreshed" in s.StatusMessage
    assert s.SolveStamp == stamp                       # dependants keep their map
    assert s.MinThickness.Value == pytest.approx(t_min * 1.5 / 0.75, rel=1e-12)
    assert np.array_equal(_arrays(s.SubstrateMesh)[0], uv)
    doc.recompute()                                    # nothing changed: nothing recomputed
    assert s.SolveStamp == stamp


def test_alpha_re_solves_on_the_saved_mesh_like_a_full_recompute(setup):
    doc, s = setup
    v0, f0 = _arrays(s.FormedMesh)
    uv0 = _arrays(s.SubstrateMesh)[0]
    stamp, warnings, unreliable = s.SolveStamp, list(s.Warnings), list(s.UnreliableFacets)
    s.Alpha = 0.6
    doc.recompute()
    assert s.RecomputeKind == "re-solve" and "re-solved on the saved mesh" in s.StatusMessage
    assert s.SolveStamp != stamp and s.SolvedAlpha == 0.6 and s.Converged
    v1, f1 = _arrays(s.FormedMesh)
    assert np.array_equal(v0, v1) and np.array_equal(f0, f1)      # not re-meshed
    assert not np.allclose(_arrays(s.SubstrateMesh)[0], uv0)       # a new map
    assert list(s.Warnings) == warnings and list(s.UnreliableFacets) == unreliable
    inc = {p: getattr(s, p) for p in ("MaxArealStretch", "MinArealStretch", "MaxStretch",
                                      "MinThicknessRatio", "Energy")}
    uv_inc = _arrays(s.SubstrateMesh)[0]
    # the stored map is the one shown (as after reopening)
    from ImoldWorkbench.objects.stored_map import get_forming_map, map_from_meshes
    assert np.array_equal(map_from_meshes(s).uv, get_forming_map(s).uv)
    s.Proxy.incremental = False
    s.touch()
    doc.recompute()
    assert s.RecomputeKind == "full"
    assert np.array_equal(_arrays(s.FormedMesh)[1], f0)          # the same mesh again
    for p, v in inc.items():
        assert getattr(s, p) == pytest.approx(v, rel=1e-4), p
    assert np.abs(_arrays(s.SubstrateMesh)[0] - uv_inc).max() < 1e-3     # mm
    s.Proxy.incremental = True
    s.Tolerance = 1e-6
    doc.recompute()
    assert s.RecomputeKind == "re-solve" and s.Iterations <= 2     # already converged there


@pytest.mark.parametrize("change", ["Margin", "MeshSize", "BaseFace", "mold placement"])
def test_mesh_inputs_re_tessellate(setup, change):
    import FreeCAD
    doc, s = setup
    if change == "Margin":
        s.Margin = 25.0
    elif change == "MeshSize":
        s.MeshSize = 5.0
    elif change == "BaseFace":
        from ImoldWorkbench.app.mold_shape import mold_solid_shape
        from ImoldWorkbench.app.tessellation import find_base_face
        s.BaseFace = find_base_face(mold_solid_shape(s.Mold), (0, 0, 1))
    else:
        s.Mold.Placement = FreeCAD.Placement(FreeCAD.Vector(3, 0, 0), FreeCAD.Rotation())
    doc.recompute()
    assert s.RecomputeKind == "full" and "full recompute" in s.StatusMessage


def test_re_solve_after_reopening(setup, tmp_path):
    import FreeCAD
    doc, _s = setup
    path = str(tmp_path / "incremental.FCStd")
    doc.saveAs(path)
    FreeCAD.closeDocument(doc.Name)
    doc2 = FreeCAD.openDocument(path)
    try:
        s2 = doc2.getObject("FormingSetup")
        v0 = _arrays(s2.FormedMesh)[0]
        s2.Alpha = 0.4
        doc2.recompute()
        assert s2.RecomputeKind == "re-solve", s2.StatusMessage
        assert np.array_equal(_arrays(s2.FormedMesh)[0], v0)
    finally:
        FreeCAD.closeDocument(doc2.Name)


def test_a_file_saved_before_the_keys_keeps_its_map(freecad, tmp_path):
    """The 0.1.0 demo (no MeshKey): on opening, the saved meshes are taken as made from the
    mold and parameters as they are, so touching everything (what FreeCAD 1.0 does to an older
    file) and recomputing keeps the map and the traces' numbers."""
    import shutil
    src = os.path.join(REPO, "tests", "fixtures", "v0_1_0", "demo.FCStd")
    path = str(tmp_path / "legacy.FCStd")
    shutil.copy(src, path)
    doc = freecad.openDocument(path)
    try:
        import ImoldWorkbench.api as imold
        s = next(o for o in doc.Objects if imold.is_forming_setup(o))
        assert s.MeshKey and s.SolveKey and not s.AdaptiveMesh     # adopted, uniform as saved
        assert "Touched" not in s.State
        stamp = s.SolveStamp
        traces = {t.Label: (t.MaxLocalStrain, t.Length3D.Value) for t in doc.Objects
                  if "MaxLocalStrain" in t.PropertiesList}
        assert traces
        for o in doc.Objects:
            o.touch()
        doc.recompute()
        assert s.RecomputeKind == "results" and s.SolveStamp == stamp
        for t in doc.Objects:
            if t.Label in traces:
                assert (t.MaxLocalStrain, t.Length3D.Value) == pytest.approx(traces[t.Label],
                                                                             rel=1e-12)
        s.Alpha = 0.3                    # a real change still re-solves, on the saved mesh
        doc.recompute()
        assert s.RecomputeKind == "re-solve"
    finally:
        freecad.closeDocument(doc.Name)
