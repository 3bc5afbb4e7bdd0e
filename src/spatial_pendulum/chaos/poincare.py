"""Poincaré sections: the crossings of a surface, located by the integration layer's
events on the dense output, for a set of initial conditions.

The default surface is phi = 0 (mod 2 pi) crossed with phi_dot > 0: for the plane
double pendulum the rods in line (theta2 = theta1) with rod 2 overtaking rod 1; for
the spatial pendulum rod 2 passing through the plane of rod 1 and the fixed axis.

**Why sin, and a filter.** An event g(t, y) must be continuous, and a continuous
function of an angle with period 2 pi changes sign an even number of times per
period: no such g has phi = 0 (mod 2 pi) as its only zero. The event is therefore
g = sin(phi - value), which also vanishes at phi = value + pi, and the crossings are
kept where cos(phi - value) > 0 (at a root it is +1 or -1, so the filter is exact).
There dg/dt = cos(phi - value) phi_dot = phi_dot, so the event's direction is the
sign of phi_dot at the crossing: ``direction=1`` keeps phi_dot > 0, ``-1`` phi_dot <
0, ``0`` both. A wrapped angle (phi - 2 pi round(phi / 2 pi)) would jump at phi =
pi instead and need the same kind of filter against its false roots there.

For a Hamiltonian system with two degrees of freedom the section of an orbit on one
energy surface is 2-D: in the canonical coordinates of the section, here (theta,
p_theta) on phi = 0, the map from one crossing to the next preserves area.
:func:`section_states` draws initial conditions uniformly in that area (the section
map's invariant measure), on one energy surface, with p_theta fixed where it is
conserved if asked (a vertical fixed axis). An integrable pendulum (the seed, with
E and p_theta conserved) puts the crossings of an orbit on a closed curve, a chaotic
one scatters them over an area: :func:`box_counting_dimension` measures which.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numba as nb
import numpy as np

from spatial_pendulum.errors import RunFailed, SolverError
from spatial_pendulum.integrate import DOP853, EVENT_SIGNATURE, Event, Solver, System, solve
from spatial_pendulum.integrate.budget import FLOAT, Cost
from spatial_pendulum.model import compiled as _compiled
from spatial_pendulum.model.compiled import Model
from spatial_pendulum.model.params import PendulumParams

__all__ = ["PHI_SURFACE", "AngleSurface", "PoincareSection", "box_counting_dimension",
           "canonical_coordinates", "hanging_kick", "orbit_dimensions", "p_theta_bound",
           "poincare_section", "section_state", "section_states", "wrapped_theta"]

#: Tolerances of the default solver (DOP853): crossings on the energy surface to
#: about 1e-11 relative over 1e3 s.
DEFAULT_RTOL = 1e-12
DEFAULT_ATOL = 1e-12
TWO_PI = 2.0 * math.pi


@nb.njit(EVENT_SIGNATURE, cache=True)
def _sin_phi(t, y, p):  # pragma: no cover - compiled
    return math.sin(y[1])


_EVENTS: dict[tuple[int, float], Any] = {(1, 0.0): _sin_phi}


def _sin_event(index: int, value: float) -> Any:
    """The compiled g(t, y, p) = sin(y[index] - value), one per surface (the
    default phi = 0 is compiled once and cached on disk)."""
    key = (index, value)
    fn = _EVENTS.get(key)
    if fn is None:
        i, c = index, value

        def g(t, y, p):  # pragma: no cover - compiled
            return math.sin(y[i] - c)

        fn = nb.njit(EVENT_SIGNATURE)(g)
        _EVENTS[key] = fn
    return fn


@dataclass(frozen=True)
class AngleSurface:
    """The surface y[index] = value (mod 2 pi) of an angle of the state.

    Parameters
    ----------
    index : int
        The state component (0: theta, 1: phi of the pendulum).
    value : float
        The angle of the surface [rad].
    name : str
        For labels ("phi" by default for index 1).
    """

    index: int = 1
    value: float = 0.0
    name: str = "phi"

    def __post_init__(self) -> None:
        if isinstance(self.index, bool) or not isinstance(self.index, int | np.integer) \
                or self.index < 0:
            raise SolverError(f"surface index must be an integer >= 0, got {self.index!r}")
        v = float(self.value)
        if not math.isfinite(v):
            raise SolverError(f"surface value must be a finite angle [rad], got {self.value!r}")
        object.__setattr__(self, "index", int(self.index))
        object.__setattr__(self, "value", math.remainder(v, TWO_PI))

    def event(self, direction: int) -> Event:
        """The integration layer's event g = sin(y[index] - value) in ``direction``."""
        return Event(_sin_event(self.index, self.value), direction=direction,
                     name=f"{self.name} = {self.value:g}")

    def accept(self, y: np.ndarray) -> np.ndarray:
        """Which roots of sin are crossings of this surface (not of value + pi)."""
        return np.cos(y[:, self.index] - self.value) > 0.0

    def residual(self, y: np.ndarray) -> np.ndarray:
        """The surface equation at states ``y`` (k, n): y[index] - value wrapped to
        [-pi, pi] [rad]; 0 on the surface."""
        d = np.asarray(y, dtype=float)[:, self.index] - self.value
        return d - TWO_PI * np.round(d / TWO_PI)

    def describe(self) -> str:
        return f"{self.name} = {self.value:g} (mod 2 pi)"


