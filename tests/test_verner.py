"""Vern9, Verner's 9(8) pair with its interpolant of order 9.

The tableau is pinned to its source (the exact rationals, with sqrt(6), and the
40-digit decimals of OrdinaryDiffEq.jl's ``verner_tableaus.jl``, Verner's published
coefficients) and checked against every order condition (all rooted trees, generated
here) in 50-digit arithmetic. The kernel: the fitted order on an exact solution,
SciPy's DOP853 on Lorenz, the seed's exact reference at rtol 1e-15, events and samples
on the interpolant, the step-size controller, bad options."""

import math

import mpmath
import numba as nb
import numpy as np
import pytest
from scipy.integrate import solve_ivp

import kernel_calls as KC
from helpers import SEED
from spatial_pendulum import integrate as I
from spatial_pendulum.integrate import _verner_tableau as T
from spatial_pendulum.integrate import verner, verner_codegen
from spatial_pendulum.integrate.signatures import MAX_STEPS, TERMINATED
from spatial_pendulum.integrate.system import _no_events

mpmath.mp.dps = 50
SQRT6 = mpmath.sqrt(6)


@pytest.fixture(autouse=True)
def _fifty_digits():
    """Every test here works in 50 digits, whatever precision another test module
    left in mpmath's global context (the suite runs them in one process)."""
    with mpmath.workdps(50):
        yield


# ------------------------------------------------------------------ the tableau


def _mp(table, key):
    return mpmath.mpf(table[key])


#: Entries of the source, exactly as it writes them: (table, key, value).
PINNED = [
    (T.C_STR, 1, mpmath.mpf(1731) / 50000),  # c1 = 1731 // 50000
    (T.C_STR, 11, mpmath.mpf(1427971650951258372) / 2166662646162554701),  # c11
    (T.A_STR, (3, 0), mpmath.mpf(22890147) / 430480000 - mpmath.mpf(2950617) / 430480000
     * SQRT6),  # a0401
    (T.A_STR, (4, 3), mpmath.mpf(1873698362223295443) / 513126355505556250
     + mpmath.mpf(528258592225556973) / 513126355505556250 * SQRT6),  # a0504
    (T.B_STR, 12, mpmath.mpf(6053037282142306509795911286909179687500000000)
     / 103899257350518063455290077573775162739725126989),  # b13
    (T.B_STR, 14, mpmath.mpf(2585449557665268951371699596493957)
     / 84574345160764140163208606048427531),  # b15
    (T.E_STR, 15, -mpmath.mpf(1839190071060649887127895100784)
     / 38045139523510634351420875415397),  # btilde16
    (T.C_STR, 17, mpmath.mpf(".7404185470631561083004100761798676215811")),  # c18
    (T.A_STR, (25, 20), mpmath.mpf(".1111878504898917877407531966545730451506e-1")),  # a2621
    (T.R_STR, (0, 2), mpmath.mpf("-28.33048870061739823290767301658881994700")),  # r012
    (T.R_STR, (25, 9), mpmath.mpf("-782.8483098245396412116558219612402319811")),  # r269
]


@pytest.mark.parametrize(("table", "key", "value"), PINNED)
def test_tableau_entries_are_the_sources(table, key, value):
    """45 digits written for the exact values: equal to 1e-40 relative (the
    40-digit decimals of the interpolant's stages are written as given)."""
    assert abs(_mp(table, key) - value) <= 1e-40 * abs(value)


def test_float_arrays_are_the_strings_rounded():
    A = np.zeros_like(T.A)
    for (i, j), s in T.A_STR.items():
        A[i, j] = float(s)
    np.testing.assert_array_equal(A, T.A)
    np.testing.assert_array_equal([float(T.B_STR.get(i, 0)) for i in range(26)], T.B)
    np.testing.assert_array_equal([float(T.E_STR.get(i, 0)) for i in range(26)], T.E)
    assert T.R[25, 8] == float(T.R_STR[(25, 9)])


def _grow(tree):
    """Every tree made from ``tree`` by one more leaf (children as sorted tuples)."""
    out = {tuple(sorted((*tree, ())))}
    for i, child in enumerate(tree):
        for g in _grow(child):
            out.add(tuple(sorted((*tree[:i], g, *tree[i + 1:]))))
    return out


