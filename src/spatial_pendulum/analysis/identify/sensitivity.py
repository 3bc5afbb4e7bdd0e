"""Forward sensitivities d y(t) / d theta of a system, integrated with the run.

For y' = f(t, y; p(theta)) with y(t0) = y0(theta), the matrix S = dy/dtheta (n x k)
obeys the forward sensitivity (variational) equations

    dS/dt = J_y S + J_theta,    S(t0) = dy0/dtheta,

with ``J_y = df/dy`` and ``J_theta = df/dtheta``. ``J_y`` is the system's own
``jac`` (the generated Jacobian of the free pendulum); with inputs (friction, torques)
that ``jac`` of ``rhs`` plus the automatic Jacobian of the inputs alone
(:mod:`spatial_pendulum.integrate.autojac`), so that only the inputs' small part
carries the differences' error; a system without ``jac`` takes
:meth:`System.jac_function <spatial_pendulum.integrate.System.jac_function>`, the
automatic Jacobian of its whole field. A column of a parameter of p gets
``S(t0) = 0`` and ``J_theta[:, j]`` from differences of the *field* (not of runs)
between parameter vectors ``p(theta + i h e_j)`` built by the owners of the numbers
(``PendulumParams``, ``Forces``), so that a number that enters p through several
entries (the tilt, through its cosine and sine) is differentiated through all of
them: a stencil of up to :data:`STENCIL` points with its weights
(``fit.STENCILS``: fourth-order central differences, or one-sided where a side is
not admissible). A column of a component of the initial state gets ``S(t0) = e_i``
and no ``J_theta``.

:func:`sensitivity_system` is the system of ``x = (y, S)`` (S row by row,
``x[n + i k + j] = S[i, j]``, the layout of :mod:`spatial_pendulum.chaos.tangent`):
one numba field compiled once per (field, jac, n, k) as a closure over the compiled
functions and kept, so that every solver of the integration layer runs it; its
parameter vector carries the stencils' vectors and weights after the system's own p
(:func:`augmented_p`).
Its error control covers S as well as y, so the sensitivities are as accurate as the
run (the tolerances of the solver).
"""

from __future__ import annotations

from typing import Any

import numba as nb
import numpy as np

from spatial_pendulum.integrate import RHS_SIGNATURE, System
from spatial_pendulum.integrate.autojac import jacobian
from spatial_pendulum.integrate.signatures import Addressed

__all__ = ["augmented_p", "evaluations", "sensitivity_state", "sensitivity_system"]

_FIELDS: dict[tuple[int, ...], Any] = {}
_KEEP: list[Any] = []  # the functions of the keys: their ids stay theirs while cached


def _plain(fn: Any) -> Any:
    return fn.fn if isinstance(fn, Addressed) else fn


def _field(rhs: Any, jac: Any, extra: Any, n: int, k: int) -> Any:
    """The compiled field of (y, S) (cached per functions and sizes): ``rhs`` with its
    Jacobian ``jac``, plus ``extra``'s Jacobian where it is not None (the inputs')."""
    key = (id(rhs), id(jac), id(extra), n, k)
    fn = _FIELDS.get(key)
    if fn is not None:
        return fn
    f = _plain(rhs)
    jf = _plain(jac)
    with_extra = extra is not None
    jx = _plain(extra) if with_extra else jf

    def field(t, x, p, out):  # pragma: no cover - compiled
        m = int(p[p.size - 2])  # the system's own p: p[:m]
        kp = int(p[p.size - 1])  # columns with a parameter of p (the first kp)
        y = x[:n]
        base = p[:m]
        f(t, y, base, out[:n])
        J = np.empty((n, n))
        jf(t, y, base, J)
        if with_extra:
            Jx = np.empty((n, n))
            jx(t, y, base, Jx)
            for i in range(n):
                for j in range(n):
                    J[i, j] += Jx[i, j]
        for i in range(n):
            for j in range(k):
                s = 0.0
                for l in range(n):
                    s += J[i, l] * x[n + l * k + j]
                out[n + i * k + j] = s
        fs = np.empty(n)
        weights = m + kp * STENCIL * m
        for j in range(kp):
            for q in range(STENCIL):
                w = p[weights + j * STENCIL + q]
                if w == 0.0:
                    continue
                at = m + (j * STENCIL + q) * m
                f(t, y, p[at:at + m], fs)
                for i in range(n):
                    out[n + i * k + j] += w * fs[i]

    fn = nb.njit(RHS_SIGNATURE, error_model="numpy")(field)
    _FIELDS[key] = fn
    _KEEP.append((rhs, jac, extra))
    return fn


#: Parameter vectors per column of a parameter of p (the points of its stencil).
STENCIL = 4


def augmented_p(p: np.ndarray, points: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """The parameter vector of :func:`sensitivity_system`: ``p`` (m), the parameter
    vectors of each column's stencil ``points`` (kp, STENCIL, m) and their
    ``weights`` (kp, STENCIL), m and kp."""
    p = np.asarray(p, dtype=np.float64)
    points = np.asarray(points, dtype=np.float64).reshape(-1, STENCIL, p.size)
    kp = points.shape[0]
    return np.concatenate([p, points.ravel(),
                           np.asarray(weights, dtype=np.float64).reshape(kp * STENCIL),
                           [float(p.size), float(kp)]])


def _inputs_only(inputs: Any) -> Any:
    """The compiled field of the inputs alone (out zeroed, then the inputs added)."""
    key = (id(inputs), -1, -1, -1, -1)
    fn = _FIELDS.get(key)
    if fn is None:
        u = _plain(inputs)

        def only(t, y, p, out):  # pragma: no cover - compiled
            out[:] = 0.0
            u(t, y, p, out)

        fn = nb.njit(RHS_SIGNATURE, error_model="numpy")(only)
        _FIELDS[key] = fn
        _KEEP.append(inputs)
    return fn


def sensitivity_system(system: System, k: int, p: np.ndarray) -> System:
    """The system of (y, S), S of ``k`` columns, on ``system``'s field and Jacobian.

    ``p``: :func:`augmented_p` of the system's own vector (the first kp columns are
    those of parameters of p, the others of the initial state). ``J_y`` is the
    system's ``jac`` where it has no inputs; with inputs, the ``jac`` of ``rhs`` (where
    it has one) plus the automatic Jacobian of the inputs alone, so that only the
    inputs' part carries the differences' error; without a ``jac``, the automatic
    Jacobian of the whole field (:meth:`System.jac_function`).
    """
    n = system.n
    if system.jac is not None and system.inputs is None:
        fn = _field(system.rhs, system.jac, None, n, k)
    elif system.jac is not None:
        fn = _field(system.field, system.jac, jacobian(_inputs_only(system.inputs)), n, k)
    else:
        fn = _field(system.field, system.jac_function(), None, n, k)
    return System(fn, n + n * k, p, name=f"sensitivities ({k}) of {system.name or 'a system'}")


def sensitivity_state(y0: np.ndarray, S0: np.ndarray) -> np.ndarray:
    """The state (y, S) of :func:`sensitivity_system` from y0 (n,) and S0 (n, k)."""
    return np.concatenate([np.asarray(y0, dtype=np.float64).ravel(),
                           np.asarray(S0, dtype=np.float64).ravel()])


def evaluations(n: int, points: int, automatic: bool) -> int:
    """Evaluations of the system's field per evaluation of the (y, S) field: one, the
    automatic Jacobian's 2 n (of the field or of the inputs alone) where there is one,
    and one per point of the parameters' stencils."""
    return 1 + (2 * n if automatic else 0) + points
