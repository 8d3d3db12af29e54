"""The safe-zone overlay (objects/safe_zone_overlay.py) in a document, FreeCAD as a library: the
demo housing mold in a free-boundary setup (a flat top where small parts pass, walls where
nothing does). Truth: the SafeZoneMap of placement_queries, computed here on its own, and the
setup's own meshes."""

import os
import sys

import numpy as np
import pytest

from conftest import REPO
from ImoldWorkbench.app.freecad_env import ensure_freecad

ensure_freecad()     # before demo_mold's `import FreeCAD`: this checkout's package comes first
sys.path.insert(0, os.path.join(REPO, "demo"))
import demo_mold  # noqa: E402
sys.path.pop(0)

PKG = "R_0603_1608Metric"


@pytest.fixture(scope="module")
def doc(freecad):
    import ImoldWorkbench.api as imold
    d = freecad.newDocument("safe_zone_overlay")
    mold = demo_mold.add_demo_mold(d)
    s = imold.make_forming_setup(d, mold, mesh_size=4.0, boundary="free")
    d.recompute()
    assert s.SolveStamp, s.StatusMessage
    yield d
    freecad.closeDocument(d.Name)


def _setup(doc):
    return doc.getObject("FormingSetup")


def _colors(obj):
    return np.array([c[:3] for c in obj.FaceColors], dtype=float)


def _points(obj):
    from ImoldWorkbench.app import fcmesh
    return fcmesh.arrays_from_feature(obj)


def test_overlay_copies_the_meshes_and_colours_them_by_the_margin(doc):
    import ImoldWorkbench.api as imold
    from ImoldWorkbench.objects import object_types
    from ImoldWorkbench.objects.safe_zone_overlay import show_safe_zones
    setup = _setup(doc)
    sub, formed = show_safe_zones(setup, PKG, 0.0)
    zones = imold.safe_zone_map(setup, PKG, 0.0)
    assert zones.passes.any() and not zones.passes.all()    # both colours appear
    for ov, src in ((sub, setup.SubstrateMesh), (formed, setup.FormedMesh)):
        assert ov.TypeId == "Mesh::FeaturePython"
        assert object_types.type_of(ov) == "Imold::SafeZoneOverlay"
        V, F = _points(ov)
        V0, F0 = _points(src)
        assert np.array_equal(F, F0) and np.allclose(V, V0, atol=0.0)
        assert ov.Placement.Base == src.Placement.Base
        assert ov.Placement.Rotation.Q == src.Placement.Rotation.Q
        c = _colors(ov)
        assert c.shape == (len(V0), 3)          # one colour per vertex
        # the scale's two sides: failing vertices red..orange (green <= 0.5, red high),
        # passing ones yellow..green (green >= 0.65)
        assert (c[zones.passes, 1] >= 0.65 - 1e-6).all()
        assert (c[~zones.passes, 1] <= 0.5 + 1e-6).all()
        assert (c[~zones.passes, 0] >= 0.35 - 1e-6).all() and (c[~zones.passes, 2] < 1e-6).all()
        # the documented stops: red at margin -1, darker below it, orange towards 0
        far, near = zones.margin <= -1.0, (zones.margin > -1.0) & ~zones.passes
        assert far.any() and near.any()
        assert (c[far, 1] <= 0.05 + 1e-6).all() and (c[far, 0] <= 0.85 + 1e-6).all()
        assert (c[near, 1] >= 0.05 - 1e-6).all() and (c[near, 0] >= 0.85 - 1e-6).all()
        # deeper in the pass zone = greener (less red), deeper in the fail zone = darker
        ok = np.flatnonzero(zones.passes)
        order = ok[np.argsort(zones.margin[ok])]
        assert (np.diff(c[order, 0]) <= 1e-6).all()
        bad = np.flatnonzero(~zones.passes)
        order = bad[np.argsort(zones.margin[bad])]
        assert (np.diff(c[order, 1]) >= -1e-6).all()
        assert ov.PassingFraction == pytest.approx(float(np.mean(zones.passes)), abs=1e-12)
        assert ov.MinMargin == pytest.approx(float(zones.margin.min()))
        assert ov.Package == PKG and float(ov.Rotation) == 0.0 and ov.Setup == setup
    assert np.array_equal(_colors(sub), _colors(formed))
    assert sub.Surface == "Substrate" and formed.Surface == "Formed"


