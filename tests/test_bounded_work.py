"""Work bounded before it starts (issue 29): every request that allocates or loops by
a user's numbers is refused up front with its estimate, in one line naming the
parameter (:mod:`spatial_pendulum.integrate.budget`); no Newton iteration or step
count without a bound is reachable from input; a long run ends on SIGTERM; a user's
rhs that writes past ``out`` or raises gives a clear error or a failed Solution.

The command-line cases run as separate processes (``python -m spatial_pendulum``), in
the manner of tests/test_faults.py: an exit status, a crash or a signal is the
process's."""

from __future__ import annotations

import math
import os
import resource
import signal
import subprocess
import sys
import textwrap
import threading
import time
import tracemalloc
import types
from pathlib import Path

import numba
import numpy as np
import pytest

from spatial_pendulum import integrate as I
from spatial_pendulum.integrate import budget
from spatial_pendulum.integrate.signatures import RAISED

ROOT = Path(__file__).resolve().parents[1]
FURUTA = ROOT / "examples" / "furuta_qube_servo2.toml"
PAPER = ROOT / "examples" / "paper.toml"


def cli(*args: object, timeout: float = 120) -> tuple[subprocess.CompletedProcess[str], float]:
    started = time.monotonic()
    proc = subprocess.run([sys.executable, "-m", "spatial_pendulum", *map(str, args)],
                          capture_output=True, text=True, timeout=timeout, cwd=ROOT)
    return proc, time.monotonic() - started


def one_line(err: str) -> str:
    assert err.count("\n") == 1 and "Traceback" not in err, err
    return err.rstrip("\n")


def furuta(folder: Path, replace: dict[str, str], *, append: str = "") -> Path:
    """The QUBE-Servo 2 preset with whole lines replaced (by their key) and more added."""
    lines = []
    for line in FURUTA.read_text().splitlines():
        key = line.split("=")[0].strip()
        lines.append(replace.pop(key) if key in replace else line)
    assert not replace, replace
    path = folder / "control.toml"
    path.write_text("\n".join(lines) + "\n" + append)
    return path


# ------------------------------------------------------------------ the budget
def test_a_cost_at_the_limit_passes_and_one_byte_or_step_more_is_refused():
    at = budget.Cost("f", "the number of things", "3 things", nbytes=1000, steps=50)
    assert at.check(memory=1000, steps=50) is at
    with pytest.raises(I.SolverError) as exc:
        budget.Cost("f", "the number of things", "3 things", nbytes=1001).check(memory=1000)
    assert str(exc.value) == ("f: 3 things need 1 kB; the limit is 1 kB: change the number "
                              "of things")
    with pytest.raises(I.SolverError) as exc:
        budget.Cost("f", "dt", "51 steps", steps=51).check(steps=50)
    assert str(exc.value) == "f: 51 steps take 51 steps; the limit is 50 steps: change dt"


@pytest.mark.parametrize("field", ["nbytes", "steps"])
@pytest.mark.parametrize(("value", "refused"), [
    (1000, False), (1001, True), (math.inf, True), (math.nan, True), (-1, True),
    (-math.inf, True)], ids=["limit", "one-past", "inf", "nan", "negative", "-inf"])
def test_a_cost_that_is_not_a_finite_number_within_the_limit_is_refused(field, value, refused):
    cost = budget.Cost("f", "x", "some things", **{field: value})
    if not refused:
        assert cost.check(memory=1000, steps=1000) is cost
        return
    with pytest.raises(I.SolverError) as exc:
        cost.check(memory=1000, steps=1000)
    text = str(exc.value)
    assert "\n" not in text and text.startswith("f: some things ") and text.endswith(": change x")
    if not value >= 0:  # NaN, negative: no estimate
        unit = "bytes" if field == "nbytes" else "steps"
        assert text == f"f: some things have no estimate of their {unit} (got {value!r}): change x"
    elif field == "nbytes":
        assert "need" in text and "the limit is 1 kB" in text
    else:
        assert "steps; the limit is 1e+03 steps" in text


