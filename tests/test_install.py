"""The locked install (issue 22): tools/install.py puts exactly uv.lock's versions into
the venv, leaves out an extra that has no wheel here with one line (and records it for
the skip accounting), fails on a dependency group that cannot install, and a clean copy
of the repository runs the paper command from the lock; the README's pip line resolves
to wheels only on Python 3.11 and on the newest Python here."""

from __future__ import annotations

import base64
import hashlib
import json
import os
import shutil
import subprocess
import sys
import tomllib
import zipfile
from importlib.metadata import distributions
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
UV = ROOT / ".tools" / "uv" / "bin" / "uv"
UV_VERSION = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["uv"][
    "required-version"].removeprefix("==")
#: the interpreters the install is tried on: the oldest supported and the newest here
PYTHONS = {"3.11": ["python3.11", "/root/.pyenv/versions/3.11.7/bin/python3.11"],
           "3.13": ["python3.13", "/root/.pyenv/versions/3.13.0/bin/python3.13"]}


def interpreter(version: str) -> str:
    for candidate in PYTHONS[version]:
        path = shutil.which(candidate)
        if path and subprocess.run([path, "-c", "pass"], capture_output=True).returncode == 0:
            return path
    pytest.skip(f"needs a Python {version} interpreter (python{version} on PATH)")


def uv_env(**extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "VIRTUAL_ENV"}
    env.update(UV_PYTHON_DOWNLOADS="never", **extra)
    return env


@pytest.fixture(scope="module")
def uv() -> Path:
    if not UV.exists():  # a venv not made by tools/install.py (the wheel's check)
        pytest.skip("needs uv in .tools/uv (make install puts it there)")
    return UV


# ---------------------------------------------------------------- this venv is the lock
def test_this_venv_holds_exactly_the_locked_versions(uv):
    """Every package uv.lock has for this Python (the extras not left out, the group dev)
    is installed at the locked version, read from the installed metadata."""
    import conftest

    if not conftest.made_by_installer():
        pytest.skip("this venv was not made from uv.lock by tools/install.py")
    from packaging.requirements import Requirement

    spec = tomllib.loads((ROOT / "pyproject.toml").read_text())
    extras = [e for e in spec["project"]["optional-dependencies"]
              if e != "all" and e not in conftest.left_out_extras()]
    cmd = [str(uv), "export", "--frozen", "--quiet", "--no-hashes", "--no-emit-project",
           "--no-default-groups", "--group", "dev", "--python", sys.executable,
           "--format", "requirements-txt", *[a for e in extras for a in ("--extra", e)]]
    text = subprocess.run(cmd, cwd=ROOT, env=uv_env(), capture_output=True, text=True,
                          check=True).stdout
    wanted = {}
    for line in text.splitlines():
        if line.strip() and not line.lstrip().startswith("#"):
            req = Requirement(line)
            if req.marker is None or req.marker.evaluate():
                (pin,) = req.specifier
                wanted[req.name.lower().replace("_", "-")] = pin.version
    installed = {d.metadata["Name"].lower().replace("_", "-"): d.version for d in distributions()}
    assert len(wanted) > 50  # the whole set, not a stray line
    assert {n: installed.get(n) for n in wanted} == wanted
    assert "heyoka" in wanted or "heyoka" in conftest.left_out_extras()


