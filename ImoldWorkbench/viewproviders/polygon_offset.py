"""Draw lines over result meshes: a Coin polygon offset in a mesh view pushes its faces slightly
back in depth (display only, not saved), so traces, sketches and markers lying on it show."""

OFFSET_NODE = "iMoldPolygonOffset"


def draw_lines_over(mesh_obj):
    """Push a result mesh's faces slightly back in depth, so traces, sketches and hot spots
    lying exactly on it are drawn over it instead of flickering half-hidden (display only: a
    Coin SoPolygonOffset in its view, added once; not saved)."""
    vobj = getattr(mesh_obj, "ViewObject", None)
    if vobj is None:
        return
    try:
        from pivy import coin
        root = vobj.RootNode
        for k in range(root.getNumChildren()):
            if root.getChild(k).getName() == OFFSET_NODE:
                return
        node = coin.SoPolygonOffset()
        node.setName(OFFSET_NODE)
        node.factor.setValue(1.0)
        node.units.setValue(2.0)
        root.insertChild(node, 0)
    except Exception:   # display only
        pass
