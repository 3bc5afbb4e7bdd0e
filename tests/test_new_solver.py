"""The extension point of the integration layer: a new solver from this module alone.

Heun's method (the explicit trapezoidal rule, order 2) is written here as a user
would add a method: a kernel that follows the kernel contract
(``docs/architecture.md``), calling the package's one after-step routine for its
samples and events (``integrate._common``), and a frozen solver class that declares
its backend and what is known about it, registered with ``integrate.register``.
Nothing in the package names it. It then runs in ``simulate`` (a config's method),
with events, in a sweep and in the Lyapunov spectrum.

References are independent of the package's output: the exact solution of the
harmonic oscillator (its zero crossings at (k + 1/2) pi), the exact discrete map of
Heun's method on a linear system (its stability function R(z) = 1 + z + z^2/2, so the
exact discrete Lyapunov exponent is ln|R(h lambda)| / h), and the order 2 of the
method, fitted on the pendulum against a Vern9 run at 1e-14.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numba as nb
import numpy as np
import pytest

import spatial_pendulum as sp
from spatial_pendulum import integrate as I
from spatial_pendulum.integrate import _common as C
from spatial_pendulum.integrate.backends import FixedStepExplicit
from spatial_pendulum.integrate.signatures import (
    BAD_SIZE,
    BUFFER_FULL,
    NONFINITE,
    RHS_SIGNATURE,
    TERMINATED,
)
from spatial_pendulum.integrate.solvers import _FixedStep

pytestmark = pytest.mark.filterwarnings("ignore::numba.NumbaPerformanceWarning")


@nb.njit
def heun_chunk(rhs, evfn, y, f, p, t0, h, i_start, i_stop, t_out, y_out, k, info, g_prev,
               flags, ev_t, ev_y, ev_i, tstate, dense, dstate):
    """Heun's steps ``i_start .. i_stop-1`` of size ``h`` from ``t0``: RK4's contract
    (the arguments of ``integrate.rk4.rk4_chunk``), the cubic Hermite interpolant of
    each step, its samples and events written by the package's after-step routine."""
    n = y.size
    if (f.size != n or y_out.shape[1] != n or ev_y.shape[1] != n or dense.shape[0] < 4
            or dense.shape[1] != n or dstate.size < 5 or flags.shape[0] != g_prev.size):
        info[0] = BAD_SIZE
        return k
    k2 = np.empty(n)
    tmp = np.empty(n)
    y1 = np.empty(n)
    f1 = np.empty(n)
    n_ev = g_prev.size
    g_new = np.empty(n_ev)
    g = np.empty(n_ev)
    xs = np.empty(n_ev)
    n_out = t_out.size
    room = y_out.shape[0]
    if dstate[2] != 0.0:  # the samples of a step that waited for the window
        k = C.flush_pending(C.HERMITE, dense, dstate, evfn, False, p, y, t_out, y_out, k,
                            tmp, tmp)
        if dstate[2] != 0.0:
            tstate[0] = t0 + i_start * h
            return k
    for i in range(i_start, i_stop):
        t = t0 + i * h
        blocked = C.before_step(n_ev, info[4], ev_t.size, k, room, n_out)
        if blocked != 0:
            if blocked == BUFFER_FULL:
                info[0] = BUFFER_FULL
            tstate[0] = t
            return k
        for j in range(n):
            tmp[j] = y[j] + h * f[j]
        rhs(t + h, tmp, p, k2)
        for j in range(n):
            y1[j] = y[j] + 0.5 * h * (f[j] + k2[j])
        rhs(t + h, y1, p, f1)  # the next step's first stage, and the interpolant's slope
        info[2] += 2
        if not (C.all_finite(y1) and C.all_finite(f1)):
            info[0] = NONFINITE
            tstate[0] = t
            return k
        t1 = t0 + (i + 1) * h
        fired = n_ev > 0 and C.step_events(evfn, evfn, False, t1, y1, p, tmp, g_prev, g_new,
                                           flags)
        stop = C.NO_STOP
        t_stop = t1
        if fired or (k < n_out and t_out[k] <= C.end_limit(C.HERMITE, t1, h)):
            for j in range(n):
                dense[0, j] = y[j]
                dense[1, j] = f[j]
                dense[2, j] = y1[j]
                dense[3, j] = f1[j]
            if fired:
                k, stop, t_stop = C.after_step(C.HERMITE, dense, t, h, t1, y1, evfn, evfn,
                                               False, p, g_prev, g_new, flags, xs, g, tmp, tmp,
                                               ev_t, ev_y, ev_i, info, t_out, y_out, k, dstate)
            else:
                k = C.write_samples(C.HERMITE, dense, t, h, t1, C.end_limit(C.HERMITE, t1, h),
                                    y1, evfn, False, p, tmp, tmp, t_out, y_out, k, dstate)
        if stop <= 1.0:  # a terminal event: end on its root
            for j in range(n):
                y[j] = tmp[j]
            rhs(t_stop, y, p, f)
            info[2] += 1
            info[1] += 1
            info[0] = TERMINATED
            tstate[0] = t_stop
            return k
        for j in range(n):
            y[j] = y1[j]
            f[j] = f1[j]
        info[1] += 1
    tstate[0] = t0 + i_stop * h
    return k


