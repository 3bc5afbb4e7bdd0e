"""simulate's own path (issue 15: its fixed cost) against the composition it replaced.

``simulate`` reads its samples with ``Integrator.take`` and its counts from the
integrator, takes its solver from a cache keyed on the method and options, and the
energy and p_theta from the kernel with both inlined. Each result must be the one
that ``Plan.start`` / ``Integrator.solution`` / ``Plan.invariants`` / ``Plan.stats`` /
``Plan.message`` give, to the bit, for every kind of run: fixed and adaptive steps,
canonical coordinates, forces, and failures.
"""

from __future__ import annotations

import numpy as np
import pytest

from spatial_pendulum.io.cases import PRESETS
from spatial_pendulum.model.compiled import Model
from spatial_pendulum.model.forces import Forces, Friction
from spatial_pendulum.simulation.simulate import prepare, simulate, solver_for

Y0 = np.array([0.2, 1.0471975511965976, 0.5, -0.3])


def _old_path(model: Model, t_end: float, **kw: object) -> dict[str, object]:
    plan = prepare(model, Y0, t_end, **kw)  # type: ignore[arg-type]
    run = plan.start()
    while not run.done:
        run.advance(max_steps=plan.solver.chunk)
    sol = run.solution()
    E, P = plan.invariants(sol.t, sol.y)
    return {"t": np.array(sol.t), "y": plan.states(sol.t, sol.y), "energy": E,
            "p_theta": P, "status": sol.status, "message": plan.message(sol),
            "stats": plan.stats(sol), "forced": plan.forced_columns(sol.t, sol.y)}


CASES = [
    ("seed", "rk4", {"dt": 1e-3}),
    ("seed", "dop853", {"rtol": 1e-12, "atol": 1e-12}),
    ("tilted", "dop853", {"rtol": 1e-9, "atol": 1e-9, "output_dt": 0.01}),
    ("double-physical", "vern9", {"rtol": 1e-13, "atol": 1e-13, "t_eval": [0.0, 0.5, 1.7]}),
    ("seed", "midpoint", {"dt": 1e-2}),
    ("seed", "gauss4", {"dt": 1e-2}),
    ("tilted", "gauss6", {"dt": 2e-2}),
    ("double-physical", "gauss8", {"dt": 5e-2, "output_dt": 0.1}),
    ("seed", "taylor", {"rtol": 1e-12, "atol": 1e-12}),
    ("tilted", "taylor", {"rtol": 1e-10, "atol": 1e-13, "output_dt": 0.05}),
    ("seed", "dop853", {"rtol": 1e-12, "atol": 1e-12, "max_steps": 20}),  # fails: budget
    ("seed", "rk4", {"dt": 1e-3, "forces": Forces(friction=Friction(b1=0.05))}),
]


@pytest.mark.parametrize(("preset", "method", "kw"), CASES,
                         ids=[f"{p}-{m}-{i}" for i, (p, m, _) in enumerate(CASES)])
def test_simulate_gives_the_bits_of_the_plan_path(preset: str, method: str,
                                                  kw: dict[str, object]) -> None:
    model = Model(PRESETS[preset].config().params)
    old = _old_path(model, 2.0, method=method, **kw)
    for _ in range(2):  # the second run takes its solver from the cache
        new = simulate(model, Y0, 2.0, method=method, **kw)  # type: ignore[arg-type]
        for name in ("t", "y", "energy", "p_theta"):
            assert np.array_equal(getattr(new, name), old[name]), name
            assert not getattr(new, name).flags.writeable
        assert new.status == old["status"]
        assert new.message == old["message"]
        assert dict(new.stats) == old["stats"]
        assert (new.nfev, new.nsteps, new.nrejected) == tuple(
            old["stats"][k] for k in ("nfev", "nsteps", "nrejected"))  # type: ignore[index]
        forced = old["forced"]
        assert isinstance(forced, dict)
        assert new.forced == bool(forced)
        for name, value in forced.items():
            if name != "forces":
                assert np.array_equal(getattr(new, name), value), name
    if "max_steps" in kw:
        assert old["status"] == -3 and "(last sample" in str(old["message"])


def test_the_solver_cache_keys_on_the_type_of_each_option() -> None:
    a = solver_for("rk4", 1.0, dt=1e-3)
    assert solver_for("rk4", 1.0, dt=1e-3) is a  # one frozen solver serves both
    assert solver_for("rk4", 1.0, dt=np.float64(1e-3)) == a
    from spatial_pendulum.errors import SolverError

    with pytest.raises(SolverError, match="max_steps must be an integer"):
        solver_for("dop853", 1.0, max_steps=True)  # True == 1, but not a valid integer
    assert solver_for("dop853", 1.0, max_steps=1).max_steps == 1
    with pytest.raises(SolverError, match="max_steps must be an integer"):
        solver_for("dop853", 1.0, max_steps=True)  # not served from the cached 1
    with pytest.raises(SolverError, match="dt must be <= t_end"):
        solver_for("rk4", 1e-4, dt=1e-3)  # the span is checked on every call
