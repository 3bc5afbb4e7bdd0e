"""Control of the two-joint pendulum (the Furuta pendulum): linearisation with the
joint torques as inputs, controllability, an LQR stabiliser of the inverted
position and an energy-based swing-up that hands over to the LQR near the top.

The plant. About an equilibrium y* = (theta*, phi*, 0, 0) with no torque, the
forced equations ``M(phi) q'' = f(q, q') + Q(q', u)`` (``docs/theory.md``,
``docs/control.md``) linearise to ``dy' = A dy + B u`` with

    A = d(rhs)/dy + [[0, 0], [0, M^-1 dQ/dq']],      B = [[0], [M^-1 E]],

``d(rhs)/dy`` the generated Jacobian of the free equations, ``dQ/dq'`` the
friction's damping (generated: ``_equations.joint_forces_rates``: -b - Fc / vs on
each joint, the smoothed Coulomb law's slope at rest) and E the columns of the
actuated joints (joint 1, theta, alone by default: the underactuated Furuta
pendulum). With a DC motor on joint 1 (``Model.forces.motor``) its input is the
voltage: B's column of joint 1 is scaled by k_t / R and the back EMF adds the
damping -k_t k_e / R on theta_dot. At rest the velocity terms of f and the
derivative of M drop out:
both come from the symbolic model, and :func:`finite_difference_plant` checks them
against central differences of the compiled forced field.

The controllers use python-control (``control`` on PyPI): ``control.ss`` for the
state-space object, ``control.ctrb`` for the controllability matrix,
``control.lqr`` for the Riccati solution. The swing-up is
:meth:`~spatial_pendulum.model.forces.Torque.swing_up`, a pure law of the state: the
energy pump (after K. J. Astrom and K. Furuta, "Swinging up a pendulum by energy
control", Automatica 36, 2000) with a centring loop of the arm, both as a demand on
the arm's acceleration met exactly by the torque (collocated partial feedback
linearisation), outside the cone |phi - pi| < switch_angle, and the LQR about the
arm's reference inside it. Its gains come from the rig's numbers, its torque limit
and its arm travel (:func:`swing_up_gains`, derived in ``docs/control.md``); the
entries into the cone are recorded by an event
(:func:`~spatial_pendulum.model.forces.near_top`).
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from spatial_pendulum.analysis.linear import Equilibrium, equilibria
from spatial_pendulum.errors import ParameterError, RunFailed, SolverError
from spatial_pendulum.integrate import DOP853, Event, Integrator, Solver
from spatial_pendulum.integrate.budget import FLOAT, Cost, intervals
from spatial_pendulum.integrate.signatures import MAX_STEPS
from spatial_pendulum.io.config import DEFAULT_ARM_TRAVEL, LQR_WEIGHTS
from spatial_pendulum.model import _equations as _eq
from spatial_pendulum.model import forces as F
from spatial_pendulum.model.compiled import Model
from spatial_pendulum.model.params import PendulumParams

Which = Literal["inverted", "hanging"]
#: Within this of upright (|phi - pi|, rad) and slower than UPRIGHT_RATE (rad/s of
#: phi_dot) the pendulum counts as upright.
UPRIGHT_ANGLE = math.radians(2.0)
UPRIGHT_RATE = 0.5
#: Scale of the default gain of the swing-up (:func:`default_energy_gain`).
ENERGY_GAIN_FACTOR = 25.0
#: Relative step of the central differences of :func:`finite_difference_plant`.
FD_STEP = 1e-6


def controlled_model(system: Model | PendulumParams) -> Model:
    """The :class:`Model` of ``system`` (a Model as it is, PendulumParams without
    forces); anything else is a one-line :class:`ParameterError`."""
    if isinstance(system, Model):
        return system
    if isinstance(system, PendulumParams):
        return Model(system)
    raise ParameterError(f"system must be a Model or PendulumParams, got "
                         f"{type(system).__name__}")


def _wrap(a: float) -> float:
    r = math.remainder(a, 2 * math.pi)
    return math.pi if r == -math.pi else r


def equilibrium(system: Model | PendulumParams, which: Which = "inverted") -> Equilibrium:
    """The hanging equilibrium (least potential energy) or the inverted one (most),
    of :func:`~spatial_pendulum.analysis.linear.equilibria`."""
    if which not in ("inverted", "hanging"):
        raise ParameterError(f'which must be "inverted" or "hanging", got {which!r}')
    eqs = equilibria(controlled_model(system).params)
    return eqs[-1] if which == "inverted" else eqs[0]


@dataclass(frozen=True)
class Plant:
    """The linearised pendulum dy' = A dy + B u about an equilibrium.

    Attributes
    ----------
    equilibrium : Equilibrium
    A : ndarray (4, 4)
        [1/s, 1/s^2], with the friction's damping.
    B : ndarray (4, m)
        [1/(kg m^2)]: the response to the torques of the actuated joints.
    actuated : tuple of int
        The joints of the columns of B: 0 (theta), 1 (phi).
    model : Model
    """

    equilibrium: Equilibrium
    A: np.ndarray
    B: np.ndarray
    actuated: tuple[int, ...]
    model: Model

    def __post_init__(self) -> None:
        for name in ("A", "B"):
            getattr(self, name).flags.writeable = False

    def state_space(self) -> Any:
        """The plant as a ``control.StateSpace`` (outputs: the whole state)."""
        import control

        return control.ss(self.A, self.B, np.eye(4), np.zeros((4, self.B.shape[1])),
                          states=list(_eq.STATE),
                          inputs=[f"u{k + 1}" for k in self.actuated],
                          outputs=list(_eq.STATE))

    @property
    def eigenvalues(self) -> np.ndarray:
        """Of A (open loop), sorted by real part."""
        ev = np.linalg.eigvals(self.A)
        return ev[np.lexsort((ev.imag, ev.real))]

    def controllability(self) -> tuple[np.ndarray, int]:
        """(the controllability matrix [B, AB, A^2 B, A^3 B] of ``control.ctrb``, its
        rank); the plant is controllable where the rank is 4."""
        import control

        C = np.asarray(control.ctrb(self.A, self.B))
        s = np.linalg.svd(C, compute_uv=False)
        rank = int(np.sum(s > s[0] * 1e-10)) if s.size and s[0] > 0 else 0
        return C, rank

    @property
    def controllable(self) -> bool:
        return self.controllability()[1] == 4


def _friction_of(model: Model) -> F.Friction:
    return model.forces.friction if model.forces is not None else F.Friction()


def _motor_of(model: Model) -> Any:
    """The model's DC motor on joint 1 (None: the input of joint 1 is its torque)."""
    return model.forces.motor if model.forces is not None else None


