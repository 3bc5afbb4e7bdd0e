"""The catalogue of bad inputs (docs/errors.md), library side: every entry gives
exactly the documented message, in the form "<parameter> must be <expected>, got
<value>", and a run that blows up stops with its status and time, never with
NaN-filled rows.

``CONFIG_CASES`` is shared with tests/test_cli_errors.py, which checks the same
entries through the command line; ``test_docs_list_every_message`` keeps the
documentation and the code in step.
"""

from __future__ import annotations

import errno
import math
import os
import re
from pathlib import Path

import numpy as np
import pytest

from spatial_pendulum.errors import ConfigError, ParameterError, RunFailed, SolverError
from spatial_pendulum.integrate import RK4
from spatial_pendulum.io import output
from spatial_pendulum.io.config import from_dict, load_config
from spatial_pendulum.model.forces import Forces, Friction, Torque
from spatial_pendulum.model.params import Body1, Body2, PendulumParams
from spatial_pendulum.simulation.simulate import simulate

DOCS = Path(__file__).resolve().parents[1] / "docs" / "errors.md"

BASE = {"body1": "mass = 1.0\nlength = 1.0", "body2": "mass = 1.0\nlength = 1.0"}


def toml(**sections: str | None) -> str:
    """A configuration: two 1 kg, 1 m rods, with sections replaced or added."""
    merged = {**BASE, **sections}
    return "".join(f"[{name}]\n{body}\n" for name, body in merged.items() if body is not None)


#: A [motor] section (the QUBE-Servo 2's motor).
MOTOR = "resistance = 8.4\ntorque_constant = 0.042\nback_emf_constant = 0.042\nvoltage_limit = 10.0"