#: The default surface: phi = 0 (mod 2 pi).
PHI_SURFACE = AngleSurface(1, 0.0, "phi")


@dataclass(frozen=True)
class PoincareSection:
    """The crossings of a surface by a set of orbits (arrays read-only).

    Attributes
    ----------
    t : ndarray (k,)
        Crossing times [s], orbit by orbit, each orbit's in time order.
    y : ndarray (k, n)
        The states at the crossings, interpolated on the solver's dense output.
    orbit : ndarray (k,) of int
        The index of the initial state of each crossing.
    initial_states : ndarray (m, n)
    t_total : float
        Integration time of every orbit [s].
    surface : AngleSurface or compiled function
    direction : int
        1: crossings with the surface's rate > 0 (phi_dot > 0), -1: < 0, 0: both.
    solver : Solver
    nfev : int
        Right-hand-side evaluations of all orbits together.
    """

    t: np.ndarray
    y: np.ndarray
    orbit: np.ndarray
    initial_states: np.ndarray
    t_total: float
    surface: Any
    direction: int
    solver: Solver
    nfev: int = 0
    #: The system's parameter vector (what a compiled surface g(t, y, p) is given).
    p: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def __post_init__(self) -> None:
        for name in ("t", "y", "orbit", "initial_states", "p"):
            getattr(self, name).flags.writeable = False

    def __len__(self) -> int:
        return int(self.t.size)

    @property
    def n_orbits(self) -> int:
        return int(self.initial_states.shape[0])

    def of_orbit(self, i: int) -> np.ndarray:
        """The crossing states of orbit ``i`` (k_i, n)."""
        return self.y[self.orbit == i]

    def counts(self) -> np.ndarray:
        """Crossings per orbit (m,)."""
        return np.bincount(self.orbit, minlength=self.n_orbits)

    def residual(self) -> np.ndarray:
        """The surface equation at every crossing (0 on the surface): the wrapped
        angle difference of an :class:`AngleSurface` [rad], g(t, y) otherwise."""
        if isinstance(self.surface, AngleSurface):
            return self.surface.residual(self.y)
        p = np.array(self.p, dtype=float)  # a writable copy: numba refuses read-only
        return np.array([self.surface(float(t), np.array(y), p)
                         for t, y in zip(self.t, self.y, strict=True)])

    def settings(self) -> dict[str, Any]:
        """What determined the section, as plain data (for metadata)."""
        surface = (self.surface.describe() if isinstance(self.surface, AngleSurface)
                   else getattr(self.surface, "__name__", "g(t, y, p) = 0"))
        return {"surface": surface, "direction": self.direction, "t_total": self.t_total,
                "orbits": self.n_orbits, "method": self.solver.name,
                **self.solver.options()}


def _direction(direction: Any) -> int:
    if isinstance(direction, bool) or direction not in (-1, 0, 1):
        raise SolverError(f"direction must be -1, 0 or 1, got {direction!r}")
    return int(direction)


