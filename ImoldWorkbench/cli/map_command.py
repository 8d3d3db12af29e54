"""`map`: tessellate a mold file (STEP, IGES, BREP), solve the forming map, write an FCStd and
optionally a JSON summary (both or neither)."""

import os
import time
import sys

from ImoldWorkbench.app.atomic_write import StagedOutputs
from ImoldWorkbench.app.mold_import import MoldFileError, read_mold_step
from ImoldWorkbench.cli.common import (EXIT_OK, InputError, check_direction,
                                       check_frame_options, check_freecad_path, check_int_range,
                                       check_outputs, check_positive, number, number_text,
                                       one_line, parse_sheet, quiet_freecad_errors,
                                       utf8_text, PreferenceDefault, PreferenceFlag)


def add_parser(subparsers):
    p = subparsers.add_parser(
        "map", help="map a mold (STEP) to its flat substrate and save a FreeCAD document",
        description="Tessellate the mold's formed surface, compute the forming map and save "
                    "an FCStd with FormingSetup, FormedMesh and SubstrateMesh.")
    p.add_argument("mold", help="mold solid: STEP (.step/.stp), IGES or BREP file")
    p.add_argument("--out", required=True, help="output FreeCAD document (.FCStd)")
    p.add_argument("--alpha", type=number, default=PreferenceDefault("alpha"),
                   help="material parameter in [0, 1] (0 = ARAP, 1 = conformal; default: the "
                        "alpha of the iMold preference DefaultMaterial [PETG, 0.2143]; when "
                        "given, the setup's Material is Custom)")
    p.add_argument("--mesh-size", type=number, default=PreferenceDefault("mesh_size"),
                   help="target edge length, mm (default: the iMold preference MeshSize [2])")
    p.add_argument("--boundary", choices=["clamped", "free"], default="clamped")
    frame = p.add_mutually_exclusive_group()
    frame.add_argument("--margin", type=number, default=PreferenceDefault("margin"),
                       help="clamp frame margin around the footprint, mm (> 0; default: the "
                            "iMold preference Margin [20]; --boundary clamped only)")
    frame.add_argument("--sheet", type=parse_sheet, default=None, metavar="WxH",
                       help="sheet size in mm centred on the footprint, e.g. 240x200 "
                            "(--boundary clamped only)")
    p.add_argument("--thickness", type=number, default=PreferenceDefault("thickness"),
                   help="sheet thickness, mm (default: the thickness of the iMold preference "
                        "DefaultMaterial's record [0.75 when it records none])")
    p.add_argument("--draw-direction", type=number, nargs=3, default=None,
                   metavar=("X", "Y", "Z"),
                   help="draw (forming) direction (default 0 0 1, or with --base-face the "
                        "base face's inward normal)")
    p.add_argument("--base-face", type=int, default=None, metavar="N",
                   help="the face lying on the forming table, numbered from 1 like FreeCAD's "
                        "Face<N> (default: found automatically)")
    p.add_argument("--allow-undercuts", action="store_true",
                   help="map even if the mold has undercuts")
    p.add_argument("--uniform-mesh", action="store_true", default=PreferenceFlag("adaptive"),
                   help="uniform edge length --mesh-size everywhere (default: the iMold "
                        "preference AdaptiveMesh [on]: adaptive, --mesh-size is the finest "
                        "size, up to 4x it on flat regions)")
    p.add_argument("--max-iterations", type=int, default=1000)
    p.add_argument("--tolerance", type=number, default=1e-8)
    p.add_argument("--json", default=None, help="also write a JSON summary here")
    return p


def run(args):
    return run_map(args)


def _check_args(args):
    if not (0.0 <= args.alpha <= 1.0):
        raise InputError("--alpha %s is outside [0, 1]" % number_text(args.alpha))
    check_positive("--mesh-size", args.mesh_size)
    check_frame_options(args)
    check_positive("--thickness", args.thickness)
    check_int_range("--max-iterations", args.max_iterations, 1)
    check_positive("--tolerance", args.tolerance, unit="")
    if args.draw_direction is not None:
        check_direction("--draw-direction", args.draw_direction)
    if args.base_face is not None:
        check_int_range("--base-face", args.base_face, 1)
    if not args.out.lower().endswith(".fcstd"):
        raise InputError("--out must name a .FCStd file, got %s" % args.out)
    check_outputs([("--out", args.out), ("--json", args.json)], [args.mold],
                  stdout_ok=("--json",))
    check_freecad_path("mold", args.mold)
    check_freecad_path("--out", args.out, output=True)


def _material(args):
    """{"material": the default material's name} when --alpha was not given (its alpha is the
    default --alpha); an explicit --alpha is a custom material: {} (Material becomes Custom,
    unless the value is PETG's own alpha)."""
    if not getattr(args.alpha, "from_preference", False):
        return {}
    from ImoldWorkbench.app import preferences
    return {"material": preferences.stored_or_builtin("DefaultMaterial")}


