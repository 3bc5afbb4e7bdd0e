"""The exact reference (Routh reduction to quadratures) against independent
numerics (DOP853 at rtol = atol = 1e-13 with root-refined events) and against the
linearisation (small amplitudes, the separatrix asymptotics).

Error budget of the numerical references, used for the tolerances below: DOP853
at rtol = atol = 1e-13 keeps the global error of these runs (a few periods of
~1-2 s, |y| ~ 10) below ~1e-11 for moderate amplitudes (measured against the
exact states; 1e-10 at amplitude 2.6 rad). An event time then carries an error
delta y / |d event/dt| <= 1e-11 s (the events' rates, |phi_ddot| at a turning
point or |phi_dot| for a full turn, are >= 1). A period measured over m >= 3
periods is therefore good to ~1e-11 / (3 * 1.4 s) ~ 3e-12 relative; the issue's
1e-10 leaves a margin of 30.
"""

import math

import numpy as np
import pytest

from helpers import SEED_Y0
from spatial_pendulum.analysis import exact, linear
from spatial_pendulum.errors import ParameterError, SolverError
from spatial_pendulum.model.compiled import Model
from spatial_pendulum.model.params import PendulumParams
from spatial_pendulum.simulation.simulate import simulate

NUM = {"rtol": 1e-13, "atol": 1e-13}
#: The issue's bound on period and theta advance against the numerics.
PERIOD_RTOL = 1e-10


def _events(model, y0, t_end, event, rate, n_out=4000):
    """Times and states where ``event(y)`` changes sign, from a DOP853 run,
    refined by Newton's method on restarts from the sample before (``rate(y)``
    = d event / dt)."""
    run = simulate(model, y0, t_end, output_dt=t_end / n_out, **NUM)
    assert run.success
    e = np.array([event(y) for y in run.y])
    times, states = [], []
    for k in np.nonzero((e[:-1] != 0) & (e[:-1] * e[1:] <= 0))[0]:
        yk = np.array(run.y[k])
        h = run.t[k + 1] - run.t[k]
        s = h * e[k] / (e[k] - e[k + 1])
        for _ in range(5):
            ys = np.array(simulate(model, yk, s, t_eval=[s], **NUM).y[-1])
            s -= event(ys) / rate(ys)
            assert 0 < s < 2 * h
        ys = simulate(model, yk, s, t_eval=[s], **NUM).y[-1]
        times.append(run.t[k] + s)
        states.append(ys)
    return np.array(times), np.array(states)


def _phi_dot_zeros(model, y0, t_end):
    return _events(model, y0, t_end, lambda y: y[3], lambda y: model.acceleration(y)[3])


def test_mass_matrix_and_potential_are_the_ones_derived_in_docs_exact(rng):
    """docs/exact.md writes A, B, C and V (tilt = 0) out by hand from the
    project's M(phi); the generated code must agree to rounding (|terms| <= ~10)."""
    from spatial_pendulum.model.params import Body1, Body2

    for _ in range(20):
        m1, l1, m2 = rng.uniform(0.1, 2.0, 3)
        xi1, j1, xi2 = rng.uniform(0.0, 1.0) * l1, rng.uniform(0.0, 0.5), rng.uniform(0.05, 1.0)
        jx, jy = rng.uniform(0.0, 0.3, 2)
        jz = rng.uniform(abs(jx - jy), jx + jy)  # a rigid body
        al, g, phi = rng.uniform(0.0, math.pi), rng.uniform(0.0, 20.0), rng.uniform(-4, 4)
        prm = PendulumParams(Body1(m1, l1, xi1, j1), Body2(m2, 1.0, xi2, (jx, jy, jz)), g=g,
                             axis_angle=al)
        A = (j1 + m1 * xi1**2 + m2 * l1**2 + jz * math.cos(al) ** 2
             + math.sin(al) ** 2 * (jx * math.cos(phi) ** 2 + jy * math.sin(phi) ** 2)
             + m2 * xi2**2 * (1 - math.sin(al) ** 2 * math.cos(phi) ** 2)
             + 2 * m2 * l1 * xi2 * math.cos(al) * math.cos(phi))
        B = (jz + m2 * xi2**2) * math.cos(al) + m2 * l1 * xi2 * math.cos(phi)
        C = jz + m2 * xi2**2
        V = -m2 * g * xi2 * math.sin(al) * math.cos(phi)
        terms = exact.Reduction(prm, 0.0).terms(phi)[0]
        assert np.allclose(terms[:4], [A, B, C, V], rtol=1e-14, atol=1e-14)
        # the regrouped A (a sum of non-negative terms) that the quadrature uses
        entries = exact.Reduction(prm, 0.0).entries(math.cos(phi), math.sin(phi))
        assert np.allclose(entries, [A, B, C], rtol=1e-14, atol=1e-14)


