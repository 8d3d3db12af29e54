"""Drawing on the demo's PNGs and rendering the 3D view (runs INSIDE the FreeCAD GUI; shared by
gui_demo.py and panel_demo.py): colour bars, titles, labels that do not overlap, circles around
hot spots, the projection of a 3D point into a W x H image, ViewFit renders."""

import FreeCADGui
from pivy import coin  # noqa: F401  (FreeCAD 1.0 hands Coin nodes to Python only once pivy.coin is loaded)
from PySide import QtCore, QtGui

import fcgui_inside

W, H = 1200, 900

AREAL_STOPS = ((0.0, (0, 0, 255)), (0.25, (0, 255, 255)), (0.5, (0, 255, 0)),
               (0.75, (255, 255, 0)), (1.0, (255, 0, 0)))         # fcmesh.colormap
STRAIN_STOPS = ((0.0, (0, 204, 0)), (0.5, (255, 255, 0)), (1.0, (255, 0, 0)))  # trace.strain_colors
PASS_RGB, FAIL_RGB = (0, 150, 0), (220, 0, 0)


def _font(p, size, bold=False):
    f = p.font()
    f.setPointSize(size)
    f.setBold(bold)
    p.setFont(f)


def _colour_bar(p, x0, y0, stops, top_text, bottom_text, mid_text=None, bw=30, bh=300):
    p.fillRect(x0 - 8, y0 - 8, 175, bh + 80, QtGui.QColor(255, 255, 255, 200))
    grad = QtGui.QLinearGradient(0, y0 + bh, 0, y0)
    for t, (r, g, b) in stops:
        grad.setColorAt(t, QtGui.QColor(r, g, b))
    p.fillRect(x0, y0, bw, bh, QtGui.QBrush(grad))
    p.setPen(QtGui.QColor(0, 0, 0))
    p.drawRect(x0, y0, bw, bh)
    _font(p, 13)
    p.drawText(x0 + bw + 8, y0 + 12, top_text)
    p.drawText(x0 + bw + 8, y0 + bh, bottom_text)
    if mid_text:
        p.drawText(x0 + bw + 8, y0 + bh // 2 + 6, mid_text)


def _title(p, lines):
    _font(p, 16, True)
    p.setPen(QtGui.QColor(0, 0, 0))
    p.drawText(40, 32, lines[0])
    _font(p, 12)
    for i, line in enumerate(lines[1:]):
        p.drawText(40, 54 + 18 * i, line)


def _trace_list(p, rows, limit, y0=H - 30 - 22 * 4):
    """One line per trace, coloured by status, bottom left."""
    _font(p, 13, True)
    for i, r in enumerate(rows):
        p.setPen(QtGui.QColor(*(PASS_RGB if r["status"] == "PASS" else FAIL_RGB)))
        p.drawText(40, y0 + 22 * i, "%s  %s: max local strain %.1f %% (limit %.0f %%), R %.2f -> %.2f ohm"
                   % (r["status"], r["label"], 100 * r["max_local_strain"], 100 * limit,
                      r["resistance2d_ohm"], r["resistance3d_ohm"]))


def _mark(p, xy, text, rgb=FAIL_RGB, radius=22):
    """Circle around a projected point with a label below right of it."""
    x, y = xy
    pen = QtGui.QPen(QtGui.QColor(*rgb))
    pen.setWidth(4)
    p.setPen(pen)
    p.setBrush(QtCore.Qt.NoBrush)
    p.drawEllipse(QtCore.QPointF(x, y), radius, radius)
    _font(p, 13, True)
    p.drawText(int(x + radius + 4), int(y - radius), text)


_PLACED = {}   # id(painter) -> label rectangles already drawn on that image


def _label(p, xy, text, rgb):
    """A label on a white box up-right of a projected point, moved down past earlier labels."""
    x, y = xy
    _font(p, 12, True)
    metrics = QtGui.QFontMetrics(p.font())
    w, h = metrics.width(text) + 8, metrics.height() + 2
    rect = QtCore.QRect(int(x) + 8, int(y) - h - 4, w, h)
    placed = _PLACED.setdefault(id(p), [])
    while any(rect.intersects(r) for r in placed):
        rect.translate(0, h + 2)
    placed.append(QtCore.QRect(rect))
    p.fillRect(rect, QtGui.QColor(255, 255, 255, 210))
    p.setPen(QtGui.QColor(*rgb))
    p.drawText(rect.x() + 4, rect.y() + h - 6, text)


class Projector:
    """World point (mm) -> pixel of a W x H saveImage, from the current camera."""

    def __init__(self, view):
        self.cam = view.getCameraNode()

    def __call__(self, point):
        from pivy import coin
        vv = self.cam.getViewVolume(float(W) / H)
        out = vv.projectToScreen(coin.SbVec3f(float(point[0]), float(point[1]), float(point[2])))
        x, y = out.getValue()[:2]
        return (x * W, (1.0 - y) * H)


def paint(png, painter_fn):
    img = QtGui.QImage(png)
    p = QtGui.QPainter(img)
    p.setRenderHint(QtGui.QPainter.Antialiasing)
    try:
        painter_fn(p)
    finally:
        _PLACED.pop(id(p), None)
        p.end()
    img.save(png)


# ---------------------------------------------------------------- rendering
def show_only(objs, visible):
    for o in objs:
        o.ViewObject.Visibility = o.Name in visible


def render(view, path, orient=None, fit=True, zoom_out=1.25):
    if orient:
        getattr(view, orient)()
    if fit:
        FreeCADGui.SendMsgToActiveView("ViewFit")
        # ViewFit fills the image; leave room so the model stays clear of the legend's backdrop
        cam = view.getCameraNode()
        if hasattr(cam, "height"):
            cam.height.setValue(cam.height.getValue() * zoom_out)
    fcgui_inside.pump(0.5)
    _drop_view_color_bar(view)
    view.saveImage(path, W, H, "White")
    return path


def _drop_view_color_bar(view):
    """The demo's pictures carry their own annotated colour bars: leave the workbench's
    on-screen bar (gui/color_bar.py) out of the saved image."""
    from ImoldWorkbench.gui.color_bar import ColorBarNode
    node = ColorBarNode.of_view(view, create=False)
    if node is not None:
        node.remove_from(view)


def fit_to(view, objs):
    """Fit the view to some objects (ViewSelection), then clear the selection highlight."""
    FreeCADGui.Selection.clearSelection()
    for o in objs:
        FreeCADGui.Selection.addSelection(o)
    FreeCADGui.SendMsgToActiveView("ViewSelection")
    FreeCADGui.Selection.clearSelection()
    fcgui_inside.pump(0.3)
