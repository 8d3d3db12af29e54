# iMold: GUI-side initialisation (runs only when the FreeCAD GUI starts).
#
# FreeCAD 0.20 exec()s this file inside a function of its own start-up module, without
# __file__. Two consequences shape this file:
#  * the addon folder is found from the code object's file name (FreeCAD compiles the file
#    under its real path), with fall-backs to sys.path and the user Mod folder;
#  * names defined at this file's top level are NOT visible inside functions, methods or
#    class bodies defined here, so methods import what they need themselves and the icon path
#    is attached to the class after it is defined.

import inspect as _imold_inspect
import os as _imold_os
import sys as _imold_sys

import FreeCAD
import FreeCADGui

_imold_dir = None
try:
    _imold_dir = _imold_os.path.dirname(_imold_os.path.normpath(_imold_os.path.abspath(__file__)))
    FreeCAD.Console.PrintLog("iMold: addon folder from __file__\n")
except NameError:
    _imold_frame = _imold_inspect.currentframe()
    _imold_cand = _imold_frame.f_code.co_filename if _imold_frame is not None else ""
    if _imold_os.path.isfile(_imold_cand):
        _imold_dir = _imold_os.path.dirname(_imold_os.path.normpath(_imold_os.path.abspath(_imold_cand)))
    del _imold_frame, _imold_cand
if _imold_dir is None or not _imold_os.path.isfile(
        _imold_os.path.join(_imold_dir, "ImoldWorkbench", "__init__.py")):
    _imold_dir = None
    for _imold_p in [_imold_os.path.join(FreeCAD.getUserAppDataDir(), "Mod", "iMold")] + _imold_sys.path:
        if _imold_os.path.isfile(_imold_os.path.join(_imold_p, "ImoldWorkbench", "__init__.py")) \
                and _imold_os.path.isfile(_imold_os.path.join(_imold_p, "InitGui.py")):
            _imold_dir = _imold_os.path.abspath(_imold_p)
            break
if _imold_dir is None:
    FreeCAD.Console.PrintError("iMold: cannot find the addon folder (ImoldWorkbench package); "
                               "the workbench is not registered.\n")
else:
    if _imold_dir not in _imold_sys.path:
        _imold_sys.path.append(_imold_dir)

    # Reopened documents get their view providers, colours and visibility from one restore hook,
    # registered at GUI start (a user may open a design before activating the workbench).
    try:
        from ImoldWorkbench.viewproviders import restore_hook as _imold_restore_hook
        _imold_restore_hook.install()
    except Exception as _imold_exc:
        FreeCAD.Console.PrintError("iMold: restore hook not installed: %s\n" % _imold_exc)

    # Edit > Preferences > iMold, present before the workbench is first activated.
    try:
        from ImoldWorkbench.gui import preferences_page as _imold_preferences_page
        _imold_preferences_page.register()
    except Exception as _imold_exc:
        FreeCAD.Console.PrintError("iMold: preference page not registered: %s\n" % _imold_exc)

    # A forming setup's recompute shows its stages, keeps the window painting and answers Esc,
    # also before the workbench is first activated (modules are preloaded only on activation).
    try:
        from ImoldWorkbench.gui import recompute_feedback as _imold_recompute_feedback
        _imold_recompute_feedback.install(preload=False)
    except Exception as _imold_exc:
        FreeCAD.Console.PrintError("iMold: recompute feedback not installed: %s\n" % _imold_exc)

    class ImoldWorkbench(FreeCADGui.Workbench):
        """iMold: in-mold electronics (forming map between the formed part and the flat substrate)."""

        MenuText = "iMold"
        ToolTip = ("In-mold electronics: map a thermoforming mold to its flat printed substrate "
                   "and show stretch and thinning")
        Icon = ""  # set right below: a class body cannot see this file's top-level names

        def Initialize(self):
            from ImoldWorkbench.Commands import setup_workbench
            setup_workbench(self)

        def Activated(self):
            pass

        def Deactivated(self):
            pass

        def GetClassName(self):
            return "Gui::PythonWorkbench"

    ImoldWorkbench.Icon = _imold_os.path.join(_imold_dir, "ImoldWorkbench", "Resources", "icons",
                                              "iMold.svg")
    FreeCADGui.addWorkbench(ImoldWorkbench())
