"""A FormingSetup whose recompute fails (objects/setup_errors.py), and the session's recent
meshes (objects/setup_recompute.RecentMeshes): one report line for a user error, a traceback
for a bug, ERROR / CANCELLED in StatusMessage, stale results greyed and flagged until a
recompute succeeds, and an undo of a mesh edit that finds its earlier mesh without re-meshing.
Independent truth: the results before the failure, a fresh full recompute, FreeCAD's own
console output (freecadcmd in a subprocess).
"""

import os
import sys
import textwrap

import numpy as np
import pytest

from conftest import REPO, run_freecadcmd


@pytest.fixture
def demo(fc_doc):
    sys.path.insert(0, os.path.join(REPO, "demo"))
    import demo_mold
    sys.path.pop(0)
    import ImoldWorkbench.api as imold
    s = imold.make_forming_setup(fc_doc, demo_mold.add_demo_mold(fc_doc), mesh_size=4.0)
    fc_doc.recompute()
    assert s.State == ["Up-to-date"] and s.RecomputeKind == "full", s.StatusMessage
    return fc_doc, s


def _arrays(feature):
    from ImoldWorkbench.app import fcmesh
    return fcmesh.arrays_from_feature(feature)


def _colours(feature):
    return np.array([c[:3] for c in feature.FaceColors], dtype=float)


_SCRIPT = textwrap.dedent('''
    import sys
    sys.path.insert(0, {repo!r}); sys.path.insert(0, {demo!r})
    import FreeCAD, demo_mold
    import ImoldWorkbench.api as imold
    doc = FreeCAD.newDocument("f")
    s = imold.make_forming_setup(doc, demo_mold.add_demo_mold(doc), mesh_size=6.0)
    doc.recompute()
    def mark(text):
        FreeCAD.Console.PrintError("@@ %s\\n" % text)
    mark("user error")
    s.Margin = 0
    doc.recompute()
    mark("limit %r" % getattr(sys, "tracebacklimit", None))
    mark("bug")
    s.Margin = 20
    s.Proxy.compute = lambda obj: int(None)     # a bug: TypeError
    doc.recompute()
    mark("end %s" % s.State)
''')


def test_user_error_is_one_report_line_and_a_bug_keeps_its_traceback(tmp_path):
    script = tmp_path / "fail.py"
    script.write_text(_SCRIPT.format(repo=REPO, demo=os.path.join(REPO, "demo")))
    r = run_freecadcmd([str(script)], timeout=300)
    text = (r.stdout + r.stderr).replace("\r", "\n")
    lines = [ln.strip() for ln in text.splitlines() if ln.strip() and "Recompute..." not in ln
             and not ln.strip().startswith("(")]
    a = lines.index("@@ user error")
    b = [i for i, ln in enumerate(lines) if ln.startswith("@@ limit")][0]
    user = lines[a + 1:b]
    # our one line, then FreeCAD's own one; no "Traceback", no class path
    assert len(user) == 2, user
    assert user[0].startswith("iMold: forming setup 'FormingSetup' failed: ") and \
        "Margin" in user[0] and "must be > 0" in user[0], user
    # FreeCAD's own line: 0.20 "Recompute failed! ...", 1.0 "<label>: <the reason>"
    assert user[1] in ("Recompute failed! Please check report view.",
                       "FormingSetup: " + user[0][len("iMold: "):]), user
    assert lines[b] == "@@ limit None"        # sys.tracebacklimit put back
    c = lines.index("@@ bug")
    bug = lines[c + 1:]
    assert bug[0] == "Traceback (most recent call last):", bug
    assert any("TypeError" in ln for ln in bug)
    assert "Invalid" in [ln for ln in lines if ln.startswith("@@ end")][0]


def test_failure_marks_stale_and_recovery_restores(demo):
    from ImoldWorkbench.objects.setup_errors import stale_colours
    doc, s = demo
    v0, f0 = _arrays(s.FormedMesh)
    cols0 = _colours(s.FormedMesh)
    stamp = s.SolveStamp
    assert not s.ResultsStale
    s.Alpha = 2.0                                           # outside [0, 1]
    doc.recompute()
    assert "Invalid" in s.State
    assert s.StatusMessage.startswith("ERROR: ") and "Alpha" in s.StatusMessage
    assert "stale" in s.StatusMessage and s.ResultsStale
    assert s.SolveStamp == stamp
    v1, f1 = _arrays(s.FormedMesh)
    assert np.array_equal(v0, v1) and np.array_equal(f0, f1)
    grey = _colours(s.FormedMesh)
    assert np.allclose(grey, stale_colours(cols0), atol=1e-6)
    assert np.allclose(_colours(s.SubstrateMesh), grey, atol=1e-6)
    # greyed: saturation far below the stretch map's
    assert (grey.max(axis=1) - grey.min(axis=1)).max() < 0.2 < \
        (cols0.max(axis=1) - cols0.min(axis=1)).max()
    assert "Touched" not in s.FormedMesh.State       # display only, nothing to recompute
    # a second failure keeps the same grey (not greyed twice)
    s.Alpha = 3.0
    doc.recompute()
    assert np.allclose(_colours(s.FormedMesh), grey, atol=1e-6)
    # fixed: the saved map is still valid for the old alpha -> results only, colours back
    s.Alpha = 0.2143
    doc.recompute()
    assert s.State == ["Up-to-date"] and not s.ResultsStale
    assert s.RecomputeKind == "results" and s.StatusMessage.startswith("OK")
    assert np.allclose(_colours(s.FormedMesh), cols0, atol=1e-6)


