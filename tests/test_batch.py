"""simulate_batch: every trajectory identical to the bit to simulate on it alone.

The reference of every comparison is :func:`spatial_pendulum.simulate` run on one
trajectory (the serial driver, ``Integrator``, in chunks): an independent code path
from the batch kernels' one call per run over all runs in parallel. Equality is
``np.array_equal`` (bits), never a tolerance.
"""

import math

import numpy as np
import pytest

import spatial_pendulum as sp
from spatial_pendulum.errors import ParameterError, SolverError
from spatial_pendulum.integrate import SOLVERS
from spatial_pendulum.model.params import BATCH_FIELDS, ParamsBatch, PendulumParams
from spatial_pendulum.simulation.batch import simulate_batch

T_END = 1.5
OUT_DT = 0.01


def _seed():
    return PendulumParams.uniform_rods(mass1=1, length1=1, mass2=1, length2=1)


def _tilted():
    return PendulumParams.uniform_rods(mass1=1, length1=1, mass2=1, length2=1,
                                       tilt=math.radians(30))


def _asym(asym_params):
    return asym_params


STATES = np.array([
    [0.0, math.pi / 3, 0.0, 0.0],
    [0.1, 2.0, 0.5, -0.3],
    [0.0, 3.0, 1.0, 2.0],
    [-0.4, 0.2, -2.0, 4.0],
])

#: Per method: options, and a state with options under which the run fails
#: (simulate: rk4 non-finite at 0.15 s, dop853 out of steps, midpoint's Newton
#: iteration not converging).
METHODS = {
    "rk4": ({"dt": 1e-3}, [0.0, 1.0, 0.0, 300.0], {"dt": 0.05}),
    "dop853": ({}, [0.0, 1.0, 0.0, 3.0], {"max_steps": 30}),
    "midpoint": ({"dt": 1e-3}, [0.0, 1.0, 0.0, 50.0], {"dt": 0.05, "max_iter": 3}),
}


def assert_same_run(ds, i, run):
    """Trajectory i of the Dataset is ``run`` (a Trajectory), bit for bit, NaN after its
    last sample where it failed."""
    k = run.t.size
    assert np.array_equal(ds["t"].values[:k], run.t)
    for j, name in enumerate(sp.simulation.trajectory.STATE_NAMES):
        assert np.array_equal(ds[name].values[i, :k], run.y[:, j], equal_nan=True), name
        assert np.isnan(ds[name].values[i, k:]).all()
    assert np.array_equal(ds.energy.values[i, :k], run.energy, equal_nan=True)
    assert np.array_equal(ds.p_theta.values[i, :k], run.p_theta, equal_nan=True)
    assert np.isnan(ds.energy.values[i, k:]).all()
    assert int(ds.status[i]) == run.status
    assert str(ds.message.values[i]) == run.message
    assert int(ds.nfev[i]) == run.nfev
    assert int(ds.nsteps[i]) == run.nsteps
    assert int(ds.nrejected[i]) == run.nrejected


@pytest.mark.parametrize("method", list(METHODS))
def test_each_trajectory_is_simulate_to_the_bit(method, asym_params):
    """Seed, tilted and asymmetric parameter sets, several states, one failing run."""
    ok_opts, bad_state, bad_opts = METHODS[method]
    params = [_seed(), _tilted(), asym_params, _tilted()]
    ds = simulate_batch(params, STATES, T_END, method=method, output_dt=OUT_DT, **ok_opts)
    assert ds.sizes == {"trajectory": 4, "t": round(T_END / OUT_DT) + 1}
    for i, (p, y0) in enumerate(zip(params, STATES, strict=True)):
        run = sp.simulate(p, y0, T_END, method=method, output_dt=OUT_DT, **ok_opts)
        assert run.status == 0
        assert_same_run(ds, i, run)
    # a batch in which one trajectory fails: the others are unaffected
    states = np.array([STATES[0], bad_state, STATES[1]])
    ds = simulate_batch(_seed(), states, T_END, method=method, output_dt=OUT_DT, **bad_opts)
    statuses = []
    for i, y0 in enumerate(states):
        run = sp.simulate(_seed(), y0, T_END, method=method, output_dt=OUT_DT, **bad_opts)
        statuses.append(run.status)
        assert_same_run(ds, i, run)
    assert statuses[1] < 0, statuses  # the failure is real


