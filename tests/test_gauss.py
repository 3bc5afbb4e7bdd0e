"""Gauss-Legendre collocation (integrate/gauss.py, methods gauss4, gauss6, gauss8).

References: the tableaux against the closed forms of Hairer, Norsett & Wanner,
"Solving ODEs I", Table II.7.3 (s = 2) and II.7.4 (s = 3), and against nodes and
weights computed independently (sympy's Legendre polynomial, its roots in 40 digits;
numpy's Gauss-Legendre rule) for s = 4; the steps against exact solutions (the
harmonic oscillator, the diagonal Pade approximant of a linear system, the exact
reduction of the pendulum in analysis/exact.py).
"""

import math
from fractions import Fraction

import numba as nb
import numpy as np
import pytest
from numpy.testing import assert_allclose

import spatial_pendulum.integrate as I
from spatial_pendulum.analysis import exact
from spatial_pendulum.errors import ConfigError
from spatial_pendulum.integrate import _gauss_tableau as T
from spatial_pendulum.integrate.signatures import JAC_SIGNATURE, RHS_SIGNATURE
from spatial_pendulum.io.config import from_dict
from spatial_pendulum.model import canonical
from spatial_pendulum.model.compiled import Model
from spatial_pendulum.model.forces import Forces, Friction
from spatial_pendulum.model.params import PendulumParams
from spatial_pendulum.simulation.simulate import simulate

GAUSS = {2: I.Gauss4, 3: I.Gauss6, 4: I.Gauss8}
#: Two ulp of 1: the rounding of a tableau entry of size <= 1 computed in 60 digits
#: and rounded once (0.5 ulp), with margin for the closed forms' own float rounding.
TAB_TOL = 4.5e-16
#: A libration with p_theta != 0 of two uniform rods (as tests/test_accuracy.py).
PEND_Y0 = (0.2, 0.5, 2.0, 0.3)


def _rods():
    return PendulumParams.uniform_rods(mass1=1.0, length1=1.0, mass2=1.0, length2=1.0)


# ------------------------------------------------------------------ tableaux

def test_tableaux_are_the_closed_forms_for_two_and_three_stages():
    r3 = math.sqrt(3.0)
    assert_allclose(T.C[2], [0.5 - r3 / 6, 0.5 + r3 / 6], rtol=0, atol=TAB_TOL)
    assert_allclose(T.B[2], [0.5, 0.5], rtol=0, atol=TAB_TOL)
    assert_allclose(T.A[2], [[0.25, 0.25 - r3 / 6], [0.25 + r3 / 6, 0.25]], rtol=0, atol=TAB_TOL)
    r15 = math.sqrt(15.0)
    assert_allclose(T.C[3], [0.5 - r15 / 10, 0.5, 0.5 + r15 / 10], rtol=0, atol=TAB_TOL)
    assert_allclose(T.B[3], [5 / 18, 4 / 9, 5 / 18], rtol=0, atol=TAB_TOL)
    assert_allclose(T.A[3], [[5 / 36, 2 / 9 - r15 / 15, 5 / 36 - r15 / 30],
                             [5 / 36 + r15 / 24, 2 / 9, 5 / 36 - r15 / 24],
                             [5 / 36 + r15 / 30, 2 / 9 + r15 / 15, 5 / 36]], rtol=0, atol=TAB_TOL)
    assert T.A[1].tolist() == [[0.5]] and T.B[1].tolist() == [1.0]  # the midpoint rule


def test_four_stage_tableau_against_independent_nodes_and_weights():
    """Nodes: roots of P_4(2x - 1) by sympy in 40 digits; weights 1/((1 - y^2)
    P_4'(y)^2) (y = 2x - 1, the Gauss weights on [0, 1]); a_ij by mpmath's
    quadrature of the Lagrange basis; numpy's leggauss as a third source."""
    sp = pytest.importorskip("sympy")  # the package's own dependency (symbolic layer)
    import mpmath

    y = sp.Symbol("y")
    P4 = sp.legendre(4, y)
    roots = sorted(sp.Poly(P4, y).nroots(n=40))
    c = [(r + 1) / 2 for r in roots]
    w = [1 / ((1 - r**2) * sp.diff(P4, y).subs(y, r) ** 2) for r in roots]
    assert_allclose(T.C[4], [float(v) for v in c], rtol=0, atol=TAB_TOL)
    assert_allclose(T.B[4], [float(v) for v in w], rtol=0, atol=TAB_TOL)
    x, wn = np.polynomial.legendre.leggauss(4)
    assert_allclose(T.C[4], (x + 1) / 2, rtol=0, atol=1e-15)  # numpy's rule: ~1 ulp
    assert_allclose(T.B[4], wn / 2, rtol=0, atol=1e-15)
    with mpmath.workdps(30):  # local: the global precision is other tests' too
        cm = [mpmath.mpf(str(v)) for v in c]

        def basis(j):
            return lambda u: mpmath.fprod((u - cm[m]) / (cm[j] - cm[m]) for m in range(4) if m != j)

        A = [[float(mpmath.quad(basis(j), [0, cm[i]])) for j in range(4)] for i in range(4)]
        assert_allclose(T.A[4], A, rtol=0, atol=TAB_TOL)


