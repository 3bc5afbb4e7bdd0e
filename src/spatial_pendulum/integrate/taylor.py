"""An adaptive Taylor method: a compiled kernel.

A step expands the solution through (t, y) in its Taylor series to a fixed order p
with the system's coefficient function (``taylor(t, y, p, order, c)``,
:data:`~spatial_pendulum.integrate.signatures.TAYLOR_SIGNATURE`; generated from sympy
expressions by :mod:`spatial_pendulum.symbolic.taylor`) and sums the polynomial at
the step size (Horner, then compensated (Kahan) summation of the state, as Vern9
does). No step is rejected.

Order and step (Jorba & Zou 2005, the choice heyoka makes): with tol = min(rtol,
atol), ``p = ceil(-ln(tol) / 2 + 1)`` (:attr:`~spatial_pendulum.integrate.Taylor.taylor_order`;
the kernel reads it from the shape of ``c``); each step is ``h = rho / e^2 exp(-0.7 /
(p - 1))``, ``rho = min((K / ||x^[p-1]||)^(1 / (p - 1)), (K / ||x^[p]||)^(1 / p))``
with ``||x^[k]||`` the max norm of the coefficients of order k of the state and
``K = max(atol, rtol ||y||_inf) / tol``: 1 (absolute error control) where the state
is small, ``||y||_inf`` (relative control) where ``rtol ||y||`` exceeds ``atol``; with
rtol = atol = tol it is heyoka's formula exactly.

Dense output: the step's Taylor polynomial itself (its coefficients stay in ``c``),
evaluated by Horner at the output times; a sample on a step end is the step's
state. Output windows as in the other kernels (``dstate`` = (t, h, pending, t_limit,
t_end) of a step whose samples did not fit). Events as in the other kernels: the
event functions are evaluated at every step's end, and a sign change is located on
the same polynomial (Illinois, to a few ulp of t), so that a root is as accurate as
the step (the after-step routine of :mod:`spatial_pendulum.integrate._common`, kind
``TAYLOR_POLY``). A terminal event stops the run on the polynomial's state at the
root, without compensation, or exactly on the step's end. ``info[2]`` counts the
calls of the coefficient function, one per step.

A. Jorba, M. Zou, "A software package for the numerical integration of ODEs by
means of high-order Taylor methods", Experimental Mathematics 14 (2005) 99-117;
F. Biscani, D. Izzo, "Revisiting high-order Taylor methods for astrodynamics and
celestial mechanics", MNRAS 504 (2021) 2614-2628.
"""

from __future__ import annotations

import math
import threading
from typing import Any

import numba as nb
import numpy as np
from numba import types
from numba.core.registry import CPUDispatcher

from spatial_pendulum.integrate._common import (
    TAYLOR_POLY,
    after_step,
    before_step,
    end_limit,
    flush_pending,
    step_events,
    write_samples,
)
from spatial_pendulum.integrate.errors import SolverError
from spatial_pendulum.integrate.signatures import (
    BAD_SIZE,
    BUFFER_FULL,
    NONFINITE,
    RHS_TYPE,
    SPECIALISED_SIZE,
    STEP_UNDERFLOW,
    TAYLOR_SIGNATURE,
    TAYLOR_TYPE,
    TERMINATED,
    Addressed,
)

_f8_1d = types.float64[::1]
_f8_2d = types.float64[:, ::1]
_i8_1d = types.int64[::1]
_i8_2d = types.int64[:, ::1]

#: The numba fastmath flags the generated coefficient functions are compiled with:
#: reassociation lets LLVM interleave and vectorise the sums of the recurrences
#: (about 1.4x at order 15, measured), contraction fuses their products and sums.
#: No flag about NaN or infinity: a non-finite coefficient still stops the run.
FASTMATH = frozenset({"reassoc", "contract"})
_LOAD_LOCK = threading.Lock()


