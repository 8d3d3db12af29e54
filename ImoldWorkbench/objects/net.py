"""Net (Part::FeaturePython): pins that must be connected, the traces between them, and whether
the printed copper really connects them (opens), touches other nets (shorts) or ends in nothing
(dangling), with the net's formed resistance.

Pins are named ``<Reference>.<pad number>`` ("U1.1"); the traces of a net are its ``Traces``
plus every trace whose StartPin or EndPin is one of its pins. Connectivity is geometric, on the
flat sheet (what the printer prints): Solver.nets.analyse_nets over all copper of the net's
forming setup (every component's pads and every trace buffered by half its width), so a short
against another net's trace is found whichever net declared it. Results are properties; the
Shape is the ratsnest: straight lines on the substrate (sheet mm, placed with the SubstrateMesh)
between the islands of copper that are not connected yet, nearest pins first (a minimum
spanning tree over the islands).

Status: PASS (connected, no short, no dangling trace), FAIL (reasons say which), ERROR (a pin
that does not exist, a pin in two nets, no forming setup): never an exception that leaves the
document half-changed.
"""

import json
import math

from ImoldWorkbench.app.doc_edit import all_or_nothing
from ImoldWorkbench.app import restore_hooks
from ImoldWorkbench.app.freecad_env import ensure_freecad
from ImoldWorkbench.app.properties import add_properties
from ImoldWorkbench.app.sketch_geometry import substrate_placement
from ImoldWorkbench.app.units import to_mm
from ImoldWorkbench.objects import component, object_types, read_scope, report
from ImoldWorkbench.objects.net_analysis import analyse_setup
from ImoldWorkbench.objects.net_lookup import is_net, net_of_pin, nets_of  # noqa: F401 (API)
from ImoldWorkbench.objects.proxy_base import ProxyBase
from ImoldWorkbench.objects.stored_map import is_forming_setup

FreeCAD = ensure_freecad()

STATE_VERSION = 1
DEFAULT_CLEARANCE_MM = 0.3
NET_PARAMETERS = [
    ("App::PropertyLink", "Setup", "Net", "The FormingSetup whose sheet the net is printed on",
     None),
    ("App::PropertyString", "NetName", "Net", "Name of the net (e.g. /LED_A, from KiCad)", ""),
    ("App::PropertyStringList", "Pins", "Net", "Pins of the net, <Reference>.<pad> (U1.1)", None),
    ("App::PropertyLinkList", "Traces", "Net", "Traces of the net (besides those whose "
     "StartPin / EndPin is one of its pins)", None),
    ("App::PropertyLength", "Clearance", "Net", "Smallest printed gap to copper of another "
     "net on the flat sheet; closer is a short", DEFAULT_CLEARANCE_MM),
    ("App::PropertyLinkList", "PinComponents", "Net", "The components of the pins (kept by "
     "iMold, so moving a part recomputes the net)", None),
]
NET_RESULTS = [
    ("App::PropertyString", "Status", "PASS, FAIL or ERROR (empty until computed)"),
    ("App::PropertyStringList", "Reasons", "Why the net fails"),
    ("App::PropertyBool", "Open", "Some pins are not connected by copper"),
    ("App::PropertyInteger", "Islands", "Groups of pins connected by copper (1 = connected)"),
    ("App::PropertyStringList", "Unrouted", "Connections still missing (ratsnest), pin - pin"),
    ("App::PropertyStringList", "Shorts", "Copper of other nets touching or closer than the "
     "clearance"),
    ("App::PropertyStringList", "Dangling", "Trace ends of this net touching nothing"),
    ("App::PropertyStringList", "NetTraces", "Names of the traces found on the net"),
    ("App::PropertyFloat", "Resistance3D", "Formed resistance of the net's copper path, ohm "
     "(two pins: the series path between them; more: see PairResistances)"),
    ("App::PropertyString", "PairResistances", "JSON {\"A - B\": ohm} per pin pair, formed"),
    ("App::PropertyColor", "StatusColor", "Green PASS, red FAIL/ERROR"),
]
PASS_COLOR = (0.0, 0.67, 0.0)
FAIL_COLOR = (0.9, 0.0, 0.0)
RATSNEST_COLOR = (0.95, 0.6, 0.0)


def _check_pin_names(pins):
    out = []
    for p in pins:
        if not isinstance(p, str) or "." not in p or p.startswith(".") or p.endswith("."):
            raise ValueError("a pin is named <Reference>.<pad> (e.g. U1.1), got %r" % (p,))
        if p in out:
            raise ValueError("pin %s is listed twice" % p)
        out.append(p)
    return out


