"""Parameter sweeps: the points of a :class:`~spatial_pendulum.io.sweep.SweepDefinition`
integrated in chunks, the recorded quantities of each trajectory gathered into one
``xarray.Dataset`` and written with the sweep definition.

Each chunk is a pure function of its inputs (:func:`run_chunk`: the definition as
plain data, the chunk's first index and its points' values), so that the result of
a point does not depend on the chunk it falls in, on the machine that ran it or on
how often it was run: a local run and a run on a Dask cluster give the same bits.
Locally the chunks run one after the other in this process, each one a compiled
batch that is itself parallel over the cores (:func:`simulate_batch`). On a cluster
(:func:`run_dask`) they are tasks of ``dask.distributed``, sized to give every
worker thread a few, which the scheduler reruns elsewhere if a worker dies.

The quantities (:data:`~spatial_pendulum.io.sweep.RECORDS`), per trajectory:

* ``final_state``: theta, phi, theta_dot, phi_dot at t_end (``theta_final`` ...);
* ``energy_drift``: the largest ``abs(E(t) - E(0))`` over the output samples [J] (the
  free pendulum);
* ``energy_balance_error``: with forces on the joints, the largest
  ``abs(E(t) - E(0) - (work - dissipation))`` over the output samples [J]
  (:attr:`Trajectory.energy_balance_error`);
* ``max_abs_theta``, ``max_abs_phi``: the largest ``abs(theta)``, ``abs(phi)`` over
  the output samples [rad];
* ``max_torque``: with forces, the largest ``abs(u)`` of each joint's applied torque
  over the output samples [N m] (``max_torque_theta``, ``max_torque_phi``);
* ``period``: the period of phi [s] from the exact reduction
  (:func:`spatial_pendulum.analysis.exact.orbit`) of the initial state, where it
  applies (a vertical axis, tilt 0 or 180 degrees, or g = 0): NaN elsewhere, at an
  equilibrium and on a separatrix (infinite period);
* ``lyapunov``: the largest Lyapunov exponent [1/s] over t_end from two nearby
  trajectories (:func:`spatial_pendulum.chaos.max_lyapunov`, the base's solver).

A trajectory that fails (``status`` < 0: a non-finite state, the step budget) has
NaN for the quantities of its integration.

With forces on the joints ([joints], [torque], [torque2] in the base case), each
point's forces are the base's with its varied values
(:func:`~spatial_pendulum.io.sweep.point_forces`), integrated by the same
:func:`simulate_batch` (``forces=``, one per point).
"""

from __future__ import annotations

import json
import math
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from spatial_pendulum.errors import ConfigError, ParameterError
from spatial_pendulum.io.sweep import SweepDefinition, point_forces

if TYPE_CHECKING:
    import xarray as xr

__all__ = ["FORMATS", "SweepResult", "chunk_bounds", "payload", "run_chunk", "run_dask",
           "run_local", "run_sweep", "write_sweep"]

#: Output formats by the extension of the file in --out.
FORMATS = {"netcdf": "sweep.nc"}
#: Trajectories per chunk of a local run, at most (the compiled batch is parallel
#: inside), and the memory of a chunk's samples (6 arrays of samples per trajectory,
#: float64) it is held to.
LOCAL_CHUNK = 4096
CHUNK_BYTES = 64 * 2**20
#: Chunks per worker thread of a cluster (a few, so that a slow or lost worker
#: leaves the others busy), and the bounds of a chunk's size.
CHUNKS_PER_THREAD = 4
MIN_CHUNK = 16
MAX_CHUNK = 8192
#: Seconds to wait for a scheduler to answer before giving up.
CONNECT_TIMEOUT_S = 3.0
STATE = ("theta", "phi", "theta_dot", "phi_dot")
UNITS_STATE = ("rad", "rad", "rad/s", "rad/s")


