"""PrintLayer on a real design (the ridge of test_nets_routing at a coarse mesh): its areas
equal print_geometry's for the same inputs, layers hide and show, strain annotations of a
failing trace and component carry value and limit, and a fresh freecadcmd process reopens the
saved file with the same objects, layers, annotations and statuses.
"""

import json
import os

import pytest

from conftest import REPO, TESTS, run_freecadcmd

OUT = os.path.join(TESTS, "out", "test_print_layer")


@pytest.fixture(scope="module")
def design(freecad):
    import Part
    import ImoldWorkbench.api as imold
    from ImoldWorkbench.objects import component
    os.makedirs(OUT, exist_ok=True)
    doc = freecad.newDocument("print_layer")
    mold = doc.addObject("Part::Feature", "Ridge")
    mold.Shape = Part.makeBox(4, 40, 20, freecad.Vector(-2, -20, 0))
    setup = imold.make_forming_setup(doc, mold, sheet_width=160, sheet_height=140, mesh_size=4)
    doc.recompute()
    r1 = imold.make_component(setup, "R_0603_1608Metric", (-20, 0), reference="R1")
    d1 = imold.make_component(setup, "LED_0603_1608Metric", (20, 0), reference="D1")
    bad = imold.make_component(setup, "R_0603_1608Metric", (2.5, 10), reference="R9")
    doc.recompute()
    imold.make_net(setup, "/LED", pins=["R1.2", "D1.1"])
    straight = imold.make_trace_2d(setup, [component.pins(r1)["R1.2"],
                                           component.pins(d1)["D1.1"]], width=0.5,
                                   name="Straight", StartPin="R1.2", EndPin="D1.1")
    pl = imold.make_print_layer(setup)
    doc.recompute()
    path = os.path.join(OUT, "print_layer.FCStd")
    doc.saveAs(path)
    yield doc, setup, pl, straight, bad, path
    freecad.closeDocument(doc.Name)


def test_conductor_area_equals_print_geometry(design):
    from ImoldWorkbench.app import print_geometry as pg
    from ImoldWorkbench.objects import component
    from ImoldWorkbench.objects.trace import sheet_polyline
    doc, setup, pl, straight, bad, _ = design
    pts, _closed = sheet_polyline(straight)
    pads = [{"name": p, "polygon": component.pin_polygon(c, p)}
            for c in component.components_of(setup) for p in component.pins(c)]
    u0, u1, v0, v1 = setup.SheetFrame
    ref = pg.build_print_layers(traces=[{"name": "t", "points": pts, "width": 0.5}], pads=pads,
                                outline=[(u0, v0), (u1, v0), (u1, v1), (u0, v1)])
    assert pl.ConductorArea == pytest.approx(ref.area("conductor"), rel=1e-9)
    assert pl.ConductorArea > 0.5 * straight.Length2D.Value
    from ImoldWorkbench.objects.print_layer import layer_object
    cond = layer_object(pl, "conductor")
    assert cond.Shape.Area == pytest.approx(ref.area("conductor"), rel=1e-6)
    # placed on the displayed substrate
    assert (cond.Shape.Placement.Base - setup.SubstrateMesh.Placement.Base).Length < 1e-9
    assert len(pl.Fiducials) == 4 and pl.Status in ("OK", "WARN")


def test_layers_hide_and_show(design):
    from ImoldWorkbench.objects.print_layer import layer_object, set_layer_visible
    _doc, _s, pl, *_ = design
    names = [c.ImoldLayer for c in pl.LayerObjects]
    assert names == ["conductor", "dielectric", "bridges", "conductive_adhesive",
                     "structural_adhesive", "outline", "fiducials"]
    set_layer_visible(pl, "dielectric", False)
    assert not layer_object(pl, "dielectric").Visibility
    assert layer_object(pl, "conductor").Visibility
    set_layer_visible(pl, "dielectric", True)
    assert layer_object(pl, "dielectric").Visibility


def test_annotations_carry_value_and_limit(design):
    _doc, setup, pl, straight, bad, _ = design
    assert straight.Status == "FAIL" and bad.Status == "FAIL"
    texts = {a.Label: list(a.LabelText) for a in pl.Annotations}
    t3 = texts["Strain 3D: Straight 1"]
    assert "%.1f %%" % (100 * straight.MaxLocalStrain) in t3[1] and "limit 35.0 %" in t3[1]
    assert "Strain sheet: Straight 1" in texts
    c3 = [v for k, v in texts.items() if k.startswith("Strain 3D: R9")][0]
    assert "limit" in c3[1]
    a = [a for a in pl.Annotations if a.Label == "Strain 3D: Straight 1"][0]
    assert (a.Position - straight.HotSpots[0]).Length < 1e-9
    assert all(a in pl.AnnotationGroup.Group for a in pl.Annotations)


def test_reopen_in_fresh_freecadcmd(design, tmp_path):
    _doc, _s, pl, straight, bad, path = design
    script = tmp_path / "reopen.py"
    out = tmp_path / "reopen.json"
    script.write_text(
        "import sys, json\nsys.path.insert(0, %r)\nimport FreeCAD\n"
        "doc = FreeCAD.openDocument(%r)\npl = doc.getObject(%r)\n"
        "res = {'type': pl.Proxy.Type, 'layers': [c.ImoldLayer for c in pl.LayerObjects],\n"
        " 'area': pl.ConductorArea, 'notes': [list(a.LabelText) for a in pl.Annotations],\n"
        " 'trace': doc.getObject(%r).Status, 'comp': doc.getObject(%r).Status,\n"
        " 'status': pl.Status, 'cond_area': pl.LayerObjects[0].Shape.Area}\n"
        "open(%r, 'w').write(json.dumps(res))\n"
        % (REPO, path, pl.Name, straight.Name, bad.Name, str(out)))
    r = run_freecadcmd([str(script)])
    assert out.exists(), r.stdout + r.stderr
    res = json.loads(out.read_text())
    assert res["type"] == "Imold::PrintLayer"
    assert res["layers"] == [c.ImoldLayer for c in pl.LayerObjects]
    assert res["area"] == pytest.approx(pl.ConductorArea, rel=1e-12)
    assert res["cond_area"] == pytest.approx(pl.ConductorArea, rel=1e-6)
    assert res["notes"] == [list(a.LabelText) for a in pl.Annotations]
    assert (res["trace"], res["comp"], res["status"]) == ("FAIL", "FAIL", pl.Status)
