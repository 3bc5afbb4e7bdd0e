"""SALI, GALI_k and the 0-1 test (spatial_pendulum.chaos.indicators) against independent
references: the power laws of GALI_k on a torus of an integrable system (two
uncoupled pendula, and the pendulum on a vertical axis), Skokos' exponential law on a
chaotic orbit of the Henon-Heiles system and of the plane double pendulum against
the finite-time spectrum of the same window, GALI_k recomputed from the variational
equations in scipy, the exact relation of SALI to GALI_2, and the 0-1 test on
analytic quasi-periodic signals and on the logistic map at r = 4."""

from __future__ import annotations

import math

import numba
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from helpers import SEED
from spatial_pendulum import integrate as I
from spatial_pendulum.chaos import gali, lyapunov_spectrum, sali, zero_one_test
from spatial_pendulum.errors import SolverError
from spatial_pendulum.model.compiled import Model
from spatial_pendulum.model.params import PendulumParams


@numba.njit(I.RHS_SIGNATURE)
def henon_heiles(t, y, p, out):
    x, yy, px, py = y[0], y[1], y[2], y[3]
    out[0] = px
    out[1] = py
    out[2] = -x - 2.0 * x * yy
    out[3] = -yy - x * x + yy * yy


@numba.njit(I.JAC_SIGNATURE)
def henon_heiles_jac(t, y, p, J):
    x, yy = y[0], y[1]
    for i in range(4):
        for j in range(4):
            J[i, j] = 0.0
    J[0, 2] = 1.0
    J[1, 3] = 1.0
    J[2, 0] = -1.0 - 2.0 * yy
    J[2, 1] = -2.0 * x
    J[3, 0] = -2.0 * x
    J[3, 1] = -1.0 + 2.0 * yy


@numba.njit(I.RHS_SIGNATURE)
def two_pendula(t, y, p, out):
    out[0] = y[2]
    out[1] = y[3]
    out[2] = -math.sin(y[0])
    out[3] = -math.sin(y[1])


@numba.njit(I.JAC_SIGNATURE)
def two_pendula_jac(t, y, p, J):
    for i in range(4):
        for j in range(4):
            J[i, j] = 0.0
    J[0, 2] = 1.0
    J[1, 3] = 1.0
    J[2, 0] = -math.cos(y[0])
    J[3, 1] = -math.cos(y[1])


#: H = (px^2 + py^2 + x^2 + y^2) / 2 + x^2 y - y^3 / 3; at E = 0.1247 (about 1/8) this
#: state lies in the chaotic layer (lambda_1 about 0.02 to 0.03 over 1e3 s).
HH = I.System(henon_heiles, 4, [], jac=henon_heiles_jac, name="Henon-Heiles")
HH_CHAOTIC = [0.0, -0.25, 0.42, 0.0]
#: H = sum p_i^2 / 2 - cos q_i: integrable, every orbit on a 2-torus, the frequencies
#: depending on the amplitudes (the twist the power laws need).
PENDULA = I.System(two_pendula, 4, [], jac=two_pendula_jac, name="two pendula")
PENDULA_Y0 = [1.0, 0.5, 0.0, 0.3]
#: The seed's pendulum (vertical axis: integrable, E and p_theta) off p_theta = 0,
#: whose orbits are periodic (docs/chaos.md), on a 2-torus.
SEED_TORUS = [0.0, math.pi / 3, 0.5, 0.0]
PLANE = Model(PendulumParams.uniform_rods(mass1=1, length1=1, mass2=1, length2=1,
                                          tilt=math.pi / 2, axis_angle=0.0)).system()
PLANE_Y0 = [math.pi / 2, 0.0, 0.0, 0.0]


def log_slope(t, v, t_min):
    """Slope of log v against log t for t >= t_min, where v > 1e-9 (below, the
    unit vectors' rounding, 1e-16, is no longer small against the volume)."""
    m = (t >= t_min) & (v > 1e-9)
    assert m.sum() > 20
    return float(np.polyfit(np.log(t[m]), np.log(v[m]), 1)[0])


