"""``simulate_batch``: many runs of the pendulum at once, compiled and parallel.

Ensembles over initial states and parameter sets, run by the kernels of
:mod:`spatial_pendulum.integrate.batch` on all cores, each run identical to the bit
to :func:`~spatial_pendulum.simulation.simulate.simulate` on it alone, returned as
one labelled :class:`xarray.Dataset` with dimensions (trajectory, t).
"""

from __future__ import annotations

import math
import numbers
from collections import Counter
from collections.abc import Sequence
from typing import Any

import numpy as np

from spatial_pendulum.errors import ParameterError, SolverError
from spatial_pendulum.integrate import batch as _kernels
from spatial_pendulum.integrate.budget import FLOAT, Cost
from spatial_pendulum.integrate.signatures import (
    INFO_SIZE,
    JAC_SIGNATURE,
    MESSAGES,
    NONFINITE,
    OK,
    RHS_SIGNATURE,
    SCALAR_SIGNATURE,
    addressed,
)
from spatial_pendulum.integrate.system import event_vector
from spatial_pendulum.model import _equations
from spatial_pendulum.model.compiled import STATE_NAMES, Model, energy, p_theta
from spatial_pendulum.model.params import (
    BATCH_FIELDS,
    INERTIA_MODELS,
    ParamsBatch,
    PendulumParams,
)
from spatial_pendulum.simulation import cf
from spatial_pendulum.simulation.simulate import sampling, solver_for

__all__ = ["PATHS", "memory_cost", "rk4_soa_plan", "simulate_batch"]

_N = len(STATE_NAMES)
#: ``long_name`` of the per-trajectory variables.
_LONG_NAMES = {
    "status": "status of the run (0 success, < 0 failure: see message)",
    "message": "outcome of the run",
    "nfev": "evaluations of the right-hand side",
    "nsteps": "accepted steps",
    "nrejected": "rejected steps",
    "t_final": "time reached",
}


def _param_sets(params: Any, inertia_model: Any) -> ParamsBatch:
    if isinstance(params, PendulumParams):
        params = [params]
    if isinstance(params, ParamsBatch):
        batch = params
    elif isinstance(params, Sequence) and not isinstance(params, str | bytes):
        if not params:
            raise ParameterError("params must hold at least one parameter set, got an empty "
                                 "sequence")
        for i, p in enumerate(params):
            if not isinstance(p, PendulumParams):
                raise ParameterError(f"params[{i}] must be a PendulumParams, got "
                                     f"{type(p).__name__}")
        batch = ParamsBatch.from_params(params)
    else:
        raise ParameterError("params must be a PendulumParams, a sequence of them or a "
                             f"ParamsBatch, got {type(params).__name__}")
    if inertia_model is None:
        return batch
    if inertia_model not in INERTIA_MODELS:
        raise ParameterError(f'inertia_model must be "full" or "paper", got {inertia_model!r}')
    if all(m == inertia_model for m in batch.columns["inertia_model"]):
        return batch
    cols = batch.columns
    return ParamsBatch(
        body1_mass=cols["body1_mass"], body1_length=cols["body1_length"],
        body1_com=cols["body1_com"], body1_inertia_z=cols["body1_inertia_z"],
        body2_mass=cols["body2_mass"], body2_length=cols["body2_length"],
        body2_com=cols["body2_com"],
        body2_inertia=np.column_stack([cols["body2_inertia_x"], cols["body2_inertia_y"],
                                       cols["body2_inertia_z"]]),
        g=cols["g"], tilt=cols["tilt"], axis_angle=cols["axis_angle"],
        inertia_model=inertia_model)


