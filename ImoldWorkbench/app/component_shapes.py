"""Geometry of a component on the sheet and on the formed part, its placement limits and its
adhesive dots (no document objects are created here).

Units are mm and degrees. Sheet coordinates are the substrate's (u, v); a footprint placed at
(x, y, rotation) is a Solver.footprint.PlacedFootprint (polygons (k,2) in sheet mm).

* Limits: ``limit_defaults(material)`` = Solver.placement.PlacementLimits' defaults, overridden by
  the FreeCAD preferences (``User parameter:BaseApp/Preferences/Mod/iMold``, float keys
  ComponentMaxStrain, ComponentArealMin, ComponentArealMax, ComponentFlatness (mm),
  ComponentMaxTilt (deg), ComponentMinPadDistance (mm), ComponentSharpEdgeAngle (deg),
  ComponentHazardStrain), then by the material record's optional ``placement_limits`` dict (keys
  max_strain, areal_min, areal_max, flatness_mm, max_tilt_deg, min_pad_distance_mm,
  sharp_edge_deg, hazard_strain). They are read when a component is created; its properties
  hold them from then on. (app/materials keeps only the fields it knows, so today no material
  carries placement_limits; the hook reads them once a material record does.)
* Adhesive: one conductive dot per pad at its centre, of area ConductiveDotFraction x the pad's
  area; structural dots under the body: default one (none for parts without a body standing up:
  body height 0 such as touch pads, and FFC tails, where the tail is the sheet), of default
  diameter half the body's shorter side (rounded to 0.01 mm); several dots are spaced evenly
  along the body's longer side. Dots are rows (x, y, diameter) in sheet mm.
* The formed part (``formed_shape``): a Part compound whose children are, in this order, one
  shell per pad (the pad polygon densified, triangulated on the sheet and every vertex mapped
  with the forming map, so the vertices lie on the formed surface), the body (the body outline
  extruded by the body height along the local normal, standing on the best-fit plane of the
  formed surface under the courtyard; absent when the height is 0) and a pin-1 mark (a disc on
  the body's top, or on that plane when there is no body; absent when the footprint has none).
* The sheet drawing (``sheet_shape``): pad faces, body and courtyard outlines, pin-1 circle and
  the adhesive dots as circles, all in sheet coordinates (z = 0) for the SubstrateMesh's
  Placement.
"""

import math
import weakref

import numpy as np

from ImoldWorkbench.app.freecad_env import ensure_freecad
from ImoldWorkbench.Solver.footprint import pad_area, to_sheet
from ImoldWorkbench.Solver.placement import (PlacementLimits, map_data, plane_fit,
                                             polygon_samples)

FreeCAD = ensure_freecad()

PREFERENCES = "User parameter:BaseApp/Preferences/Mod/iMold"
_D = PlacementLimits()
# (property, FreeCAD type, material / PlacementLimits-style key, preference key, default, tip)
LIMITS = [
    ("MaxStrain", "App::PropertyFloat", "max_strain", "ComponentMaxStrain", _D.max_strain,
     "Largest principal strain of the sheet under the courtyard (0.02 = 2 %)"),
    ("ArealMin", "App::PropertyFloat", "areal_min", "ComponentArealMin", _D.areal_range[0],
     "Smallest allowed areal stretch under the courtyard (<= 1)"),
    ("ArealMax", "App::PropertyFloat", "areal_max", "ComponentArealMax", _D.areal_range[1],
     "Largest allowed areal stretch under the courtyard (>= 1)"),
    ("Flatness", "App::PropertyLength", "flatness_mm", "ComponentFlatness", _D.flatness_mm,
     "Largest deviation of the formed surface from its best-fit plane over the courtyard"),
    ("MaxTilt", "App::PropertyAngle", "max_tilt_deg", "ComponentMaxTilt", _D.max_tilt_deg,
     "Largest angle of the local normal from the draw direction"),
    ("MinPadDistance", "App::PropertyLength", "min_pad_distance_mm", "ComponentMinPadDistance",
     _D.min_pad_distance_mm, "Smallest sheet distance of every pad from a sharp mold edge or a "
     "high-strain zone"),
    ("SharpEdgeAngle", "App::PropertyAngle", "sharp_edge_deg", "ComponentSharpEdgeAngle",
     _D.sharp_edge_deg, "A mesh edge whose faces meet at more than this angle is a sharp edge"),
    ("HazardStrain", "App::PropertyFloat", "hazard_strain", "ComponentHazardStrain",
     _D.hazard_strain, "A triangle stretched more than this (l1 - 1) is a high-strain zone"),
]
LIMIT_NAMES = [row[0] for row in LIMITS]


