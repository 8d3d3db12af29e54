"""Where may a rigid part sit on a forming setup: the per-component check and the safe-zone map
of a package, as queries on the setup's stored forming map (no document change).

A package is a footprint name of the library (app/footprint_library: shipped, user, parametric
or KiCad id) or a Footprint; positions are sheet coordinates (mm, the substrate's (u, v)),
rotations degrees counter-clockwise. Limits: Solver.placement.PlacementLimits; by default those a
new Component of that package gets (app/component_shapes.limit_defaults: the rigid-part
defaults, preferences and material, or the printed-electrode limits of a touch pad).
"""

from ImoldWorkbench.app import component_shapes
from ImoldWorkbench.app.footprint_library import footprint as library_footprint
from ImoldWorkbench.objects.component_geometry import material_record
from ImoldWorkbench.objects.stored_map import get_forming_map
from ImoldWorkbench.Solver.footprint import Footprint
from ImoldWorkbench.Solver.placement import check_component
from ImoldWorkbench.Solver.safe_zones import safe_zone_map as _safe_zone_map


def _footprint(package):
    return package if isinstance(package, Footprint) else library_footprint(str(package))


def _default_limits(setup, fp):
    return component_shapes.limits_from_values(
        component_shapes.limit_defaults(material_record(setup), fp))


def check_placement(setup, package, position=(0.0, 0.0), rotation=0.0, limits=None):
    """ComponentCheck (status PASS/FAIL/ERROR, reasons, values) of package with its centre at
    position (x, y) mm on setup's sheet. Raises ValueError for a setup without results or an
    unknown package (close matches named)."""
    x, y = (float(c) for c in position)
    fp = _footprint(package)
    return check_component(get_forming_map(setup), fp, x, y, float(rotation),
                           limits or _default_limits(setup, fp))


def safe_zone_map(setup, package, rotation=0.0, limits=None):
    """SafeZoneMap of package at rotation over setup's substrate: per substrate vertex (the
    SubstrateMesh's points, in order) ``passes`` (n,) and ``margin`` (n,) (>= 0 passes), and
    the rule values."""
    fp = _footprint(package)
    return _safe_zone_map(get_forming_map(setup), fp, float(rotation),
                          limits or _default_limits(setup, fp))
