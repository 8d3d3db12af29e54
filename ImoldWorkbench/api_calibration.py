"""Scripting API for material calibration (re-exported by ImoldWorkbench.api).

    from ImoldWorkbench import api_calibration as cal
    mold = cal.make_calibration_mold("hemisphere", radius=40)      # CalibrationMold
    mold.export_step("dome.step")
    cal.make_print_pattern(mold, pitch=1.0).write_dxf("grid.dxf")
    res = cal.calibrate("dome.step", "before.csv", "after.csv", sheet=(304.8, 304.8),
                        mesh_size=3)
    res.alpha, res.alpha_std, res.rms_mm, res.max_mm
    cal.save_material("PETG 0.5 mm", res.alpha, thickness_mm=0.5, provenance=res.provenance)

Lengths in mm. The fit uses the same forming model as a FormingSetup: the mold is tessellated
with tessellation.tessellate_mold (same boundary, clamp frame, mesh size and draw direction
options as `map`) and Solver.calibration.fit_alpha does the rest.
"""

import datetime
import os

import numpy as np

from ImoldWorkbench.app import calibration_kit as _kit
from ImoldWorkbench.app import materials as _mat
from ImoldWorkbench.app.calibration_io import check_csv_text
from ImoldWorkbench.app.atomic_write import write_text
from ImoldWorkbench.objects.residual_map import show_residuals  # noqa: F401 (re-export)
from ImoldWorkbench.Solver.calibration import (CalibrationCase, CalibrationError,
                                               as_node_table, fit_alpha, match_nodes)

DEFAULT_MARGIN = 20.0


def _gui_progress(steps, text):
    """(progress, stop) showing FreeCAD's status-bar progress bar in the GUI, where Esc cancels;
    (None, no-op) without a GUI. progress has fit_alpha's signature; a user abort raises
    SolveCancelled."""
    from ImoldWorkbench.app.progress import status_bar_progress
    bar = status_bar_progress(text, steps, "calibration cancelled by the user")
    if bar is None:
        return None, lambda: None
    return (lambda done, alpha, rms: bar.step()), bar.stop


def make_calibration_mold(kind="pyramid", doc=None, name=None, **sizes):
    """A calibration mold (CalibrationMold; see calibration_kit for the sizes, mm).

    With ``doc`` it is also inserted as a parametric CalibrationMold document object (its sizes
    are properties; editing one rebuilds the solid on recompute; one transaction), available as
    ``mold.document_object``. Raises calibration_kit.KitError for bad sizes.
    """
    mold = _kit.CalibrationMold(kind, **sizes)
    mold.document_object = None
    if doc is not None:
        mold.document_object = insert_calibration_mold(doc, mold, name=name)
    return mold


def insert_calibration_mold(doc, mold, name=None):
    """Insert a CalibrationMold into doc as a parametric CalibrationMold object (Part::
    FeaturePython, one transaction, its solid built); returns the document object."""
    from ImoldWorkbench.objects.calibration_mold import make_calibration_mold_object
    return make_calibration_mold_object(doc, mold, name=name)


def make_print_pattern(mold=None, pitch=1.0, sheet=_kit.DEFAULT_SHEET, margin=None,
                       fiducial_every=10, extent=None):
    """The printed grid for a calibration mold, in the clamped map's sheet frame (PrintPattern:
    write_dxf / write_svg / write_csv)."""
    return _kit.pattern_for_mold(mold, pitch=pitch, sheet=sheet, margin=margin,
                                 fiducial_every=fiducial_every, extent=extent)


def _mold_shape(mold):
    """Part.Shape (one solid) from a CalibrationMold, Part shape, document object or file."""
    if isinstance(mold, _kit.CalibrationMold):
        return mold.shape()
    if isinstance(mold, (str, os.PathLike)):
        from ImoldWorkbench.app.mold_import import MoldFileError, read_mold_step
        try:
            return read_mold_step(str(mold))
        except MoldFileError as exc:
            raise CalibrationError("bad file", str(exc)) from exc
    shape = getattr(mold, "Shape", mold)
    if not hasattr(shape, "Solids"):
        raise CalibrationError("bad option", f"cannot use {type(mold).__name__} as a mold "
                               f"(give a CalibrationMold, Part shape, document object or STEP "
                               f"path)")
    solids = shape.Solids
    if len(solids) != 1:
        raise CalibrationError("bad option", f"the mold must hold exactly one solid, found "
                               f"{len(solids)}")
    return solids[0]


