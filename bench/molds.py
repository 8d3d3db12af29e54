#!/usr/bin/env python3
"""Realistic vacuum-forming benchmark molds, built with cadquery (OCCT 7.9 via OCP); lengths mm.

Every mold is one solid standing on a flat base face in the plane z = 0 (outward normal -Z),
drawn along +Z, with drafted walls and fillets of 0.5-5 mm, so the sheet reaches every face from
above. The shapes are product-like (what a user would bring, not spheres):

  controller  handheld game-controller shell: drafted outline with two grips, a crowned top,
              grip bulges, a D-pad cross and four button recesses; fillets 1-5 mm
  car_panel   car interior trim panel: drafted slab, a display recess with drafted walls,
              stiffening ribs and a vent slot; fillets 0.5-3 mm
  band        wearable band segment: stadium outline with a steep (1 deg draft) wall, a crowned
              top and a sensor pad; fillets 0.5-3 mm
  boss_box    enclosure lid with a 4 x 6 grid of small drafted bosses and embossed text
              ("iMOLD", when cadquery finds a font offline; otherwise without it); fillets 0.5-2 mm
  lip_dome    speaker housing: drafted block carrying a large spherical dome whose sphere runs
              2 mm past its equator: a thin overhanging lip, i.e. a small undercut region
              (about 3 % of the area) on one large face. The only mold here with an undercut.

cadquery's OCP must not share a process carelessly with FreeCAD's OCC (see ENVIRONMENT.md):
molds are handed over as STEP files. Run with the venv's python:

    .venv/bin/python bench/molds.py [--out bench/out/molds] [names ...]

writes <name>.step for each mold and prints its face count and surface types.
"""

import argparse
import math
import os
import sys

import cadquery as cq

HERE = os.path.dirname(os.path.abspath(__file__))
DEFAULT_OUT = os.path.join(HERE, "out", "molds")

# Molds that must have an undercut (a straight +Z draw cannot reach part of a face).
UNDERCUT_MOLDS = ("lip_dome",)


def _top_edges(shape, z, tol=1e-3):
    """Edges of ``shape`` lying at height z (mm): used to pick fillet edges by geometry."""
    return [e for e in shape.Edges()
            if abs(e.BoundingBox().zmin - z) < tol and abs(e.BoundingBox().zmax - z) < tol]


def _fillet(shape, edges, radius):
    """Fillet ``edges`` of ``shape`` (a cq.Shape) with ``radius`` mm; returns the new shape."""
    if not edges:
        raise ValueError("no edges to fillet")
    return shape.fillet(radius, edges)


def controller():
    """Game-controller shell, about 152 x 81 x 30 mm, 3 deg draft, fillets 1-5 mm."""
    # Outline (top view): a body with two grips hanging down; mirrored about x = 0.
    half = [(0, 30), (38, 30), (62, 20), (74, -8), (76, -34), (62, -52), (46, -48), (32, -18),
            (0, -16)]
    pts = half[:-1] + [(-x, y) for (x, y) in reversed(half[1:])][:-1]
    h = 24.0
    body = (cq.Workplane("XY").sketch().polygon(pts + [pts[0]]).vertices().fillet(9)
            .finalize().extrude(h, taper=3))
    solid = body.val()
    solid = _fillet(solid, _top_edges(solid, h), 5.0)
    # Grip bulges: half ellipsoids (11 x 9 x 6 mm, a non-uniformly scaled sphere, so B-spline
    # faces as in real CAD) standing on the top, blended into it with a 2 mm fillet.
    for x in (-57.0, 57.0):
        bulge = cq.Solid.makeSphere(1.0, angleDegrees1=-90, angleDegrees2=90).transformGeometry(
            cq.Matrix([[11, 0, 0, x], [0, 9, 0, -30], [0, 0, 6, h], [0, 0, 0, 1]]))
        solid = solid.fuse(bulge).clean()
    feet = [e for e in _top_edges(solid, h) if abs(abs(e.Center().x) - 57) < 1]
    solid = _fillet(solid, feet, 2.0)
    # Button recesses (four, 2 mm deep) and a D-pad cross (1.5 mm deep), both drafted 8 deg.
    cut = cq.Workplane("XY")
    for (x, y) in ((44, 12), (54, 2), (44, -8), (34, 2)):
        cut = cut.union(cq.Workplane("XY").workplane(offset=h - 2.0).center(x, y)
                        .circle(4.0).extrude(6, taper=-8))
    for (w, l) in ((20, 6.5), (6.5, 20)):
        cut = cut.union(cq.Workplane("XY").workplane(offset=h - 1.5).center(-44, 2)
                        .rect(w, l).extrude(6, taper=-8))
    solid = solid.cut(cut.val())
    # Round the recess floors (1 mm): their edges lie 1.5 or 2 mm below the top.
    floors = _top_edges(solid, h - 2.0) + _top_edges(solid, h - 1.5)
    return _fillet(solid, floors, 1.0)


