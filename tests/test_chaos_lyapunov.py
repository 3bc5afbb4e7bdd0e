"""Lyapunov exponents, tangent dynamics and divergence (spatial_pendulum.chaos) against
known values: the Lorenz system's spectrum from the literature and its exact trace,
finite differences of the flow, the log(t)/t decay of an integrable system, the +/-
pairs of a Hamiltonian spectrum, and the two methods of the largest exponent against
each other."""

from __future__ import annotations

import math

import numba
import numpy as np
import pytest

from helpers import SEED, SEED_Y0
from spatial_pendulum import integrate as I
from spatial_pendulum.chaos import (
    DEFAULT_SOLVER,
    divergence,
    largest_exponent,
    lyapunov_spectrum,
    max_lyapunov,
    pair_system,
    tangent_system,
)
from spatial_pendulum.chaos.tangent import split_tangent, tangent_state
from spatial_pendulum.errors import RunFailed, SolverError
from spatial_pendulum.model.compiled import Model
from spatial_pendulum.model.params import PendulumParams
from test_integrate import lorenz, lorenz_jac  # the one compiled Lorenz system of the tests

SIGMA, RHO, BETA = 10.0, 28.0, 8.0 / 3.0
#: The Lorenz system's spectrum at the classical parameters (Sprott, "Chaos and
#: Time-Series Analysis", 2003, Table A.1; also ChaosTools.jl's documentation).
LORENZ_SPECTRUM = (0.9056, 0.0, -14.5723)
LORENZ_TRACE = -(SIGMA + 1.0 + BETA)


@numba.njit(I.RHS_SIGNATURE)
def push(t, y, p, out):
    out[0] = 0.0
    out[1] = 0.0
    out[2] = 0.1
    out[3] = 0.0


LORENZ = I.System(lorenz, 3, [SIGMA, RHO, BETA], jac=lorenz_jac, name="Lorenz")
LORENZ_Y0 = [1.0, 1.0, 1.0]
#: The plane double pendulum of two uniform rods (tilt 90, axis_angle 0, the
#: paper's Fig. 1) and the seed's pendulum (vertical axis: integrable).
PLANE = Model(PendulumParams.uniform_rods(mass1=1, length1=1, mass2=1, length2=1,
                                          tilt=math.pi / 2, axis_angle=0.0)).system()
SEED_SYSTEM = Model(SEED.params).system()
#: Both rods horizontal, at rest: 19.6 J above both hanging (2 g), chaotic.
PLANE_Y0 = [math.pi / 2, 0.0, 0.0, 0.0]
#: RK4 at 1e-3 s: the joint rates of PLANE_Y0's orbit stay below 25 rad/s (measured
#: 8 and 23 over 300 s), so dt times them is below 0.025.
RK4_PENDULUM = I.RK4(dt=1e-3)


# ---------------------------------------------------------------- tangent dynamics
def test_tangent_vectors_are_the_derivative_of_the_flow():
    """Q(t) from Q(0) = I against central differences of the flow, over 1 s of the
    Lorenz system (each column grows to ~10). Finite differences with h = 1e-5 are
    exact to O(h^2 |f'''|) ~ 1e-8 relative, and both runs to rtol 1e-12."""
    solver = I.DOP853(rtol=1e-12, atol=1e-12)
    ts = tangent_system(LORENZ)
    sol = I.solve(ts, solver, tangent_state(LORENZ_Y0, np.eye(3)), 1.0)
    y, Q = split_tangent(sol.y_final, 3, 3)
    ref = I.solve(LORENZ, solver, LORENZ_Y0, 1.0).y_final
    np.testing.assert_allclose(y, ref, rtol=1e-9, atol=0)  # 4.5e-13 measured
    h = 1e-5
    fd = np.empty((3, 3))
    for j in range(3):
        e = np.eye(3)[j] * h
        plus = I.solve(LORENZ, solver, np.add(LORENZ_Y0, e), 1.0).y_final
        minus = I.solve(LORENZ, solver, np.subtract(LORENZ_Y0, e), 1.0).y_final
        fd[:, j] = (plus - minus) / (2 * h)
    np.testing.assert_allclose(Q, fd, rtol=1e-6, atol=1e-6 * np.abs(fd).max())


