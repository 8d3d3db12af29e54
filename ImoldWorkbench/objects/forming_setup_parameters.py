"""FormingSetup parameters and results as data (type, name, group, tooltip, default), and their
validation: one rule per parameter, shared by the object, the scripting API, the CLI and the
task panel. Lengths are mm (numbers, Quantities or strings like "20 mm"). Alpha, Tolerance and
SolvedAlpha are App::PropertyPrecision so that the property editor shows every digit (files
saved with App::PropertyFloat are converted on opening, app/properties.py).
"""

import re

import numpy as np

from ImoldWorkbench.app.units import to_mm

BOUNDARY_MODES = ["clamped", "free"]
FRAME_MODES = ["Margin", "SheetSize"]
PETG_ALPHA = 0.2143

# (type, name, group, tooltip, default); user-settable parameters, in the order shown.
PARAMETERS = [
    # Global: the mold may sit inside an App::Part while the setup does not.
    ("App::PropertyLinkGlobal", "Mold", "Mold", "The mold solid (Part/PartDesign object)", None),
    ("App::PropertyInteger", "BaseFace", "Mold",
     "0-based index of the base face in Mold.Shape.Faces (Face<k> is k-1); -1 = automatic", -1),
    ("App::PropertyVector", "DrawDirection", "Mold", "Draw (forming) direction", (0.0, 0.0, 1.0)),
    ("App::PropertyBool", "AllowUndercuts", "Mold",
     "Map even if the mold has undercuts (a straight draw cannot reach them)", False),
    ("App::PropertyEnumeration", "Boundary", "Sheet",
     "clamped: sheet held at the clamp frame, uv are absolute sheet coordinates; "
     "free: mold faces only, rigid motion pinned", BOUNDARY_MODES),
    ("App::PropertyEnumeration", "FrameMode", "Sheet",
     "Clamp frame from a margin around the mold footprint or from a sheet size", FRAME_MODES),
    ("App::PropertyLength", "Margin", "Sheet", "Skirt width between footprint and clamp frame", 20.0),
    ("App::PropertyLength", "SheetWidth", "Sheet", "Sheet size across the first sheet axis (FrameMode SheetSize)", 0.0),
    ("App::PropertyLength", "SheetHeight", "Sheet", "Sheet size across the second sheet axis (FrameMode SheetSize)", 0.0),
    ("App::PropertyLength", "SheetThickness", "Material", "Initial sheet thickness", 0.75),
    ("App::PropertyPrecision", "Alpha", "Material",
     "Material parameter in [0,1]: 0 = as-rigid-as-possible, 1 = conformal; 0.2143 = PETG", PETG_ALPHA),
    ("App::PropertyLength", "MeshSize", "Solver", "Target triangle edge length (the finest, "
     "with AdaptiveMesh)", 2.0),
    ("App::PropertyBool", "AdaptiveMesh", "Solver",
     "Finer on curvature and near feature edges, up to 4x MeshSize on flat regions (MeshSize "
     "is then the finest size); off: uniform MeshSize", True),
    ("App::PropertyPrecision", "Tolerance", "Solver", "Relative energy change at which the solve stops", 1e-8),
    ("App::PropertyInteger", "MaxIterations", "Solver", "Iteration cap of the local/global solve", 1000),
    ("App::PropertyLength", "SubstrateGap", "Sheet", "Gap between mold and the displayed substrate", 20.0),
]

