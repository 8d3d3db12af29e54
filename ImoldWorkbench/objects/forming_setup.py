"""FormingSetup: the FeaturePython document object that maps a mold to its flat substrate.

On recompute it tessellates the formed surface S (mold faces + flat skirt to the clamp frame),
solves the forming map and writes two Mesh::Feature children with the same connectivity:

* FormedMesh: S in 3D, mm, world coordinates, identity Placement.
* SubstrateMesh: the flat substrate D. Its stored points are exactly (u, v, 0) in sheet
  coordinates (mm, frame_basis of DrawDirection); its Placement puts it beside the mold, so the
  shown position is ``SubstrateMesh.Placement * (u, v, 0)``. Read raw points with
  fcmesh.arrays_from_feature (the Placement is not applied) to get uv back.

Both meshes are coloured per face by areal stretch (area on S / area on D).

Everything is computed into locals first and written only at the end: a failing recompute
raises (FreeCAD marks the object invalid; a user error prints one line, no traceback), sets
StatusMessage to "ERROR: <reason>" and keeps the previous meshes and result properties, greyed
and flagged ResultsStale (objects.setup_errors) until a recompute succeeds again.

In the GUI the recompute shows its stages (undercuts, mesh, solve, document) in the status bar
and keeps the window painting (app.progress); Esc cancels it, also while meshing, and the
previous results stay.

Units: lengths in mm. BaseFace is a 0-based index into Mold.Shape.Faces (FreeCAD's "Face<k>"
is index k-1); -1 picks the base face automatically.

Created by make_forming_setup; objects.stored_map.get_forming_map rebuilds the map from the two
meshes.
"""

import time
import uuid

import numpy as np

from ImoldWorkbench.app.doc_edit import all_or_nothing
from ImoldWorkbench.app import restore_hooks
from ImoldWorkbench.app.freecad_env import ensure_freecad
from ImoldWorkbench.app.mold_shape import mold_solid_shape, same_placement
from ImoldWorkbench.app.properties import add_properties
from ImoldWorkbench.objects import object_types
from ImoldWorkbench.objects import setup_errors
from ImoldWorkbench.objects import setup_recompute as sr
from ImoldWorkbench.objects.proxy_base import ProxyBase
from ImoldWorkbench.objects.forming_setup_parameters import (PARAMETERS, PARAMETER_NAMES,
                                                             RESULTS, normalise_properties,
                                                             read_parameters)

FreeCAD = ensure_freecad()

STATE_VERSION = 2

# The stages a recompute shows (names as in the map JSON "stages"); a re-solve starts at
# "solve", a results refresh at "document".
STAGES = (("undercuts", "checking the mold (base face, undercuts, frame, shell)"),
          ("mesh", "meshing (gmsh)"),
          ("solve", "solving the forming map"),
          ("document", "writing the results"))
_COMPUTING = []     # labels of the setups being computed now (re-entrancy guard)


def _rotation_from_basis(e1, e2, d):
    m = FreeCAD.Matrix(e1[0], e2[0], d[0], 0.0,
                       e1[1], e2[1], d[1], 0.0,
                       e1[2], e2[2], d[2], 0.0,
                       0.0, 0.0, 0.0, 1.0)
    return FreeCAD.Rotation(m)


