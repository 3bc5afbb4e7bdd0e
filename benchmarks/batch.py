"""Benchmarks of batch ensembles (issue 13): ``simulate_batch`` against a vectorised C
baseline and against what users would try, all in one run.

Usage (from the repository root)::

    .venv/bin/python benchmarks/batch.py                # full run, about 3 minutes
    .venv/bin/python benchmarks/batch.py --quick        # smoke run, a few seconds
    .venv/bin/python benchmarks/batch.py --json PATH    # default: benchmarks/build/batch.json

The ensemble: the seed's pendulum (two uniform rods of 1 kg and 1 m, ``full``
inertia, vertical fixed axis, joint axes at 90 degrees; ``io/cases.py``) from
10^4 initial states (theta = 0, phi0 in [0.2, 3.0], both rates in [-1, 1] rad/s,
seeded), 10^4 RK4 steps of h = 2^-13 s (exact in binary, so that ``t_end / h`` is
the step count to the bit); a variant with a parameter set per trajectory (masses and
lengths in [0.5, 1.5]). Measured, rounds interleaved:

1. ``c``: ``batch_rk4.c``, structure of arrays, the trajectories of a block innermost
   so that gcc vectorises the algebra (``-O3 -march=native``), OpenMP over the cores,
   IEEE arithmetic with libm's scalar sin/cos (the package's arithmetic: its final
   states equal ``simulate``'s); for information, a ``-ffast-math`` build (libmvec's
   vector sin/cos, reassociation) and an IEEE build calling libmvec's sin/cos. The
   right-hand side is the one the package integrates for this case, translated from
   its generated Python (``Model.functions``) into C by :func:`lane_header`. Threads:
   ``OMP_NUM_THREADS`` = 1 and 2.
2. ``simulate_batch`` (``method="rk4"``, 2 samples per trajectory), with
   ``numba.set_num_threads`` 1 and 2, shared and per-trajectory parameters.
3. What users would try: numpy vectorised across the ensemble (RK4 on (4, N) arrays,
   the same generated right-hand side run on numpy ufuncs), JAX ``vmap`` + ``jit`` on
   the CPU if it imports (an optional dependency of this script only: ``.venv/bin/pip
   install jax``, or a copy under ``benchmarks/build/jax-site``), and a plain numba
   ``prange`` over trajectories each calling a serial RK4 (the package's compiled
   right-hand side). numpy and JAX run fewer steps (their cost per step is constant).
   A diagnostic: the C program's structure written in numba (``numba_soa_blocks``:
   blocks of trajectories, a loop of libm sin/cos and a loop of the inlined generated
   right-hand side per stage), what a compiled batch kernel can reach.
4. ``dop853``: ``simulate_batch(method="dop853")`` against serial ``simulate`` calls,
   cost per trajectory.
5. ``memory``: peak RSS of a subprocess running a batch of 10^4 trajectories with
   10^3 samples, against n_traj * n_samples * 6 * 8 bytes.

Statistic: the machine is shared, so every figure is the best (minimum wall time) of
interleaved rounds; medians are in the JSON. Rates are trajectory-steps per second of
wall time (the batch runs on all cores).
"""

from __future__ import annotations

import argparse
import ast
import datetime as _dt
import inspect
import json
import math
import os
import platform
import re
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

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
BUILD = HERE / "build"
DEFAULT_JSON = BUILD / "batch.json"
JAX_SITE = BUILD / "jax-site"
#: IEEE: no FMA contraction (the package's numba code has none), no -ffast-math.
CFLAGS = ("-O3", "-march=native", "-std=c99", "-ffp-contract=off", "-fopenmp",
          "-D_POSIX_C_SOURCE=199309L", "-D_ISOC11_SOURCE", "-Wall", "-Wextra")
C_VARIANTS = {
    "c": (),
    "c_fast_math": ("-ffast-math", "-DSP_SPLIT_TRIG"),
    "c_libmvec": ("-DSP_LIBMVEC", "-fno-math-errno", "-DSP_SPLIT_TRIG"),
}
BLOCK = 128  # trajectories per block of the C program (working set in L1/L2)
H = 2.0 ** -13

#: Targets of issue 13.
TARGETS = {"c_ratio_min": 0.5, "scaling_min": 1.8, "dop853_efficiency_min": 0.7}
RESULT_KEYS = ("meta", "machine", "rk4", "users", "dop853", "memory", "summary")

FULL = {"n_traj": 10_000, "steps": 10_000, "rounds": 3, "rounds_1core": 2,
        "numpy_steps": 200, "jax_steps": 1000, "user_rounds": 2,
        "dop_n": 1000, "dop_t_end": 10.0, "dop_rounds": 3,
        "mem_n": 10_000, "mem_samples": 1000, "check_n": 8}
QUICK = {"n_traj": 512, "steps": 200, "rounds": 1, "rounds_1core": 1,
         "numpy_steps": 20, "jax_steps": 20, "user_rounds": 1,
         "dop_n": 40, "dop_t_end": 1.0, "dop_rounds": 1,
         "mem_n": 500, "mem_samples": 100, "check_n": 3}

_T0 = time.perf_counter()


def log(msg: str) -> None:
    print(f"[{time.perf_counter() - _T0:6.1f} s] {msg}", file=sys.stderr, flush=True)


def stats(values: list[float]) -> dict[str, Any]:
    return {"min": min(values), "median": statistics.median(values), "all": values}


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

    return {"nproc": os.cpu_count(), "cpu_model": cpu_model, "platform": platform.platform(),
            "python": platform.python_version(), "gcc": gcc.splitlines()[0] if gcc else "?",
            "numpy": np.__version__, "numba": numba.__version__,
            "numba_threading_layer": None, "loadavg_start": list(os.getloadavg())}


