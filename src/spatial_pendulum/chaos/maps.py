"""Chaos maps: the finite-time largest Lyapunov exponent over a 2-D grid of initial
conditions or parameters, computed in parallel over all cores.

Each point is one :func:`~spatial_pendulum.chaos.lyapunov.lyapunov_spectrum` with a
single tangent vector (k = 1: the cost of about two trajectories), built by the
caller's ``build(x, y) -> (system, y0)``. The points are computed in worker
processes (:class:`concurrent.futures.ProcessPoolExecutor`), not threads: the
kernels are compiled, but the driver between two QR steps is Python and would hold
the interpreter's lock. ``build`` is sent to the workers by pickling, so it must be
a module-level function, or a :func:`functools.partial` of one, of picklable values.
Every worker compiles the tangent field once (a fraction of a second; the compiled
kernels themselves come from numba's disk cache).

Points are handed out in chunks of consecutive points (rows first, so that a chunk
shares the compiled functions it needs), ``progress(done, total)`` is called in the
calling process after every chunk, and the result is an :class:`xarray.Dataset` with
the grid's coordinates, writable with ``to_netcdf``.
"""

from __future__ import annotations

import json
import math
import multiprocessing
import os
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from typing import TYPE_CHECKING, Any

import numpy as np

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

__all__ = ["available_cores", "chaos_map", "largest_exponent"]

#: Points per task handed to a worker, at most (a task of the pendulum over 100 s
#: takes a few seconds: progress is reported that often).
MAX_CHUNK = 32


