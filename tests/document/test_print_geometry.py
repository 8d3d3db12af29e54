"""The print layers' geometry (app/print_geometry.py) against analytic answers: the conductor's
area is the sum of hand-derived trace, join, cap, crossing and pad areas (within 0.5 %), every
centre line lies inside it, a crossing of two nets gets the documented dielectric patch, a closed
loop gives a hole with an island in it, arcs stay within 0.005 mm of the true circle; bad input
fails naming the item; an empty design prints the outline and the fiducials with a warning.

``sample_design()`` (tests/print_designs.py, shared with test_exporters.py) returns the data and
the analytic areas.
The last test runs the geometry and the exporters in FreeCAD's own interpreter (/usr/bin/python3:
Debian's own shapely, ezdxf, reportlab; on Debian 12 1.8, 0.18, 3.6) and compares with this
interpreter's results.
"""

import json
import math

import numpy as np
import pytest
from shapely.geometry import LineString, Point

from ImoldWorkbench.app import print_geometry as pg

from print_designs import OUTLINE, build, sample_design


@pytest.fixture(scope="module")
def design():
    return sample_design()


@pytest.fixture(scope="module")
def layers(design):
    return build(design)


def test_conductor_area_and_centre_lines(design, layers):
    # the first pass leaves out the bridge V inside the crossing's patch (0.8 wide, from
    # y = -21.1 to -18.9), less what H covers there anyway (1.2 x 0.8)
    area = layers.area("conductor")
    assert area == pytest.approx(design["conductor_area"] - (2.2 * 0.8 - 1.2 * 0.8), rel=0.005)
    geom = layers.geometry("conductor")
    assert geom.is_valid
    both = geom.union(layers.geometry("bridges"))
    for t in design["traces"]:
        assert both.covers(LineString(t["points"])), t["name"]
    assert both.area == pytest.approx(design["conductor_area"], rel=0.005)
    # the polygons: L, K, H, the two halves of V, P+pad, loop (with its hole), the island pad
    assert len(layers["conductor"]) == 8
    assert sum(len(h) for _e, h in layers["conductor"]) == 1
    for name, part in design["areas"].items():        # each piece on its own, too
        if name == "O":
            continue
        single = pg.build_print_layers(
            traces=[t for t in design["traces"] if t["name"] in name],
            pads=[p for p in design["pads"] if name == "P" and p["name"] == "U1.1"],
            outline=OUTLINE)
        printed = single.geometry("conductor")
        if single["bridges"]:                         # HV: both passes together
            printed = printed.union(single.geometry("bridges"))
        assert printed.area == pytest.approx(part, rel=0.005), name


def test_rings_orientation_and_area_helpers(layers):
    for exterior, holes in layers["conductor"]:
        assert pg.ring_area(exterior) > 0
        assert all(pg.ring_area(h) < 0 for h in holes)
        assert not np.array_equal(exterior[0], exterior[-1])        # open rings
    assert layers.area("conductor") == pytest.approx(layers.geometry("conductor").area,
                                                     rel=1e-12)
    assert layers.bounds("conductor") == pytest.approx(layers.geometry("conductor").bounds,
                                                       abs=1e-12)
    s = layers.summary()
    assert json.loads(json.dumps(s)) == s
    assert s["outline"]["area_mm2"] == pytest.approx(30000.0)
    assert s["conductor"]["holes"] == 1


def test_island_inside_the_loop(layers):
    geom = layers.geometry("conductor")
    assert geom.contains(Point(50, -40))             # the island pad
    assert not geom.contains(Point(45, -45))         # the hole
    assert geom.contains(Point(40, -40))             # the loop itself


