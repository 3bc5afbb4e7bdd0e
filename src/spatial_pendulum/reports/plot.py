"""The figure of a run file (``spatial-pendulum plot``): read the run and its
metadata (:mod:`spatial_pendulum.io.runfile`), draw it
(:func:`spatial_pendulum.viz.run.run_figure`) with the run's parameters in the
caption, and write it atomically as PNG, PDF or SVG, chosen by the extension."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from spatial_pendulum.io.runfile import RunFile


@dataclass(frozen=True)
class PlotResult:
    """What :func:`plot_run_file` wrote: the figure file, its format and the run it
    shows."""

    path: Path
    format: str
    run: RunFile


def caption(run: RunFile) -> str:
    """The caption of a run's figure: its parameters from the metadata (masses,
    lengths, inertia model, g, tilt, axis angle, method with dt or rtol/atol,
    initial state), or a line that says there is none."""
    from spatial_pendulum.io.runfile import metadata_candidates
    from spatial_pendulum.viz.common import caption_text, run_caption

    if run.metadata is None or not isinstance(run.metadata.get("inputs"), dict):
        names = " or ".join(c.name for c in metadata_candidates(run.path))
        return f"parameters unknown: no metadata of this run ({names}) beside it"
    return caption_text(run_caption(run.metadata["inputs"]), width=135)


def title(run: RunFile) -> str:
    """The title of a run's figure: the file name, the samples and the time span."""
    t = run.data["t"]
    return (f"{run.path.name}: {run.samples} samples, $t$ = {t[0]:g} to {t[-1]:g} s")


def figure_metadata(run: RunFile) -> dict[str, Any]:
    """The metadata block of the figure: the run file (name and SHA-256 of its
    bytes, as read: :attr:`RunFile.sha256 <spatial_pendulum.io.runfile.RunFile.sha256>`,
    or the file hashed a block at a time for a RunFile built in code) and the inputs
    of the run, when known."""
    from spatial_pendulum.io.files import sha256_file
    from spatial_pendulum.io.output import metadata

    digest = run.sha256 or sha256_file(run.path, what="run file")
    inputs: dict[str, Any] = {"run_file": run.path.name, "run_file_sha256": digest}
    extra = {}
    if run.metadata is not None:
        inputs["run_inputs"] = run.metadata.get("inputs")
        extra["run_input_sha256"] = run.metadata.get("input_sha256")
        extra["metadata_source"] = run.metadata_source
    return metadata(inputs, extra)


def plot_run_file(run_path: str | os.PathLike[str], out: str | os.PathLike[str], *,
                  force: bool = False, fig_title: str | None = None) -> PlotResult:
    """Write the figure of the run file ``run_path`` (``.csv`` or ``.nc``) to
    ``out``, whose extension (``.png``, ``.pdf``, ``.svg``) sets the format.

    Checks come first, in this order: the extension, the output path (an existing
    file needs ``force``), the run file. Then the figure is written through a
    :class:`~spatial_pendulum.io.output.Transaction`: all of it or nothing.

    Raises
    ------
    ConfigError
        A bad extension, an existing output without ``force``, a missing or
        malformed run file (one line, naming the option or the file).
    """
    from spatial_pendulum.io.output import Transaction, check_output_path, png_metadata
    from spatial_pendulum.io.runfile import read_run
    from spatial_pendulum.viz.common import figure_format, save_figure
    from spatial_pendulum.viz.run import run_figure

    fmt = figure_format(out)
    target = check_output_path(out, force=force)
    run = read_run(run_path)
    fig = run_figure(run.data, title=title(run) if fig_title is None else fig_title,
                     caption=caption(run))
    with Transaction(force=force) as tx:
        save_figure(fig, tx.path(target), fmt, png_metadata(figure_metadata(run)))
    return PlotResult(target, fmt, run)
