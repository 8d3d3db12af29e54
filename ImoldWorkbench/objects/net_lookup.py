"""Which objects are Nets, the nets of a setup and the net of a pin (shared by the Net object,
the copper analysis and routing)."""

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
