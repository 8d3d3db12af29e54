"""The iMold report: an App::FeaturePython (Report proxy) and its Spreadsheet labelled
"iMold report", one row per trace with status and results, then (after an empty row) one row
per component and one per net, each block under its own header; rewritten whole once per document recompute (a document
observer), failed objects included (ERROR rows).

Rows come from the document's objects whose proxy has ``report_row(obj)`` (traces; components
and nets, whose rows carry ``"kind": "component"`` / ``"net"``), so this module knows the row formats but no object
class.
"""

from ImoldWorkbench.app.freecad_env import ensure_freecad
from ImoldWorkbench.app.properties import add_properties
from ImoldWorkbench.objects import object_types, read_scope
from ImoldWorkbench.objects.proxy_base import ProxyBase

FreeCAD = ensure_freecad()

STATE_VERSION = 1
REPORT_LABEL = "iMold report"
REPORT_COLUMNS = ["Trace", "Label", "Status", "Length2D_mm", "Length3D_mm", "Strain_%",
                  "MaxLocalStrain_%", "Width3DMin_mm", "Resistance2D_ohm", "Resistance3D_ohm",
                  "Ink", "Reasons"]
COMPONENT_COLUMNS = ["Component", "Label", "Status", "Reference", "Value", "Package", "X_mm",
                     "Y_mm", "Rotation_deg", "MaxStrain_%", "ArealMin", "ArealMax",
                     "Flatness_mm", "Tilt_deg", "MinPadDistance_mm", "Margin", "Reasons"]
NET_COLUMNS = ["Net", "Label", "Status", "NetName", "Pins", "Traces", "Islands", "Unrouted",
               "Shorts", "Dangling", "Resistance3D_ohm", "Clearance_mm", "Reasons"]
STATUS_BACKGROUND = {"PASS": (0.78, 0.94, 0.78), "FAIL": (1.0, 0.78, 0.78),
                     "ERROR": (1.0, 0.9, 0.6)}


class Report(ProxyBase):
    """Proxy of the ImoldReport object: writes one row per trace and per component into the
    "iMold report" sheet."""

    TYPE = object_types.REPORT
    STATE_VERSION = STATE_VERSION

    def __init__(self, obj):
        super().__init__(obj)
        # No links to the traces: a dependency would make FreeCAD skip the report whenever one
        # trace fails, and ask "referencing objects might break" on every trace deletion. The
        # traces refresh the sheet themselves (refresh_report). Reports saved by older versions
        # still carry a Traces link list; it is no longer read.
        add_properties(obj, [("App::PropertyLink", "Sheet", "Report", "The report spreadsheet",
                               None)])

    def execute(self, obj):
        refresh_report(obj.Document)

    def onDocumentRestored(self, obj):
        self.Type = self.TYPE


def report_object(doc, create=True):
    """The document's ImoldReport object (created with its sheet if missing and create)."""
    for o in doc.Objects:
        if object_types.is_of_type(o, object_types.REPORT):
            return o
    if not create:
        return None
    rep = doc.addObject("App::FeaturePython", "ImoldReport")
    Report(rep)
    sheet = doc.addObject("Spreadsheet::Sheet", "ImoldReportSheet")
    sheet.Label = REPORT_LABEL
    rep.Sheet = sheet
    return rep


def refresh_report(doc):
    """Rewrite the report sheet from every trace and component in doc, failed ones included
    (ERROR rows), and drop rows of deleted ones."""
    rep = report_object(doc, create=False)
    if rep is None or rep.Sheet is None:
        return
    write_sheet(rep.Sheet, report_rows(doc))


def report_rows(doc):
    """The rows of every object in doc that reports (its proxy has report_row(obj)), in
    document order."""
    rows = []
    for o in doc.Objects:
        row = getattr(getattr(o, "Proxy", None), "report_row", None)
        if callable(row):
            rows.append(row(o))
    return rows


