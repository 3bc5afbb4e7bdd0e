"""Chaos maps: the finite-time largest Lyapunov exponent over a 2-D grid of initial
conditions or parameters, computed in parallel over all cores.

Each exponent is one :func:`~spatial_pendulum.chaos.lyapunov.lyapunov_spectrum` with a
single tangent vector (k = 1: the cost of about two trajectories). A map is made in
one of two ways:

* **one orbit a point** (``samples=None``): the caller's ``build(x, y) -> (system,
  y0)`` gives the orbit of each point of the grid, and the map is its exponent;
* **a sample of states a cell** (``samples=N``): ``build(x, y, seed) -> (system,
  states)`` gives N states of the cell (for the pendulum, N states drawn on one
  energy surface, uniformly in the canonical coordinates of a Poincaré section:
  :func:`~spatial_pendulum.chaos.poincare.section_states`), drawn with the cell's
  own ``seed`` (:func:`cell_seed`: a function of the map's seed and the cell's row
  and column only), and the map holds the N exponents of each cell and the fraction
  of them above the level (:func:`chaotic_fraction`): the fraction of the section's
  area that is chaotic, where one orbit says only what that orbit does.

**The level.** A regular (quasi-periodic) orbit's tangent vector grows at most
linearly in time (the shear of its torus), so its finite-time exponent over T decays
like ln(1 + T / 1 s) / T; a chaotic orbit's tends to its exponent > 0. The default
level is :data:`REGULAR_FACTOR` = 4 times that decay (:func:`regular_level`: 0.185
1/s over 100 s, 0.106 over 200 s, 0.028 over 1000 s). The factor is measured:
on the integrable vertical axis (every orbit regular) 24 states a surface from 1 to
20 J, and 120 more on the surfaces around the separatrix (9.3 to 10.5 J), give at most
2.4 times the decay over 100 s and 2.0 over 200 s (largest near the separatrix,
where the shear is largest), while the chaotic states of the double pendulum's
mixed surfaces (8 and 10 J above hanging, 200 s) give at least 5.3 times it. An
exponent equal to the level counts as regular (the test is ``lambda > level``).
The default suits systems whose periods are of order a second (the pendulum's); give
``level`` for another time scale.

The points are computed in worker processes (:mod:`~spatial_pendulum.chaos.workers`:
:class:`concurrent.futures.ProcessPoolExecutor`, not threads: the kernels are
compiled, but the driver between two QR steps is Python and would hold the
interpreter's lock). ``build`` is sent to them by value (cloudpickle), and they never
run the caller's ``__main__``: a ``build`` defined in a notebook or in a script
without an ``if __name__ == "__main__":`` guard works. Every worker compiles the
tangent field once (a fraction of a second; the compiled kernels themselves come from
numba's disk cache). The map is the same, bit for bit, whatever the number of
workers and the chunks: every point is computed alone from its own inputs.

Points are handed out in chunks of consecutive points (rows first, a cell's samples
together, so that a chunk shares the cell it builds and the compiled functions it
needs), ``progress(done, total)`` is called in the calling process after every chunk,
and the result is an :class:`xarray.Dataset` with the grid's coordinates, writable
with ``to_netcdf``.
"""

from __future__ import annotations

import json
import math
import numbers
import os
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, wait
from typing import TYPE_CHECKING, Any

import numpy as np

from spatial_pendulum.chaos import workers as _workers
from spatial_pendulum.chaos.lyapunov import (
    benettin,
    check_times,
    solver_or_default,
    solver_settings,
)
from spatial_pendulum.chaos.tangent import _check_system
from spatial_pendulum.errors import RunFailed
from spatial_pendulum.integrate import Solver, SolverError, System
from spatial_pendulum.integrate.budget import FLOAT, Cost, intervals

if TYPE_CHECKING:
    import xarray as xr

__all__ = ["REGULAR_FACTOR", "available_cores", "cell_seed", "chaos_map", "chaotic_fraction",
           "largest_exponent", "regular_level"]

#: Points per task handed to a worker, at most (a task of the pendulum over 100 s
#: takes a few seconds: progress is reported that often).
MAX_CHUNK = 32

