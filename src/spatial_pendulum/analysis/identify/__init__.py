"""Identification: parameters of the pendulum fitted to a recorded run.

:func:`identify` (``fit.py``) fits masses, centres of mass, moments, friction and
the initial state by least squares, its Jacobian the forward sensitivities of
``sensitivity.py``; ``parameters.py`` names the numbers a record can fit, read from
their owners. ``docs/identify.md`` explains the method and the uncertainty.
"""

from spatial_pendulum.analysis.identify.fit import (
    Identification,
    NullDirection,
    Record,
    identify,
    read_record,
)
from spatial_pendulum.analysis.identify.parameters import FitParameter, Setup, fit_names, parse_fit

__all__ = ["FitParameter", "Identification", "NullDirection", "Record", "Setup", "fit_names",
           "identify", "parse_fit", "read_record"]
