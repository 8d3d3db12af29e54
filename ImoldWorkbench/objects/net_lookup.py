"""Which objects are Nets, the nets of a setup, the net of a pin or a trace (shared by the Net
object, the copper analysis, routing and the print layers)."""

from ImoldWorkbench.objects import object_types


def is_net(obj):
    return object_types.is_of_type(obj, object_types.NET)


def nets_of(setup):
    """The Net objects on ``setup`` (document order)."""
    if setup is None:
        return []
    return [o for o in setup.Document.Objects if is_net(o) and o.Setup == setup]


def net_of_pin(doc, pin):
    """The Net holding ``pin`` (name like "U1.1"), or None."""
    for o in doc.Objects:
        if is_net(o) and pin in list(o.Pins):
            return o
    return None


def net_tables(setup):
    """({pin: net name}, {trace Name: net name}) of the nets on ``setup`` (the first net listing
    a pin or trace wins; a pin in two nets is an ERROR of both nets anyway)."""
    pin_net, trace_net = {}, {}
    for n in nets_of(setup):
        for p in n.Pins:
            pin_net.setdefault(p, n.NetName)
        for t in n.Traces:
            if t is not None:
                trace_net.setdefault(t.Name, n.NetName)
    return pin_net, trace_net


def trace_net(trace, pin_net, trace_net_names):
    """The net name of ``trace``: the net listing it, else the net of its StartPin, else of its
    EndPin; None when it is on none (tables from net_tables)."""
    name = trace_net_names.get(trace.Name)
    for pin in (getattr(trace, "StartPin", ""), getattr(trace, "EndPin", "")):
        if name is None and pin:
            name = pin_net.get(pin)
    return name
