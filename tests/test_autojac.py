"""The automatic Jacobian of a system without ``jac`` (``integrate/autojac.py``).

* Against exact Jacobians, to a tolerance derived from the step h_j = eps^(1/3)
  max(|y_j|, 1) (the module's docstring): truncation h_j^2 / 6 |f'''| and rounding
  (|dfl(f(y + h e_j))| + |dfl(f(y - h e_j))|) / (y_j^+ - y_j^-) plus one ulp each for
  the subtraction and the division. A linear system and the Lorenz system (quadratic)
  have no truncation error, and their rounding is bounded rigorously from their
  operations; the pendulum's generated equations are bounded with their third
  derivative estimated from the generated ``jac``.
* The order test: the midpoint rule and Gauss4/6/8 on the Kepler problem (a
  nonlinear field, exact solution by Kepler's equation) without ``jac`` keep their
  orders 2, 4, 6, 8 (slopes of log error against log dt), and agree with the runs on
  the exact Jacobian to within the Newton tolerance carried over the run.
* The tangent dynamics: the Lyapunov spectrum of a linear system (the eigenvalues)
  with the midpoint rule and Gauss4, to the error of each method's stability function
  and the finite-time term, both computed; the pendulum's spectrum with Gauss4 against
  DOP853's within their blocking errors.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np
import pytest

from spatial_pendulum import integrate as I
from spatial_pendulum.chaos.lyapunov import initial_vectors, lyapunov_spectrum
from spatial_pendulum.chaos.tangent import tangent_system
from spatial_pendulum.integrate.autojac import STEP, evaluations, jacobian
from spatial_pendulum.model.compiled import Model, mass_matrix
from spatial_pendulum.model.params import PendulumParams
from test_integrate import linear, linear_jac, lorenz, lorenz_jac

EPS = float(np.finfo(np.float64).eps)
U = EPS / 2  # the unit roundoff


def test_the_step_is_the_cube_root_of_eps():
    assert STEP == pytest.approx(6.055454e-6, rel=1e-6)
    assert evaluations(7) == 14


# ------------------------------------------------------------------ jac_function
# the linear field y' = A y (A row by row in p) and its Jacobian: test_integrate's


@nb.njit(I.RHS_SIGNATURE)
def shear_input(t, y, p, out):
    """Adds y_1 to dy_0/dt (an input: the field's Jacobian gains a 1 at (0, 1))."""
    out[0] += y[1]


def test_jac_function_is_the_jac_or_the_automatic_one_compiled_once():
    lor = I.System(lorenz, 3, (10.0, 28.0, 8.0 / 3.0), jac=lorenz_jac)
    assert lor.jac_function() is lor.jac
    bare = I.System(lorenz, 3, (10.0, 28.0, 8.0 / 3.0))
    fn = bare.jac_function()
    assert fn is not None and fn is bare.jac_function()
    assert bare.with_p((1.0, 2.0, 3.0)).jac_function() is fn  # one per field
    assert jacobian(lorenz) is fn
    forced = I.System(lorenz, 3, (10.0, 28.0, 8.0 / 3.0), inputs=shear_input)
    assert forced.jac_function() is not fn  # the field with its inputs
    J = np.empty((3, 3))
    Jl = np.empty((3, 3))
    y = np.array([1.0, 2.0, 3.0])
    forced.jac_function()(0.0, y, forced.p.copy(), J)
    lorenz_jac(0.0, y, forced.p.copy(), Jl)
    Jl[0, 1] += 1.0
    np.testing.assert_allclose(J, Jl, rtol=0, atol=1e-8)


# ---------------------------------------------- against exact Jacobians, derived
def _autojac(system, y):
    J = np.empty((system.n, system.n))
    system.jac_function()(0.0, np.asarray(y, dtype=np.float64), system.p.copy(), J)
    return J


def _steps(y):
    """The steps as stored: d_j = fl(y_j + h_j) - fl(y_j - h_j) (about 2 h_j)."""
    y = np.asarray(y, dtype=np.float64)
    h = STEP * np.maximum(np.abs(y), 1.0)
    return (y + h) - (y - h), h


def test_linear_system_to_its_rounding():
    """f = A y has no truncation error (f''' = 0). Each component is a loop sum of n
    products, off by at most gamma_n sum_m |A_im| |x_m| (gamma_n = n u / (1 - n u),
    Higham Sec. 3.1) at either perturbed state x, and the difference of the two stored
    perturbed values is exact (A_ij (x_j^+ - x_j^-) is the exact difference of the
    exact sums), so |dJ_ij| <= 2 gamma_n S_ij / d_j + 2 u |A_ij|, S_ij the largest sum
    of magnitudes at the two states."""
    rng = np.random.default_rng(3)
    n = 5
    A = rng.standard_normal((n, n)) * np.logspace(-2, 2, n)[:, None]
    system = I.System(linear, n, A.ravel())
    gamma = n * U / (1 - n * U)
    for y in (np.zeros(n), rng.uniform(-3, 3, n), rng.uniform(-1e3, 1e3, n)):
        J = _autojac(system, y)
        d, h = _steps(y)
        S = (np.abs(A) @ (np.abs(y) + h.max()))[:, None] + np.abs(A) * h[None, :]
        bound = 2 * gamma * S / d[None, :] + 2 * U * np.abs(A)
        err = np.abs(J - A)
        assert np.all(err <= bound), (err / bound).max()
        assert err.max() <= 1e-9 * np.abs(A).max()


def test_lorenz_to_its_rounding():
    """Quadratic, without y_j^2 terms: the central difference is exact in exact
    arithmetic. Each component takes at most 3 rounded operations on terms of total
    magnitude F_i (sigma (|y0| + |y1|), |y0| (rho + |y2|) + |y1|, |y0 y1| + beta
    |y2|), so it is off by at most 3 u F_i (to first order), and |dJ_ij| <= 2 * 3 u F_i
    / d_j + 2 u |J_ij|."""
    p = np.array([10.0, 28.0, 8.0 / 3.0])
    system = I.System(lorenz, 3, p)
    rng = np.random.default_rng(4)
    for y in rng.uniform(-30, 30, (20, 3)):
        J = _autojac(system, y)
        exact = np.empty((3, 3))
        lorenz_jac(0.0, y, p, exact)
        d, h = _steps(y)
        a = np.abs(y) + h
        F = np.array([p[0] * (a[0] + a[1]), a[0] * (p[1] + a[2]) + a[1],
                      a[0] * a[1] + p[2] * a[2]])
        bound = 2 * 3 * U * (1 + 4 * U) * F[:, None] / d[None, :] + 2 * U * np.abs(exact)
        err = np.abs(J - exact)
        assert np.all(err <= bound), (err / bound).max()


PENDULUMS = {
    "plane": PendulumParams.uniform_rods(mass1=1, length1=1, mass2=1, length2=1,
                                         tilt=math.pi / 2, axis_angle=0.0),
    "tilted": PendulumParams.uniform_rods(mass1=0.4, length1=0.3, mass2=0.2,
                                          length2=0.45, tilt=0.5, axis_angle=0.3),
}


@pytest.mark.parametrize("name", sorted(PENDULUMS))
def test_pendulum_against_its_generated_jac(name):
    """The generated equations: truncation h_j^2 / 6 M_ij, M_ij the largest |d^3 f_i /
    dy_j^3| = |d^2 J_ij / dy_j^2| over [y_j - h_j, y_j + h_j], estimated by second
    differences (step 1e-2) of the generated ``jac`` at 5 points and doubled (the
    estimate's own error is O(1e-4) relative); rounding: the generated expressions
    are assumed to evaluate to 16 ulp of F_i = max(|f_i|, max_m |J_im| s_m), the size
    of their terms. Measured: the error is the truncation term (ratio 0.1 to 0.5 of
    the bound); about 1e-10 relative to |J|."""
    model = Model(PENDULUMS[name]).system()
    bare = I.System(model.rhs, 4, model.p)
    p = model.p.copy()

    def exact(y):
        J = np.empty((4, 4))
        model.jac(0.0, np.asarray(y, dtype=np.float64), p, J)
        return J

    rng = np.random.default_rng(5)
    for y in rng.uniform(-3, 3, (6, 4)):
        J = _autojac(bare, y)
        Je = exact(y)
        d, h = _steps(y)
        M = np.zeros((4, 4))
        delta = 1e-2
        for j in range(4):
            for off in np.linspace(-1, 1, 5) * h[j]:
                e = np.eye(4)[j]
                second = (exact(y + (off + delta) * e) - 2 * exact(y + off * e)
                          + exact(y + (off - delta) * e)) / delta**2
                M[:, j] = np.maximum(M[:, j], np.abs(second[:, j]))
        F = np.maximum(np.abs(model(0.0, y)),
                       (np.abs(Je) * np.maximum(np.abs(y), 1.0)).max(axis=1))
        bound = 2 * h[None, :] ** 2 / 6 * M + 2 * 16 * EPS * F[:, None] / d[None, :]
        err = np.abs(J - Je)
        assert np.all(err <= bound), (err / bound).max()
        assert err.max() <= 2e-9 * np.abs(Je).max()


# --------------------------------------------------------------- the order test
E = 0.3  # the eccentricity of the orbit
PERIOD = 2 * math.pi


@nb.njit(I.RHS_SIGNATURE, error_model="numpy")
def kepler(t, y, p, out):
    r2 = y[0] * y[0] + y[1] * y[1]
    r3 = r2 * np.sqrt(r2)
    out[0] = y[2]
    out[1] = y[3]
    out[2] = -y[0] / r3
    out[3] = -y[1] / r3


@nb.njit(I.JAC_SIGNATURE, error_model="numpy")
def kepler_jac(t, y, p, J):
    x = y[0]
    z = y[1]
    r2 = x * x + z * z
    r5 = r2 * r2 * np.sqrt(r2)
    for i in range(4):
        for j in range(4):
            J[i, j] = 0.0
    J[0, 2] = 1.0
    J[1, 3] = 1.0
    J[2, 0] = (3 * x * x - r2) / r5
    J[2, 1] = 3 * x * z / r5
    J[3, 0] = 3 * x * z / r5
    J[3, 1] = (3 * z * z - r2) / r5


def kepler_exact(t):
    """The orbit of eccentricity E, semi-major axis 1, from pericentre at t = 0:
    Kepler's equation E_a - e sin E_a = t solved by Newton's method to rounding."""
    ea = t
    for _ in range(50):
        ea -= (ea - E * math.sin(ea) - t) / (1 - E * math.cos(ea))
    w = math.sqrt(1 - E * E)
    d = 1 - E * math.cos(ea)
    return np.array([math.cos(ea) - E, w * math.sin(ea), -math.sin(ea) / d,
                     w * math.cos(ea) / d])


KEPLER = I.System(kepler, 4, name="Kepler")  # no jac
KEPLER_EXACT = I.System(kepler, 4, jac=kepler_jac, name="Kepler")


def with_automatic(system):
    """``system`` with its automatic Jacobian given as ``jac``: what the Integrator
    runs on a system without one (``System.jac_function``)."""
    return I.System(system.rhs, system.n, system.p, jac=system.jac_function(),
                    name=system.name)


#: (method, steps per period): errors from about 1e-2 (1e-6 for gauss8) down to
#: 1e-11, above the rounding floor (N eps ~ 1e-13) and in the asymptotic range.
ORDER_RUNS = [
    (I.ImplicitMidpoint, 2, (200, 400, 800, 1600, 3200)),
    (I.Gauss4, 4, (50, 100, 200, 400)),
    (I.Gauss6, 6, (25, 50, 100, 200)),
    (I.Gauss8, 8, (30, 40, 60, 80)),
]


def _monodromy_bound():
    """max over t in [0, T] of ||Phi(T, t)||_inf, Phi the flow's derivative: how much
    an error made at t is amplified by T (from the tangent run, DOP853 at 1e-12)."""
    ts = tangent_system(KEPLER_EXACT)
    times = np.linspace(0.0, PERIOD, 65)
    sol = I.solve(ts, I.DOP853(rtol=1e-12, atol=1e-12),
                  np.concatenate([kepler_exact(0.0), np.eye(4).ravel()]), PERIOD,
                  saveat=times)
    phis = [row[4:].reshape(4, 4) for row in np.asarray(sol.y)]
    return max(np.abs(phis[-1] @ np.linalg.inv(phi)).sum(axis=1).max() for phi in phis)


@pytest.fixture(scope="module")
def monodromy():
    return _monodromy_bound()


@pytest.mark.parametrize(("method", "order", "steps"), ORDER_RUNS,
                         ids=[m.__name__ for m, _, _ in ORDER_RUNS])
def test_implicit_methods_keep_their_order_on_the_automatic_jacobian(method, order, steps,
                                                                      monodromy):
    """One period of the Kepler orbit (e = 0.3) without ``jac``. The least-squares
    slope of log error against log dt is the order to 0.15 (the methods are
    symmetric: the next term of the error is O(dt^(p+2)), which the coarsest runs
    still feel; measured 2.000, 3.997, 6.006, 7.90), and every run agrees with the
    run on the exact Jacobian within N steps of the Newton tolerance: each step's end
    is left within min(h |J|, 1) (atol + rtol (|x| + |Z|)) (gauss.py, midpoint.py;
    100 times that where the iteration stalls at the rounding floor), amplified by at
    most the monodromy bound max_t ||Phi(T, t)|| (measured 0 to 2e-16 apart: the
    simplified Newton iteration takes the same iterates to rounding)."""
    y0 = kepler_exact(0.0)
    exact_end = kepler_exact(PERIOD)
    auto = with_automatic(KEPLER)
    errors = []
    for n in steps:
        solver = method(dt=PERIOD / n)
        a = I.solve(auto, solver, y0, PERIOD)
        b = I.solve(KEPLER_EXACT, solver, y0, PERIOD)
        assert a.success and b.success
        errors.append(float(np.abs(a.y_final - exact_end).max()))
        jnorm = 2.0 / 0.7**3 + 1.0  # |J|_inf on the orbit: r >= 1 - e = 0.7
        xmax = np.abs(y0).max()  # |x| on the orbit: the speed at pericentre, 1.36
        step_bound = 100 * min(PERIOD / n * jnorm, 1.0) * (
            solver.newton_atol + solver.newton_rtol * 2 * xmax)
        assert np.abs(a.y_final - b.y_final).max() <= n * step_bound * monodromy
    slope = np.polyfit(np.log(PERIOD / np.array(steps)), np.log(errors), 1)[0]
    assert abs(slope - order) < 0.15, (slope, errors)




# ------------------------------------------------------------ the tangent dynamics
LAMBDAS = np.array([0.5, 0.1, -0.3, -1.0])


def _symmetric(lambdas, seed=1):
    q, _ = np.linalg.qr(np.random.default_rng(seed).standard_normal((lambdas.size,) * 2))
    return q, q @ np.diag(lambdas) @ q.T


def _stability(name, z):
    """The stability function R(z) of the method: y_{n+1} = R(h A) y_n on y' = A y."""
    if name == "midpoint":
        return (1 + z / 2) / (1 - z / 2)
    return (1 + z / 2 + z * z / 12) / (1 - z / 2 + z * z / 12)  # gauss4: Pade (2, 2)


@pytest.mark.parametrize(("solver", "t_total"),
                         [(I.ImplicitMidpoint(dt=0.01), 100.0), (I.Gauss4(dt=0.05), 200.0)],
                         ids=["midpoint", "gauss4"])
def test_linear_spectrum_with_implicit_methods(solver, t_total):
    """y' = A y, A symmetric with eigenvalues LAMBDAS, without ``jac``: the tangent
    field is A Q (the automatic Jacobian of a linear field from y = 0 is A to an
    ulp), the tangent system's Newton matrix its own automatic Jacobian. Both methods
    map Q to R(h A) Q, whose eigenvalues are R(h lambda_i) on A's eigenvectors U, so
    Benettin's i-th exponent over T is exactly

        ln R(h lambda_i) / h + (1/T) ln(|det (U_1..i^T Q0_1..i)| / |det (U_1..i-1^T Q0_1..i-1)|)

    up to exp(-(gap) T) (gaps >= 0.4: e^-40): the method's error, ln R(h lambda) / h
    - lambda = lambda^3 h^2 / 12 (midpoint) or -lambda^5 h^4 / 720 (gauss4), plus the
    finite-time term of the initial vectors Q0. The Newton tolerance leaves at most
    h |A| 2e-14 per step in each vector, 2e-14 |A| per unit time in each exponent, and
    the sums of the logarithms round to m eps: 1e-11 bounds both (measured 1e-14)."""
    n = LAMBDAS.size
    u, a = _symmetric(LAMBDAS)
    spec = lyapunov_spectrum(I.System(linear, n, a.ravel(), name="linear"), np.zeros(n),
                             t_total=t_total, dt_orth=1.0, solver=solver)
    q0 = initial_vectors(n, n)
    minors = [1.0] + [abs(np.linalg.det(u[:, :i].T @ q0[:, :i])) for i in range(1, n + 1)]
    finite = np.log(np.array(minors[1:]) / np.array(minors[:-1])) / t_total
    method = np.log(np.abs(_stability(solver.name, solver.dt * LAMBDAS))) / solver.dt
    expected = method + finite
    np.testing.assert_allclose(spec.exponents, expected, rtol=0, atol=1e-11)
    # and so the eigenvalues, to the method's error and the finite-time term
    tol = np.abs(method - LAMBDAS) + np.abs(finite) + 1e-11
    assert np.all(np.abs(spec.exponents - LAMBDAS) <= tol)
    assert "njev" in spec.settings["stats"]


PLANE = Model(PENDULUMS["plane"]).system()
PLANE_Y0 = [math.pi / 2, 0.0, 0.0, 0.0]  # both rods horizontal at rest: chaotic


def test_pendulum_spectrum_with_gauss4_agrees_with_dop853():
    """The chaotic plane double pendulum over 200 s (exponent about 1.2 1/s: the two
    runs' trajectories separate within 30 s, so their estimates are nearly
    independent): each exponent of Gauss4 (dt 5e-3, with the model's jac in the
    tangent field and the tangent system's automatic Jacobian in the Newton matrix)
    within 4 combined blocking errors of DOP853's. Each error is the last level of
    the blocking analysis of the 200 one-second QR intervals that leaves >= 8 blocks:
    12 blocks of 16 s, a standard error with 11 degrees of freedom; the difference
    over the combined error is then about Student's t with 11 (one error dominating)
    to 22 (equal errors; Welch) degrees of freedom, beyond 4 with probability 0.2 %
    at most (0.06 % at 22). The error is honest at this length (the spread of repeated
    200 s runs over its root mean square: 1.12, tests/test_chaos_lyapunov.py), so 4
    errors are still 3.5 true standard deviations. The sum of the exponents
    is the mean divergence of the field in (q, q_dot), where the phase volume is that
    in (q, p) (conserved, Liouville) divided by det M(phi): over T it is -ln(det
    M(phi_T) / det M(phi_0)) / T, at most ln(max det M / min det M) / T = 0.83 / T."""
    t_total = 200.0
    ref = lyapunov_spectrum(PLANE, PLANE_Y0, t_total=t_total)
    g4 = lyapunov_spectrum(PLANE, PLANE_Y0, t_total=t_total, solver=I.Gauss4(dt=5e-3))
    combined = np.hypot(ref.error, g4.error)
    assert np.all(np.abs(g4.exponents - ref.exponents) <= 4 * combined), (
        g4.exponents, ref.exponents, combined)
    assert g4.exponents[0] > 0.5  # chaotic, as DOP853 finds it
    dets = [a * c - b * b for a, b, c in (mass_matrix(phi, PLANE.p)
                                          for phi in np.linspace(-math.pi, math.pi, 2001))]
    assert abs(g4.sum) <= math.log(max(dets) / min(dets)) / t_total + 1e-9


def test_tangent_dynamics_of_a_system_with_inputs_and_no_jac():
    """Without ``jac`` the automatic Jacobian is that of the whole field, inputs
    included: y' = A y + (y_1, 0, ...) has the exponents of A + e_0 e_1^T."""
    n = 3
    lambdas = np.array([0.4, -0.2, -0.9])
    _, a = _symmetric(lambdas, seed=2)
    forced = I.System(linear, n, a.ravel(), inputs=shear_input)
    ts = tangent_system(forced)
    x = np.concatenate([np.zeros(n), np.eye(n).ravel()])
    b = a.copy()
    b[0, 1] += 1.0
    np.testing.assert_allclose(ts(0.0, x)[n:].reshape(n, n), b, rtol=0, atol=1e-9)
    spec = lyapunov_spectrum(forced, np.zeros(n), t_total=300.0)
    ev = np.sort(np.linalg.eigvals(b).real)[::-1]
    assert np.all(np.abs(spec.exponents - ev) < 0.05)  # finite-time term, O(1 / T)
    with_jac = I.System(linear, n, a.ravel(), jac=linear_jac, inputs=shear_input)
    with pytest.raises(I.SolverError, match="inputs"):
        tangent_system(with_jac)


# -------------------------------------------------- the Integrator on a system without jac
def test_integrator_runs_implicit_methods_without_jac():
    """``solve`` and ``Integrator`` take the automatic Jacobian for a system without
    ``jac`` (``System.jac_function``): the same bits as the system given it."""
    y0 = kepler_exact(0.0)
    for solver in (I.ImplicitMidpoint(dt=0.01), I.Gauss6(dt=0.1)):
        a = I.solve(KEPLER, solver, y0, 1.0)
        b = I.solve(with_automatic(KEPLER), solver, y0, 1.0)
        assert a.success
        np.testing.assert_array_equal(a.y_final, b.y_final)
        # the same counts, but nfev: the automatic Jacobian's 2 n evaluations each are
        # counted where it is the system's own (a given jac is the user's function)
        sa, sb = dict(a.stats), dict(b.stats)
        assert sa.pop("nfev") == sb.pop("nfev") + 2 * KEPLER.n * sa["njev"]
        assert sa == sb


@pytest.mark.parametrize("solver", [I.ImplicitMidpoint(dt=0.05), I.Gauss4(dt=0.1)],
                         ids=["midpoint", "gauss4"])
def test_nfev_counts_the_automatic_jacobians_evaluations(solver):
    """nfev is every evaluation of the field: the kernel's count (info[2]) plus the
    2 n made inside each automatic Jacobian, which the kernel calls by address and
    counts as one njev; with the system's own jac, the kernel's count alone."""
    for system, hidden in ((KEPLER, 2 * 4), (KEPLER_EXACT, 0)):
        run = I.Integrator(system, solver, kepler_exact(0.0), 1.0)
        run.advance()
        stats = run.stats
        assert stats["njev"] >= 1
        assert stats["nfev"] == int(run.info[2]) + hidden * stats["njev"]
