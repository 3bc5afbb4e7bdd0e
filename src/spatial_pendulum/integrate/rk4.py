"""The classical Runge-Kutta method of order 4 with a fixed step: a compiled kernel.

:func:`rk4_chunk` advances steps ``i_start .. i_stop-1`` of size ``h`` from ``t0``,
fills the output samples that fall inside them by cubic Hermite interpolation
(error O(h^4), the order of the method; a sample on a step end gets the step's value
exactly) and locates events on the same interpolant. Chunked calls give the same
bits as one call.
"""

from __future__ import annotations

import numba as nb
import numpy as np
from numba import types

from spatial_pendulum.integrate._common import (
    HERMITE,
    NO_STOP,
    after_step,
    all_finite,
    before_step,
    end_limit,
    flush_pending,
    step_events,
    write_samples,
)
from spatial_pendulum.integrate.signatures import (
    BAD_SIZE,
    BUFFER_FULL,
    NONFINITE,
    RHS_TYPE,
    SPECIALISED_SIZE,
    TERMINATED,
)

RK4_ORDER = 4

_f8_1d = types.float64[::1]
_f8_2d = types.float64[:, ::1]
_i8_1d = types.int64[::1]
_i8_2d = types.int64[:, ::1]


@nb.njit(inline="always")
def _rk4_steps(n, rhs, evfn, y, f, p, t0, h, i_start, i_stop, t_out, y_out, k, info, g_prev,
               flags, ev_t, ev_y, ev_i, tstate, C, dstate):
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)
    tmp = np.empty(n)
    y1 = np.empty(n)
    f1 = np.empty(n)
    n_ev = g_prev.size
    g_new = np.empty(n_ev)
    g = np.empty(n_ev)
    xs = np.empty(n_ev)
    n_out = t_out.size
    room = y_out.shape[0]
    if dstate[2] != 0.0:  # samples of the last step that did not fit the window
        k = flush_pending(HERMITE, C, dstate, evfn, False, p, y, t_out, y_out, k, tmp, tmp)
        if dstate[2] != 0.0:
            tstate[0] = t0 + i_start * h
            return k
    for i in range(i_start, i_stop):
        t = t0 + i * h
        blocked = before_step(n_ev, info[4], ev_t.size, k, room, n_out)
        if blocked != 0:  # the event buffer or the output window is full
            if blocked == BUFFER_FULL:
                info[0] = BUFFER_FULL
            tstate[0] = t
            return k
        for j in range(n):
            tmp[j] = y[j] + 0.5 * h * f[j]
        rhs(t + 0.5 * h, tmp, p, k2)
        for j in range(n):
            tmp[j] = y[j] + 0.5 * h * k2[j]
        rhs(t + 0.5 * h, tmp, p, k3)
        for j in range(n):
            tmp[j] = y[j] + h * k3[j]
        rhs(t + h, tmp, p, k4)
        for j in range(n):
            y1[j] = y[j] + h / 6.0 * (f[j] + 2.0 * (k2[j] + k3[j]) + k4[j])
        rhs(t + h, y1, p, f1)  # the next step's first stage
        info[2] += 4
        if not (all_finite(y1) and all_finite(f1)):
            info[0] = NONFINITE
            tstate[0] = t
            return k
        t1 = t0 + (i + 1) * h
        fired = n_ev > 0 and step_events(evfn, evfn, False, t1, y1, p, tmp, g_prev, g_new,
                                         flags)
        stop = NO_STOP
        t_stop = t1
        if fired or (k < n_out and t_out[k] <= end_limit(HERMITE, t1, h)):
            for j in range(n):  # the interpolant: four copies
                C[0, j] = y[j]
                C[1, j] = f[j]
                C[2, j] = y1[j]
                C[3, j] = f1[j]
            if fired:  # the events, then the samples up to a terminal one
                k, stop, t_stop = after_step(HERMITE, C, t, h, t1, y1, evfn, evfn, False, p,
                                             g_prev, g_new, flags, xs, g, tmp, tmp, ev_t, ev_y,
                                             ev_i, info, t_out, y_out, k, dstate)
            else:
                k = write_samples(HERMITE, C, t, h, t1, end_limit(HERMITE, t1, h), y1, evfn,
                                  False, p, tmp, tmp, t_out, y_out, k, dstate)
        if stop <= 1.0:  # a terminal event: end on its root (tmp; a step end: exactly y1)
            for j in range(n):
                y[j] = tmp[j]
            rhs(t_stop, y, p, f)
            info[2] += 1
            info[1] += 1
            info[0] = TERMINATED
            tstate[0] = t_stop
            return k
        for j in range(n):
            y[j] = y1[j]
            f[j] = f1[j]
        info[1] += 1
    tstate[0] = t0 + i_stop * h
    return k


