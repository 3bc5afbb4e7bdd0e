"""Control of the Furuta pendulum (issue 14): the linearisation with the torque as
input against finite differences and against sympy, controllability, the LQR
(closed loop stable, a simulated disturbance rejected within the torque limit), the
energy swing-up of the QUBE-Servo 2 preset handed over to the LQR at an event, the
``control`` command, and MuJoCo with joint damping and a motor."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg
import sympy as sp

from spatial_pendulum.analysis import control as C
from spatial_pendulum.cli.main import main
from spatial_pendulum.io.config import load_config
from spatial_pendulum.model import forces as F
from spatial_pendulum.model.compiled import Model
from spatial_pendulum.model.params import PendulumParams
from spatial_pendulum.symbolic import derive as d

ROOT = Path(__file__).resolve().parents[1]
QUBE = ROOT / "examples" / "furuta_qube_servo2.toml"


@pytest.fixture(scope="module")
def qube():
    """The preset's configuration, its plant model (the DC motor of [motor])."""
    cfg = load_config(QUBE)
    return cfg, Model(cfg.params, F.Forces(cfg.forces.friction, motor=cfg.forces.motor))


@pytest.fixture(scope="module")
def qube_lqr(qube):
    cfg, model = qube
    return C.lqr(C.plant(model, "inverted"), cfg.control["q"], cfg.control["r"])


def test_the_preset_has_the_motor_limits(qube):
    cfg, _ = qube
    # Quanser's data (docs/control.md): R_m, k_t, k_m, +-10 V; the stall torque
    # k_t V_max / R_m and the back EMF's damping k_t k_m / R_m follow
    m = cfg.forces.motor
    assert (m.resistance, m.torque_constant, m.back_emf_constant, m.voltage_limit) == (
        8.4, 0.042, 0.042, 10.0)
    assert m.torque_limit == pytest.approx(0.042 * 10 / 8.4, rel=1e-15, abs=0)
    assert m.damping == pytest.approx(0.042 * 0.042 / 8.4, rel=1e-15, abs=0)
    assert cfg.forces.friction.b1 == 0.0 and cfg.forces.command_limit == 10.0
    assert not cfg.forces.torque1.acts  # simulate runs the motor without a command


