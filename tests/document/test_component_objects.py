"""FreeCAD integration of Component objects: the placement check on a real formed part, Suggest
placement, pads and body on the formed surface, pins and adhesive dots, overlaps, the report
sheet and check(), bad input, save and reopen in a fresh process.

Test mold: the demo housing (flat top at z = 20 mm, vertical walls, a dome) in a free-boundary
setup with a 3 mm mesh (about 4k triangles), as in test_placement_queries. Truths computed here
independently: pad positions by rotating the footprint's numbers by hand, the best-fit plane
from FormedMesh / SubstrateMesh read through FreeCAD's Mesh API (own point location), the move
distance from the object's positions before and after.
"""

import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from conftest import REPO, TESTS, VENV_PYTHON, run_system_python
from ImoldWorkbench.app.freecad_env import ensure_freecad

ensure_freecad()     # before demo_mold's `import FreeCAD`: this checkout's package comes first
sys.path.insert(0, os.path.join(REPO, "demo"))
import demo_mold  # noqa: E402
sys.path.pop(0)

MODULE_OUT = os.path.join(TESTS, "out", "test_component_objects")
R0603 = "R_0603_1608Metric"


@pytest.fixture(scope="module")
def design(freecad):
    import ImoldWorkbench.api as imold
    doc = freecad.newDocument("components_fc")
    mold = demo_mold.add_demo_mold(doc)
    setup = imold.make_forming_setup(doc, mold, mesh_size=3.0, boundary="free")
    doc.recompute()
    assert setup.SolveStamp, setup.StatusMessage
    fm = imold.get_forming_map(setup)
    zones = imold.safe_zone_map(setup, R0603)
    on_top = np.abs(fm.vertices[:, 2] - 20.0) < 1e-6
    best = int(np.argmax(np.where(on_top, zones.margin, -np.inf)))
    yield {"doc": doc, "setup": setup, "fm": fm, "top": tuple(map(float, fm.uv[best])),
           "wall": tuple(map(float, fm.to_2d(np.array([[55.0, 0.0, 10.0]]))[0]))}
    freecad.closeDocument(doc.Name)


def _remove(*objs):
    from ImoldWorkbench.objects.component import remove_component
    for o in objs:
        try:
            doc, name = o.Document, o.Name
        except (AttributeError, ReferenceError):      # None, or deleted by the test itself
            continue
        if doc.getObject(name) is not None:
            remove_component(o)


# ------------------------------------------------------------------------------ independent truth

def _inside(points, poly):
    """Even-odd point in polygon (independent of the Solver's helper)."""
    x, y = points[:, 0], points[:, 1]
    inside = np.zeros(len(points), dtype=bool)
    for (x1, y1), (x2, y2) in zip(poly, np.roll(poly, -1, axis=0)):
        cross = (y1 > y) != (y2 > y)
        with np.errstate(divide="ignore", invalid="ignore"):
            xi = x1 + (y - y1) * (x2 - x1) / (y2 - y1)
        inside ^= cross & (x < xi)
    return inside


def _meshes(setup):
    """(V (n,3), F (m,3), UV (n,2)) read through FreeCAD's Mesh API: Mesh.Topology points are
    global, so the substrate's are moved back by the inverse of its Placement."""
    pts, fac = setup.FormedMesh.Mesh.Topology
    V = np.array([[p.x, p.y, p.z] for p in pts])
    F = np.array(fac, dtype=int)
    inv = setup.SubstrateMesh.Placement.inverse()
    spts, sfac = setup.SubstrateMesh.Mesh.Topology
    UV = np.array([[q.x, q.y] for q in (inv.multVec(p) for p in spts)])
    assert (np.array(sfac) == F).all()
    return V, F, UV


