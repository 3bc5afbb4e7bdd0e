"""Running a configuration and writing its outputs: the library side of the CLI."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from spatial_pendulum.errors import RunFailed
from spatial_pendulum.io.config import RunConfig
from spatial_pendulum.io.files import RUN_FILE_LIMIT
from spatial_pendulum.io.output import Transaction, metadata, write_json
from spatial_pendulum.simulation.trajectory import FORCED_UNITS, STATE_NAMES, UNITS, Trajectory


def metadata_path(out: Path) -> Path:
    """The metadata file of an output: its name with ``.json`` appended (``run.csv``
    -> ``run.csv.json``), so that the outputs of one config never share one."""
    return out.with_name(out.name + ".json")


def run_config(cfg: RunConfig, *, progress: bool = False) -> Trajectory:
    from spatial_pendulum.simulation.simulate import simulate

    return simulate(cfg.model(), cfg.y0, progress=progress, **cfg.simulate_kwargs())


def run_metadata(traj: Trajectory, cfg: RunConfig) -> dict[str, Any]:
    return metadata(
        cfg.inputs(),
        {
            "method": traj.method,
            "settings": dict(traj.settings),
            "summary": traj.summary(),
            "columns": list(traj.columns()),
            "units": {**UNITS, **(FORCED_UNITS if traj.forced else {})},
        },
    )


def _forced_columns(chunk: Any) -> dict[str, np.ndarray]:
    """The columns a forced run adds (:data:`FORCED_UNITS`); none for the free one."""
    if chunk.work is None:
        return {}
    return {"work": chunk.work, "dissipation": chunk.dissipation,
            "torque_theta": chunk.torque[:, 0], "torque_phi": chunk.torque[:, 1]}


#: Samples per chunk of a streamed run (a few MB of states).
STREAM_WINDOW = 1 << 16

#: Limits above which the command line refuses a run unless told to go on
#: (``--allow-long``): steps of a fixed-step method and bytes of output.
MAX_STEPS = 10**10
MAX_OUTPUT_BYTES = RUN_FILE_LIMIT  # what plot and animate read (io/files.py)
#: Bytes per sample written: 7 columns of ~20 characters (CSV), 7 float64 (NetCDF).
#: The cost of one step is the solver's own declaration
#: (:attr:`~spatial_pendulum.integrate.solvers.Solver.seconds_per_step`).
BYTES_PER_SAMPLE = {"csv": 150, "netcdf": 56}


def _duration(seconds: float) -> str:
    for unit, size in (("days", 86400.0), ("hours", 3600.0), ("minutes", 60.0)):
        if seconds >= size:
            return f"{seconds / size:.3g} {unit}"
    return f"{seconds:.3g} s"


def check_budget(plan: Any, fmt: str) -> None:
    """Refuse a run (a :class:`~spatial_pendulum.simulation.simulate.Plan`) whose
    steps or output exceed :data:`MAX_STEPS` or :data:`MAX_OUTPUT_BYTES`, with the
    estimate and the option that allows it."""
    from spatial_pendulum.errors import ConfigError

    samples = len(plan.grid)
    size = samples * BYTES_PER_SAMPLE[fmt]
    if size > MAX_OUTPUT_BYTES:
        raise ConfigError(
            f"the run writes {samples:.3g} samples, about {size / 1e9:.3g} GB of {fmt}, more "
            f"than the limit of {MAX_OUTPUT_BYTES / 1e9:.3g} GB: raise [solver] output_dt, or "
            "pass --allow-long to write it anyway")
    if plan.solver.fixed_step:
        steps = plan.solver.steps(plan.t_end)
        if steps > MAX_STEPS:
            per = plan.solver.seconds_per_step
            cost = (f", about {_duration(steps * per)} at {per * 1e9:.3g} ns per step "
                    f"(measured)" if per > 0 else "")
            limit = f" ({_duration(MAX_STEPS * per)})" if per > 0 else ""
            raise ConfigError(
                f"the run takes {steps:.3g} {plan.solver.name} steps{cost}, more "
                f"than the limit of {MAX_STEPS:.0e} steps{limit}: "
                "raise [solver] dt, or pass --allow-long to run it anyway")


def run_and_write(cfg: RunConfig, out: Path, meta_path: Path, *, fmt: str = "csv",
                  progress: bool = False, partial: bool = False,
                  window: int = STREAM_WINDOW, limits: bool = True) -> dict[str, Any]:
    """Run ``cfg`` and write its samples to ``out`` as they come (memory bounded by
    ``window`` samples, not by the run), with the metadata in ``meta_path``; return
    the summary. All or nothing through one :class:`Transaction`:

    * a run that fails (non-finite state, step budget, energy that overflows) or is
      interrupted (Ctrl-C, SIGTERM, SIGHUP) writes nothing and leaves no temporary
      file; :class:`RunFailed` or the interruption is raised;
    * with ``partial``, it writes instead what it has, labelled: the metadata says
      ``"complete": false`` with where and why it stopped (and so do a NetCDF's
      attributes), and the run's failure or interruption is raised after the commit.
    """
    from spatial_pendulum.io.stream import appender
    from spatial_pendulum.simulation.cf import global_attrs
    from spatial_pendulum.simulation.simulate import ProgressBar, prepare, stream
    from spatial_pendulum.simulation.trajectory import SummaryAccumulator

    plan = prepare(cfg.model(), cfg.y0, **cfg.simulate_kwargs())
    if limits:  # runaway runs refused before any work (--allow-long: limits=False)
        check_budget(plan, fmt)
    bar = ProgressBar(progress, plan.t_end)
    st = stream(plan, window=window, progress=bar)
    acc = SummaryAccumulator(plan.model.p_theta_conserved, forced=plan.forced)
    columns = ["t", *STATE_NAMES, "energy", "p_theta", *(FORCED_UNITS if plan.forced else ())]
    units = {**UNITS, **FORCED_UNITS}
    stopped: BaseException | None = None
    failure: str | None = None
    with Transaction() as tx:
        writer = appender(fmt, tx.path(out), columns, units)
        meta_tmp = tx.path(meta_path, name="metadata file")
        try:
            try:
                for chunk in st:
                    bad = ~(np.isfinite(chunk.energy) & np.isfinite(chunk.p_theta))
                    if bad.any():
                        failure = (f"the energy or p_theta is not finite at t = "
                                   f"{float(chunk.t[np.argmax(bad)]):.6g} s although the "
                                   "state is: it overflows double precision (rates too large)")
                        break
                    writer.append({"t": chunk.t, **{n: chunk.y[:, i] for i, n in
                                                    enumerate(STATE_NAMES)},
                                   "energy": chunk.energy, "p_theta": chunk.p_theta,
                                   **_forced_columns(chunk)})
                    acc.add(chunk.t, chunk.energy, chunk.p_theta,  # once written whole
                            chunk.work, chunk.dissipation)
            except BaseException as exc:  # Ctrl-C, SIGTERM, SIGHUP: an interruption
                if not partial or isinstance(exc, Exception):
                    raise
                stopped = exc
                writer.keep_rows(acc.samples)  # the rows the summary counted
            finally:
                bar.close()
            if failure is None and stopped is None and not st.success:
                failure = f"{st.message[:1].lower()}{st.message[1:].rstrip('.')}"
            complete = failure is None and stopped is None
            if not complete and not partial:
                raise RunFailed(f"{failure}; no output written")
            summary = acc.summary(st.status if st.status is not None else 0,
                                  st.message or "interrupted", plan.solver.name,
                                  st.stats.get("nfev", 0), st.stats.get("nsteps", 0),
                                  st.stats.get("nrejected", 0))
            why = (failure if failure is not None else
                   f"interrupted ({type(stopped).__name__})" if stopped is not None else None)
            meta = metadata(cfg.inputs(), {
                "method": plan.solver.name,
                "settings": dict(plan.settings),
                "summary": summary,
                "columns": columns,
                "units": {c: units[c] for c in columns},
                "complete": complete,
                **({"stopped": {"t_reached": st.t_reached, "last_sample": acc.t_final,
                                "reason": why}} if not complete else {}),
            })
            attrs = {k: summary[k] for k in ("status", "message", "method", "nfev", "nsteps",
                                             "nrejected", "energy_drift", "p_theta_drift",
                                             "energy_balance_error")
                     if summary.get(k) is not None}
            writer.close({**global_attrs(plan.model.params, cfg.y0, plan.settings), **attrs,
                          "metadata_json": json.dumps(meta, allow_nan=True),
                          "complete": int(complete),
                          **({"stopped_reason": why} if why else {})})
        except BaseException:
            writer.abort()
            raise
        write_json(meta_tmp, meta)
    if stopped is not None:
        raise stopped
    if failure is not None:
        raise RunFailed(f"{failure}; partial output written to {str(out)!r} (up to t = "
                        f"{acc.t_final if acc.t_final is not None else 0.0:.6g} s)")
    return summary
