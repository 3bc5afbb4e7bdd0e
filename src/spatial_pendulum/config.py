"""Run configurations in TOML: parsed, never evaluated.

Keys (SI units; angles of the initial state in radians, of the geometry in degrees)::

    [body1]   mass, length, com, inertia_z      # inertia_z omitted -> uniform thin rod
    [body2]   mass, length, com, inertia = [Jx, Jy, Jz]   # omitted -> uniform thin rod
    [model]   inertia = "full" | "paper", g = 9.81, tilt = 0.0, axis_angle = 90.0
    [initial] theta, phi, theta_dot, phi_dot    # default 0
    [solver]  method = "rk4" | "dop853", dt, rtol, atol, t_end, output_dt

``com`` omitted -> length/2. Unknown keys are an error that names the key and the
nearest valid one. Values must be TOML numbers (strings such as "pi/3" are refused).
"""

from __future__ import annotations

import difflib
import math
import os
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from spatial_pendulum.errors import ConfigError, ParameterError
from spatial_pendulum.params import Body1, Body2, PendulumParams

SCHEMA: dict[str, tuple[str, ...]] = {
    "body1": ("mass", "length", "com", "inertia_z"),
    "body2": ("mass", "length", "com", "inertia"),
    "model": ("inertia", "g", "tilt", "axis_angle"),
    "initial": ("theta", "phi", "theta_dot", "phi_dot"),
    "solver": ("method", "dt", "rtol", "atol", "t_end", "output_dt"),
}
REQUIRED = {"body1": ("mass", "length"), "body2": ("mass", "length")}
SOLVER_DEFAULTS: dict[str, Any] = {"method": "dop853", "rtol": 1e-10, "atol": 1e-10,
                                   "t_end": 10.0}


@dataclass(frozen=True)
class RunConfig:
    """A parsed configuration: parameters, initial state and solver settings.

    ``solver`` holds the keyword arguments of :func:`spatial_pendulum.simulate`
    (``method``, ``t_end``, ``dt`` or ``rtol``/``atol``, ``output_dt``).
    """

    params: PendulumParams
    y0: tuple[float, float, float, float]
    solver: dict[str, Any] = field(default_factory=dict)
    source: str = "<defaults>"

    def simulate_kwargs(self) -> dict[str, Any]:
        kw = dict(self.solver)
        t_end = kw.pop("t_end")
        return {"t_end": t_end, **kw}

    def inputs(self) -> dict[str, Any]:
        """Everything that determines a run, as plain data (for metadata and hashes)."""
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
            "initial": dict(zip(("theta", "phi", "theta_dot", "phi_dot"), self.y0, strict=True)),
            "solver": dict(self.solver),
        }


def _suggest(key: str, valid: tuple[str, ...]) -> str:
    close = difflib.get_close_matches(key, valid, n=1, cutoff=0.5)
    hint = f"; did you mean {close[0]!r}?" if close else ""
    return f"{hint} valid keys: {', '.join(valid)}"


