"""Long runs: the Gauss-Legendre methods against the implicit midpoint rule.

For the paper's case (two uniform rods, released at phi = pi/3) every symplectic
method runs over ``--t-end`` seconds at several steps dt that divide 1 s, with a
sample every second (on a step end, so the sample is the step's own value, not the
interpolant's). Recorded for each: the largest energy error max |E(t) - E(0)| [J],
the evaluations of the canonical field (``nfev``, those of the finite-difference
Newton matrices included) and the wall time (the least of ``--repeats`` runs after
a warm-up, so no compilation is counted).

Then, at each target energy error, the evaluations and the wall time each method
needs, interpolated log-log between its two neighbouring measured steps (the
curves are straight lines of slope -2s in log nfev for a power law), and the
ratio midpoint / Gauss, all from this one run (the machine may be shared: ratios
only compare within a run).

Finally the 1e6-step runs: gauss6 and gauss8 at dt = 0.05 s (5e4 s, about 2e4
periods), energy error max over the first and the last tenth: bounded, no drift.

    .venv/bin/python benchmarks/symplectic.py [--quick] [--json FILE]
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import platform
import sys
import time
from pathlib import Path

import numpy as np

from spatial_pendulum.io.cases import paper_config
from spatial_pendulum.simulation.simulate import simulate

STEPS = {  # steps per second (dt = 1 / N)
    "midpoint": (50, 100, 200, 400, 800, 1600, 3200, 6400, 12800),
    "gauss4": (10, 20, 40, 80, 160),
    "gauss6": (5, 10, 20, 40, 80),
    "gauss8": (4, 5, 10, 20, 40),
}
TARGETS = (1e-5, 1e-6, 1e-7)


def measure(method: str, n_per_s: int, t_end: float, repeats: int) -> dict:
    cfg = paper_config("full")
    dt = 1.0 / n_per_s

    def go():
        return simulate(cfg.params, cfg.y0, t_end, method=method, dt=dt, output_dt=1.0)

    run = go()
    best = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        run = go()
        best = min(best, time.perf_counter() - t0)
    assert run.success, run.message
    err = float(np.abs(run.energy - run.energy[0]).max())
    return {"method": method, "dt": dt, "energy_error": err, "nfev": int(run.nfev),
            "nsteps": int(run.nsteps), "wall_s": best,
            "njev": int(run.stats["njev"]),
            "newton_iterations": int(run.stats["newton_iterations"])}


def at_error(points: list[dict], target: float, key: str) -> float | None:
    """``key`` (nfev or wall_s) at energy error ``target``, interpolated log-log
    between the two measured neighbours (None outside the measured range)."""
    pts = sorted(points, key=lambda p: p["energy_error"])
    for lo, hi in itertools.pairwise(pts):
        if lo["energy_error"] <= target <= hi["energy_error"]:
            x0, x1 = math.log(lo["energy_error"]), math.log(hi["energy_error"])
            y0, y1 = math.log(lo[key]), math.log(hi[key])
            w = (math.log(target) - x0) / (x1 - x0) if x1 != x0 else 0.0
            return math.exp(y0 + w * (y1 - y0))
    return None


def long_run(method: str, dt: float, steps: int) -> dict:
    cfg = paper_config("full")
    t_end = dt * steps
    t0 = time.perf_counter()
    run = simulate(cfg.params, cfg.y0, t_end, method=method, dt=dt, output_dt=100 * dt)
    wall = time.perf_counter() - t0
    assert run.success, run.message
    err = np.abs(run.energy - run.energy[0])
    tenth = err.size // 10
    return {"method": method, "dt": dt, "nsteps": int(run.nsteps), "nfev": int(run.nfev),
            "wall_s": wall, "max_energy_error_first_tenth": float(err[1:tenth].max()),
            "max_energy_error_last_tenth": float(err[-tenth:].max()),
            "p_theta_drift": float(np.abs(run.p_theta - run.p_theta[0]).max())}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--t-end", type=float, default=100.0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--long-steps", type=int, default=10**6)
    ap.add_argument("--quick", action="store_true", help="10 s runs, 1e4-step long runs")
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args(argv)
    t_end, long_steps = (10.0, 10**4) if args.quick else (args.t_end, args.long_steps)
    points = []
    for method, grid in STEPS.items():
        for n in grid:
            p = measure(method, n, t_end, args.repeats)
            points.append(p)
            print(f"{method:8s} dt=1/{n:<5d} energy error {p['energy_error']:.3e} J  "
                  f"nfev {p['nfev']:>9d}  {p['wall_s'] * 1e3:9.2f} ms  "
                  f"iterations/step {p['newton_iterations'] / p['nsteps']:.2f}  "
                  f"jac/step {p['njev'] / p['nsteps']:.2f}", flush=True)
    table = []
    for target in TARGETS:
        mid = {k: at_error([p for p in points if p["method"] == "midpoint"], target, k)
               for k in ("nfev", "wall_s")}
        for method in ("gauss4", "gauss6", "gauss8"):
            g = {k: at_error([p for p in points if p["method"] == method], target, k)
                 for k in ("nfev", "wall_s")}
            row = {"target": target, "method": method, "nfev": g["nfev"], "wall_s": g["wall_s"],
                   "midpoint_nfev": mid["nfev"], "midpoint_wall_s": mid["wall_s"]}
            if g["nfev"] and mid["nfev"]:
                row["nfev_ratio"] = mid["nfev"] / g["nfev"]
                row["wall_ratio"] = mid["wall_s"] / g["wall_s"]
            table.append(row)
            if "nfev_ratio" in row:
                print(f"energy error {target:.0e} J: {method} {g['nfev']:.3g} evaluations, "
                      f"{g['wall_s'] * 1e3:.3g} ms; midpoint {mid['nfev']:.3g}, "
                      f"{mid['wall_s'] * 1e3:.3g} ms: {row['nfev_ratio']:.1f}x fewer "
                      f"evaluations, {row['wall_ratio']:.1f}x faster", flush=True)
    longs = []
    for method in ("gauss6", "gauss8"):
        r = long_run(method, 0.05, long_steps)
        longs.append(r)
        print(f"{method} {r['nsteps']} steps of {r['dt']} s: energy error first tenth "
              f"{r['max_energy_error_first_tenth']:.3e} J, last tenth "
              f"{r['max_energy_error_last_tenth']:.3e} J; p_theta drift "
              f"{r['p_theta_drift']:.2e}; {r['wall_s']:.1f} s", flush=True)
    if args.json:
        args.json.write_text(json.dumps(
            {"t_end": t_end, "points": points, "at_energy_error": table, "long_runs": longs,
             "python": platform.python_version(), "command": " ".join(sys.argv)}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