def _formed_points(setup, poly, n=25):
    """3D images of a grid of n x n sheet points inside polygon poly (k,2), by brute-force
    barycentric location in the substrate triangles."""
    V, F, UV = _meshes(setup)
    lo, hi = poly.min(axis=0), poly.max(axis=0)
    g = np.stack(np.meshgrid(np.linspace(lo[0], hi[0], n), np.linspace(lo[1], hi[1], n)),
                 -1).reshape(-1, 2)
    g = g[_inside(g, poly)]
    a, b, c = UV[F[:, 0]], UV[F[:, 1]], UV[F[:, 2]]
    out = []
    for p in g:
        d = (b[:, 1] - c[:, 1]) * (a[:, 0] - c[:, 0]) + (c[:, 0] - b[:, 0]) * (a[:, 1] - c[:, 1])
        l1 = ((b[:, 1] - c[:, 1]) * (p[0] - c[:, 0]) + (c[:, 0] - b[:, 0]) * (p[1] - c[:, 1])) / d
        l2 = ((c[:, 1] - a[:, 1]) * (p[0] - c[:, 0]) + (a[:, 0] - c[:, 0]) * (p[1] - c[:, 1])) / d
        l3 = 1 - l1 - l2
        k = int(np.argmax(np.minimum(np.minimum(l1, l2), l3)))
        out.append(l1[k] * V[F[k, 0]] + l2[k] * V[F[k, 1]] + l3[k] * V[F[k, 2]])
    return np.array(out)


def _plane_normal(points):
    c = points.mean(axis=0)
    return np.linalg.svd(points - c)[2][2]


def _distance_to_formed_mesh(setup, points):
    """Distance (k,) of points (k,3) to the FormedMesh triangles (exact point-triangle, over the
    triangles near each point)."""
    V, F, _uv = _meshes(setup)
    cen = V[F].mean(axis=1)
    out = []
    for p in points:
        near = np.argsort(np.linalg.norm(cen - p, axis=1))[:12]
        best = np.inf
        for t in near:
            a, b, c = V[F[t]]
            n = np.cross(b - a, c - a)
            n /= np.linalg.norm(n)
            q = p - ((p - a) @ n) * n             # foot on the plane
            # inside the triangle: project; else the distance to its edges
            ok = all(np.cross(e1 - e0, q - e0) @ n >= -1e-12
                     for e0, e1 in ((a, b), (b, c), (c, a)))
            if ok:
                d = abs((p - a) @ n)
            else:
                d = min(np.linalg.norm(p - (e0 + np.clip((p - e0) @ (e1 - e0) /
                                                         ((e1 - e0) @ (e1 - e0)), 0, 1)
                                            * (e1 - e0)))
                        for e0, e1 in ((a, b), (b, c), (c, a)))
            best = min(best, d)
        out.append(best)
    return np.array(out)


def _body_axis(comp, n_pads):
    """(unit normal of the body's largest face (its base), body Solid)."""
    body = comp.Shape.childShapes()[n_pads]
    assert body.ShapeType == "Solid"
    base = max(body.Faces, key=lambda f: f.Area)
    n = base.normalAt(0, 0)
    return np.array([n.x, n.y, n.z]), body


def _angle_deg(a, b):
    return math.degrees(math.acos(min(1.0, abs(float(a @ b)) /
                                      (np.linalg.norm(a) * np.linalg.norm(b)))))


# ------------------------------------------------------------------------------ tests

