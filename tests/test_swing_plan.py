"""The swing-up planner (analysis/swing_plan.py): the CasADi field against the
compiled forced system, the plan's limits and its collocation checked by the
package's integrator, the tracked closed loop, the refusals.

A weak motor: the QUBE-Servo 2's geometry as uniform rods with a torque limit of
1.5 times the pendulum's reaction on the arm, max(M12 / M22, 1) m2 g xi2, which
the energy law does not swing up (docs/swing_plan.md).
"""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest

from spatial_pendulum.errors import MissingDependency, ParameterError
from spatial_pendulum.integrate import DOP853, Integrator
from spatial_pendulum.model import _equations as _eq
from spatial_pendulum.model import forces as F
from spatial_pendulum.model.compiled import Model
from spatial_pendulum.model.motor import Motor
from spatial_pendulum.model.params import PendulumParams

ca = pytest.importorskip("casadi")  # the extra "plan"; CI installs it (group test)

from spatial_pendulum.analysis import swing_plan as SP  # noqa: E402

TRAVEL = 2.5  # rad
FRICTION = F.Friction(b1=1e-5, b2=1e-6, coulomb1=1e-4, smoothing1=0.1)


@pytest.fixture(scope="module")
def rig():
    params = PendulumParams.uniform_rods(mass1=0.095, length1=0.085, mass2=0.024,
                                         length2=0.129)
    model = Model(params, F.Forces(FRICTION))
    _, m12, m22 = _eq.mass_matrix(0.0, model.p)
    reaction = 0.024 * 9.81 * 0.129 / 2 * max(abs(m12) / m22, 1.0)
    return model, 1.5 * reaction


@pytest.fixture(scope="module")
def plan(rig):
    model, limit = rig
    # minimum time within 3 s: about 1 s, 100 intervals of about 0.01 s
    return SP.plan_swing_up(model, limit, TRAVEL, 3.0, intervals=100, objective="time")


@pytest.fixture(scope="module")
def tracked(rig, plan):
    model, _ = rig
    return SP.track(model, plan, plan.horizon + 2.0)


def test_casadi_field_is_the_compiled_forced_field(rig, rng):
    """The generated code run on CasADi symbols (the adapter) and the numba-compiled
    forced system (rhs + apply_forces of a constant torque) agree to rounding."""
    model, _ = rig
    f = SP.casadi_field(model)
    for _ in range(5):
        y = rng.uniform([-3, -3, -20, -20], [3, 3, 20, 20])
        u = float(rng.uniform(-0.05, 0.05))
        system = Model(model.params, F.Forces(FRICTION, F.Torque.constant(u))
                       ).forced_system(balance=False)
        ref = system(0.0, y)
        got = np.array(f(y, u)).ravel()
        # two evaluations of the same arithmetic in another order: a few ulps of the
        # largest term (accelerations of order 1e3 rad/s^2 at 20 rad/s)
        np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())