def test_cancel_says_cancelled_and_keeps_results(demo):
    from ImoldWorkbench.Solver import SolveCancelled
    doc, s = demo
    stamp, facets = s.SolveStamp, s.FormedMesh.Mesh.CountFacets
    calls = []

    def cancel():
        calls.append(1)
        return len(calls) >= 2
    s.Proxy.cancel = cancel
    s.Alpha = 0.4
    doc.recompute()
    s.Proxy.cancel = None
    assert isinstance(s.Proxy.last_error, SolveCancelled)
    assert s.StatusMessage.startswith("CANCELLED: ") and s.ResultsStale
    assert s.SolveStamp == stamp and s.FormedMesh.Mesh.CountFacets == facets
    assert "cancelled" in s.getStatusString()
    doc.recompute()
    assert s.State == ["Up-to-date"] and s.SolvedAlpha == pytest.approx(0.4)
    assert not s.ResultsStale


def test_a_recompute_inside_a_recompute_is_refused(demo):
    from ImoldWorkbench.objects import forming_setup
    from ImoldWorkbench.objects.setup_errors import Busy
    doc, s = demo
    stamp = s.SolveStamp
    forming_setup._COMPUTING.append("Other")
    try:
        s.Alpha = 0.3
        doc.recompute()
    finally:
        forming_setup._COMPUTING.remove("Other")
    assert isinstance(s.Proxy.last_error, Busy) and "'Other' is being computed" in \
        s.StatusMessage
    assert s.SolveStamp == stamp
    doc.recompute()
    assert s.State == ["Up-to-date"] and s.SolvedAlpha == pytest.approx(0.3)


def test_undo_of_a_mesh_edit_finds_the_earlier_mesh(demo):
    doc, s = demo
    doc.UndoMode = 1
    v0, f0 = _arrays(s.FormedMesh)
    uv0 = _arrays(s.SubstrateMesh)[0]
    tri0, mkey0 = s.Triangles, s.MeshKey
    doc.openTransaction("Edit MeshSize")
    s.MeshSize = 3.0
    doc.commitTransaction()
    doc.recompute()                            # outside the transaction (console, Std_Refresh)
    assert s.RecomputeKind == "full" and s.Triangles != tri0
    doc.undo()
    assert s.MeshSize.Value == 4.0 and "Touched" in s.State
    doc.recompute()
    assert s.RecomputeKind == "cached", s.StatusMessage
    assert "not re-meshed" in s.StatusMessage and s.MeshKey == mkey0
    v1, f1 = _arrays(s.FormedMesh)
    assert np.array_equal(v0, v1) and np.array_equal(f0, f1)
    assert np.array_equal(_arrays(s.SubstrateMesh)[0], uv0)   # the same map, not re-solved
    assert s.Triangles == tri0 and s.SolveSeconds < 0.5
    # the cached mesh with another alpha: solved on it (warm start), still not re-meshed
    s.MeshSize = 3.0
    doc.recompute()
    assert s.RecomputeKind == "cached"
    s.MeshSize = 4.0
    s.Alpha = 0.5
    doc.recompute()
    assert s.RecomputeKind == "cached" and s.SolvedAlpha == 0.5
    uv_cached = _arrays(s.SubstrateMesh)[0]
    assert np.abs(uv_cached - uv0).max() > 0.1             # really solved again
    # independent truth: a full recompute (tessellated, cold start) at the same parameters
    s.Proxy.incremental = False
    s.touch()
    doc.recompute()
    assert s.RecomputeKind == "full" and s.Triangles == tri0
    assert np.array_equal(_arrays(s.FormedMesh)[1], f0)
    assert np.allclose(_arrays(s.SubstrateMesh)[0], uv_cached, atol=1e-3)     # mm


def test_recent_meshes_keeps_the_last_few():
    from ImoldWorkbench.objects.setup_recompute import RecentMeshes
    made = []

    def factory(k):
        def make():
            made.append(k)
            return type("Snap", (), {"solutions": {}})()
        return make
    r = RecentMeshes(size=2)
    r.remember("m1", "s1", factory("m1"), "map11")
    r.remember("m1", "s2", factory("m1"), "map12")
    assert made == ["m1"] and r.solution("m1", "s1") == "map11" and r.solution("m1", "s2") == \
        "map12"
    r.remember("m1", "s3", factory("m1"), "map13")          # oldest solution dropped
    assert r.solution("m1", "s1") is None and r.solution("m1", "s3") == "map13"
    r.remember("m2", "t1", factory("m2"), "map21")
    r.remember("m1", "s3", factory("m1"), "map13")          # m1 used again: most recent
    r.remember("m3", "u1", factory("m3"), "map31")          # m2 (oldest) dropped
    assert r.mesh("m2") is None and r.mesh("m1") is not None and len(r) == 2
    assert r.mesh("nope") is None and r.solution("nope", "x") is None


def test_stored_map_says_when_it_is_stale(demo):
    from ImoldWorkbench.objects.stored_map import get_forming_map, results_stale
    doc, s = demo
    uv = get_forming_map(s).uv.copy()
    assert not results_stale(s)
    s.MeshSize = -1.0
    doc.recompute()
    assert results_stale(s) and np.array_equal(get_forming_map(s).uv, uv)   # the last good map
    s.MeshSize = 4.0
    doc.recompute()
    assert not results_stale(s)
