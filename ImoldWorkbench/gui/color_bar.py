"""A colour bar fixed on the screen of a 3D view, like FEM's result colour bar (Coin, pivy).

One node per 3D view (ColorBarNode.of_view), holding a column of bars at the view's left edge
(the right one has FreeCAD's navigation cube and axis cross);
each bar is a spec (dict): title, unit, colors (k,3) bottom -> top, ticks [(t in [0, 1], text)].
The node has its own orthographic camera mapping one unit to one pixel (set at each render from
the viewport, so it follows resizes and saveImage sizes), is drawn over the scene
(SoAnnotation), cannot be picked and is left out of the scene's bounding box (Fit all ignores it).
"""

from pivy import coin

NODE_NAME = "iMoldColorBar"
BAR_W, MARGIN_L, MARGIN_T, TITLE_H, GAP, MAX_H = 18, 14, 36, 38, 28, 240
TEXT_RGB = (0.0, 0.0, 0.0)
FONT_SIZE = 13


def _skip_bbox_group():
    """FreeCAD's SoSkipBoundingGroup (excluded from bounding boxes), else a plain separator."""
    t = coin.SoType.fromName("SoSkipBoundingGroup")
    if not t.isBad():
        g = t.createInstance()
        try:
            g.set("mode EXCLUDE_BBOX")
            return g
        except Exception:
            pass
    return coin.SoSeparator()


