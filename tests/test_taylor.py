"""The Taylor method: generated coefficient recurrences and the adaptive kernel.

References are independent of the generator: sympy's series of functions of t (each
recurrence), the exact solution of the harmonic oscillator, a Picard iteration on
truncated power series in 50-digit mpmath arithmetic (products by definition,
quotients and sin/cos by composition with their series) run through the plain
Python ``_equations`` right-hand sides (the pendulum's three forms), heyoka's own
Taylor coefficients, and the exact reduction of ``analysis.exact`` at t_end."""

import math
import types

import mpmath
import numba as nb
import numpy as np
import pytest
import sympy as sp
from numpy.testing import assert_allclose

from helpers import SEED, optional_import
from spatial_pendulum import integrate as I
from spatial_pendulum.analysis.exact import orbit
from spatial_pendulum.errors import SolverError
from spatial_pendulum.integrate.signatures import EVENT_SIGNATURE, RHS_SIGNATURE
from spatial_pendulum.model import _equations as _eq
from spatial_pendulum.model import _taylor as _tay
from spatial_pendulum.model.compiled import Model, taylor_for
from spatial_pendulum.model.params import PendulumParams
from spatial_pendulum.symbolic import taylor as ST


@pytest.fixture(autouse=True)
def _fifty_digits():
    with mpmath.workdps(50):
        yield


def _coefficients(tc, y, p, order, t=0.0):
    c = np.zeros((tc.rows, order + 1))
    I.system.taylor_function(tc)(float(t), np.array(y, dtype=float),
                                 np.array(p, dtype=float), order, c)
    return c[: len(y)]


# ------------------------------------------------------------- the generator
def test_generated_module_is_up_to_date():
    """model/_taylor.py must be exactly what the generator writes now."""
    assert ST.TARGET.read_text() == ST.generate(), (
        "model/_taylor.py is stale: rerun python -m spatial_pendulum.symbolic.taylor")


def test_generator_check_mode_reports_current_file():
    assert ST.main(["--check"]) == 0


T = sp.Symbol("t")
#: One state per recurrence, x_i' = g_i(t): the coefficients of x_i at t0 are those
#: of g_i shifted, x_{k+1} = g_k / (k + 1). Each g is built from the series of t.
_FUNCTIONS = {
    "product": sp.sin(T) * (T**2 + 1),
    "square": (T + 2) ** 2 * sp.cos(T),
    "quotient": sp.exp(T) / (T**2 + 2),
    "reciprocal power": 3 / (T + 2) ** 3,
    "real power": (T + 3) ** sp.Rational(1, 2),
    "exp": sp.exp(sp.sin(T)),
    "sin cos": sp.sin(T**2 + T) + 2 * sp.cos(3 * T),
    "constant rate": sp.Integer(5),
}


def test_each_recurrence_against_mpmath_taylor():
    """Order 14 at t0 = 0.3 against mpmath's Taylor coefficients of g (numerical
    differentiation in 50 digits, mpmath.taylor).

    Measured largest difference 1.8e-16 of the largest coefficient of its row
    (rounding of O(k) operations of O(1) terms); bound 1e-14 (57x)."""
    order = 14
    t0 = 0.3
    xs = sp.symbols(f"x0:{len(_FUNCTIONS)}")
    tc = ST.compile_taylor(list(_FUNCTIONS.values()), list(xs), [], time=T)
    y0 = np.linspace(0.5, 1.5, len(xs))
    c = _coefficients(tc, y0, [], order, t=t0)
    for i, (name, g) in enumerate(_FUNCTIONS.items()):
        fn = sp.lambdify(T, g, modules="mpmath")
        series = mpmath.taylor(fn, mpmath.mpf(t0), order - 1)
        ref = [float(y0[i])] + [float(series[k]) / (k + 1) for k in range(order)]
        scale = max(abs(v) for v in ref)
        assert_allclose(c[i], ref, rtol=0, atol=1e-14 * scale, err_msg=name)


def test_a_state_named_like_a_parameter_local_stays_the_state():
    """The generator names its parameter locals p_<i>; a state symbol called p_0 must
    not become the first parameter. x' = a x, p_0' = 0 with a = 2: x's coefficients
    are 2^k / k! (exact in binary to rounding: bound 2 ulp relative), p_0's are
    (5, 0, 0, ...)."""
    p0, x, a = sp.symbols("p_0 x a")
    tc = ST.compile_taylor([a * x, sp.Integer(0)], [x, p0], [a])
    c = _coefficients(tc, [1.0, 5.0], [2.0], 8)
    want = [2.0**k / math.factorial(k) for k in range(9)]
    assert_allclose(c[0], want, rtol=4.5e-16, atol=0)
    assert c[1].tolist() == [5.0] + [0.0] * 8


