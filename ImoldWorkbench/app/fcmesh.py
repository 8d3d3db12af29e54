"""FreeCAD Mesh <-> numpy arrays, and per-face colouring of Mesh::Feature objects.

Facts checked on FreeCAD 0.20.2 (and relied on here):
* ``Mesh.Mesh((points, facets))`` keeps the vertex order and the facet order exactly, also
  through save and reopen of the FCStd (MeshKernel.bms), and does not merge or drop points.
  points must be FreeCAD.Vector and facets tuples: lists of lists raise TypeError, and plain
  tuples as points crash the process (segfault), so only Vectors are passed.
* Mesh points are stored in single precision (float32): a round trip changes coordinates by up
  to ~1e-7 relative (about 1e-5 mm at 100 mm). The meshes in the document are therefore the
  reference: maps are rebuilt from them (see api.get_forming_map), never from the float64
  solve, so results are the same before and after reopening.
* ``mesh.Points``/``mesh.Topology`` of a Mesh::Feature return points *with* the feature's
  Placement applied; assigning a new Mesh resets the Placement to identity. The raw stored
  points are obtained from a copy whose Placement is reset (``arrays_from_mesh``).
* Per-face colours (src/Mod/Mesh/Gui/ViewProvider.cpp, ViewProviderMesh::tryColorPerVertexOrFace):
  the view provider takes the *first* App::PropertyColorList it finds on the feature; if its
  length equals the facet count it binds colours PER_FACE (point count -> per vertex), and it
  does so when ViewObject.Coloring changes to True. So a feature gets exactly one colour-list
  property, and Coloring is toggled after new colours are written.
"""

import numpy as np

from ImoldWorkbench.app.freecad_env import ensure_freecad

COLOR_PROPERTY = "FaceColors"


def mesh_from_arrays(vertices, faces):
    """Mesh.Mesh from V (n,3) float mm and F (m,3) int (0-based), same order.

    Raises ValueError for wrong shapes, non-finite coordinates or out-of-range indices.
    """
    FreeCAD = ensure_freecad()
    import Mesh

    v = np.asarray(vertices, dtype=float)
    f = np.asarray(faces)
    if v.ndim != 2 or v.shape[1] != 3:
        raise ValueError("vertices must have shape (n,3), got %s" % (v.shape,))
    if f.ndim != 2 or f.shape[1] != 3:
        raise ValueError("faces must have shape (m,3), got %s" % (f.shape,))
    if not np.all(np.isfinite(v)):
        raise ValueError("vertices contain NaN or inf (first at row %d)"
                         % int(np.argwhere(~np.isfinite(v))[0, 0]))
    if f.size and (f.min() < 0 or f.max() >= len(v)):
        raise ValueError("face indices must lie in [0, %d)" % len(v))
    mesh = _mesh_via_ply(Mesh, v, f) if len(f) >= PLY_MIN_FACETS else None
    if mesh is None:
        points = list(map(FreeCAD.Vector, v[:, 0].tolist(), v[:, 1].tolist(),
                          v[:, 2].tolist()))
        fi = f.astype(np.int64)
        facets = list(zip(fi[:, 0].tolist(), fi[:, 1].tolist(), fi[:, 2].tolist()))
        mesh = Mesh.Mesh((points, facets))
    if mesh.CountPoints != len(v) or mesh.CountFacets != len(f):
        raise ValueError("FreeCAD changed the mesh (%d/%d points, %d/%d facets)"
                         % (mesh.CountPoints, len(v), mesh.CountFacets, len(f)))
    return mesh


# Below this many facets the Python lists are as fast as a file (and need no temporary file).
PLY_MIN_FACETS = 2000


def _mesh_via_ply(Mesh, v, f):
    """Mesh.Mesh read from a binary PLY of v (n,3) and f (m,3), or None if that fails.

    About 6x faster than Mesh.Mesh((points, facets)) at 100k triangles (measured: 0.02 against
    0.12 s): FreeCAD's PLY reader builds the arrays in C++ and, like the tuple constructor,
    keeps the point and facet order (it drops only invalid entries, which the counts check
    catches). Points are float32 in the file as in the mesh (the same round-to-nearest).
    """
    import os
    import tempfile
    rec = np.empty(len(f), dtype=[("n", "u1"), ("i", "<i4", (3,))])
    rec["n"] = 3
    rec["i"] = f
    header = ("ply\nformat binary_little_endian 1.0\nelement vertex %d\nproperty float x\n"
              "property float y\nproperty float z\nelement face %d\n"
              "property list uchar int vertex_indices\nend_header\n" % (len(v), len(f)))
    fd, path = -1, None
    try:
        fd, path = tempfile.mkstemp(prefix="imold_mesh_", suffix=".ply")
        with os.fdopen(fd, "wb") as out:
            fd = -1
            out.write(header.encode("ascii"))
            out.write(np.ascontiguousarray(v, dtype="<f4").tobytes())
            out.write(rec.tobytes())
        mesh = Mesh.Mesh()
        mesh.read(path)
    except Exception:          # no temporary space, or a reader that refuses: the slow path
        return None
    finally:
        if fd >= 0:
            os.close(fd)
        if path is not None:
            try:
                os.unlink(path)
            except OSError:
                pass
    if mesh.CountPoints != len(v) or mesh.CountFacets != len(f):
        return None
    return mesh


