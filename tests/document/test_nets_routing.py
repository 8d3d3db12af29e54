"""Nets, strain-aware routing and KiCad netlist import on real forming setups (FreeCAD as a
library; `check` also in a fresh freecadcmd process).

The ridge mold: a steep, narrow ridge (4 x 40 x 20 mm, top edges R1) in a 160 x 140 mm clamped
sheet. Two parts on either side of it: the straight trace between them goes over the ridge and
fails the 35 % rule; the routed one goes around the ridge's end. Independent truth: the straight
trace's own strain evaluation, shapely (GEOS) for clearances and overlaps on the flat sheet, and
the netlist text written here for connectivity.
"""

import json
import os

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString, Polygon

from conftest import REPO, run_freecadcmd

RUNNER = os.path.join(REPO, "ImoldWorkbench", "imold_freecadcmd.py")
WIDTH = 0.5


def _ridge_shape():
    import FreeCAD
    import Part
    ridge = Part.makeBox(4, 40, 20, FreeCAD.Vector(-2, -20, 0))
    top = [e for e in ridge.Edges if all(abs(v.Point.z - 20) < 1e-6 for v in e.Vertexes)]
    return ridge.makeFillet(1.0, top)


@pytest.fixture(scope="module")
def ridge(freecad):
    import ImoldWorkbench.api as imold
    doc = freecad.newDocument("nets_routing")
    mold = doc.addObject("Part::Feature", "Ridge")
    mold.Shape = _ridge_shape()
    setup = imold.make_forming_setup(doc, mold, sheet_width=160, sheet_height=140, mesh_size=2)
    doc.recompute()
    assert setup.SolveStamp, setup.StatusMessage
    yield doc, setup
    freecad.closeDocument(doc.Name)


def _copper_of_others(doc, setup, trace, net):
    """shapely geometry of every copper feature on setup not on ``net`` (pads, other traces)."""
    from ImoldWorkbench.objects import component
    from ImoldWorkbench.objects.net_lookup import net_of_pin
    from ImoldWorkbench.objects.trace import is_trace, sheet_polyline
    out = []
    for c in component.components_of(setup):
        for pin in component.pins(c):
            owner = net_of_pin(doc, pin)
            if owner is None or owner != net:
                out.append((pin, Polygon(component.pin_polygon(c, pin))))
    for t in doc.Objects:
        if is_trace(t) and t is not trace and t not in net.Traces:
            pts, _ = sheet_polyline(t)
            out.append((t.Label, LineString(pts).buffer(0.5 * t.Width.Value)))
    return out