def test_tangent_field_is_compiled_once_and_takes_any_p():
    a = tangent_system(LORENZ, k=2)
    b = tangent_system(LORENZ.with_p([10.0, 20.0, 1.0]), k=2)
    assert a.rhs is b.rhs and a.n == b.n == 3 + 3 * 2
    x = tangent_state(LORENZ_Y0, np.eye(3)[:, :2])
    jac = np.empty((3, 3))
    lorenz_jac(0.0, np.array(LORENZ_Y0), np.array([10.0, 20.0, 1.0]), jac)
    out = b(0.0, x)
    np.testing.assert_array_equal(out[:3], LORENZ.with_p([10.0, 20.0, 1.0])(0.0, LORENZ_Y0))
    np.testing.assert_array_equal(out[3:].reshape(3, 2), jac[:, :2])  # J I = J
    assert tangent_system(LORENZ).n == 12  # k defaults to n
    pair = pair_system(LORENZ)
    np.testing.assert_array_equal(pair(0.0, [1, 2, 3, 1, 2, 3])[3:], LORENZ(0.0, [1, 2, 3]))


def test_bad_inputs_are_refused():
    # a system without jac, and the implicit methods, are no longer refused: the
    # automatic Jacobian (tests/test_autojac.py)
    forced = I.System(SEED_SYSTEM.rhs, 4, SEED_SYSTEM.p, jac=SEED_SYSTEM.jac, inputs=push)
    with pytest.raises(SolverError, match="inputs"):
        tangent_system(forced)
    with pytest.raises(SolverError, match=r"k \(the number of tangent vectors\) must be"):
        lyapunov_spectrum(LORENZ, LORENZ_Y0, t_total=1.0, k=4)
    with pytest.raises(SolverError, match="dt_orth must be <= t_total"):
        lyapunov_spectrum(LORENZ, LORENZ_Y0, t_total=1.0, dt_orth=2.0)
    with pytest.raises(SolverError, match="dt_orth must be >= the solver's step"):
        lyapunov_spectrum(LORENZ, LORENZ_Y0, t_total=1.0, dt_orth=1e-3, solver=I.RK4(dt=0.01))
    with pytest.raises(SolverError, match="t_total"):
        max_lyapunov(LORENZ, LORENZ_Y0, t_total=-1.0)
    with pytest.raises(SolverError, match="d0 must lie"):
        max_lyapunov(LORENZ, LORENZ_Y0, t_total=1.0, d_upper=1e-12)
    with pytest.raises(SolverError, match="direction"):
        divergence(LORENZ, LORENZ_Y0, t_total=1.0, direction=[0, 0, 0])
    for y0 in ([1.0, 1.0], [1.0, 1.0, math.nan], [1.0, True, 1.0], "abc"):
        with pytest.raises(SolverError, match="y0"):
            lyapunov_spectrum(LORENZ, y0, t_total=1.0)


def test_a_run_that_blows_up_is_a_run_failure():
    # y' = y^2 from 1 blows up at t = 1: the tangent run fails before t_total = 2
    with pytest.raises(RunFailed, match="tangent integration failed"):
        lyapunov_spectrum(I.System(_blowup, 1, jac=_blowup_jac), [1.0], t_total=2.0)


@numba.njit(I.RHS_SIGNATURE, error_model="numpy")
def _blowup(t, y, p, out):
    out[0] = y[0] * y[0]


@numba.njit(I.JAC_SIGNATURE, error_model="numpy")
def _blowup_jac(t, y, p, J):
    J[0, 0] = 2.0 * y[0]


