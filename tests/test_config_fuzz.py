"""Fuzz of the configuration loader: whatever comes in, the only exception is the
documented :class:`~spatial_pendulum.errors.ConfigError` (one line, no
traceback in the CLI), and whatever is accepted is a valid run.

Inputs: arbitrary TOML-like data for :func:`config.from_dict` (random valid
configurations, the same with some values or keys replaced by anything TOML can
hold, and some things it cannot), TOML text written from such data, mutations of
a valid file, and arbitrary bytes for :func:`config.load_config`. Examples are
derandomised (a fixed, reproducible set) and the file runs in a few seconds.

Every accepted configuration is checked against physics independently of the
loader's own validation (:func:`_check_physical`): positive masses and lengths,
centres of mass on the rods, moments >= 0 and (``full``) the triangle inequality,
g >= 0, angles in [0, pi], and det M(phi) > 0 on a fine grid of phi with M from
``tests/rigid_body.py`` (numpy, from the kinematics of docs/theory.md); and
where the input data is known, every parsed value equals the written one, or the
documented default (com = length / 2, a uniform rod's moments m L^2 / 12, g =
9.81, axis_angle = 90 deg, tilt and the initial state 0). About 40 % of the
examples are accepted (58 of the 150 of from_dict's fuzz;
``test_a_good_share_of_the_fuzz_is_accepted`` requires a quarter).
"""

from __future__ import annotations

import dataclasses
import datetime as dt
import json
import math
from types import SimpleNamespace

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import rigid_body
from spatial_pendulum.errors import ConfigError
from spatial_pendulum.io.config import SCHEMA, RunConfig, from_dict, load_config
from spatial_pendulum.simulation.simulate import sampling, solver_for

FUZZ = settings(max_examples=150, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])

VALID = {
    "body1": {"mass": 1.0, "length": 1.0},
    "body2": {"mass": 1.0, "length": 1.0},
    "model": {"inertia": "full", "g": 9.81, "tilt": 0.0, "axis_angle": 90.0},
    "initial": {"theta": 0.0, "phi": 1.0, "theta_dot": 0.0, "phi_dot": 0.0},
    "solver": {"method": "dop853", "rtol": 1e-10, "atol": 1e-10, "t_end": 1.0},
}
VALID_TEXT = """\
[body1]
mass = 1.0
length = 1.0
com = 0.5
inertia_z = 0.08333333333333333

[body2]
mass = 1.0
length = 1.0
inertia = [0.0, 0.08333333333333333, 0.08333333333333333]

[model]
inertia = "full"
tilt = 0.0

[initial]
phi = 1.0471975511965976

[solver]
method = "rk4"
dt = 0.01
t_end = 1.0
"""

# values TOML can hold (tomllib gives int, float, bool, str, datetime, date, time,
# list, dict), and some it cannot (None, huge ints, tuples) for from_dict
scalars = st.one_of(
    st.integers(),
    st.integers(min_value=-(10**400), max_value=10**400),
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(-1e3, 1e3),
    st.booleans(),
    st.text(max_size=20),
    st.sampled_from(["rk4", "dop853", "midpoint", "full", "paper", "pi/3", "1.0", ""]),
    st.datetimes(),
    st.dates(),
    st.times(),
)
toml_values = st.recursive(
    scalars,
    lambda inner: st.one_of(st.lists(inner, max_size=4),
                            st.dictionaries(st.text(max_size=8), inner, max_size=3)),
    max_leaves=8,
)
anything = st.one_of(toml_values, st.none(), st.tuples(scalars, scalars, scalars),
                     st.integers(min_value=10**5000, max_value=10**5000 + 1))
all_keys = sorted({k for keys in SCHEMA.values() for k in keys})
key_names = st.one_of(st.sampled_from(all_keys), st.text(max_size=10),
                      st.sampled_from(["mas", "lenght", "rtoll", "t-end", "Mass", "dT",
                                       "ma\nss", "x" * 300]))
section_names = st.one_of(st.sampled_from(sorted(SCHEMA)), st.text(max_size=10),
                          st.sampled_from(["body", "Body1", "solve", "inital", "bo\ndy1",
                                           "y" * 300]))


