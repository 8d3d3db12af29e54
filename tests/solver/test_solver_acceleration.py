"""Anderson acceleration of the forming map (Solver/acceleration.py): fewer iterations, the same
fixed point (within a stated bound of a tightly converged plain solve), the energy safeguard,
fold-free results, and the off-switch reproducing the plain iteration exactly."""

import numpy as np
import pytest

import ImoldWorkbench.Solver.acceleration as acceleration
import ImoldWorkbench.Solver.mapping as mapping
from ImoldWorkbench.Solver import SolveCancelled, solve_forming_map
from ImoldWorkbench.Solver.acceleration import AndersonMixer, blend_penalty, local_global
from ImoldWorkbench.Solver.mapping import local_targets, map_energy
from solver_meshes import cone_strip, hemisphere_cap, hemisphere_on_sheet

# Max vertex distance (mm) allowed between a tol 1e-8 accelerated solve and the plain iteration
# run to tol 1e-14 on the meshes below (measured: 2.2e-7 .. 5.1e-5 mm; the plain tol 1e-8 solve
# is 3.9e-6 .. 8.4e-5 mm away, and the test also asks the accelerated one to be no farther).
BOUND_MM = 1e-4


@pytest.fixture(scope="module")
def dome():
    return hemisphere_on_sheet(50.0, 200.0, 3.0)


@pytest.fixture(scope="module")
def cap():
    return hemisphere_cap(50.0, 3.0)


def _phi(fm):
    """The local/global objective Phi (mm^2) of a solved map, from the public pieces."""
    J = fm.jacobians()
    a = fm.areas_3d()
    Q = 0.5 * np.hypot(J[:, 0, 0] + J[:, 1, 1], J[:, 1, 0] - J[:, 0, 1])
    return map_energy(J, local_targets(J, fm.alpha), a) + blend_penalty(Q, a, fm.alpha)


def _max_dist(a, b):
    return float(np.max(np.linalg.norm(a - b, axis=1)))


def _align_rigid(a, b):
    """Rotate/translate a (n,2) onto b (n,2): free mode pins one vertex, so a rotation about it
    costs no energy and solves started differently may differ by one."""
    ac, bc = a - a.mean(0), b - b.mean(0)
    u, _, vt = np.linalg.svd(ac.T @ bc)
    r = u @ np.diag([1, np.sign(np.linalg.det(u @ vt))]) @ vt
    return ac @ r + b.mean(0)


@pytest.mark.parametrize("case, alpha", [("dome", 0.2143), ("dome", 0.6), ("cap", 0.2143),
                                         ("cap", 0.0)])
def test_same_fixed_point_as_the_tight_plain_solve(request, case, alpha):
    V, F = request.getfixturevalue(case)
    boundary = "clamped" if case == "dome" else "free"
    cache = {}
    ref = solve_forming_map(V, F, alpha=alpha, boundary=boundary, tol=1e-14, max_iterations=2000,
                            accelerate=False, system_cache=cache)
    assert ref.converged
    plain = solve_forming_map(V, F, alpha=alpha, boundary=boundary, accelerate=False,
                              system_cache=cache)
    fast = solve_forming_map(V, F, alpha=alpha, boundary=boundary, system_cache=cache)
    assert fast.converged and fast.acceleration["accelerated"]
    assert not plain.acceleration["accelerated"]
    if boundary == "free":
        plain_uv, fast_uv = _align_rigid(plain.uv, ref.uv), _align_rigid(fast.uv, ref.uv)
    else:
        plain_uv, fast_uv = plain.uv, fast.uv
    d_plain, d_fast = _max_dist(plain_uv, ref.uv), _max_dist(fast_uv, ref.uv)
    assert d_fast <= BOUND_MM
    assert d_fast <= d_plain
    assert abs(fast.energy - ref.energy) <= max(abs(plain.energy - ref.energy), 1e-9 * ref.energy)
    assert not fast.folded().any()