def test_crossover_patch(design, layers):
    assert layers.crossings == [{"traces": ["H", "V"], "nets": ["A", "B"],
                                 "point": [-50.0, -20.0], "bridge": "V"}]
    assert len(layers["dielectric"]) == 1
    assert layers.area("dielectric") == pytest.approx(design["dielectric_area"], rel=0.005)
    m = pg.CROSSOVER_MARGIN
    assert layers.bounds("dielectric") == pytest.approx(
        (-50 - 0.4 - m, -20 - 0.6 - m, -50 + 0.4 + m, -20 + 0.6 + m), abs=1e-9)
    # same net crossing: no patch; margin 0: the bare overlap
    same = [dict(t, net="A") for t in design["traces"] if t["name"] in "HV"]
    assert pg.build_print_layers(traces=same, outline=OUTLINE)["dielectric"] == []
    bare = pg.build_print_layers(traces=[t for t in design["traces"] if t["name"] in "HV"],
                                 outline=OUTLINE, crossover_margin=0)
    assert bare.area("dielectric") == pytest.approx(1.2 * 0.8, rel=1e-9)


def test_bridge_over_the_crossing_is_the_second_pass(design, layers):
    """The narrower trace V bridges H: its piece over the patch, 0.5 mm onto its own copper
    past the patch's edge, is the bridges layer; in the first pass H and V never meet."""
    m, o = pg.CROSSOVER_MARGIN, pg.BRIDGE_OVERLAP
    assert len(layers["bridges"]) == 1
    assert layers.bounds("bridges") == pytest.approx(
        (-50.4, -20 - 0.6 - m - o, -49.6, -20 + 0.6 + m + o), abs=1e-9)
    assert layers.area("bridges") == pytest.approx(0.8 * 2 * (0.6 + m + o), rel=1e-9)
    first = layers.geometry("conductor")
    h = next(g for g in first.geoms if g.covers(Point(-70, -20)))
    v_parts = [g for g in first.geoms if g.covers(Point(-50, -40)) or g.covers(Point(-50, 0))]
    assert len(v_parts) == 2 and h not in v_parts
    for v in v_parts:
        assert h.distance(v) == pytest.approx(m)                 # the patch's reach
        assert v.intersection(layers.geometry("bridges")).area == pytest.approx(0.8 * o)
    assert layers.geometry("dielectric").covers(h.intersection(layers.geometry("bridges")))
    # of equal widths the later trace is the bridge; a wider later one lets the earlier bridge
    h0, v0 = (dict(t) for t in design["traces"] if t["name"] in "HV")
    for w, bridge in ((1.2, "V"), (1.5, "H")):
        got = pg.build_print_layers(traces=[h0, dict(v0, width=w)], outline=OUTLINE)
        assert got.crossings[0]["bridge"] == bridge


def test_adhesive_dots_and_fiducials(design, layers):
    assert [d["id"] for d in layers.conductive_dots] == ["CA1", "CA2"]
    assert [d["id"] for d in layers.structural_dots] == ["SA1"]
    assert len(layers["conductive_adhesive"]) == 2
    assert layers.area("structural_adhesive") == pytest.approx(math.pi * 1.5 ** 2, rel=0.005)
    assert layers.fiducials.tolist() == [[-95, -70], [95, -70], [95, 70], [-95, 70]]
    assert len(layers["fiducials"]) == 4
    n = pg.quad_segments(0.5)        # each disc: the inscribed 4n-gon of radius 0.5
    assert layers.area("fiducials") == pytest.approx(4 * 2 * n * 0.25 * math.sin(math.pi / (2 * n)),
                                                     rel=1e-9)
    assert layers.warnings == []
    # something in a fiducial's clear zone is named; a fiducial off the sheet too
    t = {"name": "X", "net": "Z", "points": [(90, 70), (96, 70)], "width": 0.3}
    w = pg.build_print_layers(traces=[t], outline=OUTLINE,
                              fiducials=[(95, 70), (150, 0)]).warnings
    assert any("conductor layer enters the 3 mm clear zone of the fiducial at (95.000, "
               "70.000)" in x for x in w), w
    assert any("(150.000, 0.000) is not inside the sheet outline" in x for x in w), w


