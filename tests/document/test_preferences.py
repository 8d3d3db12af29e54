"""iMold preferences (FreeCAD's parameter group Mod/iMold): precedence explicit > preference >
built-in default, used by api.make_forming_setup and by `map` (venv and freecadcmd), bad stored
values refused by name; and the precision property types (Alpha 0.2143, Tolerance 1e-8), old
files converted with their values."""

import json
import os
import re
import subprocess
import zipfile

import pytest

from conftest import REPO, TESTS, VENV_PYTHON, run_freecadcmd

KEYS = ("DefaultMaterial", "MeshSize", "Margin", "AdaptiveMesh", "TraceStrainLimit",
        "ComponentMaxStrain", "InkFile", "ColorMap", "ColorRangeAuto", "ColorRangeMin",
        "ColorRangeMax")
OUT = os.path.join(TESTS, "out", "test_preferences")
RUNNER = os.path.join(REPO, "ImoldWorkbench", "imold_freecadcmd.py")
OLD_FILE = os.path.join(TESTS, "fixtures", "v0_1_0", "headless.FCStd")


@pytest.fixture
def prefs(freecad, tmp_path, monkeypatch):
    """app.preferences with every iMold key unset (this process only: FreeCAD as a library
    never writes user.cfg) and a user material PC-test (alpha 0.41, 1.0 mm)."""
    monkeypatch.setenv("IMOLD_MATERIALS_FILE", str(tmp_path / "materials.json"))
    from ImoldWorkbench.app import materials, preferences
    materials.save_material("PC-test", 0.41, thickness_mm=1.0, notes="test record")
    grp = freecad.ParamGet(preferences.PARAM_PATH)
    saved = grp.GetContents() or []
    for k in KEYS:
        preferences.reset(k)
    yield preferences
    for k in KEYS:
        preferences.reset(k)
    setter = {"Float": grp.SetFloat, "Boolean": grp.SetBool, "String": grp.SetString,
              "Integer": grp.SetInt, "Unsigned Long": grp.SetUnsigned}
    for kind, name, value in saved:
        if kind in setter:
            setter[kind](name, value)


def test_precedence_explicit_preference_builtin(prefs):
    assert prefs.value("MeshSize") == 2.0 and not prefs.is_set("MeshSize")
    prefs.set_value("MeshSize", 1.5)          # 1.5 is also the first probe's fallback
    assert prefs.is_set("MeshSize") and prefs.value("MeshSize") == 1.5
    assert prefs.value("MeshSize", explicit=3.0) == 3.0
    prefs.set_value("AdaptiveMesh", True)      # stored equal to the built-in: still "set"
    assert prefs.is_set("AdaptiveMesh") and prefs.value("AdaptiveMesh") is True
    prefs.reset("MeshSize")
    assert prefs.value("MeshSize") == 2.0 and not prefs.is_set("MeshSize")


def test_bad_values_refused_and_named(prefs, freecad):
    prefs.set_value("Margin", 12.0)
    for key, bad, words in (("Margin", 0.0, "must be > 0"), ("ColorMap", "Plasma", "not one of"),
                            ("DefaultMaterial", "Unobtainium", "not in the material library"),
                            ("InkFile", "/nonexistent/ink.json", "names no file")):
        with pytest.raises(prefs.PreferenceError, match="preference %s = .*%s" % (key, words)):
            prefs.set_value(key, bad)
    assert prefs.value("Margin") == 12.0       # the refused value was not stored
    # a bad value stored behind the page's back (a macro) is refused when read, by name
    freecad.ParamGet(prefs.PARAM_PATH).SetFloat("MeshSize", -1.0)
    with pytest.raises(prefs.PreferenceError) as err:
        prefs.value("MeshSize")
    msg = str(err.value)
    assert "MeshSize = -1.0 must be > 0" in msg and "Edit > Preferences > iMold" in msg
    assert "\n" not in msg


def test_ink_preferences(prefs, tmp_path):
    from ImoldWorkbench.Solver.ink import example_ink_path, load_ink
    assert prefs.ink_path() == example_ink_path()
    example = load_ink(example_ink_path())
    assert example.example and prefs.trace_strain_limit(example) == 0.35
    prefs.set_value("TraceStrainLimit", 0.2)
    assert prefs.trace_strain_limit(example) == 0.2       # the placeholder gives way
    rec = json.load(open(example_ink_path()))
    rec.update(example=False, strain_limit=0.5, name="Real ink")
    rec["g_table"] = os.path.join(os.path.dirname(example_ink_path()), rec["g_table"]) \
        if isinstance(rec["g_table"], str) else rec["g_table"]
    real = tmp_path / "real_ink.json"
    real.write_text(json.dumps(rec))
    prefs.set_value("InkFile", str(real))
    assert prefs.ink_path() == str(real)
    assert prefs.trace_strain_limit(load_ink(prefs.ink_path())) == 0.5   # the record wins