def test_harmonic_oscillator_coefficients_are_exact():
    """x'' = -w^2 x through (x0, v0): the k-th derivatives cycle through x0, v0,
    -w^2 x0, -w^2 v0 times w^(4 floor(k / 4)); coefficients to order 20."""
    x, v, w = sp.symbols("x v w")
    tc = ST.compile_taylor([v, -w**2 * x], [x, v], [w])
    x0, v0, om = 0.7, -0.4, 1.7
    order = 20
    c = _coefficients(tc, [x0, v0], [om], order)
    # x(t) = x0 cos(w t) + v0 / w sin(w t): the k-th derivative at 0 cycles
    deriv = [x0, v0, -om**2 * x0, -om**2 * v0]
    ref_x = [deriv[k % 4] * om ** (4 * (k // 4)) / math.factorial(k) for k in range(order + 1)]
    ref_v = [deriv[(k + 1) % 4] * om ** (4 * ((k + 1) // 4)) / math.factorial(k)
             for k in range(order + 1)]
    # measured relative 8.6e-16 (one product and one division per order, 20 orders,
    # and the rounding of the reference's powers); bound 4e-15 (4.6x)
    assert_allclose(c[0], ref_x, rtol=4e-15, atol=0)
    assert_allclose(c[1], ref_v, rtol=4e-15, atol=0)


# ------------------------------------------- an independent series reference
class Series:
    """A truncated power series in mpmath numbers, arithmetic by definition."""

    K = 10

    def __init__(self, coeffs):
        self.c = [mpmath.mpf(v) for v in coeffs] + [mpmath.mpf(0)] * (self.K + 1 - len(coeffs))

    @staticmethod
    def of(v):
        return v if isinstance(v, Series) else Series([v])

    def __add__(self, o):
        o = Series.of(o)
        return Series([a + b for a, b in zip(self.c, o.c, strict=True)])

    __radd__ = __add__

    def __neg__(self):
        return Series([-a for a in self.c])

    def __sub__(self, o):
        return self + (-Series.of(o))

    def __rsub__(self, o):
        return Series.of(o) - self

    def __mul__(self, o):
        o = Series.of(o)
        return Series([mpmath.fsum(self.c[j] * o.c[k - j] for j in range(k + 1))
                       for k in range(self.K + 1)])

    __rmul__ = __mul__

    def __pow__(self, n):
        assert isinstance(n, int) and n >= 1
        out = self
        for _ in range(n - 1):
            out = out * self
        return out

    def _tail(self):
        return Series([0, *self.c[1:]])

    def _compose(self, terms):
        """sum_m terms[m] v^m with v = self - self_0 (nilpotent to order K)."""
        v = self._tail()
        out = Series([terms[0]])
        power = Series([1])
        for m in range(1, self.K + 1):
            power = power * v
            out = out + terms[m] * power
        return out

    def __truediv__(self, o):
        o = Series.of(o)
        b0 = o.c[0]
        inv = o._compose([(-1) ** m / b0 ** (m + 1) for m in range(self.K + 1)])
        return self * inv

    def __rtruediv__(self, o):
        return Series.of(o) / self

    def sin(self):
        u0 = self.c[0]
        cos_v = [(-1) ** (m // 2) / mpmath.factorial(m) if m % 2 == 0 else 0
                 for m in range(self.K + 1)]
        sin_v = [(-1) ** (m // 2) / mpmath.factorial(m) if m % 2 == 1 else 0
                 for m in range(self.K + 1)]
        return mpmath.sin(u0) * self._compose(cos_v) + mpmath.cos(u0) * self._compose(sin_v)

    def cos(self):
        u0 = self.c[0]
        cos_v = [(-1) ** (m // 2) / mpmath.factorial(m) if m % 2 == 0 else 0
                 for m in range(self.K + 1)]
        sin_v = [(-1) ** (m // 2) / mpmath.factorial(m) if m % 2 == 1 else 0
                 for m in range(self.K + 1)]
        return mpmath.cos(u0) * self._compose(cos_v) - mpmath.sin(u0) * self._compose(sin_v)


def _picard(rhs, y0, p, K):
    """The Taylor coefficients 0..K of the solution through y0 of ``rhs`` (plain Python
    on ``math``), by K + 1 Picard iterations y <- y0 + int f(y) on series."""
    Series.K = K
    shim = types.SimpleNamespace(sin=Series.sin, cos=Series.cos)
    glb = dict(rhs.__globals__)
    glb["math"] = shim
    fn = types.FunctionType(rhs.__code__, glb)
    pm = [mpmath.mpf(v) for v in p]
    y = [Series([v]) for v in y0]
    for _ in range(K + 1):
        out = [None] * len(y0)
        fn(0.0, y, pm, out)
        y = [Series([y0[i], *[Series.of(out[i]).c[k] / (k + 1) for k in range(K)]])
             for i in range(len(y0))]
    return np.array([[float(v) for v in s.c] for s in y])


def _params(geometry):
    if geometry == "vertical":
        return SEED.params
    if geometry == "planar":
        return PendulumParams.uniform_rods(mass1=1.0, length1=1.0, mass2=0.6, length2=0.8,
                                           tilt=math.pi / 2, axis_angle=0.0)
    return PendulumParams.uniform_rods(mass1=1.0, length1=1.0, mass2=0.6, length2=0.8,
                                       tilt=0.4, axis_angle=1.1)


@pytest.mark.parametrize("geometry", ["general", "vertical", "planar"])
def test_pendulum_coefficients_against_a_picard_series(geometry):
    """Order 10 at a random state, each generated form against the Picard series of
    the plain-Python rhs in 50 digits. Measured largest difference 5.0e-15 (general,
    planar), 3.6e-15 (vertical) of the row's largest coefficient (doubles with
    reassociated sums against 50 digits); bound 5e-14 (10x)."""
    params = _params(geometry)
    p = Model(params).p
    assert Model(params).equations == geometry
    rng = np.random.default_rng(20261216)
    y0 = rng.uniform([-1.0, -1.5, -1.0, -1.0], [1.0, 1.5, 1.0, 1.0])
    K = 10
    c = _coefficients(taylor_for(p), y0, p, K)
    ref = _picard(_eq.rhs, list(y0), list(p), K)
    for i in range(4):
        assert_allclose(c[i], ref[i], rtol=0, atol=5e-14 * np.abs(ref[i]).max(),
                        err_msg=f"{geometry} component {i}")


def test_pendulum_coefficients_against_heyoka():
    """Order 19 (heyoka's order at tol 1e-15) against heyoka's coefficients of the
    same step (``taylor_adaptive.tc``, its own decomposition, in doubles). Measured
    1.2e-14 relative to each order's largest coefficient; bound 1e-12 (85x: the high
    orders are sums of many terms of both signs, in doubles on both sides)."""
    hy = optional_import("heyoka", "heyoka")
    from spatial_pendulum.analysis.accuracy import heyoka_system

    params = PendulumParams.uniform_rods(mass1=1.0, length1=1.0, mass2=0.6, length2=0.8)
    y0 = np.array([0.3, 1.2, 2.0, -0.5])
    state, rhs = heyoka_system(params)
    ta = hy.taylor_adaptive(list(zip(state, rhs, strict=True)), list(y0), tol=1e-15)
    order = int(ta.order)
    ta.step(write_tc=True)
    ref = np.array(ta.tc)
    p = Model(params).p
    c = _coefficients(taylor_for(p), y0, p, order)
    for k in range(order + 1):
        scale = np.abs(ref[:, k]).max()
        assert_allclose(c[:, k], ref[:, k], rtol=0, atol=1e-12 * scale, err_msg=f"order {k}")


def test_unsupported_function_is_one_line():
    x = sp.Symbol("x")
    with pytest.raises(ST.TaylorError, match=r"^unsupported term tan\(x\)"):
        ST.compile_taylor([sp.tan(x)], [x])
    with pytest.raises(ST.TaylorError, match="the exponent must be a number"):
        ST.compile_taylor([x**x], [x])
    with pytest.raises(ST.TaylorError, match="one right-hand side per state component"):
        ST.compile_taylor([x, x], [x])


# --------------------------------------------------------------- the kernel
def _oscillator():
    x, v, w = sp.symbols("x v w")

    @nb.njit(RHS_SIGNATURE)
    def rhs(t, y, p, out):
        out[0] = y[1]
        out[1] = -p[0] ** 2 * y[0]

    return I.System(rhs, 2, [2.0], taylor=ST.compile_taylor([v, -w**2 * x], [x, v], [w]),
                    name="oscillator")


@pytest.mark.parametrize("tol, bound", [(1e-8, 1e-8), (1e-12, 1e-12), (1e-15, 5e-15)])
def test_oscillator_samples_against_the_exact_solution(tol, bound):
    """Samples on the Taylor polynomial (dense output) and the end state over 10 s.

    Measured max errors 1.6e-10, 3.8e-14, 6.7e-16 (the bounds: 63x, 26x, 7.5x)."""
    system = _oscillator()
    ts = np.linspace(0.0, 10.0, 37)
    sol = I.solve(system, I.solvers.Taylor(rtol=tol, atol=tol), [1.0, 0.0], 10.0, saveat=ts)
    assert sol.success
    exact = np.array([np.cos(2 * ts), -2 * np.sin(2 * ts)]).T
    assert_allclose(sol.y, exact, rtol=0, atol=bound)
    # one call of the coefficient function per step, one field evaluation at the start
    assert sol.stats["nfev"] == sol.stats["nsteps"] + 1


def test_windowed_run_equals_the_run_in_memory():
    system = _oscillator()
    solver = I.solvers.Taylor(rtol=1e-12, atol=1e-12)
    ts = np.linspace(0.0, 10.0, 501)  # several samples per step
    whole = I.solve(system, solver, [1.0, 0.0], 10.0, saveat=ts)
    it = I.Integrator(system, solver, [1.0, 0.0], 10.0, saveat=ts, window=7)
    parts = []
    while not it.done or it.pending:
        it.advance()
        parts.append(it.take()[1])
    assert np.array_equal(np.concatenate(parts), whole.y)


def _precision_case(case):
    """The two cases of benchmarks/precision.py: the seed's, and unequal rods released
    with theta_dot = 2 rad/s (p_theta != 0)."""
    if case == "seed":
        return Model(SEED.params), np.array(SEED.y0, dtype=float)
    params = PendulumParams.uniform_rods(mass1=1.0, length1=1.0, mass2=0.6, length2=0.8)
    return Model(params), np.array([0.0, 1.2, 2.0, 0.0])


@pytest.mark.parametrize("case", ["seed", "unequal"])
@pytest.mark.parametrize("tol", [1e-8, 1e-11, 1e-14, 1e-16])
def test_pendulum_end_state_against_the_exact_reduction(case, tol):
    """Error at t_end = 10 s against analysis.exact (the precision benchmark's measure).

    Measured (seed, unequal): 1e-8: 1.7e-9, 6.8e-9; 1e-11: 4.6e-12, 1.4e-12;
    1e-14: 3.1e-15, 7.1e-15; 1e-16: 3.6e-15, 7.1e-15. Bound max(10 tol, 3e-14)
    (at least 4x): the error stays below the tolerance over these 7 to 10 periods,
    and the floor is the rounding of the reference and of ~400 compensated steps."""
    model, y0 = _precision_case(case)
    o = orbit(model, y0)
    ref = o.state(10.0)[0]
    omega = 2 * math.pi / float(o.period)
    sol = I.solve(model.system(), I.solvers.Taylor(rtol=tol, atol=tol), y0, 10.0)
    assert sol.success
    d = np.abs(sol.y_final - ref)
    error = max(d[0], d[1], d[2] / omega, d[3] / omega)
    assert error <= max(10 * tol, 3e-14)


@pytest.mark.parametrize("case", ["seed", "unequal"])
@pytest.mark.parametrize(("rtol", "atol"), [(1e-12, 1e-6), (1e-6, 1e-12)])
def test_mixed_tolerances_control_the_larger_scale(case, rtol, atol):
    """rtol != atol: the order follows min(rtol, atol) and the step the scale
    max(atol, rtol ||y||) (K of the module docstring). The end state at 10 s against the
    exact reduction is within 10 x that scale (measured 0.33x to 3.4x of it: 9.5e-7,
    6.3e-6, 3.4e-6, 3.9e-6), and the run takes fewer steps than at rtol = atol =
    min(rtol, atol) (measured 127-165 against 330-388): the looser scale is used."""
    model, y0 = _precision_case(case)
    ref = orbit(model, y0).state(10.0)[0]
    ts = np.linspace(0.0, 10.0, 201)
    sol = I.solve(model.system(), I.solvers.Taylor(rtol=rtol, atol=atol), y0, 10.0, saveat=ts)
    tight = I.solve(model.system(), I.solvers.Taylor(rtol=min(rtol, atol), atol=min(rtol, atol)),
                    y0, 10.0)
    assert sol.success and tight.success
    scale = max(atol, rtol * float(np.max(np.abs(sol.y))))
    assert np.max(np.abs(sol.y_final - ref)) <= 10 * scale
    assert sol.stats["nsteps"] < tight.stats["nsteps"] / 2


def test_step_budget_is_max_steps():
    """max_steps = 5 over 10 s (about 390 steps needed): the run stops with the
    kernels' MAX_STEPS status after exactly 5 steps, its samples before the stop."""
    model = Model(SEED.params)
    sol = I.solve(model.system(), I.solvers.Taylor(rtol=1e-12, atol=1e-12, max_steps=5),
                  np.array(SEED.y0, dtype=float), 10.0, saveat=np.linspace(0.0, 10.0, 11))
    assert sol.status == I.signatures.MAX_STEPS and not sol.success
    assert sol.stats["nsteps"] == 5
    assert sol.t.tolist() == [0.0]  # 5 steps of ~0.026 s reach no sample after t = 0


# ---------------------------------------------------------------- bad input
def test_system_without_coefficients_is_refused():
    @nb.njit(RHS_SIGNATURE)
    def rhs(t, y, p, out):
        out[0] = -y[0]

    with pytest.raises(SolverError, match=r"^method 'taylor' needs the Taylor coefficient "
                                          r"function of decay .*it has none$"):
        I.solve(I.System(rhs, 1, name="decay"), I.solvers.Taylor(), [1.0], 1.0)


def test_events_are_refused():
    system = _oscillator()
    g = nb.njit(EVENT_SIGNATURE)(lambda t, y, p: y[0])
    with pytest.raises(SolverError, match=r"^method 'taylor' does not support events"):
        I.solve(system, I.solvers.Taylor(), [1.0, 0.0], 1.0, events=[I.Event(g)])


def test_inputs_are_refused():
    from spatial_pendulum.model.forces import Forces, Friction

    model = Model(SEED.params, forces=Forces(friction=Friction(b1=0.1)))
    system = model.system()
    assert system.inputs is not None
    system = I.System(system.rhs, system.n, system.p, inputs=system.inputs,
                      taylor=taylor_for(SEED.params.vector), name="forced")
    with pytest.raises(SolverError, match=r"^method 'taylor' cannot integrate forced with "
                                          r"inputs"):
        I.solve(system, I.solvers.Taylor(), np.zeros(system.n), 1.0)
    # simulate with forces: the forced system has no coefficient function either; the
    # message is about the forces (docs/errors.md), not about compile_taylor
    from spatial_pendulum import simulate
    with pytest.raises(SolverError, match=r"^method 'taylor' cannot integrate .* with inputs"):
        simulate(model, SEED.y0, 1.0, method="taylor")


@pytest.mark.parametrize("options, message", [
    ({"rtol": 1e-17}, r"^rtol must lie in \[1e-16, 1\), got 1e-17$"),
    ({"atol": 0.0}, r"^atol must lie in \[1e-16, 1\), got 0.0$"),
    ({"rtol": 1.0}, r"^rtol must lie in \[1e-16, 1\), got 1.0$"),
    ({"max_steps": 0}, r"^max_steps must be >= 1, got 0$"),
    ({"dt": 0.1}, r"^dt is not used by method 'taylor'"),
])
def test_bad_options_are_one_line(options, message):
    with pytest.raises(SolverError, match=message):
        I.make_solver("taylor", **options)


def test_bad_coefficient_object_is_one_line():
    @nb.njit(RHS_SIGNATURE)
    def rhs(t, y, p, out):
        out[0] = -y[0]

    with pytest.raises(SolverError, match=r"^taylor must be an integrate.taylor."
                                          r"TaylorCoefficients"):
        I.System(rhs, 1, taylor=lambda: None)
    with pytest.raises(SolverError, match=r"^taylor.rows must be >= n = 4, got 2$"):
        I.System(rhs, 4, taylor=I.taylor.TaylorCoefficients(taylor_for(SEED.params.vector).fn,
                                                            2))


def test_order_follows_the_tolerance():
    """heyoka's order: ceil(-ln(tol) / 2 + 1): 11 at 1e-8, 19 at 1e-15."""
    assert I.solvers.Taylor(rtol=1e-8, atol=1e-8).taylor_order == 11
    assert I.solvers.Taylor(rtol=1e-15, atol=1e-15).taylor_order == 19
    assert I.solvers.Taylor(rtol=1e-15, atol=1e-9).taylor_order == 19
    assert set(_tay.ROWS) == {"general", *_eq.SPECIALISED}
