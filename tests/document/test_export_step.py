"""STEP of the formed circuit (app.export_step, objects.formed_circuit) on a real design, read
back by an independent reader: cadquery (OCCT 7.9 as OCP) in a separate venv process, since
FreeCAD's OCCT 7.6 and OCP in one process is fragile (ENVIRONMENT.md).

The design: an R30 hemisphere in a 100 x 100 mm clamped sheet (mesh 3 mm), a LED, three traces
(a straight one and a half circle over the dome, one into the LED's pad 1 on net /LED1).
Independent truth: the FormedMesh (trimesh's closest point on its triangles), the Traces' own
Shape and Length3D (attach_curve + evaluate_trace, another code path), shapely (GEOS) for the
printed polygon's sides (offset curves with mitre joins), the footprint's body and height.
"""

import json
import os
import subprocess
import sys
import time

import numpy as np
import pytest

from conftest import REPO, SYSTEM_PYTHON, VENV_PYTHON, run_freecadcmd

STEP_TOL = 0.005      # mm: app.export_step's stated tolerance of the faces to the formed mesh

DESIGN = r'''
import numpy as np


def build(FreeCAD, doc, n_extra=0):
    """The test design in doc: (setup, traces, led); n_extra more traces for timing."""
    import Part
    import ImoldWorkbench.api as imold
    from ImoldWorkbench.objects import component
    ball = Part.makeSphere(30.0)
    below = Part.makeBox(120, 120, 60, FreeCAD.Vector(-60, -60, -60))
    mold = doc.addObject("Part::Feature", "Dome")
    mold.Shape = ball.cut(below).Solids[0]
    setup = imold.make_forming_setup(doc, mold, sheet_width=100, sheet_height=100, mesh_size=3)
    doc.recompute()
    led = imold.make_component(setup, "LED_0603_1608Metric", (0, -38), reference="D1")
    doc.recompute()
    th = np.linspace(0.0, np.pi, 40)
    traces = [
        imold.make_trace_2d(setup, [(-40, -20), (-10, -5), (10, 5), (40, 20)], width=1.0,
                            name="Arc"),
        imold.make_trace_2d(setup, np.column_stack([-35 * np.cos(th), 35 * np.sin(th) - 5]),
                            width=0.6, name="Over"),
        imold.make_trace_2d(setup, [(-30, -30), (-12, -38), component.pins(led)["D1.1"]],
                            width=0.4, name="Feed", EndPin="D1.1")]
    imold.make_net(setup, "/LED1", pins=["D1.1"])
    for i in range(n_extra):
        y = -44.0 + 88.0 * i / max(n_extra - 1, 1)
        xs = np.linspace(-44, 44, 12)
        traces.append(imold.make_trace_2d(setup, np.column_stack([xs, y + 0.3 * np.sin(xs)]),
                                          width=0.3, name="Extra%03d" % i))
    doc.recompute()
    return setup, traces, led
'''