def poincare_section(system: System, initial_states: Any, *, t_total: float,
                     surface: Any = PHI_SURFACE, direction: int = 1,
                     solver: Solver | None = None,
                     progress: Callable[[int, int], Any] | None = None) -> PoincareSection:
    """The crossings of ``surface`` by the orbits of ``system`` from each of
    ``initial_states`` over ``t_total`` seconds.

    Parameters
    ----------
    system : integrate.System
        Any system (the pendulum's is ``Model(params).system()``).
    initial_states : array_like (m, n) or (n,)
    t_total : float
        Integration time of each orbit [s], > 0.
    surface : AngleSurface or compiled function, optional
        An angle of the state (default phi = 0 mod 2 pi), or any numba-compiled
        ``g(t, y, p) -> float`` (:data:`~spatial_pendulum.integrate.EVENT_SIGNATURE`)
        whose zeros are the surface (e.g. ``y[2] - 27`` for Lorenz), used as it is.
    direction : {1, -1, 0}
        1 (default): crossings where the surface's angle increases (phi_dot > 0),
        or g goes from negative to non-negative; -1: the opposite; 0: both.
    solver : Solver, optional
        Default DOP853(rtol=1e-12, atol=1e-12). The roots are located on its
        dense output (the integration layer's events), to a few ulp of t.
    progress : callable, optional
        ``progress(done, total)`` after every orbit.

    Returns
    -------
    PoincareSection

    Raises
    ------
    SolverError
        Bad arguments (a wrong state size, t_total <= 0, direction).
    RunFailed
        An orbit that did not reach t_total (non-finite state, step budget).
    """
    direction = _direction(direction)
    if not isinstance(system, System):
        raise SolverError(f"system must be an integrate.System, got {type(system).__name__}")
    y0s = np.array(initial_states, dtype=float)
    if y0s.ndim == 1:
        y0s = y0s[None, :]
    if y0s.ndim != 2 or y0s.shape[1] != system.n or y0s.shape[0] == 0:
        raise SolverError(f"initial_states must be an array (m, {system.n}) with m >= 1, "
                          f"got shape {np.shape(initial_states)}")
    if not np.all(np.isfinite(y0s)):
        raise SolverError("initial_states must be finite")
    t_total = float(t_total)
    if not (math.isfinite(t_total) and t_total > 0):
        raise SolverError(f"t_total must be > 0 s, got {t_total!r}")
    solver = DOP853(rtol=DEFAULT_RTOL, atol=DEFAULT_ATOL) if solver is None else solver
    if isinstance(surface, AngleSurface):
        if surface.index >= system.n:
            raise SolverError(f"surface index {surface.index} is outside the state of size "
                              f"{system.n}")
        event = surface.event(direction)
    else:
        event = Event(surface, direction=direction, name="surface")
    ts, ys, orbits = [], [], []
    nfev = 0
    for i, y0 in enumerate(y0s):
        sol = solve(system, solver, y0, t_total, events=[event])
        if not sol.success:
            raise RunFailed(f"orbit {i} of the Poincare section failed at t = "
                            f"{sol.t_final:.6g} s: {sol.message}")
        rec = sol.events[0]
        y = np.array(rec.y)
        keep = surface.accept(y) if isinstance(surface, AngleSurface) else \
            np.ones(y.shape[0], dtype=bool)
        ts.append(np.array(rec.t)[keep])
        ys.append(y[keep])
        orbits.append(np.full(int(keep.sum()), i, dtype=np.int64))
        nfev += int(sol.stats.get("nfev", 0))
        if progress is not None:
            progress(i + 1, y0s.shape[0])
    return PoincareSection(
        t=np.concatenate(ts), y=np.concatenate(ys).reshape(-1, system.n),
        orbit=np.concatenate(orbits), initial_states=y0s, t_total=t_total,
        surface=surface, direction=direction, solver=solver, nfev=nfev,
        p=np.array(system.p, dtype=float))


# ------------------------------------------------------------------ the pendulum
def _params(pendulum: Model | PendulumParams) -> PendulumParams:
    if isinstance(pendulum, Model):
        return pendulum.params
    if isinstance(pendulum, PendulumParams):
        return pendulum
    raise TypeError(f"expected a Model or PendulumParams, got {type(pendulum).__name__}")


