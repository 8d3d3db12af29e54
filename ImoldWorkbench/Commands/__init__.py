"""iMold GUI commands (thin: they call ImoldWorkbench.api through FreeCADGui.doCommand).

Imported only by InitGui.py's workbench (GUI up). Nothing here computes anything: the work
happens in the layers below so that FreeCADCmd and `python -m ImoldWorkbench` behave the same.
One module per feature (cmd_forming_setup, cmd_trace, cmd_calibration, cmd_component,
cmd_nets, cmd_print); each
feature's command group loads on its own, so one broken feature never takes the workbench down.
"""

import FreeCAD

# Command names as FreeCAD sees them (FreeCADGui.runCommand(name)).
CMD_NEW_SETUP = "Imold_NewFormingSetup"
CMD_EDIT_SETUP = "Imold_EditFormingSetup"

TOOLBAR = [CMD_NEW_SETUP, CMD_EDIT_SETUP]
MENU = [CMD_NEW_SETUP, CMD_EDIT_SETUP]


def register_commands():
    """Register every iMold command once (FreeCAD keeps commands for the session)."""
    from ImoldWorkbench.Commands import cmd_forming_setup
    from ImoldWorkbench.gui.command_registry import add_commands
    add_commands(((CMD_NEW_SETUP, cmd_forming_setup.NewFormingSetup()),
                  (CMD_EDIT_SETUP, cmd_forming_setup.EditFormingSetup())))


def _optional_command_groups():
    """(toolbar title, command names) of the later-issue command modules that load.

    A module that fails to import is reported and skipped, so one broken feature never takes
    the whole workbench (and "New forming setup") down with it.
    """
    groups = []
    for title, modname in (("iMold traces", "ImoldWorkbench.Commands.cmd_trace"),
                           ("iMold calibration", "ImoldWorkbench.Commands.cmd_calibration"),
                           ("iMold components", "ImoldWorkbench.Commands.cmd_component"),
                           ("iMold nets", "ImoldWorkbench.Commands.cmd_nets"),
                           ("iMold print", "ImoldWorkbench.Commands.cmd_print")):
        try:
            import importlib
            mod = importlib.import_module(modname)
            mod.register_commands()
            groups.append((title, list(mod.COMMAND_NAMES)))
        except Exception as exc:
            FreeCAD.Console.PrintError("iMold: commands of %s not loaded: %s\n" % (modname, exc))
    return groups


def setup_workbench(workbench):
    """Called from the workbench's Initialize(): commands, toolbars and menu."""
    register_commands()
    workbench.appendToolbar("iMold", TOOLBAR)
    menu = list(MENU)
    for title, names in _optional_command_groups():
        workbench.appendToolbar(title, names)
        menu += ["Separator"] + names
    workbench.appendMenu("iMold", menu)
    from ImoldWorkbench.gui import tree_refresh
    tree_refresh.install()      # setups regroup their children after Undo / Redo
    FreeCAD.Console.PrintLog("iMold workbench initialised\n")
