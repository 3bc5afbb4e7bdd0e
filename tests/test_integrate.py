"""The integration layer on systems that are not the pendulum: any state size,
events, inputs, chunked stepping, solver objects. References: SciPy's DOP853,
matrix exponentials, closed-form solutions and event times."""

import math

import numba as nb
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm

import kernel_calls as KC
from spatial_pendulum import integrate as I
from spatial_pendulum.integrate import rk4 as R
from spatial_pendulum.integrate.signatures import BAD_SIZE, TERMINATED
from spatial_pendulum.integrate.system import _no_events

# ------------------------------------------------------------------ systems


@nb.njit(I.RHS_SIGNATURE)
def lorenz(t, y, p, out):
    out[0] = p[0] * (y[1] - y[0])
    out[1] = y[0] * (p[1] - y[2]) - y[1]
    out[2] = y[0] * y[1] - p[2] * y[2]


@nb.njit(I.JAC_SIGNATURE)
def lorenz_jac(t, y, p, J):
    J[0, 0] = -p[0]
    J[0, 1] = p[0]
    J[0, 2] = 0.0
    J[1, 0] = p[1] - y[2]
    J[1, 1] = -1.0
    J[1, 2] = -y[0]
    J[2, 0] = y[1]
    J[2, 1] = y[0]
    J[2, 2] = -p[2]


LORENZ_P = (10.0, 28.0, 8.0 / 3.0)


def _lorenz_py(t, y):
    s, r, b = LORENZ_P
    return [s * (y[1] - y[0]), y[0] * (r - y[2]) - y[1], y[0] * y[1] - b * y[2]]


@nb.njit(I.RHS_SIGNATURE)
def linear(t, y, p, out):
    """y' = A y with A (n x n) stored row by row in p."""
    n = y.size
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += p[i * n + j] * y[j]
        out[i] = acc


@nb.njit(I.JAC_SIGNATURE)
def linear_jac(t, y, p, J):
    n = y.size
    for i in range(n):
        for j in range(n):
            J[i, j] = p[i * n + j]


def _blocks(pairs):
    """Block-diagonal A of 2x2 blocks [[a, w], [-w, a]]: decaying rotations."""
    n = 2 * len(pairs)
    A = np.zeros((n, n))
    for k, (a, w) in enumerate(pairs):
        A[2 * k:2 * k + 2, 2 * k:2 * k + 2] = [[a, w], [-w, a]]
    return A


A8 = _blocks([(-0.1, 1.0), (0.0, 2.5), (-0.3, 0.7), (0.05, 4.0)])
Y8 = np.array([1.0, 0.0, 0.5, -0.5, 0.0, 2.0, -1.0, 0.25])


@nb.njit(I.RHS_SIGNATURE)
def oscillator(t, y, p, out):
    out[0] = y[1]
    out[1] = -p[0] * p[0] * y[0]


@nb.njit(I.JAC_SIGNATURE)
def oscillator_jac(t, y, p, J):
    J[0, 0] = 0.0
    J[0, 1] = 1.0
    J[1, 0] = -p[0] * p[0]
    J[1, 1] = 0.0


@nb.njit(I.EVENT_SIGNATURE)
def position(t, y, p):
    return y[0]


@nb.njit(I.EVENT_SIGNATURE)
def velocity(t, y, p):
    return y[1]


@nb.njit(I.RHS_SIGNATURE)
def decay(t, y, p, out):
    out[0] = -y[0]


@nb.njit(I.JAC_SIGNATURE)
def decay_jac(t, y, p, J):
    J[0, 0] = -1.0


@nb.njit(I.RHS_SIGNATURE)
def unit_input(t, y, p, out):
    out[0] += p[0]


# ------------------------------------------------------------- 3 states: Lorenz