#: (id, TOML text, the exact message after "<file>: ")
CONFIG_CASES: list[tuple[str, str, str]] = [
    # ---- non-numeric, non-finite, wrong types
    ("string-number", toml(body1='mass = "1.0"\nlength = 1.0'),
     "[body1] mass must be a number, got '1.0' (str); expressions are not evaluated"),
    ("expression", toml(initial='phi = "pi/3"'),
     "[initial] phi must be a number, got 'pi/3' (str); expressions are not evaluated"),
    ("nan", toml(body1="mass = nan\nlength = 1.0"),
     "[body1] mass must be finite, got nan"),
    ("inf", toml(solver="t_end = inf"),
     "[solver] t_end must be finite, got inf"),
    ("bool", toml(body2="mass = true\nlength = 1.0"),
     "[body2] mass must be a number, got True (bool); expressions are not evaluated"),
    ("table-for-number", toml(body1="mass = {value = 1.0}\nlength = 1.0"),
     "[body1] mass must be a number, got {'value': 1.0} (dict); expressions are not "
     "evaluated"),
    ("list-for-mass", toml(body1="mass = [1.0]\nlength = 1.0"),
     "[body1] mass must be a number, got [1.0] (list); expressions are not evaluated"),
    ("date", toml(solver="t_end = 2024-01-01"),
     "[solver] t_end must be a number, got datetime.date(2024, 1, 1) (date); expressions "
     "are not evaluated"),
    ("huge-int", toml(body1="mass = 1" + "0" * 400 + "\nlength = 1.0"),
     "[body1] mass must be finite, got 100000000000000000...000000000000000000 (401 digits)"),
    ("inertia-not-list", toml(body2="mass = 1.0\nlength = 1.0\ninertia = 0.1"),
     "[body2] inertia must be a list of 3 numbers [Jx, Jy, Jz], got 0.1"),
    ("inertia-two", toml(body2="mass = 1.0\nlength = 1.0\ninertia = [0.1, 0.1]"),
     "[body2] inertia must be a list of 3 numbers [Jx, Jy, Jz], got [0.1, 0.1]"),
    ("method-not-string", toml(solver="method = 4"),
     "[solver] method must be a string, got 4"),
    ("section-not-table", "body1 = 1.0\n[body2]\nmass = 1.0\nlength = 1.0\n",
     "[body1] must be a table of keys, got 1.0 (float)"),
    # ---- physical parameters
    ("mass-zero", toml(body1="mass = 0.0\nlength = 1.0"),
     "body1.mass must be > 0 kg, got 0.0"),
    ("mass-negative", toml(body2="mass = -1.0\nlength = 1.0"),
     "body2.mass must be > 0 kg, got -1.0"),
    ("length-zero", toml(body1="mass = 1.0\nlength = 0"),
     "body1.length must be > 0 m, got 0.0"),
    ("com-outside", toml(body1="mass = 1.0\nlength = 1.0\ncom = 1.5"),
     "body1.com must lie in [0, length] = [0, 1.0] m, got 1.5"),
    ("inertia-z-negative", toml(body1="mass = 1.0\nlength = 1.0\ninertia_z = -0.1"),
     "body1.inertia_z must be >= 0 kg m^2, got -0.1"),
    ("inertia-negative", toml(body2="mass = 1.0\nlength = 1.0\ninertia = [-0.01, 0.1, 0.1]"),
     "body2.inertia[0] must be >= 0 kg m^2, got -0.01"),
    ("triangle", toml(body2="mass = 1.0\nlength = 1.0\ninertia = [0.0, 0.0, 0.1]"),
     "body2.inertia = [0.0, 0.0, 0.1] breaks the triangle inequality Jx + Jy >= Jz that "
     'every rigid body satisfies; use the inertia model "paper" ([model] inertia = '
     "\"paper\") for the paper's eq. 7 moments"),
    ("inertia-model", toml(model='inertia = "exact"'),
     "[model] inertia must be \"full\" or \"paper\", got 'exact'"),
    ("g-negative", toml(model="g = -9.81"),
     "model.g must be >= 0 m/s^2, got -9.81"),
    ("tilt-range", toml(model="tilt = 200.0"),
     "model.tilt must lie in [0, 180] degrees, got 200 degrees (3.490658504 rad)"),
    ("axis-range", toml(model="axis_angle = -10.0"),
     "model.axis_angle must lie in [0, 180] degrees, got -10 degrees (-0.1745329252 rad)"),
    ("singular", toml(body1="mass = 1.0\nlength = 1.0\ncom = 0.0\ninertia_z = 0.0",
                      body2="mass = 1.0\nlength = 1.0\ncom = 0.0\ninertia = [0.0, 0.0, 0.0]"),
     "det M(phi) of the mass matrix must be > 0 at every phi, got det M = 0 at phi = 0.0 "
     "degrees: the accelerations are undefined there. Give body 1 a moment about its axis "
     "(body1.mass with com > 0, or body1.inertia_z > 0) and body 2 a moment about its joint "
     "(body2.com > 0 or inertia[2] > 0)"),
    ("overflow-default-inertia", toml(body1="mass = 1.0\nlength = 1e200"),
     "[body1] the default moment of inertia mass * length^2 / 12 must be finite, got "
     "overflow from mass = 1.0 kg, length = 1e+200 m; give it explicitly or choose other "
     "units"),
    ("overflow-mass-matrix", toml(body1="mass = 1e200\nlength = 1.0",
                                  body2="mass = 1e200\nlength = 1.0"),
     "det M(phi) of the mass matrix must lie between 2.23e-308 and 1.8e+308 "
     "(floating-point range), got overflow at phi = 0.0 degrees: choose units that keep "
     "masses and lengths nearer 1 (det M scales as mass^2 length^4)"),
    ("underflow", toml(body1="mass = 1e-200\nlength = 1e-60",
                       body2="mass = 1e-200\nlength = 1e-60"),
     "det M(phi) of the mass matrix must lie between 2.23e-308 and 1.8e+308 "
     "(floating-point range), got 0 at phi = 0.0 degrees: choose units that keep masses "
     "and lengths nearer 1 (det M scales as mass^2 length^4)"),
    # ---- solver settings
    ("t-end-zero", toml(solver="t_end = 0.0"),
     "[solver] t_end must be > 0 s, got 0.0"),
    ("t-end-negative", toml(solver="t_end = -1.0"),
     "[solver] t_end must be > 0 s, got -1.0"),
    ("dt-zero", toml(solver='method = "rk4"\ndt = 0.0'),
     "[solver] dt must be > 0 s, got 0.0"),
    ("dt-negative", toml(solver='method = "rk4"\ndt = -0.01'),
     "[solver] dt must be > 0 s, got -0.01"),
    ("dt-above-t-end", toml(solver='method = "rk4"\ndt = 20.0\nt_end = 10.0'),
     "[solver] dt must be <= t_end = 10.0 s, got 20.0"),
    ("dt-tiny", toml(solver='method = "rk4"\ndt = 1e-300'),
     "[solver] dt must be >= t_end / 1e+15 = 1e-14 s (at most 1e+15 steps), got 1e-300"),
    ("dt-missing", toml(solver='method = "rk4"'),
     "[solver] dt is required by method 'rk4' (fixed step dt)"),
    ("dt-with-dop853", toml(solver='method = "dop853"\ndt = 0.01'),
     "[solver] dt is not used by method 'dop853' (it chooses its steps); its options are "
     "rtol, atol, max_steps"),
    ("rtol-with-rk4", toml(solver='method = "rk4"\ndt = 0.01\nrtol = 1e-8'),
     "[solver] rtol is not used by method 'rk4' (fixed step dt); its options are dt"),
    ("rtol-too-small", toml(solver="rtol = 1e-16"),
     "[solver] rtol must lie in [2.22e-14, 1), got 1e-16"),
    ("rtol-too-large", toml(solver="rtol = 1.5"),
     "[solver] rtol must lie in [2.22e-14, 1), got 1.5"),
    ("atol-zero", toml(solver="atol = 0.0"),
     "[solver] atol must be > 0, got 0.0"),
    ("atol-negative", toml(solver="atol = -1e-10"),
     "[solver] atol must be > 0, got -1e-10"),
    ("output-dt-above-t-end", toml(solver="t_end = 1.0\noutput_dt = 2.0"),
     "[solver] output_dt must lie in (0, t_end = 1.0] s, got 2.0"),
    ("output-dt-too-many", toml(solver="t_end = 1000.0\noutput_dt = 1e-6"),
     "[solver] output_dt must be >= t_end / 1e+08 = 1e-05 s (at most 1e+08 samples), "
     "got 1e-06"),
    ("taylor-rtol-below", toml(solver='method = "taylor"\nrtol = 1e-17'),
     "[solver] rtol must lie in [1e-16, 1), got 1e-17"),
    ("taylor-atol-zero", toml(solver='method = "taylor"\natol = 0.0'),
     "[solver] atol must lie in [1e-16, 1), got 0.0"),
    ("method-unknown", toml(solver='method = "euler"'),
     "[solver] method must be one of rk4, dop853, midpoint, gauss4, gauss6, gauss8, vern9, "
     "taylor, got 'euler'"),
    # ---- keys
    ("misspelt-key", toml(body1="mass = 1.0\nlenght = 1.0"),
     "unknown key 'lenght' in [body1]; did you mean 'length'? Valid keys: mass, length, "
     "com, inertia_z"),
    ("misspelt-solver-key", toml(solver="rtoll = 1e-8"),
     "unknown key 'rtoll' in [solver]; did you mean 'rtol'? Valid keys: method, t_end, "
     "output_dt, dt, rtol, atol, max_steps, newton_rtol, newton_atol, max_iter"),
    ("misspelt-section", toml() + "[solvers]\nt_end = 1.0\n",
     "unknown section [solvers]; did you mean 'solver'? Valid keys: body1, body2, model, "
     "initial, solver, joints, torque, torque2, motor, control"),
    ("unknown-key", toml(model='colour = "red"'),
     "unknown key 'colour' in [model]; valid keys: inertia, g, tilt, axis_angle"),
    ("quoted-key", toml(initial='"phi\\n" = 1.0'),
     "unknown key 'phi\\n' in [initial]; did you mean 'phi'? Valid keys: theta, phi, "
     "theta_dot, phi_dot"),
    ("missing-section", "[body1]\nmass = 1.0\nlength = 1.0\n",
     "missing section [body2] (required keys: mass, length)"),
    ("missing-key", toml(body2="mass = 1.0"),
     "missing key 'length' in [body2] (required)"),
    # ---- forces on the joints and control (docs/control.md)
    ("joints-negative", toml(joints="b1 = -0.1"),
     "joints.b1 must be >= 0 N m s/rad, got -0.1"),
    ("joints-smoothing-zero", toml(joints="coulomb1 = 0.01\nsmoothing1 = 0.0"),
     "joints.smoothing1 must be > 0 rad/s, got 0.0"),
    ("joints-misspelt", toml(joints="viscous1 = 0.1"),
     "unknown key 'viscous1' in [joints]; did you mean 'coulomb1'? Valid keys: b1, b2, "
     "coulomb1, coulomb2, smoothing1, smoothing2"),
    ("torque-kind", toml(torque='kind = "spin"'),
     "[torque] kind must be one of none, constant, table, feedback, got 'spin'"),
    ("torque-value-missing", toml(torque='kind = "constant"'),
     "[torque] value is required by kind 'constant'"),
    ("torque-key-unused", toml(torque='kind = "constant"\nvalue = 0.1\nfile = "u.csv"'),
     "[torque] file is not used by kind 'constant'; its keys are value, limit"),
    ("torque-law-missing", toml(torque='kind = "feedback"'),
     "[torque] law is required by kind 'feedback' (one of state_feedback, energy, swing_up)"),
    ("torque-law", toml(torque='kind = "feedback"\nlaw = "lqr"'),
     "[torque] law must be one of state_feedback, energy, swing_up, got 'lqr'"),
    ("torque-gain-missing", toml(torque='kind = "feedback"\nlaw = "state_feedback"'),
     "[torque] gain is required by law 'state_feedback'"),
    ("torque-gain-short",
     toml(torque='kind = "feedback"\nlaw = "state_feedback"\ngain = [1.0, 2.0]'),
     "[torque] gain must be a list of 4 numbers, got [1.0, 2.0]"),
    ("torque-limit", toml(torque='kind = "constant"\nvalue = 0.1\nlimit = 0.0'),
     "[torque] limit must be > 0 N m, got 0.0"),
    ("torque-file-missing", toml(torque='kind = "table"\nfile = "missing.csv"'),
     "torque file 'missing.csv' does not exist"),
    ("torque-misspelt", toml(torque='kind = "constant"\nvalu = 0.1'),
     "unknown key 'valu' in [torque]; did you mean 'value'? Valid keys: kind, value, file, "
     "law, gain, reference, energy_gain, limit, switch_angle, pump"),
    ("forced-midpoint", toml(joints="b1 = 0.1", solver='method = "midpoint"\ndt = 0.01'),
     "[solver] method 'midpoint' integrates the pendulum in canonical coordinates (q, p), "
     "which hold only without forces, but friction or a torque acts on a joint: use method "
     "'dop853' or 'rk4'"),
    ("control-equilibrium", toml(control='equilibrium = "up"'),
     "[control] equilibrium must be one of inverted, hanging, got 'up'"),
    ("control-q", toml(control="q = [1.0, 2.0]"),
     "[control] q must be a list of 4 numbers, got [1.0, 2.0]"),
    ("control-r", toml(control="r = 0.0"),
     "[control] r must be > 0 (weight of the torque), got 0.0"),
    ("control-switch", toml(control="switch_angle = 200.0"),
     "[control] switch_angle must lie in (0, 180) degrees, got 200.0"),
    ("control-travel", toml(control="arm_travel = 0.0"),
     "[control] arm_travel must be > 0 rad (the arm's travel either way), got 0.0"),
    ("control-reference", toml(control="arm_reference = 1e7"),
     "[control] arm_reference must lie within +-1e+06 rad (the bound on angles: "
     "docs/errors.md), got 10000000.0"),
    ("torque-swing-up-pump", toml(torque='kind = "feedback"\nlaw = "swing_up"\n'
                                         'gain = [0.0, 1.0, 0.0, 0.1]\nenergy_gain = 1.0\n'
                                         'pump = [0.0, 0.01, 5.0, 0.7]'),
     "[torque] a swing-up's pump [arm inertia, pump limit, centring rate, damping] "
     "needs the arm inertia > 0 kg m^2 and the others >= 0: its arm inertia is 0.0, "
     "got [0.0, 0.01, 5.0, 0.7]"),
    ("torque-swing-up-pump-damping", toml(torque='kind = "feedback"\nlaw = "swing_up"\n'
                                                 'gain = [0.0, 1.0, 0.0, 0.1]\n'
                                                 'energy_gain = 1.0\n'
                                                 'pump = [0.001, 0.0, 5.0, -0.7]'),
     "[torque] a swing-up's pump [arm inertia, pump limit, centring rate, damping] "
     "needs the arm inertia > 0 kg m^2 and the others >= 0: its damping is -0.7, "
     "got [0.001, 0.0, 5.0, -0.7]"),
    ("motor-resistance", toml(motor=MOTOR.replace("8.4", "0.0")),
     "[motor] resistance must be > 0 ohm, got 0.0"),
    ("motor-missing", toml(motor=MOTOR.replace("\nvoltage_limit = 10.0", "")),
     "[motor] voltage_limit is required (V)"),
    ("motor-inductance", toml(motor=MOTOR + "\ninductance = 0.001"),
     "[motor] inductance must be 0 H: a motor with inductance (the current a state of its "
     "own) is not supported yet, got 0.001"),
    ("motor-torque-limit", toml(motor=MOTOR, torque='kind = "none"\nlimit = 0.05'),
     "[torque] limit is not used with [motor]: the motor's voltage is saturated at [motor] "
     "voltage_limit"),
    ("control-sample-time", toml(control="sample_time = 0.0"),
     "[control] sample_time must be > 0 s, got 0.0"),
    ("control-encoder", toml(control="sample_time = 0.002\nencoder_counts = 2048.0"),
     "[control] encoder_counts must be a positive integer (counts per revolution), got 2048.0"),
    ("control-delay", toml(control="sample_time = 0.002\ndelay = 0.003"),
     "[control] delay must be a whole number of samples of sample_time = 0.002 s, got "
     "0.003 s (1.5 samples)"),
    ("control-no-sample-time", toml(control="encoder_counts = 2048"),
     "[control] encoder_counts needs sample_time (the digital loop's sample interval, s)"),
]


