"""Component (Part::FeaturePython): a rigid SMD part (or a touch pad, FFC tail...) mounted on the
flat sheet before forming, its placement check, its pads on the formed part and its adhesive.

A component links a FormingSetup and sits at sheet (X, Y) mm (the substrate's (u, v), like the
substrate sketches), rotated Rotation degrees counter-clockwise. Its footprint is a library
record (``Package``) copied into ``FootprintData`` (JSON, Solver.footprint to_dict) when it is
created or its Package changes, so a document opens anywhere without the user's library.
On recompute: Solver.placement.check_component against the limits (properties whose defaults
are app/component_shapes.limit_defaults: PlacementLimits, then the preferences, then the
setup's material), then two more rules: a courtyard overlapping another component's on the same
setup FAILs both, a Reference used twice is an ERROR for both. Status PASS/FAIL/ERROR,
Reasons and the values are properties; the Shape is the part on the formed surface (pads as
triangulated faces on it, the body box on the local best-fit plane, pin-1 mark) and a
Part::Feature child ``<Name>_Sheet`` (link ``SubstrateView``) draws it on the sheet with the
SubstrateMesh's Placement. Bad input never breaks the object: a courtyard off the sheet, a
missing setup or one without results, an unknown package give Status ERROR with the reason.

Pins are named "<Reference>.<pad number>" ("U1.1"): pins(), pin_polygon(), find_pin().
Shapes: polygons (k,2) sheet mm; dots (k,3) rows (x, y, diameter) mm.
"""

import math

import numpy as np

from ImoldWorkbench.app import component_shapes as shapes
from ImoldWorkbench.app import restore_hooks
from ImoldWorkbench.app.doc_edit import all_or_nothing
from ImoldWorkbench.app.footprint_library import footprint as library_footprint
from ImoldWorkbench.app.freecad_env import ensure_freecad
from ImoldWorkbench.app.properties import add_properties
from ImoldWorkbench.app.units import to_mm
from ImoldWorkbench.objects import object_types, report
from ImoldWorkbench.objects.component_geometry import (  # the pin functions re-exported
    all_components, material_record, value_of, resolve_package, components_of, conflicts,
    courtyard, find_pin, footprint_of, is_component, limits_of, link_pin_components,
    pin_owners, pin_polygon, pins,
    placed_footprint, set_footprint, touch_conflicting)
from ImoldWorkbench.objects.proxy_base import ProxyBase
from ImoldWorkbench.objects.stored_map import get_forming_map, is_forming_setup
from ImoldWorkbench.Solver.footprint import Footprint
from ImoldWorkbench.Solver.placement import check_component

FreeCAD = ensure_freecad()

__all__ = ["Component", "make_component", "remove_component", "suggest_placement",
           "place_components",
           "component_row", "is_component", "components_of", "courtyard", "pins",
           "pin_polygon", "find_pin", "pin_owners", "link_pin_components", "footprint_of",
           "set_footprint", "conflicts"]