def test_wall_part_fails_suggest_moves_it_onto_the_top_where_it_passes(design):
    from ImoldWorkbench import api
    from ImoldWorkbench.objects.component import courtyard, make_component, suggest_placement
    doc, setup = design["doc"], design["setup"]
    c = make_component(setup, R0603, position=design["wall"], reference="R1", value="10k")
    try:
        assert c.Status == ""                          # not recomputed by make_component
        doc.recompute()
        assert c.State == ["Up-to-date"] and c.Status == "FAIL"
        assert any(r.startswith("tilt:") for r in c.Reasons), c.Reasons
        assert c.TiltValue.Value > 80.0
        # Pads on the formed surface (vertices and triangle centres), body on the local normal.
        pads = c.Shape.childShapes()[:2]
        assert [p.ShapeType for p in pads] == ["Shell", "Shell"]
        verts = np.array([[v.Point.x, v.Point.y, v.Point.z] for p in pads for v in p.Vertexes])
        centres = np.array([[f.CenterOfMass.x, f.CenterOfMass.y, f.CenterOfMass.z]
                            for p in pads for f in p.Faces])
        assert _distance_to_formed_mesh(setup, verts).max() < 0.01
        assert _distance_to_formed_mesh(setup, centres).max() < 0.01
        n_ind = _plane_normal(_formed_points(setup, courtyard(c)))
        axis, body = _body_axis(c, 2)
        assert _angle_deg(axis, n_ind) < 1.0
        assert abs(axis[0]) > 0.99                     # the wall at x = 55 faces +x
        assert body.Volume == pytest.approx(1.6 * 0.8 * 0.45, rel=1e-6)

        # No passing spot within 1 mm of the wall: a clear error, nothing moved.
        x0, y0 = c.X.Value, c.Y.Value
        with pytest.raises(ValueError, match="no passing location within 1 mm"):
            suggest_placement(c, radius=1.0)
        assert (c.X.Value, c.Y.Value) == (x0, y0) and not doc.HasPendingTransaction

        got = suggest_placement(c)
        assert not doc.HasPendingTransaction
        assert (got["x"], got["y"]) == pytest.approx((c.X.Value, c.Y.Value), abs=1e-9)
        assert got["rotation"] == pytest.approx(c.Rotation.Value, abs=1e-9)
        assert got["rotation"] in (0.0, 90.0, 180.0, 270.0)
        assert got["moved_mm"] == pytest.approx(math.hypot(c.X.Value - x0, c.Y.Value - y0),
                                                abs=1e-6)
        assert got["moved_mm"] > 10.0 and got["status"] == "PASS"
        doc.recompute()
        assert c.Status == "PASS" and list(c.Reasons) == []
        assert all(abs(p.z - 20.0) < 1e-6 for p in c.PadCenters3D)      # on the flat top
        check = api.check_placement(setup, R0603, (c.X.Value, c.Y.Value), c.Rotation.Value)
        assert c.MaxStrainValue == pytest.approx(check.values["max_strain"], rel=1e-12)
        assert c.Margin == pytest.approx(check.values["margin"], rel=1e-12)
        axis, body = _body_axis(c, 2)
        n_ind = _plane_normal(_formed_points(setup, courtyard(c)))
        assert _angle_deg(axis, n_ind) < 1.0 and abs(axis[2]) > 0.999
        zs = [v.Point.z for v in body.Vertexes]
        assert min(zs) == pytest.approx(20.0, abs=1e-6)          # stands on the top ...
        assert max(zs) == pytest.approx(20.45, abs=1e-6)         # ... BodyHeight 0.45 up
    finally:
        _remove(c)
        doc.recompute()