@pytest.mark.parametrize("name, text, message", CONFIG_CASES, ids=[c[0] for c in CONFIG_CASES])
def test_config_catalogue(tmp_path, name, text, message):
    path = tmp_path / "run.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ConfigError) as info:
        load_config(path)
    assert str(info.value) == f"{path}: {message}"


def test_from_dict_messages_have_no_file_prefix():
    with pytest.raises(ConfigError) as info:
        from_dict({"body1": {"mass": 1.0}, "body2": {"mass": 1.0, "length": 1.0}})
    assert str(info.value) == "missing key 'length' in [body1] (required)"


# ------------------------------------------------------------------ files
#: (id, what to create at the path, exact message with {path})
FILE_CASES = [
    ("missing-file", None, "config file {path!r} does not exist"),
    ("folder", "dir", "config file {path!r} is a folder, expected a TOML file"),
    ("not-utf8", b"[body1]\nmass = 1.0 # \xe9t\xe9\n",
     "config file {path!r} must be UTF-8 text, got byte 0xe9 at offset 21"),
    ("not-toml", b"[body1\nmass = 1.0\n",
     "config file {path!r} is not valid TOML: Expected ']' at the end of a table "
     "declaration (at line 1, column 7)"),
    ("nested-too-deeply", b"a = " + b"[" * 5000 + b"]" * 5000,
     "config file {path!r} is not valid TOML: nested too deeply"),
    ("integer-too-long", b"a = 1" + b"0" * 5000,
     "config file {path!r} is not valid TOML: an integer has more than 4300 digits"),
]


