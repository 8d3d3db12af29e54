"""Export a design's manufacturing files: ``export(doc, folder, formats) -> [paths]``.

Per forming setup (file stem: the setup's label made file-safe), from its PrintLayer's settings
(fiducials, crossover margin; the defaults when it has none):
  dxf       <stem>.dxf (one DXF layer per process layer)      app/export_dxf
  gbr       <stem>-<layer>.gbr (Gerber X2, one per layer)      app/export_gerber
  svg       <stem>.svg                                         app/export_svg
  pdf       <stem>-proof.pdf (proof sheet)                     app/export_pdf
  pos       <stem>-placement.csv (KiCad .pos columns)          app/export_placement
  dispense  <stem>-dispense.csv                                app/export_placement
  step      <stem>-formed.step (formed circuit: trace ribbons,  app/export_step via
            pads, bodies; skipped without traces/components)  objects/formed_circuit

Every file goes through ONE atomic_write.StagedOutputs: all are written or none (a folder's
other files are untouched; a folder created for the export is removed again when it fails).
The document is not changed (no recompute, no save): traces and components export as they were
last computed. A design without a FormingSetup raises ValueError; one with neither traces nor
components gives the outline and fiducials only, with a warning.
"""

import datetime
import hashlib
import os
import re

from ImoldWorkbench.app import atomic_write
from ImoldWorkbench.app.export_formats import FORMATS
from ImoldWorkbench.app import print_geometry as pg
from ImoldWorkbench.app.units import to_mm
from ImoldWorkbench.objects.print_layer import print_layers_of
from ImoldWorkbench.objects.print_layer_inputs import collect
from ImoldWorkbench.objects.stored_map import is_forming_setup

class HashedOutputs(atomic_write.StagedOutputs):
    """StagedOutputs that records each staged file's sha256 and size (for a manifest)."""

    def __init__(self):
        super().__init__()
        self.records = []

    def stage(self, path, writer, suffix=None, expected_size=None):
        seen = {}

        def write(tmp):
            seen["tmp"] = tmp
            writer(tmp)
        out = super().stage(path, write, suffix=suffix, expected_size=expected_size)
        h = hashlib.sha256()
        with open(seen["tmp"], "rb") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                h.update(block)
        self.records.append({"path": os.path.abspath(path), "name": os.path.basename(path),
                             "sha256": h.hexdigest(), "size": os.path.getsize(seen["tmp"])})
        return out


def normalise_formats(formats):
    """The formats as a list of known names (ValueError naming an unknown one)."""
    if isinstance(formats, str):
        formats = [f for f in re.split(r"[,\s]+", formats) if f]
    out = []
    for f in formats:
        f = str(f).strip().lower()
        if f in ("gerber", "gbr"):
            f = "gbr"
        if f not in FORMATS:
            raise ValueError("unknown export format %r (known: %s)" % (f, ", ".join(FORMATS)))
        if f not in out:
            out.append(f)
    if not out:
        raise ValueError("no export format given (known: %s)" % ", ".join(FORMATS))
    return out


def setups_of(doc):
    setups = [o for o in doc.Objects if is_forming_setup(o)]
    if not setups:
        raise ValueError("the design has no FormingSetup: nothing to print (map a mold first)")
    return setups


def file_stem(label):
    stem = re.sub(r"[^A-Za-z0-9._-]+", "_", str(label)).strip("._") or "setup"
    return stem


def setup_layers(setup):
    """(PrintLayers, collected inputs) of a setup, with its PrintLayer's settings if any."""
    data = collect(setup)
    fid, margin = None, pg.CROSSOVER_MARGIN
    pls = print_layers_of(setup)
    if pls:
        pl = pls[0]
        margin = to_mm(pl.CrossoverMargin)
        if pl.FiducialsMode == "Custom":
            fid = [(float(v.x), float(v.y)) for v in pl.Fiducials]
    layers = pg.build_print_layers(
        traces=data["traces"], pads=data["pads"], conductive_dots=data["conductive_dots"],
        structural_dots=data["structural_dots"], outline=data["outline"], fiducials=fid,
        crossover_margin=margin)
    return layers, data


