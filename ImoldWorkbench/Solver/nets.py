"""Connectivity, clearance and path resistance of the copper on the flat sheet (sheet mm).

Copper, as a screen printer lays it down: a pin (pad) "U1.1" is its polygon (k, 2), filled; a
trace is its centre polyline (k, 2) buffered by width / 2 with round joins and caps.

Distances are exact: the copper gap of two features is the smallest distance between their
centre primitives (trace segments, pad edges) minus both half widths (0 for a pad edge), and 0
when they overlap, including a trace vertex or a pad inside a pad (point-in-polygon, crossing
number). Segment-segment distance in 2D is 0 for crossing segments, else the smallest of the
four endpoint-to-segment distances. The prefilter cuts long primitives into pieces no longer
than h = max(clearance + 2 max half width, total length / 100000) and pairs the pieces whose
midpoints lie within h + 2 max half width + clearance of each other (cKDTree), which keeps every
pair that can be within the clearance and no far ones.

Analysis (``analyse_nets``):

* features touch when their gap is <= TOL (1e-6 mm); touching features form islands (connected
  components). A net is open when its pins lie in more than one island (a pin with no copper
  counts as an island of its own and is listed in ``missing_pins``).
* each feature gets a net label: a pin its net, a trace its declared net, else the net of its
  declared end pins; features still without one take, breadth first over the touching graph, the
  label of the nearest labelled feature (an unassigned trace joining two nets thereby produces a
  short at the join).
* shorts: pairs of differently labelled features whose gap is < clearance or <= TOL; ``touching``
  tells a printed bridge from a clearance violation (``clearance_violations`` are the shorts
  with gap > TOL). Pads of the same component ("U1.1", "U1.2") are checked for touching only:
  their spacing is the footprint's.
* dangling: a trace end whose cap (disc of half the width) touches no other feature.
* end_mismatches: a trace declaring an end pin that this end does not touch.
* resistance (resistances {trace: ohm, or per-segment ohm (k-1,)}; a total is spread along the
  trace in proportion to length): a graph whose nodes are the pads and the contact points along
  each trace (a trace end where its cap touches, else the closest point), pads and contacts of
  zero resistance; ``pair_resistances`` {(pin a, pin b): ohm} is the series resistance of the
  least-resistance path (Dijkstra; an upper bound of the network's resistance when copper forms
  loops; None when the pins are not connected or a trace on the way has no resistance).
  ``resistance_ohm``: for a net of two pins, its one pair; otherwise the sum of the net's
  traces' resistances (None when one is unknown or no resistances are given).
"""

from collections import deque
from dataclasses import asdict, dataclass, field
from functools import cached_property

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components, dijkstra
from scipy.spatial import cKDTree

TOL = 1e-6                    # mm: copper closer than this touches (the printer bridges it)
MAX_PIECES = 100000           # bound on prefilter pieces from subdividing long primitives


class NetsError(ValueError):
    """Copper or net input that cannot be analysed; the message names the feature."""


@dataclass
class PinCopper:
    """A pad: polygon (k, 2) mm in sheet coordinates, net name or None."""
    polygon: object
    net: object = None


@dataclass
class TraceCopper:
    """A trace: centre polyline points (k, 2) mm, width mm, net name or None, declared end
    pins (start pin or None, end pin or None)."""
    points: object
    width: float
    net: object = None
    ends: tuple = (None, None)


@dataclass
class Short:
    """Two differently labelled features closer than the clearance: names, nets, copper gap
    (mm, 0 when overlapping), location (2,) midway between the closest copper points."""
    a: str
    b: str
    net_a: str
    net_b: str
    distance: float
    location: np.ndarray
    touching: bool


@dataclass
class Dangling:
    """A trace end ("start" or "end") at point (2,) whose cap touches no other copper."""
    trace: str
    end: str
    point: np.ndarray


@dataclass
class EndMismatch:
    """A trace end declared at ``pin`` that does not touch it: copper gap mm (None: no pin)."""
    trace: str
    end: str
    pin: str
    distance: object


