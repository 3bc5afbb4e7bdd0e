"""Forces on the joints (issue 14): friction and applied torques as the inputs of the
pendulum's System. Zero forces reproduce the free model to the bit; the energy
balance E(t) - E(0) = work - dissipation holds to the integrator's tolerance; the
generated forces are the derivation's; torques are constant, interpolated from a
table, feedback laws, saturated; the midpoint rule and the canonical form refuse a
forced model; configurations write the forced columns."""

from __future__ import annotations

import json
import math

import numba
import numpy as np
import pytest
import sympy as sp

from spatial_pendulum.cli.main import main
from spatial_pendulum.errors import SolverError
from spatial_pendulum.integrate import DOP853, EVENT_SIGNATURE, RK4, Integrator
from spatial_pendulum.io.config import from_dict
from spatial_pendulum.model import _equations as _eq
from spatial_pendulum.model import forces as F
from spatial_pendulum.model.compiled import Model
from spatial_pendulum.model.params import PendulumParams
from spatial_pendulum.simulation.simulate import simulate
from spatial_pendulum.symbolic import derive as d

Y0 = (0.3, 1.1, 0.7, -0.4)
RODS = {"body1": {"mass": 1.0, "length": 1.0}, "body2": {"mass": 1.0, "length": 1.0}}


@pytest.fixture(scope="module")
def params() -> PendulumParams:
    return PendulumParams.uniform_rods(mass1=1.0, length1=1.0, mass2=1.0, length2=1.0)


def busy_forces() -> F.Forces:
    """Every kind of force at once: viscous and Coulomb friction on both joints, a
    time table on joint 1, a constant torque on joint 2."""
    return F.Forces(F.Friction(b1=0.08, b2=0.03, coulomb1=0.05, coulomb2=0.02,
                               smoothing1=0.05, smoothing2=0.02),
                    F.Torque.table([0.0, 0.7, 1.5, 3.0], [0.0, 0.8, -0.6, 0.1]),
                    F.Torque.constant(0.15))


# ------------------------------------------------------------ free model to the bit
def test_a_model_on_which_nothing_acts_is_the_free_pendulum(params):
    for forces in (None, F.Forces(), F.Forces(F.Friction(smoothing1=0.3),
                                              F.Torque.constant(0.0, limit=0.5),
                                              F.Torque.table([0, 1], [0.0, 0.0]))):
        model = Model(params, forces)
        assert not model.forced
        system = model.system()
        assert system.inputs is None and system.n == 4
        assert np.array_equal(system.p, Model(params).system().p)
    for method, opts in (("rk4", {"dt": 1e-3}), ("dop853", {"rtol": 1e-11, "atol": 1e-11})):
        free = simulate(params, Y0, 2.0, method=method, **opts)
        zero = simulate(Model(params, F.Forces(F.Friction(), F.Torque.constant(0.0))), Y0, 2.0,
                        method=method, **opts)
        assert np.array_equal(free.y, zero.y) and np.array_equal(free.t, zero.t)
        assert free.stats == zero.stats and not zero.forced


@pytest.mark.parametrize("solver", [RK4(dt=1e-3), DOP853(rtol=1e-11, atol=1e-11)],
                         ids=["rk4", "dop853"])
def test_the_zero_valued_inputs_path_reproduces_the_free_model(params, solver):
    """The forced system itself (its inputs function called at every stage, adding
    M^-1 Q = 0) gives the free model's bits."""
    grid = np.linspace(0.0, 2.0, 201)
    free = Integrator(Model(params).system(), solver, Y0, 2.0, saveat=grid)
    free.advance()
    zero = Model(params, F.Forces()).forced_system(balance=False)
    assert zero.inputs is not None
    forced = Integrator(zero, solver, Y0, 2.0, saveat=grid)
    forced.advance()
    a, b = free.solution(), forced.solution()
    assert np.array_equal(a.y, b.y) and a.stats["nsteps"] == b.stats["nsteps"]
    if isinstance(solver, RK4):  # fixed steps: the two balance components change nothing
        balanced = Integrator(Model(params, F.Forces()).forced_system(), solver,
                              [*Y0, 0.0, 0.0], 2.0, saveat=grid)
        balanced.advance()
        c = balanced.solution()
        assert np.array_equal(a.y, c.y[:, :4]) and not np.any(c.y[:, 4:])


