"""A digital control loop on the pendulum: the command sampled and held, the angles
measured by an encoder, the rates filtered, the command delayed; and the LQR
designed for it (``docs/control.md``, section 10).

The loop, every ``sample_time`` Ts, at t_k = k Ts:

1. **Measure.** The angles, quantised by an encoder of ``encoder_counts`` N counts a
   revolution to the nearest count, ``m = q floor(theta / q + 1/2)``, q = 2 pi / N
   (exact multiples of q). The rates from them by the "dirty derivative"
   ``s / (tau s + 1)`` discretised by the backward difference (s -> (1 - 1/z) / Ts)::

       v_k = (tau v_{k-1} + m_k - m_{k-1}) / (tau + Ts),   v_0 = 0, m_{-1} = m_0,

   a backward difference followed by a first-order low-pass of time constant tau
   (``rate_filter``; 0: the backward difference alone; its cut-off is 1 / tau rad/s).
   On a ramp m = a t it gives v_k = a (1 - alpha^k), alpha = tau / (tau + Ts).
   Without an encoder the whole state is measured exactly (angles and rates).
2. **Compute.** ``u_k = -K (z_k - z*)``, z_k the measured state (the pendulum's
   angle error wrapped to (-pi, pi]; the arm's not: its encoder reads the arm's
   absolute angle, and a rig with a cable or end stops must be brought back to its
   reference, not to the nearest turn) followed, with a delay, by the commands still in flight,
   saturated at ``limit``.
3. **Hold.** The command applied over [t_k, t_{k+1}) is ``u_{k-d}``, d = delay / Ts
   (a whole number of samples: the computation and transport delay; 0 before the
   first command arrives): a zero-order hold, written into the forced system's
   ``p`` as joint 1's constant torque record (with a motor: its voltage).
4. **Integrate** the plant to t_{k+1} by ``substeps`` fixed RK4 steps of its
   compiled field (:attr:`~spatial_pendulum.integrate.System.field`, a first-class
   numba function passed by address), the energy balance's work and dissipation
   with it.

The whole loop (measurement, filter, law, delay buffer and the plant's steps) is one
compiled function: no Python runs per sample.

The design: the plant of :func:`~spatial_pendulum.analysis.control.plant`,
discretised for the hold (``scipy.signal.cont2discrete``, method ``"zoh"``: Ad =
e^{A Ts}, Bd = int_0^Ts e^{A s} ds B), with the delay the state augmented by the
held commands in flight, ``z_k = (x_k, u_{k-1}, ..., u_{k-d})``::

    x_{k+1} = Ad x_k + Bd u_{k-d},   u_{k-1} <- u_k, ...

and the LQR of python-control's ``dlqr`` on it with the weights of the continuous
design (q on x, 0 on the commands in flight; r). The filter's dynamics are not in
the design (the standard separation of a filter faster than the loop).
"""

from __future__ import annotations

import itertools
import math
import numbers
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numba as nb
import numpy as np

from spatial_pendulum.analysis import control as C
from spatial_pendulum.analysis.control import LQR, ControlledRun, Plant
from spatial_pendulum.errors import ParameterError, RunFailed
from spatial_pendulum.integrate.budget import FLOAT, Cost, intervals
from spatial_pendulum.io.config import DELAY_TOLERANCE, MAX_DELAY_SAMPLES
from spatial_pendulum.model import forces as F
from spatial_pendulum.model.compiled import Model, evaluate_invariants
from spatial_pendulum.model.forces import saturate, wrap

#: The largest RK4 step between samples [s]: ``substeps`` = ceil(Ts / MAX_SUBSTEP)
#: by default (0.25 ms: 8 steps a sample at 500 Hz; the QUBE's fastest closed-loop
#: rate, 83 1/s, makes h lambda = 0.02).
MAX_SUBSTEP = 2.5e-4
#: MAX_DELAY_SAMPLES: the most samples of delay (the augmented design is
#: (4 + d)-dimensional); DELAY_TOLERANCE: the relative tolerance of ``delay`` as a
#: whole number of samples (both io.config's, which checks [control] with them).
#: Floats a sample of a digital run holds: t, the state (6), the command and the
#: applied command, the measured angles and rates (4), torque, energy (2).
_PER_SAMPLE = 15


