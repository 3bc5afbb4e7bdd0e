"""Dormand-Prince 8(5,3) with error control and 7th-order dense output: a compiled kernel.

:func:`dop853_chunk` takes at most a given number of accepted steps towards a bound,
writes the output samples that fall inside them with the dense output and locates
events on it, so that a driver can call it in chunks without changing a bit of the
result. Error control as in Hairer's DOP853 and SciPy (Hairer, Norsett & Wanner,
"Solving Ordinary Differential Equations I", 2nd ed., Springer 1993, Sec. II.5, II.10).

The stage sums are written out from the tableau by
:mod:`spatial_pendulum.integrate.dop853_codegen` (the ``GENERATED`` regions; do not
edit them by hand).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np
from numba import types

from spatial_pendulum.integrate import _dop853_tableau as _T
from spatial_pendulum.integrate._common import (
    DOP853_DENSE,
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
    STEP_UNDERFLOW,
    TERMINATED,
)

_f8_1d = types.float64[::1]
_f8_2d = types.float64[:, ::1]
_i8_1d = types.int64[::1]
_i8_2d = types.int64[:, ::1]

# DOP853: the stage sums inside dop853_chunk are written from the tableau, with its
# coefficients as literals, by dop853_codegen.py (the BEGIN/END GENERATED regions)
_NS = _T.N_STAGES
_NS_EXTENDED = _T.N_STAGES_EXTENDED
_SAFETY, _MIN_FACTOR, _MAX_FACTOR = 0.9, 0.2, 10.0
#: Smallest DOP853 step relative to the end time: below it the run stops (status
#: STEP_UNDERFLOW, or NONFINITE if non-finite trials drove it there) instead of
#: creeping on with steps that no double-precision time grid can resolve. 1e-14 of
#: the interval is ~50 ulp of t_end.
MIN_STEP_REL = 1e-14
_ERROR_EXPONENT = -1.0 / 8.0  # error estimator of order 7
DOP853_ORDER = 8


# ------------------------------------------------------------------ DOP853
@nb.njit(cache=True)
def _rms_scaled(v, y, rtol, atol):
    s = 0.0
    for j in range(v.size):
        sc = atol + abs(y[j]) * rtol
        s += (v[j] / sc) ** 2
    return math.sqrt(s / v.size)


def dop853_initial_step(rhs, t0, y0, f0, p, t_bound, rtol, atol):
    """Initial step size by Hairer, Norsett & Wanner (1993), Sec. II.4 (as in SciPy)."""
    n = y0.size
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


_initial_step_inline = nb.njit(inline="always")(dop853_initial_step)
dop853_initial_step = nb.njit(
    types.float64(RHS_TYPE, types.float64, _f8_1d, _f8_1d, _f8_1d, types.float64,
                  types.float64, types.float64),
    cache=True,
)(dop853_initial_step)


@nb.njit(inline="always")
def _dop853_steps(n, rhs, evfn, y, f, p, t, h, t_end, rtol, atol, max_steps, t_out, y_out, k,
                  info, tstate, g_prev, flags, ev_t, ev_y, ev_i, F, dstate):
    n_out = t_out.size
    room = y_out.shape[0]
    ytmp = np.empty(n)
    if dstate[2] != 0.0:  # samples of the last step that did not fit the window
        k = flush_pending(DOP853_DENSE, F, dstate, evfn, False, p, y, t_out, y_out, k, ytmp,
                          ytmp)
        if dstate[2] != 0.0:
            tstate[0] = t
            tstate[1] = k
            return h
    if h <= 0.0 and t < t_end:
        h = _initial_step_inline(rhs, t, y, f, p, t_end, rtol, atol)
        info[2] += 1
    # the stages and the step's vectors as rows of one allocation, which LLVM sees do
    # not overlap (separate allocations, or the argument y, might alias), so that it
    # schedules a stage sum's loads ahead of the stores before them; y is read from
    # its copy here and both are updated with the step (the same bits; as in Vern9)
    W = np.empty((_NS_EXTENDED + 4, n))
    K = W[:_NS_EXTENDED]
    ytmp = W[_NS_EXTENDED]
    y_new = W[_NS_EXTENDED + 1]
    f_new = W[_NS_EXTENDED + 2]
    y_state = y
    y = W[_NS_EXTENDED + 3]
    for j in range(n):
        y[j] = y_state[j]
    # F (8, n), the dense output F0 .. F6 and y (_common.interpolate), is the caller's:
    # it outlives the call when the window fills in the middle of a step
    n_ev = g_prev.size
    g_new = np.empty(n_ev)
    g = np.empty(n_ev)
    xs = np.empty(n_ev)
    steps = 0
    while steps < max_steps and t < t_end:
        blocked = before_step(n_ev, info[4], ev_t.size, k, room, n_out)
        if blocked != 0:  # the event buffer or the output window is full
            if blocked == BUFFER_FULL:
                info[0] = BUFFER_FULL
            break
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
            # BEGIN GENERATED stages (dop853_codegen.py)
            for j in range(n):
                ytmp[j] = y[j] + hh * (0.05260015195876773 * K[0, j])
            rhs(t + 0.05260015195876773 * hh, ytmp, p, K[1])
            for j in range(n):
                ytmp[j] = y[j] + hh * (0.0197250569845379 * K[0, j] + 0.0591751709536137 * K[1, j])
            rhs(t + 0.0789002279381516 * hh, ytmp, p, K[2])
            for j in range(n):
                ytmp[j] = y[j] + hh * (
                    0.02958758547680685 * K[0, j]
                    + 0.08876275643042054 * K[2, j]
                )
            rhs(t + 0.1183503419072274 * hh, ytmp, p, K[3])
            for j in range(n):
                ytmp[j] = y[j] + hh * (
                    0.2413651341592667 * K[0, j]
                    - 0.8845494793282861 * K[2, j]
                    + 0.924834003261792 * K[3, j]
                )
            rhs(t + 0.2816496580927726 * hh, ytmp, p, K[4])
            for j in range(n):
                ytmp[j] = y[j] + hh * (
                    0.037037037037037035 * K[0, j]
                    + 0.17082860872947386 * K[3, j]
                    + 0.12546768756682242 * K[4, j]
                )
            rhs(t + 0.3333333333333333 * hh, ytmp, p, K[5])
            for j in range(n):
                ytmp[j] = y[j] + hh * (
                    0.037109375 * K[0, j]
                    + 0.17025221101954405 * K[3, j]
                    + 0.06021653898045596 * K[4, j]
                    - 0.017578125 * K[5, j]
                )
            rhs(t + 0.25 * hh, ytmp, p, K[6])
            for j in range(n):
                ytmp[j] = y[j] + hh * (
                    0.03709200011850479 * K[0, j]
                    + 0.17038392571223998 * K[3, j]
                    + 0.10726203044637328 * K[4, j]
                    - 0.015319437748624402 * K[5, j]
                    + 0.008273789163814023 * K[6, j]
                )
            rhs(t + 0.3076923076923077 * hh, ytmp, p, K[7])
            for j in range(n):
                ytmp[j] = y[j] + hh * (
                    0.6241109587160757 * K[0, j]
                    - 3.3608926294469414 * K[3, j]
                    - 0.868219346841726 * K[4, j]
                    + 27.59209969944671 * K[5, j]
                    + 20.154067550477894 * K[6, j]
                    - 43.48988418106996 * K[7, j]
                )
            rhs(t + 0.6512820512820513 * hh, ytmp, p, K[8])
            for j in range(n):
                ytmp[j] = y[j] + hh * (
                    0.47766253643826434 * K[0, j]
                    - 2.4881146199716677 * K[3, j]
                    - 0.590290826836843 * K[4, j]
                    + 21.230051448181193 * K[5, j]
                    + 15.279233632882423 * K[6, j]
                    - 33.28821096898486 * K[7, j]
                    - 0.020331201708508627 * K[8, j]
                )
            rhs(t + 0.6 * hh, ytmp, p, K[9])
            for j in range(n):
                ytmp[j] = y[j] + hh * (
                    -0.9371424300859873 * K[0, j]
                    + 5.186372428844064 * K[3, j]
                    + 1.0914373489967295 * K[4, j]
                    - 8.149787010746927 * K[5, j]
                    - 18.52006565999696 * K[6, j]
                    + 22.739487099350505 * K[7, j]
                    + 2.4936055526796523 * K[8, j]
                    - 3.0467644718982196 * K[9, j]
                )
            rhs(t + 0.8571428571428571 * hh, ytmp, p, K[10])
            for j in range(n):
                ytmp[j] = y[j] + hh * (
                    2.273310147516538 * K[0, j]
                    - 10.53449546673725 * K[3, j]
                    - 2.0008720582248625 * K[4, j]
                    - 17.9589318631188 * K[5, j]
                    + 27.94888452941996 * K[6, j]
                    - 2.8589982771350235 * K[7, j]
                    - 8.87285693353063 * K[8, j]
                    + 12.360567175794303 * K[9, j]
                    + 0.6433927460157636 * K[10, j]
                )
            rhs(t + 1.0 * hh, ytmp, p, K[11])
            for j in range(n):
                y_new[j] = y[j] + hh * (
                    0.054293734116568765 * K[0, j]
                    + 4.450312892752409 * K[5, j]
                    + 1.8915178993145003 * K[6, j]
                    - 5.801203960010585 * K[7, j]
                    + 0.3111643669578199 * K[8, j]
                    - 0.1521609496625161 * K[9, j]
                    + 0.20136540080403034 * K[10, j]
                    + 0.04471061572777259 * K[11, j]
                )
            # END GENERATED stages
            rhs(t + hh, y_new, p, f_new)
            info[2] += _NS
            for j in range(n):
                K[_NS, j] = f_new[j]
            if not (all_finite(y_new) and all_finite(f_new)):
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
                # BEGIN GENERATED error_terms (dop853_codegen.py)
                a5 = (
                    0.01312004499419488 * K[0, j]
                    - 1.2251564463762044 * K[5, j]
                    - 0.4957589496572502 * K[6, j]
                    + 1.6643771824549864 * K[7, j]
                    - 0.35032884874997366 * K[8, j]
                    + 0.3341791187130175 * K[9, j]
                    + 0.08192320648511571 * K[10, j]
                    - 0.022355307863886294 * K[11, j]
                )
                a3 = (
                    -0.18980075407240762 * K[0, j]
                    + 4.450312892752409 * K[5, j]
                    + 1.8915178993145003 * K[6, j]
                    - 5.801203960010585 * K[7, j]
                    - 0.4226823213237919 * K[8, j]
                    - 0.1521609496625161 * K[9, j]
                    + 0.20136540080403034 * K[10, j]
                    + 0.02265179219836082 * K[11, j]
                )
                # END GENERATED error_terms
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
        fired = n_ev > 0 and step_events(evfn, evfn, False, t_new, y_new, p, ytmp, g_prev,
                                         g_new, flags)
        stop = NO_STOP
        t_stop = t_new
        due = fired or (k < n_out and t_out[k] <= end_limit(DOP853_DENSE, t_new, hh))
        # dense output for the samples inside (t, t_new] and for the events
        if due:
            # BEGIN GENERATED dense_stages (dop853_codegen.py)
            for j in range(n):
                ytmp[j] = y[j] + hh * (
                    0.056167502283047954 * K[0, j]
                    + 0.25350021021662483 * K[6, j]
                    - 0.2462390374708025 * K[7, j]
                    - 0.12419142326381637 * K[8, j]
                    + 0.15329179827876568 * K[9, j]
                    + 0.00820105229563469 * K[10, j]
                    + 0.007567897660545699 * K[11, j]
                    - 0.008298 * K[12, j]
                )
            rhs(t + 0.1 * hh, ytmp, p, K[13])
            for j in range(n):
                ytmp[j] = y[j] + hh * (
                    0.03183464816350214 * K[0, j]
                    + 0.028300909672366776 * K[5, j]
                    + 0.053541988307438566 * K[6, j]
                    - 0.05492374857139099 * K[7, j]
                    - 0.00010834732869724932 * K[10, j]
                    + 0.0003825710908356584 * K[11, j]
                    - 0.00034046500868740456 * K[12, j]
                    + 0.1413124436746325 * K[13, j]
                )
            rhs(t + 0.2 * hh, ytmp, p, K[14])
            for j in range(n):
                ytmp[j] = y[j] + hh * (
                    -0.42889630158379194 * K[0, j]
                    - 4.697621415361164 * K[5, j]
                    + 7.683421196062599 * K[6, j]
                    + 4.06898981839711 * K[7, j]
                    + 0.3567271874552811 * K[8, j]
                    - 0.0013990241651590145 * K[12, j]
                    + 2.9475147891527724 * K[13, j]
                    - 9.15095847217987 * K[14, j]
                )
            rhs(t + 0.7777777777777778 * hh, ytmp, p, K[15])
            # END GENERATED dense_stages
            info[2] += 3
            for j in range(n):
                dy = y_new[j] - y[j]
                F[0, j] = dy
                F[1, j] = hh * f[j] - dy
                F[2, j] = 2.0 * dy - hh * (f_new[j] + f[j])
                # BEGIN GENERATED dense_terms (dop853_codegen.py)
                F[3, j] = hh * (
                    -8.428938276109013 * K[0, j]
                    + 0.5667149535193777 * K[5, j]
                    - 3.0689499459498917 * K[6, j]
                    + 2.38466765651207 * K[7, j]
                    + 2.117034582445028 * K[8, j]
                    - 0.871391583777973 * K[9, j]
                    + 2.2404374302607883 * K[10, j]
                    + 0.6315787787694688 * K[11, j]
                    - 0.08899033645133331 * K[12, j]
                    + 18.148505520854727 * K[13, j]
                    - 9.194632392478356 * K[14, j]
                    - 4.436036387594894 * K[15, j]
                )
                F[4, j] = hh * (
                    10.427508642579134 * K[0, j]
                    + 242.28349177525817 * K[5, j]
                    + 165.20045171727028 * K[6, j]
                    - 374.5467547226902 * K[7, j]
                    - 22.113666853125306 * K[8, j]
                    + 7.733432668472264 * K[9, j]
                    - 30.674084731089398 * K[10, j]
                    - 9.332130526430229 * K[11, j]
                    + 15.697238121770845 * K[12, j]
                    - 31.139403219565178 * K[13, j]
                    - 9.35292435884448 * K[14, j]
                    + 35.81684148639408 * K[15, j]
                )
                F[5, j] = hh * (
                    19.985053242002433 * K[0, j]
                    - 387.0373087493518 * K[5, j]
                    - 189.17813819516758 * K[6, j]
                    + 527.8081592054236 * K[7, j]
                    - 11.57390253995963 * K[8, j]
                    + 6.8812326946963 * K[9, j]
                    - 1.0006050966910838 * K[10, j]
                    + 0.7777137798053443 * K[11, j]
                    - 2.778205752353508 * K[12, j]
                    - 60.19669523126412 * K[13, j]
                    + 84.32040550667716 * K[14, j]
                    + 11.99229113618279 * K[15, j]
                )
                F[6, j] = hh * (
                    -25.69393346270375 * K[0, j]
                    - 154.18974869023643 * K[5, j]
                    - 231.5293791760455 * K[6, j]
                    + 357.6391179106141 * K[7, j]
                    + 93.40532418362432 * K[8, j]
                    - 37.45832313645163 * K[9, j]
                    + 104.0996495089623 * K[10, j]
                    + 29.8402934266605 * K[11, j]
                    - 43.53345659001114 * K[12, j]
                    + 96.32455395918828 * K[13, j]
                    - 39.17726167561544 * K[14, j]
                    - 149.72683625798564 * K[15, j]
                )
                # END GENERATED dense_terms
                F[7, j] = y[j]
        if fired:  # the events, then the samples up to a terminal one
            k, stop, t_stop = after_step(DOP853_DENSE, F, t, hh, t_new, y_new, evfn, evfn, False,
                                         p, g_prev, g_new, flags, xs, g, ytmp, ytmp, ev_t,
                                         ev_y, ev_i, info, t_out, y_out, k, dstate)
        elif due:
            k = write_samples(DOP853_DENSE, F, t, hh, t_new, end_limit(DOP853_DENSE, t_new, hh),
                              y_new, evfn, False, p, ytmp, ytmp, t_out, y_out, k, dstate)
        if stop <= 1.0:  # a terminal event: end on its root (ytmp; a step end: exactly y_new)
            t = t_stop
            for j in range(n):
                y[j] = ytmp[j]
                y_state[j] = ytmp[j]
            rhs(t, y, p, f)
            info[2] += 1
            info[1] += 1
            info[0] = TERMINATED
            tstate[0] = t
            tstate[1] = k
            return h_next
        for j in range(n):
            y[j] = y_new[j]
            y_state[j] = y_new[j]
            f[j] = f_new[j]
        t = t_new
        h = h_next
        steps += 1
        info[1] += 1
    tstate[0] = t  # a spent step budget (t < t_end) is the driver's to report
    tstate[1] = k
    return h


def dop853_chunk(rhs, evfn, y, f, p, t, h, t_end, rtol, atol, max_steps, t_out, y_out, k, info,
                 tstate, g_prev, flags, ev_t, ev_y, ev_i, dense, dstate):
    """At most ``max_steps`` accepted DOP853 steps from ``t`` towards ``t_end``.

    ``y`` and ``f`` are updated in place; the step size to try next is returned,
    the time reached is written to ``tstate[0]`` and the next output index to
    ``tstate[1]``. ``h <= 0`` asks for the initial step of
    :func:`dop853_initial_step` (one more rhs evaluation), so that a driver's first
    call does both in one call from Python. The error norm combines the 5th- and
    3rd-order estimates, scaled by ``atol + rtol*max(|y|, |y_new|)``. Output samples
    and event roots are evaluated with the 7th-order dense output. The event
    and window arguments are those of :func:`spatial_pendulum.integrate.rk4.rk4_chunk`
    (``dense`` of shape (8, n)). Checks that every array matches the state size
    ``y.size``.
    """
    n = y.size
    if (f.size != n or y_out.shape[1] != n or ev_y.shape[1] != n or tstate.size < 2
            or dense.shape[0] < 8 or dense.shape[1] != n or dstate.size < 5
            or flags.shape[0] != g_prev.size or ev_i.size != ev_t.size
            or ev_y.shape[0] != ev_t.size):
        info[0] = BAD_SIZE
        return h
    if n == SPECIALISED_SIZE:
        return _dop853_steps(SPECIALISED_SIZE, rhs, evfn, y, f, p, t, h, t_end, rtol, atol,
                             max_steps, t_out, y_out, k, info, tstate, g_prev, flags, ev_t,
                             ev_y, ev_i, dense, dstate)
    return _dop853_steps(n, rhs, evfn, y, f, p, t, h, t_end, rtol, atol, max_steps, t_out,
                         y_out, k, info, tstate, g_prev, flags, ev_t, ev_y, ev_i, dense, dstate)


#: The same kernel as an ``inline="always"`` body, for entry points compiled per
#: right-hand side (``rhs`` a numba dispatcher, inlined): the same bits as
#: :func:`dop853_chunk`. See ``spatial_pendulum.model.kernels``.
dop853_chunk_inline = nb.njit(inline="always")(dop853_chunk)
#: The kernel of every system: ``rhs`` and ``evfn`` passed by address
#: (``numba.types.FunctionType``), compiled once and cached.
dop853_chunk = nb.njit(
    types.float64(RHS_TYPE, RHS_TYPE, _f8_1d, _f8_1d, _f8_1d, types.float64, types.float64,
                  types.float64, types.float64, types.float64, types.int64, _f8_1d, _f8_2d,
                  types.int64, _i8_1d, _f8_1d, _f8_1d, _i8_2d, _f8_1d, _f8_2d, _i8_1d, _f8_2d,
                  _f8_1d),
    cache=True,
)(dop853_chunk)
