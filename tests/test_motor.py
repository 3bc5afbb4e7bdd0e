"""The DC motor on joint 1 (issue 24): the torque k_t (V - k_e theta_dot) / R with the
voltage saturated, against the hand formula in the compiled field; the energy balance
of a motor-driven run with the motor's terms (the electrical energy in, the resistive
loss); the plant's A and B with the voltage as input against finite differences of the
compiled field and the hand expressions; [motor] in a configuration, round trip and
refusals."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from spatial_pendulum.analysis import control as C
from spatial_pendulum.errors import ConfigError, ParameterError
from spatial_pendulum.integrate import DOP853, Integrator
from spatial_pendulum.io.config import from_dict, load_config
from spatial_pendulum.model import forces as F
from spatial_pendulum.model.compiled import Model, evaluate_invariants
from spatial_pendulum.model.motor import Motor

ROOT = Path(__file__).resolve().parents[1]
QUBE = ROOT / "examples" / "furuta_qube_servo2.toml"
#: A motor whose constants differ (k_t != k_e), so that the balance's factor
#: c = k_t / k_e is tested, on a pendulum with friction too.
MOTOR = Motor(resistance=2.5, torque_constant=0.3, back_emf_constant=0.2, voltage_limit=6.0)
FRICTION = F.Friction(b1=0.01, b2=0.02)


def hand_torque(m: Motor, v: float, w: float) -> float:
    """tau = k_t (sat(V) - k_e w) / R, written out."""
    v = max(-m.voltage_limit, min(m.voltage_limit, v))
    return m.torque_constant * (v - m.back_emf_constant * w) / m.resistance


@pytest.mark.parametrize(("v", "w"), [(0.0, 0.0), (3.0, 0.0), (3.0, 7.5), (-2.0, -11.0),
                                      (6.0, 4.0), (9.0, 4.0), (-50.0, 1.0)],
                         ids=["rest", "stall", "driven", "reverse", "at limit",
                              "past limit", "far past"])
def test_the_motor_torque_in_the_field_is_the_hand_formula(asym_params, v, w):
    """The forced field with the motor at voltage v is the field with the constant
    torque of the hand formula (same accelerations, to rounding); its balance rates
    are c V i and friction + c R i^2 (c = k_t / k_e)."""
    y = np.array([0.3, 1.1, w, -0.7, 0.0, 0.0])
    with_motor = Model(asym_params, F.Forces(FRICTION, F.Torque.constant(v),
                                             motor=MOTOR)).forced_system()
    tau = hand_torque(MOTOR, v, w)
    as_torque = Model(asym_params, F.Forces(FRICTION, F.Torque.constant(tau))).forced_system()
    a, b = with_motor(0.0, y), as_torque(0.0, y)
    # the same torque reaches the same equations: a few ulp of the accelerations
    np.testing.assert_allclose(a[:4], b[:4], rtol=1e-13, atol=1e-13)
    vs = max(-6.0, min(6.0, v))
    i = (vs - 0.2 * w) / 2.5
    c = 0.3 / 0.2
    assert a[4] == pytest.approx(c * vs * i, rel=1e-14, abs=1e-300)
    friction_power = 0.01 * w * w + 0.02 * 0.7 * 0.7
    assert a[5] == pytest.approx(friction_power + c * 2.5 * i * i, rel=1e-14)
    # W' - D' is the mechanical power of the joints' torques: tau w - friction
    assert a[4] - a[5] == pytest.approx(tau * w - friction_power, rel=1e-12, abs=1e-14)
    # the reported torque and command at that state
    got = F.evaluate_torques(with_motor_forces := F.Forces(FRICTION, F.Torque.constant(v),
                                                           motor=MOTOR),
                             np.zeros(1), y[None, :], with_motor.p)
    assert got[0, 0] == pytest.approx(tau, rel=1e-15, abs=1e-300)
    assert F.evaluate_commands(with_motor_forces, np.zeros(1), y[None, :],
                               with_motor.p)[0, 0] == vs


def test_a_motor_without_command_is_the_back_emf_damping(asym_params):
    """No voltage: the torque -k_t k_e w / R, a viscous friction; and the model is
    forced (the motor acts) with p_theta not conserved."""
    y = np.array([0.0, 2.0, 3.0, 1.0, 0.0, 0.0])
    model = Model(asym_params, F.Forces(motor=MOTOR))
    assert model.forced and not model.p_theta_conserved
    viscous = Model(asym_params, F.Forces(F.Friction(b1=MOTOR.damping))).forced_system()
    np.testing.assert_allclose(model.forced_system()(0.0, y)[:4], viscous(0.0, y)[:4],
                               rtol=1e-13, atol=1e-13)


def test_the_energy_balance_of_a_motor_driven_run_closes(asym_params):
    """E - E0 = W - D over a run driven by a voltage table that saturates, with the
    motor's terms: W the (scaled) electrical energy c int V i dt, D friction plus
    c int R i^2 dt. Checked two ways: the integrated balance to DOP853's tolerance,
    and W and D against quadratures of the sampled rates (independent of the
    integration of the extra components)."""
    table = F.Torque.table([0.0, 0.5, 1.0, 2.0], [0.0, 9.0, -9.0, 2.0])
    forces = F.Forces(FRICTION, table, motor=MOTOR)
    system = Model(asym_params, forces).forced_system()
    t = np.linspace(0.0, 2.0, 8001)
    run = Integrator(system, DOP853(rtol=1e-12, atol=1e-12), [0.0, 0.4, 0.0, 0.0, 0.0, 0.0],
                     2.0, saveat=t)
    run.advance()
    sol = run.solution()
    assert sol.success
    Y = np.asarray(sol.y)
    E = evaluate_invariants(np.ascontiguousarray(Y[:, :4]), np.array(asym_params.vector))[0]
    residual = (E - E[0]) - (Y[:, 4] - Y[:, 5])
    scale = max(np.abs(Y[:, 4]).max(), np.abs(E - E[0]).max())
    assert scale > 1.0  # the motor did work (measured: W = 20.6 J, D = 19.7 J)
    # measured 4.2e-12 J on a scale of 20.6 J (2e-13); bound 50 rtol scale (1e-9 J)
    assert np.abs(residual).max() < 50e-12 * scale
    V = F.evaluate_commands(forces, t, Y, system.p)[:, 0]
    assert V.max() == 6.0 and V.min() == -6.0  # the table saturates at the limit
    i = (V - 0.2 * Y[:, 2]) / 2.5
    c = 0.3 / 0.2
    # the trapezoidal rule on 8000 intervals (h = 2.5e-4 s): measured 2.0e-6 J for
    # both; bound 1e-6 of the scale (2e-5 J)
    W = np.concatenate([[0.0], np.cumsum(np.diff(t) * 0.5 * (c * V * i)[1:] +
                                         np.diff(t) * 0.5 * (c * V * i)[:-1])])
    loss = c * 2.5 * i * i + 0.01 * Y[:, 2] ** 2 + 0.02 * Y[:, 3] ** 2
    D = np.concatenate([[0.0], np.cumsum(np.diff(t) * 0.5 * (loss[1:] + loss[:-1]))])
    np.testing.assert_allclose(Y[:, 4], W, rtol=0, atol=1e-6 * scale)
    np.testing.assert_allclose(Y[:, 5], D, rtol=0, atol=1e-6 * scale)


@pytest.mark.parametrize("which", ["inverted", "hanging"])
def test_the_plant_with_a_motor_against_finite_differences_and_by_hand(asym_params, which):
    """B's column of joint 1 is M^-1 e_1 k_t / R and the back EMF adds
    -M^-1 e_1 k_t k_e / R to A's column of theta_dot: against the plant of the same
    pendulum with the torque as input and central differences of the compiled field
    (the voltage a constant torque record through the motor)."""
    motor_model = Model(asym_params, F.Forces(FRICTION, motor=MOTOR))
    torque_model = Model(asym_params, F.Forces(FRICTION))
    for actuated in ((0,), (0, 1)):
        pl = C.plant(motor_model, which, actuated)
        ref = C.plant(torque_model, which, actuated)
        Minv = np.linalg.inv(motor_model.mass_matrix(pl.equilibrium.phi))
        B = ref.B.copy()
        B[2:, 0] = Minv[:, 0] * 0.3 / 2.5
        np.testing.assert_allclose(pl.B, B, rtol=1e-15, atol=0)
        A = ref.A.copy()
        A[2:, 2] -= Minv[:, 0] * 0.3 * 0.2 / 2.5
        np.testing.assert_allclose(pl.A, A, rtol=1e-14, atol=1e-14 * np.abs(A).max())
        assert not np.allclose(pl.A, ref.A)  # the motor's damping is there
        A_fd, B_fd = C.finite_difference_plant(pl)
        # central differences, step 1e-6: O(h^2) truncation, rounding 1e-16 / 1e-6
        np.testing.assert_allclose(pl.A, A_fd, rtol=1e-7, atol=1e-7 * np.abs(pl.A).max())
        np.testing.assert_allclose(pl.B, B_fd, rtol=1e-8, atol=1e-8 * np.abs(pl.B).max())


def test_the_qube_lqr_in_volts_is_the_torque_design_scaled():
    """The preset with [motor] and r = 0.01 1/V^2 is the old torque design (b1 =
    k_t k_m / R_m, r = 400 1/(N m)^2) with u = (k_t / R_m) V: K_V = K_tau / 0.005, the
    same closed-loop eigenvalues."""
    cfg = load_config(QUBE)
    model = Model(cfg.params, F.Forces(motor=cfg.forces.motor))
    pl = C.plant(model)
    ctrl = C.lqr(pl, cfg.control["q"], cfg.control["r"])
    old = C.lqr(C.plant(Model(cfg.params, F.Forces(F.Friction(b1=2.1e-4))), "inverted"),
                cfg.control["q"], 400.0)
    np.testing.assert_allclose(ctrl.K, old.K / 0.005, rtol=1e-7)
    np.testing.assert_allclose(ctrl.closed_loop_eigenvalues, old.closed_loop_eigenvalues,
                               rtol=1e-8)
    assert cfg.control["r"] == 0.01


# ---------------------------------------------------------------- configuration
def qube_data() -> dict:
    import tomllib

    return tomllib.loads(QUBE.read_text())


def test_motor_configuration_round_trip():
    """[motor] read, recorded as written (inductance 0 filled in and named), and
    the recorded inputs read back to the same forces; a configuration built in code
    reports its motor the same way."""
    cfg = load_config(QUBE)
    inputs = cfg.inputs()
    assert inputs["motor"] == {"resistance": 8.4, "torque_constant": 0.042,
                               "back_emf_constant": 0.042, "voltage_limit": 10.0,
                               "inductance": 0.0}
    assert "motor.inductance" in inputs["defaulted"]
    data = {k: v for k, v in inputs.items() if k not in ("defaulted",)}
    again = from_dict(data)
    assert again.forces == cfg.forces and again.forces.motor == Motor(8.4, 0.042, 0.042, 10.0)
    from spatial_pendulum.io.config import RunConfig

    coded = RunConfig(cfg.params, cfg.y0, cfg.solver, forces=cfg.forces)
    assert coded.inputs()["motor"] == inputs["motor"]


def _with_motor(**motor) -> dict:
    data = qube_data()
    data["motor"] = {**data["motor"], **motor}
    return data


@pytest.mark.parametrize("key", ["resistance", "torque_constant", "back_emf_constant",
                                 "voltage_limit"])
def test_bad_motor_values_are_refused_in_one_line_naming_the_key(key):
    # at the limit (0) refused, one past it (the smallest positive double) accepted
    with pytest.raises(ConfigError) as exc:
        from_dict(_with_motor(**{key: 0.0}))
    text = str(exc.value)
    assert "\n" not in text and text.startswith(f"[motor] {key} must be > 0") and "0.0" in text
    cfg = from_dict(_with_motor(**{key: 5e-324}))
    assert getattr(cfg.forces.motor, key) == 5e-324
    for bad, what in ((-1.0, "must be > 0"), ("8.4", "must be a number"),
                      (math.inf, "must be finite"), (True, "must be a number")):
        with pytest.raises(ConfigError, match=rf"^\[motor\] {key} {what}"):
            from_dict(_with_motor(**{key: bad}))
    data = qube_data()
    del data["motor"][key]
    with pytest.raises(ConfigError, match=rf"^\[motor\] {key} is required"):
        from_dict(data)


def test_a_nonzero_inductance_and_a_torque_limit_are_refused():
    assert from_dict(_with_motor(inductance=0.0)).forces.motor.inductance == 0.0
    with pytest.raises(ConfigError) as exc:
        from_dict(_with_motor(inductance=5e-324))
    assert str(exc.value).startswith("[motor] inductance must be 0 H") and "not supported yet" \
        in str(exc.value) and "\n" not in str(exc.value)
    with pytest.raises(ParameterError, match=r"^motor inductance must be 0 H"):
        Motor(8.4, 0.042, 0.042, 10.0, inductance=1e-3)
    data = qube_data()
    data["torque"]["limit"] = 0.05
    with pytest.raises(ConfigError, match=r"^\[torque\] limit is not used with \[motor\]"):
        from_dict(data)
    with pytest.raises(ConfigError, match=r"^unknown key 'ohms' in \[motor\]"):
        from_dict(_with_motor(ohms=1.0))


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"resistance": 0.0}, "motor resistance must be a finite number > 0 ohm, got 0.0"),
    ({"voltage_limit": -1}, "motor voltage_limit must be a finite number > 0 V, got -1.0"),
    ({"torque_constant": "a"}, "motor torque_constant must be a real number > 0 N m/A"),
])
def test_the_motor_refuses_bad_values_in_python(kwargs, message):
    values = {"resistance": 1.0, "torque_constant": 1.0, "back_emf_constant": 1.0,
              "voltage_limit": 1.0, **kwargs}
    with pytest.raises(ParameterError, match=f"^{re.escape(message)}"):
        Motor(**values)
    with pytest.raises(ParameterError, match=r"^motor must be a Motor"):
        F.Forces(motor=1.0)  # type: ignore[arg-type]


@pytest.mark.mujoco
def test_mujoco_validation_refuses_a_motor_in_one_line(asym_params):
    from spatial_pendulum.validate.mjcf import build_mjcf

    with pytest.raises(ParameterError, match=r"^MuJoCo validation of a DC motor \(\[motor\]\) "
                                             "is not supported yet"):
        build_mjcf(asym_params, forces=F.Forces(motor=MOTOR))