READER = r'''
import json, sys
import cadquery as cq
from OCP.BRepAdaptor import BRepAdaptor_Curve, BRepAdaptor_Surface
from OCP.IFSelect import IFSelect_RetDone
from OCP.STEPCAFControl import STEPCAFControl_Reader
from OCP.TCollection import TCollection_ExtendedString
from OCP.TDataStd import TDataStd_Name
from OCP.TDF import TDF_Label, TDF_LabelSequence
from OCP.TDocStd import TDocStd_Document
from OCP.TopAbs import TopAbs_FACE, TopAbs_SHELL, TopAbs_SOLID
from OCP.TopExp import TopExp_Explorer
from OCP.XCAFDoc import XCAFDoc_DocumentTool, XCAFDoc_ShapeTool


def name_of(label):
    attr = TDataStd_Name()
    return attr.Get().ToExtString() if label.FindAttribute(TDataStd_Name.GetID_s(), attr) else ""


def grid(face, nu=4000, nv=9):
    """(nu, nv, 3) points of the face's surface on a regular grid of its (u, v) bounds."""
    ad = BRepAdaptor_Surface(face.wrapped)
    u0, u1, v0, v1 = (ad.FirstUParameter(), ad.LastUParameter(), ad.FirstVParameter(),
                      ad.LastVParameter())
    out = []
    for i in range(nu):
        u = u0 + (u1 - u0) * i / (nu - 1)
        row = []
        for j in range(nv):
            p = ad.Value(u, v0 + (v1 - v0) * j / (nv - 1))
            row.append((p.X(), p.Y(), p.Z()))
        out.append(row)
    return out


def count(shape, kind):
    e, n = TopExp_Explorer(shape, kind), 0
    while e.More():
        n += 1
        e.Next()
    return n


doc = TDocStd_Document(TCollection_ExtendedString("XmlOcaf"))
reader = STEPCAFControl_Reader()
reader.SetNameMode(True)
assert reader.ReadFile(sys.argv[1]) == IFSelect_RetDone
assert reader.Transfer(doc)
tool = XCAFDoc_DocumentTool.ShapeTool_s(doc.Main())
items = []


def walk(label, trail, placed=None):
    if XCAFDoc_ShapeTool.IsAssembly_s(label):
        comps = TDF_LabelSequence()
        XCAFDoc_ShapeTool.GetComponents_s(label, comps)
        for i in range(1, comps.Length() + 1):
            ref = TDF_Label()
            XCAFDoc_ShapeTool.GetReferredShape_s(comps.Value(i), ref)
            walk(ref, trail + [name_of(label)], XCAFDoc_ShapeTool.GetShape_s(comps.Value(i)))
        return
    s = cq.Shape.cast(placed if placed is not None else XCAFDoc_ShapeTool.GetShape_s(label))
    rec = {"name": name_of(label), "parents": trail, "type": s.ShapeType(),
           "solids": count(s.wrapped, TopAbs_SOLID), "shells": count(s.wrapped, TopAbs_SHELL),
           "faces": count(s.wrapped, TopAbs_FACE)}
    if rec["faces"]:
        verts, tris = s.tessellate(1e-3, 0.1)
        # B-spline faces (ribbons, pads) sampled on a fine (u, v) grid: a tessellation cuts
        # across their C0 knot lines (creases of the formed mesh), the surface does not
        rec["grids"] = [grid(f) for f in s.Faces() if f.geomType() == "BSPLINE"]
        rec["planar"] = []                      # each planar face's own tessellation
        for f in s.Faces():
            if f.geomType() == "PLANE":
                fv, ft = f.tessellate(1e-3, 0.1)
                rec["planar"].append(([v.toTuple() for v in fv], [tuple(t) for t in ft]))
        rec["vertices"] = [v.toTuple() for v in verts]
        rec["triangles"] = [tuple(t) for t in tris]
        rec["volume"] = s.Volume() if rec["solids"] else 0.0
        seen = {}
        for f in s.Faces():
            for e in f.Edges():
                a, b = e.startPoint().toTuple(), e.endPoint().toTuple()
                k = tuple(sorted((tuple(round(x, 6) for x in a), tuple(round(x, 6) for x in b))))
                seen.setdefault(k, [e, 0])[1] += 1
        # free edges (the outline), sampled every <= 0.02 mm (a ribbon side is one B-spline)
        rec["boundary"] = []
        for e, n in seen.values():
            if n == 1:
                m = max(int(e.Length() / 0.02), 1)
                ad = BRepAdaptor_Curve(e.wrapped)
                t0, t1 = ad.FirstParameter(), ad.LastParameter()
                p = [ad.Value(t0 + (t1 - t0) * i / m) for i in range(m + 1)]
                p = [(q.X(), q.Y(), q.Z()) for q in p]
                rec["boundary"] += list(zip(p[:-1], p[1:]))
    else:
        rec["edges"] = [(e.startPoint().toTuple(), e.endPoint().toTuple()) for e in s.Edges()]
    items.append(rec)


roots = TDF_LabelSequence()
tool.GetFreeShapes(roots)
for i in range(1, roots.Length() + 1):
    walk(roots.Value(i), [])
with open(sys.argv[1], encoding="latin-1") as fh:
    head = fh.read(3000)
json.dump({"items": items, "ap214": "AUTOMOTIVE_DESIGN" in head}, open(sys.argv[2], "w"))
'''

