"""Tangent (variational) dynamics of any :class:`~spatial_pendulum.integrate.System`,
and the pair of nearby trajectories of the two-trajectory methods.

:func:`tangent_system` is the system of the state ``x = (y, Q)``: the ``n`` components
of ``y`` followed by the ``n x k`` matrix ``Q`` of ``k`` tangent vectors (its columns),
stored row by row (``x[n + i*k + j] = Q[i, j]``), with

    dy/dt = f(t, y),    dQ/dt = J(t, y) Q,    J = df/dy.

Its field is one numba function compiled once per (rhs, jac, n, k) as a closure over
the two compiled functions (the way :func:`spatial_pendulum.integrate.system.
_with_inputs` composes ``rhs`` and ``inputs``) and kept in memory, so every solver of
the integration layer runs it at the speed of a plain field of size ``n + n k``: one
evaluation of ``f`` and one of ``J`` per stage, and the ``n^2 k`` products of ``J Q``.

``J`` is :meth:`System.jac_function() <spatial_pendulum.integrate.System.jac_function>`:
the system's ``jac`` where it has one (then ``f`` is its ``rhs``, and a system with
inputs is refused: its ``jac`` is that of ``rhs`` alone), otherwise the automatic
Jacobian of its whole field, inputs included
(:mod:`spatial_pendulum.integrate.autojac`: central differences, relative error
about 4e-11, 2 n evaluations of the field per evaluation of ``J``), with ``f`` the
field. The tangent system itself has no ``jac``: the implicit methods (the midpoint
rule, the Gauss methods) take the automatic Jacobian of the tangent field for their
Newton iteration (its error changes their convergence only, not the converged
steps), so every solver of the integration layer runs it. Method ``taylor`` needs
the Taylor series of (y, Q): where the system has ``taylor_jac`` (the series of y and
of J(y(t)); the pendulum's are generated with its ``taylor``,
``symbolic.taylor.compile_taylor(..., jacobian=True)`` makes a user's), the tangent
system's ``taylor`` is built from it (:func:`_tangent_taylor`: the series of Q by
the Cauchy product of those of J and Q), compiled when a Taylor run first uses it.

:func:`pair_system` is the system of two copies ``(y, y')`` of the same state, both
advanced by ``f`` on the *same* steps: the difference of two trajectories then carries
no difference of step sequences (a separate adaptive run of each would add errors of
the order of the tolerance to a separation of 1e-9).
"""

from __future__ import annotations

import numbers
from typing import Any

import numba as nb
import numpy as np

from spatial_pendulum.integrate import RHS_SIGNATURE, SolverError, System
from spatial_pendulum.integrate.signatures import TAYLOR_SIGNATURE, Addressed
from spatial_pendulum.integrate.taylor import TaylorCoefficients

__all__ = ["pair_system", "split_tangent", "tangent_state", "tangent_system"]

_TANGENT: dict[tuple[int, int, int, int], Any] = {}
_TANGENT_TAYLOR: dict[tuple[int, int, int], TaylorCoefficients] = {}
_PAIR: dict[tuple[int, int], Any] = {}
_KEEP: list[Any] = []  # the functions of the keys: their ids stay theirs while cached


def _plain(fn: Any) -> Any:
    return fn.fn if isinstance(fn, Addressed) else fn


def _tangent_field(rhs: Any, jac: Any, n: int, k: int) -> Any:
    """The compiled field of (y, Q): f(y) and J(y) Q (cached per functions and sizes)."""
    key = (id(rhs), id(jac), n, k)
    fn = _TANGENT.get(key)
    if fn is not None:
        return fn
    r = _plain(rhs)
    jf = _plain(jac)

    def field(t, x, p, out):  # pragma: no cover - compiled
        y = x[:n]
        r(t, y, p, out[:n])
        J = np.empty((n, n))
        jf(t, y, p, J)
        for i in range(n):
            for j in range(k):
                s = 0.0
                for m in range(n):
                    s += J[i, m] * x[n + m * k + j]
                out[n + i * k + j] = s

    fn = nb.njit(RHS_SIGNATURE, error_model="numpy")(field)
    _TANGENT[key] = fn
    _KEEP.append((rhs, jac))
    return fn


