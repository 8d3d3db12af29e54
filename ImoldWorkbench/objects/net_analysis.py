"""The copper of one forming setup as Solver.nets sees it, and each net's share of the result.

Copper on the flat sheet (mm): every pad of every Component on the setup (pin "U1.1", its
polygon, the net whose Pins list it), every Trace on the setup (its printed polyline after
smoothing and pin snapping, its width, the net whose Traces list it, its StartPin / EndPin).
One Solver.nets.analyse_nets run covers all nets with the largest net clearance; each net then
keeps the shorts closer than its own clearance. The last result per setup is reused while the
copper, the nets and the trace resistances are unchanged (every Net of a setup asks during one
recompute). A trace whose geometry cannot be built (it is in error itself) is left out and
named in ``skipped``.
"""

import hashlib

import numpy as np

from ImoldWorkbench.app.units import to_mm
from ImoldWorkbench.objects import component, read_scope
from ImoldWorkbench.objects.net_lookup import net_tables, nets_of

_LAST = {}          # setup name -> (key, result)


def _copper(setup):
    from ImoldWorkbench.objects.trace import is_trace, sheet_polyline
    nets = nets_of(setup)
    pin_net, trace_net = net_tables(setup)
    pins, labels = {}, {}
    for comp in component.components_of(setup):
        for name in component.pins(comp):
            pins[name] = (np.asarray(component.pin_polygon(comp, name), dtype=float),
                          pin_net.get(name))
            labels[name] = name
    traces, resist, skipped = {}, {}, []
    for t in setup.Document.Objects:
        if not is_trace(t) or t.Setup != setup:
            continue
        try:
            pts, closed = sheet_polyline(t)
        except Exception:
            skipped.append(t.Label)
            continue
        if closed:
            pts = np.vstack([pts, pts[:1]])
        traces[t.Name] = (pts, to_mm(t.Width), trace_net.get(t.Name),
                          (t.StartPin or None, t.EndPin or None))
        labels[t.Name] = t.Label
        if t.Status in ("PASS", "FAIL"):
            resist[t.Name] = float(t.Resistance3D)
    return nets, pins, traces, resist, labels, skipped


def _key(nets, pins, traces, resist, clearance):
    h = hashlib.sha1()
    for n in nets:
        h.update(repr((n.NetName, list(n.Pins), [t.Name for t in n.Traces],
                       float(n.Clearance.Value))).encode())
    for name in sorted(pins):
        poly, net = pins[name]
        h.update(name.encode() + repr(net).encode() + poly.tobytes())
    for name in sorted(traces):
        pts, w, net, ends = traces[name]
        h.update(name.encode() + repr((w, net, ends, resist.get(name))).encode() + pts.tobytes())
    h.update(repr(clearance).encode())
    return h.hexdigest()


def _ratsnest(islands, centres):
    """Connections still missing: a minimum spanning tree over the islands (lists of pins),
    each edge the nearest pin pair between two islands; [(pin a, pin b, (2,), (2,))]."""
    groups = [[p for p in isl if p in centres] for isl in islands]
    groups = [g for g in groups if g]
    if len(groups) < 2:
        return []
    done, out = [groups[0]], []
    rest = groups[1:]
    while rest:
        best = None
        for gi, g in enumerate(rest):
            for a in (p for d in done for p in d):
                for b in g:
                    d = float(np.hypot(*(np.subtract(centres[a], centres[b]))))
                    if best is None or d < best[0]:
                        best = (d, gi, a, b)
        _d, gi, a, b = best
        out.append((a, b, tuple(centres[a]), tuple(centres[b])))
        done.append(rest.pop(gi))
    return out


def _centres(pins):
    return {p: np.mean(poly[:-1] if np.allclose(poly[0], poly[-1]) else poly, axis=0)
            for p, (poly, _n) in pins.items()}


def unrouted_connections(net):
    """The connections ``net`` still misses, [(pin a, pin b, (2,), (2,))] (its ratsnest), from
    its own copper only (the pads of its pins and its traces): what route_net routes. Cheaper
    than analyse_setup, which also measures every other net's copper for shorts."""
    from ImoldWorkbench.Solver.nets import analyse_nets
    with read_scope.reading(net.Document):
        _nets, pins, traces, _resist, _labels, _skipped = _copper(net.Setup)
    pins = {p: v for p, v in pins.items() if p in set(net.Pins)}
    traces = {t: v for t, v in traces.items() if v[2] == net.NetName}
    rep = analyse_nets(pins, traces, 0.0, nets={net.NetName: list(net.Pins)})
    return _ratsnest(rep.nets[net.NetName].islands, _centres(pins))


def analyse_setup(setup):
    """{net name: {open, islands (count), unrouted [(pin a, pin b, (2,), (2,))], shorts [str],
    dangling [str], traces [trace labels], resistance_ohm, pair_resistances {"a - b": ohm},
    skipped [trace labels]}} for every Net on ``setup``; memoised inside objects.read_scope.
    reading(setup.Document)."""
    doc = setup.Document
    with read_scope.reading(doc):
        return read_scope.memo(doc, ("analyse_setup", setup.Name), lambda: _analyse(setup))


def _analyse(setup):
    from ImoldWorkbench.Solver.nets import analyse_nets
    nets, pins, traces, resist, labels, skipped = _copper(setup)
    clearance = max([to_mm(n.Clearance) for n in nets] or [0.0])
    key = _key(nets, pins, traces, resist, clearance)
    last = _LAST.get(setup.Name)
    if last is not None and last[0] == key and last[1].get("_doc") == setup.Document.Name:
        return last[1]
    intended = {n.NetName: list(n.Pins) for n in nets}
    rep = analyse_nets(pins, traces, clearance, nets=intended, resistances=resist)
    centres = _centres(pins)
    out = {"_doc": setup.Document.Name}
    for n in nets:
        r = rep.nets[n.NetName]
        own = to_mm(n.Clearance)
        shorts = []
        for s in rep.shorts:
            if n.NetName not in (s.net_a, s.net_b) or not (s.touching or s.distance < own):
                continue
            mine, other = (s.a, s.b) if s.net_a == n.NetName else (s.b, s.a)
            other_net = s.net_b if s.net_a == n.NetName else s.net_a
            what = "touches" if s.touching else "is %.3g mm from" % s.distance
            shorts.append("%s %s %s of net %s (clearance %.3g mm) at (%.2f, %.2f) mm"
                          % (labels.get(mine, mine), what, labels.get(other, other), other_net,
                             own, s.location[0], s.location[1]))
        mine = set(r.traces)
        dangling = ["%s %s at (%.2f, %.2f) mm touches nothing" % (labels.get(d.trace, d.trace),
                                                                   d.end, d.point[0], d.point[1])
                    for d in rep.dangling if d.trace in mine]
        pairs = {"%s - %s" % k: v for k, v in r.pair_resistances.items()}
        out[n.NetName] = {
            "open": bool(r.open), "islands": len(r.islands),
            "unrouted": _ratsnest(r.islands, centres), "shorts": shorts, "dangling": dangling,
            "traces": [labels.get(t, t) for t in r.traces], "resistance_ohm": r.resistance_ohm,
            "pair_resistances": pairs, "skipped": list(skipped)}
    _LAST[setup.Name] = (key, out)
    return out
