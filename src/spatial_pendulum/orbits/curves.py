"""The curves that the pseudo-arclength stepper of
:mod:`~spatial_pendulum.orbits.continuation` follows: the family in energy at fixed
model parameters (:class:`EnergyCurve`) and in a model parameter at fixed energy
(:class:`ParameterCurve`), a corrected :class:`Point` of either, and the null
space of their Jacobians (the tangent). Each curve corrects a predicted point, gives
the member at a value of its coordinate (energy or mu), its tangent and slope, and
the noise of the bifurcation tests at a point.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from spatial_pendulum.errors import ParameterError, RunFailed
from spatial_pendulum.integrate import Solver, System
from spatial_pendulum.orbits.bifurcations import noise
from spatial_pendulum.orbits.shooting import (
    EQUILIBRIUM_SPEED,
    Energy,
    PeriodicOrbit,
    Solved,
    _correct,
    _equations,
    _newton_step,
    _orbit,
    _Shooter,
)

__all__ = ["NULL_RTOL", "PARAMETER_STEP", "Curve", "EnergyCurve", "ParameterCurve", "Point",
           "null_vectors"]

#: Singular values of G's Jacobian below this times the largest span its null
#: space (the tangent's; a symmetry adds a direction). Regular points have one
#: of order 1e-2 relative or more, a symmetry's is a rounding error (1e-12).
NULL_RTOL = 1e-8
#: The relative step of the central differences in a model parameter (the flow's
#: error 1e-12 over it, the truncation's h^2: both about 1e-8 relative).
PARAMETER_STEP = 1e-5


@dataclass(frozen=True)
class Point:
    """A corrected point of a curve (a value): its orbit, z, the rows of the
    Jacobian whose null space is the tangent, its unit tangent and the arclength
    step that reached it (``dataclasses.replace`` gives it those two)."""

    orbit: PeriodicOrbit
    z: np.ndarray
    jacobian: np.ndarray
    iterations: int
    tangent: np.ndarray = field(default_factory=lambda: np.zeros(0))
    ds: float = 0.0


def null_vectors(J: np.ndarray, k: int) -> np.ndarray:
    """Rows: the right singular vectors of J's k smallest singular values."""
    _, _, Vt = np.linalg.svd(J)
    return Vt[-k:][::-1]  # the smallest singular value's first


def _null_space(J: np.ndarray) -> np.ndarray:
    """Rows: an orthonormal basis of the null space of J (rows < columns), its
    singular values below :data:`NULL_RTOL` of the largest counted as zero."""
    _, sv, Vt = np.linalg.svd(J)
    rank = int(np.sum(sv > NULL_RTOL * sv[0]))
    return Vt[rank:]


