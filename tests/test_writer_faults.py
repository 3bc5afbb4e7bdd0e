"""Every writer reports a failed write and keeps the old file (issue 29), with real
faults as in tests/test_faults.py: a small tmpfs that fills (root), a TCP server
that is not Dask, a frame rate that would need gigabytes. Commands run as separate
processes (a crash or an exit status is the process's)."""

from __future__ import annotations

import contextlib
import errno
import math
import os
import resource
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from spatial_pendulum.errors import ConfigError, RunFailed
from spatial_pendulum.io.output import Transaction, policy
from spatial_pendulum.reports.animation import MAX_FRAMES, MAX_GIF_BYTES, check_frames
from test_faults import cli, config, files, one_line, tmpfs

SWEEP = """\
preset = "seed"

[solver]
method = "rk4"
dt = 2e-3
t_end = 0.5
output_dt = 0.05

[sweep]
record = ["final_state", "energy_drift", "max_abs_phi", "period"]

[sweep.vary]
initial.phi = {start = 0.2, stop = 2.6, num = 30}
model.tilt = [0.0, 25.0]
"""

PAGE = 4096


def full_disk_line(path: Path) -> str:
    return (f"spatial-pendulum: failed: writing {str(path)!r} failed: No space left on "
            "device; no output written")


def room_for(*sizes: int, spare: int) -> str:
    """A tmpfs size holding files of ``sizes`` bytes and ``spare`` bytes more."""
    pages = sum(math.ceil(s / PAGE) for s in sizes) + math.ceil(spare / PAGE)
    return f"{pages * PAGE // 1024}k"


# ------------------------------------------------------------------ animate .mp4
@pytest.mark.slow
def test_a_full_disk_keeps_the_old_mp4(tmp_path):
    """The red team's case: a good MP4 replaced with --force on a disk with 8 kB
    left. ffmpeg says "No space left on device"; the command used to print
    "wrote ..." and exit 0 over an unplayable file. Now: exit 3, one line, the old
    bytes, no temporary file."""
    cfg = config(tmp_path, t_end=2.0)
    good = tmp_path / "good.mp4"
    proc = cli("animate", cfg, "--out", good, "--size", "160x120", "--quiet")
    assert proc.returncode == 0, proc.stderr
    old = good.read_bytes()
    assert len(old) > 2 * 8192  # the new file (as large) cannot fit in the spare room
    with tmpfs(tmp_path / "small", room_for(len(old), spare=8192)) as disk:
        out = disk / "a.mp4"
        out.write_bytes(old)
        proc = cli("animate", cfg, "--out", out, "--size", "160x120", "--force")
        assert proc.returncode == 3, proc.stderr
        assert one_line(proc.stderr) == full_disk_line(out)
        assert proc.stdout == ""  # no "wrote ..."
        assert out.read_bytes() == old
        assert files(disk) == ["a.mp4"]


def _frames(n: int, size: tuple[int, int]):
    w, h = size
    for i in range(n):
        yield np.full((h, w, 3), 10 * i % 256, dtype=np.uint8)


def test_an_mp4_short_of_frames_is_a_failed_write(tmp_path):
    """ffmpeg exits 0 but the file holds fewer frames than were sent (here: frames
    of half the width, two of them make one): the completeness check fails it."""
    from spatial_pendulum.reports.mp4 import ffmpeg_exe, frames_in, write_mp4

    pytest.importorskip("imageio_ffmpeg")
    out = tmp_path / "a.mp4"
    assert write_mp4(out, _frames(4, (32, 16)), 5.0, (32, 16), "c") == 4
    assert frames_in(ffmpeg_exe(), out) == 4  # the check reads a good file right
    half = tmp_path / "b.mp4"
    with pytest.raises(OSError) as info:
        write_mp4(half, _frames(4, (16, 16)), 5.0, (32, 16), "c")
    assert info.value.filename == str(half)
    assert info.value.strerror == "the file ffmpeg wrote holds 2 of the 4 frames sent"