@st.composite
def valid_configs(draw) -> dict:
    """A physically valid configuration: random bodies (some keys left to their
    defaults), geometry, initial state and solver; integers where TOML allows."""
    def num(lo: float, hi: float):
        return draw(st.one_of(st.floats(lo, hi), st.integers(math.ceil(lo), math.floor(hi))))

    m1, l1, m2, l2 = num(0.1, 10.0), num(0.1, 3.0), num(0.1, 10.0), num(0.1, 3.0)
    body1: dict = {"mass": m1, "length": l1}
    body2: dict = {"mass": m2, "length": l2}
    if draw(st.booleans()):
        body1["com"] = draw(st.floats(0.0, 1.0)) * l1
    if draw(st.booleans()):
        body1["inertia_z"] = draw(st.floats(0.0, 1.0)) * m1 * l1**2 / 3
    if draw(st.booleans()):
        body2["com"] = draw(st.floats(0.2, 1.0)) * l2
    model: dict = {}
    inertia = draw(st.sampled_from(["full", "paper", None]))
    if inertia is not None:
        model["inertia"] = inertia
    if draw(st.booleans()):
        jx, jy = (draw(st.floats(0.0, 1.0)) * m2 * l2**2 / 3 for _ in range(2))
        jz = abs(jx - jy) + draw(st.floats(0.0, 1.0)) * (jx + jy - abs(jx - jy))
        if inertia == "paper":  # eq. 7's moments need no triangle inequality
            jz = draw(st.floats(0.0, 1.0)) * m2 * l2**2 / 3
        body2["inertia"] = [jx, jy, jz]
    for key, lo, hi in (("g", 0.0, 20.0), ("tilt", 0.0, 180.0), ("axis_angle", 0.0, 180.0)):
        if draw(st.booleans()):
            model[key] = num(lo, hi)
    initial = {k: num(-10.0, 10.0) for k in STATE_KEYS if draw(st.booleans())}
    method = draw(st.sampled_from(["dop853", "rk4", "midpoint"]))
    solver: dict = {"method": method, "t_end": num(0.1, 20.0)}
    if method == "dop853" and draw(st.booleans()):
        solver["rtol"] = solver["atol"] = 10.0 ** draw(st.integers(-12, -6))
    elif method != "dop853":
        solver["dt"] = draw(st.sampled_from([1e-3, 0.005, 0.01]))
    data = {"body1": body1, "body2": body2, "model": model, "initial": initial,
            "solver": solver}
    for section in ("model", "initial"):  # an empty section, or none at all
        if not data[section] and draw(st.booleans()):
            del data[section]
    return data


STATE_KEYS = ("theta", "phi", "theta_dot", "phi_dot")


@st.composite
def near_valid(draw) -> dict:
    """A valid configuration (:func:`valid_configs`, or the fixed one) with a few
    entries replaced, added or removed; none in a third of the examples."""
    base = draw(st.one_of(valid_configs(), st.just(VALID)))
    data = json.loads(json.dumps(base))
    data.setdefault("model", {})
    data.setdefault("initial", {})
    for _ in range(draw(st.integers(0, 3))):
        action = draw(st.sampled_from(["replace", "add", "drop", "section"]))
        section = draw(st.sampled_from(sorted(data)))
        if action == "replace" and isinstance(data[section], dict) and data[section]:
            key = draw(st.sampled_from(sorted(data[section])))
            data[section][key] = draw(anything)
        elif action == "add" and isinstance(data[section], dict):
            data[section][draw(key_names)] = draw(anything)
        elif action == "drop" and isinstance(data[section], dict) and data[section]:
            del data[section][draw(st.sampled_from(sorted(data[section])))]
        else:
            data[draw(section_names)] = draw(anything)
    return data


arbitrary_data = st.one_of(
    valid_configs(),
    near_valid(),
    st.dictionaries(section_names, st.dictionaries(key_names, anything, max_size=5),
                    max_size=6),
    st.dictionaries(st.one_of(section_names, st.integers()), anything, max_size=4),
    anything,
)


#: the fuzz's tally: how many examples ran, how many were accepted
TALLY = {"examples": 0, "accepted": 0}
#: the loader's triangle tolerance, as documented (params.TRIANGLE_RTOL)
TRIANGLE_RTOL = 1e-9


def _check_physical(par) -> None:
    """The parameters ``par`` (a PendulumParams, or anything with its attributes)
    describe real bodies (see the module docstring), checked here without the
    package's validation."""
    b1, b2 = par.body1, par.body2
    for name, v in (("body1.mass", b1.mass), ("body2.mass", b2.mass),
                    ("body1.length", b1.length), ("body2.length", b2.length)):
        assert math.isfinite(v) and v > 0, (name, v)
    assert 0 <= b1.com <= b1.length, (b1.com, b1.length)
    assert 0 <= b2.com <= b2.length, (b2.com, b2.length)
    assert math.isfinite(b1.inertia_z) and b1.inertia_z >= 0, b1.inertia_z
    jx, jy, jz = b2.inertia
    assert all(math.isfinite(j) and j >= 0 for j in (jx, jy, jz)), b2.inertia
    assert par.inertia_model in ("full", "paper")
    if par.inertia_model == "full":  # J_x + J_y - J_z = 2 int x_3^2 dm >= 0, cyclic
        for a, b, c in ((jx, jy, jz), (jy, jz, jx), (jz, jx, jy)):
            assert a + b >= c * (1 - TRIANGLE_RTOL), b2.inertia
        assert par.effective_inertia2 == (jx, jy, jz)
    else:  # eq. 7: J_x2 = J_y2 = 0, J_z2 kept
        assert par.effective_inertia2 == (0.0, 0.0, jz)
    assert math.isfinite(par.g) and par.g >= 0, par.g
    assert 0 <= par.tilt <= math.pi and 0 <= par.axis_angle <= math.pi
    # det M(phi) > 0 for every phi (M depends on phi only): a fine grid, M from
    # the independent rigid-body kinematics
    for phi in np.linspace(-math.pi, math.pi, 361):
        m = rigid_body.mass_matrix(phi, b1.mass, b1.length, b1.com, b1.inertia_z, b2.mass,
                                   b2.com, par.effective_inertia2, par.axis_angle)
        assert m[0, 0] > 0 and m[1, 1] > 0 and m[0, 0] * m[1, 1] - m[0, 1] ** 2 > 0, (phi, m)


