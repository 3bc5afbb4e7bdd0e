"""Families of periodic orbits: pseudo-arclength continuation, bifurcations and
branch switching.

**In energy.** With the unfolding (:mod:`~spatial_pendulum.orbits.shooting`) the
matching and phase equations G(z) = 0 in z = (x_0 .. x_{m-1}, T, lambda) are m n + 1
equations in m n + 2 unknowns: their solutions form a curve, the family, along
which the energy varies. Each step predicts ``z + ds t`` along the unit tangent t
(the null vector of G's Jacobian, from its SVD, oriented as the previous one) and
corrects by Newton on G(z) = 0 with ``t . (z - z_prev) = ds`` (Keller's
pseudo-arclength condition), so a fold in energy is passed like any other point.
The step ``ds`` grows by 1.5 after a correction in at most 3 iterations, is halved
after a failed one (or a turn of the tangent by more than 30 degrees), and the
continuation stops at ``energy_max`` (a step past it is replaced by the orbit at
``energy_max`` itself, so the family ends there), after ``max_points`` or when
``ds`` falls below ``step * 2**-10``.

**In a parameter at fixed energy.** The unknowns gain the parameter mu and the
equations ``H_mu(x_0) = E``; the columns in mu are central differences of the flow
and of H (the system rebuilt per value by the caller's ``build(mu)``). The same
stepper (:func:`_follow`) continues both curves (:class:`_EnergyCurve`,
:class:`_ParameterCurve`), so a fold in mu is passed too; a turn of the curve's
coordinate (energy or mu) without a sign change of s - 2 is reported as a fold.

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
(:data:`TOUCH_TOL`). Where the orbits have the half-period symmetry
x(t + T/2) = -x(t) (the plane double pendulum's normal modes) this touch is exact:
M = Q^2 with Q = -D phi_{T/2}, so s + 2 = (trace(Q) - 2)^2 >= 0, and the orbits on
either side stay stable (docs/orbits.md).

**Branch switching.** At a bifurcation the Jacobian of G (for a period doubling:
of G on the doubled orbit, twice the segments over 2T) has a two-dimensional null
space, the old family's tangent and the new one's; the predictor goes along the
second (the first removed), the corrector's arclength condition keeps it off the
old family. Doedel, Keller and Kernevez, Int. J. Bifurcation Chaos 1 (1991) and
Munoz-Almaraz et al., Physica D 181 (2003) describe both.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from spatial_pendulum.errors import ParameterError, RunFailed
from spatial_pendulum.integrate import Solver, System
from spatial_pendulum.model.compiled import Model
from spatial_pendulum.orbits.shooting import (
    EQUILIBRIUM_SPEED,
    MAX_ITER,
    MAX_SEGMENTS,
    Energy,
    PeriodicOrbit,
    Solved,
    _correct,
    _equations,
    _initial_segments,
    _integer,
    _newton_step,
    _orbit,
    _positive,
    _Shooter,
    normal_mode_guess,
    periodic_orbit,
)

__all__ = ["BRANCH_POINT", "FOLD", "KINDS", "MAX_POINTS", "PERIOD_DOUBLING",
           "RESONANCE_1_3", "RESONANCE_1_4", "Bifurcation", "BifurcationKind", "Family",
           "continue_energy", "continue_parameter", "normal_mode_families",
           "orbit_at_energy", "pendulum_builder", "switch_branch"]


@dataclass(frozen=True)
class BifurcationKind:
    """A kind of bifurcation: its name (the JSON's ``"kind"``), the trace
    ``s = mu + 1/mu`` of the monodromy's nontrivial pair at which it occurs (its test
    function is ``s - root``), whether :func:`switch_branch` follows the family that
    branches off there (``switches``; its period about ``multiple`` times the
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
#: Singular values of G's Jacobian below this times the largest span its null
#: space (the tangent's; a symmetry adds a direction). Regular points have one
#: of order 1e-2 relative or more, a symmetry's is a rounding error (1e-12).
NULL_RTOL = 1e-8
#: The most points one continuation may compute (bounded work).
MAX_POINTS = 2000
#: A bifurcation is located when its test function (s is of order 1) is below this,
#: or its bracket below this times the step. Next to a branch point the corrector's
#: solutions scatter by about 1e-5 in s (the two families cross there), so the
#: location is no better than that there.
LOCATE_TOL = 1e-7
#: Sign changes between test values both below this times max(1, max abs(M)), or
#: below the error of M that :func:`_noise` reads from its exact eigenvectors,
#: are rounding: s is the trace of the monodromy M (error about 1e-12 max abs(M)
#: from the flow's); where a symmetry pins the nontrivial pair at 1 too (a
#: vertical axis: E and p_theta, all four multipliers at 1) s - 2 is such noise
#: along the whole family.
TEST_NOISE = 1e-8
#: A local minimum of s within this of -2 is examined as a passage through -1.
TOUCH_WINDOW = 0.05
#: The located minimum is a passage through -1 where s + 2 is below this: s + 2 =
#: (angle - pi)^2 there, and the minimum is located in the arclength to 1e-9 of the
#: span, so a passage gives s + 2 of order 1e-12 plus the multipliers' error (about
#: 1e-9 near a double multiplier: the square root of the monodromy's error); an
#: angle that turns back before pi stays above (angle - pi)^2.
TOUCH_TOL = 1e-7
#: Secant iterations of the location.
LOCATE_ITER = 30
#: At a located bifurcation, a smallest singular value of G's Jacobian below this
#: times the largest makes its null space two-dimensional (a branch point: 1e-6
#: measured there, regular points 1e-2 or more, NULL_RTOL).
BRANCH_RTOL = 1e-4
#: The relative step of the central differences in a model parameter (the flow's
#: error 1e-12 over it, the truncation's h^2: both about 1e-8 relative).
PARAMETER_STEP = 1e-5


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
    #: The model parameter there, on a family of :func:`continue_parameter`.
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
        return {"kind": self.kind.name, "energy": _relative(self.orbit, reference_energy),
                "period": float(self.orbit.period),
                "state": [float(v) for v in self.orbit.state]}


def _relative(orbit: PeriodicOrbit, reference: float) -> float | None:
    return None if orbit.energy is None else float(orbit.energy - reference)


@dataclass(frozen=True)
class Family:
    """A family of periodic orbits, in the order of the continuation.

    Attributes
    ----------
    name : str
    orbits : tuple of PeriodicOrbit
    bifurcations : tuple of Bifurcation
        In the order met.
    parameter : tuple of float
        The continuation parameter at each orbit where it is a model parameter
        (:func:`continue_parameter`), empty otherwise.
    stop : str
        Why the continuation ended (an energy in it is absolute, J, and says so;
        :meth:`to_dict`'s are relative to its reference).
    """

    name: str
    orbits: tuple[PeriodicOrbit, ...]
    bifurcations: tuple[Bifurcation, ...] = ()
    parameter: tuple[float, ...] = ()
    stop: str = ""

    def to_dict(self, reference_energy: float = 0.0) -> dict[str, Any]:
        """The family as JSON data, energies in J above ``reference_energy``:
        ``{"name", "points": [{"energy", "period", "state", "multipliers", "stable"}],
        "bifurcations": [{"kind", "energy", "period", "state"}]}``."""
        points = []
        for o in self.orbits:
            d = o.to_dict()
            points.append({"energy": _relative(o, reference_energy), "period": d["period"],
                           "state": d["state"], "multipliers": d["multipliers"],
                           "stable": d["stable"]})
        return {"name": self.name, "points": points,
                "bifurcations": [b.to_dict(reference_energy) for b in self.bifurcations]}

    @property
    def energies(self) -> np.ndarray:
        return np.array([math.nan if o.energy is None else o.energy for o in self.orbits])

    @property
    def periods(self) -> np.ndarray:
        return np.array([o.period for o in self.orbits])


# ------------------------------------------------------------------ test functions
def _noise(shooter: _Shooter, orbit: PeriodicOrbit) -> float:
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


def _tests(orbit: PeriodicOrbit, resonances: bool) -> dict[BifurcationKind, float]:
    """The test functions at ``orbit``; a zero of FOLD's is a fold or a branch point
    (told apart by the energy along the family, :func:`_detect`)."""
    kinds = (FOLD, PERIOD_DOUBLING) + ((RESONANCE_1_3, RESONANCE_1_4) if resonances else ())
    return {kind: kind.test(orbit) for kind in kinds}


# ------------------------------------------------------------------ the curves
@dataclass(frozen=True)
class _Point:
    """A corrected point of a curve (a value): its orbit, z, the rows of the
    Jacobian whose null space is the tangent, its unit tangent and the arclength
    step that reached it (``dataclasses.replace`` gives it those two)."""

    orbit: PeriodicOrbit
    z: np.ndarray
    jacobian: np.ndarray
    iterations: int
    tangent: np.ndarray = field(default_factory=lambda: np.zeros(0))
    ds: float = 0.0


def _null_vectors(J: np.ndarray, k: int) -> np.ndarray:
    _, _, Vt = np.linalg.svd(J)
    return Vt[-k:][::-1]  # the smallest singular value's first


def _null_space(J: np.ndarray) -> np.ndarray:
    """Rows: an orthonormal basis of the null space of J (rows < columns), its
    singular values below :data:`NULL_RTOL` of the largest counted as zero."""
    _, sv, Vt = np.linalg.svd(J)
    rank = int(np.sum(sv > NULL_RTOL * sv[0]))
    return Vt[rank:]


def _split(z: np.ndarray, m: int, n: int) -> tuple[np.ndarray, float]:
    return z[:m * n].reshape(m, n).copy(), float(z[m * n])


def _orient(null: np.ndarray, previous: np.ndarray | None,
            start: np.ndarray) -> np.ndarray:
    """The unit tangent in the null space: the previous tangent projected on it, or
    at the start ``start`` projected on it (the null space's first vector where
    that vanishes)."""
    t = null.T @ (null @ (start if previous is None else previous))
    if previous is None and not np.any(t):
        t = null[0]
    norm = float(np.linalg.norm(t))
    if norm == 0.0:
        raise RunFailed("the family's tangent vanished")
    return t / norm


@dataclass(frozen=True)
class _EnergyCurve:
    """The family at fixed model parameters, z = (x_0 .. x_{m-1}, T, lambda); its
    coordinate (the continuation's stop and a fold's sign) is the energy."""

    shooter: _Shooter
    m: int
    n: int

    def point(self, solved: Solved) -> _Point:
        z = np.concatenate([solved.xs.reshape(-1), [solved.T, 0.0]])
        return _Point(solved.orbit, z, solved.jacobian, solved.iterations)

    def correct(self, start: np.ndarray, tangent: np.ndarray, ds: float, tol: float,
                max_iter: int) -> _Point:
        """Newton on G = 0 and ``tangent . (z - start) = ds`` from ``start + ds tangent``."""
        xs, T = _split(start + ds * tangent, self.m, self.n)

        def arclength(z: np.ndarray) -> tuple[float, np.ndarray]:
            return float(tangent @ (z - start)) - ds, tangent

        return self.point(_correct(self.shooter, xs, T, None, tol, max_iter, extra=arclength,
                                   x_ref=start[:self.n]))

    def at(self, a: _Point, b: _Point, level: float, tol: float, max_iter: int) -> _Point:
        """The member at the energy ``level`` between a and b (either side of it): the
        linear interpolation of their z in the energy, corrected with H(x_0) = level
        in place of the arclength condition (so to 10 tol in energy, :func:`_correct`)."""
        energy = self.shooter.energy
        assert energy is not None
        w = (level - self.coordinate(a)) / (self.coordinate(b) - self.coordinate(a))
        xs, T = _split((1.0 - w) * a.z + w * b.z, self.m, self.n)

        def condition(x0: np.ndarray, _T: float) -> tuple[float, np.ndarray, float]:
            return energy.value(x0) - level, energy.gradient(x0), 0.0

        return self.point(_correct(self.shooter, xs, T, condition, tol, max_iter))

    def coordinate(self, p: _Point) -> float:
        assert p.orbit.energy is not None
        return float(p.orbit.energy)

    def slope(self, p: _Point) -> float:
        """d energy / d arclength along p's tangent."""
        assert self.shooter.energy is not None
        return float(self.shooter.energy.gradient(p.z[:self.n]) @ p.tangent[:self.n])

    def tangent(self, p: _Point, previous: np.ndarray | None, direction: int) -> np.ndarray:
        """Where a symmetry leaves more null directions (a vertical axis: the turn
        about it), the one nearest the previous tangent, or at the start the one
        along which the energy changes most (a symmetry's keeps it)."""
        assert self.shooter.energy is not None
        g = np.zeros(p.z.size)
        g[:self.n] = self.shooter.energy.gradient(p.z[:self.n]) * direction
        return _orient(_null_space(p.jacobian), previous, g)

    def noise(self, p: _Point) -> float:
        return _noise(self.shooter, p.orbit)

    def describe(self, p: _Point) -> str:
        """Where p lies, for Family.stop: its energy, absolute (the family knows no
        reference; Family.to_dict's energies are relative to the one it is given)."""
        return f"energy {self.coordinate(p):.6g} J (absolute)"

    def parameter(self, p: _Point) -> float | None:
        return None


@dataclass(frozen=True)
class _ParameterCurve:
    """The family at a fixed energy ``level`` in a model parameter mu, z = (x_0 ..
    x_{m-1}, T, lambda, mu): the matching and phase equations of the system
    ``build(mu)`` with the unfolding, and ``H_mu(x_0) = level`` (m n + 2 equations,
    m n + 3 unknowns); the columns in mu are central differences (step
    :data:`PARAMETER_STEP` times max(1, abs(mu))) of the segments' flows and of H.
    Its coordinate is mu."""

    build: Callable[[float], tuple[System, Energy]]
    solver: Solver | None
    level: float
    m: int
    n: int

    def shooter(self, mu: float) -> _Shooter:
        system, energy = self.build(float(mu))
        return _Shooter.of(system, self.solver, energy)

    def _system(self, mu: float, xs: np.ndarray, T: float, x_ref: np.ndarray,
                f_ref: np.ndarray) -> tuple[_Shooter, np.ndarray, np.ndarray, float, float]:
        """(shooter, residual, Jacobian (m n + 2) x (m n + 3), periodicity, lambda
        scale) at (xs, T, mu)."""
        m, n = self.m, self.n
        sh = self.shooter(mu)
        energy = sh.energy
        assert energy is not None

        def condition(x0: np.ndarray, _T: float) -> tuple[float, np.ndarray, float]:
            return energy.value(x0) - self.level, energy.gradient(x0), 0.0

        eq = _equations(sh, xs, T, x_ref, f_ref, condition)
        h = PARAMETER_STEP * max(1.0, abs(mu))
        col = np.zeros(m * n + 2)
        for sign in (1.0, -1.0):
            other = self.shooter(mu + sign * h)
            assert other.energy is not None
            for i in range(m):
                end, _, _ = other.segment(xs[i], T / m, False)
                col[i * n:(i + 1) * n] += sign * end
            col[m * n + 1] += sign * other.energy.value(xs[0])
        J = np.column_stack([eq.jacobian, col / (2.0 * h)])
        return sh, eq.residual, J, eq.periodicity, eq.lam_scale

    def _newton(self, z: np.ndarray, extra: Callable[[np.ndarray], tuple[float, np.ndarray]],
                tol: float, max_iter: int) -> _Point:
        """Newton on the curve's equations and ``extra(z) = 0`` (the arclength
        condition, or mu fixed), the phase condition through the first iterate; the
        convergence and stall rules of :func:`~spatial_pendulum.orbits.shooting._correct`."""
        m, n = self.m, self.n
        xs, T = _split(z, m, n)
        mu = float(z[-1])
        x_ref = xs[0].copy()
        f_ref = self.shooter(mu).field(x_ref)
        speed = float(np.linalg.norm(f_ref))
        if not speed > EQUILIBRIUM_SPEED:
            raise ParameterError(f"the state {x_ref.tolist()} is an equilibrium")
        f_ref = f_ref / speed
        previous = math.inf
        for it in range(1, max_iter + 1):
            zz = np.concatenate([xs.reshape(-1), [T, 0.0, mu]])
            sh, r, J, periodicity, lam_scale = self._system(mu, xs, T, x_ref, f_ref)
            value, grad = extra(zz)
            r = np.append(r, value)
            Jf = np.vstack([J, grad])
            step = _newton_step(Jf, r)
            lam = abs(float(step[m * n + 1]))
            converged = (periodicity <= tol and lam * lam_scale <= tol
                         and float(np.abs(r).max()) <= tol * 10)
            stalled = (periodicity <= 10 * tol and periodicity > 0.5 * previous
                       and float(np.abs(r[m * n:]).max()) <= 10 * tol
                       and lam * lam_scale <= 10 * tol)
            previous = periodicity
            if converged or stalled:
                orbit = _orbit(sh, xs, T, periodicity, lam, it)
                orbit = dataclasses.replace(orbit, parameter=mu)
                return _Point(orbit, zz, J, it)
            xs = xs + step[:m * n].reshape(m, n)
            T = T + float(step[m * n])
            mu = mu + float(step[m * n + 2])
            if not (T > 0 and math.isfinite(T) and math.isfinite(mu)
                    and np.all(np.isfinite(xs))):
                raise RunFailed(f"the shooting diverged after {it} Newton iterations")
        raise RunFailed(f"the shooting did not converge in {max_iter} Newton iterations: "
                        f"periodicity residual {periodicity:.3g} (tol {tol:g})")

    def correct(self, start: np.ndarray, tangent: np.ndarray, ds: float, tol: float,
                max_iter: int) -> _Point:
        def arclength(z: np.ndarray) -> tuple[float, np.ndarray]:
            return float(tangent @ (z - start)) - ds, tangent

        return self._newton(start + ds * tangent, arclength, tol, max_iter)

    def at(self, a: _Point, b: _Point, level: float, tol: float, max_iter: int) -> _Point:
        """The member at mu = ``level`` between a and b."""
        w = (level - a.z[-1]) / (b.z[-1] - a.z[-1])
        z = (1.0 - w) * a.z + w * b.z
        z[-1] = level
        e = np.zeros(z.size)
        e[-1] = 1.0

        def fixed(zz: np.ndarray) -> tuple[float, np.ndarray]:
            return float(zz[-1] - level), e

        return self._newton(z, fixed, tol, max_iter)

    def coordinate(self, p: _Point) -> float:
        return float(p.z[-1])

    def slope(self, p: _Point) -> float:
        """d mu / d arclength along p's tangent: it changes sign at a fold in mu."""
        return float(p.tangent[-1])

    def tangent(self, p: _Point, previous: np.ndarray | None, direction: int) -> np.ndarray:
        e = np.zeros(p.z.size)
        e[-1] = direction
        return _orient(_null_space(p.jacobian), previous, e)

    def noise(self, p: _Point) -> float:
        return _noise(self.shooter(p.z[-1]), p.orbit)

    def describe(self, p: _Point) -> str:
        """Where p lies, for Family.stop: its parameter value."""
        return f"parameter {self.coordinate(p):.6g}"

    def parameter(self, p: _Point) -> float | None:
        return float(p.z[-1])


_Curve = _EnergyCurve | _ParameterCurve


# ------------------------------------------------------------------ the stepper
def _follow(curve: _Curve, first: _Point, *, limit: float, direction: int, step: float,
            step_max: float, max_points: int, period_max: float, tol: float,
            max_iter: int, resonances: bool) -> tuple[list[_Point], list[Bifurcation], str]:
    """Pseudo-arclength continuation of ``curve`` from ``first`` (module
    docstring): the one predictor-corrector and step control of both
    :func:`continue_energy` and :func:`continue_parameter`. It ends on the member at
    ``limit`` of the curve's coordinate (energy or mu) where a step passes it in
    the direction ``direction`` (+1: upwards)."""
    first = dataclasses.replace(first, tangent=curve.tangent(first, None, direction))
    point = first
    points = [point]
    bifurcations: list[Bifurcation] = []
    ds = step
    stop = "max_points"
    while len(points) < max_points:
        if ds < step * 2.0**-10:
            stop = f"the step fell below {step * 2.0**-10:.3g} at " \
                   f"{curve.describe(points[-1])}"
            break
        try:
            new = curve.correct(point.z, point.tangent, ds, tol, max_iter)
        except RunFailed:
            ds *= 0.5
            continue
        new = dataclasses.replace(new, tangent=curve.tangent(new, point.tangent, direction))
        if float(new.tangent @ point.tangent) < math.cos(math.radians(30.0)):
            ds *= 0.5
            continue
        last = False
        before, after = curve.coordinate(point), curve.coordinate(new)
        if direction * (before - limit) <= 0.0 < direction * (after - limit):
            try:  # past the limit: the member at the limit instead
                new = curve.at(point, new, limit, tol, max_iter * 2)
            except RunFailed:
                ds *= 0.5
                continue
            new = dataclasses.replace(new, tangent=curve.tangent(new, point.tangent,
                                                                 direction))
            last = True
        new = dataclasses.replace(new, ds=float(point.tangent @ (new.z - point.z)))
        bifurcations.extend(_detect(curve, point, new, len(points) - 1, tol, max_iter,
                                    resonances))
        points.append(new)
        point = new
        if len(points) >= 3:
            touch = _touch(curve, points[-3], points[-2], points[-1], tol, max_iter,
                           len(points) - 3)
            if touch is not None:
                bifurcations.append(touch)
        if new.iterations <= 3:
            ds = min(step_max, ds * 1.5)
        if last:
            stop = "limit"
            break
        if new.orbit.period > period_max:
            stop = f"the period exceeded {period_max:.6g} s"
            break
    return points, bifurcations, stop


def _bifurcation(curve: _Curve, kind: BifurcationKind, p: _Point, index: int
                 ) -> Bifurcation:
    return Bifurcation(kind, p.orbit, index, p.tangent, curve.m, curve.parameter(p),
                       curve, p)


def _detect(curve: _Curve, a: _Point, b: _Point, index: int, tol: float, max_iter: int,
            resonances: bool) -> list[Bifurcation]:
    ta = _tests(a.orbit, resonances)
    tb = _tests(b.orbit, resonances)
    noise = max(curve.noise(a), curve.noise(b))
    found = []
    for kind, va in ta.items():
        vb = tb[kind]
        if va * vb >= 0.0 or max(abs(va), abs(vb)) <= noise:
            continue
        try:
            located = _locate(curve, a, b.ds, kind, va, vb, tol, max_iter, resonances)
        except RunFailed:  # not located: reported at the nearer of the two points
            located = a if abs(va) <= abs(vb) else b
        if kind is FOLD:
            kind = FOLD if curve.slope(a) * curve.slope(b) < 0 else BRANCH_POINT
        found.append(_bifurcation(curve, kind, located, index))
    ka, kb = curve.slope(a), curve.slope(b)
    if ka * kb < 0 and not any(f.kind is FOLD for f in found):
        # the coordinate turns back without s - 2 changing sign (a family in a
        # parameter shrinking onto an equilibrium and coming back out of it): the
        # fold where d coordinate / ds = 0, linearly between a and b (O(ds^2)),
        # corrected there; at the nearer point where that fails
        sigma = b.ds * ka / (ka - kb)
        try:
            p = curve.correct(a.z, a.tangent, sigma, tol, 4 * max_iter)
            p = dataclasses.replace(p, tangent=curve.tangent(p, a.tangent, 1))
        except (RunFailed, ParameterError):
            p = a if abs(ka) <= abs(kb) else b
        found.append(_bifurcation(curve, FOLD, p, index))
    return found


def _touch(curve: _Curve, a: _Point, b: _Point, c: _Point, tol: float,
           max_iter: int, index: int) -> Bifurcation | None:
    """A period doubling where the nontrivial pair passes through -1 on the unit
    circle (its angle through pi): s has a minimum of exactly -2 there, no sign
    change. Where s at b is a local minimum within :data:`TOUCH_WINDOW` of -2, the
    minimum is located (bounded Brent in the arclength from a) and accepted when
    ``s + 2 <= TOUCH_TOL``."""
    sa, sb, sc = a.orbit.trace, b.orbit.trace, c.orbit.trace
    if not (sb < sa and sb < sc and -2.0 < sb < -2.0 + TOUCH_WINDOW):
        return None
    from scipy.optimize import minimize_scalar

    span = b.ds + c.ds
    cache: dict[float, _Point] = {}

    def s_of(sigma: float) -> float:
        p = curve.correct(a.z, a.tangent, float(sigma), tol, 4 * max_iter)
        cache[float(sigma)] = p
        return p.orbit.trace

    try:
        res = minimize_scalar(s_of, bounds=(0.0, span), method="bounded",
                              options={"xatol": 1e-9 * span, "maxiter": 60})
    except RunFailed:
        return None
    sigma = float(res.x)
    p = cache.get(sigma) or curve.correct(a.z, a.tangent, sigma, tol, 4 * max_iter)
    if p.orbit.trace + 2.0 > TOUCH_TOL:
        return None
    t = _null_vectors(p.jacobian, 1)[0]
    p = dataclasses.replace(p, tangent=t if t @ a.tangent >= 0 else -t)
    return _bifurcation(curve, PERIOD_DOUBLING, p, index if sigma < b.ds else index + 1)


def _locate(curve: _Curve, a: _Point, ds: float, kind: BifurcationKind, va: float,
            vb: float, tol: float, max_iter: int, resonances: bool) -> _Point:
    """The zero of the test function ``kind`` in the arclength in (0, ds) from a
    (Illinois), with its tangent."""
    lo, hi, flo, fhi = 0.0, ds, va, vb
    best: _Point | None = None
    side = 0
    for _ in range(LOCATE_ITER):
        s = (lo * fhi - hi * flo) / (fhi - flo)
        if not lo < s < hi:
            s = 0.5 * (lo + hi)
        try:
            p = curve.correct(a.z, a.tangent, s, tol, max_iter)
        except RunFailed:  # next to a branch point Newton converges linearly
            p = curve.correct(a.z, a.tangent, s, tol, 4 * max_iter)
        f = _tests(p.orbit, resonances)[kind]
        best = p
        if abs(f) <= LOCATE_TOL or hi - lo <= LOCATE_TOL * ds:
            break
        if f * flo > 0:
            lo, flo = s, f
            if side == -1:
                fhi *= 0.5
            side = -1
        else:
            hi, fhi = s, f
            if side == 1:
                flo *= 0.5
            side = 1
    assert best is not None
    # the old family's tangent: a.tangent projected on the null space, which next
    # to a branch point is two-dimensional (the smallest singular value below
    # BRANCH_RTOL of the largest: the new family's direction too, which the
    # smallest singular vector alone may be)
    _, sv, Vt = np.linalg.svd(best.jacobian)
    null = Vt[-2:] if sv[-1] < BRANCH_RTOL * sv[0] else Vt[-1:]
    t = null.T @ (null @ a.tangent)
    return dataclasses.replace(best, tangent=t / np.linalg.norm(t))


def _work(tol: Any, max_iter: Any) -> tuple[float, int]:
    """``tol`` (> 0) and ``max_iter`` (1 to MAX_ITER) checked as
    :func:`~spatial_pendulum.orbits.periodic_orbit` checks them, before any work."""
    return _positive("tol", tol), _integer("max_iter", max_iter, 1, MAX_ITER)


#: The dimension of the systems whose families are followed: the test functions
#: read s = mu + 1/mu of the one nontrivial pair of a Hamiltonian system with two
#: degrees of freedom (PeriodicOrbit.trace).
DIMENSION = 4


def _two_degrees(system: Any, what: str) -> None:
    n = getattr(system, "n", None)
    if n != DIMENSION:
        raise ParameterError(f"{what} follows families of systems of dimension "
                             f"{DIMENSION} (two degrees of freedom: the bifurcation tests "
                             f"read the one nontrivial multiplier pair), got n = {n}")


def _number(name: str, value: Any) -> float:
    """A finite real number, or a one-line ParameterError naming it."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or \
            not math.isfinite(float(value)):
        raise ParameterError(f"{name} must be a finite number, got {value!r}")
    return float(value)


def _start(shooter: _Shooter, orbit: PeriodicOrbit, m: int, tol: float,
           max_iter: int) -> Solved:
    if not isinstance(orbit, PeriodicOrbit):
        raise ParameterError(f"orbit must be a PeriodicOrbit, got {type(orbit).__name__}")
    level = shooter.energy.value(orbit.state) if shooter.energy is not None else 0.0
    xs = _initial_segments(shooter, np.array(orbit.state), orbit.period, m)
    energy = shooter.energy
    assert energy is not None

    def condition(x0: np.ndarray, T: float) -> tuple[float, np.ndarray, float]:
        return energy.value(x0) - level, energy.gradient(x0), 0.0

    return _correct(shooter, xs, orbit.period, condition, tol, max_iter)


def continue_energy(system: System, orbit: PeriodicOrbit, *, energy: Energy,
                    energy_max: float, step: float = 0.02, step_max: float = 0.2,
                    max_points: int = 200, segments: int = 1, direction: int = 1,
                    period_max: float | None = None, tol: float = 1e-11,
                    max_iter: int = 8, resonances: bool = False,
                    solver: Solver | None = None, name: str = "family",
                    energy_min: float | None = None) -> Family:
    """Continue the family of ``orbit`` in energy up to ``energy_max`` [J, absolute].

    Parameters
    ----------
    system : integrate.System
    orbit : PeriodicOrbit
        The first member (from :func:`~spatial_pendulum.orbits.periodic_orbit`).
    energy : Energy
        The system's energy (the family exists because it is conserved).
    energy_max : float
        The last orbit's energy [J, absolute]: where a step passes it, its orbit is
        replaced by the family's member at ``energy_max`` (from the two on either
        side, corrected at that energy to 10 ``tol``) and the continuation ends.
    step, step_max : float
        The first and the largest arclength step, in the norm of z = (x_0 .. x_{m-1},
        T, lambda) (rad, rad/s, s).
    max_points : int
        At most this many orbits, 1 to :data:`MAX_POINTS`.
    segments : int
        Shooting segments.
    direction : {1, -1}
        Start towards higher (1) or lower (-1) energy; ``energy_max`` must lie on
        that side of the orbit's energy (with -1 it is the family's lower end).
    energy_min : float, optional
        The reference equilibrium's energy [J, absolute], the lowest of a
        normal-mode family: with ``direction=-1`` an ``energy_max`` below it is
        refused (the family ends on the equilibrium there).
    period_max : float, optional
        Stop where the period exceeds it (default 20 times the first), e.g. on
        the way to a separatrix.
    resonances : bool
        Also locate the multipliers at the cube and fourth roots of unity.
    name : str

    Returns
    -------
    Family
        With the bifurcations located between its points (module docstring).
    """
    shooter = _Shooter.of(system, solver, energy)
    if energy is None:
        raise ParameterError("continue_energy needs energy (the system's Energy)")
    _two_degrees(system, "continue_energy")
    tol, max_iter = _work(tol, max_iter)
    m = _integer("segments", segments, 1, MAX_SEGMENTS)
    max_points = _integer("max_points", max_points, 1, MAX_POINTS)
    step = _positive("step", step)
    step_max = max(step, _positive("step_max", step_max))
    if direction not in (1, -1) or isinstance(direction, bool):
        raise ParameterError(f"direction must be 1 or -1, got {direction!r}")
    e_max = _number("energy_max", energy_max)
    if not isinstance(orbit, PeriodicOrbit):
        raise ParameterError(f"orbit must be a PeriodicOrbit, got {type(orbit).__name__}")
    e0 = float(energy.value(np.array(orbit.state)))
    if direction * (e_max - e0) <= 0.0:
        raise ParameterError(f"energy_max ({e_max:.6g} J) must lie "
                             f"{'above' if direction == 1 else 'below'} the orbit's energy "
                             f"({e0:.6g} J) for direction={direction}")
    if energy_min is not None:
        floor = _number("energy_min", energy_min)
        if e_max < floor:
            raise ParameterError(f"energy_max ({e_max:.6g} J) must not lie below "
                                 f"energy_min ({floor:.6g} J), the reference "
                                 f"equilibrium's energy")
    first = _start(shooter, orbit, m, tol, max_iter * 2)
    t_max = (20.0 * first.T if period_max is None else _positive("period_max", period_max))
    curve = _EnergyCurve(shooter, m, system.n)
    points, bifurcations, stop = _follow(
        curve, curve.point(first), limit=e_max, direction=direction, step=step,
        step_max=step_max, max_points=max_points, period_max=t_max, tol=tol,
        max_iter=max_iter, resonances=resonances)
    stop = "energy_max" if stop == "limit" else stop
    return Family(name, tuple(p.orbit for p in points), tuple(bifurcations), (), stop)


# ------------------------------------------------------------------ branch switching
def switch_branch(system: System, bifurcation: Bifurcation, *, energy: Energy,
                  amplitude: float = 1e-3, tol: float = 1e-11, max_iter: int = 12,
                  solver: Solver | None = None) -> PeriodicOrbit:
    """The first orbit of the family that bifurcates at ``bifurcation``: for a period
    doubling the orbit of period about 2 T, for a branch point the other family of
    period about T (module docstring). ``amplitude`` is the predictor's arclength
    along the new family's tangent. Continue it with :func:`continue_energy`.
    """
    if not isinstance(bifurcation, Bifurcation):
        raise ParameterError(f"bifurcation must be a Bifurcation, got "
                             f"{type(bifurcation).__name__}")
    if not bifurcation.kind.switches:
        raise ParameterError(f"switch_branch follows a period doubling or a branch point, "
                             f"got a {bifurcation.kind.name}")
    amplitude = _positive("amplitude", amplitude)
    tol, max_iter = _work(tol, max_iter)
    if bifurcation.parameter is not None:
        return _switch_in_parameter(bifurcation, amplitude, tol, max_iter)
    shooter = _Shooter.of(system, solver, energy)
    _two_degrees(system, "switch_branch")
    orbit = bifurcation.orbit
    m = bifurcation.segments
    double = bifurcation.kind.multiple == 2
    m2 = 2 * m if double else m
    n = system.n
    T2 = orbit.period * (2 if double else 1)
    if m2 > MAX_SEGMENTS:
        raise ParameterError(f"the doubled orbit needs {m2} segments, more than "
                             f"{MAX_SEGMENTS}")
    xs = _initial_segments(shooter, np.array(orbit.state), T2, m2)
    level = orbit.energy if orbit.energy is not None else energy.value(orbit.state)

    def condition(x0: np.ndarray, T: float) -> tuple[float, np.ndarray, float]:
        return energy.value(x0) - level, energy.gradient(x0), 0.0

    base = _correct(shooter, xs, T2, condition, tol, max_iter)
    old = bifurcation.tangent
    if old is None:
        raise ParameterError("the bifurcation carries no tangent: locate it with "
                             "continue_energy")
    if double:  # the old family's tangent on the doubled orbit
        old = np.concatenate([np.tile(old[:m * n], 2), [2.0 * old[m * n], old[m * n + 1]]])
    old = old / np.linalg.norm(old)
    null = _null_vectors(base.jacobian, 2)
    t = null[0] - (null[0] @ old) * old
    if np.linalg.norm(t) < 0.5:  # the smallest is the old tangent: the other one
        t = null[1] - (null[1] @ old) * old
    t = t / np.linalg.norm(t)
    z = np.concatenate([base.xs.reshape(-1), [base.T, 0.0]])
    return _EnergyCurve(shooter, m2, n).correct(z, t, amplitude, tol, max_iter).orbit


def _switch_in_parameter(bifurcation: Bifurcation, amplitude: float, tol: float,
                         max_iter: int) -> PeriodicOrbit:
    """Branch switching at a branch point of a family of :func:`continue_parameter`:
    the Jacobian of its equations in (z, mu) has a two-dimensional null space there
    (the old family's tangent and the new one's); the predictor goes along the one
    orthogonal to the old tangent, the corrector is the family's. The new orbit's
    ``parameter`` is its mu."""
    curve, point, old = bifurcation.curve, bifurcation.point, bifurcation.tangent
    if bifurcation.kind.multiple != 1 or curve is None or point is None or old is None:
        raise ParameterError(f"switch_branch follows a branch point of a family in a "
                             f"parameter, got a {bifurcation.kind.name}")
    old = old / np.linalg.norm(old)
    null = _null_vectors(point.jacobian, 2)
    t = null[0] - (null[0] @ old) * old
    if np.linalg.norm(t) < 0.5:  # the smallest is the old tangent: the other one
        t = null[1] - (null[1] @ old) * old
    t = t / np.linalg.norm(t)
    return curve.correct(point.z, t, amplitude, tol, max_iter).orbit


# ------------------------------------------------------------------ in a parameter
def continue_parameter(build: Callable[[float], tuple[System, Energy]],
                       orbit: PeriodicOrbit, *, start: float, end: float,
                       step: float = 0.02, step_max: float | None = None,
                       max_points: int = 200, segments: int = 1, tol: float = 1e-10,
                       max_iter: int = 10, resonances: bool = False,
                       solver: Solver | None = None, name: str = "family") -> Family:
    """Continue ``orbit`` in a model parameter mu from ``start`` towards ``end`` at
    the fixed energy ``orbit.energy`` [J, absolute], by pseudo-arclength.

    ``build(mu) -> (system, energy)`` rebuilds the system per value
    (:func:`pendulum_builder` for the pendulum's). The unknowns are z = (x_0 ..
    x_{m-1}, T, lambda, mu), the equations the unfolded shooting of ``build(mu)``
    and ``H_mu(x_0) = orbit.energy``; the predictor, corrector, step control (first
    step ``step``, at most ``step_max``, default 4 ``step``), bifurcation tests and
    location are :func:`continue_energy`'s (one stepper), so a fold in mu (the
    family turns back: reported as a ``fold``, the sign of d mu / ds changes) is
    passed and the family goes on. It ends on the member at ``end`` (mu exactly)
    where a step passes it, after ``max_points``, or where the step falls below
    ``step * 2**-10``. ``Family.parameter`` holds mu per orbit (and
    ``PeriodicOrbit.parameter``); the bifurcations carry mu and their tangent
    (:func:`switch_branch` follows a branch point's other family).
    """
    if not callable(build):
        raise ParameterError(f"build must be a function of the parameter, got {build!r}")
    if not isinstance(orbit, PeriodicOrbit) or orbit.energy is None:
        raise ParameterError("orbit must be a PeriodicOrbit with an energy")
    tol, max_iter = _work(tol, max_iter)
    m = _integer("segments", segments, 1, MAX_SEGMENTS)
    max_points = _integer("max_points", max_points, 1, MAX_POINTS)
    step = _positive("step", step)
    step_max = 4.0 * step if step_max is None else max(step, _positive("step_max", step_max))
    a, b = _number("start", start), _number("end", end)
    if a == b:
        raise ParameterError(f"start and end must differ, got {start!r}, {end!r}")
    system, _ = build(a)
    _two_degrees(system, "continue_parameter")
    curve = _ParameterCurve(build, solver, float(orbit.energy), m, system.n)
    sh = curve.shooter(a)
    xs = _initial_segments(sh, np.array(orbit.state), orbit.period, m)
    z = np.concatenate([xs.reshape(-1), [orbit.period, 0.0, a]])
    e = np.zeros(z.size)
    e[-1] = 1.0

    def fixed(zz: np.ndarray) -> tuple[float, np.ndarray]:
        return float(zz[-1] - a), e

    first = curve._newton(z, fixed, tol, 2 * max_iter)
    points, bifurcations, stop = _follow(
        curve, first, limit=b, direction=1 if b > a else -1, step=step,
        step_max=step_max, max_points=max_points, period_max=20.0 * orbit.period,
        tol=tol, max_iter=max_iter, resonances=resonances)
    stop = "end" if stop == "limit" else stop
    return Family(name, tuple(p.orbit for p in points), tuple(bifurcations),
                  tuple(float(p.z[-1]) for p in points), stop)


def pendulum_builder(model: Model, parameter: str) -> Callable[[float], tuple[System, Energy]]:
    """``build(value) -> (system, energy)`` of ``model`` with one parameter changed:
    ``"tilt"``, ``"axis_angle"``, ``"g"`` (the fields of PendulumParams) or
    ``"body1.mass"``-style fields of a body, as stored. A body's ``mass`` changes the
    body, not its material: its central moments of inertia (``inertia_z``,
    ``inertia``) scale with the mass, ``J * value / mass`` (a body of the same shape
    and size: a uniform rod of M1 keeps J = M1 L1^2 / 12); its length and centre of
    mass stay. Change an inertia field itself for another shape."""
    import dataclasses

    params = model.params
    names = [f.name for f in dataclasses.fields(params)]
    owner, _, attr = parameter.rpartition(".")
    if owner:
        if owner not in ("body1", "body2") or attr not in \
                [f.name for f in dataclasses.fields(getattr(params, owner))]:
            raise ParameterError(f"parameter must be a field of PendulumParams or of "
                                 f"body1/body2, got {parameter!r}")
    elif attr not in names:
        raise ParameterError(f"parameter must be one of {names} or body1.<field>, "
                             f"body2.<field>, got {parameter!r}")

    def build(value: float) -> tuple[System, Energy]:
        changes: dict[str, Any] = {attr: float(value)}
        if owner:
            body = getattr(params, owner)
            if attr == "mass":  # the same body of another mass: J scales with m
                ratio = float(value) / body.mass
                for f in dataclasses.fields(body):
                    if f.name.startswith("inertia"):
                        j = getattr(body, f.name)
                        changes[f.name] = (tuple(ratio * v for v in j)
                                           if isinstance(j, tuple) else ratio * j)
            changes = {owner: dataclasses.replace(body, **changes)}
        p = dataclasses.replace(params, **changes)
        mdl = Model(p)
        return mdl.system(), Energy.of_model(mdl)

    return build


def orbit_at_energy(system: System, family: Family, energy_level: float, *,
                    energy: Energy, segments: int = 1, tol: float = 1e-11,
                    max_iter: int = 20, solver: Solver | None = None) -> PeriodicOrbit:
    """The member of ``family`` at ``energy_level`` [J, absolute], corrected at that
    energy from the family's orbit nearest in energy (which must lie within the
    family's range of energies)."""
    if not isinstance(family, Family) or not family.orbits:
        raise ParameterError("family must be a Family with orbits")
    E = family.energies
    level = _number("energy_level", energy_level)
    if not np.nanmin(E) <= level <= np.nanmax(E):
        raise ParameterError(f"energy_level must lie in the family's range "
                             f"[{np.nanmin(E):.6g}, {np.nanmax(E):.6g}] J, got "
                             f"{energy_level!r}")
    near = family.orbits[int(np.nanargmin(np.abs(E - level)))]
    return periodic_orbit(system, near.state, near.period, energy=energy,
                          energy_level=level, segments=segments, tol=tol,
                          max_iter=max_iter, solver=solver)


# ------------------------------------------------------------------ normal modes
def normal_mode_families(model: Model, energy_max: float, *, start_energy: float = 1e-3,
                         step: float = 0.02, step_max: float = 0.2,
                         max_points: int = 200, segments: int = 1,
                         equilibrium: Any = None, resonances: bool = False
                         ) -> tuple[Family, ...]:
    """The families of the normal modes of ``model``'s stable equilibrium (default
    the hanging one), each continued from ``start_energy`` up to ``energy_max`` J
    above it. Named ``"mode 0"``, ``"mode 1"`` (ascending linear frequency).

    The reference energy of :meth:`Family.to_dict` is the equilibrium's potential,
    ``linearize(model).equilibrium.potential``.
    """
    from spatial_pendulum.analysis.linear import linearize

    if not isinstance(model, Model):
        raise ParameterError(f"model must be a Model, got {type(model).__name__}")
    if model.forced:
        raise ParameterError("the model has forces on its joints, which do not conserve "
                             "its energy: the normal-mode families are those of the free "
                             "pendulum, Model(model.params)")
    e_max = _positive("energy_max", energy_max)
    e0 = _positive("start_energy", start_energy)
    if e0 >= e_max:
        raise ParameterError(f"start_energy ({e0:g} J) must be below energy_max "
                             f"({e_max:g} J)")
    lin = linearize(model, equilibrium)
    if not lin.stable:
        raise ParameterError("the equilibrium is unstable: its normal modes are not all "
                             "oscillations")
    energy = Energy.of_model(model)
    system = model.system()
    ref = lin.equilibrium.potential
    families = []
    for k, kind in enumerate(lin.kinds):
        if kind != "oscillatory":
            continue
        y0, T = normal_mode_guess(model, k, e0, equilibrium=lin.equilibrium)
        orbit = periodic_orbit(system, y0, T, energy=energy, energy_level=ref + e0,
                               segments=segments)
        families.append(continue_energy(system, orbit, energy=energy,
                                        energy_max=ref + e_max, step=step,
                                        step_max=step_max, max_points=max_points,
                                        segments=segments, resonances=resonances,
                                        name=f"mode {k}"))
    return tuple(families)
