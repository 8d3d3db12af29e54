"""A connector tail's parts fan out from it on import, and Route nets takes the nets in an order
that one printed layer can hold (objects/netlist_import, objects/route_order), on the demo's IME
panel mold (demo/ime_panel.py) with a 12-contact FFC tail pre-placed on the front skirt.

Independent truth: the angles of the parts around the tail, the expected routing order worked
out here from the pins' positions, shapely (GEOS) for the clearance between nets' copper.
"""

import math
import os
import random
import sys

import numpy as np
import pytest
from shapely.geometry import LineString, Polygon

from conftest import REPO

CHAINS, TOUCH = 4, 3
WIDTH, CLEARANCE = 0.35, 0.3


def _netlist():
    comps = ['(comp (ref "J1") (value "FFC") (footprint "iMold:FFC_P1.00mm_N12"))']
    nets, pin = [], 1
    for k in range(1, CHAINS + 1):
        comps.append('(comp (ref "R%d") (value "330") (footprint "R_0402_1005Metric"))' % k)
        comps.append('(comp (ref "D%d") (value "LED") (footprint "LED_0603_1608Metric"))' % k)
        nets += [("/A%d" % k, [("J1", pin), ("R%d" % k, 1)]),
                 ("/L%d" % k, [("R%d" % k, 2), ("D%d" % k, 2)]),
                 ("/K%d" % k, [("D%d" % k, 1), ("J1", pin + 1)])]
        pin += 2
    for k in range(1, TOUCH + 1):
        comps.append('(comp (ref "T%d") (value "Touch") (footprint "TouchPad_Circle_D8mm"))' % k)
        nets.append(("/T%d" % k, [("J1", pin), ("T%d" % k, 1)]))
        pin += 1
    text = " ".join('(net (code "%d") (name "%s") %s)' % (i, name, " ".join(
        '(node (ref "%s") (pin "%d"))' % n for n in nodes)) for i, (name, nodes) in
        enumerate(nets, start=1))
    return '(export (version "E") (components %s) (nets %s))' % (" ".join(comps), text)


@pytest.fixture(scope="module")
def panel(freecad, tmp_path_factory):
    import ImoldWorkbench.api as imold
    sys.path.insert(0, os.path.join(REPO, "demo"))
    import ime_panel
    sys.path.pop(0)
    doc = freecad.newDocument("fanout_routing")
    _mold, setup = ime_panel.add_setup(doc, mesh_size=3.0)
    u, v = imold.get_forming_map(setup).to_2d(np.array([[0.0, -55.0, 0.0]]))[0]
    imold.make_component(setup, "FFC_P1.00mm_N12", position=(float(u), float(v)),
                         reference="J1")
    doc.recompute()
    path = tmp_path_factory.mktemp("fan") / "fan.net"
    path.write_text(_netlist())
    result = imold.import_kicad_netlist(setup, str(path))
    doc.recompute()
    yield {"doc": doc, "setup": setup, "result": result}
    freecad.closeDocument(doc.Name)


def _comps(setup):
    from ImoldWorkbench.objects import component
    return {c.Reference: c for c in component.components_of(setup)}


def test_parts_fed_from_the_tail_fan_out_in_contact_order(panel):
    from ImoldWorkbench.objects import component
    setup, result = panel["setup"], panel["result"]
    comps = _comps(setup)
    assert result["unplaced"] == [] and len(result["components"]) == 2 * CHAINS + TOUCH
    assert all(c.Status == "PASS" for c in comps.values()), \
        {r: list(c.Reasons) for r, c in comps.items() if c.Status != "PASS"}
    pins = component.pins(comps["J1"])
    centre = np.mean(list(pins.values()), axis=0)
    angle, contact = {}, {}
    for ref, c in comps.items():
        if ref == "J1":
            continue
        dx, dy = c.X.Value - centre[0], c.Y.Value - centre[1]
        assert dy > 3.0, ref                 # in front of the tail, towards the part
        angle[ref] = math.atan2(dy, dx)
    for k in range(1, CHAINS + 1):
        contact["R%d" % k], contact["D%d" % k] = 2 * k - 1, 2 * k
    for k in range(1, TOUCH + 1):
        contact["T%d" % k] = 2 * CHAINS + k
    # contact 1 is at the left (-x): its part has the largest angle, and so on in order
    by_angle = sorted(angle, key=lambda r: -angle[r])
    assert by_angle == sorted(contact, key=lambda r: contact[r])