def _number(value, where):
    if isinstance(value, bool):
        raise ValueError("%s must be a number, got %r" % (where, value))
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError("%s must be a number, got %r" % (where, value)) from None
    if not math.isfinite(v):
        raise ValueError("%s must be finite, got %r" % (where, value))
    return v


# Printed electrodes (touch pads and sliders: silver ink, nothing rigid on them) follow the sheet
# like a trace does, so the rigid-part rules do not apply: the ink's strain rule (35 %, the
# trace limit) bounds the principal strain and the same 1.35 bounds the area both ways (1/1.35
# compressed, 1.35^2 equibiaxial); flatness and tilt are free (an electrode may sit on a dome
# or a wall); a sharp mold edge still must not cut through a pad (1 mm), and only triangles
# beyond the ink limit count as high-strain zones. Keys: the property names.
PRINTED_LIMITS = {"MaxStrain": 0.35, "ArealMin": 1 / 1.35, "ArealMax": 1.35 ** 2,
                  "Flatness": 1.0e3, "MaxTilt": 90.0, "MinPadDistance": 1.0,
                  "SharpEdgeAngle": 30.0, "HazardStrain": 0.35}


def is_printed_electrode(fp):
    """True for a touch electrode / slider: pads only, body height 0, no FFC tail (a tail
    plugs into a connector and must stay flat and unstretched like a rigid part)."""
    family = (fp.parameters or {}).get("family", "")
    return fp.body_height == 0 and family != "FFC"


def limit_defaults(material=None, fp=None):
    """{limit property: value}: PlacementLimits' defaults (PRINTED_LIMITS for a printed
    electrode ``fp``), then the preferences (rigid parts only), then the material record's
    optional ``placement_limits`` (see the module docstring)."""
    params = FreeCAD.ParamGet(PREFERENCES)
    if fp is not None and is_printed_electrode(fp):
        return dict(PRINTED_LIMITS)
    out = {prop: float(params.GetFloat(pref, default))
           for prop, _t, _key, pref, default, _tip in LIMITS}
    extra = (material or {}).get("placement_limits") if isinstance(material, dict) else None
    if extra:
        if not isinstance(extra, dict):
            raise ValueError("material %r: placement_limits must be an object"
                             % material.get("name"))
        for prop, _t, key, _pref, _default, _tip in LIMITS:
            if key in extra:
                out[prop] = _number(extra[key], "material %r placement_limits.%s"
                                    % (material.get("name"), key))
    return out


def limits_from_values(values):
    """PlacementLimits from {limit property: value}; ValueError naming a bad limit."""
    v = {k: _number(values[k], k) for k in LIMIT_NAMES}
    return PlacementLimits(max_strain=v["MaxStrain"], areal_range=(v["ArealMin"], v["ArealMax"]),
                           flatness_mm=v["Flatness"], max_tilt_deg=v["MaxTilt"],
                           min_pad_distance_mm=v["MinPadDistance"],
                           sharp_edge_deg=v["SharpEdgeAngle"], hazard_strain=v["HazardStrain"])


# ------------------------------------------------------------------------------ adhesive dots

def has_body(fp):
    """False for parts with nothing standing on the sheet (touch electrodes: body height 0) and
    for FFC tails (the tail is the sheet itself): they get no structural dot."""
    family = (fp.parameters or {}).get("family")
    return not (fp.body_height == 0 or family == "FFC")


def default_conductive_dot_fraction(fp):
    """0.5 of each pad's area for a mounted part; 0 (no dot) for printed electrodes and FFC
    tails, whose pads are the printed silver itself with nothing glued onto them."""
    return 0.5 if has_body(fp) else 0.0


def default_structural_dots(fp):
    return 1 if has_body(fp) else 0


