"""The 2D exporters read back by second, independent readers: DXF by ezdxf (layers, closed
polylines, hatches, extents, units; the conductor rebuilt from the file covers every centre line
and has the analytic area), Gerber by gerbonara (attributes, format, and the same polygons as the
DXF within 1e-3 mm: areas, bounds, point-in-polygon), SVG by xml.etree, the PDF by poppler
(pdfinfo page size, pdftotext title block, pdftoppm raster: colours where the layers are; the PNG
is kept in tests/out/test_exporters/), the CSV files by the csv module. All-or-nothing: a write
cut short (a file-size limit in a fresh process, a fault injected mid-export) leaves no partial
file and no temporary; an unwritable folder gives WriteError naming it.
"""

import csv
import io
import math
import os
import shutil
import subprocess
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from shapely.geometry import LineString, Point, Polygon

from ImoldWorkbench.app import (atomic_write, export_dxf, export_gerber, export_pdf,
                                export_placement, export_svg)
from ImoldWorkbench.app import print_geometry as pg
from conftest import REPO, VENV_PYTHON
from print_designs import OUTLINE, build, sample_design

TOL = 1e-3          # mm: Gerber vs DXF


@pytest.fixture(scope="module")
def design():
    return sample_design()


@pytest.fixture(scope="module")
def layers(design):
    return build(design)


@pytest.fixture(scope="module")
def files(layers, tmp_path_factory):
    d = str(tmp_path_factory.mktemp("export"))
    paths = {"dxf": export_dxf.write_dxf(layers, os.path.join(d, "p.dxf")),
             "svg": export_svg.write_svg(layers, os.path.join(d, "p.svg")),
             "gbr": export_gerber.write_gerbers(layers, d, "p", include_empty=True)}
    return paths


def _xor(rings):
    """Even-odd fill of closed rings: independent of their orientation or order."""
    geom = Polygon()
    for ring in rings:
        geom = geom.symmetric_difference(Polygon(ring))
    return geom


# ------------------------------------------------------------------------ DXF

@pytest.fixture(scope="module")
def dxf(files):
    import ezdxf
    return ezdxf.readfile(files["dxf"])


def _dxf_rings(doc, layer):
    return [np.array([(v[0], v[1]) for v in e.get_points("xy")])
            for e in doc.modelspace().query('LWPOLYLINE[layer=="%s"]' % layer)]


def test_dxf_header_layers_and_entities(dxf, layers):
    assert dxf.header["$INSUNITS"] == 4 and dxf.header["$MEASUREMENT"] == 1
    assert set(pg.LAYER_NAMES) <= {layer.dxf.name for layer in dxf.layers}
    msp = dxf.modelspace()
    for name in pg.LAYER_NAMES:
        polys = msp.query('LWPOLYLINE[layer=="%s"]' % name)
        assert all(p.closed for p in polys)
        assert len(polys) == sum(1 + len(h) for _e, h in layers[name]), name
        hatches = msp.query('HATCH[layer=="%s"]' % name)
        assert len(hatches) == (0 if name == "outline" else len(layers[name])), name
        for h in hatches:
            assert h.dxf.solid_fill == 1
    holed = msp.query('HATCH[layer=="conductor"]')
    assert sorted(len(h.paths) for h in holed) == [1] * 7 + [2]      # the loop has its hole


def test_dxf_extents_equal_the_geometry(dxf, layers):
    for name in pg.LAYER_NAMES:
        rings = _dxf_rings(dxf, name)
        if not rings:
            continue
        pts = np.vstack(rings)
        got = (pts[:, 0].min(), pts[:, 1].min(), pts[:, 0].max(), pts[:, 1].max())
        assert got == pytest.approx(layers.bounds(name), abs=1e-6), name
    ext = [dxf.header["$EXTMIN"], dxf.header["$EXTMAX"]]
    assert (ext[0][0], ext[0][1], ext[1][0], ext[1][1]) == pytest.approx(layers.bounds(),
                                                                       abs=1e-6)


