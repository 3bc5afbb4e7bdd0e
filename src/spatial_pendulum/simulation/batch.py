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
from dataclasses import dataclass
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
from spatial_pendulum.model.forces import BALANCE, Forces
from spatial_pendulum.model.params import (
    BATCH_FIELDS,
    INERTIA_MODELS,
    ParamsBatch,
    PendulumParams,
)
from spatial_pendulum.simulation import cf
from spatial_pendulum.simulation.simulate import FORCED_SYMPLECTIC, sampling, solver_for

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


def _unpack_models(params: Any, forces: Any) -> tuple[Any, list[Forces | None] | None]:
    """``params`` with its Models unpacked, and the forces of the runs (None: none given).

    A :class:`Model` (or a sequence holding Models) brings its own forces; ``forces``
    given besides a Model with forces is :func:`simulate`'s one line.
    """
    own: list[Forces | None] | None = None
    if isinstance(params, Model):
        own = [params.forces]
        params = params.params
    elif (isinstance(params, Sequence) and not isinstance(params, str | bytes)
          and any(isinstance(p, Model) for p in params)):
        own = [p.forces if isinstance(p, Model) else None for p in params]
        params = [p.params if isinstance(p, Model) else p for p in params]
    if forces is None:
        return params, own
    if own is not None and any(f is not None for f in own):
        raise SolverError("give the forces once: the Model has forces already")
    return params, _forces_list(forces)


def _forces_list(forces: Any) -> list[Forces | None]:
    """``forces`` as a list: one :class:`Forces` for every run, or one per run."""
    if isinstance(forces, Forces):
        return [forces]
    if isinstance(forces, Sequence) and not isinstance(forces, str | bytes):
        if not forces:
            raise ParameterError("forces must hold at least one Forces, got an empty "
                                 "sequence")
        for i, f in enumerate(forces):
            if f is not None and not isinstance(f, Forces):
                raise ParameterError(f"forces[{i}] must be a Forces (or None: the free "
                                     f"pendulum), got {type(f).__name__}")
        return list(forces)
    raise ParameterError("forces must be a Forces, or a sequence of them (one per "
                         f"trajectory), got {type(forces).__name__}")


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
                raise ParameterError(f"params[{i}] must be a PendulumParams or a Model, got "
                                     f"{type(p).__name__}")
        batch = ParamsBatch.from_params(params)
    else:
        raise ParameterError("params must be a PendulumParams, a sequence of PendulumParams "
                             "or Models, a Model or a ParamsBatch, got "
                             f"{type(params).__name__}")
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


@dataclass(frozen=True)
class _Group:
    """Trajectories with one field: the equations ``Model(params, forces).system()``
    chooses for each and the inputs function of its forces."""

    field: Any  # the compiled field of their systems
    n: int  # their state size (4; with forces, the work and the dissipation too)
    rows: np.ndarray  # their indices
    forces: Forces | None  # of the first one (None: the free pendulum)
    serial: bool  # run one by one: a law of the user's in the forces

    @property
    def forced(self) -> bool:
        return self.forces is not None


def _groups(batch: ParamsBatch, n: int, acting: list[Forces | None],
            P: np.ndarray) -> list[_Group]:
    """The trajectories by the field that ``Model(params, forces).system()`` gives them.

    The runs are sorted by the equations ``model.compiled.functions_for`` names for
    their parameter vectors (the choice ``Model.functions`` makes) and by the inputs
    function of their forces (``forces.compiled_inputs``: one per pair of torque
    laws); one ``Model`` per group then gives the field. Its system's parameter
    vector must be the group's first row of ``P`` (the kernels' matrix, built without
    a ``Model`` per run).
    """
    from spatial_pendulum.model.compiled import functions_for
    from spatial_pendulum.model.forces import compiled_inputs

    per_set = len(batch) == n
    eq = np.array([id(functions_for(row)[0]) for row in batch.matrix], dtype=np.int64)
    eq_runs = eq if per_set else np.full(n, eq[0])
    inputs_of: dict[int, int] = {}
    for f in acting:
        if f is not None and id(f) not in inputs_of:
            inputs_of[id(f)] = id(compiled_inputs(f)[0])
    ids = [0 if f is None else inputs_of[id(f)] for f in acting]
    inp = (np.array(ids, dtype=np.int64) if len(acting) == n
           else np.full(n, ids[0], dtype=np.int64))
    _, first, inverse = np.unique(np.stack([eq_runs, inp], axis=1), axis=0,
                                  return_index=True, return_inverse=True)
    inverse = inverse.reshape(-1)
    groups = []
    for g, rep in enumerate(first.tolist()):
        forces = acting[rep if len(acting) == n else 0]
        system = Model(batch[rep if per_set else 0], forces).system()
        if not np.array_equal(system.p, P[rep, :system.p.size]):
            raise RuntimeError("simulate_batch: the parameter vector of trajectory "
                               f"{rep} differs from its system's; Forces.vector must be the "
                               "model's vector followed by Forces.block()")
        serial = forces is not None and any(fn is not None for fn in forces.functions)
        groups.append(_Group(system.field, system.n,
                             np.flatnonzero(inverse == g).astype(np.int64), forces, serial))
    return groups