def test_t_eval_and_one_state_for_many_parameter_sets():
    """One state broadcast over parameter sets; output at given times (not from 0)."""
    t_eval = np.array([0.05, 0.3, 0.31, 1.0])
    params = [_seed(), _tilted()]
    ds = simulate_batch(params, STATES[1], 1.0, method="rk4", dt=0.01, t_eval=t_eval)
    for i, p in enumerate(params):
        assert_same_run(ds, i, sp.simulate(p, STATES[1], 1.0, method="rk4", dt=0.01,
                                           t_eval=t_eval))


def test_params_batch_input_and_workers(asym_params):
    """A ParamsBatch, one thread or two: the same bits."""
    tilts = np.array([0.0, 0.2, 1.0, math.pi / 2, 2.5])
    batch = ParamsBatch.uniform_rods(mass1=1.0, length1=1.0, mass2=[1.0, 2.0, 0.5, 1.0, 3.0],
                                     length2=1.0, tilt=tilts)
    one = simulate_batch(batch, STATES[2], 1.0, method="dop853", rtol=1e-9, atol=1e-9,
                         output_dt=0.05, workers=1)
    two = simulate_batch(batch, STATES[2], 1.0, method="dop853", rtol=1e-9, atol=1e-9,
                         output_dt=0.05, workers=2)
    assert one.equals(two)
    for i in range(len(batch)):
        run = sp.simulate(batch[i], STATES[2], 1.0, method="dop853", rtol=1e-9, atol=1e-9,
                          output_dt=0.05)
        assert_same_run(two, i, run)


def test_dataset_layout():
    params = [_seed(), _tilted()]
    ds = simulate_batch(params, STATES[:2], 0.5, method="rk4", dt=0.01, output_dt=0.1)
    assert dict(ds.sizes) == {"trajectory": 2, "t": 6}
    assert set(ds.data_vars) == {"theta", "phi", "theta_dot", "phi_dot", "energy", "p_theta",
                                 "status", "message", "nfev", "nsteps", "nrejected",
                                 "t_final"}
    assert ds.theta.dims == ("trajectory", "t") and ds.status.dims == ("trajectory",)
    assert ds["t"].attrs["units"] == "s" and ds.theta.attrs["units"] == "rad"
    # the time has the name, dimension and CF attributes of Trajectory.to_xarray's
    one = sp.simulate(params[0], STATES[0], 0.5, method="rk4", dt=0.01,
                      output_dt=0.1).to_xarray()
    assert one.theta.dims == ("t",) and ds.theta.isel(trajectory=0).dims == one.theta.dims
    assert ds["t"].attrs == one["t"].attrs and ds["t"].attrs["standard_name"] == "time"
    assert np.array_equal(ds["t"].values, one["t"].values)
    assert ds.phi_dot.attrs["units"] == "rad/s" and ds.energy.attrs["units"] == "J"
    for name in BATCH_FIELDS:
        assert ds[name].dims == ("trajectory",)
        assert "units" in ds[name].attrs
    assert ds.tilt.attrs["units"] == "rad" and ds.body1_mass.attrs["units"] == "kg"
    assert ds.body2_inertia_z.attrs["units"] == "kg m^2"
    assert ds.tilt.values.tolist() == [0.0, math.radians(30)]
    assert ds.inertia_model.values.tolist() == ["full", "full"]
    assert ds.initial_phi_dot.values.tolist() == STATES[:2, 3].tolist()
    assert ds.attrs["solver_method"] == "rk4" and ds.attrs["solver_dt"] == 0.01
    assert ds.t_final.values.tolist() == [0.5, 0.5]


def test_inertia_model_applies_to_every_set():
    ds = simulate_batch(_seed(), STATES[:2], 0.2, method="rk4", dt=0.01,
                        inertia_model="paper")
    for i in range(2):
        run = sp.simulate(_seed().with_inertia_model("paper"), STATES[i], 0.2, method="rk4",
                          dt=0.01)
        assert_same_run(ds, i, run)
    assert ds.inertia_model.values.tolist() == ["paper", "paper"]


