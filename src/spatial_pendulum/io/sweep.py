"""Sweep definitions in TOML: parsed, checked and sampled, never evaluated.

A sweep file names a base case and the values to vary over it::

    preset = "seed"              # a preset of io/cases.py, or
    config = "../paper.toml"     # a configuration file (relative to this file), or
                                 # the tables of a configuration written here;
    [solver]                     # tables written here override the base's keys
    t_end = 2.0                  # ([solver] with a method replaces the base's table)

    [sweep]
    record = ["final_state", "energy_drift", "max_abs_phi", "period", "lyapunov"]
    max_points = 1000000         # refuse more points (the command's --allow-large: run)
    chunk = 2048                 # trajectories per chunk (default: chosen by the runner)
    random = {samples = 1000, seed = 1}   # omitted: a grid
    lyapunov = {d0 = 1e-9, dt_renorm = 1.0}

    [sweep.vary]
    initial.phi = {start = 0.1, stop = 1.5, num = 50}   # grid: linspace, both ends
    model.tilt = [0.0, 10.0, 20.0]                       # grid: the values listed
    # with random = {...}: initial.phi = {low = 0.1, high = 1.5} (uniform)
    #                      body1.mass = {mean = 1.0, std = 0.01} (normal)

Any key of ``[body1]``, ``[body2]``, ``[model]`` (numbers: ``g``, ``tilt``,
``axis_angle``) and ``[initial]`` may vary; ``body2.inertia_x``, ``inertia_y``,
``inertia_z`` are the components of ``body2.inertia``. A grid is the product of its
axes, the first written varying slowest. A random sample draws ``samples`` points
with numpy's ``default_rng(seed)``, the variables in the order written. A point is
the base case with its values written in, so the defaults of the base follow them
as they would in a file (an unset ``com`` stays half the varied ``length``).

Every problem raises :class:`~spatial_pendulum.errors.ConfigError` with one line
that names the key, what was expected and what came, before anything runs.
"""

from __future__ import annotations

import hashlib
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from spatial_pendulum.errors import ConfigError
from spatial_pendulum.io.config import (
    SCHEMA,
    RunConfig,
    _bare,
    _suggest,
    check_number,
    from_dict,
    limit_of,
    read_toml,
)
from spatial_pendulum.model.forces import Forces
from spatial_pendulum.model.params import show

#: The quantities a sweep may record per point, in the order of the output.
RECORDS = ("final_state", "energy_drift", "energy_balance_error", "max_abs_theta",
           "max_abs_phi", "max_torque", "period", "lyapunov")