# Read-only results (type, name, tooltip).
RESULTS = [
    ("App::PropertyLink", "FormedMesh", "Formed surface S (Mesh::Feature child)"),
    ("App::PropertyLink", "SubstrateMesh", "Flat substrate D (Mesh::Feature child), points (u,v,0)"),
    ("App::PropertyString", "StatusMessage", "Outcome of the last recompute"),
    ("App::PropertyInteger", "Iterations", "Solver iterations"),
    ("App::PropertyFloat", "Energy", "Final energy of the forming map (mm^2)"),
    ("App::PropertyBool", "Converged", "Whether the solve reached the tolerance"),
    ("App::PropertyInteger", "Triangles", "Triangles of S"),
    ("App::PropertyInteger", "Vertices", "Vertices of S"),
    ("App::PropertyFloat", "MaxStretch", "Largest principal stretch of D->S"),
    ("App::PropertyFloat", "MinStretch", "Smallest principal stretch of D->S"),
    ("App::PropertyFloat", "MaxArealStretch", "Largest areal stretch (area on S / area on D), "
     "over all triangles (ThinnestUnreliable: it comes from an unreliable one)"),
    ("App::PropertyFloat", "MinArealStretch", "Smallest areal stretch"),
    ("App::PropertyFloat", "MinThicknessRatio", "Smallest predicted t/t0 = 1/(l1*l2), over all "
     "triangles (ThinnestUnreliable: it comes from an unreliable one)"),
    ("App::PropertyLength", "MinThickness", "SheetThickness * MinThicknessRatio"),
    ("App::PropertyVector", "ThinnestPoint", "Centroid on S of the thinnest triangle (mm), over "
     "all triangles"),
    ("App::PropertyFloatList", "SheetFrame", "Clamp frame umin, umax, vmin, vmax in sheet coordinates (free: substrate bounding box)"),
    ("App::PropertyPrecision", "SolvedAlpha", "Alpha the stored meshes were solved with"),
    ("App::PropertyString", "SolvedBoundary", "Boundary mode the stored meshes were solved with"),
    ("App::PropertyVector", "SolvedDrawDirection", "Draw direction the stored meshes were solved with"),
    ("App::PropertyFloat", "MinAngleP1", "1st percentile of the triangles' minimum angle (deg)"),
    ("App::PropertyFloat", "MeshSeconds", "Tessellation time (s)"),
    ("App::PropertyFloat", "SolveSeconds", "Forming-map solve time (s)"),
    ("App::PropertyInteger", "FoldedTriangles", "Triangles whose substrate image is inverted (should be 0)"),
    ("App::PropertyInteger", "UndercutCount", "Undercut faces found (mapped only if AllowUndercuts)"),
    ("App::PropertyFloatList", "ColorRange", "Areal stretch at the blue and red ends of the colours"),
    ("App::PropertyStringList", "Warnings", "Warnings of the last recompute, each naming where "
     "(mm): mold features below the mesh resolution, mesh quality under the bar (>= 99 % of "
     "triangles with a minimum angle >= 20 deg)"),
    ("App::PropertyInteger", "UnreliableTriangles", "Triangles whose numbers are unreliable: "
     "minimum angle < 20 deg, or within half a mesh size of a mold feature below the mesh "
     "resolution"),
    ("App::PropertyIntegerList", "UnreliableFacets", "0-based FormedMesh/SubstrateMesh facet "
     "indices of the UnreliableTriangles"),
    ("App::PropertyBool", "ThinnestUnreliable", "The thinnest triangle (MinThicknessRatio, "
     "MinThickness, MaxArealStretch, ThinnestPoint) is unreliable: read the Reliable* results"),
    ("App::PropertyFloat", "ReliableMinThicknessRatio", "Smallest t/t0 over the reliable "
     "triangles only (= MinThicknessRatio when none is unreliable; 0 when none is reliable or "
     "an older file not recomputed yet)"),
    ("App::PropertyFloat", "ReliableMaxArealStretch", "Largest areal stretch over the reliable "
     "triangles only (0 when none is reliable, or not computed yet)"),
    ("App::PropertyVector", "ReliableThinnestPoint", "Centroid on S of the thinnest reliable "
     "triangle (mm)"),
    ("App::PropertyString", "SolveStamp", "Identifies the stored solution (changes on every solve)"),
    ("App::PropertyString", "RecomputeKind", "What the last recompute did: full (tessellated and "
     "solved), re-solve (solved again on the saved mesh), results (the saved map kept) or cached "
     "(a mesh of this session restored, not re-meshed)"),
    ("App::PropertyString", "MeshKey", "Digest of what the saved mesh depends on (mold geometry, "
     "mesh and frame parameters)"),
    ("App::PropertyString", "SolveKey", "Digest of what the saved map depends on (MeshKey, Alpha, "
     "Tolerance, MaxIterations)"),
]

PARAMETER_NAMES = [p[1] for p in PARAMETERS if p[1] != "Mold"]
_LENGTHS = {p[1] for p in PARAMETERS if p[0] == "App::PropertyLength"}


# FreeCAD's App::PropertyInteger is a C long: 32 bits on some platforms. Refuse what would
# overflow (or wrap) there before it reaches FreeCAD.
INT32_MAX = 2 ** 31 - 1
_NUMBERS = _LENGTHS | {"Alpha", "Tolerance", "BaseFace", "MaxIterations"}


def _is_bool(value):
    return isinstance(value, (bool, np.bool_))


def given_text(value):
    """A user's value as given: repr of numbers (1.0000001, not %g's 1), str of Quantities."""
    if isinstance(value, (float, np.floating)):
        return repr(float(value))
    if isinstance(value, (int, np.integer)) and not _is_bool(value):
        return repr(int(value))
    if hasattr(value, "UserString"):
        return str(value.UserString)
    return repr(value)


