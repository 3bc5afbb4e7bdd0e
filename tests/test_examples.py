"""Every configuration in examples/: it loads, it runs (shortened), from the library
and from the command line, and each pendulum passes one physical check that is
computed here, independently of the package's derivation:

* the plane double pendulums (tilt = 90, axis_angle = 0) against the textbook
  equations in absolute angles, at random states;
* the tilted spatial pendulum: d p_theta / dt equals the torque of gravity about
  the tilted axis, both taken from the run;
* the QUBE-Servo 2 Furuta pendulum: the period of small oscillations against the
  linearised textbook equations, with Quanser's published data.

The project's angles map to the textbook's absolute ones (both from the downward
vertical, in the same sense) as

    theta1 = theta,  theta2 = theta + phi      (phi: rod 2 relative to rod 1),

so q = (theta, phi) = S^-1 (theta1, theta2) with S = [[1, 0], [1, 1]], the mass
matrix is M(theta, phi) = S^T M_abs S and the accelerations are theta_ddot =
theta1_ddot, phi_ddot = theta2_ddot - theta1_ddot.
"""

from __future__ import annotations

import json
import math
import re
import tomllib
from pathlib import Path

import numpy as np
import pytest

from spatial_pendulum.analysis.oscillation import zero_crossings
from spatial_pendulum.cli.main import main
from spatial_pendulum.io.config import from_dict, load_config
from spatial_pendulum.model.compiled import Model
from spatial_pendulum.simulation.simulate import simulate

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
ALL = sorted(p.name for p in EXAMPLES.glob("*.toml"))
NEW = ("double_pendulum_point_masses.toml", "double_pendulum_rods.toml", "tilted.toml",
       "furuta_qube_servo2.toml")
S = np.array([[1.0, 0.0], [1.0, 1.0]])  # (theta1, theta2) = S (theta, phi)
RNG_SEED = 20240611


def shortened(name: str, t_end: float) -> dict:
    """The example's TOML data with a shorter run (output every t_end / 50)."""
    data = tomllib.loads((EXAMPLES / name).read_text(encoding="utf-8"))
    data["solver"]["t_end"] = t_end
    data["solver"]["output_dt"] = t_end / 50
    return data


def write_toml(data: dict, path: Path) -> Path:
    """A flat two-level TOML writer for the examples' tables (numbers, strings, lists)."""
    def value(v):
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, list):
            return "[" + ", ".join(repr(float(x)) for x in v) + "]"
        return repr(v)

    lines = []
    for section, body in data.items():
        lines.append(f"[{section}]")
        lines += [f"{k} = {value(v)}" for k, v in body.items()]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def test_the_new_examples_exist():
    assert set(NEW) <= set(ALL)
    assert "paper.toml" in ALL


@pytest.mark.parametrize("name", ALL)
def test_example_loads_and_runs(name):
    cfg = load_config(EXAMPLES / name)
    short = from_dict(shortened(name, 0.2))
    assert short.params == cfg.params and short.y0 == cfg.y0
    traj = simulate(short.model(), short.y0, **short.simulate_kwargs())
    assert traj.success, traj.message
    assert traj.t[-1] == 0.2 and np.all(np.isfinite(traj.y))
    # the energy is kept to the solver's accuracy, or where forces act (the QUBE's
    # motor) its balance E - E(0) = work - dissipation
    scale = max(1.0, float(np.max(np.abs(traj.energy))))
    error = traj.energy_balance_error if traj.forced else traj.energy_drift
    assert error < 1e-8 * scale


@pytest.mark.parametrize("name", ALL)
def test_example_runs_from_the_command_line(capsys, tmp_path, name):
    """``simulate`` on the shortened example: exit 0, and p_theta reported as a
    drift only where it is conserved (a vertical axis), as a range elsewhere."""
    cfg = write_toml(shortened(name, 0.2), tmp_path / name)
    code = main(["simulate", str(cfg), "--out", str(tmp_path / "run.csv")])
    out, err = capsys.readouterr()
    assert code == 0, err
    conserved = load_config(EXAMPLES / name).model().p_theta_conserved
    summary = out.splitlines()[-1]
    if conserved:
        assert re.search(r"p_theta drift \S+ kg m\^2/s$", summary), summary
    else:
        assert "p_theta drift" not in summary
        assert re.search(r"p_theta from \S+ to \S+ kg m\^2/s \(not conserved", summary), summary
    meta_files = [p for p in tmp_path.iterdir() if p.suffix == ".json"]
    assert len(meta_files) == 1
    meta = json.loads(meta_files[0].read_text())["summary"]
    assert meta["p_theta_conserved"] is conserved
    assert ("p_theta_drift" in meta) is conserved
    lo, hi = meta["p_theta_range"]
    assert lo <= meta["p_theta_initial"] <= hi


def test_readme_lists_every_example():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    missing = [name for name in ALL if f"`{name}`" not in text]
    assert not missing, missing