@dataclass
class NetResult:
    """One intended net: pins (intended), traces (labelled with it), islands (the pins grouped
    by connected copper), missing_pins (no copper), open, resistance_ohm, pair_resistances
    {(pin a, pin b): ohm or None}."""
    name: str
    pins: list
    traces: list
    islands: list
    missing_pins: list
    open: bool
    resistance_ohm: object
    pair_resistances: dict = field(default_factory=dict)


@dataclass
class NetReport:
    """Result of analyse_nets: nets {name: NetResult}, shorts, clearance_violations (the shorts
    that do not touch), dangling, end_mismatches, islands (every connected copper group, feature
    names), labels {feature: net or None}, clearance mm."""
    nets: dict
    shorts: list
    clearance_violations: list
    dangling: list
    end_mismatches: list
    islands: list
    labels: dict
    clearance: float

    @property
    def ok(self):
        """No open net, no short (touching or within the clearance), no dangling trace end."""
        return not (self.shorts or self.dangling or any(n.open for n in self.nets.values()))

    def to_dict(self):
        """JSON-safe summary: the dataclasses as dicts, arrays as lists, pair keys as "a|b"."""
        out = _jsonable(asdict(self))
        out["ok"] = self.ok
        return out


def _jsonable(x):
    if isinstance(x, dict):
        return {"|".join(k) if isinstance(k, tuple) else str(k): _jsonable(v)
                for k, v in x.items()}
    if isinstance(x, (list, tuple, np.ndarray)):
        return [_jsonable(v) for v in x]
    return x.item() if isinstance(x, np.generic) else x


# ------------------------------------------------------------------------------ geometry kernels

def point_segment_distance(P, A, B):
    """Distance (n,) from points P (n, 2) to segments AB (n, 2 each) and the parameter t (n,)
    in [0, 1] of the closest point A + t (B - A); a zero-length segment is its point."""
    P, A, B = (np.asarray(x, dtype=float) for x in (P, A, B))
    d = B - A
    L2 = np.einsum("ij,ij->i", d, d)
    t = np.where(L2 > 0, np.clip(np.einsum("ij,ij->i", P - A, d) / np.where(L2 > 0, L2, 1.0),
                                 0.0, 1.0), 0.0)
    C = A + t[:, None] * d
    return np.hypot(P[:, 0] - C[:, 0], P[:, 1] - C[:, 1]), t


def _cross(u, v):
    return u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]


def segment_segment_distance(A, B, C, D):
    """Distance (n,) between segments AB and CD (n, 2 each) and the parameters s, t (n,) of
    the closest points A + s (B - A), C + t (D - C)."""
    A, B, C, D = (np.asarray(x, dtype=float) for x in (A, B, C, D))
    (d1, t1), (d2, t2), (d3, s3), (d4, s4) = (
        point_segment_distance(*x) for x in ((A, C, D), (B, C, D), (C, A, B), (D, A, B)))
    dist = np.stack([d1, d2, d3, d4])
    k, n = np.argmin(dist, axis=0), np.arange(len(d1))
    s = np.stack([np.zeros_like(t1), np.ones_like(t1), s3, s4])[k, n]
    t = np.stack([t1, t2, np.zeros_like(s3), np.ones_like(s3)])[k, n]
    out = dist[k, n]
    o1, o2 = _cross(B - A, C - A), _cross(B - A, D - A)
    o3, o4 = _cross(D - C, A - C), _cross(D - C, B - C)
    crossing = (o1 * o2 < 0) & (o3 * o4 < 0)       # proper crossing: the endpoints miss it
    if crossing.any():
        s[crossing] = o3[crossing] / (o3[crossing] - o4[crossing])
        t[crossing] = o1[crossing] / (o1[crossing] - o2[crossing])
        out[crossing] = 0.0
    return out, s, t


def point_in_polygon(points, polygon):
    """(n,) bool: points (n, 2) strictly inside polygon (k, 2) by the crossing number (points
    on the boundary may go either way; the callers measure those as distance 0 anyway)."""
    P = np.asarray(points, dtype=float).reshape(-1, 2)
    V = np.asarray(polygon, dtype=float)
    W = np.roll(V, -1, axis=0)
    x, y = P[:, :1], P[:, 1:]
    straddle = (V[None, :, 1] > y) != (W[None, :, 1] > y)
    dy = np.where(W[:, 1] != V[:, 1], W[:, 1] - V[:, 1], 1.0)
    xc = V[None, :, 0] + (y - V[None, :, 1]) * (W[None, :, 0] - V[None, :, 0]) / dy[None, :]
    return (np.count_nonzero(straddle & (x < xc), axis=1) % 2) == 1


