"""Solvers as frozen objects that check their options on construction.

``SOLVERS`` maps the method names used by configs, the command line and
``simulate(method=...)`` to the classes; :func:`make_solver` builds one from a name
and keyword options, refusing an option that the method does not use.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import MISSING, dataclass, fields, replace
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from spatial_pendulum.integrate.budget import MAX_STEPS
from spatial_pendulum.integrate.errors import SolverError

if TYPE_CHECKING:  # pragma: no cover - types only
    from spatial_pendulum.integrate.backends import Backend

#: The smallest relative tolerance accepted: below 100 machine epsilons the error
#: estimate is dominated by rounding (the bound SciPy uses too).
RTOL_MIN = 100 * float(np.finfo(float).eps)
#: Most steps of a fixed-step method (t_end / dt), far beyond any run that ends; the
#: most ``max_steps`` of an adaptive one (:data:`~spatial_pendulum.integrate.budget.MAX_STEPS`).
MAX_STEPS_FIXED = MAX_STEPS
#: Most Newton iterations of an implicit step (``max_iter``): the iteration converges
#: in a few or not at all, and every step may use them all.
MAX_NEWTON_ITER = 1000
#: The smallest nonzero relative Newton tolerance: about half the double's epsilon,
#: below which the increment cannot shrink further (the iteration would only stop at
#: ``max_iter``).
NEWTON_RTOL_MIN = 1e-16


def _show(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def real(name: str, value: Any) -> float:
    """Check a finite real number (bool and strings refused); return it as float."""
    if type(value) is float and math.isfinite(value):  # the common case, without the ABC
        return value
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise SolverError(f"{name} must be a real number, got {_show(value)}")
    try:
        v = float(value)
    except (OverflowError, ValueError, TypeError):  # e.g. an int beyond 1.8e308
        raise SolverError(f"{name} must be finite, got {_show(value)}") from None
    if not math.isfinite(v):
        raise SolverError(f"{name} must be finite, got {v!r}")
    return v


def integer(name: str, value: Any, minimum: int) -> int:
    """Check an integer (bool refused) of at least ``minimum``; return it as int."""
    if type(value) is int and value >= minimum:  # the common case, without the ABC
        return value
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise SolverError(f"{name} must be an integer, got {_show(value)}")
    if value < minimum:
        raise SolverError(f"{name} must be >= {minimum}, got {_show(value)}")
    return int(value)


def _check_newton(solver: Any) -> None:
    """Check and set the Newton options of an implicit solver.

    ``newton_rtol`` 0 or in [:data:`NEWTON_RTOL_MIN`, 1), ``newton_atol`` >= 0, not
    both 0, and ``max_iter`` in [1, :data:`MAX_NEWTON_ITER`] (no unbounded iteration
    reachable from input).
    """
    for key in ("newton_rtol", "newton_atol"):
        v = real(key, getattr(solver, key))
        if v < 0:
            raise SolverError(f"{key} must be >= 0, got {v!r}")
        object.__setattr__(solver, key, v)
    if solver.newton_rtol == 0 and solver.newton_atol == 0:
        raise SolverError("newton_rtol and newton_atol must not both be 0")
    if 0 < solver.newton_rtol < NEWTON_RTOL_MIN or solver.newton_rtol >= 1:
        raise SolverError(f"newton_rtol must be 0 or lie in [{NEWTON_RTOL_MIN:g}, 1) (below, "
                          f"the iteration cannot converge), got {solver.newton_rtol!r}")
    max_iter = integer("max_iter", solver.max_iter, 1)
    if max_iter > MAX_NEWTON_ITER:
        raise SolverError(f"max_iter must be <= {MAX_NEWTON_ITER} Newton iterations per step, "
                          f"got {max_iter!r}")
    object.__setattr__(solver, "max_iter", max_iter)


def _max_steps(value: Any) -> int:
    """``max_steps`` of an adaptive method: an integer in [1, :data:`MAX_STEPS`]."""
    steps = integer("max_steps", value, 1)
    if steps > MAX_STEPS:
        raise SolverError(f"max_steps must be <= {MAX_STEPS:.0e}, got {steps!r}")
    return steps


_BACKENDS: list[Any] = []


def _backends() -> Any:
    """Return the module of the backends, imported on the first run (no kernel in it)."""
    if not _BACKENDS:
        from spatial_pendulum.integrate import backends

        _BACKENDS.append(backends)
    return _BACKENDS[0]


@dataclass(frozen=True)
class Solver:
    """Base of the solvers.

    ``name`` (the registry key), ``order``, ``fixed_step``, ``needs_jac``, and the
    options as dataclass fields.
    """

    name: ClassVar[str] = ""
    #: The order of the method; 0 where it is not fixed (Taylor's follows the tolerance).
    order: ClassVar[int] = 0
    fixed_step: ClassVar[bool] = False
    needs_jac: ClassVar[bool] = False
    #: Symplectic on a canonical Hamiltonian field: the pendulum is integrated in
    #: canonical coordinates (q, p) (``model/canonical.py``) with this method.
    symplectic: ClassVar[bool] = False
    #: How the method chooses its steps, for messages about options it does not use.
    stepping: ClassVar[str] = ""
    #: What ``nfev`` of a run counts, for summaries.
    evaluations: ClassVar[str] = "rhs evaluations"
    #: The method's name in captions and legends.
    label: ClassVar[str] = ""
    #: Colour and marker of the method in figures (matplotlib's).
    style: ClassVar[tuple[str, str]] = ("k", ".")
    #: The cost of one step of the pendulum [s], measured (docs/benchmarks.md;
    #: benchmarks/symplectic.py for the implicit methods), for the runaway limit of a
    #: long run (``io.runs.check_budget``) and its message.
    seconds_per_step: ClassVar[float] = 0.0
    #: The error estimate is the root-mean-square norm of its components scaled by
    #: ``atol + rtol |y_i|``: tangent vectors carried at a tiny norm are then invisible
    #: to it, and a tangent run with tolerances scaled by sqrt(n / size) takes the steps
    #: of the plain run (``chaos.lyapunov.tangent_run_solver``). The solver then
    #: offers :meth:`with_tolerance_scale`.
    rms_error_norm: ClassVar[bool] = False
    #: The kernel of :mod:`spatial_pendulum.integrate.batch` that runs many runs of the
    #: method at once, each with the bits of its run alone (``simulate_batch``); ""
    #: for none: ``simulate_batch`` then runs it trajectory by trajectory. A subclass
    #: that brings its own kernel (overrides ``backend`` or ``backend_name``) does not
    #: inherit it (:meth:`__init_subclass__`): it declares its own or has none.
    batch_kernel: ClassVar[str] = ""
    #: The backend of the method's family, a class of
    #: :mod:`spatial_pendulum.integrate.backends` named here and resolved by
    #: :meth:`backend` when a run starts (importing this module loads no kernel).
    backend_name: ClassVar[str] = ""
    #: Steps per kernel call of ``Integrator.advance`` and of the drivers between two
    #: progress reports: Python runs its signal handlers (SIGTERM, Ctrl-C) between
    #: calls, and a call from Python costs a few microseconds, which this keeps below
    #: 1 % of a chunk. Chunks do not change a bit of the result.
    chunk: ClassVar[int] = 1 << 12

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        own = vars(cls)
        if ("backend" in own or "backend_name" in own) and "batch_kernel" not in own:
            cls.batch_kernel = ""  # another kernel: the parent's batch kernel is not its

    @classmethod
    def backend(cls) -> type[Backend]:
        """Return the backend class of the method's family (``backends.<backend_name>``).

        A solver whose backend is defined elsewhere (a new family) overrides this.
        """
        found = getattr(_backends(), cls.backend_name, None) if cls.backend_name else None
        if found is None:
            raise NotImplementedError(f"{cls.__name__} declares no backend "
                                      f"(backend_name {cls.backend_name!r})")
        return found  # type: ignore[no-any-return]

    def options(self) -> dict[str, Any]:
        """Return the options as plain data (for metadata)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    @classmethod
    def option_names(cls) -> tuple[str, ...]:
        """Return the names of the options, the dataclass fields."""
        return tuple(f.name for f in fields(cls))

    @classmethod
    def describe(cls) -> str:
        """Return one line on the method: its label, order and stepping."""
        order = f"order {cls.order}" if cls.order else "variable order"
        return f"{cls.label} ({order}, {cls.stepping})"

    def with_tolerance_scale(self, factor: float) -> Solver:
        """Return this solver with both tolerances multiplied by ``factor``.

        Only a method with :attr:`rms_error_norm` has tolerances to scale.
        """
        raise SolverError(f"method {self.name!r} has no error estimate to scale")

    def check_span(self, t_span: float) -> None:
        """Check what depends on the length of the run (nothing for adaptive methods)."""

    def steps(self, t_span: float) -> int:
        """Return the number of fixed steps over ``t_span``, ceil(t_span / dt).

        The step is then shortened uniformly to t_span / steps.
        """
        raise NotImplementedError


