"""The alignment indices SALI and GALI_k on the tangent dynamics, and the 0-1 test for
chaos on a signal: the indicators researchers compare with the Lyapunov exponents.

**GALI_k** (Skokos, Bountis and Antonopoulos, Physica D 231, 30, 2007; ChaosTools.jl's
``gali``): ``k`` deviation vectors of the orbit are integrated with it
(:func:`~spatial_pendulum.chaos.tangent.tangent_system`, a driver of
:class:`~spatial_pendulum.integrate.Integrator` as in
:mod:`~spatial_pendulum.chaos.lyapunov`), normalised to unit length every ``dt``, and
GALI_k is the volume of the parallelepiped of the unit vectors: the product of the
singular values of the n x k matrix of them (1 for orthonormal vectors, 0 for
dependent ones). Only their directions count, so the normalisation changes nothing
but the range of the numbers. The known laws, for a Hamiltonian flow of N degrees of
freedom (n = 2N):

* a regular orbit on an N-torus: GALI_k ~ const for 2 <= k <= N and
  GALI_k ~ t^(-2 (k - N)) for N < k <= 2N (the vectors fall into the N-dimensional
  tangent space of the torus, its directions sheared linearly in time); for N = 2:
  GALI_2 ~ const, GALI_3 ~ t^-2, GALI_4 ~ t^-4;
* a chaotic orbit: GALI_k ~ exp(-[(lambda_1 - lambda_2) + ... + (lambda_1 -
  lambda_k)] t): every vector turns to the most unstable direction, and the volume
  grows like exp((lambda_1 + ... + lambda_k) t) while each vector's length grows like
  exp(lambda_1 t). For N = 2, (lambda, 0, 0, -lambda): rates lambda, 2 lambda, 4 lambda.

**SALI** (Skokos, J. Phys. A 34, 10029, 2001): of two unit deviation vectors,
``min(abs(u1 + u2), abs(u1 - u2))`` (Euclidean norms): 0 when they are parallel or
antiparallel. With the angle a between them it is ``2 min(sin(a/2), cos(a/2))`` while
GALI_2 is ``sin(a)``, so ``GALI_2 = SALI sqrt(4 - SALI^2) / 2``: the two carry the same
information, SALI ~ exp(-(lambda_1 - lambda_2) t) for chaos, const for a regular orbit
of a 2-degree-of-freedom system.

The run stops once the index falls below ``threshold`` (default 1e-12, ChaosTools'):
below it the unit vectors agree to the rounding of their components, and the index
no longer measures anything.

**The 0-1 test** (Gottwald and Melbourne, SIAM J. Appl. Dyn. Syst. 8, 129, 2009: the
correlation method): from a scalar observable phi(j), j = 1 .. N, sampled at a fixed
interval, and a frequency c, the translation variables
p_c(n) = sum_{j<=n} phi(j) cos(j c), q_c(n) = sum_{j<=n} phi(j) sin(j c) perform a
bounded motion for a regular signal and a Brownian-like one (mean square displacement
growing linearly in n) for a chaotic one. The mean square displacement
M_c(n) = mean_j [(p_c(j + n) - p_c(j))^2 + (q_c(j + n) - q_c(j))^2] over the
j <= N - n available, for n = 1 .. n_cut (N / 10), is modified to
D_c(n) = M_c(n) - mean(phi)^2 (1 - cos(n c)) / (1 - cos(c)) (the oscillating term
removed) and K_c is the correlation coefficient of D_c(n) with n. K is the median of
K_c over ``n_c`` frequencies drawn uniformly in (pi/5, 4 pi/5) (away from the
resonances at 0 and pi), seeded. K is near 0 for a regular signal, near 1 for a
chaotic one. The sums over j are computed by FFT (the cross term is an
autocorrelation), O(N log N) per frequency.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from spatial_pendulum.chaos.lyapunov import (
    _failed,
    _interval,
    _times,
    after_transient,
    initial_vectors,
    positive,
    solver_or_default,
    solver_settings,
    tangent_run_solver,
)
from spatial_pendulum.chaos.tangent import _check_system, tangent_state, tangent_system
from spatial_pendulum.errors import RunFailed
from spatial_pendulum.integrate import Integrator, Solver, SolverError, System, solve
from spatial_pendulum.integrate.budget import FLOAT, Cost, intervals

__all__ = ["AlignmentIndex", "ZeroOneTest", "gali", "sali", "zero_one_of_orbit", "zero_one_test"]

#: The index below which a run of :func:`gali` or :func:`sali` stops (ChaosTools').
THRESHOLD = 1e-12


@dataclass(frozen=True, eq=False)
class AlignmentIndex:
    """The result of :func:`gali` or :func:`sali`.

    Attributes
    ----------
    name : str
        ``"GALI_k"`` (k the number of vectors) or ``"SALI"``.
    t : ndarray, shape (m,)
        Times [s] of the normalisations, from ``t_transient + dt``; the last is
        where the run ended (``t_transient + t_total``, or the first time the index
        fell below ``threshold``).
    values : ndarray, shape (m,)
        The index at those times (dimensionless, in [0, 1] for GALI, [0, sqrt(2)]
        for SALI).
    k : int
        Number of deviation vectors.
    threshold : float
        The value below which the run stopped.
    settings : mapping
        t_total, t_transient, dt, n, the solver's method and options and its step
        counts.
    """

    name: str
    t: np.ndarray
    values: np.ndarray
    k: int
    threshold: float
    settings: Mapping[str, Any] = field(default_factory=dict)

    @property
    def final(self) -> float:
        """The last value of the index."""
        return float(self.values[-1])

    @property
    def stopped(self) -> bool:
        """Whether the run stopped at the threshold (before ``t_total``)."""
        return bool(self.values[-1] < self.threshold)

    def to_dict(self) -> dict[str, Any]:
        """``{"name", "k", "final", "t_end", "stopped", "threshold"}`` (JSON; times in
        s)."""
        return {"name": self.name, "k": self.k, "final": self.final,
                "t_end": float(self.t[-1]), "stopped": self.stopped,
                "threshold": self.threshold}


def _gali_measure(u: np.ndarray) -> float:
    return float(np.prod(np.linalg.svd(u, compute_uv=False)))


def _sali_measure(u: np.ndarray) -> float:
    return float(min(np.linalg.norm(u[:, 0] + u[:, 1]), np.linalg.norm(u[:, 0] - u[:, 1])))


def _threshold(value: Any) -> float:
    v = positive("threshold", value)
    if v >= 1.0:
        raise SolverError(f"threshold must be a number in (0, 1), got {value!r}")
    return v


def _vectors(vectors: Any, n: int, k: int) -> np.ndarray:
    """The user's initial deviation vectors (n, k), checked and normalised."""
    try:
        q = np.array(vectors, dtype=np.float64)
    except (TypeError, ValueError):
        raise SolverError(f"vectors must be an ({n}, {k}) array of numbers, got "
                          f"{type(vectors).__name__}") from None
    if q.shape != (n, k) or not np.all(np.isfinite(q)):
        raise SolverError(f"vectors must be an ({n}, {k}) array of finite numbers (one "
                          f"deviation vector a column), got shape {q.shape}")
    norms = np.linalg.norm(q, axis=0)
    if not np.all(norms > 0) or np.linalg.matrix_rank(q / norms) < k:
        raise SolverError(f"vectors must be {k} linearly independent columns, got rank "
                          f"{np.linalg.matrix_rank(q)}")
    return np.ascontiguousarray(q / norms)