# ------------------------------------------------------------------------------ input

def _array(value, name, what, min_rows):
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise NetsError("%s: %s is not an array of numbers" % (name, what)) from None
    if a.ndim != 2 or a.shape[1] != 2 or a.shape[0] < min_rows:
        raise NetsError("%s: %s must be (k, 2) with k >= %d, got shape %s"
                        % (name, what, min_rows, a.shape))
    if not np.isfinite(a).all():
        raise NetsError("%s: %s has a non-finite coordinate" % (name, what))
    return a


def _number(value, what, positive):
    """value as a finite float > 0 (positive) or >= 0 mm, else NetsError."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        x = float("nan")
    if not (np.isfinite(x) and (x > 0 if positive else x >= 0)):
        raise NetsError("%s must be %s mm, got %r" % (what, "> 0" if positive else ">= 0", value))
    return x


def _unpack(value, cls, keys, name):
    """The ``keys`` of a cls instance, a dict or a tuple (missing trailing ones None)."""
    if isinstance(value, cls):
        return [getattr(value, k) for k in keys]
    if isinstance(value, dict):
        return [value.get(k) for k in keys]
    if isinstance(value, (tuple, list)) and 2 <= len(value) <= len(keys):
        return list(value) + [None] * (len(keys) - len(value))
    raise NetsError("%s: expected %s, a dict or a tuple (%s), got %s"
                    % (name, cls.__name__, ", ".join(keys), type(value).__name__))


def _pin(name, value):
    if isinstance(value, np.ndarray) or (isinstance(value, (tuple, list)) and len(value) != 2):
        value = (value, None)                          # a bare polygon
    poly, net = _unpack(value, PinCopper, ("polygon", "net"), "pin %s" % name)
    poly = _array(poly, "pin %s" % name, "pad polygon", 3)
    if len(poly) > 3 and np.allclose(poly[0], poly[-1]):
        poly = poly[:-1]                     # a closing repeat adds a zero-length edge only
    return poly, net


def _trace(name, value):
    pts, width, net, ends = _unpack(value, TraceCopper, ("points", "width", "net", "ends"),
                                    "trace %s" % name)
    pts = _array(pts, "trace %s" % name, "centre polyline", 2)
    width = _number(width, "trace %s: width" % name, positive=True)
    ends = (None, None) if ends is None else tuple(ends)
    if len(ends) != 2:
        raise NetsError("trace %s: ends must be (start pin, end pin), got %r" % (name, ends))
    return pts, width, net, ends


class _Copper:
    """All features as one set of pieces: A, B (n, 2), rad (n,), feat (n,), seg (n,) segment or
    edge index in its feature, t0, t1 (n,) the piece's span of that segment."""

    def __init__(self, pins, traces, reach):
        rows = [(str(n), True, *_pin(n, v), 0.0, (None, None)) for n, v in pins.items()]
        for n, v in traces.items():
            pts, width, net, ends = _trace(n, v)
            rows.append((str(n), False, pts, net, width / 2.0, ends))
        columns = [list(x) for x in zip(*rows)] if rows else [[] for _ in range(6)]
        self.names, self.is_pin, self.geom, self.declared, self.rad_of, self.ends = columns
        self.index = {n: i for i, n in enumerate(self.names)}
        if len(self.index) != len(self.names):
            dup = sorted({n for n in self.names if self.names.count(n) > 1})
            raise NetsError("feature names used by both a pin and a trace: %s" % ", ".join(dup))
        ab = [self.primitives(f) for f in range(len(self.geom))] or [(np.zeros((0, 2)),) * 2]
        A, B = np.vstack([a for a, _ in ab]), np.vstack([b for _, b in ab])
        counts = [len(a) for a, _ in ab][:len(self.geom)]        # without the empty filler
        feat = np.repeat(np.arange(len(self.geom)), counts).astype(int)
        seg = np.concatenate([np.arange(len(a)) for a, _ in ab]).astype(int)
        lengths = np.hypot(*(B - A).T)
        self.rmax = max(self.rad_of, default=0.0)
        self.h = max(reach + 2 * self.rmax, lengths.sum() / MAX_PIECES, 1e-3)
        # cut pieces no longer than h, so that a midpoint radius bounds every close pair
        cuts = np.maximum(1, np.ceil(lengths / self.h).astype(int))
        rep = np.repeat(np.arange(len(A)), cuts)
        k = np.arange(len(rep)) - np.repeat(np.cumsum(cuts) - cuts, cuts)
        self.t0, self.t1 = k / cuts[rep], (k + 1) / cuts[rep]
        d = (B - A)[rep]
        self.A = A[rep] + self.t0[:, None] * d
        self.B = A[rep] + self.t1[:, None] * d
        self.feat, self.seg = feat[rep], seg[rep]
        self.rad = np.asarray(self.rad_of)[self.feat]
        self.tree = cKDTree(0.5 * (self.A + self.B))

    def u_of(self, piece, tau):
        """Position along the feature (segment index + fraction) of piece parameter tau."""
        return self.seg[piece] + self.t0[piece] + tau * (self.t1[piece] - self.t0[piece])

    def primitives(self, f):
        """Segment ends A, B (k, 2) of feature f: a pad's closed edges, a trace's segments."""
        g = self.geom[f]
        return (g, np.roll(g, -1, axis=0)) if self.is_pin[f] else (g[:-1], g[1:])

    @cached_property
    def vertices_in_pads(self):
        """[(point feature, vertex index, pad feature)] for trace vertices and each pad's first
        vertex lying inside a pad."""
        sel = [g[:1] if self.is_pin[f] else g for f, g in enumerate(self.geom)]
        pts = np.vstack(sel + [np.zeros((0, 2))])
        owner = np.repeat(np.arange(len(sel)), [len(x) for x in sel]).astype(int)
        vidx = np.concatenate([np.arange(len(x)) for x in sel] + [[]]).astype(int)
        out = []
        for f, g in enumerate(self.geom):
            if not self.is_pin[f]:
                continue
            lo, hi = g.min(axis=0), g.max(axis=0)
            cand = np.flatnonzero((pts >= lo).all(axis=1) & (pts <= hi).all(axis=1)
                                  & (owner != f))
            if len(cand):
                inside = cand[point_in_polygon(pts[cand], g)]
                out += [(int(owner[i]), int(vidx[i]), f) for i in inside]
        return out


