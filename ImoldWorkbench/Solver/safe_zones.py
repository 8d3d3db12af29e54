"""Safe-zone maps (where may a package go on the sheet?), placement suggestion and greedy
placement of several parts, all against the per-component rules of placement.py.

safe_zone_map evaluates, for the footprint's centre at every substrate vertex uv (n,2) mm of a
FormingMap, the same five rules as check_component, without running it per vertex:

1. Raster: a regular grid of pixel centres over the sheet's bounding box, spacing
   s = min(median sheet edge / 2, smallest courtyard extent / 4, narrowest pad / 2) (grown only
   to keep at most 4M pixels and 1500 courtyard pixels). Each pixel gets its triangle by a vectorised scan of
   every triangle's bounding box (no point location), hence its strain l1 - 1 and areal stretch
   (per triangle) and its 3D image (barycentric).
2. Hazards: pixels in high-strain triangles or on sharp-edge segments; one Euclidean distance
   transform gives every pixel's distance to the nearest hazard.
3. Windows: the (rotated) courtyard becomes a fixed set of K pixel offsets (inside grid plus
   outline), each pad likewise. For a vertex centre (snapped to its nearest pixel) the rules are
   reductions over its window gathered as an (n, K) index array: max strain, min/max areal,
   any pixel off the sheet, a total-least-squares plane from the window's 3x3 covariance
   (batched eigh) giving tilt and max |distance| (flatness); the pad distance is the minimum
   of the distance transform over the pad windows minus s/4 (pad and hazard pixels sit up to
   s/sqrt(2) off the true outlines either way; s/4 centres the error measured in the tests).

Cost: O(pixels + n K): about 0.5-0.8 s for a 100k-triangle map and a 0603 with the per-map
raster built, 0.25 s for another rotation on the same map (bench/RESULTS_placement.md).
Differences from check_component come from snapping the centre (<= s / sqrt(2)) and the coarser
sampling; they only flip decisions near a rule's boundary. Measured on the box mold of
tests/solver/test_solver_placement.py (1000 vertices per case, half in the walls' band):
0-1.7 % disagreement (0603, SOT-23 at 45/90 deg, FFC tail at 0/30 deg), every one with
|margin| < 0.1 except pad distances (|margin| < 0.35, i.e. within about one pixel of the
1 mm limit).
"""

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.ndimage import distance_transform_edt
from scipy.spatial import cKDTree

from .footprint import pad_polygon, rotation_matrix
from .placement import (RULES, PlacementLimits, check_component, courtyards_overlap, hazards,
                        map_data, points_in_polygon, polygon_samples, rule_margins)

MAX_PIXELS = 4_000_000
MAX_WINDOW = 1500
CHUNK = 4096


class NoPlacement(RuntimeError):
    """No passing location exists (within the given radius); ``reason`` says why."""

    def __init__(self, reason):
        self.reason = reason
        super().__init__(reason)


@dataclass
class SafeZoneMap:
    """Per-vertex result of safe_zone_map for the footprint's centre at uv[i] (n = len(uv)):
    ``passes`` (n,) bool, ``margin`` (n,) smallest normalised slack over the rules (>= 0
    passes; -1 where the courtyard leaves the sheet), ``rule_margins`` (n,5) in RULES order,
    ``values`` {max_strain, areal_min, areal_max, flatness_mm, tilt_deg, min_pad_distance_mm}
    (n,) each, ``inside`` (n,) courtyard fully on the sheet, ``uv`` (n,2), spacing_mm, seconds.
    """
    footprint: str
    rotation: float
    uv: np.ndarray
    passes: np.ndarray
    margin: np.ndarray
    rule_margins: np.ndarray
    values: dict
    inside: np.ndarray
    spacing_mm: float
    seconds: float
    _tree: object = field(default=None, repr=False)

    def nearest(self, x, y):
        """Index of the vertex nearest to sheet (x, y) mm."""
        if self._tree is None:
            self._tree = cKDTree(self.uv)
        return int(self._tree.query([float(x), float(y)])[1])

    def worst_rule(self):
        """(n,) name of the tightest rule at each vertex."""
        return np.array(RULES)[np.argmin(self.rule_margins, axis=1)]


# ------------------------------------------------------------------------------ raster