class FormingSetup(ProxyBase):
    """Proxy of the FormingSetup FeaturePython object (see module docstring)."""

    TYPE = object_types.FORMING_SETUP
    # Version 1 (0.1.0) also stored "show_on_open"; the GUI's restore hook now tells a file
    # saved without the GUI by its missing GuiDocument.xml.
    STATE_VERSION = STATE_VERSION

    def __init__(self, obj):
        super().__init__(obj)
        self.ensure_properties(obj)

    def init_runtime(self):
        self.last_error = None      # exception of the last failed recompute (not saved)
        self.progress = None        # optional progress(iteration, energy) for the solver
        self.cancel = None          # optional cancel() -> bool
        self.map_cache = None       # (SolveStamp, FormingMap), see stored_map.get_forming_map
        self.incremental = True     # False: every recompute tessellates (objects/setup_recompute)
        self.system_cache = {}      # the solver's factorised system, reused on a re-solve
        self.last_stages = {}       # seconds per tessellation stage of the last full recompute
        self.recent = sr.RecentMeshes()     # this session's last meshes (undo without re-mesh)
        self.stage_progress = None  # the GUI's StageProgress while a recompute runs

    def ensure_properties(self, obj):
        """Add missing properties (new objects and files from older versions)."""
        have = set(obj.PropertiesList)
        add_properties(obj, PARAMETERS, RESULTS)
        if "AdaptiveMesh" not in have and "SolveStamp" in have:
            obj.AdaptiveMesh = False    # a file from before adaptive meshing: its mesh was uniform
        for hidden in ("SolveStamp", "MeshKey", "SolveKey"):
            obj.setEditorMode(hidden, 2)
        obj.setEditorMode("RecomputeKind", 1)
        setup_errors.ensure_stale_property(obj)
        for ptype, name, tip in (("App::PropertyLink", "Legend", "Colour scale strip"),
                                 ("App::PropertyLinkList", "LegendLabels",
                                  "Colour scale labels: title, high, low")):
            if name not in have:
                obj.addProperty(ptype, name, "Results", tip)
            obj.setEditorMode(name, 1)
        if "MoldContainers" not in have:
            obj.addProperty("App::PropertyLinkListGlobal", "MoldContainers", "Mold",
                            "Containers (App::Part...) whose placement moves the mold: moving "
                            "one marks the setup for recompute")
        obj.setEditorMode("MoldContainers", 2)
        from ImoldWorkbench.app import materials
        materials.add_material_property(obj)

    def onChanged(self, obj, prop):
        if prop in ("Material", "Alpha"):
            from ImoldWorkbench.app import materials
            materials.on_material_changed(obj, prop)
        if prop == "Mold":
            self.track_mold_containers(obj)

    @staticmethod
    def track_mold_containers(obj):
        """Link the mold's placed containers, so that moving one touches this setup (the map is
        computed in world coordinates). A container holding the setup itself is left out: the
        link would be a dependency cycle."""
        if "MoldContainers" not in obj.PropertiesList:
            return
        chain = []
        parent = obj.Mold.getParentGeoFeatureGroup() if obj.Mold is not None else None
        while parent is not None:
            if obj not in parent.OutListRecursive:
                chain.append(parent)
            parent = parent.getParentGeoFeatureGroup()
        if [c.Name for c in obj.MoldContainers] != [c.Name for c in chain]:
            obj.MoldContainers = chain

    # ---------------------------------------------------------------- recompute
    def execute(self, obj):
        setup_errors.restore_traceback_limit()
        from ImoldWorkbench.app import progress
        sp = progress.stage_progress("iMold: %s" % obj.Label, STAGES,
                                     "recompute cancelled by the user (Esc)")
        self.stage_progress = sp
        try:
            try:
                self._tick()
                if _COMPUTING:
                    raise setup_errors.Busy("not recomputed while forming setup '%s' is being "
                                            "computed; recompute again when it is done"
                                            % _COMPUTING[-1])
                _COMPUTING.append(obj.Label)
                try:
                    result = self.compute(obj)
                finally:
                    _COMPUTING.pop()
                if sp is not None:
                    sp.stage("document")    # the last chance to cancel
            except BaseException as exc:
                # FreeCAD's recompute swallows it: the caller finds it in last_error
                self.last_error = exc
                try:
                    obj.StatusMessage = setup_errors.status_text(obj, exc)
                    setup_errors.mark_stale(obj)
                except Exception as mark_exc:    # never hide the reason behind a second error
                    FreeCAD.Console.PrintWarning("iMold: could not mark '%s' stale: %s\n"
                                                 % (obj.Label, mark_exc))
                if setup_errors.is_user_error(exc) and not isinstance(exc, KeyboardInterrupt):
                    raise setup_errors.one_line_failure(obj, exc) from None
                raise
            if sp is not None:
                sp.cancellable = False      # the writes below go in all together
            recovered = bool(getattr(obj, setup_errors.STALE_PROPERTY, False)) or \
                self.last_error is not None
            self.last_error = None
            self.write_results(obj, result)
            setattr(obj, setup_errors.STALE_PROPERTY, False)
            self.track_mold_containers(obj)   # the mold may have been moved into a container
        finally:
            if sp is not None:
                sp.stop()
            self.stage_progress = None
        if recovered and FreeCAD.GuiUp:
            # replaces the old error in the status bar (and says so in the report view)
            FreeCAD.Console.PrintMessage("iMold: forming setup '%s' recomputed: %s\n"
                                         % (obj.Label, obj.StatusMessage))

    def _stage(self, name, detail=""):
        if self.stage_progress is not None:
            self.stage_progress.stage(name, detail)

    def _tick(self):
        """Between the heavy steps of a stage on the main thread: let the GUI paint."""
        if self.stage_progress is not None:
            self.stage_progress.tick()

    def compute(self, obj):
        """Tessellate and solve; returns a dict of everything to write. Touches nothing."""
        from ImoldWorkbench.app import fcmesh, tessellation

        params = read_parameters(obj)
        shape = mold_solid_shape(obj.Mold)
        if obj.BaseFace >= len(shape.Faces):
            raise ValueError("FormingSetup property BaseFace = %d but mold '%s' has %d faces"
                             % (obj.BaseFace, obj.Mold.Label, len(shape.Faces)))
        mkey = sr.mesh_key(shape, params)
        skey = sr.solve_key(mkey, params)
        kind = sr.recompute_kind(obj, mkey, skey) if self.incremental else sr.FULL
        t0 = time.perf_counter()
        surf = None
        if kind not in sr.NEW_MESH:
            try:
                surf = sr.SavedMesh(obj)
            except ValueError:
                kind = sr.FULL             # the saved meshes cannot be used: start afresh
        if kind == sr.FULL and self.incremental and self.recent.mesh(mkey) is not None:
            kind, surf = sr.CACHED, self.recent.mesh(mkey)
        if kind == sr.FULL:
            self._stage("undercuts")
            by_sheet = params["FrameMode"] == "SheetSize"
            surf = tessellation.tessellate_mold(
                shape, mesh_size=params["MeshSize"], boundary=params["Boundary"],
                margin=None if by_sheet else params["Margin"],
                sheet=(params["SheetWidth"], params["SheetHeight"]) if by_sheet else None,
                draw_direction=params["DrawDirection"],
                base_face=None if params["BaseFace"] < 0 else params["BaseFace"],
                allow_undercuts=params["AllowUndercuts"], adaptive=params["AdaptiveMesh"])
            self.last_stages = dict(surf.quality.get("stages", {}))
        t1 = time.perf_counter()
        if kind == sr.FULL:
            # solved on the points as the document stores them (float32): a later re-solve on
            # the saved mesh starts from exactly this mesh (and reuses its factorisation)
            surf.vertices = fcmesh.stored_points(surf.vertices)
        if kind == sr.RESULTS:
            from ImoldWorkbench.objects.stored_map import get_forming_map
            solved = get_forming_map(obj)
        else:
            solved = self.recent.solution(mkey, skey) if kind == sr.CACHED else None
            if solved is None:
                self._stage("solve", " (%d triangles)" % len(surf.faces))
                solved = self._solve(obj, surf, params, None if kind == sr.FULL else surf.uv)
        self._stage("document")
        t2 = time.perf_counter()
        return self._results(obj, surf, solved, params, kind, (mkey, skey), t1 - t0, t2 - t1)

    def _solve(self, obj, surf, params, init):
        """solve_forming_map on surf (a FormedSurface, SavedMesh or MeshSnapshot); ``init``
        (n,2) a warm start or None. In the GUI it runs beside the event loop (the window
        paints; Esc cancels at the next iteration: the recompute then fails and the previous
        results stay)."""
        from ImoldWorkbench.app import progress as gui_progress
        from ImoldWorkbench.Solver import solve_forming_map
        user_progress, user_cancel = self.progress, self.cancel

        def solve(cancelled):
            def cancel():
                return cancelled() or (user_cancel is not None and user_cancel())
            return solve_forming_map(
                surf.vertices, surf.faces, alpha=params["Alpha"], boundary=params["Boundary"],
                draw_direction=params["DrawDirection"], tol=params["Tolerance"],
                max_iterations=params["MaxIterations"], progress=user_progress, cancel=cancel,
                init=init, system_cache=self.system_cache)
        return gui_progress.run_in_worker(solve, "solve")

    def _results(self, obj, surf, solved, params, kind, keys, mesh_s, solve_s):
        """Everything to write (dict) from the mesh and the map; touches nothing."""
        from ImoldWorkbench.app import fcmesh
        from ImoldWorkbench.Solver import FormingMap, frame_basis
        # Only what changed is rebuilt: the formed mesh on a full recompute, the substrate
        # unless the map is kept (write_results leaves the others alone).
        formed = fcmesh.mesh_from_arrays(solved.vertices, solved.faces) \
            if kind in sr.NEW_MESH else None
        self._tick()
        substrate = None
        uv3 = np.column_stack([solved.uv, np.zeros(len(solved.uv))])
        if kind in sr.NEW_MESH:
            substrate = fcmesh.mesh_from_arrays(uv3, solved.faces)
        elif kind == sr.RESOLVE:        # the same mesh: only its points move
            substrate = fcmesh.mesh_with_points(obj.SubstrateMesh.Mesh, uv3)
        self._tick()
        # The document stores float32 points: the map is rebuilt from what is stored (the
        # float32 rounding, fcmesh.stored_points) so that the results shown now equal the
        # results after reopening the file.
        v32 = fcmesh.stored_points(solved.vertices)
        f32 = np.asarray(solved.faces, dtype=np.int64)
        uv32 = fcmesh.stored_points(solved.uv)
        # (validate=False: the solver has just validated this mesh; rounding moved points by
        # < 1e-7 relative)
        stored = solved if kind == sr.RESULTS else FormingMap.from_arrays(
            v32, f32, uv32, validate=False, alpha=params["Alpha"], boundary=params["Boundary"],
            energy=solved.energy, iterations=solved.iterations, converged=solved.converged,
            draw_direction=params["DrawDirection"],
            # the solve's gradient operator is valid for these points when they are identical
            # (solved on the stored float32 points): building it again cost 0.022-0.024 s at
            # 95k triangles
            **({"_G": solved._G, "_areas": solved._areas}
               if getattr(solved, "_G", None) is not None
               and np.array_equal(v32, solved.vertices) else {}))
        self._tick()
        areal = np.asarray(stored.areal_stretch(), dtype=float)
        stretches = np.asarray(stored.stretches(), dtype=float)
        thick = np.asarray(stored.thickness_ratio(), dtype=float)
        lo = float(min(1.0, areal.min()))
        hi = float(max(areal.max(), lo + 1e-9))
        colors = fcmesh.colormap(areal, lo, hi)
        folded = int(np.count_nonzero(stored.folded()))
        thinnest = int(np.argmin(thick))
        centroid = v32[f32[thinnest]].mean(axis=0)
        self._tick()
        unreliable = _unreliable_facets(surf, v32, f32)
        reliable = ~unreliable
        if reliable.any():
            r_thin = int(np.flatnonzero(reliable)[np.argmin(thick[reliable])])
            r_min, r_max = float(thick[r_thin]), float(areal[r_thin])
            r_centroid = v32[f32[r_thin]].mean(axis=0)
        else:
            r_min, r_max, r_centroid = 0.0, 0.0, centroid
        quality = dict(getattr(surf, "quality", {}) or {})
        warnings = [str(w["message"]) for w in quality.get("warnings", ())]

        e1, e2, d = (np.asarray(a, dtype=float) for a in frame_basis(params["DrawDirection"]))
        u_right = float((v32 @ e1).max())
        level = float((v32 @ d).min())
        shift_u = u_right + params["SubstrateGap"] - float(uv32[:, 0].min())
        pos = e1 * shift_u + d * level
        placement = FreeCAD.Placement(FreeCAD.Vector(*pos), _rotation_from_basis(e1, e2, d))

        frame = getattr(surf, "frame", None)
        if frame is None:
            frame = (float(uv32[:, 0].min()), float(uv32[:, 0].max()),
                     float(uv32[:, 1].min()), float(uv32[:, 1].max()))
        status = "%d triangles, %d iterations%s%s, max areal stretch %.4g, min thickness " \
                 "%.3g mm%s" % (
                     len(f32), solved.iterations, "" if solved.converged else " (NOT converged)",
                     " (%d FOLDED triangles)" % folded if folded else "", float(areal.max()),
                     params["SheetThickness"] * thick.min(),
                     " (from an unreliable triangle; %.3g mm over the reliable ones)"
                     % (params["SheetThickness"] * r_min) if unreliable[thinnest] else "")
        if warnings:
            status = "OK with warnings: %s%s | %s" % (
                "; ".join(warnings[:3]),
                " (and %d more)" % (len(warnings) - 3) if len(warnings) > 3 else "", status)
        else:
            status = "OK: " + status
        status += "; " + sr.KIND_TEXT[kind]
        return {
            "kind": kind, "formed": formed, "substrate": substrate, "placement": placement,
            "uv_bounds": (float(uv32[:, 0].min()), float(uv32[:, 0].max()),
                          float(uv32[:, 1].min()), float(uv32[:, 1].max())),
            "colors": colors, "map": stored, "params": params, "keys": keys,
            "snapshot": lambda: sr.MeshSnapshot(stored, frame if getattr(surf, "frame", None)
                                                is not None else None, quality,
                                                len(getattr(surf, "undercuts", []) or []),
                                                unreliable, mesh_s),
            "props": {
                "Iterations": int(solved.iterations), "Energy": float(solved.energy),
                "Converged": bool(solved.converged), "Triangles": int(len(f32)),
                "Vertices": int(len(v32)),
                "MaxStretch": float(stretches[:, 0].max()), "MinStretch": float(stretches[:, 1].min()),
                "MaxArealStretch": float(areal.max()), "MinArealStretch": float(areal.min()),
                "MinThicknessRatio": float(thick.min()),
                "MinThickness": float(params["SheetThickness"] * thick.min()),
                "ThinnestPoint": FreeCAD.Vector(*[float(c) for c in centroid]),
                "SheetFrame": [float(c) for c in frame],
                "SolvedAlpha": float(params["Alpha"]), "SolvedBoundary": params["Boundary"],
                "SolvedDrawDirection": FreeCAD.Vector(*params["DrawDirection"]),
                "MinAngleP1": float(quality.get("min_angle_p1_deg", 0.0)),
                "MeshSeconds": mesh_s, "SolveSeconds": solve_s,
                "MeshKey": keys[0], "SolveKey": keys[1], "RecomputeKind": kind,
                "UndercutCount": len(getattr(surf, "undercuts", []) or []),
                "FoldedTriangles": folded,
                "ColorRange": [lo, hi],
                "Warnings": warnings,
                "UnreliableTriangles": int(unreliable.sum()),
                "UnreliableFacets": [int(i) for i in np.flatnonzero(unreliable)],
                "ThinnestUnreliable": bool(unreliable[thinnest]),
                "ReliableMinThicknessRatio": r_min, "ReliableMaxArealStretch": r_max,
                "ReliableThinnestPoint": FreeCAD.Vector(*[float(c) for c in r_centroid]),
                "StatusMessage": status,
            },
        }

    def ensure_children(self, obj):
        """Create the FormedMesh/SubstrateMesh children if missing (returns both)."""
        doc = obj.Document
        out = []
        for prop, label in (("FormedMesh", "FormedMesh"), ("SubstrateMesh", "SubstrateMesh")):
            child = getattr(obj, prop)
            if child is None:
                child = doc.addObject("Mesh::Feature", label)
                child.Label = "%s_%s" % (obj.Label, label)
                setattr(obj, prop, child)
            out.append(child)
        return out

    def write_results(self, obj, result):
        from ImoldWorkbench.app import fcmesh
        formed_obj, substrate_obj = self.ensure_children(obj)
        # Each write rebuilds a view in the GUI: the window paints in between (user input is
        # held back meanwhile, app.progress), it does not wait for all of them.
        if result["kind"] in sr.NEW_MESH:              # else: the same mesh, not rewritten
            formed_obj.Mesh = result["formed"]
            self._tick()
        if result["kind"] != "results":
            substrate_obj.Mesh = result["substrate"]   # resets its Placement ...
            self._tick()
        substrate_obj.Placement = result["placement"]  # ... so place it afterwards
        fcmesh.set_face_colors(formed_obj, result["colors"])
        self._tick()
        fcmesh.set_face_colors(substrate_obj, result["colors"])
        self._tick()
        # The children are inputs of this object in FreeCAD's graph (it links them): left
        # touched they would trigger a new solve at the next recompute.
        formed_obj.purgeTouched()
        substrate_obj.purgeTouched()
        self.place_substrate_sketches(obj, result["placement"])
        from ImoldWorkbench.app import legend
        legend.update_legend(obj, result["placement"], result["uv_bounds"],
                             *result["props"]["ColorRange"])
        for name, value in result["props"].items():
            setattr(obj, name, value)
        if self.incremental:
            self.recent.remember(result["keys"][0], result["keys"][1], result["snapshot"],
                                 result["map"])
        if result["kind"] == "results" and obj.SolveStamp:
            return          # the same map: dependants keep theirs (same SolveStamp)
        stamp = uuid.uuid4().hex
        obj.SolveStamp = stamp
        self.map_cache = (stamp, result["map"])

    @staticmethod
    def place_substrate_sketches(obj, placement):
        """Keep this setup's substrate sketches on the displayed substrate. Their geometry is
        in substrate coordinates whatever their Placement (traces read it that way), so moving
        the display (SubstrateGap, frame size, boundary mode) never moves a trace on the sheet."""
        for o in obj.InList:
            if getattr(o, "ImoldSetup", None) == obj and o.isDerivedFrom("Sketcher::SketchObject"):
                if not same_placement(o.Placement, placement):
                    o.Placement = placement

    # ---------------------------------------------------------------- persistence
    def onDocumentRestored(self, obj):
        self.init_runtime()
        self.ensure_properties(obj)
        touched = "Touched" in obj.State
        if sr.adopt_saved_results(obj) and not touched:
            obj.purgeTouched()          # the keys describe what is saved: nothing to redo
        restore_hooks.restored(obj)


