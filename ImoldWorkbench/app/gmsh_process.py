"""gmsh in a child process, so that a gmsh crash (Debian's gmsh 4.8 ends the whole process with
C++ ``terminate`` on some shells) becomes a TessellationError instead of the end of FreeCAD, and
a cancelled mesh can be stopped at once.

The child is a fresh interpreter of this Python (app.gmsh_child), not a fork: forking a threaded
process (FreeCAD's GUI, OpenMP) deadlocked the child under FreeCAD 1.0. It reads the .brep the
parent wrote, answers through a pipe (so a file-size limit of the parent does not cut the answer
short) and its gmsh messages come back on stderr, so the last error before a crash can be
reported. Cost: one interpreter start with numpy and gmsh, about 0.2 s (measured in
bench/RESULTS_molds.md); in the GUI spare children are started after each mesh, imports done,
so the next recompute does not wait for them, and `map` starts its children first (prestart).
Several children can share one shell's batches of surfaces (run_tasks, worker_count,
app.gmsh_session.surface_batches): the mesh does not depend on how many. Where no Python executable is found (an embedded FreeCAD without one)
the caller meshes in its own process.
"""

import atexit
import importlib.util
import io
import json
import os
import re
import signal
import subprocess
import sys
import threading

from ImoldWorkbench.app.tessellation_errors import TessellationError

_MESHING = re.compile(r"Meshing (curve|surface) (\d+)\b")
_ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
_RUNNING = set()                 # live children (subprocess.Popen), for kill_running()
_RUNNING_LOCK = threading.Lock()
_SPARE = []                      # idle children (GUI, prestart): imports done, waiting for a task
_CHILD_MODULES = ("gmsh", "numpy")   # the child imports them from where this process finds them


class GmshCrashed(TessellationError):
    """The meshing child process died (a crash inside gmsh) instead of returning. ``entity``:
    (dimension, gmsh tag) of the curve (1) or surface (2) being meshed then, or None; gmsh tags
    follow the order of the shell's Edges / Faces (1-based)."""

    def __init__(self, message, entity=None):
        super().__init__(message)
        self.entity = entity


def python_executable():
    """The interpreter to start the child with: this process's Python (FreeCAD's freecadcmd or
    GUI is not one: then the matching pythonX.Y beside sys.base_prefix), or None."""
    exe = sys.executable or ""
    if os.path.basename(exe).startswith("python") and os.access(exe, os.X_OK):
        return exe
    for cand in ("python%d.%d" % sys.version_info[:2], "python%d" % sys.version_info[0]):
        path = os.path.join(sys.base_prefix, "bin", cand)
        if os.access(path, os.X_OK):
            return path
    return None


def available():
    """True where gmsh can run in a child process and IMOLD_GMSH_IN_PROCESS is unset (set it to
    1 to mesh in this process, e.g. under a debugger)."""
    return python_executable() is not None and not os.environ.get("IMOLD_GMSH_IN_PROCESS")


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


def kill_running():
    """Stop every meshing child still running (the user cancelled, or this process exits) and
    the spare; their callers raise TessellationError("... cancelled"). Returns how many
    children were stopped."""
    with _RUNNING_LOCK:
        procs = list(_RUNNING)
    spare = _drop_spare()
    for proc in procs + spare:
        proc.imold_killed = True
        try:
            proc.kill()
        except OSError:
            pass
    for proc in spare:           # nobody else waits for a spare: reap it (no zombie)
        try:
            proc.wait(5)
        except subprocess.TimeoutExpired:
            pass
    return len(procs) + len(spare)


atexit.register(kill_running)


def _drop_spare():
    with _RUNNING_LOCK:
        spare = list(_SPARE)
        del _SPARE[:]
    return spare


def _start_child(exe, paths):
    boot = ("import sys; sys.path.insert(0, %r); from ImoldWorkbench.app.gmsh_child import "
            "main; main(%r)" % (_ROOT, list(paths)))
    proc = subprocess.Popen([exe, "-I", "-c", boot], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=_ROOT,
                            close_fds=True)
    proc.imold_killed = False
    proc.imold_key = (exe, tuple(paths))
    return proc


def _take_child(exe, paths):
    """A spare child if one is alive and was started the same way, else a new one (spares
    that died or were started otherwise are dropped)."""
    while True:
        with _RUNNING_LOCK:
            proc = _SPARE.pop(0) if _SPARE else None
        if proc is None:
            return _start_child(exe, paths)
        if proc.poll() is None and proc.imold_key == (exe, tuple(paths)):
            return proc
        proc.kill()
        proc.wait()


def _keep_spare(exe, paths, count=1):
    """In the GUI, start the next ``count`` children now (the user recomputes again soon); a
    command-line run meshes once, and spares would only take CPU from the solve."""
    try:
        import FreeCAD
        gui = bool(getattr(FreeCAD, "GuiUp", False))
    except ImportError:
        gui = False
    if not gui or os.environ.get("IMOLD_GMSH_NO_SPARE"):
        return
    _add_spares(exe, paths, count)


def _add_spares(exe, paths, count):
    with _RUNNING_LOCK:
        missing = count - len(_SPARE)
    for _ in range(max(0, missing)):
        proc = _start_child(exe, paths)
        with _RUNNING_LOCK:
            _SPARE.append(proc)


