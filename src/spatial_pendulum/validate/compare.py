"""The package against MuJoCo: static checks at sampled states, then both engines
integrated from the same state and compared on the same output grid.

Static checks (no integration) at random states: MuJoCo's centres of mass
(``xipos``), second joint (``xpos``) and rod direction against the package's
kinematics (eq. 11), MuJoCo's mass matrix (``mj_fullM``) against M(phi), its
accelerations (``qacc`` of ``mj_forward``) against M^-1 f, and its energy against
the package's. Dynamic check: MuJoCo's RK4 with a fixed step against the package's
RK4 with the same step (or DOP853), sampled at the same times: max and RMS
differences of theta, phi, theta_dot, phi_dot and each engine's energy drift
(each engine's own energy on its own states).

Both RK4 integrators apply the classical tableau to the same ODE (a hinge's qpos
advances linearly with qvel), so with equal accelerations the trajectories differ
only by rounding, amplified by the flow's sensitivity over the run.

With forces on the joints (:func:`compare` ``forces=``), MuJoCo's model has joint
damping and motor actuators (:func:`~spatial_pendulum.validate.mjcf.build_mjcf`);
the static check sets ``ctrl`` to the package's torque at each state and compares
the accelerations of the forced equations, and the run sets ``ctrl`` before each
step. The energy is then not conserved: each engine's energy is compared with the
other's on the grid (``energy_difference``) and the package's energy balance
E - E(0) - (work - dissipation) is its integration error.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from spatial_pendulum.errors import RunFailed, SolverError
from spatial_pendulum.io.cases import paper_config
from spatial_pendulum.model import _equations as _eq
from spatial_pendulum.model.compiled import Model
from spatial_pendulum.model.params import PendulumParams
from spatial_pendulum.simulation.trajectory import STATE_NAMES, Trajectory
from spatial_pendulum.validate._mujoco import import_mujoco
from spatial_pendulum.validate.mjcf import MjcfModel, PaperArmature, build_mjcf


def seed_cases() -> dict[str, PendulumParams]:
    """The pendulum of the paper's case (:func:`spatial_pendulum.io.cases.paper_config`,
    which also gives its initial state and solver settings) under both inertia
    models: thin rods ("full") and eq. 7 ("paper")."""
    return {m: paper_config(m).params for m in ("full", "paper")}


# ----------------------------------------------------------------- static checks
@dataclass(frozen=True)
class StaticCheck:
    """Largest differences, MuJoCo minus package, over sampled states.

    Attributes
    ----------
    states : int
        Number of random states (angles uniform in [-pi, pi), rates normal with
        standard deviation 3 rad/s).
    com1, com2, joint2 : float
        max |xipos - r_G1|, |xipos - r_G2|, |xpos - r_O2| [m].
    rod2 : float
        max |x axis of MuJoCo's body 2 - unit vector along rod 2| [-].
    mass_matrix : float
        max |mj_fullM - M(phi)| over the entries [kg m^2].
    acceleration : float
        max |qacc - (theta'', phi'')| [rad/s^2].
    energy : float
        max |E_MuJoCo - E_package| [J].
    mass_matrix_equivalent, acceleration_equivalent : float or None
        The same two differences against the package's equations evaluated with
        the MJCF's exact moments (:attr:`MjcfModel.equivalent_vector`: floors and
        armature folded in), which isolates the equations from the floors; None
        where no parameter vector represents the MJCF.
    """

    states: int
    com1: float
    com2: float
    joint2: float
    rod2: float
    mass_matrix: float
    acceleration: float
    energy: float
    mass_matrix_equivalent: float | None = None
    acceleration_equivalent: float | None = None

    def summary(self) -> dict[str, Any]:
        return {
            "states": self.states,
            "com1_m": self.com1,
            "com2_m": self.com2,
            "joint2_m": self.joint2,
            "rod2": self.rod2,
            "mass_matrix_kg_m2": self.mass_matrix,
            "acceleration_rad_s2": self.acceleration,
            "energy_J": self.energy,
            "mass_matrix_equivalent_kg_m2": self.mass_matrix_equivalent,
            "acceleration_equivalent_rad_s2": self.acceleration_equivalent,
        }


def random_states(n: int, seed: int = 0) -> np.ndarray:
    """``n`` states: angles uniform in [-pi, pi), rates normal with sigma 3 rad/s."""
    rng = np.random.default_rng(seed)
    y = np.empty((n, 4))
    y[:, :2] = rng.uniform(-math.pi, math.pi, (n, 2))
    y[:, 2:] = rng.normal(0.0, 3.0, (n, 2))
    return y


def static_check(mjcf: MjcfModel, states: np.ndarray) -> StaticCheck:
    """Compare MuJoCo's kinematics, mass matrix, accelerations and energy with the
    package's at the given states (rows theta, phi, theta_dot, phi_dot)."""
    mujoco = import_mujoco()
    m = mjcf.compile()
    d = mujoco.MjData(m)
    model = Model(mjcf.params)
    forced = _forced_system(mjcf)
    vec = mjcf.equivalent_vector
    acc = np.empty(4)
    arm, pend = m.body("arm").id, m.body("pendulum").id
    err = dict.fromkeys(("com1", "com2", "joint2", "rod2", "M", "qacc", "E"), 0.0)
    M = np.zeros((2, 2))
    for y in np.asarray(states, dtype=float):
        d.qpos[:] = y[:2]
        d.qvel[:] = y[2:]
        if forced is not None:
            d.ctrl[:] = _ctrl(mjcf, forced, 0.0, y)
        mujoco.mj_forward(m, d)
        kin = model.kinematics(y)  # rows O2, G1, G2, unit x2
        mujoco.mj_fullM(m, d, M)
        upd = {
            "com1": np.max(np.abs(d.xipos[arm] - kin[1])),
            "com2": np.max(np.abs(d.xipos[pend] - kin[2])),
            "joint2": np.max(np.abs(d.xpos[pend] - kin[0])),
            "rod2": np.max(np.abs(d.xmat[pend].reshape(3, 3)[:, 0] - kin[3])),
            "M": np.max(np.abs(M - model.mass_matrix(y[1]))),
            "qacc": np.max(np.abs(d.qacc - (model.acceleration(y) if forced is None
                                            else forced(0.0, y))[2:])),
            "E": abs(float(d.energy[0] + d.energy[1]) - model.energy(y)),
        }
        if vec is not None:
            a, b, c = _eq.mass_matrix(float(y[1]), vec)
            if forced is None:
                _eq.rhs(0.0, y, vec, acc)
            else:
                acc = forced.with_p([*vec, *forced.p[len(vec):]])(0.0, y)
            upd["M_eq"] = np.max(np.abs(M - np.array([[a, b], [b, c]])))
            upd["qacc_eq"] = np.max(np.abs(d.qacc - acc[2:]))
        for k, v in upd.items():
            err[k] = max(err.get(k, 0.0), float(v))
    return StaticCheck(len(states), err["com1"], err["com2"], err["joint2"], err["rod2"],
                       err["M"], err["qacc"], err["E"], err.get("M_eq"), err.get("qacc_eq"))