def mesh_with_points(mesh, points):
    """A copy of Mesh.Mesh ``mesh`` (its Placement dropped) with its points replaced by points
    (n,3) float mm in the same order, topology kept: 10x faster than mesh_from_arrays (which
    rebuilds the topology), for a mesh whose points moved (a new forming map on the same mesh)."""
    FreeCAD = ensure_freecad()
    p = np.asarray(points, dtype=float)
    if p.ndim != 2 or p.shape[1] != 3 or len(p) != mesh.CountPoints:
        raise ValueError("points must have shape (%d,3), got %s" % (mesh.CountPoints, p.shape))
    if not np.all(np.isfinite(p)):
        raise ValueError("points contain NaN or inf")
    raw = mesh.copy()
    raw.Placement = FreeCAD.Placement()
    set_point, vec = raw.setPoint, FreeCAD.Vector
    for i, (x, y, z) in enumerate(p.tolist()):
        set_point(i, vec(x, y, z))
    return raw


def stored_points(points):
    """points (n,k) float as a Mesh stores them (float32, round to nearest), back as float64:
    what arrays_from_mesh returns for a mesh made of them (mesh_from_arrays), without building
    and reading the mesh."""
    return np.asarray(points, dtype=float).astype(np.float32).astype(float)


def arrays_from_mesh(mesh):
    """(V (n,3) float64, F (m,3) int64) of a Mesh.Mesh as stored, i.e. without its Placement."""
    FreeCAD = ensure_freecad()
    raw = mesh.copy()
    raw.Placement = FreeCAD.Placement()
    points, facets = raw.Topology
    v = np.array([(p.x, p.y, p.z) for p in points], dtype=float).reshape(-1, 3)
    # (a Vector is a sequence, but attribute access is faster than unpacking)
    f = np.array(facets, dtype=np.int64).reshape(-1, 3)
    return v, f


def arrays_from_feature(obj):
    """Raw (V, F) of a Mesh::Feature (its Placement not applied)."""
    return arrays_from_mesh(obj.Mesh)


def colormap(values, vmin=None, vmax=None):
    """RGB colours (m,3) in [0,1] for values (m,): blue (vmin) - cyan - green - yellow - red (vmax).

    vmin/vmax default to the data range; a constant field maps to the low end (blue).
    """
    from ImoldWorkbench.app import color_maps
    return color_maps.colors(values, "Rainbow", vmin, vmax)


def set_face_colors(obj, rgb, prop=COLOR_PROPERTY):
    """Write per-face colours rgb (m,3) in [0,1] onto Mesh::Feature obj and show them.

    The colour list must have one entry per facet (m == obj.Mesh.CountFacets).
    """
    rgb = np.asarray(rgb, dtype=float)
    if rgb.ndim != 2 or rgb.shape[1] != 3:
        raise ValueError("colours must have shape (m,3), got %s" % (rgb.shape,))
    if len(rgb) != obj.Mesh.CountFacets:
        raise ValueError("%d colours for %d facets" % (len(rgb), obj.Mesh.CountFacets))
    if prop not in obj.PropertiesList:
        obj.addProperty("App::PropertyColorList", prop, "Display",
                        "Per-face colours (one per facet), shown when ViewObject.Coloring is on")
    c = np.clip(rgb, 0.0, 1.0)
    setattr(obj, prop, list(zip(c[:, 0].tolist(), c[:, 1].tolist(), c[:, 2].tolist())))
    refresh_coloring(obj)


def refresh_coloring(obj):
    """GUI only: (re)bind the colour list; the view provider reads it when Coloring turns on."""
    vobj = getattr(obj, "ViewObject", None)
    if vobj is None or "Coloring" not in vobj.PropertiesList:
        return
    # FreeCAD 1.0's default view material washes colour maps out (app/matte_material.py)
    from ImoldWorkbench.app import matte_material
    matte_material.make_matte(vobj)
    vobj.Coloring = False
    vobj.Coloring = True


def face_colors(obj, prop=COLOR_PROPERTY):
    """The per-face colours (m,3) stored on obj (alpha dropped), or None."""
    if prop not in obj.PropertiesList:
        return None
    vals = getattr(obj, prop)
    return np.array([c[:3] for c in vals], dtype=float).reshape(-1, 3)
