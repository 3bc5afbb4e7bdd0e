"""The README's command lines run as typed, in order, in a fresh copy of the
examples (what a new user does after the two set-up commands)."""

import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"


def usage_lines() -> list[str]:
    text = README.read_text()
    block = text[text.index("### Command line"):]
    block = re.search(r"```bash\n(.*?)```", block, flags=re.DOTALL).group(1)
    return [line.split("  #")[0].strip() for line in block.splitlines() if line.strip()]


def test_the_block_is_the_commands_only():
    lines = usage_lines()
    assert len(lines) >= 8 and all(line.startswith("spatial-pendulum ") for line in lines)
    assert not any("[" in line for line in lines)  # no notation a shell cannot run


@pytest.mark.slow
@pytest.mark.mujoco
def test_usage_lines_run_in_order(tmp_path):
    pytest.importorskip("mujoco")
    shutil.copytree(ROOT / "examples", tmp_path / "examples")
    exe = [sys.executable, "-m", "spatial_pendulum"]
    for line in usage_lines():
        args = shlex.split(line)[1:]
        proc = subprocess.run([*exe, *args], cwd=tmp_path, capture_output=True, text=True,
                              timeout=600)
        assert proc.returncode == 0, f"{line}: {proc.stderr}"
        assert "Traceback" not in proc.stderr
    for name in ("run.csv", "run.csv.json", "run.nc", "run.nc.json", "run.pdf", "double.csv",
                 "out/paper", "out/validate.json", "out/exact.json", "out/accuracy",
                 "out/control.json", "out/control/swing_up.png", "out/sweep/sweep.nc",
                 "out/orbits.json", "out/orbits/bifurcation_diagram.png", "orbit.csv"):
        assert (tmp_path / name).exists(), name
