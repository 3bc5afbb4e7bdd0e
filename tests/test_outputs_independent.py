"""Every column and summary field of ``simulate``'s outputs (CSV, NetCDF, the JSON
metadata) checked against a source other than the writer's: each column by name
against the attribute of :func:`spatial_pendulum.simulate`'s Trajectory (``theta``,
``phi_dot``, ``energy``, ``p_theta``, ``work``, ...; never ``Trajectory.columns()``,
which the writers share), the energy and p_theta recomputed from the state columns
with the independent formulas of ``helpers.independent_energy_p_theta`` (numpy
rotation matrices of docs/theory.md, complex-step velocities: nothing of the
package's derivation), and the summary fields recomputed from the columns.

Issue 17's surviving mutation, the energy written into the ``p_theta`` column,
fails ``test_csv_columns_by_name`` and ``test_netcdf_columns_by_name`` here.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import h5netcdf
import numpy as np
import pytest
import xarray as xr

from helpers import SEED, independent_energy_p_theta, independent_mass_matrix
from spatial_pendulum import simulate
from spatial_pendulum.cli.main import main
from spatial_pendulum.io.config import load_config

#: Tilted fixed axis, skew joint axes, every inertia term: p_theta is not conserved
#: and differs from the energy everywhere, so no two columns can stand in for
#: each other.
CONFIG = """\
[body1]
mass = 0.7
length = 0.45
com = 0.2
inertia_z = 0.013

[body2]
mass = 0.3
length = 0.6
com = 0.35
inertia = [0.002, 0.011, 0.012]

[model]
tilt = 20.0
axis_angle = 70.0

[initial]
theta = 0.1
phi = 1.0
theta_dot = 0.5
phi_dot = -0.3

[solver]
method = "dop853"
rtol = 1e-10
atol = 1e-10
t_end = 2.0
output_dt = 0.01
"""

#: The same with viscous friction on both joints and a constant torque on joint 1.
FORCED = CONFIG + """
[joints]
b1 = 0.05
b2 = 0.02

[torque]
kind = "constant"
value = 0.1
"""

STATE = ("theta", "phi", "theta_dot", "phi_dot")
COLUMNS = ["t", *STATE, "energy", "p_theta"]
FORCED_COLUMNS = [*COLUMNS, "work", "dissipation", "torque_theta", "torque_phi"]


def _by_name(traj) -> dict[str, np.ndarray]:
    """The Trajectory's own attributes, by column name (not ``traj.columns()``)."""
    out = {"t": traj.t, "theta": traj.theta, "phi": traj.phi,
           "theta_dot": traj.theta_dot, "phi_dot": traj.phi_dot,
           "energy": traj.energy, "p_theta": traj.p_theta}
    if traj.work is not None:
        out.update(work=traj.work, dissipation=traj.dissipation,
                   torque_theta=traj.torque[:, 0], torque_phi=traj.torque[:, 1])
    return out


def _read_csv(path: Path) -> dict[str, np.ndarray]:
    with path.open() as fh:
        rows = list(csv.reader(fh))
    data = np.array(rows[1:], dtype=float)
    return {name: data[:, i] for i, name in enumerate(rows[0])}


def _run(tmp_path: Path, text: str, fmt: str) -> tuple[Path, object]:
    cfg_path = tmp_path / "run.toml"
    cfg_path.write_text(text, encoding="utf-8")
    out = tmp_path / f"run.{'nc' if fmt == 'netcdf' else 'csv'}"
    assert main(["simulate", str(cfg_path), "--out", str(out), "--format", fmt,
                 "--quiet"]) == 0
    cfg = load_config(cfg_path)
    traj = simulate(cfg.params, cfg.y0, **cfg.simulate_kwargs(), forces=cfg.forces)
    return out, traj


def _check_columns(cols: dict[str, np.ndarray], traj, names: list[str]) -> None:
    assert list(cols) == names
    ref = _by_name(traj)
    for name in names:
        # repr() floats and float64 NetCDF round-trip exactly: equal to the bit
        np.testing.assert_array_equal(cols[name], ref[name], err_msg=name)
    # energy and p_theta recomputed from the file's own state columns: the formulas
    # agree to rounding (|E| ~ 2 J, |p_theta| ~ 0.3 kg m^2/s: measured differences
    # <= 9e-16); 1e-13 is ~100x that, while swapping or mis-scaling a column
    # (energy in p_theta: differences ~ 1 J) fails by 10 orders of magnitude.
    y = np.column_stack([cols[n] for n in STATE])
    energy, p_theta = independent_energy_p_theta(traj.params, y)
    np.testing.assert_allclose(cols["energy"], energy, rtol=0, atol=1e-13)
    np.testing.assert_allclose(cols["p_theta"], p_theta, rtol=0, atol=1e-13)
    assert np.ptp(cols["p_theta"]) > 1e-3  # tilted axis: p_theta is not constant