def test_ffmpeg_exiting_with_an_error_is_a_failed_write(tmp_path):
    """ffmpeg cannot open its output (a missing folder): it exits non-zero before
    reading the frames (a broken pipe here); the error names the file and quotes
    ffmpeg, on one line."""
    from spatial_pendulum.reports.mp4 import write_mp4

    pytest.importorskip("imageio_ffmpeg")
    out = tmp_path / "missing" / "a.mp4"
    with pytest.raises(OSError) as info:
        write_mp4(out, _frames(50, (32, 16)), 5.0, (32, 16), "c")
    assert info.value.filename == str(out)
    assert info.value.errno == errno.EIO
    assert info.value.strerror.startswith("ffmpeg exited with status ")
    assert "No such file or directory" in info.value.strerror
    assert "\n" not in info.value.strerror
    assert not out.parent.exists()


# ----------------------------------------------------------- animate .gif, .html
@pytest.mark.slow
def test_a_full_disk_keeps_the_old_gif_and_page(tmp_path):
    cfg = config(tmp_path, t_end=1.0)
    gif, page = tmp_path / "a.gif", tmp_path / "a.html"
    proc = cli("animate", cfg, "--out", gif, "--html", page, "--size", "160x120",
               "--fps", "10", "--quiet")
    assert proc.returncode == 0, proc.stderr
    old_gif, old_page = gif.read_bytes(), page.read_bytes()
    with tmpfs(tmp_path / "small", room_for(len(old_gif), len(old_page), spare=4096)) \
            as disk:
        out, html = disk / "a.gif", disk / "a.html"
        out.write_bytes(old_gif)
        html.write_bytes(old_page)
        proc = cli("animate", cfg, "--out", out, "--html", html, "--size", "160x120",
                   "--fps", "10", "--force")
        assert proc.returncode == 3, proc.stderr
        line = one_line(proc.stderr)
        assert line in (full_disk_line(out), full_disk_line(html))
        assert out.read_bytes() == old_gif and html.read_bytes() == old_page
        assert files(disk) == ["a.gif", "a.html"]


# ------------------------------------------------------------------------ sweep
@pytest.mark.slow
@pytest.mark.parametrize("old", [False, True], ids=["fresh", "force-over-old"])
def test_a_full_disk_for_sweep_exits_3_without_a_crash(tmp_path, old):
    """HDF5's close failed on the full disk and h5netcdf closed the file again when
    it was collected: a segmentation fault (exit 139) after the message. The
    NetCDF is now built in memory and written as bytes: exit 3, one line, the old
    outputs as they were (or no folder at all)."""
    sweep = tmp_path / "s.toml"
    sweep.write_text(SWEEP)
    with tmpfs(tmp_path / "small", "16k") as disk:
        out = disk / "out"
        before = {}
        if old:
            out.mkdir()
            before = {"sweep.nc": b"old netcdf\n", "sweep.json": b"{}\n"}
            for name, data in before.items():
                (out / name).write_bytes(data)
        proc = cli("sweep", sweep, "--out", out, "--quiet", *(["--force"] if old else []))
        assert proc.returncode == 3, (proc.returncode, proc.stderr)
        assert one_line(proc.stderr) == full_disk_line(out / "sweep.nc")
        if old:
            assert {p.name: p.read_bytes() for p in out.iterdir()} == before
            assert files(disk) == ["out"]
        else:
            assert files(disk) == []  # the folder it made is gone too


