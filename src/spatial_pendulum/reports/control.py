"""The control study of a configuration (``spatial-pendulum control``): linearise
about the equilibrium of ``[control]`` with the torque of joint 1 as input, check A
and B against finite differences, test controllability, design the LQR
(python-control), simulate on the nonlinear pendulum within the ``[torque] limit``
(a disturbance rejected by the LQR; the energy swing-up switched to the LQR near the
top), and write the figures (:mod:`spatial_pendulum.viz.control`) and the JSON
report together, or nothing (``docs/control.md``)."""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

#: The figures, by name without the extension (that of the format).
FIGURES = {"swing_up": "swing_up", "disturbance": "disturbance"}
#: The disturbance: an impulse on phi_dot at this time of a run of this length [s].
DISTURBANCE_TIME = 0.5
DISTURBANCE_RUN = 5.0
#: Titles of the figures.
TITLES = {"swing_up": "Energy swing-up, then LQR near the top",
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
        k_e = settings.get("energy_gain")
        k_e = C.default_energy_gain(model, limit, top) if k_e is None else float(k_e)
        sw = C.swing_up(ctrl, settings["start"], t_end, energy_gain=k_e,
                        switch_angle=math.radians(settings["switch_angle"]), limit=limit,
                        solver=solver, output_dt=output_dt)
        runs["swing_up"] = sw
        t_up = sw.time_to_upright(top)
        swing: dict[str, Any] = {
            "success": t_up is not None and sw.switch_time is not None,
            "time_to_upright": t_up,
            "switch_time": sw.switch_time,
            "start": [float(v) for v in settings["start"]],
            "energy_gain": k_e,
            "switch_angle_deg": float(settings["switch_angle"]),
            "max_torque": sw.max_torque,
            "within_limit": limit is None or sw.max_command <= limit,
            "energy_balance_error": sw.energy_balance_error,
            "final_state": [float(v) for v in sw.y[-1]],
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
        "torque_limit": limit,
        "input": "voltage" if forces.motor is not None else "torque",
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
                  "eigenvalues": "1/s", "torque": "N m", "time": "s", "energy": "J"},
        "runs": runs,
    }


def output_paths(out_dir: str | os.PathLike[str], json_path: str | None, *,
                 force: bool = False, fmt: str = "png") -> dict[str, Path]:
    """The output files (figures in ``out_dir``, the JSON report); ConfigError if one
    cannot be written (checked before the study, so that it fails fast)."""
    from spatial_pendulum.io.output import check_output_dir, check_output_path

    out = Path(out_dir)
    files = {key: out / f"{stem}.{fmt}" for key, stem in FIGURES.items()}
    check_output_dir(out, files=files.values(), force=force)
    if json_path:
        files["json"] = check_output_path(json_path, force=force, name="--json")
    return files


def write_study(cfg: Any, files: dict[str, Path], fmt: str = "png") -> dict[str, Any]:
    """Run :func:`design` on ``cfg`` and write its figures and JSON report to
    ``files`` (:func:`output_paths`) in one transaction; return the report (the
    swing-up's figure is left out for the hanging equilibrium)."""
    from spatial_pendulum.io.output import Transaction, metadata, png_metadata, write_json
    from spatial_pendulum.viz.common import caption_text, run_caption, save_figure
    from spatial_pendulum.viz.control import control_columns, control_figure

    report = design(cfg)
    runs = report.pop("runs")
    if "swing_up" not in runs:
        files.pop("swing_up", None)
    report["metadata"] = metadata(cfg.inputs(), {"command": "control"})
    inputs = {k: v for k, v in cfg.inputs().items() if k != "initial"}  # not the runs' starts
    caption = caption_text(run_caption(inputs))
    motor = cfg.forces.motor if cfg.forces is not None else None
    # the figures show the torque: with a motor, its stall torque at the voltage limit
    limit = motor.torque_limit if motor is not None else report["torque_limit"]
    top = report["equilibrium"]["phi"]
    with Transaction() as tx:
        for key, r in runs.items():
            fig = control_figure(control_columns(r), limit=limit, switch_time=r.switch_time,
                                 top=top, title=TITLES[key], caption=caption)
            save_figure(fig, tx.path(files[key]), fmt, png_metadata(report["metadata"]))
        if "json" in files:
            write_json(tx.path(files["json"]), report)
    return report
