"""``simulate``: the pendulum as one client of :mod:`spatial_pendulum.integrate`.

It builds the pendulum's :class:`~spatial_pendulum.integrate.System` (in canonical
coordinates for the symplectic midpoint rule), the solver from the registry
:data:`~spatial_pendulum.integrate.SOLVERS` and the output grid, calls
:func:`~spatial_pendulum.integrate.solve` and labels the result as a
:class:`~spatial_pendulum.simulation.trajectory.Trajectory`.
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable, Hashable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, cast

import numpy as np

from spatial_pendulum.errors import SolverError
from spatial_pendulum.integrate import SOLVERS, Integrator, make_solver
from spatial_pendulum.integrate.budget import FLOAT, Cost
from spatial_pendulum.integrate.integrator import _state, check_saveat
from spatial_pendulum.integrate.solvers import RTOL_MIN, Solver, real
from spatial_pendulum.integrate.times import UniformTimes
from spatial_pendulum.model.compiled import STATE_NAMES, Model, evaluate_invariants
from spatial_pendulum.model.forces import Forces
from spatial_pendulum.model.params import PendulumParams
from spatial_pendulum.simulation.trajectory import Trajectory

__all__ = ["DEFAULT_METHOD", "METHODS", "RTOL_MIN", "Chunk", "Plan", "ProgressBar", "Stream",
           "output_grid", "prepare", "resolve_solver", "sampling", "simulate", "solver_for",
           "stream"]

#: The method names: the keys of the registry :data:`~spatial_pendulum.integrate.SOLVERS`
#: when this module was imported (the registry itself is the one list).
METHODS = tuple(SOLVERS)
DEFAULT_SAMPLES = 1000
#: Most output samples of one run (t_end / output_dt): 1e8 samples take 6.4 GB.
MAX_SAMPLES = 10**8
_PROGRESS_AFTER_S = 1.0  # show a bar once a run has taken this long and is not done
_STATE_SHAPE = f"{len(STATE_NAMES)} numbers ({', '.join(STATE_NAMES)})"
#: The one-line refusal of a symplectic method (``Solver.symplectic``) for a forced
#: pendulum: ``FORCED_SYMPLECTIC.format(method=name)``.
FORCED_SYMPLECTIC = ("method {method!r} integrates the pendulum in canonical coordinates "
                     "(q, p), which hold only without forces, but friction or a torque acts "
                     "on a joint: use method 'dop853' or 'rk4'")


def output_grid(t_end: float, output_dt: float) -> np.ndarray:
    """Return the times 0, dt, 2 dt, ... up to t_end (included).

    Each sample is computed as k*dt
    (:class:`~spatial_pendulum.integrate.times.UniformTimes`, as an array).
    """
    return np.asarray(UniformTimes(0.0, output_dt, t_end))


def sampling(t_end: Any, output_dt: Any = None, t_eval: Any = None, *,
             grid: bool = True) -> tuple[float, float | None, Any]:
    """Check ``t_end`` and the output sampling; return (t_end, output_dt, times).

    The times are an array for ``t_eval``, :class:`UniformTimes` (computed when
    needed) for ``output_dt``.

    ``output_dt`` (default t_end / 1000) or ``t_eval``, not both; ``grid=False``
    checks without allocating the samples (for configuration files).
    """
    t_end = real("t_end", t_end)
    if t_end <= 0:
        raise SolverError(f"t_end must be > 0 s, got {t_end!r}")
    if t_eval is not None and output_dt is not None:
        raise SolverError("give either t_eval or output_dt, not both")
    if t_eval is not None:
        times = check_saveat(t_eval, 0.0, t_end, name="t_eval")
        return t_end, None, times
    dt_out = real("output_dt", t_end / DEFAULT_SAMPLES if output_dt is None else output_dt)
    if not 0 < dt_out <= t_end:
        raise SolverError(f"output_dt must lie in (0, t_end = {t_end!r}] s, got {dt_out!r}")
    if t_end / dt_out > MAX_SAMPLES:
        raise SolverError(
            f"output_dt must be >= t_end / {MAX_SAMPLES:.0e} = {t_end / MAX_SAMPLES:.3g} s "
            f"(at most {MAX_SAMPLES:.0e} samples), got {dt_out!r}"
        )
    return t_end, dt_out, (UniformTimes(0.0, dt_out, t_end) if grid else None)


def solver_for(method: Any, t_end: float, *, solver: Any = None, **options: Any) -> Solver:
    """Return the solver of ``method`` with ``options``, checked against [0, t_end].

    Or ``solver`` itself, a solver object given instead of them
    (:func:`resolve_solver`). An option given as None takes its default: the one rule
    for the API, configs and the commands.
    """
    chosen, _ = resolve_solver(method, solver, options)
    chosen.check_span(t_end)
    return chosen


#: The method of :func:`simulate` and ``simulate_batch`` when neither ``method`` nor
#: ``solver`` is given.
DEFAULT_METHOD = "dop853"


def resolve_solver(method: Any, solver: Any, options: Mapping[str, Any]
                   ) -> tuple[Solver, Mapping[str, Any]]:
    """Return the solver of a run and its options.

    The one place where the API's method names and solver objects meet
    (:func:`simulate`, :func:`prepare`, ``simulate_batch``, :func:`solver_for`).
    Either ``solver``, an instance of a class of
    :data:`~spatial_pendulum.integrate.SOLVERS` (as :func:`~spatial_pendulum.integrate.solve`
    and the chaos functions take it), or ``make_solver(method, **options)`` (method
    default :data:`DEFAULT_METHOD`; made once per method and options). A solver
    given with a method or any option not None is a one-line :class:`SolverError`
    naming them: the object carries its method and options. Both ways give equal
    solvers, so the same bits.
    """
    if solver is None:
        return _solver(DEFAULT_METHOD if method is None else method, dict(options))
    given = [(k, v) for k, v in (("method", method), *options.items()) if v is not None]
    if given:
        both = ", ".join(f"{k}={_short(v)}" for k, v in given)
        raise SolverError(f"give either solver or method and its options, not both: got "
                          f"solver={_short(solver)} and {both} (the solver carries its "
                          "method and options)")
    if not isinstance(solver, Solver) or SOLVERS.get(solver.name) is not type(solver):
        raise SolverError(f"solver must be a solver of integrate.SOLVERS "
                          f"({', '.join(c.__name__ for c in SOLVERS.values())}), got "
                          f"{_short(solver)} of type {type(solver).__name__}")
    return solver, MappingProxyType(solver.options())


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def _solver(method: Any, options: dict[str, Any]) -> tuple[Solver, Mapping[str, Any]]:
    """``make_solver(method, **options)`` and its options, made once per method and options.

    Solvers are frozen: one serves every run that names the same options. The key
    holds each value's type with it (True == 1 and 1 == 1.0, but only 1.0 is a valid
    step); values that cannot be hashed are checked afresh.
    """
    if isinstance(method, str):
        try:
            key: tuple[tuple[str, type, Any], ...] = tuple(
                (k, type(v), v) for k, v in options.items())
            # the class is part of the key: a name registered again is another method
            return _cached_solver(method, cast(Hashable, SOLVERS.get(method)), key)
        except TypeError:  # an unhashable value: make_solver says what is wrong with it
            pass
    solver = make_solver(method, **options)
    return solver, solver.options()


@functools.lru_cache(maxsize=256)
def _cached_solver(method: str, cls: Any,
                   options: tuple[tuple[str, type, Any], ...]
                   ) -> tuple[Solver, Mapping[str, Any]]:
    solver = make_solver(method, **{k: v for k, _, v in options})
    return solver, MappingProxyType(solver.options())


class ProgressBar:
    """A progress bar of simulated time on stderr.

    Done of total, elapsed and remaining wall time; only on a terminal, and only
    once a run has lasted
    ``_PROGRESS_AFTER_S``; called with the time reached.
    """

    def __init__(self, enabled: bool, t_end: float, desc: str = "simulate"):
        import sys

        stream = sys.stderr
        try:
            tty = bool(stream is not None and stream.isatty())
        except (OSError, ValueError):
            tty = False
        self.enabled = enabled and tty
        self.t_end = t_end
        self.desc = desc
        self.start = time.perf_counter()
        self.bar: Any = None  # a tqdm bar once shown
        self.shown = 0.0

    def __call__(self, t: float) -> None:
        """Show that the run has reached the time ``t`` [s]."""
        if not self.enabled:
            return
        if self.bar is None:
            if time.perf_counter() - self.start < _PROGRESS_AFTER_S:
                return
            from tqdm import tqdm

            self.bar = tqdm(total=self.t_end, desc=self.desc, leave=False,
                            bar_format="{desc}: {percentage:3.0f}% |{bar}| {n:.4g} of "
                                       "{total:.4g} s simulated [{elapsed} elapsed, "
                                       "{remaining} left]")
        self.bar.update(t - self.shown)
        self.shown = t

    def close(self) -> None:
        """Close the bar, if it was shown."""
        if self.bar is not None:
            self.bar.close()


def simulate(
    system: Model | PendulumParams,
    y0: Sequence[float] | np.ndarray,
    t_end: float,
    *,
    method: str | None = None,
    dt: float | None = None,
    rtol: float | None = None,
    atol: float | None = None,
    output_dt: float | None = None,
    t_eval: Sequence[float] | np.ndarray | None = None,
    max_steps: int | None = None,
    progress: bool = False,
    forces: Forces | None = None,
    solver: Solver | None = None,
    **options: Any,
) -> Trajectory:
    """Integrate the pendulum from ``y0`` at t = 0 to ``t_end``.

    Parameters
    ----------
    system : Model or PendulumParams
        With a :class:`Model` that has forces (or ``forces``), the forced
        pendulum: friction and applied torques on the joints, its energy balance
        integrated with the state (``Trajectory.work``, ``dissipation``).
    y0 : array_like, shape (4,)
        Initial (theta, phi, theta_dot, phi_dot) [rad, rad/s].
    t_end : float
        Final time > 0 [s].
    method : str, optional
        A name of :data:`spatial_pendulum.integrate.SOLVERS` (:data:`METHODS`;
        default ``"dop853"``, Dormand-Prince 8(5,3) with 7th-order dense output [1]_;
        or give ``solver``). Each solver class says what its method is and which
        options it takes (its docstring, ``Solver.describe()``). What follows is
        read from the class, never from the name. A fixed-step method
        (``fixed_step``: ``rk4``, ``midpoint``, the Gauss methods) takes ``dt``,
        shortened uniformly to t_end / ceil(t_end/dt) where it does not divide
        t_end (recorded in ``settings["dt_used"]``); an adaptive one (``dop853``,
        ``vern9``, ``taylor``) takes ``rtol`` and ``atol`` (default 1e-10 each). A
        symplectic method (``symplectic``: the midpoint rule, the Gauss-Legendre
        methods) is applied in canonical coordinates (q, p), where its energy
        error stays bounded over long runs, and refuses forces. ``nfev`` counts
        what the solver's ``evaluations`` says (for the symplectic methods the
        canonical field's evaluations, each one rhs and one jac call of the
        generated equations; for ``taylor`` the calls of its coefficient
        function, one a step, and one evaluation of the rhs at the start).
    dt, rtol, atol, max_steps, **options : optional
        The method's options (the fields of its solver class, for example
        ``newton_rtol`` of :class:`~spatial_pendulum.integrate.ImplicitMidpoint`);
        one that the method does not use is an error.
    output_dt, t_eval : optional
        Output grid: every ``output_dt`` from 0 with t_end included, or the given
        increasing times. Default: 1000 intervals. Independent of the steps.
    progress : bool
        Show a progress bar on runs that last more than about a second.
    forces : Forces, optional
        Friction and torques on the joints (:mod:`spatial_pendulum.model.forces`)
        for a ``system`` given without them. A symplectic method refuses them (its
        canonical form holds only for the free pendulum), and so does ``taylor``
        (its coefficients are those of the free field).
    solver : Solver, optional
        The method and its options as one object, an instance of a class of
        :data:`~spatial_pendulum.integrate.SOLVERS` (``integrate.RK4(dt=1e-3)``), as
        :func:`~spatial_pendulum.integrate.solve` and the chaos functions take it,
        instead of ``method``, ``dt``, ``rtol``, ``atol``, ``max_steps`` and
        ``**options`` (giving both is an error); the same bits as the method's name
        with the same options.

    Returns
    -------
    Trajectory
        With ``status`` 0 on success; on failure (non-finite state, step budget)
        the samples stop before the failure and ``message`` says when it happened.

    References
    ----------
    .. [1] E. Hairer, S. P. Norsett, G. Wanner, "Solving Ordinary Differential
           Equations I", 2nd ed., Springer 1993, Sec. II.5, II.10.
    """
    plan = prepare(system, y0, t_end, method=method, dt=dt, rtol=rtol, atol=atol,
                   output_dt=output_dt, t_eval=t_eval, max_steps=max_steps, forces=forces,
                   solver=solver, **options)
    plan.memory_cost().check()  # in memory: refused before any work where it cannot fit
    chunk = plan.solver.chunk
    bar = ProgressBar(progress, plan.t_end) if progress else None
    try:
        run = plan.start()
        while not run.done:
            run.advance(max_steps=chunk)
            if bar is not None:
                bar(run.t)
    finally:
        if bar is not None:
            bar.close()
    # the samples as Integrator.take hands them over (fresh copies; no events to
    # collect, so not the whole Solution)
    t, y = run.take()
    y_out = plan.states(t, y)
    E, P = evaluate_invariants(y_out, plan.model.p)
    stats = plan.counts(run.stats)
    return Trajectory(
        t=t,
        y=y_out,
        energy=E,
        p_theta=P,
        status=run.status,
        message=plan.outcome(run.status, run.message(), t.size),
        method=plan.solver.name,
        nfev=stats["nfev"],
        nsteps=stats["nsteps"],
        nrejected=stats["nrejected"],
        params=plan.model.params,
        settings=plan.settings,
        stats=stats,
        **plan.forced_columns(t, y),
    )


@dataclass(frozen=True)
class Plan:
    """A checked run of the pendulum, not yet started.

    The model, the solver, the output grid, the settings, and how to start the
    integration layer on them (:func:`prepare`). :func:`simulate` runs one to the end in memory;
    :func:`stream` hands its samples over in windows (bounded memory).
    """

    model: Model
    solver: Solver
    y0: np.ndarray
    t_end: float
    grid: Any  # an array, or UniformTimes (computed when needed)
    settings: Mapping[str, Any]

    @property
    def canonical(self) -> bool:
        """Whether the run is in canonical coordinates (q, p): a symplectic method's.

        The midpoint rule and the Gauss methods are symplectic there; samples and
        events see (q, q_dot).
        """
        return self.solver.symplectic

    @property
    def forced(self) -> bool:
        """Whether forces act on the joints.

        The state then carries the work and the dissipation after (theta, phi,
        theta_dot, phi_dot).
        """
        return self.model.forced

    def memory_cost(self) -> Cost:
        """Return the memory of the run held in memory (:func:`simulate`).

        Per sample: the time, the integrated state (4 numbers, 6 forced), the
        pendulum's state, the energy and p_theta, and a forced run's 4 columns, of
        8 bytes each.
        """
        samples = len(self.grid)
        per = 1 + (6 if self.forced else 4) + 4 + 2 + (4 if self.forced else 0)
        return Cost("simulate", "output_dt or t_eval",
                    f"{samples:.4g} samples x {per} values of {FLOAT} bytes",
                    nbytes=samples * per * FLOAT)

    def forced_columns(self, t: np.ndarray, y: np.ndarray) -> dict[str, Any]:
        """Return the forces, work, dissipation and applied torques of samples.

        They are the keywords of :class:`Trajectory` of a forced run; empty for the
        free pendulum.
        """
        if not self.forced:
            return {}
        from spatial_pendulum.model.forces import evaluate_torques

        forces = self.model.forces
        assert forces is not None  # forced
        system = self.model.system()
        yv = np.ascontiguousarray(y)
        n = len(STATE_NAMES)
        return {"forces": forces, "work": np.array(yv[:, n]),
                "dissipation": np.array(yv[:, n + 1]),
                "torque": evaluate_torques(forces, t, yv, system.p)}

    def start(self, window: int | None = None) -> Integrator:
        """Start the integration layer on the run: an :class:`Integrator` at t = 0."""
        try:
            if self.canonical:
                from spatial_pendulum.model import canonical

                sys_c = canonical.canonical_system(self.model)
                x0 = np.empty(len(STATE_NAMES))
                canonical.to_canonical(0.0, np.array(self.y0), sys_c.p.copy(), x0)
                return Integrator(sys_c, self.solver, x0, self.t_end, saveat=self.grid,
                                  output_map=canonical.to_state, window=window)
            system = self.model.system()
            y0 = (self.y0 if system.n == self.y0.size  # Integrator copies it
                  else np.concatenate([self.y0, np.zeros(system.n - self.y0.size)]))
            return Integrator(system, self.solver, y0, self.t_end, saveat=self.grid,
                              window=window)
        except SolverError as exc:
            if "not finite at the initial state" in str(exc):
                y = np.array(self.y0)
                raise SolverError(
                    f"the equations of motion are not finite at the initial state y0 = "
                    f"{y.tolist()!r} (dy/dt = {self.model.acceleration(y).tolist()!r}): "
                    "rates too large for double precision"
                ) from None
            raise

    def states(self, t: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Return the samples as a writable array in the Lagrangian state.

        The one at t = 0 is the initial state as given (not its round trip through
        (q, p)); of a forced run the pendulum's state only (the work and the
        dissipation are :meth:`forced_columns`).
        """
        out = np.array(y[:, :len(STATE_NAMES)])
        if out.shape[0] and t[0] == 0.0:
            out[0] = self.y0
        return out

    def invariants(self, t: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return the energy and p_theta at the samples."""
        return evaluate_invariants(self.states(t, y), self.model.p)

    def stats(self, sol: Any) -> dict[str, int]:
        """Return the counts of the run, in terms of the pendulum's field."""
        return self.counts(sol.stats)

    def counts(self, integrator_stats: Mapping[str, int]) -> dict[str, int]:
        """Return the counts of :attr:`Integrator.stats` in terms of the pendulum's field."""
        stats = dict(integrator_stats)
        if self.canonical:
            from spatial_pendulum.model import canonical

            # nfev counts canonical-field evaluations, those inside the
            # finite-difference Newton matrices included
            stats["nfev"] += canonical.JAC_RHS_CALLS * stats["njev"]
        return stats

    def message(self, sol: Any, samples: int | None = None) -> str:
        """Return the solution's message; on failure, with where the samples stop.

        Nothing is said of files: writing them is the caller's business.
        """
        return self.outcome(sol.status, sol.message, sol.t.size if samples is None else samples)

    def outcome(self, status: int, message: str, samples: int) -> str:
        """Return ``message`` of a run that ended with ``status`` after ``samples`` samples.

        On failure (a status other than 0, done, and 1, a terminal event) with where
        the samples stop.
        """
        if status not in (0, 1):
            kind = "last finite sample" if status == -1 else "last sample"  # NONFINITE
            last = f"{kind} {self.grid[samples - 1]:.6g} s" if samples else f"no {kind}"
            message = message.rstrip(".") + f" ({last})."
        return message


def prepare(
    system: Model | PendulumParams,
    y0: Sequence[float] | np.ndarray,
    t_end: float,
    *,
    method: str | None = None,
    dt: float | None = None,
    rtol: float | None = None,
    atol: float | None = None,
    output_dt: float | None = None,
    t_eval: Sequence[float] | np.ndarray | None = None,
    max_steps: int | None = None,
    forces: Forces | None = None,
    solver: Solver | None = None,
    **options: Any,
) -> Plan:
    """Check everything a run needs, as :func:`simulate` takes it; start nothing."""
    model = system if isinstance(system, Model) else Model(system)
    if forces is not None:
        if model.forces is not None:
            raise SolverError("give the forces once: the Model has forces already")
        model = Model(model.params, forces)
    try:
        y = _state("y0", y0, len(STATE_NAMES))
    except SolverError as exc:  # the pendulum's own words for its state
        raise SolverError(str(exc).replace(f"{len(STATE_NAMES)} numbers", _STATE_SHAPE)
                          .replace("all components of y0", "all components of the initial "
                                   "state y0")) from None
    t_end, dt_out, grid = sampling(t_end, output_dt, t_eval)
    assert grid is not None
    solver, solver_options = resolve_solver(method, solver, {
        "dt": dt, "rtol": rtol, "atol": atol, "max_steps": max_steps, **options})
    solver.check_span(t_end)  # as solver_for
    if model.forced and solver.symplectic:
        raise SolverError(FORCED_SYMPLECTIC.format(method=solver.name))
    settings: dict[str, Any] = {"method": solver.name, "t_end": t_end, **solver_options}
    if dt_out is not None:
        settings["output_dt"] = dt_out
    if solver.fixed_step:
        settings["dt_used"] = t_end / solver.steps(t_end)
    y.flags.writeable = False
    return Plan(model, solver, y, t_end, grid, MappingProxyType(settings))


@dataclass(frozen=True)
class Chunk:
    """Consecutive samples of a streamed run: times, states, energy, p_theta.

    Of a forced run also the work, dissipation and torques, as :class:`Trajectory`.
    """

    t: np.ndarray
    y: np.ndarray
    energy: np.ndarray
    p_theta: np.ndarray
    work: np.ndarray | None = None
    dissipation: np.ndarray | None = None
    torque: np.ndarray | None = None


class Stream:
    """The samples of ``plan`` in chunks of at most ``window`` (iterate once).

    Then its outcome: :attr:`status`, :attr:`message`, :attr:`stats`,
    :attr:`samples`.
    Memory stays bounded by the window whatever the number of samples.
    """

    def __init__(self, plan: Plan, window: int = 1 << 16,
                 progress: Callable[[float], Any] | None = None):
        self.plan = plan
        self.window = window
        self.progress = progress
        self.samples = 0
        self.status: int | None = None
        self.message = ""
        self.stats: dict[str, int] = {}
        self.t_reached = 0.0

    def __iter__(self) -> Iterator[Chunk]:
        plan = self.plan
        run = plan.start(window=self.window)
        chunk = plan.solver.chunk
        while not run.done or run.pending:
            run.advance(max_steps=chunk)
            t, y = run.take()
            self.t_reached = run.t
            if self.progress is not None:
                self.progress(run.t)
            if t.size:
                forced = plan.forced_columns(t, y)
                forced.pop("forces", None)
                # the first sample is y0 as given; a forced run's samples lose the
                # work and the dissipation (they are in ``forced``)
                y = (plan.states(t, y) if self.samples == 0 or plan.forced
                     else np.ascontiguousarray(y))
                E, P = evaluate_invariants(y, plan.model.p)
                self.samples += t.size
                yield Chunk(t, y, E, P, **forced)
        sol = run.solution()
        self.status = sol.status
        self.message = plan.message(sol, self.samples)
        self.stats = plan.stats(sol)

    @property
    def success(self) -> bool:
        """Whether the run reached t_end or a terminal event (``Trajectory.success``)."""
        from spatial_pendulum.integrate.solution import succeeded

        return succeeded(self.status)


def stream(plan: Plan, *, window: int = 1 << 16,
           progress: Callable[[float], Any] | None = None) -> Stream:
    """Run ``plan`` handing its samples over in chunks: see :class:`Stream`."""
    return Stream(plan, window, progress)
