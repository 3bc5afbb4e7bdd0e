"""The parameters a record can fit, named and read from their owners.

A fitted parameter is a number held by one of the objects that define a run: a
field of :class:`~spatial_pendulum.model.params.Body1` or
:class:`~spatial_pendulum.model.params.Body2` (``body2.mass``, ``body2.com``,
``body2.inertia[2]``), a number of :class:`~spatial_pendulum.model.params.
PendulumParams` itself (``model.g``, ``model.tilt`` [rad]), of
:class:`~spatial_pendulum.model.forces.Friction` (``joints.b1``,
``joints.coulomb2``: the section names of a configuration file), or a component of
the initial state (``initial.phi``, in the order of ``_equations.STATE``). The names
are enumerated from those classes' own fields (:func:`fit_names`), never written
down here, and a changed value is built through their constructors
(:meth:`Setup.with_values`), so that every check of
:class:`~spatial_pendulum.model.params.PendulumParams` (masses > 0, the centre of
mass on the rod, the triangle inequality of the moments, det M > 0) and of
:class:`~spatial_pendulum.model.forces.Friction` (b >= 0) holds for every model the
fit tries.

Which entries of the system's parameter vector a name moves (``M2`` for
``body2.mass``, ``cos_tau`` and ``sin_tau`` for ``model.tilt``, ``b1`` for
``joints.b1``) is read the same way: from the vectors of the changed objects
(``PendulumParams.vector``, ``Forces.vector``), named by ``_equations.PARAMETERS``
and ``FORCE_PARAMETERS`` (:meth:`Setup.entries`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np

from spatial_pendulum.errors import ParameterError
from spatial_pendulum.model import _equations as _eq
from spatial_pendulum.model.forces import Forces, Friction
from spatial_pendulum.model.params import PendulumParams, show

__all__ = ["FitParameter", "Setup", "fit_names", "parse_fit"]

#: The owners of the fitted numbers, in the order of :func:`fit_names`, by the section
#: names of a configuration file.
BODIES = ("body1", "body2")
MODEL = "model"
JOINTS = "joints"
INITIAL = "initial"
#: Names of the entries of the forced system's parameter vector (model, then friction).
ENTRY_NAMES = (*_eq.PARAMETERS, *_eq.FORCE_PARAMETERS)
ENTRY_UNITS = {**_eq.PARAMETER_UNITS, **_eq.FORCE_PARAMETER_UNITS}


@dataclass(frozen=True)
class FitParameter:
    """One fitted number: its owner (a section name), its field and, for a tuple
    field (``body2.inertia``), its index."""

    owner: str
    field: str
    index: int | None = None

    @property
    def name(self) -> str:
        tail = "" if self.index is None else f"[{self.index}]"
        return f"{self.owner}.{self.field}{tail}"

    @property
    def initial(self) -> bool:
        """Whether it is a component of the initial state (not a parameter of p)."""
        return self.owner == INITIAL

    def _holder(self, setup: Setup) -> Any:
        if self.owner in BODIES:
            return getattr(setup.params, self.owner)
        if self.owner == MODEL:
            return setup.params
        return setup.forces.friction

    def value(self, setup: Setup) -> float:
        if self.initial:
            return float(setup.y0[_eq.STATE.index(self.field)])
        v = getattr(self._holder(setup), self.field)
        return float(v if self.index is None else v[self.index])

    def joint(self) -> int | None:
        """The joint (0: theta, 1: phi) a friction number acts on, read from
        :meth:`Friction.acts_on` of a friction with it alone set; None for others."""
        if self.owner != JOINTS:
            return None
        probe = Friction(**{self.field: 1.0})
        acting = [j for j in (0, 1) if probe.acts_on(j)]
        return acting[0] if len(acting) == 1 else None


def fit_names(setup: Setup | None = None) -> tuple[FitParameter, ...]:
    """Every number a record can fit, enumerated from the fields of their owners.

    The real fields of Body1 and Body2 (each moment of a tuple field by its index),
    the real fields of PendulumParams (``model.g``, ``model.tilt``,
    ``model.axis_angle``, in radians), those of Friction (``joints.*``) and the state
    components (``initial.*``). ``setup`` (default: a uniform-rod pendulum) gives the
    tuples' lengths.
    """
    if setup is None:
        setup = Setup(PendulumParams.uniform_rods(mass1=1.0, length1=1.0, mass2=1.0,
                                                  length2=1.0), Forces(), (0.0,) * 4)
    out: list[FitParameter] = []
    for owner in BODIES:
        body = getattr(setup.params, owner)
        for f in fields(body):
            v = getattr(body, f.name)
            if isinstance(v, tuple):
                out += [FitParameter(owner, f.name, i) for i in range(len(v))]
            elif isinstance(v, float):
                out.append(FitParameter(owner, f.name))
    out += [FitParameter(MODEL, f.name) for f in fields(setup.params)
            if f.init and isinstance(getattr(setup.params, f.name), float)]
    out += [FitParameter(JOINTS, f.name) for f in fields(Friction)]
    out += [FitParameter(INITIAL, name) for name in _eq.STATE]
    return tuple(out)


def parse_fit(names: Any, setup: Setup | None = None) -> tuple[FitParameter, ...]:
    """The parameters named by ``names`` (a sequence of names, or one string of
    comma-separated names); an unknown or repeated name is a one-line
    :class:`ParameterError` that lists the valid ones."""
    if isinstance(names, str):
        names = [n for n in (s.strip() for s in names.split(",")) if n]
    try:
        given = list(names)
    except TypeError:
        raise ParameterError(f"fit must be a list of parameter names, got {show(names)}") from None
    valid = {p.name: p for p in fit_names(setup)}
    chosen: list[FitParameter] = []
    for name in given:
        if not isinstance(name, str) or name not in valid:
            raise ParameterError(f"fit: unknown parameter {show(name)}; valid names: "
                                 f"{', '.join(valid)}")
        if valid[name] in chosen:
            raise ParameterError(f"fit: parameter {name!r} is named twice")
        chosen.append(valid[name])
    if not chosen:
        raise ParameterError(f"fit must name at least one parameter; valid names: "
                             f"{', '.join(valid)}")
    return tuple(chosen)


@dataclass(frozen=True)
class Setup:
    """What a run of the model is made of: parameters, forces, initial state."""

    params: PendulumParams
    forces: Forces
    y0: tuple[float, ...]

    def with_values(self, fit: tuple[FitParameter, ...], values: Any) -> Setup:
        """The setup with the fitted numbers set to ``values``, built through the
        owners' constructors (their checks raise :class:`ParameterError`)."""
        y0 = list(self.y0)
        changes: dict[str, dict[str, Any]] = {}  # per owner, all set at once
        for par, v in zip(fit, values, strict=True):
            v = float(v)
            if not math.isfinite(v):
                raise ParameterError(f"{par.name} must be finite, got {v!r}")
            if par.initial:
                y0[_eq.STATE.index(par.field)] = v
                continue
            mine = changes.setdefault(par.owner, {})
            if par.index is None:
                mine[par.field] = v
            else:
                items = list(mine.get(par.field, getattr(par._holder(self), par.field)))
                items[par.index] = v
                mine[par.field] = tuple(items)
        forces = self.forces
        if JOINTS in changes:
            forces = replace(forces, friction=replace(forces.friction, **changes[JOINTS]))
        params = self.params
        model = dict(changes.get(MODEL, {}))
        for owner in BODIES:
            if owner in changes:
                model[owner] = replace(getattr(params, owner), **changes[owner])
        if model:  # one PendulumParams: every check on the whole new set
            params = replace(params, **model)
        return Setup(params, forces, tuple(y0))

    def vectors_at(self, par: FitParameter, values: Any, forced: bool) -> np.ndarray | None:
        """The parameter vectors (one row per value) of the setup with ``par`` at each
        of ``values``; None where any of them is refused. A number of the bodies or
        the geometry is checked for all values at once by
        :class:`~spatial_pendulum.model.params.ParamsBatch` (the checks of
        PendulumParams, det M in compiled code: microseconds instead of a
        millisecond a set)."""
        values = [float(v) for v in values]
        if par.owner not in (*BODIES, MODEL):
            try:
                return np.array([self.with_values((par,), (v,)).vector(forced)
                                 for v in values])
            except ParameterError:
                return None
        p = self.params
        columns: dict[str, Any] = {f"{owner}_{f.name}": getattr(getattr(p, owner), f.name)
                                   for owner in BODIES for f in fields(getattr(p, owner))}
        columns.update({f.name: getattr(p, f.name) for f in fields(p) if f.init
                        and f.name not in BODIES})
        key = par.field if par.owner == MODEL else f"{par.owner}_{par.field}"
        if par.index is None:
            columns[key] = np.array(values)
        else:
            rows = np.tile(np.array(columns[key], dtype=np.float64), (len(values), 1))
            rows[:, par.index] = values
            columns[key] = rows
        try:
            matrix = PendulumParams.batch(**columns).matrix
        except ParameterError:
            return None
        matrix = np.broadcast_to(matrix, (len(values), matrix.shape[1]))
        if not forced:
            return np.array(matrix)
        block = np.array(self.forces.block(), dtype=np.float64)
        return np.hstack([matrix, np.tile(block, (len(values), 1))])

    def vector(self, forced: bool) -> np.ndarray:
        """The parameter vector of the model's system: the forced one (model, then the
        forces block) or the free one."""
        if forced:
            return self.forces.vector(self.params)
        return np.array(self.params.vector, dtype=np.float64)

    def entries(self, par: FitParameter) -> tuple[str, ...]:
        """The entries of the parameter vector that ``par`` moves (by their names in
        ``_equations``); empty where it enters no equation of motion (``body2.length``,
        the moments J_x2, J_y2 under the paper's inertia model). A number that the
        owners' checks hold in place (a thin rod's J_z2 = J_y2 with J_x2 = 0, on the
        triangle inequality) is a one-line :class:`ParameterError`."""
        if par.initial:
            return ()
        v = par.value(self)
        base = self.vector(True)
        refusal = ""
        for trial in (v * 1.01 + 1e-3, v * 0.99 - 1e-3, v * (1 + 1e-6), v * (1 - 1e-6)):
            try:
                moved = self.with_values((par,), (trial,)).vector(True)
            except ParameterError as exc:
                refusal = refusal or str(exc)
                continue
            changed = np.flatnonzero(moved != base)
            return tuple(ENTRY_NAMES[i] for i in changed if i < len(ENTRY_NAMES))
        raise ParameterError(f"{par.name} = {v!r}: no admissible value beside it, so it "
                             f"cannot be fitted alone ({refusal})")

    def unit(self, par: FitParameter) -> str:
        """The SI unit of ``par``: its entry's, or ``rad`` for an angle that enters
        through its cosine and sine (``model.tilt``)."""
        if par.initial:
            return _eq.STATE_UNITS[par.field]
        units = {ENTRY_UNITS[e] for e in self.entries(par)}
        if len(units) == 1:
            unit = units.pop()
            return "rad" if unit == "1" else unit
        return ""
