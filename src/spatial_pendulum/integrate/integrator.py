"""Chunked stepping of the compiled kernels.

Start a run, advance it to a time or by a number of steps, read or replace its
state between steps, collect its solution.

:class:`Integrator` is the one driver of the kernels: :func:`~spatial_pendulum.
integrate.solve` is a loop over :meth:`Integrator.advance`, and analyses that act
between steps (re-orthonormalisation of tangent vectors, a sampled controller) use
it directly. Advancing by numbers of steps (``max_steps``) gives the same bits as
one call, and so does advancing a fixed-step method to times (its grid is fixed by
t_end and dt); advancing DOP853 to a time shortens the step that lands there, which
changes the step sequence after it (as a new ``t_bound`` does in SciPy).

It knows no solver: each solver class names the backend of its family
(:mod:`~spatial_pendulum.integrate.backends`), which makes the kernel calls, and
declares its steps per call (``Solver.chunk``).
"""

from __future__ import annotations

import math
import numbers
import sys
import threading
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from spatial_pendulum.integrate._common import all_finite, check_times
from spatial_pendulum.integrate.backends import Backend
from spatial_pendulum.integrate.errors import SolverError
from spatial_pendulum.integrate.events import Event, EventRecord
from spatial_pendulum.integrate.signatures import (
    BAD_SIZE,
    BUFFER_FULL,
    INFO_SIZE,
    MESSAGES,
    OK,
    RAISED,
    RHS_SIGNATURE,
    TERMINATED,
    addressed,
)
from spatial_pendulum.integrate.solution import Solution
from spatial_pendulum.integrate.solvers import Solver, integer, real
from spatial_pendulum.integrate.system import System, compiled, event_vector
from spatial_pendulum.integrate.times import UniformTimes

_EVENT_CAPACITY = 64
_NO_FLAGS = np.zeros((0, 2), dtype=np.int64)
_NO_TIMES = np.empty(0)
_NO_INDICES = np.empty(0, dtype=np.int64)




def _state(name: str, y0: Any, n: int) -> np.ndarray:
    shape = f"{n} number{'s' if n > 1 else ''}"
    if isinstance(y0, str | bytes):
        raise SolverError(f"{name} must be {shape}, got {y0!r}")
    arr = y0 if isinstance(y0, np.ndarray) else None
    if arr is None:
        try:
            items = list(y0)
        except TypeError:
            raise SolverError(f"{name} must be {shape}, got {y0!r}") from None
        for v in items:  # numbers only: np.array would turn "1.5" or True into floats
            if isinstance(v, bool | np.bool_) or not isinstance(v, numbers.Real):
                raise SolverError(f"{name} must be {shape}, got {items!r}")
        try:
            arr = np.array(items, dtype=np.float64)
        except (OverflowError, ValueError, TypeError):
            raise SolverError(f"all components of {name} must be finite, got {items!r}") from None
    if arr.dtype.kind not in "fiu":
        raise SolverError(f"{name} must be {shape}, got an array of dtype {arr.dtype}")
    if arr.shape != (n,):
        raise SolverError(f"{name} must be {shape} (shape ({n},)), got shape {arr.shape}")
    y = np.array(arr, dtype=np.float64)
    if not all_finite(y):
        shown = y.tolist() if isinstance(y0, np.ndarray) else y0
        raise SolverError(f"all components of {name} must be finite, got {shown!r}")
    return np.ascontiguousarray(y)