def test_lorenz_dop853_against_scipy():
    """Both run Dormand-Prince 8(5,3) with SciPy's error control from the same
    initial step, so they take the same steps: the differences are rounding,
    amplified by the flow (largest Lyapunov exponent 0.9/s, e^1.8 ~ 6 over 2 s;
    measured 2.1e-14). Bound: 50x that."""
    ts = np.linspace(0.0, 2.0, 21)
    ref = solve_ivp(_lorenz_py, (0.0, 2.0), [1.0, 1.0, 1.0], method="DOP853", rtol=1e-13,
                    atol=1e-13, t_eval=ts)
    sol = I.solve(I.System(lorenz, 3, LORENZ_P, jac=lorenz_jac), I.DOP853(rtol=1e-13,
                  atol=1e-13), [1.0, 1.0, 1.0], 2.0, saveat=ts)
    assert sol.success and sol.y.shape == (21, 3)
    np.testing.assert_allclose(sol.y, ref.y.T, rtol=0, atol=1e-12)
    # the same step sequence: SciPy counts one evaluation more (its initial f)
    assert abs(sol.stats["nfev"] - ref.nfev) <= 3


@pytest.mark.parametrize(("solver_cls", "order"), [(I.RK4, 4), (I.ImplicitMidpoint, 2)])
def test_lorenz_fixed_step_orders(solver_cls, order):
    """Halving dt divides the error against SciPy's DOP853 at rtol 1e-13 by 2^order
    (measured 16.1 and 4.0); the reference's own error (~1e-12) is far below."""
    ts = np.linspace(0.0, 2.0, 5)
    ref = solve_ivp(_lorenz_py, (0.0, 2.0), [1.0, 1.0, 1.0], method="DOP853", rtol=1e-13,
                    atol=1e-13, t_eval=ts).y.T
    system = I.System(lorenz, 3, LORENZ_P, jac=lorenz_jac)
    errs = [np.max(np.abs(I.solve(system, solver_cls(dt=dt), [1.0, 1.0, 1.0], 2.0,
                                  saveat=ts).y - ref)) for dt in (1e-3, 5e-4)]
    assert math.log2(errs[0] / errs[1]) == pytest.approx(order, rel=0, abs=0.2)


# ---------------------------------------------------- 8 states: exact solution


def _exact8(ts):
    return np.array([expm(A8 * t) @ Y8 for t in ts])


def test_eight_states_dop853_exact():
    """y(t) = expm(A t) y0; DOP853 at 1e-13 keeps every component within 1e-11 of
    it over 10 s (the tolerance per step, summed over ~300 steps, with margin)."""
    ts = np.linspace(0.0, 10.0, 41)
    sol = I.solve(I.System(linear, 8, A8.ravel()), I.DOP853(rtol=1e-13, atol=1e-13), Y8,
                  10.0, saveat=ts)
    assert sol.success and sol.y.shape == (41, 8)
    np.testing.assert_allclose(sol.y, _exact8(ts), rtol=0, atol=1e-11)


def test_eight_states_rk4_every_component():
    """RK4 on y' = A y is y_{n+1} = T4(hA) y_n with T4 the Taylor polynomial of
    degree 4 of exp: the exact discrete solution, to rounding. (A kernel compiled
    for 4 states integrated only the first four components here.)"""
    h, n = 0.01, 500
    hA = h * A8
    T4 = np.eye(8) + hA + hA @ hA / 2 + hA @ hA @ hA / 6 + hA @ hA @ hA @ hA / 24
    want = np.linalg.matrix_power(T4, n) @ Y8
    sol = I.solve(I.System(linear, 8, A8.ravel()), I.RK4(dt=h), Y8, h * n)
    assert sol.stats["nsteps"] == n
    np.testing.assert_allclose(sol.y_final, want, rtol=0, atol=1e-13)
    # and the method's error against the flow: O(h^4) per unit time, |A|^5 ~ 1e3
    np.testing.assert_allclose(sol.y_final, _exact8([h * n])[0], rtol=0, atol=1e-6)


def test_eight_states_midpoint_is_the_cayley_map():
    """The midpoint rule on y' = A y is y_{n+1} = (I - hA/2)^-1 (I + hA/2) y_n
    exactly (Newton converges to it at rounding level)."""
    h, n = 0.01, 300
    Cay = np.linalg.solve(np.eye(8) - h * A8 / 2, np.eye(8) + h * A8 / 2)
    want = np.linalg.matrix_power(Cay, n) @ Y8
    sol = I.solve(I.System(linear, 8, A8.ravel(), jac=linear_jac), I.ImplicitMidpoint(dt=h),
                  Y8, h * n)
    np.testing.assert_allclose(sol.y_final, want, rtol=0, atol=1e-12)