DEFAULT_RECORD = ("final_state", "energy_drift", "max_abs_phi")
#: The default of a sweep with forces on the joints.
DEFAULT_FORCED_RECORD = ("final_state", "energy_balance_error", "max_abs_phi", "max_torque")
#: The records that hold for the free pendulum only (its energy conserved, the exact
#: reduction, the exponent of the free field), with what a forced sweep records
#: instead; and those that need forces.
FREE_ONLY: Mapping[str, str] = {
    "energy_drift": "the torques' work and friction change the energy: record "
                    "'energy_balance_error', E(t) - E(0) - (work - dissipation)",
    "period": "the exact reduction holds for the free pendulum only",
    "lyapunov": "the exponent is computed on the free pendulum's field",
}
FORCED_ONLY: Mapping[str, str] = {
    "energy_balance_error": "the free pendulum's energy is conserved: record "
                            "'energy_drift'",
    "max_torque": "no torque acts on the free pendulum",
}
#: The sections of a configuration that put forces on the joints.
FORCE_SECTIONS = ("joints", "torque", "torque2")
#: Points refused without ``--allow-large`` unless ``[sweep] max_points`` says more.
DEFAULT_MAX_POINTS = 1_000_000
#: Points refused even with ``--allow-large`` (the sampled values alone take 8 bytes
#: each per variable, the results about 100 bytes a point).
HARD_MAX_POINTS = 2**31 - 1
SWEEP_KEYS = ("record", "max_points", "chunk", "random", "vary", "lyapunov")
RANDOM_KEYS = ("samples", "seed")
LYAPUNOV_KEYS = ("d0", "dt_renorm")
LYAPUNOV_DEFAULTS: Mapping[str, float] = {"d0": 1e-9, "dt_renorm": 1.0}
TOP_KEYS = ("preset", "config", "sweep")
#: The tables of a configuration a sweep file may write (over its base's).
BASE_SECTIONS = tuple(SCHEMA)
#: The units of a torque's numbers that a sweep may vary, by key of [torque] (the
#: components of ``gain`` and ``reference`` as ``gain[i]``, as the configuration's
#: messages name them).
_TORQUE_VARIABLES = {
    "value": "N m", "limit": "N m", "energy_gain": "s/(kg m^2)",
    "gain[0]": "N m/rad", "gain[1]": "N m/rad", "gain[2]": "N m s/rad",
    "gain[3]": "N m s/rad",
    "reference[0]": "rad", "reference[1]": "rad", "reference[2]": "rad/s",
    "reference[3]": "rad/s",
}
#: What may vary, by section, with units (angles of the geometry in degrees, as in
#: a configuration file).
VARIABLES: Mapping[str, Mapping[str, str]] = {
    "body1": {"mass": "kg", "length": "m", "com": "m", "inertia_z": "kg m^2"},
    "body2": {"mass": "kg", "length": "m", "com": "m", "inertia_x": "kg m^2",
              "inertia_y": "kg m^2", "inertia_z": "kg m^2"},
    "model": {"g": "m/s^2", "tilt": "degree", "axis_angle": "degree"},
    "initial": {"theta": "rad", "phi": "rad", "theta_dot": "rad/s", "phi_dot": "rad/s"},
    "joints": {"b1": "N m s/rad", "b2": "N m s/rad", "coulomb1": "N m", "coulomb2": "N m",
               "smoothing1": "rad/s", "smoothing2": "rad/s"},
    "torque": _TORQUE_VARIABLES,
    "torque2": _TORQUE_VARIABLES,
}
GRID_KEYS = ("start", "stop", "num")
UNIFORM_KEYS = ("low", "high")
NORMAL_KEYS = ("mean", "std")
#: A normal range's draws are taken to lie within this many std of its mean.
SIGMAS = 10


@dataclass(frozen=True)
class Variable:
    """One varied key: ``section.key``, how it is sampled and its unit.

    ``kind`` is ``"list"``, ``"linspace"``, ``"uniform"`` or ``"normal"``; ``spec``
    its numbers as written (floats; ``num`` an integer; the list as a tuple).
    """

    section: str
    key: str
    kind: str
    spec: Mapping[str, Any]

    @property
    def name(self) -> str:
        """``section.key``, as in the sweep file."""
        return f"{self.section}.{self.key}"

    @property
    def coordinate(self) -> str:
        """The name of its coordinate in the output: ``section_key`` (``gain[1]`` as
        ``gain_1``)."""
        return f"{self.section}_{self.key.replace('[', '_').rstrip(']')}"

    @property
    def force(self) -> bool:
        """Whether it is a number of the forces on the joints."""
        return self.section in FORCE_SECTIONS

    def extremes(self) -> np.ndarray:
        """Its values that the checks of a configuration see (each key's allowed
        values are an interval): a list's every value, a range's ends, a normal
        distribution's mean +- :data:`SIGMAS` std."""
        if self.kind == "list":
            return np.array(self.spec["values"], dtype=np.float64)
        if self.kind == "linspace":
            return np.array([self.spec["start"], self.spec["stop"]])
        if self.kind == "uniform":
            return np.array([self.spec["low"], self.spec["high"]])
        m, s = self.spec["mean"], self.spec["std"]
        return np.array([m - SIGMAS * s, m + SIGMAS * s])

    @property
    def unit(self) -> str:
        return VARIABLES[self.section][self.key]

    def unit_for(self, forces: Any) -> str:
        """The unit in a sweep whose base has ``forces``: [torque]'s numbers are
        those of joint 1's command, volts with a motor (``Forces.command``)."""
        if self.section == "torque" and forces is not None:
            return self.unit.replace("N m", forces.command[1])
        return self.unit

    def size(self) -> int:
        """Number of grid values (grid kinds only)."""
        if self.kind == "list":
            return len(self.spec["values"])
        return int(self.spec["num"])

    def grid_values(self) -> np.ndarray:
        if self.kind == "list":
            return np.array(self.spec["values"], dtype=np.float64)
        return np.linspace(self.spec["start"], self.spec["stop"], int(self.spec["num"]))

    def plain(self) -> dict[str, Any]:
        """The variable as plain data (for the metadata)."""
        return {"name": self.name, "kind": self.kind,
                **{k: list(v) if isinstance(v, tuple) else v for k, v in self.spec.items()}}


