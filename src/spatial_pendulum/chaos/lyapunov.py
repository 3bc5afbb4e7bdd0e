"""Lyapunov exponents of any :class:`~spatial_pendulum.integrate.System`.

:func:`lyapunov_spectrum` is Benettin's method: the state and ``k`` tangent vectors
(:func:`~spatial_pendulum.chaos.tangent.tangent_system`) are integrated together and
re-orthonormalised by a QR decomposition every ``dt_orth``; the exponents are the
time averages of ``log |R_ii|``. :func:`max_lyapunov` is the two-trajectory method of
ChaosTools.jl's ``lyapunov``: a trajectory and one started ``d0`` from it, rescaled to
``d0`` when their separation leaves ``[1e-3 d0, 1e3 d0]`` (checked every
``dt_renorm``). Both are drivers of :class:`~spatial_pendulum.integrate.Integrator`
(``advance`` to a time, then ``set_state``).

**The solver.** The default is DOP853 with ``rtol = atol = 1e-10``
(:data:`DEFAULT_SOLVER`): adaptive, so it needs no time scale of the system (a fixed
step good for the pendulum, whose periods are about 2 s, would be far too coarse for
a stiffer user system or far too fine for a slower one), and accurate well beyond the
statistical error of any finite-time exponent. Any solver of the integration layer
may be given: the implicit ones (the midpoint rule, the Gauss methods) take the
automatic Jacobian of the tangent system for their Newton iteration
(:mod:`~spatial_pendulum.chaos.tangent`). A fixed step ``dt`` must resolve the
fastest time scale and the most negative exponent (``dt |lambda_min| << 1``; the
pendulum: ``dt = 1e-3`` s, where ``dt`` times its fastest joint rates, 25 rad/s with
both rods released horizontal, is 0.025). The implicit methods' tangent vectors are
the exact linearisation of their computed trajectory too (as for the explicit steps
below), to within the Newton tolerance.

**Steps chosen by the trajectory.** An explicit Runge-Kutta step applied to (y, Q)
gives for Q exactly the derivative of the step's map y_n -> y_n+1 applied to Q (the
stages of Q are the derivatives of the stages of y): the tangent vectors are the
exact linearisation of the computed trajectory, whatever their own local error
("internal numerical differentiation", Bock 1981; Hairer, Norsett and Wanner,
*Solving ODEs I*, Sec. II.6). So the step size needs to control the trajectory only,
as in a plain run. With DOP853 the tangent vectors are therefore carried at the norm
2^-20 (an exact scaling; the equations are linear), where ``atol`` hides them from
the error estimate, and the tolerances are scaled by sqrt(n / (n + n k)) to undo the
root-mean-square over the extra components: the run takes the steps a plain run of
the trajectory at the given tolerances takes (1.00x of its steps in
``benchmarks/chaos.py``, against 1.3x with the tangent vectors controlled too). This needs ``atol``
of the order of ``rtol`` or larger (the default); ``control_tangent=True`` controls
them as well. The sum of the exponents, which equals the mean trace of J exactly for
an accurate tangent map, is the check: the Lorenz system's is -(sigma + 1 + beta) to
1e-8 either way (tests/test_chaos_lyapunov.py).

**The re-orthonormalisation interval.** Between two QR steps the tangent vectors
grow like ``exp(lambda_i dt_orth)``, so the matrix ``Q`` has a condition number near
``exp((lambda_1 - lambda_k) dt_orth)`` when it is decomposed; keep that product below
about 20 (a condition number of 5e8, which leaves 8 digits). The default ``dt_orth =
1`` [s] (ChaosTools' default) suits the pendulum (exponents of a few 1/s) and the
Lorenz system (spread 15.5 1/s). The time between QR steps does not bias the result
(the products of the R factors are the same for any interval); it only sets the
resolution of the convergence curve and the cost of the Python loop: about 30 us per
QR step (``Integrator.advance`` 20 us, ``set_state`` 5 us, the compiled Gram-Schmidt
of :func:`~spatial_pendulum.chaos.tangent.reorthonormalise` 1 us), against 0.15 to
0.8 ms of integration per simulated second of the pendulum.

**The error.** ``error`` is the standard error of each exponent from a blocking
analysis (Flyvbjerg and Petersen, J. Chem. Phys. 91, 461, 1989) of the local rates
``log R_ii / dt_orth`` of the ``m`` QR intervals, whose time average the exponent is:
the series is averaged in pairs again and again (blocks of 1, 2, 4, ... intervals),
and at each level the standard error of the mean of the blocks, ``std / sqrt(blocks)``,
is computed (``blocking``, one row a level). Correlated rates (a slow, sticky stretch
of the orbit) make it grow with the block length, anticorrelated ones (the fast,
bounded part of ``log abs(Q)``, which telescopes) make it fall, until the blocks are longer
than the correlation time: the error is the last level, the longest blocks that
leave at least ``min_blocks`` (default 8) of them, m / 16 to m / 8 intervals each.
Checked against repeated runs (tests/test_chaos_lyapunov.py): over 80 orbits of the
plane double pendulum's chaotic sea, 200 s each, the spread of lambda_1 is 0.097 1/s
and the root mean square of this error 0.086, with 95 % of the orbits within 2
errors of the mean (the former ten-batch error: 0.082, 92.5 %); over 40 orbits of
1000 s, 0.039 against 0.040 (95 %, the ten-batch error 87.5 %). For the Lorenz
system (1000 s) the error is conservative, 0.0084 against a spread of 0.0045: its
rates' anticorrelation outlasts blocks of 64 s. NaN where ``m < min_blocks``.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from spatial_pendulum.chaos.tangent import (
    _check_system,
    pair_system,
    reorthonormalise,
    tangent_k,
    tangent_state,
    tangent_system,
)
from spatial_pendulum.errors import RunFailed
from spatial_pendulum.integrate import DOP853, Integrator, Solver, SolverError, System, solve
from spatial_pendulum.integrate.budget import FLOAT, Cost, intervals

__all__ = ["DEFAULT_SOLVER", "LyapunovSpectrum", "lyapunov_spectrum", "max_lyapunov"]

#: The default solver of every function of :mod:`spatial_pendulum.chaos` (see the
#: module's docstring).
DEFAULT_SOLVER = DOP853(rtol=1e-10, atol=1e-10)


def positive(name: str, value: Any, *, zero: bool = False) -> float:
    """``value`` as a finite float > 0 (>= 0 with ``zero``)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise SolverError(f"{name} must be a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v) or v < 0 or (v == 0 and not zero):
        raise SolverError(f"{name} must be a finite number {'>=' if zero else '>'} 0, "
                          f"got {value!r}")
    return v


def solver_or_default(solver: Any) -> Solver:
    if solver is None:
        return DEFAULT_SOLVER
    if not isinstance(solver, Solver):
        raise SolverError(f"solver must be a Solver (RK4, DOP853, ...), got "
                          f"{type(solver).__name__}")
    return solver


def solver_settings(solver: Solver) -> dict[str, Any]:
    return {"method": solver.name, **solver.options()}


def _interval(name: str, value: float, solver: Solver) -> float:
    dt = getattr(solver, "dt", None)
    if solver.fixed_step and dt is not None and value < dt:
        raise SolverError(f"{name} must be >= the solver's step dt = {dt!r} s, got {value!r}")
    return value


def check_times(t_total: Any, t_transient: Any, dt_orth: Any,
                solver: Solver) -> tuple[float, float, float]:
    """t_total > 0, t_transient >= 0 and dt_orth in [dt, t_total], as floats."""
    t_total = positive("t_total", t_total)
    t_transient = positive("t_transient", t_transient, zero=True)
    dt_orth = _interval("dt_orth", positive("dt_orth", dt_orth), solver)
    if dt_orth > t_total:
        raise SolverError(f"dt_orth must be <= t_total = {t_total!r} s, got {dt_orth!r}")
    return t_total, t_transient, dt_orth


def initial_state(y0: Any, n: int) -> np.ndarray:
    """``y0`` checked: n finite numbers, as a new float array."""
    if isinstance(y0, str | bytes):
        raise SolverError(f"y0 must be {n} numbers, got {y0!r}")
    if isinstance(y0, np.ndarray) and y0.dtype.kind not in "fiu":
        raise SolverError(f"y0 must be {n} numbers, got an array of dtype {y0.dtype}")
    if not isinstance(y0, np.ndarray) and isinstance(y0, Sequence) and any(
            isinstance(v, bool | np.bool_) or not isinstance(v, numbers.Real) for v in y0):
        raise SolverError(f"y0 must be {n} numbers, got {y0!r}")  # not "1.5" or True
    try:
        y = np.array(y0, dtype=np.float64)
    except (TypeError, ValueError):
        raise SolverError(f"y0 must be {n} numbers, got {y0!r}") from None
    if y.shape != (n,):
        raise SolverError(f"y0 must be {n} numbers (shape ({n},)), got shape {y.shape}")
    if not np.all(np.isfinite(y)):
        raise SolverError(f"all components of y0 must be finite, got {y.tolist()!r}")
    return y


def after_transient(system: System, y0: Any, t_transient: float,
                    solver: Solver) -> tuple[float, np.ndarray]:
    """(time, state) after the transient: ``y0`` itself when ``t_transient`` is 0.

    Either way the user's functions of ``system`` have had their bounds-checked first
    evaluation (``System.check_evaluation``; the pair and tangent systems built on
    them are the package's, which the Integrator does not check)."""
    if t_transient == 0.0:
        y = initial_state(y0, system.n)
        system.check_evaluation(0.0, y)
        return 0.0, y
    sol = solve(system, solver, y0, t_transient)
    if not sol.success:
        raise RunFailed(f"the transient failed: {sol.message}")
    return t_transient, np.array(sol.y_final)


def _failed(run: Integrator, what: str) -> RunFailed:
    return RunFailed(f"{what} failed: {run.message()}")


def _times(t0: float, t_total: float, dt: float, name: str, per: int = 1) -> np.ndarray:
    """``m = round(t_total / dt)`` (>= 1) equal intervals ending on t0 + t_total,
    refused before they are made where their memory (``per`` + 1 floats an interval:
    the times and what the loop keeps of each) or their number, the iterations of the
    loop, exceeds the budget (:mod:`spatial_pendulum.integrate.budget`); ``name``
    is the option (``"dt_orth"``, ``"dt_renorm"``)."""
    m = intervals(t_total / dt)
    Cost(name, f"{name} or t_total", f"{m:.3g} intervals of {dt:.3g} s over {t_total:.3g} s "
         f"x {per + 1} values of {FLOAT} bytes", nbytes=m * (per + 1) * FLOAT, steps=m).check()
    return t0 + t_total * np.arange(1, int(m) + 1) / m


@dataclass(frozen=True, eq=False)
class LyapunovSpectrum:
    """The result of :func:`lyapunov_spectrum`.

    Attributes
    ----------
    exponents : ndarray, shape (k,)
        Lyapunov exponents [1/s], sorted descending.
    pair_sums : ndarray, shape (n // 2,)
        ``exponents[i] + exponents[n - 1 - i]`` for i < n // 2 (the full spectrum
        only, k = n; empty otherwise): 0 for a Hamiltonian flow, whose spectrum comes
        in +/- pairs.
    error : ndarray, shape (k,)
        Blocking standard error of each exponent [1/s] (NaN with fewer than
        ``min_blocks`` QR intervals; module docstring).
    t : ndarray, shape (m,)
        Times of the convergence curve [s] (those of the QR steps; the transient
        excluded: the first is ``t_transient + dt_orth``).
    curve : ndarray, shape (m, k)
        Running estimates of the exponents at those times (the last row is
        ``exponents`` before sorting).
    t_total : float
        The averaging time [s] (after the transient).
    settings : mapping
        t_transient, dt_orth, k, n, min_blocks, the solver's method and options, and
        the solver's step counts.
    blocking : ndarray, shape (levels, k)
        The blocking analysis: the standard error [1/s] with blocks of 1, 2, 4, ...
        QR intervals (at least ``min_blocks`` of them); ``error`` is the last row.
    """

    exponents: np.ndarray
    pair_sums: np.ndarray
    error: np.ndarray
    t: np.ndarray
    curve: np.ndarray
    t_total: float
    settings: Mapping[str, Any] = field(default_factory=dict)
    blocking: np.ndarray = field(default_factory=lambda: np.empty((0, 0)))

    @property
    def sum(self) -> float:
        """The sum of the exponents [1/s]: the mean of the trace of the Jacobian (the
        rate of phase-space volume change; 0 for a Hamiltonian flow, k = n)."""
        return float(np.sum(self.exponents))

    def to_dict(self) -> dict[str, Any]:
        """``{"exponents", "pair_sums", "t_total", "error"}`` in 1/s and s (JSON)."""
        return {"exponents": self.exponents.tolist(), "pair_sums": self.pair_sums.tolist(),
                "t_total": self.t_total, "error": self.error.tolist()}


#: The tangent vectors' norm inside an adaptive run that controls the error of the
#: trajectory only (a power of 2: scaling by it is exact; module docstring).
TANGENT_SCALE = 2.0 ** -20


def tangent_run_solver(solver: Solver, n: int, size: int,
                       control_tangent: bool) -> tuple[Solver, float]:
    """The solver of the tangent run and the scale of its tangent vectors.

    With a solver whose error estimate is a root-mean-square norm
    (``Solver.rms_error_norm``: DOP853) and ``control_tangent`` False, the tangent
    vectors are carried at the norm :data:`TANGENT_SCALE`, where the error estimate
    (its terms divided by ``atol + rtol |x_i|``) does not see them, and the tolerances
    are multiplied by sqrt(n / size) (``Solver.with_tolerance_scale``), which the
    root-mean-square norm over ``size`` components instead of ``n`` asks for: the run
    then takes the steps of a plain run of the trajectory at the given tolerances.
    Any other solver is unchanged (fixed-step methods; Vern9, whose norm is an RMS
    norm too but which does not declare it, so that its spectra keep their bits)."""
    if control_tangent or not solver.rms_error_norm:
        return solver, 1.0
    return solver.with_tolerance_scale(math.sqrt(n / size)), TANGENT_SCALE


def initial_vectors(n: int, k: int) -> np.ndarray:
    """The k orthonormal tangent vectors the QR loop starts from (n, k): the Q factor
    of a fixed pseudo-random matrix (seed 0), the same on every call. Generic, as the
    random vectors of ChaosTools: a coordinate vector may lie in an invariant
    subspace (for the pendulum on a vertical axis, (1, 0, 0, 0), a shift of theta, is
    a symmetry and never grows), where a single vector would never find the largest
    exponent."""
    a = np.random.default_rng(0).standard_normal((n, n))[:, :k]
    q, r = np.linalg.qr(a)
    return np.ascontiguousarray(q * np.sign(np.diagonal(r)))


def benettin(system: System, y0: Any, *, t_total: float, t_transient: float, dt_orth: float,
             solver: Solver, k: int, control_tangent: bool = False,
             ) -> tuple[np.ndarray, np.ndarray, dict[str, int], float]:
    """The QR loop (inputs already checked): the times of the QR steps, log |R_ii| per
    interval (m, k), the solver's counts and the start time t0 (after the transient)."""
    n = system.n
    t0, y = after_transient(system, y0, t_transient, solver)
    ts = tangent_system(system, k)
    run_solver, scale = tangent_run_solver(solver, n, ts.n, control_tangent)
    run = Integrator(ts, run_solver, tangent_state(y, scale * initial_vectors(n, k)),
                     t0 + t_total, t0=t0)
    stops = _times(t0, t_total, dt_orth, "dt_orth", per=k)
    m = stops.size
    logs = np.empty((m, k))
    times = np.empty(m)
    for i in range(m):
        status = run.advance(None if i == m - 1 else float(stops[i]))
        if status != 0:
            raise _failed(run, "the tangent integration")
        x = run.y
        if not reorthonormalise(x, n, k, scale, logs[i]):
            raise RunFailed(f"the tangent vectors became degenerate at t = {run.t:.6g} s "
                            f"(a vector of norm 0 or not finite): reduce dt_orth")
        run.set_state(x)
        times[i] = run.t
    return times, logs, run.stats, t0


def blocking_levels(rates: np.ndarray, min_blocks: int) -> np.ndarray:
    """The blocking analysis of the mean of each column of ``rates`` (m, k): one row a
    level, ``std(ddof=1) / sqrt(b)`` of its ``b >= min_blocks`` blocks, the rows
    averaged in pairs from one level to the next (an odd last row dropped); no rows
    where ``m < min_blocks`` (module docstring)."""
    x = np.asarray(rates, dtype=float)
    rows = []
    while x.shape[0] >= min_blocks:
        rows.append(x.std(axis=0, ddof=1) / math.sqrt(x.shape[0]))
        b = x.shape[0] // 2
        x = 0.5 * (x[0:2 * b:2] + x[1:2 * b:2])
    return np.array(rows).reshape(len(rows), x.shape[1])


def blocking_error(levels: np.ndarray) -> np.ndarray:
    """The error of a blocking analysis: its last level (NaN without levels)."""
    return np.array(levels[-1]) if levels.shape[0] else np.full(levels.shape[1], np.nan)


def _levels(times: np.ndarray, logs: np.ndarray, t0: float, min_blocks: int) -> np.ndarray:
    starts = np.concatenate([[t0], times])
    return blocking_levels(logs / np.diff(starts)[:, None], min_blocks)


def lyapunov_spectrum(system: System, y0: Any, *, t_total: float, t_transient: float = 0.0,
                      dt_orth: float = 1.0, solver: Solver | None = None, k: int | None = None,
                      min_blocks: int = 8, control_tangent: bool = False) -> LyapunovSpectrum:
    """The ``k`` largest Lyapunov exponents of ``system`` from ``y0`` by Benettin's
    method with QR re-orthonormalisation.

    Parameters
    ----------
    system : integrate.System
        Any system (a user's own ODE too): with its ``jac`` and no inputs, or without
        ``jac``, with the automatic Jacobian of its field (:func:`~spatial_pendulum.
        chaos.tangent.tangent_system`).
    y0 : array_like, shape (n,)
    t_total : float
        Averaging time [s], after the transient.
    t_transient : float
        Time [s] integrated first (the state only, no tangent vectors), default 0.
    dt_orth : float
        Time between two QR steps [s], default 1 (module docstring).
    solver : Solver, optional
        Any solver (RK4, DOP853, the implicit methods, ...); default
        :data:`DEFAULT_SOLVER`.
    k : int, optional
        Number of exponents, 1 to n (default n).
    min_blocks : int
        The least number of blocks of a level of the blocking error (default 8,
        >= 2; module docstring).
    control_tangent : bool
        With DOP853: also control the error of the tangent vectors (default False:
        the steps are those of the trajectory; module docstring).

    Raises
    ------
    SolverError
        Bad input (a ``jac`` with inputs, bad times or k).
    RunFailed
        The integration failed (a non-finite state), or the tangent vectors became
        degenerate.
    """
    system = _check_system(system, "tangent")
    solver = solver_or_default(solver)
    t_total, t_transient, dt_orth = check_times(t_total, t_transient, dt_orth, solver)
    k = tangent_k(system.n, k)
    if isinstance(min_blocks, bool) or not isinstance(min_blocks, numbers.Integral) \
            or min_blocks < 2:
        raise SolverError(f"min_blocks must be an integer >= 2, got {min_blocks!r}")
    times, logs, stats, t0 = benettin(system, y0, t_total=t_total, t_transient=t_transient,
                                         dt_orth=dt_orth, solver=solver, k=k,
                                         control_tangent=bool(control_tangent))
    n = system.n
    curve = np.cumsum(logs, axis=0) / (times - t0)[:, None]
    final = curve[-1]
    order = np.argsort(-final, kind="stable")
    exponents = final[order]
    blocking = _levels(times, logs, t0, int(min_blocks))[:, order]
    error = blocking_error(blocking)
    pair_sums = (exponents[: n // 2] + exponents[::-1][: n // 2] if k == n else np.empty(0))
    settings = MappingProxyType({
        "t_transient": t_transient, "dt_orth": float((times[-1] - t0) / times.size),
        "k": k, "n": n, "min_blocks": int(min_blocks),
        "control_tangent": bool(control_tangent),
        "solver": MappingProxyType(solver_settings(solver)),
        "stats": MappingProxyType(dict(stats)),
    })
    for a in (exponents, pair_sums, error, times, curve, blocking):
        a.flags.writeable = False
    return LyapunovSpectrum(exponents=exponents, pair_sums=pair_sums, error=error, t=times,
                            curve=curve, t_total=float(times[-1] - t0), settings=settings,
                            blocking=blocking)


def perturbed(y: np.ndarray, d0: float, direction: Any) -> np.ndarray:
    """``y`` moved by ``d0`` along ``direction`` (default (1, ..., 1) / sqrt(n), as
    ChaosTools' default initial test point)."""
    n = y.size
    if direction is None:
        u = np.full(n, 1.0 / math.sqrt(n))
    else:
        u = np.array(direction, dtype=np.float64).reshape(-1)
        norm = float(np.linalg.norm(u)) if u.size == n else 0.0
        if u.size != n or not math.isfinite(norm) or norm == 0.0:
            raise SolverError(f"direction must be {n} finite numbers, not all 0, got "
                              f"{direction!r}")
        u = u / norm
    y1 = y + d0 * u
    if np.linalg.norm(y1 - y) == 0.0:
        raise SolverError(f"d0 = {d0!r} is below the resolution of the state")
    return y1


def max_lyapunov(system: System, y0: Any, *, t_total: float, d0: float = 1e-9,
                 dt_renorm: float = 1.0, t_transient: float = 0.0,
                 solver: Solver | None = None, d_lower: float | None = None,
                 d_upper: float | None = None, direction: Any = None) -> float:
    """The largest Lyapunov exponent [1/s] from two nearby trajectories (ChaosTools'
    ``lyapunov``).

    The second trajectory starts ``d0`` (Euclidean norm of the state) from the first
    along ``direction`` (default (1, ..., 1) / sqrt(n)); both are integrated together
    on the same steps (:func:`~spatial_pendulum.chaos.tangent.pair_system`). Every
    ``dt_renorm`` [s] their separation d is checked; when it has left ``[d_lower,
    d_upper]`` (default ``[1e-3 d0, 1e3 d0]``), ``log(d / d0)`` is added up and the
    second is moved back to ``d0`` along the separation. The result is the sum,
    with the last ``log(d / d0)``, over ``t_total``. No Jacobian is needed.
    """
    system = _check_system(system, "pair")
    solver = solver_or_default(solver)
    t_total = positive("t_total", t_total)
    t_transient = positive("t_transient", t_transient, zero=True)
    d0 = positive("d0", d0)
    dt_renorm = _interval("dt_renorm", positive("dt_renorm", dt_renorm), solver)
    lower = 1e-3 * d0 if d_lower is None else positive("d_lower", d_lower)
    upper = 1e3 * d0 if d_upper is None else positive("d_upper", d_upper)
    if not lower <= d0 <= upper:
        raise SolverError(f"d0 must lie in [d_lower, d_upper] = [{lower!r}, {upper!r}], "
                          f"got {d0!r}")
    n = system.n
    t0, y = after_transient(system, y0, t_transient, solver)
    run = Integrator(pair_system(system), solver, np.concatenate([y, perturbed(y, d0, direction)]),
                     t0 + t_total, t0=t0)
    stops = _times(t0, t_total, dt_renorm, "dt_renorm")
    total = 0.0
    for i in range(stops.size):
        last = i == stops.size - 1
        if run.advance(None if last else float(stops[i])) != 0:
            raise _failed(run, "the two-trajectory integration")
        x = run.y
        diff = x[n:] - x[:n]
        d = float(np.linalg.norm(diff))
        if not math.isfinite(d) or d == 0.0:
            raise RunFailed(f"the separation of the two trajectories became {d!r} at "
                            f"t = {run.t:.6g} s")
        if last:
            total += math.log(d / d0)
        elif d < lower or d > upper:
            total += math.log(d / d0)
            x[n:] = x[:n] + diff * (d0 / d)
            run.set_state(x)
    return total / (run.t - t0)