def test_state_size_is_checked():
    system = I.System(linear, 8, A8.ravel())
    with pytest.raises(I.SolverError, match=r"y0 must be 8 numbers \(shape \(8,\)\), got shape"):
        I.solve(system, I.RK4(dt=0.1), Y8[:4], 1.0)
    # the kernel itself refuses arrays of another size than its state
    y = Y8.copy()
    f = np.empty(8)
    info = KC.new_info()
    k = R.rk4_chunk(linear, _no_events, y, f, A8.ravel(), 0.0, 0.1, 0, 3, np.zeros(1),
                    np.empty((1, 4)), 0, info, *KC.no_events(8), np.zeros(2), *KC.window(8))
    assert info[0] == BAD_SIZE and k == 0 and info[1] == 0


# ----------------------------------------------------------------- events


OMEGA = 1.7
PHASE = 0.4  # y = sin(OMEGA t + PHASE)


def _osc_y0():
    return [math.sin(PHASE), OMEGA * math.cos(PHASE)]


def _zeros(t_end, offset=0.0):
    """Times in (0, t_end] where sin(OMEGA t + PHASE - offset) = 0."""
    k = np.arange(1, 100)
    t = (k * math.pi - PHASE + offset) / OMEGA
    return t[(t > 0) & (t <= t_end)]


@pytest.mark.parametrize("solver", [I.DOP853(rtol=1e-13, atol=1e-13), I.RK4(dt=1e-3),
                                    I.ImplicitMidpoint(dt=2e-5)],
                         ids=["dop853", "rk4", "midpoint"])
def test_oscillator_events_at_their_exact_times(solver):
    """Zeros of y (both directions) and of y' (maxima: downward), against the exact
    times. Located on the dense output to a few ulp; what is left is the method's
    phase error over 12 s: DOP853 ~1e-13 (tolerance 1e-13), RK4 ~ t h^4 OMEGA^5/120
    = 1.4e-12, midpoint ~ t h^2 OMEGA^3/12 = 2e-9 at h = 2e-5 (bounds: 10x, 3x)."""
    system = I.System(oscillator, 2, [OMEGA], jac=oscillator_jac)
    sol = I.solve(system, solver, _osc_y0(), 12.0,
                  events=[I.Event(position), I.Event(velocity, direction=-1)])
    crossings, maxima = sol.events
    want = _zeros(12.0)
    want_max = (np.arange(0, 10) * 2 * math.pi + math.pi / 2 - PHASE) / OMEGA
    want_max = want_max[(want_max > 0) & (want_max <= 12.0)]
    assert len(crossings) == want.size and len(maxima) == want_max.size
    tol = {"dop853": 1e-12, "rk4": 1.4e-11, "midpoint": 6e-9}[solver.name]
    np.testing.assert_allclose(crossings.t, want, rtol=0, atol=tol)
    np.testing.assert_allclose(maxima.t, want_max, rtol=0, atol=tol)
    # the recorded state is the interpolant's at the root: y = 0 there to the
    # interpolant's own accuracy, and the velocity alternates in sign
    assert np.all(np.abs(crossings.y[:, 0]) < OMEGA * tol)
    assert np.all(np.sign(crossings.y[:, 1])[:-1] == -np.sign(crossings.y[:, 1])[1:])
    assert np.all(maxima.y[:, 0] > 0.999)


def test_terminal_event_ends_the_run_on_its_root():
    system = I.System(oscillator, 2, [OMEGA])
    ts = np.linspace(0.0, 10.0, 101)
    sol = I.solve(system, I.DOP853(rtol=1e-13, atol=1e-13), _osc_y0(), 10.0, saveat=ts,
                  events=[I.Event(position, direction=1, terminal=True)])
    t_up = _zeros(10.0)[1]  # the first upward zero is the second zero
    assert sol.status == TERMINATED and sol.success
    assert sol.t_final == pytest.approx(t_up, rel=0, abs=1e-12)
    assert sol.events[0].t.tolist() == [sol.t_final]
    assert abs(sol.y_final[0]) < 1e-12 and sol.y_final[1] > 0
    assert sol.t[-1] <= sol.t_final < sol.t[-1] + 0.1  # samples stop at the event
    assert "termination event" in sol.message


