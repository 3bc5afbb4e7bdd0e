"""Exact solutions for a vertical fixed axis: Routh reduction to quadratures.

With a vertical fixed axis (tilt = 0, or 180 degrees: the axis upside down,
gravity reversed along it) the coordinate theta is cyclic, so besides the energy
E the momentum p_theta is conserved, and the motion reduces to one degree of freedom
(derivation in ``docs/exact.md``). With the entries of the project's mass matrix
M(phi) = [[A(phi), B(phi)], [B(phi), C]] (``_equations.mass_matrix``),

    p_theta = A theta_dot + B phi_dot,
    E = p_theta^2 / (2 A) + D phi_dot^2 / 2 + V(phi),      D = C - B^2 / A,
    phi_dot^2 = f(phi) = 2 (E - U(phi)) / D(phi),         U = V + p_theta^2 / (2 A),
    theta_dot = (p_theta - B phi_dot) / A.

U is the effective potential. The motion of phi is a libration between two
turning points a < b (simple zeros of f), a rotation (f > 0 on the whole circle),
an equilibrium (phi at a critical point of U at rest in phi; with p_theta != 0 a
steady rotation of theta) or a separatrix (E at a maximum of U: infinite period,
refused with :class:`SeparatrixError`).

Quadrature. For a libration, phi = m + r sin u (m = (a+b)/2, r = (b-a)/2) turns
T = 2 int_a^b dphi / sqrt(f) into

    T = int_0^{2 pi} w(u) du,      w(u) = 1 / sqrt(h(phi(u))),
    h(phi) = f(phi) / ((phi - a)(b - phi)),

with h smooth and positive on [a, b]: the endpoint singularities are gone, and
u runs once around the circle per period (u increases with t; phi_dot = r cos u
/ w). The integrand is smooth and 2 pi-periodic, so the trapezoidal rule -- the
mean of the discrete Fourier transform -- converges exponentially. A rotation
uses phi = phi_c + s psi(u), s = sign(phi_dot), with psi a circle map that
clusters the nodes at the highest maximum phi_c of U (see :func:`_rotation`),
and w = psi'(u) / sqrt(f). In both cases the advance of theta per period is the
integral of

    dtheta/du = (p_theta / A) w - (B / A) dphi/du

over a period, and the Fourier series of w and dtheta/du, integrated term by
term, give t(u) and theta(u) everywhere; phi(t) and theta(t) on a time grid
follow by inverting the monotone t(u) (safeguarded Newton).

The effective force is taken from the generated equations: at phi_dot = 0 and
theta_dot = p_theta / A, dU/dphi = -(B theta_ddot + C phi_ddot). E - U(phi) is
never a difference of energies: A and V are polynomials in cos(phi), so
U(y) - U(x) = Q (cos y - cos x) with a divided difference Q that involves no
cancellation and cos y - cos x = -2 sin((y - x)/2) sin((y + x)/2), with the
angles next to a multiple of pi held exactly and reduced against a two-part pi
(see :class:`Reduction`). E - U is then formed from a point where it is known
exactly (phi0, a turning point, a maximum of U) to a few ulps relative, at the
turning points, at small amplitudes and next to the separatrix alike.
Everything is numeric and compiled; no sympy at run time. Both inertia models
work (the parameter vector carries the effective moments).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Literal

import numba as nb
import numpy as np
from scipy.optimize import brentq

from spatial_pendulum.errors import ParameterError, SolverError, SpatialPendulumError
from spatial_pendulum.model import _equations as _eq
from spatial_pendulum.model.compiled import Model
from spatial_pendulum.model.compiled import mass_matrix as _mass
from spatial_pendulum.model.compiled import potential as _potential
from spatial_pendulum.model.compiled import rhs as _rhs
from spatial_pendulum.model.params import PendulumParams

Motion = Literal["libration", "rotation", "equilibrium"]


#: Samples of U' on the circle used to bracket the critical points of U. U is a
#: ratio of trigonometric polynomials of degree <= 2, so 1024 points resolve it.
CRITICAL_GRID = 1024
#: E closer than this (relative to the range of U) to a maximum of U that bounds
#: the motion is the separatrix: the period, which grows like -log(distance),
#: cannot be resolved in double precision closer than that.
SEPARATRIX_RTOL = 1e-14
#: A state at rest in phi whose |U'| is below this (relative to max |U'|) is an
#: equilibrium (the rounding of U' at an exact critical point is ~1e-16).
EQUILIBRIUM_RTOL = 1e-12
#: A state whose turning point lies closer than this [rad] (E - U(phi0) below
#: abs(U'(phi0)) times it) is at that turning point. The turning points are
#: bracketed by float offsets of up to 2 pi from a maximum of U, rounded to 4.4e-16
#: (half an ulp of 2 pi), so a zero within a few of those of phi0 cannot be
#: bracketed from phi0; and taking phi0 as the turning point (E - U(phi0) set to 0)
#: changes the energy by at most abs(U') times this, as a change of phi0 by a few
#: ulps would: the period changes linearly with it, by ~1e-15 relative.
TURNING_ATOL = 8 * 4.4e-16
#: Fourier modes: start, cap; converged when the modes in the upper half of the
#: spectrum fall below SPECTRAL_TOL relative to the largest one, or when the
#: period changes by less than PERIOD_RTOL on doubling.
N_START = 128
N_MAX = 1 << 20
SPECTRAL_TOL = 1e-13
PERIOD_RTOL = 4 * np.finfo(float).eps


class SeparatrixError(SpatialPendulumError, ValueError):
    """The motion lies on a separatrix: its period is infinite."""


@nb.njit(cache=True)
def _reduced_terms(phis, p, p_theta, out):
    """Rows (A, B, C, V, U, U') at every phi (see the module docstring)."""
    y = np.zeros(4)
    acc = np.empty(4)
    for i in range(phis.size):
        phi = phis[i]
        a, b, c = _mass(phi, p)
        y[0] = 0.0
        y[1] = phi
        y[2] = 0.0
        y[3] = 0.0
        v = _potential(y, p)
        w = p_theta / a
        y[2] = w
        _rhs(0.0, y, p, acc)
        out[i, 0] = a
        out[i, 1] = b
        out[i, 2] = c
        out[i, 3] = v
        out[i, 4] = v + 0.5 * p_theta * w
        out[i, 5] = -(b * acc[2] + c * acc[3])


def _is_vertical(params: PendulumParams) -> bool:
    """Tell whether the fixed axis is vertical, so that theta is cyclic.

    Upright (tilt = 0) or upside down (tilt = 180 degrees, gravity along the axis
    reversed).
    """
    return params.tilt == 0.0 or params.tilt == math.pi


def _require_reducible(params: PendulumParams) -> None:
    if not (_is_vertical(params) or params.g == 0.0):
        raise ParameterError(
            "exact solutions need a vertical fixed axis (model.tilt = 0 or 180 degrees, got "
            f"{math.degrees(params.tilt):.6g} degrees): with a tilted axis gravity turns "
            "theta, p_theta is not conserved and the motion does not reduce to quadratures"
        )


def _reducible_vector(params: PendulumParams) -> np.ndarray:
    """Return the parameter vector, with sin(tilt) = 0 exactly for tilt = 180 degrees.

    The float sin(pi) = 1.2e-16 would leave a spurious torque of order 1e-15 N m on
    theta; the axis is exactly vertical.
    """
    pv = np.array(params.vector, dtype=np.float64)
    if params.tilt == math.pi:
        pv[_eq.PARAMETERS.index("sin_tau")] = 0.0
    return pv


#: pi to 64 digits as an exact rational: angles that must keep their distance from
#: a multiple of pi (turning points and maxima of U next to the inverted position)
#: are held as Fractions and reduced against it (see :func:`_reduce`).
_PI_Q = Fraction("3.141592653589793238462643383279502884197169399375105820974944592308")
#: pi - fl(pi), the second part of a two-part pi for reductions of floats.
_PI_LO = float(_PI_Q - Fraction(math.pi))


def _reduce(q: Fraction) -> tuple[int, float]:
    """(n, r) with q = n pi + r, |r| <= pi/2, r rounded once."""
    n = round(q / _PI_Q)
    return n, float(q - n * _PI_Q)


def _sin_q(q: Fraction) -> float:
    n, r = _reduce(q)
    return -math.sin(r) if n % 2 else math.sin(r)


def _cos_q(q: Fraction) -> float:
    n, r = _reduce(q)
    return -math.cos(r) if n % 2 else math.cos(r)


def _sin_shift(n: int, r: float, h: np.ndarray) -> np.ndarray:
    """Return sin(n pi + r + h) to a few ulps relative, for abs(r) <= pi/2, abs(h) <= pi.

    r + h is reduced again by a two-part pi, with the rounding error of the sum kept
    (two-sum), so that no cancellation against a multiple of pi is lost.
    """
    s = r + h
    z = s - r
    e = (r - (s - z)) + (h - z)
    j = np.rint(s / math.pi)  # |j| <= 2: j * pi exact, s - j * pi exact (Sterbenz)
    t = ((s - j * math.pi) + e) - j * _PI_LO
    odd = (j.astype(np.int64) + n) % 2 == 1
    st = np.sin(t)
    return np.where(odd, -st, st)


@dataclass(frozen=True)
class Reduction:
    """The Routh-reduced one-degree-of-freedom system for a given p_theta.

    Parameters
    ----------
    params : PendulumParams
        With a vertical axis (tilt = 0 or 180 degrees) or g = 0, else
        :class:`ParameterError`.
    p_theta : float
        The conserved momentum [kg m^2/s].

    Notes
    -----
    A, B, V depend on phi through c = cos(phi) only, A = a0 + a1 c + a2 c^2 and
    V = v0 - k c (docs/exact.md, 1.1); a1, a2 and k are computed from the
    parameters and checked against the generated A(phi) and V(phi). Then
    U(phi2) - U(phi1) = Q (c2 - c1) with the divided difference
    Q = -k - p_theta^2 (a1 + a2 (c1 + c2)) / (2 A1 A2) (:meth:`divided_difference`),
    and c2 - c1 = -2 sin((phi2 - phi1)/2) sin((phi2 + phi1)/2) keeps its relative
    accuracy when both angles are close (to each other, or to a multiple of pi).
    """

    params: PendulumParams
    p_theta: float
    _p: np.ndarray = field(init=False, repr=False, compare=False)
    _coef: tuple[float, float, float] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        _require_reducible(self.params)
        object.__setattr__(self, "p_theta", float(self.p_theta))
        object.__setattr__(self, "_p", _reducible_vector(self.params))
        # the coefficients from the parameters (docs/exact.md, 1.1), each a product
        # correct to a few ulps: read off the generated A as differences of its
        # values they would carry its rounding, ~eps max|A|, which is large against
        # a1 when cos(alpha) is small
        p = self._p
        ca, M2, xi2 = p[_eq.IDX_cos_alpha], p[_eq.IDX_M2], p[_eq.IDX_xi2]
        a1 = 2.0 * M2 * p[_eq.IDX_L1] * xi2 * ca
        a2 = (1.0 - ca * ca) * (p[_eq.IDX_J_x2] - p[_eq.IDX_J_y2] - M2 * xi2 * xi2)
        k = p[_eq.IDX_g] * M2 * xi2 * p[_eq.IDX_sin_alpha] * p[_eq.IDX_cos_tau]
        object.__setattr__(self, "_coef", (float(a1), float(a2), float(k)))
        # ... checked against the generated A, B, V (the form a0 + a1 c + a2 c^2,
        # b0 + b1 c, v0 - k c of their dependence on c = cos(phi))
        x = np.array([0.0, 1.0, 2.5, math.pi])
        T = self.terms(x)
        c = np.cos(x)
        A, B, _ = self.entries(c, np.sin(x))
        dV = T[1:, 3] - T[0, 3] + k * (c[1:] - c[0])
        scale = float(np.abs(T[:, :4]).max())
        if max(np.abs(A - T[:, 0]).max(), np.abs(B - T[:, 1]).max(),
               np.abs(dV).max()) > 1e-13 * scale:  # pragma: no cover
            raise SolverError("the generated A(phi), B(phi), V(phi) are not the "
                              "polynomials in cos(phi) of docs/exact.md (please report)")

    def terms(self, phi: np.ndarray | float) -> np.ndarray:
        """Columns A, B, C [kg m^2], V, U [J], dU/dphi [J/rad], shape (n, 6)."""
        phis = np.ascontiguousarray(np.atleast_1d(np.asarray(phi, dtype=np.float64)).ravel())
        out = np.empty((phis.size, 6))
        _reduced_terms(phis, self._p, self.p_theta, out)
        return out

    def effective_potential(self, phi: np.ndarray | float) -> np.ndarray:
        """U(phi) = V(phi) + p_theta^2 / (2 A(phi)) [J]."""
        return self.terms(phi)[:, 4]

    def phi_dot_squared(self, phi: np.ndarray | float, energy: float) -> np.ndarray:
        """f(phi) = 2 (E - U(phi)) / (C - B^2 / A) [rad^2/s^2]."""
        T = self.terms(phi)
        return 2.0 * (energy - T[:, 4]) / (T[:, 2] - T[:, 1] ** 2 / T[:, 0])

    def entries(self, c, s):
        """Return A, B, C [kg m^2] from c = cos(phi) and s = sin(phi).

        A as a sum of non-negative terms (docs/exact.md, 1.1, regrouped),

            A = J_G1 + M1 xi1^2 + M2 (L1 + xi2 cos(alpha) c)^2 + M2 xi2^2 s^2
                + J_z2 cos^2(alpha) + sin^2(alpha) (J_x2 c^2 + J_y2 s^2),

        is correct to a few ulps where the generated polynomial, whose terms cancel
        when A is small, is not.
        """
        p = self._p
        ca, M2, xi2, L1 = p[_eq.IDX_cos_alpha], p[_eq.IDX_M2], p[_eq.IDX_xi2], p[_eq.IDX_L1]
        sa2 = 1.0 - ca * ca  # as in the generated code
        s2 = s * s
        lever = L1 + xi2 * ca * c
        A = (p[_eq.IDX_J_G1] + p[_eq.IDX_M1] * p[_eq.IDX_xi1] ** 2 + M2 * lever * lever
             + M2 * xi2 * xi2 * s2 + p[_eq.IDX_J_z2] * ca * ca
             + sa2 * (p[_eq.IDX_J_x2] * c * c + p[_eq.IDX_J_y2] * s2))
        C = p[_eq.IDX_J_z2] + M2 * xi2 * xi2
        B = C * ca + M2 * L1 * xi2 * c
        return A, B, C

    def divided_difference(self, c1, c2, A1, A2):
        """Q = (U2 - U1) / (c2 - c1) [J] for c = cos(phi) and A = A(phi) at two angles."""
        a1, a2, k = self._coef
        P = self.p_theta
        return -k - (P * P) * (a1 + a2 * (c1 + c2)) / (2.0 * A1 * A2)

    def gap(self, x: Fraction, g_x: float, y: Fraction) -> float:
        """Return E - U(y) from E - U(x) = g_x, for exact angles x, y [rad].

        Without the cancellation of U(y) - U(x) formed as a difference.
        """
        dc = -2.0 * _sin_q((y - x) / 2) * _sin_q((y + x) / 2)
        cx, cy = _cos_q(x), _cos_q(y)
        Ax = self.entries(cx, _sin_q(x))[0]
        Ay = self.entries(cy, _sin_q(y))[0]
        return g_x - float(self.divided_difference(cx, cy, Ax, Ay)) * dc

    def gap_at_offsets(self, x: Fraction, g_x: float, d: np.ndarray):
        """Return E - U(x + d) from E - U(x) = g_x, and A, B, C at x + d.

        For the exact angle x and float offsets abs(d) <= pi (never formed by
        subtracting angles).
        """
        n, r = _reduce(x)
        dc = -2.0 * np.sin(0.5 * d) * _sin_shift(n, r, 0.5 * d)
        c = np.cos(r + d)
        if n % 2:
            c = -c
        A, B, C = self.entries(c, _sin_shift(n, r, d))
        cx = _cos_q(x)
        Ax = self.entries(cx, _sin_q(x))[0]
        return g_x - self.divided_difference(cx, c, Ax, A) * dc, A, B, C


@dataclass(frozen=True)
class _Series:
    """Real Fourier series on sigma in [0, 2 pi): values and running integral."""

    coef: np.ndarray  # complex, k = 0 .. K (rfft / N, Nyquist dropped)

    @classmethod
    def from_samples(cls, values: np.ndarray) -> _Series:
        n = values.size
        c = np.fft.rfft(values) / n
        c[1:] *= 2.0
        if n % 2 == 0:
            c = c[:-1]  # the Nyquist mode: no well-defined integral; negligible
        c.flags.writeable = False
        return cls(c)

    @property
    def mean(self) -> float:
        return float(self.coef[0].real)

    def tail(self) -> float:
        """Largest |coefficient| in the upper half of the spectrum, relative."""
        a = np.abs(self.coef)
        big = a.max()
        return float(a[a.size // 2:].max() / big) if big > 0 else 0.0

    def _modes(self, sigma: np.ndarray, integral: bool) -> np.ndarray:
        k = np.arange(1, self.coef.size)
        out = np.empty(sigma.size)
        step = max(1, (1 << 21) // max(1, k.size))
        for i in range(0, sigma.size, step):
            s = sigma[i:i + step]
            e = np.exp(1j * np.outer(s, k))
            if integral:
                out[i:i + step] = ((e - 1.0) @ (self.coef[1:] / (1j * k))).real
            else:
                out[i:i + step] = (e @ self.coef[1:]).real
        return out

    def __call__(self, sigma: np.ndarray) -> np.ndarray:
        return self.mean + self._modes(sigma, False)

    def integral(self, sigma: np.ndarray) -> np.ndarray:
        """int_0^sigma of the series (sigma may exceed 2 pi)."""
        return self.mean * sigma + self._modes(sigma, True)


@dataclass(frozen=True)
class Orbit:
    """The exact motion through one initial state of a pendulum with a vertical axis.

    Attributes
    ----------
    params : PendulumParams
    y0 : tuple of 4 floats
        Initial (theta, phi, theta_dot, phi_dot) [rad, rad/s].
    energy, p_theta : float
        The conserved energy [J] and momentum [kg m^2/s].
    motion : {"libration", "rotation", "equilibrium"}
    period : float or None
        Period of phi [s]; None for an equilibrium.
    phi_turning_points : tuple of 2 floats or None
        (a, b) of a libration [rad]; (phi0, phi0) at an equilibrium; None for a
        rotation.
    theta_advance : float or None
        Change of theta over one period [rad]; None for an equilibrium.
    direction : int
        Sign of phi_dot of a rotation, 0 otherwise.
    stable : bool or None
        For an equilibrium: whether U has a minimum there (None if U is flat).
    modes : int
        Samples of the quadrature (0 for an equilibrium).
    """

    params: PendulumParams
    y0: tuple[float, float, float, float]
    energy: float
    p_theta: float
    motion: Motion
    period: float | None
    phi_turning_points: tuple[float, float] | None
    theta_advance: float | None
    direction: int
    stable: bool | None
    modes: int
    _w: _Series | None = field(default=None, repr=False, compare=False)
    _dtheta: _Series | None = field(default=None, repr=False, compare=False)
    _sigma0: float = field(default=0.0, repr=False, compare=False)
    _u_start: float = field(default=0.0, repr=False, compare=False)
    _map: tuple[float, float] = field(default=(0.0, 1.0), repr=False, compare=False)

    @property
    def mean_theta_rate(self) -> float:
        """Average theta_dot [rad/s]: theta_advance / period (theta_dot at an equilibrium)."""
        if self.motion == "equilibrium":
            return float(self.y0[2])
        assert self.theta_advance is not None and self.period is not None
        return self.theta_advance / self.period

    def _phi(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """phi(u) and dphi/du."""
        if self.motion == "libration":
            m, r = self._map
            return m + r * np.sin(u), r * np.cos(u)
        phi_c, kappa = self._map
        psi, dpsi = _circle_map(u, kappa)
        s = float(self.direction)
        return phi_c + s * psi, s * dpsi

    def state(self, t: np.ndarray | float) -> np.ndarray:
        """Return the exact state (theta, phi, theta_dot, phi_dot) at times ``t`` [s].

        Returns an array of shape (n, 4) (times may be negative or unordered).
        """
        t = np.atleast_1d(np.asarray(t, dtype=np.float64)).ravel()
        if not np.all(np.isfinite(t)):
            raise SolverError("times must be finite")
        th0, ph0, thd0, _ = self.y0
        out = np.empty((t.size, 4))
        if self.motion == "equilibrium":
            out[:, 0] = th0 + thd0 * t
            out[:, 1] = ph0
            out[:, 2] = thd0
            out[:, 3] = 0.0
            return out
        w, dth = self._w, self._dtheta
        assert w is not None and dth is not None and self.period is not None
        T = self.period
        s0 = np.array([self._sigma0])
        tau = t + w.integral(s0)[0]  # F(sigma) = tau, F = int_0^sigma w
        n = np.floor(tau / T)
        rem = tau - n * T
        sig = _invert(w, rem, T)
        sigma = sig + 2.0 * math.pi * n
        u = sigma + self._u_start
        phi, dphi_du = self._phi(u)
        wu = w(sig)
        phi_dot = dphi_du / wu
        theta = th0 + n * (self.theta_advance or 0.0) + dth.integral(sig) - dth.integral(s0)[0]
        red = Reduction(self.params, self.p_theta)
        terms = red.terms(phi)
        out[:, 0] = theta
        out[:, 1] = phi
        out[:, 2] = (self.p_theta - terms[:, 1] * phi_dot) / terms[:, 0]
        out[:, 3] = phi_dot
        return out

    def trajectory(self, t: np.ndarray):  # -> Trajectory
        """Return the exact solution on the increasing times ``t`` as a Trajectory.

        A :class:`~spatial_pendulum.simulation.trajectory.Trajectory` with method
        "exact".
        """
        from spatial_pendulum.model.compiled import evaluate_invariants
        from spatial_pendulum.simulation.trajectory import Trajectory

        t = np.ascontiguousarray(np.asarray(t, dtype=np.float64).ravel())
        y = np.ascontiguousarray(self.state(t))
        p = _reducible_vector(self.params)
        E, P = evaluate_invariants(y, p)
        return Trajectory(t=t, y=y, energy=E, p_theta=P, status=0,
                          message="Exact solution (reduction to quadratures).",
                          method="exact", nfev=0, nsteps=0, nrejected=0,
                          params=self.params,
                          settings={"method": "exact", "modes": self.modes})

    def summary(self) -> dict[str, object]:
        """Return the JSON record of the ``exact`` command (without normal modes)."""
        return {
            "motion": self.motion,
            "period": self.period,
            "phi_turning_points": (list(self.phi_turning_points)
                                   if self.phi_turning_points is not None else None),
            "theta_advance_per_period": self.theta_advance,
        }


def _invert(w: _Series, target: np.ndarray, T: float) -> np.ndarray:
    """Sigma in [0, 2 pi] with int_0^sigma w = target in [0, T): safeguarded Newton."""
    lo = np.zeros(target.size)
    hi = np.full(target.size, 2.0 * math.pi)
    sig = 2.0 * math.pi * target / T
    for _ in range(100):
        F = w.integral(sig) - target
        lo = np.where(F <= 0, sig, lo)
        hi = np.where(F > 0, sig, hi)
        new = sig - F / w(sig)
        bad = ~((new > lo) & (new < hi))
        new = np.where(bad, 0.5 * (lo + hi), new)
        step = np.abs(new - sig)
        sig = new
        if np.all(step <= 4e-16 * (1.0 + np.abs(sig))):
            break
    return sig


def orbit(system: Model | PendulumParams, y0: Sequence[float] | np.ndarray) -> Orbit:
    """Compute the exact orbit through ``y0`` by reduction to quadratures.

    Parameters
    ----------
    system : Model or PendulumParams
        With a vertical axis, tilt = 0 or 180 degrees (or g = 0); otherwise
        :class:`ParameterError`.
    y0 : array_like, shape (4,)
        Initial (theta, phi, theta_dot, phi_dot) [rad, rad/s].

    Returns
    -------
    Orbit

    Raises
    ------
    SeparatrixError
        If E lies within SEPARATRIX_RTOL of a maximum of U that bounds the
        motion: the period is infinite.

    Notes
    -----
    E - U(phi) is never formed by subtracting energies, which would lose all
    relative accuracy at small amplitudes, near turning points and near the
    separatrix: G(phi) = G(x) - Q (cos phi - cos x) from a point x where G is known
    (G(phi0) = D(phi0) phi_dot0^2 / 2 exactly; 0 at a turning point), with
    cos phi - cos x from sine products of exact half sums and differences (see
    :class:`Reduction`). The turning points and the maxima of U next to a multiple
    of pi are held as exact offsets from it (Fractions), so that a turning point
    1e-6 from the inverted position keeps its distance from it to a few ulps.
    Inside the quadrature G is taken from the nearer turning point (or from the
    highest maximum of U for a rotation) at offsets computed from the node index.

    Examples
    --------
    >>> import math
    >>> from spatial_pendulum.model.params import PendulumParams
    >>> params = PendulumParams.uniform_rods(mass1=1, length1=1, mass2=1, length2=1)
    >>> o = orbit(params, [0.0, math.pi / 3, 0.0, 0.0])
    >>> o.motion, [round(v, 12) for v in o.phi_turning_points]
    ('libration', [-1.047197551197, 1.047197551197])
    """
    params = system.params if isinstance(system, Model) else system
    if not isinstance(params, PendulumParams):
        raise TypeError(f"system must be a Model or PendulumParams, got {type(system).__name__}")
    _require_reducible(params)
    try:
        y = np.array(y0, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise SolverError(f"y0 must be 4 numbers (theta, phi, theta_dot, phi_dot), got {y0!r}") \
            from exc
    if y.size != 4 or not np.all(np.isfinite(y)):
        raise SolverError(f"y0 must be 4 finite numbers (theta, phi, theta_dot, phi_dot), "
                          f"got {y0!r}")
    y = np.ascontiguousarray(y)
    pv = _reducible_vector(params)
    E = float(_eq.energy(y, pv))
    P = float(_eq.p_theta(y, pv))
    red = Reduction(params, P)
    th0, ph0, thd0, phd0 = (float(v) for v in y)
    y0t = (th0, ph0, thd0, phd0)
    q0 = Fraction(ph0)
    dU0 = float(red.terms(ph0)[0, 5])
    A0, B0, C0 = red.entries(math.cos(ph0), math.sin(ph0))
    G0 = 0.5 * (C0 - B0 * B0 / A0) * phd0 * phd0  # E - U(phi0), exactly >= 0
    if G0 <= abs(dU0) * TURNING_ATOL:  # at a turning point to rounding (phi_dot ~ 1e-9)
        G0 = 0.0

    def dU(phi: float) -> float:
        return float(red.terms(phi)[0, 5])

    def G(q: Fraction) -> float:
        return red.gap(q0, G0, q)

    grid = ph0 + 2.0 * math.pi * np.arange(CRITICAL_GRID + 1) / CRITICAL_GRID
    Tg = red.terms(grid)
    Ug, dUg = Tg[:, 4], Tg[:, 5]
    du_scale = float(np.abs(dUg).max())
    u_range = float(Ug.max() - Ug.min())
    flat = du_scale <= 1e-14 * max(1.0, float(np.abs(Ug).max()))
    base = dict(params=params, y0=y0t, energy=E, p_theta=P)
    if phd0 == 0.0 and (flat or abs(dU0) <= EQUILIBRIUM_RTOL * du_scale):
        stable = None if flat else _second_derivative(dU, ph0) > 0
        return Orbit(**base, motion="equilibrium", period=None,  # type: ignore[arg-type]
                     phi_turning_points=(ph0, ph0), theta_advance=None, direction=0,
                     stable=stable, modes=0)

    # maxima and minima of U on (phi0, phi0 + 2 pi), in increasing order, as exact
    # angles: U depends on cos(phi) only, so every multiple of pi is a critical point,
    # and a root found next to one is that multiple (held exactly, not as its float)
    maxima: list[Fraction] = []
    minima: list[Fraction] = []
    if not flat:
        for j in range(CRITICAL_GRID):
            d0, d1 = dUg[j], dUg[j + 1]
            if (d0 > 0 and d1 <= 0) or (d0 < 0 and d1 >= 0):
                c = (float(grid[j + 1]) if d1 == 0 else
                     brentq(dU, grid[j], grid[j + 1], xtol=1e-17, rtol=8.9e-16, maxiter=200))
                if ph0 < c < ph0 + 2 * math.pi:
                    n = round(c / math.pi)
                    cq = n * _PI_Q if abs(c - n * math.pi) <= _SNAP else Fraction(c)
                    (maxima if d0 > 0 else minima).append(cq)
    G_max = [G(c) for c in maxima]
    sep = SEPARATRIX_RTOL * u_range
    two_pi = 2 * _PI_Q

    def bound(side: int) -> Fraction | None:
        """Return the turning point on one side of phi0 (+1 right, -1 left), or None."""
        order = range(len(maxima)) if side > 0 else range(len(maxima) - 1, -1, -1)
        for i in order:
            if G_max[i] <= sep:
                c = maxima[i] if side > 0 else maxima[i] - two_pi
                if abs(G_max[i]) <= sep:
                    raise SeparatrixError(
                        f"the motion from y0 = {list(y0t)!r} lies on a separatrix: its energy "
                        f"{E!r} J equals (to {SEPARATRIX_RTOL:g} of the range of U) the maximum "
                        f"of the effective potential U at phi = {float(c)!r} rad, which the "
                        "motion approaches without ever reaching it: the period is infinite"
                    )
                if G0 == 0.0 and side * dU0 > 0:
                    return q0  # phi0 itself is this turning point
                # bracket [x, c] with x the lowest minimum of U between phi0 and c
                # (phi0 if there is none): G(x) > 0, and G has no other zero between
                # phi0 and c, since every other maximum there has G > sep
                inside = [mn for mn in minima if (mn < maxima[i] if side > 0 else
                                                  mn > maxima[i])]
                x = q0
                if inside:
                    G_in = [G(mn) for mn in inside]
                    k = int(np.argmax(G_in))
                    if G_in[k] > G0:
                        x = inside[k] if side > 0 else inside[k] - two_pi
                # E - U from whichever of phi0 and c has the smaller gap: its error is
                # ~eps times that gap (small at phi0 for small amplitudes, at c near
                # the separatrix)
                ref, g_ref = (q0, G0) if G0 <= abs(G_max[i]) else (c, G_max[i])
                tx = float(x - c)
                return _turning_point(red, c, ref, g_ref,
                                      (tx, 0.0) if side > 0 else (0.0, tx))
        return None

    b = bound(+1)
    a = bound(-1)
    if a is None and b is None:
        if maxima:
            i = int(np.argmin(G_max))
            return _rotation(red, base, y0t, maxima[i], G_max[i], dU)
        return _rotation(red, base, y0t, q0, G0, dU)
    if a is None or b is None:  # pragma: no cover - a bounded side implies the other
        raise SolverError("found one turning point only; please report the parameters")
    return _libration(red, base, y0t, a, b)


def _turning_point(red: Reduction, c: Fraction, ref: Fraction, g_ref: float,
                   bracket: tuple[float, float]) -> Fraction:
    """Return the zero of E - U next to the maximum c of U, as an exact angle.

    E - U(ref) = g_ref; the zero lies between c and the offsets ``bracket`` from
    it. It is found as an offset from c,
    then refined as an offset from the multiple of pi nearest to it, so that its
    distance from there keeps its relative accuracy: next to the inverted position
    (a motion near the separatrix) and next to the hanging one (small amplitudes).
    """

    def g(t: float, x: Fraction = c) -> float:
        return red.gap(ref, g_ref, x + Fraction(t))

    t = brentq(g, *bracket, xtol=1e-300, rtol=8.9e-16, maxiter=400)
    anchor = round(float(c + Fraction(t)) / math.pi) * _PI_Q
    if anchor == c:
        return c + Fraction(t)
    t2 = float(c + Fraction(t) - anchor)
    h = 1e-14 * (1.0 + abs(t))  # well beyond the error of t
    for _ in range(20):
        lo, hi = t2 - h, t2 + h
        glo, ghi = g(lo, anchor), g(hi, anchor)
        if glo * ghi < 0:
            break
        h *= 8.0
    else:  # pragma: no cover - the first bracket holds the zero
        return c + Fraction(t)
    t2 = brentq(g, lo, hi, args=(anchor,), xtol=1e-17 * abs(t2), rtol=8.9e-16, maxiter=400)
    return anchor + Fraction(t2)


#: A critical point of U found within this of a multiple of pi [rad] is that
#: multiple (brentq finds it to ~1e-16; an off-axis critical point this close to
#: it would be a degenerate, pitchfork case).
_SNAP = 1e-9


def _second_derivative(dU, phi: float) -> float:
    h = 1e-5
    return (dU(phi + h) - dU(phi - h)) / (2 * h)


def _converged_series(sample) -> tuple[_Series, _Series, int]:
    """Sample w and dtheta/du at N points, doubling N until converged."""
    n = N_START
    prev_T = None
    while True:
        w_vals, dth_vals = sample(n)
        if not (np.all(np.isfinite(w_vals)) and np.all(w_vals > 0)):
            raise SolverError("the quadrature met a non-positive phi_dot^2 inside the motion; "
                              "the turning points are inconsistent (please report)")
        w = _Series.from_samples(w_vals)
        dth = _Series.from_samples(dth_vals)
        T = 2 * math.pi * w.mean
        if (w.tail() <= SPECTRAL_TOL and dth.tail() <= SPECTRAL_TOL) or (
                prev_T is not None and abs(T - prev_T) <= PERIOD_RTOL * T):
            return w, dth, n
        if n >= N_MAX:
            raise SeparatrixError(
                f"the quadrature did not converge with {n} samples: the motion is too close "
                "to a separatrix to resolve its (logarithmically large) period"
            )
        prev_T = T
        n *= 2


def _libration(red: Reduction, base: dict, y0t, aq: Fraction, bq: Fraction) -> Orbit:
    a, b = float(aq), float(bq)
    m, r = float((aq + bq) / 2), float((bq - aq) / 2)
    P = red.p_theta

    def sample(n: int):
        half = n // 2  # u_j and u_{n-1-j} = pi - u_j give the same phi
        quarter = n // 4
        # v = u + pi/2 = (j + 1/2) du in (0, pi): phi - a = 2 r sin^2(v/2) and, with
        # v' = pi - v = (half - j - 1/2) du taken from the index (not from the float
        # v, which would misplace the nodes next to b, where w peaks, by the rounding
        # of v and of pi), b - phi = 2 r sin^2(v'/2); cos u = sin v = sin v'
        du = 2 * math.pi / n
        v = np.concatenate([du * (np.arange(quarter) + 0.5),  # from a
                            du * (np.arange(half - quarter)[::-1] + 0.5)])  # from b
        sv = np.sin(0.5 * v)
        sa = 2 * r * sv[:quarter] ** 2  # distances from a, increasing
        sb = 2 * r * sv[quarter:] ** 2  # distances from b, decreasing
        # E - U from the nearer turning point, where it vanishes exactly
        Ga, Aa, Ba, C = red.gap_at_offsets(aq, 0.0, sa)
        Gb, Ab, Bb, _ = red.gap_at_offsets(bq, 0.0, -sb)
        G, A, B = np.concatenate([Ga, Gb]), np.concatenate([Aa, Ab]), np.concatenate([Ba, Bb])
        D = C - B * B / A
        cu = np.sin(v)  # = cos u
        w = 1.0 / np.sqrt(2.0 * G / (D * r * r * cu * cu))
        dth = (P / A) * w - (B / A) * r * cu
        dth2 = (P / A) * w + (B / A) * r * cu  # at pi - u: cos u changes sign
        return np.concatenate([w, w[::-1]]), np.concatenate([dth, dth2[::-1]])

    w, dth, n = _converged_series(sample)
    u_start = -0.5 * math.pi + math.pi / n  # the first node
    ph0, phd0 = y0t[1], y0t[3]
    # the initial u from phi0 and the sign of phi_dot0 (well conditioned at the ends)
    if phd0 == 0.0:
        su, cu = (-1.0 if Fraction(ph0) == aq else 1.0), 0.0
    else:
        q0 = Fraction(ph0)
        su = float((q0 - (aq + bq) / 2) / ((bq - aq) / 2))
        cu = math.copysign(math.sqrt(max(0.0, float((q0 - aq) * (bq - q0)))) / r, phd0)
    u0 = math.atan2(su, cu)
    sigma0 = (u0 - u_start) % (2 * math.pi)
    return Orbit(**base, motion="libration", period=2 * math.pi * w.mean,
                 phi_turning_points=(a, b), theta_advance=2 * math.pi * dth.mean,
                 direction=0, stable=None, modes=n, _w=w, _dtheta=dth, _sigma0=sigma0,
                 _u_start=u_start, _map=(m, r))


def _circle_map(u: np.ndarray, kappa: float) -> tuple[np.ndarray, np.ndarray]:
    """Return psi(u) = 2 atan(kappa tan(u/2)) and its derivative.

    Continued so that psi(u + 2 pi) = psi(u) + 2 pi. It maps the circle onto itself,
    analytic for kappa > 0,
    with nodes kappa times denser than uniform near psi = 0.
    """
    k = np.round(u / (2 * math.pi))
    v = u - 2 * math.pi * k
    half = 0.5 * v
    c, s = np.cos(half), np.sin(half)
    psi = 2.0 * np.arctan2(kappa * s, c) + 2 * math.pi * k
    dpsi = kappa / (c * c + kappa * kappa * s * s)
    return psi, dpsi


def _circle_map_nodes(n: int, kappa: float) -> tuple[np.ndarray, np.ndarray]:
    """Return :func:`_circle_map` at the nodes u_j = (j - n/2) 2 pi / n, j = 0 .. n-1.

    The half angles next to u = +-pi are taken from the distance to the seam,
    (n/2 - abs(j - n/2))
    2 pi / n, so that the nodes keep their place where psi' ~ 1/kappa is largest
    (u as a float would be off by the rounding of u and of pi there, a relative
    error of the period of ~1e-16 / kappa).
    """
    du = 2 * math.pi / n
    k = np.arange(n) - n // 2
    near = np.abs(k) <= n // 4
    half = 0.5 * du * k
    rest = 0.5 * du * (n // 2 - np.abs(k))  # (pi - |u|) / 2
    c = np.where(near, np.cos(half), np.sin(rest))
    s = np.where(near, np.sin(half), np.sign(k) * np.cos(rest))
    psi = 2.0 * np.arctan2(kappa * s, c)
    dpsi = kappa / (c * c + kappa * kappa * s * s)
    return psi, dpsi


def _rotation(red: Reduction, base: dict, y0t, cq: Fraction, G_c: float, dU) -> Orbit:
    """Return the rotation phi = phi_c + s psi(u).

    The nodes are clustered (kappa < 1) at the
    highest maximum phi_c of U, where a rotation near the separatrix is slowest:
    there f ~ (2/D) (delta + |U''| (phi - phi_c)^2 / 2), a peak of width
    eps = sqrt(2 delta / |U''|); kappa = sqrt(eps) balances its resolution
    (width eps / kappa in u) against that of the rest of the turn (width ~kappa),
    so that the samples needed grow only like delta^(-1/4). G_c = E - U(phi_c).
    """
    P = red.p_theta
    s = 1.0 if y0t[3] > 0 else -1.0
    ph0 = y0t[1]
    curv = abs(_second_derivative(dU, float(cq)))
    eps = math.sqrt(2 * G_c / curv) if curv > 0 else 1.0
    kappa = min(1.0, math.sqrt(eps))
    # the copy of phi_c with phi0 - phi_c in [-pi, pi]
    cq = cq + 2 * _PI_Q * round((Fraction(ph0) - cq) / (2 * _PI_Q))
    phi_c = float(cq)
    u_start = -math.pi

    def sample(n: int):
        # u_j = u_start + j du, u = 0 (phi_c) at j = n/2
        psi, dpsi = _circle_map_nodes(n, kappa)
        G, A, B, C = red.gap_at_offsets(cq, G_c, s * psi)  # E - U, from phi_c
        D = C - B * B / A
        w = dpsi / np.sqrt(2.0 * G / D)
        return w, (P / A) * w - (B / A) * s * dpsi

    w, dth, n = _converged_series(sample)
    psi0 = s * float(Fraction(ph0) - cq)  # in [-pi, pi]
    u0 = 2.0 * math.atan2(math.sin(0.5 * psi0), kappa * math.cos(0.5 * psi0))
    return Orbit(**base, motion="rotation", period=2 * math.pi * w.mean,
                 phi_turning_points=None, theta_advance=2 * math.pi * dth.mean,
                 direction=int(s), stable=None, modes=n, _w=w, _dtheta=dth,
                 _sigma0=u0 - u_start, _u_start=u_start, _map=(phi_c, kappa))
