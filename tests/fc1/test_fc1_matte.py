"""Colour-mapped result meshes read true on FreeCAD 0.20.2 and 1.0 (app/matte_material.py).

FreeCAD 1.0's default view material (specular 0.53, shininess 0.9) washes a face-on flat mesh
out nearly to white; after make_matte the face shows its diffuse colour as on 0.20.2. The truth
is the colour itself: a face-on face of diffuse colour d under FreeCAD's headlight renders as
about 255 * d plus a little ambient (measured on 0.20.2: (0, 0.6, 0) -> (10, 163, 10))."""

import pytest

from gui_probe import run_probe

DIFFUSE = (0.0, 0.6, 0.0)


@pytest.fixture(scope="module")
def gui(request):
    return run_probe(request, "fc1_matte", ["matte_before", "matte_after"])


def test_matte_face_shows_its_diffuse_colour(gui):
    want = [255 * c for c in DIFFUSE]
    assert all(abs(p - w) <= 15 for p, w in zip(gui["after"], want)), (gui["after"], want)
    assert gui["shape_color"] == pytest.approx(list(DIFFUSE), abs=1e-6)


def test_matte_material_has_no_highlight_and_is_idempotent(gui):
    m = gui["matte_material"]
    assert m["specular"] == pytest.approx([0, 0, 0]) and m["shininess"] == pytest.approx(0.2)
    assert m["ambient"] == pytest.approx([0.2, 0.2, 0.2], abs=1e-6)
    assert gui["changed_again"] is False and gui["none"] is False
    if gui["version"][0] == "0":
        # 0.20.2's default already is this material: nothing to change, same picture
        assert gui["changed"] is False and gui["before"] == gui["after"]
    else:
        assert m["prop"] == "ShapeAppearance" and gui["changed"] is True


def test_the_cause_freecad_1_default_material_washes_the_colour_out(gui):
    if gui["version"][0] == "0":
        pytest.skip("FreeCAD 0.20.2's default material has no specular highlight")
    assert gui["default_material"]["specular"][0] > 0.3
    # green (0, 0.6, 0) turns pale: red and blue far above 0, green saturated
    assert gui["before"][0] > 100 and gui["before"][1] > 240, gui["before"]
