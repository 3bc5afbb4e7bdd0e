"""Forced ``simulate_batch`` against a loop of ``simulate`` calls (issue 24).

The QUBE-Servo 2 rig (``examples/furuta_qube_servo2.toml``) balanced by a state
feedback law with its amplifier's limit, a grid of gains, each run once through
``simulate`` (the hand-written baseline: one call per gain) and once through
``simulate_batch(forces=[...])``, in the same process, for RK4 and DOP853. The
batch's final states are checked equal to the loop's to the bit; the figure is the
ratio of the loop's wall time to the batch's, on one thread and on all (best of a
few rounds; wall times on a shared machine are noisy: read the ratios). Usage::

    .venv/bin/python benchmarks/batch_forced.py [--n 256] [--t-end 2] [--rounds 3]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numba
import numpy as np

import spatial_pendulum as sp
from spatial_pendulum.io.config import load_config
from spatial_pendulum.model.forces import Forces, Torque

ROOT = Path(__file__).resolve().parents[1]


def best(fn, rounds: int) -> float:
    out = []
    for _ in range(rounds):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return min(out)


def main(argv: list[str] | None = None) -> dict[str, float]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=256, help="gains (trajectories)")
    ap.add_argument("--t-end", type=float, default=2.0)
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args(argv)
    cfg = load_config(ROOT / "examples" / "furuta_qube_servo2.toml")
    base = cfg.forces
    assert base is not None
    k1 = np.linspace(0.3, 1.2, args.n)  # the gain on the link's angle [N m/rad]
    forces = [Forces(base.friction,
                     Torque.state_feedback([-0.05, float(k), -0.0274, 0.056],
                                           [0.0, np.pi, 0.0, 0.0], limit=base.torque1.limit))
              for k in k1]
    y0 = np.array(cfg.y0)
    cores = int(numba.config.NUMBA_NUM_THREADS)  # type: ignore[attr-defined]
    out: dict[str, float] = {"n": args.n, "t_end": args.t_end, "cores": cores}
    for method, opts in (("rk4", {"dt": 1e-3}), ("dop853", {"rtol": 1e-10, "atol": 1e-10})):
        kw = {"method": method, "output_dt": 0.01, **opts}

        def loop(kw: dict = kw) -> list:
            return [sp.simulate(cfg.params, y0, args.t_end, forces=f, **kw) for f in forces]

        def batch(workers: int, kw: dict = kw):
            return sp.simulate_batch(cfg.params, y0, args.t_end, forces=forces,
                                     workers=workers, **kw)

        runs, ds = loop(), batch(1)  # compile / load, and the bits
        for i, run in enumerate(runs):
            final = [ds[k].values[i, -1] for k in ("theta", "phi", "theta_dot", "phi_dot")]
            assert np.array_equal(final, run.y[-1]), (method, i)
            assert np.array_equal(ds.torque_theta.values[i], run.torque[:, 0]), (method, i)
        t_loop = best(loop, args.rounds)
        t1 = best(lambda: batch(1), args.rounds)
        tn = best(lambda: batch(cores), args.rounds)
        out |= {f"{method}_loop_s": t_loop, f"{method}_batch_1_s": t1,
                f"{method}_batch_{cores}_s": tn, f"{method}_ratio_1": t_loop / t1,
                f"{method}_ratio_{cores}": t_loop / tn}
        print(f"{method}: {args.n} runs x {args.t_end:g} s: loop of simulate {t_loop:.3f} s; "
              f"simulate_batch 1 thread {t1:.3f} s ({t_loop / t1:.2f}x), {cores} threads "
              f"{tn:.3f} s ({t_loop / tn:.2f}x); final states and torques equal to the bit")
    print(json.dumps(out))
    return out


if __name__ == "__main__":
    main()