# -------------------------------------------------------------------- Lorenz
def test_lorenz_spectrum_matches_the_literature():
    """1e4 s (1.3 s of CPU): the blocking error of lambda_1 is about 0.002 (0.2 %;
    measured 0.0019: the last level of the 10^4 one-second QR intervals with >= 8
    blocks, 9 blocks of 1024 s), so 1 % is five of them; lambda_2 = 0 is checked to
    1 % of lambda_1 (it converges like 1/T: 1e-4 here, measured 5e-4). The reference
    within 4 errors: Student's t with 8 degrees of freedom exceeds 4 with probability
    0.4 %, less here, where the error is conservative (chaos/lyapunov.py: 1.9 times
    the spread of repeated runs at 1e3 s); measured 1.2 errors."""
    spec = lyapunov_spectrum(LORENZ, LORENZ_Y0, t_total=1e4, t_transient=10.0)
    lam = spec.exponents
    assert lam[0] == pytest.approx(LORENZ_SPECTRUM[0], rel=0.01, abs=0)
    assert abs(lam[1]) < 0.01 * LORENZ_SPECTRUM[0]
    assert lam[2] == pytest.approx(LORENZ_SPECTRUM[2], rel=0.01, abs=0)
    # the error estimate is small and honest: the reference within 4 errors
    assert spec.error[0] < 0.005 * lam[0]
    assert abs(lam[0] - LORENZ_SPECTRUM[0]) < 4 * spec.error[0]
    assert spec.pair_sums.shape == (1,)
    assert spec.pair_sums[0] == pytest.approx(lam[0] + lam[2], rel=1e-14, abs=0)  # 0 measured
    assert spec.curve.shape == (spec.t.size, 3) and spec.t.size == 10_000
    assert spec.t[0] == pytest.approx(11.0, rel=1e-14, abs=0) and spec.t[-1] == pytest.approx(
        10010.0, rel=1e-14, abs=0)  # both exact measured: rel 1e-14 is 100 ulp of 11
    assert spec.t_total == pytest.approx(1e4, rel=1e-14, abs=0)  # exact measured
    # exact measured
    np.testing.assert_allclose(np.sort(spec.curve[-1])[::-1], lam, rtol=1e-14, atol=0)
    assert list(spec.to_dict()) == ["exponents", "pair_sums", "t_total", "error"]


@pytest.mark.parametrize("options", [{}, {"control_tangent": True},
                                     {"solver": I.RK4(dt=1e-3)}],
                         ids=["dop853", "dop853-tangent-controlled", "rk4"])
def test_lorenz_sum_is_the_trace(options):
    """The exponents sum to the mean of the trace of J (Liouville; the R factors'
    determinants are the volume growth), here the constant -(sigma + 1 + beta), for
    any averaging time: what remains is integration error (measured 7e-9, 2e-9 and
    1e-8 at these settings); a tangent map off by 1e-6 would show."""
    spec = lyapunov_spectrum(LORENZ, LORENZ_Y0, t_total=100.0, **options)
    assert spec.sum == pytest.approx(LORENZ_TRACE, rel=0, abs=1e-6)


def test_lorenz_max_lyapunov_two_trajectories():
    """The two-trajectory method over 1e3 s: its statistical error is about that of
    the spectrum's lambda_1 at 1e3 s, whose blocking error is 0.0069 (15 blocks of
    64 s; conservative for Lorenz: the spread of repeated runs is 0.0045,
    chaos/lyapunov.py), so 3 % (0.027) is four blocking errors, six spreads."""
    lam = max_lyapunov(LORENZ, LORENZ_Y0, t_total=1e3, t_transient=10.0)
    assert lam == pytest.approx(LORENZ_SPECTRUM[0], rel=0.03, abs=0)


