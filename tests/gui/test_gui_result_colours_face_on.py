"""A solved setup's colour map reads true face-on (app/fcmesh.refresh_coloring makes the result
meshes matte, app/matte_material.py): on FreeCAD 1.0 the default shiny material washed the
sheet in a top view out towards white. Truth: the facet's stored colour; a face-on face of
diffuse colour d under FreeCAD's headlight renders as about 255 * d plus a little ambient
(tests/fc1/test_fc1_matte.py measured (0, 0.6, 0) -> (10, 163, 10) on 0.20.2).

Driven by tests/gui_scripts/gui_probe_result_colours_face_on.py (FreeCAD GUI under Xvfb).
"""

import pytest

from gui_probe import run_probe


@pytest.fixture(scope="module")
def gui(request):
    return run_probe(request, "result_colours_face_on", ["result_colours_face_on"])


def test_substrate_centre_shows_its_stored_colour(gui):
    assert gui["state"] == ["Up-to-date"]
    px = gui["centre_rgb"]
    # the nearest facets' colours (the pixel lies on one of them; the map is smooth there)
    best = min(max(abs(p - c) for p, c in zip(px, col)) for col in gui["facet_rgb"])
    assert best <= 25, (px, gui["facet_rgb"][:3])


def test_result_mesh_material_has_no_highlight(gui):
    m = gui["material"]
    assert m["specular"] == pytest.approx([0, 0, 0]) and m["shininess"] == pytest.approx(0.2)