def formed_surface(mold, mesh_size=2.0, boundary="clamped", margin=None, sheet=None,
                   draw_direction=(0.0, 0.0, 1.0), base_face=None, allow_undercuts=False):
    """Tessellate a mold like a FormingSetup does: FormedSurface (vertices, faces, frame)."""
    from ImoldWorkbench.app.freecad_env import ensure_freecad
    ensure_freecad()
    from ImoldWorkbench.app.tessellation import tessellate_mold
    if margin is None and sheet is None:
        if isinstance(mold, _kit.CalibrationMold):
            sheet = _kit.DEFAULT_SHEET
        else:
            margin = DEFAULT_MARGIN
    shape = _mold_shape(mold)
    return tessellate_mold(shape, mesh_size=mesh_size, boundary=boundary, margin=margin,
                           sheet=sheet, draw_direction=draw_direction, base_face=base_face,
                           allow_undercuts=allow_undercuts, adaptive=False)


def _as_list(x):
    return list(x) if isinstance(x, (list, tuple)) and x and not _is_pair(x) else [x]


def _is_pair(x):
    # (ids, array) node data is a 2-tuple whose second item is array-like of rows
    return (isinstance(x, tuple) and len(x) == 2 and not isinstance(x[0], (str, os.PathLike))
            and np.ndim(x[1]) == 2)


def calibrate(mold, before, after, mesh_size=2.0, boundary="clamped", margin=None, sheet=None,
              draw_direction=(0.0, 0.0, 1.0), base_face=None, allow_undercuts=False,
              noise_mm=0.05, allow_unmatched_before=False, fit_placement=False, offset_mm=0.0,
              names=None, **fit_options):
    """Fit alpha to measured nodes of one or more calibration molds.

    mold: CalibrationMold, Part shape, document object or STEP path (or a list of them; then
    before/after are lists of the same length). before: 2D sheet positions (CSV path id,x,y,
    PrintPattern, NodeTable, dict or (ids, (k,2))); after: 3D positions in the mold frame (CSV
    id,x,y,z, NodeTable from calibration_io.after_from_scan, dict or (ids, (k,3))).
    allow_unmatched_before: use only the before nodes that were measured after forming (for a
    whole printed pattern as `before`); otherwise ids in one file only are an error.
    fit_placement: also fit the print's 2D rigid placement on the mold (clamped mode; always on
    in free mode). offset_mm: distance of the measured surface from the sheet's mold side
    (the sheet thickness for a grid printed on top and scanned from outside; default 0).
    Forming options as for `map`, except that the clamped mode needs the clamp frame the sheet
    was formed with: ``sheet`` (W, H) or ``margin`` (the kit's default sheet is 304.8 x 304.8
    mm); without either it raises CalibrationError("bad option"). noise_mm is the scan's per-coordinate noise (the warning
    threshold; see Solver.calibration.fit_alpha, which also takes **fit_options).
    Returns a CalibrationResult (alpha, alpha_std, rms_mm, max_mm, nodes, samples, warnings,
    provenance, ...). Raises CalibrationError / TessellationError for bad input.
    """
    if boundary == "clamped" and margin is None and sheet is None:
        raise CalibrationError("bad option", f"the clamped calibration needs the clamp frame the "
                               f"sheet was formed with: give sheet=(W, H) (the calibration "
                               f"kit's default is {_kit.DEFAULT_SHEET[0]:g}x"
                               f"{_kit.DEFAULT_SHEET[1]:g} mm) or margin=MM")
    molds = _as_list(mold)
    befores = _as_list(before)
    afters = _as_list(after)
    if not (len(molds) == len(befores) == len(afters)):
        raise CalibrationError("bad option", f"{len(molds)} mold(s), {len(befores)} before and "
                               f"{len(afters)} after data sets: give one of each per mold")
    names = list(names) if names else [_mold_name(m, k) for k, m in enumerate(molds)]
    cases, frames, quality = [], [], []
    for m, b, a, nm in zip(molds, befores, afters, names):
        if isinstance(b, _kit.PrintPattern):
            b = b.node_table()
            allow_b = True
        else:
            allow_b = allow_unmatched_before
        for f in (b, a):
            if isinstance(f, (str, os.PathLike)) and os.path.isfile(f):
                check_csv_text(f)
        bt = as_node_table(b, 2, f"{nm} before")
        at = as_node_table(a, 3, f"{nm} after")
        if allow_b:
            keep = set(at.ids)
            sel = [k for k, i in enumerate(bt.ids) if i in keep]
            bt = type(bt)([bt.ids[k] for k in sel], bt.positions[sel], bt.source)
        ids, xy, xyz = match_nodes(bt, at, nm)
        surf = formed_surface(m, mesh_size=mesh_size, boundary=boundary, margin=margin,
                              sheet=sheet, draw_direction=draw_direction, base_face=base_face,
                              allow_undercuts=allow_undercuts)
        cases.append(CalibrationCase(surf.vertices, surf.faces, ids, xy, xyz,
                                     boundary=boundary, draw_direction=draw_direction, name=nm,
                                     fit_placement=fit_placement, offset_mm=offset_mm))
        frames.append(surf.frame)
        quality.append({"triangles": int(len(surf.faces)), "vertices": int(len(surf.vertices))})
    stop = None
    if fit_options.get("progress") is None:
        # about grid + 15 objective evaluations (coarse grid, then the bounded refinement)
        steps = int(fit_options.get("grid", 11)) + 15
        gui_progress, stop = _gui_progress(steps, "iMold: fitting alpha")
        if gui_progress is not None:
            fit_options["progress"] = gui_progress
    try:
        res = fit_alpha(cases, noise_mm=noise_mm, **fit_options)
    finally:
        if stop is not None:
            stop()
    res.frames = frames
    res.mesh = quality
    res.options = {"mesh_size": float(mesh_size), "boundary": boundary,
                   "margin": None if margin is None else float(margin),
                   "sheet": None if sheet is None else [float(s) for s in sheet],
                   "draw_direction": [float(x) for x in draw_direction],
                   "fit_placement": bool(fit_placement) or boundary == "free",
                   "offset_mm": float(offset_mm)}
    res.provenance = {
        "method": "iMold calibrate: RMS 3D node distance minimised over alpha",
        "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "molds": names, "scans": [_describe(a) for a in afters],
        "before": [_describe(b) for b in befores], "rms_mm": res.rms_mm,
        "max_mm": res.max_mm, "alpha_std": res.alpha_std, "nodes": res.n_nodes,
        **res.options}
    res._cases = cases
    return res


