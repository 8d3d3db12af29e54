"""The ``Type`` of every iMold proxy ("Imold::<Kind>") and the one test for it."""

FORMING_SETUP = "Imold::FormingSetup"
INK = "Imold::Ink"
TRACE = "Imold::Trace"
REPORT = "Imold::Report"
RESIDUAL_MAP = "Imold::ResidualMap"
COMPONENT = "Imold::Component"
NET = "Imold::Net"
SAFE_ZONE_OVERLAY = "Imold::SafeZoneOverlay"
PRINT_LAYER = "Imold::PrintLayer"
CALIBRATION_MOLD = "Imold::CalibrationMold"

ALL_TYPES = (FORMING_SETUP, INK, TRACE, REPORT, RESIDUAL_MAP, COMPONENT, NET, SAFE_ZONE_OVERLAY,
             PRINT_LAYER, CALIBRATION_MOLD)


def type_of(obj):
    """The iMold Type of a document object ('' for anything else, deleted objects included)."""
    try:
        proxy = getattr(obj, "Proxy", None)
    except Exception:  # a deleted object raises on attribute access
        return ""
    t = getattr(proxy, "Type", "")
    return t if isinstance(t, str) else ""


def is_of_type(obj, type_name):
    """True when obj is an iMold document object of that Type (e.g. object_types.TRACE)."""
    return type_of(obj) == type_name
