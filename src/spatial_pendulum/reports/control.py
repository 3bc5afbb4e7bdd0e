"""The control study of a configuration (``spatial-pendulum control``): linearise
about the equilibrium of ``[control]`` with the torque of joint 1 as input, check A
and B against finite differences, test controllability, design the LQR
(python-control), simulate on the nonlinear pendulum within the ``[torque] limit``
(a disturbance rejected by the LQR; the swing-up, energy pump with arm centring and
the LQR near the top, within the torque limit and ``[control] arm_travel``), and
write the figures (:mod:`spatial_pendulum.viz.control`), the swing-up's samples and
the JSON report together, or nothing (``docs/control.md``)."""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

#: The figures, by name without the extension (that of the format).
FIGURES = {"swing_up": "swing_up", "disturbance": "disturbance"}
#: The swing-up run's samples, beside its figure; the columns of its header line.
SWING_UP_CSV = "swing_up.csv"
CSV_COLUMNS = ("t", "theta", "phi", "theta_dot", "phi_dot", "u")
#: The column added with a [motor]: the voltage commanded [V] (u is the motor's torque).
CSV_VOLTAGE = "V"
#: The disturbance: an impulse on phi_dot at this time of a run of this length [s].
DISTURBANCE_TIME = 0.5
DISTURBANCE_RUN = 5.0
#: Titles of the figures.
TITLES = {"swing_up": "Energy swing-up with arm centring, LQR near the top",
          "disturbance": "LQR: an impulse on the pendulum's rate rejected"}


def _solver(cfg: Any, t_end: float) -> Any:
    from spatial_pendulum.errors import ConfigError, SolverError
    from spatial_pendulum.integrate import SOLVERS
    from spatial_pendulum.simulation.simulate import FORCED_SYMPLECTIC, solver_for

    options = {k: v for k, v in cfg.solver.items() if k not in ("method", "t_end", "output_dt")}
    if SOLVERS[cfg.solver["method"]].symplectic:
        raise ConfigError(f"[solver] {FORCED_SYMPLECTIC.format(method=cfg.solver['method'])}")
    try:
        return solver_for(cfg.solver["method"], t_end, **options)
    except SolverError as exc:
        raise ConfigError(f"[solver] {exc}") from exc


def _pairs(values: Any) -> list[list[float]]:
    return [[float(v.real), float(v.imag)] for v in values]


def _matrix(a: Any) -> list[list[float]]:
    return [[float(x) for x in row] for row in a]