def worker_count():
    """How many meshing children mesh one shell: IMOLD_GMSH_WORKERS if set, else the cores
    this process may use, at most 4 (the batches are few; more children only add start-up).
    The mesh does not depend on it (app.gmsh_session.surface_batches)."""
    value = os.environ.get("IMOLD_GMSH_WORKERS", "").strip()
    if value:
        try:
            return max(1, int(value))
        except ValueError:
            raise TessellationError("IMOLD_GMSH_WORKERS must be a whole number >= 1, got %r"
                                    % value)
    try:
        cores = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        cores = os.cpu_count() or 1
    return max(1, min(4, cores))


def prestart(count=None):
    """Start ``count`` (worker_count()) children now, imports done, for a mesh to come (the
    command line's ``map`` calls it first, so their start overlaps the STEP import). Children
    not used are stopped at exit."""
    if not available():
        return 0
    count = worker_count() if count is None else int(count)
    _add_spares(python_executable(), _search_paths(_CHILD_MODULES), count)
    return count


def _search_paths(modules):
    """Folders holding ``modules`` as this process finds them, for the child's sys.path (it
    appends them: its own installation comes first)."""
    out = []
    for name in modules:
        try:
            spec = importlib.util.find_spec(name)
        except (ImportError, ValueError):
            spec = None
        origin = getattr(spec, "origin", None)
        if origin:
            folder = os.path.dirname(origin)
            if os.path.basename(origin) == "__init__.py":
                folder = os.path.dirname(folder)
            out.append(folder)
    return out


def run_task(module, function, kwargs, what="gmsh", paths=()):
    """``module.function(**kwargs)`` in a child interpreter; it returns (arrays dict of numpy
    arrays, meta dict of JSON values), returned here. ``paths``: more folders for the child's
    sys.path (where ``module`` lives, if not in this repository).

    A Python exception in the child is raised here as TessellationError (its message, or "what
    failed: message" when it was not a gmsh/tessellation error). A child that crashes (a signal,
    e.g. SIGABRT from C++ terminate, or SIGSEGV) raises GmshCrashed with gmsh's last error lines
    and the entity it was meshing; SIGINT raises KeyboardInterrupt; a child stopped by
    kill_running() raises TessellationError("... cancelled"). Blocks until the child ends (call
    it from a worker thread where the caller must keep answering).
    """
    return run_tasks(module, function, [kwargs], what, paths)[0]


def run_tasks(module, function, kwargs_list, what="gmsh", paths=()):
    """run_task for each kwargs of ``kwargs_list``, all at once, one child each (spares
    first). Returns their answers in that order. When one child fails, the others are stopped
    and that failure is raised (as run_task would)."""
    exe = python_executable()
    if exe is None:
        raise TessellationError("%s: no Python interpreter to run the meshing process" % what)
    found = _search_paths(_CHILD_MODULES)
    sys.stdout.flush()
    sys.stderr.flush()
    procs, outputs = [], [None] * len(kwargs_list)
    for _ in kwargs_list:
        proc = _take_child(exe, found)
        proc.imold_sibling_failed = False
        procs.append(proc)
        with _RUNNING_LOCK:
            _RUNNING.add(proc)

    def talk(i):
        spec = json.dumps({"module": module, "function": function, "kwargs": kwargs_list[i],
                           "paths": list(paths)})
        try:
            outputs[i] = procs[i].communicate(spec.encode("utf-8"))
        except (OSError, ValueError):
            outputs[i] = (b"", b"")
        if procs[i].returncode != 0:
            for other in procs:            # a failed share fails the mesh: stop the others now
                if other is not procs[i] and other.poll() is None:
                    other.imold_sibling_failed = True
                    try:
                        other.kill()
                    except OSError:
                        pass
    try:
        threads = [threading.Thread(target=talk, args=(i,), daemon=True)
                   for i in range(1, len(procs))]
        for t in threads:
            t.start()
        talk(0)
        for t in threads:
            t.join()
    finally:
        with _RUNNING_LOCK:
            for proc in procs:
                _RUNNING.discard(proc)
        _keep_spare(exe, found, len(procs))
    answers, failures = [], []
    for proc, (out, err) in zip(procs, outputs):
        try:
            answers.append(_answer_of(proc, out, err, what))
        except BaseException as exc:
            failures.append((proc.imold_sibling_failed, exc))
    if failures:
        raise sorted(failures, key=lambda f: f[0])[0][1]   # the cause, not a stopped sibling
    return answers


def _answer_of(proc, out, err, what):
    import numpy as np
    lines = [" ".join(s.split()) for s in err.decode("utf-8", "replace").splitlines()]
    code = proc.returncode
    if proc.imold_killed:
        raise TessellationError("%s: meshing cancelled" % what)
    if code == -signal.SIGINT:
        raise KeyboardInterrupt("SIGINT")
    answer = None
    if code == 0:
        try:
            with np.load(io.BytesIO(out), allow_pickle=False) as z:
                meta = json.loads(bytes(z["__meta__"]).decode("utf-8"))
                answer = ({k: z[k] for k in z.files if k != "__meta__"}, meta)
        except (OSError, ValueError, KeyError):
            answer = None
    if answer is None:
        if code is not None and code < 0:
            try:
                reason = signal.Signals(-code).name
            except ValueError:
                reason = "signal %d" % -code
        else:    # e.g. FreeCAD's SIGSEGV handler, which ends a process with status 1
            reason = "exit status %s, no result" % code
        errors = last_errors(lines)
        raise GmshCrashed("%s crashed (%s) meshing the formed shell%s" % (
            what, reason, ": " + "; ".join(errors) if errors else ""), last_entity(lines))
    arrays, meta = answer
    if "error" in meta:
        raise TessellationError(meta["error"] if meta.get("tessellation")
                                else "%s failed: %s" % (what, meta["error"]))
    return arrays, meta