# ------------------------------------------------------------------ pendulum
def test_seed_pendulum_largest_exponent_decays_like_log_t_over_t():
    """The seed's pendulum is integrable (E and p_theta): on its torus tangent vectors
    grow linearly (a shear), |Q(T)| ~ c T, so lambda_1(T) = log(c T) / T and
    T lambda_1(T) - log T -> log c is constant. A 1/T decay would make it fall by
    log(10) = 2.3 per decade of T, a positive exponent rise without bound: it must
    stay within 1 across two decades (measured 0.27 .. 0.67)."""
    values = []
    for T in (100.0, 1000.0, 10000.0):
        lam = lyapunov_spectrum(SEED_SYSTEM, SEED_Y0, t_total=T, k=1).exponents[0]
        assert 0.0 < lam < 2.0 * math.log(T) / T
        values.append(T * lam - math.log(T))
    assert max(values) - min(values) < 1.0, values


def test_seed_pendulum_full_spectrum_tends_to_zero():
    """Integrable: all four exponents are O(log(T) / T), 0.0069 at T = 1000."""
    spec = lyapunov_spectrum(SEED_SYSTEM, SEED_Y0, t_total=1000.0)
    assert np.all(np.abs(spec.exponents) < 2 * math.log(1000.0) / 1000.0)


@pytest.fixture(scope="module")
def plane_spectrum():
    return lyapunov_spectrum(PLANE, PLANE_Y0, t_total=1000.0)


def test_plane_double_pendulum_is_chaotic(plane_spectrum):
    """Both rods horizontal at rest (E - E_min = 2 g = 19.6 J, half the way to both
    rods upright, 39.2 J): a clearly
    positive exponent, about 1.2 1/s, more than 20 of its errors (0.04) from 0."""
    lam = plane_spectrum.exponents
    assert lam[0] > 0.5
    assert lam[0] > 20 * plane_spectrum.error[0]


def test_plane_double_pendulum_spectrum_is_hamiltonian(plane_spectrum):
    """A Hamiltonian flow with two degrees of freedom: (lambda, 0, 0, -lambda). The
    pair sums lambda_i + lambda_{n-1-i} are 0 within their errors (the sum of the
    two blocking errors) and below 1 % of lambda_1, and the middle pair is near zero:
    finite-time exponents converge to 0 like 1/T (3 / T = 0.003 here)."""
    spec = plane_spectrum
    lam, err = spec.exponents, spec.error
    assert spec.pair_sums.shape == (2,)
    for i in range(2):
        assert abs(spec.pair_sums[i]) < err[i] + err[3 - i]
        assert abs(spec.pair_sums[i]) < 0.01 * lam[0]
    assert abs(lam[1]) < 0.01 and abs(lam[2]) < 0.01
    assert spec.sum == pytest.approx(0.0, rel=0, abs=1e-3)  # Liouville: no volume change


def test_plane_double_pendulum_spectrum_against_two_trajectories():
    """The two methods on the same trajectory: with a fixed step the state is
    advanced bit for bit alike in both runs (the tangent vectors and the second
    trajectory do not act on it), so they differ only by the linearisation and the
    initial directions' alignment, O(1) / T. Measured 0.3 % at 300 s; 3 %."""
    spec = lyapunov_spectrum(PLANE, PLANE_Y0, t_total=300.0, solver=RK4_PENDULUM)
    two = max_lyapunov(PLANE, PLANE_Y0, t_total=300.0, solver=RK4_PENDULUM)
    assert two == pytest.approx(spec.exponents[0], rel=0.03, abs=0)
    # k = 1 follows the first QR column: the largest exponent of the full spectrum
    one = largest_exponent(PLANE, PLANE_Y0, t_total=300.0, solver=RK4_PENDULUM)
    assert one == pytest.approx(spec.exponents[0], rel=0.03, abs=0)


