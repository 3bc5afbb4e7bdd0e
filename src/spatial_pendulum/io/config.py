"""Run configurations in TOML: parsed, never evaluated.

Keys (SI units; angles of the initial state in radians, of the geometry in degrees)::

    [body1]   mass, length, com, inertia_z      # inertia_z omitted -> uniform thin rod
    [body2]   mass, length, com, inertia = [Jx, Jy, Jz]   # omitted -> uniform thin rod
    [model]   inertia = "full" | "paper", g = 9.81, tilt = 0.0, axis_angle = 90.0
    [initial] theta, phi, theta_dot, phi_dot    # default 0
    [solver]  method = a name of integrate.SOLVERS ("dop853", "rk4", ...), its options
              (dt, or rtol and atol, ...), t_end, output_dt

Optional sections, for forces on the joints (``docs/control.md``)::

    [joints]  b1, b2, coulomb1, coulomb2, smoothing1, smoothing2   # friction, default 0
    [torque]  kind = "none" | "constant" | "table" | "feedback", value, file, law,
              gain, reference, energy_gain, limit, switch_angle, pump   # joint 1 (theta)
    [torque2] the same keys, for an optional torque on joint 2 (phi)
    [motor]   resistance, torque_constant, back_emf_constant, voltage_limit,
              inductance (0 only)          # a DC motor on joint 1: [torque] is its voltage
    [control] equilibrium, q, r, energy_gain, switch_angle, start, t_end, disturbance,
              arm_travel, arm_reference, swing_up ("energy" | "plan"), plan_horizon,
              sample_time, encoder_counts, delay, rate_filter   # the last four: a digital loop

``com`` omitted -> length/2. Unknown keys are an error that names the key and the
nearest valid one. Values must be TOML numbers (strings such as "pi/3" are refused).

A configuration read from a file keeps its values as written (integers become
floats, nothing else changes: ``tilt = 30.0`` stays 30.0 degrees), with every
default that was filled in listed in :attr:`RunConfig.defaulted`;
:meth:`RunConfig.inputs` returns them for the metadata and its hash.
"""

from __future__ import annotations

import difflib
import math
import os
import re
import sys
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path
from types import MappingProxyType
from typing import Any

from spatial_pendulum.errors import ConfigError, ParameterError
from spatial_pendulum.integrate import SOLVERS
from spatial_pendulum.io.files import decode_utf8, read_bytes_bounded, read_text_bounded
from spatial_pendulum.model._equations import STATE
from spatial_pendulum.model.compiled import Model
from spatial_pendulum.model.forces import Forces, Friction, Torque
from spatial_pendulum.model.motor import KEYS as MOTOR_KEYS
from spatial_pendulum.model.motor import UNITS as MOTOR_UNITS
from spatial_pendulum.model.motor import Motor
from spatial_pendulum.model.params import Body1, Body2, PendulumParams, half_length, show

SCHEMA: dict[str, tuple[str, ...]] = {
    "body1": ("mass", "length", "com", "inertia_z"),
    "body2": ("mass", "length", "com", "inertia"),
    "model": ("inertia", "g", "tilt", "axis_angle"),
    "initial": STATE,
    "solver": ("method", "t_end", "output_dt",
               *dict.fromkeys(k for cls in SOLVERS.values() for k in cls.option_names())),
}
_TORQUE_KEYS = ("kind", "value", "file", "law", "gain", "reference", "energy_gain", "limit",
                "switch_angle", "pump")
#: Sections that a configuration may leave out entirely: the forces on the joints
#: and the control design. Where they are absent, the run is the free pendulum's,
#: and its values (and the hash of its inputs) are what they were without them.
OPTIONAL_SECTIONS: dict[str, tuple[str, ...]] = {
    "joints": ("b1", "b2", "coulomb1", "coulomb2", "smoothing1", "smoothing2"),
    "torque": _TORQUE_KEYS,
    "torque2": _TORQUE_KEYS,
    "motor": MOTOR_KEYS,
    "control": ("equilibrium", "q", "r", "energy_gain", "switch_angle", "start", "t_end",
                "disturbance", "arm_travel", "arm_reference", "swing_up", "plan_horizon"),
}
#: The keys of [control] of a digital loop (``analysis.digital``): sample_time [s],
#: encoder_counts [counts a revolution], delay [s], rate_filter [s].
DIGITAL_KEYS = ("sample_time", "encoder_counts", "delay", "rate_filter")
#: The most samples of delay (``analysis.digital.MAX_DELAY_SAMPLES``) and the
#: tolerance of the delay as a whole number of samples.
MAX_DELAY_SAMPLES = 100
DELAY_TOLERANCE = 1e-9
OPTIONAL_SECTIONS["control"] = (*OPTIONAL_SECTIONS["control"], *DIGITAL_KEYS)
SCHEMA.update(OPTIONAL_SECTIONS)


def solver_keys() -> tuple[str, ...]:
    """Return the keys of [solver]: method, t_end, output_dt, every solver's options.

    Those of the solvers registered now: ``integrate.register`` adds a method and its
    options after import; ``SCHEMA["solver"]`` holds the package's own.
    """
    return ("method", "t_end", "output_dt",
            *dict.fromkeys(k for cls in SOLVERS.values() for k in cls.option_names()))


def _integer_options() -> frozenset[str]:
    """Return the integer options of the solvers registered now (max_steps, max_iter)."""
    return frozenset(f.name for cls in SOLVERS.values() for f in fields(cls)
                     if f.type in (int, "int"))


def _keys_of(section: str) -> tuple[str, ...]:
    return solver_keys() if section == "solver" else SCHEMA[section]
