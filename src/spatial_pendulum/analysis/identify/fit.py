"""Parameters of the pendulum fitted to a recorded run, with honest uncertainties.

:func:`identify` minimises, with :func:`scipy.optimize.least_squares` (``trf``), the
sum of squares of the residuals ``r = w_c (y_c(t_i; theta) - y_c,recorded(t_i))``
over the record's samples ``t_i`` and channels ``c`` (theta and phi, and theta_dot
and phi_dot where the record has them; ``w_c = 1 / noise_c``, 1 by default), the
model started at the record's first sample. Its Jacobian is the forward
sensitivities integrated with the run (:mod:`.sensitivity`), never finite
differences of whole runs (the residuals of a trial point from a plain run, the run
of y with its sensitivities where the Jacobian is asked for). A trial point outside
the admissible parameters (a negative mass, a centre of mass off the rod, moments
that break the triangle inequality) is refused by the owners' checks and given
non-finite residuals, which ``least_squares`` answers by shrinking its trust region:
every model it accepts is one :class:`~spatial_pendulum.model.params.PendulumParams`
accepts.

**Uncertainty.** At the optimum, with ``m`` residuals, ``k`` parameters and
``s^2 = RSS / (m - k)``, the covariance is ``s^2 (J^T J)^-1``, computed from the SVD
of the column-scaled Jacobian ``J D^-1`` (D the column norms, so that its singular
values do not depend on the parameters' units). A direction whose singular value is
below ``rcond`` times the largest is one the record does not determine: the
parameters with a component of at least :data:`INVOLVED` in it are reported as not
determined (no value, no error bar; :attr:`Identification.advice` says what
experiment would determine them), and the covariance of the others is that of the
remaining directions (the pseudo-inverse). A column that is zero (the record does
not depend on the parameter at all) is such a direction by itself.

``rcond`` defaults to 1e-6: the sensitivities carry the relative error of the run's
tolerances (1e-10 by default) and of the differences of the field, so an exactly
degenerate direction shows as a ratio of 1e-10 or less (measured 5e-13 on masses
scaled together); a ratio above 1e-6 is a direction the record does see, whose
error bar the covariance then states.

The covariance assumes independent errors of one standard deviation per channel:
equal in every channel without ``noise`` (then ``s`` is their common estimate);
:attr:`Identification.channel_rms` shows whether the channels agree.
"""

from __future__ import annotations

import math
import numbers
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from spatial_pendulum.analysis.identify import sensitivity as _sens
from spatial_pendulum.analysis.identify.parameters import (
    FitParameter,
    Setup,
    parse_fit,
)
from spatial_pendulum.errors import ConfigError, ParameterError, RunFailed, SolverError
from spatial_pendulum.integrate import solve
from spatial_pendulum.integrate.budget import FLOAT, Cost
from spatial_pendulum.io.config import RunConfig
from spatial_pendulum.io.runfile import RunFile, read_run
from spatial_pendulum.model import _equations as _eq
from spatial_pendulum.model.compiled import Model
from spatial_pendulum.model.forces import Forces
from spatial_pendulum.model.params import PendulumParams, show
from spatial_pendulum.simulation.simulate import solver_for

__all__ = ["INVOLVED", "RCOND", "Identification", "NullDirection", "identify", "read_record"]

#: Default threshold of the relative singular values (module docstring).
RCOND = 1e-6
#: Smallest component of a parameter in a null direction that names it there.
INVOLVED = 0.2
#: Relative standard error at and above which a parameter counts as not determined:
#: the record cannot tell its value from 0 or from twice it.
WEAK = 1.0
#: Default most evaluations of the residuals (each one run with its sensitivities).
MAX_EVALUATIONS = 100
#: The columns a record must have, and those it may have.
ANGLES = ("t", *_eq.STATE[:2])
RATES = _eq.STATE[2:]
#: The stencils of d f / d theta, tried in turn (offsets in steps h, coefficients
#: times 1/h): fourth-order central differences; second-order central; second-order
#: one-sided forward and backward (where theta sits at a bound: friction at 0, which
#: enters linearly, so that they are exact there).
STENCILS = (((-2, -1, 1, 2), (1 / 12, -8 / 12, 8 / 12, -1 / 12)),
            ((-1, 1), (-0.5, 0.5)),
            ((0, 1, 2), (-1.5, 2.0, -0.5)),
            ((0, -1, -2), (1.5, -2.0, 0.5)))
