"""Ensembles of independent runs of one system: compiled kernels, parallel over runs.

Each kernel integrates the rows ``rows`` of a batch, one run per row, in a
``numba.prange`` loop over the rows (threads on all cores, ``numba.set_num_threads``
limits them). Every run calls the serial kernel of its method
(:func:`~spatial_pendulum.integrate.rk4.rk4_chunk`,
:func:`~spatial_pendulum.integrate.dop853.dop853_chunk`,
:func:`~spatial_pendulum.integrate.midpoint.midpoint_chunk`) once over its whole
span, as :class:`~spatial_pendulum.integrate.Integrator` calls it in chunks (the
chunks change no bit, kernel contract rule 4), so that every run is identical to
the bit to the same run made alone. Adaptive runs choose their own steps.

Arrays (``N`` runs, ``n`` state components, ``m`` parameters, ``S`` samples):
``Y0`` (N, n) the initial states, ``P`` (N, m) the parameter vectors, ``t_out``
(S,) the output times, shared by all runs, ``Y_out`` (N, S, n) the samples, ``info``
(N, INFO_SIZE) the kernel's counts per run (:mod:`~spatial_pendulum.integrate.
signatures`), ``k_out`` (N,) the samples written per run and ``t_out_run`` (N, 2)
the time reached and the time of a failure (NaN if none). A run that fails keeps its
samples up to the failure; its rows after ``k_out`` are not written (the caller
fills them). A run whose field is not finite at its initial state gets the status
:data:`BAD_START` and no step.

The fixed-step kernels take the number of steps and the step (t_end / steps, as
:class:`~spatial_pendulum.integrate.Integrator` computes them from t0 = 0).

:func:`invariants_batch` evaluates two scalar functions of the state (energy,
momentum) on every sample written, NaN on the others.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np
from numba import types

from spatial_pendulum.integrate._common import all_finite
from spatial_pendulum.integrate.dop853 import dop853_chunk
from spatial_pendulum.integrate.midpoint import midpoint_chunk
from spatial_pendulum.integrate.rk4 import rk4_chunk
from spatial_pendulum.integrate.signatures import (
    INFO_SIZE,
    JAC_TYPE,
    MAX_STEPS,
    OK,
    RHS_TYPE,
    SCALAR_TYPE,
)

__all__ = ["BAD_START", "dop853_batch", "invariants_batch", "midpoint_batch", "rk4_batch",
           "rk4_sample_steps"]

#: Status of a run whose field is not finite at its initial state (no step taken):
#: the batch form of the error a single run raises before it starts.
BAD_START = -100

_f8_1d = types.float64[::1]
_f8_2d = types.float64[:, ::1]
_f8_3d = types.float64[:, :, ::1]
_i8_1d = types.int64[::1]
_i8_2d = types.int64[:, ::1]


@nb.njit(cache=True)
def _start(field, t0, y, p, f, info):
    """f = field(t0, y) into NaN-filled slopes, counted; False if not finite."""
    for j in range(f.size):
        f[j] = np.nan
    field(t0, y, p, f)
    info[2] += 1
    if not all_finite(f):
        info[0] = BAD_START
        return False
    return True


@nb.njit(
    types.void(RHS_TYPE, RHS_TYPE, _i8_1d, _f8_2d, _f8_2d, types.float64, types.int64, _f8_1d,
               _f8_3d, _i8_2d, _i8_1d, _f8_2d),
    parallel=True, cache=True,
)
def rk4_batch(field, evfn, rows, Y0, P, h, steps, t_out, Y_out, info, k_out, t_run):
    """Classical RK4, ``steps`` steps of ``h`` from t = 0, for the runs ``rows``."""
    n = Y0.shape[1]
    for r in nb.prange(rows.size):
        i = rows[r]
        y = Y0[i].copy()
        p = P[i].copy()
        f = np.empty(n)
        inf = info[i]
        for j in range(INFO_SIZE):
            inf[j] = 0
        t_run[i, 1] = math.nan
        k = 0
        if t_out[0] == 0.0:
            for j in range(n):
                Y_out[i, 0, j] = y[j]
            k = 1
        if not _start(field, 0.0, y, p, f, inf):
            k_out[i] = k
            t_run[i, 0] = 0.0
            continue
        tstate = np.zeros(2)
        dense = np.empty((8, n))
        dstate = np.zeros(5)
        g_prev = np.empty(0)
        flags = np.zeros((0, 2), dtype=np.int64)
        ev_t = np.empty(0)
        ev_y = np.empty((0, n))
        ev_i = np.empty(0, dtype=np.int64)
        k = rk4_chunk(field, evfn, y, f, p, 0.0, h, 0, steps, t_out, Y_out[i], k, inf,
                      g_prev, flags, ev_t, ev_y, ev_i, tstate, dense, dstate)
        k_out[i] = k
        if inf[0] == OK:
            t_run[i, 0] = tstate[0]
        else:
            t_run[i, 0] = inf[1] * h
            t_run[i, 1] = (inf[1] + 1) * h


@nb.njit(
    types.void(RHS_TYPE, RHS_TYPE, _i8_1d, _f8_2d, _f8_2d, types.float64, types.float64,
               types.float64, types.int64, _f8_1d, _f8_3d, _i8_2d, _i8_1d, _f8_2d),
    parallel=True, cache=True,
)
def dop853_batch(field, evfn, rows, Y0, P, t_end, rtol, atol, max_steps, t_out, Y_out, info,
                 k_out, t_run):
    """DOP853 from t = 0 to ``t_end``, each run with its own steps, for the runs ``rows``.

    At most ``max_steps`` accepted steps per run (status MAX_STEPS beyond).
    """
    n = Y0.shape[1]
    for r in nb.prange(rows.size):
        i = rows[r]
        y = Y0[i].copy()
        p = P[i].copy()
        f = np.empty(n)
        inf = info[i]
        for j in range(INFO_SIZE):
            inf[j] = 0
        t_run[i, 1] = math.nan
        k = 0
        if t_out[0] == 0.0:
            for j in range(n):
                Y_out[i, 0, j] = y[j]
            k = 1
        if not _start(field, 0.0, y, p, f, inf):
            k_out[i] = k
            t_run[i, 0] = 0.0
            continue
        tstate = np.zeros(2)
        dense = np.empty((8, n))
        dstate = np.zeros(5)
        g_prev = np.empty(0)
        flags = np.zeros((0, 2), dtype=np.int64)
        ev_t = np.empty(0)
        ev_y = np.empty((0, n))
        ev_i = np.empty(0, dtype=np.int64)
        dop853_chunk(field, evfn, y, f, p, 0.0, 0.0, t_end, rtol, atol, max_steps, t_out,
                     Y_out[i], k, inf, tstate, g_prev, flags, ev_t, ev_y, ev_i, dense, dstate)
        k_out[i] = int(tstate[1])
        t = tstate[0]
        t_run[i, 0] = t
        if inf[0] == OK and t < t_end:  # the step budget is spent
            inf[0] = MAX_STEPS
        if inf[0] < 0:
            t_run[i, 1] = t


@nb.njit(
    types.void(RHS_TYPE, JAC_TYPE, RHS_TYPE, RHS_TYPE, RHS_TYPE, _i8_1d, _f8_2d, _f8_2d,
               types.float64, types.int64, types.float64, types.float64, types.int64, _f8_1d,
               _f8_3d, _i8_2d, _i8_2d, _i8_1d, _f8_2d),
    parallel=True, cache=True,
)
def midpoint_batch(field, jac, to_x, out_map, evfn, rows, Y0, P, h, steps, newton_rtol,
                   newton_atol, max_iter, t_out, Y_out, info, stats, k_out, t_run):
    """The implicit midpoint rule in the coordinates x = to_x(y), for the runs ``rows``.

    Samples are ``out_map(x)``; the first one is the initial state as given.
    ``stats`` (N, 3) receives the Newton counts (jac evaluations, iterations, W valid).
    """
    n = Y0.shape[1]
    for r in nb.prange(rows.size):
        i = rows[r]
        y = Y0[i].copy()
        p = P[i].copy()
        x = np.empty(n)
        to_x(0.0, y, p, x)
        s = np.empty(n)
        inf = info[i]
        st = stats[i]
        for j in range(INFO_SIZE):
            inf[j] = 0
        for j in range(st.size):
            st[j] = 0
        t_run[i, 1] = math.nan
        k = 0
        if t_out[0] == 0.0:
            for j in range(n):
                Y_out[i, 0, j] = y[j]
            k = 1
        if not _start(field, 0.0, x, p, s, inf):
            k_out[i] = k
            t_run[i, 0] = 0.0
            continue
        comp = np.zeros(n)
        W = np.empty((n, n))
        piv = np.empty(n, dtype=np.int64)
        tstate = np.zeros(2)
        dense = np.empty((8, n))
        dstate = np.zeros(5)
        g_prev = np.empty(0)
        flags = np.zeros((0, 2), dtype=np.int64)
        ev_t = np.empty(0)
        ev_y = np.empty((0, n))
        ev_i = np.empty(0, dtype=np.int64)
        k = midpoint_chunk(field, jac, out_map, evfn, x, s, comp, W, piv, p, 0.0, h, 0, steps,
                           t_out, Y_out[i], k, newton_rtol, newton_atol, max_iter, inf, st,
                           g_prev, flags, ev_t, ev_y, ev_i, tstate, dense, dstate)
        k_out[i] = k
        if inf[0] == OK:
            t_run[i, 0] = tstate[0]
        else:
            t_run[i, 0] = inf[1] * h
            t_run[i, 1] = (inf[1] + 1) * h


@nb.njit(
    types.void(SCALAR_TYPE, SCALAR_TYPE, _i8_1d, _f8_2d, _f8_3d, _i8_1d, _f8_2d, _f8_2d),
    parallel=True, cache=True,
)
def invariants_batch(fa, fb, rows, P, Y_out, k_out, A, B):
    """A[i, k] = fa(Y_out[i, k], P[i]) and B likewise for the samples written; NaN after."""
    S = Y_out.shape[1]
    for r in nb.prange(rows.size):
        i = rows[r]
        p = P[i].copy()
        for k in range(S):
            if k < k_out[i]:
                A[i, k] = fa(Y_out[i, k], p)
                B[i, k] = fb(Y_out[i, k], p)
            else:
                A[i, k] = np.nan
                B[i, k] = np.nan


@nb.njit(types.boolean(_f8_1d, types.float64, types.int64, _i8_1d), cache=True)
def rk4_sample_steps(t_out, h, steps, m_out):
    """Whether every sample of :func:`rk4_batch` is a step's end state, copied exactly.

    Replays the sampling of :func:`~spatial_pendulum.integrate.rk4.rk4_chunk` from
    t0 = 0 (the same comparisons on the same floats): ``m_out[k]`` receives the number
    of steps after which sample k is written (0: the initial state, at t_out[0] == 0).
    False where a sample would be interpolated within a step or is never reached.
    """
    S = t_out.size
    k = 0
    if S > 0 and t_out[0] == 0.0:
        m_out[0] = 0
        k = 1
    t0 = 0.0
    for i in range(steps):
        if k >= S:
            break
        t = t0 + i * h
        t1 = t0 + (i + 1) * h
        while k < S and t_out[k] <= t1 + 1e-9 * h:
            s = (t_out[k] - t) / h
            if not s >= 1.0 - 1e-9:
                return False
            m_out[k] = i + 1
            k += 1
    return k == S