PROBE = r'''
import json, os, sys, time
sys.path.insert(0, %(repo)r)
import FreeCAD
exec(compile(%(design)r, "design", "exec"))
from ImoldWorkbench.app.export_step import formed_circuit_shapes, write_step
from ImoldWorkbench.objects.formed_circuit import step_items_from_document
out = {}
try:
    doc = FreeCAD.newDocument("probe")
    setup, traces, led = build(FreeCAD, doc, n_extra=int(os.environ["IMOLD_PROBE_EXTRA"]))
    t0 = time.perf_counter()
    fmap, tr, comps = step_items_from_document(setup)
    shapes = formed_circuit_shapes(fmap, tr, comps)
    t1 = time.perf_counter()
    write_step(os.environ["IMOLD_PROBE_STEP"], shapes, setup.Mold.Shape if hasattr(setup, "Mold")
               and setup.Mold is not None else None)
    t2 = time.perf_counter()
    import numpy
    out = {"ok": True, "traces": len(tr), "shapes": len(shapes), "build_s": t1 - t0,
           "write_s": t2 - t1, "numpy": numpy.__version__, "python": sys.executable,
           "faces": sum(len(s.Faces) for _n, s in shapes)}
except Exception as exc:
    import traceback
    out = {"ok": False, "error": traceback.format_exc()}
with open(os.environ["IMOLD_PROBE_JSON"], "w") as fh:
    json.dump(out, fh)
sys.exit(0 if out.get("ok") else 1)
'''


def _design_ns():
    ns = {}
    exec(compile(DESIGN, "design", "exec"), ns)
    return ns


@pytest.fixture(scope="module")
def design(freecad):
    doc = freecad.newDocument("export_step")
    setup, traces, led = _design_ns()["build"](freecad, doc)
    assert setup.SolveStamp, setup.StatusMessage
    for t in traces:
        assert t.Length3D.Value > 0, (t.Label, t.Status)
    yield doc, setup, traces, led
    freecad.closeDocument(doc.Name)


def _read_back(step, out_dir):
    out = os.path.join(out_dir, "readback.json")
    r = subprocess.run([VENV_PYTHON, "-c", READER, step, out], capture_output=True, text=True,
                       timeout=300)
    if r.returncode and "No module named 'cadquery'" in r.stderr:
        # (the FreeCAD 1.0 tier has no cadquery: its plugin reports this as skipped)
        raise ModuleNotFoundError("No module named 'cadquery'", name="cadquery")
    assert r.returncode == 0, r.stderr[-3000:]
    with open(out) as fh:
        return json.load(fh)


def _seg_distance(p, a, b):
    """Distance of each point p (n,3) to the nearest segment (a (m,3), b (m,3))."""
    best = np.full(len(p), np.inf)
    d = b - a
    dd = np.maximum((d * d).sum(axis=1), 1e-300)
    for i in range(0, len(p), 256):
        q = p[i:i + 256, None, :]
        t = np.clip(((q - a) * d).sum(axis=2) / dd, 0.0, 1.0)
        near = a + t[..., None] * d
        best[i:i + 256] = np.linalg.norm(q - near, axis=2).min(axis=1)
    return best


def _on_surface(mesh, points):
    import trimesh
    _closest, dist, _tri = trimesh.proximity.closest_point(mesh, np.asarray(points))
    return dist


def _chain(segments):
    """The boundary segments [(a, b)] chained into one closed loop of points (k,3)."""
    key = lambda p: tuple(np.round(p, 5))                      # noqa: E731
    nbr = {}
    for a, b in segments:
        nbr.setdefault(key(a), []).append(np.asarray(b))
        nbr.setdefault(key(b), []).append(np.asarray(a))
    assert all(len(v) == 2 for v in nbr.values()), "the ribbon's boundary is not one loop"
    start = np.asarray(segments[0][0])
    loop, prev, cur = [start], None, start
    for _ in range(len(segments)):
        nxt = [q for q in nbr[key(cur)] if prev is None or key(q) != key(prev)][0]
        if key(nxt) == key(start):
            break
        loop.append(nxt)
        prev, cur = cur, nxt
    assert len(loop) == len(segments), "the ribbon's boundary falls into several loops"
    return np.array(loop)


def _sides_2d(points2d, width):
    """The printed polygon's sides (shapely offset curves, mitre joins): left, right (k,2)."""
    from shapely.geometry import LineString
    line = LineString(points2d)
    left = np.asarray(line.offset_curve(0.5 * width, join_style="mitre", mitre_limit=10).coords)
    right = np.asarray(line.offset_curve(-0.5 * width, join_style="mitre",
                                         mitre_limit=10).coords)
    return left, right