def _tangent_taylor(taylor_jac: TaylorCoefficients, n: int, k: int) -> TaylorCoefficients:
    """The Taylor coefficients of (y, Q) from ``taylor_jac`` (cached per function and k).

    ``taylor_jac`` writes the series of y and, in rows n .. n + n^2 - 1, those of J(y(t))
    at orders 0 .. order - 1 (``System.taylor_jac``); Q's follow from dQ/dt = J Q:
    Q_{q+1} = sum_{m=0..q} J_m Q_{q-m} / (q + 1), the Cauchy product of the two series,
    O(order^2 n^2 k) operations. Compiled when a run of method taylor first reads it.
    """
    def load() -> tuple[Any, int]:
        tj = _plain(taylor_jac.fn)
        rows = taylor_jac.rows

        def taylor(t, x, p, order, c):  # pragma: no cover - compiled
            w = np.empty((rows, order + 1))
            tj(t, x[:n], p, order, w)
            for i in range(n):
                for q in range(order + 1):
                    c[i, q] = w[i, q]
            for r in range(n * k):
                c[n + r, 0] = x[n + r]
            for q in range(order):
                inv = 1.0 / (q + 1)
                for i in range(n):
                    for j in range(k):
                        s = 0.0
                        for m in range(q + 1):
                            for l in range(n):
                                s += w[n + i * n + l, m] * c[n + l * k + j, q - m]
                        c[n + i * k + j, q + 1] = s * inv

        return nb.njit(TAYLOR_SIGNATURE, error_model="numpy")(taylor), n + n * k

    return _after_inner(_TANGENT_TAYLOR, (id(taylor_jac), n, k), taylor_jac, load)


def _after_inner(cache: dict[Any, TaylorCoefficients], key: Any,
                 inner: TaylorCoefficients, load: Any) -> TaylorCoefficients:
    """The lazy coefficients of ``load`` that read ``inner``'s, made once per ``key``
    (the key's function kept alive while cached)."""
    tc = cache.get(key)
    if tc is None:
        tc = _AfterInner.lazy(load)
        assert isinstance(tc, _AfterInner)
        tc._inner = inner
        cache[key] = tc
        _KEEP.append(inner)
    return tc


class _AfterInner(TaylorCoefficients):
    """A lazy TaylorCoefficients whose loader reads another lazy one (``_inner``): that
    one is loaded first, before this one's load takes the loading lock, which is not
    reentrant."""

    __slots__ = ("_inner",)
    _inner: TaylorCoefficients

    def _load(self) -> None:
        if not self.loaded:
            self._inner.fn  # noqa: B018 - loads it
        super()._load()


def _pair_field(field: Any, n: int) -> Any:
    """The compiled field of (y, y'): f(y), f(y') (cached per function and size)."""
    key = (id(field), n)
    fn = _PAIR.get(key)
    if fn is not None:
        return fn
    f = _plain(field)

    def pair(t, x, p, out):  # pragma: no cover - compiled
        f(t, x[:n], p, out[:n])
        f(t, x[n:], p, out[n:])

    fn = nb.njit(RHS_SIGNATURE, error_model="numpy")(pair)
    _PAIR[key] = fn
    _KEEP.append(field)
    return fn


def _check_system(system: Any, what: str) -> System:
    if not isinstance(system, System):
        raise SolverError(f"system must be an integrate.System, got {type(system).__name__}")
    if what == "tangent":
        if system.jac is not None and not system.conservative:
            # System.jac is the Jacobian of rhs alone: J Q would miss the inputs' part
            raise SolverError(
                f"the tangent dynamics need the Jacobian of the whole field, but "
                f"{system.name or 'this system'} has inputs, and its jac is that of rhs alone")
    return system


def tangent_k(n: int, k: Any) -> int:
    """``k`` checked: an integer in [1, n]; None gives n."""
    if k is None:
        return n
    if isinstance(k, bool) or not isinstance(k, numbers.Integral) or not 1 <= int(k) <= n:
        raise SolverError(f"k (the number of tangent vectors) must be an integer in "
                          f"[1, n = {n}], got {k!r}")
    return int(k)


def tangent_system(system: System, k: int | None = None) -> System:
    """The variational system of ``system``: state ``(y, Q)`` of size ``n + n k``.

    Parameters
    ----------
    system : integrate.System
        Any system: with its ``jac`` (and then no inputs), or without, with the
        automatic Jacobian of its field (module docstring).
    k : int, optional
        Number of tangent vectors, 1 to n (default n: the full spectrum).

    Returns
    -------
    integrate.System
        ``rhs = (f(t, y), J(t, y) Q)`` with the system's parameter vector, no ``jac``
        (the implicit methods take its automatic one, :meth:`System.jac_function`);
        a ``taylor`` for method taylor where the system has ``taylor_jac`` and no
        inputs (module docstring).
        Build its state with :func:`tangent_state` and read it with
        :func:`split_tangent`. The compiled field is shared by every system with the
        same ``rhs``, ``jac``, ``n`` and ``k`` (different ``p`` too).

    >>> import numba, numpy as np
    >>> from spatial_pendulum import integrate as I
    >>> @numba.njit(I.RHS_SIGNATURE)
    ... def decay(t, y, p, out):
    ...     out[0] = -p[0] * y[0]
    >>> @numba.njit(I.JAC_SIGNATURE)
    ... def decay_jac(t, y, p, J):
    ...     J[0, 0] = -p[0]
    >>> ts = tangent_system(I.System(decay, 1, [2.0], jac=decay_jac))
    >>> ts.n, ts(0.0, [1.0, 1.0]).tolist()
    (2, [-2.0, -2.0])
    """
    system = _check_system(system, "tangent")
    n = system.n
    k = tangent_k(n, k)
    if system.jac is not None:
        field = _tangent_field(system.rhs, system.jac, n, k)
    else:  # the automatic Jacobian is that of the whole field, inputs included
        field = _tangent_field(system.field, system.jac_function(), n, k)
    # the Taylor series of the tangent dynamics, where the system has its Jacobian's
    # (taylor_jac: of rhs alone, so not with inputs)
    taylor = (_tangent_taylor(system.taylor_jac, n, k)
              if system.taylor_jac is not None and system.conservative else None)
    return System(field, n + n * k, system.p, taylor=taylor,
                  name=f"tangent dynamics ({k} vector{'s' if k > 1 else ''}) of "
                       f"{system.name or 'a system'}")


