"""The backends of the solver families: how :class:`~spatial_pendulum.integrate.Integrator`
calls each kind of kernel.

A solver class names its backend (``Solver.backend_name``, resolved by
``Solver.backend()``); :class:`Integrator <spatial_pendulum.integrate.Integrator>` is
one loop over it and knows no solver. A backend, made for one run from its solver,
holds the run's arrays of its family (slopes, Newton matrices, Taylor coefficients)
and makes every call of its kernel with them and the run's shared arrays (state,
parameters, output window, event buffers, interpolant: attributes of the run, which
every call is given, read then since the event buffers grow; the backend keeps no
reference to the run, so a run is freed when it is dropped). Its interface, in the
order a run uses it:

``check(solver, system, events)`` (a class method)
    Refuse what the family cannot do, in one line, before anything is built.
``allocate(run, n)``
    Pick the kernel (loading its module: the kernels are imported on a run's first
    use of them) and make the arrays of a state of size ``n``, the run's interpolant
    (``run._dense``) among them.
``start(run, restart)``
    The first evaluation of the field at the run's state (or again after
    ``Integrator.set_state``); returns the slopes it wrote, which the run checks.
``advance(run, bound, budget)``
    One kernel call: at most ``budget`` steps, not past ``bound``; updates the run's
    ``t``, ``t_fail``, ``info`` and ``_k`` (samples in the window).
``flush(run)``
    A kernel call that takes no step: it writes the samples of a step that waited for
    a full window to be taken, and changes no count, status or state.
``stats()``
    The family's own counts, beyond ``info``'s (the Newton iterations).

Families: :class:`FixedStepExplicit` (RK4), :class:`Embedded` (DOP853, Vern9: the
same call shape, a small part per method), :class:`Implicit` (the midpoint rule and
the Gauss methods, whose kernels take different arguments: one subclass each),
:class:`TaylorSeries`. Each call passes the kernel exactly the arguments
``Integrator`` passed before the backends (issue 23), so results are bit-identical.
Importing this module loads no kernel.
"""

from __future__ import annotations

import importlib
import math
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from spatial_pendulum.integrate import _gauss_tableau as _gt
from spatial_pendulum.integrate.errors import SolverError
from spatial_pendulum.integrate.inlined import inlined_for
from spatial_pendulum.integrate.signatures import (
    BUFFER_FULL,
    JAC_SIGNATURE,
    MAX_STEPS,
    OK,
    RHS_SIGNATURE,
    TAYLOR_SIGNATURE,
    TERMINATED,
    addressed,
)
from spatial_pendulum.integrate.system import taylor_function

if TYPE_CHECKING:  # pragma: no cover - types only
    from collections.abc import Sequence

    from spatial_pendulum.integrate.events import Event
    from spatial_pendulum.integrate.system import System

#: A run (an :class:`~spatial_pendulum.integrate.Integrator`) and a solver (a
#: :class:`~spatial_pendulum.integrate.Solver`), typed Any: the driver and the
#: solvers import the backends, never the reverse (no circle of imports).
Run = Any
SolverT = Any


class _Lazy:
    """A kernel module of this package, imported on the first use of a name of it.

    Importing one loads its compiled kernels from numba's cache (15 to 60 ms each):
    a run loads its own solver's only (the start-up of a command). The module is
    kept once imported (a name is then one attribute lookup).
    """

    def __init__(self, name: str):
        self._name = f"spatial_pendulum.integrate.{name}"
        self._module: Any = None

    def __getattr__(self, attr: str) -> Any:
        module = self._module
        if module is None:  # imported whole (import_module waits for another thread's)
            module = self._module = importlib.import_module(self._name)
        return getattr(module, attr)


_LAZY: dict[str, _Lazy] = {}


def _lazy(name: str) -> _Lazy:
    """The :class:`_Lazy` kernel module ``name`` of this package, one per name."""
    found = _LAZY.get(name)
    if found is None:
        found = _LAZY.setdefault(name, _Lazy(name))
    return found


_gl, _mp, _tay = _lazy("gauss"), _lazy("midpoint"), _lazy("taylor")


def _without_field(kernel: Any) -> Any:
    """Return ``kernel`` (its field inlined) called as the general kernels are.

    The field comes first, and is ignored.
    """
    def call(_field: Any, *args: Any) -> Any:
        return kernel(*args)
    return call


