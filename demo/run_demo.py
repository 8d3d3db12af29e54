"""iMold demo (`make demo`): map a demo mold and check four traces in the real FreeCAD GUI (Xvfb).

Writes demo/out/: demo.FCStd, summary.json, traces_3d.png, traces_closeup.png,
formed_stretch.png, substrate_stretch.png, overview.png, ime_panel.FCStd, panel_3d.png,
panel_sheet.png, panel_safe_zones.png, report.json, panel_report.json, freecad.log. Then
1. reopens demo.FCStd in FreeCAD without the GUI and checks that the map rebuilt from the saved
   meshes, the traces' Status values and the "iMold report" sheet match summary.json;
2. runs the headless check `python -m ImoldWorkbench check demo/out/demo.FCStd --json
   demo/out/report.json`. The demo has one trace that fails by design, so the expected result
   is exit code 1 with exactly one FAIL and the other traces PASS; anything else (exit 0, 2, a
   crash, other statuses or numbers than the GUI computed) is a demo failure;
3. runs the same check on ime_panel.FCStd (the IME touch panel: parts, nets, routed traces):
   exit 1 with exactly the LED put on the wall failing, every other part, net and trace
   passing, and the nets' statuses and resistances as the GUI computed;
4. exports its manufacturing files (`python -m ImoldWorkbench export`) into demo/out/print/:
   DXF, Gerber X2 per layer, SVG, PDF proof sheet, placement and dispense CSV, STEP of the
   formed circuit, with print_manifest.json (sha256 of each) and print_proof.png.
Exit code 0 on success, 1 on failure (reason printed). Options: --mesh-size MM, --timeout S.
"""

import argparse
import json
import os
import subprocess
import sys

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(REPO, "tools"))
import fcgui  # noqa: E402

OUT = os.path.join(REPO, "demo", "out")
PRODUCTS = ("demo.FCStd", "summary.json", "traces_3d.png", "traces_closeup.png",
            "formed_stretch.png", "substrate_stretch.png", "overview.png", "report.json",
            "ime_panel.FCStd", "panel_3d.png", "panel_sheet.png", "panel_safe_zones.png",
            "panel_report.json", "print_manifest.json", "print_proof.png",
            "formed_circuit_step.png")
CHECKED_LATER = ("report.json", "panel_report.json", "print_manifest.json", "print_proof.png",
                 "formed_circuit_step.png")
CHECK_EXPECTED_EXIT = 1   # one trace fails by design: `check` must say so with exit code 1


def check_reopened(fcstd, summary):
    """Open the saved document without the GUI and compare with the summary; list of problems."""
    sys.path.insert(0, REPO)
    from ImoldWorkbench.app.freecad_env import ensure_freecad
    FreeCAD = ensure_freecad()
    import numpy as np
    import ImoldWorkbench.api as api
    doc = FreeCAD.openDocument(fcstd)
    try:
        setups = [o for o in doc.Objects if api.is_forming_setup(o)]
        if len(setups) != 1:
            return ["reopened document has %d FormingSetup objects" % len(setups)]
        fmap = api.get_forming_map(setups[0])
        st = np.asarray(fmap.stretches())
        problems = []
        if len(fmap.faces) != summary["triangles"]:
            problems.append("triangles %d != %d" % (len(fmap.faces), summary["triangles"]))
        for key, val in (("max_stretch", st[:, 0].max()), ("min_stretch", st[:, 1].min())):
            if abs(val - summary[key]) > 1e-9 * max(1.0, abs(summary[key])):
                problems.append("%s %r != %r after reopening" % (key, float(val), summary[key]))
        # Stored trace results, as saved (no recompute here).
        from ImoldWorkbench.objects import report, trace
        expected = {t["name"]: t for t in summary["traces"]["traces"]}
        found = {o.Name: o for o in doc.Objects if trace.is_trace(o)}
        if set(found) != set(expected):
            problems.append("reopened traces %s != %s" % (sorted(found), sorted(expected)))
        for name, t in expected.items():
            o = found.get(name)
            if o is None:
                continue
            if o.Status != t["status"]:
                problems.append("trace %s Status %r after reopening, %r before"
                                % (name, o.Status, t["status"]))
            if abs(float(o.MaxLocalStrain) - t["max_local_strain"]) > 1e-12:
                problems.append("trace %s MaxLocalStrain %r after reopening, %r before"
                                % (name, float(o.MaxLocalStrain), t["max_local_strain"]))
        rep = report.report_object(doc, create=False)
        sheet = rep.Sheet if rep is not None else None
        if sheet is None or sheet.Label != report.REPORT_LABEL:
            problems.append("no '%s' spreadsheet in the reopened document" % report.REPORT_LABEL)
        else:
            col = "ABCDEFGHIJKLMNOPQRSTUVWXYZ"[report.REPORT_COLUMNS.index("Status")]
            sheet_status = {sheet.get("A%d" % i): sheet.get("%s%d" % (col, i))
                            for i in range(2, 2 + len(expected))}
            want = {n: t["status"] for n, t in expected.items()}
            if sheet_status != want:
                problems.append("report sheet statuses %s != %s" % (sheet_status, want))
        return problems
    finally:
        FreeCAD.closeDocument(doc.Name)


