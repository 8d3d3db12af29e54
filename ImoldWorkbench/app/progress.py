"""Progress of long computations: FreeCAD's progress indicator (Base.ProgressIndicator, an
App-level API) and, in the GUI, an event pump the GUI layer installs (set_gui_pump) that keeps
the window painting, shows the stage in the status bar and turns Esc into a cancel request.

Why both: inside ``doc.recompute()`` FreeCAD 0.20 runs its own "Recompute..." indicator, and a
nested Base.ProgressIndicator is then ignored (no text, no event processing, no Esc), so the
stages reach the user only through the pump. Under freecadcmd there is neither: FreeCAD's
console sequencer would print percentages into stdout, and a library user passes their own
progress callbacks.

The stage names are those of the map JSON ``stages`` (undercuts, mesh, solve, document).
"""

import threading
import time

# seconds between two pump calls: the longest the event loop waits while we compute
PUMP_INTERVAL_S = 0.03

_PUMP = {"pump": None}
_ACTIVE = []          # the StageProgress objects running, innermost last (main thread only)


def set_gui_pump(pump):
    """Install (or with None remove) the GUI's event pump, an object with ``begin()``,
    ``pump(text) -> bool`` (process pending events, show text; True when the user asked to
    cancel) and ``end()``. Installed by ImoldWorkbench.gui.recompute_feedback."""
    _PUMP["pump"] = pump


def gui_pump():
    """The installed GUI event pump, or None."""
    return _PUMP["pump"]


def _cancelled(text):
    from ImoldWorkbench.Solver import SolveCancelled
    return SolveCancelled(text)


class StatusBarProgress:
    """``step()`` advances the bar (at most ``steps - 1`` times: estimates may run short, and a
    full bar that keeps working looks hung); ``steps=0`` shows a busy bar. Esc in FreeCAD aborts:
    the next ``step()`` raises SolveCancelled(``cancelled``). ``stop()`` closes the bar (idempotent).
    """

    def __init__(self, text, steps, cancelled):
        import FreeCAD
        self.steps = int(steps)
        self.cancelled = cancelled
        self.count = 0
        self._stopped = False
        self._bar = FreeCAD.Base.ProgressIndicator()
        self._bar.start(text, self.steps)

    def step(self):
        if self._stopped or (self.steps and self.count >= self.steps - 1):
            return
        self.count += 1
        try:
            self._bar.next(True)
        except Exception as exc:     # Base.FreeCADAbort: the user pressed Esc
            self.stop()
            raise _cancelled(self.cancelled) from exc

    def stop(self):
        if not self._stopped:
            self._stopped = True
            self._bar.stop()


def status_bar_progress(text, steps, cancelled):
    """A StatusBarProgress in the GUI, else None."""
    try:
        import FreeCAD
    except ImportError:
        return None
    if not getattr(FreeCAD, "GuiUp", False):
        return None
    return StatusBarProgress(text, steps, cancelled)