def rooted_trees(max_order):
    """All rooted trees up to ``max_order``, by order: lists of canonical tuples."""
    by_order = {1: [()]}
    for n in range(2, max_order + 1):
        by_order[n] = sorted({g for t in by_order[n - 1] for g in _grow(t)})
    return by_order


def _order(tree):
    return 1 + sum(_order(c) for c in tree)


def _gamma(tree):
    return _order(tree) * math.prod(_gamma(c) for c in tree)


def _mp_tableau(stages):
    A = [[mpmath.mpf(0)] * stages for _ in range(stages)]
    for (i, j), s in T.A_STR.items():
        if i < stages:
            A[i][j] = mpmath.mpf(s)
    return A


def _weights(A, trees):
    """The stage vector of every tree: g(leaf) = 1, g([t1..tk]) = prod_i A g(ti)."""
    s = len(A)
    rows = [[(j, a) for j, a in enumerate(r) if a] for r in A]
    memo = {(): [mpmath.mpf(1)] * s}

    def g(tree):
        if tree not in memo:
            v = [mpmath.mpf(1)] * s
            for c in tree:
                gc = g(c)
                v = [v[i] * mpmath.fsum(a * gc[j] for j, a in rows[i]) for i in range(s)]
            memo[tree] = v
        return memo[tree]

    return {t: g(t) for t in trees}


TREES = rooted_trees(9)


def test_the_tree_generator_counts_the_rooted_trees():
    """OEIS A000081: 1, 1, 2, 4, 9, 20, 48, 115, 286."""
    assert [len(TREES[n]) for n in range(1, 10)] == [1, 1, 2, 4, 9, 20, 48, 115, 286]


def test_order_conditions_of_the_pair_and_the_interpolant():
    """b of order 9 (all 719 trees up to order 9), b - e of order exactly 8 (all
    200 trees up to order 8, and not order 9), the interpolant's weights b(x) of
    order 9 at x = 0.37 and 0.81 (all trees up to 9 on its 26 stages), and
    b(1) = b. Coefficients of 40 to 45 digits times weights up to ~1e4: residuals
    ~1e-35; bound 1e-28. A failing condition is O(1e-3) or larger."""
    all_trees = [t for n in range(1, 10) for t in TREES[n]]
    A = _mp_tableau(26)
    # c = A 1 (the row sums), as every stage of Verner's pair
    for i in range(26):
        assert abs(mpmath.fsum(A[i]) - mpmath.mpf(T.C_STR.get(i, 0))) < 1e-38
    W = _weights(A, all_trees)
    b = [mpmath.mpf(T.B_STR.get(i, 0)) for i in range(26)]
    bhat = [b[i] - mpmath.mpf(T.E_STR.get(i, 0)) for i in range(26)]

    def residual(weights, tree, x=1):
        return abs(mpmath.fsum(w * gi for w, gi in zip(weights, W[tree], strict=True))
                   - mpmath.mpf(x) ** _order(tree) / _gamma(tree))

    assert max(residual(b, t) for t in all_trees) < 1e-28
    assert max(residual(bhat, t) for t in all_trees if _order(t) <= 8) < 1e-28
    assert max(residual(bhat, t) for t in TREES[9]) > 1e-6  # the embedded is of order 8
    for x in (mpmath.mpf("0.37"), mpmath.mpf("0.81")):
        bx = [mpmath.fsum(mpmath.mpf(T.R_STR.get((i, m), 0)) * x ** m for m in range(1, 10))
              for i in range(26)]
        assert max(residual(bx, t, x) for t in all_trees) < 1e-28
    b1 = [mpmath.fsum(mpmath.mpf(T.R_STR.get((i, m), 0)) for m in range(1, 10))
          for i in range(26)]
    assert max(abs(u - v) for u, v in zip(b1, b, strict=True)) < 1e-35