@pytest.mark.parametrize("radius", [0.05, 0.25, 0.5, 1.0, 3.0, 10.0, 50.0])
def test_arc_error_below_tolerance(radius):
    n = pg.quad_segments(radius)
    disc = Point(0, 0).buffer(radius, n)
    pts = np.asarray(disc.exterior.coords)
    mids = 0.5 * (pts[1:] + pts[:-1])
    deviation = radius - np.hypot(mids[:, 0], mids[:, 1]).min()
    assert 0 <= deviation < pg.ARC_TOLERANCE
    assert np.allclose(np.hypot(pts[:, 0], pts[:, 1]), radius, atol=1e-12)
    if n > 2:              # and not finer than needed
        theta = math.pi / (2 * (n - 1))
        assert radius * (1 - math.cos(theta / 2)) >= pg.ARC_TOLERANCE


def test_short_is_warned(design):
    a = {"name": "S1", "net": "A", "points": [(0, 0), (10, 0)], "width": 1.0}
    b = {"name": "S2", "net": "B", "points": [(0, 0.8), (10, 0.8)], "width": 1.0}
    w = pg.build_print_layers(traces=[a, b], outline=OUTLINE).warnings
    assert w == ["traces 'S1' (net A) and 'S2' (net B) touch without crossing: a short"]
    c = dict(b, points=[(2, 0), (8, 0)], name="S3")
    w = pg.build_print_layers(traces=[a, c], outline=OUTLINE).warnings
    assert "run on top of each other" in w[0]


def test_empty_design_prints_outline_and_marks_only():
    empty = pg.build_print_layers(outline=OUTLINE)
    assert empty.is_empty()
    assert empty.warnings == ["the design has no traces, pads or adhesive dots: only the sheet "
                              "outline and the fiducials are printed"]
    assert [len(empty[n]) for n in pg.LAYER_NAMES] == [0, 0, 0, 0, 0, 1, 4]
    assert empty.bounds() == (-100.0, -75.0, 100.0, 75.0)


def _trace(**kw):
    t = {"name": "T9", "net": "A", "points": [(0, 0), (10, 0)], "width": 0.5}
    t.update(kw)
    return t


@pytest.mark.parametrize("kwargs,message", [
    ({"traces": [_trace(points=[(0, 0), (float("nan"), 1)])]},
     "trace 'T9': non-finite coordinate at point 1"),
    ({"traces": [_trace(points=[(0, 0), (float("inf"), 1)])]}, "non-finite"),
    ({"traces": [_trace(points=[(1, 1), (1, 1)])]}, "trace 'T9' is degenerate"),
    ({"traces": [_trace(points=[(1, 1)])]}, "trace 'T9' is degenerate"),
    ({"traces": [_trace(points=[1, 2, 3])]}, "expected a (k, 2) array"),
    ({"traces": [_trace(points=[("a", 1), (2, 3)])]}, "coordinates are not numbers"),
    ({"traces": [_trace(width=0)]}, "trace 'T9' width must be a positive"),
    ({"traces": [_trace(width=float("nan"))]}, "trace 'T9' width must be a positive"),
    ({"pads": [{"name": "U3.2", "polygon": [(0, 0), (1, 1), (1, 0), (0, 1)]}]},
     "pad 'U3.2' is not a simple polygon (Self-intersection"),
    ({"pads": [{"name": "U3.2", "polygon": [(0, 0), (1, 1), (2, 2)]}]},
     "pad 'U3.2' is not a simple polygon"),
    ({"pads": [{"name": "U3.2", "polygon": [(0, 0), (1, 0)]}]}, "pad 'U3.2' is degenerate"),
    ({"conductive_dots": [{"ref": "U4", "pad": "2", "x": 0, "y": 0, "diameter": -1}]},
     "conductive dot 1 (U4.2) diameter must be a positive"),
    ({"structural_dots": [{"ref": "U4", "x": None, "y": 0, "diameter": 1}]},
     "structural dot 1 (U4): non-finite"),
    ({"outline": [(0, 0), (10, 0), (20, 0)]}, "the sheet outline is not a simple polygon"),
    ({"outline": None}, "the sheet outline is missing"),
    ({"crossover_margin": -1}, "crossover margin must be"),
    ({"fiducial_clear_diameter": 0.5}, "fiducial clear diameter (0.5 mm) must exceed"),
])
def test_bad_input_names_the_problem(kwargs, message):
    args = {"outline": OUTLINE}
    args.update(kwargs)
    with pytest.raises(ValueError) as err:
        pg.build_print_layers(**args)
    assert message in str(err.value)