def run_forces(model: Model, torque1: F.Torque, torque2: F.Torque | None = None) -> F.Forces:
    """The forces of a controlled run: the model's friction and motor with these
    torque laws (joint 1's the motor's voltage where it has one)."""
    return F.Forces(_friction_of(model), torque1, torque2 or F.Torque(),
                    motor=_motor_of(model))


def plant(system: Model | PendulumParams, eq: Equilibrium | Which = "inverted",
          actuated: Sequence[int] = (0,)) -> Plant:
    """Linearise about ``eq`` (an Equilibrium, or "inverted" / "hanging") with the
    torques of the ``actuated`` joints as inputs (default: joint 1, theta, alone),
    from the generated equations: the free Jacobian, the friction's damping of the
    model's forces and the mass matrix.

    A ``system``, ``eq`` or ``actuated`` of another kind is a one-line
    :class:`ParameterError` naming it, what was expected and what came; a state
    ``eq`` that is no equilibrium is a :class:`SolverError`, as in
    :func:`~spatial_pendulum.analysis.linear.linearize`."""
    model = controlled_model(system)
    if not (isinstance(eq, Equilibrium) or (isinstance(eq, str)
                                            and eq in ("inverted", "hanging"))):
        raise ParameterError(f'eq must be an Equilibrium, "inverted" or "hanging", got '
                             f"{_short(eq)}")
    e = equilibrium(model, eq) if isinstance(eq, str) else eq
    act = _actuated(actuated)
    y = e.y
    acc = model.acceleration(y)[2:]
    scale = max(model.params.g, 1.0) / min(model.params.body1.length,
                                           model.params.body2.length)
    if np.abs(acc).max() > 1e-9 * scale:
        raise SolverError(f"(theta, phi) = ({e.theta!r}, {e.phi!r}) rad is not an "
                          f"equilibrium: the accelerations at rest are {acc.tolist()!r} rad/s^2")
    A = np.array(model.jacobian(y))
    M = model.mass_matrix(e.phi)
    Minv = np.linalg.inv(M)
    p = np.array([*model.params.vector, *_friction_of(model).vector()])
    d0, d1 = _eq.joint_forces_rates(y, p)
    motor = _motor_of(model)
    if motor is not None:  # tau = (k_t / R) V - (k_t k_e / R) theta_dot
        d0 -= motor.damping
    A[2:, 2:] += Minv @ np.diag([d0, d1])
    B = np.zeros((4, len(act)))
    for j, k in enumerate(act):
        B[2:, j] = Minv[:, k] * (motor.gain if motor is not None and k == 0 else 1.0)
    return Plant(e, A, B, act, model)