#: The step of the stencils relative to abs(theta) (itself where theta = 0): the
#: truncation error of the fourth-order stencil is h^4/30 f^(5), 3e-14 relative, and
#: its rounding eps / h = 2e-13, smooth in (t, y) (the step eps^(1/3) of the
#: second-order differences leaves a rounding noise of 2e-11 that the step size
#: control of a run at tolerance 1e-10 sees: four times the steps).
STENCIL_STEP = 1e-3
#: The ratio of the channels' RMS beyond which a note says that equal weights are
#: wrong (the RMS of 150 samples of one noise differ by 6 %).
UNEQUAL = 3.0
#: The solver tolerances where the configuration names none (those of simulate).
DEFAULT_TOLERANCE = 1e-10
#: The motion of a joint below which the advice says that it barely moves: its
#: rate's RMS below this fraction of the other joint's.
STILL_FRACTION = 0.05


# ------------------------------------------------------------------------ the record
@dataclass(frozen=True)
class Record:
    """The samples of a recorded run: times and the channels it has."""

    t: np.ndarray
    channels: Mapping[str, np.ndarray]
    source: str = "<data>"

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self.channels)


def read_record(data: Any) -> Record:
    """A record from a run file's path (CSV or NetCDF, :func:`read_run` with the
    columns ``t, theta, phi`` and, where present, ``theta_dot, phi_dot``), a
    :class:`RunFile`, or a mapping of those columns to arrays; checked: numbers,
    finite, times increasing, at least two samples."""
    if isinstance(data, str | os.PathLike):
        data = read_run(data, columns=ANGLES, optional=RATES)
    if isinstance(data, RunFile):
        source, columns = str(data.path), data.data
    elif isinstance(data, Mapping):
        source, columns = "<data>", data
    else:
        raise ConfigError(f"data must be a run file's path, a RunFile or a mapping of "
                          f"columns {', '.join(ANGLES + RATES)}, got {type(data).__name__}")
    missing = [c for c in ANGLES if c not in columns]
    if missing:
        raise ConfigError(f"record {source}: lacks the column(s) {', '.join(missing)}; "
                          f"expected {', '.join(ANGLES)} and optionally {', '.join(RATES)}")
    arrays: dict[str, np.ndarray] = {}
    for name in (*ANGLES, *RATES):
        if name not in columns:
            continue
        try:
            a = np.array(columns[name], dtype=np.float64)
        except (TypeError, ValueError):
            raise ConfigError(f"record {source}: column {name!r} is not numbers") from None
        if a.ndim != 1 or a.size != np.size(columns["t"]):
            raise ConfigError(f"record {source}: column {name!r} must be 1-D with one value "
                              f"per time, got shape {a.shape}")
        bad = np.flatnonzero(~np.isfinite(a))
        if bad.size:
            raise ConfigError(f"record {source}: column {name!r} is not finite at sample "
                              f"{int(bad[0])}")
        a.flags.writeable = False
        arrays[name] = a
    t = arrays.pop("t")
    if t.size < 2:
        raise ConfigError(f"record {source}: has {t.size} sample(s), at least 2 needed")
    if np.any(np.diff(t) <= 0):
        i = int(np.flatnonzero(np.diff(t) <= 0)[0])
        raise ConfigError(f"record {source}: times must increase, t = {float(t[i + 1])!r} s "
                          f"follows t = {float(t[i])!r} s")
    return Record(t, MappingProxyType(arrays), source)


# ------------------------------------------------------------------------ the result
@dataclass(frozen=True)
class NullDirection:
    """A direction of the parameters that the record does not determine."""

    singular_value: float  # relative to the largest, of the column-scaled Jacobian
    components: Mapping[str, float]  # by parameter (column-scaled, unit length)
    advice: str


