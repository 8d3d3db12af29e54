"""The colour scale of a forming setup's result meshes: a colour bar fixed on the screen of the
3D view (gui/color_bar.py, like FEM's), no longer document objects.

update_legend is the setup's hook after a recompute has written its meshes and colours: in the
GUI it hands over to the setup's view provider (results_updated: its colour field, which
results are shown, the bar). Files from before 0.3 carry the old legend objects (a Mesh::Feature
strip and App::Annotation labels linked from Legend / LegendLabels): they are hidden here and
deleted when the document is opened in the GUI (remove_legacy_legend, from the restore hook),
never during a recompute (FreeCAD must not lose objects while it recomputes).
"""


def legacy_legend_objects(obj):
    """The old legend objects linked from obj (a FormingSetup or a safe-zone overlay)."""
    out = []
    if "Legend" in obj.PropertiesList and obj.Legend is not None:
        out.append(obj.Legend)
    if "LegendLabels" in obj.PropertiesList:
        out += [o for o in obj.LegendLabels if o is not None]
    return out


def hide_legacy_legend(obj):
    """Hide obj's old legend objects (kept until remove_legacy_legend)."""
    for o in legacy_legend_objects(obj):
        if getattr(o, "Visibility", False):
            o.Visibility = False
            o.purgeTouched()


def remove_legacy_legend(obj):
    """Delete obj's old legend objects and clear its links to them; returns how many went."""
    objs = legacy_legend_objects(obj)
    if not objs:
        return 0
    doc = obj.Document
    names = [o.Name for o in objs]
    if "Legend" in obj.PropertiesList:
        obj.Legend = None
    if "LegendLabels" in obj.PropertiesList:
        obj.LegendLabels = []
    for n in names:
        if doc.getObject(n) is not None:
            doc.removeObject(n)
    obj.purgeTouched()        # display links only: nothing to recompute
    return len(names)


def update_legend(setup, placement, bounds, lo, hi, title="areal stretch (part / sheet)"):
    """After the setup's recompute (placement: its substrate's; bounds (umin, umax, vmin,
    vmax) and lo..hi its colour range, mm and ratio): hide old legend objects and, in the GUI,
    let the setup's view provider show the results and their colour bar."""
    import FreeCAD
    hide_legacy_legend(setup)
    if not FreeCAD.GuiUp:
        return None
    vobj = getattr(setup, "ViewObject", None)
    proxy = getattr(vobj, "Proxy", None) if vobj is not None else None
    hook = getattr(proxy, "results_updated", None)
    if hook is not None:
        hook(setup)
    return None
