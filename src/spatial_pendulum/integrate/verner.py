"""Verner's 9(8) pair (Vern9) with error control and its 9th-order interpolant: a
compiled kernel.

:func:`vern9_chunk` has the arguments and the contract of
:func:`spatial_pendulum.integrate.dop853.dop853_chunk` (chunks, windows, events,
status), with a dense-output array of at least 10 rows. A step takes 16 evaluations
of the field: the 15 stages after f(t, y), and f(t + h, y_new), which is the next
step's first stage and Verner's first interpolation stage. The interpolant of
order 9 (:data:`~spatial_pendulum.integrate._common.VERN9_DENSE`) takes 9 more, only
in steps with output samples or events. Error control: the RMS norm of the
difference of the 9th- and 8th-order solutions scaled by
``atol + rtol * max(|y|, |y_new|)``; the next step h * min(10, max(0.2,
0.9 err^(-1/9))), never larger after a rejection.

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
    all_finite,
    any_fires,
    eval_events,
    flush_pending,
    interpolate,
    record_events,
    write_sample,
)
from spatial_pendulum.integrate.dop853 import MIN_STEP_REL, dop853_initial_step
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
_SAFETY, _MIN_FACTOR, _MAX_FACTOR = 0.9, 0.2, 10.0
_ERROR_EXPONENT = -1.0 / 9.0  # error estimator of order 8
VERN9_ORDER = 9
#: Rows of the dense-output array: Q1 .. Q9 and y0.
DENSE_ROWS = _T.INTERPOLANT_DEGREE + 1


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
        h = dop853_initial_step(rhs, t, y, f, p, t_end, rtol, atol)
        info[2] += 1
    K = np.empty((_NS_EXTENDED, n))
    y_new = np.empty(n)
    n_ev = g_prev.size
    g_new = np.empty(n_ev)
    g = np.empty(n_ev)
    xs = np.empty(n_ev)
    steps = 0
    h_next = h
    while steps < max_steps and t < t_end:
        if n_ev > 0 and info[4] + n_ev > ev_t.size:
            info[0] = BUFFER_FULL
            tstate[0] = t
            tstate[1] = k
            return h
        if k >= room and k < n_out:  # the output window is full: the driver takes it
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
                ytmp[j] = y[j] + hh * (0.03462 * K[0, j])
            rhs(t + 0.03462 * hh, ytmp, p, K[1])
            for j in range(n):
                ytmp[j] = y[j] + hh * (
                    -0.038933543885728734 * K[0, j]
                    + 0.13595789452450918 * K[1, j]
                )
            rhs(t + 0.09702435063878044 * hh, ytmp, p, K[2])
            for j in range(n):
                ytmp[j] = y[j] + hh * (0.03638413148954267 * K[0, j] + 0.109152394468628 * K[2, j])
            rhs(t + 0.14553652595817068 * hh, ytmp, p, K[3])
            for j in range(n):
                ytmp[j] = y[j] + hh * (
                    2.02576391439397 * K[0, j]
                    - 7.638023836496292 * K[2, j]
                    + 6.173259922102322 * K[3, j]
                )
            rhs(t + 0.561 * hh, ytmp, p, K[4])
            for j in range(n):
                ytmp[j] = y[j] + hh * (
                    0.05112275589406061 * K[0, j]
                    + 0.17708237945550215 * K[3, j]
                    + 0.0008027762409222502 * K[4, j]
                )
            rhs(t + 0.229007911590485 * hh, ytmp, p, K[5])
            for j in range(n):
                ytmp[j] = y[j] + hh * (
                    0.13160063579752163 * K[0, j]
                    - 0.29572762526696367 * K[3, j]
                    + 0.08781378035642952 * K[4, j]
                    + 0.6213052975225275 * K[5, j]
                )
            rhs(t + 0.544992088409515 * hh, ytmp, p, K[6])
            for j in range(n):
                ytmp[j] = y[j] + hh * (
                    0.07166666666666667 * K[0, j]
                    + 0.33055335789153195 * K[5, j]
                    + 0.24277997544180138 * K[6, j]
                )
            rhs(t + 0.645 * hh, ytmp, p, K[7])
            for j in range(n):
                ytmp[j] = y[j] + hh * (
                    0.071806640625 * K[0, j]
                    + 0.3294380283228177 * K[5, j]
                    + 0.11651900292718229 * K[6, j]
                    - 0.034013671875 * K[7, j]
                )
            rhs(t + 0.48375 * hh, ytmp, p, K[8])
            for j in range(n):
                ytmp[j] = y[j] + hh * (
                    0.04836757646340647 * K[0, j]
                    + 0.03928989925676164 * K[5, j]
                    + 0.10547409458903446 * K[6, j]
                    - 0.021438652846483126 * K[7, j]
                    - 0.10412291746271944 * K[8, j]
                )
            rhs(t + 0.06757 * hh, ytmp, p, K[9])
            for j in range(n):
                ytmp[j] = y[j] + hh * (
                    -0.026645614872014785 * K[0, j]
                    + 0.03333333333333333 * K[5, j]
                    - 0.1631072244872467 * K[6, j]
                    + 0.033960816841277615 * K[7, j]
                    + 0.1572319413814626 * K[8, j]
                    + 0.21522674780318796 * K[9, j]
                )
            rhs(t + 0.25 * hh, ytmp, p, K[10])
            for j in range(n):
                ytmp[j] = y[j] + hh * (
                    0.036890092487086225 * K[0, j]
                    - 0.1465181576725543 * K[5, j]
                    + 0.22425777681720244 * K[6, j]
                    + 0.022944057170660725 * K[7, j]
                    - 0.003585005290572876 * K[8, j]
                    + 0.08669223316444385 * K[9, j]
                    + 0.43838406519683376 * K[10, j]
                )
            rhs(t + 0.6590650618730999 * hh, ytmp, p, K[11])
            for j in range(n):
                ytmp[j] = y[j] + hh * (
                    -0.48660122151133406 * K[0, j]
                    - 6.304602650282853 * K[5, j]
                    - 0.2812456182894726 * K[6, j]
                    - 2.6790192362198493 * K[7, j]
                    + 0.5188156639241576 * K[8, j]
                    + 1.3653531876033418 * K[9, j]
                    + 5.8850910885039465 * K[10, j]
                    + 2.8028087862720628 * K[11, j]
                )
            rhs(t + 0.8206 * hh, ytmp, p, K[12])
            for j in range(n):
                ytmp[j] = y[j] + hh * (
                    0.41853674577534716 * K[0, j]
                    + 6.724547581906459 * K[5, j]
                    - 0.4254442801646118 * K[6, j]
                    + 3.3432791530012658 * K[7, j]
                    + 0.6170816631175378 * K[8, j]
                    - 0.9299661239399328 * K[9, j]
                    - 6.099948804751011 * K[10, j]
                    - 3.002206187889399 * K[11, j]
                    + 0.2553202529443446 * K[12, j]
                )
            rhs(t + 0.9012 * hh, ytmp, p, K[13])
            for j in range(n):
                ytmp[j] = y[j] + hh * (
                    -0.7793740861228846 * K[0, j]
                    - 13.937342538107776 * K[5, j]
                    + 1.2520488533793572 * K[6, j]
                    - 14.69150040801687 * K[7, j]
                    - 0.4947050585331417 * K[8, j]
                    + 2.2429749091462368 * K[9, j]
                    + 13.367893803828643 * K[10, j]
                    + 14.396650486650687 * K[11, j]
                    - 0.79758133317768 * K[12, j]
                    + 0.4409353709534278 * K[13, j]
                )
            rhs(t + 1.0 * hh, ytmp, p, K[14])
            for j in range(n):
                ytmp[j] = y[j] + hh * (
                    2.0580513374668863 * K[0, j]
                    + 22.357937727968032 * K[5, j]
                    + 0.9094981099755634 * K[6, j]
                    + 35.89110098240264 * K[7, j]
                    - 3.4425150276244536 * K[8, j]
                    - 4.8654813580363685 * K[9, j]
                    - 18.909803813543427 * K[10, j]
                    - 34.26354448030452 * K[11, j]
                    + 1.2647565216956427 * K[12, j]
                )
            rhs(t + 1.0 * hh, ytmp, p, K[15])
            for j in range(n):
                y_new[j] = y[j] + hh * (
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
                    factor = min(_MAX_FACTOR, _SAFETY * err ** _ERROR_EXPONENT)
                if rejected:
                    factor = min(1.0, factor)
                h_next = hh * factor
                accepted = True
            else:
                h = hh * max(_MIN_FACTOR, _SAFETY * err ** _ERROR_EXPONENT)
                rejected = True
                info[3] += 1
        fired = False
        if n_ev > 0:
            eval_events(evfn, evfn, False, t_new, y_new, p, ytmp, g_new)
            fired = any_fires(g_prev, g_new, flags)
        stop = NO_STOP
        # dense output for the samples inside (t, t_new) and for the events (a sample on
        # the step's end is y_new itself: no interpolant)
        if fired or (k < n_out and t_out[k] < t_new):
            # BEGIN GENERATED dense_stages (verner_codegen.py)
            for j in range(n):
                ytmp[j] = y[j] + hh * (
                    0.015499736681895594 * K[0, j]
                    + 0.3355153219059635 * K[7, j]
                    + 0.20036139441918607 * K[8, j]
                    + 0.12520606592835493 * K[9, j]
                    + 0.22986763931842066 * K[10, j]
                    - 0.20202506534761813 * K[11, j]
                    + 0.05917103230665457 * K[12, j]
                    - 0.026518347830476387 * K[13, j]
                    - 0.023840946021309713 * K[14, j]
                    + 0.027181715702085017 * K[16, j]
                )
            rhs(t + 0.7404185470631561 * hh, ytmp, p, K[17])
            for j in range(n):
                ytmp[j] = y[j] + hh * (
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
                    + 0.06941415157202692 * K[17, j]
                )
            rhs(t + 0.888 * hh, ytmp, p, K[18])
            for j in range(n):
                ytmp[j] = y[j] + hh * (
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
                    - 0.12127967356222542 * K[18, j]
                )
            rhs(t + 0.696 * hh, ytmp, p, K[19])
            for j in range(n):
                ytmp[j] = y[j] + hh * (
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
                    - 0.11507507129585039 * K[19, j]
                )
            rhs(t + 0.487 * hh, ytmp, p, K[20])
            for j in range(n):
                ytmp[j] = y[j] + hh * (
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
                    + 0.02764422831404798 * K[20, j]
                )
            rhs(t + 0.025 * hh, ytmp, p, K[21])
            for j in range(n):
                ytmp[j] = y[j] + hh * (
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
                    + 0.18385224633268188 * K[20, j]
                )
            rhs(t + 0.15 * hh, ytmp, p, K[22])
            for j in range(n):
                ytmp[j] = y[j] + hh * (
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
                    - 0.1251643326835242 * K[20, j]
                )
            rhs(t + 0.32 * hh, ytmp, p, K[23])
            for j in range(n):
                ytmp[j] = y[j] + hh * (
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
                    + 0.014471288197371868 * K[20, j]
                )
            rhs(t + 0.78 * hh, ytmp, p, K[24])
            for j in range(n):
                ytmp[j] = y[j] + hh * (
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
                    + 0.011118785048989178 * K[20, j]
                )
            rhs(t + 0.96 * hh, ytmp, p, K[25])
            # END GENERATED dense_stages
            info[2] += _NS_EXTENDED - _FSAL - 1
            for j in range(n):
                # BEGIN GENERATED dense_terms (verner_codegen.py)
                F[0, j] = hh * (1.0 * K[0, j])
                F[1, j] = hh * (
                    -28.330488700617398 * K[0, j]
                    + 2.649656243770091 * K[7, j]
                    - 1.5639451819287329 * K[8, j]
                    - 0.8627103334967224 * K[9, j]
                    - 1.5202953379012147 * K[10, j]
                    - 3.8469388441255234 * K[11, j]
                    - 0.39427130612001415 * K[12, j]
                    - 0.9233145622082102 * K[13, j]
                    - 0.20688628029300538 * K[14, j]
                    - 0.44724419067440996 * K[16, j]
                    - 0.1507876007899798 * K[17, j]
                    - 0.6413652207435296 * K[18, j]
                    + 1.8107293134448457 * K[19, j]
                    + 0.05176008760353718 * K[20, j]
                    + 31.321782556688 * K[21, j]
                    - 2.7196073341859246 * K[22, j]
                    + 3.1772148014329233 * K[23, j]
                    + 0.877284308346553 * K[24, j]
                    + 1.7194275817987157 * K[25, j]
                )
                F[2, j] = hh * (
                    257.6535452078578 * K[0, j]
                    - 96.30312807816006 * K[7, j]
                    + 56.8423973927286 * K[8, j]
                    + 31.355653751851733 * K[9, j]
                    + 55.25592121120227 * K[10, j]
                    + 139.81898409868404 * K[11, j]
                    + 14.329994760676497 * K[12, j]
                    + 33.55834582309799 * K[13, j]
                    + 7.519388975651663 * K[14, j]
                    + 16.44684676010504 * K[16, j]
                    + 5.527328824824632 * K[17, j]
                    + 23.510132486246846 * K[18, j]
                    - 66.37479657295337 * K[19, j]
                    - 1.8973378625803488 * K[20, j]
                    - 355.6570858339106 * K[21, j]
                    + 86.64045615858264 * K[22, j]
                    - 113.8098697715143 * K[23, j]
                    - 31.51810423988375 * K[24, j]
                    - 62.89867309250732 * K[25, j]
                )
                F[3, j] = hh * (
                    -1152.1544557434572 * K[0, j]
                    + 869.3095462492796 * K[7, j]
                    - 513.1052300304285 * K[8, j]
                    - 283.0413682227354 * K[9, j]
                    - 498.7844190970741 * K[10, j]
                    - 1262.1186876216004 * K[11, j]
                    - 129.35406659945582 * K[12, j]
                    - 302.9246397549736 * K[13, j]
                    - 67.87605708082904 * K[14, j]
                    - 154.40861059212955 * K[16, j]
                    - 51.33833743084619 * K[17, j]
                    - 218.36426832469724 * K[18, j]
                    + 616.4952025401107 * K[19, j]
                    + 17.622648207936294 * K[20, j]
                    + 1752.6852824895159 * K[21, j]
                    - 454.1926030939031 * K[22, j]
                    + 978.0935981825675 * K[23, j]
                    + 273.1229151353221 * K[24, j]
                    + 580.333550787398 * K[25, j]
                )
                F[4, j] = hh * (
                    2909.390878345409 * K[0, j]
                    - 3395.688567551074 * K[7, j]
                    + 2004.2867021103232 * K[8, j]
                    + 1105.613463426007 * K[9, j]
                    + 1948.346888525776 * K[10, j]
                    + 4930.075848057311 * K[11, j]
                    + 505.28160770025175 * K[12, j]
                    + 1183.2813069678675 * K[13, j]
                    + 265.136799698415 * K[14, j]
                    + 641.8986298540249 * K[16, j]
                    + 209.60220027032804 * K[17, j]
                    + 891.5292818535365 * K[18, j]
                    - 2517.0030307773227 * K[19, j]
                    - 71.94907400242467 * K[20, j]
                    - 4708.092293138363 * K[21, j]
                    + 1014.7492211005434 * K[22, j]
                    - 3575.1293776236703 * K[23, j]
                    - 993.2198643101782 * K[24, j]
                    - 2348.110620506761 * K[25, j]
                )
                F[5, j] = hh * (
                    -4355.005172868188 * K[0, j]
                    + 6796.933987158715 * K[7, j]
                    - 4011.8533059139295 * K[8, j]
                    - 2213.0362006784526 * K[9, j]
                    - 3899.8821364075516 * K[10, j]
                    - 9868.21948606954 * K[11, j]
                    - 1011.3900801394333 * K[12, j]
                    - 2368.4989867901113 * K[13, j]
                    - 530.7074807559026 * K[14, j]
                    - 1391.9392256879823 * K[16, j]
                    - 442.7692650421826 * K[17, j]
                    - 1883.290177206008 * K[18, j]
                    + 5316.984175781034 * K[19, j]
                    + 151.9871383765666 * K[20, j]
                    + 7370.900776193489 * K[21, j]
                    - 1133.583456714544 * K[22, j]
                    + 6764.3615198384505 * K[23, j]
                    + 1787.888078312664 * K[24, j]
                    + 4921.119298612906 * K[25, j]
                )
                F[6, j] = hh * (
                    3834.083497036262 * K[0, j]
                    - 7340.848417712072 * K[7, j]
                    + 4332.895839278586 * K[8, j]
                    + 2390.1310977541207 * K[9, j]
                    + 4211.964345158858 * K[10, j]
                    + 10657.908924348867 * K[11, j]
                    + 1092.3250517818917 * K[12, j]
                    + 2558.034559755808 * K[13, j]
                    + 573.176549564149 * K[14, j]
                    + 1643.890568302952 * K[16, j]
                    + 505.0579312588053 * K[17, j]
                    + 2148.2309544883997 * K[18, j]
                    - 6064.976140789574 * K[19, j]
                    - 173.36864987478606 * K[20, j]
                    - 6716.504964764566 * K[21, j]
                    + 610.4671827718666 * K[22, j]
                    - 6987.161043852012 * K[23, j]
                    - 1677.394835799641 * K[24, j]
                    - 5597.912448707917 * K[25, j]
                )
                F[7, j] = hh * (
                    -1835.419052683407 * K[0, j]
                    + 4082.8488969923656 * K[7, j]
                    - 2409.8793479371448 * K[8, j]
                    - 1329.3482661468738 * K[9, j]
                    - 2342.619408856117 * K[10, j]
                    - 5927.738759872814 * K[11, j]
                    - 607.531701930281 * K[12, j]
                    - 1422.7331755778803 * K[13, j]
                    - 318.7905688834869 * K[14, j]
                    - 1004.0652972233179 * K[16, j]
                    - 295.63364106156195 * K[17, j]
                    - 1257.4584015217124 * K[18, j]
                    + 3550.1095388883914 * K[19, j]
                    + 101.4806461521468 * K[20, j]
                    + 3303.940398161186 * K[21, j]
                    - 109.02334994495438 * K[22, j]
                    + 3751.9057627895713 * K[23, j]
                    + 781.3579535062688 * K[24, j]
                    + 3288.5977751496216 * K[25, j]
                )
                F[8, j] = hh * (
                    368.7958613829998 * K[0, j]
                    - 919.2934944890586 * K[7, j]
                    + 542.6079835318221 * K[8, j]
                    + 299.31580712657853 * K[9, j]
                    + 527.4637482204279 * K[10, j]
                    + 1334.688551172191 * K[11, j]
                    + 136.79172444804232 * K[12, j]
                    + 320.3423358787482 * K[13, j]
                    + 71.77882490212657 * K[14, j]
                    + 248.6243327770223 * K[16, j]
                    + 69.70457078142275 * K[17, j]
                    + 296.4838434449778 * K[18, j]
                    - 837.0456783831302 * K[19, j]
                    - 23.927131084462175 * K[20, j]
                    - 678.5938956640391 * K[21, j]
                    - 12.337842943405471 * K[22, j]
                    - 821.4378043648254 * K[23, j]
                    - 141.11342691289855 * K[24, j]
                    - 782.8483098245397 * K[25, j]
                )
                # END GENERATED dense_terms
                F[DENSE_ROWS - 1, j] = y[j]
            if fired:
                stop = record_events(evfn, evfn, False, VERN9_DENSE, F, hh, t, hh, p, g_prev,
                                     g_new, flags, xs, ytmp, ytmp, g, ev_t, ev_y, ev_i, info)
        if fired or (k < n_out and t_out[k] <= t_new):
            t_stop = t_new if stop >= 1.0 else t + stop * hh
            while k < n_out and k < room and t_out[k] <= t_stop:
                write_sample(VERN9_DENSE, F, hh, t, (t_out[k] - t) / hh, t_out[k] == t_new,
                             y_new, t_new, evfn, False, p, ytmp, ytmp, y_out, k)
                k += 1
            if k >= room and k < n_out and t_out[k] <= t_stop:  # the rest: next call
                dstate[0] = t
                dstate[1] = hh
                dstate[2] = 1.0
                dstate[3] = t_stop
                dstate[4] = t_new
        for j in range(n_ev):
            g_prev[j] = g_new[j]
        if stop <= 1.0:  # a terminal event: end on its root (a step end: exactly there)
            if stop < 1.0:
                interpolate(VERN9_DENSE, F, hh, stop, ytmp)
                t = t + stop * hh
                for j in range(n):
                    y[j] = ytmp[j]
                rhs(t, y, p, f)
                info[2] += 1
            else:
                t = t_new
                for j in range(n):
                    y[j] = y_new[j]
                    f[j] = K[_FSAL, j]
            info[1] += 1
            info[0] = TERMINATED
            tstate[0] = t
            tstate[1] = k
            return h_next
        for j in range(n):
            y[j] = y_new[j]
            f[j] = K[_FSAL, j]
        t = t_new
        h = h_next
        steps += 1
        info[1] += 1
    tstate[0] = t  # a spent step budget (t < t_end) is the driver's to report
    tstate[1] = k
    return h


@nb.njit(
    types.float64(RHS_TYPE, RHS_TYPE, _f8_1d, _f8_1d, _f8_1d, types.float64, types.float64,
                  types.float64, types.float64, types.float64, types.int64, _f8_1d, _f8_2d,
                  types.int64, _i8_1d, _f8_1d, _f8_1d, _i8_2d, _f8_1d, _f8_2d, _i8_1d, _f8_2d,
                  _f8_1d),
    cache=True,
)
def vern9_chunk(rhs, evfn, y, f, p, t, h, t_end, rtol, atol, max_steps, t_out, y_out, k, info,
                tstate, g_prev, flags, ev_t, ev_y, ev_i, dense, dstate):
    """At most ``max_steps`` accepted Vern9 steps from ``t`` towards ``t_end``.

    The arguments and results of
    :func:`spatial_pendulum.integrate.dop853.dop853_chunk`; ``dense`` has at least
    :data:`DENSE_ROWS` (10) rows. ``f`` holds f(t, y) and is updated with the state.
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
