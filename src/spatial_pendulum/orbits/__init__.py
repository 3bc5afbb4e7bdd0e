"""Periodic orbits of any :class:`~spatial_pendulum.integrate.System`: multiple
shooting with the Floquet multipliers from the tangent dynamics
(:mod:`~spatial_pendulum.orbits.shooting`), and the continuation of their families
with the detection of bifurcations (:mod:`~spatial_pendulum.orbits.continuation`).
See ``docs/orbits.md``.
"""

from spatial_pendulum.orbits.shooting import (
    Energy,
    PeriodicOrbit,
    normal_mode_guess,
    periodic_orbit,
    section_guess,
)

__all__ = [
    "Energy",
    "PeriodicOrbit",
    "normal_mode_guess",
    "periodic_orbit",
    "section_guess",
]
