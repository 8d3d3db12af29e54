"""Import a KiCad netlist (.net) onto a forming setup: its components become Component objects,
its nets Net objects (unrouted: the ratsnest shows on the substrate), so the schematic is drawn
in KiCad and the 3D layout done in FreeCAD.

Footprints, per component ``Lib:Name``: first ``<dir>/Lib.pretty/Name.kicad_mod`` or
``<dir>/Name.kicad_mod`` in ``footprint_dirs``, then the iMold library (app/footprint_library:
user file, shipped records, parametric names, KiCad library ids in the KiCad folders), first by
the full id, then by ``Name`` alone. Every component is resolved before the document changes; the
ones that are not found are named together in one error, with close matches.

Importing again updates the document (forward annotation): a component whose reference exists
keeps its position and gets the netlist's value and footprint; new ones are placed; nets are
created or get the netlist's pins. Parts of the document missing from the netlist are left alone
and listed. New parts go, most connected first, to the nearest passing spot
(Solver.safe_zones.suggest_placement, rotations 0/90/180/270, clear of every placed courtyard)
to the mean of their already placed neighbours' pins (the sheet centre for the first), also
clear of the zones in front of elongated pads (connector tails) that routing keeps free; a part
with no passing spot is put at its wanted spot anyway (its check then says why it fails) and
listed as ``unplaced``. All in one transaction: a failure leaves the document as it was.
"""

import os

import numpy as np

from ImoldWorkbench.app.doc_edit import all_or_nothing
from ImoldWorkbench.app.footprint_library import (UnknownFootprintError, close_matches,
                                                  footprint as library_footprint,
                                                  footprint_names)
from ImoldWorkbench.objects import component, net
from ImoldWorkbench.objects.stored_map import get_forming_map, is_forming_setup
from ImoldWorkbench.Solver.footprint import rotation_matrix
from ImoldWorkbench.Solver.kicad_footprint import read_kicad_footprint
from ImoldWorkbench.Solver.kicad_netlist import load_kicad_netlist

ROTATIONS = (0, 90, 180, 270)
NET_WEIGHT = 0.25   # per mm of net length, against 1 per mm moved from the wanted spot


def _from_dirs(comp, dirs):
    lib, _, name = comp.footprint.rpartition(":")
    for d in dirs:
        for path in ([os.path.join(d, lib + ".pretty", name + ".kicad_mod")] if lib else []) + \
                [os.path.join(d, name + ".kicad_mod")]:
            if os.path.isfile(path):
                return read_kicad_footprint(path)
    return None


def resolve_footprint(comp, footprint_dirs=()):
    """The Footprint of netlist component ``comp`` or None (see the module docstring)."""
    fp = _from_dirs(comp, footprint_dirs)
    if fp is not None:
        return fp
    for name in (comp.footprint, comp.footprint_name):
        if not name:
            continue
        try:
            return library_footprint(name, kicad_dirs=list(footprint_dirs) or None)
        except UnknownFootprintError:
            continue
    return None


def _resolve_all(netlist, footprint_dirs):
    found, missing = {}, []
    for c in netlist.components:
        fp = resolve_footprint(c, footprint_dirs)
        if fp is None:
            near = close_matches(c.footprint_name or c.footprint, footprint_names())
            missing.append("%s (%s%s)" % (c.ref, c.footprint or "no footprint",
                                          "; close matches: " + ", ".join(near) if near else ""))
        else:
            found[c.ref] = fp
    if missing:
        where = (" or in " + ", ".join(footprint_dirs)) if footprint_dirs else ""
        raise ValueError("netlist %s: %d footprint(s) not found in the iMold library%s: %s"
                         % (netlist.source, len(missing), where, "; ".join(missing)))
    return found


def _placement_order(netlist, refs):
    """Most connected part first, then breadth-first along the nets (neighbours land close)."""
    adj = {r: set() for r in refs}
    for n in netlist.nets:
        rs = {r for r, _p in n.nodes if r in adj}
        for r in rs:
            adj[r] |= rs - {r}
    order, seen = [], set()
    for start in sorted(refs, key=lambda r: (-len(adj[r]), r)):
        if start in seen:
            continue
        queue = [start]
        seen.add(start)
        while queue:
            r = queue.pop(0)
            order.append(r)
            for q in sorted(adj[r], key=lambda q: (-len(adj[q]), q)):
                if q not in seen:
                    seen.add(q)
                    queue.append(q)
    return order


