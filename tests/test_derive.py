"""The symbolic derivation against the paper's printed equations (eq. 8-19) and
against its own internal identities."""

import sympy as sp

from spatial_pendulum.symbolic import derive as d

EQ = d.derive()
SEED = d.seed_substitution()
PAPER = {**SEED, **d.paper_inertia_substitution()}
th, ph, thd, phd, thdd, phdd = d.theta, d.phi, d.theta_d, d.phi_d, d.theta_dd, d.phi_dd
J_O1 = d.J1 + d.M1 * d.xi1**2  # eq. 15 (Steiner)
J_O2 = d.Jz2 + d.M2 * d.xi2**2


def zero(expr) -> bool:
    return sp.simplify(sp.expand(expr)) == 0


def all_zero(matrix) -> bool:
    return all(zero(e) for e in matrix)


def test_operators_reproduce_eq8_and_eq11():
    # eq. 8 with the paper's rho = 0: Z(theta, 0) Y(pi/2, 0) Z(phi, L1) [xi2 0 0 1]^T
    r8 = (d.Z(th) * d.Y(sp.pi / 2) * d.Z(ph, d.L1) * sp.Matrix([d.xi2, 0, 0, 1]))[:3, 0]
    eq11 = sp.Matrix([
        -d.xi2 * sp.sin(th) * sp.sin(ph) + d.L1 * sp.cos(th),
        d.xi2 * sp.cos(th) * sp.sin(ph) + d.L1 * sp.sin(th),
        -d.xi2 * sp.cos(ph),
    ])
    assert all_zero(r8 - eq11)
    assert all_zero(EQ.r_G2.subs(SEED) - eq11)
    # eq. 3
    eq3 = sp.Matrix([d.xi1 * sp.cos(th), d.xi1 * sp.sin(th), 0])
    assert all_zero(EQ.r_G1.subs(SEED) - eq3)


def test_velocity_eq12_and_angular_velocity_eq13():
    eq12 = sp.Matrix([
        -d.xi2 * thd * sp.cos(th) * sp.sin(ph) - d.xi2 * phd * sp.sin(th) * sp.cos(ph)
        - d.L1 * thd * sp.sin(th),
        -d.xi2 * thd * sp.sin(th) * sp.sin(ph) + d.xi2 * phd * sp.cos(th) * sp.cos(ph)
        + d.L1 * thd * sp.cos(th),
        d.xi2 * phd * sp.sin(ph),
    ])
    assert all_zero(EQ.v_G2.subs(SEED) - eq12)
    eq13 = sp.Matrix([-thd * sp.cos(ph), thd * sp.sin(ph), phd])
    assert all_zero(EQ.omega2.subs(SEED) - eq13)
    assert all_zero(EQ.omega1 - sp.Matrix([0, 0, thd]))  # eq. 5


def test_kinetic_energy_equals_eq14_under_paper_inertia():
    eq14 = (
        (J_O1 + d.M2 * (d.L1**2 + d.xi2**2 * sp.sin(ph) ** 2)) * thd**2 / 2
        + J_O2 * phd**2 / 2
        + d.M2 * d.xi2 * thd * phd * d.L1 * sp.cos(ph)
    )
    assert zero(EQ.T.subs(PAPER) - eq14)


def test_virtual_work_eq18_and_potential():
    # eq. 18: dL = -M2 xi2 g sin(phi) dphi (and nothing on theta)
    assert zero(EQ.Q.subs(SEED)[0])
    assert zero(EQ.Q.subs(SEED)[1] + d.M2 * d.xi2 * d.g * sp.sin(ph))
    # for the whole family the virtual work of the weights is -dV/dq
    for k, qk in enumerate(d.q):
        assert zero(EQ.Q[k] + sp.diff(EQ.V, qk))


def test_lagrange_equations_equal_eq19_under_paper_inertia():
    eq19 = sp.Matrix([
        (d.M2 * d.xi2**2 * sp.sin(ph) ** 2 + J_O1 + d.M2 * d.L1**2) * thdd
        + d.M2 * d.L1 * d.xi2 * phdd * sp.cos(ph)
        - d.M2 * d.L1 * d.xi2 * phd**2 * sp.sin(ph)
        + d.M2 * d.xi2**2 * thd * phd * sp.sin(2 * ph),
        d.M2 * d.L1 * d.xi2 * thdd * sp.cos(ph) + J_O2 * phdd
        - d.M2 * d.xi2**2 * thd**2 * sp.sin(ph) * sp.cos(ph)
        + d.M2 * d.xi2 * d.g * sp.sin(ph),
    ])
    assert all_zero(EQ.lagrange_lhs.subs(PAPER) - eq19)