def test_intervals_refuses_nan_and_negative_ratios():
    assert budget.intervals(0.2) == 1
    assert budget.intervals(2.5e6) == 2500000
    assert budget.intervals(math.inf) == math.inf  # the Cost then refuses it
    for ratio in (math.nan, -1.0, -math.inf):
        with pytest.raises(I.SolverError, match=r"^the number of intervals must be a number "
                                                r">= 0, got (nan|-1\.0|-inf)$"):
            budget.intervals(ratio)


def test_the_default_memory_limit_is_half_the_least_of_memory_cgroup_and_rlimit(monkeypatch,
                                                                                  tmp_path):
    phys = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    assert budget.physical_memory() == phys
    soft = resource.getrlimit(resource.RLIMIT_AS)[0]
    bounds = [phys] + ([soft] if soft != resource.RLIM_INFINITY else [])
    if budget.cgroup_memory() is not None:
        bounds.append(budget.cgroup_memory())
    assert budget.memory_limit() == int(min(bounds) * 0.5)
    # a cgroup's memory.max: a number bounds it, "max" does not
    limit = tmp_path / "memory.max"
    limit.write_text("1000000\n")
    assert budget.cgroup_memory(str(limit)) == 10**6
    limit.write_text("max\n")
    assert budget.cgroup_memory(str(limit)) is None
    assert budget.cgroup_memory(str(tmp_path / "none")) is None
    limit.write_text("2000000\n")
    monkeypatch.setattr(budget, "CGROUP_MEMORY_MAX", str(limit))
    monkeypatch.setattr(budget, "cgroup_memory", lambda path=str(limit): 2 * 10**6)
    assert budget.memory_limit() == 10**6
    with pytest.raises(I.SolverError) as exc:
        budget.Cost("f", "x", "many", nbytes=10**6 + 1).check()
    assert str(exc.value) == ("f: many need 1 MB; the limit is 1 MB (0.5 of the 2 MB of memory "
                              "this process may use: its cgroup's memory.max): change x")
    monkeypatch.setattr(budget, "cgroup_memory", lambda path=None: None)
    with pytest.raises(I.SolverError, match=r"the limit is .* \(0\.5 of this machine's "):
        budget.Cost("f", "x", "many", nbytes=phys).check()


_RLIMIT_SCRIPT = textwrap.dedent("""
    import sys
    import numpy as np
    from spatial_pendulum import simulate_batch
    from spatial_pendulum.integrate import SolverError, budget
    from spatial_pendulum.io.cases import paper_config
    from spatial_pendulum.simulation.batch import memory_cost

    params = paper_config().params
    n = int(sys.argv[1])
    print(memory_cost(n, 1001, len(params.vector)).nbytes, budget.memory_limit(), flush=True)
    y0 = np.broadcast_to(np.array([0.0, 1.0, 0.0, 0.0]), (n, 4))
    try:
        simulate_batch(params, y0, 1.0, output_dt=1e-3)
    except SolverError as exc:
        print(exc)
""")


def test_a_request_within_physical_memory_but_beyond_rlimit_as_is_refused(tmp_path):
    """Under a soft RLIMIT_AS of 6 GB the limit is 3 GB; a request of 4.85 GB (below
    half of the physical memory, the old limit) is refused in one line, not a
    MemoryError."""
    rlimit = 6 * 10**9
    n = 100_000  # x 1001 samples x (6 values + ...) x 8 bytes: 4.85 GB
    if budget.physical_memory() * 0.5 <= 4.9e9:
        pytest.skip("the request must lie below half of this machine's memory")
    script = tmp_path / "rlimit.py"
    script.write_text(_RLIMIT_SCRIPT)
    hard = resource.getrlimit(resource.RLIMIT_AS)[1]

    def lower() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (rlimit, hard))

    proc = subprocess.run([sys.executable, str(script), str(n)], capture_output=True,
                          text=True, timeout=300, preexec_fn=lower, cwd=ROOT)
    assert proc.returncode == 0, (proc.returncode, proc.stderr)
    numbers, message = proc.stdout.splitlines()
    need, limit = numbers.split()
    assert int(limit) == rlimit // 2 < int(need) < budget.physical_memory() * 0.5
    assert message == ("simulate_batch: 1e+05 trajectories x 1001 samples x 6 values (the "
                       "state, energy, p_theta) of 8 bytes need 4.85 GB; the limit is 3 GB (0.5 "
                       "of the 6 GB of memory this process may use: its RLIMIT_AS): change "
                       "the number of trajectories, output_dt or t_eval")