def run_check_cli(fcstd, report_path, summary):
    """The documented headless check; returns (exit code, list of problems)."""
    cmd = [sys.executable, "-m", "ImoldWorkbench", "check", fcstd, "--json", report_path]
    print("demo: " + " ".join(os.path.relpath(c, REPO) if os.path.isabs(c) else c for c in cmd),
          flush=True)
    proc = subprocess.run(cmd, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                          timeout=600)
    text = proc.stdout.decode("utf-8", "replace")
    print("\n".join("  | " + line for line in text.rstrip().splitlines()))
    problems = []
    if proc.returncode != CHECK_EXPECTED_EXIT:
        problems.append("check exited with %d, expected %d (one failing trace by design)"
                        % (proc.returncode, CHECK_EXPECTED_EXIT))
    if not os.path.isfile(report_path):
        return proc.returncode, problems + ["check wrote no %s" % report_path]
    with open(report_path) as fh:
        report = json.load(fh)
    expected = {t["name"]: t for t in summary["traces"]["traces"]}
    got = {t["name"]: t for t in report["traces"]}
    n_fail = sum(t["expected"] == "FAIL" for t in expected.values())
    if report["summary"] != {"total": len(expected), "pass": len(expected) - n_fail,
                             "fail": n_fail, "error": 0}:
        problems.append("report summary %s" % report["summary"])
    for name, t in expected.items():
        g = got.get(name)
        if g is None:
            problems.append("trace %s missing from report.json" % name)
            continue
        if g["status"] != t["status"]:
            problems.append("trace %s: check says %s, the GUI said %s" % (name, g["status"],
                                                                         t["status"]))
        # check recomputes every trace from the saved document: same numbers as in the GUI.
        for key in ("length2d_mm", "length3d_mm", "max_local_strain", "resistance3d_ohm"):
            if abs(g[key] - t[key]) > 1e-9 * max(1.0, abs(t[key])):
                problems.append("trace %s %s %r (check) != %r (GUI)" % (name, key, g[key], t[key]))
    return proc.returncode, problems


PRINT_DIR = os.path.join(OUT, "print")
PRINT_SUFFIXES = (".dxf", "-conductor.gbr", "-conductive_adhesive.gbr",
                  "-structural_adhesive.gbr", "-outline.gbr", "-fiducials.gbr", ".svg",
                  "-proof.pdf", "-placement.csv", "-dispense.csv", "-formed.step")


def run_export_cli(fcstd, folder, manifest):
    """`export` of the IME panel: the files a print shop and a die bonder take, flagged as
    failing (the wall LED), every one listed in the manifest with its sha256; the proof sheet
    rasterised to print_proof.png. List of problems."""
    import hashlib
    import shutil
    if os.path.isdir(folder):
        shutil.rmtree(folder)       # stale files must not pass for new ones
    cmd = [sys.executable, "-m", "ImoldWorkbench", "export", fcstd, "--out", folder, "--json",
           manifest]
    print("demo: " + " ".join(os.path.relpath(c, REPO) if os.path.isabs(c) else c for c in cmd),
          flush=True)
    proc = subprocess.run(cmd, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                          timeout=600)
    text = proc.stdout.decode("utf-8", "replace")
    print("\n".join("  | " + line for line in text.rstrip().splitlines()[-3:]))
    if proc.returncode != 1:
        return ["export exited with %d, expected 1 (written, flagged: the wall part fails): %s"
                % (proc.returncode, text[-1500:])]
    with open(manifest) as fh:
        listed = json.load(fh)
    files = listed.get("files") or []
    names = sorted(os.path.basename(f["path"]) for f in files)
    problems = []
    for suffix in PRINT_SUFFIXES:
        if not any(n.endswith(suffix) for n in names):
            problems.append("no *%s in %s" % (suffix, folder))
    for f in files:
        with open(f["path"], "rb") as fh:
            if hashlib.sha256(fh.read()).hexdigest() != f["sha256"]:
                problems.append("sha256 of %s differs from the manifest" % f["path"])
    pdf = [f["path"] for f in files if f["path"].endswith("-proof.pdf")]
    if pdf and shutil.which("pdftoppm"):
        png = os.path.join(OUT, "print_proof")
        subprocess.run(["pdftoppm", "-r", "60", "-png", "-singlefile", pdf[0], png], check=False,
                       timeout=120)
        if not os.path.isfile(png + ".png"):
            problems.append("the proof sheet did not rasterise")
    if not problems:
        print("demo: print files in %s: %s" % (os.path.relpath(folder, REPO), ", ".join(names)))
    return problems


