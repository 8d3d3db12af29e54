"""GUI probe for tests/fc1/test_fc1_matte.py: a flat green mesh (diffuse (0, 0.6, 0)) seen
face-on in a top view, rendered with FreeCAD's default material, then after
app.matte_material.make_matte; records the centre pixel of each render and the material."""

import os
import sys

sys.path.insert(0, os.path.join(os.environ["IMOLD_REPO"], "tools"))
import fcgui_inside  # noqa: E402

import FreeCAD  # noqa: E402
import FreeCADGui  # noqa: E402
import Mesh  # noqa: E402

OUT = os.environ["IMOLD_GUI_OUT"]


def centre_rgb(view, name):
    from PySide import QtGui
    path = os.path.join(OUT, name + ".png")
    view.saveImage(path, 300, 300, "White")
    img = QtGui.QImage(path)
    c = QtGui.QColor(img.pixel(150, 150))
    return [c.red(), c.green(), c.blue()]


def material(vobj):
    prop = "ShapeAppearance" if "ShapeAppearance" in vobj.PropertiesList else "ShapeMaterial"
    m = getattr(vobj, prop)
    m = m[0] if isinstance(m, (list, tuple)) else m
    return {"prop": prop, "specular": list(m.SpecularColor[:3]), "ambient": list(m.AmbientColor[:3]),
            "shininess": float(m.Shininess)}


def body(r):
    sys.path.insert(0, os.environ["IMOLD_REPO"])
    from ImoldWorkbench.app.matte_material import make_matte
    r["version"] = list(FreeCAD.Version()[:2])
    doc = FreeCAD.newDocument("Matte")
    V = FreeCAD.Vector
    m = doc.addObject("Mesh::Feature", "Flat")
    m.Mesh = Mesh.Mesh([V(0, 0, 0), V(100, 0, 0), V(100, 100, 0),
                        V(0, 0, 0), V(100, 100, 0), V(0, 100, 0)])
    doc.recompute()
    vo = m.ViewObject
    vo.ShapeColor = (0.0, 0.6, 0.0)
    view = FreeCADGui.ActiveDocument.ActiveView
    view.viewTop()
    view.fitAll()
    fcgui_inside.pump(0.5)
    r["default_material"] = material(vo)
    r["before"] = centre_rgb(view, "matte_before")
    r["changed"] = make_matte(vo)
    r["changed_again"] = make_matte(vo)
    fcgui_inside.pump(0.3)
    r["matte_material"] = material(vo)
    r["shape_color"] = list(vo.ShapeColor[:3])
    r["after"] = centre_rgb(view, "matte_after")
    r["none"] = make_matte(None)
    r["ok"] = True


fcgui_inside.start(body)