def git_commit() -> str:
    try:
        rev = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT,
                             capture_output=True, text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--", "src", "benchmarks"],
                               cwd=ROOT, capture_output=True, text=True).stdout.strip()
        return rev + ("+dirty" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


# ----------------------------------------------------------- the ensemble
def seed_model() -> Any:
    from spatial_pendulum.io.cases import paper_config
    from spatial_pendulum.model.compiled import Model

    return Model(paper_config("full").params)


def initial_states(n: int) -> np.ndarray:
    """(n, 4): theta = 0, phi0 in [0.2, 3.0], rates in [-1, 1] rad/s (seeded)."""
    rng = np.random.default_rng(20261216)
    y0 = np.zeros((n, 4))
    y0[:, 1] = rng.uniform(0.2, 3.0, n)
    y0[:, 2] = rng.uniform(-1.0, 1.0, n)
    y0[:, 3] = rng.uniform(-1.0, 1.0, n)
    return y0


def per_trajectory_params(n: int) -> tuple[Any, Callable[[int], Any]]:
    """n parameter sets of uniform rods, masses and lengths in [0.5, 1.5] (seeded),
    as the package's ``ParamsBatch``, and a function that builds set i as a
    ``PendulumParams`` (for the serial checks)."""
    from spatial_pendulum.model import params as P

    rng = np.random.default_rng(7)
    m1, l1, m2, l2 = (rng.uniform(0.5, 1.5, n) for _ in range(4))

    def one(i: int) -> Any:
        return P.PendulumParams.uniform_rods(mass1=float(m1[i]), length1=float(l1[i]),
                                             mass2=float(m2[i]), length2=float(l2[i]))

    if hasattr(P, "ParamsBatch"):
        return P.ParamsBatch.uniform_rods(mass1=m1, length1=l1, mass2=m2, length2=l2), one
    return [one(i) for i in range(n)], one


def params_matrix(batch: Any) -> np.ndarray:
    if hasattr(batch, "matrix"):
        return np.ascontiguousarray(batch.matrix, dtype=np.float64)
    return np.array([b.vector for b in batch], dtype=np.float64)


def rhs_function(model: Any) -> Callable[..., Any]:
    """The compiled right-hand side the package integrates this model with."""
    fns = getattr(model, "functions", None)
    return fns[0] if fns is not None else model.rhs


def serial_final(model: Any, y0: np.ndarray, steps: int, h: float = H) -> np.ndarray:
    """The final state of ``simulate(method="rk4")`` over ``steps`` steps of h."""
    from spatial_pendulum.simulation.simulate import simulate

    tr = simulate(model, y0, steps * h, method="rk4", dt=h, output_dt=steps * h)
    if not (tr.success and tr.nsteps == steps):
        raise SystemExit(f"benchmarks: simulate took {tr.nsteps} steps, expected {steps}")
    return np.asarray(tr.y[-1])


def rel_diff(a: np.ndarray, b: np.ndarray) -> float:
    """max |a - b| / max(1, |b|) over all entries."""
    return float(np.max(np.abs(a - b) / np.maximum(1.0, np.abs(b))))


# -------------------------------------------- the package's rhs, translated
_C_OPS = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/"}


class _ToC:
    """C expression of a Python expression of the generated equations, fully
    parenthesised so that C evaluates in Python's order (left to right)."""

    def __init__(self, trig: dict[tuple[str, str], str]):
        self.trig = trig

    def expr(self, node: ast.expr) -> str:
        if isinstance(node, ast.BinOp):
            if isinstance(node.op, ast.Pow):
                if not (isinstance(node.right, ast.Constant) and node.right.value == 2):
                    raise ValueError(f"power {ast.unparse(node)}")
                base = self.expr(node.left)  # x**2: numba and gcc both give x*x
                return f"({base} * {base})"
            op = _C_OPS[type(node.op)]
            return f"({self.expr(node.left)} {op} {self.expr(node.right)})"
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
            return f"(-{self.expr(node.operand)})"
        if isinstance(node, ast.Name):
            return node.id
        if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)):
            return repr(float(node.value))
        if (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
                and isinstance(node.func.value, ast.Name) and node.func.value.id == "math"
                and node.func.attr in ("sin", "cos") and len(node.args) == 1
                and isinstance(node.args[0], ast.Name)):
            key = (node.func.attr, node.args[0].id)
            self.trig.setdefault(key, f"{key[0]}_{key[1]}")
            return self.trig[key]
        raise ValueError(f"expression {ast.unparse(node)}")


def lane_header(fn: Callable[..., Any], n_param: int) -> tuple[str, dict[str, Any]]:
    """``build/batch_rhs_lane.h``: the package's generated right-hand side ``fn`` (a
    numba dispatcher of ``model._equations``) in C, with the sines and cosines of the
    angles as inputs, so that the C program computes them in a loop of their own.

    Returns the header and what its trig needs: ``theta`` is ``"none"``, ``"always"``
    or ``"tilted"`` (only where parameter ``tilt_index`` is not 0, the generated
    prologue ``if sin_tau != 0.0``).
    """
    src = textwrap.dedent(inspect.getsource(getattr(fn, "py_func", fn)))
    func = ast.parse(src).body[0]
    assert isinstance(func, ast.FunctionDef)
    trig: dict[tuple[str, str], str] = {}
    conv = _ToC(trig)
    names = {ast.unparse(a): a.arg for a in func.args.args}
    y_name, p_name, out_name = names["y"], names["p"], names["out"]
    lines: list[str] = []
    state: dict[str, int] = {}
    params: dict[str, int] = {}
    theta = "none"
    tilt_index = -1
    for st in func.body:
        if isinstance(st, ast.Expr) and isinstance(st.value, ast.Constant):
            continue  # docstring
        if isinstance(st, ast.If):
            # the generated prologue: sin/cos(theta) only where sin_tau != 0
            test = st.test
            if not (isinstance(test, ast.Compare) and isinstance(test.left, ast.Name)
                    and test.left.id in params and isinstance(test.ops[0], ast.NotEq)):
                raise SystemExit(f"benchmarks: cannot translate {ast.unparse(test)}")
            tilt_index = params[test.left.id]
            targets = {t.targets[0].id for t in st.body if isinstance(t, ast.Assign)
                       and isinstance(t.targets[0], ast.Name)}
            if targets != {"sin_theta", "cos_theta"}:
                raise SystemExit(f"benchmarks: cannot translate {ast.unparse(st)}")
            theta = "tilted"
            continue
        if not (isinstance(st, ast.Assign) and len(st.targets) == 1):
            raise SystemExit(f"benchmarks: cannot translate {ast.unparse(st)}")
        target, value = st.targets[0], st.value
        if (isinstance(value, ast.Subscript) and isinstance(value.value, ast.Name)
                and isinstance(value.slice, ast.Constant) and isinstance(target, ast.Name)):
            if value.value.id == p_name:
                params[target.id] = value.slice.value
                lines.append(f"const double {target.id} = p{value.slice.value};")
                continue
            if value.value.id == y_name:
                state[target.id] = value.slice.value
                lines.append(f"const double {target.id} = y{value.slice.value};")
                continue
        try:
            rhs = conv.expr(value)
        except ValueError as exc:
            raise SystemExit(f"benchmarks: cannot translate {exc} of {fn}") from None
        if isinstance(target, ast.Name):
            lines.append(f"const double {target.id} = {rhs};")
        elif (isinstance(target, ast.Subscript) and isinstance(target.value, ast.Name)
              and target.value.id == out_name and isinstance(target.slice, ast.Constant)):
            lines.append(f"out[{target.slice.value}] = {rhs};")
        else:
            raise SystemExit(f"benchmarks: cannot translate {ast.unparse(st)}")
    angles = {arg for _, arg in trig}
    inv = {v: k for k, v in state.items()}
    if theta == "none" and angles & {inv.get(0)}:
        theta = "always"
    if not angles <= {inv.get(0), inv.get(1)}:
        raise SystemExit(f"benchmarks: trig of {angles} in {fn}; only of theta and phi "
                         "is translated")
    args = ([f"const double p{i}" for i in range(n_param)]
            + [f"const double y{j}" for j in range(4)]
            + ["const double sin_theta", "const double cos_theta", "const double sin_phi",
               "const double cos_phi", "double *restrict out"])
    unused = ([f"p{i}" for i in range(n_param) if i not in params.values()]
              + [f"y{j}" for j in range(4) if j not in state.values()]
              + [n for n in ("sin_theta", "cos_theta", "sin_phi", "cos_phi")
                 if n not in trig.values() and not (theta == "tilted"
                                                    and n.endswith("theta"))])
    declared = [*params, *state]
    for local in declared:  # (void) the copies the expressions never read
        if not any(re.search(rf"\b{local}\b", line.split("=", 1)[1]) for line in lines
                   if not line.startswith(f"const double {local} =")):
            unused.append(local)
    name = getattr(fn, "__name__", "rhs")
    head = (f"/* GENERATED by benchmarks/batch.py from spatial_pendulum.model._equations."
            f"{name}\n * (the right-hand side the package integrates the case with): the "
            "same operations in the\n * same order, sin and cos of the angles as inputs. "
            "Do not edit. */\n")
    body = "\n".join("    " + line for line in
                     [f"(void){u};" for u in unused if u not in declared] + lines
                     + [f"(void){u};" for u in unused if u in declared])
    text = (head + "#ifndef BATCH_RHS_LANE_H\n#define BATCH_RHS_LANE_H\n"
            f"#define SP_NPARAM {n_param}\n"
            f"#define SP_THETA_TRIG {dict(none=0, always=1, tilted=2)[theta]}\n"
            f"#define SP_TILT_INDEX {max(tilt_index, 0)}\n"
            "static inline void sp_rhs_lane(" + ",\n        ".join(args) + ")\n{\n"
            + body + "\n}\n"
            "/* sp_rhs_lane with parameter j of lane l as PAR(j, l) */\n"
            "#define SP_LANE_CALL(PAR, l, y0, y1, y2, y3, st, ct, sp, cp, out) \\\n"
            "    sp_rhs_lane(" + ", ".join(f"PAR({i}, l)" for i in range(n_param))
            + ", y0, y1, y2, y3, st, ct, sp, cp, out)\n#endif\n")
    return text, {"function": name, "theta_trig": theta, "tilt_index": tilt_index}


