"""The generated, compiled equations against the symbolic derivation."""

import math

import numpy as np
import pytest
import sympy as sp

from spatial_pendulum.model import _equations
from spatial_pendulum.model.compiled import Model
from spatial_pendulum.model.params import Body1, Body2, PendulumParams
from spatial_pendulum.symbolic import codegen
from spatial_pendulum.symbolic import derive as d

STATE = (d.theta, d.phi, d.theta_d, d.phi_d)


def test_generated_module_is_up_to_date():
    """_equations.py must be exactly what the derivation generates now."""
    assert codegen.TARGET.read_text() == codegen.generate(), (
        "run: python -m spatial_pendulum.symbolic.codegen"
    )


def test_parameter_order_matches_params_vector(asym_params):
    names = _equations.PARAMETERS
    v = dict(zip(names, asym_params.vector, strict=True))
    assert v["M1"] == asym_params.body1.mass and v["xi2"] == asym_params.body2.com
    assert v["cos_tau"] == math.cos(asym_params.tilt)
    assert v["sin_alpha"] == math.sin(asym_params.axis_angle)


def test_index_constants_agree_with_parameters(asym_params):
    """One IDX_<name> per parameter, equal to its position; no other IDX_ names."""
    idx = {k: v for k, v in vars(_equations).items() if k.startswith("IDX_")}
    assert idx == {f"IDX_{n}": i for i, n in enumerate(_equations.PARAMETERS)}
    assert len(idx) == 14
    v = asym_params.vector
    jx, jy, jz = asym_params.effective_inertia2
    assert v[_equations.IDX_M1] == asym_params.body1.mass
    assert v[_equations.IDX_L1] == asym_params.body1.length
    assert v[_equations.IDX_xi1] == asym_params.body1.com
    assert v[_equations.IDX_J_G1] == asym_params.body1.inertia_z
    assert v[_equations.IDX_M2] == asym_params.body2.mass
    assert v[_equations.IDX_xi2] == asym_params.body2.com
    assert (v[_equations.IDX_J_x2], v[_equations.IDX_J_y2], v[_equations.IDX_J_z2]) == (jx, jy, jz)
    assert v[_equations.IDX_g] == asym_params.g
    assert v[_equations.IDX_cos_tau] == math.cos(asym_params.tilt)
    assert v[_equations.IDX_sin_tau] == math.sin(asym_params.tilt)
    assert v[_equations.IDX_cos_alpha] == math.cos(asym_params.axis_angle)
    assert v[_equations.IDX_sin_alpha] == math.sin(asym_params.axis_angle)


def test_units_tables_cover_the_state_and_the_parameters():
    assert _equations.STATE == ("theta", "phi", "theta_dot", "phi_dot")
    assert dict(_equations.STATE_UNITS) == {
        "theta": "rad", "phi": "rad", "theta_dot": "rad/s", "phi_dot": "rad/s"}
    assert tuple(_equations.STATE_UNITS) == _equations.STATE
    assert tuple(_equations.PARAMETER_UNITS) == _equations.PARAMETERS
    inertia, length = "kg m^2", "m"
    assert dict(_equations.PARAMETER_UNITS) == {
        "M1": "kg", "L1": length, "xi1": length, "J_G1": inertia,
        "M2": "kg", "xi2": length, "J_x2": inertia, "J_y2": inertia, "J_z2": inertia,
        "g": "m/s^2",
        "cos_tau": "1", "sin_tau": "1", "cos_alpha": "1", "sin_alpha": "1",
    }
    with pytest.raises(TypeError):
        _equations.STATE_UNITS["theta"] = "deg"  # type: ignore[index]


def test_trajectory_names_and_units_come_from_the_generated_tables():
    from spatial_pendulum.simulation import trajectory

    assert trajectory.STATE_NAMES == _equations.STATE
    assert list(trajectory.UNITS) == ["t", *_equations.STATE, "energy", "p_theta"]
    assert all(trajectory.UNITS[n] == _equations.STATE_UNITS[n] for n in _equations.STATE)
    assert trajectory.UNITS["t"] == "s" and trajectory.UNITS["energy"] == "J"


def test_generator_refuses_a_symbol_without_a_unit(monkeypatch):
    units = dict(codegen.UNITS)
    del units[d.xi2]
    monkeypatch.setattr(codegen, "UNITS", units)
    with pytest.raises(AssertionError, match="no unit given for xi2"):
        codegen.generate()


def test_parameter_vector_is_built_by_name():
    from spatial_pendulum.model.params import parameter_vector

    names = _equations.PARAMETERS
    backwards = {n: float(i) for i, n in reversed(list(enumerate(names)))}  # other order
    assert next(iter(backwards)) == "sin_alpha"
    assert parameter_vector(backwards) == tuple(float(i) for i in range(14))
    with pytest.raises(ValueError, match=r"missing \['g'\], unknown \['G'\]"):
        parameter_vector({("G" if n == "g" else n): 1.0 for n in names})


