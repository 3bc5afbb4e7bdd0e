"""Benchmark of spatial_pendulum.chaos.indicators: GALI_k and SALI against the
hand-written scipy version a researcher would write.

Usage (from the repository root)::

    .venv/bin/python benchmarks/indicators.py            # about 10 s
    .venv/bin/python benchmarks/indicators.py --quick    # smoke run (figures not meaningful)
    .venv/bin/python benchmarks/indicators.py --json PATH  # default build/indicators.json

Measured: the wall time of ``gali(system, y0, k, t_total=T, dt=1)`` for k = 2 and 4 and
of ``sali`` on a regular orbit (two uncoupled pendula, so no run stops at the
threshold: both do the whole T) against the baseline: the variational equations
written in numpy, integrated by ``scipy.integrate.solve_ivp`` (DOP853, the same
tolerances, 1e-10) in one call with ``t_eval`` every 1 s, GALI_k computed from the
samples (no normalisation needed on a torus, where the vectors grow linearly; the
most favourable baseline). The two results agree (the largest relative difference
of the index is in the JSON). Every figure is the minimum over the repeats.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import time
from pathlib import Path
from typing import Any

import numba
import numpy as np
from scipy.integrate import solve_ivp

from spatial_pendulum import integrate as I
from spatial_pendulum.chaos import gali, sali

HERE = Path(__file__).resolve().parent
DEFAULT_JSON = HERE / "build" / "indicators.json"


@numba.njit(I.RHS_SIGNATURE)
def two_pendula(t, y, p, out):  # pragma: no cover - compiled
    out[0] = y[2]
    out[1] = y[3]
    out[2] = -math.sin(y[0])
    out[3] = -math.sin(y[1])


@numba.njit(I.JAC_SIGNATURE)
def two_pendula_jac(t, y, p, J):  # pragma: no cover - compiled
    for i in range(4):
        for j in range(4):
            J[i, j] = 0.0
    J[0, 2] = 1.0
    J[1, 3] = 1.0
    J[2, 0] = -math.cos(y[0])
    J[3, 1] = -math.cos(y[1])


SYSTEM = I.System(two_pendula, 4, [], jac=two_pendula_jac, name="two pendula")
Y0 = np.array([1.0, 0.5, 0.0, 0.3])
TOL = 1e-10


def scipy_index(k: int, t_total: float, q0: np.ndarray, sali_index: bool) -> np.ndarray:
    """The hand-written version: numpy field, one solve_ivp, the index at the samples."""
    def field(t: float, x: np.ndarray) -> np.ndarray:
        q = x[4:].reshape(4, k)
        y = x[:4]
        jac = np.array([[0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0],
                        [-math.cos(y[0]), 0.0, 0.0, 0.0], [0.0, -math.cos(y[1]), 0.0, 0.0]])
        return np.concatenate([[y[2], y[3], -math.sin(y[0]), -math.sin(y[1])],
                               (jac @ q).ravel()])

    times = np.arange(1.0, t_total + 0.5)
    sol = solve_ivp(field, (0.0, t_total), np.concatenate([Y0, q0.ravel()]), method="DOP853",
                    rtol=TOL, atol=TOL, t_eval=times)
    out = np.empty(times.size)
    for i, x in enumerate(sol.y.T):
        q = x[4:].reshape(4, k)
        u = q / np.linalg.norm(q, axis=0)
        if sali_index:
            out[i] = min(np.linalg.norm(u[:, 0] + u[:, 1]), np.linalg.norm(u[:, 0] - u[:, 1]))
        else:
            out[i] = np.prod(np.linalg.svd(u, compute_uv=False))
    return out


def best(fn: Any, repeats: int) -> tuple[float, Any]:
    times, result = [], None
    for _ in range(repeats):
        t = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - t)
    return min(times), result


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--json", type=Path, default=DEFAULT_JSON)
    args = ap.parse_args()
    t_total, repeats = (50.0, 1) if args.quick else (1000.0, 3)
    solver = I.DOP853(rtol=TOL, atol=TOL)
    rng = np.random.default_rng(0)
    gali(SYSTEM, Y0, 2, t_total=2.0, solver=solver)  # compile
    sali(SYSTEM, Y0, t_total=2.0, solver=solver)
    cases: dict[str, Any] = {}
    for name, k in (("GALI_2", 2), ("GALI_4", 4), ("SALI", 2)):
        q0 = np.linalg.qr(rng.standard_normal((4, k)))[0]
        if name == "SALI":
            t_pkg, res = best(lambda q0=q0: sali(SYSTEM, Y0, t_total=t_total, solver=solver,
                                                 vectors=q0), repeats)
        else:
            t_pkg, res = best(lambda k=k, q0=q0: gali(SYSTEM, Y0, k, t_total=t_total,
                                                      solver=solver, vectors=q0), repeats)
        t_sp, ref = best(lambda k=k, q0=q0, s=name == "SALI": scipy_index(k, t_total, q0, s),
                         repeats)
        cases[name] = {"package_s": t_pkg, "scipy_s": t_sp, "speedup": t_sp / t_pkg,
                       "max_rel_diff": float(np.max(np.abs(res.values / ref - 1))),
                       "samples": int(res.values.size)}
        print(f"{name}: package {t_pkg * 1e3:.1f} ms, scipy {t_sp * 1e3:.1f} ms, "
              f"speedup {t_sp / t_pkg:.0f}x, max rel diff {cases[name]['max_rel_diff']:.1e}")
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps({"t_total": t_total, "rtol": TOL, "cases": cases,
                                     "machine": platform.processor() or platform.machine(),
                                     "quick": args.quick}, indent=2) + "\n")
    print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