STATE_VERSION = 1
PASS_COLOR = (0.0, 0.67, 0.0)
FAIL_COLOR = (0.9, 0.0, 0.0)
PARAMETERS = [
    # (type, name, group, tooltip, default)
    ("App::PropertyLink", "Setup", "Component", "The FormingSetup whose sheet the part is on",
     None),
    ("App::PropertyString", "Package", "Component", "Footprint library name (R_0603_1608Metric, "
     "FFC_P1.00mm_N08, Library:Footprint of KiCad ...)", ""),
    ("App::PropertyString", "FootprintData", "Component", "The footprint record (JSON), copied "
     "from the library when Package changes: the document needs no library", ""),
    ("App::PropertyString", "FootprintOf", "Component", "Package the FootprintData was copied "
     "for", ""),
    ("App::PropertyString", "Reference", "Component", "Reference designator (U1, R3): unique; "
     "pins are <Reference>.<pad number>", ""),
    ("App::PropertyString", "Value", "Component", "Value (10k, 100n, LED red ...)", ""),
    ("App::PropertyDistance", "X", "Position", "Sheet x of the package centre", 0.0),
    ("App::PropertyDistance", "Y", "Position", "Sheet y of the package centre", 0.0),
    ("App::PropertyAngle", "Rotation", "Position", "Rotation on the sheet, CCW", 0.0),
    ("App::PropertyIntegerList", "AllowedRotations", "Position",
     "Rotations (deg) Suggest placement may choose", [0, 90, 180, 270]),
] + [(t, name, "Limits", tip, default) for name, t, _k, _p, default, tip in shapes.LIMITS] + [
    ("App::PropertyLength", "BodyHeight", "Mounting", "Body height above the sheet (default: "
     "the footprint's; 0 = nothing stands up)", 0.0),
    ("App::PropertyFloat", "ConductiveDotFraction", "Mounting",
     "Conductive adhesive dot area / pad area (one dot per pad; default 0.5, 0 = none: printed "
     "electrodes and FFC tails)", 0.5),
    ("App::PropertyInteger", "StructuralDots", "Mounting", "Structural adhesive dots under the "
     "body (default 1; 0 for touch pads and FFC tails)", 1),
    ("App::PropertyLength", "StructuralDotDiameter", "Mounting", "Structural dot diameter "
     "(default half the body's shorter side)", 0.0),
]
RESULTS = [
    ("App::PropertyString", "Status", "PASS, FAIL or ERROR (empty until computed)"),
    ("App::PropertyStringList", "Reasons", "Why the part fails or cannot be checked"),
    ("App::PropertyFloat", "MaxStrainValue", "Largest principal strain under the courtyard"),
    ("App::PropertyFloat", "ArealMinValue", "Smallest areal stretch under the courtyard"),
    ("App::PropertyFloat", "ArealMaxValue", "Largest areal stretch under the courtyard"),
    ("App::PropertyLength", "FlatnessValue", "Largest distance from the best-fit plane"),
    ("App::PropertyAngle", "TiltValue", "Angle of the plane's normal from the draw direction"),
    ("App::PropertyFloat", "MinPadDistanceValue", "Smallest pad distance (mm) to a sharp edge "
     "or high-strain zone; -1 = the sheet has none"),
    ("App::PropertyFloat", "Margin", "Normalised slack of the tightest rule (>= 0 passes)"),
    ("App::PropertyString", "WorstRule", "The tightest rule"),
    ("App::PropertyVector", "WorstAt2D", "Its worst spot on the sheet (x, y, 0) mm"),
    ("App::PropertyVector", "WorstAt3D", "Its worst spot on the part (mm)"),
    ("App::PropertyStringList", "PadNumbers", "Pad numbers, in footprint order"),
    ("App::PropertyVectorList", "PadCenters2D", "Pad centres on the sheet (x, y, 0) mm"),
    ("App::PropertyVectorList", "PadCenters3D", "Pad centres on the part (mm)"),
    ("App::PropertyVectorList", "ConductiveDots", "Conductive dots (x, y, diameter) sheet mm"),
    ("App::PropertyVectorList", "StructuralDotsAt", "Structural dots (x, y, diameter) sheet mm"),
    ("App::PropertyStringList", "Conflicts", "Components whose courtyard overlaps this one or "
     "that use the same Reference (object names)"),
    ("App::PropertyColor", "StatusColor", "Green PASS, red FAIL or ERROR"),
    ("App::PropertyLink", "SubstrateView", "Part::Feature child drawing the part on the sheet"),
]
_ALIASES = {"body_height": "BodyHeight", "conductive_dot_fraction": "ConductiveDotFraction",
            "structural_dots": "StructuralDots", "structural_dot_diameter":
            "StructuralDotDiameter", "allowed_rotations": "AllowedRotations", "max_strain":
            "MaxStrain", "areal_min": "ArealMin", "areal_max": "ArealMax", "flatness": "Flatness",
            "max_tilt": "MaxTilt", "min_pad_distance": "MinPadDistance",
            "sharp_edge_angle": "SharpEdgeAngle", "hazard_strain": "HazardStrain"}
SETTABLE = set(_ALIASES.values())


