"""``spatial-pendulum sweep``, local runs: the sweep file (grid, seeded random
sample, base case from a preset, a file or tables), the recorded quantities against
independent references, the output (NetCDF with the sweep file and its hash, the
JSON beside it), and every class of bad input through the command line (one line,
exit 2, nothing written)."""

from __future__ import annotations

import hashlib
import json
import math
import socket
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from scipy.integrate import quad

import rigid_body
from spatial_pendulum.cli.main import main
from spatial_pendulum.io.sweep import load_sweep
from spatial_pendulum.simulation.simulate import simulate

ROOT = Path(__file__).resolve().parents[1]
G = 9.81

#: The seed with a short RK4 run: 3 amplitudes x 2 tilts (one vertical, one not).
GRID = """\
preset = "seed"

[solver]
method = "rk4"
dt = 2e-3
t_end = 0.5
output_dt = 0.05

[sweep]
record = ["final_state", "energy_drift", "max_abs_phi", "period"]

[sweep.vary]
initial.phi = {start = 0.2, stop = 2.6, num = 3}
model.tilt = [0.0, 25.0]
"""


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def write(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def grid_run(tmp_path_factory):
    """The GRID sweep run once through the command line: (definition, dataset, JSON)."""
    d = tmp_path_factory.mktemp("grid")
    sweep = write(d / "grid.toml", GRID)
    assert main(["sweep", str(sweep), "--out", str(d / "out"), "--quiet"]) == 0
    with xr.open_dataset(d / "out" / "sweep.nc", engine="h5netcdf") as ds:
        ds.load()
    meta = json.loads((d / "out" / "sweep.json").read_text())
    return load_sweep(sweep), ds, meta, sweep


def test_the_grid_is_the_product_of_its_axes_first_slowest(grid_run):
    defn, ds, _, _ = grid_run
    assert ds.sizes["trajectory"] == 6
    phi = np.repeat(np.linspace(0.2, 2.6, 3), 2)
    tilt = np.tile([0.0, 25.0], 3)
    assert np.array_equal(ds["initial_phi"].values, phi)
    assert np.array_equal(ds["model_tilt"].values, tilt)
    assert ds["initial_phi"].attrs["units"] == "rad"
    assert ds["model_tilt"].attrs["units"] == "degree"
    assert defn.shape == (3, 2)


def test_final_state_and_max_phi_are_those_of_simulate_of_each_point(grid_run):
    """Each point alone through ``simulate`` (its configuration written as a file
    would be): the same bits."""
    defn, ds, _, _ = grid_run
    for i in range(ds.sizes["trajectory"]):
        cfg = defn.point_config(i)
        assert cfg.y0[1] == ds["initial_phi"].values[i]
        tr = simulate(cfg.params, cfg.y0, **cfg.simulate_kwargs())
        assert tr.status == 0
        got = [ds[f"{k}_final"].values[i] for k in ("theta", "phi", "theta_dot", "phi_dot")]
        assert np.array_equal(np.array(got), tr.y[-1])
        assert ds["max_abs_phi"].values[i] == np.max(np.abs(tr.y[:, 1]))
        # the drift recomputed here from the run's samples: largest |E(t) - E(0)|
        model = cfg.model()
        energy = np.array([model.energy(np.ascontiguousarray(y)) for y in tr.y])
        assert ds["energy_drift"].values[i] == np.max(np.abs(energy - energy[0]))
        # and with the energy of the independent kinematics (tests/rigid_body.py): the
        # two energies agree to ~1e-15 J (O(10) J, a few ulp), so their drifts to 1e-13
        e_ind = np.array([rigid_body.energy(y, cfg.params) for y in tr.y])
        np.testing.assert_allclose(ds["energy_drift"].values[i],
                                   np.max(np.abs(e_ind - e_ind[0])), rtol=0, atol=1e-13)
    assert np.array_equal(ds["status"].values, np.zeros(6, dtype=np.int32))


def _seed_period(phi0: float) -> float:
    """The period of phi of the seed (two uniform rods of 1 kg, 1 m, vertical axis)
    released from rest at phi0, by scipy quadrature of the energy integral.

    Derived here: with the arm along x and rod 2 turning about it, a point at s
    along rod 2 has |v|^2 = theta_dot^2 (L1^2 + s^2 sin^2 phi) + 2 L1 s cos(phi)
    theta_dot phi_dot + s^2 phi_dot^2, so M11 = 1/3 + 1 + sin^2(phi)/3, M12 =
    cos(phi)/2, M22 = 1/3, U = -(g/2) cos(phi). From rest p_theta = 0, and
    phi_dot^2 = 2 (E - U) / D with D = M22 - M12^2 / M11. With sin(phi/2) =
    sin(phi0/2) sin(u) the integral over a quarter period is smooth:
    T = 4 int_0^{pi/2} 2 sqrt(D) / (cos(phi/2) sqrt(2 g)) du.
    """
    k = math.sin(phi0 / 2)

    def f(u: float) -> float:
        phi = 2 * math.asin(k * math.sin(u))
        m11 = 1 / 3 + 1 + math.sin(phi) ** 2 / 3
        d = 1 / 3 - (math.cos(phi) / 2) ** 2 / m11
        return 2 * math.sqrt(d) / (math.cos(phi / 2) * math.sqrt(2 * G))

    value, err = quad(f, 0.0, math.pi / 2, epsabs=0.0, epsrel=1e-13, limit=200)
    assert err < 1e-12
    return 4 * value


def test_period_against_a_quadrature_nan_where_the_axis_is_tilted(grid_run):
    _, ds, _, _ = grid_run
    period = ds["period"].values
    tilt = ds["model_tilt"].values
    assert np.isnan(period[tilt != 0]).all()  # the exact reduction needs a vertical axis
    for phi0, got in zip(ds["initial_phi"].values[tilt == 0], period[tilt == 0], strict=True):
        # the quadrature is good to 1e-13 relative (its own error bound, checked
        # above); analysis.exact is good to a few ulp: 1e-12 leaves a margin of 10
        np.testing.assert_allclose(got, _seed_period(float(phi0)), rtol=1e-12, atol=0)


def test_the_file_holds_the_sweep_definition_and_its_hash(grid_run):
    _, ds, meta, sweep = grid_run
    raw = sweep.read_bytes()
    assert ds.attrs["sweep_toml"] == raw.decode()
    assert ds.attrs["sweep_sha256"] == hashlib.sha256(raw).hexdigest()
    assert json.loads(ds.attrs["metadata_json"])["inputs"]["sha256"] == ds.attrs["sweep_sha256"]
    assert meta["summary"]["points"] == 6 and meta["summary"]["failed"] == 0
    assert meta["inputs"]["variables"][0] == {"name": "initial.phi", "kind": "linspace",
                                              "start": 0.2, "stop": 2.6, "num": 3}
    assert ds.attrs["Conventions"] == "CF-1.10"


def test_a_random_sample_is_numpys_default_rng_of_the_seed(tmp_path, capsys):
    sweep = write(tmp_path / "r.toml", """\
preset = "seed"
[solver]
method = "rk4"
dt = 5e-3
t_end = 0.1
[sweep]
record = ["max_abs_phi"]
random = {samples = 7, seed = 42}
[sweep.vary]
initial.phi = {low = 0.1, high = 1.0}
body1.mass = {mean = 1.0, std = 0.05}
""")
    code, _, err = run(capsys, "sweep", sweep, "--out", tmp_path / "o", "--quiet")
    assert code == 0, err
    rng = np.random.default_rng(42)
    phi = rng.uniform(0.1, 1.0, size=7)
    mass = rng.normal(1.0, 0.05, size=7)
    with xr.open_dataset(tmp_path / "o" / "sweep.nc", engine="h5netcdf") as ds:
        assert np.array_equal(ds["initial_phi"].values, phi)
        assert np.array_equal(ds["body1_mass"].values, mass)
        assert ds.attrs["sweep_mode"] == "random"
        # each point: its values written into the preset; com follows the default
        defn = load_sweep(sweep)
        cfg = defn.point_config(3)
        assert cfg.params.body1.mass == mass[3]
        tr = simulate(cfg.params, cfg.y0, **cfg.simulate_kwargs())
        assert ds["max_abs_phi"].values[3] == np.max(np.abs(tr.y[:, 1]))


def test_defaults_of_the_base_follow_the_varied_values(tmp_path):
    """A varied length moves the default com and moments, as in a file."""
    defn = load_sweep(write(tmp_path / "l.toml", """\
preset = "seed"
[sweep]
[sweep.vary]
body2.length = [0.5, 2.0]
"""))
    cfg = defn.point_config(1)
    assert cfg.params.body2.com == 1.0
    assert cfg.params.body2.inertia == (0.0, 4.0 / 12.0, 4.0 / 12.0)


def test_chunking_and_threads_do_not_change_the_bits(tmp_path):
    from spatial_pendulum.reports.sweep import run_local

    defn = load_sweep(write(tmp_path / "c.toml", GRID))
    a = run_local(defn)
    b = run_local(defn, chunk=1, workers=1)
    c = run_local(defn, chunk=4)
    for k in a:
        assert np.array_equal(a[k], b[k], equal_nan=True), k
        assert np.array_equal(a[k], c[k], equal_nan=True), k


def test_the_lyapunov_exponent_is_chaos_max_lyapunov_of_the_point(tmp_path, capsys):
    from spatial_pendulum.chaos import max_lyapunov
    from spatial_pendulum.simulation.simulate import solver_for

    sweep = write(tmp_path / "l.toml", """\
preset = "double-physical"
[solver]
method = "rk4"
dt = 1e-2
t_end = 4.0
[sweep]
record = ["lyapunov"]
lyapunov = {d0 = 1e-8, dt_renorm = 0.5}
[sweep.vary]
initial.theta = [0.5, 2.0]
""")
    code, _, err = run(capsys, "sweep", sweep, "--out", tmp_path / "o", "--quiet")
    assert code == 0, err
    defn = load_sweep(sweep)
    with xr.open_dataset(tmp_path / "o" / "sweep.nc", engine="h5netcdf") as ds:
        for i in range(2):
            cfg = defn.point_config(i)
            want = max_lyapunov(cfg.model().system(), cfg.y0, t_total=4.0, d0=1e-8,
                                dt_renorm=0.5, solver=solver_for("rk4", 4.0, dt=1e-2))
            assert ds["lambda_max"].values[i] == want


#: Every method of SOLVERS (checked against it below), with its options in a sweep.
METHODS = {"rk4": "dt = 1e-2", "dop853": "rtol = 1e-9\natol = 1e-9",
           "midpoint": "dt = 1e-2", "gauss4": "dt = 1e-2", "gauss6": "dt = 2e-2",
           "gauss8": "dt = 5e-2", "vern9": "rtol = 1e-9\natol = 1e-9",
           "taylor": "rtol = 1e-9\natol = 1e-9"}


def test_the_sweep_methods_are_every_solver():
    from spatial_pendulum.integrate import SOLVERS

    assert list(METHODS) == list(SOLVERS)
    import spatial_pendulum.io.sweep as sweep_module

    assert not hasattr(sweep_module, "SWEEP_METHODS")  # no list of the sweep's own


@pytest.mark.parametrize("method", list(METHODS))
def test_every_method_sweeps_each_point_as_simulate(method, tmp_path, capsys):
    """A sweep file with each method of SOLVERS runs through the command line, and
    every point is ``simulate`` of its configuration, bit for bit."""
    sweep = write(tmp_path / "m.toml", f"""\
preset = "seed"
[solver]
method = "{method}"
{METHODS[method]}
t_end = 0.5
output_dt = 0.05
[sweep]
record = ["final_state", "energy_drift", "max_abs_phi"]
[sweep.vary]
initial.phi = [0.3, 1.2]
model.tilt = [0.0, 20.0]
""")
    code, _, err = run(capsys, "sweep", sweep, "--out", tmp_path / "o", "--quiet")
    assert code == 0, err
    defn = load_sweep(sweep)
    assert defn.config.solver["method"] == method
    with xr.open_dataset(tmp_path / "o" / "sweep.nc", engine="h5netcdf") as ds:
        for i in range(4):
            cfg = defn.point_config(i)
            tr = simulate(cfg.params, cfg.y0, **cfg.simulate_kwargs())
            assert tr.status == 0
            got = [ds[f"{k}_final"].values[i] for k in ("theta", "phi", "theta_dot", "phi_dot")]
            assert np.array_equal(np.array(got), tr.y[-1])
            assert ds["max_abs_phi"].values[i] == np.max(np.abs(tr.y[:, 1]))
            assert ds["energy_drift"].values[i] == np.max(np.abs(tr.energy - tr.energy[0]))
            assert ds["status"].values[i] == 0


@pytest.mark.parametrize("method", list(METHODS))
def test_lyapunov_with_every_method_or_the_integrators_own_refusal(method, tmp_path, capsys):
    """Record 'lyapunov' integrates two trajectories as one system with no Jacobian
    or Taylor coefficients of its own: a method the integrator takes it with gives
    ``max_lyapunov`` of each point; one it refuses is refused before anything runs,
    in one line that quotes the integrator's own reason (no list of names)."""
    from spatial_pendulum.chaos import max_lyapunov
    from spatial_pendulum.chaos.tangent import pair_system
    from spatial_pendulum.errors import SolverError
    from spatial_pendulum.integrate import Integrator
    from spatial_pendulum.simulation.simulate import solver_for

    sweep = write(tmp_path / "l.toml", f"""\
preset = "double-physical"
[solver]
method = "{method}"
{METHODS[method]}
t_end = 2.0
[sweep]
record = ["lyapunov"]
lyapunov = {{d0 = 1e-8, dt_renorm = 0.5}}
[sweep.vary]
initial.theta = [0.5, 2.0]
""")
    defn = load_sweep(sweep)
    cfg = defn.config
    options = {k: v for k, v in cfg.solver.items() if k not in ("method", "t_end")}
    solver = solver_for(method, 2.0, **options)
    try:
        Integrator(pair_system(cfg.model().system()), solver,
                   np.concatenate([cfg.y0, cfg.y0]), 2.0)
        refusal = None
    except SolverError as exc:
        refusal = str(exc)
    code, _, err = run(capsys, "sweep", sweep, "--out", tmp_path / "o", "--quiet")
    if refusal is not None:
        assert (code, err) == (2, "spatial-pendulum: error: record 'lyapunov' integrates two "
                                  f"nearby trajectories, which method {method!r} cannot: "
                                  f"{refusal}\n")
        assert not (tmp_path / "o").exists()
        return
    assert code == 0, err
    with xr.open_dataset(tmp_path / "o" / "sweep.nc", engine="h5netcdf") as ds:
        for i in range(2):
            point = defn.point_config(i)
            want = max_lyapunov(point.model().system(), point.y0, t_total=2.0, d0=1e-8,
                                dt_renorm=0.5, solver=solver)
            assert ds["lambda_max"].values[i] == want
            assert math.isfinite(want)


def test_allow_large_runs_more_points_than_max_points(tmp_path, capsys):
    text = GRID.replace('record = ["final_state", "energy_drift", "max_abs_phi", "period"]',
                        'record = ["max_abs_phi"]\nmax_points = 5')
    sweep = write(tmp_path / "big.toml", text)
    code, _, err = run(capsys, "sweep", sweep, "--out", tmp_path / "o")
    assert code == 2 and "more than [sweep] max_points = 5" in err
    assert not (tmp_path / "o").exists()
    code, out, err = run(capsys, "sweep", sweep, "--out", tmp_path / "o", "--allow-large")
    assert code == 0, err
    assert "6 points locally" in out
    # no clobbering: a second run into the same folder is refused, --force replaces
    code, _, err = run(capsys, "sweep", sweep, "--out", tmp_path / "o", "--allow-large")
    assert code == 2 and "exists; pass --force" in err
    assert run(capsys, "sweep", sweep, "--out", tmp_path / "o", "--allow-large",
               "--force", "--quiet")[0] == 0


def test_the_example_sweep_file_loads():
    defn = load_sweep(ROOT / "examples" / "sweeps" / "seed_amplitudes.toml")
    assert defn.n_points == 10_000
    assert defn.config.solver["method"] == "rk4"


# ----------------------------------------------------------------- bad input
BASE = 'preset = "seed"\n[solver]\nmethod = "rk4"\ndt = 1e-2\nt_end = 0.1\n'
VARY = '[sweep.vary]\ninitial.phi = [0.1, 0.2]\n'

#: (sweep file text, the exact message after "spatial-pendulum: error: F: "), each
#: quoted in docs/errors.md.
BAD = [
    # unknown keys
    (BASE + '[sweep]\nrecrod = ["energy_drift"]\n' + VARY,
     "unknown key 'recrod' in [sweep]; did you mean 'record'? Valid keys: record, "
     "max_points, chunk, random, vary, lyapunov"),
    ('presett = "seed"\n[sweep]\n' + VARY,
     "unknown section or key presett; did you mean 'preset'? Valid keys: preset, config, "
     "sweep, body1, body2, model, initial, solver, joints, torque, torque2, control"),
    (BASE + '[sweep]\n[sweep.vary]\ninitial.ph = [0.1]\n',
     "[sweep.vary]: unknown key 'ph' in initial; did you mean 'phi'? Valid keys: theta, "
     "phi, theta_dot, phi_dot"),
    (BASE + '[sweep]\n[sweep.vary]\nsolver.dt = [0.1]\n',
     "[sweep.vary]: unknown section solver; valid keys: body1, body2, model, initial, "
     "joints, torque, torque2"),
    (BASE + '[sweep]\n[sweep.vary]\ninitial.phi = {start = 0.1, stop = 1.0, n = 3}\n',
     "unknown key 'n' in [sweep.vary] initial.phi; did you mean 'num'? Valid keys: start, "
     "stop, num"),
    (BASE + '[sweep]\nrecord = ["period", "lyapnov"]\n' + VARY,
     "[sweep] record: unknown quantity 'lyapnov'; did you mean 'lyapunov'? Quantities: "
     "final_state, energy_drift, energy_balance_error, max_abs_theta, max_abs_phi, "
     "max_torque, period, lyapunov"),
    # empty ranges
    (BASE + '[sweep]\n[sweep.vary]\ninitial.phi = {start = 0.5, stop = 0.5, num = 3}\n',
     "[sweep.vary] initial.phi is an empty range: start = stop = 0.5 with num = 3; give "
     "start != stop, or num = 1"),
    (BASE + '[sweep]\n[sweep.vary]\ninitial.phi = []\n',
     "[sweep.vary] initial.phi is an empty list: give at least one value"),
    (BASE + '[sweep]\nrandom = {samples = 3, seed = 1}\n[sweep.vary]\n'
            'initial.phi = {low = 1.0, high = 0.5}\n',
     "[sweep.vary] initial.phi is an empty range: low = 1.0 must be < high = 0.5"),
    (BASE + '[sweep]\nrandom = {samples = 3, seed = 1}\n[sweep.vary]\n'
            'body1.mass = {mean = 1.0, std = 0.0}\n',
     "[sweep.vary] body1.mass is an empty range: std must be > 0, got 0.0"),
    (BASE + '[sweep]\n[sweep.vary]\n', "[sweep.vary] is empty: name at least one key to vary"),
    # non-finite values
    (BASE + '[sweep]\n[sweep.vary]\ninitial.phi = {start = 0.1, stop = inf, num = 3}\n',
     "[sweep.vary] initial.phi stop must be finite, got inf"),
    (BASE + '[sweep]\n[sweep.vary]\ninitial.phi = [0.1, nan]\n',
     "[sweep.vary] initial.phi[1] must be finite, got nan"),
    # wrong types
    (BASE + '[sweep]\n[sweep.vary]\ninitial.phi = ["pi/3"]\n',
     "[sweep.vary] initial.phi[0] must be a number, got 'pi/3' (str); expressions are not "
     "evaluated"),
    (BASE + '[sweep]\n[sweep.vary]\ninitial.phi = {start = 0.1, stop = 1.0, num = 2.5}\n',
     "[sweep.vary] initial.phi num must be an integer >= 1, got 2.5 (float)"),
    (BASE + '[sweep]\n[sweep.vary]\ninitial.phi = 0.3\n',
     "[sweep.vary] initial.phi must be a list of values or {start, stop, num}, got 0.3 "
     "(float)"),
    (BASE + '[sweep]\nrecord = "period"\n' + VARY,
     "[sweep] record must be a non-empty list of names (of final_state, energy_drift, "
     "energy_balance_error, max_abs_theta, max_abs_phi, max_torque, period, lyapunov), "
     "got 'period'"),
    (BASE + '[sweep]\nrandom = {samples = 3, seed = -1}\n[sweep.vary]\n'
            'initial.phi = {low = 0.1, high = 0.2}\n',
     "[sweep] random.seed must be an integer >= 0, got -1"),
    # grid and random mixed up
    (BASE + '[sweep]\n[sweep.vary]\ninitial.phi = {low = 0.1, high = 0.2}\n',
     "[sweep.vary] initial.phi is a random range, but [sweep] has no random = {samples = N, "
     "seed = S}: add it, or give a grid axis (a list of values or {start, stop, num})"),
    (BASE + '[sweep]\nrandom = {samples = 3, seed = 1}\n' + VARY,
     "[sweep.vary] initial.phi is a list (a grid axis), but [sweep] random draws the "
     "points: give {low, high} (uniform) or {mean, std} (normal)"),
    # too many points for the stated limits
    (BASE + '[sweep]\nmax_points = 1000\n[sweep.vary]\n'
            'initial.phi = {start = 0.1, stop = 1.0, num = 100}\n'
            'initial.theta = {start = 0.0, stop = 1.0, num = 100}\n',
     "the sweep has 10000 points, more than [sweep] max_points = 1000; raise max_points or "
     "pass --allow-large"),
    (BASE + '[sweep]\n[sweep.vary]\ninitial.phi = {start = 0.1, stop = 1.0, num = 2000}\n'
            'initial.theta = {start = 0.0, stop = 1.0, num = 1000}\n',
     "the sweep has 2000000 points, more than [sweep] max_points = 1000000; raise "
     "max_points or pass --allow-large"),
    # what the sweep cannot do, and points the configuration refuses
    (BASE + '[joints]\nb1 = 0.1\n[sweep]\nrecord = ["energy_drift"]\n' + VARY,
     "[sweep] record 'energy_drift' holds for the free pendulum only, but the base case "
     "has forces on the joints: the torques' work and friction change the energy: record "
     "'energy_balance_error', E(t) - E(0) - (work - dissipation)"),
    (BASE + '[sweep]\nrecord = ["max_torque"]\n' + VARY,
     "[sweep] record 'max_torque' needs forces on the joints ([joints], [torque]): no "
     "torque acts on the free pendulum"),
    (BASE + '[sweep]\n[sweep.vary]\njoints.b1 = [0.1]\n',
     "[sweep.vary] joints.b1 varies a force on the joints, but the base case has none of "
     "[joints], [torque], [torque2]: add [joints] to it"),
    (BASE + '[joints]\n[sweep]\n[sweep.vary]\njoints.b1 = [0.0, -5e-324]\n',
     "the point joints.b1 = -4.94066e-324: joints.b1 must be >= 0 N m s/rad, got -5e-324"),
    (BASE + '[torque]\nkind = "constant"\nvalue = 1.0\n[sweep]\n[sweep.vary]\n'
            'torque.limit = [0.0]\n',
     "the point torque.limit = 0: [torque] limit must be > 0 N m, got 0.0"),
    (BASE + '[joints]\n[sweep]\n[sweep.vary]\ntorque.value = [0.1]\n',
     "the point torque.value = 0.1: [torque] value is not used by kind 'none'; its keys "
     "are limit"),
    (BASE + '[torque]\nkind = "feedback"\nlaw = "energy"\nenergy_gain = 1.0\n[sweep]\n'
            '[sweep.vary]\ntorque."reference[0]" = [0.1]\n',
     "[sweep.vary] torque.reference[0]: law 'energy' of [torque] reads reference[1] only "
     "(the upright angle); vary torque.\"reference[1]\""),
    (BASE + '[sweep]\n[sweep.vary]\nbody1.mass = [1.0, -1.0]\n',
     "the point body1.mass = -1: body1.mass must be > 0 kg, got -1.0"),
    (BASE + '[sweep]\n', "[sweep] needs a table vary: the keys to vary, e.g. [sweep.vary] "
     "initial.phi = {start = 0.1, stop = 1.5, num = 50}"),
    ('preset = "seed"\n[solver]\nmethod = "euler"\n[sweep]\n' + VARY,
     "the base case: [solver] method must be one of rk4, dop853, midpoint, gauss4, gauss6, "
     "gauss8, vern9, taylor, got 'euler'"),
    ('preset = "sed"\n[sweep]\n' + VARY,
     "unknown preset 'sed'; did you mean 'seed'? presets: seed, double-mathematical, "
     "double-physical, tilted"),
]


@pytest.mark.parametrize(("text", "message"), BAD, ids=range(len(BAD)))
def test_bad_sweep_files_one_line_exit_2_nothing_written(text, message, tmp_path, capsys):
    sweep = write(tmp_path / "s.toml", text)
    out = tmp_path / "out"
    code, stdout, err = run(capsys, "sweep", sweep, "--out", out)
    assert (code, err) == (2, f"spatial-pendulum: error: {sweep}: {message}\n")
    assert stdout == ""
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.toml"]
    assert f"`{message}`" in (ROOT / "docs" / "errors.md").read_text(encoding="utf-8")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_an_unreachable_scheduler_one_line_within_seconds(tmp_path, capsys):
    sweep = write(tmp_path / "s.toml", BASE + "[sweep]\n" + VARY)
    address = f"tcp://127.0.0.1:{_free_port()}"  # nothing listens there
    t0 = time.perf_counter()
    code, stdout, err = run(capsys, "sweep", sweep, "--out", tmp_path / "out",
                            "--scheduler", address, "--connect-timeout", "2")
    elapsed = time.perf_counter() - t0
    assert code == 2 and stdout == ""
    assert err.startswith(f"spatial-pendulum: error: --scheduler {address!r}: no Dask "
                          "scheduler answered within 2 s (")
    assert err.count("\n") == 1
    assert elapsed < 10.0  # 2 s of timeout; the rest is the import of distributed
    assert not (tmp_path / "out").exists()


def test_bad_options_one_line(tmp_path, capsys):
    sweep = write(tmp_path / "s.toml", BASE + "[sweep]\n" + VARY)
    for argv, message in (
        (["--workers", "0"], "--workers must be >= 1, got 0"),
        (["--connect-timeout", "nan"], "--connect-timeout must be a finite number > 0 s, got "
                                       "nan"),
        (["--scheduler", "nonsense"],
         "--scheduler must be the address of a Dask scheduler, [tcp://]HOST:PORT (e.g. "
         "tcp://10.0.0.5:8786), got 'nonsense'"),
        (["--workers", "2", "--scheduler", "tcp://127.0.0.1:1"],
         "--workers sets the threads of a local run; with --scheduler the cluster's workers "
         "run the chunks: leave --workers out"),
    ):
        code, _, err = run(capsys, "sweep", sweep, "--out", tmp_path / "out", *argv)
        assert (code, err) == (2, f"spatial-pendulum: error: {message}\n")
        assert f"`{message}`" in (ROOT / "docs" / "errors.md").read_text(encoding="utf-8")
    assert not (tmp_path / "out").exists()


def test_a_random_point_the_checks_refuse_is_named_by_its_index(tmp_path, capsys):
    """Every point's parameters are checked together before anything runs; the
    first one refused is named by its index in the sweep, with the value drawn."""
    sweep = write(tmp_path / "s.toml", BASE + """\
[sweep]
random = {samples = 50, seed = 3}
[sweep.vary]
body1.mass = {mean = 0.5, std = 0.5}
""")
    mass = np.random.default_rng(3).normal(0.5, 0.5, size=50)
    first = int(np.flatnonzero(mass <= 0)[0])  # this seed draws some masses <= 0
    code, stdout, err = run(capsys, "sweep", sweep, "--out", tmp_path / "out")
    assert (code, stdout) == (2, "")
    assert err == (f"spatial-pendulum: error: point {first}: body1.mass must be > 0 kg, "
                   f"got {float(mass[first])!r}\n")
    assert not (tmp_path / "out").exists()


def test_a_failed_trajectory_is_nan_with_its_status(tmp_path, capsys):
    """A trajectory that runs out of its step budget (simulate says so too) has NaN
    quantities and the solver's negative status; the others are untouched."""
    sweep = write(tmp_path / "f.toml", """\
preset = "seed"
[solver]
method = "dop853"
rtol = 1e-12
atol = 1e-12
max_steps = 60
t_end = 1.0
[sweep]
record = ["final_state", "energy_drift", "max_abs_phi"]
[sweep.vary]
initial.phi_dot = [0.0, 40.0]
""")
    code, out, err = run(capsys, "sweep", sweep, "--out", tmp_path / "o")
    assert code == 0, err
    defn = load_sweep(sweep)
    want = [simulate(c.params, c.y0, **c.simulate_kwargs())
            for c in (defn.point_config(0), defn.point_config(1))]
    assert want[0].status == 0 and want[1].status < 0  # the fast one needs more steps
    with xr.open_dataset(tmp_path / "o" / "sweep.nc", engine="h5netcdf") as ds:
        assert ds["status"].values.tolist() == [0, want[1].status]
        assert ds["phi_final"].values[0] == want[0].y[-1, 1]
        for name in ("theta_final", "phi_final", "energy_drift", "max_abs_phi"):
            assert np.isnan(ds[name].values[1]), name
    assert "1 failed" in out
    assert json.loads((tmp_path / "o" / "sweep.json").read_text())["summary"]["failed"] == 1


def test_the_base_case_from_a_file_or_tables_with_overrides(tmp_path):
    cfg = write(tmp_path / "base.toml", (ROOT / "examples" / "tilted.toml").read_text())
    sub = tmp_path / "sweeps"
    sub.mkdir()
    defn = load_sweep(write(sub / "a.toml", """\
config = "../base.toml"
[model]
g = 3.7
[sweep]
[sweep.vary]
body2.inertia_x = [0.0, 0.01]
"""))
    from spatial_pendulum.io.config import load_config

    base = load_config(cfg)
    point = defn.point_config(1)
    assert point.params.g == 3.7  # the sweep file's table over the file's
    assert point.params.tilt == base.params.tilt
    assert point.params.body2.inertia[0] == 0.01
    assert point.params.body2.inertia[1:] == base.params.body2.inertia[1:]
    inline = load_sweep(write(tmp_path / "b.toml", """\
[body1]
mass = 2.0
length = 0.5
[body2]
mass = 1.0
length = 1.0
[sweep]
[sweep.vary]
model.axis_angle = {start = 30.0, stop = 90.0, num = 3}
"""))
    assert inline.point_config(0).params.axis_angle == math.radians(30.0)
    assert inline.point_config(2).params.body1.com == 0.25  # the default, half the length