def test_many_events_grow_the_buffer():
    """A buffer of 64 events is enlarged as needed: 400 zeros of a fast oscillator."""
    system = I.System(oscillator, 2, [50.0])
    sol = I.solve(system, I.RK4(dt=1e-4), [0.0, 50.0], 8.0, events=[I.Event(position)])
    want = np.arange(1, 128) * math.pi / 50.0
    assert len(sol.events[0]) == want.size == 127
    np.testing.assert_allclose(sol.events[0].t, want, rtol=0, atol=1e-9)


def test_event_needs_a_compiled_function():
    with pytest.raises(I.SolverError, match="g must be a numba-compiled function"):
        I.Event(lambda t, y, p: y[0])
    with pytest.raises(I.SolverError, match="direction must be -1, 0 or 1, got 2"):
        I.Event(position, direction=2)


# ------------------------------------------------------------ inputs, systems


def test_inputs_are_added_at_every_stage():
    """y' = -y + u with u = p[0] from the inputs slot: y = u + (y0 - u) e^-t."""
    system = I.System(decay, 1, [2.0], inputs=unit_input)
    assert not system.conservative
    sol = I.solve(system, I.DOP853(rtol=1e-13, atol=1e-13), [0.5], 3.0)
    assert sol.y_final[0] == pytest.approx(2.0 - 1.5 * math.exp(-3.0), rel=0, abs=1e-12)
    with pytest.raises(I.SolverError, match="needs a conservative system"):
        system.require_conservative("an energy drift read as an error")


def test_system_checks_its_arguments():
    with pytest.raises(I.SolverError, match="rhs must be a numba-compiled function"):
        I.System(lambda t, y, p, out: None, 1)
    with pytest.raises(I.SolverError, match=r"n \(the state size\) must be an integer >= 1"):
        I.System(decay, 0)
    with pytest.raises(I.SolverError, match="p must be finite"):
        I.System(decay, 1, [math.nan])
    # a system without jac: the implicit methods take its automatic Jacobian
    # (System.jac_function); the Newton iteration converges to the same step
    # (measured difference 0 to 1 ulp, bound 1e-14)
    auto = I.solve(I.System(decay, 1), I.ImplicitMidpoint(dt=0.1), [1.0], 1.0)
    exact = I.solve(I.System(decay, 1, jac=decay_jac), I.ImplicitMidpoint(dt=0.1), [1.0], 1.0)
    assert auto.success and auto.stats["njev"] >= 1
    assert auto.y_final[0] == pytest.approx(exact.y_final[0], rel=1e-14, abs=0)
    with pytest.raises(I.SolverError, match="output_map is supported by method 'midpoint'"):
        I.solve(I.System(decay, 1), I.RK4(dt=0.1), [1.0], 1.0, output_map=decay)


# ----------------------------------------------------------- solver objects


def test_solvers_validate_themselves_and_carry_their_order():
    assert (I.RK4.order, I.DOP853.order, I.ImplicitMidpoint.order) == (4, 8, 2)
    assert set(I.SOLVERS) == {"rk4", "dop853", "midpoint", "vern9", "gauss4", "gauss6", "gauss8",
                              "taylor"}
    with pytest.raises(I.SolverError, match=r"dt must be > 0 s, got -1\.0"):
        I.RK4(dt=-1.0)
    with pytest.raises(I.SolverError, match=r"rtol must lie in \[2.22e-14, 1\), got 2.0"):
        I.DOP853(rtol=2.0)
    with pytest.raises(I.SolverError, match=r"max_iter must be an integer, got 1\.5"):
        I.ImplicitMidpoint(dt=0.1, max_iter=1.5)
    with pytest.raises(I.SolverError, match="rtol is not used by method 'rk4'"):
        I.make_solver("rk4", dt=0.1, rtol=0.5)
    with pytest.raises(I.SolverError, match="dt is required by method 'midpoint'"):
        I.make_solver("midpoint")
    solver = I.make_solver("dop853", rtol=1e-8, atol=None)
    assert solver == I.DOP853(rtol=1e-8) and solver.atol == 1e-10
    with pytest.raises(AttributeError):
        solver.rtol = 1.0  # type: ignore[misc]