REQUIRED = {"body1": ("mass", "length"), "body2": ("mass", "length")}
#: The sections of a configuration that make the pendulum (its bodies and geometry):
#: what an orbit's file must share with the configuration that runs it, what a
#: figure's caption quotes of the configuration (io/orbitfile.py, cli/poincare.py).
PENDULUM_SECTIONS = ("body1", "body2", "model")
SOLVER_DEFAULTS: dict[str, Any] = {"method": "dop853", "t_end": 10.0}
#: Defaults of [model] and [initial] (those of [body1], [body2] follow from the
#: body's mass and length: com = length / 2, the moments of a uniform thin rod).
MODEL_DEFAULTS: Mapping[str, Any] = MappingProxyType(
    {"inertia": "full", "g": 9.81, "tilt": 0.0, "axis_angle": 90.0})
INITIAL_DEFAULT = 0.0
#: Defaults of [joints] (frictionless) and of the keys of [torque] that a kind uses.
JOINTS_DEFAULTS: Mapping[str, float] = MappingProxyType(
    {"b1": 0.0, "b2": 0.0, "coulomb1": 0.0, "coulomb2": 0.0, "smoothing1": 1e-2,
     "smoothing2": 1e-2})
#: The kinds of [torque] and the keys each uses (besides kind and limit), the
#: required ones first (for feedback: law; the law's keys in TORQUE_LAWS).
TORQUE_KINDS: Mapping[str, tuple[str, ...]] = MappingProxyType(
    {"none": (), "constant": ("value",), "table": ("file",), "feedback": ("law",)})
#: The named feedback laws of [torque] kind = "feedback": (required, optional) keys.
TORQUE_LAWS: Mapping[str, tuple[tuple[str, ...], tuple[str, ...]]] = MappingProxyType({
    "state_feedback": (("gain",), ("reference",)),
    "energy": (("energy_gain",), ("reference",)),
    "swing_up": (("gain", "energy_gain", "pump"), ("reference", "switch_angle")),
})
#: The default switch angle of [torque] law = "swing_up" [degrees] (that of [control]).
SWING_UP_SWITCH_ANGLE = 20.0
#: The arm's travel where none is given [rad]: half a turn either way (a free arm).
DEFAULT_ARM_TRAVEL = math.pi
#: Default LQR weights of (phi, theta_dot, phi_dot); theta's is 1 / arm_travel^2
#: (Bryson's rule: the largest error the travel allows), r = 1 / limit^2. The one
#: source of both [control]'s defaults and analysis.control.default_q.
LQR_WEIGHTS = (10.0, 0.1, 0.1)
#: Defaults of [control] (``docs/control.md``).
CONTROL_DEFAULTS: Mapping[str, Any] = MappingProxyType({
    "equilibrium": "inverted",
    "q": None,  # None: (1 / arm_travel^2, 10, 0.1, 0.1), filled in when loaded
    "r": None,  # None: 1 / limit^2 (or 1 without a limit), filled in when loaded
    "energy_gain": None,  # None: chosen from the limit, filled in by the control design
    "switch_angle": 20.0,
    "start": (0.0, 0.05, 0.0, 0.0),
    "t_end": 10.0,
    "disturbance": 1.0,
    "arm_travel": DEFAULT_ARM_TRAVEL,  # rad either way from arm_reference that the swing-up keeps
    "arm_reference": 0.0,  # rad: the arm angle the swing-up centres on and the LQR holds
    "swing_up": "energy",  # or "plan": the collocation planner (analysis.swing_plan)
    "plan_horizon": 4.0,  # s: the planner's longest swing-up (swing_up = "plan")
})
#: The swing-ups of [control] swing_up: the energy law (analysis.control.swing_up) or
#: the planned one (analysis.swing_plan: CasADi collocation, the extra ``plan``).
SWING_UPS = ("energy", "plan")

#: The largest magnitude of an angle of the state that a file may give [rad]: about
#: 160 000 turns. The trigonometry reduces an angle modulo 2 pi, exactly, but a
#: double holds an angle of 1e15 rad to 0.1 rad only, and the exact reduction
#: (``exact``, ``accuracy``, a sweep's ``period``) counts the half-turns of phi in
#: 64-bit integers, which overflow beyond 2.9e19 rad. At 1e6 rad a double still
#: holds the angle to 1.2e-10 rad.
ANGLE_LIMIT = 1e6
#: The keys that are angles of the state (bounded by :data:`ANGLE_LIMIT`), by
#: section; ``start[0]`` is start's theta. Those of the geometry (tilt,
#: axis_angle, switch_angle) are bounded by their own ranges.
ANGLE_KEYS: Mapping[str, tuple[str, ...]] = MappingProxyType({
    "initial": ("theta", "phi"),
    "control": ("start[0]", "start[1]", "arm_travel", "arm_reference"),
    "torque": ("reference[0]", "reference[1]"),
    "torque2": ("reference[0]", "reference[1]"),
})

#: A configuration's values by section, read-only.
Values = Mapping[str, Mapping[str, Any]]


