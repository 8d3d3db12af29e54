"""`export` subcommand: the manufacturing files of a design (print layers, placement, dispense,
STEP), all or none.

    python -m ImoldWorkbench export design.FCStd --out FOLDER [--formats dxf,gbr,...]
        [--json manifest.json] [--refuse-failing]

The design is checked first (ImoldWorkbench.objects.design_check.check, in memory; the file is
never saved). Exit codes: 0 written, the design passes; 1 the design fails its checks (the files
are still written and the manifest says "design_passes": false, unless --refuse-failing: then
nothing is written); 2 bad input (missing / damaged FCStd, no FormingSetup, an unknown format,
an output folder that cannot be written); 3 a file could not be written (nothing is left half
written). --json: a manifest {"document", "folder", "formats", "design_passes", "failing",
"warnings", "setups", "files": [{"path", "name", "sha256", "size"}]}, staged with the files.
Formats: see ImoldWorkbench/objects/export.py (default: all).
"""

import os
import sys

from ImoldWorkbench.cli.common import (EXIT_DESIGN_FAILS, EXIT_OK, InputError,
                                       check_freecad_path, check_outputs, open_checked,
                                       quiet_freecad_errors)


def add_parser(subparsers):
    from ImoldWorkbench.app.export_formats import FORMATS
    p = subparsers.add_parser(
        "export", help="write the print layers (DXF, Gerber, SVG, PDF proof), placement and "
                       "dispense files and the formed circuit (STEP)",
        description="Export the manufacturing files of an iMold design into a folder, all or "
                    "none; the design file is only read.")
    p.add_argument("design", help="FreeCAD document (.FCStd) with a FormingSetup")
    p.add_argument("--out", required=True, help="output folder (created if its parent exists)")
    p.add_argument("--formats", default=",".join(FORMATS),
                   help="comma-separated subset of %s (default: all)" % ",".join(FORMATS))
    p.add_argument("--json", default=None, help="also write a manifest (sha256 of every file)")
    p.add_argument("--refuse-failing", action="store_true",
                   help="write nothing when the design fails its checks (exit 1)")
    return p


def _failing(report):
    out = []
    for kind in ("traces", "components", "nets"):
        for r in report.get(kind) or []:
            if r["status"] != "PASS":
                out.append({"kind": kind[:-1], "label": r["label"], "status": r["status"],
                            "reasons": r["reasons"]})
    return out


def run(args):
    from ImoldWorkbench.objects import export as ex
    path = args.design
    try:
        formats = ex.normalise_formats(args.formats)
    except ValueError as exc:
        raise InputError("--formats: %s" % exc)
    if os.path.exists(args.out) and not os.path.isdir(args.out):
        raise InputError("--out %s is a file, not a folder" % args.out)
    check_outputs([("--json", args.json)], [path])
    check_freecad_path("--out", os.path.join(args.out, "x"), output=True)
    FreeCAD, doc = open_checked(path, "imold export")
    created = False
    try:
        try:
            ex.setups_of(doc)
        except ValueError as exc:
            raise InputError(str(exc))
        from ImoldWorkbench.objects.design_check import check
        with quiet_freecad_errors(FreeCAD):
            report = check(doc)
        failing = _failing(report)
        passes = not failing
        if failing and args.refuse_failing:
            for f in failing:
                print("imold export: %s %s %s: %s" % (f["status"], f["kind"], f["label"],
                                                      "; ".join(f["reasons"])), file=sys.stderr)
            print("imold export: the design fails its checks; --refuse-failing: nothing "
                  "written", file=sys.stderr)
            return EXIT_DESIGN_FAILS
        try:
            created = ex.prepare_folder(args.out)
        except ValueError as exc:
            raise InputError("--out: %s" % exc)
        try:
            with ex.HashedOutputs() as out:
                try:
                    result = ex.stage_export(out, doc, args.out, formats)
                except ValueError as exc:
                    raise InputError(str(exc))
                manifest = {"document": os.path.abspath(path),
                            "folder": os.path.abspath(args.out), "formats": formats,
                            "design_passes": passes, "failing": failing,
                            "warnings": result["warnings"], "setups": result["setups"],
                            "files": list(out.records)}
                if args.json:
                    out.stage_json(args.json, manifest)
                out.commit()
        except BaseException:
            if created:
                ex.remove_if_empty(args.out)
            raise
    finally:
        FreeCAD.closeDocument(doc.Name)
    for w in result["warnings"]:
        print("imold export: warning: %s" % w, file=sys.stderr)
    for rec in manifest["files"]:
        print("%s  %10d  %s" % (rec["sha256"][:16], rec["size"], rec["path"]))
    print("imold export: %d files in %s%s" % (len(manifest["files"]), args.out,
                                               "" if passes else " (the design FAILS its checks)"))
    return EXIT_OK if passes else EXIT_DESIGN_FAILS
