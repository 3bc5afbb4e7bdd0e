"""Verner's 9(8) pair (Vern9) with error control and its 9th-order interpolant: a
compiled kernel.

:func:`vern9_chunk` has the arguments and the contract of
:func:`spatial_pendulum.integrate.dop853.dop853_chunk` (chunks, windows, events,
status), with a dense-output array of at least 10 rows. A step takes 16 evaluations
of the field: the 15 stages after f(t, y), and f(t + h, y_new), which is the next
step's first stage and Verner's first interpolation stage. The interpolant of
order 9 (:data:`~spatial_pendulum.integrate._common.VERN9_DENSE`) takes 9 more, only
in steps with output samples or events.

Error control: err is the RMS norm of the difference of the 9th- and 8th-order
solutions scaled by ``atol + rtol * max(|y|, |y_new|)``; a step is accepted when
err < 1. Step size: Gustafsson's predictive controller, in the form of Hairer's
RADAU5 (Hairer & Wanner, *Solving ODEs II*, Sec. IV.8, eq. (8.21)): after an accepted
step h_n with error err_n, following an accepted step h_{n-1} with error err_{n-1},

    h_{n+1} = h_n * min(10, max(0.2, min(q, q * (h_n / h_{n-1})
                                         * (max(0.01, err_{n-1}) / err_n)^(1/9)))),
    q = 0.85 err_n^(-1/9)

(q alone after the first accepted step of a run; no larger than h_n after a
rejection); a rejected step is retried with h * max(0.2, q). The prediction
extrapolates the growth of the error constant from one step to the next: on the
pendulum it grows about fourfold a step as it falls, and the elementary controller
(q alone, safety 0.9) rejected a third of the steps there (the seed's case at
tol 1e-10 over 10 s: 95 rejected for 245 accepted; with the prediction 29 for 264,
``benchmarks/precision.py``). h_{n-1} and max(0.01, err_{n-1}) are kept between calls
in rows ``_HACC`` and ``_EACC`` (column 0) of the dense-output array (0 before the
first step: no prediction). The state is summed with compensation (Kahan): the
rounding of y + h sum b K is carried to the next step in the last row of the
dense-output array, so that at rtol 1e-15 the error of a run does not stop at its
rounding (``docs/benchmarks.md``). A new state zeroes that last row; the controller's
memory may stay, since the prediction can only shorten a step.

J. H. Verner, "Numerically optimal Runge-Kutta pairs with interpolants", Numer.
Algorithms 53 (2010) 383-396.

The stage sums are written out from the tableau by
:mod:`spatial_pendulum.integrate.verner_codegen` (the ``GENERATED`` regions; do not
edit them by hand).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np
from numba import types

from spatial_pendulum.integrate import _verner_tableau as _T
from spatial_pendulum.integrate._common import (
    NO_STOP,
    VERN9_DENSE,
    after_step,
    all_finite,
    before_step,
    end_limit,
    flush_pending,
    interpolant_needed,
    step_events,
    write_samples,
)
from spatial_pendulum.integrate.dop853 import MIN_STEP_REL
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

_NS = _T.N_STAGES
_FSAL = _T.FSAL_STAGE
_NS_EXTENDED = _T.N_STAGES_EXTENDED
_SAFETY, _MIN_FACTOR, _MAX_FACTOR = 0.85, 0.2, 10.0
_ERROR_EXPONENT = -1.0 / 9.0  # error estimator of order 8
_ERROR_FLOOR = 1e-2  # err_{n-1} in the prediction is at least this (RADAU5's ERRACC)
VERN9_ORDER = 9
#: Rows of the dense-output array: the Chebyshev coefficients Q0 .. Q9 and y0; the
#: controller's memory of the last accepted step (its h, and its err floored at
#: 0.01, in column 0); the compensation of the summed state. Kept between calls;
#: zeros for a new run.
DENSE_ROWS = _T.INTERPOLANT_DEGREE + 5
_Y0 = _T.INTERPOLANT_DEGREE + 1
_HACC = _Y0 + 1
_EACC = _Y0 + 2
_COMP = DENSE_ROWS - 1
_WORK_ROWS = 5  # y, y_new, dy, comp_new, ytmp after the stages


@nb.njit(cache=True)
def _rms_scaled(v, y, rtol, atol):
    s = 0.0
    for j in range(v.size):
        sc = atol + abs(y[j]) * rtol
        s += (v[j] / sc) ** 2
    return math.sqrt(s / v.size)


@nb.njit(inline="always")
def _initial_step(rhs, t0, y0, f0, p, t_bound, rtol, atol):
    """Initial step size by Hairer, Norsett & Wanner (1993), Sec. II.4, as DOP853's
    (``dop853.dop853_initial_step``) with the exponent of an error of order 9; here as
    an inlined body, so that kernels compiled with ``rhs`` inlined can use it."""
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
        h1 = (0.01 / max(d1, d2)) ** (1.0 / VERN9_ORDER)
    return min(100.0 * h0, h1, interval)


@nb.njit(inline="always")
def _vern9_steps(n, rhs, evfn, y, f, p, t, h, t_end, rtol, atol, max_steps, t_out, y_out, k,
                 info, tstate, g_prev, flags, ev_t, ev_y, ev_i, F, dstate):
    n_out = t_out.size
    room = y_out.shape[0]
    ytmp = np.empty(n)
    if dstate[2] != 0.0:  # samples of the last step that did not fit the window
        k = flush_pending(VERN9_DENSE, F, dstate, evfn, False, p, y, t_out, y_out, k, ytmp,
                          ytmp)
        if dstate[2] != 0.0:
            tstate[0] = t
            tstate[1] = k
            return h
    if h <= 0.0 and t < t_end:
        h = _initial_step(rhs, t, y, f, p, t_end, rtol, atol)
        info[2] += 1
    # the stages and the step's vectors as rows of one allocation, which LLVM sees do
    # not overlap (separate allocations, or the argument y, might alias), so that it
    # schedules a stage sum's loads ahead of the stores before them; y is read from
    # its copy here and both are updated with the step (the same bits; about 3% less
    # time a step on the pendulum)
    W = np.empty((_NS_EXTENDED + _WORK_ROWS, n))
    K = W[:_NS_EXTENDED]
    y_state = y
    y = W[_NS_EXTENDED]
    y_new = W[_NS_EXTENDED + 1]
    dy = W[_NS_EXTENDED + 2]
    comp_new = W[_NS_EXTENDED + 3]
    ytmp = W[_NS_EXTENDED + 4]
    for j in range(n):
        y[j] = y_state[j]
    n_ev = g_prev.size
    g_new = np.empty(n_ev)
    g = np.empty(n_ev)
    xs = np.empty(n_ev)
    steps = 0
    h_next = h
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
            # BEGIN GENERATED stages (verner_codegen.py)
            for j in range(n):
                ytmp[j] = y[j] + hh * 0.03462 * K[0, j]
            rhs(t + 0.03462 * hh, ytmp, p, K[1])
            for j in range(n):
                ytmp[j] = (y[j] + hh * (
                    -0.038933543885728734 * K[0, j]
                )) + hh * 0.13595789452450918 * K[1, j]
            rhs(t + 0.09702435063878044 * hh, ytmp, p, K[2])
            for j in range(n):
                ytmp[j] = (y[j] + hh * (
                    0.03638413148954267 * K[0, j]
                )) + hh * 0.109152394468628 * K[2, j]
            rhs(t + 0.14553652595817068 * hh, ytmp, p, K[3])
            for j in range(n):
                ytmp[j] = (y[j] + hh * (
                    2.02576391439397 * K[0, j]
                    - 7.638023836496292 * K[2, j]
                )) + hh * 6.173259922102322 * K[3, j]
            rhs(t + 0.561 * hh, ytmp, p, K[4])
            for j in range(n):
                ytmp[j] = (y[j] + hh * (
                    0.05112275589406061 * K[0, j]
                    + 0.17708237945550215 * K[3, j]
                )) + hh * 0.0008027762409222502 * K[4, j]
            rhs(t + 0.229007911590485 * hh, ytmp, p, K[5])
            for j in range(n):
                ytmp[j] = (y[j] + hh * (
                    0.13160063579752163 * K[0, j]
                    - 0.29572762526696367 * K[3, j]
                    + 0.08781378035642952 * K[4, j]
                )) + hh * 0.6213052975225275 * K[5, j]
            rhs(t + 0.544992088409515 * hh, ytmp, p, K[6])
            for j in range(n):
                ytmp[j] = (y[j] + hh * (
                    0.07166666666666667 * K[0, j]
                    + 0.33055335789153195 * K[5, j]
                )) + hh * 0.24277997544180138 * K[6, j]
            rhs(t + 0.645 * hh, ytmp, p, K[7])
            for j in range(n):
                ytmp[j] = (y[j] + hh * (
                    0.071806640625 * K[0, j]
                    + 0.3294380283228177 * K[5, j]
                    + 0.11651900292718229 * K[6, j]
                )) - hh * 0.034013671875 * K[7, j]
            rhs(t + 0.48375 * hh, ytmp, p, K[8])
            for j in range(n):
                ytmp[j] = (y[j] + hh * (
                    0.04836757646340647 * K[0, j]
                    + 0.03928989925676164 * K[5, j]
                    + 0.10547409458903446 * K[6, j]
                    - 0.021438652846483126 * K[7, j]
                )) - hh * 0.10412291746271944 * K[8, j]
            rhs(t + 0.06757 * hh, ytmp, p, K[9])
            for j in range(n):
                ytmp[j] = (y[j] + hh * (
                    -0.026645614872014785 * K[0, j]
                    + 0.03333333333333333 * K[5, j]
                    - 0.1631072244872467 * K[6, j]
                    + 0.033960816841277615 * K[7, j]
                    + 0.1572319413814626 * K[8, j]
                )) + hh * 0.21522674780318796 * K[9, j]
            rhs(t + 0.25 * hh, ytmp, p, K[10])
            for j in range(n):
                ytmp[j] = (y[j] + hh * (
                    0.036890092487086225 * K[0, j]
                    - 0.1465181576725543 * K[5, j]
                    + 0.22425777681720244 * K[6, j]
                    + 0.022944057170660725 * K[7, j]
                    - 0.003585005290572876 * K[8, j]
                    + 0.08669223316444385 * K[9, j]
                )) + hh * 0.43838406519683376 * K[10, j]
            rhs(t + 0.6590650618730999 * hh, ytmp, p, K[11])
            for j in range(n):
                ytmp[j] = (y[j] + hh * (
                    -0.48660122151133406 * K[0, j]
                    - 6.304602650282853 * K[5, j]
                    - 0.2812456182894726 * K[6, j]
                    - 2.6790192362198493 * K[7, j]
                    + 0.5188156639241576 * K[8, j]
                    + 1.3653531876033418 * K[9, j]
                    + 5.8850910885039465 * K[10, j]
                )) + hh * 2.8028087862720628 * K[11, j]
            rhs(t + 0.8206 * hh, ytmp, p, K[12])
            for j in range(n):
                ytmp[j] = (y[j] + hh * (
                    0.41853674577534716 * K[0, j]
                    + 6.724547581906459 * K[5, j]
                    - 0.4254442801646118 * K[6, j]
                    + 3.3432791530012658 * K[7, j]
                    + 0.6170816631175378 * K[8, j]
                    - 0.9299661239399328 * K[9, j]
                    - 6.099948804751011 * K[10, j]
                    - 3.002206187889399 * K[11, j]
                )) + hh * 0.2553202529443446 * K[12, j]
            rhs(t + 0.9012 * hh, ytmp, p, K[13])
            for j in range(n):
                ytmp[j] = (y[j] + hh * (
                    -0.7793740861228846 * K[0, j]
                    - 13.937342538107776 * K[5, j]
                    + 1.2520488533793572 * K[6, j]
                    - 14.69150040801687 * K[7, j]
                    - 0.4947050585331417 * K[8, j]
                    + 2.2429749091462368 * K[9, j]
                    + 13.367893803828643 * K[10, j]
                    + 14.396650486650687 * K[11, j]
                    - 0.79758133317768 * K[12, j]
                )) + hh * 0.4409353709534278 * K[13, j]
            rhs(t + 1.0 * hh, ytmp, p, K[14])
            for j in range(n):
                ytmp[j] = (y[j] + hh * (
                    2.0580513374668863 * K[0, j]
                    + 22.357937727968032 * K[5, j]
                    + 0.9094981099755634 * K[6, j]
                    + 35.89110098240264 * K[7, j]
                    - 3.4425150276244536 * K[8, j]
                    - 4.8654813580363685 * K[9, j]
                    - 18.909803813543427 * K[10, j]
                    - 34.26354448030452 * K[11, j]
                )) + hh * 1.2647565216956427 * K[12, j]
            rhs(t + 1.0 * hh, ytmp, p, K[15])
            for j in range(n):
                dy[j] = hh * (
                    0.014611976858423152 * K[0, j]
                    - 0.3915211862331339 * K[7, j]
                    + 0.23109325002895065 * K[8, j]
                    + 0.12747667699928525 * K[9, j]
                    + 0.2246434176204158 * K[10, j]
                    + 0.5684352689748513 * K[11, j]
                    + 0.058258715572158275 * K[12, j]
                    + 0.13643174034822156 * K[13, j]
                    + 0.030570139830827976 * K[14, j]
                )
            # END GENERATED stages
            for j in range(n):  # compensated summation (Kahan) of the state
                inc = dy[j] + F[_COMP, j]
                y_new[j] = y[j] + inc
                comp_new[j] = inc - (y_new[j] - y[j])
            rhs(t + hh, y_new, p, K[_FSAL])
            info[2] += _NS
            if not (all_finite(y_new) and all_finite(K[_FSAL])):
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
            e9 = 0.0
            for j in range(n):
                # BEGIN GENERATED error_terms (verner_codegen.py)
                a9 = (
                    -0.005357988290444578 * K[0, j]
                    - 2.583020491182464 * K[7, j]
                    + 0.14252253154686625 * K[8, j]
                    + 0.013420653512688676 * K[9, j]
                    - 0.028672962914094935 * K[10, j]
                    + 2.624999655215792 * K[11, j]
                    - 0.2825509643291537 * K[12, j]
                    + 0.13643174034822156 * K[13, j]
                    + 0.030570139830827976 * K[14, j]
                    - 0.048342313738239585 * K[15, j]
                )
                # END GENERATED error_terms
                sc = atol + max(abs(y[j]), abs(y_new[j])) * rtol
                e9 += (a9 / sc) ** 2
            err = abs(hh) * math.sqrt(e9 / n)
            if not math.isfinite(err):
                err = 1e300  # reject and shrink to the smallest factor
            if err < 1.0:
                if err == 0.0:
                    factor = _MAX_FACTOR
                else:
                    factor = _SAFETY * err ** _ERROR_EXPONENT
                    if F[_HACC, 0] > 0.0:  # Gustafsson's prediction from the last step
                        factor = min(factor, factor * (hh / F[_HACC, 0])
                                     * (F[_EACC, 0] / err) ** -_ERROR_EXPONENT)
                    factor = min(_MAX_FACTOR, max(_MIN_FACTOR, factor))
                if rejected:
                    factor = min(1.0, factor)
                h_next = hh * factor
                F[_HACC, 0] = hh
                F[_EACC, 0] = max(_ERROR_FLOOR, err)
                accepted = True
            else:
                h = hh * max(_MIN_FACTOR, _SAFETY * err ** _ERROR_EXPONENT)
                rejected = True
                info[3] += 1
        fired = n_ev > 0 and step_events(evfn, evfn, False, t_new, y_new, p, ytmp, g_prev,
                                         g_new, flags)
        stop = NO_STOP
        t_stop = t_new
        due = fired or (k < n_out and t_out[k] <= end_limit(VERN9_DENSE, t_new, hh))
        # dense output for the samples inside (t, t_new) and for the events (a sample on
        # the step's end is y_new itself: no interpolant)
        if due and (fired or interpolant_needed(VERN9_DENSE, t, hh, t_new, t_out, k, room)):
            # BEGIN GENERATED dense_stages (verner_codegen.py)
            for j in range(n):
                ytmp[j] = (y[j] + hh * (
                    0.015499736681895594 * K[0, j]
                    + 0.3355153219059635 * K[7, j]
                    + 0.20036139441918607 * K[8, j]
                    + 0.12520606592835493 * K[9, j]
                    + 0.22986763931842066 * K[10, j]
                    - 0.20202506534761813 * K[11, j]
                    + 0.05917103230665457 * K[12, j]
                    - 0.026518347830476387 * K[13, j]
                    - 0.023840946021309713 * K[14, j]
                )) + hh * 0.027181715702085017 * K[16, j]
            rhs(t + 0.7404185470631561 * hh, ytmp, p, K[17])
            for j in range(n):
                ytmp[j] = (y[j] + hh * (
                    0.013024539431143383 * K[0, j]
                    - 0.7452850902413112 * K[7, j]
                    + 0.2643867896429301 * K[8, j]
                    + 0.1313961758372754 * K[9, j]
                    + 0.21672538151229273 * K[10, j]
                    + 0.8734117564076053 * K[11, j]
                    + 0.011859056439357767 * K[12, j]
                    + 0.05876002941689551 * K[13, j]
                    + 0.003266518630202088 * K[14, j]
                    - 0.00895930864841793 * K[16, j]
                )) + hh * 0.06941415157202692 * K[17, j]
            rhs(t + 0.888 * hh, ytmp, p, K[18])
            for j in range(n):
                ytmp[j] = (y[j] + hh * (
                    0.013970899969259426 * K[0, j]
                    - 0.46657653359576745 * K[7, j]
                    + 0.24163727872162571 * K[8, j]
                    + 0.12903633413456747 * K[9, j]
                    + 0.22167006717351054 * K[10, j]
                    + 0.6257275123364645 * K[11, j]
                    + 0.04355312415679284 * K[12, j]
                    + 0.10119624916672908 * K[13, j]
                    + 0.01808582254679721 * K[14, j]
                    - 0.020798755876891697 * K[16, j]
                    - 0.09022232517086219 * K[17, j]
                )) - hh * 0.12127967356222542 * K[18, j]
            rhs(t + 0.696 * hh, ytmp, p, K[19])
            for j in range(n):
                ytmp[j] = (y[j] + hh * (
                    0.016046388883181127 * K[0, j]
                    + 0.09517712399458336 * K[7, j]
                    + 0.13591872646553177 * K[8, j]
                    + 0.1237765280959854 * K[9, j]
                    + 0.2335656264102966 * K[10, j]
                    - 0.09051508172625873 * K[11, j]
                    - 0.02537574270006131 * K[12, j]
                    - 0.13596316968871622 * K[13, j]
                    - 0.04679214284145113 * K[14, j]
                    + 0.05177958859391748 * K[16, j]
                    + 0.09672595677476774 * K[17, j]
                    + 0.14773126903407427 * K[18, j]
                )) - hh * 0.11507507129585039 * K[19, j]
            rhs(t + 0.487 * hh, ytmp, p, K[20])
            for j in range(n):
                ytmp[j] = (y[j] + hh * (
                    0.018029186238936207 * K[0, j]
                    + 0.06983601042028874 * K[7, j]
                    - 0.025412476607916634 * K[8, j]
                    + 0.008487827035463275 * K[9, j]
                    - 0.002427525516089802 * K[10, j]
                    - 0.10478397528938199 * K[11, j]
                    - 0.014731477952480419 * K[12, j]
                    - 0.03916338390816177 * K[13, j]
                    - 0.010056573432939595 * K[14, j]
                    + 0.011025103922048344 * K[16, j]
                    + 0.005092830749095398 * K[17, j]
                    + 0.04759715599420645 * K[18, j]
                    + 0.03386307003288383 * K[19, j]
                )) + hh * 0.02764422831404798 * K[20, j]
            rhs(t + 0.025 * hh, ytmp, p, K[21])
            for j in range(n):
                ytmp[j] = (y[j] + hh * (
                    0.01677431640522778 * K[0, j]
                    + 0.6220437408820475 * K[7, j]
                    - 0.2060859809768842 * K[8, j]
                    + 0.11563949897660589 * K[9, j]
                    + 0.026641017933783588 * K[10, j]
                    - 0.937681079341877 * K[11, j]
                    - 0.13678064667021603 * K[12, j]
                    - 0.3678480995268297 * K[13, j]
                    - 0.09547871314402478 * K[14, j]
                    + 0.10134920184223697 * K[16, j]
                    - 0.08911323084568594 * K[17, j]
                    + 0.46641409889747604 * K[18, j]
                    + 0.450273629235458 * K[19, j]
                )) + hh * 0.18385224633268188 * K[20, j]
            rhs(t + 0.15 * hh, ytmp, p, K[22])
            for j in range(n):
                ytmp[j] = (y[j] + hh * (
                    0.010711497314914442 * K[0, j]
                    - 0.07094336118221108 * K[7, j]
                    + 0.10021649003400916 * K[8, j]
                    + 0.13834539804680251 * K[9, j]
                    + 0.17963306335781634 * K[10, j]
                    + 0.09048246545576182 * K[11, j]
                    - 0.005460662294523339 * K[12, j]
                    - 0.030004579051196197 * K[13, j]
                    - 0.011451920269627991 * K[14, j]
                    + 0.010033946861093851 * K[16, j]
                    - 0.09506485282809046 * K[17, j]
                    + 0.04853358804093592 * K[18, j]
                    + 0.08013325919783924 * K[19, j]
                )) - hh * 0.1251643326835242 * K[20, j]
            rhs(t + 0.32 * hh, ytmp, p, K[23])
            for j in range(n):
                ytmp[j] = (y[j] + hh * (
                    0.014101720888692213 * K[0, j]
                    - 0.3713379753704491 * K[7, j]
                    + 0.22312655481171803 * K[8, j]
                    + 0.12870053459181202 * K[9, j]
                    + 0.22246006596754947 * K[10, j]
                    + 0.5382853042550702 * K[11, j]
                    + 0.05417202616988763 * K[12, j]
                    + 0.1256968791308744 * K[13, j]
                    + 0.027844927890020542 * K[14, j]
                    - 0.0307740924620506 * K[16, j]
                    + 0.008569805293689777 * K[17, j]
                    - 0.15351746905870445 * K[18, j]
                    - 0.021799570305481963 * K[19, j]
                )) + hh * 0.014471288197371868 * K[20, j]
            rhs(t + 0.78 * hh, ytmp, p, K[24])
            for j in range(n):
                ytmp[j] = (y[j] + hh * (
                    0.014246004117356466 * K[0, j]
                    - 0.3767107393295407 * K[7, j]
                    + 0.22523997807304214 * K[8, j]
                    + 0.128360307629253 * K[9, j]
                    + 0.22302387052616926 * K[10, j]
                    + 0.5463127827750747 * K[11, j]
                    + 0.0552619079137578 * K[12, j]
                    + 0.12856135087499826 * K[13, j]
                    + 0.028572506812964065 * K[14, j]
                    - 0.02398761886357109 * K[16, j]
                    + 0.055562244589105095 * K[17, j]
                    - 0.017406756507628386 * K[18, j]
                    - 0.03815462365996979 * K[19, j]
                )) + hh * 0.011118785048989178 * K[20, j]
            rhs(t + 0.96 * hh, ytmp, p, K[25])
            # END GENERATED dense_stages
            info[2] += _NS_EXTENDED - _FSAL - 1
            for j in range(n):
                # BEGIN GENERATED dense_terms (verner_codegen.py)
                F[0, j] = hh * (
                    0.0012666822506182606 * K[0, j]
                    - 0.18082265152102403 * K[7, j]
                    + 0.10672958626040618 * K[8, j]
                    + 0.05887464472580091 * K[9, j]
                    + 0.1037507543632147 * K[10, j]
                    + 0.2625297842576889 * K[11, j]
                    + 0.0269065782245919 * K[12, j]
                    + 0.0630105085212513 * K[13, j]
                    + 0.014118709117026514 * K[14, j]
                    - 0.00019305993519590006 * K[16, j]
                    - 0.0005526614742487425 * K[17, j]
                    - 0.0023507095183620944 * K[18, j]
                    + 0.0066366221532211155 * K[19, j]
                    + 0.00018970927431929694 * K[20, j]
                    + 0.03869339303476203 * K[21, j]
                    + 0.04275709541859315 * K[22, j]
                    + 0.031010887069957093 * K[23, j]
                    - 0.03835703466987746 * K[24, j]
                    - 0.034198837552743167 * K[25, j]
                )
                F[1, j] = hh * (
                    0.010273244046577288 * K[0, j]
                    - 0.2374353604712811 * K[7, j]
                    + 0.14014492970613154 * K[8, j]
                    + 0.07730736373735697 * K[9, j]
                    + 0.13623347271032052 * K[10, j]
                    + 0.3447237026740787 * K[11, j]
                    + 0.03533060181379936 * K[12, j]
                    + 0.08273810099772011 * K[13, j]
                    + 0.018539053378501022 * K[14, j]
                    - 0.003351198701337723 * K[16, j]
                    - 0.0010841397736206556 * K[17, j]
                    - 0.004611317784633512 * K[18, j]
                    + 0.013018866655359847 * K[19, j]
                    + 0.00037214710866871945 * K[20, j]
                    - 0.0300210721085895 * K[21, j]
                    - 0.026580401948962752 * K[22, j]
                    + 0.0012409059307494402 * K[23, j]
                    - 0.02605910689176533 * K[24, j]
                    - 0.030779791079072947 * K[25, j]
                )
                F[2, j] = hh * (
                    0.008065227897497603 * K[0, j]
                    - 0.02297436512669814 * K[7, j]
                    + 0.013560494019649417 * K[8, j]
                    + 0.007480299471650636 * K[9, j]
                    + 0.01318201946968865 * K[10, j]
                    + 0.03335563918256207 * K[11, j]
                    + 0.003418606835161727 * K[12, j]
                    + 0.008005780345599225 * K[13, j]
                    + 0.0017938481470309328 * K[14, j]
                    - 0.00563458940159712 * K[16, j]
                    + 2.073856013715337e-05 * K[17, j]
                    + 8.821011230753808e-05 * K[18, j]
                    - 0.0002490385055684087 * K[19, j]
                    - 7.118819344870261e-06 * K[20, j]
                    - 0.028679084462319707 * K[21, j]
                    - 0.054252694287884956 * K[22, j]
                    - 0.054715014059710396 * K[23, j]
                    + 0.05109937063341564 * K[24, j]
                    + 0.026441669988423015 * K[25, j]
                )
                F[3, j] = hh * (
                    -0.006289100354803182 * K[0, j]
                    + 0.06231437493508491 * K[7, j]
                    - 0.03678072077227647 * K[8, j]
                    - 0.020289143283505704 * K[9, j]
                    - 0.03575416770412505 * K[10, j]
                    - 0.09047195840925104 * K[11, j]
                    - 0.009272436774949443 * K[12, j]
                    - 0.021714428031087085 * K[13, j]
                    - 0.004865532753320447 * K[14, j]
                    - 0.003025458395758532 * K[16, j]
                    + 0.0014867885817328598 * K[17, j]
                    + 0.00632395821623433 * K[18, j]
                    - 0.017854065279468777 * K[19, j]
                    - 0.0005103623032348529 * K[20, j]
                    + 0.02877932986853569 * K[21, j]
                    + 0.04986704294111156 * K[22, j]
                    + 0.006501066018016277 * K[23, j]
                    + 0.053382018237924635 * K[24, j]
                    + 0.03817279526314033 * K[25, j]
                )
                F[4, j] = hh * (
                    0.002953790445314609 * K[0, j]
                    + 0.007564764053281341 * K[7, j]
                    - 0.004465060824917929 * K[8, j]
                    - 0.002463036529578075 * K[9, j]
                    - 0.004340440594725021 * K[10, j]
                    - 0.010983003833661647 * K[11, j]
                    - 0.0011256439059933248 * K[12, j]
                    - 0.0026360614991043797 * K[13, j]
                    - 0.0005906599771035858 * K[14, j]
                    + 0.001765252060630775 * K[16, j]
                    + 0.0017322296372615598 * K[17, j]
                    + 0.007367925730366636 * K[18, j]
                    - 0.020801438350200693 * K[19, j]
                    - 0.0005946135975661728 * K[20, j]
                    - 0.013068975437416606 * K[21, j]
                    + 0.002811476226704212 * K[22, j]
                    + 0.03409289196855794 * K[23, j]
                    - 0.00646368945297626 * K[24, j]
                    + 0.009244293881126618 * K[25, j]
                )
                F[5, j] = hh * (
                    -0.001813342288198183 * K[0, j]
                    - 0.038015985241528175 * K[7, j]
                    + 0.022438728455645155 * K[8, j]
                    + 0.012377750277243511 * K[9, j]
                    + 0.021812461621882582 * K[10, j]
                    + 0.055194016456735114 * K[11, j]
                    + 0.005656813856460788 * K[12, j]
                    + 0.013247270415822675 * K[13, j]
                    + 0.0029683042080593733 * K[14, j]
                    + 0.0038572988953725906 * K[16, j]
                    + 0.0003993701391837652 * K[17, j]
                    + 0.0016986948272539328 * K[18, j]
                    - 0.004795826806355333 * K[19, j]
                    - 0.00013708974267174752 * K[20, j]
                    + 0.005173580360927712 * K[21, j]
                    - 0.0300764413659002 * K[22, j]
                    - 0.02167301934803668 * K[23, j]
                    - 0.03828729662311068 * K[24, j]
                    - 0.010025288098786196 * K[25, j]
                )
                F[6, j] = hh * (
                    0.00038642786446481457 * K[0, j]
                    + 0.002118748961772753 * K[7, j]
                    - 0.0012505800472314105 * K[8, j]
                    - 0.0006898504769079053 * K[9, j]
                    - 0.0012156762509626328 * K[10, j]
                    - 0.003076134008386281 * K[11, j]
                    - 0.00031527181024432205 * K[12, j]
                    - 0.0007383115355691604 * K[13, j]
                    - 0.00016543281514591311 * K[14, j]
                    + 0.0005606821799316999 * K[16, j]
                    - 0.00175075006588802 * K[17, j]
                    - 0.007446701165031312 * K[18, j]
                    + 0.021023840476342374 * K[19, j]
                    + 0.0006009710102654823 * K[20, j]
                    - 0.004582902338913956 * K[21, j]
                    + 0.013705596128619059 * K[22, j]
                    - 0.012080526549478986 * K[23, j]
                    - 0.010744818763925728 * K[24, j]
                    + 0.005660689206289443 * K[25, j]
                )
                F[7, j] = hh * (
                    0.002321497897652561 * K[0, j]
                    + 0.024390030420625958 * K[7, j]
                    - 0.014396082757195193 * K[8, j]
                    - 0.007941230613460356 * K[9, j]
                    - 0.013994286853975711 * K[10, j]
                    - 0.03541099176737225 * K[11, j]
                    - 0.0036292591436557207 * K[12, j]
                    - 0.008499091273826085 * K[13, j]
                    - 0.0019043838919937965 * K[14, j]
                    + 0.00062250507689897 * K[16, j]
                    - 0.0013338226184188846 * K[17, j]
                    - 0.005673327472637846 * K[18, j]
                    + 0.01601717715152696 * K[19, j]
                    + 0.0004578544602821786 * K[20, j]
                    + 0.001245422435644951 * K[21, j]
                    + 0.006883930645231241 * K[22, j]
                    + 0.02019812049165397 * K[23, j]
                    + 0.012040995284526592 * K[24, j]
                    + 0.008604942528492456 * K[25, j]
                )
                F[8, j] = hh * (
                    -0.005366140028683711 * K[0, j]
                    - 0.001647089483898875 * K[7, j]
                    + 0.0009721856065690621 * K[8, j]
                    + 0.0005362813086770506 * K[9, j]
                    + 0.0009450518229921955 * K[10, j]
                    + 0.0023913488892225655 * K[11, j]
                    + 0.00024508844256315444 * K[12, j]
                    + 0.0005739543419337961 * K[13, j]
                    + 0.00012860544360603925 * K[14, j]
                    + 0.003501715096230545 * K[16, j]
                    + 0.0005504433427380492 * K[17, j]
                    + 0.002341274840719233 * K[18, j]
                    - 0.006609985773794387 * K[19, j]
                    - 0.0001889478676737362 * K[20, j]
                    + 0.007637569203888233 * K[21, j]
                    - 0.005021473486031464 * K[22, j]
                    + 0.0016917615706743426 * K[23, j]
                    + 0.00446617225336381 * K[24, j]
                    - 0.007147815523095904 * K[25, j]
                )
                F[9, j] = hh * (
                    0.002813689127983092 * K[0, j]
                    - 0.007013652759468526 * K[7, j]
                    + 0.004139770382170274 * K[8, j]
                    + 0.002283598382008198 * K[9, j]
                    + 0.004024229036105559 * K[10, j]
                    + 0.0101828655332351 * K[11, j]
                    + 0.001043638034424151 * K[12, j]
                    + 0.002444018065481172 * K[13, j]
                    + 0.0005476289741678358 * K[14, j]
                    + 0.001896853124824694 * K[16, j]
                    + 0.0005318036711229152 * K[17, j]
                    + 0.002261992213783095 * K[18, j]
                    - 0.0063861517210627 * K[19, j]
                    - 0.0001825495230442976 * K[20, j]
                    - 0.005177260556518853 * K[21, j]
                    - 9.41302714798391e-05 * K[22, j]
                    - 0.006267073092383006 * K[23, j]
                    - 0.0010766100075752147 * K[24, j]
                    - 0.005972658613773649 * K[25, j]
                )
                # END GENERATED dense_terms
                F[_Y0, j] = y[j]
        if fired:  # the events, then the samples up to a terminal one
            k, stop, t_stop = after_step(VERN9_DENSE, F, t, hh, t_new, y_new, evfn, evfn, False,
                                         p, g_prev, g_new, flags, xs, g, ytmp, ytmp, ev_t,
                                         ev_y, ev_i, info, t_out, y_out, k, dstate)
        elif due:
            k = write_samples(VERN9_DENSE, F, t, hh, t_new, end_limit(VERN9_DENSE, t_new, hh),
                              y_new, evfn, False, p, ytmp, ytmp, t_out, y_out, k, dstate)
        if stop <= 1.0:  # a terminal event: end on its root (a step end: exactly there)
            t = t_stop
            if stop < 1.0:  # the interpolated state (ytmp): no compensation
                for j in range(n):
                    y[j] = ytmp[j]
                    y_state[j] = ytmp[j]
                    F[_COMP, j] = 0.0
                rhs(t, y, p, f)
                info[2] += 1
            else:  # the step's end: its state, slope and compensation
                for j in range(n):
                    y[j] = y_new[j]
                    y_state[j] = y_new[j]
                    f[j] = K[_FSAL, j]
                    F[_COMP, j] = comp_new[j]
            info[1] += 1
            info[0] = TERMINATED
            tstate[0] = t
            tstate[1] = k
            return h_next
        for j in range(n):
            y[j] = y_new[j]
            y_state[j] = y_new[j]
            f[j] = K[_FSAL, j]
            F[_COMP, j] = comp_new[j]
        t = t_new
        h = h_next
        steps += 1
        info[1] += 1
    tstate[0] = t  # a spent step budget (t < t_end) is the driver's to report
    tstate[1] = k
    return h


def vern9_chunk(rhs, evfn, y, f, p, t, h, t_end, rtol, atol, max_steps, t_out, y_out, k, info,
                tstate, g_prev, flags, ev_t, ev_y, ev_i, dense, dstate):
    """At most ``max_steps`` accepted Vern9 steps from ``t`` towards ``t_end``.

    The arguments and results of
    :func:`spatial_pendulum.integrate.dop853.dop853_chunk`; ``dense`` has at least
    :data:`DENSE_ROWS` (14) rows: the interpolant, the controller's memory and, last,
    the compensation of the state's summation (zeros for a new run). ``f`` holds
    f(t, y) and is updated with the state.
    """
    n = y.size
    if (f.size != n or y_out.shape[1] != n or ev_y.shape[1] != n or tstate.size < 2
            or dense.shape[0] < DENSE_ROWS or dense.shape[1] != n or dstate.size < 5
            or flags.shape[0] != g_prev.size or ev_i.size != ev_t.size
            or ev_y.shape[0] != ev_t.size):
        info[0] = BAD_SIZE
        return h
    if n == SPECIALISED_SIZE:
        return _vern9_steps(SPECIALISED_SIZE, rhs, evfn, y, f, p, t, h, t_end, rtol, atol,
                            max_steps, t_out, y_out, k, info, tstate, g_prev, flags, ev_t,
                            ev_y, ev_i, dense, dstate)
    return _vern9_steps(n, rhs, evfn, y, f, p, t, h, t_end, rtol, atol, max_steps, t_out,
                        y_out, k, info, tstate, g_prev, flags, ev_t, ev_y, ev_i, dense, dstate)


#: The same kernel as an ``inline="always"`` body, for entry points compiled per
#: right-hand side (``rhs`` a numba dispatcher, inlined: ``integrate.inlined``): the
#: same bits as :func:`vern9_chunk`.
vern9_chunk_inline = nb.njit(inline="always")(vern9_chunk)
#: The kernel of every system: ``rhs`` and ``evfn`` passed by address
#: (``numba.types.FunctionType``), compiled once and cached.
vern9_chunk = nb.njit(
    types.float64(RHS_TYPE, RHS_TYPE, _f8_1d, _f8_1d, _f8_1d, types.float64, types.float64,
                  types.float64, types.float64, types.float64, types.int64, _f8_1d, _f8_2d,
                  types.int64, _i8_1d, _f8_1d, _f8_1d, _i8_2d, _f8_1d, _f8_2d, _i8_1d, _f8_2d,
                  _f8_1d),
    cache=True,
)(vern9_chunk)
