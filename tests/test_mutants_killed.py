"""Tests written for the survivors of ``make mutate`` (tools/mutate.py, docs/testing.md).

Each names the mutant it kills; the references are physics, not the package:
the triangle inequality of principal moments (J_x + J_y - J_z = 2 int x_3^2 dm >= 0)
and det M(phi) from the independent kinematics of tests/rigid_body.py.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np
import pytest

import rigid_body
from spatial_pendulum.errors import ParameterError
from spatial_pendulum.model.params import Body1, Body2, PendulumParams

ARM = Body1(1.0, 1.0, 0.5, 1.0 / 12)


@pytest.mark.parametrize("shortfall", [1e-6, 1e-4])
def test_moments_breaking_the_triangle_inequality_by_a_little_are_refused(shortfall):
    """Kills ``triangle-rtol``: J_x + J_y = J_z (1 - 1e-6) is no rigid body; only
    the rounding of a thin rod (J_x + J_y = J_z to a few ulp) may pass."""
    jz = 0.02
    jx = jy = jz * (1 - shortfall) / 2
    with pytest.raises(ParameterError, match="triangle"):
        PendulumParams(ARM, Body2(1.0, 1.0, 0.5, (jx, jy, jz)))
    # the same moments are fine for the paper's eq. 7 (no rigid body meant)
    PendulumParams(ARM, Body2(1.0, 1.0, 0.5, (jx, jy, jz)), inertia_model="paper")
    # and at the rounding of a thin rod they pass under "full" too
    PendulumParams(ARM, Body2(1.0, 1.0, 0.5, (0.0, jz, jz * (1 + 1e-15))))


def test_a_mass_matrix_singular_at_one_phi_is_refused():
    """Kills ``singular-rtol``: the plane double pendulum (tilt 90 deg, parallel
    axes) with no moment on the first joint but rod 2's point mass has
    det M = M2^2 xi2^2 L1^2 sin^2(phi), zero at phi = 0 (independently computed
    here), and must be refused; a moment on joint 1 makes it regular."""
    b2 = Body2(1.0, 1.0, 0.5, (0.0, 0.0, 0.0))
    bare = Body1(1.0, 1.0, 0.0, 0.0)
    m = rigid_body.mass_matrix(0.0, 1.0, 1.0, 0.0, 0.0, 1.0, 0.5, (0.0, 0.0, 0.0), 0.0)
    np.testing.assert_allclose(np.linalg.det(m), 0.0, rtol=0, atol=1e-15)
    m = rigid_body.mass_matrix(0.3, 1.0, 1.0, 0.0, 0.0, 1.0, 0.5, (0.0, 0.0, 0.0), 0.0)
    np.testing.assert_allclose(np.linalg.det(m), 0.25 * math.sin(0.3) ** 2, rtol=1e-12, atol=0)
    with pytest.raises(ParameterError, match=r"singular|mass matrix"):
        PendulumParams(bare, b2, tilt=math.pi / 2, axis_angle=0.0)
    PendulumParams(Body1(1.0, 1.0, 0.0, 0.01), b2, tilt=math.pi / 2, axis_angle=0.0)


def test_negative_gravity_is_refused():
    """Kills ``negative-g`` (g >= 0: the weight points down by convention)."""
    with pytest.raises(ParameterError, match="g"):
        PendulumParams(ARM, Body2(1.0, 1.0, 0.5, (0.0, 1 / 12, 1 / 12)), g=-0.5)


def test_a_nearly_singular_mass_matrix_is_refused():
    """Kills ``singular-rtol``: the same pendulum with a moment of 1e-12 kg m^2 on
    joint 1 has det M / (M00 M11) = 4.4e-13 at phi = 0 (independently computed),
    below the documented 1e-9 (params.SINGULAR_RTOL) though det itself is far from
    underflow: refused; with 2.25e-6 kg m^2 (ratio 1e-6) accepted."""
    b2 = Body2(1.0, 1.0, 0.5, (0.0, 0.0, 0.0))
    for j1, refused in ((1e-12, True), (2.25e-6, False)):
        m = rigid_body.mass_matrix(0.0, 1.0, 1.0, 0.0, j1, 1.0, 0.5, (0.0, 0.0, 0.0), 0.0)
        ratio = np.linalg.det(m) / (m[0, 0] * m[1, 1])
        assert (ratio < 1e-9) == refused, ratio
        if refused:
            with pytest.raises(ParameterError, match=r"singular|mass matrix"):
                PendulumParams(Body1(1.0, 1.0, 0.0, j1), b2, tilt=math.pi / 2, axis_angle=0.0)
        else:
            PendulumParams(Body1(1.0, 1.0, 0.0, j1), b2, tilt=math.pi / 2, axis_angle=0.0)


@pytest.mark.parametrize("axis_deg", [0.0, 30.0, 60.0, 120.0])
@pytest.mark.parametrize("inertia_model", ["full", "paper"])
def test_p_theta_equals_the_independent_kinematics_off_the_right_angle(axis_deg, inertia_model):
    """Kills ``p-theta-term``: the term J_z2 phi_dot cos(alpha) of p_theta vanishes
    at the paper's right angle, so p_theta is compared with dT/d theta_dot of the
    independent kinematics (tests/rigid_body.py) at joint axes 0 to 120 degrees apart.

    Both are a few products of O(1) numbers (|p_theta| <= ~5 kg m^2/s here):
    rounding gives ~1e-15; atol 1e-13 keeps a margin of ~100 while the mutant's
    error, 2 J_z2 |phi_dot cos(alpha)| >= 2 * 0.02 * 0.7 * 0.5 = 0.014, is 1e11 above it.
    """
    from spatial_pendulum.model.compiled import Model

    params = PendulumParams(ARM, Body2(0.8, 0.9, 0.4, (0.001, 0.02, 0.02)),
                            tilt=math.radians(20.0), axis_angle=math.radians(axis_deg),
                            inertia_model=inertia_model)
    model = Model(params)
    rng = np.random.default_rng(17)
    for _ in range(5):
        y = np.array([*rng.uniform(-3, 3, 2), *rng.uniform(0.7, 2.0, 2)])
        np.testing.assert_allclose(model.p_theta(y), rigid_body.p_theta(y, params),
                                   rtol=0, atol=1e-13)


def test_rk4_evaluates_its_stages_at_their_times():
    """Kills ``rk4-stage-time``: an autonomous field cannot see the time of a stage.
    On y' = cos t (a quadrature) RK4 is Simpson's rule on each step, whose error over
    [0, 1] with h = 1/64 is at most h^4 / 2880 * max|cos''''| = 2.1e-11 (measured
    1.74e-11); bound 5e-11 (margin 2.4 on the estimate). A third stage at t + h/4
    instead of t + h/2 errs by O(h): ~6e-4."""
    from spatial_pendulum import integrate as I

    @nb.njit(I.RHS_SIGNATURE)
    def cos_t(t, y, p, out):  # pragma: no cover - compiled
        out[0] = math.cos(t)

    sol = I.solve(I.System(cos_t, 1, np.zeros(1)), I.RK4(dt=1 / 64), [0.0], 1.0)
    assert sol.status == 0
    assert abs(sol.y_final[0] - math.sin(1.0)) <= 5e-11
