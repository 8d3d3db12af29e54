"""The PDF proof sheet of the print layers (reportlab: 3.6 in FreeCAD's interpreter, 5.x in the
venv; only the API common to both).

One page: every layer in registration in its own colour (LAYER_STYLE; areas translucent so
overlaps show, the outline as a line, each fiducial with its clear zone dashed), a scale bar
(0-50 mm in 10 mm steps), a 100 mm check line to measure on the print, and a title block: part,
material and alpha, date, sheet size, scale, the coordinate frame, and the layer list with
colours, polygon counts and areas; drawing, bars and title block are stacked from the top of
the page, centred.

Page size (``proof_layout``): the smallest ISO A size (A4 to A0, either orientation) that holds
the drawing 1:1 with its margins, scale bar and title block; a larger sheet is drawn scaled to
fit A0 with the scale (1:k, k from 1.25, 1.5, 2, 2.5, 3, 4, 5, 10, ...) printed large beside the
scale bar and the check line labelled with its drawn length. ``paper="fit"`` makes a page of
exactly the size needed (1:1 up to PDF's 5080 mm limit); a name ("A3") forces that size. The PDF
is reproducible (reportlab's invariant mode: no time stamp or random id inside, the date printed
is the one given) and written atomically (app.atomic_write).
"""

import datetime
import io

import numpy as np

from ImoldWorkbench.app import atomic_write
from ImoldWorkbench.app.print_geometry import LAYER_NAMES, LAYER_STYLE, FIDUCIAL_CLEAR_DIAMETER

MM = 72.0 / 25.4                     # points per mm
ISO_A = [("A4", 210.0, 297.0), ("A3", 297.0, 420.0), ("A2", 420.0, 594.0),
         ("A1", 594.0, 841.0), ("A0", 841.0, 1189.0)]
PDF_MAX_MM = 5080.0                  # 200 in: the largest page PDF readers accept
MARGIN = 12.0                        # mm around everything
TITLE_H = 52.0                       # mm: the title block's height
BAR_H = 22.0                         # mm: band for the scale bar and the check line
MIN_W = 186.0                        # mm: the title block's and the 100 mm line's width
NICE_SCALES = (1.25, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0)


def _reportlab():
    try:
        from reportlab.pdfgen import canvas
    except ImportError as exc:
        raise ImportError("the PDF proof needs reportlab (pip install reportlab; in FreeCAD's "
                          "interpreter: apt-get install python3-reportlab): %s" % exc)
    return canvas


def _nice_scale(k):
    """The smallest 'nice' reduction >= k (1.25 ... 5, then times 10)."""
    decade = 1.0
    while True:
        for s in NICE_SCALES:
            if s * decade >= k - 1e-9:
                return s * decade
        decade *= 10.0


def proof_layout(layers, paper="auto"):
    """{"paper": name, "page_mm": (w, h), "scale": drawn mm per sheet mm (1 = 1:1), "reduction":
    k of 1:k, "origin_mm": page position of the sheet's (xmin, ymin), "bounds": sheet bounds}."""
    b = layers.bounds()
    if b is None:
        raise ValueError("nothing to draw: the print layers have no outline")
    w, h = b[2] - b[0], b[3] - b[1]

    def need(scale):
        return (max(w * scale, MIN_W) + 2 * MARGIN,
                h * scale + BAR_H + TITLE_H + 2 * MARGIN)

    nw, nh = need(1.0)
    if paper == "fit":
        reduction = 1.0
        if nw > PDF_MAX_MM or nh > PDF_MAX_MM:
            reduction = _nice_scale(max(w / (PDF_MAX_MM - 2 * MARGIN),
                                        h / (PDF_MAX_MM - BAR_H - TITLE_H - 2 * MARGIN)))
        name, page = "custom", need(1.0 / reduction)
    else:
        sizes = []
        for pname, a, c in ISO_A:          # the orientation of the drawing's shape first
            pair = [(pname, (a, c)), (pname, (c, a))]
            sizes += pair[::-1] if nw > nh else pair
        if paper != "auto":
            sizes = [s for s in sizes if s[0].lower() == str(paper).lower()]
            if not sizes:
                raise ValueError("unknown paper %r (auto, fit, A4, A3, A2, A1, A0)" % (paper,))
        fits = [s for s in sizes if nw <= s[1][0] + 1e-9 and nh <= s[1][1] + 1e-9]
        if fits:
            (name, page), reduction = fits[0], 1.0
        else:
            best = None
            for pname, (pw, ph) in sizes:
                avail_w = pw - 2 * MARGIN
                avail_h = ph - BAR_H - TITLE_H - 2 * MARGIN
                if avail_w < MIN_W or avail_h <= 0:
                    continue
                k = _nice_scale(max(w / avail_w, h / avail_h))
                if best is None or k < best[0]:
                    best = (k, pname, (pw, ph))
            if best is None:
                raise ValueError("the paper %r is too small for a proof sheet" % (paper,))
            reduction, name, page = best
    scale = 1.0 / reduction
    used_w = max(w * scale, MIN_W)
    ox = (page[0] - used_w) / 2.0 + (used_w - w * scale) / 2.0
    oy = page[1] - MARGIN - h * scale
    return {"paper": name, "page_mm": (float(page[0]), float(page[1])), "scale": scale,
            "reduction": reduction, "origin_mm": (ox, oy), "bounds": b}


