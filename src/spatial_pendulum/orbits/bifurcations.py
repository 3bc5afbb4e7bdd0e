"""The bifurcations of a family of periodic orbits: their kinds (each with its
test function, its marker and legend label), :class:`Bifurcation` (one located on
a family) and the test functions' values and noise at an orbit. Located by the
stepper of :mod:`~spatial_pendulum.orbits.continuation`.

**Bifurcations.** With two degrees of freedom the monodromy of a Hamiltonian orbit
has the trivial pair (1, 1) and a nontrivial pair (mu, 1/mu), so its trace minus 2,
``s = mu + 1/mu``, tells them apart: the orbit is stable for s in (-2, 2). The test
functions are ``s - 2`` (a multiplier pair at +1: a fold where the energy turns
along the family, a branch point otherwise) and ``s + 2`` (at -1: a period
doubling); and, as an option, ``s + 1`` and ``s`` (the resonances 1:3 and 1:4). A
sign change between two points is located by the Illinois variant of the secant
method in the arclength from the first, each trial a corrected orbit. A pair can
also pass through -1 along the unit circle (its angle through pi: the orbit stays
stable and a period-doubled family branches off, as on the plane double
pendulum's normal-mode families): then ``s + 2 = (angle - pi)^2`` touches 0
without a sign change, and a local minimum of s next to -2 is located by Brent's
method in the arclength and accepted as a period doubling where it reaches -2
(:data:`~spatial_pendulum.orbits.continuation.TOUCH_TOL`). Where the orbits have
the half-period symmetry x(t + T/2) = -x(t) (the plane double pendulum's
normal modes) this touch is exact: M = Q^2 with Q = -D phi_{T/2}, so
s + 2 = (trace(Q) - 2)^2 >= 0, and the orbits on either side stay stable
(docs/orbits.md).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from spatial_pendulum.errors import ParameterError
from spatial_pendulum.orbits.shooting import PeriodicOrbit, _Shooter

__all__ = ["BRANCH_POINT", "FOLD", "KINDS", "PERIOD_DOUBLING", "RESONANCE_1_3",
           "RESONANCE_1_4", "TEST_NOISE", "Bifurcation", "BifurcationKind", "noise",
           "relative_energy", "tests"]


@dataclass(frozen=True)
class BifurcationKind:
    """A kind of bifurcation: its name (the JSON's ``"kind"``), the trace
    ``s = mu + 1/mu`` of the monodromy's nontrivial pair at which it occurs (its test
    function is ``s - root``), whether
    :func:`~spatial_pendulum.orbits.continuation.switch_branch` follows the family
    that branches off there (``switches``; its period about ``multiple`` times the
    orbit's), and how a figure marks it (a matplotlib ``marker`` and the
    legend's ``label``).

    Attributes
    ----------
    name : str
    root : float
    marker : str
    label : str
    switches : bool
    multiple : int
    """

    name: str
    root: float
    marker: str
    label: str
    switches: bool = False
    multiple: int = 1

    def test(self, orbit: PeriodicOrbit) -> float:
        """The test function at ``orbit``: ``orbit.trace - root`` (zero at the kind)."""
        return orbit.trace - self.root

    def __str__(self) -> str:
        return self.name


#: A multiplier pair at +1 where the energy turns along the family.
FOLD = BifurcationKind("fold", 2.0, "s", "fold (multiplier +1)")
#: A multiplier pair at +1 where the family goes on: another family crosses it.
BRANCH_POINT = BifurcationKind("branch-point", 2.0, "D", "branch point (multiplier +1)",
                               switches=True)
#: A multiplier pair at -1: a family of twice the period branches off.
PERIOD_DOUBLING = BifurcationKind("period-doubling", -2.0, "o",
                                  "period doubling (multiplier -1)", switches=True,
                                  multiple=2)
#: The pair at the cube roots of unity (s = -1), an option.
RESONANCE_1_3 = BifurcationKind("resonance-1:3", -1.0, "^", "resonance 1:3")
#: The pair at the fourth roots of unity (s = 0), an option.
RESONANCE_1_4 = BifurcationKind("resonance-1:4", 0.0, "v", "resonance 1:4")
#: Every kind the continuation reports.
KINDS = (FOLD, BRANCH_POINT, PERIOD_DOUBLING, RESONANCE_1_3, RESONANCE_1_4)
#: Sign changes between test values both below this times max(1, max abs(M)), or
#: below the error of M that :func:`noise` reads from its exact eigenvectors,
#: are rounding: s is the trace of the monodromy M (error about 1e-12 max abs(M)
#: from the flow's); where a symmetry pins the nontrivial pair at 1 too (a
#: vertical axis: E and p_theta, all four multipliers at 1) s - 2 is such noise
#: along the whole family.
TEST_NOISE = 1e-8


@dataclass(frozen=True)
class Bifurcation:
    """A bifurcation located on a family.

    Attributes
    ----------
    kind : BifurcationKind
        :data:`FOLD`, :data:`BRANCH_POINT`, :data:`PERIOD_DOUBLING`,
        :data:`RESONANCE_1_3` or :data:`RESONANCE_1_4`; JSON writes its ``name``.
    orbit : PeriodicOrbit
        The orbit at the bifurcation.
    index : int
        The family's point after which it lies (between ``orbits[index]`` and
        ``orbits[index + 1]``).
    """

    kind: BifurcationKind
    orbit: PeriodicOrbit
    index: int
    #: The family's tangent there (internal, for branch switching).
    tangent: np.ndarray | None = field(default=None, repr=False, compare=False)
    segments: int = 1
    #: The model parameter there, on a family of
    #: :func:`~spatial_pendulum.orbits.continuation.continue_parameter`.
    parameter: float | None = None
    #: The curve it lies on and its point there (internal, for branch switching).
    curve: Any = field(default=None, repr=False, compare=False)
    point: Any = field(default=None, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not isinstance(self.kind, BifurcationKind):
            raise ParameterError(f"kind must be a BifurcationKind (orbits.FOLD, ...), got "
                                 f"{self.kind!r}")

    def to_dict(self, reference_energy: float = 0.0) -> dict[str, Any]:
        """``{"kind", "energy", "period", "state"}``, energy relative to the reference."""
        return {"kind": self.kind.name, "energy": relative_energy(self.orbit, reference_energy),
                "period": float(self.orbit.period),
                "state": [float(v) for v in self.orbit.state]}


def relative_energy(orbit: PeriodicOrbit, reference: float) -> float | None:
    """The orbit's energy above ``reference`` [J], None where it has none."""
    return None if orbit.energy is None else float(orbit.energy - reference)



