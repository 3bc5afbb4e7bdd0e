"""CI's skip accounting (tests/conftest.py): with the environment variable CI set, a
skip whose reason EXPECTED_SKIPS does not allow fails the run; without CI it stays a
counted skip. Checked on a throw-away suite that uses this conftest."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

HERE = Path(__file__).resolve().parent

SUITE = '''
import pytest

from helpers import optional_import


def test_runs():
    assert True


def test_skips_for_a_missing_package():
    optional_import("no_such_package_spatial_pendulum", "nothing")


@pytest.mark.xfail(reason="an expected failure is not a skip", strict=True)
def test_xfails():
    raise AssertionError
'''


def _run(folder: Path, ci: str | None) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "CI"}
    if ci is not None:
        env["CI"] = ci
    return subprocess.run([sys.executable, "-m", "pytest", "-q", "-rs", "-p",
                           "no:cacheprovider", str(folder)], cwd=folder, env=env,
                          capture_output=True, text=True, check=False)


@pytest.fixture
def suite(tmp_path):
    for name in ("conftest.py", "helpers.py"):
        shutil.copy(HERE / name, tmp_path / name)
    (tmp_path / "test_suite.py").write_text(SUITE, encoding="utf-8")
    return tmp_path


@pytest.mark.slow  # two pytest runs in subprocesses (~6 s each)
def test_a_skip_is_counted_outside_ci_and_fails_under_ci(suite):
    res = _run(suite, None)
    assert res.returncode == 0, res.stdout
    assert "1 passed, 1 skipped, 1 xfailed" in res.stdout
    assert "needs the optional 'no_such_package_spatial_pendulum' package" in res.stdout
    res = _run(suite, "true")
    assert res.returncode == 1, res.stdout
    assert "skips that CI does not expect" in res.stdout
    assert "test_skips_for_a_missing_package: needs the optional" in res.stdout
    assert "1 unexpected skip(s)" in res.stdout
    assert "test_xfails" not in res.stdout.split("skips that CI does not expect")[1]


def test_the_heyoka_skip_is_expected_only_where_heyoka_cannot_install(tmp_path):
    import conftest

    numpy1, no_wheel = [e for e in conftest.EXPECTED_SKIPS if "heyoka" in e[0]]
    assert numpy1[1] == (int(np.__version__.split(".")[0]) < 2) and "numpy >= 2" in numpy1[2]
    assert no_wheel[1] == ("heyoka" in conftest.left_out_extras()) and "wheel" in no_wheel[2]
    reason = "needs the optional 'heyoka' package (pip install 'spatial-pendulum[heyoka]')"
    assert conftest._expected(reason) == (numpy1[1] or no_wheel[1])
    # the installer's record, one extra a line (tools/install.py); none without the file
    (tmp_path / "spatial-pendulum-left-out.txt").write_text("heyoka\n\nmujoco\n")
    assert conftest.left_out_extras(str(tmp_path)) == {"heyoka", "mujoco"}
    assert conftest.left_out_extras(str(tmp_path / "elsewhere")) == frozenset()
    assert not conftest._expected("needs the optional 'mujoco' package")
