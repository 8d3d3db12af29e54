"""iMold scripting API: the facade scripts and macros use (like Draft's make_* or ObjectsFem).

    import FreeCAD
    import ImoldWorkbench.api as imold
    setup = imold.make_forming_setup(doc, doc.getObject("Mold"), alpha=0.2143, mesh_size=4)
    doc.recompute()
    fmap = imold.get_forming_map(setup)      # ImoldWorkbench.Solver.FormingMap
    fmap.to_3d([[10.0, 5.0]])

``material="PETG"`` picks a library material (see ``materials()``): Alpha follows it unless an
explicit alpha is given, which switches Material to "Custom". Parameters not given come from the
preferences (Edit > Preferences > iMold: DefaultMaterial, MeshSize, Margin, AdaptiveMesh; see
ImoldWorkbench.app.preferences), then from the built-in defaults.
Property names may be given as on the object (``Alpha``, ``MeshSize``) or in snake case
(``alpha``, ``mesh_size``). Lengths are mm (numbers, Quantities or strings like "20 mm").
make_forming_setup does not recompute: call ``doc.recompute()`` (the GUI command does).

Everything here is re-exported from the layers below (document objects in
ImoldWorkbench.objects, calibration in ImoldWorkbench.api_calibration); new features add their
make_* functions here.
"""

from ImoldWorkbench.app.freecad_env import ensure_freecad

FreeCAD = ensure_freecad()

from ImoldWorkbench.objects import forming_setup as _forming_setup  # noqa: E402
from ImoldWorkbench.objects.forming_setup import setup_summary  # noqa: E402
from ImoldWorkbench.objects.stored_map import (get_forming_map, is_forming_setup,  # noqa: E402
                                               map_from_meshes)
from ImoldWorkbench.objects.forming_setup_parameters import (normalise_name,  # noqa: E402
                                                             normalise_properties)
from ImoldWorkbench.objects.ink import make_ink  # noqa: E402
from ImoldWorkbench.objects.substrate_sketch import make_substrate_sketch  # noqa: E402
from ImoldWorkbench.objects.trace import (make_trace, make_trace_2d, make_trace_on_part,  # noqa: E402
                                          remove_trace)
from ImoldWorkbench.objects.design_check import check, summary_text  # noqa: E402
from ImoldWorkbench.app.sketch_geometry import sketch_polyline  # noqa: E402
from ImoldWorkbench.app.footprint_library import (footprint, footprint_names,  # noqa: E402
                                                  import_kicad_footprint)
from ImoldWorkbench.objects.placement_queries import check_placement, safe_zone_map  # noqa: E402
from ImoldWorkbench.objects.component import (make_component, place_components,  # noqa: E402
                                              remove_component, suggest_placement)
from ImoldWorkbench.objects.net import make_net, remove_net  # noqa: E402
from ImoldWorkbench.objects.netlist_import import import_kicad_netlist  # noqa: E402
from ImoldWorkbench.objects.routing import route, route_net  # noqa: E402
from ImoldWorkbench.objects.route_order import route_nets, routing_order  # noqa: E402
from ImoldWorkbench.objects.print_layer import make_print_layer  # noqa: E402
from ImoldWorkbench.objects.export import export  # noqa: E402
from ImoldWorkbench.objects.safe_zone_overlay import hide_safe_zones, show_safe_zones  # noqa: E402
from ImoldWorkbench.api_calibration import (CalibrationError, calibrate,  # noqa: E402
                                            formed_surface, make_calibration_mold,
                                            make_print_pattern, materials, objective_svg,
                                            save_material, show_residuals)
from ImoldWorkbench.app import preferences  # noqa: E402


def make_forming_setup(doc, mold_obj, name="FormingSetup", **properties):
    """A new FormingSetup on mold_obj (objects.forming_setup.make_forming_setup): every
    parameter not given (any spelling: ``mesh_size`` or ``MeshSize``) takes the preference,
    then the built-in default. Raises ValueError for a bad value or a bad preference (named),
    TypeError for an unknown name; the document is untouched then."""
    given = {normalise_name(k) for k in properties}
    for key, v in preferences.setup_defaults().items():
        if key not in given:
            properties[key] = v
    return _forming_setup.make_forming_setup(doc, mold_obj, name, **properties)

__all__ = ["make_forming_setup", "get_forming_map", "map_from_meshes", "setup_summary",
           "is_forming_setup", "normalise_properties", "make_ink", "make_substrate_sketch",
           "make_trace", "make_trace_on_part", "remove_trace", "sketch_polyline", "check",
           "summary_text", "make_calibration_mold", "make_print_pattern", "calibrate",
           "formed_surface", "materials", "save_material", "show_residuals", "objective_svg",
           "CalibrationError", "import_kicad_footprint", "footprint", "footprint_names",
           "check_placement", "safe_zone_map", "make_component", "remove_component",
           "suggest_placement", "make_net", "remove_net", "import_kicad_netlist", "route",
           "route_net", "route_nets", "routing_order", "make_trace_2d", "place_components",
           "show_safe_zones", "hide_safe_zones", "make_print_layer", "export", "preferences"]
