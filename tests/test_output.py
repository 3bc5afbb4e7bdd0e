"""Transactions of output files: all or nothing, folders included."""

import pytest

from spatial_pendulum.io.output import Transaction


def test_failed_transaction_removes_the_folder_it_created(tmp_path):
    out = tmp_path / "new"
    with pytest.raises(RuntimeError), Transaction() as tx:
        tx.path(out / "a.csv").write_text("1")
        tx.path(out / "b.json").write_text("{}")
        raise RuntimeError("the run failed after the first files were written")
    assert list(tmp_path.iterdir()) == []


def test_committed_transaction_keeps_the_folder_and_files(tmp_path):
    out = tmp_path / "new"
    with Transaction() as tx:
        tx.path(out / "a.csv").write_text("1")
    assert sorted(p.name for p in out.iterdir()) == ["a.csv"]
    assert (out / "a.csv").read_text() == "1"


def test_failed_transaction_keeps_an_existing_folder(tmp_path):
    (tmp_path / "keep.txt").write_text("x")
    with pytest.raises(RuntimeError), Transaction() as tx:
        tx.path(tmp_path / "a.csv").write_text("1")
        raise RuntimeError
    assert [p.name for p in tmp_path.iterdir()] == ["keep.txt"]


def test_an_output_that_is_a_fifo_is_named_as_an_input_would_be(tmp_path):
    """The kinds of file are one table (io/files.py) for inputs and outputs."""
    import os

    from spatial_pendulum.errors import ConfigError
    from spatial_pendulum.io.output import check_target

    fifo = tmp_path / "run.csv"
    os.mkfifo(fifo)
    with pytest.raises(ConfigError) as info:
        check_target(fifo, force=True, name="--out")
    assert str(info.value) == (f"--out: {str(fifo)!r} is a FIFO (named pipe); outputs are "
                               "written only as regular files (not replaced with --force "
                               "either)")
