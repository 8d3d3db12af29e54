"""The iMold forming map: a local/global parameterisation of the formed surface S onto the flat
substrate D, with the paper's material blend of rigid and similarity targets.

For each triangle t, with its isometric 2D frame on S, J_t (2x2) is the Jacobian of the map from
that frame to D. Local step: J_t = U diag(s1, s2) V^T (signed so det(U V^T) = +1), R_t = U V^T,
W_t = ((s1 + s2)/2) R_t, T_t = (1 - alpha) R_t + alpha W_t. Global step: minimise
sum_t area_t ||J_t - T_t||_F^2 over the free substrate coordinates, a sparse linear system whose
matrix (the cotangent Laplacian) is factorised once.
"""

import hashlib
import time

import numpy as np
import scipy.sparse as sp

from .acceleration import blend_penalty, local_global
from .linsolve import _Factorised, _SingularSystem  # noqa: F401 (public here too)
from .locate import ClosestPoint3D, TriangleLocator2D
from .mesh import MeshError, TriMesh, frame_basis, local_frames, sheet_coordinates

BOUNDARY_MODES = ("clamped", "free")


class SolveCancelled(RuntimeError):
    """Raised inside solve_forming_map when the cancel callback returns True."""


def gradient_operator(vertices, faces):
    """Per-triangle gradient operator G (2m, n) in each triangle's isometric frame, and areas (m,).

    Row 2t+b of G @ f is the b-th component of the gradient of the piecewise-linear function f
    (n,) on triangle t; so for uv (n,2), (G @ uv)[2t+b, a] = J_t[a, b].
    """
    q = local_frames(vertices, faces)                  # (m,3,2): (0,0), (a,0), (b,c)
    a = q[:, 1, 0]
    b = q[:, 2, 0]
    c = q[:, 2, 1]
    m = len(faces)
    g = np.empty((m, 3, 2))
    g[:, 1, 0] = 1.0 / a
    g[:, 1, 1] = -b / (a * c)
    g[:, 2, 0] = 0.0
    g[:, 2, 1] = 1.0 / c
    g[:, 0] = -(g[:, 1] + g[:, 2])
    # Every row has exactly three entries (the triangle's corners): build the CSR arrays directly,
    # row 2t+b holding g[t, :, b] at columns faces[t].
    f = np.asarray(faces, dtype=np.int64)
    data = g.transpose(0, 2, 1).reshape(-1)
    indices = np.repeat(f, 2, axis=0).reshape(-1)
    indptr = np.arange(0, 6 * m + 1, 3, dtype=np.int64)
    G = sp.csr_matrix((data, indices, indptr), shape=(2 * m, len(vertices)))
    areas = 0.5 * a * c
    return G, areas


def jacobians_from(G, uv):
    """J (m,2,2) from the gradient operator G (2m,n) and substrate coordinates uv (n,2)."""
    g = G @ uv
    return g.reshape(-1, 2, 2).transpose(0, 2, 1)


def _polar_parts(J):
    """Closed-form signed 2x2 SVD pieces: (E, H, Q, Rr) with s1 = Q + Rr, s2 = Q - Rr (signed),
    closest rotation angle atan2(H, E)."""
    E = 0.5 * (J[:, 0, 0] + J[:, 1, 1])
    F = 0.5 * (J[:, 0, 0] - J[:, 1, 1])
    G = 0.5 * (J[:, 1, 0] + J[:, 0, 1])
    H = 0.5 * (J[:, 1, 0] - J[:, 0, 1])
    Q = np.hypot(E, H)
    Rr = np.hypot(F, G)
    return E, H, Q, Rr


def singular_values(J):
    """Unsigned singular values (m,2) of J (m,2,2), column 0 >= column 1."""
    _, _, Q, Rr = _polar_parts(J)
    return np.column_stack([Q + Rr, np.abs(Q - Rr)])


