"""Headless command line: ``python -m ImoldWorkbench <command> ...``.

    python -m ImoldWorkbench map MOLD.step --out design.FCStd [--alpha A] [--mesh-size MM]
        [--boundary clamped|free] [--margin MM | --sheet WxH] [--json summary.json]
    python -m ImoldWorkbench check design.FCStd [--json report.json]
    python -m ImoldWorkbench calibrate | calibration-kit ...
    python -m ImoldWorkbench export design.FCStd --out FOLDER [--formats dxf,gbr,...]
        [--json manifest.json] [--refuse-failing]
    python -m ImoldWorkbench info design.FCStd [--json out.json]

Exit codes (cli.common): 0 success; 1 the design fails its checks; 2 bad input (one line on
stderr: missing/corrupt/damaged file, no solid, undercut, alpha outside [0, 1], ...); 3 an output
could not be written; 4 unexpected failure; 130 interrupted (SIGINT/SIGTERM). Input files are
only read; outputs are written atomically (ImoldWorkbench.app.atomic_write).

Under FreeCAD's own console (options must follow a literal ``--``, see imold_freecadcmd.py):

    freecadcmd /path/to/ImoldWorkbench/imold_freecadcmd.py -- map MOLD.step --out design.FCStd

Subcommand registry: each module named in SUBCOMMAND_MODULES has
``add_parser(subparsers) -> argparse.ArgumentParser`` and ``run(args) -> int``; shared checks
and InputError are in ImoldWorkbench.cli.common.
"""

import argparse
import importlib
import os
import signal
import sys
import threading

from ImoldWorkbench.app import interrupts
from ImoldWorkbench.app.atomic_write import WriteError

from ImoldWorkbench.cli.common import (EXIT_BAD_INPUT, EXIT_INTERNAL, EXIT_INTERRUPTED,
                                       EXIT_WRITE_FAILED, InputError, one_line)

SUBCOMMAND_MODULES = ["ImoldWorkbench.cli.map_command", "ImoldWorkbench.cli.check_command",
                      "ImoldWorkbench.cli.calibrate_command", "ImoldWorkbench.cli.export_command",
                      "ImoldWorkbench.cli.info_command"]


PROG = "python -m ImoldWorkbench"


