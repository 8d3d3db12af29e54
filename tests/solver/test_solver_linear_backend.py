"""The forming map's sparse backends (Solver/linsolve.py): every backend that is installed solves
the same map to solver tolerance, a forced backend is really the one used (or fails clearly), and
SuperLU's ordering cannot fall off the MMD cliff of issue 10 (checked by structure and fill, not
by timing)."""

import sys

import numpy as np
import pytest
import scipy.sparse as sp

from ImoldWorkbench.Solver import TriMesh, solve_forming_map
from ImoldWorkbench.Solver import linsolve
from ImoldWorkbench.Solver.linsolve import (BACKEND_ENV, BACKENDS, BackendUnavailable,
                                            _Factorised, available_backends)
from ImoldWorkbench.Solver.mapping import gradient_operator
from solver_meshes import hemisphere_cap, hemisphere_on_sheet


def _free_system(V, F, clamped=False):
    """K_ff (the forming map's factorised matrix) of a mesh, pins as the solver chooses them."""
    mesh = TriMesh(V, F)
    G, areas = gradient_operator(mesh.vertices, mesh.faces)
    K = (G.T @ sp.diags(np.repeat(areas, 2)) @ G).tocsr()
    idx = mesh.boundary_loop if clamped else mesh.boundary_loop[:1]
    free = np.ones(K.shape[0], dtype=bool)
    free[idx] = False
    fi = np.flatnonzero(free)
    return sp.csc_matrix(K[fi][:, fi])


def _icosphere_cap(subdivisions):
    """The regular hemisphere cap of issue 10 in trimesh's vertex order (faces with z > 0)."""
    trimesh = pytest.importorskip("trimesh")
    m = trimesh.creation.icosphere(subdivisions=subdivisions, radius=50.0)
    V, F = np.asarray(m.vertices), np.asarray(m.faces)
    F = F[V[F].mean(axis=1)[:, 2] > 0]
    used = np.unique(F)
    remap = np.full(len(V), -1)
    remap[used] = np.arange(len(used))
    return V[used], remap[F]


@pytest.fixture(scope="module")
def cap():
    return hemisphere_cap(50.0, 3.0)


@pytest.fixture(scope="module")
def reference(cap):
    """The map with the first backend available (CHOLMOD in the venv)."""
    V, F = cap
    return solve_forming_map(V, F, alpha=0.2143, boundary="free")


@pytest.mark.parametrize("backend", BACKENDS)
def test_each_backend_is_used_and_agrees(monkeypatch, cap, reference, backend):
    if backend not in available_backends():
        pytest.skip(f"{backend} is not installed here")
    monkeypatch.setenv(BACKEND_ENV, backend)
    V, F = cap
    fm = solve_forming_map(V, F, alpha=0.2143, boundary="free")
    assert fm.solver_backend == backend
    assert fm.converged and fm.iterations == reference.iterations
    assert abs(fm.energy - reference.energy) <= 1e-9 * reference.energy
    size = np.ptp(reference.uv, axis=0).max()
    assert np.max(np.abs(fm.uv - reference.uv)) < 1e-8 * size
    assert np.max(np.abs(fm.stretches() - reference.stretches())) < 1e-8


@pytest.mark.parametrize("backend", BACKENDS)
def test_each_backend_agrees_on_a_clamped_sheet(backend):
    if backend not in available_backends():
        pytest.skip(f"{backend} is not installed here")
    V, F = hemisphere_on_sheet(50.0, 200.0, 8.0)
    A = _free_system(V, F, clamped=True)
    b = np.random.default_rng(3).standard_normal((A.shape[0], 2))
    f = _Factorised(A, backend=backend)
    assert f.backend == backend
    x = f.solve(b)
    assert np.max(np.abs(A @ x - b)) < 1e-10 * np.max(np.abs(b)) * A.shape[0]
    x1 = f.solve(b[:, 0])                     # one right-hand side (n,) as well as (n,k)
    assert x1.shape == (A.shape[0],) and np.allclose(x1, x[:, 0], rtol=0, atol=1e-12)


def test_auto_order_falls_back_without_the_compiled_backends(monkeypatch, cap):
    monkeypatch.delenv(BACKEND_ENV, raising=False)
    monkeypatch.setitem(sys.modules, "sksparse", None)
    monkeypatch.setitem(sys.modules, "sksparse.cholmod", None)
    A = _free_system(*cap)
    want = "cholespy" if "cholespy" in available_backends() else "superlu"
    assert _Factorised(A).backend == want
    monkeypatch.setitem(sys.modules, "cholespy", None)
    assert available_backends() == ["superlu"]
    assert _Factorised(A).backend == "superlu"


def test_forced_backend_that_is_missing_fails_clearly(monkeypatch, cap):
    A = _free_system(*cap)
    monkeypatch.setitem(sys.modules, "cholespy", None)
    monkeypatch.setenv(BACKEND_ENV, "cholespy")
    with pytest.raises(BackendUnavailable, match="cholespy"):
        _Factorised(A)
    monkeypatch.setenv(BACKEND_ENV, "umfpack")
    with pytest.raises(ValueError, match=BACKEND_ENV):
        _Factorised(A)
    with pytest.raises(ValueError, match="backend="):
        _Factorised(A, backend="umfpack")


