"""Benchmarks of spatial-pendulum against a plain C RK4 and SciPy, all in one run.

Usage (from the repository root; ``make bench`` runs the first line)::

    .venv/bin/python benchmarks/run.py                  # full run, about 1-2 minutes
    .venv/bin/python benchmarks/run.py --quick          # smoke run, a few seconds
    .venv/bin/python benchmarks/run.py --json PATH      # results JSON (default below)

Every case is the seed's pendulum: two uniform rods of 1 kg and 1 m, ``full``
inertia, released from rest at phi0 = pi/3 (theta0 = 0). Measured, in this order:

1. ``rk4``: ns per RK4 step of ``simulate(method="rk4")`` (the kernel compiled with
   the seed's specialised equations inlined, ``model.kernels``, sparse output)
   against ``rk4_compact.c``, a hand-written C RK4 of the compact equations of the
   seed's geometry (A(phi), B(phi), C and their derivatives, one sin and one cos per
   evaluation) built with ``gcc -O3``. Diagnostic variants explain the ratio (see
   ``docs/benchmarks.md``), among them ``rk4.c``, the C RK4 of the generated general
   equations (``pendulum_rhs.h``).
2. ``dop853``: ``simulate(method="dop853")`` against ``scipy.integrate.solve_ivp
   (method="DOP853")`` with a Python right-hand side, both at rtol = atol = 1e-12
   over 10 s (the target's case) and over 100 s (a longer span, from which the cost
   of one more step follows); their errors against a tight reference are reported
   side by side. Diagnostics: the kernel alone, the kernel with the stage sums as
   loops over the tableau, the fixed cost of a call, the cost of a function argument.
3. ``cli``: a 5e7-step RK4 run through ``spatial-pendulum simulate`` (process wall
   time, start-up included) against the compact C program doing the same 5e7 steps.
4. ``paper``, ``version``: wall time of ``spatial-pendulum paper --out DIR`` (after
   one untimed run that fills numba's cache) and of ``spatial-pendulum --version``.

The machine is shared, so the cases are interleaved round by round and every
figure is the **minimum** over the repeats (the run least disturbed by other
processes); medians are in the JSON as well. In-process step costs use CPU time
(``time.process_time``, ``CLOCK_PROCESS_CPUTIME_ID`` in C), which does not count
time the process spent descheduled; whole-process figures use wall time.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import importlib.util
import inspect
import json
import math
import os
import platform
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import textwrap
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from spatial_pendulum.io.cases import paper_config

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
BUILD = HERE / "build"
DEFAULT_JSON = BUILD / "results.json"
CLI = Path(sys.executable).with_name("spatial-pendulum")
CFLAGS = ("-O3", "-std=c99", "-D_POSIX_C_SOURCE=199309L", "-Wall", "-Wextra")

#: The seed case: the paper's (spatial_pendulum.io.cases), thin-rod inertia.
CASE = paper_config("full")
PHI0 = CASE.y0[1]
Y0 = CASE.y0

#: Targets of the issue (ratios are package / baseline, except dop853: scipy / package).
TARGETS = {
    "rk4_ratio_max": 1.1,  # issue 15, against the hand-written compact C
    "dop853_speedup_min": 150.0,  # issue 15
    "cli_ratio_max": 1.2,  # issue 15, against the hand-written compact C
    "paper_s_max": 3.0,
    "version_s_max": 0.5,
}

#: Top-level keys of the results JSON (tests/test_benchmarks_smoke.py checks them).
RESULT_KEYS = ("meta", "machine", "rk4", "rk4_diagnosis", "dop853", "cli", "paper", "version",
               "summary")

FULL = {"rk4_steps": 1_000_000, "rk4_repeat": 7, "dop_t_end": 10.0, "dop_repeat": 100,
        "scipy_repeat": 5, "dop_long_t_end": 100.0, "dop_long_repeat": 7,
        "scipy_long_repeat": 3, "cli_steps": 50_000_000, "cli_repeat": 3, "paper_repeat": 3,
        "version_repeat": 7}
QUICK = {"rk4_steps": 100_000, "rk4_repeat": 2, "dop_t_end": 1.0, "dop_repeat": 3,
         "scipy_repeat": 1, "dop_long_t_end": 3.0, "dop_long_repeat": 1,
         "scipy_long_repeat": 1, "cli_steps": 1_000_000, "cli_repeat": 1, "paper_repeat": 0,
         "version_repeat": 2}


# ----------------------------------------------------------------- helpers
_T0 = time.perf_counter()


def log(msg: str) -> None:
    print(f"[{time.perf_counter() - _T0:6.1f} s] {msg}", file=sys.stderr, flush=True)


def stats(values: list[float]) -> dict[str, Any]:
    return {"min": min(values), "median": statistics.median(values), "all": values}


def f17(x: float) -> str:
    """A float as text that C's strtod reads back exactly."""
    return format(float(x), ".17g")


