"""Peak memory of ``simulate_batch`` against its output (issue 13).

Each case runs in a fresh process (``python -c``) and reads its peak resident set
(``getrusage(RUSAGE_SELF).ru_maxrss``, printed by the child); the baseline is the
same process with the package imported, the kernels loaded and a 1-trajectory batch
run. The output of a batch is n * samples * 6 * 8 bytes (4 state components, energy
and p_theta, float64); the per-trajectory state of the kernels is a few hundred
bytes. Usage::

    .venv/bin/python benchmarks/batch_memory.py [--n 10000] [--samples 100 1000]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

CHILD = """
import numpy as np, spatial_pendulum as sp
p = sp.PendulumParams.uniform_rods(mass1=1, length1=1, mass2=1, length2=1)
sp.simulate_batch(p, [0.0, 1.0, 0.0, 0.0], 0.1, method="rk4", dt=0.01)
n, samples = {n}, {samples}
if n:
    y0 = np.zeros((n, 4)); y0[:, 1] = np.linspace(0.1, 3.0, n)
    ds = sp.simulate_batch(p, y0, 1.0, method="rk4", dt=1e-3, output_dt=1.0 / (samples - 1))
    assert ds.sizes["t"] == samples and int((ds.status != 0).sum()) == 0
import resource
print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
"""


def peak_mib(n: int, samples: int) -> float:
    """Peak RSS [MiB] of a fresh process running one batch (n = 0: the baseline)."""
    out = subprocess.run([sys.executable, "-c", CHILD.format(n=n, samples=samples)],
                         check=True, capture_output=True, text=True).stdout
    return int(out.split()[-1]) / 1024.0  # ru_maxrss: KiB on Linux


def main(argv: list[str] | None = None) -> list[dict[str, float]]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=10_000)
    ap.add_argument("--samples", type=int, nargs="+", default=[100, 1000])
    args = ap.parse_args(argv)
    base = peak_mib(0, 2)
    rows = []
    for s in sorted(args.samples):
        peak = peak_mib(args.n, s)
        output = args.n * s * 6 * 8 / 2**20
        rows.append({"n": args.n, "samples": s, "output_mib": output, "peak_mib": peak,
                     "baseline_mib": base, "excess_over_output_mib": peak - base - output})
        print(f"n = {args.n}, {s} samples: output {output:.1f} MiB, peak RSS {peak:.1f} MiB "
              f"(baseline {base:.1f} MiB, excess {peak - base - output:.1f} MiB)")
    print(json.dumps(rows))
    return rows


if __name__ == "__main__":
    main()