def test_config_sections_with_zero_values_reproduce_the_free_run(params):
    free = from_dict(RODS)
    zero = from_dict({**RODS, "joints": {"b1": 0.0, "coulomb2": 0.0},
                      "torque": {"kind": "constant", "value": 0.0, "limit": 1.0}})
    assert not zero.model().forced
    a = simulate(free.model(), (0.0, 1.0, 0.0, 0.0), 1.0)
    b = simulate(zero.model(), (0.0, 1.0, 0.0, 0.0), 1.0)
    assert np.array_equal(a.y, b.y)
    # and the free configuration's values and hash are as before: no new sections
    assert set(free.values) == {"body1", "body2", "model", "initial", "solver"}


# ------------------------------------------------------------------ derivation
def test_generated_joint_forces_are_the_derivations(rng):
    eq = d.derive()
    names = d.FORCE_PARAMETERS
    for _ in range(20):
        fp = {s: v for s, v in zip(names, [*rng.uniform(0, 0.5, 4), *rng.uniform(0.01, 1, 2)],
                                   strict=True)}
        y = np.concatenate([rng.uniform(-3, 3, 2), rng.uniform(-4, 4, 2)])
        u = rng.uniform(-1, 1, 2)
        subs = {**fp, d.theta_d: y[2], d.phi_d: y[3], d.u1: u[0], d.u2: u[1]}
        p = np.array([*np.zeros(len(_eq.PARAMETERS)), *fp.values()])
        q0, q1 = _eq.joint_forces(y, p, u[0], u[1])
        # 2.2e-16 measured
        assert q0 == pytest.approx(float(eq.Q_joints[0].subs(subs)), rel=0, abs=1e-14)
        assert q1 == pytest.approx(float(eq.Q_joints[1].subs(subs)), rel=0, abs=1e-14)
        D = _eq.dissipation(y, p)
        assert D >= 0
        # 2.1e-16 measured
        assert D == pytest.approx(float(eq.dissipation.subs(subs)), rel=1e-13, abs=0)
        # relative: each term of the sum is >= 0, no cancellation
        assert D == pytest.approx(-(_eq.joint_forces(y, p, 0.0, 0.0)[0] * y[2]
                                    + _eq.joint_forces(y, p, 0.0, 0.0)[1] * y[3]),
                                  rel=1e-13, abs=0)


def test_the_forced_field_is_m_inverse_of_f_plus_q(params, rng):
    forces = busy_forces()
    model = Model(params, forces)
    system = model.system()
    eq = d.derive()
    for _ in range(10):
        y = np.concatenate([rng.uniform(-3, 3, 2), rng.uniform(-3, 3, 2)])
        t = float(rng.uniform(0, 3))
        out = system(t, [*y, 0.0, 0.0])
        u = F.evaluate_torques(forces, np.array([t]), y[None, :], system.p)[0]
        Q = np.array(_eq.joint_forces(y, system.p, u[0], u[1]))
        M = model.mass_matrix(y[1])
        free = model.acceleration(y)
        np.testing.assert_allclose(out[2:4], free[2:] + np.linalg.solve(M, Q), rtol=1e-12,
                                   atol=1e-12)
        assert out[4] == pytest.approx(u @ y[2:], rel=0, abs=1e-14)  # 5.6e-17 measured
        assert out[5] == pytest.approx(_eq.dissipation(y, system.p), rel=0, abs=1e-14)  # 0 measured
    # and Lagrange's equations of the derivation carry Q on the right-hand side
    assert d.derive().accelerations(forces=True) != d.derive().accelerations()
    assert sp.simplify(eq.M * sp.Matrix(d.derive().accelerations(forces=True))
                       - eq.f - eq.Q_joints) == sp.zeros(2, 1)


