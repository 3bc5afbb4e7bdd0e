"""A swing-up planned by direct collocation and tracked on the nonlinear pendulum
(``docs/swing_plan.md``).

The energy law of :func:`~spatial_pendulum.analysis.control.swing_up` needs a motor
of about three times the pendulum's reaction on the arm; a weaker one that can
still swing the pendulum up, in several pumps and within the arm's travel, needs
a plan. This module plans one with CasADi (the optional extra ``plan``) and IPOPT:

* the dynamics are the package's own forced field, the generated free equations
  ``_equations.rhs`` followed by the forces' ``apply_forces`` (friction of the
  model's :class:`~spatial_pendulum.model.forces.Friction`, the command on joint 1),
  evaluated on CasADi symbols: the generated code is plain arithmetic on ``math``,
  and :func:`_on_casadi` runs the same code objects with ``math`` (and the
  compiled helpers they call) bound to CasADi's functions. No second copy of the
  equations;
* trapezoidal collocation on ``intervals`` equal intervals of a fixed horizon:
  states x_k and commands u_k at the nodes, the defects
  ``x_{k+1} - x_k - h/2 (f(x_k, u_k) + f(x_{k+1}, u_{k+1}))`` = 0, u linear between
  the nodes (which a :meth:`~spatial_pendulum.model.forces.Torque.table` torque
  reproduces exactly);
* minimum effort: the trapezoidal quadrature of the integral of u^2, plus a small
  weight on the rate of u (a smooth plan, one that the tracking can follow);
* the limits at every node: ``abs(u) <= torque_margin * limit`` and
  ``abs(theta - reference) <= travel_margin * arm_travel``; start at rest hanging,
  end at rest upright (theta = reference, phi = the inverted equilibrium's).

The plan is tracked by its feedforward u_plan(t) plus a time-varying LQR about it
(the discrete Riccati recursion on the zero-order-hold discretisation of the
plan's linearisation, ended on the inverted LQR's Riccati solution), then by the
inverted LQR once the plan has ended: one compiled law (:func:`_tracking_law`)
that reads the plan and the gains from the tail of the forced system's
parameter vector, saturated at the torque limit, integrated by the package's
:class:`~spatial_pendulum.integrate.Integrator`.
"""

from __future__ import annotations

import math
import time
import types
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numba as nb
import numpy as np

from spatial_pendulum.analysis import control as C
from spatial_pendulum.errors import MissingDependency, ParameterError
from spatial_pendulum.integrate import DOP853, Integrator, Solver
from spatial_pendulum.integrate.signatures import EVENT_SIGNATURE
from spatial_pendulum.model import _equations as _eq
from spatial_pendulum.model import forces as F
from spatial_pendulum.model.compiled import Model
from spatial_pendulum.model.params import PendulumParams

#: The most collocation intervals of a plan (its NLP has 5 (n + 1) unknowns and
#: 4 n defects, a sparse KKT system; about 250 intervals solve in about 0.5 s).
MAX_INTERVALS = 2000
#: The most IPOPT iterations a plan may ask for.
MAX_ITER = 5000
#: Collocation intervals a small-oscillation period of the hanging pendulum where
#: ``intervals`` is not given (the trapezoid's error: docs/swing_plan.md).
NODES_PER_PERIOD = 60
#: Weight of the rate of u in the objective, relative to u^2 (per s^2).
RATE_WEIGHT = 1e-3
#: Weight of the effort in the minimum-time objective (T / horizon + this x the
#: effort objective): a regularisation that keeps the bang-bang plan smooth.
TIME_EFFORT = 1e-2
#: What a tracked run that exhausts its step budget advises (``control.check_run``).
TRACK_ADVICE = "lower the LQR's weights q / r of track"


def _casadi() -> Any:
    try:
        import casadi
    except ImportError:
        raise MissingDependency("the swing-up planner needs CasADi: pip install "
                                "'spatial-pendulum[plan]'") from None
    return casadi


