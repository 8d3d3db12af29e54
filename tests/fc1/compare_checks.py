"""Compare two `check --json` reports: the same traces with the same status and numbers.
``python compare_checks.py A.json B.json [rtol]`` prints the differences, exit 1 if any."""

import json
import math
import sys

NUMBERS = ("length2d_mm", "length3d_mm", "strain", "max_local_strain", "width3d_min_mm",
           "ink_thickness_ratio_min", "ink_thickness3d_min_um", "resistance2d_ohm",
           "resistance3d_ohm")
VECTORS = ("max_local_strain_at", "max_local_strain_at_2d")


def _close(a, b, rtol, atol):
    return a is b or (a is not None and b is not None and
                      math.isclose(float(a), float(b), rel_tol=rtol, abs_tol=atol))


def differences(a, b, rtol=1e-6, atol=1e-9):
    """Sentences naming each trace whose status or numbers differ between reports a and b."""
    out = []
    ra = {r["name"]: r for r in a["traces"]}
    rb = {r["name"]: r for r in b["traces"]}
    if sorted(ra) != sorted(rb):
        out.append("traces differ: %s vs %s" % (sorted(ra), sorted(rb)))
    for name in sorted(set(ra) & set(rb)):
        x, y = ra[name], rb[name]
        if x["status"] != y["status"]:
            out.append("%s: status %s vs %s (%s / %s)" % (name, x["status"], y["status"],
                                                        x["reasons"], y["reasons"]))
        for k in NUMBERS:
            if not _close(x[k], y[k], rtol, atol):
                out.append("%s: %s %r vs %r" % (name, k, x[k], y[k]))
        for k in VECTORS:
            if x[k] is None or y[k] is None:
                if x[k] != y[k]:
                    out.append("%s: %s %r vs %r" % (name, k, x[k], y[k]))
                continue
            scale = max(1.0, max(abs(float(c)) for c in x[k]))
            if any(abs(float(p) - float(q)) > rtol * scale for p, q in zip(x[k], y[k])):
                out.append("%s: %s %r vs %r" % (name, k, x[k], y[k]))
    return out


def max_relative(a, b):
    """Largest relative difference of the NUMBERS over the traces both reports have."""
    ra = {r["name"]: r for r in a["traces"]}
    worst = 0.0
    for r in b["traces"]:
        x = ra.get(r["name"])
        for k in NUMBERS:
            if x is None or x[k] is None or r[k] is None:
                continue
            den = max(abs(float(x[k])), 1e-300)
            worst = max(worst, abs(float(x[k]) - float(r[k])) / den)
    return worst


if __name__ == "__main__":
    with open(sys.argv[1]) as fa, open(sys.argv[2]) as fb:
        A, B = json.load(fa), json.load(fb)
    rtol = float(sys.argv[3]) if len(sys.argv) > 3 else 1e-6
    d = differences(A, B, rtol)
    print("\n".join(d) if d else "same statuses and numbers (rtol %g); max relative difference %.3g"
          % (rtol, max_relative(A, B)))
    sys.exit(1 if d else 0)