def test_chebyshev_form_is_the_interpolant():
    """CHEB (what the kernel evaluates) equals R's monomials at 7 points of [0, 1] to
    45 digits of coefficients of ~1e4 (bound 1e-38), and its coefficients are O(1)."""
    for x in map(mpmath.mpf, ("0", "0.1", "0.37", "0.5", "0.81", "0.99", "1")):
        s = 2 * x - 1
        for i in range(26):
            mono = mpmath.fsum(mpmath.mpf(T.R_STR.get((i, m), 0)) * x ** m
                               for m in range(1, 10))
            cheb = mpmath.fsum(mpmath.mpf(T.CHEB_STR.get((i, k), 0)) * mpmath.chebyt(k, s)
                               for k in range(10))
            assert abs(mono - cheb) < 1e-38
    assert np.abs(T.CHEB).max() < 0.5


def test_generated_stage_sums_are_current():
    assert verner_codegen.main(["--check"]) == 0


# ------------------------------------------------------------------ the kernel


@nb.njit(I.RHS_SIGNATURE)
def kepler(t, y, p, out):
    """The Kepler problem, mu = 1: (x, y, vx, vy)."""
    r3 = (y[0] * y[0] + y[1] * y[1]) ** 1.5
    out[0] = y[2]
    out[1] = y[3]
    out[2] = -y[0] / r3
    out[3] = -y[1] / r3


ECC = 0.5
#: Pericentre of the orbit of eccentricity ECC and semi-major axis 1: period 2 pi.
KEPLER_Y0 = (1.0 - ECC, 0.0, 0.0, math.sqrt((1.0 + ECC) / (1.0 - ECC)))


def _fixed_steps(n_steps, t_end=2 * math.pi):
    """n_steps equal Vern9 steps of the Kepler problem (the kernel called step by
    step with a bound at each step's end and a tolerance no step can fail)."""
    y = np.array(KEPLER_Y0)
    f = np.empty(4)
    kepler(0.0, y, np.zeros(1), f)
    h = t_end / n_steps
    info = KC.new_info()
    tstate = np.zeros(2)
    for i in range(n_steps):  # a step of 2h cut at the bound (i + 1) h
        bound = (i + 1) * h if i < n_steps - 1 else t_end
        verner.vern9_chunk(kepler, _no_events, y, f, np.zeros(1), tstate[0], 2 * h, bound,
                           0.5, 1e300, 1, np.zeros(0), np.empty((0, 4)), 0, info, tstate,
                           *KC.no_events(4), np.zeros((verner.DENSE_ROWS, 4)), np.zeros(5))
        assert info[0] == 0 and tstate[0] == bound
    assert info[1] == n_steps and info[2] == 16 * n_steps  # 15 stages and f(t + h, y_new)
    return y


def test_fitted_order_is_nine():
    """One period of the Kepler orbit of eccentricity 0.5 (exact: back at the
    pericentre) with 40 .. 100 equal steps: errors 1e-7 .. 2e-11, far above rounding;
    least-squares slope of log(error) over log(h) measured 9.45 (local slopes 9.40 ..
    9.53, the order 9 approached from above). Bounds 8.7 .. 10."""
    ns = np.array([40, 50, 60, 80, 100])
    errors = np.array([np.abs(_fixed_steps(n) - KEPLER_Y0).max() for n in ns])
    assert np.all(errors > 1e-12)
    slope = np.polyfit(np.log(1.0 / ns), np.log(errors), 1)[0]
    assert 8.7 < slope < 10.0, (slope, errors)


LORENZ_P = (10.0, 28.0, 8.0 / 3.0)


@nb.njit(I.RHS_SIGNATURE)
def lorenz(t, y, p, out):
    out[0] = p[0] * (y[1] - y[0])
    out[1] = y[0] * (p[1] - y[2]) - y[1]
    out[2] = y[0] * y[1] - p[2] * y[2]


def _lorenz_py(t, y):
    s, r, b = LORENZ_P
    return [s * (y[1] - y[0]), y[0] * (r - y[2]) - y[1], y[0] * y[1] - b * y[2]]