def _dense_map(fmap, poly2d, step=0.05):
    """poly2d (k,2) sampled every <= step mm and mapped to the formed part: (n,3)."""
    out = []
    for a, b in zip(poly2d[:-1], poly2d[1:]):
        n = max(int(np.ceil(np.linalg.norm(b - a) / step)), 1)
        out.append(a + np.linspace(0, 1, n, endpoint=False)[:, None] * (b - a))
    pts = np.vstack(out + [poly2d[-1:]])
    p3 = fmap.to_3d(pts)
    assert np.all(np.isfinite(p3))
    return p3


def test_step_round_trip_with_cadquery(design, out_dir):
    import trimesh
    from ImoldWorkbench.app.export_step import formed_circuit_shapes, write_step
    from ImoldWorkbench.objects.formed_circuit import step_items_from_document
    from ImoldWorkbench.objects.trace import sheet_polyline
    doc, setup, traces, led = design
    fmap, items, comps = step_items_from_document(setup)
    shapes = formed_circuit_shapes(fmap, items, comps)
    step = os.path.join(out_dir, "formed_circuit.step")
    write_step(step, shapes, doc.getObject("Dome").Shape)
    assert not [n for n in os.listdir(out_dir) if n.startswith(".imold-")]
    back = _read_back(step, out_dir)
    assert back["ap214"]
    by_name = {r["name"]: r for r in back["items"]}
    expected = {"trace Arc", "trace Over", "trace Feed (net /LED1)", "pad D1.1", "pad D1.2",
                "body D1 LED_0603_1608Metric", "mold"}
    assert set(by_name) == expected and len(back["items"]) == len(expected)
    assert all(by_name[n]["parents"][-1] == "formed circuit" for n in expected - {"mold"})
    # solids: the body and the mold; traces and pads are open shells
    assert sum(r["solids"] for r in back["items"]) == 2
    assert by_name["body D1 LED_0603_1608Metric"]["solids"] == 1
    for n in expected - {"mold", "body D1 LED_0603_1608Metric"}:
        assert by_name[n]["solids"] == 0 and by_name[n]["shells"] == 1, n
    surface = trimesh.Trimesh(fmap.vertices, fmap.faces, process=False)
    for n in expected - {"mold", "body D1 LED_0603_1608Metric"}:
        v = np.asarray(by_name[n]["vertices"])
        t = np.asarray(by_name[n]["triangles"])
        grids = by_name[n]["grids"]
        # every face within STEP_TOL of the formed mesh: the B-spline ones on their (u, v)
        # grid, planar pieces (exact) at their tessellation's vertices and centres
        samples = np.vstack([v] + [np.reshape(g, (-1, 3)) for g in grids]
                            + ([] if grids else [v[t].mean(axis=1)]))
        assert _on_surface(surface, samples).max() < STEP_TOL, n
    # the body: the footprint's outline area x its height
    from shapely.geometry import Polygon
    from ImoldWorkbench.objects.component_geometry import placed_footprint
    placed = placed_footprint(led)
    fp = placed.footprint
    vol = Polygon(placed.body).area * led.BodyHeight.Value
    assert by_name["body D1 LED_0603_1608Metric"]["volume"] == pytest.approx(vol, rel=1e-6)
    assert led.BodyHeight.Value == pytest.approx(fp.body_height)
    for trace in traces:
        rec = [r for n, r in by_name.items() if n.startswith("trace %s" % trace.Label)][0]
        pts2, _closed = sheet_polyline(trace)
        width = trace.Width.Value
        ribbon = _ribbon_mesh(rec)
        # its area: the printed polygon's, stretched triangle by triangle (shapely clipping)
        assert ribbon.area == pytest.approx(_formed_area(fmap, pts2, width), rel=5e-3)
        wire = _wire_points(trace.Shape)
        # the Trace's 3D wire lies on the exported ribbon
        assert _on_surface(ribbon, wire).max() < 0.01, trace.Label
        # the ribbon's outline: split at the mapped corners of the printed polygon's ends
        loop = _chain(rec["boundary"])
        left2, right2 = _sides_2d(pts2, width)
        corners = fmap.to_3d(np.array([left2[0], left2[-1], right2[-1], right2[0]]))
        at = [int(np.argmin(np.linalg.norm(loop - c, axis=1))) for c in corners]
        assert max(np.linalg.norm(loop[i] - c) for i, c in zip(at, corners)) < 1e-6
        k = np.roll(np.arange(len(loop)), -min(at))
        loop = loop[k]
        at = sorted((i - min(at)) % len(loop) for i in at)
        closed = np.vstack([loop, loop[:1]])
        chains = [closed[at[j]:(at[j + 1] if j < 3 else len(closed) - 1) + 1] for j in range(4)]
        lengths = [np.linalg.norm(np.diff(c, axis=0), axis=1).sum() for c in chains]
        long_ = sorted(range(4), key=lambda j: -lengths[j])[:2]
        a, b = chains[long_[0]], chains[long_[1]]
        if np.linalg.norm(a[0] - b[0]) > np.linalg.norm(a[0] - b[-1]):
            b = b[::-1]
        # the centre line's length: the mean of the two long edges' (exact for offset curves
        # on a plane; a pointwise mean of the edges cuts the corners where the part bends)
        length = 0.5 * (lengths[long_[0]] + lengths[long_[1]])
        assert length == pytest.approx(trace.Length3D.Value, rel=1e-3), trace.Label
        # pre-distorted artwork: the printed polygon's sides mapped through the forming map are
        # the ribbon's long edges, and their mid-curve is the Trace's 3D wire
        l3, r3 = _dense_map(fmap, left2), _dense_map(fmap, right2)
        edge_a, edge_b = np.vstack([a, b])[:-1], np.vstack([a, b])[1:]
        assert _seg_distance(np.vstack([l3, r3]), edge_a, edge_b).max() < 0.01, trace.Label
        mid3 = fmap.to_3d(0.5 * (_resample2(left2, 2000) + _resample2(right2, 2000)))
        assert _seg_distance(mid3, wire[:-1], wire[1:]).max() < 0.01, trace.Label