def test_dxf_conductor_has_the_analytic_area_and_covers_the_centre_lines(dxf, design):
    # both conductor passes: the first, and the bridge over the crossing's dielectric
    geom = _xor(_dxf_rings(dxf, "conductor")).union(_xor(_dxf_rings(dxf, "bridges")))
    assert geom.area == pytest.approx(design["conductor_area"], rel=0.005)
    for t in design["traces"]:
        assert geom.covers(LineString(t["points"])), t["name"]
    for p in design["pads"]:
        assert geom.covers(Polygon(p["polygon"]))
    assert _xor(_dxf_rings(dxf, "dielectric")).area == pytest.approx(design["dielectric_area"],
                                                                    rel=0.005)


# ------------------------------------------------------------------------ Gerber

@pytest.fixture(scope="module")
def gerbers(files):
    from gerbonara import GerberFile
    return {os.path.basename(p)[2:-4]: (GerberFile.open(p), open(p).read()) for p in
            files["gbr"]}


def _gerber_geometry(gf):
    """Dark regions added and clear regions cut, in file order (the Gerber image model)."""
    from gerbonara.graphic_objects import Region
    geom = Polygon()
    for obj in gf.objects:
        assert isinstance(obj, Region)
        poly = Polygon(obj.outline)
        geom = geom.union(poly) if obj.polarity_dark else geom.difference(poly)
    return geom


def test_gerber_attributes_and_format(gerbers):
    assert set(gerbers) == set(pg.LAYER_NAMES)
    for name, (gf, text) in gerbers.items():
        ff = export_gerber.FILE_FUNCTION[name]
        assert gf.file_attrs[".FileFunction"] == tuple(ff.split(","))
        assert gf.file_attrs[".FilePolarity"] == ("Positive",)
        assert "%%TF.FileFunction,%s*%%" % ff in text
        assert "%MOMM*%" in text and "%FSLAX36Y36*%" in text
        assert text.rstrip().endswith("M02*")
        assert gf.import_settings.number_format == (3, 6)
        if name not in ("outline",) and "G36*" in text:
            ta = "%%TA.AperFunction,%s*%%" % export_gerber.APER_FUNCTION[name]
            assert text.index(ta) < text.index("G36*")
    assert "%LPC*%" in gerbers["conductor"][1]                 # the loop's hole
    assert gerbers["conductor"][1].count("G36*") == 9          # 8 polygons + 1 hole
    assert gerbers["bridges"][1].count("G36*") == 1


def test_gerber_polygons_equal_the_dxf(gerbers, dxf, layers, design):
    rng = np.random.default_rng(7)
    for name in pg.LAYER_NAMES:
        if name == "outline":
            continue
        gf = gerbers[name][0]
        ref = _xor(_dxf_rings(dxf, name))
        got = _gerber_geometry(gf)
        if ref.is_empty:
            assert got.is_empty, name
            continue
        perimeter = ref.length
        assert got.area == pytest.approx(ref.area, abs=TOL * perimeter), name
        assert got.bounds == pytest.approx(ref.bounds, abs=TOL), name
        assert got.symmetric_difference(ref).area <= TOL * perimeter, name
        x0, y0, x1, y1 = ref.bounds
        samples = np.column_stack([rng.uniform(x0 - 1, x1 + 1, 3000),
                                   rng.uniform(y0 - 1, y1 + 1, 3000)])
        if name == "conductor":             # and points on every centre line
            for t in design["traces"]:
                line = LineString(t["points"])
                samples = np.vstack([samples, [line.interpolate(f, normalized=True).coords[0]
                                               for f in np.linspace(0, 1, 50)]])
        boundary = ref.boundary
        inside = 0
        for x, y in samples:
            p = Point(x, y)
            if boundary.distance(p) < TOL:
                continue
            assert got.contains(p) == ref.contains(p), (name, x, y)
            inside += ref.contains(p)
        assert inside > 0 or name != "conductor"
    assert _gerber_geometry(gerbers["conductor"][0]).contains(Point(50, -40))   # the island
    assert not _gerber_geometry(gerbers["conductor"][0]).contains(Point(45, -45))


