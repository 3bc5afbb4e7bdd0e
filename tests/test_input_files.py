"""Every input file read bounded, every config value checked overflow-safe (issue 29).

Real faults, made here (as root where it matters): ``/dev/zero`` and ``/dev/null``,
a FIFO with no writer (the command must return at once, not block), a folder, a
symbolic link to ``/dev/zero``, files at and one byte past the size limits (sparse
files for the 10 GB limit of a run file), a /proc file that reports size 0 and
holds more, JSON metadata nested 1e5 deep, and a 1e7-row CSV whose reading has its
peak memory measured in a child process. Commands that could block or read without
bound run as child processes (``python -m spatial_pendulum``) under a timeout and
an address-space limit; every one ends in one line naming the file or the key,
exit 2, and leaves nothing behind.
"""

from __future__ import annotations

import json
import os
import re
import resource
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from spatial_pendulum.errors import ConfigError
from spatial_pendulum.io import files
from spatial_pendulum.io.config import ANGLE_LIMIT, from_dict, load_config
from spatial_pendulum.io.runfile import COLUMNS, read_run
from spatial_pendulum.io.sweep import load_sweep

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs" / "errors.md"
BASE = """\
[body1]
mass = 1.0
length = 1.0
[body2]
mass = 1.0
length = 1.0
[initial]
{initial}
[solver]
method = "rk4"
dt = 0.01
t_end = 0.1
"""
#: An address-space limit for the child processes: a reader without a bound on
#: /dev/zero hits it in a second instead of filling the machine's memory.
CHILD_AS = 6 << 30


def config_text(initial: str = "phi = 1.0") -> str:
    return BASE.format(initial=initial)


def _limit_child() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (CHILD_AS, CHILD_AS))


def cli(*args: object, cwd: Path, timeout: float = 120) -> subprocess.CompletedProcess[str]:
    """``python -m spatial_pendulum ARGS`` in ``cwd``, bounded in time and memory."""
    return subprocess.run([sys.executable, "-m", "spatial_pendulum", *map(str, args)],
                          capture_output=True, text=True, timeout=timeout, cwd=cwd,
                          preexec_fn=_limit_child)


def one_line_error(proc: subprocess.CompletedProcess[str], *parts: str) -> str:
    """Exit 2, nothing on stdout, one line on stderr holding every part."""
    err = proc.stderr
    assert proc.returncode == 2, (proc.returncode, err[-2000:])
    assert proc.stdout == ""
    assert err.count("\n") == 1 and err.startswith("spatial-pendulum: error: "), err[-2000:]
    assert "Traceback" not in err
    for part in parts:
        assert part in err, (part, err)
    return err.rstrip("\n")


def listing(folder: Path) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


def make_kind(folder: Path, name: str, kind: str) -> Path:
    """A path ``folder/name`` that is ``kind``: not a regular file."""
    path = folder / name
    if kind == "fifo":
        os.mkfifo(path)
    elif kind == "folder":
        path.mkdir()
    elif kind == "link-to-zero":
        path.symlink_to("/dev/zero")
    elif kind in ("/dev/zero", "/dev/null"):
        return Path(kind)
    else:  # pragma: no cover
        raise ValueError(kind)
    return path


#: (kind, what the message says it is)
KINDS = [
    ("/dev/zero", "is a character device"),
    ("/dev/null", "is a character device"),
    ("fifo", "is a FIFO (named pipe)"),
    ("folder", "is a folder"),
    ("link-to-zero", "(a link to '/dev/zero') is a character device"),
]
KIND_IDS = [k for k, _ in KINDS]


# ------------------------------------------------------------------ the reader
@pytest.mark.parametrize(("kind", "said"), KINDS, ids=KIND_IDS)
def test_the_reader_refuses_what_is_not_a_regular_file(tmp_path, kind, said):
    path = make_kind(tmp_path, "x.toml", kind)
    with pytest.raises(ConfigError) as info:
        files.read_bytes_bounded(path, what="config file", expected="a TOML file")
    assert str(info.value) == f"config file {str(path)!r} {said}, expected a TOML file"


