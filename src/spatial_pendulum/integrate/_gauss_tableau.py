"""The Butcher tableaux of the Gauss-Legendre collocation methods, s = 1 .. 4.

The s-stage Gauss method (Hairer, Norsett & Wanner [1]_, Sec. II.7; Hairer, Lubich
& Wanner [2]_, Sec. II.1.3) is the collocation method whose nodes c_1 < ... < c_s
are the roots of the shifted Legendre polynomial P_s(2x - 1). With the Lagrange
basis l_j of the nodes,

    a_ij = int_0^{c_i} l_j(u) du,        b_j = int_0^1 l_j(u) du.

It is of order 2s, symmetric, A-stable and symplectic (b_i a_ij + b_j a_ji = b_i b_j).
s = 1 is the implicit midpoint rule.

Everything here is computed when the module is imported, in 60-digit decimal
arithmetic (the standard library's :mod:`decimal`): the nodes by Newton's method on
P_s(2x - 1) (evaluated by Bonnet's recurrence) from the Chebyshev-like estimates
(1 - cos((2i - 1) pi / (2s))) / 2 ... refined until they stop changing, the
integrals of the basis polynomials exactly on their coefficients, and the results
rounded once to float64. ``tests/test_gauss.py`` pins them to the closed forms of
[1]_ Table II.7.3 / II.7.4 (s = 2, 3: sqrt(3), sqrt(15)) and to independent nodes and
weights (mpmath, numpy's Gauss-Legendre rule) for s = 4, and checks the simplifying
order conditions B(2s), C(s), D(s) and the symplecticity condition.

:data:`PREDICT` holds, for the starting guess of a step, the extrapolation of the
previous step's collocation polynomial u: with Z_j = u(c_j) - x_n the stage
increments of the previous step (u of degree s, u(0) = x_n), the new step's stage
increments are predicted as u(1 + c_i) - u(1) = sum_j PREDICT[i, j] Z_j
([2]_ Sec. VIII.6.1: an error O(h^{s+1})).

:data:`D` holds d = A^-T b: where the stage equations Z = h (A (x) I) F hold,
h sum_j b_j F_j = sum_j d_j Z_j, so that the step's end is x_n + sum_j d_j Z_j
without the field at the stages (the kernel uses it only for the last Newton
correction, which is of the size of the iteration's tolerance).

References
----------
.. [1] E. Hairer, S. P. Norsett, G. Wanner, "Solving Ordinary Differential
       Equations I", 2nd ed., Springer 1993; E. Hairer, G. Wanner, "Solving Ordinary
       Differential Equations II", 2nd ed., Springer 1996, Sec. IV.5, Table 5.2.
.. [2] E. Hairer, C. Lubich, G. Wanner, "Geometric Numerical Integration", 2nd ed.,
       Springer 2006.
"""

from __future__ import annotations

from decimal import Decimal, localcontext

import numpy as np

#: The stage counts available (orders 2s).
STAGES = (1, 2, 3, 4)
_DIGITS = 60


def _pi() -> Decimal:
    """pi to the context's precision (the series of the decimal module's recipes)."""
    from decimal import getcontext

    getcontext().prec += 2
    three = Decimal(3)
    lasts, t, s = Decimal(0), three, Decimal(3)
    n, na, d, da = 1, 0, 0, 24
    while s != lasts:
        lasts = s
        n, na = n + na, na + 8
        d, da = d + da, da + 32
        t = (t * n) / d
        s += t
    getcontext().prec -= 2
    return +s


def _cos(x: Decimal) -> Decimal:
    from decimal import getcontext

    getcontext().prec += 2
    i, lasts, s, fact, num, sign = 0, Decimal(0), Decimal(1), 1, Decimal(1), 1
    while s != lasts:
        lasts = s
        i += 2
        fact *= i * (i - 1)
        num *= x * x
        sign *= -1
        s += num / fact * sign
    getcontext().prec -= 2
    return +s


def _legendre(s: int, x: Decimal) -> tuple[Decimal, Decimal]:
    """(P_s(y), P_s'(y)) at y = 2x - 1 by Bonnet's recurrence; d/dx = 2 d/dy."""
    y = 2 * x - 1
    p0, p1 = Decimal(1), y
    if s == 0:
        return p0, Decimal(0)
    for k in range(1, s):
        p0, p1 = p1, ((2 * k + 1) * y * p1 - k * p0) / (k + 1)
    # P_s'(y) = s (y P_s - P_{s-1}) / (y^2 - 1)
    dp = s * (y * p1 - p0) / (y * y - 1)
    return p1, 2 * dp


