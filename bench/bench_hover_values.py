#!/usr/bin/env python3
"""Benchmark: the cost of the hover read-out (gui/hover_values) per mouse move, in the GUI.

Run:  .venv/bin/python bench/bench_hover_values.py [--mesh-size 1.0]
Starts the real FreeCAD GUI under Xvfb (bench/hover_values_inside.py) on the demo housing meshed
uniformly at --mesh-size mm and prints, in ms: the handler per move (FreeCAD's pick plus the
lookup in the stored map), the pick alone and the lookup alone. Timings are noisy on a loaded
machine: note the load average printed with them.
"""

import argparse
import json
import os
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(HERE), "tools"))
import fcgui  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--mesh-size", type=float, default=1.0)
    args = ap.parse_args()
    out = tempfile.mkdtemp(prefix="imold-hover-")
    res, log = fcgui.run_gui_script(os.path.join(HERE, "hover_values_inside.py"),
                                    os.path.join(out, "result.json"),
                                    env={"IMOLD_BENCH_MESH_SIZE": str(args.mesh_size)},
                                    timeout=900)
    if not res or not res.get("ok"):
        print("the GUI run failed:", (res or {}).get("error") or log[-2000:])
        return 1
    res.pop("dialogs", None)
    res.pop("ok", None)
    print("load average:", " ".join("%.2f" % x for x in os.getloadavg()))
    print(json.dumps(res, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