def _escape_zones(fp, x, y, rotation):
    """Rectangles (4,2) sheet mm in front of the ends of fp's elongated pads (the routing
    keep-outs, objects/routing.escape_segments, as wide as the pad plus 1 mm): no other part is
    placed there, so those pads can still be routed."""
    from ImoldWorkbench.objects.routing import escape_segments
    out = []
    for _n, a, b, w in escape_segments(fp, x, y, rotation):
        d = (b - a) / max(float(np.hypot(*(b - a))), 1e-12)
        n = np.array([-d[1], d[0]]) * (0.5 * w + 0.5)
        out.append(np.array([a - n, b - n, b + n, a + n]))
    return out


def _has_pad(fp, number):
    try:
        fp.pad(number)
        return True
    except KeyError:
        return False


def _pin_xy(fp, number, x, y, rot):
    return np.asarray(fp.pad(number).position, dtype=float) @ rotation_matrix(rot).T + (x, y)


def _fan_out(fmap, nets, fps, new_refs, fixed):
    """{ref: (x, y)} wanted spots of the new parts fed from a placed connector row (a part with
    elongated pads, see Solver.fanout), in the order of the contacts they reach."""
    from ImoldWorkbench.objects.routing import ESCAPE_MM, row_contacts
    from ImoldWorkbench.Solver.fanout import FedPart, fan_out_targets, row_frame
    towards = fmap.uv.mean(axis=0)
    out = {}
    for cref, (x, y, rot, cfp) in fixed.items():
        row = row_contacts(cfp, x, y, rot)
        if not row:
            continue
        contacts = np.array([_pin_xy(cfp, n, x, y, rot) for n in row])
        origin, axis, _inward = row_frame(contacts, towards)
        fed = {}
        for n in nets:
            mine = [p for r, p in n if r == cref and p in row]
            for r, _p in n:
                if r in new_refs and r not in out and mine:
                    fed.setdefault(r, []).extend(
                        float(np.dot(_pin_xy(cfp, p, x, y, rot) - origin, axis)) for p in mine)
        parts = []
        for r, along in fed.items():
            ext = np.ptp(np.asarray(fps[r].courtyard, dtype=float), axis=0)
            parts.append(FedPart(r, tuple(along), float(ext.max()), float(ext.min())))
        out.update(fan_out_targets(contacts, towards, parts, ESCAPE_MM + 1.0))
    return out


def _near(ref, nets, fixed, default):
    """The mean (2,) of the placed neighbours' pins of ``ref`` (``default`` without any)."""
    near = [_pin_xy(fixed[r][3], p, *fixed[r][:3]) for n in nets if any(r == ref for r, _p in n)
            for r, p in n if r != ref and r in fixed]
    return np.mean(near, axis=0) if near else np.asarray(default, dtype=float)


def _place_new(fmap, netlist, fps, new_refs, fixed, material=None):
    """{ref: (x, y, rotation, placed?)} for the new parts; ``fixed`` {ref: (x, y, rotation,
    footprint)} are the parts already in the document; each part is checked against the
    limits a new Component of its package gets (``material``: the setup's material record).
    Connector rows first; then, in placement order, each part from its fan-out spot (parts fed
    from a placed row) or the mean of its placed neighbours' pins."""
    from ImoldWorkbench.app.component_shapes import limit_defaults, limits_from_values
    from ImoldWorkbench.objects.routing import row_contacts
    from ImoldWorkbench.Solver.safe_zones import PlacementItem, place_components
    every = dict(fixed)
    every.update({r: (0.0, 0.0, 0.0, fps[r]) for r in new_refs})
    nets = [[(r, p) for r, p in n.nodes if r in every and _has_pad(every[r][3], p)]
            for n in netlist.nets]
    nets = [n for n in nets if len(n) > 1]
    occupied = [np.asarray(fp.courtyard, dtype=float) @ rotation_matrix(r).T + (x, y)
                for x, y, r, fp in fixed.values()]
    for x, y, r, fp in fixed.values():
        occupied.extend(_escape_zones(fp, x, y, r))
    fixed, out, maps = dict(fixed), {}, {}
    centre = fmap.uv.mean(axis=0)

    def place(ref, xy, slide):
        fp = fps[ref]
        item = PlacementItem(ref, fp, float(xy[0]), float(xy[1]), rotations=ROTATIONS,
                             slide=slide, limits=limits_from_values(limit_defaults(material,
                                                                                   fp)))
        g = place_components(fmap, [item], nets=nets, net_weight=NET_WEIGHT,
                             occupied=occupied, anchors=fixed, skip_unplaceable=True,
                             maps=maps)[ref]
        x, y, rot = g["x"], g["y"], g["rotation"]
        out[ref] = (x, y, rot, g["check"] is not None)
        fixed[ref] = (x, y, rot, fp)
        occupied.append(np.asarray(fp.courtyard, dtype=float) @ rotation_matrix(rot).T + (x, y))
        occupied.extend(_escape_zones(fp, x, y, rot))

    order = _placement_order(netlist, new_refs)
    rows = [r for r in order if row_contacts(fps[r], 0.0, 0.0, 0.0)]
    for ref in rows:
        place(ref, _near(ref, nets, fixed, centre), None)
    rest = [r for r in order if r not in out]
    fan = _fan_out(fmap, nets, fps, set(rest), fixed)
    for ref in rest:
        if ref in fan:
            x, y, dx, dy = fan[ref]
            place(ref, (x, y), (dx, dy))
        else:
            place(ref, _near(ref, nets, fixed, centre), None)
    return out