def test_simulate_refuses_an_option_its_method_does_not_use(seed_params):
    """Through the API as through a config: rk4 with rtol is an error, not ignored."""
    from spatial_pendulum.simulation.simulate import simulate

    with pytest.raises(I.SolverError, match="rtol is not used by method 'rk4'"):
        simulate(seed_params, [0, 1, 0, 0], 1.0, method="rk4", dt=0.01, rtol=0.5)
    with pytest.raises(I.SolverError, match="max_steps is not used by method 'rk4'"):
        simulate(seed_params, [0, 1, 0, 0], 1.0, method="rk4", dt=0.01, max_steps=5)


def test_config_solver_keys_are_the_registry_options():
    from spatial_pendulum.io.config import SCHEMA

    options = {k for cls in I.SOLVERS.values() for k in cls.option_names()}
    assert set(SCHEMA["solver"]) == {"method", "t_end", "output_dt"} | options


# ------------------------------------------------------------- chunked stepping


def test_integrator_advances_to_times_and_chunks_change_no_bit():
    system = I.System(lorenz, 3, LORENZ_P)
    one = I.solve(system, I.RK4(dt=1e-3), [1.0, 1.0, 1.0], 2.0,
                  events=[I.Event(velocity)])
    run = I.Integrator(system, I.RK4(dt=1e-3), [1.0, 1.0, 1.0], 2.0,
                       events=[I.Event(velocity)])
    for t_stop in (0.25, 0.2505, 1.0):
        run.advance(t_stop)
        # a fixed-step method stops on its grid, at the last step end <= t_stop
        assert run.t == pytest.approx(math.floor(t_stop / 1e-3 + 1e-9) * 1e-3, rel=0,
                                      abs=1e-15)
    while not run.done:
        run.advance(max_steps=7)
    got = run.solution()
    np.testing.assert_array_equal(got.y_final, one.y_final)
    np.testing.assert_array_equal(got.events[0].t, one.events[0].t)
    assert got.stats == one.stats


def test_dop853_advance_lands_on_the_time_and_set_state_restarts():
    """advance(t) ends DOP853 exactly on t; set_state replaces the state there (what
    re-orthonormalisation of tangent vectors does), and the run goes on from it:
    the result is the exact decay from the new state."""
    system = I.System(decay, 1)
    run = I.Integrator(system, I.DOP853(rtol=1e-13, atol=1e-13), [1.0], 2.0)
    run.advance(0.7)
    assert run.t == 0.7
    # measured relative error 7.5e-15 at rtol = atol = 1e-13, bound 1e-12 (margin ~130x)
    assert run.y[0] == pytest.approx(math.exp(-0.7), rel=1e-12, abs=0)
    run.set_state([3.0])
    run.advance()
    assert run.done and run.t == 2.0
    # measured relative error 1.4e-14, bound 1e-12 (margin ~70x)
    assert run.y[0] == pytest.approx(3.0 * math.exp(-1.3), rel=1e-12, abs=0)


@nb.njit(I.EVENT_SIGNATURE)
def at_one_second(t, y, p):
    return t - 1.0


@pytest.mark.parametrize("solver", [I.RK4(dt=0.1), I.ImplicitMidpoint(dt=0.1),
                                    I.DOP853(rtol=1e-10, atol=1e-10)],
                         ids=["rk4", "midpoint", "dop853"])
def test_terminal_event_on_a_step_end_stops_there(solver):
    """g = t - 1 vanishes exactly at a step end of the fixed-step grid (and, for
    DOP853, where advance(1.0) lands): the run must stop there, not go on."""
    system = I.System(oscillator, 2, [OMEGA], jac=oscillator_jac)
    run = I.Integrator(system, solver, _osc_y0(), 3.0,
                       events=[I.Event(at_one_second, terminal=True)])
    if solver.name == "dop853":
        run.advance(1.0)
    run.advance()
    sol = run.solution()
    assert sol.status == TERMINATED and sol.t_final == 1.0
    assert sol.events[0].t.tolist() == [1.0]
    np.testing.assert_array_equal(sol.events[0].y[0], sol.y_final)


