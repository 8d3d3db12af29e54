"""Placement checks, safe-zone maps and placement suggestions on a long flat-topped box mold.

The mold is a height field on a 1 mm grid (lengths mm): a flat top 24 x 180 mm at z = 8, walls
5 mm wide (58 deg steep, sharp creases at the top and the foot), a flat skirt, 100 x 220 mm.
It is solved with boundary="free": with the clamped frame the ARAP-type map spreads the walls'
extra area over the whole top (about 7 % stretch everywhere), so no spot would pass; with the free
boundary the middle of the long top is nearly unstretched (< 1 %) and strain bands sit at the
box's ends, as a long developable ridge should behave.
"""

import numpy as np
import pytest

from ImoldWorkbench.Solver import FormingMap, solve_forming_map
from ImoldWorkbench.Solver.footprint import ffc_tail, place
from ImoldWorkbench.Solver.placement import (ERROR, FAIL, PASS, PlacementLimits, check_component,
                                             courtyards_overlap)
from ImoldWorkbench.Solver.safe_zones import (NoPlacement, PlacementItem, place_components,
                                              safe_zone_map, suggest_placement)
from solver_meshes import _grid_faces

TOP_Z = 8.0


def box_mold(hx=50.0, hy=110.0, tx=12.0, ty=90.0, wall=5.0, height=TOP_Z, step=1.0):
    """Height-field box: V (n,3), F (m,3), normals +Z."""
    x = np.linspace(-hx, hx, int(round(2 * hx / step)) + 1)
    y = np.linspace(-hy, hy, int(round(2 * hy / step)) + 1)
    X, Y = np.meshgrid(x, y, indexing="ij")
    d = np.hypot(np.maximum(np.abs(X) - tx, 0), np.maximum(np.abs(Y) - ty, 0))
    Z = height * np.clip(1 - d / wall, 0, 1)
    return np.c_[X.ravel(), Y.ravel(), Z.ravel()], _grid_faces(len(x), len(y))


@pytest.fixture(scope="module")
def fmap():
    V, F = box_mold()
    return solve_forming_map(V, F, alpha=0.2143, boundary="free")


@pytest.fixture(scope="module")
def lib():
    fl = pytest.importorskip("ImoldWorkbench.app.footprint_library")
    return fl.footprint


def _sheet(fm, p3):
    return fm.to_2d(np.asarray(p3, dtype=float))


def test_flat_top_passes_wall_fails(fmap, lib):
    fp = lib("C_0603_1608Metric")
    top = _sheet(fmap, [0.0, 0.0, TOP_Z])
    c = check_component(fmap, fp, top[0], top[1], 0.0)
    assert c.status == PASS, c.reasons
    assert c.values["max_strain"] < 0.01
    assert c.values["flatness_mm"] < 1e-9 and c.values["tilt_deg"] < 0.01
    wall = _sheet(fmap, [14.5, 0.0, TOP_Z / 2])
    c = check_component(fmap, fp, wall[0], wall[1], 0.0)
    assert c.status == FAIL
    assert any(r.startswith("tilt: 58") and "limit 10 deg" in r for r in c.reasons), c.reasons
    assert abs(c.values["tilt_deg"] - np.degrees(np.arctan(TOP_Z / 5.0))) < 0.1
    assert c.values["where"]["rule"] == "tilt"


def test_part_across_the_crease_fails_flatness_and_pad_distance(fmap, lib):
    fp = lib("SOT-23")
    edge = _sheet(fmap, [12.0, 0.0, TOP_Z])
    c = check_component(fmap, fp, edge[0], edge[1], 0.0)
    assert c.status == FAIL
    rules = {r.split(":")[0] for r in c.reasons}
    assert {"flatness", "pad_distance"} <= rules, c.reasons
    assert c.values["min_pad_distance_mm"] < PlacementLimits().min_pad_distance_mm
    per_pad = c.values["pad_distances_mm"]
    assert set(per_pad) == {"1", "2", "3"}
    assert min(per_pad.values()) == c.values["min_pad_distance_mm"]