def test_pads_pins_dots_and_sheet_view_match_an_independent_placement(design):
    from ImoldWorkbench import api
    from ImoldWorkbench.objects.component import (courtyard, find_pin, make_component,
                                                  pin_polygon, pins)
    doc, setup = design["doc"], design["setup"]
    fp = api.footprint("SOT-23")
    x, y, rot = design["top"][0] + 1.0, design["top"][1] - 2.0, 90.0
    q = make_component(setup, "SOT-23", position=(x, y), rotation=rot, reference="Q1",
                       value="BC847")
    try:
        doc.recompute()
        assert q.State == ["Up-to-date"] and q.Status in ("PASS", "FAIL")
        c, s = math.cos(math.radians(rot)), math.sin(math.radians(rot))
        want = {p.number: (x + c * p.position[0] - s * p.position[1],
                           y + s * p.position[0] + c * p.position[1]) for p in fp.pads}
        assert list(q.PadNumbers) == ["1", "2", "3"]
        got = {n: (v.x, v.y) for n, v in zip(q.PadNumbers, q.PadCenters2D)}
        for n in want:
            assert got[n] == pytest.approx(want[n], abs=1e-9)
        assert pins(q) == {"Q1." + n: pytest.approx(want[n], abs=1e-9) for n in want}
        assert find_pin(doc, "Q1.2") == (q, "2")
        with pytest.raises(ValueError, match=r"unknown pin 'Q1\.7' \(pins: Q1\.1, Q1\.2, "
                                             r"Q1\.3\)"):
            find_pin(doc, "Q1.7")
        with pytest.raises(ValueError, match=r"close matches: Q1\.1"):
            find_pin(doc, "Q2.1")
        poly = pin_polygon(q, "Q1.3")
        w, h = fp.pad("3").size
        assert abs(0.5 * np.sum(poly[:, 0] * np.roll(poly[:, 1], -1) -
                                poly[:, 1] * np.roll(poly[:, 0], -1))) == pytest.approx(w * h)
        assert poly.mean(axis=0) == pytest.approx(want["3"], abs=1e-9)
        cy = np.array([(x + c * a - s * b, y + s * a + c * b) for a, b in fp.courtyard])
        assert courtyard(q) == pytest.approx(cy, abs=1e-9)
        # Adhesive: conductive dot area = 0.5 x pad area, one structural dot at the body's
        # centre, half the body's shorter side across.
        for n, d in zip(q.PadNumbers, q.ConductiveDots):
            pw, ph = fp.pad(n).size
            assert (d.x, d.y) == pytest.approx(want[n], abs=1e-9)
            assert math.pi * d.z ** 2 / 4 == pytest.approx(0.5 * pw * ph, rel=1e-12)
        body = np.asarray(fp.body)
        bc = 0.5 * (body.min(axis=0) + body.max(axis=0))
        (sd,) = q.StructuralDotsAt
        assert (sd.x, sd.y) == pytest.approx((x + c * bc[0] - s * bc[1],
                                              y + s * bc[0] + c * bc[1]), abs=1e-9)
        assert sd.z == pytest.approx(round(0.5 * np.ptp(body, axis=0).min(), 2))
        assert q.BodyHeight.Value == pytest.approx(fp.body_height)
        # The sheet child lies on the SubstrateMesh: back in sheet coordinates its pad faces
        # are the pads (z = 0).
        child = q.SubstrateView
        assert child.Name == q.Name + "_Sheet"
        assert child.Placement.toMatrix().A == pytest.approx(
            setup.SubstrateMesh.Placement.toMatrix().A, abs=1e-12)
        inv = setup.SubstrateMesh.Placement.inverse()
        for n, face in zip(q.PadNumbers, child.Shape.Faces):
            local = np.array([[p.x, p.y, p.z] for p in (inv.multVec(v.Point)
                                                         for v in face.Vertexes)])
            assert np.abs(local[:, 2]).max() < 1e-9
            assert local[:, :2].mean(axis=0) == pytest.approx(want[n], abs=1e-9)
            assert face.Area == pytest.approx(fp.pad(n).size[0] * fp.pad(n).size[1])
    finally:
        _remove(q)
        doc.recompute()


def test_overlapping_courtyards_flag_both_until_one_moves_or_goes(design):
    from ImoldWorkbench.objects.component import make_component, remove_component
    doc, setup = design["doc"], design["setup"]
    x, y = design["top"]
    a = make_component(setup, R0603, position=(x, y), reference="R11")
    b = make_component(setup, R0603, position=(x + 1.0, y + 0.5), reference="R12")
    try:
        doc.recompute()
        assert a.Status == "FAIL" and b.Status == "FAIL"
        assert "courtyard overlaps that of R12 (object %s)" % b.Name in a.Reasons
        assert "courtyard overlaps that of R11 (object %s)" % a.Name in b.Reasons
        assert list(a.Conflicts) == [b.Name] and list(b.Conflicts) == [a.Name]
        b.X = x + 3.0                 # courtyards 2.96 mm long: just clear now
        doc.recompute()               # a was touched by b's move: both are current
        assert list(a.Conflicts) == [] and a.Status == "PASS", a.Reasons
        assert list(b.Conflicts) == [] and not any("overlaps" in r for r in b.Reasons)
        b.X = x + 0.5
        doc.recompute()
        assert a.Status == "FAIL" and list(a.Conflicts) == [b.Name]
        b_name = b.Name
        remove_component(b)
        assert doc.getObject(b_name) is None and doc.getObject(b_name + "_Sheet") is None
        doc.recompute()
        assert a.Status == "PASS" and list(a.Conflicts) == []
    finally:
        _remove(a, b)
        doc.recompute()


def _sheet_blocks(sheet):
    """{header of column A: [row (list of cell values)]} of the report sheet's blocks."""
    blocks, current, r, empty = {}, None, 1, 0
    while empty < 2:
        if not sheet.getContents("A%d" % r):
            current, empty = None, empty + 1
        else:
            empty = 0
            row = [sheet.get("%s%d" % (c, r)) if sheet.getContents("%s%d" % (c, r)) else ""
                   for c in "ABCDEFGHIJKLMNOPQ"]
            if current is None:
                current = row[0]
                blocks[current] = [row]
            else:
                blocks[current].append(row)
            blocks[current][-1].append(r)
        r += 1
    return blocks


