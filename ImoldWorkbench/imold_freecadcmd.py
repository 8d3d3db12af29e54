"""Run the iMold CLI under FreeCAD's console: the exact command line is

    freecadcmd /path/to/ImoldWorkbench/imold_freecadcmd.py -- map MOLD.step --out design.FCStd

Why this file (checked on freecadcmd 0.20.2 and 1.0):
* freecadcmd 0.20.2 does not exec a .py argument: it adds the file's folder to sys.path and
  *imports* it as a module named after the file (also under its package's name: handled). A file named __main__.py is therefore never run (the
  name resolves to the interpreter's existing __main__), hence this distinct name, and the
  work happens at import time when the module is imported under that top-level name.
* Words after the script that start with "-" are rejected as unknown freecadcmd options unless
  they follow a literal "--"; everything after "--" reaches sys.argv verbatim. freecadcmd would
  afterwards try to open those words as documents, so this module ends the process with
  sys.exit(code), which freecadcmd propagates as its exit status.
"""

import os
import sys


def _arguments(argv):
    args = list(argv[1:])
    if "--" in args:
        args = args[args.index("--") + 1:]
    return args


def _use_this_checkout():
    """Make this checkout's ImoldWorkbench importable. If FreeCAD already sees it through the
    user Mod folder (a link to this repo), keep that path: Debian's FreeCAD 0.20.2 only
    restores document objects whose module lives in a Mod folder."""
    import importlib.util
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    spec = importlib.util.find_spec("ImoldWorkbench")
    if spec is not None and spec.origin and os.path.realpath(
            os.path.dirname(os.path.dirname(spec.origin))) == os.path.realpath(root):
        return
    sys.path.insert(0, root)


# freecadcmd imports this file as a module of its name (0.20.2: "imold_freecadcmd"; 1.0 may
# import it as a member of the package around it); run as a script it is __main__. Otherwise
# freecadcmd would go on to open the CLI's words as documents and exit 0.
if __name__ == "__main__" or __name__.split(".")[-1] == "imold_freecadcmd":
    _use_this_checkout()
    try:
        from ImoldWorkbench.cli import exit_process, main
    except KeyboardInterrupt:     # Ctrl-C while the modules load: no traceback
        print("imold: interrupted", file=sys.stderr, flush=True)
        os._exit(130)
    exit_process(main(_arguments(sys.argv), prog="freecadcmd ImoldWorkbench/imold_freecadcmd.py --"))