def _actuated(actuated: Any) -> tuple[int, ...]:
    """The joints of :func:`plant`'s inputs: 0 (theta), 1 (phi) or both, each once, as
    integers (a bool, a float or a string is none: ``int(0.5)`` named joint 0)."""
    expected = "a sequence naming joints 0 (theta) and/or 1 (phi), each once"
    if isinstance(actuated, str | bytes) or not isinstance(actuated, Sequence | np.ndarray):
        raise ParameterError(f"actuated must be {expected}, got {_short(actuated)}")
    items = list(actuated.tolist() if isinstance(actuated, np.ndarray) else actuated)
    ok = bool(items) and all(
        isinstance(k, numbers.Integral) and not isinstance(k, bool | np.bool_)
        and int(k) in (0, 1) for k in items) and len({int(k) for k in items}) == len(items)
    if not ok:
        raise ParameterError(f"actuated must be {expected}, got {_short(actuated)}")
    return tuple(int(k) for k in items)


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def finite_difference_plant(pl: Plant, step: float = FD_STEP) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) of ``pl`` by central differences of the compiled forced field (the
    free rhs followed by the inputs function, 4-component state) about its
    equilibrium: a check of :func:`plant`, independent of the symbolic
    linearisation (errors O(step^2) plus rounding / step)."""
    model = pl.model

    def field(y: np.ndarray, u: np.ndarray) -> np.ndarray:
        torques = [F.Torque(), F.Torque()]
        for j, k in enumerate(pl.actuated):
            torques[k] = F.Torque("constant", value=float(u[j]))
        sys_ = Model(model.params, run_forces(model, *torques)).forced_system(balance=False)
        return sys_(0.0, y)

    y0 = pl.equilibrium.y
    u0 = np.zeros(len(pl.actuated))
    A = np.empty((4, 4))
    for j in range(4):
        h = step * max(1.0, abs(y0[j]))
        e = np.zeros(4)
        e[j] = h
        A[:, j] = (field(y0 + e, u0) - field(y0 - e, u0)) / (2 * h)
    B = np.empty((4, len(pl.actuated)))
    for j in range(len(pl.actuated)):
        e = np.zeros(len(pl.actuated))
        e[j] = step
        B[:, j] = (field(y0, u0 + e) - field(y0, u0 - e)) / (2 * step)
    return A, B


@dataclass(frozen=True)
class LQR:
    """An LQR state feedback u = -K (y - y*) of a :class:`Plant`.

    Attributes
    ----------
    plant : Plant
    K : ndarray (m, 4)
    S : ndarray (4, 4)
        The Riccati solution.
    Q, R : ndarray
        The weights.
    closed_loop_eigenvalues : ndarray (4,), complex
        Of A - B K, sorted by real part.
    """

    plant: Plant
    K: np.ndarray
    S: np.ndarray
    Q: np.ndarray
    R: np.ndarray
    closed_loop_eigenvalues: np.ndarray

    @property
    def stable(self) -> bool:
        return bool(np.all(self.closed_loop_eigenvalues.real < 0))

    def torque(self, limit: float | None = None, joint: int = 0) -> F.Torque:
        """The feedback as the torque of one actuated joint (its row of K), about the
        plant's equilibrium, saturated at ``limit``."""
        row = self.plant.actuated.index(joint)
        return F.Torque.state_feedback(tuple(self.K[row]), tuple(self.plant.equilibrium.y),
                                       limit)


def weights(q: Sequence[float] | np.ndarray, r: float | Sequence[float] | np.ndarray,
            m: int) -> tuple[np.ndarray, np.ndarray]:
    """The LQR's weight matrices (Q 4 x 4, R m x m) from ``q`` (4 numbers: the
    diagonal, or 4 x 4) and ``r`` (a number, m numbers or m x m), checked: the one
    reading of the weights of :func:`lqr` and of the digital loop's ``dlqr``."""
    Q = np.asarray(q, dtype=float)
    Q = np.diag(Q) if Q.ndim == 1 else Q
    R = np.asarray(r, dtype=float)
    R = np.eye(m) * float(R) if R.ndim == 0 else (np.diag(R) if R.ndim == 1 else R)
    if Q.shape != (4, 4) or R.shape != (m, m):
        raise ParameterError(f"q must be 4 weights (or 4 x 4) and r {m} (or {m} x {m}), got "
                             f"shapes {Q.shape} and {R.shape}")
    if not (np.all(np.isfinite(Q)) and np.all(np.isfinite(R))):
        raise ParameterError(f"q and r must be finite, got q = {Q.tolist()!r}, r = {R.tolist()!r}")
    return Q, R


def lqr(pl: Plant, q: Sequence[float] | np.ndarray, r: float | Sequence[float] | np.ndarray
        ) -> LQR:
    """The LQR of ``pl`` (``control.lqr``) with state weights ``q`` (4 numbers: the
    diagonal, or a 4 x 4 matrix) and torque weight ``r`` (a number, m numbers or an
    m x m matrix)."""
    import control

    m = pl.B.shape[1]
    Q, R = weights(q, r, m)
    _, rank = pl.controllability()
    if rank < 4:
        raise ParameterError(
            f"the plant linearised about (theta, phi) = ({pl.equilibrium.theta:.4g}, "
            f"{pl.equilibrium.phi:.4g}) rad is not controllable from the "
            f"torque on joint(s) {', '.join(str(k + 1) for k in pl.actuated)} "
            f"(controllability rank {rank} of 4): no LQR stabilises it; change the geometry "
            "(the pendulum's axis must let the arm's torque move the link)")
    try:
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore", RuntimeWarning)  # scipy's, on the way to failing
            K, S, _ = control.lqr(pl.A, pl.B, Q, R)
    except (np.linalg.LinAlgError, ValueError, ArithmeticError) as exc:
        raise ParameterError(
            f"q = {np.diag(Q).tolist() if np.all(Q == np.diag(np.diag(Q))) else Q.tolist()!r} "
            f"and r = {np.diag(R).tolist()!r} have no LQR solution (the Riccati equation: "
            f"{' '.join(str(exc).split())}): choose weights of moderate ratios (the preset's: "
            "q = [1, 10, 0.1, 0.1], r = 0.01)") from None
    if not (np.all(np.isfinite(K)) and np.all(np.isfinite(S))):
        raise ParameterError(f"q = {np.diag(Q).tolist()!r} and r = {np.diag(R).tolist()!r} "
                             "give a gain K that is not finite: choose weights of moderate "
                             "ratios (the preset's: q = [1, 10, 0.1, 0.1], r = 0.01)")
    K = np.atleast_2d(np.asarray(K, dtype=float))
    ev = np.linalg.eigvals(pl.A - pl.B @ K)
    ev = ev[np.lexsort((ev.imag, ev.real))]
    return LQR(pl, K, np.asarray(S, dtype=float), Q, R, ev)


