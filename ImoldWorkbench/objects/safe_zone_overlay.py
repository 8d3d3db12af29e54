"""Safe-zone overlay: where a package may sit, drawn over a forming setup's substrate and part.

show_safe_zones(setup, package, rotation) puts two Mesh::FeaturePython objects (SafeZoneOverlay
proxy, Type "Imold::SafeZoneOverlay") in the document: exact copies of the setup's
SubstrateMesh (same Placement) and FormedMesh, coloured per vertex by the safe-zone margin of
placement_queries.safe_zone_map (the footprint's centre at that vertex, so both copies share
one colour per vertex: FormedMesh and SubstrateMesh have the same points in the same order).
Their colour scale is a bar fixed on the 3D view's screen (gui/result_bars.safe_zone_spec: the
scale below, labelled fails, -1, 0 limit, +1) while an overlay is shown; files from before it
carry legend objects (Legend, LegendLabels), hidden on recompute and deleted on opening.

Colour scale (margin = the smallest normalised slack over the placement rules: >= 0 passes,
at most +1; -1 where the courtyard leaves the sheet; unbounded below, e.g. -3.5 for 9 % strain
against a 2 % limit):

* fails, margin < 0: orange just below 0, red at -1, darkening towards very dark red as the
  margin goes to -infinity (scale position t = m / (1 - m), so -1 sits half way and -3 at 3/4);
* passes, margin >= 0: yellow at 0 (passes at the limit) to green at +1 (passes with margin).

The step orange/yellow at 0 keeps pass and fail apart however close a vertex is to the limit.
Per-vertex colours blend across a triangle, so the drawn boundary is within one triangle of the
map's.

One pair per setup: a second call writes new data into the same objects (toggling is cheap);
hide_safe_zones hides the pair, remove_safe_zones deletes them. An overlay links
its Setup, so a new solve recomputes it (execute). Drawing over the result meshes without
z-fighting is display only (a polygon offset in the view provider, see
viewproviders/view_safe_zone_overlay.py); the geometry is the meshes' own, so a click on an
overlay gives a point of the substrate / formed surface. Lengths mm, rotations degrees.
"""

import json

import numpy as np

from ImoldWorkbench.app import fcmesh, restore_hooks
from ImoldWorkbench.app.freecad_env import ensure_freecad
from ImoldWorkbench.app.properties import add_properties
from ImoldWorkbench.objects import object_types
from ImoldWorkbench.objects.placement_queries import safe_zone_map
from ImoldWorkbench.objects.proxy_base import ProxyBase
from ImoldWorkbench.objects.stored_map import is_forming_setup

FreeCAD = ensure_freecad()

SURFACES = ["Substrate", "Formed"]
# (scale position t in [-1, 1], rgb) stops of the two sides; the step at 0 separates pass and
# fail. Fails: t = m / (1 - m) (m = -1 -> t = -0.5); passes: t = m (rule_margins caps it at 1).
FAIL_STOPS = ((-1.0, (0.35, 0.0, 0.0)), (-0.5, (0.85, 0.05, 0.0)), (0.0, (1.0, 0.5, 0.0)))
PASS_STOPS = ((0.0, (1.0, 0.95, 0.0)), (0.5, (0.6, 0.85, 0.0)), (1.0, (0.0, 0.65, 0.1)))
COLOR_SCALE = ("margin m (smallest normalised slack over the rules) at the package centre: "
               "fails (m < 0) orange just below 0, red at -1, very dark red towards -infinity; "
               "passes (m >= 0) yellow at 0 (the limit) to green at +1")

PARAMETERS = [
    # (type, name, group, tooltip, default)
    ("App::PropertyLink", "Setup", "SafeZones", "The FormingSetup whose map is shown", None),
    ("App::PropertyEnumeration", "Surface", "SafeZones",
     "Which result mesh this overlay copies: Substrate (flat sheet) or Formed (the part)",
     SURFACES),
    ("App::PropertyString", "Package", "SafeZones", "Footprint name (library, KiCad id...)", ""),
    ("App::PropertyAngle", "Rotation", "SafeZones", "Rotation of the package, deg CCW", 0.0),
    ("App::PropertyString", "Limits", "SafeZones",
     "Placement limits as JSON (PlacementLimits fields); empty = the defaults", ""),
]
RESULTS = [
    ("App::PropertyFloat", "PassingFraction",
     "Fraction of substrate vertices where the package's centre passes every rule"),
    ("App::PropertyFloat", "MinMargin", "Smallest margin over the vertices"),
    ("App::PropertyFloat", "MaxMargin", "Largest margin over the vertices"),
    ("App::PropertyString", "ColorScale", "What the colours mean"),
    # read only to delete the legend objects of files from before the screen colour bar
    ("App::PropertyLink", "Legend", "Colour scale strip of older versions (unused)"),
    ("App::PropertyLinkList", "LegendLabels", "Legend labels of older versions (unused)"),
]


