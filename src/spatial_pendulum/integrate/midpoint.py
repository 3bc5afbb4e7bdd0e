"""The implicit midpoint rule: a compiled, fixed-step, symplectic kernel.

One step of size h from x_n solves for the midpoint z

    z = x_n + (h/2) F(t_n + h/2, z),        x_{n+1} = x_n + h F(t_n + h/2, z)

(Hairer, Lubich & Wanner 2006 [1]_, Sec. II.1 and VI.3). The rule is of order 2,
symmetric, conserves every quadratic first integral exactly, and is symplectic
when ``F`` is a canonical Hamiltonian vector field F = J grad H -- for a
non-separable H too. Its energy error then stays bounded, O(h^2), over
exponentially long times instead of growing (backward error analysis, [1]_ IX.8).
For the pendulum, ``F`` must therefore be the field in canonical coordinates,
:func:`spatial_pendulum.model.canonical.rhs`; the kernel itself is model-agnostic.

Iteration. The nonlinear equation is solved by a simplified Newton iteration
from the predictor z_0 = x_n + (h/2) F(z_{n-1}) (the previous step's midpoint
slope) with the matrix W = I - (h/2) J, J = ``jac``. W is factorised once and
kept from step to step while the iteration contracts by REFRESH_RATIO or better
per iteration; otherwise it is refreshed at the current iterate (at most once
per step). The iteration stops when the residual r = z - x_n - (h/2) F(z)
satisfies

    |r_j| <= atol + rtol * (|x_{n,j}| + (h/2) |F_j(z)|)    for every component j,

``rtol`` = :data:`NEWTON_RTOL` = 1e-14 by default, about 45 machine epsilons: the
smallest bound that the rounding of r itself cannot prevent; ``atol`` =
:data:`NEWTON_ATOL` = 1e-14 (in the units of the state; for the pendulum rad and
kg m^2/s) serves the components that vanish, such as a p_theta that is zero and
conserved, whose computed residual is pure rounding noise. Because the
iteration contracts by a factor ~ (h/2) |J(z) - J_W| per iteration (J_W the
Jacobian in W; with a fresh W this is O(h^2) and with a kept one at most
REFRESH_RATIO), the error left in z when it stops is below rounding, so the step is the
exact midpoint step to rounding and its symplecticity is not spoilt by a
systematic iteration error (which would show as a linear energy drift). A step
that has not converged after ``max_iter`` iterations stops the run with status
:data:`NOT_CONVERGED`; a residual that stalls within 100 times that bound because of rounding
(contraction ratio above 1/2 with a fresh W) is accepted.

State updates use compensated (Kahan) summation, so that rounding does not
accumulate over 10^6 and more steps.

Output samples inside a step are filled by cubic Hermite interpolation between
x_n and x_{n+1} with the slopes F(x_n), F(x_{n+1}) (error O(h^4), below the
method's O(h^2); two extra evaluations, only in steps holding a sample) and
passed through ``out_map`` (e.g. from canonical momenta back to velocities).

``info`` follows :mod:`spatial_pendulum.integrate.signatures`: (status, accepted
steps, rhs evaluations, rejected steps = 0, events); ``stats`` = (jac evaluations,
Newton iterations, 1 once ``W`` holds factors).

References
----------
.. [1] E. Hairer, C. Lubich, G. Wanner, "Geometric Numerical Integration", 2nd ed.,
       Springer 2006.
"""

from __future__ import annotations

import math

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
    interpolant_needed,
    step_events,
    write_samples,
)
from spatial_pendulum.integrate.signatures import (
    BAD_SIZE,
    BUFFER_FULL,
    JAC_TYPE,
    NONFINITE,
    NOT_CONVERGED,
    RHS_SIGNATURE,
    RHS_TYPE,
    SINGULAR,
    TERMINATED,
)

#: Default iteration tolerances (see the module docstring).
NEWTON_RTOL = 1e-14
NEWTON_ATOL = 1e-14
#: Default cap on Newton iterations per step.
MAX_ITER = 50
MIDPOINT_ORDER = 2
#: A residual that stops decreasing (ratio above this) within STALL_FACTOR times
#: the tolerance, with a fresh Newton matrix, is at the rounding floor: accepted.
_STALL_RATIO = 0.5
STALL_FACTOR = 100.0
#: The Newton matrix is kept while the residual falls by this factor or more per
#: iteration, and refreshed otherwise.
REFRESH_RATIO = 0.01

_f8_1d = types.float64[::1]
_f8_2d = types.float64[:, ::1]
_i8_1d = types.int64[::1]
_i8_2d = types.int64[:, ::1]


