"""Forward sensitivities d y(t) / d theta of a system, integrated with the run.

For y' = f(t, y; p(theta)) with y(t0) = y0(theta), the matrix S = dy/dtheta (n x k)
obeys the forward sensitivity (variational) equations

    dS/dt = J_y S + J_theta,    S(t0) = dy0/dtheta,

with ``J_y = df/dy`` (:meth:`System.jac_function <spatial_pendulum.integrate.System.
jac_function>`: the system's ``jac``, or the automatic Jacobian of its whole field,
inputs included, :mod:`spatial_pendulum.integrate.autojac`) and ``J_theta = df/dtheta``.
A column of a parameter of p gets ``S(t0) = 0`` and ``J_theta[:, j]`` by central
differences of the *field* (not of runs) between the two parameter vectors
``p_j^+ = p(theta + h_j e_j)`` and ``p_j^- = p(theta - h_j e_j)``, built by the
owners of the numbers (``PendulumParams``, ``Forces``), so that a number that enters
p through several entries (the tilt, through its cosine and sine) is differentiated
through all of them:

    J_theta[:, j] = (f(t, y; p_j^+) - f(t, y; p_j^-)) / (theta_j^+ - theta_j^-),

with ``h_j = eps^(1/3) abs(theta_j)`` (``eps^(1/3)`` where theta_j = 0), the step of
:mod:`~spatial_pendulum.integrate.autojac` and its relative error of about 4e-11
(one-sided, O(h) = 6e-6 relative, where one side leaves the admissible set, e.g. a
friction coefficient at 0: friction enters linearly, so that is exact there to
rounding). A column of a component of the initial state gets ``S(t0) = e_i`` and no
``J_theta``.

:func:`sensitivity_system` is the system of ``x = (y, S)`` (S row by row,
``x[n + i k + j] = S[i, j]``, the layout of :mod:`spatial_pendulum.chaos.tangent`):
one numba field compiled once per (field, jac, n, k) as a closure over the compiled
functions and kept, so that every solver of the integration layer runs it; its
parameter vector carries the p^+- after the system's own p (:func:`augmented_p`).
Its error control covers S as well as y, so the sensitivities are as accurate as the
run (the tolerances of the solver).
"""

from __future__ import annotations

from typing import Any

import numba as nb
import numpy as np

from spatial_pendulum.integrate import RHS_SIGNATURE, System
from spatial_pendulum.integrate.signatures import Addressed

__all__ = ["augmented_p", "evaluations", "sensitivity_state", "sensitivity_system"]

_FIELDS: dict[tuple[int, int, int, int], Any] = {}
_KEEP: list[Any] = []  # the functions of the keys: their ids stay theirs while cached


def _plain(fn: Any) -> Any:
    return fn.fn if isinstance(fn, Addressed) else fn


def _field(rhs: Any, jac: Any, n: int, k: int) -> Any:
    """The compiled field of (y, S) (cached per functions and sizes)."""
    key = (id(rhs), id(jac), n, k)
    fn = _FIELDS.get(key)
    if fn is not None:
        return fn
    f = _plain(rhs)
    jf = _plain(jac)

    def field(t, x, p, out):  # pragma: no cover - compiled
        m = int(p[p.size - 2])  # the system's own p: p[:m]
        kp = int(p[p.size - 1])  # columns with a parameter of p (the first kp)
        y = x[:n]
        base = p[:m]
        f(t, y, base, out[:n])
        J = np.empty((n, n))
        jf(t, y, base, J)
        for i in range(n):
            for j in range(k):
                s = 0.0
                for l in range(n):
                    s += J[i, l] * x[n + l * k + j]
                out[n + i * k + j] = s
        fp = np.empty(n)
        fm = np.empty(n)
        for j in range(kp):
            plus = m + j * m
            minus = m + (kp + j) * m
            f(t, y, p[plus:plus + m], fp)
            f(t, y, p[minus:minus + m], fm)
            inv = p[m + 2 * kp * m + j]
            for i in range(n):
                out[n + i * k + j] += (fp[i] - fm[i]) * inv

    fn = nb.njit(RHS_SIGNATURE, error_model="numpy")(field)
    _FIELDS[key] = fn
    _KEEP.append((rhs, jac))
    return fn


def augmented_p(p: np.ndarray, plus: np.ndarray, minus: np.ndarray,
                steps: np.ndarray) -> np.ndarray:
    """The parameter vector of :func:`sensitivity_system`: ``p`` (m), the kp vectors
    ``plus`` and ``minus`` (kp, m), ``1 / steps`` (kp: theta^+ - theta^-), m, kp."""
    p = np.asarray(p, dtype=np.float64)
    plus = np.asarray(plus, dtype=np.float64).reshape(-1, p.size)
    minus = np.asarray(minus, dtype=np.float64).reshape(-1, p.size)
    kp = plus.shape[0]
    return np.concatenate([p, plus.ravel(), minus.ravel(),
                           1.0 / np.asarray(steps, dtype=np.float64).reshape(kp),
                           [float(p.size), float(kp)]])


def sensitivity_system(system: System, k: int, p: np.ndarray) -> System:
    """The system of (y, S), S of ``k`` columns, on ``system``'s field and Jacobian.

    ``p``: :func:`augmented_p` of the system's own vector (the first kp columns are
    those of parameters of p, the others of the initial state). The field is
    ``system.field`` with ``system.jac_function()``: the system's ``jac`` where it has
    no inputs, else the automatic Jacobian of the whole field.
    """
    n = system.n
    if system.jac is not None and system.inputs is None:
        fn = _field(system.rhs, system.jac, n, k)
    else:
        auto = System(system.rhs, n, system.p, inputs=system.inputs)  # jac of the whole field
        fn = _field(auto.field, auto.jac_function(), n, k)
    return System(fn, n + n * k, p, name=f"sensitivities ({k}) of {system.name or 'a system'}")


def sensitivity_state(y0: np.ndarray, S0: np.ndarray) -> np.ndarray:
    """The state (y, S) of :func:`sensitivity_system` from y0 (n,) and S0 (n, k)."""
    return np.concatenate([np.asarray(y0, dtype=np.float64).ravel(),
                           np.asarray(S0, dtype=np.float64).ravel()])


def evaluations(n: int, kp: int, automatic: bool) -> int:
    """Evaluations of the system's field per evaluation of the (y, S) field: one, the
    Jacobian's 2 n where it is automatic, and 2 per parameter of p."""
    return 1 + (2 * n if automatic else 0) + 2 * kp