def map_spacing(fmap, footprint):
    """Pixel spacing (mm) of safe_zone_map for this footprint (see the module docstring)."""
    court = np.asarray(footprint.courtyard, dtype=float)
    ext = np.ptp(court, axis=0)
    s = min(map_data(fmap)["edge"] / 2.0, float(ext.min()) / 4.0)
    if footprint.pads:      # at least two pixels across the narrowest pad
        s = min(s, min(min(p.size) for p in footprint.pads) / 2.0)
    box = np.ptp(fmap.uv, axis=0)
    s = max(s, math.sqrt(float(box[0] * box[1]) / MAX_PIXELS),
            math.sqrt(float(ext[0] * ext[1]) / MAX_WINDOW))
    return s


def _raster(fmap, s):
    """Pixel fields of the sheet at spacing s, cached per (map, s): lo (2,), shape (nx, ny), face
    (nx*ny,) (-1 off the sheet), p3 (nx*ny,3) 3D image."""
    d = map_data(fmap)
    cache = d.setdefault("rasters", {})
    r = cache.get(s)
    if r is not None:
        return r
    uv, F = fmap.uv, fmap.faces
    lo = uv.min(axis=0)
    nx, ny = (np.floor(np.ptp(uv, axis=0) / s + 1e-9).astype(np.int64) + 1)
    tri = uv[F]                                              # (m,3,2)
    i0 = np.ceil((tri.min(axis=1) - lo) / s - 1e-9).astype(np.int64)
    i1 = np.floor((tri.max(axis=1) - lo) / s + 1e-9).astype(np.int64)
    cnt = np.maximum(i1 - i0 + 1, 0)
    tot = cnt[:, 0] * cnt[:, 1]
    face = np.full(nx * ny, -1, dtype=np.int64)
    bary = np.zeros((nx * ny, 3))
    # Barycentric l1, l2 of pixel (i, j) as affine functions of (i, j): one (m,6) table, one
    # gather per candidate pixel.
    a, e1, e2 = tri[:, 0], tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / (e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    ox, oy = lo[0] - a[:, 0], lo[1] - a[:, 1]
    coef = np.column_stack([s * e2[:, 1] * inv, -s * e2[:, 0] * inv,
                            (ox * e2[:, 1] - oy * e2[:, 0]) * inv,
                            -s * e1[:, 1] * inv, s * e1[:, 0] * inv,
                            (e1[:, 0] * oy - e1[:, 1] * ox) * inv,
                            i0[:, 0], i0[:, 1], np.maximum(cnt[:, 1], 1)])
    # Triangles in batches: each enumerates the pixels of its bounding box, keeps those inside.
    starts = np.r_[0, np.cumsum(tot)]
    b0 = 0
    while b0 < len(F):
        b1 = int(np.searchsorted(starts, starts[b0] + 2_000_000, side="right")) - 1
        b1 = min(max(b1, b0 + 1), len(F))
        t = np.repeat(np.arange(b0, b1), tot[b0:b1])
        loc = np.arange(len(t)) - np.repeat(starts[b0:b1] - starts[b0], tot[b0:b1])
        k = coef[t]                                           # (N,9)
        cj = k[:, 8].astype(np.int64)
        di = loc // cj
        ii = k[:, 6].astype(np.int64) + di
        jj = k[:, 7].astype(np.int64) + (loc - di * cj)
        l1 = k[:, 0] * ii + k[:, 1] * jj + k[:, 2]
        l2 = k[:, 3] * ii + k[:, 4] * jj + k[:, 5]
        l0 = 1.0 - l1 - l2
        ok = (l0 >= -1e-9) & (l1 >= -1e-9) & (l2 >= -1e-9) & (ii < nx) & (jj < ny) & \
            (ii >= 0) & (jj >= 0)
        flat = ii[ok] * ny + jj[ok]
        face[flat] = t[ok]
        bary[flat] = np.column_stack([l0[ok], l1[ok], l2[ok]])
        b0 = b1
    on = face >= 0
    p3 = np.zeros((nx * ny, 3))
    p3[on] = np.einsum("kj,kjd->kd", bary[on], fmap.vertices[F[face[on]]])
    r = {"lo": lo, "shape": (int(nx), int(ny)), "face": face, "p3": p3, "s": s, "edt": {}}
    cache[s] = r
    return r


def _hazard_distance(fmap, r, limits):
    """Per-pixel sheet distance (nx*ny,) mm to the nearest hazard pixel (inf: no hazard)."""
    key = (float(limits.sharp_edge_deg), float(limits.hazard_strain))
    out = r["edt"].get(key)
    if out is not None:
        return out
    h = hazards(fmap, limits)
    nx, ny = r["shape"]
    s = r["s"]
    face = r["face"]
    bad = (face >= 0) & h["bad_face"][np.maximum(face, 0)]
    segs = fmap.uv[map_data(fmap)["edges"][np.flatnonzero(h["sharp_edge"])]]
    if len(segs):
        ln = np.linalg.norm(segs[:, 1] - segs[:, 0], axis=1)
        k = np.maximum(1, np.ceil(ln / (0.5 * s)).astype(np.int64))
        sid = np.repeat(np.arange(len(segs)), k + 1)
        tpar = (np.arange(len(sid)) - np.repeat(np.r_[0, np.cumsum(k + 1)[:-1]], k + 1)) / \
            np.repeat(k, k + 1)
        pts = segs[sid, 0] + tpar[:, None] * (segs[sid, 1] - segs[sid, 0])
        ij = np.rint((pts - r["lo"]) / s).astype(np.int64)
        ij = np.clip(ij, 0, [nx - 1, ny - 1])
        bad[ij[:, 0] * ny + ij[:, 1]] = True
    if bad.any():
        out = distance_transform_edt(~bad.reshape(nx, ny), sampling=s).ravel()
    else:
        out = np.full(nx * ny, np.inf)
    r["edt"][key] = out
    return out


def _offsets(poly, s):
    """Pixel offsets (K,2) int covering polygon poly (k,2) (relative to the centre): pixel
    centres inside, plus the pixels nearest to outline samples."""
    g, o = polygon_samples(poly, s)
    pts = [np.rint(o / s)]
    lo, hi = np.floor(poly.min(axis=0) / s), np.ceil(poly.max(axis=0) / s)
    gx, gy = np.meshgrid(np.arange(lo[0], hi[0] + 1), np.arange(lo[1], hi[1] + 1), indexing="ij")
    grid = np.column_stack([gx.ravel(), gy.ravel()])
    pts.append(grid[points_in_polygon(grid * s, poly)])
    return np.unique(np.vstack(pts).astype(np.int64), axis=0)


# ------------------------------------------------------------------------------ the map

def safe_zone_map(fmap, footprint, rotation=0.0, limits=None):
    """SafeZoneMap of ``footprint`` rotated ``rotation`` deg CCW, centred at each vertex uv."""
    t0 = time.perf_counter()
    limits = limits or PlacementLimits()
    s = map_spacing(fmap, footprint)
    r = _raster(fmap, s)
    d = map_data(fmap)
    nx, ny = r["shape"]
    face = r["face"]
    on = face >= 0
    fi = np.maximum(face, 0)
    # Strain, areal stretch and the 3D image side by side: the windows gather them at once.
    fields = np.column_stack([np.where(on, d["strain"][fi], np.nan), d["areal"][fi], r["p3"]])
    dist = _hazard_distance(fmap, r, limits)
    R = rotation_matrix(rotation)
    win = _offsets(np.asarray(footprint.courtyard, dtype=float) @ R.T, s)
    pads = [_offsets(np.asarray(_pad_poly(p), dtype=float) @ R.T, s) for p in footprint.pads]
    padwin = np.unique(np.vstack(pads), axis=0) if pads else np.zeros((0, 2), dtype=np.int64)
    uv = fmap.uv
    n = len(uv)
    c = np.rint((uv - r["lo"]) / s).astype(np.int64)          # the snapped centres (n,2)
    vals = {k: np.full(n, np.nan) for k in ("max_strain", "areal_min", "areal_max",
                                            "flatness_mm", "tilt_deg", "min_pad_distance_mm")}
    inside = np.zeros(n, dtype=bool)
    ddir = np.asarray(fmap.draw_direction, dtype=float)
    ddir = ddir / np.linalg.norm(ddir)
    # Flat pixel offsets; a window reaching past the raster is off the sheet (the raster covers
    # the sheet's bounding box), so only the centre's row/column needs a range test.
    woff = win[:, 0] * ny + win[:, 1]
    poff = padwin[:, 0] * ny + padwin[:, 1]
    both = np.vstack([win, padwin])
    c_ok = (c[:, 0] + both[:, 0].min() >= 0) & (c[:, 0] + both[:, 0].max() < nx) & \
        (c[:, 1] + both[:, 1].min() >= 0) & (c[:, 1] + both[:, 1].max() < ny)
    cflat = c[:, 0] * ny + c[:, 1]
    K = len(win)
    for a in range(0, n, CHUNK):
        rows = a + np.flatnonzero(c_ok[a:a + CHUNK])
        if not len(rows):
            continue
        G = fields[cflat[rows, None] + woff[None, :]]          # (k,K,5), one gather
        st = G[:, :, 0]
        ok = ~np.isnan(st).any(axis=1)                         # NaN: a pixel off the sheet
        rows, G, st = rows[ok], G[ok], st[ok]
        inside[rows] = True
        vals["max_strain"][rows] = st.max(axis=1)
        vals["areal_min"][rows] = G[:, :, 1].min(axis=1)
        vals["areal_max"][rows] = G[:, :, 1].max(axis=1)
        P = G[:, :, 2:]                                        # (k,K,3) 3D images
        mean = P.mean(axis=1)
        # Covariance from the raw second moments (no centred copy of the window).
        cov = np.matmul(P.transpose(0, 2, 1), P) - K * mean[:, :, None] * mean[:, None, :]
        _, vec = np.linalg.eigh(cov)
        nrm = vec[:, :, 0]                                     # smallest eigenvalue's vector
        h = np.matmul(P, nrm[:, :, None])[:, :, 0] - np.einsum("ki,ki->k", mean, nrm)[:, None]
        vals["flatness_mm"][rows] = np.abs(h).max(axis=1)
        vals["tilt_deg"][rows] = np.degrees(np.arccos(np.clip(np.abs(nrm @ ddir), 0.0, 1.0)))
        if len(poff):
            pd = dist[cflat[rows, None] + poff[None, :]].min(axis=1)
            # Pixel-centre distances: pad pixels and hazard pixels each sit up to s/sqrt(2) off
            # the true outlines, in either direction; s/4 off centres the error measured on the
            # test molds (tests/solver/test_solver_placement.py).
            vals["min_pad_distance_mm"][rows] = np.maximum(pd - 0.25 * s, 0.0)
    rm = rule_margins(vals, limits)
    rm[~inside] = -1.0
    margin = rm.min(axis=1)
    return SafeZoneMap(footprint.name, float(rotation), uv, margin >= 0.0, margin, rm, vals,
                       inside, s, time.perf_counter() - t0)


def _pad_poly(pad):
    return pad_polygon(pad, max_error=0.01)


# ------------------------------------------------------------------------------ suggestions

def half_turn_symmetric(fp, tol=1e-9):
    """True when the footprint's courtyard and pads (shapes, not numbers) map onto themselves
    under a half turn about its origin: its safe-zone maps at r and r + 180 deg are then the
    same and one is computed once."""
    court = np.asarray(fp.courtyard, dtype=float)
    def rows(a):
        a = np.round(np.asarray(a, dtype=float) / tol) * tol
        return a[np.lexsort(a.T[::-1])]
    if court.shape != rows(-court).shape or not np.allclose(rows(court), rows(-court),
                                                             atol=10 * tol):
        return False
    key = sorted((p.shape, tuple(np.round(p.size, 9)), round(p.rotation % 180.0, 9),
                  round(p.roundrect_ratio, 9), tuple(np.round(p.position, 9))) for p in fp.pads)
    flipped = sorted((p.shape, tuple(np.round(p.size, 9)), round(p.rotation % 180.0, 9),
                      round(p.roundrect_ratio, 9), tuple(np.round(-np.asarray(p.position), 9)))
                     for p in fp.pads)
    return key == flipped


def _zone_map(fmap, footprint, rot, limits, maps, symmetric):
    """maps[rot] (computed once; a half-turn-symmetric footprint's map at rot + 180 reused)."""
    if rot not in maps:
        twin = float((rot + 180.0) % 360.0)
        if symmetric and twin in maps:
            maps[rot] = replace(maps[twin], rotation=rot)
        else:
            maps[rot] = safe_zone_map(fmap, footprint, rot, limits)
    return maps[rot]


def _courtyard_at(footprint, x, y, rotation):
    return np.asarray(footprint.courtyard, dtype=float) @ rotation_matrix(rotation).T + (x, y)


def _axis_rectangle(poly, tol=1e-9):
    """True when poly (k,2) is an axis-aligned rectangle (it then equals its bounding box)."""
    lo, hi = poly.min(axis=0), poly.max(axis=0)
    on_box = (np.abs(poly - lo) <= tol) | (np.abs(poly - hi) <= tol)
    return bool(np.all(on_box)) and len(poly) <= 5


def _free_of(poly, occupied, boxes=None):
    """poly (k,2) overlaps none of ``occupied``; ``boxes`` (lo (n,2), hi (n,2), rectangle (n,))
    of them decide the far ones, and two axis-aligned rectangles, without the exact test."""
    if boxes is not None and len(occupied):
        lo, hi = poly.min(axis=0), poly.max(axis=0)
        tol = 1e-9              # as courtyards_overlap: touching is no overlap
        near = np.flatnonzero(np.all((lo < boxes[1] - tol) & (hi > boxes[0] + tol), axis=1))
        if not len(near):
            return True
        if _axis_rectangle(poly) and np.all(boxes[2][near]):
            return False
        return not any(courtyards_overlap(poly, occupied[i]) for i in near)
    return not any(courtyards_overlap(poly, o) for o in occupied)


def _boxes(occupied):
    polys = [np.asarray(o, dtype=float) for o in occupied]
    if not polys:
        return np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0, dtype=bool)
    return (np.array([p.min(axis=0) for p in polys]), np.array([p.max(axis=0) for p in polys]),
            np.array([_axis_rectangle(p) for p in polys]))


