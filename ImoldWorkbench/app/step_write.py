"""Writing the STEP (AP214) of the formed circuit: named shapes, alone or with the mold, through
app.atomic_write (a checked temporary renamed into place by ``out.commit()``).

One Part::Feature per shape, labelled with its name, inside an App::Part "formed circuit" (the
mold, when given, is a Part::Feature "mold" beside it) in a temporary hidden document labelled
with the file's stem (the root product), closed afterwards; FreeCAD's Import.export (OCAF)
turns the labels into STEP PRODUCT names. The written file is checked: AP214, every name there.
"""

import os
import re

from ImoldWorkbench.app import atomic_write
from ImoldWorkbench.app.freecad_env import ensure_freecad

FreeCAD = ensure_freecad()

CIRCUIT_LABEL = "formed circuit"
MOLD_LABEL = "mold"
_PRODUCT = re.compile(rb"PRODUCT\('([^']*)'")


def _step_writer(shapes, mold_shape, title="iMold"):
    """writer(tmp) exporting the shapes through a temporary hidden document (its label,
    ``title``, names the STEP's root product)."""
    items = list(shapes)
    if not items and mold_shape is None:
        raise ValueError("nothing to export as STEP (no shapes and no mold)")
    for name, shape in items:
        if shape is None or shape.isNull():
            raise ValueError("STEP item %r has an empty shape" % name)

    def write(tmp):
        import Import
        previous = FreeCAD.ActiveDocument
        doc = FreeCAD.newDocument("ImoldStepExport", title, True, True)
        try:
            roots = []
            if items:
                group = doc.addObject("App::Part", "FormedCircuit")
                group.Label = CIRCUIT_LABEL
                for i, (name, shape) in enumerate(items):
                    obj = doc.addObject("Part::Feature", "Item%d" % i)
                    obj.Shape = shape
                    obj.Label = name
                    group.addObject(obj)
                roots.append(group)
            if mold_shape is not None:
                mold = doc.addObject("Part::Feature", "Mold")
                mold.Shape = mold_shape
                mold.Label = MOLD_LABEL
                roots.append(mold)
            Import.export(roots, tmp)
        finally:
            FreeCAD.closeDocument(doc.Name)
            if previous is not None:
                try:
                    FreeCAD.setActiveDocument(previous.Name)
                except Exception:
                    pass
        _check_written(tmp, items, mold_shape is not None)
    return write


def _check_written(tmp, items, with_mold):
    """ValueError unless the file is AP214 and names every item (FreeCAD may write nothing
    for a shape it cannot translate, without raising)."""
    if not os.path.isfile(tmp):
        return                      # the atomic writer says "nothing was written"
    with open(tmp, "rb") as fh:
        data = fh.read()
    if b"AUTOMOTIVE_DESIGN" not in data[:4000]:
        raise ValueError("the STEP written is not AP214 (AUTOMOTIVE_DESIGN schema)")
    count = data.count(b"PRODUCT(")
    expected = len(items) + (1 if items else 0) + (1 if with_mold else 0)
    if count < expected:
        raise ValueError("the STEP written names %d of %d products" % (count, expected))
    # one pass over the file for all names (a search per name was 13 s on a 45 MB file)
    written = set(m.decode("latin-1") for m in _PRODUCT.findall(data))
    missing = [n for n, _s in items if n.isascii() and "'" not in n and "\\" not in n
               and n not in written]
    if missing:
        raise ValueError("the STEP written lacks the name %r" % missing[0])


def stage_step(out, path, shapes, mold_shape=None):
    """Stage the STEP file of shapes [(name, Part.Shape)] (and the mold solid) at path in
    atomic_write.StagedOutputs ``out`` (``out.commit()`` places it); returns path."""
    ext = os.path.splitext(path)[1].lower() if path != atomic_write.STDOUT else ""
    suffix = ext if ext in (".step", ".stp") else ".step"
    title = os.path.splitext(os.path.basename(path))[0] if ext else "iMold"
    return out.stage(path, _step_writer(shapes, mold_shape, title or "iMold"), suffix=suffix)


def write_step(path, shapes, mold_shape=None):
    """Write the STEP file at path atomically (see stage_step); returns path."""
    with atomic_write.StagedOutputs() as out:
        stage_step(out, path, shapes, mold_shape)
        out.commit()
    return path
