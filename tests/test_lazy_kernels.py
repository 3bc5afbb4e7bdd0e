"""A run loads the compiled kernels of its own solver only (the start-up of a command).

Importing a kernel module loads its cached kernels (tens of ms each): the integration
layer imports one on the first use of its solver, and ``model.kernels`` makes the
inlined entry points of one kernel on its first use.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

KERNEL_MODULES = ("rk4", "dop853", "verner", "midpoint", "gauss")

PROBE = """
import json, sys
import spatial_pendulum as sp
import spatial_pendulum.simulation.simulate
loaded = lambda: sorted(m.rsplit(".", 1)[1] for m in sys.modules
                        if m.rsplit(".", 1)[0] == "spatial_pendulum.integrate"
                        and m.rsplit(".", 1)[1] in {modules!r})
out = {{"import": loaded()}}
params = sp.PendulumParams.uniform_rods(mass1=1, length1=1, mass2=1, length2=1)
for method, opts in {runs!r}:
    assert sp.simulate(params, [0.0, 1.0, 0.0, 0.0], 0.1, method=method, **opts).success
    out[method] = loaded()
print(json.dumps(out))
"""


def _probe(runs: list[tuple[str, dict[str, float]]]) -> dict[str, list[str]]:
    code = PROBE.format(modules=KERNEL_MODULES, runs=runs)
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=900)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.splitlines()[-1])


@pytest.mark.slow
def test_each_solver_loads_its_own_kernels_only() -> None:
    out = _probe([("rk4", {"dt": 1e-3}), ("dop853", {"rtol": 1e-9, "atol": 1e-9}),
                  ("vern9", {"rtol": 1e-9, "atol": 1e-9}), ("midpoint", {"dt": 1e-2})])
    assert out["import"] == []  # importing simulate loads no kernel
    assert out["rk4"] == ["rk4"]
    assert out["dop853"] == ["dop853", "rk4"]
    assert out["vern9"] == ["dop853", "rk4", "verner"]
    assert out["midpoint"] == ["dop853", "midpoint", "rk4", "verner"]


def test_inlined_entry_points_are_made_once_per_kernel() -> None:
    from spatial_pendulum.model import kernels as K

    k = K.KERNELS["vertical"]
    rk4 = k.rk4
    assert k.rk4 is rk4 and k.__dict__["rk4"] is rk4  # made on first use, then kept
    assert rk4.py_func.__name__ == "rk4_vertical"
    assert K._entry_points("rk4")["vertical"] is rk4


TAYLOR_PROBE = """
import json, sys
import spatial_pendulum as sp
import spatial_pendulum.simulation.simulate
from spatial_pendulum.integrate import taylor as T
state = lambda: {"generated": "spatial_pendulum.model._taylor" in sys.modules,
                 "kernel": "taylor_chunk" in vars(T)}
out = {"import": state()}
params = sp.PendulumParams.uniform_rods(mass1=1, length1=1, mass2=1, length2=1)
for method, opts in [("dop853", {"rtol": 1e-9, "atol": 1e-9}),
                     ("taylor", {"rtol": 1e-9, "atol": 1e-9})]:
    assert sp.simulate(params, [0.0, 1.0, 0.0, 0.0], 0.1, method=method, **opts).success
    out[method] = state()
print(json.dumps(out))
"""


@pytest.mark.slow
def test_taylor_coefficients_and_kernel_load_on_a_taylor_run_only() -> None:
    """model/_taylor.py (the generated coefficient functions) and the Taylor kernel
    are loaded by the first run of method taylor, not by importing or other runs."""
    done = subprocess.run([sys.executable, "-c", TAYLOR_PROBE], capture_output=True,
                          text=True, timeout=900)
    assert done.returncode == 0, done.stderr
    out = json.loads(done.stdout.splitlines()[-1])
    assert out["import"] == {"generated": False, "kernel": False}
    assert out["dop853"] == {"generated": False, "kernel": False}
    assert out["taylor"] == {"generated": True, "kernel": True}