# ------------------------------------------------------------------ simulations
@dataclass(frozen=True)
class ControlledRun:
    """A closed-loop run: samples of the state and the torques.

    Attributes
    ----------
    t : ndarray (n,)
    y : ndarray (n, 4)
    torque : ndarray (n, 2)
        Applied torques (joint 1, joint 2) [N m] (with a motor, its torque).
    work, dissipation : ndarray (n,)
        Work of the torques and energy dissipated since t = 0 [J].
    energy : ndarray (n,)
    switch_time : float or None
        When the swing-up first entered the LQR's cone (None: it did not; 0: it
        started in the cone).
    events : dict
        Other times of the run (a disturbance's).
    """

    t: np.ndarray
    y: np.ndarray
    torque: np.ndarray
    work: np.ndarray
    dissipation: np.ndarray
    energy: np.ndarray
    switch_time: float | None = None
    events: dict[str, float] = field(default_factory=dict)
    #: The commands (n, 2), saturated: the torques, or with a motor joint 1's voltage
    #: [V] (None: the torques).
    command: np.ndarray | None = None

    @property
    def energy_balance_error(self) -> float:
        """max |E - E(0) - (work - dissipation)| [J] (an integration error)."""
        b = (self.energy - self.energy[0]) - (self.work - self.dissipation)
        return float(np.max(np.abs(b)))

    def upright(self, top: float = math.pi) -> np.ndarray:
        """Whether each sample is upright (within UPRIGHT_ANGLE of ``top``, phi_dot
        below UPRIGHT_RATE)."""
        err = np.abs(np.remainder(self.y[:, 1] - top + math.pi, 2 * math.pi) - math.pi)
        return (err < UPRIGHT_ANGLE) & (np.abs(self.y[:, 3]) < UPRIGHT_RATE)

    def time_to_upright(self, top: float = math.pi) -> float | None:
        """The first sample time from which the pendulum stays upright to the end of
        the run (None if it is not upright at the end)."""
        up = self.upright(top)
        if not up.size or not up[-1]:
            return None
        down = np.flatnonzero(~up)
        k = 0 if down.size == 0 else int(down[-1]) + 1
        return float(self.t[k])

    @property
    def max_torque(self) -> float:
        return float(np.max(np.abs(self.torque))) if self.torque.size else 0.0

    @property
    def max_abs_theta(self) -> float:
        """The arm's largest excursion max abs(theta) [rad] (the travel it used
        about 0; about another reference: ``SwingUpOutcome.arm_travel_used``)."""
        return float(np.max(np.abs(self.y[:, 0]))) if self.y.size else 0.0

    @property
    def max_command(self) -> float:
        """max abs(command) of joint 1 [V with a motor, N m without]."""
        u = self.torque if self.command is None else self.command
        return float(np.max(np.abs(u[:, 0]))) if u.size else 0.0


def _energy(y: np.ndarray, p: np.ndarray) -> np.ndarray:
    from spatial_pendulum.model.compiled import evaluate_invariants

    return evaluate_invariants(np.ascontiguousarray(y[:, :4]),
                               np.array(p[:len(_eq.PARAMETERS)]))[0]


def _run_pieces(pieces: list[tuple[Any, Any, np.ndarray]], forces: F.Forces
                ) -> tuple[np.ndarray, ...]:
    """Concatenate the samples of consecutive Integrator runs [(solution, system)]."""
    ts: list[np.ndarray] = []
    ys: list[np.ndarray] = []
    us: list[np.ndarray] = []
    for sol, system, _ in pieces:
        t, y = np.asarray(sol.t), np.asarray(sol.y)
        if ts and t.size and t[0] <= ts[-1][-1]:
            t, y = t[1:], y[1:]
        ts.append(t)
        ys.append(y)
        us.append(F.evaluate_commands(forces, t, y, system.p))
    t = np.concatenate(ts)
    y = np.concatenate(ys)
    return t, y, np.concatenate(us)