PLURAL = {"trace": "traces", "pad": "pads", "body": "bodies"}


def run_step_render(manifest, panel):
    """Open the exported STEP in the FreeCAD GUI (a second reader: FreeCAD's STEP import, as a
    mechanical engineer would), render formed_circuit_step.png, and check that it holds one
    named product per trace, pad and part body of the panel. List of problems."""
    with open(manifest) as fh:
        step = [f["path"] for f in json.load(fh)["files"] if f["path"].endswith(".step")]
    if not step:
        return ["no STEP in the manifest"]
    result, log = fcgui.run_gui_script(
        os.path.join(REPO, "demo", "gui_step_render.py"), os.path.join(OUT, "step_result.json"),
        env={"IMOLD_DEMO_OUT": OUT, "IMOLD_STEP": step[0]}, timeout=300,
        log_path=os.path.join(OUT, "freecad_step.log"))
    if result is None or not result.get("ok"):
        return ["the STEP render failed: %s" % (result or {}).get("error", log[-1500:])]
    names = result["names"]
    want = {"trace": panel["trace_summary"]["total"],
            "pad": sum(len(c["pads"]) for c in panel["components"]),
            "body": sum(1 for c in panel["components"] if not c["package"].startswith(
                ("TouchPad", "TouchSlider")))}
    got = {k: sum(1 for n in names if n.startswith(k + " ")) for k in want}
    problems = ["the STEP holds %d %s products, the panel has %d" % (got[k], k, want[k])
                for k in want if got[k] != want[k]]
    if not problems:
        print("demo: %s opened in FreeCAD: %d products (%s), %d faces -> "
              "formed_circuit_step.png" % (os.path.relpath(step[0], REPO), result["products"],
                                           ", ".join("%d %s" % (got[k], PLURAL[k])
                                                     for k in want),
                                           result["faces"]))
    return problems