def make(path: Path, content) -> None:
    if content == "dir":
        path.mkdir()
    elif content is not None:
        path.write_bytes(content)


@pytest.mark.parametrize("name, content, message", FILE_CASES, ids=[c[0] for c in FILE_CASES])
def test_file_catalogue(tmp_path, name, content, message):
    path = tmp_path / "run.toml"
    make(path, content)
    with pytest.raises(ConfigError) as info:
        load_config(path)
    assert str(info.value) == message.format(path=str(path))


def test_unreadable_file(tmp_path, monkeypatch):
    """chmod 000 does not stop root (the CI user here), so the permission error is
    injected where the loader reads; the real chmod case runs for other users."""
    path = tmp_path / "run.toml"
    path.write_text(toml(), encoding="utf-8")

    def denied(path):
        raise PermissionError(errno.EACCES, "Permission denied", str(path))

    monkeypatch.setattr("spatial_pendulum.io.files._open", denied)  # the one opener
    with pytest.raises(ConfigError) as info:
        load_config(path)
    assert str(info.value) == f"config file {str(path)!r} cannot be read: permission denied"


#: Runs a command as root without the capabilities that let root ignore file modes
#: (util-linux, in every Debian base). Staying uid 0 keeps the interpreter and the
#: package reachable wherever the checkout lies (a 0700 home or temporary folder hides
#: a venv from the user nobody); only the mode of the file is then in the way.
SETPRIV = ["setpriv", "--bounding-set=-dac_override,-dac_read_search"]


