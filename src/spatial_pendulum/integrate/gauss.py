"""Gauss-Legendre collocation: compiled, fixed-step, symplectic kernels of order 2s.

One step of size h from x_n solves the s stage equations for the increments Z_i

    Z_i = h sum_j a_ij F(t_n + c_j h, x_n + Z_j),     i = 1 .. s,
    x_{n+1} = x_n + h sum_j b_j F(t_n + c_j h, x_n + Z_j),

with the tableau of :mod:`spatial_pendulum.integrate._gauss_tableau` (c_i the roots
of the shifted Legendre polynomial P_s(2x - 1)). The s-stage method is of order 2s,
symmetric, conserves every quadratic first integral exactly and is symplectic
when ``F`` is a canonical Hamiltonian field, non-separable ones included (Hairer,
Lubich & Wanner 2006 [1]_, Sec. II.1.3, IV.2, VI.4). Its energy error then stays
bounded, O(h^2s), over exponentially long times (backward error analysis, [1]_
IX.8). s = 1 is the implicit midpoint rule (:mod:`~spatial_pendulum.integrate.
midpoint`), whose structure this kernel follows: for the pendulum, ``F`` must be
the field in canonical coordinates, :func:`spatial_pendulum.model.canonical.rhs`.

Iteration. The s n equations are solved by a simplified Newton iteration with the
matrix W = I - h [a_ij J_j] (block (i, j) of size n), the stage Jacobians J_j =
J(t_n + h/2) + (c_j - 1/2) h J' extrapolated linearly in time from the last two
Jacobians ``jac`` took, each at the predicted middle of its step, x_n + sum_i b_i Z_i
(one Jacobian alone: J' = 0). The variation of the Jacobian across the stages limits
the contraction to O(h^2) with one Jacobian for all stages, and to O(h^3) with the
slope. W is built and factorised at every step; a fresh Jacobian is taken at the
start of a step when the last step's iteration contracted by less than
:data:`REFRESH_RATIO` per iteration (otherwise the two are extrapolated on), and
within a step, once, at the current iterate and without the slope, when the
iteration contracts by less than :data:`SLOW_RATIO` (steps too large for the
slope). Between evaluations, the inverse of W is improved by Broyden's rank-one
updates (his second method, on the inverse: [2]_ Sec. IV.8 for the iteration, C. G.
Broyden, Math. Comp. 19 (1965) for the update) with the iteration's own steps and
residual differences (no evaluation:
the secants follow the variation of the Jacobian across the stages that W lacks;
restarted with every new W; not near the rounding floor). A step whose iteration
fails (non-finite, or ``max_iter`` iterations) is tried once more from the guess
Z_i = c_i h F(x_n) with a fresh Jacobian. The starting guess extrapolates the
previous step's collocation polynomial, Z_i = sum_j PREDICT[i, j] Z_j^prev ([1]_
Sec. VIII.6.1; error O(h^{s+1})). The iteration stops when the residual
r_i = Z_i - h sum_j a_ij F_j satisfies

    |r_ij| <= atol + rtol * (|x_{n,j}| + |Z_ij|)    for every stage i and component j,

``rtol`` = ``atol`` = 1e-14 by default (the midpoint rule's bounds, about 45
machine epsilons; the error left in x_{n+1} = x_n + h sum_j b_j F_j is then about
h |J| times that), or, without evaluating the field at the corrected stages, when the
last correction dZ is so small that the error it leaves, estimated from the
contraction theta = |r^(k)| / |r^(k-1)| as theta / (1 - theta) |dZ| ([2]_ Sec.
IV.8), carried to the step's end by at most sum_j |d_j| (d = A^-T b), is below that
same h |J| times the bound (``|J|`` the row-sum norm of the middle Jacobian, h |J|
capped at 1). The step's end is then x_n + sum_j d_j (Z_j - dZ_j), computed as
x_n + h sum_j b_j F_j + sum_j d_j (r_j - dZ_j) (the F_j of the last evaluated
iterate: the same value, with the rounding of the quadrature sum). A residual that
stalls within 100 times the bound is the rounding floor and is accepted. A step that
has not converged in either try stops the run with status NOT_CONVERGED (NONFINITE
where the field became non-finite). The update of x uses
compensated (Kahan) summation.

Output. Samples inside a step are filled by the cubic Hermite interpolant of
x_n, x_{n+1} and the slopes F(x_n), F(x_{n+1}) (error O(h^4): below the order of
the step ends for s >= 3; two extra evaluations, only in steps holding a sample or
an event), passed through ``out_map``; a sample on a step end is the step's value.

``info`` follows :mod:`spatial_pendulum.integrate.signatures`; ``stats`` = (jac
evaluations, Newton iterations, 1 once the Jacobian history holds one).

References
----------
.. [1] E. Hairer, C. Lubich, G. Wanner, "Geometric Numerical Integration", 2nd ed.,
       Springer 2006.
.. [2] E. Hairer, G. Wanner, "Solving Ordinary Differential Equations II", 2nd ed.,
       Springer 1996.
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
from spatial_pendulum.integrate.midpoint import (
    _STALL_RATIO,
    STALL_FACTOR,
    _hermite,
    _lu_factor,
    _lu_solve,
)
from spatial_pendulum.integrate.signatures import (
    BAD_SIZE,
    BUFFER_FULL,
    JAC_TYPE,
    NONFINITE,
    NOT_CONVERGED,
    RHS_TYPE,
    SINGULAR,
    TERMINATED,
)

#: Default iteration tolerances and cap (those of the midpoint rule).
NEWTON_RTOL = 1e-14
NEWTON_ATOL = 1e-14
MAX_ITER = 50
#: A step whose iteration contracted by less than this factor per iteration (its
#: worst ratio of successive residuals) makes the next step take a fresh Jacobian;
#: otherwise the last two are extrapolated (measured on the paper's case, dt = 1/160
#: to 1/10 s, 0 to 1e-2: 1e-3 the fewest evaluations or within 3 % of them; 1e-2
#: takes fewer Jacobians and more iterations, 0 one Jacobian a step).
REFRESH_RATIO = 1e-3
#: A step whose iteration contracts by less than this takes a fresh Jacobian at its
#: current iterate, the same for all stages (at most once a step).
SLOW_RATIO = 0.3
#: The factor of the bound below which the last correction is taken without
#: evaluating the field at it (module docstring): 0 ends every step on an evaluated
#: residual (measured on the paper's case over 100 s: 8 to 10 % more evaluations,
#: 9.7x instead of 10.6x fewer than the midpoint rule at 1e-5 J for gauss6 and gauss8;
#: on Euler's rigid body over 1e5 steps the systematic drift of the energy, ~5e-18
#: relative a step with 1, mostly 3x to 15x smaller).
LAST_CORRECTION = 1.0
#: Broyden updates of the inverse Newton matrix kept in a step (it restarts at
#: every new matrix).
_MAX_UPDATES = 16
#: Contraction ratios count while the scaled residual exceeds this (far above the
#: rounding floor, where the ratio is noise).
_THETA_FLOOR = 1e3

_f8_1d = types.float64[::1]
_f8_2d = types.float64[:, ::1]
_i8_1d = types.int64[::1]
_i8_2d = types.int64[:, ::1]


@nb.njit(cache=True)
def _jacobian(jac, t, x, Z, p, h, b, Jh, gs, Y, stats):
    """A fresh Jacobian at the predicted middle of the step, (t + h/2, x + sum_i b_i Z_i),
    into ``Jh[:n]``; the one before moves to ``Jh[n:]`` (``gs`` = (its time, the
    time of the one before or NaN where the history restarts))."""
    n = x.size
    s = b.size
    for a in range(n):
        acc = 0.0
        for i in range(s):
            acc += b[i] * Z[i, a]
        Y[a] = x[a] + acc
    if stats[2] == 0:
        gs[1] = math.nan  # a new history: no slope
    else:
        for a in range(n):
            for q in range(n):
                Jh[n + a, q] = Jh[a, q]
        gs[1] = gs[0]
    jac(t + 0.5 * h, Y, p, Jh[:n])
    gs[0] = t + 0.5 * h
    stats[0] += 1
    stats[2] = 1


@nb.njit(cache=True)
def _newton_matrix(t, h, A, c, Jh, gs, Jm, dJ, W, piv, use_slope):
    """W = LU(I - h [a_ij J_j]) with stage Jacobians J_j = J(t + h/2) + (c_j - 1/2) h J',
    both extrapolated linearly in time from the last two Jacobians (``Jh``, at the
    times ``gs[0]``, ``gs[1]``), or J_j = the last one (``use_slope`` False, or one
    only). False if singular or non-finite."""
    n = Jm.shape[0]
    s = A.shape[0]
    tm = t + 0.5 * h
    have_slope = use_slope and not math.isnan(gs[1]) and gs[0] != gs[1]
    for a in range(n):
        for q in range(n):
            if have_slope:
                slope = (Jh[a, q] - Jh[n + a, q]) / (gs[0] - gs[1])
            else:
                slope = 0.0
            Jm[a, q] = Jh[a, q] + (tm - gs[0]) * slope
            dJ[a, q] = h * slope
    for i in range(s):
        for j in range(s):
            f = -h * A[i, j]
            w = c[j] - 0.5
            for a in range(n):
                for q in range(n):
                    W[i * n + a, j * n + q] = f * (Jm[a, q] + w * dJ[a, q])
    for r in range(s * n):
        W[r, r] += 1.0
    return _lu_factor(W, piv)


@nb.njit(cache=True)
def _apply(W, piv, U, V, m, y, out):
    """out = H y for H = W^-1 + sum_{i < m} U_i V_i^T: the inverse with Broyden's
    updates (W as factorised by ``_lu_factor``)."""
    for q in range(y.size):
        out[q] = y[q]
    _lu_solve(W, piv, out)
    for i in range(m):
        acc = 0.0
        for q in range(y.size):
            acc += V[i, q] * y[q]
        for q in range(y.size):
            out[q] += acc * U[i, q]


@nb.njit(cache=True)
def start_stages(h, c, f0, Z):
    """The starting guess of a first step from x with F(x) = ``f0``: Z_i = c_i h f0."""
    for i in range(Z.shape[0]):
        for j in range(Z.shape[1]):
            Z[i, j] = c[i] * h * f0[j]


@nb.njit(
    types.int64(RHS_TYPE, JAC_TYPE, RHS_TYPE, RHS_TYPE, _f8_1d, _f8_2d, _f8_1d, _f8_2d, _i8_1d,
                _f8_2d, _f8_1d, _f8_1d, _f8_2d, _f8_1d, _f8_1d, _f8_2d, _f8_1d,
                types.float64, types.float64, types.int64, types.int64, _f8_1d, _f8_2d,
                types.int64, types.float64, types.float64, types.int64, _i8_1d, _i8_1d,
                _f8_1d, _i8_2d, _f8_1d, _f8_2d, _i8_1d, _f8_1d, _f8_2d, _f8_1d),
    cache=True,
)
def gauss_chunk(rhs, jac, out_map, evfn, x, Z, comp, W, piv, Jh, gs, p, A, b, c, P, d, t0, h,
                i_start, i_stop, t_out, y_out, k, rtol, atol, max_iter, info, stats, g_prev,
                flags, ev_t, ev_y, ev_i, tstate, C, dstate):
    """Gauss-Legendre steps ``i_start .. i_stop-1`` of size ``h`` from ``t0``.

    Parameters
    ----------
    rhs, jac, out_map, evfn : compiled functions
        As for :func:`spatial_pendulum.integrate.midpoint.midpoint_chunk` (``jac``
        may be approximate: it only enters the Newton matrix).
    x, Z, comp : ndarray, shapes (n,), (s, n), (n,)
        The state at step ``i_start``, the starting guess of its stage increments
        (initially :func:`start_stages`; then the kernel's extrapolation) and the
        Kahan compensation (initially zeros); updated in place, so that chunked
        calls give bit-identical results.
    W, piv : ndarray, shapes (s n, s n) and (s n,)
        Room for the factorised Newton matrix (built at every step).
    Jh, gs : ndarray, shapes (2 n, n) and (3,)
        The last two Jacobians and (their times, the contraction of the last step),
        kept between steps and calls (valid once ``stats[2]`` = 1; pass ``stats[2]``
        = 0 initially, and after a restart).
    A, b, c, P, d : ndarray
        The tableau, the predictor and the weights A^-T b (:mod:`~spatial_pendulum.
        integrate._gauss_tableau`), shapes (s, s), (s,), (s,), (s, s), (s,).
    t_out, y_out, k, rtol, atol, max_iter, info, stats, g_prev, flags, ev_t, ev_y, ev_i,
    tstate, C, dstate
        As for the midpoint kernel.

    Returns
    -------
    int
        The next output index.
    """
    n = x.size
    s = A.shape[0]
    sn = s * n
    n_map = y_out.shape[1]
    if (Z.shape[0] != s or Z.shape[1] != n or comp.size != n or W.shape[0] != sn
            or W.shape[1] != sn or piv.size != sn or A.shape[1] != s or b.size != s
            or c.size != s or P.shape[0] != s or P.shape[1] != s or d.size != s
            or Jh.shape[0] != 2 * n or Jh.shape[1] != n or gs.size < 3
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
    Y = np.empty(n)
    F = np.empty((s, n))
    r = np.empty(sn)
    dz = np.empty(sn)
    rprev = np.empty(sn)
    U = np.empty((_MAX_UPDATES, sn))
    V = np.empty((_MAX_UPDATES, sn))
    Zn = np.empty((s, n))
    Jm = np.empty((n, n))
    dJ = np.empty((n, n))
    dsum = 0.0
    for q in range(s):
        dsum += abs(d[q])
    x1 = np.empty(n)
    fa = np.empty(n)
    fb = np.empty(n)
    tmp = np.empty(n)
    row = np.empty(n_map)
    n_out = t_out.size
    room = y_out.shape[0]
    if dstate[2] != 0.0:  # samples of the last step that did not fit the window
        k = flush_pending(HERMITE, C, dstate, out_map, True, p, x, t_out, y_out, k, xb, row)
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
        if stats[2] == 0 or not gs[2] <= REFRESH_RATIO:
            _jacobian(jac, t, x, Z, p, h, b, Jh, gs, Y, stats)
        if not _newton_matrix(t, h, A, c, Jh, gs, Jm, dJ, W, piv, True):
            info[0] = SINGULAR if all_finite(W.ravel()) else NONFINITE
            tstate[0] = t
            return k
        rebuilt = False
        m_upd = 0  # Broyden updates of W^-1 in this step
        have_prev = False
        # what the test on the residual leaves in x_{n+1}, h |b^T (J r)| <= h |J| tol:
        # the bound of the last correction's error when it is taken unevaluated
        bound = 0.0
        for a in range(n):
            row_sum = 0.0
            for q in range(n):
                row_sum += abs(Jm[a, q])
            bound = max(bound, row_sum)
        bound = LAST_CORRECTION * min(1.0, h * bound)
        converged = False
        finite = True
        corrected = False  # the last correction taken without the field at its stages
        last = math.inf
        theta_max = 0.0
        it = 0
        it_try = 0  # iterations of this try
        retried = False
        while True:
            if it_try >= max_iter or not finite:
                if retried:
                    break
                # the last resort: again from the midpoint rule's guess, Z_i = c_i h F(x),
                # with a fresh Jacobian at the middle it predicts (costs only in steps
                # too large for the extrapolated guess and Jacobians)
                retried = True
                rhs(t, x, p, tmp)
                info[2] += 1
                start_stages(h, c, tmp, Z)
                _jacobian(jac, t, x, Z, p, h, b, Jh, gs, Y, stats)
                if not _newton_matrix(t, h, A, c, Jh, gs, Jm, dJ, W, piv, False):
                    info[0] = SINGULAR if all_finite(W.ravel()) else NONFINITE
                    stats[1] += it
                    tstate[0] = t
                    return k
                last = math.inf
                rebuilt = False
                it_try = 0
                m_upd = 0
                have_prev = False
            finite = True
            for q in range(s):
                for j in range(n):
                    Y[j] = x[j] + Z[q, j]
                if not all_finite(Y):
                    finite = False
                    break
                rhs(t + c[q] * h, Y, p, F[q])
                info[2] += 1
                if not all_finite(F[q]):
                    finite = False
                    break
            it += 1
            it_try += 1
            if not finite:
                continue
            worst = 0.0  # max |r| / scale over stages and components
            for q in range(s):
                for j in range(n):
                    acc = 0.0
                    for m in range(s):
                        acc += A[q, m] * F[m, j]
                    rr = Z[q, j] - h * acc
                    r[q * n + j] = rr
                    sc = atol + rtol * (abs(x[j]) + abs(Z[q, j]))
                    if sc > 0.0:
                        ratio = abs(rr) / sc
                    elif rr != 0.0:
                        ratio = math.inf
                    else:
                        ratio = 0.0
                    worst = max(worst, ratio)
            if worst > _THETA_FLOOR and last < math.inf:
                theta_max = max(theta_max, worst / last)
            if worst <= 1.0:
                converged = True
                break
            if worst > SLOW_RATIO * last and not rebuilt:
                # slow: a fresh Jacobian at the current iterate, the same for every
                # stage (the slope is what fails at steps too large for it; once a step)
                rebuilt = True
                m_upd = 0
                have_prev = False
                _jacobian(jac, t, x, Z, p, h, b, Jh, gs, Y, stats)
                if not _newton_matrix(t, h, A, c, Jh, gs, Jm, dJ, W, piv, False):
                    info[0] = SINGULAR if all_finite(W.ravel()) else NONFINITE
                    stats[1] += it
                    tstate[0] = t
                    return k
            elif worst <= STALL_FACTOR and worst > _STALL_RATIO * last:
                # the rounding floor: accepted only once the Jacobian is fresh at the
                # iterate (a slow iteration takes one first, above), as the former kernel
                converged = True
                break
            _apply(W, piv, U, V, m_upd, r, dz)  # dz = H r
            if m_upd < U.shape[0] and have_prev and worst > _THETA_FLOOR:
                # Broyden's update of the inverse (his second method) with the last
                # step dZ = Z_k - Z_k-1 and dr = r_k - r_k-1: H+ = H + (dZ - H dr)
                # dr^T / (dr^T dr), where dZ - H dr = -H r_k (no evaluation; the
                # secants follow the variation of the Jacobian that W lacks)
                den = 0.0
                dot = 0.0
                for q in range(sn):
                    dr = r[q] - rprev[q]
                    V[m_upd, q] = dr
                    den += dr * dr
                    dot += dr * r[q]
                if den > 0.0 and math.isfinite(den):
                    for q in range(sn):
                        U[m_upd, q] = -dz[q] / den
                    m_upd += 1
                    f = 1.0 - dot / den  # H+ r = H r + U (dr . r)
                    for q in range(sn):
                        dz[q] *= f
            for q in range(sn):
                rprev[q] = r[q]
            have_prev = True
            if last < math.inf and worst < last:
                # the error left after this correction, ~ theta / (1 - theta) |dz|, and
                # that of the step's end, at most sum |d_j| times it (Hairer & Wanner)
                theta = worst / last
                est = 0.0
                for q in range(s):
                    for j in range(n):
                        sc = atol + rtol * (abs(x[j]) + abs(Z[q, j]))
                        if sc > 0.0:
                            est = max(est, abs(dz[q * n + j]) / sc)
                        elif dz[q * n + j] != 0.0:
                            est = math.inf
                if theta / (1.0 - theta) * est * dsum <= bound:
                    corrected = True
                    converged = True
            last = worst
            for q in range(s):
                for j in range(n):
                    Z[q, j] -= dz[q * n + j]
            if corrected:
                break
        stats[1] += it
        gs[2] = theta_max if not retried else math.inf
        if not converged:
            info[0] = NONFINITE if not finite else NOT_CONVERGED
            tstate[0] = t
            return k
        # x_{n+1} = x_n + h sum_j b_j F_j, compensated
        for j in range(n):
            acc = 0.0
            for q in range(s):
                acc += b[q] * F[q, j]
            inc = h * acc - comp[j]
            if corrected:  # + sum_q d_q (r_q - dz_q): the last correction, linearised
                cor = 0.0
                for q in range(s):
                    cor += d[q] * (r[q * n + j] - dz[q * n + j])
                inc += cor
            tj = x[j] + inc
            comp[j] = (tj - x[j]) - inc
            x1[j] = tj
        # the next step's starting guess: the collocation polynomial extrapolated
        for q in range(s):
            for j in range(n):
                acc = 0.0
                for m in range(s):
                    acc += P[q, m] * Z[m, j]
                Zn[q, j] = acc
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
            rhs(t_stop, x, p, tmp)
            info[2] += 1
            start_stages(h, c, tmp, Z)
            info[1] += 1
            info[0] = TERMINATED
            tstate[0] = t_stop
            return k
        for j in range(n):
            x[j] = x1[j]
        for q in range(s):
            for j in range(n):
                Z[q, j] = Zn[q, j]
        info[1] += 1
    tstate[0] = t0 + i_stop * h
    return k
