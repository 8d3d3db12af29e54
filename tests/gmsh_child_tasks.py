"""Tasks for the meshing child in tests/document/test_gmsh_process.py: each behaves like one way
gmsh ends (an answer, a Python error, C++ terminate after an error line, a segfault, a hang)."""

import os
import time

import numpy as np


def answer(n):
    return {"squares": np.arange(float(n)) ** 2}, {"pid": os.getpid(), "a": [1, 2]}


def tessellation_error():
    from ImoldWorkbench.app.gmsh_session import GmshSessionError
    raise GmshSessionError("gmsh produced no triangles at mesh size 3 mm")


def other_error():
    raise RuntimeError("Invalid   model\n tag")


def terminate():
    """What gmsh 4.8 does on the controller mold: an error line, then C++ terminate (SIGABRT)."""
    os.write(1, b"Info    : [ 30%] Meshing surface 37 (Plane, Frontal-Delaunay)\n"
                b"Info    : [ 30%] Meshing surface 38 (Cone, Frontal-Delaunay)\n"
                b"Error   : The 1D mesh seems not to be forming a closed loop\n")
    os.write(2, b"terminate called after throwing an instance of 'std::string'\n")
    os.abort()


def segfault():
    import ctypes
    os.write(1, b"Info    : Meshing curve 12 (Line)\n")
    ctypes.string_at(0)          # a real invalid read


def hang(seconds):
    os.write(1, b"Info    : Meshing surface 3 (BSpline surface, Frontal-Delaunay)\n")
    time.sleep(seconds)
    return {}, {}


def crash_or_hang(crash):
    """One of several processes sharing a mesh: the crashing one (after a while, so the other
    is surely running) or the one that would run on for a minute."""
    if crash:
        time.sleep(1.0)
        terminate()
    return hang(60)
