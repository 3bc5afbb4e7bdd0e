
import os
import re
import sys
from pathlib import Path

import numpy as np
import pytest

from helpers import SEED, SEED_Y0  # noqa: F401  (re-exported for fixtures)
from spatial_pendulum.model.params import Body1, Body2, PendulumParams


@pytest.fixture(scope="session")
def seed_params() -> PendulumParams:
    """The paper's case: two identical uniform rods, 1 kg and 1 m (thin-rod inertia)."""
    return SEED.params


@pytest.fixture(scope="session")
def asym_params() -> PendulumParams:
    """An unequal, asymmetric member of the family with every inertia term active."""
    return PendulumParams(
        Body1(mass=0.7, length=0.45, com=0.2, inertia_z=0.013),
        Body2(mass=0.3, length=0.6, com=0.35, inertia=(0.002, 0.011, 0.012)),
        g=9.81,
        tilt=0.4,
        axis_angle=1.2,
    )


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261212)


def pytest_collection_modifyitems(config, items):
    """Tests marked ``mujoco`` are skipped, with the reason, where the optional
    package is not installed (the test command installs it, so CI runs them)."""
    import importlib.util

    if importlib.util.find_spec("mujoco") is not None:
        return
    skip = pytest.mark.skip(reason="needs the optional 'mujoco' package "
                                   "(pip install 'spatial-pendulum[mujoco]')")
    for item in items:
        if "mujoco" in item.keywords:
            item.add_marker(skip)


# ------------------------------------------------------------ skips under CI
#: The skips CI accepts, each (pattern on the reason, whether it applies here, why).
#: Anything else that skips while the environment variable CI is set fails the run:
#: CI installs every dependency the suite exercises (`make test`: the extras `all`,
#: the group `dev`, Debian's chromium and pdflatex), so a skip there is a broken
#: install or a test that silently stopped running.
def made_by_installer(prefix: str = sys.prefix) -> bool:
    """Whether tools/install.py made this venv from uv.lock (it always writes its record
    of left-out extras there); the oldest-versions and the wheel's venvs are pip's."""
    return (Path(prefix) / "spatial-pendulum-left-out.txt").is_file()


def left_out_extras(prefix: str = sys.prefix) -> frozenset[str]:
    """The extras that tools/install.py left out of this venv (no wheel for this Python
    or platform), from the file it writes there; none where it did not install."""
    path = Path(prefix) / "spatial-pendulum-left-out.txt"
    if not path.is_file():
        return frozenset()
    return frozenset(line.strip() for line in path.read_text(encoding="utf-8").splitlines()
                     if line.strip())


EXPECTED_SKIPS: list[tuple[str, bool, str]] = [
    (r"heyoka", int(np.__version__.split(".")[0]) < 2,
     "heyoka needs numpy >= 2; the oldest-versions run (.ci/test-oldest, make "
     "test-oldest) pins numpy 1.26 and leaves the heyoka extra out"),
    (r"'heyoka'", "heyoka" in left_out_extras(),
     "tools/install.py left the extra heyoka out: its locked release has no wheel for "
     "this Python or platform (the install said so in one line)"),
    (r"not made from uv\.lock", not made_by_installer(),
     "the oldest-versions venv (.ci/test-oldest) is pip's on purpose: its versions are "
     "not the lock's"),
]
_UNEXPECTED_SKIPS: list[tuple[str, str]] = []


def _skip_reason(report) -> str:
    longrepr = report.longrepr
    reason = longrepr[2] if isinstance(longrepr, tuple) and len(longrepr) == 3 else longrepr
    return str(reason).removeprefix("Skipped: ")


def _expected(reason: str) -> bool:
    return any(applies and re.search(pattern, reason)
               for pattern, applies, _ in EXPECTED_SKIPS)


def _account(report) -> None:
    if (os.environ.get("CI") and report.skipped and not hasattr(report, "wasxfail")
            and not _expected(reason := _skip_reason(report))):
        _UNEXPECTED_SKIPS.append((report.nodeid, reason))


def pytest_runtest_logreport(report):
    _account(report)


def pytest_collectreport(report):
    _account(report)  # a module skipped whole (importorskip at import time)


def pytest_sessionfinish(session, exitstatus):
    """Under CI, a skip that EXPECTED_SKIPS does not allow fails the run."""
    if _UNEXPECTED_SKIPS and exitstatus == pytest.ExitCode.OK:
        session.exitstatus = pytest.ExitCode.TESTS_FAILED


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    if _UNEXPECTED_SKIPS:
        terminalreporter.section("skips that CI does not expect (tests/conftest.py)",
                                 red=True)
        for nodeid, reason in _UNEXPECTED_SKIPS:
            terminalreporter.line(f"{nodeid}: {reason}")
        terminalreporter.line(f"{len(_UNEXPECTED_SKIPS)} unexpected skip(s): the run fails "
                              "(CI is set); install what they need or add the reason to "
                              "EXPECTED_SKIPS with why")