def test_route_around_the_ridge_passes_where_the_straight_trace_fails(ridge):
    import ImoldWorkbench.api as imold
    from ImoldWorkbench.objects import component
    from ImoldWorkbench.objects.trace import sheet_polyline
    doc, setup = ridge
    r1 = imold.make_component(setup, "R_0603_1608Metric", (-20, 0), reference="R1")
    d1 = imold.make_component(setup, "LED_0603_1608Metric", (20, 0), reference="D1")
    # another net's parts and trace lie just off the natural way around the ridge's +y end
    r2 = imold.make_component(setup, "R_0603_1608Metric", (-12, 26), reference="R2")
    r3 = imold.make_component(setup, "R_0603_1608Metric", (12, 26), reference="R3")
    doc.recompute()
    other = imold.make_net(setup, "/OTHER", pins=["R2.2", "R3.1"])
    blocker = imold.route(setup, "R2.2", "R3.1", width=WIDTH)
    net = imold.make_net(setup, "/LED", pins=["R1.2", "D1.1"])
    straight = imold.make_trace_2d(setup, [component.pins(r1)["R1.2"],
                                           component.pins(d1)["D1.1"]], width=WIDTH,
                                   name="Straight", StartPin="R1.2", EndPin="D1.1")
    doc.recompute()
    assert straight.Status == "FAIL" and straight.MaxLocalStrain > 0.35, straight.Reasons
    straight_len = straight.Length2D.Value
    imold.remove_trace(straight)
    routed = imold.route(setup, "R1.2", "D1.1", width=WIDTH)
    doc.recompute()
    assert routed.Status == "PASS", routed.Reasons
    assert routed.MaxLocalStrain <= 0.35
    assert routed.StartPin == "R1.2" and routed.EndPin == "D1.1" and routed in net.Traces
    assert routed.Smoothing == "FourPoint" and len(routed.Pattern2D) < 30   # editable
    assert routed.Length2D.Value <= 1.5 * straight_len
    pts, _ = sheet_polyline(routed)
    line = LineString(pts)
    for name, geom in _copper_of_others(doc, setup, routed, net):
        gap = line.distance(geom) - 0.5 * WIDTH
        assert gap >= net.Clearance.Value - 1e-6, (name, gap)
    for c in (r2, r3):          # never under another part's body
        assert line.distance(Polygon(component.courtyard(c))) >= 0.5 * WIDTH - 1e-6
    assert blocker.Status == "PASS" and other.Status == "PASS"
    assert net.Status == "PASS" and not net.Open and net.Islands == 1
    # the net's formed resistance is the routed trace's (a two-pin series path)
    assert net.Resistance3D == pytest.approx(routed.Resistance3D, rel=1e-9)
    # a moved part drags the trace end along (Centre snapping)
    last = routed.Pattern2D[-1].x
    d1.X = 22.0
    doc.recompute()
    assert routed.Pattern2D[-1].x == last                          # control points unchanged
    assert sheet_polyline(routed)[0][-1] == pytest.approx(component.pins(d1)["D1.1"])
    assert component.pins(d1)["D1.1"][0] == pytest.approx(last + 2.0)
    d1.X = 20.0
    doc.recompute()


def test_route_between_different_nets_and_bad_pins_leave_the_document_alone(ridge):
    import ImoldWorkbench.api as imold
    doc, setup = ridge
    before = sorted(o.Name for o in doc.Objects)
    with pytest.raises(ValueError, match=r"different nets: R1\.2 is in net '/LED', R2\.2 in "
                                         r"net '/OTHER'"):
        imold.route(setup, "R1.2", "R2.2")
    with pytest.raises(ValueError, match=r"unknown pin 'R1\.7' \(pins: R1\.1, R1\.2\)"):
        imold.route(setup, "R1.7", "D1.1")
    with pytest.raises(ValueError, match="already in net '/LED'"):
        imold.make_net(setup, "/X", pins=["R1.2"])
    assert sorted(o.Name for o in doc.Objects) == before
    assert not doc.HasPendingTransaction


def test_short_and_dangling_are_found_with_shapely_agreeing(ridge):
    import ImoldWorkbench.api as imold
    from ImoldWorkbench.objects import component
    from ImoldWorkbench.objects.trace import sheet_polyline
    doc, setup = ridge
    other = next(o for o in doc.Objects if getattr(o, "NetName", "") == "/OTHER")
    led = next(o for o in doc.Objects if getattr(o, "NetName", "") == "/LED")
    # a trace of /OTHER that ends in the open and passes 0.2 mm (copper gap) above R1's pad 2
    r1 = next(o for o in doc.Objects if getattr(o, "Reference", "") == "R1")
    pad = Polygon(component.pin_polygon(r1, "R1.2"))
    y = pad.bounds[3] + 0.2 + 0.5 * WIDTH
    x = pad.centroid.x
    stray = imold.make_trace_2d(setup, [(x - 3, y), (x + 3, y)], width=WIDTH, name="Stray")
    other.Traces = list(other.Traces) + [stray]
    doc.recompute()
    try:
        truth = LineString(sheet_polyline(stray)[0]).buffer(0.5 * WIDTH, 64).distance(pad)
        assert truth == pytest.approx(0.2, abs=1e-3)
        assert led.Status == "FAIL" and other.Status == "FAIL"
        assert any("Stray is 0.2 mm from R1.2" in s for s in other.Shorts), other.Shorts
        assert any("R1.2 is 0.2 mm from Stray" in s for s in led.Shorts), led.Shorts
        assert len(other.Dangling) == 2 and all("Stray" in d for d in other.Dangling)
        rep = imold.check(doc)
        assert rep["net_summary"]["fail"] == 2 and not rep["all_pass"]
    finally:
        other.Traces = [t for t in other.Traces if t != stray]
        imold.remove_trace(stray)
        doc.recompute()
    assert led.Status == "PASS" and other.Status == "PASS"


