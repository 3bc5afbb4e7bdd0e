"""Set up the project's virtual environment from the lock file (``make install``).

Run with the interpreter the venv is for (standard library only)::

    python3 tools/install.py [--venv .venv] [--group dev ...]

1. uv, at the version ``[tool.uv] required-version`` of ``pyproject.toml`` names, is
   installed with pip into ``.tools/uv`` (git-ignored) unless it is there already;
2. ``uv sync --locked`` installs exactly the versions of ``uv.lock`` into the venv: the
   package (editable), every optional extra, and the dependency groups asked for. The
   lock must match ``pyproject.toml`` (``--locked``: a stale lock is an error, not a
   silent re-resolution), nothing is built from source but the package itself
   (``[tool.uv] no-build``) and no Python is downloaded;
3. an extra whose locked wheels do not fit this Python or platform (heyoka 7.15.0 has
   no wheel for Python 3.11, for instance) is left out with one line that says so,
   and recorded in ``<venv>/spatial-pendulum-left-out.txt`` (one extra a line), which
   the tests' skip accounting reads (tests/conftest.py). A dependency group that
   cannot be installed is an error: the tools are not optional.

``make lock`` regenerates the lock (``uv lock --upgrade``): run ``make test-latest``
first, which tells which new release breaks what (docs/testing.md, "Installing").
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TOOLS = ROOT / ".tools" / "uv"
LEFT_OUT = "spatial-pendulum-left-out.txt"


def uv_version() -> str:
    """The uv version that pyproject.toml requires (``==X``): the one source."""
    spec = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    required = spec["tool"]["uv"]["required-version"]
    if not required.startswith("=="):
        raise SystemExit(f"install: [tool.uv] required-version must be '==X', got {required!r}")
    return required[2:]


def extras() -> list[str]:
    """The optional extras of pyproject.toml, less ``all`` (which is their union)."""
    spec = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    return [name for name in spec["project"]["optional-dependencies"] if name != "all"]


def ensure_uv() -> Path:
    """uv at the required version in .tools/uv, installed by pip if missing."""
    want = uv_version()
    uv = TOOLS / "bin" / "uv"
    if uv.exists():
        got = subprocess.run([uv, "--version"], capture_output=True, text=True, check=False)
        if got.returncode == 0 and got.stdout.split()[1:2] == [want]:
            return uv
    subprocess.run([sys.executable, "-m", "pip", "install", "--quiet",
                    "--disable-pip-version-check", "--root-user-action", "ignore", "--upgrade",
                    "--target", str(TOOLS), "--only-binary", ":all:", f"uv=={want}"],
                   check=True)
    return uv


def environment(venv: Path) -> dict[str, str]:
    env = dict(os.environ)
    env.update(UV_PROJECT_ENVIRONMENT=str(venv), UV_PYTHON_DOWNLOADS="never",
               UV_NO_PROGRESS="1")
    env.pop("VIRTUAL_ENV", None)  # uv would warn that it is not the project's venv
    return env


def sync(uv: Path, venv: Path, groups: list[str], chosen: list[str], *,
         dry_run: bool = False) -> subprocess.CompletedProcess:
    cmd = [str(uv), "sync", "--locked", "--quiet", "--python", sys.executable,
           "--no-default-groups"]
    cmd += [arg for group in groups for arg in ("--group", group)]
    cmd += [arg for extra in chosen for arg in ("--extra", extra)]
    if dry_run:
        cmd.append("--dry-run")
    return subprocess.run(cmd, cwd=ROOT, env=environment(venv), capture_output=True,
                          text=True, check=False)


def reason(stderr: str) -> str:
    """uv's error in one line (its first line that says ``error:``), with what to do
    where the lock is stale."""
    lines = [line.strip() for line in stderr.splitlines() if line.strip()]
    errors = [line for line in lines if line.startswith("error:")]
    text = (errors or lines or ["uv gave no reason"])[0].removeprefix("error: ")
    if "needs to be updated" in text:
        text += " (pyproject.toml changed: make test-latest, then make lock)"
    return text


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--venv", type=Path, default=ROOT / ".venv")
    parser.add_argument("--group", action="append", default=[],
                        help="a dependency group of pyproject.toml to install (repeatable)")
    parser.add_argument("--uv-only", action="store_true",
                        help="only install uv into .tools/uv and print its path")
    args = parser.parse_args(argv)
    venv = args.venv.resolve()
    uv = ensure_uv()
    if args.uv_only:
        print(uv)
        return 0
    chosen = extras()
    done = sync(uv, venv, args.group, chosen)
    left_out: list[str] = []
    if done.returncode != 0:
        # which extras cannot be installed here: each tried alone, without installing
        base = sync(uv, venv, args.group, [], dry_run=True)
        if base.returncode != 0:
            sys.stderr.write(done.stderr)
            groups = ", ".join(args.group) or "none"
            raise SystemExit(f"install: uv.lock cannot be installed here (groups: {groups}): "
                             f"{reason(base.stderr)}")
        for extra in chosen:
            alone = sync(uv, venv, args.group, [extra], dry_run=True)
            if alone.returncode != 0:
                left_out.append(extra)
                print(f"install: the optional extra '{extra}' is left out on this Python "
                      f"({sys.version.split()[0]}) and platform ({sys.platform}, "
                      f"{os.uname().machine}): {reason(alone.stderr)}; what needs it is skipped")
        chosen = [extra for extra in chosen if extra not in left_out]
        done = sync(uv, venv, args.group, chosen)
        if done.returncode != 0:
            sys.stderr.write(done.stderr)
            raise SystemExit(f"install: uv sync failed: {reason(done.stderr)}")
    (venv / LEFT_OUT).write_text("".join(f"{extra}\n" for extra in left_out), encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
