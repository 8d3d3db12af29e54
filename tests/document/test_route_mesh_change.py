"""The demo's IME panel (demo/ime_panel.build: 13 nets fanned out of an FFC tail, each routed
around the copper routed before it) routes the same on two meshes of its sheet, 1.8 and 2.0 mm.

Why: the sheet barely changes between those meshes, yet on the 1.8 mm one (and on FreeCAD
1.0's gmsh with the per-region size field of 99991c9) net /TOUCH2 (J1.4 - T2.1) failed with
"the obstacles disconnect start from end". The chain: /LED2_A (J1.6 - D2.2) kept a corner of
the lattice path it happened to find, 10 mm past the slider's corner it should wrap, and came
0.825 mm from T2's courtyard where the next route needs 0.85 mm; /LED2_K (J1.5 - D2.1) then
went round T2 the other way (86.9 mm instead of 69.6) and its copper and /LED2_A's closed T2
in. Independent truth: shapely (GEOS) for the copper gaps between nets.
"""

import os
import sys

import numpy as np
import pytest
from shapely.geometry import LineString

from conftest import REPO

MESHES = (1.8, 2.0)


@pytest.fixture(scope="module")
def designs(freecad):
    sys.path.insert(0, os.path.join(REPO, "demo"))
    import ime_panel
    sys.path.pop(0)
    from ImoldWorkbench.objects.net_lookup import nets_of
    from ImoldWorkbench.objects.trace import sheet_polyline
    out = {}
    for h in MESHES:
        doc = freecad.newDocument("mesh_change_%d" % int(h * 10))
        try:
            setup, summary = ime_panel.build(doc, mesh_size=h)
            routes = {}
            for net in nets_of(setup):
                for t in net.Traces:
                    routes[(net.NetName, t.StartPin, t.EndPin)] = sheet_polyline(t)[0]
            out[h] = {"routed": summary["routed"], "routes": routes,
                      "width": ime_panel.TRACE_WIDTH, "clearance": ime_panel.CLEARANCE}
        finally:
            freecad.closeDocument(doc.Name)
    return out


def test_every_net_routes_on_both_meshes(designs):
    for h, d in designs.items():
        assert len(d["routed"]) == 13 and all(d["routed"].values()), (h, d["routed"])
        assert len(d["routes"]) == 13, h


def test_routes_keep_their_clearance_on_both_meshes(designs):
    for h, d in designs.items():
        items = list(d["routes"].items())
        need = d["clearance"] + d["width"] - 1e-3         # centre lines: clearance + 2 halves
        for i, ((net_a, *_), pa) in enumerate(items):
            for (net_b, *_), pb in items[i + 1:]:
                if net_a != net_b:
                    gap = LineString(pa).distance(LineString(pb))
                    assert gap >= need, (h, net_a, net_b, gap)


def test_a_net_between_the_same_pins_has_the_same_length_on_both_meshes(designs):
    a, b = (designs[h]["routes"] for h in MESHES)
    assert set(a) == set(b)
    same = 0
    for key, pa in a.items():
        pb = b[key]
        if np.linalg.norm(pa[0] - pb[0]) > 0.01 or np.linalg.norm(pa[-1] - pb[-1]) > 0.01:
            continue        # a part placed by Suggest placement moved with the strain field
        la = float(np.linalg.norm(np.diff(pa, axis=0), axis=1).sum())
        lb = float(np.linalg.norm(np.diff(pb, axis=0), axis=1).sum())
        assert abs(la - lb) < 0.25, (key, la, lb)
        same += 1
    assert same >= 10        # all but the two nets of D1 (placed on the dome's flank)