@dataclass(frozen=True)
class SweepDefinition:
    """A checked sweep: the base case, the varied keys and what to record.

    ``text`` is the file as read (UTF-8) and ``sha256`` the hash of its bytes, both
    stored in the output; ``base`` the tables of the base case (plain data, the
    sweep file's own tables written over those of its preset or configuration).
    """

    source: str
    text: str
    sha256: str
    base: Mapping[str, Mapping[str, Any]]
    config: RunConfig
    variables: tuple[Variable, ...]
    record: tuple[str, ...]
    max_points: int
    chunk: int | None
    samples: int | None = None
    seed: int | None = None
    lyapunov: Mapping[str, float] = field(default_factory=lambda: dict(LYAPUNOV_DEFAULTS))
    #: The folder of the sweep file, against which the base's ``[torque] file`` is read.
    base_dir: str = "."

    @property
    def forced(self) -> bool:
        """Whether the base case has forces on the joints ([joints], [torque],
        [torque2]): then every point's forces are the base's with its values."""
        return self.config.forces is not None

    @property
    def mode(self) -> str:
        """``"random"`` or ``"grid"``."""
        return "random" if self.samples is not None else "grid"

    @property
    def shape(self) -> tuple[int, ...]:
        """The grid's shape (one axis per variable), or (samples,) of a random one."""
        if self.samples is not None:
            return (self.samples,)
        return tuple(v.size() for v in self.variables)

    @property
    def n_points(self) -> int:
        return math.prod(self.shape)

    def values(self) -> np.ndarray:
        """The points, shape (n_points, n_variables), float64, in the sweep's order."""
        n = self.n_points
        if self.samples is not None:
            rng = np.random.default_rng(self.seed)
            cols = []
            for v in self.variables:
                if v.kind == "uniform":
                    cols.append(rng.uniform(v.spec["low"], v.spec["high"], size=n))
                else:
                    cols.append(rng.normal(v.spec["mean"], v.spec["std"], size=n))
            return np.ascontiguousarray(np.stack(cols, axis=1), dtype=np.float64)
        axes = [v.grid_values() for v in self.variables]
        mesh = np.meshgrid(*axes, indexing="ij")
        return np.ascontiguousarray(np.stack([m.reshape(-1) for m in mesh], axis=1),
                                    dtype=np.float64)

    def point_tables(self, values: Any) -> dict[str, dict[str, Any]]:
        """The base tables with one point's values written in (a configuration)."""
        data: dict[str, dict[str, Any]] = {s: dict(t) for s, t in self.base.items()}
        for v, x in zip(self.variables, values, strict=True):
            table = data.setdefault(v.section, {})
            if "[" in v.key:  # a component of a torque's gain or reference
                name, i = v.key[:-1].split("[")
                vector = list(table.get(name, self._torque_vector(v.section, name)))
                vector[int(i)] = float(x)
                table[name] = vector
            elif v.section == "body2" and v.key.startswith("inertia_"):
                inertia = list(table.get("inertia", _default_inertia2(table)))
                inertia["xyz".index(v.key[-1])] = float(x)
                table["inertia"] = inertia
            else:
                table[v.key] = float(x)
        return data

    def _torque_vector(self, section: str, name: str) -> tuple[float, ...]:
        """The base's torque ``gain`` or ``reference`` where its table leaves it out
        (the default the configuration filled in)."""
        forces = self.config.forces
        torque = None if forces is None else (forces.torque1 if section == "torque"
                                              else forces.torque2)
        return tuple(getattr(torque, name)) if torque is not None else (0.0,) * 4

    def point_config(self, index: int, values: np.ndarray | None = None) -> RunConfig:
        """Point ``index`` as a configuration, checked like a file."""
        vals = self.values() if values is None else values
        return from_dict(self.point_tables(vals[index]),
                         source=f"{self.source}: point {index}", base=self.base_dir)

    def plain(self) -> dict[str, Any]:
        """The definition as plain data (for the metadata and its hash)."""
        return {
            "source": self.source,
            "sha256": self.sha256,
            "base": {s: {k: list(v) if isinstance(v, tuple) else v for k, v in t.items()}
                     for s, t in self.base.items()},
            "mode": self.mode,
            "variables": [v.plain() for v in self.variables],
            "shape": list(self.shape),
            "samples": self.samples,
            "seed": self.seed,
            "record": list(self.record),
            "max_points": self.max_points,
            "lyapunov": dict(self.lyapunov),
        }