def run_panel_check(fcstd, report_path, panel):
    """`check` on the IME panel in a fresh process: exit 1, exactly the wall part failing, every
    net and trace passing, statuses and resistances as in the GUI; list of problems."""
    cmd = [sys.executable, "-m", "ImoldWorkbench", "check", fcstd, "--json", report_path]
    print("demo: " + " ".join(os.path.relpath(c, REPO) if os.path.isabs(c) else c for c in cmd),
          flush=True)
    proc = subprocess.run(cmd, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                          timeout=600)
    problems = []
    if proc.returncode != 1:
        problems.append("check exited with %d, expected 1 (the wall part fails by design): %s"
                        % (proc.returncode, proc.stdout.decode("utf-8", "replace")[-1500:]))
    if not os.path.isfile(report_path):
        return problems + ["check wrote no %s" % report_path]
    with open(report_path) as fh:
        report = json.load(fh)
    failing = sorted(c["reference"] for c in report["components"] if c["status"] != "PASS")
    if failing != [panel["wall_part"]]:
        problems.append("failing parts %s, expected only %s" % (failing, panel["wall_part"]))
    bad = [(n["net"], n["status"], n["reasons"]) for n in report["nets"] if n["status"] != "PASS"]
    bad += [(t["label"], t["status"], t["reasons"]) for t in report["traces"]
            if t["status"] != "PASS"]
    if bad:
        problems.append("not passing: %s" % bad)
    gui = {n["name"]: n for n in panel["nets"]}
    for n in report["nets"]:
        g = gui.get(n["name"])
        if g is None or g["status"] != n["status"] or (
                (g["resistance3d_ohm"] is None) != (n["resistance3d_ohm"] is None)) or (
                g["resistance3d_ohm"] is not None
                and abs(g["resistance3d_ohm"] - n["resistance3d_ohm"])
                > 1e-9 * max(1.0, g["resistance3d_ohm"])):
            problems.append("net %s differs between the GUI and check" % n["net"])
    return problems


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mesh-size", type=float, default=2.0, help="target edge length, mm")
    ap.add_argument("--timeout", type=float, default=900, help="GUI run limit, s")
    args = ap.parse_args(argv)
    if not args.mesh_size > 0:
        print("demo: --mesh-size must be > 0")
        return 2
    os.makedirs(OUT, exist_ok=True)
    for name in PRODUCTS:  # stale files must not pass for new ones
        if os.path.exists(os.path.join(OUT, name)):
            os.remove(os.path.join(OUT, name))
    print("demo: running FreeCAD GUI under Xvfb (mesh size %g mm) ..." % args.mesh_size, flush=True)
    log_path = os.path.join(OUT, "freecad.log")
    result, log = fcgui.run_gui_script(
        os.path.join(REPO, "demo", "gui_demo.py"), os.path.join(OUT, "gui_result.json"),
        env={"IMOLD_DEMO_OUT": OUT, "IMOLD_DEMO_MESH_SIZE": repr(args.mesh_size),
             "IMOLD_GUI_WATCHDOG": str(max(60.0, args.timeout - 30))},
        timeout=args.timeout, log_path=log_path)
    if result is None or not result.get("ok"):
        why = "no result (crash or timeout)" if result is None else result.get("error")
        print("demo: FAILED in the FreeCAD GUI: %s\nlog: %s\n%s" % (why, log_path, log[-2000:]))
        return 1
    missing = [n for n in PRODUCTS if n not in CHECKED_LATER
               and not os.path.isfile(os.path.join(OUT, n))]
    if missing:
        print("demo: FAILED, missing outputs: %s" % ", ".join(missing))
        return 1
    with open(os.path.join(OUT, "summary.json")) as fh:
        summary = json.load(fh)
    problems = check_reopened(os.path.join(OUT, "demo.FCStd"), summary)
    if problems:
        print("demo: FAILED reopening check: " + "; ".join(problems))
        return 1
    t = summary["thinnest"]
    print("demo: %d triangles, %d iterations (converged: %s), stretch %.4f .. %.4f, "
          "areal stretch %.4f .. %.4f" % (summary["triangles"], summary["iterations"],
                                          summary["converged"], summary["min_stretch"],
                                          summary["max_stretch"], summary["min_areal_stretch"],
                                          summary["max_areal_stretch"]))
    print("demo: thinnest spot t/t0 = %.3f (%.3f mm of %.3f mm) at (%.1f, %.1f, %.1f) mm on the "
          "part, (%.1f, %.1f) mm on the sheet" % (
              t["thickness_ratio"], t["thickness_mm"], t["sheet_thickness_mm"],
              *t["point_on_part_mm"], *t["point_on_sheet_mm"]))
    print("demo: reopened demo.FCStd without the GUI: same triangles, stretches, trace Status "
          "values and report sheet")
    for t in summary["traces"]["traces"]:
        print("demo: trace %-16s %s  max local strain %5.1f %% (overall %5.1f %%), "
              "L %.1f -> %.1f mm, R %.3f -> %.3f ohm%s"
              % (t["label"], t["status"], 100 * t["max_local_strain"], 100 * t["strain"],
                 t["length2d_mm"], t["length3d_mm"], t["resistance2d_ohm"],
                 t["resistance3d_ohm"], "  (" + "; ".join(t["reasons"]) + ")" if t["reasons"]
                 else ""))
    code, problems = run_check_cli(os.path.join(OUT, "demo.FCStd"),
                                   os.path.join(OUT, "report.json"), summary)
    if problems:
        print("demo: FAILED headless check: " + "; ".join(problems))
        return 1
    print("demo: headless check exited with %d as expected (one trace fails by design); "
          "report.json matches the GUI's numbers" % code)
    panel = summary["ime_panel"]
    print("demo: IME panel: %d parts, %d nets, %d traces routed in %.1f s (netlist import, "
          "placement, routing, check)" % (panel["component_summary"]["total"],
                                          panel["net_summary"]["total"],
                                          panel["trace_summary"]["total"], panel["seconds"]))
    for c in panel["components"]:
        print("demo:   part %-4s %-22s %s at (%.1f, %.1f) mm%s" % (
            c["reference"], c["package"], c["status"], c["x_mm"], c["y_mm"],
            "  (" + "; ".join(c["reasons"]) + ")" if c["reasons"] else ""))
    for n in panel["nets"]:
        print("demo:   net  %-9s %s, %d traces, R %s ohm" % (
            n["net"], n["status"], len(n["traces"]),
            "-" if n["resistance3d_ohm"] is None else "%.2f" % n["resistance3d_ohm"]))
    problems = run_panel_check(os.path.join(OUT, "ime_panel.FCStd"),
                               os.path.join(OUT, "panel_report.json"), panel)
    if problems:
        print("demo: FAILED IME panel check: " + "; ".join(problems))
        return 1
    print("demo: headless check of ime_panel.FCStd exited with 1 as expected (%s on the wall "
          "fails by design; every other part, net and trace passes)" % panel["wall_part"])
    problems = run_export_cli(os.path.join(OUT, "ime_panel.FCStd"), PRINT_DIR,
                              os.path.join(OUT, "print_manifest.json"))
    if problems:
        print("demo: FAILED print export: " + "; ".join(problems))
        return 1
    problems = run_step_render(os.path.join(OUT, "print_manifest.json"), panel)
    if problems:
        print("demo: FAILED STEP check: " + "; ".join(problems))
        return 1
    for name in PRODUCTS:
        print("demo: wrote %s" % os.path.join(OUT, name))
    return 0


if __name__ == "__main__":
    sys.exit(main())