#: Floats a sample of a controlled run holds while it is made: the time, the
#: integrated state (6), the commands (2, ``ControlledRun.command``), the torques
#: (2), the pendulum's state (4), work, dissipation and energy (3).
_PER_SAMPLE = 18
#: The step budget of an adaptive control run: at most this many steps a second of
#: simulated time (at least MIN_STEPS). The preset's swing-up takes under 100 a
#: second at rtol 1e-12; a bang-bang torque that chatters (an energy_gain or LQR
#: weights far too large) would take 2.5e5 a second for hours: it fails instead in
#: about a second of work (docs/control.md).
STEPS_PER_SECOND = 10_000
MIN_STEPS = 10_000


#: The sample interval of a controlled run where none is given [s] (the one default
#: of the functions below, the control study's and the command's).
OUTPUT_DT = 1e-3


def run_cost(t_span: float, output_dt: float, what: str = "control") -> Cost:
    """The memory of a controlled run of ``t_span`` seconds sampled every
    ``output_dt``: its samples x :data:`_PER_SAMPLE` floats (``spatial-pendulum
    control`` checks it before any work; every run checks its own)."""
    samples = intervals(t_span / output_dt) + 1
    return Cost(what, "[control] t_end or [solver] output_dt",
                f"{samples:.3g} samples ({t_span:.3g} s every {output_dt:.3g} s) x "
                f"{_PER_SAMPLE} values of {FLOAT} bytes", nbytes=samples * _PER_SAMPLE * FLOAT)


def sample_grid(t0: float, t_end: float, output_dt: float, what: str = "control") -> np.ndarray:
    """The sample times of a run from ``t0`` to ``t_end`` about every ``output_dt``,
    refused (their memory, :func:`run_cost`) before they are made."""
    run_cost(t_end - t0, output_dt, what).check()
    n = intervals((t_end - t0) / output_dt)
    assert isinstance(n, int)
    return t0 + (t_end - t0) * np.arange(n + 1) / n


def bounded_solver(solver: Solver, t_span: float) -> Solver:
    """``solver`` with its step budget ``max_steps`` cut to :data:`STEPS_PER_SECOND`
    a second of ``t_span`` (fixed-step methods: their steps are known and checked)."""
    if solver.fixed_step or not hasattr(solver, "max_steps"):
        return solver
    most = max(MIN_STEPS, math.ceil(STEPS_PER_SECOND * t_span))
    if solver.max_steps <= most:  # type: ignore[attr-defined]
        return solver
    return dataclasses.replace(solver, max_steps=most)  # type: ignore[call-arg]


def controlled_run(pieces, forces, switch_time=None, events=None) -> ControlledRun:
    """The :class:`ControlledRun` of the integrated ``pieces`` (solution, system,
    sample times) under ``forces``: the commands recorded as evaluated (saturated),
    the torque applied (the motor's from its voltage), work, dissipation, energy."""
    t, y, u = _run_pieces(pieces, forces)
    p = pieces[0][1].p
    torque = np.array(u)
    if forces.motor is not None:
        torque[:, 0] = forces.motor.torque(u[:, 0], y[:, 2])
    return ControlledRun(t=t, y=np.ascontiguousarray(y[:, :4]), torque=torque,
                         work=np.array(y[:, 4]), dissipation=np.array(y[:, 5]),
                         energy=_energy(y, np.asarray(p)), switch_time=switch_time,
                         events=dict(events or {}), command=u)


#: What a run that exhausts its step budget advises where its caller says nothing.
CHATTER_ADVICE = "lower [control] energy_gain or the LQR's weights q / r"


def check_run(sol: Any, what: str, run: Integrator, advice: str = CHATTER_ADVICE) -> None:
    """A failed run is :class:`RunFailed` (the command line's status 3), the step
    budget's with what exhausts it and ``advice``, what its caller may change."""
    if sol.success:
        return
    text = f"the {what} run failed: {sol.message.rstrip('.')}"
    if sol.status == MAX_STEPS:
        text += (f" ({run.solver.max_steps} steps, at most {STEPS_PER_SECOND} a second of "  # type: ignore[attr-defined]
                 f"the run): the torque chatters, a bang-bang law; {advice}")
    raise RunFailed(text)


#: The swing-up's design numbers (:func:`swing_up_gains`, ``docs/control.md``): the
#: pump's acceleration, a square wave at the pendulum's rate, would swing the arm
#: +-PUMP_TRAVEL_FRACTION of the travel at small amplitude (about 2.2 times that
#: near the top, where the swings slow down); its torque saturates from
#: ENERGY_SATURATION of the energy gap at the natural rate; the centring is a
#: second-order loop of the arm at CENTRE_RATIO of the natural rate, damping ratio
#: CENTRE_DAMPING.
PUMP_TRAVEL_FRACTION = 0.2
ENERGY_SATURATION = 0.05
CENTRE_RATIO = 1 / 1.5
CENTRE_DAMPING = 0.7