LIBRATIONS = {
    # the seed: two uniform rods, 1 kg 1 m, released from rest at phi = pi/3 (p_theta = 0)
    "seed": (PendulumParams.uniform_rods(mass1=1.0, length1=1.0, mass2=1.0, length2=1.0),
             SEED_Y0),
    # p_theta != 0, phi_dot0 != 0: theta turns while phi librates
    "p_theta": (PendulumParams.uniform_rods(mass1=1.0, length1=1.0, mass2=1.0, length2=1.0),
                (0.2, 0.5, 2.0, 0.3)),
    # the paper's inertia model (eq. 7), unequal rods
    "paper_inertia": (PendulumParams.uniform_rods(mass1=0.7, length1=0.45, mass2=0.3,
                                                  length2=0.6, inertia_model="paper"),
                      (0.0, -1.2, 1.5, -2.0)),
}


@pytest.mark.parametrize("case", sorted(LIBRATIONS))
def test_libration_period_and_theta_advance_match_phi_dot_zero_crossings(case):
    params, y0 = LIBRATIONS[case]
    o = exact.orbit(params, y0)
    assert o.motion == "libration"
    m = 3
    times, states = _phi_dot_zeros(Model(params), y0, (m + 0.75) * o.period)
    # phi_dot vanishes twice per period, alternately at b and a; compare the
    # crossings 2m apart (the same turning point), m periods later
    assert len(times) >= 2 * m + 1
    T_num = (times[2 * m] - times[0]) / m
    assert T_num == pytest.approx(o.period, rel=PERIOD_RTOL, abs=0)  # 2.5e-14 measured
    adv_num = (states[2 * m, 0] - states[0, 0]) / m
    assert abs(adv_num - o.theta_advance) <= PERIOD_RTOL * max(1.0, abs(o.theta_advance))
    # the crossings sit at the turning points
    a, b = o.phi_turning_points
    assert {round(float(v), 9) for v in states[:2, 1]} == {round(a, 9), round(b, 9)}


def test_seed_case_is_symmetric_and_theta_returns():
    """From rest with p_theta = 0, U is even in phi: turning points -+pi/3 and
    theta_dot = -B phi_dot / A integrates to zero over a period (B/A is even)."""
    params, y0 = LIBRATIONS["seed"]
    o = exact.orbit(params, y0)
    a, b = o.phi_turning_points
    assert b == y0[1]
    assert a == pytest.approx(-math.pi / 3, rel=0, abs=4e-16)  # 0 measured
    assert o.p_theta == 0.0
    assert abs(o.theta_advance) <= 1e-15


@pytest.mark.parametrize("direction", [1, -1])
def test_rotation_period_and_theta_advance_match_full_turns(direction):
    params = PendulumParams.uniform_rods(mass1=1.0, length1=1.0, mass2=1.0, length2=1.0)
    y0 = (0.1, 0.3, 0.5 * direction, 12.0 * direction)
    o = exact.orbit(params, y0)
    assert o.motion == "rotation" and o.direction == direction
    m = 4
    model = Model(params)
    # phi passes phi0 + 2 pi k direction: crossings of sin((phi - phi0) / 2)
    times, states = _events(
        model, y0, (m + 0.5) * o.period,
        lambda y: math.sin(0.5 * (y[1] - y0[1])),
        lambda y: 0.5 * math.cos(0.5 * (y[1] - y0[1])) * y[3])
    assert len(times) >= m
    T_num = (times[m - 1] - times[0]) / (m - 1)
    assert T_num == pytest.approx(o.period, rel=PERIOD_RTOL, abs=0)  # 1.6e-13 measured
    assert times[0] == pytest.approx(o.period, rel=PERIOD_RTOL, abs=0)  # 9.1e-14 measured
    adv_num = (states[m - 1, 0] - states[0, 0]) / (m - 1)
    assert adv_num == pytest.approx(o.theta_advance, rel=PERIOD_RTOL, abs=0)  # 1.9e-13 measured


