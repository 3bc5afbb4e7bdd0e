"""The implicit midpoint kernel and the canonical form of the pendulum."""

import itertools
import math

import numba as nb
import numpy as np
import pytest

import kernel_calls as KC
from helpers import SEED_Y0
from spatial_pendulum.analysis import exact
from spatial_pendulum.integrate import midpoint as MP
from spatial_pendulum.integrate.errors import SolverError
from spatial_pendulum.integrate.signatures import JAC_SIGNATURE, MESSAGES, RHS_SIGNATURE
from spatial_pendulum.model import canonical as hamiltonian
from spatial_pendulum.model.compiled import Model
from spatial_pendulum.model.compiled import jac as y_jac
from spatial_pendulum.model.compiled import rhs as y_rhs
from spatial_pendulum.model.params import PendulumParams
from spatial_pendulum.simulation.simulate import simulate

#: Symplectic form in x = (q, p).
J2 = np.block([[np.zeros((2, 2)), np.eye(2)], [-np.eye(2), np.zeros((2, 2))]])


@nb.njit(RHS_SIGNATURE)
def _osc_rhs(t, x, p, out):
    out[0] = x[1]
    out[1] = -x[0]


@nb.njit(JAC_SIGNATURE)
def _osc_jac(t, x, p, out):
    out[0, 0] = 0.0
    out[0, 1] = 1.0
    out[1, 0] = -1.0
    out[1, 1] = 0.0


def _run(rhs, jac, x0, h, n, p, *, chunks=(None,), out_map=MP.identity_map, max_iter=MP.MAX_ITER):
    """n steps of size h with the kernel, in the given chunks; returns the final
    state, info, stats and the samples at every step end."""
    x = np.array(x0, dtype=float)
    s = np.empty(x.size)
    rhs(0.0, x, p, s)
    comp = np.zeros(x.size)
    W = np.empty((x.size, x.size))
    piv = np.empty(x.size, dtype=np.int64)
    t_out = h * np.arange(1, n + 1)
    y_out = np.empty((n, x.size))
    info = KC.new_info()
    stats = np.zeros(3, dtype=np.int64)
    k = 0
    edges = [0, *[c for c in chunks if c is not None], n]
    for i0, i1 in itertools.pairwise(edges):
        k = KC.midpoint_chunk(rhs, jac, out_map, x, s, comp, W, piv, p, 0.0, h, i0, i1, t_out,
                              y_out, k, MP.NEWTON_RTOL, MP.NEWTON_ATOL, max_iter, info, stats)
    return x, info, stats, y_out[:k]


def test_oscillator_is_the_exact_cayley_rotation():
    """For x' = J x the midpoint step is the Cayley transform, a rotation by
    2 atan(h/2) exactly: |x| is conserved to rounding (a quadratic invariant) and
    the phase after n steps is n 2 atan(h/2). Rounding over 10^5 steps with
    compensated summation: ~sqrt(n) eps ~ 1e-13."""
    h, n = 0.01, 100_000
    x, info, stats, ys = _run(_osc_rhs, _osc_jac, [1.0, 0.0], h, n, np.zeros(1))
    assert info[0] == 0 and info[1] == n  # status OK
    r = np.hypot(ys[:, 0], ys[:, 1])
    assert np.abs(r - 1.0).max() <= 1e-13
    ang = n * 2 * math.atan(h / 2)
    assert np.allclose(x, [math.cos(ang), -math.sin(ang)], rtol=0, atol=1e-12)
    # a linear problem with the exact, constant Jacobian: one Newton matrix for the
    # whole run, one iteration per step plus the one that verifies it
    assert stats[1] <= 2 * n and stats[0] == 1


def test_chunks_do_not_change_a_bit(seed_params):
    p = np.array(seed_params.vector)
    x0 = np.empty(4)
    hamiltonian.to_canonical(0.0, np.array([0.1, 0.9, 0.5, -1.0]), p, x0)
    one = _run(hamiltonian.rhs, hamiltonian.jac, x0, 1e-3, 3000, p)
    three = _run(hamiltonian.rhs, hamiltonian.jac, x0, 1e-3, 3000, p, chunks=(7, 1234))
    assert np.array_equal(one[0], three[0]) and np.array_equal(one[3], three[3])


