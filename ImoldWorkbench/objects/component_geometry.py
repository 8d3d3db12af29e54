"""Components on the sheet as geometry: which objects are components, their footprint (rebuilt
from FootprintData), courtyard and pins, the limits they are checked against, and their
conflicts (a courtyard overlapping another's, a Reference used twice).

Sheet coordinates in mm (the substrate's (u, v)), rotations in degrees CCW; polygons (k,2).
Pins are named "<Reference>.<pad number>" ("U1.1"). ImoldWorkbench.objects.component re-exports
the public functions (is_component, components_of, courtyard, pins, pin_polygon, find_pin).
"""

import json

from ImoldWorkbench.app import component_shapes as shapes
from ImoldWorkbench.app.footprint_library import close_matches
from ImoldWorkbench.app.footprint_library import footprint as library_footprint
from ImoldWorkbench.objects import object_types, read_scope
from ImoldWorkbench.Solver.footprint import FootprintError, footprint_from_dict, place
from ImoldWorkbench.Solver.placement import courtyards_overlap

def value_of(q):
    """Float of a number or Quantity (mm, deg)."""
    return float(getattr(q, "Value", q))


def is_component(obj):
    return object_types.is_of_type(obj, object_types.COMPONENT)


def components_of(setup):
    """The components on ``setup``, in document order."""
    if setup is None:
        return []
    return [o for o in setup.Document.Objects if is_component(o) and o.Setup == setup]


def all_components(doc):
    return [o for o in doc.Objects if is_component(o)]


def footprint_of(obj):
    """The component's Footprint, rebuilt from FootprintData (cached per JSON text);
    ValueError naming the component when it is missing or invalid."""
    text = obj.FootprintData
    cache = getattr(obj.Proxy, "fp_cache", None)
    if cache is not None and cache[0] == text:
        return cache[1]
    if not text:
        raise ValueError("component %s has no footprint: set its Package" % obj.Reference)
    try:
        fp = footprint_from_dict(json.loads(text), "component %s FootprintData" % obj.Reference)
    except (ValueError, FootprintError) as exc:
        raise ValueError("component %s: %s" % (obj.Reference, exc)) from None
    obj.Proxy.fp_cache = (text, fp)
    return fp


def placed_footprint(obj):
    """Solver PlacedFootprint of the component at its (X, Y, Rotation) (cached on the proxy
    while footprint and placement are unchanged: pins and nets ask for it often)."""
    key = (obj.FootprintData, value_of(obj.X), value_of(obj.Y), value_of(obj.Rotation))
    cache = getattr(obj.Proxy, "placed_cache", None)
    if cache is not None and cache[0] == key:
        return cache[1]
    placed = place(footprint_of(obj), key[1], key[2], key[3], max_error=0.01)
    obj.Proxy.placed_cache = (key, placed)
    return placed


def courtyard(component):
    """The component's courtyard on the sheet, (k,2) mm."""
    return placed_footprint(component).courtyard.copy()


def pins(component):
    """{pin name "<Reference>.<pad number>": (x, y) sheet mm} of the pad centres (pads without
    a number are not pins; a number used twice is one pin, its first pad)."""
    out = {}
    for p in placed_footprint(component).pads:
        name = "%s.%s" % (component.Reference, p.number)
        if p.number and name not in out:
            out[name] = (float(p.center[0]), float(p.center[1]))
    return out


def pin_polygon(component, pin):
    """Outline (k,2) sheet mm of a pin ("U1.1" or the pad number "1")."""
    number = pin[len(component.Reference) + 1:] if pin.startswith(component.Reference + ".") \
        else pin
    for p in placed_footprint(component).pads:
        if p.number == number:
            return p.outline.copy()
    raise ValueError("component %s (%s) has no pad %r (pads: %s)" % (
        component.Reference, component.Package, number,
        ", ".join(p.number for p in footprint_of(component).pads)))


def pin_owners(doc):
    """{pin name: (component, pad number)} of every component of doc (a component without a
    valid footprint has no pins); memoised inside objects.read_scope.reading(doc) (do not
    change the dict)."""
    return read_scope.memo(doc, "pin_owners", lambda: _pin_owners(doc))


