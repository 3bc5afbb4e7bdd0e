"""The digital loop's real-time factor (issue 24): 10 s of a 500 Hz loop on the QUBE
preset (its motor, a 2048-count encoder, the rate filter, one sample of delay, the
dlqr gain, a disturbance at 0.5 s), simulated seconds per wall-clock second.

* ``simulate_digital``: the public function (the compiled loop), minimum of 5 runs
  after one warm-up run that compiles;
* the hand-written baseline in the same process: the same loop with Python per
  sample, each hold interval a call of the public ``simulate`` (RK4, the same
  substeps) with the held voltage as a constant ``[torque]``, over 2 s (its factor
  is per simulated second), and the largest difference of its states from the
  compiled loop's over those 2 s (the same arithmetic up to rounding);
* with ``--cli``: the whole ``spatial-pendulum control`` process on the preset with
  and without ``[control] sample_time`` (its disturbance run in the digital loop),
  wall time of each.

    PYTHONPATH=src .venv/bin/python benchmarks/digital_loop.py [--cli]

Prints one JSON line.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from spatial_pendulum.analysis import control as C
from spatial_pendulum.analysis import digital as D
from spatial_pendulum.io.config import load_config
from spatial_pendulum.model import forces as F
from spatial_pendulum.model.compiled import Model
from spatial_pendulum.simulation.simulate import simulate

ROOT = Path(__file__).resolve().parents[1]
QUBE = ROOT / "examples" / "furuta_qube_servo2.toml"
TS, COUNTS, DELAY, TAU = 0.002, 2048, 0.002, 0.005
T_END, T_BASELINE = 10.0, 2.0
KICK = (0.5, [0.0, 0.0, 0.0, 1.0])


def baseline(ctrl: D.DigitalLQR, model: Model, y0: np.ndarray, t_end: float,
             loop: D.DigitalLoop) -> np.ndarray:
    """The loop in Python: per sample the encoder, the filter, the law, the delay,
    then ``simulate`` over the hold with the voltage as a constant torque."""
    fr = model.forces
    q = loop.quantum
    K = ctrl.K[0]
    ref = ctrl.plant.equilibrium.y
    n = round(t_end / TS)
    x = np.array(y0, dtype=float)
    prev = v = None
    buf = [0.0] * loop.delay_samples
    states = [x.copy()]
    for k in range(n):
        if k == round(KICK[0] / TS):
            x = x + np.asarray(KICK[1])
            states[-1] = x.copy()
        m = q * np.floor(x[:2] / q + 0.5)
        if prev is None:
            prev, v = m, np.zeros(2)
        v = (TAU * v + (m - prev)) / (TAU + TS)
        prev = m
        e = np.array([math.remainder(m[0] - ref[0], 2 * math.pi),
                      math.remainder(m[1] - ref[1], 2 * math.pi), v[0] - ref[2], v[1] - ref[3]])
        u = float(np.clip(-(K[:4] @ e + K[4:] @ np.array(buf)), -10.0, 10.0))
        applied = buf[-1] if buf else u
        buf = [u, *buf[:-1]] if buf else buf
        held = Model(model.params, F.Forces(fr.friction, F.Torque.constant(applied),
                                            motor=fr.motor))
        traj = simulate(held, x, TS, method="rk4", dt=TS / loop.steps, output_dt=TS)
        x = np.array(traj.y[-1, :4])
        states.append(x.copy())
    return np.array(states)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cli", action="store_true", help="also time the control command")
    args = ap.parse_args()
    cfg = load_config(QUBE)
    model = cfg.model()
    plant = C.plant(model, "inverted")
    loop = D.DigitalLoop(TS, COUNTS, DELAY, TAU)
    ctrl = D.dlqr(plant, cfg.control["q"], cfg.control["r"], loop)
    y0 = plant.equilibrium.y

    def compiled(t_end: float) -> D.DigitalRun:
        return D.simulate_digital(ctrl, None, y0, t_end, loop, limit=10.0, disturbance=KICK)

    compiled(T_END)  # compiles (cached on disk after the first time)
    walls = []
    for _ in range(5):
        t0 = time.perf_counter()
        run = compiled(T_END)
        walls.append(time.perf_counter() - t0)
    fast = min(walls)
    t0 = time.perf_counter()
    slow = baseline(ctrl, model, y0, T_BASELINE, loop)
    slow_wall = time.perf_counter() - t0
    short = compiled(T_BASELINE).samples.y[:, :4]
    out = {
        "loop": {"sample_time": TS, "encoder_counts": COUNTS, "delay": DELAY,
                 "rate_filter": TAU, "substeps": loop.steps, "t_end": T_END},
        "simulate_digital_s": fast,
        "simulate_digital_realtime_factor": T_END / fast,
        "python_per_sample_s_per_simulated_s": slow_wall / T_BASELINE,
        "python_per_sample_realtime_factor": T_BASELINE / slow_wall,
        "speedup": (slow_wall / T_BASELINE) / (fast / T_END),
        "baseline_max_state_difference": float(np.max(np.abs(slow - short))),
        "final_state": [float(v) for v in run.samples.y[-1, :4]],
    }
    if args.cli:
        with tempfile.TemporaryDirectory() as tmp:
            digital = Path(tmp) / "digital.toml"
            digital.write_text(QUBE.read_text().replace(
                "disturbance = 1.0", f"disturbance = 1.0\nsample_time = {TS}\nencoder_counts = "
                f"{COUNTS}\ndelay = {DELAY}\nrate_filter = {TAU}"))
            env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
            for name, path in (("cli_continuous_s", QUBE), ("cli_digital_s", digital)):
                cmd = [sys.executable, "-m", "spatial_pendulum", "control", str(path), "--out",
                       str(Path(tmp) / name), "--quiet"]
                subprocess.run(cmd, check=True, env=env)  # warm: compiled, cached
                t0 = time.perf_counter()
                subprocess.run([*cmd, "--force"], check=True, env=env)
                out[name] = time.perf_counter() - t0
    print(json.dumps(out))


if __name__ == "__main__":
    main()