def test_canonical_field_is_the_hamiltonian_vector_field(asym_params):
    """dx/dt = J grad H(x) with H = p^T M^-1 p / 2 + V, against central
    differences of H (step 1e-5: truncation ~1e-10 * |H'''|, rounding ~1e-11)."""
    p = np.array(asym_params.vector)
    rng = np.random.default_rng(7)
    for _ in range(5):
        y = rng.normal(size=4) * [2, 2, 3, 3]
        x = np.empty(4)
        hamiltonian.to_canonical(0.0, y, p, x)
        back = np.empty(4)
        hamiltonian.to_state(0.0, x, p, back)
        assert np.allclose(back, y, rtol=1e-14, atol=1e-14)
        # measured |difference| <= 1.7e-17 on |p_theta| 0.003-1.1; the abs 1e-15 floor (was
        # the default 1e-12) keeps a p_theta near 0 from failing on rounding alone
        assert x[2] == pytest.approx(Model(asym_params).p_theta(y), rel=1e-14, abs=1e-15)
        F = np.empty(4)
        hamiltonian.rhs(0.0, x, p, F)
        grad = np.empty(4)
        for j in range(4):
            e = np.zeros(4)
            e[j] = 1e-5
            grad[j] = (hamiltonian.hamiltonian(x + e, p) - hamiltonian.hamiltonian(x - e, p)) / 2e-5
        assert np.allclose(F, J2 @ grad, rtol=1e-8, atol=1e-8)
        # and q_dot from the field is the velocity of y
        assert np.allclose(F[:2], y[2:], rtol=1e-14, atol=1e-14)


def _step_jacobian(step, x0):
    D = np.empty((4, 4))
    for j in range(4):
        e = np.zeros(4)
        e[j] = 1e-5
        D[:, j] = (step(x0 + e) - step(x0 - e)) / 2e-5
    return D


def test_midpoint_is_symplectic_in_canonical_coordinates_only(seed_params):
    """The one-step map Phi satisfies Phi^T J Phi = J (central differences, step
    1e-5: error ~1e-10). The same rule applied to y = (q, q_dot) is not
    symplectic: its defect is O(h^3) (measured 7e-4 at h = 0.025, 8e-2 at
    h = 0.1) because M depends on phi; hence the canonical form."""
    p = np.array(seed_params.vector)
    x0 = np.array([0.3, 0.8, 1.1, -0.4])
    h = 0.05

    def canonical(x):
        return _run(hamiltonian.rhs, hamiltonian.jac, x, h, 1, p)[0]

    def velocity_form(x):
        y = np.empty(4)
        hamiltonian.to_state(0.0, np.array(x), p, y)
        y1 = _run(y_rhs, y_jac, y, h, 1, p)[0]
        x1 = np.empty(4)
        hamiltonian.to_canonical(0.0, y1, p, x1)
        return x1

    D = _step_jacobian(canonical, x0)
    assert np.abs(D.T @ J2 @ D - J2).max() <= 1e-9
    D = _step_jacobian(velocity_form, x0)
    assert np.abs(D.T @ J2 @ D - J2).max() >= 1e-3


def test_a_converged_step_solves_the_midpoint_equation(asym_params):
    """x1 - x0 = h F((x0 + x1)/2) to the Newton tolerance (rtol = atol = 1e-14 on
    the residual of z; |x| ~ 1, so the residual of the step is ~2e-14)."""
    p = np.array(asym_params.vector)
    x0 = np.array([0.3, -0.8, 0.4, 0.9])
    h = 0.02
    x1 = _run(hamiltonian.rhs, hamiltonian.jac, x0, h, 1, p)[0]
    F = np.empty(4)
    hamiltonian.rhs(0.0, 0.5 * (x0 + x1), p, F)
    assert np.abs(x1 - x0 - h * F).max() <= 1e-13


def test_order_two_against_the_exact_solution(seed_params):
    """Global error at t = 1 s falls by 4 per halving of dt (order 2); ratios
    within 4 (1 +- 0.05) once dt omega << 1."""
    y0 = (0.2, 0.5, 2.0, 0.3)
    ref = exact.orbit(seed_params, y0).state(1.0)[0]
    err = [np.abs(simulate(seed_params, y0, 1.0, method="midpoint", dt=dt,
                           output_dt=1.0).y[-1] - ref).max()
           for dt in (4e-3, 2e-3, 1e-3)]
    assert err[0] / err[1] == pytest.approx(4.0, rel=0.05, abs=0)
    assert err[1] / err[2] == pytest.approx(4.0, rel=0.05, abs=0)


def test_energy_stays_bounded_over_a_million_steps():
    """The seed case, dt = 1e-3 s, 10^6 steps (~690 periods). A symplectic method
    keeps the energy error O(dt^2) for all time: its maximum over the last tenth
    of the run is no larger than over the first tenth (a linear drift would make
    it ~10 times larger; rounding, a random walk, adds ~sqrt(1e6) eps |E| ~ 3e-13
    J). The bound is O(dt^2): twice the step gives 4 times the error (the first
    correction of the modified Hamiltonian, H + dt^2 H_2, dominates; +-5%).
    p_theta is linear in x, so midpoint conserves it to rounding."""
    params = PendulumParams.uniform_rods(mass1=1.0, length1=1.0, mass2=1.0, length2=1.0)
    y0 = (0.0, 1.0, 1.0, 0.0)
    run = simulate(params, y0, 1000.0, method="midpoint", dt=1e-3, output_dt=0.01)
    assert run.success and run.nsteps == 10**6
    dE = np.abs(run.energy - run.energy[0])
    n = dE.size // 10
    first, last = dE[:n].max(), dE[-n:].max()
    assert last <= 1.1 * first + 1e-12
    coarse = simulate(params, y0, 100.0, method="midpoint", dt=2e-3, output_dt=0.01)
    assert np.abs(coarse.energy - coarse.energy[0]).max() / first == pytest.approx(4.0,
                                                                                   rel=0.05, abs=0)
    assert run.p_theta_drift <= 1e-12
    # the kept Newton matrix contracts by <= REFRESH_RATIO = 0.01 per iteration:
    # from the predictor's error, (h^2/2) |dF/dt| ~ 1e-5, to the tolerance 1e-14
    # takes <= 5 iterations, plus the one that verifies convergence (measured: 4.4
    # per step on average, one Newton matrix for the whole run)
    assert run.stats["newton_iterations"] <= 6 * run.nsteps


