"""The bits of every method on a fixed set of runs, as one SHA-256 per case.

Run before and after a change to the integration layer that must not change a bit
(issue 23: the backends and the after-step routine)::

    .venv/bin/python tools/fingerprint.py > before.json   # at the old commit
    .venv/bin/python tools/fingerprint.py > after.json
    diff before.json after.json                            # empty: bit-identical

Each case hashes the sample times and states, the final state, the counts and the
events of one run: the paper's case and a tilted, unequal pendulum with every method
in :data:`~spatial_pendulum.integrate.SOLVERS`, with an event (phi through 0), in
windows of 7 samples, forced (friction and a torque), through ``simulate_batch``,
and a short Lyapunov spectrum. A method that refuses a case is recorded with its
message, so a refusal that changes shows too.
"""

from __future__ import annotations

import hashlib
import json
import sys
from typing import Any

import numpy as np


def _digest(*arrays: Any) -> str:
    h = hashlib.sha256()
    for a in arrays:
        if isinstance(a, dict):
            h.update(json.dumps(a, sort_keys=True, default=str).encode())
        else:
            arr = np.ascontiguousarray(np.asarray(a, dtype=np.float64))
            h.update(str(arr.shape).encode())
            h.update(arr.tobytes())
    return h.hexdigest()[:16]


def _options(name: str) -> dict[str, Any]:
    from spatial_pendulum.integrate import SOLVERS

    if SOLVERS[name].fixed_step:
        return {"dt": 2e-3}
    return {"rtol": 1e-10, "atol": 1e-10}


def cases() -> dict[str, str]:
    import spatial_pendulum as sp
    from spatial_pendulum.chaos.lyapunov import lyapunov_spectrum
    from spatial_pendulum.integrate import SOLVERS, Event, Integrator, make_solver
    from spatial_pendulum.io.cases import paper_config
    from spatial_pendulum.model.compiled import Model

    out: dict[str, str] = {}
    cfg = paper_config()
    seed = cfg.params
    y_seed = list(cfg.y0)
    tilted = sp.PendulumParams.uniform_rods(mass1=0.4, length1=0.3, mass2=0.2,
                                            length2=0.45, tilt=0.5, axis_angle=0.3)
    y_tilt = [0.1, 2.0, 0.5, -0.3]
    for name in SOLVERS:
        opts = _options(name)
        for label, params, y0 in (("seed", seed, y_seed), ("tilted", tilted, y_tilt)):
            try:
                run = sp.simulate(params, y0, 2.0, method=name, output_dt=0.01, **opts)
                out[f"simulate/{label}/{name}"] = _digest(run.t, run.y, run.energy,
                                                          dict(run.stats), [run.status])
            except Exception as exc:  # a refusal is part of the fingerprint
                out[f"simulate/{label}/{name}"] = f"refused: {exc}"
        system = Model(tilted).system()
        solver = make_solver(name, **opts)
        try:
            ev = Event(_phi_zero(), direction=0, terminal=False)
            run = Integrator(system, solver, y_tilt, 2.0, saveat=np.linspace(0, 2, 51),
                             events=(ev,))
            run.advance()
            sol = run.solution()
            out[f"events/{name}"] = _digest(sol.t, sol.y, sol.events[0].t,
                                            sol.events[0].y, dict(sol.stats))
        except Exception as exc:
            out[f"events/{name}"] = f"refused: {exc}"
        try:
            run = Integrator(system, solver, y_tilt, 2.0, saveat=np.linspace(0, 2, 51),
                             window=7)
            parts = []
            while True:
                run.advance()
                t, y = run.take()
                parts.append(np.column_stack([t, y]))
                if run.done and not run.pending:
                    break
            out[f"windows/{name}"] = _digest(np.vstack(parts), run.y, dict(run.stats))
        except Exception as exc:
            out[f"windows/{name}"] = f"refused: {exc}"
        try:
            forces = sp.Forces(friction=sp.Friction(b1=0.01, b2=0.002),
                               torque1=sp.Torque.constant(0.05))
            run = sp.simulate(seed, y_seed, 1.0, method=name, output_dt=0.01,
                              forces=forces, **opts)
            out[f"forced/{name}"] = _digest(run.t, run.y, run.work, run.dissipation,
                                            dict(run.stats))
        except Exception as exc:
            out[f"forced/{name}"] = f"refused: {exc}"
        try:
            ds = sp.simulate_batch([seed, tilted], [y_seed, y_tilt], 1.0, method=name,
                                   output_dt=0.05, **opts)
            out[f"batch/{name}"] = _digest(*(np.asarray(ds[v]) for v in sorted(ds.data_vars)
                                             if np.asarray(ds[v]).dtype.kind == "f"))
        except Exception as exc:
            out[f"batch/{name}"] = f"refused: {exc}"
        try:
            spec = lyapunov_spectrum(Model(sp.PendulumParams.uniform_rods(
                mass1=1, length1=1, mass2=1, length2=1, tilt=1.5707963267948966, axis_angle=0.0)).system(),
                [0.0, 2.0, 0.0, 1.0], t_total=5.0, dt_orth=0.5, solver=solver)
            out[f"lyapunov/{name}"] = _digest(spec.exponents)
        except Exception as exc:
            out[f"lyapunov/{name}"] = f"refused: {exc}"
    return out


def _phi_zero() -> Any:
    import numba as nb

    from spatial_pendulum.integrate import EVENT_SIGNATURE

    @nb.njit(EVENT_SIGNATURE, cache=False)
    def g(t: float, y: Any, p: Any) -> float:
        return y[1] - 1.0

    return g


def main() -> int:
    json.dump(cases(), sys.stdout, indent=1, sort_keys=True)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
