"""The meshing child process that app.gmsh_process starts (a fresh interpreter, not a fork: a
fork of a threaded process such as FreeCAD's GUI can deadlock in the child, seen with FreeCAD
1.0). numpy and gmsh only.

Protocol: main(paths) appends ``paths`` (where the parent found gmsh and numpy) to sys.path and
imports both before it reads anything, so that a child started ahead of time (a spare, in the
GUI) is ready when its task comes; the task comes as one JSON object on stdin, {"module",
"function", "kwargs", "paths"} (more folders for sys.path); the function returns
(arrays dict, meta dict). The answer goes to the original stdout as one .npz stream: the arrays
plus ``__meta__`` (UTF-8 JSON bytes: meta, or {"error", "type", "tessellation"} when the task
raised). Everything the task itself prints (gmsh's terminal messages) goes to stderr, which the
parent keeps as the log of a crash.
"""

import importlib
import io
import json
import os
import signal
import sys


def _answer(fd, arrays, meta):
    import numpy as np
    buf = io.BytesIO()
    blob = np.frombuffer(json.dumps(meta).encode("utf-8"), dtype=np.uint8)
    np.savez(buf, __meta__=blob, **arrays)
    view = memoryview(buf.getvalue())
    while view:
        view = view[os.write(fd, view):]


def _append(paths):
    for p in paths:
        if p not in sys.path:
            sys.path.append(p)


def main(paths=()):
    """Import numpy and gmsh, then run the task read from stdin; exit 0 once the answer is
    written (also for a task that raised: the error is in the answer). An empty stdin (the
    parent ended or dropped a spare child) ends the child quietly."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)    # the parent decides; Ctrl-C ends us at once
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    _append(paths)
    import numpy  # noqa: F401
    try:
        import gmsh  # noqa: F401
    except ImportError:
        pass          # the task says so if it needs gmsh
    text = sys.stdin.read()
    if not text.strip():
        return
    spec = json.loads(text)
    data_fd = os.dup(1)
    os.dup2(2, 1)                 # C-level prints (gmsh's terminal) go to the log, not the data
    sys.stdout = sys.stderr
    _append(spec.get("paths", []))
    try:
        fn = getattr(importlib.import_module(spec["module"]), spec["function"])
        arrays, meta = fn(**spec.get("kwargs", {}))
    except Exception as exc:
        arrays, meta = {}, {"error": " ".join(str(exc).split()), "type": type(exc).__name__,
                            "tessellation": type(exc).__name__ in ("GmshSessionError",
                                                                  "TessellationError")}
    sys.stderr.flush()
    _answer(data_fd, arrays, meta)
    os.close(data_fd)


if __name__ == "__main__":
    main()
