"""The DOP853 tableau pinned to an independent copy and to its order conditions.

* Pinned: every array of ``spatial_pendulum.integrate._dop853_tableau`` (A, B, C, E3,
  E5, D and the stage counts) equals SciPy's transcription of Hairer's Fortran code,
  ``scipy.integrate._ivp.dop853_coefficients``, to the bit. A coefficient off in any
  decimal fails here, whatever the kernels do with it.
* Order conditions, from the rooted trees (Butcher; Hairer, Norsett & Wanner I,
  Sec. II.2): sum_i b_i Phi_i(t) = 1 / gamma(t) for every tree t of order <= p.
  B has order 8 (all 200 trees up to 8 nodes; some tree of order 9 fails), the
  embedded weights B - E5 order 5 and B - E3 order 3 (over the 13 stages of the
  step with its last, FSAL, stage), each failing at the next order: the residuals
  are rounding (measured <= 3.2e-14 for order 8) where they should vanish and
  >= 1e-3 where they should not.
"""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest
from scipy.integrate._ivp import dop853_coefficients as SCIPY

from spatial_pendulum.integrate import _dop853_tableau as T

#: Rounding of sums of ~12 products of O(1..30) coefficients: measured residuals
#: <= 3.2e-14 up to order 8; 1e-12 is 30x that, while a coefficient wrong in its
#: 7th significant digit leaves residuals ~1e-7.
ORDER_ATOL = 1e-12


@pytest.mark.parametrize("name", ["A", "B", "C", "E3", "E5", "D"])
def test_dop853_tableau_is_scipys_to_the_bit(name):
    ours, theirs = getattr(T, name), getattr(SCIPY, name)
    assert ours.shape == theirs.shape and ours.dtype == theirs.dtype == np.float64
    np.testing.assert_array_equal(ours, theirs)


def test_dop853_stage_counts_are_scipys():
    assert (T.N_STAGES, T.N_STAGES_EXTENDED, T.INTERPOLATOR_POWER) == (
        SCIPY.N_STAGES, SCIPY.N_STAGES_EXTENDED, SCIPY.INTERPOLATOR_POWER) == (12, 16, 7)


@cache
def rooted_trees(n: int) -> tuple[tuple, ...]:
    """The rooted trees with n nodes, each a sorted tuple of (size, subtree) children."""
    if n == 1:
        return ((),)

    def forests(rem, smallest):
        if rem == 0:
            yield ()
            return
        for k in range(1, rem + 1):
            for t in rooted_trees(k):
                if smallest is not None and (k, t) < smallest:
                    continue
                for rest in forests(rem - k, (k, t)):
                    yield ((k, t), *rest)

    return tuple(sorted({tuple(sorted(f)) for f in forests(n - 1, None)}))


def test_rooted_tree_counts():
    """1, 1, 2, 4, 9, 20, 48, 115 (OEIS A000081): the enumeration is complete."""
    assert [len(rooted_trees(n)) for n in range(1, 10)] == [1, 1, 2, 4, 9, 20, 48, 115, 286]


def _phi(a: np.ndarray, tree: tuple) -> np.ndarray:
    """The stage vector of the elementary weight: prod over children of A Phi(child)."""
    g = np.ones(a.shape[0])
    for _, child in tree:
        g = g * (a @ _phi(a, child))
    return g


def _gamma(n: int, tree: tuple) -> int:
    out = n
    for k, child in tree:
        out *= _gamma(k, child)
    return out


def _residuals(a: np.ndarray, b: np.ndarray, order: int) -> np.ndarray:
    """|gamma(t) b . Phi(t) - 1| over the trees of exactly ``order`` nodes."""
    return np.array([abs(_gamma(order, t) * (b @ _phi(a, t)) - 1.0)
                     for t in rooted_trees(order)])


def test_row_sums_are_the_nodes():
    np.testing.assert_allclose(T.A.sum(axis=1), T.C, rtol=0, atol=1e-15)


def test_fsal_stage_is_the_step():
    """Stage 12 (the first of the next step) is the solution's weights at c = 1."""
    np.testing.assert_array_equal(T.A[12, :12], T.B)
    assert T.C[12] == 1.0


@pytest.mark.parametrize(("weights", "order"), [("B", 8), ("B - E5", 5), ("B - E3", 3)])
def test_order_conditions(weights, order):
    if weights == "B":
        a, b = T.A[:12, :12], T.B
    else:
        a = T.A[:13, :13]
        b = np.r_[T.B, 0.0] - (T.E5 if weights == "B - E5" else T.E3)
    for n in range(1, order + 1):
        assert _residuals(a, b, n).max() <= ORDER_ATOL, (weights, n)
    # and not one order more: some condition of order p + 1 fails by >= 1e-3
    assert _residuals(a, b, order + 1).max() >= 1e-3


def test_a_coefficient_off_in_the_7th_digit_breaks_the_order_conditions():
    """The check is tight: A[7, 6] changed by one part in 1e7 violates an order
    condition by ~1e-9, 1000x ORDER_ATOL."""
    a = T.A[:12, :12].copy()
    a[7, 6] *= 1 + 1e-7
    worst = max(_residuals(a, T.B, n).max() for n in range(1, 9))
    assert worst > 1000 * ORDER_ATOL
