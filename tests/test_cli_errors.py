"""The catalogue of bad inputs (docs/errors.md), command-line side: every entry
exits with status 2 (bad input) or 3 (a run that failed), prints exactly one line
``spatial-pendulum: error: ...`` (or ``failed: ...``) on stderr and no traceback,
and leaves no output file, nor any temporary file, behind.

Most tests call ``main([...])`` in-process (fast); two run the real
``python -m spatial_pendulum.cli.main`` to check what a user's shell sees.
"""

from __future__ import annotations

import errno
import subprocess
import sys
from pathlib import Path

import pytest

from spatial_pendulum.cli.main import EXIT_FAILED_RUN, EXIT_USAGE, main
from test_bad_inputs import BLOW_UP, CONFIG_CASES, FILE_CASES, make, toml

GOOD = toml(solver="t_end = 0.5")
BLOW_UP_TOML = toml(initial="phi = 3.0\nphi_dot = 50.0",
                    solver=f'method = "rk4"\ndt = {BLOW_UP["dt"]}\nt_end = {BLOW_UP["t_end"]}')


def files_in(folder: Path) -> list[str]:
    """Every file below ``folder`` (temporary ``.name.xxx.tmp`` files included)."""
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


def run_cli(capsys, *argv: str) -> tuple[int, str, str]:
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def assert_one_line_error(err: str, expected: str) -> None:
    assert err == expected + "\n", err
    assert "Traceback" not in err


@pytest.mark.parametrize("name, text, message", CONFIG_CASES, ids=[c[0] for c in CONFIG_CASES])
def test_config_catalogue_through_the_cli(capsys, tmp_path, name, text, message):
    cfg = tmp_path / "run.toml"
    cfg.write_text(text, encoding="utf-8")
    code, out, err = run_cli(capsys, "simulate", cfg, "--out", tmp_path / "run.csv", "--quiet")
    assert code == EXIT_USAGE
    assert out == ""
    assert_one_line_error(err, f"spatial-pendulum: error: {cfg}: {message}")
    assert files_in(tmp_path) == ["run.toml"]


@pytest.mark.parametrize("name, content, message", FILE_CASES, ids=[c[0] for c in FILE_CASES])
def test_file_catalogue_through_the_cli(capsys, tmp_path, name, content, message):
    cfg = tmp_path / "run.toml"
    make(cfg, content)
    before = files_in(tmp_path)
    code, out, err = run_cli(capsys, "simulate", cfg, "--out", tmp_path / "run.csv")
    assert code == EXIT_USAGE and out == ""
    assert_one_line_error(err, "spatial-pendulum: error: " + message.format(path=str(cfg)))
    assert files_in(tmp_path) == before


def test_unreadable_config(capsys, tmp_path, monkeypatch):
    """Root ignores chmod 000: the permission error is injected (see test_bad_inputs)."""
    cfg = tmp_path / "run.toml"
    cfg.write_text(GOOD, encoding="utf-8")

    def denied(path):
        raise PermissionError(errno.EACCES, "Permission denied", str(path))

    monkeypatch.setattr("spatial_pendulum.io.files._open", denied)  # the one opener
    code, _, err = run_cli(capsys, "simulate", cfg, "--out", tmp_path / "run.csv")
    assert code == EXIT_USAGE
    assert_one_line_error(
        err, f"spatial-pendulum: error: config file {str(cfg)!r} cannot be read: permission denied")
    assert files_in(tmp_path) == ["run.toml"]


@pytest.fixture
def cfg(tmp_path) -> Path:
    path = tmp_path / "run.toml"
    path.write_text(GOOD, encoding="utf-8")
    return path


def test_output_in_missing_folders_creates_them(capsys, tmp_path, cfg):
    """Like ``mkdir -p``: the missing folders are made by the commit..."""
    out = tmp_path / "missing" / "deeper" / "run.csv"
    code, _, err = run_cli(capsys, "simulate", cfg, "--out", out, "--quiet")
    assert code == 0 and err == ""
    assert files_in(out.parent) == ["run.csv", "run.csv.json"]