def check_parameter(name, value):
    """Validate one user parameter; returns the normalised value, raises ValueError naming it
    and echoing the value as given. Booleans are not numbers.

    Lengths come back as float mm, DrawDirection as a 3-tuple, enumerations as str.
    """
    if name not in PARAMETER_NAMES:
        raise ValueError("unknown FormingSetup property %r (valid: %s)"
                         % (name, ", ".join(PARAMETER_NAMES)))
    if name in _NUMBERS and _is_bool(value):
        raise ValueError("FormingSetup property %s must be a number, got %r" % (name, value))
    try:
        if name in _LENGTHS:
            v = to_mm(value)
        elif name == "Alpha" or name == "Tolerance":
            v = float(value)
        elif name in ("BaseFace", "MaxIterations"):
            if isinstance(value, (int, np.integer)):
                v = int(value)
            else:
                f = float(value)     # 3.0 is fine, 2.5 and nan are not
                if not f.is_integer():
                    raise ValueError
                v = int(f)
        elif name in ("AllowUndercuts", "AdaptiveMesh"):
            if not _is_bool(value):
                raise ValueError
            v = bool(value)
        elif name == "DrawDirection":
            c = (value.x, value.y, value.z) if hasattr(value, "x") else tuple(value)
            if any(_is_bool(x) for x in c):
                raise ValueError
            v = tuple(float(x) for x in c)
            if len(v) != 3:
                raise ValueError
        else:
            v = str(value)
    except (TypeError, ValueError, AttributeError, OverflowError):
        raise ValueError("FormingSetup property %s: invalid value %s"
                         % (name, given_text(value))) from None
    bad = None
    if isinstance(v, float) and not np.isfinite(v):
        bad = "must be finite"
    elif name == "Alpha" and not 0.0 <= v <= 1.0:
        bad = "must lie in [0, 1]"
    elif name in ("MeshSize", "SheetThickness", "Tolerance") and not v > 0:
        bad = "must be > 0"
    elif name in ("Margin", "SubstrateGap", "SheetWidth", "SheetHeight") and v < 0:
        bad = "must be >= 0"
    elif name == "MaxIterations" and not 1 <= v <= INT32_MAX:
        bad = "must be an integer in [1, %d]" % INT32_MAX
    elif name == "BaseFace" and not -1 <= v <= INT32_MAX:
        bad = "must be -1 (automatic) or a face index >= 0"
    elif name == "Boundary" and v not in BOUNDARY_MODES:
        bad = "must be one of %s" % ", ".join(BOUNDARY_MODES)
    elif name == "FrameMode" and v not in FRAME_MODES:
        bad = "must be one of %s" % ", ".join(FRAME_MODES)
    elif name == "DrawDirection" and (not np.all(np.isfinite(v)) or np.linalg.norm(v) == 0):
        bad = "must be a non-zero finite vector"
    if bad:
        raise ValueError("FormingSetup property %s = %s %s" % (name, given_text(value), bad))
    return v


def read_parameters(obj):
    """All parameters of a FormingSetup object, validated (dict name -> value)."""
    return check_parameters({name: getattr(obj, name) for name in PARAMETER_NAMES})


def check_parameters(values):
    """Validate a full set of parameter values {name: value} (PARAMETER_NAMES), each and
    together; returns {name: checked value}. ValueError naming the first bad one."""
    params = {name: check_parameter(name, values[name]) for name in PARAMETER_NAMES}
    check_frame(params)
    return params


def check_frame(params):
    """The clamp frame rules of a clamped sheet ({name: checked value}; absent names are
    skipped): SheetSize needs SheetWidth and SheetHeight > 0, Margin needs Margin > 0 (a zero
    skirt leaves the sheet nothing to be clamped by)."""
    if params.get("Boundary", "clamped") != "clamped":
        return
    mode = params.get("FrameMode")
    need = {"SheetSize": ("SheetWidth", "SheetHeight"), "Margin": ("Margin",)}.get(mode, ())
    for name in need:
        if name in params and not params[name] > 0:
            raise ValueError("FormingSetup property %s = %s must be > 0 when FrameMode is %s"
                             % (name, given_text(params[name]), mode))


def _snake(name):
    return re.sub(r"(?<!^)(?=[A-Z])", "_", name).lower()


_ALIASES = {}
for _n in PARAMETER_NAMES:
    _ALIASES[_n] = _n
    _ALIASES[_snake(_n)] = _n


def normalise_name(key):
    """The property name for a keyword (``mesh_size`` -> ``MeshSize``, ``material`` ->
    ``Material``); an unknown keyword comes back as given."""
    if key in ("material", "Material"):
        return "Material"
    return _ALIASES.get(key, key)


def normalise_properties(properties):
    """Validate keyword properties; returns {ObjectPropertyName: value}.

    Raises TypeError for an unknown name and ValueError (naming the property) for a bad value.
    """
    out = {}
    for key, value in properties.items():
        name = _ALIASES.get(key)
        if name is None:
            raise TypeError("unknown FormingSetup property %r (valid: %s)"
                            % (key, ", ".join(PARAMETER_NAMES)))
        if name in out:
            raise TypeError("FormingSetup property %s given twice" % name)
        out[name] = check_parameter(name, value)
    if ("SheetWidth" in out or "SheetHeight" in out) and "FrameMode" not in out:
        out["FrameMode"] = "SheetSize"  # giving a sheet size means: frame from the sheet size
    if out.get("FrameMode") == "SheetSize" and out.get("Boundary", "clamped") == "clamped":
        for name in ("SheetWidth", "SheetHeight"):
            if not out.get(name, 0.0) > 0:
                raise ValueError("FormingSetup property %s must be > 0 when FrameMode is SheetSize"
                                 % name)
    if out.get("FrameMode", "Margin") == "Margin" and "Margin" in out:
        check_frame(dict(out, FrameMode="Margin"))
    return out
