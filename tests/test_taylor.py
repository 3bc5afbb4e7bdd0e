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
def _oscillator(w0=2.0):
    """x'' = -w^2 x, w = ``w0``: x = cos(w t) from (1, 0)."""
    x, v, w = sp.symbols("x v w")

    @nb.njit(RHS_SIGNATURE)
    def rhs(t, y, p, out):
        out[0] = y[1]
        out[1] = -p[0] ** 2 * y[0]

    return I.System(rhs, 2, [w0], taylor=ST.compile_taylor([v, -w**2 * x], [x, v], [w]),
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


# ------------------------------------------------------------------- events
def _zero(component):
    @nb.njit(EVENT_SIGNATURE)
    def g(t, y, p):
        return y[component]

    return g


def _kernel_events(system, tol, y0, t_end, flags, capacity=64):
    """taylor_chunk called directly (no Integrator) with the events ``g = y[0]`` of
    ``flags`` rows: (event times, event states, info, t reached, state)."""
    from spatial_pendulum.integrate import taylor as T
    from spatial_pendulum.integrate.signatures import TAYLOR_SIGNATURE, addressed
    from spatial_pendulum.integrate.system import event_vector, taylor_function

    solver = I.solvers.Taylor(rtol=tol, atol=tol)
    n = system.n
    y = np.array(y0, dtype=float)
    m = len(flags)
    evfn = addressed(event_vector(tuple(_zero(0) for _ in range(m))), RHS_SIGNATURE)
    g_prev = np.empty(m)
    evfn(0.0, y, np.array(system.p), g_prev)
    ev_t, ev_y = np.empty(capacity), np.empty((capacity, n))
    ev_i = np.empty(capacity, dtype=np.int64)
    info = np.zeros(5, dtype=np.int64)
    tstate = np.zeros(2)
    c = np.zeros((system.taylor.rows, solver.taylor_order + 1))
    T.taylor_chunk(addressed(taylor_function(system.taylor), TAYLOR_SIGNATURE), evfn, y,
                   np.zeros(n), np.array(system.p), 0.0, t_end, tol, tol, 10**6, c, np.empty(n),
                   np.empty(0), np.empty((0, n)), 0, info, tstate, g_prev,
                   np.array(flags, dtype=np.int64), ev_t, ev_y, ev_i, np.zeros(5))
    e = int(info[4])
    return ev_t[:e], ev_y[:e], ev_i[:e], info, tstate[0], y


def test_kernel_locates_the_oscillator_zeros_to_a_few_ulp():
    """On the kernel itself: x = cos t (w = 1) crosses zero at (k + 1/2) pi. At tol
    1e-15 each root is within 2 ulp of t of the exact one beyond the polynomial's
    error there (|x error| / |x'|, |x'| = 1: 1e-15 covers the samples' 6.7e-16 of the
    oscillator test); measured at most 1 ulp (3.6e-15, t up to 17 s) over 20 s, |x| at
    the roots at most 1.1e-16. Events of direction -1 see the falling zeros only."""
    system = _oscillator(1.0)
    t, y, idx, info, t_reached, _ = _kernel_events(system, 1e-15, [1.0, 0.0], 20.0,
                                                   [[0, 0], [-1, 0]])
    assert info[0] == 0 and t_reached == 20.0
    both, falling = t[idx == 0], t[idx == 1]
    exact = (np.arange(6) + 0.5) * np.pi
    assert both.size == 6 and falling.size == 3
    ulp = np.spacing(exact)
    assert np.all(np.abs(both - exact) <= 2 * ulp + 1e-15)
    assert np.array_equal(falling, both[::2])  # cos t falls through its 1st, 3rd, ... zeros
    assert np.all(np.abs(y[:, 0]) <= 2e-15) and np.all(np.abs(np.abs(y[:, 1]) - 1) <= 2e-15)
    assert np.all(np.diff(t) >= 0)  # in time order


def test_kernel_terminal_event_stops_on_the_polynomial_state():
    """A terminal event: the kernel stops at the root (status TERMINATED, one event),
    its state the polynomial's there, exactly the recorded event state."""
    system = _oscillator(1.0)
    t, y, _, info, t_reached, y_end = _kernel_events(system, 1e-14, [1.0, 0.0], 20.0,
                                                     [[0, 1]])
    assert info[0] == I.signatures.TERMINATED and t.size == 1
    assert t_reached == t[0] and abs(t[0] - 0.5 * np.pi) <= 1e-14
    assert np.array_equal(y_end, y[0])


def test_kernel_refuses_event_arrays_of_the_wrong_size():
    from spatial_pendulum.integrate import taylor as T
    from spatial_pendulum.integrate.signatures import TAYLOR_SIGNATURE, addressed
    from spatial_pendulum.integrate.system import _no_events, taylor_function

    system = _oscillator(1.0)
    solver = I.solvers.Taylor(rtol=1e-10, atol=1e-10)
    info = np.zeros(5, dtype=np.int64)
    y = np.array([1.0, 0.0])
    c = np.zeros((system.taylor.rows, solver.taylor_order + 1))
    # one event (g_prev, flags) but event states of 3 columns for a state of 2
    T.taylor_chunk(addressed(taylor_function(system.taylor), TAYLOR_SIGNATURE),
                   addressed(_no_events, RHS_SIGNATURE), y, np.zeros(2), np.array(system.p),
                   0.0, 1.0, 1e-10, 1e-10, 100, c, np.empty(2), np.empty(0), np.empty((0, 2)),
                   0, info, np.zeros(2), np.empty(1), np.zeros((1, 2), dtype=np.int64), np.empty(4),
                   np.empty((4, 3)), np.empty(4, dtype=np.int64), np.zeros(5))
    assert info[0] == I.signatures.BAD_SIZE and y.tolist() == [1.0, 0.0]


@pytest.mark.parametrize("tol", [1e-10, 1e-15])
def test_solve_oscillator_zeros_against_the_exact_times(tol):
    """Through solve: the 32 zeros of cos t over 100 s, three events of them (96
    records: past the event buffer's first 64 rows, which the driver grows), each
    within 2 ulp of t plus 10 x the tolerance, the step's error (measured at most
    4.6e-12 at 1e-10, 1 ulp = 1.4e-14 at 1e-15, t up to 98 s)."""
    system = _oscillator(1.0)
    events = [I.Event(_zero(0), direction=0, name=f"x{i}") for i in range(3)]
    sol = I.solve(system, I.solvers.Taylor(rtol=tol, atol=tol), [1.0, 0.0], 100.0,
                  events=events)
    assert sol.success and sol.status == 0
    exact = (np.arange(32) + 0.5) * np.pi
    for record in sol.events:
        assert len(record) == 32
        assert np.all(np.abs(record.t - exact) <= 2 * np.spacing(exact) + 10 * tol)
        assert np.all(np.abs(record.y[:, 0]) <= 10 * tol + 1e-15)


def test_solve_pendulum_event_times_agree_with_vern9():
    """The seed's pendulum, phi through zero (both directions) over 10 s, Taylor against
    Vern9 at the same tolerance 1e-13: the same 14 crossings, their times within the
    tolerance (measured 7.1e-15; each within 5.3e-15 of Taylor's at 1e-16), the
    states within 1e-12 (measured 5.0e-14); and a terminal event stops the Taylor
    run at the first crossing, on its event state."""
    model = Model(SEED.params)
    y0 = np.array(SEED.y0, dtype=float)
    runs = {}
    for name, solver in (("taylor", I.solvers.Taylor(rtol=1e-13, atol=1e-13)),
                         ("vern9", I.solvers.Vern9(rtol=1e-13, atol=1e-13))):
        runs[name] = I.solve(model.system(), solver, y0, 10.0, events=[I.Event(_zero(1))])
        assert runs[name].success
    ta, tv = runs["taylor"].events[0].t, runs["vern9"].events[0].t
    assert ta.size == tv.size == 14
    assert np.max(np.abs(ta - tv)) <= 1e-13
    assert_allclose(runs["taylor"].events[0].y, runs["vern9"].events[0].y, rtol=0, atol=1e-12)
    stop = I.solve(model.system(), I.solvers.Taylor(rtol=1e-13, atol=1e-13), y0, 10.0,
                   events=[I.Event(_zero(1), terminal=True)], saveat=np.linspace(0, 10, 101))
    assert stop.status == I.signatures.TERMINATED and stop.success
    assert stop.t_final == stop.events[0].t[0] and abs(stop.t_final - ta[0]) <= 1e-15
    assert np.array_equal(stop.y_final, stop.events[0].y[0])
    assert stop.t[-1] <= stop.t_final  # no sample after the stop


def test_events_windowed_and_chunked_runs_have_the_bits_of_one_run():
    """Events with samples in windows of 7 and the steps in chunks of 3: the bits of
    the run in memory (samples, event times and states, counts)."""
    system = _oscillator()
    solver = I.solvers.Taylor(rtol=1e-12, atol=1e-12)
    ts = np.linspace(0.0, 10.0, 501)
    events = [I.Event(_zero(0)), I.Event(_zero(1), direction=1)]
    whole = I.solve(system, solver, [1.0, 0.0], 10.0, saveat=ts, events=events)
    it = I.Integrator(system, solver, [1.0, 0.0], 10.0, saveat=ts, window=7, events=events)
    parts = []
    while not it.done or it.pending:
        it.advance(max_steps=3)
        parts.append(it.take()[1])
    sol = it.solution()
    assert np.array_equal(np.concatenate(parts), whole.y)
    for a, b in zip(sol.events, whole.events, strict=True):
        assert np.array_equal(a.t, b.t) and np.array_equal(a.y, b.y) and len(a) > 0
    assert sol.stats == whole.stats


# ---------------------------------------------------------------- bad input
def test_system_without_coefficients_is_refused():
    @nb.njit(RHS_SIGNATURE)
    def rhs(t, y, p, out):
        out[0] = -y[0]

    with pytest.raises(SolverError, match=r"^method 'taylor' needs the Taylor coefficient "
                                          r"function of decay .*it has none$"):
        I.solve(I.System(rhs, 1, name="decay"), I.solvers.Taylor(), [1.0], 1.0)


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
