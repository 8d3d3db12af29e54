"""Calibration kit: parametric calibration molds and the matching printed grid pattern.

Molds (mm, mold frame): a square base plate (base face on z = 0, centred on the origin, sides
drafted inward) carrying a pyramid frustum or a hemisphere in its centre, and registration bumps
(spherical caps) at three of the plate's top corners; the empty fourth corner fixes the
orientation, so the bumps' apexes identify the mold frame in a scan (Kabsch alignment).
Defaults suit a 12 x 12 inch (304.8 mm) sheet: a 200 mm plate leaves ~52 mm for the clamp.

Geometry is built with cadquery when it is importable (the venv) and with FreeCAD's Part module
otherwise (inside FreeCAD's own interpreter); both builders follow the same parameters and the
tests compare them. STEP export is atomic.

Print pattern: a square grid of nodes (default pitch 1 mm) in sheet coordinates, that is the
forming map's uv frame in clamped mode (frame_basis of the draw direction, frame centred on the
mold's footprint: for the kit molds the origin). Node ids are "x{i}y{j}" with integer grid
indices from the centre (x = cx + i*pitch, y = cy + j*pitch). Every ``fiducial_every``-th node in
both directions is a numbered fiducial (circle + label "i,j"). Written as DXF (ezdxf) and SVG,
1 unit = 1 mm, y up in the DXF; the SVG uses a y-flip so it prints the same way round.
"""

import math
import os

import numpy as np

from ImoldWorkbench.app.atomic_write import write_text, write_with
from ImoldWorkbench.app.interrupts import import_uninterrupted

MM_PER_INCH = 25.4
DEFAULT_SHEET = (12 * MM_PER_INCH, 12 * MM_PER_INCH)

COMMON_DEFAULTS = dict(plate=200.0, plate_thickness=6.0, plate_draft_deg=15.0,
                       registration=True, registration_radius=5.0, registration_height=2.5,
                       registration_inset=16.0)
KIND_DEFAULTS = {
    "pyramid": dict(base=100.0, top=40.0, height=30.0),
    "hemisphere": dict(radius=50.0),
}
KINDS = tuple(KIND_DEFAULTS)


class KitError(ValueError):
    """Impossible or unknown calibration-kit parameters; the message names them."""


def _require_folder(path):
    """The kit's outputs say a missing folder in its own error (KitError), before writing."""
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise KitError(f"output folder does not exist: {folder}")


def _write(path, writer, suffix=""):
    """writer(tmp) through the atomic writer, after checking the output folder (KitError)."""
    _require_folder(path)
    return write_with(path, writer, suffix=suffix)


def _write_text(path, text):
    _require_folder(path)
    return write_text(path, text)


# ---------------------------------------------------------------------------------- parameters

def mold_parameters(kind="pyramid", **sizes):
    """Validated parameter dict for a calibration mold (all lengths mm, angles degrees).

    kind "pyramid": base, top (square sides), height. kind "hemisphere": radius.
    Common: plate (square side), plate_thickness, plate_draft_deg, registration (bool),
    registration_radius / _height (bump cap), registration_inset (bump centre from the plate's
    top edge). Raises KitError naming an unknown or impossible size.
    """
    if kind not in KIND_DEFAULTS:
        raise KitError(f"unknown calibration mold kind {kind!r} (choose {', '.join(KINDS)})")
    p = dict(COMMON_DEFAULTS)
    p.update(KIND_DEFAULTS[kind])
    unknown = sorted(set(sizes) - set(p))
    if unknown:
        raise KitError(f"unknown size(s) for a {kind} mold: {', '.join(unknown)} (valid: "
                       f"{', '.join(sorted(p))})")
    p.update(sizes)
    for k, v in p.items():
        if k == "registration":
            p[k] = bool(v)
            continue
        try:
            if isinstance(v, (bool, np.bool_)):     # True is not a size
                raise ValueError
            p[k] = float(v)
        except (TypeError, ValueError):
            raise KitError(f"{k} must be a number, got {_given(v)}") from None
        if k == "plate_draft_deg":
            if not 0.0 <= p[k] < 60.0:    # (nan fails this too)
                raise KitError(f"plate_draft_deg must be a finite number within [0, 60) deg, "
                               f"got {_given(v)}")
        elif not (math.isfinite(p[k]) and p[k] > 0):
            raise KitError(f"{k} must be a finite number > 0 mm, got {_given(v)}")
    p["kind"] = kind
    top = plate_top_side(p)
    if top <= 0:
        raise KitError(f"plate {_given(p['plate'])} mm is too small for thickness "
                       f"{_given(p['plate_thickness'])} mm at {_given(p['plate_draft_deg'])} "
                       f"deg draft")
    fp = feature_side(p)
    if kind == "pyramid" and not p["top"] < p["base"]:
        raise KitError(f"pyramid top ({_given(p['top'])} mm) must be smaller than its base "
                       f"({_given(p['base'])} mm)")
    if fp >= top:
        raise KitError(f"the {kind} ({_given(fp)} mm across) does not fit on the plate's top "
                       f"face ({top:.4g} mm across)")
    if p["registration"]:
        r, h = p["registration_radius"], p["registration_height"]
        if h > r:
            raise KitError(f"registration_height ({_given(h)}) must not exceed "
                           f"registration_radius ({_given(r)}): the bump would be an undercut")
        c = 0.5 * top - p["registration_inset"]
        if c - r <= 0.5 * fp * 1.0001 or p["registration_inset"] < r:
            raise KitError(f"registration bumps (radius {_given(r)}, inset "
                           f"{_given(p['registration_inset'])}) do not fit between the {kind} "
                           f"and the plate edge")
        # the bump must clear the feature's footprint diagonal, not just its side
        if kind == "hemisphere" and math.hypot(c, c) - r <= p["radius"]:
            raise KitError("registration bumps overlap the hemisphere")
    return p


