"""The kernels compiled with the pendulum's right-hand side inlined (model.kernels).

They must give the bits of the address path (the general kernels calling the same
compiled equations through their address): the same operations in the same order.
A warm start must compile nothing, and a change in a source the entry points compile
in must change numba's cache key.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numba as nb
import numpy as np
import pytest

from spatial_pendulum.integrate import DOP853, RK4, Event, Integrator, System, Vern9
from spatial_pendulum.integrate.inlined import Inlined, inlined_for, register
from spatial_pendulum.integrate.signatures import EVENT_SIGNATURE, RHS_SIGNATURE, addressed
from spatial_pendulum.io.cases import PRESETS
from spatial_pendulum.model import compiled as C
from spatial_pendulum.model import kernels as K
from spatial_pendulum.model.compiled import Model


@nb.njit(EVENT_SIGNATURE, cache=True)
def _phi_zero(t, y, p):
    return y[1]


def _runs(system: System, solver: object, y0: np.ndarray) -> tuple[Integrator, Integrator]:
    """The same run through the inlined kernels and through the address path."""
    address = System(addressed(system.rhs, RHS_SIGNATURE), system.n, system.p, jac=system.jac)
    assert inlined_for(address.field) is None
    out = []
    for s in (system, address):
        run = Integrator(s, solver, y0, 3.0, saveat=np.linspace(0.0, 3.0, 301),  # type: ignore[arg-type]
                         events=[Event(_phi_zero)], window=64)
        ts, ys = [], []
        while not run.done:
            run.advance(max_steps=97)  # chunks and a window that fills mid-step
            if run.window_full or run.done:
                t, y = run.take()
                ts.append(t)
                ys.append(y)
        t, y = run.take()
        run.samples = (np.concatenate([*ts, t]), np.concatenate([*ys, y]))  # type: ignore[attr-defined]
        out.append(run)
    return out[0], out[1]


@pytest.mark.parametrize("solver", [RK4(dt=1e-3), DOP853(rtol=1e-11, atol=1e-11),
                                    Vern9(rtol=1e-13, atol=1e-13)],
                         ids=["rk4", "dop853", "vern9"])
@pytest.mark.parametrize("preset", ["seed", "double-physical", "tilted"])
def test_inlined_kernels_give_the_bits_of_the_address_path(preset: str, solver: object) -> None:
    model = Model(PRESETS[preset].config().params)
    system = model.system()
    kernels = inlined_for(system.field)
    assert kernels is K.KERNELS[model.equations]
    y0 = np.array([0.2, 1.0471975511965976, 0.5, -0.3])
    inl, adr = _runs(system, solver, y0)
    assert inl._backend._kernel is not adr._backend._kernel
    assert inl.status == adr.status == 0
    assert inl.samples[0].size == 301  # type: ignore[attr-defined]
    assert np.array_equal(inl.samples[0], adr.samples[0])  # type: ignore[attr-defined]
    assert np.array_equal(inl.samples[1], adr.samples[1])  # type: ignore[attr-defined]
    assert np.array_equal(inl.y, adr.y) and inl.t == adr.t
    assert inl.stats == adr.stats
    ea, eb = inl.solution().events[0], adr.solution().events[0]
    assert ea.t.size > 0  # phi crosses 0: the events are exercised
    assert np.array_equal(ea.t, eb.t) and np.array_equal(ea.y, eb.y)


def test_a_system_with_inputs_keeps_the_address_path() -> None:
    from spatial_pendulum.model.forces import Forces, Friction

    model = Model(PRESETS["seed"].config().params, Forces(friction=Friction(b1=0.01)))
    assert model.forced and inlined_for(model.system().field) is None
    assert inlined_for(Model(PRESETS["seed"].config().params).system().field) is not None


def test_register_refuses_what_is_not_inlined_kernels() -> None:
    with pytest.raises(TypeError, match="kernels must be an Inlined"):
        register(C.rhs, object())  # type: ignore[arg-type]
    assert isinstance(inlined_for(C.rhs), Inlined)
    assert inlined_for(_phi_zero) is None


def test_every_entry_point_closes_over_the_stamp_only() -> None:
    """numba hashes a closure's cells into its cache key: the stamp, nothing else (a
    dispatcher there would change the key in every process)."""
    for kernels in K.KERNELS.values():
        for fn in (kernels.rk4, kernels.dop853, kernels.vern9):
            cells = [c.cell_contents for c in fn.py_func.__closure__]
            assert cells == [K.STAMP]
            assert fn._cache.__class__.__name__ == "FunctionCache"  # cache=True


def test_the_stamp_follows_every_source(tmp_path, monkeypatch) -> None:
    files = []
    for i in range(len(K.SOURCES)):
        f = tmp_path / f"s{i}.py"
        f.write_text(f"x = {i}\n")
        files.append(f)
    monkeypatch.setattr(K, "SOURCES", tuple(files))
    base = K._stamp()
    for f in files:
        f.write_text(f.read_text() + "# changed\n")
        changed = K._stamp()
        assert changed != base
        base = changed
    assert {p.name for p in K.SOURCES} == {"s0.py", "s1.py", "s2.py", "s3.py", "s4.py",
                                           "s5.py"}


WARM = """
import json, numba.core.event as ev
compiles = []
class Rec(ev.Listener):
    def on_start(self, event):
        compiles.append(str(event.data["dispatcher"].py_func.__qualname__))
    def on_end(self, event):
        pass
ev.register("numba:compile", Rec())
import spatial_pendulum as sp
from spatial_pendulum.model import kernels as K
params = sp.PendulumParams.uniform_rods(mass1=1, length1=1, mass2=1, length2=1)
for method, opts in (("rk4", {"dt": 1e-3}), ("dop853", {"rtol": 1e-10, "atol": 1e-10})):
    run = sp.simulate(params, [0.0, 1.0471975511965976, 0.0, 0.0], 0.5, method=method, **opts)
    assert run.success
k = K.KERNELS["vertical"]
print(json.dumps({"compiles": compiles,
                  "hits": sum(k.rk4.stats.cache_hits.values())
                          + sum(k.dop853.stats.cache_hits.values())}))
"""


@pytest.mark.slow
def test_a_warm_start_compiles_nothing(tmp_path) -> None:
    """Two processes on one fresh cache: the first compiles, the second loads all."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
    env["NUMBA_CACHE_DIR"] = str(tmp_path / "cache")
    results = []
    for _ in range(2):
        done = subprocess.run([sys.executable, "-c", WARM], env=env, capture_output=True,
                              text=True, timeout=1500)
        assert done.returncode == 0, done.stderr
        results.append(json.loads(done.stdout.splitlines()[-1]))
    cold, warm = results
    assert any("rk4_vertical" in q for q in cold["compiles"])
    assert any("dop853_vertical" in q for q in cold["compiles"])
    assert warm["compiles"] == []
    assert warm["hits"] == 2  # both entry points loaded from the cache
