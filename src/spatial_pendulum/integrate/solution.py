"""The result of :func:`~spatial_pendulum.integrate.solve`."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import numpy as np

from spatial_pendulum.integrate.signatures import OK, TERMINATED


def succeeded(status: int | None) -> bool:
    """Return whether a run that ended with ``status`` succeeded.

    It reached its end (0) or a terminal event stopped it (1), as ``success`` of
    SciPy's ``solve_ivp`` (status >= 0). The one definition of
    :attr:`Solution.success`, ``Trajectory.success`` and ``Stream.success``; None
    (not run yet) is no success.
    """
    return status in (OK, TERMINATED)


@dataclass(frozen=True)
class Solution:
    """Samples, final state, counts and events of one run (arrays read-only).

    Attributes
    ----------
    t, y : ndarray, shapes (k,) and (k, n)
        The output times reached and the states there. On failure they stop at
        the last sample before it (never NaN-filled).
    status : int
        0 reached t_end; 1 a terminal event stopped the run; < 0 failure
        (:data:`~spatial_pendulum.integrate.signatures.MESSAGES`).
    message : str
    stats : Mapping
        nfev, nsteps, nrejected (and njev, newton_iterations for the implicit methods),
        apart from the solver's settings (:attr:`solver`).
    t_final, y_final
        The time and state reached.
    events : tuple of EventRecord
        Per event, in the order given, the times and states of its zeros.
    solver : Solver
    t_fail : float
        Where a failed run failed (NaN otherwise).
    """

    t: np.ndarray
    y: np.ndarray
    status: int
    message: str
    stats: Mapping[str, int]
    t_final: float
    y_final: np.ndarray
    events: tuple[Any, ...]
    solver: Any
    t_fail: float = math.nan

    def __post_init__(self) -> None:
        for name in ("t", "y", "y_final"):
            getattr(self, name).flags.writeable = False
        object.__setattr__(self, "stats", MappingProxyType(dict(self.stats)))

    @property
    def success(self) -> bool:
        """True when the run reached t_end or a terminal event (:func:`succeeded`)."""
        return succeeded(self.status)
