"""simulate_batch with forces on the joints: every trajectory simulate's, to the bit.

The reference of every comparison is :func:`spatial_pendulum.simulate` run on one
trajectory with its forces (the serial driver, ``Integrator``, in chunks, and
``Plan.forced_columns`` for the work, the dissipation and the torques): an
independent code path from the batch kernels' one call per run over all runs in
parallel and the batch's own torque and balance columns. Equality is
``np.array_equal`` (bits), never a tolerance.
"""

import math

import numba as nb
import numpy as np
import pytest

import spatial_pendulum as sp
from spatial_pendulum.errors import ParameterError, SolverError
from spatial_pendulum.integrate import SOLVERS
from spatial_pendulum.integrate.signatures import EVENT_SIGNATURE
from spatial_pendulum.model.compiled import Model
from spatial_pendulum.model.forces import Forces, Friction, Torque
from spatial_pendulum.model.params import PendulumParams
from spatial_pendulum.simulation import batch as batch_module
from spatial_pendulum.simulation.batch import memory_cost, simulate_batch
from spatial_pendulum.simulation.simulate import FORCED_SYMPLECTIC
from spatial_pendulum.simulation.trajectory import FORCED_UNITS, STATE_NAMES

T_END = 1.0
OUT_DT = 0.01


def _seed():
    return PendulumParams.uniform_rods(mass1=1, length1=1, mass2=1, length2=1)


def _tilted():
    return PendulumParams.uniform_rods(mass1=1, length1=1, mass2=1, length2=1,
                                       tilt=math.radians(30))


@nb.njit(EVENT_SIGNATURE)
def _user_law(t, y, p):  # a compiled law of the user's: u = -0.3 sin(theta) - 0.1 theta_dot
    return -0.3 * math.sin(y[0]) - 0.1 * y[2]


#: One of each kind of force, and the free pendulum, each with a state it acts on.
FORCES = {
    "friction": Forces(Friction(b1=0.2, b2=0.05, coulomb1=0.1, coulomb2=0.02)),
    "constant": Forces(torque1=Torque.constant(0.4, limit=0.3)),
    "table": Forces(Friction(b2=0.01), Torque.table([0.0, 0.3, 0.7], [0.0, 1.0, -0.5])),
    "feedback": Forces(torque1=Torque.state_feedback([-1.0, 20.0, -0.5, 2.0],
                                                     [0.0, math.pi, 0.0, 0.0], limit=2.0)),
    "energy": Forces(torque1=Torque.energy(2.0, limit=0.5)),
    "both joints": Forces(torque1=Torque.constant(0.1), torque2=Torque.table([0, 1], [0, 0.2])),
    "free": None,
}
STATES = [
    [0.0, 1.0, 0.5, 0.0],
    [0.2, 2.0, -0.5, 1.0],
    [0.0, 0.4, 0.0, 0.3],
    [0.0, math.pi - 0.2, 0.0, 0.0],
    [0.1, 0.3, 0.0, 0.5],
    [-0.3, 1.5, 1.0, -1.0],
    [0.0, 1.2, 0.0, 0.0],
]
METHODS = {"rk4": {"dt": 1e-3}, "dop853": {}, "vern9": {"rtol": 1e-9, "atol": 1e-9}}


def assert_same_run(ds, i, run):
    """Trajectory i of the Dataset is ``run``, bit for bit: state, invariants, the
    forced columns (0 where no force acts), the counts and the message."""
    k = run.t.size
    assert np.array_equal(ds["t"].values[:k], run.t)
    for j, name in enumerate(STATE_NAMES):
        assert np.array_equal(ds[name].values[i, :k], run.y[:, j]), name
        assert np.isnan(ds[name].values[i, k:]).all()
    assert np.array_equal(ds.energy.values[i, :k], run.energy)
    assert np.array_equal(ds.p_theta.values[i, :k], run.p_theta)
    if run.forced:
        assert np.array_equal(ds.work.values[i, :k], run.work)
        assert np.array_equal(ds.dissipation.values[i, :k], run.dissipation)
        assert np.array_equal(ds.torque_theta.values[i, :k], run.torque[:, 0])
        assert np.array_equal(ds.torque_phi.values[i, :k], run.torque[:, 1])
        assert float(ds.energy_balance_error[i]) == run.energy_balance_error
    else:  # nothing acts: no work, no dissipation, the balance error is the drift
        for name in ("work", "dissipation", "torque_theta", "torque_phi"):
            assert (ds[name].values[i, :k] == 0.0).all(), name
        assert float(ds.energy_balance_error[i]) == run.energy_drift
    assert int(ds.status[i]) == run.status
    assert str(ds.message.values[i]) == run.message
    assert (int(ds.nfev[i]), int(ds.nsteps[i]), int(ds.nrejected[i])) == (
        run.nfev, run.nsteps, run.nrejected)


