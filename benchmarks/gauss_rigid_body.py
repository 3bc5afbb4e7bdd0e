"""Energy of Euler's free rigid body under the Gauss-Legendre methods over 1e5 steps.

Usage (from the repository root)::

    .venv/bin/python benchmarks/gauss_rigid_body.py            # dt = 0.1 and 0.01

m' = m x (I^-1 m), inertias (2, 1, 2/3), m0 = (cos 1.1, 0, sin 1.1): the energy
sum m_i^2 / I_i is a quadratic invariant, which a symplectic Runge-Kutta method
keeps to rounding. Printed: the largest relative energy error over each run (1e5
steps, 1001 samples) for gauss4, gauss6 and gauss8. It measures what the Gauss
kernel's iteration leaves of that conservation (``integrate/gauss.py``,
``LAST_CORRECTION``; docs/benchmarks.md). To compare with an older kernel, run the
same file with ``PYTHONPATH=<that checkout>/src``.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

import spatial_pendulum.integrate as I
from spatial_pendulum.integrate.signatures import JAC_SIGNATURE, RHS_SIGNATURE

INERTIA = np.array([2.0, 1.0, 2.0 / 3.0])
M0 = np.array([math.cos(1.1), 0.0, math.sin(1.1)])
STEPS = 100_000


@nb.njit(RHS_SIGNATURE)
def rigid_body(t, m, p, out):  # pragma: no cover - compiled
    w0, w1, w2 = m[0] / p[0], m[1] / p[1], m[2] / p[2]
    out[0] = m[1] * w2 - m[2] * w1
    out[1] = m[2] * w0 - m[0] * w2
    out[2] = m[0] * w1 - m[1] * w0


@nb.njit(JAC_SIGNATURE)
def rigid_body_jac(t, m, p, out):  # pragma: no cover - compiled
    a, b, c = 1 / p[0], 1 / p[1], 1 / p[2]
    out[0, 0] = 0.0
    out[0, 1] = m[2] * (c - b)
    out[0, 2] = m[1] * (c - b)
    out[1, 0] = m[2] * (a - c)
    out[1, 1] = 0.0
    out[1, 2] = m[0] * (a - c)
    out[2, 0] = m[1] * (b - a)
    out[2, 1] = m[0] * (b - a)
    out[2, 2] = 0.0


def main() -> None:
    system = I.System(rigid_body, 3, INERTIA, jac=rigid_body_jac, name="rigid body")
    for dt in (0.1, 0.01):
        t_end = STEPS * dt
        grid = np.linspace(0.0, t_end, 1001)
        row = []
        for cls in (I.Gauss4, I.Gauss6, I.Gauss8):
            sol = I.solve(system, cls(dt=dt), M0, t_end, saveat=grid)
            energy = (sol.y**2 / INERTIA).sum(axis=1)
            row.append(f"{cls.__name__.lower()} {np.max(np.abs(energy / energy[0] - 1)):.1e}")
        print(f"dt = {dt}: {STEPS} steps, largest relative energy error: " + ", ".join(row))


if __name__ == "__main__":
    main()