def test_missing_folders_are_removed_when_the_run_fails(capsys, tmp_path):
    """... and removed again when nothing is written."""
    cfg = tmp_path / "run.toml"
    cfg.write_text(BLOW_UP_TOML, encoding="utf-8")
    out = tmp_path / "missing" / "deeper" / "run.csv"
    code, _, _ = run_cli(capsys, "simulate", cfg, "--out", out, "--quiet")
    assert code == EXIT_FAILED_RUN
    assert files_in(tmp_path) == ["run.toml"]


def test_output_folder_not_writable(capsys, tmp_path, cfg, monkeypatch):
    """Root writes everywhere: the access check is answered 'no' for the folder."""
    import spatial_pendulum.io.output as output

    monkeypatch.setattr(output.os, "access", lambda path, mode: False)
    code, _, err = run_cli(capsys, "simulate", cfg, "--out", tmp_path / "run.csv")
    assert code == EXIT_USAGE
    assert_one_line_error(err, f"spatial-pendulum: error: --out: folder {str(tmp_path)!r} "
                               "is not writable")
    assert files_in(tmp_path) == ["run.toml"]


@pytest.mark.parametrize("existing", ["run.csv", "run.csv.json"])
def test_existing_output_refused_without_force(capsys, tmp_path, cfg, existing):
    (tmp_path / existing).write_text("keep me")
    code, _, err = run_cli(capsys, "simulate", cfg, "--out", tmp_path / "run.csv", "--quiet")
    assert code == EXIT_USAGE
    name = "--out" if existing == "run.csv" else "metadata file"
    assert_one_line_error(err, f"spatial-pendulum: error: {name}: "
                               f"{str(tmp_path / existing)!r} exists; pass --force to "
                               "overwrite it")
    assert (tmp_path / existing).read_text() == "keep me"
    assert files_in(tmp_path) == sorted(["run.toml", existing])
    # --force overwrites both, atomically
    code, _, err = run_cli(capsys, "simulate", cfg, "--out", tmp_path / "run.csv", "--quiet",
                           "--force")
    assert code == 0 and err == ""
    assert files_in(tmp_path) == ["run.csv", "run.csv.json", "run.toml"]
    assert (tmp_path / "run.csv").read_text().startswith("t,theta,phi,theta_dot,phi_dot")


@pytest.mark.parametrize(("name", "fmt", "message"), [
    ("run.json", None, "--out must end in .csv or .nc (the format follows the extension), "
                       "got {out!r}"),
    ("run.txt", "csv", "--out must end in .csv or .nc (the format follows the extension), "
                       "got {out!r}"),
    ("run.nc", "csv", "--format csv contradicts --out {out!r} (a .nc file is netcdf); leave "
                      "--format out"),
    ("run.csv", "netcdf", "--format netcdf contradicts --out {out!r} (a .csv file is csv); "
                          "leave --format out"),
])
def test_output_format_follows_the_extension(capsys, tmp_path, cfg, name, fmt, message):
    """The format is the output's extension: a file whose contents contradict its
    name (CSV text in a .nc) is never written."""
    out = str(tmp_path / name)
    extra = ["--format", fmt] if fmt else []
    code, _, err = run_cli(capsys, "simulate", cfg, "--out", out, "--quiet", *extra)
    assert code == EXIT_USAGE
    assert_one_line_error(err, "spatial-pendulum: error: " + message.format(out=out))
    assert files_in(tmp_path) == ["run.toml"]


def test_csv_and_netcdf_of_one_config_do_not_collide(capsys, tmp_path, cfg):
    """Each output's metadata is named after it: run.csv.json and run.nc.json."""
    for name in ("run.csv", "run.nc"):
        code, _, err = run_cli(capsys, "simulate", cfg, "--out", tmp_path / name, "--quiet")
        assert code == 0 and err == ""
    assert files_in(tmp_path) == ["run.csv", "run.csv.json", "run.nc", "run.nc.json",
                                  "run.toml"]
    import xarray as xr

    with xr.open_dataset(tmp_path / "run.nc", engine="h5netcdf") as ds:
        assert ds.sizes["t"] == len((tmp_path / "run.csv").read_text().splitlines()) - 1


