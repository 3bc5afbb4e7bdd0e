"""``spatial-pendulum animate``: a run as a video (MP4 or GIF) and as a
self-contained page.

The source is a run file written by ``simulate`` (``.csv`` or ``.nc``, whose
metadata gives the pendulum) or a configuration (``.toml``, simulated first). The
frames come from :class:`spatial_pendulum.viz.animate.Animation`; MP4 is encoded
by the ffmpeg that the PyPI package ``imageio-ffmpeg`` ships (the extra
``animate``; :mod:`spatial_pendulum.reports.mp4` checks what it wrote), GIF by
Pillow (matplotlib's own dependency); the page is
:func:`spatial_pendulum.viz.page.html_page`. Every output is checked before any
work and written through one :class:`~spatial_pendulum.io.output.Transaction`:
all of them or none, never over an existing file without ``force``.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from spatial_pendulum.errors import ConfigError
from spatial_pendulum.model.params import PendulumParams

if TYPE_CHECKING:
    from spatial_pendulum.io.orbitfile import OrbitPoint

#: Video formats by the extension of ``--out``.
VIDEO_FORMATS = ("mp4", "gif")
#: Configuration files by extension.
CONFIG_SUFFIXES = (".toml",)
#: The most frames of a file: a GIF is held in memory while it is written
#: (width x height bytes a frame, at most MAX_GIF_BYTES in all), an MP4 is
#: streamed to the encoder. Checked (:func:`check_frames`) before anything is
#: allocated for them, and before a configuration is simulated.
MAX_FRAMES = {"gif": 3000, "mp4": 100_000}
MAX_GIF_BYTES = 1 << 30


@dataclass(frozen=True)
class Source:
    """What is animated: the pendulum, the run's columns, where they came from, the
    inputs of the run (for the caption and the metadata) and its title."""

    params: PendulumParams
    columns: Mapping[str, np.ndarray]
    origin: str
    inputs: Mapping[str, Any] | None
    title: str
    notes: tuple[str, ...] = ()
    #: The SHA-256 (hex) of the run file's bytes, as read (None: a configuration).
    sha256: str | None = None


@dataclass(frozen=True)
class AnimationResult:
    """What :func:`animate` wrote: the video (and its frames) and the page."""

    video: Path | None
    video_format: str | None
    page: Path | None
    frames: int
    size: tuple[int, int]
    fps: float
    source: Source


def video_format(path: str | os.PathLike[str]) -> str:
    """The video format that the extension of ``path`` names (``mp4`` or ``gif``);
    a one-line ConfigError otherwise."""
    suffix = Path(path).suffix.lower().lstrip(".")
    if suffix not in VIDEO_FORMATS:
        raise ConfigError("--out: the video format follows the extension, one of "
                          f"{', '.join('.' + f for f in VIDEO_FORMATS)}; got {str(path)!r}")
    return suffix


def params_from_inputs(inputs: Mapping[str, Any], where: str) -> PendulumParams:
    """The pendulum of a run's metadata ``inputs`` (the configuration as written),
    read back by :func:`spatial_pendulum.io.config.from_dict`."""
    from spatial_pendulum.io.config import SCHEMA, from_dict

    data = {section: dict(inputs[section]) for section in SCHEMA
            if isinstance(inputs.get(section), Mapping)}
    try:
        return from_dict(data).params
    except ConfigError as exc:
        raise ConfigError(f"{where}: the run's metadata does not describe a pendulum: "
                          f"{exc}") from None


def load_source(path: str | os.PathLike[str], *, progress: bool = False,
                check: Callable[[float, float], object] | None = None,
                orbit: OrbitPoint | None = None) -> Source:
    """The run to animate: a run file (``.csv``, ``.nc``) with its metadata, or a
    configuration (``.toml``) simulated here. ``check(t0, t1)``, if given, is called
    with the run's time span before the run (a configuration: 0 to its t_end) and
    again with the samples' span. ``orbit`` (a configuration only): run that
    periodic orbit for one period instead of the configuration's initial state
    (:func:`~spatial_pendulum.io.orbitfile.orbit_config`)."""
    check = check or (lambda t0, t1: None)
    from spatial_pendulum.io.runfile import CSV_SUFFIXES, NETCDF_SUFFIXES, read_run

    p = Path(path)
    suffix = p.suffix.lower()
    if suffix in CONFIG_SUFFIXES:
        from spatial_pendulum.errors import RunFailed
        from spatial_pendulum.io.config import load_config
        from spatial_pendulum.io.runs import run_config

        cfg = load_config(p)
        if orbit is not None:
            from spatial_pendulum.io.orbitfile import orbit_config

            cfg = orbit_config(cfg, orbit)
        check(0.0, float(cfg.solver["t_end"]))
        traj = run_config(cfg, progress=progress)
        if not traj.success:
            raise RunFailed(f"{traj.message[:1].lower()}{traj.message[1:].rstrip('.')}; "
                            "no output written")
        check(float(traj.t[0]), float(traj.t[-1]))
        what = p.name if orbit is None else f"{p.name}, {orbit.family} point {orbit.point}"
        return Source(cfg.params, traj.columns(), str(p), cfg.inputs(),
                      f"{what}: {traj.t.size} samples, t = {traj.t[0]:g} to "
                      f"{traj.t[-1]:g} s")
    if orbit is not None:
        raise ConfigError(f"--orbit runs an orbit in a configuration's pendulum; SOURCE "
                          f"must be a configuration (.toml), got {str(p)!r}")
    if suffix in CSV_SUFFIXES + NETCDF_SUFFIXES:
        run = read_run(p)
        inputs = None if run.metadata is None else run.metadata.get("inputs")
        if not isinstance(inputs, Mapping):
            from spatial_pendulum.io.runfile import metadata_candidates

            names = " or ".join(repr(c.name) for c in metadata_candidates(p))
            raise ConfigError(f"run file {str(p)!r} has no metadata ({names}) that gives "
                              "the pendulum's lengths and geometry; animate its "
                              "configuration instead")
        params = params_from_inputs(inputs, f"run file {str(p)!r}")
        t = run.data["t"]
        check(float(t[0]), float(t[-1]))
        return Source(params, dict(run.data), str(p), inputs,
                      f"{p.name}: {run.samples} samples, t = {t[0]:g} to {t[-1]:g} s",
                      run.notes, run.sha256)
    raise ConfigError(f"{str(p)!r}: expected a run file (.csv or .nc, written by "
                      "spatial-pendulum simulate) or a configuration (.toml)")


def caption(source: Source) -> str:
    """The page's caption: the run's parameters (masses, lengths, model, method,
    initial state) in plain text; empty without inputs."""
    from spatial_pendulum.viz.page import plain_caption

    return "" if source.inputs is None else plain_caption(source.inputs)


def figure_metadata(source: Source, settings: Mapping[str, Any]) -> dict[str, Any]:
    """The metadata of the outputs: the package version, the source, the run's
    inputs and the animation's settings, with their hash. A run file's hash is the
    one taken while it was read (:attr:`Source.sha256`); a configuration's is taken
    here, a block at a time."""
    from spatial_pendulum.io.files import sha256_file
    from spatial_pendulum.io.output import metadata

    inputs: dict[str, Any] = {"source": Path(source.origin).name,
                              "run_inputs": source.inputs, "animation": dict(settings)}
    p = Path(source.origin)
    if source.sha256 is not None:
        inputs["source_sha256"] = source.sha256
    elif p.is_file():
        inputs["source_sha256"] = sha256_file(p, what="source file")
    return metadata(inputs)


def _check_options(fps: float, speed: float, trace: float, size: tuple[int, int]) -> None:
    for name, value in (("--fps", fps), ("--speed", speed)):
        if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
            raise ConfigError(f"{name} must be a number > 0, got {value!r}")
    if not (math.isfinite(trace) and trace >= 0):
        raise ConfigError(f"--trace must be a number >= 0 (seconds), got {trace!r}")
    width, height = size
    if not (16 <= width <= 4096 and 16 <= height <= 4096):
        raise ConfigError(f"--size must be between 16x16 and 4096x4096 pixels, got "
                          f"{width}x{height}")


def check_frames(fmt: str, t0: float, t1: float, *, fps: float, speed: float,
                 size: tuple[int, int]) -> int:
    """The number of frames of a .``fmt`` of the run from ``t0`` to ``t1`` [s], or a
    one-line ConfigError naming --fps and the limit (:data:`MAX_FRAMES`, and
    :data:`MAX_GIF_BYTES` of a GIF's frames in memory). Nothing is allocated."""
    from spatial_pendulum.viz.animate import frame_count

    n = frame_count(t0, t1, fps=fps, speed=speed)
    limit = MAX_FRAMES[fmt]
    if n > limit:
        raise ConfigError(f"--fps {fps:g} at --speed {speed:g} makes {n} frames of the "
                          f"{t1 - t0:g} s run, more than the {limit} a .{fmt} may have; "
                          "lower --fps or raise --speed")
    width, height = size
    if fmt == "gif" and n * width * height > MAX_GIF_BYTES:
        raise ConfigError(f"--fps {fps:g} at --speed {speed:g} makes {n} frames of "
                          f"{width}x{height} for the {t1 - t0:g} s run, "
                          f"{n * width * height / 2**20:.0f} MiB held while a .gif is "
                          f"written, more than its {MAX_GIF_BYTES // 2**20} MiB; lower "
                          "--fps or --size, or raise --speed")
    return n


def parse_size(text: str) -> tuple[int, int]:
    """``"640x480"`` -> (640, 480); a one-line ConfigError otherwise."""
    parts = str(text).lower().split("x")
    if len(parts) != 2 or not all(p.strip().isdigit() for p in parts):
        raise ConfigError(f"--size must be WIDTHxHEIGHT in pixels (e.g. 640x480), got "
                          f"{text!r}")
    return int(parts[0]), int(parts[1])


def write_gif(path: Path, frames: Any, fps: float, comment: str) -> None:
    """Frames (RGB arrays) as an endlessly looping GIF, each shown for 1/fps s
    rounded to the GIF's hundredths of a second (25 fps is exact: 40 ms), in 64
    colours of each frame's own palette."""
    from PIL import Image

    images = [Image.fromarray(f).quantize(colors=64, method=Image.Quantize.MEDIANCUT,
                                          dither=Image.Dither.NONE) for f in frames]
    duration = max(20, round(1000 / fps / 10) * 10)
    images[0].save(path, format="GIF", save_all=True, append_images=images[1:], loop=0,
                   duration=duration, optimize=False, comment=comment.encode("utf-8"))


def animate(source_path: str | os.PathLike[str], *, out: str | os.PathLike[str] | None = None,
            html: str | os.PathLike[str] | None = None, force: bool = False,
            fps: float = 25.0, speed: float = 1.0, trace: float = 1.0,
            size: tuple[int, int] = (640, 480), azimuth: float = 35.0,
            elevation: float = 20.0, progress: bool = False,
            orbit: OrbitPoint | None = None) -> AnimationResult:
    """Animate the run or configuration ``source_path``: a video at ``out`` (``.mp4``
    or ``.gif``) and/or a self-contained page at ``html``.

    Checks come first: the options, the extensions, the output paths (an existing
    file needs ``force``), the frame count; then the source is read (or simulated),
    and every output is written in one transaction. ``orbit``: a periodic orbit of
    an ``orbits`` JSON (:func:`~spatial_pendulum.io.orbitfile.read_orbit`) run for
    one period in the configuration ``source_path``'s pendulum.

    Raises
    ------
    ConfigError
        Bad options, a bad or taken output path, a source that cannot be read, a
        run file without metadata, too many frames.
    MissingDependency
        MP4 without imageio-ffmpeg.
    RunFailed
        A configuration whose run failed.
    """
    from spatial_pendulum.io.output import Transaction, check_output_path, png_metadata
    from spatial_pendulum.reports.mp4 import ffmpeg_exe, write_mp4
    from spatial_pendulum.viz.animate import Animation
    from spatial_pendulum.viz.page import html_page, player_data
    from spatial_pendulum.viz.scene import Camera

    if out is None and html is None:
        raise ConfigError("give --out VIDEO (.mp4 or .gif), --html PAGE (.html), or both")
    _check_options(fps, speed, trace, size)
    if not math.isfinite(azimuth):
        raise ConfigError(f"--azimuth must be a finite number of degrees, got {azimuth!r}")
    if not (math.isfinite(elevation) and -90 <= elevation <= 90):
        raise ConfigError(f"--elevation must be in [-90, 90] degrees, got {elevation!r}")
    fmt = None
    targets = []
    if out is not None:
        fmt = video_format(out)
        if fmt == "mp4":
            ffmpeg_exe()
            if size[0] % 2 or size[1] % 2:
                raise ConfigError(f"--size: an MP4 (yuv420p) needs an even width and "
                                  f"height, got {size[0]}x{size[1]}")
        targets.append(check_output_path(out, force=force))
    if html is not None:
        if Path(html).suffix.lower() not in (".html", ".htm"):
            raise ConfigError(f"--html: the page's name must end in .html, got {str(html)!r}")
        targets.append(check_output_path(html, force=force, name="--html"))
    if len(targets) == 2 and os.path.abspath(targets[0]) == os.path.abspath(targets[1]):
        raise ConfigError("--out and --html must be different files")
    video_fmt = fmt

    def frames(t0: float, t1: float) -> int:
        if video_fmt is None:
            return 0  # a page alone: no frames
        return check_frames(video_fmt, t0, t1, fps=fps, speed=speed, size=size)

    src = load_source(source_path, progress=progress, check=frames, orbit=orbit)
    t = src.columns["t"]
    camera = Camera(azimuth, elevation)
    n_frames = frames(float(t[0]), float(t[-1]))
    settings = {"fps": fps, "speed": speed, "trace": trace, "size": list(size),
                "azimuth": azimuth, "elevation": elevation}
    meta = figure_metadata(src, settings)
    comment = png_metadata(meta)["Description"]
    video = page = None
    with Transaction(force=force) as tx:
        if out is not None:
            video = targets[0]
            anim = Animation(src.params, t, src.columns, fps=fps, speed=speed, trace=trace,
                             size=size, camera=camera, title=src.title)
            if fmt == "gif":
                write_gif(tx.path(video), iter(anim), fps, comment)
            else:  # ffmpeg's status, errors and the file's frames checked
                write_mp4(tx.path(video), iter(anim), fps, size, comment)
        if html is not None:
            page = targets[-1]
            data = player_data(src.params, src.columns, title=src.title,
                               caption=caption(src), speed=speed, trace=trace,
                               camera=camera)
            tx.path(page, name="--html").write_text(html_page(data, metadata=meta),
                                                     encoding="utf-8")
    return AnimationResult(video, fmt, page, int(n_frames), size, fps, src)


def describe(result: AnimationResult) -> list[str]:
    """The lines the command prints: what was written."""
    lines = []
    if result.video is not None:
        w, h = result.size
        lines.append(f"wrote {result.video} ({(result.video_format or '').upper()}, "
                     f"{result.frames} frames, {w}x{h}, {result.fps:g} fps)")
    if result.page is not None:
        lines.append(f"wrote {result.page} (self-contained page: open it in a browser)")
    return lines