def _states(initial_states: Any) -> np.ndarray:
    """The initial states as a C-contiguous (n, 4) float array, checked."""
    shape = f"{_N} numbers ({', '.join(STATE_NAMES)})"
    if isinstance(initial_states, str | bytes):
        raise SolverError(f"initial_states must be an array of shape ({_N},) or (n, {_N}) of "
                          f"{shape}, got {initial_states!r}")
    arr = initial_states
    if not isinstance(arr, np.ndarray):
        try:
            arr = np.array(initial_states, dtype=object)
        except (TypeError, ValueError):
            arr = None
        ok = arr is not None and arr.size > 0 and all(
            not isinstance(v, bool | np.bool_) and isinstance(v, numbers.Real)
            for v in arr.reshape(-1).tolist())
        if not ok:
            raise SolverError(f"initial_states must be an array of shape ({_N},) or "
                              f"(n, {_N}) of numbers, got {_show(initial_states)}")
        try:
            arr = arr.astype(np.float64)
        except (OverflowError, ValueError, TypeError):
            raise SolverError("all components of initial_states must be finite, got "
                              f"{_show(initial_states)}") from None
    if arr.dtype.kind not in "fiu":
        raise SolverError(f"initial_states must be an array of numbers, got an array of "
                          f"dtype {arr.dtype}")
    if arr.ndim == 1:
        arr = arr.reshape(1, -1)
    if arr.ndim != 2 or arr.shape[1] != _N or arr.shape[0] == 0:
        raise SolverError(f"initial_states must have shape ({_N},) or (n, {_N}) with n >= 1: "
                          f"{shape} per trajectory, got shape {np.shape(initial_states)}")
    y = np.ascontiguousarray(arr, dtype=np.float64)
    bad = ~np.isfinite(y).all(axis=1)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise SolverError(f"all components of the initial state must be finite, got "
                          f"initial_states[{i}] = {y[i].tolist()!r}")
    return y


