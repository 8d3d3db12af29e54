"""A sample design for the print-layer tests (tests/document/test_print_geometry.py and
test_exporters.py) with its analytic conductor and dielectric areas. Plain Python (no pytest):
FreeCAD's own interpreter imports it too.
"""

import math

from ImoldWorkbench.app import print_geometry as pg

OUTLINE = [(-100.0, -75.0), (100.0, -75.0), (100.0, 75.0), (-100.0, 75.0)]


def _stadium(length, width):
    return length * width + math.pi * (0.5 * width) ** 2


def _join(theta, width):
    """Round join of turning angle theta: the outer sector minus the inner strips' overlap."""
    r = 0.5 * width
    return 0.5 * theta * r * r - r * r * math.tan(0.5 * theta)


def sample_design():
    """A design with every case, and its analytic conductor and dielectric areas (mm^2)."""
    traces, pads, areas = [], [], {}
    # an L (90 degree left turn), width 1.0: legs 40 and 30
    traces.append({"name": "L", "net": "N1", "points": [(-80, 20), (-40, 20), (-40, 50)],
                   "width": 1.0})
    areas["L"] = 70 * 1.0 + math.pi * 0.25 + _join(math.pi / 2, 1.0)
    # a 45 degree turn, width 0.6: legs 30 and 20
    c45 = math.cos(math.pi / 4)
    traces.append({"name": "K", "net": "N2", "points": [(-20, -60), (10, -60),
                                                         (10 + 20 * c45, -60 + 20 * c45)],
                   "width": 0.6})
    areas["K"] = 50 * 0.6 + math.pi * 0.09 + _join(math.pi / 4, 0.6)
    # a crossing of two nets: width 1.2 horizontal, 0.8 vertical, both 40 long, centred
    traces.append({"name": "H", "net": "A", "points": [(-70, -20), (-30, -20)], "width": 1.2})
    traces.append({"name": "V", "net": "B", "points": [(-50, -40), (-50, 0)], "width": 0.8})
    areas["HV"] = _stadium(40, 1.2) + _stadium(40, 0.8) - 1.2 * 0.8
    m = pg.CROSSOVER_MARGIN
    dielectric = 1.2 * 0.8 + 2 * (1.2 + 0.8) * m + math.pi * m * m
    # a trace ending in the centre of a 4 x 3 pad (net C)
    traces.append({"name": "P", "net": "C", "points": [(20, 20), (50, 20)], "width": 0.5})
    pads.append({"name": "U1.1", "net": "C",
                 "polygon": [(48, 18.5), (52, 18.5), (52, 21.5), (48, 21.5)]})
    areas["P"] = _stadium(30, 0.5) + 12.0 - (2.0 * 0.5 + 0.5 * math.pi * 0.25 ** 2)
    # a closed square loop (side 20, width 1, net D) around a 2 x 2 pad of net E: a hole with
    # an island inside it
    a, r = 20.0, 0.5
    traces.append({"name": "O", "net": "D",
                   "points": [(40, -50), (60, -50), (60, -30), (40, -30), (40, -50)],
                   "width": 1.0})
    pads.append({"name": "U2.1", "net": "E", "polygon": [(49, -41), (51, -41), (51, -39),
                                                         (49, -39)]})
    areas["O"] = 8 * a * r - (4 - math.pi) * r * r + 4.0
    conductive = [{"ref": "U1", "pad": "1", "x": 50.0, "y": 20.0, "diameter": 1.0},
                  {"ref": "U2", "pad": "1", "x": 50.0, "y": -40.0, "diameter": 0.8}]
    structural = [{"ref": "U1", "x": 56.0, "y": 20.0, "diameter": 3.0}]
    return {"traces": traces, "pads": pads, "conductive_dots": conductive,
            "structural_dots": structural, "outline": OUTLINE,
            "areas": areas, "conductor_area": sum(areas.values()),
            "dielectric_area": dielectric}


def build(design):
    keys = ("traces", "pads", "conductive_dots", "structural_dots", "outline")
    return pg.build_print_layers(**{k: design[k] for k in keys})