def test_lorenz_against_scipy_dop853():
    """Two different methods at rtol = atol = 1e-13 over 2 s (samples on Vern9's
    interpolant), |y| ~ 20 and the flow amplifying by e^(0.9 t) ~ 6: measured
    difference 5.8e-12, SciPy's own error (6.1e-12 against SciPy at rtol 2.3e-14,
    where Vern9 is within 1.1e-12). Bounds: 2e-11 against SciPy at 1e-13 (3.4x), and
    Vern9 the closer of the two to the tighter run."""
    ts = np.linspace(0.0, 2.0, 21)
    ref = solve_ivp(_lorenz_py, (0.0, 2.0), [1.0, 1.0, 1.0], method="DOP853", rtol=1e-13,
                    atol=1e-13, t_eval=ts)
    sol = I.solve(I.System(lorenz, 3, LORENZ_P), I.Vern9(rtol=1e-13, atol=1e-13),
                  [1.0, 1.0, 1.0], 2.0, saveat=ts)
    assert sol.success and sol.y.shape == (21, 3)
    np.testing.assert_allclose(sol.y, ref.y.T, rtol=0, atol=2e-11)
    tight = solve_ivp(_lorenz_py, (0.0, 2.0), [1.0, 1.0, 1.0], method="DOP853",
                      rtol=2.3e-14, atol=1e-16, t_eval=ts)
    assert np.abs(sol.y - tight.y.T).max() < np.abs(ref.y - tight.y).max()


def test_seed_case_to_1e13_at_rtol_1e15():
    """The seed's case over 10 s against the exact reference (analysis.exact), in the
    accuracy study's measure (angles, rates / omega) and by name through simulate:
    measured 1.2e-14 (benchmarks/precision.py); bound 1e-13 (angles ~1 rad)."""
    from spatial_pendulum.analysis.exact import orbit
    from spatial_pendulum.model.compiled import Model
    from spatial_pendulum.simulation.simulate import simulate

    model = Model(SEED.params)
    y0 = np.array(SEED.y0, dtype=float)
    o = orbit(model, y0)
    ref = o.state(10.0)[0]
    omega = 2 * math.pi / o.period
    run = simulate(model, y0, 10.0, method="vern9", rtol=1e-15, atol=1e-15, t_eval=[10.0])
    assert run.success
    d = np.abs(run.y[-1] - ref)
    assert max(d[0], d[1], d[2] / omega, d[3] / omega) <= 1e-13, d


OMEGA = 1.7
PHASE = 0.4  # y = sin(OMEGA t + PHASE)


@nb.njit(I.RHS_SIGNATURE)
def oscillator(t, y, p, out):
    out[0] = y[1]
    out[1] = -p[0] * p[0] * y[0]


@nb.njit(I.EVENT_SIGNATURE)
def position(t, y, p):
    return y[0]


@nb.njit(I.EVENT_SIGNATURE)
def velocity(t, y, p):
    return y[1]


def _osc_y0():
    return [math.sin(PHASE), OMEGA * math.cos(PHASE)]


def test_events_and_samples_on_the_interpolant():
    """Zeros of y and maxima (y' = 0 downward) over 12 s at rtol 1e-13 against the
    exact times, and 241 samples against the exact solution: the interpolant of
    order 9 in Chebyshev form is as accurate as the steps (measured: event times
    1.8e-15, samples 3.9e-14 in y and 6.1e-14 in y', the step ends 3.6e-14; the
    monomial form lost 1.2e-12). Bounds: 1e-13 for the times and y at the roots,
    4e-13 for the samples (~7x)."""
    system = I.System(oscillator, 2, [OMEGA])
    ts = np.linspace(0.0, 12.0, 241)
    sol = I.solve(system, I.Vern9(rtol=1e-13, atol=1e-13), _osc_y0(), 12.0, saveat=ts,
                  events=[I.Event(position), I.Event(velocity, direction=-1)])
    crossings, maxima = sol.events
    k = np.arange(1, 100)
    want = (k * math.pi - PHASE) / OMEGA
    want = want[(want > 0) & (want <= 12.0)]
    want_max = (np.arange(0, 10) * 2 * math.pi + math.pi / 2 - PHASE) / OMEGA
    want_max = want_max[(want_max > 0) & (want_max <= 12.0)]
    assert len(crossings) == want.size and len(maxima) == want_max.size
    np.testing.assert_allclose(crossings.t, want, rtol=0, atol=1e-13)
    np.testing.assert_allclose(maxima.t, want_max, rtol=0, atol=1e-13)
    assert np.all(np.abs(crossings.y[:, 0]) < 1e-13)
    exact = np.sin(OMEGA * ts + PHASE)
    np.testing.assert_allclose(sol.y[:, 0], exact, rtol=0, atol=4e-13)
    np.testing.assert_allclose(sol.y[:, 1], OMEGA * np.cos(OMEGA * ts + PHASE), rtol=0,
                               atol=4e-13)