class StageProgress:
    """The stages of one computation, e.g. a forming setup's recompute.

    ``stages``: [(name, text)] in order. ``stage(name)`` starts one (FreeCAD's bar restarts
    with "<title>: <k>/<n> <text>"); ``tick()`` is called often (solver iterations, the gmsh
    wait): at most every PUMP_INTERVAL_S it lets the GUI process events and raises
    SolveCancelled(``cancelled``) once the user pressed Esc, unless ``cancellable`` was set
    False (writing results that must go in together). ``stop()`` ends it (idempotent).
    ``seen`` lists the stage texts shown, in order.
    """

    def __init__(self, title, stages, cancelled, pump=None):
        self.title = title
        self.stages = list(stages)
        self.cancelled = cancelled
        self.pump = pump
        self.current = None
        self.text = "%s: starting (Esc cancels)" % title
        self.seen = []
        self._bar = None
        self._last = 0.0
        self._stopped = False
        self.cancellable = True
        if pump is not None:
            pump.begin()
        _ACTIVE.append(self)

    def stage(self, name, detail=""):
        """Start stage ``name`` (one of the names given); ``detail`` is appended to its text."""
        names = [n for n, _ in self.stages]
        if name not in names:
            raise ValueError("unknown stage %r (stages: %s)" % (name, ", ".join(names)))
        if name == self.current or self._stopped:
            return
        self.current = name
        k = names.index(name)
        self.text = "%s: %d/%d %s%s (Esc cancels)" % (self.title, k + 1, len(names),
                                                      self.stages[k][1], detail)
        self.seen.append(self.text)
        if self._bar is not None:
            self._bar.stop()
        self._bar = status_bar_progress(self.text, 0, self.cancelled)
        self._last = 0.0
        self.tick()

    def tick(self):
        """Let the GUI breathe (rate-limited); raise SolveCancelled if the user pressed Esc."""
        if self._stopped:
            return
        now = time.perf_counter()
        if now - self._last < PUMP_INTERVAL_S:
            return
        self._last = now
        if self._bar is not None:
            try:
                self._bar.step()
            except Exception:
                if self.cancellable:
                    self.stop()
                    raise
                self._bar = None        # FreeCAD's bar was aborted: too late to cancel
        if self.pump is not None and self.pump.pump(self.text) and self.cancellable:
            self.stop()
            raise _cancelled(self.cancelled)

    def stop(self):
        if self._stopped:
            return
        self._stopped = True
        if self._bar is not None:
            self._bar.stop()
        if self in _ACTIVE:
            _ACTIVE.remove(self)
        if self.pump is not None:
            self.pump.end()


def stage_progress(title, stages, cancelled):
    """A StageProgress when the GUI is up (FreeCAD's bar and the GUI pump, if installed),
    else None."""
    try:
        import FreeCAD
    except ImportError:
        return None
    if not getattr(FreeCAD, "GuiUp", False):
        return None
    return StageProgress(title, stages, cancelled, gui_pump())


def active():
    """The StageProgress running on the main thread (innermost), or None."""
    if not _ACTIVE or threading.current_thread() is not threading.main_thread():
        return None
    return _ACTIVE[-1]


def run_in_worker(fn, stage=None):
    """fn(cancelled) in a worker thread while this (main) thread keeps the GUI painting
    (waiting(stage) every PUMP_INTERVAL_S), when a StageProgress runs; else fn(cancelled) here.
    ``cancelled()`` tells fn that the user pressed Esc (fn stops at its next check, e.g. the
    solver's cancel callback); fn's result or exception is this call's. For pure computations
    only (numpy/scipy: no FreeCAD objects, no Qt): they run beside the event loop."""
    flag = []
    if active() is None:
        return fn(lambda: bool(flag))
    box = {}

    def work():
        try:
            box["result"] = fn(lambda: bool(flag))
        except BaseException as exc:  # handed to the waiting thread
            box["error"] = exc
    t = threading.Thread(target=work, name="imold-compute", daemon=True)
    t.start()
    cancel = None
    while t.is_alive():
        try:
            waiting(stage)
        except BaseException as exc:  # Esc (SolveCancelled) or an interrupt: let fn stop
            flag.append(exc)
            cancel = cancel or exc
        t.join(PUMP_INTERVAL_S)
    if cancel is not None:
        raise cancel            # the user's cancel, whatever fn raised on seeing it
    if "error" in box:
        raise box["error"]
    return box["result"]


def waiting(stage=None):
    """Called by code that waits on a worker thread (gmsh): the running StageProgress (if any,
    and only on the main thread) switches to ``stage`` if given and ticks (may raise
    SolveCancelled)."""
    if not _ACTIVE or threading.current_thread() is not threading.main_thread():
        return
    sp = _ACTIVE[-1]
    if stage is not None and stage != sp.current and stage in [n for n, _ in sp.stages]:
        sp.stage(stage)
    sp.tick()