def run_map(args):
    _check_args(args)
    # the meshing children start now: their interpreters and imports overlap ours and the STEP
    from ImoldWorkbench.app import gmsh_process
    gmsh_process.prestart()
    t_import = time.perf_counter()
    try:
        solid = read_mold_step(args.mold)
    except MoldFileError as exc:
        raise InputError(str(exc))
    t_import = time.perf_counter() - t_import

    from ImoldWorkbench.app.freecad_env import ensure_freecad
    FreeCAD = ensure_freecad()
    # the three modules map needs, not the whole api (its import: 0.17-0.33 s more in the venv)
    from ImoldWorkbench.objects.forming_setup import make_forming_setup, setup_summary
    from ImoldWorkbench.objects.forming_setup_parameters import normalise_properties
    from ImoldWorkbench.objects.stored_map import get_forming_map

    props = {"Alpha": args.alpha, "MeshSize": args.mesh_size, "Boundary": args.boundary,
             "SheetThickness": args.thickness, "DrawDirection": _draw_direction(args, solid),
             "AllowUndercuts": bool(args.allow_undercuts), "MaxIterations": args.max_iterations,
             "Tolerance": args.tolerance, "AdaptiveMesh": not args.uniform_mesh}
    if args.base_face is not None:
        props["BaseFace"] = args.base_face - 1       # FormingSetup.BaseFace is 0-based
    if args.sheet is not None:
        props.update(FrameMode="SheetSize", SheetWidth=args.sheet[0], SheetHeight=args.sheet[1])
    else:
        props.update(FrameMode="Margin", Margin=20.0 if args.margin is None else args.margin)
    try:
        props = normalise_properties(props)
    except (TypeError, ValueError) as exc:
        raise InputError(one_line(exc))

    stem = utf8_text(os.path.splitext(os.path.basename(args.out))[0])
    docname = "".join(c if c.isalnum() else "_" for c in stem) or "design"
    doc = FreeCAD.newDocument(docname)
    try:
        doc.Label = stem
        mold = doc.addObject("Part::Feature", "Mold")
        mold.Label = utf8_text(os.path.splitext(os.path.basename(args.mold))[0])
        mold.Shape = solid
        try:
            setup = make_forming_setup(doc, mold, **_material(args), **props)
        except (TypeError, ValueError) as exc:
            raise InputError(one_line(exc))
        t_recompute = time.perf_counter()
        with quiet_freecad_errors(FreeCAD):
            doc.recompute()
        t_recompute = time.perf_counter() - t_recompute
        if "Invalid" in setup.State or not setup.SolveStamp:
            err = getattr(setup.Proxy, "last_error", None)
            if isinstance(err, KeyboardInterrupt):
                raise err
            msg = one_line(err if err is not None else setup.getStatusString())
            if msg.startswith("no base face") and args.base_face is None:
                msg += " (--base-face N picks it, N as in FreeCAD's Face<N>; the draw " \
                       "direction then follows its normal)"
            elif "does not face against the draw direction" in msg and args.base_face is not None:
                msg += " (without --draw-direction it follows the base face's normal)"
            if err is None or isinstance(err, ValueError):
                raise InputError(msg)
            raise RuntimeError(msg)
        summary = setup_summary(setup)
        summary.update(input=os.path.abspath(args.mold), output=os.path.abspath(args.out))
        summary["map"] = get_forming_map(setup).summary()
        # seconds per stage: STEP import, the tessellation's own stages (base face, undercuts,
        # frame, shell, mesh, weld/orient, validation), the solve, and the rest of the
        # recompute (results, meshes and colours written into the document)
        stages = {"import": t_import}
        stages.update(getattr(setup.Proxy, "last_stages", None) or {})
        r = summary["results"]
        stages["solve"] = r.get("SolveSeconds")
        stages["document"] = max(0.0, t_recompute - float(r.get("MeshSeconds") or 0.0)
                                 - float(r.get("SolveSeconds") or 0.0))
        summary["stages"] = stages
        if summary["map"].get("solve_seconds") is None:
            summary["map"]["solve_seconds"] = summary["results"].get("SolveSeconds")
        warnings = _warnings(summary)
        summary["warnings"] = warnings
        with StagedOutputs() as outputs:     # both files or neither
            t_write = time.perf_counter()
            outputs.stage_document(doc, args.out)
            stages["write"] = time.perf_counter() - t_write     # the FCStd (staged copy)
            if args.json:
                outputs.stage_json(args.json, summary)
            outputs.commit()
        r = summary["results"]
        print("imold map: %s -> %s: %d triangles, %d iterations%s, stretch %.4g..%.4g, "
              "min thickness %.4g mm%s" % (
                  args.mold, args.out, r["Triangles"], r["Iterations"],
                  "" if r["Converged"] else " (NOT converged)", r["MinStretch"],
                  r["MaxStretch"], r["MinThickness"],
                  " (unreliable; %.4g mm over the reliable triangles)"
                  % (r["ReliableMinThicknessRatio"] * args.thickness)
                  if r.get("ThinnestUnreliable") else ""),
              file=sys.stderr if args.json == "-" else sys.stdout)   # --json -: JSON alone
        for w in warnings:
            print("imold map: warning: %s" % w, file=sys.stderr)
    finally:
        FreeCAD.closeDocument(doc.Name)
    return EXIT_OK


def _draw_direction(args, solid):
    """--draw-direction, else with --base-face N that face's inward normal, else +Z."""
    if args.draw_direction is not None:
        return tuple(args.draw_direction)
    if args.base_face is None:
        return (0.0, 0.0, 1.0)
    if args.base_face > len(solid.Faces):
        raise InputError("--base-face %d is out of range: the mold has %d faces (Face1..Face%d)"
                         % (args.base_face, len(solid.Faces), len(solid.Faces)))
    from ImoldWorkbench.app.mold_analysis import mid_normal
    return tuple(-float(c) for c in mid_normal(solid.Faces[args.base_face - 1]))


def _warnings(summary):
    """Every warning of the run (stderr and the JSON's "warnings"): the setup's Warnings (mold
    features below the mesh resolution, mesh quality), the iteration cap, folded triangles."""
    r = summary["results"]
    out = list(r.get("Warnings") or [])
    if not r["Converged"]:
        out.append("the solve stopped at the iteration cap before reaching the tolerance")
    folded = int(summary["map"].get("folded_triangles") or 0)
    if folded:
        out.append("%d triangles of the substrate are folded (inverted): the print pattern is "
                   "not valid there; check the mold for undercuts at the clamp frame or use a "
                   "finer mesh" % folded)
    return out
