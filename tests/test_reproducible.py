"""Reproducibility: identical inputs give byte-identical outputs, and every output
carries its metadata (package version, parameters, method, tolerances and a
SHA-256 of the inputs) so that a file says how to make it again.

The integrators are deterministic (no threads, no random numbers, a fixed order
of floating-point operations) and the CSV holds every float as ``repr``, which
round-trips exactly: two runs must agree to the byte, not to a tolerance.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from spatial_pendulum import simulate
from spatial_pendulum._version import __version__
from spatial_pendulum.cli.main import main
from spatial_pendulum.io.config import load_config

CONFIG = """\
# a tilted, asymmetric pendulum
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
method = "dop853"
rtol = 1e-9
atol = 1e-9
t_end = 2.0
output_dt = 0.01
"""

#: The same inputs written differently: other order, comments, ints for floats.
CONFIG_REWRITTEN = """\
[solver]
output_dt = 0.01
t_end = 2
atol = 1e-9
rtol = 1e-9
method = "dop853"

[initial]
theta_dot = 0.5   # rad/s
phi = 1

[model]
axis_angle = 70
tilt = 20

[body2]
inertia = [0.002, 0.011, 0.012]
com = 0.35
length = 0.6
mass = 0.3

[body1]
inertia_z = 0.013
com = 0.2
length = 0.45
mass = 0.7
"""


def simulate_cli(folder: Path, text: str, *extra: str, name: str = "run.csv") -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "run.toml").write_text(text, encoding="utf-8")
    out = folder / name
    assert main(["simulate", str(folder / "run.toml"), "--out", str(out), "--quiet",
                 *extra]) == 0
    return out


def test_identical_inputs_give_byte_identical_csv_and_metadata(tmp_path):
    a = simulate_cli(tmp_path / "a", CONFIG)
    b = simulate_cli(tmp_path / "b", CONFIG)
    assert a.read_bytes() == b.read_bytes()
    meta_files = [x.with_name(x.name + ".json") for x in (a, b)]
    assert meta_files[0].read_bytes() == meta_files[1].read_bytes()
    assert len(a.read_text().splitlines()) == 1 + 201  # header + 0, 0.01, ..., 2.0


def test_the_same_inputs_written_differently_give_the_same_bytes(tmp_path):
    a = simulate_cli(tmp_path / "a", CONFIG)
    b = simulate_cli(tmp_path / "b", CONFIG_REWRITTEN)
    assert a.read_bytes() == b.read_bytes()
    meta_a = json.loads(a.with_name(a.name + ".json").read_text())
    meta_b = json.loads(b.with_name(b.name + ".json").read_text())
    assert meta_a["input_sha256"] == meta_b["input_sha256"]


def _by_name(traj) -> dict[str, np.ndarray]:
    """The output columns from the Trajectory's attributes, by name: not
    ``traj.columns()``, which the writers themselves use."""
    return {"t": traj.t, "theta": traj.theta, "phi": traj.phi, "theta_dot": traj.theta_dot,
            "phi_dot": traj.phi_dot, "energy": traj.energy, "p_theta": traj.p_theta}


def test_csv_round_trips_the_floats_exactly(tmp_path):
    out = simulate_cli(tmp_path, CONFIG)
    cfg = load_config(tmp_path / "run.toml")
    traj = simulate(cfg.params, cfg.y0, **cfg.simulate_kwargs())
    header = out.read_text().splitlines()[0].split(",")
    data = np.loadtxt(out, delimiter=",", skiprows=1)
    ref = _by_name(traj)
    assert header == list(ref)
    for i, name in enumerate(header):
        np.testing.assert_array_equal(data[:, i], ref[name], err_msg=name)
    # energy and p_theta differ (tilted axis): a swapped column cannot pass
    assert np.max(np.abs(ref["energy"] - ref["p_theta"])) > 1.0


def _check_metadata(meta: dict, cfg_path: Path) -> None:
    cfg = load_config(cfg_path)
    assert meta["package"] == "spatial-pendulum"
    assert meta["version"] == __version__
    assert meta["inputs"] == json.loads(json.dumps(cfg.inputs()))
    assert meta["inputs"]["body2"]["inertia"] == [0.002, 0.011, 0.012]
    assert meta["inputs"]["model"]["tilt"] == pytest.approx(20.0, rel=1e-15, abs=0)
    assert meta["method"] == "dop853"
    assert meta["settings"]["rtol"] == 1e-9 and meta["settings"]["atol"] == 1e-9
    assert meta["settings"]["t_end"] == 2.0 and meta["settings"]["output_dt"] == 0.01
    # the hash is SHA-256 of the canonical JSON of the inputs: recomputed here
    # independently of output.input_hash
    canonical = json.dumps(meta["inputs"], sort_keys=True, separators=(",", ":"))
    assert meta["input_sha256"] == hashlib.sha256(canonical.encode()).hexdigest()
    assert meta["summary"]["status"] == 0


def test_run_json_carries_the_metadata(tmp_path):
    out = simulate_cli(tmp_path, CONFIG)
    meta = json.loads(out.with_name(out.name + ".json").read_text())
    _check_metadata(meta, tmp_path / "run.toml")


def test_netcdf_attributes_carry_the_metadata(tmp_path):
    out = simulate_cli(tmp_path, CONFIG, "--format", "netcdf", name="run.nc")
    with xr.open_dataset(out, engine="h5netcdf") as ds:
        meta = json.loads(ds.attrs["metadata_json"])
        _check_metadata(meta, tmp_path / "run.toml")
        assert ds.attrs["method"] == "dop853" and int(ds.attrs["status"]) == 0
        assert ds["energy"].attrs["units"] == "J"
        # the same numbers as the CSV of the same inputs, exactly
        csv = simulate_cli(tmp_path / "csv", CONFIG)
        data = np.loadtxt(csv, delimiter=",", skiprows=1)
        header = csv.read_text().splitlines()[0].split(",")
        assert header == ["t", *ds.data_vars]
        for i, name in enumerate(header):
            np.testing.assert_array_equal(ds[name].values, data[:, i], err_msg=name)
    # the metadata file beside it says the same
    assert json.loads(out.with_name(out.name + ".json").read_text()) == meta


def test_changed_inputs_change_the_hash(tmp_path):
    a = simulate_cli(tmp_path / "a", CONFIG)
    b = simulate_cli(tmp_path / "b", CONFIG.replace("phi = 1.0", "phi = 1.0000000001"))
    hash_a = json.loads(a.with_name(a.name + ".json").read_text())["input_sha256"]
    hash_b = json.loads(b.with_name(b.name + ".json").read_text())["input_sha256"]
    assert hash_a != hash_b
    assert a.read_bytes() != b.read_bytes()