class _CasadiMath:
    """The functions of ``math`` the generated code calls, on CasADi symbols."""

    def __init__(self, ca: Any):
        self.sin, self.cos, self.tanh, self.sqrt = ca.sin, ca.cos, ca.tanh, ca.sqrt


def _on_casadi(fn: Any, ca: Any, **names: Any) -> Any:
    """The pure-Python function ``fn`` (a generated one, or a numba function's
    ``py_func``) with ``math`` and ``names`` bound to CasADi's versions."""
    glob = dict(fn.__globals__)
    glob["math"] = _CasadiMath(ca)
    glob.update(names)
    return types.FunctionType(fn.__code__, glob, fn.__name__, fn.__defaults__,
                              fn.__closure__)


def casadi_field(model: Model) -> Any:
    """The forced field ``f(x, u)`` of ``model`` (4 states, the torque on joint 1)
    as a ``casadi.Function``: the generated ``rhs`` then ``apply_forces`` of the
    forces layer, the very code the compiled forced system runs, on SX symbols."""
    ca = _casadi()
    forces = model.forces if model.forces is not None else F.Forces()
    if forces.motor is not None:
        raise ParameterError("the swing-up planner drives joint 1 by its torque: plan "
                             "on a model without a motor (Model.forces.motor = None)")
    p = [float(v) for v in F.Forces(forces.friction).vector(model.params)]
    x = ca.SX.sym("x", 4)
    u = ca.SX.sym("u")
    y = np.array([x[i] for i in range(4)], dtype=object)
    out = np.zeros(4, dtype=object)
    _on_casadi(_eq.rhs, ca)(0.0, y, p, out)
    apply = _on_casadi(F.apply_forces.py_func, ca,
                       _joint_forces=_on_casadi(_eq.joint_forces, ca),
                       _mass=_on_casadi(_eq.mass_matrix, ca),
                       _dissipation=_on_casadi(_eq.dissipation, ca))
    apply(0.0, y, p, out, u, 0.0)
    return ca.Function("f", [x, u], [ca.vertcat(*out)], ["x", "u"], ["dx"])


# ------------------------------------------------------------------------ plan
@dataclass(frozen=True)
class Plan:
    """A planned swing-up: nodes of the collocation.

    Attributes
    ----------
    t : ndarray (n + 1,)
        [s], equal intervals.
    y : ndarray (n + 1, 4)
        The planned state at the nodes.
    u : ndarray (n + 1,)
        The planned torque on joint 1 [N m] (linear between the nodes).
    limit, arm_travel, reference : float
        The torque limit [N m], the arm's travel [rad] about ``reference`` [rad].
    defect : float
        max abs of the collocation defects at the solution.
    iterations : int
    solve_time : float
        Wall time of the transcription and IPOPT [s].
    """

    t: np.ndarray
    y: np.ndarray
    u: np.ndarray
    limit: float
    arm_travel: float
    reference: float
    defect: float
    iterations: int
    solve_time: float

    def __post_init__(self) -> None:
        for name in ("t", "y", "u"):
            getattr(self, name).flags.writeable = False

    @property
    def horizon(self) -> float:
        return float(self.t[-1] - self.t[0])

    @property
    def max_arm(self) -> float:
        """max abs(theta - reference) at the nodes [rad]."""
        return float(np.max(np.abs(self.y[:, 0] - self.reference)))

    @property
    def max_torque(self) -> float:
        return float(np.max(np.abs(self.u)))


def _positive(name: str, value: Any, unit: str) -> float:
    ok = isinstance(value, int | float) and not isinstance(value, bool)
    if not ok or not math.isfinite(value) or value <= 0:
        raise ParameterError(f"{name} must be a finite number > 0 [{unit}], got {value!r}")
    return float(value)