def _given(v):
    """A value as the user gave it: a string as typed, a number with all its digits (repr)."""
    if isinstance(v, str):
        return v
    if isinstance(v, (float, np.floating)):
        return repr(float(v))
    return repr(v)


def _size_text(size):
    """W x H (mm) of a sheet or plate; a CLI --sheet keeps the text as typed (.text)."""
    text = getattr(size, "text", None)
    if text:
        return text
    # rounded to 1e-9 mm: 12 inches read 304.8, not 304.79999999999995
    return " x ".join(_given(round(float(s), 9)) for s in size)


def plate_top_side(p):
    """Side of the plate's top face (mm) after the draft."""
    return p["plate"] - 2.0 * p["plate_thickness"] * math.tan(math.radians(p["plate_draft_deg"]))


def feature_side(p):
    return p["base"] if p["kind"] == "pyramid" else 2.0 * p["radius"]


def mold_height(p):
    return p["plate_thickness"] + (p["height"] if p["kind"] == "pyramid" else p["radius"])


def registration_centres(p):
    """(k,2) centres of the registration bumps in the mold's x, y (mm); corners (-,-), (+,-),
    (-,+): the (+,+) corner is left empty so the layout has no rotational symmetry."""
    if not p["registration"]:
        return np.zeros((0, 2))
    c = 0.5 * plate_top_side(p) - p["registration_inset"]
    return np.array([[-c, -c], [c, -c], [-c, c]])


def registration_points(p, sheet_thickness=0.0):
    """(k,3) apexes of the registration bumps (mm, mold frame); with ``sheet_thickness`` > 0 the
    apex of the formed sheet's outer surface (what a scan of the formed part sees)."""
    xy = registration_centres(p)
    z = p["plate_thickness"] + p["registration_height"] + float(sheet_thickness)
    return np.c_[xy, np.full(len(xy), z)]


def expected_volume(p):
    """Analytic solid volume (mm^3): drafted plate frustum + feature + bumps (checks builders)."""
    a, b, t = p["plate"], plate_top_side(p), p["plate_thickness"]
    v = t / 3.0 * (a * a + a * b + b * b)
    if p["kind"] == "pyramid":
        a, b, t = p["base"], p["top"], p["height"]
        v += t / 3.0 * (a * a + a * b + b * b)
    else:
        v += 2.0 / 3.0 * math.pi * p["radius"] ** 3
    if p["registration"]:
        r, h = p["registration_radius"], p["registration_height"]
        rs = (r * r + h * h) / (2 * h)
        v += len(registration_centres(p)) * math.pi * h * h * (3 * rs - h) / 3.0
    return v


def bounding_box(p):
    """(xmin, ymin, zmin, xmax, ymax, zmax) of the mold (mm)."""
    s = 0.5 * p["plate"]
    return (-s, -s, 0.0, s, s, mold_height(p))


