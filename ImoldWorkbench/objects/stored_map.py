"""The forming map stored in a recomputed FormingSetup: rebuilt from its FormedMesh and
SubstrateMesh children (same connectivity) without solving, cached per solve (SolveStamp).

After a failed recompute the setup keeps its last good map (ResultsStale True, see
objects.setup_errors): get_forming_map still returns it; results_stale says so.
"""

from ImoldWorkbench.objects import object_types


def is_forming_setup(obj):
    """True for a FormingSetup document object."""
    return object_types.is_of_type(obj, object_types.FORMING_SETUP)


def get_forming_map(setup):
    """The FormingMap stored in a recomputed FormingSetup (ImoldWorkbench.Solver.FormingMap).

    Rebuilt from the FormedMesh and SubstrateMesh children without solving (also after the
    document was reopened) and cached until the next solve. Raises ValueError if the setup has
    no results or its meshes do not match.
    """
    if not is_forming_setup(setup):
        raise ValueError("%r is not a FormingSetup" % (getattr(setup, "Label", setup),))
    proxy = setup.Proxy
    stamp = setup.SolveStamp
    cache = getattr(proxy, "map_cache", None)
    if cache is not None and stamp and cache[0] == stamp:
        return cache[1]
    fmap = map_from_meshes(setup)
    proxy.map_cache = (stamp, fmap)
    return fmap


def map_from_meshes(setup):
    """Rebuild the FormingMap from the setup's two meshes (no cache)."""
    from ImoldWorkbench.app import fcmesh
    from ImoldWorkbench.Solver import FormingMap

    formed, substrate = setup.FormedMesh, setup.SubstrateMesh
    if formed is None or substrate is None or not setup.SolveStamp \
            or formed.Mesh.CountFacets == 0:
        raise ValueError("forming setup '%s' has no results yet: recompute it" % setup.Label)
    v, f = fcmesh.arrays_from_feature(formed)
    uv3, f2 = fcmesh.arrays_from_feature(substrate)
    if f.shape != f2.shape or (f != f2).any() or len(v) != len(uv3):
        raise ValueError("forming setup '%s': FormedMesh and SubstrateMesh do not have the same "
                         "connectivity (were they edited?); recompute it" % setup.Label)
    return FormingMap.from_arrays(v, f, uv3[:, :2], alpha=setup.SolvedAlpha,
                                  boundary=setup.SolvedBoundary, energy=setup.Energy,
                                  iterations=setup.Iterations, converged=setup.Converged,
                                  draw_direction=tuple(setup.SolvedDrawDirection))


def results_stale(setup):
    """True when the setup's stored results are older than its inputs (its last recompute
    failed or was cancelled; the map returned by get_forming_map is the last good one)."""
    return bool(getattr(setup, "ResultsStale", False))