@pytest.mark.parametrize("y0", [(0.2, 0.5, 2.0, 0.3), (0.1, 0.3, -0.5, -12.0),
                                (0.0, 0.4, 3.0, 0.0), (1.0, -2.0, -1.0, 4.0)])
def test_state_on_a_grid_matches_dop853(seed_params, y0):
    """phi(t), theta(t) by inverting the quadrature, over 3 periods at unordered
    times. What remains is DOP853's error: it falls tenfold with its tolerance
    (1e-12 -> 1e-13; measured <= 1e-10 at 1e-13 on the fastest case, a libration
    of amplitude 2.6 rad), so the exact states are better than that."""
    o = exact.orbit(seed_params, y0)
    t = np.linspace(0.0, 3.0 * o.period, 61)
    perm = np.random.default_rng(3).permutation(t.size)
    ye = o.state(t[perm])
    err = {}
    for tol in (1e-12, 1e-13):
        run = simulate(seed_params, y0, t[-1], t_eval=t, rtol=tol, atol=tol)
        err[tol] = np.abs(ye - run.y[perm]).max()
    assert err[1e-13] <= 2e-10
    assert err[1e-12] / err[1e-13] >= 5
    # at t = 0 only the rounding of the inversion remains
    assert np.allclose(o.state(0.0)[0], y0, rtol=0, atol=1e-13)


def test_states_agree_with_heyoka_taylor_at_rounding_level(seed_params):
    """An independent engine at its tightest tolerance (Taylor series, tol = 1e-16,
    from the same generated equations): over 3 periods the two agree to ~1e-13
    relative to max(1, |y|) (measured <= 1.4e-13; rounding accumulates in both),
    a hundred times below what DOP853 at 1e-13 can check."""
    hy = pytest.importorskip("heyoka")
    from spatial_pendulum.analysis.accuracy import heyoka_system

    state, rhs = heyoka_system(seed_params)
    ta = hy.taylor_adaptive(list(zip(state, rhs, strict=True)), [0.0] * 4, tol=1e-16)
    for y0 in [SEED_Y0, (0.2, 0.5, 2.0, 0.3), (0.1, 0.3, -0.5, -12.0), (1.0, -2.0, -1.0, 4.0)]:
        o = exact.orbit(seed_params, y0)
        ta.time = 0.0
        ta.state[:] = y0
        t = np.linspace(0.0, 3 * o.period, 31)
        ys = ta.propagate_grid(t)[-1]
        assert np.max(np.abs(ys - o.state(t)) / np.maximum(1.0, np.abs(ys))) <= 1e-12


def test_state_at_long_and_negative_times_uses_the_period(seed_params):
    o = exact.orbit(seed_params, (0.2, 0.5, 2.0, 0.3))
    t = np.array([0.37, 0.37 + 1000 * o.period, -0.37])
    s = o.state(t)
    assert np.allclose(s[1, 1:], s[0, 1:], rtol=0, atol=1e-11)  # phi and rates periodic
    # 3.0e-16 measured
    assert s[1, 0] - s[0, 0] == pytest.approx(1000 * o.theta_advance, rel=1e-13, abs=0)
    back = simulate(seed_params, s[2], 0.37, t_eval=[0.37], **NUM).y[-1]
    assert np.allclose(back, o.y0, rtol=0, atol=1e-11)


