"""The files that make the project installable, citable and readable agree with the
package: licence, citation, changelog, metadata and dependency groups.

Building the sdist and the wheel and testing the installed wheel is ``make dist``
(.ci/check-dist), run by CI; the oldest declared dependencies, ``make test-oldest``.
"""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

from spatial_pendulum._version import __version__

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))


def test_the_licence_is_the_full_mit_text_with_its_holder():
    text = (ROOT / "LICENSE").read_text(encoding="utf-8")
    assert text.startswith("MIT License\n")
    assert re.search(r"^Copyright \(c\) \d{4} spatial-pendulum developers$", text, re.M)
    assert "Permission is hereby granted, free of charge" in text
    assert 'THE SOFTWARE IS PROVIDED "AS IS"' in text
    assert PYPROJECT["project"]["license"] == "MIT"
    assert PYPROJECT["project"]["license-files"] == ["LICENSE"]


def test_citation_cites_this_version_and_the_paper():
    text = (ROOT / "CITATION.cff").read_text(encoding="utf-8")
    assert re.search(r"^cff-version: 1\.2\.0$", text, re.M)
    assert re.search(rf"^version: {re.escape(__version__)}$", text, re.M)
    assert '- name: "spatial-pendulum developers"' in text
    assert 'title: "Dynamical analysis of a 2-degrees of freedom spatial pendulum"' in text


def test_the_changelog_has_an_entry_for_this_version():
    text = (ROOT / "CHANGELOG.md").read_text(encoding="utf-8")
    assert "Keep a Changelog" in text
    assert re.search(rf"^## \[{re.escape(__version__)}\] - \d{{4}}-\d{{2}}-\d{{2}}$", text, re.M)
    assert text.index("## [Unreleased]") < text.index(f"## [{__version__}]")


def test_metadata_is_complete():
    project = PYPROJECT["project"]
    assert project["authors"] == [{"name": "spatial-pendulum developers"}]
    assert project["readme"] == "README.md"
    assert "Typing :: Typed" in project["classifiers"]
    assert project["keywords"] and project["urls"]
    assert (ROOT / "src" / "spatial_pendulum" / "py.typed").is_file()


def test_development_tools_are_dependency_groups_not_extras():
    groups = PYPROJECT["dependency-groups"]
    names = {g: {re.split(r"[<>=!~\[ ]", r)[0] for r in reqs if isinstance(r, str)}
             for g, reqs in groups.items()}
    assert {"pytest", "hypothesis", "cf-xarray"} <= names["test"]
    assert {"ruff", "mypy"} <= names["lint"]
    assert {"sphinx", "myst-parser", "numpydoc", "sphinx-gallery"} <= names["docs"]
    assert "build" in names["build"]
    assert {g["include-group"] for g in groups["dev"]} == {"test", "lint", "docs", "build"}
    extras = PYPROJECT["project"]["optional-dependencies"]
    assert not {"test", "lint"} & set(extras)
    makefile = (ROOT / "Makefile").read_text(encoding="utf-8")
    # make installs the group from the lock (tools/install.py: uv sync --group dev)
    assert "tools/install.py --venv $(VENV) --group dev" in makefile


def test_every_core_dependency_has_a_lower_bound_for_test_oldest():
    """.ci/test-oldest pins each ``name>=X``: a dependency without one would go
    untested at its oldest."""
    for dep in PYPROJECT["project"]["dependencies"]:
        assert re.match(r"^[A-Za-z0-9][A-Za-z0-9._-]*\s*>=\s*[0-9]", dep), dep
    assert (ROOT / ".ci" / "test-oldest").is_file()