# ------------------------------------------------------------------ regular
@pytest.mark.parametrize("system,y0,t_total,t_min4",
                         [(PENDULA, PENDULA_Y0, 1e4, 1e3),
                          (Model(SEED.params).system(), SEED_TORUS, 3e3, None)],
                         ids=["two-pendula", "vertical-axis-pendulum"])
def test_gali_of_a_torus_decays_by_the_power_laws(system, y0, t_total, t_min4):
    """N = 2 degrees of freedom on a 2-torus (Skokos et al. 2007, Sec. 4): GALI_2 ~
    const, GALI_3 ~ t^-2, GALI_4 ~ t^-4. The deviation vectors fall into the torus'
    tangent plane, sheared linearly, so the laws hold up to O(1/t) corrections: fitted
    over the last decade (GALI_4 while above 1e-9) the exponents are within 0.15 of -2
    and -4 (measured -1.995 and -3.987 for the pendula, -2.002 for the vertical
    axis' GALI_3; its GALI_4 falls to 1e-9 within 80 s, by a large shear, before the
    power law sets in, and is not checked), GALI_2's above -0.1 (-0.025 and -0.001: it settles to a
    constant), and SALI stays away from 0 (above 0.1; measured 0.47 and 0.54)."""
    t_min = t_total / 10
    g2, g3 = (gali(system, y0, k, t_total=t_total) for k in (2, 3))
    assert not (g2.stopped or g3.stopped)
    assert g3.t[-1] == pytest.approx(t_total, rel=1e-12, abs=0)
    assert log_slope(g2.t, g2.values, t_min) > -0.1
    assert log_slope(g3.t, g3.values, t_min) == pytest.approx(-2.0, rel=0, abs=0.15)
    if t_min4 is not None:
        g4 = gali(system, y0, 4, t_total=t_total)
        assert log_slope(g4.t, g4.values, t_min4) == pytest.approx(-4.0, rel=0, abs=0.15)
    s = sali(system, y0, t_total=t_total)
    assert s.values.min() > 0.1


# ------------------------------------------------------------------ chaotic
@pytest.mark.parametrize("system,y0,k,dt", [(HH, HH_CHAOTIC, 2, 1.0), (HH, HH_CHAOTIC, 3, 1.0),
                                            (PLANE, PLANE_Y0, 2, 0.25)],
                         ids=["henon-heiles-2", "henon-heiles-3", "plane-2"])
def test_gali_of_a_chaotic_orbit_decays_at_skokos_rate(system, y0, k, dt):
    """GALI_k ~ exp(-sum_{i<=k} (lambda_1 - lambda_i) t): with the finite-time
    exponents of the same orbit over the same window (the spectrum's running sums
    S_i(t) = t lambda_i(t), which follow the same trajectory), the change of log GALI_k
    from a quarter of the run to its end is sum_{i<=k} Delta S_i - k Delta S_1, up to
    the vectors' approach to the unstable direction, at rate lambda_1 - lambda_2
    (measured 2.6 % for Henon-Heiles' GALI_2, whose gap is 0.03 1/s; 0.01 % and
    0.04 % for the others): 6 %. The run stops at the threshold 1e-12."""
    g = gali(system, y0, k, t_total=2000.0, dt=dt)
    assert g.stopped and g.values[-1] < 1e-12 <= g.values[-2]
    spec = lyapunov_spectrum(system, y0, t_total=float(g.t[-1]), k=k, dt_orth=dt)
    np.testing.assert_allclose(spec.t, g.t, rtol=1e-12, atol=0)  # the same samples
    cum = spec.curve * spec.t[:, None]
    predicted = cum.sum(axis=1) - k * cum[:, 0]
    a = g.t.size // 4
    lg = np.log(g.values)
    assert lg[-1] - lg[a] == pytest.approx(predicted[-1] - predicted[a], rel=0.06, abs=0)