def bar_layout(n_bars, view_h):
    """Bar height (px) and the top y of each bar, measured down from the view's top edge."""
    if n_bars <= 0:
        return 0, []
    h = min(MAX_H, max(40, (view_h - 2 * MARGIN_T) // n_bars - TITLE_H - GAP))
    tops = [MARGIN_T + TITLE_H + k * (h + TITLE_H + GAP) for k in range(n_bars)]
    return int(h), tops


class ColorBarNode:
    """The colour bars of one 3D view (see the module docstring)."""

    def __init__(self):
        self.root = _skip_bbox_group()
        self.root.setName(NODE_NAME)
        ann = coin.SoAnnotation()
        sep = coin.SoSeparator()
        self._callback = coin.SoCallback()
        self._callback.setCallback(self._on_render)
        self.camera = coin.SoOrthographicCamera()
        self.camera.viewportMapping.setValue(coin.SoCamera.LEAVE_ALONE)
        self.camera.nearDistance.setValue(1.0)
        self.camera.farDistance.setValue(20.0)
        pick = coin.SoPickStyle()
        pick.style.setValue(coin.SoPickStyle.UNPICKABLE)
        light = coin.SoLightModel()
        light.model.setValue(coin.SoLightModel.BASE_COLOR)
        self.anchor = coin.SoTranslation()        # the view's top-left corner
        self.content = coin.SoSeparator()
        for node in (self._callback, self.camera, pick, light, self.anchor, self.content):
            sep.addChild(node)
        ann.addChild(sep)
        self.root.addChild(ann)
        self.size = None
        self.specs = []
        self.texts = []          # every label drawn, for tests: (text, x, y) px from top-left

    # ------------------------------------------------------------------ in a view
    @classmethod
    def of_view(cls, view, create=True):
        """The node in view's scene graph (added once; None if absent and not create)."""
        sg = view.getSceneGraph()
        for k in range(sg.getNumChildren()):
            child = sg.getChild(k)
            if child.getName() == NODE_NAME:
                return _NODES.get(_key(child))
        if not create:
            return None
        node = cls()
        sg.addChild(node.root)
        _NODES[_key(node.root)] = node
        return node

    def remove_from(self, view):
        sg = view.getSceneGraph()
        i = sg.findChild(self.root)
        if i >= 0:
            sg.removeChild(i)
        _NODES.pop(_key(self.root), None)

    # ------------------------------------------------------------------ render
    def _on_render(self, _data, action):
        if not action.isOfType(coin.SoGLRenderAction.getClassTypeId()):
            return
        vp = coin.cast(action, "SoGLRenderAction").getViewportRegion()
        w, h = vp.getViewportSizePixels().getValue()
        if (w, h) != self.size and w > 0 and h > 0:
            self.size = (w, h)
            # one unit = one pixel, origin at the bottom-left corner
            self.camera.position.setValue(w / 2.0, h / 2.0, 10.0)
            self.camera.height.setValue(float(h))
            self.camera.aspectRatio.setValue(float(w) / float(h))
            self.anchor.translation.setValue(0.0, float(h), 0.0)
            self._build()

    # ------------------------------------------------------------------ content
    def set_bars(self, specs):
        """Show these bars (a list of spec dicts, top to bottom); [] hides them all."""
        specs = list(specs)
        if _same(specs, self.specs):
            return
        self.specs = specs
        self._build()

    def _build(self):
        self.content.removeAllChildren()
        self.texts = []
        h_view = self.size[1] if self.size else 600
        bar_h, tops = bar_layout(len(self.specs), h_view)
        for spec, top in zip(self.specs, tops):
            self.content.addChild(self._bar(spec, top, bar_h))

    def _bar(self, spec, top, bar_h):
        x0 = MARGIN_L
        x1 = x0 + BAR_W
        y1 = -top
        y0 = y1 - bar_h
        sep = coin.SoSeparator()
        cols = [tuple(float(c) for c in rgb[:3]) for rgb in spec["colors"]]
        k = max(len(cols), 1)
        coords = coin.SoCoordinate3()
        pts = []
        for i in range(k + 1):
            y = y0 + bar_h * i / k
            pts += [(x0, y, 0.0), (x1, y, 0.0)]
        coords.point.setValues(0, len(pts), pts)
        mat = coin.SoMaterial()
        mat.diffuseColor.setValues(0, len(cols), cols)
        bind = coin.SoMaterialBinding()
        bind.value.setValue(coin.SoMaterialBinding.PER_FACE)
        quads = coin.SoQuadMesh()
        quads.verticesPerRow.setValue(2)
        quads.verticesPerColumn.setValue(k + 1)
        for node in (coords, mat, bind, quads):
            sep.addChild(node)
        lines = coin.SoSeparator()
        colour = coin.SoBaseColor()
        colour.rgb.setValue(*TEXT_RGB)
        lines.addChild(colour)
        lc = coin.SoCoordinate3()
        lp = [(x0, y0, 0.0), (x1, y0, 0.0), (x1, y1, 0.0), (x0, y1, 0.0), (x0, y0, 0.0)]
        counts = [5]
        for t, _text in spec.get("ticks", []):
            y = y0 + bar_h * float(t)
            lp += [(x1, y, 0.0), (x1 + 5, y, 0.0)]
            counts.append(2)
        lc.point.setValues(0, len(lp), lp)
        ls = coin.SoLineSet()
        ls.numVertices.setValues(0, len(counts), counts)
        lines.addChild(lc)
        lines.addChild(ls)
        font = coin.SoFont()
        font.name.setValue("sans")
        font.size.setValue(FONT_SIZE)
        lines.addChild(font)
        for t, text in _readable(spec.get("ticks", []), bar_h):
            self._text(lines, text, x1 + 8, y0 + bar_h * float(t) - FONT_SIZE * 0.35,
                       coin.SoText2.LEFT)
        title = spec.get("title", "")
        unit = spec.get("unit", "")
        self._text(lines, title, x0, y1 + TITLE_H - FONT_SIZE - 2, coin.SoText2.LEFT)
        if unit:
            self._text(lines, "[%s]" % unit, x0, y1 + 8, coin.SoText2.LEFT)
        sep.addChild(lines)
        return sep

    def _text(self, parent, text, x, y, justification):
        s = coin.SoSeparator()
        tr = coin.SoTranslation()
        tr.translation.setValue(float(x), float(y), 0.0)
        t2 = coin.SoText2()
        t2.string.setValue(str(text))
        t2.justification.setValue(justification)
        s.addChild(tr)
        s.addChild(t2)
        parent.addChild(s)
        self.texts.append((str(text), float(x), float(y)))


def _readable(ticks, bar_h):
    """The tick labels that do not overlap on a bar bar_h px high: both ends first, then the
    inner ones at least a line apart from every label kept (the tick marks all stay)."""
    ticks = list(ticks)
    ends = [tk for tk in ticks if float(tk[0]) in (0.0, 1.0)]
    kept = list(ends)
    for tk in ticks:
        if tk in ends:
            continue
        if all(abs(float(tk[0]) - float(k[0])) * bar_h >= 1.4 * FONT_SIZE for k in kept):
            kept.append(tk)
    return sorted(kept, key=lambda tk: float(tk[0]))


_NODES = {}     # root node address -> ColorBarNode (the Python side of a node in a scene graph)


def _key(node):
    try:
        return int(node.this)
    except Exception:
        return id(node)


def _same(a, b):
    """Specs equal (colours compared as rounded tuples): no rebuild, no redraw."""
    def norm(s):
        return (s.get("key"), s.get("title"), s.get("unit"), tuple(s.get("ticks", ())),
                tuple(tuple(round(float(c), 4) for c in rgb[:3]) for rgb in s["colors"]))
    return len(a) == len(b) and all(norm(x) == norm(y) for x, y in zip(a, b))
