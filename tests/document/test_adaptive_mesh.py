"""Adaptive mesh sizing of the formed surface (tessellate_mold(adaptive=True), the default)
against the uniform mesh of the same finest size (FreeCAD as a library + gmsh).

Truth is the uniform mesh (adaptive=False, the sizing used before), solved with the same solver:
the adaptive mesh must have at least 3x fewer triangles on a mold with a large flat skirt, keep
the quality bar, and give the same areal-stretch field (p50 / p95 within 1 %, compared at the
same 3D points: the uniform mesh's triangle centroids, located on the adaptive mesh).
"""

import importlib.util
import os
import sys

import numpy as np
import pytest

_REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
for _p in (_REPO, os.path.join(_REPO, "demo"), "/usr/lib/freecad-python3/lib"):
    if _p not in sys.path:
        sys.path.append(_p)

FreeCAD = pytest.importorskip("FreeCAD")
Part = pytest.importorskip("Part")
if importlib.util.find_spec("gmsh") is None:  # not imported here: its import resets SIGINT
    pytest.skip("gmsh is not installed", allow_module_level=True)

from ImoldWorkbench.app import gmsh_mesher as G  # noqa: E402
from ImoldWorkbench.app import gmsh_session as S  # noqa: E402
from ImoldWorkbench.app import tessellation as T  # noqa: E402
from ImoldWorkbench.app.tessellation import TessellationError  # noqa: E402

H = 2.0
SHEET = (240.0, 240.0)
STAGES = ["base", "undercuts", "frame", "shell", "mesh", "weld_orient", "validation"]


@pytest.fixture(scope="module")
def pair():
    """The demo housing (R3/R5 fillets, an R40 cap) on a 240 mm sheet: uniform and adaptive."""
    import demo_mold
    shape = demo_mold.mold_shape()
    uni = T.tessellate_mold(shape, mesh_size=H, sheet=SHEET, adaptive=False)
    ada = T.tessellate_mold(shape, mesh_size=H, sheet=SHEET)
    return shape, uni, ada


def _edges(V, F):
    e = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
    e = np.unique(e, axis=0)
    return np.linalg.norm(V[e[:, 0]] - V[e[:, 1]], axis=1), e


def test_adaptive_is_the_default_and_three_times_smaller(pair):
    _, uni, ada = pair
    assert ada.quality["adaptive"] is True and uni.quality["adaptive"] is False
    ratio = len(uni.faces) / len(ada.faces)
    assert ratio >= 3.0, (len(uni.faces), len(ada.faces))
    for fs in (uni, ada):
        q = fs.quality
        assert q["components"] == 1 and q["boundary_loops"] == 1 and q["euler"] == 1
        assert q["frac_min_angle_ge_20"] >= G.QUALITY_BAR_FRACTION
        assert q["non_manifold_edges"] == 0 and q["warnings"] == []
        assert q["area_mm2"] == pytest.approx(q["shell_area_mm2"], rel=5e-3)
        assert fs.mesh_size == H
    assert ada.quality["feature_curves"] > 0 and ada.quality["skirt_surfaces"] == 1
    assert ada.quality["max_mesh_size"] == pytest.approx(S.ADAPTIVE_SKIRT_MAX_FACTOR * H)


def test_sizes_fine_at_features_coarse_on_the_skirt(pair):
    _, uni, ada = pair
    L, e = _edges(ada.vertices, ada.faces)
    mid = 0.5 * (ada.vertices[e[:, 0]] + ada.vertices[e[:, 1]])
    # the mold (off the skirt plane) keeps the finest size; the outer skirt is coarse
    on_mold = mid[:, 2] > 1e-6
    far = (np.abs(mid[:, 0]) > 100) | (np.abs(mid[:, 1]) > 100)
    assert np.median(L[on_mold]) < 1.3 * H
    assert np.median(L[far]) > 2.5 * H
    # the skirt alone may exceed the mold's cap (ADAPTIVE_MAX_FACTOR * h)
    assert L[on_mold].max() < 1.5 * S.ADAPTIVE_MAX_FACTOR * H
    assert L.max() < 1.5 * S.ADAPTIVE_SKIRT_MAX_FACTOR * H
    corner = (np.abs(mid[:, 0]) > 110) & (np.abs(mid[:, 1]) > 110)   # >= 90 mm from the mold
    assert np.median(L[corner]) > 1.1 * S.ADAPTIVE_MAX_FACTOR * H
    Lu, _ = _edges(uni.vertices, uni.faces)
    assert 0.8 * H < np.median(Lu) < 1.2 * H
    # the base seam (where the sheet leaves the table) is as fine as in the uniform mesh
    base = (np.abs(mid[:, 2]) < 1e-9) & (np.abs(ada.vertices[e[:, 0], 2]) < 1e-9) & \
        (np.abs(ada.vertices[e[:, 1], 2]) < 1e-9) & \
        (np.abs(np.abs(mid[:, 0]) - 55) < 0.5) & (np.abs(mid[:, 1]) < 25)
    assert base.any() and np.median(L[base]) < 1.3 * H