def run_process(args: list[str], **kw: Any) -> tuple[subprocess.CompletedProcess[str], float,
                                                      float]:
    """Run a command; return it with its wall time and the CPU time (user + sys) of
    the child, from the kernel's accounting of terminated children."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(args, capture_output=True, text=True, **kw)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return proc, wall, cpu


def check(proc: subprocess.CompletedProcess[str], what: str) -> None:
    if proc.returncode != 0:
        raise SystemExit(f"benchmarks: {what} failed (exit {proc.returncode}):\n"
                         f"{proc.stdout}{proc.stderr}")


def machine() -> dict[str, Any]:
    cpu_model = platform.processor() or "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu_model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    gcc = subprocess.run(["gcc", "--version"], capture_output=True, text=True).stdout
    import numba
    import numpy
    import scipy

    return {
        "nproc": os.cpu_count(),
        "cpu_model": cpu_model,
        "platform": platform.platform(),
        "python": platform.python_version(),
        "gcc": gcc.splitlines()[0] if gcc else "unknown",
        "numpy": numpy.__version__,
        "numba": numba.__version__,
        "scipy": scipy.__version__,
        "loadavg_start": list(os.getloadavg()),
    }


def git_commit() -> str:
    try:
        rev = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT,
                             capture_output=True, text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--", "src", "benchmarks"],
                               cwd=ROOT, capture_output=True, text=True).stdout.strip()
        return rev + ("+dirty" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


# ---------------------------------------------------------------- C build
def c_header_status() -> str:
    """Whether pendulum_rhs.h is what gen_c.py writes from the derivation now."""
    if importlib.util.find_spec("sympy") is None:
        return "not checked (sympy not installed)"
    sys.path.insert(0, str(HERE))
    try:
        import gen_c
    finally:
        sys.path.pop(0)
    current = (HERE / "pendulum_rhs.h").read_text()
    if gen_c.generate() != current:
        raise SystemExit("benchmarks: benchmarks/pendulum_rhs.h is stale; rerun "
                         ".venv/bin/python benchmarks/gen_c.py")
    return "up to date with spatial_pendulum.symbolic.derive"


def build_c() -> dict[str, Path]:
    """``rk4_compact`` (the baseline, hand-written), ``rk4`` (the generated general
    equations) and two diagnostic builds of it: ``rk4_indirect`` (the right-hand side
    called through an opaque function pointer, as a numba kernel calls it) and
    ``rk4_no_sincos`` (sin and cos of one angle not merged into one ``sincos`` call,
    which gcc does and numba does not)."""
    if shutil.which("gcc") is None:
        raise SystemExit("benchmarks: gcc not found; the C baseline needs it")
    BUILD.mkdir(parents=True, exist_ok=True)
    exes = {}
    for name, extra in (("rk4", ()), ("rk4_indirect", ("-DSP_INDIRECT",)),
                        ("rk4_no_sincos", ("-fno-builtin-sin", "-fno-builtin-cos"))):
        exe = BUILD / name
        proc = subprocess.run(["gcc", *CFLAGS, *extra, "-o", str(exe), str(HERE / "rk4.c"),
                               "-lm"], capture_output=True, text=True)
        check(proc, f"gcc ({name})")
        exes[name] = exe
    # the hand-written baseline at -O3 and -O2: gcc 12's -O3 runs it slower here
    # (measured 125 vs 79 ns per step), so the faster of the two builds in this run is
    # the baseline (COMPACT_BUILDS; bench_rk4 picks it, bench_cli uses it)
    for name, level in COMPACT_BUILDS.items():
        exe = BUILD / name
        flags = [level if f == "-O3" else f for f in CFLAGS]
        proc = subprocess.run(["gcc", *flags, "-o", str(exe), str(HERE / "rk4_compact.c"),
                               "-lm"], capture_output=True, text=True)
        check(proc, f"gcc ({name})")
        exes[name] = exe
    return exes


#: The builds of the hand-written baseline, and their optimisation level.
COMPACT_BUILDS = {"c_compact_O3": "-O3", "c_compact_O2": "-O2"}


def c_args(exe: Path, n_steps: int, h: float, out_every: int, p: tuple[float, ...]) -> list[str]:
    return [str(exe), str(n_steps), f17(h), str(out_every), *map(f17, Y0), *map(f17, p)]


# ------------------------------------------------------------ 1. RK4 step
#: The DOP853 stage sums as loops over the tableau: what ``dop853_chunk`` had in the
#: place of each generated region before the sums were written out (indentation
#: relative to the region's).
_TABLEAU_LOOPS = {
    "stages": """\
for s in range(1, _NS):
    for j in range(n):
        acc = 0.0
        for r in range(s):
            acc += _A[s, r] * K[r, j]
        ytmp[j] = y[j] + hh * acc
    rhs(t + _C[s] * hh, ytmp, p, K[s])
for j in range(n):
    acc = 0.0
    for r in range(_NS):
        acc += _B[r] * K[r, j]
    y_new[j] = y[j] + hh * acc
""",
    "error_terms": """\
a5 = 0.0
a3 = 0.0
for r in range(_NS + 1):
    a5 += _E5[r] * K[r, j]
    a3 += _E3[r] * K[r, j]
""",
    "dense_stages": """\
for s in range(_NS + 1, _NS_EXTENDED):
    for j in range(n):
        acc = 0.0
        for r in range(s):
            acc += _A[s, r] * K[r, j]
        ytmp[j] = y[j] + hh * acc
    rhs(t + _C[s] * hh, ytmp, p, K[s])
""",
    "dense_terms": """\
for m in range(4):
    acc = 0.0
    for r in range(_NS_EXTENDED):
        acc += _D[m, r] * K[r, j]
    F[3 + m, j] = hh * acc