@pytest.mark.parametrize("method", list(METHODS))
def test_each_forced_trajectory_is_simulate_to_the_bit(method, asym_params):
    """Friction, a constant (saturated), a table, state feedback, the energy law,
    torques on both joints and the free pendulum in one batch, on three geometries."""
    opts = METHODS[method]
    forces = list(FORCES.values())
    params = [_seed(), _tilted(), asym_params, _seed(), _tilted(), asym_params, _seed()]
    ds = simulate_batch(params, STATES, T_END, method=method, output_dt=OUT_DT,
                        forces=forces, **opts)
    assert ds.sizes == {"trajectory": len(forces), "t": round(T_END / OUT_DT) + 1}
    for i, (p, y0, f) in enumerate(zip(params, STATES, forces, strict=True)):
        run = sp.simulate(p, y0, T_END, method=method, output_dt=OUT_DT, forces=f, **opts)
        assert run.status == 0 and run.forced == (f is not None)
        assert_same_run(ds, i, run)
    # the torques acted: the saturated constant and feedback at their limits, the
    # energy law changing with the state
    assert (ds.torque_theta.values[1] == 0.3).all()
    assert np.max(np.abs(ds.torque_theta.values[3])) == 2.0
    assert np.ptp(ds.torque_theta.values[4]) > 0.01


def test_one_forces_for_every_run_and_a_model_with_forces(asym_params):
    """One Forces broadcast over states; a Model brings its forces; a sequence of
    Models brings each its own."""
    f = FORCES["feedback"]
    ds = simulate_batch(Model(_seed(), f), STATES[:3], 0.5, method="dop853", output_dt=0.05)
    same = simulate_batch(_seed(), STATES[:3], 0.5, method="dop853", output_dt=0.05,
                          forces=f)
    assert ds.identical(same)
    for i in range(3):
        assert_same_run(ds, i, sp.simulate(_seed(), STATES[i], 0.5, output_dt=0.05,
                                           forces=f))
    models = [Model(_tilted(), FORCES["energy"]), _seed(), Model(asym_params)]
    ds = simulate_batch(models, STATES[3], 0.5, method="rk4", dt=1e-3, output_dt=0.05)
    for i, m in enumerate(models):
        assert_same_run(ds, i, sp.simulate(m, STATES[3], 0.5, method="rk4", dt=1e-3,
                                           output_dt=0.05))
    # one parameter set, one state, many forces
    many = [Forces(Friction(b1=b)) for b in (0.0, 0.1, 0.2)]
    ds = simulate_batch(_seed(), STATES[0], 0.5, forces=many, output_dt=0.05)
    assert ds.sizes["trajectory"] == 3 and ds.joints_b1.values.tolist() == [0.0, 0.1, 0.2]
    for i, f in enumerate(many):
        assert_same_run(ds, i, sp.simulate(_seed(), STATES[0], 0.5, forces=f,
                                           output_dt=0.05))


def test_rk4_fast_path_serves_the_free_runs_of_a_forced_batch(monkeypatch):
    """Samples on step ends: the free runs take the SoA lanes, the forced ones the
    address path; both are simulate's bits."""
    monkeypatch.setattr(batch_module, "PATHS", type(batch_module.PATHS)())
    forces = [None, FORCES["friction"], None, FORCES["table"]]
    ds = simulate_batch(_seed(), STATES[:4], 0.5, method="rk4", dt=1e-3, output_dt=0.01,
                        forces=forces)
    assert batch_module.PATHS == {("soa", "vertical"): 2, ("address", ""): 2}
    for i, f in enumerate(forces):
        assert_same_run(ds, i, sp.simulate(_seed(), STATES[i], 0.5, method="rk4", dt=1e-3,
                                           output_dt=0.01, forces=f))


def test_a_law_of_the_user_runs_one_by_one_with_simulate_s_bits(monkeypatch):
    """A Torque.law: that run through simulate's plan (an exception in the user's
    code fails it as it fails simulate), the others on the kernel."""
    calls = []
    one_by_one = batch_module._one_by_one

    def spy(*args, **kwargs):
        calls.append(kwargs["rows"].tolist())
        return one_by_one(*args, **kwargs)

    monkeypatch.setattr(batch_module, "_one_by_one", spy)
    forces = [FORCES["friction"], Forces(torque1=Torque.law(_user_law, limit=0.2)), None]
    ds = simulate_batch(_tilted(), STATES[:3], 0.5, method="dop853", output_dt=0.05,
                        forces=forces)
    assert calls == [[1]]
    for i, f in enumerate(forces):
        assert_same_run(ds, i, sp.simulate(_tilted(), STATES[i], 0.5, output_dt=0.05,
                                           forces=f))
    assert ds.torque_kind.values.tolist() == ["none", "function", "none"]
    # the law at the initial state (0.2, 2.0, -0.5, 1.0), within the limit; numba's sin
    # and Python's agree to an ulp or two
    expected = -0.3 * math.sin(0.2) - 0.1 * -0.5
    assert np.isclose(ds.torque_theta.values[1, 0], expected, rtol=1e-14, atol=0)