class Component(ProxyBase):
    """Proxy of a Component (Part::FeaturePython), see the module docstring."""

    TYPE = object_types.COMPONENT
    STATE_VERSION = STATE_VERSION

    def __init__(self, obj):
        super().__init__(obj)
        add_properties(obj, PARAMETERS, RESULTS)
        obj.setEditorMode("FootprintOf", 2)

    def init_runtime(self):
        self.last_error = None        # exception of the last failed recompute (a bug)
        self.fp_cache = None

    def onDocumentRestored(self, obj):
        self.init_runtime()
        add_properties(obj, PARAMETERS, RESULTS)
        restore_hooks.restored(obj)

    def onChanged(self, obj, prop):
        if "SubstrateView" not in obj.PropertiesList or getattr(obj.Document, "Restoring", False):
            return
        if prop == "Package":
            try:
                resolve_package(obj)
            except ValueError:
                pass                  # the recompute names it (Status ERROR)
        if prop in ("X", "Y", "Rotation", "FootprintData", "Reference", "Setup"):
            touch_conflicting(obj)

    def compute(self, obj):
        """Everything the component shows, without touching the document except for the
        footprint copy of a changed Package (dict: status, reasons, check, placed, fmap,
        conflicts)."""
        out = {"check": None, "placed": None, "fmap": None, "conflicts": []}
        try:
            resolve_package(obj)
            out["placed"] = placed_footprint(obj)
        except ValueError as exc:
            return dict(out, status="ERROR", reasons=[str(exc)])
        setup = obj.Setup
        if setup is None:
            return dict(out, status="ERROR", reasons=[
                "component %s has no forming setup (deleted?): link one in its Setup property"
                % obj.Reference])
        if not is_forming_setup(setup):
            return dict(out, status="ERROR", reasons=["component %s: Setup %r is not a "
                                                      "FormingSetup" % (obj.Reference,
                                                                        setup.Label)])
        try:
            out["fmap"] = get_forming_map(setup)
            limits = limits_of(obj)
        except ValueError as exc:
            return dict(out, status="ERROR", reasons=["component %s: %s" % (obj.Reference, exc)])
        placed = out["placed"]
        check = check_component(out["fmap"], placed.footprint, placed.x, placed.y,
                                placed.rotation, limits)
        status, reasons = check.status, list(check.reasons)
        out["conflicts"] = conflicts(obj)
        for _other, kind, why in out["conflicts"]:
            reasons.append(why)
            # a duplicate reference makes the pin names ambiguous: no verdict at all
            if kind == "reference":
                status = "ERROR"
            elif status == "PASS":
                status = "FAIL"
        return dict(out, status=status, reasons=reasons, check=check)

    def execute(self, obj):
        try:
            try:
                self.write(obj, self.compute(obj))
            except Exception as exc:
                self.last_error = exc
                raise
            self.last_error = None
        finally:
            # The report does not depend on components (see Report): it is rewritten once
            # this document's recompute ends, as for traces.
            report.request_refresh(obj.Document)

    def write(self, obj, out):
        import Part
        V = FreeCAD.Vector
        check, placed, fmap, status = out["check"], out["placed"], out["fmap"], out["status"]
        ok = check is not None and check.status != "ERROR"
        vals = check.values if ok else {}
        pad_d = vals.get("min_pad_distance_mm", -1.0)
        obj.MaxStrainValue = vals.get("max_strain", 0.0)
        obj.ArealMinValue = vals.get("areal_min", 0.0)
        obj.ArealMaxValue = vals.get("areal_max", 0.0)
        obj.FlatnessValue = vals.get("flatness_mm", 0.0)
        obj.TiltValue = vals.get("tilt_deg", 0.0)
        obj.MinPadDistanceValue = pad_d if math.isfinite(pad_d) else -1.0
        obj.Margin = vals.get("margin", 0.0)
        where = vals.get("where") or {"rule": "", "sheet": (0, 0), "3d": (0, 0, 0)}
        obj.WorstRule = where["rule"]
        obj.WorstAt2D = V(where["sheet"][0], where["sheet"][1], 0)
        obj.WorstAt3D = V(*where["3d"])
        shape, sheet = Part.Shape(), Part.Shape()
        obj.PadCenters3D = []
        if placed is not None:
            fp = placed.footprint
            obj.PadNumbers = [p.number for p in placed.pads]
            obj.PadCenters2D = [V(float(p.center[0]), float(p.center[1]), 0) for p in placed.pads]
            cdots = shapes.conductive_dots(fp, placed, float(obj.ConductiveDotFraction))
            sdots = shapes.structural_dots(fp, placed.x, placed.y, placed.rotation,
                                           max(0, int(obj.StructuralDots)),
                                           to_mm(obj.StructuralDotDiameter))
            obj.ConductiveDots = [V(*map(float, r)) for r in cdots]
            obj.StructuralDotsAt = [V(*map(float, r)) for r in sdots]
            sheet = shapes.sheet_shape(placed, cdots, sdots)
            if ok:
                centres = fmap.to_3d(np.array([p.center for p in placed.pads]))
                obj.PadCenters3D = [V(*map(float, c)) for c in centres]
                frame = shapes.local_frame(fmap, placed)
                shape = shapes.formed_shape(fmap, placed, frame, to_mm(obj.BodyHeight))
        obj.Shape = shape
        obj.Status = status
        obj.Reasons = list(out["reasons"])
        obj.Conflicts = [o.Name for o, _kind, _why in out["conflicts"]]
        obj.StatusColor = PASS_COLOR if status == "PASS" else FAIL_COLOR
        child = obj.SubstrateView
        if child is not None:
            child.Shape = sheet
            sub = getattr(obj.Setup, "SubstrateMesh", None) if obj.Setup is not None else None
            if sub is not None:
                child.Placement = sub.Placement
            # an input of this object in FreeCAD's graph (it links it): not left touched
            child.purgeTouched()

    def report_row(self, obj):
        """This component's row of the iMold report (see component_row)."""
        return component_row(obj)