def _check_summary(meta: dict, cols: dict[str, np.ndarray], traj) -> None:
    """The summary's fields, recomputed from the columns (and the run's counts from
    the Trajectory of simulate)."""
    s = meta["summary"]
    e, p = cols["energy"], cols["p_theta"]
    assert s["status"] == 0 and s["method"] == "dop853"
    assert s["samples"] == cols["t"].size == 201
    assert s["t_final"] == cols["t"][-1] == 2.0
    assert (s["nfev"], s["nsteps"], s["nrejected"]) == (traj.nfev, traj.nsteps,
                                                        traj.nrejected)
    assert s["energy_initial"] == e[0]
    assert s["energy_drift"] == np.max(np.abs(e - e[0]))
    assert s["p_theta_conserved"] is False  # tilt 20 degrees: gravity torques z1
    assert "p_theta_drift" not in s  # its change is physics, not an error
    assert s["p_theta_initial"] == p[0]
    assert s["p_theta_range"] == [p.min(), p.max()]
    assert meta["columns"] == list(cols)
    assert meta["units"] == {"t": "s", "theta": "rad", "phi": "rad", "theta_dot": "rad/s",
                             "phi_dot": "rad/s", "energy": "J", "p_theta": "kg m^2/s",
                             **({"work": "J", "dissipation": "J", "torque_theta": "N m",
                                 "torque_phi": "N m"} if "work" in cols else {})}


def test_independent_formulas_equal_the_hand_formulas_of_theory_md():
    """The reference itself, checked: for the paper's geometry (tilt 0, axis angle
    pi/2) theory.md gives A, B, C by hand; E = 1/2 (A td^2 + 2 B td pd + C pd^2)
    - M2 g xi2 cos(phi) and p_theta = A td + B pd. Products of O(10) numbers:
    rounding ~1e-14; measured differences <= 2e-15."""
    params = SEED.params
    b1, b2 = params.body1, params.body2
    jx, jy, jz = params.effective_inertia2
    k = b2.mass * b2.com**2 + jy - jx
    rng = np.random.default_rng(17)
    y = rng.uniform(-3, 3, size=(40, 4))
    _, ph, td, pd = y.T
    a = b1.inertia_z + b1.mass * b1.com**2 + b2.mass * b1.length**2 + jx + k * np.sin(ph)**2
    b = b2.mass * b1.length * b2.com * np.cos(ph)
    c = jz + b2.mass * b2.com**2
    energy = (0.5 * (a * td**2 + 2 * b * td * pd + c * pd**2)
              - b2.mass * params.g * b2.com * np.cos(ph))
    energy_ref, p_ref = independent_energy_p_theta(params, y)
    np.testing.assert_allclose(energy_ref, energy, rtol=0, atol=1e-13)
    np.testing.assert_allclose(p_ref, a * td + b * pd, rtol=0, atol=1e-13)
    m = independent_mass_matrix(params, 0.0, 0.0)  # test_linear's hand values
    np.testing.assert_allclose(m, [[4 / 3, 0.5], [0.5, 1 / 3]], rtol=0, atol=1e-15)


def test_csv_columns_by_name(tmp_path):
    out, traj = _run(tmp_path, CONFIG, "csv")
    cols = _read_csv(out)
    _check_columns(cols, traj, COLUMNS)
    meta = json.loads(out.with_name("run.csv.json").read_text())
    _check_summary(meta, cols, traj)


def test_netcdf_columns_by_name(tmp_path):
    out, traj = _run(tmp_path, CONFIG, "netcdf")
    with xr.open_dataset(out, engine="h5netcdf") as ds:
        assert list(ds.data_vars) == COLUMNS[1:]
        cols = {"t": ds["t"].values, **{n: ds[n].values for n in COLUMNS[1:]}}
        meta = json.loads(ds.attrs["metadata_json"])
        attrs = dict(ds.attrs)
    _check_columns(cols, traj, COLUMNS)
    _check_summary(meta, cols, traj)
    assert json.loads(out.with_name("run.nc.json").read_text()) == meta
    # the global attributes of the run, against the columns too
    assert attrs["energy_drift"] == np.max(np.abs(cols["energy"] - cols["energy"][0]))
    assert (attrs["nfev"], attrs["nsteps"]) == (traj.nfev, traj.nsteps)
    with h5netcdf.File(out, "r") as f:  # raw, as ncdump -h shows them
        units = {n: f.variables[n].attrs["units"] for n in COLUMNS}
    assert units == meta["units"]