def test_new_ink_object_takes_the_ink_preferences(prefs, fc_doc, tmp_path):
    from ImoldWorkbench.objects.ink import make_ink
    prefs.set_value("TraceStrainLimit", 0.2)
    assert make_ink(fc_doc, name="A").StrainLimit == pytest.approx(0.2)   # example's placeholder
    assert make_ink(fc_doc, name="B").Example is True
    rec = json.load(open(prefs.ink_path()))
    g = rec["g_table"]
    if isinstance(g, str):
        rec["g_table"] = os.path.join(os.path.dirname(prefs.ink_path()), g)
    rec.update(example=False, strain_limit=0.5, name="Real ink")
    real = tmp_path / "real_ink.json"
    real.write_text(json.dumps(rec))
    prefs.set_value("InkFile", str(real))
    c = make_ink(fc_doc, name="C")
    assert (c.InkName, c.Example) == ("Real ink", False)
    assert c.StrainLimit == pytest.approx(0.5)                           # the record wins
    from ImoldWorkbench.Solver.ink import example_ink_path
    d = make_ink(fc_doc, path=example_ink_path(), name="D")                # explicit path wins
    assert d.Example is True and d.StrainLimit == pytest.approx(0.2)


def test_color_map(prefs):
    assert prefs.color_map() == ("Rainbow", None)
    prefs.set_value("ColorMap", "Viridis")
    prefs.set_value("ColorRangeAuto", False)
    prefs.set_value("ColorRangeMin", 0.9)
    prefs.set_value("ColorRangeMax", 1.6)
    assert prefs.color_map() == ("Viridis", (0.9, 1.6))
    prefs.set_value("ColorRangeMax", 0.5)
    with pytest.raises(prefs.PreferenceError, match="ColorRangeMax = 0.5 must be > ColorRangeMin"):
        prefs.color_map()


def test_new_setup_takes_preferences_and_explicit_wins(prefs, fc_doc):
    from ImoldWorkbench import api
    from fc_molds import add_mold, hemisphere
    mold = add_mold(fc_doc, hemisphere(30.0))
    base = api.make_forming_setup(fc_doc, mold, name="Base")
    assert (base.MeshSize.Value, base.Margin.Value, base.AdaptiveMesh, base.Material) == \
        (2.0, 20.0, True, "PETG")
    for k, v in (("MeshSize", 3.5), ("Margin", 12.5), ("AdaptiveMesh", False),
                 ("DefaultMaterial", "PC-test")):
        prefs.set_value(k, v)
    s = api.make_forming_setup(fc_doc, mold, name="Pref")
    assert (s.MeshSize.Value, s.Margin.Value, s.AdaptiveMesh, s.Material) == \
        (3.5, 12.5, False, "PC-test")
    assert s.Alpha == 0.41 and s.SheetThickness.Value == 1.0     # from the material record
    e = api.make_forming_setup(fc_doc, mold, name="Explicit", mesh_size="4 mm", Margin=30,
                               adaptive_mesh=True, alpha=0.3)
    assert (e.MeshSize.Value, e.Margin.Value, e.AdaptiveMesh) == (4.0, 30.0, True)
    assert e.Alpha == 0.3 and e.Material == "Custom"
    m = api.make_forming_setup(fc_doc, mold, name="Mat", material="PETG")
    assert m.Material == "PETG" and m.Alpha == 0.2143


def test_bad_preference_or_zero_margin_leaves_document_alone(prefs, fc_doc, freecad):
    from ImoldWorkbench import api
    from fc_molds import add_mold, hemisphere
    mold = add_mold(fc_doc, hemisphere(30.0))
    before = [o.Name for o in fc_doc.Objects]
    freecad.ParamGet(prefs.PARAM_PATH).SetFloat("MeshSize", 0.0)
    with pytest.raises(ValueError, match="preference MeshSize = 0.0 must be > 0"):
        api.make_forming_setup(fc_doc, mold)
    prefs.reset("MeshSize")
    with pytest.raises(ValueError, match="Margin = 0.0 must be > 0 when FrameMode is Margin"):
        api.make_forming_setup(fc_doc, mold, margin=0)
    assert [o.Name for o in fc_doc.Objects] == before
    # a free sheet has no clamp frame: its margin is not used, 0 is fine
    s = api.make_forming_setup(fc_doc, mold, margin=0, boundary="free")
    assert s.Margin.Value == 0.0


