"""RK4 and DOP853: convergence order, conservation, time reversal, symmetry,
output grids, and agreement with SciPy's DOP853."""

import numpy as np
import pytest

import kernel_calls as KC
from helpers import SEED_Y0
from spatial_pendulum import simulate
from spatial_pendulum.errors import SolverError
from spatial_pendulum.integrate import RK4, SOLVERS
from spatial_pendulum.integrate import signatures as K
from spatial_pendulum.model.compiled import Model

Y_ASYM = (0.3, 1.1, 0.8, -1.5)


def _fit_order(steps, errors) -> float:
    slope, _ = np.polyfit(np.log(steps), np.log(errors), 1)
    return -slope


@pytest.fixture(scope="module")
def reference(asym_params):
    """DOP853 at rtol = atol = 3e-14 over 2 s: its error (~1e-13, cf. the energy
    drift) is far below the errors being fitted (>= 1e-11)."""
    run = simulate(asym_params, Y_ASYM, 2.0, rtol=3e-14, atol=3e-14, t_eval=[2.0])
    assert run.success
    return run.y[-1]


def test_rk4_converges_with_order_4(asym_params, reference):
    dts = np.array([0.004, 0.002, 0.001, 0.0005])
    errs = [np.max(np.abs(simulate(asym_params, Y_ASYM, 2.0, method="rk4", dt=dt,
                                   t_eval=[2.0]).y[-1] - reference)) for dt in dts]
    # error ratios per halving are 13.4, 14.8, 15.5 on this grid: the O(dt^5) terms
    # still show (fitted slope 3.86); +-0.2 admits them and rejects orders 3 and 5.
    # The smallest error (2.7e-11) is 40x the reference's own error.
    assert _fit_order(1 / dts, errs) == pytest.approx(4.0, rel=0, abs=0.2)


def test_dop853_converges_with_order_at_least_7(asym_params, reference):
    """The DOP853 formula taken at fixed steps (tolerances so loose that every
    trial step is accepted), error at t = 2 s against the reference."""
    model = Model(asym_params)
    p = model.p
    errs = []
    # h = 2 s / n from 0.025 to 0.0125 s: errors 6.4e-10, 4.1e-11, 2.7e-12, ratios of
    # 15.6 and 15.2 per factor 1.4 in h (local orders 8.2, 7.6; fitted 7.9). Coarser
    # steps are pre-asymptotic (apparent order ~12 at h = 0.05); the smallest error
    # is still 5x above the reference's own (~5e-13).
    ns = np.array([80, 112, 160])
    for n in ns:
        y = np.array(Y_ASYM, dtype=float)
        f = np.empty(4)
        model.rhs(0.0, y, p, f)
        info = KC.new_info()
        tstate = np.zeros(2)
        h, t = 2.0 / n, 0.0
        for i in range(n):
            KC.dop853_chunk(model.rhs, y, f, p, t, h, 2.0, 0.5, 1e6, 1, np.empty(0),
                           np.empty((0, 4)), 0, info, tstate)
            t = float(tstate[0])
            assert t == pytest.approx((i + 1) * h, rel=1e-12, abs=0)  # ~160 additions
        assert info[3] == 0  # no rejected step: the steps were the given ones
        errs.append(np.max(np.abs(y - reference)))
    assert _fit_order(ns, errs) >= 7.0


def test_dop853_steps_match_scipy(seed_params):
    """Same tableau, error norm, step controller and initial step as SciPy's DOP853:
    the same accepted steps, and the same end state to rounding (~1e-13 after
    hundreds of steps)."""
    import scipy.integrate as scipy_integrate  # a runtime dependency: never skipped
    model = Model(seed_params)
    ref = scipy_integrate.solve_ivp(lambda t, y: model.acceleration(y, t), (0, 5),
                                    SEED_Y0, method="DOP853", rtol=1e-10, atol=1e-10)
    run = simulate(seed_params, SEED_Y0, 5.0, rtol=1e-10, atol=1e-10, t_eval=[5.0])
    assert run.nsteps == ref.t.size - 1
    np.testing.assert_allclose(run.y[-1], ref.y[:, -1], rtol=0, atol=1e-11)