""",
}


def _module_variant(module: Any, edit: Callable[[str], str], name: str,
                    extra: dict[str, Any] | None = None) -> Any:
    """The kernel module's source with ``edit`` applied, executed as a module of its
    own and compiled without the disk cache: a diagnostic re-compilation."""
    src = inspect.getsource(module).replace("cache=True", "cache=False")
    new = edit(src)
    if new == src:
        raise ValueError(f"variant {name!r}: the edit changed nothing")
    ns: dict[str, Any] = {"__name__": f"variant_{module.__name__}", **(extra or {})}
    exec(compile(new, f"<{name}>", "exec"), ns)
    return ns


_SPECIALISED = "if n == SPECIALISED_SIZE:"


def _runtime_n(src: str) -> str:
    """The state size read at run time only: the specialised branch never taken."""
    return src.replace(_SPECIALISED, "if False:  # variant: no compile-time size")


def no_events(n: int) -> tuple[Any, ...]:
    """The event arguments of a kernel call without events (m = 0)."""
    import numpy as np

    return (np.empty(0), np.zeros((0, 2), dtype=np.int64), np.empty(0), np.empty((0, n)),
            np.empty(0, dtype=np.int64))


def numba_variants(model: Any) -> dict[str, Callable[..., Any]]:
    """Diagnostic re-compilations (not cached, not part of the package), each the
    package's kernel source with one thing changed back to what it was before, so that
    what each change gained is measured in the same run:

    * ``runtime_n``: the state size a run-time value (``n = y.size``) only, without
      the branch compiled for ``signatures.SPECIALISED_SIZE`` = 4 (commit f1f53a2 made
      the size a compile-time constant; the integration layer keeps it for n = 4);
    * ``rhs_python_errors``: the right-hand side compiled with numba's default
      ``error_model="python"`` (a ZeroDivisionError check per division) instead of
      ``"numpy"`` (f1f53a2);
    * ``dop853_tableau_loops``: the DOP853 stage sums as loops over the tableau
      instead of the generated literals (``integrate/dop853_codegen.py``);
    * ``scalar_inline``: the ideal, state in scalars and the right-hand side inlined.
    """
    import numba as nb
    import numpy as np

    from spatial_pendulum.integrate import _dop853_tableau as T
    from spatial_pendulum.integrate import dop853 as D
    from spatial_pendulum.integrate import dop853_codegen as G
    from spatial_pendulum.integrate import rk4 as R
    from spatial_pendulum.integrate.signatures import RHS_SIGNATURE
    from spatial_pendulum.model import _equations as eq

    out: dict[str, Callable[..., Any]] = {}
    if _SPECIALISED in inspect.getsource(R):
        out["rk4_runtime_n"] = _module_variant(R, _runtime_n, "rk4, n = y.size")["rk4_chunk"]
    out["rhs_python_errors"] = nb.njit(RHS_SIGNATURE, error_model="python")(eq.rhs)

    src = inspect.getsource(D)
    regions = {m["name"] for m in G._REGION.finditer(src)}
    if regions == set(_TABLEAU_LOOPS):
        def loops(m: Any) -> str:
            return textwrap.indent(_TABLEAU_LOOPS[m["name"]], m["indent"]).rstrip("\n")

        tableau = {"_A": np.ascontiguousarray(T.A), "_B": np.ascontiguousarray(T.B),
                   "_C": np.ascontiguousarray(T.C), "_E3": np.ascontiguousarray(T.E3),
                   "_E5": np.ascontiguousarray(T.E5), "_D": np.ascontiguousarray(T.D)}

        def looped(text: str) -> str:
            return G._REGION.sub(loops, text)

        out["dop853_tableau_loops"] = _module_variant(
            D, looped, "dop853, tableau loops", tableau)["dop853_chunk"]
        if _SPECIALISED in src:
            out["dop853_tableau_loops_runtime_n"] = _module_variant(
                D, lambda text: _runtime_n(looped(text)), "dop853, tableau loops, n = y.size",
                tableau)["dop853_chunk"]
    # the ideal: state in scalars, the right-hand side inlined (no arrays, no call)
    rsrc = textwrap.dedent(inspect.getsource(eq.rhs))
    names = ("theta", "phi", "theta_dot", "phi_dot")
    if all(f"{v} = y[{i}]" in rsrc for i, v in enumerate(names)) and "    out[0]" in rsrc:
        rsrc = rsrc.replace("def rhs(t, y, p, out):", "def rhs_s(t, y0, y1, y2, y3, p):")
        for i, v in enumerate(names):
            rsrc = rsrc.replace(f"{v} = y[{i}]", f"{v} = y{i}")
        rsrc = (rsrc[:rsrc.index("    out[0]")] + "    return (theta_dot, phi_dot, "
                "(c * f0 - b * f1) / det, (a * f1 - b * f0) / det)\n")
        ns = {"math": math}
        exec(compile(rsrc, "<rhs, scalar>", "exec"), ns)
        rhs_s = nb.njit(inline="always", error_model="numpy")(ns["rhs_s"])
        n_param = len(eq.PARAMETERS)  # a closure constant: the tuple's length at compile time

        @nb.njit(error_model="numpy")
        def rk4_scalar(y, p, h, n):  # pragma: no cover - compiled
            pt = nb.np.unsafe.ndarray.to_fixed_tuple(p, n_param)
            a0, a1, a2, a3 = y[0], y[1], y[2], y[3]
            for i in range(n):
                t = i * h
                k10, k11, k12, k13 = rhs_s(t, a0, a1, a2, a3, pt)
                k20, k21, k22, k23 = rhs_s(t + 0.5 * h, a0 + 0.5 * h * k10, a1 + 0.5 * h * k11,
                                           a2 + 0.5 * h * k12, a3 + 0.5 * h * k13, pt)
                k30, k31, k32, k33 = rhs_s(t + 0.5 * h, a0 + 0.5 * h * k20, a1 + 0.5 * h * k21,
                                           a2 + 0.5 * h * k22, a3 + 0.5 * h * k23, pt)
                k40, k41, k42, k43 = rhs_s(t + h, a0 + h * k30, a1 + h * k31, a2 + h * k32,
                                           a3 + h * k33, pt)
                a0 += h / 6.0 * (k10 + 2.0 * (k20 + k30) + k40)
                a1 += h / 6.0 * (k11 + 2.0 * (k21 + k31) + k41)
                a2 += h / 6.0 * (k12 + 2.0 * (k22 + k32) + k42)
                a3 += h / 6.0 * (k13 + 2.0 * (k23 + k33) + k43)
            y[0], y[1], y[2], y[3] = a0, a1, a2, a3

        out["scalar_inline"] = rk4_scalar
    return out


def bench_rk4(cfg: dict[str, Any], exes: dict[str, Path], model: Any,
              variants: dict[str, Callable[..., Any]]) -> tuple[dict[str, Any], dict[str, Any]]:
    import numpy as np

    from spatial_pendulum.integrate import RK4, Integrator
    from spatial_pendulum.integrate import rk4 as R
    from spatial_pendulum.integrate.signatures import RHS_SIGNATURE, addressed
    from spatial_pendulum.integrate.system import _no_events
    from spatial_pendulum.model import kernels as MK
    from spatial_pendulum.simulation.simulate import simulate

    n = cfg["rk4_steps"]
    h = 1e-5
    t_end = n * h
    p = model.p
    pv = tuple(float(v) for v in p)
    log(f"rk4: {n} steps of {h} s, {cfg['rk4_repeat']} rounds")

    def kernel_call(kernel: Callable[..., Any], rhs: Any,
                    inlined: bool = False) -> Callable[[], np.ndarray]:
        """One call of the kernel over all the steps, without Python around it (an
        inlined kernel: its rhs compiled in, no function argument)."""
        def run() -> np.ndarray:
            y = np.array(Y0)
            f = np.empty(4)
            rhs(0.0, y, p, f)
            t_out = np.array([t_end])
            y_out = np.empty((1, 4))
            info = np.zeros(5, dtype=np.int64)
            # by address: a dispatcher argument would add an overload typed on it to the
            # entry point's cache index, whose loading then rebuilds (compiles) it
            fns = (addressed(_no_events, RHS_SIGNATURE),) if inlined else (rhs, _no_events)
            kernel(*fns, y, f, p, 0.0, h, 0, n, t_out, y_out, 0, info, *no_events(4),
                   np.zeros(2), np.empty((8, 4)), np.zeros(5))
            assert info[0] == 0 and info[1] == n, info  # a kernel that ran to the end
            return y
        return run

    def via_integrator() -> np.ndarray:
        """The chunked interface: one advance over the whole run."""
        run = Integrator(model.system(), RK4(dt=h), Y0, t_end, saveat=[t_end])
        run.advance()
        return run.y

    def via_simulate() -> np.ndarray:
        tr = simulate(model, Y0, t_end, method="rk4", dt=h, output_dt=t_end / 10)
        assert tr.success and tr.nsteps == n, tr.message
        return tr.y[-1]

    def c_run(exe: Path) -> Callable[[], tuple[float, float, np.ndarray]]:
        args = c_args(exe, n, h, n // 10, pv)

        def run() -> tuple[float, float, np.ndarray]:
            proc = subprocess.run(args, capture_output=True, text=True)
            check(proc, exe.name)
            d = json.loads(proc.stdout)
            return d["loop_s"], d["loop_cpu_s"], np.array(d["y"])
        return run

    rhs = model.system().rhs  # the specialised equations of the seed's geometry
    cases: dict[str, Callable[[], Any]] = {
        "package_simulate": via_simulate,
        "package_integrator": via_integrator,
        "package_kernel_inlined": kernel_call(MK.KERNELS[model.equations].rk4, rhs,
                                              inlined=True),
        "package_kernel": kernel_call(R.rk4_chunk, rhs),
        "kernel_general_rhs": kernel_call(R.rk4_chunk, model.rhs),
        **{name: c_run(exes[name]) for name in COMPACT_BUILDS},
        "c": c_run(exes["rk4"]),
        "c_indirect_call": c_run(exes["rk4_indirect"]),
        "c_no_sincos": c_run(exes["rk4_no_sincos"]),
    }
    cases["kernel_rhs_python_errors"] = kernel_call(R.rk4_chunk, variants["rhs_python_errors"])
    if "rk4_runtime_n" in variants:
        cases["kernel_runtime_n"] = kernel_call(variants["rk4_runtime_n"], model.rhs)
        cases["kernel_runtime_n_rhs_python_errors"] = kernel_call(
            variants["rk4_runtime_n"], variants["rhs_python_errors"])
    if "scalar_inline" in variants:
        fn = variants["scalar_inline"]

        def scalar() -> np.ndarray:
            y = np.array(Y0)
            fn(y, p, h, n)
            return y
        cases["numba_scalar_inlined"] = scalar
    for run in cases.values():  # warm up (not timed)
        run()
    wall: dict[str, list[float]] = {k: [] for k in cases}
    cpu: dict[str, list[float]] = {k: [] for k in cases}
    final: dict[str, Any] = {}
    for _ in range(cfg["rk4_repeat"]):
        for name, run in cases.items():
            w0, c0 = time.perf_counter(), time.process_time()
            r = run()
            w, c = time.perf_counter() - w0, time.process_time() - c0
            if isinstance(r, tuple):  # the C program timed its own loop
                w, c, r = r
            wall[name].append(w / n * 1e9)
            cpu[name].append(c / n * 1e9)
            final[name] = r
    # the baseline: the faster build of the hand-written compact C in this run
    best = min(COMPACT_BUILDS, key=lambda name: min(cpu[name]))
    ref = final[best]
    res = {name: {"ns_per_step_cpu": stats(cpu[name]), "ns_per_step_wall": stats(wall[name]),
                  "final_state_max_abs_diff_vs_c": float(np.max(np.abs(final[name] - ref)))}
           for name in cases}
    pkg, c = res["package_simulate"], res[best]
    ratio = pkg["ns_per_step_cpu"]["min"] / c["ns_per_step_cpu"]["min"]
    main = {
        "case": f"seed case, h = {h} s, {n} steps, 11 output samples",
        "equations": model.equations,
        "baseline": "benchmarks/rk4_compact.c (hand-written compact equations)",
        "baseline_build": best,
        "steps": n,
        "h": h,
        "statistic": "min over rounds of CPU ns per step",
        "package_ns_per_step": pkg["ns_per_step_cpu"]["min"],
        "c_ns_per_step": c["ns_per_step_cpu"]["min"],
        "ratio": ratio,
        "ratio_wall_min": pkg["ns_per_step_wall"]["min"] / c["ns_per_step_wall"]["min"],
        "target_ratio_max": TARGETS["rk4_ratio_max"],
        "meets_target": ratio <= TARGETS["rk4_ratio_max"],
        "final_state_max_abs_diff_vs_c": pkg["final_state_max_abs_diff_vs_c"],
        "c_flags": " ".join(COMPACT_BUILDS[best] if f == "-O3" else f for f in CFLAGS),
    }
    diag = {
        "note": f"diagnostic variants, not part of the package; ratios are to {best!r}, the "
                "faster build of the hand-written compact C (CPU-time minima)",
        "variants": res,
        "baseline": best,
        "ratios_to_c": {k: v["ns_per_step_cpu"]["min"] / c["ns_per_step_cpu"]["min"]
                        for k, v in res.items()},
        "missing_variants": sorted({"kernel_runtime_n", "kernel_runtime_n_rhs_python_errors",
                                    "numba_scalar_inlined"} - set(cases)),
    }
    return main, diag


# --------------------------------------------------------- 2. DOP853/scipy
def bench_dop853(cfg: dict[str, Any], model: Any,
                 variants: dict[str, Callable[..., Any]]) -> dict[str, Any]:
    """The target's case (10 s; 1 s with --quick) with the diagnostics, then the same
    comparison over a longer span (``dop_long_t_end``), from which the cost per step
    that does not include the fixed cost of a call follows."""
    import numpy as np

    from spatial_pendulum.integrate.evaluate import evaluate_scalar
    from spatial_pendulum.integrate.signatures import SCALAR_SIGNATURE, addressed

    spans = {
        "short": _dop853_span(cfg["dop_t_end"], cfg["dop_repeat"], cfg["scipy_repeat"], model,
                              variants, diagnose=True),
        "long": _dop853_span(cfg["dop_long_t_end"], cfg["dop_long_repeat"],
                             cfg["scipy_long_repeat"], model, variants, diagnose=False),
    }
    # both spans in the same rounds, so that a change of the machine's speed during the
    # run (it is shared) affects both alike and cancels in the cost per step
    cases = {(span, k): run for span, (c, _, _) in spans.items() for k, run in c.items()}
    reps = {(span, k): n for span, (_, r, _) in spans.items() for k, n in r.items()}
    for run in cases.values():  # warm up (not timed)
        run()
    times: dict[tuple[str, str], list[float]] = {k: [] for k in cases}
    wall: dict[tuple[str, str], list[float]] = {k: [] for k in cases}
    last: dict[tuple[str, str], Any] = {}
    for r in range(max(reps.values())):
        for key, run in cases.items():
            if r < reps[key]:
                w0, c0 = time.perf_counter(), time.process_time()
                last[key] = run()
                times[key].append(time.process_time() - c0)
                wall[key].append(time.perf_counter() - w0)

    def of(span: str, d: dict[tuple[str, str], Any]) -> dict[str, Any]:
        return {k: v for (s, k), v in d.items() if s == span}

    out, long = (spans[s][2](of(s, times), of(s, wall), of(s, last)) for s in ("short", "long"))
    n_short = out["package"]["nsteps"]
    pkg_fixed = out["diagnosis"]["simulate_fixed_seconds"]
    n_long = long["package"]["nsteps"]
    # the cost of one more step: the difference of the two spans over the difference
    # of their step counts (both take the same step sequence), free of fixed costs
    marginal = {name: (long[name]["seconds"]["min"] - out[name]["seconds"]["min"])
                / (n_long - n_short) for name in _DOP_COMPARED}
    per_step = {
        "note": "cost of one more accepted step: (time over the long span - time over the "
                "short span) / (steps of the long span - steps of the short span), CPU-time "
                "minima; both take the same steps, so fixed costs cancel",
        "us": {k: v * 1e6 for k, v in marginal.items()},
        "speedup": {k: marginal[k] / marginal["package"] for k in _DOP_COMPARED[1:]},
        "package_fixed_seconds_one_step_run": pkg_fixed,
    }
    per_step["speedup_min_python_rhs"] = min(per_step["speedup"][k] for k in _DOP_PYTHON_RHS)
    out["long_span"] = long
    out["per_step"] = per_step
    # one kernel call with a first-class function argument, on no data: numba types the
    # argument and looks up its address on every call; an Addressed argument does not
    no_rows, no_out = np.empty((0, 4)), np.empty(0)
    from spatial_pendulum.model.compiled import energy

    fast = addressed(energy, SCALAR_SIGNATURE)
    calls: dict[str, list[float]] = {"dispatcher": [], "addressed": []}
    for _ in range(50):
        for name, fn in (("dispatcher", energy), ("addressed", fast)):
            t0 = time.process_time()
            evaluate_scalar(fn, no_rows, model.p, no_out)
            calls[name].append(time.process_time() - t0)
    out["diagnosis"]["function_argument_seconds"] = {k: min(v) for k, v in calls.items()}
    return out


_DOP_COMPARED = ("package", "scipy_python_rhs", "scipy_model_acceleration", "scipy_compiled_rhs")
_DOP_PYTHON_RHS = ("scipy_python_rhs", "scipy_model_acceleration")


def _dop853_span(t_end: float, repeat: int, scipy_repeat: int, model: Any,
                 variants: dict[str, Callable[..., Any]], *, diagnose: bool
                 ) -> tuple[dict[str, Callable[[], Any]], dict[str, int],
                            Callable[..., dict[str, Any]]]:
    """The cases of one span, their numbers of rounds, and the function that turns
    their timings into the span's results (the caller runs the rounds)."""
    import numpy as np
    from scipy.integrate import solve_ivp

    from spatial_pendulum.integrate import dop853 as D
    from spatial_pendulum.integrate.signatures import RHS_SIGNATURE, addressed
    from spatial_pendulum.integrate.system import _no_events
    from spatial_pendulum.model import _equations as eq
    from spatial_pendulum.simulation.simulate import RTOL_MIN, simulate

    tol = 1e-12
    # the target's span: 101 samples (10 per second over 10 s); the long span: the same
    # density (the per-step cost compares the two)
    n_samples = 101 if diagnose else round(10 * t_end) + 1
    grid = np.linspace(0.0, t_end, n_samples)
    log(f"dop853: rtol = atol = {tol} over {t_end} s")
    # Reference: the smallest tolerance simulate accepts; its own error is bounded by
    # its distance to the run at 10x that tolerance (far below the errors at 1e-12).
    ref_tol = math.ceil(RTOL_MIN * 1e16) / 1e16
    ref = simulate(model, Y0, t_end, method="dop853", rtol=ref_tol, atol=ref_tol, t_eval=grid)
    ref10 = simulate(model, Y0, t_end, method="dop853", rtol=10 * ref_tol, atol=10 * ref_tol,
                     t_eval=grid)
    p = model.p
    pv = tuple(float(v) for v in p)
    rhs = model.system().rhs  # the specialised equations of the seed's geometry
    # the same equations as plain Python: scipy gets the fewer operations too
    py_rhs = eq.rhs if model.equations == "general" else getattr(eq, f"rhs_{model.equations}")

    def f_python(t: float, y: np.ndarray) -> np.ndarray:
        """The generated equations (_equations.rhs_<geometry>) run as plain Python."""
        out = np.empty(4)
        py_rhs(t, y.tolist(), pv, out)
        return out

    def f_acceleration(t: float, y: np.ndarray) -> np.ndarray:
        return model.acceleration(y, t)

    def f_compiled(t: float, y: np.ndarray) -> np.ndarray:
        """The thinnest Python callable: scipy's own per-step cost dominates."""
        out = np.empty(4)
        rhs(t, y, p, out)
        return out

    def package() -> Any:
        return simulate(model, Y0, t_end, method="dop853", rtol=tol, atol=tol, t_eval=grid)

    def package_one_step() -> Any:  # simulate's cost that does not scale with the steps
        return simulate(model, Y0, 1e-9, method="dop853", rtol=tol, atol=tol, t_eval=[1e-9])

    def scipy_run(f: Callable[..., Any]) -> Callable[[], Any]:
        def run() -> Any:
            return solve_ivp(f, (0.0, t_end), Y0, method="DOP853", rtol=tol, atol=tol,
                             t_eval=grid)
        return run

    def raw_kernel(kernel: Callable[..., Any], f_rhs: Any,
                   inlined: bool = False) -> Callable[[], Any]:
        """One dop853_chunk call choosing its initial step (h = 0), as simulate's
        single chunk does, without the Python around it (an inlined kernel takes no
        rhs argument)."""
        no_ev = addressed(_no_events, RHS_SIGNATURE)
        fns = (no_ev,) if inlined else (addressed(f_rhs, RHS_SIGNATURE), no_ev)

        def run() -> Any:
            y = np.array(Y0)
            f = np.empty(4)
            f_rhs(0.0, y, p, f)
            y_out = np.empty((grid.size, 4))
            y_out[0] = y
            info = np.zeros(5, dtype=np.int64)
            kernel(*fns, y, f, p, 0.0, 0.0, t_end, tol, tol, 10**9, grid, y_out, 1, info,
                   np.zeros(2), *no_events(4), np.empty((8, 4)), np.zeros(5))
            assert info[0] == 0, info  # a kernel that ran to the end
            return y_out
        return run

    cases: dict[str, Callable[[], Any]] = {
        "package": package,
        "scipy_python_rhs": scipy_run(f_python),
        "scipy_model_acceleration": scipy_run(f_acceleration),
        "scipy_compiled_rhs": scipy_run(f_compiled),
    }
    if diagnose:
        cases["package_one_step"] = package_one_step
        from spatial_pendulum.model import kernels as MK

        cases["kernel"] = raw_kernel(D.dop853_chunk, rhs)
        cases["kernel_inlined"] = raw_kernel(MK.KERNELS[model.equations].dop853, rhs,
                                             inlined=True)
        cases["kernel_general_rhs"] = raw_kernel(D.dop853_chunk, model.rhs)
        if "dop853_tableau_loops" in variants:
            cases["kernel_tableau_loops"] = raw_kernel(variants["dop853_tableau_loops"], rhs)
        if "dop853_tableau_loops_runtime_n" in variants:
            cases["kernel_tableau_loops_runtime_n_rhs_python_errors"] = raw_kernel(
                variants["dop853_tableau_loops_runtime_n"], variants["rhs_python_errors"])
    reps = {k: scipy_repeat if k.startswith("scipy") else repeat for k in cases}

    def finish(times: dict[str, list[float]], wall: dict[str, list[float]],
               last: dict[str, Any]) -> dict[str, Any]:
        out: dict[str, Any] = {
            "case": f"seed case, rtol = atol = {tol}, t_end = {t_end} s, "
                    f"{n_samples} output samples",
            "t_end": t_end,
            "statistic": "min over rounds of the CPU time of the whole call "
                         "(wall in wall_seconds)",
            "reference": {"rtol": ref_tol, "steps": ref.nsteps,
                          "self_error_bound": float(np.max(np.abs(ref.y - ref10.y)))},
        }
        nsteps = last["package"].nsteps
        for name in _DOP_COMPARED:
            res = last[name]
            y = res.y if name == "package" else res.y.T
            out[name] = {"seconds": stats(times[name]), "wall_seconds": stats(wall[name]),
                         "nfev": int(res.nfev),
                         "us_per_step": min(times[name]) / nsteps * 1e6,
                         "max_abs_error_vs_reference": float(np.max(np.abs(y - ref.y)))}
        out["package"]["nsteps"] = nsteps
        out["package"]["nrejected"] = last["package"].nrejected
        pkg = out["package"]["seconds"]["min"]
        for name in _DOP_COMPARED[1:]:
            out[name]["speedup_of_package"] = out[name]["seconds"]["min"] / pkg
        speedup = min(out[n]["speedup_of_package"] for n in _DOP_PYTHON_RHS)
        if diagnose:
            out["diagnosis"] = {
                "simulate_fixed_seconds": min(times["package_one_step"]),
                "note": "simulate_fixed_seconds: simulate over 1e-9 s (one step, one sample); "
                        "kernel_*: one dop853_chunk call with h = 0 (initial step inside) and "
                        "the rhs passed by address, us per accepted step; function_argument_"
                        "seconds: one evaluate_scalar(energy, <0 rows>) call from Python with "
                        "the function as numba dispatcher or as signatures.Addressed",
                **{f"{k}_us_per_step": min(times[k]) / nsteps * 1e6 for k in cases
                   if k.startswith("kernel")},
                **{f"{k}_max_abs_diff_vs_kernel":
                   float(np.max(np.abs(last[k] - last["kernel"])))
                   for k in cases if k.startswith("kernel_")},
            }
        out.update({
            "speedup": speedup,
            "speedup_note": "against the faster of the two Python right-hand sides "
                            "(plain-Python equations, Model.acceleration)",
            "speedup_vs_compiled_rhs": out["scipy_compiled_rhs"]["speedup_of_package"],
            "target_speedup_min": TARGETS["dop853_speedup_min"],
            "meets_target": speedup >= TARGETS["dop853_speedup_min"],
        })
        return out

    return cases, reps, finish