def test_a_failing_forced_run_leaves_the_others(asym_params):
    """RK4 with a step too large for a stiff feedback: that run fails where simulate's
    fails, with its message; the others are unaffected."""
    stiff = Forces(torque1=Torque.state_feedback([0.0, 0.0, 400.0, 0.0], [0, 0, 0, 0]))
    forces = [FORCES["friction"], stiff, FORCES["constant"]]
    ds = simulate_batch(_seed(), STATES[:3], 1.0, method="rk4", dt=0.05, output_dt=0.05,
                        forces=forces)
    statuses = []
    for i, f in enumerate(forces):
        run = sp.simulate(_seed(), STATES[i], 1.0, method="rk4", dt=0.05, output_dt=0.05,
                          forces=f)
        statuses.append(run.status)
        assert_same_run(ds, i, run)
    assert statuses[1] < 0 and statuses[0] == statuses[2] == 0, statuses


def test_workers_change_no_bit():
    forces = [FORCES[k] for k in ("friction", "feedback", "energy", "table")]
    one = simulate_batch(_tilted(), STATES[:4], 0.5, forces=forces, output_dt=0.05,
                         workers=1)
    threads = min(2, int(nb.config.NUMBA_NUM_THREADS))  # two where numba has them
    two = simulate_batch(_tilted(), STATES[:4], 0.5, forces=forces, output_dt=0.05,
                         workers=threads)
    assert one.identical(two)


def test_forced_dataset_layout():
    """The forced columns have the names and units of Trajectory.to_xarray; the
    forces are coordinates named like a configuration's keys."""
    forces = [FORCES["feedback"], FORCES["friction"]]
    ds = simulate_batch(_seed(), STATES[:2], 0.2, method="rk4", dt=0.01, output_dt=0.1,
                        forces=forces)
    one = sp.simulate(_seed(), STATES[0], 0.2, method="rk4", dt=0.01, output_dt=0.1,
                      forces=forces[0]).to_xarray()
    for name in FORCED_UNITS:
        assert ds[name].dims == ("trajectory", "t")
        assert ds[name].attrs == one[name].attrs, name
    assert ds.energy_balance_error.dims == ("trajectory",)
    assert ds.energy_balance_error.attrs["units"] == "J"
    assert ds.joints_b1.values.tolist() == [0.0, 0.2]
    assert ds.joints_b1.attrs["units"] == "N m s/rad"
    assert ds.joints_coulomb2.attrs["units"] == "N m"
    assert ds.joints_smoothing1.values.tolist() == [1e-2, 1e-2]
    assert ds.torque_kind.values.tolist() == ["state_feedback", "none"]
    assert ds.torque_limit.values[0] == 2.0 and math.isnan(ds.torque_limit.values[1])
    assert ds.torque2_kind.values.tolist() == ["none", "none"]
    assert ds.attrs["forced"] == 1
    free = simulate_batch(_seed(), STATES[:2], 0.2, method="rk4", dt=0.01, output_dt=0.1,
                          forces=[None, Forces()])  # nothing acts: the free Dataset
    assert "work" not in free and "forced" not in free.attrs and "joints_b1" not in free.coords


@pytest.mark.parametrize("method", [m for m, cls in SOLVERS.items() if cls.symplectic])
def test_a_symplectic_method_refuses_forces_with_simulate_s_line(method):
    opts = {"dt": 0.01}
    with pytest.raises(SolverError) as batch_err:
        simulate_batch(_seed(), STATES[:2], 0.5, method=method, forces=FORCES["friction"],
                       **opts)
    with pytest.raises(SolverError) as single_err:
        sp.simulate(_seed(), STATES[0], 0.5, method=method, forces=FORCES["friction"],
                    **opts)
    assert str(batch_err.value) == str(single_err.value)
    assert str(batch_err.value) == FORCED_SYMPLECTIC.format(method=method)
    # forces of which none acts are the free pendulum: the method runs
    simulate_batch(_seed(), STATES[:2], 0.1, method=method, forces=Forces(), **opts)


def test_taylor_refuses_forces_with_simulate_s_line():
    with pytest.raises(SolverError) as single_err:
        sp.simulate(_seed(), STATES[0], 0.5, method="taylor", forces=FORCES["constant"])
    with pytest.raises(SolverError) as batch_err:
        simulate_batch(_seed(), STATES[:2], 0.5, method="taylor",
                       forces=[None, FORCES["constant"]])
    assert str(batch_err.value) == f"trajectory 1: {single_err.value}"