@pytest.mark.parametrize("rtol", [1e-8, 1e-10, 1e-12])
def test_dop853_energy_and_p_theta_drift_scale_with_tolerance(seed_params, rtol):
    """Each step's local error is held below rtol*(1 + |y|) per component; the
    worst case over N = 222..634 steps, N rtol |y| |grad E| ~ 1e4 rtol |E0|, is too
    loose to catch a regression. Measured drift / (rtol |E0|), |E0| = 2.45 J: 3.5,
    33 and 18 for energy at the three tolerances (p_theta: 3.6, 15, 9.5); the bound
    100 rtol |E0| is 3x the largest, so losing a digit of error control fails."""
    run = simulate(seed_params, SEED_Y0, 10.0, rtol=rtol, atol=rtol)
    assert run.success
    scale = abs(run.energy[0])
    assert run.energy_drift < 100 * rtol * scale
    assert run.p_theta_drift < 100 * rtol * scale


@pytest.mark.parametrize("dt", [1e-2, 1e-3])
def test_rk4_energy_drift_bound(seed_params, dt):
    """RK4's invariant errors scale like C dt^4 over a fixed span. C is fixed by the
    run at dt = 1e-2 over 10 s (measured drifts: energy 6.1e-6 J, p_theta 8.9e-7
    kg m^2/s); the bounds are those drifts scaled by dt^4, times 2 for the
    higher-order terms (at dt = 1e-3 the measured 2.0e-10 J and 8.3e-11 kg m^2/s are
    0.33 and 0.93 of the scaled drifts 6.1e-10 and 8.9e-11), plus rounding."""
    run = simulate(seed_params, SEED_Y0, 10.0, method="rk4", dt=dt)
    assert run.success
    assert run.energy_drift < 2 * 6.1e-6 * (dt / 1e-2) ** 4 + 1e-13
    assert run.p_theta_drift < 2 * 8.9e-7 * (dt / 1e-2) ** 4 + 1e-13


def test_time_reversal_returns_to_the_initial_state(asym_params):
    """The equations are reversible (T is quadratic in the rates, V independent
    of them): run T forward, flip the rates, run T again, flip back. DOP853 at
    rtol 1e-13: measured 1.4e-12 (the rates; the angles 8e-15); bound 1e-11."""
    T = 3.0
    fwd = simulate(asym_params, Y_ASYM, T, rtol=1e-13, atol=1e-13, t_eval=[T])
    y = fwd.y[-1] * np.array([1, 1, -1, -1])
    back = simulate(asym_params, y, T, rtol=1e-13, atol=1e-13, t_eval=[T])
    np.testing.assert_allclose(back.y[-1] * np.array([1, 1, -1, -1]), Y_ASYM, rtol=0,
                               atol=1e-11)


def test_mirror_symmetry_phi_to_minus_phi(asym_params):
    """Reflection in the plane of the fixed axis and rod 1 maps (theta, phi) to
    (-theta, -phi) for the whole family (M even, f odd): the mirrored start gives
    the mirrored trajectory. RK4 evaluates exactly mirrored arithmetic, so the
    agreement is to rounding."""
    a = simulate(asym_params, Y_ASYM, 2.0, method="rk4", dt=1e-3)
    b = simulate(asym_params, -np.array(Y_ASYM), 2.0, method="rk4", dt=1e-3)
    np.testing.assert_allclose(b.y, -a.y, rtol=0, atol=1e-12)