# ---------------------------------------------------------------------------------- builders

def have_cadquery():
    try:
        import_uninterrupted("cadquery")      # (vtk must not be interrupted while it loads)
        return True
    except Exception:
        return False


def build_cadquery(p):
    """The mold as a cadquery Workplane holding one solid."""
    import cadquery as cq
    T = p["plate_thickness"]
    solid = cq.Workplane("XY").rect(p["plate"], p["plate"]).extrude(T, taper=p["plate_draft_deg"])
    if p["kind"] == "pyramid":
        feat = (cq.Workplane("XY").workplane(offset=T).rect(p["base"], p["base"])
                .workplane(offset=p["height"]).rect(p["top"], p["top"]).loft(ruled=True))
    else:
        R = p["radius"]
        feat = cq.Workplane("XY").sphere(R).translate((0, 0, T)).intersect(
            cq.Workplane("XY").box(3 * R, 3 * R, 2 * R, centered=(True, True, False))
            .translate((0, 0, T)))
    solid = solid.union(feat)
    r, h = p["registration_radius"], p["registration_height"]
    rs = (r * r + h * h) / (2 * h)
    for x, y in registration_centres(p):
        cap = cq.Workplane("XY").sphere(rs).translate((x, y, T + h - rs)).intersect(
            cq.Workplane("XY").box(3 * rs, 3 * rs, 3 * rs, centered=(True, True, False))
            .translate((x, y, T)))
        solid = solid.union(cap)
    return solid.clean()


def build_part(p):
    """The mold as a FreeCAD Part.Solid (FreeCAD's own OCCT; no cadquery needed)."""
    from ImoldWorkbench.app.freecad_env import ensure_freecad
    ensure_freecad()
    import FreeCAD
    import Part
    V = FreeCAD.Vector
    T = p["plate_thickness"]

    def square(side, z):
        s = 0.5 * side
        pts = [V(-s, -s, z), V(s, -s, z), V(s, s, z), V(-s, s, z), V(-s, -s, z)]
        return Part.makePolygon(pts)

    plate = Part.makeLoft([square(p["plate"], 0.0), square(plate_top_side(p), T)], True, True)
    if p["kind"] == "pyramid":
        feat = Part.makeLoft([square(p["base"], T), square(p["top"], T + p["height"])], True, True)
    else:
        R = p["radius"]
        feat = Part.makeSphere(R, V(0, 0, T)).common(
            Part.makeBox(3 * R, 3 * R, 2 * R, V(-1.5 * R, -1.5 * R, T)))
    tools = [feat]
    r, h = p["registration_radius"], p["registration_height"]
    rs = (r * r + h * h) / (2 * h)
    for x, y in registration_centres(p):
        tools.append(Part.makeSphere(rs, V(x, y, T + h - rs)).common(
            Part.makeBox(3 * rs, 3 * rs, 3 * rs, V(x - 1.5 * rs, y - 1.5 * rs, T))))
    shape = plate.fuse(tools).removeSplitter()
    if len(shape.Solids) != 1:
        raise KitError(f"the mold fused into {len(shape.Solids)} solids (expected 1)")
    return shape.Solids[0]