def test_the_lock_matches_pyproject(uv):
    """uv.lock is up to date with pyproject.toml's ranges (what --locked enforces)."""
    res = subprocess.run([str(uv), "lock", "--check", "--offline"], cwd=ROOT, env=uv_env(),
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stderr


def test_the_lock_has_wheels_only_and_heyoka_has_a_wheel_for_each_python():
    """no-build: every locked release that is installed has wheels; heyoka is locked per
    Python at a release with a wheel for it (7.15.0 has none for Python 3.11)."""
    lock = tomllib.loads((ROOT / "uv.lock").read_text())
    packages = [p for p in lock["package"] if p.get("source", {}).get("registry")]
    assert packages and all(p.get("wheels") for p in packages), \
        [p["name"] for p in packages if not p.get("wheels")]
    heyoka = [p for p in packages if p["name"] == "heyoka"]
    for minor in (11, 12, 13):
        tag = f"cp3{minor}-cp3{minor}-manylinux_2_28_x86_64"
        assert any(w["url"].endswith(f"{tag}.whl") for p in heyoka for w in p["wheels"]), minor


# ------------------------------------------------------ the installer, on a tiny project
def wheel(folder: Path, name: str, version: str, tag: str = "py3-none-any") -> None:
    """A minimal valid wheel of an empty package (PEP 427: METADATA, WHEEL, RECORD)."""
    info = f"{name}-{version}.dist-info"
    files = {f"{name}/__init__.py": "",
             f"{info}/METADATA": f"Metadata-Version: 2.1\nName: {name}\nVersion: {version}\n",
             f"{info}/WHEEL": f"Wheel-Version: 1.0\nGenerator: tests\nRoot-Is-Purelib: true\n"
                              f"Tag: {tag}\n"}
    record = []
    for path, content in files.items():
        digest = hashlib.sha256(content.encode()).digest()
        b64 = base64.urlsafe_b64encode(digest).rstrip(b"=").decode()
        record.append(f"{path},sha256={b64},{len(content.encode())}")
    files[f"{info}/RECORD"] = "\n".join([*record, f"{info}/RECORD,,"]) + "\n"
    with zipfile.ZipFile(folder / f"{name}-{version}-{tag}.whl", "w") as zf:
        for path, content in files.items():
            zf.writestr(path, content)


TINY = f'''[project]
name = "tiny"
version = "0"
requires-python = ">=3.11"
[project.optional-dependencies]
good = ["goodpkg"]
bad = ["badpkg"]
all = ["tiny[good,bad]"]
[dependency-groups]
dev = ["goodpkg"]
tools = ["badpkg"]
[tool.uv]
required-version = "=={UV_VERSION}"
no-build = true
package = false
no-index = true
find-links = ["wheels"]
'''


@pytest.fixture
def tiny(tmp_path, uv):
    """A project whose extra 'bad' (and group 'tools') needs a package with a macOS wheel
    only, from a local folder (offline), locked by uv, with this repository's installer
    and the checkout's uv."""
    (tmp_path / "wheels").mkdir()
    wheel(tmp_path / "wheels", "goodpkg", "1.0")
    wheel(tmp_path / "wheels", "badpkg", "1.0", "py3-none-macosx_11_0_arm64")
    (tmp_path / "pyproject.toml").write_text(TINY)
    (tmp_path / "tools").mkdir()
    shutil.copy(ROOT / "tools" / "install.py", tmp_path / "tools")
    (tmp_path / ".tools").mkdir()
    (tmp_path / ".tools" / "uv").symlink_to(UV.parents[1])
    subprocess.run([str(uv), "lock", "--quiet"], cwd=tmp_path, env=uv_env(), check=True)
    return tmp_path


def install(project: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "tools/install.py", "--venv", "venv", *args],
                          cwd=project, env=uv_env(), capture_output=True, text=True,
                          timeout=300)


def site_packages(venv: Path) -> set[str]:
    (site,) = venv.glob("lib/python3*/site-packages")
    return {p.name for p in site.iterdir()}


def test_an_extra_without_a_wheel_here_is_left_out_with_one_line(tiny):
    res = install(tiny, "--group", "dev")
    assert res.returncode == 0, res.stderr
    lines = res.stdout.splitlines()
    assert len(lines) == 1 and lines[0].startswith("install: the optional extra 'bad' is left "
                                                   "out on this Python")
    assert "badpkg==1.0" in lines[0] and "no binary distribution" in lines[0]
    assert (tiny / "venv" / "spatial-pendulum-left-out.txt").read_text() == "bad\n"
    assert "goodpkg" in site_packages(tiny / "venv")  # the rest installed
    assert "badpkg" not in site_packages(tiny / "venv")


def test_an_install_with_every_wheel_leaves_nothing_out(tiny):
    wheel(tiny / "wheels", "badpkg", "2.0")  # a release with a wheel for every platform
    subprocess.run([str(UV), "lock", "--quiet", "--upgrade"], cwd=tiny, env=uv_env(),
                   check=True)
    res = install(tiny)
    assert (res.returncode, res.stdout) == (0, ""), res.stderr
    assert (tiny / "venv" / "spatial-pendulum-left-out.txt").read_text() == ""
    assert {"goodpkg", "badpkg"} <= site_packages(tiny / "venv")


