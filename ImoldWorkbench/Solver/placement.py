"""Per-component forming checks: does a rigid SMD part placed on the flat sheet survive forming?

A part at sheet (x, y) mm, rotated ``rotation`` degrees CCW, is checked against the forming map
(FormingMap: V (n,3) on the formed surface S, F (m,3), uv (n,2) sheet mm) by five rules, each a
value compared with a limit of ``PlacementLimits``:

* ``max_strain``: largest principal strain l1 - 1 over the triangles the courtyard covers (the
  bonded body and joints cannot follow any stretch);
* ``areal_stretch``: range (min, max) of the areal stretch l1 * l2 over the same triangles;
* ``flatness``: largest distance (mm) of the formed surface under the courtyard from its
  best-fit plane (a rigid body cannot follow curvature: its joints would be pried open);
* ``tilt``: angle (deg) between that plane's normal and the draw direction;
* ``pad_distance``: smallest sheet distance (mm) from any pad to a hazard: a sharp mold edge
  (an interior mesh edge whose dihedral angle exceeds ``sharp_edge_deg``) or a high-strain
  zone (a triangle with l1 - 1 > ``hazard_strain``). Distances are measured on the flat sheet,
  where the part is placed.

Sampling (check_component): a grid in the footprint frame with spacing
s = min(median sheet edge length / 4, smallest courtyard extent / 8) (mesh-size relative, and
at least 8 samples across the courtyard), clipped to the courtyard polygon, plus points every s
along the courtyard outline and every mesh vertex inside it. A triangle counts as covered when a
sample lies in it or one of its corners lies inside the courtyard. The plane is the total least
squares plane (SVD) of the grid samples' 3D images (uniform in area), and flatness is the largest
|distance| over all samples. Pads are sampled the same way (outline + interior + centre).

Status: PASS (every rule within its limit), FAIL (reasons name rule, value and limit), ERROR
(the courtyard leaves the sheet: the reason names the corner, or the placement is not finite).
``rule_margins`` gives the normalised slack of each rule, shared with safe_zones.
"""

import math
import weakref
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import ConvexHull, cKDTree

from .footprint import place, rotation_matrix

RULES = ("max_strain", "areal_stretch", "flatness", "tilt", "pad_distance")
PASS, FAIL, ERROR = "PASS", "FAIL", "ERROR"


@dataclass(frozen=True)
class PlacementLimits:
    """Limits of the per-component checks (mm, degrees, ratios). Defaults and why:

    * max_strain 0.02: the issue's default; conductive-epoxy joints and rigid bodies crack at a
      few % of substrate strain.
    * areal_range (0.98, 1.02): +-2 % in area equals the 2 % strain limit for uniaxial stretch
      (areal = l1 when l2 = 1), so it is no stricter there, but it catches equibiaxial stretch
      (about 1 % each way) and compression (l1 <= 1, invisible to max_strain; a compressed sheet
      wrinkles and lifts a bonded body).
    * flatness_mm 0.05: the issue's default (about a tenth of a typical epoxy dot height).
    * max_tilt_deg 10: separates tops from walls. Past 10 deg the courtyard sits on a slope the
      sheet slid over while draping (the model's strain is least reliable there), and an LED or
      sensor loses < 2 % on axis at 10 deg (cos 10 deg = 0.985).
    * min_pad_distance_mm 1.0: keeps each joint (pad plus about 0.3 mm of epoxy fillet) out of
      the transition zone around a crease or strain band, which the map smears over about one
      element.
    * sharp_edge_deg 30: an interior edge whose faces meet at more than 30 deg is a crease the
      mesh does not resolve as a fillet (a fillet of radius r meshed with edge h bends h / r
      rad per edge, so 30 deg means r < ~2 h).
    * hazard_strain 0.05: a triangle stretched more than 5 % is a high-strain zone (printed
      silver starts to lose conductivity there).
    """
    max_strain: float = 0.02
    areal_range: tuple = (0.98, 1.02)
    flatness_mm: float = 0.05
    max_tilt_deg: float = 10.0
    min_pad_distance_mm: float = 1.0
    sharp_edge_deg: float = 30.0
    hazard_strain: float = 0.05

    def __post_init__(self):
        lo, hi = (float(v) for v in self.areal_range)
        if not (0.0 < lo <= 1.0 <= hi):
            raise ValueError(f"areal_range must satisfy 0 < min <= 1 <= max, got {self.areal_range}")
        for name in ("max_strain", "flatness_mm", "max_tilt_deg", "min_pad_distance_mm",
                     "sharp_edge_deg", "hazard_strain"):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"{name} must be a finite number >= 0, got {v}")