# ------------------------------------------------------------------ 3. CLI
CONFIG = """\
# benchmarks/run.py: the seed case, {n} RK4 steps
[body1]
mass = 1.0
length = 1.0

[body2]
mass = 1.0
length = 1.0

[model]
inertia = "full"

[initial]
phi = {phi0}

[solver]
method = "rk4"
dt = {dt}
t_end = {t_end}
output_dt = {output_dt}
"""


def bench_cli(cfg: dict[str, Any], exes: dict[str, Path], model: Any, tmp: Path,
              baseline: str) -> dict[str, Any]:
    import numpy as np

    n = cfg["cli_steps"]
    t_end = 10.0
    dt = t_end / n
    output_dt = 0.1
    log(f"cli: {n} RK4 steps through spatial-pendulum simulate, {cfg['cli_repeat']} rounds")
    conf = tmp / "cli.toml"
    conf.write_text(CONFIG.format(n=n, phi0=f17(PHI0), dt=f17(dt), t_end=f17(t_end),
                                  output_dt=f17(output_dt)))
    # the same command on 10 steps: the start-up and output cost alone
    tiny = tmp / "startup.toml"
    tiny.write_text(CONFIG.format(n=10, phi0=f17(PHI0), dt=f17(1e-3), t_end=f17(1e-2),
                                  output_dt=f17(1e-2)))
    pv = tuple(float(v) for v in model.p)
    c_cmd = c_args(exes[baseline], n, dt, round(output_dt / dt), pv)
    wall: dict[str, list[float]] = {"cli": [], "c": [], "startup": []}
    cpu: dict[str, list[float]] = {"cli": [], "c": [], "startup": []}
    final: dict[str, Any] = {}
    for r in range(cfg["cli_repeat"]):
        proc, w, c = run_process([str(CLI), "simulate", str(tiny), "--out",
                                  str(tmp / f"startup_{r}.csv"), "--quiet"])
        check(proc, "spatial-pendulum simulate (10 steps)")
        wall["startup"].append(w)
        cpu["startup"].append(c)
        out = tmp / f"cli_{r}.csv"
        proc, w, c = run_process([str(CLI), "simulate", str(conf), "--out", str(out),
                                  "--quiet"])
        check(proc, "spatial-pendulum simulate")
        wall["cli"].append(w)
        cpu["cli"].append(c)
        last = out.read_text().strip().splitlines()[-1].split(",")
        final["cli"] = np.array([float(v) for v in last[1:5]])
        proc, w, c = run_process(c_cmd)
        check(proc, "rk4_compact (C)")
        wall["c"].append(w)
        cpu["c"].append(c)
        final["c"] = np.array(json.loads(proc.stdout)["y"])
    ratio = min(wall["cli"]) / min(wall["c"])
    return {
        "case": f"seed case, {n} steps of {dt:g} s over {t_end} s, output every {output_dt} s",
        "baseline": "benchmarks/rk4_compact.c (hand-written compact equations)",
        "baseline_build": baseline,
        "command": f"spatial-pendulum simulate CONFIG --out FILE --quiet ({conf.name} below)",
        "config": conf.read_text(),
        "statistic": "min over rounds of process wall time (start-up included)",
        "steps": n,
        "cli_seconds": stats(wall["cli"]),
        "c_seconds": stats(wall["c"]),
        "cli_cpu_seconds": stats(cpu["cli"]),
        "c_cpu_seconds": stats(cpu["c"]),
        "startup_seconds": stats(wall["startup"]),
        "startup_cpu_seconds": stats(cpu["startup"]),
        "cli_ns_per_step_without_startup_cpu": (min(cpu["cli"]) - min(cpu["startup"])) / n * 1e9,
        "c_ns_per_step_cpu": min(cpu["c"]) / n * 1e9,
        "ratio": ratio,
        "ratio_cpu_min": min(cpu["cli"]) / min(cpu["c"]),
        "target_ratio_max": TARGETS["cli_ratio_max"],
        "meets_target": ratio <= TARGETS["cli_ratio_max"],
        "final_state_max_abs_diff_vs_c": float(np.max(np.abs(final["cli"] - final["c"]))),
    }