@pytest.mark.parametrize(("kwargs", "error", "message"), [
    ({"params": "seed"}, ParameterError, "params must be a PendulumParams, a sequence"),
    ({"params": []}, ParameterError, "params must hold at least one parameter set"),
    ({"params": [_seed(), 3]}, ParameterError, r"params\[1\] must be a PendulumParams"),
    ({"initial_states": [[0, 1, 0]]}, SolverError, r"initial_states must have shape \(4,\)"),
    ({"initial_states": [0, 1, 0, math.nan]}, SolverError,
     r"initial state must be finite, got initial_states\[0\]"),
    ({"initial_states": [0, 1, 0, "x"]}, SolverError, "initial_states must be an array"),
    ({"initial_states": [0, True, 0, 0]}, SolverError, "initial_states must be an array"),
    ({"params": [_seed()] * 3}, SolverError,
     r"initial_states must have one state per parameter set \(3\) or one, got 2"),
    ({"t_end": -1.0}, SolverError, "t_end must be > 0 s, got -1.0"),
    ({"method": "euler"}, SolverError, "method must be one of rk4, dop853, midpoint"),
    ({"method": "rk4"}, SolverError, "dt is required by method 'rk4'"),
    ({"dt": 0.1}, SolverError, "dt is not used by method 'dop853'"),
    ({"output_dt": 0.1, "t_eval": [0.5]}, SolverError, "give either t_eval or output_dt"),
    ({"workers": 0}, SolverError, r"workers must be an integer in \[1, "),
    ({"inertia_model": "rigid"}, ParameterError, 'inertia_model must be "full" or "paper"'),
])
def test_bad_input_one_line(kwargs, error, message):
    args = {"params": _seed(), "initial_states": STATES[:2], "t_end": 1.0, **kwargs}
    with pytest.raises(error, match=message) as info:
        simulate_batch(args.pop("params"), args.pop("initial_states"), args.pop("t_end"),
                       **args)
    assert "\n" not in str(info.value)


def test_same_checks_as_simulate():
    """The solver and sampling options are refused with simulate's own words."""
    for kwargs in ({"method": "rk4", "dt": 2.0}, {"rtol": 1e-20}, {"output_dt": 5.0},
                   {"t_eval": [0.5, 0.2]}, {"max_steps": 0}):
        with pytest.raises(SolverError) as batch_err:
            simulate_batch(_seed(), STATES[0], 1.0, **kwargs)
        with pytest.raises(SolverError) as single_err:
            sp.simulate(_seed(), STATES[0], 1.0, **kwargs)
        assert str(batch_err.value) == str(single_err.value)


def test_rates_too_large_refused_with_the_index():
    states = np.array([STATES[0], [0.0, 1.0, 1e200, 1e200]])
    with pytest.raises(SolverError, match="trajectory 1: the equations of motion are not "
                                          "finite at the initial state"):
        simulate_batch(_seed(), states, 1.0, method="rk4", dt=0.1)
    with pytest.raises(SolverError, match="the equations of motion are not finite"):
        sp.simulate(_seed(), states[1], 1.0, method="rk4", dt=0.1)


@pytest.mark.parametrize("method", list(SOLVERS))
def test_every_method_is_simulate_to_the_bit_on_the_path_it_declares(method, monkeypatch):
    """Every method of SOLVERS: each trajectory is simulate's, bit for bit. One whose
    solver declares a ``batch_kernel`` runs on that kernel's driver (never one by
    one); any other through simulate's own plan, trajectory by trajectory."""
    from spatial_pendulum.simulation import batch as batch_module

    cls = SOLVERS[method]
    calls = []

    def spy(name, fn):
        def wrapped(*args, **kwargs):
            calls.append(name)
            return fn(*args, **kwargs)
        return wrapped

    for kernel, driver in list(batch_module._DRIVERS.items()):
        monkeypatch.setitem(batch_module._DRIVERS, kernel, spy(kernel, driver))
    monkeypatch.setattr(batch_module, "_one_by_one", spy("one by one",
                                                         batch_module._one_by_one))
    opts = {"dt": 0.01} if cls.fixed_step else {}
    params = [_seed(), _tilted(), _tilted()]
    ds = simulate_batch(params, STATES[:3], 0.5, method=method, output_dt=0.05, **opts)
    assert set(calls) == {cls.batch_kernel or "one by one"}
    for i, p in enumerate(params):
        run = sp.simulate(p, STATES[i], 0.5, method=method, output_dt=0.05, **opts)
        assert run.status == 0
        assert_same_run(ds, i, run)
    assert ds.attrs["solver_method"] == method