def test_blow_up_exits_3_and_writes_nothing(capsys, tmp_path):
    cfg = tmp_path / "run.toml"
    cfg.write_text(BLOW_UP_TOML, encoding="utf-8")
    code, out, err = run_cli(capsys, "simulate", cfg, "--out", tmp_path / "run.csv")
    assert code == EXIT_FAILED_RUN and out == ""
    assert_one_line_error(
        err, "spatial-pendulum: failed: the state became non-finite at t = 2 s (last finite "
             "sample 1 s); no output written")
    assert files_in(tmp_path) == ["run.toml"]


def test_rates_too_large_at_the_start(capsys, tmp_path):
    cfg = tmp_path / "run.toml"
    cfg.write_text(toml(initial="theta_dot = 1e300"), encoding="utf-8")
    code, _, err = run_cli(capsys, "simulate", cfg, "--out", tmp_path / "run.csv")
    assert code == EXIT_USAGE
    assert_one_line_error(
        err, "spatial-pendulum: error: the equations of motion are not finite at the initial "
             "state y0 = [0.0, 0.0, 1e+300, 0.0] (dy/dt = [1e+300, 0.0, nan, nan]): rates "
             "too large for double precision")
    assert files_in(tmp_path) == ["run.toml"]


def test_netcdf_without_h5py_is_one_line(capsys, tmp_path, cfg, monkeypatch):
    """h5netcdf needs h5py to write; without it: a message, not an ImportError."""
    # import the real h5netcdf first: imported while h5py is blocked, it would
    # remember h5py as missing for the rest of the session
    import h5netcdf.core  # noqa: F401  (a runtime dependency: never skipped)
    monkeypatch.setitem(sys.modules, "h5py", None)  # import h5py now raises ImportError
    code, _, err = run_cli(capsys, "simulate", cfg, "--out", tmp_path / "run.nc", "--quiet",
                           "--format", "netcdf")
    assert code == EXIT_USAGE
    assert err.startswith("spatial-pendulum: error: --format netcdf needs the h5py package, "
                          "got ImportError: ")
    assert err.endswith("; install it (pip install h5py) or use --format csv\n")
    assert err.count("\n") == 1
    assert files_in(tmp_path) == ["run.toml"]


@pytest.mark.parametrize("argv, fragment", [
    (["simulate"], "the following arguments are required: config, --out"),
    (["simulate", "run.toml", "--out", "x.csv", "--format", "xlsx"],
     "argument --format: invalid choice: 'xlsx'"),
    (["simulte"], "argument COMMAND: invalid choice: 'simulte'"),
])
def test_usage_errors_exit_2(capsys, argv, fragment):
    with pytest.raises(SystemExit) as info:
        main(argv)
    _, err = capsys.readouterr()
    assert info.value.code == EXIT_USAGE
    assert fragment in err and "Traceback" not in err


# ------------------------------------------------------------ real processes
def _process(tmp_path, *argv):
    return subprocess.run([sys.executable, "-m", "spatial_pendulum.cli.main", *map(str, argv)],
                          capture_output=True, text=True, cwd=tmp_path, timeout=300)


def test_process_bad_config_one_line_no_traceback(tmp_path):
    cfg = tmp_path / "run.toml"
    cfg.write_text(toml(body1="mass = -1.0\nlength = 1.0"), encoding="utf-8")
    proc = _process(tmp_path, "simulate", "run.toml", "--out", "run.csv")
    assert proc.returncode == EXIT_USAGE
    assert proc.stderr == ("spatial-pendulum: error: run.toml: body1.mass must be > 0 kg, "
                           "got -1.0\n")
    assert proc.stdout == "" and files_in(tmp_path) == ["run.toml"]