def test_reduced_formulas_hold_along_a_numerical_trajectory(seed_params):
    """phi_dot^2 = f(phi) with f = 2 (E - V - p^2/(2A)) / (C - B^2/A) and
    p_theta = A theta_dot + B phi_dot along a DOP853 run (both to its error
    budget, 1e-11; energies ~10 J)."""
    y0 = (0.2, 0.5, 2.0, 0.3)
    run = simulate(seed_params, y0, 3.0, output_dt=0.05, **NUM)
    red = exact.Reduction(seed_params, float(run.p_theta[0]))
    f = red.phi_dot_squared(run.phi, float(run.energy[0]))
    assert np.abs(f - run.phi_dot**2).max() <= 1e-10
    T = red.terms(run.phi)
    p = T[:, 0] * run.theta_dot + T[:, 1] * run.phi_dot
    assert np.abs(p - red.p_theta).max() <= 1e-11  # the DOP853 budget
    # U = V + p^2 / (2A) and U' from the generated equations, against differences
    h = 1e-6
    dU = (red.effective_potential(run.phi + h) - red.effective_potential(run.phi - h)) / (2 * h)
    assert np.abs(dU - T[:, 5]).max() <= 1e-7


@pytest.mark.parametrize("inertia_model", ["full", "paper"])
def test_small_amplitude_period_is_the_normal_mode_period(inertia_model):
    """T(eps) = T0 (1 + c eps^2 + O(eps^4)) with T0 = 2 pi / omega, omega from
    the linearisation about the hanging equilibrium. The quadrature keeps its
    relative accuracy at small amplitudes (no energy differences), so at
    eps = 1e-6 T/T0 - 1 = c eps^2 ~ 5e-13; and the deviation scales as eps^2."""
    params = PendulumParams.uniform_rods(mass1=0.8, length1=0.6, mass2=1.3, length2=0.9,
                                         inertia_model=inertia_model)
    lin = linear.normal_modes(params)
    assert lin.kinds == ("neutral", "oscillatory")
    T0 = 2 * math.pi / lin.frequencies[1]
    dev = {eps: exact.orbit(params, (0.0, eps, 0.0, 0.0)).period / T0 - 1
           for eps in (1e-6, 1e-3, 2e-3)}
    assert abs(dev[1e-6]) <= 1e-12
    # quadratic: dev(2 eps) / dev(eps) = 4 (1 + O(eps^2)), eps = 1e-3
    assert dev[2e-3] / dev[1e-3] == pytest.approx(4.0, rel=1e-4, abs=0)  # 3.1e-6 measured
    # the same limit with phi_dot0 != 0 and p_theta = 0 (theta_dot0 = -B phi_dot0 / A)
    A, B = Model(params).mass_matrix(0.0)[0]
    o = exact.orbit(params, (0.0, 0.0, -B * 1e-6 / A, 1e-6))
    assert o.p_theta == pytest.approx(0.0, rel=0, abs=1e-21)  # 1.3e-22 measured
    assert o.period / T0 - 1 == pytest.approx(0.0, rel=0, abs=1e-12)  # 1.6e-14 measured


def test_period_near_the_separatrix_grows_with_the_saddle_rate(seed_params):
    """Near the separatrix of the inverted equilibrium (p_theta = 0) a libration
    passes the saddle twice per period and each passage lasts (1/lambda)
    ln(1/delta) + const, lambda the growth rate of the linearisation there:
    T(delta / 100) - T(delta) -> 2 ln(100) / lambda, with corrections
    O(delta ln delta); a rotation passes once."""
    lam = linear.linearize(seed_params, linear.equilibria(seed_params)[-1]).growth_rates.max()
    model = Model(seed_params)
    A, B = model.mass_matrix(0.0)[0]
    red = exact.Reduction(seed_params, 0.0)
    gap = float(red.effective_potential(math.pi)[0] - red.effective_potential(0.0)[0])
    D0 = model.mass_matrix(0.0)[1, 1] - B * B / A

    def period(delta):  # energy E = U(pi) (1 - delta) relative to U(0)
        v = math.sqrt(2 * gap * (1 - delta) / D0)
        return exact.orbit(seed_params, (0.0, 0.0, -B * v / A, v))

    lib = [period(d) for d in (1e-6, 1e-8)]
    rot = [period(d) for d in (-1e-6, -1e-8)]
    assert [o.motion for o in lib + rot] == ["libration"] * 2 + ["rotation"] * 2
    assert (lib[1].period - lib[0].period) * lam / (2 * math.log(100)) == pytest.approx(
        1.0, rel=1e-4, abs=0)  # 5.2e-6 measured
    assert (rot[1].period - rot[0].period) * lam / math.log(100) == pytest.approx(
        1.0, rel=1e-4, abs=0)  # 5.2e-6 measured