# ------------------------------------------------------------- simulate_batch
def test_the_batch_estimate_is_the_hand_computed_one():
    from spatial_pendulum.simulation.batch import memory_cost

    # per trajectory: 6 floats a sample, its 15 parameters twice, 4 + 4 + 5 + 10 more
    cost = memory_cost(10**6, 10**4, 15, 0)
    assert cost.nbytes == 10**6 * (10**4 * 6 + 2 * 15 + 2 * 4 + 5 + 10) * 8
    assert cost.steps == 0
    assert memory_cost(10, 11, 15, 1000).steps == 10 * 1000


def test_the_batch_estimate_is_within_a_stated_factor_of_the_measured_peak():
    """The estimate against what simulate_batch really allocates (tracemalloc's peak;
    numpy traces its allocations), for 2000 trajectories x 2001 samples. Measured here
    (numpy 2, xarray): the estimate is 0.996 of the peak (193.6 MB measured, 192.9 MB
    estimated: the output's 6 values a sample dominate, the rest is the per-trajectory
    terms and Python's small objects). The bounds leave room for other versions'
    overheads, but a 10x (or even 1.3x) underestimate or a 2x overestimate fails."""
    from spatial_pendulum import simulate_batch
    from spatial_pendulum.io.cases import paper_config
    from spatial_pendulum.simulation.batch import memory_cost

    params = paper_config().params
    y0 = np.tile([0.0, 1.0, 0.0, 0.0], (2000, 1))
    simulate_batch(params, y0[:2], 2.0, output_dt=1e-3)  # compiled before it is traced
    tracemalloc.start()
    try:
        ds = simulate_batch(params, y0, 2.0, output_dt=1e-3)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert ds.theta.shape == (2000, 2001)
    estimate = memory_cost(2000, 2001, len(params.vector)).nbytes
    assert peak > 1.5e8  # the output itself was traced: 2000 x 2001 x 6 x 8 bytes
    assert 0.9 * peak <= estimate <= 1.5 * peak, (estimate, peak)


@pytest.mark.parametrize(("n", "samples", "shown"), [(10**6, 10**4 + 1, "480 GB"),
                                                     (10**8, 1001, "4.85 TB")])
def test_simulate_batch_refuses_a_request_beyond_memory_at_once(n, samples, shown,
                                                                monkeypatch):
    from spatial_pendulum import simulate_batch
    from spatial_pendulum.io.cases import paper_config

    monkeypatch.setattr(budget, "memory_limit", lambda: 64 * 10**9)
    y0 = np.broadcast_to(np.array([0.0, 1.0, 0.0, 0.0]), (n, 4))  # no memory of its own
    started = time.monotonic()
    with pytest.raises(I.SolverError) as exc:
        simulate_batch(paper_config().params, y0, 10.0, output_dt=10.0 / (samples - 1))
    assert time.monotonic() - started < 2
    assert str(exc.value).startswith(
        f"simulate_batch: {n:.3g} trajectories x {samples:.4g} samples x 6 values (the state, "
        f"energy, p_theta) of 8 bytes need {shown}; the limit is 64 GB")
    assert str(exc.value).endswith("change the number of trajectories, output_dt or t_eval")


def test_simulate_batch_at_exactly_its_estimate_runs_and_one_byte_less_refuses(monkeypatch):
    from spatial_pendulum import simulate_batch
    from spatial_pendulum.io.cases import paper_config
    from spatial_pendulum.simulation.batch import memory_cost

    params = paper_config().params
    need = memory_cost(3, 11, len(params.vector)).nbytes
    monkeypatch.setattr(budget, "memory_limit", lambda: need)
    ds = simulate_batch(params, [[0.0, 1.0, 0.0, 0.0]] * 3, 1.0, output_dt=0.1)
    assert ds.theta.shape == (3, 11)
    monkeypatch.setattr(budget, "memory_limit", lambda: need - 1)
    with pytest.raises(I.SolverError, match=r"^simulate_batch: 3 trajectories x 11 samples"):
        simulate_batch(params, [[0.0, 1.0, 0.0, 0.0]] * 3, 1.0, output_dt=0.1)