def _forced_system(mjcf: MjcfModel) -> Any:
    """The package's forced system (4-component state) of the MJCF's forces, or None."""
    if mjcf.forces is None:
        return None
    return Model(mjcf.params, mjcf.forces).forced_system(balance=False)


def _ctrl(mjcf: MjcfModel, system: Any, t: float, y: np.ndarray) -> np.ndarray:
    """MuJoCo's ctrl: the package's (saturated) torques of the actuated joints."""
    from spatial_pendulum.model.forces import evaluate_torques

    assert mjcf.forces is not None
    u = evaluate_torques(mjcf.forces, np.array([t]), np.asarray(y, dtype=float)[None, :4],
                         system.p)[0]
    return np.array([u[k] for k in mjcf.actuators])


# --------------------------------------------------------------------- dynamics
@dataclass(frozen=True)
class MujocoRun:
    """MuJoCo's trajectory on an output grid.

    Attributes
    ----------
    t : ndarray (n,)
        Sample times [s] (step index times the time step).
    y : ndarray (n, 4)
        (theta, phi, theta_dot, phi_dot) = (qpos, qvel).
    energy : ndarray (n,)
        MuJoCo's own energy (``mjENBL_ENERGY``: potential + kinetic) [J].
    steps : int
        RK4 steps taken.
    version : str
        ``mujoco.__version__``.
    """

    t: np.ndarray
    y: np.ndarray
    energy: np.ndarray
    steps: int
    version: str

    @property
    def energy_drift(self) -> float:
        return float(np.max(np.abs(self.energy - self.energy[0])))