@dataclass(frozen=True)
class _FixedStep(Solver):
    dt: float
    fixed_step: ClassVar[bool] = True
    stepping: ClassVar[str] = "fixed step dt"

    def __post_init__(self) -> None:
        dt = real("dt", self.dt)
        if dt <= 0:
            raise SolverError(f"dt must be > 0 s, got {dt!r}")
        object.__setattr__(self, "dt", dt)

    def check_span(self, t_span: float) -> None:
        if self.dt > t_span:
            raise SolverError(f"dt must be <= t_end = {t_span!r} s, got {self.dt!r}")
        if t_span / self.dt > MAX_STEPS_FIXED:
            raise SolverError(
                f"dt must be >= t_end / {MAX_STEPS_FIXED:.0e} = {t_span / MAX_STEPS_FIXED:.3g} s "
                f"(at most {MAX_STEPS_FIXED:.0e} steps), got {self.dt!r}"
            )

    def steps(self, t_span: float) -> int:
        return max(1, math.ceil(t_span / self.dt * (1 - 1e-12)))


@dataclass(frozen=True)
class RK4(_FixedStep):
    """The classical Runge-Kutta method of order 4 with fixed step ``dt`` [s].

    The paper's method; cubic Hermite dense output.
    """

    name: ClassVar[str] = "rk4"
    order: ClassVar[int] = 4
    label: ClassVar[str] = "RK4"
    style: ClassVar[tuple[str, str]] = ("C0", "o")
    seconds_per_step: ClassVar[float] = 1.3e-7  # 126 ns (docs/benchmarks.md)
    batch_kernel: ClassVar[str] = "rk4_batch"
    backend_name: ClassVar[str] = "FixedStepExplicit"
    chunk: ClassVar[int] = 1 << 16