def test_simulate_refuses_samples_beyond_memory(monkeypatch):
    from spatial_pendulum import simulate
    from spatial_pendulum.io.cases import paper_config

    monkeypatch.setattr(budget, "memory_limit", lambda: 8 * 10**5)
    # 10001 samples x (t, 4 integrated, 4 state, energy, p_theta) = 11 floats
    with pytest.raises(I.SolverError) as exc:
        simulate(paper_config().params, [0.0, 1.0, 0.0, 0.0], 1.0, output_dt=1e-4)
    assert str(exc.value).startswith("simulate: 1e+04 samples x 11 values of 8 bytes need "
                                     "880 kB; the limit is 800 kB")
    assert str(exc.value).endswith(": change output_dt or t_eval")


# ------------------------------------------------------------------- Newton
@pytest.mark.parametrize("cls", [I.Gauss8, I.ImplicitMidpoint])
def test_newton_iterations_and_tolerances_are_bounded(cls):
    assert cls(dt=0.1, max_iter=1000).max_iter == 1000
    assert cls(dt=0.1, newton_rtol=1e-16).newton_rtol == 1e-16
    with pytest.raises(I.SolverError, match=r"^max_iter must be <= 1000 Newton iterations "
                                            r"per step, got 1001$"):
        cls(dt=0.1, max_iter=1001)
    with pytest.raises(I.SolverError, match=r"^max_iter must be <= 1000 .* got 1000000000$"):
        cls(dt=0.1, max_iter=10**9)
    with pytest.raises(I.SolverError, match=r"^newton_rtol must be 0 or lie in \[1e-16, 1\)"):
        cls(dt=0.1, newton_rtol=1e-300, newton_atol=1e-300)


def test_max_steps_of_an_adaptive_method_is_bounded():
    assert I.DOP853(max_steps=10**15).max_steps == 10**15
    with pytest.raises(I.SolverError, match=r"^max_steps must be <= 1e\+15, got 10{16}$"):
        I.DOP853(max_steps=10**16)


def test_a_gauss8_config_with_unreachable_newton_tolerances_is_refused(tmp_path):
    path = tmp_path / "run.toml"
    path.write_text(PAPER.read_text().split("[solver]")[0] + textwrap.dedent("""
        [solver]
        method = "gauss8"
        dt = 0.01
        t_end = 1.0
        newton_rtol = 1e-300
        newton_atol = 1e-300
        max_iter = 1000000000
        """))
    proc, took = cli("simulate", path, "--out", tmp_path / "run.csv", "--quiet")
    assert took < 60
    assert proc.returncode == 2, proc.stderr
    assert "newton_rtol must be 0 or lie in [1e-16, 1)" in one_line(proc.stderr)
    assert not (tmp_path / "run.csv").exists()


# ------------------------------------------------------------ the user's rhs
_RHS_SCRIPT = textwrap.dedent("""
    import numba
    from spatial_pendulum.integrate import RK4, System, SolverError, solve

    @numba.njit
    def past_out(t, y, p, out):
        out[0] = y[1]
        out[1] = -y[0]
        for i in range(2, 2000000):
            out[i] = 1e300

    try:
        solve(System(past_out, 2), RK4(dt=0.01), [1.0, 0.0], 1.0)
    except SolverError as exc:
        print(exc)
""")


def test_an_rhs_that_writes_past_out_is_an_error_not_a_crash(tmp_path):
    script = tmp_path / "rhs.py"
    script.write_text(_RHS_SCRIPT)
    proc = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, (proc.returncode, proc.stderr)  # -11: a segfault
    assert proc.stdout.strip() == (
        "rhs raised IndexError: index is out of bounds (it reads or writes past an array: "
        "y and out have 2 components, p 0), at its first evaluation (t = 0.0, "
        "y = [1.0, 0.0])")


