"""Read a KiCad netlist (``.net``, the s-expression "kicadsexpr" export) into components and nets.

Syntax read (Eeschema's File > Export > Netlist, KiCad format):

* KiCad 5/6 ``(export (version D) ...)`` and KiCad 7/8 ``(export (version "E") ...)``; KiCad 7/8
  quote every string, KiCad 5 only those with spaces or parentheses (the reader in kicad_sexpr
  takes both, and pin numbers such as ``1`` read back as the text "1", never as a float).
* ``(components (comp (ref R1) (value 10k) (footprint Lib:Name) (fields (field (name N) V) ...)
  (libsource (lib L) (part P) ...) (property (name N) (value V)) ...) ...)``.
* ``(nets (net (code 1) (name "/LED_A") (node (ref R1) (pin 1) (pinfunction A) (pintype
  passive)) ...) ...)``.
  ``design``, ``libparts`` and ``libraries`` are ignored (iMold needs parts, footprints, pins).

What is kept: each component's ref, value, footprint ("Lib:Name", from ``(footprint ...)``, else
from a ``Footprint`` field), footprint_name (the part after the colon, what a footprint library
is searched for), fields (the ``(fields ...)`` entries, then the ``(property ...)`` entries that
do not repeat a field name; a field without a value is ""), lib_id ("lib:part" of libsource).
Each net's code (int), name, nodes [(ref, pin)] in file order and {pin: pinfunction}. A net with
one node (KiCad 6+ names it ``unconnected-(R1-Pad2)``, KiCad 5 ``Net-(R1-Pad2)``) is kept and
marked ``is_unconnected``; a net with no node is dropped (there is nothing to connect).

Missing footprints: by default a component without a footprint (KiCad allows an empty one) is
an error naming every such ref, since iMold cannot place a part it has no pads for; with
``require_footprints=False`` it is kept with footprint "" and the caller decides.

Errors: KicadNetlistError (a ValueError) with ``source``, ``line``, ``column`` and ``reason``;
str() reads "board.net, line 12: reason". It is raised for s-expression syntax errors (line of
the fault), an unknown root, a comp without ref, duplicate refs, a node without ref or pin, a
node naming a ref that is not among the components, a pin listed in two nets, two nets of the
same name, a non-integer net code. Input never escapes as an internal exception.
"""

from dataclasses import dataclass, field

from ImoldWorkbench.Solver.kicad_sexpr import SexprError, SList, atom_text, child, children, parse

ROOT = "export"


class KicadNetlistError(ValueError):
    """A netlist that cannot be read: where (source, line, column) and why (reason)."""

    def __init__(self, source, line, reason, column=1):
        self.source, self.line, self.column, self.reason = source, line, column, reason
        super().__init__("%s, line %d: %s" % (source, line, reason))


@dataclass
class NetlistComponent:
    """One part: ref "R1", value "10k", footprint "Lib:Name" ("" when none), footprint_name
    (after the colon), fields {name: value}, lib_id "Device:R" ("" when none), line in the file."""
    ref: str
    value: str
    footprint: str
    footprint_name: str
    fields: dict = field(default_factory=dict)
    lib_id: str = ""
    line: int = 0


@dataclass
class NetlistNet:
    """One net: code (int), name, nodes [(ref, pin)], pin_functions {(ref, pin): function} for
    the nodes that give one, pin_types {(ref, pin): type}, line in the file."""
    code: int
    name: str
    nodes: list
    pin_functions: dict = field(default_factory=dict)
    pin_types: dict = field(default_factory=dict)
    line: int = 0

    @property
    def is_unconnected(self):
        """A net of one pin: nothing to route (KiCad's ``unconnected-(...)`` nets)."""
        return len(self.nodes) == 1

    def pin_names(self):
        """The nodes as iMold pin names ["R1.1", ...]."""
        return ["%s.%s" % node for node in self.nodes]