class Net(ProxyBase):
    """Proxy of a Net (Part::FeaturePython), see the module docstring."""

    TYPE = object_types.NET
    STATE_VERSION = STATE_VERSION

    def __init__(self, obj):
        super().__init__(obj)
        add_properties(obj, NET_PARAMETERS, NET_RESULTS)
        obj.setEditorMode("PinComponents", 1)

    def init_runtime(self):
        self.last_error = None

    def onDocumentRestored(self, obj):
        self.init_runtime()
        add_properties(obj, NET_PARAMETERS, NET_RESULTS)
        obj.setEditorMode("PinComponents", 1)
        restore_hooks.restored(obj)

    def onChanged(self, obj, prop):
        if prop == "Pins" and "PinComponents" in obj.PropertiesList:
            component.link_pin_components(obj, obj.Pins)

    def execute(self, obj):
        doc = obj.Document
        report.request_refresh(doc)
        if getattr(doc, "Recomputing", False):
            # inside a document recompute: the traces and parts of every net are not all done
            # yet, and after_recompute (called once the recompute ends) analyses the copper
            # once for all nets; computing here too would analyse it once per net
            return
        self.update(obj)

    def after_recompute(self, obj):
        """Called when the document's recompute has finished (objects/report): a short or an
        open depends on copper this net does not link (other nets' traces, any part), so the
        results are brought up to date with everything else, and the net left untouched."""
        self.update(obj)
        obj.purgeTouched()

    def update(self, obj):
        """Compute and write the results; a problem becomes Status ERROR with its reason."""
        try:
            result = self.compute(obj)
        except Exception as exc:
            self.last_error = exc
            obj.Status = "ERROR"
            obj.Reasons = [" ".join(str(exc).split())]
            obj.StatusColor = FAIL_COLOR
            obj.Shape = _ratsnest_shape(obj, [])
            return
        self.last_error = None
        self.write(obj, result)

    def compute(self, obj):
        """This net's entry of the setup's copper analysis (dict), without document changes."""
        if not is_forming_setup(obj.Setup):
            raise ValueError("net '%s' has no forming setup (deleted?)" % obj.NetName)
        with read_scope.reading(obj.Document):
            return self._compute(obj)

    def _compute(self, obj):
        owners = component.pin_owners(obj.Document)
        for p in obj.Pins:
            # find_pin only for a pin that is not there: it names the close matches
            comp, _num = owners[p] if p in owners else component.find_pin(obj.Document, p)
            if comp.Setup != obj.Setup:
                raise ValueError("pin %s belongs to %s on another forming setup"
                                 % (p, comp.Reference))
        for other in nets_of(obj.Setup):
            if other is not obj and other.NetName == obj.NetName:
                raise ValueError("two nets are named '%s' on setup '%s'"
                                 % (obj.NetName, obj.Setup.Label))
            both = sorted(set(other.Pins) & set(obj.Pins)) if other is not obj else []
            if both:
                raise ValueError("pin %s is in net '%s' and in net '%s'"
                                 % (both[0], obj.NetName, other.NetName))
        return analyse_setup(obj.Setup)[obj.NetName]

    def write(self, obj, res):
        obj.Open = bool(res["open"])
        obj.Islands = int(res["islands"])
        obj.Unrouted = ["%s - %s" % (a, b) for a, b, _pa, _pb in res["unrouted"]]
        obj.Shorts = list(res["shorts"])
        obj.Dangling = list(res["dangling"])
        obj.NetTraces = list(res["traces"])
        r = res["resistance_ohm"]
        obj.Resistance3D = float(r) if r is not None and math.isfinite(r) else 0.0
        obj.PairResistances = json.dumps(res["pair_resistances"], sort_keys=True)
        reasons = []
        if res["open"]:
            reasons.append("open: %d pins in %d groups not connected (%s)"
                           % (len(obj.Pins), res["islands"], "; ".join(obj.Unrouted)))
        reasons += ["short: " + s for s in res["shorts"]]
        reasons += ["dangling: " + d for d in res["dangling"]]
        obj.Reasons = reasons
        obj.Status = "FAIL" if reasons else "PASS"
        obj.StatusColor = FAIL_COLOR if reasons else PASS_COLOR
        obj.Shape = _ratsnest_shape(obj, [(pa, pb) for _a, _b, pa, pb in res["unrouted"]])

    def report_row(self, obj):
        return net_row(obj)


