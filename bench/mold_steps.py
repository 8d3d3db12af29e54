"""The STEP files of the bench molds (bench/molds.py), built on first use.

molds.py needs cadquery, so it runs in the venv in a subprocess: cadquery's OCP stays out of the
calling process (FreeCAD's interpreter cannot load it, and two OCCT builds in one process clash).
"""

import os
import subprocess

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
MOLDS_DIR = os.path.join(HERE, "out", "molds")


def ensure_step(name):
    """Path of bench/out/molds/<name>.step, built by molds.py when it is missing."""
    path = os.path.join(MOLDS_DIR, name + ".step")
    if not os.path.exists(path):
        subprocess.run([os.path.join(ROOT, ".venv", "bin", "python"),
                        os.path.join(HERE, "molds.py"), "--out", MOLDS_DIR, name], check=True)
    return path