def _steps_left(run: Run, max_steps: int) -> int:
    """The accepted steps an adaptive run may still take (``max_steps`` in all); at 0
    the run fails with MAX_STEPS where it stands."""
    remaining = max_steps - int(run.info[1])
    if remaining <= 0:
        run.info[0] = MAX_STEPS
        run.t_fail = run.t
        return 0
    return remaining


def _reached(run: Run) -> None:
    """Read back an adaptive kernel call: the time reached and the samples written
    (``tstate``), and where a failed run failed."""
    run.t = float(run._tstate[0])
    run._k = int(run._tstate[1])
    if run.info[0] < 0:
        run.t_fail = run.t


def _first_slopes(run: Run) -> np.ndarray:
    """Evaluate the field at the run's state into NaN-filled slopes, counted.

    A component the field does not write stays NaN (the run refuses it).
    """
    f = np.empty(run.system.n)
    f.fill(np.nan)
    run._field(run.t, run._x, run._p, f)
    run.info[2] += 1
    return f


class Backend:
    """The calls of one solver family's kernel for one run (the module's interface)."""

    #: The kernel can map the integrated state to the saved one (``output_map``).
    maps_output: ClassVar[bool] = False

    def __init__(self, solver: SolverT):
        self.solver: Any = solver

    @classmethod
    def check(cls, solver: SolverT, system: System, events: Sequence[Event]) -> None:
        """Refuse what the family cannot do with ``system`` and ``events`` (one line)."""

    def allocate(self, run: Run, n: int) -> None:
        """Pick the kernel and make the arrays of a state of ``n`` components."""
        run._dense = np.zeros((8, n))

    def start(self, run: Run, restart: bool = False) -> np.ndarray:
        """Evaluate the field at the run's state (anew after ``set_state``); return the slopes."""
        raise NotImplementedError

    def advance(self, run: Run, bound: float, budget: int) -> None:
        """Call the kernel once: at most ``budget`` steps, up to ``bound``."""
        raise NotImplementedError

    def flush(self, run: Run) -> None:
        """Call the kernel for no step: it writes the waiting samples, nothing else."""
        raise NotImplementedError

    def stats(self) -> dict[str, int]:
        """Return the family's own counts (none here)."""
        return {}

    def hidden_evaluations(self) -> int:
        """Field evaluations the kernel cannot count (made inside a function it calls by
        address: an automatic Jacobian's), which ``Integrator.stats`` adds to nfev."""
        return 0


# --------------------------------------------------------------- fixed step
class _FixedGrid(Backend):
    """A fixed-step method: ``steps`` equal steps of ``h`` over [t0, t_end].

    Its kernel advances from step ``i0`` to ``i1`` (:meth:`_steps`); the step index
    fixes the time, so chunks of steps and of time give the same bits.
    """

    def allocate(self, run: Run, n: int) -> None:
        super().allocate(run, n)
        self.steps = self.solver.steps(run.t_end - run.t0)
        self.h = (run.t_end - run.t0) / self.steps

    def _steps(self, run: Run, i0: int, i1: int) -> None:
        """Call the kernel for the steps i0 .. i1 - 1 (setting the run's ``_k``)."""
        raise NotImplementedError

    def advance(self, run: Run, bound: float, budget: int) -> None:
        info = run.info
        i0 = int(info[1])
        i_end = self.steps if bound >= run.t_end else min(
            self.steps, math.floor((bound - run.t0) / self.h * (1 + 1e-12)))
        i1 = min(i_end, i0 + budget)
        if i1 <= i0:
            return
        self._steps(run, i0, i1)
        if info[0] == OK:
            # the last step lands on t_end exactly, whatever the rounding of i*h
            i = int(info[1])
            run.t = run.t_end if i >= self.steps else run.t0 + i * self.h
        elif info[0] == TERMINATED or info[0] == BUFFER_FULL:
            run.t = float(run._tstate[0])
        else:
            run.t = run.t0 + int(info[1]) * self.h
            run.t_fail = run.t0 + (int(info[1]) + 1) * self.h