# ------------------------------------------------------- 4. paper, version
def bench_paper(cfg: dict[str, Any], tmp: Path) -> dict[str, Any]:
    target = TARGETS["paper_s_max"]
    base = {"command": "spatial-pendulum paper --out DIR", "target_s_max": target}
    if importlib.util.find_spec("spatial_pendulum.cli.paper") is None:
        log("paper: command not available (spatial_pendulum.cli.paper does not exist)")
        return {**base, "status": "command not available", "meets_target": None}
    if cfg["paper_repeat"] == 0:
        return {**base, "status": "skipped (--quick)", "meets_target": None}
    log(f"paper: 1 untimed run (fills the numba cache) + {cfg['paper_repeat']} timed")
    times = []
    for r in range(cfg["paper_repeat"] + 1):
        proc, w, _ = run_process([str(CLI), "paper", "--out", str(tmp / f"paper_{r}")])
        if proc.returncode != 0:  # reported, not fatal: the other figures still stand
            err = (proc.stderr or proc.stdout).strip().splitlines()
            log(f"paper: failed (exit {proc.returncode})")
            return {**base, "status": f"failed (exit {proc.returncode}): "
                    f"{err[-1] if err else ''}", "meets_target": False}
        if r > 0:
            times.append(w)
    s = stats(times)
    return {**base, "status": "measured", "statistic": "min over runs of process wall time",
            "seconds": s, "meets_target": s["min"] < target}