def test_colour_bar_names_package_rotation_and_its_scale(doc):
    from ImoldWorkbench.gui.result_bars import safe_zone_spec, specs_of
    from ImoldWorkbench.objects.safe_zone_overlay import (margin_colors, show_safe_zones)
    setup = _setup(doc)
    sub, formed = show_safe_zones(setup, PKG, 0.0)
    # the two overlays and no legend objects (strips, labels) in the document
    assert sorted(o.TypeId for o in doc.Objects if o.Name.startswith("SafeZone")) == \
        ["Mesh::FeaturePython"] * 2
    assert not any(o.TypeId == "App::Annotation" for o in doc.Objects)
    assert sub.Legend is None and list(sub.LegendLabels) == []
    spec = safe_zone_spec(sub)
    assert PKG in spec["title"] and "0 deg" in spec["title"]
    c = np.array(spec["colors"])
    assert len(c) == 64
    # band k sits at scale position t = -1 + (k + 0.5) / 32: the colour of that margin
    from ImoldWorkbench.objects.safe_zone_overlay import margin_of_position
    t = -1.0 + (np.arange(64) + 0.5) / 32.0
    assert np.allclose(c, margin_colors(margin_of_position(t)))
    assert c[:32, 1].max() <= 0.5 + 1e-9 and c[32:, 1].min() >= 0.65 - 1e-9  # fail / pass halves
    # ticks where the scale puts margins -inf, -1, 0 and +1 (t = -1, -0.5, 0, 1 -> 0 .. 1)
    marks = dict((text, pos) for pos, text in spec["ticks"])
    assert marks == {"fails": 0.0, "-1": 0.25, "0 limit": 0.5, "+1": 1.0}
    assert margin_of_position(np.array([-0.5]))[0] == pytest.approx(-1.0)
    # the document's bars: one for the safe zones while the overlay is shown, none once hidden
    keys = [s["key"] for s in specs_of(doc)]
    assert keys.count("safezones:" + sub.Name) == 1


def test_a_second_call_replaces_the_data_and_hide_shows(doc):
    import ImoldWorkbench.api as imold
    from ImoldWorkbench.objects.safe_zone_overlay import (hide_safe_zones, overlays_of,
                                                          show_safe_zones)
    setup = _setup(doc)
    first = show_safe_zones(setup, PKG, 0.0)
    names = sorted(o.Name for o in doc.Objects)
    second = show_safe_zones(setup, "LED_PLCC-4_5050", 90.0)
    assert [o.Name for o in second] == [o.Name for o in first]
    assert sorted(o.Name for o in doc.Objects) == names          # nothing added
    zones = imold.safe_zone_map(setup, "LED_PLCC-4_5050", 90.0)
    c = _colors(second[0])
    assert (c[zones.passes, 1] >= 0.65 - 1e-6).all() and (c[~zones.passes, 1] <= 0.5 + 1e-6).all()
    assert second[0].Package == "LED_PLCC-4_5050" and float(second[1].Rotation) == 90.0
    assert second[0].PassingFraction == pytest.approx(float(np.mean(zones.passes)))
    from ImoldWorkbench.gui.result_bars import safe_zone_spec, specs_of
    assert "90 deg" in safe_zone_spec(second[0])["title"]
    assert hide_safe_zones(setup) == 2
    assert not any(o.Visibility for o in overlays_of(setup).values())
    assert not any(s["key"].startswith("safezones:") for s in specs_of(doc))
    show_safe_zones(setup, PKG, 0.0)
    assert all(o.Visibility for o in overlays_of(setup).values())