def test_gerber_outline_is_the_profile(gerbers, layers):
    gf, text = gerbers["outline"]
    assert "%TA.AperFunction,Profile*%" in text
    segs = [(o.x1, o.y1, o.x2, o.y2) for o in gf.objects]
    assert len(segs) == 4
    ring = layers.outline
    for k, (x1, y1, x2, y2) in enumerate(segs):
        assert (x1, y1) == pytest.approx(tuple(ring[k]), abs=TOL)
        assert (x2, y2) == pytest.approx(tuple(ring[(k + 1) % 4]), abs=TOL)


def test_gerber_wide_sheet_uses_more_integer_digits():
    big = pg.build_print_layers(outline=[(0, 0), (1200, 0), (1200, 800), (0, 800)])
    text = export_gerber.gerber_text(big, "outline")
    assert "%FSLAX46Y46*%" in text and "X1200000000Y0D01*" in text
    with pytest.raises(ValueError, match="unknown print layer 'copper'"):
        export_gerber.gerber_text(big, "copper")


# ------------------------------------------------------------------------ SVG

def test_svg_structure(files, layers):
    root = ET.parse(files["svg"]).getroot()
    ns = {"s": export_svg.SVG_NS}
    ink = "{%s}" % export_svg.INKSCAPE_NS
    assert root.get("width").endswith("mm") and root.get("height").endswith("mm")
    vb = [float(v) for v in root.get("viewBox").split()]
    x0, y0, x1, y1 = layers.bounds()
    assert vb == pytest.approx([x0 - 5, -y1 - 5, x1 - x0 + 10, y1 - y0 + 10], abs=1e-6)
    assert float(root.get("width")[:-2]) == pytest.approx(vb[2], abs=1e-6)
    groups = root.findall("s:g", ns)
    assert [g.get("id") for g in groups] == list(pg.LAYER_NAMES)
    for g in groups:
        name = g.get("id")
        assert g.get(ink + "label") == pg.LAYER_STYLE[name]["title"]
        assert g.get(ink + "groupmode") == "layer"
        paths = g.findall("s:path", ns)
        assert len(paths) == len(layers[name]), name
        if name != "outline":
            assert g.get("fill-rule") == "evenodd"
        for path, (ext, holes) in zip(paths, layers[name]):
            d = path.get("d")
            assert d.count("M") == 1 + len(holes)
            first = [float(v) for v in d[1:].split(" L")[0].split()]
            assert first == pytest.approx([ext[0][0], -ext[0][1]], abs=1e-6)   # y flipped


# ------------------------------------------------------------------------ PDF

def _tool(name):
    exe = shutil.which(name)
    if exe is None:
        pytest.fail("%s is missing (apt-get install poppler-utils; tools/install.sh)" % name)
    return exe