NETLIST = """(export (version "E")
  (design (source "/tmp/panel.kicad_sch") (date "2026-12-15") (tool "Eeschema 8.0.4"))
  (components
    (comp (ref "D1") (value "LED red") (footprint "LED_SMD:LED_0603_1608Metric")
      (libsource (lib "Device") (part "LED") (description "Light emitting diode"))
      (property (name "Sheetname") (value "Root")) (tstamps "1c1"))
    (comp (ref "R1") (value "330") (footprint "Resistor_SMD:R_0603_1608Metric")
      (libsource (lib "Device") (part "R") (description "Resistor")) (tstamps "1c2"))
    (comp (ref "U1") (value "SENSOR") (footprint "iMoldTest:SENSOR_3PAD")
      (libsource (lib "Sensor") (part "S") (description "three pad sensor")) (tstamps "1c3")))
  (nets
    (net (code "1") (name "/LED_A")
      (node (ref "R1") (pin "2") (pintype "passive"))
      (node (ref "D1") (pin "2") (pinfunction "A") (pintype "passive")))
    (net (code "2") (name "/SENSE")
      (node (ref "U1") (pin "1") (pintype "output"))
      (node (ref "R1") (pin "1") (pintype "passive")))
    (net (code "3") (name "GND")
      (node (ref "D1") (pin "1") (pinfunction "K") (pintype "passive"))
      (node (ref "U1") (pin "3") (pintype "power_in")))
    (net (code "4") (name "unconnected-(U1-Pad2)")
      (node (ref "U1") (pin "2") (pintype "no_connect")))))
"""

SENSOR = """(footprint "SENSOR_3PAD" (version 20240108) (generator "pcbnew")
  (layer "F.Cu")
  (fp_line (start -2.5 -1.5) (end 2.5 -1.5) (stroke (width 0.05) (type solid)) (layer "F.CrtYd"))
  (fp_line (start 2.5 -1.5) (end 2.5 1.5) (stroke (width 0.05) (type solid)) (layer "F.CrtYd"))
  (fp_line (start 2.5 1.5) (end -2.5 1.5) (stroke (width 0.05) (type solid)) (layer "F.CrtYd"))
  (fp_line (start -2.5 1.5) (end -2.5 -1.5) (stroke (width 0.05) (type solid)) (layer "F.CrtYd"))
  (pad "1" smd roundrect (at -1.6 0) (size 0.8 1.6) (layers "F.Cu" "F.Paste" "F.Mask")
    (roundrect_rratio 0.25))
  (pad "2" smd rect (at 0 0) (size 0.8 1.6) (layers "F.Cu" "F.Paste" "F.Mask"))
  (pad "3" smd circle (at 1.6 0) (size 1.2 1.2) (layers "F.Cu" "F.Paste" "F.Mask"))
)
"""


