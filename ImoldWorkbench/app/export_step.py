"""STEP (AP214) of the formed circuit: trace ribbons, pad faces and component bodies on the
formed part, each a named product, alone or with the mold.

Units are mm; sheet coordinates are the substrate's (u, v). The data is plain (no document
objects; ``objects.formed_circuit.step_items_from_document`` collects it from a setup):

* trace: dict ``name`` (str), ``net`` (str, "" = none), ``points2d`` ((k,2) sheet mm, the
  printed centre line after smoothing), ``width`` (printed width, mm > 0), ``closed`` (bool,
  optional, default False).
* component: dict ``ref``, ``value``, ``package`` (str), ``pads`` (list of dict ``number``
  (str) and ``polygon`` ((k,2) sheet mm, the pad outline, not repeated at the end)), ``body``
  (None for parts with nothing standing on the sheet, else a dict, either ``outline3d``
  ((k,3) mm, the body's base polygon on the formed part), ``normal`` ((3,) unit, away from the
  mold) and ``height`` (mm), or box parameters ``origin`` ((3,) the base's centre), ``normal``,
  ``e1``, ``e2`` ((3,) the base's directions) and ``size`` ((w, l, h) mm along e1, e2, normal)).

``formed_circuit_shapes`` turns these into a list of (name, Part.Shape):

* A trace ribbon (``ribbons=True``) is the image under the forming map of the printed strip
  (the centre line offset by +-width/2 on the sheet, mitred joins, a bend's inner loop cut
  out, flat ends flush with the centre line's ends, as the Trace's wire ends): one shell of
  degree (1, 1) B-spline faces (u along the ribbon, mm; v across it), each within STEP_TOL =
  0.005 mm of the formed mesh - ONE face unless a sharp crease needs more than
  MAX_POLES_PER_MM poles per mm, then several sewn along straight rulings, and exact planar
  pieces only for a short part that cannot be fitted (app.step_ribbon). ``ribbons=False``
  gives the 3D wire: the centre line through its crossings with the mesh edges (the Trace's
  Shape). Name: "trace <name> (net <net>)" or "trace <name>".
* A pad "pad <ref>.<n>": one face, a degree (1, 1) B-spline grid over the pad (its (u, v) the
  sheet, so the pad outline is its trim curve), refined to the same tolerance; planar pieces
  past MAX_POLES.
* A body: the base polygon extruded along the normal, a solid "body <ref> <package>".

``stage_step(out, path, shapes, mold_shape=None)`` writes them through app.atomic_write
(``write_step`` stages and commits; app.step_write). Bad input (nothing to export, a trace or
pad off the sheet, a width <= 0) raises ValueError naming it; an unwritable target raises
atomic_write.WriteError.

Modules: app.step_strip (sheet strip and polygons), app.step_grid (B-spline grids and their
deviation), app.step_planar (exact planar pieces), app.step_ribbon (ribbons), app.step_write
(the file).
"""

import math

import numpy as np

from ImoldWorkbench.app.freecad_env import ensure_freecad
from ImoldWorkbench.app.step_grid import (CHECK, MAX_POLES, MAX_POLES_PER_MM,  # noqa: F401
                                          MAX_REFINE, MERGE, STEP_TOL, deviation,
                                          exact_cells, map_points, surface, worst)
from ImoldWorkbench.app.step_planar import cut_and_map, planar_shell, vec  # noqa: F401
from ImoldWorkbench.app.step_ribbon import ribbon_shell
from ImoldWorkbench.app.step_strip import (MITER_LIMIT, ccw, clean_polyline,  # noqa: F401
                                           polygon_triangles, strip_sides)
from ImoldWorkbench.app.step_write import (CIRCUIT_LABEL, MOLD_LABEL, stage_step,  # noqa: F401
                                           write_step)
from ImoldWorkbench.Solver.curves import substrate_index

FreeCAD = ensure_freecad()


# ------------------------------------------------------------------------------ names

def trace_label(name, net=""):
    """The STEP product name of a trace."""
    return "trace %s (net %s)" % (name, net) if net else "trace %s" % name


def pad_label(ref, number):
    """The STEP product name of a pad."""
    return "pad %s.%s" % (ref, number)


def body_label(ref, package):
    """The STEP product name of a component body."""
    return ("body %s %s" % (ref, package)).strip()


# ------------------------------------------------------------------------------ pads