def test_bad_calls_are_refused():
    system = I.System(decay, 1)
    run = I.Integrator(system, I.RK4(dt=0.1), [1.0], 1.0)
    with pytest.raises(I.SolverError, match="max_steps must be >= 1, got 0"):
        run.advance(max_steps=0)
    assert run.t == 0.0  # nothing was stepped
    with pytest.raises(I.SolverError, match="progress must be a function"):
        I.solve(system, I.RK4(dt=0.1), [1.0], 1.0, progress=True)


@nb.njit(I.RHS_SIGNATURE)
def writes_two_of_three(t, y, p, out):
    out[0] = y[1]
    out[1] = -y[0]


def test_a_field_that_leaves_a_component_unwritten_is_refused():
    with pytest.raises(I.SolverError, match="component 2 is NaN"):
        I.solve(I.System(writes_two_of_three, 3), I.RK4(dt=0.1), [1.0, 0.0, 0.0], 1.0)


@nb.njit(I.RHS_SIGNATURE)
def blow_up_linear(t, y, p, out):
    out[0] = 20.0 * y[0]


@nb.njit(I.JAC_SIGNATURE)
def blow_up_linear_jac(t, y, p, J):
    J[0, 0] = 20.0


def test_singular_newton_matrix_is_named():
    """y' = 20 y with h = 0.1: I - (h/2) J = 1 - 1 = 0, a singular Newton matrix
    (the state is finite: the message must not say it became non-finite)."""
    sol = I.solve(I.System(blow_up_linear, 1, jac=blow_up_linear_jac),
                  I.ImplicitMidpoint(dt=0.1), [1.0], 1.0)
    assert sol.status == -6 and "singular" in sol.message
    assert sol.y_final.tolist() == [1.0]


@pytest.mark.parametrize("solver", [I.RK4(dt=1e-3), I.ImplicitMidpoint(dt=1e-3),
                                    I.DOP853(rtol=1e-12, atol=1e-12)],
                         ids=["rk4", "midpoint", "dop853"])
def test_a_window_of_samples_streams_the_same_bits(solver):
    """Samples taken window by window (bounded memory) are the run's samples, bit
    for bit, events included: a full window stops the kernel after the step that
    filled it, and the run goes on from the same state."""
    system = I.System(lorenz, 3, LORENZ_P, jac=lorenz_jac)
    ts = np.linspace(0.0, 2.0, 1001)
    one = I.solve(system, solver, [1.0, 1.0, 1.0], 2.0, saveat=ts, events=[I.Event(velocity)])
    run = I.Integrator(system, solver, [1.0, 1.0, 1.0], 2.0, saveat=ts, window=64,
                       events=[I.Event(velocity)])
    parts_t, parts_y = [], []
    while not run.done or run.pending:
        run.advance(max_steps=50)
        t, y = run.take()
        assert t.size <= 64
        parts_t.append(t)
        parts_y.append(y)
    np.testing.assert_array_equal(np.concatenate(parts_t), one.t)
    np.testing.assert_array_equal(np.concatenate(parts_y), one.y)
    np.testing.assert_array_equal(run.solution().y_final, one.y_final)
    np.testing.assert_array_equal(run.solution().events[0].t, one.events[0].t)


# ------------------------------------------------------- backends (issue 23)


def test_every_solver_declares_its_backend_and_chunk():
    """Each registered class names its family's backend (resolved without a run) and
    its steps per kernel call."""
    from spatial_pendulum.integrate.backends import Backend

    for cls in I.SOLVERS.values():
        assert issubclass(cls.backend(), Backend), cls
        assert type(cls.chunk) is int and cls.chunk >= 1, cls
    assert {cls.name for cls in I.SOLVERS.values() if cls.backend().maps_output} == {
        "midpoint", "gauss4", "gauss6", "gauss8"}
    with pytest.raises(NotImplementedError, match="declares no backend"):
        I.Solver.backend()