def test_fewer_iterations_cold_and_warm(dome):
    V, F = dome
    cache = {}
    cold = [solve_forming_map(V, F, alpha=0.2143, accelerate=acc, system_cache=cache)
            for acc in (False, True)]
    assert cold[1].iterations <= cold[0].iterations - 3, [c.iterations for c in cold]
    # the FormingSetup's re-solve: a new alpha, warm-started from the previous map
    warm = [solve_forming_map(V, F, alpha=0.25, init=cold[0].uv, accelerate=acc,
                              system_cache=cache) for acc in (False, True)]
    assert warm[1].iterations <= warm[0].iterations - 3, [w.iterations for w in warm]
    assert _max_dist(warm[1].uv, warm[0].uv) < 1e-4
    assert all(not w.folded().any() for w in warm)


def test_safeguard_objective_never_increases():
    """On the cone strip at alpha 0.8 unguarded mixing raises Phi (the energy the plain
    local/global step decreases) at iterations 4, 6 and 11 (Phi 20, 12, 1.2 mm^2): those mixed
    iterates are refused, Phi never goes up, and the strip still unrolls isometrically."""
    V, F = cone_strip()
    fm = solve_forming_map(V, F, alpha=0.8, boundary="free")
    phi = fm.acceleration["objective"]
    assert fm.converged and len(phi) == fm.iterations + 1
    assert fm.acceleration["rejected"] >= 3
    assert all(b <= a * (1 + 1e-12) for a, b in zip(phi, phi[1:]))
    assert phi[-1] == pytest.approx(_phi(fm), rel=1e-6, abs=1e-12)
    assert np.max(np.abs(fm.stretches() - 1.0)) < 1e-3


def test_local_target_minimises_the_objective():
    """T = s R with s = alpha Q + 1 - alpha minimises ||J - s R||^2 + beta (s - 1)^2 over s,
    beta = 2 (1 - alpha) / alpha: so Phi is what the local step minimises."""
    rng = np.random.default_rng(3)
    J = rng.normal(size=(50, 2, 2)) + 2 * np.eye(2)
    for alpha in (0.2143, 0.6):
        T = local_targets(J, alpha)
        s = np.sqrt(np.abs(np.linalg.det(T)))
        R = T / s[:, None, None]
        beta = 2 * (1 - alpha) / alpha

        def f(sc):
            return np.sum((J - sc[:, None, None] * R) ** 2, axis=(1, 2)) + beta * (sc - 1) ** 2
        for ds in (1e-4, -1e-4):
            assert np.all(f(s + ds) > f(s))
        Q = 0.5 * np.hypot(J[:, 0, 0] + J[:, 1, 1], J[:, 1, 0] - J[:, 0, 1])
        a = np.ones(len(J))
        assert map_energy(J, T, a) + blend_penalty(Q, a, alpha) == pytest.approx(
            float(np.sum(f(s))), rel=1e-12)


def test_off_switch_is_the_plain_iteration(cap):
    """accelerate=False: k iterations equal k restarts of one iteration each, bit for bit (the
    plain step depends on uv only); the accelerated run does not (it mixes past iterates)."""
    V, F = cap
    kw = dict(alpha=0.2143, boundary="free", tol=1e-15)
    k = 4
    plain = solve_forming_map(V, F, max_iterations=k, accelerate=False, **kw)
    fast = solve_forming_map(V, F, max_iterations=k, **kw)
    fixed = (plain.fixed, plain.uv[plain.fixed])
    uv = None
    for _ in range(k):
        step = solve_forming_map(V, F, max_iterations=1, accelerate=False, init=uv,
                                 fixed=fixed if uv is not None else None, **kw)
        uv = step.uv
    assert np.array_equal(plain.uv, uv)
    assert not np.array_equal(fast.uv, uv)
    assert plain.acceleration["objective"] == [] and plain.acceleration["rejected"] == 0


def test_progress_history_cancel_with_acceleration(cap):
    V, F = cap
    seen = []
    fm = solve_forming_map(V, F, alpha=0.2143, boundary="free",
                           progress=lambda i, e: seen.append((i, e)))
    assert [i for i, _ in seen] == list(range(1, fm.iterations + 1))
    assert fm.energy_history[1:] == [e for _, e in seen]
    J = fm.jacobians()
    assert fm.energy_history[-1] == fm.energy == pytest.approx(
        map_energy(J, local_targets(J, fm.alpha), fm.areas_3d()), rel=1e-9)
    capped = solve_forming_map(V, F, alpha=0.2143, boundary="free", max_iterations=2, tol=1e-15)
    assert capped.iterations == 2 and capped.converged is False
    calls = []
    with pytest.raises(SolveCancelled):
        solve_forming_map(V, F, alpha=0.2143, boundary="free",
                          cancel=lambda: len(calls) > 1 or calls.append(1))


