"""Real faults, made here as root: a small tmpfs that fills, signals sent by process
id, two processes writing the same output, device nodes, symbolic links, a full or
closed standard output. Every command runs as a separate process (a crash, a signal
or an exit status is the process's), through ``python -m spatial_pendulum``."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "paper.toml"


def config(folder: Path, *, t_end: float = 1.0, dt: float = 1e-3, output_dt: float = 0.01,
           initial: str = "phi = 1.0471975511965976", body1: str = "mass = 1.0") -> Path:
    path = folder / "run.toml"
    path.write_text(f"""
[body1]
{body1}
length = 1.0
[body2]
mass = 1.0
length = 1.0
[initial]
{initial}
[solver]
method = "rk4"
dt = {dt!r}
t_end = {t_end!r}
output_dt = {output_dt!r}
""")
    return path


def cli(*args: object, **kw) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "spatial_pendulum", *map(str, args)],
                          capture_output=True, text=True, timeout=300, **kw)


def start(*args: object, **kw) -> subprocess.Popen[str]:
    return subprocess.Popen([sys.executable, "-m", "spatial_pendulum", *map(str, args)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


def files(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


def one_line(err: str) -> str:
    assert err.count("\n") == 1 and "Traceback" not in err, err
    return err.rstrip("\n")


@contextlib.contextmanager
def tmpfs(folder: Path, size: str):
    folder.mkdir()
    proc = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(folder)],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here (needs root): {proc.stderr.strip()}")
    try:
        yield folder
    finally:
        subprocess.run(["umount", "-l", str(folder)], check=False)


# ------------------------------------------------------------------ full disk
@pytest.mark.parametrize("name", ["run.csv", "run.nc"])
def test_a_full_disk_is_one_line_and_leaves_nothing(tmp_path, name):
    """1e4 samples (~1.5 MB of CSV, 0.6 MB of NetCDF) into a 256 kB tmpfs: the write
    fails; one line naming the file, status 3, and the file system as it was. The
    NetCDF writer checks the room before HDF5 touches the disk (HDF5 crashed the
    process on a full disk: exit 139)."""
    cfg = config(tmp_path, t_end=10.0, output_dt=1e-3)
    with tmpfs(tmp_path / "small", "256k") as disk:
        out = disk / name
        proc = cli("simulate", cfg, "--out", out, "--quiet")
        assert proc.returncode == 3, proc.stderr
        assert one_line(proc.stderr) == (f"spatial-pendulum: failed: writing {str(out)!r} "
                                         "failed: No space left on device; no output written")
        assert files(disk) == []


def test_a_full_disk_for_the_metadata_restores_nothing_half(tmp_path):
    """The samples fit, the metadata does not: neither is left (all or nothing)."""
    cfg = config(tmp_path, t_end=1.0, output_dt=0.01)
    with tmpfs(tmp_path / "small", "20k") as disk:
        (disk / "filler").write_bytes(b"x" * (20 * 1024 - 2 * 4096 - 1))  # leave ~1 page
        proc = cli("simulate", cfg, "--out", disk / "run.csv", "--quiet")
        assert proc.returncode == 3, proc.stderr
        assert "No space left on device; no output written" in one_line(proc.stderr)
        assert files(disk) == ["filler"]


# -------------------------------------------------------------------- signals
@pytest.mark.parametrize(("sig", "code"), [(signal.SIGINT, 130), (signal.SIGTERM, 143),
                                           (signal.SIGHUP, 129)])
def test_a_signal_stops_the_run_and_removes_its_temporary_files(tmp_path, sig, code):
    cfg = config(tmp_path, t_end=1e4, dt=1e-4, output_dt=1e-3)  # 1e8 steps: minutes
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    proc = start("simulate", cfg, "--out", out_dir / "run.csv", "--quiet")
    _wait_for_rows(out_dir)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == code, err
    word = "interrupted" if sig == signal.SIGINT else f"stopped by {signal.Signals(sig).name}"
    assert one_line(err) == f"spatial-pendulum: {word}; no output written"
    assert files(out_dir) == []


def test_partial_keeps_a_labelled_file_on_sigterm(tmp_path):
    cfg = config(tmp_path, t_end=1e4, dt=1e-4, output_dt=1e-3)
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    proc = start("simulate", cfg, "--out", out_dir / "run.csv", "--quiet", "--partial")
    _wait_for_rows(out_dir)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err
    assert "stopped by SIGTERM; already written:" in one_line(err)
    assert files(out_dir) == ["run.csv", "run.csv.json"]
    meta = json.loads((out_dir / "run.csv.json").read_text())
    assert meta["complete"] is False and "interrupted" in meta["stopped"]["reason"]
    data = np.loadtxt(out_dir / "run.csv", delimiter=",", skiprows=1)
    # every row written is whole, and the file says where it stops
    assert data.shape[1] == 7 and data.shape[0] == meta["summary"]["samples"] > 1000
    assert data[-1, 0] == meta["stopped"]["last_sample"] < 1e4
    np.testing.assert_allclose(np.diff(data[:, 0]), 1e-3, rtol=1e-9, atol=0)


def _wait_for_rows(folder: Path, size: int = 1 << 20, timeout: float = 120.0) -> None:
    """Until the run's temporary output holds rows (it is past the compilation)."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        tmp = [p for p in folder.iterdir() if p.name.startswith(".sp-")]
        if any(p.stat().st_size > size for p in tmp if p.exists()):
            return
        time.sleep(0.05)
    raise AssertionError(f"no temporary output grew in {folder}: {files(folder)}")