@dataclass(frozen=True)
class ImplicitMidpoint(_FixedStep):
    """The implicit midpoint rule with fixed step ``dt``.

    Order 2, symmetric, and symplectic when applied to a canonical Hamiltonian
    field. Simplified Newton
    iteration with the system's Jacobian to ``newton_rtol``, ``newton_atol``, at most
    ``max_iter`` iterations per step (:mod:`spatial_pendulum.integrate.midpoint`).
    """

    newton_rtol: float = 1e-14
    newton_atol: float = 1e-14
    max_iter: int = 50
    name: ClassVar[str] = "midpoint"
    order: ClassVar[int] = 2
    label: ClassVar[str] = "implicit midpoint"
    style: ClassVar[tuple[str, str]] = ("C2", "D")
    seconds_per_step: ClassVar[float] = 7.5e-7  # about four Newton iterations a step
    batch_kernel: ClassVar[str] = "midpoint_batch"
    backend_name: ClassVar[str] = "MidpointImplicit"
    chunk: ClassVar[int] = 1 << 14
    needs_jac: ClassVar[bool] = True
    symplectic: ClassVar[bool] = True

    def __post_init__(self) -> None:
        super().__post_init__()
        _check_newton(self)


@dataclass(frozen=True)
class GaussLegendre(_FixedStep):
    """The s-stage Gauss-Legendre collocation method with fixed step ``dt``.

    Order 2s, symmetric, and symplectic when applied to a canonical Hamiltonian
    field (s = 1 is the midpoint rule). The base of :class:`Gauss4`, :class:`Gauss6`
    and :class:`Gauss8` (s = 2, 3, 4; ``GaussLegendre.of(stages, dt)`` picks one).
    Simplified Newton iteration with the system's Jacobian to ``newton_rtol``,
    ``newton_atol``, at most ``max_iter`` iterations per step
    (:mod:`spatial_pendulum.integrate.gauss`).
    """

    newton_rtol: float = 1e-14
    newton_atol: float = 1e-14
    max_iter: int = 50
    name: ClassVar[str] = "gauss"
    stages: ClassVar[int] = 0
    backend_name: ClassVar[str] = "GaussImplicit"
    needs_jac: ClassVar[bool] = True
    symplectic: ClassVar[bool] = True

    def __post_init__(self) -> None:
        if not self.stages:
            raise SolverError("GaussLegendre is the base class: use Gauss4, Gauss6, Gauss8 "
                              "or GaussLegendre.of(stages, dt)")
        super().__post_init__()
        _check_newton(self)

    @staticmethod
    def of(stages: Any, dt: float, **options: Any) -> GaussLegendre:
        """Return the Gauss-Legendre solver of ``stages`` = 2, 3 or 4 (orders 4, 6, 8)."""
        by_stages: dict[int, type[GaussLegendre]] = {2: Gauss4, 3: Gauss6, 4: Gauss8}
        if isinstance(stages, bool) or not isinstance(stages, numbers.Integral) \
                or int(stages) not in by_stages:
            raise SolverError(f"stages must be 2, 3 or 4 (orders 4, 6, 8), got {_show(stages)}")
        return by_stages[int(stages)](dt, **options)