def test_the_limit_is_inclusive(tmp_path):
    """Exactly ``limit`` bytes are read; one more is refused before a byte is read."""
    path = tmp_path / "f"
    path.write_bytes(b"x" * 100)
    assert files.read_bytes_bounded(path, what="config file", limit=100) == b"x" * 100
    with pytest.raises(ConfigError) as info:
        files.read_bytes_bounded(path, what="config file", limit=99)
    assert str(info.value) == (f"config file {str(path)!r} is 100 bytes, more than the "
                               "limit of 99 bytes for a config file")


def test_a_file_larger_than_its_stat_is_cut_at_the_limit():
    """/proc files report size 0 and hold more: read to the limit plus one byte."""
    path = Path("/proc/self/status")
    assert path.stat().st_size == 0 and len(path.read_bytes()) > 64
    with pytest.raises(ConfigError) as info:
        files.read_bytes_bounded(path, what="config file", limit=64)
    assert str(info.value) == ("config file '/proc/self/status' is more than the limit of "
                               "64 bytes for a config file (it grew while it was read)")


def test_a_permission_error_is_one_line(tmp_path, monkeypatch, capsys):
    """Root reads any file, so the error is injected where every file is opened
    (the real chmod 000 runs without root's capabilities in test_bad_inputs)."""
    import errno

    from spatial_pendulum.cli.main import main

    path = tmp_path / "run.toml"
    path.write_text(config_text())

    def denied(p):
        raise PermissionError(errno.EACCES, "Permission denied", str(p))

    monkeypatch.setattr(files, "_open", denied)
    with pytest.raises(ConfigError) as info:
        load_config(path)
    assert str(info.value) == f"config file {str(path)!r} cannot be read: permission denied"
    assert main(["simulate", str(path), "--out", str(tmp_path / "run.csv")]) == 2
    assert capsys.readouterr().err == (f"spatial-pendulum: error: config file {str(path)!r} "
                                       "cannot be read: permission denied\n")
    assert listing(tmp_path) == ["run.toml"]


def test_the_hash_is_computed_in_blocks(tmp_path):
    import hashlib

    path = tmp_path / "f"
    data = os.urandom(3 * files.BLOCK_BYTES + 17)
    path.write_bytes(data)
    assert files.sha256_file(path, what="run file") == hashlib.sha256(data).hexdigest()


# ------------------------------------------------------------------ configs
CONFIG_COMMANDS = [("simulate", kind) for kind in KIND_IDS] + [
    ("equations", "/dev/zero"), ("equations", "fifo"), ("exact", "link-to-zero"),
    ("accuracy", "fifo")]


@pytest.mark.parametrize(("command", "kind"), CONFIG_COMMANDS,
                         ids=[f"{c}-{k}" for c, k in CONFIG_COMMANDS])
def test_a_config_that_is_not_a_file_is_one_line(tmp_path, command, kind):
    said = dict(KINDS)[kind]
    path = make_kind(tmp_path, "run.toml", kind)
    before = listing(tmp_path)
    extra = {"simulate": ["--out", tmp_path / "run.csv"],
             "accuracy": ["--out", tmp_path / "acc"]}.get(command, [])
    proc = cli(command, path, *extra, cwd=tmp_path, timeout=60)
    one_line_error(proc, f"config file {str(path)!r} {said}, expected a TOML file")
    assert listing(tmp_path) == before


def test_a_config_at_the_limit_is_read_and_one_byte_over_is_not(tmp_path):
    text = config_text()
    at = tmp_path / "at.toml"
    at.write_text(text + "#" * (files.TEXT_FILE_LIMIT - len(text) - 1) + "\n")
    assert at.stat().st_size == files.TEXT_FILE_LIMIT
    assert load_config(at).y0[1] == 1.0
    over = tmp_path / "over.toml"
    over.write_text(text + "#" * (files.TEXT_FILE_LIMIT - len(text)) + "\n")
    with pytest.raises(ConfigError) as info:
        load_config(over)
    assert str(info.value) == (f"config file {str(over)!r} is 16777217 bytes (16 MiB), "
                               "more than the limit of 16777216 bytes (16 MiB) for a "
                               "config file")