class CalibrationMold:
    """A calibration mold: parameters, geometry and the points that register it in a scan.

    ``params`` (dict, mm), ``kind``, ``registration_points`` (k,3), ``bounding_box``;
    ``shape()`` returns a FreeCAD Part.Solid, ``export_step(path)`` writes STEP atomically.
    """

    def __init__(self, kind="pyramid", **sizes):
        self.params = mold_parameters(kind, **sizes)
        self.kind = kind
        self._part = None

    @property
    def registration_points(self):
        return registration_points(self.params)

    @property
    def bounding_box(self):
        return bounding_box(self.params)

    @property
    def footprint(self):
        """(umin, umax, vmin, vmax) of the base face in sheet coordinates (draw direction +Z)."""
        s = 0.5 * self.params["plate"]
        return (-s, s, -s, s)

    def export_step(self, path):
        """Write the mold as STEP (atomic); cadquery if available, else FreeCAD. Returns path."""
        if have_cadquery():
            import cadquery as cq
            wp = build_cadquery(self.params)
            return _write(path, lambda tmp: cq.exporters.export(wp, tmp, "STEP"), ".step")
        shape = self.shape()
        return _write(path, lambda tmp: shape.exportStep(tmp), ".step")

    def shape(self):
        """FreeCAD Part.Solid of the mold (built once with FreeCAD's Part module)."""
        if self._part is None:
            self._part = build_part(self.params)
        return self._part.copy()

    def insert(self, doc, name=None):
        """Add the mold to a FreeCAD document as a fixed Part::Feature (one transaction); returns
        it. The parametric object (sizes as properties) is api_calibration.
        insert_calibration_mold, which the GUI and make_calibration_mold(doc=...) use.

        The object gets string properties CalibrationKind / CalibrationParameters (JSON) so the
        calibration can be re-derived from the document.
        """
        import json
        from ImoldWorkbench.app.doc_edit import all_or_nothing
        shape = self.shape()
        with all_or_nothing(doc, "Insert calibration mold"):
            obj = doc.addObject("Part::Feature", name or f"Calibration{self.kind.title()}")
            obj.Shape = shape
            obj.addProperty("App::PropertyString", "CalibrationKind", "Calibration",
                            "Calibration mold kind")
            obj.addProperty("App::PropertyString", "CalibrationParameters", "Calibration",
                            "Calibration mold parameters (JSON, mm)")
            obj.CalibrationKind = self.kind
            obj.CalibrationParameters = json.dumps(self.params, sort_keys=True)
        return obj


# ---------------------------------------------------------------------------------- pattern