@pytest.fixture(scope="module")
def panel(freecad, tmp_path_factory):
    """A free-boundary demo housing with the netlist imported and routed."""
    import sys
    import ImoldWorkbench.api as imold
    sys.path.insert(0, os.path.join(REPO, "demo"))
    import demo_mold
    sys.path.pop(0)
    folder = tmp_path_factory.mktemp("kicad")
    lib = folder / "iMoldTest.pretty"
    lib.mkdir()
    (lib / "SENSOR_3PAD.kicad_mod").write_text(SENSOR)
    (folder / "panel.net").write_text(NETLIST)
    doc = freecad.newDocument("netlist_panel")
    mold = demo_mold.add_demo_mold(doc)
    setup = imold.make_forming_setup(doc, mold, mesh_size=4.0)
    doc.recompute()
    result = imold.import_kicad_netlist(setup, str(folder / "panel.net"),
                                        footprint_dirs=[str(folder)])
    doc.recompute()
    yield {"doc": doc, "setup": setup, "result": result, "folder": folder}
    freecad.closeDocument(doc.Name)


def test_netlist_import_creates_parts_and_nets(panel):
    from ImoldWorkbench.objects import component
    from ImoldWorkbench.objects.net_lookup import nets_of
    doc, setup, result = panel["doc"], panel["setup"], panel["result"]
    assert sorted(result["components"]) == ["D1", "R1", "U1"] and result["updated"] == []
    assert result["nets"] == ["/LED_A", "/SENSE", "GND"]         # the single-pin net skipped
    comps = {c.Reference: c for c in component.components_of(setup)}
    assert {r: c.Value for r, c in comps.items()} == {"D1": "LED red", "R1": "330",
                                                      "U1": "SENSOR"}
    fp = component.footprint_of(comps["U1"])
    assert [p.number for p in fp.pads] == ["1", "2", "3"]
    assert [tuple(p.size) for p in fp.pads] == [(0.8, 1.6), (0.8, 1.6), (1.2, 1.2)]
    assert [p.shape for p in fp.pads] == ["roundrect", "rect", "circle"]
    nets = {n.NetName: n for n in nets_of(setup)}
    assert {k: sorted(n.Pins) for k, n in nets.items()} == {
        "/LED_A": ["D1.2", "R1.2"], "/SENSE": ["R1.1", "U1.1"], "GND": ["D1.1", "U1.3"]}
    # unrouted: every net open, its ratsnest drawn on the substrate
    for n in nets.values():
        assert n.Status == "FAIL" and n.Open and n.Islands == 2 and len(n.Unrouted) == 1
        assert len(n.Shape.Edges) == 1
    # placed without overlapping courtyards (checked with shapely)
    polys = [Polygon(component.courtyard(c)) for c in comps.values()]
    for i in range(len(polys)):
        for j in range(i + 1, len(polys)):
            assert not polys[i].intersects(polys[j])
    # import again: updates, nothing new, positions kept
    import ImoldWorkbench.api as imold
    where = {r: (c.X.Value, c.Y.Value) for r, c in comps.items()}
    again = imold.import_kicad_netlist(setup, str(panel["folder"] / "panel.net"),
                                       footprint_dirs=[str(panel["folder"])])
    doc.recompute()
    assert again["components"] == [] and sorted(again["updated"]) == ["D1", "R1", "U1"]
    assert {r: (c.X.Value, c.Y.Value) for r, c in comps.items()} == where
    assert len(nets_of(setup)) == 3


def test_netlist_errors_name_the_problem(panel, tmp_path):
    import ImoldWorkbench.api as imold
    doc, setup = panel["doc"], panel["setup"]
    before = sorted(o.Name for o in doc.Objects)
    missing = tmp_path / "missing.net"
    missing.write_text(NETLIST)
    with pytest.raises(ValueError, match=r"1 footprint\(s\) not found .*U1 "
                                         r"\(iMoldTest:SENSOR_3PAD"):
        imold.import_kicad_netlist(setup, str(missing))
    broken = tmp_path / "broken.net"
    broken.write_text(NETLIST.replace('(node (ref "U1") (pin "1")', '(node (pin "1")'))
    with pytest.raises(ValueError, match=r"broken\.net, line 16: .*no \(ref"):
        imold.import_kicad_netlist(setup, str(broken), footprint_dirs=[str(panel["folder"])])
    assert sorted(o.Name for o in doc.Objects) == before