@dataclass(frozen=True)
class RunConfig:
    """A parsed configuration: parameters, initial state and solver settings.

    ``solver`` holds the keyword arguments of :func:`spatial_pendulum.simulate`
    (``method``, ``t_end``, ``dt`` or ``rtol``/``atol``, ``output_dt``).

    ``values`` (read from a file; ``None`` for a configuration built in code): the
    file's values by section as written and checked, integers as floats, angles of
    the geometry in degrees, and the defaults filled in for the keys it left out;
    ``defaulted`` names those keys, ``"section.key"``. They must describe
    ``params``, ``y0`` and ``solver`` (checked): :meth:`inputs` reports them.
    """

    params: PendulumParams
    y0: tuple[float, float, float, float]
    solver: Mapping[str, Any] = field(default_factory=dict)
    source: str = "<defaults>"
    values: Values | None = None
    defaulted: tuple[str, ...] = ()
    forces: Forces | None = None
    control: Mapping[str, Any] | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "solver", MappingProxyType(dict(self.solver)))
        object.__setattr__(self, "defaulted", tuple(self.defaulted))
        if self.values is None:
            if self.defaulted:
                raise ValueError("RunConfig.defaulted names keys of values, which is None")
            return
        values = MappingProxyType({
            section: MappingProxyType({
                key: tuple(v) if isinstance(v, list | tuple) else v for key, v in body.items()
            })
            for section, body in self.values.items()
        })
        object.__setattr__(self, "values", values)
        self._check_values(values)

    def _check_values(self, values: Values) -> None:
        """``values`` must have every key of the schema and describe the run."""
        core = [s for s in SCHEMA if s not in OPTIONAL_SECTIONS]
        if (not set(core) <= set(values) <= set(SCHEMA)
                or any(set(values[s]) != set(SCHEMA[s]) for s in core if s != "solver")):
            raise ValueError("RunConfig.values must have every section and key of the "
                             f"schema {SCHEMA}, got {dict(values)}")
        unknown = [k for k in self.defaulted
                   if k.partition(".")[0] not in values
                   or k.partition(".")[2] not in values[k.partition(".")[0]]]
        if unknown:
            raise ValueError(f"RunConfig.defaulted names keys not in values: {unknown}")
        b1, b2, geometry = _bodies(values)
        p = self.params
        derived = (p.body1, p.body2, p.g, p.tilt, p.axis_angle, p.inertia_model)
        if (derived != (b1, b2, *geometry.values())
                or tuple(self.y0) != tuple(values["initial"][k] for k in STATE)
                or dict(self.solver) != dict(values["solver"])):
            raise ValueError("RunConfig.values must describe its params, y0 and solver; "
                             "build a changed configuration without values")

    def simulate_kwargs(self) -> dict[str, Any]:
        """Return the keyword arguments of :func:`spatial_pendulum.simulate` (t_end first)."""
        kw = dict(self.solver)
        t_end = kw.pop("t_end")
        return {"t_end": t_end, **kw}

    def model(self) -> Model:
        """Return the model of the run: the parameters with the forces on the joints.

        Where no force acts it is the free pendulum.
        """
        return Model(self.params, self.forces)

    def inputs(self) -> dict[str, Any]:
        """Everything that determines a run, as plain data (for metadata and hashes).

        Read from a file: its values as written, defaults filled in, and under
        ``"defaulted"`` the list of the keys that took their default. Built in
        code: the values of ``params`` (angles converted to degrees), ``y0`` and
        ``solver``.
        """
        if self.values is not None:
            out: dict[str, Any] = {
                section: {key: list(v) if isinstance(v, tuple) else v
                          for key, v in body.items()}
                for section, body in self.values.items()
            }
            out["defaulted"] = list(self.defaulted)
            return out
        p = self.params
        return {
            "body1": {
                "mass": p.body1.mass,
                "length": p.body1.length,
                "com": p.body1.com,
                "inertia_z": p.body1.inertia_z,
            },
            "body2": {
                "mass": p.body2.mass,
                "length": p.body2.length,
                "com": p.body2.com,
                "inertia": list(p.body2.inertia),
            },
            "model": {
                "inertia": p.inertia_model,
                "g": p.g,
                "tilt": math.degrees(p.tilt),
                "axis_angle": math.degrees(p.axis_angle),
            },
            "initial": dict(zip(STATE, self.y0, strict=True)),
            "solver": dict(self.solver),
            **(_forces_inputs(self.forces) if self.forces is not None else {}),
            **({"control": {k: list(v) if isinstance(v, tuple) else v
                            for k, v in self.control.items()}}
               if self.control is not None else {}),
        }


def _forces_inputs(forces: Forces) -> dict[str, Any]:
    """Return the forces of a configuration built in code as the sections of a file."""
    fr = forces.friction
    out: dict[str, Any] = {"joints": dict(zip(OPTIONAL_SECTIONS["joints"], fr.vector(),
                                              strict=True))}
    if forces.motor is not None:
        out["motor"] = forces.motor.values()
    for section, torque in (("torque", forces.torque1), ("torque2", forces.torque2)):
        entry: dict[str, Any] = {"kind": torque.kind}
        if torque.limit is not None:
            entry["limit"] = torque.limit
        if torque.kind == "constant":
            entry["value"] = torque.value
        elif torque.kind == "table":
            entry["times"], entry["values"] = list(torque.times), list(torque.values)
        elif torque.kind in ("state_feedback", "energy", "swing_up"):
            entry.update(gain=list(torque.gain), reference=list(torque.reference),
                         energy_gain=torque.energy_gain)
            if torque.kind == "swing_up":
                entry.update(pump=list(torque.pump),
                             switch_angle=math.degrees(torque.switch_angle))
        elif torque.kind == "function":
            entry["function"] = getattr(torque.function, "__name__", "compiled law")
        out[section] = entry
    return out


def _bodies(values: Values) -> tuple[Body1, Body2, dict[str, Any]]:
    """Return the bodies and the keyword arguments of :class:`PendulumParams`.

    As ``values`` describe them (angles from degrees to radians).
    """
    b1, b2, model = values["body1"], values["body2"], values["model"]
    return (
        Body1(b1["mass"], b1["length"], b1["com"], b1["inertia_z"]),
        Body2(b2["mass"], b2["length"], b2["com"], tuple(b2["inertia"])),  # type: ignore[arg-type]
        {"g": model["g"], "tilt": math.radians(model["tilt"]),
         "axis_angle": math.radians(model["axis_angle"]), "inertia_model": model["inertia"]},
    )