@dataclass(frozen=True)
class Identification:
    """The result of :func:`identify` (arrays read-only).

    ``values`` are the estimates; where ``determined`` is False the record does not
    determine the parameter, its ``standard_errors`` entry is NaN and
    :meth:`estimate` is None: read :attr:`null_directions` and :attr:`advice`.
    """

    names: tuple[str, ...]
    units: tuple[str, ...]
    entries: tuple[tuple[str, ...], ...]
    initial_values: np.ndarray
    values: np.ndarray
    standard_errors: np.ndarray
    determined: tuple[bool, ...]
    covariance: np.ndarray
    singular_values: np.ndarray
    null_directions: tuple[NullDirection, ...]
    weak: tuple[str, ...]
    advice: tuple[str, ...]
    residual_std: float
    channel_rms: Mapping[str, float]
    residuals: int
    samples: int
    success: bool
    message: str
    evaluations: int
    jacobians: int
    field_evaluations: int
    setup: Setup = field(repr=False)
    rcond: float = RCOND
    notes: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        for name in ("initial_values", "values", "standard_errors", "covariance",
                     "singular_values"):
            a = np.array(getattr(self, name), dtype=np.float64)
            a.flags.writeable = False
            object.__setattr__(self, name, a)
        object.__setattr__(self, "channel_rms", MappingProxyType(dict(self.channel_rms)))

    @property
    def params(self) -> PendulumParams:
        """The fitted parameters (the not-determined ones at their last value)."""
        return self.setup.params

    @property
    def forces(self) -> Forces:
        return self.setup.forces

    @property
    def y0(self) -> tuple[float, ...]:
        return self.setup.y0

    def estimate(self, name: str) -> tuple[float, float] | None:
        """(value, standard error) of ``name``, or None where it is not determined."""
        i = self.names.index(name)
        if not self.determined[i]:
            return None
        return float(self.values[i]), float(self.standard_errors[i])

    def to_dict(self) -> dict[str, Any]:
        """Plain data for JSON (a not determined value and its error as null)."""
        params = []
        for i, name in enumerate(self.names):
            ok = self.determined[i]
            params.append({
                "name": name, "unit": self.units[i], "entries": list(self.entries[i]),
                "initial": float(self.initial_values[i]),
                "value": float(self.values[i]) if ok else None,
                "standard_error": (float(self.standard_errors[i])
                                   if math.isfinite(self.standard_errors[i]) else None),
                "determined": ok,
                **({} if ok else {"last_value": float(self.values[i])}),
            })
        return {
            "parameters": params,
            "covariance": [[None if not math.isfinite(v) else float(v) for v in row]
                           for row in self.covariance],
            "singular_values": [float(v) for v in self.singular_values],
            "rcond": self.rcond,
            "null_directions": [{"singular_value": d.singular_value,
                                 "components": dict(d.components), "advice": d.advice}
                                for d in self.null_directions],
            "weak": list(self.weak), "advice": list(self.advice),
            "residual_std": self.residual_std, "channel_rms": dict(self.channel_rms),
            "residuals": self.residuals, "samples": self.samples,
            "success": self.success, "message": self.message,
            "evaluations": self.evaluations, "jacobians": self.jacobians,
            "field_evaluations": self.field_evaluations, "notes": list(self.notes),
        }

    def lines(self) -> list[str]:
        """The result in words, one parameter a line."""
        out = []
        for i, name in enumerate(self.names):
            unit = f" {self.units[i]}" if self.units[i] else ""
            if self.determined[i]:
                out.append(f"{name} = {self.values[i]:.6g} +- {self.standard_errors[i]:.2g}"
                           f"{unit}")
            elif name in self.weak:
                out.append(f"{name}: not determined by this record ({self.values[i]:.3g} +- "
                           f"{self.standard_errors[i]:.2g}{unit}: the error exceeds the value)")
            else:
                out.append(f"{name}: not determined by this record (last value "
                           f"{self.values[i]:.6g}{unit})")
        rms = ", ".join(f"{k} {v:.3g}" for k, v in self.channel_rms.items())
        out.append(f"residual std {self.residual_std:.3g} ({self.residuals} residuals, "
                   f"{len(self.names)} parameters); RMS by channel: {rms}")
        out.append("relative singular values: "
                   + ", ".join(f"{v:.2g}" for v in self.singular_values))
        out += [f"advice: {a}" for a in self.advice]
        out += [f"note: {n}" for n in self.notes]
        out.append(f"{'converged' if self.success else 'NOT converged'}: {self.message} "
                   f"({self.evaluations} evaluations, {self.jacobians} Jacobians, "
                   f"{self.field_evaluations} evaluations of the pendulum's field)")
        return out


