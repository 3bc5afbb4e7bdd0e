"""The explorer's form: its fields, their defaults (the paper's case) and the
reading of what was typed.

What comes from the page is text, by section and key as in a configuration file
(``{"body1": {"mass": "1.0"}, ...}``). Every value is read as a TOML value
(:func:`toml_value`: ``1e-4``, ``2``, ``[0, 0.08, 0.08]``; never evaluated, so
``pi/3`` stays the text ``"pi/3"``), an empty field is left out (its default), and
the tables go through :func:`spatial_pendulum.io.config.from_dict`: a bad value
gets the one-line message that the same value in a file gets on the command line.

Only the sections and keys of :data:`FIELDS` are taken (a whitelist: no torque, no
file, no Newton options), each field's text at most :data:`MAX_FIELD_CHARS`
characters before it is parsed, and the request's JSON (:func:`read_form`) at most
:data:`MAX_JSON_DEPTH` levels deep before it is decoded.
"""

from __future__ import annotations

import json
import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

from spatial_pendulum.errors import ConfigError
from spatial_pendulum.integrate.solvers import SOLVERS
from spatial_pendulum.io.config import RunConfig

#: The explorer's own limits on a run (the command line has larger ones): samples
#: on the page and steps of a fixed-step method, so that a run answers in seconds.
MAX_SAMPLES = 200_001
MAX_FIXED_STEPS = 20_000_000
#: The longest run of an adaptive method [s] (its steps are unknown up front).
MAX_T_END_ADAPTIVE = 1000.0
#: The longest text of one field (a number, or the three moments of rod 2), checked
#: before it is parsed: TOML's reader recurses into nested arrays and turns digits
#: into integers, so what it reads is bounded first.
MAX_FIELD_CHARS = 200
#: The deepest JSON of a request: the form is sections of fields (2 levels).
MAX_JSON_DEPTH = 2


@dataclass(frozen=True)
class Field:
    """One field of the form: where it goes in the configuration, its label and
    unit, and the slider beside it (min, max, step), if any; ``choices`` for a
    selection; ``hint``: the placeholder of an empty field (its default)."""

    section: str
    key: str
    label: str
    unit: str = ""
    slider: tuple[float, float, float] | None = None
    choices: tuple[str, ...] = ()
    hint: str = ""

    @property
    def name(self) -> str:
        return f"{self.section}.{self.key}"


#: The form, in its order on the page.
FIELDS: tuple[Field, ...] = (
    Field("body1", "mass", "rod 1 mass", "kg", (0.05, 5.0, 0.05)),
    Field("body1", "length", "rod 1 length", "m", (0.05, 3.0, 0.05)),
    Field("body1", "com", "rod 1 centre of mass", "m", hint="length / 2"),
    Field("body1", "inertia_z", "rod 1 moment J_G1", "kg m²", hint="uniform rod"),
    Field("body2", "mass", "rod 2 mass", "kg", (0.05, 5.0, 0.05)),
    Field("body2", "length", "rod 2 length", "m", (0.05, 3.0, 0.05)),
    Field("body2", "com", "rod 2 centre of mass", "m", hint="length / 2"),
    Field("body2", "inertia", "rod 2 moments [Jx, Jy, Jz]", "kg m²", hint="uniform rod"),
    Field("model", "inertia", "inertia model", choices=("full", "paper")),
    Field("model", "g", "gravity g", "m/s²", (0.0, 20.0, 0.01)),
    Field("model", "tilt", "tilt of the fixed axis", "deg", (0.0, 180.0, 1.0)),
    Field("model", "axis_angle", "angle between the joint axes", "deg", (0.0, 180.0, 1.0)),
    Field("initial", "theta", "θ₀", "rad", (-3.2, 3.2, 0.01)),
    Field("initial", "phi", "φ₀", "rad", (-3.2, 3.2, 0.01)),
    Field("initial", "theta_dot", "dθ/dt₀", "rad/s", (-10.0, 10.0, 0.05)),
    Field("initial", "phi_dot", "dφ/dt₀", "rad/s", (-10.0, 10.0, 0.05)),
    Field("solver", "method", "method", choices=tuple(SOLVERS)),
    Field("solver", "t_end", "duration t_end", "s", (0.5, 60.0, 0.5)),
    Field("solver", "dt", "step dt (fixed-step methods)", "s"),
    Field("solver", "rtol", "rtol (adaptive methods)", hint="1e-10"),
    Field("solver", "atol", "atol (adaptive methods)", hint="1e-12"),
    Field("solver", "output_dt", "output every", "s", hint="t_end / 1000"),
)
#: The keys of each section of the form, in its order (what :func:`tables` accepts).
SECTIONS: Mapping[str, tuple[str, ...]] = MappingProxyType({
    section: tuple(f.key for f in FIELDS if f.section == section)
    for section in dict.fromkeys(f.section for f in FIELDS)})
