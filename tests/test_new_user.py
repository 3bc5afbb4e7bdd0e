"""What a new user meets first (issue 10, items 2-5): ``python -m spatial_pendulum``,
the README's directions to the command and its angle units, p_theta reported as a
drift only where it is conserved, and failure messages that agree with what was
written."""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from spatial_pendulum.analysis.oscillation import summarize
from spatial_pendulum.cli.main import EXIT_FAILED_RUN, EXIT_USAGE, main
from spatial_pendulum.model.params import PendulumParams
from spatial_pendulum.simulation.simulate import simulate

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
PAPER_TOML = ROOT / "examples" / "paper.toml"


def rods(**kw) -> PendulumParams:
    return PendulumParams.uniform_rods(mass1=1.0, length1=1.0, mass2=1.0, length2=1.0, **kw)


def paper_toml(**solver: str) -> str:
    """examples/paper.toml with lines of [solver] replaced (``dt="0.5"``)."""
    text = PAPER_TOML.read_text(encoding="utf-8")
    for key, value in solver.items():
        text, n = re.subn(rf"(?m)^{key} = .*$", f"{key} = {value}", text)
        assert n == 1, key
    return text


def files_in(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


# ------------------------------------------------- 2. python -m spatial_pendulum
def module(*argv: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "spatial_pendulum", *argv], cwd=cwd,
                          capture_output=True, text=True, timeout=300)


def test_python_m_gives_the_version_and_the_help(tmp_path):
    from spatial_pendulum import __version__

    r = module("--version", cwd=tmp_path)
    assert (r.returncode, r.stdout, r.stderr) == (0, f"spatial-pendulum {__version__}\n", "")
    r = module("--help", cwd=tmp_path)
    assert r.returncode == 0 and r.stdout.startswith("usage: spatial-pendulum ")
    assert "simulate" in r.stdout
    r = module(cwd=tmp_path)  # no command: the help, exit 2, as the script does
    assert r.returncode == EXIT_USAGE and r.stdout.startswith("usage: spatial-pendulum ")


def test_python_m_has_the_exit_codes_of_the_command(tmp_path):
    """0 for a run, 2 for bad input (argparse's and the package's), 3 for a failed
    run: the same codes and messages as cli.main.main."""
    good = tmp_path / "good.toml"
    good.write_text(paper_toml(t_end="0.05", output_dt="0.01"), encoding="utf-8")
    r = module("simulate", str(good), "--out", "run.csv", "--quiet", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "run.csv").read_text().startswith("t,theta,phi,")

    r = module("simulate", "missing.toml", "--out", "x.csv", cwd=tmp_path)
    assert r.returncode == EXIT_USAGE
    assert r.stderr == "spatial-pendulum: error: config file 'missing.toml' does not exist\n"

    r = module("simulate", str(good), cwd=tmp_path)  # --out missing: argparse
    assert r.returncode == EXIT_USAGE and "the following arguments are required: --out" in r.stderr

    bad = tmp_path / "bad.toml"
    bad.write_text(paper_toml(dt="0.5"), encoding="utf-8")
    r = module("simulate", str(bad), "--out", "bad.csv", cwd=tmp_path)
    assert r.returncode == EXIT_FAILED_RUN and r.stdout == ""
    assert r.stderr == ("spatial-pendulum: failed: the state became non-finite at t = 3 s "
                        "(last finite sample 2.5 s); no output written\n")
    assert not (tmp_path / "bad.csv").exists()


# ------------------------------------------------------------------ 2, 3. README
def test_readme_says_how_to_reach_the_command_right_after_the_set_up():
    text = README.read_text(encoding="utf-8")
    setup_end = text.index("make test")
    setup_end = text.index("```", setup_end) + 3
    first_paragraph = text[setup_end:].strip().split("\n\n")[0]
    for needed in ("`. .venv/bin/activate`", "`.venv/bin/spatial-pendulum`",
                   "python -m spatial_pendulum"):
        assert needed in first_paragraph, needed
    assert text.index(". .venv/bin/activate") < text.index("## Usage")