def _aligned(system: System, y0: Any, k: int, name: str, measure: Callable[[np.ndarray], float],
             *, t_total: Any, dt: Any, t_transient: Any, threshold: Any,
             solver: Solver | None, vectors: Any) -> AlignmentIndex:
    """The loop: k unit deviation vectors advanced with the orbit by the tangent
    system, normalised every ``dt`` and measured."""
    system = _check_system(system, "tangent")
    solver = solver_or_default(solver)
    t_total = positive("t_total", t_total)
    t_transient = positive("t_transient", t_transient, zero=True)
    dt = _interval("dt", positive("dt", dt), solver)
    if dt > t_total:
        raise SolverError(f"dt must be <= t_total = {t_total!r} s, got {dt!r}")
    threshold = _threshold(threshold)
    n = system.n
    q0 = initial_vectors(n, k) if vectors is None else _vectors(vectors, n, k)
    stops = _times(0.0, t_total, dt, "dt")  # refused before anything runs
    t0, y = after_transient(system, y0, t_transient, solver)
    ts = tangent_system(system, k)
    # the deviation vectors carried at the norm `scale`, where an adaptive step
    # controls the trajectory only (lyapunov.tangent_run_solver)
    run_solver, scale = tangent_run_solver(solver, n, ts.n, False)
    run = Integrator(ts, run_solver, tangent_state(y, scale * q0),
                     t0 + t_total, t0=t0)
    m = stops.size
    values = np.empty(m)
    times = np.empty(m)
    used = m
    for i in range(m):
        if run.advance(None if i == m - 1 else float(t0 + stops[i])) != 0:
            raise _failed(run, "the tangent integration")
        x = run.y
        q = x[n:].reshape(n, k)
        norms = np.linalg.norm(q, axis=0)
        if not np.all(np.isfinite(norms) & (norms > 0.0)):
            raise RunFailed(f"a deviation vector became {norms.tolist()!r} in norm at "
                            f"t = {run.t:.6g} s: reduce dt")
        u = q / norms
        values[i] = measure(u)
        times[i] = run.t
        if values[i] < threshold:
            used = i + 1
            break
        x[n:] = (scale * u).reshape(-1)
        run.set_state(x)
    t_out, v_out = times[:used].copy(), values[:used].copy()
    for a in (t_out, v_out):
        a.flags.writeable = False
    settings = MappingProxyType({
        "t_total": t_total, "t_transient": t_transient, "dt": float(t_total / m), "n": n,
        "solver": MappingProxyType(solver_settings(solver)),
        "stats": MappingProxyType(dict(run.stats)),
    })
    return AlignmentIndex(name=name, t=t_out, values=v_out, k=k, threshold=threshold,
                          settings=settings)