def noise(shooter: _Shooter, orbit: PeriodicOrbit) -> float:
    """The error of s, from what is exact about the monodromy M of a Hamiltonian
    orbit: M f(x) = f(x) and grad H(x)^T M = grad H(x)^T. Ten times the larger
    relative residual of the two (near a separatrix the tangent vectors grow and
    shrink again over the period, and the rounding of their growth stays in M;
    the trace's error is about twice these residuals there), and never below
    TEST_NOISE times M's size."""
    M = orbit.monodromy
    if M is None or shooter.energy is None:
        return TEST_NOISE
    x = np.array(orbit.state)
    f = shooter.field(x)
    g = shooter.energy.gradient(x)
    right = float(np.abs(M @ f - f).max() / np.abs(f).max())
    left = float(np.abs(g @ M - g).max() / max(float(np.abs(g).max()), 1e-300))
    return max(TEST_NOISE * max(1.0, float(np.abs(M).max())), 10.0 * max(right, left))


def tests(orbit: PeriodicOrbit, resonances: bool) -> dict[BifurcationKind, float]:
    """The test functions at ``orbit``; a zero of FOLD's is a fold or a branch point
    (told apart by the energy along the family, ``_detect`` of
    :mod:`~spatial_pendulum.orbits.continuation`)."""
    kinds = (FOLD, PERIOD_DOUBLING) + ((RESONANCE_1_3, RESONANCE_1_4) if resonances else ())
    return {kind: kind.test(orbit) for kind in kinds}