# ------------------------------------------------------------------ energy balance
@pytest.mark.parametrize("tol", [1e-9, 1e-12])
def test_energy_balance_to_the_tolerance_of_dop853(params, tol):
    traj = simulate(params, Y0, 3.0, forces=busy_forces(), rtol=tol, atol=tol, output_dt=0.01)
    assert traj.success and traj.forced
    assert traj.energy_drift > 0.1  # the energy changes: physics, not an error
    assert traj.dissipation[-1] > 0 and np.all(np.diff(traj.dissipation) >= -1e-15)
    scale = float(np.max(np.abs(traj.energy)))
    assert traj.energy_balance_error < 50 * tol * scale
    s = traj.summary()
    assert s["forced"] and s["energy_balance_error"] == traj.energy_balance_error
    assert s["p_theta_conserved"] is False and "p_theta_drift" not in s


def test_energy_balance_of_rk4_converges_at_fourth_order(params):
    forces = F.Forces(F.Friction(b1=0.1, b2=0.05), F.Torque.constant(0.4),
                      F.Torque.constant(-0.1))
    errors = [simulate(params, Y0, 2.0, forces=forces, method="rk4", dt=dt,
                       output_dt=0.1).energy_balance_error for dt in (0.01, 0.005)]
    assert 12 < errors[0] / errors[1] < 20


# --------------------------------------------------------------------- torques
def test_saturation_table_and_wrapping(params):
    forces = F.Forces(F.Friction(), F.Torque.constant(1.0, limit=0.3),
                      F.Torque.table([0.0, 1.0, 2.0], [0.0, 2.0, -1.0]))
    traj = simulate(params, Y0, 3.0, forces=forces, output_dt=0.05)
    assert np.all(traj.torque[:, 0] == 0.3)
    np.testing.assert_allclose(traj.torque[:, 1], np.interp(traj.t, [0, 1, 2], [0, 2, -1]),
                               rtol=0, atol=1e-15)  # same interpolation: 0 measured
    fb = F.Forces(torque1=F.Torque.state_feedback([1.0, 2.0, 0.3, 0.4], [0.0, math.pi, 0, 0]))
    p = fb.vector(params)
    y = np.array([[0.1, math.pi + 0.2, 0.0, 0.1], [0.1, -math.pi + 0.2, 0.0, 0.1]])
    u = F.evaluate_torques(fb, np.zeros(2), y, p)
    assert u[0, 0] == pytest.approx(u[1, 0], rel=0, abs=1e-14)  # 2 pi wrap: a few ulp
    # 4.4e-16 measured: 20x
    assert u[0, 0] == pytest.approx(-(0.1 + 2.0 * 0.2 + 0.4 * 0.1), rel=0, abs=1e-14)


@numba.njit(EVENT_SIGNATURE)
def _user_law(t, y, p):
    return -(1.0 * y[0] + 2.0 * y[1] + 0.3 * y[2] + 0.4 * y[3])