def test_report_sheet_and_check_list_the_components(design):
    from ImoldWorkbench import api
    from ImoldWorkbench.objects.component import make_component
    from ImoldWorkbench.objects.report import report_object
    doc, setup = design["doc"], design["setup"]
    top = make_component(setup, R0603, position=design["top"], reference="R21", value="1k")
    wall = make_component(setup, "LED_0603_1608Metric", position=design["wall"],
                          reference="D21")
    try:
        rep = api.check(doc)
        json.dumps(rep)                                         # JSON-safe
        rows = {r["reference"]: r for r in rep["components"]}
        assert rows["R21"]["status"] == "PASS" and rows["D21"]["status"] == "FAIL"
        assert rep["component_summary"] == {"total": 2, "pass": 1, "fail": 1, "error": 0}
        assert rep["all_pass"] is False and rep["traces"] == []
        r = rows["R21"]
        assert r["x_mm"] == pytest.approx(design["top"][0]) and r["package"] == R0603
        assert r["max_strain"] == pytest.approx(top.MaxStrainValue, rel=1e-12)
        assert r["tilt_deg"] == pytest.approx(top.TiltValue.Value, rel=1e-12)
        assert [p["number"] for p in r["pads"]] == ["1", "2"] and r["value"] == "1k"
        assert len(r["conductive_dots"]) == 2 and len(r["structural_dots"]) == 1
        assert rows["D21"]["tilt_deg"] > 80.0
        blocks = _sheet_blocks(report_object(doc).Sheet)
        comp = blocks["Component"]
        assert comp[0][:4] == ["Component", "Label", "Status", "Reference"]
        by = {row[3]: row for row in comp[1:]}
        assert by["R21"][2] == "PASS" and by["D21"][2] == "FAIL"
        assert by["D21"][13] == pytest.approx(wall.TiltValue.Value, rel=1e-12)
        assert by["R21"][9] == pytest.approx(100 * top.MaxStrainValue, rel=1e-12)
        sheet = report_object(doc).Sheet
        assert sheet.getBackground("C%d" % by["D21"][-1])[:3] == pytest.approx(
            (1.0, 0.78, 0.78), abs=0.01)
        assert tuple(wall.StatusColor)[:3] == pytest.approx((0.9, 0.0, 0.0), abs=1e-6)
        assert tuple(top.StatusColor)[:3] == pytest.approx((0.0, 0.67, 0.0), abs=1e-6)
    finally:
        _remove(top, wall)
        doc.recompute()
    assert "Component" not in _sheet_blocks(report_object(doc).Sheet)


def test_bad_input_is_named_and_changes_nothing(design):
    from ImoldWorkbench.objects.component import make_component, suggest_placement
    doc, setup = design["doc"], design["setup"]
    first = make_component(setup, R0603, position=design["top"], reference="U1")
    try:
        names = sorted(o.Name for o in doc.Objects)
        bad = [(dict(package="R_0630"), ValueError, r"unknown package 'R_0630' \(close "
                                                   r"matches: R_0603_1608Metric"),
               (dict(reference="U1"), ValueError, "reference U1 is already used"),
               (dict(reference=" "), ValueError, "reference must be a non-empty"),
               (dict(reference="U1.2"), ValueError, "must not contain '.'"),
               (dict(position=(float("nan"), 0.0)), ValueError, "must be finite"),
               (dict(position=("a", 1)), ValueError, "position must be"),
               (dict(ArealMin=1.5), ValueError, "areal_range"),
               (dict(conductive_dot_fraction=-0.1), ValueError, "ConductiveDotFraction"),
               (dict(StructuralDots=-1), ValueError, "StructuralDots"),
               (dict(Colour=1), TypeError, "unknown Component property 'Colour'")]
        for kwargs, exc, msg in bad:
            args = dict(package=R0603, position=(0.0, 0.0), reference="U2")
            args.update(kwargs)
            with pytest.raises(exc, match=msg):
                make_component(setup, **args)
            assert sorted(o.Name for o in doc.Objects) == names, kwargs
            assert not doc.HasPendingTransaction
        with pytest.raises(ValueError, match="needs a FormingSetup"):
            make_component(setup.FormedMesh, R0603)
        with pytest.raises(ValueError, match="radius must be > 0"):
            suggest_placement(first, radius=-1.0)
        assert sorted(o.Name for o in doc.Objects) == names
    finally:
        _remove(first)
        doc.recompute()


