"""The kernels themselves: DOP853's written-out stage sums against loops over SciPy's
independent copy of the tableau (``scipy.integrate._ivp.dop853_coefficients``, bit
for bit; tests/test_tableau.py pins the package's tableau to it and checks its order
conditions), the initial step inside the first chunk, the paired invariant
evaluation, and compiled functions passed by address."""

import numba
import numpy as np
import pytest
from scipy.integrate._ivp import dop853_coefficients as SC

import kernel_calls as KC
from helpers import SEED_Y0
from spatial_pendulum.integrate import _dop853_tableau as T
from spatial_pendulum.integrate import dop853 as D
from spatial_pendulum.integrate import dop853_codegen as G
from spatial_pendulum.integrate import evaluate as EV
from spatial_pendulum.integrate import signatures as S
from spatial_pendulum.model.compiled import Model, energy, p_theta

Y_ASYM = np.array([0.3, 1.1, 0.8, -1.5])
#: Tolerances so loose that every trial step is accepted: the step is the one given.
LOOSE = {"rtol": 0.5, "atol": 1e6}


def test_generated_regions_are_up_to_date():
    """The sums in dop853.py are exactly what the generator writes from the tableau."""
    text = G.TARGET.read_text()
    assert G.generate(text) == text, f"run: {G.COMMAND}"


def test_generator_refuses_a_file_without_its_regions():
    with pytest.raises(ValueError, match="generated regions"):
        G.generate("def dop853_chunk():\n    pass\n")


def test_generator_refuses_a_stage_that_feeds_no_later_sum(monkeypatch):
    """Leaving out zero terms is only safe while a non-finite stage still reaches the
    step (generator docstring): cut stage 1's only use and the generator must stop."""
    A = T.A.copy()
    A[2, 1] = 0.0  # K[1] is used by stage 2 only (B, E3, E5 are 0 there)
    monkeypatch.setattr(T, "A", A)
    with pytest.raises(ValueError, match="stage 1 feeds no later sum"):
        G.check_tableau()


def _rows():
    return ([(f"A[{s}]", SC.A[s, :s]) for s in range(1, T.N_STAGES_EXTENDED)]
            + [("B", SC.B), ("E5", SC.E5), ("E3", SC.E3)]
            + [(f"D[{m}]", row) for m, row in enumerate(SC.D)])


@pytest.mark.parametrize(("name", "coef"), _rows(), ids=[n for n, _ in _rows()])
def test_written_out_sum_is_the_tableau_loop_bit_for_bit(name, coef, rng):
    """Each generated sum, evaluated on random stages (magnitudes over 12 decades, both
    signs), equals ``acc = 0; acc += c[r] * K[r]`` over the tableau row exactly: the
    literals read back as the tableau's doubles, the order is kept, and a left-out
    zero term adds a signed zero, which changes no non-zero sum."""
    expr = G.sum_expression(coef)
    for _ in range(200):
        stages = rng.normal(size=(coef.size, 1)) * 10.0 ** rng.uniform(-6, 6, (coef.size, 1))
        got = eval(expr, {"K": stages, "j": 0})  # the generator's own text
        acc = 0.0
        for r in range(coef.size):
            acc += float(coef[r]) * float(stages[r, 0])
        assert got == acc


def _loop_step(rhs, p, t, y, f, hh, t_sample):
    """One DOP853 step of size hh written with the tableau loops, in the kernel's order
    of operations (the kernel's code before the sums were written out): the new
    state and the dense-output value at t_sample."""
    ns, ne = T.N_STAGES, T.N_STAGES_EXTENDED
    Ks = np.zeros((ne, 4))
    Ks[0] = f
    ytmp = np.empty(4)

    def stage(s):
        for j in range(4):
            acc = 0.0
            for r in range(s):
                acc += SC.A[s, r] * Ks[r, j]
            ytmp[j] = y[j] + hh * acc
        rhs(t + SC.C[s] * hh, ytmp, p, Ks[s])

    for s in range(1, ns):
        stage(s)
    y_new = np.empty(4)
    for j in range(4):
        acc = 0.0
        for r in range(ns):
            acc += SC.B[r] * Ks[r, j]
        y_new[j] = y[j] + hh * acc
    f_new = np.empty(4)
    rhs(t + hh, y_new, p, f_new)
    Ks[ns] = f_new
    for s in range(ns + 1, ne):
        stage(s)
    F = np.empty((7, 4))
    for j in range(4):
        dy = y_new[j] - y[j]
        F[0, j] = dy
        F[1, j] = hh * f[j] - dy
        F[2, j] = 2.0 * dy - hh * (f_new[j] + f[j])
        for m in range(4):
            acc = 0.0
            for r in range(ne):
                acc += SC.D[m, r] * Ks[r, j]
            F[3 + m, j] = hh * acc
    x = (t_sample - t) / hh
    y_sample = np.empty(4)
    for j in range(4):
        v = 0.0
        for i in range(7):
            v += F[6 - i, j]
            v *= x if i % 2 == 0 else 1.0 - x
        y_sample[j] = v + y[j]
    return y_new, y_sample