def _mold_name(m, k):
    if isinstance(m, (str, os.PathLike)):
        return os.path.splitext(os.path.basename(str(m)))[0]
    if isinstance(m, _kit.CalibrationMold):
        return m.kind
    return getattr(m, "Label", None) or f"mold{k + 1}"


def _describe(x):
    if isinstance(x, (str, os.PathLike)):
        return os.path.abspath(str(x))
    return getattr(x, "source", type(x).__name__)


def materials():
    """All library materials (built-in and user), list of dicts."""
    return _mat.materials()


def save_material(name, alpha=None, thickness_mm=None, forming_temperature_c=None, notes="",
                  provenance=None, overwrite=False, result=None, path=None):
    """Save a user material (FreeCAD user data folder). ``result``: a CalibrationResult whose
    alpha and provenance are used when alpha/provenance are not given."""
    if result is not None:
        alpha = result.alpha if alpha is None else alpha
        if provenance is None:
            provenance = dict(getattr(result, "provenance", {}) or {})
    if alpha is None:
        raise _mat.MaterialError("save_material needs alpha (or a calibration result)")
    return _mat.save_material(name, alpha, thickness_mm=thickness_mm,
                              forming_temperature_c=forming_temperature_c, notes=notes,
                              provenance=provenance, overwrite=overwrite, path=path)


def objective_svg(result, path=None, width=480, height=300):
    """SVG line plot of RMS (mm) against alpha of a CalibrationResult; returns the SVG text and
    writes it atomically to ``path`` if given."""
    from ImoldWorkbench.Solver.calibration_plot import objective_svg as svg_text
    text = svg_text(result, width=width, height=height)
    if path is not None:
        write_text(path, text)
    return text


def __getattr__(name):
    # Documents saved by 0.1.0 name ResidualMap / ViewProviderResidualMap in this module.
    from ImoldWorkbench import migrate
    return migrate.moved_attribute(__name__, name)


__all__ = ["make_calibration_mold", "insert_calibration_mold", "make_print_pattern", "calibrate", "formed_surface",
           "materials", "save_material", "show_residuals", "objective_svg", "CalibrationError"]
