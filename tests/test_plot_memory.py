"""``plot`` of a large run within bounded memory: the decimation of lines of more
points than a figure shows (viz/decimate.py), checked against the full line; the
run file hashed once, as it is read, never read whole again; and the peak memory
of ``plot`` on a large CSV, in a subprocess."""

from __future__ import annotations

import hashlib
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from spatial_pendulum.viz.decimate import cell_segments, envelope

# --- envelope: min/max per pixel column --------------------------------------------


def _random_walk(n: int, seed: int = 1) -> np.ndarray:
    return np.cumsum(np.random.default_rng(seed).standard_normal(n))


def test_a_short_line_is_drawn_as_it_is():
    x = np.arange(4 * 100, dtype=float)
    y = _random_walk(x.size)
    xs, ys = envelope(x, y, columns=100)
    assert xs is x and ys is y


def test_the_envelope_keeps_every_columns_least_and_greatest_value_and_the_ends():
    # x = 0, 1, ..., 50 000 over 100 columns: column k holds x in [500 k, 500 (k + 1)),
    # the last point (x = 50 000) the last column; exact in floating point.
    columns, width = 100, 500
    x = np.arange(columns * width + 1, dtype=float)
    y = _random_walk(x.size)
    xs, ys = envelope(x, y, columns=columns)
    assert xs.size <= 4 * columns < x.size
    assert (xs[0], ys[0], xs[-1], ys[-1]) == (x[0], y[0], x[-1], y[-1])
    assert np.all(np.diff(xs) > 0)  # the order of t
    assert np.array_equal(ys, y[xs.astype(int)])  # points of the line, unchanged
    for k in range(columns):
        full = y[k * width:(k + 1) * width + (1 if k == columns - 1 else 0)]
        kept = ys[(xs >= k * width) & ((xs < (k + 1) * width) | (k == columns - 1))]
        assert kept.min() == full.min() and kept.max() == full.max(), k
        assert kept[0] == full[0] and kept[-1] == full[-1], k  # joined to the neighbours


def test_the_envelope_of_a_line_on_uneven_times_keeps_the_extremes():
    rng = np.random.default_rng(2)
    x = np.cumsum(rng.uniform(0.1, 1.0, 100_000))
    y = np.sin(x / 50) + rng.standard_normal(x.size)
    xs, ys = envelope(x, y, columns=64)
    assert xs.size <= 4 * 64
    assert ys.min() == y.min() and ys.max() == y.max()
    assert np.all(np.diff(xs) > 0) and np.all(np.isin(xs, x))


def test_a_line_with_a_nan_is_drawn_as_it_is():
    x = np.arange(10_000, dtype=float)
    y = _random_walk(x.size)
    y[5] = np.nan
    xs, ys = envelope(x, y, columns=10)
    assert xs is x and ys is y


# --- cell_segments: phase portraits --------------------------------------------------


def test_a_short_curve_is_drawn_as_it_is():
    x, y = np.cos(np.arange(1000.0)), np.sin(np.arange(1000.0))
    xs, ys = cell_segments(x, y, cells=32, limit=1000)
    assert xs is x and ys is y


def test_a_curve_that_passes_again_draws_each_pair_of_cells_once():
    # a circle of 500 points gone round 100 times: every segment after the first
    # round joins two cells that one of the first round joined
    s = np.arange(50_000) * (2 * np.pi / 500)
    x, y = np.cos(s), np.sin(s)
    cells = 64
    xs, ys = cell_segments(x, y, cells=cells, limit=1000)
    assert xs.size % 3 == 0 and np.all(np.isnan(xs[2::3])) and np.all(np.isnan(ys[2::3]))
    starts = np.column_stack((xs[0::3], ys[0::3]))
    ends = np.column_stack((xs[1::3], ys[1::3]))
    index: dict[tuple[float, float], int] = {}
    for i, point in enumerate(zip(x, y, strict=True)):
        index.setdefault(point, i)  # a point met again: its first time
    i0 = np.array([index[(a, b)] for a, b in starts])
    i1 = np.array([index[(a, b)] for a, b in ends])
    assert np.all(i1 == i0 + 1)  # segments of the curve, its own points
    assert np.all(np.diff(i0) > 0)  # in the curve's order
    assert i0.size < 2 * 500  # about one round's (rounding moves a few points of later ones)

    def cell(v):
        lo, hi = v.min(), v.max()
        return [min(int((a - lo) / (hi - lo) * cells), cells - 1) for a in v]

    cx, cy = cell(x), cell(y)
    joined = {((cx[i], cy[i]), (cx[i + 1], cy[i + 1])) for i in range(x.size - 1)
              if (cx[i], cy[i]) != (cx[i + 1], cy[i + 1])}
    drawn = {((cx[i], cy[i]), (cx[i + 1], cy[i + 1])) for i in i0}
    assert drawn == joined and len(i0) == len(joined)


