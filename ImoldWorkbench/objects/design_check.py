"""Check a design: recompute every trace, component and net and the report, collect the results as
one JSON-safe dict (what ``check`` prints and writes), and its human-readable summary."""

from ImoldWorkbench.objects.component import component_row, is_component
from ImoldWorkbench.objects.net import net_row
from ImoldWorkbench.objects.net_lookup import is_net
from ImoldWorkbench.objects.report import refresh_report, report_object
from ImoldWorkbench.objects.trace import is_trace, trace_row


def _counts(rows):
    count = {s: sum(r["status"] == s for r in rows) for s in ("PASS", "FAIL", "ERROR")}
    return {"total": len(rows), "pass": count["PASS"], "fail": count["FAIL"],
            "error": count["ERROR"] + sum(r["status"] == "NOT COMPUTED" for r in rows)}


def check(doc):
    """Recompute every trace and component (and the report) in doc; returns the JSON report as
    a dict: {"document", "traces": [trace_row...], "summary": {"total", "pass", "fail",
    "error"} (traces), "components": [component_row...], "component_summary": {the same counts
    for the components}, "nets": [net_row...], "net_summary", "all_pass"} (all_pass: there is
    something to check and every trace, component and net passes)."""
    traces = [o for o in doc.Objects if is_trace(o)]
    comps = [o for o in doc.Objects if is_component(o)]
    nets = [o for o in doc.Objects if is_net(o)]
    report_object(doc, create=bool(traces or comps or nets))
    for o in traces + comps + nets:
        o.touch()
    # (a net reads its traces' resistances and every copper of its sheet: it brings itself up
    # to date once the whole recompute is done, Net.after_recompute)
    doc.recompute()
    refresh_report(doc)      # also when every trace was skipped (a failed setup or sketch)
    rows = [trace_row(t) for t in traces]
    crows = [component_row(c) for c in comps]
    nrows = [net_row(n) for n in nets]
    everything = rows + crows + nrows
    return {"document": doc.FileName or doc.Label, "traces": rows, "summary": _counts(rows),
            "components": crows, "component_summary": _counts(crows),
            "nets": nrows, "net_summary": _counts(nrows),
            "all_pass": bool(everything) and all(r["status"] == "PASS" for r in everything)}


def summary_text(report):
    """Human-readable summary of a check() report: the trace totals, one line per trace, then
    (if any) the component totals and one line per component, then the same for the nets."""
    sm = report["summary"]
    lines = ["iMold check: %d traces, %d pass, %d fail, %d error"
             % (sm["total"], sm["pass"], sm["fail"], sm["error"])]
    for r in report["traces"]:
        if r["max_local_strain"] is None:
            line = "  %-5s %s" % (r["status"], r["label"])
        else:
            line = "  %-5s %s: max local strain %.1f%%, R %.4g -> %.4g ohm" % (
                r["status"], r["label"], 100 * r["max_local_strain"], r["resistance2d_ohm"],
                r["resistance3d_ohm"])
        if r["reasons"]:
            line += " (" + "; ".join(r["reasons"]) + ")"
        lines.append(line)
    # the parts, then the nets: a totals line and one line per row, when there are any
    for key, noun, describe in (("component", "components", component_line),
                                ("net", "nets", net_line)):
        rows = report.get(noun) or []
        if not rows:
            continue
        sm = report[key + "_summary"]
        lines.append("iMold check: %d %s, %d pass, %d fail, %d error"
                     % (sm["total"], noun, sm["pass"], sm["fail"], sm["error"]))
        for r in rows:
            line = "  %-5s %s" % (r["status"], describe(r))
            if r["reasons"]:
                line += " (" + "; ".join(r["reasons"]) + ")"
            lines.append(line)
    return "\n".join(lines)


def net_line(r):
    """One net row in words: name, pins, traces and formed resistance."""
    s = "net %s: %d pins, %d traces" % (r["net"], len(r["pins"]), len(r["traces"]))
    if r["resistance3d_ohm"] is not None:
        s += ", R %.4g ohm formed" % r["resistance3d_ohm"]
    return s


def component_line(r):
    """One component row in words: reference, package, position and its numbers."""
    s = "%s %s at (%.2f, %.2f) mm, %g deg" % (r["reference"], r["package"], r["x_mm"], r["y_mm"],
                                              r["rotation_deg"])
    if r["max_strain"] is not None:
        s += ": strain %.2f%%, tilt %.2f deg, flatness %.3f mm, margin %.3g" % (
            100 * r["max_strain"], r["tilt_deg"], r["flatness_mm"], r["margin"])
    return s