def test_unreadable_file_by_mode(tmp_path):
    """A real chmod 000, not an injected error. Root reads files whatever their mode,
    so as root (CI) the loader runs in a subprocess without CAP_DAC_OVERRIDE and
    CAP_DAC_READ_SEARCH (setpriv), which then obeys the mode like any user; as any
    other user, in this process."""
    expect = "config file {!r} cannot be read: permission denied"
    if os.geteuid() != 0:
        path = tmp_path / "run.toml"
        path.write_text(toml(), encoding="utf-8")
        path.chmod(0)
        with pytest.raises(ConfigError) as info:
            load_config(path)
        assert str(info.value) == expect.format(str(path))
        return
    import shutil
    import subprocess
    import sys
    import tempfile

    assert shutil.which("setpriv"), "setpriv (util-linux) is needed to drop root's capabilities"
    folder = Path(tempfile.mkdtemp(prefix="spatial-pendulum-mode-"))
    try:
        folder.chmod(0o755)
        path = folder / "run.toml"
        path.write_text(toml(), encoding="utf-8")
        path.chmod(0)
        code = ("import sys\n"
                "from spatial_pendulum.errors import ConfigError\n"
                "from spatial_pendulum.io.config import load_config\n"
                "try:\n"
                "    load_config(sys.argv[1])\n"
                "except ConfigError as exc:\n"
                "    print(exc)\n"
                "else:\n"
                "    print('read')\n")
        res = subprocess.run([*SETPRIV, sys.executable, "-c", code, str(path)],
                             capture_output=True, text=True, cwd=folder, check=False)
        assert res.returncode == 0, res.stderr
        assert res.stdout.strip() == expect.format(str(path))
        # the same file is readable to root: the refusal is the mode's, nothing else
        assert load_config(path).params is not None
    finally:
        shutil.rmtree(folder)


def test_path_through_a_file_cannot_be_read(tmp_path):
    """A real OSError that root meets too: a path whose folder is a file."""
    (tmp_path / "file").write_text("x")
    path = tmp_path / "file" / "run.toml"
    with pytest.raises(ConfigError) as info:
        load_config(path)
    assert str(info.value) == f"config file {str(path)!r} cannot be read: Not a directory"


# ---------------------------------------------------------------- library API
def rods(**kw) -> PendulumParams:
    return PendulumParams.uniform_rods(**{"mass1": 1.0, "length1": 1.0, "mass2": 1.0,
                                          "length2": 1.0, **kw})


B2 = Body2(1.0, 1.0, 0.5, (0.0, 0.1, 0.1))