def suggest_placement(fmap, footprint, x, y, rotations=(0, 90, 180, 270), radius=None,
                      limits=None, occupied=(), rotation=None, min_margin=0.0, max_checks=200,
                      maps=None):
    """Nearest passing placement of ``footprint`` to sheet (x, y) mm.

    Returns (x, y, rotation, distance mm). If ``rotation`` (the current one) is given and the part
    already passes there (clear of ``occupied`` courtyards, polygons (k,2) sheet mm), it stays.
    Otherwise candidates are the vertices whose safe-zone map (one per rotation in
    ``rotations``) passes with margin >= min_margin, within ``radius`` mm (None: anywhere),
    clear of ``occupied``; sorted by distance (within one median edge length, the larger margin
    first: the best rotation), each is confirmed by check_component (at most max_checks).
    ``maps`` ({rotation: SafeZoneMap}) reuses maps. Raises NoPlacement with the reason.
    """
    limits = limits or PlacementLimits()
    x, y = float(x), float(y)
    if rotation is not None:
        here = check_component(fmap, footprint, x, y, rotation, limits)
        if here.passed and _free_of(_courtyard_at(footprint, x, y, rotation), occupied):
            return x, y, float(rotation), 0.0
    maps = {} if maps is None else maps
    symmetric = half_turn_symmetric(footprint)
    cand = []
    best_margin = -np.inf
    for rot in rotations:
        rot = float(rot)
        m = _zone_map(fmap, footprint, rot, limits, maps, symmetric)
        dist = np.hypot(m.uv[:, 0] - x, m.uv[:, 1] - y)
        near = np.ones(len(dist), dtype=bool) if radius is None else dist <= radius
        if near.any():
            best_margin = max(best_margin, float(m.margin[near].max()))
        ids = np.flatnonzero(near & m.passes & (m.margin >= min_margin))
        cand.extend((dist[i], -m.margin[i], rot, i) for i in ids)
    where = "on the sheet" if radius is None else f"within {radius:g} mm of ({x:.3f}, {y:.3f})"
    if not cand:
        raise NoPlacement(f"no passing location {where} for {footprint.name} at rotations "
                          f"{tuple(float(r) for r in rotations)} (best margin "
                          f"{best_margin:.3g}, needs >= {max(min_margin, 0.0):g})")
    tie = map_data(fmap)["edge"]
    cand.sort(key=lambda t: (math.floor(t[0] / tie), t[1], t[0]))
    checked = 0
    occupied = [np.asarray(o, dtype=float) for o in occupied]
    boxes = _boxes(occupied)
    for dist, _neg, rot, i in cand:
        u, v = maps[rot].uv[i]
        if not _free_of(_courtyard_at(footprint, u, v, rot), occupied, boxes):
            continue
        if checked >= max_checks:
            break
        checked += 1
        if check_component(fmap, footprint, u, v, rot, limits).passed:
            return float(u), float(v), rot, float(dist)
    raise NoPlacement(f"no passing location {where} for {footprint.name}: {len(cand)} map "
                      f"candidates, none of the {checked} nearest clear of the occupied "
                      f"courtyards passed check_component")