def default_structural_dot_diameter(fp):
    """Half the body's shorter side (mm, rounded to 0.01 mm): clear of the pads of two-terminal
    chips, whose pads sit at the ends of the longer side."""
    ext = np.ptp(np.asarray(fp.body, dtype=float), axis=0)
    return round(0.5 * float(ext.min()), 2)


def default_body_height(fp):
    return float(fp.body_height or 0.0)


def conductive_dots(fp, placed, fraction):
    """(n_pads, 3) rows (x, y, diameter) mm: one dot per pad at its centre, area fraction x the
    pad's area; none for fraction 0 (nothing glued on the pads)."""
    if fraction <= 0:
        return np.zeros((0, 3))
    rows = [(p.center[0], p.center[1], math.sqrt(4.0 * fraction * pad_area(src) / math.pi))
            for p, src in zip(placed.pads, fp.pads)]
    return np.array(rows, dtype=float).reshape(-1, 3)


def structural_dots(fp, x, y, rotation, count, diameter):
    """(count, 3) rows (x, y, diameter) mm: dots spaced evenly along the body's longer side,
    centred on the body's bounding box."""
    body = np.asarray(fp.body, dtype=float)
    lo, hi = body.min(axis=0), body.max(axis=0)
    centre, ext = 0.5 * (lo + hi), hi - lo
    axis = 0 if ext[0] >= ext[1] else 1
    local = np.repeat(centre[None], count, axis=0)
    local[:, axis] += ((np.arange(count) + 0.5) / max(count, 1) - 0.5) * ext[axis]
    pts = to_sheet(local, x, y, rotation) if count else np.zeros((0, 2))
    return np.column_stack([pts, np.full(len(pts), float(diameter))])


# ------------------------------------------------------------------------------ the formed part

_UP = weakref.WeakKeyDictionary()


def _up_sign(fmap):
    """+1 when the map's face normals point to the draw side (away from the mold), else -1: the
    d-component of the surface's vector area is its projected area, positive when outward."""
    s = _UP.get(fmap)
    if s is None:
        d = np.asarray(fmap.draw_direction, dtype=float)
        mesh = fmap.mesh
        s = 1.0 if float(((mesh.normals * mesh.areas[:, None]).sum(axis=0)) @ d) >= 0 else -1.0
        _UP[fmap] = s
    return s


def local_frame(fmap, placed):
    """The formed surface under the courtyard: dict origin (3,) (the component centre's image
    projected onto the best-fit plane), normal (3,) (unit, away from the mold), e1, e2 (3,) (the
    sheet's x and y directions there, in the plane, orthonormal; the map's handedness kept)."""
    fp = placed.footprint
    ext = np.ptp(np.asarray(fp.courtyard, dtype=float), axis=0)
    step = float(min(map_data(fmap)["edge"] / 4.0, ext.min() / 8.0))
    grid, _outline = polygon_samples(placed.courtyard, step)
    if len(grid) < 3:
        grid = np.vstack([grid, placed.courtyard])
    face, bary = fmap.locate_2d(grid)
    ok = face >= 0
    grid, face, bary = grid[ok], face[ok], bary[ok]
    p3 = np.einsum("kj,kjd->kd", bary, fmap.vertices[fmap.faces[face]])
    centroid, normal = plane_fit(p3)
    oriented = _up_sign(fmap) * fmap.mesh.normals[face].sum(axis=0)
    if float(normal @ oriented) < 0:
        normal = -normal
    # The sheet's (u, v) directions on the part: least squares Jacobian of uv -> 3D.
    c2 = grid.mean(axis=0)
    jac = np.linalg.lstsq(np.column_stack([grid - c2, np.ones(len(grid))]), p3,
                          rcond=None)[0][:2].T                        # (3,2)
    e1 = jac[:, 0] - (jac[:, 0] @ normal) * normal
    e1 /= np.linalg.norm(e1)
    e2 = jac[:, 1] - (jac[:, 1] @ normal) * normal - (jac[:, 1] @ e1) * e1
    e2 /= np.linalg.norm(e2)
    centre3 = fmap.to_3d(np.array([placed.x, placed.y]))
    origin = centre3 - ((centre3 - centroid) @ normal) * normal
    return {"origin": origin, "normal": normal, "e1": e1, "e2": e2}


