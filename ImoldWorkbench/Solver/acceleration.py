"""Anderson acceleration of the forming map's local/global iteration, with an energy safeguard.

The local/global solver of mapping.py is a fixed-point iteration uv -> G(uv) = global(local(uv))
on the substrate coordinates uv (n,2) mm. Its tail is linear and slow (13-17 iterations to a
relative energy change of 1e-8 on the demo housing). Anderson acceleration (type II, memory m)
mixes the last m+1 iterates so as to minimise the linearised fixed-point residual
f = G(uv) - uv, and Peng et al. 2018 ("Anderson acceleration for geometry optimization and
physics simulation", ACM TOG 37(4)) make it safe for local/global solvers: the mixed iterate is
accepted only when the solver's own objective does not increase; otherwise the plain step G(uv)
is taken and the history starts again. Here a mixed iterate is also refused when it folds a
triangle (det J <= 0) that the last accepted iterate did not fold: the plain step keeps the
orientation (each local target is a positive similarity), a mixture of iterates need not.

The objective. The local step's target T = k [[E,-H],[H,E]] (mapping.local_targets) is the
exact minimiser over similarities s R (s > 0, R a rotation) of

    ||J - s R||_F^2 + beta (s - 1)^2,   beta = 2 (1 - alpha) / alpha,

(alpha = 0: s = 1, ARAP; alpha = 1: beta = 0, ASAP), so the iteration is block coordinate descent
on  Phi(uv) = sum_t area_t (||J_t - T_t||_F^2 + 2 alpha (1 - alpha) (Q_t - 1)^2)  (mm^2), with
Q_t = (s1 + s2) / 2 the mean signed singular value of J_t: Phi never increases under a plain
step. The reported energy (mapping.map_energy, the first term alone) need not be monotone when
0 < alpha < 1; the safeguard therefore compares Phi.

Stopping. The plain rule (relative change of the reported energy over one step <= tol) is met
by mixed iterates too early: a mixed step may change the energy little while it is still away
from the fixed point (cap, alpha 0.6: energy 1.4e-6 above the fixed point's, where the plain
solve stops 1.4e-8 from it). So the rule is tested on plain steps only: when a mixed iterate
passes it (against the previous iterate), the next plain step G(uv) is evaluated as well and is
the result if it passes, else the mixing goes on (local_global). Measured against the plain
iteration run to tol 1e-14 (bench/RESULTS.md, "Anderson acceleration"), the accelerated solve at
tol 1e-8 is 2 to 100 times closer to the fixed point than the plain one on curved meshes, in
30-40 % fewer iterations on the demo housing.

Pure numpy: no FreeCAD, no scipy.
"""

import numpy as np

DEFAULT_MEMORY = 5


def blend_penalty(Q, areas, alpha):
    """sum_t area_t 2 alpha (1 - alpha) (Q_t - 1)^2 in mm^2: Phi minus the reported energy.

    Q (m,) mean signed singular values of J, areas (m,) mm^2, alpha in [0, 1].
    """
    c = 2.0 * alpha * (1.0 - alpha)
    if c == 0.0:
        return 0.0
    d = Q - 1.0
    d *= d
    return c * _dot(areas, d)


def _dot(a, b):
    """a . b for vectors (N,), without BLAS: OpenBLAS's threaded ddot was 4 ms instead of 0.02
    ms at N = 10^5 when the cores were busy (its threads wake and wait for a core)."""
    return float(np.einsum("i,i->", a, b))


class AndersonMixer:
    """Type-II Anderson mixing of a fixed-point map x -> g(x) on flat vectors x (N,).

    ``mix(x, g)`` records the pair (x, g = g(x)) and returns the next iterate
    g - dG theta, theta = argmin ||f - dF theta||_2 over the last ``memory`` differences
    (dF, dG: consecutive differences of f = g - x and of g); None while the history is empty
    (the next iterate is g itself). The differences sit in two ring buffers (memory, N); the
    small least-squares problem goes through their Gram matrix, kept incrementally (N x memory
    work per call), diagonally scaled and solved by SVD with a relative cut-off ``rcond``.
    ``reset()`` forgets the history. Memory: 2 memory + 2 vectors (N,) (80 MB at memory 5 and
    10^6 vertices' uv).
    """

    def __init__(self, memory=DEFAULT_MEMORY, rcond=1e-10):
        if int(memory) < 1:
            raise ValueError(f"memory must be >= 1, got {memory}")
        self.memory = int(memory)
        self.rcond = float(rcond)
        self._DF = self._DG = None             # (memory, N), allocated on first use
        self.reset()

    def reset(self):
        self._g = None
        self._f = None
        self._count = 0                        # differences held (<= memory)
        self._next = 0                         # the slot the next difference goes to
        self._gram = np.zeros((self.memory, self.memory))

    def mix(self, x, g):
        """The mixed next iterate (N,) (a new array) after g = g(x), or None (no history yet).
        x and g (N,) are not modified; g is kept by reference until the next call."""
        f = g - x
        if self._f is not None:
            if self._DF is None or self._DF.shape[1] != len(f):
                self._DF = np.empty((self.memory, len(f)))
                self._DG = np.empty((self.memory, len(f)))
            j = self._next
            np.subtract(f, self._f, out=self._DF[j])
            np.subtract(g, self._g, out=self._DG[j])
            self._count = min(self._count + 1, self.memory)
            self._next = (j + 1) % self.memory
            k = self._count
            row = np.einsum("ij,j->i", self._DF[:k], self._DF[j])
            self._gram[j, :k] = row
            self._gram[:k, j] = row
        self._g, self._f = g, f
        k = self._count
        if k == 0:
            return None
        gram = self._gram[:k, :k]
        diag = np.diag(gram)
        if not np.all(np.isfinite(gram)) or not np.all(diag > 0.0):
            self.reset()
            self._g, self._f = g, f
            return None
        b = np.einsum("ij,j->i", self._DF[:k], f)
        s = 1.0 / np.sqrt(diag)
        y = np.linalg.lstsq(gram * np.outer(s, s), b * s, rcond=self.rcond)[0]
        return g - np.einsum("i,ij->j", y * s, self._DG[:k])


