"""Benchmark of spatial_pendulum.orbits: the cost of one periodic orbit and of the
normal-mode families.

Usage (from the repository root)::

    .venv/bin/python benchmarks/orbits.py               # about 30 s
    .venv/bin/python benchmarks/orbits.py --quick       # smoke run (figures not meaningful)
    .venv/bin/python benchmarks/orbits.py --json PATH   # default benchmarks/build/orbits.json

Measured:

1. ``shooting``: the CPU time of ``periodic_orbit`` (single shooting, the unfolding,
   DOP853 at 1e-13 on the compiled tangent dynamics) from a guess 1e-4 off a known
   orbit of the plane double pendulum with rods (tilt 90 deg; in-phase family at
   3 J, anti-phase at 12 J), against the baseline a user writes by hand (the
   issue's "150 lines of shooting"): Newton at fixed energy on scipy's DOP853 at
   rtol 1e-12 of the 20 variational equations, the field and Jacobian from
   ``Model.acceleration`` and ``Model.jacobian``, a least-squares step on the
   bordered matrix. Both reach the same orbit (periods compared). Figure: the ratio
   baseline / package.
2. ``families``: the wall time of ``normal_mode_families(model, 20.0)`` for the
   same pendulum, per orbit of the two families.

Every figure is the minimum over the rounds (the machine is shared); all repeats
are in the JSON.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

from spatial_pendulum.analysis.linear import linearize
from spatial_pendulum.io.cases import PRESETS
from spatial_pendulum.orbits import (
    Energy,
    continue_energy,
    normal_mode_families,
    normal_mode_guess,
    orbit_at_energy,
    periodic_orbit,
)

ROOT = Path(__file__).resolve().parents[1]


def _baseline(model, y0, T, level, tol=1e-10, max_iter=20):
    """Single shooting by hand on scipy: unknowns (y0, T), equations phi_T(y0) - y0,
    H(y0) = level, phase f(y_ref) . (y0 - y_ref) = 0 (least squares: 6 x 5)."""
    energy = Energy.of_model(model)

    def variational(_t, x):
        y = x[:4]
        Q = x[4:].reshape(4, 4)
        return np.concatenate([model.acceleration(y), (model.jacobian(y) @ Q).ravel()])

    y_ref = y0.copy()
    f_ref = model.acceleration(y_ref)
    for it in range(1, max_iter + 1):
        sol = solve_ivp(variational, (0.0, T), np.concatenate([y0, np.eye(4).ravel()]),
                        method="DOP853", rtol=1e-12, atol=1e-12)
        end = sol.y[:4, -1]
        Phi = sol.y[4:, -1].reshape(4, 4)
        r = np.concatenate([end - y0, [energy.value(y0) - level, f_ref @ (y0 - y_ref)]])
        if np.abs(r[:4]).max() < tol:
            return T, it
        J = np.zeros((6, 5))
        J[:4, :4] = Phi - np.eye(4)
        J[:4, 4] = model.acceleration(end)
        J[4, :4] = energy.gradient(y0)
        J[5, :4] = f_ref
        step = np.linalg.lstsq(J, -r, rcond=None)[0]
        y0 = y0 + step[:4]
        T = T + step[4]
    raise RuntimeError("the baseline did not converge")


def _cpu(fn, rounds):
    times = []
    out = None
    for _ in range(rounds):
        t = time.process_time()
        out = fn()
        times.append(time.process_time() - t)
    return min(times), times, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--json", type=Path, default=ROOT / "benchmarks" / "build" / "orbits.json")
    args = ap.parse_args()
    rounds = 1 if args.quick else 5
    model = PRESETS["double-physical"].config().model()
    energy = Energy.of_model(model)
    system = model.system()
    ref = linearize(model).equilibrium.potential
    results: dict[str, object] = {"rounds": rounds}
    shooting = {}
    for mode, dE in ((0, 3.0), (1, 12.0)):
        y0, T0 = normal_mode_guess(model, mode, 0.1)
        start = periodic_orbit(system, y0, T0, energy=energy)
        fam = continue_energy(system, start, energy=energy, energy_max=ref + dE)
        orbit = orbit_at_energy(system, fam, ref + dE, energy=energy)
        guess = np.array(orbit.state) + 1e-4
        level = float(orbit.energy)

        def package(guess=guess, orbit=orbit, level=level):
            return periodic_orbit(system, guess, orbit.period, energy=energy,
                                  energy_level=level)

        def baseline(guess=guess, orbit=orbit, level=level):
            return _baseline(model, guess.copy(), orbit.period, level)

        package()  # compiled once
        t_pkg, all_pkg, found = _cpu(package, rounds)
        t_base, all_base, (T_base, it_base) = _cpu(baseline, rounds)
        shooting[f"mode {mode} at {dE:g} J"] = {
            "package_s": t_pkg, "baseline_s": t_base, "ratio": t_base / t_pkg,
            "package_iterations": found.iterations, "baseline_iterations": it_base,
            "period_difference": abs(found.period - T_base),
            "package_all_s": all_pkg, "baseline_all_s": all_base}
        print(f"shooting mode {mode} at {dE:g} J: package {t_pkg * 1e3:.1f} ms "
              f"({found.iterations} it), scipy by hand {t_base * 1e3:.1f} ms "
              f"({it_base} it), ratio {t_base / t_pkg:.1f}, periods differ by "
              f"{abs(found.period - T_base):.1e} s")
    results["shooting"] = shooting
    e_max = 2.0 if args.quick else 20.0
    walls = []
    count = 0
    for _ in range(1 if args.quick else 3):
        t = time.perf_counter()
        families = normal_mode_families(model, e_max)
        walls.append(time.perf_counter() - t)
        count = sum(len(f.orbits) for f in families)
    results["families"] = {"energy_max": e_max, "orbits": count, "wall_s": min(walls),
                           "ms_per_orbit": 1e3 * min(walls) / count, "all_s": walls}
    print(f"normal_mode_families(model, {e_max:g}): {count} orbits in {min(walls):.2f} s "
          f"({1e3 * min(walls) / count:.1f} ms per orbit, bifurcations located included)")
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(results, indent=2) + "\n")
    assert math.isfinite(min(walls))


if __name__ == "__main__":
    main()
