"""Old module paths keep working: documents saved by iMold 0.1.0 and scripts written for it.

FreeCAD stores each proxy's module path and class name in the FCStd (Document.xml for document
objects, GuiDocument.xml for view providers) and imports them when the file is opened. 0.1.0's
flat modules were moved into layers (app/, objects/, viewproviders/, ...): this module maps the
old paths to the new ones through a ``sys.meta_path`` finder (the approach of FEM's
femtools/migrate_app.py), installed when the ImoldWorkbench package is imported. A reopened
object gets the new class; saved again, the file names the new path. It imports nothing of the
project until an old name is asked for. A property whose meaning changed is migrated by its
proxy when the file is opened, keyed on the proxy's saved state version (a Trace's Edges,
0-based before version 2: objects/trace_edges.py).
"""

import importlib
import importlib.abc
import importlib.machinery
import sys
import types

# (old module, name) -> new module, for every proxy class a 0.1.0 file can name. View providers
# are listed by name so that a console session never imports a GUI module by a broad search.
MOVED_CLASSES = {
    ("ImoldWorkbench.forming_setup", "FormingSetup"): "ImoldWorkbench.objects.forming_setup",
    ("ImoldWorkbench.trace", "Trace"): "ImoldWorkbench.objects.trace",
    ("ImoldWorkbench.trace", "InkRecord"): "ImoldWorkbench.objects.ink",
    ("ImoldWorkbench.trace", "Report"): "ImoldWorkbench.objects.report",
    ("ImoldWorkbench.api_calibration", "ResidualMap"): "ImoldWorkbench.objects.residual_map",
    ("ImoldWorkbench.api_calibration", "ViewProviderResidualMap"):
        "ImoldWorkbench.viewproviders.view_residual_map",
    ("ImoldWorkbench.view_forming_setup", "ViewProviderFormingSetup"):
        "ImoldWorkbench.viewproviders.view_forming_setup",
    ("ImoldWorkbench.trace_view", "ViewProviderTrace"): "ImoldWorkbench.viewproviders.view_trace",
}

# 0.1.0 module -> the modules its other names now live in (searched in order), for scripts.
OLD_MODULES = {
    "ImoldWorkbench.forming_setup": ["ImoldWorkbench.objects.forming_setup",
                                     "ImoldWorkbench.objects.forming_setup_parameters",
                                     "ImoldWorkbench.app.mold_shape"],
    "ImoldWorkbench.trace": ["ImoldWorkbench.objects.trace", "ImoldWorkbench.objects.ink",
                             "ImoldWorkbench.objects.report", "ImoldWorkbench.objects.design_check",
                             "ImoldWorkbench.objects.substrate_sketch",
                             "ImoldWorkbench.app.sketch_geometry"],
    "ImoldWorkbench.view_forming_setup": [],
    "ImoldWorkbench.trace_view": [],
    "ImoldWorkbench.freecad_env": ["ImoldWorkbench.app.freecad_env"],
    "ImoldWorkbench.fcmesh": ["ImoldWorkbench.app.fcmesh"],
    "ImoldWorkbench.doc_edit": ["ImoldWorkbench.app.doc_edit"],
    "ImoldWorkbench.legend": ["ImoldWorkbench.app.legend"],
    "ImoldWorkbench.materials": ["ImoldWorkbench.app.materials"],
    "ImoldWorkbench.gui_progress": ["ImoldWorkbench.app.progress"],
    "ImoldWorkbench.calibration_kit": ["ImoldWorkbench.app.calibration_kit"],
    "ImoldWorkbench.calibration_io": ["ImoldWorkbench.app.calibration_io"],
    "ImoldWorkbench.tessellation": ["ImoldWorkbench.app.tessellation"],
    "ImoldWorkbench.cli_check": ["ImoldWorkbench.cli.check_command"],
    "ImoldWorkbench.cli_calibrate": ["ImoldWorkbench.cli.calibrate_command"],
}

# Modules that still exist and delegate unknown names here (module-level __getattr__).
DELEGATING_MODULES = {"ImoldWorkbench.api_calibration": []}


def moved_attribute(old_module, name):
    """The object an old module path's ``name`` refers to now; AttributeError if none."""
    if name.startswith("__"):
        raise AttributeError(name)
    new = MOVED_CLASSES.get((old_module, name))
    if new is not None:
        return getattr(importlib.import_module(new), name)
    for mod_name in OLD_MODULES.get(old_module, DELEGATING_MODULES.get(old_module, [])):
        mod = importlib.import_module(mod_name)
        if hasattr(mod, name):
            return getattr(mod, name)
    raise AttributeError("module %r has no attribute %r (iMold 0.2 moved the contents of its "
                         "0.1.0 modules: see ImoldWorkbench.migrate)" % (old_module, name))


class _OldModule(types.ModuleType):
    """Stands in for a 0.1.0 module: every name resolves through moved_attribute."""

    def __getattr__(self, name):
        return moved_attribute(self.__name__, name)


class _OldModuleFinder(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Finds the 0.1.0 module paths (only those; everything else is left to the normal finders,
    which come first)."""

    def find_spec(self, fullname, path=None, target=None):
        if fullname in OLD_MODULES:
            return importlib.machinery.ModuleSpec(fullname, self)
        return None

    def create_module(self, spec):
        return _OldModule(spec.name)

    def exec_module(self, module):
        return None


def install():
    """Append the finder to sys.meta_path once (idempotent)."""
    if not any(isinstance(f, _OldModuleFinder) for f in sys.meta_path):
        sys.meta_path.append(_OldModuleFinder())
