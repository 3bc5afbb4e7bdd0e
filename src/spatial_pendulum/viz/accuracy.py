"""Figures of the work-precision study (:mod:`spatial_pendulum.analysis.accuracy`):
error against cost, and the energy error of the long runs.

Conventions (``fig=None``, Agg canvas, no pyplot): :mod:`~spatial_pendulum.viz.common`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from spatial_pendulum.analysis.accuracy import EnergyRun, Study, energy_envelope
from spatial_pendulum.viz.common import new_figure

#: Colour and marker of the external references of the study, which are not solvers
#: of :data:`~spatial_pendulum.integrate.SOLVERS` (each of those declares its own
#: :attr:`~spatial_pendulum.integrate.solvers.Solver.style`).
REFERENCE_STYLE = {"scipy-DOP853": ("C3", "^"), "scipy-Radau": ("C4", "v"),
                   "scipy-LSODA": ("C5", "<"), "heyoka": ("C6", "*")}
#: Colour and marker of an integrator that is neither.
OTHER_STYLE = ("k", ".")
_FLOOR = 1e-17  # errors shown at this level where they are exactly 0 (log scale)


def style(integrator: str) -> tuple[str, str]:
    """Colour and marker of ``integrator``: the ``style`` its solver declares, that of
    an external reference (:data:`REFERENCE_STYLE`), else :data:`OTHER_STYLE`."""
    from spatial_pendulum.integrate.solvers import SOLVERS

    if integrator in SOLVERS:
        return SOLVERS[integrator].style
    return REFERENCE_STYLE.get(integrator, OTHER_STYLE)


def plot_work_precision(study: Study, fig: Any = None) -> Any:
    """Error at t_end against wall time and against rhs evaluations (log-log), two
    panels in ``fig`` (default: a new 11 x 4.6 in figure).

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = new_figure((11.0, 4.6)) if fig is None else fig
    ax_t, ax_n = fig.subplots(1, 2, sharey=True)
    for name in dict.fromkeys(p.integrator for p in study.points):
        pts = sorted((p for p in study.points if p.integrator == name), key=lambda p: p.wall_time)
        color, marker = style(name)
        err = [max(p.error, _FLOOR) for p in pts]
        ax_t.loglog([p.wall_time for p in pts], err, marker=marker, color=color, label=name)
        with_n = [(p.nfev, max(p.error, _FLOOR)) for p in pts if p.nfev is not None]
        if with_n:
            with_n.sort()
            ax_n.loglog(*zip(*with_n, strict=True), marker=marker, color=color, label=name)
    ax_t.set_xlabel("wall time [s]")
    ax_n.set_xlabel("right-hand-side evaluations [-]")
    ax_t.set_ylabel("error at t_end vs exact [rad]")
    for ax in (ax_t, ax_n):
        ax.grid(True, which="both", alpha=0.3)
    ax_t.legend(fontsize=8)
    periods = study.t_end / study.orbit.period  # type: ignore[operator]
    fig.suptitle(f"work-precision, t_end = {study.t_end:g} s ({periods:.3g} periods); "
                 "heyoka: wall time only", fontsize=10)
    return fig


def plot_energy(runs: Sequence[EnergyRun], fig: Any = None) -> Any:
    """The per-period maximum of |E(t) - E(0)| against t / T (log scale), in
    ``fig`` (default: a new 8 x 4.6 in figure).

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = new_figure((8.0, 4.6)) if fig is None else fig
    ax = fig.subplots()
    for r in runs:
        color, _ = style(r.integrator)
        k, env = energy_envelope(r)
        ax.semilogy(k, np.maximum(env, _FLOOR), color=color, lw=1.2,
                    label=f"{r.integrator} ({r.setting}; {r.nfev:.3g} rhs evaluations, "
                    f"{r.wall_time:.2g} s)")
    ax.set_xlabel("t / T [periods]")
    ax.set_ylabel("max over each period of |E(t) - E(0)| [J]")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    return fig