def _ratsnest_shape(obj, segments):
    """Lines between sheet points [(p (2,), q (2,))], placed on the displayed substrate."""
    import Part
    V = FreeCAD.Vector
    edges = [Part.LineSegment(V(float(p[0]), float(p[1]), 0.0),
                              V(float(q[0]), float(q[1]), 0.0)).toShape()
             for p, q in segments if math.hypot(q[0] - p[0], q[1] - p[1]) > 1e-9]
    if not edges:
        return Part.Shape()
    shape = Part.Compound(edges)
    if is_forming_setup(obj.Setup) and obj.Setup.SubstrateMesh is not None:
        shape.Placement = substrate_placement(obj.Setup)
    return shape


def _net_error(n):
    err = getattr(getattr(n, "Proxy", None), "last_error", None)
    if err is not None:
        return " ".join(str(err).split())
    state = list(getattr(n, "State", []) or [])
    if "Invalid" in state or "Error" in state:
        return n.getStatusString() or "recompute failed"
    return None


def net_row(n):
    """JSON-safe dict of one net (the report row and check() entry)."""
    err = _net_error(n)
    status = "ERROR" if err else (n.Status or "NOT COMPUTED")
    try:
        pairs = json.loads(n.PairResistances) if n.PairResistances else {}
    except ValueError:
        pairs = {}
    return {"kind": "net", "name": n.Name, "label": n.Label, "net": n.NetName, "status": status,
            "reasons": [err] if err else list(n.Reasons), "pins": list(n.Pins),
            "traces": [] if err else list(n.NetTraces), "open": None if err else bool(n.Open),
            "islands": None if err else int(n.Islands),
            "unrouted": [] if err else list(n.Unrouted),
            "shorts": [] if err else list(n.Shorts),
            "dangling": [] if err else list(n.Dangling),
            "resistance3d_ohm": None if err or not n.NetTraces else float(n.Resistance3D),
            "pair_resistances_ohm": {} if err else pairs,
            "clearance_mm": float(n.Clearance.Value)}


def make_net(setup, name, pins=(), traces=(), clearance=DEFAULT_CLEARANCE_MM, label=None):
    """Create a Net called ``name`` on ``setup`` with ``pins`` (names U1.1 ...; each must exist
    and be in no other net) and ``traces`` (Trace objects). Clearance mm. Not recomputed."""
    if not is_forming_setup(setup):
        raise ValueError("a net needs a FormingSetup, got %r" % (getattr(setup, "Label", setup),))
    name = str(name).strip()
    if not name:
        raise ValueError("a net needs a name")
    pins = _check_pin_names(list(pins))
    doc = setup.Document
    for other in nets_of(setup):
        if other.NetName == name:
            raise ValueError("setup '%s' already has a net named '%s'" % (setup.Label, name))
        both = sorted(set(other.Pins) & set(pins))
        if both:
            raise ValueError("pin %s is already in net '%s'" % (both[0], other.NetName))
    for p in pins:
        comp, _num = component.find_pin(doc, p)
        if comp.Setup != setup:
            raise ValueError("pin %s belongs to %s on another forming setup" % (p, comp.Reference))
    from ImoldWorkbench.objects.trace import is_trace
    traces = list(traces)
    for t in traces:
        if not is_trace(t) or t.Setup != setup:
            raise ValueError("%r is not a trace on setup '%s'"
                             % (getattr(t, "Label", t), setup.Label))
    clearance = to_mm(clearance)
    if not (math.isfinite(clearance) and clearance >= 0):
        raise ValueError("net clearance must be >= 0 mm, got %g" % clearance)
    with all_or_nothing(doc, "New net"):
        obj = doc.addObject("Part::FeaturePython", "Net")
        Net(obj)
        obj.Label = "Net " + name
        if label:
            obj.Label = label
        obj.Setup = setup
        obj.NetName = name
        obj.Clearance = clearance
        obj.Pins = pins
        obj.Traces = traces
        report.report_object(doc)
        if FreeCAD.GuiUp:
            from ImoldWorkbench.viewproviders.view_net import ensure_view
            ensure_view(obj)
    return obj


def add_trace(net, trace):
    """Put ``trace`` on ``net`` (its Traces list); no recompute."""
    if trace not in net.Traces:
        net.Traces = list(net.Traces) + [trace]


def remove_net(obj):
    """Delete a Net (its traces and pins stay)."""
    doc = obj.Document
    doc.removeObject(obj.Name)
    report.refresh_report(doc)