def bench_version(cfg: dict[str, Any]) -> dict[str, Any]:
    times = []
    for _ in range(cfg["version_repeat"]):
        proc, w, _ = run_process([str(CLI), "--version"])
        check(proc, "spatial-pendulum --version")
        times.append(w)
    s = stats(times)
    return {"command": "spatial-pendulum --version", "output": proc.stdout.strip(),
            "statistic": "min over runs of process wall time", "seconds": s,
            "target_s_max": TARGETS["version_s_max"],
            "meets_target": s["min"] < TARGETS["version_s_max"]}


# ------------------------------------------------------------------ report
def table(res: dict[str, Any]) -> str:
    rk4, dop, cli = res["rk4"], res["dop853"], res["cli"]
    paper, ver = res["paper"], res["version"]
    long, per = dop["long_span"], dop["per_step"]

    def ok(flag: Any) -> str:
        return {True: "yes", False: "**no**", None: "n/a"}[flag]

    rows = [
        ("RK4, ns per step (CPU, min)",
         f"{rk4['package_ns_per_step']:.1f} ns",
         f"compact C {rk4['c_flags'].split()[0]}: {rk4['c_ns_per_step']:.1f} ns",
         f"{rk4['ratio']:.2f}x", f"<= {TARGETS['rk4_ratio_max']:g}x", ok(rk4["meets_target"])),
        (f"DOP853 rtol = atol = 1e-12, {dop['t_end']:g} s (CPU, min)",
         f"{dop['package']['seconds']['min'] * 1e3:.2f} ms",
         f"scipy DOP853, plain-Python rhs: {dop['scipy_python_rhs']['seconds']['min'] * 1e3:.1f}"
         f" ms; `Model.acceleration`: "
         f"{dop['scipy_model_acceleration']['seconds']['min'] * 1e3:.1f} ms",
         f"{dop['speedup']:.0f}x faster", f">= {TARGETS['dop853_speedup_min']:g}x",
         ok(dop["meets_target"])),
        ("... scipy with the compiled rhs (its own overhead only)", "",
         f"{dop['scipy_compiled_rhs']['seconds']['min'] * 1e3:.1f} ms",
         f"{dop['speedup_vs_compiled_rhs']:.0f}x faster", "", ""),
        (f"... the same over {long['t_end']:g} s (a longer span; not the target's case)",
         f"{long['package']['seconds']['min'] * 1e3:.2f} ms",
         f"plain-Python rhs: {long['scipy_python_rhs']['seconds']['min'] * 1e3:.0f} ms; "
         f"`Model.acceleration`: {long['scipy_model_acceleration']['seconds']['min'] * 1e3:.0f}"
         f" ms; compiled rhs: {long['scipy_compiled_rhs']['seconds']['min'] * 1e3:.0f} ms",
         f"{long['speedup']:.0f}x faster ({long['speedup_vs_compiled_rhs']:.0f}x)", "", ""),
        (f"... per accepted step (the cost of one more step, {dop['t_end']:g} s vs "
         f"{long['t_end']:g} s; not the target's definition)",
         f"{per['us']['package']:.3f} us",
         f"plain-Python rhs: {per['us']['scipy_python_rhs']:.1f} us; `Model.acceleration`: "
         f"{per['us']['scipy_model_acceleration']:.1f} us; compiled rhs: "
         f"{per['us']['scipy_compiled_rhs']:.1f} us",
         f"{per['speedup_min_python_rhs']:.0f}x faster "
         f"({per['speedup']['scipy_compiled_rhs']:.0f}x)", "", ""),
        (f"CLI, {cli['steps']:.0e} RK4 steps (wall, min)",
         f"{cli['cli_seconds']['min']:.2f} s",
         f"compact C ({cli['baseline_build']}): {cli['c_seconds']['min']:.2f} s",
         f"{cli['ratio']:.2f}x", f"<= {TARGETS['cli_ratio_max']:g}x", ok(cli["meets_target"])),
        ("`paper --out DIR` (wall, min)",
         f"{paper['seconds']['min']:.2f} s" if paper["status"] == "measured"
         else paper["status"], "", "", "< 3 s", ok(paper["meets_target"])),
        ("`--version` (wall, min)", f"{ver['seconds']['min'] * 1e3:.0f} ms", "", "",
         "< 0.5 s", ok(ver["meets_target"])),
    ]
    head = ("| case | package | baseline | ratio | target | met |\n"
            "|---|---|---|---|---|---|")
    return head + "\n" + "\n".join("| " + " | ".join(r) + " |" for r in rows)