@dataclass
class ComponentCheck:
    """Result of check_component: status PASS/FAIL/ERROR, reasons (list of str naming rule,
    value and limit), values (max_strain, areal_min, areal_max, flatness_mm, tilt_deg,
    min_pad_distance_mm, pad_distances_mm {pad number: mm}, margin, rule_margins {rule: slack},
    samples, spacing_mm, where = {rule, sheet (2,), 3d (3,)} of the worst spot)."""
    status: str
    reasons: list = field(default_factory=list)
    values: dict = field(default_factory=dict)

    @property
    def passed(self):
        return self.status == PASS


# ------------------------------------------------------------------------------ map data

_CACHE = weakref.WeakKeyDictionary()


def map_data(fmap):
    """Per-map arrays shared by every check (cached per map): stretch (m,2), areal (m,),
    strain (m,) = l1 - 1, edge (median sheet edge length, mm), dihedral (e,) deg per edge
    (0 on the boundary), edges (e,2)."""
    d = _CACHE.get(fmap)
    if d is None:
        st = fmap.stretches()
        mesh = fmap.mesh
        e = mesh.edges
        ef = mesh.edge_faces
        inner = ef[:, 1] >= 0
        dih = np.zeros(len(e))
        nrm = mesh.normals
        cosang = np.einsum("ij,ij->i", nrm[ef[inner, 0]], nrm[ef[inner, 1]])
        dih[inner] = np.degrees(np.arccos(np.clip(cosang, -1.0, 1.0)))
        seg = fmap.uv[e[:, 1]] - fmap.uv[e[:, 0]]
        d = {"stretch": st, "areal": st[:, 0] * st[:, 1], "strain": st[:, 0] - 1.0,
             "edge": float(np.median(np.hypot(seg[:, 0], seg[:, 1]))), "dihedral": dih,
             "edges": e, "hazards": {}}
        _CACHE[fmap] = d
    return d


def hazards(fmap, limits):
    """The hazard geometry for pad distances, cached per (map, thresholds): dict with
    ``bad_face`` (m,) bool (high strain), ``segments`` (h,2,2) sheet mm (sharp edges and the
    edges of high-strain triangles), ``tree`` (cKDTree of segment midpoints or None),
    ``half_len`` (max half segment length)."""
    d = map_data(fmap)
    key = (float(limits.sharp_edge_deg), float(limits.hazard_strain))
    h = d["hazards"].get(key)
    if h is None:
        bad = d["strain"] > limits.hazard_strain
        mesh = fmap.mesh
        sharp = d["dihedral"] > limits.sharp_edge_deg
        # An edge of a high-strain triangle bounds the zone (interior ones are harmless extras).
        bad_edge = np.zeros(len(d["edges"]), dtype=bool)
        bad_edge[mesh.face_edges[bad].ravel()] = True
        ids = np.flatnonzero(sharp | bad_edge)
        segs = fmap.uv[d["edges"][ids]]                    # (h,2,2)
        mid = segs.mean(axis=1)
        half = 0.5 * np.linalg.norm(segs[:, 1] - segs[:, 0], axis=1)
        h = {"bad_face": bad, "sharp_edge": sharp, "segments": segs,
             "tree": cKDTree(mid) if len(ids) else None,
             "half_len": float(half.max()) if len(ids) else 0.0}
        d["hazards"][key] = h
    return h


def distance_to_hazards(fmap, limits, points):
    """Sheet distance (k,) mm of points (k,2) to the nearest hazard (exact point-segment
    distances; 0 inside a high-strain triangle; inf when the map has no hazard)."""
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    h = hazards(fmap, limits)
    out = np.full(len(p), np.inf)
    if h["tree"] is not None:
        d0, _ = h["tree"].query(p)
        # Any segment within d0 of p has its midpoint within d0 + half its length.
        cand = h["tree"].query_ball_point(p, d0 + h["half_len"] + 1e-12)
        for i, ids in enumerate(cand):
            s = h["segments"][ids]
            a, b = s[:, 0], s[:, 1]
            ab = b - a
            t = np.clip(np.einsum("ij,ij->i", p[i] - a, ab) / np.maximum(
                np.einsum("ij,ij->i", ab, ab), 1e-300), 0.0, 1.0)
            q = a + t[:, None] * ab
            out[i] = float(np.min(np.hypot(q[:, 0] - p[i, 0], q[:, 1] - p[i, 1])))
    face, _ = fmap.locate_2d(p)
    inside_bad = (face >= 0) & h["bad_face"][np.maximum(face, 0)]
    out[inside_bad] = 0.0
    return out