@numba.njit
def _raises_late(t, y, p, out):
    out[0] = y[1]
    out[1] = -y[0]
    if t > 0.5:
        raise ValueError("no rate beyond t = 0.5")


@numba.njit
def _raises_at_once(t, y, p, out):
    raise ZeroDivisionError("nothing to divide")


@pytest.mark.parametrize("solver", [I.RK4(dt=0.01), I.DOP853()], ids=["rk4", "dop853"])
def test_an_rhs_that_raises_gives_a_failed_solution_naming_the_exception(solver, capfd):
    sol = I.solve(I.System(_raises_late, 2), solver, [1.0, 0.0], 1.0,
                  saveat=np.linspace(0.0, 1.0, 11))
    assert sol.success is False
    assert sol.status == RAISED
    assert "raised an exception (ValueError: no rate beyond t = 0.5)" in sol.message
    assert "Exception ignored" not in capfd.readouterr().err
    assert np.all(sol.t <= 0.5 + 1e-12)  # no sample from the chunk it was raised in


def test_an_rhs_that_raises_at_its_first_evaluation_is_refused_in_one_line():
    with pytest.raises(I.SolverError) as exc:
        I.solve(I.System(_raises_at_once, 2), I.RK4(dt=0.1), [1.0, 0.0], 1.0)
    assert str(exc.value) == ("rhs raised ZeroDivisionError: nothing to divide, at its first "
                              "evaluation (t = 0.0, y = [1.0, 0.0])")


@numba.njit
def _raises_at_03(t, y, p, out):
    out[0] = y[1]
    out[1] = -y[0]
    if t > 0.3:
        raise ValueError("thread one: no rate beyond t = 0.3")


@numba.njit
def _raises_at_07(t, y, p, out):
    out[0] = y[1]
    out[1] = -y[0]
    if t > 0.7:
        raise RuntimeError("thread two: no rate beyond t = 0.7")


@numba.njit
def _harmonic(t, y, p, out):
    out[0] = y[1]
    out[1] = -y[0]


def _fake_unraisable(message: str) -> types.SimpleNamespace:
    return types.SimpleNamespace(exc_type=RuntimeError, exc_value=RuntimeError(message),
                                 exc_traceback=None, err_msg=None, object=None)


def _around_first_call(monkeypatch, before, after=lambda: None) -> None:
    """Integrator._call runs ``before()`` and ``after()`` around its first call in each
    thread: inside the guarded kernel call (its collector set), around the kernel."""
    from spatial_pendulum.integrate.integrator import Integrator

    real = Integrator._call
    first = threading.local()

    def call(self, bound, budget):
        if getattr(first, "done", False):
            return real(self, bound, budget)
        first.done = True
        before()
        try:
            return real(self, bound, budget)
        finally:
            after()

    monkeypatch.setattr(Integrator, "_call", call)


def _installed_hook_records(monkeypatch) -> list:
    """A recording ``sys.unraisablehook`` as the one installed before the package's
    (restored afterwards, with the hook the package forwards to)."""
    from spatial_pendulum.integrate import integrator

    seen: list = []
    monkeypatch.setattr(integrator, "_previous_hook", getattr(integrator, "_previous_hook", None),
                        raising=False)
    monkeypatch.setattr(sys, "unraisablehook", seen.append)
    return seen