def diagnosis_table(diag: dict[str, Any]) -> str:
    labels = {
        "package_simulate": "package: `simulate(method=\"rk4\")`",
        "package_integrator": "package: `Integrator(...).advance()`, one call",
        "package_kernel_inlined": "package: the kernel with the rhs inlined "
                                  "(`model.kernels`), called directly",
        "package_kernel": "package: `rk4_chunk`, specialised rhs by address",
        "kernel_general_rhs": "`rk4_chunk`, the general rhs by address (before issue 15)",
        "kernel_rhs_python_errors": "`rk4_chunk`, rhs with `error_model=\"python\"` "
                                    "(the default; before f1f53a2)",
        "kernel_runtime_n": "`rk4_chunk` with the state size read at run time only "
                            "(before f1f53a2)",
        "kernel_runtime_n_rhs_python_errors": "... and rhs with `error_model=\"python\"`: "
                                              "the kernel before f1f53a2",
        "numba_scalar_inlined": "numba, scalar state, rhs inlined, `error_model=\"numpy\"`",
        "c_compact_O3": "C -O3, hand-written compact equations",
        "c_compact_O2": "C -O2, hand-written compact equations",
        "c": "C -O3, the generated general equations (`pendulum_rhs.h`)",
        "c_indirect_call": "C -O3, rhs through an opaque function pointer",
        "c_no_sincos": "C -O3, `-fno-builtin-sin -fno-builtin-cos` (no `sincos` merging)",
    }
    rows = ["| variant | ns/step (CPU, min) | ns/step (CPU, median) | / compact C |",
            "|---|---|---|---|"]
    for name, v in diag["variants"].items():
        s = v["ns_per_step_cpu"]
        rows.append(f"| {labels.get(name, name)} | {s['min']:.1f} | {s['median']:.1f} | "
                    f"{diag['ratios_to_c'][name]:.2f} |")
    return "\n".join(rows)