# ----------------------------------------------------------------- clobbering
def test_two_runs_to_one_output_never_replace_each_other(tmp_path):
    """Two runs to one --out, no --force: one commits, the other writes nothing and
    says why in one line (the name was taken when it started, or when it came to
    commit); the file there is whole."""
    cfg = config(tmp_path, t_end=20.0, dt=1e-4, output_dt=0.01)
    out = tmp_path / "run.csv"
    procs = [start("simulate", cfg, "--out", out, "--quiet") for _ in range(2)]
    results = [(*p.communicate(timeout=300), p.returncode) for p in procs]
    assert sorted(r[2] for r in results) == [0, 2], results
    err = one_line(next(r[1] for r in results if r[2] == 2))
    assert "appeared while the run was going on; not replaced" in err or \
        "exists; pass --force to overwrite it" in err
    assert files(tmp_path) == ["run.csv", "run.csv.json", "run.toml"]
    assert len(out.read_text().splitlines()) == 2002  # header + 2001 samples


def test_an_output_that_appears_during_the_run_is_not_replaced(tmp_path):
    """The check at the start passed; the name is taken while the run goes on: the
    commit (a hard link, which fails on a taken name) refuses, and the other file
    stays as it is."""
    cfg = config(tmp_path, t_end=200.0, dt=1e-4, output_dt=1e-4)  # 2e6 samples
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    out = out_dir / "run.csv"
    proc = start("simulate", cfg, "--out", out, "--quiet")
    _wait_for_rows(out_dir)  # past the check at the start
    out.write_text("someone else's\n")
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 2
    assert one_line(err) == (f"spatial-pendulum: error: --out: {str(out)!r} appeared while "
                             "the run was going on; not replaced (pass --force to overwrite "
                             "it); no output written")
    assert out.read_text() == "someone else's\n"
    assert files(out_dir) == ["run.csv"]


def test_force_replaces_regular_files_only(tmp_path):
    cfg = config(tmp_path)
    dev = tmp_path / "null.csv"
    os.mknod(dev, 0o666 | 0o020000, os.makedev(1, 3))  # a character device, like /dev/null
    proc = cli("simulate", cfg, "--out", dev, "--quiet", "--force")
    assert proc.returncode == 2
    assert one_line(proc.stderr) == (f"spatial-pendulum: error: --out: {str(dev)!r} is a "
                                     "character device; outputs are written only as regular "
                                     "files (not replaced with --force either)")
    assert Path(dev).is_char_device()
    link = tmp_path / "dangling.csv"
    link.symlink_to(tmp_path / "nowhere")
    for extra in ([], ["--force"]):
        proc = cli("simulate", cfg, "--out", link, "--quiet", *extra)
        assert proc.returncode == 2
        assert "is a symbolic link" in one_line(proc.stderr)
    assert link.is_symlink() and not (tmp_path / "nowhere").exists()