@pytest.mark.parametrize("backend", ["cholmod", "cholespy"])
def test_an_indefinite_matrix_is_still_solved(backend):
    """CHOLMOD (scikit-sparse) may take it with LDL'; cholespy's LL' rejects it, then SuperLU."""
    if backend not in available_backends():
        pytest.skip(f"{backend} is not installed here")
    A = sp.csc_matrix(np.array([[1.0, 2.0], [2.0, 1.0]]))   # symmetric, indefinite, regular
    f = _Factorised(A, backend=backend)
    if backend == "cholespy":
        assert f.backend == "superlu" and "cholespy" in f.rejected
    assert np.allclose(A @ f.solve(np.array([1.0, 0.0])), [1.0, 0.0])


@pytest.mark.parametrize("backend", BACKENDS)
def test_singular_matrix_is_reported_by_every_backend(backend):
    if backend not in available_backends():
        pytest.skip(f"{backend} is not installed here")
    with pytest.raises(linsolve._SingularSystem):
        _Factorised(sp.csc_matrix(np.array([[1.0, 1.0], [1.0, 1.0]])), backend=backend)


def test_superlu_is_renumbered_before_mmd(monkeypatch):
    """Issue 10's cliff: SuperLU's MMD_AT_PLUS_A took 125 s to order a regular icosphere cap in
    trimesh's vertex order (1-2 s after a renumbering). SuperLU must get the matrix renumbered by
    the module's fixed permutation, never the caller's order, and the answer must come back in
    the caller's order."""
    import scipy.sparse.linalg as spla
    V, F = _icosphere_cap(5)                   # 10k triangles, 5k unknowns
    A = _free_system(V, F)
    n = A.shape[0]
    seen = {}
    real = spla.splu

    def spy(M, permc_spec=None, **kw):
        seen.update(spec=permc_spec, matrix=M.copy(), kw=kw)
        return real(M, permc_spec=permc_spec, **kw)
    monkeypatch.setattr(spla, "splu", spy)
    f = _Factorised(A, backend="superlu")
    p = linsolve._renumbering(n)
    assert seen["spec"] == "MMD_AT_PLUS_A" and linsolve.SUPERLU_ORDERING == "random+MMD_AT_PLUS_A"
    assert seen["kw"]["options"] == {"SymmetricMode": True}
    assert np.mean(p == np.arange(n)) < 0.01           # hardly a vertex keeps its number
    assert np.array_equal(p, linsolve._renumbering(n))  # and the same every time
    assert abs(seen["matrix"] - A[p][:, p]).max() == 0
    b = np.random.default_rng(1).standard_normal(n)
    assert np.max(np.abs(A @ f.solve(b) - b)) < 1e-9


def test_superlu_fill_on_a_regular_cap_stays_low():
    """nnz(L + U) of the 41k-triangle icosphere cap (20k unknowns) against a bound 1.15x above
    MMD's fill in the caller's order (1.84M; after the renumbering about 1.8M; COLAMD 2.4M,
    reverse Cuthill-McKee + MMD 2.1M)."""
    V, F = _icosphere_cap(6)
    A = _free_system(V, F)
    f = _Factorised(A, backend="superlu")
    assert A.shape[0] > 20000
    assert f.fill() < 1.15 * 1.84e6


def test_freecad_interpreter_gets_cholespy(system_python, cap, reference):
    """Inside FreeCAD's own interpreter (/usr/bin/python3 with Debian's numpy 1.24, after
    `import FreeCAD`, which adds AdditionalPythonPackages as the GUI and freecadcmd do) the
    installer's cholespy is found and gives the venv's map."""
    import json
    import os
    import tempfile
    V, F = cap
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "cap.npz")
        np.savez(path, V=V, F=F)
        code = ("import json, sys, numpy as np\n"
                "from ImoldWorkbench.app.freecad_env import ensure_freecad\n"
                "ensure_freecad()\n"
                "from ImoldWorkbench.Solver import solve_forming_map\n"
                "d = np.load(sys.argv[1])\n"
                "fm = solve_forming_map(d['V'], d['F'], alpha=0.2143, boundary='free')\n"
                "np.save(sys.argv[1] + '.uv.npy', fm.uv)\n"
                "print('RESULT ' + json.dumps({'backend': fm.solver_backend, 'numpy': "
                "np.__version__, 'energy': fm.energy}))\n")
        # "auto" even when this run forces a backend (IMOLD_SPARSE_BACKEND=... pytest)
        p = system_python(code, args=[path], timeout=300, env={BACKEND_ENV: "auto"})
        assert p.returncode == 0, p.stderr[-2000:]
        res = json.loads([ln for ln in p.stdout.splitlines() if ln.startswith("RESULT ")][-1][7:])
        uv = np.load(path + ".uv.npy")
    assert res["backend"] == "cholespy", ("FreeCAD's interpreter has no cholespy: run "
                                          "tools/install.sh", res)
    assert abs(res["energy"] - reference.energy) <= 1e-9 * reference.energy
    assert np.max(np.abs(uv - reference.uv)) < 1e-8 * np.ptp(reference.uv, axis=0).max()
