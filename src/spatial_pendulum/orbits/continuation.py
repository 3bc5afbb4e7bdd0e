"""Families of periodic orbits: pseudo-arclength continuation in energy and in a
model parameter, the location of bifurcations along them and branch switching.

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
stepper (:func:`_follow`) continues both curves
(:class:`~spatial_pendulum.orbits.curves.EnergyCurve`,
:class:`~spatial_pendulum.orbits.curves.ParameterCurve`), so a fold in mu is passed
too; a turn of the curve's coordinate (energy or mu) without a sign change of
s - 2 is reported as a fold.

**Bifurcations** (their kinds and test functions:
:mod:`~spatial_pendulum.orbits.bifurcations`) are located between the points of
the family by :func:`_detect` (a sign change of a test function) and :func:`_touch`
(a pair passing through -1 on the unit circle).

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
from dataclasses import dataclass
from typing import Any

import numpy as np

from spatial_pendulum.errors import ParameterError, RunFailed
from spatial_pendulum.integrate import Solver, System
from spatial_pendulum.orbits.bifurcations import (
    BRANCH_POINT,
    FOLD,
    PERIOD_DOUBLING,
    Bifurcation,
    BifurcationKind,
    relative_energy,
    tests,
)
from spatial_pendulum.orbits.curves import (
    Curve,
    EnergyCurve,
    ParameterCurve,
    Point,
    null_vectors,
)
from spatial_pendulum.orbits.shooting import (
    MAX_ITER,
    MAX_SEGMENTS,
    Energy,
    PeriodicOrbit,
    Solved,
    _correct,
    _initial_segments,
    _integer,
    _positive,
    _Shooter,
    periodic_orbit,
)

__all__ = ["MAX_POINTS", "Family", "continue_energy", "continue_parameter", "orbit_at_energy",
           "switch_branch"]

#: The most points one continuation may compute (bounded work).
MAX_POINTS = 2000
#: A bifurcation is located when its test function (s is of order 1) is below this,
#: or its bracket below this times the step. Next to a branch point the corrector's
#: solutions scatter by about 1e-5 in s (the two families cross there), so the
#: location is no better than that there.
LOCATE_TOL = 1e-7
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
            points.append({"energy": relative_energy(o, reference_energy), "period": d["period"],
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


# ------------------------------------------------------------------ the stepper
def _follow(curve: Curve, first: Point, *, limit: float, direction: int, step: float,
            step_max: float, max_points: int, period_max: float, tol: float,
            max_iter: int, resonances: bool) -> tuple[list[Point], list[Bifurcation], str]:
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
            touched = _touch(curve, points[-3], points[-2], points[-1], tol, max_iter,
                            len(points) - 3)
            if touched is not None:
                bifurcations.append(touched)
        if new.iterations <= 3:
            ds = min(step_max, ds * 1.5)
        if last:
            stop = "limit"
            break
        if new.orbit.period > period_max:
            stop = f"the period exceeded {period_max:.6g} s"
            break
    return points, bifurcations, stop


def _bifurcation(curve: Curve, kind: BifurcationKind, p: Point, index: int
                 ) -> Bifurcation:
    return Bifurcation(kind, p.orbit, index, p.tangent, curve.m, curve.parameter(p),
                       curve, p)


def _detect(curve: Curve, a: Point, b: Point, index: int, tol: float, max_iter: int,
            resonances: bool) -> list[Bifurcation]:
    ta = tests(a.orbit, resonances)
    tb = tests(b.orbit, resonances)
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


def _touch(curve: Curve, a: Point, b: Point, c: Point, tol: float,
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
    cache: dict[float, Point] = {}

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
    t = null_vectors(p.jacobian, 1)[0]
    p = dataclasses.replace(p, tangent=t if t @ a.tangent >= 0 else -t)
    return _bifurcation(curve, PERIOD_DOUBLING, p, index if sigma < b.ds else index + 1)


def _locate(curve: Curve, a: Point, ds: float, kind: BifurcationKind, va: float,
            vb: float, tol: float, max_iter: int, resonances: bool) -> Point:
    """The zero of the test function ``kind`` in the arclength in (0, ds) from a
    (Illinois), with its tangent."""
    lo, hi, flo, fhi = 0.0, ds, va, vb
    best: Point | None = None
    side = 0
    for _ in range(LOCATE_ITER):
        s = (lo * fhi - hi * flo) / (fhi - flo)
        if not lo < s < hi:
            s = 0.5 * (lo + hi)
        try:
            p = curve.correct(a.z, a.tangent, s, tol, max_iter)
        except RunFailed:  # next to a branch point Newton converges linearly
            p = curve.correct(a.z, a.tangent, s, tol, 4 * max_iter)
        f = tests(p.orbit, resonances)[kind]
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
    curve = EnergyCurve(shooter, m, system.n)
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
    t = _new_direction(base.jacobian, old)
    z = np.concatenate([base.xs.reshape(-1), [base.T, 0.0]])
    return EnergyCurve(shooter, m2, n).correct(z, t, amplitude, tol, max_iter).orbit


def _new_direction(jacobian: np.ndarray, old: np.ndarray) -> np.ndarray:
    """The unit direction of the new family at a branch point: in the Jacobian's
    two-dimensional null space, orthogonal to the old family's tangent ``old``."""
    old = old / np.linalg.norm(old)
    null = null_vectors(jacobian, 2)
    t = null[0] - (null[0] @ old) * old
    if np.linalg.norm(t) < 0.5:  # the smallest is the old tangent: the other one
        t = null[1] - (null[1] @ old) * old
    return t / np.linalg.norm(t)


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
    t = _new_direction(point.jacobian, old)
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
    (:func:`~spatial_pendulum.orbits.families.pendulum_builder` for the
    pendulum's). The unknowns are z = (x_0 .. x_{m-1}, T, lambda, mu), the
    equations the unfolded shooting of ``build(mu)`` and
    ``H_mu(x_0) = orbit.energy``; the predictor, corrector, step control (first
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
    curve = ParameterCurve(build, solver, float(orbit.energy), m, system.n)
    sh = curve.shooter(a)
    xs = _initial_segments(sh, np.array(orbit.state), orbit.period, m)
    z = np.concatenate([xs.reshape(-1), [orbit.period, 0.0, a]])
    e = np.zeros(z.size)
    e[-1] = 1.0

    def fixed(zz: np.ndarray) -> tuple[float, np.ndarray]:
        return float(zz[-1] - a), e

    first = curve.newton(z, fixed, tol, 2 * max_iter)
    points, bifurcations, stop = _follow(
        curve, first, limit=b, direction=1 if b > a else -1, step=step,
        step_max=step_max, max_points=max_points, period_max=20.0 * orbit.period,
        tol=tol, max_iter=max_iter, resonances=resonances)
    stop = "end" if stop == "limit" else stop
    return Family(name, tuple(p.orbit for p in points), tuple(bifurcations),
                  tuple(float(p.z[-1]) for p in points), stop)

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