def test_no_output_may_be_the_input(tmp_path):
    cfg = config(tmp_path)
    renamed = tmp_path / "run.csv.json"  # the metadata name of --out run.csv
    cfg.rename(renamed)
    proc = cli("simulate", renamed, "--out", tmp_path / "run.csv", "--quiet", "--force")
    assert proc.returncode == 2
    assert one_line(proc.stderr) == (f"spatial-pendulum: error: metadata file: "
                                     f"{str(renamed)!r} is the input file {str(renamed)!r}; "
                                     "choose another output name")
    assert renamed.read_text().startswith("\n[body1]")


def test_output_names_at_the_file_systems_limit(tmp_path):
    cfg = config(tmp_path)
    ok = "x" * (255 - len(".csv.json")) + ".csv"  # the metadata name is the longest
    proc = cli("simulate", cfg, "--out", tmp_path / ok, "--quiet")
    assert proc.returncode == 0, proc.stderr
    long = "y" * 256 + ".csv"
    proc = cli("simulate", cfg, "--out", tmp_path / long, "--quiet")
    assert proc.returncode == 2
    assert "bytes long; the file system here takes at most 255" in one_line(proc.stderr)
    assert not any(p.name.startswith(".sp-") for p in tmp_path.iterdir())


# ------------------------------------------------------------ standard streams
def test_a_full_stdout_does_not_fail_a_committed_run(tmp_path):
    cfg = config(tmp_path)
    with open("/dev/full", "w") as full:
        proc = subprocess.run([sys.executable, "-m", "spatial_pendulum", "simulate", str(cfg),
                               "--out", str(tmp_path / "run.csv")], stdout=full,
                              stderr=subprocess.PIPE, text=True, timeout=300)
    assert proc.returncode == 0
    assert one_line(proc.stderr) == ("spatial-pendulum: warning: cannot write to standard "
                                     "output: No space left on device")
    assert files(tmp_path) == ["run.csv", "run.csv.json", "run.toml"]


