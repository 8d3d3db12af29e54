"""`export` and `info` from the venv and under freecadcmd on a small failing design (the ridge
of test_print_layer): every 2D format plus a manifest with correct sha256; --refuse-failing
writes nothing and exits 1; bad inputs exit 2 with one line and write nothing; the design's
bytes never change; the exported DXF conductor, mapped through the forming map, lands on the
trace's 3D wire.
"""

import hashlib
import json
import os
import subprocess

import numpy as np
import pytest

from conftest import REPO, VENV_PYTHON, run_freecadcmd
from test_print_layer import design  # noqa: F401 (module fixture)

RUNNER = os.path.join(REPO, "ImoldWorkbench", "imold_freecadcmd.py")
TWO_D = "dxf,gbr,svg,pdf,pos,dispense"


def _sha(path):
    with open(path, "rb") as fh:
        return hashlib.sha256(fh.read()).hexdigest()


def _venv(args):
    return subprocess.run([VENV_PYTHON, "-m", "ImoldWorkbench"] + list(args), cwd=REPO,
                          capture_output=True, text=True, timeout=600)


def _check_manifest(folder, manifest):
    m = json.load(open(manifest))
    names = sorted(os.listdir(folder))
    assert sorted(f["name"] for f in m["files"]) == names
    for f in m["files"]:
        assert _sha(f["path"]) == f["sha256"] and os.path.getsize(f["path"]) == f["size"]
    assert m["design_passes"] is False and m["failing"]
    return m, names


@pytest.mark.parametrize("where", ["venv", "freecadcmd"])
def test_export_writes_all_2d_formats_and_manifest(design, tmp_path, where):  # noqa: F811
    path = design[-1]
    before = _sha(path)
    folder, manifest = str(tmp_path / "out"), str(tmp_path / "manifest.json")
    args = ["export", path, "--out", folder, "--formats", TWO_D, "--json", manifest]
    r = _venv(args) if where == "venv" else run_freecadcmd([RUNNER, "--"] + args)
    assert r.returncode == 1, r.stderr            # the straight trace fails
    _m, names = _check_manifest(folder, manifest)
    for ext in (".dxf", ".svg", "-proof.pdf", "-placement.csv", "-dispense.csv",
                "-conductor.gbr", "-outline.gbr"):
        assert any(n.endswith(ext) for n in names), names
    assert _sha(path) == before


def test_refuse_failing_writes_nothing(design, tmp_path):  # noqa: F811
    folder = tmp_path / "out"
    r = _venv(["export", design[-1], "--out", str(folder), "--refuse-failing", "--json",
               str(tmp_path / "m.json")])
    assert r.returncode == 1 and "nothing written" in r.stderr
    assert not folder.exists() and not (tmp_path / "m.json").exists()


def test_bad_inputs_exit_2_one_line(design, tmp_path):  # noqa: F811
    import FreeCAD
    path = design[-1]
    data = open(path, "rb").read()
    trunc = tmp_path / "trunc.FCStd"
    trunc.write_bytes(data[: len(data) // 2])
    empty_doc = FreeCAD.newDocument("nosetup")
    empty_doc.addObject("Part::Feature", "Box")
    nosetup = str(tmp_path / "nosetup.FCStd")
    empty_doc.saveAs(nosetup)
    FreeCAD.closeDocument(empty_doc.Name)
    locked = tmp_path / "locked"
    locked.mkdir()
    os.chmod(locked, 0o500)
    cases = [(str(trunc), str(tmp_path / "a")), (nosetup, str(tmp_path / "b")),
             (path, str(trunc / "sub")), (path, str(trunc))]     # a file in the way
    if os.geteuid() != 0:                                          # root writes anywhere
        cases += [(path, str(locked / "sub")), (path, str(locked))]
    for design_path, folder in cases:
        r = _venv(["export", design_path, "--out", folder, "--formats", TWO_D])
        if os.path.isfile(folder):
            assert r.returncode == 2 and open(folder, "rb").read() == data[: len(data) // 2]
            continue
        assert r.returncode == 2, (design_path, folder, r.stderr)
        assert len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr
        assert not os.path.exists(folder) or not os.listdir(folder)
    r = _venv(["export", path, "--out", str(tmp_path / "c"), "--formats", "dxf,nope"])
    assert r.returncode == 2 and "nope" in r.stderr


def test_info_lists_everything_and_leaves_the_file(design, tmp_path):  # noqa: F811
    doc, setup, pl, straight, bad, path = design
    before = _sha(path)
    js = str(tmp_path / "info.json")
    r = _venv(["info", path, "--json", js])
    assert r.returncode == 0, r.stderr
    info = json.load(open(js))
    assert [s["label"] for s in info["setups"]] == [setup.Label]
    assert info["setups"][0]["triangles"] == setup.Triangles
    assert {t["label"]: t["status"] for t in info["traces"]}[straight.Label] == "FAIL"
    assert {c["reference"]: c["status"] for c in info["components"]}["R9"] == "FAIL"
    assert [n["net"] for n in info["nets"]] == ["/LED"]
    assert info["layers"][0]["layers"]["conductor"]["area_mm2"] == pytest.approx(
        pl.ConductorArea, abs=1e-5)
    r = _venv(["check", path])
    assert r.returncode == 1
    assert _sha(path) == before


def test_dxf_conductor_maps_onto_the_trace_wire(design, tmp_path):  # noqa: F811
    import ezdxf
    from shapely.geometry import Point, Polygon
    from shapely.ops import unary_union
    import FreeCAD
    import Part
    from ImoldWorkbench.api import export, get_forming_map
    from ImoldWorkbench.objects.trace import sheet_polyline
    doc, setup, pl, straight, bad, path = design
    files = export(doc, str(tmp_path / "x"), formats=("dxf",))
    dxf = ezdxf.readfile(files[0])
    assert dxf.header["$INSUNITS"] == 4
    polys = [Polygon([tuple(p[:2]) for p in e.get_points()])
             for e in dxf.modelspace().query('LWPOLYLINE[layer=="conductor"]')]
    copper = unary_union(polys)
    pts, _ = sheet_polyline(straight)
    s = np.linspace(0, 1, 200)
    seg = np.cumsum(np.r_[0, np.linalg.norm(np.diff(pts, axis=0), axis=1)])
    samples = np.column_stack([np.interp(s * seg[-1], seg, pts[:, j]) for j in range(2)])
    assert all(copper.buffer(1e-9).contains(Point(*p)) for p in samples)
    fmap = get_forming_map(setup)
    p3 = fmap.to_3d(samples)
    wire = straight.Shape
    dist = [wire.distToShape(Part.Vertex(FreeCAD.Vector(*map(float, q))))[0] for q in p3]
    assert max(dist) < 0.01