def test_plan_within_both_limits_at_every_node(rig, plan):
    _, limit = rig
    # the margins' bounds, to IPOPT's constraint tolerance (constr_viol_tol = tol =
    # 1e-8, absolute: Opti states the bounds as constraints); the limits themselves
    # hold with the margins' 10 %
    assert np.all(np.abs(plan.u) <= 0.9 * limit + 1e-8)
    assert np.all(np.abs(plan.y[:, 0] - plan.reference) <= 0.9 * TRAVEL + 1e-8)
    assert plan.max_torque < limit and plan.max_arm < TRAVEL
    np.testing.assert_allclose(plan.y[0], [0.0, 0.0, 0.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(plan.y[-1], [0.0, math.pi, 0.0, 0.0], atol=1e-9)
    assert plan.defect < 1e-8  # IPOPT's constraint tolerance (constr_viol_tol)
    # minimum time: the plan pushes the torque to its bound (bang-bang-like) and ends
    # well before the 3 s allowed
    assert plan.max_torque > 0.89 * limit
    assert plan.horizon < 2.0


def test_plan_integrated_by_the_package_matches_within_the_trapezoids_error(rig, plan):
    """From each node, the package's DOP853 integrates the plan's u (a table torque,
    linear between the nodes as the collocation assumes) over one interval: it lands
    on the next node within the trapezoid's local error h^3 / 12 max abs(x''')
    (x''' from second differences of the field at the nodes), with a factor 4 for
    the estimate of x''' from the nodes, and the integrator's tolerance."""
    model, _ = rig
    torque = F.Torque.table(plan.t.tolist(), plan.u.tolist())
    system = Model(model.params, F.Forces(FRICTION, torque)).forced_system(balance=False)
    run = Integrator(system, DOP853(rtol=1e-12, atol=1e-12), plan.y[0], plan.horizon)
    h = float(plan.t[1] - plan.t[0])
    fx = np.array([system(t, y) for t, y in zip(plan.t, plan.y, strict=True)])
    d3 = np.abs(fx[2:] - 2 * fx[1:-1] + fx[:-2]) / h ** 2  # x''' at the inner nodes
    bound = 2 * h ** 3 / 12 * d3.max(axis=0) + 1e-9
    worst = 0.0
    for k in range(plan.t.size - 1):
        run.advance(float(plan.t[k + 1]))
        err = np.abs(run.y - plan.y[k + 1])
        assert np.all(err <= bound), (k, err, bound)
        worst = max(worst, float(np.max(err / bound)))
        run.set_state(plan.y[k + 1])
    # the error is the trapezoid's, not nothing: the bound is within an order of it
    assert worst > 0.02


def test_tracked_loop_ends_upright_within_both_limits(rig, plan, tracked):
    from spatial_pendulum.analysis import control as C

    _, limit = rig
    run = tracked.run
    assert tracked.success
    assert run.time_to_upright() is not None
    assert np.max(np.abs(run.y[:, 0])) <= TRAVEL
    # judged as every swing-up is (control.swing_up_outcome), against the plan's
    # limit, travel and reference
    out = C.swing_up_outcome(run, rig[0], limit=limit, arm_travel=TRAVEL,
                             arm_reference=plan.reference)
    assert tracked.outcome == out and out.within_limit and out.within_travel
    assert tracked.max_arm == out.arm_travel_used
    # the torque's limit holds by construction (clipped before it is recorded), so
    # <= limit says nothing; strictly below it says the clip never acted: the plan's
    # torque margin left the tracking feedback its headroom, the command recorded is
    # the law's own demand all along
    assert run.max_command < limit
    np.testing.assert_allclose(run.y[-1], [0.0, math.pi, 0.0, 0.0], atol=0.02)
    assert run.switch_time == pytest.approx(plan.horizon)


def test_tracking_follows_the_plan_and_hands_over_to_the_lqr(rig, plan, tracked):
    """The mechanism: during the plan the state stays near the plan (the
    feedforward does the work, the time-varying LQR corrects), after it the torque
    is the inverted LQR's -K (y - y*), saturated, recomputed here."""
    _, limit = rig
    run = tracked.run
    during = run.t <= plan.horizon
    y_plan = np.column_stack([np.interp(run.t[during], plan.t, plan.y[:, j])
                              for j in range(4)])
    # trapezoid error and interpolation between nodes: well under 0.1 rad
    assert np.max(np.abs(run.y[during, :2] - y_plan[:, :2])) < 0.1
    u_plan = np.interp(run.t[during], plan.t, plan.u)
    assert np.max(np.abs(run.torque[during, 0] - u_plan)) < 0.5 * limit
    after = run.t > plan.horizon + 1e-9
    e = run.y[after] - np.array([plan.reference, math.pi, 0.0, 0.0])
    e[:, :2] = np.remainder(e[:, :2] + math.pi, 2 * math.pi) - math.pi
    u = np.clip(-e @ tracked.lqr.K[0], -limit, limit)
    np.testing.assert_allclose(run.torque[after, 0], u, rtol=1e-12, atol=1e-15)
    # the gains end on the inverted LQR's
    np.testing.assert_allclose(tracked.gains[-1], tracked.lqr.K[0])


def test_a_limit_far_too_small_is_refused_in_one_line(rig):
    model, limit = rig
    with pytest.raises(ParameterError, match="no swing-up within the torque limit") as info:
        SP.plan_swing_up(model, limit / 30, TRAVEL, 1.0, intervals=60)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("name, value, message", [
    ("intervals", SP.MAX_INTERVALS + 1, "intervals must be an integer in"),
    ("intervals", 3, "intervals must be an integer in"),
    ("max_iter", SP.MAX_ITER + 1, "max_iter must be an integer in"),
    ("max_iter", 0, "max_iter must be an integer in"),
    ("objective", "fast", "objective must be"),
    ("torque_margin", 1.5, "torque_margin must be"),
    ("reference", math.nan, "reference must be a finite arm angle"),
])
def test_bounds_are_checked_before_any_work(rig, name, value, message):
    model, limit = rig
    with pytest.raises(ParameterError, match=message):
        SP.plan_swing_up(model, limit, TRAVEL, 1.0, **{name: value})


def test_at_the_bounds_the_work_starts(rig):
    """MAX_INTERVALS is accepted: the NLP is built and IPOPT runs its one iteration
    (max_iter = 1), whose failure is the refusal of IPOPT's, not of the bound."""
    model, limit = rig
    with pytest.raises(ParameterError, match="Maximum_Iterations_Exceeded after 1 "):
        SP.plan_swing_up(model, limit, TRAVEL, 1.0, intervals=SP.MAX_INTERVALS, max_iter=1)


def test_limits_and_models_refused(rig):
    model, limit = rig
    with pytest.raises(ParameterError, match="limit must be a finite number > 0"):
        SP.plan_swing_up(model, 0.0, TRAVEL, 1.0)
    with pytest.raises(ParameterError, match="arm_travel must be a finite number > 0"):
        SP.plan_swing_up(model, limit, -1.0, 1.0)
    motor = Model(model.params, F.Forces(FRICTION, motor=Motor(8.4, 0.042, 0.042, 10.0)))
    with pytest.raises(ParameterError, match="without a motor"):
        SP.plan_swing_up(motor, limit, TRAVEL, 1.0)


def test_without_casadi_one_line_names_the_extra(rig, monkeypatch):
    model, limit = rig
    monkeypatch.setitem(sys.modules, "casadi", None)
    with pytest.raises(MissingDependency, match=r"pip install 'spatial-pendulum\[plan\]'"):
        SP.plan_swing_up(model, limit, TRAVEL, 1.0)


def test_track_refuses_a_run_shorter_than_the_plan(rig, plan):
    model, _ = rig
    with pytest.raises(ParameterError, match="at least the plan's horizon"):
        SP.track(model, plan, plan.horizon / 2)


def test_a_tracked_run_out_of_steps_advises_the_trackers_weights(rig, plan):
    """control.check_run with the planner's advice: a tracked run that exhausts its
    step budget (10 steps here, the solver's own, under the 10 000 a second that
    bounded_solver allows) names track's weights, not [control] energy_gain."""
    from spatial_pendulum.errors import RunFailed

    with pytest.raises(RunFailed) as err:
        SP.track(rig[0], plan, plan.horizon + 1.0, solver=DOP853(max_steps=10))
    text = str(err.value)
    assert text.startswith("the planned swing-up run failed: ")
    assert text.endswith(SP.TRACK_ADVICE) and "energy_gain" not in text


def test_track_defaults_to_the_packages_weights(rig, plan):
    """Without q, r the tracker's final LQR is the package's: default_q of the plan's
    travel and r = 1 / limit^2 (those of [control]), the same gains as given."""
    from spatial_pendulum.analysis import control as C

    model, limit = rig
    ref = C.lqr(C.plant(model, "inverted"), C.default_q(TRAVEL), 1.0 / limit**2)
    given = SP.track(model, plan, plan.horizon, q=C.default_q(TRAVEL), r=1.0 / limit**2)
    default = SP.track(model, plan, plan.horizon)
    np.testing.assert_array_equal(default.lqr.K, ref.K)
    np.testing.assert_array_equal(default.gains, given.gains)


def test_effort_plan_of_a_fixed_horizon_about_another_reference(rig):
    """The default objective keeps the horizon (t_end exactly 2 s) and the arm's
    reference (theta = 0.5 rad at both ends, the travel about it); the tracked loop
    balances about (0.5, pi)."""
    model, limit = rig
    plan = SP.plan_swing_up(model, limit, TRAVEL, 2.0, intervals=120, reference=0.5)
    assert plan.t[-1] == pytest.approx(2.0, rel=1e-15)
    np.testing.assert_allclose(plan.y[[0, -1], 0], 0.5, atol=1e-9)
    assert np.all(np.abs(plan.y[:, 0] - 0.5) <= 0.9 * TRAVEL + 1e-8)
    res = SP.track(model, plan, 3.5)
    assert res.success
    np.testing.assert_allclose(res.run.y[-1, :2], [0.5, math.pi], atol=0.02)


# ------------------------------------------------------------- the control command
WEAK = """\
[body1]
mass = 0.095
length = 0.085

[body2]
mass = 0.024
length = 0.129

[joints]
b1 = 1e-5
b2 = 1e-6

[torque]
kind = "none"
limit = {limit!r}

[control]
arm_travel = 2.5
t_end = 6.0
{extra}

[solver]
method = "dop853"
rtol = 1e-10
atol = 1e-10
"""


def _weak(tmp_path, rig, extra):
    _, limit = rig  # the same rig as a file: uniform rods, 1.5 x the reaction
    cfg = tmp_path / "weak.toml"
    cfg.write_text(WEAK.format(limit=limit, extra=extra))
    return cfg, limit


def test_the_control_command_plans_the_swing_up_the_energy_law_cannot(tmp_path, rig, capsys):
    """At 1.5 x the reaction the energy law stalls (exit 3, one line naming the
    planner, nothing written); [control] swing_up = "plan" swings the same rig up
    within both limits: the run starts at rest hanging (the plan's start, not
    [control] start), the inverted LQR takes over at the plan's end (switch_time is
    the plan's horizon, within plan_horizon), and the CSV is the reported run."""
    import json

    from spatial_pendulum.cli.main import main

    cfg, limit = _weak(tmp_path, rig, "")
    out = tmp_path / "energy"
    assert main(["control", str(cfg), "--out", str(out)]) == 3
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].endswith('or plan it within both limits: [control] '
                                             'swing_up = "plan"')
    assert not out.exists()
    cfg, limit = _weak(tmp_path, rig, 'swing_up = "plan"\nplan_horizon = 3.0')
    out, report = tmp_path / "plan", tmp_path / "plan.json"
    assert main(["control", str(cfg), "--out", str(out), "--json", str(report)]) == 0
    assert "(planned, " in capsys.readouterr().out
    s = json.loads(report.read_text())["swing_up"]
    assert s["method"] == "plan" and s["success"] is True
    # rest hanging: the plan's first node, an equality IPOPT meets to constr_viol_tol
    np.testing.assert_allclose(s["start"], np.zeros(4), rtol=0, atol=1e-8)
    assert s["switch_time"] == s["plan_horizon"] <= 3.0
    assert s["max_command"] < limit and s["arm_travel_used"] < 2.5
    rows = np.loadtxt(out / "swing_up.csv", delimiter=",", skiprows=1)
    assert np.array_equal(rows[0, 1:5], s["start"])  # the run starts at the plan's start
    assert np.max(np.abs(rows[:, 5])) == s["max_command"]  # u: the run's own torque
    assert np.max(np.abs(rows[:, 1])) == s["max_abs_theta"]


@pytest.mark.parametrize(("extra", "ok", "message"), [
    ('swing_up = "plan"\nplan_horizon = 6.0', True, None),  # at t_end
    ('swing_up = "plan"\nplan_horizon = 6.000000000000001', False,
     r"\[control\] plan_horizon must lie in \(0, t_end = 6\.0\] s, got 6\.000000000000001"),
    ('swing_up = "plan"\nplan_horizon = 0.0', False, r"plan_horizon must lie in \(0, t_end"),
    ("plan_horizon = 2.0", False, r'plan_horizon needs swing_up = "plan"'),
    ('swing_up = "bang"', False, r"\[control\] swing_up must be one of energy, plan, got "
                                 r"'bang'"),
])
def test_control_swing_up_keys_are_checked_at_and_past_their_limits(tmp_path, rig, extra,
                                                                     ok, message):
    from spatial_pendulum.errors import ConfigError
    from spatial_pendulum.io.config import load_config

    cfg, _ = _weak(tmp_path, rig, extra)
    if ok:
        assert load_config(cfg).control["plan_horizon"] == 6.0
    else:
        with pytest.raises(ConfigError, match=message):
            load_config(cfg)


def test_a_planned_swing_up_needs_a_torque_limit_and_no_motor(tmp_path, rig):
    from spatial_pendulum.errors import ConfigError
    from spatial_pendulum.io.config import load_config

    cfg, limit = _weak(tmp_path, rig, 'swing_up = "plan"')
    cfg.write_text(cfg.read_text().replace(f"limit = {limit!r}\n", ""))
    with pytest.raises(ConfigError, match=r'swing_up = "plan" needs a \[torque\] limit'):
        load_config(cfg)
    cfg.write_text(cfg.read_text() + "\n[motor]\nresistance = 8.4\ntorque_constant = 0.042\n"
                   "back_emf_constant = 0.042\nvoltage_limit = 10.0\n")
    with pytest.raises(ConfigError, match=r"the planner does not model a \[motor\] yet"):
        load_config(cfg)
