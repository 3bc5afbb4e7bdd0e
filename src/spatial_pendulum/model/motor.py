"""A DC motor driving joint 1 (theta): the control input becomes its voltage.

The armature circuit of a permanent-magnet DC motor is ``L di/dt = V - R i - k_e w``
(``w = theta_dot``, the back EMF ``k_e w``) and its torque ``tau = k_t i``. Without
inductance (L = 0, the electrical time constant L / R far below the mechanics') the
current follows the voltage at once, ``i = (V - k_e w) / R``, and

    tau = k_t (V - k_e w) / R = (k_t / R) V - (k_t k_e / R) w,

a gain ``k_t / R`` on the voltage and a viscous damping ``k_t k_e / R`` on the arm
(``docs/control.md``, section 4). The voltage is saturated at ``voltage_limit``
(the amplifier's range) before it reaches the motor.

The energy balance (``docs/control.md``, section 2). With the motor the forced
system's ``work`` is the electrical energy fed to the motor and its ``dissipation``
adds the resistive loss of the armature::

    dW/dt = c V i,   dD/dt (motor) = c R i^2,   c = k_t / k_e,

so that ``dW/dt - dD/dt = c i (V - R i) = c i k_e w = k_t i w = tau w``, the shaft's
mechanical power, and ``E - E0 = W - D`` holds as without a motor. For a motor whose
constants agree (``k_t = k_e``, the same number in SI units, as every real motor's
do) c = 1: W is exactly the electrical energy in, D the Joule heat R i^2; constants
that differ are a motor model that does not conserve power, and c makes the balance
close on the mechanical side.

A nonzero inductance (the current a state of its own) is not supported yet: it is
refused with one line.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from spatial_pendulum.errors import ParameterError
from spatial_pendulum.model.params import show

#: The keys of a motor, in the order of its record in the forces block (after the
#: record's first entry, the resistance).
KEYS = ("resistance", "torque_constant", "back_emf_constant", "voltage_limit", "inductance")
#: Units of the keys.
UNITS = {"resistance": "ohm", "torque_constant": "N m/A", "back_emf_constant": "V s/rad",
         "voltage_limit": "V", "inductance": "H"}
#: Offsets within the motor's record: R, k_t, k_e, voltage limit.
M_R, M_KT, M_KE, M_VLIM = 0, 1, 2, 3
RECORD_SIZE = 4


def _positive(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise ParameterError(f"motor {name} must be a real number > 0 {UNITS[name]}, got "
                             f"{show(value)} ({type(value).__name__})")
    v = float(value)
    if not (math.isfinite(v) and v > 0):
        raise ParameterError(f"motor {name} must be a finite number > 0 {UNITS[name]}, "
                             f"got {v!r}")
    return v


@dataclass(frozen=True)
class Motor:
    """A DC motor on joint 1 without inductance (module docstring).

    Parameters
    ----------
    resistance : float
        Armature resistance R > 0 [ohm].
    torque_constant : float
        k_t > 0 [N m/A].
    back_emf_constant : float
        k_e > 0 [V s/rad].
    voltage_limit : float
        The saturation of the voltage, abs(V) <= voltage_limit, > 0 [V].
    inductance : float
        Armature inductance [H]; only 0 is supported yet.
    """

    resistance: float
    torque_constant: float
    back_emf_constant: float
    voltage_limit: float
    inductance: float = 0.0

    def __post_init__(self) -> None:
        for name in KEYS[:4]:
            object.__setattr__(self, name, _positive(name, getattr(self, name)))
        ind = self.inductance
        if isinstance(ind, bool) or not isinstance(ind, int | float | np.floating | np.integer):
            raise ParameterError(f"motor inductance must be a real number (H), got "
                                 f"{show(ind)} ({type(ind).__name__})")
        if float(ind) != 0.0:
            raise ParameterError(f"motor inductance must be 0 H: a current state (L di/dt = "
                                 f"V - R i - k_e w) is not supported yet, got {float(ind)!r}")
        object.__setattr__(self, "inductance", 0.0)

    @property
    def gain(self) -> float:
        """k_t / R: the torque per volt at rest [N m/V] (B's scale in the plant)."""
        return self.torque_constant / self.resistance

    @property
    def damping(self) -> float:
        """k_t k_e / R: the back EMF's viscous coefficient on the arm [N m s/rad]."""
        return self.torque_constant * self.back_emf_constant / self.resistance

    @property
    def torque_limit(self) -> float:
        """k_t voltage_limit / R: the stall torque at the voltage limit [N m]."""
        return self.gain * self.voltage_limit

    def voltage(self, command: Any) -> Any:
        """The command saturated at the voltage limit [V] (numbers or arrays)."""
        return np.clip(command, -self.voltage_limit, self.voltage_limit)

    def current(self, command: Any, rate: Any) -> Any:
        """i = (V - k_e w) / R [A] at the command (saturated) and the arm's rate w."""
        return (self.voltage(command) - self.back_emf_constant * np.asarray(rate)) / self.resistance

    def torque(self, command: Any, rate: Any) -> Any:
        """tau = k_t (V - k_e w) / R [N m], V the saturated command."""
        return self.torque_constant * self.current(command, rate)

    def record(self) -> list[float]:
        """The motor's record in the forces block: R, k_t, k_e, voltage limit."""
        return [self.resistance, self.torque_constant, self.back_emf_constant,
                self.voltage_limit]

    def values(self) -> dict[str, float]:
        """The motor as the keys of a configuration's [motor] section."""
        return {k: float(getattr(self, k)) for k in KEYS}