def gali(system: System, y0: Any, k: int, *, t_total: float, dt: float = 1.0,
         t_transient: float = 0.0, threshold: float = THRESHOLD,
         solver: Solver | None = None, vectors: Any = None) -> AlignmentIndex:
    """GALI_k of the orbit of ``system`` from ``y0`` (ChaosTools' ``gali``).

    Parameters
    ----------
    system : integrate.System
        Any system (its ``jac`` or the automatic Jacobian, as for
        :func:`~spatial_pendulum.chaos.lyapunov.lyapunov_spectrum`).
    y0 : array_like, shape (n,)
    k : int
        Number of deviation vectors, 2 to n.
    t_total : float
        Time [s] after the transient.
    dt : float
        Time [s] between two normalisations (and samples of the index), default 1:
        keep ``dt`` times the largest exponent below about 20, as for ``dt_orth``.
    t_transient : float
        Time [s] integrated first (the state only), default 0.
    threshold : float
        In (0, 1): the run stops once GALI_k falls below it (default 1e-12).
    solver : Solver, optional
        Any solver; default :data:`~spatial_pendulum.chaos.lyapunov.DEFAULT_SOLVER`.
    vectors : array_like, shape (n, k), optional
        The initial deviation vectors, linearly independent columns (normalised
        here); default the orthonormal ones of
        :func:`~spatial_pendulum.chaos.lyapunov.initial_vectors`, as
        :func:`~spatial_pendulum.chaos.lyapunov.lyapunov_spectrum`'s.

    Raises
    ------
    SolverError
        Bad input, named (k outside [2, n], times, threshold, too many samples).
    RunFailed
        The integration failed or a vector became degenerate.
    """
    system = _check_system(system, "tangent")
    n = system.n
    if isinstance(k, bool) or not isinstance(k, numbers.Integral) or not 2 <= int(k) <= n:
        raise SolverError(f"k (the number of deviation vectors of GALI_k) must be an integer "
                          f"in [2, n = {n}], got {k!r}")
    k = int(k)
    return _aligned(system, y0, k, f"GALI_{k}", _gali_measure, t_total=t_total, dt=dt,
                    t_transient=t_transient, threshold=threshold, solver=solver,
                    vectors=vectors)


def sali(system: System, y0: Any, *, t_total: float, dt: float = 1.0,
         t_transient: float = 0.0, threshold: float = THRESHOLD,
         solver: Solver | None = None, vectors: Any = None) -> AlignmentIndex:
    """SALI of the orbit of ``system`` from ``y0``: two deviation vectors, the index
    ``min(abs(u1 + u2), abs(u1 - u2))`` of their unit vectors. Parameters as
    :func:`gali` (``k`` is 2, ``vectors`` of shape (n, 2)); the system needs n >= 2."""
    system = _check_system(system, "tangent")
    if system.n < 2:
        raise SolverError(f"SALI needs a system of n >= 2 components, got n = {system.n}")
    return _aligned(system, y0, 2, "SALI", _sali_measure, t_total=t_total, dt=dt,
                    t_transient=t_transient, threshold=threshold, solver=solver,
                    vectors=vectors)