class HeunBackend(FixedStepExplicit):
    """RK4's family (its arrays, its call) with this module's kernel."""

    inlined: ClassVar[str | None] = None  # no kernel compiled per right-hand side

    def allocate(self, run: Any, n: int) -> None:
        super().allocate(run, n)
        self._kernel = heun_chunk


@dataclass(frozen=True)
class Heun(_FixedStep):
    """Heun's method (the explicit trapezoidal rule), order 2, fixed step ``dt``."""

    name: ClassVar[str] = "heun"
    order: ClassVar[int] = 2
    label: ClassVar[str] = "Heun"
    style: ClassVar[tuple[str, str]] = ("C3", "x")
    seconds_per_step: ClassVar[float] = 7e-8  # two evaluations, half RK4's four

    @classmethod
    def backend(cls) -> type[HeunBackend]:
        return HeunBackend


@pytest.fixture
def heun():
    """Heun registered for one test (the registry restored after it)."""
    assert "heun" not in I.SOLVERS
    assert I.register(Heun) is Heun
    yield Heun
    del I.SOLVERS["heun"]


@nb.njit(RHS_SIGNATURE)
def oscillator(t, x, p, out):
    out[0] = x[1]
    out[1] = -x[0]


@nb.njit(I.EVENT_SIGNATURE)
def position(t, x, p):
    return x[0]


def test_register_refuses_what_cannot_run(heun):
    class Nameless(Heun):
        name: ClassVar[str] = ""

    class Taken(Heun):
        name: ClassVar[str] = "rk4"

    class NoBackend(_FixedStep):
        name: ClassVar[str] = "nobackend"
        label: ClassVar[str] = "none"

    for cls, message in ((Nameless, "must declare its name and label"),
                         (Taken, "method name 'rk4' is taken by RK4"),
                         (NoBackend, "must have a backend"), (int, "must be a Solver subclass")):
        with pytest.raises(I.SolverError, match=message) as info:
            I.register(cls)
        assert "\n" not in str(info.value)
    assert I.register(Heun) is Heun  # again: the same class keeps its name
    assert I.make_solver("heun", dt=0.1) == Heun(dt=0.1)


def test_heun_takes_the_exact_discrete_steps_of_its_method(heun):
    """On x' = A x, Heun's step is exactly (I + hA + (hA)^2 / 2) x: the kernel's
    states against that matrix power, to rounding (20 steps: 1e-14)."""
    h, steps = 0.05, 20
    sol = I.solve(I.System(oscillator, 2), Heun(dt=h), [1.0, 0.0], h * steps)
    A = np.array([[0.0, 1.0], [-1.0, 0.0]])
    R = np.eye(2) + h * A + (h * A) @ (h * A) / 2
    exact = np.linalg.matrix_power(R, steps) @ np.array([1.0, 0.0])
    assert sol.success and sol.stats["nsteps"] == steps
    assert sol.stats["nfev"] == 2 * steps + 1  # two a step, and the first slope
    np.testing.assert_allclose(sol.y_final, exact, rtol=0, atol=1e-14)