def design(cfg: Any) -> dict[str, Any]:
    """The design and the simulations of ``cfg``: a dict of the report's entries and
    the runs (keys ``"runs"``: name -> ControlledRun)."""
    import numpy as np

    from spatial_pendulum.analysis import control as C
    from spatial_pendulum.analysis.digital import DigitalLoop, dlqr, simulate_digital
    from spatial_pendulum.io.config import control_settings
    from spatial_pendulum.model.compiled import Model
    from spatial_pendulum.model.forces import Forces

    settings = control_settings(cfg)
    t_end = float(settings["t_end"])
    output_dt = float(cfg.solver.get("output_dt", C.OUTPUT_DT))
    # the swing-up's samples, refused before the design and the disturbance's run
    C.run_cost(t_end, output_dt, "control").check()
    forces = cfg.forces if cfg.forces is not None else Forces()
    limit = forces.command_limit  # with a [motor], its voltage limit
    model = Model(cfg.params, Forces(forces.friction, motor=forces.motor))
    plant = C.plant(model, settings["equilibrium"])
    A_fd, B_fd = C.finite_difference_plant(plant)
    _, rank = plant.controllability()
    ctrl = C.lqr(plant, settings["q"], settings["r"])
    solver = _solver(cfg, t_end)
    eq = plant.equilibrium
    kick = float(settings["disturbance"])
    t_dist = min(DISTURBANCE_RUN, max(t_end, 2 * DISTURBANCE_TIME))
    loop = DigitalLoop.from_settings(settings)  # [control] sample_time: a digital loop
    digital = None
    if loop is None:
        dist = C.simulate_lqr(ctrl, list(eq.y), t_dist, limit=limit,
                              disturbance=(DISTURBANCE_TIME, [0.0, 0.0, 0.0, kick]),
                              solver=solver, output_dt=min(output_dt, 1e-2))
    else:
        digital = dlqr(plant, settings["q"], settings["r"], loop)
        dist = simulate_digital(digital, None, list(eq.y), t_dist, loop, limit=limit,
                                disturbance=(DISTURBANCE_TIME, [0.0, 0.0, 0.0, kick])
                                ).controlled()
    runs: dict[str, Any] = {"disturbance": dist}
    top = eq.phi
    disturbance = {
        "impulse_phi_dot": kick,
        "time": DISTURBANCE_TIME,
        "rejected": dist.time_to_upright(top) is not None if settings["equilibrium"] ==
        "inverted" else bool(abs(dist.y[-1, 1] - top) < C.UPRIGHT_ANGLE),
        "time_to_recover": dist.time_to_upright(top),
        "final_state": [float(v) for v in dist.y[-1]],
        "max_torque": dist.max_torque,
        "max_command": dist.max_command,
        "energy_balance_error": dist.energy_balance_error,
    }
    if settings["equilibrium"] == "inverted":
        travel = float(settings["arm_travel"])
        ref = float(settings["arm_reference"])
        if settings["swing_up"] == "plan":
            assert limit is not None  # [control] swing_up = "plan" needs one (io.config)
            sw, outcome, how = _planned(model, settings, limit, t_end, solver, output_dt)
        else:
            # the pump's torque bound: with a [motor] its stall torque at the voltage limit
            gains = C.swing_up_gains(model, forces.torque_limit, travel, top,
                                     settings.get("energy_gain"))
            sw = C.swing_up(ctrl, settings["start"], t_end, gains=gains,
                            switch_angle=math.radians(settings["switch_angle"]), limit=limit,
                            arm_reference=ref, solver=solver, output_dt=output_dt)
            outcome = C.swing_up_outcome(sw, model, limit=limit, arm_travel=travel,
                                         arm_reference=ref, top=top)
            how = {
                "start": [float(v) for v in settings["start"]],
                "energy_gain": gains.energy_gain,
                "gains": {"energy_gain": gains.energy_gain, "pump_limit": gains.pump_limit,
                          "arm_inertia": gains.arm_inertia, "centre_rate": gains.centre_rate,
                          "centre_damping": gains.centre_damping,
                          "natural_rate": gains.natural_rate,
                          "energy_gap": gains.energy_gap, "torque_limit": gains.torque_limit},
                "switch_angle_deg": float(settings["switch_angle"]),
            }
        runs["swing_up"] = sw
        swing: dict[str, Any] = {
            "method": settings["swing_up"],
            "success": outcome.success,
            "time_to_upright": outcome.time_to_upright,
            "max_torque": outcome.max_torque,
            "max_command": outcome.max_command,
            "max_abs_theta": outcome.max_abs_theta,
            "arm_travel_used": outcome.arm_travel_used,
            "arm_travel": travel,
            "arm_reference": ref,
            "energy_fraction": outcome.energy_fraction,
            "switch_time": sw.switch_time,
            **how,
            "within_limit": outcome.within_limit,
            "within_travel": outcome.within_travel,
            "energy_balance_error": sw.energy_balance_error,
            "final_state": [float(v) for v in sw.y[-1]],
            "message": outcome.message + (
                '; or plan it within both limits: [control] swing_up = "plan"'
                if not outcome.success and settings["swing_up"] == "energy"
                and forces.motor is None and limit is not None else ""),
        }
    else:
        swing = {"success": None, "time_to_upright": None,
                 "note": "the LQR holds the hanging equilibrium: no swing-up"}
    return {
        "equilibrium": {"name": settings["equilibrium"], "theta": eq.theta, "phi": eq.phi,
                        "y": [float(v) for v in eq.y]},
        "A": _matrix(plant.A),
        "B": _matrix(plant.B),
        "K": _matrix(ctrl.K),
        "closed_loop_eigenvalues": _pairs(ctrl.closed_loop_eigenvalues),
        "open_loop_eigenvalues": _pairs(plant.eigenvalues),
        "finite_difference_error": {"A": float(np.max(np.abs(A_fd - plant.A))),
                                    "B": float(np.max(np.abs(B_fd - plant.B)))},
        "controllability_rank": rank,
        "controllable": rank == 4,
        "stable": ctrl.stable,
        "weights": {"q": [float(v) for v in settings["q"]], "r": float(settings["r"])},
        "command_limit": limit,
        "torque_limit": forces.torque_limit,
        "input": forces.command[0],
        **({"motor": forces.motor.values()} if forces.motor is not None else {}),
        "actuated": ["theta"],
        "solver": solver.name,
        "swing_up": swing,
        "disturbance": disturbance,
        **({"digital": digital.summary()} if digital is not None else {}),
        "units": {"A": "1/s, 1/s^2 (rows theta_dot, phi_dot, theta_ddot, phi_ddot)",
                  **({"B": "N m/(V kg m^2)", "K": "V/rad, V s/rad", "command": "V"}
                     if forces.motor is not None else
                     {"B": "1/(kg m^2)", "K": "N m/rad, N m s/rad", "command": "N m"}),
                  "command_limit": "V" if forces.motor is not None else "N m",
                  "torque_limit": "N m (with a motor its stall torque at the voltage limit)",
                  "eigenvalues": "1/s", "torque": "N m", "time": "s", "energy": "J"},
        "runs": runs,
    }