def test_areal_stretch_field_within_one_percent(pair):
    from ImoldWorkbench.Solver import solve_forming_map
    _, uni, ada = pair
    fu = solve_forming_map(uni.vertices, uni.faces)
    fa = solve_forming_map(ada.vertices, ada.faces)
    assert fu.converged and fa.converged
    au = np.asarray(fu.areal_stretch(), dtype=float)
    P = uni.vertices[uni.faces].mean(axis=1)          # uniform triangles: equal areas
    face, _, dist = fa.locate_3d(P)
    assert np.percentile(dist, 99) < 0.1               # the same surface
    aa = np.asarray(fa.areal_stretch(), dtype=float)[face]
    part = uni.vertices[uni.faces][:, :, 2].max(axis=1) > 1e-6
    for m in (np.ones(len(au), bool), part):
        for q in (50, 95):
            assert np.percentile(aa[m], q) == pytest.approx(np.percentile(au[m], q), rel=0.01)
        assert aa[m].max() == pytest.approx(au[m].max(), rel=0.02)


def test_uniform_is_unchanged(pair):
    shape, uni, _ = pair
    d = (0.0, 0.0, 1.0)
    base = T.find_base_face(shape, d)
    shell = T.build_formed_shell(shape, d, base, frame=T.sheet_frame(shape, base, d,
                                                                     sheet=SHEET))
    V, F, s = T.mesh_shell(shell, H)                   # mesh_shell's default: uniform
    assert s["adaptive"] is False and "feature_curves" not in s
    assert np.array_equal(V, uni.vertices) and np.array_equal(F, uni.faces)


def test_stage_seconds(pair):
    _, uni, ada = pair
    for fs in (uni, ada):
        st = fs.quality["stages"]
        assert list(st) == STAGES
        assert all(v >= 0 for v in st.values())
        assert sum(st.values()) <= fs.quality["tessellate_seconds"] + 1e-6
        # "mesh" is mesh_shell's whole call less its weld/orient part: at least gmsh's run,
        # and with weld_orient at least the call's own clock (its quality figures come after)
        q = fs.quality
        assert st["mesh"] >= q["gmsh_seconds"] - 1e-6 > 0
        assert st["mesh"] + st["weld_orient"] >= q["mesh_seconds"] - 1e-6


def test_threads_option_and_errors():
    shell = T.build_formed_shell(Part.makeSphere(30, FreeCAD.Vector(0, 0, 0),
                                                 FreeCAD.Vector(0, 0, 1), 0, 90, 360),
                                 (0, 0, 1), 1, frame=(-60, 60, -60, 60))
    _, F, s = T.mesh_shell(shell, 4.0, adaptive=True, threads=2)
    assert s["gmsh_threads"] == 2 and s["components"] == 1 and len(F) > 100
    assert s["frac_min_angle_ge_20"] >= G.QUALITY_BAR_FRACTION
    for bad in (0, -1, 1.5, "2"):
        with pytest.raises(TessellationError, match="threads"):
            T.mesh_shell(shell, 4.0, threads=bad)
    with pytest.raises(TessellationError, match="mesh size"):
        T.mesh_shell(shell, 0.0, adaptive=True)
    with pytest.raises(TessellationError, match="would give about"):
        T.tessellate_mold(Part.makeBox(10, 10, 10), mesh_size=0.01)