# ------------------------------------------------------------------------------ CLI

def _user_cfg(folder, floats=(), bools=(), strings=()):
    """A FreeCAD user.cfg holding only the iMold group (XDG_CONFIG_HOME=folder)."""
    entries = "".join('<FCFloat Name="%s" Value="%r"/>' % kv for kv in floats)
    entries += "".join('<FCBool Name="%s" Value="%d"/>' % (k, v) for k, v in bools)
    entries += "".join('<FCText Name="%s">%s</FCText>' % kv for kv in strings)
    os.makedirs(os.path.join(folder, "FreeCAD"), exist_ok=True)
    with open(os.path.join(folder, "FreeCAD", "user.cfg"), "w") as fh:
        fh.write('<?xml version="1.0" encoding="UTF-8" standalone="no" ?>\n<FCParameters>'
                 '<FCParamGroup Name="Root"><FCParamGroup Name="BaseApp"><FCParamGroup '
                 'Name="Preferences"><FCParamGroup Name="Mod"><FCParamGroup Name="iMold">%s'
                 '</FCParamGroup></FCParamGroup></FCParamGroup></FCParamGroup></FCParamGroup>'
                 '</FCParameters>\n' % entries)


@pytest.fixture(scope="module")
def cli_case(freecad):
    import fc_molds
    os.makedirs(OUT, exist_ok=True)
    step = os.path.join(OUT, "hemi.step")
    fc_molds.hemisphere(30.0).exportStep(step)
    cfg = os.path.join(OUT, "config")
    _user_cfg(cfg, floats=[("MeshSize", 6.0), ("Margin", 12.0)], bools=[("AdaptiveMesh", 0)])
    env = dict(os.environ, XDG_CONFIG_HOME=cfg)
    env.pop("IMOLD_MATERIALS_FILE", None)
    return step, env


def _venv_map(step, env, extra, name):
    out = os.path.join(OUT, name + ".FCStd")
    r = subprocess.run([VENV_PYTHON, "-m", "ImoldWorkbench", "map", step, "--out", out,
                        "--json", "-"] + extra, cwd=REPO, env=env, capture_output=True,
                       text=True, timeout=600)
    return r


@pytest.mark.parametrize("runner", ["venv", "freecadcmd"])
def test_map_defaults_come_from_preferences(cli_case, runner):
    step, env = cli_case
    if runner == "venv":
        r = _venv_map(step, env, [], "pref_venv")
    else:
        r = run_freecadcmd([RUNNER, "--", "map", step, "--out",
                            os.path.join(OUT, "pref_fc.FCStd"), "--json", "-"], cwd=OUT,
                           env={"XDG_CONFIG_HOME": env["XDG_CONFIG_HOME"]})
    assert r.returncode == 0, r.stderr
    # (FreeCAD 1.0's freecadcmd may print more after the JSON)
    p = json.JSONDecoder().raw_decode(r.stdout[r.stdout.index("{"):])[0]["parameters"]
    assert (p["MeshSize"], p["Margin"], p["AdaptiveMesh"]) == (6.0, 12.0, False)
    assert p["Alpha"] == 0.2143 and p["SheetThickness"] == 0.75    # built-in: PETG


def test_map_explicit_options_win_over_preferences(cli_case):
    step, env = cli_case
    r = _venv_map(step, env, ["--mesh-size", "5", "--margin", "25"], "explicit")
    assert r.returncode == 0, r.stderr
    p = json.loads(r.stdout)["parameters"]
    assert (p["MeshSize"], p["Margin"], p["AdaptiveMesh"]) == (5.0, 25.0, False)
    # --boundary free with only the preference's margin is not "--margin given"
    r = _venv_map(step, env, ["--mesh-size", "5", "--boundary", "free"], "free")
    assert r.returncode == 0, r.stderr