#: The form's solver options that only some methods take.
SOLVER_OPTIONS = ("dt", "rtol", "atol")
#: Those each method of :data:`~spatial_pendulum.integrate.SOLVERS` takes (its
#: solver's options): the form sends only those, the page shows only those.
METHOD_OPTIONS: Mapping[str, tuple[str, ...]] = MappingProxyType({
    name: tuple(k for k in SOLVER_OPTIONS if k in cls.option_names())
    for name, cls in SOLVERS.items()})


def defaults() -> dict[str, dict[str, str]]:
    """The form's initial text: the paper's case as its tables are written
    (:data:`spatial_pendulum.io.cases.PAPER_CASE`), the other fields empty, and
    the tolerances of DOP853 for a switch of method."""
    from spatial_pendulum.io.cases import PAPER_CASE

    out: dict[str, dict[str, str]] = {}
    for f in FIELDS:
        value = PAPER_CASE.get(f.section, {}).get(f.key)
        if value is None and f.section == "model":
            from spatial_pendulum.io.config import MODEL_DEFAULTS

            value = MODEL_DEFAULTS[f.key]
        if value is None and f.section == "initial":
            value = 0.0
        if value is None and f.key in ("rtol", "atol"):
            value = float(f.hint)
        out.setdefault(f.section, {})[f.key] = "" if value is None else text(value)
    return out


def text(value: Any) -> str:
    """A value as the form shows it (TOML's spelling: ``1e-04`` as ``0.0001``)."""
    if isinstance(value, str):
        return value
    if isinstance(value, list | tuple):
        return "[" + ", ".join(text(v) for v in value) + "]"
    return repr(float(value)) if isinstance(value, float) else str(value)


def toml_value(raw: str) -> Any:
    """The TOML value that ``raw`` spells (a number, or an array for the moments),
    or ``raw`` itself, a string, when it spells none: never evaluated. The caller
    bounds its length (:data:`MAX_FIELD_CHARS`)."""
    if "\n" in raw or "\r" in raw:
        return raw
    try:
        parsed = tomllib.loads(f"v = {raw}")
    except ValueError:  # TOMLDecodeError, or an integer of too many digits
        return raw
    if list(parsed) != ["v"] or isinstance(parsed["v"], dict | bool):
        return raw
    return parsed["v"]


def shown(name: Any, limit: int = 40) -> str:
    """A name sent by the page, as a message quotes it: repr'd, on one line, at most
    ``limit`` characters of it."""
    text = str(name)
    if len(text) <= limit:
        return repr(text)
    return f"{text[:limit]!r}... ({len(text)} characters)"


def json_depth(text: str) -> int:
    """How deep the arrays and objects of the JSON ``text`` nest (brackets inside
    strings skipped): one pass, no recursion, whatever the text."""
    depth = deepest = 0
    in_string = escaped = False
    for c in text:
        if in_string:
            if escaped:
                escaped = False
            elif c == "\\":
                escaped = True
            elif c == '"':
                in_string = False
        elif c == '"':
            in_string = True
        elif c in "[{":
            depth += 1
            deepest = max(deepest, depth)
        elif c in "]}":
            depth -= 1
    return deepest


def read_form(body: bytes) -> Any:
    """The JSON of a request's body, decoded once its nesting is known to be at most
    :data:`MAX_JSON_DEPTH` (the decoder recurses); a one-line ConfigError otherwise."""
    expected = 'sections of fields, e.g. {"body1": {"mass": "1.0"}}'
    try:
        text = body.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"the request must be JSON ({expected}) in UTF-8, got byte "
                          f"0x{body[exc.start]:02x} at offset {exc.start}") from None
    depth = json_depth(text)
    if depth > MAX_JSON_DEPTH:
        raise ConfigError(f"the request must be JSON ({expected}): {MAX_JSON_DEPTH} levels "
                          f"deep, got {depth}")
    try:
        return json.loads(text, parse_int=float)  # no digit limit: every number is text's
    except ValueError as exc:
        raise ConfigError(f"the request must be JSON ({expected}): "
                          f"{' '.join(str(exc).split())}") from None