def _target_scale(E, H, alpha, Q=None):
    """k (m,) with T = k [[E,-H],[H,E]], and the collapsed triangles small (m,) bool (no rotation
    defined: k = 0 there, the caller aims them at the identity). Q: hypot(E, H) if known."""
    Q = np.hypot(E, H) if Q is None else Q
    small = Q < 1e-300
    with np.errstate(divide="ignore", invalid="ignore"):
        k = np.where(small, 0.0, (1.0 - alpha) / np.where(small, 1.0, Q) + alpha)
    return k, small


def local_targets(J, alpha):
    """Targets T (m,2,2) = (1-alpha) R + alpha W for Jacobians J (m,2,2).

    With the signed SVD, s1 + s2 = 2Q and R = [[E,-H],[H,E]]/Q, so T = ((1-alpha)/Q + alpha)
    [[E,-H],[H,E]].
    """
    # Only the rotation part is needed here: skip the anti-conformal F, G of _polar_parts.
    E = 0.5 * (J[:, 0, 0] + J[:, 1, 1])
    H = 0.5 * (J[:, 1, 0] - J[:, 0, 1])
    k, small = _target_scale(E, H, alpha)
    T = np.empty_like(J)
    T[:, 0, 0] = k * E
    T[:, 0, 1] = -k * H
    T[:, 1, 0] = k * H
    T[:, 1, 1] = k * E
    # A collapsed triangle has no defined rotation: aim it at the identity (size 1-alpha).
    if small.any():
        T[small] = (1.0 - alpha) * np.eye(2)
    return T


def map_energy(J, T, areas):
    """sum_t area_t ||J_t - T_t||_F^2 in mm^2."""
    d = J - T
    return float(np.sum(areas * np.einsum("tij,tij->t", d, d)))


def _degenerate_error(mesh, reason):
    """MeshError naming the worst-shaped face (smallest area / longest edge^2) of mesh."""
    ratio = mesh.areas / mesh.longest_edge_sq
    worst = int(np.argmin(ratio))
    n_bad = int(np.sum(ratio < 1e-6))
    return MeshError("degenerate triangles", f"the forming-map system is numerically singular "
                     f"({reason}): the mesh has near-degenerate slivers; the worst is face {worst} "
                     f"with area / longest edge^2 = {ratio[worst]:.3g} (an equilateral triangle has "
                     f"0.433; {n_bad} faces are below 1e-6); remesh or collapse the slivers",
                     max(n_bad, 1), worst)


def _harmonic_circle_init(mesh, K, total_area):
    """Harmonic map with the boundary on a circle by arc length, scaled to the 3D area."""
    loop = mesh.boundary_loop
    v = mesh.vertices
    seg = np.linalg.norm(v[np.roll(loop, -1)] - v[loop], axis=1)
    t = np.r_[0.0, np.cumsum(seg)[:-1]] / seg.sum() * 2 * np.pi
    r = seg.sum() / (2 * np.pi)
    uv = np.zeros((len(v), 2))
    uv[loop] = r * np.column_stack([np.cos(t), np.sin(t)])
    free = np.ones(len(v), dtype=bool)
    free[loop] = False
    Kc = sp.csr_matrix(K)
    A = Kc[free][:, free]
    rhs = -Kc[free][:, loop] @ uv[loop]
    uv[free] = _Factorised(A).solve(rhs)
    area2d = _signed_areas_2d(uv, mesh.faces).sum()
    if area2d < 0:
        uv[:, 1] *= -1
        area2d = -area2d
    uv *= np.sqrt(total_area / area2d)
    return uv