def test_unknown_package_leaves_the_document_alone(doc):
    from ImoldWorkbench.objects.safe_zone_overlay import show_safe_zones
    setup = _setup(doc)
    show_safe_zones(setup, PKG, 0.0)
    before = sorted(o.Name for o in doc.Objects)
    with pytest.raises(ValueError, match="close matches"):
        show_safe_zones(setup, "R_0603", 0.0)
    assert sorted(o.Name for o in doc.Objects) == before
    assert doc.getObject("SafeZonesSubstrate").Package == PKG


def test_saved_and_reopened_then_a_new_solve_recomputes_it(doc, freecad, out_dir):
    import ImoldWorkbench.api as imold
    from ImoldWorkbench.objects.safe_zone_overlay import overlays_of, show_safe_zones
    setup = _setup(doc)
    show_safe_zones(setup, PKG, 180.0)
    colours = _colors(doc.getObject("SafeZonesFormed"))
    path = os.path.join(out_dir, "overlay.FCStd")
    doc.saveCopy(path)          # the module's document stays open, unchanged
    d2 = freecad.openDocument(path)
    try:
        s2 = d2.getObject("FormingSetup")
        have = overlays_of(s2)
        assert sorted(have) == ["Formed", "Substrate"]
        f2 = have["Formed"]
        assert type(f2.Proxy).__name__ == "SafeZoneOverlay" and f2.Package == PKG
        assert float(f2.Rotation) == 180.0
        assert np.allclose(_colors(f2), colours, atol=0.5 / 255 + 1e-6)    # saved as 8 bit
        assert f2.PassingFraction == pytest.approx(doc.getObject("SafeZonesFormed").PassingFraction)
        assert not [o.Name for o in d2.Objects if "Touched" in o.State]
        # a new solve (finer mesh) recomputes the overlays from the new map
        s2.MeshSize = 3.0
        d2.recompute()
        zones = imold.safe_zone_map(s2, PKG, 180.0)
        for ov in have.values():
            assert "Invalid" not in ov.State, ov.State
            assert ov.Mesh.CountPoints == len(zones.margin) == s2.FormedMesh.Mesh.CountPoints
            c = _colors(ov)
            assert (c[zones.passes, 1] >= 0.65 - 1e-6).all()
            assert (c[~zones.passes, 1] <= 0.5 + 1e-6).all()
        assert have["Substrate"].PassingFraction == pytest.approx(float(np.mean(zones.passes)))
    finally:
        freecad.closeDocument(d2.Name)


def test_own_limits_are_stored_and_used_again_on_recompute(doc):
    import ImoldWorkbench.api as imold
    from ImoldWorkbench.objects.safe_zone_overlay import show_safe_zones
    from ImoldWorkbench.Solver.placement import PlacementLimits
    setup = _setup(doc)
    loose = PlacementLimits(max_strain=0.2, areal_range=(0.8, 1.3), max_tilt_deg=30.0)
    sub, formed = show_safe_zones(setup, PKG, 0.0, limits=loose)
    zones = imold.safe_zone_map(setup, PKG, 0.0, limits=loose)
    default = imold.safe_zone_map(setup, PKG, 0.0)
    assert zones.passes.mean() > default.passes.mean()          # the limits matter here
    assert sub.PassingFraction == pytest.approx(float(zones.passes.mean()))
    formed.touch()
    doc.recompute()                                              # reads its Limits property
    assert formed.PassingFraction == pytest.approx(float(zones.passes.mean()))
    c = _colors(formed)
    assert (c[zones.passes, 1] >= 0.65 - 1e-6).all() and (c[~zones.passes, 1] <= 0.5 + 1e-6).all()
    show_safe_zones(setup, PKG, 0.0)                             # back to the defaults
    assert sub.Limits == "" and sub.PassingFraction == pytest.approx(float(default.passes.mean()))
