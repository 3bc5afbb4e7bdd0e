"""Compiled integrator kernels, independent of any model.

Every kernel takes the right-hand side as a first-class compiled function of type
:data:`RHS_TYPE`, ``rhs(t, y, p, out) -> None`` writing dy/dt into ``out``; any
function compiled with ``numba.njit(RHS_SIGNATURE)`` on states of size :data:`N`
qualifies (friction, torques, other members of the family). Because the kernels
are compiled eagerly against that function *type* (not against one function), they
are cached on disk once and serve every right-hand side.

A kernel advances at most a given number of steps and writes the output samples
that fall inside them, so a driver can call it in chunks (for a progress bar)
without changing a single bit of the result.

Status codes in ``info[0]``: 0 running/finished, -1 non-finite state, -2 step size
underflow, -3 too many steps. ``info`` = (status, accepted steps, rhs evaluations,
rejected steps).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np
from numba import types

from spatial_pendulum.integrate import _dop853_tableau as _T

RHS_SIGNATURE = types.void(types.float64, types.float64[::1], types.float64[::1],
                           types.float64[::1])
JAC_SIGNATURE = types.void(types.float64, types.float64[::1], types.float64[::1],
                           types.float64[:, ::1])
SCALAR_SIGNATURE = types.float64(types.float64[::1], types.float64[::1])
RHS_TYPE = types.FunctionType(RHS_SIGNATURE)
SCALAR_TYPE = types.FunctionType(SCALAR_SIGNATURE)

OK, NONFINITE, STEP_UNDERFLOW, MAX_STEPS = 0, -1, -2, -3

#: State size of the two-joint family, (theta, phi, theta_dot, phi_dot). A
#: compile-time constant: with the size known, LLVM unrolls the per-component loops
#: instead of vectorising them with run-time checks, which costs a quarter of an
#: RK4 step (measured in benchmarks/run.py, docs/benchmarks.md).
N = 4

_f8_1d = types.float64[::1]
_f8_2d = types.float64[:, ::1]
_i8_1d = types.int64[::1]

# DOP853 constants (frozen into the compiled code)
_NS = _T.N_STAGES
_A = np.ascontiguousarray(_T.A)
_B = np.ascontiguousarray(_T.B)
_C = np.ascontiguousarray(_T.C)
_E3 = np.ascontiguousarray(_T.E3)
_E5 = np.ascontiguousarray(_T.E5)
_D = np.ascontiguousarray(_T.D)
_SAFETY, _MIN_FACTOR, _MAX_FACTOR = 0.9, 0.2, 10.0
#: Smallest DOP853 step relative to the end time: below it the run stops (status
#: STEP_UNDERFLOW, or NONFINITE if non-finite trials drove it there) instead of
#: creeping on with steps that no double-precision time grid can resolve. 1e-14 of
#: the interval is ~50 ulp of t_end.
MIN_STEP_REL = 1e-14
_ERROR_EXPONENT = -1.0 / 8.0  # error estimator of order 7
DOP853_ORDER = 8
RK4_ORDER = 4


@nb.njit(cache=True)
def _all_finite(y):
    for v in y:
        if not math.isfinite(v):
            return False
    return True


# --------------------------------------------------------------------- RK4
@nb.njit(
    types.int64(RHS_TYPE, _f8_1d, _f8_1d, _f8_1d, types.float64, types.float64, types.int64,
                types.int64, _f8_1d, _f8_2d, types.int64, _i8_1d),
    cache=True,
)
def rk4_chunk(rhs, y, f, p, t0, h, i_start, i_stop, t_out, y_out, k, info):
    """Classical RK4 steps ``i_start .. i_stop-1`` of size ``h`` from ``t0``.

    ``y`` and ``f = rhs(t, y)`` hold the state at step ``i_start`` and are updated in
    place. Output samples ``t_out[k:]`` inside each step are filled by cubic Hermite
    interpolation (error O(h^4), the order of the method); a sample on a step end
    gets the step's value exactly. Returns the next output index.
    """
    n = N
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)
    tmp = np.empty(n)
    y1 = np.empty(n)
    f1 = np.empty(n)
    n_out = t_out.size
    for i in range(i_start, i_stop):
        t = t0 + i * h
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
        if not (_all_finite(y1) and _all_finite(f1)):
            info[0] = NONFINITE
            return k
        t1 = t0 + (i + 1) * h
        while k < n_out and t_out[k] <= t1 + 1e-9 * h:
            s = (t_out[k] - t) / h
            if s >= 1.0 - 1e-9:
                for j in range(n):
                    y_out[k, j] = y1[j]
            else:
                h00 = (1.0 + 2.0 * s) * (1.0 - s) ** 2
                h10 = s * (1.0 - s) ** 2
                h01 = s * s * (3.0 - 2.0 * s)
                h11 = s * s * (s - 1.0)
                for j in range(n):
                    y_out[k, j] = (h00 * y[j] + h10 * h * f[j] + h01 * y1[j]
                                   + h11 * h * f1[j])
            k += 1
        for j in range(n):
            y[j] = y1[j]
            f[j] = f1[j]
        info[1] += 1
    return k


# ------------------------------------------------------------------ DOP853
@nb.njit(cache=True)
def _rms_scaled(v, y, rtol, atol):
    s = 0.0
    for j in range(v.size):
        sc = atol + abs(y[j]) * rtol
        s += (v[j] / sc) ** 2
    return math.sqrt(s / v.size)


@nb.njit(
    types.float64(RHS_TYPE, types.float64, _f8_1d, _f8_1d, _f8_1d, types.float64,
                  types.float64, types.float64),
    cache=True,
)
def dop853_initial_step(rhs, t0, y0, f0, p, t_bound, rtol, atol):
    """Initial step size by Hairer, Norsett & Wanner (1993), Sec. II.4 (as in SciPy)."""
    n = N
    interval = abs(t_bound - t0)
    if interval == 0.0:
        return 0.0
    d0 = _rms_scaled(y0, y0, rtol, atol)
    d1 = _rms_scaled(f0, y0, rtol, atol)
    h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    h0 = min(h0, interval)
    if not h0 > 0.0:  # |f0| overflowed the scaled norm: start tiny, let control grow h
        return 1e-12 * interval
    y1 = np.empty(n)
    for j in range(n):
        y1[j] = y0[j] + h0 * f0[j]
    f1 = np.empty(n)
    rhs(t0 + h0, y1, p, f1)
    diff = np.empty(n)
    for j in range(n):
        diff[j] = f1[j] - f0[j]
    d2 = _rms_scaled(diff, y0, rtol, atol) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / DOP853_ORDER)
    return min(100.0 * h0, h1, interval)


@nb.njit(
    types.float64(RHS_TYPE, _f8_1d, _f8_1d, _f8_1d, types.float64, types.float64,
                  types.float64, types.float64, types.float64, types.int64, _f8_1d, _f8_2d,
                  types.int64, _i8_1d, _f8_1d),
    cache=True,
)
def dop853_chunk(rhs, y, f, p, t, h, t_end, rtol, atol, max_steps, t_out, y_out, k, info,
                 tstate):
    """At most ``max_steps`` accepted DOP853 steps from ``t`` towards ``t_end``.

    ``y`` and ``f`` are updated in place; the step size to try next is returned,
    the time reached is written to ``tstate[0]`` and the next output index to
    ``tstate[1]``. Error control as in Hairer's DOP853 and SciPy: the error norm
    combines the 5th- and 3rd-order estimates, scaled by ``atol + rtol*max(|y|,
    |y_new|)``. Output samples are evaluated with the 7th-order dense output.
    """
    n = N
    K = np.empty((16, n))
    ytmp = np.empty(n)
    y_new = np.empty(n)
    f_new = np.empty(n)
    F = np.empty((7, n))
    n_out = t_out.size
    steps = 0
    while steps < max_steps and t < t_end:
        min_step = max(10.0 * abs(np.nextafter(t, np.inf) - t), MIN_STEP_REL * t_end)
        if h < min_step:
            h = min_step
        accepted = False
        rejected = False
        while not accepted:
            if not h >= min_step:  # also catches a NaN step
                info[0] = STEP_UNDERFLOW
                tstate[0] = t
                tstate[1] = k
                return h
            t_new = t + h
            if t_new > t_end:
                t_new = t_end
            hh = t_new - t
            for j in range(n):
                K[0, j] = f[j]
            for s in range(1, _NS):
                for j in range(n):
                    acc = 0.0
                    for r in range(s):
                        acc += _A[s, r] * K[r, j]
                    ytmp[j] = y[j] + hh * acc
                rhs(t + _C[s] * hh, ytmp, p, K[s])
            for j in range(n):
                acc = 0.0
                for r in range(_NS):
                    acc += _B[r] * K[r, j]
                y_new[j] = y[j] + hh * acc
            rhs(t + hh, y_new, p, f_new)
            info[2] += _NS
            for j in range(n):
                K[_NS, j] = f_new[j]
            if not (_all_finite(y_new) and _all_finite(f_new)):
                # a non-finite trial: shrink the step; stop if it cannot be cured
                h = hh * _MIN_FACTOR
                rejected = True
                info[3] += 1
                if not h >= min_step:  # also catches a NaN step
                    info[0] = NONFINITE
                    tstate[0] = t
                    tstate[1] = k
                    return h
                continue
            e5 = 0.0
            e3 = 0.0
            for j in range(n):
                a5 = 0.0
                a3 = 0.0
                for r in range(_NS + 1):
                    a5 += _E5[r] * K[r, j]
                    a3 += _E3[r] * K[r, j]
                sc = atol + max(abs(y[j]), abs(y_new[j])) * rtol
                e5 += (a5 / sc) ** 2
                e3 += (a3 / sc) ** 2
            if e5 == 0.0 and e3 == 0.0:
                err = 0.0
            else:
                err = abs(hh) * e5 / math.sqrt((e5 + 0.01 * e3) * n)
            if err < 1.0:
                if err == 0.0:
                    factor = _MAX_FACTOR
                else:
                    factor = min(_MAX_FACTOR, _SAFETY * err ** _ERROR_EXPONENT)
                if rejected:
                    factor = min(1.0, factor)
                h_next = hh * factor
                accepted = True
            else:
                h = hh * max(_MIN_FACTOR, _SAFETY * err ** _ERROR_EXPONENT)
                rejected = True
                info[3] += 1
        # dense output for the samples inside (t, t_new]
        if k < n_out and t_out[k] <= t_new:
            for s in range(_NS + 1, 16):
                for j in range(n):
                    acc = 0.0
                    for r in range(s):
                        acc += _A[s, r] * K[r, j]
                    ytmp[j] = y[j] + hh * acc
                rhs(t + _C[s] * hh, ytmp, p, K[s])
            info[2] += 3
            for j in range(n):
                dy = y_new[j] - y[j]
                F[0, j] = dy
                F[1, j] = hh * f[j] - dy
                F[2, j] = 2.0 * dy - hh * (f_new[j] + f[j])
                for m in range(4):
                    acc = 0.0
                    for r in range(16):
                        acc += _D[m, r] * K[r, j]
                    F[3 + m, j] = hh * acc
            while k < n_out and t_out[k] <= t_new:
                if t_out[k] == t_new:
                    for j in range(n):
                        y_out[k, j] = y_new[j]
                else:
                    x = (t_out[k] - t) / hh
                    for j in range(n):
                        v = 0.0
                        for i in range(7):
                            v += F[6 - i, j]
                            if i % 2 == 0:
                                v *= x
                            else:
                                v *= 1.0 - x
                        y_out[k, j] = v + y[j]
                k += 1
        for j in range(n):
            y[j] = y_new[j]
            f[j] = f_new[j]
        t = t_new
        h = h_next
        steps += 1
        info[1] += 1
    if steps >= max_steps and t < t_end:
        pass  # the driver decides whether the step budget is exhausted
    tstate[0] = t
    tstate[1] = k
    return h


# ------------------------------------------------------------ diagnostics
@nb.njit(types.void(SCALAR_TYPE, _f8_2d, _f8_1d, _f8_1d), cache=True)
def evaluate_scalar(fn, Y, p, out):
    """``out[i] = fn(Y[i], p)`` for every row of ``Y``."""
    row = np.empty(Y.shape[1])
    for i in range(Y.shape[0]):
        for j in range(Y.shape[1]):
            row[j] = Y[i, j]
        out[i] = fn(row, p)