def test_courtyard_off_the_sheet_is_an_error_naming_the_corner(fmap, lib):
    fp = lib("C_0603_1608Metric")
    lo = fmap.uv.min(axis=0)
    c = check_component(fmap, fp, lo[0] + 0.5, 0.0, 0.0)
    assert c.status == ERROR
    assert "corner 1 of 4" in c.reasons[0] and "outside the substrate" in c.reasons[0]


def test_suggest_moves_from_the_wall_onto_the_flat_top(fmap, lib):
    fp = lib("C_0603_1608Metric")
    wall = _sheet(fmap, [14.5, 0.0, TOP_Z / 2])
    x, y, rot, dist = suggest_placement(fmap, fp, wall[0], wall[1], rotation=0.0)
    c = check_component(fmap, fp, x, y, rot)
    assert c.passed
    assert 0 < dist < 10.0
    corners = fmap.to_3d(place(fp, x, y, rot).courtyard)
    assert np.allclose(corners[:, 2], TOP_Z, atol=1e-9)          # on the flat top
    # already passing: it stays
    assert suggest_placement(fmap, fp, x, y, rotation=rot)[3] == 0.0
    with pytest.raises(NoPlacement, match="no passing location within 0.5 mm"):
        suggest_placement(fmap, fp, wall[0], wall[1], radius=0.5)


@pytest.mark.parametrize("name,rot", [("C_0603_1608Metric", 0.0), ("SOT-23", 90.0)])
def test_safe_zone_map_agrees_with_check_component(fmap, lib, name, rot):
    """Both ways over 400 random vertices, half of them in the walls' band (where the rules
    change). Tolerance band: a disagreement is allowed only where the map's margin is within
    0.35 of zero (a pixel of pad distance against the 1 mm limit; the other rules stay within
    0.1); measured 0-2.5 % of these points, mostly pad distances on the grid mold's exactly
    aligned creases (many vertices at the same distance)."""
    fp = lib(name)
    m = safe_zone_map(fmap, fp, rot)
    rng = np.random.default_rng(7)
    near = np.flatnonzero(np.abs(np.abs(fmap.vertices[:, 0]) - 14.5) < 6.0)
    ids = np.r_[rng.choice(len(fmap.uv), 200, replace=False), rng.choice(near, 200, replace=False)]
    got = []
    for i in ids:
        c = check_component(fmap, fp, *fmap.uv[i], rot)
        got.append(c.passed)
        if c.status == ERROR:
            assert not m.inside[i]
    got = np.array(got)
    disagree = got != m.passes[ids]
    rate = disagree.mean()
    print(f"{name} rot {rot}: {int(got.sum())} pass, {len(ids) - int(got.sum())} fail, "
          f"disagreement {100 * rate:.2f} % ({int(disagree.sum())} of {len(ids)})")
    assert 0.2 < got.mean() < 0.9              # a real mix of passing and failing spots
    assert rate <= 0.05
    assert np.all(np.abs(m.margin[ids[disagree]]) < 0.35)      # none outside the band


def test_rotation_matters_for_a_tail_near_the_strain_band(fmap):
    """An 11 x 4 mm FFC tail on the top's centre line, moving toward the box's end: lying
    across the box (0 deg) it stays in the low-strain row longer than along it (90 deg)."""
    fp = ffc_tail(10, 1.0)
    lim = PlacementLimits()
    ys = np.arange(40.0, 90.0, 1.0)
    ok = {}
    for rot in (0.0, 90.0):
        ok[rot] = [check_component(fmap, fp, *_sheet(fmap, [0.0, y, TOP_Z]), rot, lim).passed
                   for y in ys]
    y0 = ys[np.flatnonzero(ok[0.0])].max()
    y90 = ys[np.flatnonzero(ok[90.0])].max()
    assert y0 > y90 + 2.0
    c = check_component(fmap, fp, *_sheet(fmap, [0.0, y0, TOP_Z]), 90.0, lim)
    assert any(r.startswith("max_strain") for r in c.reasons), c.reasons
    m0, m90 = safe_zone_map(fmap, fp, 0.0), safe_zone_map(fmap, fp, 90.0)
    i = m0.nearest(*_sheet(fmap, [0.0, y0 - 1.0, TOP_Z]))
    assert m0.passes[i] and not m90.passes[i]