def stage_export(out, doc, folder, formats=FORMATS, date=None):
    """Stage every requested file of every setup of doc in ``out``; returns {"files": [paths],
    "warnings": [str], "setups": [{"setup", "stem", "layers" (summary)}]}."""
    formats = normalise_formats(formats)
    setups = setups_of(doc)
    date = date or datetime.date.today().isoformat()
    stems, files, warnings, info = set(), [], [], []
    for setup in setups:
        stem = file_stem(setup.Label)
        while stem in stems:
            stem += "_"
        stems.add(stem)
        layers, data = setup_layers(setup)
        warnings += ["%s: %s" % (setup.Label, w) for w in data["warnings"] + layers.warnings]
        if not data["trace_objects"] and not data["component_objects"]:
            warnings.append("%s: no traces and no components: only the sheet outline and the "
                            "fiducials are exported" % setup.Label)
        path = os.path.join(folder, stem)
        for f in formats:
            files += _stage_one(out, f, setup, layers, data, folder, stem, path, date)
        info.append({"setup": setup.Label, "stem": stem, "layers": layers.summary()})
    return {"files": files, "warnings": warnings, "setups": info}


def _stage_one(out, fmt, setup, layers, data, folder, stem, path, date):
    if fmt == "dxf":
        from ImoldWorkbench.app.export_dxf import stage_dxf
        return [stage_dxf(out, layers, path + ".dxf")]
    if fmt == "gbr":
        from ImoldWorkbench.app.export_gerber import stage_gerbers
        return list(stage_gerbers(out, layers, folder, stem, creation_date=date))
    if fmt == "svg":
        from ImoldWorkbench.app.export_svg import stage_svg
        return [stage_svg(out, layers, path + ".svg", title="%s print layers" % setup.Label)]
    if fmt == "pdf":
        from ImoldWorkbench.app.export_pdf import stage_pdf
        mold = setup.Mold.Label if getattr(setup, "Mold", None) is not None else setup.Label
        return [stage_pdf(out, layers, path + "-proof.pdf", part=mold,
                          material=str(getattr(setup, "Material", "") or ""),
                          alpha=float(setup.SolvedAlpha or setup.Alpha), date=date)]
    if fmt == "pos":
        from ImoldWorkbench.app.export_placement import stage_placement
        return [stage_placement(out, data["components"], path + "-placement.csv")]
    if fmt == "dispense":
        from ImoldWorkbench.app.export_placement import stage_dispense
        return [stage_dispense(out, layers, path + "-dispense.csv")]
    if fmt == "step":
        if not data["trace_objects"] and not data["component_objects"]:
            return []          # nothing formed to export (the warning says so)
        from ImoldWorkbench.app.export_step import stage_step
        from ImoldWorkbench.objects.formed_circuit import formed_circuit
        return [stage_step(out, path + "-formed.step", formed_circuit(setup))]
    raise ValueError("unknown export format %r" % fmt)


def prepare_folder(folder):
    """Make sure folder exists (creating one missing level); returns True if it was created.
    ValueError for a file in the way, a missing parent or a folder that is not writable."""
    if not folder:
        raise ValueError("no output folder given")
    if os.path.exists(folder) and not os.path.isdir(folder):
        raise ValueError("output folder %s is a file, not a folder" % folder)
    created = False
    if not os.path.isdir(folder):
        parent = os.path.dirname(os.path.abspath(folder))
        if not os.path.isdir(parent):
            raise ValueError("output folder %s cannot be made: its parent %s does not exist"
                             % (folder, parent))
        try:
            os.mkdir(folder)
        except OSError as exc:
            raise ValueError("output folder %s cannot be made: %s" % (folder, exc.strerror))
        created = True
    if not os.access(folder, os.W_OK | os.X_OK):
        raise ValueError("output folder %s is not writable" % folder)
    return created


def remove_if_empty(folder):
    try:
        os.rmdir(folder)
    except OSError:
        pass


def export(doc, folder, formats=FORMATS):
    """Write the manufacturing files of doc into folder, all or none; returns their paths."""
    formats = normalise_formats(formats)
    setups_of(doc)
    created = prepare_folder(folder)
    try:
        with HashedOutputs() as out:
            result = stage_export(out, doc, folder, formats)
            out.commit()
    except BaseException:
        if created:
            remove_if_empty(folder)
        raise
    for w in result["warnings"]:
        try:
            import FreeCAD
            FreeCAD.Console.PrintWarning("iMold export: %s\n" % w)
        except ImportError:
            pass
    return result["files"]
