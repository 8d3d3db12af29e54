"""Runs INSIDE the FreeCAD GUI (started by bench/bench_hover_values.py under Xvfb).

The demo housing at a uniform mesh size ($IMOLD_BENCH_MESH_SIZE mm), isometric view; times the
hover read-out (gui/hover_values): 3 passes of 60 positions across the view through the handler
(pick + lookup), FreeCAD's pick alone (view.getObjectInfo) and the lookup alone (values_at on
200 triangle centroids of the part and of the sheet). Writes ms figures to $IMOLD_GUI_RESULT.
"""

import os
import sys
import time

sys.path.insert(0, os.path.join(os.environ["IMOLD_REPO"], "tools"))
sys.path.insert(0, os.path.join(os.environ["IMOLD_REPO"], "demo"))
import fcgui_inside  # noqa: E402

import FreeCAD  # noqa: E402
import FreeCADGui  # noqa: E402


def body(r):
    import numpy as np
    import demo_mold
    import ImoldWorkbench.api as api
    from ImoldWorkbench.gui import hover_values
    FreeCADGui.activateWorkbench("ImoldWorkbench")
    doc = FreeCAD.newDocument("HoverBench")
    mold = demo_mold.add_demo_mold(doc)
    s = api.make_forming_setup(doc, mold, sheet_width=demo_mold.SHEET[0],
                               sheet_height=demo_mold.SHEET[1], adaptive_mesh=False,
                               mesh_size=float(os.environ.get("IMOLD_BENCH_MESH_SIZE", "1.0")))
    doc.recompute()
    fcgui_inside.pump(0.5)
    r["triangles"] = int(s.Triangles)
    view = FreeCADGui.ActiveDocument.ActiveView
    view.viewIsometric()
    view.fitAll()
    fcgui_inside.pump(0.5)
    h = hover_values.install(view)
    w, hh = view.getSize()
    first, runs = None, []
    for _rep in range(3):
        ts = []
        for i in range(60):
            x, y = int(w * (0.15 + 0.7 * i / 60)), int(hh * (0.3 + 0.4 * ((i * 7) % 60) / 60))
            t = time.perf_counter()
            text = h.handle((x, y))
            ts.append(time.perf_counter() - t)
            if first is None and text:
                first = ts[-1]
        runs.append(sorted(ts))
    r["first_hit_ms"] = 1000 * first if first else None
    r["handle_median_ms"] = [1000 * x[len(x) // 2] for x in runs]
    r["handle_p90_ms"] = [1000 * x[int(len(x) * 0.9)] for x in runs]
    r["handle_max_ms"] = [1000 * x[-1] for x in runs]
    picks = []
    for _k in range(20):
        t = time.perf_counter()
        view.getObjectInfo((w // 2, hh // 2))
        picks.append(time.perf_counter() - t)
    r["pick_only_ms_min_median"] = [1000 * min(picks), 1000 * sorted(picks)[10]]
    fmap = api.get_forming_map(s)
    idx = np.random.default_rng(1).integers(0, len(fmap.faces), 200)
    part = fmap.vertices[fmap.faces[idx]].mean(axis=1)
    sheet = [s.SubstrateMesh.Placement.multVec(FreeCAD.Vector(u, v, 0.0))
             for u, v in fmap.uv[fmap.faces[idx]].mean(axis=1)]
    for surface, pts in (("part", part), ("sheet", sheet)):
        ts = []
        for p in pts:
            t = time.perf_counter()
            hover_values.values_at(s, surface, p)
            ts.append(time.perf_counter() - t)
        ts.sort()
        r["lookup_%s_ms_min_median_max" % surface] = [1000 * ts[0], 1000 * ts[100], 1000 * ts[-1]]
    r["ok"] = True


fcgui_inside.start(body)
