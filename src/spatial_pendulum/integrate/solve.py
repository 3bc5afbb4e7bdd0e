"""``solve``: integrate a system with a solver, in chunks, with events."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from spatial_pendulum.integrate.errors import SolverError
from spatial_pendulum.integrate.events import Event
from spatial_pendulum.integrate.integrator import Integrator
from spatial_pendulum.integrate.solution import Solution
from spatial_pendulum.integrate.solvers import Solver
from spatial_pendulum.integrate.system import System


def solve(system: System, solver: Solver, y0: Any, t_end: float, *, t0: float = 0.0,
          saveat: Any = None, events: Sequence[Event] = (), output_map: Any = None,
          progress: Callable[[float], Any] | bool | None = False) -> Solution:
    """Integrate ``system`` from ``y0`` at ``t0`` to ``t_end`` with ``solver``.

    Parameters
    ----------
    system : System
    solver : Solver
        Any registered solver (:data:`~spatial_pendulum.integrate.SOLVERS`).
    y0 : array_like, shape (system.n,)
    t_end, t0 : float
    saveat : array_like, optional
        Output times in [t0, t_end] (default: t0 and t_end), independent of the
        steps: filled from the dense output.
    events : sequence of Event
        Located on the dense output; a terminal one ends the run.
    output_map : compiled function, optional
        See :class:`Integrator`.
    progress : callable, optional
        Called with the time reached after every chunk of steps.

    Returns
    -------
    Solution

    Examples
    --------
    >>> import numba, numpy as np
    >>> from spatial_pendulum import integrate as I
    >>> @numba.njit(I.RHS_SIGNATURE)
    ... def decay(t, y, p, out):
    ...     out[0] = -p[0] * y[0]
    >>> sol = I.solve(I.System(decay, 1, [2.0]), I.DOP853(rtol=1e-12, atol=1e-12), [1.0], 1.0)
    >>> bool(abs(sol.y_final[0] - np.exp(-2.0)) < 1e-11)
    True
    """
    run = Integrator(system, solver, y0, t_end, t0=t0, saveat=saveat, events=events,
                     output_map=output_map)
    chunk = run.solver.chunk
    if progress is True:
        raise SolverError("progress must be a function of the time reached, called after "
                          "every chunk of steps (the integration layer draws no bar), got True")
    report = progress if callable(progress) else None
    while not run.done:
        run.advance(max_steps=chunk)
        if report is not None:
            report(run.t)
    return run.solution()