class FixedStepExplicit(_FixedGrid):
    """An explicit fixed-step method with RK4's kernel call (``rk4.rk4_chunk``).

    ``module``, ``kernel`` and ``inlined`` name the kernel module, its entry point
    and the :class:`~spatial_pendulum.integrate.inlined.Inlined` entry point compiled
    for one right-hand side (None: the general kernel only).
    """

    module: ClassVar[str] = "rk4"
    kernel: ClassVar[str] = "rk4_chunk"
    inlined: ClassVar[str | None] = "rk4"

    def allocate(self, run: Run, n: int) -> None:
        super().allocate(run, n)
        # the kernel compiled with this field inlined, where its library registered it
        # (integrate.inlined: the same arguments less the field, the same bits)
        ins = inlined_for(run.system.field) if self.inlined is not None else None
        entry = getattr(ins, self.inlined) if ins is not None else None  # type: ignore[arg-type]
        self._kernel = (getattr(_lazy(self.module), self.kernel) if entry is None
                        else _without_field(entry))

    def start(self, run: Run, restart: bool = False) -> np.ndarray:
        self.f = _first_slopes(run)
        return self.f

    def _steps(self, run: Run, i0: int, i1: int) -> None:
        run._k = self._kernel(run._field, run._evfn, run._x, self.f, run._p, run.t0, self.h, i0, i1,
                              run._window(), run._y_out, run._k, run.info, run._g, run._flags,
                              run._ev_t, run._ev_y, run._ev_i, run._tstate, run._dense, run._dstate)

    def flush(self, run: Run) -> None:
        info = run.info.copy()  # the call must change no count and no status
        i = int(info[1])
        run._k = self._kernel(run._field, run._evfn, run._x, self.f, run._p, run.t0, self.h, i, i,
                              run._window(), run._y_out, run._k, info, run._g, run._flags,
                              run._ev_t, run._ev_y, run._ev_i, run._tstate.copy(), run._dense,
                              run._dstate)


class Implicit(_FixedGrid):
    """An implicit fixed-step method: Newton iterations with the system's Jacobian.

    The Jacobian is ``System.jac_function()``: the system's ``jac``, or the automatic
    one of a system without (:mod:`spatial_pendulum.integrate.autojac`), made on the
    run's first start, after the user's functions are checked. Its kernel maps the integrated
    state to the saved one (``output_map``; the identity without one). The midpoint
    rule and the Gauss methods call their kernels with different arguments:
    :class:`MidpointImplicit`, :class:`GaussImplicit`.
    """

    maps_output: ClassVar[bool] = True

    def allocate(self, run: Run, n: int) -> None:
        super().allocate(run, n)
        self._map = (run._map if run._map is not None
                     else addressed(_mp.identity_map, RHS_SIGNATURE))
        self._stats = np.zeros(3, dtype=np.int64)

    def start(self, run: Run, restart: bool = False) -> np.ndarray:
        n = run.system.n
        if not restart:  # after the user's functions are checked (check_evaluation)
            self._jac = addressed(run.system.jac_function(), JAC_SIGNATURE)
            from spatial_pendulum.integrate.autojac import evaluations

            # the field evaluations of each automatic Jacobian, made inside it
            self._per_jac = 0 if run.system.jac is not None else evaluations(n)
        self._s = np.full(n, np.nan)  # a component the field does not write stays NaN
        run._field(run.t, run._x, run._p, self._s)
        run.info[2] += 1
        self._comp = np.zeros(n)
        self._stats[2] = 0
        return self._s

    def stats(self) -> dict[str, int]:
        """The Jacobian evaluations (njev) and the Newton iterations."""
        return {"njev": int(self._stats[0]), "newton_iterations": int(self._stats[1])}

    def hidden_evaluations(self) -> int:
        """The field evaluations of the automatic Jacobian (2 n per njev; 0 with jac)."""
        return self._per_jac * int(self._stats[0])


class MidpointImplicit(Implicit):
    """The implicit midpoint rule (``midpoint.midpoint_chunk``)."""

    def allocate(self, run: Run, n: int) -> None:
        super().allocate(run, n)
        self._W = np.empty((n, n))
        self._piv = np.empty(n, dtype=np.int64)

    def _steps(self, run: Run, i0: int, i1: int) -> None:
        s = self.solver
        run._k = _mp.midpoint_chunk(run._field, self._jac, self._map, run._evfn, run._x, self._s,
                                    self._comp, self._W, self._piv, run._p, run.t0, self.h, i0, i1,
                                    run._window(), run._y_out, run._k, s.newton_rtol, s.newton_atol,
                                    s.max_iter, run.info, self._stats, run._g, run._flags,
                                    run._ev_t, run._ev_y, run._ev_i, run._tstate, run._dense,
                                    run._dstate)

    def flush(self, run: Run) -> None:
        s = self.solver
        info = run.info.copy()  # the call must change no count and no status
        i = int(info[1])
        run._k = _mp.midpoint_chunk(run._field, self._jac, self._map, run._evfn, run._x, self._s,
                                    self._comp, self._W, self._piv, run._p, run.t0, self.h, i, i,
                                    run._window(), run._y_out, run._k, s.newton_rtol, s.newton_atol,
                                    s.max_iter, info, self._stats.copy(), run._g, run._flags,
                                    run._ev_t, run._ev_y, run._ev_i, run._tstate.copy(), run._dense,
                                    run._dstate)


