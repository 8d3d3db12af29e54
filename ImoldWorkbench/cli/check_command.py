"""`check` subcommand: recompute every trace, component and net of a design, report pass/fail.

    python -m ImoldWorkbench check design.FCStd [--json report.json]

Exit codes: 0 every trace, component and net passes; 1 at least one trace FAILs its ink's rules,
a component FAILs its placement checks or a net is open, shorted or has a dangling trace; 2 bad
input (file missing, not an FCStd or damaged, no
traces and no components in it, or a trace or component that cannot be evaluated: off the
sheet, bad ink table, a component's courtyard leaving the sheet, its setup deleted, a reference
used twice ... - listed as ERROR). The design file is only read (never saved); the JSON report
(same content as ImoldWorkbench.api.check) is written atomically.

JSON: "traces" (one dict per trace), "summary" {total, pass, fail, error} of the traces,
"components" (one dict per component, below), "component_summary" {total, pass, fail, error},
"all_pass". A component's dict: name, label, reference, value, package, setup (label), x_mm,
y_mm, rotation_deg (its placement on the sheet), status (PASS / FAIL / ERROR), reasons, the
check values max_strain (principal strain l1 - 1 under the courtyard), areal_min, areal_max
(areal stretch range), flatness_mm, tilt_deg, min_pad_distance_mm (null when the sheet has no
sharp edge or high-strain zone), margin (normalised slack of the tightest rule, >= 0 passes),
worst_rule, worst_at_2d [x, y], worst_at_3d [x, y, z] (mm), pads [{number, x, y}] (sheet mm),
conductive_dots [{pad, x, y, diameter_mm}], structural_dots [{x, y, diameter_mm}], conflicts
(object names of overlapping components or of a duplicate reference). With status ERROR the
values are null.

"nets" (one dict per net), "net_summary" {total, pass, fail, error}. A net's dict: name, label,
net (its name, e.g. from KiCad), status (PASS / FAIL: open, short or dangling / ERROR: a pin that
does not exist, a pin in two nets, no setup), reasons, pins ["U1.1", ...], traces (labels of the
traces on the net), open (bool: its pins are not all connected by printed copper), islands
(groups of connected pins), unrouted ["U1.1 - R1.2", ...] (the ratsnest), shorts and dangling
(one sentence each: which copper, how close, where on the sheet in mm), resistance3d_ohm (formed
resistance: two pins, the series path between them; more pins, the sum of the net's traces;
null without traces), pair_resistances_ohm {"A - B": ohm}, clearance_mm. Connectivity is that
of the printed copper on the flat sheet (pads and traces buffered by half their width).
"""

import os
import sys

from ImoldWorkbench.app.atomic_write import write_json
from ImoldWorkbench.cli.common import (EXIT_BAD_INPUT, EXIT_DESIGN_FAILS, EXIT_OK,
                                       check_design_path, check_outputs, open_checked,
                                       quiet_freecad_errors)



def add_parser(subparsers):
    p = subparsers.add_parser(
        "check", help="check every trace and component of a design (strain, width, resistance "
                      "rules; placement of the parts)",
        description="Recompute all traces and components of an iMold design and report "
                    "PASS/FAIL per trace and per component (JSON fields: see the module "
                    "ImoldWorkbench/cli/check_command.py).")
    p.add_argument("design", help="FreeCAD document (.FCStd) with a FormingSetup and traces "
                                  "and/or components")
    p.add_argument("--json", default=None, help="also write the report as JSON here")
    return p


def _format(row):
    if row["max_local_strain"] is None:     # ERROR: no current numbers, only the reason
        return "%-6s %-24s\n       %s" % (row["status"], row["label"][:24],
                                          "\n       ".join(row["reasons"]))
    s = "%-6s %-24s strain %6.1f%% (max local %6.1f%%)  L2D %8.2f mm  L3D %8.2f mm  " \
        "R %.4g -> %.4g ohm" % (row["status"], row["label"][:24], 100 * row["strain"],
                                100 * row["max_local_strain"], row["length2d_mm"],
                                row["length3d_mm"], row["resistance2d_ohm"],
                                row["resistance3d_ohm"])
    if row["reasons"]:
        s += "\n       " + "\n       ".join(row["reasons"])
    return s


def _format_row(row, describe):
    """A component's or net's line (describe(row), design_check) and its reasons below it."""
    s = "%-6s %s" % (row["status"], describe(row))
    if row["reasons"]:
        s += "\n       " + "\n       ".join(row["reasons"])
    return s


def run(args):
    path = args.design
    check_design_path(path)
    check_outputs([("--json", args.json)], [path], stdout_ok=("--json",))
    FreeCAD, doc = open_checked(path, "imold check", " (the traces do not need them; freecadcmd "
                                "loads every workbench)")
    try:
        from ImoldWorkbench.objects.design_check import check, component_line, net_line
        with quiet_freecad_errors(FreeCAD):   # a trace in ERROR lists its reason itself
            report = check(doc)
    finally:
        FreeCAD.closeDocument(doc.Name)
    report["document"] = os.path.abspath(path)
    # --json -: standard output carries the JSON alone; the readable lines go to stderr
    human = sys.stderr if args.json == "-" else sys.stdout
    for row in report["traces"]:
        print(_format(row), file=human)
    sm, cs = report["summary"], report["component_summary"]
    if sm["total"] or not cs["total"]:
        print("imold check: %s: %d traces, %d pass, %d fail, %d error"
              % (path, sm["total"], sm["pass"], sm["fail"], sm["error"]), file=human)
    for row in report["components"]:
        print(_format_row(row, component_line), file=human)
    if cs["total"]:
        print("imold check: %s: %d components, %d pass, %d fail, %d error"
              % (path, cs["total"], cs["pass"], cs["fail"], cs["error"]), file=human)
    ns = report["net_summary"]
    for row in report["nets"]:
        print(_format_row(row, net_line), file=human)
    if ns["total"]:
        print("imold check: %s: %d nets, %d pass, %d fail, %d error"
              % (path, ns["total"], ns["pass"], ns["fail"], ns["error"]), file=human)
    if args.json:
        write_json(args.json, report)
    if sm["total"] == 0 and cs["total"] == 0:
        print("imold check: error: no traces or components in %s" % path, file=sys.stderr)
        return EXIT_BAD_INPUT
    if sm["error"] or cs["error"] or ns["error"]:
        return EXIT_BAD_INPUT
    return EXIT_DESIGN_FAILS if sm["fail"] or cs["fail"] or ns["fail"] else EXIT_OK