def test_a_compiled_law_of_the_user_is_a_torque(params):
    y0 = (0.1, 0.3, 0.0, 0.0)  # angles stay within (-pi, pi]: the wrapping is the identity
    builtin = F.Torque.state_feedback([1.0, 2.0, 0.3, 0.4], [0.0, 0.0, 0.0, 0.0], 0.5)
    a = simulate(params, y0, 1.0, forces=F.Forces(torque1=builtin), rtol=1e-12, atol=1e-12)
    b = simulate(params, y0, 1.0, forces=F.Forces(torque1=F.Torque.law(_user_law, 0.5)),
                 rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(a.y, b.y, rtol=0, atol=1e-9)  # 3.4e-11 measured: 30x
    assert np.max(np.abs(b.torque)) <= 0.5


def test_p_theta_is_conserved_with_forces_on_joint_2_only(params):
    inner = Model(params, F.Forces(F.Friction(b2=0.1), torque2=F.Torque.constant(0.2)))
    assert inner.forced and inner.p_theta_conserved
    traj = simulate(inner, Y0, 2.0, rtol=1e-12, atol=1e-12)
    assert traj.p_theta_conserved and traj.p_theta_drift < 1e-10
    assert not Model(params, F.Forces(torque1=F.Torque.constant(0.2))).p_theta_conserved


def test_conservative_analyses_refuse_a_forced_model(params):
    from spatial_pendulum.model.canonical import canonical_system

    model = Model(params, busy_forces())
    with pytest.raises(SolverError, match="needs a conservative system"):
        canonical_system(model)
    with pytest.raises(SolverError, match=r"^method 'midpoint' integrates"):
        simulate(model, Y0, 1.0, method="midpoint", dt=0.01)


# -------------------------------------------------------------- configurations
def test_a_forced_configuration_writes_its_balance(tmp_path, capsys):
    (tmp_path / "u.csv").write_text("t,u\n# a ramp\n0,0\n1,0.5\n2,-0.5\n")
    (tmp_path / "run.toml").write_text(
        "[body1]\nmass = 1.0\nlength = 1.0\n[body2]\nmass = 1.0\nlength = 1.0\n"
        "[initial]\nphi = 1.0\n[joints]\nb1 = 0.05\ncoulomb2 = 0.01\n"
        '[torque]\nkind = "table"\nfile = "u.csv"\nlimit = 0.4\n'
        '[torque2]\nkind = "constant"\nvalue = 0.05\n'
        "[solver]\nt_end = 2.0\noutput_dt = 0.01\nrtol = 1e-11\natol = 1e-11\n")
    out = tmp_path / "run.csv"
    assert main(["simulate", str(tmp_path / "run.toml"), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "energy balance error" in printed and "energy drift" not in printed
    data = np.genfromtxt(out, delimiter=",", names=True)
    assert data.dtype.names[-4:] == ("work", "dissipation", "torque_theta", "torque_phi")
    assert np.max(np.abs(data["torque_theta"])) == 0.4  # saturated
    assert np.all(data["torque_phi"] == 0.05)
    meta = json.loads((tmp_path / "run.csv.json").read_text())
    assert meta["inputs"]["torque"] == {"kind": "table", "file": "u.csv", "limit": 0.4}
    assert meta["inputs"]["joints"]["b1"] == 0.05
    s = meta["summary"]
    assert s["forced"] and s["energy_balance_error"] < 1e-9
    balance = (data["energy"] - data["energy"][0]) - (data["work"] - data["dissipation"])
    assert np.max(np.abs(balance)) < 1e-9
    # the plot command reads a forced run as any run
    assert main(["plot", str(out), "--out", str(tmp_path / "run.png")]) == 0


@pytest.mark.parametrize(("text", "message"), [
    ("t,u\n0,1,2\n1,2\n", "line 2: expected 2 columns (t [s], u [N m]), got 3"),
    ("0,1\na,b\n", "line 2: 'a,b' is not two numbers"),
    ("0,1\n", "must have at least 2 rows (t, u), got 1"),
    ("0,1\n2,1\n1,0\n", "the times must increase strictly, got 1.0 s after 2.0 s"),
])
def test_bad_torque_tables(tmp_path, text, message):
    from spatial_pendulum.errors import ConfigError

    (tmp_path / "u.csv").write_text(text)
    with pytest.raises(ConfigError) as info:
        from_dict({**RODS, "torque": {"kind": "table", "file": "u.csv"}}, base=tmp_path)
    assert message in str(info.value) and "\n" not in str(info.value)


def test_equations_print_the_generalised_forces(tmp_path, capsys):
    assert main(["equations"]) == 0
    text = capsys.readouterr().out
    assert "  Q1 = u1 - b1*theta_dot - Fc1*tanh(theta_dot/vs1)" in text.splitlines()
    assert "  Q2 = u2 - b2*phi_dot - Fc2*tanh(phi_dot/vs2)" in text.splitlines()
    assert "M(phi) q'' = f(q, q') + Q" in text
    (tmp_path / "run.toml").write_text(
        "[body1]\nmass = 1.0\nlength = 1.0\n[body2]\nmass = 1.0\nlength = 1.0\n"
        "[joints]\nb1 = 0.25\ncoulomb2 = 0.5\nsmoothing2 = 0.125\n")
    assert main(["equations", str(tmp_path / "run.toml"), "--numeric"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert "  Q1 = u1 - 0.25*theta_dot" in lines
    assert "  Q2 = u2 - 0.5*tanh(8.0*phi_dot)" in lines
    assert main(["equations", "--latex"]) == 0
    latex = capsys.readouterr().out
    assert (r"\begin{pmatrix} b_1 \dot\theta + F_{c1} \tanh\left(\dot\theta / v_{s1}\right)"
            in latex)