def dop853_diagnosis_table(dop: dict[str, Any]) -> str:
    d = dop["diagnosis"]
    steps = dop["package"]["nsteps"]
    labels = {
        "kernel_inlined": "the kernel with the rhs inlined (`model.kernels`), one call",
        "kernel": "`dop853_chunk` (stage sums written out), specialised rhs by address",
        "kernel_general_rhs": "... the general rhs by address (before issue 15)",
        "kernel_tableau_loops": "... stage sums as loops over the tableau (before 1195616)",
        "kernel_tableau_loops_runtime_n_rhs_python_errors":
            "... and `n = y.size`, rhs with `error_model=\"python\"` (before f1f53a2)",
    }
    rows = [f"| {dop['t_end']:g} s, {steps} steps | us per step (CPU, min) | "
            f"ms per run |", "|---|---|---|"]
    pkg = dop["package"]["seconds"]["min"]
    rows.append(f"| `simulate(method=\"dop853\")` | {pkg / steps * 1e6:.3f} | "
                f"{pkg * 1e3:.3f} |")
    for k, label in labels.items():
        if f"{k}_us_per_step" in d:
            us = d[f"{k}_us_per_step"]
            rows.append(f"| {label} | {us:.3f} | {us * steps / 1e3:.3f} |")
    fa = d["function_argument_seconds"]
    rows.append(f"| `simulate` over one step, one sample (the fixed cost) | | "
                f"{d['simulate_fixed_seconds'] * 1e3:.3f} |")
    rows.append(f"| one kernel call from Python, per function argument: dispatcher / "
                f"`signatures.Addressed` | | {fa['dispatcher'] * 1e3:.4f} / "
                f"{fa['addressed'] * 1e3:.4f} |")
    return "\n".join(rows)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="smoke run: small sizes, 1-3 rounds")
    parser.add_argument("--json", type=Path, default=DEFAULT_JSON,
                        help=f"results file (default: {DEFAULT_JSON.relative_to(ROOT)})")
    args = parser.parse_args(argv)
    cfg = QUICK if args.quick else FULL
    t_start = time.perf_counter()
    if not CLI.exists():
        raise SystemExit(f"benchmarks: {CLI} not found; install the package into this venv")
    log("checking benchmarks/pendulum_rhs.h against the derivation; building the C baseline")
    header = c_header_status()
    exes = build_c()

    from spatial_pendulum.model.compiled import Model

    model = Model(CASE.params)
    res: dict[str, Any] = {
        "meta": {
            "date": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
            "command": " ".join([".venv/bin/python", "benchmarks/run.py",
                                 *(["--quick"] if args.quick else [])]),
            "quick": args.quick,
            "git_commit": git_commit(),
            "c_header": header,
            "settings": cfg,
            "case": "uniform rods 1 kg, 1 m, inertia 'full', y0 = (0, pi/3, 0, 0)",
        },
        "machine": machine(),
    }
    with tempfile.TemporaryDirectory(prefix="sp-bench-") as tmp_name:
        tmp = Path(tmp_name)
        log("compiling the diagnostic variants")
        variants = numba_variants(model)
        res["rk4"], res["rk4_diagnosis"] = bench_rk4(cfg, exes, model, variants)
        res["dop853"] = bench_dop853(cfg, model, variants)
        res["cli"] = bench_cli(cfg, exes, model, tmp, res["rk4"]["baseline_build"])
        res["paper"] = bench_paper(cfg, tmp)
        log("version")
        res["version"] = bench_version(cfg)
    res["machine"]["loadavg_end"] = list(os.getloadavg())
    flags = {k: res[k]["meets_target"] for k in ("rk4", "dop853", "cli", "paper", "version")}
    res["summary"] = {"meets_target": flags, "total_seconds": time.perf_counter() - t_start,
                      "table": table(res), "diagnosis_table": diagnosis_table(res["rk4_diagnosis"]),
                      "dop853_diagnosis_table": dop853_diagnosis_table(res["dop853"])}
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(res, indent=2) + "\n")
    m = res["machine"]
    print(f"{res['meta']['date']}  {m['cpu_model']}, nproc {m['nproc']}, load "
          f"{m['loadavg_start'][0]:.2f} -> {m['loadavg_end'][0]:.2f}, commit "
          f"{res['meta']['git_commit']}")
    print(res["summary"]["table"])
    print()
    print(res["summary"]["diagnosis_table"])
    print()
    print(res["summary"]["dop853_diagnosis_table"])
    print(f"\nwrote {args.json} ({res['summary']['total_seconds']:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