def test_separatrix_is_refused_with_infinite_period(seed_params):
    model = Model(seed_params)
    A, B = model.mass_matrix(0.0)[0]
    red = exact.Reduction(seed_params, 0.0)
    gap = float(red.effective_potential(math.pi)[0] - red.effective_potential(0.0)[0])
    D0 = model.mass_matrix(0.0)[1, 1] - B * B / A
    v = math.sqrt(2 * gap / D0)
    with pytest.raises(exact.SeparatrixError, match=r"separatrix.*period is infinite"):
        exact.orbit(seed_params, (0.0, 0.0, -B * v / A, v))


def test_equilibria_at_rest(seed_params):
    hang = exact.orbit(seed_params, (0.3, 0.0, 0.0, 0.0))
    inv = exact.orbit(seed_params, (0.3, math.pi, 0.0, 0.0))
    assert (hang.motion, hang.stable, hang.period) == ("equilibrium", True, None)
    assert (inv.motion, inv.stable) == ("equilibrium", False)
    assert np.array_equal(hang.state([0.0, 5.0]), [[0.3, 0.0, 0.0, 0.0]] * 2)


def test_steady_conical_rotation_is_an_equilibrium_of_the_reduced_system(seed_params):
    """With theta_dot != 0 and phi fixed where U'(phi) = 0 (p_theta = A theta_dot):
    rod 2 stays at phi while the arm turns uniformly."""
    from scipy.optimize import brentq

    model = Model(seed_params)
    phi = 0.6

    def phi_ddot(w):
        return model.acceleration(np.array([0.0, phi, w, 0.0]))[3]

    w = brentq(phi_ddot, 1.0, 30.0, xtol=1e-15)
    o = exact.orbit(seed_params, (0.0, phi, w, 0.0))
    assert o.motion == "equilibrium" and o.mean_theta_rate == w
    run = simulate(seed_params, o.y0, 5.0, t_eval=[5.0], **NUM)
    assert np.allclose(run.y[-1], o.state(5.0)[0], rtol=0, atol=1e-9)


def test_tilted_axis_is_refused_but_g0_is_reducible():
    tilted = PendulumParams.uniform_rods(mass1=1, length1=1, mass2=1, length2=1, tilt=0.3)
    with pytest.raises(ParameterError, match=r"tilt = 0 or 180 degrees.*p_theta is not "
                                             r"conserved"):
        exact.orbit(tilted, (0.0, 0.5, 0.0, 0.0))
    # next to upside down is still tilted
    almost = PendulumParams.uniform_rods(mass1=1, length1=1, mass2=1, length2=1,
                                         tilt=math.pi - 1e-3)
    with pytest.raises(ParameterError, match=r"got 179\.943 degrees"):
        exact.orbit(almost, (0.0, 0.5, 0.0, 0.0))
    free = PendulumParams.uniform_rods(mass1=1, length1=1, mass2=1, length2=1, tilt=0.3, g=0.0)
    o = exact.orbit(free, (0.0, 0.5, 1.0, 2.0))
    t = np.linspace(0, 2 * o.period, 9)
    run = simulate(free, o.y0, t[-1], t_eval=t, **NUM)
    assert np.abs(o.state(t) - run.y).max() <= 5e-11
    assert exact.orbit(free, (0.0, 0.5, 0.0, 0.0)).motion == "equilibrium"


UPSIDE_DOWN = PendulumParams.uniform_rods(mass1=1.0, length1=1.0, mass2=1.0, length2=1.0,
                                          tilt=math.pi)


@pytest.mark.parametrize("y0", [(0.2, 2.5, 2.0, 0.3), (0.0, 1.0, 0.0, 0.0),
                                (0.1, 0.3, -0.5, -12.0)])
