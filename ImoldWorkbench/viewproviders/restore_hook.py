"""The one place that prepares reopened documents for the GUI (registered by InitGui.py).

When FreeCAD has restored an iMold object (its proxy calls app.restore_hooks.restored), the
object gets its view provider if it has none (a file saved by freecadcmd or a script carries no
GuiDocument.xml, so no view providers), its colours are bound again (mesh views do not re-read colour lists on restore), and in a file saved
without the GUI, which FreeCAD opens with these objects hidden, the results are shown. The mold
stays hidden: it coincides with FormedMesh (z-fighting). The legend objects of older files are
deleted once the document is open (the colour bar is drawn in the view) and the bars shown.
"""

import os
import zipfile

from ImoldWorkbench.app import fcmesh, restore_hooks
from ImoldWorkbench.objects import object_types

_GUI_DOCUMENT = {}   # (path, size, mtime) -> bool: asked once per opened file, not per object


def has_gui_document(doc):
    """True when doc's file holds GuiDocument.xml (saved from the GUI); True when unknown, so
    that a user's visibility is left alone."""
    try:
        st = os.stat(doc.FileName)
        key = (doc.FileName, st.st_size, st.st_mtime_ns)
        if key not in _GUI_DOCUMENT:
            with zipfile.ZipFile(doc.FileName) as z:
                _GUI_DOCUMENT[key] = "GuiDocument.xml" in z.namelist()
        return _GUI_DOCUMENT[key]
    except Exception:
        return True


def _show(objs):
    for o in objs:
        if o is not None and getattr(o, "ViewObject", None) is not None:
            o.ViewObject.Visibility = True


def _prepare_setup(obj, show):
    from ImoldWorkbench.viewproviders.view_forming_setup import (ViewProviderFormingSetup,
                                                                 draw_lines_over)
    results = [obj.FormedMesh, obj.SubstrateMesh]
    if show:
        _show(results)
    vobj = obj.ViewObject
    # (a view object without a Python proxy reports Proxy as None or as an int, by version)
    if vobj is not None and not isinstance(getattr(vobj, "Proxy", None), ViewProviderFormingSetup):
        ViewProviderFormingSetup(vobj)
    vobj.Proxy._colors().assume_saved(obj)     # the saved colours match the saved view
    for child in results:
        if child is not None and fcmesh.COLOR_PROPERTY in child.PropertiesList:
            fcmesh.refresh_coloring(child)
    for child in (obj.FormedMesh, obj.SubstrateMesh):
        draw_lines_over(child)
    _tidy_and_show_bars(obj)


def _tidy_and_show_bars(obj):
    """Once the document is open: delete the legend objects of files from before the screen
    colour bar, and show the bars."""
    from ImoldWorkbench.app.legend import hide_legacy_legend, legacy_legend_objects
    from ImoldWorkbench.gui import result_bars
    result_bars.install_observer()
    if legacy_legend_objects(obj):
        hide_legacy_legend(obj)
        _again_after_restore(obj, _remove_legacy)
    result_bars.schedule(obj.Document)


def _remove_legacy(obj):
    from ImoldWorkbench.app.legend import remove_legacy_legend
    n = remove_legacy_legend(obj)
    if n:
        import FreeCAD
        FreeCAD.Console.PrintMessage("iMold: %s: the %d legend objects of an older version were "
                                     "removed (the colour bar is now drawn in the 3D view)\n"
                                     % (obj.Label, n))


def _prepare_trace(obj, show):
    from ImoldWorkbench.viewproviders.view_trace import apply_colors, ensure_view
    ensure_view(obj)
    _again_after_restore(obj, apply_colors)
    if show:
        _show([obj, getattr(obj, "HotSpotMarkers", None)])
    from ImoldWorkbench.gui import result_bars
    result_bars.schedule(obj.Document)


def _prepare_component(obj, show):
    from ImoldWorkbench.viewproviders.view_component import apply_colors, ensure_view
    ensure_view(obj)
    _again_after_restore(obj, apply_colors)
    if show:
        _show([obj, getattr(obj, "SubstrateView", None)])


def _prepare_residual_map(obj, show):
    from ImoldWorkbench.viewproviders.view_residual_map import ensure_view
    ensure_view(obj)
    fcmesh.refresh_coloring(obj)
    _again_after_restore(obj, fcmesh.refresh_coloring)
    from ImoldWorkbench.gui import result_bars
    result_bars.install_observer()
    result_bars.schedule(obj.Document)


def _prepare_net(obj, show):
    from ImoldWorkbench.viewproviders.view_net import apply_style, ensure_view
    ensure_view(obj)
    _again_after_restore(obj, apply_style)
    if show:
        _show([obj])


def _prepare_safe_zone_overlay(obj, show):
    from ImoldWorkbench.viewproviders.view_safe_zone_overlay import apply_view, ensure_view
    ensure_view(obj)
    _again_after_restore(obj, apply_view)
    if show:
        _show([obj])
    _tidy_and_show_bars(obj)


def _prepare_print_layer(obj, show):
    from ImoldWorkbench.viewproviders.view_print_layer import apply_styles, ensure_view
    ensure_view(obj)
    _again_after_restore(obj, apply_styles)


def _prepare_calibration_mold(obj, show):
    from ImoldWorkbench.viewproviders.view_calibration_mold import ensure_view
    ensure_view(obj)
    if show:
        _show([obj])


_PENDING = []   # deferred calls, kept referenced until they ran (Qt drops unreferenced ones)


def _again_after_restore(obj, fn):
    """Run fn(obj) once more when the event loop runs again: FreeCAD rebuilds a restored view
    (mesh colour binding, line colours) after onDocumentRestored, dropping what was set."""
    from PySide import QtCore
    import FreeCAD
    doc_name, name = obj.Document.Name, obj.Name

    def run():
        _PENDING.remove(run)
        doc = FreeCAD.listDocuments().get(doc_name)
        o = doc.getObject(name) if doc is not None else None
        if o is not None:
            try:
                fn(o)
            except Exception as exc:  # display only
                FreeCAD.Console.PrintWarning("iMold: view of %s: %s\n" % (o.Label, exc))
    _PENDING.append(run)
    QtCore.QTimer.singleShot(0, run)


_PREPARE = {object_types.FORMING_SETUP: _prepare_setup, object_types.TRACE: _prepare_trace,
            object_types.RESIDUAL_MAP: _prepare_residual_map, object_types.NET: _prepare_net,
            object_types.SAFE_ZONE_OVERLAY: _prepare_safe_zone_overlay,
            object_types.COMPONENT: _prepare_component,
            object_types.PRINT_LAYER: _prepare_print_layer,
            object_types.CALIBRATION_MOLD: _prepare_calibration_mold}


def prepare_object(obj):
    """Attach the view provider, colours and (file saved headless) visibility of one restored
    iMold object; other objects are left alone."""
    prepare = _PREPARE.get(object_types.type_of(obj))
    if prepare is not None and getattr(obj, "ViewObject", None) is not None:
        prepare(obj, not has_gui_document(obj.Document))


def install():
    """Register prepare_object with app.restore_hooks once per session (idempotent)."""
    restore_hooks.register(prepare_object)