def _count(name: str, value: Any, low: int, high: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise ParameterError(f"{name} must be an integer in [{low}, {high}], got {value!r}")
    return value


def _fraction(name: str, value: Any) -> float:
    ok = isinstance(value, int | float) and not isinstance(value, bool)
    if not ok or not 0 < value <= 1:
        raise ParameterError(f"{name} must be a number in (0, 1], got {value!r}")
    return float(value)


def plan_swing_up(system: Model | PendulumParams, limit: float, arm_travel: float,
                  horizon: float, *, intervals: int | None = None,
                  reference: float | None = None, objective: str = "effort",
                  torque_margin: float = 0.9, travel_margin: float = 0.9,
                  max_iter: int = 1000, tol: float = 1e-8) -> Plan:
    """Plan a swing-up from rest hanging to rest upright within ``abs(u) <=
    torque_margin * limit`` and ``abs(theta - reference) <= travel_margin *
    arm_travel`` (module docstring); the margins leave the tracking feedback its
    headroom.

    ``objective``: "effort" (the horizon fixed, the least integral of u^2) or
    "time" (the least final time T <= horizon, with a little of the effort as
    regularisation; solved from the effort plan of the horizon). ``intervals``
    (default: :data:`NODES_PER_PERIOD` a small-oscillation period of the hanging
    pendulum over the horizon) at most :data:`MAX_INTERVALS`, ``max_iter`` (of
    each IPOPT solve) at most :data:`MAX_ITER`: the work is bounded before it
    starts. ``reference``: the arm angle of the start and of the end (default: the
    hanging equilibrium's). A request IPOPT finds no plan for (a torque limit too
    small for the horizon, say; IPOPT's verdict is local, from the guess of
    :func:`_guess`) is a one-line :class:`ParameterError`."""
    model = C.controlled_model(system)
    limit = _positive("limit", limit, "N m")
    arm_travel = _positive("arm_travel", arm_travel, "rad")
    horizon = _positive("horizon", horizon, "s")
    if objective not in ("effort", "time"):
        raise ParameterError(f'objective must be "effort" or "time", got {objective!r}')
    w0 = _hanging_rate(model)
    if intervals is None:
        intervals = min(MAX_INTERVALS, max(4, math.ceil(
            NODES_PER_PERIOD * horizon * w0 / (2 * math.pi))))
    n = _count("intervals", intervals, 4, MAX_INTERVALS)
    max_iter = _count("max_iter", max_iter, 1, MAX_ITER)
    torque_margin = _fraction("torque_margin", torque_margin)
    travel_margin = _fraction("travel_margin", travel_margin)
    tol = _positive("tol", tol, "1")
    hang = C.equilibrium(model, "hanging")
    top = C.equilibrium(model, "inverted").phi
    if reference is not None and not (isinstance(reference, int | float)
                                      and not isinstance(reference, bool)
                                      and math.isfinite(reference)):
        raise ParameterError(f"reference must be a finite arm angle [rad] or None, got "
                             f"{reference!r}")
    ref = hang.theta if reference is None else float(reference)
    ca = _casadi()
    start = time.perf_counter()
    problem = _Problem(ca, casadi_field(model).map(n + 1), n, horizon, ref, hang.phi, top,
                       torque_margin * limit, travel_margin * arm_travel,
                       {"max_iter": max_iter, "tol": tol, "constr_viol_tol": tol,
                        "print_level": 0, "sb": "yes"})
    what = (f"no swing-up within the torque limit {limit:.4g} N m and the arm travel "
            f"{arm_travel:.4g} rad in {horizon:.4g} s")
    xs, us, T, iters = problem.solve(_guess(n, ref, hang.phi, top, w0 * horizon), None,
                                     what)
    if objective == "time":
        xs, us, T, more = problem.solve((xs, us), horizon, what)
        iters += more
    elapsed = time.perf_counter() - start
    h = T / n
    dxs = np.array(ca.evalf(problem.f(ca.DM(xs.T), ca.DM(us[None, :]))))
    defect = np.max(np.abs(xs[1:].T - xs[:-1].T - h / 2 * (dxs[:, 1:] + dxs[:, :-1])))
    return Plan(t=h * np.arange(n + 1), y=xs, u=us, limit=limit, arm_travel=arm_travel,
                reference=ref, defect=float(defect), iterations=iters, solve_time=elapsed)


def _hanging_rate(model: Model) -> float:
    """The fastest small-oscillation rate about the hanging equilibrium [rad/s]."""
    w = np.abs(np.linalg.eigvals(C.plant(model, "hanging").A).imag)
    return float(np.max(w)) if np.max(w) > 0 else 2 * math.pi


def _guess(n: int, ref: float, phi0: float, top: float, cycles: float
           ) -> tuple[np.ndarray, np.ndarray]:
    """The first guess: the arm at rest at ``ref``, phi swinging at the hanging rate
    with an amplitude that grows linearly to the top (``cycles``: rate x horizon)."""
    s = np.linspace(0.0, 1.0, n + 1)
    x = np.zeros((n + 1, 4))
    x[:, 0] = ref
    x[:, 1] = phi0 + (top - phi0) * s * (1 - np.cos(cycles * s)) / 2
    x[-1, 1] = top
    return x, np.zeros(n + 1)


class _Problem:
    """The transcription (module docstring) of one request: :meth:`solve` with a
    fixed horizon (minimum effort) or a free final time up to it (minimum time)."""

    def __init__(self, ca: Any, f: Any, n: int, horizon: float, ref: float, phi0: float,
                 top: float, umax: float, amax: float, options: dict[str, Any]):
        self.ca, self.f, self.n, self.horizon = ca, f, n, horizon
        self.ref, self.phi0, self.top, self.umax, self.amax = ref, phi0, top, umax, amax
        self.options = options

    def solve(self, guess: tuple[np.ndarray, np.ndarray], free: float | None, what: str
              ) -> tuple[np.ndarray, np.ndarray, float, int]:
        """(nodes (n + 1, 4), u (n + 1,), T, IPOPT's iterations); ``free``: the upper
        bound of a free final time (None: T = the horizon, minimum effort)."""
        ca, n = self.ca, self.n
        opti = ca.Opti()
        X = opti.variable(4, n + 1)
        U = opti.variable(1, n + 1)
        if free is not None:
            T = opti.variable()
            opti.subject_to(opti.bounded(0.05 * free, T, free))
            opti.set_initial(T, free)
        else:
            T = self.horizon
        h = T / n
        dX = self.f(X, U)
        opti.subject_to(X[:, 1:] - X[:, :-1] - h / 2 * (dX[:, 1:] + dX[:, :-1]) == 0)
        opti.subject_to(X[:, 0] == ca.DM([self.ref, self.phi0, 0.0, 0.0]))
        opti.subject_to(X[:, n] == ca.DM([self.ref, self.top, 0.0, 0.0]))
        opti.subject_to(opti.bounded(-self.umax, U, self.umax))
        opti.subject_to(opti.bounded(self.ref - self.amax, X[0, :], self.ref + self.amax))
        u2 = U ** 2
        effort = h * (ca.sum2(u2) - (u2[0] + u2[n]) / 2)
        rate = ca.sumsqr(U[1:] - U[:-1]) / h
        regular = (effort + RATE_WEIGHT * rate) / (self.umax ** 2 * self.horizon)
        opti.minimize(regular if free is None else T / free + TIME_EFFORT * regular)
        opti.set_initial(X, guess[0].T)
        opti.set_initial(U, guess[1][None, :])
        opti.solver("ipopt", {"print_time": False}, self.options)
        try:
            sol = opti.solve()
        except RuntimeError:
            stats = opti.stats()
            raise ParameterError(
                f"{what} (IPOPT, {'minimum time' if free else 'minimum effort'}: "
                f"{stats.get('return_status', 'failed')} after "
                f"{stats.get('iter_count', '?')} iterations): lengthen the horizon, raise "
                "the limit or the travel") from None
        xs = np.array(sol.value(X)).T
        us = np.atleast_1d(np.array(sol.value(U))).ravel()
        t_end = float(sol.value(T)) if free is not None else self.horizon
        return xs, us, t_end, int(opti.stats()["iter_count"])


# -------------------------------------------------------------------- tracking
def plan_linearisation(model: Model, plan: Plan) -> tuple[np.ndarray, np.ndarray]:
    """(A_k, B_k) of the forced field at the plan's nodes (CasADi's exact
    Jacobians of :func:`casadi_field`): arrays (n + 1, 4, 4) and (n + 1, 4)."""
    ca = _casadi()
    f = casadi_field(model)
    x, u = ca.SX.sym("x", 4), ca.SX.sym("u")
    dx = f(x, u)
    jac = ca.Function("linearised", [x, u], [ca.jacobian(dx, x), ca.jacobian(dx, u)])
    A = np.empty((plan.t.size, 4, 4))
    B = np.empty((plan.t.size, 4))
    for k in range(plan.t.size):
        a, b = jac(plan.y[k], plan.u[k])
        A[k], B[k] = np.array(a), np.array(b).ravel()
    return A, B


def tracking_gains(model: Model, plan: Plan, final: C.LQR) -> np.ndarray:
    """The gains K_k (n + 1, 4) of the time-varying LQR about the plan: the discrete
    Riccati recursion backwards over the intervals, each the zero-order-hold
    discretisation (``scipy.linalg.expm`` of [[A, B], [0, 0]] h) of the linearisation
    at its start, with ``final``'s weights, from ``final``'s Riccati solution at the
    end (where the inverted LQR takes over)."""
    from scipy.linalg import expm

    A, B = plan_linearisation(model, plan)
    Q, R = final.Q, final.R
    S = final.S
    K = np.empty((plan.t.size, 4))
    K[-1] = final.K[0]
    h = float(plan.t[1] - plan.t[0])
    for k in range(plan.t.size - 2, -1, -1):
        Mx = np.zeros((5, 5))
        Mx[:4, :4], Mx[:4, 4] = A[k], B[k]
        E = expm(Mx * h)
        Ad, Bd = E[:4, :4], E[:4, 4:]
        G = np.linalg.solve(R * h + Bd.T @ S @ Bd, Bd.T @ S @ Ad)
        K[k] = G[0]
        S = Q * h + Ad.T @ S @ (Ad - Bd @ G)
        S = (S + S.T) / 2
    return K


@nb.njit(EVENT_SIGNATURE, cache=True, error_model="numpy")
def _tracking_law(t, y, p):  # pragma: no cover - compiled
    """u_plan(t) - K(t) (y - y_plan(t)) during the plan (linear between its nodes),
    then -K_f (y - y_f) with the angle errors wrapped. Its data are the tail of p:
    p[-1] is where it starts; there n, t_0..t_n, y (4 (n + 1)), u, K (4 (n + 1)),
    K_f (4), y_f (4)."""
    s = int(p[p.size - 1])
    n1 = int(p[s])
    ts = s + 1
    ys = ts + n1
    us = ys + 4 * n1
    ks = us + n1
    fs = ks + 4 * n1
    if t >= p[ts + n1 - 1]:
        u = 0.0
        for j in range(4):
            e = y[j] - p[fs + 4 + j]
            if j < 2:
                e = e - 2 * math.pi * math.floor((e + math.pi) / (2 * math.pi))
            u -= p[fs + j] * e
        return u
    h = (p[ts + n1 - 1] - p[ts]) / (n1 - 1)
    k = int((t - p[ts]) / h)
    k = min(max(k, 0), n1 - 2)
    w = (t - p[ts + k]) / h
    u = (1 - w) * p[us + k] + w * p[us + k + 1]
    for j in range(4):
        ref = (1 - w) * p[ys + 4 * k + j] + w * p[ys + 4 * (k + 1) + j]
        gain = (1 - w) * p[ks + 4 * k + j] + w * p[ks + 4 * (k + 1) + j]
        u -= gain * (y[j] - ref)
    return u


@dataclass(frozen=True)
class PlannedSwingUp:
    """A planned swing-up and its tracked run.

    Attributes
    ----------
    plan : Plan
    run : ControlledRun
        The closed loop on the nonlinear pendulum (``switch_time``: the plan's end,
        where the inverted LQR takes over).
    gains : ndarray (n + 1, 4)
        The time-varying LQR's gains at the plan's nodes.
    lqr : LQR
        The inverted LQR after the plan.
    outcome : SwingUpOutcome
        The tracked run judged as every swing-up is (``control.swing_up_outcome``)
        against the plan's limit, travel and reference.
    """

    plan: Plan
    run: C.ControlledRun
    gains: np.ndarray
    lqr: C.LQR
    outcome: C.SwingUpOutcome

    @property
    def max_arm(self) -> float:
        """max abs(theta - reference) of the tracked run [rad]
        (``outcome.arm_travel_used``)."""
        return self.outcome.arm_travel_used

    @property
    def success(self) -> bool:
        """Upright at the end, the arm within its travel and the torque within its
        limit all along the tracked run: ``outcome.success``."""
        return self.outcome.success


def track(model: Model | PendulumParams, plan: Plan, t_end: float, *,
          q: Sequence[float] | None = None, r: float | None = None,
          solver: Solver | None = None, output_dt: float = C.OUTPUT_DT) -> PlannedSwingUp:
    """Track ``plan`` on the nonlinear pendulum of ``model`` from its start to
    ``t_end`` (at least the plan's horizon): feedforward plus the time-varying LQR
    of weights ``q``, ``r`` during the plan, the inverted LQR about (reference, top)
    after it, the torque saturated at the plan's limit. The weights default to the
    package's (those of [control]): ``q = control.default_q(plan.arm_travel)``,
    ``r = 1 / plan.limit^2``."""
    model = C.controlled_model(model)
    t_end = _positive("t_end", t_end, "s")
    if t_end < plan.horizon:
        raise ParameterError(f"t_end must be at least the plan's horizon "
                             f"{plan.horizon:.4g} s, got {t_end!r}")
    inverted = C.plant(model, "inverted")
    final = C.lqr(inverted, C.default_q(plan.arm_travel) if q is None else q,
                  1.0 / plan.limit**2 if r is None else r)
    K = tracking_gains(model, plan, final)
    y_f = np.array([plan.reference, inverted.equilibrium.phi, 0.0, 0.0])
    forces = C.run_forces(model, F.Torque.law(_tracking_law, limit=plan.limit))
    base = Model(model.params, forces).forced_system()
    data = np.concatenate([[float(plan.t.size)], plan.t, plan.y.ravel(), plan.u,
                           K.ravel(), final.K[0], y_f])
    system = base.with_p(np.concatenate([base.p, data, [float(base.p.size)]]))
    solver = C.bounded_solver(solver or DOP853(rtol=1e-10, atol=1e-10), t_end)
    grid = C.sample_grid(0.0, t_end, output_dt, "the planned swing-up")
    grid[-1] = t_end  # not a rounding past it
    run = Integrator(system, solver, [*plan.y[0], 0.0, 0.0], t_end, saveat=grid)
    run.advance()
    sol = run.solution()
    C.check_run(sol, "planned swing-up", run, TRACK_ADVICE)
    result = C.controlled_run([(sol, system, grid)], forces, plan.horizon)
    K.flags.writeable = False
    outcome = C.swing_up_outcome(result, model, limit=plan.limit, arm_travel=plan.arm_travel,
                                 arm_reference=plan.reference,
                                 top=inverted.equilibrium.phi)
    return PlannedSwingUp(plan, result, K, final, outcome)


def swing_up_planned(system: Model | PendulumParams, limit: float, arm_travel: float,
                     horizon: float, t_end: float | None = None, **options: Any
                     ) -> PlannedSwingUp:
    """:func:`plan_swing_up` then :func:`track` to ``t_end`` (default: the horizon
    and 2 s of balancing). ``options``: those of :func:`plan_swing_up`."""
    plan = plan_swing_up(system, limit, arm_travel, horizon, **options)
    return track(system, plan, plan.horizon + 2.0 if t_end is None else t_end)