class TaylorCoefficients:
    """A compiled coefficient function and the rows of its coefficient array.

    ``fn(t, y, p, order, c)`` (:data:`TAYLOR_SIGNATURE`) writes the coefficients of
    the n state components into rows 0..n-1 of ``c``, shape (``rows``, order + 1),
    and uses the others as work space; it is compiled for the signature when a run
    of method taylor first uses it
    (:func:`spatial_pendulum.integrate.system.taylor_function`). Built by
    :func:`spatial_pendulum.symbolic.taylor.compile_taylor` (or the generated
    ``model/_taylor.py`` for the pendulum, through :meth:`lazy`: nothing of it is
    imported before a run of method taylor reads :attr:`fn`).
    """

    __slots__ = ("_fn", "_loader", "_rows")
    _fn: Any
    _rows: int
    _loader: Any

    def __init__(self, fn: Any, rows: int):
        self._loader = None
        self._set(fn, rows)

    @classmethod
    def lazy(cls, loader: Any) -> TaylorCoefficients:
        """The coefficients of ``loader() -> (fn, rows)``, called on first use."""
        tc = cls.__new__(cls)
        tc._fn, tc._rows, tc._loader = None, 0, loader
        return tc

    def _set(self, fn: Any, rows: Any) -> None:
        if not isinstance(fn, CPUDispatcher | Addressed):
            raise SolverError(
                f"taylor must be a numba-compiled function (numba.njit) of signature "
                f"{TAYLOR_SIGNATURE}, got {type(fn).__name__}")
        if isinstance(rows, bool) or not isinstance(rows, int) or rows < 1:
            raise SolverError(f"rows must be an integer >= 1, got {rows!r}")
        self._fn, self._rows = fn, rows

    def _load(self) -> None:
        if self._loader is not None:
            with _LOAD_LOCK:  # threads of one process (a sweep's workers) load it once
                if self._loader is not None:
                    self._set(*self._loader())  # a loader that raises leaves it unloaded
                    self._loader = None

    @property
    def loaded(self) -> bool:
        """Whether the function is at hand (a :meth:`lazy` one after its first use)."""
        return self._loader is None

    @property
    def fn(self) -> Any:
        """The coefficient function (numba-compiled)."""
        self._load()
        return self._fn

    @property
    def rows(self) -> int:
        """The rows of its coefficient array: the state's, then the work space."""
        self._load()
        return int(self._rows)

    def __repr__(self) -> str:
        if not self.loaded:
            return "TaylorCoefficients(<not loaded>)"
        return f"TaylorCoefficients({getattr(self._fn, '__name__', self._fn)!r}, {self._rows})"


@nb.njit(inline="always")
def _poly(c, i, order, tau):
    """sum_{j=1..order} c[i, j] tau^j (Horner)."""
    d = c[i, order]
    for j in range(order - 1, 0, -1):
        d = d * tau + c[i, j]
    return d * tau


@nb.njit(inline="always")
def _taylor_steps(n, coef, evfn, y, comp, p, t, t_end, rtol, atol, max_steps, c, ynew, t_out,
                  y_out, k, info, tstate, g_prev, flags, ev_t, ev_y, ev_i, dstate):
    order = c.shape[1] - 1
    n_out = t_out.size
    room = y_out.shape[0]
    xb = np.empty(n)
    if dstate[2] != 0.0:  # samples of the last step that did not fit the window
        k = flush_pending(TAYLOR_POLY, c, dstate, evfn, False, p, y, t_out, y_out, k, xb, xb)
        if dstate[2] != 0.0:
            tstate[0] = t
            tstate[1] = k
            return
    n_ev = g_prev.size
    g_new = np.empty(n_ev)
    g = np.empty(n_ev)
    xs = np.empty(n_ev)
    tol = min(rtol, atol)
    factor = math.exp(-2.0 - 0.7 / (order - 1))
    e1 = 1.0 / (order - 1)
    e2 = 1.0 / order
    steps = 0
    while steps < max_steps and t < t_end:
        blocked = before_step(n_ev, info[4], ev_t.size, k, room, n_out)
        if blocked != 0:  # the event buffer or the output window is full
            if blocked == BUFFER_FULL:
                info[0] = BUFFER_FULL
            break
        coef(t, y, p, order, c)
        info[2] += 1
        xn = 0.0
        n1 = 0.0
        n2 = 0.0
        for i in range(n):
            xn = max(xn, abs(y[i]))
            n1 = max(n1, abs(c[i, order - 1]))
            n2 = max(n2, abs(c[i, order]))
        if not (math.isfinite(n1) and math.isfinite(n2)):
            info[0] = NONFINITE
            break
        scale = max(atol, rtol * xn) / tol
        rho = math.inf
        if n1 > 0.0:
            rho = (scale / n1) ** e1
        if n2 > 0.0:
            rho = min(rho, (scale / n2) ** e2)
        t_new = t + rho * factor
        if not t_new < t_end:  # also an infinite step (a polynomial solution)
            t_new = t_end
        hh = t_new - t
        if not hh > 0.0:
            info[0] = STEP_UNDERFLOW
            break
        ok = True
        for i in range(n):  # the increments, compensated (Kahan) with the last rounding
            ynew[i] = _poly(c, i, order, hh) + comp[i]
            if not math.isfinite(y[i] + ynew[i]):
                ok = False
        if not ok:
            info[0] = NONFINITE
            break
        for i in range(n):
            inc = ynew[i]
            s = y[i] + inc
            comp[i] = inc - (s - y[i])
            y[i] = s
        t_prev = t
        t = t_new
        steps += 1
        info[1] += 1
        # the events and samples of the step, on its polynomial (c, about t_prev)
        fired = n_ev > 0 and step_events(evfn, evfn, False, t, y, p, xb, g_prev, g_new, flags)
        if fired:  # the events, then the samples up to a terminal one
            k, stop, t_stop = after_step(TAYLOR_POLY, c, t_prev, hh, t, y, evfn, evfn, False, p,
                                         g_prev, g_new, flags, xs, g, xb, xb, ev_t, ev_y, ev_i,
                                         info, t_out, y_out, k, dstate)
            if stop <= 1.0:  # a terminal event
                if stop < 1.0:  # inside the step: the polynomial's state, no compensation
                    t = t_stop
                    for i in range(n):
                        y[i] = xb[i]
                        comp[i] = 0.0
                info[0] = TERMINATED  # (on the step's end: its state and compensation)
                break
        elif k < n_out and t_out[k] <= end_limit(TAYLOR_POLY, t, hh):
            k = write_samples(TAYLOR_POLY, c, t_prev, hh, t, end_limit(TAYLOR_POLY, t, hh), y,
                              evfn, False, p, xb, xb, t_out, y_out, k, dstate)
    tstate[0] = t  # a spent step budget (t < t_end) is the driver's to report
    tstate[1] = k