@dataclass
class PlacementItem:
    """One part for place_components: reference, footprint, wanted sheet position (mm) and
    rotation (deg), the rotations it may take, its own PlacementLimits (None: the call's), and
    ``slide`` (2,): a direction along which it may move freely (moving across it costs
    SIDEWAYS times as much: a part fanned out from a connector keeps its place in the fan)."""
    ref: str
    footprint: object
    x: float
    y: float
    rotation: float = 0.0
    rotations: tuple = (0, 90, 180, 270)
    limits: object = None
    slide: tuple = None


SIDEWAYS = 4.0     # cost per mm moved across an item's slide direction, against 1 along it


def _moved(c, it):
    """Cost (k,) of moving item ``it`` from its wanted spot to candidates c (k,2) mm."""
    d = c - (it.x, it.y)
    if it.slide is None:
        return np.hypot(d[:, 0], d[:, 1])
    s = np.asarray(it.slide, dtype=float)
    s = s / max(float(np.hypot(*s)), 1e-12)
    along = d @ s
    return np.hypot(along, SIDEWAYS * (d[:, 0] * s[1] - d[:, 1] * s[0]))


def _cheapest_clear(c, cost, court, boxes, count, chunk=512):
    """(ids, n): up to ``count`` candidate centres c (k,2), cheapest first, whose courtyard
    (court (j,2) about the centre) has its bounding box clear of ``boxes`` [(lo, hi)]; n = how
    many candidates were found clear (all of them when fewer than ``count``)."""
    order = np.argsort(cost, kind="stable")
    if not boxes:
        return order[:count], len(order)
    blo = np.array([b[0] for b in boxes]) + 1e-9
    bhi = np.array([b[1] for b in boxes]) - 1e-9
    cmin, cmax = court.min(axis=0), court.max(axis=0)
    found = []
    for k in range(0, len(order), chunk):
        sub = order[k:k + chunk]
        lo, hi = c[sub] + cmin, c[sub] + cmax
        hit = np.all((lo[:, None] < bhi[None]) & (hi[:, None] > blo[None]), axis=2).any(axis=1)
        found.append(sub[~hit])
        if sum(len(f) for f in found) >= count:
            break
    ids = np.concatenate(found) if found else np.zeros(0, dtype=np.int64)
    return ids[:count], len(ids)