def _component_error(c):
    """Why the component's stored results are not current (None when they are)."""
    err = getattr(getattr(c, "Proxy", None), "last_error", None)
    if err is not None:
        return " ".join(str(err).split())
    state = list(getattr(c, "State", []) or [])
    if "Invalid" in state or "Error" in state:
        try:
            return c.getStatusString()
        except Exception:
            return "recompute failed"
    if "Touched" in state and c.Setup is not None:
        dstate = list(getattr(c.Setup, "State", []) or [])
        if "Invalid" in dstate or "Error" in dstate:
            dep = c.Setup
            err = getattr(getattr(dep, "Proxy", None), "last_error", None)
            msg = " ".join(str(err).split()) if err is not None else dep.getStatusString()
            return "not recomputed because '%s' failed: %s" % (dep.Label, msg)
    return None


RESULT_KEYS = ("max_strain", "areal_min", "areal_max", "flatness_mm", "tilt_deg",
               "min_pad_distance_mm", "margin", "worst_rule", "worst_at_2d", "worst_at_3d")


def component_row(c):
    """JSON-safe dict of one component (the report row and check() entry); see
    cli/check_command.py for the fields. Values are None when the status is ERROR."""
    err = _component_error(c)
    status = "ERROR" if err else (c.Status or "NOT COMPUTED")
    pads = [{"number": n, "x": float(p.x), "y": float(p.y)}
            for n, p in zip(c.PadNumbers, c.PadCenters2D)]
    pad_d = float(c.MinPadDistanceValue)
    row = {"kind": "component", "name": c.Name, "label": c.Label, "reference": c.Reference,
           "value": c.Value, "package": c.Package,
           "setup": c.Setup.Label if c.Setup is not None else None,
           "x_mm": value_of(c.X), "y_mm": value_of(c.Y),
           "rotation_deg": value_of(c.Rotation),
           "status": status, "reasons": [err] if err else list(c.Reasons),
           "max_strain": float(c.MaxStrainValue), "areal_min": float(c.ArealMinValue),
           "areal_max": float(c.ArealMaxValue), "flatness_mm": value_of(c.FlatnessValue),
           "tilt_deg": value_of(c.TiltValue),
           "min_pad_distance_mm": pad_d if pad_d >= 0 else None,
           "margin": float(c.Margin), "worst_rule": c.WorstRule or None,
           "worst_at_2d": [float(c.WorstAt2D.x), float(c.WorstAt2D.y)],
           "worst_at_3d": [float(v) for v in c.WorstAt3D],
           "pads": pads,
           "conductive_dots": [{"pad": n, "x": float(d.x), "y": float(d.y),
                                "diameter_mm": float(d.z)}
                               for n, d in zip(c.PadNumbers, c.ConductiveDots)],
           "structural_dots": [{"x": float(d.x), "y": float(d.y), "diameter_mm": float(d.z)}
                               for d in c.StructuralDotsAt],
           "conflicts": list(c.Conflicts)}
    if status in ("ERROR", "NOT COMPUTED"):
        for key in RESULT_KEYS:      # no current numbers: not stale ones either
            row[key] = None
    return row


# ------------------------------------------------------------------------------ creation

def _normalise(props):
    out = {}
    for k, v in props.items():
        name = _ALIASES.get(k, k)
        if name not in SETTABLE:
            raise TypeError("unknown Component property %r (valid: %s)"
                            % (k, ", ".join(sorted(SETTABLE))))
        out[name] = v
    return out


