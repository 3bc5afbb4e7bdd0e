"""The fit of ``identify`` (tangent sensitivities) against the hand-written baseline.

Same record (tests/data/identify_furuta.csv, MuJoCo with noise), same model and
initial guess (tests/data/identify_furuta.toml), same fitted numbers (body2.mass,
body2.com, joints.b1, joints.b2 and the four initial values), same solver (DOP853,
rtol = atol = 1e-10), in one run:

* ``identify``: ``least_squares`` (trf) with the Jacobian of the forward
  sensitivities, integrated with the run;
* the baseline a user writes: ``least_squares`` (trf, its defaults: the 2-point
  finite-difference Jacobian) over residuals that call ``simulate`` once per
  evaluation, so that every Jacobian costs k more whole runs.

Wall time, after one warm-up of each (compilation), the best of REPEAT; the
evaluations of the residuals and of the Jacobian, the runs and the final cost of
each; and a degenerate case (masses that enter only as their ratio): the
baseline's standard errors from its own Jacobian against identify's verdict. Prints
one JSON line::

    NUMBA_NUM_THREADS=1 .venv/bin/python benchmarks/identify.py
"""

from __future__ import annotations

import json
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from spatial_pendulum.analysis.identify import identify, read_record
from spatial_pendulum.io.config import load_config
from spatial_pendulum.model.compiled import Model
from spatial_pendulum.model.params import PendulumParams
from spatial_pendulum.simulation.simulate import simulate

ROOT = Path(__file__).resolve().parents[1]
RECORD = ROOT / "tests" / "data" / "identify_furuta.csv"
CONFIG = ROOT / "tests" / "data" / "identify_furuta.toml"
FIT = ["body2.mass", "body2.com", "joints.b1", "joints.b2"]
STATE = ("theta", "phi", "theta_dot", "phi_dot")
TOL = 1e-10
REPEAT = 3


def baseline(cfg, record):
    """The hand-written fit: residuals from whole runs, scipy's default Jacobian."""
    model = cfg.model()
    data = np.column_stack([record.channels[s] for s in STATE])
    t = record.t
    runs = [0]

    def build(x):
        b2 = replace(model.params.body2, mass=x[0], com=x[1])
        params = replace(model.params, body2=b2)
        friction = replace(model.forces.friction, b1=x[2], b2=x[3])
        return Model(params, replace(model.forces, friction=friction)), x[4:]

    def residuals(x):
        runs[0] += 1
        try:
            m, y0 = build(x)
        except ValueError:  # a refused parameter set
            return np.full(data.size, np.nan)
        tr = simulate(m, y0, t[-1], t_eval=t, rtol=TOL, atol=TOL)
        if tr.y.shape != data.shape:
            return np.full(data.size, np.nan)
        return (tr.y - data).ravel()

    x0 = np.array([model.params.body2.mass, model.params.body2.com,
                   model.forces.friction.b1, model.forces.friction.b2,
                   *(record.channels[s][0] for s in STATE)])
    result = least_squares(residuals, x0, method="trf")
    return result, runs[0]


def _naive_se(result) -> list[float]:
    """The standard errors s^2 (J^T J)^-1 from the baseline's own Jacobian."""
    J, r = result.jac, result.fun
    s2 = float(r @ r) / (J.shape[0] - J.shape[1])
    cov = s2 * np.linalg.pinv(J.T @ J)
    return [float(v) for v in np.sqrt(np.abs(np.diag(cov)))]


def degenerate() -> dict:
    """Point masses without friction (the masses enter only as their ratio): the
    baseline's covariance from its finite-difference Jacobian against identify's
    verdict, same record (the package's run of the truth plus noise 1e-3, seed 5)."""
    truth = PendulumParams.point_masses(mass1=0.1, length1=0.1, mass2=0.03, length2=0.12)
    tr = simulate(truth, [0.0, 1.0, 2.0, 0.0], 2.0, output_dt=0.02)
    rng = np.random.default_rng(5)
    data = tr.y + rng.normal(0.0, 1e-3, tr.y.shape)
    record = {"t": tr.t, **{s: data[:, i] for i, s in enumerate(STATE)}}
    guess = PendulumParams.point_masses(mass1=0.12, length1=0.1, mass2=0.025, length2=0.12)

    def residuals(x):
        try:
            p = PendulumParams.point_masses(mass1=x[0], length1=0.1, mass2=x[1],
                                            length2=0.12)
        except ValueError:
            return np.full(data[1:].size, np.nan)
        run = simulate(p, data[0], tr.t[-1], t_eval=tr.t, rtol=TOL, atol=TOL)
        return (run.y - data)[1:].ravel()

    base = least_squares(residuals, [0.12, 0.025], method="trf")
    res = identify(guess, record, ["body1.mass", "body2.mass"])
    return {"baseline_values": [float(v) for v in base.x], "baseline_se": _naive_se(base),
            "identify_determined": list(res.determined),
            "identify_singular_values": [float(v) for v in res.singular_values],
            "identify_values": [float(v) for v in res.values]}


def main() -> None:
    cfg = load_config(CONFIG)
    record = read_record(RECORD)
    identify(cfg, RECORD, FIT, fit_initial=True, max_evaluations=1)  # compiles
    simulate(cfg.model(), cfg.y0, 0.1)
    best_id, best_base = np.inf, np.inf
    for _ in range(REPEAT):
        t0 = time.perf_counter()
        res = identify(cfg, RECORD, FIT, fit_initial=True)
        best_id = min(best_id, time.perf_counter() - t0)
        t0 = time.perf_counter()
        base, runs = baseline(cfg, record)
        best_base = min(best_base, time.perf_counter() - t0)
    out = {
        "identify_s": round(best_id, 3), "baseline_s": round(best_base, 3),
        "ratio": round(best_base / best_id, 2),
        "identify": {"nfev": res.evaluations, "njev": res.jacobians,
                     "field_evaluations": res.field_evaluations,
                     "cost": round(0.5 * res.residual_std ** 2 * (res.residuals - len(res.names)),
                                   12),
                     "values": [float(v) for v in res.values[:4]]},
        "identify_se": [float(v) for v in res.standard_errors[:4]],
        "baseline_se": _naive_se(base)[:4],
        "degenerate": degenerate(),
        "baseline": {"nfev": int(base.nfev), "njev": int(base.njev or 0), "runs": runs,
                     "cost": round(float(base.cost), 12),
                     "values": [float(v) for v in base.x[:4]],
                     "status": int(base.status)},
    }
    print(json.dumps(out))


if __name__ == "__main__":
    main()