class GaussImplicit(Implicit):
    """The Gauss-Legendre collocation methods (``gauss.gauss_chunk``), ``solver.stages`` stages."""

    def allocate(self, run: Run, n: int) -> None:
        super().allocate(run, n)
        st = self.solver.stages
        self._tab = (np.array(_gt.A[st]), np.array(_gt.B[st]), np.array(_gt.C[st]),
                     np.array(_gt.PREDICT[st]), np.array(_gt.D[st]))
        self._Z = np.empty((st, n))
        self._W = np.empty((st * n, st * n))
        self._piv = np.empty(st * n, dtype=np.int64)
        self._jh = np.zeros((2 * n, n))  # the last two Jacobians
        self._gs = np.zeros(3)

    def start(self, run: Run, restart: bool = False) -> np.ndarray:
        s = super().start(run, restart)
        _gl.start_stages(self.h, self._tab[2], s, self._Z)
        return s

    def _steps(self, run: Run, i0: int, i1: int) -> None:
        s = self.solver
        run._k = _gl.gauss_chunk(run._field, self._jac, self._map, run._evfn, run._x, self._Z,
                                 self._comp, self._W, self._piv, self._jh, self._gs, run._p,
                                 *self._tab, run.t0, self.h, i0, i1, run._window(), run._y_out,
                                 run._k, s.newton_rtol, s.newton_atol, s.max_iter, run.info,
                                 self._stats, run._g, run._flags, run._ev_t, run._ev_y, run._ev_i,
                                 run._tstate, run._dense, run._dstate)

    def flush(self, run: Run) -> None:
        s = self.solver
        info = run.info.copy()  # the call must change no count and no status
        i = int(info[1])
        run._k = _gl.gauss_chunk(run._field, self._jac, self._map, run._evfn, run._x,
                                 self._Z.copy(), self._comp.copy(), self._W, self._piv, self._jh,
                                 self._gs.copy(), run._p, *self._tab, run.t0, self.h, i, i,
                                 run._window(), run._y_out, run._k, s.newton_rtol, s.newton_atol,
                                 s.max_iter, info, self._stats.copy(), run._g, run._flags,
                                 run._ev_t, run._ev_y, run._ev_i, run._tstate.copy(), run._dense,
                                 run._dstate)


# ------------------------------------------------------------------ adaptive
class Embedded(Backend):
    """An embedded pair with error control, DOP853's kernel call shape.

    ``module``, ``kernel`` and ``inlined`` as for :class:`FixedStepExplicit`;
    ``compensated``: the interpolant's last row is the compensation of the summed
    state (Vern9), zeroed for a new state. At most ``solver.max_steps`` steps.
    """

    module: ClassVar[str] = ""
    kernel: ClassVar[str] = ""
    inlined: ClassVar[str | None] = None
    compensated: ClassVar[bool] = False

    def allocate(self, run: Run, n: int) -> None:
        kernels = _lazy(self.module)
        # (Vern9's last row: the compensation of its summed state, zero for a new state)
        run._dense = np.zeros((kernels.DENSE_ROWS if self.compensated
                                    else 8, n))
        ins = inlined_for(run.system.field) if self.inlined is not None else None
        entry = getattr(ins, self.inlined) if ins is not None else None  # type: ignore[arg-type]
        self._kernel = (getattr(kernels, self.kernel) if entry is None
                        else _without_field(entry))

    def start(self, run: Run, restart: bool = False) -> np.ndarray:
        self.f = _first_slopes(run)
        if self.compensated:
            run._dense[-1] = 0.0  # a new state: no compensation
        if not restart:
            self.h_next = 0.0  # the first call chooses the initial step
        return self.f

    def advance(self, run: Run, bound: float, budget: int) -> None:
        s = self.solver
        info = run.info
        remaining = _steps_left(run, s.max_steps)
        if remaining == 0:
            return
        self.h_next = self._kernel(run._field, run._evfn, run._x, self.f, run._p, run.t,
                                   self.h_next, bound, s.rtol, s.atol, min(budget, remaining),
                                   run._window(), run._y_out, run._k, info, run._tstate, run._g,
                                   run._flags, run._ev_t, run._ev_y, run._ev_i, run._dense,
                                   run._dstate)
        _reached(run)

    def flush(self, run: Run) -> None:
        s = self.solver
        info = run.info.copy()  # the call must change no count and no status
        tstate = run._tstate.copy()
        self._kernel(run._field, run._evfn, run._x, self.f, run._p, run.t, self.h_next, run.t,
                     s.rtol, s.atol, 0, run._window(), run._y_out, run._k, info, tstate, run._g,
                     run._flags, run._ev_t, run._ev_y, run._ev_i, run._dense, run._dstate)
        run._k = int(tstate[1])


