"""The Taylor method on the tangent dynamics (y, Q) (issue 23, part of "every solver
runs the Lyapunov spectrum").

The generated ``taylor_jac_*`` of ``model/_taylor.py`` write the series of y and of
J(y(t)) (differentiated in sympy through the program, forward mode); the tangent
system's coefficient function adds those of Q by the Cauchy product of the series
of J and Q (``chaos.tangent._tangent_taylor``). Checked here: J's order 0 against the
generated ``jac`` and the state's series against ``taylor_*``; the tangent system's
coefficients of order 1 against its field and of order 2 against (d/dt) field /
2 = J_x F / 2 (J_x its automatic Jacobian); a Taylor run against DOP853; the
spectrum against DOP853's; a user's system from ``compile_taylor(..., jacobian=True)``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

from spatial_pendulum import integrate as I
from spatial_pendulum.chaos.lyapunov import lyapunov_spectrum
from spatial_pendulum.chaos.tangent import tangent_state, tangent_system
from spatial_pendulum.io.cases import paper_config
from spatial_pendulum.model.compiled import TAYLOR, TAYLOR_JAC, Model
from spatial_pendulum.model.params import PendulumParams
from spatial_pendulum.symbolic import taylor as ST
from test_integrate import lorenz

GEOMETRIES = {
    "general": PendulumParams.uniform_rods(mass1=0.4, length1=0.3, mass2=0.2,
                                           length2=0.45, tilt=0.5, axis_angle=0.3),
    "planar": PendulumParams.uniform_rods(mass1=1, length1=1, mass2=1, length2=1,
                                          tilt=math.pi / 2, axis_angle=0.0),
    "vertical": paper_config().params,
}
PLANE = Model(GEOMETRIES["planar"]).system()
PLANE_Y0 = [math.pi / 2, 0.0, 0.0, 0.0]  # both rods horizontal at rest: chaotic
ORDER = 16


@pytest.mark.parametrize("name", sorted(GEOMETRIES))
def test_generated_jacobian_series(name):
    """Rows 0..3: the series of taylor_<name> (another decomposition of the same
    program: to rounding, 1e-13 of the largest coefficient); rows 4..19 at order 0:
    the generated jac (to rounding, 1e-13 relative); orders 0..ORDER - 1 together: the
    series of J summed at h = 0.01 and -0.02 is the generated jac at the state's
    Taylor polynomial there (both truncated at order 16: the terms left are below
    (h / radius)^16 of J, radius about 0.3 s here; 1e-12 relative)."""
    model = Model(GEOMETRIES[name])
    assert model.equations == name
    system = model.system()
    assert system.taylor_jac is TAYLOR_JAC[name]
    p = system.p.copy()
    y = np.array([0.3, 1.1, -0.7, 2.0])
    tj = system.taylor_jac
    c = np.zeros((tj.rows, ORDER + 1))
    tj.fn(0.0, y, p, ORDER, c)
    c0 = np.zeros((TAYLOR[name].rows, ORDER + 1))
    TAYLOR[name].fn(0.0, y, p, ORDER, c0)
    np.testing.assert_allclose(c[:4], c0[:4], rtol=0, atol=1e-13 * np.abs(c0[:4]).max())
    J = np.empty((4, 4))
    system.jac(0.0, y, p, J)
    np.testing.assert_allclose(c[4:20, 0].reshape(4, 4), J, rtol=0,
                               atol=1e-13 * np.abs(J).max())

    for h in (0.01, -0.02):  # every order at once: the series of J sums to J(y(t + h))
        yh = sum(c0[:4, k] * h**k for k in range(ORDER + 1))
        jh = np.empty((4, 4))
        system.jac(0.0, yh, p, jh)
        series = sum(c[4:20, k] * h**k for k in range(ORDER)).reshape(4, 4)
        np.testing.assert_allclose(series, jh, rtol=0, atol=1e-12 * np.abs(jh).max())


def test_tangent_coefficients_against_the_tangent_field():
    """Order 1 of the tangent system's series is its field (to rounding); order 2 is
    (dF/dx F) / 2, against the automatic Jacobian of the field (relative error about
    4e-11 of |J_x| |F|: 1e-8 of the largest term)."""
    ts = tangent_system(PLANE, k=3)
    assert ts.taylor is not None and ts.taylor.rows == 4 + 4 * 3
    x = tangent_state([0.3, 1.1, -0.7, 2.0], np.random.default_rng(0).standard_normal((4, 3)))
    c = np.zeros((ts.taylor.rows, ORDER + 1))
    ts.taylor.fn(0.0, x, ts.p.copy(), ORDER, c)
    np.testing.assert_array_equal(c[:, 0], x)
    field = ts(0.0, x)
    np.testing.assert_allclose(c[:, 1], field, rtol=0, atol=1e-13 * np.abs(field).max())
    jx = np.empty((ts.n, ts.n))
    ts.jac_function()(0.0, x, ts.p.copy(), jx)
    second = jx @ field / 2
    scale = (np.abs(jx) @ np.abs(field)).max()
    np.testing.assert_allclose(c[:, 2], second, rtol=0, atol=1e-8 * scale)


def test_taylor_run_of_the_tangent_system_against_dop853():
    """Two seconds of the chaotic pendulum with Q(0) = I (the columns grow to about
    60): Taylor at 1e-12 and DOP853 at 1e-13 agree to 1e-11 of the largest component
    (measured 6e-13 of 63)."""
    ts = tangent_system(PLANE)
    x = tangent_state(PLANE_Y0, np.eye(4))
    a = I.solve(ts, I.Taylor(rtol=1e-12, atol=1e-12), x, 2.0)
    b = I.solve(ts, I.DOP853(rtol=1e-13, atol=1e-13), x, 2.0)
    assert a.success and b.success
    np.testing.assert_allclose(a.y_final, b.y_final, rtol=0,
                               atol=1e-11 * np.abs(b.y_final).max())


def test_pendulum_spectrum_with_taylor_agrees_with_dop853():
    """200 s of the chaotic pendulum (the two runs' trajectories separate within 30 s:
    nearly independent estimates): each exponent within 4 combined blocking errors.
    Each is the standard error of the last blocking level of the 200 one-second QR
    intervals with >= 8 blocks, 12 blocks of 16 s (11 degrees of freedom): the
    difference over the combined error is about Student's t with 11 to 22 (Welch)
    degrees of freedom, beyond 4 with probability 0.2 % at most. Measured 1.062 +-
    0.084 for DOP853's largest."""
    ref = lyapunov_spectrum(PLANE, PLANE_Y0, t_total=200.0)
    tay = lyapunov_spectrum(PLANE, PLANE_Y0, t_total=200.0, solver=I.Taylor())
    combined = np.hypot(ref.error, tay.error)
    assert np.all(np.abs(tay.exponents - ref.exponents) <= 4 * combined), (
        tay.exponents, ref.exponents, combined)
    assert tay.exponents[0] > 0.5
    assert tay.settings["solver"]["method"] == "taylor"