def test_a_closed_pipe_ends_quietly():
    """``exact ... | head -1``: the reader goes away; no traceback, status 0."""
    proc = subprocess.run(f"{sys.executable} -m spatial_pendulum exact {EXAMPLE} | head -1",
                          shell=True, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0
    assert proc.stdout.count("\n") == 1 and proc.stderr == ""


def test_closed_stderr_is_silence(tmp_path):
    cfg = config(tmp_path, t_end=30.0, dt=1e-4)
    proc = subprocess.run(f"{sys.executable} -m spatial_pendulum simulate {cfg} --out "
                          f"{tmp_path / 'run.csv'} 2>&-", shell=True, capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0
    assert files(tmp_path) == ["run.csv", "run.csv.json", "run.toml"]


# ------------------------------------------------------------- derived values
def test_an_energy_that_overflows_is_a_failed_run(tmp_path):
    """theta_dot = 1e154 on a heavy arm, rod 2 hanging straight down: the state stays
    finite (phi = 0 decouples the rates), its energy ~ J1 theta_dot^2 / 2 > 1.8e308
    does not."""
    cfg = config(tmp_path, initial="theta_dot = 1e154", body1="mass = 1e4")
    proc = cli("simulate", cfg, "--out", tmp_path / "run.csv", "--quiet")
    assert proc.returncode == 3
    assert one_line(proc.stderr) == ("spatial-pendulum: failed: the energy or p_theta is not "
                                     "finite at t = 0 s although the state is: it overflows "
                                     "double precision (rates too large); no output written")
    assert files(tmp_path) == ["run.toml"]


# ------------------------------------------------------------------ runaway runs
def test_a_runaway_run_is_refused_up_front_with_its_estimate(tmp_path):
    """dt = 1e-12 over 100 s is 1e14 RK4 steps: refused before any work, with the
    estimate (1e14 steps x 130 ns = 1.3e7 s, 150 days) and the way to go on."""
    cfg = config(tmp_path, t_end=100.0, dt=1e-12, output_dt=1.0)
    proc = cli("simulate", cfg, "--out", tmp_path / "run.csv", "--quiet")
    assert proc.returncode == 2
    assert one_line(proc.stderr) == (
        "spatial-pendulum: error: the run takes 1e+14 rk4 steps, about 150 days at 130 ns "
        "per step (measured), more than the limit of 1e+10 steps (21.7 minutes): raise "
        "[solver] dt, or pass --allow-long to run it anyway")
    assert files(tmp_path) == ["run.toml"]


@pytest.mark.parametrize("method", ["rk4", "midpoint", "gauss4", "gauss6", "gauss8"])
def test_the_runaway_estimate_is_the_solvers_declared_cost(method, monkeypatch):
    """The cost per step in the message is the solver's ``seconds_per_step``, read
    from its class at the check (changed there, the message follows), for every
    fixed-step method; the list above is checked against SOLVERS."""
    from spatial_pendulum.errors import ConfigError
    from spatial_pendulum.integrate import SOLVERS
    from spatial_pendulum.io.runs import check_budget
    from spatial_pendulum.model.params import PendulumParams
    from spatial_pendulum.simulation.simulate import prepare

    params = PendulumParams.uniform_rods(mass1=1, length1=1, mass2=1, length2=1)
    plan = prepare(params, [0.0, 1.0, 0.0, 0.0], 100.0, method=method, dt=1e-9, output_dt=1.0)
    declared = SOLVERS[method].seconds_per_step
    assert declared > 0
    with pytest.raises(ConfigError) as exc:
        check_budget(plan, "csv")
    assert f"1e+11 {method} steps, about " in str(exc.value)
    assert f" at {declared * 1e9:.3g} ns per step (measured)" in str(exc.value)
    monkeypatch.setattr(SOLVERS[method], "seconds_per_step", 2.5e-3)
    with pytest.raises(ConfigError, match=r"about 2\.89e\+03 days at 2\.5e\+06 ns per step "
                                          r"\(measured\), more than the limit of 1e\+10 steps "
                                          r"\(289 days\)"):
        check_budget(plan, "csv")
    monkeypatch.setattr(SOLVERS[method], "seconds_per_step", 0.0)  # none declared
    with pytest.raises(ConfigError) as exc:
        check_budget(plan, "csv")
    assert str(exc.value) == (f"the run takes 1e+11 {method} steps, more than the limit of "
                              "1e+10 steps: raise [solver] dt, or pass --allow-long to run "
                              "it anyway")


def test_the_runaway_estimate_covers_every_fixed_step_method():
    from spatial_pendulum.integrate import SOLVERS

    fixed = [name for name, cls in SOLVERS.items() if cls.fixed_step]
    assert fixed == ["rk4", "midpoint", "gauss4", "gauss6", "gauss8"]  # the list above


def test_allow_long_lifts_the_limits(tmp_path, monkeypatch, capsys):
    """With the limits lowered in-process: refused without --allow-long (output size
    too: 101 samples x 150 bytes > 1 kB), run with it."""
    from spatial_pendulum.cli.main import main
    from spatial_pendulum.io import runs

    cfg = config(tmp_path, t_end=1.0, dt=1e-3, output_dt=0.01)
    monkeypatch.setattr(runs, "MAX_STEPS", 999)
    assert main(["simulate", str(cfg), "--out", str(tmp_path / "a.csv"), "--quiet"]) == 2
    assert "the run takes 1e+03 rk4 steps" in capsys.readouterr().err
    monkeypatch.setattr(runs, "MAX_OUTPUT_BYTES", 1000)
    assert main(["simulate", str(cfg), "--out", str(tmp_path / "a.csv"), "--quiet"]) == 2
    assert "the run writes 101 samples, about 1.52e-05 GB of csv" in capsys.readouterr().err
    assert main(["simulate", str(cfg), "--out", str(tmp_path / "a.csv"), "--quiet",
                 "--allow-long"]) == 0
    assert files(tmp_path) == ["a.csv", "a.csv.json", "run.toml"]


def test_a_full_disk_for_paper_names_the_figure(tmp_path):
    with tmpfs(tmp_path / "small", "64k") as disk:
        proc = cli("paper", "--out", disk / "paper", "--quiet")
        assert proc.returncode == 3
        line = one_line(proc.stderr)
        assert line.startswith(f"spatial-pendulum: failed: writing '{disk / 'paper'}/")
        assert line.endswith("failed: No space left on device; no output written")
        assert files(disk) == []  # the folder it made is gone too


def test_a_netcdf_whose_close_failed_is_never_closed_again(tmp_path, monkeypatch):
    """The disk filled after the check of the free space: the close of the NetCDF
    fails. abort() does not close it again, nor does h5netcdf when the file is
    garbage-collected (its __del__ is its close): a second close of an HDF5 file
    whose flush failed crashes the process (exit 139). The failure is injected at
    the one close call (a real disk that fills at that moment cannot be timed)."""
    import h5netcdf

    from spatial_pendulum.io import stream
    from spatial_pendulum.io.stream import NetcdfAppender

    calls = []
    real_close = h5netcdf.File.close

    def failing_close(self):
        calls.append(self)
        if len(calls) == 1:
            raise OSError(28, "No space left on device")
        real_close(self)

    writer = NetcdfAppender(tmp_path / "run.nc", ["t", "theta"], {"t": "s", "theta": "rad"})
    writer.append({"t": np.arange(10.0), "theta": np.zeros(10)})
    h5 = writer._f._h5file  # the h5py file under it, to see whether it was closed
    monkeypatch.setattr(h5netcdf.File, "close", failing_close)
    # this process's record of a failed close, a throw-away one (cli.main.main would end
    # the test process at once after any later in-process command otherwise)
    monkeypatch.setattr(stream, "_HDF5_BROKEN", threading.Event())
    assert not stream.hdf5_broken()
    with pytest.raises(OSError, match="No space left"):
        writer.close({"status": 0})
    assert stream.hdf5_broken()  # what tells cli.main to skip the crashing teardown
    writer.abort()
    assert len(calls) == 1
    real_close(writer._f)  # what h5netcdf's __del__ runs at garbage collection
    assert h5.id.valid  # not flushed nor closed a second time
    h5.close()


def test_a_caller_of_main_keeps_its_process_after_a_failed_hdf5_close(monkeypatch, capsys):
    """The teardown-skipping end is for the command run as the process (main() without
    arguments): a program or test calling main(argv) gets its exit status back."""
    from spatial_pendulum.cli.main import main
    from spatial_pendulum.io import stream

    broken = threading.Event()
    broken.set()
    monkeypatch.setattr(stream, "_HDF5_BROKEN", broken)
    assert main(["--version"]) == 0  # still here: os._exit was not called
    assert capsys.readouterr().out.startswith("spatial-pendulum ")


#: simulate, with the check of the free space told there is room: the disk fills
#: after the check, as when another program fills it meanwhile.
_RACE = """
import sys
from spatial_pendulum.io import stream
stream._free_bytes = lambda folder: 1 << 40
from spatial_pendulum.cli.main import main
sys.exit(main())  # as the script does: the process's own command
"""


def test_a_disk_that_fills_after_the_check_is_one_line(tmp_path):
    """A real full disk met inside HDF5: 1e4 samples into a 256 kB tmpfs, the
    free-space check passed over. abort() does not close the file twice (the test
    above), and the command ends without the interpreter's teardown, in which HDF5's
    own teardown of the file whose close failed would crash it (exit 139 before)."""
    cfg = config(tmp_path, t_end=10.0, output_dt=1e-3)
    with tmpfs(tmp_path / "small", "256k") as disk:
        proc = subprocess.run([sys.executable, "-c", _RACE, "simulate", str(cfg), "--out",
                               str(disk / "run.nc"), "--quiet"],
                              capture_output=True, text=True, timeout=300)
        assert proc.returncode == 3, (proc.returncode, proc.stderr[-2000:])
        assert files(disk) == []
        # the last line is the command's (h5py prints its own dealloc reports before it)
        assert proc.stderr.rstrip("\n").splitlines()[-1] == (
            f"spatial-pendulum: failed: writing {str(disk / 'run.nc')!r} failed: No space "
            "left on device; no output written")
