"""Shared constants of the tests."""

import numpy as np

from spatial_pendulum.io.cases import paper_config

#: The paper's case (spatial_pendulum.io.cases; its values are checked in
#: test_cases.py): two uniform rods 1 kg, 1 m, thin-rod inertia.
SEED = paper_config("full")
#: The paper's initial state: rod 2 released from rest at phi = pi/3.
SEED_Y0 = SEED.y0


# ------------------------------------------------------------------ independent physics
# The energy and p_theta of a state, from the geometry of docs/theory.md section 1 with
# numpy rotation matrices: nothing of spatial_pendulum's derivation (sympy, the generated
# _equations.py, the compiled model) is used, so that an output column can be checked
# against it. Velocities are directional derivatives by the complex step
# (Im f(q + i h dq) / h with h = 1e-30: exact to rounding for the analytic f, no
# truncation error), so the result agrees with the package's energy to rounding
# (~1e-15 relative) and any formula error shows at its own size.

def _rot_y(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0 * a, s], [0 * a, 1 + 0 * a, 0 * a], [-s, 0 * a, c]])


def _rot_z(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0 * a], [s, c, 0 * a], [0 * a, 0 * a, 1 + 0 * a]])


def _frames(params, theta, phi):
    """Rotations of frames 1 and 2 and the centres of mass G1, G2 (theory.md sec. 1:
    frame 1 = Y(tilt) Z(theta); frame 2 = frame 1 X(L1) Y(axis_angle) Z(phi))."""
    b1, b2 = params.body1, params.body2
    r1 = _rot_y(params.tilt) @ _rot_z(theta)
    r2 = r1 @ _rot_y(params.axis_angle) @ _rot_z(phi)
    o2 = r1 @ np.array([b1.length, 0.0, 0.0])
    g1 = r1 @ np.array([b1.com, 0.0, 0.0])
    g2 = o2 + r2 @ np.array([b2.com, 0.0, 0.0])
    return r1, r2, g1, g2


def _directional(params, q, dq, h=1e-30):
    """d/ds of (R2, G1, G2) at q along dq, by the complex step."""
    qc = np.asarray(q, dtype=complex) + 1j * h * np.asarray(dq, dtype=float)
    _, r2, g1, g2 = _frames(params, qc[0], qc[1])
    return r2.imag / h, g1.imag / h, g2.imag / h


def independent_mass_matrix(params, theta, phi):
    """M(q) of T = 1/2 q_dot^T M q_dot: the columns of the velocity Jacobians of G1, G2
    and of omega2 (body frame, skew(omega2) = R2^T dR2) by the complex step."""
    b1, b2 = params.body1, params.body2
    jx, jy, jz = params.effective_inertia2
    q = np.array([theta, phi], dtype=float)
    r2 = _frames(params, theta, phi)[1]
    jg1, jg2, jw = [], [], []
    for dq in ((1.0, 0.0), (0.0, 1.0)):
        dr2, dg1, dg2 = _directional(params, q, dq)
        w = r2.T @ dr2  # skew-symmetric
        jw.append([w[2, 1], w[0, 2], w[1, 0]])
        jg1.append(dg1)
        jg2.append(dg2)
    jg1, jg2, jw = (np.array(x).T for x in (jg1, jg2, jw))  # (3, 2) each
    m = b1.mass * jg1.T @ jg1 + b2.mass * jg2.T @ jg2 + jw.T @ np.diag([jx, jy, jz]) @ jw
    m[0, 0] += b1.inertia_z  # omega1 = theta_dot z1, J_G1 about z1
    return m


def independent_energy_p_theta(params, y):
    """E = T + V and p_theta = dT/d(theta_dot) of each state (rows of y), with
    V = g (M1 z_G1 + M2 z_G2) (theory.md sec. 2)."""
    y = np.atleast_2d(np.asarray(y, dtype=float))
    energy, p_theta = np.empty(len(y)), np.empty(len(y))
    for k, (theta, phi, td, pd) in enumerate(y):
        m = independent_mass_matrix(params, theta, phi)
        qd = np.array([td, pd])
        _, _, g1, g2 = _frames(params, theta, phi)
        v = params.g * (params.body1.mass * g1[2] + params.body2.mass * g2[2])
        energy[k] = 0.5 * qd @ m @ qd + v
        p_theta[k] = (m @ qd)[0]
    return energy, p_theta


def optional_import(name: str, extra: str):
    """Import the optional package ``name`` (of the extra ``extra``) or skip the test
    with a reason that names it: a counted skip, which CI refuses unless
    conftest.EXPECTED_SKIPS allows it there (tests/conftest.py)."""
    import importlib

    import pytest

    try:
        return importlib.import_module(name)
    except ImportError as exc:
        pytest.skip(f"needs the optional '{name}' package (pip install "
                    f"'spatial-pendulum[{extra}]'): {exc}")