def tables(form: Any) -> dict[str, dict[str, Any]]:
    """The configuration tables of the form's text: only the sections and keys of
    :data:`FIELDS`, empty values left out, the others read by :func:`toml_value`
    (``method`` and ``inertia`` as text); the solver options the chosen method does
    not take are dropped (the page shows them all)."""
    if not isinstance(form, Mapping) or not all(isinstance(v, Mapping) for v in form.values()):
        raise ConfigError("the form must be sent as sections of fields, e.g. "
                          '{"body1": {"mass": "1.0"}}')
    out: dict[str, dict[str, Any]] = {}
    for section, fields in form.items():
        if section not in SECTIONS:
            raise ConfigError(f"the explorer's form has no section {shown(section)}; its "
                              f"sections are {', '.join(SECTIONS)} (torques, friction, "
                              "control and their files need spatial-pendulum simulate)")
        table: dict[str, Any] = {}
        for key, raw in fields.items():
            if key not in SECTIONS[section]:
                raise ConfigError(f"[{section}] {shown(key)} is no field of the explorer's "
                                  f"form; its fields of [{section}] are "
                                  f"{', '.join(SECTIONS[section])}")
            if not isinstance(raw, str):
                sent = json.dumps(raw, default=repr)
                raise ConfigError(f"[{section}] {key}: the form sends text (a JSON string), "
                                  f"got {sent if len(sent) <= 40 else sent[:40] + '...'}")
            raw = raw.strip()
            if len(raw) > MAX_FIELD_CHARS:
                raise ConfigError(f"[{section}] {key}: a field holds at most "
                                  f"{MAX_FIELD_CHARS} characters, got {len(raw)}")
            if raw == "":
                continue
            is_text = (section, key) in (("model", "inertia"), ("solver", "method"))
            table[key] = raw if is_text else toml_value(raw)
        out[section] = table
    solver = out.get("solver", {})
    method = solver.get("method")
    if isinstance(method, str) and method in METHOD_OPTIONS:
        for key in SOLVER_OPTIONS:
            if key not in METHOD_OPTIONS[method]:
                solver.pop(key, None)
    return out


def check_choices(tabs: Mapping[str, Mapping[str, Any]]) -> None:
    """A field with choices takes one of them. Checked after
    :func:`~spatial_pendulum.io.config.from_dict`, so that a value no file may hold
    gets the file's message (the form offers every method a file may name)."""
    for f in FIELDS:
        value = tabs.get(f.section, {}).get(f.key)
        if f.choices and value is not None and value not in f.choices:
            raise ConfigError(f"[{f.section}] {f.key}: the explorer offers "
                              f"{', '.join(f.choices)}, got {shown(value)} (use "
                              "spatial-pendulum simulate)")


def check_size(cfg: RunConfig) -> None:
    """The explorer's limits on a run (:data:`MAX_SAMPLES`,
    :data:`MAX_FIXED_STEPS`, :data:`MAX_T_END_ADAPTIVE`), one line each."""
    solver = cfg.solver
    t_end = float(solver["t_end"])
    output_dt = float(solver.get("output_dt") or t_end / 1000)
    samples = math.floor(t_end / output_dt) + 1
    if samples > MAX_SAMPLES:
        raise ConfigError(f"[solver] t_end / output_dt gives {samples} samples; the explorer "
                          f"shows at most {MAX_SAMPLES} (raise output_dt, or use "
                          "spatial-pendulum simulate)")
    if "dt" in solver:
        steps = t_end / float(solver["dt"])
        if steps > MAX_FIXED_STEPS:
            raise ConfigError(f"[solver] t_end / dt gives {steps:.3g} steps; the explorer "
                              f"runs at most {MAX_FIXED_STEPS:.0e} (raise dt, shorten t_end, "
                              "or use spatial-pendulum simulate)")
    elif t_end > MAX_T_END_ADAPTIVE:
        raise ConfigError(f"[solver] t_end = {t_end:g} s; the explorer runs at most "
                          f"{MAX_T_END_ADAPTIVE:g} s (use spatial-pendulum simulate)")


def config_from_form(form: Any) -> RunConfig:
    """The run configuration of the form: :func:`tables` through
    :func:`~spatial_pendulum.io.config.from_dict` (the checks of a file), then the
    explorer's limits. Raises ConfigError with one line."""
    from spatial_pendulum.io.config import from_dict

    tabs = tables(form)
    cfg = from_dict(tabs)
    check_choices(tabs)
    check_size(cfg)
    return cfg