def test_users_lorenz_with_compile_taylor_jacobian():
    """A user's Lorenz system from its expressions: the sum of the exponents is the
    trace of J, -(sigma + 1 + beta), exactly for the exact tangent map (constant
    trace): to the Taylor method's 1e-10 per step, 1e-6 over the run; the largest is
    the literature's 0.9056 within the finite-time error (0.05 over 100 s)."""
    x, y, z, s, r, b = sp.symbols("x y z sigma rho beta")
    exprs = [s * (y - x), x * (r - z) - y, x * y - b * z]
    tj = ST.compile_taylor(exprs, [x, y, z], [s, r, b], jacobian=True)
    assert tj.rows >= 3 + 9
    system = I.System(lorenz, 3, [10.0, 28.0, 8.0 / 3.0], name="Lorenz",
                      taylor_jac=tj)
    spec = lyapunov_spectrum(system, [1.0, 1.0, 1.0], t_total=100.0, t_transient=10.0,
                             solver=I.Taylor())
    assert spec.sum == pytest.approx(-(10.0 + 1.0 + 8.0 / 3.0), rel=0, abs=1e-6)
    assert spec.exponents[0] == pytest.approx(0.9056, abs=0.05)


def test_no_taylor_series_with_inputs_or_without_taylor_jac():
    """The series are of rhs alone: a system with inputs (and no jac) gets none, and
    method taylor then refuses its tangent system in one line, as any system
    without coefficients."""
    bare = I.System(PLANE.rhs, 4, PLANE.p, jac=PLANE.jac)
    assert tangent_system(bare).taylor is None
    with pytest.raises(I.SolverError, match="Taylor coefficient function"):
        lyapunov_spectrum(bare, PLANE_Y0, t_total=1.0, solver=I.Taylor())


def test_pair_system_has_the_systems_series_twice():
    """The two trajectories of record 'lyapunov' (``pair_system``) take the model's
    Taylor series on each half. With the same state in both halves, every coefficient
    and so every step (chosen from the largest of the last two coefficients) is the
    single run's: each half equals a Taylor run of the model alone, bit for bit (a
    series of the pair's other half, or a missing one, would not). A forced model's
    pair has no series: its field holds the forces, its coefficient function does not."""
    from spatial_pendulum.chaos.tangent import pair_system
    from spatial_pendulum.model.forces import Forces, Friction

    pair = pair_system(PLANE)
    assert pair.taylor is not None
    solver = I.Taylor(rtol=1e-12, atol=1e-12)
    grid = np.linspace(0.0, 3.0, 31)
    one = I.solve(PLANE, solver, PLANE_Y0, 3.0, saveat=grid)
    two = I.solve(pair, solver, PLANE_Y0 + PLANE_Y0, 3.0, saveat=grid)
    assert one.success and two.success and two.stats["nsteps"] == one.stats["nsteps"]
    np.testing.assert_array_equal(two.y[:, :4], one.y)
    np.testing.assert_array_equal(two.y[:, 4:], one.y)
    forced = Model(GEOMETRIES["planar"], forces=Forces(Friction(b1=0.1))).system()
    assert pair_system(forced).taylor is None
