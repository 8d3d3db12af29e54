"""gmsh in a forked child process, so that a gmsh crash (Debian's gmsh 4.8 ends the whole process
with C++ ``terminate`` on some shells) becomes a TessellationError instead of the end of FreeCAD.

POSIX only (``os.fork``); elsewhere the caller runs gmsh in its own process. The child inherits
the loaded gmsh library and the .brep on disk, runs one function, pickles its result into a file
of the work folder and leaves with ``os._exit`` (no Python or Qt clean-up runs in it). gmsh's
terminal output goes to a log file there, so the last error before a crash can be reported.
Measured overhead: 3-9 ms per fork (a 140 MB FreeCAD process); mesh_shell on car_panel at
0.9 mm (95.6k triangles) took 3.05 s isolated against 3.04 s in-process (min of 3 each).
"""

import os
import pickle
import re
import signal
import sys
import warnings

from ImoldWorkbench.app.mold_analysis import TessellationError

LOG_NAME = "gmsh_log.txt"
RESULT_NAME = "gmsh_result.pickle"
_MESHING = re.compile(r"Meshing (curve|surface) (\d+)\b")
# the child's exit codes: 0 result written, 3 a Python exception written
_EXIT_ERROR = 3


class GmshCrashed(TessellationError):
    """The meshing child process died (a crash inside gmsh) instead of returning. ``entity``:
    (dimension, gmsh tag) of the curve (1) or surface (2) being meshed then, or None; gmsh tags
    follow the order of the shell's Edges / Faces (1-based)."""

    def __init__(self, message, entity=None):
        super().__init__(message)
        self.entity = entity


def available():
    """True where gmsh can be isolated in a child (POSIX fork) and IMOLD_GMSH_IN_PROCESS is
    unset (set it to 1 to mesh in this process, e.g. under a debugger)."""
    return hasattr(os, "fork") and not os.environ.get("IMOLD_GMSH_IN_PROCESS")


def _die_with_parent():
    """Linux: the child gets SIGKILL when the thread that forked it ends (the process exits
    after an interrupt while gmsh still runs): no orphaned mesher."""
    try:
        import ctypes
        ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGKILL))   # PR_SET_PDEATHSIG
    except Exception:
        pass


def _child(fn, workdir):
    code = _EXIT_ERROR
    try:
        import faulthandler
        faulthandler.disable()       # a crash here is the parent's to report, not a traceback
        signal.signal(signal.SIGINT, signal.SIG_DFL)    # Ctrl-C ends the child at once
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        _die_with_parent()
        log = os.open(os.path.join(workdir, LOG_NAME), os.O_WRONLY | os.O_CREAT | os.O_TRUNC,
                      0o600)
        os.dup2(log, 1)
        os.dup2(log, 2)
        try:
            payload, code = ("ok", fn()), 0
        except BaseException as exc:
            payload = ("error", isinstance(exc, TessellationError), " ".join(str(exc).split()))
        with open(os.path.join(workdir, RESULT_NAME), "wb") as fh:
            pickle.dump(payload, fh, protocol=4)
    except BaseException:
        code = _EXIT_ERROR + 1
    finally:
        os._exit(code)


def _log_lines(workdir):
    try:
        with open(os.path.join(workdir, LOG_NAME), errors="replace") as fh:
            return [" ".join(s.split()) for s in fh]
    except OSError:
        return []


def last_errors(lines, count=3):
    """The last ``count`` error lines of gmsh's log lines (list of str, may be empty)."""
    keep = [s for s in lines if s.startswith("Error")] or \
        [s for s in lines if s.startswith("terminate")]
    return keep[-count:]


def last_entity(lines):
    """(dimension 1 or 2, gmsh tag) of the last curve or surface gmsh began to mesh, or None."""
    for s in reversed(lines):
        m = _MESHING.search(s)
        if m:
            return (1 if m.group(1) == "curve" else 2), int(m.group(2))
    return None


def run_isolated(fn, workdir, what="gmsh"):
    """fn() run in a forked child; returns its (picklable) result.

    A Python exception in the child is raised here (a TessellationError as itself, anything
    else as a TessellationError naming its type's message). A child that crashes (a signal, e.g.
    SIGABRT from C++ terminate, or SIGSEGV) raises TessellationError with gmsh's last error
    lines (GmshCrashed); SIGINT raises KeyboardInterrupt. Call it from a worker thread: the wait
    blocks (the main thread keeps answering signals).
    """
    sys.stdout.flush()
    sys.stderr.flush()
    path = os.path.join(workdir, RESULT_NAME)
    if os.path.exists(path):
        os.unlink(path)           # a result is only ever this child's
    with warnings.catch_warnings():
        # Python >= 3.12 warns on fork in a threaded process (FreeCAD's GUI): the child runs only
        # gmsh and numpy on memory no other thread of this process holds locks on, then _exit
        warnings.simplefilter("ignore", DeprecationWarning)
        pid = os.fork()
    if pid == 0:      # pragma: no cover (the child never returns)
        _child(fn, workdir)
    status = _wait(pid)
    reason = None
    if status is not None and os.WIFSIGNALED(status):
        sig = os.WTERMSIG(status)
        if sig == signal.SIGINT:
            raise KeyboardInterrupt("SIGINT")
        try:
            reason = signal.Signals(sig).name
        except ValueError:
            reason = "signal %d" % sig
    else:
        try:
            with open(path, "rb") as fh:
                payload = pickle.load(fh)
        except (OSError, EOFError, pickle.UnpicklingError):
            # e.g. FreeCAD's SIGSEGV handler, which ends the process with status 1
            reason = "exit status %s, no result" % (
                os.WEXITSTATUS(status) if status is not None else "unknown")
    if reason is not None:
        lines = _log_lines(workdir)
        errors = last_errors(lines)
        raise GmshCrashed("%s crashed (%s) meshing the formed shell%s" % (
            what, reason, ": " + "; ".join(errors) if errors else ""), last_entity(lines))
    if payload[0] == "ok":
        return payload[1]
    _, is_tess, message = payload
    raise TessellationError(message if is_tess else "%s failed: %s" % (what, message))


def _wait(pid):
    """Blocking waitpid(pid) (retried on EINTR; the GIL is released meanwhile); the status, or
    None when the child was reaped elsewhere (SIGCHLD ignored)."""
    try:
        return os.waitpid(pid, 0)[1]
    except ChildProcessError:
        return None
