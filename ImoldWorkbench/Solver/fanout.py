"""Where the parts fed from a row of contacts (a connector tail) should go: in the contacts' order,
side by side on a line in front of the row, so the feeds fan out without crossing.

A connector tail's contacts can only be left along their long axis, towards the part (the other
end is the tail). Parts whose nets reach those contacts are wanted, sorted by where along the row
their contacts are, on an arc in front of the row (centred on the parts' contacts, spanning
``spread`` degrees symmetric about the row's normal, the first contact's parts on the side of the
first contact), each given its courtyard's width plus ``gap`` mm of arc; the radius is the larger
of ``depth`` mm plus half the deepest part and what the parts' widths need. The feeds then run
out radially: a one-layer print cannot cross feeds, and a part taken out of that order crosses
every feed between (Solver.safe_zones legalises the wanted spots afterwards, moving each only as
far as it must).

Sheet coordinates in mm; the row is given by its contact centres (n,2).
"""

from dataclasses import dataclass

import numpy as np


@dataclass
class FedPart:
    """A part fed from the row: ``ref``, the row positions (mm, along the row from the first
    contact) of the contacts its nets reach, its courtyard ``width`` and ``depth`` (mm, the
    larger and the smaller extent: it may be turned to either)."""
    ref: str
    along: tuple
    width: float
    depth: float


def row_frame(contacts, towards):
    """(origin (2,), axis (2,), inward (2,)) of a row of contact centres (n,2): the first
    contact, the unit vector along the row (first to last contact) and the unit normal on the
    side of point ``towards`` (2,) (e.g. the sheet's centre: where the part is)."""
    c = np.asarray(contacts, dtype=float)
    if c.ndim != 2 or c.shape[1] != 2 or len(c) < 2:
        raise ValueError("a row needs at least two contact centres (n,2), got %r"
                         % (np.shape(c),))
    axis = c[-1] - c[0]
    n = float(np.hypot(*axis))
    if n < 1e-9:
        raise ValueError("the row's first and last contacts coincide")
    axis = axis / n
    inward = np.array([-axis[1], axis[0]])
    if float(np.dot(np.asarray(towards, dtype=float) - c.mean(axis=0), inward)) < 0:
        inward = -inward
    return c[0].copy(), axis, inward


def fan_out_targets(contacts, towards, parts, depth, gap=1.5, spread=150.0):
    """{ref: (x, y, dx, dy)}: the wanted centre (sheet mm) of each FedPart and the unit
    direction of its feed from the arc's centre (see the module docstring).

    ``contacts`` (n,2) contact centres in row order; ``towards`` (2,) a point on the part's side;
    ``depth`` mm: the least radius (plus half the deepest part); ``gap`` mm between
    neighbouring courtyards (room for feeds passing between them); ``spread`` degrees of arc
    (0 < spread <= 180)."""
    if not parts:
        return {}
    if depth < 0 or gap < 0:
        raise ValueError("depth and gap must be >= 0 mm, got %r and %r" % (depth, gap))
    if not 0.0 < spread <= 180.0:
        raise ValueError("spread must be in (0, 180] degrees, got %r" % (spread,))
    origin, axis, inward = row_frame(contacts, towards)
    order = sorted(parts, key=lambda p: (float(np.mean(p.along)), p.ref))
    widths = np.array([max(float(p.width), 0.0) for p in order])
    span = float(widths.sum() + gap * len(order))
    centre = origin + float(np.mean([np.mean(p.along) for p in order])) * axis
    arc = np.radians(spread)
    radius = max(depth + 0.5 * max(float(p.depth) for p in order), span / arc)
    # angle from +axis; the first contact's side is -axis, i.e. the largest angle
    mids = np.r_[0.0, np.cumsum(widths[:-1] + gap)] + 0.5 * (widths + gap)
    start = 0.5 * (np.pi + arc) - 0.5 * (arc - span / radius)
    out = {}
    for p, m in zip(order, mids):
        t = start - m / radius
        ray = np.cos(t) * axis + np.sin(t) * inward
        xy = centre + radius * ray
        out[p.ref] = (float(xy[0]), float(xy[1]), float(ray[0]), float(ray[1]))
    return out
