"""Periodic orbits of any :class:`~spatial_pendulum.integrate.System`: multiple
shooting with the Floquet multipliers from the tangent dynamics
(:mod:`~spatial_pendulum.orbits.shooting`), and the continuation of their families
with the detection of bifurcations and branch switching
(:mod:`~spatial_pendulum.orbits.continuation`). See ``docs/orbits.md``.
"""

from spatial_pendulum.orbits.continuation import (
    BRANCH_POINT,
    FOLD,
    KINDS,
    PERIOD_DOUBLING,
    RESONANCE_1_3,
    RESONANCE_1_4,
    Bifurcation,
    BifurcationKind,
    Family,
    continue_energy,
    continue_parameter,
    normal_mode_families,
    orbit_at_energy,
    pendulum_builder,
    switch_branch,
)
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
