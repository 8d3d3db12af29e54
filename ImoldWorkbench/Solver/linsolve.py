"""Sparse symmetric positive definite systems of the forming map: factorise once, solve many times.

Backends, tried in this order (the first one that imports and accepts the matrix is used):

* "cholmod": scikit-sparse's CHOLMOD (supernodal, AMD), built against Debian's SuiteSparse;
  the project venv has it.
* "cholespy": cholespy's bundled CHOLMOD (simplicial LL', METIS nested dissection). One
  self-contained wheel (nanobind, no numpy C API, so numpy 1.24 and 2.x alike): tools/install.sh
  puts it into FreeCAD's AdditionalPythonPackages, so FreeCAD's own interpreter (GUI,
  freecadcmd: Debian's numpy 1.24 / scipy 1.10) gets a Cholesky too.
* "superlu": scipy's SuperLU, always there. Its MMD_AT_PLUS_A ordering gives the least fill on
  our matrices (COLAMD: 1.4-1.6x more, and slower at 1M) but is pathologically slow on some
  vertex orders: a regular icosphere cap in trimesh's order took 125 s to order at 163k
  triangles, 1-2 s after renumbering. The unknowns are therefore first renumbered by a fixed
  pseudo-random permutation (seeded: the same matrix always gets the same factor), which
  breaks any structure of the input order that minimum degree's tie-breaking could trip on;
  measured, its fill is that of MMD on the original order within +-4% (reverse Cuthill-McKee
  also avoids the cliff but fills 0-16% more).

IMOLD_SPARSE_BACKEND=cholmod|cholespy|superlu (or the ``backend`` argument) forces one backend
(tests, benchmarks, a user ruling one out); "auto" or unset tries them in order. A forced backend
that is not installed raises BackendUnavailable. A matrix that a Cholesky backend rejects (not
numerically positive definite) still goes to SuperLU, which solves or reports it singular.
"""

import contextlib
import os
import sys

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

BACKENDS = ("cholmod", "cholespy", "superlu")
BACKEND_ENV = "IMOLD_SPARSE_BACKEND"
# SuperLU's column ordering, applied after the seeded random renumbering (_renumbering).
SUPERLU_ORDERING = "random+MMD_AT_PLUS_A"
_RENUMBER_SEED = 20261215


class _SingularSystem(RuntimeError):
    """The sparse system could not be factorised or solved (exactly singular / non-finite)."""


class BackendUnavailable(ImportError):
    """A forced sparse backend (IMOLD_SPARSE_BACKEND or backend=...) is not installed."""


class _NotPositiveDefinite(Exception):
    """A Cholesky backend rejected the matrix; the next backend (SuperLU) may still solve it."""


def _cholmod(A):
    try:
        from sksparse.cholmod import CholmodError, cholesky
    except ImportError as exc:
        raise BackendUnavailable(f"scikit-sparse (CHOLMOD) is not installed: {exc}") from None
    try:
        f = cholesky(A)
    except CholmodError as exc:
        raise _NotPositiveDefinite(str(exc)) from exc
    return f, f


@contextlib.contextmanager
def _c_stdout_to_stderr():
    """File descriptor 1 goes to 2 meanwhile: cholespy's CHOLMOD prints its warnings ("not
    positive definite") with C printf, which would otherwise land in a command's JSON output."""
    try:
        sys.stdout.flush()
        saved = os.dup(1)
        os.dup2(2, 1)
    except (OSError, ValueError, AttributeError):
        yield                                  # no usable descriptors (embedded): leave them
        return
    try:
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)


def _cholespy(A):
    try:
        import cholespy
    except ImportError as exc:
        raise BackendUnavailable(f"cholespy is not installed: {exc}") from None
    n = A.shape[0]
    if A.nnz >= 2 ** 31 - 1:
        raise _NotPositiveDefinite("too many entries for cholespy's 32-bit indices")
    # CHOLMOD reads the lower triangle of a sorted CSC matrix (stype -1); 32-bit indices.
    A = A.copy()
    A.sum_duplicates()
    A.sort_indices()
    try:
        with _c_stdout_to_stderr():
            s = cholespy.CholeskySolverD(n, np.ascontiguousarray(A.indptr, dtype=np.int32),
                                         np.ascontiguousarray(A.indices, dtype=np.int32),
                                         np.ascontiguousarray(A.data, dtype=np.float64),
                                         cholespy.MatrixType.CSC)
    except ValueError as exc:                  # "Matrix is not positive definite!"
        raise _NotPositiveDefinite(str(exc)) from exc

    def solve(b):
        b = np.ascontiguousarray(b, dtype=np.float64)
        x = np.empty_like(b)
        s.solve(b, x)
        return x
    return s, solve