def symbolic_plant(params: PendulumParams, phi0: float, b: tuple[float, float],
                   actuated: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
    """A and B by sympy from the derivation: the Jacobian of M^-1 (f + Q) (viscous
    friction b) with respect to the state and the torques, at rest at phi0."""
    eq = d.derive()
    values = dict(zip(d.PARAMETER_NAMES, [params.body1.mass, params.body1.length,
                                          params.body1.com, params.body1.inertia_z,
                                          params.body2.mass, params.body2.com,
                                          *params.effective_inertia2, params.g,
                                          params.tilt, params.axis_angle], strict=True))
    subs = {s: values[str(s)] for s in d.PARAMETERS}
    subs.update({d.b1: b[0], d.b2: b[1], d.Fc1: 0, d.Fc2: 0})
    acc = eq.accelerations(forces=True).subs(subs)
    state = sp.Matrix([d.theta, d.phi, d.theta_d, d.phi_d])
    rhs = sp.Matrix([d.theta_d, d.phi_d, acc[0], acc[1]])
    at = {d.theta: 0, d.phi: phi0, d.theta_d: 0, d.phi_d: 0, d.u1: 0, d.u2: 0}
    A = np.array(rhs.jacobian(state).subs(at).evalf(), dtype=float)
    B = np.array(rhs.jacobian(sp.Matrix([(d.u1, d.u2)[k] for k in actuated])).subs(at)
                 .evalf(), dtype=float)
    return A, B


@pytest.mark.parametrize("which", ["inverted", "hanging"])
@pytest.mark.parametrize("actuated", [(0,), (0, 1)], ids=["arm", "both joints"])
def test_a_and_b_against_finite_differences_and_sympy(qube, which, actuated):
    _, model = qube
    pl = C.plant(model, which, actuated)
    A_fd, B_fd = C.finite_difference_plant(pl)
    np.testing.assert_allclose(pl.A, A_fd, rtol=1e-7, atol=1e-7 * np.abs(pl.A).max())
    np.testing.assert_allclose(pl.B, B_fd, rtol=1e-8, atol=1e-8 * np.abs(pl.B).max())
    # the motor: its back EMF the viscous k_t k_m / R_m on theta, d tau / dV = k_t / R_m
    A_s, B_s = symbolic_plant(model.params, pl.equilibrium.phi, (0.042 * 0.042 / 8.4, 0.0),
                              actuated)
    B_s[:, 0] *= 0.042 / 8.4
    np.testing.assert_allclose(pl.A, A_s, rtol=1e-11, atol=1e-11 * np.abs(pl.A).max())
    np.testing.assert_allclose(pl.B, B_s, rtol=1e-11, atol=0)
    assert pl.equilibrium.phi == (math.pi if which == "inverted" else 0.0)


def test_coulomb_friction_linearises_to_its_slope_at_rest(asym_params):
    """A tilted, asymmetric member (isolated equilibria) with smoothed Coulomb friction
    on both joints: the finite differences see the tanh's slope Fc / vs."""
    model = Model(asym_params, F.Forces(F.Friction(b1=0.01, b2=0.02, coulomb1=0.03,
                                                   coulomb2=0.01, smoothing1=0.5,
                                                   smoothing2=0.2)))
    for which in ("hanging", "inverted"):
        pl = C.plant(model, which, (0, 1))
        A_fd, B_fd = C.finite_difference_plant(pl)
        np.testing.assert_allclose(pl.A, A_fd, rtol=1e-6, atol=1e-6 * np.abs(pl.A).max())
        np.testing.assert_allclose(pl.B, B_fd, rtol=1e-8, atol=0)


#: plant's arguments at their bound (accepted) and one past it (refused, with the
#: start of its one line): the package's ParameterError, never TypeError or
#: ValueError (int(0.5) named joint 0; int("a") and a bare 0 were Python's errors).
PLANT_BOUNDS = [
    ({"actuated": (1,)}, {"actuated": (2,)},
     "actuated must be a sequence naming joints 0 (theta) and/or 1 (phi), each once, "
     "got (2,)"),
    ({"actuated": (0,)}, {"actuated": (-1,)}, "actuated must be a sequence naming joints"),
    ({"actuated": (0, 1)}, {"actuated": (0, 1, 1)},
     "actuated must be a sequence naming joints 0 (theta) and/or 1 (phi), each once, "
     "got (0, 1, 1)"),
    ({"actuated": [1]}, {"actuated": []}, "actuated must be a sequence naming joints"),
    ({"actuated": (np.int64(0),)}, {"actuated": (0.0,)},
     "actuated must be a sequence naming joints 0 (theta) and/or 1 (phi), each once, "
     "got (0.0,)"),
    ({"actuated": np.array([0, 1])}, {"actuated": np.array([0.5])},
     "actuated must be a sequence naming joints"),
    ({"actuated": (0,)}, {"actuated": (True,)}, "actuated must be a sequence naming joints"),
    ({"actuated": (0,)}, {"actuated": 0},
     "actuated must be a sequence naming joints 0 (theta) and/or 1 (phi), each once, got 0"),
    ({"actuated": (0,)}, {"actuated": "0"}, "actuated must be a sequence naming joints"),
    ({"eq": "hanging"}, {"eq": "Hanging"},
     "eq must be an Equilibrium, \"inverted\" or \"hanging\", got 'Hanging'"),
    ({"eq": "inverted"}, {"eq": (0.0, math.pi)},
     "eq must be an Equilibrium, \"inverted\" or \"hanging\", got (0.0, 3.14159"),
    ({"eq": "inverted"}, {"eq": np.array([0.0, math.pi])},
     "eq must be an Equilibrium, \"inverted\" or \"hanging\", got array("),
    ({"system": "model"}, {"system": {"g": 9.81}},
     "system must be a Model or PendulumParams, got dict"),
]


@pytest.mark.parametrize(("ok", "past", "message"), PLANT_BOUNDS,
                         ids=[f"{next(iter(c[1]))}{i}" for i, c in enumerate(PLANT_BOUNDS)])
def test_plant_refuses_each_argument_one_past_its_bound(qube, ok, past, message):
    from spatial_pendulum.errors import ParameterError

    _, model = qube
    args = {"system": model, "eq": "inverted", "actuated": (0,)}
    good = {**args, **ok}
    if good["system"] == "model":
        good["system"] = model.params  # PendulumParams: the other accepted kind
    pl = C.plant(good.pop("system"), **good)
    assert pl.B.shape == (4, len(pl.actuated))
    with pytest.raises(ParameterError) as info:
        C.plant(**{**args, **past})
    text = str(info.value)
    assert type(info.value) is ParameterError and text.startswith(message), text
    assert "\n" not in text


def test_plant_refuses_a_state_that_is_no_equilibrium_in_one_line(qube):
    """An Equilibrium at a state of rest that is none: the SolverError of linearize."""
    from spatial_pendulum.analysis.linear import Equilibrium
    from spatial_pendulum.errors import SolverError

    _, model = qube
    assert C.plant(model, Equilibrium(0.0, math.pi, 0.0)).equilibrium.phi == math.pi
    with pytest.raises(SolverError, match=r"^\(theta, phi\) = \(0\.0, 1\.0\) rad is not "
                                          r"an equilibrium: the accelerations at rest are "
                                          r"\[[^\n]*\] rad/s\^2$"):
        C.plant(model, Equilibrium(0.0, 1.0, 0.0))


def test_controllability_and_the_state_space_object(qube):
    import control

    _, model = qube
    for which in ("inverted", "hanging"):
        pl = C.plant(model, which)
        C_mat, rank = pl.controllability()
        assert rank == 4 and pl.controllable and C_mat.shape == (4, 4)
        ss = pl.state_space()
        assert isinstance(ss, control.StateSpace)
        np.testing.assert_array_equal(ss.A, pl.A)
    # upright, one unstable mode (the link), theta neutral
    ev = C.plant(model, "inverted").eigenvalues
    assert np.sum(ev.real > 1e-9) == 1 and np.any(np.abs(ev) < 1e-9)


def test_lqr_closed_loop_is_stable_and_is_the_riccati_solution(qube_lqr):
    ctrl = qube_lqr
    assert ctrl.stable and np.all(ctrl.closed_loop_eigenvalues.real < -1.0)
    A, B = ctrl.plant.A, ctrl.plant.B
    S = scipy.linalg.solve_continuous_are(A, B, ctrl.Q, ctrl.R)
    np.testing.assert_allclose(ctrl.K, np.linalg.solve(ctrl.R, B.T @ S), rtol=1e-8, atol=0)


def test_lqr_rejects_a_disturbance_within_the_torque_limit(qube, qube_lqr):
    cfg, _ = qube
    limit = cfg.forces.command_limit
    eq = qube_lqr.plant.equilibrium
    run = C.simulate_lqr(qube_lqr, eq.y, 5.0, limit=limit,
                         disturbance=(0.5, [0.0, 0.0, 0.0, 1.0]))
    assert run.events["disturbance"] == 0.5
    k = np.searchsorted(run.t, 0.5, side="right")
    assert np.max(np.abs(run.y[k:, 1] - math.pi)) > 0.01  # it was disturbed
    # and came back: measured max |y - y_eq| 6.8e-7 at t = 5 s, bound 1e-5 (margin ~15x)
    np.testing.assert_allclose(run.y[-1], eq.y, rtol=0, atol=1e-5)
    # max_command <= limit holds by construction (the command is recorded after its
    # clip); the mechanism instead: the LQR's unclipped demand -K (y - y_eq) [V],
    # recomputed from the samples, passed the limit, and there the recorded command
    # is sign(demand) x limit exactly, elsewhere the demand (to rounding: the sum's
    # order); the clip was exercised (some sample at the limit exactly)
    demand = -(run.y - eq.y) @ qube_lqr.K[0]
    over = np.abs(demand) > limit
    cmd = run.command[:, 0]
    assert over.any() and np.any(np.abs(cmd) == limit)
    np.testing.assert_array_equal(cmd[over], np.sign(demand[over]) * limit)
    np.testing.assert_allclose(cmd[~over], demand[~over], rtol=1e-12, atol=1e-12 * limit)
    assert run.time_to_upright() is not None and run.time_to_upright() < 1.5
    assert run.energy_balance_error < 1e-11  # the impulse's work is counted


def test_swing_up_reaches_upright_within_the_torque_limit(qube, qube_lqr):
    cfg, _ = qube
    limit = cfg.forces.command_limit
    sw = math.radians(cfg.control["switch_angle"])
    run = C.swing_up(qube_lqr, cfg.control["start"], 10.0, switch_angle=sw, limit=limit)
    assert run.switch_time is not None and 0 < run.switch_time < 5.0
    t_up = run.time_to_upright()
    assert t_up is not None and run.switch_time < t_up < 5.0
    # the clip was exercised (max_command <= limit holds by construction: the
    # command is recorded after its saturation): some sample at the limit exactly
    assert np.any(np.abs(run.command[:, 0]) == limit)
    # the event (recorded, no longer a switch that splits the run: issue 24) lies
    # between the samples where the pendulum enters the cone of the LQR
    k = int(np.searchsorted(run.t, run.switch_time))
    err = np.abs(np.remainder(run.y[:, 1], 2 * math.pi) - math.pi)
    assert run.t[k - 1] < run.switch_time <= run.t[k] and err[k - 1] > sw >= err[k]
    # it stays up: at the end at rest upright, the arm at its reference theta = 0
    # (issue 24: no longer where the LQR caught it)
    assert abs(math.remainder(run.y[-1, 1] - math.pi, 2 * math.pi)) < 1e-6
    assert abs(run.y[-1, 0]) < 1e-6 and np.max(np.abs(run.y[-1, 2:])) < 1e-6
    assert run.energy_balance_error < 1e-9


def test_swing_up_from_several_starts(qube_lqr):
    for phi0 in (0.01, -0.2, 0.5):
        run = C.swing_up(qube_lqr, [0.0, phi0, 0.0, 0.0], 8.0, limit=10.0,
                         switch_angle=math.radians(20.0))
        assert run.time_to_upright() is not None, phi0


def test_control_command_writes_the_report_and_figures(tmp_path, capsys):
    out, report = tmp_path / "out", tmp_path / "control.json"
    assert main(["control", str(QUBE), "--out", str(out), "--json", str(report)]) == 0
    printed = capsys.readouterr().out
    assert "swing-up: upright from t = " in printed and "stable" in printed
    assert (out / "swing_up.png").stat().st_size > 0
    assert (out / "disturbance.png").stat().st_size > 0
    r = json.loads(report.read_text())
    for key in ("equilibrium", "A", "B", "K", "closed_loop_eigenvalues", "swing_up"):
        assert key in r
    assert r["equilibrium"]["name"] == "inverted"
    assert np.array(r["A"]).shape == (4, 4) and np.array(r["B"]).shape == (4, 1)
    assert np.array(r["K"]).shape == (1, 4)
    ev = np.array(r["closed_loop_eigenvalues"])
    assert ev.shape == (4, 2) and np.all(ev[:, 0] < 0)
    assert r["swing_up"]["success"] is True and 0 < r["swing_up"]["time_to_upright"] < 5
    # within_limit is true by construction (the run's command is clipped); the
    # limit reported is the motor's voltage, in the units' V
    assert r["swing_up"]["within_limit"] and r["command_limit"] == 10.0
    assert r["units"]["command_limit"] == "V" and r["units"]["command"] == "V"
    assert r["torque_limit"] == pytest.approx(0.042 * 10.0 / 8.4, rel=1e-15)  # stall, N m
    assert r["input"] == "voltage" and r["motor"]["voltage_limit"] == 10.0
    assert r["disturbance"]["rejected"] is True
    assert r["controllability_rank"] == 4
    assert r["finite_difference_error"]["A"] < 1e-6 * np.abs(np.array(r["A"])).max()
    assert r["metadata"]["inputs"]["control"]["switch_angle"] == 20.0


def test_control_of_the_hanging_equilibrium(tmp_path):
    cfg = tmp_path / "run.toml"
    cfg.write_text(QUBE.read_text().replace('equilibrium = "inverted"',
                                            'equilibrium = "hanging"'))
    report = tmp_path / "c.json"
    assert main(["control", str(cfg), "--out", str(tmp_path / "o"), "--json", str(report),
                 "--quiet"]) == 0
    r = json.loads(report.read_text())
    assert r["equilibrium"]["phi"] == 0.0 and r["swing_up"]["success"] is None
    assert r["disturbance"]["rejected"] is True
    assert not (tmp_path / "o" / "swing_up.png").exists()


@pytest.mark.mujoco
def test_mujoco_agrees_with_joint_damping_and_a_motor(seed_params):
    from spatial_pendulum.validate.compare import compare

    forces = F.Forces(F.Friction(b1=0.1, b2=0.05), F.Torque.constant(0.8, limit=0.5),
                      F.Torque.constant(-0.1))
    c = compare(seed_params, (0.0, 1.0, 0.0, 0.0), t_end=1.0, forces=forces)
    assert 'damping="0.1"' in c.mjcf.xml and "<motor" in c.mjcf.xml
    assert c.mjcf.actuators == (0, 1)
    assert max(c.max_abs_diff.values()) < 1e-11
    assert c.static.acceleration < 1e-10
    s = c.summary()
    assert s["forced"] and s["energy_difference"] < 1e-11
    assert s["energy_balance_error"] < 1e-11
    assert s["mjcf"]["ctrlrange"] == [0.5, None]


@pytest.mark.mujoco
def test_mujoco_refuses_coulomb_friction(seed_params):
    from spatial_pendulum.errors import ParameterError
    from spatial_pendulum.validate.mjcf import build_mjcf

    with pytest.raises(ParameterError, match="no smoothed Coulomb friction"):
        build_mjcf(seed_params, forces=F.Forces(F.Friction(coulomb1=0.1)))


def test_the_lqr_gain_runs_in_a_configuration(tmp_path, qube_lqr, capsys):
    """The K of the design as `[torque] kind = "feedback", law = "state_feedback"`:
    `simulate` balances the preset from 0.1 rad off upright, within the limit; the
    energy law from near hanging pumps the link up (its energy balance closes)."""
    gain = ", ".join(repr(float(k)) for k in qube_lqr.K[0])
    text = QUBE.read_text().replace(
        'kind = "none"',
        f'kind = "feedback"\nlaw = "state_feedback"\ngain = [{gain}]')
    assert "state_feedback" in text
    cfg = tmp_path / "lqr.toml"
    cfg.write_text(text)
    out = tmp_path / "run.csv"
    assert main(["simulate", str(cfg), "--out", str(out), "--quiet"]) == 0
    data = np.genfromtxt(out, delimiter=",", names=True)
    assert abs(data["phi"][-1] - math.pi) < 1e-6 and abs(data["phi"][0] - math.pi) > 0.09
    # the motor's torque k_t (V - k_m w) / R_m with abs(V) <= 10 V (1e-15: rounding)
    bound = 0.042 * (10.0 + 0.042 * np.abs(data["theta_dot"])) / 8.4
    assert np.all(np.abs(data["torque_theta"]) <= bound + 1e-15)
    energy = text.replace("[initial]          # radians: released from rest 0.1 rad away "
                          "from upright\nphi = 3.0415926535897933", "[initial]\nphi = 0.05")
    energy = energy.replace(f'law = "state_feedback"\ngain = [{gain}]',
                            'law = "energy"\nenergy_gain = 5857200.0')
    assert "phi = 0.05" in energy and 'law = "energy"' in energy
    cfg.write_text(energy)
    out2 = tmp_path / "energy.csv"
    assert main(["simulate", str(cfg), "--out", str(out2), "--quiet"]) == 0
    data = np.genfromtxt(out2, delimiter=",", names=True)
    assert np.max(np.abs(data["phi"])) > 2.5  # swung up near the top
    meta = json.loads((tmp_path / "energy.csv.json").read_text())
    assert meta["summary"]["energy_balance_error"] < 1e-10


def test_the_studys_solver_is_the_configurations_for_every_method():
    """reports.control takes the configuration's method and options as any run does
    (no case of its own for dop853 without options: its defaults are the tolerances
    1e-10 it used to set); a symplectic method is refused up front from its
    declaration."""
    from spatial_pendulum.errors import ConfigError
    from spatial_pendulum.integrate import DOP853, SOLVERS
    from spatial_pendulum.io.config import RunConfig
    from spatial_pendulum.model.params import PendulumParams
    from spatial_pendulum.reports.control import _solver
    from spatial_pendulum.simulation.simulate import solver_for

    params = PendulumParams.uniform_rods(mass1=1, length1=1, mass2=1, length2=1)

    def config(**solver):
        return RunConfig(params=params, y0=(0.0, 1.0, 0.0, 0.0), solver=solver)

    assert _solver(config(method="dop853", t_end=10.0), 10.0) == DOP853(rtol=1e-10, atol=1e-10)
    for name, cls in SOLVERS.items():
        options = {"dt": 1e-3} if cls.fixed_step else {"rtol": 1e-9, "atol": 1e-9}
        cfg = config(method=name, t_end=10.0, **options)
        if cls.symplectic:
            with pytest.raises(ConfigError, match="canonical coordinates"):
                _solver(cfg, 10.0)
        else:
            assert _solver(cfg, 10.0) == solver_for(name, 10.0, **options)