def test_runs_in_two_threads_each_fail_with_their_own_exception(monkeypatch):
    """Both threads are inside their guarded kernel calls at once, in an order forced
    by events: thread one enters first, then thread two, then thread one's kernel runs
    (and raises) while thread two waits inside its call, then thread two's. A hook
    swapped per call (the old way) handed thread one's exception to thread two, lost
    thread two's to the hook installed before, and left a stale hook installed."""
    from spatial_pendulum.integrate import integrator

    for rhs in (_raises_at_03, _raises_at_07):  # compiled (and checked) in one thread first
        I.solve(I.System(rhs, 2), I.RK4(dt=0.01), [1.0, 0.0], 0.1)
    seen = _installed_hook_records(monkeypatch)
    one_inside, two_inside, one_done = (threading.Event() for _ in range(3))

    def before():
        if threading.current_thread().name == "one":
            one_inside.set()
            assert two_inside.wait(60)
        else:
            two_inside.set()
            assert one_done.wait(60)

    def after():
        if threading.current_thread().name == "one":
            one_done.set()

    _around_first_call(monkeypatch, before, after)
    results: dict = {}

    def run(rhs):
        # no saveat: the whole run is one kernel chunk, inside the window
        results[threading.current_thread().name] = I.solve(I.System(rhs, 2), I.RK4(dt=0.01),
                                                           [1.0, 0.0], 1.0)

    one = threading.Thread(target=run, args=(_raises_at_03,), name="one")
    two = threading.Thread(target=run, args=(_raises_at_07,), name="two")
    one.start()
    assert one_inside.wait(60)
    two.start()
    for t in (one, two):
        t.join(120)
    one, two = results["one"], results["two"]
    assert one.success is False and one.status == RAISED
    assert "(ValueError: thread one: no rate beyond t = 0.3)" in one.message
    assert "RuntimeError" not in one.message
    assert two.success is False and two.status == RAISED
    assert "(RuntimeError: thread two: no rate beyond t = 0.7)" in two.message
    assert "ValueError" not in two.message
    assert seen == []  # neither exception leaked to the hook installed before
    # the hook left installed is the package's one, which forwards to that hook
    assert sys.unraisablehook is integrator._unraisable
    fake = _fake_unraisable("after the runs")
    sys.unraisablehook(fake)
    assert seen == [fake]


class _RaisesWhenCollected:
    def __del__(self):
        raise OSError("another thread's __del__")


def test_an_unraisable_of_another_thread_during_a_run_is_not_the_runs(monkeypatch):
    """While this thread is inside its guarded kernel call, another thread drops an
    object whose __del__ raises: that exception goes to the hook installed before,
    and the run succeeds."""
    from spatial_pendulum.integrate import integrator

    I.solve(I.System(_harmonic, 2), I.RK4(dt=0.01), [1.0, 0.0], 0.1)  # compiled first
    seen = _installed_hook_records(monkeypatch)

    def elsewhere():
        def drop():
            obj = _RaisesWhenCollected()
            del obj  # its __del__ runs here, in this other thread

        other = threading.Thread(target=drop)
        other.start()
        other.join(60)

    _around_first_call(monkeypatch, elsewhere)
    sol = I.solve(I.System(_harmonic, 2), I.RK4(dt=0.01), [1.0, 0.0], 1.0)
    assert sol.success is True, sol.message
    assert [type(u.exc_value) for u in seen] == [OSError]
    assert str(seen[0].exc_value) == "another thread's __del__"
    assert sys.unraisablehook is integrator._unraisable
    fake = _fake_unraisable("after the run")
    sys.unraisablehook(fake)
    assert seen[-1] is fake


@numba.njit
def _writes_past_out(t, y, p, out):
    out[0] = y[1]
    out[1] = -y[0]
    out[2] = 1.0


def test_the_chaos_indicators_check_the_users_rhs_too():
    """max_lyapunov integrates the package's pair system built on the user's rhs: the
    user's rhs still has its bounds-checked first evaluation."""
    from spatial_pendulum.chaos import max_lyapunov

    with pytest.raises(I.SolverError, match=r"^rhs raised IndexError: index is out of bounds"):
        max_lyapunov(I.System(_writes_past_out, 2), [1.0, 0.0], t_total=1.0, dt_renorm=0.5)


# ------------------------------------------------------------------ analyses
def test_max_lyapunov_refuses_a_dt_renorm_without_end():
    from spatial_pendulum.chaos import max_lyapunov
    from spatial_pendulum.io.cases import paper_config
    from spatial_pendulum.model.compiled import Model

    system = Model(paper_config().params).system()
    started = time.monotonic()
    with pytest.raises(I.SolverError) as exc:
        max_lyapunov(system, [0.0, 1.0, 0.0, 0.0], t_total=10.0, dt_renorm=1e-300)
    assert time.monotonic() - started < 5
    assert str(exc.value).startswith("dt_renorm: 1e+301 intervals of 1e-300 s over 10 s")
    assert str(exc.value).endswith("change dt_renorm or t_total")