@pytest.mark.parametrize(("kind", "said"), KINDS, ids=KIND_IDS)
def test_a_torque_table_that_is_not_a_file(tmp_path, kind, said):
    table = make_kind(tmp_path, "u.csv", kind)
    cfg = tmp_path / "run.toml"
    cfg.write_text(config_text() + f'[torque]\nkind = "table"\nfile = "{table}"\n')
    with pytest.raises(ConfigError) as info:
        load_config(cfg)
    assert str(info.value) == (f"{cfg}: torque file {str(table)!r} {said}, expected a CSV "
                               "file")


def test_a_torque_table_fifo_through_the_cli(tmp_path):
    os.mkfifo(tmp_path / "u.csv")
    cfg = tmp_path / "run.toml"
    cfg.write_text(config_text() + '[torque]\nkind = "table"\nfile = "u.csv"\n')
    before = listing(tmp_path)
    proc = cli("simulate", cfg, "--out", tmp_path / "run.csv", cwd=tmp_path, timeout=60)
    one_line_error(proc, f"{cfg}: torque file 'u.csv' is a FIFO (named pipe), expected a "
                         "CSV file")
    assert listing(tmp_path) == before


# ------------------------------------------------------------------ numbers
def test_angles_are_bounded_at_the_documented_limit():
    """At the bound: accepted; the next double: refused, naming the key."""
    data = {"body1": {"mass": 1.0, "length": 1.0}, "body2": {"mass": 1.0, "length": 1.0}}
    assert from_dict({**data, "initial": {"phi": ANGLE_LIMIT}}).y0[1] == ANGLE_LIMIT
    assert from_dict({**data, "initial": {"theta": -ANGLE_LIMIT}}).y0[0] == -ANGLE_LIMIT
    beyond = float(np.nextafter(ANGLE_LIMIT, np.inf))
    with pytest.raises(ConfigError) as info:
        from_dict({**data, "initial": {"phi": beyond}})
    assert str(info.value) == ("[initial] phi must lie within +-1e+06 rad (the bound on "
                               f"angles: docs/errors.md), got {beyond!r}")
    with pytest.raises(ConfigError, match=r"^\[initial\] theta must lie within"):
        from_dict({**data, "initial": {"theta": 10**300}})
    with pytest.raises(ConfigError, match=r"^\[control\] start\[1\] must lie within"):
        from_dict({**data, "control": {"start": [0.0, 1e20, 0.0, 0.0]}})


@pytest.mark.parametrize("command", ["exact", "accuracy"])
def test_a_huge_phi0_is_one_line(tmp_path, command):
    cfg = tmp_path / "run.toml"
    cfg.write_text(config_text("phi = 1e20"))
    extra = ["--out", tmp_path / "acc"] if command == "accuracy" else []
    proc = cli(command, cfg, *extra, cwd=tmp_path)
    one_line_error(proc, f"{cfg}: [initial] phi must lie within +-1e+06 rad (the bound on "
                         "angles: docs/errors.md), got 1e+20")
    assert listing(tmp_path) == ["run.toml"]


def test_a_disturbance_whose_energy_overflows_names_the_key():
    data = {"body1": {"mass": 1.0, "length": 1.0}, "body2": {"mass": 1.0, "length": 1.0},
            "torque": {"kind": "none", "limit": 0.05}}
    assert from_dict({**data, "control": {"disturbance": 1e150}}).control is not None
    with pytest.raises(ConfigError) as info:
        from_dict({**data, "control": {"disturbance": 1e300}})
    assert str(info.value) == ("[control] disturbance = 1e+300 rad/s on phi_dot gives the "
                               "pendulum an energy beyond double precision (got inf J): "
                               "rates too large")
    with pytest.raises(ConfigError, match=r"^\[control\] start = \[0.0, 0.05, 1e\+300, 0.0\]"):
        from_dict({**data, "control": {"start": [0.0, 0.05, 1e300, 0.0]}})


# ------------------------------------------------------------------ sweeps
def sweep_file(folder: Path, body: str, *, config: str = "base.toml") -> Path:
    (folder / "base.toml").write_text(config_text())
    path = folder / "s.toml"
    path.write_text(f'config = "{config}"\n' + textwrap.dedent(body))
    return path


