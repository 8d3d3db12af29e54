"""fcmesh.mesh_from_arrays builds large meshes through a binary PLY file (FreeCAD's C++ reader):
the same points (float32) and facets in the same order as FreeCAD's own tuple constructor,
and the slow path whenever the reader would change the mesh."""

import os
import sys

import numpy as np
import pytest

_REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
for _p in (_REPO, "/usr/lib/freecad-python3/lib"):
    if _p not in sys.path:
        sys.path.append(_p)

FreeCAD = pytest.importorskip("FreeCAD")
Mesh = pytest.importorskip("Mesh")

from ImoldWorkbench.app import fcmesh  # noqa: E402


def _wavy_grid(n=90, seed=3):
    """An irregular (jittered, shuffled) 2 (n-1)^2-triangle sheet: V (n*n,3) mm, F (m,3)."""
    rng = np.random.default_rng(seed)
    x, y = np.meshgrid(np.linspace(0, 100, n), np.linspace(0, 80, n))
    V = np.column_stack([x.ravel(), y.ravel(), 5 * np.sin(x.ravel() / 9) * np.cos(y.ravel() / 7)])
    V[:, :2] += rng.uniform(-0.2, 0.2, (len(V), 2))
    i = np.arange(n - 1)
    I, J = np.meshgrid(i, i)
    a = (I * n + J).ravel()
    F = np.concatenate([np.column_stack([a, a + 1, a + n]), np.column_stack([a + 1, a + n + 1,
                                                                             a + n])])
    perm = rng.permutation(len(V))            # vertex order unrelated to the facet order
    inv = np.empty_like(perm)
    inv[perm] = np.arange(len(V))
    return V[perm], inv[F][rng.permutation(len(F))]


def _arrays(mesh):
    points, facets = mesh.Topology
    return (np.array([(p.x, p.y, p.z) for p in points]), np.array(facets, dtype=np.int64))


def _tuple_mesh(V, F):
    return Mesh.Mesh((list(map(FreeCAD.Vector, V.tolist())), [tuple(f) for f in F.tolist()]))


def test_ply_path_equals_the_tuple_constructor():
    V, F = _wavy_grid()
    assert len(F) >= fcmesh.PLY_MIN_FACETS
    via_ply = fcmesh._mesh_via_ply(Mesh, V, F)
    assert via_ply is not None
    Pp, Fp = _arrays(via_ply)
    Pt, Ft = _arrays(_tuple_mesh(V, F))
    assert np.array_equal(Fp, F) and np.array_equal(Ft, F)
    assert np.array_equal(Pp, Pt)
    assert np.array_equal(Pp, V.astype(np.float32).astype(float))     # float32, to nearest
    got = fcmesh.mesh_from_arrays(V, F)
    assert np.array_equal(_arrays(got)[1], F)
    assert np.array_equal(fcmesh.arrays_from_mesh(got)[0], fcmesh.stored_points(V))


def test_reader_changes_fall_back_to_the_tuple_path():
    V, F = _wavy_grid()
    # an unreferenced point: the PLY reader drops it, FreeCAD's tuple constructor keeps it
    V2 = np.vstack([V, [[500.0, 500.0, 500.0]]])
    assert fcmesh._mesh_via_ply(Mesh, V2, F) is None
    m = fcmesh.mesh_from_arrays(V2, F)
    assert m.CountPoints == len(V2) and m.CountFacets == len(F)
    assert np.array_equal(_arrays(m)[1], F)


def test_no_temporary_space_falls_back(monkeypatch):
    import tempfile
    V, F = _wavy_grid()

    def full(*a, **k):
        raise OSError(28, "No space left on device")
    monkeypatch.setattr(tempfile, "mkstemp", full)
    assert fcmesh._mesh_via_ply(Mesh, V, F) is None
    assert np.array_equal(_arrays(fcmesh.mesh_from_arrays(V, F))[1], F)


def test_bad_input_errors_unchanged():
    V, F = _wavy_grid(20)
    with pytest.raises(ValueError, match=r"vertices must have shape \(n,3\)"):
        fcmesh.mesh_from_arrays(V[:, :2], F)
    bad = V.copy()
    bad[7, 1] = np.nan
    with pytest.raises(ValueError, match="vertices contain NaN or inf \\(first at row 7\\)"):
        fcmesh.mesh_from_arrays(bad, F)
    with pytest.raises(ValueError, match=r"face indices must lie in \[0, 400\)"):
        fcmesh.mesh_from_arrays(V, F + 1)