# ------------------------------------------------------------------------------ colours

def _interp(x, stops):
    xs = np.array([s[0] for s in stops])
    rgb = np.array([s[1] for s in stops])
    return np.column_stack([np.interp(x, xs, rgb[:, k]) for k in range(3)])


def scale_position(margin):
    """Position t in [-1, 1] of margins (n,) on the colour scale (NaN counts as -infinity)."""
    m = np.nan_to_num(np.asarray(margin, dtype=float).reshape(-1), nan=-np.inf)
    with np.errstate(invalid="ignore"):
        fail = np.where(np.isfinite(m), m / (1.0 - np.minimum(m, 0.0)), -1.0)
    return np.where(m >= 0.0, np.minimum(m, 1.0), fail)


def margin_colors(margin):
    """RGB (n,3) in [0,1] for margins (n,) on the scale of the module docstring."""
    t = scale_position(margin)
    m = np.nan_to_num(np.asarray(margin, dtype=float).reshape(-1), nan=-np.inf)
    return np.where((m >= 0.0)[:, None], _interp(t, PASS_STOPS), _interp(t, FAIL_STOPS))


def set_vertex_colors(obj, rgb):
    """Write per-vertex colours rgb (n,3) onto Mesh feature obj (the view binds a colour list
    as long as the point count PER_VERTEX, see app/fcmesh) and show them."""
    rgb = np.asarray(rgb, dtype=float)
    if rgb.shape != (obj.Mesh.CountPoints, 3):
        raise ValueError("%s colours for %d points" % (rgb.shape, obj.Mesh.CountPoints))
    if obj.Mesh.CountPoints == obj.Mesh.CountFacets:
        # the view would bind them per face: never true of a sheet mesh, refuse rather than lie
        raise ValueError("as many points as facets: per-vertex colours would be bound per face")
    if fcmesh.COLOR_PROPERTY not in obj.PropertiesList:
        obj.addProperty("App::PropertyColorList", fcmesh.COLOR_PROPERTY, "Display",
                        "Per-vertex colours (safe-zone margin), shown when Coloring is on")
    c = np.clip(rgb, 0.0, 1.0)
    setattr(obj, fcmesh.COLOR_PROPERTY, list(zip(c[:, 0].tolist(), c[:, 1].tolist(),
                                                 c[:, 2].tolist())))
    fcmesh.refresh_coloring(obj)


# ------------------------------------------------------------------------------ the proxy

_ZONES = {}    # (SolveStamp, package, rotation, limits json) -> SafeZoneMap: the pair shares one


def _limits(text):
    if not text:
        return None
    from ImoldWorkbench.Solver.placement import PlacementLimits
    d = json.loads(text)
    if "areal_range" in d:
        d["areal_range"] = tuple(d["areal_range"])
    return PlacementLimits(**d)


def limits_text(limits):
    """JSON of PlacementLimits; "" for the defaults (or None)."""
    from ImoldWorkbench.Solver.placement import PlacementLimits
    if limits is None or limits == PlacementLimits():
        return ""
    from dataclasses import asdict
    return json.dumps({k: (list(v) if isinstance(v, tuple) else v)
                       for k, v in asdict(limits).items()}, sort_keys=True)


def zones_for(setup, package, rotation, limits_json=""):
    """The SafeZoneMap of package/rotation on setup, computed once per solve for the pair."""
    key = (setup.SolveStamp, str(package), float(rotation), limits_json)
    z = _ZONES.get(key)
    if z is None:
        z = safe_zone_map(setup, str(package), float(rotation), _limits(limits_json))
        _ZONES.clear()         # only the last one: a map is (n,) arrays of a whole substrate
        _ZONES[key] = z
    return z


class SafeZoneOverlay(ProxyBase):
    """Proxy of a safe-zone overlay mesh (see the module docstring)."""

    TYPE = object_types.SAFE_ZONE_OVERLAY

    def __init__(self, obj):
        super().__init__(obj)
        self.ensure_properties(obj)

    @staticmethod
    def ensure_properties(obj):
        add_properties(obj, PARAMETERS, RESULTS)
        for name in ("Setup", "Surface"):
            obj.setEditorMode(name, 1)

    def execute(self, obj):
        """A new solve of the setup (or an edited Package / Rotation): copy and colour again."""
        fill(obj)
        from ImoldWorkbench.app.legend import hide_legacy_legend
        hide_legacy_legend(obj)       # a file from before the screen colour bar

    def onDocumentRestored(self, obj):
        self.init_runtime()
        self.ensure_properties(obj)
        restore_hooks.restored(obj)