def test_pdf_proof_sheet(layers, out_dir):
    path = export_pdf.write_pdf(layers, os.path.join(out_dir, "proof.pdf"), part="Demo part",
                                material="PC Makrofol", alpha=0.3, date="2026-12-15")
    lay = export_pdf.proof_layout(layers)
    assert lay["reduction"] == 1.0 and lay["paper"] == "A3"
    info = subprocess.run([_tool("pdfinfo"), path], capture_output=True, text=True).stdout
    size = [ln for ln in info.splitlines() if ln.startswith("Page size:")][0].split()
    assert float(size[2]) / export_pdf.MM == pytest.approx(lay["page_mm"][0], abs=0.01)
    assert float(size[4]) / export_pdf.MM == pytest.approx(lay["page_mm"][1], abs=0.01)
    text = subprocess.run([_tool("pdftotext"), "-layout", path, "-"], capture_output=True,
                          text=True).stdout
    for needle in ("Demo part", "PC Makrofol, alpha 0.3", "2026-12-15", "200.0 x 150.0 mm",
                   "100 mm check line", "SCALE 1:1", "1:1 on A3"):
        assert needle in text, needle
    for name in pg.LAYER_NAMES:
        assert pg.LAYER_STYLE[name]["title"] in text
    dpi = 100
    subprocess.run([_tool("pdftoppm"), "-r", str(dpi), "-png", "-singlefile", path,
                    os.path.join(out_dir, "proof")], check=True)
    png = os.path.join(out_dir, "proof.png")
    from PIL import Image
    img = np.asarray(Image.open(png).convert("RGB")).astype(int)
    (ox, oy), b = lay["origin_mm"], lay["bounds"]
    ph = lay["page_mm"][1]

    def pixel(x, y):      # sheet mm -> the PNG's pixel (rows from the top)
        px = (ox + x - b[0]) / 25.4 * dpi
        py = (ph - (oy + y - b[1])) / 25.4 * dpi
        return img[int(round(py)), int(round(px))]
    white = pixel(0.0, 0.0)
    assert white.min() > 245                                   # bare sheet
    copper = pixel(-60.0, 20.0)                                # on trace L (1 mm wide)
    assert copper[0] > copper[1] > copper[2] and copper[2] < 200, copper
    assert pixel(50.0, -45.0).min() > 245                      # the loop's hole
    struct = pixel(56.0, 20.0)                                 # the structural dot
    assert struct[2] > struct[1] and struct[0] > struct[1], struct
    fid = pixel(95.0, 70.0)
    assert fid[0] > 150 and fid[1] < 100, fid


def test_pdf_scaled_when_the_sheet_exceeds_a0(tmp_path):
    big = pg.build_print_layers(outline=[(0, 0), (1500, 0), (1500, 1000), (0, 1000)])
    lay = export_pdf.proof_layout(big)
    assert lay["paper"] == "A0" and lay["reduction"] == 1.5
    assert export_pdf.proof_layout(big, paper="fit")["reduction"] == 1.0
    path = export_pdf.write_pdf(big, str(tmp_path / "big.pdf"), part="big")
    text = subprocess.run([_tool("pdftotext"), path, "-"], capture_output=True,
                          text=True).stdout
    assert "SCALE 1:1.5 - NOT 1:1" in text and "drawn 66.7 mm at 1:1.5" in text
    with pytest.raises(ValueError, match="unknown paper 'B5'"):
        export_pdf.proof_layout(big, paper="B5")
    # the same bytes for the same input (no time stamp inside)
    assert export_pdf.pdf_bytes(big, date="2026-01-01") == export_pdf.pdf_bytes(
        big, date="2026-01-01")


# ------------------------------------------------------------------------ CSV

COMPONENTS = [{"ref": "U10", "value": "LED", "package": "LED_0603", "x": 50, "y": 20,
               "rotation": -90},
              {"ref": "U2", "value": "10k, 1%", "package": "R_0402", "x": -12.34567,
               "y": 0.5, "rotation": 450.0, "side": "bottom"},
              {"ref": "C1", "value": "100n", "package": "C_0603", "x": 0, "y": 0}]


def test_placement_csv(tmp_path):
    path = export_placement.write_placement(COMPONENTS, str(tmp_path / "p-pos.csv"))
    rows = list(csv.reader(open(path, newline="")))
    assert rows[0] == ["Ref", "Val", "Package", "PosX", "PosY", "Rot", "Side"]
    assert [r[0] for r in rows[1:]] == ["C1", "U2", "U10"]           # natural order
    assert rows[2] == ["U2", "10k, 1%", "R_0402", "-12.3457", "0.5000", "90.0000", "bottom"]
    assert rows[3][3:] == ["50.0000", "20.0000", "270.0000", "top"]
    assert rows[1][5] == "0.0000"
    for bad, msg in [({"ref": "", "x": 0, "y": 0}, "component 1 has no reference"),
                     ({"ref": "R1", "x": float("nan"), "y": 0}, "component R1 x is not finite"),
                     ({"ref": "R1", "x": 0, "y": 0, "side": "left"}, "side must be top or"),
                     ({"ref": "R1", "x": 0, "y": "a"}, "component R1 y is not a number")]:
        with pytest.raises(ValueError, match=msg):
            export_placement.placement_csv([bad])
    with pytest.raises(ValueError, match="R1 is used twice"):
        export_placement.placement_csv([{"ref": "R1", "x": 0, "y": 0}] * 2)