SWEEP_CASES = [
    ("uniform-angle-1e308",
     "[sweep]\nrandom = {samples = 3, seed = 1}\n[sweep.vary]\n"
     "initial.phi = {low = -1e308, high = 1e308}\n",
     "[sweep.vary] initial.phi low must lie within +-1e+06 rad (the bound on angles: "
     "docs/errors.md), got -1e+308"),
    ("uniform-mass-1e308",
     "[sweep]\nrandom = {samples = 3, seed = 1}\n[sweep.vary]\n"
     "body1.mass = {low = -1e308, high = 1e308}\n",
     "[sweep.vary] body1.mass: the range low, high = -1e+308, 1e+308 is wider than double "
     "precision holds (its width overflows); give a narrower range"),
    ("grid-1e308",
     "[sweep]\n[sweep.vary]\nmodel.g = {start = -1e308, stop = 1e308, num = 3}\n",
     "[sweep.vary] model.g: the range start, stop = -1e+308, 1e+308 is wider than double "
     "precision holds (its width overflows); give a narrower range"),
    ("normal-1e308",
     "[sweep]\nrandom = {samples = 3, seed = 1}\n[sweep.vary]\n"
     "body1.mass = {mean = 1.0, std = 1e308}\n",
     "[sweep.vary] body1.mass: mean +- 10 std = 1.0 +- inf must lie within double "
     "precision; give a smaller std"),
    ("normal-angle",
     "[sweep]\nrandom = {samples = 3, seed = 1}\n[sweep.vary]\n"
     "initial.phi = {mean = 0.0, std = 1e19}\n",
     "[sweep.vary] initial.phi: mean +- 10 std = 0.0 +- 1e+20 must lie within +-1e+06 rad "
     "(the bound on angles: docs/errors.md); give a smaller std"),
    ("phi-1e20-period",
     '[sweep]\nrecord = ["final_state", "period"]\n[sweep.vary]\ninitial.phi = [1e20]\n',
     "[sweep.vary] initial.phi[0] must lie within +-1e+06 rad (the bound on angles: "
     "docs/errors.md), got 1e+20"),
    ("phi-1e19",
     "[sweep]\n[sweep.vary]\ninitial.phi = {start = 1.0, stop = 1e19, num = 2}\n",
     "[sweep.vary] initial.phi stop must lie within +-1e+06 rad (the bound on angles: "
     "docs/errors.md), got 1e+19"),
    ("dt-renorm-below-dt",
     '[sweep]\nrecord = ["final_state", "lyapunov"]\n'
     "lyapunov = {d0 = 1e-9, dt_renorm = 1e-300}\n[sweep.vary]\ninitial.phi = [1.0]\n",
     "[sweep] lyapunov.dt_renorm must be >= the step [solver] dt = 0.01 s (the pair is "
     "renormalised at a step's end), got 1e-300"),
]


@pytest.mark.parametrize(("name", "body", "message"), SWEEP_CASES,
                         ids=[c[0] for c in SWEEP_CASES])
def test_sweep_values_are_checked(tmp_path, name, body, message):
    path = sweep_file(tmp_path, body)
    with pytest.raises(ConfigError) as info:
        load_sweep(path)
    assert str(info.value) == f"{path}: {message}"
    assert message in DOCS.read_text(encoding="utf-8")


def test_a_sweep_config_with_a_top_level_key(tmp_path):
    path = sweep_file(tmp_path, "[sweep]\n[sweep.vary]\ninitial.phi = [0.1]\n")
    (tmp_path / "base.toml").write_text("foo = 1\n" + config_text())
    with pytest.raises(ConfigError) as info:
        load_sweep(path)
    assert str(info.value) == (
        f"{path}: config file {str(tmp_path / 'base.toml')!r} has a key foo = 1 at its top "
        "level; expected only the tables of a configuration (body1, body2, model, initial, "
        "solver, joints, torque, torque2, motor, control)")


@pytest.mark.parametrize(("kind", "said"), KINDS, ids=KIND_IDS)
def test_a_sweeps_config_that_is_not_a_file(tmp_path, kind, said):
    target = make_kind(tmp_path, "c.toml", kind)
    path = sweep_file(tmp_path, "[sweep]\n[sweep.vary]\ninitial.phi = [0.1]\n",
                      config=str(target))
    with pytest.raises(ConfigError) as info:
        load_sweep(path)
    assert str(info.value) == f"{path}: config file {str(target)!r} {said}, expected a TOML file"


