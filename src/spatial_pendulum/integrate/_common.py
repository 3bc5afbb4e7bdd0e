"""Compiled pieces shared by the kernels: finiteness, dense output, events.

Interpolants (``kind``):

* :data:`HERMITE`: the cubic Hermite interpolant of a fixed-step method on
  [t, t + h], ``C`` rows (y0, f0, y1, f1); error O(h^4);
* :data:`DOP853_DENSE`: DOP853's 7th-order dense output, ``C`` rows F0 .. F6 and y0
  (Hairer, Norsett & Wanner, Sec. II.6; the form SciPy evaluates);
* :data:`VERN9_DENSE`: Verner's interpolant of order 9 of the Vern9 pair, ``C`` rows
  Q0 .. Q9 and y0, y(t + x h) = y0 + sum_k Q_k T_k(2x - 1) (Chebyshev polynomials,
  Clenshaw's recurrence: well conditioned where the monomial form is not);
* :data:`TAYLOR_POLY`: the Taylor method's polynomial of the step, ``C`` the (rows,
  order + 1) coefficient array (rows 0..n-1 the state's), y(t + tau) = sum_j
  C[i, j] tau^j (Horner), evaluated at the offset ``tau`` in time rather than at the
  fraction ``x``.

The after-step protocol (rules 6 and 7 of the kernel contract, docs/architecture.md),
the same for every kernel, each of which calls, around its own step:

1. :func:`before_step`: BUFFER_FULL when the event buffer could overflow in the
   step, or a full output window: the kernel returns without stepping;
2. after an accepted step to ``t_new`` with the end state ``y_end``, where there are
   events, :func:`step_events` (the event functions at the step's end; whether one
   fires);
3. where one fired or a sample falls in the step (up to :func:`end_limit`), the
   kernel builds its interpolant ``C`` (the only part that differs: Hermite slopes,
   DOP853's or Verner's extra stages; the Taylor polynomial is there already; where
   building it costs evaluations of the field, only where :func:`interpolant_needed`
   says it is read), then calls :func:`after_step` where an event fired (the events
   located and recorded, the samples up to a terminal one, the state where it stops
   the run) and :func:`write_samples` otherwise (the samples, and the interpolant
   kept when the window fills in the middle of the step). After a terminal event
   the kernel ends on that state (its own restart of slopes, predictor or
   compensation); otherwise it moves on to ``y_end``.

A step without an event or a sample costs the two tests. The routines (compiled
functions, given the kernel's arrays) are called only for the other steps, without
numba's reference counts (:data:`_BORROWING`); the helpers inlined into every step
take scalars (an inlined function given arrays costs their reference counts at
every step: 4x the time of an RK4 step of the pendulum, measured). The kind is a
global constant of each kernel, which numba types as a literal: every routine is
compiled once per kind, its branches on the kind folded. :func:`flush_pending`
writes, at the start of a call, the samples a full window left.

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
from typing import Any

import numba as nb
import numpy as np

from spatial_pendulum.integrate.signatures import BUFFER_FULL

HERMITE = 0
DOP853_DENSE = 1
VERN9_DENSE = 2
TAYLOR_POLY = 3
#: What :func:`record_events` returns when no terminal event fired in the step.
NO_STOP = 2.0
_EPS = float(np.finfo(np.float64).eps)
_MAX_ROOT_ITER = 200
#: The options of the routines of samples and events, which the kernels call with
#: their arrays: cached, and compiled without numba's reference counting (its
#: ``_nrt`` flag). They allocate nothing and only borrow the arrays of the kernel
#: that calls them, so that counting them is useless; with it, every array argument
#: costs two atomic operations a call. Measured on an RK4 step of the pendulum with
#: a sample every other step: 274 ns with the counts, 131 ns without, 91 ns with
#: the samples of a step without events in their own routine (fewer arguments to
#: pass: each array is seven to nine words), against 114 ns before (the sample loop
#: in each kernel, each sample a call with the counts). The pieces they call for
#: every sample or root (interpolate, write_sample, eval_events, any_fires) are
#: inlined into them: inlined into a routine without the counts, they cost none.
_BORROWING: dict[str, Any] = {"cache": True, "_nrt": False}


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


@nb.njit(inline="always")
def _taylor_horner(C, tau, out):
    """out_j = sum_i C[j, i] tau^i by Horner, four components at a time in scalars,
    so that their recurrences interleave (one component after the other, 200000
    samples of the pendulum at order 15 took 5.1 ms instead of 3.6 ms). The
    operations of each component are those of one recurrence, in its order."""
    n = out.size
    order = C.shape[1] - 1
    j = 0
    while j + 4 <= n:
        d0, d1, d2, d3 = C[j, order], C[j + 1, order], C[j + 2, order], C[j + 3, order]
        for i in range(order - 1, 0, -1):
            d0 = d0 * tau + C[j, i]
            d1 = d1 * tau + C[j + 1, i]
            d2 = d2 * tau + C[j + 2, i]
            d3 = d3 * tau + C[j + 3, i]
        out[j] = C[j, 0] + d0 * tau
        out[j + 1] = C[j + 1, 0] + d1 * tau
        out[j + 2] = C[j + 2, 0] + d2 * tau
        out[j + 3] = C[j + 3, 0] + d3 * tau
        j += 4
    while j < n:
        d = C[j, order]
        for i in range(order - 1, 0, -1):
            d = d * tau + C[j, i]
        out[j] = C[j, 0] + d * tau
        j += 1


@nb.njit(inline="always")
def interpolate(kind, C, h, x, tau, out):
    """The interpolant of the step at the fraction ``x`` of it, into ``out``; the
    Taylor polynomial at ``tau`` = the time from the step's start (the fraction's
    time, computed by the caller as its samples and events have it)."""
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
    elif kind == TAYLOR_POLY:
        _taylor_horner(C, tau, out)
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


@nb.njit(inline="always")
def write_sample(kind, C, h, t, x, tau, exact_end, y_end, t_end, out_map, mapped, p, xb, row,
                 y_out, k):
    """Sample ``k`` at the fraction ``x`` (time ``tau`` after ``t``) of the step from
    ``t``: the step's end state ``y_end`` where ``exact_end``, else the interpolant;
    through ``out_map`` where ``mapped``. The one formula of every kernel's samples."""
    if exact_end:
        if mapped:
            out_map(t_end, y_end, p, row)
            for j in range(row.size):
                y_out[k, j] = row[j]
        else:
            for j in range(y_end.size):
                y_out[k, j] = y_end[j]
        return
    interpolate(kind, C, h, x, tau, xb)
    if mapped:
        out_map(t + x * h, xb, p, row)
        for j in range(row.size):
            y_out[k, j] = row[j]
    else:
        for j in range(xb.size):
            y_out[k, j] = xb[j]


