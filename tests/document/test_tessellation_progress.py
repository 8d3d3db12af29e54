"""tessellate_mold lets a running StageProgress (app/progress.py) breathe between its pre-mesh
OCCT steps (base face, undercuts, frame, shell), so the GUI paints and Esc cancels before gmsh
starts. A fake GUI pump stands in for gui/recompute_feedback; meshing is replaced by a sentinel,
so what is counted is only the pre-mesh part."""

import pytest


class _FakePump:
    """begin()/pump(text)/end() like recompute_feedback.EventPump; asks to cancel on call
    ``cancel_on`` (1-based), if given."""

    def __init__(self, cancel_on=None):
        self.texts = []
        self.cancel_on = cancel_on

    def begin(self):
        pass

    def pump(self, text):
        self.texts.append(text)
        return self.cancel_on is not None and len(self.texts) >= self.cancel_on

    def end(self):
        pass


class _MeshReached(Exception):
    pass


@pytest.fixture
def premesh(freecad, monkeypatch):
    from ImoldWorkbench.app import progress, tessellation
    from ImoldWorkbench.objects.forming_setup import STAGES
    from fc_molds import hemisphere
    monkeypatch.setattr(progress, "PUMP_INTERVAL_S", 0.0)     # every tick pumps: exact counts
    meshed = []

    def no_mesh(*args, **kwargs):
        meshed.append(True)
        raise _MeshReached()
    monkeypatch.setattr(tessellation, "mesh_shell", no_mesh)

    def run(pump):
        sp = progress.StageProgress("iMold: test", STAGES, "cancelled by the test", pump)
        try:
            sp.stage("undercuts")
            tessellation.tessellate_mold(hemisphere(30.0), mesh_size=5.0)
        finally:
            sp.stop()
    return run, meshed


def test_the_gui_is_pumped_after_each_pre_mesh_step(premesh):
    run, meshed = premesh
    pump = _FakePump()
    with pytest.raises(_MeshReached):
        run(pump)
    # one pump as the stage starts, then one after each of base, undercuts, frame, shell
    assert len(pump.texts) == 5, pump.texts
    assert all("1/4 checking the mold" in t for t in pump.texts), pump.texts
    assert meshed == [True]


def test_esc_during_the_pre_mesh_steps_cancels_before_meshing(premesh):
    from ImoldWorkbench.Solver import SolveCancelled
    run, meshed = premesh
    pump = _FakePump(cancel_on=3)      # Esc seen after the undercut check
    with pytest.raises(SolveCancelled, match="cancelled by the test"):
        run(pump)
    assert len(pump.texts) == 3 and meshed == []
