"""The divergence of two trajectories started ``d0`` apart: the separation on a log
scale against time and the predictability time (the paper's "minor variation of
initial conditions").

Both trajectories are integrated together, on the same steps
(:func:`~spatial_pendulum.chaos.tangent.pair_system`), and never rescaled: the
separation grows like ``d0 exp(lambda_1 t)`` in a chaotic region until it saturates
at the size of the accessible region (O(1) rad for the pendulum), and only
polynomially (like t) on the tori of an integrable system.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from spatial_pendulum.chaos.lyapunov import (
    after_transient,
    perturbed,
    positive,
    solver_or_default,
    solver_settings,
)
from spatial_pendulum.chaos.tangent import _check_system, pair_system
from spatial_pendulum.errors import RunFailed
from spatial_pendulum.integrate import Solver, SolverError, System, solve
from spatial_pendulum.integrate.budget import FLOAT, Cost, intervals

__all__ = ["Divergence", "divergence"]


@dataclass(frozen=True, eq=False)
class Divergence:
    """The result of :func:`divergence`.

    Attributes
    ----------
    t : ndarray, shape (m,)
        Sample times [s], from the start (after any transient).
    log10_separation : ndarray, shape (m,)
        log10 of the Euclidean distance of the two states (rad and rad/s mixed, as
        ChaosTools measures it) at those times; the first is log10(d0).
    d0 : float
        The initial separation.
    threshold : float
        The separation that ends predictability.
    predictability_time : float
        The first time [s] the separation reaches ``threshold``, interpolated
        linearly in log10 between the two samples around it (so accurate to a
        fraction of the sample spacing); NaN where it never does within ``t_total``.
    settings : mapping
        t_total, t_transient, output_dt, the solver's method and options.
    """

    t: np.ndarray
    log10_separation: np.ndarray
    d0: float
    threshold: float
    predictability_time: float
    settings: Mapping[str, Any] = field(default_factory=dict)


def _crossing(t: np.ndarray, s: np.ndarray, level: float) -> float:
    above = np.flatnonzero(s >= level)
    if above.size == 0:
        return math.nan
    i = int(above[0])
    if i == 0:
        return float(t[0])
    s0, s1 = float(s[i - 1]), float(s[i])
    return float(t[i - 1] + (t[i] - t[i - 1]) * (level - s0) / (s1 - s0))


def divergence(system: System, y0: Any, *, t_total: float, d0: float = 1e-9,
               threshold: float = 1e-2, output_dt: float | None = None,
               t_transient: float = 0.0, solver: Solver | None = None,
               direction: Any = None) -> Divergence:
    """The separation of the trajectory from ``y0`` and one started ``d0`` from it.

    Parameters
    ----------
    system : integrate.System
        Any system (no Jacobian needed; inputs allowed).
    y0 : array_like, shape (n,)
    t_total : float
        Duration [s].
    d0 : float
        Initial separation (Euclidean norm), default 1e-9, along ``direction``
        (default (1, ..., 1) / sqrt(n)).
    threshold : float
        Separation that defines the predictability time (default 1e-2: where the
        difference is still linear but visible on a plot; 1 for O(1) angles).
    output_dt : float, optional
        Sample spacing [s], default ``t_total / 1000``.
    t_transient : float
        Time [s] integrated first, default 0.
    solver : Solver, optional
        Default :data:`~spatial_pendulum.chaos.lyapunov.DEFAULT_SOLVER`.
    """
    system = _check_system(system, "pair")
    solver = solver_or_default(solver)
    t_total = positive("t_total", t_total)
    t_transient = positive("t_transient", t_transient, zero=True)
    d0 = positive("d0", d0)
    threshold = positive("threshold", threshold)
    dt_out = t_total / 1000 if output_dt is None else positive("output_dt", output_dt)
    if dt_out > t_total:
        raise SolverError(f"output_dt must be <= t_total = {t_total!r} s, got {dt_out!r}")
    if d0 >= threshold:
        raise SolverError(f"d0 must be < threshold = {threshold!r} (the separation that ends "
                          f"predictability), got {d0!r}")
    n = system.n
    m = intervals(t_total / dt_out)
    # per sample: the time, both states (the kernel's rows and their copy), the
    # difference, the separation and its log
    per = 1 + 4 * n + n + 2
    Cost("divergence", "output_dt (--output-dt)", f"{m + 1:.3g} samples ({t_total:.3g} s every "
         f"{dt_out:.3g} s) x {per} values of {FLOAT} bytes", nbytes=(m + 1) * per * FLOAT).check()
    assert isinstance(m, int)
    t0, y = after_transient(system, y0, t_transient, solver)
    grid = t0 + t_total * np.arange(m + 1) / m
    grid[-1] = t0 + t_total  # exactly t_end, whatever the rounding
    sol = solve(pair_system(system), solver, np.concatenate([y, perturbed(y, d0, direction)]),
                t0 + t_total, t0=t0, saveat=grid)
    if not sol.success:
        raise RunFailed(f"the two-trajectory integration failed: {sol.message}")
    sep = np.linalg.norm(sol.y[:, n:] - sol.y[:, :n], axis=1)
    with np.errstate(divide="ignore"):
        log_sep = np.log10(sep)
    t = np.asarray(sol.t) - t0
    t_pred = _crossing(t, log_sep, math.log10(threshold))
    for a in (t, log_sep):
        a.flags.writeable = False
    settings = MappingProxyType({"t_total": t_total, "t_transient": t_transient,
                                 "output_dt": t_total / m,
                                 "solver": MappingProxyType(solver_settings(solver))})
    return Divergence(t=t, log10_separation=log_sep, d0=d0, threshold=threshold,
                      predictability_time=t_pred, settings=settings)
