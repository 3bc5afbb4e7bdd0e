"""Sweeps with forces on the joints: friction and torque laws in the base case, their
numbers varied, each point ``simulate``'s bits; the records of a controller search
against their hand computation from the per-point trajectories; the checks of a
varied force value at and one past its limit, with the configuration's own message;
the records that hold for the free pendulum only, refused."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from spatial_pendulum.cli.main import main
from spatial_pendulum.errors import ConfigError
from spatial_pendulum.io.config import from_dict
from spatial_pendulum.io.sweep import load_sweep, point_forces, sweep_from_dict
from spatial_pendulum.reports.sweep import run_local
from spatial_pendulum.simulation.simulate import simulate

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "sweeps" / "qube_gain_search.toml"

#: The QUBE rig (examples/furuta_qube_servo2.toml) balanced by state feedback: two
#: gains on a grid, short RK4 runs; [control] of the base stays (the control study's).
GAINS = f"""\
config = "{ROOT / 'examples' / 'furuta_qube_servo2.toml'}"

[torque]
kind = "feedback"
law = "state_feedback"
gain = [-10.0, 122.2, -5.479, 11.21]
reference = [0.0, 3.141592653589793, 0.0, 0.0]

[solver]
method = "rk4"
dt = 1e-3
t_end = 0.6
output_dt = 0.01

[sweep]
record = ["final_state", "energy_balance_error", "max_abs_theta", "max_abs_phi",
          "max_torque"]

[sweep.vary]
torque."gain[1]" = [60.0, 180.0]
torque."gain[3]" = {{start = 4.0, stop = 16.0, num = 2}}
joints.b1 = [0.0, 1e-4]
"""

#: The seed with friction and a constant torque on both joints, DOP853.
FRICTION = """\
preset = "seed"

[joints]
b1 = 0.1
coulomb2 = 0.05

[torque]
kind = "constant"
value = 0.5

[torque2]
kind = "table"
file = "u2.csv"

[solver]
method = "dop853"
t_end = 0.5
output_dt = 0.05

[sweep]

