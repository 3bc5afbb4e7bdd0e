"""Steps with samples and events, where the after-step routine works (issue 23).

CPU-time minima (ms) of 5 runs of 20 s of the seed's pendulum, after one warm-up run
that compiles. Run it on two trees in one session to compare them::

    PYTHONPATH=/tmp/base/src .venv/bin/python benchmarks/after_step.py
    .venv/bin/python benchmarks/after_step.py

Prints one JSON line: the package's path and ms per case.
"""

from __future__ import annotations

import json
import time

import numba as nb
import numpy as np

import spatial_pendulum as sp
from spatial_pendulum.integrate import EVENT_SIGNATURE, Event, Integrator, make_solver
from spatial_pendulum.io.cases import paper_config
from spatial_pendulum.model.compiled import Model

#: name: (method, options, output interval or None, with an event)
CASES = {
    "dop853_sampled": ("dop853", {"rtol": 1e-12, "atol": 1e-12}, 1e-3, False),
    "vern9_sampled": ("vern9", {"rtol": 1e-12, "atol": 1e-12}, 1e-3, False),
    "dop853_event": ("dop853", {"rtol": 1e-12, "atol": 1e-12}, None, True),
    "vern9_event": ("vern9", {"rtol": 1e-12, "atol": 1e-12}, None, True),
    "rk4_sampled": ("rk4", {"dt": 1e-4}, 2e-4, False),
    "rk4_event": ("rk4", {"dt": 1e-4}, None, True),
    "taylor_sampled": ("taylor", {"rtol": 1e-12, "atol": 1e-12}, 1e-3, False),
    "gauss6_sampled": ("gauss6", {"dt": 1e-2}, 1e-3, False),
}
T_END = 20.0


@nb.njit(EVENT_SIGNATURE)
def phi_zero(t: float, y: np.ndarray, p: np.ndarray) -> float:
    return y[1]


def run(model: Model, y0: np.ndarray, name: str) -> float:
    method, options, dt_out, event = CASES[name]
    if method == "gauss6":  # in canonical coordinates, as simulate runs it
        c0 = time.process_time()
        sp.simulate(model, y0, T_END, method=method, output_dt=dt_out, **options)
        return time.process_time() - c0
    saveat = np.arange(0, T_END + 1e-12, dt_out) if dt_out else None
    run = Integrator(model.system(), make_solver(method, **options), y0, T_END, saveat=saveat,
                     events=(Event(phi_zero),) if event else ())
    c0 = time.process_time()
    run.advance()
    return time.process_time() - c0


def main() -> None:
    cfg = paper_config("full")
    model = Model(cfg.params)
    y0 = np.array(cfg.y0, dtype=float)
    for name in CASES:
        run(model, y0, name)  # compile
    best = {name: round(min(run(model, y0, name) for _ in range(5)) * 1e3, 3) for name in CASES}
    print(json.dumps({"package": sp.__file__, **best}))


if __name__ == "__main__":
    main()