def test_courtyard_off_the_sheet_and_unknown_package_are_errors_not_breakage(design):
    from ImoldWorkbench import api
    from ImoldWorkbench.objects.component import make_component
    doc, setup = design["doc"], design["setup"]
    c = make_component(setup, R0603, position=(1000.0, 0.0), reference="R31")
    try:
        doc.recompute()
        assert c.State == ["Up-to-date"] and c.Status == "ERROR"
        assert "courtyard leaves the sheet: corner 1 of 4" in c.Reasons[0]
        assert c.Shape.isNull() and len(c.SubstrateView.Shape.Faces) == 2   # drawn off-sheet
        row = [r for r in api.check(doc)["components"] if r["reference"] == "R31"][0]
        assert row["status"] == "ERROR" and row["max_strain"] is None
        assert row["tilt_deg"] is None and row["worst_at_3d"] is None
        c.X, c.Y = design["top"]                 # moved back: checked as usual
        doc.recompute()
        assert c.Status == "PASS" and not c.Shape.isNull()
        # A package the library does not have: ERROR naming close matches, the last
        # footprint stays; a known one replaces the footprint and its defaults.
        c.Package = "C_0806"
        doc.recompute()
        assert c.State == ["Up-to-date"] and c.Status == "ERROR"
        assert "unknown package 'C_0806' (close matches: C_0805_2012Metric" in c.Reasons[0]
        c.Package = "C_0805_2012Metric"
        doc.recompute()
        assert json.loads(c.FootprintData)["name"] == "C_0805_2012Metric"
        assert c.BodyHeight.Value == pytest.approx(api.footprint("C_0805_2012Metric").body_height)
        assert c.Status in ("PASS", "FAIL")
    finally:
        _remove(c)
        doc.recompute()


def test_defaults_from_footprint_preferences_and_material(design, monkeypatch):
    import FreeCAD
    from ImoldWorkbench.app import component_shapes, materials
    from ImoldWorkbench.objects.component import make_component
    doc, setup = design["doc"], design["setup"]
    made = []
    params = FreeCAD.ParamGet(component_shapes.PREFERENCES)
    try:
        touch = make_component(setup, "TouchPad_Circle_D12mm", position=(0, 0), reference="T1")
        ffc = make_component(setup, "FFC_P1.00mm_N08", position=(0, 30), reference="J1")
        made += [touch, ffc]
        assert touch.StructuralDots == 0 and touch.BodyHeight.Value == 0.0
        # printed silver with nothing glued on it: no conductive dot either
        assert touch.ConductiveDotFraction == 0.0 and ffc.ConductiveDotFraction == 0.0
        assert ffc.StructuralDots == 0 and ffc.BodyHeight.Value == pytest.approx(0.3)
        # a printed electrode follows the sheet like a trace: the ink's limits, any slope
        assert touch.MaxStrain == pytest.approx(0.35) and touch.MaxTilt.Value == 90.0
        assert touch.ArealMax == pytest.approx(1.35 ** 2) and touch.HazardStrain == 0.35
        # an FFC tail plugs into a connector: the rigid-part limits
        assert ffc.MaxStrain == pytest.approx(0.02) and ffc.MaxTilt.Value == 10.0
        params.SetFloat("ComponentMaxStrain", 0.03)
        params.SetFloat("ComponentFlatness", 0.08)
        pref = make_component(setup, R0603, position=(10, 0), reference="R41")
        made.append(pref)
        assert pref.MaxStrain == pytest.approx(0.03) and pref.Flatness.Value == pytest.approx(0.08)
        real = materials.get_material

        def with_limits(name):
            rec = dict(real(name))
            rec["placement_limits"] = {"max_strain": 0.04, "max_tilt_deg": 5.0}
            return rec
        monkeypatch.setattr(materials, "get_material", with_limits)
        assert setup.Material == "PETG"
        mat = make_component(setup, R0603, position=(20, 0), reference="R42")
        explicit = make_component(setup, R0603, position=(30, 0), reference="R43",
                                  max_strain=0.01, StructuralDots=2, BodyHeight=1.0)
        made += [mat, explicit]
        assert mat.MaxStrain == pytest.approx(0.04) and mat.MaxTilt.Value == 5.0
        assert mat.Flatness.Value == pytest.approx(0.08)          # from the preferences
        assert explicit.MaxStrain == pytest.approx(0.01) and explicit.StructuralDots == 2
        doc.recompute()
        a, b = explicit.StructuralDotsAt
        assert (a.y, b.y) == pytest.approx((explicit.Y.Value,) * 2)
        assert abs(a.x - b.x) == pytest.approx(0.8, abs=1e-9)  # body 1.6 long / 2 dots
        assert explicit.Shape.childShapes()[2].Volume == pytest.approx(1.6 * 0.8 * 1.0)
    finally:
        params.RemFloat("ComponentMaxStrain")
        params.RemFloat("ComponentFlatness")
        _remove(*made)
        doc.recompute()