@dataclass(frozen=True)
class Gauss4(GaussLegendre):
    """Gauss-Legendre collocation with 2 stages and fixed step ``dt``: order 4."""

    name: ClassVar[str] = "gauss4"
    order: ClassVar[int] = 4
    stages: ClassVar[int] = 2
    chunk: ClassVar[int] = 1 << 13
    label: ClassVar[str] = "Gauss4"
    style: ClassVar[tuple[str, str]] = ("C8", "h")
    seconds_per_step: ClassVar[float] = 3e-6  # 4 midpoint steps (benchmarks/symplectic.py)


@dataclass(frozen=True)
class Gauss6(GaussLegendre):
    """Gauss-Legendre collocation with 3 stages and fixed step ``dt``: order 6."""

    name: ClassVar[str] = "gauss6"
    order: ClassVar[int] = 6
    stages: ClassVar[int] = 3
    chunk: ClassVar[int] = 1 << 12
    label: ClassVar[str] = "Gauss6"
    style: ClassVar[tuple[str, str]] = ("C9", "X")
    seconds_per_step: ClassVar[float] = 4.2e-6  # 5.6 midpoint steps


@dataclass(frozen=True)
class Gauss8(GaussLegendre):
    """Gauss-Legendre collocation with 4 stages and fixed step ``dt``: order 8."""

    name: ClassVar[str] = "gauss8"
    order: ClassVar[int] = 8
    stages: ClassVar[int] = 4
    chunk: ClassVar[int] = 1 << 12
    label: ClassVar[str] = "Gauss8"
    style: ClassVar[tuple[str, str]] = ("k", "d")
    seconds_per_step: ClassVar[float] = 7e-6  # 9.5 midpoint steps


