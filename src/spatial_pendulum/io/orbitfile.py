"""A periodic orbit read back from the JSON of ``spatial-pendulum orbits``, and the
configuration that runs it: the orbit's state as the initial state and its period
as ``t_end``, so that ``simulate`` and ``animate`` (``--orbit FILE --family NAME
--point K``) and a program run one period of it.

The file is read as every input is (:mod:`spatial_pendulum.io.files`: a regular
file within :data:`~spatial_pendulum.io.files.TEXT_FILE_LIMIT`, JSON within its
depth) and only the point asked for is checked: its ``state`` four finite numbers,
its ``period`` a finite number > 0. A file whose metadata names the pendulum it was
computed for (``metadata.inputs.config``) must name the configuration's pendulum:
an orbit of another pendulum is not periodic in this one.

The library's own conversion of an orbit's data, for any system's dimension n, is
:meth:`spatial_pendulum.orbits.PeriodicOrbit.from_dict`; this module, in the ``io``
layer below ``orbits`` (docs/architecture.md), cannot call it and checks the
pendulum's n = 4 itself.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from spatial_pendulum.errors import ConfigError
from spatial_pendulum.io.config import PENDULUM_SECTIONS, RunConfig, from_dict
from spatial_pendulum.io.files import parse_json, read_text_bounded


@dataclass(frozen=True)
class OrbitPoint:
    """One point of a family of an orbits file.

    Attributes
    ----------
    family : str
        The family's name.
    point : int
        Its index in the family's ``points`` (0 first).
    state : tuple of float
        (theta, phi, theta_dot, phi_dot) on the orbit [rad, rad/s].
    period : float
        The period [s].
    energy : float or None
        The energy above the stable equilibrium [J], where the file gives it.
    stable : bool or None
        Linear stability (every Floquet multiplier on the unit circle), where given.
    config : Mapping or None
        The configuration the orbits were computed from, as the file's metadata
        records it (``metadata.inputs.config``); None where it records none.
    source : str
        The file, for messages and metadata.
    """

    family: str
    point: int
    state: tuple[float, float, float, float]
    period: float
    energy: float | None = None
    stable: bool | None = None
    config: Mapping[str, Any] | None = None
    source: str = "<orbit>"

    def label(self) -> str:
        """``"family NAME, point K of FILE"``, for sources and messages."""
        return f"family {self.family!r}, point {self.point} of {self.source}"


def _where(path: str | os.PathLike[str]) -> str:
    return f"orbit file {str(path)!r}"


def read_orbit(path: str | os.PathLike[str], *, family: str | None = None,
               point: int) -> OrbitPoint:
    """The point ``point`` of the family ``family`` of the orbits JSON ``path``
    (``family`` may be left out where the file holds one family).

    Raises
    ------
    ConfigError
        One line naming the file: it cannot be read or is not JSON, has no
        ``families``, no family of that name (the names it has are listed), no
        point of that index (the valid ones are given), or a point without a state
        of four finite numbers and a period > 0.
    """
    where = _where(path)
    data = parse_json(read_text_bounded(path, what="orbit file", expected="a JSON file"),
                      where=where)
    families = data.get("families") if isinstance(data, dict) else None
    if not isinstance(families, list) or not all(isinstance(f, dict) for f in families):
        raise ConfigError(f"{where} has no list of \"families\" (is it the --json of "
                          "spatial-pendulum orbits?)")
    names = [str(f.get("name")) for f in families]
    if family is None:
        if len(families) != 1:
            raise ConfigError(f"{where} holds {len(families)} families; choose one with "
                              f"--family: {', '.join(names) or '(none)'}")
        chosen = families[0]
    elif family in names:
        chosen = families[names.index(family)]
    else:
        raise ConfigError(f"--family: {where} has no family {family!r}; its families: "
                          f"{', '.join(names) or '(none)'}")
    name = str(chosen.get("name"))
    points = chosen.get("points")
    if not isinstance(points, list):
        raise ConfigError(f"{where}: family {name!r} has no list of \"points\"")
    if isinstance(point, bool) or not isinstance(point, int) or not 0 <= point < len(points):
        valid = f"0 to {len(points) - 1}" if points else "none"
        raise ConfigError(f"--point must be an index of the {len(points)} points of family "
                          f"{name!r} ({valid}), got {point!r}")
    rec = points[point]
    what = f"{where}: family {name!r}, point {point}"
    if not isinstance(rec, dict):
        raise ConfigError(f"{what} is not an object")
    state = rec.get("state")
    if (not isinstance(state, list) or len(state) != 4
            or not all(_finite(v) for v in state)):
        raise ConfigError(f"{what}: \"state\" must be 4 finite numbers [theta, phi, "
                          f"theta_dot, phi_dot], got {_short(state)}")
    period = _number(rec.get("period"))
    if period is None or not period > 0:
        raise ConfigError(f"{what}: \"period\" must be a finite number > 0 s, got "
                          f"{_short(rec.get('period'))}")
    energy = _number(rec.get("energy"))
    stable = rec.get("stable")
    meta = data.get("metadata")
    inputs = meta.get("inputs") if isinstance(meta, dict) else None
    config = inputs.get("config") if isinstance(inputs, dict) else None
    return OrbitPoint(name, point, tuple(float(v) for v in state),  # type: ignore[arg-type]
                      period, energy,
                      stable if isinstance(stable, bool) else None,
                      config if isinstance(config, dict) else None, str(path))


def _finite(value: Any) -> bool:
    return _number(value) is not None


def _number(value: Any) -> float | None:
    """``value`` as a float where it is a finite JSON number (not a bool), else None."""
    if isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value):
        return float(value)
    return None


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def orbit_config(cfg: RunConfig, orbit: OrbitPoint) -> RunConfig:
    """``cfg`` with the orbit's state as its initial state and its period as
    ``t_end`` (its ``output_dt`` dropped: the default, t_end / 1000, samples the
    period), its bodies, model and solver kept.

    Raises
    ------
    ConfigError
        Forces act on ``cfg``'s joints (an orbit of the free pendulum is not one of
        the forced), or the orbit file records a pendulum other than ``cfg``'s (the
        keys that differ are named).
    """
    if cfg.forces is not None and cfg.forces.acts:
        raise ConfigError(f"--orbit: {cfg.source} has forces on the joints; the orbit "
                          "belongs to the free pendulum (leave out [joints], [torque], ...)")
    _check_same_pendulum(cfg, orbit)
    data = {section: dict(body) for section, body in cfg.inputs().items()
            if section != "defaulted"}
    data["initial"] = dict(zip(("theta", "phi", "theta_dot", "phi_dot"), orbit.state,
                               strict=True))
    solver = {k: v for k, v in data.get("solver", {}).items() if k != "output_dt"}
    solver["t_end"] = orbit.period
    data["solver"] = solver
    return from_dict(data, source=f"{cfg.source} with {orbit.label()}")


def _check_same_pendulum(cfg: RunConfig, orbit: OrbitPoint) -> None:
    if orbit.config is None:
        return
    tables = {s: dict(orbit.config[s]) for s in PENDULUM_SECTIONS
              if isinstance(orbit.config.get(s), dict)}
    try:
        theirs = from_dict(tables)
    except ConfigError as exc:
        raise ConfigError(f"--orbit: {orbit.source}'s metadata does not describe a "
                          f"pendulum: {exc}") from None
    if theirs.params == cfg.params:
        return
    ours, other = cfg.inputs(), theirs.inputs()
    keys = [f"[{s}] {k}" for s in PENDULUM_SECTIONS for k in other.get(s, {})
            if ours.get(s, {}).get(k) != other[s][k]]
    raise ConfigError(f"--orbit: {orbit.source} was computed for another pendulum than "
                      f"{cfg.source} (they differ in {', '.join(keys) or 'their parameters'}); "
                      "give the configuration the orbits were computed from")
