"""A Trace's sketch edges: the ``Edges`` property in sketch edit-mode numbers, following the
sketch when its geometry is renumbered, and reading files that stored 0-based indices.

``Edges`` holds 1-based numbers as Sketcher's edit mode shows them (5 = Edge5 = the sketch's
``Geometry[4]``, construction geometry counted; see app.sketch_edge_names). Scripts pass
make_trace 0-based geometry indices, as Sketcher's Python API numbers geometry, or the
edit-mode names ("Edge5"). Files written before proxy state version 2 (iMold 0.1.0 and 0.2
up to this change) stored 0-based indices: they are shifted by one when the file is opened,
with one line in the report view, so an old trace keeps its edges.
"""

from ImoldWorkbench.app.freecad_env import ensure_freecad

FreeCAD = ensure_freecad()

ONE_BASED_SINCE = 2          # proxy state version from which Edges is 1-based
EDGES_TOOLTIP = ("Sketch edges of the trace, numbered as in sketch edit mode: 5 = Sketcher's "
                 "Edge5 = the sketch's 5th geometry element, construction geometry counted "
                 "(outside edit mode the 3D view skips construction geometry, so the same edge "
                 "can show a lower EdgeN there); chained in order of connection; empty = all "
                 "non-construction edges")


def geometry_list(edges):
    """0-based geometry indices from make_trace's ``edges``: None, or a list of 0-based indices
    (int) and/or edit-mode names ("Edge5" = index 4). ValueError names a bad entry."""
    if edges is None:
        return None
    out = []
    for e in edges:
        if isinstance(e, str):
            name = e.strip()
            if not (name.startswith("Edge") and name[4:].isdigit() and int(name[4:]) >= 1):
                raise ValueError("trace edge %r: give a geometry index (0-based int) or a sketch "
                                 "edit-mode name such as 'Edge5'" % (e,))
            out.append(int(name[4:]) - 1)
        elif isinstance(e, bool) or int(e) != e:
            raise ValueError("trace edge %r is not a geometry index" % (e,))
        else:
            out.append(int(e))
    return out


def property_indices(obj):
    """The trace's Edges property as 0-based geometry indices ([] = all edges); ValueError when
    an entry is not an edit-mode edge number (>= 1)."""
    nums = list(getattr(obj, "Edges", []) or [])
    bad = [n for n in nums if n < 1]
    if bad:
        raise ValueError("trace '%s': Edges lists %d, but edges are numbered from 1 as in sketch "
                         "edit mode (Edge1 = the first geometry element)" % (obj.Label, bad[0]))
    return [n - 1 for n in nums]


def set_property_indices(obj, indices):
    """Write 0-based geometry indices to the Edges property (as edit-mode numbers)."""
    obj.Edges = [int(i) + 1 for i in indices]


def edge_tags(obj):
    """Sketcher geometry tags of the trace's edges now, or None (no sketch, all edges, or an
    entry outside the sketch)."""
    sk = getattr(obj, "Sketch", None)
    try:
        idx = property_indices(obj)
    except ValueError:
        return None
    if sk is None or not idx:
        return None
    geo = sk.Geometry
    if all(0 <= i < len(geo) for i in idx):
        return [geo[i].Tag for i in idx]
    return None


def follow_renumbering(obj, tags):
    """0-based indices of the geometry with these tags now (the sketch may have renumbered it);
    ValueError naming the problem when some of them were deleted."""
    where = {g.Tag: i for i, g in enumerate(obj.Sketch.Geometry)}
    gone = [k for k, t in enumerate(tags) if t not in where]
    if gone:
        raise ValueError("trace '%s': %d of its %d sketch edges were deleted from sketch '%s'; "
                         "pick its edges again (the trace's Edges property) or delete the trace"
                         % (obj.Label, len(gone), len(tags), obj.Sketch.Label))
    return [where[t] for t in tags]


def saved_version(state):
    """The proxy state version a file stored (1 when it says none)."""
    if isinstance(state, dict):
        try:
            return int(state.get("version", 1))
        except (TypeError, ValueError):
            return 1
    return 1


def migrate_edges(obj, version):
    """Shift a file's 0-based Edges to edit-mode numbers (version < ONE_BASED_SINCE); True when
    something changed. The tooltip is brought up to date either way."""
    if hasattr(obj, "setDocumentationOfProperty"):
        try:
            obj.setDocumentationOfProperty("Edges", EDGES_TOOLTIP)
        except Exception:  # documentation only
            pass
    if version >= ONE_BASED_SINCE or not list(obj.Edges):
        return False
    old = list(obj.Edges)
    obj.Edges = [i + 1 for i in old]
    FreeCAD.Console.PrintLog("iMold: trace '%s' from an older file: Edges %s (0-based) are now "
                             "%s, the edges' numbers in sketch edit mode\n"
                             % (obj.Label, old, list(obj.Edges)))
    return True