def build_c(model: Any) -> tuple[dict[str, Path], dict[str, Any]]:
    if shutil.which("gcc") is None:
        raise SystemExit("benchmarks: gcc not found; the C baseline needs it")
    BUILD.mkdir(parents=True, exist_ok=True)
    header, info = lane_header(rhs_function(model), len(model.p))
    (BUILD / "batch_rhs_lane.h").write_text(header)
    exes = {}
    for name, extra in C_VARIANTS.items():
        exe = BUILD / f"batch_{name}"
        proc = subprocess.run(["gcc", *CFLAGS, *extra, f"-I{BUILD}", "-o", str(exe),
                               str(HERE / "batch_rk4.c"), "-lm"], capture_output=True,
                              text=True)
        check(proc, f"gcc ({name})")
        exes[name] = exe
    info["cflags"] = " ".join(CFLAGS)
    info["variants"] = {k: " ".join(v) for k, v in C_VARIANTS.items()}
    return exes, info


class CRun:
    """One C program on one ensemble: inputs written once, one call per round."""

    def __init__(self, exe: Path, y0: np.ndarray, p: np.ndarray, steps: int, tmp: Path,
                 tag: str):
        self.exe, self.n, self.steps = exe, y0.shape[0], steps
        self.mode = "per" if p.ndim == 2 else "shared"
        self.inp, self.out = tmp / f"{tag}.in", tmp / f"{tag}.out"
        with self.inp.open("wb") as f:
            f.write(np.ascontiguousarray(y0.T).tobytes())
            f.write(np.ascontiguousarray(p.T if p.ndim == 2 else p).tobytes())

    def __call__(self, threads: int) -> tuple[float, float, np.ndarray]:
        env = {**os.environ, "OMP_NUM_THREADS": str(threads), "OMP_PROC_BIND": "false"}
        proc = subprocess.run([str(self.exe), str(self.n), str(self.steps), repr(H),
                               str(BLOCK), self.mode, str(self.inp), str(self.out), "1"],
                              capture_output=True, text=True, env=env)
        check(proc, self.exe.name)
        d = json.loads(proc.stdout)
        if d["threads"] != threads:
            raise SystemExit(f"benchmarks: {self.exe.name} ran {d['threads']} threads, "
                             f"asked {threads}")
        y = np.fromfile(self.out).reshape(4, self.n).T
        return d["loop_s"][0], d["loop_cpu_s"][0], y


# ------------------------------------------------------------ the package
def package_batch() -> Callable[..., Any] | None:
    try:
        from spatial_pendulum.simulation.batch import simulate_batch
    except ImportError:
        return None
    return simulate_batch  # type: ignore[no-any-return]


STATE = ("theta", "phi", "theta_dot", "phi_dot")


def final_states(ds: Any) -> np.ndarray:
    """(n, 4): the last sample of every trajectory of a ``simulate_batch`` Dataset."""
    last = {"t" if "t" in ds.dims else "time": -1}  # "time" before issue 23
    if "y" in ds.data_vars:
        y = ds["y"].isel(last)
        return np.asarray(y.transpose("trajectory", ...).values, dtype=np.float64)
    return np.stack([np.asarray(ds[name].isel(last).values) for name in STATE], axis=1)


def set_threads(k: int) -> None:
    import numba

    numba.set_num_threads(k)


def timed(fn: Callable[[], Any]) -> tuple[float, float, Any]:
    """(wall s, process CPU s, result) of one call."""
    w0, c0 = time.perf_counter(), time.process_time()
    r = fn()
    return time.perf_counter() - w0, time.process_time() - c0, r