def test_a_group_that_cannot_install_is_an_error(tiny):
    res = install(tiny, "--group", "tools")
    assert res.returncode != 0
    assert "install: uv.lock cannot be installed here (groups: tools): " in res.stderr
    assert "badpkg==1.0" in res.stderr.splitlines()[-1]


def test_a_stale_lock_is_an_error_not_a_new_resolution(tiny):
    text = (tiny / "pyproject.toml").read_text().replace('good = ["goodpkg"]',
                                                         'good = ["goodpkg"]\nmore = ["goodpkg"]')
    (tiny / "pyproject.toml").write_text(text)
    res = install(tiny)
    assert res.returncode != 0
    assert "needs to be updated, but `--locked` was provided" in res.stderr.splitlines()[-1]
    assert not (tiny / "venv" / "spatial-pendulum-left-out.txt").exists()


# ------------------------------------------------------------- a fresh copy, from the lock
def checkout_copy(dest: Path) -> Path:
    """The repository's files as a fresh clone has them (tracked and new, not ignored)."""
    names = subprocess.run(["git", "ls-files", "-z", "--cached", "--others",
                            "--exclude-standard"], cwd=ROOT, capture_output=True,
                           check=True).stdout.decode().split("\0")
    for name in filter(None, names):
        if (ROOT / name).is_file():
            (dest / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / name, dest / name)
    return dest


@pytest.mark.slow  # a venv from the lock (uv's cache: ~10 s) and the paper run (~40 s)
@pytest.mark.parametrize("version", ["3.11", "3.13"])
def test_make_paper_on_a_clean_copy_installs_the_lock_and_reproduces_the_paper(
        tmp_path, version):
    python = interpreter(version)
    repo = checkout_copy(tmp_path / "repo")
    assert not (repo / ".venv").exists() and not (repo / ".tools").exists()
    env = uv_env(NUMBA_CACHE_DIR=str(tmp_path / "numba"))
    res = subprocess.run(["make", "paper", f"PYTHON={python}"], cwd=repo, env=env,
                         capture_output=True, text=True, timeout=900)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    out = repo / "out" / "paper"
    written = sorted(p.name for p in out.iterdir())
    assert {"fig4_theta_dot.png", "paper_paper.csv", "summary.json"} <= set(written), written
    venv_python = repo / ".venv" / "bin" / "python"
    got = subprocess.run([str(venv_python), "-c", "import sys, numpy; print(sys.version_info"
                          "[:2], numpy.__version__)"], capture_output=True, text=True,
                         check=True).stdout.split(")")
    assert got[0] == f"({version.replace('.', ', ')}"
    lock = tomllib.loads((ROOT / "uv.lock").read_text())
    assert got[1].strip() in {p["version"] for p in lock["package"] if p["name"] == "numpy"}


@pytest.mark.slow  # pip resolves the whole set from the index (~20 s each)
@pytest.mark.parametrize("version", ["3.11", "3.13"])
def test_the_readme_pip_line_resolves_to_wheels_only(tmp_path, version):
    """The README's pip install, as typed, on a fresh venv: every distribution pip would
    install is a wheel (no compiler, no CMake), heyoka among them."""
    python = interpreter(version)
    line = next(line for line in (ROOT / "README.md").read_text().splitlines()
                if line.startswith("python3 -m pip install "))
    args = line.split("#")[0].split()[3:]
    assert "--prefer-binary" in args and "'.[all]'" in args
    args = [a.strip("'") for a in args]
    subprocess.run([python, "-m", "venv", str(tmp_path / "venv")], check=True)
    report = tmp_path / "report.json"
    res = subprocess.run([str(tmp_path / "venv" / "bin" / "python"), "-m", "pip", "install",
                          *args, "--dry-run", "--quiet", "--report", str(report)], cwd=ROOT,
                         capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr[-3000:]
    items = json.loads(report.read_text())["install"]
    names = {i["metadata"]["name"].lower() for i in items}
    assert {"spatial-pendulum", "heyoka", "mujoco", "numba"} <= names
    sdists = [i["download_info"]["url"] for i in items
              if i["metadata"]["name"] != "spatial-pendulum"
              and not i["download_info"]["url"].endswith(".whl")]
    assert sdists == []
