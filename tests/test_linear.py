"""Equilibria and linearisation against hand derivations and the nonlinear flow."""

import math

import numpy as np
import pytest
import scipy.linalg

from spatial_pendulum.analysis import linear
from spatial_pendulum.errors import SolverError
from spatial_pendulum.model.compiled import Model
from spatial_pendulum.model.params import PendulumParams
from spatial_pendulum.simulation.simulate import simulate


def test_seed_equilibria_and_normal_modes_by_hand(seed_params):
    """Uniform rods 1 kg 1 m, tilt 0, axis angle pi/2. By hand at phi = 0:
    A = J_G1 + M1 xi1^2 + M2 L1^2 = 1/12 + 1/4 + 1 = 4/3, B = M2 L1 xi2 = 1/2,
    C = J_z2 + M2 xi2^2 = 1/3; V = -M2 g xi2 cos(phi), so K = diag(0, M2 g xi2)
    and omega^2 = M2 g xi2 / (C - B^2/A) = 4.905 * 48 / 7. At phi = pi B = -1/2
    and K = diag(0, -M2 g xi2): the same rate, unstable."""
    eqs = linear.equilibria(seed_params)
    assert [(e.theta, round(e.phi, 15), e.free) for e in eqs] == [
        (0.0, 0.0, ("theta",)), (0.0, round(math.pi, 15), ("theta",))]
    assert eqs[0].potential == pytest.approx(-4.905, rel=1e-15, abs=0)
    omega = math.sqrt(4.905 * 48 / 7)
    hang = linear.normal_modes(seed_params)
    assert hang.equilibrium == eqs[0]
    assert hang.kinds == ("neutral", "oscillatory") and hang.stable
    assert hang.frequencies[0] == 0.0
    assert hang.frequencies[1] == pytest.approx(omega, rel=1e-14, abs=0)
    assert np.allclose(hang.M, [[4 / 3, 0.5], [0.5, 1 / 3]], rtol=1e-15, atol=0)
    # K = -M dq_ddot/dq: rounding of products of O(5) numbers, ~1e-15
    assert np.allclose(hang.K, [[0, 0], [0, 4.905]], rtol=1e-14, atol=1e-14)
    ev = hang.eigenvalues
    assert np.allclose(np.sort(ev.imag), [-omega, 0, 0, omega], rtol=1e-12, atol=1e-12)
    assert np.abs(ev.real).max() <= 1e-12
    inv = linear.linearize(seed_params, eqs[1])
    assert not inv.stable and inv.kinds == ("unstable", "neutral")
    assert inv.growth_rates[0] == pytest.approx(omega, rel=1e-14, abs=0)
    assert math.isnan(inv.frequencies[0])


def test_state_space_matrices_are_the_derivatives_of_the_rhs(asym_params):
    """A against central differences of the compiled rhs (step 1e-6: truncation
    ~1e-12, rounding ~1e-10 relative); B = [[0], [M^-1]]."""
    model = Model(asym_params)
    for eq in linear.equilibria(asym_params):
        lin = linear.linearize(model, eq)
        y = eq.y
        fd = np.empty((4, 4))
        for j in range(4):
            e = np.zeros(4)
            e[j] = 1e-6
            fd[:, j] = (model.acceleration(y + e) - model.acceleration(y - e)) / 2e-6
        assert np.allclose(lin.A, fd, rtol=1e-8, atol=1e-8)
        assert np.array_equal(lin.B[:2], np.zeros((2, 2)))
        assert np.allclose(lin.B[2:] @ lin.M, np.eye(2), rtol=0, atol=1e-14)
        # eigenvalues of A are +-sqrt(-lambda) of K v = lambda M v
        lam = lin.squared_frequencies
        expect = np.concatenate([np.sqrt(-lam + 0j), -np.sqrt(-lam + 0j)])
        key = lambda z: (round(z.real, 8), round(z.imag, 8))  # noqa: E731
        got = np.array(sorted(lin.eigenvalues, key=key))
        assert np.allclose(got, sorted(expect, key=key), rtol=1e-10, atol=1e-10)
        # M-orthonormal mode shapes: rounding of eigh, measured <= 5.8e-16
        assert np.allclose(lin.mode_shapes.T @ lin.M @ lin.mode_shapes, np.eye(2),
                           rtol=0, atol=1e-14)


def test_tilted_axis_has_four_isolated_equilibria(asym_params):
    """With a tilted axis V(theta, phi) is a trigonometric polynomial on the torus:
    a minimum, a maximum and two saddles (Morse: #min - #saddle + #max = 0)."""
    model = Model(asym_params)
    eqs = linear.equilibria(asym_params)
    assert len(eqs) == 4 and all(e.free == () for e in eqs)
    for e in eqs:
        assert np.abs(model.acceleration(e.y)[2:]).max() <= 1e-12
    kinds = [linear.linearize(asym_params, e).kinds for e in eqs]
    assert kinds[0] == ("oscillatory", "oscillatory")
    assert kinds[-1] == ("unstable", "unstable")
    assert sorted(kinds[1:3]) == [("unstable", "oscillatory")] * 2
    assert linear.hanging_equilibrium(asym_params) == eqs[0]


def test_linear_flow_predicts_small_nonlinear_motions(asym_params):
    """y(t) - y* = expm(A t) dy0 + O(|dy0|^2): with |dy0| = 1e-6 the remainder is
    ~1e-12 * |second derivatives| ~ 1e-11 over 0.5 s."""
    lin = linear.normal_modes(asym_params)
    dy0 = 1e-6 * np.array([0.3, -0.7, 0.5, 0.2])
    t = 0.5
    run = simulate(asym_params, lin.equilibrium.y + dy0, t, t_eval=[t], rtol=1e-13, atol=1e-16)
    pred = lin.equilibrium.y + scipy.linalg.expm(lin.A * t) @ dy0
    assert np.abs(run.y[-1] - pred).max() <= 1e-10
    assert np.abs(run.y[-1] - lin.equilibrium.y).max() >= 1e-7  # it did move


def test_no_gravity_every_state_of_rest_is_an_equilibrium():
    params = PendulumParams.uniform_rods(mass1=1, length1=1, mass2=1, length2=1, g=0.0)
    (eq,) = linear.equilibria(params)
    assert eq.free == ("theta", "phi")
    lin = linear.normal_modes(params)
    assert lin.kinds == ("neutral", "neutral") and lin.stable
    assert np.array_equal(lin.frequencies, [0.0, 0.0])


def test_linearize_refuses_a_state_that_is_not_an_equilibrium(seed_params):
    with pytest.raises(SolverError, match="not an equilibrium"):
        linear.linearize(seed_params, linear.Equilibrium(0.0, 1.0, 0.0))
