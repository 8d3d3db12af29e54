"""The printed strip of a trace and pad polygons on the sheet (plain numpy, mm, sheet (u, v)):
mitred offset sides of a centre line, the strip's and a polygon's triangles. Used by the STEP
export (app.export_step) and by benches that pre-check which traces can be printed as a strip.
"""

import math

import numpy as np

MITER_LIMIT = 4.0          # offset corner at most this x width/2 from the centre line


def clean_polyline(points2d, closed, what):
    """points2d (k,2) without repeated points (nor a repeated closing point): (m,2) sheet mm;
    ValueError naming ``what`` for a bad shape, NaN or zero length."""
    p = np.asarray(points2d, dtype=float)
    if p.ndim != 2 or p.shape[1] != 2 or len(p) < 2:
        raise ValueError("%s: points2d must be (k,2) with k >= 2, got shape %s"
                         % (what, p.shape))
    if not np.all(np.isfinite(p)):
        raise ValueError("%s: points2d holds NaN or infinite values" % what)
    keep = np.r_[True, np.linalg.norm(np.diff(p, axis=0), axis=1) > 1e-9]
    p = p[keep]
    if closed and len(p) > 2 and np.linalg.norm(p[0] - p[-1]) <= 1e-9:
        p = p[:-1]
    if len(p) < (3 if closed else 2):
        raise ValueError("%s has zero length on the sheet" % what)
    return p


def strip_sides(points2d, width, closed=False, what="trace"):
    """The printed strip of a centre line (k,2): (left (k,2), right (k,2)) sheet mm, the
    offsets by +-width/2 at every vertex (mitred; a closed line is not repeated at the end).
    ValueError for a width <= 0 or a turn sharper than the miter limit allows."""
    w = float(width)
    if not math.isfinite(w) or w <= 0:
        raise ValueError("%s: width must be > 0 mm, got %r" % (what, width))
    p = clean_polyline(points2d, closed, what)
    seg = np.diff(np.vstack([p, p[:1]]) if closed else p, axis=0)
    t = seg / np.linalg.norm(seg, axis=1)[:, None]
    n = np.column_stack([-t[:, 1], t[:, 0]])            # left normal per segment
    if closed:
        n_in, n_out = np.roll(n, 1, axis=0), n
    else:
        n_in, n_out = np.vstack([n[:1], n]), np.vstack([n, n[-1:]])
    m = n_in + n_out
    cos_half = np.linalg.norm(m, axis=1) / 2.0           # cos of half the turn angle
    if np.any(cos_half < 1.0 / MITER_LIMIT):
        i = int(np.argmin(cos_half))
        raise ValueError("%s turns back on itself at (%.3f, %.3f) on the sheet (a turn of "
                         "%.0f deg; at most %.0f deg can be printed as a ribbon)"
                         % (what, p[i, 0], p[i, 1], 2 * math.degrees(math.acos(
                             max(min(cos_half[i], 1.0), 0.0))),
                            2 * math.degrees(math.acos(1.0 / MITER_LIMIT))))
    miter = m / (np.linalg.norm(m, axis=1) * cos_half)[:, None]   # unit bisector / cos
    half = 0.5 * w
    return p + half * miter, p - half * miter


def strip_triangles(left, right, closed):
    """(s,3,2) counter-clockwise triangles covering the strip between left and right."""
    k = len(left)
    i = np.arange(k if closed else k - 1)
    j = (i + 1) % k
    a = np.stack([right[i], right[j], left[j]], axis=1)
    b = np.stack([right[i], left[j], left[i]], axis=1)
    return ccw(np.concatenate([a, b]))


def signed_area(tri):
    """(s,) signed areas (mm2, > 0 counter-clockwise) of triangles (s,3,2)."""
    d1, d2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    return 0.5 * (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0])


def ccw(tri):
    """A copy of the triangles (s,3,2), each turned counter-clockwise."""
    tri = np.array(tri, dtype=float)
    flip = signed_area(tri) < 0
    tri[flip] = tri[flip][:, ::-1]
    return tri


def polygon_triangles(poly, what="polygon"):
    """(t,3,2) counter-clockwise triangles of a simple polygon (k,2) (ear clipping)."""
    p = np.asarray(poly, dtype=float)
    if p.ndim != 2 or p.shape[1] != 2 or len(p) < 3 or not np.all(np.isfinite(p)):
        raise ValueError("%s must be a (k,2) polygon with k >= 3 finite points" % what)
    if np.linalg.norm(p[0] - p[-1]) <= 1e-12:
        p = p[:-1]
    area = 0.5 * float(np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1]))
    if abs(area) <= 1e-12:
        raise ValueError("%s has zero area" % what)
    idx = list(range(len(p))) if area > 0 else list(range(len(p)))[::-1]
    out = []

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    guard = 0
    while len(idx) > 3 and guard < 10 * len(p) ** 2:
        guard += 1
        for k in range(len(idx)):
            i0, i1, i2 = idx[k - 1], idx[k], idx[(k + 1) % len(idx)]
            a, b, c = p[i0], p[i1], p[i2]
            if cross(a, b, c) <= 1e-14:
                continue
            if any(cross(a, b, p[q]) >= 0 and cross(b, c, p[q]) >= 0 and cross(c, a, p[q]) >= 0
                   for q in idx if q not in (i0, i1, i2)):
                continue
            out.append((a, b, c))
            del idx[k]
            break
        else:
            raise ValueError("%s is not a simple polygon (it crosses itself)" % what)
    out.append(tuple(p[q] for q in idx))
    return np.array(out, dtype=float)

