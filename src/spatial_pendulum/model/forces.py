"""Forces on the joints besides gravity: friction and applied torques, as the
``inputs`` of the pendulum's :class:`~spatial_pendulum.integrate.System`.

Lagrange's equations of the forced pendulum are ``M(phi) q'' = f(q, q') + Q`` with
the generalised forces of the joints (derived in
:func:`spatial_pendulum.symbolic.derive.joint_forces`, generated as
``_equations.joint_forces``)::

    Q_k = u_k - b_k qd_k - Fc_k tanh(qd_k / vs_k)        (joint k = 1: theta, 2: phi)

``u_k`` is the applied torque (a constant, a time table, a feedback law of (t, y));
``b_k`` viscous, ``Fc_k`` Coulomb friction, smoothed over the velocity ``vs_k``
(sign(v) -> tanh(v / vs): within 0.5 % of Fc beyond 3 vs, a steep viscous law of
slope Fc / vs below). The inputs function adds ``M^-1 Q`` to the accelerations,
called by the kernels right after the free right-hand side (kernel contract,
rule 1); the free equations are untouched, and a model on which nothing acts has
no inputs function at all (:meth:`Forces.acts`), so that it is the free pendulum
to the bit.

The state of the forced system has two more components, which the inputs function
writes (the free right-hand side knows nothing of them): the work of the applied
torques ``W = int u . qd dt`` and the energy dissipated by friction
``D = int dissipation dt``, so that the energy balance ``E(t) - E(0) = W - D``
holds to the integrator's tolerance (:attr:`Trajectory.energy_balance_error`).

A DC motor on joint 1 (:class:`~spatial_pendulum.model.motor.Motor`, ``Forces.motor``)
turns joint 1's torque law into the law of its voltage: the law's output, saturated
at the motor's voltage limit, drives the torque ``k_t (V - k_e theta_dot) / R``, and
the balance's work is then the electrical energy in, its dissipation the resistive
loss besides friction (:mod:`spatial_pendulum.model.motor`).

The parameter vector of the forced system is the model's (``_equations.PARAMETERS``)
followed by the forces block: the six friction parameters
(``_equations.FORCE_PARAMETERS``, at ``FIDX_*``), the indices of the two torque
records and of the motor's record (-1: no motor), then the records
(:func:`Forces.block`). Only the inputs function (and the
events of :mod:`spatial_pendulum.analysis.control`) read it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numba as nb
import numpy as np

from spatial_pendulum.errors import ParameterError
from spatial_pendulum.integrate.signatures import EVENT_SIGNATURE, RHS_SIGNATURE, Addressed
from spatial_pendulum.integrate.system import compiled
from spatial_pendulum.model import _equations as _eq
from spatial_pendulum.model.motor import M_KE, M_KT, M_R, M_VLIM, Motor
from spatial_pendulum.model.params import PendulumParams, show

F0 = _eq.FORCES_OFFSET
#: Index in p of the index of joint k's torque record (k = 0: theta, 1: phi).
RECORD_SLOTS = (F0 + len(_eq.FORCE_PARAMETERS), F0 + len(_eq.FORCE_PARAMETERS) + 1)
#: Index in p of the index of the motor's record (-1: no motor on joint 1).
MOTOR_SLOT = RECORD_SLOTS[1] + 1
#: Offsets within a torque record: kind, saturation limit (< 0: none), mode
#: (0; unused by the package's kinds), then the kind's data.
R_KIND, R_LIMIT, R_MODE, R_DATA = 0, 1, 2, 3
#: Kinds of torque and their codes in a record.
KINDS = {"none": 0, "constant": 1, "table": 2, "state_feedback": 3, "energy": 4,
         "swing_up": 5, "function": 6}
#: The named feedback laws (kind "feedback" of a configuration file).
FEEDBACK_LAWS = ("state_feedback", "energy")
#: Default smoothing velocity of Coulomb friction [rad/s].
DEFAULT_SMOOTHING = 1e-2
#: Extra state components of the forced system: work of the torques, dissipation.
BALANCE = ("work", "dissipation")
#: Offsets of the data of the laws (after R_DATA): energy (swing-up) gain, switch
#: angle, the gain K (4) and the reference state (4).
D_ENERGY_GAIN, D_SWITCH, D_GAIN, D_REFERENCE = 0, 1, 2, 6
#: Offsets of the swing-up's own gains (after R_DATA, following the reference):
#: the arm's inertia J_a [kg m^2], the pump's torque bound [N m], the centring's
#: rate w_a [1/s] and damping ratio zeta (:meth:`Torque.swing_up`).
D_ARM_INERTIA, D_PUMP_LIMIT, D_CENTRE_RATE, D_CENTRE_DAMPING = 10, 11, 12, 13
#: The swing-up hands over from the pump to the state feedback across this fraction
#: of its switch angle (a smoothstep, from the switch angle in).
BLEND = 0.25


def _real(name: str, value: Any, *, minimum: float | None = None, strict: bool = False,
          unit: str = "") -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise ParameterError(f"{name} must be a real number, got {show(value)} "
                             f"({type(value).__name__})")
    v = float(value)
    if not math.isfinite(v):
        raise ParameterError(f"{name} must be finite, got {v!r}")
    if minimum is not None and (v <= minimum if strict else v < minimum):
        rel = ">" if strict else ">="
        raise ParameterError(f"{name} must be {rel} {minimum:g}{' ' + unit if unit else ''}, "
                             f"got {v!r}")
    return v


def _vector(name: str, value: Any, n: int = 4) -> tuple[float, ...]:
    try:
        items = list(value)
    except TypeError:
        raise ParameterError(f"{name} must be {n} numbers, got {show(value)}") from None
    if len(items) != n:
        raise ParameterError(f"{name} must be {n} numbers, got {show(items)}")
    return tuple(_real(f"{name}[{i}]", v) for i, v in enumerate(items))


@dataclass(frozen=True)
class Friction:
    """Friction of the two joints.

    Parameters
    ----------
    b1, b2 : float
        Viscous coefficients of joint 1 (theta) and joint 2 (phi), >= 0 [N m s/rad].
    coulomb1, coulomb2 : float
        Coulomb friction levels, >= 0 [N m].
    smoothing1, smoothing2 : float
        Velocities vs > 0 over which sign(v) is smoothed to tanh(v / vs) [rad/s].
    """

    b1: float = 0.0
    b2: float = 0.0
    coulomb1: float = 0.0
    coulomb2: float = 0.0
    smoothing1: float = DEFAULT_SMOOTHING
    smoothing2: float = DEFAULT_SMOOTHING

    def __post_init__(self) -> None:
        for name in ("b1", "b2"):
            object.__setattr__(self, name, _real(f"joints.{name}", getattr(self, name),
                                                 minimum=0.0, unit="N m s/rad"))
        for name in ("coulomb1", "coulomb2"):
            object.__setattr__(self, name, _real(f"joints.{name}", getattr(self, name),
                                                 minimum=0.0, unit="N m"))
        for name in ("smoothing1", "smoothing2"):
            object.__setattr__(self, name, _real(f"joints.{name}", getattr(self, name),
                                                 minimum=0.0, strict=True, unit="rad/s"))

    @property
    def acts(self) -> bool:
        return any(v != 0.0 for v in (self.b1, self.b2, self.coulomb1, self.coulomb2))

    def acts_on(self, joint: int) -> bool:
        """Whether friction acts on joint 0 (theta) or 1 (phi)."""
        if joint == 0:
            return self.b1 != 0.0 or self.coulomb1 != 0.0
        return self.b2 != 0.0 or self.coulomb2 != 0.0

    def vector(self) -> tuple[float, ...]:
        """The friction parameters in the order of ``_equations.FORCE_PARAMETERS``."""
        return (self.b1, self.b2, self.coulomb1, self.coulomb2, self.smoothing1,
                self.smoothing2)


@dataclass(frozen=True)
class Torque:
    """The applied torque on one joint; build it with the class methods.

    ``kind``: "none", "constant" (``value`` [N m]), "table" (``times`` [s],
    ``values`` [N m]: linear between the rows, the end values held beyond them),
    "state_feedback" (u = -K (y - reference), angle errors wrapped to (-pi, pi]),
    "energy" (the energy-pumping law of the swing-up, see :meth:`energy`),
    "swing_up" (the energy pump with arm centring outside the cone of the
    top, state feedback inside it, see :meth:`swing_up`), "function" (a
    numba-compiled ``law(t, y, p) -> float`` of
    :data:`~spatial_pendulum.integrate.EVENT_SIGNATURE`). ``limit``: the
    saturation |u| <= limit [N m] (None: none), applied to every kind.
    """

    kind: str = "none"
    value: float = 0.0
    times: tuple[float, ...] = ()
    values: tuple[float, ...] = ()
    gain: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0)
    reference: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0)
    energy_gain: float = 0.0
    switch_angle: float = 0.0
    pump: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0)
    limit: float | None = None
    function: Any = field(default=None, compare=False)

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ParameterError(f"torque kind must be one of {', '.join(KINDS)}, got "
                                 f"{show(self.kind)}")
        if self.limit is not None:
            object.__setattr__(self, "limit", _real("torque limit", self.limit, minimum=0.0,
                                                    strict=True, unit="N m"))
        object.__setattr__(self, "value", _real("torque value", self.value))
        object.__setattr__(self, "gain", _vector("torque gain", self.gain))
        object.__setattr__(self, "reference", _vector("torque reference", self.reference))
        object.__setattr__(self, "energy_gain", _real("torque energy_gain", self.energy_gain,
                                                      minimum=0.0))
        object.__setattr__(self, "switch_angle", _real("torque switch_angle",
                                                       self.switch_angle, minimum=0.0))
        pump = _vector("torque pump", self.pump)
        if self.kind == "swing_up" and not (pump[0] > 0 and all(v >= 0 for v in pump[1:])):
            names = ("arm inertia", "pump limit", "centring rate", "damping")
            k = next(i for i, v in enumerate(pump) if not (v > 0 if i == 0 else v >= 0))
            raise ParameterError(f"a swing-up's pump [arm inertia, pump limit, centring "
                                 f"rate, damping] needs the arm inertia > 0 kg m^2 and the "
                                 f"others >= 0: its {names[k]} is {pump[k]!r}, got "
                                 f"{list(pump)}")
        object.__setattr__(self, "pump", pump)
        if self.kind == "table":
            t = tuple(_real(f"torque table t[{i}]", v) for i, v in enumerate(self.times))
            u = tuple(_real(f"torque table u[{i}]", v) for i, v in enumerate(self.values))
            if len(t) < 2 or len(t) != len(u):
                raise ParameterError(f"a torque table needs at least 2 rows of (t, u) of "
                                     f"equal length, got {len(t)} times and {len(u)} values")
            bad = [i for i in range(1, len(t)) if not t[i] > t[i - 1]]
            if bad:
                raise ParameterError(f"the times of a torque table must increase strictly, "
                                     f"got t[{bad[0]}] = {t[bad[0]]!r} after "
                                     f"{t[bad[0] - 1]!r} s")
            object.__setattr__(self, "times", t)
            object.__setattr__(self, "values", u)
        if self.kind == "function":
            object.__setattr__(self, "function",
                               compiled("torque law", self.function, EVENT_SIGNATURE))

    # ------------------------------------------------------------------ builders
    @classmethod
    def constant(cls, value: float, limit: float | None = None) -> Torque:
        return cls("constant", value=value, limit=limit)

    @classmethod
    def table(cls, times: Sequence[float], values: Sequence[float],
              limit: float | None = None) -> Torque:
        return cls("table", times=tuple(times), values=tuple(values), limit=limit)

    @classmethod
    def state_feedback(cls, gain: Sequence[float], reference: Sequence[float],
                       limit: float | None = None) -> Torque:
        """u = -gain . (y - reference), theta and phi errors wrapped to (-pi, pi]
        (the LQR law of :mod:`spatial_pendulum.analysis.control`)."""
        return cls("state_feedback", gain=tuple(gain), reference=tuple(reference),
                   limit=limit)

    @classmethod
    def energy(cls, energy_gain: float, top: float = math.pi,
               limit: float | None = None) -> Torque:
        """The energy-pumping law of the swing-up (after Astrom and Furuta, 2000):

        ``u = k_E (E_top - E_2) (-M12(phi) phi_dot)``,

        with the pendulum's energy ``E_2 = M22 phi_dot^2 / 2 + V(theta, phi)`` and
        ``E_top = V(theta, top)``, its value at rest upright. Since ``dE_2/dt =
        -M12 phi_dot theta_ddot`` (plus a centrifugal term) and theta_ddot follows u,
        it drives E_2 to E_top. ``energy_gain`` k_E in s/(kg m^2) (N m per J per
        kg m^2/s); saturated at ``limit``. At rest hanging it is 0: start the
        pendulum slightly off it."""
        return cls("energy", energy_gain=energy_gain,
                   reference=(0.0, top, 0.0, 0.0), limit=limit)

    @classmethod
    def swing_up(cls, energy_gain: float, gain: Sequence[float], reference: Sequence[float],
                 switch_angle: float, limit: float | None = None, *,
                 arm_inertia: float, pump_limit: float, centre_rate: float,
                 centre_damping: float) -> Torque:
        """The swing-up of the arm's motor, a pure law of the state (no switch to set):

        * inside the cone ``abs(phi - reference[1]) < (1 - BLEND) switch_angle`` the
          state feedback ``-gain . (y - reference)`` (phi's error wrapped, theta's
          not: the arm is brought back to ``reference[0]``, not to the nearest turn);
        * between that and ``switch_angle`` a smoothstep from the pump to the
          feedback (the law is continuous: no sliding on the cone's edge);
        * outside it, the energy pump with arm centring as a demand on the arm's
          acceleration, ``v = clip(k_E (E_top - E_2) (-M12 phi_dot), pump_limit) / J_a
          - w_a^2 (theta - theta_ref) - 2 zeta w_a theta_dot``, which the torque meets
          exactly (collocated partial feedback linearisation): ``u = (det M / M22)
          (v - theta_ddot_0)``, theta_ddot_0 the arm's acceleration without torque
          (gravity, the pendulum's reaction, friction).

        With a motor on joint 1 (``Forces.motor``) the law gives the motor's voltage:
        ``gain`` is then in volts (the LQR of the voltage plant), the pump's torque
        demand is turned into the voltage that drives it, ``V = R u / k_t + k_e
        theta_dot``, and ``limit`` (and the motor's voltage limit) saturates the
        voltage. Every command is saturated at ``limit``. Its record (after kind, limit, mode):
        ``energy_gain`` k_E [s/(kg m^2)], ``switch_angle`` [rad], ``gain`` (4),
        ``reference`` (4), then ``arm_inertia`` J_a [kg m^2] (the scale of the pump's
        torque: det M(0) / M22), ``pump_limit`` [N m] (the pump's bound, J_a times
        the arm's acceleration), ``centre_rate`` w_a [1/s] and ``centre_damping``
        zeta (offsets ``D_*``). :func:`spatial_pendulum.analysis.control.swing_up_gains`
        chooses them from a rig's numbers (``docs/control.md``)."""
        return cls("swing_up", energy_gain=energy_gain, gain=tuple(gain),
                   reference=tuple(reference), switch_angle=switch_angle, limit=limit,
                   pump=(arm_inertia, pump_limit, centre_rate, centre_damping))

    @classmethod
    def law(cls, function: Any, limit: float | None = None) -> Torque:
        """A compiled feedback law ``function(t, y, p) -> float`` (numba, EVENT_SIGNATURE;
        ``y`` the forced system's state, ``p`` its parameter vector)."""
        return cls("function", function=function, limit=limit)

    @property
    def acts(self) -> bool:
        if self.kind == "none":
            return False
        if self.kind == "constant":
            return self.value != 0.0
        if self.kind == "table":
            return any(v != 0.0 for v in self.values)
        return True

    def record(self) -> list[float]:
        """The torque's record in the forces block (kind, limit, mode, data)."""
        head = [float(KINDS[self.kind]), -1.0 if self.limit is None else self.limit, 0.0]
        if self.kind == "constant":
            return [*head, self.value]
        if self.kind == "table":
            return [*head, float(len(self.times)), *self.times, *self.values]
        if self.kind in ("state_feedback", "energy"):
            return [*head, self.energy_gain, self.switch_angle, *self.gain, *self.reference]
        if self.kind == "swing_up":
            return [*head, self.energy_gain, self.switch_angle, *self.gain, *self.reference,
                    *self.pump]
        return head


@dataclass(frozen=True)
class Forces:
    """Friction on both joints and the applied torques on joint 1 (theta, the arm's
    motor: the underactuated Furuta pendulum) and, optionally, joint 2 (phi).

    ``motor``: a DC motor on joint 1 (None: ``torque1`` is a torque). With one,
    ``torque1``'s law gives the motor's voltage [V], saturated at its
    ``voltage_limit`` (module docstring)."""

    friction: Friction = field(default_factory=Friction)
    torque1: Torque = field(default_factory=Torque)
    torque2: Torque = field(default_factory=Torque)
    motor: Motor | None = None

    def __post_init__(self) -> None:
        for name, cls in (("friction", Friction), ("torque1", Torque), ("torque2", Torque)):
            if not isinstance(getattr(self, name), cls):
                raise ParameterError(f"{name} must be a {cls.__name__}, got "
                                     f"{type(getattr(self, name)).__name__}")
        if self.motor is not None and not isinstance(self.motor, Motor):
            raise ParameterError(f"motor must be a Motor or None, got "
                                 f"{type(self.motor).__name__}")

    @property
    def acts(self) -> bool:
        """Whether any force acts: otherwise the model is the free pendulum (no
        inputs function at all). A motor always acts (its back EMF)."""
        return (self.friction.acts or self.torque1.acts or self.torque2.acts
                or self.motor is not None)

    def acts_on(self, joint: int) -> bool:
        """Whether a force acts on joint 0 (theta) or 1 (phi)."""
        return (self.friction.acts_on(joint) or (self.torque1, self.torque2)[joint].acts
                or (joint == 0 and self.motor is not None))

    @property
    def command_limit(self) -> float | None:
        """The saturation of joint 1's command: the motor's voltage limit [V] (or
        ``torque1``'s limit where that is lower: both clip the voltage), or
        ``torque1``'s limit [N m] without a motor (None: none)."""
        lim = self.torque1.limit
        if self.motor is None:
            return lim
        return self.motor.voltage_limit if lim is None else min(lim, self.motor.voltage_limit)

    @property
    def torque_limit(self) -> float | None:
        """The largest torque joint 1's command gives at rest [N m]: with a motor its
        stall torque at :attr:`command_limit`, k_t V_max / R (at the arm's rate w
        the back EMF lowers it to k_t (V_max - k_e abs(w)) / R); without one
        ``torque1``'s limit (None: none)."""
        lim = self.command_limit
        return lim if self.motor is None or lim is None else self.motor.gain * lim

    @property
    def command(self) -> tuple[str, str, str]:
        """What joint 1's command is: its name, its unit and the key of its limit
        (a voltage with a motor, a torque without)."""
        if self.motor is None:
            return ("torque", "N m", "[torque] limit")
        return ("voltage", "V", "[motor] voltage_limit")

    def keeps_limit(self, max_command: float) -> bool:
        """Whether a run whose joint-1 command reached ``max_command`` (V with a
        motor, N m without: :attr:`ControlledRun.max_command`) kept
        :attr:`command_limit` (always, without one)."""
        lim = self.command_limit
        return lim is None or max_command <= lim

    @property
    def functions(self) -> tuple[Any, Any]:
        return (self.torque1.function if self.torque1.kind == "function" else None,
                self.torque2.function if self.torque2.kind == "function" else None)

    def block(self) -> list[float]:
        """The forces block that follows the model's parameter vector."""
        r1 = self.torque1.record()
        r2 = self.torque2.record()
        start = MOTOR_SLOT + 1
        rm = self.motor.record() if self.motor is not None else []
        m = float(start + len(r1) + len(r2)) if rm else -1.0
        return [*self.friction.vector(), float(start), float(start + len(r1)), m, *r1, *r2,
                *rm]

    def vector(self, params: PendulumParams) -> np.ndarray:
        """The forced system's parameter vector: the model's, then :meth:`block`."""
        return np.array([*params.vector, *self.block()], dtype=np.float64)


# --------------------------------------------------------------------------- compiled
_mass = nb.njit(cache=True, error_model="numpy")(_eq.mass_matrix)
_potential = nb.njit(cache=True, error_model="numpy")(_eq.potential)
_joint_forces = nb.njit(cache=True, error_model="numpy")(_eq.joint_forces)
_dissipation = nb.njit(cache=True, error_model="numpy")(_eq.dissipation)
_free_rhs = nb.njit(cache=True, error_model="numpy")(_eq.rhs)


@nb.njit(cache=True)
def wrap(a):
    """a in (-pi, pi]."""
    two_pi = 2.0 * math.pi
    r = a + math.pi - two_pi * math.floor((a + math.pi) / two_pi)  # in [0, 2 pi)
    if r == 0.0:
        r = two_pi
    return r - math.pi


_wrap = wrap  # the laws below call it by its short name


@nb.njit(cache=True, error_model="numpy")
def _feedback(y, p, d):
    e0 = _wrap(y[0] - p[d + D_REFERENCE])
    e1 = _wrap(y[1] - p[d + D_REFERENCE + 1])
    e2 = y[2] - p[d + D_REFERENCE + 2]
    e3 = y[3] - p[d + D_REFERENCE + 3]
    k = d + D_GAIN
    return -(p[k] * e0 + p[k + 1] * e1 + p[k + 2] * e2 + p[k + 3] * e3)


@nb.njit(cache=True, error_model="numpy")
def _energy_law(y, p, d):
    _, b, c = _mass(y[1], p)
    q = np.empty(4)
    q[0] = y[0]
    q[1] = y[1]
    q[2] = 0.0
    q[3] = 0.0
    v = _potential(q, p)
    q[1] = p[d + D_REFERENCE + 1]
    v_top = _potential(q, p)
    e2 = 0.5 * c * y[3] * y[3] + v
    return p[d + D_ENERGY_GAIN] * (v_top - e2) * (-b * y[3])


@nb.njit(cache=True, error_model="numpy")
def _swing_up(t, y, p, d):
    """The swing-up law of a record's data at ``d`` (:meth:`Torque.swing_up`): the
    state feedback within (1 - BLEND) of the switch angle, the pump and the
    centring outside the switch angle, a smoothstep between (continuous: no sliding
    on the cone's edge, where the two laws may push opposite ways).

    With a motor (p[MOTOR_SLOT] >= 0) the law gives its voltage: the feedback's
    gain is then in volts (the LQR of the voltage plant) and the pump's torque
    demand u becomes the voltage that drives it, V = R u / k_t + k_e theta_dot (the
    back EMF compensated: below the voltage limit the motor's torque is u exactly).
    The blend is taken in volts; the map from torque to volts is affine, so that it
    is the same blend of the two torque demands."""
    ref = d + D_REFERENCE
    e1 = _wrap(y[1] - p[ref + 1])
    switch = p[d + D_SWITCH]
    w = (switch - abs(e1)) / (BLEND * switch)
    u_lqr = 0.0
    if w > 0.0:
        k = d + D_GAIN
        u_lqr = -(p[k] * (y[0] - p[ref]) + p[k + 1] * e1 + p[k + 2] * (y[2] - p[ref + 2])
                  + p[k + 3] * (y[3] - p[ref + 3]))
        if w >= 1.0:
            return u_lqr
    a, b, c = _mass(y[1], p)
    pump = _energy_law(y, p, d)
    bound = p[d + D_PUMP_LIMIT]
    if pump > bound:
        pump = bound
    elif pump < -bound:
        pump = -bound
    rate = p[d + D_CENTRE_RATE]
    v = (pump / p[d + D_ARM_INERTIA] - rate * rate * (y[0] - p[ref])
         - 2.0 * p[d + D_CENTRE_DAMPING] * rate * y[2])
    out = np.empty(4)
    _free_rhs(t, y, p, out)
    q0, q1 = _joint_forces(y, p, 0.0, 0.0)
    det = a * c - b * b
    u_pump = det / c * (v - out[2] - (c * q0 - b * q1) / det)
    m = int(p[MOTOR_SLOT])
    if m >= 0:  # the torque demand as the motor's voltage, its back EMF compensated
        u_pump = p[m + M_R] * u_pump / p[m + M_KT] + p[m + M_KE] * y[2]
    if w <= 0.0:
        return u_pump
    s = w * w * (3.0 - 2.0 * w)
    return s * u_lqr + (1.0 - s) * u_pump


@nb.njit(cache=True, error_model="numpy")
def _table(t, p, d):
    n = int(p[d])
    t0 = d + 1
    u0 = d + 1 + n
    if t <= p[t0]:
        return p[u0]
    if t >= p[t0 + n - 1]:
        return p[u0 + n - 1]
    lo = 0
    hi = n - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if p[t0 + mid] <= t:
            lo = mid
        else:
            hi = mid
    w = (t - p[t0 + lo]) / (p[t0 + hi] - p[t0 + lo])
    return p[u0 + lo] + w * (p[u0 + hi] - p[u0 + lo])


@nb.njit(cache=True, error_model="numpy")
def saturate(u, limit):
    """u clipped to [-limit, limit] (limit < 0: no limit)."""
    if limit >= 0.0:
        if u > limit:
            return limit
        if u < -limit:
            return -limit
    return u


@nb.njit(cache=True, error_model="numpy")
def builtin_torque(t, y, p, joint):
    """The torque of joint ``joint``'s record (saturated); 0 for kind "function"
    (whose law the composed inputs call instead)."""
    r = int(p[RECORD_SLOTS[0] + joint])
    kind = int(p[r + R_KIND])
    d = r + R_DATA
    if kind == 1:
        u = p[d]
    elif kind == 2:
        u = _table(t, p, d)
    elif kind == 3:
        u = _feedback(y, p, d)
    elif kind == 4:
        u = _energy_law(y, p, d)
    elif kind == 5:
        u = _swing_up(t, y, p, d)
    else:
        return 0.0
    return saturate(u, p[r + R_LIMIT])


@nb.njit(cache=True, error_model="numpy")
def apply_forces(t, y, p, out, u1, u2):
    """Adds M^-1 Q(u1, u2) to the accelerations out[2:4]; with the balance
    components (y.size >= 6) writes their rates: the torques' power, dissipation.
    With a motor (p[MOTOR_SLOT] >= 0) u1 is its voltage, saturated at its limit:
    the torque on joint 1 is k_t (V - k_e theta_dot) / R, the work's rate c V i and
    the resistive loss c R i^2 joins the dissipation (c = k_t / k_e,
    :mod:`spatial_pendulum.model.motor`)."""
    m = int(p[MOTOR_SLOT])
    loss = 0.0
    if m >= 0:
        v = saturate(u1, p[m + M_VLIM])
        i = (v - p[m + M_KE] * y[2]) / p[m + M_R]
        u1 = p[m + M_KT] * i
        ratio = p[m + M_KT] / p[m + M_KE]
        power1 = ratio * v * i
        loss = ratio * p[m + M_R] * i * i
    else:
        power1 = u1 * y[2]
    q0, q1 = _joint_forces(y, p, u1, u2)
    a, b, c = _mass(y[1], p)
    det = a * c - b * b
    out[2] += (c * q0 - b * q1) / det
    out[3] += (a * q1 - b * q0) / det
    if y.size >= 6:
        out[4] = power1 + u2 * y[3]
        out[5] = _dissipation(y, p) + loss


@nb.njit(RHS_SIGNATURE, cache=True, error_model="numpy")
def inputs(t, y, p, out):
    """The inputs function of the forced pendulum (torques of the records)."""
    apply_forces(t, y, p, out, builtin_torque(t, y, p, 0), builtin_torque(t, y, p, 1))


@nb.njit(cache=True, error_model="numpy")
def builtin_torques(T, Y, p, out):
    """The applied torques (u1, u2) at every row of (T, Y) into ``out`` (n, 2)."""
    for i in range(T.size):
        out[i, 0] = builtin_torque(T[i], Y[i], p, 0)
        out[i, 1] = builtin_torque(T[i], Y[i], p, 1)


_COMPOSED: dict[tuple[int, int], tuple[Any, Any]] = {}
_KEEP: list[Any] = []


def _law_of(fn: Any, joint: int) -> Any:
    if fn is None:
        def builtin(t, y, p):  # pragma: no cover - compiled
            return builtin_torque(t, y, p, joint)

        return nb.njit(EVENT_SIGNATURE, error_model="numpy")(builtin)
    law = fn.fn if isinstance(fn, Addressed) else fn
    slot = RECORD_SLOTS[joint]

    def custom(t, y, p):  # pragma: no cover - compiled
        r = int(p[slot])
        return saturate(law(t, y, p), p[r + R_LIMIT])

    return nb.njit(EVENT_SIGNATURE, error_model="numpy")(custom)


def compiled_inputs(forces: Forces) -> tuple[Any, Any]:
    """(inputs, torques): the inputs function of ``forces`` and the function
    ``torques(T, Y, p, out)`` that evaluates the applied torques at samples. With
    compiled laws of the user's, both are composed once per pair of laws."""
    f1, f2 = forces.functions
    if f1 is None and f2 is None:
        return inputs, builtin_torques
    key = (id(f1), id(f2))
    pair = _COMPOSED.get(key)
    if pair is None:
        l1, l2 = _law_of(f1, 0), _law_of(f2, 1)

        def composed(t, y, p, out):  # pragma: no cover - compiled
            apply_forces(t, y, p, out, l1(t, y, p), l2(t, y, p))

        def rows(T, Y, p, out):  # pragma: no cover - compiled
            for i in range(T.size):
                out[i, 0] = l1(T[i], Y[i], p)
                out[i, 1] = l2(T[i], Y[i], p)

        pair = (nb.njit(RHS_SIGNATURE, error_model="numpy")(composed),
                nb.njit(error_model="numpy")(rows))
        _COMPOSED[key] = pair
        _KEEP.append((f1, f2))
    return pair


def evaluate_commands(forces: Forces, t: np.ndarray, Y: np.ndarray,
                      p: np.ndarray) -> np.ndarray:
    """The commands of the torque laws (u1, u2) at the samples ``t`` (n,), ``Y``
    (n, >= 4) of a system with parameter vector ``p`` (the forced system's),
    saturated: torques [N m], or with a motor joint 1's voltage [V]."""
    _, torques = compiled_inputs(forces)
    T = np.array(t, dtype=np.float64, order="C")  # writable copies: numba types
    Yc = np.array(Y, dtype=np.float64, order="C")  # read-only arrays apart
    out = np.empty((T.size, 2))
    torques(T, Yc, np.array(p, dtype=np.float64), out)
    if forces.motor is not None:
        out[:, 0] = forces.motor.voltage(out[:, 0])
    return out


def evaluate_torques(forces: Forces, t: np.ndarray, Y: np.ndarray,
                     p: np.ndarray) -> np.ndarray:
    """The applied torques (u1, u2) [N m] at the samples ``t`` (n,), ``Y`` (n, >= 4)
    of a system with parameter vector ``p`` (the forced system's): with a motor,
    its torque k_t (V - k_e theta_dot) / R on joint 1."""
    out = evaluate_commands(forces, t, Y, p)
    if forces.motor is not None:
        out[:, 0] = forces.motor.torque(out[:, 0], np.asarray(Y)[:, 2])
    return out


@nb.njit(EVENT_SIGNATURE, cache=True, error_model="numpy")
def near_top(t, y, p):
    """Event of the swing-up of joint 1's record: switch_angle - |phi - phi_top|
    (phi_top = the record's reference phi), zero where the pendulum enters the
    cone of the state feedback (direction +1; recorded, the law needs no switch)."""
    r = int(p[RECORD_SLOTS[0]])
    d = r + R_DATA
    return p[d + D_SWITCH] - abs(_wrap(y[1] - p[d + D_REFERENCE + 1]))