def test_tilt_180_is_a_vertical_axis(y0):
    """tilt = 180 degrees turns the fixed axis upside down: gravity acts along it,
    reversed, so V = +M2 g xi2 cos(phi) depends on phi only, theta is cyclic and
    p_theta is conserved. The full equations (DOP853 on the generated rhs, whose
    parameter vector carries sin(pi) = 1.2e-16: a torque of ~1e-15 N m on theta)
    conserve p_theta to DOP853's error, and the period and theta advance agree
    with phi_dot's zero crossings (libration about the new bottom phi = pi) or
    with full turns (rotation) to the bound and error budget of the tilt = 0
    tests above (PERIOD_RTOL)."""
    o = exact.orbit(UPSIDE_DOWN, y0)
    model = Model(UPSIDE_DOWN)
    if o.motion == "libration":
        a, b = o.phi_turning_points
        assert a < math.pi < b  # about the hanging position, now at pi
        m = 3
        times, states = _phi_dot_zeros(model, y0, (m + 0.75) * o.period)
        T_num = (times[2 * m] - times[0]) / m
        adv_num = (states[2 * m, 0] - states[0, 0]) / m
    else:
        assert o.motion == "rotation"
        m = 4
        times, states = _events(
            model, y0, (m + 0.5) * o.period,
            lambda y: math.sin(0.5 * (y[1] - y0[1])),
            lambda y: 0.5 * math.cos(0.5 * (y[1] - y0[1])) * y[3])
        T_num = (times[m - 1] - times[0]) / (m - 1)
        adv_num = (states[m - 1, 0] - states[0, 0]) / (m - 1)
    assert T_num == pytest.approx(o.period, rel=PERIOD_RTOL, abs=0)  # 2.3e-13 measured
    assert abs(adv_num - o.theta_advance) <= PERIOD_RTOL * max(1.0, abs(o.theta_advance))
    # states on a grid over two periods, and p_theta of the full equations: both to
    # the DOP853 budget of the module docstring (1e-11 per unit; |y| <= 12 here)
    t = np.linspace(0.0, 2 * o.period, 21)
    run = simulate(UPSIDE_DOWN, y0, t[-1], t_eval=t, **NUM)
    assert np.abs(o.state(t) - run.y).max() <= 2e-10
    assert np.abs(run.p_theta - o.p_theta).max() <= 1e-11 * max(1.0, abs(o.p_theta))


def test_tilt_180_maps_onto_the_upright_axis():
    """With the joint axes at 90 degrees, the upside-down pendulum in the state
    (theta, phi, theta_dot, phi_dot) is the upright one in (-theta, phi + pi,
    -theta_dot, phi_dot): A(phi + pi) = A(phi), B(phi + pi) = -B(phi), V changes
    sign, so T and V are the same functions of the mapped state. Same period and
    turning points shifted by pi, opposite theta advance: to 1e-13 (the mapped
    phi0 is rounded by half an ulp and cos(pi/2) = 6e-17 leaves B a constant part
    of 2e-17; each moves the period by ~1e-16 away from the separatrix; 1e-13
    leaves room for the two quadratures' rounding, a few 1e-16 each), down to
    the separatrix, where an ulp of the mapped phi0 ~ pi counts: there to 10x the
    conditioning of that upright problem (3e-12, test_exact_separatrix.py)."""
    upright = PendulumParams.uniform_rods(mass1=1.0, length1=1.0, mass2=1.0, length2=1.0)
    for y0, rtol in [((0.2, 2.5, 2.0, 0.3), 1e-13), ((0.1, 0.3, -0.5, -12.0), 1e-13),
                     ((0.0, 1e-5, 0.0, 0.0), 3e-11)]:
        o = exact.orbit(UPSIDE_DOWN, y0)
        u = exact.orbit(upright, (-y0[0], y0[1] + math.pi, -y0[2], y0[3]))
        assert o.motion == u.motion
        assert o.period == pytest.approx(u.period, rel=rtol, abs=0)  # 4.0e-13 measured (3e-11 case)
        assert abs(o.theta_advance + u.theta_advance) <= rtol * max(1.0, abs(u.theta_advance))
        if o.motion == "libration":
            assert np.allclose(np.array(o.phi_turning_points) + math.pi,
                               u.phi_turning_points, rtol=0, atol=4e-15)  # ulps of 2 pi
    # from rest 1e-5 from the top (now phi = 0): the far turning point is the mirror
    # image 2 pi - phi0, held exactly
    o = exact.orbit(UPSIDE_DOWN, (0.0, 1e-5, 0.0, 0.0))
    assert o.phi_turning_points == (1e-5, 2 * math.pi - 1e-5)


