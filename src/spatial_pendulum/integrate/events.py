"""Events: functions of (t, y) whose zeros the solvers locate on their dense output."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from spatial_pendulum.integrate.errors import SolverError
from spatial_pendulum.integrate.signatures import EVENT_SIGNATURE
from spatial_pendulum.integrate.system import compiled


@dataclass(frozen=True)
class Event:
    """A zero of ``g(t, y, p) -> float`` to be located during a run.

    Parameters
    ----------
    g : compiled function
        Compiled with ``numba.njit`` for
        :data:`~spatial_pendulum.integrate.EVENT_SIGNATURE`; it sees the state in the
        coordinates the solution is saved in.
    direction : {0, 1, -1}
        1: only zeros where g goes from negative to non-negative; -1: from
        positive to non-positive; 0: both.
    terminal : bool
        Stop the run at the first zero (the solution ends there, status 1).
    name : str, optional

    Roots are located on the solver's interpolant of the step in which g changes
    sign (DOP853: its 7th-order dense output; Vern9: Verner's 9th-order interpolant;
    taylor: the step's Taylor polynomial; fixed-step methods: cubic Hermite) until the
    bracket is a few ulp of t wide. The time is then as accurate as the
    interpolant: to the tolerance for DOP853 (6.6e-13 at rtol 1e-13), O(h^4) for the
    fixed-step methods (1.3e-9 s for RK4 at dt = 0.01 s, 1.4e-6 s for the midpoint
    rule at dt = 1e-3 s on a unit oscillator). A zero at the initial time is not an
    event; a g that touches zero at a step end without changing sign counts as a
    zero (as in SciPy); two zeros inside one step (no sign change at its ends) are
    missed, as in SciPy's ``solve_ivp``: keep the steps short against the events'
    spacing. A terminal zero that falls exactly on a step end stops the run there.
    """

    g: Any
    direction: int = 0
    terminal: bool = False
    name: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "g", compiled("g", self.g, EVENT_SIGNATURE))
        if isinstance(self.direction, bool) or self.direction not in (-1, 0, 1):
            raise SolverError(f"direction must be -1, 0 or 1, got {self.direction!r}")
        object.__setattr__(self, "direction", int(self.direction))
        if not isinstance(self.terminal, bool | np.bool_):
            raise SolverError(f"terminal must be True or False, got {self.terminal!r}")
        object.__setattr__(self, "terminal", bool(self.terminal))


@dataclass(frozen=True)
class EventRecord:
    """The zeros of one event found in a run.

    Times ``t`` (k,) and states ``y`` (k, n), read-only.
    """

    event: Event
    t: np.ndarray
    y: np.ndarray

    def __post_init__(self) -> None:
        self.t.flags.writeable = False
        self.y.flags.writeable = False

    def __len__(self) -> int:
        return int(self.t.size)
