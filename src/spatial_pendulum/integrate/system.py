"""A dynamical system for the kernels: compiled functions, state size, parameters."""

from __future__ import annotations

import numbers
from dataclasses import dataclass, field
from typing import Any

import numba as nb
import numpy as np
from numba.core.registry import CPUDispatcher

from spatial_pendulum.integrate.errors import SolverError
from spatial_pendulum.integrate.signatures import (
    JAC_SIGNATURE,
    RHS_SIGNATURE,
    TAYLOR_SIGNATURE,
    Addressed,
    addressed,
)


def _describe(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def compiled(name: str, fn: Any, signature: Any) -> Any:
    """Check that ``fn`` is a numba-compiled function that compiles for ``signature``.

    An :class:`Addressed` passes as it is.
    """
    if isinstance(fn, Addressed):
        return fn
    key = (id(fn), id(signature))
    if _CHECKED.get(key) is fn:  # typing a signature costs ~10 us: once per function
        return fn
    if not isinstance(fn, CPUDispatcher):
        raise SolverError(
            f"{name} must be a numba-compiled function (numba.njit) of signature "
            f"{signature}, got {_describe(fn)} ({type(fn).__name__})"
        )
    try:
        fn.get_compile_result(signature)
    except Exception as exc:  # numba's typing errors are long and multi-line
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise SolverError(
            f"{name} must compile for the signature {signature}, it does not: {first}"
        ) from None
    _CHECKED[key] = fn  # holds fn, so its id stays its own
    return fn


_CHECKED: dict[tuple[int, int], Any] = {}


_BOUNDS_CHECKED: dict[tuple[int, int], tuple[Any, Any]] = {}


def bounds_checked(name: str, fn: Any, signature: Any) -> Any:
    """Return ``fn`` compiled once more with numba's ``boundscheck``, or None.

    Compiled from its Python source (kept per function), for a first evaluation that
    raises IndexError where the kernels' copy would write past an array; None for
    the package's own functions (module ``spatial_pendulum.*``), which are generated
    and tested. A function numba cannot compile so is refused in one line.
    """
    fn = fn.fn if isinstance(fn, Addressed) else fn
    py = getattr(fn, "py_func", None)
    if py is None or str(getattr(py, "__module__", "")).startswith("spatial_pendulum."):
        return None
    key = (id(fn), id(signature))
    entry = _BOUNDS_CHECKED.get(key)
    if entry is None:
        options = {k: v for k, v in getattr(fn, "targetoptions", {}).items()
                   if k in ("error_model", "fastmath")}
        try:
            checked = nb.njit(signature, boundscheck=True, **options)(py)
        except Exception as exc:  # numba's errors are long and multi-line
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            raise SolverError(f"{name} must compile with numba's boundscheck for its first, "
                              f"checked evaluation; it does not: {first}") from None
        entry = _BOUNDS_CHECKED[key] = (fn, checked)  # holds fn: its id stays its own
    return entry[1]


def taylor_function(tc: Any) -> Any:
    """Return ``tc.fn`` compiled for the Taylor signature, or a one-line error.

    ``tc``: a :class:`~spatial_pendulum.integrate.taylor.TaylorCoefficients`; the
    signature :data:`~spatial_pendulum.integrate.signatures.TAYLOR_SIGNATURE`.
    """
    return compiled("taylor", tc.fn, TAYLOR_SIGNATURE)


@nb.njit(RHS_SIGNATURE, cache=True)
def _no_events(t, y, p, out):
    """Write the event vector of a run without events (m = 0): nothing."""


_COMPOSED: dict[tuple[int, int], Any] = {}


def _with_inputs(rhs: Any, inputs: Any) -> Any:
    """Compile ``rhs(t, y, p, out)`` followed by ``inputs(t, y, p, out)`` as one field."""
    key = (id(rhs), id(inputs))
    fn = _COMPOSED.get(key)
    if fn is None:
        r = rhs.fn if isinstance(rhs, Addressed) else rhs
        u = inputs.fn if isinstance(inputs, Addressed) else inputs

        def field(t, y, p, out):  # pragma: no cover - compiled
            r(t, y, p, out)
            u(t, y, p, out)

        fn = nb.njit(RHS_SIGNATURE, error_model="numpy")(field)
        _COMPOSED[key] = fn
        _KEEP.append((rhs, inputs))  # the ids stay theirs while the entry lives
    return fn


@dataclass(frozen=True, eq=False)
class System:
    """An ODE dy/dt = f(t, y; p) for the package's solvers.

    Parameters
    ----------
    rhs : compiled function
        ``rhs(t, y, p, out) -> None`` writing dy/dt into ``out``, compiled with
        ``numba.njit`` for :data:`~spatial_pendulum.integrate.RHS_SIGNATURE` (float64
        t, contiguous float64 arrays y, p, out). It should not raise: compile it with
        ``error_model="numpy"`` where it divides. What the integration layer checks
        (it cannot make numba safe): the first evaluation runs a copy compiled
        with numba's ``boundscheck`` (:meth:`check_evaluation`), so a read or write
        past an array, or an exception, there is a one-line :class:`SolverError`;
        an exception raised later in a kernel fails the run (``Solution.success``
        False, status ``RAISED``, the exception in the message). What remains the
        caller's responsibility: an rhs that writes past ``out`` (or reads past
        ``y``, ``p``) only at some later state, which the kernels' unchecked copy
        does not see (memory corruption, as in any compiled code). Nor does the
        bounds-checked first evaluation cover: the ``numba.njit`` helper functions
        the rhs calls, which keep their own compilation (unchecked unless compiled
        with ``boundscheck=True``), so a write past ``out`` inside a helper is not
        seen; and an environment with ``NUMBA_BOUNDSCHECK=0``, which overrides
        numba's ``boundscheck`` everywhere and so turns the check off (an
        exception raised at the first evaluation is still a :class:`SolverError`).
    n : int
        State size (>= 1). Every kernel checks the arrays it is given against it.
    p : array_like, optional
        Parameter vector passed to every function (a read-only copy is kept).
    jac : compiled function, optional
        ``jac(t, y, p, out)`` writing the (n, n) Jacobian df/dy
        (:data:`~spatial_pendulum.integrate.JAC_SIGNATURE`), for the Newton
        iteration of the implicit methods (the midpoint rule, the Gauss methods);
        without it they use an automatic one (:meth:`jac_function`). With ``inputs``
        it is the Jacobian of ``rhs`` alone (the Newton matrix may be approximate).
    inputs : compiled function, optional
        Generalised forces, torques, feedback: ``inputs(t, y, p, out)`` with the RHS
        signature, called inside the kernel at every stage right after ``rhs`` with
        ``out`` holding rhs's dy/dt, *adds* the inputs' contribution to it. A system
        with inputs is not conservative (:attr:`conservative`).
    name : str, optional
        For messages and metadata.
    taylor : TaylorCoefficients, optional
        The Taylor coefficient function of ``rhs``
        (:class:`~spatial_pendulum.integrate.taylor.TaylorCoefficients`, built by
        :func:`spatial_pendulum.symbolic.taylor.compile_taylor`): needed by method
        ``taylor``, which never calls ``rhs`` in a step.
    taylor_jac : TaylorCoefficients, optional
        A coefficient function that writes what ``taylor`` writes and also the series
        of the Jacobian d rhs / dy along the solution, J[i, m] in row n + i n + m at
        orders 0 .. order - 1 (:func:`spatial_pendulum.symbolic.taylor.
        decompose_with_jacobian`; the generated ``taylor_jac_*`` of the pendulum): the
        tangent system of :func:`spatial_pendulum.chaos.tangent.tangent_system` builds
        its own ``taylor`` from it, for method ``taylor``. Its rows 0 .. n - 1 are
        those of a ``taylor`` function: without ``taylor``, it is the system's
        ``taylor`` too.
    """

    rhs: Any
    n: int
    p: Any = field(default_factory=lambda: np.zeros(0))
    jac: Any = None
    inputs: Any = None
    name: str = ""
    taylor: Any = None
    taylor_jac: Any = None

    def __post_init__(self) -> None:
        if isinstance(self.n, bool) or not isinstance(self.n, numbers.Integral) or self.n < 1:
            raise SolverError(
                f"n (the state size) must be an integer >= 1, got {_describe(self.n)}")
        object.__setattr__(self, "n", int(self.n))
        object.__setattr__(self, "rhs", compiled("rhs", self.rhs, RHS_SIGNATURE))
        if self.jac is not None:
            object.__setattr__(self, "jac", compiled("jac", self.jac, JAC_SIGNATURE))
        if self.inputs is not None:
            object.__setattr__(self, "inputs", compiled("inputs", self.inputs, RHS_SIGNATURE))
        if self.taylor is None and self.taylor_jac is not None:
            object.__setattr__(self, "taylor", self.taylor_jac)
        for name, what, rows in (("taylor", "n", self.n),
                                 ("taylor_jac", "n + n^2", self.n + self.n * self.n)):
            tc = getattr(self, name)
            if tc is None:
                continue
            from spatial_pendulum.integrate.taylor import TaylorCoefficients

            if not isinstance(tc, TaylorCoefficients):
                raise SolverError(
                    f"{name} must be an integrate.taylor.TaylorCoefficients (from "
                    f"symbolic.taylor.compile_taylor), got {_describe(tc)}")
            if tc.loaded and tc.rows < rows:
                raise SolverError(f"{name}.rows must be >= {what} = {rows}, got {tc.rows}")
        try:
            p = np.array(self.p, dtype=np.float64)
        except (TypeError, ValueError):
            raise SolverError(
                f"p must be a 1-D array of numbers, got {_describe(self.p)}") from None
        if p.ndim != 1:
            raise SolverError(f"p must be a 1-D array of numbers, got shape {p.shape}")
        if not np.all(np.isfinite(p)):
            raise SolverError(f"p must be finite, got {_describe(p.tolist())}")
        p.flags.writeable = False
        object.__setattr__(self, "p", p)

    @property
    def conservative(self) -> bool:
        """False where inputs act (torques, friction, feedback)."""
        return self.inputs is None

    def require_conservative(self, what: str) -> None:
        """Refuse a system with inputs where ``what`` holds only without them.

        A canonical form, an energy drift read as an error, an exact reduction.
        """
        if not self.conservative:
            raise SolverError(
                f"{what} needs a conservative system, but {self.name or 'this system'} has "
                "inputs (generalised forces)"
            )

    @property
    def field(self) -> Any:
        """The compiled function the kernels call at every stage.

        ``rhs``, or ``rhs`` followed by ``inputs`` (compiled once per pair).
        """
        if self.inputs is None:
            return self.rhs
        return _with_inputs(self.rhs, self.inputs)

    def jac_function(self) -> Any:
        """Return the compiled Jacobian the implicit methods use: ``jac``, or an automatic one.

        The system's ``jac`` where it has one; otherwise the Jacobian of its
        :attr:`field` made automatically (:mod:`spatial_pendulum.integrate.autojac`),
        compiled once per field and kept (shared by every system with the same field,
        :meth:`with_p` too). Both have :data:`JAC_SIGNATURE`.

        The automatic one is central differences with the step ``eps^(1/3) max(|y_j|, 1)``,
        a relative error of about 4e-11 (the module's docstring derives it); it
        differentiates the whole field, ``inputs`` included. Each of its calls makes
        2 n evaluations of the field, which a kernel counts as one Jacobian evaluation
        (``njev``) and ``Integrator.stats`` adds to ``nfev``.
        """
        if self.jac is not None:
            return self.jac
        from spatial_pendulum.integrate.autojac import jacobian

        return jacobian(self.field)

    def field_address(self) -> Addressed:
        """Return the :attr:`field` as an :class:`Addressed` function, for the kernels."""
        return addressed(self.field, RHS_SIGNATURE)

    def with_p(self, p: Any) -> System:
        """Return the same system with another parameter vector."""
        return System(self.rhs, self.n, p, self.jac, self.inputs, self.name, self.taylor,
                      self.taylor_jac)

    def check_evaluation(self, t: float, y: np.ndarray) -> None:
        """Evaluate the user's functions once at (t, y), bounds-checked.

        Each is compiled once more with numba's ``boundscheck``
        (:func:`bounds_checked`): a read or write past an array (``out`` has n
        components, ``p`` its own size) or any exception raised becomes one
        :class:`SolverError` line instead of a corrupted heap or a traceback. The
        package's own functions are not checked (their first evaluation costs
        nothing more). What it cannot check stays the caller's: an rhs that writes
        past ``out`` only at some other state.
        """
        n = self.n
        p = np.array(self.p)
        for name, fn, signature, shape in (("rhs", self.rhs, RHS_SIGNATURE, (n,)),
                                           ("inputs", self.inputs, RHS_SIGNATURE, (n,)),
                                           ("jac", self.jac, JAC_SIGNATURE, (n, n))):
            checked = None if fn is None else bounds_checked(name, fn, signature)
            if checked is None:
                continue
            try:
                checked(float(t), np.array(y, dtype=np.float64), p.copy(), np.zeros(shape))
            except Exception as exc:  # the user's function: anything it raises
                text = " ".join(str(exc).split()) or "no message"
                hint = (f" (it reads or writes past an array: y and out have {n} components, "
                        f"p {p.size})" if isinstance(exc, IndexError) else "")
                raise SolverError(
                    f"{name} raised {type(exc).__name__}: {text}{hint}, at its first "
                    f"evaluation (t = {float(t)!r}, y = {_describe(np.asarray(y).tolist())})"
                ) from None

    def __call__(self, t: float, y: Any) -> np.ndarray:
        """dy/dt at one state (convenience; the kernels call the field directly)."""
        yv = np.array(y, dtype=np.float64).reshape(-1)
        if yv.size != self.n:
            raise SolverError(f"y must have {self.n} components, got {yv.size}")
        out = np.empty(self.n)
        self.field(float(t), yv, np.array(self.p), out)
        return out


def _append_event(prev: Any, g: Any, i: int) -> Any:
    """``prev`` followed by ``out[i] = g(t, y, p)``, compiled."""

    def evfn(t, y, p, out):  # pragma: no cover - compiled
        prev(t, y, p, out)
        out[i] = g(t, y, p)

    return nb.njit(RHS_SIGNATURE, error_model="numpy")(evfn)


def event_vector(gs: tuple[Any, ...]) -> Any:
    """Return one compiled ``evfn(t, y, p, out)`` writing ``out[i] = gs[i](t, y, p)``.

    Compiled once per tuple of functions and kept.
    """
    key = tuple(id(g) for g in gs)
    fn = _EVENT_VECTORS.get(key)
    if fn is None:
        fn = _no_events
        for i, g in enumerate(gs):
            fn = _append_event(fn, g.fn if isinstance(g, Addressed) else g, i)
        _EVENT_VECTORS[key] = fn
        _KEEP.append(gs)  # the ids stay theirs while the entry lives
    return fn


_EVENT_VECTORS: dict[tuple[int, ...], Any] = {}
_KEEP: list[Any] = []