def test_exact_command_accepts_tilt_180(tmp_path, capsys):
    from spatial_pendulum.cli.main import main

    cfg = tmp_path / "upside_down.toml"
    cfg.write_text(_toml("phi = 2.5", "tilt = 180.0"))
    assert main(["exact", str(cfg)]) == 0
    assert "libration" in capsys.readouterr().out


def test_refusals_are_quoted_in_docs_errors():
    """The two refusals of ``exact``, worded exactly as docs/errors.md quotes them."""
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "docs" / "errors.md").read_text("utf-8")
    tilted = PendulumParams.uniform_rods(mass1=1, length1=1, mass2=1, length2=1, tilt=0.3)
    seed = PendulumParams.uniform_rods(mass1=1, length1=1, mass2=1, length2=1)
    for params, y0, err in [(tilted, (0, 1, 0, 0), ParameterError),
                            (seed, (0, math.pi - 1e-9, 0, 0), exact.SeparatrixError)]:
        with pytest.raises(err) as info:
            exact.orbit(params, y0)
        assert f"`{info.value}`" in text


def test_inertia_models_give_different_periods():
    full = PendulumParams.uniform_rods(mass1=1, length1=1, mass2=1, length2=1)
    paper = full.with_inertia_model("paper")
    y0 = (0.0, 0.5, 2.0, 0.0)
    assert exact.orbit(full, y0).period != pytest.approx(exact.orbit(paper, y0).period,
                                                         rel=1e-3, abs=0)  # they differ by 4.5%


def test_trajectory_is_a_labelled_exact_run(seed_params):
    o = exact.orbit(seed_params, SEED_Y0)
    traj = o.trajectory(np.linspace(0, 10, 101))
    assert traj.method == "exact" and traj.success and traj.nfev == 0
    # invariants of the exact states: rounding of energies ~5 J
    assert traj.energy_drift <= 1e-13 * 5
    assert traj.p_theta_drift <= 1e-14
    assert o.summary() == {"motion": "libration", "period": o.period,
                           "phi_turning_points": list(o.phi_turning_points),
                           "theta_advance_per_period": o.theta_advance}


@pytest.mark.parametrize("bad", [(0.0, 1.0, 2.0), (0.0, math.nan, 0.0, 0.0), "abcd"])
def test_bad_initial_states_are_refused(seed_params, bad):
    with pytest.raises(SolverError, match="y0 must be 4"):
        exact.orbit(seed_params, bad)


def _toml(initial: str, model: str = "") -> str:
    return ("[body1]\nmass = 1.0\nlength = 1.0\n[body2]\nmass = 1.0\nlength = 1.0\n"
            f"[model]\n{model}\n[initial]\n{initial}\n")