def test_fixed_vertices_stay_put(dome):
    V, F = dome
    ids = np.array([0, 7, 11])
    pos = np.array([[1.0, 2.0], [30.0, 5.0], [-4.0, 20.0]])
    fm = solve_forming_map(V, F, alpha=0.2143, boundary="free", fixed=(ids, pos))
    assert np.array_equal(fm.uv[ids], pos)


def test_mixed_iterates_that_fold_are_refused(monkeypatch, dome):
    """Every mixed iterate is reported folding a triangle: all are refused, so the accelerated
    solve returns the plain iterates exactly (and counts the refusals)."""
    V, F = dome
    plain = solve_forming_map(V, F, alpha=0.2143, accelerate=False, tol=1e-15, max_iterations=6)
    real_mix = AndersonMixer.mix

    def mix_and_mark(self, x, g):
        out = real_mix(self, x, g)
        if out is not None:
            marked.append(out)                 # kept alive: identities stay unique
        return out
    marked = []
    real = mapping.local_global

    def spy(uv0, local_step, *a, **kw):
        def ls(uv, full):
            r = local_step(uv, full)
            if full and any(uv.base is m or uv is m for m in marked):
                fold = np.zeros(len(r[3]), dtype=bool)
                fold[0] = True
                return r[0], r[1], r[2], fold
            return r
        return real(uv0, ls, *a, **kw)
    monkeypatch.setattr(AndersonMixer, "mix", mix_and_mark)
    monkeypatch.setattr(mapping, "local_global", spy)
    fm = solve_forming_map(V, F, alpha=0.2143, tol=1e-15, max_iterations=6)
    assert fm.acceleration["rejected"] >= 3
    assert fm.acceleration["folds"] == fm.acceleration["rejected"]
    assert np.array_equal(fm.uv, plain.uv)


def test_mixer_solves_a_linear_fixed_point_fast():
    """On x -> M x + b (contraction 0.99) plain iteration needs ~2000 steps to 1e-8; Anderson
    with memory >= N is GMRES in disguise and is exact after N + 1 steps."""
    rng = np.random.default_rng(1)
    N = 6
    Qm = np.linalg.qr(rng.normal(size=(N, N)))[0]
    M = Qm @ np.diag(np.linspace(0.1, 0.99, N)) @ Qm.T
    b = rng.normal(size=N)
    x_star = np.linalg.solve(np.eye(N) - M, b)
    mixer = AndersonMixer(memory=N)
    x = np.zeros(N)
    for _ in range(N + 2):
        g = M @ x + b
        nxt = mixer.mix(x, g)
        x = g if nxt is None else nxt
    assert np.max(np.abs(x - x_star)) < 1e-8 * np.max(np.abs(x_star))
    with pytest.raises(ValueError):
        AndersonMixer(memory=0)


def test_local_global_plain_matches_a_hand_loop():
    """local_global(accelerate=False) on a scalar contraction is the textbook loop."""
    def local(x, full):
        e = float(np.sum((x - 3.0) ** 2))
        return x, e, (e if full else None), (np.zeros(1, bool) if full else None)

    def glob(t):
        return 0.5 * t + 1.5
    x0 = np.array([[0.0, 0.0]])
    uv, e, it, conv, hist, stats = local_global(x0, local, glob, 1e-6, 100, 1e-30,
                                                accelerate=False)
    x, ref = x0, [local(x0, False)[1]]
    for _ in range(it):
        x = glob(x)
        ref.append(local(x, False)[1])
    assert np.array_equal(uv, x) and hist == ref and conv
    uv2, e2, it2, conv2, _, _ = local_global(x0, local, glob, 1e-6, 100, 1e-30)
    assert conv2 and it2 < it and abs(uv2 - 3.0).max() <= abs(uv - 3.0).max()
    assert acceleration.DEFAULT_MEMORY == 5