@pytest.mark.parametrize("s", T.STAGES)
def test_order_conditions_and_symplecticity(s):
    """B(2s), C(s), D(s) (Hairer, Norsett & Wanner II.7, (7.4)) and
    b_i a_ij + b_j a_ji = b_i b_j, to rounding: sums of s <= 4 products of entries
    <= 1 with 0.5-ulp errors, 1e-15 covers them (x4 margin on the worst measured)."""
    A, b, c = T.A[s], T.B[s], T.C[s]
    for k in range(1, 2 * s + 1):  # B(2s): the quadrature is of order 2s
        assert abs(b @ c ** (k - 1) - 1 / k) <= 1e-15
    for k in range(1, s + 1):  # C(s): stage order s
        assert_allclose(A @ c ** (k - 1), c**k / k, rtol=0, atol=1e-15)
        # D(s)
        assert_allclose((b * c ** (k - 1)) @ A, b * (1 - c**k) / k, rtol=0, atol=1e-15)
    M = b[:, None] * A + (b[:, None] * A).T - np.outer(b, b)
    assert_allclose(M, 0.0, rtol=0, atol=1e-15)


@pytest.mark.parametrize("s", T.STAGES)
def test_predictor_extrapolates_polynomials_of_degree_s_exactly(s):
    """The starting guess u(1 + c_i) - u(1) is exact for u(x) = x^k, k <= s (the
    collocation polynomial has degree s; entries up to ~400 for s = 4, so rounding
    ~400 * 16 * eps ~ 1.5e-12: bound 1e-11)."""
    c = T.C[s]
    for k in range(1, s + 1):
        assert_allclose(T.PREDICT[s] @ c**k, (1 + c) ** k - 1, rtol=0, atol=1e-11)


@pytest.mark.parametrize("s", T.STAGES)
def test_update_weights_end_the_collocation_polynomial(s):
    """D = A^-T b: sum_j d_j Z_j = u(1) - u(0) for the polynomial u of degree s with
    u(0) = 0 and u(c_j) = Z_j, so d_j = L_j(1), the Lagrange basis of the nodes
    {0, c_1 .. c_s} at 1 (nodes here from numpy's Gauss-Legendre rule, not the
    tableau's: products of s <= 4 ratios of float nodes, ~10 eps: bound 1e-14);
    the closed forms for s = 1, 2, 3; d^T A = b^T to the tableau's rounding."""
    x, _ = np.polynomial.legendre.leggauss(s)
    c = (x + 1) / 2
    nodes = np.concatenate(([0.0], c))
    want = [np.prod([(1 - nodes[m]) / (c[j] - nodes[m]) for m in range(s + 1) if m != j + 1])
            for j in range(s)]
    assert_allclose(T.D[s], want, rtol=0, atol=1e-14)
    closed = {1: [2.0], 2: [-math.sqrt(3.0), math.sqrt(3.0)], 3: [5 / 3, -4 / 3, 5 / 3]}
    if s in closed:
        assert_allclose(T.D[s], closed[s], rtol=0, atol=TAB_TOL * 4)
    assert_allclose(T.D[s] @ T.A[s], T.B[s], rtol=0, atol=1e-15)


# ------------------------------------------------------------------ test systems

@nb.njit(RHS_SIGNATURE)
def oscillator(t, x, p, out):
    out[0] = x[1]
    out[1] = -x[0]


@nb.njit(JAC_SIGNATURE)
def oscillator_jac(t, x, p, out):
    out[0, 0] = 0.0
    out[0, 1] = 1.0
    out[1, 0] = -1.0
    out[1, 1] = 0.0