def import_kicad_netlist(setup, path, footprint_dirs=(), clearance=net.DEFAULT_CLEARANCE_MM):
    """Create / update the components and nets of the KiCad netlist at ``path`` on ``setup``.

    Returns {"components": [refs created], "updated": [refs updated], "nets": [net names],
    "unplaced": [refs without a passing spot], "not_in_netlist": [refs], "source": path}.
    ValueError (KicadNetlistError: file, line, reason) for a netlist that does not parse, a
    footprint that is not found, a setup without results. Not recomputed: call doc.recompute().
    """
    if not is_forming_setup(setup):
        raise ValueError("import_kicad_netlist needs a FormingSetup, got %r"
                         % (getattr(setup, "Label", setup),))
    footprint_dirs = [str(d) for d in footprint_dirs]
    for d in footprint_dirs:
        if not os.path.isdir(d):
            raise ValueError("footprint folder %s does not exist" % d)
    netlist = load_kicad_netlist(str(path))
    fps = _resolve_all(netlist, footprint_dirs)
    fmap = get_forming_map(setup)
    doc = setup.Document
    existing = {c.Reference: c for c in component.components_of(setup)}
    others = {c.Reference for c in doc.Objects if component.is_component(c)} - set(existing)
    clash = sorted(others & set(fps))
    if clash:
        raise ValueError("references %s already belong to components on another forming setup"
                         % ", ".join(clash))
    new_refs = [c.ref for c in netlist.components if c.ref not in existing]
    fixed = {r: (float(c.X.Value), float(c.Y.Value), float(c.Rotation.Value),
                 component.footprint_of(c)) for r, c in existing.items()}
    spots = _place_new(fmap, netlist, fps, new_refs, fixed,
                       component.material_record(setup))
    created, updated, names = [], [], []
    with all_or_nothing(doc, "Import KiCad netlist"):
        for c in netlist.components:
            if c.ref in existing:
                obj = existing[c.ref]
                if obj.Value != c.value:
                    obj.Value = c.value
                if component.footprint_of(obj).to_dict() != fps[c.ref].to_dict():
                    component.set_footprint(obj, fps[c.ref])
                updated.append(c.ref)
                continue
            x, y, rot, _ok = spots[c.ref]
            component.make_component(setup, fps[c.ref], position=(x, y), rotation=rot,
                                     reference=c.ref, value=c.value)
            created.append(c.ref)
        have = {n.NetName: n for n in net.nets_of(setup)}
        wanted = [n for n in netlist.nets if not n.is_unconnected]
        moved = set().union(*[n.pin_names() for n in wanted]) if wanted else set()
        for n in have.values():          # pins the netlist puts elsewhere leave their old net
            if n.NetName not in {w.name for w in wanted} and set(n.Pins) & moved:
                n.Pins = [p for p in n.Pins if p not in moved]
        for n in wanted:                 # updates first: a pin may move between nets
            if n.name in have and list(have[n.name].Pins) != n.pin_names():
                have[n.name].Pins = n.pin_names()
        for n in wanted:
            if n.name not in have:
                net.make_net(setup, n.name, pins=n.pin_names(), clearance=clearance)
            names.append(n.name)
    return {"components": created, "updated": updated, "nets": names,
            "unplaced": [r for r, s in spots.items() if not s[3]],
            "not_in_netlist": sorted(set(existing) - set(fps)), "source": str(path)}