class DOP853Embedded(Embedded):
    """Dormand-Prince 8(5,3) (``dop853.dop853_chunk``)."""

    module: ClassVar[str] = "dop853"
    kernel: ClassVar[str] = "dop853_chunk"
    inlined: ClassVar[str | None] = "dop853"


class Vern9Embedded(Embedded):
    """Verner's 9(8) pair (``verner.vern9_chunk``), its summed state compensated."""

    module: ClassVar[str] = "verner"
    kernel: ClassVar[str] = "vern9_chunk"
    inlined: ClassVar[str | None] = "vern9"
    compensated: ClassVar[bool] = True


# -------------------------------------------------------------------- Taylor
class TaylorSeries(Backend):
    """The adaptive Taylor method on the system's coefficient function (``taylor.taylor_chunk``)."""

    @classmethod
    def check(cls, solver: SolverT, system: System, events: Sequence[Event]) -> None:
        """Refuse what method taylor cannot do: inputs, no coefficient function.

        Inputs first: a forced system has no coefficient function either, and the
        forces are what the user has to hear about. Events are located on each step's
        Taylor polynomial, as the other methods locate them on their interpolants.
        """
        if system.inputs is not None:
            raise SolverError(
                f"method 'taylor' cannot integrate {system.name or 'a system'} with inputs "
                "(generalised forces): its coefficient function knows the free field only")
        if system.taylor is None:
            raise SolverError(
                f"method 'taylor' needs the Taylor coefficient function of "
                f"{system.name or 'the system'} (System(..., taylor=...), built by "
                "symbolic.taylor.compile_taylor); it has none")

    def start(self, run: Run, restart: bool = False) -> np.ndarray:
        n = run.system.n
        f = _first_slopes(run)
        self._comp = np.zeros(n)  # a new state: no compensation
        if not restart:
            # the coefficient function (the generated module loads on a first run)
            self._coef = addressed(taylor_function(run.system.taylor), TAYLOR_SIGNATURE)
            self._c = np.zeros((run.system.taylor.rows, self.solver.taylor_order + 1))
            self._ynew = np.empty(n)
        return f

    def advance(self, run: Run, bound: float, budget: int) -> None:
        s = self.solver
        info = run.info
        remaining = _steps_left(run, s.max_steps)
        if remaining == 0:
            return
        _tay.taylor_chunk(self._coef, run._evfn, run._x, self._comp, run._p, run.t, bound, s.rtol,
                          s.atol, min(budget, remaining), self._c, self._ynew, run._window(),
                          run._y_out, run._k, info, run._tstate, run._g, run._flags, run._ev_t,
                          run._ev_y, run._ev_i, run._dstate)
        _reached(run)

    def flush(self, run: Run) -> None:
        s = self.solver
        info = run.info.copy()  # the call must change no count and no status
        tstate = run._tstate.copy()
        _tay.taylor_chunk(self._coef, run._evfn, run._x, self._comp, run._p, run.t, run.t, s.rtol,
                          s.atol, 0, self._c, self._ynew, run._window(), run._y_out, run._k, info,
                          tstate, run._g, run._flags, run._ev_t, run._ev_y, run._ev_i,
                          run._dstate)
        run._k = int(tstate[1])
