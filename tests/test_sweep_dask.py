"""``spatial-pendulum sweep --scheduler``: the same sweep on a real
``dask.distributed.LocalCluster`` (two worker processes on loopback) gives the
local run's bits, variable by variable; a worker killed while its chunk runs is
survived (the scheduler reruns the chunk), with every point exactly once."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from distributed import Client, LocalCluster  # a dependency of the package: no skip

from spatial_pendulum.cli.main import main

pytestmark = pytest.mark.slow  # a cluster of two processes: about 10-30 s a test

#: Two tilts (specialised and general equations), an amplitude axis, every quantity
#: but the exponent; chunk = 3 gives 4 tasks over 12 points.
SWEEP = """\
preset = "seed"

[solver]
method = "rk4"
dt = 1e-3
t_end = 1.0
output_dt = 0.05

[sweep]
record = ["final_state", "energy_drift", "max_abs_phi", "period"]
chunk = 3

[sweep.vary]
initial.phi = {start = 0.2, stop = 2.8, num = 6}
model.tilt = [0.0, 40.0]
"""

#: Slow chunks, for the killed worker: 8 tasks of 2 points, each point a
#: two-trajectory Lyapunov exponent of the plane double pendulum over 60 s with
#: RK4 at dt = 1e-3 (about 1 s a task on this machine).
SLOW = """\
preset = "double-physical"

[solver]
method = "rk4"
dt = 1e-3
t_end = 60.0
output_dt = 1.0

[sweep]
record = ["final_state", "max_abs_phi", "lyapunov"]
chunk = 2

[sweep.vary]
initial.theta = {start = 0.5, stop = 2.5, num = 16}
"""


@pytest.fixture(scope="module")
def cluster():
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=":0") as c, Client(c) as client:
        yield c, client


def load(path: Path) -> xr.Dataset:
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        return ds.load()


def assert_same_bits(a: xr.Dataset, b: xr.Dataset) -> None:
    assert set(a.variables) == set(b.variables)
    for name in a.variables:
        x, y = a[name].values, b[name].values
        assert x.dtype == y.dtype, name
        assert np.array_equal(x, y, equal_nan=x.dtype.kind == "f"), name
    assert a.attrs == b.attrs


def test_the_cluster_gives_the_local_runs_bits(cluster, tmp_path, capsys):
    c, _ = cluster
    sweep = tmp_path / "s.toml"
    sweep.write_text(SWEEP)
    assert main(["sweep", str(sweep), "--out", str(tmp_path / "local"), "--quiet"]) == 0
    code = main(["sweep", str(sweep), "--out", str(tmp_path / "dask"), "--scheduler",
                 c.scheduler_address])
    out, err = capsys.readouterr()
    assert code == 0, err
    assert "12 points on 2 Dask workers" in out
    assert err == ""  # no progress bar off a terminal
    local, dask = load(tmp_path / "local" / "sweep.nc"), load(tmp_path / "dask" / "sweep.nc")
    assert_same_bits(local, dask)
    assert local.sizes["trajectory"] == 12
    assert np.isfinite(local["period"].values[local["model_tilt"].values == 0]).all()


def test_a_worker_killed_mid_sweep_is_survived(cluster, tmp_path):
    """The command runs in its own process; this one watches the scheduler and
    kills the process of a worker while it runs a chunk of the sweep."""
    c, client = cluster
    sweep = tmp_path / "slow.toml"
    sweep.write_text(SLOW)
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "spatial_pendulum", "sweep", str(sweep), "--out",
         str(tmp_path / "dask"), "--scheduler", c.scheduler_address],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    killed = None
    try:
        deadline = time.monotonic() + 300  # the first chunk may compile the kernels
        while killed is None and time.monotonic() < deadline and proc.poll() is None:
            processing = client.processing()
            busy = [w for w, keys in processing.items()
                    if any(str(k).startswith("sweep-") for k in keys)]
            if busy:
                pids = client.run(os.getpid, workers=busy[:1])
                (pid,) = pids.values()
                time.sleep(0.3)  # inside the chunk, not at its start
                os.kill(pid, signal.SIGKILL)
                killed = pid
            else:
                time.sleep(0.05)
        out, err = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert killed is not None, "no chunk was seen running"
    assert proc.returncode == 0, err
    assert killed not in client.run(os.getpid).values()  # the nanny started a new one
    assert "16 points on" in out
    dask = load(tmp_path / "dask" / "sweep.nc")
    # every point exactly once, in order, each with the local run's bits
    assert np.array_equal(dask["trajectory"].values, np.arange(16))
    assert main(["sweep", str(sweep), "--out", str(tmp_path / "local"), "--quiet"]) == 0
    assert_same_bits(load(tmp_path / "local" / "sweep.nc"), dask)
    assert (dask["status"].values == 0).all()
    assert np.isfinite(dask["lambda_max"].values).all()


def test_a_scheduler_without_workers_one_line(tmp_path, capsys):
    sweep = tmp_path / "s.toml"
    sweep.write_text(SWEEP)
    with LocalCluster(n_workers=0, processes=True, host="127.0.0.1",
                      dashboard_address=":0") as c:
        address = c.scheduler_address
        code = main(["sweep", str(sweep), "--out", str(tmp_path / "out"), "--scheduler",
                     address, "--connect-timeout", "1"])
    out, err = capsys.readouterr()
    message = (f"--scheduler {address!r}: the scheduler has no workers (none joined within "
               f"1 s); start some with dask worker {address}")
    assert (code, out, err) == (2, "", f"spatial-pendulum: error: {message}\n")
    assert not (tmp_path / "out").exists()