# ------------------------------------------------------- plane double pendulum
def textbook_double_pendulum(m1c1, i1, m2, l1, c2, i2, g, y_abs):
    """Mass matrix and accelerations of a plane double pendulum in absolute angles
    theta1, theta2 (from the downward vertical): rod 1 with first moment m1c1 and
    moment i1 about its pivot, rod 2 of mass m2 with its centre of mass c2 from the
    joint, central moment i2, the joint at l1 from the pivot. Point masses:
    m1c1 = m1 l1, i1 = m1 l1^2, c2 = l2, i2 = 0 (the textbook's
    M = [[(m1 + m2) l1^2, m2 l1 l2 cos(theta1 - theta2)], [., m2 l2^2]])."""
    t1, t2, w1, w2 = y_abs
    d = t1 - t2
    M = np.array([[i1 + m2 * l1**2, m2 * l1 * c2 * math.cos(d)],
                  [m2 * l1 * c2 * math.cos(d), m2 * c2**2 + i2]])
    rhs = -np.array([m2 * l1 * c2 * math.sin(d) * w2**2 + (m1c1 + m2 * l1) * g * math.sin(t1),
                     -m2 * l1 * c2 * math.sin(d) * w1**2 + m2 * c2 * g * math.sin(t2)])
    return M, np.linalg.solve(M, rhs)


def random_states(n=25):
    rng = np.random.default_rng(RNG_SEED)
    return [np.concatenate([rng.uniform(-math.pi, math.pi, 2), rng.uniform(-5, 5, 2)])
            for _ in range(n)]


def check_against_textbook(model, m1c1, i1, m2, l1, c2, i2, g):
    for y in random_states():
        theta, phi, theta_dot, phi_dot = y
        y_abs = (theta, theta + phi, theta_dot, theta_dot + phi_dot)
        M_abs, acc_abs = textbook_double_pendulum(m1c1, i1, m2, l1, c2, i2, g, y_abs)
        np.testing.assert_allclose(model.mass_matrix(phi), S.T @ M_abs @ S,
                                   rtol=1e-12, atol=1e-14)
        expected = [acc_abs[0], acc_abs[1] - acc_abs[0]]
        np.testing.assert_allclose(model.acceleration(y)[2:], expected, rtol=1e-10,
                                   atol=1e-10 * (1 + np.max(np.abs(expected))))
        # the rates pass through unchanged (measured difference 0)
        np.testing.assert_allclose(model.acceleration(y)[:2], [theta_dot, phi_dot], rtol=0,
                                   atol=0)


def test_point_mass_double_pendulum_is_the_textbook_one():
    """examples/double_pendulum_point_masses.toml: the textbook's mass matrix
    [[(m1 + m2) l1^2, m2 l1 l2 cos(theta1 - theta2)], [., m2 l2^2]] in absolute
    angles, and its equations of motion, at random states."""
    p = load_config(EXAMPLES / "double_pendulum_point_masses.toml").params
    assert (p.tilt, p.axis_angle) == (math.pi / 2, 0.0)
    assert p.body1.com == p.body1.length and p.body1.inertia_z == 0.0
    assert p.body2.com == p.body2.length and p.body2.inertia == (0.0, 0.0, 0.0)
    m1, l1, m2, l2 = p.body1.mass, p.body1.length, p.body2.mass, p.body2.length
    model = Model(p)
    for phi in np.random.default_rng(RNG_SEED).uniform(-math.pi, math.pi, 10):
        M_abs = np.array([[(m1 + m2) * l1**2, m2 * l1 * l2 * math.cos(-phi)],
                          [m2 * l1 * l2 * math.cos(-phi), m2 * l2**2]])
        np.testing.assert_allclose(model.mass_matrix(phi), S.T @ M_abs @ S, rtol=1e-12,
                                   atol=0)
    check_against_textbook(model, m1 * l1, m1 * l1**2, m2, l1, l2, 0.0, p.g)


def test_rod_double_pendulum_is_the_textbook_one():
    """examples/double_pendulum_rods.toml: two identical uniform rods (m, l), whose
    textbook Lagrangian is T = m l^2 / 6 (4 w1^2 + w2^2 + 3 w1 w2 cos(theta1 - theta2)),
    V = -m g l / 2 (3 cos theta1 + cos theta2)."""
    p = load_config(EXAMPLES / "double_pendulum_rods.toml").params
    assert (p.tilt, p.axis_angle) == (math.pi / 2, 0.0)
    m, l = p.body1.mass, p.body1.length
    assert (p.body2.mass, p.body2.length) == (m, l)  # identical rods
    # T and V above, read as the general form: i1 = m l^2 / 3 about the pivot,
    # c2 = l / 2, i2 = m l^2 / 12 about the centre
    check_against_textbook(Model(p), m * l / 2, m * l**2 / 3, m, l, l / 2, m * l**2 / 12, p.g)


