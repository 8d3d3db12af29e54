"""Gerber X2 (RS-274X with X2 attributes, 1:1, mm) of the print layers: one file per layer.

A small writer of exactly the constructs needed, not a library: Ucamco's gerber-writer
(Apache-2.0, pure Python) was checked and not used, because its 0.4.3.3 writes the X2 attributes
only in the G04 #@! comment form (not as %TF/%TA extended commands), picks the coordinate format
from the data instead of a fixed 3.6, and stamps the time into every file (no reproducible
bytes). What is written:

* header: ``%TF.GenerationSoftware,iMold,ImoldWorkbench,<version>*%``, ``%TF.FileFunction,..*%``
  and ``%TF.FilePolarity,Positive*%`` (see FILE_FUNCTION), ``%TF.Part,Single*%``, optionally
  ``%TF.CreationDate,..*%``; ``%FSLAX36Y36*%`` (absolute, leading zeros omitted, 3 integer and 6
  decimal digits: 1 nm steps; 4-6 integer digits only when a coordinate reaches 1000 mm),
  ``%MOMM*%``;
* every area as a region (G36/G37, G01 linear segments, closed back to its start) of the same
  vertices as the DXF, with ``%TA.AperFunction,<function>*%`` before it (see APER_FUNCTION).
  Holes are clear regions (``%LPC*%``) drawn right after their polygon, then back to dark
  (``%LPD*%``); polygons go largest exterior first, so an island inside a hole comes after the
  clear region that opened the hole;
* the sheet outline as draws (D01) of a 0.1 mm round aperture with AperFunction Profile;
* ``M02*`` at the end.
Files are staged together through atomic_write.StagedOutputs: all of them land, or none.
"""

import math
import os

from ImoldWorkbench import __version__
from ImoldWorkbench.app import atomic_write
from ImoldWorkbench.app.print_geometry import LAYER_NAMES

FILE_FUNCTION = {
    "conductor": "Copper,L1,Top",
    "dielectric": "Other,Dielectric",
    "bridges": "Other,Conductor-bridges",
    "conductive_adhesive": "Paste,Top",
    "structural_adhesive": "Glue,Top",
    "outline": "Profile,NP",
    "fiducials": "Legend,Top",
}
APER_FUNCTION = {
    "conductor": "Conductor",
    "dielectric": "Material",
    "bridges": "Conductor",
    "conductive_adhesive": "Material",
    "structural_adhesive": "Material",
    "outline": "Profile",
    "fiducials": "Other,Fiducial",
}
PROFILE_APERTURE = 0.1          # mm: the outline's draw width
DECIMALS = 6


def _integer_digits(layer_polygons):
    """3, or more when a coordinate's magnitude reaches 1000 mm (at most 6)."""
    biggest = 0.0
    for exterior, _holes in layer_polygons:
        if len(exterior):
            biggest = max(biggest, float(abs(exterior).max()))
    digits = max(3, len(str(int(math.floor(biggest)))) if biggest >= 1.0 else 3)
    if digits > 6:
        raise ValueError("a coordinate of %.3f mm does not fit the Gerber format (at most "
                         "999999 mm)" % biggest)
    return digits


def _coord(value):
    n = int(round(float(value) * 10 ** DECIMALS))
    return str(n)


def _xy(point):
    return "X%sY%s" % (_coord(point[0]), _coord(point[1]))


def _ring_ops(ring, out):
    """Move to the ring's first vertex, draw through the rest and back to the first."""
    out.append(_xy(ring[0]) + "D02*")
    for p in ring[1:]:
        out.append(_xy(p) + "D01*")
    out.append(_xy(ring[0]) + "D01*")


def gerber_text(layers, name, creation_date=None):
    """The Gerber X2 file of one layer of a PrintLayers, as text."""
    if name not in FILE_FUNCTION:
        raise ValueError("unknown print layer %r (known: %s)" % (name, ", ".join(LAYER_NAMES)))
    polys = layers[name]
    digits = _integer_digits(polys)
    out = ["G04 iMold print layer %s, sheet coordinates (mm), seen from above*" % name,
           "%%TF.GenerationSoftware,iMold,ImoldWorkbench,%s*%%" % __version__]
    if creation_date:
        out.append("%%TF.CreationDate,%s*%%" % creation_date)
    out += ["%%TF.FileFunction,%s*%%" % FILE_FUNCTION[name],
            "%TF.FilePolarity,Positive*%",
            "%TF.Part,Single*%",
            "%%FSLAX%d%dY%d%d*%%" % (digits, DECIMALS, digits, DECIMALS),
            "%MOMM*%",
            "%LPD*%",
            "G01*"]
    if name == "outline":
        out += ["%%TA.AperFunction,%s*%%" % APER_FUNCTION[name],
                "%%ADD10C,%.6f*%%" % PROFILE_APERTURE,
                "%TD*%",
                "D10*"]
        for exterior, holes in polys:
            for ring in [exterior] + list(holes):
                _ring_ops(ring, out)
    elif polys:
        out.append("%%TA.AperFunction,%s*%%" % APER_FUNCTION[name])
        dark = True
        for exterior, holes in polys:
            if not dark:
                out.append("%LPD*%")
                dark = True
            out.append("G36*")
            _ring_ops(exterior, out)
            out.append("G37*")
            for hole in holes:
                if dark:
                    out.append("%LPC*%")
                    dark = False
                out.append("G36*")
                _ring_ops(hole, out)
                out.append("G37*")
        if not dark:
            out.append("%LPD*%")
        out.append("%TD*%")
    out.append("M02*")
    return "\n".join(out) + "\n"


def gerber_files(layers, stem, include_empty=False, creation_date=None):
    """{file name: text}: ``<stem>-<layer>.gbr`` for every layer that holds something (all of
    them with include_empty; the outline is always there)."""
    files = {}
    for name in LAYER_NAMES:
        if layers[name] or include_empty or name == "outline":
            files["%s-%s.gbr" % (stem, name)] = gerber_text(layers, name, creation_date)
    return files


def stage_gerbers(out, layers, folder, stem, include_empty=False, creation_date=None):
    """Stage every layer's Gerber file in folder in an atomic_write.StagedOutputs; returns the
    paths (written when out commits)."""
    paths = []
    for fname, text in gerber_files(layers, stem, include_empty, creation_date).items():
        paths.append(out.stage_text(os.path.join(folder, fname), text))
    return paths


def write_gerbers(layers, folder, stem, include_empty=False, creation_date=None):
    """Write the Gerber files, all or none; returns their paths."""
    with atomic_write.StagedOutputs() as out:
        paths = stage_gerbers(out, layers, folder, stem, include_empty, creation_date)
        out.commit()
    return paths