# --- the run file's hash: taken as it is read ----------------------------------------


def _write_run(path: Path, rows: int) -> None:
    """A run's CSV of ``rows`` samples, the paper run's columns (t increasing)."""
    t = np.arange(rows) * 1e-2
    cols = [t, np.sin(t), np.cos(t), np.cos(t), -np.sin(t), np.full(rows, -2.4525),
            np.sin(3 * t) * 1e-12]
    with path.open("w") as f:
        f.write("t,theta,phi,theta_dot,phi_dot,energy,p_theta\n")
        np.savetxt(f, np.column_stack(cols), delimiter=",", fmt="%.10g")


def test_the_figure_metadata_has_the_hash_of_the_file_read(tmp_path):
    from spatial_pendulum.io.runfile import read_run
    from spatial_pendulum.reports.plot import figure_metadata

    path = tmp_path / "run.csv"
    _write_run(path, 300)
    run = read_run(path)
    path.write_text("changed after it was read\n")  # the hash is of the bytes plotted
    meta = figure_metadata(run)
    assert meta["inputs"]["run_file_sha256"] == run.sha256
    assert run.sha256 != hashlib.sha256(path.read_bytes()).hexdigest()


def test_the_figure_metadata_of_a_run_built_in_code_hashes_the_file(tmp_path):
    from spatial_pendulum.io.runfile import RunFile, read_run
    from spatial_pendulum.reports.plot import figure_metadata

    path = tmp_path / "run.csv"
    _write_run(path, 300)
    built = RunFile(path, dict(read_run(path).data))
    assert built.sha256 is None
    meta = figure_metadata(built)
    assert meta["inputs"]["run_file_sha256"] == hashlib.sha256(path.read_bytes()).hexdigest()


def test_an_animation_source_has_the_hash_of_the_file_read(tmp_path):
    from spatial_pendulum.reports.animation import Source, figure_metadata

    path = tmp_path / "run.csv"
    path.write_bytes(b"not what was read")
    source = Source(None, {}, str(path), {"model": {}}, "title", (), "ab" * 32)  # type: ignore[arg-type]
    assert figure_metadata(source, {})["inputs"]["source_sha256"] == "ab" * 32
    config = tmp_path / "run.toml"
    config.write_text("[solver]\nt_end = 1.0\n")
    source = Source(None, {}, str(config), None, "title")  # type: ignore[arg-type]
    assert figure_metadata(source, {})["inputs"]["source_sha256"] == \
        hashlib.sha256(config.read_bytes()).hexdigest()


# --- plot of a large run: peak memory ------------------------------------------------

#: Rows of the large run and the bound of ``plot``'s peak resident memory on it. By
#: ``/usr/bin/time -v python -m spatial_pendulum plot big.csv --out big.png`` on CSVs
#: that :func:`_write_run` writes, before the decimation (and the hash of the whole
#: file read again): 1.17 GB at 2e6 rows (5.67 GB at 1e7, about 560 bytes a row);
#: after: 0.44 GB at 2e6 rows (0.87 GB at 1e7: about 330 MB of imports and 55 bytes
#: a row, the columns read, 7 float64, and the reader's blocks). 0.75 GB lies between
#: the two with room on either side (0.3 GB over what is measured now, 0.4 GB under
#: what the full lines took).
ROWS = 2_000_000
PEAK_LIMIT_BYTES = 750 * 2**20

#: Runs the command line in a child and prints the child's peak resident memory
#: (ru_maxrss: kB on Linux), so that no other child of the test run is counted.
_MEASURE = """
import resource, subprocess, sys
proc = subprocess.run([sys.executable, "-m", "spatial_pendulum", *sys.argv[1:]],
                      capture_output=True, text=True)
sys.stderr.write(proc.stderr)
print(proc.returncode, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss * 1024)
"""


@pytest.mark.slow
@pytest.mark.skipif(sys.platform != "linux", reason="ru_maxrss is in kB on Linux")
def test_plot_of_a_large_run_stays_within_its_memory_bound(tmp_path):
    run = tmp_path / "big.csv"
    _write_run(run, ROWS)
    out = tmp_path / "big.png"
    proc = subprocess.run([sys.executable, "-c", _MEASURE, "plot", str(run), "--out",
                           str(out)], capture_output=True, text=True, timeout=300)
    code, peak = map(int, proc.stdout.split())
    assert code == 0, proc.stderr
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert peak < PEAK_LIMIT_BYTES, f"plot of {ROWS} rows peaked at {peak / 2**20:.0f} MiB"