def _check_values(props, limits):
    shapes.limits_from_values(limits)            # ValueError naming a bad limit
    frac = props.get("ConductiveDotFraction", 0.5)
    if isinstance(frac, bool) or not (0.0 <= float(frac) <= 1.0):
        raise ValueError("ConductiveDotFraction must be in [0, 1] (0: no dot), got %r" % (frac,))
    dots = props.get("StructuralDots", 0)
    if isinstance(dots, bool) or int(dots) != dots or dots < 0:
        raise ValueError("StructuralDots must be an integer >= 0, got %r" % (dots,))
    for name in ("BodyHeight", "StructuralDotDiameter"):
        if name in props and not to_mm(props[name]) >= 0:
            raise ValueError("%s must be >= 0 mm, got %r" % (name, props[name]))
    rots = props.get("AllowedRotations", [0])
    if not rots or any(isinstance(r, bool) or int(r) != r for r in rots):
        raise ValueError("AllowedRotations must be a non-empty list of whole degrees, got %r"
                         % (rots,))


def _check_reference(doc, reference):
    if not isinstance(reference, str) or not reference.strip():
        raise ValueError("component reference must be a non-empty text like 'U1', got %r"
                         % (reference,))
    ref = reference.strip()
    if "." in ref or any(ch.isspace() for ch in ref):
        raise ValueError("component reference %r must not contain '.' or spaces (pins are "
                         "named <reference>.<pad>, e.g. U1.1)" % ref)
    used = [c for c in all_components(doc) if c.Reference == ref]
    if used:
        raise ValueError("reference %s is already used by component '%s'" % (ref, used[0].Label))
    return ref


def make_component(setup, package, position=(0.0, 0.0), rotation=0.0, reference="U1", value="",
                   **properties):
    """Create a Component of ``package`` (footprint library name, or a Footprint such as
    import_kicad_footprint returns) on ``setup`` at sheet
    ``position`` (x, y) mm, ``rotation`` deg CCW. Properties (object or snake-case names):
    BodyHeight, ConductiveDotFraction, StructuralDots, StructuralDotDiameter, AllowedRotations,
    the limits MaxStrain, ArealMin, ArealMax, Flatness, MaxTilt, MinPadDistance,
    SharpEdgeAngle, HazardStrain; ``name`` = the object name (default "Component"). Everything
    is checked before the document is touched (ValueError; unknown package: close matches).
    Not recomputed: call doc.recompute()."""
    if not is_forming_setup(setup):
        raise ValueError("a component needs a FormingSetup, got %r"
                         % (getattr(setup, "Label", setup),))
    doc = setup.Document
    name = properties.pop("name", "Component")
    props = _normalise(properties)
    # a library name (UnknownFootprintError names close matches) or a Footprint (KiCad import)
    fp = package if isinstance(package, Footprint) else library_footprint(package)
    ref = _check_reference(doc, reference)
    try:
        x, y = (to_mm(c) for c in position)
        rot = float(getattr(rotation, "Value", rotation))
    except (TypeError, ValueError):
        raise ValueError("position must be (x, y) in mm and rotation degrees, got %r, %r"
                         % (position, rotation)) from None
    if not all(math.isfinite(v) for v in (x, y, rot)):
        raise ValueError("component position and rotation must be finite, got (%r, %r), %r"
                         % (x, y, rot))
    limits = shapes.limit_defaults(material_record(setup), fp)
    limits.update({k: to_mm(v) for k, v in props.items() if k in shapes.LIMIT_NAMES})
    _check_values(props, limits)
    with all_or_nothing(doc, "New component"):
        obj = doc.addObject("Part::FeaturePython", name)
        Component(obj)
        obj.Label = ref
        obj.Reference = ref
        obj.Value = str(value or "")
        if isinstance(package, Footprint):
            set_footprint(obj, fp)
        else:
            obj.Package = package.strip()
            resolve_package(obj)            # (done by onChanged already; a no-op then)
        for k, v in limits.items():
            setattr(obj, k, v)
        for k, v in props.items():
            setattr(obj, k, v)
        obj.Setup = setup
        obj.X, obj.Y, obj.Rotation = x, y, rot
        child = doc.addObject("Part::Feature", obj.Name + "_Sheet")
        child.Label = ref + " on sheet"
        obj.SubstrateView = child
        report.report_object(doc)
        report.refresh_report(doc)
        if FreeCAD.GuiUp:
            from ImoldWorkbench.viewproviders.view_component import ensure_view
            ensure_view(obj)
    return obj