def build_parser(prog=PROG):
    parser = argparse.ArgumentParser(prog=prog,
                                     description="iMold headless tools (FreeCAD in-mold electronics)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    entries = [importlib.import_module(m) for m in SUBCOMMAND_MODULES]
    for entry in entries:
        before = set(sub.choices)
        p = entry.add_parser(sub)
        new = [sub.choices[n] for n in sub.choices if n not in before]
        for q in ([p] if p is not None else []) + new:
            q.set_defaults(_imold_run=entry.run)
    return parser


class _Interruptible:
    """SIGINT and SIGTERM raise KeyboardInterrupt in the main thread and are noted in
    app.interrupts (FreeCAD's C++ may swallow the exception), so an interrupted run cleans up
    (no partial outputs, no temporaries) and says so. Only the first signal raises: a second
    one (Ctrl-C twice, SIGTERM after SIGINT) would cut the clean-up of the first short; nor
    does one that comes while the outputs are being moved into place or after they are (the
    run is done then). A SIGINT ignored by the caller (a background job) stays ignored. The
    previous handlers are restored on exit and the run's requests forgotten."""

    def __enter__(self):
        self.saved = {}
        interrupts.reset()
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                if signal.getsignal(sig) is not signal.SIG_IGN:
                    self.saved[sig] = signal.signal(sig, self._raise)
        # A signal that lands in a weakref callback or __del__ (e.g. importlib's module-lock
        # clean-up) cannot propagate: Python would print "Exception ignored" with a traceback.
        # The request is noted (app.interrupts), so the writer still refuses and the run still
        # ends "interrupted": say nothing there.
        self.saved_hook = sys.unraisablehook
        previous = self.saved_hook

        def hook(unraisable):
            if isinstance(unraisable.exc_value, KeyboardInterrupt) and interrupts.requested():
                return
            previous(unraisable)
        sys.unraisablehook = hook
        return self

    @staticmethod
    def _raise(signum, frame):
        name = signal.Signals(signum).name
        if interrupts.request(name):
            raise KeyboardInterrupt(name)

    def __exit__(self, *exc):
        sys.unraisablehook = self.saved_hook
        for sig, handler in self.saved.items():
            signal.signal(sig, handler)
        interrupts.reset()     # the requests were this run's: a later write in-process proceeds
        return False


def main(argv=None, prog=PROG):
    """Run the CLI; returns the exit code (never raises for bad input). ``prog`` is the command
    named in usage messages (the freecadcmd runner passes its own)."""
    if hasattr(signal, "SIGXFSZ") and threading.current_thread() is threading.main_thread():
        # Python ignores it at start, freecadcmd 1.0's embedded Python does not: a write past a
        # file-size limit must be an error (exit 3), not death by signal
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    try:
        parser = build_parser(prog)
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse: usage errors are exit 2, --help is 0
        return int(exc.code or 0)
    except KeyboardInterrupt:  # Ctrl-C before the run began: nothing was written
        return _interrupted("imold", "SIGINT")
    with _Interruptible():     # also around the error reports: a second Ctrl-C lands here
        return _run(args)


def _interrupted(prog, why):
    print("%s: interrupted%s (outputs are written all or nothing: none was left half "
          "written)" % (prog, " by %s" % why if why in ("SIGINT", "SIGTERM") else ""),
          file=sys.stderr)
    return EXIT_INTERRUPTED


def _run(args):
    prog = "imold %s" % args.command
    try:
        code = int(args._imold_run(args))
    except KeyboardInterrupt as exc:
        return _interrupted(prog, str(exc))
    except Exception as exc:
        if interrupts.requested() and not interrupts.placed():
            # an interrupt FreeCAD swallowed made the run fail (a module half loaded, an object
            # not restored): report the interrupt, not its consequence
            return _interrupted(prog, interrupts.requested())
        if isinstance(exc, InputError):
            print("%s: error: %s" % (prog, one_line(exc)), file=sys.stderr)
            return EXIT_BAD_INPUT
        if isinstance(exc, WriteError):
            print("%s: error: %s" % (prog, one_line(exc)), file=sys.stderr)
            return EXIT_WRITE_FAILED
        # unexpected: one line plus the type (IMOLD_DEBUG=1: traceback)
        if os.environ.get("IMOLD_DEBUG"):
            import traceback
            traceback.print_exc()
        print("%s: failed: %s: %s" % (prog, type(exc).__name__, one_line(exc)), file=sys.stderr)
        return EXIT_INTERNAL
    if interrupts.requested() and not interrupts.placed():
        return _interrupted(prog, interrupts.requested())    # swallowed, nothing written
    return code


def exit_process(code):
    """End the process with code. After an interrupt, leave at once (streams flushed): a meshing
    thread may still be inside gmsh, and an interrupt that FreeCAD's start-up code saw would make
    Python end by SIGINT instead of with the documented code. Otherwise the run is done: a late
    SIGINT/SIGTERM no longer changes its outcome (Python would die by the signal while it shuts
    FreeCAD down)."""
    if code == EXIT_INTERRUPTED:
        _flush_streams()
        os._exit(code)
    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, signal.SIG_IGN)
    # freecadcmd 1.0 ends the process on SystemExit without Python's own clean-up: what is
    # still buffered (the summary, when stdout is a pipe) would be lost
    _flush_streams()
    sys.exit(code)


def _flush_streams():
    """Flush stdout and stderr where they exist and are open (a closed stdout is None)."""
    for stream in (sys.stdout, sys.stderr):
        try:
            if stream is not None:
                stream.flush()
        except ValueError:                # closed: nothing more can reach it
            pass
        except OSError:
            # full or broken (reported already): what is still buffered goes to /dev/null, or
            # Python's own flush at exit fails again and ends the process with status 120
            try:
                null = os.open(os.devnull, os.O_WRONLY)
                os.dup2(null, stream.fileno())
                os.close(null)
                stream.flush()
            except (OSError, ValueError):
                pass