def test_map_alpha_and_thickness_follow_the_default_material(cli_case):
    step, env = cli_case
    cfg = os.path.join(OUT, "material_config")
    _user_cfg(cfg, strings=[("DefaultMaterial", "PC-cli")])
    mats = os.path.join(OUT, "materials.json")
    with open(mats, "w") as fh:
        json.dump({"materials": [{"name": "PC-cli", "alpha": 0.37, "thickness_mm": 1.25}]}, fh)
    env = dict(env, XDG_CONFIG_HOME=cfg, IMOLD_MATERIALS_FILE=mats)
    r = _venv_map(step, env, ["--mesh-size", "6"], "material")
    assert r.returncode == 0, r.stderr
    p = json.loads(r.stdout)["parameters"]
    assert (p["Alpha"], p["SheetThickness"]) == (0.37, 1.25)
    r = _venv_map(step, env, ["--mesh-size", "6", "--alpha", "0.5"], "material2")
    assert json.loads(r.stdout)["parameters"]["Alpha"] == 0.5          # the option wins
    os.remove(mats)                     # the preference names a material that is gone
    r = _venv_map(step, env, ["--mesh-size", "6"], "material3")
    assert r.returncode == 2
    assert "unknown material 'PC-cli'" in r.stderr and len(r.stderr.strip().splitlines()) == 1


def _saved_enum(path, obj, prop):
    """The chosen value of an enumeration property as written in an FCStd's Document.xml."""
    with zipfile.ZipFile(path) as z:
        xml = z.read("Document.xml").decode("utf-8")
    start = xml.index('<Object name="%s"' % obj, xml.index("<ObjectData"))
    block = xml[start:xml.index("</Object>", start)]
    m = re.search(r'<Property name="%s" type="App::PropertyEnumeration"[^>]*>(.*?)</Property>'
                  % prop, block, re.S)
    index = int(re.search(r'<Integer value="(-?\d+)"', m.group(1)).group(1))
    names = re.findall(r'<Enum value="([^"]*)"', m.group(1))
    return names[index]


def test_map_setup_carries_the_default_material_name(cli_case):
    step, env = cli_case
    r = _venv_map(step, env, [], "material_builtin")
    assert r.returncode == 0, r.stderr
    out = os.path.join(OUT, "material_builtin.FCStd")
    assert _saved_enum(out, "FormingSetup", "Material") == "PETG"      # built-in default
    assert _saved_float(out, "FormingSetup", "Alpha")[1] == 0.2143
    cfg = os.path.join(OUT, "material_name_config")
    _user_cfg(cfg, strings=[("DefaultMaterial", "PC-name")])
    mats = os.path.join(OUT, "materials_name.json")
    with open(mats, "w") as fh:
        json.dump({"materials": [{"name": "PC-name", "alpha": 0.37, "thickness_mm": 1.25}]}, fh)
    env = dict(env, XDG_CONFIG_HOME=cfg, IMOLD_MATERIALS_FILE=mats)
    r = _venv_map(step, env, ["--mesh-size", "6"], "material_name")
    assert r.returncode == 0, r.stderr
    out = os.path.join(OUT, "material_name.FCStd")
    assert _saved_enum(out, "FormingSetup", "Material") == "PC-name"
    assert _saved_float(out, "FormingSetup", "Alpha")[1] == 0.37
    # an explicit --alpha is a custom material, and its value is kept
    r = _venv_map(step, env, ["--mesh-size", "6", "--alpha", "0.3"], "material_custom")
    assert r.returncode == 0, r.stderr
    out = os.path.join(OUT, "material_custom.FCStd")
    assert _saved_enum(out, "FormingSetup", "Material") == "Custom"
    assert _saved_float(out, "FormingSetup", "Alpha")[1] == 0.3
    assert json.loads(r.stdout)["parameters"]["Alpha"] == 0.3


def test_map_bad_preference_exit_2_one_line(cli_case):
    step, env = cli_case
    cfg = os.path.join(OUT, "bad_config")
    _user_cfg(cfg, floats=[("MeshSize", -1.0)])
    r = _venv_map(step, dict(env, XDG_CONFIG_HOME=cfg), [], "bad")
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert lines == ["imold map: error: --mesh-size must be a finite number > 0 mm, got -1.0 "
                     "(iMold preference MeshSize)"], r.stderr
    assert not os.path.exists(os.path.join(OUT, "bad.FCStd"))


# ------------------------------------------------------------------------------ precision