def test_the_integration_layer_branches_on_no_solver_class():
    """No isinstance or issubclass against a solver class in integrate/: the
    Integrator is one loop over the backend its solver declares. Only the base
    Solver may be checked (is the argument a solver at all)."""
    import ast
    from pathlib import Path

    from spatial_pendulum.integrate import solvers

    classes = {name for name, v in vars(solvers).items()
               if isinstance(v, type) and issubclass(v, solvers.Solver)} - {"Solver"}
    assert {"RK4", "DOP853", "GaussLegendre", "Taylor", "_FixedStep"} <= classes
    found = []
    for path in sorted(Path(I.__file__).parent.glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) \
                    and node.func.id in ("isinstance", "issubclass") and len(node.args) == 2:
                names = {n.id for n in ast.walk(node.args[1]) if isinstance(n, ast.Name)}
                names |= {n.attr for n in ast.walk(node.args[1]) if isinstance(n, ast.Attribute)}
                if names & classes:
                    found.append(f"{path.name}:{node.lineno}")
    assert found == []


def test_importing_solvers_and_backends_loads_no_kernel():
    """Resolving every solver's backend imports no kernel module: a run loads its
    own solver's kernel when it starts."""
    import json
    import subprocess
    import sys

    code = (
        "import json, sys\n"
        "from spatial_pendulum.integrate import SOLVERS, Integrator\n"
        "[cls.backend() for cls in SOLVERS.values()]\n"
        "kernels = {'rk4', 'dop853', 'verner', 'midpoint', 'gauss'}\n"
        "print(json.dumps(sorted(m.rsplit('.', 1)[1] for m in sys.modules\n"
        "      if m.rsplit('.', 1)[0] == 'spatial_pendulum.integrate'\n"
        "      and m.rsplit('.', 1)[1] in kernels)))\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout.splitlines()[-1]) == []


def test_a_solver_declares_the_backend_that_runs_it():
    """A solver class of this module, unregistered, with its own backend (RK4's,
    counting) and chunk: Integrator calls what the class declares and nothing
    else, and the run has RK4's bits, windowed or not."""
    from dataclasses import dataclass
    from typing import ClassVar

    from spatial_pendulum.integrate.backends import FixedStepExplicit

    calls = []

    class Counted(FixedStepExplicit):
        def _steps(self, run, i0, i1):
            calls.append((i0, i1))
            super()._steps(run, i0, i1)

        def flush(self, run):
            calls.append("flush")
            super().flush(run)

    @dataclass(frozen=True)
    class CountedRK4(I.RK4):
        name: ClassVar[str] = "counted_rk4"
        chunk: ClassVar[int] = 7

        @classmethod
        def backend(cls):
            return Counted

    system = I.System(lorenz, 3, LORENZ_P)
    ts = np.linspace(0.0, 0.1, 301)  # 3 samples a step: a full window leaves some waiting
    one = I.solve(system, I.RK4(dt=1e-3), [1.0, 1.0, 1.0], 0.1, saveat=ts,
                  events=[I.Event(velocity)])
    got = I.solve(system, CountedRK4(dt=1e-3), [1.0, 1.0, 1.0], 0.1, saveat=ts,
                  events=[I.Event(velocity)])
    np.testing.assert_array_equal(got.y, one.y)
    np.testing.assert_array_equal(got.events[0].t, one.events[0].t)
    assert got.stats == one.stats and got.solver.name == "counted_rk4"
    # 100 steps, 7 a call: the class's chunk
    assert calls == [(i, min(i + 7, 100)) for i in range(0, 100, 7)]
    calls.clear()
    run = I.Integrator(system, CountedRK4(dt=1e-3), [1.0, 1.0, 1.0], 0.1, saveat=ts,
                       window=4)
    parts = []
    while not run.done or run.pending:
        run.advance()
        parts.append(run.take()[1])
    np.testing.assert_array_equal(np.concatenate(parts), one.y)
    assert "flush" in calls  # a full window's waiting samples
