"""Mold features below the mesh resolution and triangles under the quality bar: warnings and
the per-triangle mask of unreliable triangles (lengths in mm). FreeCAD Part for the B-rep side,
numpy/scipy for the mesh side."""

import math

import numpy as np

from ImoldWorkbench.app.mold_analysis import EdgeTable

# The documented mesh quality bar: at least 99 % of the triangles have a minimum angle of at
# least 20 degrees. A triangle below 20 degrees is marked unreliable on its own.
MIN_ANGLE_BAR_DEG = 20.0
QUALITY_BAR_FRACTION = 0.99
# A B-rep feature (edge length, face width 2*area/perimeter) below FEATURE_RATIO * mesh size is
# below the mesh resolution. Measured: a step of height s on a box meshed at h gives triangles
# whose minimum angle is atan(s/h) (s/h = 0.0005: 0.029 deg, 0.05: 2.9, 0.25: 14.0, 0.5: 26.6),
# so below tan(20 deg) = 0.364 the mesh cannot meet the bar there. The demo mold (smallest edge
# 3.14 mm, narrowest face 2.8 mm) stays clear of it up to a 7.8 mm mesh.
FEATURE_RATIO = math.tan(math.radians(MIN_ANGLE_BAR_DEG))
MAX_FEATURE_WARNINGS = 10


def triangle_min_angles(vertices, faces):
    """Minimum angle of each triangle (m,) in degrees (0 for a degenerate one)."""
    P = np.asarray(vertices, dtype=float)[np.asarray(faces)]
    a = np.linalg.norm(P[:, 1] - P[:, 2], axis=1)
    b = np.linalg.norm(P[:, 2] - P[:, 0], axis=1)
    c = np.linalg.norm(P[:, 0] - P[:, 1], axis=1)
    # Law of cosines for each corner; clip guards rounding on slivers.
    with np.errstate(invalid="ignore", divide="ignore"):
        A = np.arccos(np.clip((b * b + c * c - a * a) / (2 * b * c), -1, 1))
        B = np.arccos(np.clip((a * a + c * c - b * b) / (2 * a * c), -1, 1))
    C = np.pi - A - B
    return np.degrees(np.nan_to_num(np.minimum(np.minimum(A, B), C)))


def mesh_quality(vertices, faces):
    """Triangle quality: dict with min_angle_p1_deg, frac_min_angle_ge_20, min_angle_deg."""
    mn = triangle_min_angles(vertices, faces)
    return {"min_angle_p1_deg": float(np.percentile(mn, 1)),
            "frac_min_angle_ge_20": float(np.mean(mn >= MIN_ANGLE_BAR_DEG)),
            "min_angle_deg": float(mn.min())}


def _edge_samples(edges, spacing):
    pts = []
    for e in edges:
        if e.Degenerated:
            continue
        n = max(2, int(math.ceil(e.Length / spacing)) + 1)
        pts.extend((p.x, p.y, p.z) for p in e.discretize(Number=n))
    return np.asarray(pts, dtype=float).reshape(-1, 3)


def small_features(shell_shape, mesh_size, ratio=FEATURE_RATIO):
    """B-rep features of a shell below ``ratio * mesh_size`` (mm), smallest first.

    A face is narrow when its width 2*area/perimeter (a strip's width, a disk's radius) is
    below the limit; an edge is short when its length is. A narrow face's own edges are not
    listed again. Each: dict kind ("narrow face" or "short edge"), size_mm, point (x, y, z) mm
    on the feature, samples (k,3) mm points along its edges (spacing mesh_size/4).
    """
    limit = ratio * float(mesh_size)
    spacing = float(mesh_size) / 4.0
    faces = shell_shape.Faces
    table = EdgeTable(faces)       # each shared edge once (hash buckets, not pairwise isSame)
    lengths = [0.0 if e.Degenerated else float(e.Length) for e in table.edges]
    out, covered = [], set()
    for f, ids in zip(faces, table.face_edges):
        # a seam (listed twice on its face) is no boundary: it does not count
        perimeter = sum(lengths[k] for k in set(ids) if ids.count(k) == 1)
        if perimeter <= 0:
            continue
        width = 2.0 * f.Area / perimeter
        if width < limit:
            com = f.CenterOfMass
            try:   # the centre of mass of a curved face lies off it: project it
                p = f.distToShape(_vertex(com))[1][0][0]
            except Exception:
                p = com
            out.append({"kind": "narrow face", "size_mm": float(width),
                        "point": (float(p.x), float(p.y), float(p.z)),
                        "samples": _edge_samples([table.edges[k] for k in set(ids)], spacing)})
            covered.update(ids)
    for k, e in enumerate(table.edges):
        if e.Degenerated or lengths[k] >= limit or k in covered:
            continue
        a, b = e.ParameterRange
        p = e.valueAt(0.5 * (a + b))
        out.append({"kind": "short edge", "size_mm": lengths[k],
                    "point": (float(p.x), float(p.y), float(p.z)),
                    "samples": _edge_samples([e], spacing)})
    out.sort(key=lambda r: r["size_mm"])
    return out