def _split(z: np.ndarray, m: int, n: int) -> tuple[np.ndarray, float]:
    """The segments' starts (m, n) and the period T of z."""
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
class EnergyCurve:
    """The family at fixed model parameters, z = (x_0 .. x_{m-1}, T, lambda); its
    coordinate (the continuation's stop and a fold's sign) is the energy."""

    shooter: _Shooter
    m: int
    n: int

    def point(self, solved: Solved) -> Point:
        z = np.concatenate([solved.xs.reshape(-1), [solved.T, 0.0]])
        return Point(solved.orbit, z, solved.jacobian, solved.iterations)

    def correct(self, start: np.ndarray, tangent: np.ndarray, ds: float, tol: float,
                max_iter: int) -> Point:
        """Newton on G = 0 and ``tangent . (z - start) = ds`` from ``start + ds tangent``."""
        xs, T = _split(start + ds * tangent, self.m, self.n)

        def arclength(z: np.ndarray) -> tuple[float, np.ndarray]:
            return float(tangent @ (z - start)) - ds, tangent

        return self.point(_correct(self.shooter, xs, T, None, tol, max_iter, extra=arclength,
                                   x_ref=start[:self.n]))

    def at(self, a: Point, b: Point, level: float, tol: float, max_iter: int) -> Point:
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

    def coordinate(self, p: Point) -> float:
        assert p.orbit.energy is not None
        return float(p.orbit.energy)

    def slope(self, p: Point) -> float:
        """d energy / d arclength along p's tangent."""
        assert self.shooter.energy is not None
        return float(self.shooter.energy.gradient(p.z[:self.n]) @ p.tangent[:self.n])

    def tangent(self, p: Point, previous: np.ndarray | None, direction: int) -> np.ndarray:
        """Where a symmetry leaves more null directions (a vertical axis: the turn
        about it), the one nearest the previous tangent, or at the start the one
        along which the energy changes most (a symmetry's keeps it)."""
        assert self.shooter.energy is not None
        g = np.zeros(p.z.size)
        g[:self.n] = self.shooter.energy.gradient(p.z[:self.n]) * direction
        return _orient(_null_space(p.jacobian), previous, g)

    def noise(self, p: Point) -> float:
        return noise(self.shooter, p.orbit)

    def describe(self, p: Point) -> str:
        """Where p lies, for Family.stop: its energy, absolute (the family knows no
        reference; Family.to_dict's energies are relative to the one it is given)."""
        return f"energy {self.coordinate(p):.6g} J (absolute)"

    def parameter(self, p: Point) -> float | None:
        return None


@dataclass(frozen=True)
class ParameterCurve:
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

    def newton(self, z: np.ndarray, extra: Callable[[np.ndarray], tuple[float, np.ndarray]],
                tol: float, max_iter: int) -> Point:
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
                return Point(orbit, zz, J, it)
            xs = xs + step[:m * n].reshape(m, n)
            T = T + float(step[m * n])
            mu = mu + float(step[m * n + 2])
            if not (T > 0 and math.isfinite(T) and math.isfinite(mu)
                    and np.all(np.isfinite(xs))):
                raise RunFailed(f"the shooting diverged after {it} Newton iterations")
        raise RunFailed(f"the shooting did not converge in {max_iter} Newton iterations: "
                        f"periodicity residual {periodicity:.3g} (tol {tol:g})")

    def correct(self, start: np.ndarray, tangent: np.ndarray, ds: float, tol: float,
                max_iter: int) -> Point:
        def arclength(z: np.ndarray) -> tuple[float, np.ndarray]:
            return float(tangent @ (z - start)) - ds, tangent

        return self.newton(start + ds * tangent, arclength, tol, max_iter)

    def at(self, a: Point, b: Point, level: float, tol: float, max_iter: int) -> Point:
        """The member at mu = ``level`` between a and b."""
        w = (level - a.z[-1]) / (b.z[-1] - a.z[-1])
        z = (1.0 - w) * a.z + w * b.z
        z[-1] = level
        e = np.zeros(z.size)
        e[-1] = 1.0

        def fixed(zz: np.ndarray) -> tuple[float, np.ndarray]:
            return float(zz[-1] - level), e

        return self.newton(z, fixed, tol, max_iter)

    def coordinate(self, p: Point) -> float:
        return float(p.z[-1])

    def slope(self, p: Point) -> float:
        """d mu / d arclength along p's tangent: it changes sign at a fold in mu."""
        return float(p.tangent[-1])

    def tangent(self, p: Point, previous: np.ndarray | None, direction: int) -> np.ndarray:
        e = np.zeros(p.z.size)
        e[-1] = direction
        return _orient(_null_space(p.jacobian), previous, e)

    def noise(self, p: Point) -> float:
        return noise(self.shooter(p.z[-1]), p.orbit)

    def describe(self, p: Point) -> str:
        """Where p lies, for Family.stop: its parameter value."""
        return f"parameter {self.coordinate(p):.6g}"

    def parameter(self, p: Point) -> float | None:
        return float(p.z[-1])


Curve = EnergyCurve | ParameterCurve