def make_prange(rhs: Any) -> Callable[..., Any]:
    """The plain numba baseline: ``prange`` over trajectories, each a serial RK4 on
    its own small arrays calling the package's compiled right-hand side (states (N, 4),
    parameters (N, m) or (1, m))."""
    import numba as nb

    @nb.njit(parallel=True, error_model="numpy")
    def run(Y0, P, h, steps, Y):  # pragma: no cover - compiled
        n = Y0.shape[0]
        per = P.shape[0] > 1
        for i in nb.prange(n):
            p = P[i] if per else P[0]
            y = Y0[i].copy()
            k1 = np.empty(4)
            k2 = np.empty(4)
            k3 = np.empty(4)
            k4 = np.empty(4)
            tmp = np.empty(4)
            for s in range(steps):
                t = s * h
                rhs(t, y, p, k1)
                for j in range(4):
                    tmp[j] = y[j] + 0.5 * h * k1[j]
                rhs(t + 0.5 * h, tmp, p, k2)
                for j in range(4):
                    tmp[j] = y[j] + 0.5 * h * k2[j]
                rhs(t + 0.5 * h, tmp, p, k3)
                for j in range(4):
                    tmp[j] = y[j] + h * k3[j]
                rhs(t + h, tmp, p, k4)
                for j in range(4):
                    y[j] = y[j] + h / 6.0 * (k1[j] + 2.0 * (k2[j] + k3[j]) + k4[j])
            for j in range(4):
                Y[i, j] = y[j]

    return run  # type: ignore[no-any-return]


class _LaneSource(ast.NodeTransformer):
    """The generated rhs as a scalar function of the state and the sines and cosines of
    the angles, returning the four derivatives (the numba SoA variant's lane)."""

    def __init__(self, y: str, out: str):
        self.y, self.out = y, out
        self.outs: dict[int, ast.expr] = {}

    def visit_Call(self, node: ast.Call) -> Any:
        if (isinstance(node.func, ast.Attribute) and node.func.attr in ("sin", "cos")
                and isinstance(node.args[0], ast.Name)):
            return ast.Name(f"{node.func.attr}_{node.args[0].id}", ast.Load())
        return self.generic_visit(node)

    def visit_Subscript(self, node: ast.Subscript) -> Any:
        if (isinstance(node.value, ast.Name) and node.value.id == self.y
                and isinstance(node.slice, ast.Constant)):
            return ast.Name(f"y{node.slice.value}", ast.Load())
        return self.generic_visit(node)


def lane_function(fn: Any, theta: str) -> Callable[..., Any]:
    """``lane(p, y0, y1, y2, y3, sin_theta, cos_theta, sin_phi, cos_phi)`` -> the four
    derivatives: ``fn``'s generated body with the trig as inputs, compiled inline."""
    import numba as nb

    src = textwrap.dedent(inspect.getsource(getattr(fn, "py_func", fn)))
    func = ast.parse(src).body[0]
    assert isinstance(func, ast.FunctionDef)
    names = [a.arg for a in func.args.args]  # t, y, p, out
    tr = _LaneSource(names[1], names[3])
    body: list[ast.stmt] = []
    for st in func.body:
        if isinstance(st, ast.Expr) or isinstance(st, ast.If):
            continue  # docstring; the theta prologue (its values are inputs)
        if (isinstance(st, ast.Assign) and isinstance(st.targets[0], ast.Subscript)
                and isinstance(st.targets[0].value, ast.Name)
                and st.targets[0].value.id == names[3]):
            k = st.targets[0].slice.value  # type: ignore[attr-defined]
            st = ast.Assign([ast.Name(f"out{k}", ast.Store())], st.value)
        body.append(tr.visit(st))
    body.append(ast.Return(ast.Tuple([ast.Name(f"out{k}", ast.Load()) for k in range(4)],
                                     ast.Load())))
    args = ["p", "y0", "y1", "y2", "y3", "sin_theta", "cos_theta", "sin_phi", "cos_phi"]
    lane = ast.FunctionDef(name="lane", args=ast.arguments(
        posonlyargs=[], args=[ast.arg(a) for a in args], kwonlyargs=[], kw_defaults=[],
        defaults=[]), body=body, decorator_list=[], returns=None, type_params=[])
    code = ast.unparse(ast.fix_missing_locations(ast.Module([lane], type_ignores=[])))
    ns: dict[str, Any] = {"math": math}
    exec(compile(code, "<lane>", "exec"), ns)
    return nb.njit(inline="always", error_model="numpy")(ns["lane"])  # type: ignore[no-any-return]


