"""Which document objects a GUI command acts on: the mold among a selection, the forming setup
of a selection, calibration molds, and an object's error after a recompute."""

from ImoldWorkbench.app.mold_shape import has_single_solid
from ImoldWorkbench.objects import object_types


def is_forming_setup(obj):
    return object_types.is_of_type(obj, object_types.FORMING_SETUP)


def is_calibration_mold(obj):
    """A mold inserted by 'Insert calibration mold' (it carries its kind and parameters)."""
    return "CalibrationKind" in getattr(obj, "PropertiesList", ()) and \
        "CalibrationParameters" in obj.PropertiesList


def mold_candidates(doc):
    """Document objects usable as a mold: exactly one solid, not a mesh or a setup."""
    return [o for o in doc.Objects if not is_forming_setup(o)
            and not o.isDerivedFrom("Mesh::Feature") and has_single_solid(o)]


def has_mold_candidate(doc):
    """doc holds at least one object usable as a mold (stops at the first: IsActive asks often)."""
    return doc is not None and any(
        not is_forming_setup(o) and not o.isDerivedFrom("Mesh::Feature") and has_single_solid(o)
        for o in doc.Objects)


def pattern_sources(doc, selected):
    """What 'Export print pattern' can act on: the selected calibration molds or forming setups,
    else the selected mold solids, else (nothing selected) the document's only calibration
    mold; a list (one item = something to act on)."""
    sel = [o for o in selected if o.Document == doc]
    src = [o for o in sel if is_calibration_mold(o) or is_forming_setup(o)]
    if not src:
        src = [o for o in sel if has_single_solid(o) and not o.isDerivedFrom("Mesh::Feature")]
    if not sel:
        cands = [o for o in doc.Objects if is_calibration_mold(o)]
        src = cands if len(cands) == 1 else []
    return src


def _solid_count(obj):
    shape = getattr(obj, "Shape", None)
    try:
        return 0 if shape is None or shape.isNull() else len(shape.Solids)
    except Exception:  # some Shape-like attributes are not Part shapes
        return 0


def pick_mold(selected):
    """Choose the mold among the selected objects.

    selected: list of document objects. Returns (obj, None) or (None, message) with the reason
    nothing suitable was found, phrased for the user.
    """
    if not selected:
        return None, ("Select the mold (a Part or PartDesign solid) in the tree or the 3D view, "
                      "then run 'New forming setup'.")
    solids, several = [], []
    for obj in selected:
        if is_forming_setup(obj) or obj.isDerivedFrom("Mesh::Feature") or obj in solids:
            continue
        if has_single_solid(obj):
            solids.append(obj)
        elif _solid_count(obj) > 1:
            several.append(obj)
    if not solids:
        if several:
            return None, ("'%s' holds %d solids; a mold must be one solid (fuse them first)."
                          % (several[0].Label, _solid_count(several[0])))
        names = ", ".join(o.Label for o in selected)
        return None, ("The selection (%s) contains no solid. Select the mold: a Part or "
                      "PartDesign object whose shape is a solid." % names)
    if len(solids) > 1:
        names = ", ".join(o.Label for o in solids)
        return None, "Select exactly one mold solid (selected: %s)." % names
    return solids[0], None


def setup_for(doc, selected):
    """The FormingSetup among the selection (or owning a selected mesh or substrate sketch),
    else the document's only one, else None."""
    setups = [o for o in doc.Objects if is_forming_setup(o)]
    for o in selected:
        if is_forming_setup(o):
            return o
        for s in setups:
            if o in (s.FormedMesh, s.SubstrateMesh) or getattr(o, "ImoldSetup", None) == s:
                return s
    return setups[0] if len(setups) == 1 else None


def object_error(obj):
    """A short error text if obj is in an error state after recompute, else None."""
    state = list(getattr(obj, "State", []) or [])
    if "Invalid" in state or "Error" in state:
        msg = ""
        for prop in ("StatusMessage", "Status", "ErrorMessage"):
            if prop in obj.PropertiesList:
                msg = str(getattr(obj, prop))
                if msg:
                    break
        for prefix in ("failed:", "error:", "cancelled:"):
            if msg.lower().startswith(prefix):
                msg = msg[len(prefix):].strip()
                break
        return msg or "state %s" % ", ".join(state)
    return None


def has_results(setup):
    """The setup has been solved: its FormedMesh and SubstrateMesh hold a map."""
    return bool(getattr(setup, "SolveStamp", "")) and getattr(setup, "FormedMesh", None) is not None \
        and getattr(setup, "SubstrateMesh", None) is not None


def any_setup_with_results(doc):
    """doc has a forming setup with results (what the component / net / print commands need)."""
    return doc is not None and any(is_forming_setup(o) and has_results(o) for o in doc.Objects)


def solved_setup(doc, selected):
    """The forming setup the selection means (or the document's only one) when it has results;
    else None after saying so (gui.messages)."""
    from ImoldWorkbench.gui.messages import message
    setup = setup_for(doc, selected)
    if setup is None or not has_results(setup):
        message("Select a forming setup with results first.")
        return None
    return setup