class _ReportRefresher:
    """Document observer: refreshes the report of each document in which a trace executed, once
    when its recompute has finished (not once per trace: the sheet is rewritten whole); first
    it calls ``after_recompute(obj)`` of every proxy that has one."""

    def __init__(self):
        self.pending = set()

    def slotRecomputedDocument(self, doc):
        if doc.Name not in self.pending:
            return
        self.pending.discard(doc.Name)
        with read_scope.reading(doc):      # the hooks write results only: one analysis for all
            for o in doc.Objects:
                # results that depend on objects they do not link (a net on every copper of its
                # sheet) are brought up to date now that everything else has recomputed
                hook = getattr(getattr(o, "Proxy", None), "after_recompute", None)
                if callable(hook):
                    try:
                        hook(o)
                    except Exception as exc:
                        FreeCAD.Console.PrintWarning("iMold: %s not refreshed: %s\n"
                                                     % (o.Label, exc))
        try:
            refresh_report(doc)
        except Exception as exc:  # the sheet is a view of the results: never fail over it
            FreeCAD.Console.PrintWarning("iMold: report not refreshed: %s\n" % exc)


_REFRESHER = None


def _report_refresher():
    global _REFRESHER
    if _REFRESHER is None:
        _REFRESHER = _ReportRefresher()
        FreeCAD.addDocumentObserver(_REFRESHER)
    return _REFRESHER


def _cell(x, scale=1.0):
    return "" if x is None else repr(scale * x)


def _trace_cells(r):
    return [_text(r["name"]), _text(r["label"]), _text(r["status"]),
            _cell(r["length2d_mm"]), _cell(r["length3d_mm"]), _cell(r["strain"], 100.0),
            _cell(r["max_local_strain"], 100.0), _cell(r["width3d_min_mm"]),
            _cell(r["resistance2d_ohm"]), _cell(r["resistance3d_ohm"]),
            _text(r["ink"] or ""), _text("; ".join(r["reasons"]))]


def _component_cells(r):
    return [_text(r["name"]), _text(r["label"]), _text(r["status"]), _text(r["reference"]),
            _text(r["value"]), _text(r["package"]), _cell(r["x_mm"]), _cell(r["y_mm"]),
            _cell(r["rotation_deg"]), _cell(r["max_strain"], 100.0), _cell(r["areal_min"]),
            _cell(r["areal_max"]), _cell(r["flatness_mm"]), _cell(r["tilt_deg"]),
            _cell(r["min_pad_distance_mm"]), _cell(r["margin"]), _text("; ".join(r["reasons"]))]


def _net_cells(r):
    return [_text(r["name"]), _text(r["label"]), _text(r["status"]), _text(r["net"]),
            _text(" ".join(r["pins"])), _text(", ".join(r["traces"])),
            "" if r["islands"] is None else repr(r["islands"]), _text("; ".join(r["unrouted"])),
            repr(len(r["shorts"])), repr(len(r["dangling"])), _cell(r["resistance3d_ohm"]),
            _cell(r["clearance_mm"]), _text("; ".join(r["reasons"]))]


# (row kind, header, cells of one row): the trace block first (its header is row 1, as in
# files of 0.1.0), each further block after an empty row
SECTIONS = [("trace", REPORT_COLUMNS, _trace_cells),
            ("component", COMPONENT_COLUMNS, _component_cells),
            ("net", NET_COLUMNS, _net_cells)]


def _text(s):
    return "'" + str(s)


def row_kind(row):
    """"trace", "component" ... of a report row: its "kind", else "trace" for a trace row (they
    carry no kind, as in 0.1.0), else None (a row this sheet has no block for is left out)."""
    return row.get("kind") or ("trace" if "length2d_mm" in row else None)


def write_sheet(sheet, rows):
    """Rewrite the report sheet: per kind of row (traces, then components if any), a header row
    and one row per dict; the Status cell (column C) coloured."""
    sheet.clearAll()
    cols = "ABCDEFGHIJKLMNOPQRSTUVWXYZ"
    line = 1
    for kind, header, cells in SECTIONS:
        block = [r for r in rows if row_kind(r) == kind]
        if kind != "trace" and not block:
            continue
        if line > 1:
            line += 1                 # an empty row ends the block above
        for j, h in enumerate(header):
            sheet.set("%s%d" % (cols[j], line), _text(h))
        sheet.setStyle("A%d:%s%d" % (line, cols[len(header) - 1], line), "bold", "add")
        for r in block:
            line += 1
            for j, v in enumerate(cells(r)):
                if v:
                    sheet.set("%s%d" % (cols[j], line), v)
            colour = STATUS_BACKGROUND.get(r["status"])
            if colour is not None:
                sheet.setBackground("C%d" % line, colour)
        line += 1
    sheet.recompute()
    sheet.purgeTouched()


def request_refresh(doc):
    """Rewrite doc's report once its current recompute has finished (what a trace calls from its
    execute, failed or not)."""
    _report_refresher().pending.add(doc.Name)