def _nodes(s: int) -> list[Decimal]:
    pi = _pi()
    out = []
    for i in range(1, s + 1):
        x = (1 - _cos((2 * i - 1) * pi / (2 * s))) / 2
        for _ in range(200):
            f, df = _legendre(s, x)
            dx = f / df
            x -= dx
            if abs(dx) < Decimal(10) ** (-_DIGITS + 5):
                break
        out.append(x)
    return sorted(out)


def _poly_mul_linear(coef: list[Decimal], root: Decimal) -> list[Decimal]:
    """coef(u) * (u - root); coefficients lowest degree first."""
    out = [Decimal(0)] * (len(coef) + 1)
    for k, a in enumerate(coef):
        out[k + 1] += a
        out[k] -= root * a
    return out


def _basis(nodes: list[Decimal], j: int) -> list[Decimal]:
    """Coefficients of the Lagrange polynomial of ``nodes`` that is 1 at nodes[j]."""
    coef = [Decimal(1)]
    denom = Decimal(1)
    for m, c in enumerate(nodes):
        if m != j:
            coef = _poly_mul_linear(coef, c)
            denom *= nodes[j] - c
    return [a / denom for a in coef]


def _integral(coef: list[Decimal], x: Decimal) -> Decimal:
    return sum((a * x ** (k + 1) / (k + 1) for k, a in enumerate(coef)), Decimal(0))


def _value(coef: list[Decimal], x: Decimal) -> Decimal:
    return sum((a * x**k for k, a in enumerate(coef)), Decimal(0))


def _solve(M: list[list[Decimal]], rhs: list[Decimal]) -> list[Decimal]:
    """The solution of M u = rhs by Gaussian elimination with partial pivoting."""
    n = len(rhs)
    a = [[*row, v] for row, v in zip(M, rhs, strict=True)]
    for col in range(n):
        piv = max(range(col, n), key=lambda r: abs(a[r][col]))
        a[col], a[piv] = a[piv], a[col]
        for r in range(col + 1, n):
            f = a[r][col] / a[col][col]
            a[r] = [u - f * v for u, v in zip(a[r], a[col], strict=True)]
    u = [Decimal(0)] * n
    for r in range(n - 1, -1, -1):
        acc = a[r][n] - sum((a[r][j] * u[j] for j in range(r + 1, n)), Decimal(0))
        u[r] = acc / a[r][r]
    return u


def _tableau(s: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    with localcontext() as ctx:
        ctx.prec = _DIGITS
        c = _nodes(s)
        basis = [_basis(c, j) for j in range(s)]
        A = [[_integral(basis[j], c[i]) for j in range(s)] for i in range(s)]
        b = [_integral(basis[j], Decimal(1)) for j in range(s)]
        # the collocation polynomial u(x) - x_n = sum_j Z_j L_j(x), L_j the Lagrange
        # basis of the nodes {0, c_1 .. c_s} that is 1 at c_j (and 0 at 0)
        ext = [Decimal(0), *c]
        lag = [_basis(ext, j + 1) for j in range(s)]
        P = [[_value(lag[j], 1 + c[i]) - _value(lag[j], Decimal(1)) for j in range(s)]
             for i in range(s)]
        # d^T A = b^T: the update x_n + sum_j d_j Z_j of stage increments Z = h A F
        d = _solve([[A[i][j] for i in range(s)] for j in range(s)], b)
        return (np.array([[float(v) for v in row] for row in A]),
                np.array([float(v) for v in b]),
                np.array([float(v) for v in c]),
                np.array([[float(v) for v in row] for row in P]),
                np.array([float(v) for v in d]))


_TABLES = {s: _tableau(s) for s in STAGES}
#: A[s], B[s], C[s]: the tableau of the s-stage method (float64, C-contiguous).
A = {s: np.ascontiguousarray(t[0]) for s, t in _TABLES.items()}
B = {s: np.ascontiguousarray(t[1]) for s, t in _TABLES.items()}
C = {s: np.ascontiguousarray(t[2]) for s, t in _TABLES.items()}
#: PREDICT[s]: the extrapolation of the previous step's stages (module docstring).
PREDICT = {s: np.ascontiguousarray(t[3]) for s, t in _TABLES.items()}
#: D[s]: the weights d = A^-T b, with which x_{n+1} = x_n + sum_j d_j Z_j when
#: Z = h A F holds exactly (module docstring).
D = {s: np.ascontiguousarray(t[4]) for s, t in _TABLES.items()}
for _tables in (A, B, C, PREDICT, D):
    for _arr in _tables.values():
        _arr.flags.writeable = False