#: (id, call, exception class, exact message)
LIBRARY_CASES = [
    ("str-mass", lambda: PendulumParams(Body1("1", 1, 0.5, 0.1), B2), ParameterError,
     "body1.mass must be a real number, got '1' (str)"),
    ("bool-mass", lambda: PendulumParams(Body1(True, 1, 0.5, 0.1), B2), ParameterError,
     "body1.mass must be a real number, got True (bool)"),
    ("nan-mass", lambda: PendulumParams(Body1(math.nan, 1, 0.5, 0.1), B2), ParameterError,
     "body1.mass must be finite, got nan"),
    ("all-problems-at-once",
     lambda: PendulumParams(Body1(0, -1, 0.5, -0.1), Body2(1, 1, 0.5, (0.1, 0.1)), g=-1.0),
     ParameterError,
     "body1.mass must be > 0 kg, got 0.0; body1.length must be > 0 m, got -1.0; "
     "body1.inertia_z must be >= 0 kg m^2, got -0.1; body2.inertia must have 3 entries "
     "[Jx, Jy, Jz], got 2: [0.1, 0.1]; model.g must be >= 0 m/s^2, got -1.0"),
    ("inertia-model", lambda: rods(inertia_model="Paper"), ParameterError,
     "model.inertia must be \"full\" or \"paper\", got 'Paper'"),
    ("tilt-radians", lambda: rods(tilt=4.0), ParameterError,
     "model.tilt must lie in [0, 180] degrees, got 229.1831181 degrees (4 rad)"),
    ("rod-overflow", lambda: rods(length1=1e200), ParameterError,
     "body1: the uniform-rod moment mass * length^2 / 12 must be finite, got overflow from "
     "mass = 1.0 kg, length = 1e+200 m: choose other units"),
    ("t-end-nan", lambda: simulate(rods(), (0, 1, 0, 0), math.nan), SolverError,
     "t_end must be finite, got nan"),
    ("t-end-str", lambda: simulate(rods(), (0, 1, 0, 0), "10"), SolverError,
     "t_end must be a real number, got '10'"),
    ("y0-short", lambda: simulate(rods(), (0, 1, 0), 1.0), SolverError,
     "y0 must be 4 numbers (theta, phi, theta_dot, phi_dot) (shape (4,)), got shape (3,)"),
    ("y0-2d", lambda: simulate(rods(), np.zeros((2, 2)), 1.0), SolverError,
     "y0 must be 4 numbers (theta, phi, theta_dot, phi_dot) (shape (4,)), got shape (2, 2)"),
    ("y0-str", lambda: simulate(rods(), (0, "1", 0, 0), 1.0), SolverError,
     "y0 must be 4 numbers (theta, phi, theta_dot, phi_dot), got [0, '1', 0, 0]"),
    ("y0-nan", lambda: simulate(rods(), (0, math.nan, 0, 0), 1.0), SolverError,
     "all components of the initial state y0 must be finite, got (0, nan, 0, 0)"),
    ("y0-huge-rates", lambda: simulate(rods(), (0, 1, 1e300, 0), 1.0), SolverError,
     "the equations of motion are not finite at the initial state y0 = [0.0, 1.0, 1e+300, "
     "0.0] (dy/dt = [1e+300, 0.0, nan, nan]): rates too large for double precision"),
    ("t-eval-decreasing", lambda: simulate(rods(), (0, 1, 0, 0), 1.0, t_eval=[0.5, 0.2]),
     SolverError, "t_eval must increase strictly within [0, t_end = 1.0], got [0.5 .. 0.2]"),
    ("t-eval-and-output-dt",
     lambda: simulate(rods(), (0, 1, 0, 0), 1.0, t_eval=[0.5], output_dt=0.1), SolverError,
     "give either t_eval or output_dt, not both"),
    ("max-steps", lambda: simulate(rods(), (0, 1, 0, 0), 1.0, max_steps=0), SolverError,
     "max_steps must be >= 1, got 0"),
    ("solver-and-dt", lambda: simulate(rods(), (0, 1, 0, 0), 1.0, solver=RK4(dt=0.01),
                                       dt=0.001), SolverError,
     "give either solver or method and its options, not both: got solver=RK4(dt=0.01) and "
     "dt=0.001 (the solver carries its method and options)"),
    ("solver-str", lambda: simulate(rods(), (0, 1, 0, 0), 1.0, solver="rk4"), SolverError,
     "solver must be a solver of integrate.SOLVERS (RK4, DOP853, ImplicitMidpoint, Gauss4, "
     "Gauss6, Gauss8, Vern9, Taylor), got 'rk4' of type str"),
    ("forced-midpoint-api",
     lambda: simulate(rods(), (0, 1, 0, 0), 1.0, method="midpoint", dt=0.01,
                      forces=Forces(Friction(b1=0.1))), SolverError,
     "method 'midpoint' integrates the pendulum in canonical coordinates (q, p), which hold "
     "only without forces, but friction or a torque acts on a joint: use method 'dop853' or "
     "'rk4'"),
    ("friction-negative", lambda: Friction(b2=-1.0), ParameterError,
     "joints.b2 must be >= 0 N m s/rad, got -1.0"),
    ("torque-limit-zero", lambda: Torque.constant(1.0, limit=0.0), ParameterError,
     "torque limit must be > 0 N m, got 0.0"),
    ("torque-table-times", lambda: Torque.table([0.0, 1.0, 1.0], [0.0, 1.0, 2.0]),
     ParameterError, "the times of a torque table must increase strictly, got t[2] = 1.0 "
     "after 1.0 s"),
]


