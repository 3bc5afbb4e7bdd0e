"""Compiled pieces shared by the kernels: finiteness, dense output, events.

Interpolants (``kind``):

* :data:`HERMITE`: the cubic Hermite interpolant of a fixed-step method on
  [t, t + h], ``C`` rows (y0, f0, y1, f1); error O(h^4);
* :data:`DOP853_DENSE`: DOP853's 7th-order dense output, ``C`` rows F0 .. F6 and y0
  (Hairer, Norsett & Wanner, Sec. II.6; the form SciPy evaluates);
* :data:`VERN9_DENSE`: Verner's interpolant of order 9 of the Vern9 pair, ``C`` rows
  Q0 .. Q9 and y0, y(t + x h) = y0 + sum_k Q_k T_k(2x - 1) (Chebyshev polynomials,
  Clenshaw's recurrence: well conditioned where the monomial form is not).

Events. ``evfn(t, y, p, g)`` writes the m event functions at (t, y) (the compiled
vector of :class:`~spatial_pendulum.integrate.Event` objects). After every accepted
step the kernel evaluates them at the step's end; an event i *triggers* in (t, t1]
when g_i(t) != 0 and g_i changes sign or vanishes at t1, in its direction
(``flags[i, 0]``: +1 upward only, -1 downward only, 0 both). Its root is located on
the step's interpolant by the Illinois variant of regula falsi until the bracket is
at most a few ulp of t wide; the reported time is the bracket's end after the
crossing, the state the interpolant there. The events of a step are recorded in
time order up to the first terminal one (``flags[i, 1]`` = 1), where the run stops.

Output windows. A kernel writes samples while its output rows have room
(``y_out.shape[0]``, the window; ``t_out`` holds every remaining time). When the
window fills in the middle of a step, the step is still taken; its interpolant is
kept (``dstate``, the kernel's dense-output array) and its remaining samples are
written first on the next call (:func:`flush_pending`), after the driver has taken
the full window. The samples are those of an unwindowed run, bit for bit.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

HERMITE = 0
DOP853_DENSE = 1
VERN9_DENSE = 2
#: What :func:`record_events` returns when no terminal event fired in the step.
NO_STOP = 2.0
_EPS = float(np.finfo(np.float64).eps)
_MAX_ROOT_ITER = 200


@nb.njit(cache=True)
def all_finite(y):
    for v in y:
        if not math.isfinite(v):
            return False
    return True


@nb.njit(cache=True)
def check_times(grid, lo, hi):
    """0 if ``grid`` is finite and increases strictly within [lo, hi]; 1 if an entry
    is not finite; 2 otherwise (one compiled pass instead of several numpy calls)."""
    for i in range(grid.size):
        if not math.isfinite(grid[i]):
            return 1
    if grid.size == 0 or grid[0] < lo or grid[grid.size - 1] > hi:
        return 2
    for i in range(1, grid.size):
        if not grid[i] > grid[i - 1]:
            return 2
    return 0


@nb.njit(cache=True)
def interpolate(kind, C, h, x, out):
    """The interpolant of the step at the fraction ``x`` of it, into ``out``."""
    n = out.size
    if kind == HERMITE:
        h00 = (1.0 + 2.0 * x) * (1.0 - x) ** 2
        h10 = x * (1.0 - x) ** 2
        h01 = x * x * (3.0 - 2.0 * x)
        h11 = x * x * (x - 1.0)
        for j in range(n):
            out[j] = h00 * C[0, j] + h10 * h * C[1, j] + h01 * C[2, j] + h11 * h * C[3, j]
    elif kind == VERN9_DENSE:
        s2 = 2.0 * (2.0 * x - 1.0)
        for j in range(n):
            b1 = 0.0
            b2 = 0.0
            for i in range(9, 0, -1):
                b1, b2 = s2 * b1 - b2 + C[i, j], b1
            out[j] = (0.5 * s2 * b1 - b2 + C[0, j]) + C[10, j]
    else:
        for j in range(n):
            v = 0.0
            for i in range(7):
                v += C[6 - i, j]
                if i % 2 == 0:
                    v *= x
                else:
                    v *= 1.0 - x
            out[j] = v + C[7, j]


@nb.njit(cache=True)
def write_sample(kind, C, h, t, x, exact_end, y_end, t_end, out_map, mapped, p, xb, row,
                 y_out, k):
    """Sample ``k`` at the fraction ``x`` of the step from ``t``: the step's end
    state ``y_end`` where ``exact_end``, else the interpolant; through ``out_map``
    where ``mapped``. The one formula of every kernel's samples."""
    if exact_end:
        if mapped:
            out_map(t_end, y_end, p, row)
            for j in range(row.size):
                y_out[k, j] = row[j]
        else:
            for j in range(y_end.size):
                y_out[k, j] = y_end[j]
        return
    interpolate(kind, C, h, x, xb)
    if mapped:
        out_map(t + x * h, xb, p, row)
        for j in range(row.size):
            y_out[k, j] = row[j]
    else:
        for j in range(xb.size):
            y_out[k, j] = xb[j]