def _fmt_scale(reduction):
    return "1:1" if reduction == 1.0 else "1:%g" % reduction


def pdf_bytes(layers, part="", material="", alpha=None, date=None, paper="auto"):
    """The proof sheet of a PrintLayers as PDF bytes; date: a datetime.date or text (default
    today)."""
    canvas = _reportlab()
    lay = proof_layout(layers, paper)
    pw, ph = lay["page_mm"]
    s, (ox, oy), b = lay["scale"], lay["origin_mm"], lay["bounds"]
    date = date or datetime.date.today()
    date_text = date.isoformat() if hasattr(date, "isoformat") else str(date)
    buf = io.BytesIO()
    c = canvas.Canvas(buf, pagesize=(pw * MM, ph * MM), invariant=1)
    c.setTitle("iMold proof sheet %s" % part)
    c.setAuthor("iMold")
    c.setSubject("print layers in registration, sheet coordinates (mm)")

    def page(x, y):          # sheet mm -> page points
        return ((ox + (x - b[0]) * s) * MM, (oy + (y - b[1]) * s) * MM)

    for name in LAYER_NAMES:
        r, g, bl = LAYER_STYLE[name]["rgb"]
        outline = name == "outline"
        if outline:
            c.setStrokeColorRGB(r, g, bl)
            c.setLineWidth(0.3 * MM)
        else:
            c.setFillColorRGB(r, g, bl)
            c.setFillAlpha(0.65 if name != "fiducials" else 1.0)
        for exterior, holes in layers[name]:
            p = c.beginPath()
            for ring in [exterior] + list(holes):
                x0, y0 = page(*ring[0])
                p.moveTo(x0, y0)
                for x, y in ring[1:]:
                    p.lineTo(*page(x, y))
                p.close()
            if outline:
                c.drawPath(p, stroke=1, fill=0)
            else:
                c.drawPath(p, stroke=0, fill=1, fillMode=0)      # 0: even-odd
    c.setFillAlpha(1.0)
    r, g, bl = LAYER_STYLE["fiducials"]["rgb"]
    c.setStrokeColorRGB(r, g, bl)
    c.setLineWidth(0.15 * MM)
    c.setDash(1.0 * MM, 0.7 * MM)
    for x, y in layers.fiducials:
        px, py = page(x, y)
        c.circle(px, py, 0.5 * FIDUCIAL_CLEAR_DIAMETER * s * MM, stroke=1, fill=0)
    c.setDash()

    # scale bar and 100 mm check line (sheet millimetres drawn at the page's scale)
    c.setStrokeColorRGB(0, 0, 0)
    c.setFillColorRGB(0, 0, 0)
    c.setLineWidth(0.25 * MM)
    left = (pw - max((b[2] - b[0]) * s, MIN_W)) / 2.0
    bar_y = oy - 9.0
    for i in range(5):
        x = left + i * 10.0 * s
        c.setFillColorRGB(*((0, 0, 0) if i % 2 == 0 else (1, 1, 1)))
        c.rect(x * MM, bar_y * MM, 10.0 * s * MM, 2.0 * MM, stroke=1, fill=1)
    c.setFillColorRGB(0, 0, 0)
    c.setFont("Helvetica", 7)
    for i in range(6):
        c.drawCentredString((left + i * 10.0 * s) * MM, (bar_y + 3.0) * MM, "%d" % (10 * i))
    c.drawString((left + 50.0 * s + 3.0) * MM, (bar_y + 0.4) * MM, "mm (sheet)")
    c.setFont("Helvetica-Bold", 12 if lay["reduction"] != 1.0 else 9)
    c.drawString((left + 50.0 * s + 24.0) * MM, (bar_y + 0.2) * MM,
                 "SCALE %s%s" % (_fmt_scale(lay["reduction"]),
                                 "" if lay["reduction"] == 1.0 else " - NOT 1:1"))
    line_y = bar_y - 7.0
    c.line(left * MM, line_y * MM, (left + 100.0 * s) * MM, line_y * MM)
    for x in (left, left + 100.0 * s):
        c.line(x * MM, (line_y - 1.5) * MM, x * MM, (line_y + 1.5) * MM)
    c.setFont("Helvetica", 7)
    label = ("100 mm check line: measure 100.0 mm on the print" if lay["reduction"] == 1.0 else
             "100 mm of sheet, drawn %.1f mm at %s" % (100.0 * s, _fmt_scale(lay["reduction"])))
    c.drawString((left + 100.0 * s + 3.0) * MM, (line_y - 1.0) * MM, label)

    # title block
    tb_w = max((b[2] - b[0]) * s, MIN_W)          # under the drawing, as wide as it
    tx, ty = left, oy - BAR_H - TITLE_H
    c.setLineWidth(0.35 * MM)
    c.rect(tx * MM, ty * MM, tb_w * MM, TITLE_H * MM, stroke=1, fill=0)
    split = tx + min(96.0, tb_w / 2.0)
    c.line(split * MM, ty * MM, split * MM, (ty + TITLE_H) * MM)
    sheet_w, sheet_h = (float(np.ptp(layers.outline[:, 0])), float(np.ptp(layers.outline[:, 1])))
    rows = [("Part", part or "-"),
            ("Material", (material or "-") + ("" if alpha is None else
                                              ", alpha %.3g" % float(alpha))),
            ("Date", date_text),
            ("Sheet", "%.1f x %.1f mm" % (sheet_w, sheet_h)),
            ("Scale", _fmt_scale(lay["reduction"]) + " on %s" % lay["paper"]),
            ("Frame", "sheet coordinates (forming map uv), mm,"),
            ("", "y up, seen from the printed side")]
    c.setFont("Helvetica-Bold", 11)
    c.drawString((tx + 3) * MM, (ty + TITLE_H - 7) * MM, "iMold proof sheet")
    for i, (k, v) in enumerate(rows):
        yy = ty + TITLE_H - 14 - 5.2 * i
        c.setFont("Helvetica-Bold", 8)
        c.drawString((tx + 3) * MM, yy * MM, k)
        c.setFont("Helvetica", 8)
        c.drawString((tx + 20) * MM, yy * MM, str(v)[:60])
    c.setFont("Helvetica-Bold", 8)
    c.drawString((split + 3) * MM, (ty + TITLE_H - 7) * MM, "Layers (print order)")
    for i, name in enumerate(LAYER_NAMES):
        yy = ty + TITLE_H - 14 - 5.6 * i
        c.setFillColorRGB(*LAYER_STYLE[name]["rgb"])
        c.rect((split + 3) * MM, (yy - 0.5) * MM, 4 * MM, 3 * MM, stroke=0, fill=1)
        c.setFillColorRGB(0, 0, 0)
        c.setFont("Helvetica", 8)
        polys = layers[name]
        c.drawString((split + 9) * MM, yy * MM, "%s: %d polygon%s, %.2f mm2"
                     % (LAYER_STYLE[name]["title"], len(polys), "" if len(polys) == 1 else "s",
                        layers.area(name)))
    c.showPage()
    c.save()
    return buf.getvalue()


def stage_pdf(out, layers, path, **kw):
    """Stage the proof sheet in an atomic_write.StagedOutputs."""
    return out.stage_bytes(path, pdf_bytes(layers, **kw))


def write_pdf(layers, path, **kw):
    """Write the proof sheet atomically; returns path."""
    return atomic_write.write_bytes(path, pdf_bytes(layers, **kw))