@pytest.mark.parametrize(("kwargs", "error", "message"), [
    ({"forces": "friction"}, ParameterError, "forces must be a Forces, or a sequence of "
                                             "them .one per trajectory., got str"),
    ({"forces": []}, ParameterError, "forces must hold at least one Forces"),
    ({"forces": [Forces(), 3]}, ParameterError, r"forces\[1\] must be a Forces"),
    ({"forces": [Forces()] * 3}, SolverError, r"forces must be one Forces for every "
                                              r"trajectory or one per trajectory \(2\), got 3"),
    ({"params": Model(_seed(), FORCES["constant"]), "forces": FORCES["friction"]},
     SolverError, "give the forces once: the Model has forces already"),
])
def test_bad_forces_one_line(kwargs, error, message):
    args = {"params": _seed(), "initial_states": STATES[:2], "t_end": 1.0, **kwargs}
    with pytest.raises(error, match=message) as info:
        simulate_batch(args.pop("params"), args.pop("initial_states"), args.pop("t_end"),
                       **args)
    assert "\n" not in str(info.value)


def test_memory_cost_of_a_forced_batch():
    """10 values a sample with forces (state 4, work, dissipation, energy, p_theta,
    two torques), 6 without; the forced parameter vector counts twice."""
    free = memory_cost(1000, 101, 14)
    forced = memory_cost(1000, 101, 30, forced=True)
    assert forced.nbytes - free.nbytes == 1000 * (101 * 4 + 2 * 16) * 8
    assert "10 values (the state, work, dissipation, energy, p_theta, torques)" in forced.detail
    assert "6 values (the state, energy, p_theta)" in free.detail


def test_the_benchmark_runs_and_checks_its_bits():
    """benchmarks/batch_forced.py on 4 gains over 0.2 s: it asserts the batch's final
    states and torques equal to the loop's; its figures are ratios of the two."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "benchmarks" / "batch_forced.py"
    spec = importlib.util.spec_from_file_location("batch_forced_benchmark", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    out = module.main(["--n", "4", "--t-end", "0.2", "--rounds", "1"])
    for method in ("rk4", "dop853"):
        assert out[f"{method}_ratio_1"] == out[f"{method}_loop_s"] / out[f"{method}_batch_1_s"]


@pytest.mark.parametrize("method", ["rk4", "dop853"])
def test_a_motor_in_a_batch_is_simulate_to_the_bit(method, asym_params):
    """A DC motor on joint 1 (made up: R = 2 ohm, k_t = k_e = 0.5, 24 V) with its
    law's voltage: unpowered (the back EMF alone), a constant 30 V clipped at 24 V,
    state feedback in volts, the swing-up law (its pump's torque turned into volts)
    and friction besides; each run simulate's bits, the torque column the motor's
    k_t (V - k_e theta_dot) / R."""
    from spatial_pendulum.analysis import control as C
    from spatial_pendulum.model.motor import Motor

    motor = Motor(2.0, 0.5, 0.5, 24.0)
    g = C.swing_up_gains(Model(_seed(), Forces(motor=motor)), motor.torque_limit, 2.5)
    swing = Torque.swing_up(g.energy_gain, (-1.0, 50.0, -1.0, 5.0), (0.0, math.pi, 0, 0),
                            math.radians(20.0), None, arm_inertia=g.arm_inertia,
                            pump_limit=g.pump_limit, centre_rate=g.centre_rate,
                            centre_damping=g.centre_damping)
    forces = [Forces(motor=motor),
              Forces(torque1=Torque.constant(30.0), motor=motor),
              Forces(Friction(b1=0.01), Torque.state_feedback([-1.0, 50.0, -1.0, 5.0],
                                                              [0.0, math.pi, 0.0, 0.0]),
                     motor=motor),
              Forces(Friction(b2=0.01), swing, motor=motor)]
    params = [_seed(), _tilted(), asym_params, _seed()]
    states = STATES[:4]
    opts = METHODS[method]
    ds = simulate_batch(params, states, T_END, method=method, output_dt=OUT_DT,
                        forces=forces, **opts)
    for i, (p, y0, f) in enumerate(zip(params, states, forces, strict=True)):
        run = sp.simulate(p, y0, T_END, method=method, output_dt=OUT_DT, forces=f, **opts)
        assert run.status == 0 and run.forced
        assert_same_run(ds, i, run)
    # the unpowered motor brakes the arm: torque -k_t k_e / R theta_dot
    np.testing.assert_array_equal(ds.torque_theta.values[0],
                                  motor.torque(0.0, ds.theta_dot.values[0]))
    # 30 V clipped at 24 V
    np.testing.assert_array_equal(ds.torque_theta.values[1],
                                  motor.torque(24.0, ds.theta_dot.values[1]))
    assert np.ptp(ds.torque_theta.values[3]) > 0.01  # the swing-up law acted