FREECAD_SCRIPT = r"""
import json, os, sys
sys.path.insert(0, os.path.expanduser("~/.local/share/FreeCAD/AdditionalPythonPackages"))
from ImoldWorkbench.app.freecad_env import ensure_freecad
ensure_freecad()
import ezdxf, reportlab, shapely
sys.path.insert(0, os.path.join(sys.argv[2], "tests"))
from print_designs import sample_design, build
from ImoldWorkbench.app import export_dxf, export_svg, export_placement, export_pdf, export_gerber
out = sys.argv[1]
layers = build(sample_design())
export_dxf.write_dxf(layers, os.path.join(out, "fc.dxf"))
export_svg.write_svg(layers, os.path.join(out, "fc.svg"))
export_placement.write_dispense(layers, os.path.join(out, "fc-dispense.csv"))
export_placement.write_placement([{"ref": "U1", "x": 50, "y": 20, "rotation": 90}],
                                 os.path.join(out, "fc-pos.csv"))
export_pdf.write_pdf(layers, os.path.join(out, "fc.pdf"), part="fc", date="2026-12-15")
export_gerber.write_gerbers(layers, out, "fc")
doc = ezdxf.readfile(os.path.join(out, "fc.dxf"))
print(json.dumps({"versions": [shapely.__version__, ezdxf.__version__, reportlab.Version],
                  "files": [m.__file__ for m in (shapely, ezdxf, reportlab)],
                  "summary": layers.summary(), "insunits": doc.header["$INSUNITS"],
                  "polylines": len(doc.modelspace().query("LWPOLYLINE"))}))
"""


def _debian_codename():
    try:
        with open("/etc/os-release") as fh:
            for line in fh:
                if line.startswith("VERSION_CODENAME="):
                    return line.split("=", 1)[1].strip().strip('"')
    except OSError:
        pass
    return ""


def test_geometry_and_exporters_in_freecads_interpreter(system_python, layers, tmp_path):
    import os
    from conftest import REPO
    r = system_python(FREECAD_SCRIPT, args=[str(tmp_path), REPO], timeout=120)
    assert r.returncode == 0, r.stderr[-3000:]
    res = json.loads(r.stdout.strip().splitlines()[-1])
    shp, dxf, rl = res["versions"]
    venv = os.path.realpath(os.path.join(REPO, ".venv"))
    assert not [f for f in res["files"] if os.path.realpath(f).startswith(venv)], res["files"]
    if _debian_codename() == "bookworm":         # Debian 12's own versions (Debian 13: newer)
        assert shp.startswith("1.8") and dxf.startswith("0.18") and rl.startswith("3.6"), res
    assert res["insunits"] == 4
    mine = layers.summary()
    for name, s in res["summary"].items():
        assert s["polygons"] == mine[name]["polygons"] and s["holes"] == mine[name]["holes"]
        assert s["area_mm2"] == pytest.approx(mine[name]["area_mm2"], rel=1e-9), name
        assert s["bounds"] == pytest.approx(mine[name]["bounds"], abs=1e-6), name
    assert res["polylines"] == sum(1 + len(h) for n in pg.LAYER_NAMES for _e, h in layers[n])
    names = sorted(os.listdir(tmp_path))
    assert "fc.pdf" in names and "fc-conductor.gbr" in names
    assert not [n for n in names if n.startswith(".imold-")]
