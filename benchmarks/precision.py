"""Work-precision frontier at tight tolerances: DOP853, Vern9, Taylor and heyoka, one run.

Usage (from the repository root)::

    .venv/bin/python benchmarks/precision.py               # full run, a few minutes
    .venv/bin/python benchmarks/precision.py --quick       # smoke run
    .venv/bin/python benchmarks/precision.py --json PATH   # results JSON (default below)

Two cases over t_end = 10 s, both with a vertical axis so that the exact reference
of :mod:`spatial_pendulum.analysis.exact` (reduction to quadratures) holds:

* ``seed``: the paper's pendulum (two uniform rods of 1 kg and 1 m, full inertia)
  released from rest at phi = pi/3 (p_theta = 0);
* ``unequal``: rods of 1 kg, 1 m and 0.6 kg, 0.8 m, released at phi = 1.2 rad with
  theta_dot = 2 rad/s (p_theta != 0: the first joint turns).

At each tolerance tol = rtol = atol in 1e-8 .. 1e-15, ``integrate.solve`` with
``DOP853`` (down to its limit 2.22e-14), ``Vern9`` and ``Taylor`` on ``Model.system()``
(the Taylor method on the generated coefficients of the specialised equations), and
heyoka's ``taylor_adaptive(tol=tol)`` on the generated equations
(``analysis.accuracy.heyoka_system``, as the ``accuracy`` command does), each from
the initial state to t_end with no output between. Error: the ``accuracy`` measure,
max(|d theta|, |d phi|, |d theta_dot| / omega, |d phi_dot| / omega) at t_end against the
exact state, omega = 2 pi / T of the orbit [rad]. Time: CPU time of one integration
(``time.process_time``), the minimum over the repeats, the methods interleaved round
by round (the machine is shared); compilation and heyoka's construction excluded (one
warm-up run each). The frontier compares, at equal error, the time of each method
interpolated log-log along its own curve.
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from spatial_pendulum import integrate as I
from spatial_pendulum.analysis.accuracy import environment, heyoka_system
from spatial_pendulum.analysis.exact import orbit
from spatial_pendulum.io.cases import paper_config
from spatial_pendulum.model.compiled import Model
from spatial_pendulum.model.params import PendulumParams

DEFAULT_JSON = Path("benchmarks/build/precision.json")
TOLS = (1e-8, 1e-9, 1e-10, 1e-11, 1e-12, 1e-13, 1e-14, 1e-15)
T_END = 10.0


def cases() -> dict[str, tuple[PendulumParams, np.ndarray]]:
    seed = paper_config("full")
    unequal = PendulumParams.uniform_rods(mass1=1.0, length1=1.0, mass2=0.6, length2=0.8)
    return {"seed": (seed.params, np.array(seed.y0, dtype=float)),
            "unequal": (unequal, np.array([0.0, 1.2, 2.0, 0.0]))}


def _error(y: np.ndarray, ref: np.ndarray, omega: float) -> float:
    d = np.abs(np.asarray(y, dtype=float) - ref)
    return float(max(d[0], d[1], d[2] / omega, d[3] / omega))


def _runners(params: PendulumParams, y0: np.ndarray, tol: float) -> dict[str, Any]:
    """name -> a function that integrates once and returns (y(t_end), nfev or None)."""
    model = Model(params)
    system = model.system()
    out: dict[str, Any] = {}
    if tol >= I.solvers.RTOL_MIN:
        dop = I.DOP853(rtol=tol, atol=tol, max_steps=10**8)
        out["dop853"] = lambda: _ours(system, dop, y0)
    vern = I.Vern9(rtol=tol, atol=tol, max_steps=10**8)
    out["vern9"] = lambda: _ours(system, vern, y0)
    tay = I.solvers.Taylor(rtol=tol, atol=tol, max_steps=10**8)
    out["taylor"] = lambda: _ours(system, tay, y0)
    try:
        import heyoka as hy
    except ImportError:
        return out
    state, rhs = heyoka_system(params)
    ta = hy.taylor_adaptive(list(zip(state, rhs, strict=True)), list(y0), tol=tol)

    def heyoka() -> tuple[np.ndarray, int | None]:
        ta.time = 0.0
        ta.state[:] = y0
        res = ta.propagate_until(T_END)
        if res[0] != hy.taylor_outcome.time_limit:
            raise RuntimeError(f"heyoka tol={tol:g} stopped with {res[0]}")
        return np.array(ta.state), None

    out["heyoka"] = heyoka
    return out


def _ours(system: I.System, solver: I.Solver, y0: np.ndarray) -> tuple[np.ndarray, int]:
    sol = I.solve(system, solver, y0, T_END)
    if not sol.success:
        raise RuntimeError(f"{solver.name}: {sol.message}")
    return sol.y_final, int(sol.stats["nfev"])


def measure(rounds: int, tols: tuple[float, ...]) -> dict[str, Any]:
    results: dict[str, Any] = {}
    for case, (params, y0) in cases().items():
        o = orbit(Model(params), y0)
        ref = o.state(T_END)[0]
        omega = 2 * math.pi / float(o.period)  # type: ignore[arg-type]
        runs = {tol: _runners(params, y0, tol) for tol in tols}
        best: dict[tuple[str, float], float] = {}
        answer: dict[tuple[str, float], tuple[np.ndarray, int | None]] = {}
        for tol, fns in runs.items():  # warm-up: compilation, first calls
            for name, fn in fns.items():
                answer[(name, tol)] = fn()
        for _ in range(rounds):
            for tol, fns in runs.items():
                for name, fn in fns.items():
                    t0 = time.process_time()
                    fn()
                    dt = time.process_time() - t0
                    best[(name, tol)] = min(best.get((name, tol), math.inf), dt)
        points = [{"method": name, "tol": tol, "error": _error(answer[(name, tol)][0], ref, omega),
                   "time_s": best[(name, tol)], "nfev": answer[(name, tol)][1]}
                  for (name, tol) in best]
        results[case] = {"period_s": float(o.period), "omega": omega, "reference": ref.tolist(),
                         "points": points}  # type: ignore[arg-type]
    return results


def _time_at(points: list[dict[str, Any]], method: str, error: float) -> float | None:
    """The method's time at ``error``, interpolated log-log along its frontier (the
    points not dominated by a cheaper, more accurate one); None outside its range."""
    pts = sorted((p["time_s"], p["error"]) for p in points if p["method"] == method)
    front: list[tuple[float, float]] = []
    for t, e in pts:
        if not front or e < front[-1][1]:
            front.append((t, e))
    for (t0, e0), (t1, e1) in itertools.pairwise(front):
        if e1 <= error <= e0:
            if e0 == e1:
                return t0
            w = math.log(error / e0) / math.log(e1 / e0)
            return math.exp(math.log(t0) + w * math.log(t1 / t0))
    if front and front[0][1] <= error:
        return front[0][0]
    return None


def _ratio(a: float | None, b: float | None) -> str:
    return f"{a / b:6.2f}" if a is not None and b is not None else "   n/a"


def report(results: dict[str, Any]) -> str:
    lines = []
    for case, r in results.items():
        lines.append(f"## {case} (T = {r['period_s']:.4g} s, t_end = {T_END:g} s)")
        lines.append(f"{'tol':>7} | {'method':>7} | {'error':>9} | {'time [ms]':>9} | nfev")
        lines.append("(taylor's nfev: calls of its coefficient function, one per step, and one "
                     "evaluation of the field at the start)")
        for p in sorted(r["points"], key=lambda p: (-p["tol"], p["method"])):
            lines.append(f"{p['tol']:7.0e} | {p['method']:>7} | {p['error']:9.2e} | "
                         f"{1e3 * p['time_s']:9.3f} | {p['nfev'] if p['nfev'] else '-'}")
        lines.append("")
        lines.append("time at equal error (log-log interpolation), ratios heyoka / method "
                     "(> 1: the method faster); ours = the fastest of ours at that error:")
        for error in (1e-8, 1e-9, 1e-10, 1e-11, 1e-12, 1e-13, 1e-14, 1e-15):
            tv = _time_at(r["points"], "vern9", error)
            th = _time_at(r["points"], "heyoka", error)
            td = _time_at(r["points"], "dop853", error)
            tt = _time_at(r["points"], "taylor", error)
            known = [(x, m) for x, m in ((td, "dop853"), (tv, "vern9"), (tt, "taylor"))
                     if x is not None]
            tb, mb = min(known) if known else (None, "-")
            lines.append(f"  error {error:7.0e}: heyoka/vern9 {_ratio(th, tv)}   "
                         f"heyoka/taylor {_ratio(th, tt)}   dop853/vern9 {_ratio(td, tv)}   "
                         f"heyoka/ours {_ratio(th, tb)} ({mb})")
        lines.append("")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="smoke run: 2 rounds, 3 tolerances")
    ap.add_argument("--rounds", type=int, default=15)
    ap.add_argument("--json", type=Path, default=DEFAULT_JSON)
    args = ap.parse_args(argv)
    rounds, tols = (2, (1e-8, 1e-12, 1e-15)) if args.quick else (args.rounds, TOLS)
    results = measure(rounds, tols)
    text = report(results)
    print(text)
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps({"results": results, "rounds": rounds,
                                     "environment": environment()}, indent=1))
    print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