def test_readme_states_the_angle_units_of_toml_and_api_side_by_side():
    text = README.read_text(encoding="utf-8")
    table = text[text.index("### Angles"):]
    table = table[:table.index("\n\n", table.index("| ---"))]
    row = next(line for line in table.splitlines() if line.startswith("| geometry"))
    assert "`tilt`" in row and "`axis_angle`" in row
    assert row.index("degrees") < row.index("radians")  # TOML column, then the API's
    row = next(line for line in table.splitlines() if line.startswith("| initial state"))
    assert "degrees" not in row and row.count("radians") == 2


def test_readme_angle_units_are_the_code_s():
    """What the table says: [model] angles in degrees, [initial] in radians,
    PendulumParams in radians."""
    from spatial_pendulum.io.config import from_dict

    cfg = from_dict({"body1": {"mass": 1.0, "length": 1.0}, "body2": {"mass": 1.0, "length": 1.0},
                     "model": {"tilt": 90.0, "axis_angle": 0.0}, "initial": {"phi": 1.0}})
    assert cfg.params.tilt == math.pi / 2 and cfg.params.axis_angle == 0.0
    assert cfg.y0[1] == 1.0
    assert cfg.params == PendulumParams.uniform_rods(mass1=1.0, length1=1.0, mass2=1.0,
                                                     length2=1.0, tilt=math.pi / 2,
                                                     axis_angle=0.0)


def test_readme_shows_the_plane_double_pendulum():
    text = README.read_text(encoding="utf-8")
    section = text[text.index("**The plane double pendulum**"):]
    assert "`tilt = 90`" in section[:400] and "`axis_angle = 0`" in section[:400]
    assert "theta2 = theta + phi" in section[:800]
    assert "tilt=math.pi / 2, axis_angle=0" in section[:1400]


# -------------------------------------------------- 4. p_theta: drift or range
@pytest.mark.parametrize(("kw", "conserved"), [
    ({}, True),
    ({"tilt": math.pi}, True),  # the axis vertical, pointing down
    ({"tilt": math.radians(180.0)}, True),  # as a config file gives it
    ({"tilt": math.pi / 6, "g": 0.0}, True),  # no gravity, no torque
    ({"tilt": math.pi / 6}, False),
    ({"tilt": math.pi / 2, "axis_angle": 0.0}, False),  # the plane double pendulum
])
def test_trajectory_says_whether_p_theta_is_conserved(kw, conserved):
    traj = simulate(rods(**kw), (0.0, 1.0, 0.5, 0.0), 2.0, rtol=1e-12, atol=1e-12)
    assert traj.p_theta_conserved is conserved
    s = traj.summary()
    assert s["p_theta_conserved"] is conserved
    assert s["p_theta_initial"] == traj.p_theta[0]
    assert s["p_theta_range"] == [float(np.min(traj.p_theta)), float(np.max(traj.p_theta))]
    assert list(traj.p_theta_range) == s["p_theta_range"]
    if conserved:  # a drift, and a small one: an integration error
        assert s["p_theta_drift"] == traj.p_theta_drift < 1e-10
    else:  # a quantity of the motion, which gravity changes
        assert "p_theta_drift" not in s
        assert s["p_theta_range"][1] - s["p_theta_range"][0] > 0.1
    attrs = traj.to_xarray().attrs
    assert attrs["p_theta_conserved"] == int(conserved)
    assert ("p_theta_drift" in attrs) is conserved
    label = summarize(traj, "run")
    assert bool(np.isfinite(label.p_theta_drift)) is conserved
    assert (label.row()[-1] == "not conserved") is (not conserved)
    assert (label.as_dict()["p_theta_drift"] is None) is (not conserved)


def test_summary_without_samples_has_no_range():
    traj = simulate(rods(), (0.0, 1.0, 0.0, 0.0), 1.0, t_eval=[0.5])
    empty = type(traj)(t=traj.t[:0], y=traj.y[:0], energy=traj.energy[:0],
                       p_theta=traj.p_theta[:0], status=0, message="", method="dop853",
                       nfev=0, nsteps=0, nrejected=0, params=traj.params)
    s = empty.summary()
    assert s["p_theta_range"] is None and s["p_theta_initial"] is None
    assert empty.p_theta_range is None