def _conformal_init(mesh, G, areas, total_area):
    """Least-squares conformal map (the alpha = 1 energy, quadratic in uv), area-normalised.

    Pins the two boundary vertices farthest apart, solves once, then scales D to S's area.
    Returns (uv (n,2), the two pinned vertex ids).
    """
    v = mesh.vertices
    n = len(v)
    i, j = _farthest_pair(v, mesh.boundary_loop)
    G0 = G[0::2]
    G1 = G[1::2]
    wsq = sp.diags(np.sqrt(0.5 * areas))
    # Conformal residual of J = [[G0 u, G1 u], [G0 v, G1 v]]: (J00 - J11, J10 + J01).
    M = sp.vstack([sp.hstack([wsq @ G0, -(wsq @ G1)]), sp.hstack([wsq @ G1, wsq @ G0])]).tocsr()
    A = (M.T @ M).tocsr()
    pins = np.array([i, j, n + i, n + j])
    pin_val = np.array([0.0, np.linalg.norm(v[j] - v[i]), 0.0, 0.0])
    free = np.ones(2 * n, dtype=bool)
    free[pins] = False
    x = np.zeros(2 * n)
    x[pins] = pin_val
    x[free] = _Factorised(A[free][:, free]).solve(-(A[free][:, pins] @ pin_val))
    uv = np.column_stack([x[:n], x[n:]])
    area2d = _signed_areas_2d(uv, mesh.faces).sum()
    if area2d < 0:
        uv[:, 1] *= -1
        area2d = -area2d
    uv *= np.sqrt(total_area / area2d)
    return uv, np.array([i, j])


def _signed_areas_2d(uv, faces):
    a = uv[faces[:, 1]] - uv[faces[:, 0]]
    b = uv[faces[:, 2]] - uv[faces[:, 0]]
    return 0.5 * (a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])


def _farthest_pair(points, candidates):
    """Two of ``candidates`` (indices) far apart: a double sweep, good enough for pinning."""
    p = points[candidates]
    i = int(np.argmax(np.linalg.norm(p - p[0], axis=1)))
    j = int(np.argmax(np.linalg.norm(p - p[i], axis=1)))
    return int(candidates[i]), int(candidates[j])


def solve_forming_map(vertices, faces, alpha=0.2143, boundary="clamped", fixed=None,
                      draw_direction=(0.0, 0.0, 1.0), tol=1e-8, max_iterations=1000, init=None,
                      progress=None, cancel=None, free_init="auto", system_cache=None,
                      accelerate=True):
    """Compute the substrate coordinates of a formed surface S.

    vertices (n,3) mm and faces (m,3) describe S (a topological disk). ``alpha`` in [0,1] blends
    as-rigid-as-possible (0) and as-similar-as-possible (1); PETG is 0.2143.

    boundary="clamped": every boundary vertex (the clamp frame) is fixed at its flat sheet
    coordinates (see frame_basis), so uv are absolute sheet coordinates. Initialised by the flat
    projection (or harmonically when the projection folds).
    boundary="free": the paper's setting; only a rigid motion is pinned: one vertex for
    alpha < 1, two vertices for alpha == 1 (pure similarity leaves the scale free, so two pins
    fix it). Initialised harmonically with the boundary on a circle, scaled to S's area.
    fixed=(idx (k,), uv (k,2)) replaces the default pins. init (n,2) replaces the initial guess.
    Iterates until a plain local/global step changes the energy by |E_prev - E| <= tol * E_prev
    (or E ~ 0) or max_iterations. ``accelerate`` (default True): Anderson acceleration with an
    energy and fold safeguard (Solver/acceleration.py): 30-40 % fewer iterations on the demo
    housing, and closer to the fixed point; False runs the plain iteration, as before.
    FormingMap.energy_history (mm^2): the energy of the start and of each iteration's result
    (the accepted iterate: mixed or plain); FormingMap.acceleration: the safeguard's counts and
    the objective per iteration (acceleration.local_global).
    progress(iteration, energy) is called every iteration; cancel() returning True raises
    SolveCancelled. ``system_cache``: a dict the caller keeps between solves; the mesh's operators
    and the factorised system are kept in it and reused while the mesh and the pinned vertices
    are the same (a new alpha or tolerance: only the iterations run). Returns a FormingMap.

    Raises MeshError: any TriMesh check; "orientation" in clamped mode when the faces wind
    clockwise seen along the draw direction (the clamp frame would be mirrored; free mode accepts
    either winding); "degenerate triangles" when a sliver makes the system numerically singular.
    """
    t_start = time.perf_counter()
    alpha = float(alpha)
    if not np.isfinite(alpha) or not 0.0 <= alpha <= 1.0:
        raise ValueError(f"alpha must be within [0, 1], got {alpha}")
    if boundary not in BOUNDARY_MODES:
        raise ValueError(f"boundary must be one of {BOUNDARY_MODES}, got {boundary!r}")
    if not (np.isfinite(tol) and tol > 0):
        raise ValueError(f"tol must be a positive number, got {tol}")
    if int(max_iterations) < 1:
        raise ValueError(f"max_iterations must be >= 1, got {max_iterations}")
    mesh = _validated_mesh(vertices, faces, system_cache)
    try:
        uv, energy, iterations, converged, history, idx, init_kind, backend, G, areas, stats = \
            _solve(mesh, alpha, boundary, fixed, draw_direction, tol, max_iterations, init,
                   progress, cancel, free_init, system_cache, accelerate)
    except _SingularSystem as exc:
        raise _degenerate_error(mesh, str(exc)) from exc
    V, F = mesh.vertices, mesh.faces
    fm = FormingMap(V, F, uv, alpha=alpha, boundary=boundary, energy=energy,
                    iterations=iterations, converged=converged, energy_history=history,
                    fixed=idx, draw_direction=draw_direction, init=init_kind,
                    solver_backend=backend,
                    solve_seconds=time.perf_counter() - t_start, _mesh=mesh, _G=G, _areas=areas)
    fm.acceleration = stats
    return fm