#: The default level is this many times a regular orbit's decay ln(1 + T / 1 s) / T
#: (the module's docstring: measured at most 2.4 on an integrable surface, at least
#: 5.3 on the chaotic states of a mixed one).
REGULAR_FACTOR = 4.0


def available_cores() -> int:
    """The cores this process may run on (its affinity where known)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def regular_level(t_total: float) -> float:
    """The default level [1/s] over ``t_total`` [s]: :data:`REGULAR_FACTOR` times the
    decay ln(1 + T / 1 s) / T of a regular orbit's finite-time exponent."""
    t = float(t_total)
    return REGULAR_FACTOR * math.log1p(t) / t


def chaotic_fraction(lam: Any, level: float) -> np.ndarray:
    """The fraction of the exponents ``lam`` (last axis: the samples) above ``level``
    (strictly: an exponent equal to it counts as regular), among the finite ones
    (NaN where none is)."""
    a = np.asarray(lam, dtype=float)
    valid = np.isfinite(a).sum(axis=-1)
    above = (a > level).sum(axis=-1)  # NaN > level is False
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(valid > 0, above / np.maximum(valid, 1), np.nan)


def cell_seed(seed: int, row: int, column: int) -> int:
    """The seed of the cell (``row``, ``column``) of a map seeded ``seed``: the first
    64-bit word of ``numpy.random.SeedSequence(seed, spawn_key=(row, column))``, the
    same on every platform, whatever the workers and the chunks."""
    word = np.random.SeedSequence(int(seed), spawn_key=(int(row), int(column))).generate_state(
        1, dtype=np.uint64)[0]
    return int(word)


def largest_exponent(system: System, y0: Any, *, t_total: float, t_transient: float = 0.0,
                     dt_orth: float = 1.0, solver: Solver | None = None) -> float:
    """The finite-time largest Lyapunov exponent [1/s] over ``t_total`` (Benettin's
    method with one tangent vector: ``lyapunov_spectrum(..., k=1).exponents[0]``
    without the curve and the error)."""
    system = _check_system(system, "tangent")
    solver = solver_or_default(solver)
    t_total, t_transient, dt_orth = check_times(t_total, t_transient, dt_orth, solver)
    times, logs, _, t0 = benettin(system, y0, t_total=t_total, t_transient=t_transient,
                                  dt_orth=dt_orth, solver=solver, k=1)
    return float(logs[:, 0].sum() / (times[-1] - t0))


def _built(build: Callable[..., Any], x: Any, y: Any, seed: int | None,
           samples: int | None) -> tuple[System, np.ndarray] | str:
    """The cell's (system, states (samples, n)) or (system, y0), checked; or the
    failure's message where ``build`` raised RunFailed (a cell with no states)."""
    try:
        built = build(x, y) if samples is None else build(x, y, seed)
    except RunFailed as exc:
        return str(exc)
    what = "build(x, y)" if samples is None else "build(x, y, seed)"
    if not (isinstance(built, tuple) and len(built) == 2):
        raise SolverError(f"{what} must return (system, {'y0' if samples is None else 'states'}), "
                          f"got {type(built).__name__}")
    system, states = built
    if samples is None:
        return system, states
    n = getattr(system, "n", None)
    arr = np.asarray(states, dtype=float)
    if n is None or arr.shape != (samples, n) or not np.all(np.isfinite(arr)):
        raise SolverError(f"build(x, y, seed) must return (system, states) with states "
                          f"finite, of shape (samples, n) = ({samples}, {n}), got shape "
                          f"{arr.shape}")
    return system, arr


def _exponent(system: System, y0: Any, options: dict[str, Any]) -> tuple[float, str]:
    try:
        return largest_exponent(system, y0, **options), ""
    except RunFailed as exc:  # a point that fails is NaN in the map, with its reason
        return math.nan, str(exc)


Unit = tuple[int, int, int, Any, Any, "int | None"]
Result = tuple[int, int, int, float, str, "np.ndarray | None"]