@nb.njit(cache=True)
def _lu_factor(W, piv):
    """In-place LU factorisation with partial pivoting; False if singular."""
    n = W.shape[0]
    for c in range(n):
        m = c
        big = abs(W[c, c])
        for r in range(c + 1, n):
            if abs(W[r, c]) > big:
                big = abs(W[r, c])
                m = r
        piv[c] = m
        if big == 0.0 or not math.isfinite(big):
            return False
        if m != c:
            for j in range(n):
                tmp = W[c, j]
                W[c, j] = W[m, j]
                W[m, j] = tmp
        for r in range(c + 1, n):
            W[r, c] /= W[c, c]
            f = W[r, c]
            for j in range(c + 1, n):
                W[r, j] -= f * W[c, j]
    return True


@nb.njit(cache=True)
def _lu_solve(W, piv, b):
    """Solve W x = b in place (b becomes x) with the factors of :func:`_lu_factor`."""
    n = W.shape[0]
    for c in range(n):
        m = piv[c]
        if m != c:
            tmp = b[c]
            b[c] = b[m]
            b[m] = tmp
    for r in range(n):
        acc = b[r]
        for j in range(r):
            acc -= W[r, j] * b[j]
        b[r] = acc
    for r in range(n - 1, -1, -1):
        acc = b[r]
        for j in range(r + 1, n):
            acc -= W[r, j] * b[j]
        b[r] = acc / W[r, r]


@nb.njit(cache=True)
def _hermite(rhs, t, x, t1, x1, p, fa, fb, C, info):
    """The step's cubic Hermite interpolant into ``C`` (x, F(x), x1, F(x1)): two
    evaluations of the field, only in steps that hold a sample or an event."""
    rhs(t, x, p, fa)
    rhs(t1, x1, p, fb)
    info[2] += 2
    for j in range(x.size):
        C[0, j] = x[j]
        C[1, j] = fa[j]
        C[2, j] = x1[j]
        C[3, j] = fb[j]


@nb.njit(cache=True)
def _newton_matrix(jac, tm, z, p, half, W, piv, stats):
    """W = LU(I - (h/2) jac(z)); False if singular or non-finite."""
    n = z.size
    jac(tm, z, p, W)
    stats[0] += 1
    for a in range(n):
        for b in range(n):
            W[a, b] = -half * W[a, b]
        W[a, a] += 1.0
    ok = _lu_factor(W, piv)
    stats[2] = 1 if ok else 0
    return ok