def _footprint_key(fp):
    """Footprints equal in content share their zone maps (one per package, not per part)."""
    key = getattr(fp, "_zone_key", None)
    if key is None:
        key = repr(fp.to_dict())
        try:
            fp._zone_key = key
        except AttributeError:      # a frozen footprint: recomputed each time, still cheap
            pass
    return key


def _pad_offset(fp, number):
    return np.asarray(fp.pad(number).position, dtype=float)


def place_components(fmap, items, limits=None, nets=(), net_weight=1.0, max_checks=50,
                     occupied=(), anchors=None, order=None, skip_unplaceable=False, maps=None):
    """Place several parts on passing spots without courtyard overlap, keeping nets short.

    ``items``: PlacementItem (or dicts with its fields). ``nets``: sequences of (ref, pad
    number) pins that are connected. Greedy, largest courtyard first (the hardest to fit): each
    part takes the passing vertex (any allowed rotation) minimising
    cost = distance moved + net_weight * sum of distances from its pins to the other pins of
    their nets (placed parts at their new pads, unplaced ones at their wanted pads), among
    spots whose courtyard's bounding box is clear of the placed courtyards' and of the
    ``occupied`` ones (polygons (k,2) sheet mm of parts that stay; exact for rectangles at
    multiples of 90 deg, conservative otherwise), confirmed by check_component.
    ``anchors`` {ref: (x, y, rotation, footprint)}: parts that stay, whose pins count in the net
    lengths. ``order``: the refs in the order to place them (default largest courtyard first).
    Returns {ref: {x, y, rotation, moved_mm, check}}; raises NoPlacement naming the part, or
    with ``skip_unplaceable`` leaves such a part at its wanted spot with ``check`` None.
    ``maps``: a dict kept between calls to reuse the zone maps (one per package and rotation).
    """
    limits = limits or PlacementLimits()
    its = [i if isinstance(i, PlacementItem) else PlacementItem(**i) for i in items]
    by_ref = {i.ref: i for i in its}
    if order is None:
        order = sorted(range(len(its)), key=lambda k: -float(np.prod(np.ptp(
            np.asarray(its[k].footprint.courtyard, dtype=float), axis=0))))
    else:
        index = {i.ref: k for k, i in enumerate(its)}
        order = [index[r] for r in order] + [k for k, i in enumerate(its) if i.ref not in order]
    anchors = dict(anchors or {})
    placed = {}
    boxes = [(np.asarray(o, dtype=float).min(axis=0), np.asarray(o, dtype=float).max(axis=0))
             for o in occupied]
    maps = {} if maps is None else maps

    def pin_pos(ref, number):
        if ref in anchors and ref not in by_ref:
            x, y, rot, fp = anchors[ref]
            return _pad_offset(fp, number) @ rotation_matrix(rot).T + (x, y)
        if ref in placed:
            p = placed[ref]
            it = by_ref[ref]
            return _pad_offset(it.footprint, number) @ rotation_matrix(p["rotation"]).T + \
                (p["x"], p["y"])
        it = by_ref[ref]
        return _pad_offset(it.footprint, number) @ rotation_matrix(it.rotation).T + (it.x, it.y)

    for k in order:
        it = its[k]
        links = []               # (own pad number, other pin position (2,))
        for net in nets:
            own = [str(p) for r, p in net if r == it.ref]
            others = [(r, str(p)) for r, p in net if r != it.ref and (r in by_ref or
                                                                      r in anchors)]
            for p in own:
                links.extend((p, pin_pos(r, q)) for r, q in others)
        cand, total = [], 0
        for rot in it.rotations:
            rot = float(rot)
            lim = it.limits or limits
            fmaps = maps.setdefault((_footprint_key(it.footprint), lim), {})
            m = _zone_map(fmap, it.footprint, rot, lim, fmaps,
                          half_turn_symmetric(it.footprint))
            ids = np.flatnonzero(m.passes)
            if not len(ids):
                continue
            c = m.uv[ids]
            cost = _moved(c, it)
            Rm = rotation_matrix(rot)
            for p, q in links:
                pp = c + _pad_offset(it.footprint, p) @ Rm.T
                cost = cost + net_weight * np.hypot(pp[:, 0] - q[0], pp[:, 1] - q[1])
            court = np.asarray(it.footprint.courtyard, dtype=float) @ Rm.T
            clear, n_clear = _cheapest_clear(c, cost, court, boxes, max_checks)
            total += n_clear
            cand.extend(zip(cost[clear], [rot] * len(clear), c[clear, 0], c[clear, 1]))
        cand.sort(key=lambda t: t[0])
        done = False
        for cost, rot, u, v in cand[:max_checks]:
            chk = check_component(fmap, it.footprint, u, v, rot, it.limits or limits)
            if chk.passed:
                placed[it.ref] = {"x": float(u), "y": float(v), "rotation": rot,
                                  "moved_mm": float(math.hypot(u - it.x, v - it.y)),
                                  "check": chk}
                poly = _courtyard_at(it.footprint, u, v, rot)
                boxes.append((poly.min(axis=0), poly.max(axis=0)))
                done = True
                break
        if not done and skip_unplaceable:
            placed[it.ref] = {"x": float(it.x), "y": float(it.y), "rotation": float(it.rotation),
                              "moved_mm": 0.0, "check": None}
        elif not done:
            raise NoPlacement(f"no passing location clear of the placed parts for {it.ref} "
                              f"({it.footprint.name}): {total} candidates, the "
                              f"{min(len(cand), max_checks)} cheapest failed check_component")
    return placed