def test_blocking_error_of_ar1_series_and_its_limits():
    """20 AR(1) series x_i = a x_(i-1) + e_i, a = 0.9, m = 2^16 terms: the variance of
    the mean is var(x) (1 + a) / (1 - a) / m for m >> 1 / (1 - a) (the integrated
    autocorrelation time 2 tau = 19), sqrt(19) = 4.4 times the naive std / sqrt(m).
    The last level with 8 blocks has 8 to 15 blocks of 4096 or more terms (200 tau:
    the correlation is gone); each error is the std of those, 20 to 25 % off, the
    root mean square over 20 series 5 %: within 15 %. With m = min_blocks there is
    one level, the plain standard error; with m - 1 none (NaN)."""
    from scipy.signal import lfilter

    from spatial_pendulum.chaos.lyapunov import blocking_error, blocking_levels

    rng = np.random.default_rng(3)
    a, m = 0.9, 2 ** 16
    x = lfilter([1.0], [1.0, -a], rng.standard_normal((m + 1000, 20)), axis=0)[1000:]
    exact = math.sqrt(1 / (1 - a * a) * (1 + a) / (1 - a) / m)
    levels = blocking_levels(x, 8)
    assert levels.shape == (14, 20)  # 2^16 .. 2^3 blocks
    err = blocking_error(levels)
    assert math.sqrt(np.mean(err ** 2)) == pytest.approx(exact, rel=0.15, abs=0)
    # the correlation is seen, not the naive error (4.4 times lower: twice it is 0.46 of
    # the exact error; the least of the 20 errors, seeded, measured 0.60 of it)
    assert np.all(err > 2 * levels[0])
    y = rng.standard_normal((8, 2))
    np.testing.assert_allclose(blocking_error(blocking_levels(y, 8)),
                               y.std(axis=0, ddof=1) / math.sqrt(8), rtol=1e-15, atol=0)
    assert np.isnan(blocking_error(blocking_levels(y[:7], 8))).all()


def test_min_blocks_at_and_one_past_its_limit():
    """min_blocks = 2, the least that gives a standard deviation: 8 QR intervals of
    Lorenz give levels of 8, 4 and 2 blocks, and the error is the last, two blocks of
    4 s: std(ddof=1) / sqrt(2) = abs(a - b) / 2 of their mean rates, here computed
    from the rates recovered out of the convergence curve (t_i curve_i is the sum of
    the logs; rounding of sums of 8 logs of order 15: 1e-12). min_blocks = 1, a
    level of one block and no deviation, is refused in one line."""
    spec = lyapunov_spectrum(LORENZ, LORENZ_Y0, t_total=8.0, min_blocks=2)
    assert spec.blocking.shape == (3, 3) and spec.settings["min_blocks"] == 2
    sums = spec.t[:, None] * spec.curve  # t0 = 0, dt_orth = 1
    rates = np.diff(np.vstack([np.zeros(3), sums]), axis=0)
    blocks = rates.reshape(2, 4, 3).mean(axis=1)
    expected = np.abs(blocks[0] - blocks[1]) / 2
    np.testing.assert_allclose(np.sort(spec.error), np.sort(expected), rtol=0, atol=1e-12)
    with pytest.raises(SolverError, match=r"^min_blocks must be an integer >= 2, got 1$"):
        lyapunov_spectrum(LORENZ, LORENZ_Y0, t_total=8.0, min_blocks=1)


def test_spectrum_error_covers_the_spread_of_repeated_runs():
    """24 orbits of the plane double pendulum's chaotic sea (initial states 3 mrad
    apart: independent after a few Lyapunov times), 200 s each: if the error is the
    standard deviation of lambda_1(200 s), the spread s of the 24 values satisfies
    s^2 / sigma^2 ~ chi^2_23 / 23, in [0.57^2, 1.47^2] with probability 0.998. So
    the spread over the root mean square of the reported errors must lie in
    [0.57, 1.47] (measured 1.13 with 80 orbits, 1.19 for the former ten-batch error;
    1.12 here)."""
    lams, errs = [], []
    for i in range(24):
        spec = lyapunov_spectrum(PLANE, [math.pi / 2 + 0.003 * i, 0.001 * i, 0.0, 0.0],
                                 t_total=200.0, k=1)
        lams.append(spec.exponents[0])
        errs.append(spec.error[0])
    ratio = np.std(lams, ddof=1) / math.sqrt(np.mean(np.square(errs)))
    assert 0.57 < ratio < 1.47, ratio


