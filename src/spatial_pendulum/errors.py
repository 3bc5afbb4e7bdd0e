"""Exceptions raised on bad input.

Every message names the parameter, what was expected and what came in.
"""

from __future__ import annotations

from collections.abc import Sequence

from spatial_pendulum.integrate.errors import SolverError as _IntegrateSolverError
from spatial_pendulum.integrate.errors import SpatialPendulumError as _Base

#: Base class of the package's own errors, defined in the integration layer (the
#: lowest that raises any) so that :data:`SolverError` is one too.
SpatialPendulumError = _Base


class ParameterError(SpatialPendulumError, ValueError):
    """Invalid physical parameters. ``problems`` lists every problem found."""

    def __init__(self, problems: Sequence[str] | str):
        if isinstance(problems, str):
            problems = [problems]
        self.problems = tuple(problems)
        super().__init__("; ".join(self.problems))


class ConfigError(SpatialPendulumError, ValueError):
    """An invalid configuration file or option."""


class MissingDependency(SpatialPendulumError, ImportError):
    """An optional package that a function needs is not installed.

    The message names the extra to install.
    """


#: Invalid solver settings (step, tolerances, time span, initial state): the
#: integration layer's own exception (it knows nothing of the package above it), a
#: :class:`SpatialPendulumError` and a ``ValueError``, one of the errors
#: :data:`USER_ERRORS` that the command line reports as bad input.
SolverError = _IntegrateSolverError


class RunFailed(SpatialPendulumError):
    """A run that did not reach its end (non-finite state, step budget).

    Its message says when and why. The CLI exits with status 3 and writes nothing.
    """


#: Every exception that means bad input (exit status 2 on the command line).
USER_ERRORS: tuple[type[Exception], ...] = (SpatialPendulumError,)