@nb.njit(RHS_SIGNATURE)
def linear(t, x, p, out):
    n = x.size
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += p[i * n + j] * x[j]
        out[i] = acc


@nb.njit(JAC_SIGNATURE)
def linear_jac(t, x, p, out):
    n = x.size
    for i in range(n):
        for j in range(n):
            out[i, j] = p[i * n + j]


@nb.njit(RHS_SIGNATURE)
def pendulum(t, x, p, out):  # H = p^2/2 - cos q
    out[0] = x[1]
    out[1] = -math.sin(x[0])


@nb.njit(JAC_SIGNATURE)
def pendulum_jac(t, x, p, out):
    out[0, 0] = 0.0
    out[0, 1] = 1.0
    out[1, 0] = -math.cos(x[0])
    out[1, 1] = 0.0


@nb.njit(RHS_SIGNATURE)
def rigid_body(t, m, p, out):
    """Euler's equations of a free rigid body, m' = m x (I^-1 m), inertias p[0:3]."""
    w0, w1, w2 = m[0] / p[0], m[1] / p[1], m[2] / p[2]
    out[0] = m[1] * w2 - m[2] * w1
    out[1] = m[2] * w0 - m[0] * w2
    out[2] = m[0] * w1 - m[1] * w0


@nb.njit(JAC_SIGNATURE)
def rigid_body_jac(t, m, p, out):
    a, b, c = 1 / p[0], 1 / p[1], 1 / p[2]
    out[0, 0] = 0.0
    out[0, 1] = m[2] * (c - b)
    out[0, 2] = m[1] * (c - b)
    out[1, 0] = m[2] * (a - c)
    out[1, 1] = 0.0
    out[1, 2] = m[0] * (a - c)
    out[2, 0] = m[1] * (b - a)
    out[2, 1] = m[0] * (b - a)
    out[2, 2] = 0.0


OSC = I.System(oscillator, 2, jac=oscillator_jac, name="oscillator")


def _fitted_order(hs, errs):
    return float(np.polyfit(np.log(hs), np.log(errs), 1)[0])


# ------------------------------------------------------------------ convergence

@pytest.mark.parametrize(("s", "hs"), [(2, (0.2, 0.1, 0.05)), (3, (0.5, 0.25, 0.125)),
                                       (4, (0.4, 0.3, 0.2))])
def test_order_on_the_oscillator(s, hs):
    """Error at t = 10 against (cos t, -sin t): the fitted slope is 2s within 0.1
    (steps in the asymptotic range and errors 1e-13 .. 1e-4, far above rounding)."""
    errs = []
    for h in hs:
        sol = I.solve(OSC, GAUSS[s](dt=h), [1.0, 0.0], 10.0)
        assert sol.success
        errs.append(np.abs(sol.y_final - [math.cos(10.0), -math.sin(10.0)]).max())
    assert min(errs) > 1e-13
    assert abs(_fitted_order(hs, errs) - 2 * s) <= 0.1


def _pade(z, s):
    """The (s, s) Pade approximant of exp at the matrix z: P(z) / P(-z) with
    P(z) = sum_k (2s - k)! s! / ((2s)! k! (s - k)!) z^k (the stability function of
    the s-stage Gauss method, Hairer & Wanner II, Sec. IV.3)."""
    f = math.factorial
    P = sum(float(Fraction(f(2 * s - k) * f(s), f(2 * s) * f(k) * f(s - k)))
            * np.linalg.matrix_power(z, k) for k in range(s + 1))
    Q = sum(float(Fraction(f(2 * s - k) * f(s), f(2 * s) * f(k) * f(s - k)))
            * np.linalg.matrix_power(-z, k) for k in range(s + 1))
    return np.linalg.solve(Q, P)


@pytest.mark.parametrize("s", (2, 3, 4))
def test_linear_system_is_the_pade_map(s):
    """On y' = A y the Gauss step is R_ss(hA) y exactly; the simplified Newton
    iteration converges to it at rounding (300 steps of a mixed rotating and
    decaying 4-state system: ~sqrt(300) * 10 eps relative: bound 1e-12)."""
    A = np.array([[0.0, 1.0, 0.2, 0.0], [-2.0, -0.1, 0.0, 0.3],
                  [0.0, 0.0, -0.5, 3.0], [0.1, 0.0, -3.0, 0.0]])
    y0 = np.array([1.0, -0.5, 0.25, 2.0])
    h, n = 0.05, 300
    want = np.linalg.matrix_power(_pade(h * A, s), n) @ y0
    sol = I.solve(I.System(linear, 4, A.ravel(), jac=linear_jac), GAUSS[s](dt=h), y0, h * n)
    assert sol.success
    assert_allclose(sol.y_final, want, rtol=0, atol=1e-12)


