"""The swing-up on the user's own rig (issue 24): the energy pump with arm centring
and the LQR inside the cone of the top, gains from the rig's own numbers (never
tuned per rig), kept within the torque limit and the arm travel on rigs that are
not the example; an infeasible rig refused in one line with nothing written; and
the mechanism: the law's torque gives the arm the acceleration it asks for, the
default gains are the hand derivation's, the arm returns to its reference, the
time to upright is the first sample of the last upright stretch. With a DC motor
(the QUBE's [motor] and a made-up 24 V motor on the large rig) the law gives the
voltage: the same success within the voltage limit, the torque demanded applied
while the voltage is below its limit, a motor too weak refused."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from spatial_pendulum.analysis import control as C
from spatial_pendulum.cli.main import main
from spatial_pendulum.io.config import load_config
from spatial_pendulum.model import forces as F
from spatial_pendulum.model.compiled import Model
from spatial_pendulum.model.params import Body1, Body2, PendulumParams

ROOT = Path(__file__).resolve().parents[1]
QUBE = ROOT / "examples" / "furuta_qube_servo2.toml"
TRAVEL = 2.5  # rad either way: the cable or end stops of the users' rigs


def _qube():
    """The example's QUBE-Servo 2 driven by a torque: its motor's stall torque k_t
    V_max / R = 0.05 N m as the limit and its back EMF k_t k_e / R = 2.1e-4 N m s/rad
    as viscous friction on the arm (the rig before [motor]; the motor's own runs
    are MOTOR_RIGS')."""
    cfg = load_config(QUBE)
    motor = cfg.forces.motor
    return cfg.params, F.Friction(b1=motor.damping), motor.torque_limit


def _large():
    """A larger, heavier rig with a stronger motor: the pendulum's weight torque
    m2 g l2 / 2 = 0.39 N m, the motor 1 N m."""
    return (PendulumParams.uniform_rods(mass1=0.4, length1=0.25, mass2=0.2, length2=0.4),
            F.Friction(b1=5e-3), 1.0)


def _unequal():
    """Full rigid bodies: a long arm (centre of mass at 0.4 L1, a hub's 2e-5 kg m^2)
    and a short cylindrical pendulum (radius 8 mm, centre of mass at 0.55 L2, Jx =
    m r^2 / 2, Jy = Jz = m (3 r^2 + L^2) / 12), friction on both joints. Its
    pendulum's weight reacts on the arm with (M12 / M22) m2 g xi2 = 0.18 N m: the
    motor must exceed that (0.4 N m)."""
    m1, L1, m2, L2, r = 0.15, 0.3, 0.08, 0.12, 0.008
    jy = m2 * (3 * r**2 + L2**2) / 12
    params = PendulumParams(Body1(m1, L1, 0.4 * L1, m1 * L1**2 / 12 + 2e-5),
                            Body2(m2, L2, 0.55 * L2, (m2 * r**2 / 2, jy, jy)))
    return params, F.Friction(b1=1e-3, b2=2e-5), 0.4


def _long_pendulum():
    """An arm shorter than a long, heavy pendulum (0.15 m against 0.5 m, 0.2 kg
    against 0.3 kg), a 1.5 N m motor."""
    return (PendulumParams.uniform_rods(mass1=0.2, length1=0.15, mass2=0.3, length2=0.5),
            F.Friction(b1=2e-3), 1.5)


RIGS = {"qube": _qube, "large": _large, "unequal": _unequal, "long pendulum": _long_pendulum}


def _design(rig, travel=TRAVEL):
    params, friction, limit = rig()
    model = Model(params, F.Forces(friction))
    ctrl = C.lqr(C.plant(model, "inverted"), C.default_q(travel), 1.0 / limit**2)
    return model, ctrl, limit


def _assert_clipped(run, model, ctrl, limit, ref=0.0):
    """The saturation's mechanism on a torque rig's swing-up (``max_torque <= limit``
    holds by construction: the command is recorded after ``forces.saturate``): the
    law's unclipped demand, the same record without a limit evaluated on the run's
    samples, passed the limit; there the recorded command is sign(demand) x limit
    exactly, elsewhere the demand itself (the same compiled law, bit for bit)."""
    g = C.swing_up_gains(model, limit, TRAVEL)
    record = F.Torque.swing_up(g.energy_gain, tuple(ctrl.K[0]), (ref, math.pi, 0.0, 0.0),
                               math.radians(20.0), None, arm_inertia=g.arm_inertia,
                               pump_limit=g.pump_limit, centre_rate=g.centre_rate,
                               centre_damping=g.centre_damping)
    free = F.Forces(model.forces.friction, record)
    y = np.column_stack([run.y, np.zeros((run.t.size, 2))])
    demand = F.evaluate_commands(free, run.t, y, free.vector(model.params))[:, 0]
    cmd = run.command[:, 0]
    over = np.abs(demand) > limit
    assert over.any() and np.any(np.abs(cmd) == limit)  # the clip was exercised
    np.testing.assert_array_equal(cmd[over], np.sign(demand[over]) * limit)
    np.testing.assert_array_equal(cmd[~over], demand[~over])


@pytest.mark.parametrize("name", list(RIGS))
def test_the_swing_up_succeeds_within_both_limits_on_rigs_that_are_not_the_example(name):
    model, ctrl, limit = _design(RIGS[name])
    run = C.swing_up(ctrl, [0.0, 0.05, 0.0, 0.0], 10.0, limit=limit, arm_travel=TRAVEL)
    out = C.swing_up_outcome(run, model, limit=limit, arm_travel=TRAVEL)
    assert out.success, out.message
    assert out.message == ""
    # measured 1.16 s to 3.86 s and max abs(theta) 0.89 to 1.09 rad (docs/control.md)
    assert out.time_to_upright is not None and out.time_to_upright < 6.0
    assert out.max_abs_theta <= TRAVEL / 2  # the centring keeps half the travel spare
    assert out.within_travel and out.arm_travel_used == out.max_abs_theta  # reference 0
    # it used the motor: the pump's or the PFL's demand passed the limit and was
    # clipped to it exactly (out.within_limit is true by construction)
    _assert_clipped(run, model, ctrl, limit)
    # the energy crossed the gap (overshoot of a few % at the catch)
    assert 1.0 < out.energy_fraction < 1.1
    # at rest upright with the arm at its reference at the end
    assert abs(math.remainder(run.y[-1, 1] - math.pi, 2 * math.pi)) < 1e-3
    assert abs(run.y[-1, 0]) < 2e-3
    assert run.energy_balance_error < 1e-8


def test_the_law_gives_the_arm_the_acceleration_it_asks_for():
    """Outside the cone the torque meets the acceleration demand v of the pump and
    the centring exactly (collocated feedback linearisation): the forced field's
    theta_ddot, computed by the model's own equations with that torque, is v,
    which the test forms by hand from the energy and the mass matrix. Inside the
    cone the torque is -K (y - ref), theta's error not wrapped."""
    model, ctrl, limit = _design(_unequal)
    g = C.swing_up_gains(model, limit, TRAVEL)
    ref = 0.4
    torque = F.Torque.swing_up(g.energy_gain, tuple(ctrl.K[0]), (ref, math.pi, 0.0, 0.0),
                               math.radians(20.0), None, arm_inertia=g.arm_inertia,
                               pump_limit=g.pump_limit, centre_rate=g.centre_rate,
                               centre_damping=g.centre_damping)
    system = Model(model.params, F.Forces(model.forces.friction, torque)).forced_system()
    pv = np.array(model.params.vector)
    from spatial_pendulum.model._equations import mass_matrix, potential

    for y in ([0.3, 1.2, 0.7, -2.0], [-0.9, -0.4, -1.5, 4.0], [1.1, 2.5, 0.2, 0.3]):
        x = np.array([*y, 0.0, 0.0])
        _, b, c = mass_matrix(y[1], pv)
        e2 = 0.5 * c * y[3] ** 2 + potential([y[0], y[1], 0, 0], pv)
        pump = g.energy_gain * (potential([y[0], math.pi, 0, 0], pv) - e2) * (-b * y[3])
        pump = max(-g.pump_limit, min(g.pump_limit, pump))
        v = (pump / g.arm_inertia - g.centre_rate**2 * (y[0] - ref)
             - 2 * g.centre_damping * g.centre_rate * y[2])
        # rounding of the field's M^-1 and of the cancellation: 1e-9 of its scale
        scale = abs(v) + np.abs(system(0.0, x)).max()
        assert system(0.0, x)[2] == pytest.approx(v, rel=0, abs=1e-9 * scale), y
    # inside the cone: the LQR about theta = ref, an error of 2 pi + 0.5 not wrapped
    y = np.array([ref + 2 * math.pi + 0.5, math.pi + 0.1, 0.2, -0.3, 0.0, 0.0])
    u = F.evaluate_torques(F.Forces(model.forces.friction, torque), np.zeros(1), y[None],
                           system.p)[0, 0]
    expected = -(ctrl.K[0] @ np.array([2 * math.pi + 0.5, 0.1, 0.2, -0.3]))
    assert u == pytest.approx(expected, rel=1e-14, abs=0)
    # between (1 - BLEND) and 1 of the switch angle a smoothstep s = 3 w^2 - 2 w^3 of
    # w = (switch - err) / (BLEND switch): continuous at both edges, the mean of the
    # two laws halfway (s(1/2) = 1/2)
    forces = F.Forces(model.forces.friction, torque)
    sw = math.radians(20.0)

    def law(err, which=None):
        x = np.array([[0.2, math.pi + err, 0.4, 1.5, 0.0, 0.0]])
        if which == "lqr":
            return -(ctrl.K[0] @ np.array([0.2 - ref, err, 0.4, 1.5]))
        return F.evaluate_torques(forces, np.zeros(1), x, system.p)[0, 0]

    edge_in, edge_out = (1 - F.BLEND) * sw, sw
    assert law(edge_in) == pytest.approx(law(edge_in, "lqr"), rel=1e-14)
    assert law(np.nextafter(edge_out, 0)) == pytest.approx(law(edge_out), rel=1e-9)
    half = (edge_in + edge_out) / 2
    # the pump's own value: the same record with a cone of 1e-9 rad (pump everywhere)
    pump_only = F.Forces(model.forces.friction, F.Torque.swing_up(
        g.energy_gain, tuple(ctrl.K[0]), (ref, math.pi, 0.0, 0.0), 1e-9, None,
        arm_inertia=g.arm_inertia, pump_limit=g.pump_limit, centre_rate=g.centre_rate,
        centre_damping=g.centre_damping))
    x = np.array([[0.2, math.pi + half, 0.4, 1.5, 0.0, 0.0]])
    pump = F.evaluate_torques(pump_only, np.zeros(1), x, pump_only.vector(model.params))[0, 0]
    assert law(edge_out) == pytest.approx(
        F.evaluate_torques(pump_only, np.zeros(1), np.array([[0.2, math.pi + edge_out, 0.4,
                                                               1.5, 0, 0]]),
                           pump_only.vector(model.params))[0, 0], rel=1e-14)
    assert law(half) == pytest.approx(0.5 * law(half, "lqr") + 0.5 * pump, rel=1e-13)
    assert abs(law(half, "lqr") - pump) > 0.01 * abs(pump)  # the two laws do differ there


def test_the_default_gains_are_the_hand_derivation():
    """Two uniform thin rods in the Furuta geometry: M22 = m2 l2^2 / 3, M12(0) =
    L1 m2 l2 / 2, M11(0) = m1 L1^2 / 3 + m2 L1^2 (the hanging thin rod adds no
    inertia about the vertical), dE = m2 g l2; then w0 = sqrt(dE / (2 M22)) =
    sqrt(3 g / (2 l2)), J_a = M11 - M12^2 / M22, the pump's acceleration
    16 / pi^2 f travel w0^2, its torque at most the limit, k_E = pump / (eta dE
    M12 w0)."""
    m1, L1, m2, l2, g0 = 0.4, 0.25, 0.2, 0.4, 9.81
    model = Model(PendulumParams.uniform_rods(mass1=m1, length1=L1, mass2=m2, length2=l2))
    M22, M12, M11 = m2 * l2**2 / 3, L1 * m2 * l2 / 2, m1 * L1**2 / 3 + m2 * L1**2
    dE = m2 * g0 * l2
    w0 = math.sqrt(3 * g0 / (2 * l2))
    Ja = M11 - M12**2 / M22
    for limit, travel in ((10.0, 2.5), (0.3, 2.5), (10.0, 1.0), (None, math.pi)):
        pump = Ja * 16 / math.pi**2 * 0.2 * travel * w0**2
        if limit is not None:
            pump = min(pump, limit)
        got = C.swing_up_gains(model, limit, travel)
        # rounding of the generated mass matrix and potential: a few ulp
        assert got.natural_rate == pytest.approx(w0, rel=1e-14)
        assert got.arm_inertia == pytest.approx(Ja, rel=1e-13)
        assert got.energy_gap == pytest.approx(dE, rel=1e-14)
        assert got.pump_limit == pytest.approx(pump, rel=1e-13)
        assert got.energy_gain == pytest.approx(pump / (0.05 * dE * M12 * w0), rel=1e-13)
        assert got.centre_rate == pytest.approx(w0 / 1.5, rel=1e-14)
        assert got.centre_damping == 0.7
    # the limit binds at 0.3 N m (the travel's pump would ask for 0.52 N m) and not at 10
    assert C.swing_up_gains(model, 0.3, 2.5).pump_limit == 0.3
    assert C.swing_up_gains(model, 10.0, 2.5).pump_limit < 10.0
    assert C.default_q(2.5) == (0.16, 10.0, 0.1, 0.1)


def test_the_arm_returns_to_its_reference_and_the_samples_run_on_across_the_cone():
    """With arm_reference = 0.3 rad the centring and then the LQR bring the arm to
    0.3 (not to where it was at the catch); the samples are one run, strictly
    increasing across the entry into the cone, whose time the event locates
    between the samples where abs(phi - pi) crosses the switch angle."""
    model, ctrl, limit = _design(_qube)
    sw = math.radians(20.0)
    run = C.swing_up(ctrl, [0.0, 0.05, 0.0, 0.0], 10.0, limit=limit, arm_travel=TRAVEL,
                     arm_reference=0.3, switch_angle=sw)
    assert np.all(np.diff(run.t) > 0)
    assert run.t.size == 10001 and run.t[-1] == 10.0
    t_s = run.switch_time
    k = int(np.searchsorted(run.t, t_s))
    err = np.abs(np.remainder(run.y[:, 1], 2 * math.pi) - math.pi)
    assert err[k - 1] > sw >= err[k]  # entered the cone between these samples
    assert np.all(err[:k] > sw)  # and not before
    assert np.max(np.abs(run.y[:k, 0] - 0.3)) > 0.5  # the pump swung the arm about it
    # the slowest closed-loop eigenvalue is -0.93 1/s at q_theta = 0.16: 8 s after
    # the catch the arm's error has shrunk by e^-7.4; measured 1.3e-5 rad
    slowest = -max(ev.real for ev in ctrl.closed_loop_eigenvalues)
    assert slowest > 0.5
    assert abs(run.y[-1, 0] - 0.3) < 1.0 * math.exp(-slowest * (10.0 - run.time_to_upright()))
    out = C.swing_up_outcome(run, model, limit=limit, arm_travel=TRAVEL, arm_reference=0.3)
    # the travel used is about the reference; max_abs_theta about 0 (they differ)
    assert out.success and out.within_travel
    assert out.arm_travel_used == np.max(np.abs(run.y[:, 0] - 0.3))
    assert out.max_abs_theta == np.max(np.abs(run.y[:, 0])) != out.arm_travel_used


def test_the_lqr_brings_a_balanced_arm_back_from_its_travel():
    """Started upright with the arm at 2 rad (inside the cone: the LQR from t = 0),
    the saturated loop with theta's weight 1 / travel^2 brings it back to 0 within
    the travel: the reference is 0, not the arm's angle at the catch."""
    model, ctrl, limit = _design(_qube)
    run = C.swing_up(ctrl, [2.0, math.pi, 0.0, 0.0], 10.0, limit=limit, arm_travel=TRAVEL)
    assert run.switch_time == 0.0
    # the non-minimum-phase start: the arm moves out first to tip the pendulum
    # towards the centre (measured 2.053 rad), then back, within the travel
    assert 2.0 < run.max_abs_theta < TRAVEL
    assert abs(run.y[-1, 0]) < 1e-3 and run.time_to_upright() < 1.0  # measured 0.248 s
    assert C.swing_up_outcome(run, model, limit=limit, arm_travel=TRAVEL).success


def test_the_time_to_upright_is_the_first_sample_of_the_last_upright_stretch():
    _, ctrl, limit = _design(_large)
    run = C.swing_up(ctrl, [0.0, 0.05, 0.0, 0.0], 6.0, limit=limit, arm_travel=TRAVEL)
    t_up = run.time_to_upright()
    k = int(np.flatnonzero(run.t == t_up)[0])
    err = np.abs(np.remainder(run.y[:, 1], 2 * math.pi) - math.pi)
    up = (err < math.radians(2.0)) & (np.abs(run.y[:, 3]) < 0.5)
    assert not up[k - 1] and np.all(up[k:])


def _refused(tmp_path, text, capsys):
    cfg = tmp_path / "rig.toml"
    cfg.write_text(text)
    out, report = tmp_path / "out", tmp_path / "r.json"
    code = main(["control", str(cfg), "--out", str(out), "--json", str(report)])
    err = capsys.readouterr().err
    assert code == 3, err
    assert not out.exists() and not report.exists()  # nothing written, no folder
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rig.toml"]
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    return lines[0]


def test_an_infeasible_rig_is_refused_in_one_line_with_nothing_written(tmp_path, capsys):
    """The QUBE's motor at 2.4 V: a stall torque k_t V_max / R = 0.012 N m under the
    pendulum's weight torque 0.0152 N m, and the pump stalls (measured 0.66 of the
    energy gap); the line names the energy reached, the travel used and the
    voltage limit, the key to raise."""
    text = QUBE.read_text().replace("voltage_limit = 10.0 ", "voltage_limit = 2.4 ")
    line = _refused(tmp_path, text.replace("r = 0.01 ", "r = 0.1736 "), capsys)
    assert line.startswith("spatial-pendulum: failed: the swing-up failed: the pendulum was "
                           "not upright for good by t_end = 10 s; its energy reached 0.")
    assert "of the gap" in line and "rad of its 2.5 rad travel" in line
    assert "the voltage 2.4 V of its 2.4 V limit: raise the [motor] voltage_limit" in line


def test_a_t_end_too_short_is_refused(tmp_path, capsys):
    """0.5 s: the QUBE needs 1.28 s (its swing-up at 0.05 N m)."""
    line = _refused(tmp_path, QUBE.read_text().replace("t_end = 10.0 ", "t_end = 0.5 "),
                    capsys)
    assert "by t_end = 0.5 s" in line


def test_the_arm_travel_is_a_limit_of_success():
    """The same run judged against a travel one sample's excursion short of what it
    used fails, at exactly what it used passes (the boundary)."""
    model, ctrl, limit = _design(_qube)
    run = C.swing_up(ctrl, [0.0, 0.05, 0.0, 0.0], 4.0, limit=limit, arm_travel=TRAVEL)
    used = run.max_abs_theta
    assert C.swing_up_outcome(run, model, limit=limit, arm_travel=used).success
    past = C.swing_up_outcome(run, model, limit=limit, arm_travel=np.nextafter(used, 0))
    assert not past.success and "(beyond it)" in past.message
    # and the torque limit: just below the largest torque applied
    below = C.swing_up_outcome(run, model, limit=np.nextafter(limit, 0), arm_travel=TRAVEL)
    assert not below.success and "upright from t = " in below.message


def test_the_command_writes_the_swing_up_samples_with_its_figures(tmp_path):
    out, report = tmp_path / "out", tmp_path / "r.json"
    assert main(["control", str(QUBE), "--out", str(out), "--json", str(report),
                 "--quiet"]) == 0
    r = json.loads(report.read_text())["swing_up"]
    with open(out / "swing_up.csv") as fh:  # the QUBE's [motor]: V, the voltage, too
        assert fh.readline().strip() == "t,theta,phi,theta_dot,phi_dot,u,V"
    data = np.loadtxt(out / "swing_up.csv", delimiter=",", skiprows=1)
    assert data.shape == (10001, 7)
    assert r["success"] is True and r["arm_travel"] == 2.5
    # the JSON's figures are those of the samples written (17 digits: exact)
    assert r["max_torque"] == np.max(np.abs(data[:, 5]))
    assert r["max_command"] == np.max(np.abs(data[:, 6]))
    assert r["max_abs_theta"] == np.max(np.abs(data[:, 1]))
    assert r["arm_travel_used"] == np.max(np.abs(data[:, 1] - r["arm_reference"]))
    assert r["time_to_upright"] in data[:, 0]
    # u is the motor's torque of V: k_t (V - k_e theta_dot) / R (rounding of the
    # three products and the difference: a few ulp of 0.05 N m)
    np.testing.assert_allclose(data[:, 5], 0.042 * (data[:, 6] - 0.042 * data[:, 3]) / 8.4,
                               rtol=0, atol=1e-16)
    # the QUBE's [motor]: the limit kept is the voltage's, reached exactly (the clip
    # exercised; within_limit is true by construction); the motor's torque may pass
    # its stall torque 0.05 N m where the arm turns against the voltage (braking:
    # k_t (V_max + k_e abs(w)) / R)
    assert r["arm_travel_used"] <= 2.5 and r["within_travel"] and r["within_limit"]
    assert r["max_command"] == 10.0
    assert r["gains"]["torque_limit"] == pytest.approx(0.042 * 10 / 8.4, rel=1e-15)


def test_arm_travel_is_checked_in_the_configuration(tmp_path):
    from spatial_pendulum.errors import ConfigError

    cfg = tmp_path / "c.toml"
    cfg.write_text(QUBE.read_text().replace("arm_travel = 2.5 ", "arm_travel = 0.0 "))
    with pytest.raises(ConfigError, match=r"c\.toml: \[control\] arm_travel must be > 0 "
                                          r"rad \(the arm's travel either way\), got 0\.0$"):
        load_config(cfg)
    cfg.write_text(QUBE.read_text().replace("arm_travel = 2.5 ", "arm_travel = 1e-300 "))
    assert load_config(cfg).control["arm_travel"] == 1e-300
    text = QUBE.read_text().replace("q = [1.0, 10.0, 0.1, 0.1]   # weights of theta, phi, "
                                    "theta_dot, phi_dot\n", "")
    cfg.write_text(text)
    assert load_config(cfg).control["q"] == pytest.approx((0.16, 10.0, 0.1, 0.1))


def test_the_configurations_default_q_is_the_packages(tmp_path):
    """One source of the default weights: [control]'s q where none is given is
    C.default_q of the file's travel, exactly, for a travel other than the default
    (2.5 and 0.7 rad here; the default's pi), and the travel's default is the
    package's."""
    base = QUBE.read_text().replace("q = [1.0, 10.0, 0.1, 0.1]   # weights of theta, phi, "
                                    "theta_dot, phi_dot\n", "")
    cfg = tmp_path / "c.toml"
    for travel in (2.5, 0.7):
        cfg.write_text(base.replace("arm_travel = 2.5 ", f"arm_travel = {travel} "))
        control = load_config(cfg).control
        assert control["arm_travel"] == travel != C.DEFAULT_ARM_TRAVEL
        assert control["q"] == C.default_q(travel)
    cfg.write_text(base.replace("arm_travel = 2.5 ", "# arm_travel = 2.5 "))
    control = load_config(cfg).control
    assert control["arm_travel"] == C.DEFAULT_ARM_TRAVEL == math.pi
    assert control["q"] == C.default_q()


def test_the_swing_up_law_runs_from_a_configuration(tmp_path):
    """The law's record written out as `[torque] kind = "feedback", law = "swing_up"`
    (K and the gains of `control --json`): `simulate` swings the preset up as
    analysis.control.swing_up does, the same law on the same solver (DOP853 at
    1e-12: the runs agree to the tolerance, 1e-8 rad over 5 s)."""
    cfg = load_config(QUBE)
    model = cfg.model()  # the [motor]: K in volts, the law gives the voltage
    ctrl = C.lqr(C.plant(model, "inverted"), cfg.control["q"], cfg.control["r"])
    g = C.swing_up_gains(model, cfg.forces.torque_limit, TRAVEL)
    gain = ", ".join(repr(float(k)) for k in ctrl.K[0])
    pump = ", ".join(repr(v) for v in (g.arm_inertia, g.pump_limit, g.centre_rate,
                                       g.centre_damping))
    text = QUBE.read_text().replace(
        'kind = "none"', f'kind = "feedback"\nlaw = "swing_up"\ngain = [{gain}]\n'
        f"energy_gain = {g.energy_gain!r}\npump = [{pump}]\nswitch_angle = 20.0")
    text = text.replace("phi = 3.0415926535897933", "phi = 0.05")
    path = tmp_path / "swing.toml"
    path.write_text(text)
    assert load_config(path).forces.torque1.kind == "swing_up"
    out = tmp_path / "run.csv"
    assert main(["simulate", str(path), "--out", str(out), "--quiet"]) == 0
    data = np.genfromtxt(out, delimiter=",", names=True)
    from spatial_pendulum.integrate import DOP853

    ref = C.swing_up(ctrl, [0.0, 0.05, 0.0, 0.0], 5.0, limit=10.0, gains=g,
                     solver=DOP853(rtol=1e-12, atol=1e-12))
    assert data["t"].size == ref.t.size
    np.testing.assert_allclose(data["theta"], ref.y[:, 0], rtol=0, atol=1e-8)
    np.testing.assert_allclose(data["phi"], ref.y[:, 1], rtol=0, atol=1e-8)
    np.testing.assert_allclose(data["torque_theta"], ref.torque[:, 0], rtol=0, atol=1e-8)
    assert abs(math.remainder(data["phi"][-1] - math.pi, 2 * math.pi)) < 1e-6


# ---------------------------------------------------------------- with a DC motor
def _qube_motor():
    """The example as written: its [motor] (R = 8.4 ohm, k_t = k_e = 0.042, 10 V)."""
    cfg = load_config(QUBE)
    return cfg.params, cfg.forces.friction, cfg.forces.motor


def _large_motor():
    """The large rig on a 24 V motor of its own (made up, the size of a small
    brushed servo motor): R = 2 ohm, k_t = k_e = 0.1 N m/A, a stall torque k_t V / R
    = 1.2 N m against the pendulum's weight torque 0.39 N m, back EMF k_t k_e / R =
    5e-3 N m s/rad; bearing friction b1 = 1e-3."""
    from spatial_pendulum.model.motor import Motor

    params, _, _ = _large()
    return params, F.Friction(b1=1e-3), Motor(2.0, 0.1, 0.1, 24.0)


MOTOR_RIGS = {"qube": _qube_motor, "large": _large_motor}


def _design_motor(rig, travel=TRAVEL):
    params, friction, motor = rig()
    model = Model(params, F.Forces(friction, motor=motor))
    # r = 1 / V_max^2: the LQR of the voltage plant, its K in V/rad, V s/rad
    ctrl = C.lqr(C.plant(model, "inverted"), C.default_q(travel), 1.0 / motor.voltage_limit**2)
    return model, ctrl, motor


@pytest.mark.parametrize("name", list(MOTOR_RIGS))
def test_the_swing_up_with_a_motor_succeeds_within_its_voltage_and_the_travel(name):
    """The law gives the motor's voltage: the run stays within the voltage limit
    (``Forces.keeps_limit`` on max_command) and the travel; the gains' torque
    limit is the motor's stall torque."""
    model, ctrl, motor = _design_motor(MOTOR_RIGS[name])
    v_max = motor.voltage_limit
    run = C.swing_up(ctrl, [0.0, 0.05, 0.0, 0.0], 10.0, limit=v_max, arm_travel=TRAVEL)
    out = C.swing_up_outcome(run, model, limit=v_max, arm_travel=TRAVEL)
    assert out.success, out.message
    # within_limit is true by construction (the voltage is clipped before it is
    # recorded); the mechanism: the demand saturated and the clip gave the limit
    # exactly (the demand itself: test_with_a_motor_the_law_applies_the_torque_...)
    assert out.within_limit and np.any(np.abs(run.command[:, 0]) == v_max)
    # measured: qube 1.29 s, max abs(theta) 1.08 rad; large (docs/control.md)
    assert out.time_to_upright is not None and out.time_to_upright < 6.0
    assert out.max_abs_theta <= TRAVEL / 2
    assert 1.0 < out.energy_fraction < 1.1
    assert abs(math.remainder(run.y[-1, 1] - math.pi, 2 * math.pi)) < 1e-3
    assert abs(run.y[-1, 0]) < 2e-3
    # the balance with the motor's work (electrical) and its Joule loss
    assert run.energy_balance_error < 1e-8
    g = C.swing_up_gains(model, motor.torque_limit, TRAVEL)
    assert g.torque_limit == motor.gain * v_max
    # the motor's torque is the run's torque: k_t (V - k_e theta_dot) / R of the command
    np.testing.assert_array_equal(run.torque[:, 0], motor.torque(run.command[:, 0],
                                                                 run.y[:, 2]))


def test_with_a_motor_the_law_applies_the_torque_it_demands_below_the_voltage_limit():
    """Outside the cone the law's torque demand u (the torque rig's law, the same
    record without the motor and without a limit) becomes the voltage V = R u / k_t
    + k_e theta_dot; below the voltage limit the motor's torque k_t (V - k_e
    theta_dot) / R is u again (to rounding), above it the voltage is clipped.
    Inside the cone the command is the LQR's voltage -K_V (y - ref) itself."""
    model, ctrl, motor = _design_motor(_large_motor)
    g = C.swing_up_gains(model, motor.torque_limit, TRAVEL)

    def record():
        return F.Torque.swing_up(g.energy_gain, tuple(ctrl.K[0]), (0.0, math.pi, 0.0, 0.0),
                                 math.radians(20.0), None, arm_inertia=g.arm_inertia,
                                 pump_limit=g.pump_limit, centre_rate=g.centre_rate,
                                 centre_damping=g.centre_damping)

    with_motor = F.Forces(model.forces.friction, record(), motor=motor)
    demand = F.Forces(model.forces.friction, record())  # torques, no motor, no limit
    R, kt, ke = motor.resistance, motor.torque_constant, motor.back_emf_constant
    states = np.array([[0.3, 1.2, 0.7, -2.0, 0, 0], [-0.9, -0.4, -1.5, 4.0, 0, 0],
                       [1.1, 2.5, 0.2, 0.3, 0, 0], [0.1, 0.05, 6.0, 0.2, 0, 0],
                       # the centring's damping asks for about -2 N m: -37 V, clipped
                       [0.5, 1.0, 30.0, 0.5, 0, 0]])
    t = np.zeros(len(states))
    u = F.evaluate_torques(demand, t, states, demand.vector(model.params))[:, 0]
    p = with_motor.vector(model.params)
    volts = F.evaluate_commands(with_motor, t, states, p)[:, 0]
    torque = F.evaluate_torques(with_motor, t, states, p)[:, 0]
    wanted = R * u / kt + ke * states[:, 2]
    below = np.abs(wanted) < motor.voltage_limit
    assert below.sum() >= 2 and (~below).sum() >= 1  # both cases are tested
    # the voltage: the round trip through R / k_t and k_t / R, a few ulp of V_max
    np.testing.assert_allclose(volts[below], wanted[below], rtol=1e-13, atol=0)
    np.testing.assert_allclose(torque[below], u[below], rtol=1e-12, atol=1e-15)
    assert np.all(volts[~below] == np.sign(wanted[~below]) * motor.voltage_limit)
    assert np.all(np.abs(torque[~below]) < np.abs(u[~below]))  # the motor falls short
    # the forced field agrees: theta_ddot with the motor is that of the demand applied
    sys_m = Model(model.params, with_motor).forced_system()
    sys_u = Model(model.params, demand).forced_system()
    for x in states[below]:
        assert sys_m(0.0, x)[2] == pytest.approx(sys_u(0.0, x)[2], rel=1e-11)
    # inside the cone: the LQR's volts, unconverted
    x = np.array([[0.2, math.pi + 0.1, 0.2, -0.3, 0.0, 0.0]])
    v = F.evaluate_commands(with_motor, np.zeros(1), x, p)[0, 0]
    assert v == pytest.approx(-(ctrl.K[0] @ np.array([0.2, 0.1, 0.2, -0.3])), rel=1e-14)


def test_the_voltage_limit_is_the_limit_of_success_with_a_motor():
    """One place decides (``Forces.keeps_limit``): the run judged against exactly its
    largest voltage passes, one ulp below fails, and the line names the voltage."""
    model, ctrl, motor = _design_motor(_qube_motor)
    run = C.swing_up(ctrl, [0.0, 0.05, 0.0, 0.0], 4.0, limit=motor.voltage_limit,
                     arm_travel=TRAVEL)
    top = run.max_command
    assert top == motor.voltage_limit
    assert C.swing_up_outcome(run, model, limit=top, arm_travel=TRAVEL).success
    below = C.swing_up_outcome(run, model, limit=np.nextafter(top, 0), arm_travel=TRAVEL)
    assert not below.success and not below.within_limit
    assert f"the voltage 10 V of its {np.nextafter(top, 0):.4g} V limit: raise the [motor] " \
           "voltage_limit" in below.message
    forces = model.forces
    assert forces.command == ("voltage", "V", "[motor] voltage_limit")
    assert forces.keeps_limit(10.0) and not forces.keeps_limit(np.nextafter(10.0, 11))


def test_a_motor_too_weak_is_refused_in_the_analysis():
    """The large rig's motor at 6 V: a stall torque 0.3 N m under the pendulum's
    weight torque 0.39 N m: the pump cannot lift it."""
    from spatial_pendulum.model.motor import Motor

    params, friction, _ = _large_motor()
    model = Model(params, F.Forces(friction, motor=Motor(2.0, 0.1, 0.1, 6.0)))
    ctrl = C.lqr(C.plant(model, "inverted"), C.default_q(TRAVEL), 1.0 / 6.0**2)
    run = C.swing_up(ctrl, [0.0, 0.05, 0.0, 0.0], 10.0, limit=6.0, arm_travel=TRAVEL)
    out = C.swing_up_outcome(run, model, limit=6.0, arm_travel=TRAVEL)
    assert not out.success and out.time_to_upright is None
    assert out.energy_fraction < 1.0
    assert "of its 6 V limit: raise the [motor] voltage_limit" in out.message


def test_swing_up_csv_has_the_voltage_column_with_a_motor_only(tmp_path):
    """swing_up.csv: t, the state, u (joint 1's torque) and, with a [motor], V (the
    command recorded, the voltage), each column the run's own array, 17 digits."""
    from types import SimpleNamespace

    from spatial_pendulum.reports.control import _write_csv

    t = np.array([0.0, 0.5, 1.0])
    y = np.array([[0.1, 0.2, 0.3, 0.4], [0.5, 0.6, 0.7, 0.8], [0.9, 1.0, 1.1, 1.2]]) / 3
    run = SimpleNamespace(t=t, y=y, torque=np.array([[0.01, 0], [-0.02, 0], [0.03, 0]]),
                          command=np.array([[2.0 / 3, 0], [-10.0, 0], [10.0, 0]]))
    for motor, header, cols in ((True, "t,theta,phi,theta_dot,phi_dot,u,V", 7),
                                (False, "t,theta,phi,theta_dot,phi_dot,u", 6)):
        path = tmp_path / f"{motor}.csv"
        _write_csv(path, run, motor=motor)
        assert path.read_text().splitlines()[0] == header
        data = np.loadtxt(path, delimiter=",", skiprows=1)
        assert data.shape == (3, cols)
        np.testing.assert_array_equal(data[:, 1:5], y)  # 17 digits: exact
        np.testing.assert_array_equal(data[:, 5], run.torque[:, 0])
        if motor:
            np.testing.assert_array_equal(data[:, 6], run.command[:, 0])


def test_the_report_about_another_arm_reference(tmp_path, capsys):
    """arm_reference = 0.3 rad: the JSON's max_abs_theta is max abs(theta) (the
    issue's key, as ControlledRun's), arm_travel_used max abs(theta - 0.3), the
    travel judged and printed; both from the samples written (17 digits: exact)."""
    cfg, out, report = tmp_path / "c.toml", tmp_path / "out", tmp_path / "r.json"
    cfg.write_text(QUBE.read_text().replace("arm_travel = 2.5 ",
                                            "arm_reference = 0.3\narm_travel = 2.5 "))
    assert main(["control", str(cfg), "--out", str(out), "--json", str(report)]) == 0
    r = json.loads(report.read_text())["swing_up"]
    theta = np.loadtxt(out / "swing_up.csv", delimiter=",", skiprows=1)[:, 1]
    assert r["arm_reference"] == 0.3 and r["success"] is True
    assert r["max_abs_theta"] == np.max(np.abs(theta))
    assert r["arm_travel_used"] == np.max(np.abs(theta - 0.3)) != r["max_abs_theta"]
    assert r["within_travel"] is (r["arm_travel_used"] <= 2.5) is True
    assert f"arm travel used {r['arm_travel_used']:.4g} rad of 2.5" in capsys.readouterr().out
