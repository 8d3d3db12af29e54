"""The order in which to route several nets of one sheet, and routing them in that order.

One printed layer cannot cross traces, and every route avoids the copper routed before it, so
the order decides what still fits. The contacts of a connector row (a part with MIN_ROW or more
elongated pads, objects/routing.row_contacts: an FFC tail) can only be left along their long
axis, so a feed routed across a contact not yet routed walls it in. Order: first the nets that
do not reach a connector row (short links between parts, out of the way); then per row the
feeds heading towards its first contact's side (judged from the contact towards the net's
first other pin), from that end of the row inwards; then the feeds heading the other way, from
the far end inwards. So each feed runs outside the ones routed after it.
"""

import numpy as np

from ImoldWorkbench.objects import component


def _row_pins(doc):
    """{pin name: (row key, index along the row, contact (2,), axis (2,))} of the connector
    rows of doc's components."""
    from ImoldWorkbench.objects.routing import row_contacts
    from ImoldWorkbench.Solver.fanout import row_frame
    out = {}
    for comp in component.all_components(doc):
        try:
            fp = component.footprint_of(comp)
        except ValueError:
            continue
        row = row_contacts(fp, comp.X.Value, comp.Y.Value, comp.Rotation.Value)
        if not row:
            continue
        centres = component.pins(comp)
        names = ["%s.%s" % (comp.Reference, n) for n in row]
        contacts = np.array([centres[n] for n in names], dtype=float)
        axis = row_frame(contacts, contacts.mean(axis=0))[1]     # first to last contact
        for i, name in enumerate(names):
            out[name] = (comp.Name, i, np.asarray(centres[name], dtype=float), axis)
    return out


def routing_order(nets):
    """The nets (Net objects of one document) in the order to route them (module docstring)."""
    local, feeds = _groups(nets)
    return local + feeds


def _groups(nets):
    """(nets not on a connector row, the row's feeds in routing order)."""
    nets = list(nets)
    if not nets:
        return [], []
    doc = nets[0].Document
    rows = _row_pins(doc)
    owners = component.pin_owners(doc)
    local, first, last = [], [], []
    for k, net in enumerate(nets):
        mine = [p for p in net.Pins if p in rows]
        other = [p for p in net.Pins if p not in rows and p in owners]
        if not mine or not other:
            local.append(net)
            continue
        key, index, contact, axis = rows[mine[0]]
        comp, _num = owners[other[0]]
        towards = np.asarray(component.pins(comp)[other[0]], dtype=float)
        side = first if float(np.dot(towards - contact, axis)) < 0 else last
        side.append(((key, index, k), net))
    return local, [n for _k, n in sorted(first, key=lambda t: t[0])] + \
        [n for _k, n in sorted(last, key=lambda t: (t[0][0], -t[0][1], t[0][2]))]


def route_nets(nets, width=None, clearance=None, name="Route", **properties):
    """Route the unrouted connections of ``nets`` one net after another in routing_order (each
    net all or nothing, objects/routing.route_net). A net that cannot be routed is left
    unrouted and the others go on. When some fail, the pass is tried once more with the failed
    ones first (after the links between parts: before the copper that walled them in), and
    the pass that routes more nets is kept (the first on a tie). Returns (new Traces,
    {net name: why it failed})."""
    from ImoldWorkbench.objects.trace import remove_trace
    local, feeds = _groups(nets)
    kw = dict(width=width, clearance=clearance, name=name, **properties)
    made, failed = _route_in(local + feeds, kw)
    if not failed or len(local) + len(feeds) < 2:
        return made, failed
    for t in reversed(made):         # the document as it was before the pass
        remove_trace(t)
    early = [n for n in local + feeds if n.NetName in failed]
    again, failed2 = _route_in([n for n in local if n not in early] + early +
                               [n for n in feeds if n not in early], kw)
    if len(failed2) < len(failed):
        return again, failed2
    for t in reversed(again):
        remove_trace(t)
    return _route_in(local + feeds, kw)


def _route_in(order, kw):
    """(new Traces, {net name: why}) of routing the nets of ``order`` one after another."""
    from ImoldWorkbench.objects.routing import DEFAULT_WIDTH_MM, route_net
    width = DEFAULT_WIDTH_MM if kw["width"] is None else kw["width"]
    props = {k: v for k, v in kw.items() if k not in ("width", "clearance", "name")}
    made, failed = [], {}
    for net in order:
        try:
            made += route_net(net, width, kw["clearance"], kw["name"], **props)
        except ValueError as exc:
            failed[net.NetName] = str(exc)
    return made, failed
