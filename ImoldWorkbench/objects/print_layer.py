"""PrintLayer (Part::FeaturePython): the process layers a screen printer prints for one forming
setup, as Part faces in sheet coordinates (mm), shown on the SubstrateMesh.

One PrintLayer per setup, owning one Part::Feature child per process layer of
app.print_geometry.LAYER_NAMES (conductor, dielectric, bridges, conductive_adhesive,
structural_adhesive, outline, fiducials), listed in ``LayerObjects``. Why children rather than
seven FeaturePython objects: the layers are one computation (the dielectric patches and the
fiducials' clear zones depend on all the copper), so one proxy builds them once, while each
child is still its own object a user hides, shows, selects or exports alone (``Visibility``,
saved in the file); the layer colours come from print_geometry.LAYER_STYLE.

Inputs: every trace and component on the setup (objects/print_layer_inputs.collect), linked in
``Inputs`` so FreeCAD recomputes the layer after them. A failing input makes FreeCAD skip this
object's execute, and a new trace is not linked yet: so the layer is also brought up to date
when the document's recompute has finished (``after_recompute``, called by objects/report's
observer, as objects/net.py does); a signature of the printed inputs skips needless rebuilds.
The same hook refreshes the strain annotations (objects/print_layer_annotations).

Results: ConductorArea, DielectricArea, BridgeArea, ConductiveAdhesiveArea, StructuralAdhesiveArea (mm^2),
Crossings, ConductiveDotCount, StructuralDotCount, LayerSummary (JSON of
PrintLayers.summary()), Warnings, Status (OK, WARN: warnings, ERROR: no layers, reasons in
Warnings). ``Fiducials`` (VectorList, sheet mm; FiducialsMode "Corners": the four corners inset
5 mm, rewritten on each recompute; "Custom": as given).
"""

import json

from ImoldWorkbench.app import print_geometry as pg
from ImoldWorkbench.app import restore_hooks
from ImoldWorkbench.app.doc_edit import all_or_nothing
from ImoldWorkbench.app.freecad_env import ensure_freecad
from ImoldWorkbench.app.properties import add_properties
from ImoldWorkbench.app.sketch_geometry import substrate_placement
from ImoldWorkbench.app.units import to_mm
from ImoldWorkbench.objects import object_types, report
from ImoldWorkbench.objects import print_layer_annotations as notes
from ImoldWorkbench.objects.print_layer_inputs import collect, signature
from ImoldWorkbench.objects.proxy_base import ProxyBase
from ImoldWorkbench.objects.stored_map import is_forming_setup

FreeCAD = ensure_freecad()

STATE_VERSION = 1
FIDUCIAL_MODES = ["Corners", "Custom"]
PARAMETERS = [
    ("App::PropertyLink", "Setup", "PrintLayer", "The FormingSetup whose sheet is printed", None),
    ("App::PropertyEnumeration", "FiducialsMode", "PrintLayer", "Corners: the four corners of "
     "the sheet inset 5 mm (recomputed); Custom: the Fiducials as given", FIDUCIAL_MODES),
    ("App::PropertyVectorList", "Fiducials", "PrintLayer", "Registration marks (x, y, 0), sheet "
     "mm", None),
    ("App::PropertyLength", "CrossoverMargin", "PrintLayer", "Reach of a dielectric crossover "
     "patch beyond the crossing copper", pg.CROSSOVER_MARGIN),
    ("App::PropertyLinkList", "Inputs", "PrintLayer", "The traces and components printed (kept "
     "by iMold)", None),
    ("App::PropertyLinkList", "LayerObjects", "PrintLayer", "One Part::Feature per process "
     "layer", None),
    ("App::PropertyLink", "AnnotationGroup", "PrintLayer", "Group of the strain annotations",
     None),
]
RESULTS = [
    ("App::PropertyString", "Status", "OK, WARN (see Warnings) or ERROR"),
    ("App::PropertyStringList", "Warnings", "What the print shop should know"),
    ("App::PropertyFloat", "ConductorArea", "Conductor layer area, mm^2"),
    ("App::PropertyFloat", "DielectricArea", "Dielectric crossover area, mm^2"),
    ("App::PropertyFloat", "BridgeArea", "Conductor bridge area (2nd pass over the "
     "dielectric), mm^2"),
    ("App::PropertyFloat", "ConductiveAdhesiveArea", "Conductive adhesive area, mm^2"),
    ("App::PropertyFloat", "StructuralAdhesiveArea", "Structural adhesive area, mm^2"),
    ("App::PropertyInteger", "Crossings", "Crossings of traces of different nets"),
    ("App::PropertyInteger", "ConductiveDotCount", "Conductive adhesive dots"),
    ("App::PropertyInteger", "StructuralDotCount", "Structural adhesive dots"),
    ("App::PropertyString", "LayerSummary", "JSON {layer: {polygons, holes, area_mm2, bounds}}"),
    ("App::PropertyLinkList", "Annotations", "The strain annotations (App::Annotation)"),
]
AREA_PROPERTY = {"conductor": "ConductorArea", "dielectric": "DielectricArea",
                 "bridges": "BridgeArea",
                 "conductive_adhesive": "ConductiveAdhesiveArea",
                 "structural_adhesive": "StructuralAdhesiveArea"}