def _random_params(rng) -> PendulumParams:
    m1, m2 = rng.uniform(0.1, 3.0, 2)
    l1, l2 = rng.uniform(0.1, 2.0, 2)
    jy = rng.uniform(0.0, 0.2) * m2 * l2**2
    jz = jy * rng.uniform(0.5, 1.0)
    jx = rng.uniform(abs(jy - jz), jy + jz)
    return PendulumParams(
        Body1(m1, l1, rng.uniform(0.05, 1.0) * l1, rng.uniform(0, 0.1) * m1 * l1**2),
        Body2(m2, l2, rng.uniform(0.05, 1.0) * l2, (jx, jy, jz)),
        g=rng.uniform(1.0, 20.0),
        tilt=rng.uniform(0, math.pi),
        axis_angle=rng.uniform(0, math.pi),
    )


def _lambdified():
    eq = d.derive()
    args = (STATE, d.PARAMETERS)
    acc = sp.lambdify(args, list(eq.accelerations()), "math")
    energy = sp.lambdify(args, eq.T + eq.V, "math")
    ptheta = sp.lambdify(args, eq.p[0], "math")
    jac = sp.lambdify(
        args, sp.Matrix([*d.qd, *eq.accelerations()]).jacobian(STATE).tolist(), "math"
    )
    return acc, energy, ptheta, jac


def _symbolic_parameters(p: PendulumParams):
    jx, jy, jz = p.effective_inertia2
    return (p.body1.mass, p.body1.length, p.body1.com, p.body1.inertia_z, p.body2.mass,
            p.body2.com, jx, jy, jz, p.g, p.tilt, p.axis_angle)


def test_compiled_rhs_energy_momentum_jacobian_match_lambdified_symbolic(rng):
    """At random states and random parameters of the whole family, the compiled
    functions equal the lambdified symbolic expressions to 1e-12 relative: both
    evaluate the same formulas in double precision; differences are rounding of
    O(10) operations on O(1) terms, ~1e-15, and cancellation in f can amplify
    that by the condition of M (<= 1e3 for these parameters)."""
    acc, energy, ptheta, jac = _lambdified()
    for _ in range(40):
        params = _random_params(rng)
        model = Model(params)
        sym_p = _symbolic_parameters(params)
        for _ in range(5):
            y = np.concatenate([rng.uniform(-math.pi, math.pi, 2), rng.uniform(-5, 5, 2)])
            ref = np.array([y[2], y[3], *acc(tuple(y), sym_p)])
            got = model.acceleration(y)
            scale = np.max(np.abs(ref)) + 1.0
            np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12 * scale)
            e_ref = energy(tuple(y), sym_p)
            assert model.energy(y) == pytest.approx(e_ref, rel=1e-12, abs=1e-12)
            assert model.p_theta(y) == pytest.approx(ptheta(tuple(y), sym_p), rel=1e-12,
                                                     abs=1e-12)
            J_ref = np.array(jac(tuple(y), sym_p), dtype=float)
            np.testing.assert_allclose(model.jacobian(y), J_ref, rtol=0,
                                       atol=1e-11 * (np.max(np.abs(J_ref)) + 1.0))


def test_compiled_rhs_seed_case_against_eq19_by_hand(seed_params):
    """A hand evaluation of eq. 19 with the thin-rod term, at one state."""
    th, ph, thd, phd = 0.3, 0.7, -1.1, 2.3
    m, L, xi = 1.0, 1.0, 0.5
    jrod = m * L**2 / 12
    A = jrod + m * xi**2 + m * L**2 + (m * xi**2 + jrod) * math.sin(ph) ** 2
    B = m * L * xi * math.cos(ph)
    C = jrod + m * xi**2
    k = m * xi**2 + jrod  # M2 xi2^2 + J_y2 - J_x2
    f0 = m * L * xi * phd**2 * math.sin(ph) - 2 * k * thd * phd * math.sin(ph) * math.cos(ph)
    f1 = k * thd**2 * math.sin(ph) * math.cos(ph) - m * 9.81 * xi * math.sin(ph)
    qdd = np.linalg.solve([[A, B], [B, C]], [f0, f1])
    got = Model(seed_params).acceleration([th, ph, thd, phd])
    np.testing.assert_allclose(got, [thd, phd, *qdd], rtol=1e-13, atol=0)


def test_jacobian_against_central_differences(asym_params):
    """Central differences with step h have error O(h^2 f''') ~ 1e-10 for h = 1e-5
    plus rounding O(eps/h) ~ 1e-11: agreement to 1e-8 relative."""
    model = Model(asym_params)
    y = np.array([0.4, -1.2, 0.8, -2.1])
    J = model.jacobian(y)
    h = 1e-5
    for k in range(4):
        e = np.zeros(4)
        e[k] = h
        col = (model.acceleration(y + e) - model.acceleration(y - e)) / (2 * h)
        np.testing.assert_allclose(J[:, k], col, rtol=1e-8, atol=1e-8)


def test_simulation_path_does_not_import_sympy():
    import subprocess
    import sys

    code = (
        "import sys, spatial_pendulum as sp\n"
        "p = sp.PendulumParams.uniform_rods(mass1=1, length1=1, mass2=1, length2=1)\n"
        "sp.simulate(p, [0, 1, 0, 0], 0.1)\n"
        "assert 'sympy' not in sys.modules, 'sympy imported'\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
