"""The digital loop (issue 24): the zero-order hold against the exact discrete
solution of a linear plant (expm), the nonlinear pendulum near upright against the
discrete linear recursion to the linearisation's order, the delay as an exact shift
of the held command, dlqr against python-control's c2d + dlqr and scipy's discrete
Riccati solution, the encoder's quantisation exact, the rate filter's ramp response
against its closed form, the loop's energy balance, the `control` command with
[control] sample_time, and the refusals at and one past each limit."""

from __future__ import annotations

import json
import math
import tomllib
from pathlib import Path

import numba as nb
import numpy as np
import pytest
import scipy.linalg

from spatial_pendulum.analysis import control as C
from spatial_pendulum.analysis import digital as D
from spatial_pendulum.cli.main import main
from spatial_pendulum.errors import ConfigError, ParameterError, SolverError
from spatial_pendulum.integrate import RHS_SIGNATURE, System
from spatial_pendulum.io.config import from_dict, load_config

ROOT = Path(__file__).resolve().parents[1]
QUBE = ROOT / "examples" / "furuta_qube_servo2.toml"
TS = 0.002  # 500 Hz


@pytest.fixture(scope="module")
def qube():
    cfg = load_config(QUBE)
    model = cfg.model()  # the [motor]: the input is the voltage
    plant = C.plant(model, "inverted")
    return cfg, model, plant


@nb.njit(RHS_SIGNATURE)
def linear_field(t, y, p, out):  # pragma: no cover - compiled
    """dx/dt = A x + B u: A row-major in p[0:16], B in p[16:20], u (held) in p[20]."""
    for i in range(4):
        s = p[16 + i] * p[20]
        for j in range(4):
            s += p[4 * i + j] * y[j]
        out[i] = s


@nb.njit(RHS_SIGNATURE)
def held_field(t, y, p, out):  # pragma: no cover - compiled
    """linear_field and a fifth component that integrates the held command."""
    linear_field(t, y[:4], p, out[:4])
    out[4] = p[20]


def linear_system(A: np.ndarray, B: np.ndarray) -> System:
    return System(linear_field, 4, np.concatenate([A.ravel(), B[:, 0], [0.0]]), name="linear")


def exact_zoh(A: np.ndarray, B: np.ndarray, ts: float) -> tuple[np.ndarray, np.ndarray]:
    """Ad = e^{A Ts}, Bd = int_0^Ts e^{A s} ds B from the exponential of the block
    matrix [[A, B], [0, 0]] Ts (Van Loan), written here, not scipy.signal's."""
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n], M[:n, n:] = A, B
    E = scipy.linalg.expm(M * ts)
    return E[:n, :n], E[:n, n:]


@pytest.mark.parametrize("delay", [0, 2])
def test_the_hold_is_exact_on_a_linear_plant(qube, delay):
    """The QUBE's linear plant in the loop with the dlqr gain: the samples are the
    discrete recursion z_{k+1} = Ad z_k + Bd u_k of the exact hold, the command
    held constant over each sample (a command that changed between samples would
    not give e^{A Ts}); with a delay of d samples the plant gets u_{k-d}."""
    _, _, plant = qube
    loop = D.DigitalLoop(TS, delay=delay * TS, substeps=64)
    ctrl = D.dlqr(plant, [1, 10, 0.1, 0.1], 0.01, loop)
    x0 = np.array([0.05, -0.02, 0.1, 0.3])
    run = D.run_loop(linear_system(plant.A, plant.B), 20, x0, 0.4, loop, ctrl.K,
                     np.zeros(4))
    Ad, Bd = exact_zoh(plant.A, plant.B, TS)
    K = ctrl.K[0]
    x, buf = x0.copy(), np.zeros(delay)
    worst = 0.0
    for k in range(run.t.size):
        u = -(K[:4] @ x + K[4:] @ buf)
        applied = buf[-1] if delay else u
        assert run.command[k] == pytest.approx(u, rel=1e-10, abs=1e-12)
        assert run.applied[k] == pytest.approx(applied, rel=1e-10, abs=1e-12)
        worst = max(worst, float(np.max(np.abs(run.y[k] - x))))
        x = Ad @ x + Bd[:, 0] * applied
        if delay:
            buf = np.concatenate([[u], buf[:-1]])
    # RK4 at h = Ts / 64 on rates below 83 1/s: h lambda < 3e-3, a local error of
    # (h lambda)^5 / 120 ~ 1e-15; measured 2.5e-15 (delay 0) and 3.7e-15
    # (delay 2), the commands to 4e-14 (of 10 V); bound 1e-12
    assert worst < 1e-12
    assert run.t[-1] == pytest.approx(0.4) and run.t.size == 201
    assert np.max(np.abs(run.y[-1])) < 0.5 * np.max(np.abs(x0))  # the loop stabilises