@pytest.mark.parametrize("name, call, exc, message", LIBRARY_CASES,
                         ids=[c[0] for c in LIBRARY_CASES])
def test_library_catalogue(name, call, exc, message):
    with pytest.raises(exc) as info:
        call()
    assert str(info.value) == message


def test_paper_inertia_model_accepts_what_full_refuses():
    """(0, 0, Jz) breaks the triangle inequality, and is eq. 7 of the paper."""
    body2 = Body2(1.0, 1.0, 0.5, (0.0, 0.0, 0.1))
    with pytest.raises(ParameterError, match="triangle inequality"):
        PendulumParams(Body1(1, 1, 0.5, 0.1), body2)
    assert PendulumParams(Body1(1, 1, 0.5, 0.1), body2, inertia_model="paper")


def test_parameter_error_lists_every_problem():
    with pytest.raises(ParameterError) as info:
        PendulumParams(Body1(0, -1, 0.5, -0.1), Body2(1, 1, 0.5, (0.1, 0.1)), g=-1.0)
    assert len(info.value.problems) == 5


def test_numpy_numbers_are_numbers():
    """np.int64 and np.float32 are real numbers (they were refused as such)."""
    p = PendulumParams.uniform_rods(mass1=np.int64(1), length1=np.float32(1.0), mass2=1.0,
                                    length2=1.0)
    assert p.body1.mass == 1.0 and type(p.body1.mass) is float


def test_inertia_from_an_iterator_is_read_once():
    p = PendulumParams(Body1(1, 1, 0.5, 0.1), Body2(1, 1, 0.5, iter([0.0, 0.1, 0.1])))
    assert p.body2.inertia == (0.0, 0.1, 0.1)


def test_simulate_rejects_every_catalogue_solver_setting():
    """The [solver] checks of the config are those of simulate itself."""
    p, y0 = rods(), (0.0, 1.0, 0.0, 0.0)
    for kw, message in [
        ({"method": "rk4", "dt": 2.0}, "dt must be <= t_end = 1.0 s, got 2.0"),
        ({"method": "rk4", "dt": 0.0}, "dt must be > 0 s, got 0.0"),
        ({"rtol": 1e-16}, "rtol must lie in [2.22e-14, 1), got 1e-16"),
        ({"atol": 0.0}, "atol must be > 0, got 0.0"),
        ({"method": "euler"}, "method must be one of rk4, dop853, midpoint, gauss4, gauss6, "
                              "gauss8, vern9, taylor, got 'euler'"),
    ]:
        with pytest.raises(SolverError) as info:
            simulate(p, y0, 1.0, **kw)
        assert str(info.value) == message
    with pytest.raises(SolverError, match=re.escape("t_end must be > 0 s, got -1.0")):
        simulate(p, y0, -1.0)


# ------------------------------------------------------------------ blow-up
#: RK4 far outside its stability region: phi_dot = 50 rad/s with dt = 1 s.
BLOW_UP = dict(y0=(0.0, 3.0, 0.0, 50.0), t_end=10.0, method="rk4", dt=1.0)


def test_blow_up_stops_with_status_and_time():
    traj = simulate(rods(), BLOW_UP["y0"], BLOW_UP["t_end"], method="rk4", dt=BLOW_UP["dt"])
    assert traj.status == -1 and not traj.success
    match = re.fullmatch(
        r"The state became non-finite at t = (\S+) s \(last finite sample (\S+) s\)\.",
        traj.message)
    assert match, traj.message
    t_fail, t_last = float(match[1]), float(match[2])
    # the samples are the finite ones before the failure, on the requested grid
    assert traj.t.size > 0 and np.all(np.isfinite(traj.y))
    assert traj.t[-1] == t_last < t_fail <= t_last + BLOW_UP["dt"]
    np.testing.assert_allclose(traj.t, np.arange(traj.t.size) * BLOW_UP["t_end"] / 1000,
                               rtol=1e-12, atol=0)
    assert np.all(np.isfinite(traj.energy))


def test_blow_up_of_the_adaptive_method_is_reported_not_hidden():
    """DOP853 shrinks its steps instead of blowing up; a state whose rates overflow
    at once cannot be started at all (SolverError), never a NaN trajectory."""
    with pytest.raises(SolverError, match="not finite at the initial state"):
        simulate(rods(), (0.0, 1.0, 1e200, 1e200), 1.0)


def test_step_budget_is_a_status_with_the_time():
    traj = simulate(rods(), (0.0, 1.0, 0.0, 0.0), 10.0, max_steps=5)
    assert traj.status == -3
    assert traj.message.startswith("The step budget max_steps was exhausted at t = ")
    assert np.all(np.isfinite(traj.y)) and traj.t[-1] < 10.0


# ------------------------------------------------------------- output paths
def test_output_in_a_missing_folder_is_accepted_and_the_folders_made(tmp_path):
    out = tmp_path / "missing" / "deeper" / "run.csv"
    assert output.check_output_path(out) == out  # mkdir -p at the commit
    with output.Transaction() as tx:
        tx.path(out).write_text("x")
    assert out.read_text() == "x"