def _check_values(cfg: RunConfig, data: dict) -> None:
    """Every written value is the parsed one; every omitted one its documented default."""
    b1, b2, par = cfg.params.body1, cfg.params.body2, cfg.params

    def given(section: str, key: str, default):
        return data.get(section, {}).get(key, default)

    m1, l1 = float(data["body1"]["mass"]), float(data["body1"]["length"])
    m2, l2 = float(data["body2"]["mass"]), float(data["body2"]["length"])
    assert (b1.mass, b1.length, b2.mass, b2.length) == (m1, l1, m2, l2)
    assert b1.com == float(given("body1", "com", l1 / 2))
    assert b1.inertia_z == float(given("body1", "inertia_z", m1 * l1 * l1 / 12))
    assert b2.com == float(given("body2", "com", l2 / 2))
    rod = m2 * l2 * l2 / 12
    assert b2.inertia == tuple(float(j) for j in given("body2", "inertia", (0.0, rod, rod)))
    assert par.inertia_model == given("model", "inertia", "full")
    assert par.g == float(given("model", "g", 9.81))
    assert par.tilt == math.radians(given("model", "tilt", 0.0))
    assert par.axis_angle == math.radians(given("model", "axis_angle", 90.0))
    assert cfg.y0 == tuple(float(given("initial", k, 0.0)) for k in STATE_KEYS)
    solver = data.get("solver", {})
    assert cfg.solver["method"] == solver.get("method", "dop853")
    assert cfg.solver["t_end"] == float(solver.get("t_end", 10.0))
    for key, v in solver.items():
        if key != "method":
            assert cfg.solver[key] == v, (key, cfg.solver[key], v)


def _check_accepted(cfg: RunConfig, data: dict | None = None) -> None:
    """An accepted configuration is a valid run: physical parameters, finite state,
    solver settings that simulate accepts, and (where known) the written values."""
    assert isinstance(cfg, RunConfig)
    _check_physical(cfg.params)
    if data is not None:
        _check_values(cfg, data)
    assert len(cfg.y0) == 4 and all(math.isfinite(v) for v in cfg.y0)
    kw = cfg.simulate_kwargs()
    method, t_end, output_dt = kw.pop("method"), kw.pop("t_end"), kw.pop("output_dt", None)
    sampling(t_end, output_dt, grid=False)
    solver_for(method, t_end, **kw)  # raises SolverError for anything simulate refuses


def _only_config_errors(fn, arg, data: dict | None = None) -> None:
    TALLY["examples"] += 1
    try:
        cfg = fn(arg)
    except ConfigError as exc:
        message = str(exc)
        assert message and "\n" not in message, message  # one line for the CLI
        assert len(message) < 2000, message[:200]
        return
    TALLY["accepted"] += 1
    _check_accepted(cfg, data)


@FUZZ
@given(data=arbitrary_data)
def test_from_dict_raises_only_config_errors(data):
    _only_config_errors(from_dict, data, data if isinstance(data, dict) else None)


# ------------------------------------------------------------------ TOML text
def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v) if abs(v) < 10**4000 else "1" + "0" * 4400  # beyond tomllib's limit
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) \
            else repr(v)
    if isinstance(v, str):
        return json.dumps(v)  # JSON's escapes are TOML basic-string escapes
    if isinstance(v, dt.datetime | dt.date | dt.time):
        return v.isoformat()
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(str(k))} = {_toml_value(x)}"
                               for k, x in v.items()) + "}"
    return '"none"'