@pytest.mark.parametrize("where", ["sweep", "config"])
def test_sweep_fifo_and_dev_zero_through_the_cli(tmp_path, where):
    os.mkfifo(tmp_path / "fifo.toml")
    if where == "sweep":
        path, shown = tmp_path / "fifo.toml", f"sweep file {str(tmp_path / 'fifo.toml')!r}"
        said = "is a FIFO (named pipe)"
    else:
        path = sweep_file(tmp_path, "[sweep]\n[sweep.vary]\ninitial.phi = [0.1]\n",
                          config="/dev/zero")
        shown, said = f"{path}: config file '/dev/zero'", "is a character device"
    before = listing(tmp_path)
    proc = cli("sweep", path, "--out", tmp_path / "out", cwd=tmp_path, timeout=60)
    one_line_error(proc, f"{shown} {said}, expected a TOML file")
    assert listing(tmp_path) == before


def test_sweep_tracebacks_are_one_line_through_the_cli(tmp_path):
    path = sweep_file(tmp_path, SWEEP_CASES[0][1])
    proc = cli("sweep", path, "--out", tmp_path / "out", cwd=tmp_path)
    one_line_error(proc, f"{path}: {SWEEP_CASES[0][2]}")
    assert listing(tmp_path) == ["base.toml", "s.toml"]


# ------------------------------------------------------------------ run files
def write_run(path: Path, rows: int = 11) -> Path:
    t = np.linspace(0.0, 0.1, rows)
    block = np.column_stack([t, *(np.full(rows, k, dtype=float) for k in range(1, 7))])
    path.write_text(",".join(COLUMNS) + "\n" + "\n".join(",".join(map(repr, r))
                                                         for r in block.tolist()) + "\n")
    return path


@pytest.mark.parametrize(("kind", "said"), KINDS, ids=KIND_IDS)
def test_a_run_file_that_is_not_a_file(tmp_path, kind, said):
    path = make_kind(tmp_path, "run.csv", kind)
    with pytest.raises(ConfigError) as info:
        read_run(path)
    assert str(info.value) == f"run file {str(path)!r} {said}, expected a .csv or .nc file"


def test_plot_of_a_fifo_returns_at_once(tmp_path):
    os.mkfifo(tmp_path / "run.csv")
    proc = cli("plot", tmp_path / "run.csv", "--out", tmp_path / "f.png", cwd=tmp_path,
               timeout=60)
    one_line_error(proc, f"run file {str(tmp_path / 'run.csv')!r} is a FIFO (named pipe), "
                         "expected a .csv or .nc file")
    assert listing(tmp_path) == ["run.csv"]


@pytest.mark.parametrize("suffix", [".csv", ".nc"])
def test_a_run_file_at_and_past_the_limit(tmp_path, suffix):
    """Sparse files of 10 GB and 10 GB + 1 byte: the first passes the size check (and
    is then refused for what it holds, without reading it whole), the second is
    refused before a byte is read."""
    at, over = tmp_path / f"at{suffix}", tmp_path / f"over{suffix}"
    for path, size in ((at, files.RUN_FILE_LIMIT), (over, files.RUN_FILE_LIMIT + 1)):
        with path.open("wb") as fh:
            fh.truncate(size)
    with pytest.raises(ConfigError) as info:
        read_run(over)
    assert str(info.value) == (f"run file {str(over)!r} is 10000000001 bytes (9.31 GiB), "
                               "more than the limit of 10000000000 bytes (9.31 GiB) for a "
                               "run file")
    if suffix == ".csv":  # NUL bytes, no newline: the header line is cut at its limit
        with pytest.raises(ConfigError) as info:
            read_run(at)
        assert str(info.value) == (f"run file {str(at)!r}: its header is longer than 4096 "
                                   "bytes; not a run's CSV")


