"""A re-solve with the caller's system_cache validates the saved mesh once
(mapping._validated_mesh): same answer bit for bit, no second TriMesh validation, and a mesh
changed in place (even to an invalid one) is validated again, never taken from the cache."""

import numpy as np
import pytest

from ImoldWorkbench.Solver import solve_forming_map
from ImoldWorkbench.Solver.mesh import MeshError, TriMesh
from solver_meshes import hemisphere_on_sheet


@pytest.fixture
def counting(monkeypatch):
    calls = []
    orig = TriMesh._validate

    def validate(self, require_disk):
        calls.append(len(self.faces))
        return orig(self, require_disk)
    monkeypatch.setattr(TriMesh, "_validate", validate)
    return calls


def test_resolve_validates_once_and_gives_the_same_map(counting):
    V, F = hemisphere_on_sheet()
    cache = {}
    a = solve_forming_map(V, F, alpha=0.2143, system_cache=cache)
    b = solve_forming_map(V, F, alpha=0.25, system_cache=cache)
    c = solve_forming_map(V, F, alpha=0.2143, system_cache=cache)
    assert counting == [len(F)]                      # validated by the first solve only
    assert np.array_equal(a.uv, c.uv) and not np.allclose(a.uv, b.uv)
    ref = solve_forming_map(V, F, alpha=0.25)        # no cache: validated again
    assert len(counting) == 2 and np.allclose(b.uv, ref.uv, atol=1e-6)


def test_a_mesh_changed_in_place_is_validated_again(counting):
    V, F = hemisphere_on_sheet()
    V, F = V.copy(), F.copy()
    cache = {}
    solve_forming_map(V, F, system_cache=cache)
    V[F[0, 0]] = np.nan                             # the caller's own array, changed
    with pytest.raises(MeshError, match="non-finite"):
        solve_forming_map(V, F, system_cache=cache)
    assert len(counting) == 2