def test_dispense_csv(layers, design, tmp_path):
    path = export_placement.write_dispense(layers, str(tmp_path / "d.csv"),
                                           heights={"structural": 0.2})
    rows = list(csv.DictReader(open(path, newline="")))
    assert list(rows[0]) == list(export_placement.DISPENSE_COLUMNS)
    assert [r["Id"] for r in rows] == ["CA1", "CA2", "SA1"]
    assert [r["Kind"] for r in rows] == ["conductive", "conductive", "structural"]
    dots = design["conductive_dots"] + design["structural_dots"]
    for r, d in zip(rows, dots):
        assert float(r["PosX_mm"]) == d["x"] and float(r["PosY_mm"]) == d["y"]
        area = math.pi * d["diameter"] ** 2 / 4
        assert float(r["Area_mm2"]) == pytest.approx(area, abs=1e-6)
        h = 0.2 if r["Kind"] == "structural" else export_placement.DOT_HEIGHT["conductive"]
        assert float(r["Volume_mm3"]) == pytest.approx(area * h, abs=1e-6)
        assert r["Ref"] == d["ref"] and r["Pad"] == d.get("pad", "")
    with pytest.raises(ValueError, match="conductive dot height must be positive"):
        export_placement.dispense_csv(layers, heights={"conductive": 0})


# ------------------------------------------------------------------------ all or nothing

def _stage_all(out, layers, folder):
    export_dxf.stage_dxf(out, layers, os.path.join(folder, "p.dxf"))
    export_svg.stage_svg(out, layers, os.path.join(folder, "p.svg"))
    export_gerber.stage_gerbers(out, layers, folder, "p")
    export_placement.stage_placement(out, COMPONENTS, os.path.join(folder, "p-pos.csv"))
    export_placement.stage_dispense(out, layers, os.path.join(folder, "p-dispense.csv"))
    export_pdf.stage_pdf(out, layers, os.path.join(folder, "p.pdf"))


def test_export_fails_midway_and_leaves_the_folder_as_it_was(layers, tmp_path, monkeypatch):
    keep = tmp_path / "p.svg"
    keep.write_text("previous")
    real = atomic_write._fsync_file
    seen = []

    def disk_full(path):
        seen.append(path)
        if path.endswith(".csv"):             # after the DXF, SVG and Gerber files
            raise OSError(28, "No space left on device")
        real(path)
    monkeypatch.setattr(atomic_write, "_fsync_file", disk_full)
    with pytest.raises(atomic_write.WriteError) as err:
        with atomic_write.StagedOutputs() as out:
            _stage_all(out, layers, str(tmp_path))
            out.commit()
    assert "p-pos.csv" in str(err.value) and "No space left on device" in str(err.value)
    assert len(seen) > 5                                       # several were written first
    assert sorted(os.listdir(tmp_path)) == ["p.svg"] and keep.read_text() == "previous"
    monkeypatch.setattr(atomic_write, "_fsync_file", real)
    with atomic_write.StagedOutputs() as out:
        _stage_all(out, layers, str(tmp_path))
        out.commit()
    assert len(os.listdir(tmp_path)) == 12 and keep.read_text() != "previous"