@dataclass
class Netlist:
    """A parsed netlist: components and nets in file order, the source (file name), the
    format version ("D", "E"...)."""
    components: list
    nets: list
    source: str = "<netlist>"
    version: str = ""

    def component(self, ref):
        """The component ``ref``; KeyError naming the refs there are otherwise."""
        for c in self.components:
            if c.ref == ref:
                return c
        raise KeyError("netlist %s has no component %r (it has %s)"
                       % (self.source, ref, ", ".join(c.ref for c in self.components) or "none"))

    def net_of(self, ref, pin):
        """The net holding pin ``pin`` of ``ref``, or None when no net lists it."""
        key = (str(ref), str(pin))
        for n in self.nets:
            if key in n.nodes:
                return n
        return None

    def net(self, name):
        """The net called ``name``; KeyError otherwise."""
        for n in self.nets:
            if n.name == name:
                return n
        raise KeyError("netlist %s has no net %r" % (self.source, name))

    def net_pins(self, include_unconnected=True):
        """{net name: ["R1.1", ...]}: the intended connectivity, as nets.analyse_nets takes it."""
        return {n.name: n.pin_names() for n in self.nets
                if include_unconnected or not n.is_unconnected}


def _err(source, node, reason):
    return KicadNetlistError(source, getattr(node, "line", 1), reason, getattr(node, "column", 1))


def _text(node, name, source, where, required=False):
    """The atom of ``(name ATOM)`` under ``node`` as text; None (or an error) when missing."""
    sub = child(node, name)
    if sub is None or len(sub) < 2 or isinstance(sub[1], SList):
        if required:
            raise _err(source, sub if sub is not None else node,
                       "%s has no (%s ...)" % (where, name) if sub is None
                       else "%s: (%s) has no value" % (where, name))
        return None
    return atom_text(sub[1])


def _fields(comp, source, where):
    """{name: value} of (fields (field (name N) V)) then (property (name N) (value V))."""
    out = {}
    for group in children(comp, "fields"):
        for f in children(group, "field"):
            name = _text(f, "name", source, "%s field" % where, required=True)
            values = [atom_text(a) for a in f[1:] if not isinstance(a, SList)]
            out[name] = values[0] if values else ""
    for p in children(comp, "property"):
        name = _text(p, "name", source, "%s property" % where, required=True)
        if name not in out:
            value = _text(p, "value", source, "%s property %r" % (where, name))
            out[name] = "" if value is None else value
    return out


def _component(comp, source):
    ref = _text(comp, "ref", source, "component", required=True)
    where = "component %r" % ref
    value = _text(comp, "value", source, where) or ""
    fields = _fields(comp, source, where)
    footprint = _text(comp, "footprint", source, where)
    if not footprint:
        footprint = fields.get("Footprint", "") or ""
    footprint = footprint.strip()
    lib = child(comp, "libsource")
    lib_id = ""
    if lib is not None:
        lname = _text(lib, "lib", source, where) or ""
        part = _text(lib, "part", source, where) or ""
        lib_id = "%s:%s" % (lname, part) if lname else part
    return NetlistComponent(ref=ref, value=value, footprint=footprint,
                            footprint_name=footprint.rpartition(":")[2], fields=fields,
                            lib_id=lib_id, line=comp.line)


def _net(node, source, refs):
    code_text = _text(node, "code", source, "net", required=True)
    try:
        code = int(code_text)
    except ValueError:
        raise _err(source, child(node, "code"),
                   "net code %r is not an integer" % code_text) from None
    name = _text(node, "name", source, "net %s" % code_text)
    name = "" if name is None else name
    where = "net %r" % name
    nodes, functions, types = [], {}, {}
    for nd in children(node, "node"):
        ref = _text(nd, "ref", source, "%s node" % where, required=True)
        pin = _text(nd, "pin", source, "%s node %s" % (where, ref), required=True)
        if ref not in refs:
            raise _err(source, nd, "%s node names component %r, which is not among the "
                                   "components" % (where, ref))
        key = (ref, pin)
        if key in nodes:
            raise _err(source, nd, "%s lists pin %s.%s twice" % (where, ref, pin))
        nodes.append(key)
        func = _text(nd, "pinfunction", source, where)
        if func is not None:
            functions[key] = func
        ptype = _text(nd, "pintype", source, where)
        if ptype is not None:
            types[key] = ptype
    return NetlistNet(code=code, name=name, nodes=nodes, pin_functions=functions,
                      pin_types=types, line=node.line)


