"""The original undercut detection (every tessellation sample projected with Surface.parameter),
verbatim apart from its name: the reference that app/undercuts.detect_undercuts is compared with
(tests/document/test_undercuts_fast.py) and timed against (bench/bench_undercuts.py). A plain
module without pytest, so FreeCAD's own interpreter can import it too. Lengths mm, areas mm^2.
"""

import math

import numpy as np
import FreeCAD
import Part

from ImoldWorkbench.app.mold_analysis import (arr, check_base_index, check_solid,
                                              find_base_face, interior_point, is_planar,
                                              mid_normal, model_size, reachable_faces,
                                              unit_vector)


def reference_detect_undercuts(shape, draw_direction=(0, 0, 1), base_face_index=None,
                               tol_deg=0.5):
    """The original detect_undercuts (before the screens), verbatim apart from its name."""
    d = unit_vector(draw_direction)
    check_solid(shape)
    if base_face_index is None:
        base_face_index = find_base_face(shape, d)
    base_index, level = check_base_index(shape, base_face_index, d)
    size = model_size(shape)
    reach, _ = reachable_faces(shape, d, base_index, level, 1e-6 * size + 1e-7)
    limit = -math.sin(math.radians(float(tol_deg)))
    out = []
    for i in reach:
        f = shape.Faces[i]
        if is_planar(f):
            dot = float(mid_normal(f) @ d)
            if dot < limit:
                out.append({"face": i,
                            "point": tuple(float(x) for x in interior_point(f, size * 1e-2)),
                            "normal_dot": dot, "area_mm2": float(f.Area),
                            "face_area_mm2": float(f.Area)})
            continue
        surf = f.Surface
        if isinstance(surf, (Part.Cylinder, Part.Cone)) and \
                abs(arr(surf.Axis) @ d) > 1.0 - 1e-12:
            dot = float(mid_normal(f) @ d)
            if dot >= limit:
                continue
        pts, tris = f.tessellate(size * 2e-3)
        if not tris:
            continue
        P = np.array([arr(p) for p in pts])
        T = np.asarray(tris, dtype=np.int64)
        samples = np.vstack([P, P[T].mean(axis=1)])
        dots = np.empty(len(samples))
        dx, dy, dz = (float(x) for x in d)
        for k, p in enumerate(samples.tolist()):
            try:
                u, v = surf.parameter(FreeCAD.Vector(*p))
                nv = f.normalAt(u, v)
                dots[k] = nv.x * dx + nv.y * dy + nv.z * dz
            except Exception:
                dots[k] = np.nan
        if not np.any(dots < limit):
            continue
        k = int(np.nanargmin(dots))
        tri_dot = dots[len(P):]
        tri_area = 0.5 * np.linalg.norm(np.cross(P[T[:, 1]] - P[T[:, 0]],
                                                 P[T[:, 2]] - P[T[:, 0]]), axis=1)
        down = float(tri_area[tri_dot < limit].sum())
        total = float(tri_area.sum())
        if total > 0:
            down *= f.Area / total
        out.append({"face": i, "point": tuple(float(x) for x in samples[k]),
                    "normal_dot": float(dots[k]), "area_mm2": down,
                    "face_area_mm2": float(f.Area)})
    return out
