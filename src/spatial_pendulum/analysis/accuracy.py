"""Work-precision study against the exact reference (vertical fixed axis only).

For one configuration every integrator runs from y0 to t_end at several steps or
tolerances; its error is measured against the exact state at t_end from
:mod:`spatial_pendulum.analysis.exact` (reduction to quadratures), and its cost as wall
time and right-hand-side evaluations. The project's compiled integrators (every
solver of :data:`~spatial_pendulum.integrate.SOLVERS`, on the grid of
:meth:`StudySettings.grid`) run beside
SciPy's ``solve_ivp`` (DOP853, Radau, LSODA, with the compiled rhs and Jacobian
wrapped for Python) and heyoka's Taylor
integrator (built from the same generated equations), in the same process, so
that their timings compare on the same machine.

Error measure: the phase-space distance at t_end in radians,

    e = max(|d theta|, |d phi|, |d theta_dot| / Omega, |d phi_dot| / Omega),

with Omega = 2 pi / T the angular frequency of the exact motion of phi.

Wall time: the least of repeated runs (repeated until 0.1 s is spent, at most
``repeats`` times), after a warm-up run, so that compilation (numba, heyoka's
LLVM) is excluded; heyoka's construction time is recorded separately.

Right-hand-side evaluations: for the midpoint rule and the Gauss methods,
evaluations of the canonical field (each one rhs and one jac call of the
generated equations, those in its
finite-difference Newton matrices included); heyoka's Taylor method evaluates
no right-hand side (it computes Taylor coefficients): it appears in the wall-time
panel only.

A second study integrates 10^3 periods with RK4, DOP853, the midpoint rule and
Gauss6 and records |E(t) - E(0)|: the symplectic methods' errors stay bounded,
the others drift.

This module computes only: the figures are in :mod:`spatial_pendulum.viz.accuracy`,
the files (``accuracy.json``, ``work_precision.csv``, the PNGs) are written by
:mod:`spatial_pendulum.reports.accuracy`.
"""

from __future__ import annotations

import math
import os
import platform
import time
import types
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from spatial_pendulum.analysis.exact import Orbit, orbit
from spatial_pendulum.errors import SolverError
from spatial_pendulum.model.compiled import Model
from spatial_pendulum.model.params import PendulumParams

SCIPY_METHODS = ("DOP853", "Radau", "LSODA")
#: Spend at least this long on repeated timings of one setting [s].
_TIMING_BUDGET_S = 0.1


@dataclass(frozen=True)
class StudySettings:
    """The grids of a study (steps in s, tolerances rtol = atol)."""

    rk4_dts: tuple[float, ...] = (2e-2, 1e-2, 5e-3, 2e-3, 1e-3, 5e-4, 2e-4)
    midpoint_dts: tuple[float, ...] = (2e-2, 1e-2, 5e-3, 2e-3, 1e-3, 5e-4, 2e-4, 1e-4)
    gauss4_dts: tuple[float, ...] = (1e-1, 5e-2, 2e-2, 1e-2, 5e-3, 2e-3, 1e-3)
    gauss6_dts: tuple[float, ...] = (2e-1, 1e-1, 5e-2, 2e-2, 1e-2, 5e-3, 2e-3)
    gauss8_dts: tuple[float, ...] = (2e-1, 1e-1, 5e-2, 2e-2, 1e-2, 5e-3)
    dop853_tols: tuple[float, ...] = (1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11,
                                      1e-12, 1e-13)
    vern9_tols: tuple[float, ...] = (1e-6, 1e-8, 1e-9, 1e-10, 1e-11, 1e-12, 1e-13, 1e-14,
                                     1e-15)
    taylor_tols: tuple[float, ...] = (1e-6, 1e-8, 1e-10, 1e-12, 1e-13, 1e-14, 1e-15, 1e-16)
    scipy_tols: tuple[float, ...] = (1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11,
                                     1e-12, 1e-13)
    radau_tols: tuple[float, ...] = (1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10)
    scipy_methods: tuple[str, ...] = SCIPY_METHODS
    heyoka_tols: tuple[float, ...] = (1e-4, 1e-6, 1e-8, 1e-10, 1e-12, 1e-14, 1e-16)
    #: The grid of a registered solver without a field of its own above.
    fixed_step_dts: tuple[float, ...] = (2e-2, 1e-2, 5e-3, 2e-3, 1e-3)
    adaptive_tols: tuple[float, ...] = (1e-6, 1e-8, 1e-10, 1e-12)
    repeats: int = 5
    long_periods: int = 1000
    long_steps_per_period: int = 100
    long_dop853_rtol: float = 1e-9
    long_samples_per_period: int = 32


    def grid(self, method: str) -> tuple[float, ...]:
        """The steps [s] of the fixed-step solver ``method`` of
        :data:`~spatial_pendulum.integrate.SOLVERS`, or the tolerances (rtol = atol) of
        an adaptive one: its own field ``<method>_dts`` or ``<method>_tols`` where the
        settings have one, else :attr:`fixed_step_dts` or :attr:`adaptive_tols`."""
        from spatial_pendulum.integrate import SOLVERS

        fixed = SOLVERS[method].fixed_step
        own = getattr(self, f"{method}_{'dts' if fixed else 'tols'}", None)
        if own is not None:
            return tuple(own)
        return self.fixed_step_dts if fixed else self.adaptive_tols