@nb.njit(inline="always")
def _exact_end(kind, x, ts, t_end):
    """Whether the sample at the time ``ts``, the fraction ``x`` of the step, is the
    step's end: within 1e-9 of a step for the fixed-step methods (their grid's
    rounding), exactly ``t_end`` for the others."""
    if kind == HERMITE:
        return x >= 1.0 - 1e-9
    return ts == t_end


@nb.njit(**_BORROWING)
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
        write_sample(kind, C, h, t, x, t_out[k] - t, _exact_end(kind, x, t_out[k], t_end),
                     y_end, t_end, out_map, mapped, p, xb, row, y_out, k)
        k += 1
    if not (k < n_out and t_out[k] <= t_limit):
        dstate[2] = 0.0
    return k


@nb.njit(inline="always")
def eval_events(evfn, out_map, mapped, t, x, p, row, g):
    """g = evfn(t, y) at the state y = out_map(x) (``mapped``) or y = x."""
    if mapped:
        out_map(t, x, p, row)
        evfn(t, row, p, g)
    else:
        evfn(t, x, p, g)


@nb.njit(inline="always")
def _fires(g0, g1, direction):
    if g0 == 0.0 or math.isnan(g0) or math.isnan(g1):
        return False
    if g0 < 0.0:
        return g1 >= 0.0 and direction >= 0
    return g1 <= 0.0 and direction <= 0


@nb.njit(inline="always")
def any_fires(g_prev, g_new, flags):
    for i in range(g_prev.size):
        if _fires(g_prev[i], g_new[i], flags[i, 0]):
            return True
    return False


@nb.njit(**_BORROWING)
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
        interpolate(kind, C, h, c, c * hh, xbuf)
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


@nb.njit(**_BORROWING)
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
        interpolate(kind, C, h, x, x * hh, xbuf)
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


#: What :func:`before_step` returns for a full output window (not a status).
WINDOW_FULL = 3


@nb.njit(inline="always")
def before_step(n_ev, recorded, capacity, k, room, n_out):
    """Whether the kernel must return before its next step: ``BUFFER_FULL`` (the
    status the kernel sets; the driver enlarges the buffer and calls again) where the
    step could overflow the event buffer (m events recorded of ``capacity``),
    :data:`WINDOW_FULL` where the output window is full and more samples are due
    (the driver takes it), 0 to step. Scalars only: an inlined helper given arrays
    costs their reference counts on every step (4x an RK4 step of the pendulum)."""
    if n_ev > 0 and recorded + n_ev > capacity:
        return BUFFER_FULL
    if k >= room and k < n_out:
        return WINDOW_FULL
    return 0


@nb.njit(**_BORROWING)
def step_events(evfn, out_map, mapped, t_new, y_end, p, row, g_prev, g_new, flags):
    """The event functions at the step's end into ``g_new``; whether one fires in
    the step (a sign change in its direction since ``g_prev``). Where none does,
    ``g_prev`` becomes ``g_new`` here; otherwise :func:`after_step` does it, once
    it has located the roots. Called for m > 0 only."""
    eval_events(evfn, out_map, mapped, t_new, y_end, p, row, g_new)
    if any_fires(g_prev, g_new, flags):
        return True
    for j in range(g_new.size):
        g_prev[j] = g_new[j]
    return False


