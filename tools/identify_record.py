"""Write the reference record of tests/test_identify.py, made with MuJoCo.

    .venv/bin/python tools/identify_record.py [--check]

A lab Furuta pendulum (the uniform rods of examples/furuta_qube_servo2.toml) with
viscous friction on both joints, MuJoCo's own joint ``damping``
(spatial_pendulum.validate.build_mjcf), released with the pendulum 1 rad from
hanging while the arm turns at 2 rad/s, sampled every 0.02 s for 3 s (MuJoCo's RK4
at 1e-4 s), and Gaussian noise of standard deviation NOISE (seed SEED) added to
every channel: tests/data/identify_furuta.csv (t, theta, phi, theta_dot, phi_dot,
7 significant digits: rounding 5e-7 relative, far below the noise) and the truth
beside it, tests/data/identify_furuta_truth.json. ``--check`` compares instead of
writing (the numbers to within a tenth of the noise: another MuJoCo version may
change the last bits). tests/data/identify_furuta.toml is the initial guess.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from spatial_pendulum.model.forces import Forces, Friction
from spatial_pendulum.model.params import PendulumParams
from spatial_pendulum.validate.compare import simulate_mujoco
from spatial_pendulum.validate.mjcf import build_mjcf

DATA = Path(__file__).resolve().parents[1] / "tests" / "data"
RECORD = DATA / "identify_furuta.csv"
TRUTH = DATA / "identify_furuta_truth.json"
NOISE = 1e-3  # rad and rad/s, every channel
SEED = 24
Y0 = (0.0, 1.0, 2.0, 0.0)
DT, T_END, TIMESTEP = 0.02, 3.0, 1e-4
COLUMNS = ("t", "theta", "phi", "theta_dot", "phi_dot")


def truth() -> tuple[PendulumParams, Friction]:
    return (PendulumParams.uniform_rods(mass1=0.095, length1=0.085, mass2=0.024, length2=0.129),
            Friction(b1=2.1e-4, b2=3.0e-5))


def record() -> np.ndarray:
    """The rows (t, theta, phi, theta_dot, phi_dot) of the noisy MuJoCo run."""
    params, friction = truth()
    t = np.arange(round(T_END / DT) + 1) * DT
    run = simulate_mujoco(build_mjcf(params, forces=Forces(friction=friction),
                                     timestep=TIMESTEP), Y0, t)
    rng = np.random.default_rng(SEED)
    return np.column_stack([run.t, run.y + rng.normal(0.0, NOISE, run.y.shape)])


def truth_json() -> dict:
    params, friction = truth()
    return {"body2.mass": params.body2.mass, "body2.com": params.body2.com,
            "joints.b1": friction.b1, "joints.b2": friction.b2,
            "initial": dict(zip(COLUMNS[1:], Y0, strict=True)),
            "noise": NOISE, "seed": SEED, "mujoco_timestep": TIMESTEP}


def main(argv: list[str]) -> int:
    rows = record()
    if "--check" in argv:
        kept = np.loadtxt(RECORD, delimiter=",", skiprows=1)
        diff = float(np.max(np.abs(kept - rows)))
        print(f"largest difference from {RECORD.name}: {diff:.3g}")
        return 0 if diff < NOISE / 10 else 1
    np.savetxt(RECORD, rows, delimiter=",", header=",".join(COLUMNS), comments="",
               fmt="%.7g")
    TRUTH.write_text(json.dumps(truth_json(), indent=2) + "\n")
    print(f"wrote {RECORD} ({RECORD.stat().st_size} bytes) and {TRUTH}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