@pytest.mark.parametrize("s", (2, 3, 4))
def test_order_on_the_pendulum_against_the_exact_reference(s):
    """simulate(method='gaussN') in canonical coordinates against the exact state
    at t = 3 s (analysis/exact.py; its own error ~1e-14), dt = 0.05 and 0.025 (the
    period is 1.41 s; larger steps are pre-asymptotic): halving dt divides the
    error by 2^(2s) within 2^0.15 (measured slopes 3.98, 6.00, 7.99)."""
    dts = (0.05, 0.025)
    o = exact.orbit(_rods(), PEND_Y0)
    ref = o.state(3.0)[0]
    errs = []
    for dt in dts:
        run = simulate(_rods(), PEND_Y0, 3.0, method=f"gauss{2 * s}", dt=dt, t_eval=[3.0])
        assert run.success and run.method == f"gauss{2 * s}"
        errs.append(np.abs(run.y[-1] - ref).max())
    assert min(errs) > 5e-13  # far above the reference's error (measured 1.5e-12 .. 2.5e-6)
    assert abs(_fitted_order(dts, errs) - 2 * s) <= 0.15


# ------------------------------------------------------------------ invariants

def test_quadratic_invariants_of_the_rigid_body_to_rounding():
    """Euler's free rigid body has two quadratic invariants, |m|^2 and
    sum m_i^2 / I_i; Gauss methods conserve both exactly (Hairer, Lubich & Wanner
    IV.2), so only rounding is left: 1e4 steps of compensated updates, ~sqrt(n) *
    a few eps relative ~ 1e-14 (bound 2e-13 relative, measured 4e-16 .. 1.9e-14)."""
    inertia = np.array([2.0, 1.0, 2.0 / 3.0])
    m0 = np.array([math.cos(1.1), 0.0, math.sin(1.1)])
    system = I.System(rigid_body, 3, inertia, jac=rigid_body_jac)
    grid = np.linspace(0.0, 100.0, 101)  # step ends of dt = 0.01
    for cls in (I.Gauss4, I.Gauss6, I.Gauss8):
        sol = I.solve(system, cls(dt=0.01), m0, 100.0, saveat=grid)
        assert sol.success
        L2 = (sol.y**2).sum(axis=1)
        E = (sol.y**2 / inertia).sum(axis=1)
        assert_allclose(L2, L2[0], rtol=2e-13, atol=0)
        assert_allclose(E, E[0], rtol=2e-13, atol=0)
        # the dynamics is not trivial: m moved around its orbit
        assert np.abs(sol.y[:, 0] - m0[0]).max() > 0.1


@pytest.mark.slow
def test_energy_error_bounded_over_a_million_steps():
    """The plane pendulum H = p^2/2 - cos q with Gauss4, h = 0.1, 10^6 steps (about
    1.6e4 periods of a libration at amplitude ~1.5 rad): the energy error is
    O(h^4) and bounded (backward error analysis), no drift: the largest error over
    the last tenth of the run is within 10 % of that over the first tenth (measured
    equal to 5 digits), and both stay below 1e-6 (measured 1.28e-7)."""
    h, n = 0.1, 10**6
    x0 = [1.5, 0.0]
    grid = h * np.arange(0, n + 1, 100)  # samples on step ends
    grid[-1] = h * n
    sol = I.solve(I.System(pendulum, 2, jac=pendulum_jac), I.Gauss4(dt=h), x0, h * n,
                  saveat=grid)
    assert sol.success and sol.stats["nsteps"] == n
    H = 0.5 * sol.y[:, 1] ** 2 - np.cos(sol.y[:, 0])
    err = np.abs(H - H[0])
    tenth = err.size // 10
    first, last = err[:tenth].max(), err[-tenth:].max()
    assert last <= 1.1 * first and first <= 1e-6
    assert first > 1e-9  # the O(h^4) oscillation is there, far above rounding


