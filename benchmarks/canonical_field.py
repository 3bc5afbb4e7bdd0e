"""Cost of one evaluation of the canonical field (q, p) of the symplectic methods.

Usage (from the repository root)::

    .venv/bin/python benchmarks/canonical_field.py

The seed's pendulum (vertical axis, perpendicular joints): ``model.canonical.rhs``
(built from the general equations) against ``rhs_vertical`` (from the specialised
ones, which ``canonical_system`` picks for this geometry), each called 2e6 times in a
compiled loop on a moving state; CPU ns per call, the minimum of 5 rounds, the two
interleaved.
"""

from __future__ import annotations

import time

import numba as nb
import numpy as np

from spatial_pendulum.io.cases import paper_config
from spatial_pendulum.model import canonical
from spatial_pendulum.model.compiled import Model

CALLS = 2_000_000


@nb.njit
def _loop(field, x, p, n):  # pragma: no cover - compiled
    out = np.empty(4)
    acc = 0.0
    for _ in range(n):
        x[1] += 1e-9
        field(0.0, x, p, out)
        acc += out[3]
    return acc


def main() -> None:
    p = Model(paper_config("full").params).p
    x0 = np.array([0.0, 1.0, 0.2, 0.3])
    fields = {"general": canonical.rhs, "vertical": canonical.rhs_vertical}
    best = dict.fromkeys(fields, float("inf"))
    for f in fields.values():
        _loop(f, x0.copy(), p, 10)  # compile
    for _ in range(5):
        for name, f in fields.items():
            t = time.process_time()
            _loop(f, x0.copy(), p, CALLS)
            best[name] = min(best[name], (time.process_time() - t) / CALLS * 1e9)
    for name, ns in best.items():
        print(f"canonical field from the {name} equations: {ns:.1f} ns a call")
    print(f"ratio general / vertical: {best['general'] / best['vertical']:.2f}")


if __name__ == "__main__":
    main()