def test_a_sharp_box_is_refined_at_its_creases():
    # No curved face: the feature curves are the creases (walls against top and skirt).
    fs = T.tessellate_mold(Part.makeBox(40, 40, 10, FreeCAD.Vector(-20, -20, 0)),
                           mesh_size=2.0, margin=60.0)
    uni = T.tessellate_mold(Part.makeBox(40, 40, 10, FreeCAD.Vector(-20, -20, 0)),
                            mesh_size=2.0, margin=60.0, adaptive=False)
    assert fs.quality["feature_curves"] >= 8
    assert len(uni.faces) / len(fs.faces) >= 3.0
    assert fs.quality["frac_min_angle_ge_20"] >= G.QUALITY_BAR_FRACTION
    L, e = _edges(fs.vertices, fs.faces)
    mid = 0.5 * (fs.vertices[e[:, 0]] + fs.vertices[e[:, 1]])
    wall = (np.abs(np.abs(mid[:, 0]) - 20) < 1e-6) & (mid[:, 2] > 1e-6)
    assert wall.any() and np.median(L[wall]) < 1.3 * 2.0


_SKIRT_PROBE = """
import json, sys
sys.path.insert(0, sys.argv[1])
import gmsh, numpy as np
from ImoldWorkbench.app.gmsh_session import _skirt_surfaces
gmsh.initialize(readConfigFiles=False)
gmsh.option.setNumber("General.Terminal", 0)
out = {}
def planes():
    return {s: np.asarray(gmsh.model.getNormal(s, [0.0, 0.0]), float)
            for _, s in gmsh.model.getEntities(2) if gmsh.model.getType(2, s) == "Plane"}
def case(name, build):
    gmsh.model.add(name)
    build(gmsh.model.occ)
    gmsh.model.occ.synchronize()
    out[name] = [_skirt_surfaces(gmsh, planes()), [s for _, s in gmsh.model.getEntities(2)]]
    gmsh.model.remove()
# a square sheet cut by a disc's outline: two coplanar faces, the ring owns the free edge
case("sheet", lambda o: o.fragment([(2, o.addRectangle(-50, -50, 0, 100, 100))],
                                   [(2, o.addDisk(0, 0, 0, 20, 20))]))
# a sphere alone: its only one-sided curve is the seam of a curved face
case("sphere", lambda o: o.addSphere(0, 0, 0, 10))
# two free planar faces in different planes
case("two_planes", lambda o: (o.addRectangle(0, 0, 0, 10, 10), o.addRectangle(0, 0, 5, 10, 10)))
gmsh.finalize()
print(json.dumps(out))
"""


def test_skirt_is_the_plane_of_the_free_outer_edge():
    import json
    import subprocess
    r = subprocess.run([sys.executable, "-c", _SKIRT_PROBE, _REPO], capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    got = json.loads(r.stdout.strip().splitlines()[-1])
    skirt, surfaces = got["sheet"]
    assert len(surfaces) == 2 and skirt == sorted(surfaces)   # the ring and the disc, z = 0
    assert got["sphere"][0] == [] and got["two_planes"][0] == []
    assert len(got["two_planes"][1]) == 2


def test_the_dome_keeps_the_mold_cap_and_the_skirt_coarsens():
    # A sphere cap on a frame: the skirt is found; the dome's own edges stay at most 4 h.
    shell = T.build_formed_shell(Part.makeSphere(30, FreeCAD.Vector(0, 0, 0),
                                                 FreeCAD.Vector(0, 0, 1), 0, 90, 360),
                                 (0, 0, 1), 1, frame=(-90, 90, -90, 90))
    V, F, s = T.mesh_shell(shell, 2.0, adaptive=True)
    assert s["skirt_surfaces"] == 1 and s["max_mesh_size"] == pytest.approx(12.0)
    L, e = _edges(V, F)
    mid = 0.5 * (V[e[:, 0]] + V[e[:, 1]])
    assert L[mid[:, 2] > 1e-6].max() < 1.5 * S.ADAPTIVE_MAX_FACTOR * 2.0
    assert L.max() > 1.5 * S.ADAPTIVE_MAX_FACTOR * 2.0 * 0.8
