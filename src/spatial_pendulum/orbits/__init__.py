"""Periodic orbits of any :class:`~spatial_pendulum.integrate.System`: multiple
shooting with the Floquet multipliers from the tangent dynamics
(:mod:`~spatial_pendulum.orbits.shooting`), the kinds of bifurcation and their test
functions (:mod:`~spatial_pendulum.orbits.bifurcations`), the curves the
continuation follows (:mod:`~spatial_pendulum.orbits.curves`), the continuation of
their families with the location of bifurcations and branch switching
(:mod:`~spatial_pendulum.orbits.continuation`), and the pendulum's normal-mode
families and parameter builder (:mod:`~spatial_pendulum.orbits.families`). Imports
go one way: shooting, bifurcations, curves, continuation, families. See
``docs/orbits.md``.
"""

from spatial_pendulum.orbits.bifurcations import (
    BRANCH_POINT,
    FOLD,
    KINDS,
    PERIOD_DOUBLING,
    RESONANCE_1_3,
    RESONANCE_1_4,
    Bifurcation,
    BifurcationKind,
)
from spatial_pendulum.orbits.continuation import (
    Family,
    continue_energy,
    continue_parameter,
    orbit_at_energy,
    switch_branch,
)
from spatial_pendulum.orbits.families import normal_mode_families, pendulum_builder
from spatial_pendulum.orbits.shooting import (
    Energy,
    PeriodicOrbit,
    normal_mode_guess,
    periodic_orbit,
    section_guess,
)

__all__ = [
    "BRANCH_POINT",
    "FOLD",
    "KINDS",
    "PERIOD_DOUBLING",
    "RESONANCE_1_3",
    "RESONANCE_1_4",
    "Bifurcation",
    "BifurcationKind",
    "Energy",
    "Family",
    "PeriodicOrbit",
    "continue_energy",
    "continue_parameter",
    "normal_mode_families",
    "normal_mode_guess",
    "orbit_at_energy",
    "pendulum_builder",
    "periodic_orbit",
    "section_guess",
    "switch_branch",
]