@pytest.mark.slow
def test_pendulum_energy_bounded_over_a_long_run():
    """The spatial pendulum (two rods, p_theta != 0) with gauss6 at dt = 0.05 for
    5e4 s (1e6 steps, some 2e4 periods), samples on step ends: the energy error
    stays bounded (last tenth within 20 % of the first: measured 4.1495e-8 and
    4.1486e-8 J) and small (below 1e-6 J); p_theta is a quadratic invariant in
    (q, p) and conserved to rounding over the run (measured 4.7e-14, bound 1e-12)."""
    t_end = 5e4
    run = simulate(_rods(), PEND_Y0, t_end, method="gauss6", dt=0.05, output_dt=5.0)
    assert run.success and run.nsteps == 10**6
    err = np.abs(run.energy - run.energy[0])
    tenth = err.size // 10
    first, last = err[1:tenth].max(), err[-tenth:].max()
    assert last <= 1.2 * first and first <= 1e-6
    assert np.abs(run.p_theta - run.p_theta[0]).max() <= 1e-12


def test_step_map_is_symplectic_on_the_pendulum(asym_params):
    """D^T J D = J for the Jacobian D of the gauss6 step map in (q, p), by central
    differences (step 1e-5: truncation ~1e-10 * |d^3|, rounding ~1e-11 / 1e-5
    = 1e-11: bound 1e-8)."""
    p = np.array(asym_params.vector)
    sys_c = canonical.canonical_system(Model(asym_params))
    x0 = np.empty(4)
    canonical.to_canonical(0.0, np.array([0.3, 1.0, 0.8, -1.2]), p, x0)

    def step(x):
        return I.solve(sys_c, I.Gauss6(dt=0.05), x, 0.05).y_final

    D = np.empty((4, 4))
    for j in range(4):
        e = np.zeros(4)
        e[j] = 1e-5
        D[:, j] = (step(x0 + e) - step(x0 - e)) / 2e-5
    J2 = np.block([[np.zeros((2, 2)), np.eye(2)], [-np.eye(2), np.zeros((2, 2))]])
    assert_allclose(D.T @ J2 @ D, J2, rtol=0, atol=1e-8)
    assert np.abs(D - np.eye(4)).max() > 1e-2  # a real step, not the identity


# ------------------------------------------------------------------ the driver

def test_chunks_windows_and_restarts_change_no_bit():
    """Advancing in chunks or streaming samples in windows gives the bits of one
    call (the predictor and Newton matrix are carried in place)."""
    grid = np.linspace(0.0, 20.0, 2001)
    one = I.solve(OSC, I.Gauss6(dt=0.1), [1.0, 0.0], 20.0, saveat=grid)
    run = I.Integrator(OSC, I.Gauss6(dt=0.1), [1.0, 0.0], 20.0, saveat=grid, window=77)
    ts, ys = [], []
    while not run.done:
        run.advance(max_steps=13)
        t, y = run.take()
        ts.append(t)
        ys.append(y)
    while run.pending:
        t, y = run.take()
        ts.append(t)
        ys.append(y)
    assert np.array_equal(np.concatenate(ts), one.t)
    assert np.array_equal(np.concatenate(ys), one.y)
    assert one.stats["njev"] >= 1 and one.stats["newton_iterations"] >= one.stats["nsteps"]


def test_events_on_the_oscillator():
    """Zeros of x on the Hermite interpolant: t = pi/2 + k pi within its O(h^4)
    error (h = 0.05: h^4 / 384 ~ 2e-8; bound 1e-7)."""
    @nb.njit
    def position(t, y, p):
        return y[0]

    sol = I.solve(OSC, I.Gauss8(dt=0.05), [1.0, 0.0], 10.0, events=[I.Event(position)])
    t = sol.events[0].t
    assert t.size == 3
    assert_allclose(t, math.pi / 2 + math.pi * np.arange(3), rtol=0, atol=1e-7)


