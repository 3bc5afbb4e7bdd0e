"""An independent mass matrix of the two-joint pendulum, for tests only.

Written from the rigid-body kinematics of ``docs/theory.md`` section 1 with numpy,
not from the package's derivation or its generated code:

* frame 1 turns with rod 1 (theta about z1); in it, O2 = (L1, 0, 0), the joint
  axis z2 = R_y(alpha) e_z and rod 2's axis x2 = R_y(alpha) R_z(phi) e_x, so
  r_G2 = O2 + xi2 x2;
* M = sum over the bodies of m J_v^T J_v + J_w^T I J_w with the Jacobians of the
  centre of mass velocity and the angular velocity in the rates (theta_dot, phi_dot):
  v_G1 = theta_dot z1 x r_G1, v_G2 = theta_dot z1 x r_G2 + phi_dot z2 x (xi2 x2),
  omega2 = theta_dot z1 + phi_dot z2, in body 2's principal axes.

The tilt of the fixed axis enters only the potential, not M: frame 1 is
R_y(tilt) R_z(theta) in the fixed frame (z0 up, gravity -g z0), and
V = g (M1 z_G1 + M2 z_G2), zero with both centres of mass at the height of O1.
"""

from __future__ import annotations

import numpy as np


def _ry(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _rz(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


def mass_matrix(phi: float, m1: float, l1: float, xi1: float, j1: float, m2: float,
                xi2: float, inertia2: tuple[float, float, float],
                axis_angle: float) -> np.ndarray:
    """The 2x2 mass matrix M(phi) in (theta_dot, phi_dot) [kg m^2]."""
    ez = np.array([0.0, 0.0, 1.0])
    r2 = _ry(axis_angle) @ _rz(phi)  # body 2's axes in frame 1
    x2, z2 = r2[:, 0], r2[:, 2]
    r_g2 = np.array([l1, 0.0, 0.0]) + xi2 * x2
    jv2 = np.column_stack([_cross(ez, r_g2), xi2 * _cross(z2, x2)])
    jw2 = r2.T @ np.column_stack([ez, z2])  # omega2 in body 2's principal axes
    m = m2 * jv2.T @ jv2 + jw2.T @ (np.asarray(inertia2, dtype=float)[:, None] * jw2)
    m[0, 0] += j1 + m1 * xi1**2  # body 1: J_G1 and |v_G1|^2 = xi1^2 theta_dot^2
    return m


def _matrix(y, params) -> np.ndarray:
    b1, b2 = params.body1, params.body2
    return mass_matrix(y[1], b1.mass, b1.length, b1.com, b1.inertia_z, b2.mass, b2.com,
                       params.effective_inertia2, params.axis_angle)


def kinetic_energy(y, params) -> float:
    """T = 1/2 qdot^T M(phi) qdot of a state y under ``params`` (its effective moments)."""
    qd = np.asarray(y[2:4], dtype=float)
    return float(0.5 * qd @ _matrix(y, params) @ qd)


def potential(y, params) -> float:
    """V = g (M1 z_G1 + M2 z_G2) [J]."""
    b1, b2 = params.body1, params.body2
    frame1 = _ry(params.tilt) @ _rz(y[0])
    r_g1 = np.array([b1.com, 0.0, 0.0])
    r_g2 = np.array([b1.length, 0.0, 0.0]) + b2.com * (_ry(params.axis_angle) @ _rz(y[1]))[:, 0]
    return float(params.g * (b1.mass * (frame1 @ r_g1)[2] + b2.mass * (frame1 @ r_g2)[2]))


def energy(y, params) -> float:
    return kinetic_energy(y, params) + potential(y, params)


def p_theta(y, params) -> float:
    """dT/d theta_dot = (M qdot)_0 [kg m^2/s]."""
    return float((_matrix(y, params) @ np.asarray(y[2:4], dtype=float))[0])


def sensitivity(fn, y, params) -> float:
    """sum_i |d fn / d y_i| (1 + |y_i|): the change of fn that an error of
    tol (1 + |y_i|) in every component makes, per unit tol (central differences)."""
    y = np.asarray(y, dtype=float)
    total = 0.0
    for i in range(4):
        h = 1e-5 * (1.0 + abs(y[i]))
        yp, ym = y.copy(), y.copy()
        yp[i] += h
        ym[i] -= h
        total += abs(fn(yp, params) - fn(ym, params)) / (2 * h) * (1.0 + abs(y[i]))
    return total