# ------------------------------------------------------------------- the payload
def payload(defn: SweepDefinition) -> dict[str, Any]:
    """The definition as plain data: all a worker needs to run a chunk.

    With forces, the base's :class:`~spatial_pendulum.model.forces.Forces` (frozen,
    picklable: a table torque's rows travel with it, not its file).
    """
    kw = dict(defn.config.simulate_kwargs())
    return {
        "forces": defn.config.forces,
        "base": {s: dict(t) for s, t in defn.base.items()},
        "variables": [(v.section, v.key) for v in defn.variables],
        "record": list(defn.record),
        "solver": kw,
        "lyapunov": dict(defn.lyapunov),
        "inertia_model": defn.config.params.inertia_model,
    }


def samples_per_run(pay: Mapping[str, Any]) -> int:
    """Output samples of one trajectory (t_end / output_dt + 1; 1001 by default)."""
    kw = pay["solver"]
    if kw.get("output_dt") is None:
        return 1001
    return math.floor(kw["t_end"] / kw["output_dt"] + 1e-9) + 2


def memory_chunk(pay: Mapping[str, Any]) -> int:
    """Trajectories per chunk whose samples fit :data:`CHUNK_BYTES`."""
    values = 6 if pay.get("forces") is None else 10  # simulate_batch.memory_cost's
    return max(1, min(LOCAL_CHUNK, CHUNK_BYTES // (samples_per_run(pay) * values * 8)))


def chunk_bounds(n: int, size: int) -> list[tuple[int, int]]:
    """[start, stop) of consecutive chunks of at most ``size`` points."""
    return [(i, min(n, i + size)) for i in range(0, n, size)]


def _columns(pay: Mapping[str, Any], values: np.ndarray, start: int) -> dict[str, np.ndarray]:
    """Every number of a configuration, per point, with the defaults of a file.

    ``values`` (m, k) are the varied keys; the base fills in the rest; a key that a
    file may leave out takes its default from the point's own values (com = length
    / 2, the moments of a uniform thin rod), as the configuration file would.
    """
    from spatial_pendulum.io.config import INITIAL_DEFAULT, MODEL_DEFAULTS

    m = values.shape[0]
    base = pay["base"]
    given: dict[tuple[str, str], np.ndarray] = {}
    for j, (section, key) in enumerate(pay["variables"]):
        given[(section, key)] = values[:, j]

    def col(section: str, key: str, default: Any = None) -> np.ndarray | None:
        if (section, key) in given:
            return np.array(given[(section, key)], dtype=np.float64)
        table = base.get(section, {})
        if key in table:
            return np.full(m, float(table[key]))
        return None if default is None else np.full(m, float(default))

    out: dict[str, np.ndarray] = {}
    for b in ("body1", "body2"):
        mass, length = col(b, "mass"), col(b, "length")
        assert mass is not None and length is not None  # required keys of the base
        out[f"{b}.mass"], out[f"{b}.length"] = mass, length
        com = col(b, "com")
        if com is None:
            ok = (length > 0) & np.isfinite(length)
            com = np.where(ok, length / 2.0, 0.0)
        out[f"{b}.com"] = com
        ok = (mass > 0) & (length > 0)
        with np.errstate(over="ignore", invalid="ignore"):
            rod = np.where(ok, mass * length * length / 12.0, 0.0)
        if b == "body1":
            jz = col(b, "inertia_z")
            if jz is None:
                _finite_default(rod, start, "body1")
                jz = rod
            out["body1.inertia_z"] = jz
        else:
            inertia = base.get("body2", {}).get("inertia")
            if inertia is None:
                _finite_default(rod, start, "body2")
                comps = [np.zeros(m), rod, rod.copy()]
            else:
                comps = [np.full(m, float(x)) for x in inertia]
            for i, axis in enumerate("xyz"):
                if ("body2", f"inertia_{axis}") in given:
                    comps[i] = np.array(given[("body2", f"inertia_{axis}")], dtype=np.float64)
                out[f"body2.inertia_{axis}"] = comps[i]
    for key in ("g", "tilt", "axis_angle"):
        c = col("model", key, MODEL_DEFAULTS[key])
        assert c is not None
        out[f"model.{key}"] = c
    for key in STATE:
        c = col("initial", key, INITIAL_DEFAULT)
        assert c is not None
        out[f"initial.{key}"] = c
    return out


def _finite_default(rod: np.ndarray, start: int, section: str) -> None:
    bad = np.flatnonzero(~np.isfinite(rod))
    if bad.size:
        raise ConfigError(f"point {start + int(bad[0])}: [{section}] the default moment of "
                          "inertia mass * length^2 / 12 overflows; give it explicitly")


def params_batch(pay: Mapping[str, Any], cols: Mapping[str, np.ndarray], start: int) -> Any:
    """The points' parameter sets as one checked :class:`ParamsBatch`.

    A set the checks refuse is named by its point's index in the whole sweep.
    """
    import re

    from spatial_pendulum.model.params import ParamsBatch

    try:
        return ParamsBatch(
            body1_mass=cols["body1.mass"], body1_length=cols["body1.length"],
            body1_com=cols["body1.com"], body1_inertia_z=cols["body1.inertia_z"],
            body2_mass=cols["body2.mass"], body2_length=cols["body2.length"],
            body2_com=cols["body2.com"],
            body2_inertia=np.column_stack([cols[f"body2.inertia_{a}"] for a in "xyz"]),
            g=cols["model.g"], tilt=np.radians(cols["model.tilt"]),
            axis_angle=np.radians(cols["model.axis_angle"]),
            inertia_model=pay["inertia_model"])
    except ParameterError as exc:
        text = str(exc)
        m = re.match(r"parameter set (\d+) \(of \d+\): ", text)
        if m is None:
            raise ConfigError(f"points {start} to {start + cols['model.g'].size - 1}: "
                              f"{text}") from exc
        i = start + int(m.group(1))
        raise ConfigError(f"point {i}: {text[m.end():]}") from exc


def check_points(defn: SweepDefinition, values: np.ndarray) -> None:
    """Build every point's parameter set once (a few microseconds each), so that a
    point the checks refuse stops the sweep before it starts."""
    pay = payload(defn)
    step = 1 << 18
    for a in range(0, values.shape[0], step):
        params_batch(pay, _columns(pay, values[a:a + step], a), a)


def check_method(defn: SweepDefinition) -> None:
    """Refuse, in one line and before anything runs, a method that cannot integrate
    what the sweep records. Every method of
    :data:`~spatial_pendulum.integrate.SOLVERS` runs the trajectories
    (:func:`simulate_batch`); record ``lyapunov`` integrates two nearby trajectories
    as one system (:func:`~spatial_pendulum.chaos.tangent.pair_system`: the automatic
    Jacobian of its field, the model's Taylor series twice), which the integrator is
    asked to take with the sweep's solver, on the base case: what it refuses (its
    own one line) is refused here, whatever the method's name."""
    if "lyapunov" not in defn.record:
        return
    from spatial_pendulum.chaos.tangent import pair_system
    from spatial_pendulum.errors import SolverError
    from spatial_pendulum.integrate import Integrator
    from spatial_pendulum.model.compiled import Model

    solver = _lyapunov_solver(payload(defn)["solver"])
    y0 = np.asarray(defn.config.y0, dtype=np.float64)
    try:
        Integrator(pair_system(Model(defn.config.params).system()), solver,
                   np.concatenate([y0, y0]), float(defn.config.solver["t_end"]))
    except SolverError as exc:
        raise ConfigError(f"record 'lyapunov' integrates two nearby trajectories, which "
                          f"method {solver.name!r} cannot: {exc}") from None


def _lyapunov_solver(solver: Mapping[str, Any]) -> Any:
    """The solver of record ``lyapunov``: the sweep's method and options."""
    from spatial_pendulum.simulation.simulate import solver_for

    kw = dict(solver)
    t_end = kw.pop("t_end")
    kw.pop("output_dt", None)
    kw.pop("t_eval", None)
    return solver_for(kw.pop("method"), t_end, **kw)


# ------------------------------------------------------------------- one chunk
def run_chunk(pay: Mapping[str, Any], start: int, values: np.ndarray,
              workers: int | None = None) -> dict[str, np.ndarray]:
    """The recorded quantities of the points ``values`` (m, k), numbered from ``start``.

    A pure function of its arguments (``workers`` changes the speed, never the
    bits): the same points give the same arrays wherever and however often it runs.
    Returns ``{"index": ..., "status": ..., <quantity>: ...}``, each of length m.
    """
    values = np.ascontiguousarray(values, dtype=np.float64).reshape(-1, len(pay["variables"]))
    m = values.shape[0]
    cols = _columns(pay, values, start)
    batch = params_batch(pay, cols, start)
    y0 = np.stack([cols[f"initial.{k}"] for k in STATE], axis=1)
    record = pay["record"]
    out: dict[str, np.ndarray] = {"index": np.arange(start, start + m, dtype=np.int64)}
    needs_run = any(r in record for r in _INTEGRATED)
    status = np.zeros(m, dtype=np.int32)
    forces = None
    if pay.get("forces") is not None:
        try:
            forces = point_forces(pay["forces"], pay["variables"], values)
        except ParameterError as exc:  # checked when loaded: a draw beyond 10 std
            raise ConfigError(f"points {start} to {start + m - 1}: {exc}") from exc
    if needs_run:
        res = _integrate(batch, y0, pay["solver"], workers, forces)
        status = res["status"]
        failed = status < 0
        if "final_state" in record:
            for j, name in enumerate(STATE):
                out[f"{name}_final"] = np.where(failed, np.nan, res["final"][:, j])
        for name in ("energy_drift", "energy_balance_error", "max_abs_theta", "max_abs_phi"):
            if name in record:
                out[name] = np.where(failed, np.nan, res[name])
        if "max_torque" in record:
            for name in ("max_torque_theta", "max_torque_phi"):
                out[name] = np.where(failed, np.nan, res[name])
    params = [batch[i] for i in range(m)] if ("period" in record or "lyapunov" in record) \
        else []
    if "period" in record:
        out["period"] = _periods(params, y0)
    if "lyapunov" in record:
        out["lambda_max"], lstat = _lyapunov(params, y0, pay["solver"], pay["lyapunov"])
        status = np.where(status < 0, status, lstat)
    out["status"] = status.astype(np.int32)
    return out


#: The records computed from the one batch integration of a chunk.
_INTEGRATED = ("final_state", "energy_drift", "energy_balance_error", "max_abs_theta",
               "max_abs_phi", "max_torque")


def _integrate(batch: Any, y0: np.ndarray, solver: Mapping[str, Any],
               workers: int | None, forces: list[Any] | None = None
               ) -> dict[str, np.ndarray]:
    """Final state, energy drift, max ``abs(theta)`` and ``abs(phi)`` and status of each
    trajectory; with ``forces`` (one per point) also the energy balance error and max
    ``abs(u)`` of each joint.

    One :func:`simulate_batch` (each trajectory the bits of ``simulate`` on it
    alone); the drift and the maxima over the output samples, as
    :attr:`Trajectory.energy_drift` takes them; the balance error is the Dataset's
    (:attr:`Trajectory.energy_balance_error`'s expression).
    """
    from spatial_pendulum.simulation.batch import simulate_batch

    kw = dict(solver)
    t_end = kw.pop("t_end")
    ds = simulate_batch(batch, y0, t_end, workers=workers, forces=forces, **kw)
    Y = np.stack([ds[k].values[:, -1] for k in STATE], axis=1)
    E = ds["energy"].values
    with np.errstate(invalid="ignore"):
        out = {"final": Y, "energy_drift": np.max(np.abs(E - E[:, :1]), axis=1),
               "max_abs_theta": np.max(np.abs(ds["theta"].values), axis=1),
               "max_abs_phi": np.max(np.abs(ds["phi"].values), axis=1),
               "status": np.asarray(ds["status"].values, dtype=np.int32)}
        if "energy_balance_error" in ds:
            out["energy_balance_error"] = np.asarray(ds["energy_balance_error"].values)
            out["max_torque_theta"] = np.max(np.abs(ds["torque_theta"].values), axis=1)
            out["max_torque_phi"] = np.max(np.abs(ds["torque_phi"].values), axis=1)
        elif forces is not None:  # forces of which none acts: the free pendulum's
            out["energy_balance_error"] = out["energy_drift"]
            out["max_torque_theta"] = out["max_torque_phi"] = np.zeros(Y.shape[0])
    return out


def _periods(params: list[Any], y0: np.ndarray) -> np.ndarray:
    """The exact period of phi where the reduction applies, NaN elsewhere."""
    from spatial_pendulum.analysis.exact import SeparatrixError, _is_vertical, orbit

    out = np.full(len(params), np.nan)
    for i, p in enumerate(params):
        if not _is_vertical(p):
            continue
        try:
            o = orbit(p, y0[i])
        except SeparatrixError:
            continue
        if o.period is not None and math.isfinite(o.period):
            out[i] = o.period
    return out


def _lyapunov(params: list[Any], y0: np.ndarray, solver: Mapping[str, Any],
              options: Mapping[str, float]) -> tuple[np.ndarray, np.ndarray]:
    """The two-trajectory largest exponent of each point; status -1 where it failed."""
    from spatial_pendulum.chaos.lyapunov import max_lyapunov
    from spatial_pendulum.errors import RunFailed
    from spatial_pendulum.model.compiled import Model

    t_end = solver["t_end"]
    sol = _lyapunov_solver(solver)
    lam = np.full(len(params), np.nan)
    stat = np.zeros(len(params), dtype=np.int32)
    for i, p in enumerate(params):
        try:
            lam[i] = max_lyapunov(Model(p).system(), y0[i], t_total=t_end, solver=sol,
                                  d0=options["d0"],
                                  dt_renorm=min(options["dt_renorm"], t_end))
        except RunFailed:
            stat[i] = -1
    return lam, stat


# ------------------------------------------------------------------- the runs
def _merge(parts: Sequence[Mapping[str, np.ndarray]], n: int) -> dict[str, np.ndarray]:
    """The chunks' arrays in the order of the points; every point exactly once."""
    index = np.concatenate([p["index"] for p in parts]) if parts else np.zeros(0, np.int64)
    if index.size != n or not np.array_equal(np.sort(index), np.arange(n)):
        raise RuntimeError(f"the chunks returned {index.size} points, not each of the {n} "
                           "once")
    order = np.argsort(index, kind="stable")
    return {k: np.concatenate([p[k] for p in parts])[order] for k in parts[0]}


def run_local(defn: SweepDefinition, *, values: np.ndarray | None = None,
              workers: int | None = None, chunk: int | None = None,
              progress: Callable[[int, int], None] | None = None) -> dict[str, np.ndarray]:
    """Every point, in chunks in this process; ``progress(done, total)`` after each."""
    vals = defn.values() if values is None else values
    n = vals.shape[0]
    pay = payload(defn)
    size = chunk or defn.chunk or memory_chunk(pay)
    parts = []
    for a, b in chunk_bounds(n, size):
        parts.append(run_chunk(pay, a, vals[a:b], workers))
        if progress is not None:
            progress(b, n)
    return _merge(parts, n)


def dask_chunk_size(n: int, threads: int) -> int:
    """Points per task: a few tasks per worker thread, within [MIN_CHUNK, MAX_CHUNK]."""
    want = math.ceil(n / max(1, CHUNKS_PER_THREAD * threads))
    return int(min(MAX_CHUNK, max(MIN_CHUNK, want)))


def connect(address: str, timeout: float = CONNECT_TIMEOUT_S) -> Any:
    """A ``distributed.Client`` of the scheduler at ``address``, or a one-line
    :class:`ConfigError` within ``timeout`` seconds (:func:`probe` first: the
    connection and Dask's handshake, within ``timeout`` together)."""
    import logging

    try:
        from distributed import Client
    except ImportError as exc:  # a dependency of the package: a broken installation
        raise ConfigError(f"--scheduler needs the distributed package, got ImportError: "
                          f"{exc}; install it (pip install 'dask[distributed]')") from None
    import re

    m = re.fullmatch(r"(?:(tcp|tls|ws|wss)://)?(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+):(\d{1,5})",
                     address if isinstance(address, str) else "")
    if m is None or not 1 <= int(m.group(3)) <= 65535:
        raise ConfigError(f"--scheduler must be the address of a Dask scheduler, "
                          f"[tcp://]HOST:PORT (e.g. tcp://10.0.0.5:8786), got {address!r}")
    quiet = [logging.getLogger(n) for n in ("distributed", "distributed.client",
                                            "distributed.comm", "tornado")]
    levels = [lg.level for lg in quiet]
    for lg in quiet:
        lg.setLevel(logging.CRITICAL)
    try:
        probe(address, timeout)
        client = Client(address, timeout=f"{timeout}s", set_as_default=False)
    except TimeoutError:  # before OSError, of which it is one
        raise ConfigError(f"--scheduler {address!r}: no Dask scheduler answered within "
                          f"{timeout:g} s (the connection was accepted, but no Dask "
                          "handshake came)") from None
    except Exception as exc:  # whatever answers there may send anything back
        reason = " ".join(str(exc).split()) or type(exc).__name__
        if len(reason) > 160:
            reason = reason[:157] + "..."
        raise ConfigError(f"--scheduler {address!r}: no Dask scheduler answered within "
                          f"{timeout:g} s ({reason})") from None
    finally:
        for lg, level in zip(quiet, levels, strict=True):
            lg.setLevel(level)
    if not client.nthreads():
        try:
            client.wait_for_workers(1, timeout=timeout)
        except (TimeoutError, OSError):
            client.close()
            raise ConfigError(f"--scheduler {address!r}: the scheduler has no workers (none "
                              f"joined within {timeout:g} s); start some with dask worker "
                              f"{address}") from None
    return client


def probe(address: str, timeout: float) -> None:
    """Connect to ``address`` and exchange Dask's handshake, within ``timeout``
    seconds in all, then hang up; raises ``TimeoutError``, or what the connection
    raised.

    ``distributed`` bounds the TCP connection only: a server that accepts and says
    nothing (not Dask) held ``Client(address, timeout=...)`` in the handshake for
    minutes. The probe runs on an event loop of its own, in a thread (``connect``
    may be called where a loop is running), and is waited for no longer than
    ``timeout`` and a second."""
    import asyncio
    import threading

    from distributed.comm import connect as comm_connect

    async def once() -> None:
        comm = await comm_connect(address, timeout=timeout)
        await comm.close()

    async def bounded() -> None:
        await asyncio.wait_for(once(), timeout)

    failed: list[BaseException] = []

    def run() -> None:
        try:
            asyncio.run(bounded())
        except BaseException as exc:  # handed to the caller's thread
            failed.append(exc)

    thread = threading.Thread(target=run, name="dask-probe", daemon=True)
    thread.start()
    thread.join(timeout + 1.0)
    if thread.is_alive():
        raise TimeoutError(f"no handshake within {timeout:g} s")
    if failed:
        raise failed[0]


def run_dask(defn: SweepDefinition, client: Any, *, values: np.ndarray | None = None,
             chunk: int | None = None, progress: bool = False) -> dict[str, np.ndarray]:
    """Every point as tasks of the cluster of ``client``; the same bits as :func:`run_local`.

    A task is one chunk (:func:`run_chunk` with ``workers=1``: each worker thread
    runs one chunk at a time). A worker that dies takes its tasks with it; the
    scheduler runs them again on the others (``allowed-failures``), and the
    results are merged by the points' indices, each exactly once. ``progress``
    shows Dask's own progress bar (``distributed.progress``).
    """
    vals = defn.values() if values is None else values
    n = vals.shape[0]
    threads = sum(client.nthreads().values()) or 1
    pay = payload(defn)
    size = chunk or defn.chunk or min(dask_chunk_size(n, threads), memory_chunk(pay))
    from spatial_pendulum.io.output import input_hash

    # the key names what the task computes (the definition with its base case's
    # values, not only the sweep file's bytes): equal keys are equal results
    plan = input_hash({"definition": defn.plain(), "solver": pay["solver"]})[:16]
    futures = []
    for a, b in chunk_bounds(n, size):
        key = f"sweep-{plan}-{a}-{b}"
        futures.append(client.submit(run_chunk, pay, a, vals[a:b], 1, key=key,
                                     pure=False, retries=2))
    try:
        if progress:
            from distributed import progress as dask_progress

            dask_progress(futures)
        parts = client.gather(futures)
    except Exception as exc:
        _reraise_remote(exc)
        raise
    finally:
        for f in futures:
            f.release()
    return _merge(parts, n)


def _reraise_remote(exc: BaseException) -> None:
    """A package error raised in a task keeps its type (the command's one line)."""
    from spatial_pendulum.errors import USER_ERRORS, RunFailed

    if isinstance(exc, USER_ERRORS | RunFailed):
        raise exc
    from spatial_pendulum.errors import RunFailed as _RunFailed

    name = type(exc).__name__
    if name == "KilledWorker":
        raise _RunFailed(f"the cluster lost the workers of a chunk too often: "
                         f"{' '.join(str(exc).split())}") from exc


# ------------------------------------------------------------------- the dataset
class SweepResult:
    """A sweep's dataset and how it was run (for the summary and the JSON)."""

    def __init__(self, dataset: xr.Dataset, run: Mapping[str, Any]):
        self.dataset = dataset
        self.run = dict(run)


def to_dataset(defn: SweepDefinition, values: np.ndarray,
               results: Mapping[str, np.ndarray]) -> xr.Dataset:
    """The results as an ``xarray.Dataset`` over ``trajectory``.

    The sampled values are coordinates (``section_key``, with units); the sweep
    file is the attribute ``sweep_toml`` and its SHA-256 ``sweep_sha256``.
    """
    import xarray as xr

    from spatial_pendulum.io.output import metadata

    n = values.shape[0]
    coords: dict[str, Any] = {"trajectory": ("trajectory", np.arange(n, dtype=np.int64),
                                             {"long_name": "index of the point"})}
    for j, v in enumerate(defn.variables):
        coords[v.coordinate] = ("trajectory", values[:, j],
                                {"units": v.unit_for(defn.config.forces),
                                 "long_name": f"{v.name} (swept)"})
    data: dict[str, Any] = {}
    unit = dict(zip(STATE, UNITS_STATE, strict=True))
    for name in STATE:
        key = f"{name}_final"
        if key in results:
            data[key] = ("trajectory", results[key],
                         {"units": unit[name], "long_name": f"{name} at t_end"})
    if "energy_drift" in results:
        data["energy_drift"] = ("trajectory", results["energy_drift"],
                                {"units": "J", "long_name": "largest |E(t) - E(0)| over the "
                                                            "samples"})
    if "energy_balance_error" in results:
        data["energy_balance_error"] = (
            "trajectory", results["energy_balance_error"],
            {"units": "J", "long_name": "largest |E(t) - E(0) - (work - dissipation)| over "
                                        "the samples"})
    if "max_abs_theta" in results:
        data["max_abs_theta"] = ("trajectory", results["max_abs_theta"],
                                 {"units": "rad",
                                  "long_name": "largest |theta| over the samples"})
    if "max_abs_phi" in results:
        data["max_abs_phi"] = ("trajectory", results["max_abs_phi"],
                               {"units": "rad", "long_name": "largest |phi| over the samples"})
    for name, joint in (("max_torque_theta", "1 (theta)"), ("max_torque_phi", "2 (phi)")):
        if name in results:
            data[name] = ("trajectory", results[name],
                          {"units": "N m", "long_name": f"largest |u| of joint {joint} over "
                                                        "the samples"})
    if "period" in results:
        data["period"] = ("trajectory", results["period"],
                          {"units": "s", "long_name": "period of phi (exact reduction; NaN "
                           "where it does not apply, at equilibria and separatrices)"})
    if "lambda_max" in results:
        data["lambda_max"] = ("trajectory", results["lambda_max"],
                              {"units": "1/s", "long_name": "largest Lyapunov exponent over "
                               "t_end (two trajectories)"})
    data["status"] = ("trajectory", results["status"],
                      {"long_name": "0: done; < 0: the integration failed (quantities NaN)"})
    meta = metadata(defn.plain())
    attrs = {
        "Conventions": "CF-1.10",
        "title": f"spatial-pendulum sweep of {Path(defn.source).name}",
        "source": f"spatial-pendulum {meta['version']}",
        "sweep_toml": defn.text,
        "sweep_sha256": defn.sha256,
        "sweep_mode": defn.mode,
        "sweep_shape": json.dumps(list(defn.shape)),
        "metadata_json": json.dumps(meta, sort_keys=True, default=str),
    }
    return xr.Dataset(data, coords=coords, attrs=attrs)


def run_sweep(defn: SweepDefinition, *, scheduler: Any = None, workers: int | None = None,
              progress: bool = False) -> SweepResult:
    """Run every point (on ``scheduler``, a connected client, if given)."""
    check_method(defn)
    t0 = time.perf_counter()
    values = defn.values()
    n = values.shape[0]
    run: dict[str, Any] = {"points": n}
    if scheduler is None:
        bar = _PointsBar(progress and _tty(), n)
        try:
            results = run_local(defn, values=values, workers=workers, progress=bar)
        finally:
            bar.close()
        run["where"] = "local"
    else:
        tty = progress and _tty()
        results = run_dask(defn, scheduler, values=values, progress=tty)
        run["where"] = "dask"
        run["workers"] = len(scheduler.nthreads())
    run["elapsed_s"] = time.perf_counter() - t0
    return SweepResult(to_dataset(defn, values, results), run)


class _PointsBar:
    """A tqdm bar of the points done, on a terminal only."""

    def __init__(self, enabled: bool, total: int):
        self.bar: Any = None
        if enabled:
            from tqdm import tqdm

            self.bar = tqdm(total=total, desc="sweep", unit="point", leave=False)

    def __call__(self, done: int, total: int) -> None:
        if self.bar is not None:
            self.bar.update(done - self.bar.n)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _tty() -> bool:
    try:
        return bool(sys.stderr is not None and sys.stderr.isatty())
    except (OSError, ValueError):
        return False


def write_sweep(defn: SweepDefinition, result: SweepResult, out_dir: Path) -> list[Path]:
    """Write ``sweep.nc`` and ``sweep.json`` into ``out_dir``, together or not at all."""
    from spatial_pendulum.io.output import (
        Transaction,
        metadata,
        write_json,
        write_netcdf,
    )

    ds = result.dataset
    status = ds["status"].values
    summary: dict[str, Any] = {"points": int(status.size), "failed": int((status < 0).sum())}
    for name in ("energy_drift", "energy_balance_error", "max_abs_theta", "max_abs_phi",
                 "max_torque_theta", "max_torque_phi", "period", "lambda_max"):
        if name in ds:
            a = ds[name].values
            summary[f"{name}_range"] = ([float(np.nanmin(a)), float(np.nanmax(a))]
                                        if np.isfinite(a).any() else None)
    meta = metadata(defn.plain(), {"summary": summary, "run": result.run,
                                   "files": [FORMATS["netcdf"]]})
    nc = out_dir / FORMATS["netcdf"]
    js = out_dir / "sweep.json"
    with Transaction() as tx:
        write_netcdf(tx.path(nc), ds)
        write_json(tx.path(js, name="metadata file"), meta)
    return [nc, js]