def simulate_batch(
    params: PendulumParams | Model | Sequence[PendulumParams | Model] | ParamsBatch,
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
    forces: Forces | Sequence[Forces | None] | None = None,
    **options: Any,
) -> Any:
    """Integrate many runs of the pendulum from t = 0 to ``t_end``, in parallel.

    Every trajectory is identical to the bit to
    :func:`~spatial_pendulum.simulation.simulate.simulate` on its parameters, forces
    and initial state alone, with the same method and options (adaptive methods
    choose each trajectory's own steps).

    Parameters
    ----------
    params : PendulumParams, Model, sequence of them, or ParamsBatch
        One parameter set for every trajectory, or one per trajectory
        (:class:`~spatial_pendulum.model.params.ParamsBatch` checks many at once). A
        :class:`~spatial_pendulum.model.compiled.Model` brings its forces.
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
    forces : Forces or sequence of Forces, optional
        Friction and torques on the joints (:mod:`spatial_pendulum.model.forces`):
        one :class:`~spatial_pendulum.model.forces.Forces` for every trajectory, or
        one per trajectory (None, or forces of which none acts: that trajectory is
        the free pendulum), for ``params`` given without them. As in
        :func:`simulate`, a symplectic method refuses them. A trajectory whose
        torque is a compiled law of the user's (``Torque.law``) runs through
        :func:`simulate`'s plan, one by one (an exception raised in it then fails
        that run as it fails :func:`simulate`'s).

    Returns
    -------
    xarray.Dataset
        Dimensions (trajectory, t), ``t`` the time as in
        :meth:`~spatial_pendulum.simulation.trajectory.Trajectory.to_xarray` and the
        NetCDF run files. Data variables: the state components
        (``theta``, ``phi``, ``theta_dot``, ``phi_dot``), ``energy`` and ``p_theta``
        on (trajectory, t); ``status``, ``message``, ``nfev``, ``nsteps``,
        ``nrejected`` and ``t_final`` per trajectory. With forces (any trajectory's
        acting) also ``work``, ``dissipation``, ``torque_theta`` and ``torque_phi``
        on (trajectory, t) and ``energy_balance_error`` per trajectory, as a forced
        :class:`~spatial_pendulum.simulation.trajectory.Trajectory` has them (0 work,
        dissipation and torque for a trajectory on which no force acts), and the
        friction and the kinds and limits of the torques as coordinates. A failed
        trajectory keeps its samples up to the failure, NaN after, and says why in
        ``message``. Coordinates: ``t`` [s], ``trajectory`` (0 .. n-1), every
        parameter on ``trajectory`` (the
        :data:`~spatial_pendulum.model.params.BATCH_FIELDS` and ``inertia_model``)
        and the initial state (``initial_theta``...), with units. Attributes: the CF
        conventions and the solver settings (``solver_method``...). Memory: about
        n * samples * 6 * 8 bytes, 10 values a sample with forces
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
    params, forces_list = _unpack_models(params, forces)
    batch = _param_sets(params, inertia_model)
    t_end, dt_out, grid = sampling(t_end, output_dt, t_eval)
    solver = solver_for(method, t_end, solver=solver, dt=dt, rtol=rtol, atol=atol,
                        max_steps=max_steps, **options)
    acting: list[Forces | None] = (
        [f if f is not None and f.acts else None for f in forces_list]
        if forces_list is not None else [None])
    forced = any(f is not None for f in acting)
    if forced and solver.symplectic:
        raise SolverError(FORCED_SYMPLECTIC.format(method=solver.name))
    blocks = {id(f): np.array(f.block(), dtype=np.float64) for f in acting if f is not None}
    width = batch.matrix.shape[1] + max((b.size for b in blocks.values()), default=0)
    steps = solver.steps(t_end) if solver.fixed_step else 0
    given = np.shape(initial_states) if isinstance(initial_states, np.ndarray) else ()
    # refused before the states are copied and checked (gigabytes for 1e8 of them)
    memory_cost(max(len(batch), len(acting), given[0] if len(given) == 2 else 1), len(grid),
                width, steps, forced=forced).check()
    y0 = _states(initial_states)
    n_p, n_y, n_f = len(batch), y0.shape[0], len(acting)
    if n_p != n_y and n_p != 1 and n_y != 1:
        raise SolverError(f"initial_states must have one state per parameter set ({n_p}) or "
                          f"one, got {n_y} (or give one parameter set for all states)")
    n = max(n_p, n_y)
    if n_f != 1 and n != 1 and n_f != n:
        raise SolverError(f"forces must be one Forces for every trajectory or one per "
                          f"trajectory ({n}), got {n_f}")
    n = max(n, n_f)
    memory_cost(n, len(grid), width, steps, forced=forced).check()
    threads = _workers(workers)
    t_out = np.ascontiguousarray(np.asarray(grid), dtype=np.float64)
    runs_forces = acting if n_f == n else acting * n
    P_full = np.zeros((n, width))  # writable: numba
    P_full[:, :batch.matrix.shape[1]] = batch.matrix
    for i, f in enumerate(runs_forces):
        if f is not None:
            b = blocks[id(f)]
            P_full[i, batch.matrix.shape[1]:batch.matrix.shape[1] + b.size] = b
    n_state = _N + (len(BALANCE) if forced else 0)
    Y0 = np.zeros((n, n_state))
    Y0[:, :_N] = y0
    S = t_out.size
    Y = np.empty((n, S, n_state))
    info = np.zeros((n, INFO_SIZE), dtype=np.int64)
    k_out = np.zeros(n, dtype=np.int64)
    t_run = np.zeros((n, 2))
    njev: Any = np.zeros(n, dtype=np.int64)
    driver = _DRIVERS.get(solver.batch_kernel)
    if driver is None and solver.batch_kernel:
        raise SolverError(f"method {solver.name!r} declares batch_kernel "
                          f"{solver.batch_kernel!r}, which is none of simulate_batch's "
                          f"({', '.join(_DRIVERS)}); declare one of them or ''")
    evfn = addressed(event_vector(()), RHS_SIGNATURE)
    texts: list[str | None] = [None] * n
    import numba

    previous = numba.get_num_threads()
    if threads is not None:
        numba.set_num_threads(threads)
    # dynamic scheduling in small chunks of trajectories: adaptive runs differ in cost
    previous_chunk = numba.set_parallel_chunksize(max(1, n // (16 * numba.get_num_threads())))
    try:
        groups = _groups(batch, n, acting if n_f == n else acting[:1], P_full)
        serial = [g.rows for g in groups if driver is None or g.serial]
        if serial:  # methods without a batch kernel, laws of the user's: one by one
            rows = np.sort(np.concatenate(serial))
            done = _one_by_one(batch, n_p == n, Y0, t_end, Y, info, k_out, t_run,
                               rows=rows, forces=runs_forces, solver=solver,
                               output_dt=output_dt, t_eval=t_eval)
            for i, text in zip(rows.tolist(), done, strict=True):
                texts[i] = text
        for group in groups:
            if driver is None or group.serial:
                continue
            if group.n == n_state:
                driver(solver, group.field, evfn, group.rows, Y0, P_full, t_end, t_out, Y,
                       info, k_out, t_run, njev)
            else:  # free runs among forced ones: their own 4-component arrays
                _compact(driver, solver, group, evfn, Y0, P_full, t_end, t_out, Y, info,
                         k_out, t_run, njev)
        status = info[:, 0]
        bad_start = np.flatnonzero(status == _kernels.BAD_START)
        if bad_start.size:
            i = int(bad_start[0])
            model = Model(batch[i if n_p == n else 0])
            raise SolverError(
                f"trajectory {i}: the equations of motion are not finite at the initial "
                f"state y0 = {Y0[i, :_N].tolist()!r} (dy/dt = "
                f"{model.acceleration(Y0[i, :_N]).tolist()!r}): rates too large for double "
                "precision")
        E = np.empty((n, S))
        Pt = np.empty((n, S))
        _kernels.invariants_batch(addressed(energy, SCALAR_SIGNATURE),
                                  addressed(p_theta, SCALAR_SIGNATURE),
                                  np.arange(n, dtype=np.int64), P_full, Y, k_out, E, Pt)
    finally:
        numba.set_parallel_chunksize(previous_chunk)
        if threads is not None:
            numba.set_num_threads(previous)
    for r in np.flatnonzero(k_out < S).tolist():
        Y[r, k_out[r]:] = np.nan
    for i in range(n):
        if texts[i] is None:
            texts[i] = (_message(int(status[i]), float(t_run[i, 0]), float(t_run[i, 1]),
                                 int(k_out[i]), t_out)
                        if status[i] != OK else MESSAGES[OK])
    forced_data = (_forced_data(runs_forces, t_out, Y, E, P_full, k_out)
                   if forced else None)
    return _dataset(batch, n, Y0[:, :_N], t_out, Y, E, Pt, info, njev, k_out, t_run, solver,
                    t_end, dt_out, [str(t) for t in texts], forced_data)


def _compact(driver: Any, solver: Any, group: _Group, evfn: Any, Y0: np.ndarray,
             P: np.ndarray, t_end: float, t_out: np.ndarray, Y: np.ndarray,
             info: np.ndarray, k_out: np.ndarray, t_run: np.ndarray,
             njev: np.ndarray) -> None:
    """The runs of ``group``, whose state is shorter than the batch's (the free
    pendulum's among forced runs), on arrays of their own size, copied back with
    0 work and dissipation."""
    rows, m = group.rows, group.rows.size
    sub = np.arange(m, dtype=np.int64)
    y0 = np.ascontiguousarray(Y0[rows, :group.n])
    p = np.ascontiguousarray(P[rows])
    out = np.empty((m, t_out.size, group.n))
    inf = np.zeros((m, INFO_SIZE), dtype=np.int64)
    k = np.zeros(m, dtype=np.int64)
    tr = np.zeros((m, 2))
    nj: Any = np.zeros(m, dtype=np.int64)
    driver(solver, group.field, evfn, sub, y0, p, t_end, t_out, out, inf, k, tr, nj)
    Y[rows, :, :group.n] = out
    Y[rows, :, group.n:] = 0.0
    info[rows], k_out[rows], t_run[rows], njev[rows] = inf, k, tr, nj


def _forced_data(forces: list[Forces | None], t_out: np.ndarray, Y: np.ndarray,
                 E: np.ndarray, P: np.ndarray, k_out: np.ndarray) -> dict[str, Any]:
    """The work, dissipation, torques and energy balance error of every run, as a
    forced :class:`Trajectory` computes them from its samples (its functions, its
    expressions): the torques by ``forces.evaluate_torques``, the balance error
    ``max abs((E - E[0]) - (work - dissipation))`` over the samples written."""
    from spatial_pendulum.model.forces import evaluate_torques

    n, S = Y.shape[0], Y.shape[1]
    U = np.full((n, S, 2), np.nan)
    W, D = Y[:, :, _N], Y[:, :, _N + 1]
    balance = np.zeros(n)
    for i, f in enumerate(forces):
        k = int(k_out[i])
        U[i, :k] = evaluate_torques(f, t_out[:k], Y[i, :k], P[i]) if f is not None else 0.0
        if k:
            b = (E[i, :k] - E[i, 0]) - (W[i, :k] - D[i, :k])
            balance[i] = float(np.max(np.abs(b)))
    return {"U": U, "balance": balance, "forces": forces}


#: Floats a trajectory holds whatever its samples: its parameters twice (the kernels'
#: matrix, the coordinates), its initial state twice, ``info``, the sample count, the
#: times reached and the per-trajectory variables of the Dataset.
_PER_TRAJECTORY = 2 * _N + INFO_SIZE + 10


def memory_cost(trajectories: int, samples: int, parameters: int, steps: int = 0, *,
                forced: bool = False) -> Cost:
    """The cost of :func:`simulate_batch`: ``trajectories`` x (``samples`` x 6 values
    (the state, energy, p_theta; ``forced``: 10, with the work, the dissipation and
    the two torques) + 2 x ``parameters`` + :data:`_PER_TRAJECTORY`) x 8 bytes, and
    ``trajectories`` x ``steps`` (a fixed-step method's; 0 for an adaptive one, whose
    steps are not known before the run), in Python integers."""
    n, S = int(trajectories), int(samples)
    values = _N + 2 + (len(BALANCE) + 2 if forced else 0)
    what = ("the state, work, dissipation, energy, p_theta, torques" if forced
            else "the state, energy, p_theta")
    per = S * values + 2 * int(parameters) + _PER_TRAJECTORY
    return Cost("simulate_batch", "the number of trajectories, output_dt or t_eval"
                + (" or dt" if steps else ""),
                f"{n:.3g} trajectories x {S:.4g} samples x {values} values ({what}) of "
                f"{FLOAT} bytes"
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
                Y: np.ndarray, info: np.ndarray, k_out: np.ndarray, t_run: np.ndarray, *,
                rows: np.ndarray, forces: list[Forces | None],
                **kwargs: Any) -> list[str]:
    """Run the trajectories ``rows`` as :func:`simulate` does (its plan, its driver loop).

    Fills the arrays as the batch kernels do (a free run among forced ones with 0
    work and dissipation); returns the messages, in the order of ``rows``.
    """
    from spatial_pendulum.simulation.simulate import prepare

    messages = []
    for i in rows.tolist():
        plan = prepare(batch[i if per_set else 0], Y0[i, :_N], t_end, forces=forces[i],
                       **kwargs)
        try:
            run = plan.start()
        except SolverError as exc:
            raise SolverError(f"trajectory {i}: {exc}") from None
        while not run.done:
            run.advance(max_steps=plan.solver.chunk)
        sol = run.solution()
        k = sol.t.size
        Y[i, :k, :_N] = plan.states(sol.t, sol.y)
        Y[i, :k, _N:] = sol.y[:, _N:] if plan.forced else 0.0
        k_out[i] = k
        stats = plan.stats(sol)
        info[i, :4] = (sol.status, stats["nsteps"], stats["nfev"], stats["nrejected"])
        t_run[i] = (sol.t_final, sol.t_fail)
        messages.append(plan.message(sol))
    return messages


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
             dt_out: float | None, messages: list[str],
             forced: dict[str, Any] | None = None) -> Any:
    import xarray as xr

    from spatial_pendulum.simulation.trajectory import FORCED_UNITS, UNITS

    dims = ("trajectory", "t")  # the name of Trajectory.to_xarray and the run files
    data: dict[str, Any] = {}
    for j, name in enumerate(STATE_NAMES):
        data[name] = (dims, Y[:, :, j], cf.variable_attrs(name, UNITS[name]))
    data["energy"] = (dims, E, cf.variable_attrs("energy", UNITS["energy"]))
    data["p_theta"] = (dims, Pt, cf.variable_attrs("p_theta", UNITS["p_theta"]))
    if forced is not None:  # the columns of a forced Trajectory, by its names and units
        for j, name in enumerate(BALANCE):
            data[name] = (dims, Y[:, :, _N + j], cf.variable_attrs(name, FORCED_UNITS[name]))
        for j, name in enumerate(("torque_theta", "torque_phi")):
            data[name] = (dims, forced["U"][:, :, j],
                          cf.variable_attrs(name, FORCED_UNITS[name]))
        data["energy_balance_error"] = (
            "trajectory", forced["balance"],
            {"long_name": "largest abs(E(t) - E(0) - (work - dissipation)) over the samples",
             "units": "J"})
    status = info[:, 0].copy()
    message_array = np.array(messages, dtype=object)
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
    if forced is not None:
        coords.update(_forces_coords(forced["forces"]))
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
    if forced is not None:
        attrs["forced"] = 1
    return xr.Dataset(data, coords=coords, attrs=attrs)


#: The friction of [joints] as coordinates: its name, the Friction field, the unit's
#: parameter in ``_equations.FORCE_PARAMETER_UNITS``.
_FRICTION = (("b1", "b1"), ("b2", "b2"), ("coulomb1", "Fc1"), ("coulomb2", "Fc2"),
             ("smoothing1", "vs1"), ("smoothing2", "vs2"))


def _forces_coords(forces: list[Forces | None]) -> dict[str, Any]:
    """The forces of every run as coordinates on ``trajectory``: the friction
    (``joints_b1`` ...), the kind and the limit (NaN: none) of each torque
    (``torque_kind``, ``torque_limit`` of joint 1, ``torque2_...`` of joint 2), the
    names of a configuration file's keys."""
    free = Forces()
    fs = [f if f is not None else free for f in forces]
    out: dict[str, Any] = {}
    for key, unit_key in _FRICTION:
        out[f"joints_{key}"] = ("trajectory",
                                np.array([getattr(f.friction, key) for f in fs], dtype=float),
                                {"long_name": f"joints.{key}",
                                 "units": _equations.FORCE_PARAMETER_UNITS[unit_key]})
    for section, attr in (("torque", "torque1"), ("torque2", "torque2")):
        torques = [getattr(f, attr) for f in fs]
        out[f"{section}_kind"] = ("trajectory", np.array([t.kind for t in torques], dtype=str),
                                  {"long_name": f"{section}.kind"})
        out[f"{section}_limit"] = ("trajectory",
                                   np.array([math.nan if t.limit is None else t.limit
                                             for t in torques], dtype=float),
                                   {"long_name": f"{section}.limit (NaN: none)",
                                    "units": "N m"})
    return out
