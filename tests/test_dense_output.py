"""DOP853's 7th-order dense output at its own accuracy, against an independent
reference: one step of the kernel of size h (tolerances so loose that the step is the
one given), sampled at x = 0.1, 0.2, ..., 1 of the step, against mpmath's Taylor
integrator (``mpmath.odefun``, 20 digits) of the paper geometry's equations written
by hand from docs/theory.md (A, B, C, f1, f2; nothing of the package's derivation).

One step from the exact initial state: the difference is the interpolant's own error
(plus the step's local error, 3e-12 at x = 1 for h = 0.05), never behind a global
error. A continuous extension of order 7 has a local error C h^8; measured on this
problem, the largest over the samples is 1.45e-8 at h = 0.1 and 2.6e-11 at h = 0.05
(a ratio of 566 >= 2^8: asymptotic). The bounds are 2x those: 3e-8 and 5e-11.
Dropping the top term of the dense output (F6) gives 3.9e-7 and 1.4e-10 (13x and
2.8x the bounds): it fails.
"""

from __future__ import annotations

import mpmath as mp
import numpy as np
import pytest

import kernel_calls as KC
from helpers import SEED
from spatial_pendulum.model.compiled import Model

Y0 = np.array([0.0, 1.0, 0.5, -0.3])
X = np.linspace(0.1, 1.0, 10)  # fractions of the step
#: h: (bound on the error of the samples, measured error)
BOUNDS = {0.1: (3e-8, 1.45e-8), 0.05: (5e-11, 2.6e-11)}


def _hand_rhs(params):
    """theory.md, 'The paper's geometry' (tilt 0, axis angle 90 degrees), in mpmath:
    M(phi) q_ddot = f with M = [[A, B], [B, C]]."""
    assert params.tilt == 0.0 and params.axis_angle == np.pi / 2
    b1, b2 = params.body1, params.body2
    m1, l1, xi1, jg1, m2, xi2, g = (mp.mpf(v) for v in (
        b1.mass, b1.length, b1.com, b1.inertia_z, b2.mass, b2.com, params.g))
    jx, jy, jz = (mp.mpf(v) for v in params.effective_inertia2)
    k = m2 * xi2**2 + jy - jx
    j_o1, j_o2 = jg1 + m1 * xi1**2, jz + m2 * xi2**2

    def rhs(t, y):
        _, ph, td, pd = y
        s, c = mp.sin(ph), mp.cos(ph)
        a = j_o1 + m2 * l1**2 + jx + k * s**2
        b = m2 * l1 * xi2 * c
        f1 = m2 * l1 * xi2 * pd**2 * s - 2 * k * td * pd * s * c
        f2 = k * td**2 * s * c - m2 * g * xi2 * s
        det = a * j_o2 - b * b
        return [td, pd, (j_o2 * f1 - b * f2) / det, (a * f2 - b * f1) / det]

    return rhs


@pytest.fixture(scope="module")
def reference():
    mp.mp.dps = 20
    try:
        sol = mp.odefun(_hand_rhs(SEED.params), 0, [mp.mpf(v) for v in Y0])
        return {h: np.array([[float(v) for v in sol(mp.mpf(t))] for t in X * h])
                for h in BOUNDS}
    finally:
        mp.mp.dps = 15


def _one_step_samples(h: float) -> np.ndarray:
    model = Model(SEED.params)
    y = Y0.copy()
    f = np.empty(4)
    model.rhs(0.0, y, model.p, f)
    y_out = np.empty((X.size, 4))
    info = KC.new_info()
    tstate = np.zeros(2)
    KC.dop853_chunk(model.rhs, y, f, model.p, 0.0, h, h, 0.5, 1e6, 1, X * h, y_out, 0,
                    info, tstate)
    assert info[1] == 1 and info[3] == 0 and tstate[0] == h  # one step, the one given
    np.testing.assert_array_equal(y_out[-1], y)  # x = 1: the step's own value
    return y_out


def test_hand_equations_are_the_models():
    """The reference's equations are those integrated (to rounding: measured 5e-15)."""
    rhs = _hand_rhs(SEED.params)
    for y in (Y0, np.array([0.3, -2.0, 1.5, 0.7])):
        got = np.array(rhs(0, [mp.mpf(v) for v in y]), dtype=float)
        np.testing.assert_allclose(got, Model(SEED.params).acceleration(y), rtol=0,
                                   atol=1e-13)


@pytest.mark.parametrize("h", list(BOUNDS))
def test_dense_output_within_one_step_at_its_own_accuracy(reference, h):
    bound, measured = BOUNDS[h]
    err = np.abs(_one_step_samples(h) - reference[h]).max()
    assert err <= bound
    # and the bound is not vacuous: the error is the measured one within 2x
    assert err >= measured / 2


def test_dense_output_error_falls_like_h8(reference):
    """Order >= 7 of the continuous extension: halving h divides the interior error by
    >= 2^8 = 256 (measured 566)."""
    e = {h: np.abs(_one_step_samples(h) - reference[h])[:-1].max() for h in BOUNDS}
    assert e[0.1] / e[0.05] >= 256