def is_print_layer(obj):
    return object_types.is_of_type(obj, object_types.PRINT_LAYER)


def print_layers_of(setup):
    """The PrintLayer objects of ``setup`` (document order)."""
    return [o for o in setup.Document.Objects if is_print_layer(o) and o.Setup == setup]


def layer_object(obj, name):
    """The child Part::Feature of layer ``name`` (a LAYER_NAMES entry)."""
    for child in obj.LayerObjects:
        if child is not None and layer_name_of(child) == name:
            return child
    raise ValueError("print layer '%s' has no layer %r" % (obj.Label, name))


def set_layer_visible(obj, name, visible=True):
    """Show or hide one process layer (saved with the document)."""
    layer_object(obj, name).Visibility = bool(visible)


class PrintLayer(ProxyBase):
    """Proxy of a PrintLayer (Part::FeaturePython), see the module docstring."""

    TYPE = object_types.PRINT_LAYER
    STATE_VERSION = STATE_VERSION

    def __init__(self, obj):
        super().__init__(obj)
        add_properties(obj, PARAMETERS, RESULTS)
        for p in ("Inputs", "LayerObjects", "AnnotationGroup"):
            obj.setEditorMode(p, 1)

    def init_runtime(self):
        self.last_error = None
        self.last_key = None
        self.layers = None

    def onDocumentRestored(self, obj):
        self.init_runtime()
        add_properties(obj, PARAMETERS, RESULTS)
        restore_hooks.restored(obj)

    def execute(self, obj):
        try:
            self.update(obj)
        finally:
            report.request_refresh(obj.Document)

    def after_recompute(self, obj):
        """The document's recompute has finished (objects/report's observer): rebuild if the
        printed inputs changed (or execute was skipped), keep Inputs linked, refresh notes."""
        self.update(obj)
        inputs = list(self._inputs) if getattr(self, "_inputs", None) is not None else None
        if inputs is not None and list(obj.Inputs) != inputs:
            obj.Inputs = inputs
        if is_forming_setup(obj.Setup):
            traces = [o for o in (inputs or []) if object_types.is_of_type(o, object_types.TRACE)]
            comps = [o for o in (inputs or [])
                     if object_types.is_of_type(o, object_types.COMPONENT)]
            notes.sync(obj, notes.wanted(obj.Setup, traces, comps))
        obj.purgeTouched()

    def fiducials(self, obj, outline):
        if obj.FiducialsMode == "Corners":
            return [(float(x), float(y)) for x, y in pg.default_fiducials(outline)]
        return [(float(v.x), float(v.y)) for v in obj.Fiducials]

    def build(self, obj):
        """(PrintLayers, collected inputs) from the document, no document changes."""
        if not is_forming_setup(obj.Setup):
            raise ValueError("print layer '%s' has no forming setup (deleted?)" % obj.Label)
        data = collect(obj.Setup)
        fid = self.fiducials(obj, data["outline"])
        margin = to_mm(obj.CrossoverMargin)
        key = signature(data, fid, margin)
        if key == self.last_key and self.layers is not None:
            return self.layers, data, key
        layers = pg.build_print_layers(
            traces=data["traces"], pads=data["pads"], conductive_dots=data["conductive_dots"],
            structural_dots=data["structural_dots"], outline=data["outline"], fiducials=fid,
            crossover_margin=margin)
        return layers, data, key

    def update(self, obj):
        """Rebuild the layers when their inputs changed; a problem becomes Status ERROR."""
        try:
            layers, data, key = self.build(obj)
        except Exception as exc:
            self.last_error = exc
            self._inputs = None
            obj.Status = "ERROR"
            obj.Warnings = [" ".join(str(exc).split())]
            self.last_key = None
            return
        self.last_error = None
        self._inputs = data["trace_objects"] + data["component_objects"]
        if key == self.last_key and len(obj.LayerObjects) == len(pg.LAYER_NAMES):
            return
        self.write(obj, layers, data)
        self.layers, self.last_key = layers, key

    def write(self, obj, layers, data):
        V = FreeCAD.Vector
        if obj.FiducialsMode == "Corners":
            obj.Fiducials = [V(float(x), float(y), 0.0) for x, y in layers.fiducials]
        for name, prop in AREA_PROPERTY.items():
            setattr(obj, prop, float(layers.area(name)))
        obj.Crossings = len(layers.crossings)
        obj.ConductiveDotCount = len(layers.conductive_dots)
        obj.StructuralDotCount = len(layers.structural_dots)
        obj.LayerSummary = json.dumps(layers.summary(), sort_keys=True)
        warnings = list(data["warnings"]) + list(layers.warnings)
        obj.Warnings = warnings
        obj.Status = "WARN" if warnings else "OK"
        children = ensure_layer_objects(obj)
        try:
            place = substrate_placement(obj.Setup)
        except ValueError:
            place = FreeCAD.Placement()
        for name, child in zip(pg.LAYER_NAMES, children):
            shape = layer_shape(layers[name], outline_only=(name == "outline"))
            shape.Placement = place
            child.Shape = shape
            child.purgeTouched()
        obj.Shape = _empty_shape()
        self.layers = layers

    def layers_now(self, obj):
        """The current PrintLayers (rebuilt if needed; raises what build raises)."""
        layers, _data, key = self.build(obj)
        self.layers, self.last_key = layers, key
        return layers