def test_the_command_is_held_constant_between_samples(qube):
    """The integral of the command the plant sees over [t_k, t_{k+1}) is Ts times the
    applied sample (RK4 integrates a constant exactly): the command changes only at
    the sample times, as a zero-order hold."""
    _, _, plant = qube
    loop = D.DigitalLoop(TS, 1024, 2 * TS, 0.004, substeps=5)
    ctrl = D.dlqr(plant, [1, 10, 0.1, 0.1], 0.01, loop)
    system = System(held_field, 5, np.concatenate([plant.A.ravel(), plant.B[:, 0], [0.0]]))
    run = D.run_loop(system, 20, [0.05, -0.02, 0.1, 0.3, 0.0], 0.2, loop, ctrl.K, np.zeros(4))
    assert np.ptp(run.applied) > 1.0  # the command moved
    # rounding of 5 RK4 steps of size Ts / 5 on a sum of 100 terms: 1e-15 of the sum
    np.testing.assert_allclose(np.diff(run.y[:, 4]), TS * run.applied[:-1], rtol=1e-12,
                               atol=1e-15)


def test_the_delay_shifts_the_held_command_by_whole_samples(qube):
    """applied[k] = command[k - d] exactly, and 0 before the first command arrives."""
    _, _model, plant = qube
    for d in (1, 3):
        loop = D.DigitalLoop(TS, 2048, d * TS, 0.005)
        ctrl = D.dlqr(plant, [1, 10, 0.1, 0.1], 0.01, loop)
        s = D.simulate_digital(ctrl, None, [0.0, math.pi - 0.05, 0.0, 0.0], 0.5, loop,
                               limit=10.0).samples
        assert np.all(s.applied[:d] == 0.0) and np.any(s.command[:d] != 0.0)
        np.testing.assert_array_equal(s.applied[d:], s.command[:-d])
        assert ctrl.K.shape == (1, 4 + d)


@pytest.mark.parametrize("eps", [0.02])
def test_the_pendulum_near_upright_follows_the_discrete_recursion(qube, eps):
    """The nonlinear pendulum (with its motor) in the exact-state loop from eps off
    upright against the linear recursion of the closed loop, z_{k+1} = (Ad - Bd K)
    z_k: the difference is the linearisation's remainder, here of third order in eps:
    the Furuta geometry is mirror-symmetric about the upright (theta -> -theta,
    phi - pi -> -(phi - pi), the rates with them), so the field is odd there and its
    quadratic terms vanish; halving eps divides the difference by 8 (a first-order
    error, a wrong hold or gain, would give 2)."""
    _, _model, plant = qube
    loop = D.DigitalLoop(TS, substeps=16)
    ctrl = D.dlqr(plant, [1, 10, 0.1, 0.1], 0.01, loop)
    Acl = ctrl.Ad - ctrl.Bd @ ctrl.K
    errors = []
    for e in (eps, eps / 2):
        dx = np.array([0.5 * e, e, 0.0, -e])
        s = D.simulate_digital(ctrl, None, plant.equilibrium.y + dx, 0.5, loop).samples
        z = dx.copy()
        worst = 0.0
        for k in range(s.t.size):
            worst = max(worst, float(np.max(np.abs(s.y[k, :4] - plant.equilibrium.y - z))))
            z = Acl @ z
        errors.append(worst)
    ratio = errors[0] / errors[1]
    # third order: ratio 8 (measured 8.003); second order would give 4
    assert 7.5 < ratio < 8.5, errors
    assert errors[0] < 50.0 * eps**3  # measured 26 eps^3 (2.1e-4 rad/s at eps = 0.02)


