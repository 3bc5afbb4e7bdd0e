"""simulate_batch's RK4 fast path (model/_lanes.py, vectorised across trajectories).

The reference of every comparison is :func:`spatial_pendulum.simulate` on one
trajectory alone (the serial driver and kernel, an independent code path), compared
with ``np.array_equal`` (bits); the time reached of a run, which ``simulate`` does
not report, against simulate_batch's address path (``rk4_batch``, itself checked
against ``simulate`` in tests/test_batch.py). ``PATHS`` counts the trajectories each
path ran, in the call that ran them.
"""

import math

import numpy as np
import pytest

import spatial_pendulum as sp
from spatial_pendulum.model import _lanes, lanes_codegen
from spatial_pendulum.model.compiled import equations_for
from spatial_pendulum.model.params import PendulumParams
from spatial_pendulum.simulation import batch as batch_module
from spatial_pendulum.simulation.batch import PATHS, simulate_batch

T_END = 1.5
DT = 0.05
OUT_DT = 0.1  # two steps: every sample is a step's end
#: Last: the state under which simulate fails (non-finite at 0.1 or 0.15 s, measured
#: for each geometry below: status -1).
STATES = np.array([
    [0.0, math.pi / 3, 0.0, 0.0],
    [0.1, 2.0, 0.5, -0.3],
    [0.0, 3.0, 1.0, 2.0],
    [-0.4, 0.2, -2.0, 4.0],
    [0.0, 1.0, 0.0, 300.0],
])
#: (tilt, axis_angle) of each equations: the seed's vertical axis, the planar
#: pendulum, a tilted one (general).
GEOMETRIES = {
    "vertical": (0.0, math.pi / 2),
    "planar": (math.pi / 2, 0.0),
    "general": (math.radians(30), 1.2),
}


def _params(name):
    tilt, axis = GEOMETRIES[name]
    masses = (1.0, 0.7, 1.3, 0.9, 1.0)
    lengths = (1.0, 1.2, 0.8, 1.1, 1.0)
    # general: the second with a vertical axis (sin_tau = 0, the prologue's other branch)
    tilts = [0.0 if name == "general" and i == 1 else tilt for i in range(len(masses))]
    out = [PendulumParams.uniform_rods(mass1=m, length1=L, mass2=1.0 / m, length2=L * 0.9,
                                       tilt=t, axis_angle=axis)
           for m, L, t in zip(masses, lengths, tilts, strict=True)]
    assert {equations_for(p.vector) for p in out} == {name}
    return out


def test_generated_lanes_are_current():
    """_lanes.py must be exactly what the generator writes from _equations.py now."""
    assert lanes_codegen.TARGET.read_text() == lanes_codegen.generate(), (
        "run: python -m spatial_pendulum.model.lanes_codegen")
    assert lanes_codegen.main(["--check"]) == 0
    assert set(_lanes.EQUATIONS) == {"general", *sp.model._equations.SPECIALISED}


@pytest.mark.parametrize("name", list(GEOMETRIES))
def test_fast_path_is_simulate_to_the_bit(name, monkeypatch):
    params = _params(name)
    before = PATHS.copy()
    ds = simulate_batch(params, STATES, T_END, method="rk4", dt=DT, output_dt=OUT_DT)
    taken = PATHS - before
    assert dict(taken) == {("soa", name): len(params)}
    for i, (p, y0) in enumerate(zip(params, STATES, strict=True)):
        run = sp.simulate(p, y0, T_END, method="rk4", dt=DT, output_dt=OUT_DT)
        assert (run.status < 0) == (i == len(STATES) - 1), run.message
        k = run.t.size
        assert np.array_equal(ds["t"].values[:k], run.t)
        for j, comp in enumerate(sp.simulation.trajectory.STATE_NAMES):
            assert np.array_equal(ds[comp].values[i, :k], run.y[:, j]), comp
            assert np.isnan(ds[comp].values[i, k:]).all()
        assert np.array_equal(ds.energy.values[i, :k], run.energy)
        assert np.array_equal(ds.p_theta.values[i, :k], run.p_theta)
        assert int(ds.status[i]) == run.status
        assert str(ds.message.values[i]) == run.message
        assert int(ds.nfev[i]) == run.nfev
        assert int(ds.nsteps[i]) == run.nsteps
        assert int(ds.nrejected[i]) == run.nrejected == 0
    # the time reached, against the address path of the same call
    monkeypatch.setattr(batch_module, "rk4_soa_plan", lambda *a: (None, None))
    before = PATHS.copy()
    ref = simulate_batch(params, STATES, T_END, method="rk4", dt=DT, output_dt=OUT_DT)
    assert dict(PATHS - before) == {("address", name): len(params)}
    assert np.array_equal(ds.t_final.values, ref.t_final.values)
    for comp in (*sp.simulation.trajectory.STATE_NAMES, "energy", "p_theta"):
        assert np.array_equal(ds[comp].values, ref[comp].values, equal_nan=True), comp


def test_one_parameter_set_for_many_states_and_blocks_of_several_sizes():
    """More runs than a block (BLOCK + 3: a full block and a partial one), one
    parameter set, samples at t = 0 and every 4 steps."""
    p = _params("vertical")[0]
    rng = np.random.default_rng(7)
    n = _lanes.BLOCK + 3
    y0 = np.column_stack([rng.uniform(-1, 1, n), rng.uniform(0.2, 3.0, n),
                          rng.uniform(-1, 1, n), rng.uniform(-1, 1, n)])
    before = PATHS.copy()
    ds = simulate_batch(p, y0, 0.8, method="rk4", dt=DT, output_dt=4 * DT)
    assert dict(PATHS - before) == {("soa", "vertical"): n}
    for i in (0, 1, _lanes.BLOCK - 1, _lanes.BLOCK, n - 1):
        run = sp.simulate(p, y0[i], 0.8, method="rk4", dt=DT, output_dt=4 * DT)
        assert run.status == 0
        for j, comp in enumerate(sp.simulation.trajectory.STATE_NAMES):
            assert np.array_equal(ds[comp].values[i], run.y[:, j]), (i, comp)


def test_samples_within_steps_take_the_address_path():
    """output_dt not a multiple of dt: samples are interpolated, the fast path refuses."""
    params = _params("vertical")[:2]
    steps = round(T_END / DT)
    h = T_END / steps
    t_out = np.arange(0.0, T_END + 1e-12, 0.075)
    fine = np.arange(0.0, T_END + 1e-12, 0.1)
    field = sp.Model(params[0]).system().field
    assert batch_module.rk4_soa_plan(field, t_out, h, steps) == (None, None)
    kernel, m_out = batch_module.rk4_soa_plan(field, fine, h, steps)
    assert kernel is _lanes.rk4_soa_vertical
    assert m_out.tolist() == [2 * k for k in range(fine.size)]
    before = PATHS.copy()
    simulate_batch(params, STATES[:2], T_END, method="rk4", dt=DT, output_dt=0.075)
    assert dict(PATHS - before) == {("address", "vertical"): 2}