def test_process_blow_up_one_line_no_traceback(tmp_path):
    (tmp_path / "run.toml").write_text(BLOW_UP_TOML, encoding="utf-8")
    proc = _process(tmp_path, "simulate", "run.toml", "--out", "run.csv", "--quiet")
    assert proc.returncode == EXIT_FAILED_RUN
    assert proc.stderr.count("\n") == 1 and proc.stderr.startswith("spatial-pendulum: failed:")
    assert files_in(tmp_path) == ["run.toml"]


# ------------------------------------------- other commands: generic behaviour
def test_equations_missing_config(capsys, tmp_path):
    missing = tmp_path / "nope.toml"
    code, out, err = run_cli(capsys, "equations", missing)
    assert code == EXIT_USAGE and out == ""
    assert_one_line_error(err, f"spatial-pendulum: error: config file {str(missing)!r} "
                               "does not exist")


def test_validate_missing_config(capsys, tmp_path):
    missing = tmp_path / "nope.toml"
    code, _, err = run_cli(capsys, "validate", missing, "--out", tmp_path / "out")
    assert code == EXIT_USAGE
    assert_one_line_error(err, f"spatial-pendulum: error: config file {str(missing)!r} "
                               "does not exist")
    assert files_in(tmp_path) == []


@pytest.mark.mujoco
def test_validate_refuses_existing_output(capsys, tmp_path, cfg):
    out = tmp_path / "out"
    out.mkdir()
    (out / "fig4_theta_dot.png").write_text("keep me")
    code, _, err = run_cli(capsys, "validate", cfg, "--out", out, "--quiet")
    assert code == EXIT_USAGE
    assert_one_line_error(err, f"spatial-pendulum: error: --out: "
                               f"{str(out / 'fig4_theta_dot.png')!r} exists; pass --force to "
                               "overwrite it")
    assert files_in(out) == ["fig4_theta_dot.png"]
    assert (out / "fig4_theta_dot.png").read_text() == "keep me"


def test_paper_refuses_existing_output(capsys, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "summary.json").write_text("keep me")
    code, _, err = run_cli(capsys, "paper", "--out", out, "--quiet")
    assert code == EXIT_USAGE
    assert_one_line_error(err, f"spatial-pendulum: error: --out: {str(out / 'summary.json')!r}"
                               " exists; pass --force to overwrite it")
    assert files_in(out) == ["summary.json"]


def test_paper_output_below_a_missing_folder(capsys, tmp_path):
    out = tmp_path / "missing" / "out"
    code, _, err = run_cli(capsys, "paper", "--out", out, "--quiet")
    assert code == 0 and err == ""
    assert "summary.json" in files_in(out)


@pytest.mark.parametrize("command", ["exact", "accuracy"])
def test_exact_and_accuracy_missing_config(capsys, tmp_path, command):
    missing = tmp_path / "nope.toml"
    argv = [command, missing] + (["--out", tmp_path / "out"] if command == "accuracy" else [])
    code, out, err = run_cli(capsys, *argv)
    assert code == EXIT_USAGE and out == ""
    assert_one_line_error(err, f"spatial-pendulum: error: config file {str(missing)!r} "
                               "does not exist")
    assert files_in(tmp_path) == []


def test_exact_refuses_existing_json(capsys, tmp_path, cfg):
    out = tmp_path / "exact.json"
    out.write_text("keep me")
    code, _, err = run_cli(capsys, "exact", cfg, "--json", out)
    assert code == EXIT_USAGE
    assert_one_line_error(err, f"spatial-pendulum: error: --json: {str(out)!r} exists; pass "
                               "--force to overwrite it")
    assert out.read_text() == "keep me"


def test_accuracy_refuses_existing_output(capsys, tmp_path, cfg):
    out = tmp_path / "out"
    out.mkdir()
    (out / "accuracy.json").write_text("keep me")
    code, _, err = run_cli(capsys, "accuracy", cfg, "--out", out, "--quiet")
    assert code == EXIT_USAGE
    assert_one_line_error(err, f"spatial-pendulum: error: --out: {str(out / 'accuracy.json')!r}"
                               " exists; pass --force to overwrite it")
    assert files_in(out) == ["accuracy.json"]