# ------------------------------------------------------------------------- plot
@pytest.mark.slow
def test_a_full_disk_keeps_the_old_figure(tmp_path):
    cfg = config(tmp_path, t_end=1.0)
    run = tmp_path / "run.csv"
    assert cli("simulate", cfg, "--out", run, "--quiet").returncode == 0
    with tmpfs(tmp_path / "small", "12k") as disk:
        fig = disk / "fig.png"
        fig.write_bytes(b"old figure\n")
        proc = cli("plot", run, "--out", fig, "--force", "--quiet")
        assert proc.returncode == 3, proc.stderr
        assert one_line(proc.stderr) == full_disk_line(fig)
        assert fig.read_bytes() == b"old figure\n"
        assert files(disk) == ["fig.png"]


# --------------------------------------------------- the commit syncs every file
def test_a_late_write_error_fails_the_commit_and_keeps_the_old_file(tmp_path,
                                                                      monkeypatch):
    """An error that the disk reports only on fsync (NFS, quotas): the commit syncs
    every temporary file before any is placed, so the old file stays, the new one
    is gone, and the error names the final file."""
    a, b = tmp_path / "a.txt", tmp_path / "b.txt"
    a.write_text("old a")
    real_fsync = os.fsync
    synced: list[int] = []

    def fsync(fd: int) -> None:
        synced.append(fd)
        if len(synced) == 2:  # the second file
            raise OSError(errno.EIO, os.strerror(errno.EIO))
        real_fsync(fd)

    monkeypatch.setattr(os, "fsync", fsync)
    with policy(force=True), pytest.raises(RunFailed) as info, Transaction() as tx:
        tx.path(a).write_text("new a")
        tx.path(b).write_text("new b")
    assert str(info.value) == f"writing {str(b)!r} failed: {os.strerror(errno.EIO)}; " \
                              "no output written"
    assert a.read_text() == "old a"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt"]


# ------------------------------------------------------- a scheduler that is not Dask
class Silent:
    """A TCP server on 127.0.0.1 that accepts and never says a word (closed, and
    its thread joined, at the end)."""

    def __init__(self) -> None:
        self.sock = socket.socket()
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(8)
        self.sock.settimeout(0.2)
        self.port = self.sock.getsockname()[1]
        self.held: list[socket.socket] = []
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._serve, daemon=True)

    def _serve(self) -> None:
        while not self.stop.is_set():
            with contextlib.suppress(OSError):
                conn, _ = self.sock.accept()
                self.held.append(conn)

    def __enter__(self) -> Silent:
        self.thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop.set()
        self.thread.join(5)
        for conn in self.held:
            conn.close()
        self.sock.close()