def pad_triangles(poly, spacing):
    """Triangulation of a convex pad polygon (k,2): (points (n,2), triangles (t,3)); the
    outline is split every <= spacing and a grid of that spacing fills the inside."""
    from scipy.spatial import Delaunay
    from ImoldWorkbench.Solver.placement import points_in_polygon
    poly = np.asarray(poly, dtype=float)
    grid, outline = polygon_samples(poly, spacing)
    pts = np.vstack([outline, grid]) if len(grid) else outline
    tri = Delaunay(pts).simplices
    # Pad shapes are convex, so the hull is the pad; the centroid test drops slivers along
    # a slightly non-convex chord polygon all the same.
    keep = points_in_polygon(pts[tri].mean(axis=1), poly)
    return pts, tri[keep]


def _vec(p):
    return FreeCAD.Vector(float(p[0]), float(p[1]), float(p[2]))


def _mesh_shell(points3, tris):
    import Part
    shape = Part.Shape()
    shape.makeShapeFromMesh(([_vec(p) for p in points3], [tuple(int(i) for i in t)
                                                           for t in tris]), 1e-6)
    return shape


def _disc(centre, normal, radius):
    import Part
    circle = Part.makeCircle(float(radius), _vec(centre), _vec(normal))
    return Part.Face(Part.Wire(circle))


def formed_shape(fmap, placed, frame, body_height):
    """The component on the formed part (Part compound, see the module docstring)."""
    import Part
    fp = placed.footprint
    # a quarter of the mesh edge bounds the chord error over curved parts of the surface; a
    # narrow pad still gets points across it
    spacing = float(min(map_data(fmap)["edge"] / 4.0,
                        min(min(p.size) for p in fp.pads) / 2.0))
    children = []
    for pad in placed.pads:
        pts, tris = pad_triangles(pad.outline, spacing)
        p3 = fmap.to_3d(pts)
        if not np.all(np.isfinite(p3)):
            raise ValueError("pad %s of %s leaves the sheet" % (pad.number, fp.name))
        children.append(_mesh_shell(p3, tris))
    o, n, e1, e2 = frame["origin"], frame["normal"], frame["e1"], frame["e2"]
    c2 = np.array([placed.x, placed.y])

    def on_plane(sheet_pts, lift=0.0):
        d = np.asarray(sheet_pts, dtype=float) - c2
        return o + d[:, :1] * e1 + d[:, 1:2] * e2 + lift * n

    if body_height > 0:
        ring = [_vec(p) for p in on_plane(placed.body)]
        base = Part.Face(Part.makePolygon(ring + ring[:1]))
        children.append(base.extrude(_vec(n * body_height)))
    if placed.pin1 is not None:
        ext = np.ptp(np.asarray(fp.body, dtype=float), axis=0)
        r = max(0.1 * float(ext.min()), 0.05)
        centre = on_plane(np.asarray(placed.pin1, dtype=float)[None], body_height + 0.01)[0]
        children.append(_disc(centre, n, r))
    return Part.Compound(children)


def sheet_shape(placed, conductive, structural):
    """The component drawn on the flat sheet (Part compound, z = 0, sheet mm): pad faces, body
    and courtyard outlines, pin-1 circle, adhesive dot circles."""
    import Part
    V = FreeCAD.Vector

    def ring(poly):
        pts = [V(float(a), float(b), 0.0) for a, b in np.asarray(poly, dtype=float)]
        return Part.makePolygon(pts + pts[:1])

    z = V(0, 0, 1)
    parts = [Part.Face(ring(p.outline)) for p in placed.pads]
    parts += [ring(placed.body), ring(placed.courtyard)]
    if placed.pin1 is not None:
        ext = np.ptp(np.asarray(placed.footprint.body, dtype=float), axis=0)
        parts.append(Part.makeCircle(max(0.1 * float(ext.min()), 0.05),
                                     V(float(placed.pin1[0]), float(placed.pin1[1]), 0), z))
    for x, y, d in np.vstack([conductive, structural]):
        if d > 0:
            parts.append(Part.makeCircle(0.5 * float(d), V(float(x), float(y), 0), z))
    return Part.Compound(parts)