def test_exact_command_prints_and_writes_the_issue_json(tmp_path, capsys):
    import json

    from spatial_pendulum.cli.main import main

    cfg = tmp_path / "seed.toml"
    cfg.write_text(_toml(f"phi = {math.pi / 3!r}"))
    out = tmp_path / "exact.json"
    assert main(["exact", str(cfg), "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "libration" in text and "normal-mode frequencies" in text
    rec = json.loads(out.read_text())
    assert list(rec) == ["motion", "period", "phi_turning_points", "theta_advance_per_period",
                         "normal_mode_frequencies"]
    params, y0 = LIBRATIONS["seed"]
    o = exact.orbit(params, y0)
    assert rec["motion"] == "libration" and rec["period"] == o.period
    assert rec["phi_turning_points"] == list(o.phi_turning_points)
    # hanging equilibrium: theta free (0) and omega^2 = M2 g xi2 / (C - B^2/A) (test_linear)
    w0, w1 = rec["normal_mode_frequencies"]
    # 0 measured
    assert w0 == 0.0 and w1 == pytest.approx(math.sqrt(4.905 * 48 / 7), rel=1e-14, abs=0)
    assert main(["exact", str(cfg), "--json", str(out)]) == 2  # exists, no --force
    assert "--force" in capsys.readouterr().err
    # a rotation has no turning points, an equilibrium no period
    cfg.write_text(_toml("phi = 0.3\nphi_dot = 12.0"))
    assert main(["exact", str(cfg), "--json", str(out), "--force"]) == 0
    rec = json.loads(out.read_text())
    assert rec["motion"] == "rotation" and rec["phi_turning_points"] is None
    cfg.write_text(_toml("phi = 0.0"))
    assert main(["exact", str(cfg), "--json", str(out), "--force"]) == 0
    rec = json.loads(out.read_text())
    assert rec["motion"] == "equilibrium" and rec["period"] is None
    # a tilted axis: one line, exit 2
    cfg.write_text(_toml("phi = 0.5", "tilt = 20.0"))
    capsys.readouterr()
    assert main(["exact", str(cfg)]) == 2
    assert "p_theta is not conserved" in capsys.readouterr().err


#: The seed's mode-0 orbit at 8 J above the hanging state, as the shooting of
#: spatial_pendulum.orbits returns it: at its right turning point, where phi_dot is
#: the shooting's rounding (3.5e-15) and so is p_theta.
SEED_TURNING = (-0.07572281660192286, 2.253623430454918, 4.0361782925237095e-14,
                3.50087661569602e-15)


@pytest.mark.parametrize("phi_dot", [0.0, 1e-14, -1e-14, 1e-9])
def test_a_state_at_a_turning_point_to_rounding_is_that_turning_point(phi_dot):
    """With phi_dot this small, E - U(phi0) = D phi_dot^2 / 2 puts the turning point
    within G0 / abs(U') <= 1e-18 rad of phi0, below the rounding of the float
    offsets that bracket it (4.4e-16): the bracket's end at phi0 used to land on
    the wrong side of the zero ('f(a) and f(b) must have different signs'). phi0
    is now the turning point (exactly), and the period is that of phi_dot = 0: the
    energies differ by G0 <= 1e-18 J, so the periods by dT/dE * G0 ~ 1e-18 s,
    below their rounding (a few ulps of 2.17 s)."""
    from spatial_pendulum.io.cases import paper_config

    model = paper_config().model()
    y = list(SEED_TURNING)
    at_rest = exact.orbit(model, [*y[:3], 0.0])
    o = exact.orbit(model, [*y[:3], phi_dot])
    assert o.motion == at_rest.motion == "libration"
    assert o.phi_turning_points[1] == y[1]  # phi0 itself, to the bit
    assert o.period == pytest.approx(at_rest.period, rel=4 * np.finfo(float).eps, abs=0)
    # and the shooting's own state (phi_dot 3.5e-15) now reduces too
    assert exact.orbit(model, SEED_TURNING).period == pytest.approx(
        at_rest.period, rel=4 * np.finfo(float).eps, abs=0)


def test_a_state_just_off_a_turning_point_keeps_its_own_turning_point():
    """phi_dot = 1e-5: E - U(phi0) = G0 ~ 1e-10 J puts the turning point
    G0 / U'(phi0) ~ 3e-11 rad past phi0 (first order: the error is of order
    (G0 / U')^2 U'' / U' ~ 1e-21 rad, so the offset holds to ~1e-10 relative, and
    the float rounding of phi0 adds 4.4e-16 / 3e-11 ~ 1e-5), well beyond
    TURNING_ATOL: the bracketing finds it. Its period agrees with the times between
    alternate zeros of phi_dot of DOP853 at rtol 1e-13 (PERIOD_RTOL)."""
    from spatial_pendulum.io.cases import paper_config

    model = paper_config().model()
    y = np.array(SEED_TURNING)
    y[3] = 1e-5
    o = exact.orbit(model, y)
    red = exact.Reduction(model.params, float(model.p_theta(y)))
    A, B, C = red.entries(math.cos(y[1]), math.sin(y[1]))
    G0 = 0.5 * (C - B * B / A) * y[3] ** 2
    dU = float(red.terms(y[1])[0, 5])
    assert dU > 0  # U rises beyond phi0: the right turning point lies past it
    assert float(o.phi_turning_points[1]) - y[1] == pytest.approx(G0 / dU, rel=1e-4)
    times, _ = _phi_dot_zeros(model, y, 3.6 * o.period)
    assert len(times) >= 6
    measured = (times[5] - times[1]) / 2  # two periods: four half periods
    assert measured == pytest.approx(o.period, rel=PERIOD_RTOL, abs=0)