def _chunk(build: Callable[..., Any] | bytes, units: list[Unit], options: dict[str, Any],
           samples: int | None) -> list[Result]:
    """One task of a worker: the points (row, column, sample, x, y, cell seed) of the
    chunk; a cell is built once for its samples in the chunk. ``build`` is the
    function, or its pickle (:func:`~spatial_pendulum.chaos.workers.by_value`)."""
    fn = _workers.loaded(build) if isinstance(build, bytes) else build
    out: list[Result] = []
    cell: tuple[int, int] | None = None
    made: tuple[System, np.ndarray] | str = ""
    for i, j, k, x, y, seed in units:
        if cell != (i, j):
            cell, made = (i, j), _built(fn, x, y, seed, samples)
        if isinstance(made, str):
            out.append((i, j, k, math.nan, made, None))
            continue
        system, states = made
        y0 = states if samples is None else states[k]
        out.append((i, j, k, *_exponent(system, y0, options),
                    None if samples is None else np.array(y0)))
    return out


#: Bytes a point of the map holds here: its task entry (a tuple of three small ints,
#: two floats and a seed: 88 + 48 + 36 bytes, ~180), its exponent and failure in the map and the
#: Dataset (4 x 8), and its share of the task lists (~44); its state (n floats, in
#: the result and the Dataset) where the map samples states.
_BYTES_PER_POINT = 180 + 4 * FLOAT + 44


def grid_cost(nx: int, ny: int, intervals: int | float = 1, samples: int = 1,
              n: int = 0) -> Cost:
    """The cost of a map of ``nx`` x ``ny`` cells of ``samples`` points each:
    :data:`_BYTES_PER_POINT` bytes a point (and 2 ``n`` floats of its state where
    ``samples`` > 1), and ``intervals`` orthonormalisation intervals (t_total /
    dt_orth, from :func:`~spatial_pendulum.integrate.budget.intervals`: an int, or a
    float beyond 2**62, inf included) a point as its steps (each at least one step),
    in Python integers where they are ints."""
    cells = int(nx) * int(ny)
    points = cells * int(samples)
    per = _BYTES_PER_POINT + (2 * int(n) * FLOAT if samples > 1 else 0)
    grid = f"{int(nx):.3g} x {int(ny):.3g}"
    if samples > 1:
        grid += f" cells x {int(samples):.3g} states"
    return Cost("chaos-map", "the grid (N of --x and --y, grid_x and grid_y)"
                + (" or the samples (--samples)" if samples > 1 else ""),
                f"{grid} = {points:.3g} points x {per} bytes"
                + (f" and {intervals:.3g} intervals each" if intervals > 1 else ""),
                nbytes=points * per, steps=points * intervals)


def _grid(name: str, values: Any) -> np.ndarray:
    arr = np.asarray(values)
    if arr.ndim != 1 or arr.size == 0:
        raise SolverError(f"{name} must be a non-empty 1-D sequence, got shape {arr.shape}")
    return arr


def _count(name: str, value: Any, *, least: int, none: bool = False) -> Any:
    if value is None and none:
        return None
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < least:
        raise SolverError(f"{name} must be an integer >= {least}"
                          + (" or None" if none else "") + f", got {value!r}")
    return int(value)