def default_q(arm_travel: float = DEFAULT_ARM_TRAVEL) -> tuple[float, float, float, float]:
    """The LQR's state weights where none are given: theta's 1 / arm_travel^2, so
    that an arm caught anywhere within its travel asks for at most the torque of
    a unit error under the other weights, and ``LQR_WEIGHTS`` (both defaults are
    defined once, in ``io.config``, which [control]'s defaults use too)."""
    return (1.0 / _travel(arm_travel) ** 2, *LQR_WEIGHTS)


def _travel(arm_travel: Any) -> float:
    if (isinstance(arm_travel, bool) or not isinstance(arm_travel, numbers.Real)
            or not math.isfinite(float(arm_travel)) or not float(arm_travel) > 0):
        raise ParameterError(f"arm_travel must be a finite number > 0 rad, got "
                             f"{_short(arm_travel)}")
    return float(arm_travel)


@dataclass(frozen=True)
class SwingUpGains:
    """The swing-up's gains chosen from a rig's numbers (:func:`swing_up_gains`).

    Attributes
    ----------
    energy_gain : float
        k_E [s/(kg m^2)] of the pump ``k_E (E_top - E_2) (-M12 phi_dot)`` [N m].
    pump_limit : float
        The pump's torque bound [N m] (before the arm's inertia turns it into an
        acceleration demand).
    arm_inertia : float
        J_a = det M(0) / M22 [kg m^2]: the arm's inertia against a torque with the
        pendulum free to swing (theta_ddot = u / J_a at phi = 0).
    centre_rate, centre_damping : float
        w_a [1/s] and zeta of the arm's centring loop.
    natural_rate : float
        w0 = sqrt(dE / (2 M22)) [1/s], the pendulum's small swings.
    energy_gap : float
        dE = V(top) - V(hanging) [J].
    arm_travel : float
        The travel the gains were chosen for [rad].
    torque_limit : float or None
        The torque limit the pump was bounded by [N m] (with a motor its stall
        torque, ``Forces.torque_limit``; None: none).
    """

    energy_gain: float
    pump_limit: float
    arm_inertia: float
    centre_rate: float
    centre_damping: float
    natural_rate: float
    energy_gap: float
    arm_travel: float
    torque_limit: float | None = None


def swing_up_gains(model: Model, limit: float | None, arm_travel: float = DEFAULT_ARM_TRAVEL,
                   top: float = math.pi, energy_gain: float | None = None) -> SwingUpGains:
    """The swing-up's gains from the rig's own numbers (derived in docs/control.md):

    * ``dE = V(top) - V(hanging)``, ``w0 = sqrt(dE / (2 M22))``, and the arm's
      inertia ``J_a = det M(0) / M22`` (``theta_ddot = u / J_a`` hanging);
    * the pump's acceleration bound ``a_E = (16 / pi^2) f travel w0^2`` with f =
      :data:`PUMP_TRAVEL_FRACTION`: a square wave of arm acceleration +-a at the
      rate w0 swings the arm +-a pi^2 / (16 w0^2); its torque ``J_a a_E``, at most
      ``limit``, is ``pump_limit``;
    * ``k_E = pump_limit / (ENERGY_SATURATION dE abs(M12(0)) w0)``: the pump
      saturates from that fraction of the gap at the natural rate (``energy_gain``
      overrides it);
    * the centring ``w_a = CENTRE_RATIO w0``, ``zeta = CENTRE_DAMPING``.

    ``limit`` is a torque [N m]: with a motor its stall torque k_t V_max / R
    (``Forces.torque_limit``, which :func:`swing_up` passes). The back EMF lowers
    the torque at the arm's rate w to k_t (V_max - k_e abs(w)) / R; the gains do not
    count it (docs/control.md, section 7).
    """
    from spatial_pendulum.model.compiled import potential

    travel = _travel(arm_travel)
    pv = model.p
    v_hang = float(potential(np.array([0.0, 0.0, 0.0, 0.0]), pv))
    v_top = float(potential(np.array([0.0, top, 0.0, 0.0]), pv))
    dE = v_top - v_hang
    a, b, c = _eq.mass_matrix(0.0, pv)
    if dE <= 0 or b == 0:
        raise ParameterError("the energy swing-up needs a pendulum that gravity pulls down "
                             "(g > 0) and an arm that moves it (M12 != 0)")
    w0 = math.sqrt(dE / (2 * c))
    arm = (a * c - b * b) / c
    pump = arm * 16.0 / math.pi ** 2 * PUMP_TRAVEL_FRACTION * travel * w0 ** 2
    if limit is not None:
        pump = min(pump, float(limit))
    k_e = pump / (ENERGY_SATURATION * dE * abs(b) * w0) if energy_gain is None else energy_gain
    return SwingUpGains(energy_gain=float(k_e), pump_limit=float(pump), arm_inertia=float(arm),
                        centre_rate=CENTRE_RATIO * w0, centre_damping=CENTRE_DAMPING,
                        natural_rate=w0, energy_gap=dE, arm_travel=travel,
                        torque_limit=None if limit is None else float(limit))


def default_energy_gain(model: Model, limit: float | None, top: float = math.pi,
                        arm_travel: float = DEFAULT_ARM_TRAVEL) -> float:
    """k_E of :func:`swing_up_gains` [s/(kg m^2)]."""
    return swing_up_gains(model, limit, arm_travel, top).energy_gain


