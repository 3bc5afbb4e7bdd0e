"""Periodic orbits of any :class:`~spatial_pendulum.integrate.System` by multiple
shooting, with the Floquet multipliers from the tangent dynamics.

A periodic orbit of ``y' = f(y)`` with period T is a zero of the shooting map. The
period is cut into ``m`` segments of ``h = T / m``; the unknowns are the states
``x_0 .. x_{m-1}`` at the segment starts and T, and the equations

    r_i = phi_h(x_i) - x_{(i+1) mod m} = 0,     i = 0 .. m - 1        (matching)
    f(x_ref) . (x_0 - x_ref) = 0                                       (phase)

with ``phi_h`` the flow over h and ``x_ref`` the start of the correction (a Poincare
phase condition: it removes the shift along the orbit). The blocks of the Jacobian
come from the tangent dynamics (:func:`spatial_pendulum.chaos.tangent_system`):
``d r_i / d x_i = Phi_i`` (the segment's monodromy), ``d r_i / dT = f(phi_h(x_i)) / m``,
``d r_i / d x_{i+1} = -I``. The monodromy of the orbit is ``Phi_{m-1} ... Phi_0`` and its
eigenvalues are the Floquet multipliers.

**The Hamiltonian case: the unfolding.** Where the system conserves an energy H
(:class:`Energy`), periodic orbits are not isolated: they come in one-parameter
families, and the matching equations have a second degeneracy, the direction
``grad H`` (every ``r_i`` keeps H; the Jacobian's rows are dependent). Following
Munoz-Almaraz, Freire, Galan, Doedel and Vanderbauwhede (Physica D 181, 2003), the
field is unfolded to ``f + lambda grad H`` with one more unknown, lambda: along the
unfolded field ``dH/dt = lambda abs(grad H)^2``, so a periodic orbit of it has
``lambda = 0`` (the lemma of that paper), and the Jacobian in (x, T, lambda) is
regular. One more equation picks the member of the family: ``H(x_0) = E`` (the
default, ``energy_level``) or ``T = T_guess``. The lambda column is
``d phi_h / d lambda = int_0^h Phi(h, s) grad H(y(s)) ds``, computed by Gauss-Legendre
quadrature on the tangent run's samples (``Phi(h, s) = Q(h) Q(s)^-1``, :data:`NODES`
nodes per segment). The residuals are evaluated on the field itself (lambda = 0,
where every periodic orbit of the unfolded field lies): Newton's correction of
lambda is then second order in the error, and is reported (``PeriodicOrbit.
unfolding``) and checked (the orbit is accepted when the drift it stands for,
``lambda T abs(grad H)``, a displacement in the state's units, is below ``tol``).

Newton's steps are least-squares steps of minimum norm (the singular values below
:data:`RANK_RTOL` of the largest dropped): a symmetry that the conditions above do
not remove (a vertical fixed axis: theta is cyclic, p_theta conserved, and the orbit
can be turned about the axis) leaves the Jacobian singular in one more direction,
along which the minimum-norm step does not move.

Simulate an orbit from its state and period alone::

    orbit = periodic_orbit(system, y0, T, energy=Energy.of_model(model))
    trajectory = simulate(params, y0=orbit.state, t_end=orbit.period)

(``spatial_pendulum.simulation.simulate.simulate``); :meth:`PeriodicOrbit.from_dict`
reads an orbit back from :meth:`PeriodicOrbit.to_dict`.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from spatial_pendulum.chaos.tangent import split_tangent, tangent_system
from spatial_pendulum.errors import ParameterError, RunFailed
from spatial_pendulum.integrate import DOP853, Solver, System, solve
from spatial_pendulum.model.compiled import Model

__all__ = ["MAX_ITER", "MAX_SEGMENTS", "STABILITY_TOL", "TRACE_TOL", "Energy", "PeriodicOrbit",
           "normal_mode_guess", "periodic_orbit", "section_guess"]

#: Floquet multipliers with abs(mu) <= 1 + STABILITY_TOL count as on the unit circle.
#: The trivial pair at 1 is a Jordan block: rounding and the integration error e
#: (about 1e-12 here) split it into 1 +- sqrt(e), about 1e-6; the nontrivial pair of
#: a stable orbit stays on the circle to about e times the monodromy's norm. 1e-5
#: is above the first and far below the multipliers of unstable orbits of interest.
STABILITY_TOL = 1e-5
#: A Hamiltonian orbit with two degrees of freedom (an energy, n = 4) is stable
#: where ``abs(s) <= 2 + TRACE_TOL``, s = mu + 1/mu of its nontrivial pair
#: (:attr:`PeriodicOrbit.trace`). s is the sum of the multipliers minus 2, and
#: the trivial pair's split 1 + d, 1 / (1 + d) adds only d^2 to it (d grows like
#: sqrt(c e) near a separatrix, e the flow's error, c the shear: it alone would
#: fail the all-multipliers rule there). s's own error near the seed's separatrix
#: (all four exact multipliers at 1) is 7e-6 measured at 9.80999 J above the
#: hanging state, 1e-12 away from it: 1e-5 is above that; an unstable pair at the
#: threshold has mu = 1 + 3.2e-3.
TRACE_TOL = 1e-5
#: The most Newton iterations and segments a call may ask for (bounded work).
MAX_ITER = 100
MAX_SEGMENTS = 64
#: A guess whose field is below this (max abs, state units per second) is an
#: equilibrium: a rest state's accelerations are rounding errors, about 1e-15.
EQUILIBRIUM_SPEED = 1e-10
#: Gauss-Legendre nodes per segment of the lambda column's quadrature.
NODES = 12
#: Singular values of the Newton matrix below this times the largest are dropped.
RANK_RTOL = 1e-10
#: The default solver of the tangent runs: DOP853 at rtol = atol = 1e-13 keeps the
#: flow's error over a period about 1e-12, below the default ``tol``.
DEFAULT_SOLVER = DOP853(rtol=1e-13, atol=1e-13)


def _readonly(a: Any, dtype: Any = np.float64) -> np.ndarray:
    out = np.array(a, dtype=dtype)
    out.flags.writeable = False
    return out


@dataclass(frozen=True)
class Energy:
    """A first integral H of a system (its energy) and the gradient of H.

    Attributes
    ----------
    value : callable
        ``value(y) -> float`` [J].
    gradient : callable
        ``gradient(y) -> ndarray (n,)``: dH/dy.

    The gradient enters the unfolding and the energy condition's row of Newton's
    matrix only, never a residual: its error changes the convergence, not the orbit.
    """

    value: Callable[[np.ndarray], float]
    gradient: Callable[[np.ndarray], np.ndarray]

    @classmethod
    def of_model(cls, model: Model) -> Energy:
        """The energy of the pendulum ``model`` (free: no forces) in the state
        (theta, phi, theta_dot, phi_dot).

        H = q_dot^T M(phi) q_dot / 2 + V(q): dH/dq_dot = M q_dot, dV/dq = -M q_ddot at
        rest (the generated equations), and d(M)/dphi by central differences (step
        1e-5 rad, error about 1e-10 relative).
        """
        if not isinstance(model, Model):
            raise ParameterError(f"model must be a Model, got {type(model).__name__}")
        if model.forced:
            raise ParameterError("the energy of a model with forces on its joints is not "
                                 "conserved: periodic orbits need the free model")

        def gradient(y: np.ndarray) -> np.ndarray:
            y = np.asarray(y, dtype=np.float64)
            qd = y[2:4]
            M = model.mass_matrix(y[1])
            h = 1e-5
            dM = (model.mass_matrix(y[1] + h) - model.mass_matrix(y[1] - h)) / (2 * h)
            rest = np.array([y[0], y[1], 0.0, 0.0])
            dV = -M @ model.acceleration(rest)[2:]
            return np.array([dV[0], dV[1] + 0.5 * qd @ dM @ qd, *(M @ qd)])

        return cls(model.energy, gradient)


@dataclass(frozen=True)
class PeriodicOrbit:
    """A periodic orbit: a state on it, its period and its Floquet multipliers.

    Attributes
    ----------
    state : ndarray (n,)
        A point on the orbit (read-only).
    period : float
        The period T [s].
    multipliers : ndarray (n,) complex
        The eigenvalues of the monodromy (the tangent flow over T), sorted by
        modulus, then by argument.
    energy : float or None
        The energy at ``state`` [J, absolute]; None for a system without one.
    residual : float
        ``max abs(flow(state, T) - state)`` of the shooting's last evaluation.
    unfolding : float
        The unfolding parameter lambda's last Newton correction (0 without an
        energy): it tends to 0 with the residual (module docstring).
    iterations : int
        Newton iterations taken.
    """

    state: np.ndarray
    period: float
    multipliers: np.ndarray
    energy: float | None = None
    residual: float = math.nan
    unfolding: float = 0.0
    iterations: int = 0
    monodromy: np.ndarray | None = field(default=None, repr=False, compare=False)
    #: The model parameter of an orbit of a continuation in one
    #: (:func:`~spatial_pendulum.orbits.continue_parameter`), else None.
    parameter: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "state", _readonly(self.state))
        object.__setattr__(self, "multipliers", _readonly(self.multipliers, np.complex128))
        if self.monodromy is not None:
            object.__setattr__(self, "monodromy", _readonly(self.monodromy))

    @property
    def stable(self) -> bool:
        """Linearly stable. An orbit with an energy and four multipliers (two
        degrees of freedom): its nontrivial pair on the unit circle,
        ``abs(trace) <= 2 + TRACE_TOL`` (the trivial pair, a Jordan block whose
        numerical split grows near a separatrix, is not judged). Otherwise every
        multiplier has ``abs(mu) <= 1 + STABILITY_TOL``."""
        if self.energy is not None and self.multipliers.size == 4:
            return bool(abs(self.trace) <= 2.0 + TRACE_TOL)
        return bool(np.all(np.abs(self.multipliers) <= 1.0 + STABILITY_TOL))

    @property
    def trace(self) -> float:
        """The real part of the sum of the multipliers minus 2 (the trivial pair):
        ``mu + 1 / mu`` of the nontrivial pair of a Hamiltonian orbit with two
        degrees of freedom, in (-2, 2) where it is stable; 2 at a fold or branch
        point, -2 at a period doubling."""
        return float(np.sum(self.multipliers).real - 2.0)

    def to_dict(self) -> dict[str, Any]:
        """Plain data: ``{"period", "state", "multipliers": [[re, im], ...],
        "stable", "energy"}`` (energy absolute, J)."""
        return {"period": float(self.period), "state": [float(v) for v in self.state],
                "multipliers": [[float(m.real), float(m.imag)] for m in self.multipliers],
                "stable": self.stable,
                "energy": None if self.energy is None else float(self.energy)}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], *, n: int | None = None) -> PeriodicOrbit:
        """The orbit of :meth:`to_dict`'s data (its state and period are what a
        simulation needs: ``simulate(params, y0=orbit.state, t_end=orbit.period)``).
        With ``n`` (the system's dimension) the state must have n components and the
        multipliers, where given, n."""
        if not isinstance(data, Mapping):
            raise ParameterError(f"an orbit must be a mapping, got {type(data).__name__}")
        missing = [k for k in ("period", "state") if k not in data]
        if missing:
            raise ParameterError(f"an orbit needs {', '.join(missing)}; got keys "
                                 f"{sorted(data)}")
        if n is not None:
            n = _integer("n", n, 1, 10**6)
        state = _state("state", data["state"], n)
        period = _positive("period", data["period"])
        mults = np.array([complex(float(a), float(b)) for a, b in data.get("multipliers", ())]
                         or np.full(state.size, np.nan), dtype=np.complex128)
        if n is not None and mults.size != n:
            raise ParameterError(f"multipliers must hold {n} pairs [re, im], got "
                                 f"{mults.size}")
        energy = data.get("energy")
        return cls(state, period, mults, None if energy is None else float(energy))


def _positive(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ParameterError(f"{name} must be a number > 0, got {value!r}")
    v = float(value)
    if not (math.isfinite(v) and v > 0):
        raise ParameterError(f"{name} must be finite and > 0, got {value!r}")
    return v


def _state(name: str, value: Any, n: int | None = None) -> np.ndarray:
    try:
        y = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be an array of numbers, got {value!r}") from None
    if y.ndim != 1 or (n is not None and y.size != n) or y.size == 0:
        want = f"({n},)" if n is not None else "(n,)"
        raise ParameterError(f"{name} must have shape {want}, got {y.shape}")
    if not np.all(np.isfinite(y)):
        raise ParameterError(f"{name} must be finite, got {y.tolist()}")
    return y


def _integer(name: str, value: Any, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or \
            not lo <= int(value) <= hi:
        raise ParameterError(f"{name} must be an integer in [{lo}, {hi}], got {value!r}")
    return int(value)


# ---------------------------------------------------------------- the shooting map
@dataclass(frozen=True)
class _Shooter:
    """The segments' flows and Jacobians of one system (its tangent system built once)."""

    system: System
    tangent: System
    solver: Solver
    energy: Energy | None

    @classmethod
    def of(cls, system: System, solver: Solver | None, energy: Energy | None) -> _Shooter:
        if not isinstance(system, System):
            raise ParameterError(f"system must be an integrate.System, got "
                                 f"{type(system).__name__}")
        if solver is not None and not isinstance(solver, Solver):
            raise ParameterError(f"solver must be an integrate solver, got "
                                 f"{type(solver).__name__}")
        if energy is not None and not isinstance(energy, Energy):
            raise ParameterError(f"energy must be an orbits.Energy (its value and gradient), "
                                 f"got {type(energy).__name__}")
        return cls(system, tangent_system(system), solver or DEFAULT_SOLVER, energy)

    def segment(self, x: np.ndarray, h: float, lam_column: bool
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """(phi_h(x), Phi(h), d phi_h / d lambda or None)."""
        n = self.system.n
        x0 = np.concatenate([x, np.eye(n).reshape(-1)])
        nodes, weights = np.polynomial.legendre.leggauss(NODES)
        s = 0.5 * h * (nodes + 1.0)
        sol = solve(self.tangent, self.solver, x0, h, saveat=s if lam_column else None)
        if not sol.success:
            raise RunFailed(f"a shooting segment of {h:.6g} s from {x.tolist()} failed at "
                            f"t = {sol.t_final:.6g} s: {sol.message}")
        end, Phi = split_tangent(np.array(sol.y_final), n, n)
        col = None
        if lam_column:
            assert self.energy is not None
            acc = np.zeros(n)
            for w, xs in zip(weights, sol.y, strict=True):
                y, Q = split_tangent(np.array(xs), n, n)
                acc += w * np.linalg.solve(Q, self.energy.gradient(y))
            col = Phi @ (0.5 * h * acc)
        return end.copy(), Phi.copy(), col

    def field(self, y: np.ndarray) -> np.ndarray:
        return self.system(0.0, y)

    def monodromy(self, xs: np.ndarray, T: float) -> tuple[np.ndarray, float]:
        """The monodromy from xs[0] over T in len(xs) segments, and the residual."""
        m = xs.shape[0]
        M = np.eye(self.system.n)
        res = 0.0
        for i in range(m):
            end, Phi, _ = self.segment(xs[i], T / m, False)
            M = Phi @ M
            res = max(res, float(np.abs(end - xs[(i + 1) % m]).max()))
        return M, res


def _sorted(mults: np.ndarray) -> np.ndarray:
    return mults[np.lexsort((np.angle(mults), np.abs(mults)))]


def _initial_segments(shooter: _Shooter, y0: np.ndarray, T: float, m: int) -> np.ndarray:
    xs = [y0]
    for _ in range(m - 1):
        end, _, _ = shooter.segment(xs[-1], T / m, False)
        xs.append(end)
    return np.array(xs)


def _newton_step(J: np.ndarray, r: np.ndarray) -> np.ndarray:
    U, sv, Vt = np.linalg.svd(J)
    keep = sv > RANK_RTOL * sv[0]
    return -(Vt[keep].T @ ((U[:, keep].T @ r) / sv[keep]))


@dataclass(frozen=True)
class _Equations:
    """The shooting equations at one iterate, with Newton's matrix."""

    residual: np.ndarray      # all equations
    jacobian: np.ndarray      # d residual / d (x_0 .. x_{m-1}, T[, lambda])
    periodicity: float        # max abs of the matching residuals
    lam_scale: float          # T abs(grad H(x_0)): lambda times it is a displacement


def _equations(shooter: _Shooter, xs: np.ndarray, T: float, x_ref: np.ndarray,
               f_ref: np.ndarray, condition: Callable[[np.ndarray, float],
                                                      tuple[float, np.ndarray, float]] | None
               ) -> _Equations:
    """Residual and Jacobian; ``condition(x_0, T) -> (value, d/dx_0, d/dT)`` is the
    equation that picks the member of a Hamiltonian family (None without energy)."""
    m, n = xs.shape
    ham = shooter.energy is not None
    N = m * n + 1 + (1 if ham else 0)
    rows = m * n + 1 + (1 if ham else 0)
    J = np.zeros((rows, N))
    r = np.zeros(rows)
    h = T / m
    for i in range(m):
        end, Phi, col = shooter.segment(xs[i], h, ham)
        j = (i + 1) % m
        r[i * n:(i + 1) * n] = end - xs[j]
        J[i * n:(i + 1) * n, i * n:(i + 1) * n] += Phi
        J[i * n:(i + 1) * n, j * n:(j + 1) * n] -= np.eye(n)
        J[i * n:(i + 1) * n, m * n] = shooter.field(end) / m
        if col is not None:
            J[i * n:(i + 1) * n, m * n + 1] = col
    periodicity = float(np.abs(r[:m * n]).max())
    r[m * n] = f_ref @ (xs[0] - x_ref)
    J[m * n, :n] = f_ref
    lam_scale = 1.0
    if ham:
        assert shooter.energy is not None
        if condition is not None:  # else the caller's (the arclength condition)
            value, dx, dT = condition(xs[0], T)
            r[m * n + 1] = value
            J[m * n + 1, :n] = dx
            J[m * n + 1, m * n] = dT
        lam_scale = T * float(np.linalg.norm(shooter.energy.gradient(xs[0]))) or 1.0
    return _Equations(r, J, periodicity, lam_scale)


def periodic_orbit(system: System, state_guess: Any, period_guess: float, *,
                   energy: Energy | None = None, energy_level: float | None = None,
                   fix: str = "energy", segments: int = 1, tol: float = 1e-11,
                   max_iter: int = 20, solver: Solver | None = None) -> PeriodicOrbit:
    """The periodic orbit of ``system`` near ``state_guess`` with period near
    ``period_guess``, by multiple shooting and Newton's method (module docstring).

    Parameters
    ----------
    system : integrate.System
        Any autonomous system (the pendulum's is ``Model(params).system()``).
    state_guess : array_like (n,)
    period_guess : float
        [s], > 0.
    energy : Energy, optional
        The system's energy (``Energy.of_model(model)`` for the pendulum): the
        Hamiltonian case, with the unfolding. Without it the orbit is sought as an
        isolated one (a limit cycle), and ``PeriodicOrbit.energy`` is None.
    energy_level : float, optional
        With ``fix="energy"``: the energy of the member of the family sought [J,
        absolute]; default the energy of ``state_guess``.
    fix : {"energy", "period"}
        Which member of a Hamiltonian family: that of ``energy_level``, or that of
        period ``period_guess``.
    segments : int
        Shooting segments, 1 to :data:`MAX_SEGMENTS` (more for unstable orbits).
    tol : float
        Converged when the matching residuals are below ``tol`` (absolute, in the
        state's units) and the unfolding's drift below ``tol``; or when they stall
        below ``10 tol`` (the floor of the integration's own error) with the
        other equations' residuals and the drift below ``10 tol`` too.
    max_iter : int
        Newton iterations, 1 to :data:`MAX_ITER`.
    solver : integrate.Solver, optional
        Of the tangent runs; default :data:`DEFAULT_SOLVER`.

    Raises
    ------
    ParameterError
        Bad arguments (one line).
    RunFailed
        Newton did not converge in ``max_iter`` iterations, or a segment's run failed.

    Examples
    --------
    >>> from spatial_pendulum.model.compiled import Model
    >>> from spatial_pendulum.model.params import PendulumParams
    >>> import math
    >>> rods = dict(mass1=1.0, length1=1.0, mass2=1.0, length2=1.0)
    >>> model = Model(PendulumParams.uniform_rods(**rods, tilt=math.pi / 2, axis_angle=0.0))
    >>> y0, T = normal_mode_guess(model, 0, 0.01)
    >>> orbit = periodic_orbit(model.system(), y0, T, energy=Energy.of_model(model))
    >>> bool(orbit.residual < 1e-11), orbit.stable, round(orbit.period, 5)
    (True, True, 2.34452)
    """
    shooter = _Shooter.of(system, solver, energy)
    n = system.n
    y0 = _state("state_guess", state_guess, n)
    T = _positive("period_guess", period_guess)
    m = _integer("segments", segments, 1, MAX_SEGMENTS)
    max_iter = _integer("max_iter", max_iter, 1, MAX_ITER)
    tol = _positive("tol", tol)
    if fix not in ("energy", "period"):
        raise ParameterError(f"fix must be 'energy' or 'period', got {fix!r}")
    condition = None
    if energy is not None:
        if fix == "energy":
            level = energy.value(y0) if energy_level is None else float(energy_level)
            if not math.isfinite(level):
                raise ParameterError(f"energy_level must be finite, got {energy_level!r}")

            def condition(x0: np.ndarray, T: float) -> tuple[float, np.ndarray, float]:
                return energy.value(x0) - level, energy.gradient(x0), 0.0
        else:
            T_fixed = T

            def condition(x0: np.ndarray, T: float) -> tuple[float, np.ndarray, float]:
                return T - T_fixed, np.zeros(n), 1.0
    elif energy_level is not None:
        raise ParameterError("energy_level needs energy (the system's Energy)")
    xs = _initial_segments(shooter, y0, T, m)
    return _correct(shooter, xs, T, condition, tol, max_iter).orbit


@dataclass(frozen=True)
class Solved:
    """A converged shooting: the orbit, its segment starts and period, and the
    Jacobian of the matching and phase equations there (rows m n + 1), whose null
    space is the family's tangent."""

    orbit: PeriodicOrbit
    xs: np.ndarray
    T: float
    jacobian: np.ndarray
    iterations: int


def _correct(shooter: _Shooter, xs: np.ndarray, T: float,
             condition: Callable[[np.ndarray, float], tuple[float, np.ndarray, float]] | None,
             tol: float, max_iter: int,
             extra: Callable[[np.ndarray], tuple[float, np.ndarray]] | None = None,
             x_ref: np.ndarray | None = None) -> Solved:
    """Newton on the shooting equations from (xs, T); ``extra(z) -> (value, gradient)``
    is one more equation in the unknowns z = (xs, T, lambda) (the pseudo-arclength
    condition of a continuation), which replaces ``condition``."""
    m, n = xs.shape
    x_ref = xs[0].copy() if x_ref is None else np.array(x_ref, dtype=np.float64)
    f_ref = shooter.field(x_ref)
    if not float(np.abs(f_ref).max()) > EQUILIBRIUM_SPEED:
        raise ParameterError(f"the state guess {x_ref.tolist()} is an equilibrium (the "
                             f"field vanishes): start a periodic orbit away from it")
    speed = float(np.linalg.norm(f_ref))
    f_ref = f_ref / speed
    ham = shooter.energy is not None
    lam = math.inf if ham else 0.0
    previous = math.inf
    for it in range(1, max_iter + 1):
        eq = _equations(shooter, xs, T, x_ref, f_ref, condition)
        r, J = eq.residual, eq.jacobian
        if extra is not None:
            z = np.concatenate([xs.reshape(-1), [T], [0.0] if ham else []])
            value, grad = extra(z)
            r = r.copy()
            J = J.copy()
            if ham:  # the arclength condition replaces the member's condition
                r[-1], J[-1] = value, grad
            else:
                r, J = np.append(r, value), np.vstack([J, grad])
        step = _newton_step(J, r)
        if ham:
            lam = abs(float(step[m * n + 1]))
        converged = (eq.periodicity <= tol and lam * eq.lam_scale <= tol
                     and float(np.abs(r).max()) <= tol * 10)
        # the floor of the flow's own error: Newton stalls within 10 tol; the
        # other equations (phase, energy or arclength) and the unfolding's drift
        # must hold to 10 tol too, or a stall of the matching alone is accepted
        stalled = (eq.periodicity <= 10 * tol and eq.periodicity > 0.5 * previous
                   and float(np.abs(r[m * n:]).max()) <= 10 * tol
                   and lam * eq.lam_scale <= 10 * tol)
        previous = eq.periodicity
        if converged or stalled:
            if np.linalg.norm(shooter.field(xs[0])) < 1e-6 * speed:
                raise RunFailed(f"the shooting converged to an equilibrium "
                                f"({xs[0].tolist()}), not a periodic orbit: start closer "
                                f"to the orbit (continue its family to this energy)")
            return Solved(_orbit(shooter, xs, T, eq.periodicity, lam, it), xs, T,
                          eq.jacobian[:m * n + 1], it)
        xs = xs + step[:m * n].reshape(m, n)
        T = T + float(step[m * n])
        if not (T > 0 and math.isfinite(T) and np.all(np.isfinite(xs))):
            raise RunFailed(f"the shooting diverged after {it} Newton iterations "
                            f"(period {T:.6g} s)")
    raise RunFailed(f"the shooting did not converge in {max_iter} Newton iterations: "
                    f"periodicity residual {eq.periodicity:.3g} (tol {tol:g}), period "
                    f"{T:.6g} s; try a closer guess, more segments or a larger max_iter")


def _orbit(shooter: _Shooter, xs: np.ndarray, T: float, residual: float, lam: float,
           iterations: int) -> PeriodicOrbit:
    M, _ = shooter.monodromy(xs, T)
    mults = _sorted(np.linalg.eigvals(M))
    energy = None if shooter.energy is None else float(shooter.energy.value(xs[0]))
    return PeriodicOrbit(xs[0], float(T), mults, energy, residual,
                         0.0 if shooter.energy is None else lam, iterations, monodromy=M)


# ---------------------------------------------------------------- starting guesses
def normal_mode_guess(model: Model, mode: int, energy: float, *,
                      equilibrium: Any = None) -> tuple[np.ndarray, float]:
    """A start on normal mode ``mode`` of an equilibrium at ``energy`` J above it.

    The linear oscillation ``dq = a v cos(omega t)`` (v the M-orthonormal mode
    shape of :func:`spatial_pendulum.analysis.linear.linearize`) has energy
    ``omega^2 a^2 / 2``: the state at its turning point ``(q* + a v, 0)`` with
    ``a = sqrt(2 energy) / omega``, and the period ``2 pi / omega``.

    Returns
    -------
    (state, period)
    """
    from spatial_pendulum.analysis.linear import linearize

    lin = linearize(model, equilibrium)
    k = _integer("mode", mode, 0, lin.mode_shapes.shape[1] - 1)
    if lin.kinds[k] != "oscillatory":
        raise ParameterError(f"mode {k} of the equilibrium is {lin.kinds[k]}, not "
                             f"oscillatory: it has no periodic orbits nearby")
    dE = _positive("energy", energy)
    omega = float(lin.frequencies[k])
    a = math.sqrt(2.0 * dE) / omega
    y = lin.equilibrium.y.copy()
    y[:2] += a * lin.mode_shapes[:, k]
    return y, 2.0 * math.pi / omega


def section_guess(section: Any, orbit: int = 0) -> tuple[np.ndarray, float]:
    """A start from a Poincare section's near-fixed point: of the crossings of
    orbit ``orbit`` of ``section`` (a :class:`~spatial_pendulum.chaos.PoincareSection`),
    the pair of consecutive crossings closest to each other; the state at the first
    and the time between them.

    An orbit started near a fixed point of the section map returns close to itself
    on the next crossing: run the section from a guess at the island's centre.
    """
    t = np.asarray(section.t)[np.asarray(section.orbit) == orbit]
    y = np.asarray(section.of_orbit(orbit))
    if t.size < 2:
        raise ParameterError(f"orbit {orbit} of the section has {t.size} crossings; a fixed "
                             f"point needs at least 2 (a longer t_total)")
    d = np.abs(y[1:] - y[:-1]).max(axis=1)
    i = int(np.argmin(d))
    return y[i].copy(), float(t[i + 1] - t[i])