def car_panel():
    """Car interior trim panel, about 300 x 140 x 28 mm: display recess, ribs, vent slot."""
    h = 28.0
    panel = (cq.Workplane("XY").sketch().rect(300, 140).vertices().fillet(18).finalize()
             .extrude(h, taper=4))
    solid = panel.val()
    solid = _fillet(solid, _top_edges(solid, h), 3.0)
    # Display recess: 150 x 80, 6 mm deep, 5 deg draft, rounded corners; floor rounded 1.5 mm.
    recess = (cq.Workplane("XY").workplane(offset=h - 6).center(-50, 5)
              .sketch().rect(150, 80).vertices().fillet(8).finalize()
              .extrude(20, taper=-5))
    # Vent slot on the right, 3 mm deep.
    vent = (cq.Workplane("XY").workplane(offset=h - 3).center(95, 20)
            .slot2D(70, 14, 90).extrude(20, taper=-5))
    solid = solid.cut(recess.val()).cut(vent.val())
    solid = _fillet(solid, _top_edges(solid, h - 6) + _top_edges(solid, h - 3), 1.5)
    # Recess rim rounded 1 mm (its edges lie on the top plane, inside the outer fillet).
    rim = [e for e in _top_edges(solid, h)
           if e.BoundingBox().xmin > -130 and e.BoundingBox().xmax < 30
           and abs(e.BoundingBox().ymin) < 50 and abs(e.BoundingBox().ymax) < 50]
    solid = _fillet(solid, rim, 1.0)
    # Stiffening ribs on the recess floor: 2 mm wide, 2.5 mm high, drafted, tops rounded 0.5.
    for y in (-20.0, 5.0, 30.0):
        rib = (cq.Workplane("XY").workplane(offset=h - 6.5).center(-50, y)
               .rect(120, 2.0).extrude(3.0, taper=6))
        solid = solid.fuse(rib.val()).clean()
    return _fillet(solid, _top_edges(solid, h - 3.5), 0.5)


def band():
    """Wearable band segment, about 180 x 38 x 14 mm: 1 deg steep wall, crowned top, sensor pad."""
    body = cq.Workplane("XY").slot2D(180, 38, 0).extrude(16, taper=1)
    # Crowned across its width (R60 cylinder along X, top at z = 14, 3 mm lower at the sides),
    # unioned with the slab below z = 10 so the steep wall stays whole.
    crown = (cq.Workplane("YZ").circle(60).extrude(120, both=True)
             .translate((0, 0, 14 - 60)))
    body = body.intersect(crown.union(cq.Workplane("XY").box(400, 400, 10, centered=(True, True, False))))
    body = body.faces(">Z").edges().fillet(3.0)
    pad = (cq.Workplane("XY").workplane(offset=10).center(0, 0)
           .sketch().rect(30, 22).vertices().fillet(6).finalize().extrude(5.5, taper=10))
    solid = body.union(pad).val()
    # Two strap-pin recesses near the ends (2 mm deep, drafted 8 deg).
    for x in (-70.0, 70.0):
        slot = (cq.Workplane("XY").workplane(offset=12.0).center(x, 0)
                .slot2D(20, 6, 90).extrude(8, taper=-8))
        solid = solid.cut(slot.val())
    # Round the pad's top edge (its top is the highest flat face) and its foot on the band.
    zmax = solid.BoundingBox().zmax
    top = [e for e in solid.Edges()
           if abs(e.BoundingBox().zmax - zmax) < 1e-3 and abs(e.BoundingBox().zmin - zmax) < 1e-3]
    return _fillet(solid, top, 1.0)