def simulate_lqr(ctrl: LQR, y0: Sequence[float], t_end: float, *,
                 limit: float | None = None, disturbance: tuple[float, Sequence[float]] | None
                 = None, solver: Solver | None = None, output_dt: float = OUTPUT_DT
                 ) -> ControlledRun:
    """The closed loop of ``ctrl`` (joint 1's row of K, saturated at ``limit``) on
    the nonlinear pendulum with the plant model's friction, from ``y0``; with
    ``disturbance = (t_d, dy)`` the state jumps by ``dy`` (4 numbers) at t_d (an
    impulse: the run stops there, the state is replaced by ``Integrator.set_state``
    and the run goes on; the impulse's work, the jump of the energy, is added to the
    run's work)."""
    model = ctrl.plant.model
    torques = [F.Torque(), F.Torque()]
    for k in ctrl.plant.actuated:
        torques[k] = ctrl.torque(limit if k == 0 else None, k)
    forces = run_forces(model, *torques)
    system = Model(model.params, forces).forced_system()
    solver = bounded_solver(solver or DOP853(rtol=1e-10, atol=1e-10), t_end)
    grid = sample_grid(0.0, t_end, output_dt, "the LQR run")
    run = Integrator(system, solver, [*y0, 0.0, 0.0], t_end, saveat=grid)
    events: dict[str, float] = {}
    if disturbance is not None:
        t_d, dy = disturbance
        run.advance(t_d)
        y = run.y
        before = _energy(y[None, :], system.p)[0]
        y[:4] += np.asarray(dy, dtype=float)
        # the impulse does work: the jump of the energy goes to the work of the run,
        # so that the energy balance still closes
        y[4] += _energy(y[None, :], system.p)[0] - before
        run.set_state(y)
        events["disturbance"] = float(run.t)
    run.advance()
    sol = run.solution()
    check_run(sol, "LQR", run)
    return controlled_run([(sol, system, grid)], forces, events=events)


def swing_up(ctrl: LQR, y0: Sequence[float], t_end: float, *, energy_gain: float | None = None,
             switch_angle: float = math.radians(20.0), limit: float | None = None,
             arm_travel: float = DEFAULT_ARM_TRAVEL, arm_reference: float | None = None,
             gains: SwingUpGains | None = None, solver: Solver | None = None,
             output_dt: float = OUTPUT_DT) -> ControlledRun:
    """Swing the pendulum up from ``y0`` with the torque of joint 1 (saturated at
    ``limit``; with a motor on joint 1 its voltage, ``limit`` in V, the LQR ``ctrl``
    in volts and the pump's torque demand turned into the voltage that drives it):
    :meth:`~spatial_pendulum.model.forces.Torque.swing_up`, the energy
    pump with arm centring outside the cone ``abs(phi - pi) < switch_angle`` and the
    LQR ``ctrl`` inside it, about the arm's reference ``arm_reference`` (default: the
    equilibrium's theta, 0), a pure law of the state. Its gains are
    :func:`swing_up_gains` of the plant's model for ``arm_travel`` (``energy_gain``
    overrides k_E; ``gains`` all of them). The times where the pendulum enters the
    cone are recorded (an event of the integration layer, not a switch): the first
    is the run's ``switch_time``. The friction is the plant model's."""
    model = ctrl.plant.model
    if ctrl.plant.actuated != (0,):
        raise ParameterError("the swing-up drives joint 1 alone: design the LQR with "
                             "actuated=(0,)")
    eq = ctrl.plant.equilibrium
    # the gains' torque limit: with a motor its stall torque at the voltage limit
    torque_limit = run_forces(model, F.Torque(limit=limit)).torque_limit
    g = gains or swing_up_gains(model, torque_limit, arm_travel, eq.phi, energy_gain)
    theta_ref = eq.theta if arm_reference is None else _angle("arm_reference", arm_reference)
    torque = F.Torque.swing_up(g.energy_gain, tuple(ctrl.K[0]), (theta_ref, eq.phi, 0.0, 0.0),
                               switch_angle, limit, arm_inertia=g.arm_inertia,
                               pump_limit=g.pump_limit, centre_rate=g.centre_rate,
                               centre_damping=g.centre_damping)
    forces = run_forces(model, torque)
    system = Model(model.params, forces).forced_system()
    solver = bounded_solver(solver or DOP853(rtol=1e-10, atol=1e-10), t_end)
    grid = sample_grid(0.0, t_end, output_dt, "the swing-up")
    x0 = np.array([*y0, 0.0, 0.0], dtype=float)
    run = Integrator(system, solver, x0, t_end, saveat=grid,
                     events=[Event(F.near_top, direction=1, name="near the top")])
    run.advance()
    sol = run.solution()
    check_run(sol, "swing-up", run)
    entries = np.asarray(sol.events[0].t)
    switch: float | None
    if abs(_wrap(x0[1] - eq.phi)) < switch_angle:  # starts in the cone
        switch = 0.0
    else:
        switch = float(entries[0]) if entries.size else None
    return controlled_run([(sol, system, grid)], forces, switch,
                   {f"cone {i}": float(t) for i, t in enumerate(entries)})