def local_global(uv0, local_step, global_step, tol, max_iterations, tiny, progress=None,
                 cancel=None, cancelled=RuntimeError, accelerate=True,
                 memory=DEFAULT_MEMORY):
    """Run the forming map's fixed-point iteration from uv0 (n,2) mm.

    local_step(uv, full) -> (tau, energy, objective, folded): the targets for global_step, the
    reported energy (mm^2) and, when ``full``, Phi (mm^2, see the module docstring) and the
    folded triangles (m,) bool (None, None otherwise). global_step(tau) -> uv (n,2), a new array.
    Converged when a plain step uv -> G(uv) changes the energy by |E - E(G(uv))| <= tol *
    max(E, tiny), or E <= tiny; else it stops after max_iterations global steps.
    progress(iteration, energy) after every iteration; cancel() returning True raises
    ``cancelled``.

    accelerate=False: the plain iteration, exactly as before. accelerate=True: Anderson mixing
    with the safeguard (module docstring). An iteration is still one global step, plus one local
    step at the plain iterate when the mixed one is refused or when the stopping rule is being
    checked: the rule above is tested on plain steps only. When a mixed iterate's energy differs
    from the previous iterate's by less than tol, the next iteration evaluates the plain step
    G(uv) first; if that passes the rule it is the result (a plain step that met the plain rule,
    as without acceleration), else the mixing goes on.

    Returns (uv (n,2), energy, iterations, converged, history, stats): history holds the reported
    energy of the start and of the iterate each iteration ended with ((iterations + 1,), mm^2),
    stats a dict: accelerated, memory, rejected (refused mixed iterates), folds (of which refused
    for folding a triangle), objective (accelerate=True: Phi of the start and of every iterate
    the iterations ended with, mm^2, non-increasing; [] otherwise).
    """
    uv = uv0
    tau, energy, phi, folded = local_step(uv, accelerate)
    history = [energy]
    stats = {"accelerated": bool(accelerate), "memory": int(memory) if accelerate else 0,
             "rejected": 0, "folds": 0, "objective": [phi] if accelerate else []}
    mixer = AndersonMixer(memory) if accelerate else None
    converged = False
    verify = False
    iterations = 0

    def small(e_old, e_new):
        return abs(e_old - e_new) <= tol * max(e_old, tiny) or e_new <= tiny

    for iterations in range(1, int(max_iterations) + 1):
        if cancel is not None and cancel():
            raise cancelled(f"forming map cancelled after {iterations - 1} iterations")
        g = global_step(tau)
        if mixer is None:
            uv = g
            tau, e_new, _, _ = local_step(uv, False)
            plain = True
        else:
            plain_g = local_step(g, True) if verify else None
            if plain_g is not None and small(energy, plain_g[1]):
                x = None                          # the plain step passes: it is the result
            else:
                x = mixer.mix(uv.reshape(-1), g.reshape(-1))
            if x is not None:
                x = x.reshape(g.shape)
                t_x, e_x, phi_x, fold_x = local_step(x, True)
                new_fold = bool(np.any(fold_x & ~folded))
                if not new_fold and phi_x <= phi:
                    uv, tau, e_new, phi, folded = x, t_x, e_x, phi_x, fold_x
                else:
                    stats["rejected"] += 1
                    stats["folds"] += int(new_fold)
                    mixer.reset()
                    x = None
            plain = x is None
            if plain:
                uv = g
                tau, e_new, phi, folded = plain_g if plain_g is not None else local_step(g, True)
        history.append(e_new)
        if mixer is not None:
            stats["objective"].append(phi)
        if progress is not None:
            progress(iterations, e_new)
        done = small(energy, e_new)
        energy = e_new
        if done and (plain or e_new <= tiny):
            converged = True
            break
        verify = done
    return uv, energy, iterations, converged, history, stats