def rk4_chunk(rhs, evfn, y, f, p, t0, h, i_start, i_stop, t_out, y_out, k, info, g_prev, flags,
              ev_t, ev_y, ev_i, tstate, dense, dstate):
    """Classical RK4 steps ``i_start .. i_stop-1`` of size ``h`` from ``t0``.

    ``y`` and ``f = rhs(t, y)`` hold the state at step ``i_start`` and are updated in
    place; ``evfn`` writes the ``m = g_prev.size`` event functions, ``g_prev`` their
    values at the current state (updated), ``flags`` (m, 2) their direction and
    terminal flag; events are recorded into ``ev_t``, ``ev_y``, ``ev_i``, counted
    by ``info[4]``. ``tstate[0]`` receives the time reached. ``t_out`` holds the
    remaining output times, ``y_out`` the window's rows; ``dense`` (4, n) and
    ``dstate`` (5,) keep the interpolant of a step whose samples did not all fit
    (:mod:`spatial_pendulum.integrate._common`). Returns the next output index.
    Checks that every array matches the state size ``y.size``.
    """
    n = y.size
    if (f.size != n or y_out.shape[1] != n or ev_y.shape[1] != n or tstate.size < 2
            or dense.shape[0] < 4 or dense.shape[1] != n or dstate.size < 5
            or flags.shape[0] != g_prev.size or ev_i.size != ev_t.size
            or ev_y.shape[0] != ev_t.size):
        info[0] = BAD_SIZE
        return k
    if n == SPECIALISED_SIZE:
        return _rk4_steps(SPECIALISED_SIZE, rhs, evfn, y, f, p, t0, h, i_start, i_stop, t_out,
                          y_out, k, info, g_prev, flags, ev_t, ev_y, ev_i, tstate, dense, dstate)
    return _rk4_steps(n, rhs, evfn, y, f, p, t0, h, i_start, i_stop, t_out, y_out, k, info,
                      g_prev, flags, ev_t, ev_y, ev_i, tstate, dense, dstate)



#: The same kernel as an ``inline="always"`` body, for entry points compiled per
#: right-hand side: called with ``rhs`` a numba dispatcher (``njit(inline="always")``),
#: numba compiles the kernel for that function and inlines it (no call through an
#: address). The same operations in the same order: the same bits as
#: :func:`rk4_chunk`. See ``spatial_pendulum.model.kernels``.
rk4_chunk_inline = nb.njit(inline="always")(rk4_chunk)
#: The kernel of every system: ``rhs`` and ``evfn`` passed by address
#: (``numba.types.FunctionType``), compiled once and cached.
rk4_chunk = nb.njit(
    types.int64(RHS_TYPE, RHS_TYPE, _f8_1d, _f8_1d, _f8_1d, types.float64, types.float64,
                types.int64, types.int64, _f8_1d, _f8_2d, types.int64, _i8_1d, _f8_1d, _i8_2d,
                _f8_1d, _f8_2d, _i8_1d, _f8_1d, _f8_2d, _f8_1d),
    cache=True,
)(rk4_chunk)
