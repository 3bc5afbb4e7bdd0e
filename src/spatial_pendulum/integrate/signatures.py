"""The kernel contract: function signatures, status codes and messages.

Every compiled function a kernel calls has one of these numba signatures:

* :data:`RHS_SIGNATURE` ``f(t, y, p, out) -> None``: dy/dt into ``out``; also the
  signature of a system's ``inputs`` (which *adds* to ``out``), of an output map and
  of the vector of event functions that :class:`~spatial_pendulum.integrate.Event`
  objects are compiled into;
* :data:`JAC_SIGNATURE` ``jac(t, y, p, out) -> None``: df/dy into the (n, n) ``out``;
* :data:`EVENT_SIGNATURE` ``g(t, y, p) -> float``: one event function;
* :data:`SCALAR_SIGNATURE` ``fn(y, p) -> float``: a function of the state (an energy);
* :data:`TAYLOR_SIGNATURE` ``taylor(t, y, p, order, c) -> None``: the Taylor
  coefficients of the solution through y (method ``taylor``).

Kernels are compiled eagerly against these function *types*, not against one
function, so they are cached on disk once and serve every system.

A kernel called from Python with a first-class function argument makes numba type
the argument and look up its entry points on every call: about 25 us per function
argument. :func:`addressed` wraps a compiled function once so that it costs a few
microseconds (:class:`Addressed`).
"""

from __future__ import annotations

from typing import Any

from numba import types
from numba.core.types import WrapperAddressProtocol
from numba.experimental.function_type import _get_wrapper_address
from numba.extending import typeof_impl

_f8_1d = types.float64[::1]
_f8_2d = types.float64[:, ::1]

RHS_SIGNATURE = types.void(types.float64, _f8_1d, _f8_1d, _f8_1d)
JAC_SIGNATURE = types.void(types.float64, _f8_1d, _f8_1d, _f8_2d)
EVENT_SIGNATURE = types.float64(types.float64, _f8_1d, _f8_1d)
SCALAR_SIGNATURE = types.float64(_f8_1d, _f8_1d)
#: ``taylor(t, y, p, order, c) -> None``: the normalised Taylor coefficients
#: y_i^(k)(t) / k!, k = 0..order, of the solution through y into rows 0..n-1 of the
#: (rows, order + 1) array ``c`` (its other rows are the function's work space;
#: ``integrate.taylor.TaylorCoefficients``).
TAYLOR_SIGNATURE = types.void(types.float64, _f8_1d, _f8_1d, types.int64, _f8_2d)
RHS_TYPE = types.FunctionType(RHS_SIGNATURE)
JAC_TYPE = types.FunctionType(JAC_SIGNATURE)
SCALAR_TYPE = types.FunctionType(SCALAR_SIGNATURE)
TAYLOR_TYPE = types.FunctionType(TAYLOR_SIGNATURE)

#: Status codes of ``info[0]`` and of :attr:`Solution.status`. Negative: failure.
OK = 0
#: A terminal event stopped the run (a success, as in SciPy's ``solve_ivp``).
TERMINATED = 1
#: Internal: the event buffer is full; the driver enlarges it and calls again.
BUFFER_FULL = 2
NONFINITE = -1
STEP_UNDERFLOW = -2
MAX_STEPS = -3
NOT_CONVERGED = -4
#: The arrays given to a kernel do not match the state size (a bug of the caller).
BAD_SIZE = -5
#: The Newton matrix I - (h/2) J of an implicit midpoint step is singular.
SINGULAR = -6
#: A compiled function (the user's rhs, inputs, jac) raised a Python exception, which
#: the kernel cannot see; the driver does (``Integrator``), between its calls.
RAISED = -7

MESSAGES = {
    OK: "The solver successfully reached the end of the integration interval.",
    TERMINATED: "A termination event occurred",
    NONFINITE: "The state became non-finite",
    STEP_UNDERFLOW: "The step size fell below the resolution of t",
    MAX_STEPS: "The step budget max_steps was exhausted",
    NOT_CONVERGED: "The Newton iteration of an implicit midpoint step did not converge",
    BAD_SIZE: "The kernel's arrays do not match the state size",
    SINGULAR: "The Newton matrix of an implicit midpoint step is singular (reduce dt)",
    RAISED: "The right-hand side raised an exception",
}

#: ``info`` array of every kernel: status, accepted steps, evaluations of the field,
#: rejected steps, events recorded.
INFO_SIZE = 5
#: The state size the kernels are also compiled for with the size as a constant
#: (LLVM then unrolls the per-component loops: a quarter of an RK4 step of the
#: pendulum, docs/benchmarks.md). Every other size runs the same code with the size
#: read at run time.
SPECIALISED_SIZE = 4


class Addressed(WrapperAddressProtocol):
    """A compiled function passed to kernels by its machine address, looked up once.

    The kernel then calls the function through numba's C wrapper of it, which
    cannot propagate a Python exception: only wrap functions that cannot raise
    (``error_model="numpy"`` or no division), like the package's generated equations.
    """

    def __init__(self, fn: Any, signature: Any):
        self.fn = fn  # keeps the compiled code (and so the address) alive
        self.sig = signature
        self.address = _get_wrapper_address(fn, signature)
        self.numba_type = types.FunctionType(signature)
        self._numba_type_ = self.numba_type  # typed by numba's C dispatcher (1 us less a call)

    def __wrapper_address__(self) -> int:
        return self.address

    def signature(self) -> Any:
        """Return the numba signature the address is valid for."""
        return self.sig

    def __call__(self, *args: Any) -> Any:
        """Call the compiled function from Python."""
        return self.fn(*args)

    def __repr__(self) -> str:
        return f"Addressed({getattr(self.fn, '__name__', self.fn)!r}, {self.sig})"


@typeof_impl.register(Addressed)
def _typeof_addressed(val: Addressed, c: Any) -> Any:
    # numba's generic rule for the protocol builds the type anew on every call
    return val.numba_type


_ADDRESSED: dict[tuple[int, int], Addressed] = {}


def addressed(fn: Any, signature: Any) -> Addressed:
    """Return the :class:`Addressed` form of the compiled function ``fn``.

    One per function and signature; ``fn`` must be compiled, or compilable, for
    ``signature``.
    """
    if isinstance(fn, Addressed):
        return fn
    key = (id(fn), id(signature))
    a = _ADDRESSED.get(key)
    if a is None:
        a = _ADDRESSED[key] = Addressed(fn, signature)
    return a