def _grid_steps(t_out: np.ndarray, dt: float) -> np.ndarray:
    steps = np.rint(t_out / dt).astype(np.int64)
    bad = np.abs(steps * dt - t_out) > 1e-9 * dt
    if np.any(bad):
        t_bad = float(t_out[np.argmax(bad)])
        raise SolverError(
            f"output time {t_bad!r} s is not a multiple of the MuJoCo time step {dt!r} s; "
            "choose output_dt and t_end as multiples of dt"
        )
    if steps[0] < 0 or np.any(np.diff(steps) <= 0):
        raise SolverError("output times must increase strictly from t >= 0")
    return steps


def simulate_mujoco(mjcf: MjcfModel, y0: Sequence[float], t_out: np.ndarray) -> MujocoRun:
    """Integrate the MJCF model with MuJoCo's RK4 from ``y0`` at t = 0, sampling the
    state and MuJoCo's energy at ``t_out`` (multiples of ``mjcf.timestep``).

    Raises
    ------
    RunFailed
        If MuJoCo's state becomes non-finite or MuJoCo raises a warning
        (auto-reset is disabled in the model, so nothing is hidden).
    """
    mujoco = import_mujoco()
    m = mjcf.compile()
    d = mujoco.MjData(m)
    t_out = np.asarray(t_out, dtype=float)
    steps = _grid_steps(t_out, mjcf.timestep)
    d.qpos[:] = np.asarray(y0[:2], dtype=float)
    d.qvel[:] = np.asarray(y0[2:], dtype=float)
    y = np.empty((t_out.size, 4))
    E = np.empty(t_out.size)
    done = 0
    forced = _forced_system(mjcf) if mjcf.actuators else None
    # ctrl of a torque that does not change (none, constant): set once; otherwise
    # before every step, from the state there (held over the step)
    torques = (mjcf.forces.torque1, mjcf.forces.torque2) if mjcf.forces is not None else ()
    steady = forced is None or all(torques[k].kind in ("none", "constant")
                                   for k in mjcf.actuators)
    if forced is not None:
        d.ctrl[:] = _ctrl(mjcf, forced, 0.0, np.asarray(y0, dtype=float))
    # MuJoCo's warnings go to the error message, not to stdout and MUJOCO_LOG.TXT
    messages: list[str] = []
    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(messages.append)
    try:
        for k, n in enumerate(steps):
            if n > done and steady:
                mujoco.mj_step(m, d, nstep=int(n - done))
                done = int(n)
            while done < n:  # a torque that changes: ctrl from the state, step by step
                state = np.concatenate([d.qpos, d.qvel])
                d.ctrl[:] = _ctrl(mjcf, forced, done * mjcf.timestep, state)
                mujoco.mj_step(m, d)
                done += 1
            mujoco.mj_forward(m, d)  # refresh d.energy for this state (state unchanged)
            y[k, :2] = d.qpos
            y[k, 2:] = d.qvel
            E[k] = d.energy[0] + d.energy[1]
            if not np.all(np.isfinite(y[k])) or messages:
                text = "; ".join(dict.fromkeys(mm.strip() for mm in messages)) or "none"
                raise RunFailed(f"MuJoCo failed by t = {done * mjcf.timestep:.6g} s "
                                f"(state {y[k].tolist()}; MuJoCo's warnings: {text})")
    finally:
        mujoco.set_mju_user_warning(previous)
    return MujocoRun(t=steps * mjcf.timestep, y=y, energy=E, steps=done,
                     version=mujoco.__version__)