@nb.njit(cache=True)
def flush_pending(kind, C, dstate, out_map, mapped, p, y_end, t_out, y_out, k, xb, row):
    """Write the samples of the last step that found the output window full
    (``dstate`` = (t, h, pending, t_limit, t_end), ``C`` its interpolant) while the
    window has room; clear ``pending`` once all are written. Returns the next
    output index."""
    t, h, t_limit, t_end = dstate[0], dstate[1], dstate[3], dstate[4]
    n_out = t_out.size
    room = y_out.shape[0]
    while k < n_out and k < room and t_out[k] <= t_limit:
        x = (t_out[k] - t) / h
        if kind == HERMITE:
            exact_end = x >= 1.0 - 1e-9
        else:
            exact_end = t_out[k] == t_end
        write_sample(kind, C, h, t, x, exact_end, y_end, t_end, out_map, mapped, p, xb, row,
                     y_out, k)
        k += 1
    if not (k < n_out and t_out[k] <= t_limit):
        dstate[2] = 0.0
    return k


@nb.njit(cache=True)
def eval_events(evfn, out_map, mapped, t, x, p, row, g):
    """g = evfn(t, y) at the state y = out_map(x) (``mapped``) or y = x."""
    if mapped:
        out_map(t, x, p, row)
        evfn(t, row, p, g)
    else:
        evfn(t, x, p, g)


@nb.njit(cache=True)
def _fires(g0, g1, direction):
    if g0 == 0.0 or math.isnan(g0) or math.isnan(g1):
        return False
    if g0 < 0.0:
        return g1 >= 0.0 and direction >= 0
    return g1 <= 0.0 and direction <= 0


@nb.njit(cache=True)
def any_fires(g_prev, g_new, flags):
    for i in range(g_prev.size):
        if _fires(g_prev[i], g_new[i], flags[i, 0]):
            return True
    return False


@nb.njit(cache=True)
def _root(i, evfn, out_map, mapped, kind, C, h, t, hh, p, ga, gb, xbuf, row, g):
    """Fraction x in (0, 1] of the step where g_i crosses zero (Illinois)."""
    if gb == 0.0:
        return 1.0
    a, b, fa, fb = 0.0, 1.0, ga, gb
    width = 4.0 * _EPS * max(abs(t), abs(t + hh), 1e-300) / abs(hh)
    side = 0
    for _ in range(_MAX_ROOT_ITER):
        if b - a <= width:
            break
        c = (a * fb - b * fa) / (fb - fa)
        if not (a < c < b):
            c = 0.5 * (a + b)
        interpolate(kind, C, h, c, xbuf)
        eval_events(evfn, out_map, mapped, t + c * hh, xbuf, p, row, g)
        fc = g[i]
        if fc == 0.0:
            return c
        if (fc > 0.0) == (fb > 0.0):
            b, fb = c, fc
            if side == -1:
                fa *= 0.5
            side = -1
        else:
            a, fa = c, fc
            if side == 1:
                fb *= 0.5
            side = 1
    return b


@nb.njit(cache=True)
def record_events(evfn, out_map, mapped, kind, C, h, t, hh, p, g_prev, g_new, flags, xs,
                  xbuf, row, g, ev_t, ev_y, ev_i, info):
    """Locate and record the events that fire in the step (t, t + hh]; return the
    fraction of the step in (0, 1] where a terminal event stops the run, or
    :data:`NO_STOP` (2.0). ``info[4]`` counts the recorded events (the caller
    guarantees room for m more)."""
    m = g_prev.size
    stop = NO_STOP
    for i in range(m):
        xs[i] = 3.0  # not fired
        if _fires(g_prev[i], g_new[i], flags[i, 0]):
            xs[i] = _root(i, evfn, out_map, mapped, kind, C, h, t, hh, p, g_prev[i],
                          g_new[i], xbuf, row, g)
            if flags[i, 1] != 0 and xs[i] < stop:
                stop = xs[i]
    while True:  # record in time order (ties by index), up to the stop
        best = -1
        for i in range(m):
            if xs[i] <= stop and (best < 0 or xs[i] < xs[best]):
                best = i
        if best < 0:
            break
        x = xs[best]
        c = int(info[4])
        ev_t[c] = t + x * hh
        ev_i[c] = best
        interpolate(kind, C, h, x, xbuf)
        if mapped:
            out_map(ev_t[c], xbuf, p, row)
            for j in range(row.size):
                ev_y[c, j] = row[j]
        else:
            for j in range(xbuf.size):
                ev_y[c, j] = xbuf[j]
        info[4] += 1
        xs[best] = 4.0  # recorded
    return stop