# ------------------------------------------------------------------------ the fit
def _model_of(source: Any) -> tuple[Model, Mapping[str, Any], tuple[float, ...] | None]:
    """The model, the solver settings and the initial state of a configuration, a
    Model or a PendulumParams."""
    if isinstance(source, RunConfig):
        return source.model(), source.solver, tuple(source.y0)
    if isinstance(source, PendulumParams):
        return Model(source), {}, None
    if isinstance(source, Model):
        return source, {}, None
    raise ParameterError(f"identify needs a RunConfig, a Model or a PendulumParams, got "
                         f"{type(source).__name__}")


def _evaluations(value: Any) -> int:
    if (isinstance(value, bool) or not isinstance(value, numbers.Integral)
            or not 1 <= int(value) <= 10**6):
        raise ParameterError(f"max_evaluations must be an integer in [1, 1e6], got "
                             f"{show(value)}")
    return int(value)


def _noise(value: Any, channels: tuple[str, ...]) -> dict[str, float]:
    if value is None:
        return dict.fromkeys(channels, 1.0)
    if not isinstance(value, Mapping):
        raise ParameterError(f"noise must map channels ({', '.join(channels)}) to standard "
                             f"deviations, got {show(value)}")
    unknown = [k for k in value if k not in channels]
    if unknown:
        raise ParameterError(f"noise: unknown channel {show(unknown[0])}; the record has "
                             f"{', '.join(channels)}")
    missing = [c for c in channels if c not in value]
    if missing:
        raise ParameterError(f"noise must give every channel of the record, missing "
                             f"{', '.join(missing)}")
    out = {}
    for c in channels:
        v = value[c]
        if isinstance(v, bool) or not isinstance(v, numbers.Real) or not (
                math.isfinite(float(v)) and float(v) > 0):
            raise ParameterError(f"noise[{c!r}] must be a finite number > 0, got {show(v)}")
        out[c] = float(v)
    return out


