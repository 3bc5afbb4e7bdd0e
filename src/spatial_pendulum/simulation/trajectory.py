"""The result of a run: a labelled, immutable trajectory with its diagnostics."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from spatial_pendulum.integrate.solution import succeeded
from spatial_pendulum.model import _equations
from spatial_pendulum.model.params import PendulumParams

#: Names of the state components, from the generated equations.
STATE_NAMES: tuple[str, ...] = _equations.STATE
#: Unit of every column of :meth:`Trajectory.columns` (the state's from the
#: generated equations).
UNITS: Mapping[str, str] = MappingProxyType({
    "t": "s",
    **_equations.STATE_UNITS,
    "energy": "J",
    "p_theta": "kg m^2/s",
})
#: Units of the columns that a run with forces on its joints adds: the work of the
#: applied torques, the energy dissipated by friction (both since t = 0) and the
#: torques applied on joint 1 (theta) and joint 2 (phi).
FORCED_UNITS: Mapping[str, str] = MappingProxyType({
    "work": "J",
    "dissipation": "J",
    "torque_theta": "N m",
    "torque_phi": "N m",
})


@dataclass(frozen=True)
class Trajectory:
    """Output samples of one integration.

    Attributes
    ----------
    t : ndarray, shape (n,)
        Sample times [s].
    y : ndarray, shape (n, 4)
        States (theta, phi, theta_dot, phi_dot) [rad, rad, rad/s, rad/s].
    energy, p_theta : ndarray, shape (n,)
        Total energy [J] and p_theta = dT/d(theta_dot) [kg m^2/s] at every sample.
    status : int
        0 the run reached t_end; 1 a terminal event stopped it (both a success,
        :attr:`success`); -1 the state became non-finite; -2 step size underflow;
        -3 step budget exhausted. On failure the samples stop at the last finite
        one before the failure, never NaN-filled.
    message : str
    method : str
    nfev, nsteps, nrejected : int
        Right-hand-side evaluations, accepted and rejected steps.
    params : PendulumParams
    settings : Mapping
        Solver settings as used (method, the solver's options, t_end, output_dt,
        dt_used), read-only.
    stats : Mapping
        Counts of the run (nfev, nsteps, nrejected, and njev, newton_iterations
        for the midpoint rule), read-only.
    forces : Forces or None
        The forces on the joints of a forced run
        (:class:`~spatial_pendulum.model.forces.Forces`); None for the free pendulum.
    work, dissipation : ndarray, shape (n,), or None
        Of a forced run: the work of the applied torques and the energy dissipated
        by friction since t = 0 [J], integrated with the state.
    torque : ndarray, shape (n, 2), or None
        Of a forced run: the applied torques (joint 1, joint 2) [N m] at the samples.

    A forced run does not conserve its energy; its diagnostic is the energy balance
    E(t) - E(0) - (work - dissipation) (:attr:`energy_balance_error`).
    """

    t: np.ndarray
    y: np.ndarray
    energy: np.ndarray
    p_theta: np.ndarray
    status: int
    message: str
    method: str
    nfev: int
    nsteps: int
    nrejected: int
    params: PendulumParams
    settings: Mapping[str, Any] = field(default_factory=dict)
    stats: Mapping[str, int] = field(default_factory=dict)
    forces: Any = None
    work: np.ndarray | None = None
    dissipation: np.ndarray | None = None
    torque: np.ndarray | None = None

    def __post_init__(self) -> None:
        for a in (self.t, self.y, self.energy, self.p_theta, self.work, self.dissipation,
                  self.torque):
            if a is not None:
                a.flags.writeable = False
        object.__setattr__(self, "settings", MappingProxyType(dict(self.settings)))
        stats = {"nfev": self.nfev, "nsteps": self.nsteps, "nrejected": self.nrejected}
        object.__setattr__(self, "stats", MappingProxyType({**stats, **dict(self.stats)}))

    @property
    def success(self) -> bool:
        """Whether the run reached t_end or a terminal event stopped it.

        ``status`` 0 or 1, as :attr:`Solution.success
        <spatial_pendulum.integrate.Solution.success>` and SciPy's ``solve_ivp``.
        """
        return succeeded(self.status)

    @property
    def theta(self) -> np.ndarray:
        """Angle of rod 1 about the fixed axis at the samples [rad]."""
        return self.y[:, 0]

    @property
    def phi(self) -> np.ndarray:
        """Angle of rod 2 about the mobile joint axis, relative to rod 1 [rad]."""
        return self.y[:, 1]

    @property
    def theta_dot(self) -> np.ndarray:
        """Rate of theta at the samples [rad/s]."""
        return self.y[:, 2]

    @property
    def phi_dot(self) -> np.ndarray:
        """Rate of phi at the samples [rad/s]."""
        return self.y[:, 3]

    @property
    def energy_drift(self) -> float:
        """Largest ``|E(t) - E(0)|`` over the samples [J].

        Of a forced run it is the largest change of the energy, physics; see
        :attr:`energy_balance_error`.
        """
        return float(np.max(np.abs(self.energy - self.energy[0]))) if self.t.size else 0.0

    @property
    def forced(self) -> bool:
        """Whether forces acted on the joints (friction, torques)."""
        return self.work is not None

    @property
    def energy_balance(self) -> np.ndarray | None:
        """E(t) - E(0) - (work(t) - dissipation(t)) [J] of a forced run.

        Zero but for the integration error; None for the free pendulum.
        """
        if self.work is None or self.dissipation is None:
            return None
        return (self.energy - self.energy[0]) - (self.work - self.dissipation)

    @property
    def energy_balance_error(self) -> float | None:
        """Largest ``|E(t) - E(0) - (work - dissipation)|`` [J] of a forced run.

        None for the free pendulum.
        """
        b = self.energy_balance
        if b is None:
            return None
        return float(np.max(np.abs(b))) if b.size else 0.0

    @property
    def p_theta_conserved(self) -> bool:
        """Whether p_theta is a constant of the motion.

        Theta is cyclic when the fixed axis is vertical (tilt 0 or 180 degrees) or
        g = 0, and no force acts on joint 1. Elsewhere gravity (or the force) has a
        torque about the fixed axis and p_theta is just a quantity of the motion.
        """
        from spatial_pendulum.model.compiled import Model

        return Model(self.params, self.forces).p_theta_conserved

    @property
    def p_theta_drift(self) -> float:
        """Largest ``|p_theta(t) - p_theta(0)|`` [kg m^2/s].

        An error of the integration only where :attr:`p_theta_conserved`; elsewhere
        see :attr:`p_theta_range`.
        """
        return float(np.max(np.abs(self.p_theta - self.p_theta[0]))) if self.t.size else 0.0

    @property
    def p_theta_range(self) -> tuple[float, float] | None:
        """(min, max) of p_theta over the samples [kg m^2/s]; None without samples."""
        if not self.t.size:
            return None
        return float(np.min(self.p_theta)), float(np.max(self.p_theta))

    def p_theta_diagnostics(self) -> dict[str, Any]:
        """Return what the run says about p_theta.

        ``p_theta_conserved``, ``p_theta_initial`` and ``p_theta_range`` always;
        ``p_theta_drift`` (an integration error) only where p_theta is conserved,
        since elsewhere its change is physics.
        """
        acc = SummaryAccumulator(self.p_theta_conserved)
        acc.add(self.t, self.energy, self.p_theta)
        return acc.p_theta_diagnostics()

    def summary(self) -> dict[str, Any]:
        """Return the plain-Python summary for metadata files and printed tables.

        With p_theta as :meth:`p_theta_diagnostics` reports it.
        """
        acc = SummaryAccumulator(self.p_theta_conserved, forced=self.forced)
        acc.add(self.t, self.energy, self.p_theta, self.work, self.dissipation)
        return acc.summary(self.status, self.message, self.method, self.nfev, self.nsteps,
                           self.nrejected)

    def columns(self) -> dict[str, np.ndarray]:
        """Return the output columns in the order of the CSV format.

        A forced run's :data:`FORCED_UNITS` come after them.
        """
        cols = {"t": self.t}
        cols.update({n: self.y[:, i] for i, n in enumerate(STATE_NAMES)})
        cols["energy"] = self.energy
        cols["p_theta"] = self.p_theta
        if self.work is not None and self.dissipation is not None and self.torque is not None:
            cols["work"] = self.work
            cols["dissipation"] = self.dissipation
            cols["torque_theta"] = self.torque[:, 0]
            cols["torque_phi"] = self.torque[:, 1]
        return cols

    def to_xarray(self):  # -> xarray.Dataset (xarray imported lazily)
        """Return the trajectory as an ``xarray.Dataset`` with dimension ``t``.

        Its attributes follow the CF-1.10 conventions
        (:mod:`spatial_pendulum.simulation.cf`): ``long_name`` and ``units`` on every
        variable, ``standard_name = "time"`` and ``axis = "T"`` on ``t``; globally
        ``Conventions``, ``title``, ``source``, ``references``, the parameters,
        initial state and solver settings, and the run's status and counts.
        """
        import xarray as xr

        from spatial_pendulum.simulation import cf

        cols = self.columns()
        t = cols.pop("t")
        units = {**UNITS, **FORCED_UNITS}
        ds = xr.Dataset(
            {n: ("t", np.array(v), cf.variable_attrs(n, units[n])) for n, v in cols.items()},
            coords={"t": ("t", np.array(t), cf.variable_attrs("t", UNITS["t"]))},
        )
        ds.attrs.update(cf.global_attrs(self.params, self.y[0] if self.t.size else None,
                                        self.settings))
        ds.attrs.update(
            {
                "status": self.status,
                "message": self.message,
                "method": self.method,
                "nfev": self.nfev,
                "nsteps": self.nsteps,
                "nrejected": self.nrejected,
                "energy_drift": self.energy_drift,
                # netCDF attributes: no None, no bool
                **{k: (int(v) if isinstance(v, bool) else v)
                   for k, v in self.p_theta_diagnostics().items() if v is not None},
            }
        )
        return ds


class SummaryAccumulator:
    """The summary of a run gathered chunk by chunk.

    One source for :meth:`Trajectory.summary` and for streamed runs, whose samples
    are never all in memory: samples, last time, initial energy and p_theta, their drifts, the range
    of p_theta, and the first time at which energy or p_theta is not finite.
    """

    def __init__(self, p_theta_conserved: bool, *, forced: bool = False):
        self.conserved = bool(p_theta_conserved)
        self.forced = bool(forced)
        self.balance_error = 0.0
        self.work: float | None = None
        self.dissipation: float | None = None
        self.samples = 0
        self.t_final: float | None = None
        self.e0: float | None = None
        self.p0: float | None = None
        self.energy_drift = 0.0
        self.p_theta_drift = 0.0
        self.p_min = math.inf
        """Take the next chunk of samples (times, energy, p_theta) into account."""
        self.p_max = -math.inf
        self.t_nonfinite: float | None = None

    def add(self, t: np.ndarray, energy: np.ndarray, p_theta: np.ndarray,
            work: np.ndarray | None = None, dissipation: np.ndarray | None = None) -> None:
        """Take the next chunk of samples (times, energy, p_theta) into account."""
        if not t.size:
            return
        if self.e0 is None:
            self.e0, self.p0 = float(energy[0]), float(p_theta[0])
        if work is not None and dissipation is not None:
            with np.errstate(invalid="ignore", over="ignore"):
                balance = (energy - self.e0) - (work - dissipation)
                self.balance_error = max(self.balance_error, float(np.max(np.abs(balance))))
            self.work, self.dissipation = float(work[-1]), float(dissipation[-1])
        bad = ~(np.isfinite(energy) & np.isfinite(p_theta))
        if self.t_nonfinite is None and bad.any():
            self.t_nonfinite = float(t[np.argmax(bad)])
        with np.errstate(invalid="ignore", over="ignore"):
            self.energy_drift = max(self.energy_drift, float(np.max(np.abs(energy - self.e0))))
            self.p_theta_drift = max(self.p_theta_drift,
                                     float(np.max(np.abs(p_theta - self.p0))))
            self.p_min = min(self.p_min, float(np.min(p_theta)))
            self.p_max = max(self.p_max, float(np.max(p_theta)))
        self.samples += int(t.size)
        self.t_final = float(t[-1])

    def p_theta_diagnostics(self) -> dict[str, Any]:
        """Return the p_theta entries of the summary (:meth:`Trajectory.p_theta_diagnostics`)."""
        out: dict[str, Any] = {
            "p_theta_conserved": self.conserved,
            "p_theta_initial": self.p0,
            "p_theta_range": [self.p_min, self.p_max] if self.samples else None,
        }
        if self.conserved:
            out["p_theta_drift"] = self.p_theta_drift
        return out

    def forced_diagnostics(self) -> dict[str, Any]:
        """Return the energy balance error, work and dissipation of a forced run.

        The error is an integration error; work and dissipation are those at the last
        sample. Empty for the free pendulum.
        """
        if not self.forced:
            return {}
        return {"forced": True, "energy_balance_error": self.balance_error,
                "work": self.work, "dissipation": self.dissipation}

    def summary(self, status: int, message: str, method: str, nfev: int, nsteps: int,
                nrejected: int) -> dict[str, Any]:
        """Return the summary of the run, with its outcome and counts."""
        return {
            "status": status,
            "message": message,
            "method": method,
            "samples": self.samples,
            "t_final": self.t_final,
            "nfev": nfev,
            "nsteps": nsteps,
            "nrejected": nrejected,
            "energy_initial": self.e0,
            "energy_drift": self.energy_drift,
            **self.p_theta_diagnostics(),
            **self.forced_diagnostics(),
        }