def _suggest(key: str, valid: tuple[str, ...]) -> str:
    close = difflib.get_close_matches(key, valid, n=1, cutoff=0.5)
    if close:
        return f"; did you mean {close[0]!r}? Valid keys: {', '.join(valid)}"
    return f"; valid keys: {', '.join(valid)}"


def _bare(name: str) -> str:
    """Show a TOML name as written bare, or quoted (escapes shown) if it is not bare."""
    return name if re.fullmatch(r"[A-Za-z0-9_-]{1,40}", name) else show(name)


def check_number(where: str, value: Any, *, limit: float | None = None,
                 unit: str = "") -> float:
    """Return a value of a TOML file as a float, checked.

    It must be a number (not a string to evaluate, not a boolean), finite, and
    where ``limit`` is given within +-``limit``. The one check of every number of
    a configuration or sweep file; ``where`` names it in the message (``"[initial]
    phi"``). An integer beyond the range of a double (TOML integers have no bound)
    is refused, not raised as an :class:`OverflowError`.
    """
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(
            f"{where} must be a number, got {show(value)} ({type(value).__name__}); "
            "expressions are not evaluated"
        )
    try:
        v = float(value)
    except OverflowError:  # an integer beyond 1.8e308
        raise ConfigError(f"{where} must be finite, got {show(value)}") from None
    if not math.isfinite(v):
        raise ConfigError(f"{where} must be finite, got {v!r}")
    if limit is not None and not abs(v) <= limit:
        raise ConfigError(f"{where} must lie within +-{limit:g} {unit} (the bound on "
                          f"angles: docs/errors.md), got {v!r}")
    return v


def limit_of(section: str, key: str) -> tuple[float | None, str]:
    """Return the bound on the magnitude of ``[section] key`` and its unit (None: none)."""
    return (ANGLE_LIMIT, "rad") if key in ANGLE_KEYS.get(section, ()) else (None, "")


def _number(section: str, key: str, value: Any) -> float:
    limit, unit = limit_of(section, key)
    return check_number(f"[{section}] {key}", value, limit=limit, unit=unit)


def _check_keys(data: dict[Any, Any]) -> None:
    for section, body in data.items():
        if not isinstance(section, str):
            raise ConfigError(f"section names must be strings, got {show(section)}")
        if section not in SCHEMA:
            raise ConfigError(
                f"unknown section [{_bare(section)}]{_suggest(section, tuple(SCHEMA))}"
            )
        if not isinstance(body, dict):
            raise ConfigError(
                f"[{section}] must be a table of keys, got {show(body)} ({type(body).__name__})"
            )
        for key in body:
            if not isinstance(key, str):
                raise ConfigError(f"keys in [{section}] must be strings, got {show(key)}")
            if key not in _keys_of(section):
                raise ConfigError(
                    f"unknown key {show(key)} in [{section}]{_suggest(key, _keys_of(section))}"
                )
    for section, keys in REQUIRED.items():
        if section not in data:
            raise ConfigError(f"missing section [{section}] (required keys: {', '.join(keys)})")
        for key in keys:
            if key not in data[section]:
                raise ConfigError(f"missing key {key!r} in [{section}] (required)")


def _default_moment(section: str, mass: float, length: float) -> float:
    """Return mass * length^2 / 12, the moment of a uniform thin rod.

    0 where mass or length is invalid, which validation reports by name.
    """
    if not (mass > 0 and length > 0):
        return 0.0
    j = mass * length * length / 12.0
    if not math.isfinite(j):
        raise ConfigError(
            f"[{section}] the default moment of inertia mass * length^2 / 12 must be finite, "
            f"got overflow from mass = {mass!r} kg, length = {length!r} m; give it "
            "explicitly or choose other units"
        )
    return j


def from_dict(data: dict[str, Any], source: str = "<dict>",
              base: str | os.PathLike[str] | None = None) -> RunConfig:
    """Build a :class:`RunConfig` from parsed TOML data.

    ``base``: the folder against which a relative ``[torque] file`` is read (the
    configuration file's; default the working directory).

    Raises
    ------
    ConfigError
        For every problem: unknown or misspelt keys (with the nearest valid one),
        values of the wrong type, invalid parameters (the message of
        :class:`~spatial_pendulum.errors.ParameterError`) or solver settings (of
        :class:`~spatial_pendulum.errors.SolverError`). Messages are prefixed by
        ``source`` unless it is the default ``"<dict>"``.
    """
    try:
        return _from_dict(data, source, Path(base) if base is not None else Path.cwd())
    except ConfigError as exc:
        if source == "<dict>":
            raise
        raise ConfigError(f"{source}: {exc}") from exc


