"""Calibration residual map (Mesh::FeaturePython, ResidualMap proxy): one small octahedron per
measured node, coloured by its residual (blue 0 -> red max_mm), made by show_residuals.

The colour bar in the 3D view (gui/result_bars) reads its range, MaxResidual (mm). Its mesh and
colours are set once: nothing to compute, so a recompute leaves the display (and
its per-face colour binding) alone. In the GUI the restore hook gives a reopened map its view
provider and binds its colours again.
"""

import numpy as np

from ImoldWorkbench.app import fcmesh, restore_hooks
from ImoldWorkbench.app.freecad_env import ensure_freecad
from ImoldWorkbench.objects import object_types
from ImoldWorkbench.objects.proxy_base import ProxyBase

FreeCAD = ensure_freecad()


class ResidualMap(ProxyBase):
    """Proxy of a residual map (see the module docstring)."""

    TYPE = object_types.RESIDUAL_MAP

    def execute(self, obj):
        return None

    def onDocumentRestored(self, obj):
        restore_hooks.restored(obj)


def is_residual_map(obj):
    return object_types.is_of_type(obj, object_types.RESIDUAL_MAP)


def show_residuals(doc, result, name="CalibrationResiduals", size=None):
    """Residual map in the document: one mesh (Mesh::FeaturePython, ResidualMap proxy) per mold
    with a small octahedron at each measured node, coloured by its residual (blue 0 -> red
    max_mm); the colours come back when the saved document is reopened in the GUI. size:
    marker radius (mm; default a third of the median node spacing). Returns the list of
    created objects."""
    objs = []
    by_mold = {}
    for n in result.nodes:
        by_mold.setdefault(n["mold"], []).append(n)
    for mold, nodes in by_mold.items():
        P = np.array([n["measured"] for n in nodes], dtype=float)
        r = np.array([n["residual_mm"] for n in nodes], dtype=float)
        if size is None:
            from scipy.spatial import cKDTree
            d, _ = cKDTree(P).query(P, k=2)
            s = max(float(np.median(d[:, 1])) / 3.0, 1e-3)
        else:
            s = float(size)
        octa = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]],
                        dtype=float) * s
        tri = np.array([[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4],
                        [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]])
        V = (P[:, None, :] + octa[None]).reshape(-1, 3)
        F = (tri[None] + 6 * np.arange(len(P))[:, None, None]).reshape(-1, 3)
        obj = doc.addObject("Mesh::FeaturePython", name)
        ResidualMap(obj)
        if FreeCAD.GuiUp:
            from ImoldWorkbench.viewproviders.view_residual_map import ensure_view
            ensure_view(obj)
        obj.Label = f"{name} {mold}"
        obj.Mesh = fcmesh.mesh_from_arrays(V, F)
        fcmesh.set_face_colors(obj, np.repeat(fcmesh.colormap(r, 0.0, result.max_mm), 8, axis=0))
        if "MaxResidual" not in obj.PropertiesList:
            obj.addProperty("App::PropertyLength", "MaxResidual", "Residuals",
                            "Residual shown red (mm; blue is 0): the colour bar's range")
            obj.setEditorMode("MaxResidual", 1)
        obj.MaxResidual = float(result.max_mm)
        # nothing left to compute (a recompute would only rebuild the display)
        obj.purgeTouched()
        objs.append(obj)
    return objs