def test_routing_order_is_parts_first_then_feeds_from_the_ends_inwards(panel):
    import ImoldWorkbench.api as imold
    from ImoldWorkbench.objects import component
    from ImoldWorkbench.objects.net_lookup import nets_of
    setup = panel["setup"]
    nets = nets_of(setup)
    shuffled = nets[:]
    random.Random(3).shuffle(shuffled)
    order = [n.NetName for n in imold.routing_order(shuffled)]
    comps = _comps(setup)
    tail = component.pins(comps["J1"])
    local = sorted(n.NetName for n in nets if not any(p.startswith("J1.") for p in n.Pins))
    assert sorted(order[:len(local)]) == local
    feeds = order[len(local):]
    left, right = [], []
    for n in nets:
        mine = [p for p in n.Pins if p.startswith("J1.")]
        if not mine:
            continue
        other = next(p for p in n.Pins if not p.startswith("J1."))
        ref = other.split(".")[0]
        x = component.pins(comps[ref])[other][0]
        k = int(mine[0].split(".")[1])
        (left if x < tail[mine[0]][0] else right).append((k, n.NetName))
    assert feeds == [n for _k, n in sorted(left)] + [n for _k, n in sorted(right, reverse=True)]
    assert left and right


def test_route_nets_routes_every_net_clear_of_the_others(panel):
    import ImoldWorkbench.api as imold
    from ImoldWorkbench.objects import component
    from ImoldWorkbench.objects.net_lookup import nets_of
    from ImoldWorkbench.objects.trace import sheet_polyline
    doc, setup = panel["doc"], panel["setup"]
    nets = nets_of(setup)
    # a clearance no FFC contact at 1 mm pitch can keep: those nets fail, named, nothing kept
    n_objects = len(doc.Objects)
    made, failed = imold.route_nets([n for n in nets if n.NetName.startswith("/T")],
                                    width=WIDTH, clearance=2.0)
    assert made == [] and sorted(failed) == ["/T%d" % k for k in range(1, TOUCH + 1)]
    assert all("clearance" in why and "/T" in why for why in failed.values())
    assert len(doc.Objects) == n_objects
    made, failed = imold.route_nets(nets, width=WIDTH, clearance=CLEARANCE)
    doc.recompute()
    assert failed == {} and len(made) == len(nets)
    assert all(t.Status == "PASS" for t in made), [(t.Label, list(t.Reasons)) for t in made]
    assert all(n.Status == "PASS" for n in nets), [(n.NetName, list(n.Reasons)) for n in nets]
    copper = {}
    for c in component.components_of(setup):
        for pin in component.pins(c):
            net = next((n.NetName for n in nets if pin in n.Pins), pin)   # unused: its own
            copper.setdefault(net, []).append(Polygon(component.pin_polygon(c, pin)))
    for t in made:
        net = next(n.NetName for n in nets if t in n.Traces)
        pts, _closed = sheet_polyline(t)
        copper[net].append(LineString(pts).buffer(0.5 * WIDTH))
    names = sorted(copper)
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            gap = min(p.distance(q) for p in copper[a] for q in copper[b])
            assert gap >= CLEARANCE - 0.01, (a, b, gap)


def test_route_nets_retries_the_failed_nets_first(monkeypatch):
    """A net walled in by one routed before it: the second pass routes it first, removes the
    first pass's traces (the document as it was), and keeps the pass that routes more."""
    from types import SimpleNamespace
    from ImoldWorkbench.objects import route_order, routing, trace
    nets = [SimpleNamespace(NetName=n) for n in ("L1", "A", "B", "C")]
    made_log, removed = [], []

    def fake_route_net(net, *a, **k):
        routed = [t.net for t in made_log if t not in removed]
        if net.NetName == "B" and "A" in routed:
            raise ValueError("net 'B': the obstacles disconnect start from end")
        if net.NetName == "C" and "C" in routed:
            raise AssertionError("routed twice without removing")
        t = SimpleNamespace(net=net.NetName)
        made_log.append(t)
        return [t]
    monkeypatch.setattr(route_order, "_groups", lambda ns: (nets[:1], nets[1:]))
    monkeypatch.setattr(routing, "route_net", fake_route_net)
    monkeypatch.setattr(trace, "remove_trace", lambda t: removed.append(t))
    made, failed = route_order.route_nets(nets)
    assert failed == {}
    assert [t.net for t in made] == ["L1", "B", "A", "C"]        # the failed one early
    assert [t.net for t in removed] == ["C", "A", "L1"]           # the first pass undone
    # when the retry is no better, the first order is routed again and kept
    made_log.clear(), removed.clear()

    def always_b_fails(net, *a, **k):
        if net.NetName == "B":
            raise ValueError("net 'B': no way")
        t = SimpleNamespace(net=net.NetName)
        made_log.append(t)
        return [t]
    monkeypatch.setattr(routing, "route_net", always_b_fails)
    made, failed = route_order.route_nets(nets)
    assert list(failed) == ["B"] and [t.net for t in made] == ["L1", "A", "C"]
    assert len(removed) == 6
