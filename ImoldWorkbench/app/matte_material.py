"""Matte view materials for iMold's colour-mapped result meshes, so that a colour reads as its
value on every FreeCAD version.

FreeCAD 1.0's default view material has a specular colour of 0.53 and a shininess of 0.9 (0.20.2:
0 and 0.2). Under the headlight a flat mesh seen face-on (the sheet in a top view) is then washed
out nearly to white: a face of diffuse colour (0, 0.6, 0) renders as RGB (153, 255, 153) instead
of (10, 163, 10). make_matte gives a view object 0.20.2's material: no specular highlight, ambient
0.2. Per-face and per-vertex colour lists (Coloring) keep working: they replace the diffuse colour
only. GUI only (ViewObject); nothing happens without one.
"""

SPECULAR = (0.0, 0.0, 0.0)
AMBIENT = (0.2, 0.2, 0.2)
SHININESS = 0.2


def _close(a, b):
    return all(abs(float(x) - float(y)) < 1e-6 for x, y in zip(a, b))


def _is_matte(mat):
    return (_close(mat.SpecularColor[:3], SPECULAR) and _close(mat.AmbientColor[:3], AMBIENT)
            and abs(float(mat.Shininess) - SHININESS) < 1e-6)


def make_matte(vobj):
    """Give vobj a material without specular highlight: ShapeAppearance (FreeCAD >= 1.0, a list
    of App.Material, one per face group) or ShapeMaterial (0.20). True if anything changed."""
    if vobj is None:
        return False
    props = vobj.PropertiesList
    for prop in ("ShapeAppearance", "ShapeMaterial"):
        if prop not in props:
            continue
        value = getattr(vobj, prop)
        many = isinstance(value, (list, tuple))
        mats = list(value) if many else [value]
        if not mats or all(_is_matte(m) for m in mats):
            return False
        for m in mats:
            m.SpecularColor = SPECULAR
            m.AmbientColor = AMBIENT
            m.Shininess = SHININESS
        # the property holds copies: write them back
        setattr(vobj, prop, tuple(mats) if many else mats[0])
        return True
    return False