def test_cli_summary_line_and_metadata_for_a_tilted_axis(capsys, tmp_path):
    """The issue's case: a tilted axis printed "p_theta drift 1.163e+00"."""
    cfg = tmp_path / "tilted.toml"
    cfg.write_text(paper_toml(t_end="2.0").replace("g = 9.81", "g = 9.81\ntilt = 30.0"),
                   encoding="utf-8")
    code = main(["simulate", str(cfg), "--out", str(tmp_path / "run.csv")])
    out, err = capsys.readouterr()
    assert code == 0, err
    line = out.splitlines()[-1]
    assert "drift" not in line.split("J, ", 1)[1], line
    match = re.search(r"p_theta from (\S+) to (\S+) kg m\^2/s \(not conserved: the fixed axis "
                      r"is not vertical\)$", line)
    assert match, line
    (meta_file,) = [p for p in tmp_path.iterdir() if p.suffix == ".json"]
    summary = json.loads(meta_file.read_text())["summary"]
    assert summary["p_theta_conserved"] is False and "p_theta_drift" not in summary
    lo, hi = summary["p_theta_range"]
    # printed to 6 significant digits: rounding <= 5e-6 relative (measured 4.5e-6 on lo)
    assert float(match[1]) == pytest.approx(lo, rel=1e-5, abs=0)
    assert float(match[2]) == pytest.approx(hi, rel=1e-5, abs=0)
    assert hi - lo > 1.0


def test_cli_summary_line_for_a_vertical_axis(capsys, tmp_path):
    cfg = tmp_path / "paper.toml"
    cfg.write_text(paper_toml(t_end="0.5"), encoding="utf-8")
    code = main(["simulate", str(cfg), "--out", str(tmp_path / "run.csv")])
    out, _ = capsys.readouterr()
    assert code == 0
    assert re.search(r", p_theta drift \S+ kg m\^2/s$", out.splitlines()[-1])
    (meta_file,) = [p for p in tmp_path.iterdir() if p.suffix == ".json"]
    summary = json.loads(meta_file.read_text())["summary"]
    assert summary["p_theta_conserved"] is True and summary["p_theta_drift"] < 1e-12


# --------------------------------------- 5. failure messages that tell the truth
def test_library_message_says_where_the_samples_stop():
    """paper.toml with dt = 0.5: RK4 blows up in the step that ends at t = 3 s."""
    traj = simulate(rods(), (0.0, math.pi / 3, 0.0, 0.0), 10.0, method="rk4", dt=0.5,
                    output_dt=0.01)
    assert traj.status == -1
    assert traj.message == "The state became non-finite at t = 3 s (last finite sample 2.5 s)."
    assert traj.t[-1] == 2.5 and np.all(np.isfinite(traj.y))


def test_step_budget_message_names_the_last_sample():
    traj = simulate(rods(), (0.0, 1.0, 0.0, 0.0), 10.0, max_steps=5)
    assert traj.status == -3
    match = re.fullmatch(r"The step budget max_steps was exhausted at t = (\S+) s "
                         r"\(last sample (\S+) s\)\.", traj.message)
    assert match, traj.message
    # the sample time as printed (6 significant digits: <= 5e-6 relative; measured 0 at 0.19)
    assert float(match[2]) == pytest.approx(traj.t[-1], rel=1e-5, abs=0)
    assert traj.t[-1] < float(match[1])


def test_cli_message_says_only_what_happened_and_that_nothing_was_written(capsys, tmp_path):
    cfg = tmp_path / "run.toml"
    cfg.write_text(paper_toml(dt="0.5"), encoding="utf-8")
    code = main(["simulate", str(cfg), "--out", str(tmp_path / "run.csv")])
    out, err = capsys.readouterr()
    assert code == EXIT_FAILED_RUN and out == ""
    assert err == ("spatial-pendulum: failed: the state became non-finite at t = 3 s "
                   "(last finite sample 2.5 s); no output written\n")
    assert "output stops" not in err
    assert files_in(tmp_path) == ["run.toml"]