@nb.njit(
    types.int64(RHS_TYPE, JAC_TYPE, RHS_TYPE, RHS_TYPE, _f8_1d, _f8_1d, _f8_1d, _f8_2d, _i8_1d,
                _f8_1d, types.float64, types.float64, types.int64, types.int64, _f8_1d, _f8_2d,
                types.int64, types.float64, types.float64, types.int64, _i8_1d, _i8_1d,
                _f8_1d, _i8_2d, _f8_1d, _f8_2d, _i8_1d, _f8_1d, _f8_2d, _f8_1d),
    cache=True,
)
def midpoint_chunk(rhs, jac, out_map, evfn, x, s, comp, W, piv, p, t0, h, i_start, i_stop, t_out,
                   y_out, k, rtol, atol, max_iter, info, stats, g_prev, flags, ev_t, ev_y, ev_i,
                   tstate, C, dstate):
    """Implicit midpoint steps ``i_start .. i_stop-1`` of size ``h`` from ``t0``.

    Parameters
    ----------
    rhs, jac : compiled functions
        ``rhs(t, x, p, out)`` = F(t, x) and ``jac(t, x, p, out)`` = dF/dx (may be
        approximate: it only enters the Newton matrix).
    out_map : compiled function
        ``out_map(t, x, p, out)`` writes an output sample from the state ``x``.
    x, s, comp : ndarray, shape (n,)
        State at step ``i_start``, the last midpoint slope (initially F(t0, x);
        the predictor) and the Kahan compensation (initially zeros); updated in
        place, so that chunked calls give bit-identical results.
    W, piv : ndarray, shapes (n, n) and (n,)
        The factorised Newton matrix, kept between steps and calls (valid once
        ``stats[2]`` = 1; pass ``stats[2]`` = 0 initially).
    t_out, y_out, k
        Output times, output rows (shape (len(t_out), m)) and the next index.
    evfn, g_prev, flags, ev_t, ev_y, ev_i, tstate, C, dstate
        Events, evaluated on ``out_map(x)``, and the output window (``C`` (4, n) the
        interpolant kept for samples that did not fit), as in
        :func:`spatial_pendulum.integrate.rk4.rk4_chunk`.
    rtol, atol, max_iter
        Newton tolerances and iteration cap (see the module docstring).
    info, stats : int64 arrays
        (status, steps, rhs evaluations, 0) and (jac evaluations, iterations,
        W valid).

    Returns
    -------
    int
        The next output index.
    """
    n = x.size
    n_map = y_out.shape[1]
    if (s.size != n or comp.size != n or W.shape[0] != n or W.shape[1] != n or piv.size != n
            or n_map != n or tstate.size < 2 or ev_y.shape[1] != n_map
            or C.shape[0] < 4 or C.shape[1] != n or dstate.size < 5
            or flags.shape[0] != g_prev.size
            or ev_i.size != ev_t.size or ev_y.shape[0] != ev_t.size):
        info[0] = BAD_SIZE
        return k
    n_ev = g_prev.size
    g_new = np.empty(n_ev)
    g = np.empty(n_ev)
    xs = np.empty(n_ev)
    xb = np.empty(n)
    z = np.empty(n)
    F = np.empty(n)
    r = np.empty(n)
    x1 = np.empty(n)
    fa = np.empty(n)
    fb = np.empty(n)
    row = np.empty(y_out.shape[1])
    n_out = t_out.size
    room = y_out.shape[0]
    half = 0.5 * h
    if dstate[2] != 0.0:  # samples of the last step that did not fit the window
        k = flush_pending(HERMITE, C, dstate, out_map, True, p, x, t_out, y_out, k, xb, row)
        if dstate[2] != 0.0:
            tstate[0] = t0 + i_start * h
            return k
    for i in range(i_start, i_stop):
        t = t0 + i * h
        tm = t + half
        blocked = before_step(n_ev, info[4], ev_t.size, k, room, n_out)
        if blocked != 0:  # the event buffer or the output window is full
            if blocked == BUFFER_FULL:
                info[0] = BUFFER_FULL
            tstate[0] = t
            return k
        for j in range(n):
            z[j] = x[j] + half * s[j]
        fresh = False
        if stats[2] == 0:
            if not _newton_matrix(jac, tm, z, p, half, W, piv, stats):
                info[0] = SINGULAR if all_finite(W.ravel()) else NONFINITE
                tstate[0] = t
                return k
            fresh = True
        converged = False
        last = math.inf
        it = 0
        while it < max_iter:
            rhs(tm, z, p, F)
            info[2] += 1
            it += 1
            if not (all_finite(z) and all_finite(F)):
                info[0] = NONFINITE
                stats[1] += it
                tstate[0] = t
                return k
            worst = 0.0  # max_j |r_j| / scale_j
            for j in range(n):
                r[j] = (z[j] - x[j]) - half * F[j]
                sc = atol + rtol * (abs(x[j]) + half * abs(F[j]))
                if sc > 0.0:
                    q = abs(r[j]) / sc
                elif r[j] != 0.0:
                    q = math.inf
                else:
                    q = 0.0
                worst = max(worst, q)
            if worst <= 1.0:
                converged = True
                break
            if worst > REFRESH_RATIO * last and not fresh:
                # slow contraction with a kept matrix: refresh it here
                if not _newton_matrix(jac, tm, z, p, half, W, piv, stats):
                    info[0] = SINGULAR if all_finite(W.ravel()) else NONFINITE
                    stats[1] += it
                    tstate[0] = t
                    return k
                fresh = True
            elif worst <= STALL_FACTOR and worst > _STALL_RATIO * last:
                converged = True  # the rounding floor
                break
            last = worst
            _lu_solve(W, piv, r)
            for j in range(n):
                z[j] -= r[j]
        stats[1] += it
        if not converged:
            info[0] = NOT_CONVERGED
            tstate[0] = t
            return k
        # x_{n+1} = x_n + h F(z), compensated
        for j in range(n):
            inc = h * F[j] - comp[j]
            tj = x[j] + inc
            comp[j] = (tj - x[j]) - inc
            x1[j] = tj
            s[j] = F[j]
        t1 = t0 + (i + 1) * h
        fired = n_ev > 0 and step_events(evfn, out_map, True, t1, x1, p, row, g_prev, g_new,
                                         flags)
        stop = NO_STOP
        t_stop = t1
        if fired or (k < n_out and t_out[k] <= end_limit(HERMITE, t1, h)):
            if fired or interpolant_needed(HERMITE, t, h, t1, t_out, k, room):
                _hermite(rhs, t, x, t1, x1, p, fa, fb, C, info)
            if fired:  # the events, then the samples up to a terminal one
                k, stop, t_stop = after_step(HERMITE, C, t, h, t1, x1, evfn, out_map, True, p,
                                             g_prev, g_new, flags, xs, g, xb, row, ev_t, ev_y,
                                             ev_i, info, t_out, y_out, k, dstate)
            else:
                k = write_samples(HERMITE, C, t, h, t1, end_limit(HERMITE, t1, h), x1, out_map,
                                  True, p, xb, row, t_out, y_out, k, dstate)
        if stop <= 1.0:  # a terminal event: end on its root (xb; the predictor restarts)
            for j in range(n):
                x[j] = xb[j]
                comp[j] = 0.0
            rhs(t_stop, x, p, s)
            info[2] += 1
            info[1] += 1
            info[0] = TERMINATED
            tstate[0] = t_stop
            return k
        for j in range(n):
            x[j] = x1[j]
        info[1] += 1
    tstate[0] = t0 + i_stop * h
    return k


@nb.njit(RHS_SIGNATURE, cache=True)
def identity_map(t, x, p, out):
    """``out = x``: the output map of a system integrated in its own coordinates."""
    for j in range(x.size):
        out[j] = x[j]