class PrintPattern:
    """Grid nodes in sheet coordinates: ids (k,) "x{i}y{j}", xy (k,2) mm, ij (k,2) int indices;
    ``fiducial`` (k,) bool; ``extent`` (umin, umax, vmin, vmax) of the drawn grid lines."""

    def __init__(self, pitch=1.0, extent=None, centre=(0.0, 0.0), fiducial_every=10,
                 frame=None, footprint=None, sheet=DEFAULT_SHEET):
        pitch = float(pitch)
        if not (math.isfinite(pitch) and pitch > 0):
            raise KitError(f"pitch must be > 0 mm, got {pitch!r}")
        if int(fiducial_every) < 1:
            raise KitError(f"fiducial_every must be >= 1, got {fiducial_every!r}")
        cx, cy = (float(c) for c in centre)
        if frame is None and sheet is not None:
            w, h = (float(s) for s in sheet)
            frame = (cx - w / 2, cx + w / 2, cy - h / 2, cy + h / 2)
        if extent is None:
            if footprint is not None:
                # a skirt band of 10 pitches (at least 10 mm) beyond the mold's footprint
                pad = max(10 * pitch, 10.0)
                extent = (footprint[0] - pad, footprint[1] + pad,
                          footprint[2] - pad, footprint[3] + pad)
            elif frame is not None:
                extent = frame
            else:
                raise KitError("give an extent, a footprint, a frame or a sheet size")
        if frame is not None and footprint is not None and not (
                frame[0] < footprint[0] and frame[1] > footprint[1]
                and frame[2] < footprint[2] and frame[3] > footprint[3]):
            raise KitError(f"the clamp frame {tuple(float(f) for f in frame)} does not enclose "
                           f"the mold's footprint {tuple(float(f) for f in footprint)} (mm)")
        umin, umax, vmin, vmax = (float(e) for e in extent)
        if frame is not None:
            # keep every node strictly inside the clamp frame (one pitch clear of it)
            umin, umax = max(umin, frame[0] + pitch), min(umax, frame[1] - pitch)
            vmin, vmax = max(vmin, frame[2] + pitch), min(vmax, frame[3] - pitch)
        if not (umax > umin and vmax > vmin):
            raise KitError(f"the pattern extent {extent} is empty inside the frame {frame}")
        i = np.arange(math.ceil((umin - cx) / pitch - 1e-9), math.floor((umax - cx) / pitch
                                                                         + 1e-9) + 1)
        j = np.arange(math.ceil((vmin - cy) / pitch - 1e-9), math.floor((vmax - cy) / pitch
                                                                         + 1e-9) + 1)
        if len(i) * len(j) > 4_000_000:
            raise KitError(f"pattern of {len(i)} x {len(j)} nodes is too large")
        I, J = np.meshgrid(i, j, indexing="xy")
        self.ij = np.c_[I.ravel(), J.ravel()].astype(np.int64)
        self.xy = np.c_[cx + self.ij[:, 0] * pitch, cy + self.ij[:, 1] * pitch]
        self.ids = [f"x{a}y{b}" for a, b in self.ij]
        self.i_range, self.j_range = i, j
        self.pitch, self.centre, self.every = pitch, (cx, cy), int(fiducial_every)
        self.fiducial = (self.ij[:, 0] % self.every == 0) & (self.ij[:, 1] % self.every == 0)
        self.extent = (float(cx + i[0] * pitch), float(cx + i[-1] * pitch),
                       float(cy + j[0] * pitch), float(cy + j[-1] * pitch))
        self.frame = None if frame is None else tuple(float(f) for f in frame)
        self.footprint = None if footprint is None else tuple(float(f) for f in footprint)

    def __len__(self):
        return len(self.ids)

    def node_table(self):
        from ImoldWorkbench.Solver.calibration_nodes import NodeTable
        return NodeTable(self.ids, self.xy, "pattern")

    def write_csv(self, path):
        """before CSV: id,x,y (mm, sheet coordinates); atomic."""
        lines = ["id,x,y"] + [f"{n},{x:.6f},{y:.6f}" for n, (x, y) in zip(self.ids, self.xy)]
        return _write_text(path, "\n".join(lines) + "\n")

    def _label_height(self):
        return max(0.6 * self.pitch * min(self.every, 3) / 3.0, 0.5)

    def write_dxf(self, path):
        """DXF (R2010, mm): layers GRID (lines), FIDUCIALS (circles), LABELS (text "i,j"),
        CENTRE (cross), FRAME (clamp frame), FOOTPRINT (mold base outline). Atomic."""
        import ezdxf
        doc = ezdxf.new("R2010")
        doc.header["$INSUNITS"] = 4        # mm
        doc.header["$MEASUREMENT"] = 1
        for name, colour in (("GRID", 8), ("FIDUCIALS", 1), ("LABELS", 5), ("CENTRE", 3),
                             ("FRAME", 6), ("FOOTPRINT", 4)):
            doc.layers.add(name, color=colour)
        msp = doc.modelspace()
        umin, umax, vmin, vmax = self.extent
        cx, cy = self.centre
        for i in self.i_range:
            x = cx + i * self.pitch
            msp.add_line((x, vmin), (x, vmax), dxfattribs={"layer": "GRID"})
        for j in self.j_range:
            y = cy + j * self.pitch
            msp.add_line((umin, y), (umax, y), dxfattribs={"layer": "GRID"})
        r = 0.35 * self.pitch
        th = self._label_height()
        for (x, y), (i, j) in zip(self.xy[self.fiducial], self.ij[self.fiducial]):
            msp.add_circle((x, y), r, dxfattribs={"layer": "FIDUCIALS"})
            msp.add_text(f"{i},{j}", dxfattribs={"layer": "LABELS", "height": th,
                                                 "insert": (x + r, y + r)})
        s = 2.0 * self.pitch
        msp.add_line((cx - s, cy), (cx + s, cy), dxfattribs={"layer": "CENTRE"})
        msp.add_line((cx, cy - s), (cx, cy + s), dxfattribs={"layer": "CENTRE"})
        for layer, rect in (("FRAME", self.frame), ("FOOTPRINT", self.footprint)):
            if rect is not None:
                a, b, c, d = rect
                msp.add_lwpolyline([(a, c), (b, c), (b, d), (a, d)], close=True,
                                   dxfattribs={"layer": layer})
        return _write(path, lambda tmp: doc.saveas(tmp), ".dxf")

    def svg_text(self):
        """SVG (mm) of the same layers; sheet y up via a y-flip group (labels drawn upright)."""
        if self.frame is not None:
            a, b, c, d = self.frame
        else:
            a, b, c, d = self.extent
        w, h = b - a, d - c
        umin, umax, vmin, vmax = self.extent
        cx, cy = self.centre
        out = [f'<?xml version="1.0" encoding="UTF-8"?>',
               f'<svg xmlns="http://www.w3.org/2000/svg" width="{w:.4f}mm" height="{h:.4f}mm" '
               f'viewBox="{a:.4f} {-d:.4f} {w:.4f} {h:.4f}">',
               f'<desc>iMold calibration grid: pitch {self.pitch:g} mm, {len(self)} nodes, '
               f'sheet coordinates (mm), y up; node (x, y) is drawn at SVG (x, -y)</desc>',
               '<g id="sheet" transform="scale(1,-1)">',
               f'<g id="GRID" stroke="#000" stroke-width="{0.05 * self.pitch:.4f}">']
        for i in self.i_range:
            x = cx + i * self.pitch
            out.append(f'<line x1="{x:.6f}" y1="{vmin:.6f}" x2="{x:.6f}" y2="{vmax:.6f}"/>')
        for j in self.j_range:
            y = cy + j * self.pitch
            out.append(f'<line x1="{umin:.6f}" y1="{y:.6f}" x2="{umax:.6f}" y2="{y:.6f}"/>')
        out.append("</g>")
        r = 0.35 * self.pitch
        out.append(f'<g id="FIDUCIALS" fill="none" stroke="#c00" '
                   f'stroke-width="{0.05 * self.pitch:.4f}">')
        for x, y in self.xy[self.fiducial]:
            out.append(f'<circle cx="{x:.6f}" cy="{y:.6f}" r="{r:.4f}"/>')
        out.append("</g>")
        for name, rect, colour in (("FRAME", self.frame, "#c0c"),
                                   ("FOOTPRINT", self.footprint, "#0aa")):
            if rect is not None:
                a2, b2, c2, d2 = rect
                out.append(f'<rect id="{name}" x="{a2:.4f}" y="{c2:.4f}" width="{b2 - a2:.4f}" '
                           f'height="{d2 - c2:.4f}" fill="none" stroke="{colour}" '
                           f'stroke-width="0.3"/>')
        s = 2.0 * self.pitch
        out.append(f'<path id="CENTRE" d="M{cx - s} {cy} H{cx + s} M{cx} {cy - s} V{cy + s}" '
                   f'stroke="#0a0" stroke-width="{0.1 * self.pitch:.4f}"/>')
        out.append("</g>")
        th = self._label_height()
        out.append(f'<g id="LABELS" font-family="sans-serif" font-size="{th:.4f}" fill="#00c">')
        for (x, y), (i, j) in zip(self.xy[self.fiducial], self.ij[self.fiducial]):
            out.append(f'<text x="{x + r:.4f}" y="{-(y + r):.4f}">{i},{j}</text>')
        out.append("</g></svg>")
        return "\n".join(out) + "\n"

    def write_svg(self, path):
        return _write_text(path, self.svg_text())