def test_output_grid_is_independent_of_the_steps(seed_params):
    """RK4 samples between steps come from a cubic Hermite interpolant (error
    O(dt^4) like the method); on a step they are the step's value exactly. Off the
    steps, against DOP853 at rtol 1e-13: measured 5.4e-11 (dt = 1e-3), bound 2e-10."""
    on = simulate(seed_params, SEED_Y0, 1.0, method="rk4", dt=1e-3, output_dt=0.1)
    fine = simulate(seed_params, SEED_Y0, 1.0, method="rk4", dt=1e-3, output_dt=1e-3)
    np.testing.assert_array_equal(on.y, fine.y[::100])
    off = simulate(seed_params, SEED_Y0, 1.0, method="rk4", dt=1e-3, t_eval=[0.12345, 0.5])
    ref = simulate(seed_params, SEED_Y0, 1.0, rtol=1e-13, atol=1e-13, t_eval=[0.12345, 0.5])
    np.testing.assert_allclose(off.y, ref.y, rtol=0, atol=2e-10)
    assert on.t[-1] == 1.0 and on.t.size == 11


def test_dop853_dense_output_matches_tight_run(seed_params):
    """Samples between the steps of a run at rtol 1e-10 (110 steps) agree with a tight
    run within its global error: measured 3.8e-9 (|y| <= 5.8), bound 1e-8. The dense
    output's own accuracy (~1e-10 within a step) is tested in test_dense_output.py."""
    grid = np.linspace(0, 3, 301)
    loose = simulate(seed_params, SEED_Y0, 3.0, rtol=1e-10, atol=1e-10, t_eval=grid)
    tight = simulate(seed_params, SEED_Y0, 3.0, rtol=3e-14, atol=3e-14, t_eval=grid)
    np.testing.assert_allclose(loose.y, tight.y, rtol=0, atol=1e-8)


def test_chunking_does_not_change_a_bit(seed_params, monkeypatch):
    """The driver's chunk size (for the progress bar) must not change results."""
    from spatial_pendulum.integrate import DOP853, RK4

    a = simulate(seed_params, SEED_Y0, 2.0, rtol=1e-11)
    b_rk = simulate(seed_params, SEED_Y0, 2.0, method="rk4", dt=1e-3)
    monkeypatch.setattr(DOP853, "chunk", 7)
    monkeypatch.setattr(RK4, "chunk", 13)
    np.testing.assert_array_equal(simulate(seed_params, SEED_Y0, 2.0, rtol=1e-11).y, a.y)
    np.testing.assert_array_equal(
        simulate(seed_params, SEED_Y0, 2.0, method="rk4", dt=1e-3).y, b_rk.y)


def test_rk4_uneven_step_is_shortened_uniformly(seed_params):
    run = simulate(seed_params, SEED_Y0, 1.0, method="rk4", dt=0.3)
    assert run.nsteps == 4
    assert run.settings["dt_used"] == 0.25


def test_blow_up_stops_with_status_and_no_nan_rows(seed_params):
    """A rate of 1e150 rad/s gives accelerations ~1e300: the second step overflows."""
    run = simulate(seed_params, (0.0, 1.0, 1e150, 0.0), 1.0, method="rk4", dt=1e-3)
    assert run.status == K.NONFINITE and not run.success
    assert "non-finite at t = 0.001" in run.message
    assert np.all(np.isfinite(run.y)) and run.t.size == 1
    run = simulate(seed_params, (0.0, 1.0, 1e150, 0.0), 1.0)
    assert run.status == K.NONFINITE and np.all(np.isfinite(run.y))


def test_step_budget(seed_params):
    run = simulate(seed_params, SEED_Y0, 10.0, rtol=1e-12, max_steps=10)
    assert run.status == K.MAX_STEPS and run.nsteps == 10
    assert run.t[-1] < 10.0


def test_p_theta_conserved_only_for_vertical_axis(asym_params):
    run = simulate(asym_params, Y_ASYM, 3.0, rtol=1e-12, atol=1e-12)
    assert not Model(asym_params).p_theta_conserved
    assert run.p_theta_drift > 1e-3  # gravity torques the tilted axis
    assert run.energy_drift < 1e-9
    vertical = simulate(asym_params.__class__(asym_params.body1, asym_params.body2,
                                              axis_angle=1.2), Y_ASYM, 3.0, rtol=1e-12,
                        atol=1e-12)
    assert vertical.p_theta_drift < 1e-9