def test_to_xarray_columns_by_name():
    cfg = load_config_text(CONFIG)
    traj = simulate(cfg.params, cfg.y0, **cfg.simulate_kwargs(), forces=cfg.forces)
    ds = traj.to_xarray()
    cols = {"t": ds["t"].values, **{n: ds[n].values for n in COLUMNS[1:]}}
    _check_columns(cols, traj, COLUMNS)
    assert ds.attrs["energy_drift"] == np.max(np.abs(traj.energy - traj.energy[0]))
    assert list(ds.attrs["p_theta_range"]) == [traj.p_theta.min(), traj.p_theta.max()]


def load_config_text(text: str):
    import tomllib

    from spatial_pendulum.io.config import from_dict

    return from_dict(tomllib.loads(text))


@pytest.mark.parametrize("fmt", ["csv", "netcdf"])
def test_forced_columns_by_name_and_by_quadrature(tmp_path, fmt):
    """A forced run's extra columns: by name against the Trajectory; the torques are
    the configured ones (0.1 N m on joint 1, none on joint 2); work and dissipation
    recomputed from the state columns: W = int u theta_dot dt = u (theta - theta0) for
    the constant torque, exact (integrated alongside theta by the same linear
    combinations: measured 6e-17, bound 1e-15), and D = int (b1 theta_dot^2 +
    b2 phi_dot^2) dt by Simpson's rule on the 0.01 s samples (its h^4 error: measured
    5.4e-10 J at t = 2 s, bound 2e-9), while a sign error or a missing joint changes
    them by 1e-3 J or more. And the energy balance E - E0 = W - D with the
    independent energy."""
    from scipy.integrate import simpson

    out, traj = _run(tmp_path, FORCED, fmt)
    if fmt == "csv":
        cols = _read_csv(out)
        meta = json.loads(out.with_name("run.csv.json").read_text())
    else:
        with xr.open_dataset(out, engine="h5netcdf") as ds:
            cols = {"t": ds["t"].values, **{n: ds[n].values for n in FORCED_COLUMNS[1:]}}
            meta = json.loads(ds.attrs["metadata_json"])
    _check_columns(cols, traj, FORCED_COLUMNS)
    _check_summary(meta, cols, traj)
    np.testing.assert_array_equal(cols["torque_theta"], np.full(201, 0.1))
    np.testing.assert_array_equal(cols["torque_phi"], np.zeros(201))
    t, td, pd = cols["t"], cols["theta_dot"], cols["phi_dot"]
    work = 0.1 * (cols["theta"] - cols["theta"][0])  # a constant torque: exact
    dissipation = simpson(0.05 * td**2 + 0.02 * pd**2, x=t)
    assert cols["work"][0] == cols["dissipation"][0] == 0.0
    np.testing.assert_allclose(cols["work"], work, rtol=0, atol=1e-15)
    np.testing.assert_allclose(cols["dissipation"][-1], dissipation, rtol=0, atol=2e-9)
    assert abs(work[-1]) > 1e-3 and dissipation > 1e-3  # both act
    # rtol 1e-10 per step: the balance holds to ~1e-10 J (measured 2.2e-10; bound 1e-9)
    y = np.column_stack([cols[n] for n in STATE])
    energy, _ = independent_energy_p_theta(traj.params, y)
    np.testing.assert_allclose(energy - energy[0], cols["work"] - cols["dissipation"],
                               rtol=0, atol=1e-9)
    s = meta["summary"]
    assert s["forced"] is True
    assert s["work"] == cols["work"][-1] and s["dissipation"] == cols["dissipation"][-1]
    balance = (cols["energy"] - cols["energy"][0]) - (cols["work"] - cols["dissipation"])
    assert s["energy_balance_error"] == np.max(np.abs(balance))


def test_energy_drift_is_the_largest_change_of_the_energy_array():
    """Trajectory.energy_drift and p_theta_drift, directly: max |E - E0| recomputed from
    the energy array (and from an energy recomputed from the states), on a run whose
    drift is far from zero (RK4 at dt 0.05: 4.7e-3 J)."""
    traj = simulate(SEED.params, SEED.y0, 3.0, method="rk4", dt=0.05, output_dt=0.05)
    e = traj.energy
    assert traj.energy_drift == float(np.max(np.abs(e - e[0])))
    assert traj.p_theta_drift == float(np.max(np.abs(traj.p_theta - traj.p_theta[0])))
    energy, _ = independent_energy_p_theta(traj.params, traj.y)
    # the drift is 4.7e-3 J; the formulas agree to ~1e-15 J (measured difference of
    # the drifts 4e-16 J, 1e-13 relative): rel 1e-11
    assert traj.energy_drift == pytest.approx(np.max(np.abs(energy - energy[0])),
                                              rel=1e-11, abs=0)
    assert traj.energy_drift > 1e-6
    # the largest change, not the last one nor a signed one
    k = int(np.argmax(np.abs(e - e[0])))
    assert traj.energy_drift == abs(e[k] - e[0]) and math.isfinite(traj.energy_drift)