def _pad_shell(fmap, polygon, what, tol=STEP_TOL):
    """A pad polygon (k,2) on the formed part: one face of a degree (1, 1) B-spline grid whose
    (u, v) is the sheet (in a frame along the pad's longest edge), cells halved until within
    tol/2 of the formed surface, trimmed by the polygon; planar pieces when the grid would
    need more than MAX_POLES poles (a pad over a crease)."""
    import Part
    tris = polygon_triangles(polygon, what)             # (checks the polygon)
    p = np.asarray(polygon, dtype=float)
    p = p[np.linalg.norm(p - np.roll(p, 1, axis=0), axis=1) > 1e-9]
    if np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1]) < 0:
        p = p[::-1]
    d = np.roll(p, -1, axis=0) - p
    e1 = d[int(np.argmax(np.linalg.norm(d, axis=1)))]
    e1 = e1 / np.linalg.norm(e1)
    e2 = np.array([-e1[1], e1[0]])
    puv = np.column_stack([(p - p[0]) @ e1, (p - p[0]) @ e2])
    map_points(fmap, p, what)                           # the outline must be on the sheet
    idx = substrate_index(fmap)
    seg, e, _t, _u = idx.crossings(p, np.roll(p, -1, axis=0), np.zeros(len(p), dtype=bool))
    if idx.boundary_edge[e].any():
        x = p[seg[idx.boundary_edge[e]][0]]
        raise ValueError("%s leaves the sheet near (%.3f, %.3f)" % (what, x[0], x[1]))
    us, vs = (np.array([puv[:, c].min(), puv[:, c].max()]) for c in (0, 1))
    for _round in range(MAX_REFINE):
        P2 = p[0] + us[:, None, None] * e1 + vs[None, :, None] * e2
        P3 = map_points(fmap, P2, what, extend=True)
        exact = exact_cells(fmap, P2)
        d_u, d_v, d_in = worst(fmap, P2, P3, exact)
        bad_u = (np.maximum(d_u, d_in) > 0.5 * tol).any(axis=1)
        bad_v = (np.maximum(d_v, d_in) > 0.5 * tol).any(axis=0)
        done = not (bad_u.any() or bad_v.any())
        if done and deviation(fmap, P2, P3, *CHECK, skip=exact).max() <= tol:
            break
        if done or _round == MAX_REFINE - 1 or \
                (len(us) + bad_u.sum()) * (len(vs) + bad_v.sum()) > MAX_POLES:
            p3, _p2, t = cut_and_map(fmap, ccw(tris), what)
            return planar_shell(p3, t, what)
        us = np.sort(np.r_[us, 0.5 * (us[:-1] + us[1:])[bad_u]])
        vs = np.sort(np.r_[vs, 0.5 * (vs[:-1] + vs[1:])[bad_v]])
    surf = surface(P3, us, vs)
    V2 = FreeCAD.Base.Vector2d
    edges = [Part.Geom2d.Line2dSegment(V2(*map(float, a)), V2(*map(float, b))).toShape(surf)
             for a, b in zip(puv, np.roll(puv, -1, axis=0))]
    face = Part.Face(surf, Part.Wire(edges))
    if not face.isValid():
        face.fix(1e-7, 1e-7, 1e-4)
    return Part.Shell([face])



# ------------------------------------------------------------------------------ Part shapes

def trace_shape(fmap, trace, ribbon=True):
    """(name, Part.Shape) of one trace dict (see the module docstring)."""
    import Part
    name = str(trace.get("name") or "")
    if not name:
        raise ValueError("a trace without a name cannot be exported")
    label = trace_label(name, str(trace.get("net") or ""))
    what = "trace %s" % name
    closed = bool(trace.get("closed", False))
    if ribbon:
        left, right = strip_sides(trace["points2d"], trace["width"], closed, what)
        shell, _n_bspline, _n_planar = ribbon_shell(fmap, left, right, trace["width"], closed,
                                                    what)
        return label, shell
    from ImoldWorkbench.Solver.curves import curve_on_surface
    pts = clean_polyline(trace["points2d"], closed, what)
    on = fmap.to_3d(pts)
    if not np.all(np.isfinite(on)):
        bad = pts[~np.all(np.isfinite(on), axis=1)][0]
        raise ValueError("%s leaves the sheet near (%.3f, %.3f)" % (what, bad[0], bad[1]))
    _curve, out = curve_on_surface(fmap, pts, closed)
    keep = np.r_[True, np.linalg.norm(np.diff(out, axis=0), axis=1) > 1e-9]
    return label, Part.makePolygon([vec(p) for p in out[keep]])


def pad_shape(fmap, ref, pad):
    """(name, Part shell) of one pad dict ``number``, ``polygon`` of component ``ref``."""
    label = pad_label(ref, pad.get("number", ""))
    return label, _pad_shell(fmap, pad["polygon"], label)


def body_shape(ref, package, body):
    """(name, Part solid) of a body dict (outline3d + normal + height, or box parameters)."""
    import Part
    label = body_label(ref, package)
    n = np.asarray(body["normal"], dtype=float)
    if n.shape != (3,) or not np.all(np.isfinite(n)) or np.linalg.norm(n) < 1e-12:
        raise ValueError("%s: normal must be a finite non-zero 3-vector" % label)
    n = n / np.linalg.norm(n)
    if "outline3d" in body:
        ring = np.asarray(body["outline3d"], dtype=float)
        height = float(body["height"])
    else:
        o = np.asarray(body["origin"], dtype=float)
        e1, e2 = np.asarray(body["e1"], dtype=float), np.asarray(body["e2"], dtype=float)
        w, length, height = (float(x) for x in body["size"])
        if w <= 0 or length <= 0:
            raise ValueError("%s: size must be > 0, got %r" % (label, body["size"]))
        ring = np.array([o + sx * 0.5 * w * e1 + sy * 0.5 * length * e2
                         for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1))])
    if ring.ndim != 2 or ring.shape[1] != 3 or len(ring) < 3 or not np.all(np.isfinite(ring)):
        raise ValueError("%s: the base outline must be (k,3) with k >= 3 finite points" % label)
    if not math.isfinite(height) or height <= 0:
        raise ValueError("%s: height must be > 0 mm, got %r" % (label, height))
    pts = [vec(p) for p in ring]
    base = Part.Face(Part.makePolygon(pts + pts[:1]))
    return label, base.extrude(vec(n * height))


def formed_circuit_shapes(fmap, traces, components, ribbons=True):
    """[(name, Part.Shape)]: every trace (ribbon or wire), then per component its pads and
    body, in the order given (see the module docstring for the data)."""
    traces, components = list(traces or []), list(components or [])
    if not traces and not components:
        raise ValueError("nothing to export as STEP: the design has no traces and no "
                         "components")
    out = [trace_shape(fmap, t, ribbons) for t in traces]
    for c in components:
        ref = str(c.get("ref") or "")
        if not ref:
            raise ValueError("a component without a reference cannot be exported")
        out += [pad_shape(fmap, ref, pad) for pad in c.get("pads") or []]
        if c.get("body"):
            out.append(body_shape(ref, str(c.get("package") or ""), c["body"]))
    return out