def test_a_footprint_from_no_library_is_kept_in_the_document(design, out_dir, freecad):
    """A Footprint object (a KiCad import) as the package: its record is stored, so the
    reopened document needs no library to check it."""
    from ImoldWorkbench import api
    from ImoldWorkbench.objects.component import footprint_of, make_component
    from ImoldWorkbench.Solver.footprint import footprint_from_dict
    doc, setup = design["doc"], design["setup"]
    rec = api.footprint(R0603).to_dict()
    rec["name"] = "MY_0603_FROM_KICAD"
    fp = footprint_from_dict(rec, "test record", origin="kicad")
    with pytest.raises(ValueError, match="unknown package"):
        api.footprint(fp.name)
    c = make_component(setup, fp, position=design["top"], reference="R61")
    try:
        assert c.Package == fp.name and footprint_of(c).to_dict() == fp.to_dict()
        doc.recompute()
        assert c.Status == "PASS", c.Reasons
        path = os.path.join(out_dir, "own_footprint.FCStd")
        doc.saveCopy(path)
        d2 = freecad.openDocument(path)
        try:
            c2 = d2.getObject(c.Name)
            c2.touch()
            d2.recompute()
            assert c2.Status == "PASS" and c2.Package == fp.name
            assert c2.MaxStrainValue == pytest.approx(c.MaxStrainValue, rel=1e-12)
        finally:
            freecad.closeDocument(d2.Name)
    finally:
        _remove(c)
        doc.recompute()


def test_deleted_setup_and_setup_without_results_give_error(freecad):
    import Part
    from ImoldWorkbench import api
    from ImoldWorkbench.objects.component import component_row, make_component
    doc = freecad.newDocument("components_nosetup")
    try:
        mold = doc.addObject("Part::Feature", "Mold")
        mold.Shape = Part.makeBox(60, 60, 5, freecad.Vector(-30, -30, 0))
        setup = api.make_forming_setup(doc, mold, mesh_size=8.0, margin=20.0)
        c = make_component(setup, R0603, position=(0.0, 0.0), reference="R1")
        c.recompute()                            # the setup has not been solved yet
        assert c.Status == "ERROR" and "has no results yet: recompute it" in c.Reasons[0]
        doc.recompute()
        assert c.Status in ("PASS", "FAIL")
        doc.removeObject(setup.Name)
        doc.recompute()
        assert c.Setup is None and c.State == ["Up-to-date"] and c.Status == "ERROR"
        assert "has no forming setup (deleted?)" in c.Reasons[0]
        rep = api.check(doc)
        assert rep["component_summary"]["error"] == 1 and rep["all_pass"] is False
        assert component_row(c)["margin"] is None
    finally:
        freecad.closeDocument(doc.Name)