def pair_system(system: System) -> System:
    """Two copies ``(y, y')`` of ``system`` (its full field, inputs included) advanced
    on the same steps: state size ``2 n``."""
    system = _check_system(system, "pair")
    field = _pair_field(system.field, system.n)
    # the Taylor series of the pair are the system's twice; a system with inputs has
    # none of its whole field (the coefficient function knows the free field only)
    taylor = (_pair_taylor(system.taylor, system.n)
              if system.taylor is not None and system.inputs is None else None)
    return System(field, 2 * system.n, system.p, taylor=taylor,
                  name=f"two trajectories of {system.name or 'a system'}")


_PAIR_TAYLOR: dict[tuple[int, int], TaylorCoefficients] = {}


def _pair_taylor(taylor: TaylorCoefficients, n: int) -> TaylorCoefficients:
    """The Taylor coefficients of (y, y') from the system's ``taylor``, called once on
    each half (cached per function and size; compiled when a run of method taylor
    first reads it)."""
    def load() -> tuple[Any, int]:
        tf = _plain(taylor.fn)
        rows = taylor.rows

        def pair(t, x, p, order, c):  # pragma: no cover - compiled
            w = np.empty((rows, order + 1))
            tf(t, x[:n], p, order, w)
            for i in range(n):
                for q in range(order + 1):
                    c[i, q] = w[i, q]
            tf(t, x[n:], p, order, w)
            for i in range(n):
                for q in range(order + 1):
                    c[n + i, q] = w[i, q]

        return nb.njit(TAYLOR_SIGNATURE, error_model="numpy")(pair), 2 * n

    return _after_inner(_PAIR_TAYLOR, (id(taylor), n), taylor, load)


@nb.njit(nb.boolean(nb.float64[::1], nb.int64, nb.int64, nb.float64, nb.float64[::1]),
          cache=True, error_model="numpy")
def reorthonormalise(x, n, k, scale, log_r):  # pragma: no cover - compiled
    """QR of the tangent vectors Q of the state ``x`` = (y, Q), in place: Q is replaced
    by ``scale`` times its Q factor (the orientation of each vector kept: R has a
    positive diagonal) and ``log_r[i]`` receives log(R_ii / scale). Gram-Schmidt with
    one re-orthogonalisation ("twice is enough": orthogonal to rounding for condition
    numbers up to 1 / eps), the method of Benettin's papers, in about a microsecond
    where numpy.linalg.qr costs 15 us from Python. False where a vector vanishes or is
    not finite (the others are then left as they are)."""
    for j in range(k):
        for _ in range(2):
            for i in range(j):
                s = 0.0
                for m in range(n):
                    s += x[n + m * k + i] * x[n + m * k + j]
                for m in range(n):
                    x[n + m * k + j] -= s * x[n + m * k + i]
        norm = 0.0
        for m in range(n):
            norm += x[n + m * k + j] * x[n + m * k + j]
        norm = np.sqrt(norm)
        if not (norm > 0.0 and norm < np.inf):
            return False
        log_r[j] = np.log(norm / scale)
        for m in range(n):
            x[n + m * k + j] /= norm  # the unit vector, until every later one is done
    if scale != 1.0:
        for i in range(n * k):
            x[n + i] *= scale
    return True


def tangent_state(y: Any, Q: Any) -> np.ndarray:
    """The state ``(y, Q)`` of :func:`tangent_system`: ``y`` (n,) and ``Q`` (n, k)."""
    y = np.asarray(y, dtype=np.float64).reshape(-1)
    Q = np.asarray(Q, dtype=np.float64)
    if Q.ndim != 2 or Q.shape[0] != y.size:
        raise SolverError(f"Q must have shape ({y.size}, k), got {Q.shape}")
    return np.concatenate([y, Q.reshape(-1)])


def split_tangent(x: Any, n: int, k: int) -> tuple[np.ndarray, np.ndarray]:
    """``(y, Q)`` of a state of :func:`tangent_system` (views of ``x``)."""
    x = np.asarray(x)
    if x.shape != (n + n * k,):
        raise SolverError(f"a tangent state of n = {n}, k = {k} has {n + n * k} components, "
                          f"got shape {x.shape}")
    return x[:n], x[n:].reshape(n, k)
