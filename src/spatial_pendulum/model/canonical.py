"""The pendulum in canonical coordinates x = (theta, phi, p_theta, p_phi).

A symplectic integrator is symplectic only in canonical coordinates: implicit
midpoint applied to the Lagrangian state y = (q, q_dot) is not, because the map
y -> x, p = M(q) q_dot, is nonlinear when M depends on phi. This module gives the
canonical vector field built from the project's generated equations (no new
derivation, no sympy):

    H(q, p) = p^T M(q)^-1 p / 2 + V(q),
    q_dot = dH/dp = M^-1 p,
    p_dot = -dH/dq = dL/dq = -dV/dq + q_dot^T (dM/dq) q_dot / 2.

The generated right-hand side gives q_ddot = M^-1 f with f(q, v) = -grad V(q) -
Gamma(q)[v, v] (Christoffel symbols of the first kind, ``f`` quadratic in v). With
G(q, v) = df/dv = M dq_ddot/dv (the velocity block of the generated Jacobian),
the identity dM_ij/dq_k = Gamma_ijk + Gamma_jik gives

    p_dot = f(q, 0) - G(q, v)^T v / 2,        (*)

exact for every Lagrangian L = v^T M v / 2 - V: one rhs call at v = 0 and one
jac call at v. Check in one dimension, L = m(q) v^2/2 - V: f = -V' - m' v^2/2,
G = -m' v, and (*) gives -V' + m' v^2/2 = dL/dq.

All functions have the signature of
:data:`~spatial_pendulum.integrate.signatures.RHS_SIGNATURE` (``fn(t, x, p, out)``) or its
Jacobian counterpart, compiled once and cached, with ``error_model="numpy"`` as the
model's rhs and jac (det M > 0 is guaranteed by the parameter validation).
"""

from __future__ import annotations

import math
from typing import Any

import numba as nb
import numpy as np

from spatial_pendulum.integrate import System
from spatial_pendulum.integrate.signatures import JAC_SIGNATURE, RHS_SIGNATURE
from spatial_pendulum.model import _equations as _eq
from spatial_pendulum.model.compiled import GENERAL, equations_for
from spatial_pendulum.model.compiled import SPECIALISED as _SPECIALISED
from spatial_pendulum.model.compiled import jac as _jac_y
from spatial_pendulum.model.compiled import mass_matrix as _mass
from spatial_pendulum.model.compiled import rhs as _rhs_y

#: Relative step of the forward differences in :func:`jac` (sqrt of machine
#: epsilon: truncation and rounding errors balance at ~1e-8 relative).
FD_STEP = math.sqrt(np.finfo(float).eps)
#: Calls of :func:`rhs` made by one call of :func:`jac` (n + 1 forward differences).
JAC_RHS_CALLS = 5


@nb.njit(RHS_SIGNATURE, cache=True, error_model="numpy")
def to_canonical(t, y, p, out):
    """x = (q, M(q) q_dot) from y = (q, q_dot)."""
    a, b, c = _mass(y[1], p)
    out[0] = y[0]
    out[1] = y[1]
    out[2] = a * y[2] + b * y[3]
    out[3] = b * y[2] + c * y[3]


@nb.njit(RHS_SIGNATURE, cache=True, error_model="numpy")
def to_state(t, x, p, out):
    """y = (q, M(q)^-1 p) from x = (q, p)."""
    a, b, c = _mass(x[1], p)
    det = a * c - b * b
    out[0] = x[0]
    out[1] = x[1]
    out[2] = (c * x[2] - b * x[3]) / det
    out[3] = (a * x[3] - b * x[2]) / det


@nb.njit(inline="always", error_model="numpy")
def _field(rhs_y, jac_y, t, x, p, out):  # pragma: no cover - compiled
    """dx/dt = (M^-1 p, dL/dq) by (*) of the module docstring, from ``rhs_y``/``jac_y``."""
    a, b, c = _mass(x[1], p)
    det = a * c - b * b
    v0 = (c * x[2] - b * x[3]) / det
    v1 = (a * x[3] - b * x[2]) / det
    y = np.empty(4)
    acc = np.empty(4)
    J = np.empty((4, 4))
    y[0] = x[0]
    y[1] = x[1]
    y[2] = 0.0
    y[3] = 0.0
    rhs_y(t, y, p, acc)
    f0 = a * acc[2] + b * acc[3]  # f(q, 0) = M q_ddot(q, 0) = -grad V
    f1 = b * acc[2] + c * acc[3]
    y[2] = v0
    y[3] = v1
    jac_y(t, y, p, J)
    # G = M d q_ddot / d v  (rows: components of f; columns: v0, v1)
    g00 = a * J[2, 2] + b * J[3, 2]
    g01 = a * J[2, 3] + b * J[3, 3]
    g10 = b * J[2, 2] + c * J[3, 2]
    g11 = b * J[2, 3] + c * J[3, 3]
    out[0] = v0
    out[1] = v1
    out[2] = f0 - 0.5 * (g00 * v0 + g10 * v1)
    out[3] = f1 - 0.5 * (g01 * v0 + g11 * v1)