def test_the_chaos_estimates_are_the_hand_computed_ones():
    from spatial_pendulum.chaos.maps import grid_cost
    from spatial_pendulum.chaos.poincare import orbits_cost

    assert grid_cost(10**5, 10**5, 3).nbytes == 10**10 * (180 + 32 + 44)
    assert grid_cost(10**5, 10**5, 3).steps == 3 * 10**10
    assert orbits_cost(10**9).nbytes == 10**9 * (4 * 3 * 8 + 130 + 32)


_DT_ORTH_REFUSED = ("chaos-map: inf intervals of 1e-300 s over 1e+10 s a point take more "
                    "than 1e+308 steps; the limit is 1e+15 steps: change dt_orth (--dt-orth) "
                    "or t_total (--t-total)")


def test_a_chaos_map_with_intervals_beyond_any_count_is_refused_in_one_line(tmp_path):
    """t_total / dt_orth = inf (it overflowed round() with an OverflowError traceback,
    exit 1): counted by budget.intervals, as lyapunov_spectrum counts them."""
    from spatial_pendulum.chaos import chaos_map

    with pytest.raises(I.SolverError) as exc:
        chaos_map(lambda x, y: None, [0.1, 0.2], [0.0, 0.1], t_total=1e10, dt_orth=1e-300,
                  solver=I.DOP853(), workers=1)
    assert str(exc.value) == _DT_ORTH_REFUSED
    from spatial_pendulum.chaos.maps import grid_cost

    assert grid_cost(2, 3, math.inf).steps == math.inf  # a float count, no int() of it
    assert grid_cost(2, 3, 10**6).steps == 6 * 10**6
    proc, _ = cli("chaos-map", "--preset", "seed", "--method", "dop853", "--x",
                  "phi:0.1:0.2:2", "--y", "theta:0:0.1:2", "--t-total", "1e10", "--dt-orth",
                  "1e-300", "--out", tmp_path / "m.nc")
    assert proc.returncode == 2, proc.stderr
    assert one_line(proc.stderr) == f"spatial-pendulum: error: {_DT_ORTH_REFUSED}"
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(("args", "expected"), [
    (("poincare", PAPER, "--out", "p.png", "--orbits", 10**9),
     "spatial-pendulum: error: poincare: 1e+09 orbits x 258 bytes need 258 GB; the limit is "),
    (("divergence", PAPER, "--out", "d.png", "--output-dt", 1e-300),
     "spatial-pendulum: error: divergence: 3e+301 samples (30 s every 1e-300 s) x 23 values "
     "of 8 bytes need "),
    (("divergence", PAPER, "--out", "d.png", "--d0", 1e300),
     "spatial-pendulum: error: --d0 must be < --threshold = 0.01 (the separation that ends "
     "predictability), got 1e+300"),
    (("chaos-map", PAPER, "--x", "theta:0:1:100000", "--y", "phi:0:1:100000", "--out", "m.nc"),
     "spatial-pendulum: error: chaos-map: 1e+05 x 1e+05 = 1e+10 points x 256 bytes need "
     "2.56 TB; the limit is "),
    (("chaos-map", PAPER, "--x", "theta:0:1:10000000000", "--y", "phi:0:1:2", "--out", "m.nc"),
     "spatial-pendulum: error: chaos-map: 1e+10 x 1 = 1e+10 points x 256 bytes need 2.56 TB; "),
], ids=["poincare-orbits", "divergence-output-dt", "divergence-d0", "chaos-map-grid",
        "chaos-map-axis"])
def test_a_chaos_command_beyond_its_budget_is_refused_in_one_line(args, expected, tmp_path):
    proc, took = cli(*[tmp_path / a if isinstance(a, str) and a.endswith((".png", ".nc"))
                       else a for a in args])
    assert proc.returncode == 2, proc.stderr
    assert one_line(proc.stderr).startswith(expected)
    assert took < 60
    assert list(tmp_path.iterdir()) == []