def _pin_owners(doc):
    names = {}
    for c in all_components(doc):
        try:
            for pin in pins(c):
                names.setdefault(pin, (c, pin[len(c.Reference) + 1:]))
        except ValueError:
            continue
    return names


def link_pin_components(obj, pin_names):
    """Keep obj.PinComponents = the components of ``pin_names`` in order (unknown pins are
    skipped: the object's recompute names them), so moving a part recomputes obj."""
    owners = pin_owners(obj.Document)
    comps = []
    for p in pin_names:
        comp = owners.get(p, (None, None))[0]
        if comp is not None and comp not in comps:
            comps.append(comp)
    if list(obj.PinComponents) != comps:
        obj.PinComponents = comps


def find_pin(doc, name):
    """(component, pad number) of pin ``name`` ("U1.1"); ValueError with close matches."""
    names = pin_owners(doc)
    if name in names:
        return names[name]
    refs = sorted({c.Reference for c, _n in names.values()})
    ref = str(name).partition(".")[0]
    if ref in refs:
        comp = next(c for c, _n in names.values() if c.Reference == ref)
        hint = "pins: " + ", ".join(p for p in names if names[p][0] == comp)
    else:
        near = close_matches(str(name), sorted(names))
        hint = ("close matches: " + ", ".join(near)) if near else \
            ("no close match; references: " + ", ".join(refs) if refs else "no components")
    raise ValueError("unknown pin %r (%s)" % (name, hint))


def limits_of(obj):
    """PlacementLimits from the component's limit properties; ValueError naming a bad one."""
    return shapes.limits_from_values({k: value_of(getattr(obj, k)) for k in shapes.LIMIT_NAMES})


def material_record(setup):
    from ImoldWorkbench.app.materials import MaterialError, get_material
    name = getattr(setup, "Material", "")
    try:
        return get_material(name) if name and name != "Custom" else None
    except MaterialError:
        return None


def resolve_package(obj):
    """Copy the Package's library record into FootprintData (and the body height and structural
    dot defaults that come from it) when it is not the one copied already."""
    if obj.FootprintData and obj.FootprintOf == obj.Package:
        return
    _store(obj, library_footprint(obj.Package), obj.Package)


def set_footprint(obj, fp):
    """Give the component the Footprint ``fp`` (e.g. read from a KiCad file, in no library):
    Package = its name, FootprintData = its record, body height and structural dots from it."""
    obj.FootprintOf = fp.name        # first: Package's onChanged then looks nothing up
    _store(obj, fp, fp.name)
    obj.Package = fp.name


def _store(obj, fp, package):
    obj.FootprintData = json.dumps(fp.to_dict(), sort_keys=True)
    obj.FootprintOf = package
    obj.BodyHeight = shapes.default_body_height(fp)
    obj.StructuralDots = shapes.default_structural_dots(fp)
    obj.ConductiveDotFraction = shapes.default_conductive_dot_fraction(fp)
    obj.StructuralDotDiameter = shapes.default_structural_dot_diameter(fp)


def conflicts(obj):
    """[(other component, kind "reference" | "overlap", reason)]: a Reference used twice in the
    document, or a courtyard overlapping that of another component on the same setup."""
    out = []
    for other in all_components(obj.Document):
        if other is obj:
            continue
        if other.Reference == obj.Reference:
            out.append((other, "reference", "Reference %s is also used by component %s; "
                        "references must be unique" % (obj.Reference, other.Name)))
        elif other.Setup == obj.Setup and obj.Setup is not None:
            try:
                hit = courtyards_overlap(courtyard(obj), courtyard(other))
            except ValueError:
                continue      # the other's footprint is broken: it reports that itself
            if hit:
                out.append((other, "overlap", "courtyard overlaps that of %s (object %s)"
                            % (other.Reference, other.Name)))
    return out


def touch_conflicting(obj):
    """Mark for recompute the components whose overlap / duplicate status may change when obj
    moves: those that listed it as a conflict, and those it conflicts with now."""
    try:
        now = {o.Name for o, _kind, _why in conflicts(obj)}
    except ValueError:
        now = set()
    for other in all_components(obj.Document):
        if other is not obj and (other.Name in now or obj.Name in list(other.Conflicts)):
            other.touch()