@dataclass(frozen=True)
class DOP853(Solver):
    """Dormand-Prince 8(5,3) with error control (``rtol``, ``atol``).

    7th-order dense output; at most ``max_steps`` accepted steps.
    """

    rtol: float = 1e-10
    atol: float = 1e-10
    max_steps: int = 10**9
    name: ClassVar[str] = "dop853"
    order: ClassVar[int] = 8
    stepping: ClassVar[str] = "it chooses its steps"
    label: ClassVar[str] = "DOP853"
    style: ClassVar[tuple[str, str]] = ("C1", "s")
    seconds_per_step: ClassVar[float] = 4e-7  # estimate: 12 evaluations of ~30 ns
    rms_error_norm: ClassVar[bool] = True
    batch_kernel: ClassVar[str] = "dop853_batch"
    backend_name: ClassVar[str] = "DOP853Embedded"
    chunk: ClassVar[int] = 1 << 11

    def __post_init__(self) -> None:
        rtol = real("rtol", self.rtol)
        atol = real("atol", self.atol)
        if not RTOL_MIN <= rtol < 1:
            raise SolverError(f"rtol must lie in [{RTOL_MIN:.3g}, 1), got {rtol!r}")
        if atol <= 0:  # atol = 0 divides by zero where a component of y crosses 0
            raise SolverError(f"atol must be > 0, got {atol!r}")
        object.__setattr__(self, "rtol", rtol)
        object.__setattr__(self, "atol", atol)
        object.__setattr__(self, "max_steps", _max_steps(self.max_steps))

    def with_tolerance_scale(self, factor: float) -> DOP853:
        """Both tolerances times ``factor`` (rtol kept >= :data:`RTOL_MIN`)."""
        return replace(self, rtol=max(RTOL_MIN, self.rtol * factor), atol=self.atol * factor)


#: The smallest relative tolerance Vern9 accepts. Its error estimate is one stage
#: sum (y9 - y8, not the difference of two rounded solutions), so it stays meaningful
#: below RTOL_MIN; measured in ``benchmarks/precision.py``.
RTOL_MIN_VERN9 = 1e-15


@dataclass(frozen=True)
class Vern9(Solver):
    """Verner's "most efficient" 9(8) pair with error control (``rtol``, ``atol``).

    16 field evaluations per step, 9th-order interpolant (9 more, in steps with
    output samples or events); ``rtol`` down to 1e-15; at most ``max_steps``
    accepted steps (:mod:`spatial_pendulum.integrate.verner`).
    """

    rtol: float = 1e-10
    atol: float = 1e-10
    max_steps: int = 10**9
    name: ClassVar[str] = "vern9"
    order: ClassVar[int] = 9
    stepping: ClassVar[str] = "it chooses its steps"
    label: ClassVar[str] = "Vern9"
    backend_name: ClassVar[str] = "Vern9Embedded"
    chunk: ClassVar[int] = 1 << 11
    style: ClassVar[tuple[str, str]] = ("C7", "P")
    seconds_per_step: ClassVar[float] = 5e-7  # estimate: 16 evaluations of ~30 ns

    def __post_init__(self) -> None:
        rtol = real("rtol", self.rtol)
        atol = real("atol", self.atol)
        if not RTOL_MIN_VERN9 <= rtol < 1:
            raise SolverError(f"rtol must lie in [{RTOL_MIN_VERN9:.3g}, 1), got {rtol!r}")
        if atol <= 0:  # atol = 0 divides by zero where a component of y crosses 0
            raise SolverError(f"atol must be > 0, got {atol!r}")
        object.__setattr__(self, "rtol", rtol)
        object.__setattr__(self, "atol", atol)
        object.__setattr__(self, "max_steps", _max_steps(self.max_steps))


#: The smallest tolerance the Taylor method accepts: its order grows as -ln(tol) / 2,
#: and below the double's resolution a higher order buys nothing
#: (``benchmarks/precision.py``).
RTOL_MIN_TAYLOR = 1e-16


