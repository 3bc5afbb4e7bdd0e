"""Chaos indicators of any :class:`~spatial_pendulum.integrate.System`, as functions of
a system (in the manner of ChaosTools.jl): tangent dynamics, Lyapunov spectra, the
two-trajectory exponent, the divergence of nearby trajectories, the alignment indices
SALI and GALI_k, the 0-1 test and maps of the largest exponent over a grid.
"""

from spatial_pendulum.chaos.divergence import Divergence, divergence
from spatial_pendulum.chaos.indicators import (
    AlignmentIndex,
    ZeroOneTest,
    gali,
    sali,
    zero_one_of_orbit,
    zero_one_samples,
    zero_one_test,
)
from spatial_pendulum.chaos.lyapunov import (
    DEFAULT_SOLVER,
    LyapunovSpectrum,
    lyapunov_spectrum,
    max_lyapunov,
)
from spatial_pendulum.chaos.maps import chaos_map, largest_exponent
from spatial_pendulum.chaos.poincare import (
    PoincareSection,
    poincare_section,
    section_states,
)
from spatial_pendulum.chaos.tangent import pair_system, tangent_system

__all__ = [
    "DEFAULT_SOLVER",
    "AlignmentIndex",
    "Divergence",
    "LyapunovSpectrum",
    "PoincareSection",
    "ZeroOneTest",
    "chaos_map",
    "divergence",
    "gali",
    "largest_exponent",
    "lyapunov_spectrum",
    "max_lyapunov",
    "pair_system",
    "poincare_section",
    "sali",
    "section_states",
    "tangent_system",
    "zero_one_of_orbit",
    "zero_one_samples",
    "zero_one_test",
]