def _pairs(copper, max_gap):
    """{(fa, fb): (gap, location (2,), u on fa, u on fb)} for fa < fb with copper gap <= max_gap
    (gap < 0: overlap depth of the centre primitives' buffers)."""
    c = copper
    radius = c.h + 2 * c.rmax + max_gap + TOL
    ij = c.tree.query_pairs(radius, output_type="ndarray")
    best = {}
    if len(ij):
        i, j = ij[:, 0], ij[:, 1]
        swap = c.feat[i] > c.feat[j]
        i, j = np.where(swap, j, i), np.where(swap, i, j)
        keep = c.feat[i] != c.feat[j]
        i, j = i[keep], j[keep]
        d, s, t = segment_segment_distance(c.A[i], c.B[i], c.A[j], c.B[j])
        gap = d - c.rad[i] - c.rad[j]
        keep = gap <= max_gap
        i, j, d, s, t, gap = i[keep], j[keep], d[keep], s[keep], t[keep], gap[keep]
        p = c.A[i] + s[:, None] * (c.B[i] - c.A[i])
        q = c.A[j] + t[:, None] * (c.B[j] - c.A[j])
        unit = (q - p) / np.where(d > 0, d, 1.0)[:, None]
        # midway between the coppers; kept on pq so an overlap's point lies in both (a pad's
        # copper is its polygon, not a buffer around the edge)
        x = np.clip(0.5 * (d + c.rad[i] - c.rad[j]), 0.0, d)
        loc = p + x[:, None] * unit
        order = np.lexsort((gap, c.feat[j], c.feat[i]))
        fi, fj = c.feat[i][order], c.feat[j][order]
        first = np.ones(len(order), bool)
        first[1:] = (fi[1:] != fi[:-1]) | (fj[1:] != fj[:-1])
        for k in order[first]:
            best[(int(c.feat[i[k]]), int(c.feat[j[k]]))] = (
                float(gap[k]), loc[k], float(c.u_of(i[k], s[k])), float(c.u_of(j[k], t[k])))
    for f, v, pad in c.vertices_in_pads:
        key, u = (min(f, pad), max(f, pad)), float(v)       # vertex v is at u = v
        gap = -c.rad_of[f] if not c.is_pin[f] else 0.0
        if key not in best or gap < best[key][0]:
            us = (u, 0.0) if f < pad else (0.0, u)
            best[key] = (gap, c.geom[f][v].copy(), us[0], us[1])
    return best