def _vertex(p):
    import Part
    return Part.Vertex(p)


def _fmt_point(p):
    return "(%.2f, %.2f, %.2f) mm" % tuple(p)


def resolution_report(vertices, faces, mesh_size, features, where=None):
    """Warnings and the unreliable triangles of a mesh at target edge length ``mesh_size`` mm.

    A triangle is unreliable when its minimum angle is below MIN_ANGLE_BAR_DEG or a vertex lies
    within mesh_size/2 of a feature from small_features. ``where(point)`` may name the mold
    faces at a point (e.g. "Face4"). Returns (warnings: list of dicts kind "small_feature" or
    "mesh_quality", message, point (x, y, z) mm, size_mm / fraction, triangles; unreliable (m,)
    bool).
    """
    from scipy.spatial import cKDTree
    V = np.asarray(vertices, dtype=float)
    F = np.asarray(faces, dtype=np.int64)
    h = float(mesh_size)
    mn = triangle_min_angles(V, F)
    unreliable = mn < MIN_ANGLE_BAR_DEG
    warnings = []
    tree = cKDTree(V) if features else None
    for k, feat in enumerate(features):
        near = np.zeros(len(V), dtype=bool)
        if len(feat["samples"]):
            for idx in tree.query_ball_point(feat["samples"], 0.5 * h):
                near[idx] = True
        tri = np.any(near[F], axis=1)
        unreliable |= tri
        if k >= MAX_FEATURE_WARNINGS:
            continue
        name = where(feat["point"]) if where is not None else None
        if feat["kind"] == "narrow face":
            what = "%s is %.3g mm wide" % (name or "a face", feat["size_mm"])
        else:
            what = "a %.3g mm edge%s" % (feat["size_mm"], " of " + name if name else "")
        warnings.append({
            "kind": "small_feature", "feature": feat["kind"], "size_mm": feat["size_mm"],
            "point": feat["point"], "triangles": int(tri.sum()),
            "message": "mold feature below the mesh resolution at %s: %s, smaller than the "
                       "mesh size %g mm; the map's %d triangles there are unreliable (use a "
                       "mesh size below %.3g mm or remove the feature)"
                       % (_fmt_point(feat["point"]), what, h, int(tri.sum()),
                          feat["size_mm"] / FEATURE_RATIO)})
    if len(features) > MAX_FEATURE_WARNINGS:
        rest = features[MAX_FEATURE_WARNINGS:]
        warnings.append({
            "kind": "small_feature", "feature": "more", "size_mm": rest[-1]["size_mm"],
            "point": rest[0]["point"], "triangles": 0,
            "message": "%d more mold features below the mesh resolution (%.3g to %.3g mm), "
                       "the first at %s" % (len(rest), rest[0]["size_mm"], rest[-1]["size_mm"],
                                            _fmt_point(rest[0]["point"]))})
    frac = float(np.mean(mn >= MIN_ANGLE_BAR_DEG)) if len(mn) else 1.0
    if frac < QUALITY_BAR_FRACTION:
        worst = int(np.argmin(mn))
        p = tuple(float(c) for c in V[F[worst]].mean(axis=0))
        name = where(p) if where is not None else None
        bad = int(np.sum(mn < MIN_ANGLE_BAR_DEG))
        warnings.append({
            "kind": "mesh_quality", "fraction": frac, "point": p, "triangles": bad,
            "message": "mesh quality below the bar: %.2f %% of the triangles have a minimum "
                       "angle >= %g deg (bar: %g %%); the worst, %.3g deg, at %s%s; the map's "
                       "%d triangles below %g deg are unreliable"
                       % (100.0 * frac, MIN_ANGLE_BAR_DEG, 100.0 * QUALITY_BAR_FRACTION,
                          mn[worst], _fmt_point(p), " on " + name if name else "", bad,
                          MIN_ANGLE_BAR_DEG)})
    return warnings, unreliable