# ------------------------------------------------------------------- control
def test_a_failed_control_run_is_a_failed_run():
    from spatial_pendulum.analysis import control as C
    from spatial_pendulum.errors import RunFailed
    from spatial_pendulum.io.config import load_config
    from spatial_pendulum.model.compiled import Model
    from spatial_pendulum.model.forces import Forces

    cfg = load_config(FURUTA)
    model = Model(cfg.params, Forces(cfg.forces.friction, motor=cfg.forces.motor))
    ctrl = C.lqr(C.plant(model), [1, 10, .1, .1], 0.01)
    with pytest.raises(RunFailed, match=r"^the swing-up run failed: The step budget max_steps "
                                        r"was exhausted at t = .* \(100 steps"):
        # 100 steps: the swing-up of issue 24 takes fewer than 1000 at 1e-12
        C.swing_up(ctrl, [0.0, 0.05, 0.0, 0.0], 10.0, limit=10.0,
                   solver=I.DOP853(rtol=1e-12, atol=1e-12, max_steps=100))


@pytest.mark.parametrize(("replace", "expected"), [
    ({"t_end": "t_end = 1e12"},
     "spatial-pendulum: error: control: 1e+15 samples (1e+12 s every 0.001 s) x 18 values of "
     "8 bytes need 144 PB; the limit is "),
    pytest.param({"q": "q = [1e300, 10.0, 0.1, 0.1]"},
                 "spatial-pendulum: error: q = [1e+300, 10.0, 0.1, 0.1] and r = [0.01] have "
                 "no LQR solution (the Riccati equation: ", marks=pytest.mark.slow),
    pytest.param({"r": "r = 1e-300"},
                 "spatial-pendulum: error: q = [1.0, 10.0, 0.1, 0.1] and r = [1e-300] have "
                 "no LQR solution (the Riccati equation: ", marks=pytest.mark.slow),
    pytest.param({"axis_angle": "axis_angle = 0.0"},
                 "spatial-pendulum: error: the plant linearised about (theta, phi) = (0, 0) rad "
                 "is not controllable from the torque on joint(s) 1 (controllability rank 2 "
                 "of 4)", marks=pytest.mark.slow),
], ids=["t_end", "q", "r", "uncontrollable"])
def test_a_control_request_out_of_bounds_is_one_line(replace, expected, tmp_path):
    cfg = furuta(tmp_path, replace)
    proc, took = cli("control", cfg, "--out", tmp_path / "out", "--quiet")
    assert took < 60
    assert proc.returncode == 2, proc.stderr
    assert one_line(proc.stderr).startswith(expected)
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_a_chattering_swing_up_fails_fast_as_a_failed_run(tmp_path):
    """energy_gain = 1e300: a bang-bang torque that chatters, 2.5e5 steps a second of
    the run (it ran for more than 14 minutes); the step budget ends it."""
    cfg = furuta(tmp_path, {"t_end": "t_end = 10.0\nenergy_gain = 1e300"})
    proc, took = cli("control", cfg, "--out", tmp_path / "out", "--quiet")
    assert proc.returncode == 3, proc.stderr
    assert one_line(proc.stderr).startswith(
        "spatial-pendulum: failed: the swing-up run failed: The step budget max_steps was "
        "exhausted at t = ")
    assert "lower [control] energy_gain" in proc.stderr
    assert took < 90


@pytest.mark.slow
def test_sigterm_ends_a_long_control_run(tmp_path):
    """A swing-up run of 1e6 s (the balance after the switch: minutes of DOP853 steps)
    ends within seconds of SIGTERM sent by pid; one kernel call took the whole run,
    deaf to the signal, before Integrator.advance called kernels a CHUNK at a time."""
    cfg = furuta(tmp_path, {"t_end": "t_end = 1e6", "output_dt": "output_dt = 5.0"})
    proc = subprocess.Popen([sys.executable, "-m", "spatial_pendulum", "control", cfg, "--out",
                             tmp_path / "out", "--quiet"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, cwd=ROOT)
    try:
        time.sleep(20)  # imports, the design, the disturbance run: then the swing-up
        assert proc.poll() is None, proc.communicate()
        sent = time.monotonic()
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
        assert time.monotonic() - sent < 10
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 128 + signal.SIGTERM, err
    assert one_line(err) == "spatial-pendulum: stopped by SIGTERM; no output written"
    assert not (tmp_path / "out").exists()