def _empty_shape():
    import Part
    return Part.Shape()


def _wire(ring):
    import Part
    V = FreeCAD.Vector
    pts = [V(float(x), float(y), 0.0) for x, y in ring]
    return Part.makePolygon(pts + [pts[0]])


def polygon_face(exterior, holes=()):
    """A planar Part face of one print polygon (holes cut out)."""
    import Part
    face = Part.Face(_wire(exterior))
    if holes:
        face = face.cut(Part.Compound([Part.Face(_wire(h)) for h in holes]))
        face = face.Faces[0] if len(face.Faces) == 1 else face
    return face


def layer_shape(polygons, outline_only=False):
    """Part shape of a layer's polygons: faces (the outline: closed wires), sheet mm, z = 0."""
    import Part
    if not polygons:
        return Part.Shape()
    if outline_only:
        return Part.Compound([_wire(e) for e, _h in polygons])
    return Part.Compound([polygon_face(e, h) for e, h in polygons])


def ensure_layer_objects(obj):
    """The seven layer children (created when missing), in LAYER_NAMES order."""
    doc = obj.Document
    have = {}
    for child in obj.LayerObjects:
        if child is not None and doc.getObject(child.Name) is not None:
            name = layer_name_of(child)
            if name is not None:
                have[name] = child
    out = []
    for name in pg.LAYER_NAMES:
        child = have.get(name)
        if child is None:
            child = doc.addObject("Part::Feature", "PrintLayer_" + name)
            child.Label = "%s_%s" % (obj.Label, name)
            child.addProperty("App::PropertyString", "ImoldLayer", "PrintLayer",
                              "The process layer this object shows")
            child.ImoldLayer = name
            child.setEditorMode("ImoldLayer", 1)
            if FreeCAD.GuiUp:
                from ImoldWorkbench.viewproviders.view_print_layer import apply_layer_style
                apply_layer_style(child, name)
        out.append(child)
    if list(obj.LayerObjects) != out:
        obj.LayerObjects = out
    return out


def layer_name_of(child):
    """The LAYER_NAMES entry a layer child shows (its ImoldLayer), or None."""
    name = getattr(child, "ImoldLayer", None)
    return name if name in pg.LAYER_NAMES else None


def make_print_layer(setup, **props):
    """Create the PrintLayer of ``setup`` (a recomputed FormingSetup). props: fiducials
    ([(x, y)] sheet mm; sets FiducialsMode Custom), crossover_margin (mm), label, or property
    names (CrossoverMargin=...). Not recomputed (call doc.recompute())."""
    if not is_forming_setup(setup):
        raise ValueError("a print layer needs a FormingSetup, got %r"
                         % (getattr(setup, "Label", setup),))
    props = dict(props)
    label = props.pop("label", None)
    fid = props.pop("fiducials", props.pop("Fiducials", None))
    margin = props.pop("crossover_margin", props.pop("CrossoverMargin", None))
    known = {p[1] for p in PARAMETERS}
    for k in props:
        if k not in known:
            raise ValueError("make_print_layer: unknown property %r (known: fiducials, "
                             "crossover_margin, label, %s)" % (k, ", ".join(sorted(known))))
    if margin is not None:
        margin = to_mm(margin)
        if not margin >= 0:
            raise ValueError("crossover margin must be >= 0 mm, got %r" % margin)
    V = FreeCAD.Vector
    doc = setup.Document
    with all_or_nothing(doc, "New print layer"):
        obj = doc.addObject("Part::FeaturePython", "PrintLayer")
        PrintLayer(obj)
        obj.Label = label or "PrintLayer"
        obj.Setup = setup
        if margin is not None:
            obj.CrossoverMargin = margin
        if fid is not None:
            pts = []
            for p in fid:
                x, y = float(p[0]), float(p[1])
                pts.append(V(x, y, 0.0))
            obj.FiducialsMode = "Custom"
            obj.Fiducials = pts
        for k, v in props.items():
            setattr(obj, k, v)
        data = collect(setup)
        obj.Inputs = data["trace_objects"] + data["component_objects"]
        ensure_layer_objects(obj)
        notes.sync(obj, [])
        report.report_object(doc)
        if FreeCAD.GuiUp:
            from ImoldWorkbench.viewproviders.view_print_layer import ensure_view
            ensure_view(obj)
    return obj