@nb.njit(inline="always")
def end_limit(kind, t_new, hh):
    """The last sample time that a step to ``t_new`` writes (no terminal event): its
    end, within 1e-9 of a step for the fixed-step methods (their grid's rounding).
    A step with a sample up to it calls :func:`write_samples` (or :func:`after_step`
    where an event fired); the others cost this test only."""
    if kind == HERMITE:
        return t_new + 1e-9 * hh
    return t_new


@nb.njit(**_BORROWING)
def interpolant_needed(kind, t, hh, t_new, t_out, k, room):
    """Whether the samples of the step from ``t`` to ``t_new`` read its interpolant:
    one inside the step (not on its end, :func:`_exact_end`), or samples beyond the
    window's room, which wait in it for the next call (an event that fires reads it
    too: the caller's test). For the kernels whose interpolant costs evaluations of
    the field (the implicit methods' Hermite slopes, Vern9's extra stages); RK4's is
    four copies, and DOP853 builds its dense output for any sample in the step, its
    end included, as it always has (the same evaluations)."""
    n_out = t_out.size
    if k >= n_out:
        return False
    t_limit = end_limit(kind, t_new, hh)
    if not t_out[k] <= t_limit:
        return False
    if not _exact_end(kind, (t_out[k] - t) / hh, t_out[k], t_new):
        return True
    return room < n_out and t_out[room] <= t_limit


@nb.njit(**_BORROWING)
def write_samples(kind, C, t, hh, t_new, t_limit, y_end, out_map, mapped, p, xbuf, row, t_out,
                  y_out, k, dstate):
    """Rule 6 for the step from ``t`` to ``t_new``: its samples up to ``t_limit``
    (:func:`end_limit`, or a terminal root) while the window has room, from the
    interpolant ``C`` or exactly ``y_end`` on the step's end; the rest wait in ``C``
    and ``dstate`` for :func:`flush_pending`. Returns the next output index. The part
    of :func:`after_step` that a step without events calls alone: fewer arguments
    to pass (each array is seven to nine words)."""
    n_out = t_out.size
    room = y_out.shape[0]
    while k < n_out and k < room and t_out[k] <= t_limit:
        x = (t_out[k] - t) / hh
        write_sample(kind, C, hh, t, x, t_out[k] - t, _exact_end(kind, x, t_out[k], t_new),
                     y_end, t_new, out_map, mapped, p, xbuf, row, y_out, k)
        k += 1
    if k >= room and k < n_out and t_out[k] <= t_limit:  # the rest: next call
        dstate[0] = t
        dstate[1] = hh
        dstate[2] = 1.0
        dstate[3] = t_limit
        dstate[4] = t_new
    return k


@nb.njit(**_BORROWING)
def after_step(kind, C, t, hh, t_new, y_end, evfn, out_map, mapped, p, g_prev, g_new, flags,
               xs, g, xbuf, row, ev_t, ev_y, ev_i, info, t_out, y_out, k, dstate):
    """Rules 7 and 6 after an accepted step from ``t`` (of size ``hh``, the one the
    interpolant ``C`` of ``kind`` is scaled with) to ``t_new`` with the end state
    ``y_end``, in which an event fired (:func:`step_events`); the kernel has built
    ``C``. A step without one that fired calls :func:`write_samples` alone.

    The events that fire are located on ``C`` (Illinois, to a few ulp of t) and
    recorded in time order up to the first terminal one; ``g_prev`` becomes
    ``g_new``. The samples up to the step's end, or the terminal root, are written
    by :func:`write_samples`. ``xbuf``, ``row`` (n and the mapped size), ``xs``,
    ``g`` (m) are work space.

    Returns ``(k, stop, t_stop)``: the next output index, the fraction of the step
    where a terminal event stops the run (:data:`NO_STOP` = 2.0 for none) and its
    time (``t_new`` for none). Where ``stop`` <= 1, ``xbuf`` holds the state to stop
    on (``y_end`` itself where the root is the step's end), in the integrated
    coordinates; the kernel ends there with its own restart (slopes, predictor,
    compensation).
    """
    stop = record_events(evfn, out_map, mapped, kind, C, hh, t, hh, p, g_prev, g_new, flags,
                         xs, xbuf, row, g, ev_t, ev_y, ev_i, info)
    for j in range(g_new.size):
        g_prev[j] = g_new[j]
    t_stop = t_new if stop >= 1.0 else t + stop * hh
    k = write_samples(kind, C, t, hh, t_new, end_limit(kind, t_new, hh) if stop >= 1.0
                      else t_stop, y_end, out_map, mapped, p, xbuf, row, t_out, y_out, k,
                      dstate)
    if stop < 1.0:  # a terminal event inside the step: the interpolated state
        interpolate(kind, C, hh, stop, stop * hh, xbuf)
    elif stop == 1.0:  # on the step's end: that state exactly
        for j in range(y_end.size):
            xbuf[j] = y_end[j]
    return k, stop, t_stop