def test_a_run_read_in_blocks_is_the_run_and_its_hash(tmp_path):
    """More rows than a block holds, with comments and a last line without newline."""
    import hashlib

    path = write_run(tmp_path / "run.csv", rows=100_003)
    text = path.read_text()
    lines = text.splitlines()
    lines.insert(50_000, "# a comment")
    path.write_text("\n".join(lines))  # no newline at the end
    run = read_run(path)
    assert run.samples == 100_003
    assert run.data["t"][-1] == 0.1 and run.data["p_theta"][12345] == 6.0
    assert np.all(np.diff(run.data["t"]) > 0)
    assert run.sha256 == hashlib.sha256(path.read_bytes()).hexdigest()


def test_a_bad_row_in_a_later_block_names_its_line(tmp_path):
    path = write_run(tmp_path / "run.csv", rows=200_000)
    lines = path.read_text().splitlines()
    fields = lines[150_001].split(",")
    fields[3] = "x"
    lines[150_001] = ",".join(fields)
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(ConfigError) as info:
        read_run(path)
    assert str(info.value) == (f"run file {str(path)!r} is not a CSV of numbers: line "
                               "150002, column 'theta_dot': 'x' is not a number")


# ------------------------------------------------------------------ metadata
def test_metadata_nested_1e5_deep_is_one_line(tmp_path):
    run = write_run(tmp_path / "run.csv")
    meta = tmp_path / "run.csv.json"
    meta.write_text("[" * 100_000 + "]" * 100_000)
    proc = cli("plot", run, "--out", tmp_path / "f.png", cwd=tmp_path)
    one_line_error(proc, f"metadata {str(meta)!r} nests objects or arrays more than 64 "
                         "levels deep; fix or remove it")
    assert listing(tmp_path) == ["run.csv", "run.csv.json"]


def test_the_depth_limit_is_inclusive():
    def nested(depth: int) -> str:
        return '{"a": ' * (depth - 1) + "[]" + "}" * (depth - 1)

    assert files._depth(json.loads(nested(files.JSON_DEPTH_LIMIT))) == files.JSON_DEPTH_LIMIT
    files.parse_json(nested(files.JSON_DEPTH_LIMIT), where="m")
    with pytest.raises(ConfigError, match=r"^m nests objects or arrays more than 64 levels"):
        files.parse_json(nested(files.JSON_DEPTH_LIMIT + 1), where="m")