def _check_clamped_orientation(mesh, draw_direction):
    """Clamped mode needs faces wound counter-clockwise seen along the draw direction.

    The signed projected area sum_t area_t (n_t . d) equals the clamp frame's area for a proper
    sheet; negative means the winding (or the draw direction) is reversed, and the solve would
    fold nearly every triangle to match the mirrored frame.
    """
    d = frame_basis(draw_direction)[2]
    projected = float(mesh.areas @ (mesh.normals @ d))
    total = float(mesh.areas.sum())
    if projected < -1e-9 * total:
        raise MeshError("orientation", f"the faces wind clockwise seen along the draw direction "
                        f"{tuple(float(x) for x in d)}: the signed projected area sum(area * n.d) "
                        f"is {projected:.6g} mm^2 (surface area {total:.6g} mm^2), it must be "
                        f"positive (the clamp frame's area); fix the winding with "
                        f"orient_faces(V, F, up=draw_direction) or flip the draw direction",
                        int(np.sum(mesh.normals @ d < 0.0)), None)


def _digest(*arrays):
    h = hashlib.sha1()
    for a in arrays:
        a = np.ascontiguousarray(a)
        h.update(repr((a.dtype.str, a.shape)).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def _validated_mesh(vertices, faces, cache):
    """TriMesh of vertices (n,3), faces (m,3), once per mesh in ``cache`` (0.06 s at 100k)."""
    if cache is None:
        return TriMesh(vertices, faces)
    v, f = np.asarray(vertices), np.asarray(faces)
    key = _digest(v, f)
    if cache.get("trimesh", (None,))[0] == key:
        return cache["trimesh"][1]
    mesh = TriMesh(v.copy(), f.copy())       # its own arrays: the caller's may change
    cache["trimesh"] = (key, mesh)
    return mesh


def _operators(mesh, cache):
    """(G, areas, GtW_all, K) of ``mesh`` (from _validated_mesh), from ``cache`` (a dict or
    None) when it holds them for this mesh (keyed by the digest _validated_mesh took)."""
    key = cache["trimesh"][0] if cache is not None else None
    if key is not None and cache.get("mesh") == key:
        return cache["operators"]
    G, areas = gradient_operator(mesh.vertices, mesh.faces)
    w = np.repeat(areas, 2)
    GtW_all = (G.T @ sp.diags(w)).tocsr()
    K = (GtW_all @ G).tocsr()
    ops = (G, areas, GtW_all, K)
    if cache is not None:
        for k in [k for k in cache if k != "trimesh"]:     # the system of another mesh
            del cache[k]
        cache.update(mesh=key, operators=ops)
    return ops


def _solve(mesh, alpha, boundary, fixed, draw_direction, tol, max_iterations, init, progress,
           cancel, free_init, cache=None, accelerate=True):
    """The body of solve_forming_map on a validated mesh (raises _SingularSystem)."""
    V, F = mesh.vertices, mesh.faces
    n, m = len(V), len(F)
    G, areas, GtW_all, K = _operators(mesh, cache)
    total_area = float(areas.sum())

    init_kind = "given"
    if fixed is not None:
        idx, pos = fixed
        idx = np.asarray(idx, dtype=np.int64).reshape(-1)
        pos = np.asarray(pos, dtype=float).reshape(-1, 2)
        if len(idx) != len(pos) or len(idx) == 0:
            raise ValueError("fixed must be (indices (k,), positions (k,2)) with k >= 1")
        if np.any((idx < 0) | (idx >= n)) or len(np.unique(idx)) != len(idx):
            raise ValueError("fixed indices must be distinct vertex ids in 0..n-1")
        if not np.all(np.isfinite(pos)):
            raise ValueError("fixed positions must be finite")
        if alpha == 1.0 and len(idx) < 2:
            raise ValueError("alpha = 1 (pure similarity) needs at least two fixed vertices")
    if boundary == "clamped":
        _check_clamped_orientation(mesh, draw_direction)
        flat = sheet_coordinates(V, draw_direction)
        if fixed is None:
            idx = mesh.boundary_loop
            pos = flat[idx]
        if init is None:
            uv0 = flat.copy()
            init_kind = "projection"
            uv0[idx] = pos
            if np.any(_signed_areas_2d(uv0, F) <= 0.0):
                uv0 = None
    else:
        uv0 = None
        conf_pins = None
        if init is None:
            flat = None
            if free_init == "auto" and alpha < 1.0:
                # An undercut-free formed surface is a height field over the sheet plane, so its
                # flat projection is usually fold-free: then it is a valid start and saves the
                # harmonic init's own factorisation (half of the setup time).
                flat = sheet_coordinates(V, draw_direction)
                a2 = _signed_areas_2d(flat, F)
                if not np.all(a2 > 1e-12 * areas):
                    flat = None
            if flat is not None:
                uv0 = flat
                init_kind = "projection"
            elif alpha == 1.0 or free_init == "conformal":
                uv0, conf_pins = _conformal_init(mesh, G, areas, total_area)
                init_kind = "conformal"
            else:
                uv0 = _harmonic_circle_init(mesh, K, total_area)
                init_kind = "harmonic"
        if fixed is None:
            base = uv0 if uv0 is not None else np.asarray(init, dtype=float)
            if alpha == 1.0:
                idx = conf_pins if conf_pins is not None else \
                    np.array(_farthest_pair(V, mesh.boundary_loop))
            else:
                idx = np.array([int(mesh.boundary_loop[0])])
            pos = base[idx]
    if init is not None:
        uv0 = np.array(init, dtype=float).reshape(n, 2)
        if not np.all(np.isfinite(uv0)):
            raise ValueError("init must be finite (n,2)")
        uv0[idx] = pos

    free = np.ones(n, dtype=bool)
    free[idx] = False
    fi = np.flatnonzero(free)
    Kc = K[:, idx]
    pins = _digest(idx) if cache is not None else None
    if pins is not None and cache.get("pins") == pins:
        fact = cache["factor"]
    else:
        fact = _Factorised(K[fi][:, fi])
        if cache is not None:
            cache.update(pins=pins, factor=fact)
    base_rhs = -(Kc[fi] @ pos)
    # The right-hand side's operator, restricted to the free rows once instead of per iteration.
    GtW = GtW_all[fi]

    def global_step(tau):
        rhs = GtW @ tau + base_rhs
        uv = np.empty((n, 2))
        uv[idx] = pos
        uv[fi] = fact.solve(rhs)
        return uv

    def local_step(uv, full=False):
        """Targets in G's row layout, tau (2m,2), and the energy of uv: the same numbers as
        local_targets / map_energy, without the (m,2,2) transposes (memory-bound at 1M); with
        ``full`` also the objective Phi and the folded faces (acceleration.local_global)."""
        g = (G @ uv).reshape(m, 4)              # columns J00, J10, J01, J11
        E = 0.5 * (g[:, 0] + g[:, 3])
        H = 0.5 * (g[:, 1] - g[:, 2])
        Q = np.hypot(E, H) if full else None
        k, small = _target_scale(E, H, alpha, Q)
        kE = k * E
        kH = k * H
        tau = np.column_stack([kE, kH, -kH, kE])
        if small.any():
            tau[small] = (1.0 - alpha) * np.array([1.0, 0.0, 0.0, 1.0])
        d = g - tau
        energy = float(areas @ np.einsum("ij,ij->i", d, d))
        if not full:
            return tau.reshape(2 * m, 2), energy, None, None
        phi = energy + blend_penalty(Q, areas, alpha)
        return tau.reshape(2 * m, 2), energy, phi, g[:, 0] * g[:, 3] <= g[:, 1] * g[:, 2]

    if uv0 is None:
        # Harmonic with the pins fixed (a convex clamp frame gives a fold-free start).
        uv0 = global_step(np.zeros((2 * m, 2)))
        init_kind = "harmonic"
    # An exact map (developable S) ends at rounding noise, RMS |J - T| ~ 1e-10..1e-8 depending on
    # the factorisation: treat an RMS residual below 1e-8 as converged.
    uv, energy, iterations, converged, history, stats = local_global(
        uv0, local_step, global_step, tol, max_iterations, 1e-16 * total_area, progress, cancel,
        SolveCancelled, accelerate)
    return (uv, energy, iterations, converged, history, idx, init_kind, fact.backend, G, areas,
            stats)


class FormingMap:
    """Result of the forming map: S (vertices (n,3)) and D (uv (n,2)) with shared faces (m,3).

    All lengths in mm. Queries: stretches, areal stretch, thickness ratio, point mapping both
    ways. Build from stored arrays with ``FormingMap.from_arrays`` (no solve).
    """

    def __init__(self, vertices, faces, uv, alpha=None, boundary=None, energy=None,
                 iterations=0, converged=None, energy_history=None, fixed=None,
                 draw_direction=(0.0, 0.0, 1.0), init=None, solver_backend=None,
                 solve_seconds=None, _mesh=None, _G=None, _areas=None):
        self.vertices = np.asarray(vertices, dtype=float)
        self.faces = np.asarray(faces, dtype=np.int64)
        self.uv = np.asarray(uv, dtype=float)
        if self.uv.shape != (len(self.vertices), 2):
            raise ValueError(f"uv must have shape ({len(self.vertices)}, 2), got {self.uv.shape}")
        self.alpha = alpha
        self.boundary = boundary
        self.energy = energy
        self.iterations = iterations
        self.converged = converged
        self.energy_history = list(energy_history or [])
        self.fixed = None if fixed is None else np.asarray(fixed, dtype=np.int64)
        self.draw_direction = tuple(float(x) for x in draw_direction)
        self.init = init
        self.solver_backend = solver_backend
        self.solve_seconds = solve_seconds
        self._mesh = _mesh
        self._G = _G
        self._areas = _areas
        self._locator = None
        self._closest = None

    @classmethod
    def from_arrays(cls, vertices, faces, uv, validate=True, **meta):
        """Rebuild a map from stored S (n,3), faces (m,3) and D (n,2) without solving."""
        mesh = TriMesh(vertices, faces) if validate else None
        fm = cls(vertices, faces, uv, _mesh=mesh, **meta)
        if fm.energy is None and fm.alpha is not None:
            J = fm.jacobians()
            fm.energy = map_energy(J, local_targets(J, fm.alpha), fm.areas_3d())
        return fm

    @property
    def mesh(self):
        if self._mesh is None:
            self._mesh = TriMesh(self.vertices, self.faces)
        return self._mesh

    def _operator(self):
        if self._G is None:
            self._G, self._areas = gradient_operator(self.vertices, self.faces)
        return self._G

    def areas_3d(self):
        """Triangle areas on S (m,) mm^2."""
        self._operator()
        return self._areas

    def areas_2d(self):
        """Signed triangle areas on D (m,) mm^2 (negative = folded)."""
        return _signed_areas_2d(self.uv, self.faces)

    def jacobians(self):
        """J_t (m,2,2): Jacobian from S's local isometric frame to D."""
        return jacobians_from(self._operator(), self.uv)

    def stretches(self):
        """Principal stretches (m,2) of the forming D -> S per triangle, column 0 >= column 1.

        These are the reciprocal singular values of J: 1.0 means unstretched.
        """
        s = singular_values(self.jacobians())
        with np.errstate(divide="ignore"):
            return np.column_stack([1.0 / s[:, 1], 1.0 / s[:, 0]])

    def areal_stretch(self):
        """Area on S over area on D per triangle (m,) (= l1*l2)."""
        st = self.stretches()
        return st[:, 0] * st[:, 1]

    def thickness_ratio(self):
        """Predicted sheet thickness over initial thickness per triangle (m,): 1/(l1*l2)."""
        return 1.0 / self.areal_stretch()

    def folded(self):
        """Boolean (m,): triangles whose substrate image is inverted or collapsed."""
        return self.areas_2d() <= 0.0

    @property
    def locator(self):
        """The TriangleLocator2D of D, built on first use (the trace crossing index shares it)."""
        if self._locator is None:
            self._locator = TriangleLocator2D(self.uv, self.faces)
        return self._locator

    def locate_2d(self, points2d):
        """(face (k,) int, -1 outside D; bary (k,3)) for substrate points (k,2) mm."""
        return self.locator.locate(points2d)

    def to_3d(self, points2d):
        """Map substrate points (k,2) mm to the formed surface: (k,3) mm, NaN rows outside D."""
        p = np.asarray(points2d, dtype=float)
        single = p.ndim == 1
        face, bary = self.locate_2d(p.reshape(-1, 2))
        out = np.full((len(face), 3), np.nan)
        ok = face >= 0
        out[ok] = np.einsum("kj,kjd->kd", bary[ok], self.vertices[self.faces[face[ok]]])
        return out[0] if single else out

    def locate_3d(self, points3d):
        """(face (k,), bary (k,3), distance (k,) mm) of the closest point on S to points (k,3)."""
        if self._closest is None:
            self._closest = ClosestPoint3D(self.vertices, self.faces)
        face, bary, _, dist = self._closest.query(points3d)
        return face, bary, dist

    def to_2d(self, points3d, max_distance=None):
        """Map 3D points (k,3) mm on or near S to the substrate: (k,2) mm.

        Each point goes through the closest point on S; rows farther than ``max_distance`` (mm)
        from S are NaN.
        """
        p = np.asarray(points3d, dtype=float)
        single = p.ndim == 1
        face, bary, dist = self.locate_3d(p.reshape(-1, 3))
        out = np.full((len(face), 2), np.nan)
        ok = face >= 0
        if max_distance is not None:
            ok &= dist <= max_distance
        out[ok] = np.einsum("kj,kjd->kd", bary[ok], self.uv[self.faces[face[ok]]])
        return out[0] if single else out

    def summary(self):
        """JSON-safe dict of the map's key numbers (mm, ratios)."""
        st = self.stretches()
        areal = st[:, 0] * st[:, 1]
        thick = 1.0 / areal
        a3 = self.areas_3d()
        worst = int(np.argmin(thick))
        centroid = self.vertices[self.faces[worst]].mean(axis=0)
        return {
            "vertices": int(len(self.vertices)),
            "triangles": int(len(self.faces)),
            "alpha": None if self.alpha is None else float(self.alpha),
            "boundary": self.boundary,
            "iterations": int(self.iterations),
            "converged": None if self.converged is None else bool(self.converged),
            "energy_mm2": None if self.energy is None else float(self.energy),
            "max_stretch": float(st[:, 0].max()),
            "min_stretch": float(st[:, 1].min()),
            "max_areal_stretch": float(areal.max()),
            "mean_areal_stretch": float(np.sum(areal * a3) / a3.sum()),
            "min_thickness_ratio": float(thick[worst]),
            "thinnest_point_mm": [float(x) for x in centroid],
            "folded_triangles": int(np.sum(self.folded())),
            "area_3d_mm2": float(a3.sum()),
            "area_2d_mm2": float(self.areas_2d().sum()),
            "solve_seconds": None if self.solve_seconds is None else float(self.solve_seconds),
        }
