"""Cost per parameter set: ``ParamsBatch`` against ``PendulumParams`` (issue 13).

Both do the same checks (det M(phi) > 0 on 720 points of phi among them): the scalar
constructor in a Python loop per set, the batch in numpy and one compiled loop. The
scalar cost is measured on a sample of the sets (it is the same for every set), the
batch on all of them, in the same process, after a warm-up that loads the compiled
check from numba's cache. Usage::

    .venv/bin/python benchmarks/params_batch.py [--n 100000] [--scalar 300]
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

from spatial_pendulum.model.params import Body1, Body2, ParamsBatch, PendulumParams


def _fields(n: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
    L1 = rng.uniform(0.5, 1.5, n)
    L2 = rng.uniform(0.5, 1.5, n)
    m2 = rng.uniform(0.5, 2.0, n)
    j2 = m2 * L2 * L2 / 12.0
    return {"body1_mass": rng.uniform(0.5, 2.0, n), "body1_length": L1, "body1_com": L1 / 2,
            "body1_inertia_z": rng.uniform(0.01, 0.1, n), "body2_mass": m2,
            "body2_length": L2, "body2_com": L2 / 2,
            "body2_inertia": np.column_stack([np.zeros(n), j2, j2]),
            "tilt": rng.uniform(0.0, math.pi, n)}


def main(argv: list[str] | None = None) -> dict[str, float]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=100_000, help="parameter sets in the batch")
    ap.add_argument("--scalar", type=int, default=300, help="sets built one by one")
    args = ap.parse_args(argv)
    rng = np.random.default_rng(13)
    f = _fields(args.n, rng)
    ParamsBatch(**_fields(10, rng))  # warm-up: the compiled check, from numba's cache
    t0 = time.perf_counter()
    batch = ParamsBatch(**f)
    t_batch = (time.perf_counter() - t0) / args.n
    k = min(args.scalar, args.n)
    t0 = time.perf_counter()
    for i in range(k):
        PendulumParams(Body1(float(f["body1_mass"][i]), float(f["body1_length"][i]),
                             float(f["body1_com"][i]), float(f["body1_inertia_z"][i])),
                       Body2(float(f["body2_mass"][i]), float(f["body2_length"][i]),
                             float(f["body2_com"][i]), tuple(f["body2_inertia"][i].tolist())),
                       tilt=float(f["tilt"][i]))
    t_scalar = (time.perf_counter() - t0) / k
    assert len(batch) == args.n
    out = {"n": args.n, "scalar_us_per_set": t_scalar * 1e6,
           "batch_us_per_set": t_batch * 1e6, "speedup": t_scalar / t_batch}
    print(f"PendulumParams: {out['scalar_us_per_set']:.1f} us per set ({k} sets); "
          f"ParamsBatch: {out['batch_us_per_set']:.2f} us per set ({args.n} sets); "
          f"{out['speedup']:.0f}x")
    print(json.dumps(out))
    return out


if __name__ == "__main__":
    main()