def canonical_coordinates(pendulum: Model | PendulumParams, y: Any) -> np.ndarray:
    """The momenta of the pendulum's states ``y`` (k, 4): columns (theta, phi,
    p_theta, p_phi), p = M(phi) (theta_dot, phi_dot) [kg m^2/s]. On the section
    phi = 0, (theta, p_theta) are the canonical coordinates in which the section map
    preserves area."""
    params = _params(pendulum)
    Y = np.atleast_2d(np.asarray(y, dtype=float))
    p = np.asarray(params.vector, dtype=float)
    out = np.empty_like(Y)
    out[:, :2] = Y[:, :2]
    for k, row in enumerate(Y):
        a, b, c = _compiled.mass_matrix(float(row[1]), p)
        out[k, 2] = a * row[2] + b * row[3]
        out[k, 3] = b * row[2] + c * row[3]
    return out


def _wrap(angle: Any) -> Any:
    return np.asarray(angle) - TWO_PI * np.round(np.asarray(angle) / TWO_PI)


def section_state(pendulum: Model | PendulumParams, energy: float, theta: float,
                  p_theta: float, *, phi: float = 0.0, direction: int = 1) -> np.ndarray:
    """The state on the section phi = ``phi`` at ``theta`` [rad] with momentum
    ``p_theta`` [kg m^2/s] and energy ``energy`` [J], sign(phi_dot) = ``direction``
    (see :func:`section_states` for the formulas).

    Raises
    ------
    ValueError
        Where the energy is below V + p_theta^2 / (2 M11) at that point.
    """
    params = _params(pendulum)
    if direction not in (-1, 1) or isinstance(direction, bool):
        raise ValueError(f"direction must be 1 or -1, got {direction!r}")
    pv = np.asarray(params.vector, dtype=float)
    a, b, c = _compiled.mass_matrix(float(phi), pv)
    v = _compiled.potential(np.array([float(theta), float(phi), 0.0, 0.0]), pv)
    kinetic = float(energy) - v - float(p_theta) ** 2 / (2 * a)
    if not kinetic >= 0:
        raise ValueError(f"energy {float(energy)!r} J is below the least energy "
                         f"{float(energy) - kinetic:.6g} J at theta = {float(theta):g}, phi = "
                         f"{float(phi):g} rad with p_theta = {float(p_theta):g} kg m^2/s")
    phi_dot = direction * math.sqrt(2 * kinetic / (c - b * b / a))
    return np.array([float(theta), float(phi), (float(p_theta) - b * phi_dot) / a, phi_dot])


def hanging_kick(pendulum: Model | PendulumParams, energy: float) -> np.ndarray:
    """The state at the hanging equilibrium (least potential energy) with kinetic
    energy ``energy`` >= 0 [J] above it, shared equally by the two joints: with
    M = [[a, b], [b, c]] there, theta_dot = k / sqrt(a), phi_dot = k / sqrt(c) (both
    > 0, so that a theta_dot^2 = c phi_dot^2) and k^2 = energy / (1 + b / sqrt(a c)).

    It is how ``chaos-map --one-orbit`` sets an energy axis: the energy above the hanging
    equilibrium of each pendulum of the grid. Both joints move: a kick of one joint
    alone can stay on an invariant plane of a symmetric pendulum (the second rod
    swinging across the plane of the first, theta at rest), a motion of one degree
    of freedom that is never chaotic."""
    from spatial_pendulum.analysis.linear import hanging_equilibrium

    params = _params(pendulum)
    e = float(energy)
    if not (math.isfinite(e) and e >= 0):
        raise ValueError(f"energy above the hanging equilibrium must be >= 0 J, got {energy!r}")
    eq = hanging_equilibrium(params)
    pv = np.asarray(params.vector, dtype=float)
    a, b, c = _compiled.mass_matrix(eq.phi, pv)
    k = math.sqrt(e / (1.0 + b / math.sqrt(a * c)))
    return np.array([eq.theta, eq.phi, k / math.sqrt(a), k / math.sqrt(c)])


#: Bytes an orbit's initial state costs while :func:`section_states` draws it: 4 draws
#: of (theta, p_theta, kinetic energy) of 8 bytes, the state as a Python-held array
#: (~130 bytes) and its row of the result (32).
_BYTES_PER_ORBIT = 4 * 3 * FLOAT + 130 + 4 * FLOAT