def _taylor_chunk(coef, evfn, y, comp, p, t, t_end, rtol, atol, max_steps, c, ynew, t_out,
                  y_out, k, info, tstate, g_prev, flags, ev_t, ev_y, ev_i, dstate):
    """At most ``max_steps`` Taylor steps from ``t`` towards ``t_end`` (the last one
    lands on it).

    ``coef``: the coefficient function; ``y`` (updated in place) and ``comp`` its
    compensation (zeros for a new state); ``c``: the (rows, order + 1) coefficient
    array, its order the method's (it keeps the last step's polynomial: the dense
    output); ``ynew``: n of scratch. Samples into ``y_out`` from ``k`` at the times
    ``t_out`` (every remaining one) while its rows have room; ``info``, ``tstate`` =
    (t reached, next sample index) and ``dstate`` as in the other kernels. ``evfn``,
    ``g_prev``, ``flags``, ``ev_t``, ``ev_y``, ``ev_i``: the events, as for
    :func:`spatial_pendulum.integrate.dop853.dop853_chunk`.
    """
    n = y.size
    if (comp.size != n or ynew.size != n or y_out.shape[1] != n or c.shape[0] < n
            or c.shape[1] < 3 or tstate.size < 2 or dstate.size < 5 or ev_y.shape[1] != n
            or flags.shape[0] != g_prev.size or ev_i.size != ev_t.size
            or ev_y.shape[0] != ev_t.size):
        info[0] = BAD_SIZE
        return
    if n == SPECIALISED_SIZE:
        _taylor_steps(SPECIALISED_SIZE, coef, evfn, y, comp, p, t, t_end, rtol, atol,
                      max_steps, c, ynew, t_out, y_out, k, info, tstate, g_prev, flags, ev_t,
                      ev_y, ev_i, dstate)
    else:
        _taylor_steps(n, coef, evfn, y, comp, p, t, t_end, rtol, atol, max_steps, c, ynew,
                      t_out, y_out, k, info, tstate, g_prev, flags, ev_t, ev_y, ev_i, dstate)


_CHUNK_SIGNATURE = types.void(
    TAYLOR_TYPE, RHS_TYPE, _f8_1d, _f8_1d, _f8_1d, types.float64, types.float64,
    types.float64, types.float64, types.int64, _f8_2d, _f8_1d, _f8_1d, _f8_2d, types.int64,
    _i8_1d, _f8_1d, _f8_1d, _i8_2d, _f8_1d, _f8_2d, _i8_1d, _f8_1d)


def __getattr__(name: str) -> Any:
    """``taylor_chunk``, the kernel of every system (the coefficient function passed by
    address, ``numba.types.FunctionType``): compiled, or loaded from numba's disk
    cache, on first use, so that importing this module (``Model`` does, for
    :class:`TaylorCoefficients`) costs no kernel."""
    if name == "taylor_chunk":
        kernel = nb.njit(_CHUNK_SIGNATURE, cache=True)(_taylor_chunk)
        kernel.__doc__ = _taylor_chunk.__doc__
        globals()["taylor_chunk"] = kernel
        return kernel
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