def test_sali_of_a_chaotic_orbit_is_gali_2_exactly():
    """Unit vectors at an angle a: SALI = 2 min(sin(a/2), cos(a/2)), GALI_2 = sin(a), so
    GALI_2 = SALI sqrt(4 - SALI^2) / 2 at every sample of the same run, to rounding: the
    singular values are exact to a few ulp of the largest, about 1, so 1e-12 relative
    or 4e-16 absolute (measured 2.2e-16 absolute at GALI_2 = 1e-10). SALI reaches
    the threshold within 100 s."""
    g = gali(PLANE, PLANE_Y0, 2, t_total=200.0, dt=0.25)
    s = sali(PLANE, PLANE_Y0, t_total=200.0, dt=0.25)
    m = min(g.t.size, s.t.size)
    np.testing.assert_array_equal(g.t[:m], s.t[:m])
    ok = s.values[:m] > 1e-10
    np.testing.assert_allclose(g.values[:m][ok], s.values[:m][ok] * np.sqrt(
        4 - s.values[:m][ok] ** 2) / 2, rtol=1e-12, atol=4e-16)
    assert s.stopped and s.t[-1] < 100.0


def _scipy_gali(rhs, jac, y0, q0, times):
    """GALI_k from scipy's DOP853 on the variational equations dPhi/dt = J Phi, the
    vectors never normalised (Phi q0 grows by exp(lambda t) <= 1e15 here)."""
    n, k = q0.shape

    def field(t, x):
        y, q = x[:n], x[n:].reshape(n, k)
        return np.concatenate([rhs(y), (jac(y) @ q).ravel()])

    sol = solve_ivp(field, (0.0, times[-1]), np.concatenate([y0, q0.ravel()]),
                    method="DOP853", rtol=1e-12, atol=1e-12, t_eval=times)
    out = []
    for x in sol.y.T:
        q = x[n:].reshape(n, k)
        out.append(np.prod(np.linalg.svd(q / np.linalg.norm(q, axis=0), compute_uv=False)))
    return np.array(out)


def test_gali_against_scipy_variational_equations():
    """Henon-Heiles' chaotic orbit, GALI_2 .. GALI_4 from the same initial vectors
    recomputed in plain scipy/numpy, both DOP853 at 1e-12 over 200 s: the values agree
    to 5e-6 relative while above 1e-8 (the two runs' local errors, 1e-12, grow by
    exp(lambda_1 t), some 1e3, and GALI divides the small components by itself;
    measured 7e-7, 2e-7 and 2e-8 for k = 2, 3, 4)."""
    def rhs(y):
        x, yy, px, py = y
        return np.array([px, py, -x - 2 * x * yy, -yy - x * x + yy * yy])

    def jac(y):
        x, yy = y[0], y[1]
        return np.array([[0, 0, 1, 0], [0, 0, 0, 1], [-1 - 2 * yy, -2 * x, 0, 0],
                         [-2 * x, -1 + 2 * yy, 0, 0]], dtype=float)

    rng = np.random.default_rng(7)
    for k in (2, 3, 4):
        q0 = rng.standard_normal((4, k))
        g = gali(HH, HH_CHAOTIC, k, t_total=200.0, vectors=q0,
                 solver=I.DOP853(rtol=1e-12, atol=1e-12))
        ref = _scipy_gali(rhs, jac, np.array(HH_CHAOTIC), q0 / np.linalg.norm(q0, axis=0),
                          g.t)
        ok = ref > 1e-8
        assert ok.sum() > 50
        np.testing.assert_allclose(g.values[ok], ref[ok], rtol=5e-6, atol=0)