def _default_inertia2(table: Mapping[str, Any]) -> list[float]:
    """body2's inertia as a configuration file defaults it (a uniform thin rod)."""
    m, length = table.get("mass"), table.get("length")
    try:
        m, length = float(m), float(length)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return [0.0, 0.0, 0.0]
    if not (m > 0 and length > 0):
        return [0.0, 0.0, 0.0]
    j = m * length * length / 12.0
    return [0.0, j, j]


# ---------------------------------------------------------------- reading the file
def load_sweep(path: str | os.PathLike[str], *, allow_large: bool = False) -> SweepDefinition:
    """Read and check a sweep file; every problem raises :class:`ConfigError`.

    ``allow_large``: accept more points than ``[sweep] max_points`` (the command's
    ``--allow-large``).
    """
    p = Path(path)
    data, raw = read_toml(p, what="sweep file")  # bounded, checked: io/files.py
    text = raw.decode("utf-8")
    return sweep_from_dict(data, text=text, source=str(p), base_dir=p.parent,
                           allow_large=allow_large, sha256=hashlib.sha256(raw).hexdigest())


def sweep_from_dict(data: dict[str, Any], *, text: str = "", source: str = "<dict>",
                    base_dir: str | os.PathLike[str] | None = None,
                    allow_large: bool = False, sha256: str | None = None
                    ) -> SweepDefinition:
    """Build a :class:`SweepDefinition` from parsed TOML data (see :func:`load_sweep`).

    Messages are prefixed by ``source`` unless it is the default ``"<dict>"``.
    """
    try:
        return _sweep(data, text, source, Path(base_dir) if base_dir is not None
                      else Path.cwd(), allow_large,
                      sha256 or hashlib.sha256(text.encode()).hexdigest())
    except ConfigError as exc:
        if source == "<dict>":
            raise
        raise ConfigError(f"{source}: {exc}") from exc


def _table(where: str, value: Any) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise ConfigError(f"{where} must be a table of keys, got {show(value)} "
                          f"({type(value).__name__})")
    return value


def _keys(where: str, table: Mapping[str, Any], valid: tuple[str, ...]) -> None:
    for key in table:
        if key not in valid:
            raise ConfigError(f"unknown key {show(key)} in {where}{_suggest(key, valid)}")


