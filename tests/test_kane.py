"""The second derivation (Kane's method, sympy.physics.mechanics bodies and joints)
against the core derivation (the paper's operators and Lagrange's equations).

Every check is exact: differences are reduced modulo sin^2 + cos^2 = 1 (a Groebner
basis, see spatial_pendulum.symbolic.kane) and must be the zero polynomial, for
general symbolic parameters. No tolerance is involved.
"""

import pytest
import sympy as sp

from spatial_pendulum.symbolic import kane as K
from spatial_pendulum.symbolic.derive import (
    J1,
    L1,
    M1,
    M2,
    Jx2,
    Jy2,
    Jz2,
    alpha,
    derive,
    g,
    phi,
    phi_d,
    tau,
    theta,
    theta_d,
    xi1,
    xi2,
)

GEOMETRIES = {
    "general family": {},
    "paper: vertical axis, axis_angle = pi/2": {tau: 0, alpha: sp.pi / 2},
    "planar double pendulum: axis_angle = 0": {tau: 0, alpha: 0},
    "tilted axis, axis_angle = pi/2": {alpha: sp.pi / 2},
    "tilted axis, axis_angle = 0": {alpha: 0},
}


@pytest.mark.parametrize("geometry", list(GEOMETRIES))
def test_kane_equals_lagrange(geometry):
    # M, f (and kinematics, T, V on the way) identical for all parameters
    res = K.residuals(GEOMETRIES[geometry])
    nonzero = {name: m for name, m in res.items() if not m.is_zero_matrix}
    assert not nonzero, f"{geometry}: Kane - Lagrange != 0 in {nonzero}"


def test_arm_moments_about_x1_y1_drop_out():
    # The Kane model gives the arm a full inertia dyadic; only J_G1 may survive,
    # as in the paper's eq. 5 (omega1 = theta' z1).
    k = K.kane()
    used = k.M.free_symbols | k.f.free_symbols | k.T.free_symbols
    assert K.Ix1 not in used and K.Iy1 not in used
    assert J1 in k.M.free_symbols


def test_comparison_detects_a_wrong_model():
    # The identity test can fail: swapping J_x2 and J_y2 in the core equations (a
    # plausible convention error) leaves a nonzero remainder in M and f.
    swap = {Jx2: Jy2, Jy2: Jx2}
    core = derive()
    k = K.kane()
    dM = (k.M - core.M.xreplace(swap)).applyfunc(K.trig_remainder)
    df = (k.f - core.f.xreplace(swap)).applyfunc(K.trig_remainder)
    assert not dM.is_zero_matrix
    assert not df.is_zero_matrix


def test_kane_reproduces_the_papers_eq_19():
    # eq. 19 of the paper (geometry tau = 0, alpha = pi/2; eq. 7: J_x2 = J_y2 = 0),
    # written out here from the paper with J_O = J_G + M xi^2 (eq. 15):
    #   (M2 xi2^2 sin^2 phi + J_O1 + M2 L1^2) theta'' + M2 L1 xi2 cos phi phi''
    #       - M2 L1 xi2 phi'^2 sin phi + M2 xi2^2 theta' phi' sin 2 phi = 0
    #   M2 L1 xi2 cos phi theta'' + J_O2 phi'' - M2 xi2^2 theta'^2 sin phi cos phi
    #       + M2 xi2 g sin phi = 0
    sub = {tau: 0, alpha: sp.pi / 2, Jx2: 0, Jy2: 0}
    J_O1 = J1 + M1 * xi1**2
    J_O2 = Jz2 + M2 * xi2**2
    s, c = sp.sin(phi), sp.cos(phi)
    M_paper = sp.Matrix([[M2 * xi2**2 * s**2 + J_O1 + M2 * L1**2, M2 * L1 * xi2 * c],
                         [M2 * L1 * xi2 * c, J_O2]])
    f_paper = sp.Matrix([
        M2 * L1 * xi2 * phi_d**2 * s - M2 * xi2**2 * theta_d * phi_d * sp.sin(2 * phi),
        M2 * xi2**2 * theta_d**2 * s * c - M2 * xi2 * g * s,
    ])
    k = K.kane()
    assert (k.M.subs(sub) - M_paper).applyfunc(K.trig_remainder).is_zero_matrix
    assert (k.f.subs(sub) - f_paper).applyfunc(K.trig_remainder).is_zero_matrix


def test_kane_kinematics_match_eq_11():
    # r_G2 of eq. 11 (tau = 0, alpha = pi/2)
    r = sp.Matrix([-xi2 * sp.sin(theta) * sp.sin(phi) + L1 * sp.cos(theta),
                   xi2 * sp.cos(theta) * sp.sin(phi) + L1 * sp.sin(theta),
                   -xi2 * sp.cos(phi)])
    k = K.kane()
    d = (k.r_G2.subs({tau: 0, alpha: sp.pi / 2}) - r).applyfunc(K.trig_remainder)
    assert d.is_zero_matrix


def test_trig_remainder():
    x = sp.Symbol("x")
    assert K.trig_remainder(sp.sin(phi) ** 2 + sp.cos(phi) ** 2 - 1) == 0
    assert K.trig_remainder(sp.sin(2 * phi) - 2 * sp.sin(phi) * sp.cos(phi)) == 0
    assert K.trig_remainder(x * (sp.sin(theta) ** 4 - (1 - sp.cos(theta) ** 2) ** 2)) == 0
    assert K.trig_remainder(sp.sin(phi) ** 2) != 0
    assert K.trig_remainder(sp.cos(tau) - sp.cos(alpha)) != 0
    with pytest.raises(ValueError, match="not a polynomial"):
        K.trig_remainder(sp.sin(theta + phi**2))