[sweep.vary]
joints.b2 = [0.0, 0.2]
torque.value = [-1.0, 1.0]
torque2.limit = [0.05, 1.0]
initial.phi = [0.5]
"""


def write(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def load(path: Path) -> xr.Dataset:
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        return ds.load()


def assert_points_are_simulate(defn, ds, records):
    """Every point alone through ``simulate`` of its configuration (written as a file
    would be, the configuration's own forces): the same bits, and each record its
    hand computation from that trajectory."""
    values = defn.values()
    forces = point_forces(defn.config.forces, [(v.section, v.key) for v in defn.variables],
                          values)
    for i in range(ds.sizes["trajectory"]):
        cfg = defn.point_config(i, values)
        assert forces[i] == cfg.forces  # the runner's forces are the configuration's
        tr = simulate(cfg.model(), cfg.y0, **cfg.simulate_kwargs())
        assert tr.status == int(ds["status"].values[i]) == 0
        got = [ds[f"{k}_final"].values[i] for k in ("theta", "phi", "theta_dot", "phi_dot")]
        assert np.array_equal(np.array(got), tr.y[-1])
        if "max_abs_theta" in records:
            assert ds["max_abs_theta"].values[i] == np.max(np.abs(tr.y[:, 0]))
        if "max_abs_phi" in records:
            assert ds["max_abs_phi"].values[i] == np.max(np.abs(tr.y[:, 1]))
        if tr.forced:
            balance = (tr.energy - tr.energy[0]) - (tr.work - tr.dissipation)
            u = tr.torque
        else:  # no force acts at this point: the free pendulum, its drift
            balance, u = tr.energy - tr.energy[0], np.zeros((tr.t.size, 2))
        if "energy_balance_error" in records:
            assert ds["energy_balance_error"].values[i] == np.max(np.abs(balance))
        if "max_torque" in records:
            assert ds["max_torque_theta"].values[i] == np.max(np.abs(u[:, 0]))
            assert ds["max_torque_phi"].values[i] == np.max(np.abs(u[:, 1]))


def test_a_gain_grid_on_the_qube_is_simulate_of_each_point(tmp_path, capsys):
    sweep = write(tmp_path / "gains.toml", GAINS)
    code, _, err = run(capsys, "sweep", sweep, "--out", tmp_path / "out", "--quiet")
    assert code == 0, err
    ds = load(tmp_path / "out" / "sweep.nc")
    defn = load_sweep(sweep)
    assert defn.forced and defn.shape == (2, 2, 2)
    assert np.array_equal(ds["torque_gain_1"].values, np.repeat([60.0, 180.0], 4))
    # the QUBE's [motor]: the law gives the voltage, its gains in volts
    assert ds["torque_gain_1"].attrs["units"] == "V/rad"
    assert ds["torque_gain_3"].attrs["units"] == "V s/rad"
    assert ds["joints_b1"].attrs["units"] == "N m s/rad"
    assert_points_are_simulate(defn, ds, defn.record)
    # the search found something: the voltage saturated somewhere (the motor's
    # torque there k_t (+-10 V - k_e theta_dot) / R to the bit), the link stayed up
    motor = defn.config.forces.motor
    saturated = 0
    for i in range(ds.sizes["trajectory"]):
        cfg = defn.point_config(i, defn.values())
        tr = simulate(cfg.model(), cfg.y0, **cfg.simulate_kwargs())
        at_limit = [tr.torque[:, 0] == motor.torque(v, tr.y[:, 2]) for v in (10.0, -10.0)]
        saturated += int(np.any(at_limit[0] | at_limit[1]))
    assert 0 < saturated
    assert (np.abs(ds["phi_final"].values - math.pi) < 0.2).any()
    assert (ds["energy_balance_error"].values < 1e-6).all()


def test_friction_constant_and_table_torques_varied(tmp_path, capsys):
    write(tmp_path / "u2.csv", "t,u\n0,0\n0.2,0.3\n0.5,-0.1\n")
    sweep = write(tmp_path / "f.toml", FRICTION)
    defn = load_sweep(sweep)
    assert defn.record == ("final_state", "energy_balance_error", "max_abs_phi",
                           "max_torque")  # the default with forces
    code, _, err = run(capsys, "sweep", sweep, "--out", tmp_path / "out", "--quiet")
    assert code == 0, err
    ds = load(tmp_path / "out" / "sweep.nc")
    assert ds.sizes["trajectory"] == 8
    assert_points_are_simulate(defn, ds, defn.record)
    # the limit saturates the table's 0.3 N m at 0.05
    assert sorted(set(ds["max_torque_phi"].values.round(12).tolist())) == [0.05, 0.3]


def test_chunks_and_a_random_sample_of_gains_change_no_bit():
    data = tomllib.loads(GAINS)
    data["sweep"]["random"] = {"samples": 5, "seed": 3}
    data["sweep"]["vary"] = {"torque": {"gain[1]": {"low": 60.0, "high": 180.0},
                                        "reference[1]": {"mean": math.pi, "std": 0.01}}}
    defn = sweep_from_dict(data)
    one = run_local(defn, chunk=2)
    two = run_local(defn, chunk=5, workers=1)
    for key in one:
        assert np.array_equal(one[key], two[key], equal_nan=True), key
    values = defn.values()
    forces = point_forces(defn.config.forces, [(v.section, v.key) for v in defn.variables],
                          values)
    for i in range(5):
        cfg = defn.point_config(i, values)
        assert forces[i] == cfg.forces
        assert cfg.forces.torque1.gain[1] == values[i, 0]
        assert cfg.forces.torque1.reference[1] == values[i, 1]
        tr = simulate(cfg.model(), cfg.y0, **cfg.simulate_kwargs())
        assert one["max_torque_theta"][i] == np.max(np.abs(tr.torque[:, 0]))


def test_the_example_gain_search_runs_on_a_small_grid():
    """examples/sweeps/qube_gain_search.toml as written, its grid cut to 2 x 2 and its
    runs shortened (the file's own grid takes minutes)."""
    defn = load_sweep(EXAMPLE)
    assert defn.forced and defn.config.forces.torque1.kind == "state_feedback"
    assert defn.n_points >= 100
    data = tomllib.loads(EXAMPLE.read_text(encoding="utf-8"))
    for key, spec in data["sweep"]["vary"]["torque"].items():
        data["sweep"]["vary"]["torque"][key] = {**spec, "num": 2}
    data["solver"] = {**data.get("solver", {}), "t_end": 0.5}
    small = sweep_from_dict(data, base_dir=EXAMPLE.parent)
    assert small.n_points == 4
    res = run_local(small)
    ds = xr.Dataset({k: ("trajectory", v) for k, v in res.items() if k != "index"})
    assert_points_are_simulate(small, ds, small.record)


# ----------------------------------------------------------------- the checks
def _config_error(tables: dict) -> str:
    """The configuration's own message for tables (the base written as a file)."""
    with pytest.raises(ConfigError) as info:
        from_dict(tables)
    return str(info.value)


BASE = {"body1": {"mass": 1.0, "length": 1.0}, "body2": {"mass": 1.0, "length": 1.0},
        "solver": {"method": "rk4", "dt": 0.01, "t_end": 0.1}}


def _sweep(vary: dict, **tables) -> dict:
    return {**BASE, **tables, "sweep": {"vary": vary}}


@pytest.mark.parametrize(("section", "key", "table", "ok", "bad"), [
    ("joints", "b1", {}, 0.0, -5e-324),
    ("joints", "coulomb2", {}, 0.0, -5e-324),
    ("joints", "smoothing1", {}, 5e-324, 0.0),
    ("torque", "limit", {"kind": "constant", "value": 1.0}, 5e-324, 0.0),
    ("torque", "energy_gain", {"kind": "feedback", "law": "energy", "energy_gain": 1.0},
     0.0, -5e-324),
])
def test_a_varied_force_value_at_and_one_past_its_limit(section, key, table, ok, bad):
    """At the limit the sweep loads; one step past it is refused with the
    configuration's own message for that value."""
    tables = {"joints": {}} if section == "joints" else {section: table}
    sweep_from_dict(_sweep({section: {key: [1.0, ok]}}, **tables))
    with pytest.raises(ConfigError) as info:
        sweep_from_dict(_sweep({section: {key: [1.0, bad]}}, **tables))
    expected = _config_error({**BASE, section: {**table, key: bad}})
    assert str(info.value) == f"the point {section}.{key} = {bad:g}: {expected}"
    # a range reaching past the limit, and a random one, are refused the same way
    with pytest.raises(ConfigError, match="must be"):
        sweep_from_dict(_sweep({section: {key: {"start": bad, "stop": 1.0, "num": 3}}},
                               **tables))
    with pytest.raises(ConfigError, match="must be"):
        sweep_from_dict({**_sweep({section: {key: {"low": bad, "high": 1.0}}}, **tables),
                         "sweep": {"random": {"samples": 2, "seed": 0},
                                   "vary": {section: {key: {"low": bad, "high": 1.0}}}}})


@pytest.mark.parametrize(("data", "message"), [
    (_sweep({"initial": {"phi": [0.1]}}, joints={"b1": 0.1})
     | {"sweep": {"record": ["energy_drift"], "vary": {"initial": {"phi": [0.1]}}}},
     "[sweep] record 'energy_drift' holds for the free pendulum only, but the base case "
     "has forces on the joints: the torques' work and friction change the energy: record "
     "'energy_balance_error', E(t) - E(0) - (work - dissipation)"),
    (_sweep({"initial": {"phi": [0.1]}}, joints={"b1": 0.1})
     | {"sweep": {"record": ["period"], "vary": {"initial": {"phi": [0.1]}}}},
     "[sweep] record 'period' holds for the free pendulum only, but the base case has "
     "forces on the joints: the exact reduction holds for the free pendulum only"),
    (_sweep({"initial": {"phi": [0.1]}}, joints={"b1": 0.1})
     | {"sweep": {"record": ["lyapunov"], "vary": {"initial": {"phi": [0.1]}}}},
     "[sweep] record 'lyapunov' holds for the free pendulum only, but the base case has "
     "forces on the joints: the exponent is computed on the free pendulum's field"),
    (_sweep({"initial": {"phi": [0.1]}})
     | {"sweep": {"record": ["max_torque"], "vary": {"initial": {"phi": [0.1]}}}},
     "[sweep] record 'max_torque' needs forces on the joints ([joints], [torque]): no "
     "torque acts on the free pendulum"),
    (_sweep({"initial": {"phi": [0.1]}})
     | {"sweep": {"record": ["energy_balance_error"], "vary": {"initial": {"phi": [0.1]}}}},
     "[sweep] record 'energy_balance_error' needs forces on the joints ([joints], "
     "[torque]): the free pendulum's energy is conserved: record 'energy_drift'"),
    (_sweep({"joints": {"b1": [0.1]}}),
     "[sweep.vary] joints.b1 varies a force on the joints, but the base case has none of "
     "[joints], [torque], [torque2]: add [joints] to it"),
    (_sweep({"torque": {"value": [0.1]}}, joints={}),
     "the point torque.value = 0.1: [torque] value is not used by kind 'none'; its keys "
     "are limit"),
    (_sweep({"torque": {"reference[0]": [0.1]}},
            torque={"kind": "feedback", "law": "energy", "energy_gain": 1.0}),
     "[sweep.vary] torque.reference[0]: law 'energy' of [torque] reads reference[1] only "
     "(the upright angle); vary torque.\"reference[1]\""),
    (_sweep({"torque": {"gain[4]": [0.1]}}, torque={"kind": "constant", "value": 1.0}),
     "[sweep.vary]: unknown key 'gain[4]' in torque; did you mean 'gain[3]'? Valid keys: "
     "value, limit, energy_gain, gain[0], gain[1], gain[2], gain[3], reference[0], "
     "reference[1], reference[2], reference[3]"),
    (_sweep({"torque": {"reference[1]": [2e6]}},
            torque={"kind": "feedback", "law": "state_feedback", "gain": [0, 1, 0, 0]}),
     "[sweep.vary] torque.reference[1][0] must lie within +-1e+06 rad (the bound on "
     "angles: docs/errors.md), got 2000000.0"),
    ({**_sweep({"initial": {"phi": [0.1]}}, joints={"b1": 0.1}),
      "solver": {"method": "midpoint", "dt": 0.01, "t_end": 0.1}},
     "the base case: [solver] method 'midpoint' integrates the pendulum in canonical "
     "coordinates (q, p), which hold only without forces, but friction or a torque acts "
     "on a joint: use method 'dop853' or 'rk4'"),
])
def test_refusals_one_line(data, message):
    with pytest.raises(ConfigError) as info:
        sweep_from_dict(data)
    assert str(info.value) == message


@pytest.mark.slow
def test_a_forced_sweep_on_a_dask_cluster_is_the_local_runs_bits(tmp_path, capsys):
    """The per-point forces travel in the chunk's payload (a table torque's rows
    with it, not its file): a cluster of two processes gives the local bits."""
    from distributed import Client, LocalCluster

    write(tmp_path / "u2.csv", "t,u\n0,0\n0.2,0.3\n0.5,-0.1\n")
    sweep = write(tmp_path / "f.toml", FRICTION.replace("[sweep]\n", "[sweep]\nchunk = 3\n"))
    assert main(["sweep", str(sweep), "--out", str(tmp_path / "local"), "--quiet"]) == 0
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=":0") as c, Client(c):
        code = main(["sweep", str(sweep), "--out", str(tmp_path / "dask"), "--scheduler",
                     c.scheduler_address, "--quiet"])
    assert code == 0, capsys.readouterr().err
    a, b = load(tmp_path / "local" / "sweep.nc"), load(tmp_path / "dask" / "sweep.nc")
    assert set(a.variables) == set(b.variables)
    for name in a.variables:
        assert np.array_equal(a[name].values, b[name].values,
                              equal_nan=a[name].dtype.kind == "f"), name
    assert a.attrs == b.attrs


def test_a_torque_file_of_the_base_configuration_is_read_from_its_folder(tmp_path):
    """config = "rig/run.toml" with [torque] file = "u.csv" beside it: the sweep reads
    rig/u.csv (as the configuration alone does), and each point is simulate's."""
    rig = tmp_path / "rig"
    rig.mkdir()
    write(rig / "u.csv", "0,0\n0.1,0.2\n0.3,-0.2\n")
    write(rig / "run.toml", '[body1]\nmass = 1.0\nlength = 1.0\n[body2]\nmass = 1.0\n'
                            'length = 1.0\n[torque]\nkind = "table"\nfile = "u.csv"\n'
                            '[solver]\nmethod = "rk4"\ndt = 1e-2\nt_end = 0.3\n'
                            'output_dt = 0.05\n')
    sweep = write(tmp_path / "s.toml", 'config = "rig/run.toml"\n[sweep]\n[sweep.vary]\n'
                                       'torque.limit = [0.1, 1.0]\n')
    defn = load_sweep(sweep)
    assert defn.base["torque"]["file"] == str(Path("rig") / "u.csv")
    assert defn.config.forces.torque1.values == (0.0, 0.2, -0.2)
    res = run_local(defn)
    ds = xr.Dataset({k: ("trajectory", v) for k, v in res.items() if k != "index"})
    assert_points_are_simulate(defn, ds, defn.record)
    assert ds["max_torque_theta"].values.tolist() == [0.1, 0.2]