def _end_contacts(copper):
    """{(trace, end 0|1): {feature: u on that feature}} of the features each trace end's cap
    touches."""
    c = copper
    tr = [f for f in range(len(c.geom)) if not c.is_pin[f]]
    out = {(f, e): {} for f in tr for e in (0, 1)}
    if not tr:
        return out
    E = np.array([c.geom[f][i] for f in tr for i in (0, -1)])
    own, which = np.repeat(tr, 2), [0, 1] * len(tr)
    lists = c.tree.query_ball_point(E, c.h / 2 + 2 * c.rmax + TOL)
    counts = np.array([len(x) for x in lists])
    k = np.repeat(np.arange(len(E)), counts)
    p = np.array([x for lst in lists for x in lst], dtype=int)
    if len(p):
        d, tau = point_segment_distance(E[k], c.A[p], c.B[p])
        gap = d - c.rad[own[k]] - c.rad[p]
        keep = np.flatnonzero((gap <= TOL) & (c.feat[p] != own[k]))
        keep = keep[np.argsort(gap[keep], kind="stable")]   # closest piece first: its u stays
        for kk, pp, tt in zip(k[keep], p[keep], tau[keep]):
            out[(int(own[kk]), which[kk])].setdefault(int(c.feat[pp]), float(c.u_of(pp, tt)))
    for f, v, pad in c.vertices_in_pads:
        if not c.is_pin[f] and v in (0, len(c.geom[f]) - 1):
            out[(f, 0 if v == 0 else 1)][pad] = 0.0
    return out


def _gap_to(copper, f, point, radius):
    """Copper gap (mm) of a disc (point, radius) to feature f."""
    a, b = copper.primitives(f)
    if copper.is_pin[f] and point_in_polygon(point[None, :], copper.geom[f])[0]:
        return 0.0
    d, _ = point_segment_distance(np.repeat(point[None, :], len(a), 0), a, b)
    return float(max(d.min() - radius - copper.rad_of[f], 0.0))


def copper_distances(pins, traces, max_distance):
    """[(name a, name b, gap mm, location (2,))] of every pair of features whose copper gap is
    <= max_distance (0 when they overlap); pins and traces as analyse_nets takes them."""
    copper = _Copper(dict(pins), dict(traces), float(max_distance))
    pairs = _pairs(copper, float(max_distance))
    return [(copper.names[a], copper.names[b], max(g, 0.0), loc)
            for (a, b), (g, loc, _, _) in sorted(pairs.items())]


# ------------------------------------------------------------------------------ analysis

def _intended(names, is_pin, declared, nets):
    """{net: [pin names]} and {pin: net} from the ``nets`` mapping, the pins' own nets and the
    traces' declared nets (a net may have traces only)."""
    intended, where = {}, {}
    for net, pins in (nets or {}).items():
        if isinstance(pins, str):
            raise NetsError("net %s: pins must be a list of pin names, got a string" % net)
        intended[str(net)] = [str(p) for p in pins]
        for p in intended[str(net)]:
            if where.setdefault(p, str(net)) != str(net):
                raise NetsError("pin %s is in net %s and in net %s" % (p, where[p], net))
    for f, name in enumerate(names):
        net = None if declared[f] is None else str(declared[f])
        if net is not None and is_pin[f]:
            if where.setdefault(name, net) != net:
                raise NetsError("pin %s: its copper says net %s, the nets say %s"
                                % (name, net, where[name]))
            if name not in intended.setdefault(net, []):
                intended[net].append(name)
        elif net is not None:
            intended.setdefault(net, [])
    return intended, where