class Http(Silent):
    """A server that answers every connection with an HTTP error and hangs up."""

    def _serve(self) -> None:
        while not self.stop.is_set():
            with contextlib.suppress(OSError):
                conn, _ = self.sock.accept()
                conn.sendall(b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n")
                conn.close()


@pytest.mark.slow
@pytest.mark.parametrize("server", [Silent, Http], ids=["silent", "http"])
def test_a_server_that_is_not_dask_is_refused_within_the_timeout(tmp_path, server):
    """It used to hang for minutes in Dask's handshake despite --connect-timeout."""
    sweep = tmp_path / "s.toml"
    sweep.write_text(SWEEP)
    with server() as srv:
        address = f"tcp://127.0.0.1:{srv.port}"
        t0 = time.monotonic()
        proc = cli("sweep", sweep, "--out", tmp_path / "out", "--scheduler", address,
                   "--connect-timeout", "2")
        took = time.monotonic() - t0
    assert proc.returncode == 2, proc.stderr
    line = one_line(proc.stderr)
    assert line.startswith(f"spatial-pendulum: error: --scheduler {address!r}: no Dask "
                           "scheduler answered within 2 s (")
    assert took < 15, took  # the process's start and imports, and the 2 s
    assert not (tmp_path / "out").exists()


def test_the_probe_bounds_connect_and_handshake_together():
    from spatial_pendulum.reports.sweep import probe

    pytest.importorskip("distributed")
    with Silent() as srv:
        t0 = time.monotonic()
        with pytest.raises(TimeoutError):
            probe(f"tcp://127.0.0.1:{srv.port}", 1.0)
        took = time.monotonic() - t0
    assert 0.9 <= took < 2.5, took


# ------------------------------------------------------------- animate's frames
def test_the_frame_limits_at_and_one_past():
    """25 fps: 3999.96 s are 100000 frames (the MP4's limit), 4000 s one more; a
    GIF of 4096x4096 frames (16 MiB each) takes 64 (1 GiB), not 65."""
    assert check_frames("mp4", 0.0, 3999.96, fps=25, speed=1, size=(640, 480)) == \
        MAX_FRAMES["mp4"]
    with pytest.raises(ConfigError, match=r"^--fps 25 at --speed 1 makes 100001 frames "
                       r"of the 4000 s run, more than the 100000 a \.mp4 may have"):
        check_frames("mp4", 0.0, 4000.0, fps=25, speed=1, size=(640, 480))
    assert check_frames("gif", 0.0, 119.96, fps=25, speed=1, size=(16, 16)) == \
        MAX_FRAMES["gif"]
    with pytest.raises(ConfigError, match=r"more than the 3000 a \.gif may have"):
        check_frames("gif", 0.0, 120.0, fps=25, speed=1, size=(16, 16))
    big = (4096, 4096)
    assert 64 * big[0] * big[1] == MAX_GIF_BYTES
    assert check_frames("gif", 0.0, 63 / 25, fps=25, speed=1, size=big) == 64
    with pytest.raises(ConfigError, match=r"makes 65 frames of 4096x4096 .* 1040 MiB held "
                       r"while a \.gif is written, more than its 1024 MiB"):
        check_frames("gif", 0.0, 64 / 25, fps=25, speed=1, size=big)


def test_absurd_rates_are_counted_without_overflow():
    from spatial_pendulum.viz.animate import FRAME_COUNT_CAP, frame_count, frame_times

    assert frame_count(0.0, 2.0, fps=1e9, speed=1.0) == 2_000_000_001
    assert frame_count(0.0, 2.0, fps=1e300, speed=1e-300) == FRAME_COUNT_CAP
    assert frame_count(0.0, 10.0, fps=25, speed=1) == frame_times(0.0, 10.0, fps=25,
                                                                  speed=1).size == 251


def _low_memory() -> None:
    cap = 3 << 30  # 3 GiB of address space: the old 14.9 GiB array cannot be made
    resource.setrlimit(resource.RLIMIT_AS, (cap, cap))


@pytest.mark.slow
@pytest.mark.parametrize("suffix", ["toml", "csv"])
def test_fps_1e9_is_refused_before_anything_is_allocated(tmp_path, suffix):
    """A configuration is refused before it is simulated, a run file when it is
    read: one line naming --fps and the limit, within seconds, in 3 GiB."""
    source = config(tmp_path, t_end=2.0)
    if suffix == "csv":
        source, cfg = tmp_path / "run.csv", source
        assert cli("simulate", cfg, "--out", source, "--quiet").returncode == 0
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.monotonic()
    proc = subprocess.run([sys.executable, "-m", "spatial_pendulum", "animate", str(source),
                           "--out", str(tmp_path / "a.mp4"), "--fps", "1e9"],
                          capture_output=True, text=True, timeout=120,
                          preexec_fn=_low_memory)
    took = time.monotonic() - t0
    cpu = resource.getrusage(resource.RUSAGE_CHILDREN).ru_utime - before.ru_utime
    assert proc.returncode == 2, proc.stderr
    assert one_line(proc.stderr) == (
        "spatial-pendulum: error: --fps 1e+09 at --speed 1 makes 2000000001 frames of the "
        "2 s run, more than the 100000 a .mp4 may have; lower --fps or raise --speed")
    assert cpu < 20 and took < 60, (cpu, took)  # imports only: no run, no array
    assert not (tmp_path / "a.mp4").exists()