def test_terminal_event_ends_the_run_on_its_root():
    system = I.System(oscillator, 2, [OMEGA])
    sol = I.solve(system, I.Vern9(rtol=1e-13, atol=1e-13), _osc_y0(), 10.0,
                  saveat=np.linspace(0.0, 10.0, 101),
                  events=[I.Event(position, direction=1, terminal=True)])
    t_up = (2 * math.pi - PHASE) / OMEGA  # the first upward zero
    assert sol.status == TERMINATED
    assert sol.t_final == pytest.approx(t_up, rel=0, abs=1e-12)
    assert abs(sol.y_final[0]) < 1e-12 and sol.y_final[1] > 0
    assert sol.t[-1] <= sol.t_final


def test_a_window_of_samples_streams_the_same_bits():
    system = I.System(lorenz, 3, LORENZ_P)
    ts = np.linspace(0.0, 2.0, 1001)
    solver = I.Vern9(rtol=1e-12, atol=1e-12)
    one = I.solve(system, solver, [1.0, 1.0, 1.0], 2.0, saveat=ts)
    run = I.Integrator(system, solver, [1.0, 1.0, 1.0], 2.0, saveat=ts, window=64)
    parts = []
    while not run.done or run.pending:
        run.advance(max_steps=50)
        parts.append(run.take()[1])
    np.testing.assert_array_equal(np.concatenate(parts), one.y)


def test_max_steps_stops_the_run():
    sol = I.solve(I.System(lorenz, 3, LORENZ_P), I.Vern9(rtol=1e-12, max_steps=3),
                  [1.0, 1.0, 1.0], 2.0)
    assert sol.status == MAX_STEPS and sol.stats["nsteps"] == 3


def test_bad_options_are_one_line_errors():
    with pytest.raises(I.SolverError, match=r"^rtol must lie in \[1e-15, 1\), got 1e-16$"):
        I.Vern9(rtol=1e-16)
    with pytest.raises(I.SolverError, match=r"^atol must be > 0, got 0\.0$"):
        I.Vern9(atol=0.0)
    with pytest.raises(I.SolverError, match=r"^max_steps must be >= 1, got 0$"):
        I.Vern9(max_steps=0)
    with pytest.raises(I.SolverError, match=r"^rtol must be a real number, got 'x'$"):
        I.Vern9(rtol="x")
    with pytest.raises(I.SolverError, match="^dt is not used by method 'vern9' "
                       r"\(it chooses its steps\); its options are rtol, atol, max_steps$"):
        I.make_solver("vern9", dt=0.1)
    assert I.make_solver("vern9", rtol=1e-15) == I.Vern9(rtol=1e-15, atol=1e-10)
    assert I.SOLVERS["vern9"] is I.Vern9 and I.Vern9.order == 9


def test_config_takes_vern9_by_name():
    from spatial_pendulum.errors import ConfigError
    from spatial_pendulum.io.cases import PAPER_CASE
    from spatial_pendulum.io.config import from_dict

    def case(**solver):
        data = {section: dict(keys) for section, keys in PAPER_CASE.items()}
        data["solver"] = {"method": "vern9", "t_end": 1.0, **solver}
        return from_dict(data)

    cfg = case(rtol=1e-15, atol=1e-15)
    assert cfg.simulate_kwargs()["method"] == "vern9"
    with pytest.raises(ConfigError) as err:
        case(rtol=1e-16)
    assert "\n" not in str(err.value) and "rtol must lie in [1e-15, 1)" in str(err.value)


# ------------------------------------------------------------------ the controller


def _kepler_np(y):
    r3 = (y[0] * y[0] + y[1] * y[1]) ** 1.5
    return np.array([y[2], y[3], -y[0] / r3, -y[1] / r3])


