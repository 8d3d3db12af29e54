"""The colour fields, colour maps and colour-bar ticks (app/color_fields.py, gui/result_bars's
bar specs), checked against a map whose stretches are known exactly: a flat 40 x 30 mm grid
whose sheet is the part shrunk by 2 along x and 1.25 along y (stretches 2 and 1.25 everywhere)."""

import numpy as np
import pytest

from ImoldWorkbench.app import color_fields, preferences


def _grid_map(sx=2.0, sy=1.25):
    from ImoldWorkbench.Solver import FormingMap
    x, y = np.meshgrid(np.linspace(0, 40, 9), np.linspace(0, 30, 7))
    V = np.column_stack([x.ravel(), y.ravel(), np.zeros(x.size)])
    F = []
    for j in range(6):
        for i in range(8):
            a = j * 9 + i
            F += [[a, a + 1, a + 10], [a, a + 10, a + 9]]
    uv = np.column_stack([V[:, 0] / sx, V[:, 1] / sy])
    return FormingMap.from_arrays(V, np.array(F), uv)


def test_field_values_equal_the_known_stretches():
    fmap = _grid_map()
    vals = {f: color_fields.field_values(fmap, f, sheet_thickness=0.75)
            for f in color_fields.FIELDS}
    assert np.allclose(vals["Areal stretch"], 2.5)
    assert np.allclose(vals["Max principal stretch"], 2.0)
    assert np.allclose(vals["Thickness ratio"], 0.4)
    assert np.allclose(vals["Thickness"], 0.3)                 # mm: 0.75 mm x 0.4
    assert np.allclose(vals["Max strain"], 100.0)              # %
    with pytest.raises(ValueError, match="unknown colour field 'Strain'"):
        color_fields.field_values(fmap, "Strain")


def test_auto_range_keeps_the_unstretched_sheet_in_a_stretch_range():
    v = np.array([1.2, 1.8, np.nan])
    assert color_fields.auto_range(v, "Areal stretch") == (1.0, 1.8)
    assert color_fields.auto_range(v, "Thickness") == (1.2, 1.8)
    assert color_fields.auto_range(np.array([5.0, 7.0]), "Max strain") == (0.0, 7.0)
    lo, hi = color_fields.auto_range(np.array([0.5, 0.5]), "Thickness ratio")
    assert hi > lo == 0.5


def test_rainbow_is_the_setup_colouring_and_other_maps_differ():
    from ImoldWorkbench.app import fcmesh
    v = np.linspace(0.7, 2.4, 101)
    assert np.allclose(color_fields.map_colors(v, 0.9, 2.1, "Rainbow"),
                       fcmesh.colormap(v, 0.9, 2.1), atol=1e-15)
    vir = color_fields.map_colors(np.array([0.0, 1.0]), 0.0, 1.0, "Viridis")
    assert np.allclose(vir, [[0.267, 0.005, 0.329], [0.993, 0.906, 0.144]])
    # an unknown name falls back to the rainbow (preferences written by a newer version)
    assert np.allclose(color_fields.map_colors(v, 0.9, 2.1, "Jet"), fcmesh.colormap(v, 0.9, 2.1))


@pytest.mark.parametrize("lo, hi, want, step", [
    (0.7639, 2.284, [1.0, 1.5, 2.0], 0.5), (0.0, 35.0, [0.0, 10.0, 20.0, 30.0], 10.0),
    (0.3284, 0.9817, [0.4, 0.6, 0.8], 0.2), (-4.15, 61.8, [0.0, 20.0, 40.0, 60.0], 20.0),
    (0.3, 0.8, [0.3, 0.4, 0.5, 0.6, 0.7, 0.8], 0.1),
    (1.0, 2.2, [1.0, 1.25, 1.5, 1.75, 2.0], 0.25), (1.0, 1.6, [1.0, 1.2, 1.4, 1.6], 0.2)])
def test_nice_ticks(lo, hi, want, step):
    got, s = color_fields.nice_ticks(lo, hi, 5)
    assert s == pytest.approx(step)
    assert got == pytest.approx(want)
    assert [color_fields.tick_label(v, s) for v in got] == [
        ("%.2f" % v if step == 0.25 else "%.1f" % v if step < 1 else "%.0f" % v) for v in want]


def test_setup_bar_spec_labels_both_ends_and_round_ticks():
    from ImoldWorkbench.gui.result_bars import linear_spec
    spec = linear_spec("k", "t", "mm", 0.3284, 0.9817, "Rainbow")
    texts = [t for _p, t in spec["ticks"]]
    assert texts == ["0.33", "0.4", "0.6", "0.8", "0.98"]
    pos = [p for p, _t in spec["ticks"]]
    assert pos[0] == 0.0 and pos[-1] == 1.0
    assert pos[1] == pytest.approx((0.4 - 0.3284) / (0.9817 - 0.3284))
    c = np.array(spec["colors"])
    assert c.shape == (64, 3) and c[0, 2] > 0.9 and c[-1, 0] > 0.9     # blue low, red high


def test_preference_defaults_read_the_parameters(freecad):
    p = freecad.ParamGet(preferences.PARAM_PATH)
    keys = {"ColorMap": (p.GetString, p.SetString, p.RemString, "Viridis"),
            "ColorRangeAuto": (p.GetBool, p.SetBool, p.RemBool, False),
            "ColorRangeMin": (p.GetFloat, p.SetFloat, p.RemFloat, 1.0),
            "ColorRangeMax": (p.GetFloat, p.SetFloat, p.RemFloat, 2.5)}
    had = {k: k in {**dict.fromkeys(p.GetStrings()), **dict.fromkeys(p.GetBools()),
                    **dict.fromkeys(p.GetFloats())} for k in keys}
    old = {k: g(k) for k, (g, _s, _r, _v) in keys.items()}
    try:
        for k, (_g, setter, _r, v) in keys.items():
            setter(k, v)
        assert color_fields.preference_defaults() == ("Viridis", (1.0, 2.5))
        p.SetBool("ColorRangeAuto", True)                # the range follows the data
        assert color_fields.preference_defaults() == ("Viridis", None)
        p.SetString("ColorMap", "Sepia")                 # breaks the rule: built-in defaults
        assert color_fields.preference_defaults() == ("Rainbow", None)
    finally:
        for k, (_g, setter, remover, _v) in keys.items():
            if had[k]:
                setter(k, old[k])
            else:
                remover(k)