# ------------------------------------------------------------------ the 0-1 test
@dataclass(frozen=True, eq=False)
class ZeroOneTest:
    """The result of :func:`zero_one_test`.

    Attributes
    ----------
    K : float
        The median of ``K_c``: near 0 regular, near 1 chaotic.
    K_c : ndarray, shape (n_c,)
        The correlation coefficient of D_c(n) with n for each frequency.
    c : ndarray, shape (n_c,)
        The frequencies, in (pi/5, 4 pi/5).
    n_cut : int
        The largest n of the mean square displacement.
    n_samples : int
        Length N of the signal.
    """

    K: float
    K_c: np.ndarray
    c: np.ndarray
    n_cut: int
    n_samples: int

    def to_dict(self) -> dict[str, Any]:
        """``{"K", "K_c_quartiles", "n_c", "n_cut", "n_samples"}`` (JSON)."""
        return {"K": self.K, "K_c_quartiles": np.quantile(self.K_c, [0.25, 0.75]).tolist(),
                "n_c": int(self.K_c.size), "n_cut": self.n_cut, "n_samples": self.n_samples}


#: The least length of a signal for the 0-1 test (n_cut = N / 10 >= 10 lags).
MIN_SAMPLES = 100


def _count(name: str, value: Any, least: int) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < least:
        raise SolverError(f"{name} must be an integer >= {least}, got {value!r}")
    return int(value)


def _signal(signal: Any) -> np.ndarray:
    if isinstance(signal, str | bytes):
        raise SolverError(f"signal must be a sequence of numbers, got {signal!r}")
    try:
        phi = np.asarray(signal, dtype=np.float64)
    except (TypeError, ValueError):
        raise SolverError(f"signal must be a sequence of numbers, got {type(signal).__name__}"
                          ) from None
    if phi.ndim != 1 or phi.size < MIN_SAMPLES:
        raise SolverError(f"signal must be one-dimensional with at least {MIN_SAMPLES} "
                          f"samples, got shape {phi.shape}")
    if not np.all(np.isfinite(phi)):
        raise SolverError("signal must be finite, got NaN or infinite samples")
    if np.ptp(phi) == 0.0:
        raise SolverError("signal must not be constant (the 0-1 test needs variation)")
    return phi


def _msd(x: np.ndarray, n_cut: int) -> np.ndarray:
    """mean_{j < N - n} (x[j + n] - x[j])^2 for n = 1 .. n_cut, by FFT:
    sum x[j+n]^2 + sum x[j]^2 - 2 sum x[j+n] x[j] (complex x: abs squares)."""
    big_n = x.size
    size = 1 << (2 * big_n - 1).bit_length()
    f = np.fft.fft(x, size)
    auto = np.fft.ifft(f * np.conj(f))[1:n_cut + 1].real  # sum_j x[j+n] conj(x[j])
    sq = np.abs(x) ** 2
    csum = np.concatenate([[0.0], np.cumsum(sq)])
    lags = np.arange(1, n_cut + 1)
    head = csum[big_n - lags]  # sum_{j < N - n} |x[j]|^2
    tail = csum[big_n] - csum[lags]  # sum_{j >= n} |x[j]|^2
    return np.asarray((head + tail - 2.0 * auto) / (big_n - lags))


