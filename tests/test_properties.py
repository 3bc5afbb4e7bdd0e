"""Property-based tests over random pendulums and initial states (hypothesis).

Bounds proportional to the tolerance (issue 17):

* Energy (always) and p_theta (with a vertical axis) are invariants of the exact
  flow, so what a run changes in them is integration error. DOP853 keeps every
  component's local error at about ``tol (1 + |y_i|)`` (rtol = atol = tol) and
  its global error proportional to ``tol`` (tolerance proportionality), so the
  drift of an invariant ``I`` is bounded by ``K tol S sqrt(N + 1)``: ``S = max_t
  sum_i |dI/dy_i| (1 + |y_i|)`` what such an error changes in ``I`` per unit tol
  (``I`` computed independently, by ``tests/rigid_body.py``), ``N`` the accepted
  steps (local errors of varying sign add up like a random walk, not linearly),
  ``K`` measured; plus the rounding, ``100 eps S sqrt(N + 1)``. Measured by
  ``tools/measure_drift.py 5 200`` (200 random pendulums per invariant, both
  inertia models, rates to 10 rad/s, spans 1 to 20 s, tol 1e-13 to 1e-10): the
  largest drift / (tol S sqrt(N + 1)) was 0.33 for the energy and 0.42 for p_theta,
  so ``K = 5`` leaves a margin of 12.
* The bound is tight: a model whose rhs has gravity, or rod 2's moments, wrong by
  1 part in 1e9 (its energy computed with the true values) exceeds it 8 to 31 times
  at tol = 1e-13 (``test_energy_bound_is_tight``), where the true model stays at
  3 to 16 % of it. At tol = 1e-12 the bound is 10x larger and a 1e-9 error of
  the moments no longer exceeds it: the tightness is shown where the bound is
  below 1e-9 of the invariant's scale.
* RK4 has global error C h^4: halving h divides the error by 16, so the
  difference of the runs at 2h and h estimates the error at h (Richardson:
  err(h) ~ |y_2h - y_h| / 15).
* Time reversal: the round trip y0 -> y(T) -> reversed velocities -> T returns to
  the reversed initial state up to the integration error, which is proportional
  to the tolerance: the round trip at tol and at tol/1000 differ by about the
  error at tol.
* The mirror (theta, phi) -> (-theta, -phi) in the vertical plane through the fixed
  axis and rod 1 at theta = 0 maps solutions onto solutions. Negation is exact in
  IEEE arithmetic and commutes with rounding, cos is even and sin odd in libm,
  and the error norm sees only |y|: the mirrored run takes the same steps and is
  the exact negative, bit for bit.

Tiers: the fast tests draw a derandomised (fixed, reproducible) set of examples;
the ``slow`` tests draw fresh random examples on every run (``derandomize=False``,
no database), more of them, over longer spans. ``deadline=None`` because numba may
load or compile on the first call.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import rigid_body
from spatial_pendulum.errors import ParameterError
from spatial_pendulum.model import compiled as M
from spatial_pendulum.model.compiled import Model
from spatial_pendulum.model.params import Body1, Body2, PendulumParams
from spatial_pendulum.simulation.simulate import simulate

EPS = np.finfo(float).eps
T_END = 1.0
#: drift <= K tol S sqrt(N + 1) (module docstring): measured maxima 0.33 (energy)
#: and 0.42 (p_theta) over 200 random runs each, so a margin of 12.
K_DRIFT = 5.0

_HEALTH = [HealthCheck.too_slow, HealthCheck.filter_too_much]
PROPS = settings(max_examples=30, deadline=None, derandomize=True, database=None,
                 suppress_health_check=_HEALTH)
#: the slow tier: new random examples on every run (not one fixed seed)
RANDOM = settings(max_examples=300, deadline=None, derandomize=False, database=None,
                  suppress_health_check=_HEALTH)

unit = st.floats(0.0, 1.0)
models = st.sampled_from(["full", "paper"])
tolerances = st.sampled_from([1e-13, 1e-12, 1e-11, 1e-10])


@st.composite
def pendulums(draw, vertical: bool = False, inertia_model=models) -> PendulumParams:
    """Random rigid bodies of laboratory size, under either inertia model."""
    m1, m2 = draw(st.floats(0.1, 10.0)), draw(st.floats(0.1, 10.0))
    l1, l2 = draw(st.floats(0.1, 2.0)), draw(st.floats(0.1, 2.0))
    com1 = draw(unit) * l1
    j1 = draw(unit) * m1 * l1**2 / 3
    com2 = draw(st.floats(0.1, 1.0)) * l2
    jx = draw(unit) * m2 * l2**2 / 3
    jy = draw(unit) * m2 * l2**2 / 3
    lo, hi = abs(jx - jy), jx + jy  # triangle inequality of principal moments
    jz = lo + draw(unit) * (hi - lo)
    tilt = 0.0 if vertical else draw(st.floats(0.0, math.pi))
    try:
        return conditioned(PendulumParams(
            Body1(m1, l1, com1, j1),
            Body2(m2, l2, com2, (jx, jy, jz)),
            g=draw(st.floats(0.0, 20.0)),
            tilt=tilt,
            axis_angle=draw(st.floats(0.0, math.pi)),
            inertia_model=draw(inertia_model),
        ))
    except ParameterError:  # a (near-)singular mass matrix: not this test's subject
        assume(False)
        raise


#: The largest condition number of M(phi) over phi that a drawn pendulum may have.
#: The bound's K (module docstring) was measured on pendulums drawn uniformly from
#: these ranges, whose M(phi) has a condition number of at most 2.6e3 (300 draws:
#: median 26, 99 % below 760). Shrinking toward zeros, hypothesis also finds
#: pendulums with a body's mass on the fixed axis and no moment about it (rod 1's
#: moment 4e-8 kg m^2, rod 2 a point mass crossing the axis: condition 6e6 to 6e8).
#: There the theta acceleration is stiff, DOP853's step is set by stability, not by
#: the tolerance, and the drift is no longer K tol S sqrt(N + 1) (at 6e8 the step
#: falls below the resolution of t, a failure the run reports in one line): outside
#: the bound's hypothesis, so not drawn. 1e4 keeps every uniform draw.
MAX_CONDITION = 1e4


def condition(params: PendulumParams) -> float:
    """The largest condition number of M(phi) on a 2 deg grid of phi (from the
    independent tests/rigid_body.py)."""
    phis = np.linspace(-math.pi, math.pi, 181)
    return max(float(np.linalg.cond(m)) for m in _mass_matrices(params, np.column_stack(
        [np.zeros_like(phis), phis])))


def conditioned(params: PendulumParams) -> PendulumParams:
    """``params``, or the example rejected where M(phi) is near-singular."""
    assume(condition(params) <= MAX_CONDITION)
    return params


def states(rate: float = 10.0):
    return st.tuples(st.floats(-math.pi, math.pi), st.floats(-math.pi, math.pi),
                     st.floats(-rate, rate), st.floats(-rate, rate))


def _mass_matrices(params: PendulumParams, y: np.ndarray) -> np.ndarray:
    b1, b2 = params.body1, params.body2
    return np.array([rigid_body.mass_matrix(row[1], b1.mass, b1.length, b1.com,
                                            b1.inertia_z, b2.mass, b2.com,
                                            params.effective_inertia2, params.axis_angle)
                     for row in y])


def energy_scale(params: PendulumParams, y: np.ndarray) -> float:
    """S_E = max_t sum_i |dE/dy_i| (1 + |y_i|) [J]: what an error of tol (1 + |y_i|)
    in every component (DOP853's error control) changes in E, per unit tol; E from
    the independent tests/rigid_body.py."""
    return max(rigid_body.sensitivity(rigid_body.energy, row, params) for row in y)


def p_theta_scale(params: PendulumParams, y: np.ndarray) -> float:
    """S_P, the same for p_theta [kg m^2/s]."""
    return max(rigid_body.sensitivity(rigid_body.p_theta, row, params) for row in y)


def drift_bound(scale: float, tol: float, nsteps: int) -> float:
    """K tol S sqrt(N) (module docstring), plus the rounding: of the order of eps S
    per step, a random walk too (100 eps S sqrt(N + 1))."""
    root = math.sqrt(max(nsteps, 0) + 1)
    return K_DRIFT * tol * scale * root + 100 * EPS * scale * root


def _invariant_drift(fn, y: np.ndarray, params: PendulumParams) -> float:
    p = np.array(params.vector)
    values = np.array([fn(np.array(row), p) for row in y])
    return float(np.max(np.abs(values - values[0])))


def _check_energy(params, y0, t_end, tol):
    traj = simulate(params, y0, t_end, rtol=tol, atol=tol, output_dt=t_end / 200)
    assert traj.success, traj.message
    bound = drift_bound(energy_scale(params, traj.y), tol, traj.nsteps)
    assert traj.energy_drift <= bound, (traj.energy_drift, bound)
    # energy_drift is the trajectory's energy column's drift: recompute it
    assert traj.energy_drift == _invariant_drift(M.energy, traj.y, params)


def _check_p_theta(params, y0, t_end, tol):
    traj = simulate(params, y0, t_end, rtol=tol, atol=tol, output_dt=t_end / 200)
    assert traj.success, traj.message
    bound = drift_bound(p_theta_scale(params, traj.y), tol, traj.nsteps)
    assert traj.p_theta_drift <= bound, (traj.p_theta_drift, bound)


@PROPS
@given(params=pendulums(), y0=states(), tol=tolerances, t_end=st.floats(0.5, 3.0))
def test_dop853_energy_drift_is_proportional_to_the_tolerance(params, y0, tol, t_end):
    _check_energy(params, y0, t_end, tol)


@PROPS
@given(params=pendulums(vertical=True), y0=states(), tol=tolerances,
       t_end=st.floats(0.5, 3.0))
def test_dop853_p_theta_drift_with_vertical_axis_is_proportional_to_the_tolerance(
        params, y0, tol, t_end):
    _check_p_theta(params, y0, t_end, tol)


@pytest.mark.slow
@RANDOM
@given(params=pendulums(), y0=states(), tol=tolerances, t_end=st.floats(1.0, 20.0))
def test_dop853_energy_drift_random_examples_long_spans(params, y0, tol, t_end):
    _check_energy(params, y0, t_end, tol)


@pytest.mark.slow
@RANDOM
@given(params=pendulums(vertical=True), y0=states(), tol=tolerances,
       t_end=st.floats(1.0, 20.0))
def test_dop853_p_theta_drift_random_examples_long_spans(params, y0, tol, t_end):
    _check_p_theta(params, y0, t_end, tol)


def _perturbed(params: PendulumParams, **factors: float) -> PendulumParams:
    """The same pendulum with g, or body 2's moments, scaled by the given factors."""
    b2 = params.body2
    inertia = tuple(j * factors.get("inertia2", 1.0) for j in b2.inertia)
    return PendulumParams(params.body1, Body2(b2.mass, b2.length, b2.com, inertia),
                          g=params.g * factors.get("g", 1.0), tilt=params.tilt,
                          axis_angle=params.axis_angle, inertia_model=params.inertia_model)


TIGHT_CASES = [
    # (inertia model, tilt, axis_angle, y0): swings that use gravity and rod 2's moments
    ("full", 0.0, math.pi / 2, (0.0, 2.0, 3.0, 0.0)),
    ("paper", 0.0, math.pi / 2, (0.0, 2.0, 3.0, 0.0)),
    ("full", 0.7, 1.2, (0.5, 1.5, 2.0, -3.0)),
    ("paper", 0.7, 1.2, (0.5, 1.5, 2.0, -3.0)),
]


@pytest.mark.parametrize("term", ["g", "inertia2"])
@pytest.mark.parametrize(("model", "tilt", "axis_angle", "y0"), TIGHT_CASES)
def test_energy_bound_is_tight(model, tilt, axis_angle, y0, term):
    """A term of the rhs off by 1 part in 1e9 (gravity, or rod 2's moments), with
    the energy computed from the true parameters, exceeds the bound; the true model
    stays well within it. Under "paper" the moments that enter are J_z2 only."""
    params = PendulumParams(Body1(1.0, 0.6, 0.3, 0.02), Body2(0.8, 0.9, 0.45,
                                                                (0.004, 0.054, 0.056)),
                            g=9.81, tilt=tilt, axis_angle=axis_angle, inertia_model=model)
    tol, t_end = 1e-13, 1.0  # measured: the wrong models' drifts are 8.5 to 31 bounds
    good = simulate(params, y0, t_end, rtol=tol, atol=tol, output_dt=t_end / 200)
    bound = drift_bound(energy_scale(params, good.y), tol, good.nsteps)
    assert good.energy_drift <= bound / 3, (good.energy_drift, bound)
    wrong = simulate(_perturbed(params, **{term: 1 + 1e-9}), y0, t_end, rtol=tol, atol=tol,
                     output_dt=t_end / 200)
    drift = _invariant_drift(M.energy, wrong.y, params)
    assert drift > 2 * bound, (drift, bound)


def test_p_theta_bound_is_tight():
    """With a vertical axis, a tilt of 1e-9 rad (gravity then has a component
    that turns rod 1) breaks the conservation of p_theta beyond the bound."""
    params = PendulumParams(Body1(1.0, 0.6, 0.3, 0.02), Body2(0.8, 0.9, 0.45,
                                                                (0.004, 0.054, 0.056)))
    y0, tol, t_end = (0.0, 2.0, 3.0, 0.0), 1e-13, 2.0
    good = simulate(params, y0, t_end, rtol=tol, atol=tol, output_dt=t_end / 200)
    bound = drift_bound(p_theta_scale(params, good.y), tol, good.nsteps)
    assert good.p_theta_drift <= bound / 3, (good.p_theta_drift, bound)
    tilted = PendulumParams(params.body1, params.body2, tilt=1e-9)
    wrong = simulate(tilted, y0, t_end, rtol=tol, atol=tol, output_dt=t_end / 200)
    drift = _invariant_drift(M.p_theta, wrong.y, params)
    assert drift > 2 * bound, (drift, bound)


def _max_frequency(model: Model, traj) -> float:
    """Largest |eigenvalue| of the Jacobian of the rhs along a trajectory [1/s]."""
    return max(float(np.max(np.abs(np.linalg.eigvals(model.jacobian(np.array(y))))))
               for y in traj.y)


@PROPS
@given(params=pendulums(), y0=states(5.0))
def test_rk4_at_small_dt_agrees_with_dop853_and_conserves_energy(params, y0):
    model = Model(params)
    n_out = 50
    ref = simulate(model, y0, T_END, rtol=1e-12, atol=1e-12, output_dt=T_END / n_out)
    assert ref.success
    # a step deep in RK4's asymptotic regime: |lambda| h <= 0.05 everywhere
    h = 0.05 / max(_max_frequency(model, ref), 1.0)
    n2 = 2 * n_out * max(1, math.ceil(T_END / (2 * h) / n_out))  # samples on steps
    coarse = simulate(model, y0, T_END, method="rk4", dt=2 * T_END / n2,
                      output_dt=T_END / n_out)
    fine = simulate(model, y0, T_END, method="rk4", dt=T_END / n2, output_dt=T_END / n_out)
    assert coarse.success and fine.success
    # Richardson: err(h) ~ |y_2h - y_h| / 15; factor 4 for the asymptotic regime
    # being approached only, plus DOP853's own error at 1e-12 and rounding
    estimate = np.max(np.abs(coarse.y - fine.y), axis=0) / 15
    scale = np.max(np.abs(ref.y), axis=0) + 1.0
    floor = 1e-9 * scale + n2 * 10 * EPS * scale
    err = np.max(np.abs(fine.y - ref.y), axis=0)
    assert np.all(err <= 4 * estimate + floor), (err, estimate, floor)
    # energy: RK4's drift shrinks like h^4 (at least 4x per halving, i.e. h^2),
    # unless both are at the rounding floor
    e_floor = 100 * EPS * n2 * (np.max(np.abs(ref.energy)) + 1.0)
    assert fine.energy_drift <= coarse.energy_drift / 4 + e_floor, (
        fine.energy_drift, coarse.energy_drift, e_floor)


@PROPS
@given(params=pendulums(), y0=states())
def test_time_reversal_returns_to_the_reversed_start(params, y0):
    model = Model(params)
    flip = np.array([1.0, 1.0, -1.0, -1.0])

    def round_trip(tol: float) -> np.ndarray:
        out = simulate(model, y0, T_END, rtol=tol, atol=tol, t_eval=[T_END])
        back = simulate(model, out.y[-1] * flip, T_END, rtol=tol, atol=tol, t_eval=[T_END])
        assert out.success and back.success
        return back.y[-1]

    loose, tight = round_trip(1e-8), round_trip(1e-11)
    target = np.asarray(y0) * flip
    # the loose round trip's error is ~ |loose - tight| (tolerance proportionality);
    # factor 10 for the proportionality being approximate, plus rounding
    floor = 1e6 * EPS * (np.abs(target) + 1.0)
    assert np.all(np.abs(loose - target) <= 10 * np.abs(loose - tight) + floor), (
        loose - target, loose - tight)


@PROPS
@given(params=pendulums(), y0=states(), method=st.sampled_from(["dop853", "rk4"]))
def test_mirror_symmetry_phi_to_minus_phi_is_exact(params, y0, method):
    """(theta, phi, theta_dot, phi_dot) -> the negatives: the mirrored start gives
    the mirrored trajectory, bit for bit (see the module docstring). This assumes a
    libm whose sin is exactly odd and cos exactly even (glibc, musl and Apple's
    are); with another one, compare to a few ulp instead."""
    model = Model(params)
    kw = {"dt": 1e-3} if method == "rk4" else {}
    a = simulate(model, y0, T_END, method=method, output_dt=T_END / 100, **kw)
    b = simulate(model, tuple(-v for v in y0), T_END, method=method, output_dt=T_END / 100,
                 **kw)
    assert a.success and b.success
    np.testing.assert_array_equal(b.y, -a.y)
    np.testing.assert_array_equal(b.energy, a.energy)
    np.testing.assert_array_equal(b.p_theta, -a.p_theta)


def test_mirror_symmetry_of_the_paper_case_is_phi_to_minus_phi(seed_params):
    """Released from rest (theta = theta_dot = 0), the mirror is phi -> -phi alone:
    phi(t) of the start -phi0 is -phi(t), theta(t) is -theta(t)."""
    phi0 = math.pi / 3
    a = simulate(seed_params, (0.0, phi0, 0.0, 0.0), 2.0)
    b = simulate(seed_params, (0.0, -phi0, 0.0, 0.0), 2.0)
    np.testing.assert_array_equal(b.phi, -a.phi)
    np.testing.assert_array_equal(b.theta, -a.theta)
    assert np.max(np.abs(a.theta)) > 0.01  # theta really moves: the test is not vacuous


@pytest.mark.parametrize("model", ["full", "paper"])
def test_the_independent_mass_matrix_is_the_generated_one(model):
    """The scales above come from tests/rigid_body.py; it agrees with the generated
    M(phi) to rounding (a few eps of its entries), so both derivations are right."""
    params = PendulumParams(Body1(1.3, 0.7, 0.3, 0.05), Body2(2.1, 0.9, 0.4,
                                                                (0.02, 0.05, 0.06)),
                            g=9.81, tilt=0.4, axis_angle=1.1, inertia_model=model)
    p = np.array(params.vector)
    for phi in np.linspace(-math.pi, math.pi, 13):
        a, b, c = M.mass_matrix(float(phi), p)
        ref = _mass_matrices(params, np.array([[0.0, phi, 0.0, 0.0]]))[0]
        np.testing.assert_allclose(np.array([[a, b], [b, c]]), ref, rtol=0, atol=1e-14)