def _real(name: str, value: Any, *, positive: bool, unit: str) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ParameterError(f"{name} must be a real number {'>' if positive else '>='} 0 "
                             f"{unit}, got {value!r} ({type(value).__name__})")
    v = float(value)
    if not math.isfinite(v) or (v <= 0 if positive else v < 0):
        raise ParameterError(f"{name} must be a finite number {'>' if positive else '>='} 0 "
                             f"{unit}, got {v!r}")
    return v


@dataclass(frozen=True)
class DigitalLoop:
    """The sampled loop's settings (module docstring).

    Parameters
    ----------
    sample_time : float
        Ts > 0 [s]: the command is held between samples.
    encoder_counts : int or None
        Counts per revolution of the angles' encoders (a positive integer); None:
        the state is measured exactly.
    delay : float
        The command's delay >= 0 [s], a whole number of samples.
    rate_filter : float
        tau >= 0 [s] of the rates' filter s / (tau s + 1) (with an encoder).
    substeps : int or None
        RK4 steps of the plant a sample (None: ceil(Ts / MAX_SUBSTEP)).
    """

    sample_time: float
    encoder_counts: int | None = None
    delay: float = 0.0
    rate_filter: float = 0.0
    substeps: int | None = None

    def __post_init__(self) -> None:
        ts = _real("sample_time", self.sample_time, positive=True, unit="s")
        object.__setattr__(self, "sample_time", ts)
        n = self.encoder_counts
        if n is not None and (isinstance(n, bool) or not isinstance(n, numbers.Integral)
                              or n < 1):
            raise ParameterError(f"encoder_counts must be a positive integer (counts per "
                                 f"revolution), got {n!r}")
        if n is not None:
            object.__setattr__(self, "encoder_counts", int(n))
        d = _real("delay", self.delay, positive=False, unit="s")
        k = round(d / ts)
        if abs(d / ts - k) > DELAY_TOLERANCE * max(1.0, d / ts):
            raise ParameterError(f"delay must be a whole number of samples of sample_time = "
                                 f"{ts!r} s, got {d!r} s ({d / ts!r} samples)")
        if k > MAX_DELAY_SAMPLES:
            raise ParameterError(f"delay must be at most {MAX_DELAY_SAMPLES} samples, got "
                                 f"{d!r} s ({k} samples of {ts!r} s)")
        object.__setattr__(self, "delay", d)
        object.__setattr__(self, "rate_filter",
                           _real("rate_filter", self.rate_filter, positive=False, unit="s"))
        s = self.substeps
        if s is not None and (isinstance(s, bool) or not isinstance(s, numbers.Integral)
                              or not 1 <= s <= 1_000_000):
            raise ParameterError(f"substeps must be an integer in [1, 1000000], got {s!r}")

    @classmethod
    def from_settings(cls, settings: Any) -> DigitalLoop | None:
        """The loop of a configuration's [control] settings (None without
        ``sample_time``: the continuous loop)."""
        if settings.get("sample_time") is None:
            return None
        return cls(settings["sample_time"], settings.get("encoder_counts"),
                   settings.get("delay", 0.0), settings.get("rate_filter", 0.0))

    @property
    def delay_samples(self) -> int:
        """d = delay / Ts, the whole number of samples of the delay."""
        return round(self.delay / self.sample_time)

    @property
    def steps(self) -> int:
        """The RK4 steps of the plant a sample."""
        if self.substeps is not None:
            return int(self.substeps)
        return max(1, math.ceil(self.sample_time / MAX_SUBSTEP * (1 - 1e-12)))

    @property
    def quantum(self) -> float:
        """q = 2 pi / encoder_counts [rad] (0: no encoder)."""
        return 0.0 if self.encoder_counts is None else 2 * math.pi / self.encoder_counts

    def values(self) -> dict[str, Any]:
        return {"sample_time": self.sample_time, "encoder_counts": self.encoder_counts,
                "delay": self.delay, "delay_samples": self.delay_samples,
                "rate_filter": self.rate_filter, "substeps": self.steps}


