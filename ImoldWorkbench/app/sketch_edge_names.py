"""The two numberings of a sketch's edges and the conversion between them.

Sketcher names an edge in two ways. In sketch edit mode ``Edge<N>`` is geometry N of the
sketch's Geometry list (1-based, construction geometry counted: Edge5 = ``Geometry[4]``, the
geometry index 4 that Sketcher's Python API uses). Outside edit mode the 3D view and the tree
select edges of the sketch's Shape, which leaves construction geometry out, so the same line can
be Edge4 there. iMold's Trace stores the edit-mode numbers (``Edges``), converts what the user
picked in the mode they were in, and names edges back in that mode's numbering in its messages.

Shape edges are matched to geometry by their end points, mid point and length (mm, tolerance
MATCH_TOL), in sketch coordinates. No document objects are changed here.
"""

import re

import numpy as np

MATCH_TOL = 1e-6            # mm: a shape edge and a geometry element coincide within this
_EDGE = re.compile(r"^Edge([0-9]+)$")


def _is_edge_geometry(g):
    return hasattr(g, "toShape") and type(g).__name__ != "Point"


def _signature(edge, to_local=None):
    """(first point, last point, mid point) (3,3) and length of a Part edge, in sketch
    coordinates when to_local (a Placement) is given."""
    t0, t1 = edge.FirstParameter, edge.LastParameter
    pts = [edge.Vertexes[0].Point, edge.Vertexes[-1].Point, edge.valueAt(0.5 * (t0 + t1))]
    if to_local is not None:
        pts = [to_local.multVec(p) for p in pts]
    return np.array([[p.x, p.y, p.z] for p in pts], dtype=float), float(edge.Length)


def _same_edge(a, b):
    (pa, la), (pb, lb) = a, b
    if abs(la - lb) > MATCH_TOL or np.linalg.norm(pa[2] - pb[2]) > MATCH_TOL:
        return False
    same = np.linalg.norm(pa[:2] - pb[:2], axis=1).max()
    flipped = np.linalg.norm(pa[:2] - pb[1::-1], axis=1).max()
    return min(same, flipped) <= MATCH_TOL


def shape_edge_numbers(sketch):
    """{geometry index (0-based): number of that edge outside edit mode (1-based, the sketch
    Shape's Edge<N>)} for every non-construction edge the Shape shows."""
    geo = sketch.Geometry
    to_local = sketch.Placement.inverse()
    cands = {}
    for i, g in enumerate(geo):
        if sketch.getConstruction(i) or not _is_edge_geometry(g):
            continue
        try:
            cands[i] = _signature(g.toShape())
        except Exception:  # a degenerate element has no shape edge to match
            continue
    out = {}
    for k, e in enumerate(sketch.Shape.Edges):
        sig = _signature(e, to_local)
        for i, c in cands.items():
            if i not in out and _same_edge(sig, c):
                out[i] = k + 1
                break
    return out


def edge_names(sketch, indices, edit_mode):
    """{geometry index: the name the user sees for it}: Edge<index+1> in edit mode, else the
    Shape's Edge<N> followed by the edit-mode name in brackets (so both views can be found)."""
    if edit_mode:
        return {int(i): "Edge%d" % (int(i) + 1) for i in indices}
    shape = shape_edge_numbers(sketch)
    out = {}
    for i in indices:
        i = int(i)
        if i in shape:
            out[i] = "Edge%d (Edge%d in sketch edit mode)" % (shape[i], i + 1)
        else:
            out[i] = "Edge%d of sketch edit mode" % (i + 1)
    return out


def selected_geometry(sketch, subnames, edit_mode):
    """0-based geometry indices (in the order picked, no repeats) of selected sub-elements.

    subnames: selection names such as "Edge5"; edit_mode: the sketch was open in Sketcher's
    edit mode when they were picked (names count geometry) or not (names count Shape edges).
    No sub-elements -> [] (= all edges). Raises ValueError naming a pick that is not one of
    the sketch's own non-construction edges.
    """
    if not subnames:
        return []
    geo = sketch.Geometry
    by_shape = None
    out = []
    for name in subnames:
        # FreeCAD 1.0 may give a mapped name in front ("<mapped>.Edge4"): the index counts
        name = str(name).split(".")[-1]
        m = _EDGE.match(name)
        if m is None:
            what = "external geometry" if str(name).startswith("ExternalEdge") else name
            raise ValueError("select edges of sketch '%s' for a trace (got %s)"
                             % (sketch.Label, what))
        n = int(m.group(1))
        if edit_mode:
            i = n - 1
            if not 0 <= i < len(geo):
                raise ValueError("sketch '%s' has no %s in edit mode (it has Edge1..Edge%d)"
                                 % (sketch.Label, name, len(geo)))
            if not _is_edge_geometry(geo[i]):
                raise ValueError("%s of sketch '%s' is a %s, not an edge"
                                 % (name, sketch.Label, type(geo[i]).__name__))
            if sketch.getConstruction(i):
                raise ValueError("%s of sketch '%s' is construction geometry, which is not "
                                 "printed: pick a normal edge (or toggle construction off)"
                                 % (name, sketch.Label))
        else:
            if by_shape is None:
                by_shape = {v: k for k, v in shape_edge_numbers(sketch).items()}
            count = len(sketch.Shape.Edges)
            if not 1 <= n <= count:
                raise ValueError("sketch '%s' has no %s (its shape has Edge1..Edge%d)"
                                 % (sketch.Label, name, count))
            if n not in by_shape:
                raise ValueError("%s of sketch '%s' matches none of its geometry: recompute "
                                 "the sketch and pick again" % (name, sketch.Label))
            i = by_shape[n]
        if i not in out:
            out.append(i)
    return out