def _planned(model: Any, settings: dict[str, Any], limit: float, t_end: float, solver: Any,
             output_dt: float) -> tuple[Any, Any, dict[str, Any]]:
    """The planned swing-up of ``[control] swing_up = "plan"``: the least time within
    ``plan_horizon`` (``analysis.swing_plan``, from rest hanging), tracked to
    ``t_end``; (its run, its outcome, the report's entries of the plan). A request
    with no plan within the limits is :class:`RunFailed` (the command's status 3)."""
    from spatial_pendulum.analysis import swing_plan as SP
    from spatial_pendulum.errors import ParameterError, RunFailed

    try:
        plan = SP.plan_swing_up(model, limit, float(settings["arm_travel"]),
                                float(settings["plan_horizon"]),
                                reference=float(settings["arm_reference"]), objective="time")
    except ParameterError as exc:  # the settings are checked: no plan within the limits
        raise RunFailed(f"the swing-up failed: {exc}") from None
    planned = SP.track(model, plan, t_end, q=settings["q"], r=settings["r"], solver=solver,
                       output_dt=output_dt)
    how = {"start": [float(v) for v in plan.y[0]], "plan_horizon": plan.horizon,
           "plan_intervals": int(plan.t.size - 1), "plan_iterations": int(plan.iterations)}
    return planned.run, planned.outcome, how


def output_paths(out_dir: str | os.PathLike[str], json_path: str | None, *,
                 force: bool = False, fmt: str = "png") -> dict[str, Path]:
    """The output files (figures in ``out_dir``, the JSON report); ConfigError if one
    cannot be written (checked before the study, so that it fails fast)."""
    from spatial_pendulum.io.output import check_output_dir, check_output_path

    out = Path(out_dir)
    files = {key: out / f"{stem}.{fmt}" for key, stem in FIGURES.items()}
    files["swing_up_csv"] = out / SWING_UP_CSV
    check_output_dir(out, files=files.values(), force=force)
    if json_path:
        files["json"] = check_output_path(json_path, force=force, name="--json")
    return files


def write_study(cfg: Any, files: dict[str, Path], fmt: str = "png") -> dict[str, Any]:
    """Run :func:`design` on ``cfg`` and write its figures, the swing-up's samples
    (``swing_up.csv``) and the JSON report to ``files`` (:func:`output_paths`) in one
    transaction; return the report (the swing-up's figure and samples are left out
    for the hanging equilibrium). A swing-up that fails (not upright to the end, or
    beyond the torque limit or the arm travel) is :class:`RunFailed` with its one
    line, before anything is written."""
    from spatial_pendulum.errors import RunFailed
    from spatial_pendulum.io.output import Transaction, metadata, png_metadata, write_json
    from spatial_pendulum.viz.common import caption_text, run_caption, save_figure
    from spatial_pendulum.viz.control import control_columns, control_figure

    report = design(cfg)
    runs = report.pop("runs")
    if report["swing_up"]["success"] is False:
        raise RunFailed(report["swing_up"]["message"])
    if "swing_up" not in runs:
        files.pop("swing_up", None)
        files.pop("swing_up_csv", None)
    report["metadata"] = metadata(cfg.inputs(), {"command": "control"})
    inputs = {k: v for k, v in cfg.inputs().items() if k != "initial"}  # not the runs' starts
    caption = caption_text(run_caption(inputs))
    # the figures show the torque: with a motor, its stall torque at the voltage limit
    limit = cfg.forces.torque_limit if cfg.forces is not None else None
    top = report["equilibrium"]["phi"]
    with Transaction() as tx:
        for key, r in runs.items():
            fig = control_figure(control_columns(r), limit=limit, switch_time=r.switch_time,
                                 top=top, title=TITLES[key], caption=caption)
            save_figure(fig, tx.path(files[key]), fmt, png_metadata(report["metadata"]))
        if "swing_up_csv" in files:
            _write_csv(tx.path(files["swing_up_csv"]), runs["swing_up"],
                       motor=cfg.forces is not None and cfg.forces.motor is not None)
        if "json" in files:
            write_json(tx.path(files["json"]), report)
    return report


def _write_csv(path: Path, run: Any, motor: bool = False) -> None:
    """The swing-up's samples: t, the state and joint 1's torque u, a header line;
    with a motor (``motor``) a last column V, the voltage commanded."""
    import numpy as np

    columns = [run.t, run.y[:, :4], run.torque[:, 0]]
    names: tuple[str, ...] = CSV_COLUMNS
    if motor:
        columns.append(run.command[:, 0])
        names = (*CSV_COLUMNS, CSV_VOLTAGE)
    data = np.column_stack(columns)
    np.savetxt(path, data, delimiter=",", header=",".join(names), comments="",
               fmt="%.17g")