def test_trajectory_to_xarray(seed_params):
    run = simulate(seed_params, SEED_Y0, 0.5, output_dt=0.1)
    ds = run.to_xarray()
    assert list(ds.data_vars) == ["theta", "phi", "theta_dot", "phi_dot", "energy", "p_theta"]
    assert ds["phi"].attrs["units"] == "rad"
    np.testing.assert_array_equal(ds["t"].values, run.t)
    assert ds.attrs["status"] == 0
    drift = np.max(np.abs(run.energy - run.energy[0]))
    assert ds.attrs["energy_drift"] == run.energy_drift == drift


# ------------------------------------------------------------------ solver= objects


def _solver_options(cls):
    """Options of every method, away from its defaults where it has them."""
    return {"dt": 0.01} if cls.fixed_step else {"rtol": 1e-9, "atol": 1e-9}


@pytest.mark.parametrize("name", list(SOLVERS))
def test_a_solver_object_gives_the_bits_of_its_method_name(seed_params, name):
    """simulate(solver=SOLVERS[name](**options)) is simulate(method=name, **options):
    samples, invariants, counts, settings and message, bit for bit."""
    opts = _solver_options(SOLVERS[name])
    by_name = simulate(seed_params, Y_ASYM, 0.5, method=name, output_dt=0.05, **opts)
    by_object = simulate(seed_params, Y_ASYM, 0.5, solver=SOLVERS[name](**opts),
                         output_dt=0.05)
    assert by_name.success and by_object.method == name
    for field in ("t", "y", "energy", "p_theta"):
        assert np.array_equal(getattr(by_object, field), getattr(by_name, field)), field
    assert dict(by_object.settings) == dict(by_name.settings)
    assert all(by_object.settings[k] == v for k, v in opts.items())
    assert dict(by_object.stats) == dict(by_name.stats)
    assert by_object.message == by_name.message and by_object.status == by_name.status


@pytest.mark.parametrize("given", [
    {"method": "rk4"}, {"method": "dop853"}, {"dt": 0.01}, {"rtol": 1e-9}, {"atol": 1e-9},
    {"max_steps": 100}, {"newton_rtol": 1e-12}, {"method": "rk4", "dt": 0.001},
])
def test_a_solver_object_with_a_method_or_options_is_one_line(seed_params, given):
    """Both ways at once is ambiguous, even where they agree: refused, naming each."""
    with pytest.raises(SolverError, match="give either solver or method and its options, "
                                          "not both") as info:
        simulate(seed_params, Y_ASYM, 0.5, solver=RK4(dt=0.01), **given)
    text = str(info.value)
    assert "\n" not in text and "solver=RK4(dt=0.01)" in text
    for key, value in given.items():
        assert f"{key}={value!r}" in text


def test_a_solver_object_with_options_given_as_none_is_accepted(seed_params):
    """None is "not given" (the API's rule for options), so it does not conflict."""
    run = simulate(seed_params, Y_ASYM, 0.5, solver=RK4(dt=0.01), method=None, dt=None,
                   rtol=None, atol=None, max_steps=None)
    assert run.settings["dt"] == 0.01 and run.method == "rk4"


@pytest.mark.parametrize("bad", ["rk4", RK4, 3])
def test_a_solver_that_is_no_registered_solver_object_is_refused(seed_params, bad):
    with pytest.raises(SolverError, match=r"solver must be a solver of integrate\.SOLVERS "
                                          r"\(RK4, DOP853, .*\), got ") as info:
        simulate(seed_params, Y_ASYM, 0.5, solver=bad)
    assert "\n" not in str(info.value)


def test_a_solver_object_is_checked_against_the_span(seed_params):
    """The span checks of the name's path apply to the object (solver_for's)."""
    with pytest.raises(SolverError) as by_object:
        simulate(seed_params, Y_ASYM, 0.5, solver=RK4(dt=2.0))
    with pytest.raises(SolverError) as by_name:
        simulate(seed_params, Y_ASYM, 0.5, method="rk4", dt=2.0)
    assert str(by_object.value) == str(by_name.value)
