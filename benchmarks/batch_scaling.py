"""Quick scaling check of ``simulate_batch`` (issue 13): 1 against 2 threads.

RK4 (fixed steps) and DOP853 (each trajectory its own steps) on the seed case with
spread initial angles, best of a few rounds, in one process; DOP853 also against
serial ``simulate`` per trajectory. Wall times on a shared machine are noisy: read
the ratios. ``benchmarks/batch.py`` is the full comparison (C, numpy, JAX).
Usage::

    .venv/bin/python benchmarks/batch_scaling.py [--n 2000] [--steps 2000] [--rounds 3]
"""

from __future__ import annotations

import argparse
import json
import time

import numba
import numpy as np

import spatial_pendulum as sp


def best(fn, rounds: int) -> float:
    out = []
    for _ in range(rounds):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return min(out)


def main(argv: list[str] | None = None) -> dict[str, float]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=2000)
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--dop-n", type=int, default=200)
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args(argv)
    p = sp.PendulumParams.uniform_rods(mass1=1, length1=1, mass2=1, length2=1)
    y0 = np.zeros((args.n, 4))
    y0[:, 1] = np.linspace(0.1, 3.0, args.n)
    h = 2.0**-13
    t_end = args.steps * h
    cores = numba.config.NUMBA_NUM_THREADS  # type: ignore[attr-defined]

    def rk4(w: int) -> None:
        sp.simulate_batch(p, y0, t_end, method="rk4", dt=h, t_eval=[t_end], workers=w)

    rk4(1)  # compile / load
    r1, r2 = best(lambda: rk4(1), args.rounds), best(lambda: rk4(cores), args.rounds)
    yd = y0[:: max(1, args.n // args.dop_n)][: args.dop_n]

    def dop(w: int) -> None:
        sp.simulate_batch(p, yd, 10.0, method="dop853", t_eval=[10.0], workers=w)

    dop(1)
    d1, d2 = best(lambda: dop(1), args.rounds), best(lambda: dop(cores), args.rounds)
    sp.simulate(p, yd[0], 10.0, t_eval=[10.0])  # compile / load
    ds = best(lambda: [sp.simulate(p, y, 10.0, t_eval=[10.0]) for y in yd], args.rounds)
    out = {
        "rk4_traj_steps_per_s_1": args.n * args.steps / r1,
        "rk4_traj_steps_per_s_2": args.n * args.steps / r2,
        "rk4_speedup": r1 / r2,
        # serial cost per trajectory / (batch wall per trajectory x cores)
        "dop853_batch_vs_serial_per_traj_x_cores": (ds / d2) / cores,
        "dop853_speedup": d1 / d2,
        "threads": cores,
    }
    print(f"rk4 {args.n} x {args.steps}: {out['rk4_traj_steps_per_s_1'] / 1e6:.1f} M traj-steps/s "
          f"on 1 thread, {out['rk4_traj_steps_per_s_2'] / 1e6:.1f} on {cores}: "
          f"{out['rk4_speedup']:.2f}x")
    print(f"dop853 {len(yd)} x 10 s: batch on {cores} threads {d2:.3f} s, 1 thread {d1:.3f} s "
          f"({out['dop853_speedup']:.2f}x), serial simulate {ds:.3f} s: efficiency "
          f"{out['dop853_batch_vs_serial_per_traj_x_cores']:.2f} of serial cost x cores")
    print(json.dumps(out))
    return out


if __name__ == "__main__":
    main()