class _Problem:
    """The residuals and their sensitivities of one record, model and fit."""

    def __init__(self, setup: Setup, fit: tuple[FitParameter, ...], record: Record,
                 solver: Any, weights: Mapping[str, float], forced: bool):
        self.setup, self.record, self.solver, self.forced = setup, record, solver, forced
        self.fit = fit
        # columns: the parameters of p first, then those of the initial state
        self.order = [i for i, f in enumerate(fit) if not f.initial] + \
                     [i for i, f in enumerate(fit) if f.initial]
        self.kp = sum(not f.initial for f in fit)
        self.channels = record.names
        self.state_index = [_eq.STATE.index(c) for c in self.channels]
        self.w = np.array([weights[c] for c in self.channels])
        self.equal_weights = bool(np.all(self.w == self.w[0]))
        self.data = np.column_stack([record.channels[c] for c in self.channels])
        fitted_initial = {f.field for f in fit if f.initial}
        # a channel started at its recorded first value, not fitted: residual 0 at t0
        self.mask = np.ones(self.data.shape, dtype=bool)
        for j, c in enumerate(self.channels):
            if c not in fitted_initial:
                self.mask[0, j] = False
        self.size = int(self.mask.sum())
        self.runs = 0  # runs of (y, S)
        self.plain_runs = 0  # runs of y alone
        self.error: Exception | None = None  # why the last point had no run, where said
        self.field_evaluations = 0
        self._cache: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    def _system(self, setup: Setup) -> Any:
        model = Model(setup.params, setup.forces)
        if self.forced:
            return model.forced_system(balance=False)
        return model.system()

    def _stencil(self, setup: Setup, par: FitParameter) -> tuple[np.ndarray, np.ndarray]:
        """The parameter vectors and weights of d f / d par (:data:`STENCILS`): the
        first whose points are all admissible."""
        v = par.value(setup)
        h = STENCIL_STEP * abs(v) if v != 0.0 else STENCIL_STEP
        base = setup.vector(self.forced)
        for offsets, coefficients in STENCILS:
            points = setup.vectors_at(par, [v + i * h for i in offsets], self.forced)
            if points is not None:
                pad = _sens.STENCIL - len(offsets)
                return (np.vstack([points, np.tile(base, (pad, 1))]),
                        np.array([c / h for c in coefficients] + [0.0] * pad))
        raise ParameterError(f"{par.name} = {v!r}: no admissible value within {2 * h:.2g} of "
                             "it on either side, so its sensitivity is undefined")

    def run(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """(residuals, Jacobian) at ``x``; None where the model is not admissible or
        its run fails."""
        if self._cache is not None and np.array_equal(self._cache[0], x):
            return self._cache[1], self._cache[2]
        try:
            setup = self.setup.with_values(self.fit, x)
        except ParameterError:
            return None
        system = self._system(setup)
        p = setup.vector(self.forced)
        p_params = [self.fit[i] for i in self.order[:self.kp]]
        try:
            stencils = [self._stencil(setup, par) for par in p_params]
        except ParameterError as exc:
            self.error = exc
            return None
        k = len(self.fit)
        aug = _sens.augmented_p(
            p, np.array([q for q, _ in stencils]).reshape(-1, _sens.STENCIL, p.size),
            np.array([w for _, w in stencils]).reshape(-1, _sens.STENCIL))
        points = sum(int(np.count_nonzero(w)) for _, w in stencils)
        sens = _sens.sensitivity_system(system, k, aug)
        n = system.n
        S0 = np.zeros((n, k))
        for col, i in enumerate(self.order):
            if self.fit[i].initial:
                S0[_eq.STATE.index(self.fit[i].field), col] = 1.0
        t = self.record.t
        try:
            sol = solve(sens, self.solver, _sens.sensitivity_state(np.array(setup.y0), S0),
                        float(t[-1]), t0=float(t[0]), saveat=t)
        except SolverError as exc:  # the solver refuses the system (one line)
            self.error = exc
            return None
        self.runs += 1
        automatic = system.jac is None or system.inputs is not None
        self.field_evaluations += int(sol.stats["nfev"]) * _sens.evaluations(
            n, points, automatic)
        if sol.status != 0 or sol.t.size != t.size:
            return None
        Y = sol.y[:, :n][:, self.state_index]
        S = sol.y[:, n:].reshape(t.size, n, k)[:, self.state_index, :]
        back = np.argsort(self.order)  # columns in the order of fit
        S = S[:, :, back]
        r = ((Y - self.data) * self.w)[self.mask]
        J = (S * self.w[None, :, None])[self.mask]
        if not (np.all(np.isfinite(r)) and np.all(np.isfinite(J))):
            return None
        self._cache = (np.array(x), r, J)
        return r, J

    def residuals(self, x: np.ndarray) -> np.ndarray:
        """The residuals at ``x`` from a plain run (no sensitivities: least_squares
        asks for the Jacobian only at the points it accepts, where :meth:`jacobian`
        runs (y, S)); NaN where the model is not admissible or its run fails."""
        if self._cache is not None and np.array_equal(self._cache[0], x):
            return self._cache[1]
        nan = np.full(self.size, np.nan)
        try:
            setup = self.setup.with_values(self.fit, x)
        except ParameterError:
            return nan
        system = self._system(setup)
        t = self.record.t
        try:
            sol = solve(system, self.solver, np.array(setup.y0), float(t[-1]),
                        t0=float(t[0]), saveat=t)
        except SolverError:
            return nan
        self.plain_runs += 1
        self.field_evaluations += int(sol.stats["nfev"])
        if sol.status != 0 or sol.t.size != t.size:
            return nan
        r = ((sol.y[:, self.state_index] - self.data) * self.w)[self.mask]
        return r if np.all(np.isfinite(r)) else nan

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        out = self.run(x)
        if out is None:  # least_squares asks only at points whose residuals were finite
            raise RunFailed("identify: the sensitivities failed at a point where the run "
                            "succeeded")
        return out[1]


def _cost(samples: int, residuals: int, k: int, max_evaluations: int) -> Cost:
    n = len(_eq.STATE)
    values = 2 * samples * (n + n * k) + 4 * residuals * k + 4 * residuals
    return Cost("identify", "the record's samples or the fitted parameters",
                f"{samples} samples x ({n} + {n} x {k}) sensitivities and a "
                f"{residuals} x {k} Jacobian", nbytes=values * FLOAT,
                steps=max_evaluations)


def _start(record: Record, y0: tuple[float, ...] | None) -> tuple[tuple[float, ...], list[str]]:
    """The initial state: the record's first sample, the rates it lacks from ``y0``."""
    notes = []
    state = []
    for i, name in enumerate(_eq.STATE):
        if name in record.channels:
            state.append(float(record.channels[name][0]))
        else:
            state.append(0.0 if y0 is None else float(y0[i]))
            notes.append(f"the record has no {name}: the run starts with {name} = "
                         f"{state[-1]!r} (from the configuration); fit initial.{name} if it "
                         "is not known")
    return tuple(state), notes


def identify(source: Any, data: Any, fit: Sequence[str] | str = ("joints.b1", "joints.b2"),
             *, fit_initial: bool = False, noise: Mapping[str, float] | None = None,
             rcond: float = RCOND,
             max_evaluations: int = MAX_EVALUATIONS, solver: Any = None,
             method: str | None = None, **options: Any) -> Identification:
    """Fit the parameters ``fit`` of ``source``'s model to the recorded run ``data``.

    Parameters
    ----------
    source : RunConfig, Model or PendulumParams
        The model and the initial guess of every fitted number (a configuration
        also gives its solver and the initial rates a record may lack).
    data : path, RunFile or mapping
        The record (:func:`read_record`): ``t, theta, phi`` [s, rad] and, where
        recorded, ``theta_dot, phi_dot`` [rad/s].
    fit_initial : bool
        Fit the initial state too (``initial.*``: every component not named in
        ``fit``), so that the noise of the record's first sample does not bias the
        fit; otherwise the run starts at that sample as recorded.
    fit : sequence of str or str
        The names (:func:`~spatial_pendulum.analysis.identify.parameters.fit_names`:
        ``body2.mass``, ``body2.com``, ``body2.inertia[2]``, ``joints.b1``,
        ``joints.coulomb2``, ``initial.phi``, ...), or one comma-separated string.
    noise : mapping, optional
        The standard deviation of each channel of the record (its weight is the
        inverse); default: equal in every channel, estimated from the residuals.
    rcond : float
        Relative singular value below which a direction counts as not determined.
    max_evaluations : int
        Most evaluations of the residuals (each one run with its sensitivities).
    solver, method, **options
        The solver, as :func:`~spatial_pendulum.simulate` takes it (default: the
        configuration's, else DOP853 with rtol = atol = 1e-10).

    Returns
    -------
    Identification
    """
    from scipy.optimize import least_squares

    model, settings, config_y0 = _model_of(source)
    record = read_record(data)
    start, notes = _start(record, config_y0)
    setup = Setup(model.params, model.forces if model.forces is not None else Forces(), start)
    chosen = parse_fit(fit, setup)
    if fit_initial:
        named = {par.name for par in chosen}
        extra = [f"initial.{c}" for c in _eq.STATE if f"initial.{c}" not in named]
        if extra:
            chosen += parse_fit(extra, setup)
    elif not any(par.initial for par in chosen):
        notes.append("the run starts at the record's first sample, its noise included, which "
                     "biases the fit: fit_initial (--fit-initial) fits the initial state too")
    rcond = float(rcond) if isinstance(rcond, numbers.Real) and not isinstance(rcond, bool) \
        else math.nan
    if not 0 < rcond < 1:
        raise ParameterError(f"rcond must be a number in (0, 1), got {show(rcond)}")
    evaluations = _evaluations(max_evaluations)
    weights = {c: 1.0 / s for c, s in _noise(noise, record.names).items()}
    for par in chosen:
        if not par.initial and not setup.entries(par):
            raise ParameterError(f"fit: {par.name} enters no equation of motion of this "
                                 "model (it is not in the parameter vector), so no record "
                                 "can determine it; leave it out")
    forced = setup.forces.acts or any(par.owner == "joints" for par in chosen)
    if solver is None:
        opts = {k: v for k, v in settings.items() if k not in ("t_end", "output_dt")}
        method = method if method is not None else opts.pop("method", None)
        opts.update(options)
        if method in (None, "dop853") and "rtol" not in opts and "atol" not in opts:
            opts.update(rtol=DEFAULT_TOLERANCE, atol=DEFAULT_TOLERANCE)
        solver = solver_for(method, float(record.t[-1] - record.t[0]), **opts)
    else:
        solver = solver_for(method, float(record.t[-1] - record.t[0]), solver=solver,
                            **options)
    problem = _Problem(setup, chosen, record, solver, weights, forced)
    k = len(chosen)
    if problem.size <= k:
        raise ParameterError(f"the record gives {problem.size} residuals for {k} fitted "
                             "parameters; it needs more samples than parameters")
    _cost(record.t.size, problem.size, k, evaluations).check()
    x0 = np.array([par.value(setup) for par in chosen])
    first = problem.run(x0)
    if first is None and problem.error is not None:
        raise problem.error
    if first is None:
        raise RunFailed(f"identify: the model of the initial guess fails on the record "
                        f"{record.source} (its run does not reach t = {record.t[-1]!r} s)")
    result = least_squares(problem.residuals, x0, jac=problem.jacobian, method="trf",
                           x_scale=_scales(x0, first[1]), max_nfev=evaluations)
    final = problem.run(result.x)
    assert final is not None  # least_squares returns a point whose residuals are finite
    r, J = final
    fitted = setup.with_values(chosen, result.x)
    return _diagnose(problem, chosen, fitted, x0, result, r, J, rcond, notes)


def _scales(x0: np.ndarray, J: np.ndarray) -> np.ndarray:
    """The typical size of each fitted number: its initial guess; where that is 0,
    the change that moves the residuals by one unit (1 / its column's norm), else 1.
    The trust region is measured in these units, so that a parameter the record
    barely sees does not take steps of many times its own size."""
    norms = np.linalg.norm(J, axis=0)
    fallback = np.where(norms > 0, 1.0 / np.where(norms > 0, norms, 1.0), 1.0)
    return np.where(x0 != 0, np.abs(x0), fallback)


def _diagnose(problem: _Problem, chosen: tuple[FitParameter, ...], fitted: Setup,
              x0: np.ndarray, result: Any, r: np.ndarray, J: np.ndarray, rcond: float,
              notes: list[str]) -> Identification:
    m, k = J.shape
    names = tuple(p.name for p in chosen)
    rss = float(r @ r)
    s2 = rss / (m - k)
    norms = np.linalg.norm(J, axis=0)
    zero = norms <= np.finfo(float).tiny * 1e3 if norms.size else norms
    Js = J / np.where(zero, 1.0, norms)
    Js[:, zero] = 0.0
    _, sv, Vt = np.linalg.svd(Js, full_matrices=False)
    top = sv[0] if sv.size and sv[0] > 0 else 1.0
    rel = sv / top
    null = rel < rcond
    record = problem.record
    # the motion of each joint, for the advice (RMS of its rate, or of its angle's steps)
    motion = _joint_motion(record)
    directions: list[NullDirection] = []
    undetermined = np.zeros(k, dtype=bool)
    for i in np.flatnonzero(null):
        v = Vt[i]
        v = v * (1.0 if v[np.argmax(abs(v))] > 0 else -1.0)
        involved = [j for j in range(k) if abs(v[j]) >= INVOLVED]
        undetermined[involved] = True
        comps = {names[j]: float(v[j]) for j in involved}
        directions.append(NullDirection(float(rel[i]), MappingProxyType(comps),
                                        _advice([chosen[j] for j in involved], v[involved],
                                                motion)))
    # the covariance of the determined directions: s^2 V diag(1/sv^2) V^T, unscaled
    keep = ~null
    Vk = Vt[keep].T
    cov_s = (Vk / sv[keep] ** 2) @ Vk.T * s2
    scale = np.where(zero, np.nan, norms)
    cov = cov_s / np.outer(scale, scale)
    cov[undetermined, :] = np.nan
    cov[:, undetermined] = np.nan
    se = np.sqrt(np.abs(np.diag(cov)))
    values = np.array(result.x)
    # a parameter of the model (not a state component, whose errors are absolute) whose
    # error exceeds both its value and its initial guess
    weak = [j for j in range(k) if not undetermined[j] and not chosen[j].initial
            and se[j] >= WEAK * max(abs(values[j]), abs(x0[j]))]
    advice = [d.advice for d in directions]
    for j in weak:
        undetermined[j] = True
        advice.append(_advice([chosen[j]], np.ones(1), motion))
    raw = ((_unweighted(problem, r)) if m else r)
    rms = {c: float(np.sqrt(np.mean(raw[:, j][problem.mask[:, j]] ** 2)))
           for j, c in enumerate(problem.channels)}
    spread = max(rms.values()) / max(min(rms.values()), np.finfo(float).tiny)
    if problem.equal_weights and spread > UNEQUAL:
        notes.append(f"the channels' RMS differ by {spread:.3g}x: the covariance assumes "
                     "equal noise in every channel; give noise (--noise) with each "
                     "channel's standard deviation")
    entries = tuple(fitted.entries(p) for p in chosen)
    units = tuple(fitted.unit(p) for p in chosen)
    return Identification(
        names=names, units=units, entries=entries, initial_values=x0,
        values=values, standard_errors=se,
        determined=tuple(bool(not u) for u in undetermined), covariance=cov,
        singular_values=rel, null_directions=tuple(directions),
        weak=tuple(names[j] for j in weak), advice=tuple(advice),
        residual_std=math.sqrt(s2), channel_rms=rms, residuals=m,
        samples=int(record.t.size), success=bool(result.status > 0),
        message=str(result.message), evaluations=int(result.nfev),
        jacobians=int(result.njev or 0), field_evaluations=problem.field_evaluations,
        setup=fitted, rcond=rcond, notes=tuple(notes))


def _unweighted(problem: _Problem, r: np.ndarray) -> np.ndarray:
    """The residuals in the channels' own units, as a (samples, channels) array (0
    where masked)."""
    full = np.zeros(problem.mask.shape)
    full[problem.mask] = r
    return full / problem.w


def _joint_motion(record: Record) -> list[float]:
    """The RMS rate of each joint [rad/s]: from its rate channel, else from the steps
    of its angle."""
    out = []
    for angle, rate in zip(_eq.STATE[:2], _eq.STATE[2:], strict=True):
        if rate in record.channels:
            out.append(float(np.sqrt(np.mean(record.channels[rate] ** 2))))
        else:
            q = record.channels[angle]
            out.append(float(np.sqrt(np.mean((np.diff(q) / np.diff(record.t)) ** 2))))
    return out


_JOINT_WORDS = ("joint 1 (theta, the arm)", "joint 2 (phi, the pendulum)")


def _advice(pars: list[FitParameter], comps: np.ndarray, motion: list[float]) -> str:
    """What experiment would determine the parameters of one null direction."""
    if len(pars) == 1:
        par = pars[0]
        joint = par.joint()
        if joint is not None:
            if motion[joint] <= STILL_FRACTION * max(motion):
                what = ("record a free swing of the pendulum" if joint == 1
                        else "drive or swing the arm")
                return (f"{par.name}: {_JOINT_WORDS[joint]} barely moves in this record "
                        f"(RMS rate {motion[joint]:.3g} rad/s): excite it / {what}")
        return (f"{par.name}: this record barely depends on it: record a motion that "
                "excites it (larger amplitudes, a longer run), or fix it to a measured value")
    combo = " + ".join(f"{c:.2f} d{p.name}" for p, c in zip(pars, comps, strict=True))
    listed = " and ".join(p.name for p in pars)
    hint = ""
    if all(p.owner in ("body1", "body2") for p in pars):
        hint = (" (masses and moments scaled together leave the free motion unchanged;"
                " a known torque or friction breaks the scaling)")
    return (f"{listed} enter this record only in one combination (no change along "
            f"{combo}, in units of each column's sensitivity){hint}: fix all but one to "
            "a measured value (weigh the body, measure the length) or record a motion "
            "that separates them")