def _saved_float(path, obj, prop):
    """(type, value) of a property as written in an FCStd's Document.xml."""
    with zipfile.ZipFile(path) as z:
        xml = z.read("Document.xml").decode("utf-8")
    start = xml.index('<Object name="%s"' % obj, xml.index("<ObjectData"))
    block = xml[start:xml.index("</Object>", start)]
    m = re.search(r'<Property name="%s" type="([^"]+)"[^>]*>\s*<(?:Float)\s+value="([^"]+)"'
                  % prop, block)
    return m.group(1), float(m.group(2))


def test_old_file_opens_with_precision_types_and_same_values(freecad, tmp_path):
    from ImoldWorkbench import api
    old_alpha = _saved_float(OLD_FILE, "FormingSetup", "Alpha")
    old_tol = _saved_float(OLD_FILE, "FormingSetup", "Tolerance")
    assert old_alpha[0] == old_tol[0] == "App::PropertyFloat"
    doc = freecad.openDocument(OLD_FILE)
    try:
        s = [o for o in doc.Objects if api.is_forming_setup(o)][0]
        assert s.getTypeIdOfProperty("Alpha") == "App::PropertyPrecision"
        assert s.getTypeIdOfProperty("Tolerance") == "App::PropertyPrecision"
        assert s.getTypeIdOfProperty("SolvedAlpha") == "App::PropertyPrecision"
        assert (s.Alpha, s.Tolerance) == (old_alpha[1], old_tol[1])
        assert s.State == ["Up-to-date"]          # the conversion needs no recompute
        assert s.getEditorMode("SolvedAlpha") == ["ReadOnly"]
        s.Alpha = -0.5                            # not clamped to 0 without a word
        assert s.Alpha == -0.5
        s.Alpha = old_alpha[1]
        saved = str(tmp_path / "resaved.FCStd")
        doc.saveAs(saved)
    finally:
        freecad.closeDocument(doc.Name)
    assert _saved_float(saved, "FormingSetup", "Alpha") == ("App::PropertyPrecision",
                                                            old_alpha[1])


def test_expression_survives_the_type_conversion(freecad, tmp_path):
    """An Alpha driven by an expression in an old-type file keeps it."""
    from ImoldWorkbench.app.properties import add_properties
    doc = freecad.newDocument("conv")
    try:
        o = doc.addObject("App::FeaturePython", "O")
        o.addProperty("App::PropertyFloat", "Alpha", "Material", "old type")
        o.addProperty("App::PropertyFloat", "Base", "Material", "")
        o.Base = 0.1
        o.setExpression("Alpha", "Base * 2")
        doc.recompute()
        add_properties(o, [("App::PropertyPrecision", "Alpha", "Material", "new", 0.2143)])
        assert o.getTypeIdOfProperty("Alpha") == "App::PropertyPrecision"
        assert dict(o.ExpressionEngine).get("Alpha") == "Base * 2"
        o.Base = 0.25
        doc.recompute()
        assert o.Alpha == 0.5
    finally:
        freecad.closeDocument(doc.Name)


def test_color_maps_follow_the_preference(prefs):
    import numpy as np
    from ImoldWorkbench.app import color_maps, fcmesh
    v = np.array([1.0, 1.2, 1.5, 1.9, 2.3, np.nan])
    # Rainbow is exactly the ramp the setup's meshes have always used
    assert np.array_equal(color_maps.colors(v, "Rainbow"), fcmesh.colormap(v))
    grey = color_maps.colors([0.0, 0.5, 1.0], "Grey")
    assert np.allclose(grey, [[0, 0, 0], [0.5, 0.5, 0.5], [1, 1, 1]])
    prefs.set_value("ColorMap", "Grey")
    prefs.set_value("ColorRangeAuto", False)
    prefs.set_value("ColorRangeMin", 1.0)
    prefs.set_value("ColorRangeMax", 3.0)
    got = color_maps.preferred_colors([1.0, 2.0, 3.0, 5.0], data_range=(0.0, 10.0))
    assert np.allclose(got[:, 0], [0.0, 0.5, 1.0, 1.0])     # the fixed range wins
    prefs.set_value("ColorRangeAuto", True)
    got = color_maps.preferred_colors([1.0, 2.0, 3.0, 5.0], data_range=(0.0, 10.0))
    assert np.allclose(got[:, 0], [0.1, 0.2, 0.3, 0.5])
    with pytest.raises(ValueError, match="unknown colour map 'Jet'"):
        color_maps.colors(v, "Jet")