def available_cores() -> int:
    """The cores this process may run on (its affinity where known)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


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


def _point(build: Callable[[Any, Any], Any], x: Any, y: Any,
           options: dict[str, Any]) -> tuple[float, str]:
    built = build(x, y)
    if not (isinstance(built, tuple) and len(built) == 2):
        raise SolverError(f"build(x, y) must return (system, y0), got {type(built).__name__}")
    system, y0 = built
    try:
        return largest_exponent(system, y0, **options), ""
    except RunFailed as exc:  # a point that fails is NaN in the map, with its reason
        return math.nan, str(exc)


def _chunk(build: Callable[[Any, Any], Any], points: list[tuple[int, int, Any, Any]],
           options: dict[str, Any]) -> list[tuple[int, int, float, str]]:
    """One task of a worker: the points (row, column, x, y) of the chunk."""
    return [(i, j, *_point(build, x, y, options)) for i, j, x, y in points]


#: Bytes a point of the map holds here: its task entry (a tuple of two ints and two
#: floats, ~180 bytes), its exponent and failure in the map and the Dataset (4 x 8),
#: and its share of the task lists (~44).
_BYTES_PER_POINT = 180 + 4 * FLOAT + 44


def grid_cost(nx: int, ny: int, intervals: int | float = 1) -> Cost:
    """The cost of a map of ``nx`` x ``ny`` points: :data:`_BYTES_PER_POINT` bytes a
    point, and ``intervals`` orthonormalisation intervals (t_total / dt_orth, from
    :func:`~spatial_pendulum.integrate.budget.intervals`: an int, or a float beyond
    2**62, inf included) a point as its steps (each at least one step), in Python
    integers where they are ints."""
    points = int(nx) * int(ny)
    return Cost("chaos-map", "the grid (N of --x and --y, grid_x and grid_y)",
                f"{int(nx):.3g} x {int(ny):.3g} = {points:.3g} points x {_BYTES_PER_POINT} bytes"
                + (f" and {intervals:.3g} intervals each" if intervals > 1 else ""),
                nbytes=points * _BYTES_PER_POINT, steps=points * intervals)


def _grid(name: str, values: Any) -> np.ndarray:
    arr = np.asarray(values)
    if arr.ndim != 1 or arr.size == 0:
        raise SolverError(f"{name} must be a non-empty 1-D sequence, got shape {arr.shape}")
    return arr


def _context(method: str | None) -> Any:
    """The start method's context: by default forkserver where there is one (workers
    forked from a clean server process: safe whatever threads the caller runs, the
    default of Python 3.14), else spawn."""
    methods = multiprocessing.get_all_start_methods()
    if method is None:
        method = "forkserver" if "forkserver" in methods else "spawn"
    if method not in methods:
        raise SolverError(f"mp_context must be one of {', '.join(methods)}, got {method!r}")
    return multiprocessing.get_context(method)


def chaos_map(build: Callable[[Any, Any], tuple[System, Any]], grid_x: Sequence[Any],
              grid_y: Sequence[Any], *, t_total: float, t_transient: float = 0.0,
              dt_orth: float = 1.0, solver: Solver | None = None, x_name: str = "x",
              y_name: str = "y", workers: int | None = None,
              progress: Callable[[int, int], Any] | None = None,
              chunk: int | None = None, mp_context: str | None = None) -> xr.Dataset:
    """The finite-time largest Lyapunov exponent at every point of a 2-D grid.

    Parameters
    ----------
    build : callable
        ``build(x, y) -> (system, y0)`` for one point (``x`` from ``grid_x``, ``y``
        from ``grid_y``): a picklable module-level function or ``functools.partial``.
        Its Jacobian is ``System.jac_function()``: its own, or the automatic one.
    grid_x, grid_y : sequence
        The coordinates of the grid (initial conditions or parameters).
    t_total, t_transient, dt_orth, solver
        As in :func:`~spatial_pendulum.chaos.lyapunov.lyapunov_spectrum`, per point.
    x_name, y_name : str
        Names of the two dimensions (for example "tilt", "energy").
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
        start them afresh, so a script that calls this must do so under ``if
        __name__ == "__main__":`` and ``build`` must be importable (not defined in a
        notebook); "fork" (POSIX) copies this process, for notebooks, where the
        caller runs no threads.

    Returns
    -------
    xarray.Dataset
        ``lambda_max`` (dims ``(y_name, x_name)``, 1/s; NaN where a run failed) and
        ``failure`` (the failure's message, "" elsewhere), with the coordinates
        ``grid_y`` and ``grid_x`` and the settings as attributes.
    """
    import xarray as xr

    gx = _grid("grid_x", grid_x)
    gy = _grid("grid_y", grid_y)
    if not callable(build):
        raise SolverError(f"build must be a function build(x, y) -> (system, y0), got "
                          f"{type(build).__name__}")
    if not (isinstance(x_name, str) and isinstance(y_name, str) and x_name and y_name
            and x_name != y_name):
        raise SolverError(f"x_name and y_name must be two different names, got "
                          f"{x_name!r}, {y_name!r}")
    solver = solver_or_default(solver)
    t_total, t_transient, dt_orth = check_times(t_total, t_transient, dt_orth, solver)
    m = intervals(t_total / dt_orth)  # as lyapunov_spectrum counts them: one source
    Cost("chaos-map", "dt_orth (--dt-orth) or t_total (--t-total)",
         f"{m:.3g} intervals of {dt_orth:.3g} s over {t_total:.3g} s a point",
         steps=m).check()
    grid_cost(gx.size, gy.size, m).check()
    options = {"t_total": t_total, "t_transient": t_transient, "dt_orth": dt_orth,
               "solver": solver}
    context = _context(mp_context) if workers != 1 else None
    if workers is None:
        workers = available_cores()
    elif isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise SolverError(f"workers must be an integer >= 1, got {workers!r}")
    points = [(i, j, gx[j].item(), gy[i].item()) for i in range(gy.size) for j in range(gx.size)]
    total = len(points)
    if chunk is None:
        chunk = max(1, min(MAX_CHUNK, math.ceil(total / (4 * workers))))
    elif isinstance(chunk, bool) or not isinstance(chunk, int) or chunk < 1:
        raise SolverError(f"chunk must be an integer >= 1, got {chunk!r}")
    lam = np.full((gy.size, gx.size), np.nan)
    why = np.full((gy.size, gx.size), "", dtype=object)
    tasks = [points[a:a + chunk] for a in range(0, total, chunk)]
    done = 0

    def collect(rows: list[tuple[int, int, float, str]]) -> None:
        nonlocal done
        for i, j, value, reason in rows:
            lam[i, j] = value
            why[i, j] = reason
        done += len(rows)
        if progress is not None:
            progress(done, total)

    if workers == 1:
        for task in tasks:
            collect(_chunk(build, task, options))
    else:
        with ProcessPoolExecutor(max_workers=min(workers, len(tasks)),
                                 mp_context=context) as pool:
            pending: set[Future[Any]] = {pool.submit(_chunk, build, task, options)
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
    settings = {"t_total": options["t_total"], "t_transient": options["t_transient"],
                "dt_orth": options["dt_orth"], "solver": solver_settings(solver),
                "method": "Benettin, one tangent vector (finite-time largest exponent)"}
    return xr.Dataset(
        {"lambda_max": ((y_name, x_name), lam,
                        {"units": "1/s", "long_name": "finite-time largest Lyapunov exponent"}),
         "failure": ((y_name, x_name), why.astype(str))},
        coords={y_name: gy, x_name: gx},
        attrs={"t_total": options["t_total"], "t_transient": options["t_transient"],
               "dt_orth": options["dt_orth"], "solver": solver.name,
               "settings_json": json.dumps(settings)},
    )