def rk4_equations(vector: Sequence[float], y0: Sequence[float], t_out: np.ndarray,
                  dt: float, forces: Any = None) -> np.ndarray:
    """The package's RK4 on its generated equations with any parameter vector
    (e.g. :attr:`MjcfModel.equivalent_vector`, which :class:`PendulumParams` may
    refuse), sampled at ``t_out`` (multiples of ``dt``), through
    :func:`spatial_pendulum.integrate.solve`; with ``forces``, their inputs and
    block after the vector.

    Returns
    -------
    ndarray (n, 4)
    """
    from spatial_pendulum.integrate import RK4, System, solve
    from spatial_pendulum.model.compiled import jac, rhs

    t_out = np.ascontiguousarray(t_out, dtype=float)
    steps = _grid_steps(t_out, dt)
    t_end = float(steps[-1]) * float(dt)
    if forces is None:
        system = System(rhs, len(STATE_NAMES), vector, jac=jac,
                        name="MJCF-equivalent equations")
    else:
        from spatial_pendulum.model.forces import compiled_inputs

        system = System(rhs, len(STATE_NAMES), [*vector, *forces.block()],
                        inputs=compiled_inputs(forces)[0],
                        name="MJCF-equivalent equations with forces")
    # RK4(dt) over steps[-1] * dt takes exactly steps[-1] steps of dt
    sol = solve(system, RK4(dt=t_end / int(steps[-1])), y0, t_end, saveat=t_out)
    if not sol.success or sol.t.size != t_out.size:
        raise RunFailed(f"RK4 on the MJCF-equivalent equations failed: {sol.message}")
    return np.array(sol.y)


@dataclass(frozen=True)
class Comparison:
    """One case run by both engines.

    Attributes
    ----------
    name : str
    mjcf : MjcfModel
    package : Trajectory
    mujoco : MujocoRun
    static : StaticCheck
    settings : dict
        t_end, dt (MuJoCo's step, and the package's under RK4), output_dt, method.
    equivalent : ndarray (n, 4) or None
        The package's RK4 (step dt) on its equations with the MJCF's exact moments
        (floors, armature folded in): isolates the equations from the floors.
    """

    name: str
    mjcf: MjcfModel
    package: Trajectory
    mujoco: MujocoRun
    static: StaticCheck
    settings: dict[str, Any] = field(default_factory=dict)
    equivalent: np.ndarray | None = None

    @property
    def t(self) -> np.ndarray:
        return self.package.t

    @property
    def diff(self) -> np.ndarray:
        """Package minus MuJoCo, shape (n, 4) [rad, rad, rad/s, rad/s]."""
        return self.package.y - self.mujoco.y

    @property
    def max_abs_diff(self) -> dict[str, float]:
        d = np.max(np.abs(self.diff), axis=0)
        return {n: float(v) for n, v in zip(STATE_NAMES, d, strict=True)}

    @property
    def rms_diff(self) -> dict[str, float]:
        d = np.sqrt(np.mean(self.diff**2, axis=0))
        return {n: float(v) for n, v in zip(STATE_NAMES, d, strict=True)}

    @property
    def equivalent_max_abs_diff(self) -> dict[str, float] | None:
        """max |RK4 on the MJCF-equivalent equations - MuJoCo| per state variable."""
        if self.equivalent is None:
            return None
        d = np.max(np.abs(self.equivalent - self.mujoco.y), axis=0)
        return {n: float(v) for n, v in zip(STATE_NAMES, d, strict=True)}

    @property
    def energy_drift(self) -> dict[str, float]:
        """Each engine's max |E(t) - E(0)| on its own states with its own energy [J]
        (with forces, the largest change of the energy: physics, not an error)."""
        return {"package": self.package.energy_drift, "mujoco": self.mujoco.energy_drift}

    @property
    def energy_difference(self) -> float:
        """max |E_MuJoCo(t) - E_package(t)| on the grid [J], each on its own states."""
        return float(np.max(np.abs(self.mujoco.energy - self.package.energy)))

    def summary(self) -> dict[str, Any]:
        forced = ({"forced": True, "energy_difference": self.energy_difference,
                   "energy_balance_error": self.package.energy_balance_error}
                  if self.package.forced else {})
        return {
            "max_abs_diff": self.max_abs_diff,
            "rms_diff": self.rms_diff,
            "energy_drift": self.energy_drift,
            **forced,
            "equivalent_max_abs_diff": self.equivalent_max_abs_diff,
            "energy_initial": {"package": float(self.package.energy[0]),
                               "mujoco": float(self.mujoco.energy[0])},
            "static": self.static.summary(),
            "mjcf": self.mjcf.summary(),
            "package": self.package.summary(),
            "mujoco": {"version": self.mujoco.version, "steps": self.mujoco.steps,
                       "integrator": "RK4", "timestep": self.mjcf.timestep},
            "settings": dict(self.settings),
        }