def test_spectrum_is_reproducible():
    a = lyapunov_spectrum(PLANE, PLANE_Y0, t_total=20.0, t_transient=5.0, k=2)
    b = lyapunov_spectrum(PLANE, PLANE_Y0, t_total=20.0, t_transient=5.0, k=2)
    np.testing.assert_array_equal(a.exponents, b.exponents)
    assert a.exponents.shape == (2,) and a.pair_sums.size == 0
    assert a.settings["solver"]["method"] == DEFAULT_SOLVER.name
    with pytest.raises(ValueError):
        a.exponents[0] = 1.0  # read-only


# ---------------------------------------------------------------- divergence
def test_divergence_of_the_chaotic_and_the_integrable_pendulum(plane_spectrum):
    """Started 1e-9 apart: on the chaotic orbit the separation reaches 1e-2 after
    about log(1e-2 / 1e-9) / lambda_1 = 16 / 1.2 = 13 s (a finite-time rate: within a
    factor 1.6 either way), then saturates at O(1); on the seed's torus it grows
    only linearly and stays below 1e-6 over 30 s (measured 1.3e-7)."""
    div = divergence(PLANE, PLANE_Y0, t_total=30.0)
    assert div.t[0] == 0.0 and div.t[-1] == 30.0 and div.t.size == 1001
    assert div.log10_separation[0] == pytest.approx(-9.0, rel=0, abs=1e-6)  # 9.0e-9 measured
    expected = math.log(1e-2 / 1e-9) / plane_spectrum.exponents[0]
    assert expected / 1.6 < div.predictability_time < 1.6 * expected
    i = np.searchsorted(div.t, div.predictability_time)
    assert div.log10_separation[i - 1] < -2.0 <= div.log10_separation[i]
    assert div.log10_separation[-1] > -1.0  # saturated
    calm = divergence(SEED_SYSTEM, SEED_Y0, t_total=30.0)
    assert math.isnan(calm.predictability_time)
    assert calm.log10_separation.max() < -6.0


def test_the_tangent_runs_tolerance_trick_follows_the_solvers_declaration():
    """tangent_run_solver scales the tolerances and the tangent vectors for a solver
    that declares an RMS error norm (DOP853: the formula it had, to the bit), and
    leaves every other solver as given (Vern9 does not declare it, keeping its
    bits); a solver that declares it gets the trick whatever its class."""
    from dataclasses import dataclass
    from typing import ClassVar

    from spatial_pendulum.chaos.lyapunov import TANGENT_SCALE, tangent_run_solver
    from spatial_pendulum.integrate.solvers import RTOL_MIN

    n, size = 4, 20
    f = math.sqrt(n / size)
    for name, cls in I.SOLVERS.items():
        solver = I.make_solver(name, **({"dt": 0.01} if cls.fixed_step else
                                        {"rtol": 1e-10, "atol": 1e-11}))
        assert tangent_run_solver(solver, n, size, True) == (solver, 1.0)
        run, scale = tangent_run_solver(solver, n, size, False)
        if cls.rms_error_norm:
            assert scale == TANGENT_SCALE
            assert (run.rtol, run.atol) == (max(RTOL_MIN, 1e-10 * f), 1e-11 * f)
        else:
            assert (run, scale) == (solver, 1.0)
    assert [n for n, c in I.SOLVERS.items() if c.rms_error_norm] == ["dop853"]

    @dataclass(frozen=True)
    class DeclaredVern9(I.Vern9):
        rms_error_norm: ClassVar[bool] = True

        def with_tolerance_scale(self, factor):
            return I.Vern9(rtol=self.rtol * factor, atol=self.atol * factor)

    run, scale = tangent_run_solver(DeclaredVern9(rtol=1e-10, atol=1e-10), n, size, False)
    assert scale == TANGENT_SCALE and run == I.Vern9(rtol=1e-10 * f, atol=1e-10 * f)
