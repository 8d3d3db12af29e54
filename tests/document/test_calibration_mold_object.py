"""The parametric CalibrationMold object: sizes as properties with tooltips, edits rebuild the
solid (volumes against the frustum / dome formulas written here), a refused size keeps the
last solid and says why in one line, undo, the user's placement, and save + reopen in a fresh
FreeCAD process."""

import json
import math
import os

import pytest

from conftest import run_system_python


def _frustum(a, b, h):
    return h / 3.0 * (a * a + a * b + b * b)


def _cap(r, h):
    rs = (r * r + h * h) / (2 * h)
    return math.pi * h * h * (3 * rs - h) / 3.0


def _volume(kind, plate=200.0, thick=6.0, draft=15.0, bumps=True, r=5.0, h=2.5, **feat):
    """Solid volume (mm^3): drafted plate + feature + three bump caps."""
    top = plate - 2 * thick * math.tan(math.radians(draft))
    v = _frustum(plate, top, thick)
    if kind == "pyramid":
        v += _frustum(feat["base"], feat["top"], feat["height"])
    else:
        v += 2.0 / 3.0 * math.pi * feat["radius"] ** 3
    return v + (3 * _cap(r, h) if bumps else 0.0)


@pytest.fixture
def doc(freecad):
    d = freecad.newDocument("CalibMoldObject")
    d.UndoMode = 1
    yield d
    freecad.closeDocument(d.Name)


def test_sizes_are_properties_and_edits_rebuild_the_solid(doc):
    from ImoldWorkbench import api_calibration as cal
    from ImoldWorkbench.objects import object_types
    m = cal.make_calibration_mold("pyramid", doc=doc, base=80, top=30, height=20)
    obj = m.document_object
    assert object_types.type_of(obj) == object_types.CALIBRATION_MOLD
    assert obj.TypeId == "Part::FeaturePython" and obj.Kind == "pyramid"
    assert (obj.Base.Value, obj.Top.Value, obj.Height.Value) == (80.0, 30.0, 20.0)
    assert obj.Shape.Volume == pytest.approx(_volume("pyramid", base=80, top=30, height=20),
                                             rel=1e-6)
    # every size has its tooltip; the hemisphere's radius is hidden on a pyramid
    for prop in ("Kind", "Base", "Top", "Height", "Radius", "Plate", "PlateThickness",
                 "PlateDraft", "Registration", "RegistrationRadius", "RegistrationHeight",
                 "RegistrationInset"):
        assert len(obj.getDocumentationOfProperty(prop)) > 20, prop
    assert "Hidden" in obj.getEditorMode("Radius") and "Hidden" not in obj.getEditorMode("Base")
    obj.Height = 25.0
    obj.Plate = 180.0
    doc.recompute()
    assert obj.Shape.Volume == pytest.approx(
        _volume("pyramid", plate=180, base=80, top=30, height=25), rel=1e-6)
    assert obj.Shape.BoundBox.ZMax == pytest.approx(6 + 25, abs=1e-9)
    assert obj.Shape.BoundBox.XLength == pytest.approx(180, abs=1e-9)
    p = json.loads(obj.CalibrationParameters)
    assert p["height"] == 25.0 and p["plate"] == 180.0 and obj.Status == "OK"
    obj.Kind = "hemisphere"
    obj.Radius = 40.0
    obj.Registration = False
    doc.recompute()
    assert "Hidden" in obj.getEditorMode("Base") and "Hidden" not in obj.getEditorMode("Radius")
    assert obj.CalibrationKind == "hemisphere"
    assert obj.Shape.Volume == pytest.approx(_volume("hemisphere", plate=180, radius=40,
                                                     bumps=False), rel=1e-6)


def test_a_refused_size_keeps_the_solid_and_says_why(doc):
    from ImoldWorkbench import api_calibration as cal
    obj = cal.make_calibration_mold("hemisphere", doc=doc, radius=35, plate=140).document_object
    vol, params = obj.Shape.Volume, obj.CalibrationParameters
    obj.Radius = 90.0                       # does not fit on a 140 mm plate
    doc.recompute()
    assert obj.Status.startswith("ERROR: the hemisphere") and "does not fit" in obj.Status
    assert "Invalid" not in obj.State
    assert obj.Shape.Volume == pytest.approx(vol, rel=1e-12)
    assert obj.CalibrationParameters == params            # still the solid shown
    obj.Radius = 30.0
    doc.recompute()
    assert obj.Status == "OK"
    assert obj.Shape.Volume == pytest.approx(_volume("hemisphere", plate=140, radius=30),
                                             rel=1e-6)


def test_undo_and_placement(doc):
    import FreeCAD
    from ImoldWorkbench import api_calibration as cal
    obj = cal.make_calibration_mold("pyramid", doc=doc).document_object
    v0 = obj.Shape.Volume
    obj.Placement = FreeCAD.Placement(FreeCAD.Vector(300, 0, 0), FreeCAD.Rotation())
    doc.openTransaction("taller")
    obj.Height = 40.0
    doc.recompute()
    doc.commitTransaction()
    assert obj.Shape.BoundBox.XMin == pytest.approx(200, abs=1e-9)     # 300 - 100: moved
    assert obj.Shape.BoundBox.ZMax == pytest.approx(46, abs=1e-9)
    doc.undo()
    doc.recompute()
    assert obj.Height.Value == 30.0
    assert obj.Shape.Volume == pytest.approx(v0, rel=1e-9)


def test_saved_and_reopened_stays_parametric(doc, tmp_path):
    from ImoldWorkbench import api_calibration as cal
    obj = cal.make_calibration_mold("pyramid", doc=doc, base=90, top=40).document_object
    path = os.path.join(str(tmp_path), "mold.FCStd")
    doc.saveAs(path)
    code = """
import json, sys, FreeCAD
doc = FreeCAD.openDocument(sys.argv[1])
o = doc.getObject(%r)
out = {"type": o.Proxy.Type, "base": o.Base.Value, "vol0": o.Shape.Volume}
o.Top = 50.0
doc.recompute()
out.update(vol1=o.Shape.Volume, status=o.Status, params=json.loads(o.CalibrationParameters),
           state=list(o.State))
print("RESULT" + json.dumps(out))
""" % obj.Name
    r = run_system_python(code, [path])
    assert r.returncode == 0, r.stderr[-2000:]
    got = json.loads(r.stdout.split("RESULT", 1)[1])
    assert got["type"] == "Imold::CalibrationMold" and got["base"] == 90.0
    assert got["vol0"] == pytest.approx(_volume("pyramid", base=90, top=40, height=30), rel=1e-6)
    assert got["vol1"] == pytest.approx(_volume("pyramid", base=90, top=50, height=30), rel=1e-6)
    assert got["status"] == "OK" and got["params"]["top"] == 50.0
    assert got["state"] == ["Up-to-date"]
