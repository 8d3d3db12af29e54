"""What a FormingSetup does when its recompute fails: one line in the report view, the reason
in StatusMessage ("ERROR: ..." / "CANCELLED: ..."), the previous results kept but marked stale
(ResultsStale, meshes greyed), and all of it undone by the next successful recompute.

One line: FreeCAD prints an exception leaving a Python execute() as its traceback plus
"<type>: <message>". For a user error (bad input: ValueError and its kin, an OSError, a cancel)
the traceback says nothing useful, so it is left out: ``sys.tracebacklimit`` is 0 while FreeCAD
formats the exception (its formatter honours it) and is put back by the next document event
(a property change, a recompute's end), and the exception's type prints as "iMold". A bug (any
other exception) keeps its traceback.
"""

import sys

import numpy as np

from ImoldWorkbench.app.freecad_env import ensure_freecad

FreeCAD = ensure_freecad()

STALE_PROPERTY = "ResultsStale"
# the stale look: the stretch colours mixed into a light grey (0 = grey only, 1 = unchanged)
STALE_COLOUR_WEIGHT = 0.15
STALE_GREY = 0.72


class Busy(RuntimeError):
    """A setup's recompute was asked for while another one is being computed (from an event
    the GUI processed while waiting)."""


class _PrintsAsImold(type):
    def __str__(cls):
        return "iMold"


class SetupRecomputeFailed(RuntimeError, metaclass=_PrintsAsImold):
    """What execute() raises for a user error: prints as "iMold: <message>" (one line)."""


def is_user_error(exc):
    """True for bad input, a cancel or an interrupt (one line, no traceback); False for a bug."""
    from ImoldWorkbench.Solver import SolveCancelled
    return isinstance(exc, (ValueError, OSError, SolveCancelled, Busy, KeyboardInterrupt))


def reason(exc):
    """The exception's message on one line."""
    return " ".join(str(exc).split()) or type(exc).__name__


def status_text(obj, exc):
    """The StatusMessage after a failed recompute."""
    from ImoldWorkbench.Solver import SolveCancelled
    kept = "; the results shown are from the last successful recompute (stale, greyed)" \
        if has_results(obj) else ""
    if isinstance(exc, KeyboardInterrupt):
        return "Interrupted: the previous results are kept" + kept
    if isinstance(exc, SolveCancelled):
        return "CANCELLED: %s%s" % (reason(exc), kept)
    return "ERROR: %s%s" % (reason(exc), kept)


def has_results(obj):
    fm = getattr(obj, "FormedMesh", None)
    return bool(getattr(obj, "SolveStamp", "")) and fm is not None and fm.Mesh.CountFacets > 0


def ensure_stale_property(obj):
    if STALE_PROPERTY not in obj.PropertiesList:
        obj.addProperty("App::PropertyBool", STALE_PROPERTY, "Results",
                        "True while the results shown are older than the inputs: the last "
                        "recompute failed or was cancelled (the meshes are greyed)")
    obj.setEditorMode(STALE_PROPERTY, 1)


def stale_colours(rgb):
    """The greyed version (m,3) of per-face colours rgb (m,3) in [0,1]."""
    rgb = np.asarray(rgb, dtype=float).reshape(-1, 3)
    return STALE_GREY + STALE_COLOUR_WEIGHT * (rgb - STALE_GREY)


def mark_stale(obj):
    """Flag the setup's kept results as stale and grey its meshes (if it has results)."""
    from ImoldWorkbench.app import fcmesh
    ensure_stale_property(obj)
    if not has_results(obj):
        return
    if not getattr(obj, STALE_PROPERTY):
        for child in (obj.FormedMesh, obj.SubstrateMesh):
            rgb = fcmesh.face_colors(child) if child is not None else None
            if rgb is not None and len(rgb) == child.Mesh.CountFacets and len(rgb):
                fcmesh.set_face_colors(child, stale_colours(rgb))
                child.purgeTouched()    # display only: nothing to recompute
    setattr(obj, STALE_PROPERTY, True)


def one_line_failure(obj, exc):
    """The exception execute() raises for ``exc`` (a user error): FreeCAD reports it as one
    line "iMold: forming setup '<label>' failed: <reason>" ("...'<label>': <reason>" for a
    cancel)."""
    from ImoldWorkbench.Solver import SolveCancelled
    what = ":" if isinstance(exc, (SolveCancelled, KeyboardInterrupt)) else " failed:"
    _suppress_traceback()
    return SetupRecomputeFailed("forming setup '%s'%s %s" % (obj.Label, what, reason(exc)))


# ------------------------------------------------------------------ sys.tracebacklimit
_SAVED = {"active": False, "limit": None, "had": False}


def _suppress_traceback():
    if not _SAVED["active"]:
        _SAVED.update(active=True, had=hasattr(sys, "tracebacklimit"),
                      limit=getattr(sys, "tracebacklimit", None))
    sys.tracebacklimit = 0
    _Restorer.ensure()


def restore_traceback_limit():
    """Put sys.tracebacklimit back (idempotent)."""
    if not _SAVED["active"]:
        return
    _SAVED["active"] = False
    if _SAVED["had"]:
        sys.tracebacklimit = _SAVED["limit"]
    elif hasattr(sys, "tracebacklimit"):
        del sys.tracebacklimit


class _Restorer:
    """A document observer (registered once) that restores the limit at the first document
    event after the failure was reported."""

    _instance = None

    @classmethod
    def ensure(cls):
        if cls._instance is None:
            cls._instance = cls()
            FreeCAD.addDocumentObserver(cls._instance)

    def _restore(self, *args):
        restore_traceback_limit()

    slotChangedObject = slotCreatedObject = slotDeletedObject = _restore
    slotBeforeRecomputeDocument = slotRecomputedDocument = _restore
    slotRecomputedObject = slotActivateDocument = slotDeletedDocument = _restore
    slotCreatedDocument = slotUndoDocument = slotRedoDocument = _restore