def _renumbering(n):
    """The fixed permutation (n,) applied before SuperLU's minimum degree ordering."""
    return np.random.default_rng(_RENUMBER_SEED).permutation(n)


def _superlu(A):
    """SuperLU in symmetric mode after the renumbering (see the module docstring)."""
    p = _renumbering(A.shape[0])
    Ap = A[p][:, p].tocsc()
    try:
        lu = spla.splu(Ap, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                       options=dict(SymmetricMode=True))
    except RuntimeError as exc:                # "Factor is exactly singular"
        raise _SingularSystem(str(exc)) from exc
    del Ap

    def solve(b):
        b = np.asarray(b, dtype=float)
        x = np.empty_like(b)
        x[p] = lu.solve(np.ascontiguousarray(b[p]))
        return x
    return lu, solve


_FACTORISE = {"cholmod": _cholmod, "cholespy": _cholespy, "superlu": _superlu}


def requested_backend(backend=None):
    """The backend asked for: ``backend`` or $IMOLD_SPARSE_BACKEND, "auto" when neither is set."""
    name = (backend or os.environ.get(BACKEND_ENV) or "auto").strip().lower()
    if name != "auto" and name not in BACKENDS:
        raise ValueError(f"unknown sparse backend {name!r} (from "
                         f"{'backend=' if backend else BACKEND_ENV}); use one of "
                         f"{BACKENDS + ('auto',)}")
    return name


def available_backends():
    """The backends that import in this interpreter, in the order they are tried."""
    out = []
    for name, module in (("cholmod", "sksparse.cholmod"), ("cholespy", "cholespy")):
        try:
            __import__(module)
            out.append(name)
        except ImportError:
            pass
    return out + ["superlu"]


class _Factorised:
    """A symmetric positive definite sparse matrix A (n,n) factorised once, solved many times.

    ``backend``: None (then $IMOLD_SPARSE_BACKEND, else "auto"), "auto", or one of BACKENDS.
    After construction ``backend`` names the one used. ``solve(b)`` takes b (n,) or (n,k).

    Raises _SingularSystem when the matrix is numerically singular (SuperLU's "Factor is exactly
    singular", a Cholesky failure that LU cannot rescue) or a solve returns non-finite values;
    BackendUnavailable when a forced backend is not installed.
    """

    def __init__(self, A, backend=None):
        A = sp.csc_matrix(A)
        want = requested_backend(backend)
        if not np.all(np.isfinite(A.data)):
            raise _SingularSystem("the system matrix has non-finite entries")
        order = BACKENDS if want == "auto" else (want,)
        self.rejected = {}                     # backend -> why it did not take the matrix
        for name in order:
            try:
                self._factor, self._solve = _FACTORISE[name](A)
            except BackendUnavailable:
                if want != "auto":
                    raise
                continue
            except _NotPositiveDefinite as exc:
                self.rejected[name] = str(exc)
                continue
            self.backend = name
            return
        # Every Cholesky asked for rejected A (not numerically positive definite): LU still
        # solves a merely indefinite matrix, or reports it singular.
        self._factor, self._solve = _superlu(A)
        self.backend = "superlu"

    def fill(self):
        """Entries of the factor(s): nnz(L) for a Cholesky, nnz(L) + nnz(U) for SuperLU; None
        when the backend does not tell (cholespy)."""
        if self.backend == "superlu":
            return int(self._factor.L.nnz + self._factor.U.nnz)
        if self.backend == "cholmod":
            return int(self._factor.L().nnz)
        return None

    def solve(self, b):
        x = self._solve(b)
        if not np.all(np.isfinite(x)):
            raise _SingularSystem(f"the {self.backend} solve returned non-finite values")
        return x