# ------------------------------------------------------------------------------ rules

def rule_margins(values, limits):
    """Normalised slack (k,5) per rule in RULES order for value arrays (k,) in ``values``
    (max_strain, areal_min, areal_max, flatness_mm, tilt_deg, min_pad_distance_mm): >= 0 within
    the limit, capped at 1; NaN values (no pads) count as 1."""
    lo, hi = (float(v) for v in limits.areal_range)

    def slack(v, lim):
        v = np.asarray(v, dtype=float)
        return (lim - v) / lim if lim > 0 else np.where(v <= 0.0, 1.0, -1.0)

    areal = np.minimum((np.asarray(values["areal_min"]) - lo) / max(1.0 - lo, 1e-12),
                       (hi - np.asarray(values["areal_max"])) / max(hi - 1.0, 1e-12))
    pd = np.asarray(values["min_pad_distance_mm"], dtype=float)
    lim = float(limits.min_pad_distance_mm)
    pad = (pd - lim) / lim if lim > 0 else np.where(pd >= 0.0, 1.0, -1.0)
    out = np.column_stack([slack(values["max_strain"], limits.max_strain), areal,
                           slack(values["flatness_mm"], limits.flatness_mm),
                           slack(values["tilt_deg"], limits.max_tilt_deg), pad])
    out = np.where(np.isnan(out), 1.0, out)
    return np.minimum(out, 1.0)


def plane_fit(points):
    """Total least squares plane of points (k,3): (centroid (3,), unit normal (3,))."""
    c = points.mean(axis=0)
    _, _, vt = np.linalg.svd(points - c, full_matrices=False)
    return c, vt[2]


def sample_spacing(fmap, footprint):
    """check_component's sample spacing s (mm): see the module docstring."""
    ext = np.ptp(np.asarray(footprint.courtyard, dtype=float), axis=0)
    return float(min(map_data(fmap)["edge"] / 4.0, ext.min() / 8.0))


def _outline_points(poly, step):
    """Points every <= step along a closed polygon (k,2), corners included."""
    a = np.asarray(poly, dtype=float)
    b = np.roll(a, -1, axis=0)
    out = []
    for p, q in zip(a, b):
        n = max(1, int(math.ceil(np.hypot(*(q - p)) / step)))
        t = np.arange(n)[:, None] / n
        out.append(p + t * (q - p))
    return np.vstack(out)


