"""simulate_batch's RK4 fast path (``model/_lanes.py``) against the C baseline of
``benchmarks/batch.py`` and against its own address path, 1 and 2 threads, rounds
interleaved; a quick companion of ``batch.py`` (whose ``simulate_batch`` rows take
the fast path too).

Usage (from the repository root)::

    .venv/bin/python benchmarks/batch_fastpath.py [N_TRAJ [STEPS]]   # default 10^4 10^4
"""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import batch as bb  # benchmarks/batch.py, by path

from spatial_pendulum.simulation import batch as B


def main() -> int:
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 10_000
    steps = int(sys.argv[2]) if len(sys.argv) > 2 else 10_000
    rounds = 3
    print("load average at start", os.getloadavg())
    model = bb.seed_model()
    exes, _ = bb.build_c(model)
    y0 = bb.initial_states(n)
    p = np.asarray(model.p, dtype=np.float64)
    pbatch, _ = bb.per_trajectory_params(n)
    P = bb.params_matrix(pbatch)
    t_end = steps * bb.H
    work = n * steps
    tmp = Path(tempfile.mkdtemp(prefix="sp-fastpath-"))
    c = bb.CRun(exes["c"], y0, p, steps, tmp, "c")
    c_per = bb.CRun(exes["c"], y0, P, steps, tmp, "c_per")

    def sb(params: object) -> object:
        return lambda: bb.final_states(B.simulate_batch(params, y0, t_end, method="rk4",
                                                        dt=bb.H, output_dt=t_end))

    B.simulate_batch(model.params, y0[:300], 4 * bb.H, method="rk4", dt=bb.H,
                     output_dt=4 * bb.H)  # compiles (or loads the cache)
    cases = [("c", 2, lambda: c(2)), ("c", 1, lambda: c(1)),
             ("c_per_params", 2, lambda: c_per(2)),
             ("simulate_batch_soa", 2, sb(model.params)),
             ("simulate_batch_soa", 1, sb(model.params)),
             ("simulate_batch_soa_per_params", 2, sb(pbatch))]
    wall: dict[str, list[float]] = {}
    final: dict[str, np.ndarray] = {}
    before = B.PATHS.copy()
    for r in range(rounds):
        for name, threads, run in cases:
            key = f"{name}@{threads}"
            bb.set_threads(threads)
            w, _, y = bb.timed(run)  # type: ignore[arg-type]
            if isinstance(y, tuple):  # the C program timed its own loop
                w, _, y = y
            wall.setdefault(key, []).append(w)
            final[key] = y
            print(f"round {r + 1} {key:<34} {w:7.3f} s  {work / w / 1e6:7.1f} M traj-steps/s",
                  flush=True)
    print("paths taken:", dict(B.PATHS - before))
    bb.set_threads(2)
    plan = B.rk4_soa_plan
    B.rk4_soa_plan = lambda *a: (None, None)  # type: ignore[assignment]
    w, _, y = bb.timed(sb(model.params))  # type: ignore[arg-type]
    B.rk4_soa_plan = plan  # type: ignore[assignment]
    wall["simulate_batch_address@2"] = [w]
    final["simulate_batch_address@2"] = y
    rates = {k: work / min(v) for k, v in wall.items()}
    for k, v in rates.items():
        print(f"{k:<34} {v / 1e6:7.1f} M/s  ratio to c@2 {v / rates['c@2']:.3f}")
    print(f"scaling 1 -> 2 threads: soa "
          f"{rates['simulate_batch_soa@2'] / rates['simulate_batch_soa@1']:.2f}, "
          f"c {rates['c@2'] / rates['c@1']:.2f}")
    soa = final["simulate_batch_soa@2"]
    print("bits: soa == c", np.array_equal(soa, final["c@2"]),
          ", soa == address path", np.array_equal(soa, final["simulate_batch_address@2"]),
          ", soa per params == c per params",
          np.array_equal(final["simulate_batch_soa_per_params@2"], final["c_per_params@2"]))
    print("load average at end", os.getloadavg())
    return 0


if __name__ == "__main__":
    sys.exit(main())