def _labels(copper, where, adjacency):
    """Net label per feature (see the module docstring), None where no net reaches."""
    c = copper
    label = [None] * len(c.names)
    for f, name in enumerate(c.names):
        if c.is_pin[f]:
            label[f] = where.get(name)
        elif c.declared[f] is not None:
            label[f] = str(c.declared[f])
        else:
            from_ends = {where.get(p) for p in c.ends[f] if p is not None} - {None}
            if len(from_ends) == 1:
                label[f] = from_ends.pop()
    queue = deque(f for f in range(len(label)) if label[f] is not None)
    while queue:
        f = queue.popleft()
        for g in sorted(adjacency[f]):
            if label[g] is None:
                label[g] = label[f]
                queue.append(g)
    return label


def _cumulative(name, pts, value):
    """Cumulative resistance (k,) at the vertices of a trace from ohm or per-segment ohm."""
    seglen = np.hypot(*np.diff(pts, axis=0).T)
    r = np.asarray(value, dtype=float)
    if r.ndim == 0:
        total = seglen.sum()
        r = r * (seglen / total if total > 0 else np.full(len(seglen), 1.0 / len(seglen)))
    if r.shape != seglen.shape or not np.isfinite(r).all() or (r < 0).any():
        raise NetsError("trace %s: resistance must be ohm >= 0 or one value per segment (%d), "
                        "got %r" % (name, len(seglen), value))
    return np.concatenate([[0.0], np.cumsum(r)])


def _components(n, links):
    """Component label (n,) of n nodes joined by the (a, b) pairs in links."""
    a, b = (np.array([x[k] for x in links], dtype=int) for k in (0, 1))
    return connected_components(coo_matrix((np.ones(len(a)), (a, b)), shape=(n, n)),
                                directed=False)[1]


def _resistance_graph(copper, contacts, resistances):
    """(csr graph, {pin feature: node}): nodes are the pads and the contact points along the
    traces, merged where nothing resists between them; traces with no resistance left out."""
    c = copper
    known = {f: _cumulative(name, c.geom[f], resistances[name]) for f, name in
             enumerate(c.names) if not c.is_pin[f] and name in resistances}
    index = {(f, 0.0): f for f in range(len(c.names)) if c.is_pin[f]}
    zero, edges = [], []
    for fa, ua, fb, ub in contacts:
        if all(c.is_pin[f] or f in known for f in (fa, fb)):
            ka, kb = (fa, 0.0 if c.is_pin[fa] else ua), (fb, 0.0 if c.is_pin[fb] else ub)
            zero.append((index.setdefault(ka, len(c.names) + len(index)),
                         index.setdefault(kb, len(c.names) + len(index))))
    for f, cum in known.items():
        us = sorted(u for g, u in index if g == f)
        r = np.interp(us, np.arange(len(cum)), cum)
        for k in range(len(us) - 1):
            link = (index[(f, us[k])], index[(f, us[k + 1])])
            (zero if r[k + 1] <= r[k] else edges).append(link + (r[k + 1] - r[k],))
    n = len(c.names) + len(index)
    node = _components(n, zero)
    weight = {}
    for a, b, w in edges:                      # parallel edges: the lower resistance conducts
        key = (min(node[a], node[b]), max(node[a], node[b]))
        if key[0] != key[1]:
            weight[key] = min(w, weight.get(key, np.inf))
    rows, cols = (np.array([k[i] for k in weight], dtype=int) for i in (0, 1))
    graph = coo_matrix((list(weight.values()), (rows, cols)), shape=(n, n)).tocsr()
    return graph, {f: node[f] for f in range(len(c.names)) if c.is_pin[f]}