def netlist_from_sexpr(root, source="<netlist>", require_footprints=True):
    """A Netlist from the parsed top-level list of a .net file (see the module docstring)."""
    if root.head != ROOT:
        raise _err(source, root, "not a KiCad netlist: the file starts with (%s ...), expected "
                                 "(export ...) (save the netlist in KiCad's own s-expression "
                                 "format, not OrcadPCB2, Cadstar or SPICE)" % (root.head or "?"))
    version = _text(root, "version", source, "export") or ""
    comps_node = child(root, "components")
    if comps_node is None:
        raise _err(source, root, "the netlist has no (components ...) section")
    components, by_ref = [], {}
    for comp in children(comps_node, "comp"):
        c = _component(comp, source)
        if c.ref in by_ref:
            raise _err(source, comp, "component %r appears twice (first at line %d); refs must "
                                     "be unique (annotate the schematic)"
                       % (c.ref, by_ref[c.ref].line))
        by_ref[c.ref] = c
        components.append(c)
    if require_footprints:
        missing = [c for c in components if not c.footprint]
        if missing:
            raise KicadNetlistError(source, missing[0].line, "%s without a footprint (iMold "
                                    "needs one to place the part; assign it in KiCad, or read "
                                    "with require_footprints=False): %s" % (
                                        "component" if len(missing) == 1 else
                                        "%d components" % len(missing),
                                        ", ".join("%s (line %d)" % (c.ref, c.line)
                                                  for c in missing)))
    nets, seen_pin, seen_name = [], {}, {}
    nets_node = child(root, "nets")
    for node in children(nets_node, "net") if nets_node is not None else ():
        n = _net(node, source, by_ref)
        if not n.nodes:
            continue                       # nothing to connect; KiCad writes these rarely
        if n.name in seen_name:
            raise _err(source, node, "net name %r is used twice (first at line %d)"
                       % (n.name, seen_name[n.name]))
        seen_name[n.name] = n.line
        for key in n.nodes:
            if key in seen_pin:
                raise _err(source, node, "pin %s.%s is in net %r and in net %r (line %d); a pin "
                                         "belongs to one net" % (key[0], key[1], n.name,
                                                                 seen_pin[key][0],
                                                                 seen_pin[key][1]))
            seen_pin[key] = (n.name, n.line)
        nets.append(n)
    return Netlist(components=components, nets=nets, source=source, version=version)


def parse_kicad_netlist(text, source="<netlist>", require_footprints=True):
    """A Netlist from the text of a KiCad .net file; KicadNetlistError (file, line, reason)
    when it does not parse or is not a netlist iMold can use."""
    try:
        root = parse(text, source)
    except SexprError as exc:
        raise KicadNetlistError(exc.source, exc.line, exc.reason, exc.column) from None
    return netlist_from_sexpr(root, source, require_footprints)


def load_kicad_netlist(path, require_footprints=True):
    """A Netlist from a .net file on disk (UTF-8)."""
    try:
        with open(path, encoding="utf-8") as fh:
            text = fh.read()
    except UnicodeDecodeError as exc:
        raise KicadNetlistError(str(path), 1, "not UTF-8 text (%s)" % exc) from None
    except OSError as exc:
        raise KicadNetlistError(str(path), 1, "cannot read the file: %s"
                                % (exc.strerror or exc)) from None
    return parse_kicad_netlist(text, str(path), require_footprints)