def test_save_reopen_fresh_process_gives_the_same_results_and_check(design, out_dir):
    """FreeCAD's own Python (numpy 1.24) reads the stored results as saved, then check()
    recomputes them with the same verdicts and numbers without re-solving the map; the
    `check` CLI exits 1 for the failing part and writes the component rows."""
    from ImoldWorkbench import api
    from ImoldWorkbench.objects.component import make_component
    doc, setup = design["doc"], design["setup"]
    top = make_component(setup, "LED_PLCC-4_5050", position=design["top"], rotation=90.0,
                         reference="D51")
    wall = make_component(setup, R0603, position=design["wall"], reference="R51")
    try:
        rep = api.check(doc)
        assert {r["reference"]: r["status"] for r in rep["components"]}["R51"] == "FAIL"
        path = os.path.join(out_dir, "components.FCStd")
        doc.saveCopy(path)
        code = r"""
import json, sys
import FreeCAD
doc = FreeCAD.openDocument(sys.argv[1])
props = ("Status", "Reasons", "MaxStrainValue", "ArealMinValue", "ArealMaxValue", "Margin",
         "MinPadDistanceValue", "Conflicts", "PadNumbers")
def plain(v):
    return float(v.Value) if hasattr(v, "Value") else v
stored = {}
for o in doc.Objects:
    if "FootprintData" in o.PropertiesList:
        stored[o.Reference] = {p: plain(getattr(o, p)) for p in props}
        stored[o.Reference]["Tilt"] = o.TiltValue.Value
        stored[o.Reference]["Pads3D"] = [list(v) for v in o.PadCenters3D]
        stored[o.Reference]["Faces"] = len(o.Shape.Faces)
stamp = doc.getObject("FormingSetup").SolveStamp
from ImoldWorkbench import api
rep = api.check(doc)
print(json.dumps({"stored": stored, "check": rep["components"], "stamp": stamp,
                  "stamp_after": doc.getObject("FormingSetup").SolveStamp}))
"""
        r = run_system_python(code, [path])
        assert r.returncode == 0, r.stderr[-3000:]
        info = json.loads(r.stdout.strip().splitlines()[-1])
        assert info["stamp"] == info["stamp_after"] == setup.SolveStamp
        for comp in (top, wall):
            s = info["stored"][comp.Reference]
            assert s["Status"] == comp.Status and s["Reasons"] == list(comp.Reasons)
            # (FreeCAD writes floats with 15 significant digits)
            for prop in ("MaxStrainValue", "ArealMinValue", "ArealMaxValue", "Margin",
                         "MinPadDistanceValue"):
                assert s[prop] == pytest.approx(getattr(comp, prop), rel=1e-13), prop
            assert s["Tilt"] == pytest.approx(comp.TiltValue.Value, rel=1e-13)
            assert s["Faces"] == len(comp.Shape.Faces) and s["PadNumbers"] == comp.PadNumbers
            assert np.array(s["Pads3D"]) == pytest.approx(
                np.array([list(v) for v in comp.PadCenters3D]), abs=1e-12)
        mine = {row["reference"]: row for row in rep["components"]}
        theirs = {row["reference"]: row for row in info["check"]}
        assert set(theirs) == {"D51", "R51"}
        for ref, row in mine.items():
            other = theirs[ref]
            assert other["status"] == row["status"] and other["reasons"] == row["reasons"]
            for key in ("max_strain", "areal_min", "areal_max", "flatness_mm", "tilt_deg",
                        "margin", "x_mm", "y_mm", "rotation_deg"):
                assert other[key] == pytest.approx(row[key], rel=1e-9, abs=1e-12), (ref, key)
            assert [p["number"] for p in other["pads"]] == [p["number"] for p in row["pads"]]
            for a, b in zip(other["pads"], row["pads"]):
                assert (a["x"], a["y"]) == pytest.approx((b["x"], b["y"]), abs=1e-9)
        js = os.path.join(out_dir, "report.json")
        cli = subprocess.run([VENV_PYTHON, "-m", "ImoldWorkbench", "check", path, "--json", js],
                             cwd=REPO, capture_output=True, text=True, timeout=600)
        assert cli.returncode == 1, cli.stdout + cli.stderr
        cs = rep["component_summary"]
        assert "2 components, %d pass, %d fail, 0 error" % (cs["pass"], cs["fail"]) in cli.stdout
        assert "FAIL   R51 R_0603_1608Metric" in cli.stdout
        out = json.load(open(js))
        assert {c["reference"]: c["status"] for c in out["components"]} == \
            {ref: row["status"] for ref, row in mine.items()}
        assert out["component_summary"] == cs and out["all_pass"] is False
    finally:
        _remove(top, wall)
        doc.recompute()
