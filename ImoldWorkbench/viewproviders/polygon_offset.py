"""Draw lines over result meshes: a Coin polygon offset in a mesh view pushes its faces slightly
back in depth (display only, not saved), so traces, sketches and markers lying on it show."""

OFFSET_NODE = "iMoldPolygonOffset"


def push_back(obj, node_name, factor, units):
    """Insert a named Coin SoPolygonOffset (factor, units) at the top of obj's view, once."""
    vobj = getattr(obj, "ViewObject", None)
    if vobj is None:
        return
    try:
        from pivy import coin
        root = vobj.RootNode
        for k in range(root.getNumChildren()):
            if root.getChild(k).getName() == node_name:
                return
        node = coin.SoPolygonOffset()
        node.setName(node_name)
        node.factor.setValue(float(factor))
        node.units.setValue(float(units))
        root.insertChild(node, 0)
    except Exception:   # display only
        pass


def draw_lines_over(mesh_obj):
    """Push a result mesh's faces slightly back in depth (factor 1, units 2), so traces,
    sketches and hot spots lying exactly on it are drawn over it instead of flickering
    half-hidden (display only: added once; not saved)."""
    push_back(mesh_obj, OFFSET_NODE, 1.0, 2.0)