def test_bad_options_are_refused_with_one_line():
    cases = [
        (lambda: I.Gauss6(dt=-1.0), r"dt must be > 0 s, got -1\.0"),
        (lambda: I.Gauss6(dt=0.1, max_iter=0), r"max_iter must be >= 1, got 0"),
        (lambda: I.Gauss4(dt=0.1, newton_rtol=-1e-3), r"newton_rtol must be >= 0, got -0\.001"),
        (lambda: I.Gauss8(dt=0.1, newton_rtol=0, newton_atol=0),
         "newton_rtol and newton_atol must not both be 0"),
        (lambda: I.GaussLegendre.of(5, 0.1), r"stages must be 2, 3 or 4 \(orders 4, 6, 8\), got 5"),
        (lambda: I.GaussLegendre(dt=0.1), "GaussLegendre is the base class"),
        (lambda: I.make_solver("gauss6", dt=0.1, rtol=1e-8), "rtol is not used by method 'gauss6'"),
        (lambda: I.make_solver("gauss8"), "dt is required by method 'gauss8'"),
        (lambda: simulate(_rods(), PEND_Y0, 1.0, method="gauss4", dt=0.01,
                          forces=Forces(Friction(b1=0.1))),
         "method 'gauss4' integrates the pendulum in canonical coordinates"),
    ]
    for make, message in cases:
        with pytest.raises(I.SolverError, match=message) as info:
            make()
        assert "\n" not in str(info.value)
    assert I.GaussLegendre.of(3, 0.1) == I.Gauss6(dt=0.1)
    # without jac, the Gauss methods take the automatic Jacobian (integrate.autojac),
    # which changes only how fast Newton converges: the oscillator's exact solution at
    # 1 s to the method's error, (s!)^2 / ((2s)! (2s+1)!) h^(2s+1) = 1e-12 a step for
    # s = 3, h = 0.1 (10 steps: 1e-11), bound 1e-10
    sol = I.solve(I.System(oscillator, 2), I.Gauss6(dt=0.1), [1.0, 0.0], 1.0)
    assert sol.success and abs(sol.y_final[0] - np.cos(1.0)) < 1e-10
    assert (I.Gauss4.order, I.Gauss6.order, I.Gauss8.order) == (4, 6, 8)
    assert all(cls.symplectic and cls.needs_jac and cls.fixed_step for cls in GAUSS.values())


def test_config_runs_and_refuses_the_gauss_methods():
    base = {"body1": {"mass": 1.0, "length": 1.0}, "body2": {"mass": 1.0, "length": 1.0},
            "initial": dict(zip(("theta", "phi", "theta_dot", "phi_dot"), PEND_Y0,
                                strict=True))}
    cfg = from_dict({**base, "solver": {"method": "gauss8", "dt": 0.05, "t_end": 3.0}})
    assert cfg.solver["method"] == "gauss8"
    with pytest.raises(ConfigError, match=r"\[solver\] rtol is not used by method 'gauss6'"):
        from_dict({**base, "solver": {"method": "gauss6", "dt": 0.05, "rtol": 1e-9}})
    with pytest.raises(ConfigError, match=r"\[solver\] method 'gauss6' integrates the pendulum"):
        from_dict({**base, "solver": {"method": "gauss6", "dt": 0.05},
                   "joints": {"b1": 0.1}})


def test_cli_simulate_with_gauss(tmp_path):
    from spatial_pendulum.cli.main import main

    cfg = tmp_path / "g.toml"
    cfg.write_text('[body1]\nmass = 1.0\nlength = 1.0\n[body2]\nmass = 1.0\nlength = 1.0\n'
                   '[initial]\ntheta = 0.2\nphi = 0.5\ntheta_dot = 2.0\nphi_dot = 0.3\n'
                   '[solver]\nmethod = "gauss6"\ndt = 0.025\nt_end = 3.0\noutput_dt = 0.05\n')
    out = tmp_path / "run.csv"
    assert main(["simulate", str(cfg), "--out", str(out), "--quiet"]) == 0
    data = np.loadtxt(out, delimiter=",", skiprows=1)
    ref = exact.orbit(_rods(), PEND_Y0).state(3.0)[0]
    # gauss6 at dt = 0.025 over 3 s: error 1.7e-9 (the order test's run); the CSV
    # keeps 17 significant digits
    assert_allclose(data[-1, 1:5], ref, rtol=0, atol=1e-8)


# ------------------------------------------------------------------ the iteration