def is_safe_zone_overlay(obj):
    return object_types.is_of_type(obj, object_types.SAFE_ZONE_OVERLAY)


def overlays_of(setup):
    """{surface: overlay object} of setup ({} if none)."""
    out = {}
    for o in setup.Document.Objects:
        if is_safe_zone_overlay(o) and o.Setup == setup and o.Surface not in out:
            out[str(o.Surface)] = o
    return out


def _source(obj):
    setup = obj.Setup
    if setup is None or not is_forming_setup(setup):
        raise ValueError("safe-zone overlay '%s' has no forming setup (deleted?)" % obj.Label)
    return setup, (setup.SubstrateMesh if obj.Surface == "Substrate" else setup.FormedMesh)


def fill(obj):
    """Copy the overlay's source mesh and colour it by the margins of its Package/Rotation."""
    setup, src = _source(obj)
    if not obj.Package:
        raise ValueError("safe-zone overlay '%s' has no package" % obj.Label)
    zones = zones_for(setup, obj.Package, float(obj.Rotation), obj.Limits)
    V, F = fcmesh.arrays_from_feature(src)
    if len(V) != len(zones.margin):
        raise ValueError("the safe-zone map has %d values for %d points of %s"
                         % (len(zones.margin), len(V), src.Label))
    obj.Mesh = fcmesh.mesh_from_arrays(V, F)      # resets the Placement ...
    obj.Placement = src.Placement                # ... so copy the source's afterwards
    set_vertex_colors(obj, margin_colors(zones.margin))
    obj.PassingFraction = float(np.mean(zones.passes)) if len(zones.passes) else 0.0
    obj.MinMargin = float(np.min(zones.margin)) if len(zones.margin) else 0.0
    obj.MaxMargin = float(np.max(zones.margin)) if len(zones.margin) else 0.0
    obj.ColorScale = COLOR_SCALE
    return zones


# ------------------------------------------------------------------------------ scale

def margin_of_position(t):
    """The margin at scale position t (inverse of scale_position; -1 -> -infinity)."""
    t = np.asarray(t, dtype=float)
    with np.errstate(divide="ignore"):
        return np.where(t >= 0.0, t, t / (1.0 + t))


# ------------------------------------------------------------------------------ public

def show_safe_zones(setup, package, rotation=0.0, limits=None):
    """Show where ``package`` at ``rotation`` (deg) may sit on setup: the overlay pair
    (substrate, formed part) coloured by the safe-zone margin (the colour bar shows the scale while
    they are shown). A second call
    reuses the pair. Returns (substrate overlay, formed overlay). Raises ValueError (setup
    without results, unknown package with close matches); the document is then unchanged."""
    from ImoldWorkbench.app.doc_edit import all_or_nothing
    if not is_forming_setup(setup):
        raise ValueError("%r is not a FormingSetup" % (getattr(setup, "Label", setup),))
    package, rotation = str(package), float(rotation)
    limits_json = limits_text(limits)
    zones_for(setup, package, rotation, limits_json)     # errors before anything is touched
    doc = setup.Document
    with all_or_nothing(doc, "Show safe zones"):
        have = overlays_of(setup)
        out = []
        for surface in SURFACES:
            obj = have.get(surface)
            if obj is None:
                obj = doc.addObject("Mesh::FeaturePython", "SafeZones" + surface)
                SafeZoneOverlay(obj)
                obj.Setup = setup
                obj.Surface = surface
                if FreeCAD.GuiUp:
                    from ImoldWorkbench.viewproviders.view_safe_zone_overlay import ensure_view
                    ensure_view(obj)
            obj.Label = "%s_SafeZones%s" % (setup.Label, surface)
            obj.Package, obj.Rotation, obj.Limits = package, rotation, limits_json
            fill(obj)
            out.append(obj)
        for o in out:
            o.Visibility = True
            # nothing left to compute: a recompute would only copy the same data again
            o.purgeTouched()
    return tuple(out)


def hide_safe_zones(setup):
    """Hide setup's overlay pair (kept, so showing them again is cheap). Returns the
    number of overlays hidden."""
    have = overlays_of(setup)
    from ImoldWorkbench.app.legend import legacy_legend_objects
    for o in have.values():
        for x in [o] + legacy_legend_objects(o):
            x.Visibility = False
    return len(have)


def remove_safe_zones(setup):
    """Delete setup's overlay pair (and old legend objects) from the document; returns how many
    overlays went."""
    have = overlays_of(setup)
    doc = setup.Document
    from ImoldWorkbench.app.legend import legacy_legend_objects
    for o in have.values():
        names = [x.Name for x in legacy_legend_objects(o)]
        doc.removeObject(o.Name)
        for n in names:
            if doc.getObject(n) is not None:
                doc.removeObject(n)
    return len(have)