def _angle(name: str, value: Any) -> float:
    if (isinstance(value, bool) or not isinstance(value, numbers.Real)
            or not math.isfinite(float(value))):
        raise ParameterError(f"{name} must be a finite angle in rad, got {_short(value)}")
    return float(value)


def pendulum_energy_fraction(run: ControlledRun, model: Model, top: float = math.pi
                             ) -> np.ndarray:
    """(E_2 - V(hanging)) / (V(top) - V(hanging)) at each sample of ``run``: the
    pendulum's energy ``E_2 = M22 phi_dot^2 / 2 + V`` as a fraction of the gap that
    the swing-up must close (1 at rest upright)."""
    from spatial_pendulum.model.compiled import potential

    pv = model.p
    v_hang = float(potential(np.array([0.0, 0.0, 0.0, 0.0]), pv))
    v_top = float(potential(np.array([0.0, top, 0.0, 0.0]), pv))
    _, _, c = _eq.mass_matrix(0.0, pv)  # M22 does not depend on phi
    still = np.array(run.y, dtype=float)
    still[:, 2:] = 0.0
    v = _energy(still, np.asarray(pv))  # at rest the energy is V
    e2 = 0.5 * c * run.y[:, 3] ** 2 + v
    return (e2 - v_hang) / (v_top - v_hang)


@dataclass(frozen=True)
class SwingUpOutcome:
    """What a swing-up run achieved against the rig's two limits.

    Attributes
    ----------
    success : bool
        Upright to the end of the run (:meth:`ControlledRun.time_to_upright`), the
        command within ``limit`` (the torque, or with a motor the voltage:
        ``Forces.keeps_limit``) and the arm within ``arm_travel`` of its reference.
    time_to_upright : float or None
    max_torque : float
        [N m] (with a motor, the motor's torque)
    max_abs_theta : float
        max abs(theta) [rad] (as :attr:`ControlledRun.max_abs_theta`).
    energy_fraction : float
        The pendulum's largest energy as a fraction of the gap
        (:func:`pendulum_energy_fraction`; 1 at rest upright).
    message : str
        One line: why it failed ("" on success).
    within_limit : bool
        The command kept ``limit``. A run of this package records its command
        after the saturation (``forces.saturate``, a motor's voltage limit), so
        this is true by construction where ``limit`` is the run's own; it guards
        a ``limit`` handed here that differs from the run's, and a user's law.
    max_command : float
        max abs(command) of joint 1 [V with a motor, N m without].
    within_travel : bool
        The arm kept ``arm_travel`` of ``arm_reference``:
        ``arm_travel_used <= arm_travel``.
    arm_travel_used : float
        max abs(theta - arm_reference) [rad]: the travel used.
    """

    success: bool
    time_to_upright: float | None
    max_torque: float
    max_abs_theta: float
    energy_fraction: float
    message: str
    within_limit: bool = True
    max_command: float = 0.0
    within_travel: bool = True
    arm_travel_used: float = 0.0


def swing_up_outcome(run: ControlledRun, model: Model, *, limit: float | None,
                     arm_travel: float, arm_reference: float = 0.0, top: float = math.pi
                     ) -> SwingUpOutcome:
    """Judge a swing-up ``run`` (:func:`swing_up`) against the command ``limit`` (a
    torque [N m], or with the model's motor a voltage [V]: the forces decide,
    ``Forces.keeps_limit``) and the ``arm_travel`` about ``arm_reference``; the
    message of a failure names the energy reached (a fraction of the gap), the
    travel used and the command."""
    t_up = run.time_to_upright(top)
    used = float(np.max(np.abs(run.y[:, 0] - arm_reference))) if run.y.size else 0.0
    energy = float(np.max(pendulum_energy_fraction(run, model, top)))
    forces = run_forces(model, F.Torque(limit=limit))
    u = run.max_command
    limit_ok = forces.keeps_limit(u)
    travel_ok = used <= arm_travel
    ok = t_up is not None and limit_ok and travel_ok
    message = ""
    if not ok:
        name, unit, key = forces.command
        lim = forces.command_limit
        t_end = float(run.t[-1]) if run.t.size else 0.0
        what = (f"the pendulum was not upright for good by t_end = {t_end:.4g} s"
                if t_up is None else f"the pendulum was upright from t = {t_up:.4g} s")
        of = f" of its {lim:.4g} {unit} limit" if lim is not None else " (no limit)"
        message = (f"the swing-up failed: {what}; its energy reached {energy:.3f} of the gap, "
                   f"the arm used {used:.4g} rad of its {arm_travel:.4g} rad travel"
                   f"{'' if travel_ok else ' (beyond it)'}, the {name} {u:.4g} {unit}{of}: "
                   f"raise the {key}, [control] arm_travel or t_end")
    return SwingUpOutcome(ok, t_up, run.max_torque, run.max_abs_theta, energy, message,
                          limit_ok, u, travel_ok, used)