def test_place_components_without_overlap(fmap, lib):
    top = _sheet(fmap, [0.0, 0.0, TOP_Z])
    names = ["SOT-23", "C_0603_1608Metric", "R_0603_1608Metric", "C_0805_2012Metric",
             "LED_0603_1608Metric"]
    items = [PlacementItem(f"U{k}", lib(n), top[0] + 20.0, top[1] + k) for k, n in
             enumerate(names)]       # all wanted on the wall, nearly on top of each other
    nets = [[("U0", "1"), ("U1", "1")], [("U1", "2"), ("U2", "1")], [("U2", "2"), ("U3", "1")],
            [("U3", "2"), ("U4", "1")]]
    out = place_components(fmap, items, nets=nets)
    assert set(out) == {it.ref for it in items}
    polys = []
    for it in items:
        p = out[it.ref]
        assert p["check"].passed
        assert check_component(fmap, it.footprint, p["x"], p["y"], p["rotation"]).passed
        polys.append(place(it.footprint, p["x"], p["y"], p["rotation"]).courtyard)
        assert p["moved_mm"] < 20.0
    for a in range(len(polys)):
        for b in range(a + 1, len(polys)):
            assert not courtyards_overlap(polys[a], polys[b])


def test_courtyards_overlap():
    sq = np.array([[0, 0], [2, 0], [2, 1], [0, 1]], dtype=float)
    assert courtyards_overlap(sq, sq + (1.5, 0))
    assert not courtyards_overlap(sq, sq + (2.0, 0))           # touching
    assert courtyards_overlap(sq, sq * 0.2 + (0.5, 0.5))       # inside


def test_undeformed_flat_sheet_passes_everywhere(lib):
    n = 61
    V = np.c_[np.repeat(np.linspace(0, 30, n), n), np.tile(np.linspace(0, 30, n), n),
              np.zeros(n * n)]
    F = _grid_faces(n, n)
    fm = FormingMap.from_arrays(V, F, V[:, :2].copy())
    fp = lib("SOT-23")
    for x, y, r in [(15, 15, 0), (7.3, 21.1, 90), (22.0, 9.5, 33)]:
        c = check_component(fm, fp, x, y, r)
        assert c.status == PASS
        assert abs(c.values["max_strain"]) < 1e-12 and c.values["flatness_mm"] < 1e-12
        assert c.values["tilt_deg"] < 1e-6
        assert abs(c.values["areal_min"] - 1) < 1e-12 and abs(c.values["areal_max"] - 1) < 1e-12
        assert np.isinf(c.values["min_pad_distance_mm"])        # no hazard at all
    m = safe_zone_map(fm, fp, 0.0)
    fits = np.all((fm.uv >= 1.8) & (fm.uv <= 28.2), axis=1)
    assert np.all(m.passes[fits])
    assert not np.any(m.passes[~m.inside])
    assert np.max(np.abs(m.values["max_strain"][fits])) < 1e-12


def test_half_turn_symmetry_reuses_the_map(fmap, lib):
    """A chip (two equal pads) maps onto itself under a half turn, so its safe-zone maps at r
    and r + 180 deg agree vertex by vertex (computed independently here); a SOT-23 (three pads)
    does not, and its maps are not taken for each other."""
    from ImoldWorkbench.Solver.safe_zones import half_turn_symmetric
    chip, sot = lib("C_0603_1608Metric"), lib("SOT-23")
    assert half_turn_symmetric(chip) and half_turn_symmetric(lib("FFC_P1.00mm_N08"))
    assert not half_turn_symmetric(sot)
    a, b = safe_zone_map(fmap, chip, 30.0), safe_zone_map(fmap, chip, 210.0)
    assert np.array_equal(a.passes, b.passes)
    assert np.allclose(a.margin, b.margin, atol=1e-9)
    s0, s180 = safe_zone_map(fmap, sot, 0.0), safe_zone_map(fmap, sot, 180.0)
    assert not np.allclose(s0.values["min_pad_distance_mm"], s180.values["min_pad_distance_mm"])