def _ribbon_mesh(rec):
    """The exported ribbon as one triangle mesh: each B-spline face's (u, v) sample grid (a
    tessellation would cut across their C0 knot lines, the creases of the formed mesh) and
    each planar face's tessellation (exact)."""
    import trimesh
    verts, tris, base = [], [], 0
    for g in rec["grids"]:
        g = np.asarray(g)
        nu, nv = g.shape[:2]
        i = (np.arange(nu - 1)[:, None] * nv + np.arange(nv - 1)[None, :]).ravel()
        tris.append(base + np.vstack([np.column_stack([i, i + nv, i + nv + 1]),
                                      np.column_stack([i, i + nv + 1, i + 1])]))
        verts.append(g.reshape(-1, 3))
        base += nu * nv
    for fv, ft in rec["planar"]:
        verts.append(np.asarray(fv, dtype=float).reshape(-1, 3))
        tris.append(base + np.asarray(ft, dtype=np.int64).reshape(-1, 3))
        base += len(fv)
    assert len(rec["grids"]) + len(rec["planar"]) == rec["faces"]
    return trimesh.Trimesh(np.vstack(verts), np.vstack(tris), process=False)


def _formed_area(fmap, pts2, width):
    """Area on the formed part of the printed polygon (shapely mitred buffer of the centre
    line, flat ends): its part in each substrate triangle times that triangle's areal
    stretch."""
    from shapely.geometry import LineString, Polygon
    from shapely.strtree import STRtree
    poly = LineString(pts2).buffer(0.5 * width, cap_style=2, join_style=2, mitre_limit=10)
    tris = [Polygon(t) for t in fmap.uv[fmap.faces]]
    ratio = fmap.areas_3d() / np.abs(fmap.areas_2d())
    hits = STRtree(tris).query(poly)
    return sum(poly.intersection(tris[int(i)]).area * ratio[int(i)] for i in hits)


def _wire_points(shape):
    """The ordered vertices (k,3) of a polyline shape."""
    wire = shape.Wires[0] if shape.ShapeType != "Wire" else shape
    return np.array([tuple(v.Point) for v in wire.OrderedVertexes])


def _resample2(poly, n):
    """Per-segment-fraction samples of a 2D side polyline, n per segment (sides of a strip
    have the same number of vertices, so equal fractions pair the two sides)."""
    out = [a + np.linspace(0, 1, n, endpoint=False)[:, None] * (b - a)
           for a, b in zip(poly[:-1], poly[1:])]
    return np.vstack(out + [poly[-1:]])