def analyse_nets(pins, traces, clearance, nets=None, resistances=None):
    """NetReport of the copper (see the module docstring).

    pins {name: PinCopper | (polygon (k, 2), net or None) | {"polygon", "net"}}; traces {name:
    TraceCopper | (points (k, 2), width[, net[, (start pin, end pin)]]) | {"points", "width",
    "net", "ends"}}; clearance mm (>= 0); nets {net: [pin names]} the intended connectivity
    (pins named there without copper are reported missing); resistances {trace: ohm or
    per-segment ohm (k-1,)} or None."""
    clearance = _number(clearance, "clearance", positive=False)
    c = _Copper(dict(pins or {}), dict(traces or {}), clearance)
    intended, where = _intended(c.names, c.is_pin, c.declared, nets)
    pairs = _pairs(c, max(clearance, TOL))
    ends = _end_contacts(c)
    n = len(c.names)
    touching = [ab for ab, pair in pairs.items() if pair[0] <= TOL]
    adjacency = [set() for _ in range(n)]
    for a, b in touching:
        adjacency[a].add(b), adjacency[b].add(a)
    labels = _labels(c, where, adjacency)
    island_of = _components(n, touching)
    islands = {}
    for f in range(n):
        islands.setdefault(island_of[f], []).append(c.names[f])

    shorts = []
    for (a, b), (gap, loc, _, _) in sorted(pairs.items()):
        la, lb = labels[a], labels[b]
        if la is None or lb is None or la == lb:
            continue
        same_part = (c.is_pin[a] and c.is_pin[b]
                     and c.names[a].rpartition(".")[0] == c.names[b].rpartition(".")[0] != "")
        if gap <= TOL or (gap < clearance and not same_part):
            shorts.append(Short(c.names[a], c.names[b], la, lb, max(gap, 0.0), loc, gap <= TOL))

    dangling, mismatches, contacts = [], [], []
    for (f, e), touched in ends.items():
        end_name = ("start", "end")[e]
        point = c.geom[f][0 if e == 0 else -1]
        if not touched:
            dangling.append(Dangling(c.names[f], end_name, point.copy()))
        declared = c.ends[f][e]
        g = None if declared is None else c.index.get(str(declared))
        is_pin = g is not None and c.is_pin[g]
        if declared is not None and not (is_pin and g in touched):
            mismatches.append(EndMismatch(c.names[f], end_name, str(declared),
                                          _gap_to(c, g, point, c.rad_of[f]) if is_pin else None))
        u_end = 0.0 if e == 0 else float(len(c.geom[f]) - 1)
        contacts += [(f, u_end, g, ug) for g, ug in touched.items()]
    for (a, b), (gap, _, ua, ub) in pairs.items():
        by_end = any(b in ends.get((a, e), ()) for e in (0, 1)) or \
            any(a in ends.get((b, e), ()) for e in (0, 1))
        if gap <= TOL and not by_end:
            contacts.append((a, ua, b, ub))

    graph, pin_node = (None, {}) if resistances is None else \
        _resistance_graph(c, contacts, resistances)
    results = {}
    for net, pin_names in intended.items():
        present = [p for p in pin_names if p in c.index and c.is_pin[c.index[p]]]
        missing = [p for p in pin_names if p not in present]
        groups = {}
        for p in present:
            groups.setdefault(island_of[c.index[p]], []).append(p)
        net_islands = list(groups.values()) + [[p] for p in missing]
        net_traces = [c.names[f] for f in range(n) if not c.is_pin[f] and labels[f] == net]
        pair_r, total = {}, None
        if resistances is not None:
            idx = [pin_node[c.index[p]] for p in present]
            dist = dijkstra(graph, directed=False, indices=idx) if idx else np.zeros((0, 0))
            for i, a in enumerate(pin_names):
                for b in pin_names[i + 1:]:
                    v = dist[present.index(a), idx[present.index(b)]] \
                        if a in present and b in present else np.inf
                    pair_r[(a, b)] = float(v) if np.isfinite(v) else None
            if all(t in resistances for t in net_traces):
                total = float(sum(_cumulative(t, c.geom[c.index[t]], resistances[t])[-1]
                                  for t in net_traces))
        resistance = pair_r.get(tuple(pin_names)) if len(pin_names) == 2 else total
        results[net] = NetResult(net, list(pin_names), net_traces, net_islands, missing,
                                 len(net_islands) > 1, resistance, pair_r)
    return NetReport(nets=results, shorts=shorts, dangling=dangling, end_mismatches=mismatches,
                     clearance_violations=[s for s in shorts if not s.touching],
                     islands=list(islands.values()), clearance=clearance,
                     labels={c.names[f]: labels[f] for f in range(n)})