# ------------------------------------------------------------------ bad input
def test_gali_bad_input_is_named():
    with pytest.raises(SolverError, match=r"k \(the number of deviation vectors.*\[2, n = 4\]"
                                          r".*got 1"):
        gali(HH, HH_CHAOTIC, 1, t_total=10.0)
    with pytest.raises(SolverError, match=r"\[2, n = 4\].*got 5"):
        gali(HH, HH_CHAOTIC, 5, t_total=10.0)
    assert gali(HH, HH_CHAOTIC, 4, t_total=2.0).k == 4  # at the limit
    for bad in (0.0, 1.0, math.nan):
        with pytest.raises(SolverError, match="threshold"):
            sali(HH, HH_CHAOTIC, t_total=10.0, threshold=bad)
    with pytest.raises(SolverError, match=r"vectors must be an \(4, 2\)"):
        gali(HH, HH_CHAOTIC, 2, t_total=10.0, vectors=np.ones((4, 3)))
    with pytest.raises(SolverError, match="linearly independent"):
        gali(HH, HH_CHAOTIC, 2, t_total=10.0, vectors=np.ones((4, 2)))
    with pytest.raises(SolverError, match="dt must be <= t_total"):
        gali(HH, HH_CHAOTIC, 2, t_total=1.0, dt=2.0)
    with pytest.raises(SolverError, match="dt"):
        sali(HH, HH_CHAOTIC, t_total=1e20, dt=1e-3)  # too many samples: refused at once


# ------------------------------------------------------------------ 0-1 test
def logistic(n, x0=0.3, r=4.0):
    x = np.empty(n)
    x[0] = x0
    for i in range(1, n):
        x[i] = r * x[i - 1] * (1 - x[i - 1])
    return x


def test_zero_one_test_regular_and_chaotic_signals():
    """Quasi-periodic phi(j) = cos(j w1) + cos(j w2) (w1 = 1, w2 = sqrt(2)): p_c and q_c
    are bounded (sums of geometric series away from the resonances c = +-w_i mod 2 pi,
    which the median over c avoids), so D_c(n) is bounded and oscillating and its
    correlation with n is small: Gottwald and Melbourne report K below 0.05 at N = 5000
    (measured here in the table below), taken as the threshold 0.1. The logistic map at
    r = 4 is conjugate to the doubling map, a Bernoulli shift: p_c is a random walk,
    D_c(n) grows linearly, K -> 1 with N; K > 0.9 at N = 5000 (measured 0.99)."""
    j = np.arange(5000)
    reg = zero_one_test(np.cos(j * 1.0) + np.cos(j * math.sqrt(2.0)))
    chaos = zero_one_test(logistic(5000))
    assert abs(reg.K) < 0.1, reg.K
    assert chaos.K > 0.9, chaos.K
    assert reg.n_cut == 500 and reg.n_samples == 5000 and reg.K_c.shape == (100,)
    assert np.all((reg.c > math.pi / 5) & (reg.c < 4 * math.pi / 5))
    assert reg.K == float(np.median(reg.K_c))
    # periodic: K ~ 0 too
    assert abs(zero_one_test(np.sin(j * 0.7)).K) < 0.1


def test_zero_one_mean_square_displacement_by_fft_is_the_direct_sum():
    """The FFT sums against the definition, term by term, for one c."""
    from spatial_pendulum.chaos.indicators import _msd

    phi = logistic(400)
    c = 1.1
    pq = np.cumsum(phi * np.exp(1j * np.arange(1, 401) * c))
    direct = [np.mean(np.abs(pq[n:] - pq[:-n]) ** 2) for n in range(1, 41)]
    np.testing.assert_allclose(_msd(pq, 40), direct, rtol=1e-10, atol=0)  # rounding


def test_zero_one_bad_input_is_named():
    with pytest.raises(SolverError, match="at least 100 samples"):
        zero_one_test(np.arange(99.0))
    assert zero_one_test(logistic(100)).n_cut == 10  # at the limit
    with pytest.raises(SolverError, match="constant"):
        zero_one_test(np.ones(200))
    with pytest.raises(SolverError, match="finite"):
        zero_one_test(np.r_[np.arange(199.0), np.nan])
    with pytest.raises(SolverError, match="n_c must be an integer >= 1"):
        zero_one_test(logistic(200), n_c=0)
    with pytest.raises(SolverError, match=r"n_cut must be <= N // 2 = 100"):
        zero_one_test(logistic(200), n_cut=101)
    assert zero_one_test(logistic(200), n_cut=100, n_c=3).n_cut == 100
    # bounded before it starts: 1e15 frequencies x an FFT of 512 points x 10 levels
    with pytest.raises(SolverError, match=r"zero_one_test: 1000000000000000 frequencies.*"
                                          r"change n_c or the signal's length"):
        zero_one_test(logistic(200), n_c=10 ** 15)