def test_route_net_connects_every_net_and_check_survives_reopen(panel, tmp_path):
    import ImoldWorkbench.api as imold
    from ImoldWorkbench.objects.net_lookup import nets_of
    doc, setup = panel["doc"], panel["setup"]
    made = []
    for n in nets_of(setup):
        made += imold.route_net(n, width=WIDTH)
    doc.recompute()
    assert len(made) == 3
    nets = {n.NetName: n for n in nets_of(setup)}
    for n in nets.values():
        assert not n.Open and n.Islands == 1 and not n.Shorts, (n.NetName, n.Reasons)
        assert len(n.Shape.Edges) == 0                  # no ratsnest left
    assert imold.route_net(nets["GND"]) == []          # already connected
    # routed copper of different nets never touches (shapely on the flat sheet)
    from ImoldWorkbench.objects.trace import sheet_polyline
    geoms = {t.Label: LineString(sheet_polyline(t)[0]).buffer(0.5 * WIDTH) for t in made}
    names = sorted(geoms)
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            assert geoms[a].distance(geoms[b]) >= 0.3 - 1e-6, (a, b)
    rep = imold.check(doc)
    path = str(tmp_path / "panel.FCStd")
    doc.saveAs(path)
    out = str(tmp_path / "check.json")
    r = run_freecadcmd([RUNNER, "--", "check", path, "--json", out])
    assert r.returncode in (0, 1), r.stdout + r.stderr
    assert r.returncode == (0 if rep["all_pass"] else 1)
    fresh = json.load(open(out))
    for key in ("nets", "components", "traces"):
        a = {row["name"]: row for row in rep[key]}
        b = {row["name"]: row for row in fresh[key]}
        assert a.keys() == b.keys()
        for name in a:
            assert a[name]["status"] == b[name]["status"], (key, name)
    for name, row in {r_["name"]: r_ for r_ in rep["nets"]}.items():
        other = next(x for x in fresh["nets"] if x["name"] == name)
        assert other["pins"] == row["pins"] and other["traces"] == row["traces"]
        if row["resistance3d_ohm"] is not None:
            assert other["resistance3d_ohm"] == pytest.approx(row["resistance3d_ohm"], rel=1e-9)
    assert shapely.__version__


def test_place_components_without_overlap_keeping_nets_short(panel):
    """All three parts piled on one spot: placed on passing spots, courtyards apart (shapely),
    each one passing its own check, the moves reported as made."""
    import ImoldWorkbench.api as imold
    from ImoldWorkbench.objects import component
    doc, setup = panel["doc"], panel["setup"]
    comps = component.components_of(setup)
    keep = {c.Reference: (c.X.Value, c.Y.Value, c.Rotation.Value) for c in comps}
    try:
        for c in comps:
            c.X, c.Y = -65.0, -45.0       # the skirt's corner
        doc.recompute()
        assert all(c.Status == "FAIL" and any("overlaps" in r for r in c.Reasons)
                   for c in comps), [(c.Status, c.Reasons) for c in comps]
        out = imold.place_components(comps)
        doc.recompute()
        assert sorted(out) == ["D1", "R1", "U1"]
        for c in comps:
            assert c.Status == "PASS", (c.Reference, c.Reasons)
            assert out[c.Reference]["moved_mm"] == pytest.approx(
                np.hypot(c.X.Value + 65.0, c.Y.Value + 45.0), abs=1e-9)
        polys = [Polygon(component.courtyard(c)) for c in comps]
        assert not any(polys[i].intersects(polys[j]) for i in range(3) for j in range(i + 1, 3))
    finally:
        for c in comps:
            c.X, c.Y, c.Rotation = keep[c.Reference]
        doc.recompute()