def _trial(y, hh, tol):
    """One Vern9 trial step in numpy from the tableau (pinned above): the 9th-order
    solution and the module's err, the RMS of h sum E K over tol + tol max(|y|, |y_new|)."""
    K = np.zeros((T.N_STAGES, y.size))
    K[0] = _kepler_np(y)
    for s in range(1, T.N_STAGES):
        K[s] = _kepler_np(y + hh * (T.A[s, :s] @ K[:s]))
    y_new = y + hh * (T.B[:T.N_STAGES] @ K)
    scale = tol + tol * np.maximum(np.abs(y), np.abs(y_new))
    return y_new, math.sqrt(np.mean((hh * (T.E[:T.N_STAGES] @ K) / scale) ** 2))


def test_step_sequence_follows_the_predictive_controller():
    """The steps the kernel takes and proposes are those of the controller stated in
    the module docstring, recomputed here trial by trial from the tableau: a
    rejected trial retried with h max(0.2, q), q = 0.85 err^(-1/9); after an
    accepted step h_n * min(10, max(0.2, min(q, q (h_n / h_{n-1})
    (max(0.01, err_{n-1}) / err_n)^(1/9)))), never more than h_n after a rejection.
    Two periods of the Kepler orbit of eccentricity 0.9 at tol 1e-6, one step per
    call (the memory of the last step kept between calls in the dense-output array).
    The kernel's err and this one differ by their rounding (sums of stages up to
    |f| = 100 with coefficients ~2.6, cancelling to err * tol): measured 7.4e-9
    relative in the proposed steps; bound rtol 1e-6. The run has 46 steps and 7
    rejected trials; in 18 steps the prediction shortens the step by more than
    1e-3 relative, so that the elementary controller (q alone) would fail here:
    checked as at least 3 rejections and 10 predicted steps."""
    tol, t_end = 1e-6, 4 * math.pi
    e = 0.9
    y = np.array([1.0 - e, 0.0, 0.0, math.sqrt((1.0 + e) / (1.0 - e))])
    f = _kepler_np(y)
    dense, tstate, info = np.zeros((verner.DENSE_ROWS, 4)), np.zeros(2), KC.new_info()
    h_prop, h_acc, e_acc = 1e-2, 0.0, 0.0
    rejections = predicted = steps = 0
    while tstate[0] < t_end:
        t_b, y_b = float(tstate[0]), y.copy()
        h_ret = verner.vern9_chunk(kepler, _no_events, y, f, np.zeros(1), t_b, h_prop, t_end,
                                   tol, tol, 1, np.zeros(0), np.empty((0, 4)), 0, info, tstate,
                                   *KC.no_events(4), dense, np.zeros(5))
        assert info[0] == 0
        h_try, rejected = h_prop, False
        while True:  # the trials of this call, recomputed
            hh = min(t_b + h_try, t_end) - t_b
            err = _trial(y_b, hh, tol)[1]
            if err < 1.0:
                break
            h_try, rejected = hh * max(0.2, 0.85 * err ** (-1 / 9)), True
            rejections += 1
        q = 0.85 * err ** (-1 / 9)
        factor = q
        if h_acc > 0.0:
            factor = min(q, q * (hh / h_acc) * (e_acc / err) ** (1 / 9))
            predicted += abs(factor / q - 1.0) > 1e-3
        factor = min(10.0, max(0.2, factor))
        if rejected:
            factor = min(1.0, factor)
        assert int(info[3]) == rejections
        np.testing.assert_allclose(tstate[0] - t_b, hh, rtol=1e-6, atol=0)
        np.testing.assert_allclose(h_ret, hh * factor, rtol=1e-6, atol=0)
        np.testing.assert_allclose(y, _trial(y_b, tstate[0] - t_b, tol)[0], rtol=0,
                                   atol=1e-12)  # the step itself
        h_prop, h_acc, e_acc = h_ret, float(tstate[0]) - t_b, max(0.01, err)
        steps += 1
    assert info[1] == steps and rejections >= 3 and predicted >= 10, (
        steps, rejections, predicted)