def test_zero_one_n_cut_at_and_one_past_its_limit():
    """n_cut >= 10 lags: at 10 the test runs on lags 1 .. 10 (its K_c are the
    correlations of those lags with their mean square displacements, recomputed here
    from the definition by _msd for two of the c); at 9 it is refused in one line."""
    from spatial_pendulum.chaos.indicators import _msd

    phi = logistic(200)
    z = zero_one_test(phi, n_cut=10, n_c=5)
    assert z.n_cut == 10 and z.n_samples == 200
    lags = np.arange(1.0, 11.0)
    mean2 = float(np.mean(phi)) ** 2
    for i in (0, 4):
        c = z.c[i]
        pq = np.cumsum(phi * np.exp(1j * np.arange(1, 201) * c))
        d = _msd(pq, 10) - mean2 * (1 - np.cos(lags * c)) / (1 - math.cos(c))
        assert z.K_c[i] == pytest.approx(np.corrcoef(lags, d)[0, 1], rel=1e-12, abs=0)
    with pytest.raises(SolverError, match=r"^n_cut must be an integer >= 10, got 9$"):
        zero_one_test(phi, n_cut=9)


def test_zero_one_samples_at_and_one_past_the_least_length():
    """zero_one_samples: N = round(t_total / dt), 100 at the limit; 99 refused in one
    line with the caller's names, before any integration."""
    from spatial_pendulum.chaos import zero_one_samples

    assert zero_one_samples(10.0, 0.1) == 100
    assert zero_one_samples(100.0, 1.0) == 100
    with pytest.raises(SolverError, match=r"^t_total / dt must give at least 100 samples "
                                          r"for the 0-1 test, got 99 \(t_total = 99.0, "):
        zero_one_samples(99.0, 1.0)
    with pytest.raises(SolverError, match=r"^--dt-orth must be a finite number > 0"):
        zero_one_samples(99.0, 0.0, names=("--t-total", "--dt-orth"))


def test_zero_one_of_an_orbit_samples_it_and_checks_its_input():
    """The orbit's component sampled every dt on the dense output: the same samples
    as scipy's solve_ivp at 1e-12 over 100 s of Henon-Heiles give the same K to 1e-6
    (the samples agree to 1e-8, the correlations are smooth in them)."""
    from spatial_pendulum.chaos import zero_one_of_orbit

    z = zero_one_of_orbit(HH, HH_CHAOTIC, t_total=100.0, dt=1.0, component=0,
                          solver=I.DOP853(rtol=1e-12, atol=1e-12))
    sol = solve_ivp(lambda t, y: [y[2], y[3], -y[0] - 2 * y[0] * y[1],
                                  -y[1] - y[0] ** 2 + y[1] ** 2],
                    (0, 100), HH_CHAOTIC, method="DOP853", rtol=1e-12, atol=1e-12,
                    t_eval=np.arange(1, 101.0))
    assert z.n_samples == 100
    assert z.K == pytest.approx(zero_one_test(sol.y[0]).K, rel=0, abs=1e-6)
    with pytest.raises(SolverError, match=r"at least 100 samples.*got 99"):
        zero_one_of_orbit(HH, HH_CHAOTIC, t_total=99.0, dt=1.0)
    with pytest.raises(SolverError, match=r"component must be an integer in \[0, n - 1 = 3\]"):
        zero_one_of_orbit(HH, HH_CHAOTIC, t_total=100.0, component=4)