def make_numba_soa(fn: Any, theta: str, tilt_index: int) -> Callable[..., Any]:
    """The C program's structure written in numba: states (4, N), blocks of BLOCK
    trajectories over ``prange``, per stage a loop of libm sin/cos and a loop of the
    inlined right-hand side (one parameter vector)."""
    import numba as nb

    lane = lane_function(fn, theta)
    mode = {"none": 0, "always": 1, "tilted": 2}[theta]
    blk = BLOCK
    ti = max(tilt_index, 0)

    @nb.njit(inline="always")
    def trig(s, nb_, st, ct, sp, cp, tilted):  # pragma: no cover - compiled
        for l in range(nb_):
            sp[l] = math.sin(s[1, l])
            cp[l] = math.cos(s[1, l])
        if mode == 1 or (mode == 2 and tilted):
            for l in range(nb_):
                st[l] = math.sin(s[0, l])
                ct[l] = math.cos(s[0, l])

    @nb.njit(parallel=True, error_model="numpy")
    def run(Y0, p, h, steps, Y):  # pragma: no cover - compiled
        n = Y0.shape[1]
        tilted = p[ti] != 0.0
        for b in nb.prange((n + blk - 1) // blk):
            i0 = b * blk
            nb_ = min(blk, n - i0)
            y = np.empty((4, blk))
            tmp = np.empty((4, blk))
            k1 = np.empty((4, blk))
            k2 = np.empty((4, blk))
            k3 = np.empty((4, blk))
            st = np.zeros(blk)
            ct = np.ones(blk)
            sp = np.empty(blk)
            cp = np.empty(blk)
            for j in range(4):
                for l in range(nb_):
                    y[j, l] = Y0[j, i0 + l]
            h2 = 0.5 * h
            h6 = h / 6.0
            for _ in range(steps):
                trig(y, nb_, st, ct, sp, cp, tilted)
                for l in range(nb_):
                    o = lane(p, y[0, l], y[1, l], y[2, l], y[3, l], st[l], ct[l], sp[l], cp[l])
                    for j in range(4):
                        k1[j, l] = o[j]
                        tmp[j, l] = y[j, l] + h2 * o[j]
                trig(tmp, nb_, st, ct, sp, cp, tilted)
                for l in range(nb_):
                    o = lane(p, tmp[0, l], tmp[1, l], tmp[2, l], tmp[3, l], st[l], ct[l],
                             sp[l], cp[l])
                    for j in range(4):
                        k2[j, l] = o[j]
                        tmp[j, l] = y[j, l] + h2 * o[j]
                trig(tmp, nb_, st, ct, sp, cp, tilted)
                for l in range(nb_):
                    o = lane(p, tmp[0, l], tmp[1, l], tmp[2, l], tmp[3, l], st[l], ct[l],
                             sp[l], cp[l])
                    for j in range(4):
                        k3[j, l] = o[j]
                        tmp[j, l] = y[j, l] + h * o[j]
                trig(tmp, nb_, st, ct, sp, cp, tilted)
                for l in range(nb_):
                    o = lane(p, tmp[0, l], tmp[1, l], tmp[2, l], tmp[3, l], st[l], ct[l],
                             sp[l], cp[l])
                    for j in range(4):
                        y[j, l] = y[j, l] + h6 * (k1[j, l] + 2.0 * (k2[j, l] + k3[j, l])
                                                  + o[j])
            for j in range(4):
                for l in range(nb_):
                    Y[j, i0 + l] = y[j, l]

    return run  # type: ignore[no-any-return]


class _Namespace:
    def __init__(self, **kw: Any):
        self.__dict__.update(kw)


def array_rhs(fn: Any, lib: Any) -> Callable[..., Any]:
    """The generated Python right-hand side of ``fn`` executed with ``math`` replaced
    by the array library ``lib`` (numpy or jax.numpy): elementwise over arrays of
    states, ``out`` any object that takes ``out[j] = ...``."""
    src = textwrap.dedent(inspect.getsource(getattr(fn, "py_func", fn)))
    ns: dict[str, Any] = {"math": _Namespace(sin=lib.sin, cos=lib.cos, sqrt=lib.sqrt)}
    exec(compile(src, f"<{getattr(fn, '__name__', 'rhs')} on {lib.__name__}>", "exec"), ns)
    name = ast.parse(src).body[0].name  # type: ignore[attr-defined]
    return ns[name]  # type: ignore[no-any-return]


def numpy_rk4(fn: Any, p: np.ndarray) -> Callable[[np.ndarray, int], np.ndarray]:
    """RK4 on (4, N) arrays, the right-hand side on numpy ufuncs, one parameter set."""
    f = array_rhs(fn, np)

    def run(y0: np.ndarray, steps: int) -> np.ndarray:
        y = np.array(y0.T)
        k1, k2, k3, k4 = (np.empty_like(y) for _ in range(4))
        h = H
        for s in range(steps):
            t = s * h
            f(t, y, p, k1)
            f(t + 0.5 * h, y + 0.5 * h * k1, p, k2)
            f(t + 0.5 * h, y + 0.5 * h * k2, p, k3)
            f(t + h, y + h * k3, p, k4)
            y = y + h / 6.0 * (k1 + 2.0 * (k2 + k3) + k4)
        return y.T
    return run


def import_jax() -> Any:
    """jax with 64-bit floats on the CPU, or the reason it is not there."""
    try:
        import jax
    except ImportError:
        if not JAX_SITE.is_dir():
            return "not installed (.venv/bin/pip install jax)"
        sys.path.append(str(JAX_SITE))
        try:
            import jax
        except Exception as exc:
            return f"does not import ({exc!r})"
    try:
        jax.config.update("jax_enable_x64", True)
        jax.config.update("jax_platforms", "cpu")
    except Exception as exc:
        return f"does not import ({exc!r})"
    return jax


def jax_rk4(jax: Any, fn: Any, p: np.ndarray, n: int,
            steps: int) -> Callable[[np.ndarray], np.ndarray]:
    """RK4 of one trajectory written for jax, ``vmap`` over the ensemble, the loop
    over steps in ``lax.fori_loop``, all under ``jit``."""
    jnp = jax.numpy
    f = array_rhs(fn, jnp)
    h = H

    def field(t: Any, y: Any) -> Any:
        out: list[Any] = [None] * 4
        f(t, y, p, out)
        return jnp.stack(out)

    def step(t: Any, y: Any) -> Any:
        k1 = field(t, y)
        k2 = field(t + 0.5 * h, y + 0.5 * h * k1)
        k3 = field(t + 0.5 * h, y + 0.5 * h * k2)
        k4 = field(t + h, y + h * k3)
        return y + h / 6.0 * (k1 + 2.0 * (k2 + k3) + k4)

    vstep = jax.vmap(step, in_axes=(None, 0))

    @jax.jit
    def run(Y: Any) -> Any:
        return jax.lax.fori_loop(0, steps, lambda s, Y: vstep(s * h, Y), Y)

    def call(y0: np.ndarray) -> np.ndarray:
        return np.asarray(run(jnp.asarray(y0)).block_until_ready())
    return call


# ------------------------------------------------------------- 1. RK4 batch
def bench_rk4(cfg: dict[str, Any], model: Any, exes: dict[str, Path], tmp: Path,
              sim_batch: Callable[..., Any] | None) -> dict[str, Any]:
    n, steps = cfg["n_traj"], cfg["steps"]
    work = n * steps
    t_end = steps * H
    y0 = initial_states(n)
    p = np.asarray(model.p, dtype=np.float64)
    pbatch, one_params = per_trajectory_params(n)
    P = params_matrix(pbatch)
    log(f"rk4: {n} trajectories x {steps} steps of 2^-13 s, {cfg['rounds']} rounds "
        f"({cfg['rounds_1core']} on 1 core)")
    c_shared = {k: CRun(exe, y0, p, steps, tmp, k) for k, exe in exes.items()}
    c_per = CRun(exes["c"], y0, P, steps, tmp, "c_per")
    prange = make_prange(rhs_function(model))
    prange_out = np.empty((n, 4))
    _, lane_info = lane_header(rhs_function(model), len(p))
    soa = make_numba_soa(rhs_function(model), lane_info["theta_trig"], lane_info["tilt_index"])
    y0_soa = np.ascontiguousarray(y0.T)
    soa_out = np.empty_like(y0_soa)

    def soa_run() -> np.ndarray:
        soa(y0_soa, p, H, steps, soa_out)
        return np.ascontiguousarray(soa_out.T)

    def prange_run(PP: np.ndarray) -> Callable[[], np.ndarray]:
        def run() -> np.ndarray:
            prange(y0, PP, H, steps, prange_out)
            return prange_out.copy()
        return run

    def batch_run(params: Any) -> Callable[[], np.ndarray]:
        assert sim_batch is not None

        def run() -> np.ndarray:
            return final_states(sim_batch(params, y0, t_end, method="rk4", dt=H,
                                          output_dt=t_end))
        return run

    # (name, threads, callable returning (wall, cpu, final) or final)
    cases: list[tuple[str, int, Callable[[], Any]]] = [
        ("c", 2, lambda: c_shared["c"](2)),
        ("c", 1, lambda: c_shared["c"](1)),
        ("c_per_params", 2, lambda: c_per(2)),
        ("c_fast_math", 2, lambda: c_shared["c_fast_math"](2)),
        ("c_libmvec", 2, lambda: c_shared["c_libmvec"](2)),
        ("numba_prange", 2, prange_run(p[None, :])),
        ("numba_soa_blocks", 2, soa_run),
    ]
    if sim_batch is not None:
        cases += [("simulate_batch", 2, batch_run(model.params)),
                  ("simulate_batch", 1, batch_run(model.params)),
                  ("simulate_batch_per_params", 2, batch_run(pbatch))]
    log("rk4: warm-up (compiles numba; not timed) on 1/20 of the steps")
    set_threads(2)
    prange(y0, p[None, :], H, 1, prange_out)
    soa(y0_soa, p, H, 1, soa_out)
    if sim_batch is not None:
        sim_batch(model.params, y0[:4], 4 * H, method="rk4", dt=H, output_dt=4 * H)
        sim_batch(pbatch, y0, 4 * H, method="rk4", dt=H, output_dt=4 * H)
    wall: dict[str, list[float]] = {}
    cpu: dict[str, list[float]] = {}
    final: dict[str, np.ndarray] = {}
    for r in range(cfg["rounds"]):
        for name, threads, run in cases:
            key = f"{name}@{threads}"
            if threads == 1 and r >= cfg["rounds_1core"]:
                continue
            set_threads(threads)
            w, c, y = timed(run)
            if isinstance(y, tuple):  # the C program timed its own loop
                w, c, y = y
            wall.setdefault(key, []).append(w)
            cpu.setdefault(key, []).append(c)
            final[key] = y
            log(f"  round {r + 1}: {key:<30} {w:7.3f} s wall, {c:7.3f} s CPU, "
                f"{work / w / 1e6:7.1f} M traj-steps/s")
    set_threads(2)
    import numba

    threading_layer = numba.threading_layer()

    # checks: C against serial simulate (shared and per-trajectory parameters), every
    # other final state against C's
    idx = np.unique(np.linspace(0, n - 1, cfg["check_n"]).astype(int))
    log(f"rk4: serial simulate of {idx.size} trajectories for the checks")
    ref = np.array([serial_final(model, y0[i], steps) for i in idx])
    from spatial_pendulum.model.compiled import Model

    per_models = [Model(one_params(int(i))) for i in idx]
    rows_equal = all(np.array_equal(np.asarray(m.p), P[i]) for m, i in zip(per_models, idx,
                                                                         strict=True))
    ref_per = np.array([serial_final(m, y0[i], steps) for m, i in zip(per_models, idx,
                                                                      strict=True)])
    checks = {
        "indices": idx.tolist(),
        "c_vs_simulate_max_rel_diff": rel_diff(final["c@2"][idx], ref),
        "c_1_thread_vs_2_threads_equal": bool(np.array_equal(final["c@1"], final["c@2"])),
        "c_per_params_vs_simulate_max_rel_diff": rel_diff(final["c_per_params@2"][idx],
                                                          ref_per),
        "params_batch_rows_equal_pendulum_params": rows_equal,
    }
    for key, y in final.items():
        if key.startswith(("c@", "c_per")):
            continue
        base = final["c_per_params@2"] if "per_params" in key else final["c@2"]
        checks[f"{key}_vs_c_max_rel_diff"] = rel_diff(y, base)
        checks[f"{key}_vs_c_bit_identical"] = bool(np.array_equal(y, base))
    rates = {k: work / min(v) for k, v in wall.items()}
    cpu_ns = {k: min(v) / work * 1e9 for k, v in cpu.items()}
    out: dict[str, Any] = {
        "case": f"seed case, {n} trajectories x {steps} RK4 steps of h = 2^-13 s "
                f"(t_end = {t_end} s), 2 samples per trajectory",
        "n_traj": n, "steps": steps, "h": H, "block": BLOCK,
        "statistic": "trajectory-steps per second of wall time, best of the rounds",
        "wall_s": {k: stats(v) for k, v in wall.items()},
        "cpu_s": {k: stats(v) for k, v in cpu.items()},
        "rate": rates,
        "cpu_ns_per_traj_step": cpu_ns,
        "ratio_to_c": {k: v / rates["c@2"] for k, v in rates.items()},
        "scaling_c": rates["c@2"] / rates["c@1"],
        "numba_threading_layer": threading_layer,
        "checks": checks,
    }
    if sim_batch is not None:
        ratio = rates["simulate_batch@2"] / rates["c@2"]
        scaling = rates["simulate_batch@2"] / rates["simulate_batch@1"]
        out.update({
            "ratio": ratio, "target_ratio_min": TARGETS["c_ratio_min"],
            "meets_target": ratio >= TARGETS["c_ratio_min"],
            "ratio_cpu": cpu_ns["c@2"] / cpu_ns["simulate_batch@2"],
            "ratio_per_params": rates["simulate_batch_per_params@2"] / rates["c_per_params@2"],
            "scaling": scaling, "target_scaling_min": TARGETS["scaling_min"],
            "meets_scaling_target": scaling >= TARGETS["scaling_min"],
        })
    else:
        out.update({"ratio": None, "meets_target": None, "scaling": None,
                    "meets_scaling_target": None,
                    "status": "simulate_batch not available (spatial_pendulum.simulation."
                              "batch)"})
    return out


# ------------------------------------------------- 2. what users would try
def bench_users(cfg: dict[str, Any], model: Any, c_rate: float) -> dict[str, Any]:
    n = cfg["n_traj"]
    y0 = initial_states(n)
    p = np.asarray(model.p, dtype=np.float64)
    fn = rhs_function(model)
    idx = np.unique(np.linspace(0, n - 1, cfg["check_n"]).astype(int))
    out: dict[str, Any] = {}

    def measure(name: str, run: Callable[[], np.ndarray], steps: int) -> None:
        wall, cpu = [], []
        y = None
        for _ in range(cfg["user_rounds"]):
            w, c, y = timed(run)
            wall.append(w)
            cpu.append(c)
        assert y is not None
        ref = np.array([serial_final(model, y0[i], steps) for i in idx])
        rate = n * steps / min(wall)
        out[name] = {"steps": steps, "wall_s": stats(wall), "cpu_s": stats(cpu),
                     "rate": rate, "ratio_to_c": rate / c_rate,
                     "cpu_over_wall": min(cpu) / min(wall),
                     "vs_simulate_max_rel_diff": rel_diff(y[idx], ref)}
        log(f"  {name:<10} {steps} steps: {min(wall):7.3f} s wall, "
            f"{rate / 1e6:7.2f} M traj-steps/s, {rate / c_rate:.3f}x of C")

    steps = cfg["numpy_steps"]
    log(f"users: numpy vectorised across {n} trajectories, {steps} steps")
    run_np = numpy_rk4(fn, p)
    measure("numpy", lambda: run_np(y0, steps), steps)

    jax = import_jax()
    if isinstance(jax, str):
        log(f"users: jax {jax}")
        out["jax"] = {"status": jax}
    else:
        steps = cfg["jax_steps"]
        log(f"users: jax {jax.__version__} vmap + jit on the CPU, {steps} steps "
            "(one untimed call compiles)")
        try:  # an optional dependency: its failure is reported, not fatal
            run_jax = jax_rk4(jax, fn, p, n, steps)
            w, _, _ = timed(lambda: run_jax(y0))
        except Exception as exc:
            log(f"users: jax failed: {exc!r}")
            out["jax"] = {"status": f"failed: {exc!r}"[:300]}
        else:
            measure("jax", lambda: run_jax(y0), steps)
            out["jax"].update({"version": jax.__version__, "first_call_s": w,
                               "devices": [str(d) for d in jax.devices()]})
    return out


# -------------------------------------------------------- 3. DOP853 batch
def bench_dop853(cfg: dict[str, Any], model: Any,
                 sim_batch: Callable[..., Any] | None) -> dict[str, Any]:
    from spatial_pendulum.simulation.simulate import simulate

    n, t_end = cfg["dop_n"], cfg["dop_t_end"]
    if sim_batch is None:
        return {"status": "simulate_batch not available", "meets_target": None}
    y0 = initial_states(n)
    log(f"dop853: {n} trajectories over {t_end} s (default tolerances), serial simulate "
        f"vs simulate_batch, {cfg['dop_rounds']} rounds")

    def serial() -> np.ndarray:
        return np.array([simulate(model, y0[i], t_end, method="dop853",
                                  output_dt=t_end).y[-1] for i in range(n)])

    def batch() -> np.ndarray:
        return final_states(sim_batch(model.params, y0, t_end, method="dop853",
                                      output_dt=t_end))

    serial()  # warm-up
    set_threads(2)
    batch()
    wall: dict[str, list[float]] = {"serial": [], "batch@2": [], "batch@1": []}
    cpu: dict[str, list[float]] = {k: [] for k in wall}
    final: dict[str, np.ndarray] = {}
    for _ in range(cfg["dop_rounds"]):
        for key, threads, run in (("serial", 1, serial), ("batch@2", 2, batch),
                                  ("batch@1", 1, batch)):
            set_threads(threads if key != "serial" else 2)
            w, c, y = timed(run)
            wall[key].append(w)
            cpu[key].append(c)
            final[key] = y
    set_threads(2)
    per = {k: min(v) / n for k, v in wall.items()}
    cores = 2
    speedup = per["serial"] / per["batch@2"]
    eff = speedup / cores
    return {
        "case": f"seed case, {n} trajectories, t_end = {t_end} s, dop853 default "
                "tolerances, one sample at t_end",
        "n_traj": n, "t_end": t_end, "cores": cores,
        "wall_s": {k: stats(v) for k, v in wall.items()},
        "cpu_s": {k: stats(v) for k, v in cpu.items()},
        "ms_per_trajectory": {k: v * 1e3 for k, v in per.items()},
        "speedup": speedup,
        "efficiency": eff,
        "efficiency_1_thread": per["serial"] / per["batch@1"],
        "cpu_per_trajectory_ratio": min(cpu["serial"]) / min(cpu["batch@2"]),
        "target_efficiency_min": TARGETS["dop853_efficiency_min"],
        "meets_target": eff >= TARGETS["dop853_efficiency_min"],
        "batch_vs_serial_bit_identical": bool(np.array_equal(final["batch@2"],
                                                             final["serial"])),
        "batch_vs_serial_max_abs_diff": float(np.max(np.abs(final["batch@2"]
                                                            - final["serial"]))),
    }


# ---------------------------------------------------------------- 4. memory
MEMORY_SCRIPT = """\
import json, resource, sys
from pathlib import Path
import numpy as np
from spatial_pendulum.io.cases import paper_config
from spatial_pendulum.simulation.batch import simulate_batch


def status(key):
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith(key + ":"):
            return int(line.split()[1]) * 1024
    return None


n, samples, h = int(sys.argv[1]), int(sys.argv[2]), float(sys.argv[3])
rng = np.random.default_rng(1)
y0 = np.zeros((n, 4)); y0[:, 1] = rng.uniform(0.2, 3.0, n)
params = paper_config("full").params
simulate_batch(params, y0[:2], 2 * h, method="rk4", dt=h, output_dt=h)  # loads the kernels
rss_before = status("VmRSS")
try:  # reset the peak (VmHWM) to the current RSS (Linux >= 4.0)
    Path("/proc/self/clear_refs").write_text("5")
    reset = True
except OSError:
    reset = False
ds = simulate_batch(params, y0, samples * h, method="rk4", dt=h, output_dt=h)
print(json.dumps({"rss_before": rss_before, "peak": status("VmHWM"), "peak_reset": reset,
                  "ru_maxrss": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024,
                  "nbytes": int(ds.nbytes),
                  "sizes": {k: int(v) for k, v in ds.sizes.items()}}))
"""


def bench_memory(cfg: dict[str, Any], sim_batch: Callable[..., Any] | None,
                 tmp: Path) -> dict[str, Any]:
    """Peak RSS of a subprocess during one batch: VmRSS before the call, VmHWM (reset
    to it just before) after; the increase against the predicted output size."""
    if sim_batch is None:
        return {"status": "simulate_batch not available"}
    n, steps = cfg["mem_n"], cfg["mem_samples"]
    script = tmp / "memory_run.py"
    script.write_text(MEMORY_SCRIPT)
    log(f"memory: a subprocess runs a batch of {n} trajectories x {steps + 1} samples")
    proc = subprocess.run([sys.executable, str(script), str(n), str(steps), repr(H)],
                          capture_output=True, text=True)
    check(proc, "memory subprocess")
    run = json.loads(proc.stdout.strip().splitlines()[-1])
    samples = run["sizes"].get("t", run["sizes"].get("time", steps + 1))
    predicted = n * samples * 6 * 8
    increase = run["peak"] - run["rss_before"]
    return {
        "case": f"seed case, rk4, {n} trajectories x {samples} samples",
        "predicted_bytes": predicted,
        "formula": "n_traj * n_samples * 6 * 8 (4 states, energy, p_theta as float64)",
        "rss_before_bytes": run["rss_before"], "peak_rss_bytes": run["peak"],
        "peak_reset": run["peak_reset"],
        "increase_bytes": increase, "increase_over_predicted": increase / predicted,
        "dataset_nbytes": run["nbytes"], "run": run,
    }


# ----------------------------------------------------------------- report
def table(res: dict[str, Any]) -> str:
    rk4, users, dop, mem = res["rk4"], res["users"], res["dop853"], res["memory"]
    rate, ratio = rk4["rate"], rk4["ratio_to_c"]
    labels = {
        "c@2": "C, IEEE, libm sin/cos (the baseline), 2 threads",
        "c@1": "C, IEEE, 1 thread",
        "c_per_params@2": "C, IEEE, parameters per trajectory, 2 threads",
        "c_fast_math@2": "C, -ffast-math (libmvec sin/cos; for information), 2 threads",
        "c_libmvec@2": "C, IEEE algebra + libmvec sin/cos (diagnostic), 2 threads",
        "numba_prange@2": "plain numba prange over trajectories, serial RK4 each, 2 threads",
        "numba_soa_blocks@2": "numba written like the C (blocks, trig loop + inlined rhs "
                              "loop; diagnostic), 2 threads",
        "simulate_batch@2": "`simulate_batch(method=\"rk4\")`, 2 threads",
        "simulate_batch@1": "`simulate_batch(method=\"rk4\")`, 1 thread",
        "simulate_batch_per_params@2": "`simulate_batch`, parameters per trajectory, "
                                       "2 threads",
    }
    cpu_ns = rk4["cpu_ns_per_traj_step"]
    rows = ["| case | M traj-steps/s (wall, best) | / C (wall) | CPU ns per traj-step (best) "
            "| / C (CPU) |", "|---|---|---|---|---|"]
    for key, label in labels.items():
        if key in rate:
            rows.append(f"| {label} | {rate[key] / 1e6:.1f} | {ratio[key]:.3f} | "
                        f"{cpu_ns[key]:.1f} | {cpu_ns['c@2'] / cpu_ns[key]:.3f} |")
    for name, label in (("numpy", "numpy vectorised across the ensemble (1 thread)"),
                        ("jax", "JAX vmap + jit, CPU")):
        u = users.get(name, {})
        if "rate" in u:
            ns = min(u["cpu_s"]["all"]) / (rk4["n_traj"] * u["steps"]) * 1e9
            rows.append(f"| {label}, {u['steps']} steps | {u['rate'] / 1e6:.2f} | "
                        f"{u['ratio_to_c']:.3f} | {ns:.1f} | {cpu_ns['c@2'] / ns:.3f} |")
        else:
            rows.append(f"| {label} | {u.get('status', 'n/a')} | | | |")
    lines = ["\n".join(rows), ""]
    lines.append(f"scaling 1 -> 2 threads: C {rk4['scaling_c']:.2f}x"
                 + (f", simulate_batch {rk4['scaling']:.2f}x (target >= 1.8x)"
                    if rk4.get("scaling") else ""))
    if rk4.get("ratio") is not None:
        lines.append(f"simulate_batch / C: {rk4['ratio']:.3f} wall, {rk4['ratio_cpu']:.3f} "
                     f"CPU (target >= 0.5); per-trajectory parameters "
                     f"{rk4['ratio_per_params']:.3f} wall")
    ch = rk4["checks"]
    lines.append(f"C vs simulate (final states, max rel. diff): "
                 f"{ch['c_vs_simulate_max_rel_diff']:.2e} shared, "
                 f"{ch['c_per_params_vs_simulate_max_rel_diff']:.2e} per-trajectory params")
    if "speedup" in dop:
        lines.append(
            f"dop853: serial simulate {dop['ms_per_trajectory']['serial']:.3f} ms/trajectory, "
            f"simulate_batch {dop['ms_per_trajectory']['batch@2']:.3f} (2 threads), "
            f"{dop['ms_per_trajectory']['batch@1']:.3f} (1 thread): speedup "
            f"{dop['speedup']:.2f}x on {dop['cores']} cores, efficiency "
            f"{dop['efficiency']:.2f} (target >= 0.7)")
    if "predicted_bytes" in mem:
        lines.append(
            f"memory ({mem['case']}): RSS {mem['rss_before_bytes'] / 1e6:.0f} MB before, "
            f"peak {mem['peak_rss_bytes'] / 1e6:.0f} MB during the batch: +"
            f"{mem['increase_bytes'] / 1e6:.0f} MB against the predicted "
            f"{mem['predicted_bytes'] / 1e6:.0f} MB ({mem['increase_over_predicted']:.2f}x; "
            f"Dataset {mem['dataset_nbytes'] / 1e6:.0f} MB)")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="smoke run: small sizes")
    parser.add_argument("--json", type=Path, default=DEFAULT_JSON,
                        help=f"results file (default: {DEFAULT_JSON.relative_to(ROOT)})")
    args = parser.parse_args(argv)
    cfg = QUICK if args.quick else FULL
    t_start = time.perf_counter()
    model = seed_model()
    log("building the C baseline from the package's right-hand side")
    exes, c_info = build_c(model)
    sim_batch = package_batch()
    res: dict[str, Any] = {
        "meta": {
            "date": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
            "command": " ".join([".venv/bin/python", "benchmarks/batch.py",
                                 *(["--quick"] if args.quick else [])]),
            "quick": args.quick, "git_commit": git_commit(), "settings": cfg,
            "c": c_info,
            "case": "uniform rods 1 kg, 1 m, inertia 'full', vertical axis, joint axes "
                    "at 90 degrees",
        },
        "machine": machine(),
    }
    with tempfile.TemporaryDirectory(prefix="sp-batch-") as tmp_name:
        tmp = Path(tmp_name)
        res["rk4"] = bench_rk4(cfg, model, exes, tmp, sim_batch)
        res["machine"]["numba_threading_layer"] = res["rk4"]["numba_threading_layer"]
        res["users"] = bench_users(cfg, model, res["rk4"]["rate"]["c@2"])
        res["dop853"] = bench_dop853(cfg, model, sim_batch)
        res["memory"] = bench_memory(cfg, sim_batch, tmp)
    res["machine"]["loadavg_end"] = list(os.getloadavg())
    res["summary"] = {
        "meets_target": {"rk4_ratio": res["rk4"]["meets_target"],
                         "rk4_scaling": res["rk4"]["meets_scaling_target"],
                         "dop853_efficiency": res["dop853"].get("meets_target")},
        "total_seconds": time.perf_counter() - t_start,
    }
    res["summary"]["table"] = table(res)
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(res, indent=2, default=float) + "\n")
    m = res["machine"]
    print(f"{res['meta']['date']}  {m['cpu_model']}, nproc {m['nproc']}, load "
          f"{m['loadavg_start'][0]:.2f} -> {m['loadavg_end'][0]:.2f}, commit "
          f"{res['meta']['git_commit']}")
    print(res["summary"]["table"])
    print(f"\nwrote {args.json} ({res['summary']['total_seconds']:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