def test_dlqr_is_python_controls_and_the_discrete_riccati_solution(qube):
    """K of dlqr against python-control's own c2d (zoh) and dlqr on the plant's
    state space, and against scipy's discrete Riccati solution; the closed loop is
    inside the unit circle."""
    import control

    _, _, plant = qube
    loop = D.DigitalLoop(TS)
    ctrl = D.dlqr(plant, [1, 10, 0.1, 0.1], 0.01, loop)
    sysd = control.c2d(plant.state_space(), TS, "zoh")
    K, _, _ = control.dlqr(sysd.A, sysd.B, np.diag([1, 10, 0.1, 0.1]), 0.01)
    np.testing.assert_allclose(ctrl.K, K, rtol=1e-9)  # measured: identical
    S = scipy.linalg.solve_discrete_are(ctrl.Ad, ctrl.Bd, ctrl.Q, ctrl.R)
    Bt = ctrl.Bd.T
    np.testing.assert_allclose(ctrl.K, np.linalg.solve(ctrl.R + Bt @ S @ ctrl.Bd,
                                                       Bt @ S @ ctrl.Ad), rtol=1e-8)
    Ad, Bd = exact_zoh(plant.A, plant.B, TS)
    np.testing.assert_allclose(ctrl.Ad, Ad, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(ctrl.Bd, Bd, rtol=1e-12, atol=1e-16)
    assert ctrl.stable and np.all(np.abs(ctrl.closed_loop_eigenvalues) < 1.0)
    # the sampled LQR tends to the continuous one as Ts -> 0 (K_d = K + O(Ts
    # lambda)): measured 5.1e-4 relative at Ts = 1e-5 s
    cont = C.lqr(plant, [1, 10, 0.1, 0.1], 0.01)
    fine = D.dlqr(plant, [1, 10, 0.1, 0.1], 0.01, D.DigitalLoop(1e-5))
    np.testing.assert_allclose(fine.K, cont.K, rtol=2e-3)


def test_the_delayed_design_is_the_augmented_system(qube):
    """With d samples of delay Ad, Bd are the hold's, augmented by the commands in
    flight: z = (x, u_{k-1}, ..., u_{k-d}), x_{k+1} = Ad x + Bd u_{k-d}."""
    _, _, plant = qube
    Ad, Bd = exact_zoh(plant.A, plant.B, TS)
    A2, B2 = D.discretise(plant.A, plant.B, TS, 2)
    expect = np.zeros((6, 6))
    expect[:4, :4], expect[:4, 5] = Ad, Bd[:, 0]
    expect[5, 4] = 1.0
    np.testing.assert_allclose(A2, expect, rtol=1e-12, atol=1e-15)
    np.testing.assert_array_equal(B2[:, 0], [0, 0, 0, 0, 1, 0])
    ctrl = D.dlqr(plant, [1, 10, 0.1, 0.1], 0.01, D.DigitalLoop(TS, delay=2 * TS))
    assert ctrl.stable and ctrl.K.shape == (1, 6)


def test_the_arm_angle_is_not_wrapped_and_the_pendulum_angle_is(qube):
    """The law reads the arm's absolute angle (a rig with a cable must come back to
    its reference, not the nearest turn) and the pendulum's error wrapped to
    (-pi, pi]: at sample 0, with the whole state measured, u_0 = -k0 (theta_0 -
    ref) - k1 wrap(phi_0 - pi), from a start 4 rad round the arm and phi = -pi + 0.1
    (the upright, 0.1 rad past it, a turn below pi)."""
    _, model, _ = qube
    k = np.array([0.25, 0.5, 0.0, 0.0])  # V/rad: u_0 well inside the 10 V limit
    loop = D.DigitalLoop(TS, None, 0.0, 0.0)
    y0 = [4.0, -math.pi + 0.1, 0.0, 0.0]
    s = D.simulate_digital(k, model, y0, 4 * TS, loop).samples
    wrapped_phi = 0.1  # (-pi + 0.1) - pi + 2 pi, by hand
    assert s.command[0] == pytest.approx(-(0.25 * 4.0 + 0.5 * wrapped_phi), rel=1e-15)
    # wrapping theta too would have given -(0.25 (4 - 2 pi) + 0.05) = +0.521 V
    assert s.command[0] < 0


def test_without_a_limit_the_motors_voltage_limit_clips_the_commands(qube):
    """limit=None takes the model's own (Forces.command_limit: the motor's 10 V), so
    that the commands recorded and held are the voltages the motor gets: a gain that
    demands 40 V at sample 0 records exactly 10 V, and a limit given still rules."""
    _, model, _ = qube
    assert model.forces.command_limit == 10.0
    loop = D.DigitalLoop(TS, None, 0.0, 0.0)
    y0 = [-0.4, math.pi, 0.0, 0.0]
    s = D.simulate_digital(np.array([100.0, 0.0, 0.0, 0.0]), model, y0, 2 * TS, loop).samples
    assert s.command[0] == 10.0 and s.applied[0] == 10.0  # -100 * -0.4 = 40 V demanded
    s = D.simulate_digital(np.array([100.0, 0.0, 0.0, 0.0]), model, y0, 2 * TS, loop,
                           limit=6.0).samples
    assert s.command[0] == 6.0


@pytest.mark.parametrize("counts", [1, 1000, 2048])
def test_the_encoder_angles_are_exact_multiples_of_the_count(qube, counts):
    _, _, plant = qube
    loop = D.DigitalLoop(TS, counts, 0.0, 0.005)
    q = 2 * math.pi / counts
    s = D.simulate_digital(np.array([-1.0, 30.0, -2.0, 3.0]), plant.model,
                           [0.0, math.pi - 0.3, 1.0, 0.0], 0.3, loop, limit=10.0).samples
    n = np.round(s.measured / q)
    np.testing.assert_array_equal(s.measured, q * n)  # exactly q times an integer
    # the nearest count: within half a count of the true angle (and a few ulp)
    assert np.all(np.abs(s.measured - s.y[:, :2]) <= q / 2 * (1 + 1e-12))
    if counts == 2048:
        assert len(np.unique(s.measured[:, 1])) > 10  # the link moved over many counts


def test_the_rate_filter_on_a_ramp_is_its_closed_form(qube):
    """v_k = a (1 - alpha^k), alpha = tau / (tau + Ts), for m_k = a k Ts; tau = 0 is
    the backward difference (v_k = a from the first step); the loop's rates are the
    same filter of its measured angles, bit for bit."""
    a, tau = 3.0, 0.005
    k = np.arange(200)
    alpha = tau / (tau + TS)
    v = D.rate_filter(a * k * TS, TS, tau)
    np.testing.assert_allclose(v, a * (1 - alpha**k), rtol=1e-12, atol=1e-13)
    v0 = D.rate_filter(a * k * TS, TS, 0.0)
    np.testing.assert_allclose(v0[1:], a, rtol=1e-12)
    assert v0[0] == 0.0
    _, _, plant = qube
    loop = D.DigitalLoop(TS, 4096, 0.0, tau)
    ctrl = D.dlqr(plant, [1, 10, 0.1, 0.1], 0.01, loop)
    s = D.simulate_digital(ctrl, None, [0.0, math.pi - 0.1, 0.0, 0.0], 0.4, loop,
                           limit=10.0).samples
    for j in range(2):
        np.testing.assert_array_equal(s.rates[:, j], D.rate_filter(s.measured[:, j], TS, tau))
    # and they are not the true rates (the filter lags them)
    assert np.max(np.abs(s.rates[:, 1] - s.y[:, 3])) > 0.01


def test_a_disturbance_in_the_digital_loop_is_rejected_and_the_balance_closes(qube):
    _, _, plant = qube
    loop = D.DigitalLoop(TS, 2048, TS, 0.005)
    ctrl = D.dlqr(plant, [1, 10, 0.1, 0.1], 0.01, loop)
    run = D.simulate_digital(ctrl, None, plant.equilibrium.y, 3.0, loop, limit=10.0,
                             disturbance=(0.5, [0.0, 0.0, 0.0, 1.0])).controlled()
    assert run.events["disturbance"] == pytest.approx(0.5, rel=1e-15)
    k = round(0.5 / TS)
    assert run.y[k, 3] - run.y[k - 1, 3] > 0.9  # the kick
    assert run.time_to_upright() is not None and run.time_to_upright() < 1.5
    assert run.max_command <= 10.0
    # RK4 at h = 0.25 ms, the kick's work counted: measured 1.7e-14 J
    assert run.energy_balance_error < 1e-11


def test_the_digital_loop_is_refused_beyond_its_memory(qube):
    _, _, plant = qube
    with pytest.raises(SolverError, match=r"^the digital loop: 5e\+14 samples"):
        D.simulate_digital(np.zeros(4), plant.model, plant.equilibrium.y, 1e12,
                           D.DigitalLoop(TS))


# ------------------------------------------------------------------ refusals
@pytest.mark.parametrize(("kwargs", "ok", "message"), [
    ({"sample_time": 0.0}, {"sample_time": 5e-324}, "sample_time must be a finite number > 0 s"),
    ({"sample_time": -1.0}, None, "sample_time must be a finite number > 0 s"),
    ({"sample_time": math.inf}, None, "sample_time must be a finite number > 0 s"),
    ({"encoder_counts": 0}, {"encoder_counts": 1}, "encoder_counts must be a positive integer"),
    ({"encoder_counts": 2048.0}, None, "encoder_counts must be a positive integer"),
    ({"encoder_counts": True}, None, "encoder_counts must be a positive integer"),
    ({"delay": -5e-324}, {"delay": 0.0}, "delay must be a finite number >= 0 s"),
    ({"delay": 1.5 * TS}, {"delay": 2 * TS}, "delay must be a whole number of samples"),
    ({"delay": 101 * TS}, {"delay": 100 * TS}, "delay must be at most 100 samples"),
    ({"rate_filter": -5e-324}, {"rate_filter": 0.0}, "rate_filter must be a finite number >= 0"),
])
def test_bad_loop_values_are_refused_at_and_one_past_each_limit(kwargs, ok, message):
    base = {"sample_time": TS}
    with pytest.raises(ParameterError) as exc:
        D.DigitalLoop(**{**base, **kwargs})
    assert str(exc.value).startswith(message) and "\n" not in str(exc.value)
    if ok is not None:
        D.DigitalLoop(**{**base, **ok})


def control_data(**keys) -> dict:
    data = tomllib.loads(QUBE.read_text())
    data["control"].update(keys)
    return data


@pytest.mark.parametrize(("keys", "ok", "message"), [
    ({"sample_time": 0.0}, {"sample_time": 5e-324}, "[control] sample_time must be > 0 s"),
    ({"encoder_counts": 0}, {"encoder_counts": 1},
     "[control] encoder_counts must be a positive integer"),
    ({"encoder_counts": 2048.0}, None, "[control] encoder_counts must be a positive integer"),
    ({"delay": -5e-324}, {"delay": 0.0}, "[control] delay must be >= 0 s"),
    ({"delay": 0.003}, {"delay": 0.004}, "[control] delay must be a whole number of samples"),
    ({"delay": 0.202}, {"delay": 0.2}, "[control] delay must be at most 100 samples"),
    ({"rate_filter": -1e-3}, {"rate_filter": 0.0}, "[control] rate_filter must be >= 0 s"),
    ({"sample_time": "2 ms"}, None, "[control] sample_time must be a number"),
])
def test_bad_digital_keys_of_a_configuration_are_one_line(keys, ok, message):
    base = {"sample_time": TS}
    with pytest.raises(ConfigError) as exc:
        from_dict(control_data(**{**base, **keys}))
    assert str(exc.value).startswith(message) and "\n" not in str(exc.value)
    if ok is not None:
        cfg = from_dict(control_data(**{**base, **ok}))
        loop = D.DigitalLoop.from_settings(cfg.control)
        assert loop is not None


def test_digital_keys_need_a_sample_time_and_are_recorded():
    with pytest.raises(ConfigError, match=r"^\[control\] encoder_counts needs sample_time"):
        from_dict(control_data(encoder_counts=2048))
    cfg = from_dict(control_data(sample_time=TS, encoder_counts=2048))
    assert cfg.inputs()["control"]["encoder_counts"] == 2048
    assert {"control.delay", "control.rate_filter"} <= set(cfg.inputs()["defaulted"])
    assert D.DigitalLoop.from_settings(load_config(QUBE).control) is None
    assert "sample_time" not in load_config(QUBE).inputs()["control"]  # values unchanged


def test_the_control_command_runs_the_digital_loop(tmp_path, capsys):
    text = QUBE.read_text().replace(
        "disturbance = 1.0", "disturbance = 1.0\nsample_time = 0.002\nencoder_counts = 2048"
        "\ndelay = 0.002\nrate_filter = 0.005")
    assert "encoder_counts" in text
    cfg = tmp_path / "digital.toml"
    cfg.write_text(text)
    report = tmp_path / "c.json"
    assert main(["control", str(cfg), "--out", str(tmp_path / "o"), "--json", str(report)]) == 0
    assert "digital loop every 0.002 s (delay 1 samples): K_d = [" in capsys.readouterr().out
    r = json.loads(report.read_text())
    g = r["digital"]
    assert g["delay_samples"] == 1 and g["substeps"] == 8 and np.array(g["K_d"]).shape == (1, 5)
    assert g["stable"] and max(g["eigenvalue_magnitudes"]) < 1.0
    assert r["disturbance"]["rejected"] is True and r["disturbance"]["max_command"] <= 10.0
    assert r["disturbance"]["energy_balance_error"] < 1e-11


def test_simulate_digital_refuses_bad_arguments_in_one_line(qube):
    _, model, plant = qube
    loop = D.DigitalLoop(TS, delay=TS)
    y = plant.equilibrium.y
    cases = [
        (lambda: D.simulate_digital(np.zeros(3), model, y, 1.0, loop),
         "gain must be 4 finite numbers (or 4 + 1, the commands in flight of the delay)"),
        (lambda: D.simulate_digital(np.zeros((2, 4)), model, y, 1.0, loop),
         "the digital loop drives joint 1 alone: the gain must have one row"),
        (lambda: D.simulate_digital(np.full(4, np.nan), model, y, 1.0, loop),
         "gain must be 4 finite numbers"),
        (lambda: D.simulate_digital(np.zeros(4), None, y, 1.0, loop),
         "simulate_digital needs a model"),
        (lambda: D.simulate_digital(np.zeros(4), model, y, 0.0, loop),
         "t_end must be a finite number > 0 s, got 0.0"),
        (lambda: D.simulate_digital(np.zeros(4), model, y, 1.0, loop, reference=[0.0]),
         "reference must be 4 finite numbers"),
        (lambda: D.simulate_digital(np.zeros(4), model, y[:3], 1.0, loop),
         "the initial state must be 6 finite numbers"),
        (lambda: D.simulate_digital(np.zeros(4), model, y, 1.0, loop, disturbance=(0.5, [1.0])),
         "a disturbance adds 4 numbers to the state"),
    ]
    for call, message in cases:
        with pytest.raises(ParameterError) as exc:
            call()
        assert str(exc.value).startswith(message) and "\n" not in str(exc.value), message
    # one past: a continuous LQR's K (4 numbers) is accepted with a delay, and runs
    ctrl = C.lqr(plant, [1, 10, 0.1, 0.1], 0.01)
    run = D.simulate_digital(ctrl, None, y, 0.1, loop, limit=10.0)
    assert run.samples.t.size == 51 and np.all(run.samples.applied[:1] == 0.0)