def test_heun_events_are_located_on_its_interpolant(heun):
    """The zeros of x = cos t, found by the shared after-step routine on Heun's Hermite
    interpolant. Heun's step turns (x, x') by arg R(ih), R(z) = 1 + z + z^2 / 2 (its
    amplitude |R|^n moves no zero), so the discrete solution's zeros are at
    (k + 1/2) pi h / arg R(ih), 1.3e-4 before the exact ones at 7.85 s for h = 0.01.
    Between step ends the interpolant's slopes f(y_n) = i y_n differ from that
    rotation's, i (arg R / h) y_n, by h^2 / 6 relative, which moves the interpolant by
    at most h (h^2 / 6) / 4 = 4e-8: bound 1e-7, a thousand times below the method's
    own error (a root found on the step ends' chord, or by another interpolant, would
    be off by 1e-5)."""
    h = 0.01
    rate = math.atan2(h, 1 - h * h / 2) / h  # arg R(ih) / h
    ev = I.Event(position, direction=0, terminal=False)
    sol = I.solve(I.System(oscillator, 2), Heun(dt=h), [1.0, 0.0], 10.0, events=(ev,))
    times = sol.events[0].t
    assert times.size == 3
    np.testing.assert_allclose(times, (np.arange(3) + 0.5) * np.pi / rate, rtol=0, atol=1e-7)
    assert np.abs(times - (np.arange(3) + 0.5) * np.pi).max() > 1e-4  # Heun's, not cos's
    stop = I.Event(position, direction=-1, terminal=True)
    run = I.solve(I.System(oscillator, 2), Heun(dt=h), [1.0, 0.0], 10.0, events=(stop,))
    assert run.status == 1 and abs(run.t_final - np.pi / 2 / rate) < 1e-7
    assert abs(run.y_final[0]) < 1e-14  # the stop is on the root (a few ulp of t)


def test_heun_in_simulate_keeps_its_order(heun, seed_params):
    """The pendulum through ``simulate(method="heun")``: the error at 1 s against
    Vern9 at 1e-14 falls as dt^2 (fitted slope within 0.1 of 2)."""
    y0 = [0.0, math.pi / 3, 0.0, 0.0]
    ref = sp.simulate(seed_params, y0, 1.0, method="vern9", rtol=1e-14, atol=1e-14).y[-1]
    dts = np.array([4e-3, 2e-3, 1e-3, 5e-4])
    errors = []
    for dt in dts:
        run = sp.simulate(seed_params, y0, 1.0, method="heun", dt=float(dt))
        assert run.method == "heun" and run.success
        errors.append(np.abs(run.y[-1] - ref).max())
    slope = np.polyfit(np.log(dts), np.log(errors), 1)[0]
    assert abs(slope - 2.0) < 0.1, (slope, errors)


def test_heun_in_a_sweep_equals_simulate(heun, tmp_path, capsys):
    """A sweep file with method heun, run by the command (in this process, where Heun
    is registered): every point is ``simulate``'s run of its configuration, bit for
    bit (the one-by-one path of ``simulate_batch``: Heun declares no batch kernel)."""
    import xarray as xr

    from spatial_pendulum.cli.main import main
    from spatial_pendulum.io.sweep import load_sweep

    sweep = tmp_path / "heun.toml"
    sweep.write_text("""\
preset = "seed"
[solver]
method = "heun"
dt = 1e-3
t_end = 0.5
output_dt = 0.05
[sweep]
record = ["final_state", "max_abs_phi"]
[sweep.vary]
initial.phi = [0.3, 1.2]
model.tilt = [0.0, 20.0]
""", encoding="utf-8")
    code = main(["sweep", str(sweep), "--out", str(tmp_path / "o"), "--quiet"])
    assert code == 0, capsys.readouterr().err
    defn = load_sweep(sweep)
    with xr.open_dataset(tmp_path / "o" / "sweep.nc", engine="h5netcdf") as ds:
        for i in range(4):
            cfg = defn.point_config(i)
            run = sp.simulate(cfg.params, cfg.y0, **cfg.simulate_kwargs())
            assert run.method == "heun" and run.status == 0
            got = [ds[f"{k}_final"].values[i] for k in ("theta", "phi", "theta_dot", "phi_dot")]
            assert np.array_equal(np.array(got), run.y[-1])
            assert ds["max_abs_phi"].values[i] == np.max(np.abs(run.y[:, 1]))


def test_heun_runs_the_lyapunov_spectrum(heun):
    """The spectrum of x' = diag(0.3, -0.5) x with Heun: the tangent map of a step is
    diag(R(h lambda_i)) (R = 1 + z + z^2 / 2), so Benettin's exponents over T are
    exactly ln R(h lambda_i) / h plus the finite-time term of the initial vectors Q0,
    (1/T) ln(|det Q0[:i, :i]| / |det Q0[:i-1, :i-1]|), up to exp(-0.8 T) (e^-40 at
    T = 50); the sums of logarithms round to 1e-14: bound 1e-12."""
    from spatial_pendulum.chaos.lyapunov import initial_vectors, lyapunov_spectrum

    @nb.njit(RHS_SIGNATURE)
    def diagonal(t, x, p, out):
        out[0] = 0.3 * x[0]
        out[1] = -0.5 * x[1]

    h, T = 0.01, 50.0
    spec = lyapunov_spectrum(I.System(diagonal, 2), [1.0, 1.0], t_total=T, dt_orth=1.0,
                             solver=Heun(dt=h))
    q0 = initial_vectors(2, 2)
    minors = np.array([1.0, abs(q0[0, 0]), abs(np.linalg.det(q0))])
    finite = np.log(minors[1:] / minors[:-1]) / T
    method = np.array([math.log(1 + z + z * z / 2) / h for z in (0.3 * h, -0.5 * h)])
    np.testing.assert_allclose(spec.exponents, method + finite, rtol=0, atol=1e-12)


