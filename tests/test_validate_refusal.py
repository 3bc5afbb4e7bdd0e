"""``validate`` refuses existing outputs without --force, checked without MuJoCo (the
mujoco-marked end-to-end test in test_validate.py covers it with MuJoCo too): the
extra's check is replaced by a no-op and ``import mujoco`` made to fail, so the
refusal must come before any work, or the run fails on the import instead."""

from __future__ import annotations

import sys

import pytest

from spatial_pendulum.cli.main import main
from spatial_pendulum.validate import _mujoco


@pytest.fixture
def no_mujoco(monkeypatch):
    monkeypatch.setitem(sys.modules, "mujoco", None)  # `import mujoco` now fails
    monkeypatch.setattr(_mujoco, "import_mujoco", lambda: None)


def _tree(folder):
    return sorted((p.relative_to(folder).as_posix(), p.read_bytes())
                  for p in folder.rglob("*") if p.is_file())


@pytest.mark.parametrize("existing", ["fig4_theta_dot.png", "fig5_phi_dot.png",
                                      "mujoco_full.xml", "mujoco_paper.xml"])
def test_existing_output_in_the_folder_is_refused(no_mujoco, tmp_path, capsys, existing):
    out = tmp_path / "v"
    out.mkdir()
    (out / existing).write_text("keep", encoding="utf-8")
    before = _tree(tmp_path)
    assert main(["validate", "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("spatial-pendulum: error: ")
    assert existing in err and "exists; pass --force" in err
    assert _tree(tmp_path) == before  # nothing written, nothing changed


def test_existing_json_is_refused(no_mujoco, tmp_path, capsys):
    js = tmp_path / "report.json"
    js.write_text("{}", encoding="utf-8")
    before = _tree(tmp_path)
    assert main(["validate", "--out", str(tmp_path / "v"), "--json", str(js),
                 "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "report.json" in err and "exists; pass --force" in err
    assert _tree(tmp_path) == before


def test_with_force_the_refusal_goes_and_the_run_reaches_mujoco(no_mujoco, tmp_path,
                                                                capsys):
    """The refusal is the only thing that stopped the runs above: with --force the
    same command goes on to the comparison, which needs MuJoCo (blocked here)."""
    out = tmp_path / "v"
    out.mkdir()
    (out / "mujoco_full.xml").write_text("keep", encoding="utf-8")
    assert main(["validate", "--out", str(out), "--quiet", "--force"]) == 2
    err = capsys.readouterr().err
    assert "exists; pass --force" not in err
    assert "needs the optional package 'mujoco'" in err  # the comparison's own import
    assert (out / "mujoco_full.xml").read_text() == "keep"  # all or nothing
