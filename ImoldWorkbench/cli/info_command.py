"""`info` subcommand: what a design holds, read-only (no recompute, never saved).

    python -m ImoldWorkbench info design.FCStd [--json out.json]

Prints and (--json; "-" = standard output) writes {"document", "setups": [{name, label,
material, alpha, boundary, sheet [w, h], sheet_frame, triangles, map {converged, iterations,
energy, max_stretch, min_thickness_mm, ...}, status}], "traces": [{name, label, setup, status,
reasons, width_mm, length2d_mm, max_local_strain, net}], "components": [{name, label,
reference, value, package, x_mm, y_mm, rotation_deg, status, reasons}], "nets": [{name, net,
pins, status, reasons}], "layers": [{name, label, setup, status, warnings, layers (summary),
annotations}]} with the statuses stored in the file. Exit 0, or 2 for bad input.
"""

import json
import os
import sys

from ImoldWorkbench.cli.common import EXIT_OK, check_outputs


def add_parser(subparsers):
    p = subparsers.add_parser("info", help="list the setups, traces, components, nets and "
                                           "print layers of a design with their statuses",
                              description="Describe an iMold design (read-only).")
    p.add_argument("design", help="FreeCAD document (.FCStd)")
    p.add_argument("--json", default=None, help="also write the description as JSON here")
    return p


def _q(v):
    return float(v.Value) if hasattr(v, "Value") else float(v)


def describe(doc):
    """The JSON-safe description of an open document (see the module docstring)."""
    from ImoldWorkbench.objects.component import component_row, is_component
    from ImoldWorkbench.objects.net import net_row
    from ImoldWorkbench.objects.net_lookup import is_net
    from ImoldWorkbench.objects.print_layer import is_print_layer
    from ImoldWorkbench.objects.stored_map import is_forming_setup
    from ImoldWorkbench.objects.trace import is_trace, trace_row
    setups = []
    for s in [o for o in doc.Objects if is_forming_setup(o)]:
        setups.append({
            "name": s.Name, "label": s.Label, "material": str(getattr(s, "Material", "") or ""),
            "alpha": float(s.Alpha), "boundary": str(s.Boundary),
            "sheet": [_q(s.SheetWidth), _q(s.SheetHeight)],
            "sheet_frame": [float(c) for c in s.SheetFrame],
            "triangles": int(s.Triangles), "status": s.StatusMessage,
            "map": {"solved": bool(s.SolveStamp), "converged": bool(s.Converged),
                    "iterations": int(s.Iterations), "energy": float(s.Energy),
                    "solved_alpha": float(s.SolvedAlpha), "vertices": int(s.Vertices),
                    "max_stretch": float(s.MaxStretch), "min_stretch": float(s.MinStretch),
                    "max_areal_stretch": float(s.MaxArealStretch),
                    "min_thickness_mm": _q(s.MinThickness)}})
    traces = []
    for t in [o for o in doc.Objects if is_trace(o)]:
        r = trace_row(t)
        traces.append({"name": r["name"], "label": r["label"], "status": r["status"],
                       "reasons": r["reasons"], "setup": t.Setup.Label if t.Setup else None,
                       "width_mm": r["width_mm"], "length2d_mm": r["length2d_mm"],
                       "max_local_strain": r["max_local_strain"]})
    comps = []
    for c in [o for o in doc.Objects if is_component(o)]:
        r = component_row(c)
        comps.append({k: r[k] for k in ("name", "label", "reference", "value", "package",
                                         "setup", "x_mm", "y_mm", "rotation_deg", "status",
                                         "reasons")})
    nets = []
    for n in [o for o in doc.Objects if is_net(o)]:
        r = net_row(n)
        nets.append({k: r[k] for k in ("name", "label", "net", "pins", "traces", "status",
                                        "reasons")})
    layers = []
    for p in [o for o in doc.Objects if is_print_layer(o)]:
        try:
            summary = json.loads(p.LayerSummary) if p.LayerSummary else {}
        except ValueError:
            summary = {}
        layers.append({"name": p.Name, "label": p.Label,
                       "setup": p.Setup.Label if p.Setup else None, "status": p.Status,
                       "warnings": list(p.Warnings), "layers": summary,
                       "visible": {getattr(c, "ImoldLayer", c.Label): bool(c.Visibility)
                                   for c in p.LayerObjects if c is not None},
                       "annotations": [list(a.LabelText) for a in p.Annotations
                                       if a is not None]})
    return {"document": doc.FileName, "setups": setups, "traces": traces,
            "components": comps, "nets": nets, "layers": layers}


def run(args):
    from ImoldWorkbench.app.atomic_write import write_json
    from ImoldWorkbench.cli.common import open_checked
    check_outputs([("--json", args.json)], [args.design], stdout_ok=("--json",))
    FreeCAD, doc = open_checked(args.design, "imold info")
    try:
        info = describe(doc)
    finally:
        FreeCAD.closeDocument(doc.Name)
    info["document"] = os.path.abspath(args.design)
    human = sys.stderr if args.json == "-" else sys.stdout
    for s in info["setups"]:
        print("setup %s: material %s, alpha %g, %s, sheet frame %s, %d triangles%s"
              % (s["label"], s["material"] or "-", s["alpha"], s["boundary"],
                 "x".join("%g" % v for v in s["sheet_frame"]) or "-", s["triangles"],
                 "" if s["map"]["solved"] else " (not solved)"), file=human)
    for kind in ("traces", "components", "nets", "layers"):
        for r in info[kind]:
            print("  %-5s %s %s" % (r["status"] or "-", kind[:-1], r["label"]), file=human)
    print("imold info: %d setups, %d traces, %d components, %d nets, %d print layers"
          % tuple(len(info[k]) for k in ("setups", "traces", "components", "nets", "layers")),
          file=human)
    if args.json:
        write_json(args.json, info)
    return EXIT_OK