@dataclass(frozen=True)
class Taylor(Solver):
    """An adaptive Taylor method of order p = ceil(-ln(min(rtol, atol)) / 2 + 1).

    One call of the system's Taylor coefficient function per step (``System.taylor``,
    generated from the symbolic model); the step from the last two coefficients
    (Jorba & Zou, as heyoka chooses it); the polynomial is the dense output, and the
    events are located on it. ``rtol`` down to 1e-16; at most ``max_steps`` steps
    (:mod:`spatial_pendulum.integrate.taylor`).
    """

    rtol: float = 1e-10
    atol: float = 1e-10
    max_steps: int = 10**9
    name: ClassVar[str] = "taylor"
    order: ClassVar[int] = 0  # not fixed: the instance's is taylor_order
    stepping: ClassVar[str] = "it chooses its steps"
    label: ClassVar[str] = "Taylor"
    backend_name: ClassVar[str] = "TaylorSeries"
    chunk: ClassVar[int] = 1 << 11
    style: ClassVar[tuple[str, str]] = ("tab:olive", "p")
    seconds_per_step: ClassVar[float] = 1e-6  # estimate: one coefficient call, order ~12
    evaluations: ClassVar[str] = "evaluations (Taylor coefficients a step, the rhs at the start)"

    def __post_init__(self) -> None:
        rtol = real("rtol", self.rtol)
        atol = real("atol", self.atol)
        if not RTOL_MIN_TAYLOR <= rtol < 1:
            raise SolverError(f"rtol must lie in [{RTOL_MIN_TAYLOR:.3g}, 1), got {rtol!r}")
        if not RTOL_MIN_TAYLOR <= atol < 1:
            raise SolverError(f"atol must lie in [{RTOL_MIN_TAYLOR:.3g}, 1), got {atol!r}")
        object.__setattr__(self, "rtol", rtol)
        object.__setattr__(self, "atol", atol)
        object.__setattr__(self, "max_steps", _max_steps(self.max_steps))

    @property
    def taylor_order(self) -> int:
        """The order of the expansion, ceil(-ln(min(rtol, atol)) / 2 + 1)."""
        return max(2, math.ceil(-math.log(min(self.rtol, self.atol)) / 2.0 + 1.0))


SOLVERS: dict[str, type[Solver]] = {"rk4": RK4, "dop853": DOP853, "midpoint": ImplicitMidpoint,
                                    "gauss4": Gauss4, "gauss6": Gauss6, "gauss8": Gauss8,
                                    "vern9": Vern9, "taylor": Taylor}


def register(cls: Any) -> type[Solver]:
    """Add a solver class to :data:`SOLVERS` under its ``name``; return it.

    The extension point of a new method (``docs/architecture.md``, "A new solver"):
    once registered, configs, ``simulate(method=...)``, sweeps, the chaos functions
    and ``make_solver`` know it by name. Refused in one line: a class that is not a
    :class:`Solver`, one without a ``name`` or ``label``, one whose backend cannot be
    found (:meth:`Solver.backend`), and a name already taken by another class.
    Usable as a class decorator.
    """
    if not (isinstance(cls, type) and issubclass(cls, Solver)):
        raise SolverError(f"a solver to register must be a Solver subclass, got {_show(cls)}")
    if not cls.name or not isinstance(cls.name, str) or not cls.label:
        raise SolverError(f"a solver to register must declare its name and label, got "
                          f"{cls.__name__} with name {cls.name!r} and label {cls.label!r}")
    taken = SOLVERS.get(cls.name)
    if taken is not None and taken is not cls:
        raise SolverError(f"method name {cls.name!r} is taken by {taken.__name__}; "
                          f"give {cls.__name__} another name")
    try:
        cls.backend()
    except NotImplementedError as exc:
        raise SolverError(f"a solver to register must have a backend: {exc}") from None
    SOLVERS[cls.name] = cls
    return cls


def make_solver(method: Any, **options: Any) -> Solver:
    """Return the solver ``SOLVERS[method](**options)``.

    Options given as None are left to their defaults. An option the method does not
    use is an error naming it.
    """
    if not isinstance(method, str) or method not in SOLVERS:
        raise SolverError(f"method must be one of {', '.join(SOLVERS)}, got {_show(method)}")
    cls = SOLVERS[method]
    valid = cls.option_names()
    given = {k: v for k, v in options.items() if v is not None}
    for key in given:
        if key not in valid:
            raise SolverError(
                f"{key} is not used by method {method!r} ({cls.stepping}); "
                f"its options are {', '.join(valid)}"
            )
    required = [f.name for f in fields(cls) if f.name not in given
                and f.default is MISSING and f.default_factory is MISSING]
    if required:
        raise SolverError(f"{required[0]} is required by method {method!r} ({cls.stepping})")
    return cls(**given)