def _collocation_step(f, x0, h, s, dps=40):
    """One step of the s-stage Gauss method with the float64 tableau in the package
    (taken as exact binary numbers) solved in ``dps`` digits by mpmath's Newton
    iteration: the step the kernel's iteration approximates, without its error."""
    import mpmath

    A = [[mpmath.mpf(float(v)) for v in row] for row in T.A[s]]
    b = [mpmath.mpf(float(v)) for v in T.B[s]]
    n = len(x0)
    with mpmath.workdps(dps):
        x = [mpmath.mpf(float(v)) for v in x0]
        hh = mpmath.mpf(h)

        def residual(*z):
            Z = [z[i * n:(i + 1) * n] for i in range(s)]
            F = [f([x[j] + Z[i][j] for j in range(n)]) for i in range(s)]
            return [Z[i][j] - hh * mpmath.fsum(A[i][m] * F[m][j] for m in range(s))
                    for i in range(s) for j in range(n)]

        guess = [mpmath.mpf(0)] * (s * n)
        z = mpmath.findroot(residual, guess, tol=mpmath.mpf(10) ** (-dps + 5))
        Z = [[z[i * n + j] for j in range(n)] for i in range(s)]
        F = [f([x[j] + Z[i][j] for j in range(n)]) for i in range(s)]
        return np.array([float(x[j] + hh * mpmath.fsum(b[i] * F[i][j] for i in range(s)))
                         for j in range(n)])


@pytest.mark.parametrize("s", (2, 3, 4))
def test_every_step_is_the_collocation_solution(s):
    """40 steps of the plane pendulum at h = 0.3 (about 21 a period: large steps, where
    the extrapolated guess is far off and many steps end on the unevaluated last
    correction): each step, from the state the kernel reached, equals the collocation
    step solved in 40 digits to the Newton tolerance, 1e-14 (1 + |x| + |Z|) <= 3e-14
    here (|x| <= 1.5, |Z| <= 0.45). Measured: max 6.2e-15, 1.8e-15, 2.0e-15 and median
    2.2e-16 (s = 2, 3, 4); the former kernel, every step ending on an evaluated
    residual: max 3.6e-15, median 2e-16. Bounds: max 3e-14 and median 3e-15."""
    import mpmath

    def f(y):
        return [y[1], -mpmath.sin(y[0])]

    h, n = 0.3, 40
    grid = h * np.arange(n + 1)  # step ends: the samples are the steps' own values
    sol = I.solve(I.System(pendulum, 2, jac=pendulum_jac), GAUSS[s](dt=h), [1.5, 0.0],
                  h * n, saveat=grid)
    assert sol.success and sol.stats["nsteps"] == n
    errs = [float(np.abs(sol.y[k + 1] - _collocation_step(f, sol.y[k], h, s)).max())
            for k in range(n)]
    assert max(errs) <= 3e-14
    assert float(np.median(errs)) <= 3e-15


#: Evaluations per step (nfev / nsteps, the 5 of each finite-difference Jacobian
#: included) on the paper's case at large steps, 20 s: measured 17.4 (gauss6,
#: dt = 1/20) and 29.1 (gauss8, dt = 1/10); the kernel before the Jacobian history,
#: Broyden's updates and the unevaluated last correction took 22.4 and 35.4.
EVALS_PER_STEP = {("gauss6", 20): 19.5, ("gauss8", 10): 32.0}


@pytest.mark.parametrize(("method", "n"), sorted(EVALS_PER_STEP))
def test_evaluations_per_step_at_large_steps(method, n):
    """The iteration's cost where it matters most, the large steps of an energy error
    near 1e-5 J (benchmarks/symplectic.py): bounds 5 % above the measured counts and
    below the former kernel's (which fail them). The iteration's shortcuts (extrapolated
    Jacobians, Broyden's updates, the unevaluated last correction) leave the collocation
    steps as they are: the energy error equals that of the run iterated to a Newton
    tolerance 100x tighter, to 1e-6 relative (measured 6.4e-6 and 8.7e-5 J; their
    difference 4.5e-8 and 1.9e-8 relative)."""
    from spatial_pendulum.io.cases import paper_config

    cfg = paper_config("full")
    run = simulate(cfg.params, cfg.y0, 20.0, method=method, dt=1.0 / n, output_dt=1.0)
    assert run.success
    assert run.nfev / run.nsteps <= EVALS_PER_STEP[(method, n)]
    err = float(np.abs(run.energy - run.energy[0]).max())
    tight = simulate(cfg.params, cfg.y0, 20.0, method=method, dt=1.0 / n, output_dt=1.0,
                     newton_rtol=1e-16, newton_atol=1e-16)
    want = float(np.abs(tight.energy - tight.energy[0]).max())
    assert_allclose(err, want, rtol=1e-6, atol=0)