def orbits_cost(n: int) -> Cost:
    """The memory of drawing ``n`` orbits' initial states (:data:`_BYTES_PER_ORBIT`
    each) and the steps of integrating them: ``n`` runs, each at least one step."""
    return Cost("poincare", "the number of orbits n (--orbits)",
                f"{n:.3g} orbits x {_BYTES_PER_ORBIT} bytes", nbytes=n * _BYTES_PER_ORBIT,
                steps=n)


def section_states(pendulum: Model | PendulumParams, energy: float, n: int, *,
                   p_theta: float | None = None, phi: float = 0.0, direction: int = 1,
                   seed: int | None = 0) -> np.ndarray:
    """``n`` initial states on the energy surface E = ``energy`` [J], lying on the
    section phi = ``phi`` with sign(phi_dot) = ``direction``, drawn uniformly in the
    accessible area of the section's canonical plane (theta, p_theta).

    theta is uniform in [-pi, pi); p_theta is ``p_theta`` where given (one level of
    the conserved p_theta on a vertical axis) or else uniform over the values the
    energy allows at that theta, |p_theta| <= sqrt(2 M11 (E - V)) (rejection
    sampling). phi_dot follows from the energy and theta_dot from p_theta:
    with M(phi) = [[a, b], [b, c]],

        phi_dot = direction sqrt(2 (E - V - p_theta^2 / (2 a)) / (c - b^2 / a)),
        theta_dot = (p_theta - b phi_dot) / a.

    Returns
    -------
    ndarray (n, 4): states (theta, phi, theta_dot, phi_dot).

    Raises
    ------
    ValueError
        n < 1, a direction other than +-1, or an energy that no state on the section
        (at this p_theta) has.
    """
    params = _params(pendulum)
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
        raise ValueError(f"n must be an integer >= 1, got {n!r}")
    orbits_cost(int(n)).check()
    if direction not in (-1, 1) or isinstance(direction, bool):
        raise ValueError(f"direction must be 1 or -1, got {direction!r}")
    energy = float(energy)
    if not math.isfinite(energy):
        raise ValueError(f"energy must be finite, got {energy!r}")
    pv = np.asarray(params.vector, dtype=float)
    a, b, c = _compiled.mass_matrix(float(phi), pv)
    reduced = c - b * b / a  # > 0: M is positive definite

    def free(theta: np.ndarray) -> np.ndarray:  # E - V on the section
        return np.array([energy - _compiled.potential(np.array([th, phi, 0.0, 0.0]), pv)
                         for th in np.atleast_1d(theta)])

    grid = np.linspace(-math.pi, math.pi, 721)
    room = free(grid)
    if p_theta is not None:
        room = room - float(p_theta) ** 2 / (2 * a)
    if np.max(room) <= 0:
        what = f" and p_theta = {p_theta:.6g} kg m^2/s" if p_theta is not None else ""
        raise ValueError(f"no state on the section phi = {phi:g} has the energy {energy:.6g} J"
                         f"{what}: the least energy there is "
                         f"{energy - float(np.max(room)):.6g} J")
    p_max = p_theta_bound(params, energy, phi=phi) * 1.01
    rng = np.random.default_rng(seed)
    states: list[np.ndarray] = []
    for _ in range(1000):
        m = 4 * (n - len(states)) + 16
        th = rng.uniform(-math.pi, math.pi, m)
        pt = (np.full(m, float(p_theta)) if p_theta is not None
              else rng.uniform(-p_max, p_max, m))
        kinetic = free(th) - pt * pt / (2 * a)
        for theta, ptheta, k in zip(th, pt, kinetic, strict=True):
            if k > 0 and len(states) < n:
                phi_dot = direction * math.sqrt(2 * k / reduced)
                states.append(np.array([theta, phi, (ptheta - b * phi_dot) / a, phi_dot]))
        if len(states) == n:
            return np.array(states)
    raise ValueError(f"the accessible part of the section at E = {energy!r} J is too small "
                     "to draw from")  # pragma: no cover - a sliver of the plane