def points_in_polygon(points, poly):
    """Points (k,2) inside polygon (j,2) (vectorised even-odd rule; boundary may go either way)."""
    p = np.asarray(points, dtype=float)
    a = np.asarray(poly, dtype=float)
    b = np.roll(a, -1, axis=0)
    x, y = p[:, 0:1], p[:, 1:2]
    cross = (a[None, :, 1] > y) != (b[None, :, 1] > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        xi = a[None, :, 0] + (y - a[None, :, 1]) * (b[None, :, 0] - a[None, :, 0]) / \
            (b[None, :, 1] - a[None, :, 1])
    return np.count_nonzero(cross & (x < xi), axis=1) % 2 == 1


def polygon_samples(poly, step):
    """(grid samples inside poly at spacing step (k,2), outline samples (j,2))."""
    poly = np.asarray(poly, dtype=float)
    lo, hi = poly.min(axis=0), poly.max(axis=0)
    nx = max(1, int(math.ceil((hi[0] - lo[0]) / step)))
    ny = max(1, int(math.ceil((hi[1] - lo[1]) / step)))
    gx = lo[0] + (np.arange(nx) + 0.5) * (hi[0] - lo[0]) / nx
    gy = lo[1] + (np.arange(ny) + 0.5) * (hi[1] - lo[1]) / ny
    g = np.column_stack([np.repeat(gx, ny), np.tile(gy, nx)])
    return g[points_in_polygon(g, poly)], _outline_points(poly, step)


def _fmt(rule, v):
    if rule in ("max_strain",):
        return f"{100 * v:.3g} %"
    if rule == "tilt":
        return f"{v:.3g} deg"
    return f"{v:.4g} mm"


def check_component(fmap, footprint, x, y, rotation=0.0, limits=None):
    """Check ``footprint`` placed at sheet (x, y) mm, ``rotation`` deg CCW, on the forming map
    ``fmap`` against ``limits`` (PlacementLimits()); returns a ComponentCheck."""
    limits = limits or PlacementLimits()
    vals = [float(v) for v in (x, y, rotation)]
    if not all(math.isfinite(v) for v in vals):
        return ComponentCheck(ERROR, [f"placement must be finite, got {(x, y, rotation)}"], {})
    x, y, rotation = vals
    s = sample_spacing(fmap, footprint)
    placed = place(footprint, x, y, rotation, max_error=0.01)
    court = placed.courtyard
    # The corners first: an ERROR should say which corner leaves the sheet.
    face_c, _ = fmap.locate_2d(court)
    if np.any(face_c < 0):
        k = int(np.flatnonzero(face_c < 0)[0])
        local = np.asarray(footprint.courtyard, dtype=float)[k]
        return ComponentCheck(ERROR, [
            f"courtyard leaves the sheet: corner {k + 1} of {len(court)} (footprint "
            f"({local[0]:+.3g}, {local[1]:+.3g}) mm) at sheet ({court[k, 0]:.3f}, "
            f"{court[k, 1]:.3f}) mm is outside the substrate"], {})
    grid_l, outline_l = polygon_samples(footprint.courtyard, s)
    R = rotation_matrix(rotation)
    grid = grid_l @ R.T + (x, y)
    outline = outline_l @ R.T + (x, y)
    uv = fmap.uv
    lo, hi = court.min(axis=0), court.max(axis=0)
    cand = np.flatnonzero(np.all((uv >= lo) & (uv <= hi), axis=1))
    vin = cand[points_in_polygon(uv[cand], court)] if len(cand) else cand
    pts = np.vstack([grid, outline, uv[vin]])
    face, bary = fmap.locate_2d(pts)
    if np.any(face < 0):
        k = int(np.flatnonzero(face < 0)[0])
        return ComponentCheck(ERROR, [f"courtyard leaves the sheet: the courtyard area at sheet "
                                      f"({pts[k, 0]:.3f}, {pts[k, 1]:.3f}) mm is outside the "
                                      f"substrate"], {})
    p3 = np.einsum("kj,kjd->kd", bary, fmap.vertices[fmap.faces[face]])
    p3[len(grid) + len(outline):] = fmap.vertices[vin]
    d = map_data(fmap)
    covered = np.unique(face)
    if len(vin):
        # Faces around the inside vertices: the rows of F that use them.
        use = np.zeros(len(uv), dtype=bool)
        use[vin] = True
        covered = np.union1d(covered, np.flatnonzero(use[fmap.faces].any(axis=1)))
    strain = d["strain"][covered]
    areal = d["areal"][covered]
    centre, normal = plane_fit(p3[:len(grid)] if len(grid) >= 3 else p3)
    dev = np.abs((p3 - centre) @ normal)
    ddir = np.asarray(fmap.draw_direction, dtype=float)
    ddir = ddir / np.linalg.norm(ddir)
    tilt = math.degrees(math.acos(min(1.0, abs(float(normal @ ddir)))))
    # Pads: outline + interior + centre samples, exact distances to the hazard segments.
    pad_d, pad_where, per_pad = np.nan, None, {}
    if placed.pads:
        samples = []
        for p in placed.pads:
            g, o = polygon_samples(p.outline, s)
            samples.append(np.vstack([g, o, p.center[None]]))
        dist = distance_to_hazards(fmap, limits, np.vstack(samples))
        owner = np.repeat(np.arange(len(samples)), [len(q) for q in samples])
        for j, p in enumerate(placed.pads):
            per_pad[p.number] = float(dist[owner == j].min())
        k = int(np.argmin(dist))
        pad_d, pad_where = float(dist[k]), np.vstack(samples)[k]
    values = {"max_strain": float(strain.max()), "areal_min": float(areal.min()),
              "areal_max": float(areal.max()), "flatness_mm": float(dev.max()),
              "tilt_deg": tilt, "min_pad_distance_mm": pad_d, "pad_distances_mm": per_pad,
              "samples": int(len(pts)), "spacing_mm": s}
    margins = rule_margins({k: np.array([v]) for k, v in values.items()}, limits)[0]
    values["margin"] = float(margins.min())
    values["rule_margins"] = {r: float(m) for r, m in zip(RULES, margins)}
    # Where: the worst spot of the tightest rule.
    worst = RULES[int(np.argmin(margins))]
    if worst in ("max_strain", "areal_stretch"):
        fa = covered[int(np.argmax(strain))] if worst == "max_strain" else covered[
            int(np.argmax(np.maximum(1.0 - areal, areal - 1.0)))]
        w2 = uv[fmap.faces[fa]].mean(axis=0)
        w3 = fmap.vertices[fmap.faces[fa]].mean(axis=0)
    elif worst == "flatness":
        k = int(np.argmax(dev))
        w2, w3 = pts[k], p3[k]
    elif worst == "pad_distance" and pad_where is not None:
        w2, w3 = pad_where, fmap.to_3d(pad_where)
    else:
        w2, w3 = np.array([x, y]), fmap.to_3d(np.array([x, y]))
    values["where"] = {"rule": worst, "sheet": [float(v) for v in w2],
                       "3d": [float(v) for v in w3]}
    reasons = []
    lo_a, hi_a = limits.areal_range
    if values["max_strain"] > limits.max_strain:
        reasons.append(f"max_strain: {_fmt('max_strain', values['max_strain'])} under the "
                       f"courtyard exceeds the limit {_fmt('max_strain', limits.max_strain)}")
    if values["areal_min"] < lo_a or values["areal_max"] > hi_a:
        reasons.append(f"areal_stretch: range [{values['areal_min']:.4f}, "
                       f"{values['areal_max']:.4f}] leaves the allowed [{lo_a:g}, {hi_a:g}]")
    if values["flatness_mm"] > limits.flatness_mm:
        reasons.append(f"flatness: {values['flatness_mm']:.4g} mm from the best-fit plane "
                       f"exceeds the limit {limits.flatness_mm:g} mm")
    if tilt > limits.max_tilt_deg:
        reasons.append(f"tilt: {tilt:.3g} deg from the draw direction exceeds the limit "
                       f"{limits.max_tilt_deg:g} deg")
    if np.isfinite(pad_d) and pad_d < limits.min_pad_distance_mm:
        reasons.append(f"pad_distance: a pad is {pad_d:.3g} mm from a sharp edge / high-strain "
                       f"zone, below the minimum {limits.min_pad_distance_mm:g} mm")
    return ComponentCheck(FAIL if reasons else PASS, reasons, values)


def _convex(poly):
    """poly itself when it is convex (courtyards usually are: no qhull call), else its hull."""
    e = np.roll(poly, -1, axis=0) - poly
    cross = e[:, 0] * np.roll(e[:, 1], -1) - e[:, 1] * np.roll(e[:, 0], -1)
    if len(poly) >= 3 and (np.all(cross >= -1e-12) or np.all(cross <= 1e-12)):
        return poly
    try:
        return poly[ConvexHull(poly).vertices]
    except Exception:      # collinear or too few points: use them as they are
        return poly


def courtyards_overlap(a, b, tol=1e-9):
    """True when polygons a (k,2) and b (j,2) (sheet mm) overlap by more than ``tol`` mm.

    Separating-axis test on the convex hulls (courtyards are rectangles or circles; a
    non-convex courtyard is treated as its hull, which is conservative). Touching does not
    count."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if np.any(a.min(axis=0) - b.max(axis=0) >= -tol) or np.any(b.min(axis=0) - a.max(axis=0)
                                                              >= -tol):
        return False        # bounding boxes apart (the x and y axes separate the hulls too)
    hulls = [_convex(a), _convex(b)]
    for poly in hulls:
        e = np.roll(poly, -1, axis=0) - poly
        axes = np.column_stack([-e[:, 1], e[:, 0]])
        axes = axes / np.maximum(np.linalg.norm(axes, axis=1), 1e-300)[:, None]
        pa = hulls[0] @ axes.T
        pb = hulls[1] @ axes.T
        gap = np.maximum(pa.min(axis=0) - pb.max(axis=0), pb.min(axis=0) - pa.max(axis=0))
        if np.any(gap >= -tol):
            return False
    return True