def test_the_plane_double_pendulum_keeps_its_plane_and_its_energy():
    """The run stays in the plane x0 = 0 (both joint axes along x0)."""
    cfg = from_dict(shortened("double_pendulum_rods.toml", 2.0))
    traj = simulate(cfg.params, cfg.y0, **cfg.simulate_kwargs())
    model = Model(cfg.params)
    x = np.array([model.kinematics(y)[:3, 0] for y in traj.y])  # O2, G1, G2
    assert np.max(np.abs(x)) < 1e-12
    assert traj.energy_drift < 1e-9
    assert not traj.p_theta_conserved


# ------------------------------------------------------------------ tilted axis
def Ry(b):
    c, s = math.cos(b), math.sin(b)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def Rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def gravity_torque(p, y):
    """z1 . sum r_Gi x (-m_i g z0): the torque of the weights about the fixed axis,
    from the geometry of docs/theory.md (frame 1 = Y(tilt) Z(theta), frame 2 =
    frame 1 X(L1) Y(axis_angle) Z(phi)), computed here."""
    R1 = Ry(p.tilt) @ Rz(y[0])
    R2 = R1 @ Ry(p.axis_angle) @ Rz(y[1])
    r_g1 = R1 @ [p.body1.com, 0.0, 0.0]
    r_g2 = R1 @ [p.body1.length, 0.0, 0.0] + R2 @ [p.body2.com, 0.0, 0.0]
    z1 = R1 @ [0.0, 0.0, 1.0]
    weight = [0.0, 0.0, -p.g]
    return float(z1 @ (p.body1.mass * np.cross(r_g1, weight)
                       + p.body2.mass * np.cross(r_g2, weight)))


def test_tilted_axis_p_theta_changes_by_the_gravity_torque():
    """examples/tilted.toml: p_theta is not conserved; it changes at the rate of the
    gravity torque about the tilted axis (d p_theta / dt = Q_theta), which a wrong
    tilt, sign or moment would break."""
    cfg = load_config(EXAMPLES / "tilted.toml")
    p = cfg.params
    assert 0 < p.tilt < math.pi / 2
    h = 1e-3
    traj = simulate(p, cfg.y0, 2.0, method="dop853", rtol=1e-12, atol=1e-12, output_dt=h)
    assert traj.success and not traj.p_theta_conserved
    rate = (traj.p_theta[2:] - traj.p_theta[:-2]) / (2 * h)  # O(h^2) = 1e-6
    torque = np.array([gravity_torque(p, y) for y in traj.y[1:-1]])
    assert np.max(np.abs(torque)) > 1.0  # a real torque, not a vanishing one
    assert np.max(np.abs(rate - torque)) < 1e-5 * np.max(np.abs(torque))
    lo, hi = traj.p_theta_range
    assert hi - lo > 1.0  # it moves, by physics
    assert traj.energy_drift < 1e-9


# --------------------------------------------------------------- Furuta (QUBE)
#: Quanser QUBE-Servo 2 rotary pendulum module, as published (see the example).
QUBE = {"arm_mass": 0.095, "arm_length": 0.085, "link_mass": 0.024, "link_length": 0.129}


def test_furuta_example_has_the_published_data():
    p = load_config(EXAMPLES / "furuta_qube_servo2.toml").params
    assert (p.body1.mass, p.body1.length) == (QUBE["arm_mass"], QUBE["arm_length"])
    assert (p.body2.mass, p.body2.length) == (QUBE["link_mass"], QUBE["link_length"])
    assert (p.tilt, p.axis_angle) == (0.0, math.pi / 2)


def test_furuta_small_oscillation_period():
    """Small oscillations of the link about hanging down, the arm free: the
    linearised textbook Furuta equations (arm and link uniform rods pivoted at an
    end, J0 = m_r L_r^2 / 3, J2 = m_p L_p^2 / 3, l_p = L_p / 2) give
    w^2 = m_p g l_p (J0 + m_p L_r^2) / ((J0 + m_p L_r^2) J2 - (m_p L_r l_p)^2)."""
    mr, Lr, mp, Lp = (QUBE[k] for k in ("arm_mass", "arm_length", "link_mass", "link_length"))
    cfg = load_config(EXAMPLES / "furuta_qube_servo2.toml")
    g = cfg.params.g
    J0, J2, lp = mr * Lr**2 / 3, mp * Lp**2 / 3, Lp / 2
    a = J0 + mp * Lr**2
    period = 2 * math.pi / math.sqrt(mp * g * lp * a / (a * J2 - (mp * Lr * lp) ** 2))
    traj = simulate(cfg.params, (0.0, 1e-4, 0.0, 0.0), 12 * period, method="dop853",
                    rtol=1e-12, atol=1e-14, output_dt=period / 400)
    crossings = zero_crossings(traj.t, traj.phi, direction=-1)
    assert crossings.size >= 10
    measured = float(np.mean(np.diff(crossings)))
    # the arm's coupling shortens the period below that of the link on a fixed arm
    assert measured < 2 * math.pi / math.sqrt(mp * g * lp / J2)
    # measured relative difference 2.2e-9, bound 1e-6 (margin ~450x)
    assert measured == pytest.approx(period, rel=1e-6, abs=0)