def test_nonconvergence_is_reported(seed_params):
    p = np.array(seed_params.vector)
    x0 = np.empty(4)
    hamiltonian.to_canonical(0.0, np.array(SEED_Y0), p, x0)
    _, info, _, ys = _run(hamiltonian.rhs, hamiltonian.jac, x0, 0.05, 10, p, max_iter=1)
    assert info[0] == MP.NOT_CONVERGED and ys.shape[0] == 0
    assert MP.NOT_CONVERGED in MESSAGES


def test_simulate_midpoint_settings_and_validation(seed_params):
    run = simulate(seed_params, SEED_Y0, 1.0, method="midpoint", dt=0.03, output_dt=0.1)
    # 1 s in 34 equal steps: measured difference 0 (bound: a few ulps)
    assert run.method == "midpoint"
    assert run.settings["dt_used"] == pytest.approx(1 / 34, rel=1e-14, abs=0)
    assert run.settings["newton_rtol"] == MP.NEWTON_RTOL
    assert run.t.size == 11 and np.array_equal(run.y[0], SEED_Y0)
    with pytest.raises(SolverError, match="dt is required by method 'midpoint'"):
        simulate(seed_params, SEED_Y0, 1.0, method="midpoint")


@pytest.mark.parametrize(("tilt", "axis_angle", "name"), [
    (0.0, math.pi / 2, "vertical"), (math.pi / 2, 0.0, "planar"), (0.4, 1.1, "general")])
def test_canonical_field_from_the_specialised_equations(asym_params, tilt, axis_angle, name):
    """The symplectic runs' field is built from the equations ``Model.system()`` uses
    (the specialised ones where the geometry has them), and it is still J grad H with H
    from the *general* energy (central differences of H as above: bound 1e-8, measured
    <= 9.2e-11), equal to the general canonical field to rounding (measured <= 1.4e-15 on
    max |F| = 4.7; bound 1e-14 max |F|, margin 35); its Jacobian the forward differences
    of :func:`canonical.rhs` (relative error ~ sqrt(eps) |F''| / |F'|: measured <= 6.4e-9
    of max(1, max |DF|) against central differences; bound 1e-7)."""
    params = PendulumParams(asym_params.body1, asym_params.body2, g=9.81, tilt=tilt,
                            axis_angle=axis_angle)
    model = Model(params)
    sys_c = hamiltonian.canonical_system(model)
    assert (sys_c.field, sys_c.jac) == hamiltonian.FUNCTIONS[name]
    assert (name == "general") == (sys_c.field is hamiltonian.rhs)
    p = model.p
    rng = np.random.default_rng(11)
    for _ in range(5):
        y = rng.normal(size=4) * [2, 2, 3, 3]
        x = np.empty(4)
        hamiltonian.to_canonical(0.0, y, p, x)
        F = np.empty(4)
        sys_c.field(0.0, x, p, F)
        grad = np.empty(4)
        for j in range(4):
            e = np.zeros(4)
            e[j] = 1e-5
            grad[j] = (hamiltonian.hamiltonian(x + e, p) - hamiltonian.hamiltonian(x - e, p)) / 2e-5
        np.testing.assert_allclose(F, J2 @ grad, rtol=1e-8, atol=1e-8)
        G = np.empty(4)
        hamiltonian.rhs(0.0, x, p, G)
        np.testing.assert_allclose(F, G, rtol=0, atol=1e-14 * np.max(np.abs(G)))
        D = np.empty((4, 4))
        sys_c.jac(0.0, x, p, D)
        Dc = np.empty((4, 4))
        for j in range(4):
            e = np.zeros(4)
            e[j] = 1e-6
            Fp, Fm = np.empty(4), np.empty(4)
            hamiltonian.rhs(0.0, x + e, p, Fp)
            hamiltonian.rhs(0.0, x - e, p, Fm)
            Dc[:, j] = (Fp - Fm) / 2e-6
        np.testing.assert_allclose(D, Dc, rtol=0, atol=1e-7 * max(1.0, np.max(np.abs(Dc))))