def remove_component(obj):
    """Delete a Component and its sheet child; the components it overlapped recompute."""
    doc = obj.Document
    others = [o for o in all_components(doc) if o is not obj and obj.Name in list(o.Conflicts)]
    child = obj.SubstrateView
    doc.removeObject(obj.Name)
    if child is not None and doc.getObject(child.Name) is not None:
        doc.removeObject(child.Name)
    for o in others:
        o.touch()
    report.refresh_report(doc)


def suggest_placement(component, radius=None):
    """Move ``component`` to the nearest passing spot of its sheet (any of its AllowedRotations,
    clear of the other components' courtyards on the setup), in one undo transaction; returns
    {"x", "y", "rotation", "moved_mm", "status"} (status: the check there). Not recomputed.
    ValueError (the component unchanged) when no spot exists within ``radius`` mm (None: the
    whole sheet) or the component cannot be checked (no setup, no results)."""
    from ImoldWorkbench.Solver.safe_zones import NoPlacement
    from ImoldWorkbench.Solver.safe_zones import suggest_placement as solver_suggest
    if not is_component(component):
        raise ValueError("suggest_placement needs a Component, got %r"
                         % (getattr(component, "Label", component),))
    if radius is not None and not (math.isfinite(float(radius)) and float(radius) > 0):
        raise ValueError("radius must be > 0 mm or None, got %r" % (radius,))
    setup = component.Setup
    if not is_forming_setup(setup):
        raise ValueError("component %s has no forming setup" % component.Reference)
    fmap = get_forming_map(setup)
    resolve_package(component)
    fp, limits = footprint_of(component), limits_of(component)
    occupied = [courtyard(o) for o in components_of(setup) if o is not component]
    x, y = value_of(component.X), value_of(component.Y)
    rot = value_of(component.Rotation)
    rotations = list(component.AllowedRotations) or [rot]
    try:
        u, v, r, moved = solver_suggest(fmap, fp, x, y, rotations=rotations, radius=radius,
                                        limits=limits, occupied=occupied, rotation=rot)
    except NoPlacement as exc:
        raise ValueError("component %s: %s" % (component.Reference, exc)) from None
    status = check_component(fmap, fp, u, v, r, limits).status
    with all_or_nothing(component.Document, "Suggest placement"):
        component.X, component.Y, component.Rotation = u, v, r
    return {"x": float(u), "y": float(v), "rotation": float(r), "moved_mm": float(moved),
            "status": status}


def place_components(components, net_weight=1.0):
    """Place several components of one setup on passing spots without overlapping courtyards,
    keeping their nets short (Solver.safe_zones.place_components: largest part first, each at
    the passing spot minimising distance moved + net_weight x its pins' distances to the other
    pins of their nets; the setup's other components stay and are kept clear of). One undo
    transaction; returns {reference: {x, y, rotation, moved_mm}}. ValueError naming the part
    when one has no passing spot (nothing moves then)."""
    from ImoldWorkbench.objects.net_lookup import nets_of
    from ImoldWorkbench.Solver.safe_zones import NoPlacement, PlacementItem
    from ImoldWorkbench.Solver.safe_zones import place_components as solver_place
    comps = list(components)
    if not comps or not all(is_component(c) for c in comps):
        raise ValueError("place_components needs a list of Components")
    setup = comps[0].Setup
    if not is_forming_setup(setup) or any(c.Setup != setup for c in comps):
        raise ValueError("place_components: the components must share one forming setup")
    fmap = get_forming_map(setup)
    items = []
    for c in comps:
        resolve_package(c)
        items.append(PlacementItem(c.Reference, footprint_of(c), value_of(c.X), value_of(c.Y),
                                   value_of(c.Rotation),
                                   tuple(c.AllowedRotations) or (value_of(c.Rotation),),
                                   limits_of(c)))
    fixed = [courtyard(o) for o in components_of(setup) if o not in comps]
    nets = [[tuple(p.split(".", 1)) for p in n.Pins] for n in nets_of(setup)]
    try:
        placed = solver_place(fmap, items, nets=nets, net_weight=net_weight, occupied=fixed)
    except NoPlacement as exc:
        raise ValueError(str(exc)) from None
    by_ref = {c.Reference: c for c in comps}
    with all_or_nothing(setup.Document, "Place components"):
        for ref, p in placed.items():
            c = by_ref[ref]
            c.X, c.Y, c.Rotation = p["x"], p["y"], p["rotation"]
    return {ref: {"x": p["x"], "y": p["y"], "rotation": p["rotation"],
                  "moved_mm": p["moved_mm"]} for ref, p in placed.items()}
