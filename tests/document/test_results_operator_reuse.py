"""FormingSetup._results reuses the solve's gradient operator for the stored map when the
points are identical (the solve runs on the float32 points the document stores): one
gradient_operator build per full recompute instead of two, and the same results. Independent
truth: the stored map's stretches against a map rebuilt from the saved meshes with an operator
of its own."""

import numpy as np
import pytest


@pytest.fixture
def counted(freecad, monkeypatch):
    from ImoldWorkbench.Solver import mapping
    calls = []
    real = mapping.gradient_operator

    def counting(vertices, faces):
        calls.append(len(faces))
        return real(vertices, faces)
    monkeypatch.setattr(mapping, "gradient_operator", counting)
    doc = freecad.newDocument("operator_reuse")
    yield doc, calls
    freecad.closeDocument(doc.Name)


def test_full_recompute_builds_the_gradient_operator_once(counted):
    import ImoldWorkbench.api as imold
    from ImoldWorkbench.app import fcmesh
    from ImoldWorkbench.objects.stored_map import get_forming_map
    from ImoldWorkbench.Solver import FormingMap
    from fc_molds import add_mold, hemisphere
    doc, calls = counted
    s = imold.make_forming_setup(doc, add_mold(doc, hemisphere(30.0)), mesh_size=5.0)
    doc.recompute()
    assert s.RecomputeKind == "full" and s.SolveStamp, s.StatusMessage
    assert calls == [s.Triangles], calls          # the solve's; the stored map reused it
    fm = get_forming_map(s)
    V, F = fcmesh.arrays_from_mesh(s.FormedMesh.Mesh)
    uv = fcmesh.arrays_from_mesh(s.SubstrateMesh.Mesh)[0][:, :2]
    fresh = FormingMap.from_arrays(V, F, uv, alpha=s.Alpha)
    np.testing.assert_allclose(fm.areal_stretch(), fresh.areal_stretch(), rtol=1e-9)
    np.testing.assert_allclose(fm.stretches(), fresh.stretches(), rtol=1e-9)
    assert s.MaxArealStretch == pytest.approx(float(fresh.areal_stretch().max()), rel=1e-9)
