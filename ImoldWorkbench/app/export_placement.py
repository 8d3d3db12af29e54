"""Placement and dispense files (CSV, mm) for a pick-and-place machine / die bonder and an
adhesive dispenser.

Origin and axes of both files: sheet coordinates, i.e. the forming map's uv = the clamped frame's
absolute coordinates in mm, x right and y up as seen from above (the printed side): the same
frame as the print layers' DXF/Gerber/SVG, so the files register with the fiducials there.

* Placement: the KiCad .pos CSV columns ``Ref,Val,Package,PosX,PosY,Rot,Side``; PosX/PosY in mm
  (4 decimals), Rot in degrees counter-clockwise positive (seen from above), normalised to
  [0, 360), Side "top" or "bottom". Input: ``[{"ref", "value", "package", "x", "y", "rotation",
  "side"}]``; rows sorted by reference (natural order: R2 before R10).
* Dispense: ``Id,Kind,PosX_mm,PosY_mm,Diameter_mm,Area_mm2,Volume_mm3,Ref,Pad``, one row per
  dot of a PrintLayers (conductive first, then structural). Area = pi d^2 / 4; the volume is an
  estimate: the dot's area times a dot height per kind (``heights``, mm; defaults
  DOT_HEIGHT: 0.08 mm conductive, 0.15 mm structural, typical dispensed heights), i.e. a
  cylinder; the dispenser's own calibration turns it into a shot size.
Both are written atomically (app.atomic_write); PLACEMENT_NOTE says the above in one sentence
for a manifest or README.
"""

import csv
import io
import math
import re

from ImoldWorkbench.app import atomic_write

PLACEMENT_COLUMNS = ("Ref", "Val", "Package", "PosX", "PosY", "Rot", "Side")
DISPENSE_COLUMNS = ("Id", "Kind", "PosX_mm", "PosY_mm", "Diameter_mm", "Area_mm2",
                    "Volume_mm3", "Ref", "Pad")
DOT_HEIGHT = {"conductive": 0.08, "structural": 0.15}
PLACEMENT_NOTE = ("Positions in mm in sheet coordinates (the forming map's uv: the clamped "
                  "frame's absolute coordinates, x right, y up, seen from above); rotation in "
                  "degrees, counter-clockwise positive.")


def _number(value, what):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError("%s is not a number: %r" % (what, value))
    if not math.isfinite(v):
        raise ValueError("%s is not finite: %r" % (what, value))
    return v


def _natural(ref):
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", str(ref))]


def _csv_text(header, rows):
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    w.writerows(rows)
    return buf.getvalue()


def placement_rows(components):
    """The placement rows (lists of strings, PLACEMENT_COLUMNS order) of components."""
    rows, seen = [], set()
    for k, c in enumerate(components):
        ref = str(c.get("ref") or "").strip()
        if not ref:
            raise ValueError("component %d has no reference" % (k + 1))
        if ref in seen:
            raise ValueError("component reference %s is used twice" % ref)
        seen.add(ref)
        x = _number(c.get("x"), "component %s x" % ref)
        y = _number(c.get("y"), "component %s y" % ref)
        rot = _number(c.get("rotation", 0.0), "component %s rotation" % ref) % 360.0
        if rot >= 360.0 - 5e-5:             # would print as 360.0000
            rot = 0.0
        side = str(c.get("side") or "top").lower()
        if side not in ("top", "bottom"):
            raise ValueError("component %s side must be top or bottom, got %r" % (ref, side))
        rows.append([ref, str(c.get("value") or ""), str(c.get("package") or ""),
                     "%.4f" % x, "%.4f" % y, "%.4f" % rot, side])
    rows.sort(key=lambda r: _natural(r[0]))
    return rows


def placement_csv(components):
    """The placement file's text."""
    return _csv_text(PLACEMENT_COLUMNS, placement_rows(components))


def dispense_rows(layers, heights=None):
    """The dispense rows (lists of strings, DISPENSE_COLUMNS order) of a PrintLayers' dots."""
    h = dict(DOT_HEIGHT)
    h.update(heights or {})
    for kind, v in h.items():
        if _number(v, "%s dot height" % kind) <= 0:
            raise ValueError("%s dot height must be positive, got %r" % (kind, v))
    rows = []
    for kind, dots in (("conductive", layers.conductive_dots),
                       ("structural", layers.structural_dots)):
        for d in dots:
            area = math.pi * d["diameter"] ** 2 / 4.0
            rows.append([d["id"], kind, "%.4f" % d["x"], "%.4f" % d["y"],
                         "%.4f" % d["diameter"], "%.6f" % area,
                         "%.6f" % (area * float(h[kind])), d["ref"], d.get("pad", "")])
    return rows


def dispense_csv(layers, heights=None):
    """The dispense file's text."""
    return _csv_text(DISPENSE_COLUMNS, dispense_rows(layers, heights))


def stage_placement(out, components, path):
    """Stage the placement CSV in an atomic_write.StagedOutputs."""
    return out.stage_text(path, placement_csv(components))


def stage_dispense(out, layers, path, heights=None):
    """Stage the dispense CSV in an atomic_write.StagedOutputs."""
    return out.stage_text(path, dispense_csv(layers, heights))


def write_placement(components, path):
    """Write the placement CSV atomically; returns path."""
    return atomic_write.write_text(path, placement_csv(components))


def write_dispense(layers, path, heights=None):
    """Write the dispense CSV atomically; returns path."""
    return atomic_write.write_text(path, dispense_csv(layers, heights))
