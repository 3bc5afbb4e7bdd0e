"""NetCDF outputs follow the CF-1.10 conventions, and every output's metadata names
the versions of Python and of the libraries that decide its bits.

Both NetCDF writers are checked: the streamed one of ``simulate --out run.nc``
(io/stream.py through io/runs.py) and ``Trajectory.to_xarray``. cf-xarray (from
PyPI) must find the time axis and the time coordinate from the attributes alone;
the attributes are read back raw through h5netcdf too, as ``ncdump -h`` lists them.
"""

from __future__ import annotations

import json
import math
import platform
from importlib import metadata as md
from pathlib import Path

import cf_xarray  # noqa: F401  (the .cf accessor; in the test group)
import h5py  # noqa: F401  (a runtime dependency: the NetCDF backend writes with it)
import numpy as np
import pytest
import xarray as xr

from spatial_pendulum._version import __version__
from spatial_pendulum.cli.main import main
from spatial_pendulum.io.config import load_config
from spatial_pendulum.io.output import write_netcdf
from spatial_pendulum.io.runs import run_config
from spatial_pendulum.simulation import cf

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
phi = 1.0
theta_dot = 0.5

[solver]
method = "rk4"
dt = 1e-3
t_end = 0.5
output_dt = 0.01
"""

COLUMNS = ("t", "theta", "phi", "theta_dot", "phi_dot", "energy", "p_theta")


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> dict[str, Path]:
    """The streamed file of the CLI and the file of ``to_xarray``, same inputs."""
    folder = tmp_path_factory.mktemp("cf")
    cfg_path = folder / "run.toml"
    cfg_path.write_text(CONFIG, encoding="utf-8")
    streamed = folder / "run.nc"
    assert main(["simulate", str(cfg_path), "--out", str(streamed), "--quiet"]) == 0
    in_memory = folder / "memory.nc"
    write_netcdf(in_memory, run_config(load_config(cfg_path)).to_xarray())
    return {"streamed": streamed, "to_xarray": in_memory, "config": cfg_path}


@pytest.mark.parametrize("which", ["streamed", "to_xarray"])
def test_cf_xarray_finds_the_time_axis_and_coordinate(files, which):
    with xr.open_dataset(files[which], engine="h5netcdf") as ds:
        assert ds.attrs["Conventions"] == "CF-1.10"
        assert ds.cf.axes == {"T": ["t"]}
        assert ds.cf.coordinates == {"time": ["t"]}
        assert ds.cf.standard_names == {"time": ["t"]}
        assert ds.cf["T"].name == "t" and ds.cf["time"].name == "t"
        np.testing.assert_array_equal(ds.cf["T"].values[[0, -1]], [0.0, 0.5])


@pytest.mark.parametrize("which", ["streamed", "to_xarray"])
def test_every_variable_has_long_name_and_units(files, which):
    with xr.open_dataset(files[which], engine="h5netcdf") as ds:
        assert set(ds.variables) == set(COLUMNS)
        for name in COLUMNS:
            attrs = ds[name].attrs
            assert attrs["long_name"] == cf.LONG_NAMES[name], name
            assert attrs["units"], name
        assert ds["t"].attrs["units"] == "s" and ds["t"].attrs["axis"] == "T"
        assert ds["phi_dot"].attrs["units"] == "rad/s"
        assert ds["energy"].attrs["units"] == "J"
        assert ds["t"].dtype == np.float64  # a duration in s: never decoded to dates


@pytest.mark.parametrize("which", ["streamed", "to_xarray"])
def test_global_attributes_are_readable_without_xarray(files, which):
    """Raw NetCDF attributes, as ``ncdump -h`` shows them: the conventions, the
    version, the paper, and the parameters in SI units and radians."""
    import h5netcdf

    with h5netcdf.File(files[which], "r") as f:
        attrs = dict(f.attrs)
        assert f.variables["t"].attrs["standard_name"] == "time"
    assert attrs["Conventions"] == "CF-1.10"
    assert attrs["title"] == cf.TITLE
    assert attrs["source"] == f"spatial-pendulum {__version__}"
    assert "Dynamical analysis of a 2-degrees of freedom spatial pendulum" in attrs["references"]
    assert attrs["body1_mass"] == 0.7 and attrs["body1_inertia_z"] == 0.013
    np.testing.assert_array_equal(attrs["body2_inertia"], [0.002, 0.011, 0.012])
    assert attrs["tilt"] == pytest.approx(math.radians(20.0), rel=1e-15, abs=0)
    assert attrs["axis_angle"] == pytest.approx(math.radians(70.0), rel=1e-15, abs=0)
    assert attrs["inertia_model"] == "full"
    assert "tilt: rad" in attrs["parameter_units"]
    assert attrs["initial_phi"] == 1.0 and attrs["initial_theta_dot"] == 0.5
    assert attrs["solver_method"] == "rk4" and attrs["solver_dt"] == 1e-3
    assert attrs["method"] == "rk4" and int(attrs["status"]) == 0


def test_both_writers_give_the_same_cf_attributes(files):
    """The streamed file adds its metadata and completeness flag, nothing else."""
    with xr.open_dataset(files["streamed"], engine="h5netcdf") as a, \
            xr.open_dataset(files["to_xarray"], engine="h5netcdf") as b:
        for name in COLUMNS:
            assert a[name].attrs == b[name].attrs, name
        shared = set(cf.global_attrs(load_config(files["config"]).params, None, {}))
        for key in shared:
            assert np.all(a.attrs[key] == b.attrs[key]), key
        np.testing.assert_array_equal(a["phi_dot"].values, b["phi_dot"].values)


def test_every_output_names_the_versions_that_decide_its_bits(files):
    meta = json.loads(files["streamed"].with_name("run.nc.json").read_text())
    assert meta["versions"] == {
        "python": platform.python_version(),
        "numpy": md.version("numpy"),
        "numba": md.version("numba"),
        "llvmlite": md.version("llvmlite"),
        "scipy": md.version("scipy"),
    }
    with xr.open_dataset(files["streamed"], engine="h5netcdf") as ds:
        assert json.loads(ds.attrs["metadata_json"])["versions"] == meta["versions"]


def test_csv_metadata_names_the_versions_and_stays_byte_identical(tmp_path):
    outs = []
    for name in ("a", "b"):
        (tmp_path / name).mkdir()
        cfg = tmp_path / name / "run.toml"
        cfg.write_text(CONFIG, encoding="utf-8")
        out = tmp_path / name / "run.csv"
        assert main(["simulate", str(cfg), "--out", str(out), "--quiet"]) == 0
        outs.append(out.with_name("run.csv.json").read_bytes())
    assert outs[0] == outs[1]
    assert json.loads(outs[0])["versions"]["numba"] == md.version("numba")
