"""Ink (App::FeaturePython): an ink record in the document (sheet resistance, strain limit, rules,
g table; see Solver/ink.py), created from a JSON record by make_ink."""

from ImoldWorkbench.app.freecad_env import ensure_freecad
from ImoldWorkbench.app.properties import add_properties
from ImoldWorkbench.app.units import to_mm
from ImoldWorkbench.objects import object_types
from ImoldWorkbench.objects.proxy_base import ProxyBase

FreeCAD = ensure_freecad()

STATE_VERSION = 1


INK_PROPERTIES = [
    ("App::PropertyString", "InkName", "Ink", "Name of the ink", ""),
    ("App::PropertyFloat", "SheetResistance", "Ink", "Sheet resistance at print thickness, ohm/sq",
     0.03),
    ("App::PropertyFloat", "PrintThickness", "Ink", "Print thickness, um (informative)", 10.0),
    ("App::PropertyFloat", "StrainLimit", "Rules", "Strain above this fails (fraction)", 0.35),
    ("App::PropertyLength", "MinWidth", "Rules", "Formed width below this fails (0 = no rule)", 0.0),
    ("App::PropertyFloat", "ResistanceBudget", "Rules",
     "Resistance per trace above this fails, ohm (0 = no rule)", 0.0),
    ("App::PropertyFloatList", "GStrain", "Table", "g table: strain column (fraction)", None),
    ("App::PropertyFloatList", "GMultiplier", "Table", "g table: resistance multiplier column",
     None),
    ("App::PropertyBool", "Example", "Ink", "The numbers are an example to replace", False),
    ("App::PropertyString", "Note", "Ink", "Notes / provenance", ""),
    ("App::PropertyString", "Source", "Ink", "File the record was read from", ""),
]


class InkRecord(ProxyBase):
    """Proxy of an Ink document object."""

    TYPE = object_types.INK
    STATE_VERSION = STATE_VERSION

    def __init__(self, obj):
        super().__init__(obj)
        add_properties(obj, INK_PROPERTIES)

    def execute(self, obj):
        try:
            ink_from_object(obj)      # validates; raises InkError (a ValueError) naming the field
        except Exception as exc:
            self.last_error = exc
            raise
        self.last_error = None

    def onDocumentRestored(self, obj):
        add_properties(obj, INK_PROPERTIES)


def ink_from_object(obj):
    """Solver Ink from an Ink document object (raises InkError for bad values)."""
    from ImoldWorkbench.Solver.ink import Ink
    minw = to_mm(obj.MinWidth)
    return Ink(name=obj.InkName or obj.Label, sheet_resistance=float(obj.SheetResistance),
               g_strain=list(obj.GStrain), g_multiplier=list(obj.GMultiplier),
               print_thickness=float(obj.PrintThickness), strain_limit=float(obj.StrainLimit),
               min_width=minw if minw > 0 else None,
               resistance_budget=float(obj.ResistanceBudget) if obj.ResistanceBudget > 0 else None,
               example=bool(obj.Example), note=obj.Note, source=obj.Label)


def make_ink(doc, path=None, name="Ink"):
    """Create an Ink object from a JSON ink record (default: the InkFile preference, else the
    shipped EXAMPLE ink, whose placeholder strain limit gives way to the TraceStrainLimit
    preference; app/preferences).

    Validated before the document is touched (InkError on a bad record or g table).
    """
    from ImoldWorkbench.app import preferences
    from ImoldWorkbench.Solver.ink import load_ink
    ink = load_ink(path or preferences.ink_path())
    strain_limit = preferences.trace_strain_limit(ink)
    obj = doc.addObject("App::FeaturePython", name)
    InkRecord(obj)
    obj.InkName = ink.name
    obj.Label = name if not ink.example else "Ink (EXAMPLE)"
    obj.SheetResistance = float(ink.sheet_resistance)
    obj.PrintThickness = float(ink.print_thickness)
    obj.StrainLimit = strain_limit
    obj.MinWidth = float(ink.min_width or 0.0)
    obj.ResistanceBudget = float(ink.resistance_budget or 0.0)
    obj.GStrain = [float(x) for x in ink.g_strain]
    obj.GMultiplier = [float(x) for x in ink.g_multiplier]
    obj.Example = bool(ink.example)
    obj.Note = ink.note
    obj.Source = ink.source
    return obj


def default_ink(doc):
    """The document's first Ink object, or a new one with the example record."""
    for o in doc.Objects:
        if object_types.is_of_type(o, object_types.INK):
            return o
    return make_ink(doc)
