"""The swing-up on four rigs with the default gains (issue 24, docs/control.md):
time to upright, the arm's largest excursion, the torque, the energy reached and
each run's wall time, travel 2.5 rad, DOP853 at rtol = atol = 1e-10 (the swing-up's
default), 10 s sampled every 1 ms.

    PYTHONPATH=src python benchmarks/swing_up.py

The rigs are those of tests/test_swing_up.py (written again here: a benchmark
imports no test)."""

from __future__ import annotations

import time
from pathlib import Path

from spatial_pendulum.analysis import control as C
from spatial_pendulum.io.config import load_config
from spatial_pendulum.model import forces as F
from spatial_pendulum.model.compiled import Model
from spatial_pendulum.model.params import Body1, Body2, PendulumParams

TRAVEL = 2.5
QUBE = Path(__file__).resolve().parents[1] / "examples" / "furuta_qube_servo2.toml"


def rigs():
    cfg = load_config(QUBE)
    motor = cfg.forces.motor  # driven by a torque: the stall torque, the back EMF as b1
    yield ("QUBE-Servo 2 (the example's motor as a torque)", cfg.params,
           F.Friction(b1=motor.damping), motor.torque_limit)
    yield ("larger, heavier, 1 N m", PendulumParams.uniform_rods(
        mass1=0.4, length1=0.25, mass2=0.2, length2=0.4), F.Friction(b1=5e-3), 1.0)
    m1, L1, m2, L2, r = 0.15, 0.3, 0.08, 0.12, 0.008
    jy = m2 * (3 * r**2 + L2**2) / 12
    yield ("unequal: long arm, short cylinder (full rigid bodies), 0.4 N m",
           PendulumParams(Body1(m1, L1, 0.4 * L1, m1 * L1**2 / 12 + 2e-5),
                          Body2(m2, L2, 0.55 * L2, (m2 * r**2 / 2, jy, jy))),
           F.Friction(b1=1e-3, b2=2e-5), 0.4)
    yield ("arm shorter than a long heavy pendulum, 1.5 N m", PendulumParams.uniform_rods(
        mass1=0.2, length1=0.15, mass2=0.3, length2=0.5), F.Friction(b1=2e-3), 1.5)


def main() -> None:
    print("| rig | limit [N m] | time to upright [s] | in the cone at [s] | max abs(theta) "
          "[rad] | max abs(u) [N m] | energy reached | wall [s] |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for name, params, friction, limit in rigs():
        model = Model(params, F.Forces(friction))
        ctrl = C.lqr(C.plant(model, "inverted"), C.default_q(TRAVEL), 1.0 / limit**2)
        C.swing_up(ctrl, [0.0, 0.05, 0.0, 0.0], 0.1, limit=limit, arm_travel=TRAVEL)  # compile
        t0 = time.perf_counter()
        run = C.swing_up(ctrl, [0.0, 0.05, 0.0, 0.0], 10.0, limit=limit, arm_travel=TRAVEL)
        wall = time.perf_counter() - t0
        out = C.swing_up_outcome(run, model, limit=limit, arm_travel=TRAVEL)
        t_up = "-" if out.time_to_upright is None else f"{out.time_to_upright:.3f}"
        cone = "-" if run.switch_time is None else f"{run.switch_time:.3f}"
        print(f"| {name} | {limit:g} | {t_up} | {cone} | "
              f"{out.max_abs_theta:.3f} | {out.max_torque:.3g} | {out.energy_fraction:.3f} | "
              f"{wall:.2f} |")


if __name__ == "__main__":
    main()