def check_saveat(saveat: Any, t0: float, t_end: float, name: str = "saveat") -> Any:
    """Check the output times: strictly increasing, finite, within [t0, t_end].

    Returns an array, or :class:`~spatial_pendulum.integrate.times.UniformTimes` as
    it is.
    """
    if saveat is None:
        return np.array([t0, t_end])
    if isinstance(saveat, UniformTimes):
        if saveat.t0 < t0 or saveat.t_end > t_end:
            raise SolverError(f"saveat must lie within [{t0!r}, t_end = {t_end!r}], got "
                              f"[{saveat.t0!r} .. {saveat.t_end!r}]")
        return saveat
    try:
        grid = np.array(saveat, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise SolverError(f"{name} must be an array of times, got {saveat!r}") from None
    # a fresh copy, reshaped: C-contiguous
    code = check_times(grid, t0, t_end) if grid.size else 1
    if code == 1:
        raise SolverError(f"{name} must be a non-empty array of finite times")
    if code == 2:
        lo = "0" if t0 == 0 else repr(t0)
        raise SolverError(
            f"{name} must increase strictly within [{lo}, t_end = {t_end!r}], "
            f"got [{float(grid[0])!r} .. {float(grid[-1])!r}]"
        )
    return grid


#: The collector of the guarded kernel call this thread is in (``caught``: a list),
#: absent or None outside one (:meth:`Integrator._guarded_call`).
_collector = threading.local()
_hook_lock = threading.Lock()
#: The hook :func:`_unraisable` replaced, which gets every unraisable exception that
#: is not a guarded call's.
_previous_hook: Callable[[Any], object] | None = None


def _unraisable(unraisable: Any) -> None:
    """Hand an unraisable exception to its guarded call, else to the previous hook.

    ``sys.unraisablehook`` of this process (from the first guarded call on): an
    exception raised in this thread inside a guarded kernel call goes to that call's
    collector (the first one only); anything else to the hook it replaced.
    """
    caught = getattr(_collector, "caught", None)
    if caught is not None and unraisable.exc_value is not None:
        if not caught:
            caught.append(unraisable.exc_value)
        return
    previous = _previous_hook
    (previous if previous is not None else sys.__unraisablehook__)(unraisable)


def _install_unraisable_hook() -> None:
    """Make :func:`_unraisable` ``sys.unraisablehook``, remembering the one it replaces.

    Under a lock, once (again only where something has replaced it since, which it
    then forwards to).
    """
    global _previous_hook
    if sys.unraisablehook is _unraisable:
        return
    with _hook_lock:
        current = sys.unraisablehook
        if current is not _unraisable:
            _previous_hook = current
            sys.unraisablehook = _unraisable


def _solver(value: Any) -> Solver:
    """Return ``value``, a :class:`Solver`; anything else is refused in one line."""
    if not isinstance(value, Solver):
        raise SolverError(f"solver must be a Solver (one of integrate.SOLVERS' classes or "
                          f"a subclass), got {type(value).__name__}")
    return value


class Integrator:
    """One run of ``solver`` on ``system`` from ``y0`` at ``t0`` towards ``t_end``.

    Parameters
    ----------
    system : System
    solver : Solver
        Any registered solver (:data:`~spatial_pendulum.integrate.SOLVERS`): its
        class names the backend that calls its kernel (``Solver.backend``).
    y0 : array_like, shape (n,)
    t_end : float
        The end of the run (> t0). Fixed-step methods divide [t0, t_end] into
        ceil((t_end - t0) / dt) equal steps.
    t0 : float
    saveat : array_like, optional
        Increasing output times within [t0, t_end], filled from the dense output as
        the run passes them; default (t0, t_end).
    events : sequence of Event
    output_map : compiled function, optional
        ``output_map(t, x, p, y)`` (RHS signature) from the integrated state to the
        saved state, which the events see too (for example canonical momenta to
        velocities); the implicit methods only (``Backend.maps_output``).
    window : int, optional
        Keep at most this many output samples in memory: :meth:`advance` stops when
        the window is full, and :meth:`take` hands the samples over and empties it
        (streaming output in bounded memory). Default: the whole ``saveat``.

    Attributes
    ----------
    t : float
        Time reached.
    status : int
        0 while running or finished, 1 a terminal event stopped it, < 0 a failure.
    t_fail : float
        Where a failed run failed: the end of the failing step for the fixed-step
        methods, the time from which DOP853 could not advance (NaN otherwise).

    The caller guarantees what no kernel can check: that ``rhs`` writes every
    component of ``out`` (the first evaluation, into NaN-filled slopes, refuses one
    that does not) and reads no more of ``p`` than the system holds.
    """

    def __init__(self, system: System, solver: Solver, y0: Any, t_end: float, *,
                 t0: float = 0.0, saveat: Any = None, events: Sequence[Event] = (),
                 output_map: Any = None, window: int | None = None):
        if not isinstance(system, System):
            raise SolverError(f"system must be an integrate.System, got {type(system).__name__}")
        solver = _solver(solver)
        t0 = real("t0", t0)
        t_end = real("t_end", t_end)
        if t_end <= t0:
            raise SolverError(f"t_end must be > t0 = {t0!r} s, got {t_end!r}"
                              if t0 != 0.0 else f"t_end must be > 0 s, got {t_end!r}")
        solver.check_span(t_end - t0)
        events = tuple(events)
        for e in events:
            if not isinstance(e, Event):
                raise SolverError(f"events must be Event objects, got {type(e).__name__}")
        family = solver.backend()
        family.check(solver, system, events)  # what the family cannot do, in one line
        if output_map is not None:
            if not family.maps_output:
                raise SolverError(f"output_map is supported by method 'midpoint' and the "
                                  f"Gauss methods only, not {solver.name!r}")
            output_map = compiled("output_map", output_map, RHS_SIGNATURE)
        self.system = system
        self.solver = solver
        self.t0 = t0
        self.t_end = t_end
        self.events = events
        grid = check_saveat(saveat, t0, t_end)
        # times computed when needed stay so only in a window (bounded memory)
        self.grid = grid if window is not None else np.asarray(grid)
        n = system.n
        self._x = _state("y0", y0, n)
        self._p = np.array(system.p)  # writable: numba refuses read-only arrays
        self._field = system.field_address()
        self._map: Any = (addressed(output_map, RHS_SIGNATURE) if output_map is not None
                          else None)
        self._mapped = output_map is not None
        self._evfn = addressed(event_vector(tuple(e.g for e in events)), RHS_SIGNATURE)
        m = len(events)
        if m:
            self._flags = np.array([[e.direction, int(e.terminal)] for e in events],
                                   dtype=np.int64)
            self._ev_t = np.empty(_EVENT_CAPACITY)
            self._ev_y = np.empty((_EVENT_CAPACITY, n))
            self._ev_i = np.empty(_EVENT_CAPACITY, dtype=np.int64)
        else:  # size-0 arrays that no kernel writes: shared
            self._flags, self._ev_t, self._ev_i = _NO_FLAGS, _NO_TIMES, _NO_INDICES
            self._ev_y = np.empty((0, n))
        self._g = np.empty(m)
        self.info = np.zeros(INFO_SIZE, dtype=np.int64)
        self._tstate = np.zeros(2)
        self._wsize = (len(self.grid) if window is None
                       else min(integer("window", window, 1), len(self.grid)))
        self._windowed = window is not None
        self._w0 = 0  # index in the grid of the window's first sample
        self._y_out = np.empty((self._wsize, n))
        self._k = 0  # samples in the window
        self._dstate = np.zeros(5)
        self.t = t0
        self.t_fail = math.nan
        self._raised = ""
        # the family's kernel (loaded on its first use) and arrays, among them the
        # interpolant of a step whose samples wait (``_dense``)
        self._dense: np.ndarray
        self._backend: Backend = family(solver)
        self._backend.allocate(self, n)
        system.check_evaluation(t0, self._x)  # the user's functions, bounds-checked
        f = self._backend.start(self)
        if not all_finite(f):
            missing = [j for j in range(n) if math.isnan(f[j])]
            hint = (f"; if rhs writes only some of the {n} components of out, the others are "
                    f"left unset (component {missing[0]} is NaN)") if missing else ""
            raise SolverError(
                f"the right-hand side is not finite at the initial state y0 = "
                f"{self.y.tolist()!r} (dy/dt = {f.tolist()!r}){hint}"
            )
        if self.grid[0] == t0:
            self._y_out[0] = self.y
            self._k = 1
        self._refresh_events()

    # ------------------------------------------------------------------ state
    @property
    def y(self) -> np.ndarray:
        """The current state, in the saved coordinates (a copy)."""
        if self._mapped:
            out = np.empty(self.system.n)
            self._map(self.t, self._x, self._p, out)
            return out
        return self._x.copy()

    @property
    def status(self) -> int:
        """The kernel's status (0 running or done, 1 terminal event, < 0 failure)."""
        return int(self.info[0])

    @property
    def done(self) -> bool:
        """The run has reached t_end, stopped at a terminal event or failed."""
        return self.status != OK or self.t >= self.t_end

    def set_state(self, y: Any) -> None:
        """Replace the integrated state at the current time.

        For example after re-orthonormalising tangent vectors; the next step starts
        afresh from it.
        """
        if self._mapped:
            raise SolverError("set_state is not available with an output_map")
        self._x[:] = _state("y", y, self.system.n)
        self._backend.start(self, restart=True)
        self._refresh_events()

    def _refresh_events(self) -> None:
        if self.events:
            self._evfn(self.t, self.y, self._p, self._g)

    def advance(self, t_stop: float | None = None, max_steps: int | None = None) -> int:
        """Step towards ``t_stop`` (default t_end), at most ``max_steps`` steps.

        DOP853 ends exactly on ``t_stop`` (its last step shortened); a fixed-step
        method stops at the last step end <= ``t_stop`` on its grid
        t0 + i (t_end - t0) / steps. Returns :attr:`status`.
        """
        if self.done:
            return self.status
        bound = self.t_end if t_stop is None else min(real("t_stop", t_stop), self.t_end)
        budget = 2**62 if max_steps is None else integer("max_steps", max_steps, 1)
        # at most one chunk a kernel call (Solver.chunk): Python runs its signal
        # handlers (SIGTERM, Ctrl-C) between calls, so no run is deaf to them for long
        chunk = self.solver.chunk
        while not self.done and self.t < bound and budget > 0:
            if self.window_full:
                break  # the window is full: take() it first
            before = int(self.info[1])
            self._guarded_call(bound, min(budget, chunk))
            taken = int(self.info[1]) - before
            budget -= taken
            if self.status == BUFFER_FULL:
                self._grow_events()
                self.info[0] = OK
                continue
            if self.status == BAD_SIZE:  # the arrays are built here: a bug, not an input
                raise AssertionError("kernel arrays do not match the state size")
            if taken == 0 and self.status == OK:
                break  # a fixed-step grid with no further step end <= bound
        return self.status

    @property
    def window_full(self) -> bool:
        """The output window holds as many samples as it can, and more are due."""
        return self._k >= self._wsize and self._w0 + self._k < len(self.grid)

    @property
    def pending(self) -> bool:
        """Tell whether samples are waiting to be taken.

        In the window, or kept as the interpolant of a step that filled it.
        """
        return self._k > 0 or self._dstate[2] != 0.0

    def take(self) -> tuple[np.ndarray, np.ndarray]:
        """Hand over the output samples written since the last call (times, states).

        The window is emptied for the next ones, and the samples that waited
        in the interpolant of the last step are written into it.
        """
        k = self._k
        t = np.array(self.grid[self._w0:self._w0 + k])
        y = self._y_out[:k].copy()
        self._w0 += k
        self._k = 0
        if self._dstate[2] != 0.0:
            self._backend.flush(self)  # no step: the waiting samples only
        return t, y

    def _window(self) -> np.ndarray:
        """Return the output times still to come, as many as the window rows hold.

        And one more: the kernels look one past a full window.
        """
        return self.grid[self._w0:self._w0 + self._wsize + 1]

    def _grow_events(self) -> None:
        c = self._ev_t.size * 2
        for name in ("_ev_t", "_ev_y", "_ev_i"):
            old = getattr(self, name)
            new = np.empty((c, *old.shape[1:]), dtype=old.dtype)
            new[: old.shape[0]] = old
            setattr(self, name, new)

    def _guarded_call(self, bound: float, budget: int) -> None:
        """Call :meth:`_call`, catching an exception raised in a compiled function.

        numba's C wrapper can only report one as "Exception ignored" (through
        ``sys.unraisablehook``): the run then fails with :data:`RAISED` at the start
        of the chunk it was raised in, its samples and events of that chunk dropped,
        and the exception in the message. The hook is :func:`_unraisable`, installed
        once for the process (:func:`_install_unraisable_hook`); it hands an
        exception to this call's collector only where it is raised in this thread
        during this call, so runs in other threads keep theirs.
        """
        _install_unraisable_hook()
        caught: list[BaseException] = []
        outer = getattr(_collector, "caught", None)
        x, t, k, events = self._x.copy(), self.t, self._k, int(self.info[4])
        _collector.caught = caught
        try:
            self._call(bound, budget)
        finally:
            _collector.caught = outer
        if caught:
            exc = caught[0]
            self.t_fail = self.t
            self._x[:] = x
            self.t, self._k = t, k
            self.info[4] = events
            self.info[0] = RAISED
            self._raised = f"{type(exc).__name__}: {' '.join(str(exc).split())}"

    def _call(self, bound: float, budget: int) -> None:
        """One kernel call of the solver's backend: at most ``budget`` steps, to ``bound``."""
        self._backend.advance(self, bound, budget)

    # ---------------------------------------------------------------- results
    @property
    def stats(self) -> dict[str, int]:
        """Counts so far: nfev (evaluations of the field), nsteps, nrejected.

        For the implicit methods also njev and newton_iterations; nfev counts the
        evaluations made inside an automatic Jacobian (2 n each) too.
        """
        out = {"nfev": int(self.info[2]) + self._backend.hidden_evaluations(),
               "nsteps": int(self.info[1]), "nrejected": int(self.info[3])}
        out.update(self._backend.stats())
        return out

    def message(self) -> str:
        """Return the status in words (``MESSAGES``), with the time it happened at."""
        status = self.status
        text = MESSAGES[status]
        if status == RAISED:
            return (f"{text} ({self._raised}) between t = {self.t:.6g} s and "
                    f"t = {self.t_fail:.6g} s.")
        if status == TERMINATED:
            text += f" at t = {self.t:.6g} s."
        elif status < 0:
            text += f" at t = {self.t_fail:.6g} s."
        return text

    def solution(self) -> Solution:
        """Return the samples and events so far, and the state reached (copies)."""
        k = self._k
        c = int(self.info[4])
        idx = self._ev_i[:c]
        records = tuple(
            EventRecord(e, self._ev_t[:c][idx == i].copy(), self._ev_y[:c][idx == i].copy())
            for i, e in enumerate(self.events)
        )
        return Solution(t=np.array(self.grid[self._w0:self._w0 + k]), y=self._y_out[:k].copy(),
                        status=self.status,
                        message=self.message(), stats=self.stats, t_final=self.t,
                        y_final=self.y, events=records, solver=self.solver,
                        t_fail=self.t_fail)