def p_theta_bound(pendulum: Model | PendulumParams, energy: float, *,
                  phi: float = 0.0) -> float:
    """The largest |p_theta| [kg m^2/s] on the section phi = ``phi`` at energy
    ``energy``: max over theta of sqrt(2 M00 (E - V(theta, phi))) (0 where the energy
    does not reach the section)."""
    params = _params(pendulum)
    pv = np.asarray(params.vector, dtype=float)
    a = _compiled.mass_matrix(float(phi), pv)[0]
    room = max(float(energy) - _compiled.potential(np.array([th, float(phi), 0.0, 0.0]), pv)
               for th in np.linspace(-math.pi, math.pi, 721))
    return math.sqrt(2 * a * room) if room > 0 else 0.0


#: The grids of :func:`orbit_dimensions`: s x s boxes, s = 4 .. 256.
GRID_SIZES = (4, 8, 16, 32, 64, 128, 256)
#: The least number of grid sizes in the scaling range of :func:`orbit_dimensions`.
MIN_GRID_SIZES = 4


def orbit_dimensions(coords: Any, orbit: Any, extent: Sequence[tuple[float, float]], *,
                     min_fraction: float = 0.01, n_orbits: int | None = None) -> np.ndarray:
    """The box-counting dimension of each orbit's crossings ``coords`` (k, 2) (orbit
    index per crossing ``orbit``), each in its own bounding box, widened to at least
    ``min_fraction`` of ``extent`` on each axis (so that a curve whose points scatter
    by the integration error across a bounding box of 1e-10, the seed's p_theta =
    const, counts as the curve it is). Grids of 4, 8, ... s boxes a side, up to the
    largest s with s^2 <= k / 4: a 2-D set is only resolved where the points
    outnumber the boxes. The slope is fitted only where that leaves at least
    :data:`MIN_GRID_SIZES` (4) grids, 4 to 32, which takes k >= 4096 crossings; NaN
    for an orbit with fewer (a slope through two or three grid sizes is no scaling
    range). ``n_orbits``: the length of the result (default: the largest index + 1)."""
    xy = np.asarray(coords, dtype=float).reshape(-1, 2)
    orb = np.asarray(orbit)
    if n_orbits is None:
        n_orbits = int(orb.max()) + 1 if orb.size else 0
    out = np.full(n_orbits, np.nan)
    for i in range(n_orbits):
        pts = xy[orb == i]
        k = pts.shape[0]
        sizes = [s for s in GRID_SIZES if 4 * s * s <= k]  # s^2 <= k / 4, in integers
        if len(sizes) < MIN_GRID_SIZES:
            continue
        box = []
        for axis, (lo, hi) in enumerate(extent):
            a, b = float(pts[:, axis].min()), float(pts[:, axis].max())
            need = min_fraction * (hi - lo)
            if b - a < need:
                mid = 0.5 * (a + b)
                a, b = mid - need / 2, mid + need / 2
            pad = 1e-9 * (b - a)
            box.append((a - pad, b + pad))
        out[i] = box_counting_dimension(pts, box, sizes=sizes)[0]
    return out


def box_counting_dimension(points: Any, extent: Sequence[tuple[float, float]], *,
                           sizes: Sequence[int] = (8, 16, 32, 64)) -> tuple[float, np.ndarray]:
    """The box-counting dimension of 2-D ``points`` (k, 2) in the rectangle
    ``extent`` ((x0, x1), (y0, y1)): the slope of log N(s) against log s, where N(s)
    is the number of the s x s boxes of the rectangle that hold a point.

    A closed curve gives about 1, an area filled by the points about 2, once there
    are enough points to reach every box of the finest grid (k >> s^d).

    Returns
    -------
    (dimension, counts): the slope and N(s) for each s of ``sizes``.
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    (x0, x1), (y0, y1) = extent
    fx = np.clip((pts[:, 0] - x0) / (x1 - x0), 0.0, 1.0 - 1e-15)
    fy = np.clip((pts[:, 1] - y0) / (y1 - y0), 0.0, 1.0 - 1e-15)
    counts = np.array([np.unique((fx * s).astype(np.int64) * s + (fy * s).astype(np.int64)).size
                       for s in sizes])
    slope = float(np.polyfit(np.log(np.asarray(sizes, dtype=float)), np.log(counts), 1)[0])
    return slope, counts


def wrapped_theta(y: Any) -> np.ndarray:
    """theta of states ``y`` (k, n) wrapped to [-pi, pi] (for plots)."""
    return np.asarray(_wrap(np.asarray(y)[:, 0]), dtype=float)
