"""Measure the constant K of the drift bound of tests/test_properties.py.

    .venv/bin/python tools/measure_drift.py [SEED] [N]

Draws N random pendulums per invariant (default 200; both inertia models, rates
to 10 rad/s, spans 1 to 20 s, tol 1e-13 to 1e-10), runs DOP853 and prints the
largest and 99th percentile of drift / (tol S sqrt(N_steps)) for the energy
(any tilt) and p_theta (vertical axis), S the scales of the test file.
Measured 2026-12-16 (seed 5, N 200): energy max 0.327, p_theta max 0.418.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

import test_properties as T
from spatial_pendulum.errors import ParameterError
from spatial_pendulum.model.params import Body1, Body2, PendulumParams
from spatial_pendulum.simulation.simulate import simulate


def draw(rng: np.random.Generator, model: str, vertical: bool) -> PendulumParams:
    while True:
        m1, m2 = rng.uniform(0.1, 10, 2)
        l1, l2 = rng.uniform(0.1, 2, 2)
        com1, j1 = rng.uniform() * l1, rng.uniform() * m1 * l1**2 / 3
        com2 = rng.uniform(0.1, 1) * l2
        jx, jy = rng.uniform(0, 1, 2) * m2 * l2**2 / 3
        jz = abs(jx - jy) + rng.uniform() * (jx + jy - abs(jx - jy))
        try:
            return PendulumParams(Body1(m1, l1, com1, j1), Body2(m2, l2, com2, (jx, jy, jz)),
                                  g=rng.uniform(0, 20),
                                  tilt=0.0 if vertical else rng.uniform(0, math.pi),
                                  axis_angle=rng.uniform(0, math.pi), inertia_model=model)
        except ParameterError:
            pass


def main() -> None:
    seed = int(sys.argv[1]) if len(sys.argv) > 1 else 5
    n = int(sys.argv[2]) if len(sys.argv) > 2 else 200
    rng = np.random.default_rng(seed)
    r_e: list[float] = []
    r_p: list[float] = []
    for k in range(n):
        model = ("full", "paper")[k % 2]
        for vertical in (False, True):
            params = draw(rng, model, vertical)
            y0 = (*rng.uniform(-math.pi, math.pi, 2), *rng.uniform(-10, 10, 2))
            t_end = rng.uniform(1, 20)
            tol = 10.0 ** rng.integers(-13, -9)
            tr = simulate(params, y0, t_end, rtol=tol, atol=tol, output_dt=t_end / 200)
            sq = math.sqrt(tr.nsteps + 1)
            if vertical:
                r_p.append(tr.p_theta_drift / (tol * T.p_theta_scale(params, tr.y) * sq))
            else:
                r_e.append(tr.energy_drift / (tol * T.energy_scale(params, tr.y) * sq))
    print(f"energy: max {max(r_e):.3g} p99 {np.percentile(r_e, 99):.3g}; "
          f"p_theta: max {max(r_p):.3g} p99 {np.percentile(r_p, 99):.3g}")


if __name__ == "__main__":
    main()