@pytest.mark.parametrize("kind", ["fifo", "link-to-zero", "folder"])
def test_metadata_that_is_not_a_file_is_passed_over(tmp_path, kind):
    run = write_run(tmp_path / "run.csv")
    meta = make_kind(tmp_path, "run.csv.json", kind)
    proc = cli("plot", run, "--out", tmp_path / "f.png", "--quiet", cwd=tmp_path, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr.startswith(f"spatial-pendulum: note: metadata file {str(meta)!r}")
    assert proc.stderr.rstrip("\n").endswith("expected a JSON file; not used")
    assert (tmp_path / "f.png").exists()


# ------------------------------------------------------------------ memory
def _big_csv(path: Path, rows: int) -> None:
    """``rows`` rows of a run, written a block at a time with numpy (seconds)."""
    with path.open("w") as fh:
        fh.write(",".join(COLUMNS) + "\n")
        step = 1_000_000
        for a in range(0, rows, step):
            t = np.arange(a, min(rows, a + step)).astype(str)
            fh.write(",0.1,0.2,0.3,0.4,-5.0,0.0\n".join(t) + ",0.1,0.2,0.3,0.4,-5.0,0.0\n")


def _peak_rss(code: str, *args: str, cwd: Path) -> tuple[float, str]:
    """Peak resident memory [bytes] of ``python -c code args`` and its stdout."""
    script = ("import resource, sys\n" + code +
              "\nprint(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024)\n")
    proc = subprocess.run([sys.executable, "-c", script, *args], capture_output=True,
                          text=True, cwd=cwd, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    lines = proc.stdout.split()
    return float(lines[-1]), " ".join(lines[:-1])


@pytest.mark.slow
def test_reading_1e7_rows_stays_near_the_samples_size(tmp_path):
    """The 1e7 x 7 samples take 560 MB as float64. Read whole and parsed by np.loadtxt
    (before), the reading alone allocated 2.3 GB at its peak; read in blocks into
    columns sized from the file, the peak is the columns, a block of text and its
    parse. Measured as the allocations' peak (tracemalloc, which numpy reports its
    arrays to) in a fresh process: the resident size of the same run varied from 0.8
    to 3 GB with the machine's state (huge pages), the allocations do not."""
    rows = 10_000_000
    path = tmp_path / "run.csv"
    _big_csv(path, rows)
    _rss, out = _peak_rss("import tracemalloc\n"
                          "from spatial_pendulum.io.runfile import read_run\n"
                          "tracemalloc.start()\n"
                          "r = read_run(sys.argv[1]); print(r.samples)\n"
                          "print(tracemalloc.get_traced_memory()[1] // 1024)", str(path),
                          cwd=tmp_path)
    samples, traced = out.split()
    assert samples == str(rows)
    columns = rows * len(COLUMNS) * 8
    # the columns (sized from the file's bytes per row: at most 1.02x the rows plus the
    # growth of an underestimate) and one block's text and parse: under 1.5x the columns
    assert columns <= int(traced) * 1024 < 1.5 * columns, f"{int(traced) / 1e6:.0f} MB"


# ------------------------------------------------- what a name is, before it is opened
@pytest.mark.parametrize("kind", ["fifo", "link-to-zero", "folder"])
def test_a_name_that_is_no_regular_file_is_refused_before_it_is_opened(tmp_path, kind,
                                                                      monkeypatch):
    """Opening a device can act (a tape rewinds, a watchdog arms): the name is looked
    at with stat first and the file is never opened (the one opener is not called)."""
    path = make_kind(tmp_path, "x.toml", kind)
    opened = []
    monkeypatch.setattr(files, "_open", lambda p: opened.append(p) or os.open(p, os.O_RDONLY))
    with pytest.raises(ConfigError, match=r"^config file .* is (a|an) .*, expected a TOML file"):
        load_config(path)
    assert opened == []
    regular = tmp_path / "run.toml"
    regular.write_text("[body1]\nmass = 1.0\n")
    with pytest.raises(ConfigError):  # a regular file is opened (and read, and checked)
        load_config(regular)
    assert opened == [regular]


# ----------------------------------------------- a NetCDF declaring more than it holds
def _declared_netcdf(path: Path, rows: int) -> None:
    """A NetCDF-4 run of a few kB that declares ``rows`` samples (fill values, no data
    written): h5netcdf's own file, as `simulate` writes one, but never filled."""
    import h5netcdf

    with h5netcdf.File(path, "w") as f:
        f.dimensions = {"t": rows}
        for c in COLUMNS:
            f.create_variable(c, ("t",), "f8", chunks=(min(rows, 1 << 16),), fillvalue=0.0)


def test_a_netcdf_declaring_1e10_samples_is_refused_before_it_is_decoded(tmp_path):
    path = tmp_path / "big.nc"
    _declared_netcdf(path, 10**10)
    assert path.stat().st_size < 100_000  # the file's size bounds nothing
    proc = cli("plot", path, "--out", tmp_path / "f.png", cwd=tmp_path, timeout=60)
    assert proc.returncode == 2, proc.stderr
    head = (f"spatial-pendulum: error: run file {str(path)!r}: 10000000000 samples x "
            f"{len(COLUMNS)} columns x 2 copies of 8 bytes need 1.12 TB; the limit is ")
    tail = ": change the run file (a shorter run, or a larger output_dt)\n"
    assert re.fullmatch(re.escape(head) + r"[^\n]+" + re.escape(tail), proc.stderr), \
        proc.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["big.nc"]


def test_a_netcdf_within_the_memory_limit_is_read(tmp_path):
    """A NetCDF of 1000 samples, written in full: read whole."""
    import h5netcdf

    path = tmp_path / "small.nc"
    with h5netcdf.File(path, "w") as f:
        f.dimensions = {"t": 1000}
        for c in COLUMNS:
            f.create_variable(c, ("t",), "f8", data=np.arange(1000.0) if c == "t"
                              else np.zeros(1000))
    run = read_run(path)
    assert run.samples == 1000
    np.testing.assert_array_equal(run.data["t"], np.arange(1000.0))