# ------------------------------------------------------------------ the design
def discretise(A: np.ndarray, B: np.ndarray, sample_time: float, delay_samples: int = 0
               ) -> tuple[np.ndarray, np.ndarray]:
    """(Ad, Bd) of dx/dt = A x + B u under a zero-order hold of ``sample_time``
    (``scipy.signal.cont2discrete``, "zoh"), the state augmented by the
    ``delay_samples`` commands in flight, (x_k, u_{k-1}, ..., u_{k-d})."""
    from scipy.signal import cont2discrete

    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    n, m = B.shape
    Ad, Bd, *_ = cont2discrete((A, B, np.eye(n), np.zeros((n, m))), sample_time,
                               method="zoh")
    d = int(delay_samples)
    if d == 0:
        return np.asarray(Ad), np.asarray(Bd)
    N = n + d * m
    Aa = np.zeros((N, N))
    Ba = np.zeros((N, m))
    Aa[:n, :n] = Ad
    Aa[:n, n + (d - 1) * m:] = Bd  # x_{k+1} gets u_{k-d}, the oldest in flight
    Ba[n:n + m] = np.eye(m)  # u_k becomes the newest in flight
    for j in range(1, d):
        Aa[n + j * m:n + (j + 1) * m, n + (j - 1) * m:n + j * m] = np.eye(m)
    return Aa, Ba


@dataclass(frozen=True)
class DigitalLQR:
    """The LQR of the sampled plant (:func:`dlqr`).

    Attributes
    ----------
    plant : Plant
    loop : DigitalLoop
    Ad, Bd : ndarray
        The hold discretisation, augmented by the commands in flight.
    K : ndarray (m, 4 + d m)
        u_k = -K (z_k - z*).
    S : ndarray
        The discrete Riccati solution.
    Q, R : ndarray
    closed_loop_eigenvalues : ndarray, complex
        Of Ad - Bd K, by decreasing magnitude.
    """

    plant: Plant
    loop: DigitalLoop
    Ad: np.ndarray
    Bd: np.ndarray
    K: np.ndarray
    S: np.ndarray
    Q: np.ndarray
    R: np.ndarray
    closed_loop_eigenvalues: np.ndarray

    @property
    def stable(self) -> bool:
        """All closed-loop eigenvalues within the unit circle."""
        return bool(np.all(np.abs(self.closed_loop_eigenvalues) < 1.0))

    def summary(self) -> dict[str, Any]:
        """The design as plain data (the ``digital`` entry of the control report)."""
        ev = self.closed_loop_eigenvalues
        return {**self.loop.values(),
                "K_d": [[float(v) for v in row] for row in self.K],
                "closed_loop_eigenvalues": [[float(z.real), float(z.imag)] for z in ev],
                "eigenvalue_magnitudes": [float(abs(z)) for z in ev],
                "stable": self.stable,
                "design": "control.dlqr on the zero-order-hold discretisation "
                          "(scipy.signal.cont2discrete), the state augmented by the "
                          "commands in flight"}


def dlqr(pl: Plant, q: Sequence[float] | np.ndarray, r: float, loop: DigitalLoop
         ) -> DigitalLQR:
    """The discrete LQR (python-control's ``dlqr``) of ``pl`` sampled by ``loop``:
    the weights ``q`` (4: the diagonal on x; 0 on the commands in flight) and ``r``."""
    import control

    d = loop.delay_samples
    m = pl.B.shape[1]
    Ad, Bd = discretise(pl.A, pl.B, loop.sample_time, d)
    qv = np.asarray(q, dtype=float)
    Qx, R = C.weights(q, r, m)  # the continuous LQR's checks and shapes
    Q = np.zeros((4 + d * m, 4 + d * m))
    Q[:4, :4] = Qx
    try:
        K, S, _ = control.dlqr(Ad, Bd, Q, R)
    except (np.linalg.LinAlgError, ValueError, ArithmeticError) as exc:
        raise ParameterError(f"q = {qv.tolist()!r} and r = {float(r)!r} have no discrete LQR "
                             f"at sample_time = {loop.sample_time!r} s (the Riccati equation: "
                             f"{' '.join(str(exc).split())})") from None
    K = np.atleast_2d(np.asarray(K, dtype=float))
    ev = np.linalg.eigvals(Ad - Bd @ K)
    ev = ev[np.argsort(-np.abs(ev), kind="stable")]
    return DigitalLQR(pl, loop, Ad, Bd, K, np.asarray(S, dtype=float), Q, R, ev)


