"""The integration layer's exceptions, and the base class of the package's own.

:class:`SpatialPendulumError` is defined here, at the lowest layer that raises
errors, so that :class:`SolverError` can be one without the integration layer
importing the package above it; :mod:`spatial_pendulum.errors` re-exports both.
"""

from __future__ import annotations


class SpatialPendulumError(Exception):
    """Base class of the package's own errors.

    The package re-exports it as :class:`spatial_pendulum.errors.SpatialPendulumError`.
    """


class SolverError(SpatialPendulumError, ValueError):
    """Invalid solver settings, system or initial state.

    The message names the parameter, what was expected and what came.

    The package re-exports it as :class:`spatial_pendulum.errors.SolverError`.
    """