@nb.njit(inline="always", error_model="numpy")
def _difference_jac(field, t, x, p, out):  # pragma: no cover - compiled
    """d(field)/dx by forward differences (steps ``FD_STEP * max(1, |x_j|)``)."""
    f0 = np.empty(4)
    f1 = np.empty(4)
    xp = np.empty(4)
    field(t, x, p, f0)
    for j in range(4):
        for i in range(4):
            xp[i] = x[i]
        d = FD_STEP * max(1.0, abs(x[j]))
        xp[j] = x[j] + d
        d = xp[j] - x[j]  # the step actually taken
        field(t, xp, p, f1)
        for i in range(4):
            out[i, j] = (f1[i] - f0[i]) / d


@nb.njit(RHS_SIGNATURE, cache=True, error_model="numpy")
def rhs(t, x, p, out):
    """dx/dt = (M^-1 p, dL/dq) by (*) of the module docstring (general equations)."""
    _field(_rhs_y, _jac_y, t, x, p, out)


@nb.njit(JAC_SIGNATURE, cache=True, error_model="numpy")
def jac(t, x, p, out):
    """d(rhs)/dx by forward differences (steps ``FD_STEP * max(1, |x_j|)``).

    Meant for the Newton matrix of implicit methods: its ~1e-8 relative error
    slows the convergence of the iteration negligibly and does not change the
    converged step.
    """
    _difference_jac(rhs, t, x, p, out)


_rhs_vertical, _jac_vertical = _SPECIALISED["vertical"]
_rhs_planar, _jac_planar = _SPECIALISED["planar"]


@nb.njit(RHS_SIGNATURE, cache=True, error_model="numpy")
def rhs_vertical(t, x, p, out):
    """:func:`rhs` from the specialised equations of the vertical axis."""
    _field(_rhs_vertical, _jac_vertical, t, x, p, out)


@nb.njit(JAC_SIGNATURE, cache=True, error_model="numpy")
def jac_vertical(t, x, p, out):
    """:func:`jac` of :func:`rhs_vertical`."""
    _difference_jac(rhs_vertical, t, x, p, out)


@nb.njit(RHS_SIGNATURE, cache=True, error_model="numpy")
def rhs_planar(t, x, p, out):
    """:func:`rhs` from the specialised equations of the plane double pendulum."""
    _field(_rhs_planar, _jac_planar, t, x, p, out)


@nb.njit(JAC_SIGNATURE, cache=True, error_model="numpy")
def jac_planar(t, x, p, out):
    """:func:`jac` of :func:`rhs_planar`."""
    _difference_jac(rhs_planar, t, x, p, out)


#: The canonical (rhs, jac) of each equations name of ``compiled.equations_for``.
FUNCTIONS: dict[str, tuple[Any, Any]] = {GENERAL: (rhs, jac),
                                         "vertical": (rhs_vertical, jac_vertical),
                                         "planar": (rhs_planar, jac_planar)}


def functions_for(p: Any) -> tuple[Any, Any]:
    """The canonical (rhs, jac) built from the equations that serve the parameter
    vector ``p`` (:func:`~spatial_pendulum.model.compiled.equations_for`)."""
    return FUNCTIONS[equations_for(p)]


def canonical_system(model: Any) -> System:
    """The pendulum of ``model`` (a :class:`~spatial_pendulum.model.compiled.Model`)
    as a :class:`~spatial_pendulum.integrate.System` in x = (q, p), with
    :func:`rhs` and :func:`jac`. The identity (*) of the module docstring holds for
    a Lagrangian with no forces besides gravity: a system with inputs is refused.
    The field is built from the specialised equations where the geometry has them
    (:func:`functions_for`), as ``model.system()``'s is."""
    model.system().require_conservative("the canonical form (q, p) of the pendulum")
    field, jacobian = functions_for(model.p)
    return System(field, 4, model.p, jac=jacobian, name="pendulum in canonical coordinates")


def hamiltonian(x: np.ndarray, params_vector: np.ndarray) -> float:
    """H(q, p) = p^T M^-1 p / 2 + V(q) [J] (plain Python; for checks)."""
    y = np.empty(4)
    to_state(0.0, np.ascontiguousarray(x, dtype=np.float64), params_vector, y)
    return float(_eq.energy(y, params_vector))