def pattern_for_mold(mold=None, pitch=1.0, sheet=DEFAULT_SHEET, margin=None, fiducial_every=10,
                     extent=None):
    """The print pattern for a CalibrationMold (or a footprint tuple), in the clamped map frame.

    The clamp frame is ``sheet`` (W, H) mm centred on the footprint, or footprint + ``margin``.
    The grid covers the footprint plus a 10 mm skirt band unless ``extent`` is given.
    """
    fp = mold.footprint if isinstance(mold, CalibrationMold) else mold
    if fp is None:
        raise KitError("pattern_for_mold needs a CalibrationMold or a footprint")
    cx, cy = 0.5 * (fp[0] + fp[1]), 0.5 * (fp[2] + fp[3])
    what = "plate" if isinstance(mold, CalibrationMold) else "footprint"
    size = (fp[1] - fp[0], fp[3] - fp[2])
    if margin is not None:
        m = float(margin) if not isinstance(margin, (bool, np.bool_)) else math.nan
        if not (math.isfinite(m) and m > 0):
            raise KitError(f"margin must be a finite number > 0 mm, got {_given(margin)}")
        frame = (fp[0] - m, fp[1] + m, fp[2] - m, fp[3] + m)
        sheet = None
    else:
        w, h = (float(s) for s in sheet)
        if not (math.isfinite(w) and math.isfinite(h) and w > 0 and h > 0):
            raise KitError(f"sheet sizes must be finite numbers > 0 mm, got {_size_text(sheet)}")
        if not (w > size[0] and h > size[1]):
            # the clamp frame must lie outside the mold: a smaller sheet cannot be formed on it
            raise KitError(f"sheet {_size_text(sheet)} mm is not larger than the mold's {what} "
                           f"{_size_text(size)} mm: the clamp frame must enclose the mold")
        frame = (cx - w / 2, cx + w / 2, cy - h / 2, cy + h / 2)
    return PrintPattern(pitch=pitch, extent=extent, centre=(cx, cy),
                        fiducial_every=fiducial_every, frame=frame, footprint=fp, sheet=None)