def compare(
    params: PendulumParams,
    y0: Sequence[float],
    *,
    name: str | None = None,
    t_end: float = 10.0,
    dt: float = 1e-4,
    output_dt: float = 0.01,
    method: str = "rk4",
    rtol: float = 1e-13,
    atol: float = 1e-13,
    static_states: int = 100,
    seed: int = 0,
    paper_armature: PaperArmature = "auto",
    forces: Any = None,
) -> Comparison:
    """Run ``params`` from ``y0`` in both engines and compare them (with ``forces``:
    joint damping and motor torques in both).

    Parameters
    ----------
    params : PendulumParams
    y0 : sequence of 4 floats
        (theta, phi, theta_dot, phi_dot) at t = 0 [rad, rad/s].
    t_end, dt, output_dt : float
        Duration, MuJoCo's RK4 step (the package's too under ``method="rk4"``) and
        the output interval [s]; output times must be multiples of ``dt``.
    method : str
        The package's integrator, any name of :data:`spatial_pendulum.integrate.SOLVERS`;
        ``dt`` applies to a fixed-step method (``Solver.fixed_step``), ``rtol`` and
        ``atol`` to an adaptive one. With ``forces`` a symplectic method is refused
        (:func:`~spatial_pendulum.simulation.simulate.simulate`'s one line).
    static_states, seed : int
        Random states of the static check.
    paper_armature : {"auto", "joint", "tendon"}
        See :func:`~spatial_pendulum.validate.mjcf.build_mjcf`.

    Returns
    -------
    Comparison

    Raises
    ------
    RunFailed
        If either engine fails to reach ``t_end``.
    """
    from spatial_pendulum.integrate import SOLVERS
    from spatial_pendulum.simulation.simulate import output_grid, simulate, solver_for

    fixed = method in SOLVERS and SOLVERS[method].fixed_step
    options: dict[str, Any] = {"dt": dt} if fixed else {"rtol": rtol, "atol": atol}
    solver_for(method, t_end, **options)  # the registry's checks, before any work
    if forces is not None and not forces.acts and all(
            t.limit is None for t in (forces.torque1, forces.torque2)):
        forces = None  # nothing acts: the free pendulum, its MJCF as it was
    mjcf = build_mjcf(params, timestep=dt, paper_armature=paper_armature, forces=forces)
    static = static_check(mjcf, random_states(static_states, seed))
    kw: dict[str, Any] = {"method": method, "output_dt": output_dt, **options}
    grid = output_grid(t_end, output_dt)
    _grid_steps(grid, dt)  # refuse a grid MuJoCo cannot sample before running
    package = simulate(Model(params, forces), y0, t_end, **kw)
    if not package.success:
        raise RunFailed(f"the package's run failed: {package.message}")
    mj = simulate_mujoco(mjcf, y0, grid)
    vec = mjcf.equivalent_vector
    equivalent = None if vec is None else rk4_equations(
        vec, y0, grid, dt, forces if forces is not None and forces.acts else None)
    settings = {"t_end": float(t_end), "dt": float(dt), "output_dt": float(output_dt),
                "method": method, "y0": [float(v) for v in y0]}
    if not fixed:
        settings.update(rtol=rtol, atol=atol)
    return Comparison(name=name or params.inertia_model, mjcf=mjcf, package=package,
                      mujoco=mj, static=static, settings=settings, equivalent=equivalent)


def model_difference(a: Comparison, b: Comparison) -> dict[str, dict[str, float]]:
    """How far two models are apart: the package's run of ``a`` minus that of ``b``
    on their common grid (max and RMS of each state variable)."""
    if a.t.shape != b.t.shape or not np.array_equal(a.t, b.t):
        raise SolverError(f"cases {a.name!r} and {b.name!r} have different output grids")
    d = a.package.y - b.package.y
    return {
        "max_abs_diff": dict(zip(STATE_NAMES, map(float, np.max(np.abs(d), axis=0)),
                                 strict=True)),
        "rms_diff": dict(zip(STATE_NAMES, map(float, np.sqrt(np.mean(d**2, axis=0))),
                             strict=True)),
    }