def chaos_map(build: Callable[..., tuple[System, Any]], grid_x: Sequence[Any],
              grid_y: Sequence[Any], *, t_total: float, t_transient: float = 0.0,
              dt_orth: float = 1.0, solver: Solver | None = None, x_name: str = "x",
              y_name: str = "y", samples: int | None = None, seed: int = 0,
              level: float | None = None, workers: int | None = None,
              progress: Callable[[int, int], Any] | None = None,
              chunk: int | None = None, mp_context: str | None = None) -> xr.Dataset:
    """The finite-time largest Lyapunov exponent at every point of a 2-D grid: of one
    orbit a point, or of ``samples`` states a cell with the fraction chaotic.

    Parameters
    ----------
    build : callable
        ``build(x, y) -> (system, y0)`` for one point (``x`` from ``grid_x``, ``y``
        from ``grid_y``); with ``samples``, ``build(x, y, seed) -> (system, states)``
        with ``states`` of shape (samples, n), drawn with the integer ``seed`` (the
        cell's, :func:`cell_seed`), or raising ``RunFailed`` for a cell that has no
        states (its samples are NaN with the message). Any function (a notebook's,
        a closure): it is sent to the workers by value. Its Jacobian is
        ``System.jac_function()``: its own, or the automatic one.
    grid_x, grid_y : sequence
        The coordinates of the grid (initial conditions or parameters).
    t_total, t_transient, dt_orth, solver
        As in :func:`~spatial_pendulum.chaos.lyapunov.lyapunov_spectrum`, per point.
    x_name, y_name : str
        Names of the two dimensions (for example "tilt", "energy").
    samples : int, optional
        States a cell (>= 1); default None: one orbit a point, ``build(x, y)``.
    seed : int
        The map's seed (>= 0, default 0), with ``samples``.
    level : float, optional
        The exponent [1/s] above which a state counts as chaotic; default
        :func:`regular_level` (``t_total``).
    workers : int, optional
        Worker processes; default all the cores this process may use. 1 computes the
        points here, in order, with no process.
    progress : callable, optional
        ``progress(done, total)``, in this process, after every chunk of points.
    chunk : int, optional
        Points per task (default: about a quarter of a worker's share, at most
        :data:`MAX_CHUNK`).
    mp_context : str, optional
        The workers' start method: "forkserver" (default where available) or "spawn"
        start them afresh, without the caller's ``__main__``; "fork" (POSIX) copies
        this process, where the caller runs no threads.

    Returns
    -------
    xarray.Dataset
        ``lambda_max`` (1/s; NaN where a run failed) and ``failure`` (the failure's
        message, "" elsewhere): dims ``(y_name, x_name)``, or ``(y_name, x_name,
        "sample")`` with ``samples``, where also ``chaotic_fraction`` (``(y_name,
        x_name)``: :func:`chaotic_fraction` of the cell's exponents), ``valid`` (the
        cell's finite exponents) and ``initial_state`` (``(y_name, x_name, "sample",
        "component")``: the states, NaN where the cell had none); the coordinates
        ``grid_y`` and ``grid_x``; the settings (``level`` among them) as attributes.
    """
    import xarray as xr

    gx = _grid("grid_x", grid_x)
    gy = _grid("grid_y", grid_y)
    if not callable(build):
        raise SolverError(f"build must be a function build(x, y) -> (system, y0), got "
                          f"{type(build).__name__}")
    if not (isinstance(x_name, str) and isinstance(y_name, str) and x_name and y_name
            and x_name != y_name and "sample" not in (x_name, y_name)
            and "component" not in (x_name, y_name)):
        raise SolverError(f"x_name and y_name must be two different names, not 'sample' "
                          f"or 'component', got {x_name!r}, {y_name!r}")
    samples = _count("samples", samples, least=1, none=True)
    seed = _count("seed", seed, least=0)
    solver = solver_or_default(solver)
    t_total, t_transient, dt_orth = check_times(t_total, t_transient, dt_orth, solver)
    if level is None:
        level = regular_level(t_total)
    elif isinstance(level, bool) or not isinstance(level, numbers.Real) \
            or not math.isfinite(float(level)):
        raise SolverError(f"level must be a finite number [1/s], got {level!r}")
    level = float(level)
    m = intervals(t_total / dt_orth)  # as lyapunov_spectrum counts them: one source
    Cost("chaos-map", "dt_orth (--dt-orth) or t_total (--t-total)",
         f"{m:.3g} intervals of {dt_orth:.3g} s over {t_total:.3g} s a point",
         steps=m).check()
    per = samples or 1
    grid_cost(gx.size, gy.size, m, per).check()
    if workers is None:
        workers = available_cores()
    elif isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise SolverError(f"workers must be an integer >= 1, got {workers!r}")
    ctx = _workers.context(mp_context) if workers != 1 else None  # refused before any work
    first = _built(build, gx[0].item(), gy[0].item(),
                   None if samples is None else cell_seed(seed, 0, 0), samples)
    n = 0 if isinstance(first, str) else int(first[0].n)  # a bad build fails here, once
    if samples is not None:
        grid_cost(gx.size, gy.size, m, per, n).check()
    options = {"t_total": t_total, "t_transient": t_transient, "dt_orth": dt_orth,
               "solver": solver}
    units: list[Unit] = [
        (i, j, k, gx[j].item(), gy[i].item(), None if samples is None else cell_seed(seed, i, j))
        for i in range(gy.size) for j in range(gx.size) for k in range(per)]
    total = len(units)
    if chunk is None:
        chunk = max(1, min(MAX_CHUNK, math.ceil(total / (4 * workers))))
    elif isinstance(chunk, bool) or not isinstance(chunk, int) or chunk < 1:
        raise SolverError(f"chunk must be an integer >= 1, got {chunk!r}")
    lam = np.full((gy.size, gx.size, per), np.nan)
    why = np.full((gy.size, gx.size, per), "", dtype=object)
    drawn: dict[tuple[int, int, int], np.ndarray] = {}
    tasks = [units[a:a + chunk] for a in range(0, total, chunk)]
    done = 0

    def collect(rows: list[Result]) -> None:
        nonlocal done
        for i, j, k, value, reason, state in rows:
            lam[i, j, k] = value
            why[i, j, k] = reason
            if state is not None:
                drawn[i, j, k] = state
        done += len(rows)
        if progress is not None:
            progress(done, total)

    if workers == 1 or len(tasks) == 1:
        for task in tasks:
            collect(_chunk(build, task, options, samples))
    else:
        blob = _workers.by_value(build)  # refused here, in one line, if it cannot go
        with _workers.pool(min(workers, len(tasks)), ctx) as pool:
            pending: set[Future[Any]] = {pool.submit(_chunk, blob, task, options, samples)
                                         for task in tasks}
            try:
                while pending:
                    finished, pending = wait(pending, return_when=FIRST_COMPLETED)
                    for fut in finished:
                        collect(fut.result())
            except BaseException:
                for fut in pending:
                    fut.cancel()
                raise
    if drawn:  # the state's size, where the first cell had none
        n = next(iter(drawn.values())).size
    states = np.full((gy.size, gx.size, per, n), np.nan)
    for (i, j, k), state in drawn.items():
        states[i, j, k] = state
    settings = {"t_total": t_total, "t_transient": t_transient, "dt_orth": dt_orth,
                "solver": solver_settings(solver), "level": level,
                "method": "Benettin, one tangent vector (finite-time largest exponent)"}
    attrs = {"t_total": t_total, "t_transient": t_transient, "dt_orth": dt_orth,
             "solver": solver.name, "level": level}
    lam_attrs = {"units": "1/s", "long_name": "finite-time largest Lyapunov exponent"}
    coords: dict[str, Any] = {y_name: gy, x_name: gx}
    if samples is None:
        data: dict[str, Any] = {
            "lambda_max": ((y_name, x_name), lam[:, :, 0], lam_attrs),
            "failure": ((y_name, x_name), why[:, :, 0].astype(str))}
    else:
        settings.update(samples=samples, seed=seed,
                        fraction="share of a cell's finite exponents > level")
        attrs.update(samples=samples, seed=seed)
        cell = (y_name, x_name)
        data = {
            "lambda_max": ((*cell, "sample"), lam, lam_attrs),
            "failure": ((*cell, "sample"), why.astype(str)),
            "chaotic_fraction": (cell, chaotic_fraction(lam, level),
                                 {"units": "1", "long_name": f"fraction of the states with "
                                  f"lambda_max > {level:.4g} 1/s"}),
            "valid": (cell, np.isfinite(lam).sum(axis=-1),
                      {"long_name": "states whose exponent was computed"}),
            "initial_state": ((*cell, "sample", "component"), states,
                              {"long_name": "the sampled initial states"})}
        coords["sample"] = np.arange(per)
        coords["component"] = np.arange(n)
    attrs["settings_json"] = json.dumps(settings)
    return xr.Dataset(data, coords=coords, attrs=attrs)
