#!/usr/bin/env python3
"""Benchmark: place 30 components and route their nets on the demo's IME panel (issue 8).

Run:  .venv/bin/python bench/bench_components.py [--write]
      /usr/bin/python3 bench/bench_components.py [--write]   (FreeCAD's own interpreter)
Target: placing 30 components + routing their nets < 10 s; one route < 0.5 s.

The design (generated here as a KiCad 8 netlist, lengths mm): on the demo panel mold
(demo/ime_panel.py: 140 x 90 x 4 mm slab with a touch dome, 180 x 130 clamped sheet, mesh 2 mm,
about 15k triangles), an FFC tail J1 with 30 contacts, 10 LED chains (J1 -> R_k -> D_k -> J1,
0402 resistor, 0603 LED) and 9 round touch electrodes (J1 -> T_k): 30 parts, 39 two-pin nets.
The FFC tail is put at the front edge of the skirt first (where a connector tail leaves a real
part); the import keeps it there. Timed: the netlist import (footprints resolved, the 29 other
parts fanned out in front of the tail in contact order and each moved to a passing spot clear
of the others and of the connector's escape zones), then route_net of every net in turn in
api.routing_order (links between parts first, then the connector's feeds from its ends
inwards; each route avoids the copper routed before; traces 0.35 mm wide, 0.3 mm clearance),
then the document recompute (traces, components, nets: the results).
The forming map is solved once before the clock starts. --write appends the printout to
bench/RESULTS_placement.md.
"""

import argparse
import os
import platform
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, ROOT)
sys.path.insert(0, os.path.join(ROOT, "demo"))

from ImoldWorkbench.app.freecad_env import ensure_freecad  # noqa: E402

FreeCAD = ensure_freecad()

CHAINS, TOUCH = 10, 9
# 0.35 mm traces: the default ink prints no narrower than 0.3 mm *formed*, and forming thins a
# trace across its length a little; 0.3 mm clearance
WIDTH, CLEARANCE = 0.35, 0.3


def netlist_text():
    """KiCad 8 netlist of the benchmark design (30 parts, 39 nets)."""
    comps = ['(comp (ref "J1") (value "FFC 30p") (footprint "iMold:FFC_P1.00mm_N30"))']
    nets = []
    pin = 1
    for k in range(1, CHAINS + 1):
        comps.append('(comp (ref "R%d") (value "330") (footprint "R_SMD:R_0402_1005Metric"))' % k)
        comps.append('(comp (ref "D%d") (value "LED") (footprint "LED_SMD:LED_0603_1608Metric"))'
                     % k)
        nets.append(("/A%d" % k, [("J1", pin), ("R%d" % k, 1)]))
        nets.append(("/L%d" % k, [("R%d" % k, 2), ("D%d" % k, 2)]))
        nets.append(("/K%d" % k, [("D%d" % k, 1), ("J1", pin + 1)]))
        pin += 2
    for k in range(1, TOUCH + 1):
        comps.append('(comp (ref "T%d") (value "Touch") (footprint "iMold:TouchPad_Circle_D8mm"))'
                     % k)
        nets.append(("/T%d" % k, [("J1", pin), ("T%d" % k, 1)]))
        pin += 1
    net_txt = []
    for code, (name, nodes) in enumerate(nets, start=1):
        net_txt.append('(net (code "%d") (name "%s") %s)' % (code, name, " ".join(
            '(node (ref "%s") (pin "%d"))' % n for n in nodes)))
    return ('(export (version "E") (design (tool "Eeschema 8.0.6")) (components %s) (nets %s))'
            % (" ".join(comps), " ".join(net_txt)))


def run():
    import ime_panel
    import ImoldWorkbench.api as imold
    from ImoldWorkbench.objects.net_lookup import nets_of
    doc = FreeCAD.newDocument("bench_components")
    _mold, setup = ime_panel.add_setup(doc)
    # the connector tail leaves the part at its front edge, where the designer puts it first;
    # the import keeps it there and places the other 29 parts
    fmap = imold.get_forming_map(setup)
    import numpy as np
    u, v = fmap.to_2d(np.array([[0.0, -55.0, 0.0]]))[0]
    imold.make_component(setup, "FFC_P1.00mm_N30", position=(float(u), float(v)),
                         reference="J1", value="FFC 30p")
    doc.recompute()
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "bench.net")
        with open(path, "w") as f:
            f.write(netlist_text())
        t0 = time.perf_counter()
        imported = imold.import_kicad_netlist(setup, path)
        t1 = time.perf_counter()
    route_times, failed = [], []
    for net in imold.routing_order(nets_of(setup)):
        t = time.perf_counter()
        try:
            imold.route_net(net, width=WIDTH, clearance=CLEARANCE)
        except ValueError as exc:
            failed.append("%s: %s" % (net.NetName, exc))
        route_times.append(time.perf_counter() - t)
    t2 = time.perf_counter()
    doc.recompute()
    t3 = time.perf_counter()
    rep = imold.check(doc)
    out = {"triangles": int(setup.Triangles),
           "components": len(imported["components"]) + len(imported["updated"]),
           "unplaced": len(imported["unplaced"]), "nets": len(imported["nets"]),
           "import_place_s": t1 - t0, "route_s": t2 - t1, "recompute_s": t3 - t2,
           "total_s": t3 - t0, "route_max_s": max(route_times),
           "route_median_s": sorted(route_times)[len(route_times) // 2],
           "routes_failed": failed, "net_summary": rep["net_summary"],
           "component_summary": rep["component_summary"], "trace_summary": rep["summary"]}
    FreeCAD.closeDocument(doc.Name)
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--write", action="store_true", help="append to bench/RESULTS_placement.md")
    args = ap.parse_args()
    import numpy
    import scipy
    r = run()
    lines = ["", "## 30 components + their nets on the demo panel (bench/bench_components.py)",
             "", "%s, Python %s, numpy %s, scipy %s, %s" % (
                 time.strftime("%Y-%m-%d"), platform.python_version(), numpy.__version__,
                 scipy.__version__, sys.executable), "",
             "| step | seconds |", "|---|---|",
             "| import netlist + place %d parts (%d without a passing spot) | %.2f |"
             % (r["components"], r["unplaced"], r["import_place_s"]),
             "| route %d nets (median %.3f s, max %.3f s per net) | %.2f |"
             % (r["nets"], r["route_median_s"], r["route_max_s"], r["route_s"]),
             "| recompute (traces, parts, nets) | %.2f |" % r["recompute_s"],
             "| **total** (target < 10 s) | **%.2f** (%.2fx the target) |"
             % (r["total_s"], r["total_s"] / 10.0), "",
             "Map: %d triangles. Check: traces %s, components %s, nets %s. Routes that could "
             "not be made: %s." % (r["triangles"], r["trace_summary"], r["component_summary"],
                                   r["net_summary"], "; ".join(r["routes_failed"]) or "none")]
    text = "\n".join(lines)
    print(text)
    if args.write:
        with open(os.path.join(HERE, "RESULTS_placement.md"), "a") as f:
            f.write(text + "\n")


if __name__ == "__main__":
    main()