def boss_box(text=True):
    """Enclosure lid 130 x 90 x 18 mm with 24 drafted bosses and embossed text; fillets 0.5-2 mm."""
    lid = (cq.Workplane("XY").sketch().rect(130, 90).vertices().fillet(10).finalize()
           .extrude(18, taper=3))
    lid = lid.faces(">Z").edges().fillet(2.0)
    bosses = cq.Workplane("XY")
    for i in range(6):
        for j in range(4):
            x, y = -40 + 16 * i, -8 + 12 * j
            bosses = bosses.union(cq.Workplane("XY").workplane(offset=17.5).center(x, y)
                                  .circle(3.0).extrude(4.5, taper=4))
    solid = lid.union(bosses).val()
    tops = [e for e in solid.Edges()
            if abs(e.BoundingBox().zmax - 22.0) < 1e-3 and abs(e.BoundingBox().zmin - 22.0) < 1e-3]
    solid = _fillet(solid, tops, 0.5)
    if text:
        try:
            label = (cq.Workplane("XY").workplane(offset=17.5).center(0, -30)
                     .text("iMOLD", 11, 1.5, kind="bold", halign="center", valign="center"))
            solid = cq.Workplane("XY").add(solid).union(label).val()
        except Exception as exc:  # no font offline: the mold is still valid without the text
            print(f"boss_box: text skipped ({exc})", file=sys.stderr)
    return solid


def lip_dome(radius=40.0, lip=2.0):
    """Speaker housing: 110 x 110 x 12 drafted block with an R40 dome whose sphere continues
    ``lip`` mm below its equator (centre at z = 12 + lip): the band between the cut and the
    equator faces down, an overhanging lip of about 2 pi R lip mm^2 on the dome's one face.
    Four corner screw recesses and a ring of six grille dimples add the usual small features."""
    h = 12.0
    block = (cq.Workplane("XY").sketch().rect(110, 110).vertices().fillet(12).finalize()
             .extrude(h, taper=5))
    solid = block.val()
    solid = _fillet(solid, _top_edges(solid, h), 2.0)
    zc = h + lip
    ball = cq.Workplane("XY").sphere(radius).translate((0, 0, zc))
    keep = cq.Workplane("XY").box(300, 300, 200, centered=(True, True, False)).translate((0, 0, h))
    solid = solid.fuse(ball.intersect(keep).val()).clean()
    cut = cq.Workplane("XY")
    for (x, y) in ((-44, -44), (44, -44), (44, 44), (-44, 44)):
        cut = cut.union(cq.Workplane("XY").workplane(offset=h - 2.0).center(x, y)
                        .circle(3.5).extrude(5, taper=-10))
    # Grille dimples: drafted pockets 2 mm deep into the dome, on a ring of radius 18.
    top = zc + radius
    for k in range(6):
        a = math.radians(60 * k)
        x, y = 18 * math.cos(a), 18 * math.sin(a)
        z = zc + math.sqrt(radius ** 2 - 18 ** 2) - 2.0
        cut = cut.union(cq.Workplane("XY").workplane(offset=z).center(x, y)
                        .circle(3.0).extrude(top - z + 5, taper=-10))
    solid = solid.cut(cut.val())
    return _fillet(solid, _top_edges(solid, h - 2.0), 0.8)


MOLDS = {"controller": controller, "car_panel": car_panel, "band": band, "boss_box": boss_box,
         "lip_dome": lip_dome}


def as_shape(obj):
    """The cq.Shape of a Workplane or Shape."""
    return obj.val() if isinstance(obj, cq.Workplane) else obj


def write_step(name, folder=DEFAULT_OUT):
    """Build mold ``name`` and write <folder>/<name>.step; returns (path, cq.Shape)."""
    shape = as_shape(MOLDS[name]())
    os.makedirs(folder, exist_ok=True)
    path = os.path.join(folder, name + ".step")
    cq.exporters.export(shape, path)
    return path, shape


def describe(shape):
    """Face count, surface-type histogram, bounding box (mm) and validity of a cq.Shape."""
    kinds = {}
    for f in shape.Faces():
        kinds[f.geomType()] = kinds.get(f.geomType(), 0) + 1
    bb = shape.BoundingBox()
    return {"faces": len(shape.Faces()), "solids": len(shape.Solids()), "valid": shape.isValid(),
            "types": kinds, "bbox": (round(bb.xlen, 2), round(bb.ylen, 2), round(bb.zlen, 2)),
            "zmin": round(bb.zmin, 6)}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("names", nargs="*", default=list(MOLDS))
    ap.add_argument("--out", default=DEFAULT_OUT)
    args = ap.parse_args(argv)
    for name in args.names:
        path, shape = write_step(name, args.out)
        print(name, describe(shape), path)


if __name__ == "__main__":
    main()