def _show(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _workers(workers: Any) -> int | None:
    if workers is None:
        return None
    import numba

    limit = int(numba.config.NUMBA_NUM_THREADS)  # type: ignore[attr-defined]
    if isinstance(workers, bool) or not isinstance(workers, numbers.Integral) \
            or not 1 <= int(workers) <= limit:
        raise SolverError(f"workers must be an integer in [1, {limit}] (threads), got "
                          f"{_show(workers)}")
    return int(workers)


def _groups(batch: ParamsBatch) -> list[tuple[Any, np.ndarray]]:
    """The trajectories by the field that ``Model(params).system()`` gives them.

    The sets are sorted by the equations ``model.compiled.functions_for`` names for
    their vectors (the choice ``Model.functions`` makes); one ``Model`` per group then
    gives the field.
    """
    from spatial_pendulum.model.compiled import functions_for

    ids = np.array([id(functions_for(row)[0]) for row in batch.matrix], dtype=np.int64)
    _, first, inverse = np.unique(ids, return_index=True, return_inverse=True)
    inverse = inverse.reshape(-1)
    return [(Model(batch[rep]).system().field, np.flatnonzero(inverse == g).astype(np.int64))
            for g, rep in enumerate(first.tolist())]


def simulate_batch(
    params: PendulumParams | Sequence[PendulumParams] | ParamsBatch,
    initial_states: Sequence[float] | Sequence[Sequence[float]] | np.ndarray,
    t_end: float,
    *,
    method: str | None = None,
    dt: float | None = None,
    rtol: float | None = None,
    atol: float | None = None,
    max_steps: int | None = None,
    output_dt: float | None = None,
    t_eval: Sequence[float] | np.ndarray | None = None,
    inertia_model: str | None = None,
    workers: int | None = None,
    solver: Any = None,
    **options: Any,
) -> Any:
    """Integrate many runs of the pendulum from t = 0 to ``t_end``, in parallel.

    Every trajectory is identical to the bit to
    :func:`~spatial_pendulum.simulation.simulate.simulate` on its parameters and
    initial state alone, with the same method and options (adaptive methods choose
    each trajectory's own steps).

    Parameters
    ----------
    params : PendulumParams, sequence of PendulumParams or ParamsBatch
        One parameter set for every trajectory, or one per trajectory
        (:class:`~spatial_pendulum.model.params.ParamsBatch` checks many at once).
    initial_states : array_like, shape (4,) or (n, 4)
        (theta, phi, theta_dot, phi_dot) [rad, rad/s] of every trajectory. One state
        serves every parameter set and one parameter set every state; otherwise
        their numbers must match.
    t_end : float
        Final time > 0 [s].
    method, dt, rtol, atol, max_steps, output_dt, t_eval, **options
        As :func:`~spatial_pendulum.simulation.simulate.simulate` (same defaults,
        same checks): any method of :data:`~spatial_pendulum.integrate.SOLVERS`.
        One whose solver declares a ``batch_kernel`` (RK4, DOP853, the midpoint
        rule) runs on that compiled kernel, in parallel; any other trajectory by
        trajectory, through :func:`simulate`'s own plan (the same bits either way).
        Output every ``output_dt`` (default t_end / 1000) or at ``t_eval``, the
        same times for every trajectory.
    inertia_model : {"full", "paper"}, optional
        Run every parameter set under this inertia model (default: each its own).
    workers : int, optional
        Threads (default: numba's, all cores).
    solver : Solver, optional
        The method and its options as one object instead of ``method``, ``dt``,
        ``rtol``, ``atol``, ``max_steps`` and ``**options``, as
        :func:`~spatial_pendulum.simulation.simulate.simulate` takes it (giving both
        is an error); the same bits as the method's name with the same options.

    Returns
    -------
    xarray.Dataset
        Dimensions (trajectory, t), ``t`` the time as in
        :meth:`~spatial_pendulum.simulation.trajectory.Trajectory.to_xarray` and the
        NetCDF run files. Data variables: the state components
        (``theta``, ``phi``, ``theta_dot``, ``phi_dot``), ``energy`` and ``p_theta``
        on (trajectory, t); ``status``, ``message``, ``nfev``, ``nsteps``,
        ``nrejected`` and ``t_final`` per trajectory. A failed trajectory keeps its
        samples up to the failure, NaN after, and says why in ``message``.
        Coordinates: ``t`` [s], ``trajectory`` (0 .. n-1), every parameter on
        ``trajectory`` (the :data:`~spatial_pendulum.model.params.BATCH_FIELDS`
        and ``inertia_model``) and the initial state (``initial_theta``...), with
        units. Attributes: the CF conventions and the solver settings
        (``solver_method``...). Memory: about n * samples * 6 * 8 bytes
        (:func:`memory_cost`, checked before any work against
        :func:`~spatial_pendulum.integrate.budget.memory_limit`).

    Raises
    ------
    ParameterError, SolverError
        Bad input, in one line naming it; a trajectory whose equations are not
        finite at its initial state (which :func:`simulate` refuses) is refused
        with its index; a request whose memory or fixed steps exceed the limits of
        :mod:`spatial_pendulum.integrate.budget` is refused with its estimate.
    """
    batch = _param_sets(params, inertia_model)
    t_end, dt_out, grid = sampling(t_end, output_dt, t_eval)
    solver = solver_for(method, t_end, solver=solver, dt=dt, rtol=rtol, atol=atol,
                        max_steps=max_steps, **options)
    steps = solver.steps(t_end) if solver.fixed_step else 0
    given = np.shape(initial_states) if isinstance(initial_states, np.ndarray) else ()
    # refused before the states are copied and checked (gigabytes for 1e8 of them)
    memory_cost(max(len(batch), given[0] if len(given) == 2 else 1), len(grid),
                batch.matrix.shape[1], steps).check()
    y0 = _states(initial_states)
    n_p, n_y = len(batch), y0.shape[0]
    if n_p != n_y and n_p != 1 and n_y != 1:
        raise SolverError(f"initial_states must have one state per parameter set ({n_p}) or "
                          f"one, got {n_y} (or give one parameter set for all states)")
    n = max(n_p, n_y)
    memory_cost(n, len(grid), batch.matrix.shape[1], steps).check()
    threads = _workers(workers)
    t_out = np.ascontiguousarray(np.asarray(grid), dtype=np.float64)
    P = batch.matrix
    P_full = np.array(np.broadcast_to(P, (n, P.shape[1])), order="C")  # writable: numba
    Y0 = np.array(np.broadcast_to(y0, (n, _N)), order="C")
    S = t_out.size
    Y = np.empty((n, S, _N))
    info = np.zeros((n, INFO_SIZE), dtype=np.int64)
    k_out = np.zeros(n, dtype=np.int64)
    t_run = np.zeros((n, 2))
    njev: Any = np.zeros(n, dtype=np.int64)
    driver = _DRIVERS.get(solver.batch_kernel)
    if driver is None and solver.batch_kernel:
        raise SolverError(f"method {solver.name!r} declares batch_kernel "
                          f"{solver.batch_kernel!r}, which is none of simulate_batch's "
                          f"({', '.join(_DRIVERS)}); declare one of them or ''")
    if driver is None:  # a method without a batch kernel: one by one
        texts = _one_by_one(batch, n_p == n, Y0, t_end, Y, info, k_out, t_run,
                            solver=solver, output_dt=output_dt, t_eval=t_eval)
        E = np.empty((n, S))
        Pt = np.empty((n, S))
        _kernels.invariants_batch(addressed(energy, SCALAR_SIGNATURE),
                                  addressed(p_theta, SCALAR_SIGNATURE),
                                  np.arange(n, dtype=np.int64), P_full, Y, k_out, E, Pt)
        for r in np.flatnonzero(k_out < S).tolist():
            Y[r, k_out[r]:] = np.nan
        return _dataset(batch, n, Y0, t_out, Y, E, Pt, info, njev, k_out, t_run, solver,
                        t_end, dt_out, messages=texts)
    evfn = addressed(event_vector(()), RHS_SIGNATURE)
    rows_all = np.arange(n, dtype=np.int64)
    import numba

    previous = numba.get_num_threads()
    if threads is not None:
        numba.set_num_threads(threads)
    # dynamic scheduling in small chunks of trajectories: adaptive runs differ in cost
    previous_chunk = numba.set_parallel_chunksize(max(1, n // (16 * numba.get_num_threads())))
    try:
        src = batch if n_p == n else _broadcast_batch(batch, n)
        for field, rows in _groups(src):
            driver(solver, field, evfn, rows, Y0, P_full, t_end, t_out, Y, info, k_out, t_run,
                   njev)
        status = info[:, 0]
        bad_start = np.flatnonzero(status == _kernels.BAD_START)
        if bad_start.size:
            i = int(bad_start[0])
            model = Model(batch[i if n_p == n else 0])
            raise SolverError(
                f"trajectory {i}: the equations of motion are not finite at the initial "
                f"state y0 = {Y0[i].tolist()!r} (dy/dt = "
                f"{model.acceleration(Y0[i]).tolist()!r}): rates too large for double "
                "precision")
        E = np.empty((n, S))
        Pt = np.empty((n, S))
        _kernels.invariants_batch(addressed(energy, SCALAR_SIGNATURE),
                                  addressed(p_theta, SCALAR_SIGNATURE), rows_all, P_full, Y,
                                  k_out, E, Pt)
    finally:
        numba.set_parallel_chunksize(previous_chunk)
        if threads is not None:
            numba.set_num_threads(previous)
    for r in np.flatnonzero(k_out < S).tolist():
        Y[r, k_out[r]:] = np.nan
    return _dataset(batch, n, Y0, t_out, Y, E, Pt, info, njev, k_out, t_run, solver, t_end,
                    dt_out)


#: Floats a trajectory holds whatever its samples: its parameters twice (the kernels'
#: matrix, the coordinates), its initial state twice, ``info``, the sample count, the
#: times reached and the per-trajectory variables of the Dataset.
_PER_TRAJECTORY = 2 * _N + INFO_SIZE + 10


def memory_cost(trajectories: int, samples: int, parameters: int, steps: int = 0) -> Cost:
    """The cost of :func:`simulate_batch`: ``trajectories`` x (``samples`` x 6 values
    (the state, energy, p_theta) + 2 x ``parameters`` + :data:`_PER_TRAJECTORY`) x 8
    bytes, and ``trajectories`` x ``steps`` (a fixed-step method's; 0 for an adaptive
    one, whose steps are not known before the run), in Python integers."""
    n, S = int(trajectories), int(samples)
    per = S * (_N + 2) + 2 * int(parameters) + _PER_TRAJECTORY
    return Cost("simulate_batch", "the number of trajectories, output_dt or t_eval"
                + (" or dt" if steps else ""),
                f"{n:.3g} trajectories x {S:.4g} samples x {_N + 2} values (the state, energy, "
                f"p_theta) of {FLOAT} bytes"
                + (f" and {n * int(steps):.3g} steps" if steps else ""),
                nbytes=n * per * FLOAT, steps=n * int(steps))


#: Trajectories run by each path of ``method="rk4"``, by (path, equations): ``"soa"``
#: (the kernels of :mod:`spatial_pendulum.model._lanes`, vectorised across runs) or
#: ``"address"`` (:func:`~spatial_pendulum.integrate.batch.rk4_batch`, one run per
#: thread, the field called through its address). Counted by every call.
PATHS: Counter[tuple[str, str]] = Counter()


def _equations_name(field: Any) -> str:
    """The name of the generated equations whose compiled rhs ``field`` is, else ``""``."""
    from spatial_pendulum.model import compiled

    if field is compiled.rhs:
        return compiled.GENERAL
    for name, (f, _) in compiled.SPECIALISED.items():
        if field is f:
            return name
    return ""


def rk4_soa_plan(field: Any, t_out: np.ndarray, h: float,
                 steps: int) -> tuple[Any, np.ndarray | None]:
    """The SoA kernel and the sample steps for RK4 runs of ``field``, or (None, None).

    The fast path serves a field that is one of the generated equations (its lane is
    in ``model/_lanes.py``) where every output time falls on a step's end (as
    :func:`~spatial_pendulum.integrate.rk4.rk4_chunk` decides it: the sample is
    then the step's end state, copied exactly); elsewhere samples are interpolated
    and the address path runs.
    """
    from spatial_pendulum.model import _lanes

    name = _equations_name(field)
    if name not in _lanes.EQUATIONS:
        return None, None
    m_out = np.zeros(t_out.size, dtype=np.int64)
    if not _kernels.rk4_sample_steps(t_out, float(h), int(steps), m_out):
        return None, None
    return getattr(_lanes, f"rk4_soa_{name}"), m_out


def _rk4_soa(kernel: Any, fa: Any, evfn: Any, rows: np.ndarray, Y0: np.ndarray,
             P: np.ndarray, h: float, steps: int, t_out: np.ndarray, m_out: np.ndarray,
             Y: np.ndarray, info: np.ndarray, k_out: np.ndarray, t_run: np.ndarray) -> None:
    """The runs ``rows`` by the SoA ``kernel``; those with a non-finite stage again by
    :func:`~spatial_pendulum.integrate.batch.rk4_batch` (its samples, counts and times
    of the failure: those of ``simulate``)."""
    import numba

    failed = np.zeros(Y0.shape[0], dtype=np.bool_)
    previous = numba.set_parallel_chunksize(1)  # blocks of equal cost, one at a time
    try:
        kernel(rows, Y0, P, h, steps, m_out, Y, failed)
    finally:
        numba.set_parallel_chunksize(previous)
    bad = failed[rows]
    ok = rows[~bad]
    info[ok] = 0
    info[ok, 1] = steps
    info[ok, 2] = 1 + 4 * steps  # f(0, y0), then 4 per step (rk4_chunk's count)
    k_out[ok] = t_out.size
    t_run[ok, 0] = 0.0 + steps * h  # rk4_chunk's t0 + i_stop * h
    t_run[ok, 1] = math.nan
    if bad.any():
        _kernels.rk4_batch(fa, evfn, np.ascontiguousarray(rows[bad]), Y0, P, h, steps, t_out,
                           Y, info, k_out, t_run)


def _rk4_driver(solver: Any, field: Any, evfn: Any, rows: np.ndarray, Y0: np.ndarray,
                P: np.ndarray, t_end: float, t_out: np.ndarray, Y: np.ndarray,
                info: np.ndarray, k_out: np.ndarray, t_run: np.ndarray,
                njev: np.ndarray) -> None:
    """The runs ``rows`` of ``field`` by RK4: the SoA lanes where they serve
    (:func:`rk4_soa_plan`), else :func:`~spatial_pendulum.integrate.batch.rk4_batch`."""
    fa = addressed(field, RHS_SIGNATURE)
    steps = solver.steps(t_end)
    h = t_end / steps
    kernel, m_out = rk4_soa_plan(field, t_out, h, steps)
    if kernel is None or m_out is None:
        PATHS["address", _equations_name(field)] += rows.size
        _kernels.rk4_batch(fa, evfn, rows, Y0, P, h, steps, t_out, Y, info, k_out, t_run)
    else:
        PATHS["soa", _equations_name(field)] += rows.size
        _rk4_soa(kernel, fa, evfn, rows, Y0, P, h, steps, t_out, m_out, Y, info, k_out, t_run)


def _dop853_driver(solver: Any, field: Any, evfn: Any, rows: np.ndarray, Y0: np.ndarray,
                   P: np.ndarray, t_end: float, t_out: np.ndarray, Y: np.ndarray,
                   info: np.ndarray, k_out: np.ndarray, t_run: np.ndarray,
                   njev: np.ndarray) -> None:
    """The runs ``rows`` of ``field`` by :func:`~spatial_pendulum.integrate.batch.dop853_batch`."""
    _kernels.dop853_batch(addressed(field, RHS_SIGNATURE), evfn, rows, Y0, P, t_end,
                          solver.rtol, solver.atol, solver.max_steps, t_out, Y, info,
                          k_out, t_run)


def _midpoint_driver(solver: Any, field: Any, evfn: Any, rows: np.ndarray, Y0: np.ndarray,
                     P: np.ndarray, t_end: float, t_out: np.ndarray, Y: np.ndarray,
                     info: np.ndarray, k_out: np.ndarray, t_run: np.ndarray,
                     njev: np.ndarray) -> None:
    """The runs ``rows`` of ``field`` by
    :func:`~spatial_pendulum.integrate.batch.midpoint_batch`, in the canonical
    coordinates of ``field``'s equations (simulate's choice); their Jacobian
    evaluations into ``njev``."""
    from spatial_pendulum.model import canonical

    stats = np.zeros((Y0.shape[0], 3), dtype=np.int64)
    steps = solver.steps(t_end)
    c_rhs, c_jac = canonical.FUNCTIONS[_equations_name(field)]
    _kernels.midpoint_batch(
        addressed(c_rhs, RHS_SIGNATURE), addressed(c_jac, JAC_SIGNATURE),
        addressed(canonical.to_canonical, RHS_SIGNATURE),
        addressed(canonical.to_state, RHS_SIGNATURE), evfn, rows, Y0, P, t_end / steps,
        steps, solver.newton_rtol, solver.newton_atol, solver.max_iter, t_out, Y, info,
        stats, k_out, t_run)
    njev[rows] = stats[rows, 0] * canonical.JAC_RHS_CALLS


#: How :func:`simulate_batch` drives each kernel of
#: :mod:`spatial_pendulum.integrate.batch`, by the name a solver declares as its
#: ``batch_kernel``; a method that declares none runs trajectory by trajectory
#: through :func:`~spatial_pendulum.simulation.simulate.prepare`.
_DRIVERS = {"rk4_batch": _rk4_driver, "dop853_batch": _dop853_driver,
            "midpoint_batch": _midpoint_driver}


def _one_by_one(batch: ParamsBatch, per_set: bool, Y0: np.ndarray, t_end: float,
                Y: np.ndarray, info: np.ndarray, k_out: np.ndarray, t_run: np.ndarray,
                **kwargs: Any) -> list[str]:
    """Run every trajectory as :func:`simulate` does (its plan, its driver loop).

    Fills the arrays as the batch kernels do; returns the messages.
    """
    from spatial_pendulum.simulation.simulate import prepare

    messages = []
    for i in range(Y0.shape[0]):
        plan = prepare(batch[i if per_set else 0], Y0[i], t_end, **kwargs)
        try:
            run = plan.start()
        except SolverError as exc:
            raise SolverError(f"trajectory {i}: {exc}") from None
        while not run.done:
            run.advance(max_steps=plan.solver.chunk)
        sol = run.solution()
        k = sol.t.size
        Y[i, :k] = plan.states(sol.t, sol.y)
        k_out[i] = k
        stats = plan.stats(sol)
        info[i, :4] = (sol.status, stats["nsteps"], stats["nfev"], stats["nrejected"])
        t_run[i] = (sol.t_final, sol.t_fail)
        messages.append(plan.message(sol))
    return messages


def _broadcast_batch(batch: ParamsBatch, n: int) -> ParamsBatch:
    """One parameter set repeated n times (shares its system)."""
    return batch[np.zeros(n, dtype=np.int64)]


def _message(status: int, t_reached: float, t_fail: float, k: int, t_out: np.ndarray) -> str:
    """The message :func:`simulate` gives a run that ended so (Plan.message)."""
    text = MESSAGES[status]
    if status == 1:  # TERMINATED (no events here; kept for completeness)
        text += f" at t = {t_reached:.6g} s."
    elif status < 0:
        text += f" at t = {t_fail:.6g} s."
        kind = "last finite sample" if status == NONFINITE else "last sample"
        last = f"{kind} {t_out[k - 1]:.6g} s" if k else f"no {kind}"
        text = text.rstrip(".") + f" ({last})."
    return text


def _dataset(batch: ParamsBatch, n: int, Y0: np.ndarray, t_out: np.ndarray, Y: np.ndarray,
             E: np.ndarray, Pt: np.ndarray, info: np.ndarray, njev: np.ndarray,
             k_out: np.ndarray, t_run: np.ndarray, solver: Any, t_end: float,
             dt_out: float | None, messages: list[str] | None = None) -> Any:
    import xarray as xr

    from spatial_pendulum.simulation.trajectory import UNITS

    dims = ("trajectory", "t")  # the name of Trajectory.to_xarray and the run files
    data: dict[str, Any] = {}
    for j, name in enumerate(STATE_NAMES):
        data[name] = (dims, Y[:, :, j], cf.variable_attrs(name, UNITS[name]))
    data["energy"] = (dims, E, cf.variable_attrs("energy", UNITS["energy"]))
    data["p_theta"] = (dims, Pt, cf.variable_attrs("p_theta", UNITS["p_theta"]))
    status = info[:, 0].copy()
    texts = messages if messages is not None else [
        _message(int(status[i]), float(t_run[i, 0]), float(t_run[i, 1]), int(k_out[i]), t_out)
        if status[i] != OK else MESSAGES[OK] for i in range(n)]
    message_array = np.array(texts, dtype=object)
    per = {"status": status, "message": message_array, "nfev": info[:, 2] + njev,
           "nsteps": info[:, 1].copy(), "nrejected": info[:, 3].copy(),
           "t_final": t_run[:, 0].copy()}
    for name, values in per.items():
        var_attrs = {"long_name": _LONG_NAMES[name]}
        if name == "t_final":
            var_attrs["units"] = "s"
        data[name] = ("trajectory", values, var_attrs)
    coords: dict[str, Any] = {
        "trajectory": ("trajectory", np.arange(n), {"long_name": "index of the run"}),
        "t": ("t", t_out, cf.variable_attrs("t", UNITS["t"])),
    }
    cols = batch.columns
    pick = (slice(None) if len(batch) == n else np.zeros(n, dtype=np.int64))
    for name, label in BATCH_FIELDS.items():
        unit = cf.PARAMETER_UNITS.get(name, cf.PARAMETER_UNITS.get(name[:-2], "1"))
        coords[name] = ("trajectory", np.array(cols[name][pick]),
                        {"long_name": label, "units": unit})
    coords["inertia_model"] = ("trajectory",
                               np.array(cols["inertia_model"][pick]).astype(str),
                               {"long_name": "model.inertia"})
    for j, name in enumerate(STATE_NAMES):
        coords[f"initial_{name}"] = ("trajectory", Y0[:, j].copy(),
                                     {"long_name": f"initial {name}",
                                      "units": _equations.STATE_UNITS[name]})
    settings: dict[str, Any] = {"method": solver.name, "t_end": t_end, **solver.options()}
    if dt_out is not None:
        settings["output_dt"] = dt_out
    if solver.fixed_step:
        settings["dt_used"] = t_end / solver.steps(t_end)
    attrs: dict[str, Any] = {
        "Conventions": cf.CONVENTIONS, "title": cf.TITLE + " (an ensemble of runs)",
        "source": f"spatial-pendulum {cf.__version__}", "references": cf.REFERENCES,
    }
    for key, value in settings.items():
        if isinstance(value, int | float | str) and not isinstance(value, bool) \
                and not (isinstance(value, float) and not math.isfinite(value)):
            attrs[f"solver_{key}"] = value
    return xr.Dataset(data, coords=coords, attrs=attrs)