def _integer(where: str, value: Any, *, least: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ConfigError(f"{where} must be an integer >= {least}, got {show(value)} "
                          f"({type(value).__name__})")
    if value < least:
        raise ConfigError(f"{where} must be an integer >= {least}, got {show(value)}")
    return value


def _base_tables(data: dict[str, Any], base_dir: Path) -> dict[str, dict[str, Any]]:
    """The base case's tables: the preset's or the file's, the sweep file's on top."""
    if "preset" in data and "config" in data:
        raise ConfigError("give preset = NAME or config = FILE for the base case, not both")
    tables: dict[str, dict[str, Any]] = {}
    if "preset" in data:
        from spatial_pendulum.io.cases import PRESETS, preset

        name = data["preset"]
        if not isinstance(name, str):
            raise ConfigError(f"preset must be a string (one of {', '.join(PRESETS)}), got "
                              f"{show(name)}")
        preset(name)  # an unknown name: the presets' own message
        tables = {s: {k: list(v) if isinstance(v, tuple) else v for k, v in t.items()}
                  for s, t in PRESETS[name].tables.items()}
    elif "config" in data:
        name = data["config"]
        if not isinstance(name, str) or not name or "\0" in name:
            raise ConfigError(f"config must be the name of a TOML configuration file, got "
                              f"{show(name)}")
        path = base_dir / name
        tables, _ = read_toml(path, what="config file")  # bounded, as load_config reads
        for section, body in tables.items():
            if section not in SCHEMA or not isinstance(body, dict):
                what = (f"a table [{_bare(section)}]" if isinstance(body, dict)
                        else f"a key {_bare(section)} = {show(body)}")
                raise ConfigError(f"config file {str(path)!r} has {what} at its top level; "
                                  "expected only the tables of a configuration "
                                  f"({', '.join(SCHEMA)})")
        folder = Path(name).parent
        for section in ("torque", "torque2"):  # a torque file: read from the sweep's folder
            torque = tables.get(section)
            if isinstance(torque, dict) and isinstance(torque.get("file"), str):
                torque["file"] = str(folder / torque["file"])
    for section in BASE_SECTIONS:
        if section in data:
            own = _table(f"[{section}]", data[section])
            tables.setdefault(section, {})
            if ((section == "solver" and "method" in own)
                    or (section in ("torque", "torque2") and "kind" in own)):
                tables[section] = dict(own)  # another method or kind: the base's keys go
            else:
                tables[section] = {**tables[section], **own}
    return tables


def _sweep(data: dict[str, Any], text: str, source: str, base_dir: Path,
           allow_large: bool, sha256: str) -> SweepDefinition:
    if not isinstance(data, dict):
        raise ConfigError(f"a sweep must be a table, got {type(data).__name__}")
    valid_top = (*TOP_KEYS, *BASE_SECTIONS)
    for key in data:
        if key not in valid_top:
            raise ConfigError(f"unknown section or key {_bare(str(key))}"
                              f"{_suggest(str(key), valid_top)}")
    if "sweep" not in data:
        raise ConfigError("missing table [sweep] (what to vary: [sweep.vary], what to record: "
                          "record = [...])")
    sweep = _table("[sweep]", data["sweep"])
    _keys("[sweep]", sweep, SWEEP_KEYS)
    base = _base_tables(data, base_dir)
    config = from_dict({s: dict(t) for s, t in base.items()}, source="the base case",
                       base=base_dir)
    forced = config.forces is not None
    record = _record(sweep.get("record", list(DEFAULT_FORCED_RECORD if forced
                                              else DEFAULT_RECORD)), forced)
    max_points = _integer("[sweep] max_points", sweep.get("max_points", DEFAULT_MAX_POINTS),
                          least=1)
    chunk = (_integer("[sweep] chunk", sweep["chunk"], least=1) if "chunk" in sweep
             else None)
    lyap = dict(LYAPUNOV_DEFAULTS)
    if "lyapunov" in sweep:
        given = _table("[sweep] lyapunov", sweep["lyapunov"])
        _keys("[sweep] lyapunov", given, LYAPUNOV_KEYS)
        for key, value in given.items():
            v = _value(f"[sweep] lyapunov.{key}", value)
            if not v > 0:
                raise ConfigError(f"[sweep] lyapunov.{key} must be > 0, got {v!r}")
            lyap[key] = v
        if "lyapunov" not in record:
            raise ConfigError('[sweep] lyapunov sets the Lyapunov exponent\'s options, but '
                              'record does not name "lyapunov"')
    samples = seed = None
    if "random" in sweep:
        rnd = _table("[sweep] random", sweep["random"])
        _keys("[sweep] random", rnd, RANDOM_KEYS)
        for key in RANDOM_KEYS:
            if key not in rnd:
                raise ConfigError(f"[sweep] random needs {key} (random = {{samples = N, seed "
                                  "= S}}: N points drawn with numpy's default_rng(S))")
        samples = _integer("[sweep] random.samples", rnd["samples"], least=1)
        seed = _integer("[sweep] random.seed", rnd["seed"], least=0)
    if "vary" not in sweep:
        raise ConfigError("[sweep] needs a table vary: the keys to vary, e.g. "
                          "[sweep.vary] initial.phi = {start = 0.1, stop = 1.5, num = 50}")
    variables = _variables(_table("[sweep.vary]", sweep["vary"]), random=samples is not None)
    _check_force_variables(variables, base)

    defn = SweepDefinition(source=source, text=text, sha256=sha256, base=base, config=config,
                           variables=variables, record=record, max_points=max_points,
                           chunk=chunk, samples=samples, seed=seed, lyapunov=lyap,
                           base_dir=str(base_dir))
    n = defn.n_points
    if n > HARD_MAX_POINTS:
        raise ConfigError(f"the sweep has {n} points, more than the {HARD_MAX_POINTS} any "
                          "sweep may have; split it into several")
    if n > max_points and not allow_large:
        raise ConfigError(f"the sweep has {n} points, more than [sweep] max_points = "
                          f"{max_points}; raise max_points or pass --allow-large")
    # every method of SOLVERS (config checked the name): simulate_batch runs each;
    # whether it can integrate record 'lyapunov''s two trajectories is asked of the
    # integrator itself before the run (reports.sweep.check_method)
    _check_renorm(config, lyap, record)
    _check_points(defn)
    _check_force_values(defn)
    return defn


def _check_force_variables(variables: tuple[Variable, ...],
                           base: Mapping[str, Mapping[str, Any]]) -> None:
    """Refuse a varied force key that the base's torque does not read."""
    for v in variables:
        if not v.force:
            continue
        if not any(section in base for section in FORCE_SECTIONS):
            raise ConfigError(f"[sweep.vary] {v.name} varies a force on the joints, but the "
                              "base case has none of [joints], [torque], [torque2]: add "
                              f"[{v.section}] to it")
        table = base.get(v.section, {})
        if table.get("law") == "energy" and v.key.startswith("reference[") \
                and v.key != "reference[1]":
            raise ConfigError(f"[sweep.vary] {v.name}: law 'energy' of [{v.section}] reads "
                              "reference[1] only (the upright angle); vary "
                              f'{v.section}."reference[1]"')


def _record(value: Any, forced: bool = False) -> tuple[str, ...]:
    if not isinstance(value, list) or not value:
        raise ConfigError(f"[sweep] record must be a non-empty list of names (of "
                          f"{', '.join(RECORDS)}), got {show(value)}")
    seen: list[str] = []
    for item in value:
        if not isinstance(item, str):
            raise ConfigError(f"[sweep] record must list names (of {', '.join(RECORDS)}), "
                              f"got {show(item)}")
        if item not in RECORDS:
            raise ConfigError(f"[sweep] record: unknown quantity {show(item)}"
                              f"{_suggest(item, RECORDS).replace('Valid keys', 'Quantities')}"
                              .replace("valid keys", "quantities"))
        if item in seen:
            raise ConfigError(f"[sweep] record names {item!r} twice")
        if forced and item in FREE_ONLY:
            raise ConfigError(f"[sweep] record {item!r} holds for the free pendulum only, "
                              f"but the base case has forces on the joints: "
                              f"{FREE_ONLY[item]}")
        if not forced and item in FORCED_ONLY:
            raise ConfigError(f"[sweep] record {item!r} needs forces on the joints "
                              f"([joints], [torque]): {FORCED_ONLY[item]}")
        seen.append(item)
    return tuple(r for r in RECORDS if r in seen)


def _variables(vary: dict[str, Any], *, random: bool) -> tuple[Variable, ...]:
    out: list[Variable] = []
    for section, body in vary.items():
        if section not in VARIABLES:
            raise ConfigError(f"[sweep.vary]: unknown section {_bare(str(section))}"
                              f"{_suggest(str(section), tuple(VARIABLES))}")
        if not isinstance(body, dict):
            raise ConfigError(f"[sweep.vary] {section} must be a table of keys (e.g. "
                              f"{section}.{next(iter(VARIABLES[section]))} = ...), got "
                              f"{show(body)}")
        keys = tuple(VARIABLES[section])
        for key, spec in body.items():
            if key not in keys:
                raise ConfigError(f"[sweep.vary]: unknown key {show(key)} in {section}"
                                  f"{_suggest(key, keys)}")
            out.append(_variable(section, key, spec, random=random))
    if not out:
        raise ConfigError("[sweep.vary] is empty: name at least one key to vary")
    return tuple(out)


def _variable(section: str, key: str, spec: Any, *, random: bool) -> Variable:
    where = f"[sweep.vary] {section}.{key}"
    grid_help = "a list of values or {start, stop, num}"
    random_help = "{low, high} (uniform) or {mean, std} (normal)"
    if isinstance(spec, list):
        if random:
            raise ConfigError(f"{where} is a list (a grid axis), but [sweep] random draws "
                              f"the points: give {random_help}")
        if not spec:
            raise ConfigError(f"{where} is an empty list: give at least one value")
        values = tuple(_value(f"{where}[{i}]", v, section, key) for i, v in enumerate(spec))
        return Variable(section, key, "list", {"values": values})
    if not isinstance(spec, dict):
        expected = random_help if random else grid_help
        raise ConfigError(f"{where} must be {expected}, got {show(spec)} "
                          f"({type(spec).__name__})")
    keys = set(spec)
    if keys & set(GRID_KEYS) or not keys:
        if random:
            raise ConfigError(f"{where} is a grid axis {{start, stop, num}}, but [sweep] "
                              f"random draws the points: give {random_help}")
        _keys(where, spec, GRID_KEYS)
        for k in GRID_KEYS:
            if k not in spec:
                raise ConfigError(f"{where} needs {k} (a grid axis is {{start, stop, num}})")
        start = _value(f"{where} start", spec["start"], section, key)
        stop = _value(f"{where} stop", spec["stop"], section, key)
        num = _integer(f"{where} num", spec["num"], least=1)
        _span(where, start, stop, "start, stop")
        if num > 1 and start == stop:
            raise ConfigError(f"{where} is an empty range: start = stop = {start!r} with "
                              f"num = {num}; give start != stop, or num = 1")
        return Variable(section, key, "linspace", {"start": start, "stop": stop, "num": num})
    if not random:
        raise ConfigError(f"{where} is a random range, but [sweep] has no random = "
                          "{samples = N, seed = S}: add it, or give a grid axis "
                          f"({grid_help})")
    if keys & set(UNIFORM_KEYS):
        _keys(where, spec, UNIFORM_KEYS)
        for k in UNIFORM_KEYS:
            if k not in spec:
                raise ConfigError(f"{where} needs {k} (a uniform range is {{low, high}})")
        low = _value(f"{where} low", spec["low"], section, key)
        high = _value(f"{where} high", spec["high"], section, key)
        if not low < high:
            raise ConfigError(f"{where} is an empty range: low = {low!r} must be < high = "
                              f"{high!r}")
        _span(where, low, high, "low, high")
        return Variable(section, key, "uniform", {"low": low, "high": high})
    _keys(where, spec, NORMAL_KEYS)
    for k in NORMAL_KEYS:
        if k not in spec:
            raise ConfigError(f"{where} needs {k} (a normal distribution is {{mean, std}})")
    mean = _value(f"{where} mean", spec["mean"], section, key)
    std = _value(f"{where} std", spec["std"])
    if not std > 0:
        raise ConfigError(f"{where} is an empty range: std must be > 0, got {std!r}")
    # the draws lie within 10 std of the mean (all but 1 in 1e23): a bounded key's
    # bound, and double precision, must hold that range
    limit, unit = limit_of(section, key)
    reach = abs(mean) + SIGMAS * std
    if not math.isfinite(reach) or (limit is not None and reach > limit):
        bound = (f"+-{limit:g} {unit} (the bound on angles: docs/errors.md)"
                 if limit is not None else "double precision")
        raise ConfigError(f"{where}: mean +- {SIGMAS} std = {mean!r} +- {SIGMAS * std!r} "
                          f"must lie within {bound}; give a smaller std")
    return Variable(section, key, "normal", {"mean": mean, "std": std})


def _value(where: str, value: Any, section: str = "", key: str = "") -> float:
    """A TOML number, checked as a configuration's value of ``[section] key`` is
    (:func:`~spatial_pendulum.io.config.check_number`: finite, an angle within its
    bound); the message names ``where``."""
    limit, unit = limit_of(section, key)
    return check_number(where, value, limit=limit, unit=unit)


def _span(where: str, low: float, high: float, names: str) -> None:
    """Refuse a range whose width overflows (linspace and uniform compute it)."""
    if not math.isfinite(high - low):
        raise ConfigError(f"{where}: the range {names} = {low!r}, {high!r} is wider than "
                          "double precision holds (its width overflows); give a narrower "
                          "range")


def _check_renorm(config: RunConfig, lyap: Mapping[str, float],
                  record: tuple[str, ...]) -> None:
    """A fixed step renormalises the exponent's pair at a step's end at the earliest:
    ``dt_renorm`` (at most t_end, as the runner takes it) must be >= [solver] dt."""
    from spatial_pendulum.integrate import SOLVERS

    dt = config.solver.get("dt")
    if "lyapunov" not in record or dt is None or not SOLVERS[config.solver["method"]].fixed_step:
        return
    every = min(lyap["dt_renorm"], config.solver["t_end"])
    if every < dt:
        raise ConfigError(f"[sweep] lyapunov.dt_renorm must be >= the step [solver] dt = "
                          f"{dt!r} s (the pair is renormalised at a step's end), got "
                          f"{lyap['dt_renorm']!r}")


def _check_points(defn: SweepDefinition) -> None:
    """Refuse a sweep with a point whose parameters the configuration refuses.

    The extremes of each grid axis (every corner for up to 6 axes, then the two
    ends of each axis) are checked as configurations here; all points are
    checked when the batch is built (the runner names the first bad one).
    """
    if defn.samples is not None:
        return  # random points: checked in the batch (naming the point)
    axes = [v.grid_values() for v in defn.variables]
    ends = [np.unique(np.array([a[0], a[-1]])) for a in axes]
    if len(axes) <= 6:
        mesh = np.meshgrid(*ends, indexing="ij")
        corners = np.stack([m.reshape(-1) for m in mesh], axis=1)
    else:
        mid = np.array([a[0] for a in axes])
        corners = np.array([mid] + [np.where(np.arange(len(axes)) == i, e[-1], mid)
                                    for i, e in enumerate(ends)])
    for row in corners:
        text = ", ".join(f"{v.name} = {x:g}" for v, x in zip(defn.variables, row, strict=True))
        from_dict(defn.point_tables(row), source=f"the point {text}", base=defn.base_dir)


def _check_force_values(defn: SweepDefinition) -> None:
    """Refuse a varied force value that a configuration refuses, with its message.

    The allowed values of each force key are an interval (b1 >= 0, limit > 0, ...),
    so :meth:`Variable.extremes` are checked, each written into the base alone; the
    points between them then hold, for grids and random samples alike.
    """
    for j, v in enumerate(defn.variables):
        if not v.force:
            continue
        row = np.array([u.spec["mean"] if u.kind == "normal" else float(u.extremes()[0])
                        for u in defn.variables])  # the first point, or a typical one
        for x in np.unique(v.extremes()).tolist():
            row[j] = x
            from_dict(defn.point_tables(row), source=f"the point {v.name} = {x:g}",
                      base=defn.base_dir)


def point_forces(base: Forces, variables: Sequence[tuple[str, str]],
                 values: np.ndarray) -> list[Forces]:
    """The forces of each point: ``base`` with the point's varied force values.

    ``variables`` are the (section, key) of the columns of ``values`` (m, k); a key
    of [joints] is the :class:`~spatial_pendulum.model.forces.Friction` field of its
    name, one of [torque] (joint 1) or [torque2] (joint 2) the
    :class:`~spatial_pendulum.model.forces.Torque` field (``gain[i]``: its component
    i), so that a point's forces equal those of its configuration
    (:meth:`SweepDefinition.point_config`, the tests compare them). The values were
    checked as a configuration's when the sweep was loaded; the classes check them
    again.
    """
    cols = [(j, s, k) for j, (s, k) in enumerate(variables) if s in FORCE_SECTIONS]
    if not cols:
        return [base] * values.shape[0]
    torques = {"torque": base.torque1, "torque2": base.torque2}
    out = []
    for row in values:
        friction: dict[str, float] = {}
        changes: dict[str, dict[str, Any]] = {"torque": {}, "torque2": {}}
        for j, section, key in cols:
            x = float(row[j])
            if section == "joints":
                friction[key] = x
            elif "[" in key:
                name, i = key[:-1].split("[")
                vector = list(changes[section].get(name, getattr(torques[section], name)))
                vector[int(i)] = x
                changes[section][name] = tuple(vector)
            else:
                changes[section][key] = x
        out.append(replace(base, friction=replace(base.friction, **friction),
                           torque1=replace(base.torque1, **changes["torque"]),
                           torque2=replace(base.torque2, **changes["torque2"])))
    return out