def test_output_below_a_file(tmp_path):
    (tmp_path / "file").write_text("x")
    out = tmp_path / "file" / "run.csv"
    with pytest.raises(ConfigError) as info:
        output.check_output_path(out)
    assert str(info.value) == f"--out: {str(out.parent)!r} is not a folder (for {str(out)!r})"


def test_output_folder_not_writable(tmp_path, monkeypatch):
    """Root writes everywhere, so the access check is answered 'no' here."""
    monkeypatch.setattr(output.os, "access", lambda path, mode: False)
    with pytest.raises(ConfigError) as info:
        output.check_output_path(tmp_path / "run.csv")
    assert str(info.value) == f"--out: folder {str(tmp_path)!r} is not writable"


def test_output_is_a_folder(tmp_path):
    with pytest.raises(ConfigError) as info:
        output.check_output_path(tmp_path)
    assert str(info.value) == f"--out: {str(tmp_path)!r} is a folder, expected a file name"


def test_existing_output_refused_unless_forced(tmp_path):
    out = tmp_path / "run.csv"
    out.write_text("keep me")
    with pytest.raises(ConfigError) as info:
        output.check_output_path(out)
    assert str(info.value) == f"--out: {str(out)!r} exists; pass --force to overwrite it"
    assert output.check_output_path(out, force=True) == out
    assert out.read_text() == "keep me"  # checking writes nothing


def _leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


def test_transaction_writes_all_or_nothing(tmp_path):
    with pytest.raises(RuntimeError), output.Transaction() as tx:
        tx.path(tmp_path / "a.csv").write_text("a")
        tx.path(tmp_path / "b.json").write_text("b")
        raise RuntimeError("interrupted")
    assert _leftovers(tmp_path) == []
    with output.Transaction() as tx:
        tx.path(tmp_path / "a.csv").write_text("a")
        assert _leftovers(tmp_path)[0].startswith(".sp-")  # only the temporary file
        tx.path(tmp_path / "b.json").write_text("b")
    assert _leftovers(tmp_path) == ["a.csv", "b.json"]


def test_transaction_turns_write_errors_into_run_failed(tmp_path):
    target = tmp_path / "run.csv"
    with pytest.raises(RunFailed) as info, output.Transaction() as tx:
        tmp = tx.path(target)
        raise OSError(errno.ENOSPC, "No space left on device", str(tmp))
    assert str(info.value) == (f"writing {str(target)!r} failed: No space left on device; "
                               "no output written")
    assert _leftovers(tmp_path) == []


def test_transaction_refuses_the_same_file_twice(tmp_path):
    """``--out run.json`` names the trajectory like its metadata file: the second
    would silently replace the first."""
    with pytest.raises(ConfigError) as info, output.Transaction() as tx:
        tx.path(tmp_path / "run.json")
        tx.path(tmp_path / "." / "run.json")
    assert str(info.value) == (f"output files must have distinct names, got "
                               f"{str(tmp_path / 'run.json')!r} twice (is the output named "
                               "like its metadata file, with suffix .json?)")
    assert _leftovers(tmp_path) == []


def test_atomic_path_renames_on_success_and_cleans_up_on_failure(tmp_path):
    target = tmp_path / "x.txt"
    with output.atomic_path(target) as tmp:
        tmp.write_text("done")
        assert not target.exists()
    assert target.read_text() == "done"
    with output.policy(force=True), pytest.raises(RuntimeError), \
            output.atomic_path(target) as tmp:
        tmp.write_text("half")
        raise RuntimeError
    assert target.read_text() == "done" and _leftovers(tmp_path) == ["x.txt"]
    with pytest.raises(ConfigError, match="exists; pass --force"), output.atomic_path(target):
        pass  # no force: an existing file is not replaced


# ------------------------------------------------------------------ the docs
def test_docs_list_every_message():
    """docs/errors.md quotes every catalogue message exactly (file names as run.toml)."""
    text = DOCS.read_text(encoding="utf-8")
    messages = [m for _, _, m in CONFIG_CASES] + [m for _, _, _, m in LIBRARY_CASES]
    messages += [m.format(path="run.toml") for _, _, m in FILE_CASES]
    missing = [m for m in messages if m not in text]
    assert not missing, missing


def test_model_accepts_the_read_only_rows_of_a_trajectory():
    """Trajectory arrays are read-only; Model's helpers copy instead of handing them
    to numba, which refused them with a TypeError."""
    from spatial_pendulum.model.compiled import Model

    model = Model(rods())
    traj = simulate(model, (0.0, 1.0, 0.0, 0.0), 0.1)
    row = traj.y[-1]
    assert not row.flags.writeable
    assert model.energy(row) == traj.energy[-1]
    assert model.p_theta(row) == traj.p_theta[-1]
    assert model.acceleration(row).shape == (4,) and model.jacobian(row).shape == (4, 4)