def _unreliable_facets(surf, v32, f32):
    """FormedSurface.unreliable (tessellation order) as a mask over the stored facets (m,)."""
    mask = getattr(surf, "unreliable", None)
    if mask is None:
        return np.zeros(len(f32), dtype=bool)
    mask = np.asarray(mask, dtype=bool)
    if len(mask) == len(f32) and np.array_equal(np.asarray(surf.faces), f32):
        return mask
    # The stored mesh reordered its facets: carry the marks over by nearest centroid.
    from scipy.spatial import cKDTree
    src = np.asarray(surf.vertices, dtype=float)[np.asarray(surf.faces)].mean(axis=1)
    _, idx = cKDTree(src).query(v32[f32].mean(axis=1))
    return mask[idx]


def make_forming_setup(doc, mold_obj, name="FormingSetup", **properties):
    """Create a FormingSetup on mold_obj in doc, with its FormedMesh/SubstrateMesh children.

    Everything is validated before the document is touched: a bad value raises ValueError (an
    unknown property TypeError) and the document stays as it was. Creation runs in one
    transaction (one Undo step in the GUI). Returns the FormingSetup document object.
    """
    if doc is None or not hasattr(doc, "addObject"):
        raise ValueError("make_forming_setup needs a FreeCAD document, got %r" % (doc,))
    if mold_obj is None or getattr(mold_obj, "Document", None) is not doc:
        raise ValueError("the mold must be an object of document '%s'" % doc.Name)
    shape = mold_solid_shape(mold_obj)
    properties = dict(properties)
    material = None
    for key in ("material", "Material"):
        if key in properties:
            if material is not None:
                raise TypeError("FormingSetup property Material given twice")
            material = properties.pop(key)
    if material is not None:
        from ImoldWorkbench.app import materials as _materials
        if material not in _materials.material_enumeration():
            raise ValueError("FormingSetup property Material = %r is not in the material library "
                             "(known: %s)" % (material, ", ".join(_materials.material_enumeration())))
    props = normalise_properties(properties)
    if props.get("BaseFace", -1) >= len(shape.Faces):
        raise ValueError("FormingSetup property BaseFace = %d but mold '%s' has %d faces "
                         "(0-based; -1 = automatic)" % (props["BaseFace"], mold_obj.Label,
                                                       len(shape.Faces)))

    with all_or_nothing(doc, "New forming setup"):
        obj = doc.addObject("App::FeaturePython", name)
        proxy = FormingSetup(obj)
        obj.Mold = mold_obj
        if material is not None:
            obj.Material = material       # sets Alpha; an explicit alpha below overrides it
        for key, value in props.items():
            if key == "DrawDirection":
                value = FreeCAD.Vector(*value)
            setattr(obj, key, value)
        proxy.ensure_children(obj)
        obj.StatusMessage = "Not computed yet: recompute the document"
        if FreeCAD.GuiUp:
            from ImoldWorkbench.viewproviders.view_forming_setup import (
                ViewProviderFormingSetup, draw_lines_over)
            ViewProviderFormingSetup(obj.ViewObject)
            for child in (obj.FormedMesh, obj.SubstrateMesh):
                child.ViewObject.Lighting = "Two side"
                draw_lines_over(child)
            # FormedMesh lies on the mold's faces: showing both z-fights (like Part features
            # hide their base object).
            if mold_obj.ViewObject is not None:
                mold_obj.ViewObject.Visibility = False
    return obj


def setup_summary(setup):
    """JSON-safe dict: the setup's parameters and results (mm, ratios)."""
    def plain(v):
        if hasattr(v, "Value"):
            return float(v.Value)
        if hasattr(v, "x") and hasattr(v, "z"):
            return [float(v.x), float(v.y), float(v.z)]
        if isinstance(v, (list, tuple)):
            return [plain(x) for x in v]
        return v
    out = {"name": setup.Name, "label": setup.Label,
           "mold": setup.Mold.Label if setup.Mold is not None else None}
    out["parameters"] = {n: plain(getattr(setup, n)) for n in PARAMETER_NAMES}
    out["results"] = {n: plain(getattr(setup, n)) for _t, n, _tip in RESULTS
                      if n not in ("FormedMesh", "SubstrateMesh", "SolveStamp", "MeshKey",
                                   "SolveKey")}
    return out