def _from_dict(data: dict[str, Any], source: str, base: Path) -> RunConfig:
    if not isinstance(data, dict):
        raise ConfigError(f"a configuration must be a table, got {type(data).__name__}")
    _check_keys(data)
    b1 = data["body1"]
    b2 = data["body2"]
    model = data.get("model", {})
    init = data.get("initial", {})
    defaulted = [f"{section}.{key}" for section in (*PENDULUM_SECTIONS, "initial")
                 for key in SCHEMA[section] if key not in data.get(section, {})]
    inertia_model = model.get("inertia", MODEL_DEFAULTS["inertia"])
    if not isinstance(inertia_model, str) or inertia_model not in ("full", "paper"):
        raise ConfigError(
            f'[model] inertia must be "full" or "paper", got {show(inertia_model)}'
        )

    m1 = _number("body1", "mass", b1["mass"])
    l1 = _number("body1", "length", b1["length"])
    com1 = _number("body1", "com", b1["com"]) if "com" in b1 else half_length(l1)
    j1 = (_number("body1", "inertia_z", b1["inertia_z"]) if "inertia_z" in b1
          else _default_moment("body1", m1, l1))
    m2 = _number("body2", "mass", b2["mass"])
    l2 = _number("body2", "length", b2["length"])
    com2 = _number("body2", "com", b2["com"]) if "com" in b2 else half_length(l2)
    if "inertia" in b2:
        raw = b2["inertia"]
        if not isinstance(raw, list | tuple) or len(raw) != 3:
            raise ConfigError(
                f"[body2] inertia must be a list of 3 numbers [Jx, Jy, Jz], got {show(raw)}"
            )
        jx, jy, jz = (_number("body2", f"inertia[{i}]", v) for i, v in enumerate(raw))
    else:
        jr = _default_moment("body2", m2, l2)
        jx, jy, jz = (0.0, jr, jr)  # a uniform rod; "paper" zeroes Jx, Jy in the dynamics
    geometry = {key: _number("model", key, model[key]) if key in model else MODEL_DEFAULTS[key]
                for key in ("g", "tilt", "axis_angle")}
    values: dict[str, Mapping[str, Any]] = {
        "body1": {"mass": m1, "length": l1, "com": com1, "inertia_z": j1},
        "body2": {"mass": m2, "length": l2, "com": com2, "inertia": (jx, jy, jz)},
        "model": {"inertia": inertia_model, **geometry},
    }
    body1, body2, kwargs = _bodies(values)
    try:
        params = PendulumParams(body1, body2, **kwargs)
    except ParameterError as exc:
        raise ConfigError(str(exc)) from exc

    th, ph, thd, phd = (_number("initial", k, init.get(k, INITIAL_DEFAULT)) for k in STATE)
    values["initial"] = dict(zip(STATE, (th, ph, thd, phd), strict=True))
    solver = _solver(data)
    values["solver"] = solver
    defaulted += [f"solver.{key}" for key in solver if key not in data.get("solver", {})]
    forces, control = _forces_and_control(data, values, defaulted, base)
    if control is not None:
        _check_control_states(control, params)
    if forces is not None and forces.acts and SOLVERS[solver["method"]].symplectic:
        from spatial_pendulum.simulation.simulate import FORCED_SYMPLECTIC

        raise ConfigError(f"[solver] {FORCED_SYMPLECTIC.format(method=solver['method'])}")
    return RunConfig(params=params, y0=(th, ph, thd, phd), solver=solver, source=source,
                     values=values, defaulted=tuple(defaulted), forces=forces,
                     control=control)


# ------------------------------------------------------------ forces and control
def _numbers(section: str, key: str, value: Any, n: int) -> tuple[float, ...]:
    if not isinstance(value, list | tuple) or len(value) != n:
        raise ConfigError(f"[{section}] {key} must be a list of {n} numbers, got {show(value)}")
    return tuple(_number(section, f"{key}[{i}]", v) for i, v in enumerate(value))


def _string(section: str, key: str, value: Any, choices: tuple[str, ...]) -> str:
    if not isinstance(value, str) or value not in choices:
        raise ConfigError(f"[{section}] {key} must be one of {', '.join(choices)}, got "
                          f"{show(value)}")
    return value