# ------------------------------------------------------------------ the loop
@nb.njit(cache=True)
def quantise(angle, q):
    """The encoder's angle: the nearest multiple of q (q = 0: the angle)."""
    if q <= 0.0:
        return angle
    return q * math.floor(angle / q + 0.5)


@nb.njit(cache=True)
def filter_step(v, m, m_prev, tau, ts):
    """One step of the backward-difference dirty derivative: (tau v + m - m_prev) /
    (tau + Ts)."""
    return (tau * v + (m - m_prev)) / (tau + ts)


@nb.njit(cache=True, error_model="numpy")
def _sampled(field, x, p, slot, k0, k1, n_last, ts, steps, gain, ref, delay, q, tau, limit,
             mem, t_out, y_out, cmd_out, app_out, meas_out, rate_out):
    """Samples k0 .. k1 - 1 of the loop (and the plant to t_{k1} unless k1 - 1 is
    n_last). ``mem``: the measured angles of the last sample (2), the filtered rates
    (2), then the commands in flight (newest first). Returns k1, or -(k + 1) where
    the state became non-finite in the steps after sample k."""
    n = x.size
    k1_ = np.empty(n)
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)
    tmp = np.empty(n)
    h = ts / steps
    ng = gain.size
    for k in range(k0, k1):
        t = k * ts
        m0 = quantise(x[0], q)
        m1 = quantise(x[1], q)
        if q > 0.0:
            if k == 0:
                mem[0] = m0
                mem[1] = m1
                mem[2] = 0.0
                mem[3] = 0.0
            mem[2] = filter_step(mem[2], m0, mem[0], tau, ts)
            mem[3] = filter_step(mem[3], m1, mem[1], tau, ts)
            mem[0] = m0
            mem[1] = m1
            r0 = mem[2]
            r1 = mem[3]
        else:
            r0 = x[2]
            r1 = x[3]
        u = -(gain[0] * (m0 - ref[0]) + gain[1] * wrap(m1 - ref[1])
              + gain[2] * (r0 - ref[2]) + gain[3] * (r1 - ref[3]))
        for j in range(4, ng):
            u -= gain[j] * mem[4 + j - 4]
        u = saturate(u, limit)
        if delay == 0:
            applied = u
        else:
            applied = mem[4 + delay - 1]
            for j in range(delay - 1, 0, -1):
                mem[4 + j] = mem[4 + j - 1]
            mem[4] = u
        t_out[k] = t
        for i in range(n):
            y_out[k, i] = x[i]
        cmd_out[k] = u
        app_out[k] = applied
        meas_out[k, 0] = m0
        meas_out[k, 1] = m1
        rate_out[k, 0] = r0
        rate_out[k, 1] = r1
        if k == n_last:
            break
        p[slot] = applied
        for s in range(steps):
            ti = t + s * h
            field(ti, x, p, k1_)
            for i in range(n):
                tmp[i] = x[i] + 0.5 * h * k1_[i]
            field(ti + 0.5 * h, tmp, p, k2)
            for i in range(n):
                tmp[i] = x[i] + 0.5 * h * k2[i]
            field(ti + 0.5 * h, tmp, p, k3)
            for i in range(n):
                tmp[i] = x[i] + h * k3[i]
            field(ti + h, tmp, p, k4)
            for i in range(n):
                x[i] += h / 6.0 * (k1_[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
        for i in range(n):
            if not math.isfinite(x[i]):
                return -(k + 1)
    return k1


@dataclass(frozen=True)
class SampledRun:
    """The samples of a digital loop (:func:`run_loop`), at t_k = k Ts.

    Attributes
    ----------
    t : ndarray (n,)
    y : ndarray (n, size)
        The plant's state at t_k (the pendulum's: theta, phi, rates, work,
        dissipation).
    command : ndarray (n,)
        u_k, computed at t_k (saturated).
    applied : ndarray (n,)
        The command held over [t_k, t_{k+1}): u_{k-d}.
    measured : ndarray (n, 2)
        The encoder's angles (multiples of 2 pi / counts).
    rates : ndarray (n, 2)
        The filtered rates (the true rates without an encoder).
    loop : DigitalLoop
    """

    t: np.ndarray
    y: np.ndarray
    command: np.ndarray
    applied: np.ndarray
    measured: np.ndarray
    rates: np.ndarray
    loop: DigitalLoop


def _gain_vector(gain: Any, delay: int) -> np.ndarray:
    g = np.asarray(gain, dtype=float)
    if g.ndim == 2:
        if g.shape[0] != 1:
            raise ParameterError(f"the digital loop drives joint 1 alone: the gain must have "
                                 f"one row, got shape {g.shape}")
        g = g[0]
    if g.shape not in ((4,), (4 + delay,)) or not np.all(np.isfinite(g)):
        raise ParameterError(f"gain must be 4 finite numbers (or 4 + {delay}, the commands "
                             f"in flight of the delay), got {g.tolist()!r}")
    return np.ascontiguousarray(g)


def run_loop(system: Any, slot: int, x0: Sequence[float], t_end: float, loop: DigitalLoop,
             gain: Any, reference: Sequence[float], *, limit: float | None = None,
             kick: tuple[float, Any] | None = None) -> SampledRun:
    """The loop (module docstring) on any :class:`~spatial_pendulum.integrate.System`
    whose field reads the held command at ``p[slot]``; its state's components 0, 1
    are the measured angles and 2, 3 their rates. ``kick = (t_d, fn)``: at the
    sample of t_d (rounded to a sample) the state becomes ``fn(state)`` (a
    disturbance), the loop's memory kept."""
    ts = loop.sample_time
    if not (isinstance(t_end, numbers.Real) and math.isfinite(t_end) and t_end > 0):
        raise ParameterError(f"t_end must be a finite number > 0 s, got {t_end!r}")
    n = intervals(t_end / ts)
    size = int(system.n)
    Cost("the digital loop", "[control] sample_time or the run's t_end",
         f"{n + 1:.3g} samples ({t_end:.3g} s every {ts:.3g} s) x {_PER_SAMPLE} values of "
         f"{FLOAT} bytes", nbytes=(n + 1) * (_PER_SAMPLE + size) * FLOAT,
         steps=n * loop.steps).check()
    assert isinstance(n, int)
    d = loop.delay_samples
    g = _gain_vector(gain, d)
    ref = np.asarray(reference, dtype=float)
    if ref.shape != (4,) or not np.all(np.isfinite(ref)):
        raise ParameterError(f"reference must be 4 finite numbers, got {ref.tolist()!r}")
    x = np.array(x0, dtype=float)
    if x.shape != (size,) or not np.all(np.isfinite(x)):
        raise ParameterError(f"the initial state must be {size} finite numbers, got "
                             f"{x.tolist()!r}")
    p = np.array(system.p, dtype=float)
    mem = np.zeros(4 + max(d, 1))
    out = (np.empty(n + 1), np.empty((n + 1, size)), np.empty(n + 1), np.empty(n + 1),
           np.empty((n + 1, 2)), np.empty((n + 1, 2)))
    lim = -1.0 if limit is None else float(limit)
    field = system.field_address()
    stops = [0]
    if kick is not None:
        kd = min(n, max(0, round(kick[0] / ts)))
        stops.append(kd)
    stops.append(n + 1)
    for piece, (a, b) in enumerate(itertools.pairwise(stops)):
        if piece == 1 and kick is not None:
            x = np.ascontiguousarray(kick[1](x), dtype=float)
        if b <= a:
            continue
        got = _sampled(field, x, p, slot, a, b, n, ts, loop.steps, g, ref, d, loop.quantum,
                       loop.rate_filter, lim, mem, *out)
        if got < 0:
            k = -got - 1
            raise RunFailed(f"the digital loop failed: the state became non-finite after "
                            f"sample {k} (t = {k * ts!r} s)")
    t, y, cmd, app, meas, rates = out
    return SampledRun(t, y, cmd, app, meas, rates, loop)


def rate_filter(angles: Sequence[float], sample_time: float, tau: float) -> np.ndarray:
    """The loop's rate filter on a sequence of measured angles (v_0 = 0): the same
    compiled step as the loop's."""
    m = np.asarray(angles, dtype=float)
    v = np.zeros(m.size)
    for k in range(1, m.size):
        v[k] = filter_step(v[k - 1], m[k], m[k - 1], tau, sample_time)
    return v


# ------------------------------------------------------------------ the pendulum
@dataclass(frozen=True)
class DigitalRun:
    """A digital loop on the pendulum: its samples and the run's physics.

    Attributes
    ----------
    samples : SampledRun
    torque : ndarray (n,)
        The torque on joint 1 at t_k [N m] (with a motor, its torque at the held
        voltage and the arm's rate).
    energy : ndarray (n,)
    events : dict
    """

    samples: SampledRun
    torque: np.ndarray
    energy: np.ndarray
    events: dict[str, float]

    def controlled(self) -> ControlledRun:
        """The run as a :class:`ControlledRun` (figures, the report's measures):
        ``command`` the applied (held) command."""
        s = self.samples
        torque = np.column_stack([self.torque, np.zeros_like(self.torque)])
        cmd = np.column_stack([s.applied, np.zeros_like(s.applied)])
        return ControlledRun(t=s.t, y=np.ascontiguousarray(s.y[:, :4]), torque=torque,
                             work=np.array(s.y[:, 4]), dissipation=np.array(s.y[:, 5]),
                             energy=self.energy, events=dict(self.events), command=cmd)


def simulate_digital(ctrl: DigitalLQR | LQR | Any, model: Model | None, y0: Sequence[float],
                     t_end: float, loop: DigitalLoop, *, reference: Sequence[float] | None
                     = None, limit: float | None = None,
                     disturbance: tuple[float, Sequence[float]] | None = None) -> DigitalRun:
    """The digital loop of ``ctrl`` (a :class:`DigitalLQR`, an :class:`LQR` whose
    continuous K is then sampled, or a gain of 4 + d numbers) on the nonlinear
    pendulum ``model`` (None: the controller's plant model) with its friction and
    motor (the command then its voltage), from ``y0`` (4 numbers) to ``t_end``,
    saturated at ``limit`` (None: the model's own, ``Forces.command_limit``: a
    motor's voltage limit or joint 1's torque limit, so that the commands recorded
    and held are those that reach the plant); ``disturbance = (t_d, dy)`` adds dy
    to the state at the sample of t_d, the jump of the energy added to the work (the
    balance closes)."""
    plant = getattr(ctrl, "plant", None)
    model = model if model is not None else (plant.model if plant is not None else None)
    if not isinstance(model, Model):
        raise ParameterError("simulate_digital needs a model (a Model) for a bare gain")
    if reference is None:
        reference = plant.equilibrium.y if plant is not None else (0.0, math.pi, 0.0, 0.0)
    gain = ctrl.K if isinstance(ctrl, DigitalLQR | LQR) else ctrl
    fr = model.forces if model.forces is not None else F.Forces()
    if limit is None:
        limit = fr.command_limit
    forces = F.Forces(fr.friction, F.Torque.constant(0.0), motor=fr.motor)
    system = Model(model.params, forces).forced_system()
    p = np.asarray(system.p)
    slot = int(p[F.RECORD_SLOTS[0]]) + F.R_DATA
    pv = np.array(model.params.vector, dtype=float)
    kick = None
    events: dict[str, float] = {}
    if disturbance is not None:
        t_d, dy = disturbance
        jump = np.asarray(dy, dtype=float)
        if jump.shape != (4,):
            raise ParameterError(f"a disturbance adds 4 numbers to the state, got "
                                 f"{jump.tolist()!r}")

        def apply(x: np.ndarray) -> np.ndarray:
            y = np.array(x)
            before = evaluate_invariants(np.ascontiguousarray(y[None, :4]), pv)[0][0]
            y[:4] += jump
            y[4] += evaluate_invariants(np.ascontiguousarray(y[None, :4]), pv)[0][0] - before
            return y

        kick = (float(t_d), apply)
        events["disturbance"] = round(float(t_d) / loop.sample_time) * loop.sample_time
    s = run_loop(system, slot, [*y0, 0.0, 0.0], t_end, loop, gain, reference, limit=limit,
                 kick=kick)
    if fr.motor is not None:
        torque = np.asarray(fr.motor.torque(s.applied, s.y[:, 2]), dtype=float)
    else:
        torque = np.array(s.applied)
    energy = evaluate_invariants(np.ascontiguousarray(s.y[:, :4]), pv)[0]
    return DigitalRun(s, torque, energy, events)