def _number(section: str, key: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(
            f"[{section}] {key} must be a number, got {value!r} ({type(value).__name__}); "
            "expressions are not evaluated"
        )
    v = float(value)
    if not math.isfinite(v):
        raise ConfigError(f"[{section}] {key} must be finite, got {v!r}")
    return v


def _check_keys(data: dict[str, Any]) -> None:
    for section, body in data.items():
        if section not in SCHEMA:
            raise ConfigError(f"unknown section [{section}]{_suggest(section, tuple(SCHEMA))}")
        if not isinstance(body, dict):
            raise ConfigError(f"{section} must be a table [{section}], got {body!r}")
        for key in body:
            if key not in SCHEMA[section]:
                raise ConfigError(
                    f"unknown key {key!r} in [{section}]{_suggest(key, SCHEMA[section])}"
                )
    for section, keys in REQUIRED.items():
        for key in keys:
            if key not in data.get(section, {}):
                raise ConfigError(f"missing key {key!r} in [{section}] (required)")


def from_dict(data: dict[str, Any], source: str = "<dict>") -> RunConfig:
    """Build a :class:`RunConfig` from parsed TOML data."""
    if not isinstance(data, dict):
        raise ConfigError(f"a configuration must be a table, got {type(data).__name__}")
    _check_keys(data)
    b1 = data["body1"]
    b2 = data["body2"]
    model = data.get("model", {})
    inertia_model = model.get("inertia", "full")
    if inertia_model not in ("full", "paper"):
        raise ConfigError(f'[model] inertia must be "full" or "paper", got {inertia_model!r}')

    m1 = _number("body1", "mass", b1["mass"])
    l1 = _number("body1", "length", b1["length"])
    com1 = _number("body1", "com", b1["com"]) if "com" in b1 else l1 / 2
    j1 = (_number("body1", "inertia_z", b1["inertia_z"]) if "inertia_z" in b1
          else m1 * l1**2 / 12)
    m2 = _number("body2", "mass", b2["mass"])
    l2 = _number("body2", "length", b2["length"])
    com2 = _number("body2", "com", b2["com"]) if "com" in b2 else l2 / 2
    if "inertia" in b2:
        raw = b2["inertia"]
        if not isinstance(raw, list) or len(raw) != 3:
            raise ConfigError(f"[body2] inertia must be a list of 3 numbers [Jx, Jy, Jz], got {raw!r}")
        inertia = tuple(_number("body2", f"inertia[{i}]", v) for i, v in enumerate(raw))
    else:
        jr = m2 * l2**2 / 12
        inertia = (0.0, 0.0, jr) if inertia_model == "paper" else (0.0, jr, jr)
    g = _number("model", "g", model["g"]) if "g" in model else 9.81
    tilt = _number("model", "tilt", model["tilt"]) if "tilt" in model else 0.0
    axis = _number("model", "axis_angle", model["axis_angle"]) if "axis_angle" in model else 90.0
    try:
        params = PendulumParams(
            Body1(m1, l1, com1, j1),
            Body2(m2, l2, com2, inertia),  # type: ignore[arg-type]
            g=g,
            tilt=math.radians(tilt),
            axis_angle=math.radians(axis),
            inertia_model=inertia_model,
        )
    except ParameterError as exc:
        raise ConfigError(f"{source}: {exc}") from exc

    init = data.get("initial", {})
    y0 = tuple(_number("initial", k, init.get(k, 0.0)) for k in SCHEMA["initial"])

    solver_in = data.get("solver", {})
    solver: dict[str, Any] = dict(SOLVER_DEFAULTS)
    method = solver_in.get("method", solver["method"])
    if method not in ("rk4", "dop853"):
        raise ConfigError(f'[solver] method must be "rk4" or "dop853", got {method!r}')
    solver["method"] = method
    for key in ("dt", "rtol", "atol", "t_end", "output_dt"):
        if key in solver_in:
            solver[key] = _number("solver", key, solver_in[key])
    if method == "rk4":
        solver.pop("rtol", None)
        solver.pop("atol", None)
        if "dt" not in solver:
            raise ConfigError('[solver] dt is required with method = "rk4"')
    elif "dt" in solver:
        raise ConfigError('[solver] dt is only used with method = "rk4"; give rtol/atol instead')
    return RunConfig(params=params, y0=y0, solver=solver, source=source)  # type: ignore[arg-type]


def load_config(path: str | os.PathLike[str]) -> RunConfig:
    """Read a TOML run configuration; every problem raises :class:`ConfigError`."""
    p = Path(path)
    try:
        raw = p.read_bytes()
    except FileNotFoundError:
        raise ConfigError(f"config file {str(p)!r} does not exist") from None
    except IsADirectoryError:
        raise ConfigError(f"config file {str(p)!r} is a folder") from None
    except OSError as exc:
        raise ConfigError(f"config file {str(p)!r} cannot be read: {exc.strerror}") from None
    try:
        data = tomllib.loads(raw.decode("utf-8"))
    except UnicodeDecodeError:
        raise ConfigError(f"config file {str(p)!r} is not UTF-8 text") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"config file {str(p)!r} is not valid TOML: {exc}") from None
    return from_dict(data, source=str(p))