def _toml_text(data: dict) -> str:
    lines = []
    for section, body in data.items():
        if isinstance(body, dict):
            lines.append(f"[{json.dumps(str(section))}]")
            lines += [f"{json.dumps(str(k))} = {_toml_value(v)}" for k, v in body.items()]
        else:
            lines.insert(0, f"{json.dumps(str(section))} = {_toml_value(body)}")
    return "\n".join(lines) + "\n"


@FUZZ
@given(data=near_valid())
def test_load_config_of_written_toml_raises_only_config_errors(tmp_path_factory, data):
    path = tmp_path_factory.mktemp("fuzz") / "run.toml"
    path.write_text(_toml_text(data), encoding="utf-8")
    _only_config_errors(load_config, path, data)


@FUZZ
@given(edits=st.lists(st.tuples(st.integers(0, len(VALID_TEXT)),
                                st.integers(0, 8),
                                st.text(max_size=6)), min_size=1, max_size=4))
def test_load_config_of_mutated_toml_raises_only_config_errors(tmp_path_factory, edits):
    text = VALID_TEXT
    for pos, cut, insert in edits:
        text = text[:pos] + insert + text[pos + cut:]
    path = tmp_path_factory.mktemp("fuzz") / "run.toml"
    path.write_text(text, encoding="utf-8")
    _only_config_errors(load_config, path)


@FUZZ
@given(raw=st.one_of(st.binary(max_size=300),
                     st.binary(max_size=40).map(lambda b: VALID_TEXT.encode() + b)))
def test_load_config_of_arbitrary_bytes_raises_only_config_errors(tmp_path_factory, raw):
    path = tmp_path_factory.mktemp("fuzz") / "run.toml"
    path.write_bytes(raw)
    _only_config_errors(load_config, path)


@FUZZ
@given(data=valid_configs())
def test_valid_configurations_are_accepted_as_written(data):
    """Every valid configuration is accepted (the loader refuses nothing real)
    and reads back as written."""
    _check_accepted(from_dict(data), data)


def test_a_good_share_of_the_fuzz_is_accepted():
    """The fuzz of from_dict exercises the accepting path too: at least a quarter
    of its examples pass (measured: 58 of 150), each checked for physics."""
    TALLY.update(examples=0, accepted=0)
    test_from_dict_raises_only_config_errors()
    assert TALLY["examples"] >= 100
    assert TALLY["accepted"] >= 0.25 * TALLY["examples"], TALLY


def test_the_physics_check_refuses_what_the_loader_must_refuse():
    """_check_physical is not vacuous: parameters the loader must refuse, built
    past its validation, fail it: a zero mass, a com beyond the rod, moments that
    break the triangle inequality, a singular M (point mass on the joint axis of
    a body without moments), a negative g, an angle beyond pi."""
    good = from_dict(VALID).params

    def fake(**changes):
        attrs = {"body1": good.body1, "body2": good.body2, "g": good.g, "tilt": good.tilt,
                 "axis_angle": good.axis_angle, "inertia_model": good.inertia_model}
        attrs.update(changes)
        jx, jy, jz = attrs["body2"].inertia
        attrs["effective_inertia2"] = ((0.0, 0.0, jz) if attrs["inertia_model"] == "paper"
                                       else (jx, jy, jz))
        return SimpleNamespace(**attrs)

    _check_physical(fake())  # the unchanged parameters pass
    rigid = dataclasses.replace
    for bad in (fake(body1=rigid(good.body1, mass=0.0)),
                fake(body1=rigid(good.body1, com=1.5)),
                fake(body2=rigid(good.body2, inertia=(0.0, 0.01, 0.05))),
                fake(body2=rigid(good.body2, inertia=(0.0, 0.0, 0.0), com=0.0),
                     inertia_model="paper"),
                fake(g=-0.5), fake(tilt=4.0)):
        try:
            _check_physical(bad)
        except AssertionError:
            continue
        raise AssertionError(f"accepted {bad}")


def test_the_valid_examples_are_accepted(tmp_path):
    """The fuzz starts from configurations that pass: its failures are real."""
    _check_accepted(from_dict(VALID), VALID)
    path = tmp_path / "run.toml"
    path.write_text(VALID_TEXT, encoding="utf-8")
    _check_accepted(load_config(path))
    path.write_text(_toml_text(VALID), encoding="utf-8")
    assert load_config(path).inputs() == from_dict(VALID).inputs()


def test_deep_nesting_and_huge_integers_are_config_errors(tmp_path):
    """tomllib itself raises RecursionError and ValueError (not TOMLDecodeError) on
    these; the loader turns both into ConfigError."""
    path = tmp_path / "run.toml"
    for text in ("a = " + "[" * 5000 + "]" * 5000, "a = 1" + "0" * 5000):
        path.write_text(text, encoding="utf-8")
        try:
            load_config(path)
        except ConfigError as exc:
            assert "is not valid TOML" in str(exc)
        else:
            raise AssertionError("accepted")