DEFAULT_SETTINGS = StudySettings()


@dataclass(frozen=True)
class Point:
    """One integrator at one setting."""

    integrator: str
    setting: str
    value: float
    error: float
    wall_time: float
    nfev: int | None
    nsteps: int | None
    extra: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class EnergyRun:
    """|E(t) - E(0)| along a long run [J]."""

    integrator: str
    setting: str
    t: np.ndarray
    energy_error: np.ndarray
    wall_time: float
    nfev: int

    def growth(self) -> tuple[float, float]:
        """Max error over the first and over the last tenth of the run [J]."""
        n = max(1, self.t.size // 10)
        return float(self.energy_error[:n].max()), float(self.energy_error[-n:].max())


@dataclass(frozen=True)
class Study:
    """A work-precision study and its long-run energy study."""

    params: PendulumParams
    y0: tuple[float, float, float, float]
    t_end: float
    orbit: Orbit
    reference: tuple[float, float, float, float]
    points: tuple[Point, ...]
    energy_runs: tuple[EnergyRun, ...]
    environment: dict[str, Any]

    def to_dict(self) -> dict[str, Any]:
        o = self.orbit
        return {
            "t_end": self.t_end,
            "y0": list(self.y0),
            "exact": {**o.summary(), "energy": o.energy, "p_theta": o.p_theta,
                      "state_at_t_end": list(self.reference)},
            "error_measure": "max(|d theta|, |d phi|, |d theta_dot|/Omega, |d phi_dot|/Omega) "
                             "[rad], Omega = 2 pi / period",
            "points": [asdict(p) for p in self.points],
            "energy_runs": [
                {"integrator": r.integrator, "setting": r.setting, "wall_time": r.wall_time,
                 "nfev": r.nfev, "max_energy_error_first_tenth": r.growth()[0],
                 "max_energy_error_last_tenth": r.growth()[1]}
                for r in self.energy_runs
            ],
            "environment": self.environment,
        }


def _timed(fn: Callable[[], Any], repeats: int) -> tuple[Any, float]:
    """(result, least wall time) of ``fn`` after one warm-up call."""
    result = fn()
    best = math.inf
    spent = 0.0
    for _ in range(max(1, repeats)):
        t0 = time.perf_counter()
        result = fn()
        dt = time.perf_counter() - t0
        best = min(best, dt)
        spent += dt
        if spent >= _TIMING_BUDGET_S:
            break
    return result, best


def _error(y: np.ndarray, ref: np.ndarray, omega: float) -> float:
    d = np.abs(np.asarray(y, dtype=float) - ref)
    return float(max(d[0], d[1], d[2] / omega, d[3] / omega))


def heyoka_system(params: PendulumParams) -> tuple[list, list]:
    """heyoka variables and right-hand sides built from the generated equations.

    ``_equations.rhs`` is plain Python on ``math``; run with heyoka's ``cos`` and
    ``sin`` in place of ``math``'s and heyoka variables as the state, it returns
    heyoka expressions of exactly the same formulas (parameters as numbers).
    """
    import heyoka as hy

    from spatial_pendulum.model import _equations as _eq

    shim = types.SimpleNamespace(cos=hy.cos, sin=hy.sin)
    glb = dict(_eq.rhs.__globals__)
    glb["math"] = shim
    fn = types.FunctionType(_eq.rhs.__code__, glb)
    state = list(hy.make_vars(*_eq.STATE))
    out: list = [None] * 4
    fn(0.0, state, list(params.vector), out)
    return state, out


def environment() -> dict[str, Any]:
    """Versions and machine of a timing run."""
    import numba
    import scipy

    env: dict[str, Any] = {"python": platform.python_version(), "numpy": np.__version__,
                           "scipy": scipy.__version__, "numba": numba.__version__,
                           "machine": platform.machine(), "processor": platform.processor(),
                           "cpu_count": os.cpu_count()}
    try:
        import heyoka

        env["heyoka"] = heyoka.__version__
    except ImportError:
        env["heyoka"] = None
    return env


def work_precision(system: Model | PendulumParams, y0: Sequence[float] | np.ndarray,
                   t_end: float, *,
                   settings: StudySettings = DEFAULT_SETTINGS,
                   progress: Callable[[str], None] | None = None) -> Study:
    """Run the work-precision and the long-run energy studies.

    Parameters
    ----------
    system : Model or PendulumParams
        With tilt = 0 (the exact reference needs a conserved p_theta).
    y0 : array_like, shape (4,)
        A librating or rotating initial state (not an equilibrium or separatrix).
    t_end : float
        Time of the error measurement [s].
    settings : StudySettings
    progress : callable, optional
        Called with a short text before each integrator.

    Returns
    -------
    Study
    """
    from spatial_pendulum.integrate import SOLVERS
    from spatial_pendulum.simulation.simulate import simulate

    model = system if isinstance(system, Model) else Model(system)
    o = orbit(model, y0)
    if o.period is None:
        raise SolverError("the initial state is an equilibrium: there is no motion whose "
                          "error could be measured")
    t_end = float(t_end)
    ref = o.state(t_end)[0]
    omega = 2 * math.pi / o.period
    y0a = np.array(o.y0)
    say = progress or (lambda _msg: None)
    points: list[Point] = []

    def ours(method: str, values: Sequence[float]) -> None:
        say(f"{method} ({len(values)} settings)")
        for v in values:
            kw: dict[str, Any] = ({"dt": v} if SOLVERS[method].fixed_step
                                  else {"rtol": v, "atol": v})
            def go(kw: dict[str, Any] = kw) -> Any:
                return simulate(model, y0a, t_end, method=method, t_eval=[t_end], **kw)

            run, wall = _timed(go, settings.repeats)
            name = "dt" if "dt" in kw else "tol"
            if not run.success:
                say(f"warning: {method} {name}={v:g} failed and is left out: {run.message}")
                continue
            extra = {k: run.stats[k] for k in ("njev", "newton_iterations") if k in run.stats}
            points.append(Point(method, f"{name}={v:g}", v, _error(run.y[-1], ref, omega), wall,
                                run.nfev, run.nsteps, extra))

    for method in SOLVERS:
        ours(method, settings.grid(method))
    points += _scipy_points(model, y0a, t_end, ref, omega, settings, say)
    points += _heyoka_points(model.params, y0a, t_end, ref, omega, settings, say)
    energy_runs = long_run_energy(model, y0a, o, settings=settings, progress=say)
    return Study(params=model.params, y0=o.y0, t_end=t_end, orbit=o,
                 reference=tuple(float(v) for v in ref),  # type: ignore[arg-type]
                 points=tuple(points), energy_runs=energy_runs, environment=environment())


def _scipy_points(model: Model, y0: np.ndarray, t_end: float, ref: np.ndarray, omega: float,
                  settings: StudySettings, say: Callable[[str], None]) -> list[Point]:
    from scipy.integrate import solve_ivp

    p = model.p
    rhs, jac = model.rhs, model.jac

    def fun(t: float, y: np.ndarray) -> np.ndarray:
        out = np.empty(4)
        rhs(t, np.ascontiguousarray(y, dtype=np.float64), p, out)
        return out

    def jacobian(t: float, y: np.ndarray) -> np.ndarray:
        out = np.empty((4, 4))
        jac(t, np.ascontiguousarray(y, dtype=np.float64), p, out)
        return out

    points = []
    for method in settings.scipy_methods:
        tols = settings.radau_tols if method == "Radau" else settings.scipy_tols
        say(f"scipy {method} ({len(tols)} settings)")
        for tol in tols:
            kw: dict[str, Any] = {"method": method, "rtol": tol, "atol": tol}
            if method in ("Radau", "LSODA"):
                kw["jac"] = jacobian
            def go(kw: dict[str, Any] = kw) -> Any:
                return solve_ivp(fun, (0.0, t_end), y0, **kw)

            sol, wall = _timed(go, settings.repeats)
            if not sol.success:
                say(f"warning: scipy-{method} tol={tol:g} failed and is left out: {sol.message}")
                continue
            points.append(Point(f"scipy-{method}", f"tol={tol:g}", tol,
                                _error(sol.y[:, -1], ref, omega), wall, int(sol.nfev),
                                int(sol.t.size - 1), {"njev": int(sol.njev)}))
    return points


def _heyoka_points(params: PendulumParams, y0: np.ndarray, t_end: float, ref: np.ndarray,
                   omega: float, settings: StudySettings, say: Callable[[str], None]
                   ) -> list[Point]:
    if not settings.heyoka_tols:
        return []
    try:
        import heyoka as hy
    except ImportError:  # optional: the study runs without it
        say("heyoka not installed: skipped")
        return []
    state, rhs = heyoka_system(params)
    sys_ = list(zip(state, rhs, strict=True))
    say(f"heyoka ({len(settings.heyoka_tols)} settings)")
    points = []
    for tol in settings.heyoka_tols:
        t0 = time.perf_counter()
        ta = hy.taylor_adaptive(sys_, list(y0), tol=tol)
        build = time.perf_counter() - t0

        def go(ta=ta) -> tuple[Any, np.ndarray]:
            ta.time = 0.0
            ta.state[:] = y0
            res = ta.propagate_until(t_end)
            return res, np.array(ta.state)

        (res, yend), wall = _timed(go, settings.repeats)
        if res[0] != hy.taylor_outcome.time_limit:
            say(f"warning: heyoka tol={tol:g} stopped with {res[0]} and is left out")
            continue
        points.append(Point("heyoka", f"tol={tol:g}", tol, _error(yend, ref, omega), wall,
                            None, int(res[3]), {"order": int(ta.order), "build_time": build}))
    return points


def long_run_energy(system: Model | PendulumParams, y0: Sequence[float] | np.ndarray,
                    o: Orbit | None = None,
                    *, settings: StudySettings = DEFAULT_SETTINGS,
                    progress: Callable[[str], None] | None = None) -> tuple[EnergyRun, ...]:
    """|E(t) - E(0)| over ``settings.long_periods`` periods for RK4 and the midpoint
    rule (step T / long_steps_per_period), DOP853 (rtol = atol =
    long_dop853_rtol) and Gauss6 (step T / (long_samples_per_period + 1/2), a sample
    on every step end, where its value is the step's, not the cubic interpolant's;
    not T / N: Gauss6's numerical period differs from T by only O(h^6), so a step
    that divides the period keeps the run in a step-size resonance, where the
    energy error wanders far above its O(h^6) level: measured on the paper's case
    over 1000 periods, 5.1e-6 J growing to 3.6e-4 J at T/32, 5.1e-6 J throughout at
    T/31 and 7.5e-6 J at T/29)."""
    from spatial_pendulum.simulation.simulate import simulate

    model = system if isinstance(system, Model) else Model(system)
    o = o or orbit(model, y0)
    if o.period is None:
        raise SolverError("the initial state is an equilibrium: no period to run over")
    T = o.period
    t_end = settings.long_periods * T
    dt = T / settings.long_steps_per_period
    out_dt = T / settings.long_samples_per_period
    dt_gauss = T / (settings.long_samples_per_period + 0.5)
    say = progress or (lambda _msg: None)
    runs = []
    cases: tuple[tuple[str, dict[str, Any], str], ...] = (
        ("rk4", {"dt": dt}, f"dt=T/{settings.long_steps_per_period}"),
        ("dop853", {"rtol": settings.long_dop853_rtol, "atol": settings.long_dop853_rtol},
         f"tol={settings.long_dop853_rtol:g}"),
        ("midpoint", {"dt": dt}, f"dt=T/{settings.long_steps_per_period}"),
        ("gauss6", {"dt": dt_gauss, "output_dt": dt_gauss},
         f"dt=T/{settings.long_samples_per_period + 0.5:g}"),
    )
    for method, kw, setting in cases:
        say(f"long run: {method}, {settings.long_periods} periods")
        t0 = time.perf_counter()
        run = simulate(model, y0, t_end, method=method, **{"output_dt": out_dt, **kw})
        wall = time.perf_counter() - t0
        if not run.success:
            raise SolverError(f"long run with {method} failed: {run.message}")
        runs.append(EnergyRun(method, setting, run.t / T, np.abs(run.energy - run.energy[0]),
                              wall, run.nfev))
    return tuple(runs)


def energy_envelope(run: EnergyRun) -> tuple[np.ndarray, np.ndarray]:
    """(k, max of |E - E(0)| over the samples in ((k - 1) T, k T]) for k = 1, 2, ...:
    the envelope, free of the aliasing of an error that oscillates within each
    period."""
    keep = run.t > 0
    k = np.maximum(np.ceil(run.t[keep] * (1 - 1e-12)).astype(np.int64), 1)
    env = np.zeros(int(k.max()) + 1)
    np.maximum.at(env, k, run.energy_error[keep])
    return np.arange(1, env.size, dtype=float), env[1:]
