"""The planned swing-up against the energy law (issue 24, docs/swing_plan.md).

Rigs: the QUBE-Servo 2's geometry as uniform rods, then ``--rigs`` random
uniform-rod rigs (seeded; masses 0.02 to 0.3 kg and lengths 0.05 to 0.3 m of the
arm, 0.01 to 0.1 kg and 0.08 to 0.4 m of the link), each with the torque limit
``factor`` x the pendulum's reaction on the arm, max(M12 / M22, 1) m2 g xi2, for
each of ``--factors``, and the arm travel ``--travel`` rad; light viscous friction.

* the energy law: ``control.swing_up`` with the package's defaults (the gains of
  ``swing_up_gains`` from the rig and its travel, switch at 20 degrees, the LQR of
  ``default_q(travel)`` and r = 1 / limit^2) from (0, 0.1, 0, 0) (it needs the link
  off the hanging rest) over
  ``--t-end`` s; it succeeds where it ends upright with abs(theta) within the travel;
* the planner: ``swing_plan.plan_swing_up`` (minimum time, the horizons 2, 4, 8 s
  in turn until one is feasible) then ``track`` for 2 s past the plan, from rest
  hanging; it succeeds where ``PlannedSwingUp.success``.

Per rig and factor: time to upright, max abs(theta), max abs(u) / limit, compute
time (the planner's: every IPOPT solve tried and the tracking run; the energy law's:
its run, after a warm-up run that compiles). Prints one JSON line a case, then a
summary line.

    PYTHONPATH=src .venv/bin/python benchmarks/swing_plan.py [--rigs 5] [--factors 5 3 2 1.5 1]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from spatial_pendulum.analysis import control as C
from spatial_pendulum.analysis import swing_plan as SP
from spatial_pendulum.errors import ParameterError, RunFailed
from spatial_pendulum.model import _equations as _eq
from spatial_pendulum.model import forces as F
from spatial_pendulum.model.compiled import Model
from spatial_pendulum.model.params import PendulumParams

FRICTION = F.Friction(b1=1e-5, b2=1e-6)
HORIZONS = (2.0, 4.0, 8.0)


def rigs(n: int, seed: int = 24) -> list[tuple[str, PendulumParams]]:
    out = [("qube", PendulumParams.uniform_rods(mass1=0.095, length1=0.085, mass2=0.024,
                                                length2=0.129))]
    rng = np.random.default_rng(seed)
    for i in range(n):
        m1, l1, m2, l2 = rng.uniform([0.02, 0.05, 0.01, 0.08], [0.3, 0.3, 0.1, 0.4])
        out.append((f"random{i}", PendulumParams.uniform_rods(
            mass1=float(m1), length1=float(l1), mass2=float(m2), length2=float(l2))))
    return out


def reaction(model: Model) -> float:
    _, m12, m22 = _eq.mass_matrix(0.0, model.p)
    b2 = model.params.body2
    return b2.mass * model.params.g * b2.com * max(abs(m12) / m22, 1.0)


def energy_law(model: Model, limit: float, travel: float, t_end: float) -> dict:
    # the package's own defaults for the energy law: the LQR of default_q(travel) and
    # r = 1 / limit^2, the gains of swing_up_gains from the rig, the travel kept
    ctrl = C.lqr(C.plant(model), C.default_q(travel), 1.0 / limit**2)
    t0 = time.perf_counter()
    try:
        run = C.swing_up(ctrl, [0.0, 0.1, 0.0, 0.0], t_end, limit=limit, arm_travel=travel)
    except RunFailed as exc:
        return {"success": False, "why": str(exc)[:80], "compute_s": time.perf_counter() - t0}
    wall = time.perf_counter() - t0
    arm = float(np.max(np.abs(run.y[:, 0])))
    up = run.time_to_upright()
    return {"success": up is not None and arm <= travel, "time_to_upright": up,
            "max_arm": arm, "max_u_over_limit": run.max_torque / limit, "compute_s": wall}


def planner(model: Model, limit: float, travel: float) -> dict:
    t0 = time.perf_counter()
    for horizon in HORIZONS:
        try:
            plan = SP.plan_swing_up(model, limit, travel, horizon, objective="time")
            break
        except ParameterError:
            continue
    else:
        return {"success": False, "why": f"no plan within {HORIZONS[-1]} s",
                "compute_s": time.perf_counter() - t0}
    plan_s = time.perf_counter() - t0
    t1 = time.perf_counter()
    res = SP.track(model, plan, plan.horizon + 2.0)
    track_s = time.perf_counter() - t1
    wall = time.perf_counter() - t0
    return {"success": res.success, "time_to_upright": res.run.time_to_upright(),
            "max_arm": res.max_arm, "max_u_over_limit": res.run.max_torque / limit,
            "plan_horizon": plan.horizon, "intervals": plan.t.size - 1,
            "iterations": plan.iterations, "plan_s": plan_s, "track_s": track_s,
            "compute_s": wall}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rigs", type=int, default=5)
    ap.add_argument("--factors", type=float, nargs="+", default=[5.0, 3.0, 2.0, 1.5, 1.0])
    ap.add_argument("--travel", type=float, default=2.5)
    ap.add_argument("--t-end", type=float, default=10.0)
    args = ap.parse_args()
    warm = Model(rigs(0)[0][1], F.Forces(FRICTION))
    energy_law(warm, 3 * reaction(warm), args.travel, 1.0)  # compiles
    SP.track(warm, SP.plan_swing_up(warm, 3 * reaction(warm), args.travel, 2.0,
                                    intervals=40), 2.5)
    tally: dict[str, list[int]] = {}
    for name, params in rigs(args.rigs):
        model = Model(params, F.Forces(FRICTION))
        for factor in args.factors:
            limit = factor * reaction(model)
            e = energy_law(model, limit, args.travel, args.t_end)
            p = planner(model, limit, args.travel)
            print(json.dumps({"rig": name, "factor": factor, "limit": limit,
                              "energy": e, "planner": p}, default=float), flush=True)
            t = tally.setdefault(str(factor), [0, 0, 0])
            t[0] += int(e["success"])
            t[1] += int(p["success"])
            t[2] += 1
    print(json.dumps({"summary": {f: {"energy": a, "planner": b, "rigs": n}
                                  for f, (a, b, n) in tally.items()}}))


if __name__ == "__main__":
    main()