def test_wires_option_gives_the_traces_3d_wires(design, out_dir):
    from ImoldWorkbench.app.export_step import formed_circuit_shapes, write_step
    from ImoldWorkbench.objects.formed_circuit import step_items_from_document
    doc, setup, traces, _led = design
    fmap, items, comps = step_items_from_document(setup)
    shapes = dict(formed_circuit_shapes(fmap, items, [], ribbons=False))
    assert set(shapes) == {"trace Arc", "trace Over", "trace Feed (net /LED1)"}
    for t in traces:
        name = [n for n in shapes if n.startswith("trace " + t.Label)][0]
        got, want = _wire_points(shapes[name]), _wire_points(t.Shape)
        assert shapes[name].ShapeType == "Wire" and got.shape == want.shape
        assert np.abs(got - want).max() < 1e-6
    step = write_step(os.path.join(out_dir, "wires.step"), list(shapes.items()))
    back = _read_back(step, out_dir)
    assert sorted(r["name"] for r in back["items"]) == sorted(shapes)
    assert all(r["faces"] == 0 and r["edges"] for r in back["items"])


def test_bad_inputs_are_named(design, out_dir):
    from ImoldWorkbench.app.atomic_write import WriteError
    from ImoldWorkbench.app.export_step import formed_circuit_shapes, write_step
    from ImoldWorkbench.objects.formed_circuit import step_items_from_document
    _doc, setup, _traces, _led = design
    fmap, items, comps = step_items_from_document(setup)
    with pytest.raises(ValueError, match="no traces and no components"):
        formed_circuit_shapes(fmap, [], [])
    off = {"name": "Escape", "net": "", "points2d": np.array([(0.0, 0.0), (80.0, 0.0)]),
           "width": 0.5}
    with pytest.raises(ValueError, match="trace Escape leaves the sheet"):
        formed_circuit_shapes(fmap, [off], [])
    with pytest.raises(ValueError, match="trace Thin: width must be > 0"):
        formed_circuit_shapes(fmap, [dict(off, name="Thin", width=0.0)], [])
    shapes = formed_circuit_shapes(fmap, items[:1], [])
    with pytest.raises(WriteError, match="does not exist"):
        write_step(os.path.join(out_dir, "missing", "x.step"), shapes)
    target = os.path.join(out_dir, "kept.step")
    with open(target, "w") as fh:
        fh.write("keep me")
    os.chmod(target, 0o444)
    try:
        with pytest.raises(WriteError, match="read-only"):
            write_step(target, shapes)
    finally:
        os.chmod(target, 0o644)
    with open(target) as fh:
        assert fh.read() == "keep me"
    assert not [n for n in os.listdir(out_dir) if n.startswith(".imold-")]


def _system_numpy():
    """numpy's version in FreeCAD's own interpreter, asked separately (1.24 on Debian 12's
    FreeCAD 0.20.2, 2.x on FreeCAD 1.0)."""
    return subprocess.run([SYSTEM_PYTHON, "-c", "import numpy; print(numpy.__version__)"],
                          capture_output=True, text=True, check=True).stdout.strip()


@pytest.mark.parametrize("extra", [0, 100])
def test_export_under_freecadcmd_and_its_time(out_dir, extra):
    """The export in FreeCAD's own interpreter (freecadcmd, its own numpy); with 100 extra
    traces for the timing reported in the test output."""
    script = os.path.join(out_dir, "imold_step_probe_%d.py" % extra)
    with open(script, "w") as fh:
        fh.write(PROBE % {"repo": REPO, "design": DESIGN})
    env = {"IMOLD_PROBE_EXTRA": str(extra), "IMOLD_PROBE_STEP": os.path.join(out_dir, "p.step"),
           "IMOLD_PROBE_JSON": os.path.join(out_dir, "probe.json")}
    t0 = time.perf_counter()
    r = run_freecadcmd([script], cwd=out_dir, env=env)
    with open(env["IMOLD_PROBE_JSON"]) as fh:
        res = json.load(fh)
    assert r.returncode == 0 and res["ok"], (res.get("error"), r.stderr[-2000:])
    assert res["traces"] == 3 + extra and res["numpy"] == _system_numpy()
    sys.stdout.write("\nfreecadcmd STEP export, %d traces: shapes %.2f s, write %.2f s, %d faces "
                     "(process %.1f s)\n" % (res["traces"], res["build_s"], res["write_s"],
                                             res["faces"], time.perf_counter() - t0))
    assert os.path.getsize(env["IMOLD_PROBE_STEP"]) > 0