def zero_one_test(signal: Any, *, n_c: int = 100, n_cut: int | None = None,
                  seed: int = 0) -> ZeroOneTest:
    """The 0-1 test for chaos of a scalar ``signal`` (Gottwald and Melbourne 2009, the
    correlation method with the modified mean square displacement; module docstring).

    Parameters
    ----------
    signal : array_like, shape (N,)
        An observable sampled at a fixed interval, N >= 100: sample well above the
        fastest frequency's Nyquist rate would oversample (the test wants the
        samples about as far apart as a quarter to a half of a typical period;
        Gottwald and Melbourne 2009, Sec. 5).
    n_c : int
        Number of frequencies c (default 100), >= 1.
    n_cut : int, optional
        The largest lag n, 10 to N // 2 (default N // 10).
    seed : int
        Seed of the frequencies.

    Raises
    ------
    SolverError
        Bad input, named; or ``n_c`` times the FFT size beyond the memory and step
        budget.
    """
    phi = _signal(signal)
    big_n = phi.size
    n_c = _count("n_c", n_c, 1)
    if n_cut is None:
        n_cut = big_n // 10
    n_cut = _count("n_cut", n_cut, 10)
    if n_cut > big_n // 2:
        raise SolverError(f"n_cut must be <= N // 2 = {big_n // 2} (N = {big_n} samples), "
                          f"got {n_cut}")
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral):
        raise SolverError(f"seed must be an integer, got {seed!r}")
    size = 1 << (2 * big_n - 1).bit_length()
    Cost("zero_one_test", "n_c or the signal's length",
         f"{n_c} frequencies x an FFT of {size} points",
         nbytes=8 * size * 2 * FLOAT, steps=n_c * size * max(1, size.bit_length())).check()
    c = np.random.default_rng(int(seed)).uniform(math.pi / 5, 4 * math.pi / 5, n_c)
    j = np.arange(1, big_n + 1)
    lags = np.arange(1, n_cut + 1, dtype=float)
    mean2 = float(np.mean(phi)) ** 2
    kc = np.empty(n_c)
    for i, ci in enumerate(c):
        pq = np.cumsum(phi * np.exp(1j * j * ci))  # p_c + i q_c
        d = _msd(pq, n_cut) - mean2 * (1.0 - np.cos(lags * ci)) / (1.0 - math.cos(ci))
        kc[i] = np.corrcoef(lags, d)[0, 1] if np.ptp(d) > 0 else 0.0
    kc.flags.writeable = False
    c.flags.writeable = False
    return ZeroOneTest(K=float(np.median(kc)), K_c=kc, c=c, n_cut=n_cut, n_samples=big_n)


def zero_one_samples(t_total: Any, dt: Any, *,
                     names: tuple[str, str] = ("t_total", "dt")) -> int:
    """The number of samples N = round(t_total / dt) that :func:`zero_one_of_orbit`
    takes, or a one-line SolverError where it is below :data:`MIN_SAMPLES` (or either
    number is not finite and > 0): cheap, so that a caller can check before any work.

    ``names``: how the caller's user calls ``t_total`` and ``dt`` in the message
    (the ``lyapunov`` command: ``("--t-total", "--dt-orth")``).
    """
    t_name, dt_name = names
    t_total = positive(t_name, t_total)
    dt = positive(dt_name, dt)
    n = intervals(t_total / dt)
    if n < MIN_SAMPLES:
        raise SolverError(f"{t_name} / {dt_name} must give at least {MIN_SAMPLES} samples "
                          f"for the 0-1 test, got {n} ({t_name} = {t_total!r}, {dt_name} = "
                          f"{dt!r}): raise {t_name} or lower {dt_name}")
    return int(n)


def zero_one_of_orbit(system: System, y0: Any, *, t_total: float, dt: float = 1.0,
                      component: int = 2, t_transient: float = 0.0,
                      solver: Solver | None = None, n_c: int = 100,
                      seed: int = 0) -> ZeroOneTest:
    """The 0-1 test of one component of the orbit of ``system`` from ``y0``, sampled
    every ``dt`` [s] over ``t_total`` after the transient (on the solver's dense
    output): N = round(t_total / dt) samples, at least 100.

    ``component``: the index of the state component, default 2 (the pendulum's
    theta_dot: bounded, where an angle may wind). ``dt`` about a quarter to half of a
    typical period (the pendulum's 2 s: default 1 s; :func:`zero_one_test`).
    """
    system = _check_system(system, "pair")
    solver = solver_or_default(solver)
    t_total = positive("t_total", t_total)
    t_transient = positive("t_transient", t_transient, zero=True)
    dt = positive("dt", dt)
    if isinstance(component, bool) or not isinstance(component, numbers.Integral) \
            or not 0 <= int(component) < system.n:
        raise SolverError(f"component must be an integer in [0, n - 1 = {system.n - 1}], "
                          f"got {component!r}")
    zero_one_samples(t_total, dt)
    stops = _times(0.0, t_total, dt, "dt")
    t0, y = after_transient(system, y0, t_transient, solver)
    sol = solve(system, solver, y, t0 + t_total, t0=t0, saveat=t0 + stops)
    if not sol.success:
        raise RunFailed(f"the orbit of the 0-1 test failed: {sol.message}")
    return zero_one_test(np.asarray(sol.y)[:, int(component)], n_c=n_c, seed=seed)