def test_every_declared_batch_kernel_has_a_driver():
    """What a solver declares is a kernel of integrate.batch that simulate_batch
    drives; the methods without one are the ones run one by one."""
    from spatial_pendulum.integrate import batch as kernels
    from spatial_pendulum.simulation.batch import _DRIVERS

    declared = {name: cls.batch_kernel for name, cls in SOLVERS.items() if cls.batch_kernel}
    assert declared == {"rk4": "rk4_batch", "dop853": "dop853_batch",
                        "midpoint": "midpoint_batch"}
    assert set(declared.values()) == set(_DRIVERS)
    for kernel in _DRIVERS:
        assert callable(getattr(kernels, kernel))


@pytest.mark.parametrize("method", ["rk4", "dop853", "midpoint"])
def test_a_method_whose_kernel_is_withdrawn_runs_one_by_one_with_the_same_bits(method,
                                                                              monkeypatch):
    """The declaration decides the path: with ``batch_kernel`` "" the same method runs
    trajectory by trajectory, and the Dataset is the kernel's, value for value."""
    from spatial_pendulum.simulation import batch as batch_module

    opts = {"dt": 0.01} if SOLVERS[method].fixed_step else {}
    params = [_seed(), _tilted()]
    kernel = simulate_batch(params, STATES[:2], 0.5, method=method, output_dt=0.05, **opts)
    calls = []
    one_by_one = batch_module._one_by_one
    monkeypatch.setattr(batch_module, "_one_by_one",
                        lambda *a, **k: calls.append(1) or one_by_one(*a, **k))
    monkeypatch.setattr(SOLVERS[method], "batch_kernel", "")
    alone = simulate_batch(params, STATES[:2], 0.5, method=method, output_dt=0.05, **opts)
    assert calls == [1]
    for name in ("theta", "phi", "theta_dot", "phi_dot", "energy", "p_theta", "status",
                 "message", "nfev", "nsteps", "nrejected", "t_final"):
        assert np.array_equal(alone[name].values, kernel[name].values), name


@pytest.mark.parametrize("name", list(SOLVERS))
def test_a_solver_object_gives_the_bits_of_its_method_name(name):
    """simulate_batch(solver=SOLVERS[name](**options)) is simulate_batch(method=name,
    **options), Dataset for Dataset, and each trajectory simulate's with the object."""
    cls = SOLVERS[name]
    opts = {"dt": 0.01} if cls.fixed_step else {"rtol": 1e-9, "atol": 1e-9}
    params = [_seed(), _tilted()]
    by_name = simulate_batch(params, STATES[:2], 0.5, method=name, output_dt=0.05, **opts)
    by_object = simulate_batch(params, STATES[:2], 0.5, solver=cls(**opts), output_dt=0.05)
    assert by_object.identical(by_name)
    assert by_object.attrs["solver_method"] == name
    for i, p in enumerate(params):
        assert_same_run(by_object, i, sp.simulate(p, STATES[i], 0.5, solver=cls(**opts),
                                                  output_dt=0.05))


def test_a_solver_object_with_options_is_simulate_s_one_line():
    from spatial_pendulum.integrate import DOP853

    for given in ({"method": "dop853"}, {"rtol": 1e-9}, {"max_steps": 10}):
        with pytest.raises(SolverError, match="give either solver or method") as batch_err:
            simulate_batch(_seed(), STATES[0], 1.0, solver=DOP853(), **given)
        with pytest.raises(SolverError) as single_err:
            sp.simulate(_seed(), STATES[0], 1.0, solver=DOP853(), **given)
        assert str(batch_err.value) == str(single_err.value)
        assert "\n" not in str(batch_err.value)