def _torque_table(path: Path, name: str) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Read the rows (t, u) of a torque table.

    The file is a CSV of two columns with an optional header line (``t,u``) and
    ``#`` comments.
    """
    shown = repr(str(name))
    text = read_text_bounded(path, what="torque file", expected="a CSV file", name=shown)
    times: list[float] = []
    values: list[float] = []
    rows = [(i, line.split("#", 1)[0].strip()) for i, line in enumerate(text.splitlines(), 1)]
    rows = [(i, line) for i, line in rows if line]
    if rows and rows[0][1].replace(" ", "").lower() == "t,u":
        rows = rows[1:]
    for lineno, line in rows:
        cells = [c.strip() for c in line.split(",")]
        if len(cells) != 2:
            raise ConfigError(f"torque file {shown}, line {lineno}: expected 2 columns "
                              f"(t [s], u [N m]), got {len(cells)}")
        try:
            t, u = float(cells[0]), float(cells[1])
        except ValueError:
            raise ConfigError(f"torque file {shown}, line {lineno}: {line!r} is not two "
                              "numbers") from None
        if not (math.isfinite(t) and math.isfinite(u)):
            raise ConfigError(f"torque file {shown}, line {lineno}: values must be finite, "
                              f"got {line!r}")
        times.append(t)
        values.append(u)
    if len(times) < 2:
        raise ConfigError(f"torque file {shown} must have at least 2 rows (t, u), got "
                          f"{len(times)}")
    for k in range(1, len(times)):
        if not times[k] > times[k - 1]:
            raise ConfigError(f"torque file {shown}: the times must increase strictly, got "
                              f"{times[k]!r} s after {times[k - 1]!r} s")
    return tuple(times), tuple(values)


def _torque(section: str, given: Mapping[str, Any], base: Path
            ) -> tuple[Torque, dict[str, Any]]:
    """Return the torque of [torque] or [torque2] and its values as written.

    The values are the keys its kind uses, defaults filled in.
    """
    kind = _string(section, "kind", given.get("kind", "none"), tuple(TORQUE_KINDS))
    law = None
    allowed = {"kind", "limit", *TORQUE_KINDS[kind]}
    required = list(TORQUE_KINDS[kind])
    if kind == "feedback":
        if "law" not in given:
            raise ConfigError(f"[{section}] law is required by kind 'feedback' (one of "
                              f"{', '.join(TORQUE_LAWS)})")
        law = _string(section, "law", given["law"], tuple(TORQUE_LAWS))
        req, opt = TORQUE_LAWS[law]
        allowed |= {*req, *opt}
        required += list(req)
    for key in given:
        if key not in allowed:
            what = f"law '{law}'" if law is not None else f"kind '{kind}'"
            keys = ", ".join(k for k in _TORQUE_KEYS if k in allowed and k != "kind")
            raise ConfigError(f"[{section}] {key} is not used by {what}; its keys are {keys}")
    for key in required:
        if key not in given:
            what = f"law '{law}'" if key not in TORQUE_KINDS[kind] else f"kind '{kind}'"
            raise ConfigError(f"[{section}] {key} is required by {what}")
    values: dict[str, Any] = {"kind": kind}
    limit = None
    if "limit" in given:
        limit = _number(section, "limit", given["limit"])
        if not limit > 0:
            raise ConfigError(f"[{section}] limit must be > 0 N m, got {limit!r}")
        values["limit"] = limit
    if kind == "none":
        return Torque(limit=limit), values
    if kind == "constant":
        values["value"] = _number(section, "value", given["value"])
        return Torque.constant(values["value"], limit), values
    if kind == "table":
        name = given["file"]
        if not isinstance(name, str) or not name or "\0" in name:
            raise ConfigError(f"[{section}] file must be the name of a CSV file, got "
                              f"{show(name)}")
        values["file"] = name
        times, us = _torque_table(base / name, name)
        return Torque.table(times, us, limit), values
    values["law"] = law
    ref_default = (0.0, math.pi, 0.0, 0.0)
    reference = (_numbers(section, "reference", given["reference"], 4)
                 if "reference" in given else ref_default)
    values["reference"] = reference
    try:
        if law == "state_feedback":
            values["gain"] = _numbers(section, "gain", given["gain"], 4)
            return Torque.state_feedback(values["gain"], reference, limit), values
        k = _number(section, "energy_gain", given["energy_gain"])
        if k < 0:
            raise ConfigError(f"[{section}] energy_gain must be >= 0 s/(kg m^2), got {k!r}")
        values["energy_gain"] = k
        if law == "swing_up":
            return _swing_up_torque(section, given, values, reference, limit)
        return Torque.energy(k, reference[1], limit), values
    except ParameterError as exc:
        raise ConfigError(f"[{section}] {exc}") from exc


def _swing_up_torque(section: str, given: Mapping[str, Any], values: dict[str, Any],
                     reference: tuple[float, ...], limit: float | None
                     ) -> tuple[Torque, dict[str, Any]]:
    """Return the torque of [torque] law = "swing_up" and its values.

    The record of :meth:`Torque.swing_up` written out (gain, energy_gain, pump =
    [arm_inertia, pump_limit, centre_rate, centre_damping], switch_angle in degrees),
    e.g. the ``gains`` and ``K`` of ``control --json``.
    """
    values["gain"] = _numbers(section, "gain", given["gain"], 4)
    values["pump"] = _numbers(section, "pump", given["pump"], 4)
    sw = _number(section, "switch_angle", given.get("switch_angle", SWING_UP_SWITCH_ANGLE))
    if not 0 < sw < 180:
        raise ConfigError(f"[{section}] switch_angle must lie in (0, 180) degrees, got {sw!r}")
    values["switch_angle"] = sw
    inertia, pump, rate, damping = values["pump"]
    return Torque.swing_up(values["energy_gain"], values["gain"], reference, math.radians(sw),
                           limit, arm_inertia=inertia, pump_limit=pump, centre_rate=rate,
                           centre_damping=damping), values


def _forces_and_control(data: dict[str, Any], values: dict[str, Mapping[str, Any]],
                        defaulted: list[str], base: Path
                        ) -> tuple[Forces | None, Mapping[str, Any] | None]:
    """Read [joints], [torque], [torque2] and [control], where given.

    Returns the forces (None if none of the first three is there) and the control
    settings; their values go into ``values``, the defaults into ``defaulted``.
    """
    forces = None
    if any(s in data for s in ("joints", "torque", "torque2", "motor")):
        joints = data.get("joints", {})
        if "joints" in data:
            vals = {k: (_number("joints", k, joints[k]) if k in joints else JOINTS_DEFAULTS[k])
                    for k in OPTIONAL_SECTIONS["joints"]}
            values["joints"] = vals
            defaulted += [f"joints.{k}" for k in vals if k not in joints]
        else:
            vals = dict(JOINTS_DEFAULTS)
        try:
            friction = Friction(**vals)
        except ParameterError as exc:
            raise ConfigError(str(exc)) from exc
        torques = []
        for section in ("torque", "torque2"):
            if section in data:
                torque, tv = _torque(section, data[section], base)
                values[section] = tv
            else:
                torque = Torque()
            torques.append(torque)
        motor = None
        if "motor" in data:
            motor, values["motor"] = _motor(data["motor"])
            defaulted += [f"motor.{k}" for k in values["motor"] if k not in data["motor"]]
            if torques[0].limit is not None:
                raise ConfigError("[torque] limit is not used with [motor]: the motor's "
                                  "voltage is saturated at [motor] voltage_limit")
        forces = Forces(friction, torques[0], torques[1], motor)
    control = None
    if "control" in data:
        control = _control(data["control"], forces)
        values["control"] = control
        defaulted += [f"control.{k}" for k in control if k not in data["control"]]
    return forces, (MappingProxyType(control) if control is not None else None)


def _motor(given: Mapping[str, Any]) -> tuple[Motor, dict[str, float]]:
    """Return the DC motor of [motor] and its values (inductance 0 where not given)."""
    for key in MOTOR_KEYS[:4]:
        if key not in given:
            raise ConfigError(f"[motor] {key} is required ({MOTOR_UNITS[key]})")
    vals = {k: _number("motor", k, given[k]) if k in given else 0.0 for k in MOTOR_KEYS}
    for key in MOTOR_KEYS[:4]:
        if not vals[key] > 0:
            raise ConfigError(f"[motor] {key} must be > 0 {MOTOR_UNITS[key]}, got "
                              f"{vals[key]!r}")
    if vals["inductance"] != 0.0:
        raise ConfigError("[motor] inductance must be 0 H: a motor with inductance (the "
                          "current a state of its own) is not supported yet, got "
                          f"{vals['inductance']!r}")
    try:
        return Motor(**vals), vals
    except ParameterError as exc:
        raise ConfigError(f"[motor] {exc}") from exc


def control_settings(cfg: RunConfig) -> dict[str, Any]:
    """Return the [control] settings of ``cfg``.

    Where it has no [control] section, the defaults (r from the [torque] limit).
    """
    if cfg.control is not None:
        return dict(cfg.control)
    return _control({}, cfg.forces)


def _control(given: Mapping[str, Any], forces: Forces | None) -> dict[str, Any]:
    """[control] checked, its defaults filled in (r from the torque limit)."""
    out: dict[str, Any] = {}
    out["equilibrium"] = _string("control", "equilibrium",
                                 given.get("equilibrium", CONTROL_DEFAULTS["equilibrium"]),
                                 ("inverted", "hanging"))
    travel = _number("control", "arm_travel", given.get("arm_travel",
                                                        CONTROL_DEFAULTS["arm_travel"]))
    if not travel > 0:
        raise ConfigError(f"[control] arm_travel must be > 0 rad (the arm's travel either "
                          f"way), got {travel!r}")
    out["arm_travel"] = travel
    out["arm_reference"] = _number("control", "arm_reference",
                                   given.get("arm_reference", CONTROL_DEFAULTS["arm_reference"]))
    q = (_numbers("control", "q", given["q"], 4) if "q" in given
         else (1.0 / travel**2, *LQR_WEIGHTS))
    if any(v < 0 for v in q):
        raise ConfigError(f"[control] q must be >= 0 (weights of the state), got {list(q)}")
    out["q"] = q
    limit = forces.command_limit if forces is not None else None
    if "r" in given:
        r = _number("control", "r", given["r"])
        if not r > 0:
            raise ConfigError(f"[control] r must be > 0 (weight of the torque), got {r!r}")
    else:
        r = 1.0 / limit**2 if limit is not None else 1.0
    out["r"] = r
    if "energy_gain" in given:
        k = _number("control", "energy_gain", given["energy_gain"])
        if k < 0:
            raise ConfigError(f"[control] energy_gain must be >= 0 s/(kg m^2), got {k!r}")
        out["energy_gain"] = k
    sw = _number("control", "switch_angle", given.get("switch_angle",
                                                      CONTROL_DEFAULTS["switch_angle"]))
    if not 0 < sw < 180:
        raise ConfigError(f"[control] switch_angle must lie in (0, 180) degrees, got {sw!r}")
    out["switch_angle"] = sw
    out["start"] = (_numbers("control", "start", given["start"], 4) if "start" in given
                    else CONTROL_DEFAULTS["start"])
    t_end = _number("control", "t_end", given.get("t_end", CONTROL_DEFAULTS["t_end"]))
    if not t_end > 0:
        raise ConfigError(f"[control] t_end must be > 0 s, got {t_end!r}")
    out["t_end"] = t_end
    out["disturbance"] = _number("control", "disturbance",
                                 given.get("disturbance", CONTROL_DEFAULTS["disturbance"]))
    out.update(_planned(given, forces, t_end))
    out.update(_digital(given))
    return out


def _planned(given: Mapping[str, Any], forces: Forces | None, t_end: float
             ) -> dict[str, Any]:
    """Return [control] swing_up and, for the planner, plan_horizon, checked.

    The planner drives a torque within a limit (no [motor] yet) over at most t_end.
    """
    how = _string("control", "swing_up", given.get("swing_up", CONTROL_DEFAULTS["swing_up"]),
                  SWING_UPS)
    if how != "plan":
        if "plan_horizon" in given:
            raise ConfigError('[control] plan_horizon needs swing_up = "plan" (the planner\'s '
                              "horizon, s)")
        return {"swing_up": how}
    if forces is not None and forces.motor is not None:
        raise ConfigError('[control] swing_up = "plan" plans a torque: the planner does not '
                          'model a [motor] yet; remove [motor] or use swing_up = "energy"')
    if forces is None or forces.command_limit is None:
        raise ConfigError('[control] swing_up = "plan" needs a [torque] limit (N m): the '
                          "planner keeps it")
    horizon = _number("control", "plan_horizon",
                      given.get("plan_horizon", CONTROL_DEFAULTS["plan_horizon"]))
    if not 0 < horizon <= t_end:
        raise ConfigError(f"[control] plan_horizon must lie in (0, t_end = {t_end!r}] s, "
                          f"got {horizon!r}")
    return {"swing_up": how, "plan_horizon": horizon}


def _digital(given: Mapping[str, Any]) -> dict[str, Any]:
    """Return the digital loop's keys of [control], checked (none without sample_time).

    delay and rate_filter default to 0 where sample_time is given; encoder_counts
    is left out where not given (the state measured exactly).
    """
    present = [k for k in DIGITAL_KEYS if k in given]
    if not present:
        return {}
    if "sample_time" not in given:
        raise ConfigError(f"[control] {present[0]} needs sample_time (the digital loop's "
                          "sample interval, s)")
    ts = _number("control", "sample_time", given["sample_time"])
    if not ts > 0:
        raise ConfigError(f"[control] sample_time must be > 0 s, got {ts!r}")
    out: dict[str, Any] = {"sample_time": ts}
    if "encoder_counts" in given:
        n = given["encoder_counts"]
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise ConfigError(f"[control] encoder_counts must be a positive integer (counts "
                              f"per revolution), got {show(n)}")
        out["encoder_counts"] = n
    delay = _number("control", "delay", given.get("delay", 0.0))
    if not delay >= 0:
        raise ConfigError(f"[control] delay must be >= 0 s, got {delay!r}")
    k = round(delay / ts)
    if abs(delay / ts - k) > DELAY_TOLERANCE * max(1.0, delay / ts):
        raise ConfigError(f"[control] delay must be a whole number of samples of sample_time "
                          f"= {ts!r} s, got {delay!r} s ({delay / ts!r} samples)")
    if k > MAX_DELAY_SAMPLES:
        raise ConfigError(f"[control] delay must be at most {MAX_DELAY_SAMPLES} samples, got "
                          f"{delay!r} s ({k} samples of {ts!r} s)")
    out["delay"] = delay
    tau = _number("control", "rate_filter", given.get("rate_filter", 0.0))
    if not tau >= 0:
        raise ConfigError(f"[control] rate_filter must be >= 0 s, got {tau!r}")
    out["rate_filter"] = tau
    return out


def _check_control_states(control: Mapping[str, Any], params: PendulumParams) -> None:
    """Refuse a [control] start, or a kick of the balanced pendulum, that overflows.

    The control study integrates both: their energy must be finite in double
    precision.
    """
    from spatial_pendulum.model._equations import energy

    top = math.pi if control["equilibrium"] == "inverted" else 0.0
    kicked = (0.0, top, 0.0, control["disturbance"])
    for key, y, unit in (("start", control["start"], ""),
                         ("disturbance", kicked, " rad/s on phi_dot")):
        try:
            e = energy(y, params.vector)
        except OverflowError:
            e = math.inf
        if not math.isfinite(e):
            shown = list(y) if key == "start" else y[3]
            raise ConfigError(f"[control] {key} = {shown!r}{unit} gives the pendulum an "
                              f"energy beyond double precision (got {e!r} J): rates too "
                              "large")


def _solver(data: dict[str, Any]) -> dict[str, Any]:
    """Check the [solver] table by the solvers' own rules; return what was given.

    The rules of the registry :data:`spatial_pendulum.integrate.SOLVERS`, as
    ``simulate`` checks them; the result holds the keyword arguments of
    :func:`spatial_pendulum.simulate`, only those given.
    """
    from spatial_pendulum.errors import SolverError
    from spatial_pendulum.simulation.simulate import sampling, solver_for

    given = data.get("solver", {})
    method = given.get("method", SOLVER_DEFAULTS["method"])
    if not isinstance(method, str):
        raise ConfigError(f"[solver] method must be a string, got {show(method)}")
    # integers stay integers (max_steps, max_iter); every value is a TOML number
    integers = _integer_options()
    nums = {key: (value if isinstance(value, int) and not isinstance(value, bool)
                  and key in integers else _number("solver", key, value))
            for key, value in given.items() if key != "method"}
    options = {k: v for k, v in nums.items() if k not in ("t_end", "output_dt")}
    try:
        t_end, _, _ = sampling(nums.get("t_end", SOLVER_DEFAULTS["t_end"]),
                               nums.get("output_dt"), grid=False)
        solver_for(method, t_end, **options)
    except SolverError as exc:
        raise ConfigError(f"[solver] {exc}") from exc
    return {"method": method, "t_end": t_end, **nums}


def load_config(path: str | os.PathLike[str]) -> RunConfig:
    """Read a TOML run configuration; every problem raises :class:`ConfigError`.

    The message names the file; see ``docs/errors.md`` for the catalogue. The file
    is read through :func:`~spatial_pendulum.io.files.read_bytes_bounded`: a
    regular file of at most :data:`~spatial_pendulum.io.files.TEXT_FILE_LIMIT`.
    """
    p = Path(path)
    data, _ = read_toml(p, what="config file")
    return from_dict(data, source=str(p), base=p.parent)


def read_toml(path: str | os.PathLike[str], *, what: str) -> tuple[dict[str, Any], bytes]:
    """Return the tables of the TOML file ``path`` and its bytes, read bounded.

    ``what`` names the file in the messages (``"config file"``, ``"sweep file"``):
    not a regular file, too large, not UTF-8, not TOML, an integer of more digits
    than Python converts, nested too deeply.
    """
    name = repr(str(path))
    raw = read_bytes_bounded(path, what=what, expected="a TOML file")
    text = decode_utf8(raw, what=what, name=name)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{what} {name} is not valid TOML: {exc}") from None
    except ValueError:  # int() beyond Python's digit limit, raised inside tomllib
        raise ConfigError(
            f"{what} {name} is not valid TOML: an integer has more than "
            f"{sys.get_int_max_str_digits()} digits"
        ) from None
    except RecursionError:
        raise ConfigError(f"{what} {name} is not valid TOML: nested too deeply") from None
    return data, raw