CUT_SHORT = r"""
import os, resource, signal, sys
sys.path.insert(0, sys.argv[2]); sys.path.insert(0, os.path.join(sys.argv[2], "tests"))
from print_designs import OUTLINE
from ImoldWorkbench.app import print_geometry as pg, export_dxf, export_gerber
from ImoldWorkbench.app.atomic_write import WriteError
traces = [{"name": "T%d" % i, "net": "N%d" % i, "width": 0.5,
           "points": [(-90 + 0.3 * i, -60), (-90 + 0.3 * i, 60)]} for i in range(400)]
layers = pg.build_print_layers(traces=[t for t in traces[::2]], outline=OUTLINE)
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
resource.setrlimit(resource.RLIMIT_FSIZE, (20000, 20000))
for write in (lambda: export_dxf.write_dxf(layers, os.path.join(sys.argv[1], "cut.dxf")),
              lambda: export_gerber.write_gerbers(layers, sys.argv[1], "cut")):
    try:
        write()
        print("written")
    except WriteError as exc:
        print("WriteError:", exc)
"""


def test_write_cut_short_by_a_file_size_limit(tmp_path):
    r = subprocess.run([VENV_PYTHON, "-c", CUT_SHORT, str(tmp_path), REPO], capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    lines = r.stdout.strip().splitlines()
    assert len(lines) == 2 and all(ln.startswith("WriteError: cannot write ") for ln in lines)
    assert "cut.dxf" in lines[0] and "File too large" in lines[0]
    assert "cut-conductor.gbr" in lines[1]
    assert os.listdir(tmp_path) == []                          # nothing partial, no temporary


@pytest.fixture
def unwritable(tmp_path):
    """A folder this process cannot write into: read-only permissions, or (as root, who may
    write anyway) a read-only tmpfs; skipped with the reason if neither can be had."""
    folder = tmp_path / "ro"
    folder.mkdir()
    if os.geteuid() != 0:
        folder.chmod(0o555)
        yield str(folder)
        folder.chmod(0o755)
        return
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "ro,size=64k", "tmpfs", str(folder)],
                       capture_output=True, text=True)
    if r.returncode != 0:
        pytest.skip("cannot mount a read-only tmpfs here: %s" % r.stderr.strip())
    try:
        yield str(folder)
    finally:
        subprocess.run(["umount", str(folder)], check=False)


def test_unwritable_folder_is_named(layers, unwritable):
    for write in (lambda: export_dxf.write_dxf(layers, os.path.join(unwritable, "p.dxf")),
                  lambda: export_gerber.write_gerbers(layers, unwritable, "p"),
                  lambda: export_svg.write_svg(layers, os.path.join(unwritable, "p.svg")),
                  lambda: export_pdf.write_pdf(layers, os.path.join(unwritable, "p.pdf")),
                  lambda: export_placement.write_dispense(layers,
                                                          os.path.join(unwritable, "d.csv"))):
        with pytest.raises(atomic_write.WriteError) as err:
            write()
        assert "its folder %s is not writable" % unwritable in str(err.value)
    assert os.listdir(unwritable) == []


def test_empty_design_exports_outline_and_marks(tmp_path):
    empty = pg.build_print_layers(outline=OUTLINE)
    paths = export_gerber.write_gerbers(empty, str(tmp_path), "e")
    assert sorted(os.path.basename(p) for p in paths) == ["e-fiducials.gbr", "e-outline.gbr"]
    import ezdxf
    doc = ezdxf.readfile(export_dxf.write_dxf(empty, str(tmp_path / "e.dxf")))
    assert len(doc.modelspace().query("LWPOLYLINE")) == 5
    root = ET.parse(export_svg.write_svg(empty, str(tmp_path / "e.svg"))).getroot()
    assert len(root.findall(".//{%s}path" % export_svg.SVG_NS)) == 5
    export_pdf.write_pdf(empty, str(tmp_path / "e.pdf"))
    rows = list(csv.reader(io.StringIO(export_placement.dispense_csv(empty))))
    assert rows == [list(export_placement.DISPENSE_COLUMNS)]