@pytest.mark.parametrize("case", ["seed", "asym"])
def test_dop853_step_equals_the_tableau_loops_bit_for_bit(case, seed_params, asym_params):
    """The kernel's step and dense output against the same step written with loops
    over the tableau, evaluated by Python with the same compiled right-hand side:
    double arithmetic in the same order gives the same bits (measured: identical;
    simulate's output before and after the sums were written out is identical too)."""
    params, y0 = (seed_params, np.array(SEED_Y0)) if case == "seed" else (asym_params, Y_ASYM)
    model = Model(params)
    p = model.p
    f = np.empty(4)
    model.rhs(0.0, y0, p, f)
    t, h = 0.25, 0.03
    hh = (t + h) - t  # the kernel steps to t + h and takes the step actually made
    t_sample = t + 0.37 * hh
    want_y, want_sample = _loop_step(model.rhs, p, t, y0, f, hh, t_sample)

    y, f1 = y0.copy(), f.copy()
    y_out = np.empty((1, 4))
    info = KC.new_info()
    tstate = np.zeros(2)
    KC.dop853_chunk(model.rhs, y, f1, p, t, h, 1.0, LOOSE["rtol"], LOOSE["atol"], 1,
                   np.array([t_sample]), y_out, 0, info, tstate)
    assert info[1] == 1 and info[3] == 0 and tstate[0] == t + h  # the step given
    np.testing.assert_array_equal(y, want_y)
    np.testing.assert_array_equal(y_out[0], want_sample)
    assert info[2] == T.N_STAGES + 3  # 12 stages, 3 more for the dense output


def _chunk(rhs, model, h, t_end=3.0, rtol=1e-10):
    p = model.p
    y = Y_ASYM.copy()
    f = np.empty(4)
    model.rhs(0.0, y, p, f)
    grid = np.linspace(0.0, t_end, 31)
    y_out = np.empty((grid.size, 4))
    info = KC.new_info()
    tstate = np.zeros(2)
    h_next = KC.dop853_chunk(rhs, y, f, p, 0.0, h, t_end, rtol, rtol, 10**6, grid, y_out, 0,
                            info, tstate)
    return y_out, info, h_next


def test_chunk_with_h_zero_starts_with_the_initial_step(asym_params):
    """h <= 0 makes the chunk choose dop853_initial_step itself (one rhs evaluation
    more), the same run as choosing it first in a separate call."""
    model = Model(asym_params)
    p = model.p
    f = np.empty(4)
    model.rhs(0.0, Y_ASYM, p, f)
    h0 = D.dop853_initial_step(model.rhs, 0.0, Y_ASYM.copy(), f, p, 3.0, 1e-10, 1e-10)
    assert h0 > 0
    want, info_want, h_want = _chunk(model.rhs, model, h0)
    for h in (0.0, -1.0):
        got, info, h_next = _chunk(model.rhs, model, h)
        np.testing.assert_array_equal(got, want)
        assert h_next == h_want
        assert info[1] == info_want[1] > 100  # a real run: hundreds of steps
        assert info[2] == info_want[2] + 1  # the initial step's one evaluation


def test_evaluate_pair_is_two_evaluate_scalar_calls(asym_params, rng):
    model = Model(asym_params)
    p = model.p
    Y = np.ascontiguousarray(rng.uniform(-3, 3, size=(50, 4)))
    E, P = np.empty(50), np.empty(50)
    EV.evaluate_pair(energy, p_theta, Y, p, E, P)
    E1, P1 = np.empty(50), np.empty(50)
    EV.evaluate_scalar(energy, Y, p, E1)
    EV.evaluate_scalar(p_theta, Y, p, P1)
    np.testing.assert_array_equal(E, E1)
    np.testing.assert_array_equal(P, P1)
    assert E[7] == model.energy(Y[7]) and P[7] == model.p_theta(Y[7])


def test_addressed_function_is_one_object_of_the_kernels_type(seed_params):
    model = Model(seed_params)
    a = S.addressed(model.rhs, S.RHS_SIGNATURE)
    assert S.addressed(model.rhs, S.RHS_SIGNATURE) is a
    assert numba.typeof(a) == S.RHS_TYPE
    assert numba.typeof(S.addressed(energy, S.SCALAR_SIGNATURE)) == S.SCALAR_TYPE
    out = np.empty(4)
    a(0.0, np.array(SEED_Y0), model.p, out)  # callable from Python too
    np.testing.assert_array_equal(out, model.acceleration(SEED_Y0))


def test_kernels_give_the_same_bits_with_a_function_passed_by_address(asym_params, rng):
    """Through its address the kernel calls numba's C wrapper of the same compiled
    function: the same arithmetic, so the same results."""
    model = Model(asym_params)
    want, info_want, _ = _chunk(model.rhs, model, 0.0)
    got, info, _ = _chunk(S.addressed(model.rhs, S.RHS_SIGNATURE), model, 0.0)
    np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(info, info_want)

    Y = np.ascontiguousarray(rng.uniform(-3, 3, size=(20, 4)))
    E, P, E1, P1 = (np.empty(20) for _ in range(4))
    EV.evaluate_pair(energy, p_theta, Y, model.p, E, P)
    EV.evaluate_pair(S.addressed(energy, S.SCALAR_SIGNATURE),
                    S.addressed(p_theta, S.SCALAR_SIGNATURE), Y, model.p, E1, P1)
    np.testing.assert_array_equal(E1, E)
    np.testing.assert_array_equal(P1, P)
