"""The demo's in-mold electronics part: a shallow touch panel with its circuit, built through
the scripting API the way a user would after drawing the schematic in KiCad.

The panel mold: a 140 x 90 mm slab, 4 mm high, walls drafted 22 deg (the top is 120 x 70),
corners R10, top edges R3, with a touch dome (an R40 sphere cap 3 mm high) on the left; formed
in a 180 x 130 mm clamped sheet. The circuit (demo/ime_panel.net, a KiCad 8 netlist): two touch
electrodes (T1 on the dome, T2 on the flat top) and a three-segment slider (S1), an LED next to
each electrode (D1, D2), a thermistor (TH1), an FFC tail (J1, 13 contacts) on the flat skirt in
front that brings every pin out, and an LED D3 put on the right-hand wall on purpose, where it
fails (tilted).
Steps: import the netlist (parts placed on passing spots, nets as ratsnest), move the parts to
the designer's spots (3D points on the part, pulled back to the sheet), let Suggest placement
move the LEDs and the thermistor to the nearest passing spot near where they were put, route
every net (strain-aware, around the other nets' copper), check. Lengths mm.
"""

import os

import FreeCAD
import Part

HERE = os.path.dirname(os.path.abspath(__file__))
NETLIST = os.path.join(HERE, "ime_panel.net")
SHEET = (180.0, 130.0)
MESH_SIZE = 2.0
TRACE_WIDTH = 0.4
CLEARANCE = 0.25   # mm between nets: fine-line silver screens print 0.15 mm gaps
TOP_Z = 4.0
# reference: (point on the formed part the designer picks, rotation deg, then Suggest placement?)
LAYOUT = {
    # Every part brings both of its pins out to the FFC tail in front, in the order of the
    # contacts from left to right (one printed layer: no trace crosses another). D1 is first
    # put on the dome's flank (too tilted) and moved by Suggest placement, orientation kept.
    "T1": ((-25.0, 0.0, TOP_Z + 3.0), 0.0, False),
    "D1": ((-25.0, 12.0, TOP_Z + 1.5), 0.0, True),
    "T2": ((5.0, 10.0, TOP_Z), 0.0, False),
    "D2": ((16.0, 12.0, TOP_Z), 0.0, True),
    "S1": ((24.0, -9.0, TOP_Z), 0.0, False),
    "TH1": ((50.0, -5.0, TOP_Z), 0.0, True),
    "J1": ((0.0, -55.0, 0.0), 0.0, False),
    "D3": ((66.0, 0.0, 2.0), 90.0, False),
}
FFC = "J1"   # the connector tail; its feeds are routed in api.routing_order, the parts sit
#             in the order of their contacts
WALL_PART = "D3"


def _rect(w, h, z):
    V = FreeCAD.Vector
    return Part.makePolygon([V(-w / 2, -h / 2, z), V(w / 2, -h / 2, z), V(w / 2, h / 2, z),
                             V(-w / 2, h / 2, z), V(-w / 2, -h / 2, z)])


def panel_shape():
    """The panel mold solid (Part.Shape), standing on z = 0."""
    V = FreeCAD.Vector
    slab = Part.makeLoft([_rect(140.0, 90.0, 0.0), _rect(120.0, 70.0, TOP_Z)], True)
    corners = [e for e in slab.Edges if abs(e.Vertexes[0].Point.z - e.Vertexes[1].Point.z) > 1e-6]
    slab = slab.makeFillet(10.0, corners)
    top = [f for f in slab.Faces if abs(f.CenterOfMass.z - TOP_Z) < 1e-6][0]
    slab = slab.makeFillet(3.0, top.Edges)
    cap = Part.makeSphere(40.0, V(-25.0, 0.0, TOP_Z + 3.0 - 40.0)).common(
        Part.makeBox(80.0, 80.0, 20.0, V(-65.0, -40.0, TOP_Z)))
    shape = slab.fuse(cap).removeSplitter()
    if len(shape.Solids) != 1 or not shape.isValid():
        raise RuntimeError("panel mold construction failed (%d solids)" % len(shape.Solids))
    return shape.Solids[0]


def add_setup(doc, mesh_size=MESH_SIZE):
    """The panel mold (a Part::Feature "PanelMold") and a FormingSetup on it in doc, with the
    panel's clamped sheet, recomputed; (mold, setup). RuntimeError when the setup fails."""
    import ImoldWorkbench.api as imold
    mold = doc.addObject("Part::Feature", "PanelMold")
    mold.Shape = panel_shape()
    mold.Label = "IME panel mold (touch dome, drafted walls)"
    setup = imold.make_forming_setup(doc, mold, sheet_width=SHEET[0], sheet_height=SHEET[1],
                                     mesh_size=mesh_size)
    setup.Label = "Panel forming setup"
    doc.recompute()
    if "Invalid" in setup.State or not setup.SolveStamp:
        raise RuntimeError("panel forming setup failed: %s" % setup.StatusMessage)
    return mold, setup


def build(doc, gui_command=None, mesh_size=MESH_SIZE):
    """Build the panel design in doc; returns (setup, summary dict). ``gui_command`` (the GUI's
    FreeCADGui.doCommand) records the user-level calls as a macro would; None runs them here.
    ``mesh_size`` mm: the setup's (tests route the same design on two meshes)."""
    import numpy as np
    import ImoldWorkbench.api as imold
    from ImoldWorkbench.objects import component
    from ImoldWorkbench.objects.net_lookup import nets_of
    _mold, setup = add_setup(doc, mesh_size)
    imported = imold.import_kicad_netlist(setup, NETLIST, clearance=CLEARANCE)
    doc.recompute()
    fmap = imold.get_forming_map(setup)
    comps = {c.Reference: c for c in component.components_of(setup)}
    moves = {}
    for ref, (xyz, rot, suggest) in LAYOUT.items():
        c = comps[ref]
        u, v = fmap.to_2d(np.array([xyz], dtype=float))[0]
        c.X, c.Y, c.Rotation = float(u), float(v), rot
    doc.recompute()
    for ref, (_xyz, rot, suggest) in LAYOUT.items():
        if suggest:
            comps[ref].AllowedRotations = [int(rot)]
            moves[ref] = imold.suggest_placement(comps[ref], radius=15.0)
    doc.recompute()
    routed = {}
    nets = imold.routing_order(nets_of(setup))
    for net in nets:
        routed[net.NetName] = [t.Label for t in imold.route_net(net, width=TRACE_WIDTH)]
    doc.recompute()
    report = imold.check(doc)
    return setup, {"imported": imported, "moves": moves, "routed": routed, "check": report}
