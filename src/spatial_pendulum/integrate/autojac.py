"""The automatic Jacobian of a system without one: compiled central differences.

The implicit methods (the midpoint rule, the Gauss methods) use a Jacobian only in
their simplified Newton iteration. A :class:`~spatial_pendulum.integrate.System`
without ``jac`` gets one from :meth:`System.jac_function
<spatial_pendulum.integrate.System.jac_function>`, made here from its field
(``rhs`` followed by ``inputs``, :attr:`System.field`): a numba function of
:data:`~spatial_pendulum.integrate.signatures.JAC_SIGNATURE` that differentiates the
field by central differences, compiled once per field (a closure over it, so the
field's calls are direct calls LLVM may inline) and kept in memory.

**Why finite differences.** Forward-mode differentiation would need the user's
``rhs`` compiled again for dual numbers (or complex numbers, for the complex step):
numba compiles an ``njit`` function with an explicit signature for that signature
only, and a user's rhs may call helpers, ``abs``, comparisons, ``np.sign`` that have
no dual or complex form. Central differences need nothing of the rhs but its
calls, and their error (below) is far smaller than anything the Newton iteration can
notice.

**The step.** Column j is

    J[:, j] = (f(y + h_j e_j) - f(y - h_j e_j)) / (y_j^+ - y_j^-),
    h_j = eps^(1/3) max(|y_j|, 1)     (eps = 2^-52; :data:`STEP` = 6.06e-6),

divided by the difference of the two perturbed values as stored (y_j^+ = fl(y_j +
h_j), y_j^- = fl(y_j - h_j)), so that the rounding of y_j +- h_j, itself of
relative size eps |y_j| / h_j = eps^(2/3), does not enter as an error of the step.
Its error in entry (i, j), with s_j = max(|y_j|, 1):

* truncation (Taylor's theorem, the even terms cancel): h_j^2 / 6 |d^3 f_i / dy_j^3|
  at a point within h_j of y;
* rounding: each evaluation of f_i carries an error u_i (a few ulp of the magnitude
  F_i of the terms f_i sums), so the quotient carries at most 2 u_i / (2 h_j) =
  u_i / h_j (the subtraction of the two perturbed values and the division add one
  ulp of the result each).

Their sum h^2 M / 6 + u / h (M the third derivative) is smallest at h* = (3 u /
M)^(1/3), where it is (3/2) 3^(-1/3) u^(2/3) M^(1/3) = 1.04 u^(2/3) M^(1/3). For a
field that varies by its own size F_i over a change s_j of y_j (M ~ F_i / s_j^3,
u ~ eps F_i), h* = (3 eps)^(1/3) s_j = 8.7e-6 s_j; the step taken, eps^(1/3) s_j, is
within 1.44 of it and its error is

    |dJ_ij| <~ (1/6 + 1) eps^(2/3) F_i / s_j = 4.3e-11 F_i / s_j,

a relative error of about 4e-11 in the Jacobian (forward differences at sqrt(eps)
give 1.5e-8). The unit floor of s_j is the natural scale of components of order one
or smaller (angles, rates); a system whose state varies on a scale far from 1 should
be written in scaled variables, or give its ``jac``.

**What it changes in a run.** Nothing in the converged steps: the simplified Newton
iteration of the implicit methods solves the stage equations of the exact field,
and a Jacobian error dJ changes only its contraction (by h |dJ| ~ 1e-10 h |J| per
iteration), so a method keeps its order and its result agrees with the run on the
exact Jacobian to within the Newton tolerance (``tests/test_autojac.py``). Where the
Jacobian enters the *field* (the tangent dynamics of :mod:`spatial_pendulum.chaos.
tangent` of a system without ``jac``), the linearisation carries that relative
4e-11, far below the statistical error of any finite-time Lyapunov exponent.

**Counts.** One automatic Jacobian costs :func:`evaluations` (n) = 2 n evaluations
of the field, made inside the Jacobian function, which the kernels call by address:
they count it as one Jacobian evaluation (``njev``), and ``Integrator.stats`` adds
its 2 n njev evaluations to ``nfev`` (as ``simulate`` counts the forward differences
of the canonical field's Jacobian), so nfev is every evaluation of the field.
"""

from __future__ import annotations

from typing import Any

import numba as nb
import numpy as np

from spatial_pendulum.integrate.signatures import JAC_SIGNATURE, Addressed

__all__ = ["STEP", "evaluations", "jacobian"]

#: The relative step eps^(1/3) of the central differences (module docstring).
STEP = float(np.finfo(np.float64).eps) ** (1.0 / 3.0)

_AUTOJAC: dict[int, Any] = {}
_KEEP: list[Any] = []  # the fields of the keys: their ids stay theirs while cached


def evaluations(n: int) -> int:
    """Field evaluations made by one automatic Jacobian of a system of size ``n``: 2 n."""
    return 2 * int(n)


def jacobian(field: Any) -> Any:
    """Return the compiled central-difference Jacobian of the compiled ``field``.

    ``field(t, y, p, out)`` of :data:`~spatial_pendulum.integrate.RHS_SIGNATURE` (an
    :class:`~spatial_pendulum.integrate.signatures.Addressed` one too); the result
    ``jac(t, y, p, J)`` of :data:`JAC_SIGNATURE` reads n from ``y.size`` and writes
    the (n, n) matrix df/dy at (t, y) (module docstring: the step and its error).
    Compiled once per field and kept.
    """
    key = id(field)
    fn = _AUTOJAC.get(key)
    if fn is not None:
        return fn
    f = field.fn if isinstance(field, Addressed) else field
    step = STEP

    def jac(t, y, p, J):  # pragma: no cover - compiled
        n = y.size
        x = y.copy()
        fp = np.empty(n)
        fm = np.empty(n)
        for j in range(n):
            yj = y[j]
            h = step * max(abs(yj), 1.0)
            xp = yj + h
            xm = yj - h
            x[j] = xp
            f(t, x, p, fp)
            x[j] = xm
            f(t, x, p, fm)
            x[j] = yj
            d = xp - xm  # the step as stored
            for i in range(n):
                J[i, j] = (fp[i] - fm[i]) / d

    fn = nb.njit(JAC_SIGNATURE, error_model="numpy")(jac)
    _AUTOJAC[key] = fn
    _KEEP.append(field)
    return fn