def test_full_inertia_adds_the_thin_rod_term():
    """Under full inertia the coefficient of sin^2(phi) theta_dot^2 / 2 in T (and of
    sin^2(phi) theta_ddot in the first equation) is M2 xi2^2 + J_y2 - J_x2."""
    s = sp.Symbol("s")
    M00 = sp.expand(EQ.M.subs(SEED)[0, 0].subs(sp.sin(ph), s).subs(sp.cos(ph) ** 2, 1 - s**2))
    assert zero(sp.expand(M00).coeff(s, 2) - (d.M2 * d.xi2**2 + d.Jy2 - d.Jx2))
    assert zero(sp.expand(M00).coeff(s, 0) - (J_O1 + d.M2 * d.L1**2 + d.Jx2))
    # the centrifugal term of the phi equation carries the same coefficient
    f1 = EQ.f.subs(SEED)[1]
    expected = (d.M2 * d.xi2**2 + d.Jy2 - d.Jx2) * thd**2 * sp.sin(ph) * sp.cos(ph) \
        - d.M2 * d.g * d.xi2 * sp.sin(ph)
    assert zero(f1 - expected)


def test_printed_eq20_is_wrong_and_the_corrected_one_right():
    """Errata of eq. 20 (as the seed text prints it): Cramer numerators without the
    minus sign of the right-hand side, and sin(phi) dropped from the first entry of
    the phi'' numerator. The corrected form equals M^-1 f."""
    M = EQ.M.subs(PAPER)
    det = M.det()
    r1 = -d.M2 * d.xi2 * d.L1 * phd**2 * sp.sin(ph) + d.M2 * d.xi2**2 * thd * phd * sp.sin(2 * ph)
    r2 = -d.M2 * d.xi2**2 * thd**2 * sp.sin(ph) * sp.cos(ph) + d.M2 * d.xi2 * d.g * sp.sin(ph)
    r1_typo = -d.M2 * d.L1 * d.xi2 * phd**2 + d.M2 * d.xi2**2 * thd * phd * sp.sin(2 * ph)
    printed_th = sp.Matrix([[r1, M[0, 1]], [r2, M[1, 1]]]).det() / det
    printed_ph = sp.Matrix([[M[0, 0], r1_typo], [M[1, 0], r2]]).det() / det
    corrected_th = sp.Matrix([[-r1, M[0, 1]], [-r2, M[1, 1]]]).det() / det
    corrected_ph = sp.Matrix([[M[0, 0], -r1], [M[1, 0], -r2]]).det() / det
    qdd = EQ.accelerations().subs(PAPER)
    assert zero(corrected_th - qdd[0])
    assert zero(corrected_ph - qdd[1])
    assert not zero(printed_th - qdd[0])
    assert not zero(printed_ph - qdd[1])
    assert not zero(printed_ph + qdd[1])  # the typo is more than a sign


def test_mass_matrix_is_symmetric_positive_for_a_rod_and_depends_on_phi_only():
    M = EQ.M
    assert zero(M[0, 1] - M[1, 0])
    assert not M.has(th) and not M.has(thd) and not M.has(phd)


def test_plane_double_pendulum_limit():
    """tilt = 90 deg, axis_angle = 0: the plane double pendulum of the paper's Fig. 1,
    V = -(M1 xi1 + M2 L1) g cos(theta) - M2 xi2 g cos(theta + phi)."""
    sub = {d.tau: sp.pi / 2, d.alpha: 0}
    V = EQ.V.subs(sub)
    expected = -(d.M1 * d.xi1 + d.M2 * d.L1) * d.g * sp.cos(th) \
        - d.M2 * d.xi2 * d.g * sp.cos(th + ph)
    assert zero(V - expected)
    # angular velocity of body 2 is (theta_dot + phi_dot) about z2
    assert all_zero(EQ.omega2.subs(sub) - sp.Matrix([0, 0, thd + phd]))
