"""GUI probe for tests/gui/test_gui_result_colours_face_on.py: a solved forming setup's
SubstrateMesh seen face-on (top view, the sheet as a user looks at it), rendered; records the
pixel at the image centre, the stored per-face colour of the facet under it, and the material.
"""

import os
import sys

sys.path.insert(0, os.path.join(os.environ["IMOLD_REPO"], "tools"))
sys.path.insert(0, os.path.join(os.environ["IMOLD_REPO"], "tests"))
import fcgui_inside  # noqa: E402

import FreeCAD  # noqa: E402
import FreeCADGui  # noqa: E402

OUT = os.environ["IMOLD_GUI_OUT"]
SIZE = 400


def material(vobj):
    prop = "ShapeAppearance" if "ShapeAppearance" in vobj.PropertiesList else "ShapeMaterial"
    m = getattr(vobj, prop)
    m = m[0] if isinstance(m, (list, tuple)) else m
    return {"prop": prop, "specular": list(m.SpecularColor[:3]), "shininess": float(m.Shininess)}


def body(r):
    import numpy as np
    import ImoldWorkbench.api as imold
    from ImoldWorkbench.app import fcmesh
    from fc_molds import add_mold, hemisphere
    r["version"] = list(FreeCAD.Version()[:2])
    doc = FreeCAD.newDocument("FaceOn")
    s = imold.make_forming_setup(doc, add_mold(doc, hemisphere(30.0)), mesh_size=3.0)
    doc.recompute()
    r["state"] = list(s.State)
    sub = s.SubstrateMesh
    for o in doc.Objects:
        o.ViewObject.Visibility = o is sub
    view = FreeCADGui.ActiveDocument.ActiveView
    view.viewTop()
    view.fitAll()
    fcgui_inside.pump(0.5)
    path = os.path.join(OUT, "result_colours_face_on.png")
    view.saveImage(path, SIZE, SIZE, "White")
    from PySide import QtGui
    img = QtGui.QImage(path)
    c = QtGui.QColor(img.pixel(SIZE // 2, SIZE // 2))
    r["centre_rgb"] = [c.red(), c.green(), c.blue()]
    # the facet whose centroid is nearest the sheet's centre (fitAll centres the view on it);
    # the map is smooth there (the areal stretch peaks under the dome's top)
    V, F = fcmesh.arrays_from_feature(sub)
    cen = V[F].mean(axis=1)
    mid = 0.5 * (V[:, :2].min(axis=0) + V[:, :2].max(axis=0))     # raw points: no Placement
    near = np.argsort(np.hypot(*(cen[:, :2] - mid).T))[:6]
    cols = fcmesh.face_colors(sub)
    r["facet_rgb"] = [[255.0 * x for x in cols[i]] for i in near]
    r["material"] = material(sub.ViewObject)
    r["ok"] = True


fcgui_inside.start(body)