def test_a_registered_solvers_own_option_in_a_config_file(heun, tmp_path):
    """A solver registered after import brings its own option to config files: the
    [solver] keys and their integer types are read from the registry when a file is
    checked (an integer option stays an int), and the run is Heun's. Before
    registration the key is unknown (one line)."""
    from spatial_pendulum.io.config import load_config

    @dataclass(frozen=True)
    class CountedHeun(Heun):
        """Heun with an integer option of its own (reported in the settings only)."""

        tag: int = 0
        name: ClassVar[str] = "counted-heun"
        label: ClassVar[str] = "Heun (tagged)"

    path = tmp_path / "run.toml"
    path.write_text('[body1]\nmass = 1.0\nlength = 1.0\n[body2]\nmass = 1.0\nlength = 1.0\n'
                    '[solver]\nmethod = "counted-heun"\ndt = 1e-3\ntag = 7\nt_end = 0.1\n',
                    encoding="utf-8")
    with pytest.raises(sp.ConfigError, match=r"unknown key 'tag' in \[solver\]"):
        load_config(path)
    I.register(CountedHeun)
    try:
        cfg = load_config(path)
        assert cfg.solver["tag"] == 7 and type(cfg.solver["tag"]) is int
        run = sp.simulate(cfg.params, cfg.y0, **cfg.simulate_kwargs())
        plain = sp.simulate(cfg.params, cfg.y0, 0.1, method="heun", dt=1e-3)
        assert run.method == "counted-heun" and run.settings["tag"] == 7
        np.testing.assert_array_equal(run.y, plain.y)  # the same kernel, the same bits
    finally:
        del I.SOLVERS["counted-heun"]


def test_a_new_kernel_does_not_inherit_its_parents_batch_kernel(seed_params):
    """A subclass of RK4 that brings its own kernel (its backend) would run RK4's batch
    kernel in ``simulate_batch`` if it inherited ``batch_kernel``: it does not, and runs
    one by one; a batch kernel that simulate_batch has no driver for is one line."""

    @dataclass(frozen=True)
    class HeunOnRK4(I.RK4):
        name: ClassVar[str] = "heun-on-rk4"
        label: ClassVar[str] = "Heun (an RK4 subclass)"

        @classmethod
        def backend(cls) -> type[HeunBackend]:
            return HeunBackend

    @dataclass(frozen=True)
    class SameKernel(I.RK4):  # RK4's kernel: RK4's batch kernel is its own
        name: ClassVar[str] = "rk4-again"

    @dataclass(frozen=True)
    class Misdeclared(Heun):
        name: ClassVar[str] = "misdeclared"
        batch_kernel: ClassVar[str] = "heun_batch"

    assert HeunOnRK4.batch_kernel == "" and SameKernel.batch_kernel == "rk4_batch"
    y0 = [0.0, 1.0, 0.0, 0.0]
    for cls in (HeunOnRK4, Misdeclared):
        I.register(cls)
    try:
        # one by one: the trajectory is simulate's run of the subclass, Heun's bits
        ds = sp.simulate_batch(seed_params, [y0], 0.2, method="heun-on-rk4", dt=1e-3)
        alone = sp.simulate(seed_params, y0, 0.2, solver=HeunOnRK4(dt=1e-3))
        rk4 = sp.simulate(seed_params, y0, 0.2, method="rk4", dt=1e-3)
        np.testing.assert_array_equal(ds["phi"].values[0], alone.y[:, 1])
        assert not np.array_equal(alone.y, rk4.y)  # Heun's steps, not RK4's
        with pytest.raises(I.SolverError, match=r"^method 'misdeclared' declares batch_kernel "
                                                r"'heun_batch', which is none of") as info:
            sp.simulate_batch(seed_params, [y0], 0.2, method="misdeclared", dt=1e-3)
        assert "\n" not in str(info.value)
    finally:
        for cls in (HeunOnRK4, Misdeclared):
            del I.SOLVERS[cls.name]
